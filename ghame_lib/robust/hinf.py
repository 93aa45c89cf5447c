"""Exact H-infinity / L-infinity norms and fast frequency responses.

``linf_norm`` is the level-set (Hamiltonian) bisection of Boyd, Balakrishnan
and Bruinsma-Steinbuch: at a level ``gamma`` above the largest singular value
of ``D`` the Hamiltonian

    H(gamma) = [[A + B R^-1 D' C,            B R^-1 B'          ],
                [-C' (I + D R^-1 D') C,    -(A + B R^-1 D' C)'  ]],   R = gamma^2 I - D' D

has an eigenvalue ``j w`` exactly when ``gamma`` is a singular value of
``G(j w)`` (Zhou, Doyle & Glover, *Robust and Optimal Control*, Lemma 4.7).

Numerics (what makes it robust on stiff and badly scaled systems):

* The states are first balanced (diagonal scaling by powers of two, exact in
  floating point, as SLICOT TB01ID does for ``[[A, B], [C, 0]]``).
* Eigenvalues of ``H(gamma)``: ``eig`` of the explicit matrix is tried first
  (cheap), and its answer is used only if it passes an a-posteriori check of
  the Hamiltonian structure (below).  Otherwise -- typically a loop with a fast
  pole, e.g. one at -1.9e6 rad/s next to a slow mode at 2.4 rad/s under a large
  output feedback, where ``C'C`` and ``B R^-1 B'`` swamp the slow eigenvalues
  and ``eig(H)`` put the crossings 1e-2 off the axis and 6e-3 off in
  frequency (0.36 % low norm) -- they are recomputed by QZ as the
  finite eigenvalues of the extended pencil (Bruinsma & Steinbuch 1990; SLICOT
  AB13DD), which forms neither product nor ``R^-1``,

      [[A, 0, B, 0], [0, -A', 0, -C'], [0, B', -I, D'], [C, 0, D, -I]]  -  s diag(I, I, 0, 0)

  for the system scaled to level one, ``(A, B / sqrt(gamma), C / sqrt(gamma),
  D / gamma)``; for more than ``_EXPLICIT_MAX_N`` states QZ is used directly.
* On-axis test: the spectrum of a Hamiltonian matrix is symmetric about the
  imaginary axis, so an off-axis eigenvalue has a partner at its mirror image
  ``-conj(lambda)`` while a (perturbed) on-axis one has none.  A computed
  eigenvalue is taken as on the axis when it is its own nearest mirror image,
  or when its real part is below ten times the largest symmetry defect of the
  computed spectrum (where on and off cannot be told apart, it is kept as a
  candidate).  This adapts to the actual accuracy of each eigenvalue instead
  of a threshold scaled by the fastest pole, which accepted and rejected
  wrongly on stiff loops.  The same symmetry defects decide whether the
  explicit ``eig`` can be trusted.
* Every candidate frequency is *verified*: the gain is evaluated there, and
  only evaluated gains are ever returned, so ``gamma`` is attained at
  ``omega_peak`` (a lower bound of the norm, up to the rounding of one
  frequency response).
* Starting lower bound: a pole-adapted sweep (zero, each pole's magnitude and
  imaginary part, the half-power points of lightly damped poles and, above
  ``_SMALL_N`` states, a log grid over the pole range evaluated in modal
  coordinates and refined locally), so the iteration usually starts at the
  peak and needs one eigenvalue problem to confirm it.
* Where the iteration stalls (candidate crossings that do not bracket a
  higher gain) or ends on an uncertain "no crossing", the gain is maximised
  locally around the peak by zooming grids before it stops.
"""

from __future__ import annotations

import control as ct
import numpy as np
from scipy.linalg import lapack as _lapack

_EPS = np.finfo(float).eps
_CINF = complex(np.inf, 0.0)
_SMALL_N = 10          # up to this many states the starting sweep is evaluated exactly
_EXPLICIT_MAX_N = 30   # up to this many states try eig of the explicit Hamiltonian before QZ


def ss_matrices(sys):
    """``(A, B, C, D)`` as float arrays from a StateSpace/TransferFunction or a 4-tuple.

    Parameters
    ----------
    sys : StateSpace, TransferFunction or (A, B, C, D)
        The system; a tuple with an empty ``A`` gives a static gain ``D`` with
        ``A``, ``B``, ``C`` of shapes ``(0, 0)``, ``(0, nu)``, ``(ny, 0)``.

    Returns
    -------
    (A, B, C, D) : tuple of numpy.ndarray
        2-D float arrays of shapes ``(n, n)``, ``(n, nu)``, ``(ny, n)``, ``(ny, nu)``.
    """
    if isinstance(sys, tuple):
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in sys)
        if A.size == 0:
            A = np.zeros((0, 0))
            B = np.zeros((0, D.shape[1]))
            C = np.zeros((D.shape[0], 0))
        return A, B, C, D
    check_system(sys)
    s = ct.ss(sys)
    return (np.asarray(s.A, float).reshape(s.nstates, s.nstates),
            np.asarray(s.B, float).reshape(s.nstates, s.ninputs),
            np.asarray(s.C, float).reshape(s.noutputs, s.nstates),
            np.asarray(s.D, float).reshape(s.noutputs, s.ninputs))


