#!/usr/bin/env bash
# The full-scale benchmark in parts (docs/benchmark.md, "Running in parts"):
#   scripts/benchmark-parts.sh save DIR      copy DIR's finished rollout stages into the repository
#   scripts/benchmark-parts.sh restore DIR   copy the repository's rollout stages into DIR
#
# A finished rollout stage is DIR/rollouts-*/ with a stage.json; what is kept of it is its
# stage.json (the stage key, configuration, seconds and commit), rollouts.csv, closures.csv and
# cues.csv (when the condition logs cues): what `benchmark` needs to count it as finished and to compute its
# statistics. The repository's copies live in docs/results/benchmark-full/<stage>/. `save` never
# overwrites a copy whose stage key differs (that would be another configuration's results);
# `restore` never replaces a stage that DIR already has.
set -euo pipefail
usage() { sed -n '2,4p' "$0" | sed 's/^# //' >&2; exit 2; }
[[ $# -eq 2 ]] || usage
mode=$1 dir=$2
repo="$(cd "$(dirname "$0")/.." && pwd)/docs/results/benchmark-full"
key() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["key"])' "$1"; }

case "$mode" in
  save)
    [[ -d "$dir" ]] || { echo "$dir: no such directory" >&2; exit 1; }
    saved=0
    for stage in "$dir"/rollouts-*/; do
      stage=${stage%/}
      name=$(basename "$stage")
      [[ -f "$stage/stage.json" && -f "$stage/rollouts.csv" ]] || continue
      dest="$repo/$name"
      if [[ -f "$dest/stage.json" && "$(key "$dest/stage.json")" != "$(key "$stage/stage.json")" ]]; then
        echo "$dest: holds stage key $(key "$dest/stage.json"), $stage has $(key "$stage/stage.json"); not overwritten" >&2
        exit 1
      fi
      mkdir -p "$dest"
      for f in stage.json rollouts.csv cues.csv closures.csv; do
        [[ -f "$stage/$f" ]] && cp "$stage/$f" "$dest/$f.tmp" && mv "$dest/$f.tmp" "$dest/$f"
      done
      echo "saved $name ($(($(wc -l < "$dest/rollouts.csv") - 1)) rollouts)"
      saved=$((saved + 1))
    done
    echo "$saved rollout stage(s) saved under $repo"
    ;;
  restore)
    mkdir -p "$dir"
    restored=0
    for src in "$repo"/rollouts-*/; do
      [[ -d "$src" ]] || continue
      src=${src%/}
      name=$(basename "$src")
      if [[ -e "$dir/$name" ]]; then
        echo "$dir/$name exists; left as it is"
        continue
      fi
      cp -r "$src" "$dir/.$name.tmp"
      mv "$dir/.$name.tmp" "$dir/$name"
      restored=$((restored + 1))
    done
    echo "$restored rollout stage(s) restored into $dir"
    ;;
  *) usage ;;
esac
