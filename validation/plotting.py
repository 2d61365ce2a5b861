"""Pictures of the studies (matplotlib Figures outside pyplot: files are written, nothing is shown).

* :func:`plot_lattice_state` -- undeformed and deformed lattice, struts drawn at their width t
  (one quadrilateral per element in data units, a disc of diameter t at every joint), coloured
  by a displacement component or its magnitude (as the paper's Figs. 5 and 6).
* :func:`plot_field_sweep` -- maximum u_x and u_y against B (as the paper's Fig. 7).
* :func:`plot_width_scan` -- S4's right-edge displacement against t with the paper's target.
* :func:`plot_poisson_curve` -- Poisson's ratio against applied strain (S1, S2).
* :func:`plot_cylinder_state` -- undeformed and deformed wrapped lattice in 3D, coloured by the
  radial displacement (S3, S6), both panels on the same limits.
* :func:`write_vtu` -- VTU of the deformed network for ParaView.

Plot coordinates are mm (``scale = 1e3`` times metres); colour bars name their unit. Every
continuous quantity uses a perceptually uniform colormap (viridis by default, ``cmap=`` to
change it); supports carry a legend by kind, the applied field B and the magnetization pattern
are drawn as arrows (:mod:`rodmag.drawing`). Every function that takes ``path`` writes the file
its suffix names (``.png``, ``.pdf``, ``.svg``) and, with ``formats=("png", "pdf", "svg")``,
the same figure in each of them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rodmag.drawing import (
    DEFAULT_COLORMAP,
    draw_field_arrow,
    draw_magnetization,
    draw_supports,
    save_figure,
    thin_ticks,
    uniform_field_vector,
)

from .paper import PAPER

__all__ = ["new_figure", "subplots", "strut_polygons", "draw_struts", "plot_lattice_state",
           "plot_field_sweep", "plot_width_scan", "plot_poisson_curve", "plot_cylinder_state",
           "write_vtu", "save_figure", "COMPONENTS"]

COMPONENTS = ("x", "y", "magnitude")
_MM = 1.0e3


def new_figure(figsize=None, *, layout=None):
    """A :class:`matplotlib.figure.Figure` outside pyplot.

    No backend is chosen and no global state is touched, so the caller's matplotlib set-up is
    left alone (save with :func:`save_figure` or ``savefig``).

    Parameters
    ----------
    figsize : (2,) float, inches, optional
    layout : {"constrained", "tight", None}
        matplotlib's layout engine.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout=layout)