def check_system(sys, what: str = "the system") -> None:
    """Refuse what the toolkit's continuous-time analyses cannot treat, naming it ``what``.

    ``sys`` must be a ``control.StateSpace`` or ``TransferFunction``, continuous-time, with finite
    coefficients.  The coefficients are checked before any conversion (slycot's ``td04ad``, which
    converts a transfer function to a state space, does not return on a NaN coefficient).

    Parameters
    ----------
    sys : object
        The system to check.
    what : str
        How the messages name it (e.g. ``"goal 'T': the bound"``).

    Raises
    ------
    TypeError
        For anything but a python-control system.
    ValueError
        For a discrete-time system or non-finite (inf, NaN) coefficients.
    """
    if isinstance(sys, ct.StateSpace):
        coefs = (sys.A, sys.B, sys.C, sys.D)
    elif isinstance(sys, ct.TransferFunction):
        coefs = [c for part in (sys.num, sys.den) for row in part for c in row]
    else:
        raise TypeError(f"{what} must be a control.StateSpace or TransferFunction, got a {type(sys).__name__}")
    if ct.isdtime(sys, strict=True):
        raise ValueError(f"{what} is discrete-time (dt = {sys.dt}); the toolkit works in continuous time "
                         f"(convert it, e.g. with d2c)")
    if not all(np.all(np.isfinite(np.asarray(c, float))) for c in coefs):
        raise ValueError(f"{what} has non-finite coefficients (inf or NaN)")


def freqresp(A, B, C, D, omega) -> np.ndarray:
    """Frequency response ``C (j w I - A)^-1 B + D`` at many frequencies at once.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices, shapes ``(..., n, n)``, ``(..., n, nu)``, ``(..., ny, n)``,
        ``(..., ny, nu)``; leading batch axes (stacked models) are broadcast.
    omega : float or array_like
        Frequencies in rad/s (flattened); ``inf`` gives ``D``.

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(..., len(omega), ny, nu)``.

    A frequency at which ``j w I - A`` is exactly singular (``j w`` is a pole on
    the imaginary axis) gives an infinite gain: every entry of that response
    is ``complex(inf, 0)``; the other frequencies are unaffected.  (A response
    that is finite only because the pole is uncontrollable or unobservable is
    reported as infinite too.)
    """
    A, B, C, D = (np.asarray(m) for m in (A, B, C, D))
    w = np.asarray(omega, dtype=float).reshape(-1)
    if not np.all(np.isfinite(w)):
        # w = inf gives D (a proper system); the finite frequencies are evaluated as usual
        fin = np.isfinite(w)
        out = np.empty(D.shape[:-2] + (w.size,) + D.shape[-2:], dtype=complex)
        out[..., ~fin, :, :] = D[..., None, :, :]
        out[..., fin, :, :] = freqresp(A, B, C, D, w[fin])
        return out
    n = A.shape[-1]
    if n == 0:
        return np.broadcast_to(D[..., None, :, :], D.shape[:-2] + (w.size,) + D.shape[-2:]).astype(complex)
    M = 1j * w[:, None, None] * np.eye(n) - A[..., None, :, :]
    Bb = np.broadcast_to(B[..., None, :, :], M.shape[:-1] + B.shape[-1:])
    try:
        X = np.linalg.solve(M, Bb)
    except np.linalg.LinAlgError:
        X, bad = _solve_each(M, Bb)
        G = C[..., None, :, :] @ X + D[..., None, :, :]
        G[np.broadcast_to(bad[..., None, None], G.shape)] = _CINF
        return G
    return C[..., None, :, :] @ X + D[..., None, :, :]


def _solve_each(M, B):
    """Solve a stack whose batched solve failed; the exactly singular matrices give zeros and ``bad``.

    The singular ones are found from ``slogdet`` (sign 0: a zero pivot in the
    same LU factorisation), the others are solved in one batched call.
    """
    shape = M.shape[:-2]
    Mf = M.reshape((-1,) + M.shape[-2:])
    Bf = np.broadcast_to(B, shape + B.shape[-2:]).reshape((-1,) + B.shape[-2:])
    X = np.zeros(Bf.shape, dtype=np.result_type(Mf, Bf, complex))
    bad = np.linalg.slogdet(Mf)[0] == 0
    good = ~bad
    try:
        X[good] = np.linalg.solve(Mf[good], Bf[good])
    except np.linalg.LinAlgError:           # not expected: fall back to one matrix at a time
        for i in np.flatnonzero(good):
            try:
                X[i] = np.linalg.solve(Mf[i], Bf[i])
            except np.linalg.LinAlgError:
                bad[i] = True
    return X.reshape(shape + B.shape[-2:]), bad.reshape(shape)


