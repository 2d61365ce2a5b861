"""Parameter sweeps: run a design evaluator over many points, in parallel, into an SQLite store.

The engine is generic: it knows nothing about lattices. An *evaluator* is a module-level function
``evaluate(params: dict) -> dict`` (picklable by reference, so that worker processes can import
it); a *point* is the dict of parameter values passed to it. For lattice designs the evaluator is
``rodmag.app.designs:evaluate``.

Evaluators by name (the registry)
    A Python caller passes any callable. A *name* (a string, as in a sweep file) must be in the
    registry: the project's lattice evaluator, ``"lattice"`` or
    ``"rodmag.app.designs:evaluate"`` (imported only when used), and whatever was registered
    with :func:`register_evaluator`. Any other ``"module:function"`` path is refused before
    anything is imported -- a sweep file must not be able to run arbitrary code
    (``evaluator = "subprocess:run"``) -- unless the caller passes ``allow_any_evaluator=True``
    (``rodmag sweep --allow-any-evaluator``).

Typical use::

    from rodmag.app.sweep import Parameter, SweepSpec, sweep
    spec = SweepSpec(
        parameters=(Parameter("alpha_deg", values=(50, 60, 70)),
                    Parameter("t", low=0.8e-3, high=1.2e-3, num=3)),
        method="grid", fixed={"nx": 6, "ny": 6})
    result = sweep("rodmag.app.designs:evaluate", spec, store="map.sqlite")
    df = result.to_dataframe(); result.to_parquet("map.parquet")

Sampling methods (:class:`SweepSpec`)
    ``"grid"``: the Cartesian product of every parameter's values (a ``low``/``high`` parameter
    needs ``num``: ``num`` equally spaced values, log-spaced with ``log=True``), in the order of
    the parameters, the last varying fastest. ``"random"``: ``n`` independent uniform samples
    (log-uniform with ``log=True``; uniform over the listed values of a discrete parameter).
    ``"lhs"``: ``n`` Latin-hypercube samples (:class:`scipy.stats.qmc.LatinHypercube`); a
    discrete parameter with k values takes each in ``n / k`` of the points. Both samplers are
    seeded (default seed 0), so that a sweep is reproducible and can be resumed.

Execution (:func:`sweep`)
    Local worker processes by default (:class:`concurrent.futures.ProcessPoolExecutor`, one
    per core, 'forkserver' start method where available, else 'spawn': a fork of a process that
    runs numba threads is unsafe); ``workers=1`` runs serially in this process; with
    ``scheduler="tcp://host:port"`` or ``client=dask.distributed.Client(...)`` the same tasks go
    to a Dask cluster (``client.submit`` and ``as_completed``). Whatever the executor, each point
    runs through :func:`run_point`, which never raises: the sweep goes on whatever a design does.
    The local pool keeps at most two points per worker in flight (one running, one queued
    behind it, so that no worker waits for the next point); when a design kills its worker
    (``os._exit``, a segfault, the out-of-memory killer) the pool breaks, the other points in
    flight are run again one at a time in a fresh single-worker pool, and only the one whose
    worker dies there is 'failed' ("its worker process died"); the rest of the sweep goes on.
    If the evaluator has an attribute ``warm_up`` (a function of no arguments), every process
    calls it once before its first design, outside the timed region (numba kernels load from
    their cache there). Each design in a worker uses one numba thread (``threads_per_worker``).
    As with any 'spawn'/'forkserver' pool, a script that calls :func:`sweep` with workers
    must do so under ``if __name__ == "__main__":`` (workers import the main module).

Status of a design
    ``"ok"``; ``"invalid"`` when the evaluator raises :class:`ValueError` (an impossible
    geometry, a bad parameter); ``"failed"`` when it raises anything else, exceeds ``timeout``,
    its worker dies, or it returns ``converged`` false (the outputs it returned are kept, with
    its ``message`` as the error text).

Timeout
    Per design, in seconds. In the local pool and serial runs SIGALRM interrupts the design;
    where no alarm is possible (Dask runs designs in worker threads) the design runs in a
    helper thread joined with the timeout: the point is 'failed' on time and the sweep goes on
    (a Python thread cannot be stopped, so that helper finishes in the background).

Size
    The number of points is known before any is built; a sweep whose points would need more
    memory than the limit (:mod:`rodmag.app.resources`: half of the machine's memory, or
    ``max_memory``) is refused with the estimate ("needs about N GB").

Store (SQLite, stdlib ``sqlite3``, WAL journal)
    Table ``designs``, one row per design: ``id`` (a 16-hex-digit hash of the point, unique),
    ``seq`` (position of the point in its sweep), ``status``, ``error``, one column per input
    and per output, ``wall_time`` (s, the evaluator call), ``worker`` (host:pid) and
    ``finished_at`` (Unix time). Only the calling process writes, one committed row per
    finished design, so a sweep killed at any moment keeps every design that had finished.
    An output named like an input or a bookkeeping column is stored as ``out_<name>``.
    Table ``columns`` records each column's role (``input``, ``output``, ``bookkeeping``),
    type (bool, int, float, str or json for arrays), ``unit`` ("" dimensionless, NULL when the
    evaluator gives none) and ``description``, so :meth:`SweepResult.to_dataframe` gives back
    booleans and lists and :meth:`SweepResult.column_units` says what each column is; table
    ``meta`` holds the evaluator name and the last spec.

Inputs recorded (a row explains itself)
    Every input the evaluator used, defaults included: if the evaluator has an attribute
    ``resolve`` (``resolve(point) -> dict``, the lattice evaluator's
    :func:`rodmag.app.designs.resolve_inputs`) its dict is stored, defaults filled in and
    derived values (``h`` from ``h_over_l``, the default field) as used; else, with an
    attribute ``defaults`` (a mapping), the defaults are merged under the point. The design
    id stays the hash of the point as given (resume is unchanged). Units and descriptions
    come from the evaluator's attribute ``units`` (``{name: (unit, description)}``).

Exports
    :meth:`SweepResult.to_parquet` writes each column's unit and description as Parquet
    field metadata (``unit``, ``description``) and the whole table as schema metadata
    ``rodmag`` (JSON: evaluator, columns). :meth:`SweepResult.to_csv` writes a sidecar
    ``NAME.units.json`` beside ``NAME.csv`` (``{"columns": {name: {"unit", "description",
    "role"}}, "evaluator": ...}``); the CSV itself stays plain.

Resume
    ``resume=True`` skips every point whose id is already in the store ('failed' ones too,
    unless ``retry_failed=True``) and computes the others; a point that was running when the
    sweep was killed has no row and is computed again. Without ``resume`` a store that already
    holds designs is refused (nothing is overwritten by accident).

One sweep per store
    A running sweep holds the store: a ``running`` row in ``meta`` with its host, pid and start
    time, taken in an exclusive transaction and removed when the sweep ends. A second sweep on
    the same store refuses with a ValueError naming that process, unless it is dead (same host,
    no such pid: a killed sweep), in which case it takes over. A file that is not an SQLite
    database, is damaged, or holds other tables is refused ("not a rodmag sweep store: ...").
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import importlib
import itertools
import json
import math
import multiprocessing
import os
import signal
import socket
import sqlite3
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .resources import check_memory, points_bytes
from .schema import read_toml

__all__ = [
    "METHODS", "STATUSES", "Parameter", "SweepSpec", "SweepResult", "design_id", "sweep",
    "run_point", "read_store", "load_spec", "run_sweep_file", "resolve_evaluator",
    "register_evaluator", "registered_evaluators", "full_inputs", "read_column_units",
    "units_sidecar", "BOOKKEEPING_UNITS",
]

METHODS: tuple[str, ...] = ("grid", "random", "lhs")
STATUSES: tuple[str, ...] = ("ok", "failed", "invalid")
#: bookkeeping columns of the ``designs`` table, in order
_HEAD = ("id", "seq", "status", "error")
_TAIL = ("wall_time", "worker", "finished_at")
_RESERVED = frozenset(_HEAD + _TAIL)
#: unit and meaning of the bookkeeping columns
BOOKKEEPING_UNITS = {
    "id": ("", "16-hex-digit hash of the point as given"),
    "seq": ("", "position of the point in its sweep"),
    "status": ("", "ok, failed or invalid"),
    "error": ("", "why a design failed or is invalid"),
    "wall_time": ("s", "time of the evaluator call"),
    "worker": ("", "host:pid of the process that ran the design"),
    "finished_at": ("s", "Unix time the row was written"),
}
#: the message of a design whose worker process died
_DIED = ("its worker process died (killed by a signal, os._exit, or out of memory); the other "
         "designs in flight were run again")


# ============================================================================ specification
def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool,
                                                                                     np.bool_))


def _plain(v):
    """Numpy scalars and arrays -> Python scalars and lists (for JSON, SQLite and hashing)."""
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    return v


@dataclass(frozen=True)
class Parameter:
    """One swept parameter: a list of values, or a range.

    Parameters
    ----------
    name : str
        The key in the point dict passed to the evaluator.
    values : sequence, optional
        Discrete values (numbers, strings, booleans: categorical choices are allowed). A grid
        takes each; the samplers draw among them with equal probability.
    low, high : float, optional
        A continuous range ``low < high`` (instead of ``values``), in the parameter's unit.
    num : int, optional
        Number of grid values in ``[low, high]`` (a grid needs it; the samplers ignore it).
    log : bool
        Log-spaced grid / log-uniform sampling (needs ``0 < low``).
    integer : bool
        Integer values in ``[low, high]`` (both ends included); rounded grid values.
    """

    name: str
    values: tuple | None = None
    low: float | None = None
    high: float | None = None
    num: int | None = None
    log: bool = False
    integer: bool = False

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"Parameter name must be a non-empty str, got {self.name!r}")
        where = f"parameter {self.name!r}"
        if self.values is not None:
            if isinstance(self.values, (str, bytes)) or not isinstance(self.values, Iterable):
                raise TypeError(f"{where}: values must be a list, got {self.values!r}")
            vals = tuple(_plain(v) for v in self.values)
            if not vals:
                raise ValueError(f"{where}: values must not be empty")
            if self.low is not None or self.high is not None:
                raise ValueError(f"{where}: give either values or low/high, not both")
            if self.log or self.integer:
                raise ValueError(f"{where}: log and integer apply to a low/high range only")
            object.__setattr__(self, "values", vals)
        else:
            if self.low is None or self.high is None:
                raise ValueError(f"{where}: give values = [...], or both low and high")
            for key in ("low", "high"):
                v = getattr(self, key)
                if not _is_number(v) or not math.isfinite(float(v)):
                    raise TypeError(f"{where}: {key} must be a finite number, got {v!r}")
                object.__setattr__(self, key, float(v))
            if not self.low < self.high:
                raise ValueError(f"{where}: need low < high, got low={self.low!r}, "
                                 f"high={self.high!r}")
            if self.log and self.low <= 0.0:
                raise ValueError(f"{where}: log=True needs low > 0, got low={self.low!r}")
            if self.integer and (not float(self.low).is_integer()
                                 or not float(self.high).is_integer()):
                raise ValueError(f"{where}: integer=True needs integral low and high, got "
                                 f"low={self.low!r}, high={self.high!r}")
        for key in ("log", "integer"):
            if not isinstance(getattr(self, key), bool):
                raise TypeError(f"{where}: {key} must be a bool, got {getattr(self, key)!r}")
        if self.num is not None:
            if isinstance(self.num, bool) or not isinstance(self.num, (int, np.integer)) \
                    or self.num < 1:
                raise ValueError(f"{where}: num must be an int >= 1, got {self.num!r}")
            object.__setattr__(self, "num", int(self.num))

    @property
    def discrete(self) -> bool:
        return self.values is not None

    def grid_values(self) -> tuple:
        """The values a grid takes (in order)."""
        if self.discrete:
            return self.values
        if self.num is None:
            raise ValueError(f"parameter {self.name!r}: a grid over low/high needs num (the "
                             "number of values), or give values = [...]")
        if self.log:
            g = np.geomspace(self.low, self.high, self.num)
        else:
            g = np.linspace(self.low, self.high, self.num)
        if self.integer:
            return tuple(dict.fromkeys(int(round(x)) for x in g))
        return tuple(float(x) for x in g)

    def from_unit(self, u: np.ndarray) -> list:
        """Map samples ``u`` in [0, 1) to values (uniform / log-uniform / discrete)."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, np.nextafter(1.0, 0.0))
        if self.discrete:
            k = len(self.values)
            return [self.values[int(i)] for i in np.floor(u * k)]
        if self.integer:
            lo, hi = int(self.low), int(self.high)
            return [int(lo + i) for i in np.floor(u * (hi - lo + 1))]
        if self.log:
            a, b = math.log(self.low), math.log(self.high)
            return [float(math.exp(a + x * (b - a))) for x in u]
        return [float(self.low + x * (self.high - self.low)) for x in u]

    def to_dict(self) -> dict:
        d = {"name": self.name}
        for key in ("values", "low", "high", "num"):
            if getattr(self, key) is not None:
                d[key] = list(getattr(self, key)) if key == "values" else getattr(self, key)
        if self.log:
            d["log"] = True
        if self.integer:
            d["integer"] = True
        return d


