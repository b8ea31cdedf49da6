# labels: slow
# sweep-sigma's output feeds `report`: a tiny sweep (tiny encoder, one epoch, two sigmas) on a
# small synthetic suite, then the report drawn from one of its runs and from the sweep folder.
import json
import os
import re
import subprocess

BIN = os.path.join(os.environ.get("GP_BIN_DIR", "build/bin"), "gazeprompt")


def run(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True)


def sigma_section(html):
    m = re.search(r'<section id="sigma">.*?</section>', html, re.S)
    assert m, "no sigma section in the report"
    return m.group(0)


def test_tiny_sweep_renders_in_report(tmp_path):
    ds = tmp_path / "ds"
    run("sim", "--out", str(ds), "--tasks", "t5,t6", "--episodes-per-task", "3", "--quiet")
    sweep = tmp_path / "sweep"
    run("sweep-sigma", "--dataset", str(ds), "--out", str(sweep), "--sigmas", "6,16", "--encoder", "tiny",
        "--epochs", "1", "--batch", "16", "--warmup", "2")
    table = json.loads((sweep / "sigma_sweep.json").read_text())
    assert [r["sigma"] for r in table["rows"]] == [6, 16]
    assert set(table["rows"][0]["tasks"]) == {"t5", "t6"}
    for name in ("sigma_6", "sigma_16"):
        ev = json.loads((sweep / name / "eval.json").read_text())
        # Every evaluated frame falls in one confidence bin of [0, 1].
        bins = ev["confidence_bins"]
        assert [b["lo"] for b in bins] == [i / 10 for i in range(10)]
        assert sum(b["n_frames"] for b in bins) == ev["mean"]["n_frames"] > 0

    # From one of the sweep's runs: its own training and error sections, and the sweep beside it.
    html_path = tmp_path / "run.html"
    run("report", "--run", str(sweep / "sigma_16"), "--out", str(html_path))
    html = html_path.read_text()
    for chart in ("plot-loss", "plot-error", "plot-confidence", "plot-sigma"):
        assert f'id="{chart}"' in html, chart
    section = sigma_section(html)
    for label in (">t5<", ">t6<", ">mean<"):
        assert label in section, label
    assert str(sweep / "sigma_sweep.json") in section

    # From the sweep folder alone.
    alone = tmp_path / "sweep.html"
    run("report", "--sigma-sweep", str(sweep), "--out", str(alone))
    assert 'id="plot-sigma"' in alone.read_text()

    # A run that is not part of a sweep has no sigma section; a wrong --sigma-sweep is an error.
    lone = tmp_path / "lone"
    (sweep / "sigma_16").rename(lone)
    run("report", "--run", str(lone), "--out", str(tmp_path / "lone.html"))
    assert 'id="plot-sigma"' not in (tmp_path / "lone.html").read_text()
    bad = subprocess.run([BIN, "report", "--sigma-sweep", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x.html")],
                         capture_output=True, text=True)
    assert bad.returncode == 1 and "nowhere" in bad.stderr
