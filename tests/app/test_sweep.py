"""Sweeps: sampling, the SQLite store, failures, resume (SIGKILL), local pool and Dask, TOML."""

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rodmag.app import designs
from rodmag.app import sweep as sw
from rodmag.app.sweep import Parameter, SweepSpec, design_id, load_spec, run_sweep_file, sweep

REPO = Path(__file__).resolve().parents[2]
BOOKKEEPING = ["wall_time", "worker", "finished_at"]


# ------------------------------------------------------------------ evaluators (module level,
# so that worker processes import them by reference)
def square(p):
    """y = x^2; x < 0 is invalid, kind 'boom' raises, x == 3 does not converge."""
    x = p["x"]
    if x < 0:
        raise ValueError(f"negative x={x}")
    if p.get("kind") == "boom":
        raise RuntimeError("the evaluator exploded")
    if "log" in p:
        with open(p["log"], "a") as f:
            f.write(f"{x}\n")
    return {"y": x * x, "converged": x != 3, "message": "x = 3 diverges" if x == 3 else "ok",
            "pair": [x, -x], "half": x / 2}


def slow_square(p):
    time.sleep(p.get("sleep", 0.05))
    return {"y": p["x"] ** 2, "root": math.sqrt(p["x"])}


def sleepy(p):
    time.sleep(p["sleep"])
    return {"y": 1.0}


def echo_pid(p):
    return {"y": p["x"] + 1.0}


# sweep files may name only registered evaluators: the ones of these tests
sw.register_evaluator("tests.app.test_sweep:square", square)


def _table(store):
    df = sw.read_store(store).to_dataframe()
    return df.drop(columns=BOOKKEEPING).sort_values("id").reset_index(drop=True)


# ------------------------------------------------------------------ specification
def test_grid_order_and_fixed_values():
    spec = SweepSpec((Parameter("a", values=[1, 2]), Parameter("b", low=0.0, high=1.0, num=3)),
                     fixed={"c": "x"})
    pts = spec.points()
    assert [(p["a"], p["b"]) for p in pts] == [(1, 0.0), (1, 0.5), (1, 1.0),
                                               (2, 0.0), (2, 0.5), (2, 1.0)]
    assert all(p["c"] == "x" for p in pts)
    assert Parameter("n", low=1, high=4, num=4, integer=True).grid_values() == (1, 2, 3, 4)
    g = Parameter("e", low=1e-3, high=1e-1, num=3, log=True).grid_values()
    assert g == pytest.approx((1e-3, 1e-2, 1e-1))


def test_random_and_lhs_are_seeded_bounded_and_stratified():
    params = (Parameter("x", low=2.0, high=3.0), Parameter("k", values=["a", "b"]),
              Parameter("n", low=1, high=4, integer=True))
    for method in ("random", "lhs"):
        a = SweepSpec(params, method=method, n=40, seed=7).points()
        b = SweepSpec(params, method=method, n=40, seed=7).points()
        c = SweepSpec(params, method=method, n=40, seed=8).points()
        assert a == b and a != c
        x = np.array([p["x"] for p in a])
        assert np.all((x >= 2.0) & (x < 3.0))
        assert {p["k"] for p in a} == {"a", "b"}
        assert {p["n"] for p in a} <= {1, 2, 3, 4}
    lhs = SweepSpec(params, method="lhs", n=40, seed=1).points()
    # one sample in each of the 40 strata of x, and each choice exactly 20 times
    strata = np.floor((np.array([p["x"] for p in lhs]) - 2.0) * 40).astype(int)
    assert sorted(strata) == list(range(40))
    assert sum(p["k"] == "a" for p in lhs) == 20
    assert sorted(p["n"] for p in lhs) == sorted([1, 2, 3, 4] * 10)


