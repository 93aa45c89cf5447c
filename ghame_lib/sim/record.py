"""rerun logging of a simulated batch to one ``.rrd`` file.

Layout: one entity path per case, ``/case_000`` (the nominal case first in
the thesis sweep), with one scalar series per signal below it
(``/case_000/n_z``, ``/case_000/delta_e`` ...), all on the ``time`` timeline
(a duration in seconds).  Values are logged in the units a reader expects
on a plot: ``g`` for load factors, degrees for angles, deg/s for rates, m/s
and m.  A blueprint lays out one time-series panel per quantity with every
case in it; the first case is drawn thick and red, as in the thesis figures.

Open a recording with ``rerun FILE.rrd``.  :func:`rrd_contents` reads one
back through the bundled ``rerun rrd print`` command (used by the tests).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

__all__ = ["SIGNALS", "PANELS", "entity_path", "write_rrd", "blueprint", "rrd_contents", "rerun_cli"]

SIGNALS = {
    # name in the recording: (key in SimResult.signals, factor to display unit, label)
    "n_z": ("n_z", 1.0, "n_z [g]"),
    "n_z_ref": ("n_z_ref", 1.0, "n_z reference [g]"),
    "delta_e": ("delta_e", np.rad2deg(1.0), "elevon deflection [deg]"),
    "delta_e_cmd": ("delta_e_cmd", np.rad2deg(1.0), "elevon command [deg]"),
    "delta_e_rate": ("delta_e_rate", np.rad2deg(1.0), "elevon deflection rate [deg/s]"),
    "q": ("q", np.rad2deg(1.0), "pitch rate [deg/s]"),
    "alpha": ("alpha", np.rad2deg(1.0), "angle of attack [deg]"),
    "V": ("V", 1.0, "airspeed [m/s]"),
    "altitude": ("altitude", 1.0, "altitude [m]"),
    "throttle": ("throttle", 1.0, "throttle [-]"),
}
"""Recorded signals: recording name -> (result signal, unit factor, label)."""

PANELS = (
    ("n_z and reference [g]", ("n_z", "n_z_ref")),
    ("elevon deflection and command [deg]", ("delta_e", "delta_e_cmd")),
    ("elevon deflection rate [deg/s]", ("delta_e_rate",)),
    ("pitch rate q [deg/s]", ("q",)),
    ("angle of attack [deg]", ("alpha",)),
    ("airspeed V [m/s]", ("V",)),
    ("altitude [m]", ("altitude",)),
    ("throttle [-]", ("throttle",)),
)
"""Blueprint panels: title and the signals drawn in it."""


def entity_path(case: int, signal: str | None = None) -> str:
    """Entity path of a case (and one of its signals)."""
    base = f"/case_{case:03d}"
    return base if signal is None else f"{base}/{signal}"


def blueprint(n_cases: int, columns: int = 2):
    """The panel layout: a grid of time-series views, every case in each."""
    import rerun.blueprint as rrb

    views = []
    for title, sigs in PANELS:
        contents = [entity_path(c, s) for s in sigs for c in range(n_cases)]
        views.append(rrb.TimeSeriesView(origin="/", contents=contents, name=title))
    return rrb.Blueprint(rrb.Grid(*views, grid_columns=columns), collapse_panels=False)


def write_rrd(path, result, labels=None, app_id: str = "ghame_nonlinear_sim",
              highlight: int | None = 0, every: int = 1) -> Path:
    """Log a batch to one ``.rrd`` file.

    Parameters
    ----------
    path : str or Path
        Output file; written atomically (a temporary file in the same directory,
        renamed over ``path`` when complete).
    result : SimResult
        A batch; its ``signals`` must hold every entry of :data:`SIGNALS`
        (SI units: rad, rad/s, m/s, m; ``n_z`` in g).
    labels : list of str, optional
        One label per case (flight point, multipliers), logged as series names.
    highlight : int or None
        Case drawn thick and red (the nominal one).
    every : int
        Log every ``every``-th sample (1: all; a 65-case, 70 s batch at 0.01 s is
        about 75 MB).

    Returns
    -------
    Path
    """
    import rerun as rr

    path = Path(path)
    missing = [k for k, (src, _, _) in SIGNALS.items() if src not in result.signals]
    if missing:
        raise ValueError(f"the result lacks signals {missing} needed for the recording")
    n = result.n_cases
    labels = labels or [f"case {c}" for c in range(n)]
    if len(labels) != n:
        raise ValueError(f"{len(labels)} labels for {n} cases")
    every = int(every)
    if every < 1:
        raise ValueError(f"every = {every} must be a positive integer")
    from ghame_lib.outputs import atomic_path, check_output_path

    check_output_path(path, "recording")
    # written to a temporary file in the same directory and renamed over ``path`` only when
    # complete: an interrupted run leaves the previous recording untouched and no partial file
    with atomic_path(path, suffix=".rrd") as tmp:
        rec = rr.RecordingStream(app_id)
        rec.save(str(tmp))
        try:
            time = rr.TimeColumn("time", duration=np.asarray(result.t, float)[::every])
            for c in range(n):
                thick = highlight is not None and c == highlight
                for name, (src, factor, label) in SIGNALS.items():
                    ent = entity_path(c, name)
                    style = dict(names=f"{labels[c]}: {label}", widths=3.0 if thick else 1.0)
                    if thick:
                        style["colors"] = [220, 20, 20]
                    rec.log(ent, rr.SeriesLines(**style), static=True)
                    y = np.asarray(result.signals[src][c], float)[::every] * factor
                    rec.send_columns(ent, indexes=[time], columns=rr.Scalars.columns(scalars=y))
            rec.send_blueprint(blueprint(n))
            rec.flush()
        finally:
            rec.disconnect()
    return path


def rerun_cli() -> str:
    """Path of the ``rerun`` command bundled with rerun-sdk."""
    cand = Path(sys.executable).with_name("rerun")
    if cand.exists():
        return str(cand)
    found = shutil.which("rerun")
    if found is None:
        raise RuntimeError("the rerun command (from rerun-sdk) is not on PATH")
    return found


_CHUNK = re.compile(r"^Chunk\(\S+\) with (\d+) rows .* - (\S+) - data columns: \[(.*)\]\s*$")


def rrd_contents(path) -> dict[str, dict[str, int]]:
    """Rows per entity and data column of a recording, read with ``rerun rrd print``.

    Returns ``{entity_path: {column: rows}}``; rows of a column are summed over chunks.
    """
    env = dict(os.environ, RERUN_ANALYTICS="0")
    proc = subprocess.run([rerun_cli(), "rrd", "print", str(path)], capture_output=True,
                          text=True, env=env, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"rerun rrd print {path} failed: {proc.stderr.strip()[-500:]}")
    out: dict[str, dict[str, int]] = {}
    for line in proc.stdout.splitlines():
        m = _CHUNK.match(line.strip())
        if not m:
            continue
        rows, ent, cols = int(m.group(1)), m.group(2), m.group(3).split()
        d = out.setdefault(ent, {})
        for col in cols:
            d[col] = d.get(col, 0) + rows
    return out
