"""Structured multi-objective H-infinity tuning over many models and parametric uncertainty.

:func:`tune` minimises the largest *soft* gamma subject to every *hard* gamma
``<= 1`` (the problem of MATLAB's ``systune``; Apkarian & Noll, nonsmooth
H-infinity synthesis), over the free parameters of fixed-structure blocks.

Method
------
* **Objective pieces.**  For each goal, model and parameter sample the gain
  goals are evaluated from frequency responses: the open loops ``P(jw)`` of
  all samples are computed once on a frequency set, the blocks' ``K(jw)`` in
  closed form, and the closed loop by the LFT formula of
  :mod:`ghame_lib.robust.loops` -- numpy over all frequencies and samples at
  once.  Every local maximum of ``sigma_max(T(jw)) / |bound(jw)|`` near the
  current level is a smooth *piece* whose gradient follows analytically from
  ``dT = P_zu (I - K P_vu)^-1 dK (I - P_vu K)^-1 P_vw``.  Step-tracking goals
  are computed in closed form, their gradients by finite differences.
* **Step.**  A linear programme over the pieces (min of the largest
  linearised piece) inside a box trust region gives a trial step; the step
  is evaluated exactly (not by its linearisation), accepted when the merit
  decreases by a fraction of the predicted decrease and every closed loop
  stays stable with the required decay rate, and the region grows or shrinks.
* **Hard and soft goals.**  Phase A minimises the largest hard gamma until it
  is ``<= 1``; if it cannot get there, the hard goals are held at the level
  reached (reported as infeasible).  Phase B then minimises the largest soft
  gamma with the hard pieces constrained to that level (an elastic LP with
  an exact-penalty merit).
* **Exactness.**  After convergence every gain goal is recomputed with the
  Hamiltonian method (:func:`~ghame_lib.robust.hinf.linf_norm`); the exact
  peak frequencies join the frequency set and the optimisation continues
  until the set value agrees with the exact one.  All reported gammas are exact.
* **Stability.**  Closed-loop poles of every model and sample are checked
  explicitly (``max Re(p) < -min_decay``); an unstable start is first
  stabilised by minimising the spectral abscissa (Nelder-Mead), and a start
  that cannot be stabilised is reported as such.
* **Random starts.**  Start 0 is the blocks' initial value, the others are
  random (seeded); they can run on an ``executor``.  Every start is first
  optimised with SLSQP on the epigraph form (one constraint per goal, model
  and sample, gradient at the frequency-set maximum); the ``refine`` best are
  then polished with the trust-region LP iterations and the exact check.
* **Parametric uncertainty** (systune's inner approximation).  The tuning
  works on an active set of parameter samples (initially the nominal one);
  the best designs are then checked against the whole box by a multi-start
  local maximisation of every goal (and of the spectral abscissa) over
  ``delta in [-1, 1]^p``; offending samples join the active set and the
  designs are re-tuned, until the worst case over the box is within ``wc_rtol``
  of the active-set value.  Reported gammas are worst cases over the box.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as so

from ghame_lib.robust.goals import Gain, step_error_norm2
from ghame_lib.robust.hinf import freqresp

try:  # progress bars are optional at import time
    from tqdm.auto import tqdm
except Exception:  # pragma: no cover
    tqdm = None


# ----------------------------------------------------------------------------------------------
# evaluation
# ----------------------------------------------------------------------------------------------

class _ModelData:
    """Cached frequency responses of one model's active samples."""

    def __init__(self, loop, deltas, omega):
        self.loop = loop
        self.set(deltas, omega)

    def set(self, deltas, omega):
        L = self.loop
        d = np.asarray(deltas, float)
        self.deltas = d.reshape(d.shape[0] if d.ndim == 2 else -1, L.n_parameters)
        self.P = L.matrices_batch(self.deltas)
        Pw = freqresp(*self.P, omega)                                  # (ns, nw, nz+nv, nw+nu)
        self.Pzw, self.Pzu, self.Pvw, self.Pvu = L.partition(Pw)


@dataclass
class _Eval:
    x: np.ndarray
    stable: bool
    abscissa: float
    values: dict            # (goal, model) -> array over samples (set values)
    hard: float
    soft: float
    pieces: list = field(default_factory=list)   # (role, value, grad_x)


