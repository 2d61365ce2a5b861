"""The cross-validation report: rod model against continuum FEM, closed forms and the paper.

``run_validation(out_dir, quick=False)`` runs every study, writes PNG figures, ``report.md`` and
``report.html`` (the same content; the HTML is produced by a small built-in Markdown subset
converter, no extra dependency) into ``out_dir`` and returns the path of ``report.md``.
``quick=True`` runs coarse versions (coarse meshes, few field values, stocky cells only) in well
under two minutes; the full run takes of the order of half an hour on one core.

Sections: inputs and code version; targets; S7 cantilevers (four cases, stiff and soft
composite); mesh convergence of both models; the unit cell (S1, S4) rod against continuum with
the speed ratio; the paper's studies S1 to S7 beside the paper's numbers; a discussion of every
difference above 5 %.
"""

from __future__ import annotations

import datetime as _dt
import html
import math
import platform
import subprocess
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from markdown_it import MarkdownIt

import lattices
from rodmag.drawing import save_figure

from . import cylinder as cy
from . import discretisation, joints, s4_continuum, s7
from . import planar as pl
from . import unit_cell as uc
from .fem import FEMProblem, NeoHookeanMagnet, SolverOptions, box_mesh, clamp, traction_load
from .paper import PAPER, PAPER_S3, PAPER_S6
from .plotting import subplots

__all__ = ["run_validation", "ValidationReport", "markdown_to_html", "code_version"]

THRESHOLD = 0.05  # differences above this (relative) are discussed


