"""Inverse design of lattice cells (seed Eq. 13) and of magnetic cylinders.

1. **Stiffness target.** Find the re-entrant cell parameters p = (h/l, alpha, t/l) whose
   homogenised plane stiffness C^H (``lattices.homogenization``) best matches a target by the
   weighted least squares of the seed's Eq. 13,
   ``J = 1/2 sum w_ijkl (C^H_ijkl - C*_ijkl)^2``, with bounds and the geometry checks as
   constraints (an invalid cell is infeasible), by ``scipy.optimize.least_squares`` (trust
   region reflective) with finite-difference gradients. C^H of a cell scales linearly with the
   base material's Young's modulus at fixed shape (the rod energy is linear in E with the
   Poisson's ratio held), so the shape is found on the normalised stiffness C^H / E and the
   base modulus that reproduces the paper's scale is ``E = C1111* / (C1111^H / E)``.
   The paper's target (C1111* = C2222* = 0.1 GPa, C1122* = -0.05 GPa) asks for
   nu_xy = nu_yx = -0.5, so nu_xy nu_yx = 0.25; a slender re-entrant cell in bending has
   nu_xy nu_yx = 1 (Gibson-Ashby), so the target pushes the optimiser toward stocky struts
   where stretching matters: the result says how close it gets.
2. **Cylinder target** (the paper's future work): the largest mean radial expansion of a
   wrapped magnetic lattice under an axial field with zero axial change, searched over the
   cell shape and the angle of the magnetization of the inclined ribs, with the axial strain
   as a penalty; by ``scipy.optimize.minimize`` (Nelder-Mead over a bounded box).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

import lattices as lt
import rodmag as rm
from lattices.homogenization import homogenize
from validation.paper import PAPER_STIFFNESS_TARGET, paper_material

__all__ = ["StiffnessDesign", "design_for_stiffness", "PAPER_TARGET", "CylinderDesign",
           "design_cylinder", "cylinder_response"]

#: The paper's target stiffness (Sec. 3.1), Pa: C1111*, C2222*, C1122*.
PAPER_TARGET = PAPER_STIFFNESS_TARGET


@dataclass(frozen=True)
class StiffnessDesign:
    """Outcome of :func:`design_for_stiffness`.

    h_over_l, alpha (rad), t_over_l : the best shape found.
    C_normalized : (3,) C1111, C2222, C1122 of that shape per unit base Young's modulus.
    young_modulus : Pa, the base modulus that puts C1111 at its target.
    C : (3,) Pa, the stiffness with that modulus; target : (3,) Pa.
    relative_error : (3,) (C - target) / |target|; cost : the final weighted objective.
    """

    h_over_l: float
    alpha: float
    t_over_l: float
    C_normalized: np.ndarray
    young_modulus: float
    C: np.ndarray
    target: np.ndarray
    relative_error: np.ndarray
    cost: float
    evaluations: int
    success: bool
    message: str
    wall_time: float
    history: list = field(default_factory=list, repr=False)

    def cell(self, l: float = 4e-3, depth: float = 1e-3):  # noqa: E741
        """The designed cell at a chosen size (C^H does not depend on the size), m."""
        return lt.ReEntrant(h=self.h_over_l * l, l=l, alpha=self.alpha,
                            t=self.t_over_l * l, depth=depth)


def _shape(z, l=1e-3):  # noqa: E741
    """Design variables -> (h/l, alpha, t/l); always a valid re-entrant cell.

    z = (g, alpha, f) with h/l = 2 cos(alpha) + g (the bow-tie ribs cannot cross) and
    t = f * t_max (the widest strut the cell admits), so the geometry checks hold by
    construction and the bounds on z are the only constraints.
    """
    g, alpha, f = z
    h_over_l = 2.0 * math.cos(alpha) + g
    probe = lt.ReEntrant(h=h_over_l * l, l=l, alpha=alpha, t=1e-6 * l, depth=l)
    return h_over_l, alpha, f * probe.max_strut_width / l


def _cell(p, l=1e-3, depth=1e-3):  # noqa: E741
    h_over_l, alpha, t_over_l = p
    return lt.ReEntrant(h=h_over_l * l, l=l, alpha=alpha, t=t_over_l * l, depth=depth)


def design_for_stiffness(target=PAPER_TARGET, *, weights=(1.0, 1.0, 1.0),
                         x0=(0.5, math.radians(60), 0.3),
                         bounds=((0.05, 3.0), (math.radians(20), math.radians(85)),
                                 (0.02, 0.95)),
                         poisson_ratio: float = 0.49967, elements_per_strut: int = 4,
                         max_evaluations: int = 200) -> StiffnessDesign:
    """Least-squares fit of the re-entrant cell's homogenised stiffness to a target (Eq. 13).

    Design variables (see :func:`_shape`): x0 and bounds are for (g, alpha, f), with
    h/l = 2 cos(alpha) + g and t = f * t_max. The objective compares the *shape*
    (C^H / C1111^H against C* / C1111*, so the base modulus drops out) and the modulus is set
    afterwards. ``poisson_ratio`` is the base material's (0.49967 for K/mu = 1000).
    """
    t0 = time.perf_counter()
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or target[0] <= 0 or not np.all(np.isfinite(target)):
        raise ValueError(f"target must be (C1111, C2222, C1122) with C1111 > 0, got {target!r}")
    w = np.sqrt(np.asarray(weights, dtype=float))
    mat = rm.Material.from_young_poisson(1.0, poisson_ratio)  # unit modulus
    goal = target / target[0]
    history = []

    def normalized(z):
        hom = homogenize(_cell(_shape(z)), mat, elements_per_strut=elements_per_strut)
        return np.array([hom.C1111, hom.C2222, hom.C1122])

    def residual(z):
        C = normalized(z)
        r = w * (C / C[0] - goal)
        history.append((np.array(_shape(z)), C, float(0.5 * r @ r)))
        return r

    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    sol = scipy.optimize.least_squares(residual, np.clip(x0, lo, hi), bounds=(lo, hi),
                                       diff_step=1e-3, max_nfev=max_evaluations, x_scale="jac")
    p = _shape(sol.x)
    Cn = normalized(sol.x)
    E = target[0] / Cn[0]
    C = E * Cn
    return StiffnessDesign(float(p[0]), float(p[1]), float(p[2]), Cn, float(E), C, target,
                           (C - target) / np.abs(target), float(sol.cost), int(sol.nfev),
                           bool(sol.success), str(sol.message), time.perf_counter() - t0,
                           history)


# ---------------------------------------------------------------------------- cylinder
@dataclass(frozen=True)
class CylinderDesign:
    """Best magnetic cylinder found by :func:`design_cylinder` (SI units)."""

    h_over_l: float
    alpha: float
    t_over_l: float
    magnetization_angle: float
    relative_radius_change: float
    axial_strain: float
    radius: float
    evaluations: int
    wall_time: float
    result: object = field(repr=False, default=None)
    history: list = field(default_factory=list, repr=False)


def cylinder_response(h_over_l, alpha, t_over_l, magnetization_angle, *, l: float = 4e-3,  # noqa: E741
                      magnitude: float = 2e6, field: float = 0.04, cells=(6, 6),
                      elements_per_strut: int = 4, model: str = "continuum"):
    """Mean relative radius change and axial strain of a wrapped magnetic lattice.

    The inclined ribs carry |M| = ``magnitude`` at ``magnetization_angle`` from the hoop
    direction, mirrored between '/' and '\\' ribs (the paper's pattern is 60 deg at 2e6 A/m);
    B = ``field`` T along the axis; the bottom ring is clamped.
    """
    cell = lt.ReEntrant(h=h_over_l * l, l=l, alpha=alpha, t=t_over_l * l, depth=1e-3)
    c, s = math.cos(magnetization_angle), math.sin(magnetization_angle)
    pattern = lt.KindPattern(inclined_up=(magnitude * c, magnitude * s, 0.0),
                             inclined_down=(-magnitude * c, magnitude * s, 0.0))
    geom = lt.cylinder(cell, *cells)
    prob = lt.cylinder_problem(geom, paper_material(), elements_per_strut=elements_per_strut,
                               magnetization=pattern, field=(0.0, 0.0, field))
    res = prob.solve(steps=2, magnetic_model=model)
    m = prob.measure(res.positions)
    return m.mean_radius_change / geom.radius, m.axial_strain, geom.radius, res


def design_cylinder(*, x0=(1.5, math.radians(60), 0.25, math.radians(60)), penalty: float = 10.0,
                    axial_tolerance: float = 0.005, max_evaluations: int = 60,
                    elements_per_strut: int = 4, cells=(6, 6)) -> CylinderDesign:
    """Maximise radial expansion with zero axial change under an axial field (future work).

    Objective: -dR/R + penalty * max(|axial strain| - tolerance, 0), over (h/l, alpha, t/l,
    magnetization angle) in a bounded box (Nelder-Mead on a clipped parametrisation).
    """
    t0 = time.perf_counter()
    lo = np.array([1.1, math.radians(30), 0.1, math.radians(0)])
    hi = np.array([3.0, math.radians(80), 0.4, math.radians(90)])
    history = []

    def objective(z):
        p = np.clip(z, lo, hi)
        try:
            rr, ax, R, _ = cylinder_response(*p, elements_per_strut=elements_per_strut,
                                             cells=cells)
        except (ValueError, RuntimeError):
            return 1.0
        f = -rr + penalty * max(abs(ax) - axial_tolerance, 0.0) + np.sum((z - p) ** 2)
        history.append((p.copy(), rr, ax, f))
        return f

    scipy.optimize.minimize(objective, np.asarray(x0, dtype=float), method="Nelder-Mead",
                                  options=dict(maxfev=max_evaluations, xatol=1e-3, fatol=1e-5))
    feasible = [h for h in history if abs(h[2]) <= axial_tolerance]
    best = max(feasible, key=lambda h: h[1]) if feasible else min(history, key=lambda h: h[3])
    p = best[0]
    rr, ax, R, res = cylinder_response(*p, elements_per_strut=elements_per_strut, cells=cells)
    return CylinderDesign(float(p[0]), float(p[1]), float(p[2]), float(p[3]), float(rr),
                          float(ax), float(R), len(history), time.perf_counter() - t0, res,
                          history)
