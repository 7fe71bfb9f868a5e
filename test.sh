#!/usr/bin/env bash
# The whole test suite, from nothing: builds the workspace, runs the Rust tests (nextest if present,
# else cargo test) and the doctests, checks formatting and lints, then sets up a Python venv and runs the
# cross-language tests against the freshly built binary.
set -euo pipefail
cd "$(dirname "$0")"

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== build (release)"
cargo build --release --workspace --all-targets --locked

echo "== clippy"
cargo clippy --release --workspace --all-targets --locked -- -D warnings
echo "== the Python extension crate (its own workspace: python/)"
(cd python && cargo fmt -- --check && cargo clippy --release --locked -- -D warnings)

echo "== Rust tests"
if cargo nextest --version >/dev/null 2>&1; then
  cargo nextest run --release --workspace --locked --no-fail-fast
else
  cargo test --release --workspace --locked --no-fail-fast
fi
cargo test --release --workspace --locked --doc

echo "== Python tests"
VENV=.venv
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check ./clients/python
echo "== the in-process package (PyO3, built by maturin from python/)"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "./python[studies,control]"

echo "== buf lint (proto, STANDARD)"
"$VENV/bin/buf" lint

echo "== pytest (CLI numbers, independent solvers, the gRPC service, the container)"
HAWKMOTH_BIN="$PWD/target/release/hawkmoth" "$VENV/bin/python" -m pytest -q tests/python
