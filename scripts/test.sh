#!/usr/bin/env bash
# Sets up, builds and runs the test suite: every test but those labelled slow or gpu.
# GP_TEST_LABELS overrides the exclusion (e.g. GP_TEST_LABELS=gpu runs only the GPU tests).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh"
build=${GP_BUILD_DIR:-$root/build}
if [ -n "${GP_TEST_LABELS:-}" ]; then
  ctest --test-dir "$build" --output-on-failure -L "$GP_TEST_LABELS"
else
  ctest --test-dir "$build" --output-on-failure -LE 'slow|gpu' -j "${GP_TEST_JOBS:-2}"
fi
