"""Tabular: MDPs in and out, soft planning against imitation's fixtures and a numpy
reference (dense and scipy.sparse input), learners against the CLI's files."""

import numpy as np
import pytest
import scipy.sparse

import irl
from conftest import DATA, FIXTURES


def numpy_plan(p, r, init, horizon, gamma):
    """Causal soft value iteration, Q_{H-1} = r (imitation's convention), textbook numpy."""
    n, na, _ = p.shape
    v = np.zeros((horizon, n))
    q = np.zeros((horizon, n, na))
    for t in range(horizon - 1, -1, -1):
        q[t] = r[:, None] + (gamma * p @ v[t + 1] if t + 1 < horizon else 0.0)
        m = q[t].max(axis=1)
        v[t] = m + np.log(np.exp(q[t] - m[:, None]).sum(axis=1))
    pi = np.exp(q - v[:, :, None])
    d = np.zeros((horizon + 1, n))
    d[0] = init
    for t in range(horizon):
        d[t + 1] = np.einsum("s,sa,saj->j", d[t], pi[t], p)
    dcum = (gamma ** np.arange(horizon + 1))[:, None] * d
    return {"V": v, "Q": q, "pi": pi, "D": d, "Dcum": dcum.sum(axis=0)}


def close(a, b, tol=1e-9):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))), np.abs(a - b).max()


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9, 1.0])
@pytest.mark.parametrize("form", ["dense", "sparse"])
def test_plan_equals_imitation_fixtures(gamma, form):
    mdp = irl.Mdp.load(FIXTURES / "plan" / f"mdp_{form}.npz")
    want = np.load(FIXTURES / "plan" / f"ref_{form}_g{gamma}.npz")
    got = irl.plan(mdp, mdp.reward, discount=gamma)
    for k in ("V", "Q", "pi", "D", "Dcum"):
        close(got[k], want[k])


def random_problem(seed, n=30, na=4, zeros=0.5):
    rng = np.random.default_rng(seed)
    p = rng.random((n, na, n)) * (rng.random((n, na, n)) > zeros)
    p[:, :, 0] += 1e-3
    p /= p.sum(axis=2, keepdims=True)
    r = rng.normal(size=n)
    init = rng.random(n)
    return p, r, init / init.sum()


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_plan_dense_and_scipy_sparse_equal_numpy(gamma):
    p, r, init = random_problem(1)
    n, na, _ = p.shape
    want = numpy_plan(p, r, init, 12, gamma)
    for transition in (p, scipy.sparse.csr_matrix(p.reshape(n * na, n)), scipy.sparse.coo_matrix(p.reshape(n * na, n))):
        mdp = irl.Mdp(transition, init, horizon=12, discount=gamma)
        got = irl.plan(mdp, r)
        for k in want:
            close(got[k], want[k])
        assert mdp.nnz == np.count_nonzero(p)
    close(irl.Mdp(p, init).to_dense(), p, 0)


def test_plan_infinite_horizon_is_the_fixed_point():
    p, r, init = random_problem(2)
    mdp = irl.Mdp(p, init, discount=0.8)
    out = irl.plan(mdp, r, horizon="inf")
    v, q = out["V"], out["Q"]
    assert v.shape == (30,) and "D" not in out
    close(q, r[:, None] + 0.8 * p @ v, 1e-8)
    close(v, np.log(np.exp(q).sum(axis=1)), 1e-8)
    # Dcum = init + γ Pπᵀ Dcum
    ppi = np.einsum("sa,saj->sj", out["pi"], p)
    close(out["Dcum"], init + 0.8 * ppi.T @ out["Dcum"], 1e-8)


def test_plan_keys_and_final_state():
    p, r, init = random_problem(3)
    mdp = irl.Mdp(p, init, horizon=5)
    only = irl.plan(mdp, r, keys=("Dcum",))
    assert list(only) == ["Dcum"]
    rewarded = irl.plan(mdp, r, final_state="rewarded")
    close(rewarded["Q"][-1], r[:, None] + p @ r)


