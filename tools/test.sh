#!/usr/bin/env bash
# All the checks and tests, as CI runs them (.ci/run): formatting, clippy with warnings as
# errors, rustdoc with warnings as errors, the Rust test suite optimised (the ci profile:
# release without LTO; default features), then a venv (target/py-venv, from PyPI) for the
# rest: the MuJoCo tasks (the `mujoco` feature, linked against the venv's mujoco wheel)
# against Gymnasium, the Python package (`pip install .`, pytest), every bench script's
# --smoke, and the documentation: the site (tools/docs.sh, strict) and every code block of
# the README and the site (tools/docs_test.py). Stops at the first failure. PYTHON picks the
# interpreter for the venvs (default python3).
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo fmt --all --check" >&2
cargo fmt --all --check
echo "== cargo clippy --workspace --all-targets -- -D warnings" >&2
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo doc --workspace --no-deps (RUSTDOCFLAGS=-D warnings)" >&2
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
echo "== cargo test --workspace --profile ci" >&2
# (irl-py is the Python extension: pytest tests it below. The ci profile is release without
# LTO: the same optimisation level, a faster build.)
cargo test --workspace --profile ci --exclude irl-py
echo "== Python venv (target/py-venv, from PyPI)" >&2
venv=target/py-venv
[ -x "$venv/bin/python" ] || "${PYTHON:-python3}" -m venv "$venv"
export PATH="$PWD/$venv/bin:$PATH" # (maturin's build hook calls the maturin binary)
"$venv/bin/pip" install --quiet --disable-pip-version-check "maturin>=1.9,<2" numpy scipy \
    "gymnasium[mujoco]==1.4.0" "mujoco==3.17.0" pytest "ray[tune]" safetensors
echo "== MuJoCo tasks (--features mujoco): clippy, steps against Gymnasium (fixtures, fresh cases)" >&2
export IRL_MUJOCO_PYTHON="$PWD/$venv/bin/python"
cargo clippy -p irl-gym --features mujoco --all-targets -- -D warnings
cargo test --profile ci -p irl-gym --features mujoco
echo "== Python: pip install ., pytest python/tests" >&2
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation .
IRL_BIN=target/ci/irl "$venv/bin/python" -m pytest -q python/tests
echo "== bench scripts, --smoke (tools/bench_smoke.sh)" >&2
IRL_BIN=target/ci/irl PYTHON="$venv/bin/python" bash tools/bench_smoke.sh
echo "== documentation: the site (tools/docs.sh), then every code block (tools/docs_test.py)" >&2
bash tools/docs.sh
"$venv/bin/python" tools/test_docs_test.py
# The docs' MuJoCo blocks need irl with the feature: built last (the builds before are
# without it) and copied aside.
cargo build --profile ci -p irl-cli --features mujoco
cp target/ci/irl target/ci/irl-mujoco
"$venv/bin/python" tools/docs_test.py --irl target/ci/irl-mujoco --python "$venv/bin/python" --jobs 2 --require-mujoco