def sigma_max(G) -> np.ndarray:
    """Largest singular value of each matrix of a stack ``(..., ny, nu)``.

    A matrix with an infinite entry (see :func:`freqresp` at a pole on the
    imaginary axis) gives ``inf``; one with a NaN entry gives ``nan``.

    Parameters
    ----------
    G : array_like
        Stack of matrices, shape ``(..., ny, nu)`` (e.g. a frequency response).

    Returns
    -------
    numpy.ndarray
        ``sigma_max`` of each matrix, shape ``(...)`` (absolute, not dB).
    """
    G = np.asarray(G)
    if G.shape[-1] == 1 or G.shape[-2] == 1:
        return np.sqrt(np.sum(np.abs(G) ** 2, axis=(-2, -1)))
    if G.size and not np.isfinite(G).all():
        inf = np.isinf(G).any(axis=(-2, -1))
        nan = np.isnan(G).any(axis=(-2, -1))
        ok = ~(inf | nan)
        s = np.linalg.svd(np.where(ok[..., None, None], G, 0), compute_uv=False)[..., 0]
        s = np.where(nan, np.nan, np.where(inf, np.inf, s))
        return s
    return np.linalg.svd(G, compute_uv=False)[..., 0]


def _sigma_at(A, B, C, D, w):
    return sigma_max(freqresp(A, B, C, D, np.atleast_1d(w)))


# --------------------------------------------------------------------------- helpers of linf_norm

def _balance_states(A, B, C):
    """Diagonal state scaling (powers of two) balancing ``[[A, B], [C, 0]]`` (as SLICOT TB01ID).

    The inputs and outputs are merged into one extra row/column that is not
    scaled; returns ``t`` with ``A -> A t / t'``, ``B -> B / t``, ``C -> C t``.
    """
    n = A.shape[0]
    Z = np.empty((n + 1, n + 1))
    Z[:n, :n] = A
    Z[:n, n] = np.sqrt((B * B).sum(axis=1))
    Z[n, :n] = np.sqrt((C * C).sum(axis=0))
    Z[n, n] = 0.0
    _, _, _, t, info = _lapack.dgebal(Z, scale=1, permute=0, overwrite_a=1)
    t = t[:n] / t[n]
    if info != 0 or not np.all(np.isfinite(t)) or np.any(t <= 0):
        return None
    return t


class _Hamiltonian:
    """Imaginary-axis eigenvalues of ``H(g)`` for a fixed system at varying levels ``g``.

    Fast path: ``eig`` of the explicit Hamiltonian, used when :func:`_classify`
    trusts its on/off-axis decisions (clear margins against the symmetry
    defect of the computed spectrum, crossing frequencies symmetric to
    ``sym_tol`` of their frequency scale).  Otherwise, for more than
    ``_EXPLICIT_MAX_N`` states, or when ``g`` is within ``1e-6`` of ``||D||``
    (``g^2 I - D'D`` nearly singular), the eigenvalues come from QZ on the
    extended pencil (:class:`_Pencil`).
    """

    def __init__(self, A, B, C, D, poles=None, sym_tol=1e-8):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.n = A.shape[0]
        self.poles = poles
        self.sym_tol = sym_tol
        self.hasD = bool(np.any(D))
        self.sd = float(_smax(D[None].astype(complex))[0]) if self.hasD else 0.0
        if not self.hasD:
            n = self.n
            H = np.empty((2 * n, 2 * n))
            H[:n, :n] = A
            H[n:, n:] = -A.T
            H[n:, :n] = -(C.T @ C)
            self.H0, self.BB = H, B @ B.T
        self._pencil = None
        self.used_pencil = 0

    def explicit(self, g):
        n = self.n
        if not self.hasD:
            H = self.H0.copy()
            H[:n, n:] = self.BB / (g * g)
            return np.linalg.eigvals(H)
        A, B, C, D = self.A, self.B, self.C, self.D
        Rinv = np.linalg.inv(g * g * np.eye(D.shape[1]) - D.T @ D)
        BR = B @ Rinv
        Ah = A + BR @ (D.T @ C)
        H = np.empty((2 * n, 2 * n))
        H[:n, :n] = Ah
        H[:n, n:] = BR @ B.T
        H[n:, :n] = -C.T @ (C + D @ (Rinv @ (D.T @ C)))
        H[n:, n:] = -Ah.T
        return np.linalg.eigvals(H)

    def pencil(self, g):
        if self._pencil is None:
            self._pencil = _Pencil(self.A, self.B, self.C, self.D)
        self.used_pencil += 1
        return self._pencil.eigs(g)

    def axis_frequencies(self, g, rtol_axis):
        """``(w, trusted)``: sorted crossing frequencies at level ``g`` and whether the
        on/off-axis decisions are clear-cut (see :func:`_classify`)."""
        if self.n <= _EXPLICIT_MAX_N and g > self.sd * (1.0 + 1e-6):
            ev = self.explicit(g)
            if np.isfinite(ev).all():
                w, trusted = _classify(ev, rtol_axis, self.sym_tol, self.poles)
                if trusted:
                    return w, True
        ev = self.pencil(g)
        if not np.isfinite(ev).all():
            ev = ev[np.isfinite(ev)]
        return _classify(ev, rtol_axis, self.sym_tol, self.poles)


