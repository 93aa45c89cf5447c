"""Guaranteed robustness over a box of real parameters: robust stability, worst-case gain, worst-case disk margin.

Python counterparts of MATLAB's ``robstab``, ``wcgain`` and ``wcdiskmargin``
for models affine in normalised real parameters ``delta`` in ``[-1, 1]^p``
(:class:`ghame_lib.uncertainty.UncertainSS`).  Every result has two sides:

* a **guaranteed** side, from mixed-mu upper bounds (D,G scalings,
  :mod:`ghame_lib.robust.mu`) on the LFT of every box of a branch-and-bound
  partition (:mod:`ghame_lib.robust.lft`), each proven over **all
  frequencies** ``[0, inf]`` by the Hamiltonian interval test of
  :func:`ghame_lib.robust.mu.certify_frequencies`;
* an **attained** side, from parameters inside the box where the value is
  evaluated exactly (an exact H-infinity norm, or a closed-loop pole on the
  imaginary axis), returned as ``worst_parameters``.

Branch and bound: the box is split in halves along its widest side (ties: the
parameter whose sub-boxes differ most), every new box's centre is evaluated
(raising the attained side), and a box is dropped once its certificate proves
the target ``attained * (1 + gap)``.  It stops when no box is left (gap
reached) or when the time budget or box count is spent; then the remaining
boxes are bounded on their own and the gap reached is reported.

What "guaranteed" means here: the bound holds for every parameter in the box
and every frequency, up to the floating-point rounding of the eigenvalue
problems behind each certificate (see :mod:`ghame_lib.robust.mu`).  Where a
certificate could not cover every frequency, ``guarantee`` says so and the
bound is not claimed beyond the covered intervals.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ghame_lib.robust.arguments import count, number
from ghame_lib.robust.hinf import hinf_norm
from ghame_lib.robust.lft import affine_terms, lft_from_affine
from ghame_lib.robust.mu import Block, certify_frequencies

__all__ = ["RobustResult", "robust_stability", "worst_case_gain", "worst_case_disk_margin",
           "worst_case_multiloop_disk_margin"]


@dataclass(frozen=True)
class RobustResult:
    """Two-sided result of a guaranteed robustness analysis.

    Attributes
    ----------
    quantity : str
        ``"stability_margin"`` (factor by which the box may grow), ``"gain"``
        (worst-case H-infinity gain) or ``"disk_alpha"`` (worst-case disk size).
    lower, upper : float
        The true worst-case value lies in ``[lower, upper]``.  For a gain the
        guaranteed side is ``upper``; for a margin or a disk size it is ``lower``.
    guaranteed : float
        The guaranteed side (``upper`` for a gain, ``lower`` for a margin).
    attained : float
        The side attained at ``worst_parameters``.
    gap : float
        ``upper / lower - 1``.
    worst_parameters : ndarray
        Normalised deviations where ``attained`` is attained.
    worst_frequency : float
        Frequency [rad/s] where it is attained.
    guarantee : str
        What the guaranteed side holds over.
    boxes : int
        Boxes certified in the branch and bound.
    elapsed_s : float
        Wall-clock time of the analysis [s].
    complete : bool
        Whether the requested gap was reached within the budget and every
        certificate covered all frequencies ``[0, inf]``.
    details : dict
        Extra values of the analysis (for a disk margin: the disk gain [dB] and
        phase [deg] margins of both sides and the skew); empty otherwise.
    """

    quantity: str
    lower: float
    upper: float
    guaranteed: float
    attained: float
    gap: float
    worst_parameters: np.ndarray
    worst_frequency: float
    guarantee: str
    boxes: int
    elapsed_s: float
    complete: bool = True
    details: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        def num(x):
            return float(x) if np.isfinite(x) else None
        return {"quantity": self.quantity, "lower": num(self.lower), "upper": num(self.upper),
                "gap": num(self.gap), "worst_parameters": [float(v) for v in self.worst_parameters],
                "worst_frequency": num(self.worst_frequency), "guarantee": self.guarantee,
                "boxes": int(self.boxes), "elapsed_s": float(self.elapsed_s)}


class _Problem:
    """An affine model and a transform of its LFT (feedback, channel selection, offset)."""

    def __init__(self, unc, transform=None):
        if not (hasattr(unc, "n_parameters") and hasattr(unc, "matrices")):
            raise TypeError(f"expected an uncertain system (ghame_lib.uncertainty.UncertainSS, or anything with "
                            f"n_parameters and matrices(delta)), got a {type(unc).__name__}")
        self.S0, self.n, self.terms = affine_terms(unc)
        if not np.all(np.isfinite(self.S0)) or not all(np.all(np.isfinite(t)) for t in self.terms):
            raise ValueError("the uncertain system has non-finite matrix entries (inf or NaN) over its box")
        self.p = len(self.terms)
        self.names = tuple(getattr(unc, "names", [f"p{k}" for k in range(self.p)]))
        self.transform = transform or (lambda lft: lft)
        full = lft_from_affine(self.S0, self.n, self.terms, self.names)
        self.repeats = full.repeats
        self.full = self.transform(full)

    def lft(self, center, halfwidth):
        return self.transform(lft_from_affine(self.S0, self.n, self.terms, self.names, center, halfwidth,
                                              repeats=self.repeats))

    def point(self, delta):
        """``(A, B, C, D)`` of the plant part at deviations ``delta`` (no uncertainty left)."""
        return self.full.upper(np.asarray(delta, float))

    def real_blocks(self, scaled):
        return [Block.real(r, scaled) for r in self.repeats if r > 0]


def _check_budget(gap, time_budget_s, max_boxes):
    """The branch-and-bound settings every analysis takes: a gap >= 0, a positive time budget [s], a
    positive box count."""
    number("gap", gap, lo=0)
    number("time_budget_s", time_budget_s, lo=0, strict=True)
    count("max_boxes", max_boxes, 1)


_ROOT_SCALINGS = 80
"""Most frequencies with optimised scalings in the certificate of a root box."""
_SUB_SCALINGS = 40
"""The same in a sub-box: a sub-box that needs more is split (its halves need fewer)."""


def _stable(A):
    return bool(A.size == 0 or np.max(np.linalg.eigvals(A).real) < -1e-9)


def _m_matrices(m, plant=True):
    if plant:
        return m.A, m.B, m.C, m.D
    nd = m.nd
    return m.A, m.B[:, :nd], m.C[:nd], m.D[:nd, :nd]


def _split(center, halfwidth, k):
    c1, c2 = center.copy(), center.copy()
    h = halfwidth.copy()
    h[k] *= 0.5
    c1[k] -= h[k]
    c2[k] += h[k]
    return (c1, h), (c2, h.copy())


def _vertices(center, halfwidth):
    p = center.size
    if p > 10:
        return [center]
    return [center + halfwidth * np.array(v) for v in itertools.product((-1.0, 1.0), repeat=p)]


def _freq_text(complete):
    return "every frequency in [0, inf]" if complete else "the certified frequency intervals only"


# --------------------------------------------------------------------------
# worst-case gain (maximise a skewed mu over the box)
# --------------------------------------------------------------------------
def _bnb_gain(prob: _Problem, value_at, gap, time_budget_s, max_boxes, box=None, seed=0, perf_blocks=None):
    """Branch and bound for ``max over the box of sup_w sigma(T(delta, jw))`` (or of the skewed mu
    with the performance structure ``perf_blocks``, default one full complex block).

    Returns ``(attained, upper, worst_delta, worst_w, boxes, complete_freq, reached)``.
    """
    t0 = time.perf_counter()
    p = prob.p
    c0 = np.zeros(p) if box is None else np.asarray(box[0], float)
    h0 = np.ones(p) if box is None else np.asarray(box[1], float)
    best_v, best_d, best_w = -math.inf, c0.copy(), math.nan

    def evaluate(d):
        nonlocal best_v, best_d, best_w
        v, w = value_at(d)
        if v > best_v:
            best_v, best_d, best_w = v, np.array(d, float), w
        return v

    for d in [c0] + _vertices(c0, h0):
        evaluate(d)
    if not np.isfinite(best_v):
        return best_v, math.inf, best_d, best_w, 0, True, True
    # local polish of the attained side from the best point (coordinate steps, shrinking)
    step = 0.25 * h0
    for _ in range(6):
        improved = False
        for k in range(p):
            for s in (-1.0, 1.0):
                d = best_d.copy()
                d[k] = np.clip(d[k] + s * step[k], c0[k] - h0[k], c0[k] + h0[k])
                if evaluate(d) >= best_v and np.array_equal(best_d, d):
                    improved = True
        if not improved:
            step = step * 0.5
    if perf_blocks is None:
        blocks_of = lambda m: prob.real_blocks(False) + [Block.full(m.nu, m.ny, True)]  # noqa: E731
    else:
        blocks_of = lambda m: prob.real_blocks(False) + list(perf_blocks)  # noqa: E731
    queue = [(math.inf, c0, h0, None)]     # (parent's peak bound, centre, half-widths, parent's peak frequency)
    leaves = []             # (level, complete) of certified boxes
    boxes = 0
    reached = True
    while queue:
        if time.perf_counter() - t0 > time_budget_s or boxes >= max_boxes:
            reached = False
            break
        queue.sort(key=lambda q: -q[0])
        est, c, h, w_hint = queue.pop(0)
        m = prob.lft(c, h)
        if not _stable(m.A):
            evaluate(c)
            leaves.append((math.inf, True))
            continue
        if not np.isfinite(best_v):
            break
        target = best_v * (1.0 + gap)
        # a sub-box starts where its parent failed, then at the worst frequency found; the root box
        # presweeps the poles for the peak only when no worst frequency is known (with the level held
        # at the target, the presweep would only reorder the frequencies)
        starts = ([] if w_hint is None else [w_hint]) + [best_w if np.isfinite(best_w) else 0.0]
        cert = certify_frequencies(*_m_matrices(m), blocks_of(m), level=target, start_frequencies=starts,
                                   stop_above=target, deadline=t0 + time_budget_s,
                                   presweep=w_hint is None and not np.isfinite(best_w),
                                   max_scalings=_ROOT_SCALINGS if w_hint is None else _SUB_SCALINGS)
        boxes += 1
        if cert.complete:
            leaves.append((cert.level, True))
            continue
        k = int(np.argmax(h))
        for cc, hh in _split(c, h, k):
            evaluate(cc)
            queue.append((cert.peak_value, cc, hh, cert.peak_frequency))
    complete_freq = True
    for est, c, h, _ in queue:      # budget spent: bound the remaining boxes on their own
        m = prob.lft(c, h)
        if not _stable(m.A):
            leaves.append((math.inf, True))
            continue
        cert = certify_frequencies(*_m_matrices(m), blocks_of(m), level=best_v * (1.0 + gap),
                                   start_frequencies=[best_w if np.isfinite(best_w) else 0.0],
                                   slack=gap / 4)
        boxes += 1
        leaves.append((cert.level, cert.complete))
    upper = max([lv for lv, _ in leaves] + [best_v])
    complete_freq = all(cp for _, cp in leaves)
    return best_v, upper, best_d, best_w, boxes, complete_freq, reached


def _hinf_value(prob):
    def value_at(d):
        A, B, C, D = prob.point(d)
        g, w = hinf_norm((A, B, C, D), tol=1e-9)
        return float(g), float(w)
    return value_at


def worst_case_gain(unc, transform=None, gap: float = 0.01, time_budget_s: float = 10.0,
                    max_boxes: int = 400) -> RobustResult:
    """Worst-case H-infinity gain of an affine uncertain system over its box (MATLAB ``wcgain``).

    Parameters
    ----------
    unc : UncertainSS
        Affine in ``delta`` in ``[-1, 1]^p`` (anything with ``n_parameters``,
        ``matrices(delta)`` and ``names``).
    transform : callable, optional
        ``LFT -> LFT`` applied to the LFT of every box before bounding (e.g. a
        feedback, a channel selection, a weight, a lower LFT with a controller);
        the gain is that of the transformed plant part.
    gap : float
        Requested relative gap ``upper / lower - 1``.
    time_budget_s : float
        Wall-clock budget of the branch and bound [s].
    max_boxes : int
        Cap on the number of certified boxes.

    Returns
    -------
    RobustResult
        ``upper`` guaranteed (every parameter, every frequency), ``lower``
        attained at ``worst_parameters`` and ``worst_frequency`` (an exact
        H-infinity norm); ``inf`` if some parameter destabilises.

    Examples
    --------
    >>> import control as ct
    >>> from ghame_lib.uncertainty import UReal, UncertainSS
    >>> a = UReal("a", 2.0, percent=50)          # G = 1 / (s + a), a in [1, 3]: worst gain 1 at a = 1
    >>> unc = UncertainSS.from_function(lambda v: ct.ss([[-v["a"]]], [[1.0]], [[1.0]], [[0.0]]), [a])
    >>> r = worst_case_gain(unc)
    >>> round(r.lower, 6), r.upper <= 1.0 * 1.01, r.worst_parameters
    (1.0, True, array([-1.]))
    """
    t0 = time.perf_counter()
    _check_budget(gap, time_budget_s, max_boxes)
    prob = _Problem(unc, transform)
    lo, up, d, w, boxes, cf, reached = _bnb_gain(prob, _hinf_value(prob), gap, time_budget_s, max_boxes)
    g = up / lo - 1.0 if lo > 0 and np.isfinite(up) else math.inf
    text = (f"upper bound {up:.6g} holds for every parameter in the box and {_freq_text(cf)} "
            f"(D,G-scaling certificates on {boxes} boxes); lower bound attained at worst_parameters; "
            f"relative gap {100 * g:.2f} %" + ("" if reached else " (budget spent before the requested gap)"))
    if not np.isfinite(lo):
        text = "not robustly stable: the gain is infinite at worst_parameters"
    return RobustResult("gain", lo, up, up, lo, g, d, w, text, boxes, time.perf_counter() - t0,
                        bool(cf and reached))


# --------------------------------------------------------------------------
# worst-case disk margin
# --------------------------------------------------------------------------
def worst_case_disk_margin(unc_loop, loop=0, skew: float = 0.0, gap: float = 0.01, time_budget_s: float = 10.0,
                           max_boxes: int = 400) -> RobustResult:
    """Worst-case disk margin of one channel of an uncertain loop (MATLAB ``wcdiskmargin``, loop at a time).

    The loop ``L(delta)`` (negative feedback ``u = -y``) is broken at channel
    ``loop`` with the other channels closed; its disk size at ``delta`` is
    ``1 / ||S_kk + (skew - 1)/2||_inf`` (``S = (I + L)^-1``, Seiler, Packard
    & Gahinet 2020), and zero if the closed loop is unstable.  The worst case
    over the box is a worst-case gain of ``S_kk + (skew - 1)/2``: mixed mu with
    the real parameters and one complex performance scalar.

    Parameters
    ----------
    unc_loop : UncertainSS
        Square loop, affine in ``delta``.
    loop : int
        Channel index.
    skew : float
        Disk skew sigma.
    gap : float
        Requested relative gap between the two disk sizes.
    time_budget_s : float
        Wall-clock budget of the branch and bound [s].
    max_boxes : int
        Cap on the number of certified boxes.

    Returns
    -------
    RobustResult
        ``quantity = "disk_alpha"``: ``lower`` is the guaranteed disk size
        (stable for every parameter in the box and every disk factor of that
        size, at every frequency), ``upper`` the disk margin attained at
        ``worst_parameters``.  ``details`` holds the disk gain and phase
        margins (dB, deg) of both sides.

    Examples
    --------
    >>> import control as ct
    >>> from ghame_lib.uncertainty import UReal, UncertainSS
    >>> k = UReal("k", 1.0, percent=20)          # L = k / (s + 1): S = (s + 1)/(s + 1 + k)
    >>> unc = UncertainSS.from_function(lambda v: ct.ss([[-1.0]], [[v["k"]]], [[1.0]], [[0.0]]), [k])
    >>> r = worst_case_disk_margin(unc)
    >>> round(r.upper, 4), r.lower >= r.upper / 1.01     # |S + (-1/2)| peaks at w = 0 for k = 0.8
    (2.0, True)
    """
    t0 = time.perf_counter()
    offset = 0.5 * (skew - 1.0)

    def transform(lft):
        return lft.feedback().select([loop], [loop]).add_feedthrough([[offset]])

    _check_budget(gap, time_budget_s, max_boxes)
    prob = _Problem(unc_loop, transform)
    value_at = _hinf_value(prob)
    bnb = _bnb_gain(prob, value_at, gap, time_budget_s, max_boxes)
    return _disk_result(bnb, skew, t0, "disk size {guar} guaranteed", "disk margin {att} attained at worst_parameters",
                        "budget spent before the requested gap")


def _disk_result(bnb, skew, t0, guaranteed_text, attained_text, limit_text) -> RobustResult:
    """The :class:`RobustResult` of a disk-size branch and bound (``bnb``: what :func:`_bnb_gain`
    returns for the gain ``1 / alpha``); the texts name the guaranteed and attained sides (with
    ``{guar}`` and ``{att}`` for the two disk sizes) and what stopped short of the gap."""
    from ghame_lib.robust.margins import disk_gains

    lo, up, d, w, boxes, cf, reached = bnb
    a_guar = 1.0 / up if up > 0 else math.inf
    a_att = 1.0 / lo if lo > 0 else math.inf
    g = a_att / a_guar - 1.0 if a_guar > 0 else math.inf
    gdb = lambda a: disk_gains(a, skew)[2:] if np.isfinite(a) else (math.inf, 180.0)  # noqa: E731
    det = {"guaranteed_dgm_db": gdb(a_guar)[0], "guaranteed_dpm_deg": gdb(a_guar)[1],
           "attained_dgm_db": gdb(a_att)[0], "attained_dpm_deg": gdb(a_att)[1], "skew": skew}
    text = (guaranteed_text.format(guar=f"{a_guar:.6g}") + f" for every parameter in the box and {_freq_text(cf)} "
            f"(D,G-scaling certificates on {boxes} boxes); " + attained_text.format(att=f"{a_att:.6g}")
            + f"; relative gap {100 * g:.2f} %" + ("" if reached else f" ({limit_text})"))
    if not np.isfinite(lo):
        a_guar = a_att = 0.0
        g = 0.0
        text = "not robustly stable: the closed loop is unstable at worst_parameters (disk margin 0)"
    return RobustResult("disk_alpha", a_guar, a_att, a_guar, a_att, g, d, w, text, boxes,
                        time.perf_counter() - t0, bool(cf and reached), det)


def worst_case_multiloop_disk_margin(unc_loop, skew: float = 0.0, gap: float = 0.01, time_budget_s: float = 600.0,
                                     max_boxes: int = 200) -> RobustResult:
    """Worst-case multiloop disk margin of an uncertain loop over its box (MATLAB ``wcdiskmargin``, multiloop).

    Every channel of the square loop ``L(delta)`` (negative feedback) is perturbed at once by
    its own disk factor of size ``alpha``; the loop stays stable for every parameter in the
    box and every such set of factors iff the skewed mu of ``S + (skew - 1)/2 I`` with the
    real parameters (size 1) and one complex scalar per channel (size ``alpha``) is below
    ``1/alpha`` (Seiler, Packard & Gahinet 2020).

    Parameters
    ----------
    unc_loop : UncertainSS
        Square loop, affine in ``delta``.
    skew : float
        Disk skew sigma.
    gap : float
        Requested relative gap between the two disk sizes.
    time_budget_s : float
        Time limit of the branch and bound [s] (a safety net; ``max_boxes`` limits the work).
    max_boxes : int
        Cap on the number of certified boxes.

    Returns
    -------
    RobustResult
        ``quantity = "disk_alpha"``: ``lower`` guaranteed (every parameter of the box, all
        frequencies), ``upper`` attained at ``worst_parameters``: there the mu lower bound
        of the nominal-parameter problem comes with destabilising disk factors of that size
        (:func:`ghame_lib.robust.margins.multiloop_alpha`).  ``details`` as for
        :func:`worst_case_disk_margin`.
    """
    from ghame_lib.robust.margins import multiloop_alpha

    t0 = time.perf_counter()
    offset = 0.5 * (skew - 1.0)
    nch = int(np.asarray(unc_loop.matrices(np.zeros(unc_loop.n_parameters))[3]).shape[0])

    def transform(lft):
        return lft.feedback().add_feedthrough(offset * np.eye(nch))

    _check_budget(gap, time_budget_s, max_boxes)
    prob = _Problem(unc_loop, transform)

    def value_at(d):
        a, a_up, w, stable, _ = multiloop_alpha(*unc_loop.matrices(np.asarray(d, float)), skew, lower_bound=True)
        if not stable:
            return math.inf, math.nan
        return (1.0 / a_up if a_up > 0 and np.isfinite(a_up) else 0.0), float(w)

    bnb = _bnb_gain(prob, value_at, gap, time_budget_s, max_boxes, perf_blocks=[Block.complex(True)] * nch)
    return _disk_result(bnb, skew, t0, f"multiloop disk size {{guar}} ({nch} channels at once) guaranteed",
                        "disk factors of size {att} destabilise at worst_parameters",
                        "limit reached before the requested gap")


# --------------------------------------------------------------------------
# robust stability margin
# --------------------------------------------------------------------------
def _crossing_scale(prob_cl, v, k_max, n_scan: int = 24):
    """Smallest ``k in (0, k_max]`` on a scan of ``n_scan`` points with a closed-loop pole on the
    imaginary axis along ``delta = k v``.

    Returns ``(k, w)`` (``inf, nan`` if stable at every scan point); ``k`` is bracketed to 1e-12
    relative (Illinois false position on the spectral abscissa, which keeps the bracket: the
    returned ``k`` is unstable, a point below it stable), ``w`` [rad/s] is the modulus of the
    imaginary part of the crossing pole.
    """
    m = prob_cl.full

    def absc(k):
        A = m.upper(k * v)[0]
        return float(np.max(np.linalg.eigvals(A).real)) if A.size else -math.inf

    ks = np.linspace(0.0, k_max, int(n_scan) + 1)[1:]
    prev, f_prev = 0.0, absc(0.0)
    for k in ks:
        fk = absc(k)
        if fk >= 0:
            a, b, fa, fb = prev, k, f_prev, fk
            side = 0
            while b - a > 1e-12 * b:
                if np.isfinite(fa) and np.isfinite(fb) and fb > fa:
                    mid = b - fb * (b - a) / (fb - fa)
                    if not a < mid < b:
                        mid = 0.5 * (a + b)
                else:
                    mid = 0.5 * (a + b)
                fm = absc(mid)
                if fm >= 0:
                    b, fb = mid, fm
                    if side == 1:
                        fa *= 0.5
                    side = 1
                else:
                    a, fa = mid, fm
                    if side == -1:
                        fb *= 0.5
                    side = -1
                if fb - fa == 0:
                    break
            lam = np.linalg.eigvals(m.upper(b * v)[0])
            return float(b), float(abs(lam[np.argmax(lam.real)].imag))
        prev, f_prev = k, fk
    return math.inf, math.nan


def robust_stability(unc, feedback: bool = True, gap: float = 0.02, k_max: float = 20.0,
                     time_budget_s: float = 10.0, max_boxes: int = 400, n_random: int = 8,
                     seed: int = 0) -> RobustResult:
    """Robust stability margin over the parameter box (MATLAB ``robstab``).

    The margin ``k`` is the factor by which the box may grow before the
    system becomes unstable: stable for every ``delta`` with
    ``||delta||_inf < k``.

    Parameters
    ----------
    unc : UncertainSS
        Affine in ``delta``.  With ``feedback=True`` it is a square loop ``L``
        closed with unit negative feedback; otherwise the stability of ``unc``
        itself (its ``A(delta)``) is analysed.
    feedback : bool
        Close ``unc`` with unit negative feedback before the analysis (see ``unc``).
    gap : float
        Requested relative gap ``upper / lower - 1``.
    k_max : float
        Largest margin searched for (a margin above it is reported as ``>= k_max``).
    time_budget_s : float
        Wall-clock budget of the branch and bound [s].
    max_boxes : int
        Cap on the number of certified boxes.
    n_random : int
        Seeded random directions searched for destabilising parameters (besides the vertices).
    seed : int
        Seed of the random directions.

    Returns
    -------
    RobustResult
        ``lower``: guaranteed margin (mu upper bounds on every box of the
        partition of ``lower * box``, all frequencies); ``upper``: a
        destabilising ``delta = worst_parameters`` with
        ``||delta||_inf = upper`` puts a pole at ``+- j worst_frequency``.

    Examples
    --------
    >>> import control as ct
    >>> from ghame_lib.uncertainty import UReal, UncertainSS
    >>> a = UReal("a", -1.0, percent=50)            # x' = a x, a in [-1.5, -0.5]: unstable at a = 0, k = 2
    >>> unc = UncertainSS.from_function(lambda v: ct.ss([[v["a"]]], [[1.0]], [[1.0]], [[0.0]]), [a])
    >>> r = robust_stability(unc, feedback=False)
    >>> round(r.upper, 6), r.lower >= 2.0 / 1.02
    (2.0, True)
    """
    t0 = time.perf_counter()
    _check_budget(gap, time_budget_s, max_boxes)
    number("k_max", k_max, lo=0, strict=True)
    prob = _Problem(unc, (lambda lft: lft.feedback()) if feedback else None)
    p = prob.p
    if not _stable(prob.full.A):
        return RobustResult("stability_margin", 0.0, 0.0, 0.0, 0.0, 0.0, np.zeros(p), math.nan,
                            "unstable at the nominal parameters", 0, time.perf_counter() - t0)
    # destabilising side: rays through the vertices and seeded random directions, then a local polish
    rng = np.random.default_rng(seed)
    dirs = [np.array(v) for v in itertools.product((-1.0, 1.0), repeat=p)] if p <= 10 else []
    for _ in range(int(n_random)):
        v = rng.uniform(-1, 1, p)
        dirs.append(v / np.max(np.abs(v)))
    k_ub, d_ub, w_ub = math.inf, np.zeros(p), math.nan
    for v in dirs:
        k, w = _crossing_scale(prob, v, min(k_max, k_ub) if np.isfinite(k_ub) else k_max)
        if k < k_ub:
            k_ub, d_ub, w_ub = k, k * v, w
    if np.isfinite(k_ub):
        v0 = d_ub / k_ub
        step = 0.25
        for _ in range(12):
            improved = False
            for j in range(p):
                for s in (-1.0, 1.0):
                    v = v0.copy()
                    v[j] = np.clip(v[j] + s * step, -1, 1)
                    if np.max(np.abs(v)) == 0:
                        continue
                    v = v / np.max(np.abs(v))
                    k, w = _crossing_scale(prob, v, k_ub * 1.0000001, n_scan=8)
                    if k < k_ub:
                        k_ub, d_ub, w_ub, v0, improved = k, k * v, w, v, True
            if not improved:
                step *= 0.5
    blocks = prob.real_blocks(True)
    # guaranteed side: mu upper bound on the whole box (all frequencies), then branch and bound at k_t
    m_full = prob.lft(np.zeros(p), np.ones(p))
    cert = certify_frequencies(*_m_matrices(m_full, plant=False), blocks, level=0.0,
                               start_frequencies=[w_ub] if np.isfinite(w_ub) else [0.0], slack=gap / 4)
    k_lb = 1.0 / cert.level if cert.complete and cert.level > 0 else (math.inf if cert.complete else 0.0)
    k_lb = min(k_lb, k_ub)
    boxes, complete = 1, cert.complete

    def ray(c, k_max):
        """Crossing along the ray through ``c`` up to ``k_max`` (updates the destabilising side)."""
        nonlocal k_ub, d_ub, w_ub
        r = float(np.max(np.abs(c)))
        if r == 0:
            return
        k, w = _crossing_scale(prob, c / r, k_max)
        if k < k_ub:
            k_ub, d_ub, w_ub = k, k * c / r, w

    # branch and bound on the target box k_t [-1, 1]^p (k_t just below the destabilising side):
    # every sub-box with mu < 1 (all frequencies) is stable.  When the destabilising side drops,
    # the target drops with it, and the boxes are clipped to the smaller target box (the
    # certified ones still cover their part of it).
    reached = not np.isfinite(k_ub) or k_ub <= k_lb * (1 + gap)
    k_t = k_ub / (1.0 + 0.8 * gap) if np.isfinite(k_ub) else math.inf
    queue = [] if reached else [(math.inf, np.zeros(p), k_t * np.ones(p), None)]
    while queue and not reached:
        if time.perf_counter() - t0 > time_budget_s or boxes >= max_boxes:
            break
        queue.sort(key=lambda q: q[0])
        est, c, h, w_hint = queue.pop()
        m = prob.lft(c, h)
        if _stable(m.A):
            starts = ([] if w_hint is None else [w_hint]) + ([w_ub] if np.isfinite(w_ub) else [0.0])
            cc = certify_frequencies(*_m_matrices(m, plant=False), blocks, level=1.0 / (1.0 + 1e-6),
                                     start_frequencies=starts, stop_above=1.0 / (1.0 + 1e-6),
                                     deadline=t0 + time_budget_s, presweep=w_hint is None,
                                     max_scalings=_ROOT_SCALINGS if w_hint is None else _SUB_SCALINGS)
            boxes += 1
            if cc.complete:
                continue
            ray(c, k_ub * 1.0000001)                  # a destabilising point on the way?
            for vtx in _vertices(c, h):
                if not _stable(prob.full.upper(vtx)[0]):
                    ray(vtx, float(np.max(np.abs(vtx))) * 1.0000001)
            child_est, child_w = cc.peak_value, cc.peak_frequency
        else:                                         # the centre is unstable: k_ub drops below it
            ray(c, float(np.max(np.abs(c))) * 1.0000001)
            child_est, child_w = math.inf, w_hint
        k_new = k_ub / (1.0 + 0.8 * gap)
        if k_new < k_t:                              # clip every box to the smaller target box
            k_t = k_new
            if k_t <= k_lb:
                reached = True
                break
            clipped = []
            for e, cq, hq, wq in queue + [(est, c, h, w_hint)]:
                lo, hi = np.maximum(cq - hq, -k_t), np.minimum(cq + hq, k_t)
                if np.all(hi > lo):
                    clipped.append((e, 0.5 * (lo + hi), 0.5 * (hi - lo), wq))
            queue = clipped
            continue
        queue.extend((child_est, cq, hq, child_w) for cq, hq in _split(c, h, int(np.argmax(h))))
    if not reached and not queue:
        if k_t >= k_lb:        # the bound rests on the sub-boxes alone, each proved over all frequencies
            complete = True
        k_lb = max(k_lb, k_t)
        reached = True
    elif not reached and k_ub <= k_lb * (1 + gap):
        reached = True
    k_lb = min(k_lb, k_ub)
    g = k_ub / k_lb - 1.0 if k_lb > 0 else math.inf
    if np.isfinite(k_ub):
        text = (f"stable for every parameter with ||delta||_inf < {k_lb:.6g} (box scaled by that factor) "
                f"and {_freq_text(complete)} (mu upper bounds, {boxes} boxes); a pole reaches the "
                f"imaginary axis at worst_parameters (||delta||_inf = {k_ub:.6g}); relative gap {100 * g:.2f} %"
                + ("" if reached else " (budget spent before the requested gap)"))
    else:
        text = (f"stable for every parameter with ||delta||_inf < {k_lb:.6g} ({_freq_text(complete)}); "
                f"no destabilising parameters found up to {k_max:g} times the box")
    return RobustResult("stability_margin", k_lb, k_ub, k_lb, k_ub, g, d_ub, w_ub, text, boxes,
                        time.perf_counter() - t0, bool(complete and reached))
