"""Verification floor: the continuum FEM, closed forms, the paper's numbers and studies, the report.

Imports the geometry (:mod:`lattices`) and the engine (:mod:`rodmag`) below it, never the
application (:mod:`rodmag.app`). Modules:

* :mod:`validation.paper` -- the seed paper's numbers and materials, in one place;
* :mod:`validation.references` and :mod:`validation.elastica` -- closed forms;
* :mod:`validation.convergence` -- Richardson extrapolation and observed rates;
* :mod:`validation.fem` -- the independent continuum FEM;
* :mod:`validation.planar`, :mod:`validation.cylinder`, :mod:`validation.s7`,
  :mod:`validation.unit_cell` -- the paper's studies and the rod-versus-continuum comparisons;
* :mod:`validation.plotting` -- their pictures; :mod:`validation.report` -- the report.
"""

from .paper import PAPER, paper_material
from .planar import (
    calibrate_width,
    mechanical_study,
    poisson_limit,
    s1_unit_cell,
    s2_array,
    s4_magnetic,
    s4_width_scan,
    s5_field_sweep,
)
from .references import gibson_ashby_poisson_ratios

__all__ = [
    "PAPER", "paper_material", "mechanical_study", "s1_unit_cell", "s2_array", "s4_magnetic",
    "s5_field_sweep", "s4_width_scan", "calibrate_width", "poisson_limit",
    "gibson_ashby_poisson_ratios",
]
