"""irl: inverse reinforcement learning and imitation, exact and fast.

The Rust crates do the work; this package is a thin layer that takes and gives numpy arrays.
The data path reads like the lecture:

    problem (Mdp, worlds, gym) -> demonstrations (Trajectories, sample_demos)
    -> learner (learn, imitate) -> reward -> planner / RL (plan, train) -> policy -> metrics

Every function releases the GIL while it computes and stops on Ctrl-C (KeyboardInterrupt,
nothing written). Bad input raises ValueError (FileNotFoundError for a missing file) with the
command line's one-line message; an exception raised by a user's Gymnasium environment reaches
the caller as itself, with irl's context as a note. Settings are the command line's flags as keyword arguments
(`irl learn mce --max-iters 200` is `irl.learn("mce", mdp, demos, max_iters=200)`).
"""

from __future__ import annotations

import json as _json
from typing import Any, Optional, Sequence, Union

import numpy as _np

from . import _irl
from ._irl import LearnedReward, LearnResult, Mdp, Policy, Trajectories, __version__

__all__ = [
    "Mdp",
    "Trajectories",
    "Policy",
    "LearnResult",
    "LearnedReward",
    "plan",
    "sample_demos",
    "learn",
    "evaluate_reward",
    "train",
    "imitate",
    "rollout",
    "evaluate_policy",
    "worlds",
    "gym",
    "TABULAR_ALGOS",
    "ENV_IDS",
    "set_num_threads",
    "get_num_threads",
    "__version__",
]

#: The tabular learners of `learn`.
TABULAR_ALGOS = ("maxent", "mce", "projection", "max-margin", "deep-maxent", "psi")
#: The simulators of `irl.gym`, `train` and `imitate` (Gymnasium ids).
ENV_IDS = tuple(_irl.ENV_IDS)


def _settings_json(settings: dict) -> str:
    def plain(v: Any, key: str) -> Any:
        if isinstance(v, _np.generic):
            v = v.item()
        if isinstance(v, float) and not _np.isfinite(v):
            raise ValueError(f"setting `{key}` = {v}: expected a finite number")
        if isinstance(v, _np.ndarray):
            v = v.tolist()
        if isinstance(v, (list, tuple)):
            return [plain(x, key) for x in v]
        if isinstance(v, dict):
            return {k: plain(x, f"{key}.{k}") for k, x in v.items()}
        return v

    clean = {}
    for k, v in settings.items():
        if v is None:
            continue
        clean[k] = plain(v, k)
    try:
        return _json.dumps(clean)
    except TypeError as e:
        raise ValueError(f"settings: {e}") from None


def plan(
    mdp: Mdp,
    reward: Any,
    *,
    method: str = "causal",
    horizon: Union[int, str, None] = None,
    discount: Optional[float] = None,
    reference_policy: Any = None,
    final_state: str = "unrewarded",
    keys: Sequence[str] = ("V", "Q", "pi", "D", "Dcum"),
    tol: float = 1e-10,
    quiet: bool = False,
) -> dict:
    """Soft planning (control as inference), as `irl plan`: a dict of numpy arrays.

    `horizon` overrides the MDP's (`"inf"` for the infinite-horizon discounted problem);
    finite horizons give V (H, S), Q and pi (H, S, A), D (H+1, S) and Dcum (S,);
    infinite ones the stationary V (S,), Q and pi (S, A) and Dcum (S,).
    """
    reward = _np.ascontiguousarray(reward, dtype=_np.float64)
    if reference_policy is not None:
        reference_policy = _np.ascontiguousarray(reference_policy, dtype=_np.float64)
    infinite = isinstance(horizon, str) and horizon in ("inf", "none")
    if isinstance(horizon, str) and not infinite:
        raise ValueError(f"horizon {horizon!r}: expected a positive number of steps or 'inf'")
    keys = list(keys)
    if infinite or (horizon is None and mdp.horizon is None):
        keys = [k for k in keys if k != "D"] or keys
    return _irl.plan(
        mdp,
        reward,
        method=method,
        horizon=None if infinite else horizon,
        infinite=infinite,
        discount=discount,
        reference_policy=reference_policy,
        final_state=final_state,
        keys=keys,
        tol=tol,
        quiet=quiet,
    )


def sample_demos(
    mdp: Mdp,
    reward: Any = None,
    episodes: int = 64,
    seed: int = 0,
    *,
    teacher: str = "soft",
    beta: float = 1.0,
    method: str = "causal",
    epsilon: float = 0.1,
    policy: Any = None,
    length: Optional[int] = None,
    quiet: bool = False,
) -> Trajectories:
    """Demonstrations from a teacher on a tabular MDP, as `irl demos`.

    `teacher`: "soft" (soft-optimal for beta * reward), "optimal", "fallible" (a random
    action with probability `epsilon`) or "policy" (the (S, A) or (H, S, A) array `policy`).
    `reward` defaults to the MDP's true reward.
    """
    if reward is not None:
        reward = _np.ascontiguousarray(reward, dtype=_np.float64)
    return _irl.sample_demos(
        mdp,
        reward,
        episodes=episodes,
        seed=seed,
        teacher=teacher,
        beta=beta,
        method=method,
        epsilon=epsilon,
        policy=policy,
        length=length,
        quiet=quiet,
    )


