"""Where cells run: in this process, in local worker processes, or on a Dask cluster.

This module owns the executors the maps (``maps.topology_map``) and the catalogue screening
(``selection.select``) submit their jobs to: the inline one-worker executor, the spawned local process
pool with its worker set-up (Ctrl-C left to the parent, exit when the parent is gone), the Dask client
and executor, the checks of a scheduler address (its form, and that something listens there), and
stopping an executor at once. Errors about a scheduler name ``--scheduler``, as the commands show them.
"""

from __future__ import annotations

import os
import signal
import threading
import time
import warnings
from concurrent.futures import Future, ProcessPoolExecutor

from .errors import SpringOptError

#: A Dask scheduler must answer within this time [s] (after the 3 s reachability check).
SCHEDULER_TIMEOUT_S = 7.0
#: A run on a Dask cluster fails once the cluster has had no worker for this long [s]: Dask itself waits
#: for workers forever, and a worker that restarts (under a nanny) is back well within it.
WORKERLESS_S = 15.0
#: A running Dask cluster is asked this often whether it still has workers [s].
WATCH_EVERY_S = 2.0


class _InlineExecutor:
    """One worker: the cells run in this process, one at a time (no pool to start)."""

    def submit(self, fn, *args):
        future = Future()
        try:
            future.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - handed on through the future, as a pool does
            future.set_exception(exc)
        return future

    def shutdown(self, wait=True, cancel_futures=False):
        pass


def _worker_init(parent_pid: int) -> None:
    """Local workers leave Ctrl-C to the parent, and exit when the parent is gone (e.g. SIGKILLed)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


#: Local worker processes per core at most. The cells and screening jobs are CPU-bound, so processes
#: beyond the cores only wait their turn, each holding its own CasADi Functions and NLPs (issue 24:
#: 1000 asked for made ~360 processes, 13 GB and 267 s against 37.5 s with one per core); two per core
#: still lets a machine whose cores are busy elsewhere keep its own ones fed.
WORKERS_PER_CORE = 2


def capped_workers(workers: int) -> int:
    """``workers`` local processes, at most WORKERS_PER_CORE per core this process may use; a warning
    (one line at the command line) says so when it caps."""
    cores = default_workers()
    cap = WORKERS_PER_CORE * cores
    if workers > cap:
        warnings.warn(f"{workers} worker processes are more than {WORKERS_PER_CORE} per core ({cores} cores here): "
                      f"using {cap} (docs/inputs.md)", stacklevel=2)
        return cap
    return workers


def local_executor(workers: int):
    """An executor of ``workers`` local processes (this process itself for one)."""
    if workers == 1:
        return _InlineExecutor()
    import multiprocessing

    # spawn: the workers do not inherit the parent's CasADi/IPOPT state or threads
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init, initargs=(os.getpid(),))


def dask_executor(scheduler, workers: int | None):
    """(executor, slots, client to close or None) for a Dask scheduler address or Client."""
    try:
        from distributed import Client
    except ImportError:
        raise SpringOptError("--scheduler needs Dask: pip install 'spring_opt[dask]'") from None
    own = not isinstance(scheduler, Client)
    client = _client_within(scheduler, SCHEDULER_TIMEOUT_S) if own else scheduler
    threads = sum(client.nthreads().values())
    if threads == 0 and not workers:
        if own:
            client.close()
        raise SpringOptError(f"the Dask cluster at {scheduler} has no workers")
    executor = client.get_executor(pure=False)
    executor.watch = DaskWatch(client, scheduler if own else client.scheduler.address)
    return executor, workers or threads, client if own else None


class DaskWatch:
    """Whether a Dask cluster can still finish a run: ``check`` raises SpringOptError once the scheduler
    does not answer within SCHEDULER_TIMEOUT_S, or the cluster has had no worker for WORKERLESS_S. So a
    run whose workers or scheduler vanish fails within about WORKERLESS_S + WATCH_EVERY_S +
    SCHEDULER_TIMEOUT_S (24 s) instead of waiting forever."""

    def __init__(self, client, address: str):
        self.client, self.address = client, address
        self.asked = self.without_workers = None  # monotonic times: last asked, first seen without workers

    def check(self) -> None:
        now = time.monotonic()
        if self.asked is not None and now - self.asked < WATCH_EVERY_S:
            return
        self.asked = now
        box = _within(lambda: self.client.scheduler_info(n_workers=0), SCHEDULER_TIMEOUT_S)
        if "value" not in box or self.client.status != "running":
            raise self.lost()
        if box["value"].get("n_workers", 0) > 0:
            self.without_workers = None
        elif self.without_workers is None:
            self.without_workers = now
        elif now - self.without_workers > WORKERLESS_S:
            raise SpringOptError(f"the Dask cluster at {self.address} has had no worker for {WORKERLESS_S:g} s "
                                 f"(were they stopped or killed?)")

    def lost(self) -> SpringOptError:
        """The error of a scheduler that went away (its futures are cancelled)."""
        return SpringOptError(f"the Dask scheduler at {self.address} was lost (stopped, or the network to it)")


def _within(fn, timeout_s: float) -> dict:
    """{"value": fn()} or {"error": exception}, or {} when ``fn`` has not returned within ``timeout_s``
    (it goes on in a daemon thread, given up on)."""
    box = {}

    def call():
        try:
            box["value"] = fn()
        except Exception as exc:  # noqa: BLE001 - handed to the caller
            box["error"] = exc

    thread = threading.Thread(target=call, name="dask-watch", daemon=True)
    thread.start()
    thread.join(timeout_s)
    return box


def watched_result(future, executor):
    """``future.result()``; on a Dask cluster (``dask_executor``) watched while it waits (DaskWatch), a
    cancelled future being the lost scheduler's."""
    from concurrent.futures import CancelledError

    watch = getattr(executor, "watch", None)  # set by dask_executor only
    if watch is None:
        return future.result()
    while True:
        try:
            return future.result(timeout=WATCH_EVERY_S)
        except TimeoutError:
            watch.check()
        except CancelledError:
            raise watch.lost() from None


