"""The lattice design evaluator: outputs, definitions, invalid designs, a real sweep."""

import math

import numpy as np
import pytest

import lattices as lt
from rodmag.app import designs
from rodmag.app.designs import OUTPUTS, evaluate
from rodmag.app.sweep import Parameter, SweepSpec, sweep

SMALL = {"nx": 2, "ny": 2, "elements_per_strut": 2}


def test_small_magnetic_design_is_finite_and_converged():
    out = evaluate(dict(SMALL))
    assert set(out) == set(OUTPUTS)
    assert out["converged"] is True and out["load_factor"] == 1.0 and out["iterations"] > 0
    planar = ["poisson_ratio", "right_ux", "top_uy", "max_ux", "max_uy", "strain_x", "strain_y",
              "peak_axial_strain", "peak_shear_strain", "peak_bending_strain", "width",
              "height", "solve_time"]
    assert all(math.isfinite(out[k]) for k in planar)
    assert all(math.isnan(out[k]) for k in ("mean_radius_change", "axial_strain", "radius"))
    # the paper's cell expands both ways under the field: auxetic
    assert out["right_ux"] > 0 and out["top_uy"] > 0 and out["poisson_ratio"] < 0
    cell = lt.paper_magnetic_cell(t=1e-3)
    assert out["width"] == pytest.approx(2 * cell.width)
    assert out["poisson_ratio"] == pytest.approx(
        -(out["right_ux"] / out["width"]) / (out["top_uy"] / out["height"]))
    assert 0 < out["peak_bending_strain"] < 1 and out["n_elements"] > 0


def test_outputs_follow_the_solution():
    d = designs.build_design(dict(SMALL))
    import rodmag as rm

    res = rm.solve(d["network"], d["field"])
    u = res.displacements
    out = evaluate(dict(SMALL))
    sets = d["node_sets"]
    assert out["right_ux"] == pytest.approx(u[sets["right"], 0].mean(), rel=1e-9)
    assert out["top_uy"] == pytest.approx(u[sets["top"], 1].mean(), rel=1e-9)
    s = res.element_strains()
    assert out["peak_axial_strain"] == pytest.approx(np.abs(s[:, 0] - 1).max(), rel=1e-6)
    bend = max(np.abs(s[:, 5]).max() * 0.5e-3, np.abs(s[:, 4]).max() * 0.5e-3)
    assert out["peak_bending_strain"] == pytest.approx(bend, rel=1e-6)


def test_unloaded_design_has_no_strain_and_no_poisson_ratio():
    out = evaluate({**SMALL, "field": 0.0})
    assert out["converged"] and out["right_ux"] == 0.0 and math.isnan(out["poisson_ratio"])
    assert out["peak_axial_strain"] < 1e-12 and out["peak_bending_strain"] < 1e-12


def test_mechanical_strain_gives_the_family_sign():
    reentrant = evaluate({**SMALL, "strain": 0.01, "magnetization": "none"})
    hexagonal = evaluate({**SMALL, "strain": 0.01, "magnetization": "none",
                          "family": "hexagonal", "h": 4e-3, "t": 0.5e-3})
    assert reentrant["strain_y"] == pytest.approx(0.01, rel=1e-9)
    assert reentrant["poisson_ratio"] < -0.5 and hexagonal["poisson_ratio"] > 0.5


def test_wrapped_design_measures_the_cylinder():
    out = evaluate({"nx": 4, "ny": 1, "elements_per_strut": 2, "wrap": True})
    assert out["converged"]
    cell = lt.paper_magnetic_cell(t=1e-3)
    assert out["radius"] == pytest.approx(4 * cell.width / (2 * math.pi))
    for k in ("mean_radius_change", "max_radius_change", "axial_strain", "radial_strain",
              "poisson_ratio", "peak_bending_strain"):
        assert math.isfinite(out[k]), k
    assert out["max_radius_change"] >= out["mean_radius_change"]
    assert math.isnan(out["right_ux"])


def test_ratios_and_magnitudes():
    a = evaluate({**SMALL, "h_over_l": 1.5, "t_over_l": 0.25})
    b = evaluate(dict(SMALL))
    assert a["right_ux"] == pytest.approx(b["right_ux"], rel=1e-12)
    half = evaluate({**SMALL, "magnetization_magnitude": 0.5 * designs.PAPER_MAGNITUDE})
    assert 0 < half["right_ux"] < b["right_ux"]
    axial = evaluate({**SMALL, "magnetization": "axial"})  # = the paper's pattern at 60 deg
    assert axial["right_ux"] == pytest.approx(b["right_ux"], rel=1e-3)


@pytest.mark.parametrize("params, match", [
    ({"h": 2e-3}, r"h > 2 l cos\(alpha\)"),
    ({"t": 3e-3}, "strut width"),
    ({"alpha_deg": 95}, "alpha"),
    ({"family": "square"}, r"family: 'square' is not a valid choice; valid choices: 'reentrant'"),
    ({"nx": 0}, "nx: must be >= 1, got 0"),
    ({"nx": 2.5}, "nx: expected an integer"),
    ({"wrap": "yes"}, r"wrap: expected a boolean \(true/false\)"),
    ({"colour": 1}, r"unknown design parameter 'colour'; valid parameters: \["),
    ({"h": 6e-3, "h_over_l": 1.5}, "give h or h_over_l"),
])
def test_invalid_designs_raise_value_error(params, match):
    with pytest.raises(ValueError, match=match):
        evaluate(params)


def test_a_real_sweep_records_valid_and_invalid_designs(tmp_path):
    spec = SweepSpec((Parameter("alpha_deg", values=[30, 60]),
                      Parameter("t", values=[0.5e-3, 1e-3])), fixed=SMALL)
    res = sweep("rodmag.app.designs:evaluate", spec, store=tmp_path / "d.sqlite", workers=1,
                progress=False)
    df = res.to_dataframe().set_index(["alpha_deg", "t"])
    # alpha = 30 deg: h = 6 mm < 2 l cos(alpha) = 6.93 mm, the bow-tie closes
    assert (df.loc[30, "status"] == "invalid").all()
    assert df.loc[30, "error"].str.contains("h > 2 l cos").all()
    assert (df.loc[60, "status"] == "ok").all() and df.loc[60, "converged"].all()
    assert (df.loc[60, "poisson_ratio"] < 0).all()
    with pytest.raises(ValueError, match="unknown parameter 'hh'"):
        sweep(evaluate, [{"hh": 1}], store=tmp_path / "e.sqlite", workers=1, progress=False)
