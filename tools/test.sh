#!/usr/bin/env bash
# All the checks and tests, as CI runs them (.ci/run): formatting, clippy with warnings as
# errors, rustdoc with warnings as errors, then the test suite in release mode. Stops at the
# first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo fmt --all --check" >&2
cargo fmt --all --check
echo "== cargo clippy --workspace --all-targets -- -D warnings" >&2
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo doc --workspace --no-deps (RUSTDOCFLAGS=-D warnings)" >&2
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
echo "== cargo test --workspace --release" >&2
cargo test --workspace --release
