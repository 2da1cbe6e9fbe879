"""Sweeps over a Dask distributed cluster.

Each task runs a chunk of the sweep's runs through the Rust batch call (all
of the worker's cores, the GIL released), so a cluster should have one worker
process per host with one thread each::

    from dask.distributed import Client, LocalCluster
    import tractive, tractive.dask

    client = Client(LocalCluster(n_workers=2, threads_per_worker=1))
    df = tractive.dask.sweep(client, None, {"vehicle.mass_kg": range(1500, 2500, 10)})

On a real cluster start ``dask scheduler`` on one host and ``dask worker
SCHEDULER:8786 --nworkers 1 --nthreads 1`` on each host (every host needs
tractive installed), then ``Client("SCHEDULER:8786")``. The result equals
:func:`tractive.sweep` on the same grid, row for row.
"""

from __future__ import annotations

import itertools
from typing import Any, Iterable, List, Mapping

from . import Scenario, ScenarioLike, _frame, _run_plan, load


def sweep(client, base: ScenarioLike, grid: Mapping[str, Iterable[Any]], *,
          chunk_size: int = 1000, threads: int = 0):
    """:func:`tractive.sweep` spread over ``client``'s workers in chunks of
    ``chunk_size`` runs; one pandas DataFrame in grid order."""
    import numpy as np

    sc = base if isinstance(base, Scenario) else load(base)
    keys = list(grid)
    runs = [list(r) for r in itertools.product(*(list(grid[k]) for k in keys))]
    chunks = [runs[i:i + chunk_size] for i in range(0, len(runs), chunk_size)]
    base_future = client.scatter(sc, broadcast=True)
    futures = [client.submit(_run_plan, base_future, keys, chunk, threads, pure=False)
               for chunk in chunks]
    parts = client.gather(futures)
    fields: List[str] = next((f for f, _, _ in parts if f), [])
    data = np.vstack([d for _, d, _ in parts]) if parts else np.empty((0, len(fields)))
    errors = [e for _, _, errs in parts for e in errs]
    return _frame(keys, runs, fields, data, errors)
