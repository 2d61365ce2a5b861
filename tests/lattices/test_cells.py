"""Unit cells: closed-form sizes, rib lengths and angles, validation errors."""

import math

import numpy as np
import pytest

import lattices as lt

MM = 1e-3


@pytest.fixture
def paper():
    return lt.paper_magnetic_cell(t=0.5 * MM)


def test_paper_magnetic_cell_sizes(paper):
    assert paper.width == pytest.approx(8.0 * MM, rel=1e-14)
    assert paper.height == pytest.approx(4.0 * math.sqrt(3.0) * MM, rel=1e-14)
    assert paper.depth == 1.0 * MM
    np.testing.assert_allclose(
        paper.periodic_vectors, [[8.0 * MM, 0.0], [0.0, 4.0 * math.sqrt(3.0) * MM]], rtol=1e-14
    )


def test_paper_mechanical_cell_is_half_scale():
    c = lt.paper_mechanical_cell(t=0.25 * MM)
    assert c.width == pytest.approx(4.0 * MM, rel=1e-14)
    assert c.height == pytest.approx(2.0 * math.sqrt(3.0) * MM, rel=1e-14)


@pytest.mark.parametrize(
    "cls, width",
    [
        (lt.ReEntrant, lambda h, ell, a: 2 * (h - ell * math.cos(a))),
        (lt.Hexagonal, lambda h, ell, a: 2 * (h + ell * math.cos(a))),
        (lt.SemiReEntrant, lambda h, ell, a: 2 * h),
    ],
)
@pytest.mark.parametrize("h, ell, alpha_deg", [(6, 4, 60), (5, 3, 70), (9, 4, 45)])
def test_periods_closed_form(cls, width, h, ell, alpha_deg):
    c = cls.from_degrees(h=h * MM, l=ell * MM, alpha_deg=alpha_deg, t=0.2 * MM, depth=MM)
    a = math.radians(alpha_deg)
    assert c.alpha == pytest.approx(a, rel=1e-15)
    assert c.width == pytest.approx(width(h * MM, ell * MM, a), rel=1e-13)
    assert c.height == pytest.approx(2 * ell * MM * math.sin(a), rel=1e-13)
    np.testing.assert_allclose(np.diag(c.periodic_vectors), [c.width, c.height], rtol=1e-15)
    assert c.periodic_vectors[0, 1] == 0 and c.periodic_vectors[1, 0] == 0


@pytest.mark.parametrize("cls", [lt.ReEntrant, lt.Hexagonal, lt.SemiReEntrant])
def test_unit_cell_ribs_lengths_and_angles(cls):
    h, ell, a = 6 * MM, 4 * MM, math.radians(60)
    c = cls(h=h, l=ell, alpha=a, t=0.3 * MM, depth=MM)
    u = lt.tile(c, 1, 1)  # the unit cell is the 1 x 1 array
    assert u.nodes.shape == (8, 2) and u.ribs.shape == (8, 2)
    d = u.nodes[u.ribs[:, 1]] - u.nodes[u.ribs[:, 0]]
    length = np.linalg.norm(d, axis=1)
    np.testing.assert_allclose(length, u.rib_lengths, rtol=1e-14)
    horizontal = u.rib_kinds == "horizontal"
    # two whole horizontal ribs (bottom, top) and two half ribs (left, right stubs)
    np.testing.assert_allclose(np.sort(length[horizontal]), [h / 2, h / 2, h, h], rtol=1e-12)
    np.testing.assert_allclose(d[horizontal, 1], 0.0, atol=1e-18)
    inclined = ~horizontal
    np.testing.assert_allclose(length[inclined], ell, rtol=1e-12)
    angle = np.arctan2(d[inclined, 1], d[inclined, 0])  # ribs point upward: (0, pi)
    up = u.rib_kinds[inclined] == "inclined_up"
    np.testing.assert_allclose(angle[up], a, rtol=1e-12)
    np.testing.assert_allclose(angle[~up], math.pi - a, rtol=1e-12)
    assert up.sum() == 2 and (~up).sum() == 2
    # all vertices inside the closed box [0, X] x [0, Y]
    assert np.all(u.nodes >= -1e-15)
    assert np.all(u.nodes[:, 0] <= c.width + 1e-15)
    assert np.all(u.nodes[:, 1] <= c.height + 1e-15)


