# labels: interop
"""gazeprompt's CLIP tokenizer against transformers' CLIPTokenizer (slow; with ftfy, as
installed) built from open_clip's merges file, and against open_clip's own tokenizer, on
varied strings. gazeprompt is loaded three ways: vocab.json + merges.txt, tokenizer.json,
and the original bpe_simple_vocab_16e6.txt.gz."""
import json
import shutil

import pytest

from clip_testlib import bpe_path, gp, write_hf_tokenizer_files

TEXTS = [
    # the paper's six tasks' instructions
    "stack red bowls",
    "stack yellow bowls",
    "stack cubes in order: yellow first, then purple",
    "bus the table: place dishes, bowls, and cups into the bussing bin, and place trash into the trash bin",
    "fold the towel",
    "insert the toilet paper roll onto the spindle",
    "catch the rolling ping-pong ball and place it into the bin",
    # punctuation, contractions, case, whitespace
    "Pick UP the cube!!! Isn't it? We're done; you'll see... (maybe) [x] {y} <z> @#$%^&*_+=~`|\\/",
    "  leading and   trailing\tspaces\nand newlines  ",
    "it's THEY'VE I'd we'LL 'quoted' O'Neil rock'n'roll",
    # digits
    "move 3 cubes 12.5 cm to the left, 2024-12-13 at 10:30, 1st/2nd/3rd, 1000000",
    # accents and other Unicode
    "café déjà vu naïve über Ångström façade El Niño São Paulo",
    "Ελληνικά κείμενο ΣΟΦΙΑ and Русский текст МИР",
    "東京タワー 北京 서울 日本語のテキスト",
    "emoji 😀🤖👍🏽 ❤️ ★ → ✓ ½ ² ① Ⅻ",
    "“curly quotes” and ‘single’ — dashes – and … ellipsis, ﬁne ﬂower, ＦＵＬＬ width",
    "math ∑ ∞ ≤ ≥ π² √2 ∂x/∂y",
    "tab\there, nbsp\u00a0here, ideographic\u3000space",
    # long text (truncated to 77), a very long word, empty text
    " ".join(["pick up the red block and place it on the blue plate"] * 12),
    "a" * 300,
    "supercalifragilisticexpialidocious pneumonoultramicroscopicsilicovolcanoconiosis",
    "",
    "   ",
]


@pytest.fixture(scope="module")
def dirs(tmp_path_factory):
    from transformers import CLIPTokenizer, CLIPTokenizerFast

    root = tmp_path_factory.mktemp("tok")
    files = write_hf_tokenizer_files(root / "files")
    slow = CLIPTokenizer(str(files / "vocab.json"), str(files / "merges.txt"))
    slow.save_pretrained(root / "hf_slow")
    fast = CLIPTokenizerFast.from_pretrained(str(root / "hf_slow"))
    fast.save_pretrained(root / "hf_fast")
    (root / "fast_only").mkdir()
    shutil.copy(root / "hf_fast" / "tokenizer.json", root / "fast_only" / "tokenizer.json")
    (root / "gz_only").mkdir()
    shutil.copy(bpe_path(), root / "gz_only")
    return root, slow


def ours(d):
    out = gp("tokenize", "--clip", d, "--", *TEXTS).stdout.strip().split("\n")
    assert len(out) == len(TEXTS)
    return [json.loads(line) for line in out]


@pytest.mark.parametrize("layout", ["hf_slow", "fast_only", "gz_only"])
def test_same_ids_as_hf_clip_tokenizer(dirs, layout):
    root, slow = dirs
    got = ours(root / layout)
    for text, ids in zip(TEXTS, got):
        ref = slow(text, padding="max_length", truncation=True, max_length=77)["input_ids"]
        assert ids == ref, f"{text!r}\n ours {ids}\n  hf {ref}"


def test_same_ids_as_open_clip(dirs):
    import open_clip

    root, _ = dirs
    ref = open_clip.get_tokenizer("ViT-B-16")(TEXTS).tolist()
    for text, ids, r in zip(TEXTS, ours(root / "gz_only"), ref):
        # open_clip pads with 0 after the end token, HF (and gazeprompt) with 49407.
        n = ids.index(49407) + 1
        assert ids[:n] == r[:n] and all(v == 0 for v in r[n:]), f"{text!r}\n ours {ids}\n  oc {r}"
    assert max(len([i for i in r if i]) for r in ref) == 77  # the truncation case is exercised