def learn(algo: str, mdp: Mdp, demos: Trajectories, *, quiet: bool = False, **settings: Any) -> LearnResult:
    """Learn a reward with a tabular learner, as `irl learn ALGO`.

    `algo` is one of TABULAR_ALGOS. Settings are `irl learn`'s flags: `init` ("mdp" or
    "demos"), `horizon`, `discount`, `optimizer` ("lbfgs", "adam", "gd"), `lr`, `hidden`,
    `weight_decay`, `max_iters`, `tol`, `l2` (a number, or "auto" for mce), `l1`,
    `theta_bound`, `patience`, `rounds`, `final_state` ("rewarded", "unrewarded"), `seed`,
    `psi` ("none", "linear", "ga", "l2") and `weight`. The result's `.save(path)` writes the
    same reward file as the command line.
    """
    return _irl.learn(algo, mdp, demos, _settings_json(settings), quiet)


def evaluate_reward(mdp: Mdp, reward: Any, demos: Optional[Trajectories] = None, *, final_state: Optional[str] = None) -> dict:
    """Score a learned tabular reward against the MDP's true one, as `irl eval`.

    `reward`: an (S,) array or a LearnResult (whose `final_state` is then the default).
    Returns `evd`, `reward_pearson` (None for a constant reward), and with demonstrations
    `feature_gap` and `demo_nll`.
    """
    if isinstance(reward, LearnResult):
        final_state = final_state or reward.final_state
        reward = reward.reward
    reward = _np.ascontiguousarray(reward, dtype=_np.float64)
    return _irl.evaluate_reward(mdp, reward, demos, final_state or "unrewarded")


def _env_arg(env: Any, max_episode_steps: Optional[int]):
    """A built-in id, or a user's Gymnasium VectorEnv with its time limit."""
    if isinstance(env, str):
        return env, None
    if not hasattr(env, "single_action_space") or not hasattr(env, "num_envs"):
        raise ValueError(
            f"env: expected a Gymnasium id among irl.ENV_IDS or a gymnasium.vector.VectorEnv, got {type(env).__name__}"
        )
    if max_episode_steps is None:
        spec = getattr(env, "spec", None)
        max_episode_steps = getattr(spec, "max_episode_steps", None)
    if max_episode_steps is None:
        try:
            specs = env.get_attr("spec")
            max_episode_steps = getattr(specs[0], "max_episode_steps", None)
        except Exception:
            max_episode_steps = None
    if max_episode_steps is None:
        raise ValueError("env: a custom VectorEnv needs max_episode_steps= (its episodes' time limit)")
    return env, int(max_episode_steps)


def train(
    algo: str,
    env: Any,
    steps: int = 100_000,
    seed: int = 0,
    *,
    reward: Union[str, LearnedReward, None] = None,
    reward_entropy: Optional[float] = None,
    max_episode_steps: Optional[int] = None,
    tuned_for: Optional[str] = None,
    quiet: bool = False,
    checkpoint: Union[str, "os.PathLike[str]", None] = None,
    checkpoint_every: int = 10,
    resume: bool = False,
    **settings: Any,
) -> Policy:
    """Reinforcement learning ("ppo", "trpo", "sac", "td3", "dqn" or "soft-q"), as `irl train`.

    `env`: a Gymnasium id among ENV_IDS (the Rust simulators), or any
    `gymnasium.vector.VectorEnv` with same-step (or disabled) autoreset, stepped from Rust
    through Python (its `num_envs` sets `n_envs`; `max_episode_steps` defaults to its spec's;
    `tuned_for` picks a built-in task's tuned defaults, else generic ones).
    Settings are the keys of `irl train --show-config` over the environment's defaults.
    `reward`: train on a learned reward (a LearnedReward, or a reward file's path) or
    "constant:C" instead of the environment's. The policy's `.info` holds the training log.
    `checkpoint`: a directory to save the whole run to every `checkpoint_every` updates;
    with `resume=True` a killed run goes on from there and ends with the same policy as a
    run never stopped (built-in simulators only), as `--checkpoint DIR --resume` (the
    off-policy learners: every `checkpoint_every` × 1000 steps, the replay buffer included).
    "sac" and "td3" take box actions only; their policies are tanh-squashed (a Gaussian, a
    deterministic one). "dqn" and "soft-q" take discrete actions; their policies are
    categorical over Q or Q/α. The off-policy
    learners' `.info` adds `gradient_steps`, and "sac"'s and "soft-q"'s `ent_coef` (α).
    """
    env, limit = _env_arg(env, max_episode_steps)
    spec = reward
    tmp = None
    if isinstance(reward, LearnedReward):
        import os
        import tempfile

        fd, tmp = tempfile.mkstemp(suffix=".safetensors")
        os.close(fd)
        reward.save(tmp)
        spec = tmp
    try:
        policy, info = _irl.train(
            algo,
            env,
            int(steps),
            int(seed),
            _settings_json(settings),
            None if spec is None else str(spec),
            reward_entropy,
            limit,
            tuned_for,
            quiet,
            None if checkpoint is None else str(checkpoint),
            int(checkpoint_every),
            bool(resume),
        )
    finally:
        if tmp is not None:
            import os

            os.unlink(tmp)
    policy.info = info
    return policy


