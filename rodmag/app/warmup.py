"""First-run honesty: say when numba compiles, and keep compilation out of the solve times.

The engine's kernels are numba functions with ``cache=True``: the first run on a machine (or
after an upgrade that changes a kernel's source file) compiles them, which takes tens of
seconds; later runs load them from the cache in well under a second. :func:`warm_up` solves
a tiny magnetic cantilever before the real work so that no reported solve time includes
compilation, and, when :func:`kernel_cache_state` finds the cache cold, first prints
``compiling kernels (first run only)`` to stderr. After warming it reports the time spent,
apart from the solve times, whenever it was noticeable.

Two cores compile at once. numba compiles one function at a time, on one core. On a cold
cache with a second core idle (``_SIDE_BY_SIDE_IDLE`` cores beyond the load average),
:func:`warm_up` therefore compiles the 3D kernels in a worker process
(``python -m rodmag.app.warmup elements``, :data:`WORKER_PARTS`) while this process
compiles everything a planar solve needs (:data:`HERE_PART`); the worker writes its kernels
into the shared numba cache and the tiny solves then load them. The two parts share
``System.apply``'s kernel, the rigid-body check's and the generic block solve (the planar
position relaxation's): the worker compiles them first, while this process compiles the
factorisation, and this process then loads them. A worker that fails
or exceeds :data:`PART_TIMEOUT` is stopped and this process compiles what is missing itself,
as it does on a busy machine or with one core.

``rodmag demo`` solves planar models only (S4 and a cantilever bending in its plane), and
warms up with ``planar_only``: the worker then compiles the factorisation's kernels, for
the tangent's blocks of 3 and the position relaxation's blocks of 2
(:data:`PLANAR_WORKER_PARTS`; without the backward-error check, which only a solve with a
negative pivot runs), while this process compiles the planar System's (its rigid-body
check, patterns, element kernels and state update). Neither part loads a kernel of the
other. The 3D
kernels are then compiled at the first full warm-up (``rodmag cantilever``, ``solve``, or
``warm_up()``), which finds them missing (:data:`MARKERS`) and says so. (``sweep``
compiles in each worker's own warm-up; ``design`` and ``validate`` compile at their first
3D solves, and a SolveResult's ``compile_time`` holds that time.)

How "cold" is decided (simple and checkable): every cached numba dispatcher of the engine
modules has an index file in numba's cache folder (``<module>.<function>-<line>.py311.nbi``,
beside the source in ``__pycache__`` or under ``NUMBA_CACHE_DIR``). The cache is *cold* when
no engine kernel has an index, when an index is older than its source file (numba would
recompile it), or when a marker kernel of the part asked for has none (:data:`MARKERS`: the
3D part after a planar-only warm-up). Other kernels a plain solve never uses have no index
and are not counted; a stale index is deleted when warming up, so that a kernel the warm-up
does not run (after an upgrade, say) does not leave the cache looking cold for ever.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ENGINE_MODULES", "CacheState", "kernel_cache_state", "warm_up",
           "NOTICE_SECONDS", "PARTS", "WORKER_PARTS", "HERE_PART", "PLANAR_WORKER_PARTS",
           "MARKERS", "PART_TIMEOUT"]

#: The engine modules always inspected; every other loaded ``rodmag.*`` engine module
#: (not ``rodmag.app``) is inspected too, so a new kernel module is never missed.
ENGINE_MODULES = ("rodmag.so3", "rodmag._linalg", "rodmag.element", "rodmag.assembly",
                  "rodmag.system", "rodmag.linsolve", "rodmag.planar", "rodmag._blockldl")


def _engine_modules() -> list[str]:
    import rodmag  # noqa: F401 - loads the engine modules

    loaded = [m for m in list(sys.modules) if m.startswith("rodmag.")
              and not m.startswith("rodmag.app")]
    return sorted(set(ENGINE_MODULES) | set(loaded))

#: A warm-up longer than this (s) is reported on stderr even when the cache looked warm.
NOTICE_SECONDS = 1.0


@dataclass(frozen=True)
class CacheState:
    """What the numba cache holds for the engine kernels.

    kernels : number of cached (``cache=True``) dispatchers found.
    indexed : how many of them have an up-to-date index file.
    stale : how many have an index older than their source file.
    folder : the cache folder (of the first kernel), or None.
    jit_disabled : ``NUMBA_DISABLE_JIT`` is set: nothing compiles.
    stale_files : the stale index files; stale_sources : their kernels' source files.
    missing : how many marker kernels asked for (``kernel_cache_state(markers)``) have no
    index: a part of the engine that was never compiled.
    """

    kernels: int
    indexed: int
    stale: int
    folder: Path | None
    jit_disabled: bool = False
    stale_files: tuple = ()
    stale_sources: tuple = ()
    missing: int = 0

    @property
    def cold(self) -> bool:
        """True when a solve now would compile (see the module docstring)."""
        if self.jit_disabled or self.kernels == 0:
            return False
        return self.indexed == 0 or self.stale > 0 or self.missing > 0


def _dispatchers():
    import importlib

    from numba.core.registry import CPUDispatcher

    for name in _engine_modules():
        try:
            mod = importlib.import_module(name)
        except ImportError:  # pragma: no cover - a module the engine no longer has
            continue
        for obj in vars(mod).values():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == name and obj._cache:
                yield mod, obj


def kernel_cache_state(markers=()) -> CacheState:
    """Inspect numba's cache for the engine kernels (no compilation; see the docstring).
    ``markers``: kernels ("module.function", e.g. :data:`MARKERS` of a part) whose missing
    index makes the cache cold: a part never compiled, while others were."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return CacheState(0, 0, 0, None, jit_disabled=True)
    kernels = indexed = missing = 0
    stale = []
    folder = None
    for mod, disp in _dispatchers():
        kernels += 1
        try:
            index = Path(disp._cache._cache_file._index_path)  # numba's own locator
        except AttributeError:  # pragma: no cover - a numba without this layout
            continue
        folder = folder or index.parent
        if not index.exists():
            missing += f"{mod.__name__}.{disp.py_func.__name__}" in markers
            continue
        if index.stat().st_mtime < Path(mod.__file__).stat().st_mtime:
            stale.append((index, mod.__file__))
        else:
            indexed += 1
    return CacheState(kernels, indexed, len(stale), folder,
                      stale_files=tuple(i for i, _ in stale),
                      stale_sources=tuple(f for _, f in stale), missing=missing)