class Evaluator:
    """Goals x models x samples evaluation for one parameter vector (internal to :func:`tune`)."""

    def __init__(self, loops, goals, param, omega=None, min_decay=0.0, fd_step=1e-6):
        self.loops = list(loops)
        self.goals = list(goals)
        self.param = param
        self.min_decay = float(min_decay)
        self.fd_step = fd_step
        self.omega = np.logspace(-4, 4, 161) if omega is None else np.sort(np.asarray(omega, float))
        for g in self.goals:
            if g.models is not None:
                bad = [m for m in g.models if not 1 <= m <= len(self.loops)]
                if bad:
                    raise ValueError(f"goal {g.name!r} refers to model(s) {bad}; there are "
                                     f"{len(self.loops)} models (numbered from 1)")
            for L in self.loops:
                for s in g.inputs:
                    if s not in L.w:
                        raise ValueError(f"goal {g.name!r}: input {s!r} is not an analysis input {L.w}")
                for s in g.outputs:
                    if s not in L.z:
                        raise ValueError(f"goal {g.name!r}: output {s!r} is not an analysis output {L.z}")
        self.entries = [(gi, mi) for gi, g in enumerate(self.goals) for mi in range(len(self.loops))
                        if g.applies_to(mi + 1)]
        self.data = [_ModelData(L, np.zeros((1, L.n_parameters)), self.omega) for L in self.loops]
        self._bmag = {}
        self._refresh_bounds()
        L0 = self.loops[0]
        self._stack_ok = all(L.w == L0.w and L.z == L0.z and L.u_names == L0.u_names
                             and L.v_names == L0.v_names and L._m0[0].shape == L0._m0[0].shape
                             for L in self.loops)
        self._restack()

    def _refresh_bounds(self):
        self._bmag = {gi: g.bound_mag(self.omega) for gi, g in enumerate(self.goals) if isinstance(g, Gain)}

    # --- active set and frequencies ------------------------------------------------------------
    def _restack(self):
        """Concatenate the samples of all models (same structure) for one batched evaluation."""
        if not getattr(self, "_stack_ok", False):
            return
        D = self.data
        self.S_P = tuple(np.concatenate([d.P[k] for d in D]) for k in range(4))
        self.S_Pzw = np.concatenate([d.Pzw for d in D])
        self.S_Pzu = np.concatenate([d.Pzu for d in D])
        self.S_Pvw = np.concatenate([d.Pvw for d in D])
        self.S_Pvu = np.concatenate([d.Pvu for d in D])
        counts = [d.deltas.shape[0] for d in D]
        offs = np.concatenate([[0], np.cumsum(counts)])
        self.S_rows = [np.arange(offs[i], offs[i + 1]) for i in range(len(D))]
        self.S_goal_rows = {}
        for gi in range(len(self.goals)):
            mis = [mi for g2, mi in self.entries if g2 == gi]
            self.S_goal_rows[gi] = (mis, np.concatenate([self.S_rows[mi] for mi in mis]) if mis
                                    else np.zeros(0, int))

    def add_samples(self, model: int, deltas):
        d = self.data[model]
        new = np.vstack([d.deltas, np.atleast_2d(deltas)])
        d.set(new, self.omega)
        self._restack()

    def add_frequencies(self, omegas):
        w = np.asarray(omegas, float)
        w = w[np.isfinite(w) & (w > 0)]
        merged = np.unique(np.concatenate([self.omega, w]))
        # drop near-duplicates (relative 1e-9)
        keep = np.r_[True, np.diff(np.log(merged)) > 1e-9]
        merged = merged[keep]
        if merged.size == self.omega.size:
            return False
        self.omega = merged
        for d in self.data:
            d.set(d.deltas, self.omega)
        self._refresh_bounds()
        self._restack()
        return True

    def state(self):
        return {"omega": self.omega.copy(), "deltas": [d.deltas.copy() for d in self.data]}

    def set_state(self, st):
        self.omega = st["omega"].copy()
        for d, dl in zip(self.data, st["deltas"]):
            d.set(dl, self.omega)
        self._refresh_bounds()
        self._restack()

    # --- closed loops --------------------------------------------------------------------------
    def _block_params(self, x):
        return self.param.split(self.param.theta(x))

    def _setup_affine_blocks(self):
        """Block matrices are affine in theta for the blocks of this module; probe and verify."""
        L = self.loops[0]
        n = self.param.theta_p.size
        split = lambda th: [th[a:b] for a, b in zip(self.param.offsets[:-1], self.param.offsets[1:])]
        K0 = L.block_matrices(split(np.zeros(n)))
        terms = [[a - b for a, b in zip(L.block_matrices(split(np.eye(n)[j])), K0)] for j in range(n)]
        self._K0 = K0
        self._Kt = [np.stack([t[i] for t in terms]) if n else np.zeros((0,) + K0[i].shape) for i in range(4)]
        th = np.linspace(-1.3, 2.1, n) if n else np.zeros(0)
        direct = L.block_matrices(split(th))
        affine = self._block_mats_theta(th)
        self._affine = all(np.allclose(a, b, rtol=1e-10, atol=1e-10) for a, b in zip(direct, affine))

    def _block_mats_theta(self, th):
        return tuple(k + np.tensordot(th, t, axes=1) for k, t in zip(self._K0, self._Kt))

    def block_mats(self, x):
        if not hasattr(self, "_affine"):
            self._setup_affine_blocks()
        if self._affine:
            return self._block_mats_theta(self.param.theta(x))
        return self.loops[0].block_matrices(self._block_params(x))

    def closed_loops(self, x, model: int, Pm=None):
        L = self.loops[model]
        return L.closed_loop_matrices(self.data[model].P if Pm is None else Pm, self.block_mats(x))

    def abscissae(self, x):
        out = []
        for mi in range(len(self.loops)):
            A = self.closed_loops(x, mi)[0]
            out.append(np.max(np.linalg.eigvals(A).real, axis=-1))
        return out

    def _step_values(self, x, gi, mi, cl=None):
        g = self.goals[gi]
        L = self.loops[mi]
        A, B, C, D = self.closed_loops(x, mi) if cl is None else cl
        iw, iz = L.w.index(g.inputs[0]), L.z.index(g.outputs[0])
        Ar, Br, Cr, Dr = g.ref
        ns, n, nr = A.shape[0], A.shape[-1], Ar.shape[0]
        Ae = np.zeros((ns, n + nr, n + nr))
        Ae[:, :n, :n] = A
        Ae[:, n:, n:] = Ar
        Be = np.concatenate([B[:, :, [iw]], np.broadcast_to(Br, (ns,) + Br.shape)], axis=1)
        Ce = np.concatenate([C[:, [iz], :], np.broadcast_to(-Cr, (ns,) + Cr.shape)], axis=2)
        De = D[:, [iz]][:, :, [iw]] - Dr
        with np.errstate(all="ignore"):
            J = step_error_norm2(Ae, Be, Ce, De, g.horizon_s)
        vals = np.sqrt(np.asarray(J, float) / g.ref_norm2) / g.relgap
        return np.where(np.isfinite(vals), vals, np.inf)

    def _gain_pieces(self, g, sig, Tg, Lz, R, iz, iw, b, dK, N, rows_idx, levels, band, max_peaks, pieces):
        """Linearisation pieces of one gain goal over a batch of samples (rows of ``sig``)."""
        siso = Tg.shape[-1] == 1 and Tg.shape[-2] == 1
        level = levels.get(g.role)
        if levels.get("argmax"):
            sel_s = np.arange(sig.shape[0])
            sel_k = np.argmax(sig, axis=1)
        elif level is not None:
            cut = band * level
            left = np.concatenate([np.full((sig.shape[0], 1), -np.inf), sig[:, :-1]], 1)
            right = np.concatenate([sig[:, 1:], np.full((sig.shape[0], 1), -np.inf)], 1)
            peak = (sig >= left) & (sig >= right) & (sig >= cut)
            ss_, kk_ = [], []
            for srow in range(sig.shape[0]):
                ks = np.flatnonzero(peak[srow])
                if ks.size == 0:
                    continue
                ks = ks[np.argsort(sig[srow, ks])[::-1][:max_peaks]]
                ks = np.unique(np.clip(np.concatenate([ks - 1, ks, ks + 1]), 0, sig.shape[1] - 1))
                ss_.append(np.full(ks.size, srow))
                kk_.append(ks)
            if not ss_:
                return
            sel_s, sel_k = np.concatenate(ss_), np.concatenate(kk_)
        else:
            return
        gx = _peak_gradients(Lz[rows_idx[sel_s], sel_k][:, iz, :], R[rows_idx[sel_s], sel_k][:, :, iw],
                             Tg[sel_s, sel_k], dK[:, sel_k], b[sel_k], N, siso)
        vals = sig[sel_s, sel_k]
        for j in range(sel_s.size):
            pieces.append((g.role, float(vals[j]), gx[:, j]))

    def _evaluate_stacked(self, x, grad, levels, band, max_peaks):
        params = self._block_params(x)
        omega = self.omega
        values, pieces = {}, []
        L = self.loops[0]
        cl = L.closed_loop_matrices(self.S_P, self.block_mats(x))
        absc_rows = np.max(np.linalg.eigvals(cl[0]).real, axis=-1)
        absc = float(np.max(absc_rows))
        stable = absc < -self.min_decay
        N = self.param.N
        has_gain = any(isinstance(g, Gain) for g in self.goals)
        if has_gain:
            if grad:
                K, dK = L.block_freqresp(params, omega, derivatives=True)
            else:
                K, dK = L.block_freqresp(params, omega), None
            PzuK = self.S_Pzu @ K
            X = np.linalg.solve(np.eye(L.nv) - self.S_Pvu @ K,
                                np.concatenate([self.S_Pvw, self.S_Pvu], axis=-1) if grad else self.S_Pvw)
            R = X[..., :L.nw]
            T = self.S_Pzw + PzuK @ R
            Lz = self.S_Pzu + PzuK @ X[..., L.nw:] if grad else None
        for gi, g in enumerate(self.goals):
            mis, rows = self.S_goal_rows[gi]
            if rows.size == 0:
                continue
            if isinstance(g, Gain):
                iz = [L.z.index(s_) for s_ in g.outputs]
                iw = [L.w.index(s_) for s_ in g.inputs]
                Tg = T[rows][..., iz, :][..., iw]
                b = self._bmag[gi]
                if Tg.shape[-1] == 1 and Tg.shape[-2] == 1:
                    sig = np.abs(Tg[..., 0, 0]) / b
                else:
                    sig = np.linalg.svd(Tg, compute_uv=False)[..., 0] / b
                vmax = sig.max(axis=1)
                if grad:
                    self._gain_pieces(g, sig, Tg, Lz, R, iz, iw, b, dK, N, rows, levels, band,
                                      max_peaks, pieces)
            else:
                sub = tuple(m[rows] for m in cl)
                vmax = self._step_values(x, gi, mis[0], sub)
                if grad:
                    lvl = (levels.get("level", {}).get(g.role, -np.inf) if levels.get("argmax")
                           else levels.get(g.role))
                    if lvl is not None:
                        for j, r in enumerate(rows):
                            near = vmax[j] >= band * lvl
                            if levels.get("argmax") or near:
                                gx = (self._step_grad_rows(x, gi, r, vmax[j]) if near else np.zeros(x.size))
                                pieces.append((g.role, float(vmax[j]), gx))
            off = 0
            for mi in mis:
                n = self.S_rows[mi].size
                values[(gi, mi)] = vmax[off:off + n]
                off += n
        return self._finish(x, stable, absc, values, pieces)

    def _finish(self, x, stable, absc, values, pieces):
        """The :class:`_Eval` of set values: largest hard and soft gamma (inf when unstable)."""
        hard = max((float(np.max(values[e])) for e in values if self.goals[e[0]].role == "hard"),
                   default=-np.inf)
        soft = max((float(np.max(values[e])) for e in values if self.goals[e[0]].role == "soft"),
                   default=-np.inf)
        if not stable:
            hard = soft = np.inf if np.isfinite(hard) or np.isfinite(soft) else -np.inf
        return _Eval(x=x, stable=stable, abscissa=absc, values=values, hard=hard, soft=soft,
                     pieces=pieces)

    def _step_grad_rows(self, x, gi, row, v0):
        """:meth:`_step_grad_at` for one row of the stacked samples."""
        return self._step_grad_at(x, gi, 0, tuple(m[row:row + 1] for m in self.S_P), v0)

    def block_mats_batch(self, X):
        """Block matrices for a batch of parameter vectors ``X`` (rows), shape ``(n, 1, ...)``."""
        if not hasattr(self, "_affine"):
            self._setup_affine_blocks()
        if self._affine:
            TH = np.array([self.param.theta(x) for x in X])
            return tuple((k[None] + np.tensordot(TH, t, axes=1))[:, None] for k, t in zip(self._K0, self._Kt))
        mats = [self.block_mats(x) for x in X]
        return tuple(np.stack([m[k] for m in mats])[:, None] for k in range(4))

    def abscissae_perturbed(self, x, hs):
        """Abscissae of every active sample for ``x + h_j e_j``, shape ``(n, rows)``."""
        X = x[None, :] + np.diag(hs)
        Kb = self.block_mats_batch(X)
        if self._stack_ok:
            A = self.loops[0].closed_loop_matrices(self.S_P, Kb)[0]
            return np.max(np.linalg.eigvals(A).real, axis=-1)
        out = []
        for mi, L in enumerate(self.loops):
            A = L.closed_loop_matrices(self.data[mi].P, Kb)[0]
            out.append(np.max(np.linalg.eigvals(A).real, axis=-1))
        return np.concatenate(out, axis=1)

    def abscissae_all(self, x):
        """Spectral abscissa of every active sample of every model (one batched eigenvalue call)."""
        if self._stack_ok:
            A = self.loops[0].closed_loop_matrices(self.S_P, self.block_mats(x))[0]
            return np.max(np.linalg.eigvals(A).real, axis=-1)
        return np.concatenate(self.abscissae(x))

    def evaluate(self, x, grad=False, levels=None, band=0.7, max_peaks=4):
        """Set values of every goal entry; with ``grad`` also the linearisation pieces.

        Pieces are the local maxima over frequency (per sample) with a value of
        at least ``band * levels[role]`` (``levels``: the current level of the
        hard and of the soft goals; a missing role gets no pieces).
        """
        levels = levels or {}
        if self._stack_ok:
            return self._evaluate_stacked(np.asarray(x, float), grad, levels, band, max_peaks)
        x = np.asarray(x, float)
        params = self._block_params(x)
        omega = self.omega
        values, pieces = {}, []
        absc = -np.inf
        cls = []
        Km = self.block_mats(x)
        for mi, L in enumerate(self.loops):
            cl = L.closed_loop_matrices(self.data[mi].P, Km)
            cls.append(cl)
            a = float(np.max(np.linalg.eigvals(cl[0]).real))
            absc = max(absc, a)
        stable = absc < -self.min_decay
        if grad:
            K, dK = self.loops[0].block_freqresp(params, omega, derivatives=True)
        else:
            K = self.loops[0].block_freqresp(params, omega)
        N = self.param.N
        for mi, L in enumerate(self.loops):
            d = self.data[mi]
            gis = [gi for gi, m in self.entries if m == mi]
            if not gis:
                continue
            need_freq = any(isinstance(self.goals[gi], Gain) for gi in gis)
            if need_freq:
                PvuK = d.Pvu @ K                                      # (ns, nw, nv, nv)
                Mv = np.eye(L.nv) - PvuK
                X = np.linalg.solve(Mv, np.concatenate([d.Pvw, d.Pvu], axis=-1))
                R, Y = X[..., :L.nw], X[..., L.nw:]
                PzuK = d.Pzu @ K
                T = d.Pzw + PzuK @ R
                if grad:
                    Lz = d.Pzu + PzuK @ Y                             # P_zu (I - K P_vu)^-1
            for gi in gis:
                g = self.goals[gi]
                if isinstance(g, Gain):
                    iz = [L.z.index(s) for s in g.outputs]
                    iw = [L.w.index(s) for s in g.inputs]
                    Tg = T[..., iz, :][..., iw]                        # (ns, nw, nzg, nwg)
                    b = self._bmag[gi]
                    siso = Tg.shape[-1] == 1 and Tg.shape[-2] == 1
                    if siso:
                        sig = np.abs(Tg[..., 0, 0]) / b
                    else:
                        sig = np.linalg.svd(Tg, compute_uv=False)[..., 0] / b
                    values[(gi, mi)] = sig.max(axis=1)
                    level = levels.get(g.role)
                    if grad and levels.get("argmax"):
                        ks_all = np.argmax(sig, axis=1)
                        sl = np.arange(sig.shape[0])
                        Lk = Lz[sl, ks_all][:, iz, :]
                        Rk = R[sl, ks_all][:, :, iw]
                        Tk = Tg[sl, ks_all]
                        if siso:
                            ph = np.conj(Tk[:, 0, 0]) / np.maximum(np.abs(Tk[:, 0, 0]), 1e-300)
                            a_vec = Lk[:, 0, :] * ph[:, None]
                            b_vec = Rk[:, :, 0]
                        else:
                            U, S, Vh = np.linalg.svd(Tk)
                            a_vec = np.einsum("pz,pzu->pu", np.conj(U[:, :, 0]), Lk)
                            b_vec = np.einsum("pvw,pw->pv", Rk, np.conj(Vh[:, 0, :]))
                        dKk = dK[:, ks_all]                            # (nth, ns, nu, nv)
                        gth = np.real(np.einsum("pu,kpuv,pv->kp", a_vec, dKk, b_vec)) / b[ks_all]
                        gx = N.T @ gth
                        for j in range(sig.shape[0]):
                            pieces.append((g.role, float(sig[j, ks_all[j]]), gx[:, j]))
                    elif grad and level is not None:
                        cut = band * level
                        left = np.concatenate([np.full((sig.shape[0], 1), -np.inf), sig[:, :-1]], 1)
                        right = np.concatenate([sig[:, 1:], np.full((sig.shape[0], 1), -np.inf)], 1)
                        peak = (sig >= left) & (sig >= right) & (sig >= cut)
                        for s in range(sig.shape[0]):
                            ks = np.flatnonzero(peak[s])
                            if ks.size == 0:
                                continue
                            ks = ks[np.argsort(sig[s, ks])[::-1][:max_peaks]]
                            # the neighbours too: the grid maximum jumps between them
                            ks = np.unique(np.clip(np.concatenate([ks - 1, ks, ks + 1]), 0, sig.shape[1] - 1))
                            gx = _peak_gradients(Lz[s, ks][:, iz, :], R[s, ks][:, :, iw], Tg[s, ks],
                                                 dK[:, ks], b[ks], N, siso)   # (nx, np)
                            for j, k in enumerate(ks):
                                pieces.append((g.role, float(sig[s, k]), gx[:, j]))
                else:
                    v = self._step_values(x, gi, mi, cls[mi])
                    values[(gi, mi)] = v
                    level = levels.get(g.role)
                    if grad and levels.get("argmax"):
                        lvl = levels.get("level", {}).get(g.role, -np.inf)
                        for s in range(v.size):
                            gx = (self._step_grad(x, gi, mi, s, v[s]) if v[s] >= band * lvl
                                  else np.zeros(x.size))      # far from active: gradient unused
                            pieces.append((g.role, float(v[s]), gx))
                    elif grad and level is not None:
                        for s in np.flatnonzero(v >= band * level):
                            gx = self._step_grad(x, gi, mi, s, v[s])
                            pieces.append((g.role, float(v[s]), gx))
        return self._finish(x, stable, absc, values, pieces)

    def _step_grad(self, x, gi, mi, s, v0):
        """:meth:`_step_grad_at` for sample ``s`` of model ``mi``."""
        return self._step_grad_at(x, gi, mi, tuple(m[s:s + 1] for m in self.data[mi].P), v0)

    def _step_grad_at(self, x, gi, mi, Pm, v0):
        """Forward-difference gradient of one sample's step-tracking gamma (batched over x_j);
        ``Pm`` is that sample's plant matrices on loop ``mi``, ``v0`` its value at ``x``."""
        L = self.loops[mi]
        hs = self.fd_step * np.maximum(1.0, np.abs(x))
        cl = L.closed_loop_matrices(Pm, self.block_mats_batch(x[None, :] + np.diag(hs)))
        cl = tuple(m[:, 0] for m in cl)
        vals = self._step_values(x, gi, mi, cl)
        with np.errstate(invalid="ignore"):
            g = (vals - v0) / hs
        return np.where(np.isfinite(g), g, 0.0)

    # --- exact values --------------------------------------------------------------------------
    def exact(self, x, gi, mi, deltas, tol=1e-10):
        """Exact gamma and peak frequency of goal ``gi`` on model ``mi`` at each delta."""
        L = self.loops[mi]
        g = self.goals[gi]
        Pm = L.matrices_batch(deltas)
        A, B, C, D = self.closed_loops(x, mi, Pm)
        iw = [L.w.index(s) for s in g.inputs]
        iz = [L.z.index(s) for s in g.outputs]
        out = []
        for s in range(A.shape[0]):
            T = (A[s], B[s][:, iw], C[s][iz], D[s][np.ix_(iz, iw)])
            out.append(g.gamma(T, tol=tol) if isinstance(g, Gain) else g.gamma(T))
        return out

    def sample_values(self, x, mi, deltas, only=None):
        """Set values of every goal on model ``mi`` for an arbitrary batch of deltas (no caching).

        ``only``: a goal index (just that goal) or ``"abscissa"`` (no goals).
        """
        if only == "abscissa":
            Pm = self.loops[mi].matrices_batch(deltas)
            A = self.closed_loops(x, mi, Pm)[0]
            return {}, np.max(np.linalg.eigvals(A).real, axis=-1)
        saved = self.data[mi]
        tmp = _ModelData(self.loops[mi], deltas, self.omega)
        self.data[mi] = tmp
        try:
            params = self._block_params(x)
            L = self.loops[mi]
            cl = L.closed_loop_matrices(tmp.P, self.block_mats(x))
            absc = np.max(np.linalg.eigvals(cl[0]).real, axis=-1)
            K = L.block_freqresp(params, self.omega)
            res = {}
            gis = [gi for gi, m in self.entries if m == mi and (only is None or gi == only)]
            if any(isinstance(self.goals[gi], Gain) for gi in gis):
                X = np.linalg.solve(np.eye(L.nv) - tmp.Pvu @ K, tmp.Pvw)
                T = tmp.Pzw + tmp.Pzu @ K @ X
            for gi in gis:
                g = self.goals[gi]
                if isinstance(g, Gain):
                    iz = [L.z.index(s) for s in g.outputs]
                    iw = [L.w.index(s) for s in g.inputs]
                    Tg = T[..., iz, :][..., iw]
                    sig = np.linalg.svd(Tg, compute_uv=False)[..., 0] / self._bmag[gi]
                    res[gi] = sig.max(axis=1)
                else:
                    res[gi] = self._step_values(x, gi, mi, cl)
            return res, absc
        finally:
            self.data[mi] = saved


