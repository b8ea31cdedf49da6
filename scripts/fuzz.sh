#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang in build-fuzz/ (every library instrumented:
# -fsanitize=fuzzer-no-link,address,undefined) and runs each for SECONDS (default 600) from a
# copy of its committed seed corpus, one after another. Prints one line per target: seconds it
# ran (libFuzzer stops at the first crash), executions, crash inputs, where they went.
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]   (targets: fuzz/CMakeLists.txt; default all)
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-600}
shift || true
build=${GP_FUZZ_BUILD_DIR:-$root/build-fuzz}
setup_out=$(bash "$root/scripts/setup.sh")
venv=$(sed -n 's/^GAZEPROMPT_VENV=//p' <<<"$setup_out" | tail -n 1)
export CCACHE_DIR=${CCACHE_DIR:-${GAZEPROMPT_CACHE:-/var/cache/gazeprompt}/ccache}
command -v clang++ >/dev/null || { echo "fuzz.sh: needs clang (apt-get install clang)" >&2; exit 2; }
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -Wno-unknown-warning-option"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DGP_FUZZ=ON -DGP_BUILD_TESTS=OFF \
  -DGP_VENV="$venv" -DCMAKE_CXX_FLAGS="$flags" >/dev/null || exit 1
targets=("$@")
if ((${#targets[@]} == 0)); then
  targets=(safetensors tokenizer msgpack_request lerobot_meta calibration raw_recording rollouts npy)
fi
ninja -C "$build" -j "${GP_JOBS:-$(nproc)}" "${targets[@]/#/fuzz_}" || exit 1
export GP_CLIP_BPE_GZ=$(ls "$venv"/lib/python3*/site-packages/open_clip/bpe_simple_vocab_16e6.txt.gz 2>/dev/null | head -n 1)
status=0
for t in "${targets[@]}"; do
  work="$build/fuzz-work/$t"
  rm -rf "$work/crashes"
  mkdir -p "$work/corpus" "$work/crashes"
  cp -n "$root/fuzz/corpus/$t/"* "$work/corpus/" 2>/dev/null
  log="$work/run.log"
  t0=$(date +%s)
  ( cd "$work" && "$build/bin/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=4096 -max_len=65536 \
      -print_final_stats=1 -artifact_prefix="$work/crashes/" corpus >"$log" 2>&1 )
  rc=$?
  ran=$(($(date +%s) - t0))
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -n 1)
  [ -n "$execs" ] || execs=$(grep -o '^#[0-9]*' "$log" | tail -n 1 | tr -d '#')
  crashes=$(ls "$work/crashes" | wc -l)
  echo "fuzz $t: ran ${ran} s of ${seconds} s, ${execs:-?} executions, $crashes crash inputs (rc $rc) in $work/crashes"
  [ "$crashes" -eq 0 ] && [ "$rc" -eq 0 ] || status=1
done
exit $status
