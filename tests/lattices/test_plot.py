"""Drawing: smoke test with the Agg backend, output only to tmp_path."""

import pytest

import lattices as lt

matplotlib = pytest.importorskip("matplotlib")


def test_plot_lattice_draws_every_rib(tmp_path):
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = lt.tile(lt.paper_magnetic_cell(t=0.5e-3), 2, 2)
    ax = lt.plot_lattice(g, numbers=True)
    assert len(ax.collections[0].get_segments()) == g.n_ribs
    ax.figure.savefig(tmp_path / "lattice.png")
    assert (tmp_path / "lattice.png").stat().st_size > 0
    plt.close(ax.figure)
