"""TOML case files: schema errors, the example files, run_case outputs, the S4 demo."""

import copy
import json
import math
import tomllib
from pathlib import Path

import pytest

from rodmag.app import cases

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
STUDY_FILES = ["s1_unit_cell.toml", "s2_array.toml", "s4_magnetic.toml", "s5_sweep.toml"]


def _example(name):
    with (EXAMPLES / name).open("rb") as fh:
        return tomllib.load(fh)


@pytest.mark.parametrize("name", STUDY_FILES)
def test_example_files_load(name):
    spec = cases.load_case(EXAMPLES / name)
    assert spec.name == name.split("_")[0].upper()
    cell = spec.cell()  # a valid geometry
    assert cell.t < cell.max_strut_width
    spec.material(), spec.magnetization(), spec.options()


def test_example_values():
    s4 = cases.load_case(EXAMPLES / "s4_magnetic.toml").config
    assert s4["load"]["B"] == (0.0, 0.04, 0.0)
    assert (s4["lattice"]["nx"], s4["lattice"]["ny"]) == (6, 6)
    assert s4["lattice"]["alpha"] == pytest.approx(math.pi / 3)
    s2 = cases.load_case(EXAMPLES / "s2_array.toml").config
    assert (s2["lattice"]["nx"], s2["load"]["type"], s2["lattice"]["h"]) == (10, "strain", 3e-3)


def test_run_s4_example(tmp_path):
    raw = _example("s4_magnetic.toml")
    raw["lattice"]["elements_per_strut"] = 4
    s = cases.run_case(raw, tmp_path)
    assert s["status"]["converged"]
    assert s["final"]["right_mean_ux"] > 0 and s["final"]["top_mean_uy"] > 0
    for f in ("summary.json", "result.vtu", "lattice.png"):
        assert (tmp_path / f).stat().st_size > 0
    assert not (tmp_path / "curve.png").exists()  # one step: no curve
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["final"]["right_mean_ux"] == pytest.approx(s["final"]["right_mean_ux"])
    assert on_disk["inputs"]["lattice"]["t"] == 1e-3


def test_run_s1_example_file(tmp_path):
    s = cases.run_case(EXAMPLES / "s1_unit_cell.toml", tmp_path)
    assert s["status"]["converged"]
    assert len(s["curve"]) == 20
    assert s["curve"][-1]["applied_strain"] == pytest.approx(0.2)
    assert s["final"]["poisson_ratio"] < -1.0
    assert (tmp_path / "curve.png").exists()


def test_run_sweep_small(tmp_path):
    raw = _example("s5_sweep.toml")
    raw["lattice"].update(nx=2, ny=2, elements_per_strut=2)
    raw["load"]["steps"] = 2
    s = cases.run_case(raw, tmp_path)
    assert [r["B_magnitude"] for r in s["curve"]] == pytest.approx([0.0, 0.04, 0.08])
    assert (tmp_path / "curve.png").exists()


def _bad(mutate):
    raw = copy.deepcopy(_example("s4_magnetic.toml"))
    mutate(raw)
    return raw


@pytest.mark.parametrize(
    "mutate, words",
    [
        (lambda r: r["lattice"].update(tt=1e-3), ["lattice.tt", "valid keys in [lattice]", "t,"]),
        (lambda r: r["lattice"].update(nx="six"), ["lattice.nx", "integer", "'six'"]),
        (lambda r: r["lattice"].update(nx=6.0), ["lattice.nx", "integer"]),
        (lambda r: r["lattice"].update(t="1mm"), ["lattice.t", "a number", "strut width", "m"]),
        (lambda r: r["load"].update(B=[0, 0.04]), ["load.B", "3 numbers"]),
        (lambda r: r["load"].update(magnetic_model="dipole"),
         ["load.magnetic_model", "'continuum'", "'rotation'"]),
        (lambda r: r["boundary"].update(roller="glue"),
         ["boundary.roller", "'symmetry'", "'plain'"]),
        (lambda r: r["boundary"].update(sides=["left", "east"]), ["boundary.sides", "'east'"]),
        (lambda r: r["output"].update(png="yes"), ["output.png", "boolean"]),
        (lambda r: r.update(mesh={"n": 1}), ["'mesh'", "valid tables", "lattice"]),
        (lambda r: r.update(lattice=3), ["[lattice] must be a table"]),
        (lambda r: r["lattice"].update(alpha=1.0, alpha_deg=60.0),
         ["lattice.alpha", "lattice.alpha_deg"]),
        (lambda r: r["lattice"].update(family="square"), ["lattice.family", "'re-entrant'"]),
        (lambda r: r["magnetization"].update(pattern="uniform"), ["magnetization.vector"]),
        (lambda r: r["lattice"].update(t=5e-3), ["[lattice]", "strut width t"]),
    ],
)
def test_case_errors_name_the_key(mutate, words, tmp_path):
    with pytest.raises(ValueError) as exc:
        cases.run_case(_bad(mutate), tmp_path)
    for w in words:
        assert w in str(exc.value), str(exc.value)


def test_bad_toml_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[lattice\nt = 1")
    with pytest.raises(ValueError, match="not valid TOML"):
        cases.load_case(p)


def test_planar_studies_example_imports():
    import importlib.util

    spec = importlib.util.spec_from_file_location("planar_studies",
                                                  EXAMPLES / "planar_studies.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # defines main, runs nothing
    assert callable(mod.main)


def test_cylinder_case_runs_and_writes_results(tmp_path):
    import tomllib

    from rodmag.app.cases import run_case

    with open(EXAMPLES / "s6_cylinder.toml", "rb") as fh:
        case = tomllib.load(fh)
    case["lattice"]["elements_per_strut"] = 2
    case["lattice"]["nx"] = 4
    case["lattice"]["ny"] = 2
    case["load"]["steps"] = 2
    summary = run_case(case, tmp_path)
    assert summary["status"]["converged"]
    assert summary["final"]["mean_radius_change"] > 0
    assert summary["final"]["axial_strain"] > 0
    for key in ("vtu", "cylinder_png", "summary"):
        assert Path(summary["files"][key]).exists()
    with open(EXAMPLES / "s3_cylinder.toml", "rb") as fh:
        case3 = tomllib.load(fh)
    case3["lattice"].update(nx=4, ny=2, elements_per_strut=2)
    case3["load"].update(strain=0.01, steps=1)
    s3 = run_case(case3, tmp_path / "s3")
    assert s3["final"]["poisson_ratio"] < 0  # auxetic on the cylinder too
    bad = dict(case, lattice=dict(case["lattice"], wrap="yes"))
    with pytest.raises(ValueError, match="lattice.wrap"):
        run_case(bad, tmp_path / "bad")
