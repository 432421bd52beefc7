//! The whole training state in one file: networks, targets, optimiser moments, replay buffer,
//! random stream, noise process, normaliser and the caller's own counters.
//!
//! Layout: the magic line `gnc-rl checkpoint 1\n`, the header's length (u64, little endian),
//! the header (JSON: settings, sizes, counters, the RNG's seed, stream and position, the
//! caller's state), then little-endian sections: every f32 array of the networks and
//! optimisers, the held part of the replay buffer, and the f64 state (normaliser, noise) as
//! raw bits, so a resumed run continues bit for bit.

use super::agent::Agent;
use super::settings::AgentSettings;
use crate::RlError;
use rand::SeedableRng as _;
use serde::{Deserialize, Serialize};
use std::path::Path;

const MAGIC: &[u8] = b"gnc-rl checkpoint 1\n";

#[derive(Serialize, Deserialize)]
struct Header {
    settings: AgentSettings,
    n_obs: usize,
    n_act: usize,
    steps: u64,
    updates: u64,
    replay_len: usize,
    replay_next: usize,
    norm_count: u64,
    adam_steps: Vec<u64>,
    rng_seed: Vec<u8>,
    rng_stream: u64,
    /// The RNG's word position (a u128, as a decimal string).
    rng_word_pos: String,
    user: serde_json::Value,
}

/// FNV-1a 64-bit checksums of a training state's parts (for comparing runs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Checksums {
    /// Networks, targets and optimiser moments.
    pub params: u64,
    /// The replay buffer's held transitions and cursor.
    pub replay: u64,
    /// The random stream's state.
    pub rng: u64,
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= u64::from(b);
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

fn put_f32(out: &mut Vec<u8>, v: &[f32]) {
    v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
}

fn put_f64(out: &mut Vec<u8>, v: &[f64]) {
    v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
}

impl Agent {
    fn param_arrays(&self) -> Vec<&[f32]> {
        let mut v: Vec<&[f32]> = vec![&self.pa, &self.pa_target, &self.opt_a.m, &self.opt_a.v];
        for c in &self.critics {
            v.extend([c.p.as_slice(), &c.target, &c.opt.m, &c.opt.v]);
        }
        v
    }
    fn param_arrays_mut(&mut self) -> Vec<&mut Vec<f32>> {
        let mut v: Vec<&mut Vec<f32>> =
            vec![&mut self.pa, &mut self.pa_target, &mut self.opt_a.m, &mut self.opt_a.v];
        for c in &mut self.critics {
            v.extend([&mut c.p, &mut c.target, &mut c.opt.m, &mut c.opt.v]);
        }
        v
    }
    fn replay_rows(&self) -> [(usize, &[f32]); 5] {
        let (len, _) = self.replay.cursor();
        let (no, na) = (self.n_obs, self.n_act);
        [
            (no, &self.replay.obs[..len * no]),
            (na, &self.replay.act[..len * na]),
            (1, &self.replay.rew[..len]),
            (no, &self.replay.next_obs[..len * no]),
            (1, &self.replay.done[..len]),
        ]
    }
    fn f64_state(&self) -> Vec<f64> {
        let mut v = self.norm.mean().to_vec();
        v.extend_from_slice(self.norm.m2());
        v.extend_from_slice(self.noise.state());
        v
    }

    /// Checksums of the parameters, the replay buffer and the random stream.
    pub fn checksums(&self) -> Checksums {
        let mut c = Checksums {
            params: 0xcbf2_9ce4_8422_2325,
            replay: 0xcbf2_9ce4_8422_2325,
            rng: 0xcbf2_9ce4_8422_2325,
        };
        let mut buf = Vec::new();
        for a in self.param_arrays() {
            buf.clear();
            put_f32(&mut buf, a);
            fnv(&mut c.params, &buf);
        }
        for (_, a) in self.replay_rows() {
            buf.clear();
            put_f32(&mut buf, a);
            fnv(&mut c.replay, &buf);
        }
        let (len, next) = self.replay.cursor();
        fnv(&mut c.replay, &(len as u64).to_le_bytes());
        fnv(&mut c.replay, &(next as u64).to_le_bytes());
        fnv(&mut c.rng, &self.rng.get_seed());
        fnv(&mut c.rng, &self.rng.get_stream().to_le_bytes());
        fnv(&mut c.rng, &self.rng.get_word_pos().to_le_bytes());
        c
    }

