"""First-run honesty: the compile notice before compiling, compile time apart from solve
times, progress callbacks (rodmag.app.warmup, the CLI, cases.run_case)."""

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rodmag.app import cases, cli, warmup

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
COLD = warmup.CacheState(kernels=5, indexed=0, stale=0, folder=Path("/nowhere"))
WARM = warmup.CacheState(kernels=5, indexed=5, stale=0, folder=Path("/nowhere"))


def test_cache_state_sees_the_engine_kernels():
    state = warmup.kernel_cache_state()
    assert state.kernels >= 10  # so3, _linalg, element, assembly, system
    assert state.folder is not None


def test_cold_when_stale_or_empty():
    assert COLD.cold and not WARM.cold
    assert warmup.CacheState(5, 4, 1, None).cold  # one index older than its source
    assert not warmup.CacheState(0, 0, 0, None).cold
    assert not warmup.CacheState(5, 0, 0, None, jit_disabled=True).cold


def test_workers_get_absolute_cache_and_path_entries(tmp_path, monkeypatch):
    """The workers run in another folder: a relative NUMBA_CACHE_DIR or PYTHONPATH entry of
    the caller is handed to them made absolute (else their compile would go elsewhere)."""
    seen = []

    class Proc:
        def __init__(self, args, env, cwd, **kw):
            seen.append((env, cwd))

        def wait(self, timeout=None):
            return 0

        def poll(self):
            return 0

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("NUMBA_CACHE_DIR", "relcache")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(["lib", str(tmp_path / "abs")]))
    monkeypatch.setattr(warmup.subprocess, "Popen", Proc)
    assert warmup._compile_side_by_side(("elements",)) is True
    env, cwd = seen[0]
    assert env["NUMBA_CACHE_DIR"] == str(tmp_path / "relcache")
    paths = env["PYTHONPATH"].split(os.pathsep)
    assert paths[0] == cwd != str(tmp_path)  # the package's parent folder leads
    assert paths[1:] == [str(tmp_path / "lib"), str(tmp_path / "abs")]


class _FakeWorker:
    """A stand-in for ``subprocess.Popen``: records its start and its wait, exits 0."""

    started: list = []

    def __init__(self, args, **kw):
        self.waited = False
        _FakeWorker.started.append(self)

    def wait(self, timeout=None):
        self.waited = True
        return 0

    def poll(self):
        return 0


def test_a_failing_part_here_still_waits_for_the_worker(monkeypatch):
    """The part compiled in this process raising does not stop the warm-up: the worker is
    waited for, the result is False, and the tiny solves then compile what is missing."""
    _FakeWorker.started = []
    monkeypatch.setattr(warmup.subprocess, "Popen", _FakeWorker)

    def here():
        raise RuntimeError("a kernel failed to compile")

    assert warmup._compile_side_by_side(("elements",), here=here) is False
    assert len(_FakeWorker.started) == 1 and _FakeWorker.started[0].waited


def test_no_worker_process_still_compiles_here(monkeypatch):
    """No process can be started (OSError): the part here still runs; the result is
    False, so that nothing relies on the worker's part."""
    def refuse(*a, **k):
        raise OSError("no more processes")

    monkeypatch.setattr(warmup.subprocess, "Popen", refuse)
    ran = []
    assert warmup._compile_side_by_side(("elements",), here=lambda: ran.append(1)) is False
    assert ran == [1]
    ran.clear()
    _FakeWorker.started = []
    monkeypatch.setattr(warmup.subprocess, "Popen", _FakeWorker)
    assert warmup._compile_side_by_side(("elements",), here=lambda: ran.append(1)) is True
    assert ran == [1] and _FakeWorker.started[0].waited


def _fake_dispatcher(name, index):
    """What kernel_cache_state reads of a cached numba dispatcher: its function's name and
    its index file."""
    from types import SimpleNamespace

    return SimpleNamespace(py_func=SimpleNamespace(__name__=name), _cache=SimpleNamespace(
        _cache_file=SimpleNamespace(_index_path=str(index))))