def test_spec_errors_name_the_problem():
    with pytest.raises(ValueError, match="method must be one of"):
        SweepSpec((Parameter("x", values=[1]),), method="sobol")
    with pytest.raises(ValueError, match="needs n"):
        SweepSpec((Parameter("x", low=0, high=1),), method="lhs")
    with pytest.raises(ValueError, match="'x'.*needs num"):
        SweepSpec((Parameter("x", low=0, high=1),))
    with pytest.raises(ValueError, match="low < high"):
        Parameter("x", low=1, high=0)
    with pytest.raises(ValueError, match="both fixed and swept"):
        SweepSpec((Parameter("x", values=[1]),), fixed={"x": 2})
    with pytest.raises(ValueError, match="distinct"):
        SweepSpec((Parameter("x", values=[1]), Parameter("x", values=[2])))


def test_design_id_is_stable():
    assert design_id({"a": 60, "b": "x"}) == design_id({"b": "x", "a": 60.0})
    assert design_id({"a": np.float64(0.1)}) == design_id({"a": 0.1})
    assert design_id({"a": 0.1}) != design_id({"a": 0.1 + 1e-17 + 1e-16})
    assert len(design_id({"a": 1})) == 16


# ------------------------------------------------------------------ the store
def test_grid_sweep_rows(tmp_path):
    spec = SweepSpec((Parameter("x", values=[0, 1, 2]), Parameter("kind", values=["a", "b"])),
                     fixed={"z": 1.5})
    res = sweep(square, spec, store=tmp_path / "s.sqlite", workers=1, progress=False)
    assert (res.n_points, res.n_computed, res.n_ok, res.n_failed) == (6, 6, 6, 0)
    df = res.to_dataframe()
    assert list(df.columns[:7]) == ["id", "seq", "status", "error", "z", "x", "kind"]
    assert df["seq"].tolist() == list(range(6))
    assert df["x"].tolist() == [0, 0, 1, 1, 2, 2]
    assert df["kind"].tolist() == ["a", "b"] * 3
    assert df["y"].tolist() == [0, 0, 1, 1, 4, 4]
    assert df["half"].tolist() == [0.0, 0.0, 0.5, 0.5, 1.0, 1.0]
    assert df["converged"].dtype == "boolean" and df["converged"].all()
    assert df["pair"].iloc[4] == [2, -2]  # lists come back as lists
    assert (df["status"] == "ok").all() and df["error"].isna().all()
    assert df["id"].tolist() == [design_id(p) for p in spec.points()]
    assert (df["wall_time"] >= 0).all()
    # WAL mode, one row per id
    con = sqlite3.connect(tmp_path / "s.sqlite")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert con.execute("SELECT COUNT(DISTINCT id), COUNT(*) FROM designs").fetchone() == (6, 6)
    con.close()


def test_invalid_and_failed_points_are_recorded_and_the_sweep_goes_on(tmp_path):
    points = [{"x": 1}, {"x": -2}, {"x": 3}, {"x": 4, "kind": "boom"}, {"x": 5}]
    res = sweep(square, points, store=tmp_path / "f.sqlite", workers=1, progress=False)
    assert (res.n_ok, res.n_failed, res.n_invalid) == (2, 2, 1)
    df = res.to_dataframe().set_index("x")
    assert df.loc[-2, "status"] == "invalid" and "negative x=-2" in df.loc[-2, "error"]
    assert df.loc[-2, "error"].startswith("ValueError")
    assert df.loc[3, "status"] == "failed" and df.loc[3, "error"] == "x = 3 diverges"
    assert df.loc[3, "y"] == 9  # the outputs of a non-converged design are kept
    assert df.loc[4, "status"] == "failed" and "RuntimeError: the evaluator exploded" in \
        df.loc[4, "error"]
    assert df.loc[5, "status"] == "ok" and df.loc[5, "y"] == 25


def test_requested_outputs_only(tmp_path):
    res = sweep(square, [{"x": 2}], store=tmp_path / "o.sqlite", workers=1, progress=False,
                outputs=["y"])
    df = res.to_dataframe()
    assert "y" in df and "half" not in df
    res = sweep(square, [{"x": 2}], store=tmp_path / "o2.sqlite", workers=1, progress=False,
                outputs=["nope"])
    assert res.to_dataframe()["status"].tolist() == ["failed"]
    assert "nope" in res.to_dataframe()["error"].iloc[0]