# ----------------------------------------------------------------------------------------------
# local optimisation of one start
# ----------------------------------------------------------------------------------------------

@dataclass
class StartResult:
    """Outcome of one (random) start."""

    index: int
    x: np.ndarray
    status: str                  # "ok", "unstabilisable"
    hard: float
    soft: float
    hard_target: float
    iterations: int
    abscissa: float
    history: list
    message: str = ""

    @property
    def objective(self):
        """Sort key: (hard excess over target, soft or hard)."""
        if self.status != "ok":
            return (np.inf, np.inf)
        h = self.hard if np.isfinite(self.hard) else -np.inf
        s = self.soft if np.isfinite(self.soft) else h
        return (max(h - max(self.hard_target, 1.0), 0.0), s)


def _peak_gradients(Lk, Rk, Tk, dKk, bk, N, siso):
    """Gradients of the largest singular values at a set of peaks, w.r.t. the free parameters.

    ``Lk`` (p, nz, nu) and ``Rk`` (p, nv, nw) are the closed-loop factors on either side
    of the controller, ``Tk`` (p, nz, nw) the goal transfer at the peaks, ``dKk``
    (k, p, nu, nv) the controller derivatives per parameter, ``bk`` (p,) the bound
    magnitudes and ``N`` maps parameters to free variables.  Returns (nx, p).
    """
    if siso:
        ph = np.conj(Tk[:, 0, 0]) / np.maximum(np.abs(Tk[:, 0, 0]), 1e-300)
        a_vec = Lk[:, 0, :] * ph[:, None]
        b_vec = Rk[:, :, 0]
    else:
        U, _, Vh = np.linalg.svd(Tk)
        a_vec = np.einsum("pz,pzu->pu", np.conj(U[:, :, 0]), Lk)
        b_vec = np.einsum("pvw,pw->pv", Rk, np.conj(Vh[:, 0, :]))
    gth = np.real(np.einsum("pu,kpuv,pv->kp", a_vec, dKk, b_vec)) / bk
    return N.T @ gth