def test_a_stale_index_is_deleted_so_the_next_run_is_warm(tmp_path, monkeypatch):
    """An index older than its source (an upgrade) makes the cache cold; warming deletes it,
    so a kernel the warm-up never runs does not make every later run cold again (and the
    cache is not said to be unwritable)."""
    import time
    from types import SimpleNamespace

    source, used, unused = (tmp_path / "kernels.py", tmp_path / "used.nbi",
                            tmp_path / "unused.nbi")
    for f in (used, unused):
        f.write_text("index")
    old = time.time() - 100.0
    for f in (used, unused):
        os.utime(f, (old, old))
    source.write_text("# newer than both indexes")
    mod = SimpleNamespace(__name__="rodmag.fake", __file__=str(source))
    monkeypatch.setattr(warmup, "_dispatchers", lambda: iter([
        (mod, _fake_dispatcher("used", used)), (mod, _fake_dispatcher("unused", unused))]))
    state = warmup.kernel_cache_state()
    assert state.cold and state.stale == 2 and set(state.stale_files) == {used, unused}
    monkeypatch.setattr(warmup, "_idle_cores", lambda: 0.0)
    monkeypatch.setattr(warmup, "_tiny_solve", lambda *a: used.write_text("recompiled"))
    stream = io.StringIO()
    warmup.warm_up(stream)
    assert not unused.exists() and used.exists()
    assert "could not be written" not in stream.getvalue()
    assert not warmup.kernel_cache_state().cold  # the next run is silent


def test_empty_cache_folder_is_cold(tmp_path):
    """Only inspects (no compilation): a fresh NUMBA_CACHE_DIR holds no index."""
    code = "from rodmag.app.warmup import kernel_cache_state as k; print(k().cold)"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    assert out.stdout.strip() == "True"


def test_notice_comes_before_compiling(monkeypatch):
    stream = io.StringIO()
    seen = []
    states = iter([COLD, WARM])
    monkeypatch.setattr(warmup, "kernel_cache_state", lambda *a: next(states))
    monkeypatch.setattr(warmup, "_idle_cores", lambda: 2.0)
    monkeypatch.setattr(warmup, "_compile_side_by_side",
                        lambda *a, **k: seen.append(("workers", stream.getvalue())) or True)
    monkeypatch.setattr(warmup, "_tiny_solve",
                        lambda *a: seen.append(("here", stream.getvalue())))
    warmup.warm_up(stream)
    notice = "compiling kernels (first run only) ...\n"
    assert seen == [("workers", notice), ("here", notice)]
    assert "not included in the solve times" in stream.getvalue()


@pytest.mark.parametrize("cores, idle", [(1, 1.0), (2, 0.5), (None, 1.0)])
def test_one_idle_core_compiles_in_this_process(monkeypatch, cores, idle):
    """One core, or two with one of them busy: the worker would not run beside this
    process."""
    seen = []
    states = iter([COLD, WARM])
    monkeypatch.setattr(warmup, "kernel_cache_state", lambda *a: next(states))
    monkeypatch.setattr(warmup.os, "cpu_count", lambda: cores)
    jiffies = iter([(0.0, 0.0), (100.0 * idle / (cores or 1), 100.0)])
    monkeypatch.setattr(warmup, "_cpu_times", lambda: next(jiffies))
    monkeypatch.setattr(warmup, "_compile_side_by_side",
                        lambda *a, **k: seen.append("workers"))
    monkeypatch.setattr(warmup, "_tiny_solve", lambda *a: seen.append("here"))
    warmup.warm_up(io.StringIO())
    assert seen == ["here"]


def test_workers_import_this_package_not_the_callers_folder(tmp_path, monkeypatch):
    """A compile worker started from a folder holding another ``rodmag`` (a source checkout
    after ``pip install .``, or anything else) imports this package, not that one: ``-m``
    would put the caller's folder first on sys.path, and the workers' compile went into the
    other copy's cache (or ran foreign code)."""
    marker = tmp_path / "foreign-code-ran"
    (tmp_path / "rodmag").mkdir()
    (tmp_path / "rodmag" / "__init__.py").write_text(
        f"open({str(marker)!r}, 'w').close()\nraise SystemExit(7)\n")
    monkeypatch.chdir(tmp_path)
    # an unknown part: this package's worker exits with its usage message (False)
    assert warmup._compile_side_by_side(("no-such-part",)) is False
    assert not marker.exists()


def test_idle_cores_reads_the_machine():
    """Between 0 and the cores; a busy loop in a thread takes about a core away."""
    import threading

    cores = os.cpu_count() or 1
    idle = warmup._idle_cores(0.2)
    assert 0.0 <= idle <= cores + 1e-9
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            pass

    t = threading.Thread(target=spin)
    t.start()
    try:
        busy = warmup._idle_cores(0.3)
    finally:
        stop.set()
        t.join()
    assert busy <= cores - 0.5


