//! candle vs gnc-rl's hand-written MLP: TD3 update timings and a gradient check.
//!
//! Usage (run with RAYON_NUM_THREADS=1 CANDLE_NUM_THREADS=1):
//!   candle-check grad                      gradient check against candle's autograd
//!   candle-check bench [N]                 all three sizes, N timed updates per side (default 300)
//!   candle-check bench N H BATCH           one size (hidden H-H)

use candle_core::{D, DType, Device, Tensor, Var};
use candle_nn::{AdamW, Linear, Module, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use gnc_rl::nn::{Activation, Mlp, Tape};
use rand::Rng as _;
use std::time::{Duration, Instant};

type Res<T> = candle_core::Result<T>;

// ---------------------------------------------------------------- timing helpers

/// CPU time consumed by the calling thread (immune to time the scheduler gives the other job).
fn thread_cpu() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: valid pointer to a timespec, a clock id the kernel supports.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0);
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// Minor page faults of the calling thread so far.
fn minflt() -> i64 {
    // SAFETY: zeroed rusage is a valid out-parameter.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_THREAD, &mut ru) };
    assert_eq!(rc, 0);
    ru.ru_minflt
}

fn n_threads() -> usize {
    std::fs::read_dir("/proc/self/task").map(|d| d.count()).unwrap_or(0)
}

#[derive(Default)]
struct Samples {
    wall: Vec<f64>,
    cpu: Vec<f64>,
    faults: i64,
}

impl Samples {
    fn time<R>(&mut self, f: impl FnOnce() -> R) -> R {
        let f0 = minflt();
        let (w0, c0) = (Instant::now(), thread_cpu());
        let r = std::hint::black_box(f());
        let (c1, w1) = (thread_cpu(), Instant::now());
        self.faults += minflt() - f0;
        self.wall.push((w1 - w0).as_secs_f64() * 1e6);
        self.cpu.push((c1 - c0).as_secs_f64() * 1e6);
        r
    }
}

fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let i = q * (s.len() - 1) as f64;
    let (lo, hi) = (i.floor() as usize, i.ceil() as usize);
    s[lo] + (s[hi] - s[lo]) * (i - lo as f64)
}

// ---------------------------------------------------------------- shared replay data

const NO: usize = 8;
const NA: usize = 3;
const FILL: usize = 10_000;

/// 10⁴ transitions drawn like gnc-cli's bench (obs, act, reward uniform in [−1, 1], next obs =
/// obs, not terminated): rows [obs(8) | act(3) | rew | next_obs(8) | done].
fn transitions() -> Vec<[f32; 21]> {
    let mut rng = gnc::rng::stream(0, "bench.rl");
    (0..FILL)
        .map(|_| {
            let o: Vec<f64> = (0..NO).map(|_| rng.random_range(-1.0..1.0)).collect();
            let a: Vec<f32> = (0..NA).map(|_| rng.random_range(-1.0..1.0)).collect();
            let r: f64 = rng.random_range(-1.0..1.0);
            let mut row = [0f32; 21];
            for i in 0..NO {
                row[i] = o[i] as f32;
                row[12 + i] = o[i] as f32;
            }
            row[8..11].copy_from_slice(&a);
            row[11] = r as f32;
            row
        })
        .collect()
}

// ---------------------------------------------------------------- ours

fn our_agent(hidden: usize, batch: usize, data: &[[f32; 21]]) -> gnc_rl::td3::Agent {
    let s = gnc_rl::td3::AgentSettings {
        hidden: vec![hidden, hidden],
        activations: vec![Activation::Relu; 2],
        batch,
        policy_delay: 1,
        buffer: FILL,
        learning_starts: 0,
        ..gnc_rl::td3::AgentSettings::default()
    };
    let mut agent = gnc_rl::td3::Agent::new(NO, NA, s).expect("valid settings");
    for row in data {
        let o: Vec<f64> = row[..NO].iter().map(|&v| f64::from(v)).collect();
        agent.observe(&o, &row[8..11], f64::from(row[11]), &o, false);
    }
    agent
}

// ---------------------------------------------------------------- candle TD3