@dataclass(frozen=True)
class SweepSpec:
    """A set of points: parameters, a sampling method and fixed values.

    Parameters
    ----------
    parameters : sequence of Parameter
        Distinct names.
    method : {"grid", "random", "lhs"}
        See the module docstring.
    n : int, optional
        Number of samples (random and lhs; not used by a grid).
    seed : int
        Seed of the random and Latin-hypercube samplers (default 0).
    fixed : mapping str -> value
        Values passed unchanged with every point (names distinct from the parameters').
    """

    parameters: tuple[Parameter, ...]
    method: str = "grid"
    n: int | None = None
    seed: int = 0
    fixed: Mapping = field(default_factory=dict)

    def __post_init__(self):
        params = tuple(self.parameters)
        for p in params:
            if not isinstance(p, Parameter):
                raise TypeError(f"parameters must be Parameter objects, got {p!r}")
        names = [p.name for p in params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"parameter names must be distinct, repeated: {dup}")
        object.__setattr__(self, "parameters", params)
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {list(METHODS)}, got {self.method!r}")
        if self.method == "grid":
            if not params:
                raise ValueError("a grid needs at least one parameter")
            if self.n is not None:
                raise ValueError(f"n applies to the random and lhs methods, not to a grid "
                                 f"(got n={self.n!r})")
            for p in params:
                if not p.discrete and p.num is None:
                    p.grid_values()  # raises: a range needs num
        else:
            if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) \
                    or self.n < 1:
                raise ValueError(f"method {self.method!r} needs n, the number of samples "
                                 f"(an int >= 1), got n={self.n!r}")
            object.__setattr__(self, "n", int(self.n))
            if not params:
                raise ValueError(f"method {self.method!r} needs at least one parameter")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise TypeError(f"seed must be an int, got {self.seed!r}")
        if not isinstance(self.fixed, Mapping):
            raise TypeError(f"fixed must be a mapping of name -> value, got {self.fixed!r}")
        fixed = {str(k): _plain(v) for k, v in self.fixed.items()}
        both = sorted(set(fixed) & set(names))
        if both:
            raise ValueError(f"{both} are both fixed and swept; give each name once")
        object.__setattr__(self, "fixed", fixed)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def n_points(self) -> int:
        """Number of points (a grid: the product of the numbers of values), without building
        them (repeated integer grid values may make the built grid smaller)."""
        if self.method != "grid":
            return self.n
        return math.prod(len(p.values) if p.discrete else p.num for p in self.parameters)

    def check_size(self, max_memory: float | None = None) -> None:
        """Refuse (ValueError, "needs about N GB") a spec whose points exceed the memory limit
        (:mod:`rodmag.app.resources`)."""
        n_keys = len(self.parameters) + len(self.fixed)
        check_memory(points_bytes(self.n_points, n_keys),
                     f"a {self.method} sweep of {self.n_points} points", max_memory)

    def points(self, max_memory: float | None = None) -> list[dict]:
        """Every point: a dict of the fixed values and one value per parameter (refused before
        it is built when it would exceed the memory limit, see :meth:`check_size`)."""
        self.check_size(max_memory)
        if self.method == "grid":
            combos = itertools.product(*(p.grid_values() for p in self.parameters))
            rows = [dict(zip(self.names, c, strict=True)) for c in combos]
        else:
            d = len(self.parameters)
            if self.method == "random":
                u = np.random.default_rng(self.seed).random((self.n, d))
            else:
                from scipy.stats import qmc

                u = qmc.LatinHypercube(d=d, seed=self.seed).random(self.n)
            cols = [p.from_unit(u[:, j]) for j, p in enumerate(self.parameters)]
            rows = [dict(zip(self.names, vals, strict=True)) for vals in zip(*cols, strict=True)]
        return [{**self.fixed, **r} for r in rows]

    def to_dict(self) -> dict:
        return {"method": self.method, "n": self.n, "seed": self.seed, "fixed": dict(self.fixed),
                "parameters": [p.to_dict() for p in self.parameters]}


