#!/usr/bin/env python3
"""imitation's GAIL and AIRL on the seals tasks, from the same demonstrations as our table.

Runs the peer the way its own `imitation.scripts.train_adversarial` does with no named
options beyond the task (imitation 1.0.1, whose defaults these are):
- generator: SB3 PPO, `FeedForward32Policy`, 8 environments, 2048 steps per round
  (n_steps 256), batch 64, 10 epochs, learning rate 3e-4, ent_coef 0;
- discriminator: `BasicRewardNet` (GAIL) / `BasicShapedRewardNet` (AIRL), inputs through
  `RunningNorm`, demo_batch_size 1024, 4 discriminator updates per round, no replay
  buffer beyond the round (gen_replay_buffer_capacity = 2048);
- steps: 1.4M on seals/CartPole-v0 (its `seals_cartpole` config), 1M on
  seals/MountainCar-v0, or --steps.
The environments run in one process (DummyVecEnv, not imitation's default SubprocVecEnv) so
that it uses the same cores as our runs. Every --eval-every steps the policy plays
--eval-episodes deterministic episodes (reset seeds 3000, 3001, ...); the first evaluation at
scaled ≥ 0.9 (random 0, expert 1, from DEMOS/summary.json) gives the steps and the training
seconds to 0.9 (evaluation time excluded). A run stops there unless --full, then the final
policy is scored on --episodes episodes.

Needs its own venv (imitation pins gymnasium 0.29.1):
    python3 -m venv imitation && imitation/bin/pip install imitation seals==0.2.1
    imitation/bin/python bench/imitation_peer.py --demos /work/venvs/demos \
        [--tasks seals/CartPole-v0,seals/MountainCar-v0] [--algos gail,airl] [--seeds 0,1,2] \
        [--out peer.json]

Writes --out (JSON rows) and a markdown table beside it, in the layout of
bench/imitation_table.py.

--smoke: the same code on CartPole-v1 from bench/demos/classic (no --demos needed), GAIL,
seed 0, one round of 2048 generator steps, 2 evaluation episodes, into a temporary --out
(seconds; still needs imitation). A task outside seals/ has episodes of varying length, which
imitation accepts only with allow_variable_horizon, so that is set for such a task.
"""
import os

os.environ.setdefault("CUDA_VISIBLE_DEVICES", "")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)
warnings.filterwarnings("ignore")

import seals  # noqa: E402,F401  (registers the seals/ ids)
from imitation.algorithms.adversarial.airl import AIRL  # noqa: E402
from imitation.algorithms.adversarial.gail import GAIL  # noqa: E402
from imitation.data import serialize  # noqa: E402
from imitation.data.wrappers import RolloutInfoWrapper  # noqa: E402
from imitation.policies.base import FeedForward32Policy  # noqa: E402
from imitation.rewards.reward_nets import BasicRewardNet, BasicShapedRewardNet  # noqa: E402
from imitation.util import logger as imit_logger  # noqa: E402
from imitation.util.networks import RunningNorm  # noqa: E402
from imitation.util.util import make_vec_env  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
from eval_policy_gymnasium import returns_of  # noqa: E402

STEPS = {"seals/CartPole-v0": 1_400_000, "seals/MountainCar-v0": 1_000_000}


def evaluate(policy, env_id, episodes, first_seed):
    """Deterministic returns of an SB3 policy, by the episode loop of our own evaluations."""
    act = lambda obs, _space: policy.predict(obs, deterministic=True)[0]  # noqa: E731
    return returns_of(act, env_id, episodes, first_seed)


