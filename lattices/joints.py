"""Joint models of rod networks of stocky lattices (DESIGN.md "Joints of stocky lattices").

Where struts of width t meet at angle theta, their rectangles overlap up to the *overlap length*

    e = (t/2) / tan(theta/2)

from the joint along each centreline (theta: the smallest angle to another rib at that end;
:meth:`lattices.LatticeGeometry.joint_lengths`). The overlap is solid material: a plain rod
network (the rods flexible up to the node) is too compliant for stocky struts; a rigid zone over
the whole overlap is too stiff, because the joint itself deforms (the strut's root rotates in the
elastic joint block). The models here, one rule from the geometry alone (no fitted constant per
cell or angle):

``"plain"``
    no joint: rods flexible up to the nodes.
``"rigid_overlap"``
    rigid end zones of the overlap length e (``rigid_end_length="joint"`` of the builders).
``"rigid_half_overlap"``
    rigid end zones e/2.
``"rigid_disc"``
    rigid end zones of the joint disc's radius t/2 (the solid of :mod:`lattices.solid` has round
    joints, discs of diameter t), whatever the angle.
``"root"``
    rigid overlap with the elastic root rotation of a strut built into a block of its own
    material: O'Donnell (1960, J. Appl. Mech. 27, 461) gives the root rotation of a beam of
    depth t clamped into an elastic half-plane as phi = 16.67 M / (pi E t^2) (plane stress, per
    unit depth), which is the rotation of an extra flexible length c t with
    c = 16.67 / (12 pi) = 0.442 (:data:`ROOT_FLEXIBILITY`). The rigid zone is the overlap less
    that length, ``max(e - c t, 0)``: 0.424 t at 60 deg, 0 at 120 deg (the hexagonal joint is
    plain). Closed form, geometric, reduces to plain as t -> 0 (e is proportional to t).
``"rigid_centreline"``
    rigid end zones up to where the neighbouring strut's facing edge crosses this strut's
    centreline, ``(t/2) / sin(theta)``, never beyond the overlap: ``min(e, (t/2)/sin(theta))``
    = ``e min(1, 1 / (2 cos^2(theta/2)))``. Beyond that point the strut's neutral axis is in its
    own material only; nearer the node it runs inside the neighbour. 2/3 of the overlap at
    60 deg (0.577 t), the whole overlap for theta >= 90 deg (where the centreline never enters
    the neighbour's rectangle and the overlap e <= t/2 is the joint core).
``"tapered"``
    the section follows the solid's width near the joint: each joint end is split into
    :data:`TAPER_PIECES` sub-rods over its overlap length e whose width is the solid's local
    width (the chord of ``lattices.lattice_polygon`` perpendicular to the centreline through the
    centreline point, connected part, made non-increasing away from the node: beyond the node
    the chord runs obliquely through the neighbouring strut, whose material it is), averaged in
    bending compliance (mean of 1/w^3) over the sub-rod. The rib then becomes several rods.

``"<model>+depth"`` (every rigid model but ``"rigid_overlap"``)
    the in-plane model plus the *depth restraint* of a deep strut at its joints. A strut of
    width t and depth b bending in the lattice plane contracts through its depth on the
    tension side and expands on the compression side (Poisson); a joint block holds that
    deformation at the strut's root, so near a joint the strut is in plane strain through the
    depth (modulus E / (1 - nu^2), +33 % for rubber) over a boundary layer whose length scales
    with b, not t. The rod is plane stress, so this is a 3D effect the rod cannot see by
    itself: it makes the continuum of the paper's 1 mm deep lattices 6 to 20 % stiffer than
    their plane-stress limit (``validation.joints``: b = t/4 against b = 1 mm). The model puts
    one element in plane strain (``rodmag.Network.add_rod(restrained_ends=...)``) of length
    ``chi(b / t) b / pi`` next to each joint's rigid zone. b / pi is the plane-strain length
    that reproduces a clamped strip's root stiffening (continuum cantilevers of L = 2 mm,
    t = 0.1 mm, b from 0.1 to 2 mm: 0.28 b to 0.34 b). A joint block is not a clamp: it holds
    a deep strut (b >> t) as a clamp does but a compact one (b ~ t) hardly, and
    ``chi = 1 - exp(-b / (4 t))`` (:func:`depth_restraint`) follows the continuum's depth
    effect on S1's stiffness (one constant, :data:`DEPTH_RESTRAINT_SCALE`, fitted there once;
    the alpha = 70 deg and hexagonal cells and S4 check it in ``validation.joints``). The zones
    shrink where they would leave less than ``MIN_FLEXIBLE`` of a rib flexible.

The models become rod *pieces* per rib (:func:`rib_pieces`): ``(s0, s1, width, rigid)`` in m
along the rib; :func:`add_rib` turns them into rods of a network (one rod with ``rigid_ends``
when the width is uniform, so that rod k is rib k; several rods otherwise).
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np

import rodmag as rm

__all__ = [
    "JOINT_MODELS", "DEFAULT_JOINT_MODEL", "RIGID_MODELS", "DEPTH_MODELS", "DEPTH_RESTRAINT",
    "MIN_FLEXIBLE", "DEPTH_RESTRAINT_SCALE", "depth_restraint", "restrained_zone_lengths",
    "ROOT_FLEXIBILITY", "TAPER_PIECES",
    "Piece", "check_joint_model", "overlap_lengths", "joint_ends", "joint_angles",
    "rigid_zone_lengths", "local_widths", "rib_pieces", "rib_zones", "zone_pieces", "add_rib",
    "add_ribs", "add_zoned_ribs",
]

#: c of the root model: O'Donnell's root rotation 16.67 M / (pi E t^2) as an extra length c t
ROOT_FLEXIBILITY = 16.67 / (12.0 * math.pi)
#: sub-rods per joint end of the tapered model
TAPER_PIECES = 3

#: the models that are rigid end zones (one rod per rib)
RIGID_MODELS: tuple[str, ...] = ("plain", "rigid_overlap", "rigid_half_overlap", "rigid_disc",
                                 "root", "rigid_centreline")
#: the in-plane models with the depth restraint of a deep strut at its joints ("+depth")
DEPTH_MODELS: tuple[str, ...] = tuple(f"{m}+depth" for m in RIGID_MODELS if m != "rigid_overlap")
JOINT_MODELS: tuple[str, ...] = (*RIGID_MODELS, "tapered", *DEPTH_MODELS)
#: fraction of the clamped boundary layer b / pi over which a joint holds a strut's
#: Poisson contraction through the depth (see the module docstring)
DEPTH_RESTRAINT = 1.0
#: b / t scale of the restraint's decay, chi = 1 - exp(-b / (4 t)) (fitted once on S1's top
#: force at 2 % strain against the continuum's depth effect; RE70, HEX and S4 check it)
DEPTH_RESTRAINT_SCALE = 4.0
#: the least flexible fraction of a rib the depth-restrained zones leave
MIN_FLEXIBLE = 0.2
#: the builders' default (chosen by validation.joints against the converged continuum)
DEFAULT_JOINT_MODEL = "rigid_centreline"


class Piece(NamedTuple):
    """One rod of a rib: from s0 to s1 (m, along the rib from its start node), section width
    (m, in-plane), whether it is a rigid zone, and whether it is a depth-restrained zone
    (plane strain through the depth, ``rodmag.Network.add_rod(restrained_ends=...)``)."""

    s0: float
    s1: float
    width: float
    rigid: bool
    restrained: bool = False


def check_joint_model(model) -> str:
    if model not in JOINT_MODELS:
        raise ValueError(f"joint_model must be one of {JOINT_MODELS}, got {model!r}")
    return model


def _split(model: str) -> tuple[str, bool]:
    """(in-plane model, with the depth restraint)."""
    base, plus, extra = model.partition("+")
    return base, plus == "+" and extra == "depth"


def depth_restraint(depth: float, t: float) -> float:
    """chi(b / t) = DEPTH_RESTRAINT (1 - exp(-b / (DEPTH_RESTRAINT_SCALE t))): the part of a
    clamp's plane-strain boundary layer a joint block holds on a strut of depth b and width t
    (a deep strut, b >> t, is held as by a clamp; a compact one, b ~ t, hardly)."""
    return DEPTH_RESTRAINT * (1.0 - math.exp(-float(depth) / (DEPTH_RESTRAINT_SCALE * float(t))))


def restrained_zone_lengths(geometry, model: str, *, rigid=None) -> np.ndarray:
    """(n_ribs, 2) m: depth-restrained zone lengths of ``model`` next to its rigid zones at
    joint ends: ``chi(b / t) b / pi`` (b the lattice depth, :func:`depth_restraint`; 0 without
    ``+depth``), scaled down on a rib where rigid plus restrained zones would leave less than
    ``MIN_FLEXIBLE`` of its length flexible. ``rigid``: the model's
    :func:`rigid_zone_lengths`, if already computed."""
    base, depth = _split(check_joint_model(model))
    joint = joint_ends(geometry)
    if not depth:
        return np.zeros(joint.shape)
    L = np.asarray(geometry.rib_lengths, dtype=float)
    z = rigid_zone_lengths(geometry, base) if rigid is None else np.asarray(rigid)
    held = np.maximum((1.0 - MIN_FLEXIBLE) * L - z.sum(axis=1), 0.0)  # most that may be held
    ell = np.where(joint, depth_restraint(geometry.cell.depth, geometry.cell.t)
                   * geometry.cell.depth / math.pi, 0.0)
    total = ell.sum(axis=1)
    scale = np.where(total > held, held / np.where(total > 0, total, 1.0), 1.0)
    return ell * scale[:, None]


def joint_ends(geometry) -> np.ndarray:
    """(n_ribs, 2) bool: rib ends at a joint (a node of two or more ribs)."""
    return np.asarray(geometry.node_degree)[np.asarray(geometry.ribs)] >= 2


def overlap_lengths(geometry, t: float | None = None) -> np.ndarray:
    """(n_ribs, 2) m: the overlap length e = (t/2)/tan(theta/2) at each joint end (0 else)."""
    return np.array(geometry.joint_lengths(t), dtype=float)


def joint_angles(geometry, t: float | None = None, *, overlap=None) -> np.ndarray:
    """(n_ribs, 2) rad: the smallest angle theta to another rib at each joint end (pi at free
    and cut ends), from e = (t/2)/tan(theta/2) (``overlap``: these e, if already known)."""
    t = geometry.cell.t if t is None else float(t)
    e = overlap_lengths(geometry, t) if overlap is None else overlap
    with np.errstate(divide="ignore"):
        theta = 2.0 * np.arctan2(0.5 * t, e)
    return np.where(joint_ends(geometry) & (e > 0), theta, math.pi)


def rigid_zone_lengths(geometry, model: str, t: float | None = None) -> np.ndarray:
    """(n_ribs, 2) m: rigid end-zone lengths of ``model`` (0 for "plain" and "tapered")."""
    model = _split(check_joint_model(model))[0]
    t = geometry.cell.t if t is None else float(t)
    e = overlap_lengths(geometry, t)
    joint = joint_ends(geometry)
    if model in ("plain", "tapered"):
        z = np.zeros_like(e)
    elif model == "rigid_overlap":
        z = e
    elif model == "rigid_half_overlap":
        z = 0.5 * e
    elif model == "rigid_disc":
        z = np.full_like(e, 0.5 * t)
    elif model == "root":
        z = np.maximum(e - ROOT_FLEXIBILITY * t, 0.0)
    else:  # rigid_centreline
        z = np.minimum(e, 0.5 * t / np.sin(joint_angles(geometry, t, overlap=e)))
    return np.where(joint, z, 0.0)


def local_widths(geometry, rib: int, s, polygon=None) -> np.ndarray:
    """The solid's width (m) across rib ``rib`` at stations ``s`` (m from its start node): the
    connected chord of ``lattices.lattice_polygon`` on the line perpendicular to the centreline
    through the centreline point."""
    import shapely

    from .solid import lattice_polygon

    poly = lattice_polygon(geometry) if polygon is None else polygon
    a, b = (np.asarray(geometry.nodes)[i] for i in geometry.ribs[rib])
    u = (b - a) / np.linalg.norm(b - a)
    n = np.array([-u[1], u[0]])
    reach = 4.0 * max(geometry.width, geometry.height)
    out = []
    for si in np.atleast_1d(np.asarray(s, dtype=float)):
        p = a + si * u
        line = shapely.LineString([p - reach * n, p + reach * n])
        cut = poly.intersection(line)
        parts = getattr(cut, "geoms", [cut])
        pt = shapely.Point(p)
        w = 0.0
        for g in parts:
            if g.length > 0 and g.distance(pt) <= 1e-9 * reach:
                w = max(w, g.length)
        out.append(w if w > 0 else geometry.cell.t)
    return np.array(out)


def rib_zones(geometry, model: str):
    """Rigid and depth-restrained end zones of every rib under a rigid-zone ``model`` (all
    but ``"tapered"``): ``(rigid, restrained)``, each (n_ribs, 2) float, m."""
    check_joint_model(model)
    if model == "tapered":
        raise ValueError("joint_model='tapered' has no end zones; use rib_pieces")
    L = np.asarray(geometry.rib_lengths, dtype=float)
    z = rigid_zone_lengths(geometry, model)
    too_long = z.sum(axis=1) >= L
    if np.any(too_long):
        r = int(np.flatnonzero(too_long)[0])
        raise ValueError(f"joint_model={model!r}: rigid end zones {z[r].tolist()} m of rib "
                         f"{r} leave no flexible length (rib length {L[r]!r} m)")
    return z, restrained_zone_lengths(geometry, model, rigid=z)


def zone_pieces(rigid, restrained, lengths, t: float) -> list:
    """The :class:`Piece` lists of ribs of width ``t`` with end zones ``rigid`` and
    ``restrained`` (n_ribs, 2) m and lengths (n_ribs,) m."""
    z, h = rigid, restrained
    out = []
    for k in range(len(lengths)):
        a0, a1 = float(z[k, 0]), float(z[k, 0] + h[k, 0])
        b1, b0 = float(lengths[k] - z[k, 1]), float(lengths[k] - z[k, 1] - h[k, 1])
        ps = []
        if z[k, 0] > 0:
            ps.append(Piece(0.0, a0, t, True))
        if h[k, 0] > 0:
            ps.append(Piece(a0, a1, t, False, True))
        ps.append(Piece(a1, b0, t, False))
        if h[k, 1] > 0:
            ps.append(Piece(b0, b1, t, False, True))
        if z[k, 1] > 0:
            ps.append(Piece(b1, float(lengths[k]), t, True))
        out.append(ps)
    return out


def rib_pieces(geometry, model: str, *, pieces: int = TAPER_PIECES, polygon=None):
    """The rods of every rib under ``model``: list (one per rib) of lists of :class:`Piece`."""
    check_joint_model(model)
    t = geometry.cell.t
    L = np.asarray(geometry.rib_lengths, dtype=float)
    out = []
    if model != "tapered":
        z, h = rib_zones(geometry, model)
        return zone_pieces(z, h, L, t)
    from .solid import lattice_polygon

    poly = lattice_polygon(geometry) if polygon is None else polygon
    e = overlap_lengths(geometry)
    e = np.where(joint_ends(geometry), e, 0.0)
    q = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])  # Gauss points on (-1, 1)
    wq = np.array([5.0, 8.0, 5.0]) / 18.0
    for k in range(geometry.n_ribs):
        if e[k].sum() >= L[k]:
            raise ValueError(f"joint_model='tapered': overlaps {e[k].tolist()} m of rib {k} "
                             f"cover it (length {L[k]!r} m)")
        ends = []
        for j in (0, 1):
            if e[k, j] <= 0:
                ends.append([])
                continue
            # pieces from the node outward; widths at their Gauss points, made non-increasing
            # away from the node (the perpendicular chord beyond the node crosses the
            # neighbouring strut obliquely, which is that strut's material, not this one's)
            edges = np.linspace(0.0, e[k, j], pieces + 1)
            d = (0.5 * (edges[:-1] + edges[1:])[:, None]
                 + 0.5 * np.diff(edges)[:, None] * q[None, :]).ravel()
            s_rib = d if j == 0 else L[k] - d
            w = np.minimum.accumulate(local_widths(geometry, k, s_rib, poly)).reshape(pieces, 3)
            w_eff = (w**-3.0 @ wq) ** (-1.0 / 3.0)
            zone = []
            for i in range(pieces):
                a0, a1 = (edges[i], edges[i + 1]) if j == 0 else (L[k] - edges[i + 1],
                                                                    L[k] - edges[i])
                zone.append(Piece(float(a0), float(a1), float(w_eff[i]), False))
            ends.append(zone if j == 0 else zone[::-1])
        ps = ends[0] + [Piece(float(e[k, 0]), float(L[k] - e[k, 1]), t, False)] + ends[1]
        out.append(ps)
    return out


def _one_rod(pieces):
    """(width, (r0, r1), (h0, h1)) when the pieces make one rod with end zones:
    [rigid] [restrained] flexible [restrained] [rigid], one width; else None."""
    widths = {p.width for p in pieces if not p.rigid}
    kinds = "".join("r" if p.rigid else "h" if p.restrained else "f" for p in pieces)
    if len(widths) != 1 or not re.fullmatch("r?h?fh?r?", kinds):
        return None
    r0 = pieces[0].s1 if pieces[0].rigid else 0.0
    r1 = (pieces[-1].s1 - pieces[-1].s0) if pieces[-1].rigid else 0.0
    flex = kinds.index("f")  # restrained pieces before and after the flexible one
    h0 = sum(p.s1 - p.s0 for p in pieces[:flex] if p.restrained)
    h1 = sum(p.s1 - p.s0 for p in pieces[flex + 1:] if p.restrained)
    return widths.pop(), (r0, r1), (h0, h1)


def add_rib(net: rm.Network, start: int, end: int, pieces, *, material: rm.Material,
            depth: float, elements: int, magnetization, width_scale: float = 1.0,
            shear_coefficient: float = 5.0 / 6.0, normal=(0.0, 0.0, 1.0)) -> list:
    """Add one straight rib from network node ``start`` to ``end`` as the rods of ``pieces``.

    Uniform width (rigid-zone models): one rod with ``rigid_ends`` and ``elements`` flexible
    elements. Otherwise one rod per piece, the flexible middle with ``elements`` elements, the
    joint pieces with one each. width_scale multiplies every width (0.5: a symmetry half rib).
    Returns the list of rods added."""
    return add_ribs(net, [start], [end], [pieces], material=material, depth=depth,
                    elements=elements, magnetization=[magnetization],
                    width_scale=[width_scale], shear_coefficient=shear_coefficient,
                    normal=normal)[0]


def add_ribs(net: rm.Network, starts, ends, pieces, *, material: rm.Material, depth: float,
             elements: int, magnetization, width_scale=None,
             shear_coefficient: float = 5.0 / 6.0, normal=(0.0, 0.0, 1.0)) -> list:
    """:func:`add_rib` for every rib ``k`` (``starts[k]`` to ``ends[k]``, ``pieces[k]``,
    ``magnetization`` (n, 3) A/m, ``width_scale`` (n,) or None for 1): the same rods in the
    same order. When every rib is one rod (the rigid-zone models) they are added by one
    ``Network.add_rods`` call. Returns one list of rods per rib."""
    n = len(pieces)
    scale = np.ones(n) if width_scale is None else np.asarray(width_scale, dtype=float)
    one = [_one_rod(ps) for ps in pieces]
    if all(o is not None for o in one):
        rods = add_zoned_ribs(net, starts, ends, np.array([o[1] for o in one], dtype=float),
                              np.array([o[2] for o in one], dtype=float),
                              width=np.array([o[0] for o in one]) * scale, material=material,
                              depth=depth, elements=elements, magnetization=magnetization,
                              shear_coefficient=shear_coefficient, normal=normal)
        return [[r] for r in rods]
    out = []
    for k in range(n):
        if one[k] is not None:
            w, ends_k, held = one[k]
            out.append(add_zoned_ribs(net, [starts[k]], [ends[k]], np.array([ends_k]),
                                      np.array([held]), width=w * scale[k], material=material,
                                      depth=depth, elements=elements,
                                      magnetization=np.asarray(magnetization[k])[None, :],
                                      shear_coefficient=shear_coefficient, normal=normal))
            continue
        out.append(_add_pieces(net, int(starts[k]), int(ends[k]), pieces[k], material=material,
                               depth=depth, elements=elements, magnetization=magnetization[k],
                               width_scale=float(scale[k]),
                               shear_coefficient=shear_coefficient, normal=normal))
    return out


def add_zoned_ribs(net: rm.Network, starts, ends, rigid, restrained, *, width,
                   material: rm.Material, depth: float, elements: int, magnetization,
                   shear_coefficient: float = 5.0 / 6.0, normal=(0.0, 0.0, 1.0)) -> list:
    """Add straight ribs of one rod each, with end zones ``rigid`` and ``restrained``
    (n, 2) m (:func:`rib_zones`) and widths ``width`` (n,) m, by one ``Network.add_rods``
    call; returns the n rods: those :func:`add_rib` makes of their pieces."""
    w = np.broadcast_to(np.asarray(width, dtype=float), (len(rigid),))
    sections = {}
    for v in np.unique(w):  # a lattice has a few distinct widths: one section each
        sections[float(v)] = rm.RectSection(width=float(v), depth=depth,
                                            shear_coefficient=shear_coefficient)
    return net.add_rods(np.asarray(starts, dtype=np.int64), np.asarray(ends, dtype=np.int64),
                        section=[sections[float(v)] for v in w], material=material,
                        elements=int(elements), normal=normal,
                        magnetization=np.asarray(magnetization, dtype=float),
                        rigid_ends=rigid, restrained_ends=restrained)


def _add_pieces(net, start, end, pieces, *, material, depth, elements, magnetization,
                width_scale, shear_coefficient, normal) -> list:
    """One rod per piece (tapered joints), the longest with ``elements`` elements."""
    Xa, Xb = net.reference_positions[start], net.reference_positions[end]
    L = float(np.linalg.norm(Xb - Xa))
    nodes = [start]
    for p in pieces[:-1]:
        nodes.append(net.add_node(Xa + (p.s1 / L) * (Xb - Xa)))
    nodes.append(end)
    rods = []
    longest = int(np.argmax([p.s1 - p.s0 for p in pieces]))
    for i, p in enumerate(pieces):
        sec = rm.RectSection(width=p.width * width_scale, depth=depth,
                             shear_coefficient=shear_coefficient)
        rods.append(net.add_rod(nodes[i], nodes[i + 1], section=sec,
                                material=_rigid_material(material) if p.rigid else material,
                                elements=int(elements) if i == longest else 1, normal=normal,
                                magnetization=magnetization, depth_restrained=p.restrained))
    return rods


def _rigid_material(material: rm.Material) -> rm.Material:
    f = rm.network.RIGID_ZONE_FACTOR
    return rm.Material(material.shear_modulus * f, material.bulk_modulus * f)
