"""Discretisation error of the rod network where sweeps run (issue "Trust where the designs
live", item 5): the S1 unit cell's Poisson's ratio at 20 % strain and the S4 array's edge
displacements against the number of elements per strut, with and without the element's
residual bending flexibility (MacNeal's shear-compliance correction, :mod:`rodmag.network`).

The reference is the Richardson extrapolation of the finest meshes
(:func:`validation.convergence.richardson`). The two-node element has one curvature per
element, so a strut bent by its joints is too stiff by about ``1/n^2`` at ``n`` elements
(+6.4 % force on a fixed-guided strut at 4 elements); the correction adds the missing bending
flexibility to the shear compliance, which keeps constant-strain states (arcs, helices) exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import lattices as lt
import rodmag as rm

from .convergence import richardson
from .paper import PAPER, paper_material

__all__ = ["DiscretisationStudy", "s1_poisson_at", "s4_displacements", "discretisation_study"]


def s1_poisson_at(elements: int, *, corrected: bool = True, t: float = 0.2e-3,
                  strain: float = PAPER.mechanical_strain, increments: int = 20) -> float:
    """Secant Poisson's ratio of the S1 unit cell at ``strain`` (symmetry rollers)."""
    geo = lt.tile(lt.paper_mechanical_cell(t=t), 1, 1)
    prob = lt.planar_problem(geo, paper_material(), elements_per_strut=elements,
                             top_strain=strain,
                             network=rm.Network(residual_bending_flexibility=corrected))
    res = prob.solve(steps=increments)
    if not res.converged:
        raise RuntimeError(f"S1 at {elements} elements per strut: {res.message}")
    m = prob.measure(res.positions)
    return -(m.right_mean_ux / geo.width) / strain


def s4_displacements(elements: int, *, corrected: bool = True, t: float = 1.0e-3,
                     magnetic_model: str = "continuum") -> tuple[float, float]:
    """S4 (6 x 6, B = 0.04 T along +y): mean right-edge u_x and top-edge u_y, m."""
    geo = lt.tile(lt.paper_magnetic_cell(t=t), PAPER.s4_nx, PAPER.s4_ny)
    prob = lt.planar_problem(geo, paper_material(), elements_per_strut=elements,
                             magnetization=lt.paper_pattern(),
                             field=(0.0, PAPER.s4_field, 0.0),
                             network=rm.Network(residual_bending_flexibility=corrected))
    res = prob.solve(steps=2, magnetic_model=magnetic_model)
    if not res.converged:
        raise RuntimeError(f"S4 at {elements} elements per strut: {res.message}")
    m = prob.measure(res.positions)
    return m.right_mean_ux, m.top_mean_uy


@dataclass(frozen=True)
class DiscretisationStudy:
    """Values against elements per strut, for one quantity, both element variants.

    elements : (k,) int; plain, corrected : (k,) values; reference : the Richardson value of
    the corrected element's three finest meshes, with its error estimate ``reference_error``.
    """

    quantity: str
    elements: np.ndarray
    plain: np.ndarray
    corrected: np.ndarray
    reference: float
    reference_error: float

    def relative_error(self, which: str) -> np.ndarray:
        v = self.plain if which == "plain" else self.corrected
        return (v - self.reference) / abs(self.reference)


def discretisation_study(elements=(2, 4, 8, 16, 32), *, quick: bool = False) -> list:
    """:class:`DiscretisationStudy` for nu at 20 % (S1) and the S4 right u_x and top u_y."""
    elements = (2, 4, 8, 16) if quick else tuple(elements)
    out = []
    rows = {True: [], False: []}
    for corr in (False, True):
        for n in elements:
            nu = s1_poisson_at(n, corrected=corr)
            ux, uy = s4_displacements(n, corrected=corr)
            rows[corr].append((nu, ux, uy))
    h = 1.0 / np.asarray(elements, dtype=float)
    for j, name in enumerate(("S1 nu at 20 %", "S4 right u_x (m)", "S4 top u_y (m)")):
        plain = np.array([r[j] for r in rows[False]])
        corr = np.array([r[j] for r in rows[True]])
        rich = richardson(h[-3:], corr[-3:])
        out.append(DiscretisationStudy(name, np.asarray(elements), plain, corr,
                                       float(rich.extrapolated), float(rich.error_estimate)))
    return out
