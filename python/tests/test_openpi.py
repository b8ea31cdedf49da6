"""gazeprompt.openpi.GazePromptPolicy with the real openpi-client (WebsocketClientPolicy,
ActionChunkBroker) against real websocket servers speaking the openpi protocol: the recording
upstream (openpi's codec, what the server receives byte for byte) and `gazeprompt policy-serve
--policy expert` driving the Gymnasium environment to success."""

import pathlib
import re
import signal
import subprocess

import gymnasium as gym
import numpy as np
import pytest
from openpi_client.action_chunk_broker import ActionChunkBroker
from openpi_client.websocket_client_policy import WebsocketClientPolicy

import gazeprompt as gp
import gazeprompt.envs  # noqa: F401  (registers gazeprompt/T*-v0)
from gazeprompt.openpi import GazePromptPolicy
from conftest import BIN
from serve_peers import RecordingUpstream


class PolicyServe:
    def __init__(self, policy="expert", horizon=10):
        self.proc = subprocess.Popen([str(BIN), "policy-serve", "--policy", policy, "--port", "0", "--horizon",
                                      str(horizon)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"listening on ws://([\d.]+):(\d+)", line)
        if not m:
            self.proc.kill()
            raise RuntimeError(f"policy-serve did not start: {line!r} {self.proc.stderr.read()}")
        self.host, self.port = m.group(1), int(m.group(2))

    def close(self):
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(10)


@pytest.fixture
def upstream():
    up = RecordingUpstream()
    yield up
    up.close()


def port_of(up):
    return int(up.url.rsplit(":", 1)[1])


def aloha(head_chw, step, prompt="insert the toilet paper roll onto the spindle"):
    rng = np.random.default_rng(step)
    return {"images": {"cam_high": head_chw, "cam_left_wrist": rng.integers(0, 256, (3, 96, 128), dtype=np.uint8)},
            "state": rng.standard_normal(14).astype(np.float32), "prompt": prompt}


def test_draws_on_the_head_image_only(upstream):
    points = [(20.0 + 3 * k, 30.0 + 2 * k) for k in range(6)]
    policy = GazePromptPolicy(WebsocketClientPolicy(host="127.0.0.1", port=port_of(upstream)), gp.RecordedCue(points))
    assert policy.get_server_metadata() == upstream.metadata
    rng = np.random.default_rng(0)
    for k in range(6):
        head = rng.integers(0, 256, (3, 224, 224), dtype=np.uint8)  # CHW, as openpi's ALOHA clients send
        obs = aloha(head, k)
        before = head.copy()
        reply = policy.infer(obs)
        got = upstream.received[-1]
        want = np.ascontiguousarray(head.transpose(1, 2, 0))
        gp.draw_crosshair(want, points[k])
        assert got["images"]["cam_high"].shape == (3, 224, 224)
        assert got["images"]["cam_high"].transpose(1, 2, 0).tobytes() == want.tobytes()
        assert got["images"]["cam_left_wrist"].tobytes() == obs["images"]["cam_left_wrist"].tobytes()
        assert got["state"].tobytes() == obs["state"].tobytes() and got["prompt"] == obs["prompt"]
        assert np.array_equal(head, before)  # the caller's arrays are not written
        np.testing.assert_array_equal(reply["actions"], upstream.sent[-1]["actions"])
        assert reply["gazeprompt"] == {"cue": "gaze", "gaze": list(points[k]), "confidence": None}


def test_errors(upstream):
    policy = GazePromptPolicy(WebsocketClientPolicy(host="127.0.0.1", port=port_of(upstream)), gp.NoCue(),
                              head_key="images/cam_nope")
    with pytest.raises(KeyError, match="cam_nope"):
        policy.infer(aloha(np.zeros((3, 8, 8), np.uint8), 0))
    policy = GazePromptPolicy(WebsocketClientPolicy(host="127.0.0.1", port=port_of(upstream)), gp.NoCue())
    with pytest.raises(gp.UserError, match="expected a uint8 image"):
        policy.infer(aloha(np.zeros((3, 8, 8), np.float32), 0))
    with pytest.raises(gp.UserError, match="--layout"):
        GazePromptPolicy(None, gp.NoCue(), layout="nchw")


def closed_loop(env, inner, cue, use_hook, replan=5, seed=3):
    """One episode of env through GazePromptPolicy under ActionChunkBroker; returns
    (terminated, info, gaze drawn per step)."""
    wrapped = GazePromptPolicy(inner, cue, head_key="images/cam_high")
    broker = ActionChunkBroker(wrapped, action_horizon=replan)
    obs, info = env.reset(seed=seed)
    drawn = []
    for _ in range(env.unwrapped.world.time_limit_steps):
        request = {"images": {k: np.ascontiguousarray(v.transpose(2, 0, 1)) for k, v in obs["images"].items()},
                   "state": obs["state"], "prompt": obs["instruction"],
                   "sim_oracle": {"task": env.unwrapped.task, "seed": info["world_seed"], "step": info["step"],
                                  "fps": 15}}
        if use_hook:
            wrapped.observe(request)
        action = broker.infer(request)["actions"]
        drawn.append(wrapped.last["gaze"])
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return terminated, info, drawn


def test_closed_loop_with_policy_serve_and_the_chunk_broker():
    server = PolicyServe("expert", horizon=10)
    try:
        env = gym.make("gazeprompt/T5-v0")
        inner = WebsocketClientPolicy(host=server.host, port=server.port)
        terminated, info, _ = closed_loop(env, inner, gp.CurrentPositionCue(), use_hook=True)
        assert terminated and info["success"] and info["progress"] == 1.0, info
        # Cue timing under the broker: a recorded cue returns its k-th point on its k-th next(), so
        # the drawn points show how many frames the cue source saw.
        points = [(float(k % 200) + 0.5, 100.5) for k in range(2000)]
        _, _, without = closed_loop(env, inner, gp.RecordedCue(points), use_hook=False)
        _, _, with_hook = closed_loop(env, inner, gp.RecordedCue(points), use_hook=True)
        assert [p[0] for p in without[:12]] == [0.5] * 5 + [1.5] * 5 + [2.5] * 2  # once per chunk
        assert [p[0] for p in with_hook[:12]] == [0.5, 0.5, 0.5, 0.5, 0.5, 5.5, 5.5, 5.5, 5.5, 5.5, 10.5, 10.5]
    finally:
        server.close()