def _forget_stale(state: CacheState) -> None:
    """Delete the stale index files (kernels of an older source, say after an upgrade:
    numba would recompile them anyway). A kernel the warm-up does not run would otherwise
    keep its stale index, and every later run would find the cache cold again."""
    for index, source in zip(state.stale_files, state.stale_sources, strict=True):
        try:
            # still stale now (another first run may have just rewritten it)
            if index.stat().st_mtime < Path(source).stat().st_mtime:
                index.unlink()
        except OSError:  # not ours to delete, or gone: the check after warming says so
            pass


def _tiny_cantilever(planar: bool):
    """A 4-element magnetic cantilever along x in the field (0, 0.01, 0) T; ``planar`` fixes
    every node's out-of-plane DOFs (z, rx, ry), as a planar lattice does."""
    import rodmag as rm

    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=1e-6, I2=1e-13, I3=1e-13, J=2e-13)
    c = rm.cantilever(1e-2, sec, mat, elements=4, magnetization=[1e5, 0, 0])
    if planar:
        c.network.fix(list(range(c.network.n_nodes)), "z", "rx", "ry")
    return c.network, rm.UniformField([0.0, 0.01, 0.0])


def _tiny_solve(planar_only: bool = False) -> None:
    """A 4-element magnetic cantilever in 3D (unless ``planar_only``) and a planar one: the
    kernels of a solve (a result's rotations, strains and triads are numpy)."""
    import rodmag as rm

    for planar in (True,) if planar_only else (False, True):
        rm.solve(*_tiny_cantilever(planar))


def _compile_elements() -> None:
    """The 3D kernels (the element kernel and the positions-only one, the node-blocked
    generic solve), called as a System and its solves call them (the same argument types)
    but without building one: the System's own kernels are the planar part's, so this part
    repeats none of them. ``System.apply``'s kernel, the rigid-body check's and the generic
    block solve (a planar solve's position relaxation uses it) come first: the planar part
    (:func:`_compile_planar`) needs them once its factorisation kernels are compiled, and
    then loads them from the cache. (The strains, midpoint triads and rotation vectors of
    networks, results and exports are numpy: ``rodmag.element.relative_motion_many``.)"""
    import numpy as np

    from rodmag.element import evaluate_elements, evaluate_positions

    network, field = _tiny_cantilever(False)
    el = network._shared_element_arrays("continuum")
    n_el = el.connectivity.shape[0]
    x = network.reference_positions.copy()  # System.initial_state
    R = np.broadcast_to(np.eye(3), (x.shape[0], 3, 3)).copy()
    # the planar part needs these after its factorisation
    _compile_state_and_checks(x, el.connectivity)
    _compile_generic_block_solve()
    B, dB, d2B = field.evaluate(np.zeros((1, 3)))
    evaluate_elements(el, x, R, B, dB, d2B, 1.0, np.empty((n_el, 12)),
                      np.empty((n_el, 12, 12)), np.empty((n_el, 2)), parallel=False,
                      strains=np.empty((n_el, 6)), ke_dofs=np.arange(12))
    evaluate_positions(el, x, R, B[0], 1.0)


