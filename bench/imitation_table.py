#!/usr/bin/env python3
"""Imitation table: `irl learn {gail,airl,bc}` on experts' demonstrations, scored in Gymnasium.

For every task × algo × seed it runs

    irl learn ALGO --env ID --demos DEMOS/ID.npz --seed S [--steps N] --out P.safetensors --quiet

(bc takes no --steps; `/` in an id becomes `_` in file names; with --trajectories 4,11,25, also
for each count k on the first k trajectories of the file; a row's task names its count, the
whole file's without --trajectories), records the wall-clock seconds and
the JSON line the command prints, then runs the saved policy in Gymnasium itself with numpy
alone (the loader of tools/eval_policy_gymnasium.py) for --episodes episodes from reset seeds
--eval-seed, --eval-seed + 1, .... Returns are scaled by DEMOS/summary.json (written by
tools/make_sb3_demos.py, or tools/make_policy_demos.py for a demonstrator `irl train` made,
which the demonstrations column then names): random policy 0, expert 1.

For gail, airl and the controls the run's `--log` curve gives the steps (and, pro rata, the
seconds) at which the training episodes' mean return, over the last 10 updates, first reaches
scaled 0.9.

The algo `const+1` / `const-1` is a control: `irl train ppo --env ID --reward constant:1` (or
`constant:-1`) with the same steps and seed, no demonstrations.

The algo `dagger` needs an expert policy file to query: DAgger's experts are `irl train`'s
(the SB3 experts are torch files), trained once per task into --experts (EXPERTS below: algo
and steps) and scored there; DAgger starts from the same demonstrations.

With --reoptimise, every gail / airl run also writes its learned reward (`--reward-out`), and a
fresh policy is trained on it, `irl train ppo --env ID --reward R.safetensors --seed S + 100`
with the same steps, scored the same way (rows `gail→ppo`, `airl→ppo`): the lecture's "learn a
reward, optimise it again".

    python bench/imitation_table.py --demos /work/venvs/demos --tasks CartPole-v1 \
        --algos gail,airl,bc --seeds 0,1,2 [--steps CartPole-v1=300000] [--jobs 1] \
        [--extra "--generator ppo"] [--irl target/release/irl] [--reoptimise] [--out results.json]

Writes --out (a JSON list of rows, one per run) after every run, and markdown tables beside it
(.md): one row per task and algo, and the GAIL paper's layout (a row per task, demonstrations
file and trajectory count, a column per algo). Each row names its demonstrations file by the
first 12 hex digits of its SHA-256 (`demos`; rows written before files were hashed have none:
"unrecorded") and the expert's and random policy's returns that scaled it: SB3 trains a
different expert from the same seed on another machine, and its rows are other runs. An
existing --out is extended: a run whose task, algo, seed, trajectory count, steps, --extra and
demonstrations file already have a row that succeeded is not run again (so an interrupted
table goes on where it stopped, and the benchmarks page's MuJoCo table grows run by run); --merge adds
the rows of other result files; --table-only prints the tables of --out. The MuJoCo
demonstrations the benchmarks page's table uses are committed in bench/demos (the default --demos; its
README says how they were made).

    python bench/imitation_table.py \
        --tasks Hopper-v5,HalfCheetah-v5,Walker2d-v5,Swimmer-v5,Ant-v5 --algos bc,gail,airl \
        --trajectories 4,11,25 --seeds 0,1,2 --irl target/release/irl \
        --out bench/results/mujoco_imitation.json

Needs numpy, gymnasium, safetensors (and seals for the seals/ ids).

--smoke: the same code on CartPole-v1 from bench/demos/classic (its first 2 trajectories),
gail, airl and bc with seed 0, 4096 generator steps, --reoptimise, 2 evaluation episodes,
into a temporary --out (seconds).
"""
import argparse
import hashlib
import json
import shlex
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
from eval_policy_gymnasium import episode_returns  # noqa: E402

STEPS = {
    # MuJoCo (irl built with --features mujoco): the GAIL paper's tasks.
    "Hopper-v5": 2_000_000,
    "HalfCheetah-v5": 2_000_000,
    "Walker2d-v5": 2_000_000,
    "Swimmer-v5": 2_000_000,
    "Ant-v5": 2_000_000,
    "CartPole-v1": 300_000,
    "Acrobot-v1": 1_000_000,
    "MountainCar-v0": 1_000_000,
    "Pendulum-v1": 1_000_000,
    "MountainCarContinuous-v0": 1_000_000,
    "seals/CartPole-v0": 300_000,
    "seals/MountainCar-v0": 1_000_000,
}


