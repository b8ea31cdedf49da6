"""Sequential decode throughput: gazeprompt's reader vs lerobot's own loader, same dataset, same run.

    python bench/io_lerobot_compare.py --gazeprompt build/bin/gazeprompt [--dataset DIR] [--backends torchcodec,pyav]

Writes the benchmark dataset with `gazeprompt bench io write DIR` when DIR does not exist, runs
`gazeprompt bench io DIR --json` (io/decode_sequential: every camera frame of every episode, RGB24),
then iterates lerobot's LeRobotDataset.__getitem__ over every frame index (which decodes every
camera of that frame) for each video backend, and prints one JSON line per measurement plus the
ratios. Frames/s counts camera frames (items x cameras) on both sides.
"""

import argparse
import json
import subprocess
import time
from pathlib import Path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gazeprompt", required=True)
    ap.add_argument("--dataset", default="/tmp/gp_io_bench_ds")
    ap.add_argument("--backends", default="torchcodec,pyav")
    ap.add_argument("--repetitions", type=int, default=3)
    args = ap.parse_args()
    root = Path(args.dataset)
    if not root.exists():
        subprocess.run([args.gazeprompt, "bench", "io", "write", str(root)], check=True, capture_output=True)
    out = subprocess.run(
        [args.gazeprompt, "bench", "io", str(root), "--json", "--repetitions", str(args.repetitions)],
        check=True, capture_output=True, text=True,
    ).stdout
    ours = [json.loads(line) for line in out.splitlines() if line.strip()]
    gp = next(r for r in ours if r["name"] == "io/decode_sequential")
    print(json.dumps(gp))

    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    torch.set_num_threads(max(1, torch.get_num_threads()))
    results = {}
    for backend in args.backends.split(","):
        ds = LeRobotDataset("local/bench", root=root, video_backend=backend)
        cams = len(ds.meta.video_keys)
        ds[0]  # open decoders / caches outside the timing
        samples = []
        for _ in range(args.repetitions):
            t0 = time.perf_counter()
            for i in range(len(ds)):
                ds[i]
            samples.append(len(ds) * cams / (time.perf_counter() - t0))
        samples.sort()
        rec = {"name": f"lerobot/getitem_{backend}", "unit": "frames/s", "median": samples[len(samples) // 2],
               "min": samples[0], "max": samples[-1], "n": len(samples), "frames": len(ds) * cams}
        results[backend] = rec
        print(json.dumps(rec))
    for backend, rec in results.items():
        print(json.dumps({"name": f"ratio/gazeprompt_over_lerobot_{backend}",
                          "ratio": gp["median"] / rec["median"]}))


if __name__ == "__main__":
    main()
