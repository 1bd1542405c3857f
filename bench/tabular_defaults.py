#!/usr/bin/env python3
"""The tabular learners' defaults on random MDPs they were not tuned on.

Draws `--n` random ("Garnet") MDPs per dynamics kind with `irl env random` (states 10-60,
actions 2-4, horizon 5-25, random or one-hot features), samples soft demonstrations from the
true reward (`irl demos`, 30-1000 of them), and fits:

- deterministic dynamics (one successor per state-action): `irl learn maxent --init demos`
  against `irl learn mce --l2 0`. The two objectives coincide there, so both should reach
  the fixed point: the table gives each one's feature-matching residual and stop reason.
- stochastic dynamics (2-5 successors, Dirichlet rows): default `irl learn mce` (`--l2 auto`)
  against `irl learn mce --l2 0`, scored by how far each fitted reward's soft policy is from
  the demonstrator's true occupancy (the soft-optimal policy of the true reward; not the
  demonstrations' empirical one, which exact matching reproduces with its sampling error).

Occupancies are computed here with a dense soft planner in numpy (the textbook recursion,
independent of the crate): visits per episode Σ_{t=0..H} D_t(s), from the MDP's initial
distribution, the distance max_s |Δ| / max_s (teacher's visits). The learned reward is
planned with its file's `final_state` convention, the teacher's with imitation's (the final
state unrewarded, as `irl demos` samples it).

    python bench/tabular_defaults.py [--n 20] [--smoke] [--out bench/results/tabular_defaults.json]
"""
import argparse
import json
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def soft_policy(P, r, H, rewarded):
    """π_t(a|s), t < H, of the causal soft recursion: Q_t = r + P V_{t+1}, V_t = logsumexp_a
    Q_t, V_H = r (rewarded final state) or 0 (unrewarded: Q_{H-1} = r)."""
    S, A, _ = P.shape
    v = r.copy() if rewarded else np.zeros(S)
    pis = []
    for _ in range(H):
        q = r[:, None] + P @ v
        m = q.max(axis=1, keepdims=True)
        v = (m + np.log(np.exp(q - m).sum(axis=1, keepdims=True)))[:, 0]
        pis.append(np.exp(q - v[:, None]))
    return pis[::-1]


def visits(P, pis, d0):
    """Σ_{t=0..H} D_t: expected visits per episode, final state included."""
    d, occ = d0.copy(), d0.copy()
    for pi in pis:
        d = np.einsum("s,sa,sat->t", d, pi, P)
        occ += d
    return occ


def empirical_visits(demos, S):
    return np.bincount(demos["obs"], minlength=S) / (len(demos["indices"]) + 1)


def run(cmd):
    cmd = [str(c) for c in cmd]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))}: exit {p.returncode}\n{p.stderr}")
    return p


def text(a):
    """A string key of an npz file (stored as bytes, or as a numpy string)."""
    return bytes(a).decode() if a.dtype == np.uint8 else str(a)


def fit(irl, algo, mdp, demos, out, extra):
    t0 = time.perf_counter()
    run([irl, "learn", algo, "--mdp", mdp, "--demos", demos, "--out", out, "--quiet", *extra])
    secs = time.perf_counter() - t0
    f = np.load(out)
    return dict(reward=f["reward"], residual=float(f["residual"]),
                stop=text(f["stop"]).split(" (")[0], iterations=int(f["iterations"]),
                l2=float(f["l2"]), seconds=round(secs, 3), final_state=text(f["final_state"]))


def draw(i, kind, smoke):
    r = random.Random(f"{kind}-{i}")
    cfg = dict(
        size=r.randint(10, 20 if smoke else 60), actions=r.randint(2, 4),
        horizon=r.randint(5, 10 if smoke else 25), episodes=r.choice([30, 100, 300, 1000]),
        features=r.choice(["random", "onehot"]), seed=i,
    )
    if kind == "deterministic":
        cfg.update(branching=1, alpha=1.0)
    else:
        cfg.update(branching=r.randint(2, 5), alpha=r.choice([0.3, 1.0, 3.0]))
    return cfg


