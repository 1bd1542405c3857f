#!/usr/bin/env python3
"""Demonstrations from experts trained OUTSIDE irl: Stable-Baselines3 on Gymnasium.

This is how our users make demonstrations, so these files test `irl learn` on data it did not
write itself. Per task: train one SB3 (or sb3-contrib) expert with tuned hyper-parameters
(seed 0; cached under OUT/experts/, so a re-run skips training), roll out 10 episodes (25 for
the MuJoCo tasks) with the expert's deterministic action from reset seeds 1000, 1001, ...,
and save them in imitation's npz
layout (imitation's pre-1.0 `types.save`, which `imitation.data.serialize.load` still reads):

    obs       float32 or float64 (N + n_traj, obs_dim)  (the env's dtype) each episode's T+1 observations, concatenated; the
                                             last one is the true final observation
    acts      int64 (N,) or float32 (N, act_dim)  actions as passed to the env (clipped to
                                             the bounds for continuous actions)
    indices   int64 (n_traj - 1,)            cumulative action counts, without the last
    terminal  bool (n_traj,)                 True for every episode that ended, as imitation's
                                             rollout code sets it from SB3's `done` (which
                                             includes time-limit truncation)
    rews      float32 (N,)
    infos     int64 zeros (N,)               imitation writes a pickled object array of dicts;
                                             irl's reader skips `infos` and its writer stores
                                             int64 zeros (crates/irl/src/demos.rs), which
                                             loads without pickle; we do the same

written with `np.savez_compressed`, to OUT/<task id with / replaced by _>.npz. OUT/summary.json
records per task the expert's mean/std return over those 10 episodes, a uniform-random
policy's mean return over 100 episodes (seeds 2000..2099), the episode lengths, and how many
episodes ended by termination vs truncation.

    /work/venvs/peers/bin/python tools/make_sb3_demos.py --out DIR [--tasks CartPole-v1 ...]

Needs gymnasium, stable-baselines3, sb3-contrib (only for TQC), seals (for the seals/ ids),
torch. Torch runs on the CPU with one thread.

Hyper-parameters: rl-baselines3-zoo (DLR-RM/rl-baselines3-zoo,
hyperparams/{ppo,dqn,sac}.yml); the seals/ tasks follow the zoo-trained seals experts that
imitation uses (the HumanCompatibleAI/ppo-seals-* model cards on the HuggingFace hub).
"""
import os

os.environ.setdefault("CUDA_VISIBLE_DEVICES", "")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import functools  # noqa: E402
import json  # noqa: E402
import operator  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import torch  # noqa: E402

torch.set_num_threads(1)

from stable_baselines3 import DQN, PPO, SAC  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

from demos_npz import make_env, safe, write_demos  # noqa: E402

TRAIN_SEED = 0


def lin(v):
    """The zoo's `lin_v`: a linear schedule from v down to 0 (of SB3's progress_remaining).
    A partial rather than a lambda, so that its repr (in the cache's fingerprint) is stable."""
    return functools.partial(operator.mul, v)


