"""Sweeps that cannot be turned against the user: the evaluator registry, a design that kills
its worker, timeouts off the main thread, one sweep per store, stores that are not stores,
sizes checked before allocating."""

import socket
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from rodmag.app import cli, designs
from rodmag.app import sweep as sw
from rodmag.app.sweep import Parameter, SweepSpec, load_spec, read_store, sweep
from tests.app._evaluators import double, killer, sleepy

sw.register_evaluator("double", double)


def _write(path, text):
    path.write_text(text)
    return path


# ------------------------------------------------------------------ the registry
def test_a_sweep_file_cannot_run_shell_commands(tmp_path):
    marker = tmp_path / "pwned"
    f = _write(tmp_path / "evil.toml",
               "[sweep]\nevaluator = 'subprocess:run'\nworkers = 1\n"
               f"[parameters.args]\nvalues = [['touch', '{marker}']]\n")
    with pytest.raises(ValueError, match=r"'subprocess:run' is not a registered evaluator"):
        load_spec(f)
    with pytest.raises(ValueError, match="allow-any-evaluator"):
        sw.run_sweep_file(f, out=tmp_path / "s.sqlite", progress=False)
    assert cli.main(["sweep", str(f), "--out", str(tmp_path / "s.sqlite"),
                     "--no-progress"]) == 2
    assert not marker.exists() and not (tmp_path / "s.sqlite").exists()


def test_an_unregistered_module_is_not_even_imported(tmp_path):
    f = _write(tmp_path / "s.toml", "[sweep]\nevaluator = 'no_such_module_xyz:f'\n"
                                    "[parameters.x]\nvalues = [1]\n")
    with pytest.raises(ValueError, match="not a registered evaluator"):
        load_spec(f)
    # with the flag it is imported (and here fails to import)
    with pytest.raises(ValueError, match="cannot import module 'no_such_module_xyz'"):
        load_spec(f, allow_any_evaluator=True)
    with pytest.raises(ValueError, match="not a registered evaluator"):
        sweep("os:system", [{"x": 1}], store=tmp_path / "x.sqlite", workers=1, progress=False)
    assert not (tmp_path / "x.sqlite").exists()


def test_registered_and_project_names_resolve(tmp_path):
    assert sw.resolve_evaluator("lattice") is designs.evaluate
    assert sw.resolve_evaluator("rodmag.app.designs:evaluate") is designs.evaluate
    assert {"lattice", "rodmag.app.designs:evaluate", "double"} <= set(
        sw.registered_evaluators())
    f = _write(tmp_path / "s.toml", "[sweep]\nevaluator = 'double'\nworkers = 1\n"
                                    "[parameters.x]\nvalues = [1, 2]\n")
    res = sw.run_sweep_file(f, out=tmp_path / "s.sqlite", progress=False)
    assert res.to_dataframe()["y"].tolist() == [2, 4]
    with pytest.raises(TypeError, match="callable"):
        sw.register_evaluator("x", 5)


def test_allow_any_evaluator_flag_on_the_command_line(tmp_path, capsys):
    f = _write(tmp_path / "s.toml", "[sweep]\nevaluator = 'tests.app._evaluators:double'"
                                    "\nworkers = 1\n[parameters.x]\nvalues = [1, 2]\n")
    store = tmp_path / "s.sqlite"
    assert cli.main(["sweep", str(f), "--out", str(store), "--no-progress"]) == 2
    assert "not a registered evaluator" in capsys.readouterr().err and not store.exists()
    assert cli.main(["sweep", str(f), "--out", str(store), "--no-progress",
                     "--allow-any-evaluator"]) == 0
    assert read_store(store).n_ok == 2


def test_sweep_exits_1_when_designs_failed(tmp_path, capsys):
    f = _write(tmp_path / "s.toml", "[sweep]\nevaluator = 'double'\nworkers = 1\n"
                                    "[parameters.x]\nvalues = [1, 2, 3]\n")
    assert cli.main(["sweep", str(f), "--out", str(tmp_path / "s.sqlite"),
                     "--no-progress"]) == 1
    assert "1 of 3 designs failed" in capsys.readouterr().err


