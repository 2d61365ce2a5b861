"""Unit-cell families of honeycomb lattices with horizontal ribs (DESIGN.md "Lattices").

Every family here is built from the same two rib types: horizontal ribs of length ``h`` and
inclined ribs of length ``l`` at angle ``alpha`` to the horizontal, strut width ``t`` (in-plane)
and depth ``depth`` (along z), all in m and rad. The infinite tiling is a stack of rows of
vertices at ``y = k Y / 2``; consecutive rows are joined by zig-zag *chains* of inclined ribs and
each row carries horizontal ribs. One rectangular period ``X x Y`` holds six ribs (its *motif*):

* a horizontal rib in the even row ``y = 0`` from ``(x_a, 0)`` to ``(x_a + h, 0)``;
* a horizontal rib in the odd row ``y = Y/2`` from ``(-h/2, Y/2)`` to ``(h/2, Y/2)`` (so that the
  default box sides ``x = 0`` and ``x = nx X`` cut it at mid-span);
* chain A: ``(x_a, 0) -> (h/2, Y/2) -> (x_a, Y)``, its odd vertex offset by ``delta_a``;
* chain B: ``(x_b, 0) -> (x_b + delta_b, Y/2) -> (x_b, Y)``, ``x_b = x_a + h``;

with ``x_a = h/2 - delta_a`` and period ``X = 2 h + delta_b - delta_a``, ``Y = 2 l sin(alpha)``.
The families differ only in the chain offsets ``delta = +-l cos(alpha)``:

==================  ===========  ===========  ========================  ================
family              delta_a      delta_b      X                         Poisson's ratio
==================  ===========  ===========  ========================  ================
``ReEntrant``       +l cos a     -l cos a     2 (h - l cos a)           negative
``Hexagonal``       -l cos a     +l cos a     2 (h + l cos a)           positive
``SemiReEntrant``   +l cos a     +l cos a     2 h                       zero
==================  ===========  ===========  ========================  ================

For the re-entrant and hexagonal families the cells are the bow-ties (or hexagons) centred at
``(i X, j Y)`` and ``(i X + X/2, j Y + Y/2)``. ``SemiReEntrant`` is the semi-re-entrant
honeycomb (each cell has one re-entrant and one convex side, Grima et al. 2010): the horizontal
projections of its two chains cancel, so the rib-rotation mechanism changes Y but not X, which is
what a stent needs for radial expansion without axial change.

Strut-width criterion (checked at construction; both limits are exposed):

1. *clearance*: struts of width t are the sets of points within t/2 of their centrelines (with
   round joint fill, see :mod:`lattices.solid`). Two ribs that share no joint touch when their
   centrelines come closer than t, so t < ``min_clearance`` (the smallest centreline distance
   between non-adjacent ribs, closed form over a 5 x 5 patch of the infinite tiling). For the
   re-entrant cell it is the bow-tie waist ``h - 2 l cos(alpha)``.
2. *free length*: at a joint where two struts meet at angle theta they overlap up to
   ``e = (t/2) / tan(theta/2)`` from the joint along each centreline (where their inner edges
   cross). Every rib must keep a positive free length ``L - e_start - e_end > 0``; with
   ``e ∝ t`` this is ``t < L / (e_start/t + e_end/t)``, minimised over the ribs.

``max_strut_width`` is the smaller of the two.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property
from typing import ClassVar

import numpy as np

from . import _graph


class RibKind(StrEnum):
    """Kind of a rib, by its direction in the reference configuration."""

    HORIZONTAL = _graph.HORIZONTAL
    INCLINED_UP = _graph.INCLINED_UP  # '/', rising to the right
    INCLINED_DOWN = _graph.INCLINED_DOWN  # '\', falling to the right


RIB_KINDS: tuple[str, ...] = tuple(k.value for k in RibKind)

# relative tolerance for merging nodes and snapping to box sides (times the cell size)
_REL_TOL = 1e-9
_PATCH = 2  # the clearance patch spans i, j in [-_PATCH, _PATCH]
#: (cell class, h, l, alpha, chain offsets) -> (clearance m and its rib pair, free-length
#: limit on t m): the width limits of the last _WIDTH_LIMITS_SIZE cell geometries (they do
#: not depend on t or the depth, so a sweep over t builds the clearance patch once)
_WIDTH_LIMITS: OrderedDict = OrderedDict()
_WIDTH_LIMITS_SIZE = 256


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _check_length(cls_name: str, name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(
            f"{cls_name}: {name} must be a real number (a length in m), "
            f"got {name}={value!r} of type {type(value).__name__}"
        )
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(
            f"{cls_name}: {name} must be a positive finite length in m (0 < {name} < inf), "
            f"got {name}={value!r}"
        )
    return value


@dataclass(frozen=True, kw_only=True)
class HoneycombCell:
    """Base class of the honeycomb families; do not instantiate (use a subclass).

    Parameters
    ----------
    h : float, m
        Length of the horizontal ribs.
    l : float, m
        Length of the inclined ribs.
    alpha : float, rad
        Angle of the inclined ribs to the horizontal, ``0 < alpha < pi/2``.
    t : float, m
        In-plane strut width.
    depth : float, m
        Out-of-plane depth (extrusion along z).
    """

    h: float
    l: float  # noqa: E741 (the paper's symbol)
    alpha: float
    t: float
    depth: float

    family: ClassVar[str] = "honeycomb"

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_degrees(cls, *, h: float, l: float, alpha_deg: float, t: float, depth: float):  # noqa: E741
        """Construct with the angle in degrees (converted once, here)."""
        if isinstance(alpha_deg, bool) or not isinstance(
            alpha_deg, (int, float, np.integer, np.floating)
        ):
            raise TypeError(f"{cls.__name__}: alpha_deg must be a real number, got {alpha_deg!r}")
        return cls(h=h, l=l, alpha=math.radians(float(alpha_deg)), t=t, depth=depth)

    def __post_init__(self):
        name = type(self).__name__
        if type(self) is HoneycombCell:
            raise TypeError("HoneycombCell is abstract; use ReEntrant, Hexagonal or SemiReEntrant")
        for field in ("h", "l", "t", "depth"):
            object.__setattr__(self, field, _check_length(name, field, getattr(self, field)))
        alpha = self.alpha
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name}: alpha must be a real number (rad), got alpha={alpha!r}")
        alpha = float(alpha)
        if not (math.isfinite(alpha) and 0.0 < alpha < 0.5 * math.pi):
            raise ValueError(
                f"{name}: alpha must lie in the open interval (0, pi/2) rad = (0, 90) deg, "
                f"got alpha={alpha!r} rad ({math.degrees(alpha) if math.isfinite(alpha) else alpha}"
                " deg)"
            )
        object.__setattr__(self, "alpha", alpha)
        self._check_family()
        self._check_strut_width()

    def _check_family(self) -> None:
        """Family-specific shape conditions (raise ValueError)."""

    def _check_strut_width(self) -> None:
        name = type(self).__name__
        clearance, pair = self._clearance
        if not self.t < clearance:
            raise ValueError(
                f"{name}: strut width t={self.t!r} m is too large for the cell: struts of ribs "
                f"that share no joint would touch or overlap (need t < {clearance!r} m, the "
                f"smallest centreline distance between non-adjacent ribs)"
            )
        free = self._free_length_limit
        if not self.t < free:
            raise ValueError(
                f"{name}: strut width t={self.t!r} m is too large for the cell: the joint "
                f"overlaps would swallow a whole rib (need t < {free!r} m so that every rib keeps "
                f"a free length outside its joints)"
            )

    # ---------------------------------------------------------------- family data
    def chain_offsets(self) -> tuple[float, float]:
        """Horizontal offsets ``(delta_a, delta_b)`` of the odd-row vertex of chains A and B, m."""
        raise NotImplementedError

    # ---------------------------------------------------------------- derived geometry
    @property
    def width(self) -> float:
        """Period X along x, m: ``2 h + delta_b - delta_a``."""
        da, db = self.chain_offsets()
        return 2.0 * self.h + db - da

    @property
    def height(self) -> float:
        """Period Y along y, m: ``2 l sin(alpha)``."""
        return 2.0 * self.l * math.sin(self.alpha)

    @property
    def periodic_vectors(self) -> np.ndarray:
        """(2, 2) float, m: rows are the periods ``(X, 0)`` and ``(0, Y)`` of the tiling."""
        return _readonly(np.array([[self.width, 0.0], [0.0, self.height]]))

    @property
    def tolerance(self) -> float:
        """Length below which two points are the same, m (``1e-9`` of the smaller period)."""
        return _REL_TOL * min(self.width, self.height)

    @cached_property
    def motif(self) -> np.ndarray:
        """(6, 2, 2) float, m: the ribs of one period; the tiling is their ``(i X, j Y)`` copies.

        Order: even-row horizontal, odd-row horizontal, chain A lower, chain A upper,
        chain B lower, chain B upper.
        """
        h = self.h
        half_y = 0.5 * self.height
        da, db = self.chain_offsets()
        xa = 0.5 * h - da
        xb = xa + h
        y = self.height
        m = np.array(
            [
                [[xa, 0.0], [xb, 0.0]],
                [[-0.5 * h, half_y], [0.5 * h, half_y]],
                [[xa, 0.0], [xa + da, half_y]],
                [[xa + da, half_y], [xa, y]],
                [[xb, 0.0], [xb + db, half_y]],
                [[xb + db, half_y], [xb, y]],
            ]
        )
        return _readonly(m)

    @cached_property
    def _patch(self):
        """Infinite-tiling patch (unclipped): nodes, ribs, indices of the central period's ribs."""
        rng = range(-_PATCH, _PATCH + 1)
        segs = _graph.translate_motif(np.asarray(self.motif), self.periodic_vectors, rng, rng)
        nodes, ribs, order, _ = _graph.segments_to_graph(segs, self.tolerance)
        n_motif = len(self.motif)
        centre_block = (_PATCH * len(rng) + _PATCH) * n_motif
        central = np.flatnonzero((order >= centre_block) & (order < centre_block + n_motif))
        return nodes, ribs, central

    @cached_property
    def _width_limits(self):
        """((min clearance m, its rib pair), free-length limit m): functions of the motif
        (family, h, l, alpha and the chain offsets), not of t or the depth, kept for recent
        geometries (``_WIDTH_LIMITS``; safe under threads: a lost race recomputes)."""
        key = (type(self), self.h, self.l, self.alpha, *self.chain_offsets())
        limits = _WIDTH_LIMITS.get(key)
        if limits is not None:
            try:
                _WIDTH_LIMITS.move_to_end(key)
            except KeyError:  # dropped by another thread meanwhile
                pass
            return limits
        nodes, ribs, central = self._patch
        clearance = _graph.nonadjacent_clearance(nodes, ribs, central)
        per_t = _graph.joint_lengths(nodes, ribs, 1.0)[central]  # e / t at both ends
        length = np.linalg.norm(nodes[ribs[central, 1]] - nodes[ribs[central, 0]], axis=1)
        limits = (clearance, float(np.min(length / per_t.sum(axis=1))))
        _WIDTH_LIMITS[key] = limits
        while len(_WIDTH_LIMITS) > _WIDTH_LIMITS_SIZE:
            try:
                _WIDTH_LIMITS.popitem(last=False)
            except KeyError:
                break
        return limits

    @property
    def _clearance(self) -> tuple[float, tuple[int, int]]:
        return self._width_limits[0]

    @property
    def min_clearance(self) -> float:
        """Smallest centreline distance between two ribs that share no joint, m."""
        return self._clearance[0]

    @property
    def _free_length_limit(self) -> float:
        return self._width_limits[1]

    @property
    def max_strut_width(self) -> float:
        """Largest admissible strut width, m: ``min(min_clearance, free-length limit)``."""
        return min(self._clearance[0], self._free_length_limit)

    @property
    def relative_density(self) -> float:
        """Solid area fraction of the period (ribs as t-wide rectangles, joint overlaps ignored).

        ``t (2 h + 4 l) / (X Y)``: first-order in t/l.
        """
        return self.t * (2.0 * self.h + 4.0 * self.l) / (self.width * self.height)


