"""LFT extraction from affine uncertain models (ghame_lib.robust.lft)."""

import control as ct
import numpy as np
import pytest

from ghame_lib.robust.lft import affine_terms, lft_from_affine, lft_from_uncertain
from ghame_lib.uncertainty import UncertainSS, UReal


def _random_affine(seed=0, n=4, m=2, p=3, ranks=(1, 2, 3)):
    rng = np.random.default_rng(seed)
    S0 = rng.standard_normal((n + p, n + m))
    S0[:n, :n] -= 4 * np.eye(n)
    terms = []
    for r in ranks:
        terms.append(rng.standard_normal((n + p, r)) @ rng.standard_normal((r, n + m)))
    return S0, n, terms


def _split(S, n):
    return S[:n, :n], S[:n, n:], S[n:, :n], S[n:, n:]


def test_ranks_and_upper_lft_equals_affine_model():
    S0, n, terms = _random_affine()
    m = lft_from_affine(S0, n, terms)
    assert m.repeats == (1, 2, 3)          # the ranks of the coefficient matrices (SVD)
    assert m.nd == 6 and m.nu == 2 and m.ny == 3
    rng = np.random.default_rng(1)
    pts = [np.array(v) for v in np.ndindex(2, 2, 2)]
    pts = [2.0 * v - 1.0 for v in pts] + list(rng.uniform(-1, 1, (10, 3)))
    for d in pts:
        ref = _split(S0 + sum(dk * Sk for dk, Sk in zip(d, terms)), n)
        got = m.upper(d)
        for a, b in zip(got, ref):
            assert np.max(np.abs(a - b)) <= 1e-10 * max(1.0, np.max(np.abs(b)))


def test_sub_box_lft_covers_its_box():
    S0, n, terms = _random_affine(2)
    c, h = np.array([0.25, -0.5, 0.0]), np.array([0.25, 0.5, 0.125])
    m = lft_from_affine(S0, n, terms, center=c, halfwidth=h)
    rng = np.random.default_rng(3)
    for loc in rng.uniform(-1, 1, (8, 3)):
        d = m.global_delta(loc)
        ref = _split(S0 + sum(dk * Sk for dk, Sk in zip(d, terms)), n)
        for a, b in zip(m.upper(loc), ref):
            assert np.allclose(a, b, atol=1e-10)
        assert np.allclose(m.local_delta(d), loc)


def test_uncertain_ss_vertices_and_feedback():
    k = UReal("k", 2.0, percent=30)
    a = UReal("a", -1.0, percent=20)
    unc = UncertainSS.from_function(
        lambda v: ct.ss([[v["a"], 1.0], [0.0, -3.0]], [[0.0], [v["k"]]], [[1.0, 0.0]], [[0.0]]), [k, a])
    m = lft_from_uncertain(unc)
    assert m.repeats == (1, 1) and m.names == ("k", "a")
    for d in list(unc.vertex_deltas()) + list(np.random.default_rng(0).uniform(-1, 1, (5, 2))):
        for x, y in zip(m.upper(d), unc.matrices(d)):
            assert np.allclose(x, y, atol=1e-10)
        # feedback: the plant part of the closed LFT is the sensitivity (I + L)^-1 at d
        S = m.feedback().upper(d)
        L = unc.at_delta(d)
        Sref = ct.feedback(ct.ss([], [], [], [[1.0]]), L)
        for w in (0.1, 1.0, 10.0):
            s = 1j * w
            got = (S[2] @ np.linalg.solve(s * np.eye(S[0].shape[0]) - S[0], S[1]) + S[3])[0, 0]
            assert got == pytest.approx(complex(Sref(s)), rel=1e-9)


def test_affine_terms_of_a_ghame_loop():
    from ghame_lib.analysis import UncertainLoops
    from ghame_lib.grid import model_grid

    ul = UncertainLoops(model_grid()[0], "thesis-nominal")
    unc = ul.loops["Lo"]
    m = lft_from_uncertain(unc)
    S0, n, terms = affine_terms(unc)
    assert len(terms) == 3 and all(r >= 1 for r in m.repeats)
    for d in list(unc.vertex_deltas()) + list(np.random.default_rng(4).uniform(-1, 1, (5, 3))):
        for x, y in zip(m.upper(d), unc.matrices(d)):
            assert np.max(np.abs(x - y)) <= 1e-10 * max(1.0, np.max(np.abs(y)))
