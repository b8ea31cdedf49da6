"""LeRobot v2.1 interop with lerobot 0.3.2 (the v2.1 reader openpi's loader uses), run in its
own environment (GP_PYTHON_LEROBOT03, tests/io/lerobot03_tool.py), and lerobot 0.4.x (this
interpreter):

(a) `export --format v2.1` output loads in 0.3.x with a 50-step action chunk (delta_timestamps,
    as openpi asks for it), pyav and torchcodec: crosshair on the head frames, wrist frames
    untouched, columns equal;
(b) `convert --to v2.1` of a gazeprompt v3.0 dataset loads in 0.3.x: every column and frame;
(c) a dataset lerobot 0.3.x wrote, `convert --to v3.0`, loads in 0.4.x: every column and frame
    equal to 0.3.x's load of the original;
(d) a dataset lerobot 0.4.x wrote, `convert --to v2.1`, loads in 0.3.x: every column and frame
    equal to 0.4.x's load of the original;
(e) `export --aux-targets` output loads in both (v2.1 in 0.3.x, v3.0 in 0.4.x);
(f) our v2.1 files have the field set of a dataset lerobot 0.3.2 wrote itself: info.json keys
    and features, file list, jsonl keys and text style, stats keys/shapes/types, parquet schema
    and `huggingface` metadata.
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

BIN = Path(os.environ.get("GP_BIN_DIR", "build/bin"))
PY03 = os.environ.get("GP_PYTHON_LEROBOT03", "")
TOOL = Path(__file__).with_name("lerobot03_tool.py")
CAMS = ["observation.images.cam_high", "observation.images.cam_left_wrist", "observation.images.cam_right_wrist"]
W = H = 64
FPS = 10
HORIZON = 50

if not PY03:
    raise RuntimeError("GP_PYTHON_LEROBOT03 is not set (scripts/setup.sh makes the lerobot 0.3.2 environment)")


def run(*args):
    res = subprocess.run([str(a) for a in args], capture_output=True, text=True)
    assert res.returncode == 0, f"{args}: {res.stderr[-3000:]}"
    return res


def load03(root, out, backend="pyav"):
    res = run(PY03, TOOL, "load", root, out, HORIZON, backend)
    meta = json.loads(res.stdout.strip().splitlines()[-1])
    assert meta["codebase_version"] == "v2.1"
    return dict(np.load(out))


def load04(root):
    """Every frame as lerobot 0.4.x loads it, in lerobot03_tool.py's npz layout (no chunk)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/test", root=root, video_backend="pyav")
    rows = {}
    for i in range(len(ds)):
        for key, v in ds[i].items():
            if key == "task":
                rows.setdefault(key, []).append(v)
            elif key in ds.meta.video_keys:
                rows.setdefault(key, []).append((v.permute(1, 2, 0).numpy() * 255.0).round().clip(0, 255).astype(np.uint8))
            else:
                rows.setdefault(key, []).append(v.numpy())
    return {k: np.stack(v) if k != "task" else np.array(v) for k, v in rows.items()}, ds.meta


def expected_chunk(actions, episode_index):
    """The 50-step chunk of every frame, clamped at the episode's last frame (LeRobot padding)."""
    out = np.zeros((len(actions), HORIZON) + actions.shape[1:], actions.dtype)
    pad = np.zeros((len(actions), HORIZON), bool)
    for i in range(len(actions)):
        last = np.nonzero(episode_index == episode_index[i])[0].max()
        for h in range(HORIZON):
            out[i, h] = actions[min(i + h, last)]
            pad[i, h] = i + h > last
    return out, pad


def assert_same_columns(a, b, keys):
    for k in keys:
        np.testing.assert_array_equal(np.asarray(a[k]).reshape(len(a[k]), -1), np.asarray(b[k]).reshape(len(b[k]), -1), err_msg=k)


def mean_abs(a, b):
    return np.abs(a.astype(int) - b.astype(int)).mean()


COLUMNS = ["observation.state", "observation.gaze", "observation.gaze_valid", "timestamp", "frame_index", "episode_index",
           "index", "task_index"]


