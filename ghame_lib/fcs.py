"""The short-period flight control system of the thesis (its Fig. 8), as LTI blocks.

Structure (thesis Eq. 25, Fig. 8)::

    r --> C_ff --> r_ff --(+)--> e --> C_i(s) * 1/s --> u_i --(+)--> u --(+)--> delta_e_cmd --> G_a --> delta_e --> G_sp --> n_z, q
                          ^ -                               - ^         ^ d_i
                          |                                   |
                          y = n_z + d_o                C_q * q

with ``C_i = K_i (s + z_i)/(s + p_i)``, ``C_q = K_q`` and ``C_ff = K_ff (s + z_ff)/(s + p_ff)``.
The control law is therefore

    u = C_i/s * (C_ff r - y) - C_q q,         y = n_z + d_o,  delta_e_cmd = u + d_i,

i.e. ``u = -C [y; q] + (C_i/s) C_ff r`` with the *negative-feedback* controller
``C = [C_i/s, C_q]`` -- the matrix ``K`` that the thesis passes to MATLAB's
``loopsens(G_asp, K)`` (its section 4.2, step 8).  Both published controllers
have negative ``K_i`` and ``K_q`` because the elevator-to-``n_z`` and
elevator-to-``q`` DC gains of the airframe are negative.

Analysis points (REPRODUCTION.md): ``r`` (reference), ``d_i`` (added to the
controller output before the actuator), ``d_o`` (added to the measured load
factor), ``u`` (the controller output, delta_e,cmd without d_i), ``y`` (the
measured load factor n_z + d_o), ``n_z`` and ``q`` (plant outputs), ``e``
(tracking error), ``delta_e`` (actuator output).  With all loops closed and
``G = G_asp`` the (n_z, q) plant:

* ``d_o -> y``  is ``S_O`` (the n_z entry of the output sensitivity, 1 at high frequency),
* ``d_o -> u``  is ``-K S_O`` (thesis name "-KS_O", the n_z column),
* ``d_i -> n_z`` (= ``d_i -> y``) is ``S_O G`` (n_z row),
* ``d_i -> u``  is ``-T_I`` (``T_I = K G (I + K G)^{-1}``; thesis name "T_i"),
* ``r -> y``    is the n_z tracking response ``T_ref``.

Units: n_z in g, q in rad/s, deflections in rad (those of the short-period model).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import control as ct
import numpy as np

from ghame_lib.actuators import actuator_ss

CONTROLLER_KEYS = ("Ki", "zi", "pi", "Kq", "Kff", "zff", "pff")
"""Keys of a controller dict / of the JSON ``controller`` object (ARCHITECTURE.md)."""

# Thesis Eq. 28 ("The tuned controllers for the nominal FP design and for the
# full grid design"), transcribed digit for digit:
#   nominal: C_i = -3.7014(s + 0.9311)/(s + 3.25), C_q = -24.587, C_ff = 0.80293(s + 1.182)/(s + 0.9454)
#   grid:    C_i = -4.0888(s + 0.8258)/(s + 2.434), C_q = -34.412, C_ff = 0.62306(s + 1.466)/(s + 0.9135)
PUBLISHED_CONTROLLERS = {
    "thesis-nominal": {"Ki": -3.7014, "zi": 0.9311, "pi": 3.25, "Kq": -24.587,
                       "Kff": 0.80293, "zff": 1.182, "pff": 0.9454},
    "thesis-grid": {"Ki": -4.0888, "zi": 0.8258, "pi": 2.434, "Kq": -34.412,
                    "Kff": 0.62306, "zff": 1.466, "pff": 0.9135},
}

CONTROLLER_MAX_ABS = 1e5
"""Largest accepted magnitude of a controller value (the published ones are below 40); beyond it
the closed-loop matrices lose all precision (Kq = 1e6, Ki = 1e308 gave NaN or singular systems)."""

ACCEPTED_NAMES = ("thesis-nominal", "thesis-grid", "ours-nominal", "ours-grid")
"""Every controller name the CLI accepts (besides a JSON file); ``ours-*`` are resolved in
:func:`ghame_lib.designs.resolve_controller`."""

ANALYSIS_INPUTS = ("r", "d_i", "d_o")
"""Exogenous analysis inputs of :func:`closed_loop`."""
ANALYSIS_OUTPUTS = ("y", "u", "n_z", "q", "e", "delta_e", "delta_e_cmd")
"""Measured signals available from :func:`closed_loop`."""


# --- controller data -----------------------------------------------------------

def validate_controller(ctrl: dict) -> dict:
    """Check a controller dict and return a clean copy with float values.

    Raises ``ValueError`` naming the missing/extra/non-finite/out-of-range key, ``TypeError``
    naming a value that is not a number (``true``, ``"-34.4"``).  Values must lie within
    ``+-CONTROLLER_MAX_ABS``.
    """
    if not isinstance(ctrl, dict):
        raise ValueError(f"a controller must be a dict with keys {list(CONTROLLER_KEYS)}, got {type(ctrl).__name__}")
    missing = [k for k in CONTROLLER_KEYS if k not in ctrl]
    extra = [k for k in ctrl if k not in CONTROLLER_KEYS]
    if missing or extra:
        raise ValueError(f"controller keys must be exactly {list(CONTROLLER_KEYS)}; "
                         f"missing {missing}, unexpected {extra}")
    out = {}
    for k in CONTROLLER_KEYS:
        raw = ctrl[k]
        # a number, not something that converts to one: true -> 1.0 and "-34.4" are refused
        if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, float, np.integer, np.floating)):
            raise TypeError(f"controller value {k} = {raw!r} is not a number (got {type(raw).__name__})")
        v = float(raw)
        if not math.isfinite(v):
            raise ValueError(f"controller value {k} = {v} is not finite")
        if abs(v) > CONTROLLER_MAX_ABS:
            raise ValueError(f"controller value {k} = {v:g} is outside [-{CONTROLLER_MAX_ABS:g}, "
                             f"{CONTROLLER_MAX_ABS:g}] (the published values are below 40 in magnitude)")
        out[k] = v
    return out


def load_controller(spec) -> dict:
    """A controller dict from a published name, a dict, or a JSON file.

    Parameters
    ----------
    spec : str, pathlib.Path or dict
        ``"thesis-nominal"`` / ``"thesis-grid"`` (thesis Eq. 28), a dict with
        keys :data:`CONTROLLER_KEYS`, or the path of a JSON file written by
        ``tune --out`` (either the bare controller object or an object with a
        ``"controller"`` entry).
    """
    if isinstance(spec, dict):
        return validate_controller(spec)
    if isinstance(spec, str) and spec in PUBLISHED_CONTROLLERS:
        return dict(PUBLISHED_CONTROLLERS[spec])
    if not isinstance(spec, (str, Path)):
        raise TypeError(f"a controller is a name, a JSON file or a dict, got {type(spec).__name__}")
    path = Path(spec)
    if not path.is_file():
        raise ValueError(f"controller {str(spec)!r} is none of {', '.join(ACCEPTED_NAMES)} "
                         f"and not an existing JSON file")
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"controller file {str(path)!r} is not a text (UTF-8 JSON) file") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"controller file {str(path)!r} is not valid JSON: {exc}") from None
    except OSError as exc:
        raise ValueError(f"controller file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    if isinstance(data, dict) and "controller" in data and isinstance(data["controller"], dict):
        data = data["controller"]
    try:
        return validate_controller(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"controller file {str(path)!r}: {exc}") from None


def save_controller(ctrl: dict, path) -> None:
    """Write a controller dict as the JSON object ``{"controller": {...}}``."""
    from ghame_lib.outputs import atomic_write_text

    # atomic: an interrupted or failing write leaves the previous file untouched
    atomic_write_text(path, json.dumps({"controller": validate_controller(ctrl)}, indent=2) + "\n")


# --- LTI blocks ----------------------------------------------------------------

def actuator() -> ct.StateSpace:
    """Second-order actuator G_a (50 rad/s, zeta 0.7): ``delta_e_cmd -> delta_e`` [rad]."""
    return actuator_ss("delta_e")


def controller_blocks(ctrl) -> dict:
    """The three controller blocks as named python-control transfer functions.

    Returns a dict with

    * ``"C_i"``: ``K_i (s + z_i) / (s (s + p_i))`` (the integrator of Fig. 8
      included), input ``e``, output ``u_i``;
    * ``"C_q"``: ``K_q``, input ``q``, output ``u_q``;
    * ``"C_ff"``: ``K_ff (s + z_ff)/(s + p_ff)``, input ``r``, output ``r_ff``.
    """
    c = load_controller(ctrl)
    return {
        "C_i": ct.tf([c["Ki"], c["Ki"] * c["zi"]], [1.0, c["pi"], 0.0],
                     inputs="e", outputs="u_i", name="C_i"),
        "C_q": ct.tf([c["Kq"]], [1.0], inputs="q", outputs="u_q", name="C_q"),
        "C_ff": ct.tf([c["Kff"], c["Kff"] * c["zff"]], [1.0, c["pff"]],
                      inputs="r", outputs="r_ff", name="C_ff"),
    }


def _short_period(plant) -> ct.StateSpace:
    """The plant as a StateSpace with input ``delta_e`` and outputs ``n_z``, ``q``."""
    if not isinstance(plant, ct.StateSpace):
        try:
            plant = ct.ss(plant)
        except Exception:
            raise ValueError(f"plant must be a control.StateSpace, got {type(plant).__name__}") from None
    ins, outs = list(plant.input_labels), list(plant.output_labels)
    if "delta_e" in ins and "n_z" in outs and "q" in outs:
        sub = plant[[outs.index("n_z"), outs.index("q")], [ins.index("delta_e")]]
    elif plant.ninputs == 1 and plant.noutputs == 2:
        sub = plant  # unnamed: assume (delta_e) -> (n_z, q) in this order
    else:
        raise ValueError("the short-period plant needs input 'delta_e' and outputs 'n_z', 'q' "
                         f"(got inputs {ins}, outputs {outs})")
    return ct.ss(sub.A, sub.B, sub.C, sub.D, inputs=["delta_e"], outputs=["n_z", "q"],
                 states=[f"sp_{s}" for s in sub.state_labels], name="G_sp")


def actuated_plant(plant) -> ct.StateSpace:
    """``G_asp = G_sp G_a``: input ``delta_e_cmd`` [rad], outputs ``n_z`` [g], ``q`` [rad/s].

    ``plant`` is the short-period model (input ``delta_e``, outputs ``n_z``,
    ``q``); thesis Eq. 22-23 give G_asp for the nominal model.
    """
    sp = _short_period(plant)
    return ct.interconnect([actuator(), sp], inputs="delta_e_cmd", outputs=["n_z", "q"],
                           name="G_asp")


def feedback_controller(ctrl) -> ct.StateSpace:
    """The feedback part ``C = [C_i/s, C_q]``: inputs ``n_z``, ``q``; output ``u``.

    Negative-feedback convention: the loop is closed with ``u = -C [n_z; q]``
    (MATLAB's ``loopsens(P, C)`` / ``diskmargin(P, C)`` with ``P =``
    :func:`actuated_plant`).  ``C_ff`` acts outside the loop and is not part of ``C``.
    """
    b = controller_blocks(ctrl)
    ci = ct.ss(b["C_i"])
    cq = ct.ss(b["C_q"])
    A = ci.A
    B = np.hstack([ci.B, np.zeros((ci.nstates, 1))])
    C = ci.C
    D = np.hstack([ci.D, cq.D])
    return ct.ss(A, B, C, D, inputs=["n_z", "q"], outputs=["u"],
                 states=[f"C_i_{k}" for k in range(ci.nstates)], name="C")


def _sums() -> list:
    return [
        ct.summing_junction(["n_z", "d_o"], "y", name="sum_y"),
        ct.summing_junction(["r_ff", "-y"], "e", name="sum_e"),
        ct.summing_junction(["u_i", "-u_q"], "u", name="sum_u"),
        ct.summing_junction(["u", "d_i"], "delta_e_cmd", name="sum_cmd"),
    ]


def _as_list(x) -> list:
    return [x] if isinstance(x, str) else list(x)


def closed_loop(plant, ctrl, inputs=ANALYSIS_INPUTS, outputs=("y", "u")) -> ct.StateSpace:
    """Closed-loop transfer between analysis points of Fig. 8 (built with ``interconnect``).

    Parameters
    ----------
    plant : control.StateSpace
        Short-period model, input ``delta_e`` [rad], outputs ``n_z`` [g], ``q`` [rad/s].
    ctrl : dict or str
        Controller (see :func:`load_controller`).
    inputs : str or sequence of str
        Among :data:`ANALYSIS_INPUTS` (``r``, ``d_i``, ``d_o``).
    outputs : str or sequence of str
        Among :data:`ANALYSIS_OUTPUTS`.

    Returns
    -------
    control.StateSpace
        Named closed loop; e.g. ``closed_loop(G, c, "d_o", "y")`` is ``S_O``,
        ``closed_loop(G, c, "d_o", "u")`` is ``-K S_O``, ``("d_i", "n_z")`` is
        ``S_O G`` and ``("d_i", "u")`` is ``-T_I`` (see the module docstring).
    """
    inputs, outputs = _as_list(inputs), _as_list(outputs)
    bad_in = [s for s in inputs if s not in ANALYSIS_INPUTS]
    bad_out = [s for s in outputs if s not in ANALYSIS_OUTPUTS]
    if bad_in or bad_out:
        raise ValueError(f"unknown analysis point(s) {bad_in + bad_out}; inputs must be among "
                         f"{list(ANALYSIS_INPUTS)}, outputs among {list(ANALYSIS_OUTPUTS)}")
    blocks = controller_blocks(ctrl)
    systems = [actuator(), _short_period(plant), *_sums(),
               ct.ss(blocks["C_i"]), ct.ss(blocks["C_q"]), ct.ss(blocks["C_ff"])]
    return ct.interconnect(systems, inputs=inputs, outputs=outputs, name="closed_loop",
                           check_unused=False)


def is_stabilising(plant, ctrl, min_decay: float = 0.0) -> bool:
    """Whether every closed-loop pole has real part below ``-min_decay`` [1/s]."""
    cl = closed_loop(plant, ctrl, inputs=ANALYSIS_INPUTS, outputs=ANALYSIS_OUTPUTS)
    return bool(np.all(np.linalg.eigvals(cl.A).real < -min_decay))


# --- tunable structure (for ghame_lib.robust.tune) --------------------------------

def tunable_blocks():
    """The thesis's tunable blocks (Eq. 25, its section 4.2 step 4), initial values as there.

    ``C_i`` is the TF ``(n1 s + n0) / (s^2 + d1 s)`` -- ``K_i (s + z_i)/(s + p_i)``
    times the integrator (constant denominator coefficient fixed at 0);
    ``C_q`` a gain; ``C_ff`` the TF ``(n1 s + n0)/(s + d0)``.  Initial values:
    numerators and denominators ``[1 1]``, gain 0 (as the thesis's ``tunableTF``
    and ``tunableGain`` set-up).
    """
    from ghame_lib.robust.blocks import TunableGain, TunableTF
    return [
        TunableTF("C_i", "e", "u_i", num=[1.0, 1.0], den=[1.0, 1.0, 0.0],
                  num_free=[True, True], den_free=[False, True, False]),
        TunableGain("C_q", "q", "u_q", value=0.0),
        TunableTF("C_ff", "r", "r_ff", num=[1.0, 1.0], den=[1.0, 1.0]),
    ]


def parametrization(blocks=None, unit_dc_prefilter: bool = False):
    """The tuner's parameter vector for :func:`tunable_blocks` (optionally ``C_ff(0) = 1``)."""
    from ghame_lib.robust.blocks import Parametrization
    blocks = tunable_blocks() if blocks is None else blocks
    ties = [({"C_ff.n0": 1.0, "C_ff.d0": -1.0}, 0.0)] if unit_dc_prefilter else None
    return Parametrization(blocks, ties)


