"""The discrete system of a network: DOF numbering, state updates, residual and tangent.

A ``System`` is compiled once from a ``Network``, a field and a magnetic model. The state
is a pair ``(x (n_nodes, 3) m, R (n_nodes, 3, 3))``; increments are ``(n_nodes * 6,)``
vectors ``[dx, dy, dz, dtheta_x, dtheta_y, dtheta_z]`` per node, applied as
``x <- x + dx`` and ``R <- exp(skew(dtheta)) R``.

The residual is the gradient of the total potential energy
``Pi = sum_e (elastic_e + lambda * magnetic_e) - lambda F . u`` (F the dead nodal loads),
so it is force-like: N for displacement DOFs and N m for rotation DOFs.

Dead nodal moments. A moment M of fixed direction does work that is not a function of the
rotation in the spatial-spin chart, and the Jacobian of the elastic residual in that chart
is the element Hessian K minus ``1/2 skew(r_theta)`` at every node (``rodmag.element``). At
equilibrium ``r_theta = lambda M`` where a moment is applied and zero elsewhere, so the
exact Jacobian there is ``K - 1/2 skew(lambda M)`` on the rotation block of each loaded
node. The tangent includes that term (``moment_tangent``), which keeps Newton quadratic
under 3D dead moments; it makes the tangent non-symmetric, so ``symmetric_tangent`` is
False for such loads and the linear solves use a general LU (``rodmag.linsolve``). Without
moment loads nothing changes: the tangent is the symmetric Hessian.

Planar models. When the network, its supports and the field keep every state in a plane
(``System.planar``: d3 = +-e_z in every element, all nodes in one plane z = const, every
node's ``z, theta_x, theta_y`` held at zero, a uniform field with ``B_z = 0``, no
foundations, free local DOFs ``[x_a, y_a, theta_z_a, x_b, y_b, theta_z_b]``), the solver's
evaluations (``_evaluate``) use the exact planar kernel of ``rodmag.planar`` (6 x 6 element
tangents) instead of the 3D one: the same residual on the free DOFs, tangent and strains to
rounding, at a fraction of the cost. The public :meth:`System.evaluate` and
:meth:`System.element_terms` keep the 3D kernel (the complete residual with the reactions
at every held DOF, the full 12 x 12 element tangents); ``System(..., planar=False)``
forces the 3D kernel everywhere.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp

from ._linalg import vector_norm as _norm
from .assembly import Pattern, scatter_vector
from .element import ElementArrays, element_strains, evaluate_elements, evaluate_positions
from .fields import DipoleField, Field, SumField, UniformField
from .foundation import FoundationSet
from .linsolve import FactorWorkspace
from .network import DOF_NAMES, Network
from .planar import (
    PLANAR_LOCAL_DOFS,
    PLANAR_POSITION_DOFS,
    evaluate_planar,
    evaluate_planar_positions,
)
from .so3 import _exp_so3

__all__ = ["System", "RigidBodyModeError", "State"]


#: Multiple of (machine epsilon x axial stiffness) below which a residual is rounding noise.
_ROUNDOFF_FACTOR = 1000.0
#: A dipole closer than this fraction of the median element length to a reference node or
#: element midpoint is refused (its field is singular there).
_DIPOLE_CLEARANCE = 1e-9
#: Networks with fewer elements are evaluated on one thread (thread start-up costs more).
PARALLEL_MIN_ELEMENTS = 8192
#: The position DOFs among an element's 12 local DOFs [x_a, theta_a, x_b, theta_b].
_POSITION_LOCAL_DOFS = np.array([0, 1, 2, 6, 7, 8])


@nb.njit(cache=True)
def _resultants_squared(strains, CN, CM, rho0, psi0, L0, length):
    """(sum_e |n_e|^2 + |m_e|^2 / length^2 (N^2), all stretches positive) with
    n = C_N (Gamma - Gamma0) and m = C_M (kappa - kappa0) per element (strains (n_el, 6), see
    ``element_strains``) and the stretch Gamma_1 L0 / rho0_1 (``rodmag.solver.stretches``)."""
    s = 0.0
    positive = True
    for e in range(strains.shape[0]):
        for i in range(3):
            n = CN[e, i] * (strains[e, i] - rho0[e, i] / L0[e])
            m = CM[e, i] * (strains[e, 3 + i] - psi0[e, i] / L0[e]) / length
            s += n * n + m * m
        if not strains[e, 0] * L0[e] / rho0[e, 0] > 0.0:
            positive = False
    return s, positive


def _stored(v: np.ndarray) -> np.ndarray:
    """``v`` (n,) float, or, when all of it is zero, a read-only zero view of its shape.

    A field-driven lattice has no prescribed values, tie offsets or nodal loads: three
    n_dofs vectors of zeros (27 MB each at 100 x 100) that are read, never written, are
    then not stored (``np.broadcast_to``: no memory, the same values)."""
    return v if v.any() else np.broadcast_to(np.zeros(1), v.shape)


def _row_max3(a: np.ndarray) -> np.ndarray:
    """(n,) the largest of each row of a (n, 3): ``a.max(axis=1)``, in a twentieth of the
    time on (n, 3) arrays (numpy reduces a short last axis slowly)."""
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])


def _median(v: np.ndarray) -> float:
    """``np.median`` of a finite, non-empty 1D float array by one partial sort (a fifth of
    the time on S4's 2268 lengths): the middle value, or the mean of the two middle ones.
    (Not for NaN: np.median gives NaN, this a neighbour's value.)"""
    n = v.size
    k = n // 2
    if n % 2:
        return float(np.partition(v, k)[k])
    lo, hi = np.partition(v, (k - 1, k))[k - 1:k + 1]
    return float((lo + hi) / 2.0)


def _rigid_modes(d: np.ndarray) -> np.ndarray:
    """(m, 6, 6) float: the six rigid-body modes (last axis: 3 translations, 3 rotations
    about the centre) at m nodes offset d (m, 3) m from the centre; axis 1 the node's DOFs."""
    modes = np.zeros((d.shape[0], 6, 6))
    for k in range(3):
        modes[:, k, k] = 1.0
        modes[:, 3 + k, 3 + k] = 1.0
    # translation of a node under the rotation e_k x d: column 3 + k = e_k x d
    modes[:, 1, 3] = -d[:, 2]
    modes[:, 2, 3] = d[:, 1]
    modes[:, 0, 4] = d[:, 2]
    modes[:, 2, 4] = -d[:, 0]
    modes[:, 0, 5] = -d[:, 1]
    modes[:, 1, 5] = d[:, 0]
    return modes


def _scaled_rank(rows: np.ndarray, scale: float) -> int:
    """Rank of constraint rows (k, 6) on the rigid-body modes, rotations scaled by the
    component's size ``scale`` (m) so that both kinds of mode weigh alike."""
    if rows.size == 0:
        return 0
    rows = rows * np.r_[np.ones(3), np.full(3, 1.0 / scale)][None, :]
    # numpy's matrix_rank(rows, tol=1e-9), without its checks: singular values above tol
    return int(np.count_nonzero(np.linalg.svd(rows, compute_uv=False) > 1e-9))


@nb.njit(cache=True)
def _affine_points(d, nodes, tol):
    """Indices (k <= 4,) int64 of the points d[nodes] (d (m, 3) float, m; nodes (p,) int64,
    p >= 1) whose affine hull holds all of them to within ``tol`` m: greedily the point
    farthest from the hull of those picked (Gram-Schmidt on the offsets from the first)."""
    picks = np.empty(4, dtype=np.int64)
    picks[0] = nodes[0]
    q = np.zeros((3, 3))  # orthonormal directions of the hull so far
    o = d[nodes[0]]
    k = 1
    while k < 4:
        best = -1.0
        at = -1
        b0 = b1 = b2 = 0.0
        for i in nodes:
            r0 = d[i, 0] - o[0]
            r1 = d[i, 1] - o[1]
            r2 = d[i, 2] - o[2]
            for j in range(k - 1):
                c = r0 * q[j, 0] + r1 * q[j, 1] + r2 * q[j, 2]
                r0 -= c * q[j, 0]
                r1 -= c * q[j, 1]
                r2 -= c * q[j, 2]
            dist = r0 * r0 + r1 * r1 + r2 * r2
            if dist > best:
                best = dist
                at = i
                b0, b1, b2 = r0, r1, r2  # the farthest point's offset from the hull
        if not best > tol * tol:
            break
        nr = math.sqrt(best)
        q[k - 1, 0] = b0 / nr
        q[k - 1, 1] = b1 / nr
        q[k - 1, 2] = b2 / nr
        picks[k] = at
        k += 1
    return picks[:k]


def _constraint_rows(d: np.ndarray, fixed: np.ndarray, scale: float) -> np.ndarray:
    """Rows (k, 6) spanning the constraints ``fixed`` (m, 6) bool of m nodes at offsets d
    (m, 3) m from the centre on the six rigid-body modes, as all m nodes' rows do.

    A node's row for a held translation k is ``(e_k, (e_j x d)_k)``, affine in d, and for
    a held rotation constant: the rows of nodes that hold the same DOFs span what those
    at the few points spanning the nodes' affine hull (``_affine_points``, to 1e-10 of
    ``scale``) span. So the rank needs at most 4 nodes per set of held DOFs instead of
    every node (a planar lattice holds z, rx, ry at every node). The span is the same in
    exact arithmetic; near the rank threshold (supports within about 1e-10 of the
    component's size of a degenerate line or plane) the check is stricter than a rank over
    every node's rows, whose singular values grow as sqrt(nodes): such supports leave a
    tangent singular to rounding, and they are refused."""
    code = fixed.astype(np.int64) @ (1 << np.arange(6))
    order = np.argsort(code, kind="stable")
    cuts = np.flatnonzero(np.diff(code[order])) + 1
    d = np.ascontiguousarray(d, dtype=float)
    rows = []
    for nodes in np.split(order, cuts):
        if nodes.size == 0 or code[nodes[0]] == 0:
            continue
        pick = _affine_points(d, nodes, 1e-10 * scale)
        rows.append(_rigid_modes(d[pick])[:, fixed[nodes[0]]].reshape(-1, 6))
    return np.concatenate(rows) if rows else np.zeros((0, 6))


@nb.njit(cache=True)
def _components(n, a, b):
    """Connected components of the graph on n nodes with the edges (a[i], b[i]) (int64
    arrays): (count, labels (n,) int64), numbered by their smallest node, as scipy's
    ``connected_components``. Union-find, the smaller root kept, paths halved."""
    parent = np.arange(n)
    for i in range(a.size):
        u = a[i]
        while parent[u] != u:
            parent[u] = parent[parent[u]]
            u = parent[u]
        v = b[i]
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        if u < v:
            parent[v] = u
        elif v < u:
            parent[u] = v
    labels = np.empty(n, dtype=np.int64)
    count = 0
    for v in range(n):
        u = v
        while parent[u] != u:
            u = parent[u]
        if u == v:
            labels[v] = count
            count += 1
        else:
            labels[v] = labels[u]  # u < v: labelled already
    return count, labels


class RigidBodyModeError(ValueError):
    """The supports leave a rigid-body motion free; the message names the free nodes."""


@dataclass
class State:
    """Node positions x (n_nodes, 3) float, m, and rotations R (n_nodes, 3, 3) float."""

    x: np.ndarray
    R: np.ndarray

    def copy(self) -> State:
        return State(self.x.copy(), self.R.copy())


@nb.njit(cache=True)
def _apply_increment(x, R, dq, alpha, x_out, R_out):
    """x_out = x + alpha du, R_out = exp(skew(alpha dtheta)) R, per node."""
    E = np.empty((3, 3))
    th = np.empty(3)
    for i in range(x.shape[0]):
        for k in range(3):
            x_out[i, k] = x[i, k] + alpha * dq[6 * i + k]
            th[k] = alpha * dq[6 * i + 3 + k]
        _exp_so3(th, E)
        for a in range(3):  # R_out[i] = E @ R[i], written out (no temporary per node)
            for b in range(3):
                R_out[i, a, b] = (E[a, 0] * R[i, 0, b] + E[a, 1] * R[i, 1, b]
                                  + E[a, 2] * R[i, 2, b])


class System:
    """Compiled network + field + magnetic model, with the assembly pattern of the free DOFs.

    Parameters
    ----------
    network : Network
    field : Field or None
        Applied field (scaled by the load factor); None means no field.
    magnetic_model : {"continuum", "rotation"}
    foundations : sequence of rodmag.RadialFoundation, optional
        Radial elastic foundations (a vessel wall, a crimper; ``rodmag.foundation``): their
        energy, nodal forces and exact tangent are added to the network's.
    planar : bool or None
        None (default): use the planar element kernel when the model is planar (module
        docstring, :attr:`planar`); False: always the 3D kernel; True: require a planar
        model (ValueError otherwise).

    Attributes
    ----------
    elements : ElementArrays
        The per-element arrays (connectivity, reference triads and strains, stiffnesses,
        magnetic moments), one row per element.
    """

    def __init__(self, network: Network, field: Field | None = None,
                 magnetic_model: str = "continuum", foundations=(), planar: bool | None = None):
        if not isinstance(network, Network):
            raise TypeError(f"network must be a rodmag Network, got {network!r}")
        if field is None:
            field = UniformField([0.0, 0.0, 0.0])
        if not isinstance(field, Field):
            raise TypeError(f"field must be a rodmag field (e.g. UniformField), got {field!r}")
        if planar not in (None, True, False):
            raise TypeError(f"planar must be None, True or False, got {planar!r}")
        self.network = network
        self.field = field
        self.magnetic_model = magnetic_model
        self.elements: ElementArrays = network._shared_element_arrays(magnetic_model)
        self.X0 = network.reference_positions
        self.n_nodes = self.X0.shape[0]
        self.n_dofs = 6 * self.n_nodes
        conn = self.elements.connectivity
        self.edofs = (6 * conn[:, :, None] + np.arange(6)[None, None, :]).reshape(-1, 12)
        fixed, values = network.constraint_arrays()
        master, offset = network.tie_arrays()
        self.master = master
        tied = master != np.arange(self.n_nodes)
        # a DOF is represented by the same component of its node's root master
        rep = (6 * master[:, None] + np.arange(6)[None, :]).ravel()
        self.constrained = fixed.ravel()[rep]
        # lambda-driven motion per unit load factor: prescribed values, and tie offsets
        prescribed = values.ravel()[rep]
        motion = prescribed.copy()
        motion.reshape(-1, 6)[:, :3] += offset
        #: (n_dofs,) float: the prescribed values and the lambda-driven motion per unit load
        #: factor, and (below) the dead nodal loads; read-only zero views when all zero
        self.prescribed_values = _stored(prescribed)
        self.motion = _stored(motion)
        del prescribed, motion
        self._tie_offset = offset
        independent = (rep == np.arange(self.n_dofs)) & ~self.constrained
        self.free = np.flatnonzero(independent)
        index = np.full(self.n_dofs, -1, dtype=np.int64)
        index[self.free] = np.arange(self.free.size)
        #: reduced (free) index of every DOF, -1 for constrained ones; tied DOFs share their
        #: master's index, so assembling with it forms T^T K T of the tie transformation.
        self.free_map = index[rep]
        self.n_free = self.free.size
        #: the DOFs with a free index, and that index (``reduce``, ``expand``)
        self._kept = np.flatnonzero(self.free_map >= 0)
        self._kept_map = self.free_map[self._kept]
        self.loads = _stored(network.load_array().ravel())
        self._loaded = bool(self.loads.any())
        #: (n_free, n_free) csr per unit load factor: -1/2 skew(M) on the rotation block of
        #: every node with an applied moment M (module docstring), or None without moments
        self.moment_tangent = self._moment_tangent()
        #: False when ``moment_tangent`` makes the tangent non-symmetric
        self.symmetric_tangent = self.moment_tangent is None
        self.element_length = _median(self.elements.reference_length)
        self._check_rigid_body_modes(fixed, master, tied)
        self.pattern = Pattern.cached(self.edofs, self.free_map, self.free_map)
        is_pos = np.zeros(self.n_dofs, dtype=bool)
        is_pos.reshape(-1, 6)[:, :3] = True
        pos_free = self.free[is_pos[self.free]]
        if pos_free.size:
            pos_index = np.full(self.n_dofs, -1, dtype=np.int64)
            pos_index[pos_free] = np.arange(pos_free.size)
            pos_map = np.where(is_pos & (self.free_map >= 0), pos_index[np.maximum(rep, 0)], -1)
            self.position_pattern = (Pattern.cached(self.edofs, pos_map, pos_map,
                                                    local_dofs=_POSITION_LOCAL_DOFS),
                                     pos_map)
            moved = np.flatnonzero(pos_map >= 0)
            #: the DOFs with a free position index, that index, and their places in x
            #: (n_nodes * 3, flat): what the solver's position relaxation reads and moves
            self.position_dofs = (moved, pos_map[moved], 3 * (moved // 6) + moved % 6)
        else:
            self.position_pattern = None
            self.position_dofs = None
        self._check_dipoles()
        #: the radial foundations compiled against the DOF maps (empty: none)
        self.foundations = FoundationSet(foundations, self.X0, self.free_map)
        self._fe = np.empty((conn.shape[0], 12))
        #: the local DOFs the free-free tangent ever needs (``pattern.local_dofs``: all 12,
        #: or 6 in a planar model); the solver's element tangents hold only these
        self._ke_dofs = self.pattern.local_dofs
        m = self._ke_dofs.size
        #: the element tangents' storage (flat): _ke is a view of its first n_el m^2 values;
        #: the Newton solver's factors write into it too (``_tangent_workspace``)
        self._ke_store = np.empty(conn.shape[0] * m * m)
        self._ke = self._ke_store.reshape(conn.shape[0], m, m)
        self._ke_full = self._ke if m == 12 else None  # (n_el, 12, 12) for element_terms
        self._last_ke = None  # (ke, ke_dofs) of the last evaluation, while ke holds them
        #: (state, lam, full, planar) of the last evaluation (``last_tangent``), or None
        self._last_call = None
        #: the element tangents' buffer, lent to the Newton solver's factors
        #: (``_tangent_workspace``)
        self._workspace = None
        self._energy = np.empty((conn.shape[0], 2))
        self._strains = np.empty((conn.shape[0], 6))
        self._strains_of = None
        #: global DOF numbers of the element position DOFs [x_a, x_b] (n_el, 6)
        self._edofs_pos = np.ascontiguousarray(self.edofs[:, _POSITION_LOCAL_DOFS])
        if field.uniform:
            B, dB, d2B = field.evaluate(np.zeros((1, 3)))
            self._uniform_field = (B, dB, d2B)
        else:
            self._uniform_field = None
        why = self._not_planar()
        if planar and why:
            raise ValueError(f"planar=True, but the model is not planar: {why}")
        self._planar = planar is not False and not why
        if self._planar:
            self._fe_planar = np.empty((conn.shape[0], 6))
            self._edofs_planar = np.ascontiguousarray(self.edofs[:, PLANAR_LOCAL_DOFS])
            self._edofs_planar_pos = np.ascontiguousarray(self.edofs[:, PLANAR_POSITION_DOFS])
        #: global DOF numbers of the columns of the last residuals ``_element_terms`` gave
        self._fe_dofs = self.edofs
        # the residual cannot be resolved below the rounding error of the stress resultants
        el = self.elements
        force = _row_max3(el.stretch_shear_stiffness)
        moment = _row_max3(el.bend_twist_stiffness) / (el.reference_length * self.element_length)
        self.roundoff_force = float(_ROUNDOFF_FACTOR * np.finfo(float).eps
                                    * np.sqrt(np.sum(force ** 2) + np.sum(moment ** 2)))
        # DOF scaling for norms: forces in N, moments divided by a length
        self.dof_scale = np.tile(np.r_[np.ones(3), np.full(3, 1.0 / self.element_length)],
                                 self.n_nodes)

    @property
    def planar(self) -> bool:
        """True when the solver's evaluations use the planar kernel (``rodmag.planar``).

        The model is planar when every element's reference triads have d3 = +-e_z (the
        same sign at both ends, d1 and d2 in the plane), all reference nodes lie in one plane
        z = const, the reference strains have no out-of-plane part (``rho0_3 = 0``,
        ``psi0_1 = psi0_2 = 0``), every node's ``z, theta_x, theta_y`` is held with zero
        prescribed value and tie offset, the field is uniform with ``B_z = 0``, there are no
        foundations, and the free-free pattern's local DOFs are exactly
        ``[x_a, y_a, theta_z_a, x_b, y_b, theta_z_b]``. All checks are exact (planar
        builders produce exact zeros). Out-of-plane carried moments and loads act on the
        held DOFs only (reactions) and do not matter. False when built with
        ``planar=False``.
        """
        return self._planar

    def _not_planar(self) -> str:
        """'' when the model is planar (:attr:`planar`), else the first reason it is not."""
        el = self.elements
        if el.connectivity.shape[0] == 0:
            return "no elements"
        if len(self.foundations):
            return "foundations"
        if self._uniform_field is None:
            return "the field is not uniform"
        B, dB, d2B = self._uniform_field
        if B[0, 2] != 0.0 or dB.any() or d2B.any():
            return "the field has a z component"
        out = self.constrained.reshape(-1, 6)[:, 2:5]
        if not out.all():
            n = int(np.flatnonzero(~out.all(axis=1))[0])
            return f"node {n} has a free out-of-plane DOF (z, rx or ry)"
        if self.motion.reshape(-1, 6)[:, 2:5].any() or self._tie_offset[:, 2].any():
            return "an out-of-plane DOF is prescribed or tied with a non-zero value"
        if np.any(self.X0[:, 2] != self.X0[0, 2]):
            return "the reference nodes are not in one plane z = const"
        n_el = el.connectivity.shape[0]
        Da = el.reference_triad_a.reshape(n_el, 9)  # row-major: D[i, j] is column 3 i + j
        Db = el.reference_triad_b.reshape(n_el, 9)
        for D in (Da, Db):  # columns d1 d2 d3: D_02, D_12 (d3's x, y), D_20, D_21 (d1's, d2's z)
            if (D[:, 2].any() or D[:, 5].any() or D[:, 6].any() or D[:, 7].any()
                    or (np.abs(D[:, 8]) != 1.0).any()):
                return "a reference triad's d3 is not +-e_z"
        if (Da[:, 8] != Db[:, 8]).any():
            return "an element's d3 changes sign between its ends"
        psi0 = el.reference_relative_rotation
        if (el.reference_relative_translation[:, 2].any() or psi0[:, 0].any()
                or psi0[:, 1].any()):
            return "a reference strain has an out-of-plane part"
        if not np.array_equal(self.pattern.local_dofs, PLANAR_LOCAL_DOFS):
            return (f"the free local DOFs are {self.pattern.local_dofs.tolist()}, not "
                    f"{PLANAR_LOCAL_DOFS.tolist()}")
        return ""

    def _moment_tangent(self):
        moments = self.loads.reshape(-1, 6)[:, 3:]
        nodes = np.flatnonzero(np.any(moments != 0.0, axis=1))
        rows, cols, vals = [], [], []
        for n in nodes:
            half = 0.5 * moments[n]
            S = np.array([[0.0, half[2], -half[1]],  # -1/2 skew(M)
                          [-half[2], 0.0, half[0]],
                          [half[1], -half[0], 0.0]])
            fm = self.free_map[6 * n + 3:6 * n + 6]
            for i in range(3):
                for j in range(3):
                    if fm[i] >= 0 and fm[j] >= 0 and S[i, j] != 0.0:
                        rows.append(fm[i])
                        cols.append(fm[j])
                        vals.append(S[i, j])
        if not vals:
            return None
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.n_free, self.n_free))

    def _with_moments(self, K, lam: float):
        if self.moment_tangent is None or lam == 0.0:
            return K
        return (K + lam * self.moment_tangent).tocsr()

    # ------------------------------------------------------------------ checks
    def _dipoles(self):
        parts = self.field.fields if isinstance(self.field, SumField) else (self.field,)
        return [f for f in parts if isinstance(f, DipoleField)]

    def _check_dipoles(self) -> None:
        """Refuse a dipole on a node or an element midpoint of the reference network (its
        field is singular there; the rod would pass through the magnet)."""
        dipoles = self._dipoles()
        if not dipoles:
            return
        conn = self.elements.connectivity
        tol = _DIPOLE_CLEARANCE * self.element_length
        mid = 0.5 * (self.X0[conn[:, 0]] + self.X0[conn[:, 1]])
        for dip in dipoles:
            p = dip.position
            dn = np.sqrt(((self.X0 - p) ** 2).sum(axis=1))
            n = int(np.argmin(dn))
            if dn[n] <= tol:
                raise ValueError(
                    f"DipoleField at {p.tolist()} m lies on node {n} at "
                    f"{self.X0[n].tolist()} m; the dipole field is singular there: move the "
                    "magnet off the rods")
            dm = np.sqrt(((mid - p) ** 2).sum(axis=1))
            e = int(np.argmin(dm))
            if dm[e] <= tol:
                raise ValueError(
                    f"DipoleField at {p.tolist()} m lies on the midpoint of element {e} "
                    f"(nodes {conn[e].tolist()}), where the field is evaluated; the dipole "
                    "field is singular there: move the magnet off the rods")

    def _check_rigid_body_modes(self, fixed: np.ndarray, master: np.ndarray,
                                tied: np.ndarray) -> None:
        conn = self.elements.connectivity
        n = self.n_nodes
        tn = np.flatnonzero(tied)
        a = np.ascontiguousarray(np.r_[conn[:, 0], tn], dtype=np.int64)
        b = np.ascontiguousarray(np.r_[conn[:, 1], master[tn]], dtype=np.int64)
        n_comp, labels = _components(n, a, b)
        used = np.zeros(n, dtype=bool)
        used[conn.ravel()] = True
        used[tn] = True
        if tn.size:
            fixed = fixed | fixed[master]
        # nodes that carry a constraint or a tie (only their rigid-body modes are needed)
        held_node = fixed.any(axis=1)
        held_node[tn] = True
        held_node[master[tn]] = True
        problems = []
        by_comp = np.argsort(labels, kind="stable")
        starts = np.searchsorted(labels[by_comp], np.arange(n_comp + 1))
        for comp in range(n_comp):
            nodes = by_comp[starts[comp]:starts[comp + 1]]
            if not used[nodes].any():
                node = int(nodes[0])
                if not fixed[node].all():
                    free = [DOF_NAMES[k] for k in range(6) if not fixed[node, k]]
                    problems.append(f"node {node} belongs to no rod and has free dofs {free}")
                continue
            X = self.X0[nodes]
            c = X.mean(axis=0)
            scale = max(np.abs(X - c).max(), 1e-300)
            # the constraints on the rigid-body modes, and the ties': a tie makes the modes
            # of a node and its master equal
            held = nodes[held_node[nodes]]
            rows = _constraint_rows(self.X0[held] - c, fixed[held], scale)
            tv = nodes[tied[nodes]]
            if tv.size:
                tie_rows = _rigid_modes(self.X0[tv] - c) - _rigid_modes(self.X0[master[tv]] - c)
                rows = np.concatenate([rows, tie_rows.reshape(-1, 6)])
            rank = _scaled_rank(rows, scale)
            if rank < 6:
                shown = nodes[:12].tolist()
                more = f" and {nodes.size - 12} more" if nodes.size > 12 else ""
                problems.append(
                    f"{6 - rank} unconstrained rigid-body mode(s) of the rods through nodes "
                    f"{shown}{more}"
                )
        if problems:
            raise RigidBodyModeError(
                "the supports do not prevent rigid-body motion: " + "; ".join(problems)
                + ". Add supports with Network.fix / pin / prescribe."
            )

    # ------------------------------------------------------------------ state
    def initial_state(self) -> State:
        """The reference state: x = X0 (n_nodes, 3) m, R = I (n_nodes, 3, 3)."""
        return State(self.X0.copy(), np.broadcast_to(np.eye(3), (self.n_nodes, 3, 3)).copy())

    def apply(self, state: State, dq: np.ndarray, alpha: float = 1.0) -> State:
        """New state from a full increment dq (n_dofs,) float (m, rad) scaled by ``alpha``."""
        out = State(np.empty_like(state.x), np.empty_like(state.R))
        _apply_increment(state.x, state.R, np.ascontiguousarray(dq, dtype=float), float(alpha),
                         out.x, out.R)
        return out

    def reduce(self, r: np.ndarray) -> np.ndarray:
        """Full vector (n_dofs,) float -> free DOFs (n_free,): T^T r (tied DOFs add to masters)."""
        return np.bincount(self._kept_map, weights=r[self._kept], minlength=self.n_free)

    def expand(self, dq_free: np.ndarray, dlam: float = 0.0) -> np.ndarray:
        """Free increment (n_free,) -> full increment (n_dofs,) with the lambda-driven motion
        of constrained and tied DOFs for a load-factor change ``dlam``."""
        dq = dlam * self.motion
        dq[self._kept] += dq_free[self._kept_map]
        return dq

    def set_prescribed(self, state: State, lam_old: float, lam_new: float) -> State:
        """Move prescribed and tied DOFs from lam_old * value to lam_new * value."""
        if lam_new == lam_old or not self.motion.any():
            return state
        return self.apply(state, (lam_new - lam_old) * self.motion)

    # ------------------------------------------------------------------ evaluation
    def _field_rows(self, state: State):
        if self._uniform_field is not None:
            return self._uniform_field
        conn = self.elements.connectivity
        xm = 0.5 * (state.x[conn[:, 0]] + state.x[conn[:, 1]])
        for dip in self._dipoles():
            d2 = ((xm - dip.position) ** 2).sum(axis=1)
            if np.any(d2 == 0.0):
                e = int(np.flatnonzero(d2 == 0.0)[0])
                raise ValueError(
                    f"the midpoint of element {e} (nodes {conn[e].tolist()}) reached the "
                    f"DipoleField position {dip.position.tolist()} m, where the field is "
                    "singular")
        return self.field.evaluate(xm)

    def element_terms(self, state: State, lam: float):
        """Element residuals (n_el, 12) N / N m, tangents (n_el, 12, 12), energies (n_el, 2) J.

        The three arrays are the System's own buffers, overwritten by the next call (and the
        tangents, in a 3D model, by a Newton solve's factorisations).
        Energies are [elastic, magnetic] per element.
        """
        return self._element_terms(state, lam, full=True)

    def _element_terms(self, state: State, lam: float, full: bool = False,
                       planar: bool | None = None):
        """:meth:`element_terms`; unless ``full``, the tangents (n_el, m, m) hold only the
        local DOFs of the free-free pattern, ``_ke_dofs`` (all the solver assembles), and a
        planar model (``planar`` None: :attr:`planar`) is evaluated by the planar kernel:
        the residuals are then (n_el, 6) on the local DOFs ``PLANAR_LOCAL_DOFS`` (their
        global DOFs in ``_fe_dofs``, as after every call)."""
        parallel = self._fe.shape[0] >= PARALLEL_MIN_ELEMENTS
        self._strains_of = None  # until the kernel below has filled _strains
        if not full and (self._planar if planar is None else planar and self._planar):
            fe, ke, ke_dofs, fe_dofs = (self._fe_planar, self._ke, self._ke_dofs,
                                        self._edofs_planar)
            self._claim_tangent_buffer()
            evaluate_planar(self.elements, state.x, state.R, self._uniform_field[0], lam, fe,
                            ke, self._energy, self._strains, parallel=parallel)
        else:
            if full and self._ke_full is None:
                self._ke_full = np.empty((self._fe.shape[0], 12, 12))
            ke, ke_dofs = (self._ke_full, None) if full else (self._ke, self._ke_dofs)
            if ke is self._ke:
                self._claim_tangent_buffer()
            fe, fe_dofs = self._fe, self.edofs
            B, dB, d2B = self._field_rows(state)
            evaluate_elements(self.elements, state.x, state.R, B, dB, d2B, lam, fe, ke,
                              self._energy, parallel=parallel, strains=self._strains,
                              ke_dofs=ke_dofs)
        self._last_call = (state, float(lam), full, planar)
        self._last_ke = (ke, ke_dofs)
        self._fe_dofs = fe_dofs
        #: the State whose element strains ``_strains`` holds (the last one evaluated)
        self._strains_of = state
        return fe, ke, self._energy

    def _tangent_workspace(self) -> FactorWorkspace:
        """The element tangents' storage as a :class:`rodmag.linsolve.FactorWorkspace`, for
        the factorisations of a tangent already assembled (the Newton solver's).

        When a factor takes it (``_tangent_taken``) the element tangents it held are given
        up (:meth:`last_tangent` evaluates them again), and a factor larger than the storage
        gets a larger one, which the element tangents use from then on. The next evaluation
        takes the storage back (``_claim_tangent_buffer``): a factor still holding its
        values there then raises RevokedFactorError if asked to solve."""
        if self._workspace is None:
            # the hook holds the System weakly: a cycle would keep a dropped System (and its
            # GiB of arrays at 100 x 100) alive until the cyclic garbage collector ran
            ref = weakref.ref(self)

            def taken(store):
                owner = ref()
                if owner is not None:
                    owner._tangent_taken(store)

            self._workspace = FactorWorkspace(self._ke_store, on_take=taken)
        return self._workspace

    def _tangent_taken(self, store: np.ndarray) -> None:
        """A factor is about to write into ``store``: forget the tangents held there, and
        move the element tangents into ``store`` if it is a new, larger one."""
        old = self._ke
        if store is not self._ke_store:
            self._ke_store = store
            self._ke = store[:old.size].reshape(old.shape)
            if self._ke_full is old:
                self._ke_full = self._ke
        self._forget_tangents(old)

    def _forget_tangents(self, ke: np.ndarray) -> None:
        """The element tangents ``ke`` are about to be overwritten: ``last_tangent`` no
        longer assembles them (it evaluates again)."""
        if self._last_ke is not None and self._last_ke[0] is ke:
            self._last_ke = None

    def _claim_tangent_buffer(self) -> None:
        """Before the element tangents' storage is written: a factor still holding its
        values there can no longer solve (``FactorWorkspace.revoke``), and the tangents
        it held are forgotten."""
        if self._workspace is not None:
            self._workspace.revoke()
        self._forget_tangents(self._ke)

    def _minus_loads(self, r: np.ndarray, lam: float) -> np.ndarray:
        """r - lam F in place (F the dead nodal loads; nothing to do without loads)."""
        if self._loaded:
            r -= lam * self.loads
        return r

    def position_terms(self, state: State, lam: float):
        """Residual and position Hessian at fixed rotations, for a uniform field.

        Returns (residual (n_dofs,) float, N / N m, exact on the position DOFs and zero on the
        rotation DOFs, without the foundations; the position-position block of the tangent,
        csr on the pattern ``position_pattern[0]``, N/m). The same numbers as
        :meth:`element_terms` restricted to the positions, from the cheaper
        :func:`rodmag.element.evaluate_positions`, or in a planar model (:attr:`planar`;
        the z residual, at held DOFs, is then not formed) from
        :func:`rodmag.planar.evaluate_planar_positions`. Raises ValueError for a non-uniform field
        (its gradients add position stiffness) or a network without free positions.
        """
        if self._uniform_field is None:
            raise ValueError(f"position_terms needs a uniform field, got {self.field!r}")
        if self.position_pattern is None:
            raise ValueError("the network has no free position DOFs")
        parallel = self._fe.shape[0] >= PARALLEL_MIN_ELEMENTS
        if self._planar:  # the in-plane positions only (z is held in a planar model)
            n_el = self._fe.shape[0]
            # the position Hessians go into the element tangents' buffer (already resident;
            # n_el x 16 of its n_el x 36 values), whose tangents this gives up
            self._claim_tangent_buffer()
            fp, kp = np.empty((n_el, 4)), self._ke_store[:16 * n_el].reshape(n_el, 4, 4)
            evaluate_planar_positions(self.elements, state.x, state.R,
                                      self._uniform_field[0], lam, fp, kp, parallel=parallel)
            edofs, local = self._edofs_planar_pos, PLANAR_POSITION_DOFS
        else:
            fp, kp = evaluate_positions(self.elements, state.x, state.R,
                                        self._uniform_field[0], lam, parallel=parallel)
            edofs, local = self._edofs_pos, _POSITION_LOCAL_DOFS
        r = self._minus_loads(scatter_vector(edofs, fp, self.n_dofs), lam)
        r.reshape(-1, 6)[:, 3:] = 0.0
        K = self.position_pattern[0].assemble(kp, ke_dofs=local)
        return r, K

    def evaluate(self, state: State, lam: float, tangent: bool = True):
        """Residual, tangent, energies and force scale of a state at load factor ``lam``.

        Returns (residual (n_dofs,) float, N / N m; free-free tangent (n_free, n_free) csr,
        or None when ``tangent=False``; dict of energies ``elastic``, ``magnetic``,
        ``external_work`` and, with foundations, ``foundation``, J; force scale, N, see
        :meth:`force_scale`). The tangent includes the dead-moment term
        ``lam * moment_tangent`` (module docstring) and the foundations' exact tangent.
        Always from the 3D element kernel: the residual is complete at the held DOFs too
        (the reactions, ``SolveResult.reactions``), also in a planar model.
        """
        return self._evaluate(state, lam, tangent, planar=False)[:4]

    def _evaluate(self, state: State, lam: float, tangent: bool = True,
                  planar: bool | None = None):
        """:meth:`evaluate`, plus a fifth value: True when every element's stretch is
        positive (``rodmag.solver.stretches``), from the strains the element kernel gave.

        The solver's evaluation: a planar model (``planar`` None: :attr:`planar`) is
        evaluated by the planar kernel, and the residual is then exact at the free and the
        in-plane DOFs, but the element forces at the held out-of-plane DOFs (their
        reactions) are not formed."""
        fe, ke, energy = self._element_terms(state, lam, planar=planar)
        r = self._minus_loads(scatter_vector(self._fe_dofs, fe, self.n_dofs), lam)
        K = self._with_moments(self._with_foundations(
            self.pattern.assemble(ke, self._ke_dofs), state.x), lam) if tangent else None
        work = 0.0
        if self._loaded:
            u = (state.x - self.X0).ravel()
            work = lam * (self.loads.reshape(-1, 6)[:, :3].ravel() @ u)
        energies = dict(elastic=float(energy[:, 0].sum()), magnetic=float(energy[:, 1].sum()),
                        external_work=float(work))
        if len(self.foundations):
            e_f, r_f, _ = self.foundations.evaluate(state.x)
            r += r_f
            energies["foundation"] = e_f
        scale, positive = self._force_scale(self._strains, lam)
        return r, K, energies, scale, positive

    def _with_foundations(self, K, x, pattern=None, index_map=None, key="free"):
        """K (assembled on ``pattern``, default the free-free one) plus the foundations'
        Hessian blocks at positions x (n_nodes, 3) m, added in place."""
        if len(self.foundations):
            _, _, blocks = self.foundations.evaluate(x)
            self.foundations.add_blocks(K, blocks, pattern or self.pattern, index_map, key)
        return K

    def last_tangent(self):
        """Free-free tangent (csr) of the state last passed to :meth:`element_terms`
        (evaluated again if its element tangents' buffer has been used since)."""
        if self._last_call is None:
            raise RuntimeError("last_tangent: no state has been evaluated yet")
        state, lam, full, planar = self._last_call
        if self._last_ke is None:
            self._element_terms(state, lam, full, planar)
        ke, ke_dofs = self._last_ke
        return self._with_moments(self._with_foundations(self.pattern.assemble(ke, ke_dofs),
                                                         state.x), lam)

    def force_scale(self, state: State, lam: float) -> float:
        """Size of the forces in play (N): the stress resultants and the dead loads.

        ``sqrt(sum_e |n_e|^2 + |m_e|^2 / l^2) + |lam F|`` with n, m the element force and
        moment (material components) and l the median element length; the Newton tolerance
        is relative to it.
        """
        return self._force_scale(element_strains(self.elements, state.x, state.R), lam)[0]

    def _force_scale(self, strains: np.ndarray, lam: float):
        """(:meth:`force_scale` from the strains (n_el, 6), all stretches positive)."""
        el = self.elements
        s2, positive = _resultants_squared(strains, el.stretch_shear_stiffness,
                                           el.bend_twist_stiffness,
                                           el.reference_relative_translation,
                                           el.reference_relative_rotation,
                                           el.reference_length, self.element_length)
        return float(np.sqrt(s2) + (_norm(lam * self.loads * self.dof_scale)
                                    if lam != 0.0 and self._loaded else 0.0)), bool(positive)

    def load_derivative(self, state: State, lam: float) -> np.ndarray:
        """d(residual)/d(lambda) on the free DOFs (n_free,), at fixed free DOFs.

        The magnetic residual (linear in lambda), minus the dead loads, plus the stiffness
        times the lambda-driven motion of the prescribed and tied DOFs.
        """
        fe1, _, _ = self.element_terms(state, 1.0)
        r1 = scatter_vector(self.edofs, fe1.copy(), self.n_dofs)
        fe0, _, _ = self.element_terms(state, 0.0)
        r0 = scatter_vector(self.edofs, fe0, self.n_dofs)
        d = r1 - r0 - self.loads if self._loaded else r1 - r0
        if self.motion.any():
            _, ke, _ = self.element_terms(state, lam)
            fe = np.einsum("eij,ej->ei", ke, self.motion[self.edofs])
            d = d + scatter_vector(self.edofs, fe, self.n_dofs)
            if len(self.foundations):
                _, _, blocks = self.foundations.evaluate(state.x)
                d = d + self.foundations.hessian_product(blocks, self.motion)
        return self.reduce(d)
