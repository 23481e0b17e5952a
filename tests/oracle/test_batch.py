"""`gearscope batch`'s results.parquet read by an independent reader
(pyarrow): the column types, the rows against each recording's
summary.json, the CSV twin against the Parquet file, and the error rows."""
import csv
import json

import pyarrow as pa
import pyarrow.parquet as pq


def _simulate(run_cli, path, seed, crack=False):
    args = ["simulate", "--wind", "13", "--seed", seed, "--samples", "3000", "--out", path]
    if crack:
        args.append("--crack")
    run_cli(*args)


def test_batch_parquet_reads_back_with_pyarrow(run_cli, tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    _simulate(run_cli, data / "healthy.csv", "11")
    _simulate(run_cli, data / "cracked.csv", "12", crack=True)
    (data / "broken.csv").write_text("t,acc\n0,1\n1,oops\n")
    out = tmp_path / "out"
    proc = run_cli(
        "batch", data, "--max-level", "4", "--no-figures", "--out", out, check=False
    )
    assert proc.returncode == 3, proc.stderr

    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 3
    types = {f.name: f.type for f in table.schema}
    assert types["recording"] == pa.string()
    assert types["samples"] == pa.uint64()
    assert types["damage_index"] == pa.float64()
    assert types["threshold"] == pa.float64()
    assert types["periodic"] == pa.bool_()
    assert types["event_count"] == pa.uint64()
    assert types["memory_estimate_bytes"] == pa.uint64()
    assert types["error"] == pa.string()

    rows = {r["recording"].rsplit("/", 1)[-1]: r for r in table.to_pylist()}
    broken = rows["broken.csv"]
    assert '"oops" is not a number' in broken["error"]
    assert broken["damage_index"] is None and broken["verdict"] is None
    for name in ["healthy.csv", "cracked.csv"]:
        r = rows[name]
        assert r["error"] == ""
        s = json.loads((out / r["output_dir"] / "summary.json").read_text())
        assert r["damage_index"] == s["damage_index"]
        assert r["verdict"] == s["verdict"]
        assert r["samples"] == 3000
        assert r["event_count"] == len(s["events"])
        assert json.loads(r["parameters"]) == s["parameters"]
        assert len(r["content_hash"]) == 64

    with open(out / "results.csv", newline="") as f:
        twin = list(csv.DictReader(f))
    assert [c for c in twin[0]] == table.column_names
    for r_csv, r_pq in zip(twin, table.to_pylist()):
        assert r_csv["recording"] == r_pq["recording"]
        assert r_csv["error"] == r_pq["error"]
        if r_pq["damage_index"] is None:
            assert r_csv["damage_index"] == ""
        else:
            assert float(r_csv["damage_index"]) == r_pq["damage_index"]