def _canonical(v):
    v = _plain(v)
    if isinstance(v, float) and math.isfinite(v) and v.is_integer():
        return int(v)  # 60 and 60.0 are the same design
    if isinstance(v, list):
        return [_canonical(x) for x in v]
    if isinstance(v, dict):
        return {k: _canonical(x) for k, x in v.items()}
    return v


def design_id(point: Mapping) -> str:
    """Stable id of a point: 16 hex digits of the SHA-256 of its canonical JSON.

    Keys are sorted and integral floats hash like ints (``60.0`` and ``60`` are one design).
    """
    if not isinstance(point, Mapping):
        raise TypeError(f"a point must be a dict of parameter values, got {point!r}")
    text = json.dumps({str(k): _canonical(v) for k, v in point.items()}, sort_keys=True,
                      separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ============================================================================ evaluators
#: name -> evaluator (a callable, or a "module:function" path imported when first used): the
#: names a sweep file may give. The project's lattice evaluator is named by path, so that this
#: module imports nothing of the lattice floors.
_REGISTRY: dict[str, Callable | str] = {
    "lattice": "rodmag.app.designs:evaluate",
    "rodmag.app.designs:evaluate": "rodmag.app.designs:evaluate",
}
_REGISTRY_LOCK = threading.Lock()


def register_evaluator(name: str, fn: Callable) -> Callable:
    """Let sweep files name ``fn`` as ``name`` (``evaluator = "name"``); returns ``fn``.

    ``fn`` should be a module-level function (worker processes import it by reference).
    Registering a name again replaces its evaluator.
    """
    if not isinstance(name, str) or not name.strip():
        raise TypeError(f"an evaluator name must be a non-empty str, got {name!r}")
    if not callable(fn):
        raise TypeError(f"evaluator {name!r} must be callable, got {fn!r}")
    with _REGISTRY_LOCK:
        _REGISTRY[name] = fn
    return fn


def registered_evaluators() -> tuple[str, ...]:
    """The names a sweep file may give, sorted."""
    with _REGISTRY_LOCK:
        return tuple(sorted(_REGISTRY))


def _import_evaluator(path: str) -> Callable:
    """Import ``"package.module:function"`` (no registry check: for trusted paths only)."""
    if not isinstance(path, str) or ":" not in path:
        raise ValueError(f"evaluator must be a callable or a 'module:function' path, got "
                         f"{path!r}")
    module, _, name = path.partition(":")
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise ValueError(f"evaluator {path!r}: cannot import module {module!r} ({exc})") \
            from None
    obj = mod
    for part in name.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"evaluator {path!r}: module {module!r} has no {name!r}") \
                from None
    if not callable(obj):
        raise ValueError(f"evaluator {path!r} is not callable")
    return obj


def resolve_evaluator(evaluate, *, allow_any: bool = False) -> Callable:
    """The evaluator a caller or a file names.

    A callable is returned as it is. A string must be a registered name (see
    :func:`register_evaluator`; the project's ``"lattice"`` is always there); any other
    ``"module:function"`` path is refused before it is imported, unless ``allow_any``
    (``--allow-any-evaluator``): importing a named module can run any code.
    """
    if callable(evaluate):
        return evaluate
    if not isinstance(evaluate, str):
        raise ValueError(f"evaluator must be a callable or a registered name, got "
                         f"{evaluate!r}")
    with _REGISTRY_LOCK:
        known = _REGISTRY.get(evaluate)
    if known is not None:
        return known if callable(known) else _import_evaluator(known)
    if allow_any:
        return _import_evaluator(evaluate)
    raise ValueError(
        f"evaluator {evaluate!r} is not a registered evaluator; registered: "
        f"{list(registered_evaluators())}. A sweep file may only name these (an arbitrary "
        "'module:function' could run any code); register yours in Python with "
        "rodmag.app.sweep.register_evaluator(name, fn), or pass allow_any_evaluator=True "
        "(rodmag sweep --allow-any-evaluator) if you trust the file")


def _task_reference(fn):
    """What crosses to the workers: the import path of ``fn`` when it resolves back to ``fn``
    (cheap to send; the worker imports it), else ``fn`` itself (pickled)."""
    path = _evaluator_name(fn)
    try:
        if _import_evaluator(path) is fn:
            return path
    except ValueError:
        pass
    return fn


def _evaluator_name(fn) -> str:
    return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"


_WARMED: set = set()
_WARM_LOCK = threading.Lock()


def _ensure_warm(fn) -> None:
    """Call ``fn.warm_up()`` once per process (numba kernels load there, not in a design)."""
    warm = getattr(fn, "warm_up", None)
    if warm is None:
        return
    key = _evaluator_name(fn)
    with _WARM_LOCK:
        if key in _WARMED:
            return
        _WARMED.add(key)
        try:
            warm()
        except Exception:  # noqa: BLE001 - the designs themselves will report the problem
            pass


class _Timeout(Exception):
    pass


@contextmanager
def _time_limit(seconds):
    """Interrupt the block after ``seconds`` with SIGALRM where possible (main thread, POSIX)."""
    can = (seconds is not None and hasattr(signal, "setitimer")
           and threading.current_thread() is threading.main_thread())
    if not can:
        yield False
        return

    def _raise(signum, frame):
        raise _Timeout()

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, float(seconds))
    try:
        yield True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


def _call_in_thread(fn, point: dict, timeout: float, threads):
    """``fn(point)`` in a daemon thread, waited for at most ``timeout`` s (raises _Timeout).

    Where SIGALRM cannot interrupt the design (not the main thread). On a timeout the thread
    is left to finish in the background: a Python thread cannot be stopped."""
    box: dict = {}

    def target():
        try:
            _limit_threads(threads)
            box["out"] = fn(point)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the calling thread
            box["exc"] = exc

    th = threading.Thread(target=target, name="rodmag-design", daemon=True)
    th.start()
    th.join(timeout)
    if th.is_alive():
        raise _Timeout()
    if "exc" in box:
        raise box["exc"]
    return box["out"]


