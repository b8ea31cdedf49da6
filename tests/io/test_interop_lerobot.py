"""Interop of gazeprompt's LeRobot I/O with the real `lerobot` package (PyPI, 0.4.x).

(a) a dataset written by gazeprompt loads in lerobot's LeRobotDataset (offline) with the same
    state/action/gaze/task values and frames within codec tolerance;
(b) a dataset written by lerobot itself (with an extra observation.gaze feature) is read by
    gazeprompt (`gazeprompt info --json`, `io_tool dump`) with identical values, and the files
    gazeprompt writes have the same parquet schemas as lerobot's;
(c) a v2.1 dataset (written here with pyarrow + ffmpeg in the v2.1 layout) is read by gazeprompt.
"""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

BIN = Path(os.environ.get("GP_BIN_DIR", "build/bin"))
CAMS = ["observation.images.cam_high", "observation.images.cam_left_wrist", "observation.images.cam_right_wrist"]
W = H = 64
FPS = 10


def run(*args):
    res = subprocess.run([str(a) for a in args], capture_output=True, text=True)
    assert res.returncode == 0, f"{args}: {res.stderr}"
    return res.stdout


def fixture_image(t, cam):
    """Python twin of tests/io/test_util.h fixture_image()."""
    x = np.arange(W)[None, :].repeat(H, 0)
    y = np.arange(H)[:, None].repeat(W, 1)
    img = np.zeros((H, W, 3), np.uint8)
    img[..., 0] = (x * 255) // W
    img[..., 1] = (y * 255) // H
    img[..., 2] = 60 * cam + 20
    sx, sy = (t * 3) % (W - 8), H // 3
    img[sy : sy + 8, sx : sx + 8, :] = 250
    return img


def state_value(ep, t, k):
    return 0.25 * ep + 0.01 * t + 0.1 * k


def load_dump(dataset, out):
    run(BIN / "io_tool", "dump", dataset, out)
    cols = json.loads((out / "columns.json").read_text())
    frames = {}
    for ep, e in cols.items():
        for cam, n in e.get("frames", {}).items():
            raw = np.fromfile(out / f"{cam}_ep{ep}.rgb", np.uint8)
            frames[(int(ep), cam)] = raw.reshape(n, -1)
    return cols, frames


def lerobot_dataset(root, backend="pyav"):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/test", root=root, video_backend=backend)