# One entry per task: algo, env steps, vectorised envs, VecNormalize settings (None: none) and
# the algorithm's keyword arguments, copied from the zoo (the entry named in each comment).
TASKS = {
    # zoo ppo.yml CartPole-v1 (tuned)
    "CartPole-v1": dict(
        algo="ppo", steps=100_000, n_envs=8, normalize=None,
        kwargs=dict(n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98, n_epochs=20,
                    ent_coef=0.0, learning_rate=lin(1e-3), clip_range=lin(0.2)),
    ),
    # zoo dqn.yml Acrobot-v1 (tuned). The zoo's PPO entry wants 1e6 steps; DQN needs 1e5.
    "Acrobot-v1": dict(
        algo="dqn", steps=100_000, n_envs=1, normalize=None,
        kwargs=dict(learning_rate=6.3e-4, batch_size=128, buffer_size=50_000, learning_starts=0,
                    gamma=0.99, target_update_interval=250, train_freq=4, gradient_steps=-1,
                    exploration_fraction=0.12, exploration_final_eps=0.1,
                    policy_kwargs=dict(net_arch=[256, 256])),
    ),
    # zoo ppo.yml MountainCar-v0, with its VecNormalize (observations and rewards). The zoo's
    # DQN entry (1.2e5 steps) is cheaper but often timed out (docs/design/defaults.md).
    "MountainCar-v0": dict(
        algo="ppo", steps=1_000_000, n_envs=16, normalize=dict(norm_obs=True, norm_reward=True),
        kwargs=dict(n_steps=16, gae_lambda=0.98, gamma=0.99, n_epochs=4, ent_coef=0.0),
    ),
    # zoo sac.yml Pendulum-v1: 20k steps, learning rate 1e-3, SB3 defaults otherwise.
    "Pendulum-v1": dict(
        algo="sac", steps=20_000, n_envs=1, normalize=None,
        kwargs=dict(learning_rate=1e-3),
    ),
    # zoo sac.yml MountainCarContinuous-v0 (gSDE; 32 gradient steps every 32 env steps).
    "MountainCarContinuous-v0": dict(
        algo="sac", steps=50_000, n_envs=1, normalize=None,
        kwargs=dict(learning_rate=3e-4, buffer_size=50_000, batch_size=512, ent_coef=0.1,
                    train_freq=32, gradient_steps=32, gamma=0.9999, tau=0.01, learning_starts=0,
                    use_sde=True, policy_kwargs=dict(log_std_init=-3.67, net_arch=[64, 64])),
    ),
    # HumanCompatibleAI/ppo-seals-CartPole-v0 (zoo-trained, the expert imitation uses).
    "seals/CartPole-v0": dict(
        algo="ppo", steps=100_000, n_envs=8, normalize=None,
        kwargs=dict(batch_size=256, clip_range=0.4, ent_coef=0.008508727919228772,
                    gae_lambda=0.9, gamma=0.9999, learning_rate=0.0012403278189645594,
                    max_grad_norm=0.8, n_epochs=10, n_steps=512, vf_coef=0.489343896591493,
                    policy_kwargs=dict(activation_fn=torch.nn.ReLU,
                                       net_arch=dict(pi=[64, 64], vf=[64, 64]))),
    ),
    # HumanCompatibleAI/ppo-seals-MountainCar-v0: reward normalisation, and imitation's
    # NormalizeFeaturesExtractor (running observation normalisation inside the policy), which
    # we replace by VecNormalize's observation normalisation (imitation is not a dependency).
    "seals/MountainCar-v0": dict(
        algo="ppo", steps=1_000_000, n_envs=16, normalize=dict(norm_obs=True, norm_reward=True,
                                                                 gamma=0.99),
        kwargs=dict(batch_size=512, clip_range=0.2, ent_coef=6.4940755116195606e-06,
                    gae_lambda=0.98, gamma=0.99, learning_rate=0.0004476103728105138,
                    max_grad_norm=1.0, n_epochs=20, n_steps=256, vf_coef=0.25988158989488963,
                    policy_kwargs=dict(activation_fn=torch.nn.Tanh,
                                       net_arch=dict(pi=[64, 64], vf=[64, 64]))),
    ),
}


def zoo_mujoco(**kwargs):
    """rl-baselines3-zoo ppo.yml's tuned MuJoCo entries (Hopper/HalfCheetah/Walker2d-v3): one
    env, VecNormalize, and, for three of them, 256×256 ReLU networks with log_std_init=-2."""
    return dict(algo="ppo", steps=1_000_000, n_envs=1, normalize=dict(norm_obs=True, norm_reward=True),
                episodes=25, kwargs=kwargs)


ZOO_NET = dict(log_std_init=-2, ortho_init=False, activation_fn=torch.nn.ReLU,
               net_arch=dict(pi=[256, 256], vf=[256, 256]))

