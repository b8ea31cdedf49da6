"""Parity of gazeprompt's CLIP towers with transformers' CLIPModel (fp32, CPU) on random-weight
checkpoints created and saved by transformers itself, as model.safetensors and as
pytorch_model.bin, in several shapes. Bound: rel_err = max|a-b| / max|b| <= 1e-4."""
import shutil

import pytest
import torch

from clip_testlib import gp, load_st, make_clip, rel_err, save_st

TOL = 1e-4

CONFIGS = {
    # name: (vision kwargs, text kwargs)
    "w32_d2_h4_p8_s32": (
        dict(hidden_size=32, intermediate_size=64, num_hidden_layers=2, num_attention_heads=4, image_size=32, patch_size=8),
        dict(hidden_size=32, intermediate_size=64, num_hidden_layers=2, num_attention_heads=4, eos_token_id=2),
    ),
    "w48_d3_h3_p16_s64": (
        dict(hidden_size=48, intermediate_size=96, num_hidden_layers=3, num_attention_heads=3, image_size=64, patch_size=16),
        dict(hidden_size=40, intermediate_size=80, num_hidden_layers=3, num_attention_heads=5, eos_token_id=49407),
    ),
    "w64_d1_h8_p4_s20_gelu": (
        dict(hidden_size=64, intermediate_size=128, num_hidden_layers=1, num_attention_heads=8, image_size=20,
             patch_size=4, hidden_act="gelu"),
        dict(hidden_size=64, intermediate_size=256, num_hidden_layers=4, num_attention_heads=2, eos_token_id=2,
             max_position_embeddings=40),
    ),
}


def make_inputs(model, seed, batch=3):
    vc, tc = model.config.vision_config, model.config.text_config
    g = torch.Generator().manual_seed(seed)
    pixels = torch.randn(batch, 3, vc.image_size, vc.image_size, generator=g)
    t = min(tc.max_position_embeddings, 77)
    ids = torch.randint(1, 49400, (batch, t), generator=g)
    mask = torch.ones(batch, t, dtype=torch.long)
    for b in range(batch):
        n = 3 + 7 * b  # real tokens, then EOT, then EOT padding (as HF pads)
        ids[b, 0] = 49406
        ids[b, n] = 49407
        ids[b, n + 1 :] = 49407
        mask[b, n + 1 :] = 0
    ids[1, 1] = 2  # an id equal to the legacy eos_token_id: pooling must still find EOT 49407
    return pixels, ids, mask


def reference(model, pixels, ids, mask):
    with torch.no_grad():
        v = model.vision_model(pixel_values=pixels)
        t = model.text_model(input_ids=ids, attention_mask=mask)
        return {
            "vision.last_hidden_state": v.last_hidden_state,
            "vision.pooled": v.pooler_output,
            "vision.embeds": model.visual_projection(v.pooler_output),
            "text.last_hidden_state": t.last_hidden_state,
            "text.pooled": t.pooler_output,
            "text.embeds": model.text_projection(t.pooler_output),
        }


@pytest.mark.parametrize("name", sorted(CONFIGS))
@pytest.mark.parametrize("safe", [True, False], ids=["safetensors", "bin"])
def test_parity(tmp_path, name, safe):
    vision, text = CONFIGS[name]
    model = make_clip(vision, text, seed=len(name) * 7 + safe)
    model.save_pretrained(tmp_path / "clip", safe_serialization=safe)
    assert (tmp_path / "clip" / ("model.safetensors" if safe else "pytorch_model.bin")).exists()
    pixels, ids, mask = make_inputs(model, seed=3)
    save_st(tmp_path / "in.safetensors", {"pixel_values": pixels, "input_ids": ids, "attention_mask": mask})
    gp("encode", "--clip", tmp_path / "clip", "--inputs", tmp_path / "in.safetensors", "--out", tmp_path / "out.safetensors")
    got = load_st(tmp_path / "out.safetensors")
    ref = reference(model, pixels, ids, mask)
    errs = {k: rel_err(got[k], v.numpy()) for k, v in ref.items()}
    print(name, "safetensors" if safe else "bin", errs)
    assert max(errs.values()) <= TOL, errs


