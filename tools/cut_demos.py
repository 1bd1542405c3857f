#!/usr/bin/env python3
"""Demonstrations cut short, as imitation's files often are: every trajectory of an npz in
imitation's layout (tools/make_sb3_demos.py's docstring) cut to its first --steps actions, with
`terminal` set at every end — what imitation's rollout code writes for an episode stopped by
its own step budget, so the flag no longer tells a cut from a fall. A trajectory that fell
before the cut keeps its fall; `terminated` / `truncated` (irl's extension) are dropped, as
imitation's files have none. numpy only.

    python tools/cut_demos.py IN.npz OUT.npz --steps 200
"""
import argparse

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
    a = p.parse_args()
    with np.load(a.inp) as d:
        out = cut({k: d[k] for k in d.files if k != "infos"}, a.steps)
    with open(a.out, "wb") as f:
        np.savez_compressed(f, **out)
    n = len(out["indices"]) + 1
    print(f"{a.out}: {n} trajectories cut to at most {a.steps} steps ({len(out['acts'])} actions)")


if __name__ == "__main__":
    main()
