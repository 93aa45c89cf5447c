"""A disk cache for expensive results, keyed on their inputs and on the library's code.

Tuning a design takes minutes; several chapters, the report and the CLI need
the same tuned controllers.  :func:`cached` computes a result once and stores
it under ``.cache/`` at the repository root (or ``$GHAME_CACHE_DIR``), keyed on
a name, the JSON of the inputs and a hash of every ``ghame_lib`` source file,
so any change of code or inputs recomputes.  Nothing is ever stored by hand:
a cache entry is only written by the computation it caches.

A lock file serialises concurrent computations of the same entry (two
notebooks executed in parallel wait for one tuning instead of running it twice).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import pickle
import re
from functools import lru_cache
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent
PRESENTATION = ("commands", "report.py", "cli.py", "__main__.py")
"""Parts of the package that only present results (CLI, report): left out of :func:`source_hash`."""


def cache_dir() -> Path:
    """``$GHAME_CACHE_DIR`` if set, else ``<repository>/.cache``."""
    root = os.environ.get("GHAME_CACHE_DIR")
    return Path(root) if root else PACKAGE_ROOT.parent / ".cache"


@lru_cache(maxsize=4)
def source_hash(exclude: tuple = PRESENTATION) -> str:
    """SHA-256 over the paths and contents of the ``.py`` files of ``ghame_lib`` and of its
    data decks, leaving out ``exclude`` (top-level names or package-relative POSIX paths;
    default :data:`PRESENTATION`: only the code that computes)."""
    h = hashlib.sha256()
    for p in sorted(PACKAGE_ROOT.rglob("*.py")):
        rel = p.relative_to(PACKAGE_ROOT)
        if "__pycache__" in p.parts or rel.parts[0] in exclude or rel.as_posix() in exclude:
            continue
        h.update(str(rel).encode())
        h.update(p.read_bytes())
    for p in sorted((PACKAGE_ROOT / "data").glob("*.asc")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def cache_key(name: str, inputs: dict) -> str:
    """Key of an entry: name, inputs (as sorted JSON) and :func:`source_hash`."""
    blob = json.dumps({"name": name, "inputs": inputs, "code": source_hash()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def cached(name: str, inputs: dict, compute, use_cache: bool = True, prune: bool = False):
    """``compute()``, stored as a pickle under :func:`cache_dir` and reused when valid.

    Parameters
    ----------
    name : str
        Entry family (e.g. ``"tune-nominal"``), also the file-name prefix.
    inputs : dict
        Everything the result depends on besides the code (JSON-able).
    compute : callable
        Zero-argument function returning a picklable result.
    use_cache : bool
        ``False`` always recomputes (and does not write).
    prune : bool
        After writing a new entry, delete the other entries of the same ``name``
        (for families with one live entry, such as the report's).

    Returns
    -------
    (result, from_cache : bool)
    """
    if not use_cache:
        return compute(), False
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}-{cache_key(name, inputs)}.pkl"
    with open(folder / f"{path.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if path.is_file():
                try:
                    with open(path, "rb") as fh:
                        return pickle.load(fh), True
                except (pickle.UnpicklingError, EOFError, AttributeError, ImportError):
                    path.unlink(missing_ok=True)  # stale or truncated entry: recompute
            result = compute()
            tmp = path.with_suffix(".tmp")
            with open(tmp, "wb") as fh:
                pickle.dump(result, fh)
            tmp.replace(path)
            if prune:
                _prune(folder, name, path)
            return result, False
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _prune(folder: Path, name: str, keep: Path) -> None:
    """Delete the entries of family ``name`` other than ``keep`` (lock files stay: one may be held)."""
    pattern = re.compile(re.escape(name) + r"-[0-9a-f]{20}\.pkl")
    for old in folder.glob(f"{name}-*.pkl"):
        if old != keep and pattern.fullmatch(old.name):
            old.unlink(missing_ok=True)
