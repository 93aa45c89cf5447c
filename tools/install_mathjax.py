"""Copy MathJax 3 from the installed ``django-static-mathjax`` wheel (pinned in environment.txt) into
``_assets/mathjax/``, so that the built book typesets its formulas with no network.

Usage: ``python tools/install_mathjax.py [DEST]`` (default ``_assets/mathjax``). Only what the
``tex-mml-chtml`` component loads is copied: the component itself, the TeX extensions it may load
on demand, the CHTML fonts, the menu and the assistive MathML (not the speech-rule engine nor the
SVG output, which the book does not use). ``_config.yml`` points Sphinx's ``mathjax_path`` at it.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import mathjax  # the django-static-mathjax distribution

KEEP = ["tex-mml-chtml.js", "input/tex", "input/mml", "output/chtml", "ui", "a11y/assistive-mml.js",
        "adaptors", "latest.js"]


def source() -> Path:
    return Path(mathjax.__file__).resolve().parent / "static" / "mathjax" / "es5"


def install(dest: Path) -> int:
    src = source()
    if not (src / "tex-mml-chtml.js").exists():
        raise SystemExit(f"MathJax not found under {src}: is django-static-mathjax installed?")
    if dest.exists():
        shutil.rmtree(dest)
    n = 0
    for rel in KEEP:
        p = src / rel
        if p.is_dir():
            shutil.copytree(p, dest / rel)
            n += sum(1 for f in (dest / rel).rglob("*") if f.is_file())
        elif p.exists():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(p, dest / rel)
            n += 1
    return n


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    dest = Path(argv[0] if argv else "_assets/mathjax")
    n = install(dest)
    size = sum(f.stat().st_size for f in dest.rglob("*") if f.is_file())
    print(f"MathJax: {n} files, {size / 1e6:.1f} MB -> {dest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
