"""Loop transfer functions and sensitivities of a plant and a feedback controller.

A counterpart of MATLAB's ``loopsens(P, C)`` for the negative-feedback loop
``u = -C y`` around the plant ``y = P u`` (disturbances ``d_i`` added to
``u`` before the plant and ``d_o`` added to ``y`` before the controller):

==========  =============================  ===================================
name        formula                        meaning
==========  =============================  ===================================
``Li``      ``C P``                        loop broken at the plant input
``Lo``      ``P C``                        loop broken at the plant output(s)
``Si``      ``(I + C P)^-1``               input sensitivity
``Ti``      ``C P (I + C P)^-1``           input complementary sensitivity
``So``      ``(I + P C)^-1``               output sensitivity (``d_o -> y``)
``To``      ``P C (I + P C)^-1``           output complementary sensitivity
``PSi``     ``P (I + C P)^-1``             ``d_i -> y`` (``S_O G`` of the thesis)
``CSo``     ``C (I + P C)^-1``             ``-(d_o -> u)`` (``K S_O``)
==========  =============================  ===================================

Built from state-space algebra with python-control (``feedback``), keeping
signal names: inputs/outputs of ``Li``, ``Si``, ``Ti`` are the plant inputs,
those of ``Lo``, ``So``, ``To`` the plant outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from ghame_lib.robust.hinf import check_system

__all__ = ["LoopSens", "loopsens", "loop_at_channel", "output_loop"]


@dataclass(frozen=True)
class LoopSens:
    """Loop transfer functions of ``u = -C y`` around ``P`` (see module docstring).

    Built by :func:`loopsens`; the formulas are in the module docstring.

    Attributes
    ----------
    Li, Si, Ti : control.StateSpace
        Loop ``C P``, input sensitivity and complementary sensitivity (plant-input signals).
    Lo, So, To : control.StateSpace
        Loop ``P C``, output sensitivity and complementary sensitivity (plant-output signals).
    PSi : control.StateSpace
        ``P (I + C P)^-1``, plant inputs to plant outputs (``d_i -> y``).
    CSo : control.StateSpace
        ``C (I + P C)^-1``, plant outputs to plant inputs (``-(d_o -> u)``).
    poles : numpy.ndarray
        Closed-loop poles (eigenvalues of the state matrix of ``To``), complex, rad/s.
    stable : bool
        Whether every closed-loop pole has real part ``< -tol``.
    """

    Li: ct.StateSpace
    Lo: ct.StateSpace
    Si: ct.StateSpace
    Ti: ct.StateSpace
    So: ct.StateSpace
    To: ct.StateSpace
    PSi: ct.StateSpace
    CSo: ct.StateSpace
    poles: np.ndarray
    stable: bool


def _named(sys, inputs, outputs, name):
    sys = ct.ss(sys)
    return ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=list(inputs), outputs=list(outputs), name=name)


def _identity(n):
    return ct.ss([], [], [], np.eye(n))


def loopsens(P, C, tol: float = 1e-9) -> LoopSens:
    """Loop transfer functions and sensitivities of the loop ``u = -C y``, ``y = P u``.

    Parameters
    ----------
    P : control.StateSpace
        Plant, ``m`` inputs and ``p`` outputs.
    C : control.StateSpace
        Controller with ``p`` inputs (plant outputs) and ``m`` outputs (plant inputs).
    tol : float
        Closed-loop poles with real part ``>= -tol`` count as unstable.

    Returns
    -------
    LoopSens
    """
    check_system(P, "the plant")
    check_system(C, "the controller")
    P, C = ct.ss(P), ct.ss(C)
    if C.ninputs != P.noutputs or C.noutputs != P.ninputs:
        raise ValueError(
            f"controller has {C.ninputs} inputs and {C.noutputs} outputs, the plant {P.ninputs} inputs "
            f"and {P.noutputs} outputs; need C: plant outputs -> plant inputs"
        )
    u, y = list(P.input_labels), list(P.output_labels)
    Li = ct.series(P, C)   # C P
    Lo = ct.series(C, P)   # P C
    Im, Ip = _identity(P.ninputs), _identity(P.noutputs)
    Si = ct.feedback(Im, Li)
    Ti = ct.feedback(Li, Im)
    So = ct.feedback(Ip, Lo)
    To = ct.feedback(Lo, Ip)
    PSi = ct.feedback(P, C)
    CSo = ct.feedback(C, P)
    poles = np.linalg.eigvals(ct.ss(To).A) if ct.ss(To).nstates else np.zeros(0, complex)
    return LoopSens(
        Li=_named(Li, u, u, "Li"), Lo=_named(Lo, y, y, "Lo"),
        Si=_named(Si, u, u, "Si"), Ti=_named(Ti, u, u, "Ti"),
        So=_named(So, y, y, "So"), To=_named(To, y, y, "To"),
        PSi=_named(PSi, u, y, "PSi"), CSo=_named(CSo, y, u, "CSo"),
        poles=poles, stable=bool(np.all(poles.real < -tol)),
    )


def _index(sys, channel):
    names = list(sys.output_labels)
    if isinstance(channel, str):
        if channel not in names:
            raise KeyError(f"no channel {channel!r}; channels are {names}")
        return names.index(channel)
    k = int(channel)
    if not 0 <= k < len(names):
        raise IndexError(f"channel index {k} out of range 0..{len(names) - 1}")
    return k


def loop_at_channel(L, channel) -> ct.StateSpace:
    """SISO loop seen at one channel of a square loop ``L`` with all other channels closed.

    Equivalent to MATLAB's ``feedback(L, 1, others, others, -1)`` followed by
    selecting the ``(channel, channel)`` entry (thesis ch. 4.2 step 8):
    ``L_kk - L_kr (I + L_rr)^-1 L_rk``.

    Parameters
    ----------
    L : control.StateSpace or LTI
        Square loop transfer function (e.g. ``LoopSens.Lo``), negative feedback assumed.
    channel : str or int
        Output label of ``L`` or its index.

    Returns
    -------
    control.StateSpace
        SISO loop named ``L_<channel>``, input and output labelled ``<channel>``.

    Raises
    ------
    ValueError
        When ``L`` is not square.
    KeyError, IndexError
        When ``channel`` names no output / is out of range.
    """
    L = ct.ss(L)
    if L.ninputs != L.noutputs:
        raise ValueError(f"loop must be square, got {L.noutputs} x {L.ninputs}")
    k = _index(L, channel)
    E = np.eye(L.ninputs)
    E[k, k] = 0.0
    closed = ct.feedback(L, ct.ss([], [], [], E))
    name = list(L.output_labels)[k]
    return _named(closed[k, k], [name], [name], f"L_{name}")


def output_loop(P, C, channel) -> ct.StateSpace:
    """Loop broken at plant output ``channel`` (name or index) with the other outputs closed.

    Parameters
    ----------
    P : control.StateSpace
        Plant, as in :func:`loopsens`.
    C : control.StateSpace
        Controller, plant outputs -> plant inputs, as in :func:`loopsens`.
    channel : str or int
        Plant output label or index.

    Returns
    -------
    control.StateSpace
        SISO loop, :func:`loop_at_channel` applied to ``loopsens(P, C).Lo``.
    """
    return loop_at_channel(loopsens(P, C).Lo, channel)
