"""Sweeps on Dask's distributed scheduler: an existing cluster, or a local one started here.

``fish sweep --scheduler tcp://host:8786`` sends the sweep's chunks (each a compiled or
vectorised batch of samples, :func:`fish_bringup.sweep.runner.run_chunk`) as Dask tasks to
a running scheduler; ``--scheduler local:N`` starts a ``LocalCluster`` of N worker
processes (one thread each) on this machine for the sweep. A worker keeps what it compiled
(and JAX's persistent cache) from one task to the next, so only its first chunk compiles.

Dask owns the faults: a worker that dies mid-task (SIGKILL, a lost machine) has its tasks
run again elsewhere. A sample whose simulation raises is no fault of the worker: the chunk
reports it (:func:`fish_bringup.sweep.runner.run_chunk_safely`) and the task succeeds, so
nothing is retried for ever. The results are put back in sample order, so the CSV does not
depend on which worker ran what, or when.
"""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

#: Exit status of ``fish sweep`` and ``fish fit`` when the Dask scheduler cannot be reached.
EXIT_UNAVAILABLE = 3

#: ``local:N`` starts N local worker processes.
LOCAL_PREFIX = "local:"
_ADDRESS = re.compile(r"^(tcp|tls|ws|wss|inproc|ucx)://\S+$")


@dataclass(frozen=True)
class Scheduler:
    """Where a sweep's tasks go: ``address`` of a running scheduler, or ``local`` workers.

    Attributes
    ----------
    address : str or None
        ``tcp://host:port`` of a running Dask scheduler.
    local_workers : int or None
        Worker processes of a ``LocalCluster`` started for the run.
    """

    address: str | None = None
    local_workers: int | None = None

    def describe(self) -> str:
        """One line for the summary: where the tasks ran."""
        if self.address is not None:
            return self.address
        return f"{LOCAL_PREFIX}{self.local_workers}"


def parse_scheduler(text: str) -> Scheduler:
    """Read ``--scheduler`` / the sweep file's ``scheduler``; raise ValueError with a reason.

    Parameters
    ----------
    text : str
        ``tcp://host:port`` (or another Dask protocol), or ``local:N`` with N >= 1.
    """
    text = str(text).strip()
    if text.startswith(LOCAL_PREFIX):
        count = text[len(LOCAL_PREFIX):]
        if not count.isdigit() or int(count) < 1:
            raise ValueError(f"scheduler {text!r}: local:N needs a worker count N >= 1")
        return Scheduler(local_workers=int(count))
    if not _ADDRESS.match(text):
        raise ValueError(f"scheduler {text!r} is neither a Dask scheduler address "
                         "(tcp://host:8786) nor local:N")
    return Scheduler(address=text)


@contextlib.contextmanager
def connect(scheduler: Scheduler, timeout: float | None = None) -> Iterator[Any]:
    """Yield a ``distributed.Client`` on the scheduler; a local cluster is closed after.

    Parameters
    ----------
    scheduler : Scheduler
    timeout : float, optional
        s to reach the scheduler; default Dask's ``distributed.comm.timeouts.connect``.

    Raises
    ------
    OSError
        When the scheduler cannot be reached in time.
    """
    from distributed import Client, LocalCluster

    limit = {} if timeout is None else {"timeout": timeout}
    if scheduler.local_workers is not None:
        # Processes, one thread each: the chunks are CPU-bound Python and numpy/XLA.
        cluster = LocalCluster(n_workers=scheduler.local_workers, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        try:
            with Client(cluster, **limit) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(scheduler.address, **limit)
    except (OSError, TimeoutError) as error:
        raise OSError(f"no Dask scheduler at {scheduler.address}: {error}") from error
    with client:
        yield client


def run_tasks(client: Any, function: Callable[[Any], Any], jobs: Sequence[Any],
              on_done: Callable[[int, Any], None] | None = None) -> list[Any]:
    """Run ``function(job)`` for every job as Dask tasks; return the results in job order.

    Parameters
    ----------
    client : distributed.Client
    function : callable
        Importable (pickled by reference) and free of side effects: a task may run twice
        when its worker dies.
    jobs : sequence
        The tasks' arguments.
    on_done : callable, optional
        Called as ``on_done(index, result)`` as each task completes, in completion order
        (the progress bar).

    Raises
    ------
    Exception
        The first task's exception that Dask could not recover from (a task that failed on
        as many workers as ``distributed.scheduler.allowed-failures`` allows).
    """
    from distributed import as_completed

    # pure=False: equal arguments are still separate tasks (a rerun sweep is not cached).
    futures = [client.submit(function, job, pure=False) for job in jobs]
    index = {future.key: i for i, future in enumerate(futures)}
    results: list[Any] = [None] * len(futures)
    for future in as_completed(futures):
        i = index[future.key]
        results[i] = future.result()
        if on_done is not None:
            on_done(i, results[i])
    return results
