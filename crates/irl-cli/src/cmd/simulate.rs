//! `irl simulate --env ID --state X.npy --actions A.npy --out T.npz`: step a Gymnasium
//! simulator from a given internal state through given actions.
//!
//! Semantics (interfaces §6): a fresh environment (with its registered time limit, elapsed
//! steps 0) has its state set to X (`env.unwrapped.state = X`), then the actions are applied
//! in order, stopping after the step that terminates. Past the time limit the steps go on
//! with `truncated` true, as Gymnasium's `TimeLimit` reports them, unless
//! `--stop-on-truncation`. The dtype of A matters for continuous actions the way it does in
//! numpy: a float32 array is stepped with float32 arithmetic, float64 with float64. X is
//! used as a float64 array (a float32 file is widened exactly), as `env.unwrapped.state =
//! np.asarray(X, dtype=np.float64)` would be.
//!
//! Output: `obs` (T+1, obs_dim) f64 (float32-rounded values, as Gymnasium returns them),
//! `rews` (T,) f64, `terminated` (T,) bool, `truncated` (T,) bool, and `states`
//! (T+1, state_dim) f64 (the internal state before and after each step).

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use anyhow::Result;
use irl::io::{read_npy_f64, write_npz};
use irl_gym::{Action, Env, Space, make};
use ndarray::{Array1, Array2, ArrayD, Ix1};
use ndarray_npy::{ReadNpyExt, ReadableElement};

use crate::ui::{Ui, bad_input};

/// `irl simulate`'s flags.
#[derive(clap::Args)]
pub struct Args {
    /// Gymnasium id: CartPole-v1, Acrobot-v1, MountainCar-v0, MountainCarContinuous-v0,
    /// Pendulum-v1, seals' fixed-horizon seals/CartPole-v0, seals/MountainCar-v0, or (built
    /// with `--features mujoco`) Hopper-v5, HalfCheetah-v5, Walker2d-v5, Swimmer-v5, Ant-v5,
    /// Humanoid-v5, InvertedPendulum-v5, InvertedDoublePendulum-v5, Reacher-v5.
    #[arg(long)]
    env: String,
    /// Internal state, `.npy` (state_dim,) in Gymnasium's `env.unwrapped.state` layout.
    #[arg(long)]
    state: PathBuf,
    /// Actions, `.npy`: integers (T,) for discrete environments; floats (T, act_dim) or (T,)
    /// for continuous ones (float32 or float64; outside the bounds they are clipped as
    /// Gymnasium clips them).
    #[arg(long)]
    actions: PathBuf,
    /// Output `.npz`: obs, rews, terminated, truncated, states.
    #[arg(long)]
    out: PathBuf,
    /// Also stop at the step that reaches the time limit.
    #[arg(long)]
    stop_on_truncation: bool,
}

/// An action array in the dtype it was stored with.
enum ActionArray {
    Int(ArrayD<i64>),
    F32(ArrayD<f32>),
    F64(ArrayD<f64>),
}

fn try_read<T: ReadableElement>(path: &Path) -> Result<Option<ArrayD<T>>> {
    let file = File::open(path).map_err(|e| irl::Error::io(path, e))?;
    Ok(ArrayD::<T>::read_npy(BufReader::new(file)).ok())
}

fn read_actions(path: &Path) -> Result<ActionArray> {
    if let Some(a) = try_read::<f64>(path)? {
        return Ok(ActionArray::F64(a));
    }
    if let Some(a) = try_read::<f32>(path)? {
        return Ok(ActionArray::F32(a));
    }
    if let Some(a) = try_read::<i64>(path)? {
        return Ok(ActionArray::Int(a));
    }
    macro_rules! ints {
        ($($t:ty),*) => {$(
            if let Some(a) = try_read::<$t>(path)? {
                return Ok(ActionArray::Int(a.mapv(|v| v as i64)));
            }
        )*};
    }
    ints!(i32, i16, i8, u32, u16, u8);
    if let Some(a) = try_read::<u64>(path)? {
        return Ok(ActionArray::Int(
            a.mapv(|v| i64::try_from(v).unwrap_or(i64::MAX)),
        ));
    }
    Err(bad_input(format!(
        "{}: not a readable .npy array of integers or floats",
        path.display()
    )))
}

/// Check the shape: (T,) or (T, dim) with dim as expected; returns T.
fn steps_of(path: &Path, shape: &[usize], dim: usize, what: &str) -> Result<usize> {
    match shape {
        [t] if dim == 1 => Ok(*t),
        [t, d] if *d == dim => Ok(*t),
        _ => {
            let want = if dim == 1 {
                "(T,) or (T, 1)".to_string()
            } else {
                format!("(T, {dim})")
            };
            Err(bad_input(format!(
                "{}: actions have shape {shape:?}, expected {want} {what}",
                path.display()
            )))
        }
    }
}

/// The actions as one enum per step, checked against the action space.
enum Plan {
    Discrete(Vec<i64>),
    F32(Vec<f32>),
    F64(Vec<f64>),
}

