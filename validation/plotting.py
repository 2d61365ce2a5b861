"""Pictures of the studies (matplotlib Figures outside pyplot: files are written, nothing is shown).

* :func:`plot_lattice_state` -- undeformed and deformed lattice, struts drawn at their width t
  (one quadrilateral per element in data units, a disc of diameter t at every joint), coloured
  by a displacement component or its magnitude (as the paper's Figs. 5 and 6).
* :func:`plot_field_sweep` -- maximum u_x and u_y against B (as the paper's Fig. 7).
* :func:`plot_width_scan` -- S4's right-edge displacement against t with the paper's target.
* :func:`plot_poisson_curve` -- Poisson's ratio against applied strain (S1, S2).
* :func:`write_vtu` -- VTU of the deformed network for ParaView.

Plot coordinates are mm (``scale = 1e3`` times metres); colour bars are in mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .paper import PAPER

__all__ = ["new_figure", "subplots", "strut_polygons", "draw_struts", "plot_lattice_state",
           "plot_field_sweep", "plot_width_scan", "plot_poisson_curve", "write_vtu", "COMPONENTS"]

COMPONENTS = ("x", "y", "magnitude")
_MM = 1.0e3


def new_figure(figsize=None):
    """A :class:`matplotlib.figure.Figure` outside pyplot: no backend is chosen and no global
    state is touched, so the caller's matplotlib set-up is left alone (save with savefig)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def subplots(*args, figsize=None, **kwargs):
    """``(figure, axes)`` like ``pyplot.subplots``, on :func:`new_figure`."""
    fig = new_figure(figsize)
    return fig, fig.subplots(*args, **kwargs)


def _component(u: np.ndarray, component: str) -> np.ndarray:
    if component == "x":
        return u[:, 0]
    if component == "y":
        return u[:, 1]
    if component == "magnitude":
        return np.linalg.norm(u[:, :2], axis=1)
    raise ValueError(f"component must be one of {list(COMPONENTS)}, got {component!r}")


def strut_polygons(positions: np.ndarray, conn: np.ndarray, width: float) -> np.ndarray:
    """Quadrilaterals of width ``width`` about each element, (n_elements, 4, 2) float, m.

    positions : (n_nodes, 3) or (n_nodes, 2) float, m; conn : (n_elements, 2) int.
    """
    p = np.asarray(positions)[:, :2]
    a, b = p[conn[:, 0]], p[conn[:, 1]]
    d = b - a
    n = np.column_stack((-d[:, 1], d[:, 0]))
    n *= (0.5 * width) / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return np.stack((a - n, b - n, b + n, a + n), axis=1)


def _discs(centres: np.ndarray, radius: float, n: int = 16) -> np.ndarray:
    phi = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    ring = radius * np.column_stack((np.cos(phi), np.sin(phi)))
    return centres[:, None, :2] + ring[None, :, :]


def draw_struts(ax, positions, conn, width, joints, values=None, *, cmap="viridis", norm=None,
                colour="0.75", scale: float = _MM):
    """Draw the struts on ``ax``; returns the PolyCollection (for a colour bar).

    positions : (n_nodes, 3) m; conn : (n_elements, 2) int; width : m (strut width t);
    joints : (k,) int, node ids that get a joint disc; values : (n_nodes,) float or None
    (uniform ``colour``). Elements take the mean of their two node values.
    """
    from matplotlib.collections import PolyCollection

    pos = np.asarray(positions)
    polys = [strut_polygons(pos, conn, width) * scale,
             _discs(pos[np.asarray(joints)], 0.5 * width) * scale]
    kw = dict(edgecolors="none", linewidths=0.0)
    if values is None:
        pc_el = PolyCollection(polys[0], facecolors=colour, **kw)
        pc_j = PolyCollection(polys[1], facecolors=colour, **kw)
    else:
        v = np.asarray(values)
        pc_el = PolyCollection(polys[0], array=0.5 * (v[conn[:, 0]] + v[conn[:, 1]]),
                               cmap=cmap, norm=norm, **kw)
        pc_j = PolyCollection(polys[1], array=v[np.asarray(joints)], cmap=cmap,
                              norm=pc_el.norm, **kw)
    ax.add_collection(pc_el)
    ax.add_collection(pc_j)
    return pc_el