class _Pencil:
    """Extended Hamiltonian pencil of ``(A, B, C, D)``; :meth:`eigs` gives the 2n eigenvalues of ``H(g)``.

    At level ``g`` the pencil is that of ``(A, B / sqrt(g), C / sqrt(g), D / g)``
    at level one (a two-sided diagonal scaling of the unscaled pencil).
    """

    def __init__(self, A, B, C, D):
        n, m, p = A.shape[0], B.shape[1], C.shape[0]
        N = 2 * n + m + p
        M = np.zeros((N, N))
        M[:n, :n] = A
        M[n:2 * n, n:2 * n] = -A.T
        M[:n, 2 * n:2 * n + m] = B
        M[n:2 * n, 2 * n + m:] = -C.T
        M[2 * n:2 * n + m, n:2 * n] = B.T
        M[2 * n + m:, :n] = C
        M[2 * n:2 * n + m, 2 * n + m:] = D.T
        M[2 * n + m:, 2 * n:2 * n + m] = D
        E = np.zeros((N, N))
        E[np.arange(2 * n), np.arange(2 * n)] = 1.0
        self.M, self.E, self.n, self.N = M, E, n, N
        self.args = (A, B, C, D)

    def eigs(self, g):
        n, N = self.n, self.N
        s = np.ones(N)
        s[2 * n:] = 1.0 / np.sqrt(g)
        M = self.M * np.outer(s, s)
        M.flat[(2 * n) * (N + 1)::N + 1] = -1.0
        ar, ai, be, _, _, _, info = _lapack.dggev(M, self.E, compute_vl=0, compute_vr=0, overwrite_a=1)
        if info != 0:        # QZ failed (not seen in practice): the explicit Hamiltonian
            return _ham_eigs_explicit(*self.args, g)
        # the m + p infinite eigenvalues have the smallest |beta| / |alpha|
        key = np.abs(be) / np.maximum(np.hypot(ar, ai), np.finfo(float).tiny)
        keep = np.argsort(key)[N - 2 * n:]
        return (ar[keep] + 1j * ai[keep]) / be[keep]


def _ham_eigs_explicit(A, B, C, D, g):
    I_u, I_y = np.eye(D.shape[1]), np.eye(D.shape[0])
    Rinv = np.linalg.inv(g * g * I_u - D.T @ D)
    Ah = A + B @ Rinv @ D.T @ C
    H = np.block([[Ah, B @ Rinv @ B.T], [-C.T @ (I_y + D @ Rinv @ D.T) @ C, -Ah.T]])
    return np.linalg.eigvals(H)


def _classify(ev, rtol_axis, sym_tol=1e-8, poles=None):
    """Frequencies ``w >= 0`` (sorted) of the eigenvalues of a Hamiltonian matrix on the imaginary axis.

    The spectrum of a Hamiltonian matrix is symmetric about the imaginary
    axis: an eigenvalue off the axis has a partner at its mirror image
    ``-conj(lambda)``.  So a computed eigenvalue is taken as on the axis when
    it is its own nearest mirror image (``2 |Re lambda|`` below the distance
    from ``-conj(lambda)`` to every other eigenvalue), or when
    ``|Re lambda| <= rtol_axis |lambda|``, or when ``|Re lambda|`` is within ten
    times the largest symmetry defect of the computed spectrum (an estimate
    of its perturbation, below which on and off the axis cannot be told
    apart; a double eigenvalue on the axis splits like an off-axis pair).

    Also returns whether the classification can be trusted: every decision
    has a margin of 100 against the symmetry defect, and the on-axis
    eigenvalues (whose imaginary parts are the crossing frequencies) are
    symmetric to ``sym_tol`` times the frequency scale there,
    ``max(|lambda|, distance to the nearest pole)`` (the gain varies on that
    scale, so such a frequency error is harmless).
    """
    if ev.size == 0:
        return np.zeros(0), True
    re = np.abs(ev.real)
    mag = np.abs(ev)
    own = 2.0 * re
    d = np.abs(ev[:, None] + ev.conj()[None, :])           # |ev_j - mirror(ev_i)|
    np.fill_diagonal(d, np.inf)
    other = d.min(axis=1)
    defect = np.minimum(own, other)
    delta = float(defect.max())
    forced = (re <= rtol_axis * mag) | (re <= 10.0 * delta)
    on = (own < other) | forced
    scale = mag
    if poles is not None and poles.size and np.any(on):
        scale = np.maximum(mag, np.abs(1j * ev.imag[:, None] - poles[None, :]).min(axis=1))
    trusted = bool(np.all(forced | (defect <= 0.01 * np.maximum(own, other)))
                   and np.all(~on | (own <= sym_tol * scale)))
    on &= ev.imag >= 0
    w = np.abs(ev.imag[on])
    w.sort()
    return w, trusted


