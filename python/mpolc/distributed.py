"""Studies that outgrow one machine, on Dask (issue 13, part 4): ``sweep`` splits a study by
record into tasks for a ``dask.distributed.Client`` — any cluster: a ``LocalCluster``, or a
scheduler address such as ``Client("tcp://scheduler:8786")`` — each task runs its records
on a worker exactly as ``mpolc sweep`` would (the records are read on the workers), and
the parts are gathered into the table of ``mpolc sweep``. Without a client the tasks run
on a local cluster of threads in this process (the kernel releases the GIL), which needs
no ``if __name__ == "__main__":`` guard in the calling script.

Needs the optional extra: ``pip install '.[dask]'`` at the repository root (Dask's
``distributed``); every worker needs ``mpolc`` installed and, for a study file, the file
and its records at the same paths (a shared file system).
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, Dict, List, Sequence, Tuple, Union

import numpy

import mpolc

__all__ = ["sweep"]


def _sweep_part(path: str, start: int, stop: int, keep_going: bool) -> Dict[str, Any]:
    """Rows of records start…stop−1 of a study file (runs on a worker)."""
    return dict(mpolc._mpolc.sweep_config(path, start, stop, keep_going=keep_going))


def _grid_part(model: Tuple[Any, ...], records: Any, grid: Dict[str, Any], dt_record: Any, scale: float) -> Dict[str, Any]:
    """Rows of some records of a grid (runs on a worker)."""
    return dict(mpolc.simulate_many(mpolc.Model(*model), records, grid, dt_record=dt_record, scale=scale))


def _concatenate(parts: Sequence[Dict[str, Any]]) -> "mpolc.Columns":
    """The parts' columns one after the other, as one table."""
    out = {}
    for key in parts[0]:
        values = [numpy.asarray(p[key], dtype=object) if isinstance(p[key], list) else p[key] for p in parts]
        out[key] = numpy.concatenate(values)
    return mpolc.Columns(out)


def sweep(
    config_or_grid: Union[str, "os.PathLike[str]", Dict[str, Any]],
    client: Any = None,
    *,
    records_per_task: int = 1,
    keep_going: bool = False,
    progress: bool = False,
) -> "mpolc.Columns":
    """Runs a sweep on a Dask cluster and returns its rows as :class:`mpolc.Columns`, the
    same table (same rows, same order, same numbers) as ``mpolc sweep`` / the local
    ``simulate_many``.

    Args:
        config_or_grid: a study file (TOML) with a ``[sweep]`` table, or a grid: the
            ``controllers`` dict of ``simulate_many`` plus ``"model"`` (a ``Model``) and
            ``"records"`` (a list of record paths or arrays; ``"dt_record"`` and
            ``"scale"`` optional).
        client: a ``dask.distributed.Client``; None (the default): a ``LocalCluster`` of
            threads in this process (``processes=False``), started for this call and
            closed after it. A cluster of processes would start new interpreters that
            import the calling script again, and fail ("Nanny failed to start") unless
            it guards its work with ``if __name__ == "__main__":``.
        records_per_task: records per task (one task per record by default; more records
            per task means fewer, longer tasks).
        keep_going: for a study file, skip unreadable record files instead of failing.
        progress: show Dask's progress bar (``dask.distributed.progress``) while waiting.

    Raises:
        ConfigError, RecordError, MpolcError: as ``mpolc sweep`` / ``simulate_many``,
        raised from the first failed task.
    """
    if records_per_task < 1:
        raise ValueError(f"records_per_task: must be at least 1, got {records_per_task}")
    if client is None:
        import dask
        from distributed import Client, LocalCluster

        # No dashboard; the scheduler's HTTP server (health checks) on a free port of this
        # machine, not 8787, which another cluster may hold (Dask would warn and move).
        quiet = {"dashboard_address": "127.0.0.1:0"}
        # Dask's scratch space (its locks, the workers' folders) in a folder removed with the
        # cluster: by default it is a dask-scratch-space left in the temporary folder.
        with tempfile.TemporaryDirectory(prefix="mpolc-dask-") as scratch, dask.config.set(
            {"temporary-directory": scratch}
        ), LocalCluster(processes=False, dashboard_address=None, scheduler_kwargs=quiet) as cluster, Client(
            cluster
        ) as local:
            return sweep(
                config_or_grid, local, records_per_task=records_per_task, keep_going=keep_going, progress=progress
            )
    if isinstance(config_or_grid, dict):
        grid = dict(config_or_grid)
        model, records = grid.pop("model"), list(grid.pop("records"))
        dt_record, scale = grid.pop("dt_record", None), grid.pop("scale", 1.0)
        fields = (model.mass, model.stiffness, model.damping, model.control_location, model.load_location)
        chunks = [records[i : i + records_per_task] for i in range(0, len(records), records_per_task)]
        futures = [client.submit(_grid_part, fields, c, grid, dt_record, scale, pure=False) for c in chunks]
    else:
        path = os.path.abspath(os.fspath(config_or_grid))
        count = mpolc._mpolc.count_records(path)
        starts = range(0, count, records_per_task)
        futures = [
            client.submit(_sweep_part, path, s, min(s + records_per_task, count), keep_going, pure=False)
            for s in starts
        ]
    if progress:
        from distributed import progress as show

        show(futures)
    parts: List[Dict[str, Any]] = client.gather(futures)
    return _concatenate(parts)
