"""Reference steps from Gymnasium 1.4.0 (mujoco 3.17.0) for irl-gym's MuJoCo tasks.

Run with a venv that has them (pip install "mujoco==3.17.0" "gymnasium[mujoco]==1.4.0"):
    python tools/make_mujoco_fixtures.py
writes crates/irl-gym/tests/fixtures/mujoco/<env id>.npz with, for each case k:
  case{k}_state    float64 (nq+nv,)  qpos then qvel, set with env.unwrapped.set_state
  case{k}_actions  float32 or float64 (T, nu)  uniform in ±1.5 × the control range's bound
                   (beyond the bounds)
  case{k}_obs      float64 (T+1, obs_dim)  observation of the set state, then after each step
  case{k}_rews     float64 (T,)
  case{k}_terminated  bool (T,)
and `ncases`. `--out DIR` writes them elsewhere: with `--seed S`, fresh cases in the same
layout (the Rust test `fresh_cases_equal_gymnasiums` does that). Steps go on after a termination (the unwrapped env, as a library steps it).
Set states are Gymnasium's initial state plus uniform noise of ±s on qpos and ±10 s on qvel,
s cycling through 0.02, 0.1, 0.3 (well beyond the reset noise), so that hoppers and walkers
fall and ants flip within the horizon, some at once and some later.

With `--check-cli PATH/TO/irl [--cases N] [--seed S]` it writes nothing and instead compares
`irl simulate` (built with `--features mujoco`) with Gymnasium on N fresh random cases per
task, printing the largest differences; exit status 1 on a mismatch.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import warnings

import gymnasium as gym
import numpy as np

warnings.filterwarnings("ignore")
OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "irl-gym", "tests", "fixtures", "mujoco")
IDS = ["Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Swimmer-v5", "Ant-v5",
       "InvertedPendulum-v5", "InvertedDoublePendulum-v5", "Reacher-v5", "Humanoid-v5"]


def draw_state(env, rng, k):
    u = env.unwrapped
    s = [0.02, 0.1, 0.3][k % 3]
    qpos = u.init_qpos + rng.uniform(-s, s, u.model.nq)
    qvel = u.init_qvel + rng.uniform(-10 * s, 10 * s, u.model.nv)
    return np.concatenate([qpos, qvel])


def run(env, state, actions, stop):
    """Step Gymnasium's unwrapped env from `state`; stop at termination if `stop`."""
    u = env.unwrapped
    env.reset(seed=0)
    nq = u.model.nq
    u.set_state(state[:nq], state[nq:])
    obs, rews, terms = [u._get_obs()], [], []
    for a in actions:
        o, r, term, _, _ = u.step(a)
        obs.append(o)
        rews.append(r)
        terms.append(term)
        if stop and term:
            break
    return np.array(obs, dtype=np.float64), np.array(rews, dtype=np.float64), np.array(terms, dtype=bool)


def cases(env, rng, n, steps):
    nu = env.unwrapped.model.nu
    bound = env.unwrapped.model.actuator_ctrlrange[:, 1]
    for k in range(n):
        state = draw_state(env, rng, k)
        actions = rng.uniform(-1.5, 1.5, (steps, nu)) * bound
        if k % 2 == 0:
            actions = actions.astype(np.float32)
        yield state, actions


def write(n, steps, seed, out=OUT, only=None):
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(seed)
    for env_id in IDS:
        if only and env_id not in only:
            # Draw what its cases would, so the other tasks' cases stay the same.
            for _ in cases(gym.make(env_id), rng, n, steps):
                pass
            continue
        env = gym.make(env_id)
        z = {"ncases": np.int64(n)}
        ends = 0
        for k, (state, actions) in enumerate(cases(env, rng, n, steps)):
            obs, rews, terms = run(env, state, actions, stop=False)
            ends += bool(terms.any())
            z[f"case{k}_state"] = state
            z[f"case{k}_actions"] = actions
            z[f"case{k}_obs"] = obs
            z[f"case{k}_rews"] = rews
            z[f"case{k}_terminated"] = terms
        np.savez(os.path.join(out, f"{env_id}.npz"), **z)
        print(f"{env_id}: {n} cases x {steps} steps, {ends} with a termination")


def check_cli(irl, n, seed):
    rng = np.random.default_rng(seed)
    bad = 0
    with tempfile.TemporaryDirectory() as d:
        for env_id in IDS:
            env = gym.make(env_id)
            worst_o = worst_r = 0.0
            for k, (state, actions) in enumerate(cases(env, rng, n, int(rng.integers(1, 300)))):
                obs, rews, terms = run(env, state, actions, stop=True)
                x, a, out = (os.path.join(d, f) for f in ("x.npy", "a.npy", "t.npz"))
                np.save(x, state)
                np.save(a, actions)
                p = subprocess.run([irl, "--quiet", "simulate", "--env", env_id, "--state", x,
                                    "--actions", a, "--out", out], capture_output=True, text=True)
                if p.returncode != 0:
                    print(f"{env_id} case {k}: irl failed: {p.stderr.strip()}")
                    bad += 1
                    continue
                t = np.load(out)
                if t["obs"].shape != obs.shape or list(t["terminated"]) != list(terms):
                    print(f"{env_id} case {k}: steps or terminated differ")
                    bad += 1
                    continue
                worst_o = max(worst_o, float(np.abs(t["obs"] - obs).max()))
                worst_r = max(worst_r, float(np.abs(t["rews"] - rews).max()))
            ok = worst_o <= 1e-8 and worst_r <= 1e-8
            bad += not ok
            print(f"{env_id}: {n} fresh cases, max |obs diff| {worst_o:.2e}, max |reward diff| {worst_r:.2e}"
                  + ("" if ok else "  MISMATCH"))
    return bad


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check-cli", metavar="IRL")
    ap.add_argument("--cases", type=int, default=5)
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=OUT, help="folder of the fixture files (default: the committed ones)")
    ap.add_argument("--only", nargs="*", metavar="ID", help="write these tasks' files alone")
    args = ap.parse_args()
    if args.check_cli:
        sys.exit(1 if check_cli(args.check_cli, args.cases, args.seed) else 0)
    write(args.cases, args.steps, args.seed, args.out, args.only)


if __name__ == "__main__":
    main()