# ---------------------------------------------------------------------------- helpers
def _git(args, cwd) -> str | None:
    try:
        r = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def code_version(cwd=None) -> dict:
    """rodmag version (package metadata) and the git commit of the checkout the report is run
    from: the working directory's (``cwd``, default the current one), else the package's."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    try:
        out["rodmag"] = version("rodmag")
    except PackageNotFoundError:
        out["rodmag"] = "not installed"
    out["git"] = "not a git checkout"
    for root in (Path.cwd() if cwd is None else Path(cwd), Path(__file__).resolve().parent):
        head = _git(["rev-parse", "HEAD"], root)
        if head:
            dirty = _git(["status", "--porcelain", "--untracked-files=no"], root)
            out["git"] = head + (" (working tree has uncommitted changes)" if dirty else "")
            out["checkout"] = _git(["rev-parse", "--show-toplevel"], root) or str(root)
            break
    import numpy
    import scipy

    out["python"] = platform.python_version()
    out["numpy"] = numpy.__version__
    out["scipy"] = scipy.__version__
    return out


def _rel(a, b) -> float:
    """(a - b) / |b|, nan if b == 0."""
    a, b = float(a), float(b)
    return (a - b) / abs(b) if b != 0 and math.isfinite(a) and math.isfinite(b) else math.nan


def _pct(x) -> str:
    return "n/a" if not math.isfinite(x) else f"{100 * x:+.2f} %"


def _f(x, nd=4) -> str:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(x):
        return "n/a"
    return f"{x:.{nd}g}"


def _table(header, rows) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    lines.append("")
    return lines




class _Report:
    def __init__(self, out_dir: Path):
        self.out = out_dir
        self.lines: list[str] = []
        self.differences: list[tuple[str, float, str]] = []  # (what, rel diff, explanation key)
        self.targets: list[tuple[str, str, str, str]] = []
        self.timings: list[tuple[str, float]] = []
        self.failures: list[tuple[str, str]] = []  # (section, error): findings, exit non-zero

    def add(self, *lines):
        self.lines.extend(lines)

    def figure(self, fig, name, caption):
        path = self.out / name
        # PNG for the report's pages, PDF beside it for print (rodmag.drawing.save_figure)
        save_figure(fig, path, formats=("png", "pdf"), dpi=110, bbox_inches="tight")
        self.add(f"![{caption}]({name})", "", f"*{caption}*", "")

    def note_difference(self, what, rel, key):
        if math.isfinite(rel) and abs(rel) > THRESHOLD:
            self.differences.append((what, rel, key))

    def section(self, title, func, *args):
        t0 = time.perf_counter()
        try:
            func(self, *args)
        except Exception as exc:  # noqa: BLE001 - a failing study is a finding of the report
            self.failures.append((title, f"{exc.__class__.__name__}: {exc}"))
            self.add(f"**{title}: FAILED** ({exc.__class__.__name__}: {exc})", "",
                     "```", traceback.format_exc(limit=3).strip(), "```", "")
        self.timings.append((title, time.perf_counter() - t0))


# ---------------------------------------------------------------------------- discretisation
def _discretisation_section(rep: _Report, quick: bool):
    rep.add("## Discretisation error of the rod network where sweeps run", "",
            "Elements per strut against the Richardson value of the corrected element's three "
            "finest meshes (`validation.discretisation`). *plain*: the SE(3) element alone; "
            "*corrected*: with the residual bending flexibility (MacNeal's shear-compliance "
            "correction, the default). The design evaluator uses 8 elements per strut.", "")
    rows = []
    for d in discretisation.discretisation_study(quick=quick):
        for n, a, b in zip(d.elements, d.relative_error("plain"), d.relative_error("corrected"),
                           strict=True):
            rows.append((d.quantity, n, _pct(a), _pct(b)))
        rows.append((d.quantity, "reference", _f(d.reference, 6),
                     f"+/- {_f(d.reference_error, 2)}"))
        at8 = dict(zip(d.elements.tolist(), d.relative_error("corrected"), strict=True)).get(8)
        if at8 is not None:
            rep.targets.append((f"{d.quantity}: discretisation error at the design default (8 "
                                "elements per strut)", _pct(at8), "0.5 %",
                                "met" if abs(at8) <= 0.005 else "missed"))
    rep.add(*_table(["quantity", "elements per strut", "plain element", "corrected element"],
                    rows))


# ---------------------------------------------------------------------------- joints
#: the acceptance bounds of the joint study: validity-map key, label
_JOINT_TIERS = (("t/l<=0.1", "2 % for t/l <= 0.1"), ("t/l<=0.25", "5 % for t/l <= 0.25"))


def _joints_section(rep: _Report, quick: bool):
    rep.add("## Joint models and the validity map", "",
            "Rod networks with each joint model against the converged body-fitted continuum "
            "on the S1 and S4 cells, the re-entrant cell at alpha = 70 deg and the hexagonal "
            "cell, t/l from 0.05 to 0.5 (`validation.joints`; continuum values from the shipped "
            "cache `validation/data/joints_continuum.json`, computed where missing in a full "
            "run). The validity map shows, for each cell, where a sweep over t/l can be "
            "trusted.", "")
    out = joints.joints_report(rep.out, quick=False, compute=not quick)  # quick: the cache
    rep.add(out["markdown"], "")
    if out["figure"] is not None:
        rep.add(f"![validity map]({Path(out['figure']).name})", "",
                "*Rod error against t/l, plain network and joint model side by side.*", "")
    default = out["map"].get(lattices.DEFAULT_JOINT_MODEL, {})
    for key, label in _JOINT_TIERS:
        r = default.get(key)
        if r is None or not math.isfinite(r["max_error"]):
            continue
        best = min(out["map"], key=lambda m: out["map"][m][key]["max_error"])
        b = out["map"][best][key]["max_error"]
        rep.targets.append((f"rod ({lattices.DEFAULT_JOINT_MODEL} joints) vs converged continuum "
                            f"within {label} (S1, S4, alpha 70, hexagonal; 1 mm deep)",
                            f"{100 * r['max_error']:.2f} % (best model: {best}, "
                            f"{100 * b:.2f} %)", f"{100 * r['tolerance']:g} %",
                            "met" if r["met"] else "missed"))
    refs = [(r.case, r.t_over_l, r.quantity, abs(r.continuum_error / r.continuum))
            for st in (out["study"], out.get("plane_stress_study") or {"rows": []})
            for r in st["rows"] if r.continuum and math.isfinite(r.continuum_error)]
    if refs:
        ok = sum(e <= 0.005 for *_, e in refs)
        w = max(refs, key=lambda x: x[3])
        rep.targets.append(("joint-study continuum references (both depths): Richardson error "
                            "estimate <= 0.5 %", f"{ok} of {len(refs)} met; worst "
                            f"{100 * w[3]:.2f} % ({w[0]} t/l = {w[1]:g} {w[2]})", "0.5 %",
                            "met" if ok == len(refs) else "missed"))
    thin = out.get("plane_stress_map") or {}
    for key, label in _JOINT_TIERS:
        if not thin:
            break
        best = min(thin, key=lambda m: thin[m][key]["max_error"])
        r = thin[best][key]
        rep.targets.append((f"in-plane joint alone (plane-stress continuum, b = t/4): best rod "
                            f"model within {label}", f"{100 * r['max_error']:.2f} % ({best})",
                            f"{100 * r['tolerance']:g} %", "met" if r["met"] else "missed"))


def _s4_readings(rep: _Report):
    """S4's unknown field: which (|B|, direction) readings reproduce both of the paper's
    numbers (rod, default joints; ``validation.planar.field_readings``)."""
    readings = pl.field_readings(fields=(0.01, 0.015, 0.02, 0.04),
                                 angles_deg=(-30.0, -15.0, 0.0, 15.0, 30.0))
    rep.add("**Readings of the unstated planar field.** For each |B| and in-plane direction "
            "(angle from +y toward +x), the strut width that gives the paper's right edge "
            "(3.95 mm) and the top edge there against the paper's 2.77 mm (rod, default "
            "joints, continuum magnetic model; `validation.planar.field_readings`):", "")
    rows = [(f"{1e3 * r.field:g}", f"{math.degrees(r.angle):+.0f}",
             "-" if not math.isfinite(r.t) else f"{1e3 * r.t:.3f}",
             "-" if not math.isfinite(r.top_uy) else f"{1e3 * r.top_uy:.3f}",
             "-" if not math.isfinite(r.top_difference) else _pct(r.top_difference))
            for r in readings]
    rep.add(*_table(["|B| (mT)", "direction (deg)", "t (mm)", "top u_y there (mm)",
                     "vs paper"], rows))
    both = [r for r in readings if math.isfinite(r.top_difference)
            and abs(r.top_difference) <= 0.05]
    rep.add("Readings within 5 % on both numbers: " + (", ".join(
        f"{1e3 * r.field:g} mT at {math.degrees(r.angle):+.0f} deg (t = {1e3 * r.t:.2f} mm)"
        for r in both) if both else "none") + ". The two numbers fix a one-parameter family of "
        "readings, not one: the data cannot tell |B| from its direction.", "")
    rep.s4_readings = readings


# ---------------------------------------------------------------------------- S4 continuum
def _s4_continuum_section(rep: _Report, quick: bool):
    rep.add("## S4 re-answered by the continuum", "",
            "The paper's whole 6 x 6 array (rollers left and bottom, its magnetization, B = 0.04 T "
            "along +y, depth 1 mm) with the body-fitted continuum (`validation.s4_continuum`; "
            "the array runs are cached in `validation/data/s4_continuum.json` with their inputs "
            "and code commit, and are recomputed only on request: each takes minutes to an hour "
            "here). Continuum values on the finest array mesh, their error-corrected value and "
            "the signed error of the finest value (from three nested array meshes where they "
            "were affordable, else from the S4 unit cell's convergence at the same t and h); "
            "beside them the rod network at 8 elements per strut, plain and with the default "
            "joint model, and the paper.", "")
    study = s4_continuum.s4_continuum_study(recompute=False)
    mm = 1e3
    models = sorted({k for r in study.rows for k in r.rod})
    rows = []
    for r in study.rows:
        rod = [f"{r.rod[m]['right_ux'] * mm:.3f} / {r.rod[m]['top_uy'] * mm:.3f} "
               f"({_pct(_rel(r.rod[m]['right_ux'], r.right_ux_extrapolated))} / "
               f"{_pct(_rel(r.rod[m]['top_uy'], r.top_uy_extrapolated))})"
               if m in r.rod else "-" for m in models]
        rows.append((f"{r.t * mm:.3f}", f"{r.element_size * mm:.3g}", r.n_dofs,
                     f"{r.right_ux * mm:.3f} -> {r.right_ux_extrapolated * mm:.3f} "
                     f"({100 * r.right_ux_error:+.1f} %)",
                     f"{r.top_uy * mm:.3f} -> {r.top_uy_extrapolated * mm:.3f} "
                     f"({100 * r.top_uy_error:+.1f} %)", r.error_kind, *rod,
                     f"{study.paper_right_ux * mm:.2f} / {study.paper_top_uy * mm:.2f}"))
    rep.add(*_table(["t (mm)", "h (mm)", "DOFs", "continuum right u_x (mm)",
                     "continuum top u_y (mm)", "error from", *[f"rod {m} (mm, vs continuum)"
                                                             for m in models],
                     "paper (mm)"], rows))
    rep.add(study.match.get("message", ""), "")
    if not quick:
        _s4_readings(rep)
    worst = {m: max(abs(_rel(r.rod[m]["right_ux"], r.right_ux_extrapolated)) for r in study.rows
                    if m in r.rod) for m in models}
    for m, w in worst.items():
        rep.note_difference(f"S4 array, rod ({m}) vs continuum, right u_x", w, "joints")
    default = lattices.DEFAULT_JOINT_MODEL
    if default in worst:
        # the right edge is a small difference of large motions at stocky t (0.4 mm of a 3.4 mm
        # motion at t = 2 mm): measured also against the array's motion max(|u_x|, |u_y|)
        scaled = max(max(abs(r.rod[default][k] - v) for k, v in
                         (("right_ux", r.right_ux_extrapolated), ("top_uy", r.top_uy_extrapolated)))
                     / max(abs(r.right_ux_extrapolated), abs(r.top_uy_extrapolated))
                     for r in study.rows if default in r.rod)
        rep.targets.append((f"S4 6 x 6 array: rod ({default} joints) vs the continuum, right u_x, "
                            "t = 1 to 2 mm (largest; in brackets both edges against the array's "
                            "larger edge motion)",
                            f"{100 * worst[default]:.1f} % ({100 * scaled:.1f} %)", "5 %",
                            "met" if worst[default] <= 0.05 else "missed"))


# ---------------------------------------------------------------------------- S7
def _s7_params(quick: bool, material=None):
    p = s7.S7Parameters(material=material or s7.ZHAO_2019)
    if quick:
        p = replace(p, fem_divisions=(8, 3, 1), n_fields=2, rod_elements=16,
                    fem_clamps=("consistent",))
    return p


def _s7_section(rep: _Report, quick: bool):
    p = _s7_params(quick)
    rep.add("## S7: the four magnetized cantilevers (seed Sec. 4)", "",
            "Beam 15 x 5 x 1.5 mm along x, clamped at x = 0, uniform B along +z (the 1.5 mm "
            "direction), uniform M along +x, -x, +y or -y. Definitions of the models, the roots "
            "and the measured quantities: `validation/s7.py` (module docstring). `fem` is the "
            "continuum model with the rod-consistent root (plane root section free to contract "
            "laterally for bending; rigid in-plane but free to warp for torsion), `fem_encastre` "
            "the paper's fully clamped root (u = 0 on the root face).", "")
    rep.add("Parameters:", "")
    rep.add(*_table(["parameter", "value"], [(k, v) for k, v in p.as_dict().items()]))
    fem_cases = ("bend_up", "twist_pos") if quick else tuple(s7.S7_CASES)
    results = {}
    for case in s7.S7_CASES:
        results[case] = s7.s7_case(case, p, fem=case in fem_cases)
    _s7_plots(rep, results, "s7_stiff", p.material.name)
    _s7_tables(rep, results, "stiff composite")
    _s7_signs(rep, results)
    _s7_extrapolated(rep, results, p, quick)
    # soft variant
    ps = _s7_params(quick, s7.SOFT_ECOFLEX)
    rep.add("### Soft variant (mu = 60 kPa)", "", f"Material: {ps.material.citation}.", "")
    soft_cases = ("bend_up", "twist_pos")
    soft = {c: s7.s7_case(c, ps, fem=not quick or c == "bend_up") for c in soft_cases}
    _s7_plots(rep, soft, "s7_soft", ps.material.name)
    _s7_tables(rep, soft, "soft composite")
    rep.s7 = results
    rep.s7_soft = soft


def _s7_extrapolated(rep, results, params, quick):
    """Rod against the per-field Richardson extrapolation of the continuum (consistent root),
    the continuum's own error estimate beside every difference (full mode: bend_up and
    twist_pos; bend_down and twist_neg are their mirror images, checked by the sign table)."""
    rep.s7_extrapolated = {}
    if quick:
        return
    rep.add("### S7 against the extrapolated continuum", "",
            "Continuum (consistent root) at every field on the meshes "
            f"{', '.join(str(m) for m in s7.EXTRAPOLATION_MESHES)}, Richardson-extrapolated per "
            "field (`validation.s7.fem_extrapolated_curve`); `+/-` is the extrapolation's error "
            "estimate (|finest - extrapolated|, or the range of the three meshes where the "
            "convergence is not monotone). bend_down and twist_neg are the mirror images.", "")
    rows = []
    for case in ("bend_up", "twist_pos"):
        ex = s7.fem_extrapolated_curve(params, case)
        rep.s7_extrapolated[case] = ex
        res = results[case]
        rod_a = res.primary("rod_continuum")
        rod_d = res.deflection("rod_continuum")
        items = [("tip rotation (deg)" if ex.kind == "bending" else "twist (deg)", "angle",
                  rod_a, np.degrees)]
        if ex.kind == "bending":
            items.append(("tip deflection z (mm)", "deflection", rod_d, lambda v: 1e3 * v))
        for i, B in enumerate(ex.fields):
            for label, q, rod, unit in items:
                v0, e = ex.extrapolated[q][i], ex.error[q][i]
                rows.append((case, f"{1e3 * B:.3g}", label, _f(unit(rod[i]), 5),
                             _f(unit(ex.values[q][i, 1]), 5),
                             f"{_f(unit(v0), 5)} +/- {100 * e / abs(v0):.2f} %",
                             "yes" if ex.monotone[q][i] else "no", _pct(_rel(rod[i], v0))))
    rep.add(*_table(["case", "B (mT)", "quantity", "rod", f"FEM {s7.EXTRAPOLATION_MESHES[1]}",
                     "FEM extrapolated", "monotone", "rod vs extrapolated"], rows))


def _s7_plots(rep, results, stem, title):
    fig, axes = subplots(1, 3, figsize=(15, 4.2))
    styles = {"fem": ("k", "o", "-"), "fem_encastre": ("0.5", "s", "--"),
              "rod_continuum": ("C0", "", "-"), "rod_rotation": ("C1", "", "--"),
              "elastica": ("C2", "", ":")}
    for case, res in results.items():
        ax_rot = axes[0] if res.kind == "bending" else axes[2]
        for name, c in res.curves.items():
            col, mk, ls = styles[name]
            B = np.concatenate([[0.0], c.fields]) * 1e3
            y = np.degrees(np.concatenate([[0.0], res.primary(name)]))
            lab = name if case in ("bend_up", "twist_pos") else None
            ax_rot.plot(B, y, color=col, marker=mk, ls=ls, label=lab)
            if res.kind == "bending":
                axes[1].plot(B, 1e3 * np.concatenate([[0.0], res.deflection(name)]), color=col,
                             marker=mk, ls=ls, label=lab)
    axes[0].set(xlabel="B (mT)", ylabel="tip rotation (deg)", title="bending (M along +-x)")
    axes[1].set(xlabel="B (mT)", ylabel="tip deflection along B (mm)", title="bending")
    axes[2].set(xlabel="B (mT)", ylabel="twist (deg)", title="torsion (M along +-y)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.axhline(0, color="k", lw=0.5)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"S7 cantilevers, {title}")
    rep.figure(fig, f"{stem}.png", f"S7 ({title}): tip rotation, tip deflection and twist "
                                    "against B for every model (upper curves: +x / +y, lower: "
                                    "-x / -y)")


def _s7_tables(rep, results, label):
    for case, res in results.items():
        if "fem" not in res.curves:
            rep.add(f"**{case}** ({label}): continuum not run in this mode; rod models only.", "")
        rows = []
        ref_name = "elastica"
        for i, B in enumerate(res.curves["rod_continuum"].fields):
            items = [("tip rotation (deg)",
                      lambda n, i=i, res=res: np.degrees(res.curves[n].tip_rotation[i]))]
            if res.kind == "bending":
                items.append(("tip deflection z (mm)",
                              lambda n, i=i, res=res: 1e3 * res.curves[n].tip_deflection[i, 2]))
                items.append(("tip displacement x (mm)",
                              lambda n, i=i, res=res: 1e3 * res.curves[n].tip_deflection[i, 0]))
            else:
                items = [("twist (deg)",
                          lambda n, i=i, res=res: np.degrees(res.curves[n].twist[i]))]
            for qname, get in items:
                rod = get("rod_continuum")
                fem = get("fem") if "fem" in res.curves else math.nan
                enc = get("fem_encastre") if "fem_encastre" in res.curves else math.nan
                ref = get(ref_name)
                rot = get("rod_rotation")
                d = _rel(rod, fem)
                rows.append((f"{1e3 * B:.3g}", qname, _f(rod), _f(fem), _f(ref), _pct(d),
                             _f(rot), _f(enc), _pct(_rel(rod, enc))))
                key = "s7_encastre"
                rep.note_difference(f"S7 {label} {case} B = {1e3 * B:.3g} mT {qname}: rod vs "
                                    "continuum (consistent root)", d, "s7_consistent")
                rep.note_difference(f"S7 {label} {case} B = {1e3 * B:.3g} mT {qname}: rod vs "
                                    "continuum (encastre root)", _rel(rod, enc), key)
        rep.add(f"**{case}** ({label}, M along {res.magnetization.round(0).tolist()} A/m)", "")
        rep.add(*_table(["B (mT)", "quantity", "rod (continuum-consistent)", "continuum FEM",
                         "reference (elastica)", "rel. diff rod vs FEM", "rod (rotation-only)",
                         "FEM encastre", "rel. diff rod vs encastre"], rows))
        times = [(n, f"{c.wall_time:.3f}", "yes" if c.converged else f"no: {c.message}")
                 for n, c in res.curves.items()]
        if "fem" in res.curves:
            ratio = res.curves["fem"].wall_time / res.curves["rod_continuum"].wall_time
            times.append(("ratio FEM / rod_continuum", f"{ratio:.0f}", ""))
        rep.add(*_table(["model", "wall time of the sweep (s)", "converged"], times))


def _s7_signs(rep, results):
    rows = []
    for case, res in results.items():
        v = res.primary("rod_continuum")[-1]
        fem = res.primary("fem")[-1] if "fem" in res.curves else math.nan
        expect = {"bend_up": "> 0 (toward +B)", "bend_down": "< 0", "twist_pos": "> 0",
                  "twist_neg": "< 0"}[case]
        rows.append((case, expect, _f(np.degrees(v)), _f(np.degrees(fem))))
    rep.add("Directions (largest field; the seed's Fig. 11: each beam turns so that M aligns "
            "with B):", "")
    rep.add(*_table(["case", "expected sign", "rod (deg)", "FEM (deg)"], rows))


# ---------------------------------------------------------------------------- convergence
def _convergence_section(rep: _Report, quick: bool):
    p = _s7_params(quick)
    rep.add("## Mesh convergence", "")
    rod_b = s7.rod_convergence(p, "bend_up", elements=(2, 4, 8, 16) if quick else
                               (2, 4, 8, 16, 32, 64))
    rod_t = s7.rod_convergence(p, "twist_pos", elements=(2, 4, 8, 16) if quick else
                               (2, 4, 8, 16, 32, 64))
    meshes = ((4, 2, 1), (6, 2, 1), (8, 3, 1)) if quick else \
        ((4, 2, 1), (8, 3, 1), (12, 4, 2), (16, 6, 2), (24, 8, 2))
    fem_b = s7.fem_convergence(p, "bend_up", meshes=meshes)
    fig, axes = subplots(1, 2, figsize=(11, 4))
    for c, lab in ((rod_b, "bending"), (rod_t, "twist")):
        axes[0].loglog(c.sizes, c.errors, "o-", label=f"{lab}: rate {c.rate:.2f}")
    axes[0].set(xlabel="rod elements", ylabel="relative error of the tip angle",
                title="rod (vs 256 elements), largest S7 field")
    axes[0].legend()
    axes[0].grid(alpha=0.3, which="both")
    axes[1].plot(fem_b.sizes, np.degrees(fem_b.values), "ks-", label="FEM Q2/P1-disc")
    axes[1].axhline(np.degrees(fem_b.reference), color="k", ls=":", label="extrapolated")
    axes[1].axhline(np.degrees(rod_b.reference), color="C0", ls="--", label="rod (converged)")
    axes[1].set(xlabel="elements along the length (mesh nx x ny x nz)",
                ylabel="tip rotation (deg)", title="continuum, bend_up, largest field")
    axes[1].legend()
    axes[1].grid(alpha=0.3)
    rep.figure(fig, "convergence_s7.png", "Mesh convergence of the rod (left) and of the "
                                          "continuum (right) on the S7 bending cantilever")
    rel = _rel(rod_b.reference, fem_b.reference)
    fem_err = fem_b.reference_error / abs(fem_b.reference)
    rep.targets.append(("S7 bend_up tip rotation at the largest field: converged rod vs the "
                        "extrapolated continuum (its own error estimate beside)",
                        f"{_pct(rel)} (continuum +/- {100 * fem_err:.2f} %)", "2 %",
                        "met" if abs(rel) + fem_err <= 0.02 else
                        ("met within the continuum's error" if abs(rel) - fem_err <= 0.02
                         else "missed")))
    rows = [("rod", f"{n} el.", _f(np.degrees(v), 7), _pct(e), f"{t:.4f}", d)
            for n, v, e, t, d in zip(rod_b.sizes, rod_b.values, rod_b.errors, rod_b.wall_times,
                                     rod_b.n_dofs, strict=True)]
    rows += [("FEM", lab, _f(np.degrees(v), 7), _pct(e), f"{t:.2f}", d)
             for lab, v, e, t, d in zip(fem_b.labels, fem_b.values, fem_b.errors,
                                        fem_b.wall_times, fem_b.n_dofs, strict=True)]
    rep.add(f"Tip rotation of bend_up at B = {1e3 * rod_b.field:.3g} mT. Rod reference: 256 "
            f"elements ({np.degrees(rod_b.reference):.5f} deg), observed rate {rod_b.rate:.2f}. "
            f"FEM reference: Richardson extrapolation ({np.degrees(fem_b.reference):.5f} deg).",
            "")
    rep.add(*_table(["model", "discretisation", "tip rotation (deg)", "error vs own reference",
                     "wall time (s)", "dofs"], rows))
    rep.conv = (rod_b, rod_t, fem_b)
    _roundoff_floor(rep)


def _roundoff_floor(rep: _Report):
    """Item 7 of "Trust where the designs live": a small-load cantilever (60 x 1 x 2 Q2, 1e-12 N
    tip load, whose relative tolerance lies below the internal forces' rounding noise)
    converges at the FEM's round-off floor, with the compliance of a moderate load."""
    material = NeoHookeanMagnet(PAPER.shear_modulus, PAPER.bulk_modulus)
    L, a = 15e-3, 1.5e-3
    mesh = box_mesh((L, a, a), (60, 1, 2), order=2)
    tip = mesh.node_set("xmax")
    out = {}
    for load in (1e-12, 1e-6):
        forces = traction_load(mesh, tip, (0.0, 0.0, load / a**2))
        problem = FEMProblem(mesh, material, clamp(mesh.node_set("xmin")), nodal_forces=forces)
        t0 = time.perf_counter()
        res = problem.solve(SolverOptions(n_steps=1))
        out[load] = (res, time.perf_counter() - t0,
                     float(res.displacement[tip, 2].mean()) / load,
                     SolverOptions().roundoff_factor * problem.roundoff_force(res.displacement))
    small, wall, c_small, floor = out[1e-12]
    c_ref = out[1e-6][2]
    rep.add("### The continuum's round-off floor", "",
            "Cantilever 15 x 1.5 x 1.5 mm on 60 x 1 x 2 Q2 hexahedra with a 1e-12 N tip load: "
            "the relative tolerance asks for a residual below the rounding noise of the internal "
            f"forces. The FEM's convergence test has a round-off floor ({floor:.2g} N here, like "
            "the rod solver's).", "")
    rep.add(*_table(["tip load (N)", "converged", "Newton iterations", "step cuts",
                     "wall time (s)", "compliance (m/N)"],
                    [(f"{ld:g}", "yes" if r.converged else "no", int(sum(r.iterations)),
                      r.n_cuts, f"{w:.2f}", f"{c:.6g}") for ld, (r, w, c, _) in out.items()]))
    rel = abs(c_small / c_ref - 1.0)
    ok = small.converged and small.n_cuts == 0 and rel < 1e-5
    rep.targets.append(("FEM small-load cantilever (60 x 1 x 2, 1e-12 N) converges at the "
                        "round-off floor, no step cut, compliance of a 1e-6 N load",
                        f"{'converged' if small.converged else 'not converged'}, "
                        f"{int(sum(small.iterations))} iterations, {small.n_cuts} cuts, "
                        f"{wall:.2f} s, compliance {rel:.1e} off", "converged, 0 cuts, < 1e-5",
                        "met" if ok else "missed"))


# ---------------------------------------------------------------------------- unit cell
def _unit_cell_section(rep: _Report, quick: bool):
    rep.add("## The unit cell: rod network against continuum (S1 and S4 cells)", "",
            "Same lattice geometry in both models (`lattices.tile(cell, 1, 1)`; the continuum "
            "mesh is the body-fitted gmsh mesh of `lattices.lattice_polygon`, the voxel mesh "
            "only a cross-check). Boundary conditions, the plane-stress "
            "choice through the depth and the measured quantities: `validation/unit_cell.py` "
            "(module docstring). Rod: 8 elements per strut; with and without rigid end zones "
            "(`rigid_end_length=\"joint\"`). Reference: the paper's S1 value nu = -1 at 20 %; "
            "S4 has no single-cell value in the paper (blank).", "")
    widths = ("stocky",) if quick else ("slender", "stocky")
    out = []
    for kind in ("mechanical", "magnetic"):
        for w in widths:
            t = uc.WIDTHS[kind][w]
            p = uc.UnitCellParameters(kind=kind, t=t)
            if quick:
                p = replace(p, element_size=t / 2, strains=(p.strain,), fem_steps=3)
            elif w == "slender":
                p = replace(p, element_size=t / 3)
            out.append((w, uc.compare_unit_cell(p, f"{kind} {w} (t = {t * 1e3:g} mm)")))
    rows = []
    for w, r in out:
        p = r.params
        for qty, unit, scale in r.quantities():
            for i, pt in enumerate(r.fem["points"]):
                where = (f"strain {100 * pt:g} %" if p.kind == "mechanical"
                         else f"B = {1e3 * pt:g} mT")
                fem = scale * r.fem[qty][i]
                rod = scale * r.rod[qty][i]
                rig = scale * r.rod_rigid[qty][i]
                ref = -1.0 if (p.kind == "mechanical" and qty == "poisson"
                               and abs(pt - 0.2) < 1e-9) else math.nan
                rot = scale * r.rod_rotation[qty][i] if r.rod_rotation is not None else math.nan
                d, dr = _rel(rod, fem), _rel(rig, fem)
                rows.append((r.label, where, f"{qty} ({unit})", _f(rod), _f(rig), _f(fem),
                             _f(ref), _pct(d), _pct(dr), _f(rot)))
                rep.note_difference(f"unit cell {r.label} {where} {qty}: rod vs continuum", d,
                                    f"cell_{w}")
                rep.note_difference(f"unit cell {r.label} {where} {qty}: rod + rigid joints vs "
                                    "continuum", dr, f"cell_{w}_rigid")
                if w == "stocky" and (qty == "poisson" and abs(pt - 0.2) < 1e-9
                                      or p.kind == "magnetic"):
                    best = min(abs(d), abs(dr))
                    rep.targets.append((f"unit cell {r.label}: {qty} at {where}, rod vs FEM "
                                        "within 5 %", f"{100 * abs(d):.1f} % (plain), "
                                        f"{100 * abs(dr):.1f} % (rigid joints)",
                                        "5 %", "met" if best <= 0.05 else
                                        f"missed by {100 * (best - 0.05):.1f} points"))
    rep.add(*_table(["cell", "point", "quantity", "rod", "rod + rigid joints", "continuum FEM",
                     "reference (paper)", "rel. diff rod", "rel. diff rod + rigid",
                     "rod rotation-only"], rows))
    trows = [(r.label, f"{r.rod['wall_time']:.4f}", f"{r.rod_rigid['wall_time']:.4f}",
              f"{r.fem['wall_time']:.2f}", r.fem["n_dofs"], r.rod["n_dofs"],
              f"{r.fem['wall_time'] / r.rod['wall_time']:.0f}") for _, r in out]
    rep.add(*_table(["cell", "rod (s)", "rod + rigid (s)", "FEM (s)", "FEM dofs", "rod dofs",
                     "FEM / rod time"], trows))
    _unit_cell_plot(rep, out)
    rep.cells = out
    _speed_section(rep, quick)


def _unit_cell_plot(rep, out):
    fig, axes = subplots(1, 2, figsize=(12, 4))
    for ax, kind in zip(axes, ("mechanical", "magnetic"), strict=True):
        sel = [(w, r) for w, r in out if r.params.kind == kind]
        labels, series = [], {"rod": [], "rod + rigid": [], "FEM": []}
        for w, r in sel:
            for qty, unit, scale in r.quantities():
                labels.append(f"{w}\n{qty} ({unit})")
                series["rod"].append(scale * r.rod[qty][-1])
                series["rod + rigid"].append(scale * r.rod_rigid[qty][-1])
                series["FEM"].append(scale * r.fem[qty][-1])
        x = np.arange(len(labels))
        for k, (name, vals) in enumerate(series.items()):
            ax.bar(x + (k - 1) * 0.27, vals, 0.27, label=name)
        ax.set_xticks(x, labels, fontsize=8)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title("S1 cell at 20 %" if kind == "mechanical" else "S4 cell at 0.04 T")
        ax.legend(fontsize=8)
    rep.figure(fig, "unit_cell.png", "Unit cell: rod (with and without rigid joints) against "
                                     "the continuum")


def _speed_section(rep, quick):
    t = uc.WIDTHS["magnetic"]["stocky"]
    p = uc.UnitCellParameters(kind="magnetic", t=t, rigid_joints=True)
    # full: nested body-fitted meshes h = t, t/2, t/4 (the base mesh split once and twice;
    # the finest takes about a minute); quick: separate meshes h = t, t/1.5, t/2 (15 s)
    fractions, kind, sizes = (((1.0, 1.5, 2.0), "separate", "t, t/1.5, t/2 (quick mode)")
                              if quick else ((1.0, 2.0, 4.0), "nested", "t, t/2, t/4"))
    conv = uc.unit_cell_convergence(p, rod_elements=(1, 2, 4) if quick else (1, 2, 4, 8, 16),
                                    fem_fractions=fractions)
    rich = conv.fem_richardson
    rep.add("### Discretisation convergence and speed on the unit cell", "",
            f"S4 stocky cell (t = {t * 1e3:g} mm, rigid joints), right-edge displacement. Rod "
            "errors against 32 elements per strut; FEM errors against the Richardson "
            f"extrapolation of its {kind} body-fitted meshes h = {sizes} "
            f"({1e3 * conv.fem_reference:.5g} mm, observed order {conv.fem_rate:.2f}, "
            f"{'monotone' if rich.monotone else 'not monotone'}, error estimate "
            f"{100 * rich.relative_error:.2f} %). Rod timings are of a second, warm run.", "")
    rep.targets.append((
        f"unit-cell continuum (S4 stocky cell, {kind} body-fitted meshes): monotone, "
        "observed order, Richardson error estimate <= 0.5 %",
        f"{'monotone' if rich.monotone else 'not monotone'}, order {rich.order:.2f}, "
        f"{100 * rich.relative_error:.2f} %", "0.5 %",
        "met" if rich.monotone and rich.relative_error <= 0.005 else "missed"))
    rows = [("rod", f"{n} el./strut", _f(1e3 * v, 6), _pct(e), f"{tt:.4f}")
            for n, v, e, tt in zip(conv.rod_elements, conv.rod_values, conv.rod_errors,
                                   conv.rod_times, strict=True)]
    rows += [("FEM", f"h = {1e3 * h:.3g} mm ({d} dofs)", _f(1e3 * v, 6), _pct(e), f"{tt:.2f}")
             for h, v, e, tt, d in zip(conv.fem_sizes, conv.fem_values, conv.fem_errors,
                                       conv.fem_times, conv.fem_dofs, strict=True)]
    rep.add(*_table(["model", "discretisation", "right u_x (mm)", "error vs own converged value",
                     "wall time (s)"], rows))
    # matched accuracy: the cheapest run of each model whose error is <= the FEM's best error
    tol = max(0.01, float(conv.fem_errors.min()) * 1.000001)
    rod_ok = [tt for e, tt in zip(conv.rod_errors, conv.rod_times, strict=True) if e <= tol]
    fem_ok = [tt for e, tt in zip(conv.fem_errors, conv.fem_times, strict=True) if e <= tol]
    t_rod = min(rod_ok) if rod_ok else float(conv.rod_times[-1])
    t_fem = min(fem_ok) if fem_ok else float(conv.fem_times[-1])
    ratio = t_fem / t_rod
    rep.add(f"Matched accuracy (discretisation error <= {100 * tol:.2g} % of each model's own "
            f"converged value): rod {t_rod:.4f} s, continuum {t_fem:.2f} s, ratio "
            f"**{ratio:.0f}x**.", "")
    # quick mode's coarse, separate continuum meshes make its own converged value and the
    # matched accuracy coarse too: the ratio is shown but judged in full mode only
    rep.targets.append(("rod >= 1000x faster than the continuum at matched accuracy (unit cell)",
                        f"{ratio:.0f}x", ">= 1000x",
                        "not judged in quick mode (coarse continuum meshes; full mode judges "
                        "it)" if quick else "met" if ratio >= 1000 else
                        f"missed (x{1000 / ratio:.1f} short)"))
    fig, axes = subplots(1, 2, figsize=(11, 4))
    axes[0].loglog(conv.rod_elements, np.maximum(conv.rod_errors, 1e-16), "o-", label="rod")
    axes[0].set(xlabel="elements per strut", ylabel="relative error", title="rod, S4 cell")
    axes[0].grid(alpha=0.3, which="both")
    axes[1].plot(1e3 * conv.fem_sizes, 1e3 * conv.fem_values, "ks-", label="FEM")
    axes[1].axhline(1e3 * conv.fem_reference, color="k", ls=":", label="extrapolated")
    axes[1].axhline(1e3 * conv.rod_values[-1], color="C0", ls="--", label="rod (rigid joints)")
    axes[1].invert_xaxis()
    axes[1].set(xlabel="element size h (mm)", ylabel="right-edge u_x (mm)",
                title="continuum, S4 cell")
    axes[1].legend()
    axes[1].grid(alpha=0.3)
    rep.figure(fig, "convergence_unit_cell.png", "Discretisation convergence on the S4 unit "
                                                 "cell: rod (left), continuum (right)")
    rep.speed = (conv, ratio)


# ---------------------------------------------------------------------------- paper studies
def _paper_section(rep: _Report, quick: bool):
    rep.add("## The paper's studies S1 to S7 (rod model) beside the paper's numbers", "",
            "The paper does not give the strut width t: the rod studies use the defaults of "
            "`validation.planar` / `validation.cylinder`. Differences from the paper are "
            "expected and discussed below.", "")
    rows = []
    e = 4 if quick else 8
    try:
        s1 = pl.s1_unit_cell(elements_per_strut=e, n_points=2 if quick else 10)
        rows.append(("S1", "Poisson's ratio at 20 %", _f(s1.final_poisson_ratio),
                     _f(PAPER.mechanical_poisson_ratio), f"t = {s1.t * 1e3:g} mm",
                     _pct(_rel(s1.final_poisson_ratio, -1.0))))
        rep.note_difference("S1 (planar rod study) vs paper", _rel(s1.final_poisson_ratio, -1.0),
                            "paper_t")
        s2 = pl.s2_array(elements_per_strut=2 if quick else e, n_points=2 if quick else 10)
        rows.append(("S2", "Poisson's ratio at 20 % (10 x 10)", _f(s2.final_poisson_ratio),
                     _f(-1.0), f"t = {s2.t * 1e3:g} mm", _pct(_rel(s2.final_poisson_ratio,
                                                                   -1.0))))
        rep.note_difference("S2 vs paper", _rel(s2.final_poisson_ratio, -1.0), "paper_t")
        s4 = pl.s4_magnetic(elements_per_strut=e)
        for q, v, pv in (("right edge u_x (mm)", s4.right_mean_ux, PAPER.s4_right_ux),
                         ("top edge u_y (mm)", s4.top_mean_uy, PAPER.s4_top_uy)):
            rows.append(("S4", q, _f(1e3 * v), _f(1e3 * pv), f"t = {s4.t * 1e3:g} mm",
                         _pct(_rel(v, pv))))
            rep.note_difference(f"S4 {q} vs paper", _rel(v, pv), "paper_t")
        s5 = pl.s5_field_sweep(elements_per_strut=2 if quick else e, n_points=3 if quick else 8)
        grows = bool(np.all(np.diff(s5.max_ux) > 0) and np.all(np.diff(s5.max_uy) > 0))
        rows.append(("S5", "max displacements grow with B (0 to 80 mT)",
                     "yes" if grows else "no", "yes (Fig. 7)", f"t = {s5.t * 1e3:g} mm", ""))
    except Exception as exc:  # noqa: BLE001
        rows.append(("S1, S2, S4, S5", f"not available ({exc.__class__.__name__}: {exc})", "",
                     "", "", ""))
    try:
        s3 = cy.s3(elements=2 if quick else 8, steps=4 if quick else 10)
        r3 = 100 * s3.mean_radius_change[-1] / s3.radius
        rows.append(("S3", "radius change at 20 % axial (%)", _f(r3),
                     _f(PAPER_S3["radius_change_percent"]), "10 x 10 cylinder",
                     _pct(_rel(r3, 20.0))))
        rep.note_difference("S3 radius change vs paper", _rel(r3, 20.0), "paper_s3")
        s6 = cy.s6(elements=2 if quick else 8, steps=2 if quick else 4)
        r6 = 1e3 * s6.mean_radius_change[-1]
        a6 = 100 * s6.axial_strain[-1]
        rows.append(("S6", "radius change (mm)", _f(r6), _f(PAPER_S6["radius_change_mm"]),
                     "6 x 6 cylinder, lattice (paper: homogenised shell)",
                     _pct(_rel(r6, 1.1))))
        rows.append(("S6", "axial change (%)", _f(a6), _f(PAPER_S6["axial_change_percent"]),
                     "", _pct(_rel(a6, 5.8))))
        rep.note_difference("S6 radius change vs paper", _rel(r6, 1.1), "paper_s6")
        rep.note_difference("S6 axial change vs paper", _rel(a6, 5.8), "paper_s6")
    except Exception as exc:  # noqa: BLE001
        rows.append(("S3, S6", f"not available ({exc.__class__.__name__}: {exc})", "", "", "",
                     ""))
    s7res = getattr(rep, "s7", None)
    if s7res:
        for case, res in s7res.items():
            v = np.degrees(res.primary("rod_continuum")[-1])
            expect = {"bend_up": "bends toward +B", "bend_down": "bends away (-z)",
                      "twist_pos": "twists +x", "twist_neg": "twists -x"}[case]
            ok = (v > 0) == (case in ("bend_up", "twist_pos"))
            rows.append(("S7", f"{case}: direction", f"{v:+.1f} deg ({'agrees' if ok else 'no'})",
                         expect + " (Fig. 11, qualitative)", "", ""))
    else:
        rows.append(("S7", "not available (the S7 section failed)", "", "", "", ""))
    rep.add(*_table(["study", "quantity", "ours", "paper", "notes", "rel. diff"], rows))


# ---------------------------------------------------------------------------- discussion
EXPLANATIONS = {
    "s7_consistent": (
        "Rod against continuum with the rod-consistent root. What is left is the 3D behaviour of "
        "a wide (w/h = 3.3) plate-like strip: the anticlastic curvature of its section, which the "
        "stiff root restrains over a length of order w, and, in torsion, the Wagner (helical "
        "fibre) stiffening at large twist rates and the restraint of warping near the clamp. "
        "Both stiffen the continuum with the rotation, so the gap grows with B."),
    "s7_encastre": (
        "With the paper's encastre root the continuum is stiffer than any rod: the fully clamped "
        "face blocks the lateral (Poisson) contraction of the bent section (locally a plate, "
        "E/(1 - nu^2) = 4E/3 at nu = 0.5) and, in torsion, the warping of the section, over a "
        "length of order the width (5 mm of 15 mm). A rod has no such degrees of freedom; the "
        "like-for-like comparison is the rod-consistent root."),
    "cell_stocky": (
        "Stocky struts (t/l = 0.25) without rigid end zones: the rod puts all of each strut's "
        "length, joint overlap included, into bending, so it is too compliant; the continuum's "
        "joints are solid blocks of size ~t."),
    "cell_stocky_rigid": (
        "Stocky struts with rigid end zones of length (t/2)/tan(theta/2): the zones over-stiffen "
        "the joints of the 60 deg re-entrant corners (0.87 t per end, so ~40 % of a 2 mm strut is "
        "rigid) and ignore the shear and rotation of the joint block itself; the continuum lies "
        "between the two rod variants. A calibrated, shorter zone (or a joint flexibility) "
        "would close the gap; at t/l = 0.25 the rod model is at the edge of its validity."),
    "cell_slender": (
        "Slender struts without rigid end zones: the residual is the joint material (t/l = 0.1), "
        "which the plain network leaves out (see the joint models' section); the continuum's "
        "own discretisation error is shown in the convergence table."),
    "cell_slender_rigid": (
        "Slender struts with rigid end zones: the zones are ~9 % of each strut's length and "
        "over-stiffen the joints; the difference is of the same order as the plain rod's."),
    "paper_t": (
        "The paper does not give the strut width t, and its S1/S2 value (nu = -1) and S4 "
        "displacements depend strongly on it (displacements ~ 1/t^2 in the bending regime); "
        "the rod value at the default t is not a calibration. `validation.planar.calibrate_width` "
        "searches for the t that reproduces the paper's S4 displacement: at 40 mT none exists "
        "below the geometric limit t < 2 mm, for either magnetic model (README, 'The paper's "
        "studies'). Linear theory gives nu ~ -1.5 "
        "for this cell; the paper's -1 at 20 % is consistent with large-strain stiffening "
        "and/or stocky joints."),
    "paper_s3": (
        "S3: the rod network of the wrapped lattice at the default t; as in S1, the paper's t is "
        "unknown and its 20 % radius change is nu = -1 by construction of the cell it chose."),
    "paper_s6": (
        "S6: the paper did not model the lattice. It meshed a homogenised shell of the whole "
        "cylinder surface, the voids filled with a weak 'air' material (mu = 3e5 Pa, K = 3e2 Pa, "
        "unmagnetised) and the magnetization painted on the strut regions. That shell carries "
        "membrane stress across the voids and has the bending stiffness of a closed tube; its "
        "magnetised regions pull on continuous material instead of on hinged joints. The rod "
        "network models the struts and joints themselves: much more compliant in the hoop and "
        "axial directions (the re-entrant mechanism is free to open), so it expands more, and "
        "its axial/radial ratio follows the lattice's own Poisson's ratio "
        "(validation/cylinder.py)."),
}


def _discussion(rep: _Report):
    rep.add("## Differences over 5 % and why", "")
    if not rep.differences:
        rep.add("No difference exceeds 5 %.", "")
        return
    by_key: dict[str, list] = {}
    for what, rel, key in rep.differences:
        by_key.setdefault(key, []).append((what, rel))
    for key, items in by_key.items():
        worst = max(items, key=lambda x: abs(x[1]))
        rep.add(f"- **{len(items)} item(s)**, largest {_pct(worst[1])} ({worst[0]}). "
                f"{EXPLANATIONS.get(key, '')}")
    rep.add("")


def _targets(rep: _Report) -> list[str]:
    s7res = getattr(rep, "s7", None)
    extrap = getattr(rep, "s7_extrapolated", None) or {}
    for case, ex in extrap.items():
        lim = 60.0 if ex.kind == "bending" else 30.0
        res = s7res[case]
        quantities = ((("tip deflection", "deflection", res.deflection("rod_continuum")),
                       ("tip rotation", "angle", res.primary("rod_continuum")))
                      if ex.kind == "bending" else
                      (("twist", "angle", res.primary("rod_continuum")),))
        for label, q, rod in quantities:
            worst, err_at = 0.0, 0.0
            for i in range(ex.fields.size):
                if i > 0 and abs(np.degrees(ex.extrapolated["angle"][i - 1])) > lim:
                    break
                d = abs(_rel(rod[i], ex.extrapolated[q][i]))
                if d >= worst:
                    worst, err_at = d, ex.error[q][i] / abs(ex.extrapolated[q][i])
            status = ("met" if worst + err_at <= 0.02 else
                      "met within the continuum's error" if worst - err_at <= 0.02 else
                      f"missed by {100 * (worst - 0.02):.2f} points")
            rep.targets.append((f"S7 {case}: rod vs the extrapolated continuum {label} within "
                                f"2 % up to {lim:g} deg", f"{100 * worst:.2f} % (continuum +/- "
                                f"{100 * err_at:.2f} %)", "2 %", status))
    if s7res:
        for kind, cases, lim in (("bending", ("bend_up", "bend_down"), 60.0),
                                 ("twist", ("twist_pos", "twist_neg"), 30.0)):
            worst = {"deflection": 0.0, "angle": 0.0}
            have = False
            for c in cases:
                res = s7res[c]
                if "fem" not in res.curves:
                    continue
                have = True
                ang_fem = np.degrees(np.abs(res.primary("fem")))
                for i in range(len(ang_fem)):
                    if i > 0 and ang_fem[i - 1] > lim:
                        break  # up to the first point past the target rotation
                    worst["angle"] = max(worst["angle"], abs(_rel(res.primary("rod_continuum")[i],
                                                                  res.primary("fem")[i])))
                    if kind == "bending":
                        worst["deflection"] = max(worst["deflection"], abs(_rel(
                            res.deflection("rod_continuum")[i], res.deflection("fem")[i])))
            if not have:
                continue
            items = ([("tip deflection", worst["deflection"]), ("tip rotation", worst["angle"])]
                     if kind == "bending" else [("twist", worst["angle"])])
            for q, v in items:
                rep.targets.append((f"S7 {kind}: rod vs continuum (consistent root) {q} within "
                                    f"2 % up to {lim:g} deg", f"{100 * v:.2f} %", "2 %",
                                    "met" if v <= 0.02 else
                                    f"missed by {100 * (v - 0.02):.2f} points"))
    return ["## Targets", "", *_table(["target", "measured (worst)", "limit", "status"],
                                      rep.targets)]


# ---------------------------------------------------------------------------- HTML
def markdown_to_html(md: str, title: str = "rodmag validation report") -> str:
    """Markdown (CommonMark with tables, rendered by markdown-it-py) as a standalone HTML page."""
    body = MarkdownIt("commonmark", {"html": False}).enable("table").render(md)
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
            "</title><style>body{font-family:sans-serif;max-width:1200px;margin:auto;"
            "padding:1em}table{border-collapse:collapse;font-size:90%;margin:0.5em 0}"
            "td,th{border:1px solid #bbb;padding:2px 6px}th{background:#eee}"
            "img{max-width:100%}code{background:#f4f4f4}</style></head><body>\n"
            f"{body}</body></html>\n")


