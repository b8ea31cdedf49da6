# The README's "Examples (real output)" block is what the binary prints: the `sim` session's
# episode lines and totals, and `model-info`'s parameter counts (timings are not compared).
import json
import os
import pathlib
import re
import subprocess

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")
README = pathlib.Path(os.environ.get("GP_SOURCE_DIR", ".")) / "README.md"


def example_block():
    text = README.read_text()
    start = text.index("### Examples (real output)")
    block = text[start:]
    return block[block.index("```") + 3:block.index("```", block.index("```") + 3)]


def test_sim_session_is_the_binarys(tmp_path):
    lines = example_block().strip().splitlines()
    cmd = lines[0]
    assert cmd.startswith("$ gazeprompt sim ")
    want_episodes = [l for l in lines[1:] if l.startswith("episode ")]
    wrote = next(l for l in lines if l.startswith("wrote "))
    args = cmd[len("$ gazeprompt "):].split()
    args[args.index("--out") + 1] = str(tmp_path / "simdemo")
    r = subprocess.run([BIN, *args], capture_output=True, text=True, timeout=300, check=True)
    got = [l for l in (r.stdout + r.stderr).splitlines() if l.startswith("episode ")]
    assert got == want_episodes
    totals = re.search(r"(\d+) episodes, (\d+) frames", wrote).groups()
    got_wrote = next(l for l in (r.stdout + r.stderr).splitlines() if l.startswith("wrote "))
    assert re.search(r"(\d+) episodes, (\d+) frames", got_wrote).groups() == totals


def test_model_info_counts_are_the_binarys():
    line = next(l for l in example_block().splitlines() if l.startswith('{"encoder":"clip-vit-b16"'))
    frozen = int(re.search(r'"frozen_params":(\d+)', line).group(1))
    trainable = int(re.search(r'"trainable_params":(\d+)', line).group(1))
    r = subprocess.run([BIN, "model-info", "--encoder", "clip-vit-b16", "--json"], capture_output=True, text=True,
                       timeout=300, check=True)
    info = json.loads(r.stdout)
    assert (info["frozen_params"], info["trainable_params"]) == (frozen, trainable)


def test_help_lists_the_readmes_commands_and_each_has_help():
    text = README.read_text()
    table = text[text.index("| command | what it does | docs |"):]
    table = table[:table.index("\n\n")]
    named = set()
    for row in table.splitlines()[2:]:
        named.update(re.findall(r"`([a-z][a-z0-9-]*)(?: [a-z]+)?`", row.split("|")[1]))
    listed = subprocess.run([BIN, "--help"], capture_output=True, text=True, timeout=60, check=True).stdout
    subcommands = set(re.findall(r"^  ([a-z][a-z0-9-]+) ", listed[listed.index("Subcommands:"):], re.M))
    assert named == subcommands, (named ^ subcommands)
    for cmd in sorted(subcommands - {"bench"}):
        h = subprocess.run([BIN, cmd, "--help"], capture_output=True, text=True, timeout=60)
        assert h.returncode == 0 and "Options:" in h.stdout, cmd


def test_version_names_commit_cpu_units_and_precision():
    out = subprocess.run([BIN, "--version"], capture_output=True, text=True, timeout=60, check=True).stdout
    lines = out.splitlines()
    assert re.match(r"gazeprompt \d+\.\d+\.\d+ \(commit ([0-9a-f]{12}(-dirty)?|unknown)\)$", lines[0]), lines[0]
    assert re.match(r"cpu: avx512f (yes|no), avx512_bf16 (yes|no), amx_bf16 (yes|no), amx_int8 (yes|no)$", lines[1])
    fast = "avx512_bf16 yes" in lines[1] or "amx_bf16 yes" in lines[1]
    assert lines[2].startswith("predictor inference on the cpu: " + ("bf16" if fast else "fp32")), lines[2]
