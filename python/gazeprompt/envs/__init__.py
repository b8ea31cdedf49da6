"""The six sim tasks as Gymnasium environments: ``import gazeprompt.envs`` registers
``gazeprompt/T1-v0`` .. ``gazeprompt/T6-v0`` (the closed-loop world of ``gazeprompt rollout``,
sim/world.h, docs/closed-loop.md).

    import gymnasium as gym
    import gazeprompt.envs  # registers the ids
    env = gym.make("gazeprompt/T5-v0")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Observation: ``{"images": {"cam_high": uint8 (224, 224, 3), "cam_left_wrist", "cam_right_wrist":
uint8 (96, 128, 3)}, "state": float32 (14,), "instruction": str}``, the images HWC RGB (the
rollout client sends them CHW to openpi; transpose if your policy wants that).
Action: float32 (14,), the commanded joints in sim/robot.h's order (right arm first: waist,
shoulder, elbow, forearm_roll, wrist_angle, wrist_rotate in radians, gripper opening in [0, 1]).
Reward: the change of the task's progress (stages reached / stages), so an episode's return is
its final progress. ``terminated``: success held for the world's settle time (2 s);
``truncated``: the task's time limit (about twice a demonstration) without that.
``info``: ``success``, ``progress``, ``stage``, ``stages``, ``world_seed``, ``step``.

Seeds: ``reset(seed=s)`` draws the world's seed from the environment's generator in the
evaluation range (>= 2**31, never a training seed); ``options={"world_seed": n}`` picks it exactly
(e.g. ``gazeprompt.sim.episode_seed(2**31, "t1", e)`` is episode e of ``gazeprompt rollout``), and
``options={"instruction": text}`` one of the task's instructions. ``cue=`` (a
:class:`gazeprompt.CueSource`) draws its crosshair on ``cam_high`` in every observation, through
the same CueStream as export and serve, timed by the world's clock.
"""

from typing import Any, Dict, Optional

import numpy as np

import gymnasium as gym
from gymnasium import spaces

from .. import _core

TASKS = ("t1", "t2", "t3", "t4", "t5", "t6")
_CHARSET = "".join(chr(c) for c in range(32, 127))


def _action_bounds():
    low = np.full(14, -np.pi, dtype=np.float32)
    high = np.full(14, np.pi, dtype=np.float32)
    for g in (6, 13):  # grippers: normalised opening
        low[g], high[g] = 0.0, 1.0
    return low, high


class GazePromptEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, task: str = "t1", render_mode: Optional[str] = None, perturbations: str = "none",
                 head_size: int = 224, cue: Optional["_core.CueSource"] = None, episode_gap_s: float = 5.0):
        if task not in TASKS:
            raise _core.UserError(f"--tasks: unknown task '{task}', expected one of t1..t6")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise _core.UserError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.task, self.render_mode, self.perturbations, self.head_size = task, render_mode, perturbations, head_size
        self.cue, self._episode_gap_s = cue, episode_gap_s
        probe = _core.SimWorld(task, _core.sim.FIRST_EVAL_SEED, "", perturbations, head_size)
        images = probe.observe()["images"]
        self.observation_space = spaces.Dict({
            "images": spaces.Dict({k: spaces.Box(0, 255, v.shape, np.uint8) for k, v in images.items()}),
            "state": spaces.Box(-np.inf, np.inf, (14,), np.float32),
            "instruction": spaces.Text(max_length=128, min_length=0, charset=_CHARSET),
        })
        low, high = _action_bounds()
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self.world = None
        self._obs = None
        self._progress = 0.0
        self._stream = None

    def _observe(self) -> Dict[str, Any]:
        obs = self.world.observe()
        if self._stream is not None:
            self._stream.step(obs["images"]["cam_high"], self.world.time_s)
        self._obs = obs
        return obs

    def _info(self) -> Dict[str, Any]:
        w = self.world
        return {"success": w.success(), "progress": w.progress(), "stage": w.stages_reached,
                "stages": w.stages_total, "world_seed": w.seed, "step": w.steps}

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        options = options or {}
        world_seed = options.get("world_seed")
        if world_seed is None:
            world_seed = int(self.np_random.integers(_core.sim.FIRST_EVAL_SEED, 2**63))
        self.world = _core.SimWorld(self.task, int(world_seed), options.get("instruction", ""), self.perturbations,
                                    self.head_size)
        self._progress = self.world.progress()
        if self.cue is not None:
            self._stream = _core.CueStream(self.cue, self._episode_gap_s)
            self._stream.observe(0.0, self.world.instruction)
        return self._observe(), self._info()

    def step(self, action):
        if self.world is None:
            raise RuntimeError("step() before reset()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        self.world.step(a)
        progress = self.world.progress()
        reward = float(progress - self._progress)
        self._progress = progress
        done = self.world.done()
        terminated = bool(done and self.world.success())
        truncated = bool(done and not terminated)
        return self._observe(), reward, terminated, truncated, self._info()

    def render(self):
        if self.render_mode == "rgb_array" and self._obs is not None:
            return self._obs["images"]["cam_high"]
        return None


def register() -> None:
    """Registers gazeprompt/T1-v0 .. T6-v0 (idempotent; done on import)."""
    for t in TASKS:
        env_id = f"gazeprompt/{t.upper()}-v0"
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="gazeprompt.envs:GazePromptEnv", kwargs={"task": t},
                         disable_env_checker=False)


register()

__all__ = ["GazePromptEnv", "TASKS", "register"]
