"""validation.convergence: Richardson extrapolation and observed rates on manufactured sequences."""

import math

import numpy as np
import pytest

from validation.convergence import (
    convergence_ratio,
    is_monotone,
    observed_rate,
    richardson,
)


@pytest.mark.parametrize("p", [1.0, 2.0, 3.7])
@pytest.mark.parametrize("C", [0.3, -2.0])
@pytest.mark.parametrize("sizes", [(0.4, 0.2, 0.1), (1.0, 0.5, 0.3, 0.2), (0.5, 0.33, 0.25)])
def test_richardson_recovers_manufactured_sequences(p, C, sizes):
    h = np.array(sizes)
    v0 = 1.7
    v = v0 + C * h**p
    r = richardson(h, v)
    assert r.monotone, r.message
    assert r.extrapolated == pytest.approx(v0, rel=1e-10)
    assert r.order == pytest.approx(p, rel=1e-8)
    assert r.error_estimate == pytest.approx(abs(C) * h[-1] ** p, rel=1e-7)
    assert r.relative_error == pytest.approx(abs(C) * h[-1] ** p / v0, rel=1e-7)
    # GCI = F_s |e_fine| / |v_fine| for an exact power law
    assert r.gci == pytest.approx(1.25 * abs(C) * h[-1] ** p / abs(v[-1]), rel=1e-6)
    assert r.fitted_rate() == pytest.approx(p, rel=1e-6)
    if h.size >= 4:
        assert r.extrapolation_spread < 1e-10


def test_richardson_with_a_higher_order_term_estimates_honestly():
    # v = v0 + h^2 + 5 h^3: the estimate of the finest error is close to the true one
    h = 0.1 / 2.0 ** np.arange(4)
    v = 1.0 + h**2 + 5 * h**3
    r = richardson(h, v)
    true = abs(v[-1] - 1.0)
    assert r.monotone
    assert 2.0 < r.order < 2.6
    assert r.error_estimate == pytest.approx(true, rel=0.3)
    assert abs(r.extrapolated - 1.0) < 0.1 * true
    assert r.extrapolation_spread > 0


def test_richardson_refuses_oscillating_or_diverging_sequences():
    h = np.array([0.4, 0.2, 0.1])
    osc = richardson(h, [1.0, 1.1, 1.05])
    assert not osc.monotone and math.isnan(osc.order)
    assert "oscillatory" in osc.message
    assert osc.extrapolated == 1.05
    assert osc.error_estimate == pytest.approx(0.1)
    div = richardson(h, [1.0, 1.1, 1.3])
    assert not div.monotone and "divergent" in div.message
    flat = richardson(h, [1.0, 1.0, 1.0])
    assert not flat.monotone and flat.error_estimate == 0.0
    # the true value of a non-monotone sequence is not a power law: no false confidence
    assert convergence_ratio([1.0, 1.1, 1.05]) == pytest.approx(-0.5)
    assert convergence_ratio([3.0, 2.0, 1.5]) == pytest.approx(0.5)


def test_richardson_input_validation():
    with pytest.raises(ValueError, match="at least 3"):
        richardson([0.2, 0.1], [1.0, 1.1])
    with pytest.raises(ValueError, match="decrease"):
        richardson([0.1, 0.2, 0.4], [1.0, 1.1, 1.2])
    with pytest.raises(ValueError, match="finite"):
        richardson([0.4, 0.2, 0.1], [1.0, np.nan, 1.2])
    with pytest.raises(ValueError, match="same length"):
        richardson([0.4, 0.2, 0.1], [1.0, 1.2])


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0, 4.0])
def test_observed_rate_fits_power_laws(p):
    h = np.array([0.3, 0.2, 0.1, 0.05])
    assert observed_rate(h, 3.0 * h**p) == pytest.approx(p, rel=1e-10)
    # noise of 10 % changes the rate by a little, and a wrong rate is detected
    noisy = 3.0 * h**p * (1 + 0.1 * np.array([1, -1, 1, -1]))
    assert abs(observed_rate(h, noisy) - p) < 0.2
    assert abs(observed_rate(h, 3.0 * h ** (p + 1)) - p) > 0.9
    # zeros (a reference against itself) are left out; fewer than two points -> NaN
    assert observed_rate(h, np.r_[3.0 * h[:3] ** p, 0.0]) == pytest.approx(p, rel=1e-10)
    assert math.isnan(observed_rate(h, [0.0, 0.0, 1.0, 0.0]))


def test_is_monotone():
    assert is_monotone([1.0, 1.5, 1.75, 1.875])
    assert is_monotone([2.0, 1.0, 0.9])
    assert not is_monotone([1.0, 1.5, 1.4])
    assert not is_monotone([1.0, 1.1, 1.3])  # monotone but not contracting
    assert is_monotone([1.0, 1.1, 1.3], contracting=False)
    assert not is_monotone([1.0, 1.0, 1.0])
