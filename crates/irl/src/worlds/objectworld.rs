//! Objectworld (Levine, Popović & Koltun 2011, "Nonlinear inverse reinforcement learning with
//! Gaussian processes"), built the way their MATLAB IRL toolkit builds it
//! (`objectworldbuild.m`, `objectworldfeatures.m`, `objectworlddefaultparams.m`), because its
//! reward is a nonlinear function of the features that linear IRL cannot represent.
//!
//! What we follow, and where the known implementations differ:
//!
//! - **Grid and actions.** n × n cells (default n = 32), 5 actions: the four moves and stay,
//!   in this crate's order (0 right, 1 down, 2 left, 3 up, 4 stay; the toolkit orders them
//!   stay, +y, +x, −y, −x). A move off the grid stays in place.
//! - **Determinism.** The intended action happens with probability `determinism`; otherwise
//!   one of the *other four* actions happens, each with (1 − determinism) / 4. This is the
//!   toolkit's rule (`eye(5)*determinism + (ones(5)-eye(5))*(1-determinism)/4`). Its default
//!   determinism is 1.0; the paper's experiments use a 30 % chance of a random move, so our
//!   default is 0.7. (Alger's Python re-implementation instead mixes "wind" uniformly over all
//!   five actions, the intended one included.)
//! - **Objects.** C outer and C inner colours (default C = 2; the toolkit's `c1` colours are
//!   drawn as the outline, i.e. outer, `c2` as the fill, inner). Objects are placed in rounds
//!   of two outer colours: each round visits every cell once and, with probability
//!   `placement_prob` (default 0.05; half that in a last round holding a single leftover outer
//!   colour), puts an object in an empty cell, outer colour uniform among the round's colours,
//!   inner colour uniform among all C. With C = 2 this is one pass: each cell holds an object
//!   with probability 0.05, both colours uniform.
//! - **Distances.** Euclidean, between cell centres, to the nearest object with a given outer
//!   or inner colour (the toolkit's `sqrt((cx-x)^2 + (cy-y)^2)`; Alger uses `math.hypot`, also
//!   Euclidean, for the features). When no object has that colour the distance is n√2, as in
//!   the toolkit (Alger uses 0). Computed by an exact Euclidean distance transform
//!   (Felzenszwalb & Huttenlocher), O(S) per colour, so large worlds stay cheap.
//! - **Continuous features** (2C): the distances, outer colours first, then inner colours
//!   (the toolkit's column order, `c1` then `c2`).
//! - **Discrete features** (2C (n − 1)): for each threshold d = 1 … n − 1, a block of 2C
//!   indicators "distance < d", outer colours then inner colours; column (d − 1)·2C + c for
//!   outer colour c, (d − 1)·2C + C + c for inner colour c. The toolkit uses d = 1 … n − 1
//!   (Alger's re-implementation d = 1 … n, interleaving inner and outer).
//! - **Reward.** r(s) = 0 unless the distance to outer colour 0 is < 3; then +1 when also the
//!   distance to outer colour 1 is < 2, else −1 (the paper's rule; colours counted from 0).
//!   The tests "< 3" and "< 2" are the toolkit's: its reward tree splits on the discrete
//!   features above, so the reward is an exact (nonlinear) function of them. The toolkit scales
//!   its leaves to +5 / −10 (R_SCALE = 5, leaf means 1 and −2); we keep the paper's ±1. Alger
//!   tests Manhattan distance ≤ 3 and ≤ 2 for the reward instead, a different set of cells.

use ndarray::{Array1, Array2};
use rand::RngExt;

use super::gridworld::MAX_GRID_STATES;
use super::{
    Initial, MAX_FEATURE_VALUES, STAY, check_discount, check_range, grid_step,
    initial_distribution, stream, stream_rng,
};
use crate::error::{Error, Result};
use crate::mdp::{Features, Mdp, Transitions};