def to_hwc_uint8(chw):
    return (chw.permute(1, 2, 0).numpy() * 255.0).round().clip(0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def gp_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("gp") / "ds"
    run(BIN / "io_tool", "write", root, 3)
    return root


def test_gazeprompt_dataset_loads_in_lerobot(gp_dataset):
    for backend in ["pyav", "torchcodec"]:
        ds = lerobot_dataset(gp_dataset, backend)
        assert ds.meta.total_episodes == 3 and len(ds) == 5 + 6 + 7
        assert ds.fps == FPS
        i = 0
        for ep in range(3):
            for t in range(5 + ep):
                item = ds[i]
                assert int(item["episode_index"]) == ep and int(item["frame_index"]) == t
                np.testing.assert_array_equal(
                    item["observation.state"].numpy(), np.float32([state_value(ep, t, k) for k in range(4)])
                )
                np.testing.assert_array_equal(item["action"].numpy(), np.float32([-state_value(ep, t, 0), 1, 2, 3]))
                np.testing.assert_array_equal(item["observation.gaze"].numpy(), np.float32([10.5 + t, 20.25 + ep]))
                assert bool(item["observation.gaze_valid"]) == (t % 3 != 2)
                assert item["task"] == ("stack yellow bowls" if ep % 2 else "stack red bowls")
                for c, cam in enumerate(CAMS):
                    img = to_hwc_uint8(item[cam])
                    err = np.abs(img.astype(int) - fixture_image(t, c).astype(int)).mean()
                    assert err < 6.0, (backend, ep, t, cam, err)
                i += 1
    # lerobot reads our stats and episode metadata
    assert set(ds.meta.stats["observation.gaze"]) >= {"min", "max", "mean", "std", "count", "q01", "q99"}
    np.testing.assert_allclose(ds.meta.stats["observation.gaze"]["min"], [10.5, 20.25])


def test_gazeprompt_files_match_lerobot_schema(gp_dataset, lerobot_written):
    ours, theirs = gp_dataset, lerobot_written["root"]
    for rel in ["meta/tasks.parquet", "meta/episodes/chunk-000/file-000.parquet", "data/chunk-000/file-000.parquet"]:
        a, b = pq.read_schema(ours / rel), pq.read_schema(theirs / rel)
        assert [(f.name, str(f.type)) for f in a] == [(f.name, str(f.type)) for f in b], rel
    md = pq.read_metadata(ours / "data/chunk-000/file-000.parquet")
    assert md.num_row_groups == 3  # one per episode, like lerobot's recording writer
    info_a = json.loads((ours / "meta/info.json").read_text())
    info_b = json.loads((theirs / "meta/info.json").read_text())
    assert list(info_a) == list(info_b)
    assert list(info_a["features"]) == list(info_b["features"])
    for cam in CAMS:
        va, vb = info_a["features"][cam]["info"], info_b["features"][cam]["info"]
        assert set(vb) <= set(va)
        for k in vb:
            assert va[k] == vb[k], (cam, k)
    assert set(json.loads((ours / "meta/stats.json").read_text())) == set(
        json.loads((theirs / "meta/stats.json").read_text())
    )


@pytest.fixture(scope="module")
def lerobot_written(tmp_path_factory):
    """A dataset written by lerobot's own API with the fixture's features (3 cameras + gaze)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path_factory.mktemp("lr") / "ds"
    features = {
        "observation.state": {"dtype": "float32", "shape": (4,), "names": ["a", "b", "c", "d"]},
        "action": {"dtype": "float32", "shape": (4,), "names": ["a", "b", "c", "d"]},
        "observation.gaze": {"dtype": "float32", "shape": (2,), "names": ["x", "y"]},
        "observation.gaze_valid": {"dtype": "bool", "shape": (1,), "names": None},
    }
    for cam in CAMS:
        features[cam] = {"dtype": "video", "shape": (H, W, 3), "names": ["height", "width", "channels"]}
    ds = LeRobotDataset.create("local/lr", fps=FPS, root=root, features=features, robot_type="aloha", use_videos=True)
    rng = np.random.default_rng(7)
    written = []
    for ep in range(3):
        for t in range(4 + ep):
            frame = {
                "observation.state": rng.standard_normal(4).astype(np.float32),
                "action": rng.standard_normal(4).astype(np.float32),
                "observation.gaze": (rng.random(2) * 64).astype(np.float32),
                "observation.gaze_valid": np.array([t != 1]),
                "task": f"task number {ep % 2}",
            }
            for c, cam in enumerate(CAMS):
                frame[cam] = fixture_image(t + ep, c)
            written.append(frame)
            ds.add_frame(dict(frame))
        ds.save_episode()
    ds.finalize()
    return {"root": root, "frames": written}


def test_lerobot_dataset_read_by_gazeprompt(lerobot_written, tmp_path):
    root = lerobot_written["root"]
    info = json.loads(run(BIN / "gazeprompt", "info", root, "--json"))
    assert info["codebase_version"] == "v3.0"
    assert info["fps"] == FPS and info["total_episodes"] == 3 and info["total_frames"] == 4 + 5 + 6
    assert info["tasks"] == ["task number 0", "task number 1"]
    assert info["features"] == json.loads((root / "meta/info.json").read_text())["features"]
    valid = [bool(f["observation.gaze_valid"][0]) for f in lerobot_written["frames"]]
    assert info["gaze_coverage"] == pytest.approx(sum(valid) / len(valid))
    assert [(c["key"], c["width"], c["height"], c["codec"]) for c in info["cameras"]] == [(k, W, H, "av1") for k in CAMS]

    cols, frames = load_dump(root, tmp_path / "dump")
    lr = lerobot_dataset(root)
    i = 0
    for ep in range(3):
        e = cols[str(ep)]
        assert e["length"] == 4 + ep and e["tasks"] == [f"task number {ep % 2}"]
        for t in range(e["length"]):
            src = lerobot_written["frames"][i]
            for key in ["observation.state", "action", "observation.gaze"]:
                c = e["columns"][key]
                got = np.float32(c["values"][t * c["dim"] : (t + 1) * c["dim"]])
                np.testing.assert_array_equal(got, src[key])  # bit-identical float32
            assert e["columns"]["observation.gaze_valid"]["values"][t] == float(src["observation.gaze_valid"][0])
            assert e["columns"]["index"]["values"][t] == i
            item = lr[i]
            for cam in CAMS:
                ours = frames[(ep, cam)][t].reshape(H, W, 3)
                theirs = to_hwc_uint8(item[cam])
                assert np.abs(ours.astype(int) - theirs.astype(int)).mean() < 2.0, (ep, t, cam)
            i += 1


def test_v21_dataset_read_by_gazeprompt(tmp_path):
    root = tmp_path / "v21"
    (root / "meta").mkdir(parents=True)
    cam = "observation.images.cam_high"
    lengths = [4, 6]
    features = {
        "observation.state": {"dtype": "float32", "shape": [3], "names": ["a", "b", "c"]},
        "observation.gaze": {"dtype": "float32", "shape": [2], "names": ["x", "y"]},
        cam: {"dtype": "video", "shape": [H, W, 3], "names": ["height", "width", "channels"],
              "info": {"video.fps": FPS, "video.codec": "h264", "video.pix_fmt": "yuv420p", "video.is_depth_map": False,
                       "has_audio": False}},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }
    info = {
        "codebase_version": "v2.1", "robot_type": "aloha", "total_episodes": 2, "total_frames": sum(lengths),
        "total_tasks": 1, "total_videos": 2, "total_chunks": 1, "chunks_size": 1000, "fps": FPS,
        "splits": {"train": "0:2"},
        "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        "video_path": "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4",
        "features": features,
    }
    (root / "meta/info.json").write_text(json.dumps(info, indent=4))
    (root / "meta/tasks.jsonl").write_text(json.dumps({"task_index": 0, "task": "pick the cube"}) + "\n")
    (root / "meta/episodes.jsonl").write_text(
        "".join(json.dumps({"episode_index": e, "tasks": ["pick the cube"], "length": n}) + "\n" for e, n in enumerate(lengths))
    )
    index = 0
    expected = {}
    for ep, n in enumerate(lengths):
        state = np.arange(n * 3, dtype=np.float32).reshape(n, 3) + 100 * ep
        gaze = np.stack([np.arange(n, dtype=np.float32) + 0.5, np.full(n, 7.25, np.float32)], 1)
        table = pa.table({
            # v2.1 files rewritten through pandas carry variable-size lists: accept both.
            "observation.state": pa.array(list(state), type=pa.list_(pa.float32())),
            "observation.gaze": pa.FixedSizeListArray.from_arrays(pa.array(gaze.ravel()), 2),
            "timestamp": pa.array(np.arange(n, dtype=np.float32) / FPS),
            "frame_index": pa.array(np.arange(n)),
            "episode_index": pa.array(np.full(n, ep)),
            "index": pa.array(np.arange(index, index + n)),
            "task_index": pa.array(np.zeros(n, np.int64)),
        })
        path = root / f"data/chunk-000/episode_{ep:06d}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, path)
        vid = root / f"videos/chunk-000/{cam}/episode_{ep:06d}.mp4"
        vid.parent.mkdir(parents=True, exist_ok=True)
        raw = np.stack([fixture_image(t, 0) for t in range(n)])
        subprocess.run(
            ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{W}x{H}", "-r", str(FPS),
             "-i", "-", "-c:v", "libx264", "-g", "2", "-crf", "18", "-pix_fmt", "yuv420p", str(vid)],
            input=raw.tobytes(), check=True,
        )
        expected[ep] = (state, gaze)
        index += n

    info_out = json.loads(run(BIN / "gazeprompt", "info", root, "--json"))
    assert info_out["codebase_version"] == "v2.1" and info_out["total_frames"] == sum(lengths)
    assert info_out["tasks"] == ["pick the cube"] and info_out["gaze_coverage"] == 1.0
    cols, frames = load_dump(root, tmp_path / "dump")
    for ep, n in enumerate(lengths):
        c = cols[str(ep)]["columns"]
        np.testing.assert_array_equal(np.float32(c["observation.state"]["values"]).reshape(n, 3), expected[ep][0])
        np.testing.assert_array_equal(np.float32(c["observation.gaze"]["values"]).reshape(n, 2), expected[ep][1])
        assert frames[(ep, cam)].shape[0] == n
        for t in range(n):
            err = np.abs(frames[(ep, cam)][t].reshape(H, W, 3).astype(int) - fixture_image(t, 0).astype(int)).mean()
            assert err < 4.0, (ep, t, err)


def test_bad_dataset_reports_file(tmp_path, gp_dataset):
    bad = tmp_path / "bad"
    shutil.copytree(gp_dataset, bad)
    (bad / "meta/info.json").write_text("{not json")
    res = subprocess.run([str(BIN / "gazeprompt"), "info", str(bad)], capture_output=True, text=True)
    assert res.returncode == 1 and "meta/info.json" in res.stderr and "malformed JSON" in res.stderr