def controller_from_values(values: dict) -> dict:
    """Controller dict (Ki zi pi Kq Kff zff pff) from the blocks' free parameters.

    ``values`` maps block name to its free-parameter vector (``n1, n0, d1`` for
    ``C_i``; ``K`` for ``C_q``; ``n1, n0, d0`` for ``C_ff``), as
    :meth:`Parametrization.values` returns.
    """
    ci, cq, cff = (np.asarray(values[k], float) for k in ("C_i", "C_q", "C_ff"))
    for label, v in (("C_i", ci[0]), ("C_ff", cff[0])):
        if v == 0:
            raise ValueError(f"{label} has a zero leading numerator coefficient: no K(s + z) form")
    return {"Ki": float(ci[0]), "zi": float(ci[1] / ci[0]), "pi": float(ci[2]), "Kq": float(cq[0]),
            "Kff": float(cff[0]), "zff": float(cff[1] / cff[0]), "pff": float(cff[2])}


def values_from_controller(ctrl) -> np.ndarray:
    """The full free-parameter vector ``theta`` (C_i, C_q, C_ff) of a controller dict."""
    c = load_controller(ctrl)
    return np.array([c["Ki"], c["Ki"] * c["zi"], c["pi"], c["Kq"],
                     c["Kff"], c["Kff"] * c["zff"], c["pff"]])