def test_failed_or_slow_workers_report_false():
    """A worker that exits with an error, or outlives the timeout (it is stopped), makes the
    side-by-side compile report failure (warm_up then compiles in its own process)."""
    import time

    assert warmup._compile_side_by_side(("no-such-part",)) is False
    t0 = time.perf_counter()
    assert warmup._compile_side_by_side(("elements",), timeout=0.05) is False
    assert time.perf_counter() - t0 < 30.0  # stopped, not waited for


def test_unwritable_cache_is_said(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(warmup, "kernel_cache_state", lambda *a: COLD)
    monkeypatch.setattr(warmup, "_compile_side_by_side", lambda *a, **k: True)
    monkeypatch.setattr(warmup, "_tiny_solve", lambda *a: None)
    warmup.warm_up(stream)
    assert "every run compiles" in stream.getvalue()


def test_warm_cache_is_silent(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(warmup, "kernel_cache_state", lambda *a: WARM)
    spent = warmup.warm_up(stream)
    assert spent < warmup.NOTICE_SECONDS or stream.getvalue().startswith("kernels loaded")
    if spent < warmup.NOTICE_SECONDS:
        assert stream.getvalue() == ""


def test_cli_prints_the_notice_on_stderr(tmp_path, capsys, monkeypatch):
    states = iter([COLD, WARM])
    monkeypatch.setattr(warmup, "kernel_cache_state", lambda *a: next(states))
    monkeypatch.setattr(warmup, "_compile_side_by_side", lambda *a, **k: True)
    assert cli.main(["cantilever", "--elements", "4", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr()
    assert "compiling kernels (first run only)" in out.err
    assert "compiling" not in out.out


def _small_case(tmp_path) -> Path:
    text = (EXAMPLES / "s4_magnetic.toml").read_text()
    text = text.replace("elements_per_strut = 8", "elements_per_strut = 2")
    case = tmp_path / "case.toml"
    case.write_text(text.replace("nx = 6", "nx = 2").replace("ny = 6", "ny = 2"))
    return case


def test_run_case_stages_and_warm_order(tmp_path):
    calls = []
    cases.run_case(_small_case(tmp_path), tmp_path / "o", progress=calls.append,
                   warm=lambda: calls.append("warm"))
    assert calls == [cases.STAGES[0], "warm", *cases.STAGES[1:]]


def test_bad_case_refused_before_warming(tmp_path):
    case = tmp_path / "bad.toml"
    case.write_text("[lattice]\nnx = -1\n")
    calls = []
    with pytest.raises(ValueError):
        cases.run_case(case, tmp_path / "o", warm=lambda: calls.append("warm"))
    assert calls == []


def test_validate_passes_a_progress_callback_when_offered(tmp_path, monkeypatch):
    import validation.report as report

    seen = {}

    class Report:
        path, failures, ok = tmp_path / "report.md", [], True

    def fake(out_dir, quick=False, progress=None):
        seen["progress"] = progress
        for name in ("S7", "Unit cell"):
            if progress is not None:
                progress(name)
        return Report()

    monkeypatch.setattr(report, "run_validation", fake)
    assert cli.main(["validate", "--out", str(tmp_path), "--quick"]) == 0
    assert callable(seen["progress"])
    assert cli.main(["validate", "--out", str(tmp_path), "--no-progress"]) == 0
    assert seen["progress"] is None


#: A first run's prelude: side by side whatever the load, and every compile this process
#: makes recorded in ``n``, with "|" where the tiny solves begin.
_COUNTING = (
    "from rodmag.app import warmup\n"
    "warmup._idle_cores = lambda: 2.0\n"
    "from numba.core import event\n"
    "n = []\n"
    "class Count(event.Listener):\n"
    "    def on_start(self, ev): pass\n"
    "    def on_end(self, ev): n.append(ev.data['dispatcher'].py_func.__qualname__)\n"
    "event.register('numba:compile', Count())\n"
    "tiny = warmup._tiny_solve\n"
    "def counted(*a, **k):\n"
    "    n.append('|')\n"
    "    tiny(*a, **k)\n"
    "warmup._tiny_solve = counted\n")


@pytest.mark.slow
def test_real_first_run_compiles_once(tmp_path):
    """A fresh numba cache: the notice, then the compile; the second run is silent."""
    code = "from rodmag.app.warmup import warm_up; warm_up()"
    # the first run compiles side by side whatever the load, and records what this process
    # itself compiles: the planar part while the worker compiles the 3D one, then nothing in
    # the tiny solves, which only load the worker's kernels (the split into the parts is
    # complete)
    first_code = _COUNTING + code + "\nprint(repr(n))"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    first = subprocess.run([sys.executable, "-c", first_code], env=env, capture_output=True,
                           text=True, timeout=900, check=True)
    assert first.stderr.startswith("compiling kernels (first run only)")
    assert "kernels compiled in" in first.stderr
    import ast

    compiled = ast.literal_eval(first.stdout.strip().splitlines()[-1])
    here, tiny = compiled[:compiled.index("|")], compiled[compiled.index("|") + 1:]
    assert tiny == [], tiny
    assert "_planar_range" in here and "_block_numeric_3" in here
    # kernels a planar solve never needs (the shared ones, compiled by the worker first, are
    # loaded here when it is done in time, and compiled here otherwise: a race for time only)
    worker_only = {"_assemble_range", "_position_range", "_block_solve_any"}
    assert not worker_only & set(here), here
    second = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                            text=True, timeout=600, check=True)
    assert "compiling" not in second.stderr


def test_missing_marker_kernels_make_the_cache_cold(tmp_path, monkeypatch):
    """A marker kernel without an index makes the cache cold; other kernels without one do
    not; every marker names a cached engine kernel the state inspects."""
    from types import SimpleNamespace

    assert warmup.CacheState(5, 5, 0, None, missing=1).cold
    assert not warmup.CacheState(5, 5, 0, None, missing=0).cold
    names = {f"{m.__name__}.{d.py_func.__name__}" for m, d in warmup._dispatchers()}
    for markers in warmup.MARKERS.values():
        assert set(markers) <= names
    source = tmp_path / "kernels.py"
    source.write_text("# older than the index")
    have = tmp_path / "have.nbi"
    have.write_text("index")
    mod = SimpleNamespace(__name__="rodmag.fake", __file__=str(source))
    monkeypatch.setattr(warmup, "_dispatchers", lambda: iter([
        (mod, _fake_dispatcher("have", have)),
        (mod, _fake_dispatcher("marker", tmp_path / "none.nbi")),
        (mod, _fake_dispatcher("other", tmp_path / "none2.nbi"))]))
    assert not warmup.kernel_cache_state().cold
    assert not warmup.kernel_cache_state(("rodmag.fake.other2",)).cold
    state = warmup.kernel_cache_state(("rodmag.fake.marker",))
    assert state.cold and state.missing == 1 and state.indexed == 1


def test_the_demo_warms_up_the_planar_kernels_only(monkeypatch, tmp_path):
    seen = []

    class Stop(Exception):
        pass

    def fake(*a, **k):
        seen.append(k)
        raise Stop

    monkeypatch.setattr(cli, "warm_up", fake)
    code = cli.main(["demo", "--out", str(tmp_path / "d"), "--no-progress"])
    assert code != 0  # stopped right after the warm-up call
    assert seen == [{"planar_only": True}]


@pytest.mark.slow
def test_planar_only_warm_up_then_the_3d_part(tmp_path):
    """A fresh cache: the planar-only warm-up (``rodmag demo``) compiles no 3D kernel and its
    tiny solves compile nothing; a full warm-up afterwards finds the 3D kernels missing,
    says so and compiles them; a third run is silent."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    first_code = _COUNTING + "warmup.warm_up(planar_only=True)\nprint(repr(n))"
    first = subprocess.run([sys.executable, "-c", first_code], env=env, capture_output=True,
                           text=True, timeout=900, check=True)
    assert first.stderr.startswith("compiling kernels (first run only)")
    import ast

    compiled = ast.literal_eval(first.stdout.strip().splitlines()[-1])
    assert compiled[compiled.index("|") + 1:] == []
    # this process compiles the planar System's kernels (the worker, the factorisation's)
    assert "_planar_range" in compiled and "_assemble_range" not in compiled
    indexes = [p.name for p in tmp_path.rglob("*.nbi")]
    assert any("_planar_range" in i for i in indexes)
    assert any("_block_numeric_3" in i for i in indexes)
    assert any("_block_numeric_2" in i for i in indexes)
    assert not any("_assemble_range" in i for i in indexes)
    full = "from rodmag.app.warmup import warm_up; warm_up()"
    second = subprocess.run([sys.executable, "-c", full], env=env, capture_output=True,
                            text=True, timeout=900, check=True)
    assert second.stderr.startswith("compiling kernels (first run only)")
    assert any("_assemble_range" in p.name for p in tmp_path.rglob("*.nbi"))
    third = subprocess.run([sys.executable, "-c", full], env=env, capture_output=True,
                           text=True, timeout=600, check=True)
    assert "compiling" not in third.stderr


def test_the_warm_up_compiles_what_a_system_calls_with_the_same_types(monkeypatch):
    """The 3D worker's rigid-body check kernels and generic block solve, and the
    factorisation part's block kernels and backward-error check are compiled (the latter
    needs an indefinite matrix: an SPD one's solves are not checked) with the argument
    types a System, its solves and its results use: a 3D System built, its tangent
    factorised by blocks of 3 and an indefinite one solved afterwards, add no signature;
    nor does a solve whose result's rotation is read (numpy since the eighth pass)."""
    import numpy as np
    import scipy.sparse as sp

    import rodmag as rm
    from rodmag import _blockldl, linsolve, system

    warmup._compile_elements()
    checks = []
    check = linsolve._backward_ok
    monkeypatch.setattr(linsolve, "_backward_ok", lambda *a: checks.append(1) or check(*a))
    warmup._compile_factorisation()
    assert checks  # the warm-up ran a checked solve
    monkeypatch.undo()
    kernels = (system._components, system._affine_points, linsolve._residual,
               linsolve._max_row_abs_sum, _blockldl._block_numeric_3, _blockldl._block_solve_3,
               _blockldl._block_solve_any)
    assert all(len(k.signatures) == 1 for k in kernels)
    rm.System(*warmup._tiny_cantilever(True))  # the planar part's System
    assert all(len(k.signatures) == 1 for k in kernels)
    net = rm.Network()
    ids = net.add_nodes([[0.0, 0, 0], [0.01, 0, 0], [0.01, 0.01, 0]])
    sec = rm.RectSection(width=1e-3, depth=1e-3)
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    net.add_rods(ids[:2], ids[1:], section=sec, material=mat, elements=3)
    net.fix(ids[0], "x", "y", "z", "rx", "ry", "rz")
    S = rm.System(net)
    K = S.evaluate(S.initial_state(), 0.0)[1]
    spd = linsolve.factorize(K)  # blocks of 3 (a 3D node's 6 DOFs split in two)
    assert spd.kernel == "blocked" and spd.negative_pivots == 0 and spd._sym.block.b == 3
    spd.solve(np.ones(K.shape[0]))
    Ks = sp.csr_matrix(K - 1.01 * abs(K).max() * sp.identity(K.shape[0]))
    Ks.sort_indices()
    f = linsolve.factorize(Ks)
    assert f.negative_pivots > 0
    f.solve(np.ones(K.shape[0]))
    rm.solve(net, rm.UniformField([0.0, 0.0, 0.0])).rotation_vector(ids[1])
    assert all(len(k.signatures) == 1 for k in kernels)


def test_the_planar_worker_compiles_the_relaxations_blocks_of_2_as_a_planar_solve_calls_them(
        monkeypatch):
    """The planar-only worker's blocks of 2 (``_compile_generic_block_solve(2,
    numeric=True)``: the factorisation and the generic solve, called without a
    ``BlockAnalysis``) have the argument types of a planar solve's position relaxation,
    whose factor is blocked with b = 2: the solve adds no signature; and the factor of
    [[4, 1], [1, 4]] that call makes is its LDL^T (D = 4, 15/4)."""
    import numpy as np

    import rodmag as rm
    from rodmag import _blockldl

    warmup._compile_generic_block_solve(2, numeric=True)
    kernels = (_blockldl._block_numeric_2, _blockldl._block_solve_any)
    assert all(len(k.signatures) == 1 for k in kernels)
    V, D = np.empty(4), np.empty(2)
    bad = _blockldl._block_numeric_2(
        np.zeros(2, np.int64), np.zeros(2, np.int64), np.empty(0, np.int32),
        np.arange(4, dtype=np.int64), np.array([4.0, 1.0, 1.0, 4.0]), np.empty(0, np.int64),
        1e-14, V, D)
    assert bad == -1
    np.testing.assert_allclose(D, [4.0, 3.75], rtol=1e-15)
    np.testing.assert_allclose(V[2], 0.25, rtol=1e-15)  # L_21 = 1 / 4
    sizes = []
    original = _blockldl._block_numeric
    monkeypatch.setattr(_blockldl, "_block_numeric",
                        lambda b, *args: sizes.append(b) or original(b, *args))
    res = rm.solve(*warmup._tiny_cantilever(True))
    assert res.converged and res.system.planar
    assert 2 in sizes  # the position relaxation factorised blocks of 2
    assert all(len(k.signatures) == 1 for k in kernels)