def _short_traceback(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" (at {tb[-1].filename}:{tb[-1].lineno} in {tb[-1].name})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _limit_threads(threads: int | None) -> None:
    """Numba threads of the calling thread (a worker runs one design per core)."""
    if threads is None:
        return
    try:
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    except Exception:  # noqa: BLE001 - no numba, or its threading disabled: nothing to limit
        pass


def run_point(evaluate, point: Mapping, timeout: float | None = None,
              threads: int | None = None) -> dict:
    """Evaluate one point and never raise; returns a record for the store.

    ``threads``: numba threads for this design (None: leave the process's setting).
    ``evaluate`` is a callable or a name; a name is imported whatever it is (this is what
    :func:`sweep` sends its workers after checking the name against the registry).
    ``timeout``: SIGALRM in a main thread; elsewhere (Dask worker threads) the design runs in a
    helper thread joined with the timeout (see the module docstring).

    Returns
    -------
    dict with ``status`` ('ok', 'failed' or 'invalid'), ``error`` (str or None), ``outputs``
    (dict; empty unless the evaluator returned), ``wall_time`` (s, the evaluator call only) and
    ``worker`` (host:pid).
    """
    worker = f"{socket.gethostname()}:{os.getpid()}"
    outputs: dict = {}
    t0 = time.perf_counter()
    try:
        _limit_threads(threads)
        fn = resolve_evaluator(evaluate, allow_any=True)
        _ensure_warm(fn)
        t0 = time.perf_counter()
        with _time_limit(timeout) as enforced:
            if enforced or timeout is None:
                out = fn(dict(point))
            else:
                out = _call_in_thread(fn, dict(point), float(timeout), threads)
                enforced = True
        elapsed = time.perf_counter() - t0
        if not isinstance(out, Mapping):
            raise TypeError(f"the evaluator must return a dict of outputs, got "
                            f"{type(out).__name__}")
        outputs = {str(k): _plain(v) for k, v in out.items()}
        status, error = "ok", None
        if "converged" in outputs and not outputs["converged"]:
            status = "failed"
            error = str(outputs.get("message") or "did not converge")
        if timeout is not None and not enforced and elapsed > timeout:
            status, error = "failed", f"exceeded the timeout of {timeout:g} s ({elapsed:.3g} s)"
    except _Timeout:
        status, error = "failed", f"timed out after {timeout:g} s"
    except ValueError as exc:
        status, error = "invalid", _short_traceback(exc)
    except Exception as exc:  # noqa: BLE001 - any failure of a design is recorded, not raised
        status, error = "failed", _short_traceback(exc)
    return {"status": status, "error": error, "outputs": outputs,
            "wall_time": time.perf_counter() - t0, "worker": worker}


def _pool_initializer(evaluate, threads) -> None:
    """Worker-process start-up: warm the evaluator (errors are reported per design later)."""
    try:
        _limit_threads(threads)
        fn = resolve_evaluator(evaluate, allow_any=True)
        _ensure_warm(fn)
    except Exception:  # noqa: BLE001 - run_point reports the same error per design
        pass


# ============================================================================ store
def _quote(name: str) -> str:
    return '"' + str(name).replace('"', '""') + '"'


def _kind(v) -> str | None:
    if v is None:
        return None
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int):
        return "int"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "str"
    return "json"


def _merge_kind(a: str | None, b: str | None) -> str | None:
    if a is None or a == b:
        return b if a is None else a
    if b is None:
        return a
    if {a, b} <= {"bool", "int"}:
        return "int"
    if {a, b} <= {"bool", "int", "float"}:
        return "float"
    return "mixed"


def _sql_value(v):
    if v is None:
        return None
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float):
        return v if math.isfinite(v) else (None if math.isnan(v) else v)
    if isinstance(v, (int, str)):
        return v
    return json.dumps(v)


_SQLITE_MAGIC = b"SQLite format 3\x00"
_OUR_TABLES = {"designs", "columns", "meta"}


def _not_a_store(path, why) -> ValueError:
    return ValueError(f"not a rodmag sweep store: {str(path)!r} ({why})")


def _check_store_file(path: Path, *, must_exist: bool) -> None:
    """Refuse a path that is not (or cannot become) a rodmag store, before SQLite opens it."""
    if not path.exists():
        if must_exist:
            raise FileNotFoundError(f"no sweep store at {str(path)!r}")
        return
    if path.is_dir():
        raise _not_a_store(path, "it is a folder")
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise _not_a_store(path, f"cannot read it: {exc.strerror or exc}") from None
    if must_exist and not head:
        raise _not_a_store(path, "the file is empty")
    if head and head != _SQLITE_MAGIC:
        raise _not_a_store(path, "not an SQLite database")


def _check_tables(con, path) -> None:
    names = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if names and not _OUR_TABLES <= names:
        raise _not_a_store(path, f"an SQLite database with other tables: {sorted(names)}")


def _open_read_only(path) -> sqlite3.Connection:
    path = Path(path)
    _check_store_file(path, must_exist=True)
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=60.0)
        _check_tables(con, path)
        con.execute("SELECT COUNT(*) FROM designs").fetchone()
    except sqlite3.OperationalError as exc:
        if "locked" in str(exc):
            raise
        raise _not_a_store(path, f"sqlite: {exc}") from None
    except sqlite3.DatabaseError as exc:
        raise _not_a_store(path, f"sqlite: {exc}") from None
    return con


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


