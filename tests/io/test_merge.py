"""`gazeprompt merge` of shard datasets (io/merge.h, docs/scale-out.md), against the single-process
result:

(a) a v3.0 sim suite cut into 3 v2.1 shards (`convert --shard I/3`, given to merge out of
    order) merges into v2.1 with the same parquet columns, jsonl metadata, sim_truth.json (each
    shard keeps its episodes' entries; the merge concatenates them) and decoded frames (frame
    hashes) as `convert` of the whole suite, and into v3.0 byte-identical to the merge of
    that whole conversion; against the suite itself (written in one process) every data column
    is equal, numeric stats.json entries agree to 1e-9 relative (all keys), camera entries in
    count, mean, std, min and max; camera quantiles are the count-weighted mean of the episodes'
    (the documented aggregation), checked from the per-episode stats;
(b) v3.0 shards (`convert --shard --to v3.0`) merge too (`info --check` clean, columns equal);
(c) two unrelated suites merge with their tasks unified (task_index remapped to the right string);
(d) refusals, each naming the input: a missing or duplicated shard, shards mixed with a plain
    dataset, another fps, a meta file that differs, an existing --out.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from gp_cli import files, frame_hashes, gp  # noqa: E402

CAMS = ["observation.images.cam_high", "observation.images.cam_left_wrist", "observation.images.cam_right_wrist"]
NUMERIC = ["action", "observation.state", "observation.gaze", "observation.gaze_valid", "timestamp", "frame_index",
           "episode_index", "index", "task_index"]
REL = 1e-9


def sim(out, *extra, fps=5):
    gp("sim", "--out", out, "--size", "64", "--fps", fps, "--quiet", *extra)
    return out


def close(a, b, what):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, what
    assert np.all(np.abs(a - b) <= REL * np.maximum(np.abs(a), np.abs(b)) + 1e-300), f"{what}: {a} vs {b}"


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    root = tmp_path_factory.mktemp("merge")
    src = sim(root / "suite", "--tasks", "t1,t2,t4", "--episodes-per-task", "2")
    whole = root / "whole21"
    gp("convert", "--in", src, "--out", whole, "--to", "v2.1", "--quiet")
    shards = []
    for i in range(3):
        shards.append(root / f"shard{i}")
        gp("convert", "--in", src, "--out", shards[-1], "--to", "v2.1", "--shard", f"{i}/3", "--quiet")
    return root, src, whole, shards


def test_v21_merge_equals_whole_conversion(suite):
    root, src, whole, shards = suite
    merged = root / "merged21"
    gp("merge", "--in", shards[2], shards[0], shards[1], "--out", merged)
    assert files(merged) == files(whole)
    assert json.loads((merged / "meta/info.json").read_text()) == json.loads((whole / "meta/info.json").read_text())
    for name in ["episodes.jsonl", "tasks.jsonl", "episodes_stats.jsonl", "sim_truth.json"]:
        assert (merged / "meta" / name).read_text() == (whole / "meta" / name).read_text(), name
    for f in files(whole):
        if f.suffix == ".parquet":
            assert pq.read_table(merged / f).equals(pq.read_table(whole / f)), f
        elif f.suffix == ".mp4":
            h = frame_hashes(merged / f)
            assert h and h == frame_hashes(whole / f), f


def test_v30_merge_is_byte_identical_and_matches_the_suite(suite):
    root, src, whole, shards = suite
    merged, single = root / "merged30", root / "single30"
    gp("merge", "--in", *shards, "--out", merged, "--to", "v3.0")
    gp("merge", "--in", whole, "--out", single, "--to", "v3.0")
    assert files(merged) == files(single)
    for f in files(single):
        assert (merged / f).read_bytes() == (single / f).read_bytes(), f

    data = "data/chunk-000/file-000.parquet"
    a, b = pq.read_table(merged / data), pq.read_table(src / data)
    for col in NUMERIC:
        assert a.column(col).equals(b.column(col)), col
    ma, mb = json.loads((merged / "meta/stats.json").read_text()), json.loads((src / "meta/stats.json").read_text())
    assert set(ma) == set(mb)
    for name in NUMERIC:
        for key in mb[name]:
            close(ma[name][key], mb[name][key], f"{name}/{key}")
    episodes = pq.read_table(merged / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    counts = np.array([e[f"stats/{CAMS[0]}/count"][0] for e in episodes], float)
    for cam in CAMS:
        for key in ["count", "mean", "std", "min", "max"]:
            close(ma[cam][key], mb[cam][key], f"{cam}/{key}")
        for q in ["q01", "q10", "q50", "q90", "q99"]:
            per_episode = np.array([e[f"stats/{cam}/{q}"] for e in episodes], float)
            close(ma[cam][q], (per_episode * counts[:, None, None, None]).sum(0) / counts.sum(), f"{cam}/{q}")
    info = gp("info", "--check", merged)
    assert "episodes:  6" in info.stdout and "no problems" in info.stdout


def test_v30_shards_merge(suite):
    root, src, _, _ = suite
    shards = []
    for i in range(2):
        shards.append(root / f"v30shard{i}")
        gp("convert", "--in", src, "--out", shards[-1], "--to", "v3.0", "--shard", f"{i}/2", "--quiet")
    merged = root / "merged_v30_shards"
    gp("merge", "--in", *shards, "--out", merged)
    assert "no problems" in gp("info", "--check", merged).stdout
    data = "data/chunk-000/file-000.parquet"
    a, b = pq.read_table(merged / data), pq.read_table(src / data)
    for col in NUMERIC:
        assert a.column(col).equals(b.column(col)), col


def tasks_of(root):
    t = pq.read_table(root / "meta/tasks.parquet").to_pandas()
    return {int(i): s for s, i in zip(t.index, t["task_index"])}


def episode_tasks(root):
    """The task string of each frame, through task_index and tasks.parquet."""
    names = tasks_of(root)
    return [names[i] for i in pq.read_table(root / "data/chunk-000/file-000.parquet").column("task_index").to_pylist()]


def test_unrelated_datasets_merge_with_tasks_unified(tmp_path):
    a = sim(tmp_path / "a", "--tasks", "t1,t3", "--episodes-per-task", "1", "--seed", "1")
    b = sim(tmp_path / "b", "--tasks", "t3,t5", "--episodes-per-task", "1", "--seed", "2")
    for d in (a, b):
        (d / "meta/sim_truth.json").unlink()  # the suites' top-level "seed" differs: not concatenable
    merged = tmp_path / "ab"
    res = gp("merge", "--in", a, b, "--out", merged)
    assert "2 datasets" in res.stdout
    names = tasks_of(merged)
    expected = list(tasks_of(a).values()) + [t for t in tasks_of(b).values() if t not in tasks_of(a).values()]
    assert [names[i] for i in range(len(names))] == expected
    assert episode_tasks(merged) == episode_tasks(a) + episode_tasks(b)
    ep = pq.read_table(merged / "meta/episodes/chunk-000/file-000.parquet").column("episode_index").to_pylist()
    assert ep == [0, 1, 2, 3]


def test_refusals_name_the_input(suite, tmp_path):
    root, src, whole, shards = suite
    out = tmp_path / "out"

    def refused(*inputs, expect):
        res = gp("merge", "--in", *inputs, "--out", out, ok=False)
        assert res.returncode == 1 and expect in res.stderr, res.stderr
        assert not out.exists()

    refused(shards[0], shards[2], expect="shard 1/3 of")
    refused(shards[0], shards[1], shards[1], shards[2], expect="are both shard 1/3")
    refused(shards[0], shards[1], shards[2], whole, expect=f"{whole}: has no meta/gazeprompt_shard.json")
    other = sim(tmp_path / "fps7", "--tasks", "t1", "--episodes-per-task", "1", fps=7)
    refused(whole, other, expect="fps 7 vs 5")
    twin = tmp_path / "twin"
    gp("convert", "--in", whole, "--out", twin, "--to", "v2.1", "--quiet")
    (twin / "meta/sim_truth.json").write_text("{}")
    refused(whole, twin, expect="meta/sim_truth.json differs from")
    out.mkdir()
    res = gp("merge", "--in", whole, "--out", out, ok=False)
    assert "already exists" in res.stderr