def quiet_dask_logs() -> None:
    """Dask's own log lines (a reconnect's traceback when the scheduler goes) off stderr, for the command
    line, which says what happened in one line of its own."""
    import logging

    try:
        import distributed  # noqa: F401 - its loggers are configured on import
    except ImportError:
        return  # dask_executor says so in one line

    for name in [n for n in logging.root.manager.loggerDict if n == "distributed" or n.startswith("distributed.")]:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def close_client(client) -> None:
    """Close a Dask client within SCHEDULER_TIMEOUT_S, also when its scheduler is gone."""
    _within(client.close, SCHEDULER_TIMEOUT_S)


def _client_within(address: str, timeout_s: float):
    """``distributed.Client(address)`` within ``timeout_s`` whatever listens there: Dask's own timeout
    does not bound a service that accepts the connection and then says nothing (or something else),
    so the client is made in a thread that is given up on at the deadline."""
    from distributed import Client

    box = {}

    def connect():
        try:
            box["client"] = Client(address, timeout=f"{timeout_s}s")
        except BaseException as exc:  # noqa: BLE001 - handed to the caller as one line
            box["error"] = exc

    thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if thread.is_alive():
        raise SpringOptError(f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s "
                             f"(is something else listening there?)")
    if "error" in box:
        exc = box["error"]
        reason = (str(exc).splitlines() or [""])[0][:200] or type(exc).__name__
        raise SpringOptError(f"--scheduler {address}: not a Dask scheduler, or it cannot be reached "
                             f"({type(exc).__name__}: {reason})")
    return box["client"]


def scheduler_address(address: str) -> str:
    """``address`` as tcp://HOST:PORT (or tls://), checked: HOST:PORT gets tcp://; an inproc:// address
    (a cluster in this process) passes; anything else is an error naming --scheduler."""
    from urllib.parse import urlsplit

    text = address.strip()
    full = text if "://" in text else "tcp://" + text
    if full.startswith("inproc://"):
        return full
    try:
        parts = urlsplit(full)
        port = parts.port
    except ValueError:
        port, parts = None, None
    if parts is None or parts.scheme not in ("tcp", "tls") or not parts.hostname or port is None \
            or parts.path not in ("", "/"):
        raise SpringOptError(f"--scheduler {address}: give a Dask scheduler address tcp://HOST:PORT")
    return full


def check_reachable(address: str, timeout_s: float = 3.0) -> None:
    """Fail at once, in one line, when nothing listens at a scheduler address (Dask itself retries
    until its timeout)."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(scheduler_address(address))
    if parts.scheme == "inproc":
        return  # in this process: nothing to reach
    try:
        socket.create_connection((parts.hostname, parts.port), timeout=timeout_s).close()
    except OSError as exc:
        raise SpringOptError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                             f"({exc.strerror or exc})") from None


def stop_executor(executor) -> None:
    """Cancel what is queued and end local worker processes at once (their cells are in flight)."""
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # Dask's ClientExecutor: no cancel_futures (closing the client cancels them)
        executor.shutdown(wait=False)
    except Exception:  # noqa: BLE001 - best effort while stopping
        pass
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):
        if hasattr(process, "terminate"):
            process.terminate()