/// One object: its cell and colours (colours counted from 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Object {
    /// Column x (from the left).
    pub x: usize,
    /// Row y (from the top).
    pub y: usize,
    /// Outer colour, in 0 .. C.
    pub outer: usize,
    /// Inner colour, in 0 .. C.
    pub inner: usize,
}

/// Which feature set the MDP carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ObjectFeatures {
    /// 2C (n − 1) indicators "distance < d" (the toolkit's default).
    #[default]
    Discrete,
    /// 2C distances.
    Continuous,
}

/// Settings of [`objectworld`], with the paper's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectworldConfig {
    /// Grid side n.
    pub size: usize,
    /// Number C of outer colours and of inner colours (at least 2: the reward uses outer 0 and 1).
    pub n_colours: usize,
    /// Probability of an object in each cell.
    pub placement_prob: f64,
    /// Probability that the intended action happens.
    pub determinism: f64,
    /// State features f_s: the indicators or the distances.
    pub features: ObjectFeatures,
    /// Initial state distribution D_0.
    pub initial: Initial,
    /// Finite horizon H (number of actions), or `None` for an infinite horizon (γ < 1).
    pub horizon: Option<usize>,
    /// Discount γ in (0, 1].
    pub discount: f64,
    /// Seed of the world's random streams ([`super::stream_rng`]).
    pub seed: u64,
}

impl Default for ObjectworldConfig {
    fn default() -> Self {
        ObjectworldConfig {
            size: 32,
            n_colours: 2,
            placement_prob: 0.05,
            determinism: 0.7,
            features: ObjectFeatures::Discrete,
            initial: Initial::Uniform,
            horizon: None,
            discount: 1.0,
            seed: 0,
        }
    }
}

impl ObjectworldConfig {
    /// Every setting in range, or an [`Error::Invalid`] naming the first bad one.
    pub fn check(&self) -> Result<()> {
        let n = self.size;
        if n == 0 {
            return Err(Error::invalid(
                "size = 0: an objectworld needs at least 1 cell per side",
            ));
        }
        if n.checked_mul(n).is_none_or(|s| s > MAX_GRID_STATES) {
            return Err(Error::invalid(format!(
                "size = {n}: at most {MAX_GRID_STATES} states (n ≤ 16384) are supported"
            )));
        }
        if self.n_colours < 2 {
            return Err(Error::invalid(format!(
                "colours = {}: the objectworld reward needs at least 2 colours",
                self.n_colours
            )));
        }
        if self.n_colours > 1024 {
            return Err(Error::invalid(format!(
                "colours = {}: at most 1024 colours are supported",
                self.n_colours
            )));
        }
        check_range("placement-prob", self.placement_prob, 0.0, 1.0)?;
        check_range("determinism", self.determinism, 0.0, 1.0)?;
        check_discount(self.discount)?;
        if self.horizon == Some(0) {
            return Err(Error::invalid("horizon = 0: expected at least 1 step"));
        }
        if self.features == ObjectFeatures::Discrete {
            if n < 2 {
                return Err(Error::invalid(
                    "size = 1: discrete objectworld features need size ≥ 2 (thresholds 1 … n − 1)",
                ));
            }
            let d = 2 * self.n_colours * (n - 1);
            if (n * n)
                .checked_mul(d)
                .is_none_or(|v| v > MAX_FEATURE_VALUES)
            {
                return Err(Error::invalid(format!(
                    "size = {n}: discrete features would need S × d = {} × {d} values (limit {MAX_FEATURE_VALUES}); use --features continuous or a smaller size",
                    n * n
                )));
            }
        }
        Ok(())
    }
}

/// An objectworld: the MDP and what it was built from.
#[derive(Clone, Debug)]
pub struct Objectworld {
    /// The MDP, with the objectworld reward as its true reward.
    pub mdp: Mdp,
    /// The placed objects.
    pub objects: Vec<Object>,
    /// S × 2C Euclidean distances to the nearest object of each outer colour, then each inner
    /// colour (the continuous features).
    pub distances: Array2<f64>,
}