class _Store:
    """The SQLite file; only the sweeping process writes (see the module docstring)."""

    def __init__(self, path):
        self.path = Path(path)
        if self.path.parent and not self.path.parent.exists():
            raise FileNotFoundError(f"the folder of the store {str(self.path)!r} does not exist")
        _check_store_file(self.path, must_exist=False)
        self.holder = None
        self.units: Mapping = {}
        try:
            self.con = sqlite3.connect(str(self.path), timeout=60.0)
        except sqlite3.DatabaseError as exc:
            raise _not_a_store(self.path, f"sqlite: {exc}") from None
        try:
            _check_tables(self.con, self.path)
            self.con.execute("PRAGMA journal_mode=WAL")
            self.con.execute("PRAGMA synchronous=NORMAL")
            self.con.execute(
                "CREATE TABLE IF NOT EXISTS designs (id TEXT PRIMARY KEY NOT NULL UNIQUE, "
                "seq INTEGER, status TEXT NOT NULL, error TEXT, wall_time REAL, worker TEXT, "
                "finished_at REAL)")
            self.con.execute("CREATE TABLE IF NOT EXISTS columns (name TEXT PRIMARY KEY, "
                             "role TEXT NOT NULL, key TEXT NOT NULL, kind TEXT, "
                             "position INTEGER, unit TEXT, description TEXT)")
            have = {r[1] for r in self.con.execute("PRAGMA table_info(columns)")}
            for extra in ("unit", "description"):  # a store from before units were kept
                if extra not in have:
                    self.con.execute(f"ALTER TABLE columns ADD COLUMN {extra} TEXT")
            for i, (name, (unit, text)) in enumerate(BOOKKEEPING_UNITS.items()):
                self.con.execute("INSERT OR IGNORE INTO columns (name, role, key, kind, "
                                 "position, unit, description) VALUES (?, 'bookkeeping', "
                                 "?, NULL, ?, ?, ?)", (name, name, i - 100, unit, text))
            self.con.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, "
                             "value TEXT)")
            self.con.commit()
            self._load_columns()
            self.con.execute("SELECT COUNT(*) FROM designs").fetchone()
        except ValueError:
            self.con.close()
            raise
        except sqlite3.DatabaseError as exc:
            self.con.close()
            if isinstance(exc, sqlite3.OperationalError) and "locked" in str(exc):
                raise ValueError(f"the sweep store {str(self.path)!r} is locked by another "
                                 f"process ({exc})") from None
            raise _not_a_store(self.path, f"sqlite: {exc}") from None

    # one sweep at a time
    def acquire(self) -> None:
        """Take the ``running`` row (see the module docstring), or raise ValueError naming
        the live sweep that holds it."""
        me = {"host": socket.gethostname(), "pid": os.getpid(), "started": time.time()}
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            row = con.execute("SELECT value FROM meta WHERE key = 'running'").fetchone()
            if row is not None:
                try:
                    other = json.loads(row[0])
                    host, pid = str(other["host"]), int(other["pid"])
                    started = float(other.get("started", 0.0))
                except (ValueError, TypeError, KeyError):
                    other = None
                if other is not None:
                    dead = host == me["host"] and not _pid_alive(pid)
                    if not dead:
                        since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(started))
                        where = ("this process" if (host, pid) == (me["host"], me["pid"])
                                 else f"process {pid} on host {host!r}")
                        raise ValueError(
                            f"the sweep store {str(self.path)!r} is in use by another sweep "
                            f"({where}, running since {since}); wait for it to finish (then "
                            "resume), or choose another store. If that process is gone "
                            f"(another host), remove the lock: sqlite3 {str(self.path)!r} "
                            "\"DELETE FROM meta WHERE key = 'running'\"")
            con.execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('running', ?)",
                        (json.dumps(me),))
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
        self.holder = json.dumps(me)

    def release(self) -> None:
        if self.holder is None:
            return
        try:
            self.con.execute("DELETE FROM meta WHERE key = 'running' AND value = ?",
                             (self.holder,))
            self.con.commit()
        except sqlite3.Error:  # pragma: no cover - the next sweep sees a dead pid
            pass
        self.holder = None

    def _load_columns(self):
        rows = self.con.execute("SELECT name, role, key, kind, position, unit FROM columns "
                                "WHERE role != 'bookkeeping'").fetchall()
        self.columns = {name: dict(role=role, key=key, kind=kind, position=pos, unit=unit)
                        for name, role, key, kind, pos, unit in rows}
        self.by_key = {(c["role"], c["key"]): name for name, c in self.columns.items()}

    def close(self):
        self.con.close()

    # meta
    def get_meta(self, key):
        row = self.con.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def set_meta(self, key, value):
        self.con.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))
        self.con.commit()

    def count(self) -> int:
        return self.con.execute("SELECT COUNT(*) FROM designs").fetchone()[0]

    def statuses(self) -> dict:
        return dict(self.con.execute("SELECT id, status FROM designs").fetchall())

    # columns
    def _column(self, role: str, key: str, value) -> str:
        name = self.by_key.get((role, key))
        kind = _kind(value)
        if name is None:
            taken = set(self.columns) | _RESERVED
            name = key if key not in taken else f"out_{key}" if role == "output" else f"in_{key}"
            while name in taken:
                name = f"{role}_{name}"
            unit, text = self._unit(key)
            self.con.execute(f"ALTER TABLE designs ADD COLUMN {_quote(name)}")
            self.con.execute("INSERT INTO columns (name, role, key, kind, position, unit, "
                             "description) VALUES (?, ?, ?, ?, ?, ?, ?)",
                             (name, role, key, kind, len(self.columns), unit, text))
            self.columns[name] = dict(role=role, key=key, kind=kind, position=len(self.columns),
                                      unit=unit)
            self.by_key[(role, key)] = name
        else:
            if self.columns[name]["unit"] is None and key in self.units:
                unit, text = self._unit(key)  # known now (a store resumed by a newer rodmag)
                self.con.execute("UPDATE columns SET unit = ?, description = ? WHERE "
                                 "name = ?", (unit, text, name))
                self.columns[name]["unit"] = unit
            old = self.columns[name]["kind"]
            new = _merge_kind(old, kind)
            if new != old:
                self.con.execute("UPDATE columns SET kind = ? WHERE name = ?", (new, name))
                self.columns[name]["kind"] = new
        return name

    def _unit(self, key: str) -> tuple:
        """(unit, description) of an evaluator column; (None, None) when not given."""
        got = self.units.get(key)
        if got is None:
            return None, None
        unit, text = (got, "") if isinstance(got, str) else tuple(got)[:2]
        return str(unit), str(text)

    def write(self, did: str, seq: int, point: Mapping, record: Mapping) -> None:
        """INSERT OR REPLACE one design and commit."""
        values = {"id": did, "seq": int(seq), "status": record["status"],
                  "error": record["error"], "wall_time": float(record["wall_time"]),
                  "worker": record.get("worker"), "finished_at": time.time()}
        for role, data in (("input", point), ("output", record["outputs"])):
            for key, v in data.items():
                v = _plain(v)
                values[self._column(role, str(key), v)] = _sql_value(v)
        names = list(values)
        sql = (f"INSERT OR REPLACE INTO designs ({', '.join(_quote(n) for n in names)}) "
               f"VALUES ({', '.join('?' * len(names))})")
        self.con.execute(sql, [values[n] for n in names])
        self.con.commit()


def _optional(module: str, extra: str):
    """Import an optional dependency, or say which extra installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"{module} is needed here: pip install 'rodmag[{extra}]'") from None


def _to_dataframe(path) -> "pandas.DataFrame":  # noqa: F821
    pd = _optional("pandas", "sweep")

    path = Path(path)
    con = _open_read_only(path)
    try:
        df = pd.read_sql_query("SELECT * FROM designs ORDER BY seq, id", con)
        cols = con.execute("SELECT name, role, kind FROM columns WHERE role != 'bookkeeping' "
                           "ORDER BY position").fetchall()
    except sqlite3.DatabaseError as exc:
        raise _not_a_store(path, f"sqlite: {exc}") from None
    finally:
        con.close()
    for name, _, kind in cols:
        if name not in df:
            continue
        s = df[name]
        if kind == "bool":
            df[name] = s.map(lambda v: pd.NA if v is None or v != v else bool(v)).astype(
                "boolean")
        elif kind == "json":
            df[name] = s.map(lambda v: json.loads(v) if isinstance(v, str) else None)
        elif kind == "float":
            df[name] = pd.to_numeric(s, errors="coerce").astype(float)
    inputs = [n for n, role, _ in cols if role == "input"]
    outputs = [n for n, role, _ in cols if role == "output"]
    order = [*_HEAD, *inputs, *outputs, *_TAIL]
    return df[[c for c in order if c in df]].reset_index(drop=True)


# ============================================================================ results
@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`sweep`: counts, and the store that holds the rows.

    Attributes
    ----------
    store : Path
        The SQLite file.
    n_points : int
        Distinct points in this sweep.
    n_computed : int
        Points evaluated by this call (the others were in the store already: ``n_skipped``).
    n_ok, n_failed, n_invalid : int
        Status counts over this sweep's points, from the store.
    wall_time : float, s
        Of this call.
    evaluator : str
        ``module:function``.
    """

    store: Path
    n_points: int
    n_computed: int
    n_skipped: int
    n_ok: int
    n_failed: int
    n_invalid: int
    wall_time: float
    evaluator: str = ""

    @property
    def complete(self) -> bool:
        """True when every point of the sweep has a row."""
        return self.n_ok + self.n_failed + self.n_invalid == self.n_points

    @property
    def rate(self) -> float:
        """Designs evaluated per second by this call (1/s)."""
        return self.n_computed / self.wall_time if self.wall_time > 0 else float("nan")

    def to_dataframe(self):
        """Every row of the store as a pandas DataFrame (ordered by ``seq``)."""
        return _to_dataframe(self.store)

    def column_units(self) -> dict:
        """``{column: {"unit", "description", "role"}}`` from the store's ``columns`` table
        (unit "" is dimensionless; None: the evaluator did not say)."""
        return read_column_units(self.store)

    def _units_document(self, df) -> dict:
        units = self.column_units()
        return {"format": "rodmag-sweep-units", "version": 1, "evaluator": self.evaluator,
                "columns": {c: units.get(c, {"unit": None, "description": None,
                                             "role": None}) for c in df.columns}}

    def to_csv(self, path, **kwargs) -> Path:
        """Write the table to CSV (lists as JSON text) and the units of its columns to the
        sidecar ``NAME.units.json`` (module docstring); returns the CSV path."""
        df = self.to_dataframe()
        for c in df.columns:
            if df[c].map(lambda v: isinstance(v, list)).any():
                df[c] = df[c].map(lambda v: json.dumps(v) if isinstance(v, list) else v)
        df.to_csv(path, index=False, **kwargs)
        path = Path(path)
        units_sidecar(path).write_text(json.dumps(self._units_document(df), indent=1) + "\n",
                                       encoding="utf-8")
        return path

    def to_parquet(self, path, **kwargs) -> Path:
        """Write the table to Parquet (pyarrow) with each column's unit and description as
        field metadata and the units table as schema metadata ``rodmag``; returns the path."""
        pa = _optional("pyarrow", "sweep")
        import pyarrow.parquet as pq

        df = self.to_dataframe()
        doc = self._units_document(df)
        table = pa.Table.from_pandas(df, preserve_index=False)
        fields = []
        for f in table.schema:
            info = doc["columns"].get(f.name, {})
            meta = {k.encode(): str(info[k]).encode() for k in ("unit", "description", "role")
                    if info.get(k) is not None}
            fields.append(f.with_metadata({**(f.metadata or {}), **meta}))
        schema = pa.schema(fields, metadata={**(table.schema.metadata or {}),
                                             b"rodmag": json.dumps(doc).encode()})
        pq.write_table(table.cast(schema), path, **kwargs)
        return Path(path)

    def summary(self) -> str:
        return (f"{self.n_points} designs in {self.store}: {self.n_ok} ok, {self.n_failed} "
                f"failed, {self.n_invalid} invalid ({self.n_computed} computed now, "
                f"{self.n_skipped} found in the store) in {self.wall_time:.1f} s")


