#!/usr/bin/env bash
# Sets up, builds, and runs the main job on its built-in synthetic default:
# `gazeprompt demo` (synthetic suite -> predictor training -> evaluation -> report).
# Arguments go to `gazeprompt demo` (see `build/bin/gazeprompt demo --help`).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh" >&2
exec "${GP_BUILD_DIR:-$root/build}/bin/gazeprompt" demo "$@"
