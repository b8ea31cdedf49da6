"""Interop (label interop): a `gazeprompt export` of a `gazeprompt sim` dataset loads in the real
LeRobot (0.4.x), its head key is the one docs/finetune-pi0.md's configs name, and the frames
LeRobot decodes carry the crosshair at the recorded gaze. Also: sim -> make-raw -> register
reproduces the simulator's unfiltered gaze within 0.5 px, through the CLI."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

BIN = pathlib.Path(os.environ["GP_BIN_DIR"]) / "gazeprompt"
HEAD_KEY = "observation.images.cam_high"  # docs/finetune-pi0.md: images.cam_high <- this key


def run(*args):
    r = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"{args}: {r.stdout}\n{r.stderr}"
    return r.stdout


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    d = tmp_path_factory.mktemp("prompt_interop")
    run("sim", "--out", d / "sim", "--tasks", "t6", "--episodes-per-task", "1", "--size", "224", "--codec", "av1",
        "--quiet")
    return d


def test_doc_names_the_head_key():
    doc = (pathlib.Path(os.environ["GP_SOURCE_DIR"]) / "docs" / "finetune-pi0.md").read_text()
    assert f'"cam_high": "{HEAD_KEY}"' in doc


def test_export_loads_in_lerobot_with_the_crosshair(work):
    out = run("export", "--dataset", work / "sim", "--out", work / "gaze", "--cue", "gaze", "--quiet")
    assert "exported 1 episodes" in out
    check = run("cue-check", "--dataset", work / "gaze", "--in-process")  # the recorded gaze as exported
    assert "max difference 0 px" in check and "OK" in check

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    src = LeRobotDataset("local/sim", root=work / "sim")
    dst = LeRobotDataset("local/gaze", root=work / "gaze")
    assert HEAD_KEY in dst.meta.video_keys
    assert dst.meta.video_keys == src.meta.video_keys
    assert dst.num_frames == src.num_frames
    side = json.loads((work / "gaze" / "meta" / "gazeprompt_cues.json").read_text())
    points = side["episodes"][0]["points"]
    checked = 0
    for i in range(0, dst.num_frames, 7):
        a, b = src[i], dst[i]
        # Non-head data identical: state, action, gaze, wrist frames.
        for k in ("observation.state", "action", "observation.gaze"):
            assert np.array_equal(a[k].numpy(), b[k].numpy()), k
        assert np.array_equal(a["observation.images.cam_left_wrist"].numpy(), b["observation.images.cam_left_wrist"].numpy())
        img = (b[HEAD_KEY].numpy().transpose(1, 2, 0) * 255).astype(np.int32)  # CHW float [0,1] -> HWC
        p = points[i]
        if p is None:
            continue
        x, y = int(p[0]), int(p[1])
        patch = img[max(0, y - 12):y + 12, max(0, x - 12):x + 12]
        cyan = ((patch[..., 1] - patch[..., 0] > 60) & (patch[..., 2] - patch[..., 0] > 60)).sum()
        assert cyan > 15, (i, p, cyan)
        checked += 1
    assert checked > 3
    stats = json.loads((work / "gaze" / "meta" / "stats.json").read_text())
    assert np.array(stats[HEAD_KEY]["mean"]).shape == (3, 1, 1)


def test_raw_recording_registers_back_to_the_sim_truth(work):
    run("make-raw", "--dataset", work / "sim", "--out", work / "raw", "--quiet")
    out = run("register", "--recording", work / "raw", "--out", work / "reg", "--filter", "none", "--codec", "h264", "--quiet")
    assert "registered 1 episodes" in out
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    reg = LeRobotDataset("local/reg", root=work / "reg")
    truth = json.loads((work / "sim" / "meta" / "sim_truth.json").read_text())["episodes"][0]["gaze_raw"]
    gaze = np.stack([reg.hf_dataset[i]["observation.gaze"].numpy() for i in range(len(truth))])
    valid = np.array([bool(reg.hf_dataset[i]["observation.gaze_valid"]) for i in range(len(truth))])
    want_valid = np.array([t is not None for t in truth])
    assert np.array_equal(valid, want_valid)
    err = [np.hypot(*(gaze[i] - np.array(t))) for i, t in enumerate(truth) if t is not None]
    assert max(err) < 0.5, max(err)