def _compile_state_and_checks(x, conn) -> None:
    """``System.apply``'s kernel (the rotation updates) and the rigid-body check's
    (``System._check_rigid_body_modes``, ``_constraint_rows``), with the argument types a
    System passes, without building one: x (n, 3) float node positions, conn (n_el, 2)
    int64 element ends."""
    import numpy as np

    from rodmag.system import _affine_points, _apply_increment, _components

    x = np.ascontiguousarray(x, dtype=float)
    # the rigid-body check first: a System needs it when built, the update only later
    _components(x.shape[0], np.ascontiguousarray(conn[:, 0], dtype=np.int64),
                np.ascontiguousarray(conn[:, 1], dtype=np.int64))
    _affine_points(x, np.arange(x.shape[0]), 1e-12)
    R = np.broadcast_to(np.eye(3), (x.shape[0], 3, 3)).copy()
    _apply_increment(x, R, np.zeros(6 * x.shape[0]), 1.0, np.empty_like(x), np.empty_like(R))


def _compile_planar_factorisation() -> None:
    """The worker's part of a planar-only warm-up (beside :func:`_compile_planar_system`):
    the analysis and the factorisation for blocks of 3 on an SPD matrix (the planar
    tangent's), then the position relaxation's blocks of 2 (their factorisation and the
    generic solve); not the backward-error check, which only a solve with a negative pivot
    runs (it compiles at its first use). Linear algebra on plain matrices: it loads nothing
    the other part compiles."""
    _compile_factorisation(indefinite=False)
    _compile_generic_block_solve(2, numeric=True)


def _compile_generic_block_solve(b: int = 2, numeric: bool = False) -> None:
    """The node-blocked solve for block sizes without an unrolled one (b = 2: the planar
    position relaxation's), on one dense SPD diagonal block factor with the argument types
    of a ``BlockAnalysis``, without running the analysis's own kernels; ``numeric``: first
    that block's factorisation by the kernel for blocks of 2 (``_block_numeric_2``; b must
    be 2)."""
    import numpy as np

    from rodmag._blockldl import _block_numeric_2, _block_solve_any

    if numeric and b != 2:
        raise ValueError(f"the unrolled factorisation compiled here is for b = 2, got b = {b}")

    Lp = np.zeros(2, np.int64)  # one group, no block below the diagonal
    Li = np.empty(0, np.int32)
    V = np.tril(np.full((b, b), 0.25), -1).ravel()  # a unit lower factor
    D = np.full(b, 4.0)
    if numeric:
        # K = [[4, 1], [1, 4]] as CSR data, every entry's place in the diagonal block
        data = np.array([4.0, 1.0, 1.0, 4.0])
        _block_numeric_2(Lp, np.zeros(2, np.int64), np.empty(0, np.int32),
                         np.arange(4, dtype=np.int64), data, np.empty(0, np.int64), 1e-14,
                         V, D)
    _block_solve_any(b, Lp, Li, V, D, np.arange(b, dtype=np.int64), np.ones(b), np.empty(b))


def _compile_factorisation(indefinite: bool = True) -> None:
    """The factorisation's kernels (analysis, the node-blocked LDL^T and solve for blocks of 3,
    which 3D tangents use too) on a small SPD matrix with 3 rows a node and the index types
    of a System's tangents (int32 CSR), and nothing else; with ``indefinite``, then on that
    matrix shifted to be indefinite, whose solve is checked (the backward-error check's
    kernels; an SPD one's is not checked)."""
    import numpy as np
    import scipy.sparse as sp

    from rodmag.linsolve import factorize

    chain = 4.0 * np.eye(4) + np.eye(4, k=1) + np.eye(4, k=-1)
    K = sp.csr_matrix(np.kron(chain, np.ones((3, 3)) + 3.0 * np.eye(3)))
    K.sort_indices()
    b = np.ones(K.shape[0])
    factorize(K).solve(b)
    if indefinite:  # K - 20 I (eigenvalues 7.1 to 33.7): its solve checked
        K.data -= 20.0 * (K.indices == np.repeat(np.arange(K.shape[0]), np.diff(K.indptr)))
        factorize(K).solve(b)


