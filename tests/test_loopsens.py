"""Loop transfer functions and sensitivities (MATLAB loopsens counterpart)."""

import control as ct
import numpy as np
import pytest

from conftest import eq32_model

from ghame_lib.controller import PUBLISHED_CONTROLLERS
from ghame_lib.robust.loopsens import loop_at_channel, loopsens, output_loop


def _thesis_loop():
    # thesis Eq. 32 short-period model, Table 7 actuator (50 rad/s, 0.7), Eq. 28 nominal controller
    G = eq32_model()
    Ga = ct.ss([[0, 1], [-2500, -70]], [[0], [2500]], [[1, 0]], [[0]])
    P = ct.ss(ct.series(Ga, G))
    P = ct.ss(P.A, P.B, P.C, P.D, inputs="delta_e_cmd", outputs=["n_z", "q"])
    c = PUBLISHED_CONTROLLERS["thesis-nominal"]
    Ki, zi, pi, Kq = c["Ki"], c["zi"], c["pi"], c["Kq"]
    K = ct.ss(ct.tf([[[Ki, Ki * zi], [Kq]]], [[[1, pi, 0], [1]]]))
    K = ct.ss(K.A, K.B, K.C, K.D, inputs=["n_z", "q"], outputs="delta_e_cmd")
    return P, K


def _fr(sys, w):
    return ct.frequency_response(sys, w).complex.reshape(sys.noutputs, sys.ninputs, -1)


W = np.array([0.03, 0.7, 1.4, 9.0, 40.0])


def test_identities():
    P, K = _thesis_loop()
    ls = loopsens(P, K)
    Pj, Kj = _fr(P, W), _fr(K, W)
    for k in range(W.size):
        p, c = Pj[..., k], Kj[..., k]
        Si = np.linalg.inv(np.eye(1) + c @ p)
        So = np.linalg.inv(np.eye(2) + p @ c)
        # direct matrix formulas of the module docstring (reference), 1e-9 relative
        for sys, ref in ((ls.Li, c @ p), (ls.Lo, p @ c), (ls.Si, Si), (ls.Ti, c @ p @ Si),
                         (ls.So, So), (ls.To, p @ c @ So), (ls.PSi, p @ Si), (ls.CSo, c @ So)):
            assert np.allclose(_fr(sys, W[k:k + 1])[..., 0], ref, rtol=1e-9, atol=1e-12)
    # S + T = I at the input and the output
    assert np.allclose(_fr(ls.Si, W) + _fr(ls.Ti, W), 1.0)
    assert np.allclose(_fr(ls.So, W) + _fr(ls.To, W), np.eye(2)[..., None])


def test_names_and_stability():
    P, K = _thesis_loop()
    ls = loopsens(P, K)
    assert list(ls.Li.input_labels) == ["delta_e_cmd"] and list(ls.Lo.output_labels) == ["n_z", "q"]
    assert list(ls.PSi.output_labels) == ["n_z", "q"] and list(ls.CSo.output_labels) == ["delta_e_cmd"]
    # thesis ch. 3 IV.C: the published controller stabilises the nominal model;
    # 6 closed-loop poles (2 actuator, 2 airframe, 2 controller)
    assert ls.stable and ls.poles.size == 6
    # an inverted controller destabilises it
    assert not loopsens(P, -K).stable


def test_loop_at_channel():
    P, K = _thesis_loop()
    Lo = loopsens(P, K).Lo
    Lj = _fr(Lo, W)
    for name, k, r in (("n_z", 0, 1), ("q", 1, 0)):
        ref = Lj[k, k] - Lj[k, r] * Lj[r, k] / (1 + Lj[r, r])  # L_kk - L_kr (1 + L_rr)^-1 L_rk
        assert np.allclose(_fr(loop_at_channel(Lo, name), W)[0, 0], ref, rtol=1e-9)
        assert np.allclose(_fr(output_loop(P, K, k), W)[0, 0], ref, rtol=1e-9)
    # for a diagonal loop the channel loop is the diagonal entry
    L1, L2 = ct.ss(ct.tf(2, [1, 1])), ct.ss(ct.tf(3, [1, 2, 0]))
    D = ct.append(L1, L2)
    assert np.allclose(_fr(loop_at_channel(D, 1), W)[0, 0], _fr(L2, W)[0, 0])


def test_errors():
    P, K = _thesis_loop()
    with pytest.raises(ValueError, match="controller"):
        loopsens(P, P)
    with pytest.raises(KeyError, match="alpha"):
        loop_at_channel(loopsens(P, K).Lo, "alpha")
    with pytest.raises(ValueError, match="square"):
        loop_at_channel(P, 0)


def test_loopsens_refuses_discrete_and_non_finite_loops():
    """Its stability test is a continuous-time one: a discrete loop was analysed as if continuous."""
    with pytest.raises(ValueError, match="the plant is discrete-time"):
        loopsens(ct.tf([1.0], [1.0, 0.5], 0.1), ct.tf([1.0], [1.0]))
    with pytest.raises(ValueError, match="the controller has non-finite coefficients"):
        loopsens(ct.tf([1.0], [1.0, 1.0]), ct.ss([], [], [], [[np.nan]]))
