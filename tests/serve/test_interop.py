"""Interop: the real openpi-client (robot side) -> gazeprompt serve -> an upstream built from
openpi-client's codec and websockets, recording what it receives."""

import socket
import time

import numpy as np
import pytest
import websockets.sync.client
from openpi_client import msgpack_numpy
from openpi_client.websocket_client_policy import WebsocketClientPolicy

from serve_peers import METADATA, Proxy, RecordingUpstream

RNG = np.random.default_rng(7)


def droid_obs(prompt="pick up the cup"):
    return {
        "observation/exterior_image_1_left": RNG.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        "observation/wrist_image_left": RNG.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        "observation/joint_position": RNG.standard_normal(7).astype(np.float32),
        "observation/gripper_position": np.array([0.5], np.float32),
        "prompt": prompt,
    }


def aloha_obs(prompt="take the toast out"):
    return {
        "state": RNG.standard_normal(14).astype(np.float32),
        "images": {name: RNG.integers(0, 256, (3, 224, 224), dtype=np.uint8)
                   for name in ("cam_high", "cam_low", "cam_left_wrist", "cam_right_wrist")},
        "prompt": prompt,
    }


@pytest.fixture
def upstream():
    up = RecordingUpstream()
    yield up
    up.close()


def start_proxy(up, head_key, cue="random", extra=()):
    return Proxy(up.url, head_key, cue=cue, extra=("--seed", "11", *extra))


@pytest.fixture
def droid_proxy(upstream):
    p = start_proxy(upstream, "observation/exterior_image_1_left")
    yield p
    assert p.close(), "proxy died: " + p.stderr()


def check_crosshair(sent_hwc, got_hwc, gaze):
    """The head image changed only in a crosshair-shaped patch centred on `gaze`."""
    assert got_hwc.shape == sent_hwc.shape and got_hwc.dtype == np.uint8
    changed = np.any(got_hwc != sent_hwc, axis=2)
    ys, xs = np.nonzero(changed)
    assert 30 <= len(xs) <= 1000, len(xs)
    x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
    h, w = changed.shape
    assert x1 - x0 <= 30 and y1 - y0 <= 30, (x0, x1, y0, y1)
    if x0 > 0 and x1 < w:
        assert abs((x0 + x1) / 2 - gaze[0]) <= 1.5, (x0, x1, gaze)
    if y0 > 0 and y1 < h:
        assert abs((y0 + y1) / 2 - gaze[1]) <= 1.5, (y0, y1, gaze)
    # Changed pixels moved towards cyan (0, 255, 255).
    before = sent_hwc[changed].astype(float)
    after = got_hwc[changed].astype(float)
    assert (after[:, 1] - before[:, 1]).mean() > 20 and (after[:, 2] - before[:, 2]).mean() > 20
    assert (after[:, 0] - before[:, 0]).mean() < -20


def test_metadata_is_relayed(droid_proxy):
    client = WebsocketClientPolicy(host=droid_proxy.url)
    assert client.get_server_metadata() == METADATA


def test_empty_metadata_is_relayed():
    up = RecordingUpstream(metadata={})
    p = start_proxy(up, "observation/image")
    try:
        assert WebsocketClientPolicy(host=p.url).get_server_metadata() == {}
    finally:
        assert p.close()
        up.close()


def test_healthz(droid_proxy):
    assert droid_proxy.healthz() == (200, "OK\n")


def test_plain_http_gets_426_and_the_proxy_serves_on(droid_proxy):
    import http.client
    for method, path in (("GET", "/"), ("POST", "/infer"), ("GET", "/healthz/x")):
        conn = http.client.HTTPConnection(droid_proxy.host, droid_proxy.port, timeout=5)
        conn.request(method, path)
        r = conn.getresponse()
        assert r.status == 426 and "openpi websocket endpoint" in r.read().decode(), (method, path)
    assert droid_proxy.healthz() == (200, "OK\n")


def test_host_defaults_to_loopback(upstream):
    p = Proxy(upstream.url, "observation/exterior_image_1_left")
    try:
        assert p.host == "127.0.0.1"
    finally:
        assert p.close()