def _smax(G):
    """``sigma_max`` of a stack ``(nw, p, m)`` (internal, fast).

    Closed form for one or two columns/rows.  Otherwise singular values are
    computed only where the Frobenius norm (an upper bound) can beat the
    largest value found so far, so the result is exact at the maximiser and
    at every point within a factor ``sqrt(min(p, m))`` of the maximum; the
    other points get a lower bound (``||G||_F / sqrt(min(p, m))``).
    """
    p, m = G.shape[-2:]
    if p == 1 or m == 1:
        return np.sqrt(np.sum(G.real ** 2 + G.imag ** 2, axis=(-2, -1)))
    if m == 2 or p == 2:
        if m == 2:
            W = G.conj().swapaxes(-1, -2) @ G          # (nw, 2, 2) Gram matrix
        else:
            W = G @ G.conj().swapaxes(-1, -2)
        a, c, b = W[..., 0, 0].real, W[..., 1, 1].real, np.abs(W[..., 0, 1])
        return np.sqrt(0.5 * (a + c) + np.hypot(0.5 * (a - c), b))
    if G.ndim != 3 or G.shape[0] <= 8:
        return sigma_max(G)
    F = np.sqrt(np.sum(G.real ** 2 + G.imag ** 2, axis=(-2, -1)))
    if not np.all(np.isfinite(F)):
        return sigma_max(G)
    out = F / np.sqrt(min(p, m))                    # lower bound everywhere
    k = int(np.argmax(F))
    s0 = float(sigma_max(G[k:k + 1])[0])
    sel = np.flatnonzero(F >= s0)
    out[sel] = sigma_max(G[sel])
    return out


class _Gain:
    """Gain ``sigma_max(G(jw))``: exact (dense solves) and fast (modal or Schur coordinates).

    The modal form ``G(jw) = D + sum_i K_i / (jw - lambda_i)`` is used when the
    eigenvector matrix is well conditioned (``cond_1(V) < 1e8``); otherwise
    the complex Schur form, which is backward stable.
    """

    def __init__(self, A, B, C, D, lam, V):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.I = np.eye(A.shape[0])
        self.lam = lam
        self.modal = False
        self.T = None
        if V is not None:
            try:
                Vi = np.linalg.inv(V)
            except np.linalg.LinAlgError:
                Vi = None
            if Vi is not None:
                cond = np.abs(V).sum(axis=0).max() * np.abs(Vi).sum(axis=0).max()
                if np.isfinite(cond) and cond < 1e8:
                    CV, VB = C @ V, Vi @ B
                    self.K = (CV.T[:, :, None] * VB[:, None, :]).reshape(lam.size, -1)
                    self.modal = True

    def exact(self, w):
        """Gain from dense LU solves of ``(jw I - A) X = B`` (as :func:`freqresp`)."""
        w = np.atleast_1d(np.asarray(w, float))
        M = (1j * w)[:, None, None] * self.I - self.A
        try:
            G = self.C @ np.linalg.solve(M, np.broadcast_to(self.B, (w.size,) + self.B.shape)) + self.D
        except np.linalg.LinAlgError:
            G = freqresp(self.A, self.B, self.C, self.D, w)
        s = _smax(G)
        return np.where(np.isnan(s), np.inf, s)

    def fast(self, w):
        """Screening gain (relative error about ``eps cond(V)`` in the modal form)."""
        w = np.atleast_1d(np.asarray(w, float))
        p, m = self.D.shape
        if self.modal:
            # no pole is on the axis here (checked before), so the division is safe
            R = 1.0 / (1j * w[:, None] - self.lam)
            return _smax((R @ self.K).reshape(-1, p, m) + self.D)
        if self.T is None:
            from scipy.linalg import schur
            self.T, Q = schur(self.A.astype(complex), output="complex")
            self.QB, self.CQ = Q.conj().T @ self.B, self.C @ Q
        T, n = self.T, self.T.shape[0]
        X = np.empty((w.size, n, m), complex)
        jw = 1j * w
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for k in range(n - 1, -1, -1):
                r = self.QB[k] if k == n - 1 else self.QB[k] + X[:, k + 1:, :].swapaxes(1, 2) @ T[k, k + 1:]
                X[:, k, :] = r / (jw - T[k, k])[:, None]
            s = _smax(self.CQ @ X + self.D)
        return np.where(np.isfinite(s), s, np.inf)


