"""Wulfmeier et al.'s objectworld experiment: deep MaxEnt against the linear learners, EVD
against the number of demonstrations on the world they came from and on new worlds.

    python3 bench/deep_maxent_table.py [--irl target/release/irl] [--seeds 5] [--ns 8,16,32,64,128] [--new 3]
        [--smoke]

Each seed draws its own world (`irl env objectworld --horizon 50`: 32×32, 2 colours,
determinism 0.7, discrete distance features, the tour's world) and its own demonstrations
(`irl demos`, the soft-optimal teacher); every learner runs with its defaults. "new worlds":
the learned reward (its model: θ over the features, or the network) evaluated by
`irl eval` on `--new` other objectworlds of the same settings (seeds 1000 + 10·seed + k).
EVD: the greedy policy of the learned reward under the true one (lower is better), mean ± std
over seeds (new worlds: over seeds × worlds). Pure standard library; prints Markdown tables.

--smoke: the same code on 10×10 objectworlds, 2 seeds, 4 and 8 demonstrations, 1 new world
(seconds).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ALGOS = ["deep-maxent", "maxent", "mce"]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
    return r.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--irl", default="target/release/irl")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--ns", default="8,16,32,64,128")
    ap.add_argument("--new", type=int, default=3)
    ap.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    args = ap.parse_args()
    world = ["env", "objectworld", "--horizon", "50"]
    if args.smoke:
        args.seeds, args.ns, args.new = 2, "4,8", 1
        world += ["--size", "10"]
    ns = [int(x) for x in args.ns.split(",")]
    irl = [args.irl, "--quiet"]
    own, new = {}, {}
    with tempfile.TemporaryDirectory() as d:
        for seed in range(args.seeds):
            m = os.path.join(d, f"w{seed}.npz")
            run(irl + world + ["--seed", str(seed), "--out", m])
            others = []
            for k in range(args.new):
                o = os.path.join(d, f"w{seed}_{k}.npz")
                run(irl + world + ["--seed", str(1000 + 10 * seed + k), "--out", o])
                others.append(o)
            for n in ns:
                dm = os.path.join(d, f"d{seed}_{n}.npz")
                run(irl + ["demos", "--mdp", m, "--episodes", str(n), "--seed", str(seed), "--out", dm])
                for algo in ALGOS:
                    r = os.path.join(d, f"r_{algo}.npz")
                    run(irl + ["learn", algo, "--mdp", m, "--demos", dm, "--out", r, "--seed", str(seed)])
                    own.setdefault((n, algo), []).append(json.loads(run(irl + ["eval", "--mdp", m, "--reward", r]))["evd"])
                    for o in others:
                        new.setdefault((n, algo), []).append(json.loads(run(irl + ["eval", "--mdp", o, "--reward", r]))["evd"])
            print(f"seed {seed} done", file=sys.stderr)
    for title, rows in [("on the demonstrations' world", own), (f"on {args.new} new worlds per learned reward", new)]:
        print(f"EVD {title} (mean ± std; lower is better)\n")
        print("| N demos | " + " | ".join(ALGOS) + " | deep / maxent |")
        print("|---|" + "---|" * (len(ALGOS) + 1))
        for n in ns:
            cells = []
            for algo in ALGOS:
                v = rows[(n, algo)]
                sd = statistics.stdev(v) if len(v) > 1 else 0.0
                cells.append(f"{statistics.mean(v):.2f} ± {sd:.2f}")
            ratio = statistics.mean(rows[(n, "deep-maxent")]) / statistics.mean(rows[(n, "maxent")])
            print(f"| {n} | " + " | ".join(cells) + f" | {ratio:.2f} |")
        print()


if __name__ == "__main__":
    main()
