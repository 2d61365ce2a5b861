"""SolveResult in a notebook: a short repr, plot() to a matplotlib Figure (no pyplot)."""

import sys

import numpy as np
from matplotlib.figure import Figure

import rodmag as rm

from .conftest import magnetic_cantilever


def test_repr_is_short_and_says_the_status():
    c, field = magnetic_cantilever(2.0, 8)
    res = rm.solve(c.network, field, steps=2, history=True)
    text = repr(res)
    lines = text.splitlines()
    assert lines[0] == "SolveResult: converged, load factor 1"
    assert "9 nodes, 1 rods, 8 elements" in text and "Newton iterations" in text
    assert "history: 3 states" in text
    assert len(lines) <= 6 and "array(" not in text


def test_repr_of_a_failed_solve():
    c, field = magnetic_cantilever(20.0, 8)
    res = rm.solve(c.network, field, options=rm.SolverOptions(max_iterations=1,
                                                              max_step_cuts=0))
    assert not res.converged and "NOT converged" in repr(res)


def test_plot_is_a_figure_without_pyplot_state():
    had_pyplot = "matplotlib.pyplot" in sys.modules
    c, field = magnetic_cantilever(2.0, 8)
    res = rm.solve(c.network, field)
    fig = res.plot()
    assert isinstance(fig, Figure) and fig.axes[0].name != "3d"  # planar: 2D
    assert len(fig.axes) == 2  # the drawing and its colour bar
    if not had_pyplot:
        assert "matplotlib.pyplot" not in sys.modules
    fig2 = res.plot(color_by=None, reference=False)
    assert len(fig2.axes) == 1


def test_plot_3d_and_into_given_axes():
    c, _ = magnetic_cantilever(2.0, 8, planar=False)
    c.network.add_force(c.tip, force=[0, 0, 1e-6])
    res = rm.solve(c.network, None)
    assert not np.allclose(res.positions[:, 2], 0)
    fig = res.plot()
    assert fig.axes[0].name == "3d"
    own = Figure()
    ax = own.add_subplot()
    assert res.plot(ax=ax, color_by=None) is own