    /// The training state as bytes, with the caller's `user` state in the header.
    pub fn checkpoint_bytes(&self, user: serde_json::Value) -> Vec<u8> {
        let (len, next) = self.replay.cursor();
        let mut adam_steps = vec![self.opt_a.t];
        adam_steps.extend(self.critics.iter().map(|c| c.opt.t));
        let header = Header {
            settings: self.settings.clone(),
            n_obs: self.n_obs,
            n_act: self.n_act,
            steps: self.steps,
            updates: self.updates,
            replay_len: len,
            replay_next: next,
            norm_count: self.norm.count(),
            adam_steps,
            rng_seed: self.rng.get_seed().to_vec(),
            rng_stream: self.rng.get_stream(),
            rng_word_pos: self.rng.get_word_pos().to_string(),
            user,
        };
        let h = serde_json::to_vec(&header).expect("the header serialises");
        let mut out = Vec::with_capacity(
            MAGIC.len() + 8 + h.len() + 4 * self.replay.capacity() * (2 * self.n_obs + self.n_act + 2),
        );
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(h.len() as u64).to_le_bytes());
        out.extend_from_slice(&h);
        for a in self.param_arrays() {
            put_f32(&mut out, a);
        }
        for (_, a) in self.replay_rows() {
            put_f32(&mut out, a);
        }
        put_f64(&mut out, &self.f64_state());
        out
    }

    /// Write the training state to `path` atomically.
    ///
    /// # Errors
    /// Writing failed.
    pub fn save_checkpoint(&self, path: &Path, user: serde_json::Value) -> Result<(), RlError> {
        write_atomic(path, &self.checkpoint_bytes(user))
    }

    /// Read a training state written by [`save_checkpoint`](Self::save_checkpoint); returns the
    /// agent and the caller's state.
    ///
    /// # Errors
    /// The file cannot be read, is not a checkpoint, or is truncated.
    pub fn load_checkpoint(path: &Path) -> Result<(Self, serde_json::Value), RlError> {
        let bytes =
            std::fs::read(path).map_err(|source| RlError::Io { path: path.display().to_string(), source })?;
        Self::from_checkpoint_bytes(&bytes)
            .map_err(|msg| RlError::Format { path: path.display().to_string(), msg })
    }

    /// Parse checkpoint bytes.
    ///
    /// # Errors
    /// Not a checkpoint, or truncated.
    pub fn from_checkpoint_bytes(bytes: &[u8]) -> Result<(Self, serde_json::Value), String> {
        let rest = bytes.strip_prefix(MAGIC).ok_or("not a gnc-rl checkpoint (bad magic line)")?;
        let (hl, rest) = rest.split_at_checked(8).ok_or("truncated header length")?;
        let hl = u64::from_le_bytes(hl.try_into().expect("8 bytes")) as usize;
        let (h, mut rest) = rest.split_at_checked(hl).ok_or("truncated header")?;
        let h: Header = serde_json::from_slice(h).map_err(|e| format!("header: {e}"))?;
        let mut agent = Agent::new(h.n_obs, h.n_act, h.settings).map_err(|e| e.to_string())?;
        if h.replay_len > agent.replay.capacity() || h.adam_steps.len() != 1 + agent.critics.len() {
            return Err("header does not fit the settings".into());
        }
        let mut take = |n: usize, what: &str| -> Result<Vec<u8>, String> {
            let (a, b) = rest.split_at_checked(n).ok_or_else(|| format!("truncated at {what}"))?;
            rest = b;
            Ok(a.to_vec())
        };
        let f32s = |b: Vec<u8>| -> Vec<f32> {
            b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4"))).collect()
        };
        for a in agent.param_arrays_mut() {
            let n = a.len();
            *a = f32s(take(4 * n, "parameters")?);
        }
        agent.replay.set_cursor(h.replay_len, h.replay_next);
        let (len, no, na) = (h.replay_len, h.n_obs, h.n_act);
        let r = &mut agent.replay;
        r.obs[..len * no].copy_from_slice(&f32s(take(4 * len * no, "replay")?));
        r.act[..len * na].copy_from_slice(&f32s(take(4 * len * na, "replay")?));
        r.rew[..len].copy_from_slice(&f32s(take(4 * len, "replay")?));
        r.next_obs[..len * no].copy_from_slice(&f32s(take(4 * len * no, "replay")?));
        r.done[..len].copy_from_slice(&f32s(take(4 * len, "replay")?));
        let n64 = 2 * no + agent.noise.state().len();
        let f: Vec<f64> = take(8 * n64, "f64 state")?
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8")))
            .collect();
        if !rest.is_empty() {
            return Err(format!("{} trailing bytes", rest.len()));
        }
        agent.norm.restore(h.norm_count, &f[..no], &f[no..2 * no]);
        agent.noise.set_state(&f[2 * no..]);
        agent.steps = h.steps;
        agent.updates = h.updates;
        agent.opt_a.t = h.adam_steps[0];
        for (c, t) in agent.critics.iter_mut().zip(&h.adam_steps[1..]) {
            c.opt.t = *t;
        }
        let seed: [u8; 32] = h.rng_seed.as_slice().try_into().map_err(|_| "rng seed is not 32 bytes")?;
        agent.rng = gnc::rng::Rng::from_seed(seed);
        agent.rng.set_stream(h.rng_stream);
        agent.rng.set_word_pos(h.rng_word_pos.parse::<u128>().map_err(|e| format!("rng position: {e}"))?);
        Ok((agent, h.user))
    }
}

/// Write `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// reader (or a killed run) never sees half a file.
///
/// # Errors
/// Writing or renaming failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RlError> {
    use std::io::Write;
    let io = |source| RlError::Io { path: path.display().to_string(), source };
    let tmp = path.with_extension(format!("{}.tmp", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io)
}
