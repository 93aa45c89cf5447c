"""Tuning goals, each giving a normalised value ``gamma`` (met when ``gamma <= 1``).

Each goal has a ``name``, a ``role`` (``"hard"`` or ``"soft"``) and the
``models`` it applies to (1-based model numbers as in the thesis and MATLAB;
``None`` means every model).  The tuner reports, per goal and model, the
nominal and worst-case values, the uncertain parameters of the worst case and
the binding frequency.  The goals, after the MATLAB ``TuningGoal`` classes
they are named after:

* gain type (exact H-infinity evaluation): :class:`Gain`, :class:`WeightedGain`,
  :class:`Margins` (disk margins at a loop opening), :class:`Sensitivity`,
  :class:`ComplementarySensitivity` (and :class:`LoopShape`, a target loop shape ``L_d`` as the
  pair of them, with :func:`loop_shape` for ``L_d = wc/s``),
  :class:`Rejection`, :class:`Overshoot` (H-infinity proxy);
* time domain: :class:`StepTracking` (closed form);
* other: :class:`Poles` (closed-loop pole region), :class:`Variance` (H2 norm).

:class:`Gain` (MATLAB ``TuningGoal.Gain`` with a frequency-dependent bound)
    ``gamma = || T_{input -> output}(s) / bound(s) ||_inf`` with ``bound`` the
    largest allowed gain (the "inverted filter" of the thesis, e.g. a
    :func:`~ghame_lib.robust.weights.makeweight` shape).  Evaluated exactly
    with the Hamiltonian method on ``T`` in series with ``1/bound``.

:class:`StepTracking` (after MATLAB ``TuningGoal.StepTracking``)
    The relative gap between the unit-step response ``y`` of ``T`` and that
    of the reference model, ``y_ref``:

        gap = || y - y_ref ||_[0, h] / || y_ref - 1 ||_[0, h],      gamma = gap / relgap,

    with ``||f||_[0, h] = (int_0^h f(t)^2 dt)^(1/2)`` on a *finite horizon*
    ``h`` (``horizon_s``, default 10 s).  The finite horizon keeps the goal
    well posed when the closed-loop DC gain differs from the reference
    model's (an infinite-horizon error norm would then diverge; the published
    nominal prefilter has DC gain 1.004).  The integrals are evaluated in
    closed form (Lyapunov equation and matrix exponential), not by
    simulation; the closed loop must be stable.
"""

from __future__ import annotations

import control as ct
import numpy as np
import scipy.linalg as sla

from ghame_lib.robust.hinf import check_system, freqresp, linf_norm, sigma_max, ss_matrices


def _names(x, goal):
    """The signals of goal ``goal``: one name or a non-empty list of distinct names."""
    names = [x] if isinstance(x, str) else list(x) if x is not None else []
    if not names or not all(isinstance(n, str) and n for n in names) or len(set(names)) != len(names):
        raise ValueError(f"goal {goal!r}: signals {x!r} must be a name or a non-empty list of distinct names")
    return names


def _check_role(role):
    if role not in ("hard", "soft"):
        raise ValueError(f"role = {role!r} must be 'hard' or 'soft'")
    return role


class Goal:
    """Base class: ``name``, ``role``, ``models``, ``inputs``, ``outputs``."""

    kind = "goal"
    offset = None
    """Gain-type goals only: ``c`` such that the goal bounds ``T + c I`` instead of the closed
    loop ``T`` itself (``None``: no offset; see :class:`Margins`)."""

    def applies_to(self, model: int) -> bool:
        """Whether the goal applies to 1-based model number ``model``."""
        return self.models is None or model in self.models

    def describe(self) -> dict:
        d = {"name": self.name, "kind": self.kind, "role": self.role,
             "inputs": self.inputs, "outputs": self.outputs,
             "models": None if self.models is None else list(self.models)}
        if getattr(self, "band", None) is not None:
            d["band"] = list(self.band)
        return d


class Gain(Goal):
    """Frequency-dependent gain bound ``sigma_max(T(jw)) <= |bound(jw)|``.

    Parameters
    ----------
    name : str
    input, output : str or list of str
        Analysis points.
    bound : float or control.TransferFunction
        Largest allowed gain; a SISO, stable, minimum-phase, biproper
        transfer function (or a positive constant).
    role : {"hard", "soft"}
    models : list of int, optional
        1-based model numbers (``None``: all).
    band : (float, float), optional
        Restrict the goal to the frequencies ``lo <= w <= hi`` [rad/s] (``hi`` may be ``inf``),
        as systune's ``Focus``.  The value is then the largest ratio in the band, found on a
        dense grid refined at its local maxima and at the band's edges (not with the Hamiltonian
        method, which sees every frequency).

    Examples
    --------
    ``T = 10/(s + 10)`` against the bound ``0.5 (s + 20)/(s + 1)``: the ratio is 0.1 at ``w = 0``
    and tends to 0 at high frequency; the exact peak in between, against a dense sweep:

    >>> import control as ct, numpy as np
    >>> g = Gain("T", "r", "y", ct.tf([0.5, 10.0], [1.0, 1.0]))
    >>> gam, w = g.gamma(ct.tf([10.0], [1.0, 10.0]))
    >>> wd = np.logspace(-3, 4, 200001)
    >>> dense = np.max(np.abs(10 / (1j * wd + 10)) / g.bound_mag(wd))
    >>> bool(abs(gam - dense) < 1e-8 * dense), bool(gam > 0.1)
    (True, True)
    """

    kind = "gain"

    def __init__(self, name, input, output, bound, role="hard", models=None, band=None):
        self.name = name
        self.inputs, self.outputs = _names(input, name), _names(output, name)
        self.role = _check_role(role)
        self.models = None if models is None else [int(m) for m in models]
        self.band = _check_band(name, band)
        if (isinstance(bound, (int, float, np.integer, np.floating, np.ndarray)) and np.ndim(bound) == 0
                and not isinstance(bound, bool)):
            if not 0 < float(bound) < np.inf:
                raise ValueError(f"goal {name!r}: bound = {bound} must be positive and finite")
            bound = ct.tf([float(bound)], [1.0])
        check_system(bound, f"goal {name!r}: the bound")
        bound = ct.tf(bound)
        if bound.ninputs != 1 or bound.noutputs != 1:
            raise ValueError(f"goal {name!r}: the bound must be SISO")
        num = np.trim_zeros(np.asarray(bound.num[0][0], float), "f")
        den = np.trim_zeros(np.asarray(bound.den[0][0], float), "f")
        if len(num) != len(den):
            raise ValueError(f"goal {name!r}: the bound must be biproper (equal numerator and "
                             f"denominator orders), got {len(num) - 1}/{len(den) - 1}")
        for label, poly in (("poles", den), ("zeros", num)):
            r = np.roots(poly)
            if r.size and np.max(r.real) >= 0:
                raise ValueError(f"goal {name!r}: the bound's {label} must be in the open left half plane")
        self.bound = bound
        self._num, self._den = num, den
        # 1/bound as a state space (controllable canonical form)
        self.weight = ss_matrices(ct.tf(den, num))

    def __getstate__(self):
        st = dict(self.__dict__)
        st["bound"] = None          # python-control objects do not pickle; _num/_den/weight suffice
        return st

    def bound_mag(self, omega) -> np.ndarray:
        """``|bound(j w)|`` at frequencies ``omega`` [rad/s]."""
        jw = 1j * np.asarray(omega, float)
        return np.abs(np.polyval(self._num, jw) / np.polyval(self._den, jw))

    def bound_inf(self) -> float:
        """``|bound(j w)|`` as ``w -> inf`` (the bound is biproper)."""
        return float(abs(self._num[0] / self._den[0]))

    def weighted(self, T):
        """``(A, B, C, D)`` of ``(1/bound) T`` for a closed loop ``T`` (tuple or LTI)."""
        At, Bt, Ct, Dt = ss_matrices(T)
        Aw, Bw, Cw, Dw = self.weight
        ny = Ct.shape[0]
        I = np.eye(ny)
        Aw, Bw, Cw, Dw = (np.kron(I, Aw), np.kron(I, Bw), np.kron(I, Cw), np.kron(I, Dw))
        nt, nw = At.shape[0], Aw.shape[0]
        A = np.block([[At, np.zeros((nt, nw))], [Bw @ Ct, Aw]])
        B = np.vstack([Bt, Bw @ Dt])
        C = np.hstack([Dw @ Ct, Cw])
        return A, B, C, Dw @ Dt

    def gamma(self, T, tol: float = 1e-10, omega_hint=None):
        """Exact ``(gamma, peak frequency)`` of a stable closed loop ``T`` (input -> output);
        ``omega_hint``: frequencies near the expected peak [rad/s], see
        :func:`~ghame_lib.robust.hinf.linf_norm` (the value does not depend on them)."""
        A = ss_matrices(T)[0]
        if A.size and np.max(np.linalg.eigvals(A).real) >= 0:
            return float("inf"), float("nan")
        if getattr(self, "band", None) is not None:
            return band_peak(self.weighted(T), *self.band)
        return linf_norm(self.weighted(T), tol=tol, omega_hint=omega_hint)


def _check_band(name, band):
    if band is None:
        return None
    lo, hi = (float(b) for b in band)
    if not 0.0 <= lo < hi:
        raise ValueError(f"goal {name!r}: band = {band} must satisfy 0 <= lo < hi")
    return lo, hi


