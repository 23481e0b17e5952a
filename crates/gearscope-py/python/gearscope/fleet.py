"""`gearscope batch` on Dask distributed: :func:`run` maps the recordings of
the inputs to Dask workers and gathers the same results table as the
command line.

The work is the command line's own (``gearscope._core.batch_*``, the Rust
``commands::batch::Job``): the client plans the units and locks ``out``
(:func:`gearscope._core.batch_plan`), each worker runs one unit into
``out/<recording>/`` with the GIL released and returns its row
(:func:`gearscope._core.batch_run_unit`), the client appends every finished
row to ``out/.batch.partial.jsonl`` as it arrives (the CLI's checkpoint, so
a batch started by one can be finished by the other) and writes
``results.parquet``, ``results.csv`` and ``batch.json`` with the CLI's
writers. This module only moves units and rows between them.

``out`` must be a directory every worker can write (on one machine it is;
on a cluster, a shared file system).
"""
from __future__ import annotations

import json
import os
import sys
import time
from typing import Any, Dict, Iterable, List, Optional, Union

from gearscope import _core

__all__ = ["run", "argv_of"]


def argv_of(inputs: Union[str, os.PathLike, Iterable[Union[str, os.PathLike]]],
            out: Union[str, os.PathLike], **detect_options: Any) -> List[str]:
    """The ``gearscope batch`` arguments of a call: ``max_level=4`` is
    ``--max-level 4``, ``no_figures=True`` is ``--no-figures`` (``False``
    and ``None`` leave an option out), a list is comma-separated
    (``channels=["a1", "a2"]``)."""
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    argv = ["gearscope batch", *(os.fspath(i) for i in inputs), "--out", os.fspath(out)]
    for name, value in detect_options.items():
        if name == "jobs":
            raise ValueError("jobs is the CLI's thread count; the Dask workers decide how many "
                             "recordings run at once (n_workers, or the cluster's workers)")
        flag = "--" + name.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            argv.append(flag)
        elif isinstance(value, (list, tuple)):
            argv += [flag, ",".join(map(str, value))]
        else:
            argv += [flag, os.fspath(value) if isinstance(value, os.PathLike) else str(value)]
    return argv


def _run_unit(argv: List[str], unit: str) -> str:
    """On a worker: one unit -> its row (JSON text), within the worker's
    memory limit."""
    limit = None
    try:
        from distributed import get_worker

        limit = get_worker().memory_manager.memory_limit or None
    except (ImportError, ValueError, AttributeError):
        pass
    return _core.batch_run_unit(argv, unit, None if limit is None else float(limit))


def _line(row: Dict[str, Any], done: int, total: int) -> str:
    channel = f" ({row['channel']})" if row["channel"] else ""
    if row["error"]:
        return f"[{done}/{total}] {row['recording']}{channel}: failed: {row['error']}"
    index = "" if row["damage_index"] is None else f", damage index {row['damage_index']:.1f}"
    return (f"[{done}/{total}] {row['recording']}{channel}: {row['verdict'] or '?'}{index} "
            f"in {row['run_time_seconds']:.1f} s")


