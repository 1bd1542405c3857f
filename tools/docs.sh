#!/usr/bin/env bash
# The documentation site, into target/site/ (index.html at its root): MkDocs in strict mode
# (a warning, a broken link or anchor, or a page outside the nav fails), after checking that
# the generated benchmark tables match what tools/docs_tables.py writes from bench/results;
# the Rust API's rustdoc is copied in at target/site/api/ and the man pages written to
# target/site/man/. (The command-line and Python references' own tests are in cargo test and
# pytest.) A venv for MkDocs in target/docs-venv,
# from PyPI. PYTHON picks the interpreter for the venv (default python3).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/docs-venv
[ -x "$venv/bin/python" ] || "${PYTHON:-python3}" -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check \
    "mkdocs==1.6.1" "mkdocs-material==9.6.23" "numpy>=1.24"
echo "== generated tables are current (tools/docs_tables.py --check)" >&2
"$venv/bin/python" tools/docs_tables.py --check
echo "== mkdocs build --strict -> target/site" >&2
"$venv/bin/mkdocs" build --strict --quiet
echo "== rustdoc -> target/site/api" >&2
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
rm -rf target/site/api
cp -r target/doc target/site/api
# The rustdoc links of reference/rust.md are raw HTML, which MkDocs does not check: here.
for l in $(grep -o 'href="\.\./\.\./api/[^"]*"' target/site/reference/rust/index.html | sed 's/^href="//; s/"$//'); do
    [ -f "target/site/reference/rust/$l" ] || { echo "docs/reference/rust.md: $l: no such rustdoc page" >&2; exit 1; }
done
echo "== man pages (clap_mangen) -> target/site/man" >&2
IRL_MAN_DIR="$PWD/target/site/man" cargo test --profile ci -p irl-cli --test cli_reference man_pages_render --quiet
echo "target/site/index.html" >&2
