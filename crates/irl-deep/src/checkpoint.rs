//! Checkpoints: what the rest of a run depends on, so that a killed run can go on.
//!
//! A run's future is its parameters, its optimisers' moments, its random streams (the seed,
//! stream and position of each ChaCha8), its running statistics, its environments' states and
//! where it is in its loop. Each part writes its own keys into a [`State`]; the loop writes the
//! whole as one `.npz`, atomically (a kill leaves the last checkpoint whole), every few updates.
//! A resumed run rebuilds itself from its settings as a fresh one would, loads every part
//! back and goes on, so it ends with the same bytes as a run never stopped.
//!
//! What a checkpoint was made by (the settings, the seed, the data, as text) is stored with
//! it and must match on resume: a checkpoint of another run is refused, not continued.
//! Floats are stored bit for bit (f64), counters and generators as int64 words.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ndarray::Array1;
use rand_chacha::ChaCha8Rng;

use irl::io::{NpzIn, write_npz};
use irl::{Error, Result};

/// Named arrays of a run's state, as written to and read from a checkpoint file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State {
    floats: BTreeMap<String, Vec<f64>>,
    ints: BTreeMap<String, Vec<i64>>,
    /// The file it was read from (for messages).
    origin: Option<PathBuf>,
}

/// Float keys are stored as `f.KEY`, integer ones as `i.KEY`.
const FLOAT: &str = "f.";
const INT: &str = "i.";

impl State {
    /// An empty state.
    pub fn new() -> Self {
        Self::default()
    }

    /// The keys of floats, in order.
    pub fn float_keys(&self) -> Vec<String> {
        self.floats.keys().cloned().collect()
    }

    /// The keys of integers (counters, generators, text), in order.
    pub fn int_keys(&self) -> Vec<String> {
        self.ints.keys().cloned().collect()
    }

    /// Store floats under `key` (replacing any).
    pub fn put(&mut self, key: &str, v: &[f64]) {
        self.floats.insert(key.to_string(), v.to_vec());
    }

    /// Store integers under `key`.
    pub fn put_ints(&mut self, key: &str, v: &[i64]) {
        self.ints.insert(key.to_string(), v.to_vec());
    }

    /// Store unsigned words under `key` (as int64 bit patterns).
    pub fn put_words(&mut self, key: &str, v: &[u64]) {
        self.put_ints(key, &v.iter().map(|&w| w as i64).collect::<Vec<_>>());
    }

    /// Store one counter under `key`.
    pub fn put_count(&mut self, key: &str, v: u64) {
        self.put_words(key, &[v]);
    }

    /// Store a generator's whole state under `key`.
    pub fn put_rng(&mut self, key: &str, rng: &ChaCha8Rng) {
        self.put_words(key, &irl_gym::rng_words(rng));
    }

    /// Store text under `key` (as UTF-8 bytes).
    pub fn put_text(&mut self, key: &str, s: &str) {
        self.put_ints(key, &s.bytes().map(i64::from).collect::<Vec<_>>());
    }

    fn err(&self, key: &str, msg: impl std::fmt::Display) -> Error {
        let file = self
            .origin
            .as_ref()
            .map_or("checkpoint".to_string(), |p| p.display().to_string());
        Error::invalid(format!("{file}: key `{key}`: {msg}"))
    }

    /// Whether floats are stored under `key`.
    pub fn has(&self, key: &str) -> bool {
        self.floats.contains_key(key)
    }

    /// The floats under `key`, of any length.
    pub fn floats_any(&self, key: &str) -> Result<&[f64]> {
        self.floats
            .get(key)
            .map(Vec::as_slice)
            .ok_or_else(|| self.err(key, "missing (not a checkpoint of this kind of run)"))
    }

    /// The `len` floats under `key`.
    pub fn floats(&self, key: &str, len: usize) -> Result<&[f64]> {
        let v = self.floats_any(key)?;
        if v.len() != len {
            return Err(self.err(key, format!("expected {len} values, found {}", v.len())));
        }
        Ok(v)
    }