def band_peak(sys, lo: float, hi: float, n: int = 2000):
    """Largest ``sigma_max(G(jw))`` over ``lo <= w <= hi`` and its frequency.

    A log grid of ``n`` points spanning the band (or, where the band is wider,
    three decades beyond the poles' magnitudes), the band's edges and the poles'
    magnitudes and damped frequencies inside the band; the five largest local
    maxima are refined by bounded scalar maximisation between their grid
    neighbours.  For ``hi = inf`` the high-frequency limit ``sigma_max(D)`` is
    a candidate (its frequency is reported as ``inf``).

    Parameters
    ----------
    sys : tuple or LTI
        A stable system ``(A, B, C, D)``.
    lo, hi : float
        The band [rad/s].
    n : int
        Grid points.

    Returns
    -------
    (float, float)
        The peak and its frequency.

    Examples
    --------
    ``1/(s + 1)`` is largest at the band's lower edge:

    >>> g, w = band_peak(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), 2.0, 10.0)
    >>> round(g, 6), w                                          # 1/sqrt(5)
    (0.447214, 2.0)
    """
    from scipy.optimize import minimize_scalar
    A, B, C, D = (np.asarray(m, float) for m in ss_matrices(sys))
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
    mags = np.abs(lam[np.abs(lam) > 0])
    a = max(lo, (mags.min() if mags.size else 1.0) * 1e-3, 1e-12)
    b = min(hi, max((mags.max() if mags.size else 1.0) * 1e3, 10.0 * a))
    if not b > a:                                   # a band below every pole: grid the band itself
        a = max(lo, 1e-12 * b)
    cand = [np.logspace(np.log10(a), np.log10(b), n) if b > a else np.array([a]),
            np.abs(lam.imag), np.abs(lam), [lo]] + ([[hi]] if np.isfinite(hi) else [])
    w = np.unique(np.concatenate([np.ravel(c) for c in cand]))
    w = w[(w >= lo) & (w <= hi)]

    def f(x):
        return float(sigma_max(freqresp(A, B, C, D, np.array([x])))[0])

    vals = sigma_max(freqresp(A, B, C, D, w))
    best_v, best_w = -np.inf, float("nan")
    k = np.argsort(-vals)
    peaks = [i for i in k if (i == 0 or vals[i] >= vals[i - 1]) and (i == w.size - 1 or vals[i] >= vals[i + 1])][:5]
    for i in peaks:
        l_, r_ = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        v, x = vals[i], w[i]
        if r_ > l_:
            res = minimize_scalar(lambda t: -f(t), bounds=(l_, r_), method="bounded",
                                  options={"xatol": 1e-10 * max(x, 1e-12)})
            if -res.fun > v:
                v, x = -res.fun, float(res.x)
        if v > best_v:
            best_v, best_w = float(v), float(x)
    if not np.isfinite(hi):
        hf = float(sigma_max(D[None])[0]) if D.size else 0.0
        if hf > best_v:
            best_v, best_w = hf, float("inf")
    return best_v, best_w


def _step_error_norm2_expm(A, B, C, D, horizon):
    """Reference implementation (Lyapunov equation + matrix exponential), one system."""
    n = A.shape[0]
    x0 = np.linalg.solve(A, B[:, 0])
    e_inf = float(D[0, 0] - C[0] @ x0)
    W = sla.solve_continuous_lyapunov(A.T, -np.outer(C[0], C[0]))
    E = sla.expm(A * horizon)
    Ex0 = E @ x0
    quad = x0 @ W @ x0 - Ex0 @ W @ Ex0
    lin = 2.0 * e_inf * float(C[0] @ np.linalg.solve(A, Ex0 - x0))
    return max(float(quad + lin + e_inf**2 * horizon), 0.0) if n else e_inf**2 * horizon


def _phi(m, em1, h):
    """``(exp(m h) - 1) / m`` given ``em1 ~ exp(m h) - 1`` (recomputed with expm1 where ``|m h|`` is
    small, where the difference would cancel); ``h`` at ``m = 0``."""
    mh = m * h
    small = np.abs(mh) < 0.1
    if np.any(small):
        em1 = np.array(em1)
        em1[small] = np.expm1(mh[small])
    zero = np.abs(mh) < 1e-12
    return np.where(zero, h, em1 / np.where(zero, 1.0, m))


def step_error_norm2(A, B, C, D, horizon: float, cond_max: float = 1e7):
    """``int_0^h e(t)^2 dt`` for the unit-step response ``e`` of stable SISO systems.

    With the eigen-decomposition ``A = V diag(l) V^-1`` the response is
    ``e(t) = e_inf + sum_i c_i exp(l_i t)``, ``c_i = (C V)_i (V^-1 B)_i / l_i``,
    ``e_inf = D - sum_i c_i``, and the integral is, in closed form,

        e_inf^2 h + 2 e_inf sum_i c_i phi(l_i) + sum_ij c_i c_j phi(l_i + l_j),
        phi(m) = (exp(m h) - 1) / m.

    Leading batch axes are allowed (``A`` of shape ``(..., n, n)``).  Systems
    whose eigenvector matrix has a condition number above ``cond_max`` (nearly
    defective; the Frobenius-norm condition number, an upper bound of the
    2-norm one) are evaluated with the Lyapunov equation and ``expm`` instead:
    ``x0' (W - e^{A'h} W e^{Ah}) x0 + 2 e_inf C A^-1 (e^{Ah} - I) x0 + e_inf^2 h``,
    ``x0 = A^-1 B``, ``A' W + W A + C' C = 0``.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices of the error system (one input, one output), shapes
        ``(..., n, n)``, ``(..., n, 1)``, ``(..., 1, n)``, ``(..., 1, 1)``.
    horizon : float
        Upper limit ``h`` of the integral [s].
    cond_max : float
        Eigenvector condition number above which the Lyapunov/``expm`` form is used.

    Returns
    -------
    ndarray
        The integral, shape of the batch axes [unit of e squared times s].
    """
    A, B, C, D = (np.asarray(m, float) for m in (A, B, C, D))
    batch = A.shape[:-2]
    n = A.shape[-1]
    h = float(horizon)
    if n == 0:
        return (D[..., 0, 0] ** 2) * h
    lam, V = np.linalg.eig(A)
    with np.errstate(all="ignore"):
        try:
            Vi = np.linalg.inv(V)
        except np.linalg.LinAlgError:
            Vi = np.full(V.shape, np.nan + 0j)
        # Frobenius condition number: an upper bound of the 2-norm one, without an SVD
        cond = np.linalg.norm(V, axis=(-2, -1)) * np.linalg.norm(Vi, axis=(-2, -1))
        CV = np.einsum("...i,...ij->...j", C[..., 0, :], V)
        VB = np.einsum("...ij,...j->...i", Vi, B[..., :, 0])
        c = CV * VB / lam
        e_inf = D[..., 0, 0] - np.real(np.sum(c, axis=-1))
        E = np.exp(lam * h)
        I1 = np.real(np.sum(c * _phi(lam, E - 1.0, h), axis=-1))
        M = lam[..., :, None] + lam[..., None, :]
        I2 = np.real(np.einsum("...i,...j,...ij->...", c, c,
                               _phi(M, E[..., :, None] * E[..., None, :] - 1.0, h)))
    J = e_inf**2 * h + 2.0 * e_inf * I1 + I2
    bad = ~(cond < cond_max)
    if np.any(bad):
        J = np.array(J, dtype=float, copy=True).reshape(batch)
        for idx in zip(*np.nonzero(bad.reshape(batch))) if batch else [()]:
            J[idx] = _step_error_norm2_expm(A[idx], B[idx], C[idx], D[idx], h)
        return J if batch else float(J)
    J = np.maximum(J, 0.0)
    return J if batch else float(J)


def _dphi(m, h):
    """``d phi / d m`` with ``phi(m) = (exp(m h) - 1)/m``: ``h^2 g(m h)``, ``g(z) = (z e^z - expm1 z)/z^2``
    (its Taylor series where ``|m h|`` is small, where the difference would cancel)."""
    z = m * h
    small = np.abs(z) < 0.1
    with np.errstate(all="ignore"):
        zs = np.where(small, 1.0, z)
        g = (zs * np.exp(zs) - np.expm1(zs)) / zs**2
    series = 0.5 + z * (1 / 3 + z * (1 / 8 + z * (1 / 30 + z * (1 / 144 + z * (1 / 840 + z / 5760)))))
    return h * h * np.where(small, series, g)


def step_error_modal(lam, res, d, horizon: float, dlam=None, dres=None, dd=None):
    """``int_0^h e(t)^2 dt`` of step responses from their modal data, with directional derivatives.

    For a diagonalisable, stable SISO system with eigenvalues ``l_i`` and
    residues ``r_i = (C v_i)(w_i^T B)`` (``v_i``/``w_i^T`` the right/left
    eigenvectors, ``w_i^T v_i = 1``) the unit-step response is
    ``e(t) = e_inf + sum_i c_i exp(l_i t)`` with ``c_i = r_i / l_i`` and
    ``e_inf = d - sum_i c_i``; the integral is the closed form of
    :func:`step_error_norm2`.  Its derivative along a direction in which the
    eigenvalues, residues and feedthrough change by ``dlam``, ``dres``, ``dd``
    is the exact first-order change of that closed form.

    Parameters
    ----------
    lam, res : array_like
        Eigenvalues and residues, complex, shape ``(..., n)``.
    d : array_like
        Feedthrough, shape ``(...)``.
    horizon : float
        Upper limit ``h`` of the integral [s].
    dlam, dres, dd : array_like, optional
        Their derivatives along ``nd`` directions, shapes ``(nd, ..., n)``, ``(nd, ..., n)``,
        ``(nd, ...)``.

    Returns
    -------
    J : ndarray
        The integral, shape ``(...)`` [unit of e squared times s].
    dJ : ndarray
        Only with the derivatives: ``(nd, ...)``.

    Examples
    --------
    The step response of ``1/(s + 1)`` minus 1 is ``-exp(-t)`` (one mode, ``l = -1``, ``r = 1``,
    ``d = -1``): the integral is ``(1 - exp(-2 h))/2``.

    >>> import numpy as np
    >>> J = step_error_modal(np.array([-1.0 + 0j]), np.array([1.0 + 0j]), np.array(-1.0), 3.0)
    >>> bool(abs(J - (1 - np.exp(-6.0)) / 2) < 1e-14)
    True
    """
    lam, res = np.asarray(lam, complex), np.asarray(res, complex)
    d = np.asarray(d, float)
    h = float(horizon)
    with np.errstate(all="ignore"):
        c = res / lam
        e_inf = d - np.real(np.sum(c, axis=-1))
        E = np.exp(lam * h)
        p1 = _phi(lam, E - 1.0, h)
        M = lam[..., :, None] + lam[..., None, :]
        p2 = _phi(M, E[..., :, None] * E[..., None, :] - 1.0, h)
        S1 = np.real(np.sum(c * p1, axis=-1))
        cp2 = np.einsum("...ij,...j->...i", p2, c)
        S2 = np.real(np.sum(c * cp2, axis=-1))
        J = e_inf**2 * h + 2.0 * e_inf * S1 + S2
        if dlam is None:
            return J
        dlam, dres = np.asarray(dlam, complex), np.asarray(dres, complex)
        dc = dres / lam - c * dlam / lam
        de_inf = np.asarray(dd, float) - np.real(np.sum(dc, axis=-1))
        q1 = _dphi(lam, h)
        dS1 = np.real(np.sum(dc * p1 + c * q1 * dlam, axis=-1))
        q2c = np.einsum("...ij,...j->...i", _dphi(M, h), c) * c
        dS2 = np.real(2.0 * np.sum(dc * cp2, axis=-1) + 2.0 * np.sum(dlam * q2c, axis=-1))
        dJ = 2.0 * e_inf * h * de_inf + 2.0 * de_inf * S1 + 2.0 * e_inf * dS1 + dS2
    return J, dJ


