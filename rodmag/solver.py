"""Static equilibrium: Newton-Raphson with line search and load stepping.

``solve(network, field, steps)`` raises the load factor lambda from 0 to 1 in ``steps``
equal increments (lambda scales the field, the prescribed values and the nodal loads).
Each increment is solved by Newton's method on the free DOFs with the consistent tangent
(a sparse matrix factorised by SuperLU: symmetric, or non-symmetric under dead nodal
moments, see ``rodmag.system``) and a backtracking line search on the
residual norm. An increment that fails is halved (automatic step cutting) and the step
grows back after successes. The result keeps the last converged state whatever happens.

A solve always ends: besides ``max_step_cuts`` (consecutive cuts), the total number of
increments (``max_increments``), the smallest increment (``min_step``) and the wall time
(``max_wall_time``) are bounded, and the result then says why it stopped
(``converged=False``, ``message``). When the tangent lost definiteness in the failed
increments (a negative pivot appeared) the message names a limit point: a load-controlled
solve cannot pass it, ``rodmag.follow_path`` can.

No silent inversion: an increment that leaves an element with a non-positive stretch
(``1 + axial strain = Gamma_1 / Gamma0_1 <= 0``, the section turned inside out) is failed
and cut like a diverged one. Strains beyond the model's range (``|axial strain| > 0.5`` or
``|shear strain| > 0.5``, ``STRAIN_WARNING``) are reported in ``SolveResult.warnings``.

Options (``SolverOptions``):

=====================  =========  ====================================================
option                 default    meaning
=====================  =========  ====================================================
rtol                   1e-9       converged when |r| <= rtol * force scale + atol
atol                   0.0        absolute residual tolerance (N; moments / element length)
max_iterations         30         Newton iterations per increment
max_step_cuts          10         consecutive halvings of an increment before giving up
max_increments         10000      attempted increments in all (failed ones included);
                                  ``steps`` (per load-factor goal) may not exceed it
min_step               1e-4       smallest increment, relative to the nominal one
                                  ``(goal - start) / steps``; a cut below it ends the solve
max_wall_time          None       s; stop (not converged) once the solve has run this long
                                  (checked between Newton iterations; elapsed time, any
                                  compilation included); None: no limit
line_search            True       backtracking on |r| (Armijo, halving)
max_line_search        8          trial step lengths per iteration
max_increment_angle    1.0        rad; larger rotation increments are scaled down
relax_positions        True       after a Newton update, one exact solve for the
                                  positions at fixed rotations (see ``_relax_positions``);
                                  when the last two residuals, extrapolated quadratically
                                  (r_k^3 / r_{k-1}^2), predict convergence, the plain full
                                  update is tried first and kept if it converges (there
                                  the relaxation moves the positions below the tolerance:
                                  S4 relaxes 4 times instead of 5)
relax_angle            0.0        rad; skip the relaxation when the largest nodal rotation
                                  increment is smaller (0: always relax; skipping it makes
                                  the plain line search stall on slender rods)
relax_skip_drop        0.0        skip the relaxation after an iteration that reduced the
                                  residual by at least this factor (> 1; the quadratic
                                  phase, where it is second-order small); 0: never skip.
                                  1000 saves 2 of 5 relaxations on S4 with the same
                                  iterations, but costs iterations elsewhere (homogenised
                                  cells, shape sensitivities, vessels), hence opt-in
=====================  =========  ====================================================
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ._compile_clock import compile_time_apart
from ._linalg import vector_norm as _norm
from ._memory import BYTES_PER_INCREMENT, check_memory
from .assembly import scatter_vector
from .element import element_strains
from .fields import Field
from .linsolve import factorize, negative_pivots
from .network import Network
from .results import SolveResult, StepRecord
from .system import State, System

__all__ = ["SolverOptions", "solve", "newton", "stretches", "strain_warnings",
           "STRAIN_WARNING"]

#: Axial and shear strain magnitude beyond which a result carries a warning: the linear
#: constitutive law of the rod (E3) is a small-strain law, trusted to about 50 % strain.
STRAIN_WARNING = 0.5

@dataclass(frozen=True)
class SolverOptions:
    """Newton and load-stepping options (see the module docstring for the table)."""

    rtol: float = 1e-9
    atol: float = 0.0
    max_iterations: int = 30
    max_step_cuts: int = 10
    line_search: bool = True
    max_line_search: int = 8
    max_increment_angle: float = 1.0
    relax_positions: bool = True
    relax_angle: float = 0.0
    relax_skip_drop: float = 0.0
    max_increments: int = 10_000
    min_step: float = 1e-4
    max_wall_time: float | None = None

    def __post_init__(self):
        for name in ("rtol", "atol", "max_increment_angle", "relax_angle", "relax_skip_drop",
                     "min_step", "max_wall_time"):
            v = getattr(self, name)
            if v is None and name == "max_wall_time":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"{name} must be a number, got {v!r}")
            positive = name in ("rtol", "max_increment_angle", "max_wall_time")
            if not np.isfinite(v) or (v <= 0 if positive else v < 0):
                kind = "positive" if positive else "non-negative"
                raise ValueError(f"{name} must be a finite {kind} number, got {v!r}")
        if 0.0 < self.relax_skip_drop <= 1.0:
            raise ValueError(f"relax_skip_drop must be 0 (never skip) or a factor > 1, got "
                             f"{self.relax_skip_drop!r}")
        if self.min_step >= 1.0:
            raise ValueError(f"min_step must be less than 1 (relative to the nominal "
                             f"increment), got {self.min_step!r}")
        for name in ("max_iterations", "max_step_cuts", "max_line_search", "max_increments"):
            v = getattr(self, name)
            lo = 1 if name == "max_increments" else 0
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"{name} must be an integer >= {lo}, got {v!r}")
            if not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")


@dataclass
class NewtonOutcome:
    """Result of :func:`newton` on one increment: final state, status, scaled residuals (N)."""

    state: State
    converged: bool
    iterations: int
    residuals: list = field(default_factory=list)
    message: str = ""
    #: negative pivots of the first and the most negative-pivoted factorisation of the
    #: increment (symmetric factorisations only; -1 when not known)
    first_negative_pivots: int = -1
    max_negative_pivots: int = -1
    #: True when the increment stopped because the wall-time limit was reached
    timed_out: bool = False


def _relax_positions(system: System, state: State, lam: float) -> State:
    """One Newton step on the free positions with the rotations held fixed.

    With the rotations fixed the elastic energy is quadratic in the positions (Eq. E2 is
    linear in x), so for a uniform field this step minimises the energy over the positions
    exactly. Taken after each full Newton update it removes the spurious stretch that the
    linearised position update produces when the rotations change a lot (slender rods),
    and it is second-order small near the solution, so quadratic convergence is kept.
    In a uniform field the position terms come from the cheap positions-only kernel
    (``System.position_terms``); otherwise from the full element kernel (the field
    gradients add position stiffness).
    """
    if system.position_pattern is None:
        return state
    pat, pos_map = system.position_pattern
    if system.field.uniform:
        r, K = system.position_terms(state, lam)
    else:
        fe, ke, _ = system._element_terms(state, lam)
        r = system._minus_loads(scatter_vector(system._fe_dofs, fe, system.n_dofs), lam)
        K = pat.assemble(ke, system._ke_dofs)
    if len(system.foundations):  # radial foundations act on the positions too
        _, r_f, blocks = system.foundations.evaluate(state.x)
        r += r_f
        system.foundations.add_blocks(K, blocks, pat, pos_map, key="position")
    moved, index, at = system.position_dofs
    r_pos = np.bincount(index, weights=r[moved], minlength=K.shape[0])
    try:
        # its values go into the element tangents' buffer, which holds the position
        # Hessians now assembled into K (``System._tangent_workspace``); the factor is
        # dropped here, before the next evaluation writes there again
        dx = -factorize(K, workspace=system._tangent_workspace()).solve(r_pos)
    except RuntimeError:
        return state
    if not np.all(np.isfinite(dx)):
        return state
    # the rotations are held: x + dx (tied positions move with their masters), R as it was
    # (what System.apply gives for this increment, bit for bit: exp(0) R = R)
    x = state.x.copy()
    x.reshape(-1)[at] += dx[index]
    return State(x, state.R.copy())


def _predicted_converged(residuals: list, tolerance: float) -> bool:
    """True when quadratic convergence, extrapolated from the last two residuals r_{k-1} >
    r_k (N), gives r_{k+1} ~ r_k^3 / r_{k-1}^2 <= ``tolerance`` (N): the Newton update then
    first tries the plain update before the position relaxation (``newton``)."""
    if len(residuals) < 2:
        return False
    r_prev, r = residuals[-2], residuals[-1]
    return bool(0.0 < r < r_prev and r * (r / r_prev) ** 2 <= tolerance)


def stretches(system: System, state: State) -> np.ndarray:
    """(n_el,) float: 1 + axial strain = Gamma_1 / Gamma0_1, the current-to-reference length
    ratio along d1 (Eq. E2 of ``rodmag.element``); <= 0 means the element is inverted."""
    el = system.elements
    strains = element_strains(el, state.x, state.R)
    return strains[:, 0] * el.reference_length / el.reference_relative_translation[:, 0]


_REJECTED = "equilibrium rejected"


def _inversion(system: System, state: State, positive: bool = False) -> str:
    """A message naming the first inverted element (stretch <= 0), or ''.

    ``positive``: the caller knows every stretch is positive (``System._evaluate``)."""
    if positive:
        return ""
    lam1 = stretches(system, state)
    bad = np.flatnonzero(~(lam1 > 0.0))
    if bad.size == 0:
        return ""
    e = int(bad[np.argmin(lam1[bad])]) if np.all(np.isfinite(lam1[bad])) else int(bad[0])
    return (f"{_REJECTED}: {bad.size} element(s) inverted, e.g. element {e} "
            f"(nodes {system.elements.connectivity[e].tolist()}) with stretch "
            f"{lam1[e]:.3g} <= 0")


def strain_warnings(system: System, state: State, strains=None) -> tuple[str, ...]:
    """Warnings (tuple of str) for strains beyond the model's range (``STRAIN_WARNING``);
    ``strains`` (n_el, 6): the state's element strains if at hand, else computed."""
    el = system.elements
    if strains is None:
        strains = element_strains(el, state.x, state.R)
    L0 = el.reference_length[:, None]
    d = strains[:, :3] - el.reference_relative_translation / L0
    axial = np.abs(strains[:, 0] * el.reference_length
                   / el.reference_relative_translation[:, 0] - 1.0)
    shear = np.sqrt(d[:, 1] ** 2 + d[:, 2] ** 2)
    out = []
    for name, values in (("axial", axial), ("shear", shear)):
        if values.size and values.max() > STRAIN_WARNING:
            e = int(np.argmax(values))
            out.append(
                f"{name} strain {values[e]:.3g} at element {e} (nodes "
                f"{el.connectivity[e].tolist()}) is beyond the rod model's range "
                f"(|{name} strain| <= {STRAIN_WARNING:g}); "
                f"{int(np.count_nonzero(values > STRAIN_WARNING))} element(s) exceed it")
    return tuple(out)


