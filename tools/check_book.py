"""Check a built book: every chapter page exists, shows a figure, captions every figure, and has
no execution error.

Usage: ``python tools/check_book.py [_build/html]``; exits non-zero with a list of problems.
Chapters are read from ``_toc.yml``.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import yaml

ERROR_MARKERS = ("Traceback (most recent call last)", "CellExecutionError", "output_error",
                 "An error occurred while executing")


def chapter_files(toc_path: Path) -> list[str]:
    toc = yaml.safe_load(toc_path.read_text())
    files = []
    for part in toc.get("parts", []):
        for ch in part.get("chapters", []):
            if ch["file"].startswith("notebooks/"):
                files.append(ch["file"])
    return files


def uncaptioned_images(html: str) -> int:
    """Number of images that are not inside a ``<figure>`` with a ``<figcaption>`` (still images that
    stand in for an embedded viewer when JavaScript is off, inside ``<noscript>``, are not figures)."""
    html = re.sub(r"<noscript>.*?</noscript>", "", html, flags=re.S)
    captioned = sum(len(re.findall(r"<img ", fig)) for fig in re.findall(r"<figure.*?</figure>", html, re.S)
                    if "<figcaption" in fig)
    return len(re.findall(r"<img ", html)) - captioned


def check(html_root: Path, toc_path: Path) -> list[str]:
    problems = []
    if not (html_root / "index.html").exists():
        problems.append(f"{html_root}/index.html is missing")
    for f in chapter_files(toc_path):
        page = html_root / f"{f}.html"
        if not page.exists():
            problems.append(f"{page} is missing")
            continue
        text = page.read_text(errors="replace")
        if not re.search(r"<img [^>]*src=", text):
            problems.append(f"{page} contains no image")
        uncaptioned = uncaptioned_images(text)
        if uncaptioned:
            problems.append(f"{page}: {uncaptioned} image(s) without a figure caption")
        for marker in ERROR_MARKERS:
            if marker in text:
                problems.append(f"{page} contains {marker!r}")
    return problems


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0] if argv else "_build/html")
    problems = check(root, Path("_toc.yml"))
    for p in problems:
        print("book check:", p)
    n = len(chapter_files(Path("_toc.yml")))
    print(f"book check: {n} chapter pages, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