def test_timeout_marks_the_design_failed(tmp_path):
    t0 = time.perf_counter()
    res = sweep(sleepy, [{"sleep": 5.0}, {"sleep": 0.0}], store=tmp_path / "t.sqlite",
                workers=1, progress=False, timeout=0.3)
    assert time.perf_counter() - t0 < 3.0
    df = res.to_dataframe()
    assert df["status"].tolist() == ["failed", "ok"]
    assert "timed out" in df["error"].iloc[0]


def test_resume_skips_finished_points(tmp_path):
    log = tmp_path / "calls.txt"
    store = tmp_path / "r.sqlite"
    points = [{"x": x, "log": str(log)} for x in range(8)]
    first = sweep(square, points[:5], store=store, workers=1, progress=False)
    assert first.n_computed == 5
    with pytest.raises(ValueError, match="resume=True"):
        sweep(square, points, store=store, workers=1, progress=False)
    second = sweep(square, points, store=store, workers=1, progress=False, resume=True)
    assert (second.n_computed, second.n_skipped, second.n_points) == (3, 5, 8)
    calls = log.read_text().split()
    assert sorted(map(int, calls)) == list(range(8))  # each point evaluated exactly once
    third = sweep(square, points, store=store, workers=1, progress=False, resume=True)
    assert third.n_computed == 0 and len(log.read_text().split()) == 8
    # failed points are kept on resume, recomputed with retry_failed
    fourth = sweep(square, points, store=store, workers=1, progress=False, resume=True,
                   retry_failed=True)
    assert fourth.n_computed == 1  # x = 3 did not converge
    assert len(third.to_dataframe()) == 8
    with pytest.raises(ValueError, match="written by evaluator"):
        sweep(slow_square, points, store=store, workers=1, progress=False, resume=True)


def test_export_csv_and_parquet_round_trip(tmp_path):
    spec = SweepSpec((Parameter("x", values=[1, 2, 3, -1]),), fixed={"kind": "a"})
    res = sweep(square, spec, store=tmp_path / "e.sqlite", workers=1, progress=False)
    df = res.to_dataframe()
    pq = pd.read_parquet(res.to_parquet(tmp_path / "e.parquet"))
    pd.testing.assert_frame_equal(pq, df, check_dtype=False)
    csv = pd.read_csv(res.to_csv(tmp_path / "e.csv"))
    assert csv["id"].tolist() == df["id"].tolist()
    assert csv["status"].tolist() == ["ok", "ok", "failed", "invalid"]
    np.testing.assert_array_equal(csv["half"].to_numpy(), df["half"].to_numpy())
    assert json.loads(csv["pair"].iloc[1]) == [2, -2]


# ------------------------------------------------------------------ parallel executors
def test_local_pool_matches_serial(tmp_path):
    spec = SweepSpec((Parameter("x", low=0.0, high=4.0, num=12),))
    serial = sweep(slow_square, spec, store=tmp_path / "a.sqlite", workers=1, progress=False)
    pool = sweep(slow_square, spec, store=tmp_path / "b.sqlite", workers=2, progress=False)
    pd.testing.assert_frame_equal(_table(serial.store), _table(pool.store))
    workers = set(pool.to_dataframe()["worker"])
    # two worker processes, never this one (on a loaded machine one may take every design)
    assert 1 <= len(workers) <= 2 and f"{os.getpid()}" not in " ".join(workers)