def _compile_planar() -> None:
    """Everything a planar solve needs (assembly, factorisation, the relaxation, ...). The
    factorisation first: by its end the 3D part (:func:`_compile_elements`) has cached the
    rigid-body check's kernels, which every System needs when built, so they are loaded, not
    compiled twice."""
    import rodmag as rm

    _compile_factorisation()
    rm.solve(*_tiny_cantilever(True))


def _compile_planar_system() -> None:
    """The planar System's own kernels, called as the solver calls them on the tiny planar
    cantilever: its build (the rigid-body check, patterns), the planar element and positions
    kernels with their assembly, the state update; not the factorisation
    (:func:`_compile_planar_factorisation`, the worker's part of a planar-only warm-up)."""
    import numpy as np

    from rodmag.system import System

    S = System(*_tiny_cantilever(True))
    state = S.initial_state()
    S._evaluate(state, 1.0)
    S.position_terms(state, 1.0)
    state = S.apply(state, S.expand(np.full(S.n_free, 1e-6), 0.0))
    S._evaluate(state, 1.0)


#: Idle cores needed to compile side by side (:func:`_idle_cores`): the worker repeats some
#: work (its interpreter, imports and numba's start, the small shared kernels when it is
#: late), which only pays when it gets a core of its own.
_SIDE_BY_SIDE_IDLE = 1.5


