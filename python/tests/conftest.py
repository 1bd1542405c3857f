"""Shared fixtures: the repository's paths and the command-line binary (`IRL_BIN`, default
target/release/irl), so the package is checked against the CLI's own files."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "crates" / "irl" / "tests" / "fixtures"
DATA = ROOT / "crates" / "irl" / "tests" / "data"


@pytest.fixture(scope="session")
def irl_bin():
    path = pathlib.Path(os.environ.get("IRL_BIN", ROOT / "target" / "release" / "irl"))
    if not path.exists():
        pytest.fail(f"{path}: the irl binary is needed (cargo build --release, or set IRL_BIN)")
    return path


@pytest.fixture
def cli(irl_bin):
    def run(*args):
        out = subprocess.run([str(irl_bin), "--quiet", *map(str, args)], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return out.stdout

    return run
