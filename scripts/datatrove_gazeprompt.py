#!/usr/bin/env python3
"""gazeprompt's per-episode commands as Hugging Face datatrove pipeline steps (docs/scale-out.md).

Each rank of a datatrove executor runs the `gazeprompt` binary once per step with
`--shard RANK/WORLD_SIZE` and `--out SHARDS/<step>/shard-RANK` (5 digits); a second executor
with one task, depending on the first, runs `gazeprompt merge` over the shards. datatrove
records completed ranks under its logging directory, so a rerun after a killed or failed rank
runs only the ranks that did not complete; the steps themselves are restartable too (a dataset
shard that exists is complete, because gazeprompt renames it into place at the end; `features`
and `rollout` resume inside an existing output).

Steps (each takes the gazeprompt binary as `binary`, default "gazeprompt" on PATH):
  ConvertShards(dataset, shards, to="v2.1")      gazeprompt convert --shard
  ExportShards(dataset, shards, cue="gaze")      gazeprompt export --shard (v2.1)
  FeatureShards(dataset, shards, encoder="tiny") gazeprompt features --shard (or clip=DIR)
  CommandShards(args, shards, name, kind)        any other per-episode command
                                                 (register, rollout), args without
                                                 --out/--shard
  MergeShards(shards, out, to=None)              gazeprompt merge of every shard-* folder

Write shards as v2.1 (the default): every episode is its own video stream there, so the merge
copies packets and the merged dataset (v3.0 or v2.1) is byte-identical to the one a single
process makes with the same pipeline; v3.0 shards make the merge re-encode whenever an episode
does not start on a keyframe.

Run as a script, it is the example pipeline (convert + features over one dataset, then both
merged) on a LocalPipelineExecutor:
  python scripts/datatrove_gazeprompt.py --dataset DS --work WORK --tasks 8 --workers 2
Slurm and Ray: docs/scale-out.md (same steps, another executor).
"""
import argparse
import os
import subprocess
import sys

from datatrove.executor import LocalPipelineExecutor
from datatrove.pipeline.base import PipelineStep


def shard_dir(shards, rank):
    return os.path.join(shards, f"shard-{rank:05d}")


class CommandShards(PipelineStep):
    """Runs `binary ARGS --out SHARDS/shard-RANK --shard RANK/WORLD` for this rank.

    kind "dataset": an existing SHARDS/shard-RANK/meta/info.json means the shard is complete
    and the command is not run again (gazeprompt refuses to overwrite a dataset); other kinds
    are always run (features and rollout resume inside their output)."""

    name = "gazeprompt"
    type = "gazeprompt shard"

    def __init__(self, args, shards, name=None, kind="dataset", binary="gazeprompt"):
        super().__init__()
        self.args = list(args)
        self.shards = shards
        self.kind = kind
        self.binary = binary
        if name:
            self.name = name

    def run(self, data=None, rank: int = 0, world_size: int = 1):
        if data:
            yield from data
        out = shard_dir(self.shards, rank)
        if self.kind == "dataset" and os.path.exists(os.path.join(out, "meta", "info.json")):
            self.stat_update("already complete")
            return
        os.makedirs(self.shards, exist_ok=True)
        cmd = [self.binary, *self.args, "--out", out, "--shard", f"{rank}/{world_size}"]
        with self.track_time():
            result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(
                f"{' '.join(cmd)} exited with {result.returncode}:\n{result.stdout}\n{result.stderr}"
            )
        self.stat_update("shards run")


class ConvertShards(CommandShards):
    def __init__(self, dataset, shards, to="v2.1", binary="gazeprompt"):
        super().__init__(["convert", "--in", dataset, "--to", to, "--quiet"], shards, "convert", "dataset", binary)


class ExportShards(CommandShards):
    def __init__(self, dataset, shards, cue="gaze", seed=0, binary="gazeprompt"):
        super().__init__(["export", "--dataset", dataset, "--cue", cue, "--seed", str(seed), "--format", "v2.1",
                          "--quiet"], shards, "export", "dataset", binary)


class FeatureShards(CommandShards):
    def __init__(self, dataset, shards, encoder="tiny", clip=None, binary="gazeprompt"):
        enc = ["--clip", clip] if clip else ["--encoder", encoder]
        super().__init__(["features", "--dataset", dataset, *enc, "--quiet"], shards, "features", "features", binary)


class MergeShards(PipelineStep):
    """`gazeprompt merge --in SHARDS/shard-* --out OUT` (run it with one task). An existing OUT
    is the result of an earlier complete merge (merge renames its output into place)."""

    name = "gazeprompt merge"
    type = "gazeprompt merge"

    def __init__(self, shards, out, to=None, binary="gazeprompt"):
        super().__init__()
        self.shards = shards
        self.out = out
        self.to = to
        self.binary = binary

    def run(self, data=None, rank: int = 0, world_size: int = 1):
        if data:
            yield from data
        if rank != 0 or os.path.exists(self.out):
            return
        inputs = sorted(os.path.join(self.shards, d) for d in os.listdir(self.shards) if d.startswith("shard-"))
        cmd = [self.binary, "merge", "--quiet", "--out", self.out, "--in", *inputs]
        if self.to:
            cmd += ["--to", self.to]
        with self.track_time():
            result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited with {result.returncode}:\n{result.stdout}\n{result.stderr}")


def example_executors(dataset, work, tasks, workers, binary, to="v3.0"):
    """The example pipeline: (shards executor, merge executor depending on it)."""
    shards = LocalPipelineExecutor(
        pipeline=[
            ConvertShards(dataset, os.path.join(work, "shards", "dataset"), binary=binary),
            FeatureShards(dataset, os.path.join(work, "shards", "features"), binary=binary),
        ],
        tasks=tasks,
        workers=workers,
        logging_dir=os.path.join(work, "logs", "shards"),
    )
    merge = LocalPipelineExecutor(
        pipeline=[
            MergeShards(os.path.join(work, "shards", "dataset"), os.path.join(work, "dataset"), to=to, binary=binary),
            MergeShards(os.path.join(work, "shards", "features"), os.path.join(work, "features"), binary=binary),
        ],
        tasks=1,
        workers=1,
        logging_dir=os.path.join(work, "logs", "merge"),
        depends=shards,
    )
    return shards, merge


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dataset", required=True, help="LeRobot dataset with observation.gaze")
    p.add_argument("--work", required=True, help="work folder: shards/, logs/, then dataset/ and features/")
    p.add_argument("--tasks", type=int, default=2, help="datatrove tasks (= shards)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes")
    p.add_argument("--to", default="v3.0", choices=["v3.0", "v2.1"], help="format of the merged dataset")
    p.add_argument("--binary", default="gazeprompt", help="the gazeprompt executable")
    a = p.parse_args(argv)
    _, merge = example_executors(os.path.abspath(a.dataset), os.path.abspath(a.work), a.tasks, a.workers,
                                 os.path.abspath(a.binary) if os.sep in a.binary else a.binary, a.to)
    merge.run()  # runs the shards executor first (depends=)
    return 0


if __name__ == "__main__":
    sys.exit(main())