# `irl train` experts for DAgger: (algo, steps), settings of the RL benchmark (bench/rl_table.sh).
EXPERTS = {
    "CartPole-v1": ("ppo", 100_000),
    "Acrobot-v1": ("trpo", 200_000),
    "MountainCar-v0": ("ppo", 1_000_000),
    "Pendulum-v1": ("ppo", 1_000_000),
    "seals/CartPole-v0": ("trpo", 100_000),
    "seals/MountainCar-v0": ("ppo", 1_000_000),
}


def expert_of(a, task):
    """DAgger's expert for `task` (trained with seed 0 unless --experts already has it)."""
    path = a.experts / f"{safe(task)}.safetensors"
    if not path.exists():
        algo, steps = EXPERTS[task]
        tmp = path.with_suffix(".tmp.safetensors")
        subprocess.run([a.irl, "train", algo, "--env", task, "--steps", str(steps), "--seed", "0",
                        "--out", str(tmp), "--quiet"], check=True, capture_output=True)
        tmp.rename(path)
    return path


def safe(task):
    return task.replace("/", "_")


def env_of(a, name):
    """The Gymnasium id of a demonstrations name: a task id, or another demonstrator's file
    of the same task (tools/make_sb3_demos.py's TASK:NAME variants, tools/cut_demos.py's
    files), whose DEMOS/summary.json entry names its `task`."""
    return a.summary.get(name, {}).get("task", name)


def n_traj_of(summary, task):
    """How many trajectories DEMOS/<task>.npz holds."""
    return len(summary[task]["episode_lengths"])


def key(row):
    """What makes two rows the same run: the demonstrations file too (rows written before files
    were hashed have none), since an expert trained again elsewhere is another expert."""
    return (row["env"], row["algo"], row["seed"], row["n_traj"], row.get("steps"),
            row.get("extra", ""), row.get("demos"))


def demos_id(a, task):
    """The first 12 hex digits of DEMOS/<task>.npz's SHA-256 (the whole file, of which the
    trajectory counts take the first k)."""
    if task not in a.ids:
        a.ids[task] = hashlib.sha256((a.demos / f"{safe(task)}.npz").read_bytes()).hexdigest()[:12]
    return a.ids[task]


SUBSETS = threading.Lock()  # runs in parallel (--jobs) share a subset file: one writes it


def demos_of(a, task, n_traj):
    """DEMOS/<task>.npz, or its first `n_traj` trajectories (written once beside the policies)."""
    full = a.demos / f"{safe(task)}.npz"
    if n_traj == n_traj_of(a.summary, task):
        return full
    path = a.policies / f"{safe(task)}_{n_traj}traj.npz"
    with SUBSETS:
        if not path.exists():
            write_subset(full, path, n_traj)
    return path


def write_subset(full, path, n_traj):
    """Write the first `n_traj` trajectories of `full` to `path` (through a temporary file)."""
    z = np.load(full)
    ends = list(z["indices"]) + [len(z["acts"])]
    if n_traj > len(ends):
        sys.exit(f"{full}: {len(ends)} trajectories, fewer than {n_traj}")
    n = int(ends[n_traj - 1])  # actions of the first n_traj trajectories
    out = dict(obs=z["obs"][:n + n_traj], acts=z["acts"][:n],
               indices=np.asarray(ends[:n_traj - 1], dtype=np.int64),
               terminal=z["terminal"][:n_traj], rews=z["rews"][:n], infos=z["infos"][:n])
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **out)
    tmp.rename(path)


def command(a, task, algo, seed, policy, n_traj):
    if algo.endswith("→ppo"):
        reward = policy.with_name(policy.stem.replace("→ppo", "") + ".reward.safetensors")
        cmd = [a.irl, "train", "ppo", "--env", env_of(a, task), "--reward", str(reward)]
        seed += 100
    elif algo == "dagger":
        cmd = [a.irl, "learn", "dagger", "--env", env_of(a, task),
               "--expert", str(expert_of(a, env_of(a, task))),
               "--demos", str(demos_of(a, task, n_traj))]
    elif algo.startswith("const"):
        sign = algo[len("const"):]  # "+1" / "-1"
        cmd = [a.irl, "train", "ppo", "--env", env_of(a, task),
               "--reward", f"constant:{sign.lstrip('+')}"]
    else:
        cmd = [a.irl, "learn", algo, "--env", env_of(a, task),
               "--demos", str(demos_of(a, task, n_traj))]
        if a.reoptimise and algo in ("gail", "airl"):
            cmd += ["--reward-out", str(policy.with_name(policy.stem + ".reward.safetensors"))]
    cmd += ["--seed", str(seed)]
    if algo not in ("bc", "dagger"):
        cmd += ["--steps", str(a.steps[env_of(a, task)]), "--log", str(policy.with_suffix(".csv"))]
    extra = [] if algo.endswith("→ppo") else shlex.split(a.extra)
    return cmd + ["--out", str(policy), "--quiet"] + extra


