#!/usr/bin/env python3
"""PPO on CartPole-v1, 100k steps, rl-baselines3-zoo's settings: `irl train ppo` against
Stable-Baselines3, in the same run on the same machine. Each trained policy is scored by 50
deterministic episodes (ours with tools/eval_policy_gymnasium.py in Gymnasium 1.4.0, SB3's with
its own evaluate_policy). Prints one JSON line per trainer and the time ratio.

    /work/venvs/peers/bin/python bench/rl_vs_sb3.py [--seed 0] [--threads 2]
        [--irl target/release/irl] [--eval-python PYTHON] [--smoke]

Needs stable-baselines3 and torch in the interpreter that runs it; the Gymnasium check of our
policy runs in --eval-python (default: the same interpreter), which needs gymnasium 1.4.0,
numpy and safetensors.

--smoke: the same code with 1024 training steps each and 2 evaluation episodes (seconds).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def ours(a, tmp):
    out = os.path.join(tmp, "p.safetensors")
    t0 = time.perf_counter()
    subprocess.run([a.irl, "--quiet", "train", "ppo", "--env",
                    "CartPole-v1", "--steps", str(a.steps), "--seed", str(a.seed), "--out", out],
                   check=True, stdout=subprocess.DEVNULL)
    secs = time.perf_counter() - t0
    ev = subprocess.run([a.eval_python, os.path.join(ROOT, "tools/eval_policy_gymnasium.py"),
                         out, "--episodes", str(a.episodes)],
                        check=True, capture_output=True, text=True)
    return secs, json.loads(ev.stdout)["mean_return"]


def sb3(seed, threads, steps=100_000, episodes=50):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    torch.set_num_threads(threads)
    t0 = time.perf_counter()
    env = make_vec_env("CartPole-v1", n_envs=8, seed=seed)
    lin = lambda v: (lambda f: f * v)  # noqa: E731
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98,
                n_epochs=20, ent_coef=0.0, learning_rate=lin(1e-3), clip_range=lin(0.2),
                seed=seed, device="cpu")
    model.learn(steps)
    secs = time.perf_counter() - t0
    mean, _ = evaluate_policy(model, make_vec_env("CartPole-v1", n_envs=1, seed=seed + 100),
                              n_eval_episodes=episodes, deterministic=True)
    return secs, float(mean)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--irl", default=os.path.join(ROOT, "target/release/irl"))
    p.add_argument("--eval-python", default=sys.executable,
                   help="the interpreter of the Gymnasium check (gymnasium, numpy, safetensors)")
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    a.steps, a.episodes = (1024, 2) if a.smoke else (100_000, 50)
    with tempfile.TemporaryDirectory() as tmp:
        t_ours, r_ours = ours(a, tmp)
    t_sb3, r_sb3 = sb3(a.seed, a.threads, a.steps, a.episodes)
    print(json.dumps({"trainer": "irl", "seconds": round(t_ours, 2), "mean_return": r_ours}))
    print(json.dumps({"trainer": "sb3", "seconds": round(t_sb3, 2), "mean_return": r_sb3}))
    print(json.dumps({"sb3_over_irl_time": round(t_sb3 / t_ours, 2)}))


if __name__ == "__main__":
    sys.exit(main())
