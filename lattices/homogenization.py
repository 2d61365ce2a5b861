"""Homogenised in-plane stiffness of a lattice cell as a periodic rod network (seed Eqs. 8-12).

The unit cell is tiled once with the ``"inclined_midlength"`` placement, so that every side of
the box cuts ribs (horizontal ribs at mid-span on the left and right, inclined ribs at
mid-length at the bottom and top) and no rib lies on the boundary. Its boundary nodes are tied
in periodic pairs (``Network.tie``): the right node follows the left one and the top node the
bottom one, with equal rotations and ``u_s = u_m + H (X_s - X_m)`` for the macroscopic
displacement gradient H (the load, scaled by the load factor). One node is pinned against
rigid translation; the ties themselves prevent rigid rotation. The problem is planar (z, rx,
ry fixed).

Stiffness by the strain-energy method (Eqs. 9-12), for a small strain e and cell volume
V = X Y b: ``C1111 = 2 U(e11 = e) / (V e^2)``, ``C2222`` likewise, ``C1122 = U(e11 = e22 = e) /
(V e^2) - (C1111 + C2222) / 2`` and ``C1212 = U(e12 = e21 = e) / (2 V e^2)`` (tensor shear
strain; ``sigma12 = 2 C1212 e12``). As a cross-check the average stress is
``sigma_ij = (1/V) sum_pairs f_i (X_s - X_m)_j`` with f the force the tie transmits to the
follower node (the residual there): virtual work of the macroscopic strain.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import rodmag as rm

from .problems import PeriodicCell, periodic_problem

__all__ = ["PeriodicCell", "Homogenized", "homogenize", "average_stress",
           "tangent_stiffness", "free_magnetic_strain"]


def average_stress(result, pc: PeriodicCell) -> np.ndarray:
    """Volume-averaged (nominal) stress (2, 2) Pa of a solved periodic cell."""
    r = result.residual()
    f = r[pc.pairs[:, 0], :2]
    return np.einsum("pi,pj->ij", f, pc.pair_vectors) / pc.volume


@dataclass(frozen=True)
class Homogenized:
    """Homogenised plane stiffness, Pa (Voigt order 11, 22, 12 with tensor shear).

    C : (3, 3) by the strain-energy method; C_stress : (3, 3) by stress averaging.
    poisson_xy : -e22/e11 under uniaxial stress along x (= C1122 / C2222);
    poisson_yx : -e11/e22 under uniaxial stress along y (= C1122 / C1111).
    young_x, young_y : Pa. shear_modulus : C1212, Pa.
    """

    C: np.ndarray
    C_stress: np.ndarray
    strain: float
    volume: float
    converged: bool
    parameters: dict = field(default_factory=dict)

    @property
    def C1111(self):
        return float(self.C[0, 0])

    @property
    def C2222(self):
        return float(self.C[1, 1])

    @property
    def C1122(self):
        return float(self.C[0, 1])

    @property
    def C1212(self):
        return float(self.C[2, 2])

    @property
    def poisson_xy(self):
        return self.C1122 / self.C2222

    @property
    def poisson_yx(self):
        return self.C1122 / self.C1111

    @property
    def young_x(self):
        return (self.C1111 * self.C2222 - self.C1122**2) / self.C2222

    @property
    def young_y(self):
        return (self.C1111 * self.C2222 - self.C1122**2) / self.C1111

    @property
    def shear_modulus(self):
        return self.C1212


def _solve_case(cell, material, H, elements_per_strut, rigid_end_length, field=None,
                magnetization=None, model="continuum", steps=1, joint_model=None):
    net, pc = periodic_problem(cell, material, H, elements_per_strut=elements_per_strut,
                               magnetization=magnetization, rigid_end_length=rigid_end_length,
                               joint_model=joint_model)
    res = rm.solve(net, field, steps=steps, magnetic_model=model)
    return res, pc


_CASES = {
    "11": np.array([[1.0, 0.0], [0.0, 0.0]]),
    "22": np.array([[0.0, 0.0], [0.0, 1.0]]),
    "1122": np.array([[1.0, 0.0], [0.0, 1.0]]),
    "12": np.array([[0.0, 1.0], [1.0, 0.0]]),
}


def homogenize(cell, material, *, strain: float = 1e-5, elements_per_strut: int = 8,
               rigid_end_length=None, joint_model: str | None = None) -> Homogenized:
    """Small-strain homogenised stiffness of a cell (energy method, stress-average check).

    ``joint_model`` (None: :data:`lattices.joints.DEFAULT_JOINT_MODEL`) and
    ``rigid_end_length`` as in :func:`lattices.build_network`."""
    e = float(strain)
    if not np.isfinite(e) or e <= 0 or e > 0.05:
        raise ValueError(f"strain must be a small positive number (<= 0.05), got {strain!r}")
    U = {}
    S = {}
    ok = True
    V = None
    for name, D in _CASES.items():
        res, pc = _solve_case(cell, material, e * D, elements_per_strut, rigid_end_length,
                              joint_model=joint_model)
        ok &= res.converged
        U[name] = res.energies()["elastic"] / pc.volume
        S[name] = average_stress(res, pc) / e
        V = pc.volume
    C = np.zeros((3, 3))
    C[0, 0] = 2 * U["11"] / e**2
    C[1, 1] = 2 * U["22"] / e**2
    C[0, 1] = C[1, 0] = U["1122"] / e**2 - 0.5 * (C[0, 0] + C[1, 1])
    C[2, 2] = U["12"] / (2 * e**2)
    Cs = np.zeros((3, 3))
    Cs[:2, 0] = [S["11"][0, 0], S["11"][1, 1]]
    Cs[:2, 1] = [S["22"][0, 0], S["22"][1, 1]]
    Cs[2, 2] = 0.5 * S["12"][0, 1]
    Cs[2, :2] = [S["11"][0, 1], S["22"][0, 1]]
    Cs[:2, 2] = 0.5 * np.array([S["12"][0, 0], S["12"][1, 1]])
    return Homogenized(C, Cs, e, V, bool(ok),
                       dict(elements_per_strut=elements_per_strut,
                            rigid_end_length=rigid_end_length, joint_model=joint_model))


def tangent_stiffness(cell, material, H0, *, delta: float = 1e-5, elements_per_strut: int = 8,
                      steps: int = 4, joint_model: str | None = None) -> np.ndarray:
    """Tangent stiffness (3, 3) Pa at a finite macroscopic displacement gradient H0 (2, 2).

    Central differences of the average (nominal) stress for perturbations of e11, e22 and the
    symmetric shear around H0, each equilibrium reached from rest in ``steps`` increments.
    """
    H0 = np.asarray(H0, dtype=float)
    cols = []
    for D in (_CASES["11"], _CASES["22"], 0.5 * _CASES["12"]):
        s = []
        for sign in (1.0, -1.0):
            res, pc = _solve_case(cell, material, H0 + sign * delta * D, elements_per_strut,
                                  None, steps=steps, joint_model=joint_model)
            if not res.converged:
                raise RuntimeError(f"periodic cell did not converge at H = {H0 + sign * delta * D}")
            s.append(average_stress(res, pc))
        dS = (s[0] - s[1]) / (2 * delta)
        cols.append([dS[0, 0], dS[1, 1], 0.5 * (dS[0, 1] + dS[1, 0])])
    # the shear perturbation is an engineering shear gamma = 2 e12, so the third column holds
    # d sigma_ij / d gamma = C_ij12, the same convention as Homogenized.C
    return np.array(cols).T


def free_magnetic_strain(cell, material, field, magnetization, *, elements_per_strut: int = 8,
                         model: str = "continuum", tol: float = 1e-8, max_iterations: int = 20,
                         steps: int = 2, joint_model: str | None = None):
    """Macroscopic strain (2, 2) of a free periodic cell under a field (zero average stress).

    Solved for the symmetric macroscopic strain by quasi-Newton iterations with the
    homogenised stiffness as the Jacobian. Returns (H, average stress, iterations).
    """
    hom = homogenize(cell, material, elements_per_strut=elements_per_strut,
                     joint_model=joint_model)
    Cinv = np.linalg.inv(hom.C)
    H = np.zeros((2, 2))
    fld = field if isinstance(field, rm.Field) else rm.UniformField(field)
    scale = None
    for it in range(1, max_iterations + 1):
        res, pc = _solve_case(cell, material, H, elements_per_strut, None, fld,
                              magnetization, model, steps, joint_model)
        if not res.converged:
            raise RuntimeError(f"free cell did not converge at H = {H.tolist()}: {res.message}")
        sig = average_stress(res, pc)
        sv = np.array([sig[0, 0], sig[1, 1], 0.5 * (sig[0, 1] + sig[1, 0])])
        if scale is None:
            scale = max(np.abs(sv).max(), 1e-300)
        if np.abs(sv).max() <= tol * scale:
            return H, sig, it
        de = -Cinv @ sv
        H = H + np.array([[de[0], de[2]], [de[2], de[1]]])
    raise RuntimeError(f"free magnetic strain did not converge in {max_iterations} iterations")
