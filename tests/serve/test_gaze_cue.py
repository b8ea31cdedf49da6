"""End to end with the predicted-gaze cue: a predictor trained here (tiny encoder, one epoch on a
small synthetic t1 suite) behind `gazeprompt serve --cue gaze`, the real openpi-client as the
robot, and the recording upstream. Checks the crosshair lands on the reported gaze, everything
else passes through untouched, and each connection has its own streaming state."""

import pathlib
import subprocess
import tempfile

import numpy as np
import pytest
from openpi_client.websocket_client_policy import WebsocketClientPolicy

from serve_peers import Proxy, RecordingUpstream, gazeprompt_bin
from test_interop import check_crosshair


@pytest.fixture(scope="module")
def predictor_run():
    with tempfile.TemporaryDirectory(prefix="gp_gaze_cue_") as tmp:
        tmp = pathlib.Path(tmp)
        gp = gazeprompt_bin()
        subprocess.run([gp, "sim", "--out", str(tmp / "ds"), "--tasks", "t1", "--episodes-per-task", "2", "--quiet"],
                       check=True, capture_output=True, timeout=300)
        subprocess.run([gp, "train", "--dataset", str(tmp / "ds"), "--out", str(tmp / "run"), "--encoder", "tiny",
                        "--epochs", "1", "--batch", "16", "--warmup", "1", "--lr", "1e-3"],
                       check=True, capture_output=True, timeout=600)
        yield tmp / "run"


def frames(seed, n):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (3, 224, 224), dtype=np.uint8) for _ in range(n)]


def aloha(head, step):
    rng = np.random.default_rng(1000 + step)
    return {
        "state": rng.standard_normal(14).astype(np.float32),
        "images": {"cam_high": head,
                   "cam_left_wrist": rng.integers(0, 256, (3, 224, 224), dtype=np.uint8)},
        "prompt": "stack red bowls",
    }


def run_episode(url, heads, upstream):
    client = WebsocketClientPolicy(host=url)
    out = []
    for step, head in enumerate(heads):
        obs = aloha(head, step)
        result = client.infer(obs)
        got = upstream.received[-1]
        np.testing.assert_array_equal(result["actions"], upstream.sent[-1]["actions"])
        gp = result["gazeprompt"]
        assert gp["cue"] == "gaze"
        assert isinstance(gp["confidence"], float) and 0.0 < gp["confidence"] <= 1.0, gp
        gaze = gp["gaze"]
        assert isinstance(gaze, list) and len(gaze) == 2 and 0 <= gaze[0] < 224 and 0 <= gaze[1] < 224, gaze
        check_crosshair(head.transpose(1, 2, 0), got["images"]["cam_high"].transpose(1, 2, 0), gaze)
        assert got["images"]["cam_left_wrist"].tobytes() == obs["images"]["cam_left_wrist"].tobytes()
        assert got["state"].tobytes() == obs["state"].tobytes()
        assert got["prompt"] == obs["prompt"]
        out.append((tuple(gaze), gp["confidence"]))
    return out


def test_gaze_cue_end_to_end(predictor_run):
    up = RecordingUpstream()
    p = Proxy(up.url, "images/cam_high", cue="gaze", extra=("--predictor", str(predictor_run)))
    try:
        heads = frames(3, 5)
        first = run_episode(p.url, heads, up)
        # A new connection starts a new episode: same frames, same predictions.
        again = run_episode(p.url, heads, up)
        for (g0, c0), (g1, c1) in zip(first, again):
            assert np.allclose(g0, g1, atol=1e-3) and abs(c0 - c1) < 1e-5, (first, again)
        # Different frames give a different trace (the cue looks at the image).
        other = run_episode(p.url, frames(4, 5), up)
        assert any(not np.allclose(a[0], b[0], atol=1e-3) for a, b in zip(first, other)), (first, other)
        assert p.healthz() == (200, "OK\n")
    finally:
        assert p.close(), p.stderr()
        up.close()


def test_gaze_cue_needs_a_predictor():
    cmd = [gazeprompt_bin(), "serve", "--upstream", "ws://127.0.0.1:1", "--head-key", "k", "--cue", "gaze",
           "--port", "0"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=10)
    assert r.returncode != 0 and "--predictor" in r.stderr, r.stderr