@pytest.fixture(scope="module")
def gp_v30(tmp_path_factory):
    root = tmp_path_factory.mktemp("gp") / "v30"
    run(BIN / "io_tool", "write", root, 3)
    ref, _ = load04(root)
    return root, ref


def test_export_v21_loads_in_lerobot03_with_action_chunks(gp_v30, tmp_path):
    src, ref = gp_v30
    out = tmp_path / "exported"
    res = run(BIN / "gazeprompt", "export", "--dataset", src, "--out", out, "--format", "v2.1", "--quiet")
    assert json.loads((out / "meta/info.json").read_text())["codebase_version"] == "v2.1"
    got = load03(out, tmp_path / "exp.npz")
    assert len(got["index"]) == 18
    assert_same_columns(got, ref, COLUMNS)
    chunk, pad = expected_chunk(ref["action"], ref["episode_index"])
    np.testing.assert_array_equal(got["action_chunk"], chunk)
    np.testing.assert_array_equal(got["action_is_pad"], pad)
    assert list(got["task"]) == list(ref["task"])
    cues = json.loads((out / "meta/gazeprompt_cues.json").read_text())
    points = {e["episode_index"]: e["points"] for e in cues["episodes"]}
    yy, xx = np.mgrid[0:H, 0:W]
    drawn = 0
    for i in range(18):
        ep, t = int(ref["episode_index"][i]), int(ref["frame_index"][i])
        head_new, head_old = got[CAMS[0]][i], ref[CAMS[0]][i]
        diff = np.abs(head_new.astype(int) - head_old.astype(int)).sum(-1)
        p = points[ep][t]
        if ref["observation.gaze_valid"][i]:
            assert p is not None and abs(p[0] - ref["observation.gaze"][i][0]) < 1e-4
            near = (xx - p[0]) ** 2 + (yy - p[1]) ** 2 <= 12**2
            assert (diff[near] > 60).sum() >= 8, (i, (diff[near] > 60).sum())  # the crosshair is there
            assert (diff[~near] > 90).sum() <= 10, (i, (diff[~near] > 90).sum())  # and only there (codec noise)
            drawn += 1
        else:
            assert p is None and (diff > 90).sum() <= 10 and diff.mean() < 12, i  # no cue: the frame as it was (3-channel sum)
        for cam in CAMS[1:]:  # wrist views untouched: copied packets, or re-encoded once where logged
            if f"re-encoding episode {ep} of {cam} " in res.stderr:
                assert mean_abs(got[cam][i], ref[cam][i]) < 3.0, (i, cam)
            else:
                np.testing.assert_array_equal(got[cam][i], ref[cam][i], err_msg=f"{cam} frame {i}")
    assert drawn == 13  # t % 3 == 2 has no valid gaze in the fixture
    # lerobot 0.3.2's default backend (openpi's too, when installed) decodes the same frames.
    tc = load03(out, tmp_path / "exp_tc.npz", "torchcodec")
    np.testing.assert_array_equal(tc["action_chunk"], got["action_chunk"])
    for cam in CAMS:
        assert mean_abs(tc[cam], got[cam]) < 1.0, cam


def test_convert_v21_loads_in_lerobot03(gp_v30, tmp_path):
    src, ref = gp_v30
    out = tmp_path / "v21"
    res = run(BIN / "gazeprompt", "convert", "--in", src, "--out", out, "--to", "v2.1")
    assert "re-encoding episode 1" in res.stderr and "copied without re-encoding" in res.stdout
    got = load03(out, tmp_path / "conv.npz")
    assert_same_columns(got, ref, COLUMNS)
    chunk, pad = expected_chunk(ref["action"], ref["episode_index"])
    np.testing.assert_array_equal(got["action_chunk"], chunk)
    assert list(got["task"]) == list(ref["task"])
    for cam in CAMS:
        for i in range(18):
            # episode 0 (frames 0-4) is copied packet for packet; the rest re-encoded once.
            limit = 0.0 if ref["episode_index"][i] == 0 else 3.0
            assert mean_abs(got[cam][i], ref[cam][i]) <= limit, (cam, i)