def imitate(
    algo: str,
    env: Any,
    demos: Optional[Trajectories] = None,
    *,
    steps: int = 300_000,
    seed: int = 0,
    generator: str = "trpo",
    generator_settings: Optional[dict] = None,
    expert: Optional[Policy] = None,
    max_episode_steps: Optional[int] = None,
    tuned_for: Optional[str] = None,
    quiet: bool = False,
    checkpoint: Union[str, "os.PathLike[str]", None] = None,
    checkpoint_every: int = 10,
    resume: bool = False,
    demo_terminal: Optional[str] = None,
    **settings: Any,
):
    """Imitation, as `irl learn gail|airl|bc|dagger|sqil`.

    gail / airl return `(policy, reward)`: the generator's policy and the learned reward (for
    `train(..., reward=reward)`); bc / dagger / sqil return the policy. sqil's settings are its
    agent's (soft Q or SAC: `irl learn sqil --env ID --show-config`; its command line's
    `--steps` default is 100 000). `env` as in `train` (a
    built-in id or a user's VectorEnv; dagger needs an id). `demos`: Trajectories, or
    imitation's trajectories. `generator` ("trpo" or "ppo") and `generator_settings` set the
    adversarial learners' policy optimiser; `expert` is dagger's teacher. The policy's
    `.info` holds the training log. `checkpoint`, `checkpoint_every` (rollouts; bc: epochs;
    dagger: rounds) and `resume` as in `train`. `demo_terminal` says, for a user's environment
    (which has no termination test) and demonstrations without the `terminated` key, which of
    their ends were terminations: "flags" (every `terminal` flag) or "never"; the built-in
    tasks test the last observation.
    """
    env, limit = _env_arg(env, max_episode_steps)
    if isinstance(demos, (list, tuple)):
        demos = Trajectories.from_imitation(demos)
    if generator_settings:
        settings = dict(settings, generator=dict(generator_settings))
    policy, reward, info = _irl.imitate(
        algo,
        env,
        demos,
        int(steps),
        int(seed),
        _settings_json(settings),
        generator,
        expert,
        limit,
        tuned_for,
        quiet,
        None if checkpoint is None else str(checkpoint),
        int(checkpoint_every),
        bool(resume),
        demo_terminal,
    )
    policy.info = info
    if algo in ("gail", "airl"):
        return policy, reward
    return policy


def rollout(policy: Policy, env: Optional[str] = None, episodes: int = 10, seed: int = 0, *, deterministic: bool = False) -> Trajectories:
    """Demonstrations from a policy on a simulator, as `irl rollout` (episode e resets from
    stream e of `seed`; actions sampled unless `deterministic`). `env` defaults to the
    policy's."""
    return _irl.rollout(policy, env, int(episodes), int(seed), deterministic)


def evaluate_policy(policy: Policy, env: Optional[str] = None, episodes: int = 50, seed: int = 0, *, deterministic: bool = True) -> dict:
    """A policy's returns on a simulator, as `irl evaluate`: `mean_return`, `std_return`,
    `mean_length`, `returns`."""
    return _irl.evaluate_policy(policy, env, int(episodes), int(seed), deterministic)



def set_num_threads(n: Optional[int]) -> None:
    """Run irl's parallel work in this process (planning, the learners, demonstrations,
    scores, RL, imitation, rollouts, `VecEnv` stepping) on a pool of `n` threads (an int
    >= 1); `None` returns to rayon's global pool, sized by `RAYON_NUM_THREADS` (default: one
    thread per core). Results are the same bytes whatever the count; bad `n` raises
    ValueError."""
    if isinstance(n, _np.integer):
        n = int(n)
    _irl.set_num_threads(n)


def get_num_threads() -> int:
    """The number of threads irl's parallel work uses now (that of `set_num_threads`'s pool,
    else of rayon's global pool)."""
    return _irl.get_num_threads()


from . import worlds  # noqa: E402


def __getattr__(name: str):
    # `irl.gym` imports Gymnasium: only when asked for.
    if name == "gym":
        import importlib

        return importlib.import_module(".gym", __name__)
    raise AttributeError(f"module 'irl' has no attribute {name!r}")
