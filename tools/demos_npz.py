"""Roll a deterministic policy out in Gymnasium and save imitation's npz layout.

One copy of the rollout, the file layout and the summary entry, shared by
tools/make_sb3_demos.py (Stable-Baselines3 experts) and tools/make_policy_demos.py (policy
files that `irl train` saved, run with numpy alone). Needs gymnasium and numpy only.
The layout is described in make_sb3_demos.py's docstring.
"""
import json

import gymnasium as gym
import numpy as np

DEMO_SEED0 = 1000  # episode i is rolled out from env.reset(seed=DEMO_SEED0 + i)
RANDOM_SEEDS = range(2000, 2100)


def safe(task):
    return task.replace("/", "_")


def make_env(task):
    if task.startswith("seals/"):
        import seals  # noqa: F401  (registers the seals/ ids)
    return gym.make(task)


def run_episode(env, seed, policy):
    """One episode from `env.reset(seed=seed)`; returns obs, acts, rews, terminated, truncated."""
    obs, _ = env.reset(seed=seed)
    observations, actions, rewards = [obs], [], []
    box = isinstance(env.action_space, gym.spaces.Box)
    while True:
        a = policy(obs)
        if box:
            a = np.clip(np.asarray(a, dtype=env.action_space.dtype), env.action_space.low,
                        env.action_space.high)
        else:
            a = int(a)
        obs, r, term, trunc, _ = env.step(a)
        observations.append(obs)
        actions.append(a)
        rewards.append(float(r))
        if term or trunc:
            return observations, actions, rewards, bool(term), bool(trunc)


def save_npz(path, episodes, box, obs_dtype=np.float32):
    obs = np.concatenate([np.asarray(e[0], dtype=obs_dtype) for e in episodes])
    if box:
        acts = np.concatenate([np.asarray(e[1], dtype=np.float32).reshape(len(e[1]), -1)
                               for e in episodes])
    else:
        acts = np.concatenate([np.asarray(e[1], dtype=np.int64) for e in episodes])
    lengths = [len(e[1]) for e in episodes]
    arrays = dict(
        obs=obs.reshape(len(obs), -1),
        acts=acts,
        indices=np.cumsum(lengths[:-1]).astype(np.int64),
        terminal=np.array([e[3] or e[4] for e in episodes], dtype=bool),
        rews=np.concatenate([np.asarray(e[2], dtype=np.float32) for e in episodes]),
        infos=np.zeros(sum(lengths), dtype=np.int64),
    )
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)


def random_returns(task):
    env = make_env(task)
    out = []
    for s in RANDOM_SEEDS:
        env.action_space.seed(s)
        _, _, rews, _, _ = run_episode(env, s, lambda _obs: env.action_space.sample())
        out.append(sum(rews))
    return out


def write_demos(out, task, act, n_episodes, expert, name=None):
    """Roll `act(obs)` out for `n_episodes` episodes into OUT/<name>.npz (`name` defaults to
    the task's) and record the file, the expert's returns and a uniform-random policy's in
    OUT/summary.json under `name` (`expert`: a dict naming where the policy came from).
    Returns the summary entry."""
    name = name or safe(task)
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    env = make_env(task)
    box = isinstance(env.action_space, gym.spaces.Box)
    seeds = range(DEMO_SEED0, DEMO_SEED0 + n_episodes)
    episodes = [run_episode(env, s, act) for s in seeds]
    path = out / f"{name}.npz"
    save_npz(path, episodes, box, env.observation_space.dtype)
    ret = np.array([sum(e[2]) for e in episodes])
    rnd = np.array(random_returns(task))
    summary[task if name == safe(task) else name] = s = dict(
        task=task, file=path.name, bytes=path.stat().st_size, expert=expert,
        demo_seeds=[seeds.start, seeds.stop - 1],
        expert_mean_return=float(ret.mean()), expert_std_return=float(ret.std()),
        expert_returns=ret.tolist(),
        episode_lengths=[len(e[1]) for e in episodes],
        n_terminated=sum(e[3] for e in episodes),
        n_truncated=sum(e[4] and not e[3] for e in episodes),
        random_seeds=[RANDOM_SEEDS.start, RANDOM_SEEDS.stop - 1],
        random_mean_return=float(rnd.mean()), random_std_return=float(rnd.std()),
    )
    print(f"  expert {s['expert_mean_return']:.1f} ± {s['expert_std_return']:.1f}, random "
          f"{s['random_mean_return']:.1f}; lengths {s['episode_lengths']}; terminated "
          f"{s['n_terminated']}, truncated {s['n_truncated']}; {path} ({s['bytes']} bytes)",
          flush=True)
    tmp = summary_path.with_name(summary_path.name + ".tmp")
    tmp.write_text(json.dumps(summary, indent=1) + "\n")
    tmp.rename(summary_path)
    return s