def test_reentrant_unit_cell_is_the_bow_tie(paper):
    """Bow-tie centred at (X/2, Y/2): corners (X/2 +- h/2, 0 | Y), waist X/2 +- (h/2 - l cos a)."""
    X, Y = paper.width, paper.height
    expected = {
        (1, 0), (7, 0), (0, 3.4641016151), (3, 3.4641016151),
        (5, 3.4641016151), (8, 3.4641016151), (1, 6.9282032303), (7, 6.9282032303),
    }
    got = {(round(x / MM, 9), round(y / MM, 9)) for x, y in lt.tile(paper, 1, 1).nodes}
    assert got == {(round(x, 9), round(y, 9)) for x, y in expected}
    assert X == pytest.approx(8 * MM) and Y == pytest.approx(6.9282032303 * MM)


def test_motif_has_six_ribs_of_the_right_lengths(paper):
    m = paper.motif
    assert m.shape == (6, 2, 2)
    length = np.linalg.norm(m[:, 1] - m[:, 0], axis=1)
    np.testing.assert_allclose(length, [6 * MM, 6 * MM] + [4 * MM] * 4, rtol=1e-13)
    with pytest.raises(ValueError):
        m[0, 0, 0] = 1.0  # read-only


def test_cell_is_frozen(paper):
    with pytest.raises(AttributeError):
        paper.h = 1.0


def test_strut_width_limits_of_the_paper_cell(paper):
    # clearance: the bow-tie waist h - 2 l cos(alpha) = 2 mm
    assert paper.min_clearance == pytest.approx(2.0 * MM, rel=1e-12)
    # free length: joints at 60 deg at both ends of an inclined rib, e = (t/2)/tan(30 deg)
    free = 4 * MM / (2 * 0.5 / math.tan(math.radians(30)))
    assert paper._free_length_limit == pytest.approx(free, rel=1e-12)
    assert paper.max_strut_width == pytest.approx(2.0 * MM, rel=1e-12)


def test_clearance_matches_brute_force_with_shapely():
    """min_clearance against shapely distances of all non-adjacent rib pairs of a 3x3 array."""
    shapely = pytest.importorskip("shapely")
    for cls in (lt.ReEntrant, lt.Hexagonal, lt.SemiReEntrant):
        c = cls.from_degrees(h=5 * MM, l=3.5 * MM, alpha_deg=65, t=0.1 * MM, depth=MM)
        g = lt.tile(c, 3, 3)
        lines = [shapely.LineString(g.nodes[r]) for r in g.ribs]
        best = np.inf
        for i in range(g.n_ribs):
            for j in range(i + 1, g.n_ribs):
                if set(g.ribs[i]) & set(g.ribs[j]):
                    continue
                best = min(best, lines[i].distance(lines[j]))
        # the finite array can only miss pairs of the infinite tiling, never add closer ones
        assert best == pytest.approx(c.min_clearance, rel=1e-9), cls.__name__


def _kwargs(**over):
    base = dict(h=6 * MM, l=4 * MM, alpha=math.radians(60), t=0.5 * MM, depth=MM)
    base.update(over)
    return base


@pytest.mark.parametrize("name", ["h", "l", "t", "depth"])
@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan"), float("inf")])
def test_bad_sizes_raise_with_value(name, bad):
    with pytest.raises(ValueError, match=rf"{name}={bad!r}".replace("(", r"\(")):
        lt.ReEntrant(**_kwargs(**{name: bad}))


@pytest.mark.parametrize("cls", [lt.ReEntrant, lt.Hexagonal, lt.SemiReEntrant])
@pytest.mark.parametrize("alpha", [0.0, -0.1, math.pi / 2, 2.0, float("nan")])
def test_bad_alpha_raises(cls, alpha):
    with pytest.raises(ValueError, match=r"alpha.*\(0, pi/2\).*" + f"alpha={alpha!r}"):
        cls(**_kwargs(alpha=alpha))


def test_non_numbers_raise_type_error():
    with pytest.raises(TypeError, match="h='6'"):
        lt.ReEntrant(**_kwargs(h="6"))
    with pytest.raises(TypeError, match="alpha=True"):
        lt.ReEntrant(**_kwargs(alpha=True))


