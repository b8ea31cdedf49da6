"""The core bindings: the crosshair against the CLI's `render` (byte for byte), heatmaps, the
position cue sources, their errors, zero-copy drawing, and the GIL released during C++ work."""

import math
import threading
import time

import numpy as np
import pytest
from PIL import Image

import gazeprompt as gp
from conftest import cli, cli_error


def noise(h=224, w=224, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


@pytest.mark.parametrize("xy", [(100.25, 37.5), (0.3, 223.9), (5.0, 5.0), (223.99, 0.01)])
def test_draw_crosshair_matches_cli_render(tmp_path, xy):
    img = noise()
    Image.fromarray(img).save(tmp_path / "in.png")
    cli("render", "--image", tmp_path / "in.png", "--gaze", f"{xy[0]!r},{xy[1]!r}", "--out", tmp_path / "out.png")
    want = np.asarray(Image.open(tmp_path / "out.png").convert("RGB"))
    got = img.copy()
    assert gp.draw_crosshair(got, xy) is True
    assert got.tobytes() == want.tobytes()
    assert not np.array_equal(got, img)


def test_draw_crosshair_in_place_on_views_and_outside():
    big = noise(300, 400)
    view = big[50:274, 100:324]  # a crop: row stride 1200 bytes, drawn in place (zero-copy)
    before = big.copy()
    assert gp.draw_crosshair(view, (112.0, 112.0))
    changed = np.argwhere((big != before).any(axis=2))
    assert changed.size and changed[:, 0].min() >= 50 and changed[:, 1].min() >= 100
    ref = before[50:274, 100:324].copy()
    gp.draw_crosshair(ref, (112.0, 112.0))
    assert np.array_equal(view, ref)
    img = noise()
    for xy in [(-1.0, 5.0), (224.0, 3.0), (math.nan, 3.0), (math.inf, 1.0)]:
        assert gp.draw_crosshair(img, xy) is False
    assert np.array_equal(img, noise())
    assert gp.draw_crosshair(img, np.array([10.5, 20.5], np.float32))  # any 2-sequence


def test_draw_crosshair_style():
    a, b = noise(), noise()
    s = gp.CrosshairStyle()
    s.opacity = 1.0
    s.color = (255, 0, 0)
    gp.draw_crosshair(a, (50.0, 60.0), s)
    gp.draw_crosshair(b, (50.0, 60.0))
    assert not np.array_equal(a, b)
    assert tuple(a[60, 50]) == (255, 0, 0)


def test_draw_crosshair_errors_name_the_problem():
    with pytest.raises(TypeError, match=r"writable uint8 array of shape \(H, W, 3\).*float32"):
        gp.draw_crosshair(np.zeros((8, 8, 3), np.float32), (1, 1))
    ro = noise()
    ro.flags.writeable = False
    with pytest.raises(TypeError, match="read-only"):
        gp.draw_crosshair(ro, (1, 1))
    with pytest.raises(ValueError, match=r"got shape \(8, 8, 4\)"):
        gp.draw_crosshair(np.zeros((8, 8, 4), np.uint8), (1, 1))
    with pytest.raises(ValueError, match="packed RGB"):
        gp.draw_crosshair(np.zeros((3, 8, 8), np.uint8).transpose(1, 2, 0), (1, 1))
    with pytest.raises(TypeError, match=r"xy: expected \(x, y\)"):
        gp.draw_crosshair(noise(), (1, 2, 3))
    bad = gp.CrosshairStyle()
    bad.opacity = 2.0
    with pytest.raises(gp.UserError):
        gp.draw_crosshair(noise(), (5, 5), bad)


def test_heatmaps():
    g = gp.gaussian_target((100.5, 40.5), 16.0)
    assert g.dtype == np.float32 and g.shape == (224, 224)
    assert abs(float(g.sum()) - 1.0) < 1e-4
    assert np.unravel_index(g.argmax(), g.shape) == (40, 100)
    x, y = gp.soft_argmax(g)
    assert abs(x - 100.5) < 1e-3 and abs(y - 40.5) < 1e-3
    assert 0.9 <= gp.heatmap_confidence(g, 16.0) <= 1.0
    assert gp.gaussian_target((3.0, 2.0), 1.0, 8, 4).shape == (4, 8)
    nan = np.full((4, 4), np.nan, np.float32)
    assert all(math.isnan(v) for v in gp.soft_argmax(nan))
    with pytest.raises(gp.UserError, match="sigma"):
        gp.gaussian_target((1.0, 1.0), -1.0)


def test_position_cues():
    frames = [noise(seed=i) for i in range(5)]
    r1, r2 = gp.RandomCue(7), gp.RandomCue(7)
    a = [r1.next(f, i / 15) for i, f in enumerate(frames)]
    b = [r2.next(f, i / 15) for i, f in enumerate(frames)]
    assert a == b and a[0] != a[1]
    xy, conf = a[0]
    assert isinstance(xy, tuple) and 0 <= xy[0] < 224 and 0 <= xy[1] < 224 and conf is None
    r1.reset()
    assert r1.next(frames[0], 0.0) != a[0]  # a new episode draws a new sequence
    assert r1.name == "random" and gp.KalmanFutureCue().name == "kalman-future"
    assert gp.CurrentPositionCue().name == "current" and gp.NoCue().next(frames[0], 0.0) == (None, None)
    # The current-position cue finds a coloured blob.
    img = np.full((224, 224, 3), 180, np.uint8)
    img[100:120, 60:80] = (255, 115, 20)  # the ball colour of core/blob.h
    cur = gp.CurrentPositionCue()
    cur.set_instruction("catch the ball")
    xy, _ = cur.next(img, 0.0)
    assert xy is not None and abs(xy[0] - 70) < 3 and abs(xy[1] - 110) < 3
    rec = gp.RecordedCue([(1.0, 2.0), None])
    assert rec.next(img, 0.0) == ((1.0, 2.0), None) and rec.next(img, 0.1) == (None, None)
    with pytest.raises(gp.UserError):
        rec.next(img, 0.2)
    # Non-packed frames are read through a copy, with the same result.
    chw = np.ascontiguousarray(frames[0].transpose(2, 0, 1))
    assert gp.CurrentPositionCue().next(chw.transpose(1, 2, 0), 0.0) == gp.CurrentPositionCue().next(frames[0], 0.0)
    with pytest.raises(ValueError, match=r"frame: expected a uint8 array of shape \(H, W, 3\)"):
        cur.next(np.zeros((4, 4), np.uint8), 0.0)


def test_torch_cpu_tensors_are_images_like_numpy_arrays():
    import torch
    frame = noise()
    t = torch.from_numpy(frame.copy())
    gp.draw_crosshair(t, (60.0, 70.0))  # in place, through DLPack
    ref = frame.copy()
    gp.draw_crosshair(ref, (60.0, 70.0))
    assert t.numpy().tobytes() == ref.tobytes()
    cue = gp.CurrentPositionCue()
    assert cue.next(torch.from_numpy(frame), 0.0) == gp.CurrentPositionCue().next(frame, 0.0)


def test_one_object_used_from_several_threads_gives_the_serial_results():
    """Objects holding C++ state serialise concurrent calls: four threads stepping one world
    (each step a GIL-free C++ call) leave it where the same number of serial steps would."""
    actions = np.linspace(-0.3, 0.3, 14).astype(np.float32)
    serial = gp.SimWorld("t6", 7)
    for _ in range(40):
        serial.step(actions)
    shared = gp.SimWorld("t6", 7)
    threads = [threading.Thread(target=lambda: [shared.step(actions) for _ in range(10)]) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert shared.steps == serial.steps == 40
    assert shared.state.tobytes() == serial.state.tobytes() and shared.describe() == serial.describe()


def test_cue_stream_draws_like_draw_crosshair():
    frame = noise()
    stream = gp.CueStream(gp.RecordedCue([(30.0, 40.0)]))
    assert stream.observe(0.0, "stack red bowls") is True
    drawn = frame.copy()
    assert stream.step(drawn, 0.0) == ((30.0, 40.0), None, True)
    ref = frame.copy()
    gp.draw_crosshair(ref, (30.0, 40.0))
    assert drawn.tobytes() == ref.tobytes()
    assert stream.instruction == "stack red bowls"


@pytest.mark.parametrize("call", ["crosshair_loop", "read_frames", "world_steps"])
def test_gil_is_released_during_cpp_work(call, sim_dataset):
    """Another Python thread runs while a long C++ call is in progress (it could not, were the GIL held)."""
    world = gp.SimWorld("t6", 2**31, head_size=4096)
    work = {
        "crosshair_loop": lambda: gp._core._bench_draw_crosshair(noise(), (50.0, 50.0), 20000),
        "read_frames": lambda: gp.read_frames(sim_dataset, 0),
        "world_steps": lambda: world.observe(),  # renders three views, the head at 4096 px
    }[call]
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    time.sleep(0.01)
    start = time.perf_counter()
    work()
    end = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    # Were the GIL held, the ticker could not run between start and end (at most one tick could
    # slip in before the call enters C++); how long the call takes on a given machine is no part
    # of the claim.
    assert len(during) >= 3, (call, end - start, len(during))


def test_user_error_messages_are_the_clis(tmp_path):
    missing = tmp_path / "nope"
    msg = cli_error("info", missing)
    with pytest.raises(gp.UserError) as e:
        gp.info(missing)
    assert str(e.value) == msg
    assert issubclass(gp.UserError, ValueError)