# ---------------------------------------------------------------------------- entry point
@dataclass(frozen=True)
class ValidationReport:
    """What :func:`run_validation` wrote: ``path`` (report.md), ``html`` (report.html) and the
    studies that failed (``failures``: (section, error) pairs; they are findings in the report
    and make ``rodmag validate`` exit non-zero)."""

    path: Path
    html: Path
    failures: tuple = ()

    @property
    def ok(self) -> bool:
        return not self.failures


#: The report's sections, in order: (title, function of (report, quick)).
SECTIONS = (
    ("S7 cantilevers", "_s7_section"),
    ("Mesh convergence", "_convergence_section"),
    ("Unit cell", "_unit_cell_section"),
    ("Discretisation", "_discretisation_section"),
    ("Joint models", "_joints_section"),
    ("S4 by the continuum", "_s4_continuum_section"),
    ("Paper's studies", "_paper_section"),
)


def run_validation(out_dir, quick: bool = False, progress=None) -> ValidationReport:
    """Run every validation study and write ``out_dir/report.md`` and ``out_dir/report.html``
    with PNG figures beside them. ``progress``: optional ``callback(section_title)`` called as
    each of :data:`SECTIONS` begins (the CLI draws a progress bar with it)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rep = _Report(out)
    body = _Report(out)
    for title, name in SECTIONS:
        if progress is not None:
            progress(title)
        body.section(title, globals()[name], quick)
    targets_block = _targets(body)
    _discussion(body)
    total = time.perf_counter() - t0
    ver = code_version()
    rep.add("# rodmag cross-validation report", "",
            f"Generated {_dt.datetime.now().isoformat(timespec='seconds')} in {total:.1f} s "
            f"({'quick' if quick else 'full'} mode) by `validation.report.run_validation`"
            f"(out_dir, quick={quick}).", "")
    rep.add("## Inputs and code version", "")
    rep.add(*_table(["item", "value"], [(k, v) for k, v in ver.items()] +
                    [("mode", "quick" if quick else "full"),
                     ("difference threshold discussed", f"{100 * THRESHOLD:g} %")]))
    rep.add("Every study's parameters are listed in its section (S7) or given by the defaults "
            "of `validation.unit_cell.UnitCellParameters`, `validation.planar` and "
            "`validation.cylinder`; rerun with `rodmag validate --out DIR"
            f"{' --quick' if quick else ''}` at the commit above.", "")
    if body.failures:
        rep.add("## Studies that failed", "", "These are findings, not omissions: "
                "`rodmag validate` exits non-zero.", "")
        rep.add(*_table(["section", "error"], body.failures))
    rep.add(*targets_block)
    rep.add(*body.lines)
    rep.add("## Wall time of each section", "")
    rep.add(*_table(["section", "wall time (s)"], [(k, f"{v:.1f}") for k, v in body.timings]))
    md = "\n".join(rep.lines) + "\n"
    (out / "report.md").write_text(md)
    (out / "report.html").write_text(markdown_to_html(md))
    return ValidationReport(out / "report.md", out / "report.html", tuple(body.failures))