def one_run(a, summary, task, algo, seed):
    lo, hi = summary[task]["random_mean_return"], summary[task]["expert_mean_return"]
    scaled = lambda r: (r - lo) / (hi - lo)  # noqa: E731
    rng = np.random.default_rng(seed)
    demos = serialize.load(str(a.demos / f"{task.replace('/', '_')}.npz"))
    venv = make_vec_env(task, n_envs=8, rng=rng, parallel=False,
                        post_wrappers=[lambda env, _: RolloutInfoWrapper(env)])
    gen = PPO(FeedForward32Policy, venv, n_steps=2048 // 8, batch_size=64, n_epochs=10,
              learning_rate=3e-4, ent_coef=0.0, seed=seed, device="cpu")
    net_cls = {"gail": BasicRewardNet, "airl": BasicShapedRewardNet}[algo]
    net = net_cls(venv.observation_space, venv.action_space, normalize_input_layer=RunningNorm)
    trainer = {"gail": GAIL, "airl": AIRL}[algo](
        demonstrations=demos, demo_batch_size=1024, n_disc_updates_per_round=4, venv=venv,
        gen_algo=gen, reward_net=net, gen_replay_buffer_capacity=2048,
        allow_variable_horizon=not task.startswith("seals/"),
        custom_logger=imit_logger.configure(str(a.log_dir / f"{task.replace('/', '_')}_{algo}_{seed}"), ["csv"]))
    total = a.steps or STEPS[task]
    per = trainer.gen_train_timesteps
    rounds = total // per
    row = dict(task=task, algo=f"imitation {algo}", seed=seed, steps=rounds * per)
    train_s, evals, next_eval = 0.0, [], a.eval_every
    for r in range(rounds):
        t0 = time.perf_counter()
        trainer.train_gen(per)
        for _ in range(trainer.n_disc_updates_per_round):
            trainer.train_disc()
        train_s += time.perf_counter() - t0
        done = (r + 1) * per
        if done >= next_eval or r + 1 == rounds:
            next_eval += a.eval_every
            m = float(np.mean(evaluate(gen.policy, task, a.eval_episodes, a.eval_seed)))
            evals.append((done, round(train_s, 2), m))
            print(f"{task} imitation {algo} seed {seed}: {done} steps, {train_s:.0f} s, "
                  f"return {m:.1f} (scaled {scaled(m):.2f})", file=sys.stderr, flush=True)
            if scaled(m) >= 0.9 and "steps_to_0.9" not in row:
                row["steps_to_0.9"], row["seconds_to_0.9"] = done, round(train_s, 2)
                if not a.full:
                    row["steps"] = done
                    break
    rets = evaluate(gen.policy, task, a.episodes, a.eval_seed)
    row.update(seconds=round(train_s, 2), evals=evals, returns=rets,
               mean_return=float(np.mean(rets)), scaled=scaled(float(np.mean(rets))))
    return row


def table(rows):
    out = ["| task | algo | scaled return (mean) | per seed | steps (per seed) | training seconds (mean) | steps / seconds to 0.9 (per seed) |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for task, algo in dict.fromkeys((r["task"], r["algo"]) for r in rows):
        rs = [r for r in rows if r["task"] == task and r["algo"] == algo]
        to = ", ".join("—" if r.get("steps_to_0.9") is None else
                       f"{r['steps_to_0.9'] // 1000}k / {r['seconds_to_0.9']:.0f} s" for r in rs)
        out.append(f"| {task} | {algo} | {np.mean([r['scaled'] for r in rs]):.2f} | "
                   + ", ".join(f"{r['scaled']:.2f}" for r in rs) + " | "
                   + ", ".join(f"{r['steps'] // 1000}k" for r in rs)
                   + f" | {np.mean([r['seconds'] for r in rs]):.0f} | {to} |")
    return "\n".join(out)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--demos", type=Path, help="tools/make_sb3_demos.py's --out (required)")
    p.add_argument("--tasks", default=",".join(STEPS))
    p.add_argument("--algos", default="gail,airl")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--steps", type=int, default=None, help="generator steps (default: per task)")
    p.add_argument("--eval-every", type=int, default=40_960)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--eval-seed", type=int, default=3000)
    p.add_argument("--full", action="store_true", help="train all steps even after 0.9")
    p.add_argument("--out", type=Path, default=Path("imitation_peer.json"))
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    if a.smoke:
        smoke_dir = tempfile.TemporaryDirectory()  # removed at exit
        a.demos = Path(__file__).resolve().parent / "demos" / "classic"
        a.tasks, a.algos, a.seeds, a.steps = "CartPole-v1", "gail", "0", 2048
        a.eval_every, a.eval_episodes, a.episodes = 2048, 2, 2
        a.out = Path(smoke_dir.name) / "imitation_peer.json"
    elif a.demos is None:
        p.error("--demos is required")
    a.log_dir = a.out.with_name(a.out.stem + "_logs")
    summary = json.loads((a.demos / "summary.json").read_text())
    rows = [one_run(a, summary, t, x, int(s)) for t in a.tasks.split(",")
            for x in a.algos.split(",") for s in a.seeds.split(",")]
    a.out.write_text(json.dumps(rows, indent=1) + "\n")
    md = table(rows)
    a.out.with_suffix(".md").write_text(md + "\n")
    print(md)


if __name__ == "__main__":
    main()
