"""Extract rerun's web viewer from the pinned ``rerun-sdk`` into ``_assets/rerun-viewer/``, so that
the book can show its recordings in the page with no network.

Usage: ``python tools/install_rerun_viewer.py [DEST]`` (default ``_assets/rerun-viewer``).

The ``rerun`` command of the ``rerun-sdk`` wheel (pinned in ``environment.txt``) embeds a web
viewer of its own version, the one that reads the recordings that version writes. Run as
``rerun --serve-web`` it serves that viewer over HTTP; this script starts it on a free port of
``127.0.0.1``, downloads its static files (``index.html``, ``re_viewer.js``,
``re_viewer_bg.wasm``, icons) and stops it. ``index.html`` is edited to load no web fonts from
the network. The files are about 43 MB, most of it the WebAssembly viewer; a file ``VERSION``
records the rerun version, and a copy of that version is not extracted again.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

FILES = ("index.html", "re_viewer.js", "re_viewer_bg.wasm", "favicon.ico", "apple-touch-icon.png", "sw.js")


def rerun_version() -> str:
    from importlib.metadata import version

    return version("rerun-sdk")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rerun_command() -> str:
    cand = Path(sys.executable).with_name("rerun")
    if not cand.exists():
        raise SystemExit(f"{cand} not found: is rerun-sdk installed in this environment?")
    return str(cand)


def offline_index(html: str) -> str:
    """The viewer's ``index.html`` without the web-font links (the system font is used) and without
    the analytics snippet (which only runs on rerun's own site)."""
    html = re.sub(r'\s*<link rel="preconnect"[^>]*/>', "", html)
    html = re.sub(r'\s*<link\s+href="https://fonts\.googleapis\.com[^>]*/>', "", html, flags=re.S)
    html = re.sub(r'\s*if \(window\.location\.hostname == "app\.rerun\.io"\) \{.*?\n      \}\n', "\n", html,
                  count=1, flags=re.S)
    return html


def install(dest: Path) -> None:
    version = rerun_version()
    stamp = dest / "VERSION"
    if stamp.exists() and stamp.read_text().strip() == version and all((dest / f).exists() for f in FILES[:3]):
        print(f"rerun viewer {version}: already in {dest}")
        return
    web, grpc = free_port(), free_port()
    env = dict(os.environ, RERUN_ANALYTICS="0")
    proc = subprocess.Popen([rerun_command(), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web),
                             "--port", str(grpc)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        base = f"http://127.0.0.1:{web}/"
        t0 = time.time()
        while True:
            try:
                urllib.request.urlopen(base + "index.html", timeout=2).read(1)
                break
            except OSError:
                if time.time() - t0 > 60 or proc.poll() is not None:
                    raise SystemExit("rerun --serve-web did not start")
                time.sleep(0.3)
        dest.mkdir(parents=True, exist_ok=True)
        for name in FILES:
            data = urllib.request.urlopen(base + name, timeout=120).read()
            if name == "index.html":
                data = offline_index(data.decode()).encode()
            (dest / name).write_bytes(data)
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    stamp.write_text(version + "\n")
    size = sum((dest / f).stat().st_size for f in FILES)
    print(f"rerun viewer {version}: {len(FILES)} files, {size / 1e6:.1f} MB -> {dest}")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    install(Path(argv[0] if argv else "_assets/rerun-viewer"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