def units_sidecar(csv_path) -> Path:
    """The units file written beside a CSV export: ``map.csv`` -> ``map.units.json``."""
    return Path(csv_path).with_suffix(".units.json")


def read_column_units(store) -> dict:
    """``{column: {"unit", "description", "role"}}`` of a store (see :class:`_Store`)."""
    path = Path(store)
    con = _open_read_only(path)
    try:
        have = {r[1] for r in con.execute("PRAGMA table_info(columns)")}
        if "unit" not in have:  # a store written before units were kept
            rows = [(n, r, None, None) for n, r in
                    con.execute("SELECT name, role FROM columns").fetchall()]
        else:
            rows = con.execute("SELECT name, role, unit, description FROM columns").fetchall()
    except sqlite3.DatabaseError as exc:
        raise _not_a_store(path, f"sqlite: {exc}") from None
    finally:
        con.close()
    out = {n: {"unit": u, "description": d, "role": r} for n, r, u, d in rows}
    for n, (u, d) in BOOKKEEPING_UNITS.items():
        out.setdefault(n, {"unit": u, "description": d, "role": "bookkeeping"})
    return out


def read_store(store) -> SweepResult:
    """A :class:`SweepResult` over every row of an existing store."""
    path = Path(store)
    df = _to_dataframe(path)
    counts = df["status"].value_counts()
    con = _open_read_only(path)
    try:
        row = con.execute("SELECT value FROM meta WHERE key = 'evaluator'").fetchone()
    finally:
        con.close()
    return SweepResult(path, len(df), 0, len(df), int(counts.get("ok", 0)),
                       int(counts.get("failed", 0)), int(counts.get("invalid", 0)), 0.0,
                       row[0] if row else "")


# ============================================================================ the sweep
def _normalise_points(spec_or_points, max_memory=None) -> tuple[list[dict], dict | None]:
    if isinstance(spec_or_points, SweepSpec):
        return spec_or_points.points(max_memory), spec_or_points.to_dict()
    if isinstance(spec_or_points, Mapping) or not isinstance(spec_or_points, Iterable):
        raise TypeError("spec_or_points must be a SweepSpec or a list of dicts, got "
                        f"{type(spec_or_points).__name__}")
    points = []
    for i, p in enumerate(spec_or_points):
        if not isinstance(p, Mapping):
            raise TypeError(f"point {i} must be a dict of parameter values, got {p!r}")
        points.append({str(k): _plain(v) for k, v in p.items()})
    return points, None


def _check_parameters(fn, points) -> None:
    """If the evaluator declares ``parameters`` (names), reject unknown names up front."""
    known = getattr(fn, "parameters", None)
    if known is None:
        return
    known = set(known)
    for p in points:
        bad = sorted(set(p) - known)
        if bad:
            raise ValueError(f"unknown parameter {bad[0]!r} for evaluator {_evaluator_name(fn)}"
                             f"; valid parameters: {sorted(known)}")


def _progress_bar(total, initial, enabled):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, disable=not enabled, unit="design",
                dynamic_ncols=True, smoothing=0.1)


def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _mp_context(preload=()):
    """'forkserver' (its server imports this module and the modules ``preload`` once, so
    that every worker, and every pool made again after a worker died, starts without
    importing numpy, the engine and the evaluator's module), else 'spawn'."""
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" in methods:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([__name__, *preload])  # no effect once the server runs
        return ctx
    return multiprocessing.get_context("spawn")


def _evaluator_module(task_fn) -> tuple:
    """The module of a task reference (``_task_reference``: an import path or a function)
    for the forkserver to import once, when it is one of this package's own (the lattice
    evaluator, which loads the engine). Nothing else: the server imports a name with its
    own ``sys.path`` (it could find another module of that name than the one resolved
    here) and once for its life (it would keep a module edited and reloaded since), while
    each worker imports the user's module itself, as resolved."""
    name = (task_fn.split(":")[0] if isinstance(task_fn, str)
            else getattr(task_fn, "__module__", None))
    own = isinstance(name, str) and name.startswith("rodmag.")
    return (name,) if own else ()


