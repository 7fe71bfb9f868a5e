#!/usr/bin/env bash
# Bounded load benchmark of the gRPC service on loopback (see grpc/examples/load.rs).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p hawkmoth-grpc --examples --bins
log=$(mktemp)
target/release/hawkmoth-server serve --addr 127.0.0.1:0 >"$log" 2>&1 &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null; rm -f "$log"' EXIT
for _ in $(seq 50); do grep -q "serving on" "$log" && break; sleep 0.1; done
addr=$(grep -o '127\.0\.0\.1:[0-9]*' "$log" | head -1)
target/release/examples/load "$addr"