fn plan(path: &Path, acts: ActionArray, space: &Space, id: &str) -> Result<(Plan, usize)> {
    let dim = space.dim();
    match space {
        Space::Discrete { n } => {
            let values: Vec<i64> = match acts {
                ActionArray::Int(a) => {
                    steps_of(path, a.shape(), 1, "of integers")?;
                    a.iter().copied().collect()
                }
                ActionArray::F32(a) => integral(path, a.mapv(f64::from))?,
                ActionArray::F64(a) => integral(path, a)?,
            };
            if let Some((t, v)) = values
                .iter()
                .enumerate()
                .find(|(_, v)| **v < 0 || **v >= *n as i64)
            {
                return Err(bad_input(format!(
                    "{}: action {t} is {v}, expected an integer in 0..{n} ({id} has {n} actions)",
                    path.display()
                )));
            }
            let t = values.len();
            Ok((Plan::Discrete(values), t))
        }
        Space::Box { .. } => {
            let (plan, shape) = match acts {
                ActionArray::F32(a) => {
                    let s = a.shape().to_vec();
                    (Plan::F32(a.iter().copied().collect()), s)
                }
                ActionArray::F64(a) => {
                    let s = a.shape().to_vec();
                    (Plan::F64(a.iter().copied().collect()), s)
                }
                ActionArray::Int(a) => {
                    let s = a.shape().to_vec();
                    (Plan::F64(a.iter().map(|&v| v as f64).collect()), s)
                }
            };
            let t = steps_of(path, &shape, dim, "of floats")?;
            let bad = match &plan {
                Plan::F32(v) => v
                    .iter()
                    .enumerate()
                    .find(|(_, x)| !x.is_finite())
                    .map(|(i, &x)| (i, f64::from(x))),
                Plan::F64(v) => v.iter().copied().enumerate().find(|(_, x)| !x.is_finite()),
                Plan::Discrete(_) => None,
            };
            if let Some((i, v)) = bad {
                return Err(bad_input(format!(
                    "{}: action {} (component {}) is {v}, expected a finite number",
                    path.display(),
                    i / dim,
                    i % dim
                )));
            }
            Ok((plan, t))
        }
    }
}

/// Float actions for a discrete environment must be whole numbers.
fn integral(path: &Path, a: ArrayD<f64>) -> Result<Vec<i64>> {
    steps_of(path, a.shape(), 1, "of integers")?;
    a.iter()
        .enumerate()
        .map(|(t, &v)| {
            if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15 {
                Ok(v as i64)
            } else {
                Err(bad_input(format!(
                    "{}: action {t} is {v}, expected an integer action",
                    path.display()
                )))
            }
        })
        .collect()
}

/// `irl simulate`: step the simulator and write the trajectory to `--out`.
pub fn run(args: Args, ui: &Ui) -> Result<()> {
    let mut env: Box<dyn Env> = make(&args.env).map_err(|e| bad_input(format!("--env: {e}")))?;
    let state: Array1<f64> = read_npy_f64::<Ix1>(&args.state).map_err(|e| {
        bad_input(format!(
            "{e} (--state must be a 1-d array of {} numbers for {})",
            env.state_dim(),
            args.env
        ))
    })?;
    if state.len() != env.state_dim() {
        return Err(bad_input(format!(
            "{}: state has length {}, expected {} for {} ({})",
            args.state.display(),
            state.len(),
            env.state_dim(),
            args.env,
            state_layout(&args.env)
        )));
    }
    env.set_state(state.as_slice().unwrap_or(&state.to_vec()))
        .map_err(|e| bad_input(format!("{}: {e}", args.state.display())))?;
    let (plan, steps) = plan(
        &args.actions,
        read_actions(&args.actions)?,
        &env.action_space(),
        &args.env,
    )?;

    let (od, sd, ad) = (env.obs_dim(), env.state_dim(), env.action_space().dim());
    let mut obs = Vec::with_capacity((steps + 1) * od);
    let mut states = Vec::with_capacity((steps + 1) * sd);
    let (mut rews, mut terms, mut truncs) = (vec![], vec![], vec![]);
    let mut o = vec![0.0; od];
    env.observe(&mut o);
    obs.extend_from_slice(&o);
    states.extend(env.state());
    let bar = ui.bar(steps as u64, "simulate");
    for t in 0..steps {
        let action = match &plan {
            Plan::Discrete(a) => Action::Discrete(a[t]),
            Plan::F32(a) => Action::Continuous32(&a[t * ad..(t + 1) * ad]),
            Plan::F64(a) => Action::Continuous(&a[t * ad..(t + 1) * ad]),
        };
        let s = env
            .step(action, &mut o)
            .map_err(|e| bad_input(format!("{}: action {t}: {e}", args.actions.display())))?;
        obs.extend_from_slice(&o);
        states.extend(env.state());
        rews.push(s.reward);
        terms.push(s.terminated);
        truncs.push(s.truncated);
        irl::Progress::inc(&bar, 1);
        if s.terminated || (s.truncated && args.stop_on_truncation) {
            break;
        }
    }
    bar.finish();
    if let Some(i) = obs.iter().chain(&rews).position(|v| !v.is_finite()) {
        return Err(irl::Error::Numeric(format!("non-finite value at flat index {i}")).into());
    }
    let t = rews.len();
    let obs = Array2::from_shape_vec((t + 1, od), obs)?;
    let states = Array2::from_shape_vec((t + 1, sd), states)?;
    write_npz(&args.out, |z| {
        z.add("obs", &obs)?;
        z.add("rews", &Array1::from(rews))?;
        z.add("terminated", &Array1::from(terms))?;
        z.add("truncated", &Array1::from(truncs))?;
        z.add("states", &states)
    })?;
    Ok(())
}

fn state_layout(id: &str) -> &'static str {
    match id {
        "CartPole-v1" | "seals/CartPole-v0" => "x, x_dot, theta, theta_dot",
        "Acrobot-v1" => "theta1, theta2, dtheta1, dtheta2",
        "Pendulum-v1" => "theta, theta_dot",
        "Hopper-v5"
        | "HalfCheetah-v5"
        | "Walker2d-v5"
        | "Swimmer-v5"
        | "Ant-v5"
        | "Humanoid-v5"
        | "InvertedPendulum-v5"
        | "InvertedDoublePendulum-v5"
        | "Reacher-v5" => "MuJoCo's qpos, then qvel",
        _ => "position, velocity",
    }
}
