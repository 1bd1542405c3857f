"""Simulators: Gymnasium's own env checker, a stepped-state comparison with Gymnasium's
environments, the vector env's same-step autoreset, policies against the CLI's files."""

import sys
from pathlib import Path

import numpy as np
import pytest

import gymnasium
from gymnasium.envs.classic_control import CartPoleEnv
from gymnasium.utils.env_checker import check_env

import irl
import irl.gym

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("env_id", irl.ENV_IDS)
def test_gymnasium_env_checker(env_id):
    env = irl.gym.make(env_id)
    check_env(env, skip_render_check=True)
    assert isinstance(gymnasium.make(irl.gym.registered_id(env_id)).unwrapped, irl.gym.IrlEnv)
    # the module-qualified id imports irl.gym itself
    assert isinstance(gymnasium.make("irl.gym:" + irl.gym.registered_id(env_id)).unwrapped, irl.gym.IrlEnv)


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Acrobot-v1", "MountainCar-v0", "Pendulum-v1", "MountainCarContinuous-v0"])
def test_steps_equal_gymnasium_from_set_states(env_id):
    rng = np.random.default_rng(0)
    ours = irl.gym.make(env_id)
    theirs = gymnasium.make(env_id).unwrapped
    ours.reset(seed=1)
    theirs.reset(seed=1)
    for episode in range(5):
        state = np.asarray(theirs.state, dtype=np.float64) + rng.normal(scale=0.05, size=len(theirs.state))
        theirs.state = state.copy()
        ours.state = state.copy()
        for t in range(40):
            a = theirs.action_space.sample()
            if isinstance(a, np.ndarray):
                a = (a * 1.5).astype(np.float64)  # beyond the bounds: both clip
            o2, r2, term2, _, _ = theirs.step(a)
            o1, r1, term1, _, _ = ours.step(a)
            np.testing.assert_allclose(ours.state, np.asarray(theirs.state, dtype=np.float64), rtol=0, atol=1e-12)
            np.testing.assert_allclose(o1, np.asarray(o2, dtype=np.float64), rtol=0, atol=1e-6)
            assert r1 == pytest.approx(float(r2), abs=1e-9)
            assert term1 == term2
            if term2:
                break


