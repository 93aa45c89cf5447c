"""Checks of the numeric arguments of the toolkit's entry points, with messages that name them.

Examples
--------
>>> count("starts", 5, 1)
5
>>> number("gap", 0.01, lo=0)
0.01
>>> number("time_budget_s", 0, lo=0, strict=True)
Traceback (most recent call last):
...
ValueError: time_budget_s = 0 must be a finite number > 0
"""

from __future__ import annotations

import numpy as np

__all__ = ["count", "number"]


def count(name: str, value, lo: int, hi: int | None = None) -> int:
    """``value`` as an integer in ``[lo, hi]`` (``hi=None``: no upper limit).

    Parameters
    ----------
    name : str
        How the messages name the argument.
    value : object
        The argument.
    lo, hi : int
        The range (``hi=None``: none above).

    Raises
    ------
    TypeError
        For anything but an integer (``bool`` included).
    ValueError
        Outside the range.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} = {value!r} must be an integer")
    if value < lo or (hi is not None and value > hi):
        raise ValueError(f"{name} = {value} must be between {lo} and {hi}" if hi is not None
                         else f"{name} = {value} must be at least {lo}")
    return int(value)


def number(name: str, value, lo: float | None = None, strict: bool = False) -> float:
    """``value`` as a finite float, at least ``lo`` (above it with ``strict``) when ``lo`` is given.

    Parameters
    ----------
    name : str
        How the messages name the argument.
    value : object
        The argument.
    lo : float, optional
        The lower limit.
    strict : bool
        Whether ``value`` must exceed ``lo`` (otherwise equal is allowed).

    Raises
    ------
    TypeError
        For anything but a real number (``bool`` included).
    ValueError
        For inf, NaN or a value below the limit.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} = {value!r} must be a number")
    low = lo is not None and (value <= lo if strict else value < lo)
    if not np.isfinite(value) or low:
        limit = "" if lo is None else f" {'>' if strict else '>='} {lo}"
        raise ValueError(f"{name} = {value} must be a finite number{limit}")
    return float(value)
