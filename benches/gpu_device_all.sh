#!/usr/bin/env bash
# One prepared GPU run for the day a device is lent (15 minutes per session in all, the machine bare, no network):
# the adapter, the CPU–GPU equality tests (criteria kernel, row reduction, IK kernel), the criteria benchmark over
# large databases, the elastic criterion (LCSS) on the GPU against its CPU twin and the batch IK on the GPU against
# the CPU — in under 8 minutes (BUDGET_S, default 450), every figure into $OUT/figures.txt.
#
# Here (toolchain, crates):   bash benches/gpu_device_all.sh --prepare
#   builds the release executables (dynid, the criteria and ik benches, the GPU test binaries), strips and gzips
#   them into gpu-bench/ (git-ignored through .git/info/exclude; about 20 MB), to be carried to the device.
# On the device (device tool):  run(command="bash benches/gpu_device_all.sh", carry=["gpu-bench", ".gl"])
#   ($OUT is the device tool's output folder; without it, gpu-out/). The Vulkan loader comes from .gl/*.deb when
#   the image lacks it (see the device notes).
# Tested end to end here on llvmpipe with the same command line and DYNID_DEVICE_QUICK=1 (small sizes):
#   DYNID_DEVICE_QUICK=1 bash benches/gpu_device_all.sh
set -uo pipefail
cd "$(dirname "$0")/.."

executables() { # cargo's JSON messages → "name path" of each executable of the given kind
    sed -n 's/.*"target":{[^}]*"kind":\["'"$1"'"\][^}]*"name":"\([^"]*\)".*"executable":"\([^"]*\)".*/\1 \2/p'
}

if [[ "${1:-}" == "--prepare" ]]; then
    set -e
    # A fresh folder: left-overs of an earlier --prepare would be gzipped again (x.gz.gz) or carried stale.
    rm -rf gpu-bench
    mkdir -p gpu-bench
    cargo build --release --bin dynid
    cp target/release/dynid gpu-bench/dynid
    cargo bench --bench criteria --bench ik --no-run --message-format=json 2>/dev/null | executables bench |
        while read -r name path; do cp "$path" "gpu-bench/bench_$name"; done
    cargo test --release --no-run --test compute --test criteria --test imu_ik_gpu --message-format=json 2>/dev/null |
        executables test | while read -r name path; do cp "$path" "gpu-bench/test_$name"; done
    for f in dynid bench_criteria bench_ik test_compute test_criteria test_imu_ik_gpu; do
        [[ -f gpu-bench/$f ]] || { echo "gpu_device_all.sh --prepare: gpu-bench/$f was not built" >&2; exit 1; }
    done
    strip gpu-bench/* 2>/dev/null || true
    # Compressed for the trip (about 20 MB instead of 47; the tree travels within 64 MiB).
    gzip -9 -f gpu-bench/dynid gpu-bench/bench_* gpu-bench/test_*
    exclude=$(git rev-parse --git-path info/exclude)
    mkdir -p "$(dirname "$exclude")"
    grep -qx '/gpu-bench/' "$exclude" 2>/dev/null || echo '/gpu-bench/' >>"$exclude"
    ls -la gpu-bench
    echo "gpu_device_all.sh: gpu-bench/ ready ($(du -sh gpu-bench | cut -f1)); carry it with the tree"
    exit 0
fi

start=$(date +%s)
out=${OUT:-gpu-out}
mkdir -p "$out"
figures="$out/figures.txt"
: >"$figures"
say() { echo "$@" | tee -a "$figures"; }
budget=${BUDGET_S:-450}
left() { echo $((budget - ($(date +%s) - start))); }
quick=${DYNID_DEVICE_QUICK:-0}

bin=${TMPDIR:-/tmp}/dynid-gpu-bench
mkdir -p "$bin"
for f in dynid bench_criteria bench_ik test_compute test_criteria test_imu_ik_gpu; do
    if [[ ! -f "gpu-bench/$f.gz" ]]; then
        say "FAILED: gpu-bench/$f.gz missing: run 'bash benches/gpu_device_all.sh --prepare' where the toolchain is, carry gpu-bench/"
        exit 2
    fi
    gunzip -c "gpu-bench/$f.gz" >"$bin/$f" && chmod +x "$bin/$f"
done

say "== machine: $(uname -m), $(nproc) cores, $(date -u +%FT%TZ)"
say "$( (nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null) || echo 'no nvidia-smi')"
if ! ldconfig -p 2>/dev/null | grep libvulkan.so.1 >/dev/null; then
    if compgen -G ".gl/*.deb" >/dev/null; then
        for f in .gl/*.deb; do dpkg -x "$f" /; done
        ldconfig
    else
        say "WARNING: no libvulkan.so.1; bring libvulkan1 as .gl/*.deb, or wgpu finds no adapter"
    fi
fi
icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
[[ -z "${VK_DRIVER_FILES:-}" && -f "$icd" ]] && export VK_DRIVER_FILES=$icd
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime-$(id -u)}"
mkdir -p -m 700 "$XDG_RUNTIME_DIR"

say "== adapter and the GPU test kernel against the CPU"
timeout "$(left)" "$bin/dynid" backend --backend gpu --check 2>&1 | tee -a "$figures"
status=${PIPESTATUS[0]}

say "== CPU–GPU equality (DYNID_REQUIRE_GPU=1: a missing adapter fails)"
for t in compute criteria imu_ik_gpu; do
    DYNID_REQUIRE_GPU=1 timeout "$(left)" "$bin/test_$t" --test-threads=1 2>&1 |
        grep -E "test result|FAILED|panicked|max \|Δq\|" | sed "s/^/$t: /" | tee -a "$figures"
    [[ ${PIPESTATUS[0]} -ne 0 ]] && status=1
done

if [[ $quick == 1 ]]; then reps=702,5000; ik_batches=(50); elastic_time=1; elastic='elastic_(pair|counts_52)'; else
    reps=${DYNID_BENCH_REPS:-702,100000,1000000}; ik_batches=(1000 10000); elastic_time=3; elastic=elastic; fi

say "== criteria, GPU (median of timed calls; database sizes $reps)"
DYNID_BENCH_GPU=1 DYNID_BENCH_ONLY_GPU=1 DYNID_BENCH_SUMMARY_ONLY=1 DYNID_BENCH_BACKENDS=gpu DYNID_BENCH_REPS=$reps \
    timeout "$(left)" "$bin/bench_criteria" --bench 2>&1 | grep -E "SUMMARY|rror|panick" | tee -a "$figures"

say "== elastic criterion (LCSS): one pair of 512 samples (CPU), then batches on the CPU and on the GPU (gpu_band_*)"
DYNID_BENCH_ELASTIC_GPU=1 timeout "$(left)" "$bin/bench_criteria" --bench "$elastic" --warm-up-time 1 --measurement-time "$elastic_time" 2>&1 |
    grep -E "^elastic|time:" | tee -a "$figures"

for b in "${ik_batches[@]}"; do
    say "== batch IK, 6-DOF arm, default mode, $b × 1,000 steps: GPU kernel against the CPU batch"
    DYNID_BENCH_GPU=1 DYNID_IK_BENCH_GPU_BATCH="$b" DYNID_IK_BENCH_BATCH=1 timeout "$(left)" \
        "$bin/bench_ik" --bench ik_arm6_gpu --warm-up-time 1 --measurement-time 3 2>&1 |
        grep -E "^GPU:|^ik_arm6|time:|thrpt:" | tee -a "$figures"
done
say "== done in $(($(date +%s) - start)) s (budget $budget s), status $status"
exit "$status"