def sweep(
    evaluate,
    spec_or_points,
    *,
    store="results.sqlite",
    workers: int | None = None,
    client=None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    timeout: float | None = None,
    outputs: Sequence[str] | None = None,
    retry_failed: bool = False,
    threads_per_worker: int | None = 1,
    allow_any_evaluator: bool = False,
    max_memory: float | None = None,
) -> SweepResult:
    """Evaluate every point and record each, as it completes, in an SQLite store.

    Parameters
    ----------
    evaluate : callable or str
        ``evaluate(point: dict) -> dict``, a module-level function (worker processes import it),
        or a registered name (:func:`register_evaluator`; ``"lattice"``). Optional attributes:
        ``warm_up`` (called once per process), ``parameters`` (valid point keys, checked
        before anything runs).
    spec_or_points : SweepSpec or iterable of dict
        Repeated points (same :func:`design_id`) run once.
    store : path
        SQLite file (created if absent).
    workers : int, optional
        Local worker processes (default: all cores); 1 runs serially in this process.
    client : dask.distributed.Client, optional
        Run on this Dask cluster (it is not closed).
    scheduler : str, optional
        Address of a Dask scheduler (``"tcp://host:8786"``): a client is opened and closed here.
    resume : bool
        Continue the sweep in ``store``: points already there are skipped.
    progress : bool
        tqdm bar on stderr: done, ok / failed / invalid, rate and time left.
    timeout : float, optional
        Seconds per design; a design that runs longer is 'failed'. Enforced by SIGALRM in the
        local pool and in serial runs; on Dask (worker threads) it is checked afterwards only.
    outputs : sequence of str, optional
        Record only these outputs (default: all the evaluator returns); a requested output
        missing from an 'ok' design's dict makes it 'failed'.
    retry_failed : bool
        With ``resume``, compute the 'failed' points again (not the 'invalid' ones).
    threads_per_worker : int or None
        Numba threads per design in worker processes and on Dask (default 1: one design per
        core, no oversubscription); None keeps numba's default. A serial run (``workers=1``)
        keeps this process's setting.
    allow_any_evaluator : bool
        Accept a ``"module:function"`` string that is not registered (it is imported).
    max_memory : float, optional
        Bytes the points may take (default: half of the machine's memory); a larger sweep is
        refused before its points are built.

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        Bad arguments, an unregistered evaluator name, too many points, a store that is not a
        rodmag store, holds designs (without ``resume``) or is in use by another live sweep.
    """
    t_start = time.perf_counter()
    if client is not None and scheduler is not None:
        raise ValueError("give either client or scheduler, not both")
    if (client is not None or scheduler is not None) and workers is not None:
        raise ValueError(f"workers={workers!r} applies to the local process pool; a Dask "
                         "cluster has its own workers (drop workers, or drop client/scheduler)")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    if timeout is not None and (not _is_number(timeout) or not float(timeout) > 0):
        raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
    if outputs is not None:
        if isinstance(outputs, str) or not all(isinstance(o, str) for o in outputs):
            raise TypeError(f"outputs must be a list of output names, got {outputs!r}")
        outputs = tuple(outputs)
        known = getattr(resolve_evaluator(evaluate, allow_any=allow_any_evaluator),
                        "outputs", None)
        if known is not None:
            bad = [o for o in outputs if o not in known]
            if bad:
                raise ValueError(f"unknown output {bad[0]!r}; the evaluator gives "
                                 f"{sorted(known)}")
    fn = resolve_evaluator(evaluate, allow_any=allow_any_evaluator)
    name = _evaluator_name(fn)
    # what crosses to the workers: the import path when given by name, else the function
    task_fn = _task_reference(fn) if isinstance(evaluate, str) else fn
    points, spec_dict = _normalise_points(spec_or_points, max_memory)
    _check_parameters(fn, points)
    ids: dict[str, tuple[int, dict]] = {}
    for seq, p in enumerate(points):
        ids.setdefault(design_id(p), (seq, p))

    db = _Store(store)
    db.units = getattr(fn, "units", None) or {}
    try:
        if not resume and db.count():  # refused before anything is written
            raise ValueError(f"the store {str(db.path)!r} already holds {db.count()} "
                             "designs; pass resume=True (--resume) to continue that sweep, or "
                             "choose another store")
        db.acquire()
        stored_eval = db.get_meta("evaluator")
        existing = db.statuses()
        if existing and not resume:
            raise ValueError(f"the store {str(db.path)!r} already holds {len(existing)} "
                             "designs; pass resume=True (--resume) to continue that sweep, or "
                             "choose another store")
        if resume and stored_eval is not None and stored_eval != name:
            raise ValueError(f"the store {str(db.path)!r} was written by evaluator "
                             f"{stored_eval!r}, not {name!r}; choose another store")
        db.set_meta("evaluator", name)
        db.set_meta("spec", json.dumps(spec_dict if spec_dict is not None
                                       else {"points": len(points)}))
        skip = {"ok", "invalid"} if retry_failed else {"ok", "invalid", "failed"}
        todo = [(did, seq, p) for did, (seq, p) in ids.items()
                if existing.get(did) not in skip]
        n_skipped = len(ids) - len(todo)
        counts = {s: 0 for s in STATUSES}
        for did in ids:
            if existing.get(did) in skip:
                counts[existing[did]] += 1
        bar = _progress_bar(len(ids), n_skipped, progress)

        def record(did, seq, p, rec):
            if outputs is not None:
                rec = dict(rec)
                missing = [o for o in outputs if o not in rec["outputs"]]
                rec["outputs"] = {o: rec["outputs"].get(o) for o in outputs}
                if rec["status"] == "ok" and missing:
                    rec["status"] = "failed"
                    rec["error"] = (f"the evaluator did not return the outputs {missing}")
            db.write(did, seq, full_inputs(fn, p), rec)
            counts[rec["status"]] += 1
            bar.set_postfix(ok=counts["ok"], failed=counts["failed"],
                            invalid=counts["invalid"], refresh=False)
            bar.update(1)

        try:
            if not todo:
                pass
            elif client is not None or scheduler is not None:
                _run_dask(task_fn, todo, record, client, scheduler, timeout,
                          threads_per_worker)
            elif (workers or _default_workers()) == 1:
                for did, seq, p in todo:
                    record(did, seq, p, run_point(task_fn, p, timeout))
            else:
                _run_pool(task_fn, todo, record, workers or _default_workers(), timeout,
                          threads_per_worker)
        finally:
            bar.close()
        return SweepResult(db.path, len(ids), len(todo), n_skipped, counts["ok"],
                           counts["failed"], counts["invalid"],
                           time.perf_counter() - t_start, name)
    finally:
        db.release()
        db.close()


def full_inputs(fn, point: Mapping) -> dict:
    """Every input of a design as the evaluator used it (see "Inputs recorded" in the module
    docstring): ``fn.resolve(point)``, else ``fn.defaults`` under the point, else the point.
    A point that ``resolve`` refuses keeps the defaults merged under it."""
    point = dict(point)
    defaults = getattr(fn, "defaults", None) or {}
    resolve = getattr(fn, "resolve", None)
    if resolve is not None:
        try:
            return {**point, **dict(resolve(dict(point)))}
        except Exception:  # noqa: BLE001 - an invalid point is recorded as given (+ defaults)
            pass
    return {**dict(defaults), **point}


def _crash_record(message: str) -> dict:
    return {"status": "failed", "error": message, "outputs": {}, "wall_time": 0.0,
            "worker": None}


#: Points in flight per worker of a local pool: one running and one queued behind it, so a
#: worker that finishes starts its next point at once instead of waiting for this process
#: to record the result and send another.
_IN_FLIGHT_PER_WORKER = 2


def _run_pool(task_fn, todo, record, workers: int, timeout, threads) -> None:
    """Local worker processes, at most ``_IN_FLIGHT_PER_WORKER * workers`` points in flight.

    A worker that dies breaks the pool and every point in flight with it. Those points are
    suspects: each runs alone in a single-worker pool; the one that breaks that pool is
    'failed' (:data:`_DIED`), the others are recorded as they finish. Then a fresh pool takes
    the points not yet started. Every break removes at least the points in flight from the
    queue, so the loop ends."""
    from collections import deque

    pending = deque(todo)
    while pending:
        suspects = _pool_pass(task_fn, pending, record, workers, timeout, threads,
                              _IN_FLIGHT_PER_WORKER * workers)
        queue = deque(suspects)
        while queue:  # one at a time: a break names its culprit
            for did, seq, p in _pool_pass(task_fn, queue, record, 1, timeout, threads, 1):
                record(did, seq, p, _crash_record(_DIED))


