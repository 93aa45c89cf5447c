"""Disk margins against literature values, python-control and brute-force perturbation checks."""

import math

import control as ct
import numpy as np
import pytest

from conftest import eq32_model

from ghame_lib.controller import PUBLISHED_CONTROLLERS
from ghame_lib.robust import margins as mg
from ghame_lib.robust.loopsens import loop_at_channel, loopsens


# --- fixture: thesis Eq. 32 short-period model, Table 7 actuator, Eq. 28 controllers -----------
def _thesis_loop(ctrl="nominal"):
    G = eq32_model()
    Ga = ct.ss([[0, 1], [-2500, -70]], [[0], [2500]], [[1, 0]], [[0]])
    P = ct.ss(ct.series(Ga, G))
    P = ct.ss(P.A, P.B, P.C, P.D, inputs="delta_e_cmd", outputs=["n_z", "q"])
    c = PUBLISHED_CONTROLLERS[f"thesis-{ctrl}"]
    Ki, zi, pi, Kq = c["Ki"], c["zi"], c["pi"], c["Kq"]
    K = ct.ss(ct.tf([[[Ki, Ki * zi], [Kq]]], [[[1, pi, 0], [1]]]))
    K = ct.ss(K.A, K.B, K.C, K.D, inputs=["n_z", "q"], outputs="delta_e_cmd")
    return P, K


LIT = ct.tf(25, [1, 10, 10, 10])  # Seiler, Packard & Gahinet 2020 (IEEE CSM), disk-margin example


def _cl_poles_with_factors(L, factors):
    """Closed-loop poles of I + L F with constant complex F = diag(factors)."""
    A, B, C, D = (np.asarray(m, complex) for m in (L.A, L.B, L.C, L.D))
    F = np.diag(np.asarray(factors, complex))
    E = np.eye(D.shape[0]) + D @ F
    return np.linalg.eigvals(A - B @ F @ np.linalg.solve(E, C))


# --- literature values --------------------------------------------------------------------------
def test_literature_loop():
    # Seiler et al. 2020 and python-control docs: alpha = 0.46, DGM = 4.05 dB, DPM = 25.8 deg
    dm = mg.disk_margin(LIT)
    assert dm.alpha == pytest.approx(0.458, abs=2e-3)
    assert dm.gain_margin_db == pytest.approx(4.05, abs=0.01)
    assert dm.phase_margin_deg == pytest.approx(25.8, abs=0.05)
    assert dm.stable and dm.frequency == pytest.approx(1.955, abs=0.01)


def test_closed_forms_and_thesis_exclusion_radius():
    # thesis Eqs. 2.54-2.55 (skew 0): GM = (1 + r)/(1 - r), PM = 2 atan(r), r = alpha/2
    for alpha in (0.2, 0.6646, 1.0, 1.7):
        _, _, dgm, dpm = mg.disk_gains(alpha, 0.0)
        r = alpha / 2
        assert dgm == pytest.approx(20 * math.log10((1 + r) / (1 - r)), rel=1e-12)
        assert dpm == pytest.approx(math.degrees(2 * math.atan(r)), rel=1e-12)
    # thesis ch. 4.2 step 9: rmin_required = 0.33228 for 6 dB (alpha = 2 r)
    assert mg.alpha_from_gain_margin_db(6.0) / 2 == pytest.approx(0.33228, abs=1e-5)
    # inverse relation for a skewed disk
    for skew in (-0.5, 0.0, 0.7):
        a = mg.alpha_from_gain_margin_db(6.0, skew)
        assert mg.disk_gains(a, skew)[2] == pytest.approx(6.0, abs=1e-9)
    # skew 1 (S-based) with alpha 1: gain in [0.5, inf) -> 6.02 dB, 60 deg (|S| <= 1 classic result)
    gmin, gmax, dgm, dpm = mg.disk_gains(1.0, 1.0)
    assert gmin == pytest.approx(0.5) and math.isinf(gmax)
    assert dgm == pytest.approx(6.0206, abs=1e-4) and dpm == pytest.approx(60.0, abs=1e-9)