    /// The one float under `key`.
    pub fn float(&self, key: &str) -> Result<f64> {
        Ok(self.floats(key, 1)?[0])
    }

    /// `len` floats under `key`, every one finite.
    pub fn finite(&self, key: &str, len: usize) -> Result<&[f64]> {
        let v = self.floats(key, len)?;
        if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(self.err(key, format!("entry {i} is {x}, expected a finite number")));
        }
        Ok(v)
    }

    /// The integers under `key`, of any length.
    pub fn ints_any(&self, key: &str) -> Result<&[i64]> {
        self.ints
            .get(key)
            .map(Vec::as_slice)
            .ok_or_else(|| self.err(key, "missing (not a checkpoint of this kind of run)"))
    }

    /// The words under `key`, of any length.
    pub fn words_any(&self, key: &str) -> Result<Vec<u64>> {
        Ok(self.ints_any(key)?.iter().map(|&v| v as u64).collect())
    }

    /// The one counter under `key`, at most `max`.
    pub fn count(&self, key: &str, max: u64) -> Result<u64> {
        let v = self.ints_any(key)?;
        match v {
            [c] if *c >= 0 && *c as u64 <= max => Ok(*c as u64),
            _ => Err(self.err(key, format!("expected one count in 0..={max}, found {v:?}"))),
        }
    }

    /// The generator under `key`.
    pub fn rng(&self, key: &str) -> Result<ChaCha8Rng> {
        let w = self.words_any(key)?;
        let w: [u64; 7] = w
            .try_into()
            .map_err(|w: Vec<u64>| self.err(key, format!("expected 7 words, found {}", w.len())))?;
        Ok(irl_gym::rng_from_words(&w))
    }

    /// The text under `key`.
    pub fn text(&self, key: &str) -> Result<String> {
        let b: Option<Vec<u8>> = self
            .ints_any(key)?
            .iter()
            .map(|&b| u8::try_from(b).ok())
            .collect();
        b.and_then(|b| String::from_utf8(b).ok())
            .ok_or_else(|| self.err(key, "expected UTF-8 text"))
    }

    /// Write as one `.npz` at `path`, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_npz(path, |out| {
            for (k, v) in &self.floats {
                out.add(&format!("{FLOAT}{k}"), &Array1::from(v.clone()))?;
            }
            for (k, v) in &self.ints {
                out.add(&format!("{INT}{k}"), &Array1::from(v.clone()))?;
            }
            Ok(())
        })
    }

    /// Read a [`State::write`] file.
    pub fn read(path: &Path) -> Result<State> {
        let mut f = NpzIn::open(path)?;
        let mut s = State {
            origin: Some(path.to_path_buf()),
            ..State::default()
        };
        for name in f.names().to_vec() {
            if let Some(k) = name.strip_prefix(FLOAT) {
                let v = f.float_array::<ndarray::Ix1>(&name)?;
                s.floats.insert(k.to_string(), v.to_vec());
            } else if let Some(k) = name.strip_prefix(INT) {
                let v = f.i64_array::<ndarray::Ix1>(&name)?;
                s.ints.insert(k.to_string(), v.to_vec());
            } else {
                return Err(f.err(&name, "not a checkpoint key (expected f.… or i.…)"));
            }
        }
        Ok(s)
    }
}

/// Where and how often a run saves itself, and whether it starts from its last save.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The directory (created if missing); the state is `DIR/checkpoint.npz`.
    pub dir: PathBuf,
    /// Save after every this many updates (≥ 1).
    pub every: u64,
    /// Start from the directory's checkpoint instead of from scratch.
    pub resume: bool,
}

impl Checkpoint {
    /// The checkpoint file.
    pub fn path(&self) -> PathBuf {
        self.dir.join("checkpoint.npz")
    }

    /// Check the settings.
    pub fn validate(&self) -> Result<()> {
        if self.every == 0 {
            return Err(Error::invalid(
                "checkpoint every 0 updates: expected at least 1",
            ));
        }
        Ok(())
    }

