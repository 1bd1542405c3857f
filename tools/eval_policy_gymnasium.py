#!/usr/bin/env python3
"""Run a policy that `irl train` saved (.safetensors) in Gymnasium, with numpy alone.

The file layout is the one of docs/interfaces.md §5: tensors `layers.{i}.weight` (out, in) and
`layers.{i}.bias`, metadata `activation` (tanh, or relu) between layers; optional
`obs_mean`/`obs_std` (input = clip((obs - mean) / std, -10, 10)); metadata `env`, `action`.
Actions are deterministic: argmax of the logits, the mean clipped to the bounds, or with
metadata `squash` = `tanh` (SAC's squashed Gaussian) low + (tanh(mean) + 1)(high - low)/2.

    /work/venvs/gym/bin/python tools/eval_policy_gymnasium.py P.safetensors [--episodes 50] [--seed 0]

prints one JSON object: env, episodes, mean_return, std_return, returns.
"""
import argparse
import json
import sys

import gymnasium as gym
import numpy as np


def load(path):
    from safetensors import safe_open  # here, so that returns_of needs only gymnasium

    with safe_open(path, framework="numpy") as f:
        meta = f.metadata() or {}
        tensors = {k: f.get_tensor(k).astype(np.float64) for k in f.keys()}
    layers = []
    i = 0
    while f"layers.{i}.weight" in tensors:
        layers.append((tensors[f"layers.{i}.weight"], tensors[f"layers.{i}.bias"]))
        i += 1
    if not layers:
        sys.exit(f"{path}: no tensors layers.0.weight")
    return meta, tensors, layers


def act(obs, meta, tensors, layers, space):
    x = np.asarray(obs, dtype=np.float64)
    if "obs_mean" in tensors:
        x = np.clip((x - tensors["obs_mean"]) / tensors["obs_std"], -10.0, 10.0)
    relu = meta.get("activation") == "relu"
    for j, (w, b) in enumerate(layers):
        x = w @ x + b
        if j + 1 < len(layers):
            x = np.maximum(x, 0.0) if relu else np.tanh(x)
    if meta.get("action") == "discrete":
        return int(np.argmax(x))
    if meta.get("squash") == "tanh":
        x = space.low + (np.tanh(x) + 1.0) * 0.5 * (space.high - space.low)
    return np.clip(x, space.low, space.high).astype(space.dtype)


def returns_of(act_fn, env_id, episodes, seed0):
    """Returns of `episodes` Gymnasium episodes of `act_fn(obs, action_space)`, reset seeds seed0,
    seed0 + 1, … (also bench/imitation_peer.py's, for the peer's policies)."""
    if env_id.startswith("seals/"):
        import seals  # noqa: F401  (registers the seals/ ids)
    env = gym.make(env_id)
    returns = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed0 + ep)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(act_fn(obs, env.action_space))
            total += float(r)
            done = term or trunc
        returns.append(total)
    return returns


def episode_returns(policy, env_id, episodes, seed0):
    """Returns of `episodes` Gymnasium episodes of the policy file, reset seeds seed0, seed0 + 1, …"""
    meta, tensors, layers = load(policy)
    return returns_of(lambda obs, space: act(obs, meta, tensors, layers, space),
                      env_id, episodes, seed0)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("policy")
    p.add_argument("--env", default=None, help="Gymnasium id (default: the file's metadata)")
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    meta, tensors, layers = load(a.policy)
    env_id = a.env or meta.get("env")
    if not env_id:
        sys.exit(f"{a.policy}: no `env` in the metadata; pass --env")
    returns = episode_returns(a.policy, env_id, a.episodes, a.seed)
    r = np.array(returns)
    print(json.dumps({"env": env_id, "episodes": a.episodes, "mean_return": float(r.mean()),
                      "std_return": float(r.std()), "returns": returns}))


if __name__ == "__main__":
    main()
