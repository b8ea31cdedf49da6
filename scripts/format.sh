#!/usr/bin/env bash
# clang-format over the project's own C++ (src, tests, bench, fuzz, python; .clang-format at the root).
#   scripts/format.sh          rewrites the files in place
#   scripts/format.sh --check  changes nothing; lists each file that is not formatted and exits 1
# The test suite runs the check (ctest `format_check`). Files are the ones git tracks, plus
# untracked ones it does not ignore, so a build folder or fetched code is never touched.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
fmt=${CLANG_FORMAT:-clang-format}
command -v "$fmt" >/dev/null || { echo "format.sh: $fmt not found (scripts/setup.sh installs clang-format)" >&2; exit 2; }
mapfile -t files < <(git ls-files --cached --others --exclude-standard -- 'src/*.h' 'src/*.cpp' 'src/*.cu' \
  'tests/*.h' 'tests/*.cpp' 'bench/*.h' 'bench/*.cpp' 'fuzz/*.h' 'fuzz/*.cpp' 'python/*.h' 'python/*.cpp' | sort -u)
if [ "${1:-}" = "--check" ]; then
  bad=0
  for f in "${files[@]}"; do
    [ -f "$f" ] || continue
    if ! "$fmt" --dry-run --Werror "$f" >/dev/null 2>&1; then
      echo "not formatted: $f (run scripts/format.sh)"
      bad=1
    fi
  done
  [ "$bad" = 0 ] && echo "format.sh: ${#files[@]} files formatted"
  exit "$bad"
fi
for f in "${files[@]}"; do [ -f "$f" ] && "$fmt" -i "$f"; done
echo "format.sh: formatted ${#files[@]} files"
