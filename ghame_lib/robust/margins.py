"""Disk margins: loop-at-a-time, multiloop, and simultaneous input-output.

Notation follows Seiler, Packard and Gahinet, "An introduction to disk
margins", IEEE Control Systems Magazine 40(5), 2020 (bib key ``seiler_disk``)
and thesis Eq. 26.  A loop ``L`` (negative feedback ``e = -y``) is perturbed
by a multiplicative factor

    f(delta) = (1 + (1 - sigma)/2 * delta) / (1 - (1 + sigma)/2 * delta),
    |delta| < alpha,

with skew ``sigma`` (0: balanced S-T disk, 1: S-based, -1: T-based).  The
closed loop stays stable for every such factor iff
``alpha < 1 / sup_w mu(S + (sigma - 1)/2 I)``; for a SISO loop ``mu`` is the
magnitude, for several loops perturbed independently it is the structured
singular value with a diagonal complex structure.

What python-control already provides and what this module adds
---------------------------------------------------------------
``control.disk_margins(L, omega, skew)`` evaluates the same formula on a
user-supplied frequency grid (SISO, and the diagonal multiloop margin of one
loop-break point through SLICOT AB13MD).  It does not check closed-loop
stability, returns the grid minimum only, and calls AB13MD at every grid
point.  The tests use it as the independent reference.  This module adds:
closed-loop stability checks (an unstable loop has zero margin), refinement
of the peak between grid points, the critical frequency and the destabilising
perturbation, the loop at one channel with the others closed, the
simultaneous input-output margin (MATLAB's ``MMIO``), a lower bound on
``mu`` (so the gap of the upper bound is visible), and a vectorised core
fast enough for worst-case searches over parameter boxes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
from scipy.optimize import minimize, minimize_scalar

from ghame_lib.robust.arguments import number
from ghame_lib.robust.hinf import check_system, freqresp

try:  # SLICOT through slycot: mu upper bound
    from slycot import ab13md as _ab13md
except ImportError:  # pragma: no cover - slycot is a pinned dependency
    _ab13md = None

__all__ = [
    "DiskMargin",
    "margin_from_alpha",
    "disk_gains",
    "alpha_from_gain_margin_db",
    "disk_boundary",
    "disk_factor",
    "default_frequencies",
    "closed_loop_stable",
    "disk_margin",
    "loop_margins",
    "multiloop_margin",
    "input_output_margin",
    "io_loop",
    "mu_upper_bound",
    "mu_lower_bound",
]


# --------------------------------------------------------------------------
# disk geometry
# --------------------------------------------------------------------------
def disk_gains(alpha: float, skew: float = 0.0):
    """Gain and phase variations of the disk of size ``alpha`` and skew ``sigma``.

    Parameters
    ----------
    alpha : float
        Disk size (dimensionless, >= 0).
    skew : float
        Disk skew sigma.

    Returns
    -------
    gain_min, gain_max : float
        Real-axis intercepts of the disk of multiplicative factors (linear);
        ``gain_max`` is ``inf`` when the disk contains infinity.
    gain_margin_db : float
        Disk gain margin ``min(1/gain_min, gain_max)`` in dB.
    phase_margin_deg : float
        Disk phase margin in degrees (largest phase change of a unit-gain
        factor inside the disk).
    """
    alpha = float(alpha)
    if not alpha >= 0:
        raise ValueError(f"disk size alpha = {alpha} must be >= 0")
    a_lo = 0.5 * alpha * (1.0 - skew)
    a_hi = 0.5 * alpha * (1.0 + skew)
    gmin = (1.0 - a_lo) / (1.0 + a_hi)
    gmax = (1.0 + a_lo) / (1.0 - a_hi) if a_hi < 1.0 else math.inf
    up = gmax
    down = 1.0 / gmin if gmin > 0 else math.inf
    dgm = 20.0 * math.log10(min(up, down)) if min(up, down) < math.inf else math.inf
    if a_hi > 1.0:          # the set of factors is the outside of a disk: any phase
        return gmin, gmax, dgm, 180.0
    c = gmin if math.isinf(gmax) else _cos_phase(gmin, gmax)
    dpm = 180.0 if c <= -1.0 else (0.0 if c >= 1.0 else math.degrees(math.acos(c)))
    return gmin, gmax, dgm, dpm


def _cos_phase(gmin, gmax):
    # the disk through gmin and gmax (symmetric about the real axis) meets the
    # unit circle where cos(phi) = (1 + gmin*gmax) / (gmin + gmax)
    return (1.0 + gmin * gmax) / (gmin + gmax)


def alpha_from_gain_margin_db(gain_margin_db: float, skew: float = 0.0) -> float:
    """Smallest disk size whose disk gain margin is ``gain_margin_db`` (inverse of :func:`disk_gains`).

    For ``skew = 0`` and 6 dB this is ``alpha = 0.66456`` (the thesis's
    exclusion radius ``r = alpha/2 = 0.33228``).

    Parameters
    ----------
    gain_margin_db : float
        Required disk gain margin in dB, > 0.
    skew : float
        Disk skew sigma (0: balanced S-T disk, 1: S-based, -1: T-based).

    Returns
    -------
    float
        Disk size ``alpha`` (dimensionless).

    Raises
    ------
    ValueError
        When ``gain_margin_db <= 0``.
    """
    g = 10.0 ** (float(gain_margin_db) / 20.0)
    if not g > 1.0:
        raise ValueError(f"gain margin {gain_margin_db} dB must be > 0 dB")
    a_up = (g - 1.0) / (0.5 * (g * (1.0 + skew) + (1.0 - skew)))   # gain_max = g
    a_dn = (g - 1.0) / (0.5 * (g * (1.0 - skew) + (1.0 + skew)))   # 1/gain_min = g
    return float(max(a_up, a_dn))


def disk_factor(delta, skew: float = 0.0):
    """Multiplicative factor ``f(delta)`` of the disk parametrisation (vectorised).

    Parameters
    ----------
    delta : complex or array_like
        Normalised perturbation(s) ``delta`` (module docstring).
    skew : float
        Disk skew sigma (0: balanced S-T disk, 1: S-based, -1: T-based).

    Returns
    -------
    numpy.ndarray
        Complex factors ``f(delta)``, same shape as ``delta`` (``inf``/``nan`` at the pole
        ``delta = 2 / (1 + sigma)``).
    """
    delta = np.asarray(delta, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (1.0 + 0.5 * (1.0 - skew) * delta) / (1.0 - 0.5 * (1.0 + skew) * delta)


def disk_boundary(alpha: float, skew: float = 0.0, n: int = 361):
    """Boundary of the disk of factors: ``f(alpha e^{j theta})`` for ``theta`` in [0, 2 pi].

    Plotted as ``20 log10|f|`` against ``angle(f) - 180 deg`` it is the
    exclusion region of a Nichols chart (thesis ch. 4.2 step 9).

    Parameters
    ----------
    alpha : float
        Disk size (dimensionless, >= 0).
    skew : float
        Disk skew sigma (0: balanced S-T disk, 1: S-based, -1: T-based).
    n : int
        Number of points (``theta`` from 0 to 2 pi inclusive).

    Returns
    -------
    numpy.ndarray
        ``n`` complex factors on the boundary.
    """
    theta = np.linspace(0.0, 2.0 * np.pi, n)
    return disk_factor(alpha * np.exp(1j * theta), skew)


@dataclass(frozen=True)
class DiskMargin:
    """Disk margin of a loop (or a set of loops perturbed simultaneously).

    Attributes
    ----------
    alpha : float
        Guaranteed disk size: stable for all factors with ``|delta| < alpha``
        (for a multiloop margin, from the upper bound on ``mu``).
    gain_margin_db, phase_margin_deg : float
        Disk gain margin (dB) and disk phase margin (deg) belonging to ``alpha``.
    frequency : float
        Critical frequency (rad/s) where the margin is attained; ``inf`` when
        at infinite frequency, ``nan`` for an unstable loop.
    skew : float
    alpha_upper : float
        A disk size at which a destabilising perturbation was found (from
        the lower bound on ``mu``); ``alpha <= true margin <= alpha_upper``.
        Equal to ``alpha`` for SISO loops.
    stable : bool
        Whether the unperturbed closed loop is stable (if not, ``alpha = 0``).
    critical_factors : tuple of complex
        Multiplicative factors (one per perturbed channel) on the boundary of
        the disk of size ``alpha_upper`` that put a closed-loop pole at
        ``j * frequency``.
    """

    alpha: float
    gain_margin_db: float
    phase_margin_deg: float
    frequency: float
    skew: float = 0.0
    alpha_upper: float = math.nan
    stable: bool = True
    critical_factors: tuple = field(default=())

    @property
    def gain_range(self):
        """``(gain_min, gain_max)`` linear gain variations guaranteed by ``alpha``."""
        gmin, gmax, _, _ = disk_gains(self.alpha, self.skew)
        return gmin, gmax

    @property
    def gap(self) -> float:
        """Relative gap ``alpha_upper / alpha - 1`` between the two bounds."""
        return self.alpha_upper / self.alpha - 1.0 if self.alpha > 0 else math.inf

    def as_dict(self) -> dict:
        return {"alpha": self.alpha, "alpha_upper": self.alpha_upper, "dgm_db": self.gain_margin_db,
                "dpm_deg": self.phase_margin_deg, "frequency_rps": self.frequency,
                "skew": self.skew, "stable": self.stable}


def margin_from_alpha(alpha, w, skew=0.0, alpha_upper=None, stable=True, factors=()) -> "DiskMargin":
    """:class:`DiskMargin` from a disk size ``alpha`` found at frequency ``w`` [rad/s] (zero if unstable).

    Parameters
    ----------
    alpha : float
        Guaranteed disk size (dimensionless).
    w : float
        Critical frequency in rad/s.
    skew : float
        Disk skew sigma.
    alpha_upper : float, optional
        Disk size of a found destabilising perturbation; default ``alpha``.
    stable : bool
        Whether the nominal closed loop is stable; if not, the margin is zero
        (``alpha = 0``, ``frequency = nan``) whatever the other arguments.
    factors : sequence of complex
        Destabilising multiplicative factors (``critical_factors``).

    Returns
    -------
    DiskMargin
        Gain margin (dB) and phase margin (deg) from :func:`disk_gains`.
    """
    if not stable:
        return DiskMargin(0.0, 0.0, 0.0, math.nan, skew, 0.0, False, ())
    _, _, dgm, dpm = disk_gains(alpha, skew)
    return DiskMargin(float(alpha), float(dgm), float(dpm), float(w), float(skew),
                      float(alpha if alpha_upper is None else alpha_upper), True, tuple(factors))


# --------------------------------------------------------------------------
# state-space numerics (numpy only)
# --------------------------------------------------------------------------
def _matrices(sys, skew: float = 0.0):
    """The loop's ``(A, B, C, D)``, refusing what the margins cannot treat: a discrete-time or
    non-finite loop, a skew that is not a finite number."""
    check_system(sys, "the loop")
    number("skew", skew)
    sys = ct.ss(sys)
    return (np.asarray(sys.A, float), np.asarray(sys.B, float),
            np.asarray(sys.C, float), np.asarray(sys.D, float))


def closed_loop_poles(A, B, C, D):
    """Poles of the loop ``(A, B, C, D)`` closed with ``e = -y`` (unit negative feedback)."""
    m = D.shape[0]
    E = np.eye(m) + D
    if abs(np.linalg.det(E)) < 1e-12:
        raise ValueError("the feedback loop is ill posed: I + D is singular")
    return np.linalg.eigvals(A - B @ np.linalg.solve(E, C)) if A.size else np.zeros(0, complex)


def closed_loop_stable(L, tol: float = 1e-9) -> bool:
    """Whether the loop ``L`` closed with unit negative feedback is stable.

    Parameters
    ----------
    L : control.StateSpace or TransferFunction
        Square continuous-time loop transfer function.
    tol : float
        Closed-loop poles need real part ``< -tol`` (rad/s).

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        When ``I + D`` is singular (ill-posed loop) or ``L`` is discrete-time.
    """
    p = closed_loop_poles(*_matrices(L))
    return bool(np.all(p.real < -tol))


def default_frequencies(A, B=None, C=None, D=None, n: int = 300):
    """Log-spaced grid (rad/s) covering two decades beyond the loop's and closed loop's poles.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix of the loop.
    B, C, D : numpy.ndarray, optional
        The other loop matrices; when given (and the loop is well posed), the
        closed-loop poles (unit negative feedback) also set the range.
    n : int
        Number of frequencies.

    Returns
    -------
    numpy.ndarray
        ``n`` frequencies in rad/s, from ``|pole|min / 100`` (at least 1e-4) to
        ``|pole|max * 100``; poles below 1e-8 rad/s are ignored, and without
        poles the grid is 1e-2..1e2.
    """
    lams = [np.linalg.eigvals(A)] if A.size else []
    if B is not None and A.size:
        try:
            lams.append(closed_loop_poles(A, B, C, D))
        except ValueError:
            pass
    mags = np.abs(np.concatenate(lams)) if lams else np.array([1.0])
    mags = mags[mags > 1e-8]
    lo = max(mags.min() / 100.0, 1e-4) if mags.size else 1e-2
    hi = mags.max() * 100.0 if mags.size else 1e2
    return np.logspace(np.log10(lo), np.log10(hi), int(n))


def _channel_loop_response(Ljw, k):
    """Response of the loop at channel ``k`` with all other channels closed (``e_r = -y_r``)."""
    m = Ljw.shape[-1]
    if m == 1:
        return Ljw[..., 0, 0]
    r = [i for i in range(m) if i != k]
    Lkk = Ljw[..., k, k]
    Lkr = Ljw[..., k, :][..., r]
    Lrk = Ljw[..., :, k][..., r]
    Lrr = Ljw[..., r, :][..., :, r]
    X = np.linalg.solve(np.eye(m - 1) + Lrr, Lrk[..., None])[..., 0]
    return Lkk - np.sum(Lkr * X, axis=-1)


def _sensitivity_offset(Ljw, skew):
    """``S + (skew - 1)/2 I`` at each frequency, for a stack of square responses."""
    m = Ljw.shape[-1]
    S = np.linalg.inv(np.eye(m) + Ljw)
    return S + 0.5 * (skew - 1.0) * np.eye(m)


def _local_maxima(vals, k):
    """Indices of up to ``k`` largest local maxima of a sampled curve (ends included)."""
    v = np.asarray(vals)
    n = v.size
    idx = [i for i in range(n)
           if (i == 0 or v[i] >= v[i - 1]) and (i == n - 1 or v[i] >= v[i + 1])]
    idx.sort(key=lambda i: -v[i])
    return idx[:k] if idx else [int(np.argmax(v))]


def _refine_peak(fun, omega, vals, n_peaks=2, xatol=1e-6):
    """Maximise ``fun(w)`` near the largest sampled local maxima; returns ``(w, value)``."""
    best_w, best_v = None, -np.inf
    logw = np.log10(omega)
    for i in _local_maxima(vals, n_peaks):
        w_i, v_i = omega[i], vals[i]
        if 0 < i < omega.size - 1:
            res = minimize_scalar(lambda x: -fun(10.0 ** x), bounds=(logw[i - 1], logw[i + 1]),
                                  method="bounded", options={"xatol": xatol})
            if -res.fun > v_i:
                w_i, v_i = 10.0 ** res.x, -res.fun
        if v_i > best_v:
            best_w, best_v = w_i, v_i
    return float(best_w), float(best_v)


# --------------------------------------------------------------------------
# structured singular value (diagonal complex scalar blocks)
# --------------------------------------------------------------------------
def mu_upper_bound(M) -> float:
    """Upper bound of ``mu`` of a square complex matrix for a diagonal complex structure.

    SLICOT AB13MD (Fan, Tits and Doyle 1991) through slycot, one complex
    scalar block per channel.  For up to three blocks the bound equals ``mu``.

    Parameters
    ----------
    M : array_like
        Square complex matrix, ``n x n`` (one 1x1 complex block per row).

    Returns
    -------
    float
        Upper bound of ``mu`` (``|M|`` for ``n = 1``).
    """
    M = np.atleast_2d(np.asarray(M, dtype=complex))
    n = M.shape[0]
    if n == 1:
        return float(abs(M[0, 0]))
    if _ab13md is None:  # pragma: no cover
        raise RuntimeError("slycot (SLICOT AB13MD) is required for multiloop disk margins")
    return float(_ab13md(M, np.ones(n, dtype=int), 2 * np.ones(n, dtype=int))[0])


def _perron_sigma(Ms):
    """Batched upper bound of ``mu``: largest singular value after Perron scaling.

    Any positive diagonal ``D`` gives ``mu(M) <= sigma_max(D M D^-1)``; the
    scaling ``d_i = sqrt(y_i / x_i)`` from the right and left Perron vectors
    ``x``, ``y`` of ``|M|`` (Safonov 1982) is close to optimal and costs one
    eigen- and one singular-value decomposition per matrix.  It is used to
    locate peaks over frequency; AB13MD confirms the value.
    """
    Ms = np.asarray(Ms, dtype=complex)
    n = Ms.shape[-1]
    Aabs = np.abs(Ms)
    Aabs = Aabs + 1e-9 * Aabs.max(axis=(-2, -1), keepdims=True) + 1e-300  # irreducible
    lam, V = np.linalg.eig(Aabs)
    x = np.abs(np.take_along_axis(V, np.argmax(lam.real, axis=-1)[..., None, None], axis=-1)[..., 0])
    lamT, W = np.linalg.eig(np.swapaxes(Aabs, -1, -2))
    y = np.abs(np.take_along_axis(W, np.argmax(lamT.real, axis=-1)[..., None, None], axis=-1)[..., 0])
    d = np.sqrt(np.maximum(y, 1e-300) / np.maximum(x, 1e-300))
    d = d / d[..., :1]
    Mb = Ms * d[..., :, None] / d[..., None, :]
    return np.linalg.svd(Mb, compute_uv=False)[..., 0] if n > 1 else np.abs(Ms[..., 0, 0])


def mu_lower_bound(M, n_grid: int = 12):
    """Lower bound of ``mu`` for a diagonal complex structure, and its maximiser.

    ``mu(M) = max_Q rho(Q M)`` over diagonal unitary ``Q`` (Doyle 1982); this
    maximises the spectral radius over the phases of ``Q`` from a
    deterministic grid of starts followed by a Nelder-Mead polish.

    Parameters
    ----------
    M : array_like
        Square complex matrix, ``n x n`` (one 1x1 complex block per row).
    n_grid : int
        Grid points per phase (``n_grid^(n-1)`` starts, phases in [0, 2 pi)).

    Returns
    -------
    value : float
        Lower bound of ``mu``.
    delta : ndarray of complex
        Diagonal perturbation with ``|delta_k| = 1/value`` such that
        ``det(I - M diag(delta)) = 0``.
    """
    M = np.atleast_2d(np.asarray(M, dtype=complex))
    n = M.shape[0]

    def rho_and_delta(theta):
        q = np.exp(1j * np.concatenate(([0.0], np.atleast_1d(theta))))
        lam = np.linalg.eigvals(q[:, None] * M)
        i = int(np.argmax(np.abs(lam)))
        return abs(lam[i]), q / lam[i] if lam[i] != 0 else np.zeros(n, complex)

    if n == 1:
        v = abs(M[0, 0])
        return float(v), np.array([1.0 / M[0, 0]]) if v > 0 else np.zeros(1, complex)
    g = np.linspace(0.0, 2 * np.pi, n_grid, endpoint=False)
    grids = np.stack(np.meshgrid(*([g] * (n - 1)), indexing="ij"), axis=-1).reshape(-1, n - 1)
    q = np.exp(1j * np.concatenate([np.zeros((grids.shape[0], 1)), grids], axis=1))
    rhos = np.abs(np.linalg.eigvals(q[:, :, None] * M[None])).max(axis=-1)
    best = grids[int(np.argmax(rhos))]
    res = minimize(lambda th: -rho_and_delta(th)[0], best, method="Nelder-Mead",
                   options={"xatol": 1e-8, "fatol": 1e-12, "maxiter": 400})
    th = res.x if -res.fun >= rhos.max() else best
    v, delta = rho_and_delta(th)
    return float(v), delta


# --------------------------------------------------------------------------
# margins from matrices (the fast core)
# --------------------------------------------------------------------------
def _check_square(D, what):
    if D.shape[0] != D.shape[1]:
        raise ValueError(f"{what} must be square (inputs = outputs), got {D.shape[0]} x {D.shape[1]}")


_DC_FACTOR = 1e-6  # the limit w -> 0 is evaluated at this fraction of the grid's lowest frequency


def siso_alpha(A, B, C, D, skew=0.0, omega=None, channel=0, stable=None):
    """Disk size of one channel of a loop with the other channels closed.

    Returns ``(alpha, w_crit, stable, factor)``; numpy arrays in, floats out.
    ``factor`` is the destabilising multiplicative factor at ``w_crit``.
    """
    _check_square(D, "loop")
    if stable is None:
        stable = bool(np.all(closed_loop_poles(A, B, C, D).real < -1e-9))
    if not stable:
        return 0.0, math.nan, False, complex("nan")
    if omega is None:
        omega = default_frequencies(A, B, C, D)

    def mag(w):
        Lk = _channel_loop_response(freqresp(A, B, C, D, w), channel)
        return np.abs(1.0 / (1.0 + Lk) + 0.5 * (skew - 1.0))

    vals = mag(omega)
    w, peak = _refine_peak(lambda x: float(mag(x)[0]), omega, vals)
    for w_end in (_DC_FACTOR * omega[0], math.inf):   # limits w -> 0 and w -> inf
        v_end = float(mag(w_end)[0])
        if v_end > peak:
            w, peak = (0.0 if np.isfinite(w_end) else w_end), v_end
    alpha = 1.0 / peak if peak > 0 else math.inf
    Lk = _channel_loop_response(freqresp(A, B, C, D, w), channel)[0]
    Mk = 1.0 / (1.0 + Lk) + 0.5 * (skew - 1.0)
    factor = complex(disk_factor(1.0 / Mk, skew)) if Mk != 0 else complex("nan")
    return float(alpha), float(w), True, factor


def multiloop_alpha(A, B, C, D, skew=0.0, omega=None, lower_bound=True, stable=None):
    """Multiloop disk size (independent complex perturbations of every channel).

    Returns ``(alpha, alpha_upper, w_crit, stable, factors)``: ``alpha`` from the
    AB13MD upper bound of ``mu`` at the refined peak (a Perron-scaled
    bound locates the peak on the grid), ``alpha_upper`` from the lower bound
    (``nan`` when ``lower_bound=False``).
    """
    _check_square(D, "loop")
    if stable is None:
        stable = bool(np.all(closed_loop_poles(A, B, C, D).real < -1e-9))
    if not stable:
        return 0.0, 0.0, math.nan, False, ()
    if omega is None:
        omega = default_frequencies(A, B, C, D)
    Ms = _sensitivity_offset(freqresp(A, B, C, D, omega), skew)
    scan = _perron_sigma(Ms)

    def m_at(w):
        return _sensitivity_offset(freqresp(A, B, C, D, w), skew)[0]

    def perron_at(w):
        return float(_perron_sigma(m_at(w)[None])[0])

    def mu_at(w):
        return mu_upper_bound(m_at(w))

    # Peaks of the Perron bound (>= the AB13MD bound) are candidates; AB13MD at each.
    # Where the two agree (the usual case) the peak is refined on the cheap bound and
    # confirmed with AB13MD, otherwise it is refined on AB13MD itself.
    logw = np.log10(omega)
    best_w, best_v = omega[0], -np.inf
    for i in _local_maxima(scan, 3):
        if scan[i] <= best_v:
            continue
        v_i = mu_at(omega[i])
        w_i = omega[i]
        if 0 < i < omega.size - 1:
            tight = v_i >= scan[i] * (1.0 - 1e-6)
            fun = perron_at if tight else mu_at
            res = minimize_scalar(lambda x: -fun(10.0 ** x), bounds=(logw[i - 1], logw[i + 1]),
                                  method="bounded", options={"xatol": 1e-5})
            w_r = 10.0 ** res.x
            v_r = min(-res.fun, mu_at(w_r)) if tight else -res.fun
            if v_r > v_i:
                w_i, v_i = w_r, v_r
        if v_i > best_v:
            best_w, best_v = w_i, v_i
    for w_end in (_DC_FACTOR * omega[0], math.inf):   # limits w -> 0 and w -> inf
        M_end = m_at(w_end)
        if _perron_sigma(M_end[None])[0] <= best_v:
            continue
        v_end = mu_upper_bound(M_end)
        if v_end > best_v:
            best_w, best_v = (0.0 if np.isfinite(w_end) else w_end), v_end
    alpha = 1.0 / best_v if best_v > 0 else math.inf
    alpha_up, factors = math.nan, ()
    if lower_bound:
        Mc = _sensitivity_offset(freqresp(A, B, C, D, best_w), skew)[0]
        lb, delta = mu_lower_bound(Mc)
        alpha_up = 1.0 / lb if lb > 0 else math.inf
        factors = tuple(complex(f) for f in disk_factor(delta, skew))
    return float(alpha), float(alpha_up), float(best_w), True, factors


# --------------------------------------------------------------------------
# public API on python-control systems
# --------------------------------------------------------------------------
def disk_margin(L, skew: float = 0.0, omega=None) -> DiskMargin:
    """Disk margin of a SISO loop ``L`` (negative feedback), thesis Eq. 26.

    Parameters
    ----------
    L : control.StateSpace or TransferFunction
        SISO loop transfer function.
    skew : float
        Disk skew sigma (0: balanced S-T margin).
    omega : array_like, optional
        Frequency grid (rad/s) on which the peak of ``|S + (sigma-1)/2|`` is
        located before refinement; default from the loop's poles.

    Returns
    -------
    DiskMargin
        ``alpha = 1 / ||S + (sigma - 1)/2||_inf`` (0 if the closed loop is unstable).

    Examples
    --------
    >>> import control as ct
    >>> dm = disk_margin(ct.tf(25, [1, 10, 10, 10]))
    >>> round(dm.alpha, 2), round(dm.gain_margin_db, 2), round(dm.phase_margin_deg, 1)
    (0.46, 4.05, 25.8)
    """
    A, B, C, D = _matrices(L, skew)
    if D.shape != (1, 1):
        raise ValueError(f"disk_margin needs a SISO loop, got {D.shape[0]} outputs x {D.shape[1]} inputs; "
                         "use loop_margins or multiloop_margin for MIMO loops")
    a, w, stable, f = siso_alpha(A, B, C, D, skew, _grid(omega))
    return margin_from_alpha(a, w, skew, stable=stable, factors=(f,))


def _grid(omega):
    if omega is None:
        return None
    omega = np.asarray(omega, dtype=float)
    if omega.ndim != 1 or omega.size < 3 or np.any(omega <= 0):
        raise ValueError("omega must be a 1-D grid of at least 3 positive frequencies (rad/s)")
    return np.sort(omega)


def loop_margins(L, skew: float = 0.0, omega=None) -> dict:
    """Loop-at-a-time disk margins of a square MIMO loop.

    Each channel is broken in turn with all the other channels closed (as
    MATLAB's ``diskmargin(L)`` and thesis ch. 4.2 step 8).

    Parameters
    ----------
    L : control.StateSpace or TransferFunction
        Square continuous-time loop transfer function (negative feedback).
    skew : float
        Disk skew sigma (0: balanced S-T disk, 1: S-based, -1: T-based).
    omega : array_like, optional
        Frequency grid (rad/s, at least 3 positive points) on which the peak is
        located before refinement; default from the loop's poles.

    Returns
    -------
    dict
        Output name of each channel -> :class:`DiskMargin`.
    """
    A, B, C, D = _matrices(L, skew)
    _check_square(D, "loop")
    stable = bool(np.all(closed_loop_poles(A, B, C, D).real < -1e-9))
    grid = _grid(omega)
    names = list(ct.ss(L).output_labels)
    out = {}
    for k, name in enumerate(names):
        a, w, st, f = siso_alpha(A, B, C, D, skew, grid, channel=k, stable=stable)
        out[name] = margin_from_alpha(a, w, skew, stable=st, factors=(f,))
    return out


def multiloop_margin(L, skew: float = 0.0, omega=None, lower_bound: bool = True) -> DiskMargin:
    """Multiloop disk margin: independent simultaneous disk factors in every channel of ``L``.

    ``alpha = 1 / sup_w mu(S + (sigma - 1)/2 I)`` with ``mu`` bounded above by
    SLICOT AB13MD (guaranteed ``alpha``) and below by :func:`mu_lower_bound`
    (``alpha_upper``, with the destabilising factors in ``critical_factors``).

    Parameters
    ----------
    L : control.StateSpace or TransferFunction
        Square continuous-time loop transfer function (negative feedback).
    skew : float
        Disk skew sigma (0: balanced S-T disk, 1: S-based, -1: T-based).
    omega : array_like, optional
        Frequency grid (rad/s, at least 3 positive points) on which the peak is
        located before refinement; default from the loop's poles.
    lower_bound : bool
        Also compute the lower bound of ``mu`` (``alpha_upper`` and
        ``critical_factors``); if ``False``, ``alpha_upper = alpha`` and no factors.

    Returns
    -------
    DiskMargin
        Zero margin when the nominal closed loop is unstable.
    """
    A, B, C, D = _matrices(L, skew)
    a, au, w, stable, factors = multiloop_alpha(A, B, C, D, skew, _grid(omega), lower_bound)
    return margin_from_alpha(a, w, skew, au if lower_bound else a, stable, factors)


def io_loop(P, C) -> ct.StateSpace:
    """Loop broken at all plant inputs and outputs at once: ``[[0, C], [-P, 0]]``.

    For ``u = -C y``: with factors ``F_u`` at the plant inputs and ``F_y`` at
    the outputs, the closed loop is ``(I + io_loop(P, C) diag(F_u, F_y))``;
    for ``F = I`` it reduces to ``I + P C``.  Inputs are the plant inputs
    followed by the controller inputs; outputs the controller outputs
    followed by the plant outputs.

    Parameters
    ----------
    P : control.StateSpace or TransferFunction
        Plant, ``m`` inputs and ``p`` outputs (continuous-time).
    C : control.StateSpace or TransferFunction
        Controller, plant outputs -> plant inputs.

    Returns
    -------
    control.StateSpace
        Square ``(m + p)`` loop named ``io_loop``; inputs ``<name>_in``, outputs the
        plant input and output names.
    """
    P, C = ct.ss(P), ct.ss(C)
    if C.ninputs != P.noutputs or C.noutputs != P.ninputs:
        raise ValueError(f"controller is {C.noutputs}x{C.ninputs} but the plant is {P.noutputs}x{P.ninputs}; "
                         "need C: plant outputs -> plant inputs")
    Ap, Bp, Cp, Dp = _matrices(P)
    Ac, Bc, Cc, Dc = _matrices(C)
    np_, nc = Ap.shape[0], Ac.shape[0]
    nu, ny = P.ninputs, P.noutputs
    A = np.block([[Ap, np.zeros((np_, nc))], [np.zeros((nc, np_)), Ac]])
    B = np.block([[Bp, np.zeros((np_, ny))], [np.zeros((nc, nu)), Bc]])
    Cm = np.block([[np.zeros((nu, np_)), Cc], [-Cp, np.zeros((ny, nc))]])
    Dm = np.block([[np.zeros((nu, nu)), Dc], [-Dp, np.zeros((ny, ny))]])
    inputs = [f"{n}_in" for n in P.input_labels] + [f"{n}_in" for n in P.output_labels]
    outputs = list(P.input_labels) + list(P.output_labels)
    return ct.ss(A, B, Cm, Dm, inputs=inputs, outputs=outputs, name="io_loop")


def input_output_margin(P, C, skew: float = 0.0, omega=None, lower_bound: bool = True) -> DiskMargin:
    """Simultaneous input-output disk margin (MATLAB's ``MMIO``) of ``u = -C y`` around ``P``.

    Independent disk factors at every plant input and every plant output at
    the same time; computed as the multiloop margin of :func:`io_loop`.

    Parameters
    ----------
    P : control.StateSpace or TransferFunction
        Plant (continuous-time).
    C : control.StateSpace or TransferFunction
        Controller, plant outputs -> plant inputs.
    skew : float
        Disk skew sigma (0: balanced S-T disk, 1: S-based, -1: T-based).
    omega : array_like, optional
        Frequency grid (rad/s, at least 3 positive points) on which the peak is
        located before refinement; default from the loop's poles.
    lower_bound : bool
        Also compute the lower bound of ``mu`` (``alpha_upper`` and
        ``critical_factors``); if ``False``, ``alpha_upper = alpha`` and no factors.

    Returns
    -------
    DiskMargin
    """
    return multiloop_margin(io_loop(P, C), skew, omega, lower_bound)
