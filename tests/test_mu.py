"""Mixed real/complex mu bounds (ghame_lib.robust.mu)."""

import math

import numpy as np
import pytest

from ghame_lib.robust.mu import Block, certify_frequencies, mu_lower_bound, mu_upper_bound, skewed_mu_upper

try:
    from slycot import ab13md
except ImportError:  # pragma: no cover
    ab13md = None


def _cplx(rng, n):
    return rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))


def test_full_complex_block_is_the_largest_singular_value():
    rng = np.random.default_rng(0)
    for n in (1, 2, 4):
        M = _cplx(rng, n)
        assert mu_upper_bound(M, [Block.full(n, n)]) == pytest.approx(np.linalg.norm(M, 2), rel=1e-9)
        lo, D = mu_lower_bound(M, [Block.full(n, n)])
        assert lo == pytest.approx(np.linalg.norm(M, 2), rel=1e-9)
        assert np.linalg.svd(np.eye(n) - M @ D, compute_uv=False)[-1] <= 1e-8


def test_single_real_scalar_exact():
    # det(1 - delta m) = 0 needs delta = 1/m real: mu = |m| for real m, 0 otherwise
    assert mu_upper_bound(np.array([[-0.7]]), [Block.real()]) == pytest.approx(0.7, rel=1e-9)
    assert mu_lower_bound(np.array([[-0.7]]), [Block.real()])[0] == pytest.approx(0.7, rel=1e-12)
    assert mu_upper_bound(np.array([[0.3 + 0.4j]]), [Block.real()]) <= 1e-3
    assert mu_lower_bound(np.array([[0.3 + 0.4j]]), [Block.real()])[0] == 0.0


def test_repeated_real_scalar_real_eigenvalues():
    # delta I_r: det(I - delta M) = 0 iff 1/delta is a real eigenvalue of M, so mu is the largest
    # |real eigenvalue|; for symmetric M every eigenvalue is real and D = I already attains it
    rng = np.random.default_rng(1)
    X = rng.standard_normal((3, 3))
    M = X + X.T
    exact = np.max(np.abs(np.linalg.eigvalsh(M)))
    assert mu_upper_bound(M, [Block.real(3)]) == pytest.approx(exact, rel=1e-6)
    lo, D = mu_lower_bound(M, [Block.real(3)])
    assert lo == pytest.approx(exact, rel=1e-9)
    # a rotation: eigenvalues +-j, no real eigenvalue, mu = 0; the lower bound finds none, the
    # upper bound (real symmetric D and G on a repeated block) stays at sigma_max = 1: valid but
    # conservative -- a Hermitian G would be needed to prove 0
    R = np.array([[0.0, 1.0], [-1.0, 0.0]])
    assert mu_lower_bound(R, [Block.real(2)])[0] == 0.0
    assert 0.0 <= mu_upper_bound(R, [Block.real(2)]) <= 1.0 + 1e-9


def test_lower_below_upper_on_random_matrices():
    rng = np.random.default_rng(2)
    structures = [[Block.real(), Block.real(), Block.real()],
                  [Block.complex(), Block.complex(), Block.complex()],
                  [Block.real(2), Block.real(), Block.complex()],
                  [Block.real(), Block.full(2, 2)]]
    for k in range(12):
        bl = structures[k % len(structures)]
        n = sum(b.nz for b in bl)
        M = _cplx(rng, n)
        up = mu_upper_bound(M, bl)
        lo, D = mu_lower_bound(M, bl, seed=k)
        assert lo <= up * (1 + 1e-9)
        assert up <= np.linalg.norm(M, 2) * (1 + 1e-9)
        if D is not None:
            assert np.linalg.svd(np.eye(n) - M @ D, compute_uv=False)[-1] <= 1e-8


@pytest.mark.skipif(ab13md is None, reason="slycot missing")
def test_against_slicot_ab13md_on_scalar_structures():
    rng = np.random.default_rng(3)
    for itype in ([1, 1, 2], [2, 2, 2], [1, 2, 1]):
        M = _cplx(rng, 3)
        ref = ab13md(M, np.ones(3, dtype=int), np.array(itype))[0]
        bl = [Block.real() if t == 1 else Block.complex() for t in itype]
        # both are D,G upper bounds of the same LMI family; the BFGS optimum is within 1e-3
        assert mu_upper_bound(M, bl) == pytest.approx(ref, rel=1e-3)


def test_slicot_ab13md_published_example():
    # SLICOT AB13MD example program (SLICOT-Reference, examples/AB13MD.dat and .res): a 6x6
    # complex matrix, blocks real 1, real 1, complex full 2x2, complex 1, complex 1; published
    # value of the (upper) bound 0.4174753408D+02.
    r1 = [-1 + 6j, 2 - 3j, 3 + 8j, 3 + 8j, -5 - 9j, -6 + 2j]
    r2 = [4 + 2j, -2 + 5j, -6 - 7j, -4 + 11j, 8 - 7j, 12 - 1j]
    r3 = [5 - 4j, -4 - 8j, 1 - 3j, -6 + 14j, 2 - 5j, 4 + 16j]
    Z = np.array([r1, r2, r3, r1, r2, r3])
    bl = [Block.real(), Block.real(), Block.full(2, 2), Block.complex(), Block.complex()]
    up = mu_upper_bound(Z, bl)
    assert up == pytest.approx(41.74753408, rel=1e-6)
    lo, D = mu_lower_bound(Z, bl)
    assert 0 < lo <= up


def test_skewed_bound_is_a_worst_case_gain():
    # M = [[0, b], [c, d]] with one real scalar (unscaled) and a scaled performance scalar:
    # F_u = d + c delta b; the worst gain over |delta| <= 1 is |d| + |c b| for real positive data
    M = np.array([[0.0, 0.5], [0.8, 1.0]])
    r = skewed_mu_upper(M, [Block.real(1, scaled=False), Block.complex(scaled=True)])
    assert r.value == pytest.approx(1.0 + 0.4, rel=1e-4)


def test_frequency_certificate_of_a_lightly_damped_peak():
    # M(s) = 1/(s^2 + 0.02 s + 1) (complex scalar): sup |M| = 1/(0.02 sqrt(1 - 1e-4)) ~ 50.0025 at
    # w ~ 1 rad/s; a narrow peak that a coarse grid steps over
    A = np.array([[0.0, 1.0], [-1.0, -0.02]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    D = np.array([[0.0]])
    exact = 1.0 / (0.02 * math.sqrt(1 - 0.01 ** 2))
    cert = certify_frequencies(A, B, C, D, [Block.complex()], level=1.0)
    assert cert.complete and cert.covered == [(0.0, math.inf)]
    assert exact <= cert.level <= exact * 1.01
    bad = certify_frequencies(A, B, C, D, [Block.complex()], level=1.0, stop_above=40.0)
    assert not bad.complete


def test_bounds_refuse_non_finite_matrices_and_empty_blocks():
    """NaN entries gave 'SVD did not converge' or numpy's 'must not contain infs or NaNs'; a block of
    size 0 was accepted."""
    bad = np.full((2, 2), np.nan)
    for f in (mu_upper_bound, mu_lower_bound):
        with pytest.raises(ValueError, match="M has non-finite entries"):
            f(bad, [Block.real(1), Block.complex()])
    with pytest.raises(ValueError, match="a real block needs nz, nw >= 1"):
        Block.real(0)
    with pytest.raises(ValueError, match="kind = 'diag'"):
        Block("diag", 1, 1)
