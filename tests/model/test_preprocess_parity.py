"""gazeprompt's CLIP image preprocessing against transformers' CLIPImageProcessor (slow path,
PIL bicubic) on images of varied sizes and aspect ratios, down- and up-scaling. Checks the
pixel_values themselves (max abs difference) and the cosine similarity of vision features
(gazeprompt preprocessing + towers vs CLIPImageProcessor + transformers), bound >= 0.999."""
import numpy as np
import pytest
import torch

from clip_testlib import gp, load_st, make_clip

SIZES = [(640, 480), (480, 640), (224, 224), (225, 224), (1000, 250), (97, 131), (1920, 1080), (333, 777)]


def write_ppm(path, rgb):
    h, w, _ = rgb.shape
    path.write_bytes(b"P6\n%d %d\n255\n" % (w, h) + rgb.astype(np.uint8).tobytes())


def make_image(w, h, seed):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    img = np.stack([128 + 100 * np.sin(x / (7 + c * 5) + y / (11 + c * 3) + c) for c in range(3)], -1)
    for _ in range(6):  # hard-edged boxes
        x0, y0 = rng.integers(0, w), rng.integers(0, h)
        img[y0 : y0 + rng.integers(3, h // 2 + 4), x0 : x0 + rng.integers(3, w // 2 + 4)] = rng.integers(0, 256, 3)
    img += rng.normal(0, 12, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    from transformers import CLIPImageProcessor

    d = tmp_path_factory.mktemp("pre") / "clip"
    model = make_clip(
        dict(hidden_size=64, intermediate_size=128, num_hidden_layers=2, num_attention_heads=4, image_size=224, patch_size=32),
        dict(hidden_size=32, intermediate_size=64, num_hidden_layers=1, num_attention_heads=2, eos_token_id=2),
        seed=5,
    )
    model.save_pretrained(d)
    CLIPImageProcessor().save_pretrained(d)
    return d, model, CLIPImageProcessor.from_pretrained(d)


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_preprocess_matches_clip_image_processor(tmp_path, model_dir, size):
    d, model, proc = model_dir
    img = make_image(*size, seed=size[0] * 31 + size[1])
    write_ppm(tmp_path / "in.ppm", img)
    gp("encode", "--clip", d, "--image", tmp_path / "in.ppm", "--out", tmp_path / "out.safetensors")
    got = load_st(tmp_path / "out.safetensors")
    ref_pixels = proc(images=img, return_tensors="pt")["pixel_values"]
    pix_diff = float(np.abs(got["vision.pixel_values"] - ref_pixels.numpy()).max())
    with torch.no_grad():
        ref = model.vision_model(pixel_values=ref_pixels)
    a, b = got["vision.pooled"].ravel(), ref.pooler_output.numpy().ravel()
    cos_pooled = float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))
    a, b = got["vision.last_hidden_state"].ravel(), ref.last_hidden_state.numpy().ravel()
    cos_tokens = float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))
    print(f"{size}: max|pixel diff| {pix_diff:.3g}, cosine pooled {cos_pooled:.9f}, tokens {cos_tokens:.9f}")
    assert cos_pooled >= 0.999 and cos_tokens >= 0.999
    assert pix_diff <= 1e-6  # the resampling is bit-exact with PIL; only float rounding may differ