# MuJoCo (mujoco==3.17.0, Gymnasium's v5 tasks): 25 demonstrations each (the GAIL paper's
# largest set).
TASKS.update({
    # Not the zoo's tuned Hopper entry (batch 32, 512 steps, γ 0.999, lr 9.8e-5, 256×256
    # ReLU), whose seed-0 expert stood still (docs/design/defaults.md): the zoo's
    # `mujoco-defaults` with a linearly annealed learning rate (CleanRL's settings).
    "Hopper-v5": zoo_mujoco(learning_rate=lin(3e-4)),
    "HalfCheetah-v5": zoo_mujoco(batch_size=64, n_steps=512, gamma=0.98, learning_rate=2.0633e-05,
                                 ent_coef=0.000401762, clip_range=0.1, n_epochs=20, gae_lambda=0.92,
                                 max_grad_norm=0.8, vf_coef=0.58096, policy_kwargs=ZOO_NET),
    "Walker2d-v5": zoo_mujoco(batch_size=32, n_steps=512, gamma=0.99, learning_rate=5.05041e-05,
                              ent_coef=0.000585045, clip_range=0.1, n_epochs=20, gae_lambda=0.95,
                              max_grad_norm=1.0, vf_coef=0.871923),
    # The zoo's `mujoco-defaults`: SB3's PPO defaults with VecNormalize (Swimmer: γ 0.9999).
    "Swimmer-v5": zoo_mujoco(gamma=0.9999),
    # The zoo trains Ant with off-policy learners (sac.yml / td3.yml Ant-v3); its PPO
    # `mujoco-defaults` expert fell often. sac.yml's Ant entry (SB3's SAC defaults, 10k random
    # steps first) for 300k steps instead of its 1e6, which would take hours on one core; still
    # weak (docs/design/defaults.md). The committed bench/demos/Ant-v5.npz comes from an
    # `irl train ppo` policy instead, rolled out by tools/make_policy_demos.py
    # (bench/demos/README.md).
    "Ant-v5": dict(algo="sac", steps=300_000, n_envs=1, normalize=None, episodes=25,
                   kwargs=dict(learning_starts=10_000)),
})

# Other experts for the same tasks, named TASK:NAME (files OUT/<task>_<name>.npz): demonstrators
# trained with another algorithm, and with `snapshots`, the same run saved on the way (files
# OUT/<task>_<name>@<k>k.npz, rolled out as each snapshot is saved), which gives experts that
# fall often from the run that ends as one that rarely does. zoo sac.yml's MuJoCo entries
# (Hopper/HalfCheetah/Walker2d-v3): SB3's SAC defaults with 10k random steps first, 1e6 steps.
# A run takes hours on one core (docs/design/defaults.md), so each snapshot also saves
# the replay buffer, and a later invocation resumes from the newest snapshot (the summary
# records where; SB3 does not save its random state, so a resumed run is not the bytes of an
# uninterrupted one).
SAC_MUJOCO = dict(algo="sac", steps=1_000_000, n_envs=1, normalize=None, episodes=25,
                  snapshots=list(range(50_000, 1_000_000, 50_000)),
                  kwargs=dict(learning_starts=10_000))
