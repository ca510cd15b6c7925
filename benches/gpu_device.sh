#!/usr/bin/env bash
# Criteria figures on a real GPU (H100/H200 or any Vulkan GPU), in one run of under ~5 minutes:
#   - GB/s of database read for ONE query over a large database (the target is ≥ 70 % of the memory bandwidth:
#     H100 SXM ~3.35 TB/s, H200 ~4.8 TB/s), for the on-device reduction ("best") and with every count read back
#     ("counts");
#   - queries/s for batches of 64;
#   - the upload time, apart.
#
# Usage (from the repository root):
#   benches/gpu_device.sh --prepare   # on a machine with the toolchain and the crates (this dev machine): builds
#                                     # the bench executable into gpu-bench/ (git-ignored through
#                                     # .git/info/exclude) so that it can travel to a machine without cargo
#   benches/gpu_device.sh             # on the GPU machine: runs it (or builds it, if cargo works offline there)
#
# The GPU machine has no network, the repository arrives without target/, and neither ~/.cargo's sources nor
# (usually) a Rust toolchain are there. So the script looks for, in order: $DYNID_BENCH_BIN, gpu-bench/criteria
# (from --prepare, carried with the tree), then `cargo bench --offline --no-run`; when none works it says why and
# exits with status 2.
#
# Environment: DYNID_BENCH_REPS (database sizes, default 702,100000,1000000: 1,000,000 repetitions of 6 × 512
# f32 are 12.3 GB on the device, 12.3 GB on the host), DYNID_BENCH_BACKENDS=cpu,gpu to time the CPU beside it
# (slow at 1,000,000 repetitions), BUDGET_S (default 280: the run is stopped after this many seconds).
set -uo pipefail
cd "$(dirname "$0")/.."

# The bench executable in cargo's JSON messages (the dynid binary is built beside it: skip it).
bench_executable() {
    grep '"kind":\["bench"\]' | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -1
}

if [[ "${1:-}" == "--prepare" ]]; then
    set -e
    out=$(cargo bench --bench criteria --no-run --message-format=json 2>/dev/null | bench_executable)
    [[ -n "$out" && -x "$out" ]] || { echo "gpu_device.sh: cargo bench --no-run gave no executable" >&2; exit 1; }
    mkdir -p gpu-bench
    cp "$out" gpu-bench/criteria
    exclude=$(git rev-parse --git-path info/exclude)
    mkdir -p "$(dirname "$exclude")"
    grep -qx '/gpu-bench/' "$exclude" 2>/dev/null || echo '/gpu-bench/' >>"$exclude"
    echo "gpu_device.sh: gpu-bench/criteria ($(du -h gpu-bench/criteria | cut -f1)) ready; carry gpu-bench with the tree"
    exit 0
fi

start=$(date +%s)
echo "== machine"
uname -m
nproc
(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null) || echo "no nvidia-smi"

# The Vulkan loader: wgpu opens libvulkan.so.1 at run time. Images without it can bring it as .deb files in .gl/
# (see the device notes); the NVIDIA driver's ICD file is named if it sits where these machines keep it.
# (grep without -q reads all of ldconfig's output: with pipefail an early exit would fail the pipeline.)
if ! ldconfig -p 2>/dev/null | grep libvulkan.so.1 >/dev/null; then
    if compgen -G ".gl/*.deb" >/dev/null; then
        for f in .gl/*.deb; do dpkg -x "$f" /; done
        ldconfig
    else
        echo "WARNING: no libvulkan.so.1 (ldconfig -p); bring libvulkan1 as .gl/*.deb, or wgpu finds no adapter"
    fi
fi
icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [[ -z "${VK_DRIVER_FILES:-}" && -f "$icd" ]]; then
    export VK_DRIVER_FILES=$icd
fi

echo "== bench executable"
bin=${DYNID_BENCH_BIN:-}
if [[ -z "$bin" && -x gpu-bench/criteria ]]; then
    bin=gpu-bench/criteria
fi
if [[ -z "$bin" ]]; then
    if ! command -v cargo >/dev/null; then
        echo "FAILED: no prebuilt bench (DYNID_BENCH_BIN, gpu-bench/criteria) and no cargo on this machine."
        echo "  Run 'benches/gpu_device.sh --prepare' where the toolchain is, and carry gpu-bench/."
        exit 2
    fi
    log=$(mktemp)
    if ! cargo build --release --offline --bench criteria >"$log" 2>&1; then
        echo "FAILED: cargo build --release --offline could not build the bench; the end of its output:"
        tail -15 "$log"
        if [[ ! -d "${CARGO_HOME:-$HOME/.cargo}/registry/src" ]]; then
            echo "  (${CARGO_HOME:-$HOME/.cargo}/registry/src does not exist: the crates' sources are not on this"
            echo "   machine, and it has no network. Prepare the executable elsewhere: benches/gpu_device.sh --prepare)"
        fi
        exit 2
    fi
    bin=$(cargo bench --offline --bench criteria --no-run --message-format=json 2>/dev/null | bench_executable)
fi
echo "$bin"

echo "== criteria (GPU group; summary lines: median of 3-7 timed calls, each waiting for the queue)"
budget=${BUDGET_S:-280}
left=$((budget - ($(date +%s) - start)))
log=$(mktemp)
DYNID_BENCH_GPU=1 DYNID_BENCH_ONLY_GPU=1 DYNID_BENCH_SUMMARY_ONLY=1 DYNID_BENCH_BACKENDS=${DYNID_BENCH_BACKENDS:-gpu} \
    DYNID_BENCH_REPS=${DYNID_BENCH_REPS:-702,100000,1000000} \
    timeout "$left" "$bin" --bench 2>&1 | grep --line-buffered -E "SUMMARY|gpu:|criteria_gpu|rror|panick" | tee "$log"
status=${PIPESTATUS[0]}
[[ $status -eq 124 ]] && echo "(stopped after ${left} s: BUDGET_S)"

# Percent of the memory bandwidth for the GB/s lines, by the card's name.
name=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1)
peak=0
case "$name" in
    *H200*) peak=4800 ;;
    *H100*SXM* | *H100\ 80GB\ HBM3*) peak=3350 ;;
    *H100*) peak=2000 ;;
esac
if [[ $peak -gt 0 ]]; then
    echo "== against ${peak} GB/s (${name})"
    sed -n 's/^SUMMARY \(gpu [^:]*\): .*, \([0-9.]*\) GB\/s of database read$/\1 \2/p' "$log" |
        awk -v peak="$peak" '{ gbs = $NF; sub(/ [^ ]*$/, ""); printf "%s: %.0f GB/s = %.1f %% of %d GB/s\n", $0, gbs, 100 * gbs / peak, peak }'
fi
echo "== done in $(($(date +%s) - start)) s"
exit "$status"