def steps_to(curve_csv, threshold):
    """First env-step count of a `--log` curve at which the training episodes' mean return (the
    stochastic policy's, mean over the last 10 rows' episodes) reaches `threshold`."""
    try:
        lines = Path(curve_csv).read_text().splitlines()
    except OSError:
        return None
    cols = lines[0].split(",")
    i, k = cols.index("steps"), cols.index("mean_return")
    pts = [(int(f[i]), float(f[k])) for f in (ln.split(",") for ln in lines[1:]) if f[k]]
    for j in range(len(pts)):
        window = [r for _, r in pts[max(0, j - 9):j + 1]]
        if np.mean(window) >= threshold:
            return pts[j][0]
    return None


def runs_of(a, summary, task, algo, seed, n_traj):
    """The run, then (with --reoptimise, for gail / airl) its learned reward re-optimised."""
    rows = [one_run(a, summary, task, algo, seed, n_traj)]
    if a.reoptimise and algo in ("gail", "airl") and rows[0]["rc"] == 0:
        rows.append(one_run(a, summary, task, algo + "→ppo", seed, n_traj))
    return rows


def one_run(a, summary, task, algo, seed, n_traj):
    policy = a.policies / f"{safe(task)}_{n_traj}traj_{algo}_s{seed}.safetensors"
    cmd = command(a, task, algo, seed, policy, n_traj)
    env = env_of(a, task)
    row = dict(task=f"{task} ({n_traj} traj)", env=env, algo=algo, seed=seed, n_traj=n_traj,
               steps=None if algo in ("bc", "dagger") else a.steps[env], extra=a.extra,
               demos=demos_id(a, task), expert_return=summary[task]["expert_mean_return"],
               random_return=summary[task]["random_mean_return"], cmd=shlex.join(cmd))
    algo_of_expert = summary[task].get("expert", {}).get("algo", "")
    if algo_of_expert.startswith("irl"):  # a demonstrator `irl train` made (make_policy_demos.py)
        row["expert_algo"] = algo_of_expert
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    row["seconds"] = round(time.perf_counter() - t0, 2)
    row["rc"] = r.returncode
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    row["line"] = json.loads(lines[-1]) if lines else None
    if r.returncode != 0:
        err = [ln for ln in r.stderr.strip().splitlines() if ln.strip()] or [""]
        row["error"] = next((ln for ln in err if ln.lower().startswith("error")), err[-1])
        print(f"FAILED {row['cmd']}: {row['error']}", file=sys.stderr, flush=True)
        return row
    rets = episode_returns(str(policy), env, a.episodes, a.eval_seed)
    lo, hi = summary[task]["random_mean_return"], summary[task]["expert_mean_return"]
    row["mean_return"] = float(np.mean(rets))
    row["std_return"] = float(np.std(rets))
    row["scaled"] = (row["mean_return"] - lo) / (hi - lo)
    row["returns"] = rets
    if algo == "dagger":
        exp = episode_returns(str(expert_of(a, env)), env, a.episodes, a.eval_seed)
        row["expert_scaled"] = (float(np.mean(exp)) - lo) / (hi - lo)
    if algo not in ("bc", "dagger") and row["line"]:
        n = steps_to(policy.with_suffix(".csv"), lo + 0.9 * (hi - lo))
        row["steps_to_0.9"] = n
        total = row["line"].get("steps") or a.steps[env]
        row["seconds_to_0.9"] = None if n is None else round(row["seconds"] * n / total, 2)
    print(f"{task} {algo} seed {seed}: return {row['mean_return']:.1f}, scaled "
          f"{row['scaled']:.3f}, {row['seconds']} s", file=sys.stderr, flush=True)
    return row


def label(row):
    """The algo as a table names it: with its --extra when the run had one (another setting,
    another row or column)."""
    return f"{row['algo']} {row['extra']}" if row.get("extra") else row["algo"]


