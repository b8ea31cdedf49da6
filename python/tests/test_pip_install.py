"""(label slow) `pip install --no-build-isolation` of this checkout into a fresh virtual
environment, then README.md's Python example run there, from outside the checkout.

The fresh environment gets its build and run requirements (torch, pyarrow, numpy, nanobind,
scikit-build-core) from the setup environment through a .pth file instead of a multi-GB
download; gazeprompt itself is built (scikit-build-core, build-pip/ in the checkout) and
installed into the fresh environment's own site-packages."""

import os
import pathlib
import re
import shutil
import subprocess
import sys
import sysconfig

from conftest import SOURCE


def test_pip_install_and_readme_example(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    site = next((venv / "lib").glob("python3*/site-packages"))
    (site / "_gazeprompt_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    py = venv / "bin" / "python"
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.setdefault("CCACHE_DIR", "/var/cache/gazeprompt/ccache")
    env["CCACHE_BASEDIR"], env["CCACHE_NOHASHDIR"] = str(SOURCE), "1"
    # The normal build's compiler, CMake and flags (-Werror), so the compile hits its ccache
    # entries (a different CMake orders the flags differently); two jobs.
    env.setdefault("SKBUILD_CMAKE_DEFINE", "GP_WERROR=ON")
    env.setdefault("CMAKE_EXECUTABLE", shutil.which("cmake", path="/usr/bin") or "cmake")
    env.setdefault("CXX", "/usr/bin/c++")
    env.setdefault("CMAKE_BUILD_PARALLEL_LEVEL", "2")
    r = subprocess.run([str(py), "-m", "pip", "install", "--no-build-isolation", str(SOURCE)], env=env,
                       capture_output=True, text=True, timeout=7200)
    assert r.returncode == 0, r.stdout[-5000:] + r.stderr[-5000:]
    assert (site / "gazeprompt" / "__init__.py").exists()
    assert list((site / "gazeprompt").glob("_core*.so"))

    readme = (SOURCE / "README.md").read_text()
    example = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    r = subprocess.run([str(py), "-c", "import gazeprompt; print(gazeprompt.__file__)\n" + example], env=env,
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    first = r.stdout.splitlines()[0]
    assert pathlib.Path(first).is_relative_to(site), first
    assert "True" in r.stdout