class StepTracking(Goal):
    """Match the unit-step response of a reference model (module docstring).

    Parameters
    ----------
    name : str
    input, output : str
        Analysis points (SISO).
    reference : control.TransferFunction or StateSpace
        Stable SISO reference model.
    relgap : float
        Allowed relative gap (e.g. 0.15 for 15 %).
    horizon_s : float
        Length of the time window of the error norms [s].
    role, models : as for :class:`Gain`.

    Examples
    --------
    The reference model itself has no gap; the first-order loop ``1/(s + 1)`` against the
    reference ``1/(0.5 s + 1)`` on a 20 s horizon, against the integrals of the closed-form step
    responses:

    >>> import control as ct, numpy as np
    >>> g = StepTracking("T", "r", "y", ct.tf([1.0], [0.5, 1.0]), relgap=0.5, horizon_s=20.0)
    >>> round(g.gap(ct.tf([1.0], [0.5, 1.0])), 9)
    0.0
    >>> t = np.linspace(0.0, 20.0, 200001)
    >>> e, e_ref = np.exp(-t) - np.exp(-2 * t), -np.exp(-2 * t)          # y - y_ref, y_ref - 1
    >>> sim = np.sqrt(np.trapezoid(e**2, t) / np.trapezoid(e_ref**2, t))
    >>> bool(abs(g.gap(ct.tf([1.0], [1.0, 1.0])) - sim) < 1e-6)
    True
    """

    kind = "step_tracking"

    def __init__(self, name, input, output, reference, relgap, horizon_s: float = 10.0,
                 role="hard", models=None):
        self.name = name
        self.inputs, self.outputs = _names(input, name), _names(output, name)
        if len(self.inputs) != 1 or len(self.outputs) != 1:
            raise ValueError(f"goal {name!r}: StepTracking is SISO")
        self.role = _check_role(role)
        self.models = None if models is None else [int(m) for m in models]
        if not relgap > 0:
            raise ValueError(f"goal {name!r}: relgap = {relgap} must be positive")
        if not horizon_s > 0:
            raise ValueError(f"goal {name!r}: horizon_s = {horizon_s} must be positive")
        self.relgap, self.horizon_s = float(relgap), float(horizon_s)
        check_system(reference, f"goal {name!r}: the reference model")
        self.reference = ct.ss(reference)
        self.ref = ss_matrices(self.reference)
        if self.ref[0].size and np.max(np.linalg.eigvals(self.ref[0]).real) >= 0:
            raise ValueError(f"goal {name!r}: the reference model must be stable")
        Ar, Br, Cr, Dr = self.ref
        self.ref_norm2 = step_error_norm2(Ar, Br, Cr, Dr - 1.0, self.horizon_s)

    def __getstate__(self):
        st = dict(self.__dict__)
        st["reference"] = None      # the matrices in ``ref`` suffice for the numerics
        return st

    def error_system(self, T):
        """``(A, B, C, D)`` of ``T - reference`` (parallel connection)."""
        At, Bt, Ct, Dt = ss_matrices(T)
        Ar, Br, Cr, Dr = self.ref
        A = sla.block_diag(At, Ar)
        return A, np.vstack([Bt, Br]), np.hstack([Ct, -Cr]), Dt - Dr

    def gap(self, T) -> float:
        """Relative gap of a stable closed loop ``T``; ``inf`` if unstable."""
        A = ss_matrices(T)[0]
        if A.size and np.max(np.linalg.eigvals(A).real) >= 0:
            return float("inf")
        return float(np.sqrt(step_error_norm2(*self.error_system(T), self.horizon_s) / self.ref_norm2))

    def gamma(self, T, tol=None):
        """``(gap / relgap, nan)`` (no peak frequency for a time-domain goal)."""
        return self.gap(T) / self.relgap, float("nan")


# ----------------------------------------------------------------------------------------------
# goals at a loop opening: a closed loop plus a constant (Margins, Sensitivity, Rejection)
# ----------------------------------------------------------------------------------------------

_MEASURED = {"before": 0, "after": 1}


def _check_measured(name, measured):
    if measured not in _MEASURED:
        raise ValueError(f"goal {name!r}: measured = {measured!r} must be 'before' or 'after'")
    return measured


class _LoopPointGain(Gain):
    """A gain bound on ``T_{input -> output} + offset I`` (a square channel at a loop opening).

    At a loop opening the analysis input ``d`` is added to a signal ``x`` that
    travels around the loop: ``x_down = x + d`` goes downstream and comes back
    as ``x = -L x_down`` (negative feedback, ``L`` the loop transfer at the
    opening).  With ``measured="before"`` the analysis output is ``x`` (the
    signal *before* the injection), so ``T_{d -> x} = -L (I + L)^-1 = -T``
    and ``S = I + T_{d -> x}``; with ``measured="after"`` it is ``x_down`` and
    ``T_{d -> x_down} = S``.
    """

    offsets: dict = {}
    """``offset`` of the channel for each ``measured`` (a bound on ``T + offset I``; set by the
    goals that use the shared constructor below)."""

    def __init__(self, name, input, output, bound, measured: str = "before", role="hard", models=None,
                 band=None):
        self._init_point(name, input, output, measured)
        super().__init__(name, input, output, bound, role=role, models=models, band=band)
        self.offset = self.offsets[self.measured]

    def _init_point(self, name, input, output, measured):
        ins, outs = _names(input, name), _names(output, name)
        if len(ins) != len(outs):
            raise ValueError(f"goal {name!r}: a loop opening has as many inputs as outputs, got "
                             f"{len(ins)} and {len(outs)}")
        self.measured = _check_measured(name, measured)

    def weighted(self, T):
        """``(A, B, C, D)`` of ``(1/bound) (T + offset I)``.

        Parameters
        ----------
        T : control.StateSpace or tuple
            The closed loop from the goal's input to its output.

        Returns
        -------
        tuple of numpy.ndarray
        """
        At, Bt, Ct, Dt = ss_matrices(T)
        return Gain.weighted(self, (At, Bt, Ct, Dt + self.offset * np.eye(Dt.shape[0])))

    def describe(self) -> dict:
        return dict(super().describe(), measured=self.measured, offset=self.offset)


def margins_alpha(gain_margin_db: float, phase_margin_deg: float) -> float:
    """Smallest balanced (skew 0) disk size that guarantees both margins.

    A balanced disk of size ``alpha`` covers the gains ``[(2 - alpha)/(2 + alpha),
    (2 + alpha)/(2 - alpha)]`` and the phases ``+-2 atan(alpha/2)``
    (Seiler, Packard & Gahinet 2020, section "Disk margins"), so

        alpha = max(2 (g - 1)/(g + 1), 2 tan(PM/2)),   g = 10^(GM/20).

    Parameters
    ----------
    gain_margin_db : float
        Required disk gain margin [dB], ``> 0``.
    phase_margin_deg : float
        Required disk phase margin [deg], in ``[0, 180)``.

    Returns
    -------
    float
        The disk size ``alpha`` (``< 2``).

    Examples
    --------
    >>> round(margins_alpha(6.0, 35.0), 5)     # the gain margin decides: 2 (g - 1)/(g + 1)
    0.66456
    >>> round(margins_alpha(1.0, 60.0), 5)     # the phase margin decides: 2 tan(30 deg)
    1.1547
    """
    g = 10.0 ** (float(gain_margin_db) / 20.0)
    pm = float(phase_margin_deg)
    if not g > 1.0:
        raise ValueError(f"gain margin {gain_margin_db} dB must be > 0 dB")
    if not 0.0 <= pm < 180.0:
        raise ValueError(f"phase margin {phase_margin_deg} deg must be in [0, 180)")
    return float(max(2.0 * (g - 1.0) / (g + 1.0), 2.0 * np.tan(np.radians(pm) / 2.0)))