def test_droid_hwc_crosshair_and_passthrough(upstream, droid_proxy):
    client = WebsocketClientPolicy(host=droid_proxy.url)
    for step in range(3):
        obs = droid_obs()
        result = client.infer(obs)
        got = upstream.received[-1]
        sent_back = upstream.sent[-1]
        # Actions and the upstream's own keys come back unchanged.
        np.testing.assert_array_equal(result["actions"], sent_back["actions"])
        assert result["actions"].dtype == np.float32
        assert result["policy_timing"] == sent_back["policy_timing"]
        assert result["server_timing"] == sent_back["server_timing"]
        gp = result["gazeprompt"]
        assert gp["cue"] == "random"
        assert gp["confidence"] is None
        assert set(gp["timing_ms"]) == {"decode", "cue", "draw", "upstream", "total"}
        gaze = gp["gaze"]
        assert isinstance(gaze, list) and len(gaze) == 2
        assert 0 <= gaze[0] < 224 and 0 <= gaze[1] < 224
        check_crosshair(obs["observation/exterior_image_1_left"], got["observation/exterior_image_1_left"], gaze)
        # Everything else is byte-identical, dtype and shape included.
        for key in ("observation/wrist_image_left", "observation/joint_position", "observation/gripper_position"):
            assert got[key].dtype == obs[key].dtype and got[key].shape == obs[key].shape
            assert got[key].tobytes() == obs[key].tobytes()
        assert got["prompt"] == obs["prompt"]
        assert set(got) == set(obs)


def test_aloha_chw_nested_key(upstream):
    p = start_proxy(upstream, "images/cam_high")
    try:
        client = WebsocketClientPolicy(host=p.url)
        assert client.get_server_metadata() == METADATA
        obs = aloha_obs()
        result = client.infer(obs)
        got = upstream.received[-1]
        np.testing.assert_array_equal(result["actions"], upstream.sent[-1]["actions"])
        gaze = result["gazeprompt"]["gaze"]
        assert got["images"]["cam_high"].shape == (3, 224, 224)
        check_crosshair(obs["images"]["cam_high"].transpose(1, 2, 0), got["images"]["cam_high"].transpose(1, 2, 0), gaze)
        for cam in ("cam_low", "cam_left_wrist", "cam_right_wrist"):
            assert got["images"][cam].tobytes() == obs["images"][cam].tobytes()
        assert got["state"].tobytes() == obs["state"].tobytes()
    finally:
        assert p.close(), p.stderr()


def test_cue_none_is_transparent(upstream):
    p = start_proxy(upstream, "images/cam_high", cue="none")
    try:
        client = WebsocketClientPolicy(host=p.url)
        obs = aloha_obs()
        obs["count"] = np.int32(3)
        obs["scale"] = np.float32(0.25)
        result = client.infer(obs)
        got = upstream.received[-1]
        assert got["images"]["cam_high"].tobytes() == obs["images"]["cam_high"].tobytes()
        assert got["count"] == obs["count"] and got["count"].dtype == np.int32
        assert got["scale"] == obs["scale"] and got["scale"].dtype == np.float32
        assert result["gazeprompt"]["cue"] == "none"
        assert result["gazeprompt"]["gaze"] is None
    finally:
        assert p.close(), p.stderr()


def big_obs(prompt="fold the towel"):
    rng = np.random.default_rng(5)
    return {
        "images": {k: rng.integers(0, 256, (3, 480, 640), dtype=np.uint8) for k in ("cam_high", "cam_left_wrist")},
        "state": np.arange(14, dtype=np.float32),
        "prompt": prompt,
    }


@pytest.mark.parametrize("extra", [(), ("--store-and-forward",)], ids=["cut-through", "store-and-forward"])
def test_cue_none_forwards_fragmented_requests_byte_identical(upstream, extra):
    # Cut-through forwards a --cue none request while it arrives; the client here sends it as
    # 7 KB websocket fragments, so the proxy sees it in many reads.
    p = start_proxy(upstream, "images/cam_high", cue="none", extra=extra)
    try:
        obs = big_obs()
        payload = msgpack_numpy.packb(obs)
        with websockets.sync.client.connect(p.url, compression=None, max_size=None) as ws:
            msgpack_numpy.unpackb(ws.recv())
            for round_ in range(3):
                before = len(upstream.received)
                ws.send(iter([payload[i : i + 7000] for i in range(0, len(payload), 7000)]))
                reply = msgpack_numpy.unpackb(ws.recv(timeout=10))
                assert "actions" in reply and reply["gazeprompt"]["cue"] == "none"
                assert len(upstream.received) == before + 1
                got = upstream.received[-1]
                for k in ("cam_high", "cam_left_wrist"):
                    assert got["images"][k].tobytes() == obs["images"][k].tobytes(), (round_, k)
                assert got["prompt"] == obs["prompt"]
    finally:
        assert p.close(), p.stderr()


@pytest.mark.parametrize("extra", [(), ("--store-and-forward",)], ids=["cut-through", "store-and-forward"])
def test_cue_none_bad_large_request_never_reaches_upstream_whole(upstream, extra):
    p = start_proxy(upstream, "images/cam_high", cue="none", extra=extra)
    try:
        good = msgpack_numpy.packb(big_obs())
        for payload, needle in [(good[: len(good) - 1000], "truncated"), (good + b"\x00", "trailing")]:
            before = len(upstream.received)
            text, code = raw_exchange(p.url, payload)
            assert isinstance(text, str) and needle in text, text
            assert code == 1011
            assert len(upstream.received) == before, "the upstream answered a request that failed"
        assert p.healthz() == (200, "OK\n")
        assert "actions" in WebsocketClientPolicy(host=p.url).infer(big_obs())
    finally:
        assert p.close(), p.stderr()


