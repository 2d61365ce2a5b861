"""Sweep data that explains itself: every evaluator input recorded with its default, column
units and descriptions in the store, in Parquet metadata and in the CSV sidecar."""

import json
import math
import sqlite3

import pandas as pd
import pytest

from rodmag.app import designs
from rodmag.app import sweep as sw
from rodmag.app.sweep import Parameter, SweepSpec, sweep


def area(p):
    """A rectangle: width w (m), height h (m, default 2)."""
    h = p.get("h", 2.0)
    if p["w"] < 0:
        raise ValueError("negative width")
    return {"area": p["w"] * h, "label": f"{p['w']}x{h}"}


area.defaults = {"w": 1.0, "h": 2.0}
area.units = {"w": ("m", "width"), "h": ("m", "height"), "area": ("m^2", "w h")}


def resolved(p):
    return {"y": p["x"] * p.get("k", 3)}


resolved.resolve = lambda p: {"k": 3, **p, "x_squared": p["x"] ** 2}


def test_defaults_are_stored_and_units_recorded(tmp_path):
    spec = SweepSpec((Parameter("w", values=[1.0, 4.0, -1.0]),))
    res = sweep(area, spec, store=tmp_path / "a.sqlite", workers=1, progress=False)
    df = res.to_dataframe()
    assert df["h"].tolist() == [2.0, 2.0, 2.0]  # the default, stored, also when invalid
    assert df["status"].tolist() == ["ok", "ok", "invalid"]
    units = res.column_units()
    assert units["w"] == {"unit": "m", "description": "width", "role": "input"}
    assert units["area"]["unit"] == "m^2" and units["area"]["role"] == "output"
    assert units["label"]["unit"] is None  # the evaluator did not say: unknown, not ""
    assert units["wall_time"]["unit"] == "s" and units["wall_time"]["role"] == "bookkeeping"
    with sqlite3.connect(res.store) as con:
        rows = dict(con.execute("SELECT name, unit FROM columns").fetchall())
    assert rows["w"] == "m" and rows["finished_at"] == "s"


def test_resolve_wins_and_ids_stay_the_points(tmp_path):
    spec = SweepSpec((Parameter("x", values=[1, 2]),))
    res = sweep(resolved, spec, store=tmp_path / "r.sqlite", workers=1, progress=False)
    df = res.to_dataframe()
    assert df["k"].tolist() == [3, 3] and df["x_squared"].tolist() == [1, 4]
    assert df["id"].tolist() == [sw.design_id({"x": 1}), sw.design_id({"x": 2})]
    # resume recognises the rows
    again = sweep(resolved, spec, store=res.store, workers=1, progress=False, resume=True)
    assert again.n_computed == 0


def test_parquet_metadata(tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    spec = SweepSpec((Parameter("w", values=[1.0, 3.0]),))
    res = sweep(area, spec, store=tmp_path / "p.sqlite", workers=1, progress=False)
    path = res.to_parquet(tmp_path / "p.parquet")
    schema = pq.read_schema(path)
    assert isinstance(schema, pa.Schema)
    assert schema.field("w").metadata[b"unit"] == b"m"
    assert schema.field("area").metadata[b"description"] == b"w h"
    assert b"unit" not in (schema.field("label").metadata or {})
    doc = json.loads(schema.metadata[b"rodmag"])
    assert doc["columns"]["h"]["unit"] == "m" and doc["evaluator"].endswith(":area")
    pd.testing.assert_frame_equal(pd.read_parquet(path), res.to_dataframe(), check_dtype=False)


def test_csv_sidecar(tmp_path):
    spec = SweepSpec((Parameter("w", values=[1.0]),))
    res = sweep(area, spec, store=tmp_path / "c.sqlite", workers=1, progress=False)
    csv = res.to_csv(tmp_path / "c.csv")
    side = sw.units_sidecar(csv)
    assert side.name == "c.units.json"
    doc = json.loads(side.read_text())
    assert doc["format"] == "rodmag-sweep-units"
    assert list(doc["columns"]) == list(pd.read_csv(csv).columns)
    assert doc["columns"]["area"]["unit"] == "m^2"


def test_old_store_without_units_still_reads(tmp_path):
    spec = SweepSpec((Parameter("w", values=[1.0]),))
    store = tmp_path / "o.sqlite"
    sweep(area, spec, store=store, workers=1, progress=False)
    with sqlite3.connect(store) as con:  # make it look like a store of an older rodmag
        con.execute("DELETE FROM columns WHERE role = 'bookkeeping'")
        con.execute("ALTER TABLE columns DROP COLUMN unit")
        con.execute("ALTER TABLE columns DROP COLUMN description")
    units = sw.read_column_units(store)
    assert units["w"]["unit"] is None and units["wall_time"]["unit"] == "s"
    more = SweepSpec((Parameter("w", values=[1.0, 2.0]),))
    res = sweep(area, more, store=store, workers=1, progress=False, resume=True)
    assert res.column_units()["w"]["unit"] == "m"  # filled in on resume


def test_design_evaluator_inputs_and_units():
    full = designs.resolve_inputs({"nx": 2, "ny": 1, "t_over_l": 0.25})
    assert set(full) == set(designs.PARAMETERS)
    assert full["t"] == pytest.approx(0.25 * full["l"]) and full["t_over_l"] == 0.25
    assert full["field"] == designs.DEFAULT_FIELD
    assert full["magnetization_magnitude"] == designs.PAPER_MAGNITUDE
    assert designs.resolve_inputs({"strain": 0.02})["field"] == 0.0
    assert designs.resolve_inputs({"magnetization": "none"})["magnetization_magnitude"] == 0
    for name in (*designs.PARAMETERS, *designs.OUTPUTS):
        unit, text = designs.COLUMN_UNITS[name]
        assert isinstance(unit, str) and text, name
    assert designs.COLUMN_UNITS["t"][0] == "m" and designs.COLUMN_UNITS["solve_time"][0] == "s"


def test_design_sweep_rows_carry_every_input(tmp_path):
    pts = [{"nx": 1, "ny": 1, "elements_per_strut": 1},
           {"nx": 1, "ny": 1, "elements_per_strut": 1, "t": 10.0}]  # invalid: too wide
    res = sweep(designs.evaluate, pts, store=tmp_path / "d.sqlite", workers=1, progress=False)
    df = res.to_dataframe()
    assert set(designs.PARAMETERS) <= set(df.columns)
    assert df["status"].tolist() == ["ok", "invalid"]
    assert df["field"].iloc[0] == designs.DEFAULT_FIELD and df["t"].iloc[1] == 10.0
    assert df["joint_model"].iloc[1] == designs.DEFAULTS["joint_model"]
    units = res.column_units()
    assert units["alpha_deg"]["unit"] == "deg" and units["poisson_ratio"]["unit"] == ""
    assert math.isfinite(df["top_uy"].iloc[0])
