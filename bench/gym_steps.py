"""Environment steps per second: Gymnasium 1.4.0's vector envs vs irl-gym's VecEnv.

64 CartPole-v1 environments stepped with uniformly random actions (drawn every step), on
the same machine in the same run. Gymnasium side: `gymnasium.make_vec(..., "sync")`
(SyncVectorEnv over 64 CartPoleEnv, what SB3-style code uses) and the numpy-vectorised
`CartPoleVectorEnv` ("vector_entry_point"). irl-gym side: `examples/gym_steps.rs`
(cargo --release).

Run from the repository root (for the MuJoCo tasks, a venv with gymnasium[mujoco]==1.4.0 and
mujoco==3.17.0; the example is built with `--features mujoco`):
    python bench/gym_steps.py [--envs 64] [--seconds 3] [--env CartPole-v1 | mujoco ...] [--no-build]
        [--profile release] [--smoke]
Prints one JSON object per implementation, then the ratios.

--smoke: the same code with 4 environments for 0.2 s each, the example built with the `ci`
profile (the test suite's build: no new compilation after `cargo test --profile ci`).
"""

import argparse
import json
import os
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np


def gym_rate(env_id, n, seconds, mode):
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode)
    envs.reset(seed=0)
    rng = np.random.default_rng(1)
    space = envs.single_action_space
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(100):
            if isinstance(space, gym.spaces.Discrete):
                a = rng.integers(0, space.n, size=n)
            else:
                a = rng.uniform(space.low, space.high, size=(n,) + space.shape).astype(np.float32)
            envs.step(a)
        steps += 100
    t = time.perf_counter() - start
    envs.close()
    return {"impl": f"gymnasium {gym.__version__} make_vec({mode})", "env": env_id,
            "num_envs": n, "env_steps_per_s": steps * n / t, "seconds": round(t, 3)}


MUJOCO = ["Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Swimmer-v5", "Ant-v5"]


def ours(env_id, n, seconds, build=True, mujoco=False, profile="release"):
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    if build:
        # The MuJoCo tasks need the `mujoco` feature (linked to this interpreter's wheel).
        features = ["--features", "mujoco"] if mujoco else []
        env = dict(os.environ, IRL_MUJOCO_PYTHON=sys.executable)
        subprocess.run(["cargo", "build", "--profile", profile, "-q", "-p", "irl-gym", *features,
                        "--example", "gym_steps"], cwd=root, check=True, env=env)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
    exe = os.path.join(target, profile, "examples", "gym_steps")
    out = subprocess.run([exe, env_id, str(n), str(seconds)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--env", nargs="+", default=["CartPole-v1"],
                   help="Gymnasium ids; `mujoco` for the five MuJoCo tasks")
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--no-build", action="store_true", help="use the already built example")
    p.add_argument("--profile", default="release", help="cargo profile of the example")
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    if a.smoke:
        a.envs, a.seconds, a.profile = 4, 0.2, "ci"
    ids = [i for e in a.env for i in (MUJOCO if e == "mujoco" else [e])]
    build = not a.no_build
    for env_id in ids:
        results = [gym_rate(env_id, a.envs, a.seconds, "sync")]
        if env_id == "CartPole-v1":
            results.append(gym_rate(env_id, a.envs, a.seconds, "vector_entry_point"))
        mine = ours(env_id, a.envs, a.seconds, build=build, mujoco=any(i in MUJOCO for i in ids),
                    profile=a.profile)
        build = False
        for r in results + [mine]:
            print(json.dumps(r))
        for r in results:
            print(f"{env_id}: irl-gym / {r['impl']}: {mine['env_steps_per_s'] / r['env_steps_per_s']:.1f}x",
                  flush=True)


if __name__ == "__main__":
    main()
