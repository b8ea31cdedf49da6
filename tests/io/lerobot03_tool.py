"""Runs under lerobot 0.3.2's interpreter (GP_PYTHON_LEROBOT03) for the v2.1 interop tests.

  lerobot03_tool.py write ROOT               a dataset written by lerobot 0.3.2 itself
                                             (LeRobotDataset.create / add_frame / save_episode)
  lerobot03_tool.py load ROOT OUT.npz [H [BACKEND]]
                                             every frame as lerobot 0.3.2 loads it, with an
                                             action chunk of H steps through delta_timestamps
                                             (as openpi's data loader asks for it); video
                                             backend pyav (default) or torchcodec
The npz holds, per key, one array stacked over frames: numeric features, "action_chunk"
[N, H, dim], "action_is_pad" [N, H], every camera as HWC uint8, and "task" strings.
"""

import json
import sys
from pathlib import Path

import numpy as np

CAMS = ["observation.images.cam_high", "observation.images.cam_left_wrist", "observation.images.cam_right_wrist"]
W = H = 64
FPS = 10


def fixture_image(t, cam):
    x = np.arange(W)[None, :].repeat(H, 0)
    y = np.arange(H)[:, None].repeat(W, 1)
    img = np.zeros((H, W, 3), np.uint8)
    img[..., 0] = (x * 255) // W
    img[..., 1] = (y * 255) // H
    img[..., 2] = 60 * cam + 20
    sx, sy = (t * 3) % (W - 8), H // 3
    img[sy : sy + 8, sx : sx + 8, :] = 250
    return img


def write(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {
        "observation.state": {"dtype": "float32", "shape": (4,), "names": ["a", "b", "c", "d"]},
        "action": {"dtype": "float32", "shape": (4,), "names": ["a", "b", "c", "d"]},
        "observation.gaze": {"dtype": "float32", "shape": (2,), "names": ["x", "y"]},
        "observation.gaze_valid": {"dtype": "bool", "shape": (1,), "names": None},
    }
    for cam in CAMS:
        features[cam] = {"dtype": "video", "shape": (H, W, 3), "names": ["height", "width", "channels"]}
    ds = LeRobotDataset.create("local/lr03", fps=FPS, root=root, features=features, robot_type="aloha", use_videos=True)
    rng = np.random.default_rng(3)
    for ep in range(3):
        for t in range(5 + ep):
            frame = {
                "observation.state": rng.standard_normal(4).astype(np.float32),
                "action": rng.standard_normal(4).astype(np.float32),
                "observation.gaze": (rng.random(2) * 64).astype(np.float32),
                "observation.gaze_valid": np.array([t != 2]),
            }
            for c, cam in enumerate(CAMS):
                frame[cam] = fixture_image(t + ep, c)
            ds.add_frame(frame, task=f"lerobot 0.3 task {ep % 2}")
        ds.save_episode()


def load(root, out, horizon, backend="pyav"):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata("local/test", root=root)
    ds = LeRobotDataset(
        "local/test", root=root, delta_timestamps={"action": [t / meta.fps for t in range(horizon)]}, video_backend=backend
    )
    rows = {}
    for i in range(len(ds)):
        item = ds[i]
        for key, v in item.items():
            if key == "action":
                key = "action_chunk"
            if key == "task":
                rows.setdefault(key, []).append(v)
            elif key in meta.video_keys:
                rows.setdefault(key, []).append((v.permute(1, 2, 0).numpy() * 255.0).round().clip(0, 255).astype(np.uint8))
            else:
                rows.setdefault(key, []).append(v.numpy())
    arrays = {k: np.stack(v) if k != "task" else np.array(v) for k, v in rows.items()}
    np.savez(out, **arrays)
    print(json.dumps({"frames": len(ds), "episodes": meta.total_episodes, "codebase_version": meta.info["codebase_version"]}))


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "write":
        write(Path(sys.argv[2]))
    elif cmd == "load":
        load(Path(sys.argv[2]), sys.argv[3], int(sys.argv[4]) if len(sys.argv) > 4 else 1,
             sys.argv[5] if len(sys.argv) > 5 else "pyav")
    else:
        sys.exit("usage: lerobot03_tool.py write ROOT | load ROOT OUT.npz [H [pyav|torchcodec]]")