def newton(system: System, state: State, lam: float, options: SolverOptions,
           deadline: float | None = None) -> NewtonOutcome:
    """Solve r(q, lam) = 0 on the free DOFs from ``state`` (prescribed DOFs already set).

    ``deadline`` (a ``time.perf_counter()`` value, s) stops the iterations once passed.
    """
    scale_vec = system.dof_scale[system.free]
    residuals = []
    pivots = []

    def outcome(st, ok, it, msg, timed_out=False):
        return NewtonOutcome(st, ok, it, residuals, msg,
                             pivots[0] if pivots else -1, max(pivots) if pivots else -1,
                             timed_out)

    def tolerance(force_scale):
        """The convergence tolerance on |r| (N) at a state of this force scale (N)."""
        return options.rtol * force_scale + options.atol + system.roundoff_force

    def trial_terms(trial):
        """(|r|, r on the free DOFs, force scale, stretches positive) at a trial state; its
        tangent stays at hand (``System.last_tangent``)."""
        r_t, _, _, fs_t, pos_t = system._evaluate(trial, lam, tangent=False)
        r_t = system.reduce(r_t)
        return float(_norm(r_t * scale_vec)), r_t, fs_t, pos_t

    r, K, _, fscale, positive = system._evaluate(state, lam)
    r = system.reduce(r)  # the residual on the free DOFs from here on
    rn = float(_norm(r * scale_vec))
    residuals.append(rn)
    for it in range(options.max_iterations + 1):
        if not np.isfinite(rn):
            return outcome(state, False, it, "residual is not finite")
        if rn <= tolerance(fscale):
            inverted = _inversion(system, state, positive)
            if inverted:
                return outcome(state, False, it, inverted)
            return outcome(state, True, it, "converged")
        if it == options.max_iterations:
            break
        if deadline is not None and time.perf_counter() > deadline:
            return outcome(state, False, it, "wall-time limit reached", timed_out=True)
        try:
            # the factor's values go into the element tangents' buffer: K is assembled, and
            # the factor is dropped below, before the next evaluation writes there again
            lu = factorize(K, system.symmetric_tangent, workspace=system._tangent_workspace())
            dq_free = -lu.solve(r)
        except RuntimeError as exc:  # singular factor
            return outcome(state, False, it, f"tangent is singular ({exc})")
        if system.symmetric_tangent:
            p = negative_pivots(lu)
            if p >= 0:
                pivots.append(p)
        lu = K = None  # free the factor and the tangent before the relaxation factorises
        if not np.all(np.isfinite(dq_free)):
            return outcome(state, False, it, "Newton increment is not finite")
        dq = system.expand(dq_free)
        # keep rotation increments in the region where the update is well behaved
        rot = dq.reshape(-1, 6)[:, 3:]
        max_angle = float(np.sqrt(np.einsum("ij,ij->i", rot, rot).max())) if rot.size else 0.0
        alpha = min(1.0, options.max_increment_angle / max_angle) if max_angle > 0 else 1.0
        best = None
        quadratic = (options.relax_skip_drop > 0.0 and len(residuals) >= 2
                     and residuals[-2] >= options.relax_skip_drop * residuals[-1])
        if options.relax_positions and alpha * max_angle > options.relax_angle and not quadratic:
            trial = system.apply(state, dq, alpha)
            if alpha == 1.0 and _predicted_converged(residuals, tolerance(fscale)):
                # the last iteration of a quadratic phase: the plain update, if it converges,
                # is kept (the relaxation would move the positions below the tolerance)
                rn_t, r_t, fs_t, pos_t = trial_terms(trial)
                if rn_t <= tolerance(fs_t):
                    best = (rn_t, trial, r_t, system.last_tangent(), fs_t, pos_t)
            if best is None:
                trial = _relax_positions(system, trial, lam)
                rn_t, r_t, fs_t, pos_t = trial_terms(trial)
                if np.isfinite(rn_t):  # the relaxed state is taken as it is
                    best = (rn_t, trial, r_t, system.last_tangent(), fs_t, pos_t)
        n_trials = options.max_line_search + 1 if options.line_search else 1
        for _ls in range(n_trials if best is None else 0):
            trial = system.apply(state, dq, alpha)
            rn_t, r_t, fs_t, pos_t = trial_terms(trial)
            if np.isfinite(rn_t) and (best is None or rn_t < best[0]):
                best = (rn_t, trial, r_t, None, fs_t, pos_t)
                if rn_t <= (1.0 - 1e-4 * alpha) * rn:
                    best = (rn_t, trial, r_t, system.last_tangent(), fs_t, pos_t)
                    break
            alpha *= 0.5
        if best is None:
            return outcome(state, False, it + 1, "line search found no finite state")
        if best[3] is None:  # the best trial was not the last one evaluated
            r_b, K_b, _, fs_b, pos_b = system._evaluate(best[1], lam)
            best = (best[0], best[1], system.reduce(r_b), K_b, fs_b, pos_b)
        rn, state, r, K, fscale, positive = best
        residuals.append(rn)
    return outcome(state, False, options.max_iterations,
                   f"no convergence in {options.max_iterations} iterations "
                   f"(|r| = {rn:.3e}, tolerance {tolerance(fscale):.3e})")


