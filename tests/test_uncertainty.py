"""Tests of ghame_lib.uncertainty: UReal ranges and the affine uncertain state space."""

import control as ct
import numpy as np
import pytest

from ghame_lib.uncertainty import UncertainSS, UReal


def test_ureal_percent_and_range():
    p = UReal("k", 2.0, percent=20)
    assert (p.lower, p.upper) == pytest.approx((1.6, 2.4), abs=1e-15)  # 2 -+ 20 %
    assert p.value(-1) == pytest.approx(1.6) and p.value(0.5) == pytest.approx(2.2)
    assert p.delta(2.2) == pytest.approx(0.5)
    q = UReal("r", 1.0, range=(0.5, 3.0))  # asymmetric: piecewise linear map
    assert q.value(-1) == 0.5 and q.value(1) == 3.0 and q.value(0) == 1.0
    assert q.delta(2.0) == pytest.approx(0.5)


def test_ureal_bad_input():
    with pytest.raises(ValueError, match="exactly one"):
        UReal("k", 1.0)
    with pytest.raises(ValueError, match="contain nominal"):
        UReal("k", 1.0, range=(2.0, 3.0))


def _plant(values):
    """A mass-spring-damper whose stiffness and damping are affine parameters."""
    k, c = values["k"], values["c"]
    return ct.ss([[0, 1], [-k, -c]], [[0], [1]], [[1, 0]], [[0]],
                 states=["x", "v"], inputs="f", outputs="x")


def test_from_function_reproduces_the_function():
    params = [UReal("k", 4.0, percent=25), UReal("c", 0.5, percent=40)]
    unc = UncertainSS.from_function(_plant, params)
    assert unc.names == ["k", "c"]
    direct = _plant({"k": 4.5, "c": 0.6})
    got = unc.at({"k": 4.5, "c": 0.6})
    np.testing.assert_allclose(got.A, direct.A, atol=1e-12)  # exact: the model is affine
    assert list(got.state_labels) == ["x", "v"] and list(got.output_labels) == ["x"]
    verts = unc.vertices()
    assert len(verts) == 4
    ks = sorted({-v.A[1, 0] for v in verts})
    assert ks == pytest.approx([3.0, 5.0])


def test_sampling_is_seeded_and_inside_the_box():
    params = [UReal("k", 4.0, percent=25), UReal("c", 0.5, percent=40)]
    unc = UncertainSS.from_function(_plant, params)
    a = unc.sample_deltas(50, seed=3)
    b = unc.sample_deltas(50, seed=3)
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) <= 1)
    with pytest.raises(ValueError, match="seed"):
        unc.sample_deltas(5, seed=None)
    A, B, C, D = unc.matrices_batch(a)
    assert A.shape == (50, 2, 2)
    np.testing.assert_allclose(A[7], unc.matrices(a[7])[0])


def test_non_affine_model_is_detected():
    def quadratic(values):
        k = values["k"]
        return ct.ss([[-k * k]], [[1]], [[1]], [[0]])
    with pytest.raises(ValueError, match="not affine"):
        UncertainSS.from_function(quadratic, [UReal("k", 1.0, percent=50)])


def test_out_of_box_values_raise():
    unc = UncertainSS.from_function(_plant, [UReal("k", 4.0, percent=25), UReal("c", 0.5, percent=40)])
    with pytest.raises(ValueError, match="outside its range"):
        unc.at({"k": 6.0})
    with pytest.raises(KeyError, match="unknown"):
        unc.at({"m": 1.0})


def test_from_function_refuses_models_it_cannot_probe():
    """The function must return a finite continuous-time StateSpace (before: an AttributeError for a
    number or a transfer function, and a NaN model was accepted)."""
    a = [UReal("a", 1.0, percent=50)]
    with pytest.raises(TypeError, match="must be a control.StateSpace .* got a int"):
        UncertainSS.from_function(lambda v: 3, a)
    with pytest.raises(TypeError, match="got a TransferFunction"):
        UncertainSS.from_function(lambda v: ct.tf([1.0], [1.0, v["a"]]), a)
    with pytest.raises(ValueError, match="non-finite"):
        UncertainSS.from_function(lambda v: ct.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]), a)
    with pytest.raises(ValueError, match="discrete-time"):
        UncertainSS.from_function(lambda v: ct.ss([[-0.5 * v["a"]]], [[1.0]], [[1.0]], [[0.0]], 0.1), a)
