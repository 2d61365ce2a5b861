"""Discretisation error where sweeps run: nu at 20 % on 4 elements per strut."""

import pytest

from validation.convergence import richardson
from validation.discretisation import s1_poisson_at


@pytest.fixture(scope="module")
def converged():
    ns = (8, 16, 32)
    values = [s1_poisson_at(n) for n in ns]
    return richardson([1.0 / n for n in ns], values)


def test_corrected_element_is_within_half_a_percent_at_the_design_default(converged):
    assert converged.monotone and converged.relative_error < 1e-4
    ref = abs(converged.extrapolated)
    assert abs(s1_poisson_at(8) - converged.extrapolated) / ref < 0.005  # 8: design default
    assert abs(s1_poisson_at(4) - converged.extrapolated) / ref < 0.01


def test_plain_element_is_worse_and_both_share_the_limit(converged):
    nu4_plain = s1_poisson_at(4, corrected=False)
    assert abs(nu4_plain - converged.extrapolated) / abs(converged.extrapolated) > 0.02
    nu32_plain = s1_poisson_at(32, corrected=False)
    assert nu32_plain == pytest.approx(converged.extrapolated, rel=2e-3)
