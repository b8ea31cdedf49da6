"""`gazeprompt register --shard I/N` + `gazeprompt merge` against one `register` of the whole
recording (docs/scale-out.md): v2.1 shards merged hold byte-identical parquet files, jsonl
metadata, info.json and gazeprompt_registration.json, and every episode video decodes to the
same frames (frame hashes; the MP4 bytes differ only in container fields, since the merge copies
packets into a new file while register's encoder wrote the original). A shard that selects no
episode is refused by name."""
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
    names = files(whole)
    assert names == files(merged)
    videos = [n for n in names if n.suffix == ".mp4"]
    assert len(videos) == 12
    for n in names:
        if n.suffix == ".mp4":
            h = frame_hashes(whole / n)
            assert h and h == frame_hashes(merged / n), n
        else:
            assert (whole / n).read_bytes() == (merged / n).read_bytes(), n

    res = gp("register", "--recording", raw, "--out", tmp_path / "empty", "--shard", "0/5", ok=False)
    assert res.returncode == 1 and "--shard 0/5: selects none of the 4 episodes" in res.stderr
    assert not (tmp_path / "empty").exists()
