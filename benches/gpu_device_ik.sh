#!/usr/bin/env bash
# IK on a real GPU (H100/H200): one prepared run that prints the figures for docs/imu.md "IK on the GPU".
# No network on the device machine: everything builds --offline from the vendored registry cache.
# Usage (repository root):  bash benches/gpu_device_ik.sh [BATCH ...]   (default batches: 1000 10000)
# Prints: the adapter and its SHADER_F64 support, the CPU-vs-GPU test results (tolerances), and for each batch
# the 2-core CPU batch (taskset -c 0,1, as the development machine) against the GPU kernel (arm6, 1,000 steps,
# default mode), kernel alone and end to end.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
batches=("$@")
[ ${#batches[@]} -eq 0 ] && batches=(1000 10000)

echo "== machine"; nproc; (nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>/dev/null || true)
echo "== build (release, offline)"
cargo build --release --offline --benches --tests 2>&1 | tail -3
echo "== adapter"
cargo run --release --offline --quiet -- backend --check 2>&1 | head -20 || true
echo "== CPU vs GPU (tests/imu_ik_gpu.rs, DYNID_REQUIRE_GPU=1)"
DYNID_REQUIRE_GPU=1 cargo test --release --offline --test imu_ik_gpu -- --nocapture --test-threads=1 2>&1 \
    | grep -E "max \|Δq\||test result|FAILED|panicked|via" || true
for b in "${batches[@]}"; do
    echo "== batch $b x 1000 steps (CPU on 2 cores: taskset -c 0,1)"
    # Only the GPU group's printed comparison and its criterion line (the CPU group is filtered out).
    DYNID_BENCH_GPU=1 DYNID_IK_BENCH_GPU_BATCH="$b" DYNID_IK_BENCH_BATCH=1 timeout 280 \
        taskset -c 0,1 cargo bench --offline --bench ik -- ik_arm6_gpu 2>&1 \
        | grep -E "^GPU:|ik_arm6 batch|ik_arm6_gpu|time:|thrpt:" || echo "(batch $b did not finish in 280 s)"
done
