"""Control systems with analysis points and tunable blocks pulled out.

A :class:`LoopModel` is built like ``control.interconnect``: a list of fixed
named systems (plants, actuators, summing junctions -- at most one of them
uncertain), the tunable blocks (which signals they read and write), the
analysis inputs (exogenous signals such as ``r``, ``d_i``, ``d_o``) and the
analysis outputs (measured signals).  It keeps the *open-loop*
interconnection ``P`` with

    inputs  [w; u_b]   (analysis inputs, then the block outputs),
    outputs [z; v_b]   (analysis outputs, then the block inputs),

so that with the blocks ``u_b = K v_b`` (``K`` block diagonal) every
closed-loop transfer is the lower linear fractional transformation

    T_zw = P_zw + P_zu K (I - P_vu K)^-1 P_vw .

An uncertain system (an object with ``nominal``, ``n_parameters`` and
``at_delta(delta)``, e.g. :class:`ghame_lib.uncertainty.UncertainSS`) makes
``P`` depend on normalised deviations ``delta`` in ``[-1, 1]^p``; ``P(delta)`` is
found by probing and checked to be affine, so that its matrices are cheap to
evaluate for any sample.
"""

from __future__ import annotations

import control as ct
import numpy as np

from ghame_lib.robust.affine import AffineMatrices
from ghame_lib.robust.hinf import check_system


def _is_uncertain(sys) -> bool:
    return hasattr(sys, "at_delta") and hasattr(sys, "n_parameters") and hasattr(sys, "nominal")


def _mats(sys):
    s = ct.ss(sys)
    return (np.asarray(s.A, float).reshape(s.nstates, s.nstates),
            np.asarray(s.B, float).reshape(s.nstates, s.ninputs),
            np.asarray(s.C, float).reshape(s.noutputs, s.nstates),
            np.asarray(s.D, float).reshape(s.noutputs, s.ninputs))


