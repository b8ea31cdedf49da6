"""Peers for the `gazeprompt serve` tests.

RecordingUpstream: an openpi-style policy server built from openpi-client's own codec
(openpi_client.msgpack_numpy) and `websockets`, the way openpi's WebsocketPolicyServer does it
(metadata frame on connect, request/response, errors as a text frame + close 1011). It records
what it receives. Special prompts drive failure modes: "stall" (never replies), "drop" (closes
the connection), "boom" (raises, so the traceback goes back as a text frame).

Proxy: runs the built `gazeprompt serve` on a free port and stops it.
"""

import asyncio
import http.client
import os
import pathlib
import re
import signal
import subprocess
import tempfile
import threading
import time
import traceback

import numpy as np
import websockets
import websockets.asyncio.server
from openpi_client import msgpack_numpy

METADATA = {"reset_pose": [0, -1.5, 1.5, 0, 0, 0]}


def gazeprompt_bin():
    return str(pathlib.Path(os.environ.get("GP_BIN_DIR", "build/bin")) / "gazeprompt")


class RecordingUpstream:
    def __init__(self, metadata=None, respond=None, record=True):
        self.metadata = METADATA if metadata is None else metadata
        self.respond = respond or self.default_respond
        self.record = record
        self.received = []  # observations as decoded by openpi's codec
        self.sent = []  # responses as sent
        self.errors = []  # exceptions raised by `respond` (for load tests)
        self.connections = 0
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        self._ready.wait(10)
        self.url = f"ws://127.0.0.1:{self.port}"

    @staticmethod
    def default_respond(obs):
        state = np.asarray(obs.get("state", np.zeros(1, np.float32)), dtype=np.float32)
        actions = np.tile(state[None, :], (50, 1)) + np.arange(50, dtype=np.float32)[:, None]
        return {"actions": actions, "policy_timing": {"infer_ms": 1.5}, "server_timing": {"infer_ms": 2.0}}

    def _run(self):
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._serve())

    async def _serve(self):
        packer = msgpack_numpy.Packer()

        async def handler(ws):
            with self._lock:
                self.connections += 1
            await ws.send(packer.pack(self.metadata))
            while True:
                try:
                    message = await ws.recv()
                except websockets.ConnectionClosed:
                    break
                try:
                    obs = msgpack_numpy.unpackb(message)
                    prompt = obs.get("prompt")
                    if prompt == "stall":
                        await asyncio.sleep(3600)
                    if prompt == "drop":
                        await ws.close()
                        break
                    if prompt == "boom":
                        raise ValueError("upstream exploded on purpose")
                    response = self.respond(obs)
                    if self.record:
                        with self._lock:
                            self.received.append(obs)
                            self.sent.append(response)
                    await ws.send(packer.pack(response))
                except websockets.ConnectionClosed:
                    break
                except Exception:
                    with self._lock:
                        self.errors.append(traceback.format_exc())
                    await ws.send(traceback.format_exc())
                    await ws.close(code=1011, reason="Internal server error. Traceback included in previous frame.")
                    break

        async with websockets.asyncio.server.serve(
            handler, "127.0.0.1", 0, compression=None, max_size=None
        ) as server:
            self.port = server.sockets[0].getsockname()[1]
            self._stop = asyncio.Event()
            self._ready.set()
            await self._stop.wait()

    def close(self):
        self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)


class Proxy:
    def __init__(self, upstream_url, head_key, cue="none", extra=()):
        self.log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
        cmd = [gazeprompt_bin(), "serve", "--upstream", upstream_url, "--head-key", head_key, "--port", "0",
               "--cue", cue, *extra]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.log, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"listening on ws://([\d.]+):(\d+)", line)
        if not m:
            self.proc.kill()
            raise RuntimeError(f"proxy did not start: {line!r} {pathlib.Path(self.log.name).read_text()}")
        self.host, self.port = m.group(1), int(m.group(2))
        self.url = f"ws://{self.host}:{self.port}"

    def healthz(self):
        conn = http.client.HTTPConnection(self.host, self.port, timeout=5)
        conn.request("GET", "/healthz")
        r = conn.getresponse()
        return r.status, r.read().decode()

    def stderr(self):
        self.log.flush()
        return pathlib.Path(self.log.name).read_text()

    def close(self):
        alive = self.proc.poll() is None
        if alive:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        os.unlink(self.log.name)
        return alive  # False: it had died on its own


def wait_until(cond, timeout=5.0):
    end = time.time() + timeout
    while time.time() < end:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


