"""StreamingPredictor and GazeCue on a predictor trained here (tiny encoder, one epoch), against
`gazeprompt serve --cue gaze` on the same frames (the proxy reports the gaze it drew)."""

import pathlib
import json
import subprocess

import numpy as np
import pytest
from openpi_client.websocket_client_policy import WebsocketClientPolicy

import gazeprompt as gp
from conftest import BIN, cli_error
from serve_peers import Proxy, RecordingUpstream

PROMPT = "stack red bowls"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("runtime")
    subprocess.run([str(BIN), "sim", "--out", str(tmp / "ds"), "--tasks", "t1", "--episodes-per-task", "2", "--quiet"],
                   check=True, capture_output=True, timeout=300)
    subprocess.run([str(BIN), "train", "--dataset", str(tmp / "ds"), "--out", str(tmp / "run"), "--encoder", "tiny",
                    "--epochs", "1", "--batch", "16", "--warmup", "1", "--lr", "1e-3"],
                   check=True, capture_output=True, timeout=600)
    return tmp / "run"


def frames(n, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (224, 224, 3), dtype=np.uint8) for _ in range(n)]


def test_step_matches_the_proxy(run_dir):
    fs = frames(5)
    p = gp.StreamingPredictor(run_dir, device="cpu")
    assert p.device == "cpu" and p.dtype in ("fp32", "bf16") and p.dtype in p.kernels
    assert gp.StreamingPredictor(run_dir, device="cpu", bf16=False).kernels == "cpu fp32"
    p.set_instruction(PROMPT)
    steps = [p.step(f) for f in fs]
    for k, s in enumerate(steps):
        assert s.step_index == steps[0].step_index + k
        assert 0 <= s.gaze[0] < 224 and 0 <= s.gaze[1] < 224 and 0 < s.confidence <= 1
        assert set(s.timings) == {"encode_ms", "fuse_ms", "readout_ms"} and s.timings["encode_ms"] > 0
    probs = p.probabilities()
    assert probs.shape == (224, 224) and abs(float(probs.sum()) - 1) < 1e-3
    assert p.text_encodings == 1
    # The EMA is the run's readout (chosen on validation by train) unless one is given.
    readout = json.loads((run_dir / "run.json").read_text())["readout"]
    assert p.ema_alpha == readout["ema_alpha"] and readout["selected_on"] == "val"
    assert gp.StreamingPredictor(run_dir, ema_alpha=1.0).ema_alpha == 1.0

    up = RecordingUpstream()
    proxy = Proxy(up.url, "images/cam_high", cue="gaze", extra=("--predictor", str(run_dir), "--layout", "hwc"))
    try:
        client = WebsocketClientPolicy(host=proxy.host, port=proxy.port)
        for k, f in enumerate(fs):
            reply = client.infer({"images": {"cam_high": f}, "state": np.zeros(14, np.float32), "prompt": PROMPT})
            gaze = reply["gazeprompt"]["gaze"]
            assert gaze == list(steps[k].gaze), (k, gaze, steps[k].gaze)  # the same doubles
            assert reply["gazeprompt"]["confidence"] == steps[k].confidence
            want = f.copy()
            gp.draw_crosshair(want, tuple(gaze))
            assert up.received[-1]["images"]["cam_high"].tobytes() == want.tobytes()
    finally:
        assert proxy.close()
        up.close()

    # Reset: the same frames give the same steps again.
    p.reset()
    again = [p.step(f) for f in fs]
    assert [s.gaze for s in again] == [s.gaze for s in steps]


def test_gaze_cue(run_dir):
    fs = frames(4, seed=1)
    p = gp.StreamingPredictor(run_dir)
    p.set_instruction(PROMPT)
    want = [p.step(f) for f in fs]
    cue = gp.GazeCue(run_dir)
    cue.set_instruction(PROMPT)
    for k, f in enumerate(fs):
        xy, conf = cue.next(f, k / 15)
        assert xy == want[k].gaze and conf == want[k].confidence
        assert cue.last_step.gaze == xy
    assert cue.name == "gaze"
    strict = gp.GazeCue(run_dir, min_confidence=1.0)
    strict.set_instruction(PROMPT)
    xy, conf = strict.next(fs[0], 0.0)
    assert conf is not None and (xy is None) == (conf < 1.0)


def test_serve_fp32_is_the_float32_predictor(run_dir):
    """`serve --fp32` replies with exactly the float32 StreamingPredictor's gaze (and, on a CPU with
    fast bf16, with something else than the default bf16 step at least once)."""
    fs = frames(4, seed=2)
    streams = {}
    for bf16 in (False, True):
        p = gp.StreamingPredictor(run_dir, bf16=bf16)
        p.set_instruction(PROMPT)
        streams[bf16] = [p.step(f).gaze for f in fs]
    up = RecordingUpstream()
    proxy = Proxy(up.url, "images/cam_high", cue="gaze",
                  extra=("--predictor", str(run_dir), "--layout", "hwc", "--fp32"))
    try:
        client = WebsocketClientPolicy(host=proxy.host, port=proxy.port)
        got = [tuple(client.infer({"images": {"cam_high": f}, "state": np.zeros(14, np.float32),
                                   "prompt": PROMPT})["gazeprompt"]["gaze"]) for f in fs]
    finally:
        assert proxy.close()
        up.close()
    assert got == streams[False]
    if gp.StreamingPredictor(run_dir).dtype == "bf16":
        assert streams[True] != streams[False]


def test_errors_are_the_clis(tmp_path):
    missing = tmp_path / "norun"
    with pytest.raises(gp.UserError) as e:
        gp.StreamingPredictor(missing)
    msg = cli_error("serve", "--upstream", "ws://127.0.0.1:9", "--head-key", "images/cam_high", "--cue", "gaze",
                    "--predictor", missing, "--port", "0")
    assert str(e.value) == msg
    with pytest.raises(gp.UserError, match="cuda|CUDA|device"):
        gp.StreamingPredictor(missing, device="tpu")
    with pytest.raises(gp.UserError, match="ema_alpha"):
        gp.StreamingPredictor(missing, ema_alpha=0.0)
