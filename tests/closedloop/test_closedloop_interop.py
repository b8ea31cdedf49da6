"""Interop for the closed loop: the real openpi-client against `gazeprompt policy-serve`, the
`gazeprompt rollout` client against a policy server built from openpi-client's own codec, and
the whole deployment chain rollout -> `gazeprompt serve` -> policy-serve -> `gazeprompt stats`."""

import csv
import http.client
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile

import numpy as np
import pytest
import websockets.sync.client
from openpi_client import msgpack_numpy
from openpi_client.websocket_client_policy import WebsocketClientPolicy

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "serve"))
from serve_peers import Proxy, RecordingUpstream, gazeprompt_bin  # noqa: E402


class PolicyServe:
    def __init__(self, policy, horizon=10):
        self.proc = subprocess.Popen(
            [gazeprompt_bin(), "policy-serve", "--policy", policy, "--port", "0", "--horizon", str(horizon)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"listening on ws://([\d.]+):(\d+)", line)
        if not m:
            self.proc.kill()
            raise RuntimeError(f"policy-serve did not start: {line!r} {self.proc.stderr.read()}")
        self.host, self.port = m.group(1), int(m.group(2))
        self.url = f"ws://{self.host}:{self.port}"

    def close(self):
        alive = self.proc.poll() is None
        if alive:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(10)
        return alive


def aloha_obs(state):
    rng = np.random.default_rng(3)
    return {
        "state": state,
        "images": {"cam_high": rng.integers(0, 256, (3, 224, 224), dtype=np.uint8),
                   "cam_left_wrist": rng.integers(0, 256, (3, 96, 128), dtype=np.uint8),
                   "cam_right_wrist": rng.integers(0, 256, (3, 96, 128), dtype=np.uint8)},
        "prompt": "insert the toilet paper roll onto the spindle",
    }


def test_openpi_client_talks_to_policy_serve():
    server = PolicyServe("zero", horizon=7)
    try:
        conn = http.client.HTTPConnection(server.host, server.port, timeout=5)
        conn.request("GET", "/healthz")
        r = conn.getresponse()
        assert (r.status, r.read().decode()) == (200, "OK\n")
        client = WebsocketClientPolicy(host=server.url)
        assert client.get_server_metadata()["policy"] == "zero"
        state = np.linspace(-1, 1, 14).astype(np.float32)
        out = client.infer(aloha_obs(state))
        assert out["actions"].shape == (7, 14)
        assert out["actions"].dtype == np.float32
        np.testing.assert_array_equal(out["actions"], np.tile(state, (7, 1)))
        assert "infer_ms" in out["server_timing"]
        # A malformed request ends only that connection: text frame, then close 1011.
        with websockets.sync.client.connect(server.url, compression=None, max_size=None) as ws:
            ws.recv()  # metadata
            ws.send(b"\xc1 not msgpack")
            reply = ws.recv()
            assert isinstance(reply, str) and "request" in reply
            with pytest.raises(websockets.ConnectionClosed) as closed:
                ws.recv()
            assert closed.value.rcvd.code == 1011
        # The expert without its out-of-band key names what is missing.
        expert = PolicyServe("expert")
        try:
            with pytest.raises(RuntimeError, match="sim_oracle"):
                WebsocketClientPolicy(host=expert.url).infer(aloha_obs(state))
        finally:
            assert expert.close()
        out = WebsocketClientPolicy(host=server.url).infer(aloha_obs(state))  # still serving
        assert out["actions"].shape == (7, 14)
    finally:
        assert server.close(), "policy-serve died"


def test_rollout_sends_what_openpi_aloha_expects(tmp_path):
    def respond(obs):
        return {"actions": np.tile(np.asarray(obs["state"], np.float32)[None, :], (50, 1)),
                "policy_timing": {"infer_ms": 0.1}, "server_timing": {"infer_ms": 0.2}}

    up = RecordingUpstream(respond=respond)
    try:
        res = subprocess.run([gazeprompt_bin(), "rollout", "--server", up.url, "--tasks", "t5", "--episodes", "1",
                              "--out", str(tmp_path / "r"), "--replan", "25", "--method", "hold"],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        assert len(up.received) == 8  # ceil(195 steps (t5's 13 s limit) / 25)
        obs = up.received[0]
        assert set(obs) == {"images", "state", "prompt", "sim_oracle"}
        assert obs["images"]["cam_high"].shape == (3, 224, 224) and obs["images"]["cam_high"].dtype == np.uint8
        assert obs["images"]["cam_left_wrist"].shape == (3, 96, 128)
        assert obs["state"].shape == (14,) and obs["state"].dtype == np.float32
        assert obs["prompt"] == "insert the toilet paper roll onto the spindle"
        assert obs["sim_oracle"]["task"] == "t5" and obs["sim_oracle"]["step"] == 0
        assert [o["sim_oracle"]["step"] for o in up.received] == list(range(0, 195, 25))
        with open(tmp_path / "r" / "rollouts.csv") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == 1 and rows[0]["success"] == "0" and rows[0]["error"] == ""
        # HWC for servers that want it.
        up.received.clear()
        res = subprocess.run([gazeprompt_bin(), "rollout", "--server", up.url, "--tasks", "t6", "--episodes", "1",
                              "--out", str(tmp_path / "h"), "--replan", "50", "--image-layout", "hwc"],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        assert up.received[0]["images"]["cam_high"].shape == (224, 224, 3)
    finally:
        up.close()


def test_deployment_chain_feeds_stats(tmp_path):
    policy = PolicyServe("expert")
    proxy = Proxy(policy.url, "images/cam_high", cue="none")
    try:
        out = tmp_path / "rollouts"
        res = subprocess.run([gazeprompt_bin(), "rollout", "--server", proxy.url, "--tasks", "t5,t6",
                              "--episodes", "2", "--out", str(out), "--method", "expert", "--video"],
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stdout + res.stderr
        assert "4 episodes run (4 successes, 0 errors)" in res.stdout
        assert sorted(p.name for p in (out / "videos").iterdir()) == ["t5_0.mp4", "t5_1.mp4", "t6_0.mp4", "t6_1.mp4"]
        stats = subprocess.run([gazeprompt_bin(), "stats", "--rollouts", str(out / "rollouts.csv"), "--json"],
                               capture_output=True, text=True, timeout=60)
        assert stats.returncode == 0, stats.stderr
        rates = {(r["method"], r["task"]): r for r in json.loads(stats.stdout)["rates"]}
        for task in ("t5", "t6"):
            assert (rates[("expert", task)]["n"], rates[("expert", task)]["successes"]) == (2, 2)
        assert rates[("expert", "pooled")]["n"] == 4
        # Rerun: everything is there, nothing is sent again.
        res = subprocess.run([gazeprompt_bin(), "rollout", "--server", proxy.url, "--tasks", "t5,t6",
                              "--episodes", "2", "--out", str(out), "--method", "expert"],
                             capture_output=True, text=True, timeout=60)
        assert "0 episodes run" in res.stdout and "4 already in" in res.stdout
    finally:
        assert proxy.close(), "gazeprompt serve died"
        assert policy.close(), "policy-serve died"


def test_oracle_gaze_draws_the_operators_recorded_gaze(tmp_path):
    """`rollout --oracle-gaze` draws the crosshair at the gaze `sim` records for the same episode
    seed (held at its last sample after the plan ends): the head image of each request differs
    from a plain rollout's only in a crosshair centred there."""
    import pyarrow.parquet as pq

    sim = tmp_path / "sim"
    subprocess.run([gazeprompt_bin(), "sim", "--out", str(sim), "--tasks", "t6", "--episodes-per-task", "1",
                    "--seed", "999", "--quiet"], check=True, capture_output=True, timeout=120)
    table = pq.read_table(next((sim / "data").rglob("*.parquet"))).to_pandas()
    gaze = np.stack(table["observation.gaze"].to_numpy())
    valid = table["observation.gaze_valid"].to_numpy().astype(bool)

    def hold(obs):
        return {"actions": np.tile(np.asarray(obs["state"], np.float32)[None, :], (50, 1))}

    received = {}
    for name, extra in (("plain", []), ("oracle", ["--oracle-gaze"])):
        up = RecordingUpstream(respond=hold)
        try:
            res = subprocess.run([gazeprompt_bin(), "rollout", "--server", up.url, "--tasks", "t6", "--episodes", "1",
                                  "--seed", "999", "--allow-training-seeds", "--replan", "25",
                                  "--out", str(tmp_path / name), *extra],
                                 capture_output=True, text=True, timeout=120)
            assert res.returncode == 0, res.stderr
            received[name] = list(up.received)
        finally:
            up.close()
    assert len(received["oracle"]) == len(received["plain"]) > len(gaze) // 25 + 1  # the plan ends mid-episode
    last = int(np.nonzero(valid)[0][-1])
    checked = 0
    for plain, oracle in zip(received["plain"], received["oracle"]):
        step = oracle["sim_oracle"]["step"]
        k = min(step, last)
        if not valid[k]:
            continue
        a = plain["images"]["cam_high"].transpose(1, 2, 0).astype(int)
        b = oracle["images"]["cam_high"].transpose(1, 2, 0).astype(int)
        ys, xs = np.nonzero(np.any(a != b, axis=2))
        assert 30 <= len(xs) <= 1000, (step, len(xs))
        centre = ((xs.min() + xs.max() + 1) / 2, (ys.min() + ys.max() + 1) / 2)
        # the bounding box is whole pixels: its centre is within 1 px of the true centre unless clipped
        if 13 <= gaze[k][0] <= 224 - 13 and 13 <= gaze[k][1] <= 224 - 13:
            assert abs(centre[0] - gaze[k][0]) <= 1.0 and abs(centre[1] - gaze[k][1]) <= 1.0, (step, centre, gaze[k])
            checked += 1
        assert (b[ys, xs, 1] >= a[ys, xs, 1]).all() and (b[ys, xs, 2] >= a[ys, xs, 2]).all()  # blended towards cyan
    assert checked >= 3
