#!/usr/bin/env bash
# The benchmark suite and the GPU parity tests on a machine with a real GPU, in under five
# minutes. Writes to ${OUT:-bench-out}: bench.json (frictionmap bench --suite --json, GPU only),
# bench.log, parity.log (the GPU-against-CPU parity tests with FRICTIONMAP_REQUIRE_GPU set, so
# a missing adapter fails instead of skipping) and gpu.txt (what the driver says the card is).
#
# Uses target/release/frictionmap and the gpu test binary where they exist (built beforehand
# with `cargo build --release && cargo test --release --no-run`, for a machine that cannot
# reach a registry), else builds them.
set -euo pipefail
out=${OUT:-bench-out}
mkdir -p "$out"
if [ ! -x target/release/frictionmap ] || ! ls target/release/deps/gpu-* >/dev/null 2>&1; then
    cargo build --release
    cargo test --release --no-run
fi
bin=target/release/frictionmap
test_bin=$(ls -t target/release/deps/gpu-* | grep -v '\.d$' | head -n 1)

{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>/dev/null || true; } > "$out/gpu.txt"

# Largest first would fail fast on memory; smallest first gives figures even if time runs out.
timeout 200 "$bin" bench --suite --backends gpu --json > "$out/bench.json" 2> "$out/bench.log" \
    || echo "bench ended with status $?" >> "$out/bench.log"

FRICTIONMAP_REQUIRE_GPU=1 timeout 80 "$test_bin" gpu_agrees --test-threads 1 --nocapture \
    > "$out/parity.log" 2>&1 || echo "parity tests ended with status $?" >> "$out/parity.log"

tail -n 3 "$out/parity.log"
cat "$out/bench.json"
