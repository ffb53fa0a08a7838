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
import logging
import os
import re
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from fish_graph.safe_yaml import quote

#: Exit status of ``fish sweep`` and ``fish fit`` when the Dask scheduler cannot be reached.
EXIT_UNAVAILABLE = 3

#: ``local:N`` starts N local worker processes.
LOCAL_PREFIX = "local:"
#: The network protocols of Dask's communication layer a scheduler address may name.
PROTOCOLS = ("tcp", "tls", "ws", "wss", "ucx")
# protocol://host[:port]; host a name, an IPv4 address or a bracketed IPv6 address.
_ADDRESS = re.compile(
    r"^(?P<protocol>[a-z]+)://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)"
    r"(?::(?P<port>[^:]*))?$"
)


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


def parse_scheduler(text: str, cpu_count: int | None = None) -> Scheduler:
    """Read ``--scheduler`` / the sweep file's ``scheduler``; raise ValueError with a reason.

    Checked here, before any work starts, rather than by Dask (which raises on a bad port
    only when it connects, and starts as many local workers as asked).

    Parameters
    ----------
    text : str
        ``PROTOCOL://HOST[:PORT]`` with a protocol of :data:`PROTOCOLS` and a port in
        [1, 65535], or ``local:N`` with 1 <= N <= the machine's processors.
    cpu_count : int, optional
        Processors of this machine; default :func:`os.cpu_count`.
    """
    text = str(text).strip()
    shown = quote(text)
    if text.startswith(LOCAL_PREFIX):
        count = text[len(LOCAL_PREFIX) :]
        limit = cpu_count or os.cpu_count() or 1
        if not re.fullmatch(r"[0-9]{1,9}", count) or int(count) < 1:
            raise ValueError(f"scheduler {shown}: local:N needs a worker count N >= 1")
        if int(count) > limit:
            raise ValueError(
                f"scheduler {shown}: this machine has {limit} processors, so "
                f"local:N takes at most local:{limit} worker processes"
            )
        return Scheduler(local_workers=int(count))
    match = _ADDRESS.match(text)
    if match is None:
        raise ValueError(
            f"scheduler {shown} is neither a Dask scheduler address (tcp://host:8786) nor local:N"
        )
    if match["protocol"] not in PROTOCOLS:
        raise ValueError(
            f"scheduler {shown}: protocol {match['protocol']!r} is not one of "
            f"{', '.join(PROTOCOLS)}"
        )
    port = match["port"]
    if port is not None and not (re.fullmatch(r"[0-9]{1,5}", port) and 1 <= int(port) <= 65535):
        raise ValueError(
            f"scheduler {shown}: the port must be a number in [1, 65535], got {quote(port)}"
        )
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
        # Processes, one thread each: the chunks are CPU-bound Python and numpy/XLA. A
        # worker ignores SIGINT (the fish executable, which a spawned process runs as
        # __mp_main__, says so first): a Ctrl-C to the process group stops this process,
        # which closes the cluster.
        cluster = LocalCluster(
            n_workers=scheduler.local_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        try:
            with Client(cluster, **limit) as client, _quiet_on_interrupt(client):
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(scheduler.address, **limit)
    except (OSError, TimeoutError) as error:
        raise OSError(f"no Dask scheduler at {scheduler.address}: {error}") from error
    with client, _quiet_on_interrupt():
        yield client


@contextlib.contextmanager
def _quiet_on_interrupt(local_client: Any = None) -> Iterator[None]:
    """On Ctrl-C, silence Dask's log for the teardown that follows.

    Cancelling the running tasks and ending busy workers is what an interrupted run asks
    for; Dask logs each as a warning ("Attempting to reschedule task", "Worker process still
    alive"), which would bury the command's one line (``fish sweep: interrupted``). With
    ``local_client``, the client of a cluster started here, its workers are silenced too.
    """
    try:
        yield
    except KeyboardInterrupt:
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        if local_client is not None:
            with contextlib.suppress(Exception):
                local_client.run(_silence_dask_log, wait=True)
        raise


def _silence_dask_log() -> None:
    """Silence the log of Dask in this process (run on the workers of an interrupted run)."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def run_tasks(
    client: Any,
    function: Callable[[Any], Any],
    jobs: Sequence[Any],
    on_done: Callable[[int, Any], None] | None = None,
) -> list[Any]:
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


def run_jobs(
    function: Callable[[Any], Any], jobs: Sequence[Any], scheduler: str | None = None
) -> list[Any]:
    """Run ``function(job)`` for each job here in order, or as Dask tasks on ``scheduler``.

    Parameters
    ----------
    function : callable
        As for :func:`run_tasks`.
    jobs : sequence
    scheduler : str, optional
        ``tcp://host:port`` of a running scheduler or ``local:N`` (:func:`parse_scheduler`);
        None: in this process.

    Returns
    -------
    list
        The results in job order.

    Raises
    ------
    OSError
        When the scheduler cannot be reached.
    """
    if scheduler is None:
        return [function(job) for job in jobs]
    with connect(parse_scheduler(scheduler)) as client:
        return run_tasks(client, function, jobs)