def infer_error(url, obs):
    client = WebsocketClientPolicy(host=url)
    with pytest.raises(RuntimeError) as info:
        client.infer(obs)
    return str(info.value)


def raw_exchange(url, payload):
    """Sends one raw frame; returns (text error frame, close code)."""
    with websockets.sync.client.connect(url, compression=None, max_size=None) as ws:
        msgpack_numpy.unpackb(ws.recv())  # metadata
        ws.send(payload)
        text = ws.recv(timeout=10)
        with pytest.raises(websockets.ConnectionClosed) as info:
            ws.recv(timeout=10)
        return text, info.value.rcvd.code


@pytest.mark.parametrize(
    "mutate, needle",
    [
        (lambda o: o.pop("observation/exterior_image_1_left"), "'observation/exterior_image_1_left' not found"),
        (lambda o: o.__setitem__("observation/exterior_image_1_left", np.zeros((224, 224, 3), np.float32)),
         "'<f4' is not supported"),
        (lambda o: o.__setitem__("observation/exterior_image_1_left", np.zeros((224, 224, 4), np.uint8)),
         "shape (224, 224, 4)"),
        (lambda o: o.__setitem__("observation/exterior_image_1_left", np.zeros((224, 224), np.uint8)),
         "shape (224, 224)"),
    ],
)
def test_bad_observations_get_a_clear_error(upstream, droid_proxy, mutate, needle):
    obs = droid_obs()
    mutate(obs)
    message = infer_error(droid_proxy.url, obs)
    assert needle in message, message
    assert droid_proxy.healthz() == (200, "OK\n")
    # Others are still served.
    assert "actions" in WebsocketClientPolicy(host=droid_proxy.url).infer(droid_obs())


