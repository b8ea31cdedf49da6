"""gazeprompt: eye-tracker-supervised gaze prompting for VLA policies, in Python.

The same C++ implementation as the ``gazeprompt`` CLI (a nanobind extension, ``gazeprompt._core``):
images are uint8 numpy arrays (H, W, 3), RGB; points are (x, y) tuples in the image's pixels
(float64, exactly the C++ values); heatmaps are float32 arrays. Bad input raises
:class:`UserError` (a ``ValueError``) with the CLI's message. See docs/python.md.

Modules beside the core: :mod:`gazeprompt.stats` (rollout statistics), :mod:`gazeprompt.openpi`
(a cue-drawing wrapper for openpi-client policies), :mod:`gazeprompt.lerobot` (a LeRobotDataset
transform), :mod:`gazeprompt.envs` (the six sim tasks as Gymnasium environments).
"""

# The extension links the environment's own libtorch and Arrow: importing torch and pyarrow first
# loads exactly those libraries (as torchvision does), wherever the environment installed them.
import pyarrow as _pyarrow  # noqa: F401
import torch as _torch  # noqa: F401

from ._core import (
    CrosshairStyle,
    CueSource,
    CueStream,
    CurrentPositionCue,
    GazeCue,
    GazeStep,
    KalmanFutureCue,
    NoCue,
    RandomCue,
    RecordedCue,
    SimExpert,
    SimWorld,
    StreamingPredictor,
    UserError,
    __version__,
    convert,
    draw_crosshair,
    export,
    gaussian_target,
    git_commit,
    heatmap_confidence,
    info,
    info_text,
    norm_stats,
    read_column,
    read_frames,
    soft_argmax,
)
from . import stats
from ._core import sim

__all__ = [
    "CrosshairStyle",
    "CueSource",
    "CueStream",
    "CurrentPositionCue",
    "GazeCue",
    "GazeStep",
    "KalmanFutureCue",
    "NoCue",
    "RandomCue",
    "RecordedCue",
    "SimExpert",
    "SimWorld",
    "StreamingPredictor",
    "UserError",
    "__version__",
    "convert",
    "draw_crosshair",
    "export",
    "gaussian_target",
    "git_commit",
    "heatmap_confidence",
    "info",
    "info_text",
    "norm_stats",
    "read_column",
    "read_frames",
    "soft_argmax",
    "sim",
    "stats",
]
