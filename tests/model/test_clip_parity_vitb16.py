# labels: model;interop;slow
"""Parity at the exact openai/clip-vit-base-patch16 shape (random weights made by transformers,
saved with the Hub's legacy config values pad 1 / bos 0 / eos 2), fp32 CPU, both file formats,
and the bf16 path's closeness. rel_err = max|a-b| / max|b| <= 1e-4 for fp32."""
import numpy as np
import pytest
import torch

from clip_testlib import gp, load_st, make_clip, rel_err, save_st


@pytest.mark.parametrize("safe", [True, False], ids=["safetensors", "bin"])
def test_vit_b16_parity(tmp_path, safe):
    model = make_clip(dict(patch_size=16), dict(pad_token_id=1, bos_token_id=0, eos_token_id=2), seed=16,
                      projection_dim=512)
    model.save_pretrained(tmp_path / "clip", safe_serialization=safe)
    g = torch.Generator().manual_seed(0)
    pixels = torch.randn(2, 3, 224, 224, generator=g)
    ids = torch.full((2, 77), 49407, dtype=torch.long)
    ids[:, :6] = torch.tensor([49406, 1125, 539, 320, 2368, 49407])
    ids[1, 3:9] = torch.tensor([3434, 2436, 16667, 269, 31, 49407])
    save_st(tmp_path / "in.safetensors", {"pixel_values": pixels, "input_ids": ids})
    gp("encode", "--clip", tmp_path / "clip", "--inputs", tmp_path / "in.safetensors", "--out", tmp_path / "o.safetensors")
    got = load_st(tmp_path / "o.safetensors")
    with torch.no_grad():
        v = model.vision_model(pixel_values=pixels)
        t = model.text_model(input_ids=ids)
    assert got["vision.last_hidden_state"].shape == (2, 197, 768)
    errs = {
        "vision.last_hidden_state": rel_err(got["vision.last_hidden_state"], v.last_hidden_state.numpy()),
        "vision.pooled": rel_err(got["vision.pooled"], v.pooler_output.numpy()),
        "text.last_hidden_state": rel_err(got["text.last_hidden_state"], t.last_hidden_state.numpy()),
        "text.pooled": rel_err(got["text.pooled"], t.pooler_output.numpy()),
    }
    print(errs)
    assert max(errs.values()) <= 1e-4, errs
    if safe:
        gp("encode", "--clip", tmp_path / "clip", "--inputs", tmp_path / "in.safetensors", "--out",
           tmp_path / "b.safetensors", "--dtype", "bf16")
        b = load_st(tmp_path / "b.safetensors")
        a, r = b["vision.pooled"].ravel(), v.pooler_output.numpy().ravel()
        cos = float(a @ r / np.linalg.norm(a) / np.linalg.norm(r))
        print("bf16 vision pooled cosine", cos, "rel_err", rel_err(b["vision.pooled"], v.pooler_output.numpy()))
        assert cos > 0.99
