#!/usr/bin/env bash
# Installs everything gazeprompt needs: Debian packages, then a Python environment
# (libtorch, Arrow/Parquet and the interop peers) in a machine-level cache keyed by
# requirements.txt, with the Python package's layer (requirements-python.txt) on top, and a
# second one with lerobot 0.3.2 (the LeRobot v2.1 reader openpi uses) keyed by
# requirements-lerobot03.txt, and a third with datatrove (the scale-out engine) keyed by
# requirements-datatrove.txt. Idempotent: a second run only checks and returns.
# Prints the environments' paths on its last lines (GAZEPROMPT_VENV_DATATROVE=...,
# GAZEPROMPT_VENV_LEROBOT03=..., then GAZEPROMPT_VENV=...). GP_SKIP_LEROBOT03=1 skips the
# second environment, GP_SKIP_DATATROVE=1 the third.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cache=${GAZEPROMPT_CACHE:-/var/cache/gazeprompt}

apt_pkgs=(build-essential cmake ninja-build pkg-config git
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev ffmpeg libdav1d-dev libsvtav1enc-dev
  libboost-dev libboost-system-dev libmsgpack-cxx-dev libcli11-dev libspdlog-dev libfmt-dev
  ccache nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev libpng-dev zlib1g-dev chromium clang-format)

missing=()
for p in "${apt_pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

mkdir -p "$cache"
exec 9>"$cache/.setup.lock"
flock 9

py=${PYTHON:-python3}
key=$( (cat "$root/requirements.txt" "$root/requirements-nodeps.txt"; $py -c 'import sys; print(sys.version)') | sha256sum | cut -c1-16)
venv="$cache/venv-$key"
if [ ! -f "$venv/.complete" ]; then
  echo "setup: creating Python environment $venv" >&2
  mkdir -p "$cache"
  rm -rf "$venv.tmp"
  $py -m venv "$venv.tmp"
  "$venv.tmp/bin/pip" install -q --upgrade pip >&2
  "$venv.tmp/bin/pip" install -q -r "$root/requirements.txt" >&2
  "$venv.tmp/bin/pip" install -q --no-deps -r "$root/requirements-nodeps.txt" >&2
  rm -rf "$venv"
  mv "$venv.tmp" "$venv"
  # venv scripts carry their creation path; rewrite it after the move.
  grep -rlI --exclude-dir=lib "$venv.tmp" "$venv/bin" | xargs -r sed -i "s|$venv.tmp|$venv|g"
  "$venv/bin/python" -c 'import pyarrow; pyarrow.create_library_symlinks()'
  touch "$venv/.complete"
fi

# The Python package's layer (requirements-python.txt: nanobind, scikit-build-core, gymnasium)
# installed into the main environment, with its own marker keyed by that file, so changing it
# neither recreates the main environment nor changes torch's path (and the compile cache). pip
# writes into the finished environment, so the marker goes last and a killed install reruns.
pykey=$( (cat "$root/requirements-python.txt"; $py -c 'import sys; print(sys.version)') | sha256sum | cut -c1-16)
if [ ! -f "$venv/.complete-python-$pykey" ]; then
  echo "setup: installing the Python package's requirements into $venv" >&2
  "$venv/bin/pip" install -q -r "$root/requirements-python.txt" >&2
  touch "$venv/.complete-python-$pykey"
fi

# A side environment keyed by one requirements file and the Python version, same scheme as the
# main one (.tmp, then .complete last): side_venv NAME FILE sets $side to its path.
side_venv() {
  local key
  key=$( (cat "$root/$2"; $py -c 'import sys; print(sys.version)') | sha256sum | cut -c1-16)
  side="$cache/venv-$1-$key"
  if [ ! -f "$side/.complete" ]; then
    echo "setup: creating Python environment $side" >&2
    rm -rf "$side.tmp"
    $py -m venv "$side.tmp"
    "$side.tmp/bin/pip" install -q --upgrade pip >&2
    "$side.tmp/bin/pip" install -q -r "$root/$2" >&2
    rm -rf "$side"
    mv "$side.tmp" "$side"
    grep -rlI --exclude-dir=lib "$side.tmp" "$side/bin" | xargs -r sed -i "s|$side.tmp|$side|g"
    touch "$side/.complete"
  fi
}
# lerobot 0.3.2 for the v2.1 interop tests; datatrove for the scale-out pipeline and its test.
venv03=""
if [ "${GP_SKIP_LEROBOT03:-0}" != 1 ]; then
  side_venv lerobot03 requirements-lerobot03.txt
  venv03=$side
fi
venvdt=""
if [ "${GP_SKIP_DATATROVE:-0}" != 1 ]; then
  side_venv datatrove requirements-datatrove.txt
  venvdt=$side
fi
echo "GAZEPROMPT_VENV_DATATROVE=$venvdt"
echo "GAZEPROMPT_VENV_LEROBOT03=$venv03"
echo "GAZEPROMPT_VENV=$venv"