def run_load(clients, requests, soak_frames):
    """`clients` openpi clients x `requests` each (three 224x224x3 images) through the proxy,
    with `soak_frames` malformed/truncated frames from other connections mixed in. Returns a
    report dict; the caller asserts on it."""
    import collections
    import hashlib

    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    seen = collections.Counter()
    seen_lock = threading.Lock()
    digest_errors = []

    def respond(obs):
        state = obs["observation/state"]
        digest = hashlib.sha1(obs["observation/wrist_image_left"].tobytes() + obs["observation/extra_image"].tobytes())
        if digest.hexdigest() != obs["digest"]:
            digest_errors.append((float(state[0]), float(state[1])))
        with seen_lock:
            seen[(int(state[0]), int(state[1]))] += 1
        return {"actions": np.tile(state[None, :], (10, 1)), "policy_timing": {"infer_ms": 0.0}}

    up = RecordingUpstream(respond=respond, record=False)
    proxy = Proxy(up.url, "observation/exterior_image_1_left", cue="random", extra=("--seed", "5"))
    mismatched, failures = [], []
    replies = collections.Counter()

    def client_main(cid):
        rng = np.random.default_rng(cid)
        head, wrist, extra = (rng.integers(0, 256, (224, 224, 3), dtype=np.uint8) for _ in range(3))
        try:
            client = WebsocketClientPolicy(host=proxy.url)
            for seq in range(requests):
                wrist[0, 0, 0] = seq % 256
                extra[1, 1, 1] = (seq * 7) % 256
                obs = {
                    "observation/exterior_image_1_left": head,
                    "observation/wrist_image_left": wrist,
                    "observation/extra_image": extra,
                    "observation/state": np.array([cid, seq], np.float32),
                    "digest": hashlib.sha1(wrist.tobytes() + extra.tobytes()).hexdigest(),
                    "prompt": "load",
                }
                result = client.infer(obs)
                got = tuple(int(v) for v in result["actions"][0])
                with seen_lock:
                    replies[(cid, seq)] += 1
                if got != (cid, seq) or result["gazeprompt"]["gaze"] is None:
                    mismatched.append(((cid, seq), got))
        except Exception as e:  # noqa: BLE001 - reported below
            failures.append((cid, repr(e)))

    bad_outcomes = []

    def soak_main():
        rng = np.random.default_rng(99)
        good = msgpack_numpy.packb({"observation/exterior_image_1_left": np.zeros((224, 224, 3), np.uint8),
                                    "observation/state": np.zeros(2, np.float32), "prompt": "x"})
        for i in range(soak_frames):
            kind = i % 4
            if kind == 0:
                payload = good[: int(rng.integers(1, len(good)))]
            elif kind == 1:
                payload = rng.integers(0, 256, int(rng.integers(1, 4096)), dtype=np.uint8).tobytes()
            elif kind == 2:
                payload = msgpack_numpy.packb({"observation/exterior_image_1_left": np.zeros((5, 5), np.uint8)})
            else:
                payload = "not msgpack"
            try:
                with websockets.sync.client.connect(proxy.url, compression=None, max_size=None) as ws:
                    ws.recv(timeout=10)
                    ws.send(payload)
                    text = ws.recv(timeout=10)
                    try:
                        ws.recv(timeout=10)
                        bad_outcomes.append((i, "no close"))
                    except websockets.ConnectionClosed as closed:
                        if closed.rcvd is None or closed.rcvd.code != 1011:
                            bad_outcomes.append((i, "close code", closed.rcvd))
                    if not isinstance(text, str):
                        bad_outcomes.append((i, "binary reply to a bad frame"))
            except Exception as e:  # noqa: BLE001
                bad_outcomes.append((i, repr(e)))

    t0 = time.time()
    threads = [threading.Thread(target=client_main, args=(c,)) for c in range(clients)]
    threads.append(threading.Thread(target=soak_main))
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.time() - t0
    health = proxy.healthz()
    after = WebsocketClientPolicy(host=proxy.url).infer(
        {"observation/exterior_image_1_left": np.zeros((224, 224, 3), np.uint8),
         "observation/wrist_image_left": np.zeros((1, 1, 3), np.uint8),
         "observation/extra_image": np.zeros((1, 1, 3), np.uint8),
         "observation/state": np.array([-1, -1], np.float32),
         "digest": hashlib.sha1(b"\x00" * 6).hexdigest()})
    alive = proxy.close()
    up.close()
    expected = {(c, s) for c in range(clients) for s in range(requests)}
    return {
        "elapsed_s": elapsed,
        "failures": failures,
        "mismatched": mismatched,
        "lost": sorted(expected - set(replies)),
        "duplicated_replies": [k for k, n in replies.items() if n != 1],
        "duplicated_upstream": [k for k, n in seen.items() if n != 1],
        "upstream_total": sum(seen.values()),
        "digest_errors": digest_errors,
        "soak_bad": bad_outcomes,
        "health": health,
        "after_ok": tuple(int(v) for v in after["actions"][0]) == (-1, -1),
        "alive": alive,
    }


def assert_clean(report, clients, requests):
    assert report["failures"] == []
    assert report["mismatched"] == []
    assert report["lost"] == []
    assert report["duplicated_replies"] == []
    assert report["duplicated_upstream"] == []
    assert report["upstream_total"] == clients * requests + 1
    assert report["digest_errors"] == []
    assert report["soak_bad"] == []
    assert report["health"] == (200, "OK\n")
    assert report["after_ok"]
    assert report["alive"]
