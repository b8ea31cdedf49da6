"""`gazeprompt register --shard I/N` and `gazeprompt export --shard I/N`, merged, against one
unsharded run (docs/scale-out.md):
- register: v2.1 shards merged hold byte-identical parquet files, jsonl metadata, info.json and
  gazeprompt_registration.json, and every episode video decodes to the same frames (frame
  hashes; the MP4 bytes differ only in container fields, since the merge copies packets into a
  new file while register's encoder wrote the original). A shard that selects no episode is
  refused by name.
- export (`--cue random`, seeded per input episode): the same, and the merged cue sidecar equals
  the whole export's (episodes' points and summary totals), as JSON."""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from gp_cli import files, frame_hashes, gp  # noqa: E402


def test_register_shards_merge_to_the_whole_registration(tmp_path):
    suite = tmp_path / "suite"
    gp("sim", "--out", suite, "--tasks", "t1,t2", "--episodes-per-task", "2", "--size", "64", "--fps", "5", "--quiet",
       "--raw")
    raw = Path(str(suite) + ".raw")
    whole = tmp_path / "whole"
    gp("register", "--recording", raw, "--out", whole, "--format", "v2.1", "--quiet")
    shards = [tmp_path / f"r{i}" for i in range(3)]
    for i, s in enumerate(shards):
        gp("register", "--recording", raw, "--out", s, "--format", "v2.1", "--shard", f"{i}/3", "--quiet")
    merged = tmp_path / "merged"
    gp("merge", "--in", *shards, "--out", merged)
    assert_same_dataset(whole, merged)

    res = gp("register", "--recording", raw, "--out", tmp_path / "empty", "--shard", "0/5", ok=False)
    assert res.returncode == 1 and "--shard 0/5: selects none of the 4 episodes" in res.stderr
    assert not (tmp_path / "empty").exists()


def assert_same_dataset(whole, merged):
    names = files(whole)
    assert names == files(merged)
    assert len([n for n in names if n.suffix == ".mp4"]) == 12
    for n in names:
        if n.suffix == ".mp4":
            h = frame_hashes(whole / n)
            assert h and h == frame_hashes(merged / n), n
        elif n.name == "gazeprompt_cues.json":
            assert json.loads((whole / n).read_text()) == json.loads((merged / n).read_text())
        else:
            assert (whole / n).read_bytes() == (merged / n).read_bytes(), n


def test_export_shards_merge_to_the_whole_export(tmp_path):
    suite = tmp_path / "suite"
    gp("sim", "--out", suite, "--tasks", "t1,t2", "--episodes-per-task", "2", "--size", "64", "--fps", "5", "--quiet")
    args = ["--cue", "random", "--seed", "5", "--format", "v2.1", "--quiet"]
    whole = tmp_path / "whole"
    gp("export", "--dataset", suite, "--out", whole, *args)
    shards = [tmp_path / f"e{i}" for i in range(2)]
    for i, s in enumerate(shards):
        gp("export", "--dataset", suite, "--out", s, "--shard", f"{i}/2", *args)
    merged = tmp_path / "merged"
    gp("merge", "--in", *shards, "--out", merged)
    assert_same_dataset(whole, merged)
    cues = json.loads((merged / "meta/gazeprompt_cues.json").read_text())
    assert [e["episode_index"] for e in cues["episodes"]] == [0, 1, 2, 3] and cues["summary"]["frames"] == 264
