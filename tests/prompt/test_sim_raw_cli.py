"""`gazeprompt sim --raw` then `gazeprompt register --filter none`: the registered gaze of one
tiny simulated episode matches the simulator's unfiltered gaze (meta/sim_truth.json gaze_raw)
within 0.5 px, and validity matches where the truth has no sample. Both with the default
LeRobot v3.0 and with --format v2.1 on both commands (per-episode files, jsonl metadata)."""
import glob
import json
import math
import os
import subprocess
import tempfile

import pyarrow.parquet as pq
import pytest

GP = os.path.join(os.environ["GP_BIN_DIR"], "gazeprompt")


def run(*args):
    r = subprocess.run([GP, *args], capture_output=True, text=True)
    assert r.returncode == 0, f"{args}: rc={r.returncode}\n{r.stdout}\n{r.stderr}"
    return r.stdout


@pytest.mark.parametrize("fmt", ["v3.0", "v2.1"])
def test_sim_raw_then_register(fmt):
    with tempfile.TemporaryDirectory() as tmp:
        ds = os.path.join(tmp, "sim")
        out = run("sim", "--out", ds, "--tasks", "t1", "--episodes-per-task", "1", "--size", "64",
                  "--codec", "h264", "--quiet", "--raw", "--seed", "3", "--format", fmt)
        with open(os.path.join(ds, "meta", "info.json")) as f:
            assert json.load(f)["codebase_version"] == fmt
        raw = ds + ".raw"
        assert f"wrote {raw}: 1 episodes" in out, out
        with open(os.path.join(raw, "recording.json")) as f:
            assert json.load(f)["format"] == "gazeprompt-raw-recording"

        # --raw-out must not exist: refused before anything is generated.
        r = subprocess.run([GP, "sim", "--out", os.path.join(tmp, "again"), "--tasks", "t1",
                            "--episodes-per-task", "1", "--size", "64", "--raw", "--raw-out", raw],
                           capture_output=True, text=True)
        assert r.returncode != 0 and raw in r.stderr, r.stderr
        assert not os.path.exists(os.path.join(tmp, "again"))

        reg = os.path.join(tmp, "reg")
        run("register", "--recording", raw, "--out", reg, "--filter", "none", "--codec", "h264", "--quiet", "--format", fmt)
        with open(os.path.join(reg, "meta", "info.json")) as f:
            assert json.load(f)["codebase_version"] == fmt
        if fmt == "v2.1":
            for name in ["episodes.jsonl", "tasks.jsonl", "episodes_stats.jsonl"]:
                assert os.path.isfile(os.path.join(reg, "meta", name)), name

        with open(os.path.join(ds, "meta", "sim_truth.json")) as f:
            truth = json.load(f)["episodes"][0]["gaze_raw"]
        pattern = "file-*.parquet" if fmt == "v3.0" else "episode_*.parquet"
        files = sorted(glob.glob(os.path.join(reg, "data", "chunk-*", pattern)))
        assert files, "registered dataset has no data files"
        t = pq.read_table(files[0]).to_pydict()
        gaze, valid = t["observation.gaze"], t["observation.gaze_valid"]
        assert len(gaze) == len(truth), (len(gaze), len(truth))
        worst, n_valid = 0.0, 0
        for i, g in enumerate(truth):
            v = valid[i][0] if isinstance(valid[i], list) else valid[i]
            assert bool(v) == (g is not None), f"frame {i}: valid={v}, truth={g}"
            if g is None:
                continue
            n_valid += 1
            worst = max(worst, math.hypot(gaze[i][0] - g[0], gaze[i][1] - g[1]))
        assert n_valid > len(truth) // 2, n_valid
        assert worst < 0.5, f"worst registration error {worst:.3f} px"
        print(f"ok: {n_valid}/{len(truth)} valid frames, worst error {worst:.4f} px")


if __name__ == "__main__":
    test_sim_raw_then_register()