@compile_time_apart
def solve(
    network: Network,
    field: Field | None = None,
    steps: int = 1,
    magnetic_model: str = "continuum",
    options: SolverOptions | None = None,
    *,
    load_factor: float = 1.0,
    history: bool = False,
    load_factors=None,
    foundations=(),
) -> SolveResult:
    """Static equilibrium of a rod network under a field, prescribed values and loads.

    Parameters
    ----------
    network : Network
    field : Field or None
        Applied field B(x), T, scaled by the load factor.
    steps : int >= 1
        Number of equal load increments from 0 to ``load_factor`` (or between consecutive
        ``load_factors``); increments that fail are cut automatically.
    magnetic_model : {"continuum", "rotation"}
        ``"continuum"`` (default): rod form of -F M . B (axial magnetization couples to
        stretch and shear); ``"rotation"``: the section carries M rigidly (body couple m x B).
    options : SolverOptions
    load_factor : float
        Final load factor (default 1).
    history : bool
        Keep the state of every converged increment in ``result.history`` (a list of
        ``(load_factor, positions (n_nodes, 3), rotations (n_nodes, 3, 3))``).
    load_factors : sequence of float, optional
        Increasing load factors the path must pass through (e.g. the fields of a sweep);
        the last one replaces ``load_factor``. ``result.milestones`` then holds the
        ``(load_factor, positions, rotations)`` reached at each of them.
    foundations : sequence of rodmag.RadialFoundation, optional
        Radial elastic foundations with a smooth contact gap (a vessel wall, a crimper;
        ``rodmag.foundation``), not scaled by the load factor.

    Returns
    -------
    SolveResult
        ``converged``, ``load_factor`` (last converged), per-step records, the state.
    """
    t0 = time.perf_counter()
    options = options or SolverOptions()
    if not isinstance(options, SolverOptions):
        raise TypeError(f"options must be a SolverOptions, got {options!r}")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    steps = int(steps)
    if load_factors is None:
        goals = np.array([float(load_factor)])
    else:
        goals = np.asarray(load_factors, dtype=float).ravel()
        if goals.size == 0 or np.any(np.diff(goals) <= 0) or goals[0] < 0:
            raise ValueError(f"load_factors must be increasing and >= 0, got {goals.tolist()}")
    if not np.all(np.isfinite(goals)):
        raise ValueError(f"load factors must be finite, got {goals.tolist()}")
    lam_end = float(goals[-1])
    n_nominal = steps * goals.size
    per_increment = BYTES_PER_INCREMENT + (96 * network.n_nodes if history else 0)
    if n_nominal > options.max_increments:
        raise ValueError(
            f"steps={steps} makes {n_nominal} increments, more than "
            f"SolverOptions.max_increments={options.max_increments} (their records alone need "
            f"about {n_nominal * per_increment / 1e9:.3g} GB); use fewer steps or raise "
            "max_increments")
    check_memory(n_nominal * per_increment, f"steps={steps} (the increment records)")
    deadline = None if options.max_wall_time is None else t0 + float(options.max_wall_time)
    system = System(network, field, magnetic_model, foundations)
    state = system.initial_state()
    lam = 0.0
    records: list[StepRecord] = []
    message = "converged"
    converged = True
    kept = [(0.0, state.x.copy(), state.R.copy())] if history else []
    milestones = []
    limit_hint = False  # a failed increment from the current state lost definiteness

    def stopped(reason):
        hint = (f"; limit point near lambda = {lam:.6g}: use rodmag.follow_path to pass it"
                if limit_hint else "")
        return (f"stopped at load factor {lam:.6g} of {lam_end:.6g}: {reason}{hint}; the "
                "result holds the last converged state")

    for goal in goals:
        nominal = (goal - lam) / steps
        floor = options.min_step * abs(nominal)
        dlam = nominal
        cuts = 0  # consecutive halvings of the current increment
        while abs(goal - lam) > 1e-14 * max(1.0, abs(goal)):
            if len(records) >= options.max_increments:
                converged = False
                message = stopped(f"{len(records)} increments attempted "
                                  f"(SolverOptions.max_increments)")
                break
            if deadline is not None and time.perf_counter() > deadline:
                converged = False
                message = stopped(f"wall-time limit of {options.max_wall_time:g} s reached "
                                  "(SolverOptions.max_wall_time)")
                break
            target = lam + dlam
            if (dlam > 0 and target > goal) or (dlam < 0 and target < goal):
                target = goal
            trial = system.set_prescribed(state, lam, target)
            out = newton(system, trial, target, options, deadline)
            records.append(StepRecord(target, out.iterations, out.residuals, out.converged,
                                      out.message))
            if out.converged:
                state, lam, cuts = out.state, target, 0
                limit_hint = False
                if history:
                    kept.append((lam, state.x.copy(), state.R.copy()))
                if abs(dlam) < abs(nominal):  # grow back after a cut
                    dlam = float(np.sign(nominal)) * min(abs(nominal), 2.0 * abs(dlam))
                continue
            if (lam > 0.0 and out.first_negative_pivots >= 0
                    and out.max_negative_pivots > out.first_negative_pivots
                    and not out.message.startswith(_REJECTED)):
                limit_hint = True
            if out.timed_out:
                converged = False
                message = stopped(f"wall-time limit of {options.max_wall_time:g} s reached "
                                  f"in the increment to {target:.6g} "
                                  "(SolverOptions.max_wall_time)")
                break
            cuts += 1
            if cuts > options.max_step_cuts:
                converged = False
                message = stopped(f"the increment to {target:.6g} failed after "
                                  f"{options.max_step_cuts} step cuts ({out.message})")
                break
            dlam = 0.5 * (target - lam)
            if abs(dlam) < floor:
                converged = False
                message = stopped(f"the increment to {target:.6g} failed ({out.message}) and "
                                  f"a cut would go below SolverOptions.min_step = "
                                  f"{options.min_step:g} of the nominal increment")
                break
        if not converged:
            break
        milestones.append((float(goal), state.x.copy(), state.R.copy()))
    # the last converged state was the last one evaluated, unless a failed increment
    # followed: its strains are then at hand (the planar kernel's equal element_strains'
    # to rounding)
    warnings = strain_warnings(system, state,
                               system._strains if system._strains_of is state else None)
    return SolveResult(
        system=system, state=state, load_factor=lam, converged=converged, message=message,
        steps=records, wall_time=time.perf_counter() - t0, history=kept, milestones=milestones,
        warnings=warnings,
    )
