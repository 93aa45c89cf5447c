"""Real-parametric uncertainty: uncertain parameters and uncertain state-space models.

A Python counterpart of MATLAB's ``ureal`` and of the uncertain state-space
objects that ``ulinearize`` returns, restricted to what a linearisation with
uncertain coefficient multipliers produces: matrices that are **affine** in the
parameters.  Each parameter is described by a normalised deviation
``delta`` in [-1, 1] (``-1`` at the lower bound, ``+1`` at the upper bound), and

    M(delta) = M0 + sum_k delta_k * M_k        for M in A, B, C, D.

Affinity is not assumed blindly: :meth:`UncertainSS.from_function` probes a
model-building function and checks the affine representation at extra points.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import control as ct
import numpy as np

from ghame_lib.robust.affine import AffineMatrices
from ghame_lib.robust.hinf import check_system


@dataclass(frozen=True)
class UReal:
    """An uncertain real parameter (like MATLAB's ``ureal``).

    Parameters
    ----------
    name : str
    nominal : float
    percent : float, optional
        Symmetric relative range, ``nominal * (1 +- percent/100)``.
    range : (float, float), optional
        Absolute range ``(lower, upper)`` containing the nominal value.

    Exactly one of ``percent`` and ``range`` is given.  The normalised
    deviation ``delta`` maps ``-1 -> lower``, ``0 -> nominal``, ``+1 -> upper``
    (piecewise linear, so an asymmetric range keeps ``delta = 0`` at nominal).
    """

    name: str
    nominal: float
    percent: float | None = None
    range: tuple[float, float] | None = None

    def __post_init__(self):
        if (self.percent is None) == (self.range is None):
            raise ValueError(f"UReal {self.name!r}: give exactly one of percent= or range=")
        if self.percent is not None and not (np.isfinite(self.percent) and self.percent >= 0):
            raise ValueError(f"UReal {self.name!r}: percent = {self.percent} must be finite and >= 0")
        if not np.isfinite(self.nominal):
            raise ValueError(f"UReal {self.name!r}: nominal = {self.nominal} must be finite")
        if self.range is not None:
            lo, hi = self.range
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError(f"UReal {self.name!r}: range ({lo:g}, {hi:g}) must be finite")
            if not lo <= self.nominal <= hi:
                raise ValueError(
                    f"UReal {self.name!r}: range ({lo:g}, {hi:g}) must contain nominal {self.nominal:g}"
                )

    @property
    def lower(self) -> float:
        if self.range is not None:
            return float(self.range[0])
        return float(self.nominal - abs(self.nominal) * self.percent / 100.0)

    @property
    def upper(self) -> float:
        if self.range is not None:
            return float(self.range[1])
        return float(self.nominal + abs(self.nominal) * self.percent / 100.0)

    def value(self, delta):
        """Actual value at normalised deviation ``delta`` in [-1, 1]."""
        delta = np.asarray(delta, dtype=float)
        up = self.upper - self.nominal
        dn = self.nominal - self.lower
        return self.nominal + np.where(delta >= 0, delta * up, delta * dn)

    def delta(self, value):
        """Normalised deviation of an actual value (inverse of :meth:`value`)."""
        value = np.asarray(value, dtype=float)
        up = self.upper - self.nominal
        dn = self.nominal - self.lower
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(value >= self.nominal, (value - self.nominal) / up, (value - self.nominal) / dn)
        return np.where(np.isfinite(d), d, 0.0)


def _value(p: UReal, x: float) -> float:
    """``p`` at deviation ``x``; the box ends exactly (``+-1`` give ``upper``/``lower``)."""
    return p.upper if x == 1.0 else p.lower if x == -1.0 else float(p.value(x))


def _matrices(sys: ct.StateSpace):
    """``(A, B, C, D)`` of a continuous-time system with finite matrices (anything else is refused)."""
    if not isinstance(sys, ct.StateSpace):
        raise TypeError(f"the model must be a control.StateSpace (use control.ss), got a {type(sys).__name__}")
    check_system(sys, "the model")
    return (np.asarray(sys.A, float), np.asarray(sys.B, float),
            np.asarray(sys.C, float), np.asarray(sys.D, float))


def _names(sys: ct.StateSpace):
    return dict(
        states=list(sys.state_labels), inputs=list(sys.input_labels), outputs=list(sys.output_labels)
    )


class UncertainSS:
    """A state-space model whose matrices are affine in normalised parameter deviations.

    Parameters
    ----------
    nominal : control.StateSpace
        The model at ``delta = 0``; its signal names are kept by every instance.
    parameters : list of UReal
    terms : list of (dA, dB, dC, dD)
        Change of each matrix per unit ``delta`` of the matching parameter.
        For parameters with asymmetric ranges the model is affine in the
        *actual* parameter value only on each side of nominal; use symmetric
        ranges (``percent=``) for an exactly affine model.
    """

    def __init__(self, nominal: ct.StateSpace, parameters, terms):
        parameters = list(parameters)
        terms = [tuple(np.asarray(m, float) for m in t) for t in terms]
        if len(terms) != len(parameters):
            raise ValueError(f"{len(parameters)} parameters but {len(terms)} terms")
        names = [p.name for p in parameters]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate parameter names in {names}")
        m0 = _matrices(nominal)
        for p, t in zip(parameters, terms):
            for a, b, label in zip(m0, t, "ABCD"):
                if a.shape != b.shape:
                    raise ValueError(f"term d{label} of {p.name!r} has shape {b.shape}, expected {a.shape}")
        self._nominal = nominal
        self.affine = AffineMatrices(m0, terms)
        """The numpy-only affine model (:class:`~ghame_lib.robust.affine.AffineMatrices`)."""
        self.parameters = parameters
        self._signal_names = _names(nominal)

    # --- construction --------------------------------------------------------
    @classmethod
    def from_function(cls, fn, parameters, check: bool = True, rtol: float = 1e-7, seed: int = 0):
        """Build from ``fn(values) -> StateSpace`` by probing each parameter.

        ``values`` maps parameter names to actual values.  Each parameter is
        probed at ``delta = +1`` (central differences with ``-1`` where the
        range is symmetric).  With ``check=True`` the affine model is compared
        with ``fn`` at a random point and at a vertex; a relative mismatch above
        ``rtol`` raises ``ValueError`` (the model is not affine in the parameters).
        """
        parameters = list(parameters)

        def build(delta):
            return _matrices(fn({p.name: _value(p, x) for p, x in zip(parameters, delta)}))

        aff = AffineMatrices.probe(build, len(parameters))
        nominal = fn({p.name: p.nominal for p in parameters})
        unc = cls(nominal, parameters, [tuple(s[k] for s in aff.stack) for k in range(len(parameters))])
        if check and parameters:
            rng = np.random.default_rng(seed)
            probes = [rng.uniform(-1, 1, len(parameters)), np.ones(len(parameters))]
            unc.affine.check(build, probes, rtol=rtol,
                             what=f"model (parameters {[p.name for p in parameters]})")
        return unc

    # --- access --------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def nominal(self) -> ct.StateSpace:
        return self._nominal

    @property
    def n_parameters(self) -> int:
        return len(self.parameters)

    def _delta_vector(self, delta) -> np.ndarray:
        d = np.asarray(delta, dtype=float).reshape(-1)
        if d.size != self.n_parameters:
            raise ValueError(f"delta has {d.size} entries, expected {self.n_parameters} ({self.names})")
        if np.any(np.abs(d) > 1 + 1e-12):
            raise ValueError(f"delta = {d} lies outside the uncertainty box [-1, 1]")
        return d

    def matrices(self, delta):
        """``(A, B, C, D)`` at normalised deviations ``delta`` (numpy only, fast)."""
        return self.affine.at(self._delta_vector(delta))

    def matrices_batch(self, deltas):
        """Stacked ``(A, B, C, D)`` for an array of deltas of shape ``(n, p)``."""
        d = np.atleast_2d(np.asarray(deltas, dtype=float))
        if d.shape[1] != self.n_parameters:
            raise ValueError(f"deltas have {d.shape[1]} columns, expected {self.n_parameters}")
        return self.affine.batch(d)

    def at_delta(self, delta) -> ct.StateSpace:
        """The model at normalised deviations ``delta`` as a named StateSpace."""
        return ct.ss(*self.matrices(delta), **self._signal_names, name=self._nominal.name)

    def deltas_of(self, values: dict) -> np.ndarray:
        """Normalised deviations of a mapping name -> actual value (missing: nominal)."""
        unknown = set(values) - set(self.names)
        if unknown:
            raise KeyError(f"unknown uncertain parameter(s) {sorted(unknown)}; known: {self.names}")
        d = np.zeros(self.n_parameters)
        for k, p in enumerate(self.parameters):
            if p.name in values:
                v = float(values[p.name])
                if not p.lower - 1e-12 * max(1.0, abs(p.lower)) <= v <= p.upper + 1e-12 * max(1.0, abs(p.upper)):
                    raise ValueError(
                        f"{p.name} = {v:g} is outside its range [{p.lower:g}, {p.upper:g}]"
                    )
                d[k] = float(p.delta(v))
        return d

    def at(self, values: dict) -> ct.StateSpace:
        """The model at actual parameter values (a mapping; missing names stay nominal)."""
        return self.at_delta(self.deltas_of(values))

    def values_of(self, delta) -> dict:
        """Actual parameter values at normalised deviations ``delta``."""
        d = self._delta_vector(delta)
        return {p.name: float(p.value(x)) for p, x in zip(self.parameters, d)}

    def sample_deltas(self, n: int, seed) -> np.ndarray:
        """``n`` normalised samples drawn uniformly from the box, shape ``(n, p)``."""
        if seed is None:
            raise ValueError("sample_deltas needs an explicit seed (results must be reproducible)")
        rng = np.random.default_rng(seed)
        return rng.uniform(-1.0, 1.0, size=(int(n), self.n_parameters))

    def sample(self, n: int, seed) -> list[ct.StateSpace]:
        """``n`` models drawn uniformly from the box (like MATLAB's ``usample``)."""
        return [self.at_delta(d) for d in self.sample_deltas(n, seed)]

    def vertex_deltas(self) -> np.ndarray:
        """All ``2**p`` corners of the box, shape ``(2**p, p)``."""
        p = self.n_parameters
        return np.array(list(itertools.product((-1.0, 1.0), repeat=p)), float).reshape(2**p, p)

    def vertices(self) -> list[ct.StateSpace]:
        """The models at all corners of the box."""
        return [self.at_delta(d) for d in self.vertex_deltas()]

    def __repr__(self) -> str:
        ranges = ", ".join(f"{p.name} in [{p.lower:g}, {p.upper:g}]" for p in self.parameters)
        n = self._nominal
        return (f"UncertainSS({n.nstates} states, inputs {list(n.input_labels)}, "
                f"outputs {list(n.output_labels)}; {ranges})")
