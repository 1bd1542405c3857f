"""One MCE gradient in `irl` against imitation's, in the same run, on the same MDP; and a full
`irl learn mce` on a ~10^5-state gridworld.

    /work/venvs/imit/bin/python bench/learn_vs_imitation.py [--irl target/release/irl] [--big 316]
        [--smoke]

Needs imitation (its `mce_irl` module) and numpy in the interpreter that runs it.

1. 32×32 slip gridworld (4 actions, slip 0.2, H = 50, goal reward), in --rounds interleaved
   rounds (both sides timed within seconds of each other; the best of each side and the
   median of the per-round ratios are reported). imitation's MCE gradient
   is `mce_partition_fh` (backward) + `mce_occupancy_measures` (forward) on the dense P —
   what `imitation.algorithms.mce_irl.MCEIRL` runs per step. `irl`'s is timed inside
   `irl learn mce --optimizer gd --l2 0 --init mdp --final-state unrewarded` (plain gradient
   ascent, one objective-and-gradient evaluation per iteration, for --max-iters 200 with a
   tolerance it does not reach; no penalty, so no cross-validation of one — mce's default
   `--l2 auto` fits 4 folds × 6 weights first, inside the learner's clock; planned from the
   MDP's initial distribution with imitation's final-state convention, Q_{H−1} = r, as
   imitation's gradient is): the file's `seconds / evaluations` (the learner's own clock,
   process start and file reading excluded). Both on the same machine in this one script.
2. `irl learn mce --l2 0.01` (L-BFGS) on a --big × --big gridworld (H = 50) from 1000 soft
   demonstrations: wall time of the whole command, iterations, stop reason. (Without the
   penalty the likelihood has no maximiser here — most states are never visited — and the
   learner stops at its θ bound with a warning.)

--smoke: the same code on an 8×8 gridworld (1 round, 1 imitation gradient, 20 of irl's) and
a 20×20 one for part 2 (seconds).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
import types

import numpy as np


def run(cmd):
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
    return time.perf_counter() - t0


def dense(path):
    z = np.load(path)
    if "transition_matrix" in z:
        p = z["transition_matrix"]
    else:
        s, na = int(z["n_states"]), int(z["n_actions"])
        p = np.zeros((s, na, s))
        np.add.at(p, (z["transition_from"], z["transition_action"], z["transition_to"]), z["transition_prob"])
    return p, z["reward_matrix"], z["initial_state_dist"], int(z["horizon"])


def imitation_gradient_seconds(path, repeats):
    from imitation.algorithms import mce_irl

    p, r, init, h = dense(path)
    env = types.SimpleNamespace(horizon=h, state_dim=p.shape[0], action_dim=p.shape[1],
                                transition_matrix=p, reward_matrix=r, initial_state_dist=init)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _, _, pi = mce_irl.mce_partition_fh(env, reward=r)
        _, dcum = mce_irl.mce_occupancy_measures(env, reward=r, pi=pi)
        times.append(time.perf_counter() - t0)
    return float(min(times)), dcum


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--irl", default="target/release/irl")
    ap.add_argument("--big", type=int, default=316, help="side of the large gridworld (316² ≈ 10^5 states)")
    ap.add_argument("--repeats", type=int, default=3, help="imitation gradients per round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    args = ap.parse_args()
    size, iters = 32, 200
    if args.smoke:
        size, iters, args.big, args.repeats, args.rounds = 8, 20, 20, 1, 1
    irl = args.irl
    with tempfile.TemporaryDirectory() as d:
        m = os.path.join(d, "m.npz")
        demos = os.path.join(d, "d.npz")
        out = os.path.join(d, "r.npz")
        run([irl, "--quiet", "env", "gridworld", "--size", str(size), "--slip", "0.2", "--horizon", "50", "--seed", "0", "--out", m])
        run([irl, "--quiet", "demos", "--mdp", m, "--episodes", "1000", "--seed", "1", "--out", demos])
        # Interleaved rounds: this machine's speed drifts by tens of percent from minute to
        # minute, so each round times both in the same few seconds.
        imits, ours_all = [], []
        for _ in range(args.rounds):
            imits.append(imitation_gradient_seconds(m, args.repeats)[0])
            # numpy's BLAS threads spin for a while after a call: let them fall asleep
            # before irl runs on the same cores
            time.sleep(1.0)
            # plain mce: a fixed --l2 0 (no cross-validation), a tolerance it does not reach
            # (its --max-iters evaluations), imitation's initial distribution and final state
            run([irl, "--quiet", "learn", "mce", "--mdp", m, "--demos", demos, "--out", out,
                 "--optimizer", "gd", "--lr", "0.01", "--max-iters", str(iters), "--tol", "1e-12",
                 "--l2", "0", "--init", "mdp", "--final-state", "unrewarded"])
            f = np.load(out)
            ours_all.append(float(f["seconds"]) / int(f["evaluations"]))
        imit, ours = min(imits), min(ours_all)
        ratios = [i / o for i, o in zip(imits, ours_all)]
        print(f"## One MCE gradient, {size}×{size} slip gridworld, H = 50 (same machine, same run)\n")
        print(f"{args.rounds} interleaved rounds; the best of each side:\n")
        print("| implementation | seconds per gradient |")
        print("|---|---|")
        print(f"| imitation 1.0.1 (mce_partition_fh + mce_occupancy_measures, best of {args.repeats} per round) | {imit:.4f} |")
        print(f"| irl (learn mce, gd, {iters} evaluations per round) | {ours:.6f} |")
        print(f"\nspeed-up: {imit / ours:.0f}× (best against best), median per round "
              f"{np.median(ratios):.0f}×; rounds (imitation s / irl ms): "
              + ", ".join(f"{i:.3f} / {o * 1e3:.2f}" for i, o in zip(imits, ours_all)) + "\n")

        n = args.big
        bm = os.path.join(d, "big.npz")
        bd = os.path.join(d, "bigd.npz")
        run([irl, "--quiet", "env", "gridworld", "--size", str(n), "--slip", "0.2", "--horizon", "50", "--seed", "0", "--out", bm])
        t_demo = run([irl, "--quiet", "demos", "--mdp", bm, "--episodes", "1000", "--seed", "1", "--out", bd])
        # 1000 demonstrations leave most of the 10^5 states unvisited, so the unregularised
        # likelihood has no maximiser (θ_s → −∞ on unvisited states): a small L2 penalty.
        t_learn = run([irl, "--quiet", "learn", "mce", "--mdp", bm, "--demos", bd, "--out", out, "--l2", "0.01"])
        f = np.load(out)
        print(f"## irl learn mce --l2 0.01 on a {n}×{n} gridworld ({n * n} states, H = 50, 1000 soft demonstrations)\n")
        print(f"demos: {t_demo:.1f} s; learn: {t_learn:.1f} s wall, {int(f['iterations'])} iterations, "
              f"{int(f['evaluations'])} gradients ({float(f['seconds']) / int(f['evaluations']):.3f} s each), "
              f"stop: {bytes(f['stop']).decode()}, residual {float(f['residual']):.2e}")


if __name__ == "__main__":
    main()