def _cpu_times():
    """(idle, total) jiffies of all CPUs from /proc/stat (Linux), or None."""
    try:
        with open("/proc/stat") as f:
            fields = [float(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return fields[3] + (fields[4] if len(fields) > 4 else 0.0), sum(fields)


def _idle_cores(window: float = 0.25) -> float:
    """Cores idle now: the idle share of all CPUs over ``window`` s (/proc/stat) times the
    cores; elsewhere cores minus the 1-minute load average, or the cores alone. (The load
    average lags by a minute: right after ``pip install`` it still counts the install.)"""
    cores = float(os.cpu_count() or 1)
    first = _cpu_times()
    if first is not None:
        time.sleep(window)
        second = _cpu_times()
        if second is not None and second[1] > first[1]:
            return cores * (second[0] - first[0]) / (second[1] - first[1])
    try:
        return cores - os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average on this platform
        return cores


#: The parts compiled side by side on a cold cache (``python -m rodmag.app.warmup PART``
#: runs one in a worker process).
PARTS = {"elements": _compile_elements, "planar": _compile_planar,
         "planar-factorisation": _compile_planar_factorisation}
#: The parts :func:`warm_up` compiles in worker processes, and the one it compiles itself
#: meanwhile (no second interpreter to start and no kernels to load back for it).
WORKER_PARTS = ("elements",)
HERE_PART = "planar"
#: A planar-only warm-up (``warm_up(planar_only=True)``): the worker compiles the
#: factorisation's kernels while this process compiles the planar System's.
PLANAR_WORKER_PARTS = ("planar-factorisation",)
#: Kernels whose missing index makes the cache cold for a warm-up of each kind: the 3D ones
#: are compiled only by a full warm-up (or a 3D solve), not by a planar-only one. Element
#: kernels only: every solve runs them, whatever the linear-solver backend
#: (``RODMAG_LINSOLVE=superlu`` never runs the LDL^T kernels).
MARKERS = {"planar": ("rodmag.planar._planar_range",),
           "3d": ("rodmag.element._assemble_range", "rodmag.element._position_range")}
#: Seconds a compile worker may take before it is stopped (this process then compiles).
PART_TIMEOUT = 600.0


def _compile_side_by_side(parts=WORKER_PARTS, timeout: float = PART_TIMEOUT,
                          here=None) -> bool:
    """Run each of ``parts`` in a worker process at once, and ``here()`` (if given) in this
    process meanwhile; True when all the workers and ``here`` succeeded. An exception of
    ``here`` is not raised: the workers still finish, and what ``here`` did not compile the
    tiny solves compile (and raise, if the failure is real).

    The workers import this very package: they run in its parent folder, which ``-m`` puts
    first on ``sys.path``, and which also leads their PYTHONPATH. (Run from the caller's
    folder, ``-m`` would import whatever ``rodmag`` lies there first: in a source checkout
    after ``pip install .``, the checkout's copy, whose numba cache is another folder, so
    the workers' compile was lost; in any other folder, foreign code.) They share this
    process's numba cache: the environment is passed on, with a relative
    ``NUMBA_CACHE_DIR`` and relative PYTHONPATH entries made absolute (from the workers'
    folder they would name other folders)."""
    import rodmag

    env = dict(os.environ)
    root = str(Path(rodmag.__file__).resolve().parents[1])
    if env.get("NUMBA_CACHE_DIR"):
        env["NUMBA_CACHE_DIR"] = os.path.abspath(env["NUMBA_CACHE_DIR"])
    paths = env["PYTHONPATH"].split(os.pathsep) if env.get("PYTHONPATH") else []
    env["PYTHONPATH"] = os.pathsep.join([root] + [os.path.abspath(p) for p in paths])
    procs = []
    try:
        try:
            for part in parts:
                procs.append(subprocess.Popen(
                    [sys.executable, "-m", "rodmag.app.warmup", part], env=env, cwd=root,
                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL))
        except OSError:  # no process could be started: this process compiles their parts
            ok = False
        else:
            ok = True
        deadline = time.monotonic() + timeout
        if here is not None:
            try:
                here()
            except Exception:  # noqa: BLE001 - the tiny solves redo it, and raise
                ok = False
        for proc in procs:
            try:
                ok &= proc.wait(timeout=max(0.0, deadline - time.monotonic())) == 0
            except subprocess.TimeoutExpired:
                ok = False
        return ok
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def warm_up(stream=None, *, quiet: bool = False, planar_only: bool = False) -> float:
    """Load (or compile) the engine kernels before any timed solve; returns the seconds spent.

    When the cache is cold, ``compiling kernels (first run only) ...`` is printed to
    ``stream`` (default stderr) *before* compiling, then ``kernels compiled in X s (not
    included in the solve times)``. A warm cache prints nothing unless loading took longer
    than :data:`NOTICE_SECONDS`. If the cache is still cold after compiling (its folder is
    not writable), the message says every run will compile. ``quiet`` prints nothing.
    ``planar_only`` loads or compiles only what planar solves need (``rodmag demo``): the
    factorisation's kernels in a worker while this process compiles the planar System's;
    the 3D kernels then compile at the first warm-up without it, which finds them missing
    (:data:`MARKERS`) and says so.
    """
    stream = sys.stderr if stream is None else stream
    markers = MARKERS["planar"] + (() if planar_only else MARKERS["3d"])
    state = kernel_cache_state(markers)
    say = (lambda text: None) if quiet else (lambda text: print(text, file=stream, flush=True))
    if state.cold:
        say("compiling kernels (first run only) ...")
        _forget_stale(state)
    t0 = time.perf_counter()
    if state.cold and _idle_cores() >= _SIDE_BY_SIDE_IDLE:
        # what a failed worker missed, the tiny solves compile here
        if planar_only:
            _compile_side_by_side(PLANAR_WORKER_PARTS, here=_compile_planar_system)
        else:
            _compile_side_by_side(WORKER_PARTS, here=PARTS[HERE_PART])
    _tiny_solve(planar_only)
    spent = time.perf_counter() - t0
    if state.cold:
        after = kernel_cache_state(markers)
        if after.cold:
            say(f"kernels compiled in {spent:.1f} s (not included in the solve times); the "
                f"numba cache {str(after.folder)!r} could not be written, so every run "
                "compiles (set NUMBA_CACHE_DIR to a writable folder)")
        else:
            say(f"kernels compiled in {spent:.1f} s (not included in the solve times; cached "
                f"in {str(after.folder)!r})")
    elif spent > NOTICE_SECONDS:
        say(f"kernels loaded in {spent:.1f} s (not included in the solve times)")
    return spent


if __name__ == "__main__":  # a compile worker of _compile_side_by_side: one part of PARTS
    if len(sys.argv) != 2 or sys.argv[1] not in PARTS:
        sys.exit(f"usage: python -m rodmag.app.warmup {{{','.join(PARTS)}}}")
    PARTS[sys.argv[1]]()
