"""Homogenised stiffness of periodic rod cells (lattices.homogenization)."""

import numpy as np
import pytest

import lattices as lt
import rodmag as rm
from lattices.homogenization import free_magnetic_strain, homogenize, tangent_stiffness
from validation.references import gibson_ashby_poisson_ratios

MAT = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)


def gibson_ashby_nu(h, l, alpha):  # noqa: E741 (l: the paper's inclined rib length)
    """nu_yx of the slender-rib limit (validation.references, Gibson & Ashby 1997)."""
    return gibson_ashby_poisson_ratios(h, l, alpha)[0]


@pytest.mark.parametrize("h, l, alpha_deg", [(6e-3, 4e-3, 60.0), (5e-3, 3e-3, 70.0)])
def test_slender_limit_matches_gibson_ashby(h, l, alpha_deg):  # noqa: E741
    cell = lt.ReEntrant(h=h, l=l, alpha=np.radians(alpha_deg), t=0.01 * l, depth=1e-3)
    hom = homogenize(cell, MAT, elements_per_strut=6)
    assert hom.converged
    assert hom.poisson_yx == pytest.approx(gibson_ashby_nu(h, l, np.radians(alpha_deg)), rel=1e-2)
    # bending-only limit: nu_xy nu_yx = 1
    assert hom.poisson_xy == pytest.approx(1.0 / gibson_ashby_nu(h, l, np.radians(alpha_deg)),
                                           rel=1e-2)


def test_stiffness_is_symmetric_positive_definite_and_methods_agree():
    hom = homogenize(lt.paper_magnetic_cell(t=0.6e-3), MAT, elements_per_strut=6)
    C = hom.C
    assert np.allclose(C, C.T)
    assert np.all(np.linalg.eigvalsh(C) > 0)
    # the stress-average cross-check
    # (they differ by O(strain) nonlinear terms; the shear-normal entries vanish by symmetry)
    assert np.allclose(hom.C_stress, C, rtol=1e-4, atol=1e-4 * np.abs(C).max())
    assert hom.C1122 < 0  # auxetic


def test_homogenised_ratio_equals_large_array_far_from_edges():
    cell = lt.paper_magnetic_cell(t=0.4e-3)
    hom = homogenize(cell, MAT, elements_per_strut=4)
    n = 10
    geo = lt.tile(cell, n, n)
    net, sets = lt.build_network(geo, MAT, elements_per_strut=4)
    for k in range(net.n_nodes):
        net.fix(k, "z", "rx", "ry")
    for k in sets["bottom"]:
        net.fix(k, "y")
    e = 1e-4
    for k in sets["top"]:
        net.prescribe(k, "y", e * geo.height)
    net.fix(sets["bottom"][0], "x")
    res = rm.solve(net)
    assert res.converged
    ids = sets["nodes"]
    X = net.reference_positions[ids]
    U = res.displacements[ids]
    W, H = geo.width, geo.height
    mid = (np.abs(X[:, 0] - W / 2) < W / 4) & (np.abs(X[:, 1] - H / 2) < H / 4)
    # average strains in the central region by least squares u = a + G x
    A = np.column_stack([np.ones(mid.sum()), X[mid, 0], X[mid, 1]])
    gx = np.linalg.lstsq(A, U[mid, 0], rcond=None)[0]
    gy = np.linalg.lstsq(A, U[mid, 1], rcond=None)[0]
    nu_array = -gx[1] / gy[2]
    assert nu_array == pytest.approx(hom.poisson_yx, rel=2e-2)


def test_tangent_stiffness_at_zero_strain_equals_small_strain_stiffness():
    cell = lt.paper_magnetic_cell(t=0.6e-3)
    hom = homogenize(cell, MAT, elements_per_strut=4)
    Ct = tangent_stiffness(cell, MAT, np.zeros((2, 2)), elements_per_strut=4, steps=1)
    assert np.allclose(Ct, hom.C, rtol=1e-3, atol=1e-4 * np.abs(hom.C).max())
    # and it changes at finite strain (the re-entrant mechanism stiffens or softens)
    Cf = tangent_stiffness(cell, MAT, np.diag([0.0, 0.1]), elements_per_strut=4)
    assert np.abs(Cf - hom.C).max() > 1e-2 * np.abs(hom.C).max()


def test_free_cell_expands_in_field_and_reversing_both_gives_same_strain():
    cell = lt.paper_magnetic_cell(t=1e-3)
    pattern = lt.paper_pattern().scaled(0.05)
    H, sig, its = free_magnetic_strain(cell, MAT, [0, 0.04, 0], pattern, elements_per_strut=4)
    assert H[0, 0] > 0 and H[1, 1] > 0  # expands both ways, as the paper's array
    H2, _, _ = free_magnetic_strain(cell, MAT, [0, -0.04, 0], pattern.scaled(-1.0),
                                    elements_per_strut=4)
    assert np.allclose(H, H2, atol=1e-10)
