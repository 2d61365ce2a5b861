"""``rodmag demo``: the paper's S4 array beside the paper, and the magnetic cantilever.

:func:`s4_demo` solves the 6 x 6 magnetic array (S4) and returns the rows of its table (paper
value, this model, difference); :func:`cantilever_demo` solves the hard-magnetic cantilever
against the planar elastica. Both write their pictures and VTU files into ``out_dir``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import rodmag as rm
from validation import planar
from validation import plotting as pl
from validation.elastica import magnetic_elastica
from validation.paper import PAPER, paper_material
from validation.plotting import subplots

__all__ = ["s4_demo", "cantilever_demo", "print_table"]


def print_table(rows, headers, out=None):
    """Print ``rows`` under ``headers`` as aligned columns (to ``out``, default stdout)."""
    out = sys.stdout if out is None else out
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(headers)]
    line = "  ".join(str(h).ljust(w) for h, w in zip(headers, widths))
    print(line, file=out)
    print("  ".join("-" * w for w in widths), file=out)
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)), file=out)


def cantilever_demo(out_dir: Path, load: float = 10.0, elements: int = 50,
                    planar: bool = False) -> Path:
    """Hard-magnetic cantilever against the elastica; prints a table, writes a PNG and VTU.

    The cantilever bends in its plane (M along x, B along y). ``planar`` holds every node's
    out-of-plane DOFs (z, theta_x, theta_y), so that the System uses the planar kernel
    (equal to the 3D one on such models to rounding: ``rodmag.planar``); ``rodmag demo``
    does, so that a first run compiles the planar kernels only."""
    mat = paper_material()
    L, B = 15e-3, 0.01
    sec = rm.Section(area=1e-2, I2=1e-12, I3=1e-12, J=2e-12)  # inextensible limit
    M = load * mat.young_modulus * sec.I3 / (sec.area * B * L**2)
    ref = magnetic_elastica(load)
    rows = []
    fig, ax = subplots(figsize=(5.5, 4.5))
    s = np.linspace(0, 1, 400)
    th = ref.theta(s)
    xs = np.concatenate([[0], np.cumsum(np.cos(th[1:]) * np.diff(s))])
    ys = np.concatenate([[0], np.cumsum(np.sin(th[1:]) * np.diff(s))])
    ax.plot(xs * L * 1e3, ys * L * 1e3, "k-", lw=4, alpha=0.25, label="elastica (scipy)")
    for model, style in (("continuum", "C0o-"), ("rotation", "C1.--")):
        c = rm.cantilever(L, sec, mat, elements=elements, magnetization=[M, 0, 0])
        if planar:
            c.network.fix(list(range(c.network.n_nodes)), "z", "rx", "ry")
        res = rm.solve(c.network, rm.UniformField([0, B, 0]), magnetic_model=model)
        ran_planar = res.system.planar
        tip = res.position(c.tip)
        err = np.linalg.norm(tip[:2] / L - ref.tip)
        rows.append((model, f"{tip[0] * 1e3:.4f}", f"{tip[1] * 1e3:.4f}",
                     f"{ref.tip[0] * L * 1e3:.4f}", f"{ref.tip[1] * L * 1e3:.4f}",
                     f"{err:.1e}", res.total_iterations, f"{res.wall_time * 1e3:.1f}"))
        p = res.positions[c.network.rods[0].nodes]
        ax.plot(p[:, 0] * 1e3, p[:, 1] * 1e3, style, ms=3, label=f"rod, {model} model")
        res.write_vtu(out_dir / f"cantilever_{model}.vtu")
    ax.plot([0, L * 1e3], [0, 0], "k:", label="undeformed")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"hard-magnetic cantilever, A M B L^2 / EI = {load:g}")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    png = out_dir / "cantilever.png"
    fig.savefig(png, dpi=120)
    print(f"Hard-magnetic cantilever, L = 15 mm, {elements} elements, B = {B} T along y, "
          f"normalised load {load:g}"
          + (" (in its plane: the planar kernel)" if ran_planar else ""))
    print_table(rows, ["model", "tip x (mm)", "tip y (mm)", "elastica x", "elastica y",
                        "error / L", "Newton its", "time (ms)"])
    return png


def _diff(model: float, paper: float) -> str:
    d = model - paper
    return f"{d:+.3f} ({100.0 * d / paper:+.0f} %)"


def s4_demo(out_dir, *, t: float | None = None, calibrate: bool = False,
         magnetic_model: str = "continuum", elements_per_strut: int = 8):
    """Run S4 (the paper's 6 x 6 magnetic array at 0.04 T) and compare with the paper.

    The strut width is ``t`` if given; else, with ``calibrate=True``, the width found by
    :func:`validation.planar.calibrate_width` when a root exists; else
    :data:`validation.planar.DEFAULT_T_MAGNETIC` (1 mm). Writes ``s4.png`` (undeformed and
    deformed lattice coloured by u_x and u_y, as the paper's Fig. 6) and ``s4.vtu`` into
    ``out_dir``.

    Returns
    -------
    rows : list of (quantity, paper value, this model, difference), all str (mm unless named)
    png_path : Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    note = "given"
    if t is None:
        t, note = planar.DEFAULT_T_MAGNETIC, "default, not in the paper"
        if calibrate:
            cal = planar.calibrate_width(magnetic_model=magnetic_model,
                                         elements_per_strut=elements_per_strut,
                                         predict_sweep=False)
            if cal.found:
                t, note = cal.t, "calibrated to the right edge"
            else:
                note = "default: no width reproduces 3.95 mm"
    r = planar.s4_magnetic(t, magnetic_model=magnetic_model,
                           elements_per_strut=elements_per_strut)
    m = r.measures
    P = PAPER
    mm = 1e3
    W, H = r.geometry.width, r.geometry.height
    rows = [
        ("strut width t (mm)", "not given", f"{t * mm:.3f} ({note})", ""),
        ("magnetic model", "-", magnetic_model, ""),
        ("right edge u_x, mean (mm)", f"{P.s4_right_ux * mm:.2f}", f"{m.right_mean_ux * mm:.3f}",
         _diff(m.right_mean_ux * mm, P.s4_right_ux * mm)),
        ("right edge u_x, max (mm)", f"{P.s4_right_ux * mm:.2f}", f"{m.right_max_ux * mm:.3f}",
         _diff(m.right_max_ux * mm, P.s4_right_ux * mm)),
        ("right edge u_x / width (%)", "8.2", f"{100 * m.right_mean_ux / W:.2f}",
         _diff(100 * m.right_mean_ux / W, 100 * P.s4_right_ux / W)),
        ("top edge u_y, mean (mm)", f"{P.s4_top_uy * mm:.2f}", f"{m.top_mean_uy * mm:.3f}",
         _diff(m.top_mean_uy * mm, P.s4_top_uy * mm)),
        ("top edge u_y, max (mm)", f"{P.s4_top_uy * mm:.2f}", f"{m.top_max_uy * mm:.3f}",
         _diff(m.top_max_uy * mm, P.s4_top_uy * mm)),
        ("top edge u_y / height (%)", f"{100 * P.s4_top_uy / H:.2f}",
         f"{100 * m.top_mean_uy / H:.2f}",
         _diff(100 * m.top_mean_uy / H, 100 * P.s4_top_uy / H)),
        ("converged / Newton iterations", "-",
         f"{r.converged} / {r.newton_iterations}", ""),
        ("solve time (s)", "-", f"{r.wall_time:.2f}", ""),
    ]
    png = pl.plot_lattice_state(
        r.solution, t, r.node_sets["nodes"], out / "s4.png", node_sets=r.node_sets,
        title=f"S4: 6 x 6 array, B = 0.04 T, t = {t * mm:.3g} mm, {magnetic_model} model")
    pl.write_vtu(r.solution, out / "s4.vtu")
    return rows, png
