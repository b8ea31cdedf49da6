"""Type stubs of gazeprompt._core, the nanobind extension (python/ext). Images are uint8 numpy
arrays (H, W, 3), RGB; points are (x, y) float tuples in the image's pixels; heatmaps float32."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import sim as sim
from . import stats as stats

__version__: str
git_commit: str

Point = Tuple[float, float]
PathLike = Union[str, os.PathLike]
ImageU8 = npt.NDArray[np.uint8]

class UserError(ValueError):
    """Bad input (a file, an argument, a value); the message is the CLI's."""

class CrosshairStyle:
    """The crosshair's geometry (fractions of the image width), colour and opacity; default = the paper's."""
    half_arm: float
    arm_thickness: float
    ring_radius: float
    ring_thickness: float
    color: Tuple[int, int, int]
    opacity: float
    def __init__(self) -> None: ...

def draw_crosshair(image: ImageU8, xy: Sequence[float], style: Optional[CrosshairStyle] = None) -> bool:
    """Draws the crosshair centred at xy into image (writable, packed RGB pixels), in place.
    False, image untouched, when xy is not finite or outside the image."""

def gaussian_target(center: Tuple[float, float], sigma: float = 16.0, width: int = 224,
                    height: int = 224) -> npt.NDArray[np.float32]:
    """Normalised Gaussian (sum 1) of sigma cells at center (grid coordinates), (height, width)."""

def soft_argmax(probs: npt.NDArray[np.float32]) -> Point:
    """3x3 soft-argmax of a (H, W) probability map in grid coordinates; (nan, nan) if nothing is finite."""

def heatmap_confidence(probs: npt.NDArray[np.float32], sigma: float = 16.0) -> float:
    """3x3 peak mass relative to a perfect prediction of a sigma-cell target, in [0, 1]."""

class CueSource:
    """Where to draw the crosshair on each frame of an episode (core/cue.h). Stateful."""
    @property
    def name(self) -> str: ...
    def next(self, frame: ImageU8, t: float) -> Tuple[Optional[Point], Optional[float]]:
        """(xy or None, confidence or None) for frame seen t seconds after the episode's start."""
    def reset(self) -> None:
        """Starts a new episode."""
    def set_instruction(self, instruction: str) -> None:
        """The task instruction for the following next() calls."""

class KalmanFutureCue(CueSource):
    def __init__(self, horizon_s: float = 0.541) -> None: ...

class CurrentPositionCue(CueSource):
    def __init__(self) -> None: ...

class RandomCue(CueSource):
    def __init__(self, seed: int = 0) -> None: ...

class NoCue(CueSource):
    def __init__(self) -> None: ...

class RecordedCue(CueSource):
    def __init__(self, points: Sequence[Optional[Tuple[float, float]]], fps: float = 0.0) -> None: ...

class GazeStep:
    """One streaming step's result."""
    @property
    def gaze(self) -> Point: ...
    @property
    def raw(self) -> Point: ...
    @property
    def confidence(self) -> float: ...
    @property
    def peak_mass(self) -> float: ...
    @property
    def step_index(self) -> int: ...
    @property
    def timings(self) -> Dict[str, float]:
        """{'encode_ms', 'fuse_ms', 'readout_ms'}"""

class GazeCue(CueSource):
    """The predicted-gaze cue of a trained run; cues below min_confidence carry no point."""
    def __init__(self, run_dir: PathLike, device: str = "cpu", bf16: bool = True,
                 ema_alpha: Optional[float] = None, min_confidence: float = 0.0) -> None: ...
    @property
    def last_step(self) -> GazeStep: ...