@dataclass(frozen=True, kw_only=True)
class ReEntrant(HoneycombCell):
    """Re-entrant (auxetic) honeycomb: bow-ties, ``X = 2 (h - l cos alpha)``, ``Y = 2 l sin alpha``.

    Requires ``h > 2 l cos(alpha)`` (the bow-tie's two re-entrant vertices must stay apart; this
    implies ``X > 0``, i.e. ``h > l cos(alpha)``) besides the strut-width criterion of the module.
    The paper's magnetic cell: ``ReEntrant.from_degrees(h=6e-3, l=4e-3, alpha_deg=60, t=t,
    depth=1e-3)``: X = 8 mm, Y = 4 sqrt(3) mm.

    Parameters
    ----------
    h : float, m
        Horizontal rib length.
    l : float, m
        Inclined rib length.
    alpha : float, rad
        Inclined-rib angle to the horizontal (``from_degrees`` takes degrees).
    t : float, m
        Strut width (in plane).
    depth : float, m
        Out-of-plane depth b.
    """

    family: ClassVar[str] = "re-entrant"

    def chain_offsets(self) -> tuple[float, float]:
        c = self.l * math.cos(self.alpha)
        return c, -c

    def _check_family(self) -> None:
        two_lc = 2.0 * self.l * math.cos(self.alpha)
        if not self.h > two_lc:
            raise ValueError(
                f"ReEntrant: need h > 2 l cos(alpha) = {two_lc!r} m so that the re-entrant "
                f"vertices of a bow-tie stay apart (and X = 2 (h - l cos alpha) > 0), "
                f"got h={self.h!r} m (l={self.l!r} m, alpha={self.alpha!r} rad)"
            )


