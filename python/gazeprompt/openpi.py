"""openpi-client integration: draw the gaze cue on the head image in-process, in front of any
openpi ``BasePolicy`` (``WebsocketClientPolicy`` to a pi0 server, or a local one), instead of
running the ``gazeprompt serve`` proxy in between.

    from openpi_client.action_chunk_broker import ActionChunkBroker
    from openpi_client.websocket_client_policy import WebsocketClientPolicy
    import gazeprompt
    from gazeprompt.openpi import GazePromptPolicy

    prompted = GazePromptPolicy(WebsocketClientPolicy(host="127.0.0.1", port=8000),
                                gazeprompt.KalmanFutureCue(), head_key="images/cam_high")
    policy = ActionChunkBroker(prompted, action_horizon=10)   # the broker ABOVE the cue
    for step in range(n):
        obs = robot.observation()
        prompted.observe(obs)        # optional per-step hook: the cue sees every frame
        action = policy.infer(obs)["actions"]

Each ``infer`` is one request of the proxy (serve/processor.h), with the same rules because it
runs the same C++ (core's CueStream): the cue source gets ``obs["prompt"]`` as its instruction,
a new episode starts on the first request, when the prompt changes, after a gap longer than
``episode_gap_s``, and at ``reset()``; times are seconds on ``clock`` since the episode's start;
the crosshair is drawn into a copy of the head image (the caller's arrays are never written),
and the reply gets the proxy's ``"gazeprompt"`` key: ``{"cue", "gaze": [x, y] | None,
"confidence"}``.

Timing under ``ActionChunkBroker``: the broker calls the inner policy once per chunk
(every ``action_horizon`` steps), so without the hook the cue source sees only those frames: a
Kalman filter's velocity and the gaze predictor's 3-frame window then span ``action_horizon``
steps instead of one (as with ``gazeprompt rollout`` without ``--stream``). ``observe(obs)``
feeds every step's frame to the cue source; the next ``infer`` with that same observation
draws the cue already computed for it instead of computing it again.
"""

import time
from typing import Any, Callable, Dict, Optional

import numpy as np

from . import _core

try:
    from openpi_client.base_policy import BasePolicy as _Base
except ImportError:  # openpi-client is optional: GazePromptPolicy then wraps any object with infer()
    _Base = object


def _locate(obs: Dict[str, Any], key: str):
    """(container, key) of the head image: serve's --head-key rule, where a '/' is part of a key
    or separates nesting levels and at each level the longest matching key wins."""
    level, rest = obs, key
    while isinstance(level, dict):
        best = None
        for k in level:
            if isinstance(k, str) and (rest == k or rest.startswith(k + "/")) and (best is None or len(k) > len(best)):
                best = k
        if best is None:
            break
        if best == rest:
            return level, best
        level, rest = level[best], rest[len(best) + 1:]
    raise KeyError(f"head key {key!r}: not found in the observation (keys: {sorted(obs)})")


def _copy_path(obs: Dict[str, Any], key: str) -> Dict[str, Any]:
    """A copy of obs whose dicts along the head key's path are new (everything else shared)."""
    out = dict(obs)
    level, rest = out, key
    while True:
        best = max((k for k in level if isinstance(k, str) and (rest == k or rest.startswith(k + "/"))), key=len,
                   default=None)
        if best is None or best == rest or not isinstance(level[best], dict):
            return out
        level[best] = dict(level[best])
        level, rest = level[best], rest[len(best) + 1:]


class GazePromptPolicy(_Base):
    """An openpi policy that draws ``cue``'s crosshair on the head image before ``policy.infer``.

    policy:  any object with ``infer(obs) -> dict`` (openpi's BasePolicy); ``reset()`` and
             ``get_server_metadata()`` are forwarded when it has them.
    cue:     a :class:`gazeprompt.CueSource` (KalmanFutureCue, CurrentPositionCue, RandomCue,
             GazeCue, ...); this wrapper owns its episodes.
    head_key: where the head image is, as for ``gazeprompt serve --head-key``.
    layout:  "auto" (CHW iff shape[0] == 3, openpi's rule), "hwc" or "chw".
    """

    def __init__(self, policy, cue: "_core.CueSource", head_key: str = "images/cam_high", layout: str = "auto",
                 episode_gap_s: float = 5.0, style: Optional["_core.CrosshairStyle"] = None,
                 clock: Callable[[], float] = time.monotonic):
        if layout not in ("auto", "hwc", "chw"):
            raise _core.UserError(f"--layout: expected auto, hwc or chw, got '{layout}'")
        self.policy, self.cue, self.head_key, self.layout = policy, cue, head_key, layout
        self.episode_gap_s, self.style, self.clock = episode_gap_s, style, clock
        self.last = None  # the last request's "gazeprompt" record
        self._new_stream()

    def _new_stream(self):
        self._stream = _core.CueStream(self.cue, self.episode_gap_s, self.style)
        self._pending = None  # (head array, its HWC copy with the crosshair, record) from observe()

    def _head(self, obs):
        container, key = _locate(obs, self.head_key)
        image = np.asarray(container[key])
        if image.dtype != np.uint8 or image.ndim != 3:
            raise _core.UserError(f"'{self.head_key}': expected a uint8 image [H, W, 3] or [3, H, W], "
                                  f"got dtype {image.dtype} shape {image.shape}")
        chw = self.layout == "chw" or (self.layout == "auto" and image.shape[0] == 3)
        if (chw and image.shape[0] != 3) or (not chw and image.shape[2] != 3):
            raise _core.UserError(f"'{self.head_key}': shape {image.shape} is not {'CHW' if chw else 'HWC'} RGB")
        return container[key], chw

    def _cue(self, obs):
        """Computes the cue for obs's head image and draws it into a copy: (original, drawn copy in
        the original layout, record)."""
        original, chw = self._head(obs)
        image = np.asarray(original)
        hwc = np.array(image.transpose(1, 2, 0) if chw else image, dtype=np.uint8, order="C", copy=True)
        t = self.clock()
        prompt = obs.get("prompt")
        self._stream.observe(t, prompt if isinstance(prompt, str) else None)
        xy, confidence, drawn = self._stream.step(hwc, t)
        record = {"cue": self.cue.name, "gaze": [xy[0], xy[1]] if drawn else None, "confidence": confidence}
        out = np.ascontiguousarray(hwc.transpose(2, 0, 1)) if chw else hwc
        return original, out, record

    def observe(self, obs: Dict[str, Any]) -> Dict[str, Any]:
        """The per-step hook: runs the cue on this step's head image (so the cue source sees every
        frame) and keeps the result for the ``infer`` of the same observation. Returns the record."""
        self._pending = self._cue(obs)
        return self._pending[2]

    def infer(self, obs: Dict[str, Any]) -> Dict[str, Any]:
        original, _ = self._head(obs)
        if self._pending is not None and self._pending[0] is original:
            _, drawn, record = self._pending
        else:
            _, drawn, record = self._cue(obs)
        self._pending = None
        request = _copy_path(obs, self.head_key)
        container, key = _locate(request, self.head_key)
        container[key] = drawn
        result = self.policy.infer(request)
        self.last = record
        if isinstance(result, dict):
            result = dict(result)
            result["gazeprompt"] = record
        return result

    def reset(self) -> None:
        """A new episode for the cue, and the inner policy's reset()."""
        self._new_stream()
        if hasattr(self.policy, "reset"):
            self.policy.reset()

    def get_server_metadata(self) -> Dict:
        return self.policy.get_server_metadata() if hasattr(self.policy, "get_server_metadata") else {}


__all__ = ["GazePromptPolicy"]
