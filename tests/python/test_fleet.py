"""`gearscope.fleet.run` (`gearscope batch` on Dask distributed) on a real
LocalCluster of 2 worker processes: the verdicts and error rows of healthy,
cracked, corrupt and truncated recordings; the Dask table against the
`gearscope batch` table of the same inputs row for row (bit-identical
indices); a fleet run killed halfway and started again (every row exactly
once, the CLI's checkpoint); the Parquet file's column types read back with
pyarrow. The CLI binary is $GEARSCOPE_BIN (as in tests/oracle)."""
import importlib.machinery
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

_META_PATH = list(sys.meta_path)
_FIND_DISTRIBUTIONS = importlib.machinery.PathFinder.__dict__.get("find_distributions")
distributed = pytest.importorskip("distributed")

from gearscope import fleet  # noqa: E402

IGNORED = {"run_time_seconds", "process_peak_rss_bytes"}


@pytest.fixture(scope="module", autouse=True)
def _restore_stdlib_metadata():
    """dask imports the importlib_metadata backport (Python < 3.12), which
    puts its finder into sys.meta_path and deletes the stdlib PathFinder's
    find_distributions, so that the stdlib's importlib.metadata answers with
    the backport's Message (the long description moves out of the payload,
    which test_package.py reads); both are put back after these tests."""
    yield
    sys.meta_path[:] = _META_PATH
    if _FIND_DISTRIBUTIONS is not None:
        setattr(importlib.machinery.PathFinder, "find_distributions", _FIND_DISTRIBUTIONS)


@pytest.fixture(scope="module")
def gearscope_bin():
    path = os.environ.get("GEARSCOPE_BIN") or shutil.which("gearscope")
    if not path:
        pytest.fail("set GEARSCOPE_BIN to the gearscope binary")
    return path


def _cli(bin_, *args, check=True):
    proc = subprocess.run([bin_, *map(str, args)], capture_output=True, text=True)
    if check and proc.returncode not in (0, 3):
        raise AssertionError(f"gearscope {args} failed: {proc.stderr}")
    return proc


def _every_4th(bin_, tmp, name, seed, crack, wind="13"):
    """A simulator recording taken every 4th sample (10051 samples, the
    configuration the built-in calibration matches)."""
    full = tmp / f"{name}.full.csv"
    _cli(bin_, "simulate", "--wind", wind, "--seed", seed, *(["--crack"] if crack else []),
         "--out", full)
    lines = full.read_text().splitlines()
    full.unlink()
    return [lines[0], *lines[1::4][:10051]]