def _stabilise(ev: Evaluator, x0, min_decay, margin=1e-3, max_iter=2000):
    """Minimise the largest closed-loop real part until it is below ``-(min_decay + margin)``."""
    target = -(min_decay + margin)

    def f(x):
        return float(max(np.max(a) for a in ev.abscissae(x)))

    a0 = f(x0)
    if a0 < target:
        return x0, a0, True

    class _Done(Exception):
        pass

    best = {"x": x0, "a": a0}

    def fun(x):
        a = f(x)
        if a < best["a"]:
            best.update(x=x.copy(), a=a)
        if a < target:
            raise _Done
        return a

    step = np.maximum(np.abs(x0), 1.0) * 0.5
    simplex = np.vstack([x0] + [x0 + np.eye(x0.size)[i] * step[i] for i in range(x0.size)])
    try:
        for _ in range(3):
            so.minimize(fun, best["x"], method="Nelder-Mead",
                        options={"maxfev": max_iter, "initial_simplex": simplex, "xatol": 1e-10,
                                 "fatol": 1e-12})
            simplex = np.vstack([best["x"]] + [best["x"] + np.eye(x0.size)[i] * step[i] * 0.3
                                               for i in range(x0.size)])
    except _Done:
        pass
    return best["x"], best["a"], best["a"] < target