def subplots(*args, figsize=None, layout=None, **kwargs):
    """``(figure, axes)`` like ``pyplot.subplots``, on :func:`new_figure`.

    Parameters
    ----------
    *args, **kwargs
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``nrows, ncols, sharex, ...``).
    figsize : (2,) float, inches, optional
    layout : {"constrained", "tight", None}

    Returns
    -------
    (matplotlib.figure.Figure, Axes or ndarray of Axes)
    """
    fig = new_figure(figsize, layout=layout)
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
    """Quadrilaterals of width ``width`` about each element.

    Parameters
    ----------
    positions : (n_nodes, 3) or (n_nodes, 2) float, m
    conn : (n_elements, 2) int
        Element end nodes.
    width : float, m

    Returns
    -------
    (n_elements, 4, 2) float ndarray, m
        Corners a - n, b - n, b + n, a + n with n the in-plane normal of half the width.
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


def draw_struts(ax, positions, conn, width, joints, values=None, *, cmap=DEFAULT_COLORMAP,
                norm=None, colour="0.75", scale: float = _MM, label=None, gid=None):
    """Draw the struts at their width on ``ax``; returns the element PolyCollection.

    Parameters
    ----------
    ax : matplotlib Axes (2D)
    positions : (n_nodes, 3) float, m
    conn : (n_elements, 2) int
    width : float, m
        Strut width t.
    joints : (k,) int
        Node ids that get a joint disc of diameter ``width``.
    values : (n_nodes,) float, optional
        Colour by these node values (elements take the mean of their two nodes); None: the
        uniform ``colour``.
    cmap : str
        Colormap of ``values`` (perceptually uniform; default viridis).
    norm : matplotlib.colors.Normalize, optional
        Colour limits (share one between compared panels).
    colour : str
    scale : float
        Plot units per metre.
    label, gid : str, optional
        Legend label and artist id of the element collection.

    Returns
    -------
    matplotlib.collections.PolyCollection
        The elements (pass it to ``colorbar``).
    """
    from matplotlib.collections import PolyCollection

    pos = np.asarray(positions)
    polys = [strut_polygons(pos, conn, width) * scale,
             _discs(pos[np.asarray(joints)], 0.5 * width) * scale]
    kw = dict(edgecolors="none", linewidths=0.0)
    if values is None:
        pc_el = PolyCollection(polys[0], facecolors=colour, label=label, gid=gid, **kw)
        pc_j = PolyCollection(polys[1], facecolors=colour, **kw)
    else:
        v = np.asarray(values)
        pc_el = PolyCollection(polys[0], array=0.5 * (v[conn[:, 0]] + v[conn[:, 1]]),
                               cmap=cmap, norm=norm, label=label, gid=gid, **kw)
        pc_j = PolyCollection(polys[1], array=v[np.asarray(joints)], cmap=cmap,
                              norm=pc_el.norm, **kw)
    ax.add_collection(pc_el)
    ax.add_collection(pc_j)
    return pc_el


def _component_label(comp: str) -> str:
    return "|u| (mm)" if comp == "magnitude" else f"u_{comp} (mm)"


def plot_lattice_state(solution, width: float, joints, path=None, *,
                       components=("x", "y"), node_sets=None, title: str = "",
                       show_reference: bool = True, cmap: str = DEFAULT_COLORMAP,
                       shared_colour_scale: bool = True, magnetization: bool = True,
                       field: bool = True, formats=None):
    """Undeformed lattice (supports, M and B) plus one deformed panel per component.

    The undeformed panel marks the supports by kind with a legend, draws one arrow per
    magnetized strut along its reference magnetization and an arrow along the applied field.
    Each deformed panel draws the undeformed lattice in light grey under the deformed one,
    coloured by a displacement component with a colour bar in mm. All panels share their x
    and y limits.

    Parameters
    ----------
    solution : rodmag.SolveResult
    width : float, m
        Strut width t (the struts are drawn at this width).
    joints : (k,) int
        Network node ids of the lattice vertices (``node_sets["nodes"]``).
    path : str or Path, optional
        File to write (``.png``, ``.pdf`` or ``.svg``). Without it the figure is returned.
    components : sequence of {"x", "y", "magnitude"}
    node_sets : dict, optional
        Boundary sets (kept for callers; the supports are read from the network).
    title : str
    show_reference : bool
        Draw the undeformed lattice under each deformed one.
    cmap : str
        Colormap (perceptually uniform: viridis, cividis, ...).
    shared_colour_scale : bool
        One colour scale for every deformed panel (compare u_x with u_y by colour).
    magnetization, field : bool
        Draw the M arrows and the B arrow on the undeformed panel.
    formats : sequence of {"png", "pdf", "svg"}, optional
        Also write these formats beside ``path`` (:func:`save_figure`).

    Returns
    -------
    Path (when ``path`` is given) or matplotlib.figure.Figure
    """
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch

    for c in components:
        _component(np.zeros((1, 3)), c)  # validate
    net = solution.network
    X0 = net.reference_positions
    x = solution.positions
    u = solution.displacements
    conn = solution.system.elements.connectivity
    n_panels = len(components) + 1
    fig, axes = subplots(1, n_panels, figsize=(4.3 * n_panels, 4.6), squeeze=False,
                         sharex=True, sharey=True, layout="constrained")
    axes = axes[0]
    draw_struts(axes[0], X0, conn, width, joints, label="undeformed struts")
    axes[0].set_title("undeformed")
    draw_supports(axes[0], net, X0, scale=_MM, size=16)
    if magnetization:
        draw_magnetization(axes[0], net, scale=_MM)
    B = uniform_field_vector(solution.system.field) if field else None
    lo, hi = np.minimum(X0.min(axis=0), x.min(axis=0)), np.maximum(X0.max(axis=0),
                                                                    x.max(axis=0))
    pad = 0.04 * float((hi - lo)[:2].max()) + 0.5 * width
    vals = {c: _component(u, c) * _MM for c in components}
    norm = None
    if shared_colour_scale and vals:
        vmin = min(float(v.min()) for v in vals.values())
        vmax = max(float(v.max()) for v in vals.values())
        norm = Normalize(vmin, vmax if vmax > vmin else vmin + 1.0)
    for ax, comp in zip(axes[1:], components, strict=True):
        if show_reference:
            draw_struts(ax, X0, conn, width, joints, colour="0.85", label="undeformed",
                        gid="undeformed")
        pc = draw_struts(ax, x, conn, width, joints, vals[comp], cmap=cmap,
                         norm=None if norm is None else Normalize(norm.vmin, norm.vmax),
                         label="deformed", gid="deformed")
        fig.colorbar(pc, ax=ax, shrink=0.8, label=_component_label(comp))
        ax.set_title(f"deformed, u_{comp}" if comp != "magnitude" else "deformed, |u|")
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlim((lo[0] - pad) * _MM, (hi[0] + pad) * _MM)
        ax.set_ylim((lo[1] - pad) * _MM, (hi[1] + pad) * _MM)
        ax.set_xlabel("x (mm)")
    axes[0].set_ylabel("y (mm)")
    handles, labels = axes[0].get_legend_handles_labels()
    if show_reference and len(axes) > 1:
        handles.append(Patch(facecolor="0.85", label="undeformed (under deformed)"))
        labels.append("undeformed (under deformed)")
    if B is not None:
        arrow = draw_field_arrow(axes[0], B, load_factor=solution.load_factor,
                                 where=(0.04, 1.0 - 0.04))
        del arrow
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=min(len(handles), 4),
                   fontsize=7, frameon=False)
    if title:
        fig.suptitle(title)
    return _finish(fig, path, formats)


def _finish(fig, path, formats=None, dpi: float = 150, **savefig_kwargs):
    if path is None:
        return fig
    return save_figure(fig, path, formats=formats, dpi=dpi, **savefig_kwargs)[0]


def plot_field_sweep(sweeps, path=None, *, paper: bool = True, title: str = "", formats=None):
    """Maximum u_x and u_y (mm) against B (T) for one or more S5 sweeps (the paper's Fig. 7).

    Parameters
    ----------
    sweeps : FieldSweepResult or a sequence of them
        Labelled by magnetic model and t.
    path : str or Path, optional
        File to write (suffix picks the format); without it the figure is returned.
    paper : bool
        Mark the paper's S4 values at 0.04 T (right edge 3.95 mm, top edge 2.77 mm).
    title : str
    formats : sequence of {"png", "pdf", "svg"}, optional
        Also write these formats beside ``path``.

    Returns
    -------
    Path (when ``path`` is given) or matplotlib.figure.Figure
    """
    if not isinstance(sweeps, (list, tuple)):
        sweeps = [sweeps]
    fig, ax = subplots(figsize=(5.5, 4.0), layout="constrained")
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
    return _finish(fig, path, formats)


def plot_width_scan(scans, path=None, *, target: float | None = None, calibrations=(),
                    formats=None):
    """S4 mean right-edge (solid) and top-edge (dashed) displacement (mm) against t (mm).

    Parameters
    ----------
    scans : WidthScan or a sequence of them
    path : str or Path, optional
        File to write (suffix picks the format); without it the figure is returned.
    target : float, m, optional
        Right-edge target line (default the paper's 3.95 mm).
    calibrations : sequence of WidthCalibration
        Found widths are marked with a cross.
    formats : sequence of {"png", "pdf", "svg"}, optional

    Returns
    -------
    Path (when ``path`` is given) or matplotlib.figure.Figure
    """
    if not isinstance(scans, (list, tuple)):
        scans = [scans]
    fig, ax = subplots(figsize=(5.5, 4.0), layout="constrained")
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
    return _finish(fig, path, formats)


def plot_poisson_curve(results, path=None, *, formats=None):
    """Secant Poisson's ratio against applied strain for S1/S2 results.

    Parameters
    ----------
    results : MechanicalResult or a sequence of them
    path : str or Path, optional
        File to write (suffix picks the format); without it the figure is returned.
    formats : sequence of {"png", "pdf", "svg"}, optional

    Returns
    -------
    Path (when ``path`` is given) or matplotlib.figure.Figure
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    fig, ax = subplots(figsize=(5.5, 4.0), layout="constrained")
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
    return _finish(fig, path, formats)


def plot_cylinder_state(res, radius: float, path=None, *, name: str = "", scale: float = 1.0,
                        cmap: str = DEFAULT_COLORMAP, supports: bool = True,
                        field: bool = True, formats=None):
    """Undeformed and deformed wrapped lattice in 3D, coloured by the radial displacement.

    Both panels have the same x, y and z limits (and box aspect), at most four ticks per axis;
    the deformed panel draws the undeformed lattice in light grey underneath and has a colour
    bar of u_r in mm; the undeformed panel marks the supports by kind and the applied field.

    Parameters
    ----------
    res : rodmag.SolveResult
        A solved wrapped lattice (axis along z through the origin).
    radius : float, m
        Reference radius R; u_r = sqrt(x^2 + y^2) - R.
    path : str or Path, optional
        File to write (suffix picks the format); without it the figure is returned.
    name : str
        Prefix of the panel titles.
    scale : float
        Displacement magnification of the deformed panel (1: true scale).
    cmap : str
    supports, field : bool
        Mark the supports by kind; draw an arrow along the (uniform) applied field.
    formats : sequence of {"png", "pdf", "svg"}, optional

    Returns
    -------
    Path (when ``path`` is given) or matplotlib.figure.Figure
    """
    from matplotlib.colors import Normalize
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    net = res.network
    X0 = net.reference_positions
    X = res.positions
    conn = res.system.elements.connectivity
    ur_nodes = np.hypot(X[:, 0], X[:, 1]) - radius
    ur_el = 0.5 * (ur_nodes[conn[:, 0]] + ur_nodes[conn[:, 1]]) * _MM
    Xs = X0 + scale * (X - X0)
    both = np.vstack([X0, Xs]) * _MM
    lim = float(np.abs(both[:, :2]).max()) * 1.05
    zlo, zhi = float(both[:, 2].min()), float(both[:, 2].max())
    zpad = 0.03 * max(zhi - zlo, 1e-9)
    limits = ((-lim, lim), (-lim, lim), (zlo - zpad, zhi + zpad))
    fig = new_figure(figsize=(10, 5.6), layout="constrained")
    norm = Normalize(float(ur_el.min()), float(ur_el.max()) if ur_el.max() > ur_el.min()
                     else float(ur_el.min()) + 1.0)
    suffix = "" if scale == 1.0 else f" (displacements x {scale:g})"
    for k, (P, title) in enumerate(((X0, "undeformed"), (Xs, "deformed" + suffix))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        segs = np.stack([P[conn[:, 0]], P[conn[:, 1]]], axis=1) * _MM
        if k == 0:
            lc = Line3DCollection(segs, colors="0.45", linewidths=1.0, gid="undeformed")
        else:
            ref = np.stack([X0[conn[:, 0]], X0[conn[:, 1]]], axis=1) * _MM
            ax.add_collection3d(Line3DCollection(ref, colors="0.85", linewidths=0.8,
                                                 gid="undeformed", label="undeformed"))
            lc = Line3DCollection(segs, cmap=cmap, norm=norm, linewidths=1.5, gid="deformed")
            lc.set_array(ur_el)
        ax.add_collection3d(lc)
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        ax.set_zlim(*limits[2])
        ax.set_box_aspect((1, 1, (limits[2][1] - limits[2][0]) / (2 * lim)))
        thin_ticks(ax)
        ax.tick_params(labelsize=7, pad=1)
        ax.set_xlabel("x (mm)", labelpad=2)
        ax.set_ylabel("y (mm)", labelpad=2)
        ax.set_zlabel("z (mm)", labelpad=2)
        ax.set_title(f"{name} {title}".strip())
        if k == 0:
            if supports:
                draw_supports(ax, net, X0, scale=_MM, size=10)
            B = uniform_field_vector(res.system.field) if field else None
            if B is not None:
                draw_field_arrow(ax, B, load_factor=res.load_factor)
            handles, labels = ax.get_legend_handles_labels()
            if handles:
                ax.legend(handles, labels, fontsize=7, loc="upper left", frameon=False)
        else:
            fig.colorbar(lc, ax=ax, shrink=0.6, label="radial displacement u_r (mm)")
    return _finish(fig, path, formats, dpi=130, bbox_inches="tight")


def write_vtu(solution, path) -> Path:
    """VTU of the network (:meth:`rodmag.SolveResult.write_vtu`).

    Parameters
    ----------
    solution : rodmag.SolveResult
    path : str or Path

    Returns
    -------
    Path
    """
    path = Path(path)
    solution.write_vtu(path)
    return path