VARIANTS = {f"{t}:sac": SAC_MUJOCO for t in ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5")}

ALGOS = {"ppo": PPO, "dqn": DQN, "sac": SAC}


def algo_class(name):
    if name == "tqc":
        from sb3_contrib import TQC
        return TQC
    return ALGOS[name]


class Expert:
    """A trained model with its (frozen) observation normaliser, if any."""

    def __init__(self, model, vecnorm):
        self.model, self.vecnorm = model, vecnorm

    def act(self, obs):
        x = self.vecnorm.normalize_obs(obs) if self.vecnorm is not None else obs
        a, _ = self.model.predict(x, deterministic=True)
        return a


def fingerprint(spec):
    return json.dumps(spec, default=repr, sort_keys=True)


def env_id(name):
    """The Gymnasium id of a task or a TASK:NAME variant."""
    return name.split(":")[0]


def file_stem(name):
    """OUT/<stem>.npz of a task or a TASK:NAME variant."""
    return safe(name).replace(":", "_")


def load_expert(cls, spec, model_path, norm_path, task):
    model = cls.load(model_path, device="cpu")
    vecnorm = None
    if spec["normalize"] is not None:
        vecnorm = VecNormalize.load(str(norm_path), make_vec_env(lambda: make_env(task), 1))
        vecnorm.training = False
    return Expert(model, vecnorm)


def train_or_load(name, spec, cache, rollout=None):
    """Train the expert (seed 0) or load it from `cache` (if trained with the same spec);
    returns (Expert, info dict, {steps: Expert} of its snapshots). `rollout(steps, expert)` is
    called on each snapshot as training saves it (with `resumed_at`: the snapshot this run
    resumed from, or None)."""
    cache.mkdir(parents=True, exist_ok=True)
    task = env_id(name)
    stem = cache / file_stem(name)
    model_path, norm_path, info_path = (Path(f"{stem}.zip"), Path(f"{stem}_vecnormalize.pkl"),
                                        Path(f"{stem}.json"))
    cls = algo_class(spec["algo"])
    info = json.loads(info_path.read_text()) if info_path.exists() else {}
    snap_path = {k: Path(f"{stem}@{k // 1000}k.zip") for k in spec.get("snapshots", [])}
    if model_path.exists() and info.get("spec") == fingerprint(spec):
        info["cached"] = True
        snaps = {k: load_expert(cls, spec, p, norm_path, task) for k, p in snap_path.items()
                 if p.exists()}
        return load_expert(cls, spec, model_path, norm_path, task), info, snaps

    if task.startswith("seals/"):
        import seals  # noqa: F401
    venv = make_vec_env(task, n_envs=spec["n_envs"], seed=TRAIN_SEED)
    if spec["normalize"] is not None:
        venv = VecNormalize(venv, **spec["normalize"])
    replay = Path(f"{stem}_replay.pkl")
    done = [k for k, p in snap_path.items() if p.exists()]
    resumed = max(done) if done and replay.exists() else None
    if resumed is not None:
        # The replay buffer is saved after the newest snapshot (Snapshots), so it belongs to it.
        model = cls.load(snap_path[resumed], env=venv, device="cpu")
        model.load_replay_buffer(replay)
        print(f"{name}: resuming at {resumed} steps from {snap_path[resumed]}", flush=True)
    else:
        model = cls("MlpPolicy", venv, seed=TRAIN_SEED, device="cpu", verbose=0, **spec["kwargs"])
    t0, c0 = time.time(), time.process_time()
    snapshots = Snapshots(snap_path, replay, rollout and functools.partial(rollout, resumed_at=resumed))
    model.learn(total_timesteps=spec["steps"] - (resumed or 0), callback=snapshots,
                reset_num_timesteps=resumed is None)
    info = dict(algo=spec["algo"], steps=spec["steps"], n_envs=spec["n_envs"],
                normalize=spec["normalize"], train_wall_s=round(time.time() - t0, 1),
                train_cpu_s=round(time.process_time() - c0, 1), spec=fingerprint(spec),
                resumed_at=resumed)
    model.save(model_path)
    vecnorm = None
    if spec["normalize"] is not None:
        venv.save(str(norm_path))
        vecnorm = venv
        vecnorm.training = False
    info_path.write_text(json.dumps(info, indent=1))
    info["cached"] = False
    snaps = {k: load_expert(cls, spec, p, norm_path, task) for k, p in snap_path.items()
                 if p.exists()}
    return Expert(model, vecnorm), info, snaps


class Snapshots(BaseCallback):
    """Saves the model at the env-step counts of `paths` ({steps: path}; no VecNormalize:
    the variants with snapshots train without it), then the replay buffer (so that a later run
    resumes there), then hands the snapshot to `rollout`."""

    def __init__(self, paths, replay, rollout):
        super().__init__()
        self.paths, self.replay, self.rollout = paths, replay, rollout

    def _on_step(self):
        k = self.num_timesteps
        p = self.paths.get(k)
        if p is not None:
            self.model.save(p)
            if hasattr(self.model, "save_replay_buffer"):
                tmp = self.replay.with_name(self.replay.name + ".tmp")
                self.model.save_replay_buffer(tmp)
                tmp.rename(self.replay)
            if self.rollout is not None:
                self.rollout(k, Expert(self.model, None))
        return True


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, type=Path)
    known = {**TASKS, **VARIANTS}
    p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(known),
                   help="task ids, or TASK:NAME for the other experts (VARIANTS)")
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    for name in a.tasks:
        spec = known[name]
        made = dict(algo=spec["algo"], train_steps=spec["steps"], seed=TRAIN_SEED)
        episodes = spec.get("episodes", 10)

        def rollout(k, snap, name=name, made=made, episodes=episodes, resumed_at=None):
            write_demos(a.out, env_id(name), snap.act, episodes,
                        {**made, "train_steps": k, "resumed_at": resumed_at},
                        name=f"{file_stem(name)}@{k // 1000}k")

        expert, info, snaps = train_or_load(name, spec, a.out / "experts", rollout)
        print(f"{name}: {spec['algo']} expert "
              f"({'cached' if info['cached'] else 'trained'}, {info['train_wall_s']} s)", flush=True)
        made.update(train_wall_s=info["train_wall_s"], train_cpu_s=info["train_cpu_s"],
                    resumed_at=info.get("resumed_at"))
        write_demos(a.out, env_id(name), expert.act, episodes, made, name=file_stem(name))
        for k, snap in snaps.items():
            if not (a.out / f"{file_stem(name)}@{k // 1000}k.npz").exists():
                rollout(k, snap)

if __name__ == "__main__":
    main()
