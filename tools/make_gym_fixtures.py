"""Reference trajectories from Gymnasium 1.4.0 for the irl-gym simulators.

Run with the Gymnasium venv:  /work/venvs/gym/bin/python tools/make_gym_fixtures.py
Writes crates/irl-gym/tests/fixtures/<env id>.npz with, for each case k:
  case{k}_state    float64 (state_dim,)  the internal state set with env.unwrapped.state = x
  case{k}_actions  int64 (T,) or float32/float64 (T, act_dim)  the actions, in the dtype passed
  case{k}_obs      float32 (T'+1, obs_dim)  observation of x, then after each step
  case{k}_rews     float64 (T',)
  case{k}_terminated, case{k}_truncated  bool (T',)
  case{k}_stop     bool ()  True: stepping stopped at termination (as `irl simulate` does);
                            False: kept stepping after termination (library semantics)
and `ncases`, plus the spaces: `obs_low`, `obs_high` (float32), `act_n` (int, discrete) or
`act_low`, `act_high` (float32), and `max_episode_steps`.

With `--check-cli PATH/TO/irl [--cases N] [--seed S]` it writes no fixtures and instead
compares `irl simulate` with Gymnasium on N fresh random cases per environment (random
states, random and controller actions, float32 and float64 continuous actions, up to 1100
steps), printing the largest errors. Episodes are run through gymnasium.make (so with the registered TimeLimit);
stepping goes on after truncation, where TimeLimit keeps reporting truncated=True.
Some action sequences come from simple controllers (computed while stepping, then stored)
so that episodes also last until the time limit or reach the goal.
"""

import argparse
import os
import subprocess
import tempfile
import warnings

import gymnasium as gym
import numpy as np

warnings.filterwarnings("ignore")
OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "irl-gym", "tests", "fixtures")


def observe(env, state):
    u = env.unwrapped
    if hasattr(u, "_get_ob"):
        return u._get_ob()
    if hasattr(u, "_get_obs"):
        return u._get_obs()
    return np.array(state, dtype=np.float32)