def test_malformed_truncated_and_text_frames_close_1011(droid_proxy):
    good = msgpack_numpy.packb(droid_obs())
    for payload, needle in [
        (b"\xc1garbage", "malformed msgpack"),
        (good[: len(good) // 2], "truncated"),
        (good + b"\x00", "trailing"),
        (b"\x93\x01\x02\x03", "expected a msgpack map"),
        ("a text frame", "text frame"),
    ]:
        text, code = raw_exchange(droid_proxy.url, payload)
        assert isinstance(text, str) and needle in text, text
        assert code == 1011
    assert droid_proxy.healthz() == (200, "OK\n")


def test_oversized_frame(upstream):
    p = start_proxy(upstream, "observation/exterior_image_1_left", extra=("--max-message-bytes", "100000"))
    try:
        message = infer_error(p.url, droid_obs())
        assert "exceeds --max-message-bytes 100000" in message, message
        small = {"observation/exterior_image_1_left": np.zeros((64, 64, 3), np.uint8), "prompt": "x"}
        assert "actions" in WebsocketClientPolicy(host=p.url).infer(small)
    finally:
        assert p.close(), p.stderr()


def test_upstream_error_is_relayed(upstream, droid_proxy):
    message = infer_error(droid_proxy.url, droid_obs(prompt="boom"))
    assert "upstream policy server error" in message and "upstream exploded on purpose" in message, message
    assert "actions" in WebsocketClientPolicy(host=droid_proxy.url).infer(droid_obs())


def test_upstream_drop(upstream, droid_proxy):
    message = infer_error(droid_proxy.url, droid_obs(prompt="drop"))
    assert "closed the connection" in message, message
    assert "actions" in WebsocketClientPolicy(host=droid_proxy.url).infer(droid_obs())


def test_upstream_stall_times_out(upstream):
    p = start_proxy(upstream, "observation/exterior_image_1_left", extra=("--upstream-timeout", "1"))
    try:
        message = infer_error(p.url, droid_obs(prompt="stall"))
        assert "did not reply within" in message, message
        assert "actions" in WebsocketClientPolicy(host=p.url).infer(droid_obs())
    finally:
        assert p.close(), p.stderr()


def test_unreachable_upstream_is_http_502():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        dead_port = s.getsockname()[1]
    p = Proxy(f"ws://127.0.0.1:{dead_port}", "observation/image", cue="none")
    try:
        with pytest.raises(websockets.InvalidStatus) as info:
            websockets.sync.client.connect(p.url, compression=None, max_size=None)
        assert info.value.response.status_code == 502
        assert b"cannot reach upstream" in info.value.response.body
        assert p.healthz() == (200, "OK\n")
    finally:
        assert p.close(), p.stderr()


def test_bad_arguments_fail_fast():
    import subprocess

    from serve_peers import gazeprompt_bin

    for args, needle in [
        (["--cue", "sparkles"], "unknown cue source 'sparkles'"),
        (["--upstream", "http://x:1"], "expected ws://HOST:PORT"),
        (["--layout", "diagonal"], "image layout 'diagonal'"),
    ]:
        opts = {"--upstream": "ws://127.0.0.1:1", "--head-key": "k", "--cue": "none", "--port": "0"}
        opts[args[0]] = args[1]
        cmd = [gazeprompt_bin(), "serve", *[x for kv in opts.items() for x in kv]]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=10)
        assert r.returncode != 0 and needle in r.stderr, (args, r.stderr)


def slow_upstream(seconds):
    """An upstream whose replies take `seconds` each (it blocks its own loop, as a busy policy does)."""
    def respond(obs):
        time.sleep(seconds)
        return RecordingUpstream.default_respond(obs)
    return RecordingUpstream(respond=respond)


def numbered_obs(i):
    return {"observation/image": np.full((32, 32, 3), i % 256, np.uint8),
            "state": np.array([float(i)], np.float32), "prompt": "x"}


def test_ping_is_answered_while_a_request_is_in_flight():
    up = slow_upstream(1.5)
    p = Proxy(up.url, "observation/image", cue="none")
    try:
        with websockets.sync.client.connect(p.url, compression=None, max_size=None) as ws:
            ws.recv()  # metadata
            ws.send(msgpack_numpy.packb(numbered_obs(3)))
            time.sleep(0.2)  # the request is at the upstream now
            sent = time.monotonic()
            assert ws.ping().wait(1.0), "no pong while the request was in flight"
            pong_s = time.monotonic() - sent
            reply = msgpack_numpy.unpackb(ws.recv(timeout=10))
            reply_s = time.monotonic() - sent
        assert pong_s < 0.5 and reply_s > 1.0, (pong_s, reply_s)
        assert reply["actions"][0][0] == 3.0
    finally:
        assert p.close(), p.stderr()
        up.close()


def test_pipelined_requests_queue_up_to_16_and_are_answered_in_order():
    up = slow_upstream(0.05)
    p = Proxy(up.url, "observation/image", cue="none")
    try:
        with websockets.sync.client.connect(p.url, compression=None, max_size=None) as ws:
            ws.recv()
            for i in range(17):  # one in flight + 16 queued
                ws.send(msgpack_numpy.packb(numbered_obs(i)))
            firsts = [msgpack_numpy.unpackb(ws.recv(timeout=10))["actions"][0][0] for _ in range(17)]
        assert firsts == [float(i) for i in range(17)]
        # One more than that, sent while the first is still at the upstream: a clear error, then 1011.
        up_slow = slow_upstream(1.0)
        q = Proxy(up_slow.url, "observation/image", cue="none")
        try:
            with websockets.sync.client.connect(q.url, compression=None, max_size=None) as ws:
                ws.recv()
                for i in range(18):
                    ws.send(msgpack_numpy.packb(numbered_obs(i)))
                messages = []
                with pytest.raises(websockets.ConnectionClosed) as closed:
                    while True:
                        messages.append(ws.recv(timeout=10))
            texts = [m for m in messages if isinstance(m, str)]
            assert texts and "more than 16 requests sent without waiting for replies" in texts[-1], messages
            assert closed.value.rcvd.code == 1011
            assert q.healthz() == (200, "OK\n")
        finally:
            assert q.close(), q.stderr()
            up_slow.close()
    finally:
        assert p.close(), p.stderr()
        up.close()


def random_gazes(url, n=5):
    client = WebsocketClientPolicy(host=url)
    return [tuple(client.infer(droid_obs())["gazeprompt"]["gaze"]) for _ in range(n)]


def test_connection_k_draws_with_seed_plus_k_and_threads_serve_concurrent_connections(upstream):
    key = "observation/exterior_image_1_left"
    p = Proxy(upstream.url, key, cue="random", extra=("--seed", "11", "--threads", "3"))
    try:
        first, second = random_gazes(p.url), random_gazes(p.url)
        # Three connections open at once, requests interleaved across them.
        clients = [WebsocketClientPolicy(host=p.url) for _ in range(3)]
        for _ in range(3):
            for c in clients:
                result = c.infer(droid_obs())
                assert result["gazeprompt"]["cue"] == "random" and "actions" in result
    finally:
        assert p.close(), p.stderr()
    q = Proxy(upstream.url, key, cue="random", extra=("--seed", "12"))
    try:
        assert random_gazes(q.url) == second
    finally:
        assert q.close(), q.stderr()
    assert first != second