def _vertex(x, y):
    """Abscissa of the vertex of the parabola through three points, if it is a maximum inside them."""
    den = (x[1] - x[0]) * (x[1] - x[2]) * (x[0] - x[2])
    if den == 0:
        return None
    a = (x[2] * (y[1] - y[0]) + x[1] * (y[0] - y[2]) + x[0] * (y[2] - y[1])) / den
    if not a < 0:
        return None
    b = (x[2] ** 2 * (y[0] - y[1]) + x[1] ** 2 * (y[2] - y[0]) + x[0] ** 2 * (y[1] - y[2])) / den
    xv = -b / (2 * a)
    return float(xv) if x[0] < xv < x[2] else None


def _sweep_frequencies(lam, grid=True):
    """Pole-adapted frequencies (sorted) for the starting lower bound.

    Zero, each pole's magnitude and imaginary part, the half-power points
    ``Im p +- Re p`` (and ``+- Re p / 2``) of the lightly damped poles, their
    resonance ``sqrt(Im^2 - Re^2)``, and (``grid``) a log grid (8 per decade,
    20 to 160 points) from a decade below the slowest to a decade above the
    fastest pole.
    """
    a = np.abs(lam)
    re, im = np.abs(lam.real), np.abs(lam.imag)
    light = im > re
    wi, r = im[light], re[light]
    nz = a[a > 0]
    if nz.size and grid:
        lo, hi = np.log10(nz.min()) - 1.0, np.log10(nz.max()) + 1.0
        N = int(min(160, max(20, 8 * (hi - lo))))
        grid = 10.0 ** (lo + (hi - lo) / (N - 1) * np.arange(N))
    else:
        grid = np.zeros(0)
    w = np.concatenate([[0.0], a, im, wi - r, wi + r, wi - 0.5 * r, wi + 0.5 * r,
                        np.sqrt(np.maximum(wi * wi - r * r, 0.0)), grid])
    w = w[np.isfinite(w) & (w >= 0)]
    w.sort()
    return w


def _refine(f, w0, lo, hi, rounds=12, npts=17, rel=1e-7, f0=None, ftol=1e-15):
    """Local maximum of the vectorised ``f`` in ``[lo, hi]`` near ``w0``: zooming grids plus parabolas.

    Each round evaluates ``npts`` points across the bracket (plus the vertex
    of the parabola through the previous best point and its neighbours) and
    shrinks the bracket to two grid steps around the best point so far.
    Stops after ``rounds`` rounds, when the bracket is ``rel`` of its initial
    width, or after two rounds without a relative improvement above ``ftol``.  Returns
    ``(f_best, w_best)`` among the evaluated points (``w0`` included; pass
    ``f0 = f(w0)`` if known).
    """
    best_w, best_f = float(w0), (-np.inf if f0 is None else float(f0))
    width0 = hi - lo
    if not width0 > 0:
        return (float(f(np.array([w0]))[0]) if f0 is None else best_f), float(w0)
    extra = [float(w0)] if f0 is None else []
    u = np.arange(npts) / (npts - 1.0)
    stale = 0
    for _ in range(rounds):
        x = lo + (hi - lo) * u
        y = f(np.concatenate([x, extra]))
        ye, y = y[npts:], y[:npts]
        prev = best_f
        k = int(np.argmax(y))
        if y[k] > best_f:
            best_f, best_w = float(y[k]), float(x[k])
        for xe, v in zip(extra, ye):
            if v > best_f:
                best_f, best_w = float(v), xe
        h = x[1] - x[0]
        extra = []
        if 0 < k < npts - 1:
            y0, y1, y2 = y[k - 1], y[k], y[k + 1]
            den = y0 - 2.0 * y1 + y2
            if den < 0:
                extra = [float(x[k] + 0.5 * h * (y0 - y2) / den)]
        lo, hi = max(lo, best_w - h), min(hi, best_w + h)
        stale = stale + 1 if best_f - prev <= ftol * abs(best_f) else 0
        if hi - lo <= rel * width0 or hi - lo <= 8 * _EPS * abs(best_w) or stale >= 2:
            break
    if extra:
        v = float(f(np.array(extra))[0])
        if v > best_f:
            best_f, best_w = v, extra[0]
    return best_f, best_w


