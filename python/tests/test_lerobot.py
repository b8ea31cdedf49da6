"""gazeprompt.lerobot.GazeCrosshair on the real LeRobot (0.4.x) LeRobotDataset items: the same
pixels as export's drawing on the same decoded frames (exactly: `gazeprompt render` at export's
own cue points), and as export's re-encoded output within the codec's rounding."""

import json

import numpy as np
import pytest
import torch
from PIL import Image

import gazeprompt as gp
from gazeprompt.lerobot import HEAD_KEY, GazeCrosshair, PromptedDataset
from conftest import cli


@pytest.fixture(scope="module")
def datasets(sim_dataset, tmp_path_factory):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out = tmp_path_factory.mktemp("exported") / "gaze"
    cli("export", "--dataset", sim_dataset, "--out", out, "--cue", "gaze", "--quiet")
    side = json.loads((out / "meta" / "gazeprompt_cues.json").read_text())
    return LeRobotDataset("local/sim", root=sim_dataset), LeRobotDataset("local/gaze", root=out), side


def test_transform_draws_what_export_draws(datasets, tmp_path):
    src, dst, side = datasets
    points = side["episodes"][0]["points"]
    transform = GazeCrosshair()
    prompted = PromptedDataset(src, transform)
    assert len(prompted) == src.num_frames and prompted.meta is src.meta
    checked = skipped = 0
    ratios = []
    for i in range(0, src.num_frames, 5):
        item = src[i]
        out = prompted[i]
        assert out[HEAD_KEY].dtype == torch.float32 and out[HEAD_KEY].shape == item[HEAD_KEY].shape
        assert out["observation.state"] is item["observation.state"] or torch.equal(out["observation.state"],
                                                                                    item["observation.state"])
        if points[i] is None:  # export drew nothing (gaze_valid false): neither does the transform
            assert not bool(item["observation.gaze_valid"])
            assert torch.equal(out[HEAD_KEY], item[HEAD_KEY])
            skipped += 1
            continue
        g = item["observation.gaze"].double().tolist()
        assert tuple(g) == tuple(points[i])  # the same point, exactly
        # Exactly export's drawing on LeRobot's decoded frame: `gazeprompt render` at the point.
        u8 = (item[HEAD_KEY] * 255).round().to(torch.uint8).permute(1, 2, 0).contiguous().numpy()
        Image.fromarray(u8).save(tmp_path / "f.png")
        cli("render", "--image", tmp_path / "f.png", "--gaze", f"{points[i][0]!r},{points[i][1]!r}",
            "--out", tmp_path / "r.png")
        want = np.asarray(Image.open(tmp_path / "r.png").convert("RGB"))
        got = (out[HEAD_KEY] * 255).round().to(torch.uint8).permute(1, 2, 0).numpy()
        assert got.tobytes() == want.tobytes(), i
        # Undrawn pixels keep LeRobot's float values bit for bit.
        same = torch.from_numpy(want == u8).permute(2, 0, 1)
        assert torch.equal(out[HEAD_KEY][same], item[HEAD_KEY][same])
        # Export's re-encoded frame: the crosshair where the transform drew it, within codec rounding.
        exp = (dst[i][HEAD_KEY] * 255).round().permute(1, 2, 0).numpy().astype(int)
        drawn = (want != u8)
        err_drawn = np.abs(exp - got.astype(int))[drawn].mean()
        err_undrawn = np.abs(exp - u8.astype(int))[drawn].mean()
        ratios.append(err_drawn / err_undrawn)
        checked += 1
    assert checked >= 5, (checked, skipped)
    assert np.mean(ratios) < 0.5 and max(ratios) < 0.75, ratios  # as in test_equivalence.py


def test_time_axis_and_errors(datasets):
    src, _, _ = datasets
    item = src[0]
    stacked = dict(item)
    stacked[HEAD_KEY] = torch.stack([item[HEAD_KEY], item[HEAD_KEY]])
    stacked["observation.gaze"] = torch.stack([item["observation.gaze"], item["observation.gaze"]])
    stacked["observation.gaze_valid"] = torch.tensor([True, False])
    out = GazeCrosshair()(stacked)[HEAD_KEY]
    assert torch.equal(out[0], GazeCrosshair()(dict(item, **{"observation.gaze_valid": torch.tensor(True)}))[HEAD_KEY])
    assert torch.equal(out[1], item[HEAD_KEY])
    with pytest.raises(KeyError, match="observation.images.nope"):
        GazeCrosshair(head_key="observation.images.nope")(item)
    bad = dict(item)
    bad[HEAD_KEY] = (item[HEAD_KEY] * 255).to(torch.uint8)
    with pytest.raises(ValueError, match="float tensor"):
        GazeCrosshair()(bad)
