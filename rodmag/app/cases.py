"""Case files: planar lattice problems described in TOML, and the S4 demo of ``rodmag demo``.

:func:`run_case` takes a TOML file (or the dict it parses to), validates it against
:data:`SCHEMA`, solves it and writes into ``out_dir``: ``summary.json`` (inputs as understood,
status, displacements, the load curve), ``result.vtu`` (the deformed network) and PNGs
(``lattice.png``: undeformed and deformed struts at their width, coloured by displacement;
``curve.png`` when the load is stepped: Fig. 7 style for a field, Poisson's ratio for a strain).
Unknown tables or keys and wrong types raise ``ValueError`` naming the key with its table path
(``lattice.t``) and the valid choices or the expected type.

A case file (all values SI: m, rad -- or ``alpha_deg`` in degrees --, Pa, A/m, T)::

    name = "S4"
    description = "the paper's 6 x 6 magnetic array"

    [lattice]
    family = "re-entrant"        # re-entrant | hexagonal | semi-re-entrant
    preset = "paper_magnetic"    # default sizes: paper_magnetic (h 6, l 4 mm) | paper_mechanical
    t = 1.0e-3                   # strut width, m (h, l, alpha or alpha_deg, depth override)
    nx = 6
    ny = 6
    elements_per_strut = 8

    [material]
    shear_modulus = 3.0e5
    bulk_modulus = 3.0e8

    [magnetization]
    pattern = "paper"            # paper | uniform | axial | none

    [boundary]
    roller = "symmetry"          # symmetry (normal displacement + rz) | plain (normal only)
    sides = ["left", "bottom"]

    [load]
    type = "field"               # field | strain
    B = [0.0, 0.04, 0.0]         # T (type = "field")
    steps = 1                    # equal increments, each one recorded in the curve
    magnetic_model = "continuum" # continuum | rotation

    [output]
    png = true
    vtu = true
    components = ["x", "y"]

The measured quantities are those of :mod:`validation.planar` (mean right-edge u_x, mean
top-edge u_y, maxima over all nodes).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import lattices as lt
import rodmag as rm

from . import planar
from . import plotting as pl

__all__ = ["SCHEMA", "load_case", "run_case", "demo", "CaseSpec", "FAMILIES", "PRESETS",
           "PATTERNS", "LOAD_TYPES"]

FAMILIES = {"re-entrant": lt.ReEntrant, "hexagonal": lt.Hexagonal,
            "semi-re-entrant": lt.SemiReEntrant}
PRESETS = {
    "paper_magnetic": dict(h=6.0e-3, l=4.0e-3, alpha_deg=60.0, depth=1.0e-3),
    "paper_mechanical": dict(h=3.0e-3, l=2.0e-3, alpha_deg=60.0, depth=1.0e-3),
}
PATTERNS = ("paper", "uniform", "axial", "none")
LOAD_TYPES = ("field", "strain")


@dataclass(frozen=True)
class _Key:
    kind: str  # "number", "int", "bool", "str", "vec3", "list_str", "number_or_joint"
    default: Any = None
    choices: tuple | None = None
    doc: str = ""


_N, _I, _B, _S, _V, _L = "number", "int", "bool", "str", "vec3", "list_str"

#: table -> key -> (type, default, choices, meaning). "" is the top level.
SCHEMA: dict[str, dict[str, _Key]] = {
    "": {
        "name": _Key(_S, "case", doc="case name"),
        "description": _Key(_S, "", doc="free text"),
    },
    "lattice": {
        "family": _Key(_S, "re-entrant", tuple(FAMILIES), "unit-cell family"),
        "preset": _Key(_S, "paper_magnetic", tuple(PRESETS), "default h, l, alpha, depth"),
        "h": _Key(_N, None, doc="horizontal rib length, m"),
        "l": _Key(_N, None, doc="inclined rib length, m"),
        "alpha": _Key(_N, None, doc="rib angle to the horizontal, rad"),
        "alpha_deg": _Key(_N, None, doc="rib angle to the horizontal, deg"),
        "t": _Key(_N, planar.DEFAULT_T_MAGNETIC, doc="strut width, m"),
        "depth": _Key(_N, None, doc="out-of-plane depth, m"),
        "nx": _Key(_I, 6, doc="cells along x"),
        "ny": _Key(_I, 6, doc="cells along y"),
        "placement": _Key(_S, "default", tuple(lt.PLACEMENTS), "box placement in the tiling"),
        "elements_per_strut": _Key(_I, 8, doc="elements per rib"),
        "rigid_end_length": _Key("number_or_joint", 0.0, doc="rigid end zones, m or 'joint'"),
        "wrap": _Key(_B, False, doc="wrap onto a cylinder (nx cells around, ny along, axis z)"),
    },
    "material": {
        "shear_modulus": _Key(_N, planar.PAPER.shear_modulus, doc="mu, Pa"),
        "bulk_modulus": _Key(_N, planar.PAPER.bulk_modulus, doc="K, Pa"),
    },
    "magnetization": {
        "pattern": _Key(_S, "paper", PATTERNS, "residual magnetization pattern"),
        "inclined_up": _Key(_V, lt.PAPER_M_INCLINED_UP, doc="paper: M of '/' ribs, A/m"),
        "inclined_down": _Key(_V, lt.PAPER_M_INCLINED_DOWN, doc="paper: M of '\\' ribs, A/m"),
        "horizontal": _Key(_V, (0.0, 0.0, 0.0), doc="paper: M of horizontal ribs, A/m"),
        "vector": _Key(_V, None, doc="uniform: M of every rib, A/m"),
        "magnitude": _Key(_N, None, doc="axial: |M| along the ribs, A/m"),
        "kinds": _Key(_L, ("inclined_up", "inclined_down"), lt.RIB_KINDS,
                      "axial: magnetized rib kinds"),
    },
    "boundary": {
        "roller": _Key(_S, "symmetry", planar.ROLLER_VARIANTS, "roller variant"),
        "sides": _Key(_L, ("left", "bottom"), lt.BOUNDARY_NAMES, "sides on rollers"),
    },
    "load": {
        "type": _Key(_S, "field", LOAD_TYPES, "magnetic field or applied vertical strain"),
        "B": _Key(_V, (0.0, planar.PAPER.s4_field, 0.0), doc="uniform field, T"),
        "strain": _Key(_N, planar.PAPER.mechanical_strain,
                       doc="top-edge u_y / H (cylinder: top-ring u_z / length)"),
        "steps": _Key(_I, 1, doc="equal load increments (each recorded)"),
        "magnetic_model": _Key(_S, "continuum", planar.MAGNETIC_MODELS, "magnetic energy"),
    },
    "solver": {
        "rtol": _Key(_N, 1e-9, doc="Newton relative tolerance"),
        "max_iterations": _Key(_I, 30, doc="Newton iterations per increment"),
        "max_step_cuts": _Key(_I, 10, doc="halvings of a failed increment"),
    },
    "output": {
        "png": _Key(_B, True, doc="write lattice.png (and curve.png)"),
        "vtu": _Key(_B, True, doc="write result.vtu"),
        "components": _Key(_L, ("x", "y"), pl.COMPONENTS, "coloured displacement components"),
    },
}

_TYPE_WORDS = {
    _N: "a number", _I: "an integer", _B: "a boolean (true/false)", _S: "a string",
    _V: "an array of 3 numbers", _L: "an array of strings",
    "number_or_joint": "a number (m) or the string 'joint'",
}


def _where(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _coerce(table: str, key: str, spec: _Key, value):
    where = _where(table, key)
    unit = f" ({spec.doc})" if spec.doc else ""

    def bad():
        return ValueError(f"{where}: expected {_TYPE_WORDS[spec.kind]}{unit}, got "
                          f"{type(value).__name__} {value!r}")

    if spec.kind == _N:
        if not _is_number(value):
            raise bad()
        out = float(value)
        if not math.isfinite(out):
            raise ValueError(f"{where}: must be finite{unit}, got {value!r}")
    elif spec.kind == "number_or_joint":
        if value == "joint":
            out = value
        elif _is_number(value):
            out = float(value)
        else:
            raise bad()
    elif spec.kind == _I:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad()
        out = int(value)
    elif spec.kind == _B:
        if not isinstance(value, bool):
            raise bad()
        out = value
    elif spec.kind == _S:
        if not isinstance(value, str):
            raise bad()
        out = value
    elif spec.kind == _V:
        if not (isinstance(value, (list, tuple)) and len(value) == 3
                and all(_is_number(v) for v in value)):
            raise bad()
        out = tuple(float(v) for v in value)
    elif spec.kind == _L:
        if not (isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)):
            raise bad()
        out = tuple(value)
    else:  # pragma: no cover - schema invariant
        raise AssertionError(spec.kind)
    if spec.choices is not None:
        items = out if spec.kind == _L else (out,)
        for item in items:
            if item not in spec.choices:
                raise ValueError(f"{where}: {item!r} is not a valid choice; valid choices: "
                                 + ", ".join(repr(c) for c in spec.choices))
    return out


def _validate(raw: dict) -> dict:
    if not isinstance(raw, dict):
        raise ValueError(f"a case must be a TOML table (dict), got {type(raw).__name__}")
    tables = [t for t in SCHEMA if t]
    out: dict[str, dict] = {t: {} for t in SCHEMA}
    for key, value in raw.items():
        if key in SCHEMA[""]:
            out[""][key] = _coerce("", key, SCHEMA[""][key], value)
        elif key in SCHEMA:
            if not isinstance(value, dict):
                raise ValueError(f"[{key}] must be a table, got {type(value).__name__} {value!r}")
            for k, v in value.items():
                if k not in SCHEMA[key]:
                    raise ValueError(f"unknown key '{key}.{k}'; valid keys in [{key}]: "
                                     + ", ".join(SCHEMA[key]))
                out[key][k] = _coerce(key, k, SCHEMA[key][k], v)
        else:
            raise ValueError(f"unknown key or table '{key}' at the top level; valid tables: "
                             + ", ".join(tables) + "; valid keys: " + ", ".join(SCHEMA[""]))
    # defaults
    for table, keys in SCHEMA.items():
        for k, spec in keys.items():
            out[table].setdefault(k, spec.default)
    lat = out["lattice"]
    if lat["alpha"] is not None and lat["alpha_deg"] is not None:
        raise ValueError("lattice.alpha and lattice.alpha_deg are both given; give one "
                         "(alpha in rad or alpha_deg in degrees)")
    preset = PRESETS[lat["preset"]]
    for k in ("h", "l", "depth"):
        if lat[k] is None:
            lat[k] = preset[k]
    if lat["alpha"] is None:
        lat["alpha"] = math.radians(lat["alpha_deg"] if lat["alpha_deg"] is not None
                                    else preset["alpha_deg"])
    lat["alpha_deg"] = math.degrees(lat["alpha"])
    for k in ("nx", "ny", "elements_per_strut"):
        if lat[k] < 1:
            raise ValueError(f"lattice.{k}: must be >= 1, got {lat[k]!r}")
    mag = out["magnetization"]
    if mag["pattern"] == "uniform" and mag["vector"] is None:
        raise ValueError("magnetization.vector is required with pattern = 'uniform' "
                         "(an array of 3 numbers, A/m)")
    if mag["pattern"] == "axial" and mag["magnitude"] is None:
        raise ValueError("magnetization.magnitude is required with pattern = 'axial' (A/m)")
    if out["load"]["steps"] < 1:
        raise ValueError(f"load.steps: must be >= 1, got {out['load']['steps']!r}")
    return out


@dataclass(frozen=True)
class CaseSpec:
    """A validated case: ``config`` holds every table with defaults filled in (SI units)."""

    config: dict

    @property
    def name(self) -> str:
        return self.config[""]["name"]

    def cell(self) -> lt.HoneycombCell:
        c = self.config["lattice"]
        cls = FAMILIES[c["family"]]
        try:
            return cls(h=c["h"], l=c["l"], alpha=c["alpha"], t=c["t"], depth=c["depth"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"[lattice]: {exc}") from None

    def magnetization(self):
        m = self.config["magnetization"]
        p = m["pattern"]
        if p == "paper":
            return lt.KindPattern(inclined_up=m["inclined_up"], inclined_down=m["inclined_down"],
                                  horizontal=m["horizontal"])
        if p == "uniform":
            return lt.UniformPattern(m["vector"])
        if p == "axial":
            return lt.AxialPattern(m["magnitude"], kinds=m["kinds"])
        return lt.NoMagnetization()

    def material(self) -> rm.Material:
        m = self.config["material"]
        try:
            return rm.Material(shear_modulus=m["shear_modulus"], bulk_modulus=m["bulk_modulus"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"[material]: {exc}") from None

    def options(self) -> rm.SolverOptions:
        s = self.config["solver"]
        try:
            return rm.SolverOptions(rtol=s["rtol"], max_iterations=s["max_iterations"],
                                    max_step_cuts=s["max_step_cuts"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"[solver]: {exc}") from None


def load_case(path_or_dict) -> CaseSpec:
    """Parse (a TOML file path, or its dict) and validate into a :class:`CaseSpec`."""
    if isinstance(path_or_dict, dict):
        raw = path_or_dict
    else:
        path = Path(path_or_dict)
        with path.open("rb") as fh:
            try:
                raw = tomllib.load(fh)
            except tomllib.TOMLDecodeError as exc:
                raise ValueError(f"{path}: not valid TOML: {exc}") from None
    return CaseSpec(_validate(raw))


def _json_ready(obj):
    if isinstance(obj, dict):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_ready(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def run_case(path_or_dict, out_dir) -> dict:
    """Solve a case (TOML path or dict) and write its results into ``out_dir``.

    Returns the summary dict that is written to ``summary.json`` (SI units: displacements
    in m, field in T). Raises ValueError on a bad case (see the module docstring).
    """
    spec = load_case(path_or_dict)
    cfg = spec.config
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if cfg["lattice"]["wrap"]:
        return _run_cylinder_case(spec, out)
    lat, bnd, load = cfg["lattice"], cfg["boundary"], cfg["load"]
    cell = spec.cell()
    geo = lt.tile(cell, lat["nx"], lat["ny"], placement=lat["placement"])
    net, sets = planar.planar_network(
        geo, spec.material(), elements_per_strut=lat["elements_per_strut"],
        magnetization=spec.magnetization(), roller=bnd["roller"], rollers=bnd["sides"],
        rigid_end_length=lat["rigid_end_length"])
    steps = load["steps"]
    lams = np.linspace(0.0, 1.0, steps + 1)
    if load["type"] == "field":
        field = rm.UniformField(load["B"])
    else:
        field = None
        lams = lams[1:]
        for n in sets["top"]:
            net.prescribe(int(n), "y", load["strain"] * geo.height)
            if bnd["roller"] == "symmetry":
                net.fix(int(n), "rz")
    try:
        states, sol = planar.follow_load_path(net, field, lams, load["magnetic_model"],
                                              spec.options())
    except rm.RigidBodyModeError as exc:
        raise ValueError(f"[boundary]: the supports leave a rigid-body motion free ({exc}); "
                         "add sides to boundary.sides") from None
    curve = []
    for lam, u in states:
        m = planar.edge_measures(u, sets)
        row = dict(load_factor=lam, right_mean_ux=m.right_mean_ux, right_max_ux=m.right_max_ux,
                   top_mean_uy=m.top_mean_uy, top_max_uy=m.top_max_uy, max_ux=m.max_ux,
                   max_uy=m.max_uy)
        if field is not None:
            row["B"] = [lam * b for b in load["B"]]
            row["B_magnitude"] = lam * float(np.linalg.norm(load["B"]))
        else:
            eps_y = lam * load["strain"]
            row["applied_strain"] = eps_y
            row["poisson_ratio"] = -(m.right_mean_ux / geo.width) / eps_y
        curve.append(row)
    files = {}
    if cfg["output"]["vtu"]:
        files["vtu"] = str(pl.write_vtu(sol, out / "result.vtu"))
    if cfg["output"]["png"]:
        files["lattice_png"] = str(pl.plot_lattice_state(
            sol, cell.t, sets["nodes"], out / "lattice.png",
            components=cfg["output"]["components"], node_sets=sets,
            title=f"{spec.name}: {geo.nx} x {geo.ny} {cell.family}, t = {cell.t * 1e3:.3g} mm"))
        if steps > 1:
            files["curve_png"] = str(_curve_png(spec, cell, geo, sol, curve, out / "curve.png"))
    geometry = dict(family=cell.family, width=geo.width, height=geo.height,
                    cell_width=cell.width, cell_height=cell.height, t=cell.t,
                    t_over_l=cell.t / cell.l, max_strut_width=cell.max_strut_width,
                    n_nodes=net.n_nodes, n_ribs=geo.n_ribs, n_elements=net.n_elements,
                    n_dofs=6 * net.n_nodes)
    definitions = dict(
        right_mean_ux="mean u_x over the 'right' boundary nodes (cut stub ends on x = W), m",
        top_mean_uy="mean u_y over the 'top' boundary nodes (vertices on y = H), m",
        max_ux="largest u_x over all network nodes, m",
        max_uy="largest u_y over all network nodes, m")
    return _write_summary(spec, geometry, sol, definitions, curve, files, out)


def _write_summary(spec, geometry: dict, sol, definitions: dict, curve: list, files: dict,
                   out: Path) -> dict:
    """The summary dict of a solved case, written to ``out/summary.json`` (SI units)."""
    cfg = spec.config
    summary = {
        "name": spec.name,
        "description": cfg[""]["description"],
        "inputs": {k: v for k, v in cfg.items() if k},
        "geometry": geometry,
        "status": dict(converged=sol.converged, message=sol.message,
                       load_factor=sol.load_factor, newton_iterations=sol.total_iterations,
                       increments=len(sol.steps), wall_time=sol.wall_time),
        "definitions": definitions,
        "final": curve[-1] if curve else {},
        "curve": curve,
        "files": files,
    }
    summary = _json_ready(summary)
    with (out / "summary.json").open("w") as fh:
        json.dump(summary, fh, indent=2)
    summary["files"]["summary"] = str(out / "summary.json")
    return summary


def _run_cylinder_case(spec, out: Path) -> dict:
    """A wrapped lattice: the bottom ring clamped; a field, or the top ring moved along z."""
    from lattices.cylinder import build_cylinder_network, cylinder, cylinder_measures

    from .cylinder import plot_cylinder_result

    cfg = spec.config
    lat, load = cfg["lattice"], cfg["load"]
    if lat["rigid_end_length"] not in (0, 0.0):
        raise ValueError("lattice.rigid_end_length is not supported with lattice.wrap = true")
    cell = spec.cell()
    geom = cylinder(cell, lat["nx"], lat["ny"], placement=lat["placement"])
    net, sets = build_cylinder_network(geom, spec.material(), lat["elements_per_strut"],
                                       spec.magnetization())
    for n in sets["bottom_ring"]:
        net.fix(int(n))
    field = None
    if load["type"] == "field":
        field = rm.UniformField(load["B"])
    else:
        for n in sets["top_ring"]:
            net.prescribe(int(n), "z", load["strain"] * geom.length)
    sol = rm.solve(net, field, steps=load["steps"], magnetic_model=load["magnetic_model"],
                   options=spec.options(), history=True)
    curve = []
    for lam, x, _ in sol.history:
        m = cylinder_measures(x, geom, sets["nodes"])
        row = dict(load_factor=lam, mean_radius_change=m.mean_radius_change,
                   max_radius_change=m.max_radius_change,
                   relative_radius_change=m.mean_radius_change / geom.radius,
                   axial_length_change=m.axial_length_change, axial_strain=m.axial_strain)
        if field is not None:
            row["B"] = [lam * b for b in load["B"]]
        elif m.axial_strain != 0:
            row["poisson_ratio"] = -(m.mean_radius_change / geom.radius) / m.axial_strain
        curve.append(row)
    files = {}
    if cfg["output"]["vtu"]:
        files["vtu"] = str(pl.write_vtu(sol, out / "result.vtu"))
    if cfg["output"]["png"]:
        files["cylinder_png"] = str(plot_cylinder_result(sol, geom.radius, out / "cylinder.png",
                                                         name=spec.name))
    geometry = dict(family=cell.family, radius=geom.radius, length=geom.length,
                    cells_around=lat["nx"], cells_along=lat["ny"], t=cell.t,
                    n_nodes=net.n_nodes, n_ribs=geom.n_ribs, n_elements=net.n_elements,
                    n_dofs=6 * net.n_nodes)
    definitions = dict(
        mean_radius_change="mean over the lattice joints of |(x, y)| - R, m",
        max_radius_change="largest |(x, y)| - R over the lattice joints, m",
        axial_length_change="mean u_z of the top ring minus that of the bottom ring, m")
    return _write_summary(spec, geometry, sol, definitions, curve, files, out)


def _curve_png(spec, cell, geo, sol, curve, path):
    load = spec.config["load"]
    arr = {k: np.array([r[k] for r in curve]) for k in
           ("right_mean_ux", "top_mean_uy", "max_ux", "max_uy")}
    if load["type"] == "field":
        sweep = planar.FieldSweepResult(
            t=cell.t, magnetic_model=load["magnetic_model"],
            roller=spec.config["boundary"]["roller"],
            field_values=np.array([r["B_magnitude"] for r in curve]),
            right_mean_ux=arr["right_mean_ux"], top_mean_uy=arr["top_mean_uy"],
            max_ux=arr["max_ux"], max_uy=arr["max_uy"], converged=sol.converged,
            message=sol.message, newton_iterations=sol.total_iterations,
            wall_time=sol.wall_time, solution=sol, geometry=geo, node_sets={})
        return pl.plot_field_sweep(sweep, path, title=f"{spec.name}: displacement against B")
    eps = np.array([r["applied_strain"] for r in curve])
    mech = planar.MechanicalResult(
        nx=geo.nx, ny=geo.ny, t=cell.t, roller=spec.config["boundary"]["roller"],
        elements_per_strut=spec.config["lattice"]["elements_per_strut"], width=geo.width,
        height=geo.height, applied_strain=eps, lateral_strain=arr["right_mean_ux"] / geo.width,
        poisson_ratio=np.array([r["poisson_ratio"] for r in curve]),
        right_mean_ux=arr["right_mean_ux"], top_uy=arr["top_mean_uy"], converged=sol.converged,
        message=sol.message, newton_iterations=sol.total_iterations, wall_time=sol.wall_time,
        solution=sol, geometry=geo, node_sets={})
    return pl.plot_poisson_curve(mech, path)


# ---------------------------------------------------------------------------- demo
def _diff(model: float, paper: float) -> str:
    d = model - paper
    return f"{d:+.3f} ({100.0 * d / paper:+.0f} %)"


def demo(out_dir, *, t: float | None = None, calibrate: bool = False,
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
    P = planar.PAPER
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
