"""validation.joints: the joint study's rod side, tables, map, and one coarse continuum check."""

import math

import pytest

from lattices import joints as lj
from validation import joints as vj


def test_cases_and_grid_are_admissible():
    for name, c in vj.CASES.items():
        assert vj.T_OVER_L[name][0] == 0.05
        for tl in vj.T_OVER_L[name]:
            geo = vj.unit_cell_geometry(vj.case_parameters(name, tl))
            assert geo.cell.t == pytest.approx(tl * c.l)
            assert geo.cell.t < geo.cell.max_strut_width
    assert set(vj.QUICK_T_OVER_L) == set(vj.CASES)


@pytest.mark.parametrize("case", ["S1", "HEX"])
def test_rod_models_ordered_in_stiffness(case):
    """Top force at 2 %: plain < default < rigid overlap (the default lies between)."""
    f = {m: vj.rod_values(case, 0.25, m)["values"]["Fy@0.02"]
         for m in ("plain", lj.DEFAULT_JOINT_MODEL, "rigid_overlap")}
    assert f["plain"] < f[lj.DEFAULT_JOINT_MODEL] <= f["rigid_overlap"] * (1 + 1e-9)


def test_rod_models_tend_to_plain_for_slender_struts():
    gaps = []
    for tl in (0.02, 0.04):
        v = {m: vj.rod_values("S1", tl, m)["values"]["nu@0.02"]
             for m in ("plain", lj.DEFAULT_JOINT_MODEL)}
        gaps.append(abs(v[lj.DEFAULT_JOINT_MODEL] / v["plain"] - 1))
    assert gaps[0] < 0.01 and gaps[0] < gaps[1]


def test_study_from_cache_tables_and_map(tmp_path):
    """joint_study on a synthetic cache (no continuum solve): rows, map and figure."""
    import json

    c = vj.CASES["HEX"]
    data = {}
    for f in vj.FEM_FRACTIONS:
        h = c.l * 0.25 / f
        # values converging like 1 + h^2 towards nu = 0.8, Fy = 4 mN
        data[vj._key(c, 0.25, f)] = {"values": {"nu@0.02": 0.8 * (1 + 1e3 * h * h),
                                                "Fy@0.02": 4e-3 * (1 + 1e3 * h * h)},
                                     "wall_time": 1.0, "n_dofs": 10, "n_elements": 1,
                                     "converged": True, "element_size": h}
    (tmp_path / "joints_continuum.json").write_text(json.dumps(data))
    st = vj.joint_study(["HEX"], quick=True, cache_dir=tmp_path, compute=False)
    assert st["missing"] == [] and len(st["rows"]) == 2
    row = st["rows"][0]
    assert row.continuum == pytest.approx(0.8, rel=1e-6)
    assert row.continuum_order == pytest.approx(2.0, rel=1e-4)
    assert set(row.error) == set(vj.MODELS)
    vm = vj.validity_map(st)
    assert set(vm) == set(vj.MODELS)
    table = vj.format_table(st)
    assert "| HEX | 0.25 | nu@0.02 |" in table and "mN" in table
    png = vj.plot_validity_map(st, tmp_path / "map.png")
    assert (tmp_path / "map.png").stat().st_size > 1000 and png == tmp_path / "map.png"
    # nothing cached for S1: reported missing, not computed
    st2 = vj.joint_study(["S1"], quick=True, cache_dir=tmp_path, compute=False)
    assert st2["missing"] == [("S1", 0.25)] and st2["rows"] == []


@pytest.mark.slow
def test_rod_against_coarse_continuum_hex(tmp_path):
    """The default joint model against one coarse body-fitted continuum (h = t) of the
    hexagonal cell at t/l = 0.25: within 10 % in stiffness, 3 % in Poisson's ratio; the plain
    network is off by more than 20 % in stiffness."""
    e = vj.continuum_values("HEX", 0.25, 1.0, cache_dir=tmp_path)
    rod = {m: vj.rod_values("HEX", 0.25, m)["values"] for m in ("plain", lj.DEFAULT_JOINT_MODEL)}
    d = rod[lj.DEFAULT_JOINT_MODEL]
    assert abs(d["Fy@0.02"] / e["values"]["Fy@0.02"] - 1) < 0.10
    assert abs(d["nu@0.02"] / e["values"]["nu@0.02"] - 1) < 0.03
    assert abs(rod["plain"]["Fy@0.02"] / e["values"]["Fy@0.02"] - 1) > 0.2
    assert math.isfinite(e["wall_time"]) and e["converged"]