def run(env_id, state, policy, steps, stop=True, seed=0, act_dtype=None):
    """Step Gymnasium from `state`; policy(obs, t) gives the action."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    env.unwrapped.state = np.array(state, dtype=np.float64)
    obs = [observe(env, state)]
    acts, rews, terms, truncs = [], [], [], []
    o = obs[0]
    for t in range(steps):
        a = policy(o, t)
        if act_dtype is None:
            act = int(a)
        else:
            a = np.asarray(a, dtype=act_dtype).reshape(-1)
            act = a
        o, r, term, trunc, _ = env.step(act)
        acts.append(a)
        obs.append(np.asarray(o, dtype=np.float32))
        rews.append(float(r))
        terms.append(bool(term))
        truncs.append(bool(trunc))
        if term and stop:
            break
    if act_dtype is None:
        acts = np.array(acts, dtype=np.int64)
    else:
        acts = np.array(acts, dtype=act_dtype).reshape(len(acts), -1)
    return dict(
        state=np.array(state, dtype=np.float64),
        actions=acts,
        obs=np.array(obs, dtype=np.float32),
        rews=np.array(rews, dtype=np.float64),
        terminated=np.array(terms, dtype=bool),
        truncated=np.array(truncs, dtype=bool),
        stop=np.array(stop),
    )


def save(env_id, cases):
    env = gym.make(env_id)
    arrays = {
        "ncases": np.array(len(cases), dtype=np.int64),
        "obs_low": env.observation_space.low,
        "obs_high": env.observation_space.high,
        "max_episode_steps": np.array(env.spec.max_episode_steps, dtype=np.int64),
    }
    if isinstance(env.action_space, gym.spaces.Discrete):
        arrays["act_n"] = np.array(env.action_space.n, dtype=np.int64)
    else:
        arrays["act_low"] = env.action_space.low
        arrays["act_high"] = env.action_space.high
    for k, c in enumerate(cases):
        for key, v in c.items():
            arrays[f"case{k}_{key}"] = v
    path = os.path.join(OUT, f"{env_id}.npz")  # seals/... ids go into a subfolder
    os.makedirs(os.path.dirname(path), exist_ok=True)
    np.savez(path, **arrays)
    lens = [len(c["rews"]) for c in cases]
    ends = [
        ("term" if c["terminated"].any() else "") + ("+trunc" if c["truncated"].any() else "")
        for c in cases
    ]
    print(f"{env_id}: {len(cases)} cases, steps {lens}, {ends}, {os.path.getsize(path)} bytes")


def main():
    os.makedirs(OUT, exist_ok=True)
    rng = np.random.default_rng(20240601)

    def rand_discrete(n):
        return lambda o, t: int(rng.integers(n))

    # CartPole-v1: state [x, x_dot, theta, theta_dot]
    def balance(o, t):  # a PD controller with a little noise: survives past 500 steps
        if rng.random() < 0.1:
            return int(rng.integers(2))
        return int(o[2] + 0.5 * o[3] + 0.05 * o[0] + 0.1 * o[1] > 0)

    cases = [
        run("CartPole-v1", rng.uniform(-0.05, 0.05, 4), rand_discrete(2), 300),
        run("CartPole-v1", [2.3, 1.5, -0.15, 2.0], rand_discrete(2), 300),
        run("CartPole-v1", [-1.0, -3.0, 0.2, -3.5], rand_discrete(2), 300),
        run("CartPole-v1", rng.uniform(-0.05, 0.05, 4), balance, 530),
        run("CartPole-v1", [0.5, 0.0, 0.1, 0.0], rand_discrete(2), 60, stop=False),
    ]
    save("CartPole-v1", cases)

    # Acrobot-v1: state [theta1, theta2, dtheta1, dtheta2]
    def pump(o, t):  # energy pumping: torque with the second joint's velocity
        if rng.random() < 0.15:
            return int(rng.integers(3))
        return 2 if o[5] > 0 else 0

    cases = [
        run("Acrobot-v1", rng.uniform(-0.1, 0.1, 4), rand_discrete(3), 520),
        run("Acrobot-v1", [0.2, -3.1, 4 * np.pi - 0.01, -9 * np.pi + 0.05], rand_discrete(3), 300),
        run("Acrobot-v1", [-0.5, 2.5, -12.0, 27.0], rand_discrete(3), 300),
        run("Acrobot-v1", [3.0, -3.1, 1.0, -1.0], rand_discrete(3), 30, stop=False),
        run("Acrobot-v1", rng.uniform(-0.1, 0.1, 4), pump, 520),
        run("Acrobot-v1", [0.5, -0.5, 1.0, 2.0], pump, 520),
    ]
    save("Acrobot-v1", cases)

    # MountainCar-v0: state [position, velocity]
    def mc_pump(o, t):
        if rng.random() < 0.1:
            return int(rng.integers(3))
        return 2 if o[1] >= 0 else 0

    cases = [
        run("MountainCar-v0", [rng.uniform(-0.6, -0.4), 0.0], rand_discrete(3), 260),
        run("MountainCar-v0", [-1.19, -0.07], rand_discrete(3), 260),
        run("MountainCar-v0", [0.45, 0.069], rand_discrete(3), 260),
        run("MountainCar-v0", [rng.uniform(-0.6, -0.4), 0.0], mc_pump, 260),
        run("MountainCar-v0", [-0.3, 0.05], mc_pump, 260),
    ]
    save("MountainCar-v0", cases)

    # MountainCarContinuous-v0: actions up to ±3 (clipped to ±1 inside), float32 and float64
    def cont(scale):
        return lambda o, t: rng.uniform(-scale, scale, 1)

    def mcc_pump(scale):
        return lambda o, t: [scale * (1.0 if o[1] >= 0 else -1.0) * rng.uniform(0.3, 1.0)]

    cases = [
        run("MountainCarContinuous-v0", [rng.uniform(-0.6, -0.4), 0.0], cont(3.0), 1010, act_dtype=np.float32),
        run("MountainCarContinuous-v0", [-1.19, -0.0699], cont(3.0), 400, act_dtype=np.float64),
        run("MountainCarContinuous-v0", [rng.uniform(-0.6, -0.4), 0.0], mcc_pump(3.0), 600, act_dtype=np.float32),
        run("MountainCarContinuous-v0", [-0.5, 0.0], mcc_pump(1.5), 600, act_dtype=np.float64),
        run("MountainCarContinuous-v0", [0.4, 0.0699], mcc_pump(0.8), 300, act_dtype=np.float32),
    ]
    save("MountainCarContinuous-v0", cases)

    # Pendulum-v1: state [theta, theta_dot], actions up to ±6 (clipped to ±2)
    cases = [
        run("Pendulum-v1", [rng.uniform(-np.pi, np.pi), rng.uniform(-1, 1)], cont(6.0), 230, act_dtype=np.float32),
        run("Pendulum-v1", [np.pi - 1e-3, 7.99], cont(6.0), 230, act_dtype=np.float64),
        run("Pendulum-v1", [-20.0, -8.0], cont(2.0), 120, act_dtype=np.float32),
        run("Pendulum-v1", [13.0, 0.0], cont(0.5), 120, act_dtype=np.float64),
    ]
    save("Pendulum-v1", cases)


def gym_specs(rng):
    """Per env id: (random state, discrete n or None, continuous action scale), and
    controllers (obs -> action) used on every other case."""
    specs = {
        "CartPole-v1": (lambda: rng.uniform(-0.05, 0.05, 4), 2, None),
        "Acrobot-v1": (lambda: rng.uniform([-0.5, -0.5, -1, -1], [0.5, 0.5, 1, 1]), 3, None),
        "MountainCar-v0": (lambda: rng.uniform([-1.2, -0.07], [0.6, 0.07]), 3, None),
        "MountainCarContinuous-v0": (lambda: rng.uniform([-1.2, -0.07], [0.6, 0.07]), None, 3.0),
        "Pendulum-v1": (lambda: rng.uniform([-30, -8], [30, 8]), None, 6.0),
    }
    controllers = {
        "CartPole-v1": lambda o: int(o[2] + 0.5 * o[3] + 0.05 * o[0] + 0.1 * o[1] > 0),
        "Acrobot-v1": lambda o: 2 if o[5] > 0 else 0,
    }
    return specs, controllers


def check_cli(irl, n_cases, seed, make_specs=gym_specs):
    """Random cases through `irl simulate`, compared with Gymnasium; returns mismatches."""
    rng = np.random.default_rng(seed)
    specs, controllers = make_specs(rng)
    bad = 0
    with tempfile.TemporaryDirectory() as d:
        for env_id, (draw, n, scale) in specs.items():
            worst_o = worst_r = 0.0
            steps = 0
            for k in range(n_cases):
                x = draw()
                T = int(rng.integers(1, 1100))
                if n is not None:
                    A = rng.integers(0, n, size=T)
                else:
                    A = rng.uniform(-scale, scale, size=(T, 1))
                    if k % 2 == 0:
                        A = A.astype(np.float32)
                env = gym.make(env_id)
                env.reset(seed=k)
                env.unwrapped.state = np.array(x, dtype=np.float64)
                o = observe(env, x)
                obs, rews, te, tr = [o], [], [], []
                for t in range(T):
                    a = A[t]
                    if env_id in controllers and k % 2 == 0 and rng.random() > 0.1:
                        a = A[t] = controllers[env_id](o)
                    o, r, term, trunc, _ = env.step(int(a) if n is not None else a)
                    obs.append(o)
                    rews.append(r)
                    te.append(term)
                    tr.append(trunc)
                    if term:
                        break
                np.save(os.path.join(d, "x.npy"), np.array(x, dtype=np.float64))
                np.save(os.path.join(d, "a.npy"), A)
                out = os.path.join(d, "t.npz")
                p = subprocess.run([irl, "--quiet", "simulate", "--env", env_id,
                                    "--state", os.path.join(d, "x.npy"),
                                    "--actions", os.path.join(d, "a.npy"), "--out", out],
                                   capture_output=True, text=True)
                if p.returncode != 0:
                    print(f"{env_id} case {k}: irl failed: {p.stderr.strip()}")
                    bad += 1
                    continue
                z = np.load(out)
                obs = np.array(obs, dtype=np.float64)
                if (z["obs"].shape != obs.shape or list(z["terminated"]) != te
                        or list(z["truncated"]) != tr):
                    print(f"{env_id} case {k}: steps or flags differ")
                    bad += 1
                    continue
                worst_o = max(worst_o, float(np.abs(z["obs"] - obs).max()))
                if rews:
                    worst_r = max(worst_r, float(np.abs(z["rews"] - np.array(rews)).max()))
                steps += len(rews)
            print(f"{env_id}: {n_cases} cases, {steps} steps, max |obs error| {worst_o:.3g}, "
                  f"max |reward error| {worst_r:.3g}")
    return bad


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check-cli", metavar="IRL", help="compare this irl binary instead")
    ap.add_argument("--cases", type=int, default=60)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    if args.check_cli:
        raise SystemExit(1 if check_cli(args.check_cli, args.cases, args.seed) else 0)
    main()
