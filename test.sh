#!/usr/bin/env bash
# The whole test suite, from nothing: builds the workspace, runs the Rust tests (nextest if present,
# else cargo test) and the doctests, checks formatting and lints, then sets up a Python venv and runs the
# cross-language tests against the freshly built binary.
#
#   ./test.sh           everything (what CI runs)
#   ./test.sh --quick   the same set-up, the Rust tests and the fast Python tests: no lints, no container,
#                       no load tests, no Dask cluster, no validity maps (a few minutes after the first build)
set -euo pipefail
cd "$(dirname "$0")"
QUICK=0
case "${1:-}" in
  --quick) QUICK=1 ;;
  "") ;;
  *) echo "usage: ./test.sh [--quick]" >&2; exit 2 ;;
esac

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== build (release)"
cargo build --release --workspace --all-targets --locked

if [ "$QUICK" = 0 ]; then
  echo "== clippy"
  cargo clippy --release --workspace --all-targets --locked -- -D warnings
  echo "== the Python extension crate (its own workspace: python/)"
  (cd python && cargo fmt -- --check && cargo clippy --release --locked -- -D warnings)
  echo "== rustdoc (no broken or private links)"
  RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
fi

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
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "./python[studies,control,plot]"

echo "== buf lint (proto, STANDARD)"
"$VENV/bin/buf" lint

echo "== pytest (CLI numbers, independent solvers, the gRPC service, the container)"
SLOW=()
if [ "$QUICK" = 1 ]; then
  SLOW=(--ignore=tests/python/test_container.py --ignore=tests/python/test_service_load.py
        --ignore=tests/python/test_validity_map.py --ignore=tests/python/test_libcosim.py
        --deselect=tests/python/test_native.py::test_a_monte_carlo_on_a_distributed_cluster_gives_exactly_the_serial_rows
        --deselect=tests/python/test_native.py::test_killing_a_worker_mid_study_still_gives_every_row
        --deselect=tests/python/test_native.py::test_the_turbulence_monte_carlo_on_the_cluster
        --deselect=tests/python/test_native.py::test_a_sweep_on_the_cluster_gives_the_grid_in_order)
fi
HAWKMOTH_BIN="$PWD/target/release/hawkmoth" "$VENV/bin/python" -m pytest -q tests/python "${SLOW[@]}"