# --- agreement with python-control ----------------------------------------------------------------
@pytest.mark.parametrize("skew", [0.0, 1.0, -1.0, 0.5])
def test_siso_against_python_control(skew):
    P, K = _thesis_loop("nominal")
    ls = loopsens(P, K)
    loops = [LIT, ls.Li, loop_at_channel(ls.Lo, "n_z"), loop_at_channel(ls.Lo, "q")]
    w = np.logspace(-2, 3, 3000)
    for L in loops:
        ours = mg.disk_margin(L, skew=skew)
        ref = ct.disk_margins(L, w, skew=skew)[0]
        # reference: python-control 0.10.2 disk_margins on a 3000-point grid; tolerance 1e-3 (issue 5).
        # Our refined peak can only be lower than a grid minimum.
        assert abs(ours.alpha - ref) < 1e-3
        assert ours.alpha <= ref + 1e-9


def test_multiloop_against_python_control():
    # python-control's MIMO disk_margins = diagonal multiloop margin of one loop-break point (AB13MD)
    P, K = _thesis_loop("grid")
    Lo = loopsens(P, K).Lo
    w = np.logspace(-2, 3, 600)
    ref = ct.disk_margins(Lo, w, skew=0.0)[0]
    ours = mg.multiloop_margin(Lo)
    assert abs(ours.alpha - ref) < 1e-3 and ours.alpha <= ref + 1e-9
    # python-control docstring example (spinning body): grid minimum on logspace(-1, 3)
    Ps = ct.ss([[0, 10], [-10, 0]], np.eye(2), [[1, 10], [-10, 1]], 0)
    Ks = ct.ss([], [], [], [[1, -2], [0, 1]])
    ref = ct.disk_margins(Ps * Ks, np.logspace(-4, 3, 1001))[0]
    assert mg.multiloop_margin(Ps * Ks).alpha == pytest.approx(ref, abs=1e-3)


# --- brute-force perturbation checks --------------------------------------------------------------
@pytest.mark.parametrize("skew", [0.0, 0.5])
def test_siso_brute_force(skew):
    P, K = _thesis_loop("nominal")
    ls = loopsens(P, K)
    rng = np.random.default_rng(1)
    for L in (LIT, ls.Li, loop_at_channel(ls.Lo, "n_z"), loop_at_channel(ls.Lo, "q")):
        L = ct.ss(L)
        dm = mg.disk_margin(L, skew=skew)
        # a factor on the boundary of the computed disk: a closed-loop pole on the imaginary axis
        f = dm.critical_factors[0]
        delta = (f - 1) / (0.5 * (1 - skew) + 0.5 * (1 + skew) * f)  # inverse of the disk map
        assert abs(delta) == pytest.approx(dm.alpha, rel=1e-9)
        poles = _cl_poles_with_factors(L, [f])
        k = np.argmin(np.abs(poles.real))
        assert abs(poles[k].real) < 1e-3
        assert abs(abs(poles[k].imag) - dm.frequency) < 1e-2 * max(1.0, dm.frequency)
        # any factor strictly inside the disk keeps the loop stable
        theta = rng.uniform(0, 2 * np.pi, 300)
        for d in 0.995 * dm.alpha * np.exp(1j * theta):
            assert np.all(_cl_poles_with_factors(L, [mg.disk_factor(d, skew)]).real < 0)


def test_multiloop_decoupled_equals_smallest_siso():
    # diagonal loop: independent perturbations do not interact, so the multiloop margin
    # is the smallest of the two SISO margins (exact), and the mu bounds coincide
    L1 = ct.ss(LIT)
    L2 = ct.ss(ct.tf(4, [1, 2, 0]))
    L = ct.append(L1, L2)
    dm = mg.multiloop_margin(L)
    siso = min(mg.disk_margin(L1).alpha, mg.disk_margin(L2).alpha)
    assert dm.alpha == pytest.approx(siso, rel=1e-5)
    assert dm.alpha_upper == pytest.approx(siso, rel=1e-5)
    per_loop = mg.loop_margins(L)
    assert [m.alpha for m in per_loop.values()] == pytest.approx(
        [mg.disk_margin(L1).alpha, mg.disk_margin(L2).alpha], rel=1e-9)


