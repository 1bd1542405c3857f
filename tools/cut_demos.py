#!/usr/bin/env python3
"""Demonstrations cut short, as imitation's files often are: every trajectory of an npz in
imitation's layout (tools/make_sb3_demos.py's docstring) cut to its first --steps actions, with
`terminal` set at every end — what imitation's rollout code writes for an episode stopped by
its own step budget, so the flag no longer tells a cut from a fall. A trajectory that fell
before the cut keeps its fall; `terminated` / `truncated` (irl's extension) are dropped, as
imitation's files have none. numpy only.

    python tools/cut_demos.py IN.npz OUT.npz --steps 200 [--summary DIR/summary.json]

With --summary, the cut file gets an entry in that summary.json (as tools/make_sb3_demos.py
writes them) copied from IN's: the same task, demonstrator and returns — the demonstrator's
whole episodes, which scale a learner's return — with the cut file's name, bytes and episode
lengths, `cut_from` and `cut_steps`, and `n_terminated` / `n_truncated` as the task's own
termination test would tell them (the falls kept before the cut; the rest is cut).
"""
import argparse
import json
import os

import numpy as np


def cut(data, steps):
    lengths = np.diff(np.concatenate([[0], data["indices"], [len(data["acts"])]])).astype(int)
    obs, acts, rews, new_len = [], [], [], []
    o0 = a0 = 0
    for t in lengths:
        k = min(t, steps)
        obs.append(data["obs"][o0:o0 + k + 1])
        acts.append(data["acts"][a0:a0 + k])
        if "rews" in data:
            rews.append(data["rews"][a0:a0 + k])
        new_len.append(k)
        o0 += t + 1
        a0 += t
    out = dict(
        obs=np.concatenate(obs),
        acts=np.concatenate(acts),
        indices=np.cumsum(new_len[:-1]).astype(np.int64),
        terminal=np.ones(len(lengths), dtype=bool),
        infos=np.zeros(sum(new_len), dtype=np.int64),
    )
    if rews:
        out["rews"] = np.concatenate(rews)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("inp")
    p.add_argument("out")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--summary", help="summary.json holding IN's entry; OUT's is added to it")
    a = p.parse_args()
    with np.load(a.inp) as d:
        out = cut({k: d[k] for k in d.files if k != "infos"}, a.steps)
    tmp = a.out + ".tmp"
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **out)
    os.replace(tmp, a.out)
    n = len(out["indices"]) + 1
    print(f"{a.out}: {n} trajectories cut to at most {a.steps} steps ({len(out['acts'])} actions)")
    if a.summary:
        add_entry(a.summary, a.inp, a.out, out, a.steps)


def stem(path):
    return os.path.basename(path)[:-len(".npz")] if path.endswith(".npz") else os.path.basename(path)


def add_entry(summary_path, inp, out_path, out, steps):
    """OUT's entry in summary.json, from IN's (see the module docs)."""
    with open(summary_path) as f:
        summary = json.load(f)
    src = stem(inp)
    if src not in summary:
        raise SystemExit(f"{summary_path}: no entry {src!r} for {inp}")
    entry = dict(summary[src])
    lengths = np.diff(np.concatenate([[0], out["indices"], [len(out["acts"])]])).astype(int)
    # A trajectory no longer than the cut is kept whole, with its own ending: a fall where the
    # source's episode ended before the task's time limit (the source's longest episode).
    old = summary[src]["episode_lengths"]
    n_term = sum(1 for t in old if t <= steps and t < max(old))
    entry.update(file=os.path.basename(out_path), bytes=os.path.getsize(out_path),
                 episode_lengths=[int(t) for t in lengths], cut_from=os.path.basename(inp),
                 cut_steps=steps, n_terminated=n_term, n_truncated=len(lengths) - n_term)
    summary[stem(out_path)] = entry
    tmp = summary_path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(summary, f, indent=1)
        f.write("\n")
    os.replace(tmp, summary_path)


if __name__ == "__main__":
    main()
