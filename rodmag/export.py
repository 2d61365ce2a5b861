"""Export of results: VTU files of the deformed network for ParaView (via meshio)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_vtu"]


def write_vtu(result, path) -> Path:
    """Write a SolveResult to ``path`` (.vtu): line cells, one per element.

    Point data: ``displacement`` (m), ``rotation_vector`` (rad). Cell data: ``strain``
    (6 components, Gamma and kappa), ``force`` (N) and ``moment`` (N m) in global
    components, ``rod`` (the rod id of each element).
    """
    import meshio  # lazy: a heavy third-party package; import rodmag loads only numpy/scipy/numba

    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"VTU output needs a .vtu file name, got {str(path)!r}")
    net = result.network
    elements = result.system.elements
    conn = elements.connectivity
    rot = np.array([result.rotation_vector(i) for i in range(net.n_nodes)])
    forces = result.internal_forces()
    mesh = meshio.Mesh(
        points=result.positions,
        cells=[("line", conn.astype(np.int64))],
        point_data={"displacement": result.displacements, "rotation_vector": rot},
        cell_data={
            "strain": [result.element_strains()],
            "force": [forces["force"]],
            "moment": [forces["moment"]],
            "rod": [elements.rod_index],
        },
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    meshio.write(path, mesh)
    return path