    /// The state to go on from (with `resume`), after checking it was made by a run of the
    /// same `made_by` (settings, seed, data); `None` without `resume`.
    pub fn load(&self, made_by: &str) -> Result<Option<State>> {
        self.validate()?;
        if !self.resume {
            return Ok(None);
        }
        let path = self.path();
        if !path.exists() {
            return Err(Error::invalid(format!(
                "{}: no checkpoint to resume from ({} does not exist)",
                self.dir.display(),
                path.display()
            )));
        }
        let s = State::read(&path)?;
        let theirs = s.text("made_by")?;
        if theirs != made_by {
            let line = theirs
                .lines()
                .zip(made_by.lines())
                .find(|(a, b)| a != b)
                .map_or(String::new(), |(a, b)| {
                    format!(": it has `{a}`, this run `{b}`")
                });
            return Err(Error::invalid(format!(
                "{}: made by a run with other settings, seed or data{line}",
                path.display()
            )));
        }
        Ok(Some(s))
    }

    /// [`Checkpoint::load`] of an optional checkpoint: the state to go on from, if any.
    pub fn resume(checkpoint: Option<&Checkpoint>, made_by: &str) -> Result<Option<State>> {
        checkpoint.map_or(Ok(None), |c| c.load(made_by))
    }

    /// Whether to save after `done` of `total` updates (not after the last: the run's own
    /// outputs follow it).
    pub fn due(&self, done: u64, total: u64) -> bool {
        done < total && done.is_multiple_of(self.every.max(1))
    }

    /// Save `state`, made by `made_by`, atomically.
    pub fn save(&self, mut state: State, made_by: &str) -> Result<()> {
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        state.put_text("made_by", made_by);
        state.write(&self.path())
    }
}

/// A part of a run that saves and loads its own keys (all under `key.`) of a [`State`].
///
/// `load` goes into a part built from the same settings as the saved one; a key missing or
/// of the wrong size is an error naming the file and the key, and leaves the part unusable
/// (the run stops).
pub trait Stateful {
    /// Write this part's state under `key`.
    fn save_state(&self, key: &str, s: &mut State);
    /// Read it back from `s`.
    fn load_state(&mut self, key: &str, s: &State) -> Result<()>;
}

impl Stateful for crate::nn::Mlp {
    fn save_state(&self, key: &str, s: &mut State) {
        s.put(key, self.params());
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        let p = s.finite(key, self.n_params())?;
        self.set_params(p);
        Ok(())
    }
}

impl Stateful for crate::policy::Policy {
    fn save_state(&self, key: &str, s: &mut State) {
        s.put(key, &self.params());
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        let p = s.finite(key, self.n_params())?.to_vec();
        self.set_params(&p);
        Ok(())
    }
}

impl Stateful for crate::policy::ValueNet {
    fn save_state(&self, key: &str, s: &mut State) {
        self.net.save_state(key, s);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        self.net.load_state(key, s)
    }
}

/// Running moments (mean, variance and count) under `key`.
fn save_moments(key: &str, s: &mut State, mean: &[f64], var: &[f64], count: f64) {
    s.put(&format!("{key}.mean"), mean);
    s.put(&format!("{key}.var"), var);
    s.put(&format!("{key}.count"), &[count]);
}

/// [`save_moments`]' moments back into `mean`, `var` (their lengths kept) and `count`.
fn load_moments(
    key: &str,
    s: &State,
    mean: &mut Vec<f64>,
    var: &mut Vec<f64>,
    count: &mut f64,
) -> Result<()> {
    let d = mean.len();
    *mean = s.finite(&format!("{key}.mean"), d)?.to_vec();
    *var = s.finite(&format!("{key}.var"), d)?.to_vec();
    *count = s.finite(&format!("{key}.count"), 1)?[0];
    Ok(())
}

impl Stateful for crate::policy::RunningObsNorm {
    fn save_state(&self, key: &str, s: &mut State) {
        save_moments(key, s, &self.mean, &self.var, self.count);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        load_moments(key, s, &mut self.mean, &mut self.var, &mut self.count)
    }
}

