#!/usr/bin/env python3
"""SAC's speed on Hopper-v5: `irl train sac` against Stable-Baselines3's SAC with
rl-baselines3-zoo's settings (its defaults and 10 000 random steps first), in one run on one
machine, both on the same number of threads, the same networks (256 x 256) and batch (256).

Each trainer is timed twice: for --steps environment steps, and for the random steps alone
(`learning_starts`, no update); the update phase's rate is the difference,
(steps - learning_starts) / (t_steps - t_start), one gradient step per environment step. That
is the rate a long run settles at. Prints one JSON line per trainer and the ratio.

    /work/venvs/peers/bin/python bench/sac_vs_sb3.py [--env Hopper-v5] [--steps 30000]
        [--threads 2] [--seed 0] [--irl target/release/irl] [--smoke]

Needs stable-baselines3, torch, gymnasium[mujoco]==1.4.0 and mujoco==3.17.0, and the irl
binary built with `cargo build --release --features mujoco`.

--smoke: the same code with 600 steps after 100 random ones (seconds).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def ours(a, steps, tmp):
    """Seconds of `irl train sac` for `steps` steps (the zoo's learning_starts built in)."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(a.threads))
    cmd = [a.irl, "--quiet", "train", "sac", "--env", a.env, "--steps", str(steps),
           "--seed", str(a.seed), "--out", os.path.join(tmp, "p.safetensors"),
           "--set", "evaluations=0", "--set", f"learning_starts={a.learning_starts}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    return time.perf_counter() - t0


def sb3(a, steps):
    """Seconds of SB3's SAC (zoo settings) for `steps` steps, the model built inside."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC
    torch.set_num_threads(a.threads)
    t0 = time.perf_counter()
    model = SAC("MlpPolicy", gym.make(a.env), learning_starts=a.learning_starts, seed=a.seed,
                device="cpu", verbose=0)
    model.learn(steps)
    return time.perf_counter() - t0


def rate(t_all, t_start, steps, starts):
    return (steps - starts) / max(t_all - t_start, 1e-9)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=30_000)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--irl", default=os.path.join(ROOT, "target/release/irl"))
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    a.learning_starts = 100 if a.smoke else 10_000
    steps = a.learning_starts + 600 if a.smoke else a.steps
    if steps <= a.learning_starts:
        p.error(f"--steps must exceed the {a.learning_starts} random steps")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        t_all, t_start = ours(a, steps, tmp), ours(a, a.learning_starts, tmp)
    rows.append({"trainer": "irl", "seconds": round(t_all, 2),
                 "random_phase_seconds": round(t_start, 2),
                 "update_steps_per_s": round(rate(t_all, t_start, steps, a.learning_starts), 1)})
    t_all, t_start = sb3(a, steps), sb3(a, a.learning_starts)
    rows.append({"trainer": "sb3", "seconds": round(t_all, 2),
                 "random_phase_seconds": round(t_start, 2),
                 "update_steps_per_s": round(rate(t_all, t_start, steps, a.learning_starts), 1)})
    for r in rows:
        r.update(env=a.env, steps=steps, learning_starts=a.learning_starts, threads=a.threads)
        print(json.dumps(r))
    print(json.dumps({"irl_over_sb3_update_rate":
                      round(rows[0]["update_steps_per_s"] / rows[1]["update_steps_per_s"], 2)}))


if __name__ == "__main__":
    sys.exit(main())
