#!/usr/bin/env python3
"""The off-policy RL table: `irl train sac|td3|dqn|soft-q --env ID --steps N --seed S` with the
built-in defaults, each saved file judged by Gymnasium running it with numpy alone
(tools/eval_policy_gymnasium.py, deterministic episodes), beside a reference: rl-baselines3-zoo's
published mean for SAC and TD3 at the same budget, the bar this project holds DQN and soft Q to.

    python bench/offpolicy_table.py [--algos dqn,soft-q,sac] [--tasks CartPole-v1,...]
        [--seeds 0,1,2] [--steps TASK=N ...] [--episodes 50] [--irl target/release/irl]
        [--out bench/results/offpolicy_rl.json] [--smoke]

Run with a Python that has gymnasium (with mujoco for the MuJoCo tasks), numpy and
safetensors. Writes --out (a JSON list, one row per run) after every run, and a markdown table
beside it; a run already in --out (same algo, task, seed, steps) is not run again, so a killed
table goes on where it stopped. A row: algo, task, seed, steps, the result line's `seconds`
(wall clock of the whole `irl train`, which shares the machine with whatever else ran: see the
row's `load_before`), the run's last evaluation (`eval_mean_return`: irl's own episodes),
Gymnasium's mean and std over --episodes, and the reference at the reference's budget.

--smoke: the same code, seed 0, dqn on CartPole-v1 for 1000 steps and sac on Pendulum-v1 for
600 steps with 16 × 16 networks, 2 evaluation episodes, into a temporary --out.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))

# Budgets and references: rl-baselines3-zoo's published means (benchmark.md; one run each,
# deterministic evaluation) for SAC; for DQN and soft Q the bars this project holds them to
# (CartPole-v1 500, Acrobot-v1 at least -90, MountainCar-v0 at least -120) at the zoo's budgets;
# for SAC on the pendulums and Reacher (no zoo entry) the bars "solved": InvertedPendulum-v5
# 1000, InvertedDoublePendulum-v5 9000, Reacher-v5 Gymnasium's reward_threshold of -3.75.
REFERENCE = {
    ("dqn", "CartPole-v1"): (50_000, 500.0, "bar"),
    ("dqn", "Acrobot-v1"): (100_000, -90.0, "bar"),
    ("dqn", "MountainCar-v0"): (120_000, -120.0, "bar"),
    ("sac", "Pendulum-v1"): (20_000, -157.0, "zoo"),
    ("sac", "MountainCarContinuous-v0"): (50_000, 94.7, "zoo"),
    ("sac", "Hopper-v5"): (1_000_000, 2325.5, "zoo"),
    ("sac", "HalfCheetah-v5"): (1_000_000, 9535.5, "zoo"),
    ("sac", "Walker2d-v5"): (1_000_000, 3863.2, "zoo"),
    ("sac", "Ant-v5"): (1_000_000, 4615.8, "zoo"),
    ("sac", "Humanoid-v5"): (2_000_000, 6232.0, "zoo"),
    ("sac", "InvertedPendulum-v5"): (30_000, 1000.0, "bar"),
    ("sac", "InvertedDoublePendulum-v5"): (100_000, 9000.0, "bar"),
    ("sac", "Reacher-v5"): (200_000, -3.75, "bar"),
    ("td3", "Hopper-v5"): (1_000_000, 3606.4, "zoo"),
    ("td3", "HalfCheetah-v5"): (1_000_000, 9655.7, "zoo"),
    ("td3", "Walker2d-v5"): (1_000_000, 4717.8, "zoo"),
    ("td3", "Ant-v5"): (1_000_000, 5813.3, "zoo"),
}
for (a, t), v in list(REFERENCE.items()):
    if a == "dqn":
        REFERENCE[("soft-q", t)] = v


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algos", default="dqn,soft-q,sac,td3")
    p.add_argument("--tasks", default=None, help="comma-separated; default: every task of the algos")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--steps", nargs="*", default=[], help="TASK=N overrides of the zoo's budgets")
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--irl", default=str(ROOT / "target" / "release" / "irl"))
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "offpolicy_rl.json")
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    import eval_policy_gymnasium as ev  # noqa: E402 (gymnasium, safetensors)

    extra = {}
    if a.smoke:
        runs = [("dqn", "CartPole-v1", 0, 1000), ("sac", "Pendulum-v1", 0, 600)]
        extra = {"dqn": ["--set", "hidden=[16,16]", "--set", "learning_starts=200"],
                 "sac": ["--set", "hidden=[16,16]", "--set", "learning_starts=200"]}
        a.episodes = 2
        a.out = Path(tempfile.mkdtemp()) / "offpolicy_rl.json"
    else:
        budgets = dict(s.split("=", 1) for s in a.steps)
        algos = a.algos.split(",")
        tasks = a.tasks.split(",") if a.tasks else None
        runs = [(algo, task, int(seed), int(budgets.get(task, steps)))
                for algo in algos for (al, task), (steps, _, _) in REFERENCE.items()
                if al == algo and (tasks is None or task in tasks)
                for seed in a.seeds.split(",")]
    rows = json.loads(a.out.read_text()) if a.out.exists() else []
    done = {(r["algo"], r["task"], r["seed"], r["steps"]) for r in rows}
    for algo, task, seed, steps in runs:
        if (algo, task, seed, steps) in done:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            pol = Path(tmp) / "p.safetensors"
            load = os.getloadavg()[0]
            cmd = [a.irl, "--quiet", "train", algo, "--env", task, "--steps", str(steps),
                   "--seed", str(seed), "--out", str(pol), *extra.get(algo, [])]
            if a.smoke:
                cmd += ["--set", "evaluations=1", "--set", "eval_episodes=1"]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            line = json.loads(out.strip().splitlines()[-1])
            returns = ev.episode_returns(str(pol), task, a.episodes, 0)
        import numpy as np
        ref = REFERENCE.get((algo, task), (None, None, None))
        at_budget = ref[0] == steps
        row = dict(algo=algo, task=task, seed=seed, steps=steps, seconds=line["seconds"],
                   load_before=round(load, 2), eval_mean_return=line.get("eval_mean_return"),
                   gym_mean_return=float(np.mean(returns)), gym_std_return=float(np.std(returns)),
                   gym_episodes=a.episodes, reference_return=ref[1] if at_budget else None,
                   reference=ref[2] if at_budget else None)
        rows.append(row)
        rows.sort(key=lambda r: (r["algo"], r["task"], r["steps"], r["seed"]))
        tmp_out = a.out.with_suffix(".tmp")
        tmp_out.write_text(json.dumps(rows, indent=1) + "\n")
        os.replace(tmp_out, a.out)
        write_md(rows, a.out.with_suffix(".md"))
        print(json.dumps(row), flush=True)


def write_md(rows, path):
    head = "| algo | task | steps | seed | Gymnasium return | irl's last evaluation | reference | seconds |"
    lines = [head, "|" + "---|" * 8]
    for r in rows:
        zoo = "" if r["reference_return"] is None else f"{r['reference']} {r['reference_return']:.1f}"
        ev = "" if r["eval_mean_return"] is None else f"{r['eval_mean_return']:.1f}"
        lines.append(f"| {r['algo']} | {r['task']} | {r['steps']} | {r['seed']} | "
                     f"{r['gym_mean_return']:.1f} ± {r['gym_std_return']:.1f} | {ev} | {zoo} | "
                     f"{r['seconds']:.0f} |")
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