def test_reentrant_needs_h_above_two_l_cos_alpha():
    # h = 3.5 mm > l cos(alpha) = 2 mm (X > 0) but < 2 l cos(alpha) = 4 mm: ribs cross
    with pytest.raises(ValueError, match=r"h > 2 l cos\(alpha\).*h=0.0035"):
        lt.ReEntrant(**_kwargs(h=3.5e-3))
    # the same numbers make a valid hexagonal honeycomb
    lt.Hexagonal(**_kwargs(h=3.5e-3))


def test_semi_reentrant_placement_condition():
    with pytest.raises(ValueError, match=r"l cos\(alpha\) < h/2"):
        lt.SemiReEntrant(**_kwargs(h=3.9e-3))


def test_too_wide_struts_raise(paper):
    # clearance limit 2 mm
    with pytest.raises(ValueError, match=r"t=0.0021 m is too large.*t < 0.00199"):
        lt.ReEntrant(**_kwargs(t=2.1e-3))
    lt.ReEntrant(**_kwargs(t=1.99e-3))
    # free-length limit: a wide waist (h = 7.9 mm, clearance 3.9 mm) but l = 4 mm at 60 deg
    # joints: t < 4 / (2 * 0.5 / tan 30) = 2.309 mm
    with pytest.raises(ValueError, match="swallow a whole rib"):
        lt.ReEntrant(**_kwargs(h=7.9e-3, t=2.4e-3))
    lt.ReEntrant(**_kwargs(h=7.9e-3, t=2.3e-3))


def test_strut_width_limit_is_sharp_for_other_families():
    for cls in (lt.Hexagonal, lt.SemiReEntrant):
        c = cls(**_kwargs(t=0.1e-3))
        tmax = c.max_strut_width
        cls(**_kwargs(t=0.999 * tmax))
        with pytest.raises(ValueError, match="too large"):
            cls(**_kwargs(t=1.001 * tmax))


def test_abstract_base_refused():
    with pytest.raises(TypeError, match="abstract"):
        lt.HoneycombCell(**_kwargs())


def test_rib_kind_enum_values():
    assert [k.value for k in lt.RibKind] == ["horizontal", "inclined_up", "inclined_down"]
    assert lt.RibKind.INCLINED_UP == "inclined_up"


def test_width_limits_are_kept_per_geometry_not_per_width(monkeypatch):
    """The clearance and the free-length limit depend on the family, h, l and alpha only:
    cells that differ in t and depth take them from the geometry's cache entry, computed
    once, equal to a fresh computation; another geometry or family gets its own entry, and
    the cache keeps at most ``_WIDTH_LIMITS_SIZE`` geometries."""
    from lattices import cells as cl

    monkeypatch.setattr(cl, "_WIDTH_LIMITS", cl.OrderedDict())
    built = []
    patch = cl.HoneycombCell._patch.func
    monkeypatch.setattr(cl.HoneycombCell, "_patch", cl.cached_property(
        lambda self: built.append(type(self)) or patch(self)))
    cl.HoneycombCell._patch.__set_name__(cl.HoneycombCell, "_patch")
    a = cl.ReEntrant.from_degrees(h=6e-3, l=4e-3, alpha_deg=60.0, t=0.8e-3, depth=1e-3)
    b = cl.ReEntrant.from_degrees(h=6e-3, l=4e-3, alpha_deg=60.0, t=1.1e-3, depth=2e-3)
    assert built == [cl.ReEntrant]  # one patch for both widths
    assert a.min_clearance == b.min_clearance and a.max_strut_width == b.max_strut_width
    cl._WIDTH_LIMITS.clear()
    c = cl.ReEntrant.from_degrees(h=6e-3, l=4e-3, alpha_deg=60.0, t=1.0e-3, depth=1e-3)
    assert c.min_clearance == a.min_clearance and c.max_strut_width == a.max_strut_width
    d = cl.ReEntrant.from_degrees(h=6e-3, l=4e-3, alpha_deg=50.0, t=0.5e-3, depth=1e-3)
    e = cl.Hexagonal.from_degrees(h=6e-3, l=4e-3, alpha_deg=60.0, t=0.5e-3, depth=1e-3)
    assert d.min_clearance != a.min_clearance and len(built) == 4
    assert e.max_strut_width != a.max_strut_width
    monkeypatch.setattr(cl, "_WIDTH_LIMITS_SIZE", 2)
    cl.ReEntrant.from_degrees(h=5e-3, l=4e-3, alpha_deg=60.0, t=0.5e-3, depth=1e-3)
    assert len(cl._WIDTH_LIMITS) == 2