struct Net {
    layers: Vec<Linear>,
    tanh_out: bool,
}

impl Net {
    fn new(vb: VarBuilder, sizes: &[usize], tanh_out: bool) -> Res<Self> {
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| candle_nn::linear(w[0], w[1], vb.pp(format!("l{i}"))))
            .collect::<Res<Vec<_>>>()?;
        Ok(Self { layers, tanh_out })
    }
}

impl Module for Net {
    fn forward(&self, x: &Tensor) -> Res<Tensor> {
        let n = self.layers.len();
        let mut h = x.clone();
        for (i, l) in self.layers.iter().enumerate() {
            h = l.forward(&h)?;
            if i + 1 < n {
                h = h.relu()?;
            } else if self.tanh_out {
                h = h.tanh()?;
            }
        }
        Ok(h)
    }
}

/// Sorted (name, var) pairs of a VarMap.
fn vars_sorted(vm: &VarMap) -> Vec<(String, Var)> {
    let mut v: Vec<_> = vm.data().lock().unwrap().iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// (target, source) pairs, targets set equal to their sources.
fn target_pairs(target: &VarMap, source: &VarMap) -> Res<Vec<(Var, Var)>> {
    let (t, s) = (vars_sorted(target), vars_sorted(source));
    assert_eq!(t.len(), s.len());
    t.into_iter()
        .zip(s)
        .map(|((tn, tv), (sn, sv))| {
            assert_eq!(tn, sn);
            tv.set(sv.as_tensor())?;
            Ok((tv, sv))
        })
        .collect()
}

struct CandleTd3 {
    dev: Device,
    buffer: Tensor,
    mean: Tensor,
    std: Tensor,
    actor: Net,
    actor_t: Net,
    q1: Net,
    q2: Net,
    q1_t: Net,
    q2_t: Net,
    opt_a: AdamW,
    opt_c: AdamW,
    targets: Vec<(Var, Var)>,
    batch: usize,
    rng: gnc::rng::Rng,
    /// Seconds per phase: sample+target, critic fwd+bwd, critic Adam, actor fwd+bwd, actor Adam, soft.
    phase: [f64; 6],
}

const GAMMA: f64 = 0.99;
const TAU: f64 = 0.005;

impl CandleTd3 {
    fn new(hidden: usize, batch: usize, data: &[[f32; 21]]) -> Res<Self> {
        let dev = Device::Cpu;
        let flat: Vec<f32> = data.iter().flatten().copied().collect();
        let buffer = Tensor::from_vec(flat, (data.len(), 21), &dev)?;
        // Observation normalisation from the data's statistics (ours keeps running ones).
        let obs = buffer.narrow(1, 0, NO)?;
        let mean = obs.mean_keepdim(0)?;
        let std = obs.broadcast_sub(&mean)?.sqr()?.mean_keepdim(0)?.sqrt()?.maximum(1e-2)?;

        let a_sizes = [NO, hidden, hidden, NA];
        let c_sizes = [NO + NA, hidden, hidden, 1];
        let (vm_a, vm_at, vm_c, vm_ct) = (VarMap::new(), VarMap::new(), VarMap::new(), VarMap::new());
        let vb = |vm: &VarMap| VarBuilder::from_varmap(vm, DType::F32, &dev);
        let actor = Net::new(vb(&vm_a), &a_sizes, true)?;
        let actor_t = Net::new(vb(&vm_at), &a_sizes, true)?;
        let q1 = Net::new(vb(&vm_c).pp("q1"), &c_sizes, false)?;
        let q2 = Net::new(vb(&vm_c).pp("q2"), &c_sizes, false)?;
        let q1_t = Net::new(vb(&vm_ct).pp("q1"), &c_sizes, false)?;
        let q2_t = Net::new(vb(&vm_ct).pp("q2"), &c_sizes, false)?;
        let mut targets = target_pairs(&vm_at, &vm_a)?;
        targets.extend(target_pairs(&vm_ct, &vm_c)?);
        let adam = ParamsAdamW { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps: 1e-8, weight_decay: 0.0 };
        let opt_a = AdamW::new(vm_a.all_vars(), adam.clone())?;
        let opt_c = AdamW::new(vm_c.all_vars(), adam)?;
        Ok(Self {
            dev,
            buffer,
            mean,
            std,
            actor,
            actor_t,
            q1,
            q2,
            q1_t,
            q2_t,
            opt_a,
            opt_c,
            targets,
            batch,
            rng: gnc::rng::stream(0, "candle.train"),
            phase: [0.0; 6],
        })
    }

    fn norm(&self, x: &Tensor) -> Res<Tensor> {
        x.broadcast_sub(&self.mean)?.broadcast_div(&self.std)?.clamp(-10f32, 10f32)
    }

    /// One TD3 step: both critics (one summed loss, one Adam step), the actor, the targets.
    /// Returns the first critic's MSE.
    fn update(&mut self) -> Res<f32> {
        let b = self.batch;
        let mut t = Instant::now();
        let mut lap = |phase: &mut [f64; 6], i: usize| {
            let now = Instant::now();
            phase[i] += (now - t).as_secs_f64();
            t = now;
        };
        let idx: Vec<u32> = (0..b).map(|_| self.rng.random_range(0..FILL as u32)).collect();
        let idx = Tensor::from_vec(idx, b, &self.dev)?;
        let rows = self.buffer.index_select(&idx, 0)?;
        let s = self.norm(&rows.narrow(1, 0, NO)?)?;
        let a = rows.narrow(1, NO, NA)?;
        let r = rows.narrow(1, 11, 1)?;
        let s2 = self.norm(&rows.narrow(1, 12, NO)?)?;
        let notdone_g = rows.narrow(1, 20, 1)?.affine(-GAMMA, GAMMA)?;

        // y = r + γ(1 − d)·min_i Q'_i(s′, clip(μ'(s′) + clip(ε)))
        let eps = Tensor::randn(0f32, 0.2, (b, NA), &self.dev)?.clamp(-0.5f32, 0.5f32)?;
        let a2 = (self.actor_t.forward(&s2)? + eps)?.clamp(-1f32, 1f32)?;
        let sa2 = Tensor::cat(&[&s2, &a2], D::Minus1)?;
        let qmin = self.q1_t.forward(&sa2)?.minimum(&self.q2_t.forward(&sa2)?)?;
        let y = (r + (notdone_g * qmin)?)?.detach();
        lap(&mut self.phase, 0);

        let sa = Tensor::cat(&[&s, &a], D::Minus1)?;
        let l1 = candle_nn::loss::mse(&self.q1.forward(&sa)?, &y)?;
        let l2 = candle_nn::loss::mse(&self.q2.forward(&sa)?, &y)?;
        let grads = (&l1 + l2)?.backward()?;
        lap(&mut self.phase, 1);
        self.opt_c.step(&grads)?;
        lap(&mut self.phase, 2);

        let pi = self.actor.forward(&s)?;
        let q = self.q1.forward(&Tensor::cat(&[&s, &pi], D::Minus1)?)?;
        let grads = q.mean_all()?.neg()?.backward()?;
        lap(&mut self.phase, 3);
        self.opt_a.step(&grads)?;
        lap(&mut self.phase, 4);

        for (tv, sv) in &self.targets {
            tv.set(&((tv.as_tensor() * (1.0 - TAU))? + (sv.as_tensor() * TAU)?)?)?;
        }
        lap(&mut self.phase, 5);
        l1.to_scalar::<f32>()
    }
}

// ---------------------------------------------------------------- bench

fn bench(n: usize, hidden: usize, batch: usize) -> Res<()> {
    let data = transitions();
    let mut ours = our_agent(hidden, batch, &data);
    let mut cand = CandleTd3::new(hidden, batch, &data)?;
    let warm = 30;
    for _ in 0..warm {
        ours.update();
        cand.update()?;
    }
    cand.phase = [0.0; 6];
    let (mut so, mut sc) = (Samples::default(), Samples::default());
    // Interleaved blocks so that both see the same background load.
    let block = 20;
    let (mut lo, mut lc) = (0.0, 0.0);
    while so.wall.len() < n {
        for _ in 0..block {
            lc = sc.time(|| cand.update())?;
        }
        for _ in 0..block {
            lo = so.time(|| ours.update().critic_loss);
        }
    }
    let k = sc.wall.len() as f64;
    let ph = cand.phase.map(|s| s / k * 1e6);
    println!(
        "size {hidden}-{hidden} batch {batch}: {} updates each (after {warm} warm-up), threads in process {}",
        so.wall.len(),
        n_threads()
    );
    for (name, s) in [("candle", &sc), ("ours", &so)] {
        println!(
            "  {name:6} wall µs: median {:8.1}  p10 {:8.1}  p90 {:8.1} | thread-CPU µs: median {:8.1}  p10 {:8.1} | minor faults/update {:.1}",
            quantile(&s.wall, 0.5),
            quantile(&s.wall, 0.1),
            quantile(&s.wall, 0.9),
            quantile(&s.cpu, 0.5),
            quantile(&s.cpu, 0.1),
            s.faults as f64 / s.wall.len() as f64,
        );
    }
    println!(
        "  ratio candle/ours: wall median {:.2}, thread-CPU median {:.2}",
        quantile(&sc.wall, 0.5) / quantile(&so.wall, 0.5),
        quantile(&sc.cpu, 0.5) / quantile(&so.cpu, 0.5)
    );
    println!(
        "  candle mean phases µs: sample+target {:.0}, critic fwd+bwd {:.0}, critic AdamW {:.0}, actor fwd+bwd {:.0}, actor AdamW {:.0}, soft update {:.0}",
        ph[0], ph[1], ph[2], ph[3], ph[4], ph[5]
    );
    println!("  last critic loss: candle {lc:.4}, ours {lo:.4}");
    Ok(())
}

// ---------------------------------------------------------------- gradient check

/// Candle's forward of our layout: W (out × in) then bias per layer, as Vars in `dtype`.
fn candle_grads(
    m: &Mlp,
    p: &[f32],
    x: &[f32],
    c: &[f32],
    batch: usize,
    dtype: DType,
) -> Res<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let dev = Device::Cpu;
    let sizes = m.sizes();
    let mut off = 0;
    let mut ws = Vec::new();
    for l in 0..sizes.len() - 1 {
        let (ni, no) = (sizes[l], sizes[l + 1]);
        let w = Tensor::from_slice(&p[off..off + no * ni], (no, ni), &dev)?.to_dtype(dtype)?;
        off += no * ni;
        let b = Tensor::from_slice(&p[off..off + no], no, &dev)?.to_dtype(dtype)?;
        off += no;
        ws.push((Var::from_tensor(&w)?, Var::from_tensor(&b)?));
    }
    assert_eq!(off, p.len());
    let xv = Var::from_tensor(&Tensor::from_slice(x, (batch, sizes[0]), &dev)?.to_dtype(dtype)?)?;
    let cv = Tensor::from_slice(c, (batch, m.output()), &dev)?.to_dtype(dtype)?;
    let mut h = xv.as_tensor().clone();
    for ((w, b), act) in ws.iter().zip(m.activations()) {
        h = Linear::new(w.as_tensor().clone(), Some(b.as_tensor().clone())).forward(&h)?;
        h = match act {
            Activation::Identity => h,
            Activation::Relu => h.relu()?,
            Activation::Tanh => h.tanh()?,
            Activation::Sigmoid => candle_nn::ops::sigmoid(&h)?,
        };
    }
    let y: Vec<f64> = h.flatten_all()?.to_dtype(DType::F64)?.to_vec1()?;
    let loss = (h * cv)?.sum_all()?;
    let g = loss.backward()?;
    let flat = |t: &Tensor| -> Res<Vec<f64>> {
        g.get(t).expect("gradient present").flatten_all()?.to_dtype(DType::F64)?.to_vec1()
    };
    let mut gp = Vec::with_capacity(p.len());
    for (w, b) in &ws {
        gp.extend(flat(w.as_tensor())?);
        gp.extend(flat(b.as_tensor())?);
    }
    Ok((gp, flat(xv.as_tensor())?, y))
}

