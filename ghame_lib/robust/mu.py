"""Mixed real/complex structured singular value: upper and lower bounds, over frequency.

Block structures
----------------
A structure is a list of :class:`Block`: a *repeated real scalar*
``delta I_r`` (``Block.real(r)``), a *complex scalar* (``Block.complex()``) or a
*full complex block* of ``rows x cols`` (``Block.full(rows, cols)``, mapping
``cols`` entries of ``z`` to ``rows`` entries of ``w``... see below).  ``M`` maps
``w -> z``; the block ``k`` reads its part of ``z`` (``Block.nz`` entries) and
writes its part of ``w`` (``Block.nw`` entries); so ``M`` is
``sum(nz) x sum(nw)``.

A block may be *scaled*: its size is ``1/beta`` instead of 1, the others stay
of unit size (the "skewed" mu of Fan, Tits & Doyle).  With every block scaled
``beta`` is ``mu``; with only a performance block scaled ``beta`` is a
worst-case gain; with only the disk blocks scaled ``1/beta`` is a worst-case
disk size.

Upper bound (D,G scalings, implemented here)
--------------------------------------------
Fan, Tits & Doyle, "Robustness in the presence of mixed parametric
uncertainty and unmodeled dynamics", IEEE TAC 36(1), 1991, in the LMI form of
Young, Newlin & Doyle (1995): if ``D`` (positive definite, commuting with the
structure) and ``G`` (Hermitian, nonzero on the real blocks only) satisfy

    X - Y / beta**2  >= 0,    X = D_w - M^H D_z^fix M - j (G M - M^H G^H),   Y = M^H D_z^scaled M,

then the skewed mu is at most ``beta`` (``D_z^fix`` and ``D_z^scaled`` hold
the ``z``-side scalings of the unscaled and scaled blocks).  For fixed ``D``
and ``G`` the smallest such ``beta`` is the largest generalised eigenvalue of
``(Y, X)`` -- it is *evaluated*, so every returned bound is backed by the
scalings returned with it, whatever the optimiser did.  The scalings are
minimised with BFGS (a weak-Wolfe bisection line search, as Lewis & Overton
advise for nonsmooth eigenvalue functions; no scipy wrapper, whose overhead
outweighed the 6 x 6 eigenvalue problems) on the analytic gradient of that
eigenvalue, computed from a Cholesky factor of ``X``: ``D`` is
``T T'`` (``T`` real lower triangular) on a repeated real block and ``d I`` on
a complex block, ``G`` is real symmetric on a real block.  SLICOT AB13MD
(slycot ``ab13md``) accepts real blocks of size 1 only, so it cannot be used
for the repeated real scalars that the LFT of a model produces; it is used
in the tests as an independent check where the structure allows.

Lower bound (with the destabilising Delta)
------------------------------------------
:func:`mu_lower_bound`: mu is the largest ``|lambda|`` of an eigenvalue of
``M Delta`` over unit ``Delta`` such that ``Delta / lambda`` stays in the
structure (``lambda`` real when a real block is active).  Seeded random
starts, then Newton steps on the real parameters and the phases that make the
chosen eigenvalue real, then keep only what is verified: ``det(I - M Delta*)
= 0`` to rounding for the returned ``Delta* = Delta / lambda``.

Over frequency
--------------
:func:`certify_frequencies` proves a level over *all* frequencies
``[0, inf]``: with ``D`` and ``G`` held fixed, the matrix
``Phi(jw) = [M; I]^H Pi [M; I]`` (the inequality above) is negative definite
on the whole interval between consecutive imaginary-axis zeros of
``det Phi``, which are imaginary eigenvalues of a Hamiltonian-type matrix
(the zeros of the Popov function ``Phi``).  Intervals certified by the
scalings of one frequency are chained until ``[0, inf]`` is covered.  The
guarantee is that of floating-point eigenvalues: an eigenvalue is taken as
imaginary when its real part is below ``1e-7`` of its modulus (plus ``1e-9``),
which errs on the safe side (more candidate crossings, shorter intervals).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["Block", "MuBound", "skewed_mu_upper", "mu_upper_bound", "mu_lower_bound", "certify_frequencies",
           "FrequencyCertificate"]


@dataclass(frozen=True)
class Block:
    """One block of an uncertainty structure.

    Attributes
    ----------
    kind : {"real", "complex", "full"}
        Repeated real scalar ``delta I_r``, complex scalar, or full complex block.
    nz, nw : int
        Entries of ``z`` the block reads and of ``w`` it writes (``r, r`` for a
        repeated real scalar, ``1, 1`` for a complex scalar).
    scaled : bool
        Whether the block's size is ``1/beta`` (skewed mu) instead of 1.
    """

    kind: str
    nz: int = 1
    nw: int = 1
    scaled: bool = True

    def __post_init__(self):
        if self.kind not in ("real", "complex", "full"):
            raise ValueError(f"Block kind = {self.kind!r} must be 'real', 'complex' or 'full'")
        if self.nz < 1 or self.nw < 1 or (self.kind == "real" and self.nz != self.nw):
            raise ValueError(f"a {self.kind} block needs nz, nw >= 1 (equal for a repeated real scalar), "
                             f"got {self.nz} x {self.nw}")

    @staticmethod
    def real(r: int = 1, scaled: bool = True) -> "Block":
        return Block("real", int(r), int(r), scaled)

    @staticmethod
    def complex(scaled: bool = True) -> "Block":
        return Block("complex", 1, 1, scaled)

    @staticmethod
    def full(rows: int, cols: int, scaled: bool = True) -> "Block":
        """Full complex block ``rows x cols`` (it writes ``rows`` entries of ``w``, reads ``cols`` of ``z``)."""
        return Block("full", int(cols), int(rows), scaled)


_LOGD_MAX = 12.0  # scalings are kept within exp(+-12) per factor: well-conditioned certificates
_LS_STEPS = (40, 10)
"""Most trial steps of one line search from scratch and from given scalings (from a neighbour's
scalings, where the optimum is near, more steps were spent at the nonsmooth optimum for nothing)."""


def _offsets(blocks):
    iz = iw = 0
    out = []
    for b in blocks:
        out.append((slice(iz, iz + b.nz), slice(iw, iw + b.nw)))
        iz += b.nz
        iw += b.nw
    return out, iz, iw


class _Scalings:
    """Parameter vector -> (D_z fixed, D_z scaled, D_w, E) and the chain rule back."""

    def __init__(self, blocks):
        self.blocks = list(blocks)
        self.sl, self.nz, self.nw = _offsets(self.blocks)
        self.layout = []  # per block: (kind, index of params)
        k = 0
        for b in self.blocks:
            if b.kind == "real":
                r = b.nz
                nt = r * (r + 1) // 2
                self.layout.append((k, k + nt, k + 2 * nt))
                k += 2 * nt
            else:
                self.layout.append((k, k + 1, k + 1))
                k += 1
        self.n = k
        self.tril = {b.nz: np.tril_indices(b.nz) for b in self.blocks if b.kind == "real"}
        self._index_maps()

    def x0(self):
        return np.zeros(self.n)

    def _index_maps(self):
        """Flat index maps from ``x`` to the entries of ``T_z``, ``T_w`` (``D = T T'``) and ``E``."""
        tz, tw, ee = [], [], []          # (row, col, param, log-scale or 0 for a linear entry)
        for b, (sz, sw), (a, m, e) in zip(self.blocks, self.sl, self.layout):
            if b.kind == "real":
                r = b.nz
                ii, jj = self.tril[r]
                for q, (i, j) in enumerate(zip(ii, jj)):
                    sc = 1.0 if i == j else 0.0
                    tz.append((sz.start + i, sz.start + j, a + q, sc))
                    tw.append((sw.start + i, sw.start + j, a + q, sc))
                    ee.append((sw.start + i, sz.start + j, m + q))
                    if i != j:
                        ee.append((sw.start + j, sz.start + i, m + q))
            else:                        # d I: the diagonal of T is sqrt(d) = exp(x / 2)
                for i in range(b.nz):
                    tz.append((sz.start + i, sz.start + i, a, 0.5))
                for i in range(b.nw):
                    tw.append((sw.start + i, sw.start + i, a, 0.5))
        self._tz = tuple(np.array(c) for c in zip(*tz)) if tz else None
        self._tw = tuple(np.array(c) for c in zip(*tw)) if tw else None
        self._ee = tuple(np.array(c, int) for c in zip(*ee)) if ee else None
        smask = np.zeros(self.nz)
        for b, (sz, _) in zip(self.blocks, self.sl):
            if b.scaled:
                smask[sz] = 1.0
        self._ms = np.outer(smask, smask)
        self._mf = np.outer(1.0 - smask, 1.0 - smask)
        self.iscaled = np.flatnonzero(smask > 0)
        self.ifixed = np.flatnonzero(smask == 0)

    @staticmethod
    def _tri(maps, x, size):
        T = np.zeros((size, size))
        if maps is None:
            return T, None
        rows, cols, prm, lg = maps
        v = x[prm]
        islog = lg > 0
        vals = np.where(islog, np.exp(np.clip(lg * v, -_LOGD_MAX, _LOGD_MAX)), v)
        T[rows, cols] = vals
        return T, vals

    def build(self, x):
        x = np.asarray(x, float)
        Tz, vz = self._tri(self._tz, x, self.nz)
        Tw, vw = self._tri(self._tw, x, self.nw)
        Dz = Tz @ Tz.T
        Dzs = Dz * self._ms
        Dzf = Dz * self._mf
        Dw = Tw @ Tw.T
        E = np.zeros((self.nw, self.nz))
        if self._ee is not None:
            E[self._ee[0], self._ee[1]] = x[self._ee[2]]
        return Dzf, Dzs, Dw, E, (Tz, Tw, vz, vw)

    def grad(self, x, Ts, gDzf, gDzs, gDw, gE):
        """Gradient in ``x`` from gradients in the (symmetric) matrices."""
        Tz, Tw, vz, vw = Ts
        g = np.zeros(self.n)
        for maps, T, vals, gD in ((self._tz, Tz, vz, gDzs * self._ms + gDzf * self._mf), (self._tw, Tw, vw, gDw)):
            if maps is None:
                continue
            rows, cols, prm, lg = maps
            gT = (gD + gD.T) @ T
            w = gT[rows, cols] * np.where(lg > 0, lg * vals, 1.0)
            g += np.bincount(prm, weights=w, minlength=self.n)
        if self._ee is not None and gE is not None:
            g += np.bincount(self._ee[2], weights=gE[self._ee[0], self._ee[1]], minlength=self.n)
        return g


@functools.lru_cache(maxsize=64)
def _scalings(blocks: tuple) -> _Scalings:
    return _Scalings(blocks)


def _gevp(M, sc: _Scalings, x, want_grad=True):
    """``beta**2`` (largest generalised eigenvalue of ``(Y, X)``) and its gradient; ``inf`` if ``X`` is not PD.

    With ``X = L L^H`` (Cholesky) and ``Y = P_s^H P_s`` (``P = T_z' M``, its rows of the scaled
    blocks), ``beta**2`` is the largest squared singular value of ``K = L^-1 P_s^H`` and the
    eigenvector is ``v = L^-H u`` for its left singular vector ``u`` (so ``v^H X v = 1``).
    """
    Tz, vz = sc._tri(sc._tz, x, sc.nz)
    Tw, vw = sc._tri(sc._tw, x, sc.nw)
    P = Tz.T @ M
    Ps, Pf = P[sc.iscaled], P[sc.ifixed]
    X = Tw @ Tw.T - Pf.conj().T @ Pf
    if sc._ee is not None:
        E = np.zeros((sc.nw, sc.nz))
        E[sc._ee[0], sc._ee[1]] = x[sc._ee[2]]
        EM = E @ M
        X = X - 1j * (EM - EM.conj().T)
    else:
        E = None
    X = 0.5 * (X + X.conj().T)
    try:
        Li = np.linalg.inv(np.linalg.cholesky(X))
    except np.linalg.LinAlgError:
        return math.inf, None
    K = Li @ Ps.conj().T
    if K.shape[1] == 1:
        k = K[:, 0]
        lmax = float(np.real(k.conj() @ k))
        uk = k / math.sqrt(lmax) if lmax > 0 else np.eye(K.shape[0])[:, 0]
    else:
        U, sv, _ = np.linalg.svd(K)
        lmax = float(sv[0] ** 2)
        uk = U[:, 0]
    if not np.isfinite(lmax):
        return math.inf, None
    if not want_grad:
        return lmax, None
    v = Li.conj().T @ uk      # v^H X v = 1,  Y v = lam X v
    u = M @ v
    uu = np.real(np.outer(u.conj(), u))
    vv = np.real(np.outer(v.conj(), v))
    # d lam = v^H (dY - lam dX) v
    gDzs = uu
    gDzf = lmax * uu
    gDw = -lmax * vv
    # X contains -j(E M - M^H E^T): v^H(-j(EM - M^H E^T))v = 2 Im(v^H E u)
    gE = -lmax * 2.0 * np.imag(np.outer(v.conj(), u)) if E is not None else None
    return lmax, sc.grad(x, (Tz, Tw, vz, vw), gDzf, gDzs, gDw, gE)


def _bfgs(fg, x, f, g, maxiter: int, gtol: float, ls_steps: int = 40):
    """Minimise ``fg(x) -> (f, grad)`` by BFGS with a weak-Wolfe bisection line search (Lewis &
    Overton, "Nonsmooth optimization via quasi-Newton methods", Math. Program. 141, 2013: suited to
    the largest eigenvalue, which is not smooth where it is multiple).  ``f = inf`` marks
    infeasible points (the line search steps back from them).  Returns the last iterate."""
    n = x.size
    H = np.eye(n)
    c1, c2 = 1e-4, 0.9
    for it in range(int(maxiter)):
        if not np.max(np.abs(g)) > gtol:
            break
        p = -(H @ g)
        gp = float(g @ p)
        if not gp < 0:
            H = np.eye(n)
            p = -g
            gp = float(g @ p)
        t, lo, hi = 1.0, 0.0, math.inf
        ok = False
        for _ in range(int(ls_steps)):
            xn = x + t * p
            fn, gn = fg(xn)
            if not fn <= f + c1 * t * gp:
                hi = t
            elif float(gn @ p) < c2 * gp:
                lo = t
            else:
                ok = True
                break
            t = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * lo
            if hi - lo < 1e-12 * max(t, 1e-300):
                break
        if not ok:
            if lo > 0 and lo != t:
                xn = x + lo * p
                fn, gn = fg(xn)
            if not fn < f:
                break
        s, y = xn - x, gn - g
        sy = float(s @ y)
        if sy > 1e-12 * float(np.linalg.norm(s) * np.linalg.norm(y)):
            if it == 0:
                H = (sy / float(y @ y)) * np.eye(n)
            rho = 1.0 / sy
            Hy = H @ y
            H = H - rho * (np.outer(s, Hy) + np.outer(Hy, s)) + (rho * rho * float(y @ Hy) + rho) * np.outer(s, s)
        x, f, g = xn, fn, gn
    return x, f


@dataclass(frozen=True)
class MuBound:
    """An upper bound and the scalings that prove it.

    Attributes
    ----------
    value : float
        ``beta``: the skewed mu (or mu, a worst-case gain, ...) is at most this.
    x : ndarray
        Scaling parameters (see :class:`_Scalings`); re-evaluating them gives ``value``.
    """

    value: float
    x: np.ndarray


def skewed_mu_upper(M, blocks, x0=None, maxiter: int | None = None, gtol: float = 1e-7) -> MuBound:
    """Upper bound of the skewed structured singular value of ``M`` (D,G scalings, BFGS).

    Parameters
    ----------
    M : array_like, complex, shape ``(sum nz, sum nw)``
    blocks : list of Block
        Blocks with ``scaled=True`` have size ``1/beta``, the others size 1.
    x0 : ndarray, optional
        Starting scalings (e.g. those of a neighbouring frequency).
    maxiter, gtol : BFGS options (``maxiter`` default: 30 from ``x0``, 80 from scratch).

    Returns
    -------
    MuBound
        ``value = beta`` evaluated at the final scalings (``inf`` if none was found
        that makes ``X`` positive definite -- then the unscaled blocks alone may
        destabilise).

    Examples
    --------
    >>> import numpy as np
    >>> M = np.array([[1.0, 2.0], [0.0, 0.5]])
    >>> bool(abs(skewed_mu_upper(M, [Block.full(2, 2)]).value - np.linalg.norm(M, 2)) < 1e-6)
    True
    """
    M = np.atleast_2d(np.asarray(M, complex))
    sc = _scalings(tuple(blocks))
    if M.shape != (sc.nz, sc.nw):
        raise ValueError(f"M is {M.shape[0]} x {M.shape[1]}, the structure needs {sc.nz} x {sc.nw}")
    if not any(b.scaled for b in blocks):
        raise ValueError("at least one block must be scaled")
    if maxiter is None:
        maxiter = 80 if x0 is None else 30
    x = sc.x0() if x0 is None else np.asarray(x0, float).copy()
    f0, _ = _gevp(M, sc, x, want_grad=False)
    if not np.isfinite(f0):
        x = _feasible_start(M, blocks, sc, x)
        if x is None:
            return MuBound(math.inf, sc.x0())
        f0, _ = _gevp(M, sc, x, want_grad=False)
    best = [f0, x.copy()]

    reg = 1e-8 * max(f0, 1e-300)

    def fun(xx):
        f, g = _gevp(M, sc, xx)
        if not np.isfinite(f):
            return math.inf, np.zeros_like(xx)
        if f < best[0]:
            best[0], best[1] = f, xx.copy()
        # a tiny pull towards moderate scalings (the bound itself is re-evaluated without it)
        return f + reg * (xx @ xx), g + 2 * reg * xx

    if sc.n:
        try:
            f1, g1 = fun(x)
            _bfgs(fun, x, f1, g1, maxiter, gtol, _LS_STEPS[0] if x0 is None else _LS_STEPS[1])
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            pass
    f, _ = _gevp(M, sc, best[1], want_grad=False)   # re-evaluate: the bound is what the scalings give
    return MuBound(math.sqrt(max(f, 0.0)), best[1])


def _feasible_start(M, blocks, sc, x_start=None):
    """Scalings that make ``X`` positive definite: the unscaled blocks' scalings of ``x_start``
    (else their mu scalings; their mu must be below 1), the scaled blocks' ``d`` raised (by
    bisection: ``X`` grows with them) until the Schur complement is positive."""

    def with_scaled(x, k):
        x = x.copy()
        for i, b in enumerate(blocks):
            if b.scaled:
                a, m, _ = sc.layout[i]
                if b.kind == "real":
                    r = b.nz
                    T = np.zeros((r, r))
                    T[np.tril_indices(r)] = x[a:m]
                    T[np.diag_indices(r)] = 0.5 * k
                    x[a:m] = T[np.tril_indices(r)]
                else:
                    x[a] = float(k)
        return x

    def feasible(x, k):
        return np.isfinite(_gevp(M, sc, with_scaled(x, k), want_grad=False)[0])

    def raise_scaled(x):
        lo, hi = 0, 29                      # k = 2 j, j in [lo, hi]
        if not feasible(x, 2 * hi):
            return None
        if feasible(x, 0):
            return with_scaled(x, 0)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if feasible(x, 2 * mid):
                hi = mid
            else:
                lo = mid
        return with_scaled(x, 2 * hi)

    fixed = [i for i, b in enumerate(blocks) if not b.scaled]
    if x_start is not None:
        x = raise_scaled(np.asarray(x_start, float))
        if x is not None:
            return x
    x = sc.x0()
    if fixed:
        sl = sc.sl
        iz = np.concatenate([np.arange(sl[i][0].start, sl[i][0].stop) for i in fixed])
        iw = np.concatenate([np.arange(sl[i][1].start, sl[i][1].stop) for i in fixed])
        sub = [Block(blocks[i].kind, blocks[i].nz, blocks[i].nw, True) for i in fixed]
        mb = skewed_mu_upper(M[np.ix_(iz, iw)], sub, maxiter=60)
        if not mb.value < 1.0:
            return None
        ssub = _Scalings(sub)
        for j, i in enumerate(fixed):
            a, _, e = sc.layout[i]
            a2, _, e2 = ssub.layout[j]
            x[a:e] = mb.x[a2:e2]
    return raise_scaled(x)


def mu_upper_bound(M, blocks, x0=None) -> float:
    """Upper bound of mu of ``M`` for a structure (every block scaled).

    :func:`skewed_mu_upper` with every block's ``scaled`` set to ``True``.

    Parameters
    ----------
    M : array_like, complex, shape ``(sum nz, sum nw)``
        The matrix ``w -> z``.
    blocks : list of Block
        The structure (their ``scaled`` flags are ignored).
    x0 : ndarray, optional
        Starting scalings (e.g. those of a neighbouring frequency).

    Returns
    -------
    float
        The bound, evaluated at the final D, G scalings (``inf`` if none was found).

    Examples
    --------
    >>> import numpy as np
    >>> round(mu_upper_bound(np.array([[0.5]]), [Block.real()]), 6)
    0.5
    """
    blocks = [Block(b.kind, b.nz, b.nw, True) for b in blocks]
    return skewed_mu_upper(_finite_matrix(M), blocks, x0).value


def _finite_matrix(M):
    """``M`` as a complex array, refusing inf and NaN entries (a bound of them means nothing)."""
    M = np.atleast_2d(np.asarray(M, complex))
    if not np.all(np.isfinite(M)):
        raise ValueError("M has non-finite entries (inf or NaN)")
    return M


# --------------------------------------------------------------------------
# lower bound
# --------------------------------------------------------------------------
def _delta_from(params, blocks, nphase):
    """Unit-size structured Delta from real parameters: reals in [-1,1], phases, rank-one full blocks."""
    sl, nz, nw = _offsets(blocks)
    Dl = np.zeros((nw, nz), complex)
    k = 0
    for b, (sz, sw) in zip(blocks, sl):
        if b.kind == "real":
            Dl[sw, sz] = np.clip(params[k], -1, 1) * np.eye(b.nz)
            k += 1
        elif b.kind == "complex":
            Dl[sw, sz] = np.exp(1j * params[k])
            k += 1
        else:
            Dl[sw, sz] = np.outer(nphase[0][k], nphase[1][k].conj())
            k += 1
    return Dl


def mu_lower_bound(M, blocks, n_starts: int = 20, seed: int = 0, newton_steps: int = 30):
    """Lower bound of mu (every block of unit size) with a destabilising perturbation.

    Parameters
    ----------
    M : array_like, complex
        The matrix ``w -> z``, shape ``(sum nz, sum nw)``.
    blocks : list of Block
        The structure (all blocks of unit size; ``scaled`` is ignored).
    n_starts : int
        Seeded random starts (besides the vertices of the real parameters when
        there are at most 8 real blocks).
    seed : int
        Seed of the random starts (the result is deterministic).
    newton_steps : int
        Most Newton steps per start that make the chosen eigenvalue of ``M Delta``
        real (used only when there are real blocks).

    Returns
    -------
    value : float
        ``1 / ||Delta*||`` for a structured ``Delta*`` with ``det(I - M Delta*) = 0``
        (verified: ``sigma_min(I - M Delta*) <= 1e-8``); 0 if none was found.
    delta : ndarray or None
        ``Delta*`` (``sum nw x sum nz``), or None.

    Examples
    --------
    >>> import numpy as np
    >>> v, D = mu_lower_bound(np.array([[2.0, 1.0], [1.0, 2.0]]), [Block.real(2)])
    >>> round(v, 6)
    3.0
    """
    M = _finite_matrix(M)
    sl, nz, nw = _offsets(blocks)
    if M.shape != (nz, nw):
        raise ValueError(f"M is {M.shape}, the structure needs {nz} x {nw}")
    rng = np.random.default_rng(seed)
    kinds = [b.kind for b in blocks]
    has_real = "real" in kinds
    nb = len(blocks)
    ireal = [i for i, kd in enumerate(kinds) if kd == "real"]

    # full blocks: rank-one u v^H with u, v from the SVD of the block of M seen through the rest
    def full_vectors(rngx, noise=1e-3):
        us, vs = {}, {}
        for i, (b, (sz, sw)) in enumerate(zip(blocks, sl)):
            if b.kind == "full":
                Mi = M[sz, sw]       # nz x nw of the block: w_i -> z_i
                U, s, Vh = np.linalg.svd(Mi + noise * np.max(np.abs(Mi)) * (
                    rngx.standard_normal(Mi.shape) + 1j * rngx.standard_normal(Mi.shape)))
                us[i] = Vh[0].conj()       # Delta_i = a b^H: nw x nz, a in C^nw, b in C^nz
                vs[i] = U[:, 0]
        return us, vs

    best = (0.0, None)

    def consider(params, uv):
        nonlocal best
        Dl = _delta_from(params, blocks, uv)
        lam, _ = np.linalg.eig(M @ Dl)
        for lm in lam:
            if abs(lm) <= best[0] or abs(lm) == 0:
                continue
            if has_real and abs(lm.imag) > 1e-10 * abs(lm):
                continue
            if has_real:
                lm = complex(lm.real, 0.0)
            Dstar = Dl / lm
            smin = np.linalg.svd(np.eye(nz) - M @ Dstar, compute_uv=False)[-1]
            if smin <= 1e-8:
                best = (float(abs(lm)), Dstar)

    def newton(params, uv):
        """Make the largest eigenvalue of M Delta real (real blocks present), keeping |reals| <= 1."""
        p = np.array(params, float)
        for _ in range(newton_steps):
            Dl = _delta_from(p, blocks, uv)
            lam, Vr = np.linalg.eig(M @ Dl)
            j = int(np.argmax(np.abs(lam) * (1.0 - 0.5 * np.abs(np.sin(np.angle(lam))))))
            lm = lam[j]
            if abs(lm.imag) <= 1e-13 * abs(lm):
                break
            lamL, Vl = np.linalg.eig((M @ Dl).conj().T)
            jl = int(np.argmin(np.abs(lamL.conj() - lm)))
            x, y = Vr[:, j], Vl[:, jl]
            den = y.conj() @ x
            if abs(den) < 1e-14:
                break
            grad = np.zeros(nb)
            for i, (b, (sz, sw)) in enumerate(zip(blocks, sl)):
                dD = np.zeros((nw, nz), complex)
                if b.kind == "real":
                    dD[sw, sz] = np.eye(b.nz)
                elif b.kind == "complex":
                    dD[sw, sz] = 1j * np.exp(1j * p[i])
                else:
                    continue
                grad[i] = ((y.conj() @ M @ dD @ x) / den).imag
            gn = grad @ grad
            if gn == 0:
                break
            p = p - lm.imag * grad / gn
            for i in ireal:
                p[i] = np.clip(p[i], -1, 1)
        return p

    starts = []
    if has_real and len(ireal) <= 8:
        import itertools
        for v in itertools.product((-1.0, 1.0), repeat=len(ireal)):
            s = np.zeros(nb)
            s[ireal] = v
            starts.append(s)
    for _ in range(int(n_starts)):
        s = rng.uniform(-1, 1, nb)
        s[[i for i in range(nb) if kinds[i] != "real"]] *= np.pi
        starts.append(s)
    for js, s in enumerate(starts):
        for i in range(nb):
            if kinds[i] != "real" and s[i] == 0:
                s[i] = rng.uniform(-np.pi, np.pi)
        uv = full_vectors(rng, 0.0 if js == 0 else 1e-1)
        consider(s, uv)
        if has_real:
            consider(newton(s, uv), uv)
    return best


# --------------------------------------------------------------------------
# over all frequencies: Hamiltonian test of fixed scalings
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class FrequencyCertificate:
    """Result of :func:`certify_frequencies`.

    Attributes
    ----------
    level : float
        The (skewed) mu is at most ``level`` at every frequency of ``covered``.
    complete : bool
        Whether ``covered`` is all of ``[0, inf]`` (the bound holds over all frequencies).
    covered : list of (float, float)
        Certified frequency intervals [rad/s].
    peak_frequency : float
        Frequency [rad/s] of the largest per-frequency bound met.
    peak_value : float
        That per-frequency bound.
    scalings : int
        Number of frequencies at which scalings were optimised.
    """

    level: float
    complete: bool
    covered: list
    peak_frequency: float
    peak_value: float
    scalings: int


def _pi_matrices(sc: _Scalings, x, beta):
    Dzf, Dzs, Dw, E, _ = sc.build(x)
    P11 = Dzf + Dzs / beta ** 2
    P12 = -1j * E.T
    P21 = 1j * E
    P22 = -Dw
    return P11, P12, P21, P22


def _crossings(A, B, C, D, sc, x, beta):
    """Candidate frequencies ``w >= 0`` with ``det Phi(jw) = 0``, and whether ``Phi(inf) < 0``.

    Returns ``(None, False)`` when ``Phi(inf)`` is (nearly) singular.
    """
    P11, P12, P21, P22 = _pi_matrices(sc, x, beta)
    n = A.shape[0]
    # [M; I] = Ct (sI - A)^-1 B + Dt,  Phi = [M; I]^H Pi [M; I]
    Pi = np.block([[P11, P12], [P21, P22]])
    Ct = np.vstack([C, np.zeros((D.shape[1], n))])
    Dt = np.vstack([D, np.eye(D.shape[1])])
    Q = Ct.T @ Pi @ Ct
    S = Ct.T @ Pi @ Dt
    R = Dt.T @ Pi @ Dt
    R = 0.5 * (R + R.conj().T)
    ev_r = np.linalg.eigvalsh(R)
    if np.min(np.abs(ev_r)) <= 1e-13 * max(1.0, np.max(np.abs(ev_r))):
        return None, False
    # realisation of Phi: states [x; p], x' = A x + B u, p' = -A' p - Q x - S u, Phi u = S^H x + B' p + R u;
    # its zeros are the finite eigenvalues of the pencil [[AP, BP], [CP, R]] - s diag(I, 0) (QZ, no R^-1)
    AP = np.block([[A, np.zeros((n, n))], [-Q, -A.T]])
    BP = np.vstack([B, -S])
    CP = np.hstack([S.conj().T, B.T])
    big = np.block([[AP, BP], [CP, R]])
    E = np.zeros_like(big)
    E[:2 * n, :2 * n] = np.eye(2 * n)
    al, be = sla.eig(big, E, right=False, homogeneous_eigvals=True)
    fin = np.abs(be) > 1e-10 * np.abs(al)
    lam = al[fin] / be[fin]
    on = np.abs(lam.real) <= 1e-6 * np.abs(lam) + 1e-8
    return np.sort(np.abs(lam.imag[on])), bool(ev_r[-1] < 0)


def _spot_check(A, B, C, D, sc, x, L, w, lo, hi, n: int = 12):
    """Phi < 0 at a few frequencies of (lo, hi): a safety net against crossings that the
    eigenvalues missed (it proves nothing by itself; the pencil does)."""
    a = max(lo, w / 100.0) if lo > 0 else w / 100.0
    b = min(hi, w * 100.0) if np.isfinite(hi) else w * 100.0
    if w == 0.0:
        a, b = 1e-6, min(hi, 1e2) if np.isfinite(hi) else 1e2
    pts = np.geomspace(max(a, 1e-12), max(b, 2e-12), n)
    pts = pts[(pts > lo) & (pts < hi)]
    if lo == 0.0:
        pts = np.concatenate([[0.0], pts])
    return all(_phi_max(A, B, C, D, sc, x, L, p) < 0 for p in pts)


def _phi_max(A, B, C, D, sc, x, beta, w):
    from ghame_lib.robust.hinf import freqresp
    Mw = freqresp(A, B, C, D, [w])[0]
    P11, P12, P21, P22 = _pi_matrices(sc, x, beta)
    Phi = Mw.conj().T @ P11 @ Mw + Mw.conj().T @ P12 + P21 @ Mw + P22
    return float(np.linalg.eigvalsh(0.5 * (Phi + Phi.conj().T))[-1])


class _Cover:
    """Union of intervals of [0, inf] given as (lo, hi, lo_closed, hi_closed)."""

    def __init__(self):
        self.iv = []

    def add(self, lo, hi, lo_closed, hi_closed):
        self.iv.append((float(lo), float(hi), bool(lo_closed), bool(hi_closed)))

    def contains(self, w):
        return any(lo < w < hi or (lc and w == lo) or (hc and w == hi) for lo, hi, lc, hc in self.iv)

    def first_gap(self):
        """Smallest uncovered frequency, or None when all of [0, inf] is covered."""
        w = 0.0
        for _ in range(10 * len(self.iv) + 2):
            nxt = None
            for lo, hi, lc, hc in self.iv:
                if lo < w < hi or (lc and w == lo and hi > lo):
                    if math.isinf(hi) and hc:
                        return None
                    nxt = hi if nxt is None else max(nxt, hi)
                elif lc and hc and w == lo == hi:
                    if math.isinf(hi):
                        return None
            if nxt is None:
                return w
            w = nxt
        return w

    def intervals(self):
        return _merge([(lo, hi) for lo, hi, _, _ in self.iv])


def certify_frequencies(A, B, C, D, blocks, level: float, start_frequencies=(), stop_above: float = math.inf,
                        max_scalings: int = 80, margin: float = 1e-6, slack: float = 1e-3,
                        presweep: bool = True, deadline: float | None = None) -> FrequencyCertificate:
    """Prove ``skewed mu(M(jw)) <= L`` for every ``w`` in ``[0, inf]``, raising ``L`` from ``level`` as needed.

    Parameters
    ----------
    A, B, C, D : ndarray
        State space of ``M`` (``A`` Hurwitz: the nominal system is stable).
    blocks : list of Block
    level : float
        Level to prove first.
    start_frequencies : sequence of float
        Frequencies [rad/s] to try first (e.g. where the bound peaks); a
        frequency above the level there raises it (or stops, see ``stop_above``) early.
    stop_above : float
        Give up (``complete=False``) as soon as the level would exceed this.
    max_scalings : int
        Cap on the number of frequencies at which scalings are optimised.
    margin : float
        A frequency's scalings are used at a level at least ``(1 + margin)`` times its bound.
    slack : float
        When a frequency's bound exceeds the level, the level is raised to
        ``(1 + slack)`` times that bound (room for the scalings to cover an interval).
    deadline : float, optional
        ``time.perf_counter()`` value after which the search gives up (``complete=False``).
    presweep : bool
        First evaluate the bound at the moduli and imaginary parts of the
        poles of ``M`` (at most 12), to start from a level near the peak.

    Returns
    -------
    FrequencyCertificate
        ``complete=True``: the bound ``level`` holds at every frequency
        (``w = 0`` and ``w = inf`` included), up to the rounding of the
        eigenvalues that locate the crossings.  ``complete=False``: it holds
        on ``covered`` only.
    """
    from ghame_lib.robust.hinf import freqresp

    A, B, C, D = (np.asarray(m, float) for m in (A, B, C, D))
    sc = _scalings(tuple(blocks))
    L = float(level)
    cover = _Cover()
    peak_w, peak_v = math.nan, -math.inf
    x_prev = None
    count = 0
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
    if presweep and lam.size:
        # the level first: bounds at the poles' moduli and imaginary parts (where peaks sit), warm-started
        cand = np.unique(np.concatenate([np.abs(lam), np.abs(lam.imag)]))
        cand = cand[cand > 0]
        if cand.size > 12:
            cand = cand[np.linspace(0, cand.size - 1, 12).round().astype(int)]
        cand = np.concatenate([[0.0], cand, [math.inf]])      # real mu often peaks at w = 0
        vals = []
        xw = None
        for wc in cand:
            mb = skewed_mu_upper(freqresp(A, B, C, D, [wc])[0], blocks, xw, maxiter=12)
            if np.isfinite(mb.value):
                xw = mb.x
            vals.append(mb.value)
        # only the order is used: these warm-started values may be loose
        order = np.argsort(-np.asarray(vals), kind="stable")[:3]
        start_frequencies = [float(cand[i]) for i in order] + list(start_frequencies)
    queue = [float(w) for w in start_frequencies if not math.isnan(float(w))]   # inf is a frequency, nan is not
    crawl = 0
    lam_a = np.abs(lam) if lam.size else np.ones(1)
    w_small = 1e-3 * max(float(np.min(lam_a[lam_a > 0])) if np.any(lam_a > 0) else 1.0, 1e-9)

    def done(complete, lev=None):
        return FrequencyCertificate(L if lev is None else lev, complete, cover.intervals(), peak_w, peak_v, count)

    while True:
        w = None
        while queue:
            q = queue.pop(0)
            if not cover.contains(q):
                w = q
                break
        if w is None:
            w = cover.first_gap()
            if w is None:
                return done(True)
        if count >= max_scalings or (deadline is not None and time.perf_counter() > deadline):
            return done(False)
        # at w = 0 a real M leaves G undetermined; scalings from a slightly higher frequency
        # cover an interval instead of a point
        w_opt = w_small if w == 0.0 else w
        Mw = freqresp(A, B, C, D, [w_opt])[0]
        mb = skewed_mu_upper(Mw, blocks, x_prev)
        if x_prev is not None and not mb.value * (1 + margin) <= L:
            cold = skewed_mu_upper(Mw, blocks, None)      # a warm start can stall: retry from scratch
            if cold.value < mb.value:
                mb = cold
        if w_opt != w:
            M0 = freqresp(A, B, C, D, [w])[0]
            f0, _ = _gevp(M0, sc, mb.x, want_grad=False)
            mb = MuBound(math.sqrt(max(f0, 0.0)) if np.isfinite(f0) else math.inf, mb.x)
            if not mb.value * (1 + margin) <= L:       # scalings optimised at w = 0 itself
                direct = skewed_mu_upper(M0, blocks, x_prev)
                if direct.value < mb.value:
                    mb = direct
        count += 1
        if mb.value > peak_v:
            peak_w, peak_v = w, mb.value
        if not np.isfinite(mb.value):
            return done(False, math.inf)
        if mb.value * (1 + margin) > stop_above:
            L = max(L, mb.value * (1 + margin))
            return done(False)
        if mb.value * (1 + 0.5 * slack) > L:
            # keep at least slack/2 of room at every scaling point, else the intervals shrink to nothing
            L = max(mb.value * (1 + margin), min(mb.value * (1 + max(slack, 2 * margin)), stop_above))
        x_prev = mb.x
        if math.isinf(w):
            ws, inf_ok = _crossings(A, B, C, D, sc, mb.x, L)
            if ws is None:
                cover.add(w, w, True, True)
                continue
            lo = float(ws[-1]) if ws.size else 0.0
            cover.add(lo, math.inf, not ws.size, True)
            if ws.size:
                queue.insert(0, lo)
            continue
        ws, inf_ok = _crossings(A, B, C, D, sc, mb.x, L)
        if ws is None or _phi_max(A, B, C, D, sc, mb.x, L, w) >= 0:
            cover.add(w, w, True, True)           # the point itself (its bound was evaluated)
            queue.insert(0, w * (1 + 1e-3) + 1e-6)
            continue
        below, above = ws[ws < w], ws[ws > w]
        lo = float(below[-1]) if below.size else 0.0
        hi = float(above[0]) if above.size else math.inf
        # crawling (intervals that end just beside their scaling point, e.g. next to a jump of
        # real mu): raise the level geometrically
        short = (0 < lo and w / lo < 1.05) or (np.isfinite(hi) and hi / max(w, 1e-300) < 1.05)
        crawl = crawl + 1 if short else 0
        if crawl >= 3 and L * (1 + 10 * slack) <= stop_above:
            L *= 1 + 10 * slack
            crawl = 0
        if not _spot_check(A, B, C, D, sc, mb.x, L, w, lo, hi):
            cover.add(w, w, True, True)           # the crossings were not located reliably
            queue.insert(0, w * (1 + 1e-3) + 1e-6)
            continue
        cover.add(lo, hi, not below.size, (not above.size) and inf_ok)
        cover.add(w, w, True, True)
        if not above.size and not inf_ok:
            queue.insert(0, math.inf)
        elif above.size:
            queue.insert(0, hi)
        if below.size:
            queue.insert(0, lo)


def _merge(iv):
    iv = sorted(iv)
    out = []
    for a, b in iv:
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out