class Margins(_LoopPointGain):
    """Disk-based gain and phase margins at a loop opening (after MATLAB ``TuningGoal.Margins``).

    The balanced disk margin at the opening is ``alpha = 1 / ||(S - T)/2||_inf``
    for a SISO loop, ``S = (I + L)^-1``, ``T = I - S`` (Seiler, Packard &
    Gahinet, "An introduction to disk margins", IEEE CSM 40(5), 2020,
    bib key ``seiler_disk``).  The goal asks for a disk of size ``alpha_req =``
    :func:`margins_alpha` ``(gain_margin_db, phase_margin_deg)``:

        gamma = alpha_req ||(S - T)/2||_inf = alpha_req / alpha        (met when <= 1),

    a gain-type goal on ``(S - T)/2 = T_{input -> output} + c I`` with
    ``c = 1/2`` (``measured="before"``) or ``c = -1/2`` (``"after"``; see
    :class:`_LoopPointGain`) and the constant bound ``1/alpha_req``, tuned and
    evaluated like :class:`Gain` (exactly, with the Hamiltonian method).  An
    unstable closed loop has no margin (``gamma = inf``).

    For a MIMO opening (several channels broken at once) the value is
    ``alpha_req ||D (S - T)/2 D^-1||_inf`` with a static diagonal scaling
    ``D = diag(scaling)`` (default the identity).  Any such norm bounds the
    structured singular value of ``(S - T)/2`` from above, so a met goal
    guarantees the multiloop disk margin (independent, simultaneous disk
    factors in every channel) at each evaluated model and parameter sample.
    :meth:`optimal_scaling` computes the static ``D`` that minimises the norm
    for given closed loops.  With ``scaling="optimal"`` the tuner re-optimises
    ``D``, as MATLAB does: ``D`` is fixed during each local search and re-optimised
    at its result on the active set (every sample of every model the goal
    applies to), then the search goes on, up to ``scaling_rounds`` times (see
    :func:`~ghame_lib.robust.tune.tune`); the reported values are exact for the
    final ``D`` (kept in :attr:`scaling` and :attr:`TuneResult.scalings`), which
    is optimal on a frequency grid (a grid optimum; any ``D`` gives a valid
    bound).  :meth:`disk_margin` reports the scaled value.

    Parameters
    ----------
    name : str
        Goal name.
    input, output : str or list of str
        Analysis input injected at the opening and the analysis output that
        measures the loop signal there (equal counts).
    gain_margin_db : float
        Required disk gain margin [dB] (gain may rise or fall by this factor).
    phase_margin_deg : float
        Required disk phase margin [deg].
    measured : {"before", "after"}
        Whether ``output`` is the signal before the injection point (it then
        reads ``-T``) or after it (``S``).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).
    band : (float, float), optional
        Frequency band [rad/s] the margins are required in (see :class:`Gain`).
    scaling : array_like of float or "optimal", optional
        Positive diagonal of the static scaling ``D`` of a MIMO opening (one per channel), or
        ``"optimal"``: re-optimised by the tuner (starting from the identity).

    Examples
    --------
    The loop ``L = 2/(s + 1)^2`` opened at the plant input, against python-control's
    disk margin (on a grid of 20001 frequencies):

    >>> import control as ct, numpy as np
    >>> from ghame_lib.robust import LoopModel, TunableGain
    >>> G = ct.tf([2.0], [1.0, 2.0, 1.0], inputs="u_p", outputs="y")
    >>> inject = ct.summing_junction(["u", "d"], "u_p")
    >>> K = TunableGain("K", "y", "u", value=-1.0)                      # u = -y
    >>> loop = LoopModel([G, inject], [K], ["d"], ["u", "y"])
    >>> goal = Margins("input", "d", "u", gain_margin_db=6.0, phase_margin_deg=35.0)
    >>> T = loop.closed_loop([K.initial], inputs="d", outputs="u")
    >>> alpha, gm_db, pm_deg = goal.disk_margin(T)
    >>> dm, dgm, dpm = ct.disk_margins(ct.tf([2.0], [1.0, 2.0, 1.0]), np.logspace(-3, 3, 20001))
    >>> print(f"{alpha:.5f} {float(dm):.5f} {gm_db:.2f} {float(dgm):.2f} {pm_deg:.2f} {float(dpm):.2f}")
    1.28719 1.28719 13.28 13.28 65.53 65.53
    >>> round(goal.gamma(T)[0], 5)                                       # 0.66456 / 1.28719
    0.51629

    Two loops opened together at the input of a plant with a strong one-way coupling,
    ``P = [[2, 0.2], [10, 2]] / ((s + 1)(0.2 s + 1))``, under ``u = -2 y``: the identity scaling
    reads the coupling as a lack of margin; the scaling re-optimised at the design (by
    :func:`~ghame_lib.robust.tune.evaluate` here, by the tuner while tuning) certifies the
    6 dB / 40 deg disk margin, and its value equals the mu-based one of python-control (SLICOT
    AB13MD) to 4 digits:

    >>> from ghame_lib.robust import Parametrization, evaluate
    >>> P = ct.ss(ct.tf([[[2.0], [0.2]], [[10.0], [2.0]]], [[[0.2, 1.2, 1.0]] * 2] * 2))
    >>> P = ct.ss(P.A, P.B, P.C, P.D, inputs=["p1", "p2"], outputs=["y1", "y2"])
    >>> Ks = [TunableGain(f"K{i}", f"y{i}", f"u{i}", value=-2.0) for i in (1, 2)]
    >>> loop2 = LoopModel([P, ct.summing_junction(["u1", "d1"], "p1"),
    ...                    ct.summing_junction(["u2", "d2"], "p2")], Ks, ["d1", "d2"], ["u1", "u2"])
    >>> fixed = Margins("M", ["d1", "d2"], ["u1", "u2"], 6.0, 40.0)
    >>> opt = Margins("M", ["d1", "d2"], ["u1", "u2"], 6.0, 40.0, scaling="optimal")
    >>> [round(evaluate([loop2], [g], Parametrization(Ks), [-2.0, -2.0])["max_hard"], 3) for g in (fixed, opt)]
    [2.476, 0.757]
    >>> [round(float(v), 4) for v in opt.scaling]                         # D = diag(1, sqrt(0.2/10))
    [1.0, 0.1414]
    >>> L = ct.ss([], [], [], 2.0 * np.eye(2)) * ct.ss(P.A, P.B, P.C, P.D)
    >>> round(opt.alpha_required / float(ct.disk_margins(L, np.logspace(-1, 2, 301))[0]), 3)
    0.757
    """

    kind = "margins"
    offsets = {"before": 0.5, "after": -0.5}

    def __init__(self, name, input, output, gain_margin_db: float, phase_margin_deg: float,
                 measured: str = "before", role="hard", models=None, band=None, scaling=None):
        self.scaling_mode = "fixed"
        if isinstance(scaling, str):
            if scaling != "optimal":
                raise ValueError(f"goal {name!r}: scaling = {scaling!r} must be 'optimal' or positive numbers")
            self.scaling_mode, scaling = "optimal", None
        elif scaling is not None:
            scaling = np.asarray(scaling, float).reshape(-1)
            if scaling.size != len(_names(input, name)) or not np.all(scaling > 0):
                raise ValueError(f"goal {name!r}: scaling needs one positive entry per channel")
        self.scaling = scaling
        self.gain_margin_db, self.phase_margin_deg = float(gain_margin_db), float(phase_margin_deg)
        self.alpha_required = margins_alpha(gain_margin_db, phase_margin_deg)
        super().__init__(name, input, output, 1.0 / self.alpha_required, measured=measured, role=role,
                         models=models, band=band)

    def weighted(self, T):
        """``(A, B, C, D)`` of ``(1/bound) D_s (T + offset I) D_s^-1`` (``D_s = diag(scaling)``).

        Parameters
        ----------
        T : control.StateSpace or tuple
            The closed loop from the goal's input to its output.

        Returns
        -------
        tuple of numpy.ndarray
        """
        At, Bt, Ct, Dt = ss_matrices(T)
        if self.scaling is not None:
            d = self.scaling
            Bt, Ct, Dt = Bt / d[None, :], d[:, None] * Ct, d[:, None] * Dt / d[None, :]
        return super().weighted((At, Bt, Ct, Dt))

    def optimal_scaling(self, T, omega=None, start=None):
        """The static diagonal scaling that minimises ``max_w sigma_max(D (S - T)/2 D^-1)`` on a grid.

        Parameters
        ----------
        T : control.StateSpace or tuple, or a list of them
            The closed loop(s) from the goal's input to its output (a MIMO opening); with several,
            the largest value over all of them is minimised (one ``D`` for every model and sample).
        omega : array_like, optional
            Frequencies [rad/s]; default 400 points over the closed loops' pole range, with 0.
        start : array_like, optional
            Initial scaling (default the identity).

        Returns
        -------
        numpy.ndarray
            The scaling (first entry 1), to pass as ``scaling``.
        """
        from scipy.optimize import minimize
        Ts = list(T) if isinstance(T, list) else [T]
        mats = [ss_matrices(t) for t in Ts]
        n = mats[0][3].shape[0]
        if n == 1:
            return np.ones(1)
        M = np.concatenate([self._scaling_grid(m, omega) for m in mats])

        def peak(z):
            d = np.exp(np.r_[0.0, z])
            return float(np.max(sigma_max(d[None, :, None] * M / d[None, None, :])))
        z0 = np.zeros(n - 1) if start is None else np.log(np.asarray(start, float)[1:] / float(start[0]))
        z = minimize(peak, z0, method="Nelder-Mead",
                     options={"xatol": 1e-8, "fatol": 1e-12, "maxiter": 2000 * n}).x
        return np.exp(np.r_[0.0, z])

    def _scaling_grid(self, mats, omega):
        """``T(jw) + offset I`` of one closed loop on ``omega`` (default: 400 points over its poles)."""
        A, B, C, D = mats
        if omega is None:
            lam = np.abs(np.linalg.eigvals(A)) if A.size else np.ones(1)
            lam = lam[lam > 0] if np.any(lam > 0) else np.ones(1)
            omega = np.r_[0.0, np.logspace(np.log10(lam.min()) - 2, np.log10(lam.max()) + 2, 400)]
        return freqresp(A, B, C, D, np.asarray(omega, float)) + self.offset * np.eye(D.shape[0])

    def scaled_grid_peak(self, T, omega=None, scaling=None):
        """``max_w sigma_max(D (S - T)/2 D^-1)`` on the grid of :meth:`optimal_scaling` (over every
        closed loop of the list ``T``) for the scaling ``scaling`` (default the goal's own)."""
        Ts = list(T) if isinstance(T, list) else [T]
        M = np.concatenate([self._scaling_grid(ss_matrices(t), omega) for t in Ts])
        d = self.scaling if scaling is None else np.asarray(scaling, float)
        if d is None or M.shape[-1] == 1:
            return float(np.max(sigma_max(M)))
        return float(np.max(sigma_max(d[None, :, None] * M / d[None, None, :])))

    def disk_margin(self, T):
        """``(alpha, gain margin [dB], phase margin [deg])`` of a closed loop ``T`` (input -> output).

        Parameters
        ----------
        T : control.StateSpace or tuple
            The closed loop from the goal's input to its output.

        Returns
        -------
        tuple of float
            Disk size ``1/||(S - T)/2||_inf`` (0 when unstable) and the disk's
            gain and phase margins (balanced disk).
        """
        gam, _ = self.gamma(T)
        alpha = self.alpha_required / gam if np.isfinite(gam) and gam > 0 else (0.0 if gam > 0 else np.inf)
        if not alpha < 2.0:
            return float(alpha), float("inf"), 180.0
        gm = 20.0 * np.log10((2.0 + alpha) / (2.0 - alpha))
        return float(alpha), float(gm), float(np.degrees(2.0 * np.arctan(alpha / 2.0)))

    def describe(self) -> dict:
        return dict(super().describe(), gain_margin_db=self.gain_margin_db,
                    phase_margin_deg=self.phase_margin_deg, alpha_required=self.alpha_required,
                    scaling_mode=self.scaling_mode,
                    scaling=None if self.scaling is None else [float(v) for v in self.scaling])


