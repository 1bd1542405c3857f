#!/usr/bin/env bash
# All the checks and tests, as CI runs them (.ci/run): formatting, clippy with warnings as
# errors, rustdoc with warnings as errors, the Rust test suite in release mode, then the
# Python package: a venv (target/py-venv, from PyPI), `pip install .`, pytest. Stops at the
# first failure. PYTHON picks the interpreter for the venv (default python3).
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo fmt --all --check" >&2
cargo fmt --all --check
echo "== cargo clippy --workspace --all-targets -- -D warnings" >&2
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo doc --workspace --no-deps (RUSTDOCFLAGS=-D warnings)" >&2
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
echo "== cargo test --workspace --release" >&2
# (irl-py is the Python extension: pytest tests it below.)
cargo test --workspace --release --exclude irl-py
echo "== Python: pip install . into target/py-venv, pytest python/tests" >&2
venv=target/py-venv
[ -x "$venv/bin/python" ] || "${PYTHON:-python3}" -m venv "$venv"
export PATH="$PWD/$venv/bin:$PATH" # (maturin's build hook calls the maturin binary)
"$venv/bin/pip" install --quiet --disable-pip-version-check "maturin>=1.9,<2" numpy scipy "gymnasium==1.4.0" pytest "ray[tune]"
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation .
IRL_BIN=target/release/irl "$venv/bin/python" -m pytest -q python/tests
