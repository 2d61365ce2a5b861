"""Export of results for ParaView: VTU files of one state and PVD series of load steps or paths.

One VTU file holds the network as line cells (one per element) on the **reference** node
positions, so that ParaView's *Warp By Vector* with the ``displacement`` field (scale 1)
deforms it exactly once (``points="deformed"`` writes the current positions instead, with
the same fields). Every array is in SI units; vectors are in global components unless they
are named ``..._material`` or are the named material-frame scalars below.

Point data (per node)
    ``displacement`` (3) m, ``position`` (3) m (current), ``reference_position`` (3) m,
    ``rotation_vector`` (3) rad (log of the node rotation R).

Cell data (per element; midpoint triads ``d1`` along the rod, ``d2``, ``d3``)
    ``d1``, ``d2``, ``d3`` (3) current directors; ``d1_reference`` ... ``d3_reference``;
    ``magnetization`` (3) A/m, current (the material magnetization carried by the triad) and
    ``magnetization_reference`` (3) A/m; ``magnetization_material`` (3) A/m (M_1, M_2, M_3);
    strains relative to the reference state, named: ``axial_strain``, ``shear_strain_2``,
    ``shear_strain_3`` (dimensionless), ``twist``, ``curvature_2``, ``curvature_3`` (1/m);
    ``strain`` (6) the raw measures (Gamma_1..3, kappa_1..3 in 1/m); internal forces in the
    material frame, named: ``axial_force``, ``shear_force_2``, ``shear_force_3`` (N),
    ``torque``, ``bending_moment_2``, ``bending_moment_3`` (N m), and in global components
    ``force`` (3) N, ``moment`` (3) N m; ``rod`` (int, the rod id), ``rigid_end_zone`` (int
    0/1); ``rib_kind`` (int code) when the caller gives one kind per rod (strings are coded
    0, 1, ... in sorted order; the legend is field data ``rib_kind:<name>``).

Field data: ``load_factor`` (and ``arc_length`` for a path point).

Series (:func:`write_pvd`, :func:`write_history`, :func:`write_path`): ``NAME.pvd`` beside a
folder ``NAME/`` with one VTU per frame (``NAME_0000.vtu``, ...); the PVD's ``timestep`` is the
load factor of each load step, or the arc length along a path (which increases through limit
points, where the load factor turns back). Open the ``.pvd`` in ParaView and play it.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .so3 import log_so3_many

__all__ = ["write_vtu", "state_mesh", "write_pvd", "write_history", "write_path",
           "STRAIN_NAMES", "FORCE_NAMES"]

#: Cell-data names of the six strain changes (material frame), in the order of the measures.
STRAIN_NAMES = ("axial_strain", "shear_strain_2", "shear_strain_3", "twist", "curvature_2",
                "curvature_3")
#: Cell-data names of the six stress resultants (material frame).
FORCE_NAMES = ("axial_force", "shear_force_2", "shear_force_3", "torque", "bending_moment_2",
               "bending_moment_3")


def _rib_kinds(rib_kinds, n_rods: int, rod_index: np.ndarray):
    """(codes per element, legend {name: code} or None)."""
    kinds = np.asarray(rib_kinds)
    if kinds.shape != (n_rods,):
        raise ValueError(f"rib_kinds must give one kind per rod ({n_rods} rods), got shape "
                         f"{kinds.shape}")
    if kinds.dtype.kind in "iu":
        return kinds.astype(np.int64)[rod_index], None
    if kinds.dtype.kind in "US":
        names = sorted(set(kinds.tolist()))
        legend = {str(n): i for i, n in enumerate(names)}
        codes = np.array([legend[str(k)] for k in kinds.tolist()], dtype=np.int64)
        return codes[rod_index], legend
    raise TypeError(f"rib_kinds must be integers or strings, got dtype {kinds.dtype}")


def state_mesh(system, x, R, *, load_factor: float = 0.0, rib_kinds=None,
               points: str = "reference", field_data=None):
    """The ``meshio.Mesh`` of one state (fields in the module docstring).

    system : rodmag.System; x : (n_nodes, 3) m; R : (n_nodes, 3, 3); rib_kinds : (n_rods,)
    int or str, optional; points : ``"reference"`` (default) or ``"deformed"``.
    """
    import meshio  # lazy: a heavy third-party package; import rodmag loads only numpy/scipy/numba

    from .element import element_strains, midpoint_triads, stress_resultants

    if points not in ("reference", "deformed"):
        raise ValueError(f"points must be 'reference' or 'deformed', got {points!r}")
    x = np.asarray(x, dtype=float)
    R = np.asarray(R, dtype=float)
    net, el = system.network, system.elements
    X0 = system.X0
    if x.shape != X0.shape or R.shape != (X0.shape[0], 3, 3):
        raise ValueError(f"state of shape {x.shape}, {R.shape} does not match the network "
                         f"of {X0.shape[0]} nodes")
    rot = log_so3_many(R)
    s = element_strains(el, x, R)
    ds, n_mat, m_mat = stress_resultants(el, s)
    T = midpoint_triads(el, R)
    T0 = midpoint_triads(el, np.broadcast_to(np.eye(3), R.shape))
    area = np.array([r.section.area for r in net.rods])[el.rod_index]
    M_mat = el.carried_magnetic_moment.copy()
    M_mat[:, 0] += el.axial_magnetic_moment
    M_mat /= area[:, None]
    cells = {
        "d1": T[:, :, 0], "d2": T[:, :, 1], "d3": T[:, :, 2],
        "d1_reference": T0[:, :, 0], "d2_reference": T0[:, :, 1], "d3_reference": T0[:, :, 2],
        "magnetization": np.einsum("eij,ej->ei", T, M_mat),
        "magnetization_reference": np.einsum("eij,ej->ei", T0, M_mat),
        "magnetization_material": M_mat,
        "strain": s,
        "force": np.einsum("eij,ej->ei", T, n_mat),
        "moment": np.einsum("eij,ej->ei", T, m_mat),
        "rod": el.rod_index.astype(np.int64),
        "rigid_end_zone": net._rigid.array.astype(np.int64),
    }
    for k, name in enumerate(STRAIN_NAMES):
        cells[name] = ds[:, k].copy()
    for k, name in enumerate(FORCE_NAMES):
        cells[name] = (n_mat if k < 3 else m_mat)[:, k % 3].copy()
    fdata = {"load_factor": np.array([float(load_factor)])}
    if rib_kinds is not None:
        codes, legend = _rib_kinds(rib_kinds, len(net.rods), el.rod_index)
        cells["rib_kind"] = codes
        for name, code in (legend or {}).items():
            fdata[f"rib_kind:{name}"] = np.array([code])
    for key, value in (field_data or {}).items():
        fdata[key] = np.atleast_1d(np.asarray(value, dtype=float))
    return meshio.Mesh(
        points=(X0 if points == "reference" else x).copy(),
        cells=[("line", el.connectivity.astype(np.int64))],
        point_data={"displacement": x - X0, "position": x.copy(),
                    "reference_position": X0.copy(), "rotation_vector": rot},
        cell_data={k: [np.ascontiguousarray(v)] for k, v in cells.items()},
        field_data=fdata,
    )


def _write_mesh(path: Path, mesh) -> None:
    """meshio's VTU writer drops field data: write it as a ``<FieldData>`` block (ascii
    Float64 arrays; VTK, ParaView and meshio's reader take it)."""
    import meshio

    meshio.write(path, mesh)
    if not mesh.field_data:
        return
    arrays = "".join(
        f'<DataArray type="Float64" Name={quoteattr(name)} NumberOfTuples="{np.size(v)}" '
        f'format="ascii">{" ".join(repr(float(a)) for a in np.ravel(v))}</DataArray>'
        for name, v in mesh.field_data.items())
    text = path.read_text(encoding="utf-8")
    tag = "<UnstructuredGrid>"
    if tag not in text:  # pragma: no cover - meshio's writer always writes this tag
        return
    path.write_text(text.replace(tag, f"{tag}\n<FieldData>{arrays}</FieldData>", 1),
                    encoding="utf-8")