/// max |a − b|, max |b|, ‖a − b‖₂ / ‖b‖₂.
fn err(a: &[f64], b: &[f64]) -> (f64, f64, f64) {
    assert_eq!(a.len(), b.len());
    let mx = a.iter().zip(b).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let sc = b.iter().map(|b| b.abs()).fold(0.0, f64::max);
    let d2: f64 = a.iter().zip(b).map(|(a, b)| (a - b).powi(2)).sum();
    let b2: f64 = b.iter().map(|b| b * b).sum();
    (mx, sc, (d2 / b2).sqrt())
}

fn grad_case(sizes: &[usize], acts: &[Activation], seed: u64) -> Res<()> {
    let m = Mlp::new(sizes, acts);
    let mut rng = gnc::rng::stream(seed, "candle-check.grad");
    let p = m.init(&mut rng, 0.5);
    let batch = 16;
    let x: Vec<f32> = (0..batch * m.input()).map(|_| rng.random_range(-1.0..1.0)).collect();
    let c: Vec<f32> = (0..batch * m.output()).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut tape = Tape::default();
    m.forward(&p, &x, batch, &mut tape);
    let y_ours: Vec<f64> = tape.output().iter().map(|&v| f64::from(v)).collect();
    let mut grad = vec![0.0f32; p.len()];
    let mut dx = vec![0.0f32; x.len()];
    m.backward(&p, &mut tape, &c, Some(&mut grad), Some(&mut dx));
    let grad: Vec<f64> = grad.iter().map(|&v| f64::from(v)).collect();
    let dx: Vec<f64> = dx.iter().map(|&v| f64::from(v)).collect();
    let (g32, dx32, y32) = candle_grads(&m, &p, &x, &c, batch, DType::F32)?;
    let (g64, dx64, y64) = candle_grads(&m, &p, &x, &c, batch, DType::F64)?;
    println!("Mlp {sizes:?} {acts:?}, batch {batch}, {} params, L = Σ c⊙y", p.len());
    let show = |what: &str, a: &[f64], b: &[f64]| {
        let (mx, sc, rel) = err(a, b);
        println!(
            "  {what:32} max|Δ| {mx:.3e}   max|Δ|/max|ref| {:.3e}   ‖Δ‖/‖ref‖ {rel:.3e}   (max|ref| {sc:.3e})",
            mx / sc
        );
    };
    show("y      ours vs candle-f32", &y_ours, &y32);
    show("dL/dp  ours vs candle-f32", &grad, &g32);
    show("dL/dx  ours vs candle-f32", &dx, &dx32);
    show("dL/dp  ours vs candle-f64", &grad, &g64);
    show("dL/dx  ours vs candle-f64", &dx, &dx64);
    show("dL/dp  candle-f32 vs candle-f64", &g32, &g64);
    show("dL/dx  candle-f32 vs candle-f64", &dx32, &dx64);
    let _ = y64;
    Ok(())
}

// ---------------------------------------------------------------- main

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    println!(
        "candle-core 0.11.1 CPU; avx {}, RAYON_NUM_THREADS={:?}, CANDLE_NUM_THREADS={:?}, candle get_num_threads() = {}",
        candle_core::utils::with_avx(),
        std::env::var("RAYON_NUM_THREADS").ok(),
        std::env::var("CANDLE_NUM_THREADS").ok(),
        candle_core::utils::get_num_threads()
    );
    match args.first().map(String::as_str) {
        Some("grad") => {
            use Activation::*;
            grad_case(&[11, 32, 24, 1], &[Relu, Tanh, Identity], 1)?;
            grad_case(&[8, 32, 3], &[Sigmoid, Tanh], 2)?;
        }
        Some("bench") => {
            let n = args.get(1).map_or(300, |s| s.parse().expect("N"));
            if let (Some(h), Some(b)) = (args.get(2), args.get(3)) {
                bench(n, h.parse().expect("H"), b.parse().expect("BATCH"))?;
            } else {
                for (h, b) in [(256, 256), (128, 128), (64, 128)] {
                    bench(n, h, b)?;
                }
            }
        }
        _ => eprintln!("usage: candle-check grad | bench [N [H BATCH]]"),
    }
    Ok(())
}
