"""rodmag.app.demo: the S4 table beside the paper, and the magnetic cantilever."""

import math

from rodmag.app import demo
from validation.paper import PAPER


def test_s4_demo_rows(tmp_path):
    rows, png = demo.s4_demo(tmp_path, elements_per_strut=2)
    assert png.exists() and (tmp_path / "s4.vtu").exists()
    assert all(len(r) == 4 and all(isinstance(c, str) for c in r) for r in rows)
    names = [r[0] for r in rows]
    assert "right edge u_x, mean (mm)" in names and "top edge u_y, mean (mm)" in names
    right = rows[names.index("right edge u_x, mean (mm)")]
    assert float(right[1]) == PAPER.s4_right_ux * 1e3  # the paper's value, from validation.paper
    model = float(right[2])
    assert math.isfinite(model) and model > 0


def test_cantilever_demo_matches_the_elastica(tmp_path, capsys):
    png = demo.cantilever_demo(tmp_path, load=3.0, elements=20)
    assert png.exists() and (tmp_path / "cantilever_continuum.vtu").exists()
    lines = capsys.readouterr().out.splitlines()
    rows = [ln.split() for ln in lines if ln.startswith(("continuum", "rotation"))]
    assert len(rows) == 2
    for r in rows:
        assert float(r[5]) < 1e-3  # tip error / L against the elastica at 20 elements


def test_the_planar_cantilever_demo_prints_the_3d_tips(tmp_path, capsys):
    """``rodmag demo`` solves the cantilever with the planar kernel (it bends in its
    plane): the tips it prints are the 3D model's, to the digits printed."""
    def tips(planar):
        demo.cantilever_demo(tmp_path, load=3.0, elements=20, planar=planar)
        out = capsys.readouterr().out
        assert ("the planar kernel" in out) is planar
        return [ln.split()[:3] for ln in out.splitlines()
                if ln.startswith(("continuum", "rotation"))]

    assert tips(True) == tips(False)