def one(irl, kind, cfg, tmp):
    mdp, demos = tmp / "mdp.npz", tmp / "demos.npz"
    run([irl, "env", "random", "--size", cfg["size"], "--actions", cfg["actions"],
         "--branching", cfg["branching"], "--alpha", cfg["alpha"], "--features", cfg["features"],
         "--horizon", cfg["horizon"], "--seed", cfg["seed"], "--out", mdp, "--quiet"])
    run([irl, "demos", "--mdp", mdp, "--episodes", cfg["episodes"], "--seed", cfg["seed"],
         "--out", demos, "--quiet"])
    m, d = np.load(mdp), np.load(demos)
    P, r, d0, H = m["transition_matrix"], m["reward_matrix"], m["initial_state_dist"], int(m["horizon"])
    S = P.shape[0]
    teacher = visits(P, soft_policy(P, r, H, rewarded=False), d0)
    emp = empirical_visits(d, S)
    starts = np.bincount(d["obs"][np.r_[0, d["indices"] + np.arange(1, len(d["indices"]) + 1)]],
                         minlength=S) / (len(d["indices"]) + 1)
    scale = teacher.max()
    row = dict(kind=kind, **cfg,
               demos_vs_teacher=float(np.abs(emp - teacher).max() / scale))
    if kind == "deterministic":
        fits = {"maxent": ("maxent", ["--init", "demos"]), "mce_l2_0": ("mce", ["--l2", "0"])}
    else:
        fits = {"mce": ("mce", []), "mce_l2_0": ("mce", ["--l2", "0"])}
    for name, (algo, extra) in fits.items():
        f = fit(irl, algo, mdp, demos, tmp / f"{name}.npz", [str(x) for x in extra])
        pis = soft_policy(P, f.pop("reward"), H, f["final_state"] == "rewarded")
        f["vs_teacher"] = float(np.abs(visits(P, pis, d0) - teacher).max() / scale)
        # from the demonstrations' first states: with one-hot features and `--init demos`
        # (mce's default) this is the learner's own residual, a check of this planner
        f["vs_demos"] = float(np.abs(visits(P, pis, starts) - emp).max() / emp.max())
        row[name] = f
    return row


def table(rows):
    out = []
    det = [r for r in rows if r["kind"] == "deterministic"]
    sto = [r for r in rows if r["kind"] == "stochastic"]
    if det:
        out += ["Deterministic dynamics: feature-matching residual (relative L∞) and stop.", "",
                "| # | S | A | H | N | features | maxent --init demos | mce --l2 0 |",
                "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for r in det:
            a, b = r["maxent"], r["mce_l2_0"]
            out.append(f"| {r['seed']} | {r['size']} | {r['actions']} | {r['horizon']} | "
                       f"{r['episodes']} | {r['features']} | {a['residual']:.1e} {a['stop']} "
                       f"({a['iterations']} it.) | {b['residual']:.1e} {b['stop']} "
                       f"({b['iterations']} it.) |")
        both = [r for r in det if r["mce_l2_0"]["residual"] <= 1e-3]
        held = sum(r["maxent"]["residual"] <= 1e-3 for r in both)
        out += ["", f"maxent reaches ≤ 1e-3 on {held} of the {len(both)} where mce --l2 0 does "
                f"({len(det)} MDPs).", ""]
    if sto:
        out += ["Stochastic dynamics: distance to the demonstrator's true occupancy "
                "(relative L∞; demos: the demonstrations' own).", "",
                "| # | S | A | H | b | α | N | features | demos | mce (λ) | mce --l2 0 | ratio |",
                "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        ratios = []
        for r in sto:
            a, b = r["mce"], r["mce_l2_0"]
            q = a["vs_teacher"] / b["vs_teacher"]
            ratios.append(q)
            out.append(f"| {r['seed']} | {r['size']} | {r['actions']} | {r['horizon']} | "
                       f"{r['branching']} | {r['alpha']} | {r['episodes']} | {r['features']} | "
                       f"{r['demos_vs_teacher']:.3f} | {a['vs_teacher']:.4f} ({a['l2']:g}) | "
                       f"{b['vs_teacher']:.4f} | {q:.2f} |")
        ratios = np.array(ratios)
        by_n = {}
        for r, q in zip(sto, ratios):
            by_n.setdefault(r["episodes"], []).append(q)
        out += ["", f"default / exact matching: mean {ratios.mean():.2f}, geometric mean "
                f"{np.exp(np.log(ratios).mean()):.2f}, worst {ratios.max():.2f}; by demonstrations: "
                + ", ".join(f"{n}: {np.mean(v):.2f} ({len(v)})" for n, v in sorted(by_n.items())),
                ""]
    return "\n".join(out)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--irl", default=str(ROOT / "target/release/irl"))
    p.add_argument("--n", type=int, default=20, help="MDPs per dynamics kind")
    p.add_argument("--kinds", nargs="+", default=["deterministic", "stochastic"])
    p.add_argument("--smoke", action="store_true", help="3 small MDPs per kind")
    p.add_argument("--out", type=Path, help="JSON rows (and a .md table beside it)")
    a = p.parse_args()
    n = 3 if a.smoke else a.n
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in a.kinds:
            for i in range(n):
                row = one(a.irl, kind, draw(i, kind, a.smoke), Path(tmp))
                rows.append(row)
                print(json.dumps(row), flush=True)
    md = table(rows)
    print(md)
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(rows, indent=1) + "\n")
        a.out.with_suffix(".md").write_text(md + "\n")


if __name__ == "__main__":
    main()