def table(rows, summary):
    out = ["| task | algo | demonstrations | scaled return (mean) | per seed | return (mean) | expert / random | seconds (mean) | steps / seconds to 0.9 (per seed) |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    keys = list(dict.fromkeys((r["task"], label(r), r.get("demos")) for r in rows))
    for task, algo, demos in keys:
        rs = [r for r in rows if (r["task"], label(r), r.get("demos")) == (task, algo, demos)]
        ok = [r for r in rs if "scaled" in r]
        per_seed = ", ".join(f"{r['scaled']:.2f}" if "scaled" in r else "failed" for r in rs)
        scaled = f"{np.mean([r['scaled'] for r in ok]):.2f}" if ok else "—"
        ret = f"{np.mean([r['mean_return'] for r in ok]):.1f}" if ok else "—"
        r0 = rs[0]
        if "expert_return" in r0:
            hi, lo = r0["expert_return"], r0["random_return"]
        else:
            s = summary[r0.get("env", task)]
            hi, lo = s["expert_mean_return"], s["random_mean_return"]
        ref = f"{hi:.1f} / {lo:.1f}"
        secs = f"{np.mean([r['seconds'] for r in rs]):.2f}"
        to = ", ".join(
            "—" if r.get("steps_to_0.9") is None else f"{r['steps_to_0.9'] // 1000}k / {r['seconds_to_0.9']:.0f} s"
            for r in rs) if rs[0]["algo"] not in ("bc", "dagger") else ""
        if rs[0]["algo"] == "dagger":
            to = f"expert (irl train): {rs[0].get('expert_scaled', float('nan')):.2f}"
        out.append(f"| {task} | {algo} | {demos or 'unrecorded'} | {scaled} | {per_seed} | {ret} | {ref} | {secs} | {to} |")
    return "\n".join(out)


def paper_table(rows, summary, algos=("bc", "gail", "airl")):
    """The GAIL paper's layout: a row per task, demonstrations file and trajectory count, a
    column per algo, each cell the mean scaled return over seeds with the seeds' values (seed
    order) after it. A run with --extra gets a column of its own after its algo's."""
    ok = [r for r in rows if "scaled" in r and r["algo"] in algos]
    algos = [x for a in algos for x in dict.fromkeys(
        [a] + [label(r) for r in ok if r["algo"] == a])]
    order = list(STEPS)
    head = "| task | demonstrations | trajectories | " + " | ".join(algos) + " |"
    out = [head, "|" + " --- |" * (3 + len(algos))]
    cells = {}
    for r in ok:
        by = f"{r['expert_algo']} " if r.get("expert_algo") else ""
        demos = f"{r.get('demos') or 'unrecorded'}, {by}expert {r['expert_return']:.1f}"
        cells.setdefault((r["env"], demos, r["n_traj"], label(r)), []).append(r)
    for env, demos, k in sorted({c[:3] for c in cells},
                                key=lambda c: (order.index(c[0]) if c[0] in order else len(order),
                                               c)):
        line = []
        for algo in algos:
            rs = sorted(cells.get((env, demos, k, algo), []), key=lambda r: r["seed"])
            if not rs:
                line.append("")
                continue
            seeds = ", ".join(f"{r['scaled']:.2f}" for r in rs)
            line.append(f"{np.mean([r['scaled'] for r in rs]):.2f} ({seeds})")
        out.append(f"| {env} | {demos} | {k} | " + " | ".join(line) + " |")
    return "\n".join(out)


def write(a, rows, summary):
    """--out and its tables, each to a temporary file renamed over the last."""
    for path, text in ((a.out, json.dumps(rows, indent=1) + "\n"),
                       (a.out.with_suffix(".md"), table(rows, summary) + "\n\n"
                        + paper_table(rows, summary) + "\n")):
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text)
        tmp.rename(path)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--demos", type=Path, default=Path("bench/demos"),
                   help="tools/make_sb3_demos.py's --out (default: the committed MuJoCo files)")
    p.add_argument("--irl", default="target/release/irl")
    p.add_argument("--tasks", default=",".join(STEPS),
                   help="comma-separated Gymnasium ids, or names of other demonstrations files "
                   "in --demos whose summary entry names their task (env_of)")
    p.add_argument("--algos", default="gail,airl,bc",
                   help="gail, airl, bc, dagger, const+1, const-1")
    p.add_argument("--experts", type=Path, default=None,
                   help="DAgger's expert files (default: OUT without suffix + _experts/)")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--trajectories", default="",
                   help="comma-separated trajectory counts (the first k of each demos file, "
                   "e.g. 4,11,25 as in the GAIL paper); default: the whole file")
    p.add_argument("--steps", action="append", default=[], metavar="ID=N",
                   help="generator steps for one task (repeatable); defaults: "
                   + ", ".join(f"{k}={v}" for k, v in STEPS.items()))
    p.add_argument("--jobs", type=int, default=1, help="runs in parallel")
    p.add_argument("--extra", default="",
                   help="arguments appended to every irl command but the re-optimisations")
    p.add_argument("--reoptimise", action="store_true",
                   help="also train PPO from a fresh seed on each gail / airl learned reward")
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--eval-seed", type=int, default=3000, help="first reset seed of evaluation")
    p.add_argument("--out", type=Path, default=Path("results.json"))
    p.add_argument("--policies", type=Path, default=None,
                   help="where policies go (default: OUT without suffix + _policies/)")
    p.add_argument("--merge", type=Path, nargs="*", default=[],
                   help="other result files whose rows join --out's (a run already there wins)")
    p.add_argument("--rerun", action="store_true", help="run again what --out already has")
    p.add_argument("--table-only", action="store_true", help="print --out's tables, run nothing")
    p.add_argument("--smoke", action="store_true", help="tiny sizes: a check that it runs")
    a = p.parse_args()
    if a.smoke:
        smoke_dir = tempfile.TemporaryDirectory()  # removed at exit
        a.demos = Path(__file__).resolve().parent / "demos" / "classic"
        a.tasks, a.algos, a.seeds, a.trajectories = "CartPole-v1", "gail,airl,bc", "0", "2"
        a.steps, a.episodes, a.reoptimise = ["CartPole-v1=4096"], 2, True
        a.out, a.policies, a.experts = Path(smoke_dir.name) / "results.json", None, None
    a.demos = a.demos.resolve()
    a.ids = {}
    a.steps = {**STEPS, **{k: int(float(v)) for k, v in (s.split("=", 1) for s in a.steps)}}
    tasks = [t for t in a.tasks.split(",") if t]
    algos = [x for x in a.algos.split(",") if x]
    seeds = [int(s) for s in a.seeds.split(",") if s]
    for x in algos:
        if x not in ("gail", "airl", "bc", "dagger", "sqil", "const+1", "const-1"):
            sys.exit(f"unknown algo {x!r}")
    summary = a.summary = json.loads((a.demos / "summary.json").read_text())
    rows = json.loads(a.out.read_text()) if a.out.exists() else []
    for other in a.merge:
        rows += json.loads(other.read_text())
    done = {}
    for r in rows:  # the first successful row of each run stays
        if not r.get("n_traj"):  # the whole file, in rows written before counts were recorded
            r["n_traj"] = n_traj_of(summary, r["env"])
            r["task"] = f"{r['env']} ({r['n_traj']} traj)"
        k = key(r)
        if k not in done or ("scaled" in r and "scaled" not in done[k]):
            done[k] = r
    rows = list(done.values())
    if a.merge:
        write(a, rows, summary)
    if a.table_only:
        print(table(rows, summary) + "\n\n" + paper_table(rows, summary))
        return
    for t in tasks:
        if t not in summary or env_of(a, t) not in a.steps:
            sys.exit(f"{t}: not in {a.demos / 'summary.json'} or has no default --steps")
    a.policies = a.policies or a.out.with_name(a.out.stem + "_policies")
    a.policies.mkdir(parents=True, exist_ok=True)
    a.experts = a.experts or a.out.with_name(a.out.stem + "_experts")
    a.experts.mkdir(parents=True, exist_ok=True)
    if "dagger" in algos:
        for t in tasks:
            if env_of(a, t) not in EXPERTS:
                sys.exit(f"{t}: dagger has no `irl train` expert setting (EXPERTS)")
        for t in tasks:  # once per task, before the runs share them
            expert_of(a, env_of(a, t))
    counts = [int(k) for k in a.trajectories.split(",") if k] or [None]  # None: the whole file
    runs = [(t, x, s, k or n_traj_of(summary, t))
            for t in tasks for k in counts for x in algos for s in seeds]
    lock = threading.Lock()

    def todo(run):
        t, x, s, k = run
        probe = dict(env=env_of(a, t), algo=x, seed=s, n_traj=k,
                     steps=None if x in ("bc", "dagger") else a.steps[env_of(a, t)], extra=a.extra,
                     demos=demos_id(a, t))
        old = done.get(key(probe))
        return a.rerun or old is None or "scaled" not in old

    def go(run):
        new = runs_of(a, summary, *run)
        with lock:
            for r in new:
                done[key(r)] = r
            write(a, list(done.values()), summary)

    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        list(pool.map(go, [r for r in runs if todo(r)]))
    write(a, list(done.values()), summary)
    print(table(list(done.values()), summary) + "\n\n" + paper_table(list(done.values()), summary))


if __name__ == "__main__":
    main()
