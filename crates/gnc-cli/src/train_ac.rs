//! `gnc train ddpg|td3`: an actor–critic landing policy trained on starts drawn over the thesis
//! envelope (`gnc_rocket::cases::training_case`), with a held-out check every `--eval-every`
//! steps on 32 starts of another stream (`validation_case`) of the actor and of its target
//! (Polyak-averaged) network that keeps the best policy
//! (`DIR/<algo>.json`; the last one is `DIR/<algo>-last.json`), a checkpoint of the whole
//! training state at the first episode end after every `--checkpoint-steps` steps
//! (`DIR/<algo>.ckpt`, atomic), and `--resume` that continues bit for bit.
//!
//! With `--steps` a run is reproducible from its seed; `--minutes` stops on the clock.

use crate::cmd_train::{TrainArgs, append};
use gnc_rl::td3::episode::{eval_episode, train_episode};
use gnc_rl::td3::{Agent, AgentSettings, Algo, BoxPolicy, action_box};
use gnc_rocket::cases::{MAX_STEPS, training_case, validation_case};
use gnc_rocket::env::{EnvConfig, ObservationMode, RocketEnv, TimeLimit};
use gnc_rocket::params::Preset;
use gnc_rocket::verdict::{StrictVerdict, ThesisVerdict};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::Instant;

/// Held-out starts per check.
const VALIDATION_STARTS: u64 = 32;

/// The loop's own state, saved in the checkpoint's header.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct LoopState {
    episodes: u64,
    /// Environment steps (each decision holds its action for `action_repeat` of them).
    env_steps: u64,
    next_eval: u64,
    next_checkpoint: u64,
    /// Best held-out score so far: (thesis landed, strict landed, −mean final cost).
    best: Option<(u32, u32, f64)>,
    /// (return, landed) of the last 100 episodes.
    recent: VecDeque<(f64, bool)>,
}

fn settings(a: &TrainArgs, algo: Algo) -> Result<AgentSettings, String> {
    let mut s = match &a.config {
        None if algo == Algo::Ddpg => AgentSettings::ddpg_thesis(),
        None => AgentSettings::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            toml::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
    };
    if s.algo != algo {
        return Err(format!("--config: algo = {:?} but the command trains {}", s.algo.name(), algo.name()));
    }
    s.seed = a.seed;
    s.validate().map_err(|e| format!("--config: {e}"))?;
    Ok(s)
}

/// The held-out check: thesis-landed and strict-landed counts and the mean final cost.
fn validate(
    policy: &mut BoxPolicy,
    env: &mut TimeLimit<RocketEnv>,
    seed: u64,
) -> Result<(u32, u32, f64), String> {
    let (mut landed, mut strict, mut cost) = (0, 0, 0.0);
    for k in 0..VALIDATION_STARTS {
        let case = validation_case(seed, k);
        let (_, info) = eval_episode(policy, env, Some(seed.wrapping_add(k)), Some(&case.reset_options()))
            .map_err(|e| format!("held-out start {k}: {e}"))?;
        landed += u32::from(info.thesis_verdict == ThesisVerdict::Landed);
        strict += u32::from(info.strict_verdict == StrictVerdict::Landed);
        cost += info.final_cost / VALIDATION_STARTS as f64;
    }
    Ok((landed, strict, -cost))
}

fn better(a: (u32, u32, f64), b: Option<(u32, u32, f64)>) -> bool {
    b.is_none_or(|b| (a.0, a.1) > (b.0, b.1) || ((a.0, a.1) == (b.0, b.1) && a.2 > b.2))
}