# ------------------------------------------------------------------ a design that kills its worker
def test_a_worker_death_fails_that_design_only(tmp_path):
    points = [{"x": x} for x in range(20)]
    res = sweep(killer, points, store=tmp_path / "k.sqlite", workers=2, progress=False)
    df = res.to_dataframe().set_index("x")
    assert (res.n_ok, res.n_failed, res.n_invalid) == (17, 3, 0)
    assert set(df.index[df["status"] == "failed"]) == {7, 13, 17}
    for x in (7, 13):
        assert "worker process died" in df.loc[x, "error"]
    assert "seventeen" in df.loc[17, "error"]
    ok = df[df["status"] == "ok"]
    assert (ok["y"] == 2 * ok.index).all()


# ------------------------------------------------------------------ timeouts off the main thread
def test_timeout_works_in_a_worker_thread():
    box = {}
    th = threading.Thread(target=lambda: box.update(
        rec=sw.run_point(sleepy, {"sleep": 10.0}, timeout=0.2)))
    t0 = time.perf_counter()
    th.start()
    th.join(5.0)
    assert time.perf_counter() - t0 < 3.0
    assert box["rec"]["status"] == "failed" and "timed out" in box["rec"]["error"]
    ok = {}
    th = threading.Thread(target=lambda: ok.update(
        rec=sw.run_point(sleepy, {"sleep": 0.0}, timeout=2.0)))
    th.start()
    th.join(5.0)
    assert ok["rec"]["status"] == "ok"


def test_timeout_on_dask(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        t0 = time.perf_counter()
        res = sweep(sleepy, [{"sleep": 4.0}, {"sleep": 0.0}], store=tmp_path / "d.sqlite",
                    client=client, progress=False, timeout=0.3)
        assert time.perf_counter() - t0 < 3.5
    df = res.to_dataframe().set_index("sleep")
    assert df.loc[4.0, "status"] == "failed" and "timed out" in df.loc[4.0, "error"]
    assert df.loc[0.0, "status"] == "ok"


# ------------------------------------------------------------------ one sweep per store
def _hold(store, pid, host=None):
    con = sqlite3.connect(store)
    con.execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('running', ?)",
                (f'{{"host": "{host or socket.gethostname()}", "pid": {pid}, '
                 f'"started": {time.time()}}}',))
    con.commit()
    con.close()


def test_a_second_sweep_on_a_store_in_use_refuses(tmp_path):
    store = tmp_path / "s.sqlite"
    first = sweep(double, [{"x": 1}, {"x": 2}], store=store, workers=1, progress=False)
    before = read_store(store).to_dataframe()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        _hold(store, live.pid)
        with pytest.raises(ValueError, match=rf"in use by another sweep \(process {live.pid} "
                                             r"on host"):
            sweep(double, [{"x": 1}, {"x": 5}], store=store, workers=1, progress=False,
                  resume=True)
        _hold(store, 1, host="some-other-host")
        with pytest.raises(ValueError, match="'some-other-host'"):
            sweep(double, [{"x": 5}], store=store, workers=1, progress=False, resume=True)
    finally:
        live.kill()
        live.wait()
    import pandas as pd

    pd.testing.assert_frame_equal(read_store(store).to_dataframe(), before)  # nothing lost
    # a dead holder (a killed sweep): taken over
    _hold(store, live.pid)
    res = sweep(double, [{"x": 1}, {"x": 5}], store=store, workers=1, progress=False,
                resume=True)
    assert (res.n_computed, res.n_skipped) == (1, 1) and first.n_ok == 2
    con = sqlite3.connect(store)
    assert con.execute("SELECT value FROM meta WHERE key = 'running'").fetchone() is None
    con.close()


