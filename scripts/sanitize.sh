#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer run: builds with -DGP_SANITIZE=ON in its own
# build folder (build-asan/, or $GP_SANITIZE_BUILD_DIR) and runs the `unit` and `interop`
# labels there (not `slow`, `gpu`). Any sanitizer report fails the run: UBSan aborts on the
# first error (-fno-sanitize-recover=undefined), ASan on the first memory error, and leaks are
# reported at exit. Extra arguments go to CMake's configure step.
#
# Most Python tests run the instrumented binaries as subprocesses, which needs nothing more.
# The Python package's tests (python_test_*) load the instrumented extension into an
# uninstrumented interpreter, so they run in a second pass with the ASan and UBSan runtimes
# preloaded and the leak check off (CPython and libtorch keep their allocations until exit;
# reports would be theirs, not ours). libtorch's own code is not instrumented; ASan's checks
# cover what our code allocates and touches.
#
# Cost on 2 cores: a full build from an empty ccache plus the two labels; see docs/architecture.md.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${GP_SANITIZE_BUILD_DIR:-$root/build-asan}
export GP_BUILD_DIR=$build
start=$(date +%s)
bash "$root/scripts/build.sh" -DGP_SANITIZE=ON "$@"
built=$(date +%s)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:protect_shadow_gap=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
ctest --test-dir "$build" --output-on-failure --no-tests=error -L 'unit|interop' -LE 'slow|gpu' \
  -E '^python_test_' -j "${GP_TEST_JOBS:-2}" || status=$?
preload="$(${CC:-gcc} -print-file-name=libasan.so) $(${CC:-gcc} -print-file-name=libubsan.so)"
LD_PRELOAD="$preload" ASAN_OPTIONS="${ASAN_OPTIONS}:detect_leaks=0" \
  ctest --test-dir "$build" --output-on-failure --no-tests=error -L 'unit|interop' -LE 'slow|gpu' \
  -R '^python_test_' -j "${GP_TEST_JOBS:-2}" || status=$?
end=$(date +%s)
echo "sanitize.sh: build $((built - start)) s, tests $((end - built)) s, ctest exit $status"
exit $status