class StreamingPredictor:
    """The streaming gaze predictor of a run directory written by gazeprompt train."""
    def __init__(self, run_dir: PathLike, device: str = "cpu", bf16: bool = True,
                 ema_alpha: Optional[float] = None) -> None: ...
    def step(self, frame: ImageU8) -> GazeStep: ...
    def reset(self) -> None: ...
    def set_instruction(self, instruction: str) -> None: ...
    def probabilities(self) -> npt.NDArray[np.float32]: ...
    @property
    def instruction(self) -> str: ...
    @property
    def device(self) -> str: ...
    @property
    def dtype(self) -> str: ...
    @property
    def kernels(self) -> str: ...
    @property
    def ema_alpha(self) -> float:
        """The readout EMA's alpha in use: the one given, else the run's (run.json readout.ema_alpha)."""
    @property
    def text_encodings(self) -> int: ...
    def _bench_step(self, frame: ImageU8, iterations: int) -> float: ...
    @property
    def _last_step_seconds(self) -> float: ...

class CueStream:
    """Episodes, time and drawing around a cue source, as export and serve run them (core/cue_stream.h)."""
    def __init__(self, source: CueSource, episode_gap_s: float = 5.0, style: Optional[CrosshairStyle] = None) -> None: ...
    def begin_episode(self, t0: float) -> None: ...
    def observe(self, t: float, instruction: Optional[str] = None) -> bool: ...
    def step(self, frame: ImageU8, t: float) -> Tuple[Optional[Point], Optional[float], bool]: ...
    @property
    def episode_start(self) -> float: ...
    @property
    def instruction(self) -> str: ...

def info(dataset: PathLike, check: bool = False) -> Dict[str, Any]:
    """gazeprompt info --json as a dict ('problems' empty for a healthy dataset)."""

def info_text(summary: Dict[str, Any]) -> str: ...

def export(dataset: PathLike, out: PathLike, cue: str = "gaze", head_key: str = "", format: str = "v3.0",
           seed: int = 0, horizon: float = 0.541, encoder_threads: int = 0, aux_targets: int = 0,
           aux_sigma: float = 1.0, shard: str = "0/1", progress: bool = False) -> Dict[str, Any]:
    """gazeprompt export; returns the summary as a dict."""

def convert(dataset: PathLike, out: PathLike, to: str, shard: str = "0/1") -> Dict[str, Any]:
    """gazeprompt convert; returns the summary as a dict."""

def norm_stats(dataset: PathLike, out: Optional[PathLike] = None, state_key: str = "observation.state",
               action_key: str = "action", action_horizon: int = 1, aloha_adapt_to_pi: bool = False,
               delta_actions: str = "") -> Dict[str, Any]:
    """gazeprompt norm-stats: openpi's norm_stats.json document (written to out when given)."""

def read_frames(dataset: PathLike, episode: int, camera: str = "") -> npt.NDArray[np.uint8]:
    """Every frame of one camera of one episode as gazeprompt decodes it: (N, H, W, 3)."""

def read_column(dataset: PathLike, episode: int, name: str) -> npt.NDArray[np.float64]:
    """One numeric feature of one episode: (length, dim)."""

class SimWorld:
    """The closed-loop world of the six sim tasks (sim/world.h)."""
    def __init__(self, task: str, seed: int, instruction: str = "", perturbations: str = "none",
                 head_size: int = 224, fps: int = 15) -> None: ...
    def step(self, action: npt.ArrayLike) -> None: ...
    def observe(self) -> Dict[str, Any]: ...
    def success(self) -> bool: ...
    def progress(self) -> float: ...
    def done(self) -> bool: ...
    def describe(self) -> Dict[str, Any]: ...
    @property
    def state(self) -> npt.NDArray[np.float32]: ...
    @property
    def steps(self) -> int: ...
    @property
    def time_s(self) -> float: ...
    @property
    def stages_reached(self) -> int: ...
    @property
    def stages_total(self) -> int: ...
    @property
    def time_limit_steps(self) -> int: ...
    @property
    def instruction(self) -> str: ...
    @property
    def seed(self) -> int: ...

class SimExpert:
    """The scripted operator's commanded joints for an episode (open loop)."""
    def __init__(self, task: str, seed: int, instruction: str = "", head_size: int = 224, fps: int = 15) -> None: ...
    def action(self, step: int) -> npt.NDArray[np.float64]: ...
    @property
    def plan_steps(self) -> int: ...

def _bench_draw_crosshair(image: ImageU8, xy: Sequence[float], iterations: int) -> float: ...