@dataclass(frozen=True, kw_only=True)
class Hexagonal(HoneycombCell):
    """Conventional (convex) honeycomb, positive Poisson's ratio: ``X = 2 (h + l cos alpha)``.

    The regular hexagonal honeycomb is ``h = l``, ``alpha = 60 deg``.

    Parameters
    ----------
    h : float, m
        Horizontal rib length.
    l : float, m
        Inclined rib length.
    alpha : float, rad
        Inclined-rib angle to the horizontal (``from_degrees`` takes degrees).
    t : float, m
        Strut width (in plane).
    depth : float, m
        Out-of-plane depth b.
    """

    family: ClassVar[str] = "hexagonal"

    def chain_offsets(self) -> tuple[float, float]:
        c = self.l * math.cos(self.alpha)
        return -c, c


@dataclass(frozen=True, kw_only=True)
class SemiReEntrant(HoneycombCell):
    """Semi-re-entrant honeycomb (zero Poisson's ratio): ``X = 2 h``, ``Y = 2 l sin alpha``.

    Both chains of a period zig-zag the same way, so each cell has one re-entrant side and one
    convex side. Requires ``l cos(alpha) < h/2`` so that the default placement's left and right
    box sides cut only horizontal ribs (the even-row ribs then lie wholly inside the box).

    Parameters
    ----------
    h : float, m
        Horizontal rib length.
    l : float, m
        Inclined rib length.
    alpha : float, rad
        Inclined-rib angle to the horizontal (``from_degrees`` takes degrees).
    t : float, m
        Strut width (in plane).
    depth : float, m
        Out-of-plane depth b.
    """

    family: ClassVar[str] = "semi-re-entrant"

    def chain_offsets(self) -> tuple[float, float]:
        c = self.l * math.cos(self.alpha)
        return c, c

    def _check_family(self) -> None:
        lc = self.l * math.cos(self.alpha)
        if not lc < 0.5 * self.h:
            raise ValueError(
                f"SemiReEntrant: need l cos(alpha) < h/2 = {0.5 * self.h!r} m, got "
                f"l cos(alpha) = {lc!r} m (l={self.l!r} m, alpha={self.alpha!r} rad)"
            )


def paper_magnetic_cell(*, t: float, depth: float = 1.0e-3) -> ReEntrant:
    """The paper's magnetic-study cell (Sec. 3.3): l = 4 mm, h = 6 mm, alpha = 60 deg, depth 1 mm.

    The strut width t (m) is not given in the paper and must be chosen.

    Parameters
    ----------
    t : float, m
        Strut width.
    depth : float, m

    Returns
    -------
    ReEntrant
    """
    return ReEntrant.from_degrees(h=6.0e-3, l=4.0e-3, alpha_deg=60.0, t=t, depth=depth)


def paper_mechanical_cell(*, t: float, depth: float = 1.0e-3) -> ReEntrant:
    """The paper's mechanical-study cell (Sec. 3.2): the magnetic cell at half scale.

    l = 2 mm, h = 3 mm, alpha = 60 deg: X = 4 mm, Y = 2 sqrt(3) mm. The depth is not given in the
    paper either; 1 mm is assumed by default.

    Parameters
    ----------
    t : float, m
        Strut width.
    depth : float, m

    Returns
    -------
    ReEntrant
    """
    return ReEntrant.from_degrees(h=3.0e-3, l=2.0e-3, alpha_deg=60.0, t=t, depth=depth)