def test_bad_inputs_raise_value_error():
    p, r, init = random_problem(4)
    bad = p.copy()
    bad[3, 1] *= 1.5
    with pytest.raises(ValueError, match=r"row \[3, 1, :\] sums to 1\.5"):
        irl.Mdp(bad, init)
    n, na, _ = p.shape
    with pytest.raises(ValueError, match=r"s = 3, a = 1\) of the transitions sums to 1\.5"):
        irl.Mdp(scipy.sparse.csr_matrix(bad.reshape(n * na, n)), init)
    with pytest.raises(ValueError, match="initial_state_dist"):
        irl.Mdp(p, init * 2)
    mdp = irl.Mdp(p, init, horizon=4)
    with pytest.raises(ValueError, match="length 29"):
        irl.plan(mdp, r[:-1])
    with pytest.raises(ValueError, match="method"):
        irl.plan(mdp, r, method="nope")
    with pytest.raises(FileNotFoundError):
        irl.Mdp.load("/nonexistent/mdp.npz")
    with pytest.raises(ValueError, match="unknown field `max_iter`"):
        irl.learn("mce", mdp, irl.sample_demos(mdp, r, episodes=2), max_iter=3)
    with pytest.raises(ValueError, match="`hidden`"):
        irl.learn("deep-maxent", mdp, irl.sample_demos(mdp, r, episodes=2), hidden=[0])
    with pytest.raises(ValueError, match="unknown tabular learner"):
        irl.learn("nope", mdp, irl.sample_demos(mdp, r, episodes=2))
    # a setting the learner has no use for is refused, not ignored
    with pytest.raises(ValueError, match="`l2` / `l1`: projection has no penalty"):
        irl.learn("projection", mdp, irl.sample_demos(mdp, r, episodes=2), l2=0.1)
    with pytest.raises(ValueError, match="`weight`: only psi"):
        irl.learn("mce", mdp, irl.sample_demos(mdp, r, episodes=2), weight=1.0)


def test_worlds_equal_the_cli(tmp_path, cli):
    cli("env", "objectworld", "--size", "10", "--seed", "3", "--horizon", "20", "--out", tmp_path / "o.npz")
    want = irl.Mdp.load(tmp_path / "o.npz")
    got = irl.worlds.objectworld(size=10, seed=3, horizon=20)
    close(got.to_dense(), want.to_dense(), 0)
    close(got.features, want.features, 0)
    close(got.reward, want.reward, 0)
    assert got.horizon == 20
    with pytest.raises(ValueError, match="--size"):
        irl.worlds.gridworld(size="x")


def test_learn_gives_the_cli_reward_bytes(tmp_path, cli):
    mdp = irl.worlds.gridworld(size=6, slip=0.1, features="coords", reward="corners", horizon=12)
    mdp.save(tmp_path / "m.npz")
    demos = irl.sample_demos(mdp, episodes=40, seed=2)
    demos.save(tmp_path / "d.npz")
    cli("demos", "--mdp", tmp_path / "m.npz", "--episodes", 40, "--seed", 2, "--out", tmp_path / "d_cli.npz")
    d_cli = irl.Trajectories.load(tmp_path / "d_cli.npz")
    assert [d_cli.obs(i).tolist() for i in range(40)] == [demos.obs(i).tolist() for i in range(40)]
    for algo, flags, settings in [
        ("mce", [], {}),
        ("maxent", ["--l2", "0.01"], {"l2": 0.01}),
        ("psi", ["--psi", "l2", "--weight", "2"], {"psi": "l2", "weight": 2.0}),
        ("deep-maxent", ["--max-iters", "20", "--seed", "4"], {"max_iters": 20, "seed": 4}),
        ("projection", ["--rounds", "10"], {"rounds": 10}),
        ("max-margin", ["--rounds", "5", "--init", "demos"], {"rounds": 5, "init": "demos"}),
    ]:
        cli("learn", algo, "--mdp", tmp_path / "m.npz", "--demos", tmp_path / "d.npz", "--out", tmp_path / "r.npz", *flags)
        want = np.load(tmp_path / "r.npz")
        got = irl.learn(algo, mdp, demos, **settings)
        assert got.reward.tobytes() == want["reward"].tobytes(), algo
        assert got.theta.tobytes() == want["theta"].tobytes(), algo
        assert got.stop == bytes(want["stop"]).decode(), algo
        assert got.final_state == bytes(want["final_state"]).decode()
        if algo == "mce":
            assert got.l2_heldout_occ == want["l2_heldout_occ"].tolist()
            assert got.l2 == float(want["l2"]) and got.l2 in [c[0] for c in got.l2_selection]
        got.save(tmp_path / "r_py.npz")
        mine = np.load(tmp_path / "r_py.npz")
        assert set(mine.files) == set(want.files), algo
        assert mine["reward"].tobytes() == want["reward"].tobytes()
        assert bytes(mine["model"]) == bytes(want["model"])