/// Train DDPG or TD3 (`algo`); errors carry the exit code (1 failed, 2 bad arguments).
pub fn train(a: &TrainArgs, algo: Algo) -> Result<(), (i32, String)> {
    let bad = |m: String| (2, m);
    let fail = |m: String| (1, m);
    if a.steps.is_none() && a.minutes.is_none() {
        return Err(bad("train: give --steps N or --minutes M".into()));
    }
    let preset = Preset::parse(&a.preset).map_err(|e| bad(format!("--{e}")))?;
    let cfg = EnvConfig { preset, observation: ObservationMode::Thesis, ..EnvConfig::default() };
    let mut env = TimeLimit::new(RocketEnv::new(cfg.clone()).map_err(|e| bad(e.to_string()))?, MAX_STEPS);
    let mut check_env = TimeLimit::new(RocketEnv::new(cfg).map_err(|e| bad(e.to_string()))?, MAX_STEPS);
    let (low, high) = action_box(&env).map_err(|e| bad(e.to_string()))?;
    let name = algo.name();
    let out = a.out_dir();
    let (ckpt, best_file, last_file) = (
        out.join(format!("{name}.ckpt")),
        out.join(format!("{name}.json")),
        out.join(format!("{name}-last.json")),
    );
    let every_eval = a.eval_every.max(1);
    let every_ckpt = a.checkpoint_steps.max(1);
    let (mut agent, mut st) = if a.resume {
        let (agent, user) = Agent::load_checkpoint(&ckpt).map_err(|e| fail(e.to_string()))?;
        if agent.settings().algo != algo {
            return Err(bad(format!(
                "{}: a {} checkpoint, not {name}",
                ckpt.display(),
                agent.settings().algo.name()
            )));
        }
        let st: LoopState =
            serde_json::from_value(user).map_err(|e| fail(format!("{}: loop state: {e}", ckpt.display())))?;
        (agent, st)
    } else {
        let s = settings(a, algo).map_err(bad)?;
        let agent = Agent::new(8, 3, s).map_err(|e| bad(e.to_string()))?;
        (agent, LoopState { next_eval: every_eval, next_checkpoint: every_ckpt, ..LoopState::default() })
    };
    std::fs::create_dir_all(&out).map_err(|e| fail(format!("{}: {e}", out.display())))?;
    let seed = agent.settings().seed;
    let repeat = agent.settings().action_repeat;
    let provenance = |agent: &Agent, st: &LoopState| {
        serde_json::json!({
            "algo": name, "seed": seed, "preset": a.preset, "env_steps": st.env_steps, "decisions": agent.steps(),
            "episodes": st.episodes, "updates": agent.updates(), "held_out_score": st.best,
            "settings": agent.settings(),
        })
    };
    let target = a.steps.unwrap_or(u64::MAX);
    let bar = indicatif::ProgressBar::new(a.steps.map_or(0, |n| n.saturating_sub(st.env_steps)));
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} steps  {msg}")
            .expect("valid template"),
    );
    let t0 = Instant::now();
    let out_of_time = || a.minutes.is_some_and(|m| t0.elapsed().as_secs_f64() >= 60.0 * m);
    let mut held_out = st.best;
    while st.env_steps < target && !out_of_time() {
        let k = st.episodes;
        let case = training_case(seed, k);
        let (fig, info) = train_episode(
            &mut agent,
            &mut env,
            (&low, &high),
            Some(seed.wrapping_add(k)),
            Some(&case.reset_options()),
        )
        .map_err(|e| fail(format!("episode {k}: {e}")))?;
        st.episodes += 1;
        st.env_steps += fig.steps;
        if st.recent.len() == 100 {
            st.recent.pop_front();
        }
        st.recent.push_back((fig.episode_return, info.thesis_verdict == ThesisVerdict::Landed));
        let n = st.recent.len() as f64;
        let mean_return = st.recent.iter().map(|r| r.0).sum::<f64>() / n;
        let landed = st.recent.iter().filter(|r| r.1).count() as f64 / n;
        bar.inc(fig.steps);
        bar.set_message(format!(
            "ep {} return {mean_return:.1} landed {:.0} % (last {n}); held-out best {}",
            st.episodes,
            100.0 * landed,
            held_out.map_or("—".into(), |b| format!("{}/{VALIDATION_STARTS} ({} strict)", b.0, b.1))
        ));
        if st.env_steps >= st.next_eval {
            st.next_eval = (st.env_steps / every_eval + 1) * every_eval;
            // Both the actor and its Polyak-averaged target are candidates.
            let mut score = (0, 0, f64::NEG_INFINITY);
            for (which, p) in [("actor", agent.policy()), ("target actor", agent.target_policy())] {
                let mut pol = BoxPolicy::new(p, low.clone(), high.clone(), name).with_action_repeat(repeat);
                let s = validate(&mut pol, &mut check_env, seed).map_err(fail)?;
                if better(s, Some(score)) {
                    score = s;
                }
                if better(s, st.best) {
                    st.best = Some(s);
                    held_out = st.best;
                    let mut prov = provenance(&agent, &st);
                    prov["network"] = which.into();
                    pol.save(&best_file, prov).map_err(|e| fail(e.to_string()))?;
                }
            }
            let line = format!(
                "{},{},{mean_return:.3},{landed:.3},{},{},{:.3},{:.1}\n",
                st.env_steps,
                st.episodes,
                score.0,
                score.1,
                -score.2,
                t0.elapsed().as_secs_f64()
            );
            append(
                &out.join("progress.csv"),
                "env_steps,episodes,mean_return_100,landed_100,held_out_landed,held_out_strict,held_out_cost,wall_s\n",
                &line,
            )
            .map_err(fail)?;
        }
        if st.env_steps >= st.next_checkpoint {
            st.next_checkpoint = (st.env_steps / every_ckpt + 1) * every_ckpt;
            let user = serde_json::to_value(&st).expect("loop state serialises");
            agent.save_checkpoint(&ckpt, user).map_err(|e| fail(e.to_string()))?;
        }
    }
    bar.finish();
    let user = serde_json::to_value(&st).expect("loop state serialises");
    agent.save_checkpoint(&ckpt, user).map_err(|e| fail(e.to_string()))?;
    let pol = BoxPolicy::new(agent.policy(), low.clone(), high.clone(), name).with_action_repeat(repeat);
    pol.save(&last_file, provenance(&agent, &st)).map_err(|e| fail(e.to_string()))?;
    if st.best.is_none() {
        pol.save(&best_file, provenance(&agent, &st)).map_err(|e| fail(e.to_string()))?;
    }
    eprintln!(
        "{} steps ({} decisions), {} episodes, {} updates in {:.1} s; best held-out {:?}; policy in {} (gnc eval --controller {name} --policy {})",
        st.env_steps,
        agent.steps(),
        st.episodes,
        agent.updates(),
        t0.elapsed().as_secs_f64(),
        st.best,
        best_file.display(),
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gnc_rl::noise::NoiseKind;

    #[test]
    fn the_shipped_tomls_parse_and_the_ddpg_one_is_the_built_in_thesis_setting() {
        let file: AgentSettings = toml::from_str(include_str!("../policies/ddpg-thesis.toml")).unwrap();
        let built_in = AgentSettings::ddpg_thesis();
        let (
            NoiseKind::OrnsteinUhlenbeck { theta: t1, sigma: s1, dt: d1 },
            NoiseKind::OrnsteinUhlenbeck { theta: t2, sigma: s2, dt: d2 },
        ) = (file.noise, built_in.noise)
        else {
            panic!("both are OU noise");
        };
        // The decimal expansions in the file round to within an ulp or two.
        assert!((t1 - t2).abs() < 1e-15 && (s1 - s2).abs() < 1e-15 && d1 == d2);
        assert_eq!(AgentSettings { noise: built_in.noise, ..file }, built_in);
        let td3: AgentSettings = toml::from_str(include_str!("../policies/td3.toml")).unwrap();
        td3.validate().unwrap();
        assert_eq!(td3.algo, Algo::Td3);
    }
}
