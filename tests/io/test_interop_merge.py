"""lerobot loads merged shard datasets (docs/scale-out.md): a gazeprompt v3.0 dataset (io_tool,
3 episodes, 2 cameras) cut into 3 v2.1 shards and merged, to v3.0 for lerobot 0.4.x (this
interpreter) and to v2.1 for lerobot 0.3.2 (its own environment, tests/io/lerobot03_tool.py):
every column equal to lerobot 0.4.x's load of the original, the task strings equal, and frames
within the codec error of the original's (shard episodes that did not start on a keyframe were
re-encoded once, when the shards were cut)."""
import os
from pathlib import Path

import numpy as np

from test_interop_lerobot03 import BIN, COLUMNS, assert_same_columns, load03, load04, mean_abs, run


def shards_of(src, root, n):
    shards = []
    for i in range(n):
        shards.append(root / f"shard{i}")
        run(BIN / "gazeprompt", "convert", "--in", src, "--out", shards[-1], "--to", "v2.1", "--shard", f"{i}/{n}", "--quiet")
    return shards


def test_merged_shards_load_in_lerobot04_and_lerobot03(tmp_path):
    src = tmp_path / "src"
    run(BIN / "io_tool", "write", src, 3)
    ref, ref_meta = load04(src)
    shards = shards_of(src, tmp_path, 3)

    v30 = tmp_path / "merged30"
    run(BIN / "gazeprompt", "merge", "--in", *shards, "--out", v30, "--to", "v3.0")
    got, meta = load04(v30)
    assert meta.total_episodes == ref_meta.total_episodes == 3
    assert_same_columns(got, ref, COLUMNS)
    assert list(got["task"]) == list(ref["task"])
    for cam in ref_meta.video_keys:
        assert got[cam].shape == ref[cam].shape
        assert mean_abs(got[cam], ref[cam]) < 6, cam

    v21 = tmp_path / "merged21"
    run(BIN / "gazeprompt", "merge", "--in", *shards, "--out", v21, "--to", "v2.1")
    got03 = load03(v21, tmp_path / "load03.npz")
    assert set(COLUMNS) <= set(got03)
    assert_same_columns(got03, ref, COLUMNS)
    assert list(got03["task"]) == list(ref["task"])
    for cam in ref_meta.video_keys:
        assert mean_abs(got03[cam], ref[cam]) < 6, cam
