"""A `gazeprompt sim` dataset loads with the real lerobot LeRobotDataset (interop)."""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset


def test_lerobot_reads_sim_suite(tmp_path: Path):
    out = tmp_path / "sim"
    exe = Path(os.environ["GP_BIN_DIR"]) / "gazeprompt"
    subprocess.run([str(exe), "sim", "--out", str(out), "--tasks", "t6,t1", "--episodes-per-task", "1",
                    "--size", "96", "--fps", "10", "--quiet"], check=True)
    truth = json.loads((out / "meta" / "sim_truth.json").read_text())
    ds = LeRobotDataset("local/sim", root=out)
    assert ds.num_episodes == 2
    assert ds.fps == 10
    assert ds.num_frames == sum(e["length"] for e in truth["episodes"])
    start = 0
    for ep in truth["episodes"]:
        for i in (0, ep["length"] // 2, ep["length"] - 1):
            item = ds[start + i]
            assert item["task"] == ep["instruction"]
            assert item["observation.images.cam_high"].shape == (3, 96, 96)
            assert item["observation.images.cam_left_wrist"].shape == (3, 96, 128)
            assert item["observation.state"].shape == (14,)
            gaze = item["observation.gaze"].numpy()
            assert np.all(np.isfinite(gaze))
            raw = ep["gaze_raw"][i]
            assert bool(item["observation.gaze_valid"]) == (raw is not None)
        start += ep["length"]
