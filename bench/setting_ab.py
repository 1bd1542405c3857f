#!/usr/bin/env python3
"""One adversarial setting at several values on the same demonstrations, seeds and steps.

For each (demonstrations, algo, seed, value) it runs

    irl learn ALGO --env ENV --demos D.npz --steps N --seed S --set KEY=VALUE --out P --quiet

and keeps the result line's deterministic evaluation of the written file
(`saved_eval_mean_return`: 10 episodes on the run's evaluation seeds), the training return of
the last 100 episodes, the episode count and the seconds. Rows go to --out, a JSON list that
is extended: a run already there is not run again.

    python bench/setting_ab.py --key learner_decay --values 1,0.9,0.5 \\
        --run gail:CartPole-v1:bench/demos/classic/CartPole-v1_irl-ppo@8k.npz:100000 \\
        --seeds 0,1,2 [--irl target/release/irl] [--out bench/results/learner_decay_ab.json]

--smoke: one 4096-step GAIL run per value on CartPole-v1 from a demonstrator `irl` trains in
seconds (the same code, seconds).
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def learn(irl, algo, env, demos, steps, seed, key, value, out_dir):
    tag = f"{Path(demos).stem}_{algo}_{key}_{value}_{seed}"
    cmd = [irl, "learn", algo, "--env", env, "--demos", str(demos), "--steps", str(steps),
           "--seed", str(seed), "--set", f"{key}={value}",
           "--out", str(Path(out_dir) / f"{tag}.safetensors"), "--quiet"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
    line = json.loads(r.stdout.strip().splitlines()[-1])
    return dict(algo=algo, env=env, demos=Path(demos).name, steps=steps, seed=seed,
                key=key, value=value, demo_mean_return=line["demo_mean_return"],
                demo_terminated=line["demo_terminated"],
                eval_mean_return=line["saved_eval_mean_return"],
                eval_std_return=line["saved_eval_std_return"],
                train_mean_return_last100=line["train_mean_return_last100"],
                episodes=line["episodes"], seconds=round(time.perf_counter() - t0, 2),
                cmd=" ".join(cmd[:-3]))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--key", required=True, help="the setting (`irl learn ALGO --set KEY=…`)")
    p.add_argument("--values", required=True, help="comma-separated values")
    p.add_argument("--run", action="append", default=[], metavar="ALGO:ENV:DEMOS:STEPS")
    p.add_argument("--seeds", default="0")
    p.add_argument("--irl", default="target/release/irl")
    p.add_argument("--out", type=Path, default=Path("setting_ab.json"))
    p.add_argument("--smoke", action="store_true")
    a = p.parse_args()
    tmp = tempfile.TemporaryDirectory()
    if a.smoke:
        expert = Path(tmp.name) / "e.safetensors"
        demos = Path(tmp.name) / "d.npz"
        subprocess.run([a.irl, "train", "ppo", "--env", "CartPole-v1", "--steps", "8000",
                        "--seed", "0", "--out", str(expert), "--quiet"], check=True,
                       capture_output=True)
        subprocess.run([a.irl, "rollout", "--env", "CartPole-v1", "--policy", str(expert),
                        "--episodes", "4", "--deterministic", "--out", str(demos), "--quiet"],
                       check=True, capture_output=True)
        a.run, a.seeds = [f"gail:CartPole-v1:{demos}:4096"], "0"
        a.out = Path(tmp.name) / "rows.json"
    rows = json.loads(a.out.read_text()) if a.out.exists() else []
    done = {(r["algo"], r["env"], r["demos"], r["steps"], r["seed"], r["key"], r["value"])
            for r in rows}
    for spec in a.run:
        algo, env, rest = spec.split(":", 2)
        demos, steps = rest.rsplit(":", 1)
        for seed in [int(s) for s in a.seeds.split(",")]:
            for value in a.values.split(","):
                k = (algo, env, Path(demos).name, int(steps), seed, a.key, value)
                if k in done:
                    continue
                row = learn(a.irl, algo, env, demos, int(steps), seed, a.key, value, tmp.name)
                rows.append(row)
                print(json.dumps(row), flush=True)
                t = a.out.with_name(a.out.name + ".tmp")
                t.write_text(json.dumps(rows, indent=1) + "\n")
                t.rename(a.out)


if __name__ == "__main__":
    main()
