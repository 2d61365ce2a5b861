"""Planar studies S1, S2, S4, S5: closed form, zero field, reversal, symmetry, calibration."""

import math

import numpy as np
import pytest

import lattices as lt
import rodmag as rm
from lattices import supports
from validation import planar, plotting
from validation.references import gibson_ashby_poisson_ratios, gibson_ashby_young_modulus_y

MM = 1e-3


# ------------------------------------------------------------------ closed form
def test_gibson_ashby_formula_orientation():
    # the paper's cell: nu_yx = -sin^2 60 / ((1.5 - 0.5) 0.5) = -1.5 (DESIGN.md)
    nu_yx, nu_xy = gibson_ashby_poisson_ratios(3e-3, 2e-3, math.radians(60))
    assert nu_yx == pytest.approx(-1.5, rel=1e-12)
    assert nu_xy == pytest.approx(1 / nu_yx)
    # the convex hexagon of the same ribs: positive, and the regular hexagon (h = l, 30 deg
    # to the horizontal in Gibson-Ashby's theta = 30 deg <-> alpha = 60 deg) has nu = 1
    nu_hex, _ = gibson_ashby_poisson_ratios(1.0, 1.0, math.radians(60), re_entrant=False)
    assert nu_hex == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="alpha"):
        gibson_ashby_poisson_ratios(1.0, 1.0, 2.0)
    assert gibson_ashby_young_modulus_y(3e-3, 2e-3, math.radians(60), 2e-5, 1.0) > 0


def test_gibson_ashby_limit_within_two_percent():
    r = planar.poisson_limit(0.02, elements_per_strut=16)
    assert r.converged
    assert r.closed_form == pytest.approx(-1.5)
    assert abs(r.relative_difference) < 0.02, r
    # and the O((t/l)^2) departure of a stockier cell is visibly larger
    r10 = planar.poisson_limit(0.1, elements_per_strut=8)
    assert abs(r10.relative_difference) > 5 * abs(r.relative_difference)


def test_gibson_ashby_hexagonal_rod():
    """The same check for the convex hexagon (positive nu): loaded across the straight ribs."""
    l, h, a = 2e-3, 3e-3, 60.0  # noqa: E741
    cell = lt.Hexagonal.from_degrees(h=h, l=l, alpha_deg=a, t=0.02 * l, depth=1e-3)
    geo = lt.tile(cell, 1, 1)
    net, sets = planar.planar_network(geo, elements_per_strut=16)
    for n in sets["top"]:
        net.prescribe(int(n), "y", 1e-5 * geo.height)
        net.fix(int(n), "rz")
    for n in sets["right"]:
        net.fix(int(n), "rz")
    sol = rm.solve(net)
    nu = -(sol.displacements[sets["right"], 0].mean() / geo.width) / 1e-5
    ga, _ = gibson_ashby_poisson_ratios(h, l, math.radians(a), re_entrant=False)
    assert ga > 0
    assert nu == pytest.approx(ga, rel=0.02)


# ------------------------------------------------------------------ S1 / S2
def test_s1_auxetic_and_array_equals_cell_with_symmetry_rollers():
    kw = dict(n_points=2, max_strain=0.05, elements_per_strut=4)
    cell = planar.s1_unit_cell(**kw)
    arr = planar.mechanical_study(3, 3, **kw)
    assert cell.converged and arr.converged
    assert np.all(cell.poisson_ratio < -1.0)
    # every side is a mirror line of the tiling: the array is copies of the cell
    np.testing.assert_allclose(arr.poisson_ratio, cell.poisson_ratio, rtol=1e-8)
    plain = planar.s1_unit_cell(roller="plain", **kw)
    assert not np.allclose(plain.poisson_ratio, cell.poisson_ratio, rtol=1e-4)


# ------------------------------------------------------------------ S4 / S5
def test_zero_field_gives_zero_displacement():
    r = planar.s4_magnetic(1e-3, field=(0.0, 0.0, 0.0), nx=2, ny=2, elements_per_strut=2)
    assert r.converged
    assert np.max(np.abs(r.solution.displacements)) == 0.0
    assert r.measures.max_ux == 0.0


