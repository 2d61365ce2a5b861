"""Lattice design evaluator for sweeps: parameters in, a solved design's outputs out.

:func:`evaluate` builds one design (a planar array, or the array wrapped on a cylinder) with
:mod:`lattices`, solves it with :func:`rodmag.solve` and returns a flat dict of scalar outputs.
It is what :func:`rodmag.app.sweep.sweep` runs by default (``"rodmag.app.designs:evaluate"``).
Units are SI (m, T, A/m, Pa); the angle is in degrees, converted once here.

Parameters (defaults in :data:`DEFAULTS`)
    ============================  =============================================================
    ``family``                    ``"reentrant"`` (or ``"re-entrant"``), ``"hexagonal"``,
                                  ``"semireentrant"`` (or ``"semi-re-entrant"``)
    ``h``, ``l``, ``t``           horizontal rib, inclined rib, strut width, m
    ``h_over_l``, ``t_over_l``    instead of ``h`` / ``t``: ``h = h_over_l l``, ``t = t_over_l l``
    ``alpha_deg``                 inclined-rib angle to the horizontal, degrees
    ``depth``                     out-of-plane depth, m
    ``nx``, ``ny``                cells along x (around the cylinder if wrapped) and along y
    ``wrap``                      wrap the array on a cylinder (``nx`` cells around)
    ``magnetization``             ``"paper"`` (Fig. 6, inclined ribs), ``"axial"`` (along each
                                  inclined rib, pointing up), ``"none"``
    ``magnetization_magnitude``   A/m; ``None``: the pattern's own (paper: |M| = 2e6 A/m,
                                  axial: 2e6 A/m); ``"paper"`` is scaled to this magnitude
    ``field``                     T, along +y (planar) or along the axis +z (wrapped); ``None``:
                                  0.04 T, or 0 when a ``strain`` is applied
    ``strain``                    applied strain of the top edge (planar: u_y = strain H) or of
                                  the top ring (wrapped: u_z = strain L); ``None``: none
    ``model``                     magnetic model, ``"continuum"`` or ``"rotation"``
    ``elements_per_strut``        rod elements per rib (default 8: <= 0.5 % error, see README)
    ``steps``                     load increments (cut automatically on failure)
    ``roller``                    planar rollers ``"symmetry"`` or ``"plain"``
                                  (:mod:`lattices.supports`)
    ``rigid_end_length``          rigid end zones, m or ``"joint"`` (planar only; 0: joint_model)
    ``joint_model``               joints: ``"rigid_centreline"`` (default) or another of
                                  :data:`lattices.joints.JOINT_MODELS` (``"plain"``: rigid nodes)
    ``shear_modulus``,            material, Pa (the paper's: 3e5 and 3e8)
    ``bulk_modulus``
    ============================  =============================================================

Boundary conditions
    Planar: every node has ``z, rx, ry`` fixed; rollers on the left and bottom sides
    (the paper's S4); with a ``strain`` the top nodes move by ``u_y = strain H`` (and, with
    ``"symmetry"`` rollers, keep ``rz = 0``). Wrapped: the bottom ring is clamped (S6); with a
    ``strain`` the top ring moves by ``u_z = strain L``.

Outputs (:data:`OUTPUTS`; values at the last converged load factor; NaN where undefined)
    ``poisson_ratio``
        planar: ``-(right_ux / W) / (top_uy / H)``; wrapped: ``-(mean_radius_change / R) /
        axial_strain``; NaN when the vertical (axial) displacement is zero.
    ``right_ux``, ``top_uy`` (m)
        planar: mean u_x of the right-edge nodes and mean u_y of the top-edge nodes
        (:func:`lattices.edge_measures`); NaN when wrapped.
    ``max_ux``, ``max_uy`` (m)
        planar: largest u_x and u_y over all nodes; NaN when wrapped.
    ``strain_x``, ``strain_y``
        planar: ``right_ux / W`` and ``top_uy / H``; wrapped: the mean hoop strain and the
        axial strain.
    ``mean_radius_change``, ``max_radius_change``, ``axial_length_change`` (m)
        wrapped: :func:`lattices.cylinder_measures`; NaN when planar.
    ``radial_strain``, ``axial_strain``
        wrapped: :func:`lattices.cylinder_measures`; NaN when planar.
    ``peak_axial_strain``, ``peak_shear_strain``, ``peak_bending_strain``
        over all elements, relative to the reference state: ``max |Gamma_1 - Gamma0_1|``,
        ``max |(Gamma_2, Gamma_3) - (Gamma0_2, Gamma0_3)|``, and the largest surface strain from
        bending, ``max(|kappa_3 - kappa0_3| t / 2, |kappa_2 - kappa0_2| depth / 2)``.
    ``width``, ``height``, ``radius`` (m)
        array width W (circumference when wrapped), height H (length), cylinder radius R.
    ``converged``, ``load_factor``, ``iterations``, ``message``
        the solver's status (``iterations``: Newton iterations, all increments).
    ``solve_time`` (s), ``n_elements``
        the solver's status: its wall time and the number of rod elements.

Invalid geometry (a cell that does not exist, a strut too wide), bad parameters and a design
too large to solve (its estimated memory above half of the machine's, see
:mod:`rodmag.app.resources`) raise :class:`ValueError`, which a sweep records as 'invalid'.
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np

import lattices as lt
import rodmag as rm
from validation.paper import PAPER, PAPER_MAGNETIZATION_MAGNITUDE

from .resources import check_lattice_size
from .schema import Key, check_table

__all__ = ["PARAMETERS", "DEFAULTS", "OUTPUTS", "OUTPUT_UNITS", "COLUMN_UNITS", "FAMILIES",
           "MAGNETIZATIONS", "evaluate", "build_design", "resolve_inputs", "warm_up"]

FAMILIES = MappingProxyType({
    "reentrant": lt.ReEntrant, "re-entrant": lt.ReEntrant,
    "hexagonal": lt.Hexagonal,
    "semireentrant": lt.SemiReEntrant, "semi-re-entrant": lt.SemiReEntrant,
})
MAGNETIZATIONS = ("paper", "axial", "none")
MODELS = ("continuum", "rotation")
ROLLERS = lt.ROLLER_VARIANTS
#: magnitude of the paper's Fig. 6 magnetization and the default of "axial", A/m
PAPER_MAGNITUDE = PAPER_MAGNETIZATION_MAGNITUDE
DEFAULT_FIELD = PAPER.s4_field  # T

#: The design parameters: type, default, unit, choices (:class:`rodmag.app.schema.Key`).
PARAMETERS = MappingProxyType({
    "family": Key("str", "reentrant", choices=tuple(FAMILIES), doc="cell family"),
    "h": Key("positive", 6e-3, "m", doc="horizontal rib length"),
    "l": Key("positive", 4e-3, "m", doc="inclined rib length"),
    "alpha_deg": Key("number", 60.0, "deg", doc="inclined-rib angle to the horizontal"),
    "t": Key("positive", 1e-3, "m", doc="strut width"),
    "depth": Key("positive", 1e-3, "m", doc="out-of-plane depth"),
    "h_over_l": Key("positive", None, doc="h / l instead of h", optional=True),
    "t_over_l": Key("positive", None, doc="t / l instead of t", optional=True),
    "nx": Key("int", 6, doc="cells along x (around)", minimum=1, integral_floats=True),
    "ny": Key("int", 6, doc="cells along y (along the axis)", minimum=1, integral_floats=True),
    "wrap": Key("bool", False, doc="wrap the array on a cylinder"),
    "magnetization": Key("str", "paper", choices=MAGNETIZATIONS, doc="magnetization pattern"),
    "magnetization_magnitude": Key("number", None, "A/m", doc="|M|; None: the pattern's",
                                   optional=True),
    "field": Key("number", None, "T", doc="along +y (planar) or +z (wrapped); None: 0.04 T, "
                 "or 0 with a strain", optional=True),
    "strain": Key("number", None, doc="applied top-edge / top-ring strain", optional=True),
    "model": Key("str", "continuum", choices=MODELS, doc="magnetic model"),
    # 8: at most 0.5 % discretisation error on nu at 20 % and on the S4 displacements
    "elements_per_strut": Key("int", 8, doc="rod elements per rib", minimum=1,
                              integral_floats=True),
    "steps": Key("int", 1, doc="load increments", minimum=1, integral_floats=True),
    "roller": Key("str", "symmetry", choices=ROLLERS, doc="planar roller variant"),
    "rigid_end_length": Key("number_or_joint", 0.0, "m",
                            doc="rigid end zones (planar; 0: from joint_model)"),
    "joint_model": Key("str", lt.DEFAULT_JOINT_MODEL, choices=lt.JOINT_MODELS,
                       doc="how joints are modelled ('plain': rigid nodes only)"),
    "shear_modulus": Key("positive", PAPER.shear_modulus, "Pa", doc="mu"),
    "bulk_modulus": Key("positive", PAPER.bulk_modulus, "Pa", doc="K"),
})
#: Default of every design parameter.
DEFAULTS = MappingProxyType({k: key.default for k, key in PARAMETERS.items()})

OUTPUTS = (
    "poisson_ratio", "right_ux", "top_uy", "max_ux", "max_uy", "strain_x", "strain_y",
    "mean_radius_change", "max_radius_change", "radial_strain", "axial_strain",
    "axial_length_change", "peak_axial_strain", "peak_shear_strain", "peak_bending_strain",
    "width", "height", "radius", "converged", "load_factor", "iterations", "solve_time",
    "message", "n_elements",
)

#: Unit ("" = dimensionless) and meaning of every output.
OUTPUT_UNITS = MappingProxyType({
    "poisson_ratio": ("", "planar -(right_ux/W)/(top_uy/H); wrapped -(radial/axial strain)"),
    "right_ux": ("m", "mean u_x of the right-edge nodes (planar)"),
    "top_uy": ("m", "mean u_y of the top-edge nodes (planar)"),
    "max_ux": ("m", "largest u_x over all nodes (planar)"),
    "max_uy": ("m", "largest u_y over all nodes (planar)"),
    "strain_x": ("", "planar right_ux / W; wrapped mean hoop strain"),
    "strain_y": ("", "planar top_uy / H; wrapped axial strain"),
    "mean_radius_change": ("m", "mean |(x, y)| - R over the joints (wrapped)"),
    "max_radius_change": ("m", "largest |(x, y)| - R over the joints (wrapped)"),
    "radial_strain": ("", "mean_radius_change / R (wrapped)"),
    "axial_strain": ("", "axial length change / L (wrapped)"),
    "axial_length_change": ("m", "mean u_z of the top ring minus the bottom ring (wrapped)"),
    "peak_axial_strain": ("", "max |Gamma_1 - Gamma0_1| over the elements"),
    "peak_shear_strain": ("", "max |(Gamma_2, Gamma_3) - reference| over the elements"),
    "peak_bending_strain": ("", "largest surface strain from bending over the elements"),
    "width": ("m", "array width W (circumference when wrapped)"),
    "height": ("m", "array height H (length when wrapped)"),
    "radius": ("m", "cylinder radius R (wrapped)"),
    "converged": ("", "the solve reached load factor 1"),
    "load_factor": ("", "last converged load factor"),
    "iterations": ("", "Newton iterations over all increments"),
    "solve_time": ("s", "wall time of the solve, numba compilation excluded"),
    "message": ("", "the solver's message"),
    "n_elements": ("", "rod elements of the design"),
})

#: Unit and meaning of every input and output column (what a sweep store records).
COLUMN_UNITS = MappingProxyType({
    **{k: (key.unit, key.doc) for k, key in PARAMETERS.items()},
    **OUTPUT_UNITS,
})

_NAN = float("nan")


def _parameters(params) -> dict:
    """Defaults filled in, names and types checked (ValueError naming the parameter)."""
    if not isinstance(params, dict):
        raise TypeError(f"params must be a dict, got {type(params).__name__}")
    bad = sorted(set(params) - set(PARAMETERS))
    if bad:
        raise ValueError(f"unknown design parameter {bad[0]!r}; valid parameters: "
                         f"{sorted(PARAMETERS)}")
    for name, alt in (("h", "h_over_l"), ("t", "t_over_l")):
        if alt in params and params[alt] is not None and name in params:
            raise ValueError(f"give {name} or {alt}, not both (got {name}={params[name]!r}, "
                             f"{alt}={params[alt]!r})")
    p = check_table(params, PARAMETERS, "")
    q = {k: p[k] for k in ("family", "l", "alpha_deg", "depth", "nx", "ny", "elements_per_strut",
                           "steps", "wrap", "magnetization", "magnetization_magnitude",
                           "strain", "model", "roller", "shear_modulus", "bulk_modulus",
                           "joint_model")}
    q["h"] = p["h_over_l"] * q["l"] if p["h_over_l"] is not None else p["h"]
    q["t"] = p["t_over_l"] * q["l"] if p["t_over_l"] is not None else p["t"]
    field = p["field"]
    q["field"] = (DEFAULT_FIELD if q["strain"] is None else 0.0) if field is None else field
    check_lattice_size(q["nx"], q["ny"], q["elements_per_strut"], "design")
    rel = p["rigid_end_length"]
    q["rigid_end_length"] = rel
    if q["wrap"] and rel != 0.0:
        raise ValueError("rigid_end_length applies to planar designs only (wrap=false), got "
                         f"rigid_end_length={rel!r} with wrap=true")
    return q


def resolve_inputs(params: dict) -> dict:
    """Every design parameter as :func:`evaluate` uses it, defaults filled in (SI units).

    ``h`` and ``t`` are the lengths used (also when given as ``h_over_l``, ``t_over_l``, which
    are kept as given, else None); ``field`` is the field applied (T; 0.04 T, or 0 with a
    strain, when not given); ``magnetization_magnitude`` the magnitude applied (A/m; the
    pattern's own 2e6 A/m when not given, 0 for ``"none"``). What a sweep stores as inputs.
    ValueError as :func:`evaluate` for parameters it refuses.
    """
    q = _parameters(params)
    p = check_table(params, PARAMETERS, "")
    out = {k: q[k] if k in q else p[k] for k in PARAMETERS}
    if out["magnetization_magnitude"] is None:
        out["magnetization_magnitude"] = (0.0 if q["magnetization"] == "none"
                                          else float(PAPER_MAGNITUDE))
    return out


def _magnetization(q):
    kind, mag = q["magnetization"], q["magnetization_magnitude"]
    if kind == "none":
        return lt.NoMagnetization()
    if kind == "axial":
        return lt.AxialPattern(PAPER_MAGNITUDE if mag is None else mag)
    pattern = lt.paper_pattern()
    return pattern if mag is None else pattern.scaled(mag / PAPER_MAGNITUDE)


def build_design(params: dict):
    """The design's network, field and measuring data, without solving.

    Returns
    -------
    dict with ``network`` (rodmag.Network), ``field`` (rodmag.UniformField or None),
    ``geometry`` (LatticeGeometry or CylinderGeometry), ``node_sets``, ``parameters`` (the
    checked parameters, defaults filled in, SI units).
    """
    q = _parameters(params)
    cell = FAMILIES[q["family"]].from_degrees(h=q["h"], l=q["l"], alpha_deg=q["alpha_deg"],
                                              t=q["t"], depth=q["depth"])
    geo = lt.tile(cell, q["nx"], q["ny"])
    material = rm.Material(shear_modulus=q["shear_modulus"], bulk_modulus=q["bulk_modulus"])
    pattern = _magnetization(q)
    B = q["field"]
    if q["wrap"]:
        prob = lt.cylinder_problem(lt.wrap(geo), material,
                                   elements_per_strut=q["elements_per_strut"],
                                   magnetization=pattern, axial_strain=q["strain"],
                                   joint_model=q["joint_model"],
                                   field=(0.0, 0.0, B) if B != 0.0 else None)
    else:
        prob = lt.planar_problem(geo, material, elements_per_strut=q["elements_per_strut"],
                                 magnetization=pattern, roller=q["roller"],
                                 top_strain=q["strain"], rigid_end_length=q["rigid_end_length"],
                                 joint_model=q["joint_model"],
                                 field=(0.0, B, 0.0) if B != 0.0 else None)
    return {"problem": prob, "network": prob.network, "field": prob.field,
            "geometry": prob.geometry, "node_sets": prob.node_sets, "parameters": q}


def _peak_strains(res: rm.SolveResult, t: float, depth: float) -> dict:
    """Largest axial, shear and bending strains over the elements, against the reference."""
    now = res.element_strains()
    el = res.system.elements  # the reference strains: (rho0, psi0) / L0 (rodmag.element)
    ref = np.hstack([el.reference_relative_translation,
                     el.reference_relative_rotation]) / el.reference_length[:, None]
    d = now - ref
    return {
        "peak_axial_strain": float(np.max(np.abs(d[:, 0]))),
        "peak_shear_strain": float(np.max(np.hypot(d[:, 1], d[:, 2]))),
        "peak_bending_strain": float(max(np.max(np.abs(d[:, 5])) * 0.5 * t,
                                         np.max(np.abs(d[:, 4])) * 0.5 * depth)),
    }


def _ratio(num: float, den: float) -> float:
    return -num / den if den != 0.0 and math.isfinite(den) else _NAN


def evaluate(params: dict) -> dict:
    """Build, solve and measure one lattice design (see the module docstring).

    Parameters
    ----------
    params : dict
        Design parameters; missing ones take :data:`DEFAULTS`.

    Returns
    -------
    dict with every name of :data:`OUTPUTS` (floats, bool ``converged``, int ``iterations``
    and ``n_elements``, str ``message``).

    Raises
    ------
    ValueError
        Unknown or ill-typed parameters, impossible geometry.
    """
    d = build_design(params)
    q, geo, prob = d["parameters"], d["geometry"], d["problem"]
    res = prob.solve(steps=q["steps"], magnetic_model=q["model"])
    out = dict.fromkeys(OUTPUTS, _NAN)
    if q["wrap"]:
        m = prob.measure(res.positions)
        R, L = geo.radius, geo.length
        out.update(
            mean_radius_change=m.mean_radius_change, max_radius_change=m.max_radius_change,
            radial_strain=m.mean_radius_change / R, axial_strain=m.axial_strain,
            axial_length_change=m.axial_length_change,
            poisson_ratio=_ratio(m.mean_radius_change / R, m.axial_strain),
            strain_x=m.mean_radius_change / R, strain_y=m.axial_strain,
            width=2.0 * math.pi * R, height=L, radius=R)
    else:
        e = prob.measure(res.positions)
        W, H = geo.width, geo.height
        out.update(right_ux=e.right_mean_ux, top_uy=e.top_mean_uy, max_ux=e.max_ux,
                   max_uy=e.max_uy, strain_x=e.right_mean_ux / W, strain_y=e.top_mean_uy / H,
                   poisson_ratio=_ratio(e.right_mean_ux / W, e.top_mean_uy / H),
                   width=W, height=H)
    out.update(_peak_strains(res, q["t"], q["depth"]))
    out.update(converged=bool(res.converged), load_factor=float(res.load_factor),
               iterations=int(res.total_iterations), solve_time=float(res.wall_time),
               message=str(res.message), n_elements=int(res.system.elements.connectivity.shape[0]))
    return {k: (float(v) if isinstance(v, (np.floating, float)) else v) for k, v in out.items()}


def warm_up() -> None:
    """Solve a one-cell magnetic design, planar and wrapped: loads the numba kernels."""
    evaluate({"nx": 1, "ny": 1, "elements_per_strut": 1})
    evaluate({"nx": 3, "ny": 1, "elements_per_strut": 2, "wrap": True})


# what rodmag.app.sweep reads from an evaluator (it does not import this package)
evaluate.parameters = tuple(DEFAULTS)
evaluate.outputs = OUTPUTS
evaluate.warm_up = warm_up
evaluate.defaults = DEFAULTS
evaluate.resolve = resolve_inputs
evaluate.units = COLUMN_UNITS
