"""`gazeprompt features --shard I/N` + `gazeprompt merge` (train/feature_shards.h): two shards
of a tiny-encoder feature cache, merged, hold the same episode files as one unsharded run (the
same frames, tokens equal to tolerance), and `gazeprompt train --cache` with the same --seed then
encodes no frame; shards of different frame rules are refused by name."""
import json
import re
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from gp_cli import feature_tokens as tokens, gp  # noqa: E402


def test_feature_shards_merge_and_feed_training(tmp_path):
    ds = tmp_path / "suite"
    gp("sim", "--out", ds, "--tasks", "t1", "--episodes-per-task", "3", "--size", "64", "--fps", "4", "--quiet")
    whole = tmp_path / "whole"
    gp("features", "--dataset", ds, "--out", whole, "--seed", "3", "--quiet")
    for i in range(2):
        gp("features", "--dataset", ds, "--out", tmp_path / f"f{i}", "--seed", "3", "--shard", f"{i}/2", "--quiet")
    merged = tmp_path / "merged"
    gp("merge", "--in", tmp_path / "f1", tmp_path / "f0", "--out", merged)
    m = json.loads((merged / "features.json").read_text())
    assert m["episodes"] == [0, 1, 2] and m["shard"] == "0/1" and m["merged_from"] == 2
    pts = sorted(p.relative_to(whole) for p in whole.rglob("ep*.pt"))
    assert len(pts) == 3 and pts == sorted(p.relative_to(merged) for p in merged.rglob("ep*.pt"))
    for f in pts:
        fa, ta = tokens(whole / f)
        fb, tb = tokens(merged / f)
        assert torch.equal(fa, fb) and ta.shape[0] > 0
        assert (ta.float() - tb.float()).abs().max().item() <= 1e-3, f

    out = gp("train", "--dataset", ds, "--out", tmp_path / "run", "--encoder", "tiny", "--cache", merged, "--seed", "3",
             "--epochs", "1").stdout
    got = re.search(r"(\d+) computed, (\d+) from cache", out)
    assert got and got.group(1) == "0" and int(got.group(2)) > 0, out

    gp("features", "--dataset", ds, "--out", tmp_path / "g1", "--seed", "4", "--shard", "1/2", "--quiet")
    res = gp("merge", "--in", tmp_path / "f0", tmp_path / "g1", "--out", tmp_path / "bad", ok=False)
    assert res.returncode == 1 and "'frame_rule' is" in res.stderr and not (tmp_path / "bad").exists()