@pytest.mark.parametrize("model", planar.MAGNETIC_MODELS)
def test_reversing_field_and_magnetization_together(model):
    kw = dict(nx=3, ny=3, elements_per_strut=4, magnetic_model=model)
    a = planar.s4_magnetic(1e-3, **kw)
    b = planar.s4_magnetic(1e-3, field=(0.0, -planar.PAPER.s4_field, 0.0),
                           magnetization=lt.paper_pattern().scaled(-1.0), **kw)
    assert a.converged and b.converged
    ua, ub = a.solution.displacements, b.solution.displacements
    assert np.max(np.abs(ua)) > 1e-3  # a real deformation, not a trivial zero
    np.testing.assert_allclose(ub, ua, rtol=0, atol=1e-9 * np.max(np.abs(ua)))
    if model == "continuum":  # (the rotation model snaps, slowly, when only B is reversed)
        # reversing only the field does change the answer
        c = planar.s4_magnetic(1e-3, field=(0.0, -planar.PAPER.s4_field, 0.0), **kw)
        assert np.max(np.abs(c.solution.displacements - ua)) > 1e-4


def _node_map(X_from, X_to, shift):
    """Index in X_to of every point X_from + shift (all must exist)."""
    key = {tuple(np.round(p / 1e-9).astype(np.int64)): i for i, p in enumerate(X_to)}
    out = []
    for p in X_from:
        k = tuple(np.round((p + shift) / 1e-9).astype(np.int64))
        out.append(key.get(k, -1))
    return np.array(out)


def _full_network(cell, nx, ny, ne, x_split):
    """Planar network of the nx x ny array whose ribs crossing x = x_split are split there into
    two rods of ne elements each (so that its halves are discretised like half-arrays), with
    the default joint model's rigid end zones (as lattices.build_network puts them)."""
    from lattices import joints as lj

    assert lj.DEFAULT_JOINT_MODEL in lj.RIGID_MODELS
    geo = lt.tile(cell, nx, ny)
    z = lj.rigid_zone_lengths(geo, lj.DEFAULT_JOINT_MODEL)
    M = lt.evaluate_magnetization(geo, lt.paper_pattern())
    sec = rm.RectSection(width=cell.t, depth=cell.depth, shear_coefficient=5.0 / 6.0)
    mat = planar.paper_material()
    net = rm.Network()
    ids = [net.add_node(p) for p in geo.nodes_3d]
    for k, (a, b) in enumerate(geo.ribs):
        pa, pb = geo.nodes[a], geo.nodes[b]
        kw = dict(section=sec, material=mat, elements=ne, magnetization=M[k])
        if min(pa[0], pb[0]) < x_split - 1e-12 < x_split + 1e-12 < max(pa[0], pb[0]):
            assert pa[1] == pb[1]  # a horizontal rib
            m = net.add_node([x_split, pa[1], 0.0])
            net.add_rod(ids[a], m, rigid_ends=(z[k, 0], 0.0), **kw)
            net.add_rod(m, ids[b], rigid_ends=(0.0, z[k, 1]), **kw)
        else:
            net.add_rod(ids[a], ids[b], rigid_ends=(z[k, 0], z[k, 1]), **kw)
    for i in range(net.n_nodes):
        net.fix(i, "z", "rx", "ry")
    for i in geo.boundary["bottom"]:
        supports.roller(net, [ids[i]], "y", "symmetry")
    return net


def test_s4_mirror_symmetry_and_symmetry_roller_is_exact():
    """S4's BCs are not mirror symmetric (left roller, right free), so S4 itself has no mirror
    symmetry to test. Instead: solve the full 2n x n array (bottom rollers, one x support on
    its centre line), check that it is mirror symmetric about the centre line, and that its
    right half is the n x n array on symmetry rollers -- which the plain roller is not."""
    n, ny, ne = 2, 2, 4
    cell = lt.paper_magnetic_cell(t=1e-3)
    X, Y = cell.width, cell.height
    full = _full_network(cell, 2 * n, ny, ne, n * X)
    X0 = full.reference_positions
    centre = np.flatnonzero((np.abs(X0[:, 0] - n * X) < 1e-9) & (np.abs(X0[:, 1] - Y / 2) < 1e-9))
    assert centre.size == 1  # the mid-span node of an odd-row horizontal rib
    full.fix(int(centre[0]), "x")
    sf = rm.solve(full, rm.UniformField([0, planar.PAPER.s4_field, 0]))
    assert sf.converged
    u = sf.displacements
    mirror = _node_map(X0 * np.array([-1, 1, 1]), X0, np.array([2 * n * X, 0, 0]))
    assert np.all(mirror >= 0)
    scale = np.max(np.abs(u))
    assert scale > 1e-3
    np.testing.assert_allclose(u[mirror, 0], -u[:, 0], atol=1e-8 * scale)
    np.testing.assert_allclose(u[mirror, 1], u[:, 1], atol=1e-8 * scale)

    for roller, exact in (("symmetry", True), ("plain", False)):
        half = planar.s4_magnetic(1e-3, nx=n, ny=ny, elements_per_strut=ne, roller=roller)
        Xh = half.solution.network.reference_positions
        idx = _node_map(Xh, X0, np.array([n * X, 0, 0]))
        assert np.all(idx >= 0)
        diff = np.max(np.abs(half.solution.displacements - u[idx]))
        if exact:
            assert diff < 1e-7 * scale
        else:
            assert diff > 1e-3 * scale


