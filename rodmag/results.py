"""Solver results: the converged state and what is derived from it.

A ``SolveResult`` carries the status (``converged``, ``load_factor`` reached, ``message``,
per-step ``StepRecord`` history) and the state, with accessors for node positions,
rotations and displacements, per-element strains, internal forces and moments, energies,
and reactions. Shapes are entity-first: positions (n_nodes, 3) m, rotations
(n_nodes, 3, 3), strains (n_elements, 6), forces (n_elements, 3) N, moments
(n_elements, 3) N m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .drawing import draw_network, uniform_field_vector
from .element import element_strains, midpoint_triads, stress_resultants
from .export import state_mesh as _state_mesh
from .export import write_history as _write_history
from .export import write_vtu as _write_vtu
from .linsolve import tangent_inertia
from .network import Network
from .so3 import log_so3_many
from .system import State, System

__all__ = ["SolveResult", "StepRecord"]


@dataclass(frozen=True)
class StepRecord:
    """One load increment: target load factor, Newton iterations, residual history.

    ``residuals`` is the list of scaled residual norms (N; moments divided by the median
    element length), one per Newton iteration, the initial one first.
    """

    load_factor: float
    iterations: int
    residuals: list
    converged: bool
    message: str = ""


@dataclass
class SolveResult:
    """Outcome of :func:`rodmag.solve`.

    Attributes
    ----------
    system : System
        The compiled network, field and magnetic model that were solved.
    state : State
        The last converged state (positions (n_nodes, 3) m, rotations (n_nodes, 3, 3)).
    converged : bool
        True when the final load factor was reached.
    load_factor : float
        Last converged load factor (the state below is that equilibrium).
    message : str
    steps : list of StepRecord
        Every attempted increment, failed ones included.
    wall_time : float, s
        The solve's wall-clock time, without ``compile_time``.
    compile_time : float, s
        Time numba spent compiling kernels during the solve (a kernel's first use on this
        machine, e.g. the parallel or supernodal paths of a first large problem after a
        small warm-up); 0 once they are cached. Not part of ``wall_time``.
    history : list of (load_factor, positions, rotations)
        Converged increments, when solved with ``history=True``.
    milestones : list of (load_factor, positions, rotations)
        The states reached at each requested load factor (``load_factors=``, or the final one).
    warnings : tuple of str
        Cautions about the returned state that do not stop the solve: strains beyond the
        model's range (``rodmag.solver.STRAIN_WARNING``).
    """

    system: System
    state: State
    load_factor: float
    converged: bool
    message: str
    steps: list = field(default_factory=list)
    wall_time: float = 0.0
    history: list = field(default_factory=list)
    milestones: list = field(default_factory=list)
    warnings: tuple = ()
    compile_time: float = 0.0

    # ---------------------------------------------------------------- status
    @property
    def iterations(self) -> list[int]:
        """Newton iterations of each converged increment."""
        return [s.iterations for s in self.steps if s.converged]

    @property
    def total_iterations(self) -> int:
        """Newton iterations of all increments, failed ones included."""
        return int(sum(s.iterations for s in self.steps))

    @property
    def network(self) -> Network:
        """The solved network."""
        return self.system.network

    # ---------------------------------------------------------------- nodes
    def _node(self, node) -> int:
        return self.network._check_node(node)

    @property
    def positions(self) -> np.ndarray:
        """(n_nodes, 3) float, m: deformed node positions."""
        return self.state.x.copy()

    @property
    def rotations(self) -> np.ndarray:
        """(n_nodes, 3, 3) float: node rotations R (current triad = R D)."""
        return self.state.R.copy()

    @property
    def displacements(self) -> np.ndarray:
        """(n_nodes, 3) float, m."""
        return self.state.x - self.system.X0

    def position(self, node: int) -> np.ndarray:
        """(3,) m, deformed position of a node."""
        return self.state.x[self._node(node)].copy()

    def displacement(self, node: int) -> np.ndarray:
        """(3,) m, displacement of a node."""
        n = self._node(node)
        return self.state.x[n] - self.system.X0[n]

    def rotation(self, node: int) -> np.ndarray:
        """(3, 3) rotation of a node."""
        return self.state.R[self._node(node)].copy()

    def rotation_vector(self, node: int) -> np.ndarray:
        """(3,) rad, log of the node rotation."""
        return log_so3_many(self.state.R[self._node(node)])[0]

    # ---------------------------------------------------------------- elements
    def element_strains(self) -> np.ndarray:
        """(n_elements, 6): [Gamma_1, Gamma_2, Gamma_3, kappa_1, kappa_2, kappa_3].

        Gamma (material components, dimensionless; Gamma = (1, 0, 0) unstretched) and
        kappa (1/m), Eqs. E1-E2 of ``rodmag.element``. The element kernel's, when this
        result's state is the last one its System evaluated (a converged solve's, read
        without another pass over the elements), otherwise ``rodmag.element.element_strains``'
        of the state: the two agree to rounding (the planar kernel's, the 3D kernel's and the
        numpy ones are the same sums, up to terms that are zero in a planar state). A result's
        state is its record: change a copy, not ``state.x`` or ``state.R`` in place.
        """
        S = self.system
        if getattr(S, "_strains_of", None) is self.state:
            return S._strains.copy()
        return element_strains(S.elements, self.state.x, self.state.R)

    def midpoint_triads(self) -> np.ndarray:
        """(n_elements, 3, 3) float: current midpoint triads La exp(psi / 2) (columns d1-d3)."""
        return midpoint_triads(self.system.elements, self.state.R)

    def internal_forces(self) -> dict:
        """Stress resultants per element (elastic part).

        Returns a dict of (n_elements, 3) arrays: ``force_material`` n = C_N (Gamma - Gamma0)
        (N, components on d1, d2, d3: axial, shear, shear), ``moment_material``
        m = C_M (kappa - kappa0) (N m: torsion, bending, bending), and ``force``, ``moment``
        the same in global components (rotated by the midpoint triad).
        """
        _, n, m = stress_resultants(self.system.elements, self.element_strains())
        T = self.midpoint_triads()
        return dict(force_material=n, moment_material=m,
                    force=np.einsum("eij,ej->ei", T, n), moment=np.einsum("eij,ej->ei", T, m))

    def energies(self) -> dict:
        """Energies (J): ``elastic``, ``magnetic``, ``external_work`` (``foundation`` with
        radial foundations) and ``total`` potential."""
        _, _, e, _ = self.system.evaluate(self.state, self.load_factor, tangent=False)
        e["total"] = e["elastic"] + e["magnetic"] + e.get("foundation", 0.0) - e["external_work"]
        return e

    def residual(self) -> np.ndarray:
        """(n_nodes, 6) float out-of-balance forces (N, N m); at constrained DOFs these are
        the reactions."""
        r, _, _, _ = self.system.evaluate(self.state, self.load_factor, tangent=False)
        return r.reshape(-1, 6)

    def reactions(self) -> np.ndarray:
        """(n_nodes, 6) support reactions (N, N m) exerted by the supports on the nodes.

        Support forces balance the nodes: at a constrained DOF the support supplies exactly
        the out-of-balance force ``dPi/dq`` of the rest. Zero at free DOFs.
        """
        r = self.residual()
        r[~self.system.constrained.reshape(-1, 6)] = 0.0
        return r

    def negative_eigenvalues(self) -> int:
        """Number of negative eigenvalues of the tangent at this state (0: stable)."""
        _, K, _, _ = self.system.evaluate(self.state, self.load_factor)
        return tangent_inertia(K, self.system.symmetric_tangent)

    def write_vtu(self, path, *, rib_kinds=None, points: str = "reference"):
        """Write this state to a VTU file for ParaView (fields: :mod:`rodmag.export`).

        Points are the reference positions with a ``displacement`` field (Warp By Vector,
        scale 1); ``rib_kinds`` (n_rods,) labels the rods. Returns the path.
        """
        return _write_vtu(self, path, rib_kinds=rib_kinds, points=points)

    def write_pvd(self, path, *, rib_kinds=None, points: str = "reference"):
        """Write the load steps (``history``, else ``milestones``) as a ``.pvd`` series;
        returns the path (:func:`rodmag.export.write_history`)."""
        return _write_history(self, path, rib_kinds=rib_kinds, points=points)

    def to_pyvista(self, *, rib_kinds=None, points: str = "reference"):
        """This state as a ``pyvista.UnstructuredGrid`` (the VTU fields; needs pyvista).

        Parameters
        ----------
        rib_kinds : (n_rods,) str, optional
            Labels of the rods (a ``rib_kind`` cell field).
        points : {"reference", "deformed"}
            The grid's points; with ``"reference"`` a ``displacement`` field deforms it.

        Returns
        -------
        pyvista.UnstructuredGrid

        Examples
        --------
        ``grid = res.to_pyvista(); grid.warp_by_vector("displacement").plot()``
        """
        try:
            import pyvista
        except ImportError:
            raise ImportError("to_pyvista needs pyvista: pip install pyvista") from None
        return pyvista.from_meshio(_state_mesh(self.system, self.state.x, self.state.R,
                                               load_factor=self.load_factor,
                                               rib_kinds=rib_kinds, points=points))

    def plot(self, ax=None, *, reference: bool = True, color_by: str | None = "displacement",
             supports: bool = True, field: bool = True, magnetization: bool = False,
             cmap: str = "viridis", scale: float = 1e3, unit: str = "mm"):
        """Draw the deformed network over its undeformed outline into a matplotlib Figure.

        Planar networks (every reference and current z equal) are drawn in 2D, others in 3D.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw into these axes; default a new :class:`matplotlib.figure.Figure` (no pyplot
            state).
        reference : bool
            Draw the undeformed network first, dashed grey.
        color_by : {"displacement", None}
            ``"displacement"``: elements coloured by |u| at their mid-point, with a colour bar
            in ``unit``; None: one colour.
        supports : bool
            Mark the supports by kind, with a legend (:func:`rodmag.drawing.support_kinds`).
        field : bool
            An arrow along the applied field when it is uniform, labelled with the field of
            this state (load factor times B).
        magnetization : bool
            One arrow per rod along its reference magnetization.
        cmap : str
            Colormap of ``color_by`` (perceptually uniform: viridis, cividis, ...).
        scale : float
            Plot units per metre (default 1e3: millimetres); ``unit`` names them.
        unit : str

        Returns
        -------
        matplotlib.figure.Figure
        """
        if color_by not in ("displacement", None):
            raise ValueError(f"color_by must be 'displacement' or None, got {color_by!r}")
        conn = self.system.elements.connectivity
        X0, x = self.system.X0, self.state.x
        values = None
        if color_by == "displacement":
            u = np.linalg.norm(x - X0, axis=1)
            values = 0.5 * (u[conn[:, 0]] + u[conn[:, 1]]) * scale
        status = "" if self.converged else " (NOT converged)"
        B = uniform_field_vector(self.system.field) if field else None
        return draw_network(
            x, conn, ax=ax, reference=X0 if reference else None, values=values,
            value_label=f"|u| ({unit})", network=self.network, supports=supports,
            magnetization=magnetization, field=B, load_factor=self.load_factor, cmap=cmap,
            scale=scale, unit=unit, title=f"load factor {self.load_factor:.4g}{status}")

    def __repr__(self) -> str:
        net = self.network
        status = "converged" if self.converged else "NOT converged"
        steps = len(self.steps)
        good = len(self.iterations)
        lines = [
            f"SolveResult: {status}, load factor {self.load_factor:.6g}",
            f"  network: {net.n_nodes} nodes, {len(net.rods)} rods, {net.n_elements} "
            f"elements; magnetic model {self.system.magnetic_model!r}",
            f"  solver: {good} of {steps} increments converged, {self.total_iterations} "
            f"Newton iterations, {self.wall_time:.3g} s"
            + (f" (and {self.compile_time:.3g} s compiling kernels, first use)"
               if self.compile_time > 0.0 else ""),
            f"  message: {self.message}",
        ]
        if self.warnings:
            lines.append(f"  warnings: {len(self.warnings)} ({self.warnings[0]}"
                         f"{' ...' if len(self.warnings) > 1 else ''})")
        if self.history:
            lines.append(f"  history: {len(self.history)} states (write_pvd)")
        return "\n".join(lines)

    def summary(self) -> str:
        """One-line status."""
        status = "converged" if self.converged else "NOT converged"
        return (f"{status}: load factor {self.load_factor:.4g}, {len(self.iterations)} "
                f"increments, {self.total_iterations} Newton iterations, "
                f"{self.wall_time * 1e3:.1f} ms"
                + (f" (+ {self.compile_time:.3g} s compiling kernels)"
                   if self.compile_time > 0.0 else "") + f"; {self.message}")
