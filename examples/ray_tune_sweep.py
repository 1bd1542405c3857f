"""A Ray Tune sweep over irl's tabular learners: learners × settings × seeds, each trial one
fit on its own objectworld, scored by EVD on that world and on a new one (transfer).

The same script runs on one machine or a Ray cluster: `--address auto` (or RAY_ADDRESS)
joins a running cluster, and Ray places the trials; nothing here schedules work itself.
Each trial calls `irl` in-process (the learners release the GIL, so Ray's worker threads
and processes run in parallel).

    pip install . "ray[tune]"
    python examples/ray_tune_sweep.py --smoke --out sweep.json     # within a minute, 2 CPUs
    python examples/ray_tune_sweep.py --out sweep.json              # the full grid

The results table is a JSON list of rows: algo, settings, seed, evd, evd_new_world (the
learned θ on a new world; null for models that cannot transfer), demo_nll, seconds, stop.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def trial(config: dict) -> dict:
    """One fit: world and demonstrations from the trial's seed, then the learner."""
    import irl

    # Ray gives each trial one CPU (`tune.with_resources(..., {"cpu": 1})` below): irl's
    # parallel work uses one thread, so that trials side by side do not oversubscribe the
    # machine (irl's own pool would otherwise start a thread per core in every trial).
    irl.set_num_threads(1)
    size, horizon, episodes = config["size"], config["horizon"], config["episodes"]
    world = irl.worlds.objectworld(size=size, horizon=horizon, seed=config["seed"])
    demos = irl.sample_demos(world, episodes=episodes, seed=config["seed"])
    settings = {k: v for k, v in config["settings"].items() if v is not None}
    t0 = time.perf_counter()
    fit = irl.learn(config["algo"], world, demos, **settings)
    seconds = time.perf_counter() - t0
    score = irl.evaluate_reward(world, fit, demos)
    # transfer: the same learned model on a new world (linear / network models re-evaluate
    # on the new world's features; a per-state table cannot transfer)
    new = irl.worlds.objectworld(size=size, horizon=horizon, seed=1000 + config["seed"])
    transfer = None
    if fit.model == "linear":
        transfer = irl.evaluate_reward(new, new.features @ fit.theta)["evd"]
    row = {
        "algo": config["algo"],
        "settings": config["settings"],
        "seed": config["seed"],
        "evd": score["evd"],
        "evd_new_world": transfer,
        "demo_nll": score["demo_nll"],
        "seconds": seconds,
        "stop": fit.stop,
    }
    return row


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--smoke", action="store_true", help="a 4-trial grid on an 8×8 world (CI)")
    p.add_argument("--out", default="sweep.json", help="the results table (JSON list of rows)")
    p.add_argument("--address", default=os.environ.get("RAY_ADDRESS"), help="a Ray cluster (default: start one here)")
    p.add_argument("--cpus", type=int, default=None, help="CPUs for a local Ray (default: all)")
    args = p.parse_args(argv)

    import ray
    from ray import tune

    if args.smoke:
        world = {"size": 8, "horizon": 16, "episodes": 32}
        learners = [{"algo": "mce", "settings": {"l2": 0.01}}, {"algo": "maxent", "settings": {"l2": 0.01}}]
        seeds = [0, 1]
    else:
        world = {"size": 32, "horizon": 50, "episodes": 64}
        learners = (
            [{"algo": "mce", "settings": {"l2": l2}} for l2 in ("auto", 1.0, 0.1, 0.01)]
            + [{"algo": "maxent", "settings": {"l2": l2}} for l2 in (0.1, 0.01)]
            + [{"algo": "psi", "settings": {"psi": psi}} for psi in ("ga", "l2", "linear")]
            + [{"algo": "deep-maxent", "settings": {"weight_decay": wd}} for wd in (1e-2, 1e-3)]
        )
        seeds = [0, 1, 2, 3, 4]

    ray.init(address=args.address, num_cpus=None if args.address else args.cpus, include_dashboard=False,
             log_to_driver=False, configure_logging=False)

    # (grid points carry the learner as one value; unpack it for the trial)
    def irl_fit(c):
        return trial({**world, **c["learner"], "seed": c["seed"]})

    tuner = tune.Tuner(
        tune.with_resources(irl_fit, {"cpu": 1}),
        param_space={"learner": tune.grid_search(learners), "seed": tune.grid_search(seeds)},
        run_config=tune.RunConfig(verbose=0, storage_path=os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(args.out)), ".ray_results"))),
    )
    results = tuner.fit()
    rows = []
    for r in results:
        if r.error:
            print(f"trial failed: {r.error}", file=sys.stderr)
            return 1
        rows.append({k: r.metrics[k] for k in TABLE_KEYS})
    rows.sort(key=lambda r: (r["algo"], json.dumps(r["settings"], sort_keys=True), r["seed"]))
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(rows, f, indent=1)
    os.replace(tmp, args.out)
    print(f"{len(rows)} rows -> {args.out}", file=sys.stderr)
    ray.shutdown()
    return 0


TABLE_KEYS = ("algo", "settings", "seed", "evd", "evd_new_world", "demo_nll", "seconds", "stop")

if __name__ == "__main__":
    sys.exit(main())
