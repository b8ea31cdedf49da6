#!/usr/bin/env bash
# The GPU check for a lent device: scripts/gpu-check.sh OUTDIR
#
# On a machine with an NVIDIA GPU and a Python with a CUDA build of torch (no network needed
# when cmake, ninja, a C++20 compiler, GoogleTest, CLI11 and nlohmann-json are present; with
# apt it installs those that are missing), within ~10 minutes:
#   1. configures build-gpu/ against that torch (GP_TORCH_DIR, CUDA libraries linked) and
#      builds the gazeprompt binary and the gpu-labelled tests;
#   2. runs `ctest -L gpu` with GP_REQUIRE_GPU=1, so a test that finds no CUDA device fails
#      instead of skipping (runtime_gpu_test: CUDA streaming step vs CPU in fp32 and bf16, the
#      CUDA-graph step vs the eager CUDA step, the
#      CUDA bench runs; test_train_gpu when gp_train is built: CUDA training steps decrease the
#      loss);
#   3. runs `gazeprompt bench --json runtime` (CPU fp32 and bf16, CUDA bf16 and fp32 as CUDA graphs,
#      CUDA bf16 eager) and, beside it,
#      bench/runtime_ref.py on CUDA (bf16) when transformers is importable;
# and writes into OUTDIR: summary.json (machine, torch, commit, each step's exit status and
# seconds), ctest.xml (JUnit), ctest.log, bench_runtime.jsonl, runtime_ref.jsonl, build.log.
# Exit status: 0 when every step that ran passed, 1 otherwise (summary.json says which).
# Environment: GP_PYTHON (default python3), GP_JOBS (default nproc), GP_GPU_BUILD_DIR (default
# build-gpu), GP_GPU_CHECK_ALLOW_CPU=1 (carry on without CUDA: tries the other steps).
set -uo pipefail
if [ $# -ne 1 ]; then
  echo "usage: scripts/gpu-check.sh OUTDIR" >&2
  exit 2
fi
root=$(cd "$(dirname "$0")/.." && pwd)
out=$(mkdir -p "$1" && cd "$1" && pwd)
build=${GP_GPU_BUILD_DIR:-$root/build-gpu}
py=${GP_PYTHON:-python3}
jobs=${GP_JOBS:-$(nproc)}
t_start=$(date +%s)
steps_json=""
status=0

# record NAME RC SECONDS [NOTE]: one entry of summary.json's "steps".
record() {
  local note=${4:-}
  note=${note//\\/\\\\}
  note=${note//\"/\\\"}
  [ -n "$steps_json" ] && steps_json+=","
  steps_json+="{\"step\":\"$1\",\"rc\":$2,\"seconds\":$3,\"note\":\"$note\"}"
  [ "$2" -eq 0 ] || status=1
}

# step NAME TIMEOUT_S LOG CMD...: runs CMD with a time limit, output to LOG, and records it.
step() {
  local name=$1 limit=$2 log=$3
  shift 3
  local t0 rc
  t0=$(date +%s)
  timeout "$limit" "$@" >"$log" 2>&1
  rc=$?
  record "$name" "$rc" "$(($(date +%s) - t0))" "$([ "$rc" -eq 124 ] && echo "timed out after ${limit} s")"
  return "$rc"
}

write_summary() {
  local gpu torch_info commit
  gpu=$(nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null | head -n 1)
  torch_info=$("$py" -c 'import torch; print(torch.__version__, torch.version.cuda, torch.cuda.is_available())' 2>/dev/null)
  commit=$(git -C "$root" rev-parse --short=12 HEAD 2>/dev/null || echo unknown)
  if [ -n "$(git -C "$root" status --porcelain 2>/dev/null)" ]; then commit="$commit-dirty"; fi
  cat >"$out/summary.json" <<EOF
{"check":"gpu-check","commit":"$commit","gpu":"${gpu//\"/}","torch":"${torch_info//\"/}","cores":$(nproc),
 "seconds":$(($(date +%s) - t_start)),"passed":$([ "$status" -eq 0 ] && echo true || echo false),
 "steps":[$steps_json]}
EOF
}
trap write_summary EXIT

# 0. Prerequisites: a CUDA torch; build tools (apt when missing and reachable).
torch_dir=$("$py" -c 'import os, torch; print(os.path.dirname(torch.__file__))' 2>/dev/null)
if [ -z "$torch_dir" ]; then
  record prerequisites 1 0 "no torch importable by $py"
  exit 1
fi
if ! "$py" -c 'import torch, sys; sys.exit(0 if torch.cuda.is_available() else 1)'; then
  record prerequisites 1 0 "torch.cuda.is_available() is false"
  # GP_GPU_CHECK_ALLOW_CPU=1 goes on regardless (to try the script's other steps on a CPU
  # machine; the gpu tests then fail, as they must without a device).
  [ "${GP_GPU_CHECK_ALLOW_CPU:-0}" = 1 ] || exit 1
fi
need=()
command -v cmake >/dev/null || need+=(cmake)
command -v ninja >/dev/null || need+=(ninja-build)
command -v g++ >/dev/null || need+=(g++)
command -v pkg-config >/dev/null || need+=(pkg-config)
[ -e /usr/include/nlohmann/json.hpp ] || need+=(nlohmann-json3-dev)
[ -e /usr/include/CLI/CLI.hpp ] || need+=(libcli11-dev)
[ -e /usr/include/gtest/gtest.h ] || need+=(libgtest-dev)
if ((${#need[@]})); then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  step apt 240 "$out/apt.log" bash -c "$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends ${need[*]}" ||
    { record prerequisites 1 0 "missing and not installable: ${need[*]}"; exit 1; }
fi

# 1. Configure and build (the modules whose dependencies this machine has; CUDA via torch).
step configure 120 "$out/configure.log" env GP_TORCH_DIR="$torch_dir" cmake -S "$root" -B "$build" -G Ninja \
  -DCMAKE_BUILD_TYPE=Release -DGP_BUILD_TESTS=ON || exit 1
grep -q "GP_TORCH_HAS_CUDA=1" "$build/build.ninja" ||
  record cuda-link 1 0 "the torch at $torch_dir has no libtorch_cuda: not a CUDA build"
targets=(gazeprompt runtime_gpu_test)
ninja -C "$build" -t targets all 2>/dev/null | grep -q '^test_train:' && targets+=(test_train)
step build 420 "$out/build.log" cmake --build "$build" -j "$jobs" --target "${targets[@]}" || exit 1

# 2. The gpu label (a skip is a failure here).
step ctest-gpu 300 "$out/ctest.log" env GP_REQUIRE_GPU=1 ctest --test-dir "$build" -L gpu --no-tests=error \
  --output-on-failure --output-junit "$out/ctest.xml"

# 3. Benchmarks: ours (CUDA bf16 among them) and the PyTorch reference on CUDA.
step bench-runtime 240 "$out/bench_runtime.jsonl" "$build/bin/gazeprompt" bench --json runtime
if "$py" -c 'import transformers' 2>/dev/null; then
  step runtime-ref-cuda 240 "$out/runtime_ref.jsonl" "$py" "$root/bench/runtime_ref.py" 0 cuda
else
  record runtime-ref-cuda 1 0 "transformers is not importable by $py: bench/runtime_ref.py not run"
fi
exit "$status"
