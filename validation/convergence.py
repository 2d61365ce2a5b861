"""Discretisation-error estimates, written once: Richardson extrapolation and observed rates.

A quantity computed on meshes of sizes h_1 > h_2 > ... > h_k (any unit, any refinement ratios)
is modelled in the asymptotic range as

    v(h) = v0 + C h^p .

``richardson`` solves that model exactly through the three finest meshes (p from the ratio
equation (h1^p - h2^p) / (h2^p - h3^p) = (v2 - v1) / (v3 - v2), found by bracketing), giving the
extrapolated value v0, the observed order p, the error estimate of the finest value
|v_k - v0| and Roache's grid convergence index GCI = F_s |v_k - v_(k-1)| / (r^p - 1) (F_s = 1.25,
r = h_(k-1) / h_k), a banded estimate of the finest mesh's relative error.  With four or more
meshes it also reports how much v0 moves when the coarsest of the three is exchanged for the
next coarser one (``extrapolation_spread``): a check that the meshes are asymptotic.

Convergence type of the three finest values from the ratio R = (v_k - v_(k-1)) /
(v_(k-1) - v_(k-2)): monotone for 0 < R < 1, oscillatory for R < 0, divergent for R >= 1.  Only
monotone convergence is extrapolated (for unequal refinement ratios, p must exist in the
bracket); otherwise the result says so (``monotone`` False,
extrapolated = finest value, order NaN, error estimate = range of the three finest values).

``observed_rate`` is the least-squares slope of log(error) against log(h) (``numpy.polyfit``),
positive for a converging sequence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "Richardson",
    "richardson",
    "observed_rate",
    "convergence_ratio",
    "is_monotone",
    "GCI_SAFETY_FACTOR",
]

#: Roache's safety factor of the grid convergence index for three or more meshes
GCI_SAFETY_FACTOR = 1.25


def _sizes_values(sizes, values, minimum: int):
    h = np.asarray(sizes, dtype=np.float64).ravel()
    v = np.asarray(values, dtype=np.float64).ravel()
    if h.shape != v.shape:
        raise ValueError(f"sizes and values must have the same length, got {h.size} and {v.size}")
    if h.size < minimum:
        raise ValueError(f"need at least {minimum} meshes, got {h.size}")
    if not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ValueError(f"sizes must be finite and > 0, got {h.tolist()}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"values must be finite, got {v.tolist()}")
    if np.any(np.diff(h) >= 0):
        raise ValueError(f"sizes must decrease strictly (coarse to fine), got {h.tolist()}")
    return h, v


def convergence_ratio(values) -> float:
    """R = (v_k - v_(k-1)) / (v_(k-1) - v_(k-2)) of the three last (finest) values.

    0 < R < 1: monotone convergence; R < 0: oscillatory; R >= 1: divergent. NaN when the
    two differences are both zero (converged to round-off), +inf when only the first is zero.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size < 3:
        raise ValueError(f"need at least 3 values, got {v.size}")
    d1, d2 = v[-2] - v[-3], v[-1] - v[-2]
    if d1 == 0:
        return math.nan if d2 == 0 else math.inf
    return float(d2 / d1)


