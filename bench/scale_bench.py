#!/usr/bin/env python3
"""Scale-out throughput (docs/scale-out.md): per-episode commands run as 1 and as 2 local worker
processes over shards of one dataset, and the cost of `gazeprompt merge` per episode.

  python bench/scale_bench.py --bin build/bin/gazeprompt [--work DIR] [--episodes-per-task 1]
                              [--size 224] [--fps 15] [--workers 2]

Measures, on a sim suite made first (untimed):
  export    `gazeprompt export --cue gaze --format v2.1` of the whole v2.1 suite by one process
            vs. the N v2.1 shards (`convert --shard I/N`, untimed) exported by N processes at once
            (what `export --shard` does after its conversion); encoder threads split like the cores;
  features  `gazeprompt features --encoder tiny` (the frames a training run reads) of the whole
            suite by one process vs. `--shard I/N` by N processes at once;
  merge     `gazeprompt merge` of the N v2.1 shards into v3.0 and into v2.1 (packet copies), and
            of the N exported shards into v3.0, per episode.
Prints one JSON object per line: {"name", "unit", "value", "workers", "episodes", "frames",
"load_avg", "commit"}; the last line is the estimate for 10,000 episodes (see --target).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor


def run(cmd, env=None):
    res = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{res.stderr[-3000:]}")
    return res.stdout


def timed_parallel(cmds):
    """Runs the commands at once, each with an equal share of the cores (OMP_NUM_THREADS, which
    libtorch's intra-op pool follows, as datatrove's cpus_per_task would give); wall seconds
    until the last ends."""
    env = dict(os.environ, OMP_NUM_THREADS=str(max(1, (os.cpu_count() or 1) // len(cmds))))
    t0 = time.monotonic()
    with ThreadPoolExecutor(len(cmds)) as pool:
        list(pool.map(lambda c: run(c, env), cmds))
    return time.monotonic() - t0


def commit(binary):
    m = re.search(r"commit ([^)\s]+)", run([binary, "--version"]))
    return m.group(1) if m else "unknown"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bin", required=True, help="the gazeprompt executable")
    p.add_argument("--work", help="scratch folder (default: a temporary one, removed)")
    p.add_argument("--episodes-per-task", type=int, default=1)
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--fps", type=int, default=15)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--target", type=int, default=10000, help="episodes of the wall-time estimate")
    a = p.parse_args()
    work = a.work or tempfile.mkdtemp(prefix="gp-scale-bench-")
    os.makedirs(work, exist_ok=True)
    b, n = a.bin, a.workers
    try:
        rev = commit(b)
    except SystemExit:
        rev = "unknown"
    records = []

    def emit(name, unit, value, workers, episodes, frames, **extra):
        r = {"name": name, "unit": unit, "value": round(value, 4), "workers": workers, "episodes": episodes,
             "frames": frames, "load_avg": round(os.getloadavg()[0], 2), "commit": rev, **extra}
        records.append(r)
        print(json.dumps(r), flush=True)

    j = lambda *parts: os.path.join(work, *parts)  # noqa: E731
    run([b, "sim", "--out", j("suite"), "--episodes-per-task", a.episodes_per_task, "--size", a.size, "--fps", a.fps,
         "--format", "v2.1", "--quiet"])
    info = json.loads(run([b, "info", "--json", j("suite")]))
    episodes, frames = info["total_episodes"], info["total_frames"]
    for i in range(n):
        run([b, "convert", "--in", j("suite"), "--out", j(f"shard{i}"), "--to", "v2.1", "--shard", f"{i}/{n}", "--quiet"])

    # export
    cores = os.cpu_count() or 1
    t1 = timed_parallel([[b, "export", "--dataset", j("suite"), "--out", j("export1"), "--cue", "gaze", "--format", "v2.1",
                          "--encoder-threads", cores]])
    tn = timed_parallel([[b, "export", "--dataset", j(f"shard{i}"), "--out", j(f"export_s{i}"), "--cue", "gaze",
                          "--format", "v2.1", "--encoder-threads", max(1, cores // n)] for i in range(n)])
    emit("export.frames_per_s", "frames/s", frames / t1, 1, episodes, frames, seconds=round(t1, 3))
    emit("export.frames_per_s", "frames/s", frames / tn, n, episodes, frames, seconds=round(tn, 3), speedup=round(t1 / tn, 3))
    export_ep = {1: t1 / episodes, n: tn / episodes}

    # features
    f1 = timed_parallel([[b, "features", "--dataset", j("suite"), "--out", j("feat1"), "--quiet"]])
    cached = json.load(open(j("feat1", "features.json")))["frames"]
    fn = timed_parallel([[b, "features", "--dataset", j("suite"), "--out", j(f"feat_s{i}"), "--shard", f"{i}/{n}",
                          "--quiet"] for i in range(n)])
    emit("features.frames_per_s", "frames/s", cached / f1, 1, episodes, cached, seconds=round(f1, 3))
    emit("features.frames_per_s", "frames/s", cached / fn, n, episodes, cached, seconds=round(fn, 3),
         speedup=round(f1 / fn, 3))
    features_ep = {1: f1 / episodes, n: fn / episodes}

    # merge
    merge_ep = {}
    for to, inputs, label in (("v3.0", [j(f"shard{i}") for i in range(n)], "merge.v21_shards_to_v30"),
                              ("v2.1", [j(f"shard{i}") for i in range(n)], "merge.v21_shards_to_v21")):
        out = j(label)
        t = timed_parallel([[b, "merge", "--quiet", "--to", to, "--out", out, "--in", *inputs]])
        emit(label, "ms/episode", 1000 * t / episodes, 1, episodes, frames, seconds=round(t, 3))
        merge_ep[label] = t / episodes
        shutil.rmtree(out)

    # The estimate: every machine runs `workers` shards at the measured per-worker rate; then one
    # merge into v3.0. Linear in episodes (per-episode work, no shared state).
    per_ep = export_ep[n] + features_ep[n]  # wall seconds per episode with n workers on one machine
    merge_s = merge_ep["merge.v21_shards_to_v30"] * a.target
    estimate = {f"{m}_machines_h": round((a.target * per_ep / m + merge_s) / 3600, 3) for m in (1, 4, 16, 64)}
    emit("estimate.export_plus_features", "h", (a.target * per_ep + merge_s) / 3600, n, a.target, None,
         per_episode_s=round(per_ep, 4), merge_s=round(merge_s, 1), **estimate,
         frames_per_episode=round(frames / episodes, 1))
    if not a.work:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