def test_input_output_margin_brute_force():
    # simultaneous independent disk factors at delta_e_cmd, n_z and q (MATLAB's MMIO)
    P, K = _thesis_loop("nominal")
    dm = mg.input_output_margin(P, K)
    L = mg.io_loop(P, K)
    # with three complex scalar blocks the AB13MD upper bound equals mu (Doyle 1982): no gap
    assert dm.gap < 1e-3
    # the destabilising perturbation from the lower bound puts a pole on the imaginary axis
    poles = _cl_poles_with_factors(L, dm.critical_factors)
    assert np.min(np.abs(poles.real)) < 1e-3
    # random diagonal perturbations on the boundary of the (slightly shrunk) disk: all stable
    rng = np.random.default_rng(2)
    for _ in range(300):
        d = 0.999 * dm.alpha * np.exp(1j * rng.uniform(0, 2 * np.pi, 3))
        assert np.all(_cl_poles_with_factors(L, mg.disk_factor(d)).real < 0)
    # it cannot exceed any single-loop margin, nor the multiloop margin at the outputs alone
    ls = loopsens(P, K)
    assert dm.alpha <= mg.disk_margin(ls.Li).alpha
    assert dm.alpha <= mg.multiloop_margin(ls.Lo).alpha
    # F = I reproduces the nominal loop: same closed-loop poles as loopsens
    p_io = _cl_poles_with_factors(L, [1, 1, 1])
    assert all(np.min(np.abs(p - ls.poles)) < 1e-6 for p in p_io) and p_io.size == ls.poles.size


def test_mu_bounds_random_matrices():
    rng = np.random.default_rng(3)
    for n in (2, 3, 4):
        for _ in range(5):
            M = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
            ub = mg.mu_upper_bound(M)
            lb, delta = mg.mu_lower_bound(M)
            rho = max(abs(np.linalg.eigvals(M)))
            assert rho - 1e-9 <= lb <= ub + 1e-9 <= np.linalg.norm(M, 2) + 1e-6
            # the lower bound's perturbation is destabilising: det(I - M diag(delta)) = 0
            assert abs(np.linalg.det(np.eye(n) - M @ np.diag(delta))) < 1e-8
            assert np.allclose(np.abs(delta), 1 / lb)
            if n <= 3:  # mu equals its upper bound for up to three complex scalar blocks
                assert lb == pytest.approx(ub, rel=2e-3)


def test_unstable_loop_has_zero_margin():
    L = ct.tf(-2, [1, 1])  # 1 + L = (s - 1)/(s + 1): unstable closed loop
    dm = mg.disk_margin(L)
    assert not dm.stable and dm.alpha == 0.0 and dm.gain_margin_db == 0.0
    assert not mg.closed_loop_stable(L)


def test_bad_input():
    P, K = _thesis_loop()
    with pytest.raises(ValueError, match="SISO"):
        mg.disk_margin(loopsens(P, K).Lo)
    with pytest.raises(ValueError, match="omega"):
        mg.disk_margin(LIT, omega=[1.0, -2.0, 3.0])
    with pytest.raises(ValueError, match="alpha"):
        mg.disk_gains(-1.0)
    with pytest.raises(ValueError, match="square"):
        mg.multiloop_margin(P)


def test_margins_refuse_what_they_cannot_treat():
    """Non-finite loops (a LinAlgError before), a NaN skew (a TypeError from the peak refinement before),
    discrete-time loops and objects that are not systems end in a message naming the problem."""
    disk_margin, loop_margins = mg.disk_margin, mg.loop_margins
    L = ct.tf([2.0], [1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="non-finite"):
        disk_margin(ct.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]))
    with pytest.raises(ValueError, match="skew = nan must be a finite number"):
        disk_margin(L, skew=float("nan"))
    with pytest.raises(ValueError, match="the loop is discrete-time"):
        loop_margins(ct.tf([0.5], [1.0, -0.5], 0.1))
    with pytest.raises(TypeError, match="got a ndarray"):
        disk_margin(np.eye(2))
    assert disk_margin(L, skew=5).alpha > 0
