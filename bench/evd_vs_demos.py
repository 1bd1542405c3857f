"""EVD against the number of demonstrations for the tabular learners — regenerates the table.

    python3 bench/evd_vs_demos.py [--irl target/release/irl] [--seeds 5] [--ns 4,8,16,32,64,128]
        [--smoke]

Worlds (each seed draws its own world and its own demonstrations):
- objectworld: `irl env objectworld` with its defaults (32×32, C = 2 colours, 5 actions,
  determinism 0.7, discrete distance features), horizon H = 20;
- gridworld: `irl env gridworld --size 16 --slip 0.2 --reward corners` (one-hot features:
  a tabular reward), H = 20.
Demonstrations: the bounded teacher `irl demos --beta 5` (soft-optimal for 5·r).
Learners: `irl learn maxent|projection|max-margin` with their defaults; `irl learn mce` three
ways: `--l2 0 --init mdp` (mce), `--l2 0.01 --init mdp` (mce-l2) and its defaults (mce-auto,
the L2 weight by cross-validation). EVD from
`irl eval` (hard-optimal greedy policy of the learned reward, evaluated under the true one),
reported as mean ± std over seeds.
Pure standard library; prints a Markdown table.

--smoke: the same code on a 10×10 objectworld and an 8×8 gridworld, 2 seeds, 4 and 8
demonstrations (seconds).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

# name → the `irl learn` arguments (mce: no penalty, planned from the MDP's initial
# distribution; mce-l2: a small L2 penalty, which gives the likelihood a maximiser when the
# features separate the demonstrations; mce-auto: mce's defaults, the L2 weight chosen by
# cross-validated occupancy and planning from the demonstrations' first states)
ALGOS = {
    "maxent": ["maxent"],
    "mce": ["mce", "--l2", "0", "--init", "mdp"],
    "mce-l2": ["mce", "--l2", "0.01", "--init", "mdp"],
    "mce-auto": ["mce"],
    "projection": ["projection"],
    "max-margin": ["max-margin"],
}
WORLDS = {
    "objectworld": ["env", "objectworld", "--horizon", "20"],
    "gridworld": ["env", "gridworld", "--size", "16", "--slip", "0.2", "--reward", "corners", "--horizon", "20"],
}


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
    return r.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--irl", default="target/release/irl")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--ns", default="4,8,16,32,64,128")
    ap.add_argument("--beta", default="5")
    ap.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    args = ap.parse_args()
    worlds = WORLDS
    if args.smoke:
        args.seeds, args.ns = 2, "4,8"
        worlds = {"objectworld": WORLDS["objectworld"] + ["--size", "10"],
                  "gridworld": [x if x != "16" else "8" for x in WORLDS["gridworld"]]}
    ns = [int(x) for x in args.ns.split(",")]
    irl = [args.irl, "--quiet"]
    rows = {}
    with tempfile.TemporaryDirectory() as d:
        for world, flags in worlds.items():
            for seed in range(args.seeds):
                m = os.path.join(d, f"{world}{seed}.npz")
                run(irl + flags + ["--seed", str(seed), "--out", m])
                for n in ns:
                    dm = os.path.join(d, f"d{seed}_{n}.npz")
                    run(irl + ["demos", "--mdp", m, "--episodes", str(n), "--seed", str(1000 + seed), "--beta", args.beta, "--out", dm])
                    for algo in ALGOS:
                        r = os.path.join(d, f"r_{algo}.npz")
                        run(irl + ["learn"] + ALGOS[algo] + ["--mdp", m, "--demos", dm, "--out", r])
                        ev = json.loads(run(irl + ["eval", "--mdp", m, "--reward", r]))
                        rows.setdefault((world, n, algo), []).append(ev["evd"])
                print(f"{world} seed {seed} done", file=sys.stderr)
    print("EVD (mean ± std over %d seeds; lower is better)\n" % args.seeds)
    for world in WORLDS:
        print(f"### {world}\n")
        print("| N demos | " + " | ".join(ALGOS) + " |")
        print("|---|" + "---|" * len(ALGOS))
        for n in ns:
            cells = []
            for algo in ALGOS:
                v = rows[(world, n, algo)]
                sd = statistics.stdev(v) if len(v) > 1 else 0.0
                cells.append(f"{statistics.mean(v):.3f} ± {sd:.3f}")
            print(f"| {n} | " + " | ".join(cells) + " |")
        print()


if __name__ == "__main__":
    main()
