"""Inverse design (rodmag.app.inverse)."""

import math

import numpy as np

import rodmag as rm
from lattices.homogenization import homogenize
from rodmag.app.inverse import PAPER_TARGET, design_cylinder, design_for_stiffness


def test_recovers_the_stiffness_of_a_known_cell():
    import lattices as lt

    mat = rm.Material.from_young_poisson(2e9, 0.49967)
    known = lt.ReEntrant(h=1.8e-3, l=1e-3, alpha=math.radians(65), t=0.2e-3, depth=1e-3)
    hom = homogenize(known, mat, elements_per_strut=2)
    target = (hom.C1111, hom.C2222, hom.C1122)
    d = design_for_stiffness(target, x0=(0.5, math.radians(55), 0.5), elements_per_strut=2,
                             max_evaluations=80)
    assert d.success
    assert np.allclose(d.C, target, rtol=1e-4)
    # the ratios fix a one-parameter family of shapes; whichever was found, rebuilding it with
    # the reported modulus gives the target (C^H is linear in the base modulus)
    again = homogenize(d.cell(l=1e-3), rm.Material.from_young_poisson(d.young_modulus, 0.49967),
                       elements_per_strut=2)
    assert np.allclose([again.C1111, again.C2222, again.C1122], target, rtol=1e-4)


def test_paper_target_needs_stocky_struts():
    d = design_for_stiffness(PAPER_TARGET, elements_per_strut=2, max_evaluations=60)
    assert np.abs(d.relative_error).max() < 1e-3
    assert d.t_over_l > 0.3  # nu_xy nu_yx = 0.25 needs stretching, not only bending
    assert 1e8 < d.young_modulus < 1e10


def test_cylinder_design_returns_a_feasible_point_with_small_budget():
    d = design_cylinder(max_evaluations=6, elements_per_strut=2, cells=(4, 2),
                        axial_tolerance=0.5)
    assert d.evaluations >= 1
    assert np.isfinite(d.relative_radius_change)
    assert abs(d.axial_strain) <= 0.5
