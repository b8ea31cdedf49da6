# labels: unit
# The predictor's CLI: model-info without weights, and (slow) sim -> train -> eval end to end.
import json
import os
import subprocess
import sys

import pytest

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")


def run(*args, **kw):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True, **kw)


def test_model_info_vitb16_counts():
    out = json.loads(run("model-info", "--encoder", "clip-vit-b16", "--json").stdout)
    # The paper's ~2.9M within 5% (the spec), not the count the code happens to give.
    assert abs(out["trainable_params"] - 2.9e6) < 0.05 * 2.9e6
    assert out["frozen_params"] == 148965376


def test_model_info_tiny_and_bad_encoder():
    tiny = json.loads(run("model-info", "--encoder", "tiny", "--json").stdout)
    assert tiny["predictor"]["vision_width"] == 128 and tiny["predictor"]["text_width"] == 64
    assert tiny["trainable_params"] < 0.95 * 2.9e6
    bad = subprocess.run([BIN, "model-info", "--encoder", "nope"], capture_output=True, text=True)
    assert bad.returncode == 1 and "nope" in bad.stderr