def test_text_without_mask_and_hf_cache_layout(tmp_path):
    vision, text = CONFIGS["w32_d2_h4_p8_s32"]
    model = make_clip(vision, text, seed=11)
    snap = tmp_path / "hub" / "models--openai--clip-vit-base-patch16" / "snapshots" / "0123abcd"
    model.save_pretrained(snap)
    (snap.parent.parent / "refs").mkdir()
    (snap.parent.parent / "refs" / "main").write_text("0123abcd")
    _, ids, _ = make_inputs(model, seed=5)
    save_st(tmp_path / "in.safetensors", {"input_ids": ids})
    gp("encode", "--clip", tmp_path / "hub", "--inputs", tmp_path / "in.safetensors", "--out", tmp_path / "out.safetensors")
    got = load_st(tmp_path / "out.safetensors")
    with torch.no_grad():
        t = model.text_model(input_ids=ids)
    assert rel_err(got["text.last_hidden_state"], t.last_hidden_state.numpy()) <= TOL
    assert rel_err(got["text.pooled"], t.pooler_output.numpy()) <= TOL


def test_bad_checkpoints_are_named_errors(tmp_path):
    vision, text = CONFIGS["w32_d2_h4_p8_s32"]
    model = make_clip(vision, text, seed=1)
    good = tmp_path / "good"
    model.save_pretrained(good)
    pixels, ids, _ = make_inputs(model, seed=1)
    save_st(tmp_path / "in.safetensors", {"pixel_values": pixels})

    def encode(d):
        return gp("encode", "--clip", d, "--inputs", tmp_path / "in.safetensors", "--out", tmp_path / "o.safetensors",
                  check=False)

    # missing and unexpected keys are named
    from safetensors.torch import load_file

    sd = load_file(str(good / "model.safetensors"))
    bad = tmp_path / "keys"
    shutil.copytree(good, bad)
    del sd["vision_model.encoder.layers.1.mlp.fc2.bias"]
    sd["vision_model.extra.weight"] = torch.zeros(2)
    sd["vision_model.embeddings.position_ids"] = torch.arange(17)[None]  # legacy: ignored
    save_st(bad / "model.safetensors", sd)
    p = encode(bad)
    assert p.returncode == 1
    assert "vision_model.encoder.layers.1.mlp.fc2.bias" in p.stderr and "vision_model.extra.weight" in p.stderr
    assert "position_ids" not in p.stderr

    # wrong shape
    sd = load_file(str(good / "model.safetensors"))
    sd["text_model.final_layer_norm.weight"] = torch.zeros(31)
    save_st(bad / "model.safetensors", sd)
    p = encode(bad)
    assert p.returncode == 1 and "text_model.final_layer_norm.weight" in p.stderr and "shape" in p.stderr

    # truncated safetensors and truncated / garbage pytorch_model.bin
    data = (good / "model.safetensors").read_bytes()
    (bad / "model.safetensors").write_bytes(data[: len(data) // 2])
    p = encode(bad)
    assert p.returncode == 1 and "model.safetensors" in p.stderr, p.stderr
    (bad / "model.safetensors").unlink()
    model.save_pretrained(tmp_path / "bin", safe_serialization=False)
    blob = (tmp_path / "bin" / "pytorch_model.bin").read_bytes()
    for junk in (blob[: len(blob) // 2], b"\x00" * 100, blob[:200] + b"\xff" * 1000):
        (bad / "pytorch_model.bin").write_bytes(junk)
        p = encode(bad)
        assert p.returncode == 1 and "pytorch_model.bin" in p.stderr, p.stderr
        assert "internal check" not in p.stderr
