"""The dataset functions against their CLI subcommands on one sim dataset: info, export, convert,
norm_stats give the CLI's documents and files, and the same error messages."""

import json
import math

import numpy as np
import pytest

import gazeprompt as gp
from conftest import cli, cli_error


def test_info_is_the_clis(sim_dataset):
    want = json.loads(cli("info", sim_dataset, "--json").stdout)
    got = gp.info(sim_dataset)
    assert got == want
    assert got["problems"] == [] and got["total_episodes"] == 1
    assert gp.info_text(got) == cli("info", sim_dataset).stdout


def test_export_convert_norm_stats(sim_dataset, tmp_path):
    out = tmp_path / "gaze"
    s = gp.export(sim_dataset, out, cue="gaze")
    assert s["episodes"] == 1 and s["frames"] > 10 and s["drawn"] + s["invalid_gaze"] + s["outside"] == s["frames"]
    assert s["head_key"] == "observation.images.cam_high"
    assert (out / "meta" / "gazeprompt_cues.json").exists()
    assert gp.info(out)["problems"] == []
    # The CLI's export of the same input gives the same cue sidecar (same points, same decode).
    cli("export", "--dataset", sim_dataset, "--out", tmp_path / "gaze_cli", "--cue", "gaze", "--quiet")
    side = json.loads((out / "meta" / "gazeprompt_cues.json").read_text())
    side_cli = json.loads((tmp_path / "gaze_cli" / "meta" / "gazeprompt_cues.json").read_text())
    assert side["episodes"] == side_cli["episodes"]

    c = gp.convert(sim_dataset, tmp_path / "v21", to="v2.1")
    assert c["from"] == "v3.0" and c["episodes"] == 1 and isinstance(c["log"], list)
    assert gp.info(tmp_path / "v21")["codebase_version"] == "v2.1"

    doc = gp.norm_stats(sim_dataset, out=tmp_path / "ns" / "norm_stats.json", action_horizon=5)
    cli("norm-stats", "--dataset", sim_dataset, "--out", tmp_path / "ns_cli.json", "--action-horizon", "5")
    assert doc == json.loads((tmp_path / "ns_cli.json").read_text())
    assert json.loads((tmp_path / "ns" / "norm_stats.json").read_text()) == doc
    assert len(doc["norm_stats"]["state"]["mean"]) == 14


def test_read_frames_and_columns(sim_dataset):
    frames = gp.read_frames(sim_dataset, 0)
    assert frames.dtype == np.uint8 and frames.shape[1:] == (224, 224, 3)
    gaze = gp.read_column(sim_dataset, 0, "observation.gaze")
    assert gaze.shape == (frames.shape[0], 2)
    ts = gp.read_column(sim_dataset, 0, "timestamp")
    assert ts.shape == (frames.shape[0], 1) and ts[1, 0] == pytest.approx(1 / 15)
    wrist = gp.read_frames(sim_dataset, 0, "observation.images.cam_left_wrist")
    assert wrist.shape[0] == frames.shape[0] and wrist.shape[1:] == (96, 128, 3)


@pytest.mark.parametrize("case", ["exists", "cue", "head_key", "no_dataset"])
def test_errors_are_the_clis(sim_dataset, tmp_path, case):
    (tmp_path / "exists").mkdir()
    if case == "exists":
        cli_args, py = ["--dataset", sim_dataset, "--out", tmp_path / "exists"], dict(out=tmp_path / "exists")
    elif case == "cue":
        # The CLI checks --cue's choices before calling export (CLI11's message); Python gets the
        # library's own check.
        with pytest.raises(gp.UserError, match="--cue: expected gaze, kalman-future, current, random or none, got 'x'"):
            gp.export(sim_dataset, tmp_path / "o", cue="x")
        return
    elif case == "head_key":
        cli_args = ["--dataset", sim_dataset, "--out", tmp_path / "o", "--head-key", "observation.images.nope"]
        py = dict(out=tmp_path / "o", head_key="observation.images.nope")
    else:
        cli_args, py = ["--dataset", tmp_path / "missing", "--out", tmp_path / "o"], dict(out=tmp_path / "o")
    msg = cli_error("export", *cli_args, "--quiet")
    dataset = tmp_path / "missing" if case == "no_dataset" else sim_dataset
    with pytest.raises(gp.UserError) as e:
        gp.export(dataset, **py)
    assert str(e.value) == msg
    assert not (tmp_path / "o").exists()
