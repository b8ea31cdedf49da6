"""`save_clip`'s output (the tiny encoder a `gazeprompt train --encoder tiny` run writes to
RUN/encoder, model/checkpoint.h) is a checkpoint transformers reads: `CLIPModel.from_pretrained`
loads it with no missing or unexpected weights, and its forward equals `gazeprompt encode` on
the same directory (rel_err <= 1e-4, as the parity tests)."""
import sys
from pathlib import Path

import torch

from clip_testlib import gp, load_st, rel_err, save_st

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from model.test_clip_parity import make_inputs, reference  # noqa: E402

TOL = 1e-4


def test_saved_tiny_encoder_loads_in_transformers_and_agrees(tmp_path):
    from transformers import CLIPModel

    ds = tmp_path / "suite"
    gp("sim", "--out", ds, "--tasks", "t1", "--episodes-per-task", "2", "--size", "64", "--fps", "4", "--quiet")
    gp("train", "--dataset", ds, "--out", tmp_path / "run", "--encoder", "tiny", "--epochs", "1")
    enc = tmp_path / "run" / "encoder"
    assert (enc / "config.json").exists() and (enc / "model.safetensors").exists()

    model, info = CLIPModel.from_pretrained(enc, output_loading_info=True)
    model.eval()
    assert info["missing_keys"] == [] and info["unexpected_keys"] == [] and info["mismatched_keys"] == [], info
    assert model.config.vision_config.hidden_size == 128 and model.config.text_config.hidden_size == 64

    pixels, ids, mask = make_inputs(model, seed=9)
    save_st(tmp_path / "in.safetensors", {"pixel_values": pixels, "input_ids": ids, "attention_mask": mask})
    gp("encode", "--clip", enc, "--inputs", tmp_path / "in.safetensors", "--out", tmp_path / "out.safetensors")
    got = load_st(tmp_path / "out.safetensors")
    with torch.no_grad():
        ref = reference(model, pixels, ids, mask)
    errs = {k: rel_err(got[k], v.numpy()) for k, v in ref.items()}
    assert max(errs.values()) <= TOL, errs
