"""The Python package in-process against the Python peers, in the same run.

    python bench/python_package.py [--imitation-python /path/to/imitation-venv/bin/python]
        [--out bench_python.json] [--smoke]

Run with a Python where `irl` (pip install .) and Gymnasium 1.x are installed; imitation
pins an older Gymnasium, so its planner is timed in its own interpreter
(`--imitation-python`), on the same transition matrix, in the same run.

1. Soft planning: `irl.plan(mdp, r, keys=("Dcum",))` on the 48×48 slip gridworld (4 actions,
   slip 0.2, H = 50) against imitation's `mce_partition_fh` + `mce_occupancy_measures` (one
   MCE gradient's planning) on the dense P; Dcum compared.
2. Vector stepping: `irl.gym.make_vec("CartPole-v1", 64)` stepped from Python against
   Gymnasium's numpy CartPole vector env (`gymnasium.make_vec(..., vectorization_mode=
   "vector_entry_point")`), 20 000 steps of random actions each.

Prints one JSON object (and writes it with --out): medians, ratios.

--smoke: the same code on an 8×8 gridworld (3 plans) and 500 vector steps (seconds).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import irl
import irl.gym

IMITATION = r"""
import sys, time, json, numpy as np
from imitation.algorithms.mce_irl import mce_partition_fh, mce_occupancy_measures
import types
f = np.load(sys.argv[1])
env = types.SimpleNamespace(transition_matrix=f["P"], reward_matrix=f["r"], horizon=int(f["H"]),
                            initial_state_dist=f["init"], state_dim=f["P"].shape[0], action_dim=f["P"].shape[1])
times = []
for _ in range(int(sys.argv[2])):
    t = time.perf_counter()
    _, _, pi = mce_partition_fh(env, reward=f["r"])
    D, Dcum = mce_occupancy_measures(env, pi=pi)
    times.append(time.perf_counter() - t)
np.save(sys.argv[3], Dcum)
print(json.dumps(times))
"""


def median_time(f, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def bench_plan(imitation_python, repeat, size=48):
    mdp = irl.worlds.gridworld(size=size, slip=0.2, horizon=50)
    r = np.asarray(mdp.reward)
    irl.plan(mdp, r, keys=("Dcum",))  # warm
    ours = median_time(lambda: irl.plan(mdp, r, keys=("Dcum",)), repeat)
    row = {"task": f"plan {size}×{size} slip gridworld H=50 keys=Dcum", "irl_ms": ours * 1e3}
    if imitation_python:
        with tempfile.TemporaryDirectory() as d:
            np.savez(os.path.join(d, "p.npz"), P=mdp.to_dense(), r=r, H=mdp.horizon, init=np.asarray(mdp.initial))
            out = subprocess.run(
                [imitation_python, "-c", IMITATION, os.path.join(d, "p.npz"), "5", os.path.join(d, "dcum.npy")],
                capture_output=True, text=True, check=True,
            )
            theirs = statistics.median(json.loads(out.stdout.strip().splitlines()[-1]))
            dcum = np.load(os.path.join(d, "dcum.npy"))
        got = irl.plan(mdp, r, keys=("Dcum",))["Dcum"]
        row.update(
            imitation_ms=theirs * 1e3,
            ratio=theirs / ours,
            max_abs_diff_dcum=float(np.abs(got - dcum).max()),
        )
    return row


def bench_vec(n_envs=64, steps=20_000):
    import gymnasium

    rng = np.random.default_rng(0)
    acts = rng.integers(0, 2, size=(steps, n_envs))
    rows = {}
    for name, make in [
        ("irl", lambda: irl.gym.make_vec("CartPole-v1", n_envs, seed=0)),
        ("gymnasium_vector_entry_point", lambda: gymnasium.make_vec("CartPole-v1", n_envs, vectorization_mode="vector_entry_point")),
    ]:
        env = make()
        env.reset(seed=0)
        for a in acts[:200]:
            env.step(a)
        best = float("inf")
        for _ in range(3):
            t = time.perf_counter()
            for a in acts:
                env.step(a)
            best = min(best, time.perf_counter() - t)
        rows[name] = steps * n_envs / best
        env.close()
    return {
        "task": f"CartPole-v1 ×{n_envs} stepped from Python",
        "irl_env_steps_per_s": rows["irl"],
        "gymnasium_env_steps_per_s": rows["gymnasium_vector_entry_point"],
        "ratio": rows["irl"] / rows["gymnasium_vector_entry_point"],
    }


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--imitation-python", default=None)
    p.add_argument("--repeat", type=int, default=50)
    p.add_argument("--out", default=None)
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    if a.smoke:
        plan, vec = bench_plan(a.imitation_python, 3, size=8), bench_vec(steps=500)
    else:
        plan, vec = bench_plan(a.imitation_python, a.repeat), bench_vec()
    out = {"irl": irl.__version__, "plan": plan, "vec": vec}
    text = json.dumps(out, indent=1)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    sys.exit(main())
