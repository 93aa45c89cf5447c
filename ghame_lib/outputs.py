"""Files the library and the CLI write: checked before the work, written atomically.

* :func:`check_output_path` is called before any expensive work (a tuning, a
  sweep) and raises ``ValueError`` naming the option and the path when the file
  could not be written: its directory is missing or not writable, or the path
  is a directory.  Writability is tried (a probe file is created and removed),
  not guessed from mode bits, which root ignores.
* :func:`atomic_path` yields a temporary path in the target's directory; the
  target is replaced (``os.replace``) only when the block completes, so an
  interrupted or failing write (SIGINT, SIGTERM, an exception) leaves the
  previous file untouched and no partial file behind.

Examples
--------
>>> import tempfile, pathlib
>>> target = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
>>> with atomic_path(target) as tmp:
...     _ = tmp.write_text("done")
>>> target.read_text()
'done'
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

__all__ = ["check_output_path", "atomic_path", "atomic_write_text"]


def check_output_path(path, option: str = "output file") -> Path:
    """Raise ``ValueError`` unless a file can be written at ``path``; return it as a ``Path``.

    Parameters
    ----------
    path : str or Path
        The file to be written (it may exist: it will be replaced).
    option : str
        How the user named it, for the message (e.g. ``"--rrd"``).
    """
    p = Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise ValueError(f"{option} {str(path)!r} is not a file name")
    if p.is_dir():
        raise ValueError(f"{option} {str(p)!r} is a directory, not a file")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"{option} {str(p)!r}: directory {str(parent)!r} does not exist")
    probe = parent / f".{p.name}.{os.getpid()}.{secrets.token_hex(4)}.probe"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600)
    except OSError as exc:
        raise ValueError(f"{option} {str(p)!r}: directory {str(parent)!r} is not writable "
                         f"({exc.strerror or exc})") from None
    os.close(fd)
    probe.unlink(missing_ok=True)
    if p.exists() and not p.is_file():
        raise ValueError(f"{option} {str(p)!r} exists and is not a regular file")
    return p


@contextlib.contextmanager
def atomic_path(path, suffix: str = ".tmp"):
    """Context manager: a temporary path next to ``path``, renamed over it when the block succeeds.

    On any exception (``KeyboardInterrupt`` included) the temporary file is removed and
    ``path`` is left as it was.  ``suffix`` ends the temporary name (``".rrd"`` for writers
    that care about the extension).
    """
    target = Path(path)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.part{suffix}")
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