class _UncertainPlant:
    """An uncertain short-period model seen through :func:`_short_period` (names fixed)."""

    def __init__(self, unc):
        self._unc = unc
        self.n_parameters = int(unc.n_parameters)
        self.names = list(unc.names)
        self.nominal = _short_period(unc.nominal)

    def at_delta(self, delta):
        return _short_period(self._unc.at_delta(delta))

    def values_of(self, delta):
        return self._unc.values_of(delta)


LOOP_INPUTS = ("r", "d_i", "d_o")
LOOP_OUTPUTS = ("y", "u", "n_z", "q", "e", "delta_e")


def loop_model(plant, blocks=None, name: str = "fcs"):
    """Fig. 8 as a :class:`ghame_lib.robust.loops.LoopModel` (blocks pulled out).

    ``plant`` is a short-period StateSpace or an uncertain model
    (:class:`ghame_lib.uncertainty.UncertainSS`) with input ``delta_e`` and
    outputs ``n_z``, ``q``.  ``blocks`` defaults to :func:`tunable_blocks`
    (pass the blocks of the :class:`Parametrization` you tune).
    """
    from ghame_lib.robust.loops import LoopModel
    blocks = tunable_blocks() if blocks is None else blocks
    sp = _UncertainPlant(plant) if hasattr(plant, "at_delta") else _short_period(plant)
    return LoopModel([actuator(), sp, *_sums()], blocks, list(LOOP_INPUTS), list(LOOP_OUTPUTS),
                     name=name)


def nmp_zero(plant) -> float:
    """The right-half-plane zero of ``delta_e_cmd -> n_z`` of a (nominal) plant [rad/s]."""
    G = plant.nominal if hasattr(plant, "at_delta") else plant
    z = ct.tf(actuated_plant(G)[0, 0]).zeros()
    rhp = np.real(z[(np.real(z) > 0) & (np.abs(np.imag(z)) < 1e-9)])
    if rhp.size == 0:
        raise ValueError("the n_z channel has no real right-half-plane zero")
    return float(np.min(rhp))
