#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and builds gazeprompt into build/ (or $GP_BUILD_DIR).
# Extra arguments go to CMake's configure step, e.g. -DGP_SANITIZE=ON or -DGP_WERROR=ON.
# -Werror is off by default; scripts/test.sh turns it on under CI=true (docs/architecture.md).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
setup_out=$(bash "$root/scripts/setup.sh")
venv=$(sed -n 's/^GAZEPROMPT_VENV=//p' <<<"$setup_out" | tail -n 1)
venv03=$(sed -n 's/^GAZEPROMPT_VENV_LEROBOT03=//p' <<<"$setup_out" | tail -n 1)
venvdt=$(sed -n 's/^GAZEPROMPT_VENV_DATATROVE=//p' <<<"$setup_out" | tail -n 1)
build=${GP_BUILD_DIR:-$root/build}
jobs=${GP_JOBS:-$(nproc)}
export CCACHE_DIR=${CCACHE_DIR:-${GAZEPROMPT_CACHE:-/var/cache/gazeprompt}/ccache}
export CCACHE_BASEDIR=$root CCACHE_NOHASHDIR=1 CCACHE_MAXSIZE=${CCACHE_MAXSIZE:-5G}
cmake -S "$root" -B "$build" -G Ninja -DGP_VENV="$venv" -DGP_VENV_LEROBOT03="$venv03" -DGP_VENV_DATATROVE="$venvdt" "$@" >/dev/null
cmake --build "$build" -j "$jobs"
