"""S7 cantilevers: rod against continuum on a coarse mesh, and the directions of the response."""

import math

import pytest

from validation import s7


@pytest.fixture(scope="module")
def coarse():
    # coarse continuum mesh: 8 x 3 x 1 Q2/P1-disc hexahedra (bending converged to ~0.1 %,
    # twist to ~1 %)
    return s7.S7Parameters(fem_divisions=(8, 3, 1), n_fields=1, rod_elements=16,
                           fem_clamps=("consistent",), fem_steps=2)


def test_magnetization_from_remanence():
    assert s7.ZHAO_2019.magnetization == pytest.approx(113.8e3, rel=1e-3)
    assert s7.ZHAO_2019.bulk_modulus == pytest.approx(1000 * s7.ZHAO_2019.shear_modulus)


def test_parameters_validate():
    with pytest.raises(ValueError, match="length"):
        s7.S7Parameters(length=-1.0)
    with pytest.raises(ValueError, match="fem_clamps"):
        s7.S7Parameters(fem_clamps=("glued",))


def test_bending_rod_matches_continuum(coarse):
    # at 60 % of the sweep's largest field (tip rotation ~ 50 deg)
    B = 0.6 * coarse.field_max("bending")
    res = s7.s7_case("bend_up", coarse, fields=[B])
    rod, fem = res.primary("rod_continuum")[0], res.primary("fem")[0]
    assert math.degrees(fem) > 40.0
    assert rod == pytest.approx(fem, rel=0.02)  # tip rotation within 2 %
    assert res.deflection("rod_continuum")[0] == pytest.approx(res.deflection("fem")[0],
                                                               rel=0.03)
    # the inextensible elastica is close to both rod models
    assert res.primary("rod_rotation")[0] == pytest.approx(res.primary("elastica")[0], rel=0.01)


def test_twist_rod_matches_continuum(coarse):
    B = 0.6 * coarse.field_max("twist")
    res = s7.s7_case("twist_pos", coarse, fields=[B])
    rod, fem = res.primary("rod_continuum")[0], res.primary("fem")[0]
    assert math.degrees(fem) > 20.0
    assert rod == pytest.approx(fem, rel=0.05)  # continuum ~3 % stiffer (Wagner effect, mesh)
    assert abs(res.curves["fem"].tip_rotation[0]) < 1e-6  # no bending in a twist case


def test_directions_follow_the_field(coarse):
    out = {}
    for case in s7.S7_CASES:
        kind = s7.S7_CASES[case][1]
        r = s7.s7_case(case, coarse, fem=False, fields=[0.3 * coarse.field_max(kind)])
        out[case] = (r.primary("rod_continuum")[0], r.deflection("rod_continuum")[0])
    assert out["bend_up"][0] > 0 and out["bend_up"][1] > 0  # toward +B
    assert out["bend_down"][0] < 0 and out["bend_down"][1] < 0
    assert out["twist_pos"][0] > 0 > out["twist_neg"][0]
    assert out["bend_up"][0] == pytest.approx(-out["bend_down"][0], rel=1e-8)
    assert out["twist_pos"][0] == pytest.approx(-out["twist_neg"][0], rel=1e-8)


def test_fem_bending_sign():
    p = s7.S7Parameters()
    M = p.material.magnetization
    conv, d, R, *_ = s7.fem_cantilever(p, (-M, 0, 0), (0, 0, 0.004), divisions=(4, 2, 1))
    assert conv and d[2] < 0 and math.atan2(R[2, 0], R[0, 0]) < 0