def _lp_step(pieces_obj, pieces_con, bound, n, radius, mu=10.0):
    """Solve the trust-region LP; returns (d, predicted model value) or (None, None)."""
    rows, rhs = [], []
    nvar = n + 2  # d, t, slack
    for v, gx in pieces_obj:
        rows.append(np.r_[gx, -1.0, 0.0])
        rhs.append(-v)
    for v, gx in pieces_con:
        rows.append(np.r_[gx, 0.0, -1.0])
        rhs.append(bound - v)
    if not rows:
        return None, None
    c = np.zeros(nvar)
    c[n] = 1.0 if pieces_obj else 0.0
    c[n + 1] = mu if pieces_con else 0.0
    bounds = [(-r, r) for r in radius] + [(None, None) if pieces_obj else (0, 0),
                                          (0, None) if pieces_con else (0, 0)]
    res = so.linprog(c, A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds,
                     method="highs-ds", options={"presolve": False})
    if res.status != 0:
        return None, None
    d = res.x[:n]
    model = (res.x[n] if pieces_obj else 0.0) + (mu * res.x[n + 1] if pieces_con else 0.0)
    return d, float(model)


def _merit(e: _Eval, phase, hb, mu=10.0):
    if not e.stable:
        return np.inf
    if phase == "A":
        return e.hard
    soft = e.soft if np.isfinite(e.soft) else 0.0
    hard_excess = max(e.hard - hb, 0.0) if np.isfinite(e.hard) else 0.0
    return soft + mu * hard_excess


def _phase_pieces(e: _Eval, phase):
    if phase == "A":
        return [(v, g) for r, v, g in e.pieces if r == "hard"], []
    return ([(v, g) for r, v, g in e.pieces if r == "soft"],
            [(v, g) for r, v, g in e.pieces if r == "hard"])


def _optimise(ev: Evaluator, x, opts, history):
    """Trust-region LP iterations from a stabilised ``x``; returns (x, eval, iterations, hb)."""
    has_hard = any(g.role == "hard" for g in ev.goals)
    has_soft = any(g.role == "soft" for g in ev.goals)
    it = 0
    hb = 1.0
    phase = "A" if has_hard else "B"
    e = ev.evaluate(x)
    radius0 = opts["trust_radius"]
    rel = lambda x: np.maximum(np.abs(x), opts["trust_floor"])
    delta = radius0
    stall = 0
    while it < opts["max_iter"]:
        it += 1
        if phase == "A":
            levels = {"hard": max(e.hard, 1e-12)}
        else:
            levels = {"soft": max(e.soft, 1e-12), "hard": hb}
        e = ev.evaluate(x, grad=True, levels=levels, band=opts["band"])
        pieces_obj, pieces_con = _phase_pieces(e, phase)
        phi = _merit(e, phase, hb)
        d, model = _lp_step(pieces_obj, pieces_con, hb, x.size, delta * rel(x))
        if d is None:
            break
        pred = phi - model
        if pred <= opts["ftol"] * max(abs(phi), 1e-12):
            # converged for this phase
            if phase == "A" and has_soft:
                hb = max(1.0, e.hard)
                phase = "B"
                delta = radius0
                continue
            break
        xn = x + d
        en = ev.evaluate(xn)
        phin = _merit(en, phase, hb)
        rho = (phi - phin) / pred if np.isfinite(phin) else -np.inf
        if rho >= opts["accept"]:
            x, e = xn, en
            history.append(float(phin))
            at_edge = np.max(np.abs(d) / (delta * rel(x - d))) > 0.9
            if rho > 0.75 and at_edge:
                delta = min(delta * 2.0, opts["trust_max"])
            stall = stall + 1 if (phi - phin) < opts["ftol"] * max(abs(phi), 1e-12) else 0
            if phase == "A" and has_soft and e.hard <= 1.0:
                phase, hb, delta = "B", 1.0, radius0
                stall = 0
            if stall >= 3:
                if phase == "A" and has_soft:
                    hb, phase, delta, stall = max(1.0, e.hard), "B", radius0, 0
                    continue
                break
        else:
            delta *= 0.3
            if delta < opts["trust_min"]:
                if phase == "A" and has_soft:
                    hb, phase, delta = max(1.0, e.hard), "B", radius0
                    continue
                break
    if phase == "A" and has_soft:
        hb = max(1.0, e.hard)
    return x, e, it, hb


