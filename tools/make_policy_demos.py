#!/usr/bin/env python3
"""Demonstrations from a policy file that `irl train` saved, rolled out by Gymnasium.

For a task whose Stable-Baselines3 expert is out of reach on this machine (Ant-v5: SB3's SAC
needs hours for the zoo's 1e6 steps on one core, and its PPO expert is weak;
docs/design/defaults.md), the demonstrator is an `irl train` policy instead. The policy file
runs in Gymnasium with numpy alone (the loader of tools/eval_policy_gymnasium.py:
deterministic action, the mean clipped to the bounds), from
reset seeds 1000, 1001, ..., and the episodes are saved in imitation's npz layout with an entry
in OUT/summary.json, exactly as tools/make_sb3_demos.py does for its experts (the rollout is
the same code, tools/demos_npz.py). The policy is copied to OUT/experts/<task>.safetensors.

    python tools/make_policy_demos.py --task Ant-v5 --policy ant.safetensors --out bench/demos \
        [--episodes 25] [--train "irl train ppo --env Ant-v5 ..."] [--train-seconds 900]

`--train` and `--train-seconds` are recorded in the summary (how the policy was made).
Needs gymnasium, numpy and safetensors.
"""
import argparse
import hashlib
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from demos_npz import make_env, safe, write_demos  # noqa: E402
from eval_policy_gymnasium import act, load  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", required=True, help="Gymnasium id")
    p.add_argument("--policy", required=True, type=Path, help="`irl train`'s .safetensors")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--episodes", type=int, default=25)
    p.add_argument("--train", default="", help="the command that made the policy (recorded)")
    p.add_argument("--train-seconds", type=float, default=None, help="its wall-clock (recorded)")
    a = p.parse_args()
    if a.episodes < 1:
        sys.exit(f"--episodes: expected at least 1, got {a.episodes}")
    meta, tensors, layers = load(a.policy)
    if meta.get("env") not in (None, a.task):
        sys.exit(f"{a.policy}: metadata `env` is {meta['env']!r}, expected {a.task!r}")
    space = make_env(a.task).action_space
    a.out.mkdir(parents=True, exist_ok=True)
    experts = a.out / "experts"
    experts.mkdir(exist_ok=True)
    copy = experts / f"{safe(a.task)}.safetensors"
    if a.policy.resolve() != copy.resolve():
        shutil.copyfile(a.policy, copy)
    print(f"{a.task}: irl policy {a.policy}", flush=True)
    write_demos(a.out, a.task, lambda obs: act(obs, meta, tensors, layers, space), a.episodes,
                dict(algo=f"irl {meta.get('algo', 'policy')}", policy=copy.name,
                     policy_sha256=hashlib.sha256(copy.read_bytes()).hexdigest(),
                     command=a.train, train_wall_s=a.train_seconds))


if __name__ == "__main__":
    main()