class Sensitivity(_LoopPointGain):
    """Bound on the sensitivity ``S = (I + L)^-1`` at a loop opening (after ``TuningGoal.Sensitivity``).

    ``gamma = ||S / bound||_inf`` with ``S = T_{input -> output} + I``
    (``measured="before"``) or ``S = T_{input -> output}`` (``"after"``), see
    :class:`_LoopPointGain`.

    Parameters
    ----------
    name : str
        Goal name.
    input, output : str or list of str
        Analysis input injected at the opening, analysis output measuring the loop signal.
    bound : float or control.TransferFunction
        Largest allowed ``|S(jw)|`` (as for :class:`Gain`: SISO, stable,
        minimum-phase, biproper).
    measured : {"before", "after"}
        Where ``output`` is measured (see :class:`Margins`).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).
    band : (float, float), optional
        Frequency band [rad/s] (see :class:`Gain`).

    Examples
    --------
    ``L = 2/(s + 1)^2``: ``|S(jw)|^2 = (1 + w^2)^2 / ((3 - w^2)^2 + 4 w^2)``
    peaks at ``w = sqrt(5)`` with ``|S| = sqrt(3/2)`` (hand-derived); against a bound of 1:

    >>> import control as ct
    >>> from ghame_lib.robust import LoopModel, TunableGain
    >>> G = ct.tf([2.0], [1.0, 2.0, 1.0], inputs="u_p", outputs="y")
    >>> loop = LoopModel([G, ct.summing_junction(["u", "d"], "u_p")],
    ...                  [TunableGain("K", "y", "u", value=-1.0)], ["d"], ["u", "y"])
    >>> T = loop.closed_loop([[-1.0]], inputs="d", outputs="u")
    >>> g, w = Sensitivity("S_in", "d", "u", 1.0).gamma(T)
    >>> round(g, 6), round(w, 4)                                       # sqrt(3/2), sqrt(5)
    (1.224745, 2.2361)
    """

    kind = "sensitivity"
    offsets = {"before": 1.0, "after": 0.0}


class Rejection(Sensitivity):
    """Disturbance attenuation at a loop opening (after MATLAB ``TuningGoal.Rejection``).

    A disturbance entering at the opening is attenuated by the feedback by the
    factor ``1/|S(jw)|`` relative to the open loop; the goal asks for at least
    ``attenuation(w)``: ``gamma = ||attenuation S||_inf``, i.e. a
    :class:`Sensitivity` bound ``1/attenuation``.

    Parameters
    ----------
    name : str
        Goal name.
    input, output : str or list of str
        Analysis input where the disturbance enters, analysis output at the same opening.
    attenuation : float or control.TransferFunction
        Required attenuation factor (e.g. ``makeweight(100, (1, 1), 0.5)``:
        40 dB at low frequency); its inverse must be an admissible bound
        (stable, minimum-phase, biproper).
    measured : {"before", "after"}
        Where ``output`` is measured (see :class:`Margins`).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).
    band : (float, float), optional
        Frequency band [rad/s] the attenuation is required in (see :class:`Gain`).

    Examples
    --------
    With the loop of :class:`Sensitivity`, an attenuation of 2 at every
    frequency fails where ``|S| > 1/2``; the worst is the peak of ``S``:

    >>> import control as ct
    >>> from ghame_lib.robust import LoopModel, TunableGain
    >>> G = ct.tf([2.0], [1.0, 2.0, 1.0], inputs="u_p", outputs="y")
    >>> loop = LoopModel([G, ct.summing_junction(["u", "d"], "u_p")],
    ...                  [TunableGain("K", "y", "u", value=-1.0)], ["d"], ["u", "y"])
    >>> T = loop.closed_loop([[-1.0]], inputs="d", outputs="u")
    >>> round(Rejection("rej", "d", "u", 2.0).gamma(T)[0], 6)         # 2 sqrt(3/2)
    2.44949
    """

    kind = "rejection"

    def __init__(self, name, input, output, attenuation, measured: str = "before", role="hard",
                 models=None, band=None):
        if np.isscalar(attenuation):
            if not attenuation > 0:
                raise ValueError(f"goal {name!r}: attenuation = {attenuation} must be positive")
            bound = 1.0 / float(attenuation)
        else:
            a = ct.tf(attenuation)
            bound = ct.tf(a.den[0][0], a.num[0][0])
        super().__init__(name, input, output, bound, measured=measured, role=role, models=models, band=band)
        self.attenuation = attenuation if np.isscalar(attenuation) else None


class ComplementarySensitivity(_LoopPointGain):
    """Bound on the complementary sensitivity ``T = L (I + L)^-1`` at a loop opening.

    ``gamma = ||T / bound||_inf`` with ``T = -T_{input -> output}`` (``measured="before"``) or
    ``T = I - T_{input -> output}`` (``"after"``), see :class:`_LoopPointGain`; the sign does not
    change the gain.  The high-frequency half of a loop shape (MATLAB ``TuningGoal.MaxLoopGain``
    bounds ``T`` the same way).

    Parameters
    ----------
    name : str
        Goal name.
    input, output : str or list of str
        Analysis input injected at the opening, analysis output measuring the loop signal.
    bound : float or control.TransferFunction
        Largest allowed ``|T(jw)|`` (as for :class:`Gain`).
    measured : {"before", "after"}
        Where ``output`` is measured (see :class:`Margins`).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).
    band : (float, float), optional
        Frequency band [rad/s] (see :class:`Gain`).

    Examples
    --------
    ``L = 2/(s + 1)^2``: ``T = 2/(s^2 + 2 s + 3)`` peaks at ``w = 1`` with ``|T| = 1/sqrt(2)``
    (hand-derived):

    >>> import control as ct
    >>> from ghame_lib.robust import LoopModel, TunableGain
    >>> G = ct.tf([2.0], [1.0, 2.0, 1.0], inputs="u_p", outputs="y")
    >>> loop = LoopModel([G, ct.summing_junction(["u", "d"], "u_p")],
    ...                  [TunableGain("K", "y", "u", value=-1.0)], ["d"], ["u", "y"])
    >>> T = loop.closed_loop([[-1.0]], inputs="d", outputs="u")
    >>> g, w = ComplementarySensitivity("T_in", "d", "u", 1.0).gamma(T)
    >>> round(g, 6), round(w, 4)
    (0.707107, 1.0)
    """

    kind = "complementary_sensitivity"
    offsets = {"before": 0.0, "after": -1.0}


def _loop_gain_matrix(name, loop_gain, n):
    """The target as ``(SISO tf or None, square frequency response function or None)``."""
    if isinstance(loop_gain, bool) or not isinstance(loop_gain, (ct.TransferFunction, ct.StateSpace)):
        raise TypeError(f"goal {name!r}: loop_gain must be a python-control TransferFunction or StateSpace "
                        f"(or a crossover frequency [rad/s]), got {type(loop_gain).__name__}")
    p, m = loop_gain.noutputs, loop_gain.ninputs
    if p != m:
        raise ValueError(f"goal {name!r}: the target loop gain must be square, got {p} outputs x {m} inputs")
    if p != 1 and p != n:
        raise ValueError(f"goal {name!r}: the target loop gain is {p}x{p}; the opening has {n} channel(s)")
    if loop_gain.dt not in (0, None):
        raise ValueError(f"goal {name!r}: the target loop gain must be continuous time")
    tf = ct.tf(loop_gain)
    if p > 1:
        num = [[np.trim_zeros(np.asarray(tf.num[i][j], float), "f") for j in range(p)] for i in range(p)]
        den = [[np.trim_zeros(np.asarray(tf.den[i][j], float), "f") for j in range(p)] for i in range(p)]
        zero = all(not np.any(num[i][j]) for i in range(p) for j in range(p) if i != j)
        same = all(num[i][i].size == num[0][0].size and den[i][i].size == den[0][0].size
                   and np.allclose(num[i][i] / den[i][i][0], num[0][0] / den[0][0][0], rtol=1e-12, atol=0)
                   and np.allclose(den[i][i] / den[i][i][0], den[0][0] / den[0][0][0], rtol=1e-12, atol=0)
                   for i in range(p))
        if zero and same:                          # scalar times identity
            return ct.tf(num[0][0], den[0][0]), tf
        return None, tf
    return tf, tf


def _check_target_poles(name, tf):
    poles = np.concatenate([np.roots(np.trim_zeros(np.asarray(tf.den[i][j], float), "f"))
                            for i in range(tf.noutputs) for j in range(tf.ninputs)] + [np.zeros(0)])
    if np.any(poles.real > 1e-12 * np.maximum(np.abs(poles), 1.0)):
        raise ValueError(f"goal {name!r}: the target loop gain is unstable (poles "
                         f"{np.round(poles[poles.real > 0], 6).tolist()}); only its gain counts, so pass the "
                         "stable target with the mirrored poles (integrators are allowed)")
    axis = poles[(np.abs(poles.real) <= 1e-12 * np.maximum(np.abs(poles), 1.0)) & (np.abs(poles) > 1e-12)]
    if axis.size:
        raise ValueError(f"goal {name!r}: the target loop gain has poles on the imaginary axis "
                         f"{np.round(axis, 6).tolist()} (infinite gain at a nonzero frequency)")


