#!/usr/bin/env bash
# Sets up, builds and runs the test suite: every test but those labelled slow or gpu.
# GP_TEST_LABELS overrides the exclusion (e.g. GP_TEST_LABELS=gpu runs only the GPU tests, and
# fails when the build has none).
# Under CI=true the build is configured with -DGP_WERROR=ON (warnings are errors), a missing
# test prerequisite (Python environment, chromium, the gazeprompt binary) fails its test
# instead of skipping it, and a pytest that cannot be registered is a configure error.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [ "${CI:-}" = "true" ]; then
  bash "$root/scripts/build.sh" -DGP_WERROR=ON
else
  bash "$root/scripts/build.sh"
fi
build=${GP_BUILD_DIR:-$root/build}
if [ -n "${GP_TEST_LABELS:-}" ]; then
  ctest --test-dir "$build" --output-on-failure --no-tests=error -L "$GP_TEST_LABELS"
else
  ctest --test-dir "$build" --output-on-failure -LE 'slow|gpu' -j "${GP_TEST_JOBS:-2}"
fi
