"""The Ray Tune example: `--smoke` runs its grid and writes the results table."""

import json
import subprocess
import sys

import pytest

from conftest import ROOT


def test_ray_tune_smoke_sweep(tmp_path):
    pytest.importorskip("ray.tune")
    out = tmp_path / "sweep.json"
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "ray_tune_sweep.py"), "--smoke", "--cpus", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    rows = json.loads(out.read_text())
    assert len(rows) >= 4
    assert {r["algo"] for r in rows} == {"mce", "maxent"}
    for r in rows:
        assert r["evd"] >= -1e-9 and r["seconds"] >= 0 and r["stop"]