def test_s5_sweep_grows_with_field_and_ends_at_s4():
    s = planar.s5_field_sweep(1e-3, field_max=0.04, n_points=4, nx=2, ny=2,
                              elements_per_strut=4)
    assert s.converged
    np.testing.assert_allclose(s.field_values, [0, 0.01, 0.02, 0.03, 0.04])
    assert s.max_ux[0] == 0.0 and np.all(np.diff(s.max_ux) > 0) and np.all(np.diff(s.max_uy) > 0)
    r = planar.s4_magnetic(1e-3, nx=2, ny=2, elements_per_strut=4)
    assert s.max_ux[-1] == pytest.approx(r.measures.max_ux, rel=1e-6)
    assert s.right_mean_ux[-1] == pytest.approx(r.right_mean_ux, rel=1e-6)


# ------------------------------------------------------------------ calibration
def test_calibration_reproduces_target_where_a_root_exists():
    # at 0.01 T a width in the admissible range gives 3.95 mm (at 0.04 T none does)
    c = planar.calibrate_width(field=(0.0, 0.01, 0.0), elements_per_strut=4, n_scan=4,
                               predict_sweep=False, magnetic_model="rotation")
    assert c.found, c.message
    assert 0 < c.t < c.scan.t_max
    assert c.prediction.right_mean_ux == pytest.approx(planar.PAPER.s4_right_ux, rel=1e-4)
    assert c.prediction_t == c.t
    assert "reproduces" in c.message


def test_calibration_says_so_when_no_width_reproduces_the_paper():
    # With the default joint model (lattices.joints) the paper's 3.95 mm is reproduced at a
    # stocky t ~ 1.63 mm (t/l ~ 0.41); the plain network (the old default) reached it with no
    # admissible width. A target stiffer than every admissible width exercises the "not found"
    # branch.
    target = 0.1e-3
    c = planar.calibrate_width(target, elements_per_strut=2, n_scan=3, predict_sweep=False)
    assert not c.found and math.isnan(c.t)
    assert "no admissible strut width" in c.message
    assert np.all(c.scan.right_mean_ux > target)
    assert c.prediction is not None  # the closest admissible width is still reported
    assert c.prediction_t == pytest.approx(c.scan.t_values[-1])


# ------------------------------------------------------------------ pictures
def test_pictures_and_vtu(tmp_path):
    r = planar.s4_magnetic(1e-3, nx=2, ny=2, elements_per_strut=2)
    png = plotting.plot_lattice_state(r.solution, r.t, r.node_sets["nodes"], tmp_path / "a.png",
                                      components=("x", "y", "magnitude"))
    assert png.stat().st_size > 1000
    s = planar.s5_field_sweep(1e-3, n_points=2, nx=1, ny=1, elements_per_strut=2)
    assert plotting.plot_field_sweep(s, tmp_path / "b.png").exists()
    assert plotting.write_vtu(r.solution, tmp_path / "c.vtu").stat().st_size > 0
    quads = plotting.strut_polygons(np.array([[0, 0, 0], [1, 0, 0.0]]), np.array([[0, 1]]), 0.2)
    np.testing.assert_allclose(quads[0], [[0, -0.1], [1, -0.1], [1, 0.1], [0, 0.1]])
    with pytest.raises(ValueError, match="component"):
        plotting.plot_lattice_state(r.solution, r.t, r.node_sets["nodes"], components=("z",))


def test_bad_choices():
    with pytest.raises(ValueError, match="roller"):
        planar.s4_magnetic(1e-3, nx=1, ny=1, roller="sticky")
    with pytest.raises(ValueError, match="magnetic_model"):
        planar.s4_magnetic(1e-3, nx=1, ny=1, magnetic_model="dipole")