class LoopShape(list):
    """A target loop shape ``L_d`` at a loop opening (after MATLAB ``TuningGoal.LoopShape(Location,
    LoopGain, CrossTol)``): the list of its two goals, a :class:`Sensitivity` ``name + ":S"`` and a
    :class:`ComplementarySensitivity` ``name + ":T"``, tuned and reported like any goals.

    As ``systune`` does, the target gain profile becomes bounds on ``S = (I + L)^-1`` and
    ``T = L (I + L)^-1`` at the opening: ``sigma_max(S) <= 1/|W_S|`` (where ``|L_d| >> 1`` this asks for
    ``sigma_min(L) >~ |W_S|``) and ``sigma_max(T) <= 1/|W_T|`` (where ``|L_d| << 1``, ``sigma_max(L)
    <~ 1/|W_T|``), with

    * ``W_S(s) ~ |L_d(s 10^crosstol)|``: the target moved ``crosstol`` decades down in frequency,
    * ``W_T(s) ~ 1/|L_d(s 10^-crosstol)|``: its inverse moved ``crosstol`` decades up,

    so the loop gain may cross 0 dB anywhere in the ``2 crosstol`` decades around the target's
    crossover.  Both are clipped smoothly to ``[0.01, 1000]`` (-40 dB, +60 dB) by
    :func:`~ghame_lib.robust.weights.clipped_weight`, exactly
    ``|W|^2 = 1000^2 (|F|^2 + 0.01^2)/(|F|^2 + 1000^2)`` for the profile ``F`` (a rational, stable,
    minimum-phase, biproper weight; the clip of ``W_S`` at low frequency is lowered until its slowest
    pole is >= ``MIN_WEIGHT_POLE``, see :func:`~ghame_lib.robust.weights.loop_shape_weights`).  For
    ``L_d = wc/s`` the weights are those of :func:`~ghame_lib.robust.weights.loop_gain_weight_S` /
    ``_T`` (:func:`loop_shape`).

    MIMO openings: a SISO target (or one that is scalar times identity) applies to every channel.
    For another square target the profiles are its singular values, as in MATLAB's reading of a MIMO
    profile: ``sigma_min(L_d(j w 10^crosstol))`` for ``W_S`` and ``1/sigma_max(L_d(j w 10^-crosstol))``
    for ``W_T`` (not rational in general: fitted, after the clip, by real poles and zeros with
    :func:`~ghame_lib.robust.weights.fit_profile_weight`; the fit's largest error is ``fit_error_db``).

    Where this differs from MATLAB (whose weight fits are not documented): MATLAB's value is the
    stacked norm ``||[W_S S; W_T T]||_inf``; here it is the larger of ``||W_S S||_inf`` and
    ``||W_T T||_inf`` (two goals, between ``1/sqrt(2)`` times the stacked norm and the stacked norm;
    the documentation says only that its weights follow the profile "between -20 dB and 60 dB" and
    level off outside; here the floor is -40 dB, see :data:`~ghame_lib.robust.weights.W_LOW`).  The
    loop scaling MATLAB applies at a MIMO opening (``LoopScaling``) is not applied.

    Parameters
    ----------
    name : str
        Base name of the two goals.
    input, output : str or list of str
        Analysis input injected at the opening, analysis output measuring the loop signal there.
    loop_gain : control.TransferFunction or control.StateSpace or float
        Target loop gain ``L_d`` (continuous time, square; SISO or ``n x n`` for ``n`` channels; poles
        in the closed left half plane, integrators allowed, no other imaginary-axis poles), or a
        crossover ``wc`` [rad/s] meaning ``L_d = wc/s``.  Its gain must cross 0 dB.
    crosstol : float
        Crossover tolerance [decades], ``> 0`` (MATLAB's ``CrossTol``, default 0.1).
    measured : {"before", "after"}
        Where ``output`` is measured (see :class:`Margins`).
    role : {"hard", "soft"}
        Constraint or objective (both goals).
    models : list of int, optional
        1-based model numbers (``None``: all).
    band : (float, float), optional
        Frequency band [rad/s] the loop shape is required in (see :class:`Gain`).

    Attributes
    ----------
    crossover : float
        The target's 0 dB crossover [rad/s] (the first one, from low frequency; the largest
        singular value's for a MIMO target).
    weights : (control.TransferFunction, control.TransferFunction)
        ``(W_S, W_T)``.
    fit_error_db : float
        Largest error of the profile fit [dB] (0 when the weights are exact).

    Examples
    --------
    The target ``L_d = 20/(s (s + 10))`` (integral action, crossover near 2 rad/s, -40 dB/decade
    roll-off above 10 rad/s) at the loop ``L = k/(s (s + 10))``: ``k = 20`` (``L = L_d``) meets it,
    ``k = 200`` crosses over too late (its ``T`` is too large); each value equals a dense sweep of
    ``|W_S S|`` and ``|W_T T|`` with ``S = 1/(1 + L)``, ``T = L/(1 + L)``:

    >>> import control as ct, numpy as np
    >>> from ghame_lib.robust import LoopModel, TunableGain
    >>> G = ct.tf([1.0], [1.0, 10.0, 0.0], inputs="u_p", outputs="y")
    >>> loop = LoopModel([G, ct.summing_junction(["u", "d"], "u_p")],
    ...                  [TunableGain("K", "y", "u", value=-1.0)], ["d"], ["u", "y"])
    >>> ls = LoopShape("LS", "d", "u", ct.tf([20.0], [1.0, 10.0, 0.0]))
    >>> [g.name for g in ls], round(ls.crossover, 4)
    (['LS:S', 'LS:T'], 1.9626)
    >>> s = 1j * np.logspace(-4, 5, 400001)
    >>> WS, WT = ls.weights
    >>> for k in (20.0, 200.0):
    ...     gam, w, which = ls.gamma(loop.closed_loop([[-k]], inputs="d", outputs="u"))
    ...     L = k / (s * (s + 10.0))
    ...     dense = max(np.max(np.abs(WS(s) / (1 + L))), np.max(np.abs(WT(s) * L / (1 + L))))
    ...     print(f"{k:5.0f} {gam:.4f} {which} {abs(gam - dense) < 1e-7 * dense}")
       20 0.8522 LS:T True
      200 12.2018 LS:T True
    """

    def __init__(self, name, input, output, loop_gain, crosstol: float = 0.1, measured: str = "before",
                 role="soft", models=None, band=None):
        from ghame_lib.robust import weights as wts
        super().__init__()
        ins, outs = _names(input, name), _names(output, name)
        if isinstance(crosstol, bool) or not np.isscalar(crosstol) or not (np.isfinite(crosstol) and crosstol > 0):
            raise ValueError(f"goal {name!r}: crosstol = {crosstol!r} must be a positive number of decades")
        self.name, self.crosstol = name, float(crosstol)
        self.fit_error_db = 0.0
        if np.isscalar(loop_gain) and not isinstance(loop_gain, (bool, str)):
            wc = float(loop_gain)
            if not (np.isfinite(wc) and wc > 0):
                raise ValueError(f"goal {name!r}: crossover = {loop_gain} must be a positive frequency [rad/s]")
            self.loop_gain, self.crossover = ct.tf([wc], [1.0, 0.0]), wc
            self.weights = (wts.loop_gain_weight_S(wc, crosstol), wts.loop_gain_weight_T(wc, crosstol))
        else:
            siso, tf = _loop_gain_matrix(name, loop_gain, len(ins))
            _check_target_poles(name, tf)
            self.loop_gain = tf
            self.crossover = self._crossover(name, tf)
            if siso is not None:
                self.weights = wts.loop_shape_weights(siso, crosstol)
            else:
                self.weights = self._fitted_weights(tf, wts)
        inv = lambda w: ct.tf(w.den[0][0], w.num[0][0])
        self.extend([
            Sensitivity(f"{name}:S", ins, outs, inv(self.weights[0]), measured=measured, role=role,
                        models=models, band=band),
            ComplementarySensitivity(f"{name}:T", ins, outs, inv(self.weights[1]), measured=measured,
                                     role=role, models=models, band=band)])

    @staticmethod
    def _sigmas(tf, w):
        H = np.moveaxis(np.atleast_3d(ct.frequency_response(tf, w).complex).reshape(tf.noutputs, tf.ninputs, -1), 2, 0)
        s = np.linalg.svd(H, compute_uv=False)
        return s[:, -1], s[:, 0]

    def _crossover(self, name, tf):
        """First 0 dB crossing of ``sigma_max(L_d)`` (from above to below, bisected on a log grid)."""
        poles = np.concatenate([np.roots(np.trim_zeros(np.asarray(tf.den[i][j], float), "f"))
                                for i in range(tf.noutputs) for j in range(tf.ninputs)] + [np.zeros(0)])
        zeros = np.concatenate([np.roots(np.trim_zeros(np.asarray(tf.num[i][j], float), "f"))
                                for i in range(tf.noutputs) for j in range(tf.ninputs)
                                if np.any(tf.num[i][j])] + [np.zeros(0)])
        mags = np.abs(np.r_[poles, zeros])
        mags = mags[mags > 0]
        lo = (mags.min() if mags.size else 1.0) * 1e-4
        hi = (mags.max() if mags.size else 1.0) * 1e4
        w = np.logspace(np.log10(lo) - 4, np.log10(hi) + 4, 4001)
        smax = self._sigmas(tf, w)[1]
        k = np.flatnonzero((smax[:-1] >= 1.0) & (smax[1:] < 1.0))
        if not (smax[0] > 1.0 and smax[-1] < 1.0) or k.size == 0:
            raise ValueError(f"goal {name!r}: the target loop gain has no gain crossover (its gain must be "
                             f"above 1 at low frequency and below 1 at high frequency: {smax[0]:.3g} at "
                             f"{w[0]:.3g} rad/s, {smax[-1]:.3g} at {w[-1]:.3g} rad/s)")
        from scipy.optimize import brentq
        a, b = w[k[0]], w[k[0] + 1]
        return float(brentq(lambda x: np.log(self._sigmas(tf, np.array([x]))[1][0]), a, b, xtol=1e-14 * b))

    def _fitted_weights(self, tf, wts):
        """Fits of the clipped singular-value profiles, started from the exact weights of each
        diagonal entry (that crosses over) of the target."""
        c = 10.0 ** self.crosstol
        w = np.logspace(np.log10(self.crossover) - 5, np.log10(self.crossover) + 5, 801)
        clip = lambda m, high=wts.W_HIGH: high * np.sqrt((m ** 2 + wts.W_LOW ** 2) / (m ** 2 + high ** 2))
        s_min = self._sigmas(tf, w * c)[0]
        s_max = self._sigmas(tf, w / c)[1]
        starts = []
        for i in range(tf.noutputs):
            try:
                starts.append(wts.loop_shape_weights(ct.tf(tf.num[i][i], tf.den[i][i]), self.crosstol))
            except ValueError:
                continue
        if not starts:
            starts = [wts.loop_shape_weights(ct.tf([self.crossover], [1.0, 0.0]), self.crosstol)]
        high = wts.W_HIGH
        for _ in range(30):            # W_S's low-frequency clip lowered as in loop_shape_weights
            ws, es = wts.fit_profile_weight(w, clip(s_min, high), [s_[0] for s_ in starts])
            slow = float(np.min(np.abs(np.roots(ws.den[0][0]))))
            if not slow < wts.MIN_WEIGHT_POLE * (1 - 1e-6) or high <= 1.0:
                break
            high = max(high * slow / wts.MIN_WEIGHT_POLE, 1.0)
        wt, et = wts.fit_profile_weight(w, clip(1.0 / s_max), [s_[1] for s_ in starts])
        self.fit_error_db = max(es, et)
        return ws, wt

    @property
    def goals(self):
        """The two goals ``[Sensitivity, ComplementarySensitivity]``."""
        return list(self)

    def gamma(self, T, tol: float = 1e-10):
        """``(gamma, peak frequency [rad/s], binding goal name)`` of a closed loop ``T`` from the goals'
        input to their output: the larger of the two goals' values."""
        vals = [(g.gamma(T, tol=tol), g.name) for g in self]
        (gam, w), which = max(vals, key=lambda v: v[0][0])
        return float(gam), float(w), which

    def describe(self) -> dict:
        return {"name": self.name, "kind": "loop_shape", "crosstol": self.crosstol,
                "crossover": self.crossover, "goals": [g.describe() for g in self]}


