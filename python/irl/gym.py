"""Gymnasium-exact simulators as Gymnasium environments.

`make(id)` is a `gymnasium.Env`, `make_vec(id, num_envs, seed)` a
`gymnasium.vector.VectorEnv` stepped in Rust (same-step autoreset: where an episode ends,
`obs` is already the next episode's first observation and `info["final_obs"]` the one the
step reached, with the mask `info["_final_obs"]`). Both are registered with Gymnasium:
`gymnasium.make("irl/CartPole-v1")`, `gymnasium.make_vec("irl/CartPole-v1", 64)`
(seals' tasks as `irl/seals-CartPole-v0`, `irl/seals-MountainCar-v0`).

Observations and continuous actions are float64 (the simulators compute in float64, as
Gymnasium's numpy code does). The time limit is part of the environment (`truncated`).
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _irl

__all__ = ["IrlEnv", "IrlVectorEnv", "make", "make_vec", "ENV_IDS", "registered_id"]

ENV_IDS = tuple(_irl.ENV_IDS)


def _space(t) -> spaces.Space:
    if t[0] == "discrete":
        return spaces.Discrete(int(t[1]))
    return spaces.Box(low=np.asarray(t[1]), high=np.asarray(t[2]), dtype=np.float64)


def registered_id(env_id: str) -> str:
    """The Gymnasium id under which `env_id` is registered (`irl/CartPole-v1`)."""
    return "irl/" + env_id.replace("/", "-")


class IrlEnv(gymnasium.Env):
    """One simulator, its time limit included."""

    metadata = {"render_modes": []}

    def __init__(self, env_id: str = "CartPole-v1"):
        self._env = _irl.Env(env_id)
        self.env_id = env_id
        self.observation_space = _space(self._env.observation_space)
        self.action_space = _space(self._env.action_space)
        self._seeded = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**63 - 1))
        self._seeded = True
        obs = self._env.reset(None if seed is None else int(seed))
        return obs, {}

    def step(self, action):
        obs, reward, terminated, truncated = self._env.step(action)
        return obs, float(reward), bool(terminated), bool(truncated), {}

    @property
    def state(self) -> np.ndarray:
        """The internal state (Gymnasium's `env.unwrapped.state` layout)."""
        return self._env.state

    @state.setter
    def state(self, x) -> None:
        self._env.state = [float(v) for v in np.asarray(x, dtype=np.float64).ravel()]


class IrlVectorEnv(VectorEnv):
    """`num_envs` simulators stepped in one Rust call (env i draws from stream i of `seed`)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, env_id: str = "CartPole-v1", num_envs: int = 1, seed: int = 0, **_: Any):
        self._env = _irl.VecEnv(env_id, int(num_envs), int(seed))
        self.env_id = env_id
        self.num_envs = int(num_envs)
        self.single_observation_space = _space(self._env.observation_space)
        self.single_action_space = _space(self._env.action_space)
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if isinstance(seed, (list, tuple)):
            seed = seed[0]
        super().reset(seed=seed)
        return self._env.reset(None if seed is None else int(seed)), {}

    def step(self, actions):
        """One step of every environment: (obs, rewards, terminated, truncated, info)."""
        return self._env.step(actions)


def make(env_id: str) -> IrlEnv:
    """One simulator (a `gymnasium.Env`); `env_id` as in ENV_IDS."""
    return IrlEnv(env_id)


def make_vec(env_id: str, num_envs: int = 1, seed: int = 0) -> IrlVectorEnv:
    """`num_envs` simulators as a `gymnasium.vector.VectorEnv` with same-step autoreset."""
    return IrlVectorEnv(env_id, num_envs, seed)


for _id in ENV_IDS:
    _gid = registered_id(_id)
    if _gid not in gymnasium.registry:
        gymnasium.register(
            id=_gid,
            entry_point="irl.gym:IrlEnv",
            vector_entry_point="irl.gym:IrlVectorEnv",
            kwargs={"env_id": _id},
            disable_env_checker=True,
            order_enforce=False,
        )