def test_vector_env_same_step_autoreset():
    v = irl.gym.make_vec("CartPole-v1", 16, seed=3)
    assert isinstance(v, gymnasium.vector.VectorEnv)
    obs, _ = v.reset(seed=3)
    assert obs.shape == (16, 4) and obs.dtype == np.float64
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(300):
        actions = rng.integers(0, 2, size=16)
        obs, rew, term, trunc, info = v.step(actions)
        assert rew.shape == (16,) and term.dtype == bool
        done = term | trunc
        if done.any():
            ended += int(done.sum())
            assert info["_final_obs"].tolist() == done.tolist()
            for i in np.flatnonzero(done):
                # the reached observation is out of bounds (a termination), the new one a reset
                assert info["final_obs"][i].shape == (4,)
                assert np.all(np.abs(obs[i]) <= 0.05)
        else:
            assert info == {}
    assert ended > 0
    # same seed, same stream; env i's stream does not depend on the vector's size
    a, _ = irl.gym.make_vec("CartPole-v1", 4, seed=9).reset()
    b, _ = irl.gym.make_vec("CartPole-v1", 16, seed=9).reset()
    np.testing.assert_array_equal(a, b[:4])
    w = gymnasium.make_vec(irl.gym.registered_id("Pendulum-v1"), num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(w, irl.gym.IrlVectorEnv)
    o, _ = w.reset(seed=0)
    o, r, *_ = w.step(np.zeros((3, 1)))
    assert o.shape == (3, 3) and r.shape == (3,)
    with pytest.raises(ValueError):
        v.step(np.full(16, 7))


def test_train_equals_the_cli_policy_file(tmp_path, cli):
    cli("train", "ppo", "--env", "CartPole-v1", "--steps", 4096, "--seed", 1, "--out", tmp_path / "cli.safetensors")
    policy = irl.train("ppo", "CartPole-v1", 4096, seed=1)
    policy.save(tmp_path / "py.safetensors")
    assert (tmp_path / "py.safetensors").read_bytes() == (tmp_path / "cli.safetensors").read_bytes()
    assert policy.info["steps"] == 4096
    loaded = irl.Policy.load(tmp_path / "cli.safetensors")
    loaded.save(tmp_path / "resaved.safetensors")
    assert (tmp_path / "resaved.safetensors").read_bytes() == (tmp_path / "cli.safetensors").read_bytes()
    obs, _ = irl.gym.make_vec("CartPole-v1", 8, seed=0).reset()
    acts = loaded.act(obs)
    assert acts.dtype == np.int64 and acts.shape == (8,)
    np.testing.assert_array_equal(acts, policy.act(obs))
    assert int(loaded.act(obs[0])) == acts[0]
    with pytest.raises(ValueError, match="columns"):
        loaded.act(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="learning_rate"):
        irl.train("ppo", "CartPole-v1", 100, learning_rate=-1.0)
    with pytest.raises(ValueError, match="unknown environment"):
        irl.train("ppo", "Nope-v0", 100)


def test_sac_equals_the_cli_and_gymnasium_runs_its_file(tmp_path, cli):
    small = ["--set", "hidden=[16,16]", "--set", "learning_starts=200", "--set", "batch_size=32",
             "--set", "evaluations=1", "--set", "eval_episodes=2"]
    cli("train", "sac", "--env", "Pendulum-v1", "--steps", 600, "--seed", 2, *small,
        "--out", tmp_path / "cli.safetensors")
    policy = irl.train("sac", "Pendulum-v1", 600, seed=2, hidden=[16, 16], learning_starts=200,
                       batch_size=32, evaluations=1, eval_episodes=2)
    policy.save(tmp_path / "py.safetensors")
    assert (tmp_path / "py.safetensors").read_bytes() == (tmp_path / "cli.safetensors").read_bytes()
    assert policy.info["gradient_steps"] == 400 and policy.info["ent_coef"] > 0
    meta = irl.Policy.load(tmp_path / "cli.safetensors").metadata
    assert meta["squash"] == "tanh" and meta["activation"] == "relu"
    # The file acts in Gymnasium with numpy alone (interfaces §5) as the package's policy does.
    sys.path.insert(0, str(ROOT / "tools"))
    import eval_policy_gymnasium as ev
    numpy_only = ev.episode_returns(str(tmp_path / "cli.safetensors"), "Pendulum-v1", 2, 4)
    ours = ev.returns_of(lambda obs, space: policy.act(obs).astype(space.dtype), "Pendulum-v1", 2, 4)
    np.testing.assert_allclose(numpy_only, ours, rtol=1e-5)
    a = policy.act(np.zeros((3, 3)))
    assert a.shape == (3, 1) and np.all(np.abs(a) < 2.0)
    # A user's Gymnasium VectorEnv, stepped from Rust: SAC learns from it too (two lanes).
    venv = gymnasium.make_vec("Pendulum-v1", num_envs=2, vectorization_mode="sync",
                              vector_kwargs={"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP})
    mine = irl.train("sac", venv, 400, seed=0, tuned_for="Pendulum-v1", hidden=[16, 16],
                     learning_starts=100, batch_size=32)
    assert mine.info["steps"] == 400 and mine.info["gradient_steps"] == 150
    assert np.all(np.abs(mine.act(np.zeros((2, 3)))) <= 2.0)
    with pytest.raises(ValueError, match="continuous action space"):
        irl.train("sac", "CartPole-v1", 100)
    # TD3: the same bytes from both sides; a deterministic squashed file (no log-std head).
    cli("train", "td3", "--env", "Pendulum-v1", "--steps", 600, "--seed", 2, *small,
        "--out", tmp_path / "td3.safetensors")
    td3 = irl.train("td3", "Pendulum-v1", 600, seed=2, hidden=[16, 16], learning_starts=200,
                    batch_size=32, evaluations=1, eval_episodes=2)
    td3.save(tmp_path / "td3py.safetensors")
    assert (tmp_path / "td3py.safetensors").read_bytes() == (tmp_path / "td3.safetensors").read_bytes()
    meta = irl.Policy.load(tmp_path / "td3.safetensors").metadata
    assert meta["squash"] == "tanh" and "log_std_min" not in meta
    numpy_only = ev.episode_returns(str(tmp_path / "td3.safetensors"), "Pendulum-v1", 2, 4)
    ours = ev.returns_of(lambda obs, space: td3.act(obs).astype(space.dtype), "Pendulum-v1", 2, 4)
    np.testing.assert_allclose(numpy_only, ours, rtol=1e-5)
    with pytest.raises(ValueError, match="tau"):
        irl.train("sac", "Pendulum-v1", 100, tau=0.0)
    with pytest.raises(ValueError, match="reward_entropy"):
        irl.train("sac", "Pendulum-v1", 100, reward_entropy=0.1)


@pytest.mark.parametrize("algo", ["dqn", "soft-q"])
def test_dqn_and_soft_q_equal_the_cli(tmp_path, cli, algo):
    small = ["--set", "hidden=[16,16]", "--set", "learning_starts=100", "--set", "train_freq=4",
             "--set", "gradient_steps=1", "--set", "evaluations=1", "--set", "eval_episodes=2"]
    cli("train", algo, "--env", "CartPole-v1", "--steps", 600, "--seed", 2, *small,
        "--out", tmp_path / "cli.safetensors")
    policy = irl.train(algo, "CartPole-v1", 600, seed=2, hidden=[16, 16], learning_starts=100,
                       train_freq=4, gradient_steps=1, evaluations=1, eval_episodes=2)
    policy.save(tmp_path / "py.safetensors")
    assert (tmp_path / "py.safetensors").read_bytes() == (tmp_path / "cli.safetensors").read_bytes()
    assert policy.info["gradient_steps"] == 125
    meta = irl.Policy.load(tmp_path / "cli.safetensors").metadata
    assert meta["action"] == "discrete" and meta["activation"] == "relu"
    assert ("ent_coef" in meta) == (algo == "soft-q")
    a = policy.act(np.zeros((3, 4)))
    assert a.dtype == np.int64 and a.shape == (3,)
    with pytest.raises(ValueError, match="discrete action space"):
        irl.train(algo, "Pendulum-v1", 100)
    with pytest.raises(ValueError, match="ent_coef"):
        irl.train(algo, "CartPole-v1", 100, ent_coef=0.0 if algo == "soft-q" else 0.1)


def test_a_cli_checkpoint_resumes_in_python_to_the_same_bytes(tmp_path, cli):
    common = ["--env", "CartPole-v1", "--steps", 20_000, "--seed", 3]
    cli("train", "ppo", *common, "--out", tmp_path / "full.safetensors")
    ck = tmp_path / "ck"
    # A finished run leaves its last checkpoint, one update before the end.
    cli("train", "ppo", *common, "--out", tmp_path / "x.safetensors", "--checkpoint", ck, "--checkpoint-every", 1)
    policy = irl.train("ppo", "CartPole-v1", 20_000, seed=3, checkpoint=ck, checkpoint_every=1, resume=True)
    policy.save(tmp_path / "py.safetensors")
    assert (tmp_path / "py.safetensors").read_bytes() == (tmp_path / "full.safetensors").read_bytes()
    with pytest.raises(ValueError, match="other settings"):
        irl.train("ppo", "CartPole-v1", 20_000, seed=4, checkpoint=ck, resume=True)
    with pytest.raises(ValueError, match="needs checkpoint"):
        irl.train("ppo", "CartPole-v1", 20_000, resume=True)
    with pytest.raises(ValueError, match="at least 1"):
        irl.train("ppo", "CartPole-v1", 20_000, checkpoint=ck, checkpoint_every=0)


@pytest.fixture(scope="module")
def expert_demos():
    """10 trajectories of a PPO expert on CartPole-v1 (return 500), shared by the learning tests."""
    expert = irl.train("ppo", "CartPole-v1", 60_000, seed=0)
    return rollouts(expert, "CartPole-v1", 10)


def test_gail_and_bc_learn_cartpole(expert_demos):
    demos = expert_demos
    returns = [len(demos.acts(i)) for i in range(len(demos))]
    assert np.mean(returns) > 400, returns
    policy, reward = irl.imitate("gail", "CartPole-v1", demos, steps=150_000, seed=0)
    assert isinstance(reward, irl.LearnedReward)
    # 20 evaluations, the last after the last update: what the policy does, deterministic.
    evals = policy.info["evaluations"]
    assert len(evals) == 20 and evals[-1][0] == policy.info["steps"]
    assert policy.info["eval_mean_return"] == evals[-1][1]
    assert mean_return(policy, "CartPole-v1") > 0.9 * np.mean(returns)
    bc = irl.imitate("bc", "CartPole-v1", demos, seed=0)
    assert mean_return(bc, "CartPole-v1") > 0.9 * np.mean(returns)
    assert irl.evaluate_policy(bc, episodes=10)["mean_return"] > 0.9 * np.mean(returns)


def test_rollout_and_evaluate_equal_the_cli(tmp_path, cli):
    import json

    expert = irl.train("ppo", "CartPole-v1", 8192, seed=3)
    expert.save(tmp_path / "p.safetensors")
    cli("rollout", "--policy", tmp_path / "p.safetensors", "--episodes", 5, "--seed", 4, "--out", tmp_path / "d.npz")
    irl.rollout(expert, episodes=5, seed=4).save(tmp_path / "d_py.npz")
    a, b = np.load(tmp_path / "d.npz"), np.load(tmp_path / "d_py.npz")
    for k in ("obs", "acts", "indices", "terminal", "rews"):
        assert a[k].tobytes() == b[k].tobytes(), k
    want = json.loads(cli("evaluate", "--policy", tmp_path / "p.safetensors", "--episodes", 7))
    got = irl.evaluate_policy(expert, episodes=7)
    assert got["returns"] == want["returns"] and got["mean_return"] == want["mean_return"]


def test_imitate_equals_the_cli_policy_files(tmp_path, cli):
    expert = irl.train("ppo", "CartPole-v1", 8192, seed=0)
    expert.save(tmp_path / "expert.safetensors")
    demos = rollouts(expert, "CartPole-v1", 4)
    demos.save(tmp_path / "d.npz")
    common = ["--env", "CartPole-v1", "--demos", tmp_path / "d.npz", "--seed", 2]
    cli("learn", "gail", *common, "--steps", 3072, "--generator", "ppo", "--disc-lr", "0.002",
        "--out", tmp_path / "g.safetensors", "--reward-out", tmp_path / "gr.safetensors")
    policy, reward = irl.imitate("gail", "CartPole-v1", demos, steps=3072, seed=2, generator="ppo", disc_lr=0.002)
    policy.save(tmp_path / "g_py.safetensors")
    reward.save(tmp_path / "gr_py.safetensors")
    assert (tmp_path / "g_py.safetensors").read_bytes() == (tmp_path / "g.safetensors").read_bytes()
    assert (tmp_path / "gr_py.safetensors").read_bytes() == (tmp_path / "gr.safetensors").read_bytes()
    cli("learn", "bc", *common, "--out", tmp_path / "b.safetensors")
    irl.imitate("bc", "CartPole-v1", demos, seed=2).save(tmp_path / "b_py.safetensors")
    assert (tmp_path / "b_py.safetensors").read_bytes() == (tmp_path / "b.safetensors").read_bytes()
    cli("learn", "dagger", "--env", "CartPole-v1", "--expert", tmp_path / "expert.safetensors", "--rounds", 2,
        "--seed", 2, "--out", tmp_path / "dg.safetensors")
    dagger = irl.imitate("dagger", "CartPole-v1", expert=expert, rounds=2, seed=2)
    dagger.save(tmp_path / "dg_py.safetensors")
    assert (tmp_path / "dg_py.safetensors").read_bytes() == (tmp_path / "dg.safetensors").read_bytes()
    cli("learn", "sqil", *common, "--steps", 1500, "--set", "hidden=[16,16]", "--out", tmp_path / "sq.safetensors")
    sqil = irl.imitate("sqil", "CartPole-v1", demos, steps=1500, seed=2, hidden=[16, 16])
    sqil.save(tmp_path / "sq_py.safetensors")
    assert (tmp_path / "sq_py.safetensors").read_bytes() == (tmp_path / "sq.safetensors").read_bytes()
    assert sqil.info["agent"] == "soft-q" and sqil.info["gradient_steps"] > 0
    # Checkpointed in Python, resumed from its last checkpoint: the command line's bytes.
    gail = dict(steps=3072, seed=2, generator="ppo", disc_lr=0.002, checkpoint=tmp_path / "gk", checkpoint_every=1)
    irl.imitate("gail", "CartPole-v1", demos, **gail)
    policy, reward = irl.imitate("gail", "CartPole-v1", demos, resume=True, **gail)
    policy.save(tmp_path / "g_resumed.safetensors")
    assert (tmp_path / "g_resumed.safetensors").read_bytes() == (tmp_path / "g.safetensors").read_bytes()
    with pytest.raises(ValueError, match="disc_lr"):
        irl.imitate("gail", "CartPole-v1", demos, steps=100, disc_lr=-1.0)
    with pytest.raises(ValueError, match="needs demos"):
        irl.imitate("airl", "CartPole-v1", steps=100)


def episode(env, seed, act):
    """One episode of `env` from reset seed `seed`, actions act(obs): (observations, actions)."""
    o, _ = env.reset(seed=seed)
    os_, as_ = [o], []
    while True:
        a = act(o)
        o, _, term, trunc, _ = env.step(a)
        os_.append(o)
        as_.append(a)
        if term or trunc:
            return np.array(os_), np.array(as_)


def rollouts(policy, env_id, n, seed=0):
    env = irl.gym.make(env_id)
    eps = [episode(env, seed + k, lambda o: int(policy.act(o))) for k in range(n)]
    return irl.Trajectories([e[0] for e in eps], [e[1] for e in eps], [True] * n)


def mean_return(policy, env_id, episodes=20):
    v = irl.gym.make_vec(env_id, episodes, seed=123)
    o, _ = v.reset()
    ret = np.zeros(episodes)
    alive = np.ones(episodes, bool)
    while alive.any():
        o, r, term, trunc, _ = v.step(policy.act(o))
        ret += r * alive
        alive &= ~(term | trunc)
    return ret.mean()


class PythonCartPole(CartPoleEnv):
    """A user's own environment: Gymnasium's pure-Python CartPole, float64 observations."""

    def step(self, action):
        obs, r, term, trunc, info = super().step(action)
        return np.asarray(self.state, dtype=np.float64), r, term, trunc, info

    def reset(self, **kw):
        super().reset(**kw)
        return np.asarray(self.state, dtype=np.float64), {}


def python_cartpole_vec(n, mode=gymnasium.vector.AutoresetMode.SAME_STEP):
    from gymnasium.wrappers import TimeLimit

    return gymnasium.vector.SyncVectorEnv([lambda: TimeLimit(PythonCartPole(), 500)] * n, autoreset_mode=mode)


def test_gail_learns_on_a_user_defined_gymnasium_env(expert_demos):
    demos = expert_demos
    venv = python_cartpole_vec(2)
    # A user's environment has no termination test: the demonstrations must say how they
    # ended (here every one at the time limit) or the caller which rule holds.
    with pytest.raises(ValueError, match="terminated"):
        irl.imitate("gail", venv, demos, steps=100, tuned_for="CartPole-v1", max_episode_steps=500)
    n = len(demos)
    demos = irl.Trajectories([demos.obs(i) for i in range(n)], [demos.acts(i) for i in range(n)],
                             demos.terminal, terminated=[False] * n)
    assert demos.terminated == [False] * n
    # 300k steps, the command line's budget: half of it fell short of 500 on some seeds
    # (docs/design/defaults.md).
    policy, reward = irl.imitate("gail", venv, demos, steps=300_000, seed=0, tuned_for="CartPole-v1", max_episode_steps=500)
    assert policy.info["steps"] >= 300_000
    assert mean_return(policy, "CartPole-v1") > 475
    # PPO through the same adapter, and autoreset DISABLED handled by masked resets
    ppo = irl.train("ppo", python_cartpole_vec(8, gymnasium.vector.AutoresetMode.DISABLED), 30_000, seed=0,
                    tuned_for="CartPole-v1", max_episode_steps=500)
    assert ppo.info["train_mean_return_last100"] > 100
    with pytest.raises(ValueError, match="next step"):
        irl.train("ppo", python_cartpole_vec(2, gymnasium.vector.AutoresetMode.NEXT_STEP), 1000, max_episode_steps=500)
    with pytest.raises(ValueError, match="max_episode_steps"):
        irl.train("ppo", gymnasium.vector.SyncVectorEnv([PythonCartPole] * 2, autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP), 1000)


class Boom(RuntimeError):
    """A user's own exception class."""


class RaisingCartPole(PythonCartPole):
    """PythonCartPole whose `step` raises `raise_` from its call `on_step` on, or whose `reset`
    does from its call `on_reset` on."""

    def __init__(self, on_step=None, on_reset=None, raise_=Boom):
        super().__init__()
        self.on_step, self.on_reset, self.raise_ = on_step, on_reset, raise_
        self.steps = self.resets = 0

    def step(self, action):
        self.steps += 1
        if self.on_step is not None and self.steps >= self.on_step:
            raise self.raise_(f"step {self.steps} went boom")
        return super().step(action)

    def reset(self, **kw):
        self.resets += 1
        if self.on_reset is not None and self.resets >= self.on_reset:
            raise self.raise_(f"reset {self.resets} went boom")
        return super().reset(**kw)


def raising_vec(n=2, mode=gymnasium.vector.AutoresetMode.SAME_STEP, **kw):
    from gymnasium.wrappers import TimeLimit

    return gymnasium.vector.SyncVectorEnv([lambda: TimeLimit(RaisingCartPole(**kw), 500)] * n, autoreset_mode=mode)


def raised_in(info, function):
    """Whether the traceback of the caught exception goes down to `function` of this file."""
    import traceback

    return any(f.name == function and f.filename == __file__ for f in traceback.extract_tb(info.value.__traceback__))


def notes(info):
    # add_note from Python 3.11; before, irl sets PEP 678's `__notes__` itself.
    return "\n".join(getattr(info.value, "__notes__", []))


def test_an_exception_of_a_user_env_reaches_the_caller_as_itself():
    common = dict(max_episode_steps=500, quiet=True)
    with pytest.raises(Boom) as info:
        irl.train("ppo", raising_vec(on_step=5), 10_000, **common)
    assert str(info.value) == "step 5 went boom"
    assert type(info.value) is Boom and raised_in(info, "step")
    assert 'irl.train("ppo")' in notes(info) and "step() (call 5 of the run)" in notes(info)
    # the first reset
    with pytest.raises(Boom) as info:
        irl.train("trpo", raising_vec(on_reset=1), 10_000, **common)
    assert str(info.value) == "reset 1 went boom"
    assert raised_in(info, "reset")
    assert 'irl.train("trpo")' in notes(info) and "reset(seed=0)" in notes(info)
    # a reset of autoreset DISABLED, masked, once an episode ended
    with pytest.raises(Boom) as info:
        irl.train("ppo", raising_vec(mode=gymnasium.vector.AutoresetMode.DISABLED, on_reset=2), 10_000, **common)
    assert str(info.value) == "reset 2 went boom"
    assert raised_in(info, "reset") and "reset_mask" in notes(info)
    # as any Ctrl-C
    with pytest.raises(KeyboardInterrupt, match="interrupted"):
        irl.train("ppo", raising_vec(on_step=3, raise_=KeyboardInterrupt), 10_000, **common)
    # imitation steps the env too
    env = PythonCartPole()
    rng = np.random.default_rng(0)
    eps = [episode(env, k, lambda o: int(rng.integers(2))) for k in range(3)]
    demos = irl.Trajectories([e[0] for e in eps], [e[1] for e in eps], [True] * 3, terminated=[True] * 3)
    for algo in ("gail", "airl"):
        with pytest.raises(Boom) as info:
            irl.imitate(algo, raising_vec(on_step=7), demos, steps=10_000, **common)
        assert str(info.value) == "step 7 went boom"
        assert f'irl.imitate("{algo}")' in notes(info) and raised_in(info, "step")


def test_what_a_user_env_returns_wrong_is_value_error():
    class NanCartPole(PythonCartPole):
        def step(self, action):
            obs, *rest = super().step(action)
            return np.full_like(obs, np.nan), *rest

    from gymnasium.wrappers import TimeLimit

    venv = gymnasium.vector.SyncVectorEnv([lambda: TimeLimit(NanCartPole(), 500)] * 2,
                                          autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)
    with pytest.raises(ValueError, match="finite") as info:
        irl.train("ppo", venv, 10_000, max_episode_steps=500, quiet=True)
    assert not hasattr(info.value, "__notes__")