def _abscissa_and_grad(ev: Evaluator, x, h=1e-7, active=0.3):
    """Per-sample spectral abscissae (all models) and their forward-difference gradients.

    Gradients are computed only when some abscissa is within ``active`` of the
    decay bound (otherwise the constraint is inactive and its gradient unused).
    """
    a0 = ev.abscissae_all(x)
    G = np.zeros((a0.size, x.size))
    if np.max(a0) < -ev.min_decay - active:
        return a0, G
    hs = h * np.maximum(1.0, np.abs(x))
    ap = ev.abscissae_perturbed(x, hs)          # (n, rows)
    G = ((ap - a0[None, :]) / hs[:, None]).T
    return a0, G


def _optimise_slsqp(ev: Evaluator, x, opts, history, phase, hb):
    """SLSQP on the epigraph form: min t s.t. gamma_i(x) <= t (objective role), hard <= hb."""
    obj_role = "hard" if phase == "A" else "soft"
    cache = {}

    def ev_at(z):
        key = z.tobytes()
        if key not in cache:
            xz = z[:-1]
            lv = {obj_role: float(z[-1]), "hard": hb if phase == "B" else float(z[-1])}
            e = ev.evaluate(xz, grad=True, levels={"argmax": True, "level": lv}, band=0.6)
            a, Ga = _abscissa_and_grad(ev, xz)
            cache.clear()
            cache[key] = (e, a, Ga)
        return cache[key]

    def cons(z):
        e, a, _ = ev_at(z)
        t = z[-1]
        c = [t - v for r, v, g in e.pieces if r == obj_role]
        if phase == "B":
            c += [hb - v for r, v, g in e.pieces if r == "hard"]
        c += list(-(a + ev.min_decay + opts["decay_margin"]))
        return np.array(c)

    def cons_jac(z):
        e, a, Ga = ev_at(z)
        rows = [np.r_[-g, 1.0] for r, v, g in e.pieces if r == obj_role]
        if phase == "B":
            rows += [np.r_[-g, 0.0] for r, v, g in e.pieces if r == "hard"]
        rows += [np.r_[-ga, 0.0] for ga in Ga]
        return np.array(rows)

    e0 = ev.evaluate(x)
    t0 = e0.hard if phase == "A" else e0.soft
    z0 = np.r_[x, t0]
    res = so.minimize(lambda z: z[-1], z0, jac=lambda z: np.r_[np.zeros(x.size), 1.0],
                      constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                      method="SLSQP", options={"maxiter": opts["slsqp_iter"], "ftol": opts["slsqp_ftol"]})
    xn = res.x[:-1]
    en = ev.evaluate(xn)
    if en.stable and _merit(en, phase, hb) <= _merit(e0, phase, hb):
        history.append(float(_merit(en, phase, hb)))
        return xn, en, int(res.nit)
    return x, e0, int(res.nit)


def _optimise_combined(ev: Evaluator, x, opts, history):
    """SLSQP (fast local convergence), then the trust-region LP iterations (robust finish)."""
    has_hard = any(g.role == "hard" for g in ev.goals)
    has_soft = any(g.role == "soft" for g in ev.goals)
    its = 0
    hb = 1.0
    if has_hard:
        x, e, it = _optimise_slsqp(ev, x, opts, history, "A", 1.0)
        its += it
        if has_soft:
            hb = max(1.0, e.hard)
            x, e, it = _optimise_slsqp(ev, x, opts, history, "B", hb * (1 + 1e-6))
            its += it
    else:
        x, e, it = _optimise_slsqp(ev, x, opts, history, "B", 1.0)
        its += it
    x, e, it, hb2 = _optimise(ev, x, opts, history)
    return x, e, its + it, hb2


def _refine_exact(ev: Evaluator, x, opts, history):
    """Optimise, then check the set values against exact norms; add the exact peaks and repeat."""
    total = 0
    for _ in range(opts["exact_rounds"]):
        x, e, it, hb = (_optimise_combined if opts["slsqp"] else _optimise)(ev, x, opts, history)
        total += it
        if not e.stable:
            break
        peaks, worst_mismatch = [], 0.0
        for (gi, mi), vals in e.values.items():
            if not isinstance(ev.goals[gi], Gain):
                continue
            d = ev.data[mi].deltas
            for (gam, w), v in zip(ev.exact(x, gi, mi, d), vals):
                mism = (gam - v) / max(gam, 1e-300)
                if mism > opts["exact_rtol"]:
                    peaks.append(w)          # only peaks the frequency set misses
                worst_mismatch = max(worst_mismatch, mism)
        added = ev.add_frequencies(peaks)
        if worst_mismatch <= opts["exact_rtol"] or not added:
            break
    e = ev.evaluate(x)
    return x, e, total, hb


def _run_start(ev: Evaluator, index, x0, opts, quick=False):
    """One start: stabilise, then optimise (``quick``: SLSQP on the frequency set only)."""
    history = []
    x, a, ok = _stabilise(ev, np.asarray(x0, float), opts["min_decay"], margin=opts["stabilise_margin"])
    if not ok:
        return StartResult(index, x, "unstabilisable", np.inf, np.inf, 1.0, 0, a, history,
                           f"could not stabilise every closed loop (spectral abscissa {a:.4g})"), ev.state()
    if quick:
        has_hard = any(g.role == "hard" for g in ev.goals)
        has_soft = any(g.role == "soft" for g in ev.goals)
        it, hb = 0, 1.0
        if has_hard:
            x, e, n = _optimise_slsqp(ev, x, opts, history, "A", 1.0)
            it += n
            hb = max(1.0, e.hard)
        if has_soft:
            x, e, n = _optimise_slsqp(ev, x, opts, history, "B", hb * (1 + 1e-6))
            it += n
        e = ev.evaluate(x)
        return StartResult(index, x, "ok", e.hard, e.soft, hb, it, e.abscissa, history), ev.state()
    x, e, it, hb = _refine_exact(ev, x, opts, history)
    return StartResult(index, x, "ok", e.hard, e.soft, hb, it, e.abscissa, history), ev.state()


