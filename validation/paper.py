"""The seed paper's numbers and materials, in one place (SI units).

Every study, the report, the case-file defaults and the demo read the paper's values from here;
nothing else writes them as literals. Where the seed is silent, the value is DESIGN.md's
assumption and says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import lattices as lt
import rodmag as rm

__all__ = ["PaperValues", "PAPER", "paper_material", "PAPER_MAGNETIZATION_MAGNITUDE",
           "PAPER_STIFFNESS_TARGET", "PAPER_S3", "PAPER_S6", "AIR_MATERIAL"]


@dataclass(frozen=True)
class PaperValues:
    """The paper's numbers for the planar studies (seed Secs. 3.2-3.3), SI units."""

    shear_modulus: float = 3.0e5  # Pa, mu of the magnetic soft material
    bulk_modulus: float = 3.0e8  # Pa, K
    # A/m, '/' and '\' ribs (Fig. 6): the pattern lives with the geometry (lattices.paper_pattern)
    magnetization_inclined_up: tuple = tuple(lt.PAPER_M_INCLINED_UP)
    magnetization_inclined_down: tuple = tuple(lt.PAPER_M_INCLINED_DOWN)
    # The seed's sentence on the planar field breaks off at "The external magnetic field";
    # 0.04 T along +y is DESIGN.md's assumption, borrowed from the cylinder study (S6).
    s4_field: float = 0.04  # T, along +y (assumed)
    s4_right_ux: float = 3.95e-3  # m, "x-direction on the right side", 8.2 % of the width
    s4_top_uy: float = 2.77e-3  # m, "y direction on the top edge"
    s4_nx: int = 6
    s4_ny: int = 6
    s5_field_max: float = 0.08  # T, the range of Fig. 7 (read off the figure)
    mechanical_strain: float = 0.2  # top edge +20 % of the height
    mechanical_poisson_ratio: float = -1.0  # S1, S2 at 20 %
    s2_n: int = 10


PAPER = PaperValues()

#: |M| of the paper's magnetized ribs, A/m (2e6).
PAPER_MAGNETIZATION_MAGNITUDE = float(np.linalg.norm(PAPER.magnetization_inclined_up))

#: The paper's Eq. 13 stiffness target (C1111*, C2222*, C1122*), Pa.
PAPER_STIFFNESS_TARGET = (0.1e9, 0.1e9, -0.05e9)

#: The paper's S3 result: radius +20 % at 20 % axial strain.
PAPER_S3 = {"radius_change_percent": 20.0, "axial_strain_percent": 20.0, "poisson_ratio": -1.0}
#: The paper's S6 result (homogenised shell): +1.1 mm radial (14.4 %), +5.8 % axial.
PAPER_S6 = {"radius_change_mm": 1.1, "radius_change_percent": 14.4, "axial_change_percent": 5.8,
            "field": 0.04}

#: The weak "air" of the paper's homogenised S6 shell (mu, K), Pa: it fills the voids.
AIR_MATERIAL = {"shear_modulus": 3.0e5, "bulk_modulus": 3.0e2}


def paper_material() -> rm.Material:
    """The paper's soft material: mu = 3e5 Pa, K = 3e8 Pa."""
    return rm.Material(shear_modulus=PAPER.shear_modulus, bulk_modulus=PAPER.bulk_modulus)