def run(inputs: Union[str, os.PathLike, Iterable[Union[str, os.PathLike]]],
        out: Union[str, os.PathLike],
        scheduler: Any = None, *,
        n_workers: Optional[int] = None,
        memory_limit: Union[str, int, None] = "auto",
        verbose: bool = True,
        **detect_options: Any) -> Dict[str, Any]:
    """``gearscope batch INPUTS --out OUT [options]`` on Dask distributed.

    ``inputs``: files, directories and glob patterns, as the CLI takes them.
    ``scheduler``: ``None`` starts a ``LocalCluster`` of ``n_workers``
    worker processes (default: the cores) with one thread each (one
    recording at a time per worker) and ``memory_limit`` per worker, and
    closes it at the end; ``"tcp://host:port"`` connects to a running
    scheduler; a ``distributed.Client`` is used as it is (and left open).
    ``detect_options``: the CLI's options by name (:func:`argv_of`), e.g.
    ``max_level=4, no_figures=True, channels="all", calibration="cal.json"``.

    Returns ``batch.json``'s content with ``rows`` (the table, one dict a
    row). A recording that cannot be read or analysed is a row with its one
    sentence in ``error`` (``failed`` counts them; the CLI exits 3 then);
    bad options raise ``ValueError`` with one sentence.
    """
    t0 = time.perf_counter()
    argv = argv_of(inputs, out, **detect_options)
    plan = json.loads(_core.batch_plan(argv))  # locks out until batch_release
    try:
        units = plan["units"]
        rows: List[Optional[Dict[str, Any]]] = [u["row"] for u in units]
        todo = [i for i, r in enumerate(rows) if r is None]
        reused = len(units) - len(todo)
        if verbose and (reused or plan["torn"]):
            torn = f" ({plan['torn']} unreadable lines skipped)" if plan["torn"] else ""
            print(f"resuming from {plan['checkpoint']}: {reused} of {len(units)} recordings "
                  f"already done{torn}", file=sys.stderr)
        client, owned = _connect(scheduler, n_workers, memory_limit, bool(todo))
        try:
            jobs = sum(client.nthreads().values()) if client is not None else 0
            address = client.scheduler.address if client is not None else None
            if verbose:
                print(f"fleet: {len(todo)} recordings to analyse on {jobs} Dask worker threads"
                      + (f" ({address})" if address else ""), file=sys.stderr)
            if todo:
                _gather(client, argv, plan, rows, todo, verbose)
        finally:
            for thing in reversed(owned):
                thing.close()
        wall = time.perf_counter() - t0
        info = {
            "command": ["gearscope.fleet.run", *argv[1:]],
            "reused": reused,
            "computed": len(todo),
            "jobs": jobs,
            "wall_seconds": wall,
            "stages": [],
            "runner": "dask",
            "dask_scheduler": address,
            "dask_local_cluster": scheduler is None,
        }
        _core.batch_write(argv, [json.dumps(r) for r in rows], json.dumps(info))
    finally:
        _core.batch_release(argv)
    with open(os.path.join(os.fspath(out), "batch.json")) as f:
        result = json.load(f)
    result["rows"] = rows
    if verbose:
        failed = result["failed"]
        print(f"wrote {os.path.join(os.fspath(out), 'results.parquet')} ({len(rows)} rows: "
              f"{len(todo)} analysed now, {reused} reused, {failed} failed; {wall:.1f} s)",
              file=sys.stderr)
    return result


def _connect(scheduler: Any, n_workers: Optional[int], memory_limit: Any, needed: bool):
    """(client or None when nothing is to run, what this call opened and
    must close: a LocalCluster and its client, or a client of an address)."""
    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        return scheduler, []
    if isinstance(scheduler, str):
        client = Client(scheduler)
        return client, [client]
    if scheduler is not None:
        raise ValueError("scheduler must be None, a scheduler address such as "
                         "'tcp://host:8786' or a distributed.Client")
    if not needed:
        return None, []
    import dask

    n = n_workers or os.cpu_count() or 1
    # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its workers, which
    # makes the mrDMD's large allocations 15-25 % slower (docs/benchmarks.md)
    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               memory_limit=memory_limit, dashboard_address=":0")
    try:
        client = Client(cluster)
        return client, [cluster, client]
    except BaseException:
        cluster.close()
        raise


def _gather(client, argv, plan, rows, todo, verbose) -> None:
    """Runs the units `todo` on the workers; fills `rows` and the checkpoint
    as they finish."""
    from distributed import as_completed

    units = plan["units"]
    # the futures are held until the end: a released future cancels its task
    futures = [client.submit(_run_unit, argv, units[i]["unit"], pure=False, retries=0,
                             key=f"gearscope-unit-{i}-{os.getpid()}-{time.time_ns()}")
               for i in todo]
    index = {fut.key: i for fut, i in zip(futures, todo)}
    done = 0
    for fut in as_completed(futures):
        i = index[fut.key]
        try:
            text = fut.result()
        except Exception as e:  # the worker died or Dask failed: this row only
            row = dict(units[i]["empty_row"])
            reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            row["error"] = (f"the Dask worker running this recording failed "
                            f"({type(e).__name__}: {reason})")
        else:
            row = json.loads(text)
            if not row["error"]:
                _core.batch_record(plan["checkpoint"], units[i]["key"], text)
        rows[i] = row
        done += 1
        if verbose:
            print(_line(row, done, len(todo)), file=sys.stderr)