def _bracket(ws, w0):
    """Neighbours of ``w0`` in the sorted array ``ws`` (values equal to ``w0`` skipped)."""
    i = int(np.searchsorted(ws, w0, side="left"))
    j = int(np.searchsorted(ws, w0, side="right"))
    lo = float(ws[i - 1]) if i > 0 else 0.0
    hi = float(ws[j]) if j < ws.size else (2.0 * w0 if w0 > 0 else 1.0)
    return min(lo, w0), max(hi, w0)


def linf_norm(sys, tol: float = 1e-10, max_iter: int = 60, *, rtol_axis: float = 1e-13,
              balance: bool = True, omega_hint=None):
    """Peak gain over the imaginary axis and its frequency (no stability required).

    Parameters
    ----------
    sys : StateSpace, TransferFunction or (A, B, C, D)
    tol : float
        Relative accuracy: the level-set iteration stops when the Hamiltonian
        at ``(1 + 2 tol) gamma`` has no eigenvalue on the imaginary axis.
    max_iter : int
        Cap on the number of level-set steps (eigenvalue problems).
    rtol_axis : float
        An eigenvalue with ``|Re| <= rtol_axis |lambda|`` counts as on the axis in
        addition to the mirror-symmetry test (see the module docstring).
    balance : bool
        Scale the states (powers of two) before forming the Hamiltonian pencil.
    omega_hint : array_like, optional
        Frequencies [rad/s] near which the peak is expected (e.g. the peaks of a
        frequency search): the largest gain at them replaces the pole-adapted
        starting sweep.  The level-set iteration then certifies that value or
        finds a higher peak, so the result and its guarantee are those without a
        hint; a good hint only saves the sweep and the steps up from it.

    Returns
    -------
    (gamma, omega_peak) : (float, float)
        ``gamma = max_w sigma_max(G(j w))`` and a frequency [rad/s] where it is
        attained (``inf`` for the high-frequency limit ``D``).  A pole on the
        imaginary axis (``|Re p| <= 1e-12 |p| + 100 eps ||A||``, with ``||A||``
        the norm of the balanced ``A``) gives ``(inf, |Im p|)``; a pole just
        off the axis gives its large finite peak.

    Guarantee
    ---------
    ``gamma`` is always the *evaluated* gain at ``omega_peak`` (a lower bound
    on the norm up to the rounding of one frequency response).  It is within
    ``2 tol`` of the exact norm whenever the computed Hamiltonian eigenvalues
    correctly tell on-axis from off-axis ones at the final level; the QZ
    pencil, the mirror test and the local refinement make that hold on stiff
    and badly scaled loops (checked against SLICOT AB13DD and
    high-precision sweeps), but it is not a proof in floating point: the
    accuracy is limited by that of the frequency response itself, roughly
    ``eps`` times the condition number of ``j w I - A`` at the peak.
    """
    A, B, C, D = ss_matrices(sys)
    n = A.shape[0]
    p, m = D.shape
    sd = float(np.linalg.norm(D, 2)) if D.size and D.any() else 0.0
    if n == 0:
        return sd, float("inf")
    if m == 0 or p == 0:
        return 0.0, 0.0
    if balance and np.isfinite(A).all():
        t = _balance_states(A, B, C)
        if t is not None and np.any(t != 1.0):
            A = A * t[None, :] / t[:, None]
            B = B / t[:, None]
            C = C * t[None, :]
    small = n <= _SMALL_N
    V = None
    try:
        if small:
            lam = np.linalg.eigvals(A)
        else:
            lam, V = np.linalg.eig(A)
    except np.linalg.LinAlgError:
        lam = np.linalg.eigvals(A)
    anorm = float(np.abs(A).sum(axis=0).max())
    axis = np.abs(lam.real) <= 1e-12 * np.abs(lam) + 100.0 * _EPS * anorm
    if np.any(axis):
        return float("inf"), float(np.abs(lam[axis][0].imag))
    gain = _Gain(A, B, C, D, lam, V)

    # ---- starting lower bound: the hinted frequencies, or a pole-adapted sweep refined around its best
    hint = None if omega_hint is None else np.asarray(omega_hint, float).reshape(-1)
    hint = None if hint is None else hint[np.isfinite(hint) & (hint >= 0)]
    ws = _sweep_frequencies(lam, grid=not small) if hint is None or not hint.size else None
    if ws is None:
        fs = gain.exact(np.unique(hint))
        k = int(np.argmax(fs))
        gamma, w_peak = float(fs[k]), float(np.unique(hint)[k])
    elif small:
        # few states: evaluate the sweep exactly, one parabolic step on the best point
        fs = gain.exact(ws)
        k = int(np.argmax(fs))
        gamma, w_peak = float(fs[k]), float(ws[k])
        if 0 < k < ws.size - 1 and np.isfinite(gamma):
            wv = _vertex(ws[k - 1:k + 2], fs[k - 1:k + 2])
            if wv is not None:
                fv = float(gain.exact(wv)[0])
                if fv > gamma:
                    gamma, w_peak = fv, wv
    else:
        fs = gain.fast(ws)
        k = int(np.argmax(fs))
        lo, hi = _bracket(ws, float(ws[k]))
        _, w_ref = _refine(gain.fast, float(ws[k]), lo, hi, f0=fs[k], ftol=0.1 * tol)
        cand = np.array([w_ref, float(ws[k])])
        vals = gain.exact(cand)
        k = int(np.argmax(vals))
        gamma, w_peak = float(vals[k]), float(cand[k])
    if not np.isfinite(gamma):
        return float("inf"), w_peak
    if sd >= gamma:
        gamma, w_peak = sd, float("inf")
    if gamma == 0.0:
        return 0.0, 0.0

    # ---- level-set iteration with verified candidates
    refined_at = set()
    wscale = float(np.min(np.abs(lam))) or 1.0     # slowest pole: frequency scale near w = 0
    ham = _Hamiltonian(A, B, C, D, lam)
    for _ in range(max_iter):
        g = (1.0 + 2.0 * tol) * gamma
        wx, trusted = ham.axis_frequencies(g, rtol_axis)
        targets = [(w_peak, gamma)]
        if wx.size:
            grid = np.concatenate([[0.0], wx])
            mids = np.unique(0.5 * (grid[:-1] + grid[1:]))
            vals = gain.exact(mids)
            k = int(np.argmax(vals))
            if not np.isfinite(vals[k]):
                return float("inf"), float(mids[k])
            if vals[k] > g:                       # a genuine step up
                gamma, w_peak = float(vals[k]), float(mids[k])
                continue
            if vals[k] > gamma:
                gamma, w_peak = float(vals[k]), float(mids[k])
                targets = [(w_peak, gamma)]
            wm = float(mids[k])
            if abs(wm - w_peak) > 1e-3 * max(abs(w_peak), wscale):   # a separate candidate region
                targets.append((wm, float(vals[k])))
            pts = np.unique(np.concatenate([grid, mids]))
        elif trusted:
            break                                 # no crossing above gamma (1 + 2 tol)
        else:
            pts = None
        # stalled (the crossings do not bracket a higher gain) or an uncertain "no
        # crossing" (eigenvalues too inaccurate near the peak): search the gain locally
        best = (gamma, w_peak)
        for w0, f0 in targets:
            if not np.isfinite(w0) or w0 in refined_at:
                continue
            refined_at.add(w0)
            if pts is not None:
                lo, hi = _bracket(pts, w0)
            else:                                 # the local resonance width sets the bracket
                r = 0.5 * float(np.min(np.abs(1j * w0 - lam)))
                lo, hi = max(0.0, w0 - r), w0 + r
            fr, wr = _refine(gain.exact, w0, lo, hi, rounds=10, npts=9, f0=f0, ftol=0.1 * tol)
            if fr > best[0]:
                best = (fr, wr)
        if best[0] > g:
            gamma, w_peak = best
            continue
        if best[0] > gamma:
            gamma, w_peak = best
        break
    return gamma, w_peak


def is_stable(A, min_decay: float = 0.0) -> bool:
    """Whether every eigenvalue of ``A`` has real part below ``-min_decay``.

    Parameters
    ----------
    A : array_like
        Square state matrix (an empty one counts as stable).
    min_decay : float
        Required decay rate in rad/s (1/s), ``>= 0`` for asymptotic stability.

    Returns
    -------
    bool
    """
    A = np.asarray(A, dtype=float)
    return A.shape[0] == 0 or bool(np.max(np.linalg.eigvals(A).real) < -min_decay)


def hinf_norm(sys, tol: float = 1e-10):
    """H-infinity norm and peak frequency of a *stable* system; ``(inf, nan)`` if unstable.

    Parameters
    ----------
    sys : StateSpace, TransferFunction or (A, B, C, D)
        The system.
    tol : float
        Relative accuracy, as in :func:`linf_norm`.

    Returns
    -------
    (gamma, omega_peak) : (float, float)
        The norm (absolute, not dB) and a frequency in rad/s where it is attained
        (see :func:`linf_norm`).
    """
    A, B, C, D = ss_matrices(sys)
    if not is_stable(A):
        return float("inf"), float("nan")
    return linf_norm((A, B, C, D), tol=tol)
