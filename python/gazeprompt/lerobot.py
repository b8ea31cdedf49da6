"""LeRobot integration: prompt on the fly instead of exporting.

:class:`GazeCrosshair` draws the recorded gaze on the head image of a ``LeRobotDataset`` item
the way ``gazeprompt export --cue gaze`` draws it (the same C++ ``draw_crosshair``, default
style): at ``observation.gaze`` (head pixels), nothing where ``observation.gaze_valid`` is false
or the gaze is not finite or outside the image. LeRobot's items hold images as torch float32
CHW in [0, 1], decoded from uint8 and divided by 255; the transform takes them back to those
uint8 values exactly, draws, and divides by 255 again, so undrawn pixels are bit-identical and
drawn ones equal export's drawing on the same decoded frames. (An exported dataset differs
from this by the video codec's rounding, since export re-encodes the head video.)

    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from gazeprompt.lerobot import GazeCrosshair, PromptedDataset

    ds = PromptedDataset(LeRobotDataset("local/sim", root="/data/sim"), GazeCrosshair())
    item = ds[0]     # item["observation.images.cam_high"] carries the crosshair

``image_transforms`` of LeRobotDataset sees only the images, not the gaze, so the transform is
applied to whole items: by :class:`PromptedDataset`, or by calling it on an item.
"""

import math
from typing import Any, Dict, Optional

import numpy as np

from . import _core

HEAD_KEY = "observation.images.cam_high"


class GazeCrosshair:
    """Callable on a LeRobotDataset item (a dict); returns a new dict with the head image prompted.

    Images may also carry a time axis ((T, C, H, W) with gaze (T, 2), from ``delta_timestamps``)."""

    def __init__(self, head_key: str = HEAD_KEY, gaze_key: str = "observation.gaze",
                 valid_key: Optional[str] = "observation.gaze_valid", style: Optional["_core.CrosshairStyle"] = None):
        self.head_key, self.gaze_key, self.valid_key, self.style = head_key, gaze_key, valid_key, style

    def __call__(self, item: Dict[str, Any]) -> Dict[str, Any]:
        import torch

        for key in (self.head_key, self.gaze_key):
            if key not in item:
                raise KeyError(f"GazeCrosshair: the item has no {key!r} (keys: {sorted(item)})")
        image, gaze = item[self.head_key], item[self.gaze_key]
        if not torch.is_tensor(image) or not image.is_floating_point() or image.ndim not in (3, 4) or image.shape[-3] != 3:
            raise ValueError(f"GazeCrosshair: {self.head_key!r} must be a float tensor (C=3, H, W) or (T, 3, H, W) "
                             f"in [0, 1], got {getattr(image, 'dtype', type(image))} {tuple(getattr(image, 'shape', ()))}")
        frames = image.unsqueeze(0) if image.ndim == 3 else image
        points = torch.as_tensor(gaze, dtype=torch.float64).reshape(frames.shape[0], 2)
        valid = item.get(self.valid_key) if self.valid_key else None
        valid = (torch.ones(frames.shape[0], dtype=torch.bool) if valid is None
                 else torch.as_tensor(valid).reshape(frames.shape[0]).bool())
        out = frames.clone()
        for i in range(frames.shape[0]):
            x, y = float(points[i, 0]), float(points[i, 1])
            if not bool(valid[i]) or not (math.isfinite(x) and math.isfinite(y)):
                continue
            hwc = (frames[i] * 255).round().clamp(0, 255).to(torch.uint8).permute(1, 2, 0).contiguous().numpy()
            if _core.draw_crosshair(hwc, (x, y), self.style):
                out[i] = torch.from_numpy(np.ascontiguousarray(hwc.transpose(2, 0, 1))).to(image.dtype) / 255
        result = dict(item)
        result[self.head_key] = out[0] if image.ndim == 3 else out
        return result


class PromptedDataset:
    """A dataset whose items go through ``transform`` (a :class:`GazeCrosshair`); everything else
    (``meta``, ``num_frames``, ...) is the wrapped dataset's. Usable as a torch Dataset."""

    def __init__(self, dataset, transform: Optional[GazeCrosshair] = None):
        self.dataset = dataset
        self.transform = transform or GazeCrosshair()

    def __len__(self):
        return len(self.dataset)

    def __getitem__(self, index):
        return self.transform(self.dataset[index])

    def __getattr__(self, name):
        return getattr(self.dataset, name)


__all__ = ["GazeCrosshair", "PromptedDataset", "HEAD_KEY"]
