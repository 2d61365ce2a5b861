"""Continuum finite-strain hard-magnetic FEM (independent check of the rod model).

Total-Lagrangian, W0 = mu/2 (J^-2/3 I1 - 3) + K/2 (J - 1)^2 - F M . B on 27-node hexahedra
with a statically condensed discontinuous linear pressure (Q2/P1-disc; Q1/P0 also available),
Newton-Raphson with load stepping, structured box / extruded meshes, body-fitted gmsh
quadrilateral meshes of lattices (extruded), VTU output.
SI units throughout (m, Pa, A/m, T, N).
"""

from .assembly import SparsityPattern, sparsity_pattern
from .boundary import Dirichlet, clamp, dirichlet_arrays, traction_load
from .cantilever import CantileverResult, face_kinematics, solve_cantilever
from .element import FORMULATIONS, element_response, n_pressure_modes
from .gmsh_mesh import (
    QuadMesh,
    body_fitted_mesh,
    extrude_quads,
    lattice_quads,
    polygon_quads,
    reentrant_corners,
)
from .material import (
    NeoHookeanMagnet,
    energy_density,
    first_piola,
    material_tangent,
    poisson_ratio_from_shear_bulk,
    youngs_modulus_from_shear_bulk,
)
from .mesh import HexMesh, box_mesh, mesh_extruded_quads, mesh_polygon_voxels, write_vtu
from .shape import ReferenceHex, reference_hex
from .solver import AssemblyError, FEMProblem, FEMResult, SolverOptions, solve_static

__all__ = [
    "AssemblyError",
    "CantileverResult",
    "Dirichlet",
    "FEMProblem",
    "FEMResult",
    "FORMULATIONS",
    "HexMesh",
    "NeoHookeanMagnet",
    "QuadMesh",
    "ReferenceHex",
    "SolverOptions",
    "SparsityPattern",
    "body_fitted_mesh",
    "box_mesh",
    "clamp",
    "dirichlet_arrays",
    "element_response",
    "energy_density",
    "extrude_quads",
    "face_kinematics",
    "first_piola",
    "lattice_quads",
    "material_tangent",
    "mesh_extruded_quads",
    "mesh_polygon_voxels",
    "n_pressure_modes",
    "poisson_ratio_from_shear_bulk",
    "polygon_quads",
    "reentrant_corners",
    "reference_hex",
    "solve_cantilever",
    "solve_static",
    "sparsity_pattern",
    "traction_load",
    "write_vtu",
    "youngs_modulus_from_shear_bulk",
]