/// Build an objectworld, placing the objects from `cfg.seed`.
pub fn objectworld(cfg: &ObjectworldConfig) -> Result<Objectworld> {
    cfg.check()?;
    let objects = place_objects(cfg.size, cfg.n_colours, cfg.placement_prob, cfg.seed);
    objectworld_with_objects(cfg, objects)
}

/// Build an objectworld around given objects (distinct cells inside the grid, colours < C).
pub fn objectworld_with_objects(
    cfg: &ObjectworldConfig,
    objects: Vec<Object>,
) -> Result<Objectworld> {
    cfg.check()?;
    let (n, c) = (cfg.size, cfg.n_colours);
    let mut occupied = vec![false; n * n];
    for (i, o) in objects.iter().enumerate() {
        if o.x >= n || o.y >= n {
            return Err(Error::invalid(format!(
                "object {i} at ({}, {}) lies outside the {n}×{n} grid",
                o.x, o.y
            )));
        }
        if o.outer >= c || o.inner >= c {
            return Err(Error::invalid(format!(
                "object {i}: colours (outer {}, inner {}) must be below {c}",
                o.outer, o.inner
            )));
        }
        let s = o.y * n + o.x;
        if occupied[s] {
            return Err(Error::invalid(format!(
                "object {i}: cell ({}, {}) already holds an object",
                o.x, o.y
            )));
        }
        occupied[s] = true;
    }
    let transitions = objectworld_transitions(n, cfg.determinism)?;
    let distances = nearest_distances(n, c, &objects);
    let reward = objectworld_reward(&distances, c);
    let features = match cfg.features {
        ObjectFeatures::Continuous => distances.clone(),
        ObjectFeatures::Discrete => discrete_features(n, &distances),
    };
    let mdp = Mdp {
        transitions,
        features: Features::Dense(features),
        initial: initial_distribution(cfg.initial, n * n, cfg.seed),
        reward: Some(reward),
        horizon: cfg.horizon,
        discount: cfg.discount,
    };
    Ok(Objectworld {
        mdp,
        objects,
        distances,
    })
}

/// Place objects the toolkit's way (see the module doc), from stream `OBJECTS` of `seed`.
pub fn place_objects(n: usize, n_colours: usize, placement_prob: f64, seed: u64) -> Vec<Object> {
    let mut rng = stream_rng(seed, stream::OBJECTS);
    let mut occupied = vec![false; n * n];
    let mut objects = Vec::new();
    for round in 0..n_colours.div_ceil(2) {
        let first = 2 * round;
        let (prob, span) = if first + 1 == n_colours {
            (placement_prob * 0.5, 1)
        } else {
            (placement_prob, 2)
        };
        for (s, taken) in occupied.iter_mut().enumerate() {
            let u: f64 = rng.random();
            if u < prob && !*taken {
                let outer = first + rng.random_range(0..span);
                let inner = rng.random_range(0..n_colours);
                *taken = true;
                objects.push(Object {
                    x: s % n,
                    y: s / n,
                    outer,
                    inner,
                });
            }
        }
    }
    objects
}

/// Five actions; the intended one with probability `determinism`, each other one with
/// (1 − determinism) / 4.
pub fn objectworld_transitions(n: usize, determinism: f64) -> Result<Transitions> {
    let other = (1.0 - determinism) / 4.0;
    Transitions::from_rows(n * n, STAY + 1, |s, a, out| {
        for m in 0..=STAY {
            let p = if m == a { determinism } else { other };
            out.push((grid_step(n, s, m) as u32, p));
        }
    })
}

