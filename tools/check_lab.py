"""Check that ``make lab`` runs the chapters with the interpreter that ``make test`` runs them with.

Usage: ``.venv/bin/python tools/check_lab.py``; exits non-zero when they differ.

``make test`` executes the notebooks with nbval, which starts the kernel named in each notebook
(``python3``) through jupyter_client in ``.venv``; ``make lab`` starts JupyterLab from ``.venv``,
which resolves the same name through the same kernel-spec search path. A ``python3`` kernel spec
installed elsewhere (for example in ``~/.local/share/jupyter/kernels``) would take precedence in
both and point at another Python; this check catches it, and that every chapter names ``python3``.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path


def kernel_interpreter(name: str = "python3") -> str:
    """Path of the interpreter the kernel ``name`` starts when launched from this Python.

    jupyter_client replaces a bare ``python`` (or ``python3``, ``python3.X``) in a kernel's
    command by the launching interpreter, as JupyterLab and nbval both do.
    """
    from jupyter_client.kernelspec import KernelSpecManager

    spec = KernelSpecManager().get_kernel_spec(name)
    exe = spec.argv[0]
    bare = {"python", f"python{sys.version_info[0]}", "python%i.%i" % sys.version_info[:2]}
    if exe in bare:
        exe = sys.executable
    return os.path.abspath(shutil.which(exe) or exe)


def main() -> int:
    problems = []
    names = set()
    for nb in sorted(Path("notebooks").glob("*.ipynb")) + sorted(Path("book").glob("*.ipynb")):
        names.add(json.loads(nb.read_text())["metadata"].get("kernelspec", {}).get("name", "python3"))
    if names != {"python3"}:
        problems.append(f"the notebooks name kernels {sorted(names)}, expected only 'python3'")
    ours = os.path.abspath(sys.executable)
    theirs = kernel_interpreter("python3")
    if theirs != ours:
        problems.append(f"kernel 'python3' starts {theirs}, not the project's {ours}")
    for p in problems:
        print("lab check:", p)
    print(f"lab check: kernel 'python3' -> {theirs}" + ("" if problems else " (the interpreter of make test)"))
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