def test_dask_local_cluster_matches_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = SweepSpec((Parameter("x", values=[0, 1, 2, 3, -1, 5]),))
    local = sweep(square, spec, store=tmp_path / "local.sqlite", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        on_dask = sweep(square, spec, store=tmp_path / "dask.sqlite", client=client,
                        progress=False)
        by_address = sweep(square, spec, store=tmp_path / "addr.sqlite",
                           scheduler=cluster.scheduler_address, progress=False)
    pd.testing.assert_frame_equal(_table(local.store), _table(on_dask.store))
    pd.testing.assert_frame_equal(_table(local.store), _table(by_address.store))
    assert (on_dask.n_ok, on_dask.n_failed, on_dask.n_invalid) == (4, 1, 1)
    with pytest.raises(ValueError, match="either client or scheduler"):
        sweep(square, spec, store=tmp_path / "x.sqlite", client=object(), scheduler="tcp://x")


_KILL_SCRIPT = """
import sys
sys.path.insert(0, {repo!r})
from rodmag.app.sweep import Parameter, SweepSpec, sweep
from tests.app.test_sweep import slow_square
if __name__ == "__main__":  # worker processes import this module again
    spec = SweepSpec((Parameter("x", low=0.0, high=59.0, num=60),), fixed={{"sleep": 0.05}})
    sweep(slow_square, spec, store=sys.argv[1], workers=2, progress=False)
"""


def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path):
    script = tmp_path / "run_sweep.py"
    script.write_text(textwrap.dedent(_KILL_SCRIPT.format(repo=str(REPO))))
    store = tmp_path / "killed.sqlite"
    proc = subprocess.Popen([sys.executable, str(script), str(store)], cwd=tmp_path,
                            start_new_session=True)
    rows, deadline = 0, time.monotonic() + 60.0
    try:
        while rows < 10 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
            if store.exists():
                try:
                    con = sqlite3.connect(store, timeout=1.0)
                    rows = con.execute("SELECT COUNT(*) FROM designs").fetchone()[0]
                    con.close()
                except sqlite3.OperationalError:  # table not created yet
                    pass
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # its orphaned pool workers
        except ProcessLookupError:
            pass
    assert proc.returncode == -signal.SIGKILL
    con = sqlite3.connect(store)
    killed_at = con.execute("SELECT COUNT(*) FROM designs").fetchone()[0]
    con.close()
    assert 10 <= killed_at < 60, "the sweep must be killed part way"

    spec = SweepSpec((Parameter("x", low=0.0, high=59.0, num=60),), fixed={"sleep": 0.05})
    resumed = sweep(slow_square, spec, store=store, workers=2, progress=False, resume=True)
    assert resumed.n_computed == 60 - killed_at and resumed.n_skipped == killed_at
    reference = sweep(slow_square, spec, store=tmp_path / "ref.sqlite", workers=1,
                      progress=False, timeout=None)
    a, b = _table(store), _table(reference.store)
    assert len(a) == 60 and a["id"].is_unique  # nothing lost, nothing duplicated
    pd.testing.assert_frame_equal(a.drop(columns="seq"), b.drop(columns="seq"))
    assert (a["status"] == "ok").all()


# ------------------------------------------------------------------ SWEEP.toml
def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_run_sweep_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, """
        name = "squares"
        [sweep]
        method = "grid"
        evaluator = "tests.app.test_sweep:square"
        outputs = ["y", "converged"]
        [parameters.x]
        values = [1, 2, 3]
        [parameters.kind]
        choices = ["a"]
        [fixed]
        z = 2
    """)
    res = run_sweep_file(path, workers=1, progress=False)
    assert res.store == Path("s.sqlite") and (tmp_path / "s.sqlite").exists()
    df = res.to_dataframe()
    assert df["y"].tolist() == [1, 4, 9] and set(df.columns) >= {"x", "kind", "z", "y"}
    assert "half" not in df
    again = run_sweep_file(path, workers=1, progress=False, resume=True, out="other.sqlite")
    assert again.n_computed == 3
    resumed = run_sweep_file(path, workers=1, progress=False, resume=True)
    assert resumed.n_computed == 0


EV = "[sweep]\nevaluator = 'tests.app.test_sweep:square'\n"