def is_monotone(values, *, contracting: bool = True) -> bool:
    """True when successive differences of values (coarse to fine) all have one strict sign,
    and (contracting=True) their magnitudes decrease: a monotonically converging sequence."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size < 2:
        raise ValueError(f"need at least 2 values, got {v.size}")
    d = np.diff(v)
    if not (np.all(d > 0) or np.all(d < 0)):
        return False
    return bool(not contracting or np.all(np.abs(d[1:]) < np.abs(d[:-1])))


@dataclass(frozen=True)
class Richardson:
    """Richardson extrapolation of a mesh sequence (see the module docstring).

    Attributes
    ----------
    sizes : (k,) float, element sizes, coarse to fine (the caller's unit)
    values : (k,) float, the quantity on each mesh (the caller's unit)
    extrapolated : float, v0 (the finest value when not monotone)
    order : float, observed order p from the three finest meshes (NaN when not monotone)
    error_estimate : float, |v_fine - v0| (not monotone: range of the three finest values)
    relative_error : float, error_estimate / |v0|
    gci : float, relative grid convergence index of the finest mesh,
        F_s |v_k - v_(k-1)| / ((r^p - 1) |v_k|) (NaN when not monotone)
    extrapolation_spread : float, |v0(last three) - v0(the three before the finest)| (k >= 4,
        both monotone; NaN otherwise)
    ratio : float, convergence ratio R of the three finest values
    monotone : bool, the three finest differences have one sign and p was found in
        (min_order, max_order) (for a constant refinement ratio: 0 < R < 1)
    message : str
    """

    sizes: np.ndarray
    values: np.ndarray
    extrapolated: float
    order: float
    error_estimate: float
    relative_error: float
    gci: float
    extrapolation_spread: float
    ratio: float
    monotone: bool
    message: str

    def errors(self) -> np.ndarray:
        """(k,) float, |v_i - v0|: each mesh's error against the extrapolation."""
        return np.abs(self.values - self.extrapolated)

    def fitted_rate(self) -> float:
        """Least-squares rate of errors() against sizes (all meshes but those at v0)."""
        return observed_rate(self.sizes, self.errors())


def _three_point(h, v, min_order, max_order):
    """(v0, p) through three points, or None when not monotone / p out of range."""
    (h1, h2, h3), (v1, v2, v3) = h, v
    d1, d2 = v2 - v1, v3 - v2
    if d1 == 0 or d2 == 0 or np.sign(d1) != np.sign(d2):
        return None
    target = d1 / d2

    def g(p):
        return (h1**p - h2**p) / (h2**p - h3**p) - target

    try:
        p = brentq(g, min_order, max_order, xtol=1e-12, rtol=1e-12)
    except ValueError:
        return None
    C = d2 / (h3**p - h2**p)
    return float(v3 - C * h3**p), float(p)


def richardson(sizes, values, *, min_order: float = 0.3, max_order: float = 8.0,
               safety_factor: float = GCI_SAFETY_FACTOR) -> Richardson:
    """Richardson extrapolation from three or more meshes.

    Parameters
    ----------
    sizes : (k,) float, k >= 3, element sizes, strictly decreasing (coarse to fine)
    values : (k,) float, the quantity on those meshes
    min_order, max_order : the bracket for the observed order p
    safety_factor : F_s of the GCI (1.25 for three or more meshes)

    Returns
    -------
    Richardson
    """
    h, v = _sizes_values(sizes, values, 3)
    if not (0 < min_order < max_order):
        raise ValueError(f"need 0 < min_order < max_order, got {min_order}, {max_order}")
    ratio = convergence_ratio(v)
    fit = _three_point(h[-3:], v[-3:], min_order, max_order)
    if fit is None:
        rng = float(np.ptp(v[-3:]))
        kind = ("oscillatory" if ratio < 0 else "divergent" if ratio >= 1 else
                "converged to round-off" if not math.isfinite(ratio) else
                f"order outside ({min_order}, {max_order})")
        return Richardson(h, v, float(v[-1]), math.nan, rng,
                          rng / abs(v[-1]) if v[-1] != 0 else math.inf, math.nan, math.nan,
                          ratio, False, f"not extrapolated: {kind} (R = {ratio:.3g})")
    v0, p = fit
    err = abs(v[-1] - v0)
    r = h[-2] / h[-1]
    gci = safety_factor * abs(v[-1] - v[-2]) / ((r**p - 1.0) * abs(v[-1]))
    spread = math.nan
    if h.size >= 4:
        prev = _three_point(h[-4:-1], v[-4:-1], min_order, max_order)
        if prev is not None:
            spread = abs(v0 - prev[0])
    return Richardson(h, v, v0, p, err, err / abs(v0) if v0 != 0 else math.inf, gci, spread,
                      ratio, True, f"monotone, observed order {p:.3g}")


def observed_rate(sizes, errors) -> float:
    """Observed convergence rate: slope of the least-squares line log(error) vs log(h).

    sizes : (k,) float > 0, element sizes (for element counts n pass 1 / n); errors : (k,)
    float; entries with error <= 0 (or NaN) are left out (a reference mesh against itself).
    Returns p with error ~ h^p (positive when the error falls as h falls); NaN when fewer than
    two points remain.
    """
    h = np.asarray(sizes, dtype=np.float64).ravel()
    e = np.asarray(errors, dtype=np.float64).ravel()
    if h.shape != e.shape:
        raise ValueError(f"sizes and errors must have the same length, got {h.size}, {e.size}")
    if not np.all(h > 0):
        raise ValueError(f"sizes must be > 0, got {h.tolist()}")
    ok = np.isfinite(e) & (e > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(h[ok]), np.log(e[ok]), 1)[0])