def _run_start_job(args):
    ev, index, x0, opts = args
    return _run_start(ev, index, x0, opts, quick=True)


# ----------------------------------------------------------------------------------------------
# worst case over the uncertainty box
# ----------------------------------------------------------------------------------------------

def worst_case(ev: Evaluator, x, mi, n_random=16, n_local=2, seed=0, exact=True):
    """Worst case of every goal on model ``mi`` over ``[-1, 1]^p``, and the worst spectral abscissa.

    Multi-start local maximisation: vertices, the centre and ``n_random``
    uniform samples are screened, the ``n_local`` best of each goal are
    polished with bounded L-BFGS-B; the maximisers are re-evaluated exactly.

    Returns ``({goal index: (gamma, delta, peak_w)}, (abscissa, delta))``.
    """
    L = ev.loops[mi]
    p = L.n_parameters
    gis = [gi for gi, m in ev.entries if m == mi]
    if p == 0:
        out = {}
        for gi in gis:
            gam, w = ev.exact(x, gi, mi, np.zeros((1, 0)))[0]
            out[gi] = (gam, np.zeros(0), w)
        a = float(np.max(np.linalg.eigvals(ev.closed_loops(x, mi, L.matrices_batch(np.zeros((1, 0))))[0][0]).real))
        return out, (a, np.zeros(0))
    rng = np.random.default_rng(seed)
    cand = np.vstack([L.vertex_deltas(), np.zeros((1, p)), rng.uniform(-1, 1, (n_random, p))])
    vals, absc = ev.sample_values(x, mi, cand)

    def local_max(fun, starts):
        best_v, best_d = -np.inf, None
        for d0 in starts:
            res = so.minimize(lambda d: -fun(d), d0, method="L-BFGS-B", bounds=[(-1, 1)] * p,
                              options={"maxiter": 25, "eps": 1e-7})
            dd = np.clip(res.x, -1, 1)
            v = fun(dd)
            for dv, vv in ((d0, fun(d0)), (dd, v)):
                if vv > best_v:
                    best_v, best_d = vv, np.array(dv, float)
        return best_v, best_d

    out = {}
    for gi in gis:
        order = np.argsort(vals[gi])[::-1][:n_local]
        f = lambda d, gi=gi: float(ev.sample_values(x, mi, d[None], only=gi)[0][gi][0])
        v, d = local_max(f, cand[order])
        if exact:
            gam, w = ev.exact(x, gi, mi, d[None])[0]
        else:
            gam, w = v, np.nan
        out[gi] = (gam, d, w)
    order = np.argsort(absc)[::-1][:n_local]
    fa = lambda d: float(ev.sample_values(x, mi, d[None], only="abscissa")[1][0])
    a, da = local_max(fa, cand[order])
    return out, (a, da)


# ----------------------------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------------------------

@dataclass
class GoalReport:
    """Exact gammas of one goal on one model."""

    goal: str
    role: str
    model: int                    # 1-based
    gamma_nominal: float
    gamma_worst: float
    worst_delta: list
    worst_values: dict
    peak_frequency: float


@dataclass
class TuneResult:
    """What :func:`tune` returns (all gammas exact; worst cases over the uncertainty box)."""

    x: np.ndarray
    params: dict                  # block name -> free-parameter vector
    blocks: dict                  # block name -> control.StateSpace
    reports: list                 # GoalReport per goal and model
    max_hard: float
    max_soft: float
    hard_feasible: bool
    hard_target: float
    binding_hard: list            # names of the hard goals at the largest hard gamma
    stable: bool
    worst_abscissa: float
    iterations: int
    elapsed_s: float
    starts: list                  # StartResult per start (after the nominal-set stage)
    history: list                 # merit per accepted step of the returned design
    rounds: int                   # worst-case rounds of the uncertainty loop
    active_samples: list          # per model, the deltas of the final active set
    messages: list = field(default_factory=list)

    def gamma(self, goal: str, model: int | None = None, worst: bool = True) -> float:
        """Largest gamma of a goal (over its models, or of one 1-based model)."""
        vals = [(r.gamma_worst if worst else r.gamma_nominal) for r in self.reports
                if r.goal == goal and (model is None or r.model == model)]
        if not vals:
            raise KeyError(f"no goal {goal!r}" + (f" on model {model}" if model else ""))
        return max(vals)


DEFAULTS = dict(max_iter=40, trust_radius=0.3, trust_floor=0.05, trust_max=2.0, trust_min=1e-7,
                accept=0.05, ftol=1e-6, band=0.7, exact_rounds=3, exact_rtol=1e-5, min_decay=0.0,
                slsqp=True, decay_margin=1e-4, slsqp_iter=60, slsqp_ftol=1e-7,
                stabilise_margin=1e-3)