def plot_lattice_state(solution, width: float, joints, path=None, *,
                       components=("x", "y"), node_sets=None, title: str = "",
                       show_reference: bool = True):
    """Undeformed lattice plus one deformed panel per displacement component.

    Parameters
    ----------
    solution : rodmag.SolveResult
    width : float, m
        Strut width t (the struts are drawn at this width).
    joints : (k,) int
        Network node ids of the lattice vertices (``node_sets["nodes"]``).
    path : str or Path, optional
        PNG file to write; the figure is closed afterwards. Without it the figure is returned.
    components : sequence of {"x", "y", "magnitude"}
    node_sets : dict, optional
        Boundary sets; the undeformed panel marks the roller sides and, in the deformed
        panels, the outline of the undeformed box is drawn.

    Returns
    -------
    Path (when ``path`` is given) or the matplotlib Figure.
    """
    for c in components:
        _component(np.zeros((1, 3)), c)  # validate
    net = solution.network
    X0 = net.reference_positions
    x = solution.positions
    u = solution.displacements
    conn = solution.system.elements.connectivity
    n_panels = len(components) + 1
    fig, axes = subplots(1, n_panels, figsize=(4.2 * n_panels, 4.0), squeeze=False)
    axes = axes[0]
    draw_struts(axes[0], X0, conn, width, joints)
    axes[0].set_title("undeformed")
    fixed, _ = net.constraint_arrays()
    mark = np.flatnonzero(fixed[:, 0] & ~fixed[:, 1])  # x rollers
    axes[0].plot(X0[mark, 0] * _MM, X0[mark, 1] * _MM, ">", ms=4, color="tab:red", mfc="none")
    mark = np.flatnonzero(fixed[:, 1] & ~fixed[:, 0])  # y rollers / prescribed
    axes[0].plot(X0[mark, 0] * _MM, X0[mark, 1] * _MM, "^", ms=4, color="tab:red", mfc="none")
    lo, hi = X0.min(axis=0), X0.max(axis=0)
    for ax, comp in zip(axes[1:], components, strict=True):
        if show_reference:
            draw_struts(ax, X0, conn, width, joints, colour="0.9")
        pc = draw_struts(ax, x, conn, width, joints, _component(u, comp) * _MM, cmap="jet")
        fig.colorbar(pc, ax=ax, shrink=0.8, label=f"u_{comp} (mm)" if comp != "magnitude"
                     else "|u| (mm)")
        ax.set_title(f"deformed, u_{comp}" if comp != "magnitude" else "deformed, |u|")
        ax.plot([lo[0] * _MM, hi[0] * _MM, hi[0] * _MM, lo[0] * _MM, lo[0] * _MM],
                [lo[1] * _MM, lo[1] * _MM, hi[1] * _MM, hi[1] * _MM, lo[1] * _MM], "k:", lw=0.6)
    for ax in axes:
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _finish(fig, path)


def _finish(fig, path):
    if path is None:
        return fig
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    return path


def plot_field_sweep(sweeps, path=None, *, paper: bool = True, title: str = ""):
    """Maximum u_x and u_y (mm) against B (T) for one or more S5 sweeps (the paper's Fig. 7).

    sweeps : FieldSweepResult or a sequence of them (labelled by magnetic model and t).
    paper : bool
        Mark the paper's S4 values at 0.04 T (right edge 3.95 mm, top edge 2.77 mm).
    """
    if not isinstance(sweeps, (list, tuple)):
        sweeps = [sweeps]
    fig, ax = subplots(figsize=(5.5, 4.0))
    for k, s in enumerate(sweeps):
        c = f"C{k}"
        lab = f"{s.magnetic_model}, t = {s.t * _MM:.3g} mm"
        ax.plot(s.field_values, s.max_ux * _MM, "o-", color=c, label=f"max u_x ({lab})")
        ax.plot(s.field_values, s.max_uy * _MM, "s--", color=c, label=f"max u_y ({lab})")
    if paper:
        ax.plot([PAPER.s4_field], [PAPER.s4_right_ux * _MM], "k*", ms=10, label="paper u_x")
        ax.plot([PAPER.s4_field], [PAPER.s4_top_uy * _MM], "kP", ms=9, label="paper u_y")
    ax.set_xlabel("B (T)")
    ax.set_ylabel("maximum displacement (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title or "S5: maximum displacement against the applied field")
    fig.tight_layout()
    return _finish(fig, path)


def plot_width_scan(scans, path=None, *, target: float | None = None, calibrations=()):
    """S4 mean right-edge (solid) and top-edge (dashed) displacement (mm) against t (mm)."""
    if not isinstance(scans, (list, tuple)):
        scans = [scans]
    fig, ax = subplots(figsize=(5.5, 4.0))
    for k, s in enumerate(scans):
        ax.plot(s.t_values * _MM, s.right_mean_ux * _MM, "o-", color=f"C{k}",
                label=f"right edge u_x, {s.magnetic_model}")
        ax.plot(s.t_values * _MM, s.top_mean_uy * _MM, "s--", color=f"C{k}",
                label=f"top edge u_y, {s.magnetic_model}")
    target = PAPER.s4_right_ux if target is None else target
    ax.axhline(target * _MM, color="k", lw=0.8, label=f"paper right edge {target * _MM:.2f} mm")
    ax.axhline(PAPER.s4_top_uy * _MM, color="k", lw=0.8, ls=":",
               label=f"paper top edge {PAPER.s4_top_uy * _MM:.2f} mm")
    if scans:
        ax.axvline(scans[0].t_max * _MM, color="tab:red", lw=0.8, ls="-.", label="geometric limit")
    for c in calibrations:
        if c.found:
            ax.plot([c.t * _MM], [c.target * _MM], "kx", ms=9)
    ax.set_xlabel("strut width t (mm)")
    ax.set_ylabel("displacement (mm)")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("S4 at B = 0.04 T against the strut width")
    fig.tight_layout()
    return _finish(fig, path)


def plot_poisson_curve(results, path=None):
    """Secant Poisson's ratio against applied strain for S1/S2 MechanicalResults."""
    if not isinstance(results, (list, tuple)):
        results = [results]
    fig, ax = subplots(figsize=(5.5, 4.0))
    for r in results:
        ax.plot(np.r_[0.0, r.applied_strain] * 100,
                np.r_[np.nan, r.poisson_ratio], "o-",
                label=f"{r.nx}x{r.ny}, t = {r.t * _MM:.3g} mm, {r.roller} rollers")
    ax.plot([PAPER.mechanical_strain * 100], [PAPER.mechanical_poisson_ratio], "k*", ms=10,
            label="paper")
    ax.set_xlabel("applied vertical strain (%)")
    ax.set_ylabel("Poisson's ratio -eps_x/eps_y")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _finish(fig, path)


def write_vtu(solution, path) -> Path:
    """VTU of the deformed network (``rodmag.SolveResult.write_vtu``); returns the path."""
    path = Path(path)
    solution.write_vtu(path)
    return path