def loop_shape(name, input, output, crossover: float, crosstol: float = 0.1, measured: str = "before",
               role="soft", models=None):
    """The loop shape ``wc/s`` at a loop opening as two goals (after MATLAB ``TuningGoal.LoopShape``).

    An integral target loop shape ``L_d = wc/s`` with crossover ``wc`` asks for a loop gain above
    the target below crossover and below it above crossover; as ``systune`` does, it becomes gain
    bounds on the sensitivity and the complementary sensitivity at the opening:
    ``|S| <= 1/|W_S|`` and ``|T| <= 1/|W_T|`` with ``W_S ~ wc'/s`` and ``W_T ~ s/wc''`` (crossover
    tolerance ``wc' = wc 10^-crosstol``, ``wc'' = wc 10^crosstol``), clipped at -40 dB and +60 dB
    (:func:`~ghame_lib.robust.weights.loop_gain_weight_S`, :func:`~ghame_lib.robust.weights.loop_gain_weight_T`).
    The goal is met when both are (their largest gamma <= 1); MATLAB's own weight fits are not
    documented, so the value can differ slightly from ``systune``'s (see
    :mod:`ghame_lib.benchmarks.matlab_examples`).  The goals of :class:`LoopShape` with the target
    ``crossover`` (any target ``L_d`` there).

    Parameters
    ----------
    name : str
        Base name: the goals are ``name + ":S"`` and ``name + ":T"``.
    input, output : str or list of str
        Analysis input injected at the opening, analysis output measuring the loop signal.
    crossover : float
        Target crossover ``wc`` [rad/s].
    crosstol : float
        Crossover tolerance [decades], ``> 0`` (MATLAB's ``CrossTol``, default 0.1).
    measured : {"before", "after"}
        Where ``output`` is measured (see :class:`Margins`).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).

    Returns
    -------
    list of Goal
        ``[Sensitivity, ComplementarySensitivity]``.

    Examples
    --------
    An integrator loop ``L = wc/s`` meets its own loop shape (both gammas below 1), a loop ten
    times too fast does not (its ``S`` is fine, its ``T`` too large above crossover):

    >>> import control as ct
    >>> from ghame_lib.robust import LoopModel, TunableGain
    >>> G = ct.tf([1.0], [1.0, 0.0], inputs="u_p", outputs="y")
    >>> loop = LoopModel([G, ct.summing_junction(["u", "d"], "u_p")],
    ...                  [TunableGain("K", "y", "u", value=-1.0)], ["d"], ["u", "y"])
    >>> gS, gT = loop_shape("LS", "d", "u", crossover=2.0)
    >>> [round(g.gamma(loop.closed_loop([[-2.0]], inputs="d", outputs="u"))[0], 3) for g in (gS, gT)]
    [0.794, 0.794]
    >>> [bool(g.gamma(loop.closed_loop([[-20.0]], inputs="d", outputs="u"))[0] > 1) for g in (gS, gT)]
    [False, True]
    """
    if isinstance(crossover, bool) or not np.isscalar(crossover) or not (np.isfinite(crossover) and crossover > 0):
        raise ValueError(f"goal {name!r}: crossover = {crossover} must be a positive frequency [rad/s]")
    return list(LoopShape(name, input, output, float(crossover), crosstol=crosstol, measured=measured,
                          role=role, models=models))


# ----------------------------------------------------------------------------------------------
# goals on the closed-loop poles and on the H2 norm
# ----------------------------------------------------------------------------------------------

class Poles(Goal):
    """Region for every closed-loop pole (after MATLAB ``TuningGoal.Poles``).

    Each pole ``p`` of the closed loop (all states of the interconnection and
    of the blocks) must satisfy ``Re p <= -min_decay``, damping
    ``zeta = -Re p / |p| >= min_damping`` and ``|p| <= max_frequency``.  The
    normalised value (ours; it is ``<= 1`` exactly when every pole is in the
    region) is the largest over the poles of the ratios

        min_decay / (-Re p),      min_damping |p| / (-Re p),      |p| / max_frequency,

    each present only when its bound is set; an unstable pole gives ``inf``.
    The binding frequency reported is ``|p|`` of the binding pole.

    Parameters
    ----------
    name : str
        Goal name.
    min_decay : float
        Smallest decay rate ``-Re p`` [1/s] (0: none).
    min_damping : float
        Smallest damping ratio, in ``[0, 1)`` (0: none).
    max_frequency : float
        Largest natural frequency ``|p|`` [rad/s] (``inf``: none).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).

    Examples
    --------
    The closed loop ``s^2 + 2 s + 5`` (poles ``-1 +- 2j``: ``zeta = 1/sqrt(5)``, ``|p| = sqrt(5)``):

    >>> import control as ct
    >>> T = ct.tf([5.0], [1.0, 2.0, 5.0])
    >>> g = Poles("poles", min_decay=0.5, min_damping=0.5, max_frequency=4.0)
    >>> value, w = g.gamma(T)
    >>> round(value, 6), round(w, 6)               # 0.5 sqrt(5) / 1, at |p| = sqrt(5)
    (1.118034, 2.236068)
    """

    kind = "poles"

    def __init__(self, name, min_decay: float = 0.0, min_damping: float = 0.0,
                 max_frequency: float = np.inf, role="hard", models=None):
        self.name = name
        self.inputs, self.outputs = [], []
        self.role = _check_role(role)
        self.models = None if models is None else [int(m) for m in models]
        self.min_decay, self.min_damping = float(min_decay), float(min_damping)
        self.max_frequency = float(max_frequency)
        if not self.min_decay >= 0 or not 0 <= self.min_damping < 1 or not self.max_frequency > 0:
            raise ValueError(f"goal {name!r}: need min_decay >= 0, 0 <= min_damping < 1, max_frequency > 0")
        if self.min_decay == 0 and self.min_damping == 0 and np.isinf(self.max_frequency):
            raise ValueError(f"goal {name!r}: set at least one of min_decay, min_damping, max_frequency")

    def pieces(self, lam):
        """Ratios of the poles to the region's bounds, one per pole and bound set (see the class).

        Parameters
        ----------
        lam : array_like of complex, shape (..., n)
            Closed-loop poles [1/s].

        Returns
        -------
        numpy.ndarray, shape (..., m)
            ``m = n`` times the number of bounds set; ``inf`` for a pole with ``Re p >= 0``.
        """
        lam = np.asarray(lam, complex)
        s, mag = -lam.real, np.abs(lam)
        out = []
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.min_decay > 0:
                out.append(np.where(s > 0, self.min_decay / np.where(s > 0, s, 1.0), np.inf))
            if self.min_damping > 0:
                out.append(np.where(s > 0, self.min_damping * mag / np.where(s > 0, s, 1.0), np.inf))
        if np.isfinite(self.max_frequency):
            out.append(np.where(s > 0, mag / self.max_frequency, np.inf))
        return np.concatenate(out, axis=-1)

    def piece_gradients(self, lam, dlam):
        """Gradients of :meth:`pieces` from the derivatives of the poles.

        Parameters
        ----------
        lam : array_like of complex, shape (..., n)
            Closed-loop poles.
        dlam : array_like of complex, shape (..., n, nd)
            Their derivatives along ``nd`` directions.

        Returns
        -------
        numpy.ndarray, shape (..., m, nd)
            Zero where a piece is not finite.
        """
        lam = np.asarray(lam, complex)[..., None]
        s, mag = -lam.real, np.abs(lam)
        ds = -dlam.real
        with np.errstate(divide="ignore", invalid="ignore"):
            dmag = np.real(np.conj(lam) * dlam) / np.where(mag > 0, mag, 1.0)
            out = []
            if self.min_decay > 0:
                out.append(-self.min_decay * ds / s**2)
            if self.min_damping > 0:
                out.append(self.min_damping * (dmag * s - mag * ds) / s**2)
            if np.isfinite(self.max_frequency):
                out.append(dmag / self.max_frequency)
        g = np.concatenate(out, axis=-2)
        return np.where(np.isfinite(g), g, 0.0)

    def gamma(self, T, tol=None):
        """``(value, |p| of the binding pole)`` of a closed loop.

        Parameters
        ----------
        T : control.StateSpace or tuple
            The closed loop (any inputs and outputs: only its poles matter).
        tol : None
            Unused (the signature of :meth:`Gain.gamma`).

        Returns
        -------
        tuple of float
        """
        A = ss_matrices(T)[0]
        lam = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
        if lam.size == 0:
            return 0.0, float("nan")
        v = self.pieces(lam)
        k = int(np.argmax(v))
        return float(v[k]), float(np.abs(lam[k % lam.size]))

    def describe(self) -> dict:
        return dict(super().describe(), min_decay=self.min_decay, min_damping=self.min_damping,
                    max_frequency=self.max_frequency)


def h2_norm2(A, B, C, D):
    """Squared H2 norm ``||T||_2^2 = trace(C P C')``, ``A P + P A' + B B' = 0``.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices of a continuous-time system.

    Returns
    -------
    float
        ``inf`` if the system is unstable or has a feedthrough ``D != 0``.

    Examples
    --------
    >>> h2_norm2([[-2.0]], [[1.0]], [[1.0]], [[0.0]])          # 1/(s + 2): 1/(2 * 2)
    0.25
    """
    A, B, C, D = (np.asarray(m, float) for m in (A, B, C, D))
    if np.any(D != 0):
        return float("inf")
    if A.size == 0:
        return 0.0
    if np.max(np.linalg.eigvals(A).real) >= 0:
        return float("inf")
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    return float(max(np.trace(C @ P @ C.T), 0.0))


