"""Running the tools' units of work on Dask distributed: a LocalCluster of worker processes on this machine, or a
running cluster at a scheduler address (started by hand, by dask-jobqueue on Slurm, or on Kubernetes;
docs/cluster.md).

A task is a function of this package and its arguments, named by a key that says what work it is; `run` submits
them all and yields (key, result) in the order they finish, so the caller writes each result as it comes. A task
whose worker dies is run again elsewhere (Dask reschedules it; `retries` covers a failure inside the task)."""

import os
from pathlib import Path

TOOLS = Path(__file__).resolve().parents[1]


def run(tasks, workers: int | None = None, scheduler: str | None = None, log=print, retries: int = 2, ship=None):
    """Yields (key, result) of every (key, fn, args) in `tasks` as each finishes. `ship`, a renderer binary's
    path (or an `ours.Shipment` of it), goes to the workers with the tasks (once to each, as a Dask
    dependency): a worker without that file keeps it where `ours.from_spec` finds it, so a cluster whose
    machines lack the build needs nothing done."""
    from distributed import Client, LocalCluster, as_completed

    if not tasks:
        return
    # Worker processes import this package: they need tools/ on their path as this process has it.
    paths = os.environ.get("PYTHONPATH", "")
    if str(TOOLS) not in paths.split(os.pathsep):
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(TOOLS), paths) if p)
    if scheduler:
        client, cluster = Client(scheduler), None
        log(f"cluster: {scheduler}, {len(client.scheduler_info()['workers'])} workers")
    else:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        client = Client(cluster)
        log(f"cluster: {workers} local worker processes")
    try:
        if ship is not None:
            from sphere_tools import ours

            shipment = ship if isinstance(ship, ours.Shipment) else ours.Shipment(ship)
            shipment = client.scatter(shipment, hash=False)
            tasks = [(key, _shipped, (shipment, fn, *args)) for key, fn, args in tasks]
        futures = [client.submit(fn, *args, key=key, pure=False, retries=retries) for key, fn, args in tasks]
        for future in as_completed(futures):
            yield future.key, future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _shipped(shipment, fn, *args):
    """A task of `run` with a shipped binary: installed first (a no-op where it is), then the task."""
    shipment.install()
    return fn(*args)
