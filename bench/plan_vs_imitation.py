"""`irl plan` against imitation's soft planner, in the same run, on the same P.

    /work/venvs/imit/bin/python bench/plan_vs_imitation.py [--irl target/release/irl] [--big 1000]
        [--smoke]

Needs imitation (its `mce_irl` module) and numpy in the interpreter that runs it, and
/usr/bin/time (GNU time, for -v) for part 2.

1. 48×48 slip gridworld (4 actions, slip 0.2, H = 50): the whole `irl plan --keys Dcum`
   process (reading the file included) against imitation's mce_partition_fh +
   mce_occupancy_measures (one MCE gradient's planning) on the dense P; Dcum compared.
2. 1000×1000 gridworld (10^6 states, H = 100): `irl plan --keys Dcum` wall time and peak RSS
   from /usr/bin/time -v (imitation cannot hold a dense 10^6 × 4 × 10^6 P).

Worlds come from `irl env gridworld` when the binary has it, else from the numpy builder
below (the same semantics: with probability 1 − slip the intended move, with probability
slip a uniformly random one of the 4 moves; moves off the grid stay in place).

--smoke: the same code on an 8×8 gridworld (2 runs of each) and a 20×20 one for part 2
(seconds).
"""

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
import types

import numpy as np

MOVES = [(0, 1), (1, 0), (0, -1), (-1, 0)]


def gridworld_coo(n, slip):
    """Sparse COO triples of the n×n slip gridworld (state = x * n + y), duplicates merged."""
    x, y = np.divmod(np.arange(n * n), n)
    froms, acts, tos, probs = [], [], [], []
    for a in range(4):
        for k, (dx, dy) in enumerate(MOVES):
            p = slip / 4 + (1 - slip if k == a else 0.0)
            nx, ny = x + dx, y + dy
            ok = (nx >= 0) & (nx < n) & (ny >= 0) & (ny < n)
            to = np.where(ok, nx * n + ny, x * n + y)
            froms.append(x * n + y)
            acts.append(np.full(n * n, a))
            tos.append(to)
            probs.append(np.full(n * n, p))
    f, a, t, p = (np.concatenate(v) for v in (froms, acts, tos, probs))
    return f, a, t, p


def write_gridworld(path, n, slip, horizon, irl):
    help_text = subprocess.run([irl, "env", "--help"], capture_output=True, text=True).stdout
    if "gridworld" in help_text:
        cmd = [irl, "--quiet", "env", "gridworld", "--size", str(n), "--slip", str(slip),
               "--horizon", str(horizon), "--form", "sparse", "--out", path]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode == 0:
            return f"irl env gridworld ({time.perf_counter() - t0:.2f} s)"
        print("irl env gridworld failed, using numpy:", r.stderr.strip(), file=sys.stderr)
    f, a, t, p = gridworld_coo(n, slip)
    s = n * n
    r = np.zeros(s)
    r[-1] = 1.0
    np.savez(path, n_states=np.int64(s), n_actions=np.int64(4),
             transition_from=f.astype(np.int64), transition_action=a.astype(np.int64),
             transition_to=t.astype(np.int64), transition_prob=p,
             reward_matrix=r, initial_state_dist=np.full(s, 1.0 / s), horizon=np.int64(horizon))
    return "numpy builder"


def dense_from_file(path):
    z = np.load(path)
    if "transition_matrix" in z:
        p = z["transition_matrix"]
    else:
        s, na = int(z["n_states"]), int(z["n_actions"])
        p = np.zeros((s, na, s))
        np.add.at(p, (z["transition_from"], z["transition_action"], z["transition_to"]),
                  z["transition_prob"])
    return p, z["reward_matrix"], z["initial_state_dist"], int(z["horizon"])


def child_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_cmd(cmd, repeats):
    """Wall times of `repeats` runs, and the mean CPU time (user + system) per run."""
    times = []
    cpu0 = child_cpu()
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        times.append(time.perf_counter() - t0)
        if r.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed: {r.stderr}")
    return times, (child_cpu() - cpu0) / repeats


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--irl", default="target/release/irl")
    ap.add_argument("--small", type=int, default=48)
    ap.add_argument("--big", type=int, default=1000, help="0 to skip")
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    args = ap.parse_args()
    if args.smoke:
        args.small, args.big, args.repeats = 8, 20, 2
    from imitation.algorithms.mce_irl import mce_occupancy_measures, mce_partition_fh

    tmp = tempfile.mkdtemp(prefix="irl-bench-")
    n = args.small
    world = os.path.join(tmp, f"grid{n}.npz")
    out = os.path.join(tmp, "plan.npz")
    how = write_gridworld(world, n, 0.2, 50, args.irl)
    cmd = [args.irl, "--quiet", "plan", "--mdp", world, "--keys", "Dcum", "--out", out]
    subprocess.run(cmd, check=True)  # warm the page cache
    irl_times, irl_cpu = time_cmd(cmd, args.repeats)
    ours = np.load(out)["Dcum"]

    p, r, init, h = dense_from_file(world)
    env = types.SimpleNamespace(horizon=h, state_dim=p.shape[0], action_dim=p.shape[1],
                                transition_matrix=p, reward_matrix=r, initial_state_dist=init)
    imit_times = []
    for _ in range(3):
        t0 = time.perf_counter()
        _, _, pi = mce_partition_fh(env, reward=r)
        _, dcum = mce_occupancy_measures(env, reward=r, pi=pi)
        imit_times.append(time.perf_counter() - t0)
    rel = np.max(np.abs(ours - dcum) / np.maximum(np.abs(dcum), 1.0))
    ti, tm = np.median(irl_times), np.median(imit_times)
    print(f"{n}x{n} slip gridworld (S = {n * n}, A = 4, H = {h}; world from {how})")
    print(f"  irl plan --keys Dcum (whole process): median {ti * 1e3:.1f} ms, "
          f"min {min(irl_times) * 1e3:.1f} ms over {args.repeats} runs; "
          f"CPU (user + system) {irl_cpu * 1e3:.1f} ms per run")
    print(f"  imitation mce_partition_fh + mce_occupancy_measures: median {tm:.3f} s over 3 runs")
    print(f"  ratio imitation / irl: {tm / ti:.0f}x;  max relative difference of Dcum: {rel:.2e}")

    if args.big:
        n = args.big
        world = os.path.join(tmp, f"grid{n}.npz")
        how = write_gridworld(world, n, 0.2, 100, args.irl)
        size = os.path.getsize(world) / 2**20
        cmd = ["/usr/bin/time", "-v", args.irl, "--quiet", "plan", "--mdp", world,
               "--keys", "Dcum", "--out", out]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if res.returncode != 0:
            sys.exit(res.stderr)
        rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", res.stderr).group(1))
        cpu = sum(float(re.search(rf"{k} time \(seconds\): ([0-9.]+)", res.stderr).group(1))
                  for k in ("User", "System"))
        dcum = np.load(out)["Dcum"]
        print(f"{n}x{n} slip gridworld (S = {n * n}, A = 4, H = 100; world from {how}, "
              f"{size:.0f} MiB file)")
        print(f"  irl plan --keys Dcum: {wall:.2f} s wall, {cpu:.2f} s CPU (user + system), "
              f"peak RSS {rss / 2**20:.2f} GiB; "
              f"Σ Dcum = {dcum.sum():.9f} (expected 101)")
    print(f"  (load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    for f in os.listdir(tmp):
        os.remove(os.path.join(tmp, f))
    os.rmdir(tmp)


if __name__ == "__main__":
    main()