class Variance(Goal):
    """Bound on the H2 norm from white noise at ``input`` to ``output`` (after ``TuningGoal.Variance``).

    For unit-intensity white noise at the inputs, ``||T||_2`` is the root
    mean square value of the outputs in steady state (their summed variance is
    ``||T||_2^2``); the goal is ``gamma = ||T||_2 / max_amplification``.  The
    closed loop must be strictly proper (a feedthrough gives an infinite
    variance) and stable.

    Parameters
    ----------
    name : str
        Goal name.
    input, output : str or list of str
        Analysis points.
    max_amplification : float
        Largest allowed H2 norm (output RMS per unit noise intensity).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).

    Examples
    --------
    ``1/(s + a)`` has ``||T||_2^2 = 1/(2 a)`` (hand-derived: ``int_0^inf e^{-2 a t} dt``):

    >>> import control as ct
    >>> g = Variance("noise", "n", "y", max_amplification=0.5)
    >>> round(g.gamma(ct.tf([1.0], [1.0, 2.0]))[0], 12)           # (1/2) / 0.5
    1.0
    """

    kind = "variance"

    def __init__(self, name, input, output, max_amplification: float, role="hard", models=None):
        self.name = name
        self.inputs, self.outputs = _names(input, name), _names(output, name)
        self.role = _check_role(role)
        self.models = None if models is None else [int(m) for m in models]
        if not max_amplification > 0:
            raise ValueError(f"goal {name!r}: max_amplification = {max_amplification} must be positive")
        self.max_amplification = float(max_amplification)

    def values(self, A, B, C, D):
        """Normalised values ``||T||_2 / max_amplification`` of a stack of closed-loop channels.

        Parameters
        ----------
        A, B, C, D : numpy.ndarray
            Stacked state-space matrices, leading axis ``ns``.

        Returns
        -------
        numpy.ndarray, shape (ns,)
        """
        return np.array([np.sqrt(h2_norm2(a, b, c, d)) for a, b, c, d in zip(A, B, C, D)]) / self.max_amplification

    def gamma(self, T, tol=None):
        """``(||T||_2 / max_amplification, nan)`` of a closed loop.

        Parameters
        ----------
        T : control.StateSpace or tuple
            The closed loop from the goal's inputs to its outputs.
        tol : None
            Unused (the signature of :meth:`Gain.gamma`).

        Returns
        -------
        tuple of float
        """
        return float(np.sqrt(h2_norm2(*ss_matrices(T))) / self.max_amplification), float("nan")

    def describe(self) -> dict:
        return dict(super().describe(), max_amplification=self.max_amplification)


# ----------------------------------------------------------------------------------------------
# frequency-weighted gain and loop shaping
# ----------------------------------------------------------------------------------------------

def _siso_poly(name, w, label):
    if np.isscalar(w):
        return np.array([float(w)]), np.array([1.0])
    w = ct.tf(w)
    if w.ninputs != 1 or w.noutputs != 1:
        raise ValueError(f"goal {name!r}: the weight {label} must be SISO (it applies to every channel)")
    return (np.trim_zeros(np.asarray(w.num[0][0], float), "f"),
            np.trim_zeros(np.asarray(w.den[0][0], float), "f"))


class WeightedGain(Gain):
    """Frequency-weighted gain ``||W_L(s) T(s) W_R(s)||_inf <= 1`` (after ``TuningGoal.WeightedGain``).

    The weights are SISO transfer functions applied to every channel (``W_L I``
    and ``W_R I``); their product ``W = W_L W_R`` must be stable and proper
    (it may be strictly proper: a roll-off weight).  Since scalar weights
    commute with ``T``, ``gamma = ||W T||_inf`` -- the :class:`Gain` goal with
    the bound ``1/W``, whose only difference is that ``W`` need not be
    biproper nor minimum phase.

    Parameters
    ----------
    name : str
        Goal name.
    input, output : str or list of str
        Analysis points.
    left, right : float or control.TransferFunction
        The weights ``W_L`` (on the outputs) and ``W_R`` (on the inputs).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).
    band : (float, float), optional
        Frequency band [rad/s] (see :class:`Gain`).

    Examples
    --------
    ``T = 1/(s + 1)`` weighted by ``W_L = 10/(s + 10)`` and ``W_R = 2``: ``|W T|`` is largest at
    ``w = 0``, where it is 2 (hand-derived):

    >>> import control as ct
    >>> g = WeightedGain("wg", "d", "y", left=ct.tf([10.0], [1.0, 10.0]), right=2.0)
    >>> round(g.gamma(ct.tf([1.0], [1.0, 1.0]))[0], 9)
    2.0
    """

    kind = "weighted_gain"

    def __init__(self, name, input, output, left=1.0, right=1.0, role="hard", models=None, band=None):
        self.name = name
        self.inputs, self.outputs = _names(input, name), _names(output, name)
        self.role = _check_role(role)
        self.models = None if models is None else [int(m) for m in models]
        self.band = _check_band(name, band)
        nl, dl = _siso_poly(name, left, "left")
        nr, dr = _siso_poly(name, right, "right")
        num, den = np.polymul(nl, nr), np.polymul(dl, dr)           # W = num/den
        if not np.any(num):
            raise ValueError(f"goal {name!r}: the weights must not be zero")
        num = np.trim_zeros(num, "f")
        if len(num) > len(den):
            raise ValueError(f"goal {name!r}: the weight product W_L W_R must be proper")
        r = np.roots(den)
        if r.size and np.max(r.real) >= 0:
            raise ValueError(f"goal {name!r}: the weights must be stable")
        self.bound = None
        self._num, self._den = den, num                               # bound = 1/W
        self.weight = ss_matrices(ct.tf(num, den))

    def bound_inf(self) -> float:
        """``|1/W(j w)|`` as ``w -> inf`` (``inf`` for a strictly proper weight)."""
        if len(self._num) > len(self._den):
            return float("inf")
        return float(abs(self._num[0] / self._den[0]))



def overshoot_peak_gain(max_overshoot: float) -> float:
    """Peak gain ``||T||_inf`` of the second-order system whose step overshoots by ``max_overshoot``.

    ``zeta = -ln(OS) / sqrt(pi^2 + ln(OS)^2)`` and ``M_r = 1/(2 zeta sqrt(1 - zeta^2))`` for
    ``zeta < 1/sqrt(2)``, ``M_r = 1`` above (no resonance).

    Parameters
    ----------
    max_overshoot : float
        Relative overshoot (0.1 for 10 %), in ``(0, 1)``.

    Returns
    -------
    float
        The peak gain, ``>= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> round(overshoot_peak_gain(np.exp(-np.pi / np.sqrt(3.0))), 6)     # zeta = 0.5: M_r = 1/sqrt(0.75)
    1.154701
    """
    os_ = float(max_overshoot)
    if not 0 < os_ < 1:
        raise ValueError(f"max_overshoot = {max_overshoot} must be in (0, 1)")
    ln = np.log(os_)
    zeta = -ln / np.sqrt(np.pi**2 + ln**2)
    return float(1.0 / (2.0 * zeta * np.sqrt(1.0 - zeta**2))) if zeta < np.sqrt(0.5) else 1.0


class Overshoot(Gain):
    """Step overshoot, through its H-infinity proxy (after MATLAB ``TuningGoal.Overshoot``).

    The goal bounds the peak gain of the closed loop from ``input`` to
    ``output`` by that of the second-order system with the allowed overshoot
    (:func:`overshoot_peak_gain`): ``gamma = ||T||_inf / M_r(max_overshoot)``.
    This is a frequency-domain proxy: for a second-order closed loop with unit
    DC gain the overshoot is at most ``max_overshoot`` exactly when ``gamma <= 1``;
    for other loops it is an indication, not a bound (check the step with
    :meth:`step_overshoot`).  A peak gain of 1 (``max_overshoot`` below 4.3 %)
    also forbids any amplification at any frequency.

    Parameters
    ----------
    name : str
        Goal name.
    input, output : str
        Analysis points (SISO).
    max_overshoot : float
        Allowed relative overshoot (0.1 for 10 %).
    role : {"hard", "soft"}
        Constraint or objective.
    models : list of int, optional
        1-based model numbers (``None``: all).

    Examples
    --------
    A second-order loop with ``zeta = 0.5`` overshoots by 16.3 %; the goal at 16.3 % is just met, and
    python-control's ``step_info`` measures the same overshoot:

    >>> import control as ct
    >>> T = ct.tf([4.0], [1.0, 2.0, 4.0])                        # omega 2, zeta 0.5
    >>> g = Overshoot("os", "r", "y", 0.1630)
    >>> round(g.gamma(T)[0], 3), round(g.step_overshoot(T), 3), round(ct.step_info(T)["Overshoot"] / 100, 3)
    (1.0, 0.163, 0.163)
    """

    kind = "overshoot"

    def __init__(self, name, input, output, max_overshoot: float, role="hard", models=None):
        if len(_names(input, name)) != 1 or len(_names(output, name)) != 1:
            raise ValueError(f"goal {name!r}: Overshoot is SISO")
        self.max_overshoot = float(max_overshoot)
        super().__init__(name, input, output, overshoot_peak_gain(max_overshoot), role=role, models=models)

    def step_overshoot(self, T, t_final: float | None = None, n: int = 20001) -> float:
        """Relative overshoot of the unit-step response of ``T`` over its final value (simulated).

        Parameters
        ----------
        T : control.StateSpace or TransferFunction
            A stable SISO closed loop.
        t_final : float, optional
            Simulation length [s]; default 20 time constants of the slowest pole.
        n : int
            Number of time samples.

        Returns
        -------
        float
            ``max(y)/y_final - 1`` (0 if the response never exceeds its final value).
        """
        A = ss_matrices(T)[0]
        lam = np.linalg.eigvals(A) if A.size else np.array([-1.0])
        if np.max(lam.real) >= 0:
            return float("inf")
        t_final = 20.0 / float(np.min(-lam.real)) if t_final is None else float(t_final)
        t = np.linspace(0.0, t_final, n)
        y = np.squeeze(ct.step_response(ct.ss(T), t).outputs)
        yf = float(ct.ss(T).dcgain())
        return float(max(np.max(y) / yf - 1.0, 0.0))

    def describe(self) -> dict:
        return dict(super().describe(), max_overshoot=self.max_overshoot)