@pytest.mark.parametrize("text, match", [
    ("[sweep]\nmethd = 'grid'\n[parameters.x]\nvalues = [1]\n",
     r"\[sweep\]: unknown key 'methd'; valid keys: \[.*'method'"),
    ("[sweep]\nmethod = 'sobol'\n[parameters.x]\nvalues = [1]\n",
     r"\[sweep\]\.method must be one of \['grid', 'random', 'lhs'\], got 'sobol'"),
    ("[sweep]\nn = '10'\nmethod = 'lhs'\n[parameters.x]\nlow = 0\nhigh = 1\n",
     r"\[sweep\]\.n must be an integer"),
    ("[sweep]\nevaluator = 'tests.app.test_sweep:square'\n[parameters.x]\nvalue = [1]\n",
     r"\[parameters\.x\]: unknown key 'value'; valid keys: \[.*'values'"),
    (EV + "[parameters.x]\nlow = 'a'\nhigh = 1\n", r"\[parameters\.x\]\.low must be a number"),
    (EV + "[parameters.x]\nlow = 0\nhigh = 1\n", r"\[parameters\.x\]: .*needs num"),
    ("[parameters.alpah_deg]\nvalues = [60]\n",
     r"\[parameters\.alpah_deg\]: unknown parameter 'alpah_deg'; valid parameters: .*'alpha_deg'"),
    ("[parameters.alpha_deg]\nvalues = [60]\n[fixed]\nnxx = 2\n",
     r"\[fixed\]: unknown parameter 'nxx'"),
    ("[sweep]\noutputs = ['poisson']\n[parameters.alpha_deg]\nvalues = [60]\n",
     r"\[sweep\]\.outputs: unknown output 'poisson'; valid outputs: .*'poisson_ratio'"),
    ("[sweep]\nevaluator = 'nosuchmodule:f'\n[parameters.x]\nvalues = [1]\n",
     r"'nosuchmodule:f' is not a registered evaluator"),
    ("[sweeps]\n[parameters.x]\nvalues = [1]\n", r"unknown key 'sweeps'"),
    ("[sweep]\nmethod = 'grid'\n", r"no \[parameters.NAME\] table"),
])
def test_toml_errors_name_the_key(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        load_spec(_write(tmp_path, text), default_evaluator=designs.evaluate)


def test_a_file_without_evaluator_needs_a_default(tmp_path):
    with pytest.raises(ValueError, match=r"\[sweep\]\.evaluator is not given"):
        load_spec(_write(tmp_path, "[parameters.alpha_deg]\nvalues = [60]\n"))


def test_example_sweep_files_load():
    spec, settings = load_spec(REPO / "examples" / "sweep_poisson_map.toml")
    assert spec.method == "grid" and set(spec.names) == {"alpha_deg", "h_over_l"}
    assert spec.fixed["family"] == "reentrant" and len(spec.points()) >= 50
    assert settings["evaluator"] == "rodmag.app.designs:evaluate"
    spec, _ = load_spec(REPO / "examples" / "sweep_lhs.toml")
    assert spec.method == "lhs" and len(spec.points()) == spec.n


def test_the_forkserver_preloads_the_evaluators_module(monkeypatch):
    import multiprocessing

    from rodmag.app import designs
    from rodmag.app import sweep as sw

    assert sw._evaluator_module("rodmag.app.designs:evaluate") == ("rodmag.app.designs",)
    assert sw._evaluator_module(designs.evaluate) == ("rodmag.app.designs",)
    # a user's module is imported by each worker as resolved, never by the server
    assert sw._evaluator_module("my_evaluators:evaluate") == ()
    assert sw._evaluator_module("rodmagic:evaluate") == ()

    def local(params):
        return params
    assert sw._evaluator_module(local) == ()  # this test module: not the package's
    local.__module__ = "__main__"
    assert sw._evaluator_module(local) == ()
    if "forkserver" not in multiprocessing.get_all_start_methods():
        pytest.skip("no forkserver on this platform")
    ctx = multiprocessing.get_context("forkserver")
    seen = []
    monkeypatch.setattr(ctx, "set_forkserver_preload", seen.append)
    assert sw._mp_context(("rodmag.app.designs",)) is ctx
    assert seen == [[sw.__name__, "rodmag.app.designs"]]
