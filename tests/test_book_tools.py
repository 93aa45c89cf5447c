"""The book's helper tools: the lab check and the MathJax installer (no browser needed)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_lab_uses_the_test_interpreter():
    # `make lab` and `make test` start the notebooks' kernel 'python3' with the same interpreter
    r = subprocess.run([sys.executable, "tools/check_lab.py"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_mathjax_is_shipped(tmp_path):
    r = subprocess.run([sys.executable, "tools/install_mathjax.py", str(tmp_path / "mj")], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "mj" / "tex-mml-chtml.js").stat().st_size > 500_000
    assert any((tmp_path / "mj" / "output" / "chtml" / "fonts" / "woff-v2").glob("MathJax_Main-Regular.woff"))


def test_plotstyle_panels():
    import matplotlib
    matplotlib.use("Agg")
    from ghame_lib import plotstyle
    plotstyle.use()
    fig, axes = plotstyle.panels(5)
    assert axes.shape == (2, 3) and not axes[1, 2].axison
    assert matplotlib.rcParams["figure.dpi"] >= 150
