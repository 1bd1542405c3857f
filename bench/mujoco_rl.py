#!/usr/bin/env python3
"""PPO and TRPO experts on Gymnasium's MuJoCo tasks: `irl train` against Stable-Baselines3, in
one run on one machine.

Ours: `irl train ALGO --env TASK --steps N --seed S` with the built-in per-task defaults (the
binary built with `cargo build --release --features mujoco`), the saved file judged by
Gymnasium running it with numpy alone (tools/eval_policy_gymnasium.py, deterministic actions).
SB3: PPO with rl-baselines3-zoo's settings for the task (the entries of
tools/make_sb3_demos.py), and PPO with our settings (SB3's defaults with VecNormalize and a
linearly annealed learning rate, what `irl train ppo` uses on these tasks) for a like-for-like
speed ratio, each timed for `--sb3-steps` (steps per second settle after a few updates; at the
full budget their returns are scored too). Torch runs on one thread, as `irl train` does.

    /work/venvs/peers/bin/python bench/mujoco_rl.py [--tasks Hopper-v5 ...] [--algos ppo trpo]
        [--seeds 0 1 2] [--steps 1000000] [--sb3-steps 100000] [--episodes 10] [--json OUT] [--smoke]

Needs stable-baselines3, gymnasium[mujoco]==1.4.0, mujoco==3.17.0 and safetensors in that venv.
Prints a markdown table (returns: mean over the episodes; seconds: wall clock of the training).

--smoke: the same code on Hopper-v5, PPO only, 2048 steps for each trainer, 1 evaluation
episode (seconds; still the binary with the MuJoCo tasks).
"""
import argparse
import functools
import json
import operator
import os
import resource
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("CUDA_VISIBLE_DEVICES", "")
os.environ.setdefault("OMP_NUM_THREADS", "1")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
TASKS = ["Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Swimmer-v5", "Ant-v5"]


def cpu_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def ours(irl, algo, task, seed, steps, episodes, tmp):
    out = os.path.join(tmp, f"{algo}-{task}-{seed}.safetensors")
    t0, c0 = time.perf_counter(), cpu_children()
    subprocess.run([irl, "--quiet", "train", algo, "--env", task, "--steps", str(steps), "--seed",
                    str(seed), "--out", out], check=True, stdout=subprocess.DEVNULL)
    wall, cpu = time.perf_counter() - t0, cpu_children() - c0
    import eval_policy_gymnasium as ev
    rets = ev.episode_returns(out, task, episodes, 0)
    return dict(impl="irl", algo=algo, task=task, seed=seed, steps=steps, wall_s=round(wall, 1),
                cpu_s=round(cpu, 1), steps_per_s=round(steps / wall), mean_return=float(sum(rets) / len(rets)))


def sb3(task, settings, seed, steps, full, episodes):
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize
    torch.set_num_threads(1)
    if settings == "zoo":
        import make_sb3_demos
        spec = make_sb3_demos.TASKS[task]
        if spec["algo"] != "ppo":  # Ant-v5: the zoo tunes SAC; its PPO is `mujoco-defaults`
            spec = make_sb3_demos.zoo_mujoco()
        kwargs, norm = spec["kwargs"], spec["normalize"]
    else:
        kwargs = dict(learning_rate=functools.partial(operator.mul, 3e-4),
                      gamma=0.9999 if task == "Swimmer-v5" else 0.99)
        norm = dict(norm_obs=True, norm_reward=True)
    venv = VecNormalize(make_vec_env(task, n_envs=1, seed=seed), **norm)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **kwargs)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    row = dict(impl=f"sb3 ppo ({settings} settings)", algo="ppo", task=task, seed=seed, steps=steps,
               wall_s=round(wall, 1), cpu_s=round(cpu, 1), steps_per_s=round(steps / wall), mean_return=None)
    if full:
        venv.training = False
        env = gym.make(task)
        rets = []
        for ep in range(episodes):
            obs, _ = env.reset(seed=ep)
            total, done = 0.0, False
            while not done:
                a, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
                obs, r, term, trunc, _ = env.step(np.clip(a, env.action_space.low, env.action_space.high))
                total += r
                done = term or trunc
            rets.append(total)
        row["mean_return"] = float(np.mean(rets))
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--irl", default=os.path.join(ROOT, "target", "release", "irl"))
    p.add_argument("--tasks", nargs="+", default=TASKS, choices=TASKS)
    p.add_argument("--algos", nargs="+", default=["ppo", "trpo"], choices=["ppo", "trpo"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0])
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--sb3-steps", type=int, default=100_000, help="0: no SB3 runs")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--json", help="also write the rows here")
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    if a.smoke:
        a.tasks, a.algos, a.seeds = ["Hopper-v5"], ["ppo"], [0]
        a.steps, a.sb3_steps, a.episodes = 2048, 2048, 1
    rows = []
    print("| task | trainer | steps | seed | wall s | CPU s | steps/s | mean return |")
    print("|---|---|---|---|---|---|---|---|")

    def show(r):
        ret = "—" if r["mean_return"] is None else f"{r['mean_return']:.1f}"
        print(f"| {r['task']} | {r['impl'] if r['impl'] != 'irl' else 'irl ' + r['algo']} | "
              f"{r['steps']:,} | {r['seed']} | {r['wall_s']} | {r['cpu_s']} | {r['steps_per_s']:,} | {ret} |",
              flush=True)
        rows.append(r)

    with tempfile.TemporaryDirectory() as tmp:
        for task in a.tasks:
            for algo in a.algos:
                for seed in a.seeds:
                    show(ours(a.irl, algo, task, seed, a.steps, a.episodes, tmp))
            if a.sb3_steps:
                for settings in ("zoo", "ours"):
                    show(sb3(task, settings, a.seeds[0], a.sb3_steps, a.sb3_steps >= a.steps, a.episodes))
    if a.sb3_steps:
        print()
        for task in a.tasks:
            mine = [r for r in rows if r["task"] == task and r["impl"] == "irl" and r["algo"] == "ppo"]
            for r in rows:
                if r["task"] == task and r["impl"].startswith("sb3") and mine:
                    ratio = (sum(m["steps_per_s"] for m in mine) / len(mine)) / r["steps_per_s"]
                    print(f"{task}: irl ppo steps/s / {r['impl']} steps/s = {ratio:.1f}x")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