class LoopModel:
    """An interconnection with analysis points and tunable blocks pulled out.

    Parameters
    ----------
    systems : list
        Fixed named systems (StateSpace/TransferFunction); at most one may be
        uncertain (see the module docstring).
    blocks : list of Block
        Tunable blocks (:mod:`ghame_lib.robust.blocks`); their ``inputs`` and
        ``outputs`` are signal names of the interconnection.
    analysis_inputs, analysis_outputs : list of str
        Signal names; an analysis input is an exogenous signal (it may also
        feed a block directly), an analysis output any signal produced by a
        system.
    name : str
        Name of the loop (used in reports and messages).
    affine_rtol : float
        Accepted mismatch, relative to the largest nominal matrix entry, when the
        interconnection probed from the uncertain system is checked to be affine in
        ``delta``; a larger one raises ``ValueError``.
    """

    def __init__(self, systems, blocks, analysis_inputs, analysis_outputs, name: str = "loop",
                 affine_rtol: float = 1e-8):
        self.name = name
        self.blocks = list(blocks)
        self.w = [analysis_inputs] if isinstance(analysis_inputs, str) else list(analysis_inputs)
        self.z = [analysis_outputs] if isinstance(analysis_outputs, str) else list(analysis_outputs)
        self.u_names = [s for b in self.blocks for s in b.outputs]
        self.v_names = [s for b in self.blocks for s in b.inputs]
        unc = [s for s in systems if _is_uncertain(s)]
        if len(unc) > 1:
            raise ValueError("a LoopModel may hold at most one uncertain system")
        self.uncertain = unc[0] if unc else None
        self._fixed = [s for s in systems if not _is_uncertain(s)]
        self.n_parameters = int(self.uncertain.n_parameters) if self.uncertain else 0
        self.parameter_names = list(getattr(self.uncertain, "names", [])) if self.uncertain else []
        self._check_systems()
        self._affine = AffineMatrices.probe(self._build, self.n_parameters)
        bad = [k for k, m in zip("ABCD", self._affine.m0) if not np.all(np.isfinite(m))]
        bad += [f"d{k}/d(delta)" for k, m in zip("ABCD", self._affine.stack) if not np.all(np.isfinite(m))]
        if bad:
            raise ValueError(f"loop {name!r}: the interconnection's {', '.join(bad)} hold non-finite entries "
                             f"(inf or NaN; check the uncertain system's matrices over [-1, 1]^p)")
        self.state_names = self._state_names
        if self.n_parameters:
            scale = max(np.abs(m).max(initial=1.0) for m in self._affine.m0)
            try:
                self._affine.check(self._build, [np.linspace(-0.9, 0.7, self.n_parameters)],
                                   rtol=affine_rtol, scale=scale, what="the interconnection")
            except ValueError as exc:
                raise ValueError(f"{exc}; an algebraic loop through the uncertain system?") from None
        self.nw, self.nz = len(self.w), len(self.z)
        self.nu, self.nv = len(self.u_names), len(self.v_names)
        # block-diagonal layout of K (rows u, cols v)
        self.u_slices, self.v_slices = [], []
        iu = iv = 0
        for b in self.blocks:
            self.u_slices.append(slice(iu, iu + len(b.outputs)))
            self.v_slices.append(slice(iv, iv + len(b.inputs)))
            iu += len(b.outputs)
            iv += len(b.inputs)

    def __getstate__(self):
        """Picklable state for process executors: the python-control systems are dropped
        (everything the numerics need is in the stored matrices); ``values_of`` then
        returns ``{}``."""
        st = dict(self.__dict__)
        st["_fixed"] = None
        if st.get("uncertain") is not None:
            st["uncertain"] = None
            st["_dropped_uncertain"] = True
        return st

    # --- construction -------------------------------------------------------
    def _check_systems(self):
        """Refuse what the tuner cannot treat: discrete-time or non-finite systems, analysis inputs
        that feed nothing (a misspelt name would give a zero transfer) and system inputs that nothing
        drives (they would be silently zero)."""
        systems = self._fixed + ([self.uncertain.nominal] if self.uncertain is not None else [])
        produced, consumed = set(), set()
        for s in systems:
            label = getattr(s, "name", None) or type(s).__name__
            check_system(s, f"loop {self.name!r}: system {label!r}")
            ss_ = ct.ss(s)
            produced.update(ss_.output_labels)
            consumed.update((label, i) for i in ss_.input_labels)
        inputs = {i for _, i in consumed}
        driven = produced | set(self.w) | set(self.u_names)
        for label, i in sorted(consumed):
            if i not in driven:
                raise ValueError(f"loop {self.name!r}: input {i!r} of system {label!r} is driven by nothing "
                                 f"(no system output, analysis input or block output has that name)")
        for w in self.w:
            if w not in inputs and w not in self.v_names:
                raise ValueError(f"loop {self.name!r}: analysis input {w!r} feeds no system input and no "
                                 f"block input")

    def _build(self, delta):
        systems = list(self._fixed)
        if self.uncertain is not None:
            systems.append(self.uncertain.at_delta(delta))
        ext = self.w + self.u_names
        produced, consumed = set(), set()
        for s in systems:
            produced.update(ct.ss(s).output_labels)
            consumed.update(ct.ss(s).input_labels)
        want = self.z + self.v_names
        for s in want:
            if s not in produced and s not in ext:
                raise ValueError(f"signal {s!r} is neither produced by a system nor an analysis input")
        outs = [s for s in dict.fromkeys(want) if s in produced]
        used = [s for s in ext if s in consumed]
        g = ct.interconnect(systems, inputs=used, outputs=outs, check_unused=False)
        A, B1, C0, D1 = _mats(g)
        # inputs that feed only blocks (or nothing) get zero columns
        B = np.zeros((A.shape[0], len(ext)))
        D0 = np.zeros((len(outs), len(ext)))
        for j, s in enumerate(used):
            B[:, ext.index(s)] = B1[:, j]
            D0[:, ext.index(s)] = D1[:, j]
        rows_C, rows_D = [], []
        for s in want:
            if s in produced:
                i = outs.index(s)
                rows_C.append(C0[i])
                rows_D.append(D0[i])
            else:
                rows_C.append(np.zeros(A.shape[0]))
                rows_D.append(np.eye(len(ext))[ext.index(s)])
        self._state_names = list(g.state_labels)
        return A, B, np.array(rows_C).reshape(len(want), A.shape[0]), np.array(rows_D)

    # --- open loop ----------------------------------------------------------
    def matrices(self, delta=None):
        """``(A, B, C, D)`` of the open loop ``P`` at normalised deviations ``delta``."""
        if delta is None or self.n_parameters == 0:
            return tuple(m.copy() for m in self._affine.m0)
        return self._affine.at(delta)

    def matrices_batch(self, deltas):
        """Stacked open-loop matrices for deltas of shape ``(ns, p)``."""
        return self._affine.batch(deltas)

    def vertex_deltas(self) -> np.ndarray:
        import itertools
        return np.array(list(itertools.product((-1.0, 1.0), repeat=self.n_parameters))).reshape(
            -1, self.n_parameters)

    def values_of(self, delta) -> dict:
        """Actual parameter values of a ``delta`` (needs the uncertain system's ``values_of``)."""
        if self.uncertain is None or not hasattr(self.uncertain, "values_of"):
            return {}
        return self.uncertain.values_of(np.asarray(delta, float))

    # --- blocks -------------------------------------------------------------
    def block_matrices(self, params):
        """Block-diagonal ``(Ak, Bk, Ck, Dk)`` mapping ``v_b -> u_b``; ``params`` per block."""
        return self.assemble_blocks([b.ss(p) for b, p in zip(self.blocks, params)])

    def assemble_blocks(self, mats):
        """Block-diagonal ``(Ak, Bk, Ck, Dk)`` in this loop's layout from each block's ``(A, B, C, D)``.

        Parameters
        ----------
        mats : list of tuple of ndarray
            One state-space quadruple per block, in the order of ``blocks``.
        """
        nk = sum(m[0].shape[0] for m in mats)
        Ak = np.zeros((nk, nk))
        Bk = np.zeros((nk, self.nv))
        Ck = np.zeros((self.nu, nk))
        Dk = np.zeros((self.nu, self.nv))
        ik = 0
        for m, su, sv in zip(mats, self.u_slices, self.v_slices):
            n = m[0].shape[0]
            Ak[ik:ik + n, ik:ik + n] = m[0]
            Bk[ik:ik + n, sv] = m[1]
            Ck[su, ik:ik + n] = m[2]
            Dk[su, sv] = m[3]
            ik += n
        return Ak, Bk, Ck, Dk

    def block_freqresp(self, params, omega, derivatives: bool = False):
        """``K(jw)`` of shape ``(nw, nu, nv)``; with ``derivatives`` also ``dK/dtheta`` ``(ntheta, nw, nu, nv)``."""
        omega = np.asarray(omega, float)
        K = np.zeros((omega.size, self.nu, self.nv), dtype=complex)
        dKs = []
        for b, p, su, sv in zip(self.blocks, params, self.u_slices, self.v_slices):
            K[:, su, sv] = b.freqresp(p, omega)
            if derivatives:
                db = b.dfreqresp(p, omega)
                full = np.zeros((db.shape[0], omega.size, self.nu, self.nv), dtype=complex)
                full[:, :, su, sv] = db
                dKs.append(full)
        if derivatives:
            dK = np.concatenate(dKs) if dKs else np.zeros((0, omega.size, self.nu, self.nv), complex)
            return K, dK
        return K

    # --- closed loop --------------------------------------------------------
    def partition(self, M):
        """Split an open-loop frequency response ``(..., nz+nv, nw+nu)`` into its four blocks."""
        z, w = self.nz, self.nw
        return M[..., :z, :w], M[..., :z, w:], M[..., z:, :w], M[..., z:, w:]

    def closed_loop_matrices(self, Pm, Km):
        """State-space matrices of ``w -> z`` with the blocks closed (states: P then K).

        ``Pm`` and ``Km`` are ``(A, B, C, D)`` tuples (``Km`` from
        :meth:`block_matrices`); leading batch axes of ``Pm`` are allowed.
        """
        Ap, Bp, Cp, Dp = Pm
        Ak, Bk, Ck, Dk = Km
        z, w = self.nz, self.nw
        Bw, Bu = Bp[..., :, :w], Bp[..., :, w:]
        Cz, Cv = Cp[..., :z, :], Cp[..., z:, :]
        Dzw, Dzu, Dvw, Dvu = Dp[..., :z, :w], Dp[..., :z, w:], Dp[..., z:, :w], Dp[..., z:, w:]
        # every product below mixes a plant and a block matrix, so matmul broadcasts the batch axes of
        # both and each block of the result has the full batch shape (ready to concatenate)
        if np.any(Dvu):
            M = np.linalg.inv(np.eye(self.nu) - Dk @ Dvu)
            # u = Fx xp + Fk xk + Fw w
            Fx, Fk, Fw = M @ Dk @ Cv, M @ Ck, M @ Dk @ Dvw
        else:                     # no feedthrough from u to v (the usual case): M = I
            Fx, Fk, Fw = Dk @ Cv, Ck, Dk @ Dvw
        # v = Cv xp + Dvw w + Dvu u
        Vx, Vk, Vw = Cv + Dvu @ Fx, Dvu @ Fk, Dvw + Dvu @ Fw
        A = np.concatenate([np.concatenate([Ap + Bu @ Fx, Bu @ Fk], -1),
                            np.concatenate([Bk @ Vx, Ak + Bk @ Vk], -1)], -2)
        B = np.concatenate([Bw + Bu @ Fw, Bk @ Vw], -2)
        C = np.concatenate([Cz + Dzu @ Fx, Dzu @ Fk], -1)
        D = Dzw + Dzu @ Fw
        return A, B, C, D

    def closed_loop(self, params, delta=None, inputs=None, outputs=None) -> ct.StateSpace:
        """Named closed loop (analysis inputs -> outputs) for block parameters and ``delta``."""
        A, B, C, D = self.closed_loop_matrices(self.matrices(delta), self.block_matrices(params))
        inputs = self.w if inputs is None else ([inputs] if isinstance(inputs, str) else list(inputs))
        outputs = self.z if outputs is None else ([outputs] if isinstance(outputs, str) else list(outputs))
        for s in inputs + outputs:
            if s not in self.w and s not in self.z:
                raise ValueError(f"{s!r} is not an analysis point; inputs {self.w}, outputs {self.z}")
        iw = [self.w.index(s) for s in inputs]
        iz = [self.z.index(s) for s in outputs]
        nk = A.shape[0] - self._affine.m0[0].shape[0]
        states = self.state_names + [f"K_{k}" for k in range(nk)]
        return ct.ss(A, B[:, iw], C[iz], D[np.ix_(iz, iw)], inputs=inputs, outputs=outputs,
                     states=states, name=self.name)
