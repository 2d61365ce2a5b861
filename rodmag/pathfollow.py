"""Path following: arc-length continuation through limit points, with stability along the path.

``follow_path(network, field, ...)`` traces the equilibrium path (q, lambda) with the
spherical arc-length method of Crisfield (1981): each step solves the bordered system

    K dq = -r - (dr/dlambda) dlambda,   |Dq|^2 / q_ref^2 + Dlambda^2 = ds^2

for the corrections, picking the root of the constraint closest to the previous direction.
Displacement DOFs enter the norm in m and rotations in rad times the median element length;
``q_ref`` is the length of the tangent displacement per unit load at the start, so the two
terms of the constraint are comparable. After every converged step the inertia of the
tangent (the number of negative eigenvalues, from the diagonal of its symmetric LDL^T
factorisation) tells whether the equilibrium is stable; a change of that count marks a
critical point (a bifurcation, or a limit point where lambda turns back), whose load factor
is located by interpolating the eigenvalue of the tangent closest to zero.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ._compile_clock import compile_time_apart
from ._linalg import vector_norm as _norm
from .fields import Field
from .linsolve import factorize, lowest_eigenvalue, tangent_inertia
from .network import Network
from .solver import SolverOptions
from .system import State, System

__all__ = ["follow_path", "PathResult", "CriticalPoint", "tangent_inertia",
           "lowest_eigenvalue"]


@dataclass(frozen=True)
class CriticalPoint:
    """A point where the stability of the path changes.

    Attributes
    ----------
    kind : {"limit", "bifurcation"}
        "limit": the load factor turns back; "bifurcation": it does not.
    load_factor : float
        Interpolated load factor of the critical point.
    field : (3,) float, T, or None
        The uniform applied field there (load_factor * B), or None.
    step : int
        Index of the first step after the critical point.
    """

    kind: str
    load_factor: float
    field: np.ndarray | None
    step: int


@dataclass
class PathResult:
    """Equilibrium path from :func:`follow_path`.

    Attributes
    ----------
    system : System
        The compiled network, field and magnetic model.
    load_factors : (n_points,) float
        lambda along the path, starting at 0.
    arc_lengths : (n_points,) float
        Cumulative arc-length parameter.
    negative_eigenvalues : (n_points,) int
        Inertia of the tangent (0 = stable).
    lowest_eigenvalues : (n_points,) float
        Tangent eigenvalue closest to zero.
    positions : list of (n_nodes, 3) float, m
    rotations : list of (n_nodes, 3, 3) float
    iterations : (n_points - 1,) int
        Corrector iterations per step.
    critical_points : list of CriticalPoint
    converged : bool
        False when a step failed below the smallest arc length, or when ``max_steps`` ran
        out before ``max_load_factor``; the path then holds the last converged point.
    message : str
    wall_time : float, s
        Without ``compile_time``.
    compile_time : float, s
        Time numba spent compiling kernels during the call (their first use on this
        machine), not part of ``wall_time``.
    """

    system: System
    load_factors: np.ndarray
    arc_lengths: np.ndarray
    negative_eigenvalues: np.ndarray
    lowest_eigenvalues: np.ndarray
    positions: list
    rotations: list
    iterations: list
    critical_points: list
    converged: bool
    message: str
    wall_time: float = 0.0
    compile_time: float = 0.0

    def displacement(self, node: int) -> np.ndarray:
        """(n_points, 3) m, displacement history of a node."""
        n = self.system.network._check_node(node)
        return np.array([p[n] - self.system.X0[n] for p in self.positions])

    @property
    def critical_field(self):
        """Field (3,) T at the first critical point, or None."""
        return self.critical_points[0].field if self.critical_points else None

    @property
    def critical_load_factor(self):
        """Load factor of the first critical point, or None."""
        return self.critical_points[0].load_factor if self.critical_points else None


@compile_time_apart
def follow_path(
    network: Network,
    field: Field | None = None,
    *,
    max_load_factor: float = 1.0,
    arc_length: float = 0.05,
    max_steps: int = 200,
    magnetic_model: str = "continuum",
    options: SolverOptions | None = None,
    target_iterations: int = 5,
    min_arc_length: float = 1e-8,
    max_arc_length: float | None = None,
) -> PathResult:
    """Trace the equilibrium path from the unloaded state with the arc-length method.

    Parameters
    ----------
    network, field, magnetic_model : as for :func:`rodmag.solve`.
    max_load_factor : float
        Stop once the load factor exceeds this value (the last point is kept).
    arc_length : float
        Initial arc-length increment ds (dimensionless: the first step moves lambda by
        about ``ds / sqrt(2)``); adapted to ``target_iterations`` corrector iterations.
    max_steps : int
        Maximum number of path steps.
    min_arc_length, max_arc_length : float
        Bounds of the adapted increment (default max: 10 x the initial one).

    Returns
    -------
    PathResult
    """
    t0 = time.perf_counter()
    options = options or SolverOptions()
    for name, v in (("max_load_factor", max_load_factor), ("arc_length", arc_length)):
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be a finite positive number, got {v!r}")
    if not isinstance(max_steps, int) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    ds_max = 10.0 * arc_length if max_arc_length is None else float(max_arc_length)
    system = System(network, field, magnetic_model)
    free = system.free
    w = system.dof_scale.copy()
    w = 1.0 / w  # m for displacements, element length for rotations
    wf = w[free]
    B_uniform = system.field.evaluate(np.zeros((1, 3)))[0][0] if system.field.uniform else None

    state = system.initial_state()
    lam = 0.0
    r, K, _, fscale = system.evaluate(state, lam)
    dr_dlam = system.load_derivative(state, lam)
    lu = factorize(K, system.symmetric_tangent)
    dq_t = -lu.solve(dr_dlam)
    q_ref = float(_norm(dq_t * wf))
    if q_ref == 0.0 or not np.isfinite(q_ref):
        q_ref = system.element_length * max(network.n_elements, 1)

    def norm2(v):
        return float(np.sum((v * wf) ** 2)) / q_ref**2

    lams = [0.0]
    arcs = [0.0]
    negs = [tangent_inertia(K, system.symmetric_tangent)]
    lows = [lowest_eigenvalue(K, system.symmetric_tangent)]
    positions = [state.x.copy()]
    rotations = [state.R.copy()]
    iters = []
    crit: list[CriticalPoint] = []
    prev_dq = None
    prev_dlam = 1.0
    ds = float(arc_length)
    message = f"reached load factor {max_load_factor:g}"
    converged = True
    step = 0
    while step < max_steps and lam < max_load_factor:
        # predictor along the tangent
        dr_dlam = system.load_derivative(state, lam)
        r, K, _, fscale = system.evaluate(state, lam)
        lu = factorize(K, system.symmetric_tangent)
        dq_t = -lu.solve(dr_dlam)
        dlam = ds / np.sqrt(norm2(dq_t) + 1.0)
        if prev_dq is not None:
            direction = float(np.sum(prev_dq * dq_t * wf**2)) / q_ref**2 + prev_dlam
            if direction < 0.0:
                dlam = -dlam
        Dq = dlam * dq_t
        Dlam = dlam
        trial = _apply_free(system, state, Dq, lam, lam + Dlam)
        ok = False
        for it in range(1, options.max_iterations + 1):  # noqa: B007 (it is used after)
            r, K, _, fscale = system.evaluate(trial, lam + Dlam)
            rn = float(_norm(system.reduce(r) * system.dof_scale[free]))
            if not np.isfinite(rn):
                break
            if rn <= options.rtol * fscale + options.atol + system.roundoff_force:
                ok = True
                break
            lu = factorize(K, system.symmetric_tangent)
            dq_r = -lu.solve(system.reduce(r))
            dq_t = -lu.solve(system.load_derivative(trial, lam + Dlam))
            a = norm2(dq_t) + 1.0
            u = Dq + dq_r
            b = 2.0 * (float(np.sum(u * dq_t * wf**2)) / q_ref**2 + Dlam)
            c = norm2(u) + Dlam**2 - ds**2
            disc = b * b - 4.0 * a * c
            if disc < 0.0:
                # no intersection with the sphere: take the closest point (minimise |constraint|)
                roots = [-b / (2.0 * a)]
            else:
                sq = np.sqrt(disc)
                roots = [(-b + sq) / (2.0 * a), (-b - sq) / (2.0 * a)]
            best = None
            for dl in roots:
                Dq_new = Dq + dq_r + dl * dq_t
                cosang = float(np.sum(Dq_new * Dq * wf**2)) / q_ref**2 + (Dlam + dl) * Dlam
                if best is None or cosang > best[0]:
                    best = (cosang, dl, Dq_new)
            _, dl, Dq_new = best
            trial = _apply_free(system, trial, Dq_new - Dq, lam + Dlam, lam + Dlam + dl)
            Dq, Dlam = Dq_new, Dlam + dl
        if not ok:
            ds *= 0.5
            if ds < min_arc_length:
                converged = False
                message = (f"arc-length step failed at load factor {lam:.6g} with ds below "
                           f"{min_arc_length:g}; the path holds the last converged point")
                break
            continue
        step += 1
        state = trial
        lam_prev, lam = lam, lam + Dlam
        prev_dq, prev_dlam = Dq, Dlam
        lams.append(lam)
        arcs.append(arcs[-1] + ds)
        negs.append(tangent_inertia(K, system.symmetric_tangent))
        lows.append(lowest_eigenvalue(K, system.symmetric_tangent))
        positions.append(state.x.copy())
        rotations.append(state.R.copy())
        iters.append(it)
        if negs[-1] != negs[-2]:
            kind = "bifurcation"
            if len(lams) >= 3 and (lams[-1] - lams[-2]) * (lams[-2] - lams[-3]) < 0:
                kind = "limit"
            e0, e1 = lows[-2], lows[-1]
            frac = e0 / (e0 - e1) if e0 != e1 else 0.5
            lc = lam_prev + min(max(frac, 0.0), 1.0) * (lam - lam_prev)
            if kind == "limit":
                lc = max(lams[-3:]) if Dlam < 0 else min(lams[-3:])
            crit.append(CriticalPoint(kind, float(lc),
                                      None if B_uniform is None else lc * B_uniform, step))
        ds = float(np.clip(ds * np.sqrt(target_iterations / max(it, 1)), min_arc_length, ds_max))
    else:
        if lam < max_load_factor:
            converged = False
            message = f"stopped after {max_steps} steps at load factor {lam:.6g}"
    return PathResult(
        system=system, load_factors=np.array(lams), arc_lengths=np.array(arcs),
        negative_eigenvalues=np.array(negs), lowest_eigenvalues=np.array(lows),
        positions=positions, rotations=rotations, iterations=iters, critical_points=crit,
        converged=converged, message=message, wall_time=time.perf_counter() - t0,
    )


def _apply_free(system: System, state: State, dq_free: np.ndarray, lam_old: float,
                lam_new: float) -> State:
    """Apply a free-DOF increment and move the prescribed and tied DOFs with the load factor."""
    return system.apply(state, system.expand(dq_free, lam_new - lam_old))