def tune(loops, goals, param, *, starts: int = 20, seed: int = 0, executor=None, progress: bool = True,
         min_decay: float = 0.0, uncertainty: bool = True, refine: int = 2, max_rounds: int = 8,
         wc_rtol: float = 2e-3, wc_random: int = 16, x0=None, omega=None, **options) -> TuneResult:
    """Tune the blocks of ``param`` against ``goals`` on the models ``loops``.

    Parameters
    ----------
    loops : list of LoopModel
        The models (numbered 1, 2, ... for the goals' ``models``); each may
        be uncertain.
    goals : list of Gain / StepTracking
    param : Parametrization
        The tunable blocks (the same block objects as in every LoopModel) and ties.
    starts : int
        Number of runs: the first from the blocks' initial values (or ``x0``),
        the others from seeded random points.
    seed : int
        Seed of the random starts and of the worst-case screening samples.
    executor : concurrent.futures.Executor, optional
        Runs the starts (``executor.map``); default: in this process.
    progress : bool
        Show a tqdm progress bar over the starts.
    min_decay : float
        Required closed-loop decay rate: every pole must have ``Re < -min_decay`` [1/s].
    uncertainty : bool
        Whether to run the worst-case loop over the uncertainty boxes.
    refine : int
        How many of the best starts (after the first, SLSQP-only stage on the
        initial samples) are polished (trust-region LP finish, exact peaks);
        the best polished design then goes through the worst-case loop.
    max_rounds : int
        Maximum number of worst-case rounds.
    wc_rtol : float
        Relative tolerance between the worst case over the box and the
        active-set value at which the loop stops.
    options
        Optimiser settings (see ``DEFAULTS``).

    Returns
    -------
    TuneResult
    """
    t0 = time.perf_counter()
    opts = dict(DEFAULTS, **options)
    opts["min_decay"] = float(min_decay)
    if starts < 1:
        raise ValueError(f"starts = {starts} must be at least 1")
    ev = Evaluator(loops, goals, param, omega=omega, min_decay=min_decay)
    ss = np.random.SeedSequence(seed)
    rngs = [np.random.default_rng(s) for s in ss.spawn(starts)]
    xs = [param.initial_x() if x0 is None else np.asarray(x0, float)]
    xs += [param.random_x(r) for r in rngs[1:]]
    jobs = [(ev, i, xs[i], opts) for i in range(starts)]
    if executor is None:
        it = map(_run_start_job, jobs)
    else:
        it = executor.map(_run_start_job, jobs)
    bar = tqdm(total=starts, desc="tune: starts", disable=not progress) if tqdm else None
    results, states = [], []
    for r, st in it:
        results.append(r)
        states.append(st)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    # merge the frequency sets found by the starts (deterministic: in start order)
    for st in states:
        ev.add_frequencies(st["omega"])
    ok = [r for r in results if r.status == "ok"]
    messages = [f"start {r.index}: {r.message}" for r in results if r.status != "ok"]
    if not ok:
        raise RuntimeError("no start could be stabilised: " + "; ".join(messages))
    ok.sort(key=lambda r: (r.objective, r.index))
    total_iter = sum(r.iterations for r in results)
    # the best starts are polished: trust-region LP finish and exact peak frequencies
    polished = []
    for r in ok[:max(1, refine)]:
        p, st = _run_start(ev, r.index, r.x, opts)
        ev.add_frequencies(st["omega"])
        total_iter += p.iterations
        if p.status == "ok":
            polished.append((p, list(r.history) + p.history))
    polished.sort(key=lambda t: (t[0].objective, t[0].index))
    cands = [(p.x.copy(), h, p.hard_target) for p, h in polished]
    rounds = 0
    uncertain = uncertainty and any(L.n_parameters for L in ev.loops)
    wc = None
    while True:
        # evaluate the best candidate over the boxes
        best_x = cands[0][0]
        if not uncertain or rounds >= max_rounds:
            break
        rounds += 1
        e = ev.evaluate(best_x)
        offenders = 0
        for mi, L in enumerate(ev.loops):
            if L.n_parameters == 0:
                continue
            res, (a, da) = worst_case(ev, best_x, mi, n_random=wc_random, seed=seed + 7919 * rounds)
            added = []
            for gi, (gam, d, w) in res.items():
                cur = float(np.max(e.values[(gi, mi)]))
                if gam > cur * (1 + wc_rtol) + 1e-12:
                    added.append(d)
            if a >= -min_decay:
                added.append(da)
            # de-duplicate against the active set
            for d in added:
                if np.min(np.max(np.abs(ev.data[mi].deltas - d), axis=1)) > 1e-6:
                    ev.add_samples(mi, d)
                    offenders += 1
        if offenders == 0:
            break
        new = []
        for xc, hist, _ in cands[:1]:        # the best design is re-tuned on the enlarged set
            r, st = _run_start(ev, -1, xc, opts)
            ev.add_frequencies(st["omega"])
            total_iter += r.iterations
            if r.status == "ok":
                new.append((r, hist + r.history))
        if not new:
            break
        new.sort(key=lambda t: (t[0].objective,))
        cands = [(r.x.copy(), h, r.hard_target) for r, h in new]
    best_x, best_hist, hard_target = cands[0]
    result = _report(ev, best_x, param, min_decay, seed, wc_random)
    if not result["hard_feasible"]:
        messages.append(f"the hard goals cannot all be met: largest hard gamma {result['max_hard']:.4f} "
                        f"(binding: {', '.join(result['binding_hard'])}); the soft goals were minimised "
                        f"with the hard goals held at that level")
    if not result["stable"]:
        messages.append(f"the worst case over the box violates the decay constraint "
                        f"(spectral abscissa {result['worst_abscissa']:.4g} >= {-min_decay:.4g})")
    result.update(iterations=total_iter, elapsed_s=time.perf_counter() - t0, starts=results,
                  history=best_hist, rounds=rounds, messages=messages,
                  active_samples=[d.deltas.copy() for d in ev.data], hard_target=hard_target)
    return TuneResult(**result)


def _report(ev, x, param, min_decay, seed, wc_random):
    reports = []
    worst_a = -np.inf
    for mi, L in enumerate(ev.loops):
        gis = [gi for gi, m in ev.entries if m == mi]
        nominal = {gi: ev.exact(x, gi, mi, np.zeros((1, L.n_parameters)))[0] for gi in gis}
        if L.n_parameters:
            res, (a, da) = worst_case(ev, x, mi, n_random=wc_random, seed=seed + 104729)
            # the active samples are candidates for the worst case too
            for gi in gis:
                exact_set = ev.exact(x, gi, mi, ev.data[mi].deltas)
                k = int(np.argmax([g for g, _ in exact_set]))
                if exact_set[k][0] > res[gi][0]:
                    res[gi] = (exact_set[k][0], ev.data[mi].deltas[k], exact_set[k][1])
        else:
            res = {gi: (nominal[gi][0], np.zeros(0), nominal[gi][1]) for gi in gis}
            a = float(np.max(np.linalg.eigvals(ev.closed_loops(x, mi, L.matrices_batch(np.zeros((1, 0))))[0][0]).real))
        worst_a = max(worst_a, a)
        for gi in gis:
            g = ev.goals[gi]
            gam, d, w = res[gi]
            gam = max(gam, nominal[gi][0])
            if nominal[gi][0] >= res[gi][0]:
                d, w = np.zeros(L.n_parameters), nominal[gi][1]
            reports.append(GoalReport(goal=g.name, role=g.role, model=mi + 1,
                                      gamma_nominal=float(nominal[gi][0]), gamma_worst=float(gam),
                                      worst_delta=[float(v) for v in d],
                                      worst_values=L.values_of(d) if L.n_parameters else {},
                                      peak_frequency=float(w)))
    hard = [r for r in reports if r.role == "hard"]
    soft = [r for r in reports if r.role == "soft"]
    max_hard = max((r.gamma_worst for r in hard), default=float("nan"))
    max_soft = max((r.gamma_worst for r in soft), default=float("nan"))
    binding = sorted({r.goal for r in hard if r.gamma_worst >= max_hard * (1 - 1e-3)}) if hard else []
    return dict(x=np.asarray(x, float), params=param.values(x), blocks=param.systems(x),
                reports=reports, max_hard=float(max_hard), max_soft=float(max_soft),
                hard_feasible=bool(not hard or max_hard <= 1.0 + 1e-9), binding_hard=binding,
                stable=bool(worst_a < -min_decay), worst_abscissa=float(worst_a))


def evaluate(loops, goals, param, x, *, seed: int = 0, min_decay: float = 0.0, wc_random: int = 16,
             omega=None) -> dict:
    """Exact gammas of a fixed design ``x``: nominal and worst case over the boxes.

    Returns a dict with ``reports`` (GoalReport per goal and model),
    ``max_hard``, ``max_soft``, ``hard_feasible``, ``binding_hard``,
    ``stable``, ``worst_abscissa``, ``params`` and ``blocks``.
    """
    ev = Evaluator(loops, goals, param, omega=omega, min_decay=min_decay)
    return _report(ev, np.asarray(x, float), param, min_decay, seed, wc_random)
