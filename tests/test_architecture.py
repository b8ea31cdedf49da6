"""The include and link rules docs/architecture.md states, checked on the sources and the built
binaries (a new include that breaks one fails here):

- no file outside src/io reaches an Arrow/Parquet header, and io's headers other than
  parquet_util.h do not expose one;
- no file of src/closedloop reaches a libtorch header; only learned_policy.cpp includes
  src/policy, through policy_run.h, whose closure is torch-free;
- of the Python extension, only ext/bind_runtime.cpp reaches libtorch headers;
- the shipped `gazeprompt` binary links no benchmark suite (gazeprompt-bench does).

Includes are followed transitively through the project's own headers (quoted includes
resolved against the including file's folder, src/ and python/ext/)."""

import functools
import os
import pathlib
import re
import subprocess

import pytest

ROOT = pathlib.Path(os.environ.get("GP_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[1]))
BIN = pathlib.Path(os.environ.get("GP_BIN_DIR", ROOT / "build" / "bin"))
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)
TORCH = ("torch/", "ATen/", "c10/")
ARROW = ("arrow/", "parquet/")


def resolve(quoted, including):
    for base in (including.parent, ROOT / "src", ROOT / "python" / "ext"):
        p = (base / quoted).resolve()
        if p.is_file():
            return p
    return None


@functools.lru_cache(maxsize=None)
def closure(path):
    """(project files, outside headers) reached from `path`, itself included."""
    files, outside = {path}, set()
    for kind, name in INCLUDE.findall(path.read_text(errors="replace")):
        own = resolve(name, path) if kind == '"' else None
        if own is None:
            outside.add(name)
            continue
        f, o = closure(own)
        files |= f
        outside |= o
    return frozenset(files), frozenset(outside)


def reaches(path, prefixes):
    return sorted(h for h in closure(path.resolve())[1] if h.startswith(prefixes))


def sources(folder, exts=(".cpp", ".h")):
    return sorted(p for p in (ROOT / folder).rglob("*") if p.suffix in exts)


def test_only_io_reaches_arrow_and_parquet():
    assert reaches(ROOT / "src/io/parquet_util.cpp", ARROW), "the check sees no Arrow include at all"
    offenders = {str(p.relative_to(ROOT)): reaches(p, ARROW)
                 for folder in ("src", "python/ext", "bench")
                 for p in sources(folder)
                 if not str(p.relative_to(ROOT)).startswith("src/io/") and reaches(p, ARROW)}
    assert offenders == {}
    io_headers = {str(p.relative_to(ROOT)): reaches(p, ARROW) for p in sources("src/io", (".h",))
                  if p.name != "parquet_util.h" and reaches(p, ARROW)}
    assert io_headers == {}


def test_closed_loop_compiles_without_libtorch_headers():
    assert reaches(ROOT / "src/policy/policy_model.h", TORCH), "the check sees no libtorch include at all"
    assert reaches(ROOT / "src/policy/policy_run.h", TORCH) == []
    offenders = {str(p.relative_to(ROOT)): reaches(p, TORCH) for p in sources("src/closedloop") if reaches(p, TORCH)}
    assert offenders == {}
    policy = ROOT / "src" / "policy"
    users = sorted(p.name for p in sources("src/closedloop")
                   if any(f.parent == policy for f in closure(p.resolve())[0]))
    assert users == ["learned_policy.cpp"]


def test_only_bind_runtime_sees_libtorch_in_the_python_extension():
    seen = sorted(p.name for p in sources("python/ext") if reaches(p, TORCH))
    assert seen == ["bind_runtime.cpp"]


@pytest.mark.skipif(os.environ.get("CI") != "true" and not (BIN / "gazeprompt").exists(),
                    reason="gazeprompt is not built")
def test_the_shipped_binary_links_no_benchmark():
    def bench_objects(binary):
        out = subprocess.run(["nm", str(binary)], capture_output=True, text=True, check=True).stdout
        return sorted(set(re.findall(r"_GLOBAL__sub_I_(\w+_bench)\.cpp", out)))
    assert bench_objects(BIN / "gazeprompt-bench"), "the check sees no benchmark in gazeprompt-bench"
    assert bench_objects(BIN / "gazeprompt") == []