/// S × 2C Euclidean distances from every cell to the nearest object of each outer colour
/// (columns 0..C) and each inner colour (columns C..2C); n√2 where no object has the colour.
pub fn nearest_distances(n: usize, n_colours: usize, objects: &[Object]) -> Array2<f64> {
    let s_count = n * n;
    let mut out = Array2::zeros((s_count, 2 * n_colours));
    let missing = (2.0 * (n * n) as f64).sqrt();
    let mut mask = vec![false; s_count];
    let mut d2 = vec![0.0; s_count];
    for col in 0..2 * n_colours {
        mask.iter_mut().for_each(|m| *m = false);
        let mut any = false;
        for o in objects {
            let colour = if col < n_colours { o.outer } else { o.inner };
            if colour == col % n_colours {
                mask[o.y * n + o.x] = true;
                any = true;
            }
        }
        if any {
            squared_distance_transform(n, &mask, &mut d2);
            for (s, &v) in d2.iter().enumerate() {
                out[[s, col]] = v.sqrt();
            }
        } else {
            out.column_mut(col).fill(missing);
        }
    }
    out
}

/// Exact squared Euclidean distance from every cell of an n×n grid to the nearest marked cell
/// (at least one must be marked): a column pass for the vertical distance, then the lower
/// envelope of parabolas along each row (Felzenszwalb & Huttenlocher 2012). All values are
/// integers held exactly in f64.
fn squared_distance_transform(n: usize, mask: &[bool], d2: &mut [f64]) {
    const INF: f64 = f64::INFINITY;
    // column pass: g = vertical distance² to the nearest mark in the column (INF if none)
    for x in 0..n {
        let mut last: Option<usize> = None;
        for y in 0..n {
            if mask[y * n + x] {
                last = Some(y);
            }
            d2[y * n + x] = last.map_or(INF, |l| ((y - l) * (y - l)) as f64);
        }
        let mut next: Option<usize> = None;
        for y in (0..n).rev() {
            if mask[y * n + x] {
                next = Some(y);
            }
            if let Some(l) = next {
                let v = ((l - y) * (l - y)) as f64;
                if v < d2[y * n + x] {
                    d2[y * n + x] = v;
                }
            }
        }
    }
    // row pass: d²(x) = min_q (x − q)² + g(q) over the columns q with a finite g
    let mut f = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0; n + 1];
    for y in 0..n {
        let row = &mut d2[y * n..(y + 1) * n];
        f.copy_from_slice(row);
        let mut k: isize = -1;
        for q in 0..n {
            if f[q] == INF {
                continue;
            }
            if k < 0 {
                k = 0;
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = INF;
                continue;
            }
            let inter = |p: usize| {
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64))
            };
            let mut s = inter(v[k as usize]);
            while s <= z[k as usize] {
                k -= 1;
                s = inter(v[k as usize]);
            }
            k += 1;
            v[k as usize] = q;
            z[k as usize] = s;
            z[k as usize + 1] = INF;
        }
        // every column has a mark somewhere when any cell is marked, so k ≥ 0 here
        let mut j = 0usize;
        for (x, out) in row.iter_mut().enumerate() {
            while z[j + 1] < x as f64 {
                j += 1;
            }
            let dx = x as f64 - v[j] as f64;
            *out = dx * dx + f[v[j]];
        }
    }
}

/// The 2C (n − 1) indicators "distance < d", d = 1 … n − 1, in blocks of 2C per threshold.
pub fn discrete_features(n: usize, distances: &Array2<f64>) -> Array2<f64> {
    let k = distances.ncols();
    let thresholds = n.saturating_sub(1);
    Array2::from_shape_fn((distances.nrows(), k * thresholds), |(s, j)| {
        let (t, col) = (j / k + 1, j % k);
        f64::from(u8::from(distances[[s, col]] < t as f64))
    })
}

/// The paper's reward from the distances: 0 unless outer colour 0 is nearer than 3; then +1
/// if outer colour 1 is nearer than 2, else −1.
pub fn objectworld_reward(distances: &Array2<f64>, n_colours: usize) -> Array1<f64> {
    debug_assert!(n_colours >= 2 && distances.ncols() == 2 * n_colours);
    Array1::from_shape_fn(distances.nrows(), |s| {
        if distances[[s, 0]] < 3.0 {
            if distances[[s, 1]] < 2.0 { 1.0 } else { -1.0 }
        } else {
            0.0
        }
    })
}