def test_evaluate_reward_matches_irl_eval(tmp_path, cli):
    import json

    mdp = irl.worlds.gridworld(size=6, features="coords", reward="corners", horizon=12)
    mdp.save(tmp_path / "m.npz")
    demos = irl.sample_demos(mdp, episodes=30, seed=5)
    demos.save(tmp_path / "d.npz")
    fit = irl.learn("mce", mdp, demos)
    fit.save(tmp_path / "r.npz")
    want = json.loads(cli("eval", "--mdp", tmp_path / "m.npz", "--reward", tmp_path / "r.npz", "--demos", tmp_path / "d.npz"))
    got = irl.evaluate_reward(mdp, fit, demos)
    for k in ("evd", "reward_pearson", "feature_gap", "demo_nll"):
        assert got[k] == pytest.approx(want[k], rel=1e-12, abs=1e-12), k
    assert irl.evaluate_reward(mdp, mdp.reward)["evd"] == pytest.approx(0.0, abs=1e-9)


def test_trajectories_layouts():
    t = irl.Trajectories.load(DATA / "imitation_vector.npz")
    assert len(t) >= 1 and t.obs(0).ndim == 2
    # from per-trajectory arrays, and from imitation-like objects
    obs = [np.array([0, 1, 2]), np.array([3, 4])]
    acts = [np.array([1, 0]), np.array([2])]
    d = irl.Trajectories(obs, acts, [True, False], [np.array([1.0, 2.0]), np.array([3.0])])
    assert len(d) == 2 and d.terminal == [True, False]
    assert d.rews(1).tolist() == [3.0] and d.acts(0).tolist() == [1, 0]

    class Traj:
        def __init__(self, o, a, term, r=None):
            self.obs, self.acts, self.terminal, self.rews = o, a, term, r

    e = irl.Trajectories.from_imitation([Traj(o, a, True) for o, a in zip(obs, acts)])
    assert e.obs(1).tolist() == [3, 4] and e.rews(0) is None
    v = irl.Trajectories([np.zeros((3, 2))], [np.ones((2, 1))])
    assert v.obs(0).shape == (3, 2) and v.acts(0).shape == (2, 1)
    with pytest.raises(ValueError, match="observation"):
        irl.Trajectories([np.array([0, 1, 2])], [np.array([1, 0, 1])])
    with pytest.raises(IndexError):
        d.obs(5)


def test_stubs_and_docstrings_cover_the_public_api():
    import ast
    import inspect
    import pathlib

    import irl._irl as native

    stub = ast.parse((pathlib.Path(irl.__file__).parent / "_irl.pyi").read_text())
    stubbed = {n.name for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stubbed |= {t.id for n in stub.body if isinstance(n, ast.AnnAssign) for t in [n.target]}
    public = {k for k in dir(native) if not k.startswith("_")} | {"__version__"}
    assert public - stubbed == set(), public - stubbed
    for name in irl.__all__:
        obj = getattr(irl, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert (obj.__doc__ or "").strip(), f"irl.{name} has no docstring"


def test_num_threads_same_bytes():
    world = irl.worlds.objectworld(size=8, horizon=12, seed=3)
    demos = irl.sample_demos(world, episodes=20, seed=3)
    default = irl.get_num_threads()
    out = {}
    try:
        for n in (1, 2):
            irl.set_num_threads(n)
            assert irl.get_num_threads() == n
            p = irl.plan(world, world.reward)
            fit = irl.learn("mce", world, demos, max_iters=30)
            out[n] = ({k: np.asarray(v).tobytes() for k, v in p.items()}, fit.reward.tobytes(), fit.theta.tobytes())
        for bad in (0, -1, 1.5, "2", True):
            with pytest.raises(ValueError, match="set_num_threads"):
                irl.set_num_threads(bad)
    finally:
        irl.set_num_threads(None)
    assert irl.get_num_threads() == default
    assert out[1] == out[2]