@pytest.fixture(scope="module")
def data(gearscope_bin, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fleet")
    d = tmp / "data"
    d.mkdir()
    healthy = _every_4th(gearscope_bin, tmp, "healthy", "4242", False)
    (d / "healthy.csv").write_text("\n".join(healthy) + "\n")
    # recordings whose verdicts are far from the built-in threshold (186.3):
    # 13 m/s healthy (index 66.6) and 5 m/s cracked (index 1232, located at
    # 70.2 degrees), so the expected verdicts are unambiguous
    cracked = _every_4th(gearscope_bin, tmp, "cracked", "4243", True, wind="5")
    (d / "cracked.csv").write_text("\n".join(cracked) + "\n")
    corrupt = list(healthy)
    cells = corrupt[1500].split(",")
    cells[2] = "x"  # the acc column
    corrupt[1500] = ",".join(cells)
    (d / "corrupt.csv").write_text("\n".join(corrupt) + "\n")
    whole = tmp / "whole.npy"
    _cli(gearscope_bin, "simulate", "--samples", "3000", "--out", whole)
    b = whole.read_bytes()
    (d / "truncated.npy").write_bytes(b[: len(b) // 2])
    return d


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def _table(out):
    return pq.read_table(out / "results.parquet")


def _by_name(rows):
    return {Path(r["recording"]).name: r for r in rows}


def test_the_workers_are_separate_processes(client):
    pids = client.run(os.getpid)
    assert len(pids) == 2
    assert len(set(pids.values())) == 2
    assert os.getpid() not in pids.values()


def test_fleet_rows_are_the_cli_rows(data, client, gearscope_bin, tmp_path):
    out = tmp_path / "fleet"
    result = fleet.run(data, out, scheduler=client, no_figures=True)
    assert result["recordings"] == 4 and result["failed"] == 2
    assert result["computed"] == 4 and result["reused"] == 0
    assert result["runner"] == "dask" and result["jobs"] == 2

    rows = _by_name(result["rows"])
    assert "line 1501" in rows["corrupt.csv"]["error"]
    assert '"x" is not a number' in rows["corrupt.csv"]["error"]
    assert "truncated.npy is not a readable NPY file" in rows["truncated.npy"]["error"]
    for bad in ["corrupt.csv", "truncated.npy"]:
        e = rows[bad]["error"]
        assert e.count("\n") == 0 and rows[bad]["damage_index"] is None, e
    for good in ["healthy.csv", "cracked.csv"]:
        r = rows[good]
        assert r["error"] == "", r["error"]
        assert r["samples"] == 10051
        # the built-in calibration matches: a calibrated verdict
        assert r["verdict"] in ("healthy", "damaged"), r["verdict_reason"]
        assert r["threshold"] is not None
        s = json.loads((out / r["output_dir"] / "summary.json").read_text())
        assert r["damage_index"] == s["damage_index"] and r["verdict"] == s["verdict"]
    # the expected verdicts (the CLI table below must agree)
    assert rows["healthy.csv"]["verdict"] == "healthy"
    assert rows["cracked.csv"]["verdict"] == "damaged", rows["cracked.csv"]["verdict_reason"]
    assert rows["cracked.csv"]["damage_index"] > rows["healthy.csv"]["damage_index"]

    # the same batch by the CLI: the same table, row for row
    cli_out = tmp_path / "cli"
    proc = _cli(gearscope_bin, "batch", data, "--no-figures", "--jobs", "2", "--out", cli_out)
    assert proc.returncode == 3, proc.stderr
    ours, theirs = _table(out), _table(cli_out)
    assert ours.schema == theirs.schema
    assert ours.num_rows == theirs.num_rows == 4
    for name in ours.column_names:
        if name in IGNORED:
            continue
        a, b = ours.column(name).to_pylist(), theirs.column(name).to_pylist()
        assert a == b, name  # floats: == is bit-for-bit here (no NaN in the table)
    for name in ["damage_index", "threshold", "strongest_event_strength"]:
        a = ours.column(name).cast(pa.float64()).to_numpy(zero_copy_only=False)
        b = theirs.column(name).cast(pa.float64()).to_numpy(zero_copy_only=False)
        assert a.tobytes() == b.tobytes(), name
    with open(out / "results.csv") as f, open(cli_out / "results.csv") as g:
        header = f.readline()
        assert header == g.readline()
    # both wrote the same outputs per recording
    for good in ["healthy.csv", "cracked.csv"]:
        d = rows[good]["output_dir"]
        assert sorted(p.name for p in (out / d).iterdir()) == \
            sorted(p.name for p in (cli_out / d).iterdir())
    meta = json.loads((out / "batch.json").read_text())
    assert meta["outputs"] == ["results.parquet", "results.csv", "batch.json"]
    assert meta["dask_scheduler"].startswith("tcp://")


def test_the_parquet_column_types(data, client, tmp_path):
    out = tmp_path / "fleet"
    shutil.copytree(data, tmp_path / "d", ignore=shutil.ignore_patterns("healthy.csv",
                                                                         "cracked.csv"))
    fleet.run(tmp_path / "d", out, scheduler=client.scheduler.address, verbose=False)
    t = _table(out)
    assert t.num_rows == 2
    types = {f.name: f.type for f in t.schema}
    expected = {
        "recording": pa.string(), "channel": pa.string(), "content_hash": pa.string(),
        "samples": pa.uint64(), "parameters": pa.string(), "damage_index": pa.float64(),
        "threshold": pa.float64(), "verdict": pa.string(), "verdict_reason": pa.string(),
        "located_angle_deg": pa.float64(), "periodic": pa.bool_(),
        "event_count": pa.uint64(), "strongest_event_sample": pa.uint64(),
        "strongest_event_angle_deg": pa.float64(), "strongest_event_strength": pa.float64(),
        "windows": pa.uint64(), "run_time_seconds": pa.float64(),
        "memory_estimate_bytes": pa.uint64(), "process_peak_rss_bytes": pa.uint64(),
        "gearscope_version": pa.string(), "output_dir": pa.string(), "error": pa.string(),
    }
    assert types == expected
    assert list(types) == list(expected)
    assert all(len(h) == 64 for h in t.column("content_hash").to_pylist())


def test_bad_options_are_one_sentence(data, tmp_path):
    with pytest.raises(ValueError, match="unexpected argument '--no-such-option'"):
        fleet.run(data, tmp_path / "o", no_such_option=3)
    with pytest.raises(ValueError, match="does not exist"):
        fleet.run(tmp_path / "missing", tmp_path / "o")
    with pytest.raises(ValueError, match="jobs"):
        fleet.run(data, tmp_path / "o", jobs=2)


def _lines(path):
    try:
        return [l for l in path.read_text().splitlines() if l.strip()]
    except FileNotFoundError:
        return []


def test_a_killed_fleet_run_finishes_when_started_again(gearscope_bin, tmp_path):
    d = tmp_path / "data"
    d.mkdir()
    for i in range(6):
        _cli(gearscope_bin, "simulate", "--wind", "13", "--seed", 7000 + i,
             "--samples", "3000", "--out", d / f"r{i}.csv")
    out = tmp_path / "out"
    script = (
        "import sys\n"
        "from gearscope import fleet\n"
        "if __name__ == '__main__':\n"
        f"    fleet.run({str(d)!r}, {str(out)!r}, n_workers=2, max_level=4, no_figures=True)\n"
    )
    (tmp_path / "job.py").write_text(script)
    # its own session: the kill takes the LocalCluster's processes with it
    child = subprocess.Popen([sys.executable, str(tmp_path / "job.py")],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    checkpoint = out / ".batch.partial.jsonl"
    t0 = time.monotonic()
    try:
        while len(_lines(checkpoint)) < 1:
            assert child.poll() is None, "the fleet run ended before the kill"
            assert time.monotonic() - t0 < 300, "no recording finished"
            time.sleep(0.02)
    finally:
        os.killpg(child.pid, signal.SIGKILL)
        child.wait()
    k = len(_lines(checkpoint))
    assert 1 <= k < 6, f"killed after {k} of 6"
    assert not (out / "results.parquet").exists(), "the table is written at the end only"

    result = fleet.run(d, out, n_workers=2, max_level=4, no_figures=True, verbose=False)
    assert result["reused"] == k and result["computed"] == 6 - k
    assert result["failed"] == 0
    lines = [json.loads(l) for l in _lines(checkpoint)]
    assert len(lines) == 6, "each recording computed exactly once"
    assert sorted(Path(l["row"]["recording"]).name for l in lines) == \
        [f"r{i}.csv" for i in range(6)]
    recs = [r["recording"] for r in _table(out).to_pylist()]
    assert sorted(Path(r).name for r in recs) == [f"r{i}.csv" for i in range(6)]

    # the CLI finishes the same batch from the fleet's checkpoint: nothing to do
    proc = _cli(gearscope_bin, "batch", d, "--max-level", "4", "--no-figures", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "6 of 6 recordings already done" in proc.stderr, proc.stderr
    assert len(_lines(checkpoint)) == 6
