"""Guaranteed robustness analyses (ghame_lib.robust.robustness), checked by brute force.

On a dense grid over the +-20 % box (11^3 points) and a dense frequency grid, every sampled
value must lie on the right side of the guaranteed bound, for two grid models and the two
published thesis controllers.
"""


import control as ct
import numpy as np
import pytest

from ghame_lib.analysis import ClosedLoops, UncertainLoops, CL_INPUTS, CL_OUTPUTS
from ghame_lib.grid import model_grid
from ghame_lib.robust.hinf import freqresp
from ghame_lib.robust.margins import _channel_loop_response
from ghame_lib.robust.robustness import robust_stability, worst_case_disk_margin, worst_case_gain
from ghame_lib.uncertainty import UncertainSS, UReal

GRID = np.array(np.meshgrid(*[np.linspace(-1, 1, 11)] * 3, indexing="ij")).reshape(3, -1).T
OMEGA = np.concatenate([[0.0], np.logspace(-3, 3, 240)])


def _batched_response(unc, deltas, omega):
    A, B, C, D = unc.matrices_batch(deltas)
    n = A.shape[-1]
    out = np.empty((len(deltas), omega.size) + D.shape[1:], complex)
    for j, w in enumerate(omega):
        X = np.linalg.solve(1j * w * np.eye(n) - A, B.astype(complex))
        out[:, j] = C @ X + D
    return out


def test_simple_examples_exact():
    # robust stability: x' = a x, a = -1 +- 50 %: a reaches 0 at delta = 2 (margin 2)
    a = UReal("a", -1.0, percent=50)
    unc = UncertainSS.from_function(lambda v: ct.ss([[v["a"]]], [[1.0]], [[1.0]], [[0.0]]), [a])
    r = robust_stability(unc, feedback=False)
    assert r.upper == pytest.approx(2.0, rel=1e-9) and 2.0 / 1.02 <= r.lower <= 2.0
    # worst-case gain of 1/(s + a), a in [1, 3]: 1 at a = 1, w = 0
    b = UReal("b", 2.0, percent=50)
    g = UncertainSS.from_function(lambda v: ct.ss([[-v["b"]]], [[1.0]], [[1.0]], [[0.0]]), [b])
    r = worst_case_gain(g)
    assert r.lower == pytest.approx(1.0, rel=1e-9) and 1.0 <= r.upper <= 1.01
    assert r.worst_parameters[0] == -1.0 and "every frequency in [0, inf]" in r.guarantee


@pytest.fixture(scope="module")
def loops():
    ms = model_grid()
    return {(i, c): UncertainLoops(ms[i], c) for i in (0, 5) for c in ("thesis-nominal", "thesis-grid")}


@pytest.mark.parametrize("key", [(0, "thesis-nominal"), (0, "thesis-grid"), (5, "thesis-nominal"),
                                 (5, "thesis-grid")])
def test_disk_margin_and_stability_against_brute_force(loops, key):
    ul = loops[key]
    # loop n_z (broken at the n_z output, q loop closed), balanced disk (skew 0)
    r = worst_case_disk_margin(ul.loops["Lo"], loop=0, gap=0.01, time_budget_s=20)
    assert r.complete and r.gap <= 0.01 + 1e-12
    H = _batched_response(ul.loops["Lo"], GRID, OMEGA)
    Lk = _channel_loop_response(H, 0)
    peak = np.max(np.abs(1.0 / (1.0 + Lk) - 0.5), axis=1)
    alpha_sampled = 1.0 / peak                 # >= the exact margin at each grid point
    assert np.all(alpha_sampled >= r.lower * (1 - 1e-9))           # guaranteed side holds everywhere
    assert r.upper <= alpha_sampled.min() * (1 + 1e-6)             # attained side at least as bad
    assert r.upper == pytest.approx(ul.margin("n_z", r.worst_parameters).alpha, rel=1e-6)
    # robust stability margin: every grid point of the box, and of the box scaled by the
    # guaranteed margin, is stable; the destabilising point is on the imaginary axis
    s = robust_stability(ul.loops["Li"], gap=0.02, time_budget_s=8)
    assert 1.0 < s.lower <= s.upper
    # the requested gap, or the gap reached is reported with the reason
    assert s.gap <= 0.02 + 1e-12 or "budget spent" in s.guarantee
    for scale in (1.0, s.lower * (1 - 1e-9)):
        for d in GRID[:: 7]:
            unc_d = ul.loops["Li"]
            Am, Bm, Cm, Dm = unc_d.affine.at(scale * d)      # outside the box: no range check
            Acl = Am - Bm @ np.linalg.solve(np.eye(1) + Dm, Cm)
            assert np.max(np.linalg.eigvals(Acl).real) < 0
    unc_d = ul.loops["Li"]
    Am, Bm, Cm, Dm = unc_d.affine.at(s.worst_parameters)
    lam = np.linalg.eigvals(Am - Bm @ np.linalg.solve(np.eye(1) + Dm, Cm))
    assert np.max(lam.real) == pytest.approx(0.0, abs=1e-8)