def test_two_concurrent_sweeps_one_refuses_and_nothing_is_lost(tmp_path):
    store = tmp_path / "c.sqlite"
    script = _write(tmp_path / "first.py", (
        "import sys\nsys.path.insert(0, %r)\n"
        "from tests.app._evaluators import sleepy\n"
        "from rodmag.app.sweep import sweep\n"
        "if __name__ == '__main__':\n"
        "    sweep(sleepy, [{'sleep': 0.3, 'k': k} for k in range(8)], store=sys.argv[1],"
        " workers=1, progress=False)\n") % str(Path(__file__).resolve().parents[2]))
    proc = subprocess.Popen([sys.executable, str(script), str(store)])
    try:
        deadline = time.monotonic() + 60
        held = False
        while not held and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            try:
                con = sqlite3.connect(store, timeout=1.0)
                held = con.execute("SELECT 1 FROM meta WHERE key = 'running'").fetchone()
                con.close()
            except sqlite3.OperationalError:
                pass
        assert held, "the first sweep did not start"
        with pytest.raises(ValueError, match=f"process {proc.pid}"):
            sweep(sleepy, [{"sleep": 0.0, "k": k} for k in range(8)], store=store,
                  workers=1, progress=False, resume=True)
    finally:
        assert proc.wait(timeout=60) == 0
    df = read_store(store).to_dataframe()
    assert sorted(df["k"]) == list(range(8)) and (df["status"] == "ok").all()


# ------------------------------------------------------------------ stores that are not stores
def _real_store(path):
    sweep(double, [{"x": x} for x in range(40)], store=path, workers=1, progress=False)
    return path


@pytest.mark.parametrize("make, why", [
    (lambda p: p.write_text("x,y\n1,2\n"), "not an SQLite database"),
    (lambda p: p.write_bytes(_real_store(p.with_name("r.sqlite")).read_bytes()[:1500]),
     "sqlite"),
    (lambda p: p.mkdir(), "it is a folder"),
    (lambda p: sqlite3.connect(p).execute("CREATE TABLE t (a)").connection.commit(),
     "other tables"),
])
def test_not_a_store_is_refused_clearly(tmp_path, make, why):
    store = tmp_path / "s.sqlite"
    make(store)
    before = store.read_bytes() if store.is_file() else None
    with pytest.raises(ValueError, match=rf"not a rodmag sweep store: .*s\.sqlite.*{why}"):
        sweep(double, [{"x": 1}], store=store, workers=1, progress=False)
    with pytest.raises(ValueError, match=r"not a rodmag sweep store"):
        read_store(store)
    if before is not None:
        assert store.read_bytes() == before  # nothing written


def test_empty_file_is_not_a_store_to_read(tmp_path):
    (tmp_path / "e.sqlite").write_bytes(b"")
    with pytest.raises(ValueError, match="not a rodmag sweep store: .*empty"):
        read_store(tmp_path / "e.sqlite")


# ------------------------------------------------------------------ sizes before allocating
def test_a_billion_points_are_refused_before_allocating(tmp_path):
    params = tuple(Parameter(n, low=0.0, high=1.0, num=1000) for n in "abc")
    t0 = time.perf_counter()
    spec = SweepSpec(params)
    assert spec.n_points == 10**9
    with pytest.raises(ValueError, match=r"grid sweep of 1000000000 points needs about "
                                         r"[\d.e+]+ GB"):
        sweep(double, spec, store=tmp_path / "b.sqlite", progress=False)
    lhs = SweepSpec(params, method="lhs", n=10**9)
    with pytest.raises(ValueError, match="needs about"):
        lhs.points()
    assert time.perf_counter() - t0 < 2.0
    assert not (tmp_path / "b.sqlite").exists()
    with pytest.raises(ValueError, match="max_memory limit"):
        SweepSpec((Parameter("x", values=[1, 2]),)).points(max_memory=100)


def test_a_huge_design_is_invalid_not_allocated(tmp_path):
    with pytest.raises(ValueError, match=r"nx = 10000, ny = 10000.*needs about [\d.e+]+ GB"):
        designs.build_design({"nx": 10000, "ny": 10000})
    res = sweep(designs.evaluate, [{"nx": 10000, "ny": 10000}], store=tmp_path / "h.sqlite",
                workers=1, progress=False)
    row = res.to_dataframe().iloc[0]
    assert row["status"] == "invalid" and "needs about" in row["error"]