def _vtu_path(path) -> Path:
    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"VTU output needs a .vtu file name, got {str(path)!r}")
    return path


def write_vtu(result, path, *, rib_kinds=None, points: str = "reference") -> Path:
    """Write a SolveResult's state to ``path`` (.vtu); fields in the module docstring.

    ``rib_kinds``: optional (n_rods,) int or str, the kind of each rod (e.g. "horizontal",
    "inclined"); ``points``: ``"reference"`` (default: warp by ``displacement``) or
    ``"deformed"``. Returns the path.
    """
    path = _vtu_path(path)
    mesh = state_mesh(result.system, result.state.x, result.state.R,
                      load_factor=result.load_factor, rib_kinds=rib_kinds, points=points)
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_mesh(path, mesh)
    return path


def write_pvd(path, system, frames, *, rib_kinds=None, points: str = "reference") -> Path:
    """Write a series: ``path`` (.pvd) and one VTU per frame in the folder ``path.stem``.

    frames : iterable of ``(time, x (n_nodes, 3), R (n_nodes, 3, 3), field_data dict)``; the
    time is the PVD ``timestep`` (increasing). Returns the .pvd path.
    """
    path = Path(path)
    if path.suffix != ".pvd":
        raise ValueError(f"a series needs a .pvd file name, got {str(path)!r}")
    folder = path.with_suffix("")
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for i, (time, x, R, data) in enumerate(frames):
        data = dict(data)
        lam = data.pop("load_factor", time)
        mesh = state_mesh(system, x, R, load_factor=lam, rib_kinds=rib_kinds, points=points,
                          field_data=data)
        name = f"{path.stem}_{i:04d}.vtu"
        _write_mesh(folder / name, mesh)
        entries.append((float(time), f"{folder.name}/{name}"))
    if not entries:
        raise ValueError("a series needs at least one frame")
    times = [t for t, _ in entries]
    if np.any(np.diff(times) < 0):
        raise ValueError(f"series times must not decrease, got {times}")
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    lines += [f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>'
              for t, f in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def write_history(result, path, *, rib_kinds=None, points: str = "reference") -> Path:
    """The load steps of a SolveResult as a PVD series (timestep = load factor).

    Uses ``result.history`` (``solve(..., history=True)``), else ``result.milestones``, else
    the final state alone.
    """
    frames = result.history or result.milestones or [
        (result.load_factor, result.state.x, result.state.R)]
    return write_pvd(path, result.system, ((lam, x, R, {}) for lam, x, R in frames),
                     rib_kinds=rib_kinds, points=points)


def write_path(path_result, path, *, rib_kinds=None, points: str = "reference") -> Path:
    """An arc-length path (:func:`rodmag.follow_path`) as a PVD series: timestep = arc length,
    field data ``load_factor`` and ``arc_length`` in every frame."""
    pr = path_result
    frames = ((float(s), x, R, {"load_factor": float(lam), "arc_length": float(s)})
              for s, lam, x, R in zip(pr.arc_lengths, pr.load_factors, pr.positions,
                                      pr.rotations))
    return write_pvd(path, pr.system, frames, rib_kinds=rib_kinds, points=points)