def test_lerobot03_dataset_converts_to_v30_for_lerobot04(tmp_path):
    lr03 = tmp_path / "lr03"
    run(PY03, TOOL, "write", lr03)
    assert json.loads((lr03 / "meta/info.json").read_text())["codebase_version"] == "v2.1"
    ref = load03(lr03, tmp_path / "lr03.npz")
    out = tmp_path / "v30"
    res = run(BIN / "gazeprompt", "convert", "--in", lr03, "--out", out, "--to", "v3.0")
    assert "9 episode-camera pairs copied without re-encoding, 0 re-encoded" in res.stdout, res.stdout
    got, meta = load04(out)
    assert meta.info["codebase_version"] == "v3.0"
    assert_same_columns(got, ref, COLUMNS + ["observation.state"])
    np.testing.assert_array_equal(got["action"], ref["action_chunk"][:, 0])
    assert list(got["task"]) == list(ref["task"])
    for cam in CAMS:
        np.testing.assert_array_equal(got[cam], ref[cam], err_msg=cam)  # packets copied: identical frames
    assert set(meta.stats["observation.state"]) >= {"min", "max", "mean", "std", "count", "q01", "q99"}


def test_lerobot04_dataset_converts_to_v21_for_lerobot03(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    sys_root = tmp_path / "lr04"
    features = {
        "observation.state": {"dtype": "float32", "shape": (4,), "names": ["a", "b", "c", "d"]},
        "action": {"dtype": "float32", "shape": (4,), "names": ["a", "b", "c", "d"]},
        "observation.gaze": {"dtype": "float32", "shape": (2,), "names": ["x", "y"]},
        "observation.gaze_valid": {"dtype": "bool", "shape": (1,), "names": None},
    }
    for cam in CAMS:
        features[cam] = {"dtype": "video", "shape": (H, W, 3), "names": ["height", "width", "channels"]}
    ds = LeRobotDataset.create("local/lr04", fps=FPS, root=sys_root, features=features, robot_type="aloha", use_videos=True)
    rng = np.random.default_rng(11)
    x = np.arange(W)[None, :].repeat(H, 0)
    for ep in range(3):
        for t in range(4 + ep):
            frame = {
                "observation.state": rng.standard_normal(4).astype(np.float32),
                "action": rng.standard_normal(4).astype(np.float32),
                "observation.gaze": (rng.random(2) * 64).astype(np.float32),
                "observation.gaze_valid": np.array([t != 1]),
                "task": f"lerobot 0.4 task {ep % 2}",
            }
            for c, cam in enumerate(CAMS):
                img = np.zeros((H, W, 3), np.uint8)
                img[..., 0] = (x * 4 + 20 * t) % 256
                img[..., 1] = 40 * c + 10 * ep
                frame[cam] = img
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()
    ref, _ = load04(sys_root)
    out = tmp_path / "v21"
    res = run(BIN / "gazeprompt", "convert", "--in", sys_root, "--out", out, "--to", "v2.1")
    got = load03(out, tmp_path / "lr04.npz")
    assert_same_columns(got, ref, COLUMNS)
    chunk, pad = expected_chunk(ref["action"], ref["episode_index"])
    np.testing.assert_array_equal(got["action_chunk"], chunk)
    assert list(got["task"]) == list(ref["task"])
    for cam in CAMS:
        for i in range(len(ref["index"])):
            ep = int(ref["episode_index"][i])
            if f"re-encoding episode {ep} of {cam} " in res.stderr:
                assert mean_abs(got[cam][i], ref[cam][i]) < 3.0, (cam, i)
            else:  # packets copied: the identical frame
                np.testing.assert_array_equal(got[cam][i], ref[cam][i], err_msg=f"{cam} frame {i}")


def test_aux_targets_load_in_both_lerobot_versions(gp_v30, tmp_path):
    src, ref = gp_v30
    for fmt in ["v2.1", "v3.0"]:
        out = tmp_path / f"aux{fmt}"
        run(BIN / "gazeprompt", "export", "--dataset", src, "--out", out, "--format", fmt, "--aux-targets", "8",
            "--aux-sigma", "1.5", "--quiet")
        got = load03(out, tmp_path / "aux.npz") if fmt == "v2.1" else load04(out)[0]
        hm = got["observation.gaze_heatmap"]
        assert hm.shape == (18, 64) and hm.dtype == np.float32, (fmt, hm.shape, hm.dtype)
        for i in range(18):
            if ref["observation.gaze_valid"][i]:
                assert abs(hm[i].sum() - 1) < 1e-5, (fmt, i)
                gx, gy = ref["observation.gaze"][i]
                assert hm[i].argmax() == int(gy * 8 / H) * 8 + int(gx * 8 / W), (fmt, i)  # row-major peak
            else:
                assert (hm[i] == 0).all(), (fmt, i)
        assert_same_columns(got, ref, COLUMNS)


def test_v21_files_match_what_lerobot03_writes(tmp_path):
    """The field set of our v2.1 output equals that of a dataset lerobot 0.3.2 wrote itself."""
    import pyarrow.parquet as pq

    theirs = tmp_path / "lr03"
    run(PY03, TOOL, "write", theirs)
    ours = tmp_path / "gp21"
    run(BIN / "io_tool", "write", ours, 3, "av1", "v2.1")
    ia = json.loads((ours / "meta/info.json").read_text())
    ib = json.loads((theirs / "meta/info.json").read_text())
    assert list(ia) == list(ib)
    assert ia["data_path"] == ib["data_path"] and ia["video_path"] == ib["video_path"]
    assert list(ia["features"]) == list(ib["features"])
    for name, fb in ib["features"].items():
        fa = ia["features"][name]
        assert list(fa) == list(fb), name
        assert (fa["dtype"], fa["shape"]) == (fb["dtype"], fb["shape"]), name
        if "info" in fb:
            assert list(fa["info"]) == list(fb["info"]), name
            assert fa["info"] == fb["info"], name  # same size, codec, fps, pix_fmt
    for k in ["total_episodes", "total_frames", "total_tasks", "total_videos", "total_chunks", "chunks_size", "fps", "splits"]:
        assert ia[k] == ib[k], k
    assert sorted(p.relative_to(ours).as_posix() for p in ours.rglob("*") if p.is_file()) == sorted(
        p.relative_to(theirs).as_posix() for p in theirs.rglob("*") if p.is_file()
    )
    for rel in ["meta/episodes.jsonl", "meta/tasks.jsonl", "meta/episodes_stats.jsonl"]:
        la = [json.loads(x) for x in (ours / rel).read_text().splitlines()]
        lb = [json.loads(x) for x in (theirs / rel).read_text().splitlines()]
        assert len(la) == len(lb), rel
        for a, b in zip(la, lb):
            assert list(a) == list(b), rel
            if rel.endswith("stats.jsonl"):
                assert list(a["stats"]) == list(b["stats"])
                for f in b["stats"]:
                    assert list(a["stats"][f]) == list(b["stats"][f]), f
                    for k in b["stats"][f]:
                        assert np.shape(a["stats"][f][k]) == np.shape(b["stats"][f][k]), (f, k)
                        assert type(np.ravel(a["stats"][f][k])[0]) is type(np.ravel(b["stats"][f][k])[0]), (f, k)
    sa = pq.read_schema(ours / "data/chunk-000/episode_000000.parquet")
    sb = pq.read_schema(theirs / "data/chunk-000/episode_000000.parquet")
    assert [(f.name, str(f.type)) for f in sa] == [(f.name, str(f.type)) for f in sb]
    ha = json.loads(sa.metadata[b"huggingface"])["info"]["features"]
    hb = json.loads(sb.metadata[b"huggingface"])["info"]["features"]
    assert ha == hb  # "Sequence" with length, as datasets 3.x writes it
    for f in theirs.rglob("*.jsonl"):  # the JSON text style too: Python's json.dumps, line by line
        for mine, lr in [(ours / f.relative_to(theirs), f), (f, f)]:
            for line in mine.read_text().splitlines():
                assert line == json.dumps(json.loads(line)), (mine, line[:200])