def _pool_pass(task_fn, pending, record, workers: int, timeout, threads,
               max_in_flight: int) -> list:
    """Run points from the deque ``pending`` (taken from its left) in one pool of
    ``workers`` processes, at most ``max_in_flight`` submitted at a time, until it is empty
    or the pool breaks; returns the points that were in flight when it broke."""
    from concurrent.futures.process import BrokenProcessPool

    in_flight: dict = {}
    broken: list = []

    def collect(fut) -> None:
        """Record a finished future's point, or keep it for a rerun if its pool broke."""
        did, seq, p = in_flight.pop(fut)
        try:
            rec = fut.result()
        except BrokenProcessPool:
            broken.append((did, seq, p))
            return
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable point
            rec = _crash_record(_short_traceback(exc))
        record(did, seq, p, rec)

    with cf.ProcessPoolExecutor(max_workers=max(1, min(workers, len(pending))),
                                mp_context=_mp_context(_evaluator_module(task_fn)),
                                initializer=_pool_initializer,
                                initargs=(task_fn, threads)) as pool:
        try:
            while pending or in_flight:
                while pending and len(in_flight) < max_in_flight and not broken:
                    item = pending.popleft()
                    try:
                        fut = pool.submit(run_point, task_fn, item[2], timeout, threads)
                    except BrokenProcessPool:
                        pending.appendleft(item)
                        broken.append(None)
                        break
                    in_flight[fut] = item
                if not in_flight:
                    break
                done, _ = cf.wait(in_flight, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    collect(fut)
                if broken:  # every other future of a broken pool fails too: collect them
                    for fut in list(in_flight):
                        collect(fut)
                    break
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return [b for b in broken if b is not None]


def _run_dask(task_fn, todo, record, client, scheduler, timeout, threads) -> None:
    distributed = _optional("dask.distributed", "dask")
    Client, as_completed = distributed.Client, distributed.as_completed

    own = client is None
    if own:
        client = Client(scheduler)
    try:
        info, futures = {}, []
        for did, seq, p in todo:
            fut = client.submit(run_point, task_fn, p, timeout, threads, pure=False,
                                key=f"rodmag-sweep-{did}-{os.urandom(4).hex()}")
            info[fut.key] = (did, seq, p)
            futures.append(fut)
        for fut in as_completed(futures):
            did, seq, p = info[fut.key]
            try:
                rec = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker
                rec = _crash_record(_short_traceback(exc))
            record(did, seq, p, rec)
            fut.release()
    finally:
        if own:
            client.close()


# ============================================================================ SWEEP.toml
_TOP_KEYS = {"name": str, "description": str, "sweep": dict, "parameters": dict, "fixed": dict}
_SWEEP_KEYS = {"method": str, "n": int, "seed": int, "evaluator": str, "store": str,
               "outputs": list, "workers": int, "timeout": (int, float), "retry_failed": bool}
_PARAM_KEYS = {"values": list, "choices": list, "low": (int, float), "high": (int, float),
               "num": int, "log": bool, "integer": bool}


def _type_name(t) -> str:
    names = {str: "a string", int: "an integer", float: "a number", bool: "true or false",
             list: "a list", dict: "a table"}
    if isinstance(t, tuple):
        return "a number"
    return names.get(t, t.__name__)


def _check_table(table, allowed: dict, where: str) -> None:
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table, got {table!r}")
    for key, value in table.items():
        if key not in allowed:
            raise ValueError(f"{where}: unknown key {key!r}; valid keys: {sorted(allowed)}")
        t = allowed[key]
        ok = isinstance(value, t) and not (isinstance(value, bool) and t in (int, (int, float)))
        if not ok:
            raise ValueError(f"{where}.{key} must be {_type_name(t)}, got {value!r}")


def load_spec(path, default_evaluator=None, *, allow_any_evaluator: bool = False,
              max_memory: float | None = None) -> tuple[SweepSpec, dict]:
    """Read a SWEEP.toml: the :class:`SweepSpec` and the run settings of its ``[sweep]`` table.

    The file::

        [sweep]                    # all optional but n for random/lhs
        method = "grid"            # grid | random | lhs
        n = 100                    # samples (random, lhs)
        seed = 0
        evaluator = "lattice"      # a registered name; default: ``default_evaluator``
        store = "results.sqlite"   # relative to the working folder; default: <file stem>.sqlite
        outputs = ["poisson_ratio", "converged"]   # default: all
        workers = 2                # default: all cores
        timeout = 60.0             # s per design

        [parameters.alpha_deg]     # one table per swept parameter:
        values = [50, 60, 70]      #   values (or choices) = [...]
        [parameters.t]             #   or low, high (+ num for a grid; log, integer)
        low = 0.8e-3
        high = 1.2e-3
        num = 3

        [fixed]                    # passed unchanged with every point
        nx = 6

    Unknown keys and wrong types raise ValueError naming the key and the valid choices; so do
    parameter names the evaluator does not declare (its ``parameters`` attribute), and outputs
    it does not give (its ``outputs`` attribute). The evaluator must be a registered name
    (:func:`resolve_evaluator`) unless ``allow_any_evaluator``; ``default_evaluator`` comes
    from the caller's code and is trusted. A spec whose points exceed the memory limit is
    refused (:meth:`SweepSpec.check_size`).

    Returns
    -------
    spec : SweepSpec
    settings : dict with ``evaluator``, ``store`` (str or None), ``outputs``, ``workers``,
        ``timeout``, ``retry_failed``.
    """
    path = Path(path)
    doc = read_toml(path, "sweep file")
    _check_table(doc, _TOP_KEYS, str(path))
    table = doc.get("sweep", {})
    _check_table(table, _SWEEP_KEYS, "[sweep]")
    method = table.get("method", "grid")
    if method not in METHODS:
        raise ValueError(f"[sweep].method must be one of {list(METHODS)}, got {method!r}")
    evaluator = table.get("evaluator", default_evaluator)
    if evaluator is None:
        raise ValueError(f"{path}: [sweep].evaluator is not given and no default evaluator was "
                         "passed; name one as 'package.module:function'")
    if "evaluator" in table:
        fn = resolve_evaluator(evaluator, allow_any=allow_any_evaluator)
    else:
        fn = resolve_evaluator(evaluator, allow_any=True)  # the caller's own default
    declared = getattr(fn, "parameters", None)
    outputs = table.get("outputs")
    if outputs is not None:
        if not all(isinstance(o, str) for o in outputs):
            raise ValueError(f"[sweep].outputs must be a list of strings, got {outputs!r}")
        known = getattr(fn, "outputs", None)
        for o in outputs if known is not None else ():
            if o not in known:
                raise ValueError(f"[sweep].outputs: unknown output {o!r}; valid outputs: "
                                 f"{sorted(known)}")
    ptable = doc.get("parameters", {})
    if not ptable:
        raise ValueError(f"{path}: no [parameters.NAME] table; a sweep needs at least one")
    params = []
    for pname, ptab in ptable.items():
        where = f"[parameters.{pname}]"
        if declared is not None and pname not in declared:
            raise ValueError(f"{where}: unknown parameter {pname!r}; valid parameters: "
                             f"{sorted(declared)}")
        _check_table(ptab, _PARAM_KEYS, where)
        kw = dict(ptab)
        if "choices" in kw:
            if "values" in kw:
                raise ValueError(f"{where}: give values or choices, not both")
            kw["values"] = kw.pop("choices")
        try:
            params.append(Parameter(pname, **kw))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: {exc}") from None
        if method == "grid" and "values" not in kw and "num" not in kw:
            raise ValueError(f"{where}: a grid over low/high needs num (the number of "
                             "values), or give values = [...]")
    fixed = doc.get("fixed", {})
    for fname in fixed:
        if declared is not None and fname not in declared:
            raise ValueError(f"[fixed]: unknown parameter {fname!r}; valid parameters: "
                             f"{sorted(declared)}")
    try:
        spec = SweepSpec(tuple(params), method=method, n=table.get("n"),
                         seed=table.get("seed", 0), fixed=fixed)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None
    try:
        spec.check_size(max_memory)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if "evaluator" not in table:
        evaluator = fn  # trusted: passed on as the callable, not as a name to check again
    settings = {"evaluator": evaluator, "store": table.get("store"), "outputs": outputs,
                "workers": table.get("workers"), "timeout": table.get("timeout"),
                "retry_failed": table.get("retry_failed", False)}
    return spec, settings


def run_sweep_file(path, *, default_evaluator=None, scheduler: str | None = None,
                   resume: bool = False, out=None, workers: int | None = None,
                   progress: bool = True, allow_any_evaluator: bool = False,
                   max_memory: float | None = None) -> SweepResult:
    """``rodmag sweep SWEEP.toml [--scheduler ADDRESS] [--resume] [--out FILE]``.

    ``out`` overrides ``[sweep].store`` (default ``<file stem>.sqlite`` in the working
    folder), ``workers`` overrides ``[sweep].workers``; with a ``scheduler`` the file's
    ``workers`` is not used. See :func:`load_spec` for the file and :func:`sweep` for the run.
    """
    path = Path(path)
    spec, st = load_spec(path, default_evaluator, allow_any_evaluator=allow_any_evaluator,
                         max_memory=max_memory)
    store = out if out is not None else st["store"] or f"{path.stem}.sqlite"
    if scheduler is None and workers is None:
        workers = st["workers"]
    return sweep(st["evaluator"], spec, store=store, workers=workers, scheduler=scheduler,
                 resume=resume, progress=progress, timeout=st["timeout"],
                 outputs=st["outputs"], retry_failed=st["retry_failed"],
                 allow_any_evaluator=allow_any_evaluator, max_memory=max_memory)