impl Stateful for crate::rl::normalize::RunningMeanStd {
    fn save_state(&self, key: &str, s: &mut State) {
        save_moments(key, s, &self.mean, &self.var, self.count);
    }
    fn load_state(&mut self, key: &str, s: &State) -> Result<()> {
        load_moments(key, s, &mut self.mean, &mut self.var, &mut self.count)
    }
}

/// A hash of the bits of `values` (FNV-1a, 64 bits): names the data a run learns from in its
/// [`Checkpoint::load`] text without storing it.
pub fn fingerprint(values: impl IntoIterator<Item = u64>) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for v in values {
        for b in v.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    h
}

/// For tests: a [`Progress`](irl::Progress) that asks to stop once `n` units are done, as a
/// kill at that moment (nothing after the last checkpoint survives).
#[cfg(test)]
pub(crate) struct StopAfter(pub u64, pub std::sync::atomic::AtomicU64);

#[cfg(test)]
impl StopAfter {
    pub(crate) fn new(n: u64) -> Self {
        StopAfter(n, std::sync::atomic::AtomicU64::new(0))
    }
}

#[cfg(test)]
impl irl::Progress for StopAfter {
    fn inc(&self, n: u64) {
        self.1.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    }
    fn interrupted(&self) -> bool {
        self.1.load(std::sync::atomic::Ordering::Relaxed) >= self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn a_state_reads_back_bit_for_bit() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = State::new();
        s.put("x", &[1.5, -0.0, f64::NAN, 1e-310, f64::MAX]);
        s.put_words("w", &[u64::MAX, 0, 1 << 63]);
        s.put_count("k", 17);
        s.put_text("t", "seed 3\nsteps 1e5 ✓");
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        rng.set_stream(5);
        let _: [u64; 3] = rng.random();
        s.put_rng("r", &rng);
        let p = dir.path().join("c.npz");
        s.write(&p).unwrap();
        let b = State::read(&p).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(b.floats("x", 5).unwrap()),
            bits(s.floats("x", 5).unwrap())
        );
        assert_eq!(b.words_any("w").unwrap(), vec![u64::MAX, 0, 1 << 63]);
        assert_eq!(b.count("k", 100).unwrap(), 17);
        assert_eq!(b.text("t").unwrap(), "seed 3\nsteps 1e5 ✓");
        let mut back = b.rng("r").unwrap();
        let (x, y): (u64, u64) = (rng.random(), back.random());
        assert_eq!(x, y);
        // Wrong lengths, missing keys and non-finite values are named.
        let e = b.floats("x", 4).unwrap_err().to_string();
        assert!(
            e.contains("c.npz: key `x`: expected 4 values, found 5"),
            "{e}"
        );
        assert!(
            b.finite("x", 5)
                .unwrap_err()
                .to_string()
                .contains("entry 2 is NaN")
        );
        assert!(
            b.floats("nope", 1)
                .unwrap_err()
                .to_string()
                .contains("missing")
        );
        assert!(b.count("k", 3).is_err());
    }

    #[test]
    fn resume_checks_what_made_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let c = Checkpoint {
            dir: dir.path().join("d"),
            every: 2,
            resume: true,
        };
        let e = c.load("a").unwrap_err().to_string();
        assert!(e.contains("no checkpoint to resume from"), "{e}");
        let mut s = State::new();
        s.put("x", &[1.0]);
        c.save(s, "env CartPole-v1\nseed 0").unwrap();
        assert_eq!(
            c.load("env CartPole-v1\nseed 0")
                .unwrap()
                .unwrap()
                .float("x")
                .unwrap(),
            1.0
        );
        let e = c.load("env CartPole-v1\nseed 1").unwrap_err().to_string();
        assert!(e.contains("it has `seed 0`, this run `seed 1`"), "{e}");
        let fresh = Checkpoint {
            resume: false,
            ..c.clone()
        };
        assert_eq!(fresh.load("other").unwrap(), None);
        assert!(
            (1..=5)
                .map(|k| c.due(k, 5))
                .eq([false, true, false, true, false])
        );
        assert!(Checkpoint { every: 0, ..c }.validate().is_err());
    }
}
