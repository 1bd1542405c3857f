#!/bin/bash
# The long run of the readers' property tests: every file reader (MDP / demonstration /
# reward npz and npy, policy and learned-reward safetensors; checkpoints through a resumed
# run; TOML settings through the CLI)
# on mutated real files, with no
# panic, no abort and no allocation beyond 1032× the file's size plus 1 MiB.
#   bash bench/fuzz_readers.sh [CASES]      (default 100000 per reader family)
#   bash bench/fuzz_readers.sh --smoke      the same tests, 100 cases, built with the `ci`
#                                           profile (the test suite's build: nothing new to compile)
set -euo pipefail
cd "$(dirname "$0")/.."
profile=(--release)
if [ "${1:-}" = --smoke ]; then profile=(--profile ci); set -- 100; fi
cases=${1:-100000}
export PROPTEST_CASES=$cases
echo "== npz / npy readers, $cases cases" >&2
cargo test "${profile[@]}" -p irl --test fuzz_readers mutated
echo "== safetensors readers, $cases cases" >&2
cargo test "${profile[@]}" -p irl-deep --test fuzz_files mutated
echo "== checkpoints resumed (--resume), $((cases / 10)) cases per kind (a PPO run each)" >&2
PROPTEST_CASES=$((cases / 10)) cargo test "${profile[@]}" -p irl-deep --test fuzz_checkpoint
echo "== TOML settings (--config), $((cases / 10)) cases (one process each)" >&2
PROPTEST_CASES=$((cases / 10)) cargo test "${profile[@]}" -p irl-cli --test fuzz_config