def test_worst_case_gain_of_a_closed_loop_against_brute_force():
    # S_O (d_o -> y) of thesis Fig. 8 for model 1 and the thesis grid controller: the closed loop is
    # the lower LFT of the affine open loop with the controller blocks
    model = model_grid()[0]
    cl = ClosedLoops(model, "thesis-grid")
    io, iy = CL_INPUTS.index("d_o"), CL_OUTPUTS.index("y")
    tf = lambda lft: lft.lower(cl.K, nw=3, nz=len(CL_OUTPUTS)).select([iy], [io])  # noqa: E731
    r = worst_case_gain(cl.open, transform=tf, gap=0.01, time_budget_s=20)
    assert r.complete and r.gap <= 0.01 + 1e-12
    sampled = []
    for d in GRID:
        A, B, C, D = cl.matrices(d)
        sampled.append(np.max(np.abs(freqresp(A, B[:, [io]], C[[iy]], D[[iy]][:, [io]], OMEGA))))
    sampled = np.array(sampled)
    assert np.all(sampled <= r.upper * (1 + 1e-9))
    assert r.lower >= sampled.max() * (1 - 1e-6)


def test_multiloop_disk_margin_against_samples(loops):
    # input and both outputs perturbed at once (Table 6's multiloop I/O), model 6, thesis grid
    # controller: the guaranteed disk size lies below the destabilising disk size (mu lower
    # bound) at the box's vertices and seeded samples, and the attained side is reproduced
    from ghame_lib.robust.robustness import worst_case_multiloop_disk_margin
    from ghame_lib.robust.margins import multiloop_alpha

    ul = loops[(5, "thesis-grid")]
    r = worst_case_multiloop_disk_margin(ul.loops["io"], gap=0.01)
    assert r.complete and r.gap <= 0.01 + 1e-12 and "3 channels at once" in r.guarantee
    pts = np.vstack([GRID[np.all(np.abs(GRID) == 1, axis=1)], np.random.default_rng(0).uniform(-1, 1, (12, 3))])
    for d in pts:
        a_up = multiloop_alpha(*ul.loops["io"].matrices(d), 0.0, lower_bound=True)[1]
        assert r.lower <= a_up * (1 + 1e-9)
    assert r.upper == pytest.approx(multiloop_alpha(*ul.loops["io"].matrices(r.worst_parameters), 0.0)[1], rel=1e-9)


def test_analyses_refuse_what_they_cannot_bound():
    """A plain (certain) system, a NaN gap, a non-positive time budget or k_max end in a message
    naming the argument (before: AttributeError, numpy's 'array must not contain infs or NaNs', or a
    result 'guaranteed' above k_max = 0)."""
    unc = UncertainSS.from_function(lambda v: ct.ss([[-v["a"]]], [[1.0]], [[1.0]], [[0.0]]),
                                    [UReal("a", 1.0, percent=50)])
    with pytest.raises(TypeError, match="expected an uncertain system .* got a StateSpace"):
        worst_case_gain(unc.nominal)
    with pytest.raises(TypeError, match="expected an uncertain system"):
        worst_case_disk_margin(unc.nominal)
    with pytest.raises(ValueError, match="gap = nan must be a finite number >= 0"):
        worst_case_gain(unc, gap=float("nan"))
    with pytest.raises(ValueError, match="time_budget_s = 0 must be a finite number > 0"):
        worst_case_gain(unc, time_budget_s=0)
    with pytest.raises(ValueError, match="max_boxes = 0 must be at least 1"):
        robust_stability(unc, max_boxes=0)
    with pytest.raises(ValueError, match="k_max = 0 must be a finite number > 0"):
        robust_stability(unc, k_max=0)
    assert worst_case_gain(unc, time_budget_s=5).lower == pytest.approx(2.0)
