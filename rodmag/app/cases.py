"""Case files: planar lattice problems described in TOML, and the S4 demo of ``rodmag demo``.

:func:`run_case` takes a TOML file (or the dict it parses to), validates it against
:data:`SCHEMA`, solves it and writes into ``out_dir``: ``summary.json`` (inputs as understood,
status, displacements, the load curve), ``result.vtu`` (the deformed network) and PNGs
(``lattice.png``: undeformed and deformed struts at their width, coloured by displacement;
``curve.png`` when the load is stepped: Fig. 7 style for a field, Poisson's ratio for a strain).
Unknown tables or keys and wrong types raise ``ValueError`` naming the key with its table path
(``lattice.t``) and the valid choices or the expected type. Refused as well, before anything is
written: an empty case file; an array whose estimated memory exceeds the limit
(:mod:`rodmag.app.resources`, "needs about N GB"); an output folder that is a file or a
symlink, or holds one of the files written here as a symlink to outside it; an existing
``summary.json`` (the results of an earlier run) unless ``force=True`` (``--force``).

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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import lattices as lt
import rodmag as rm
from validation import planar
from validation import plotting as pl
from validation.cylinder import plot_cylinder_result
from validation.paper import PAPER

from .resources import check_lattice_size
from .schema import Key, coerce, read_toml

__all__ = ["SCHEMA", "load_case", "run_case", "CaseSpec", "FAMILIES", "PRESETS",
           "PATTERNS", "LOAD_TYPES", "STAGES"]

#: The stages of :func:`run_case`, in order, as passed to its ``progress`` callback.
STAGES = ("loading kernels", "building the lattice", "solving", "writing results")

FAMILIES = {"re-entrant": lt.ReEntrant, "hexagonal": lt.Hexagonal,
            "semi-re-entrant": lt.SemiReEntrant}
PRESETS = {
    "paper_magnetic": dict(h=6.0e-3, l=4.0e-3, alpha_deg=60.0, depth=1.0e-3),
    "paper_mechanical": dict(h=3.0e-3, l=2.0e-3, alpha_deg=60.0, depth=1.0e-3),
}
PATTERNS = ("paper", "uniform", "axial", "none")
LOAD_TYPES = ("field", "strain")
#: the definition of a curve's load factor, shared by the planar and the wrapped cases
_LOAD_FACTOR_DEFINITION = "fraction of the applied field or strain, -"


_N, _I, _B, _S, _V, _L = "number", "int", "bool", "str", "vec3", "list_str"

#: table -> key -> :class:`rodmag.app.schema.Key` (type, default, unit, choices, meaning).
#: "" is the top level.
SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key(_S, "case", doc="case name"),
        "description": Key(_S, "", doc="free text"),
    },
    "lattice": {
        "family": Key(_S, "re-entrant", choices=tuple(FAMILIES), doc="unit-cell family"),
        "preset": Key(_S, "paper_magnetic", choices=tuple(PRESETS),
                      doc="default h, l, alpha, depth"),
        "h": Key(_N, None, "m", doc="horizontal rib length"),
        "l": Key(_N, None, "m", doc="inclined rib length"),
        "alpha": Key(_N, None, "rad", doc="rib angle to the horizontal"),
        "alpha_deg": Key(_N, None, "deg", doc="rib angle to the horizontal"),
        "t": Key(_N, planar.DEFAULT_T_MAGNETIC, "m", doc="strut width"),
        "depth": Key(_N, None, "m", doc="out-of-plane depth"),
        "nx": Key(_I, 6, doc="cells along x", minimum=1),
        "ny": Key(_I, 6, doc="cells along y", minimum=1),
        "placement": Key(_S, "default", choices=tuple(lt.PLACEMENTS),
                         doc="box placement in the tiling"),
        "elements_per_strut": Key(_I, 8, doc="elements per rib", minimum=1),
        "rigid_end_length": Key("number_or_joint", 0.0, "m",
                                doc="rigid end zones or 'joint' (0: from joint_model)"),
        "joint_model": Key(_S, lt.DEFAULT_JOINT_MODEL, choices=lt.JOINT_MODELS,
                           doc="how joints are modelled ('plain': rigid nodes only)"),
        "wrap": Key(_B, False, doc="wrap onto a cylinder (nx cells around, ny along, axis z)"),
    },
    "material": {
        "shear_modulus": Key(_N, PAPER.shear_modulus, "Pa", doc="mu"),
        "bulk_modulus": Key(_N, PAPER.bulk_modulus, "Pa", doc="K"),
    },
    "magnetization": {
        "pattern": Key(_S, "paper", choices=PATTERNS, doc="residual magnetization pattern"),
        "inclined_up": Key(_V, lt.PAPER_M_INCLINED_UP, "A/m", doc="paper: M of '/' ribs"),
        "inclined_down": Key(_V, lt.PAPER_M_INCLINED_DOWN, "A/m", doc="paper: M of '\\' ribs"),
        "horizontal": Key(_V, (0.0, 0.0, 0.0), "A/m", doc="paper: M of horizontal ribs"),
        "vector": Key(_V, None, "A/m", doc="uniform: M of every rib"),
        "magnitude": Key(_N, None, "A/m", doc="axial: |M| along the ribs"),
        "kinds": Key(_L, ("inclined_up", "inclined_down"), choices=lt.RIB_KINDS,
                     doc="axial: magnetized rib kinds"),
    },
    "boundary": {
        "roller": Key(_S, "symmetry", choices=lt.ROLLER_VARIANTS, doc="roller variant"),
        "sides": Key(_L, ("left", "bottom"), choices=lt.BOUNDARY_NAMES, doc="sides on rollers"),
    },
    "load": {
        "type": Key(_S, "field", choices=LOAD_TYPES,
                    doc="magnetic field or applied vertical strain"),
        "B": Key(_V, (0.0, PAPER.s4_field, 0.0), "T", doc="uniform field"),
        "strain": Key(_N, PAPER.mechanical_strain,
                      doc="top-edge u_y / H (cylinder: top-ring u_z / length)"),
        "steps": Key(_I, 1, doc="equal load increments (each recorded)", minimum=1),
        "magnetic_model": Key(_S, "continuum", choices=planar.MAGNETIC_MODELS,
                              doc="magnetic energy"),
    },
    "solver": {
        "rtol": Key(_N, 1e-9, doc="Newton relative tolerance"),
        "max_iterations": Key(_I, 30, doc="Newton iterations per increment", minimum=1),
        "max_step_cuts": Key(_I, 10, doc="halvings of a failed increment", minimum=0),
        "max_increments": Key(_I, 10000, doc="increments attempted in all", minimum=1),
        "min_step": Key(_N, 1e-4, doc="smallest increment relative to the nominal one"),
        "max_wall_time": Key(_N, None, "s", doc="stop after this long", optional=True),
    },
    "output": {
        "png": Key(_B, True, doc="write lattice.png (and curve.png)"),
        "vtu": Key(_B, True, doc="write result.vtu"),
        "components": Key(_L, ("x", "y"), choices=pl.COMPONENTS,
                          doc="coloured displacement components"),
    },
}


def _validate(raw: dict, max_memory: float | None = None) -> dict:
    if not isinstance(raw, dict):
        raise ValueError(f"a case must be a TOML table (dict), got {type(raw).__name__}")
    tables = [t for t in SCHEMA if t]
    out: dict[str, dict] = {t: {} for t in SCHEMA}
    for key, value in raw.items():
        if key in SCHEMA[""]:
            out[""][key] = coerce(key, SCHEMA[""][key], value)
        elif key in SCHEMA:
            if not isinstance(value, dict):
                raise ValueError(f"[{key}] must be a table, got {type(value).__name__} {value!r}")
            for k, v in value.items():
                if k not in SCHEMA[key]:
                    raise ValueError(f"unknown key '{key}.{k}'; valid keys in [{key}]: "
                                     + ", ".join(SCHEMA[key]))
                out[key][k] = coerce(f"{key}.{k}", SCHEMA[key][k], v)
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
    check_lattice_size(lat["nx"], lat["ny"], lat["elements_per_strut"], "[lattice]",
                       max_memory)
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
                                    max_step_cuts=s["max_step_cuts"],
                                    max_increments=s["max_increments"], min_step=s["min_step"],
                                    max_wall_time=s["max_wall_time"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"[solver]: {exc}") from None


#: the files :func:`run_case` may write into its output folder
OUTPUT_FILES = ("summary.json", "result.vtu", "lattice.png", "curve.png", "cylinder.png")


def load_case(path_or_dict, max_memory: float | None = None) -> CaseSpec:
    """Parse (a TOML file path, or its dict) and validate into a :class:`CaseSpec`.

    ``max_memory``: bytes the array may need (default: half of the machine's memory).
    """
    if isinstance(path_or_dict, dict):
        raw = path_or_dict
    else:
        path = Path(path_or_dict)
        raw = read_toml(path, "case file")
        if not raw:
            raise ValueError(f"{path}: the case file is empty; a case needs at least one of "
                             "the tables " + ", ".join(f"[{t}]" for t in SCHEMA if t))
    return CaseSpec(_validate(raw, max_memory))


def check_output_folder(out_dir, force: bool = False, files=OUTPUT_FILES) -> Path:
    """Refuse an output folder that would be written through a symlink or would lose results.

    Raises ValueError when ``out_dir`` exists and is not a folder, is a symlink, or holds one
    of ``files`` as a symlink pointing outside it, or as a folder; and, unless ``force``, when
    it holds ``summary.json`` (an earlier run's results). Nothing is created here.
    """
    out = Path(out_dir)
    if out.is_symlink():
        raise ValueError(f"output folder {str(out)!r} is a symlink (to "
                         f"{str(out.resolve())!r}); refused: give the real folder")
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {str(out)!r} exists and is not a folder")
    if not out.exists():
        for parent in out.parents:
            if parent.exists() and not parent.is_dir():
                raise ValueError(f"output folder {str(out)!r}: {str(parent)!r} is a file, "
                                 "not a folder")
        return out
    root = out.resolve()
    for name in files:
        f = out / name
        if f.is_symlink():
            target = f.resolve()
            if root not in target.parents:
                raise ValueError(f"{str(f)!r} is a symlink to {str(target)!r}, outside the "
                                 "output folder; refused (nothing is written through it)")
        if f.is_dir():
            raise ValueError(f"{str(f)!r} is a folder; the results need that name")
    summary = out / "summary.json"
    if (summary.exists() or summary.is_symlink()) and not force:
        raise ValueError(f"{str(summary)!r} exists (the results of an earlier run); choose "
                         "another output folder, or pass --force (force=True) to overwrite")
    return out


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


def run_case(path_or_dict, out_dir, *, force: bool = False,
             max_memory: float | None = None, progress=None, warm=None) -> dict:
    """Solve a case (TOML path or dict) and write its results into ``out_dir``.

    Returns the summary dict that is written to ``summary.json`` (SI units: displacements
    in m, field in T). Raises ValueError on a bad case or a refused output folder
    (:func:`check_output_folder`; ``force`` overwrites an earlier ``summary.json``), before
    anything is written (see the module docstring).

    ``progress``: optional ``callback(stage: str)``, called as each of :data:`STAGES`
    begins. ``warm``: optional function of no arguments run once the case is checked and
    before anything is solved (the CLI passes :func:`rodmag.app.warmup.warm_up`, so that
    compilation is neither in ``wall_time`` nor spent on a case that is refused).
    """
    stage = progress or (lambda name: None)
    spec = load_case(path_or_dict, max_memory)
    cfg = spec.config
    out = check_output_folder(out_dir, force)
    spec.cell()  # geometry, material, solver and magnetization errors before the folder is made
    spec.material()
    spec.options()
    spec.magnetization()
    stage(STAGES[0])
    if warm is not None:
        warm()
    stage(STAGES[1])
    out.mkdir(parents=True, exist_ok=True)
    if cfg["lattice"]["wrap"]:
        return _run_cylinder_case(spec, out, stage)
    lat, bnd, load = cfg["lattice"], cfg["boundary"], cfg["load"]
    cell = spec.cell()
    geo = lt.tile(cell, lat["nx"], lat["ny"], placement=lat["placement"])
    by_field = load["type"] == "field"
    prob = lt.planar_problem(
        geo, spec.material(), elements_per_strut=lat["elements_per_strut"],
        magnetization=spec.magnetization(), roller=bnd["roller"], rollers=bnd["sides"],
        rigid_end_length=lat["rigid_end_length"], joint_model=lat["joint_model"],
        field=load["B"] if by_field else None,
        top_strain=None if by_field else load["strain"])
    net, sets, field = prob.network, prob.node_sets, prob.field
    stage(STAGES[2])
    steps = load["steps"]
    lams = np.linspace(0.0, 1.0, steps + 1)
    if not by_field:
        lams = lams[1:]
    try:
        states, sol = planar.follow_load_path(net, field, lams, load["magnetic_model"],
                                              spec.options())
    except rm.RigidBodyModeError as exc:
        raise ValueError(f"[boundary]: the supports leave a rigid-body motion free ({exc}); "
                         "add sides to boundary.sides") from None
    curve = []
    for lam, u in states:
        m = lt.edge_measures(u, sets)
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
    stage(STAGES[3])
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
        right_max_ux="largest u_x over the 'right' boundary nodes, m",
        top_max_uy="largest u_y over the 'top' boundary nodes, m",
        max_ux="largest u_x over all network nodes, m",
        max_uy="largest u_y over all network nodes, m",
        load_factor=_LOAD_FACTOR_DEFINITION,
        B_magnitude="|B| at this load factor, T",
        applied_strain="top-edge strain at this load factor, -",
        poisson_ratio="-(right_mean_ux / W) / applied_strain, -")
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
                       increments=len(sol.steps), wall_time=sol.wall_time,
                       compile_time=sol.compile_time),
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


def _run_cylinder_case(spec, out: Path, stage=lambda name: None) -> dict:
    """A wrapped lattice: the bottom ring clamped; a field, or the top ring moved along z."""
    cfg = spec.config
    lat, load = cfg["lattice"], cfg["load"]
    if lat["rigid_end_length"] not in (0, 0.0):
        raise ValueError("lattice.rigid_end_length is not supported with lattice.wrap = true")
    cell = spec.cell()
    geom = lt.cylinder(cell, lat["nx"], lat["ny"], placement=lat["placement"])
    by_field = load["type"] == "field"
    prob = lt.cylinder_problem(geom, spec.material(), elements_per_strut=lat["elements_per_strut"],
                               magnetization=spec.magnetization(),
                               joint_model=lat["joint_model"],
                               field=load["B"] if by_field else None,
                               axial_strain=None if by_field else load["strain"])
    net, field = prob.network, prob.field
    stage(STAGES[2])
    sol = prob.solve(steps=load["steps"], magnetic_model=load["magnetic_model"],
                     options=spec.options(), history=True)
    curve = []
    for lam, x, _ in sol.history:
        m = prob.measure(x)
        row = dict(load_factor=lam, mean_radius_change=m.mean_radius_change,
                   max_radius_change=m.max_radius_change,
                   relative_radius_change=m.mean_radius_change / geom.radius,
                   axial_length_change=m.axial_length_change, axial_strain=m.axial_strain)
        if field is not None:
            row["B"] = [lam * b for b in load["B"]]
        elif m.axial_strain != 0:
            row["poisson_ratio"] = -(m.mean_radius_change / geom.radius) / m.axial_strain
        curve.append(row)
    stage(STAGES[3])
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
        axial_length_change="mean u_z of the top ring minus that of the bottom ring, m",
        relative_radius_change="mean_radius_change / R, -",
        axial_strain="axial_length_change / L, -",
        load_factor=_LOAD_FACTOR_DEFINITION,
        B="the applied field at this load factor, T",
        poisson_ratio="-(relative_radius_change) / axial_strain, -")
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
