"""One implementation, three doors: the same decoded frames and cue give byte-identical images
through the CLI, the proxy (`gazeprompt serve`) and the Python call.

The frames are those `gazeprompt export` draws on (gp.read_frames: gazeprompt's own decode). The
CLI path is export's cue (its sidecar, meta/gazeprompt_cues.json, holds every point as a
round-tripping double) drawn by `gazeprompt render`; export's own output is re-encoded video, so
it is compared within the codec's rounding. The proxy path is `gazeprompt serve` with the
recording upstream (openpi's codec and websockets). The Python path is gp.CueStream /
gp.draw_crosshair and gazeprompt.openpi.GazePromptPolicy."""

import json

import numpy as np
import pytest
from PIL import Image
from openpi_client.websocket_client_policy import WebsocketClientPolicy

import gazeprompt as gp
from gazeprompt.openpi import GazePromptPolicy
from conftest import cli
from serve_peers import Proxy, RecordingUpstream

N = 24


@pytest.fixture(scope="module")
def frames(sim_dataset):
    f = gp.read_frames(sim_dataset, 0)[:N]
    ts = gp.read_column(sim_dataset, 0, "timestamp")[:N, 0]
    return f, ts


def exported_points(sim_dataset, tmp_path, cue):
    out = tmp_path / cue
    cli("export", "--dataset", sim_dataset, "--out", out, "--cue", cue, "--quiet")
    side = json.loads((out / "meta" / "gazeprompt_cues.json").read_text())
    return out, [None if p is None else tuple(p) for p in side["episodes"][0]["points"][:N]]


def python_path(frames, ts, source):
    stream = gp.CueStream(source)
    stream.begin_episode(float(ts[0]))
    images, points = [], []
    for f, t in zip(frames, ts):
        img = f.copy()
        xy, _, _ = stream.step(img, float(t))
        images.append(img)
        points.append(xy)
    return images, points


@pytest.mark.parametrize("cue,source", [("current", gp.CurrentPositionCue), ("kalman-future", gp.KalmanFutureCue)])
def test_python_cues_are_exports(sim_dataset, tmp_path, frames, cue, source):
    f, ts = frames
    _, want = exported_points(sim_dataset, tmp_path, cue)
    _, got = python_path(f, ts, source())
    assert got == want  # exact doubles
    assert sum(p is not None for p in got) > N // 2


def test_cli_proxy_and_python_give_the_same_bytes(sim_dataset, tmp_path, frames):
    f, ts = frames
    out, points = exported_points(sim_dataset, tmp_path, "current")
    py_images, py_points = python_path(f, ts, gp.CurrentPositionCue())
    assert py_points == points

    # CLI: render draws export's points on the same frames.
    for k in range(0, N, 3):
        if points[k] is None:
            continue
        Image.fromarray(f[k]).save(tmp_path / "f.png")
        x, y = points[k]
        cli("render", "--image", tmp_path / "f.png", "--gaze", f"{x!r},{y!r}", "--out", tmp_path / "r.png")
        assert np.asarray(Image.open(tmp_path / "r.png").convert("RGB")).tobytes() == py_images[k].tobytes(), k

    # Export's own (re-encoded) frames: the crosshair where Python drew it, within codec rounding.
    exported = gp.read_frames(out, 0)[:N]
    ratios = []
    for k in range(N):
        if points[k] is None:
            continue
        drawn = py_images[k].astype(int) != f[k].astype(int)
        err_drawn = np.abs(exported[k].astype(int) - py_images[k].astype(int))[drawn].mean()
        err_undrawn = np.abs(exported[k].astype(int) - f[k].astype(int))[drawn].mean()
        ratios.append(err_drawn / err_undrawn)
    # Measured 0.23..0.55, mean 0.37 (h264 yuv420p halves the thin cyan lines' chroma resolution).
    assert np.mean(ratios) < 0.5 and max(ratios) < 0.75, ratios

    # Proxy and the in-process openpi wrapper, both in front of the recording upstream.
    up = RecordingUpstream()
    proxy = Proxy(up.url, "images/cam_high", cue="current", extra=("--layout", "hwc"))
    try:
        client = WebsocketClientPolicy(host=proxy.host, port=proxy.port)
        for k in range(N):
            reply = client.infer({"images": {"cam_high": f[k]}, "state": np.zeros(14, np.float32)})
            got = up.received[-1]["images"]["cam_high"]
            assert got.tobytes() == py_images[k].tobytes(), k
            want = None if points[k] is None else list(points[k])
            assert reply["gazeprompt"]["gaze"] == want, k
        wrapped = GazePromptPolicy(WebsocketClientPolicy(host="127.0.0.1", port=int(up.url.rsplit(":", 1)[1])),
                                   gp.CurrentPositionCue(), head_key="images/cam_high")
        for k in range(N):
            head = f[k].copy()
            obs = {"images": {"cam_high": head}, "state": np.zeros(14, np.float32)}
            reply = wrapped.infer(obs)
            assert up.received[-1]["images"]["cam_high"].tobytes() == py_images[k].tobytes(), k
            assert obs["images"]["cam_high"] is head and np.array_equal(head, f[k])  # the caller's array untouched
            assert reply["gazeprompt"]["gaze"] == (None if points[k] is None else list(points[k]))
    finally:
        assert proxy.close()
        up.close()
