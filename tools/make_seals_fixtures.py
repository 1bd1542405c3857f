"""Reference trajectories from seals 0.2.1 (on Gymnasium 1.4.0) for irl-gym's seals ids.

Run with the venv that has seals:  /work/venvs/peers/bin/python tools/make_seals_fixtures.py
Writes crates/irl-gym/tests/fixtures/seals/<CartPole-v0|MountainCar-v0>.npz in the format of
tools/make_gym_fixtures.py (whose `run` and `save` it uses): the state is set with
env.unwrapped.state = x (seals' cart-pole itself; the Gymnasium mountain car inside seals'
wrappers), then the actions are applied through gymnasium.make("seals/...").

The cases cover what seals changes: θ wrapping past ±π (fast spins, a start angle beyond
π), reward 0 off the track and 1 again back on it, the mountain car's absorbing state after
the goal (and after the inner 200-step limit), and stepping past the time limit.

With `--check-cli PATH/TO/irl [--cases N] [--seed S]` it writes no fixtures and instead
compares `irl simulate` with seals on N fresh random cases per environment.
"""

import argparse
import warnings

import numpy as np
import seals  # noqa: F401  (registers the seals/ ids)

from make_gym_fixtures import check_cli, run, save

warnings.filterwarnings("ignore")


def cartpole_balance(o):
    return int(o[2] + 0.5 * o[3] + 0.05 * o[0] + 0.1 * o[1] > 0)


def mc_pump(o):
    return 2 if o[1] >= 0 else 0


def main():
    rng = np.random.default_rng(20240602)

    def rand_discrete(n):
        return lambda o, t: int(rng.integers(n))

    def noisy(policy, n, p=0.1):
        return lambda o, t: int(rng.integers(n)) if rng.random() < p else policy(o)

    cp = "seals/CartPole-v0"
    cases = [
        run(cp, rng.uniform(-0.05, 0.05, 4), rand_discrete(2), 560),
        run(cp, rng.uniform(-0.05, 0.05, 4), noisy(cartpole_balance, 2), 530),
        run(cp, [0.5, 0.0, 3.1, 2.0], rand_discrete(2), 300),
        run(cp, [0.0, 0.0, 0.0, 15.0], rand_discrete(2), 200),  # spins: many wraps
        run(cp, [0.3, -1.0, -7.0, 0.5], rand_discrete(2), 100),  # start angle beyond -2π
        run(cp, [2.3, 1.5, -0.15, 2.0], rand_discrete(2), 300),  # leaves the track
        run(cp, [2.5, -3.0, 0.1, 0.0], noisy(cartpole_balance, 2), 100),  # off it, back on
    ]
    save(cp, cases)

    mc = "seals/MountainCar-v0"
    cases = [
        run(mc, [rng.uniform(-0.6, -0.4), 0.0], rand_discrete(3), 260),
        run(mc, [rng.uniform(-0.6, -0.4), 0.0], noisy(mc_pump, 3), 260),  # goal, absorbs
        run(mc, [0.45, 0.069], rand_discrete(3), 260),  # goal at once
        run(mc, [-1.19, -0.07], rand_discrete(3), 230),  # left wall
        run(mc, [-0.3, 0.05], noisy(mc_pump, 3), 260),
        run(mc, [0.55, -0.01], rand_discrete(3), 60),  # past the goal line, moving back
    ]
    save(mc, cases)


def seals_specs(rng):
    specs = {
        "seals/CartPole-v0": (lambda: rng.uniform([-3, -3, -8, -10], [3, 3, 8, 10]), 2, None),
        "seals/MountainCar-v0": (lambda: rng.uniform([-1.2, -0.07], [0.6, 0.07]), 3, None),
    }
    controllers = {"seals/CartPole-v0": cartpole_balance, "seals/MountainCar-v0": mc_pump}
    return specs, controllers


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check-cli", metavar="IRL", help="compare this irl binary instead")
    ap.add_argument("--cases", type=int, default=60)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    if args.check_cli:
        bad = check_cli(args.check_cli, args.cases, args.seed, make_specs=seals_specs)
        raise SystemExit(1 if bad else 0)
    main()
