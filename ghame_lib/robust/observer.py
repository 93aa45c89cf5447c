"""Observer-based stabilising controllers and the stabilisability test of a plant.

For the plant ``x' = A x + B2 u``, ``y = C2 x + D22 u`` (the control channels of a standard-form
plant), a stabilising controller of the plant's order exists exactly when every unstable mode
is controllable from ``u`` and observable from ``y`` (the PBH tests of :func:`unstabilisable_modes`).
:func:`observer_controller` builds one: state feedback ``u = F xh`` and an observer
``xh' = A xh + B2 u + L (C2 xh + D22 u - y)``, with ``F`` and ``L`` from the LQR Riccati equations with
unit weights, so that the closed-loop poles are those of ``A + B2 F`` and ``A + L C2`` (the separation
principle).  When no start can be stabilised, :func:`ghame_lib.robust.tune.hinfstruct` tunes a
controller of at least the plant's order from there, or names the modes that no controller can
stabilise.

Examples
--------
>>> import numpy as np
>>> A, B2, C2 = np.array([[1.0, 1.0], [0.0, 2.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
>>> Ak, Bk, Ck, Dk = observer_controller(A, B2, C2, np.zeros((1, 1)), order=3)
>>> Acl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
>>> bool(np.max(np.linalg.eigvals(Acl).real) < 0)
True
>>> unstabilisable_modes(A, np.zeros((2, 1)), C2)
[('not controllable from u', (1+0j)), ('not controllable from u', (2+0j))]
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["observer_controller", "unstabilisable_modes"]


def unstabilisable_modes(A, B2, C2, rtol: float = 1e-9) -> list:
    """Modes with ``Re(lambda) >= 0`` that are not controllable from ``u`` or not observable from ``y``.

    Parameters
    ----------
    A, B2, C2 : array_like
        ``(n, n)``, ``(n, nu)`` and ``(ny, n)`` matrices of the control channels.
    rtol : float
        Rank tolerance of the PBH tests, relative to the largest singular value.

    Returns
    -------
    list of (str, complex)
        ``("not controllable from u", lambda)`` or ``("not observable from y", lambda)`` for each
        such eigenvalue (a mode that fails both is listed twice); empty when a controller of the
        plant's order can stabilise it.
    """
    A, B2, C2 = (np.atleast_2d(np.asarray(m, float)) for m in (A, B2, C2))
    n = A.shape[0]
    out = []
    for lam in np.linalg.eigvals(A) if n else []:
        if lam.real < 0:
            continue
        M = A - lam * np.eye(n)
        for what, test in (("not controllable from u", np.hstack([M, B2])),
                           ("not observable from y", np.vstack([M, C2]))):
            s = np.linalg.svd(test, compute_uv=False)
            if s[0] == 0 or s[-1] <= rtol * s[0]:
                out.append((what, complex(lam)))
    return out


def observer_controller(A, B2, C2, D22, order: int):
    """An observer-based controller ``(Ak, Bk, Ck, Dk)`` of ``order`` states that stabilises the plant.

    Parameters
    ----------
    A, B2, C2, D22 : array_like
        The control channels: ``(n, n)``, ``(n, nu)``, ``(ny, n)``, ``(ny, nu)``.
    order : int
        The controller's order, at least ``n``; the states beyond ``n`` are decoupled (``-1``).

    Returns
    -------
    tuple of numpy.ndarray or None
        ``u = Ck xk + Dk y``, ``xk' = Ak xk + Bk y`` (``Dk = 0``), or ``None`` where the Riccati
        equations have no stabilising solution (a mode of :func:`unstabilisable_modes`) or
        ``order < n``.
    """
    A, B2, C2, D22 = (np.atleast_2d(np.asarray(m, float)) for m in (A, B2, C2, D22))
    n, nu, ny = A.shape[0], B2.shape[1], C2.shape[0]
    if order < n:
        return None
    try:
        with np.errstate(all="ignore"):
            X = sla.solve_continuous_are(A, B2, np.eye(n), np.eye(nu))
            Y = sla.solve_continuous_are(A.T, C2.T, np.eye(n), np.eye(ny))
    except (np.linalg.LinAlgError, ValueError):
        return None
    F, L = -B2.T @ X, -Y @ C2.T
    if not (np.all(np.isfinite(F)) and np.all(np.isfinite(L))):
        return None
    Ak = -np.eye(order)
    Ak[:n, :n] = A + B2 @ F + L @ C2 + L @ D22 @ F
    Bk = np.zeros((order, ny))
    Bk[:n] = -L
    Ck = np.zeros((nu, order))
    Ck[:, :n] = F
    return Ak, Bk, Ck, np.zeros((nu, ny))
