"""Benchmark worlds, as `irl env`: the same settings (the flags as keyword arguments),
defaults and seed give the same MDP as the command line, byte for byte.
"""

from __future__ import annotations

from typing import Any

from . import _irl
from ._irl import Mdp

__all__ = ["gridworld", "objectworld", "random"]


def _argv(world: str, settings: dict) -> list:
    argv = [world]
    for k, v in settings.items():
        if v is None:
            continue
        if isinstance(v, bool):
            raise ValueError(f"{world} setting `{k}` = {v}: expected a number or a name")
        argv += ["--" + k.replace("_", "-"), str(v)]
    return argv


def gridworld(**settings: Any) -> Mdp:
    """An N×N gridworld with slippery compass moves (`irl env gridworld`).

    Settings: size (8), actions (4 or 5), slip (0), reward ("goal", "corners", "random"),
    features ("onehot", "coords", "random"), n_features, feature_dist ("gaussian",
    "uniform"), seed, init ("uniform", "start", "random"), horizon, discount.
    """
    return _irl.world(_argv("gridworld", settings))


def objectworld(**settings: Any) -> Mdp:
    """Objectworld of Levine, Popović & Koltun 2011 (`irl env objectworld`).

    Settings: size (32), colours (2), placement_prob (0.05), determinism (0.7), features
    ("discrete", "continuous"), seed, init, horizon, discount.
    """
    return _irl.world(_argv("objectworld", settings))


def random(**settings: Any) -> Mdp:
    """A random ("Garnet") MDP with b successors per (s, a) (`irl env random`).

    Settings: size (100 states), actions (4), branching (5), alpha (1), features ("random",
    "onehot"), n_features (8), feature_dist, reward ("linear", "state"), seed, init,
    horizon, discount.
    """
    return _irl.world(_argv("random", settings))
