"""Keeping solver chatter off stdout, so that the CLI's stdout is its output alone (``--json`` parses).

IPOPT, other C solvers and CasADi's plug-ins print from C, to file descriptor 1, whatever Python's
``sys.stdout`` is; CasADi's own messages go through Python's ``sys.stdout``. ``solver_output_to_stderr``
sends both to stderr while a computation runs; the command prints its results after the block.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys


@contextlib.contextmanager
def solver_output_to_stderr():
    """Within the block, file descriptor 1 and ``sys.stdout`` both write to stderr."""
    with contextlib.redirect_stdout(sys.stderr):
        saved = _duplicate_stdout()
        if saved is None:  # no real fd 1 (e.g. an embedding host): sys.stdout only
            yield
            return
        try:
            os.dup2(2, 1)
            yield
        finally:
            _flush_c_stdout()
            os.dup2(saved, 1)
            os.close(saved)


def _duplicate_stdout() -> int | None:
    """A copy of file descriptor 1, everything written so far flushed to it (None without one)."""
    try:
        sys.__stdout__.flush()
        _flush_c_stdout()
        return os.dup(1)
    except (AttributeError, OSError, ValueError):
        return None


def _flush_c_stdout() -> None:
    """Flush C's stdout buffer, so that nothing printed inside the block comes out after it."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (AttributeError, OSError):  # no C library to ask (not POSIX)
        pass


#: A long computation says it is alive on stderr this often [s].
HEARTBEAT_S = 20.0


@contextlib.contextmanager
def still_running(what: str):
    """While the block runs, one line on stderr every HEARTBEAT_S seconds ('  design: still running
    after 40 s'), so that a computation of minutes shows it has not hung."""
    import threading
    import time

    done, started, every = threading.Event(), time.perf_counter(), HEARTBEAT_S

    def beat():
        while not done.wait(every):
            print(f"  {what}: still running after {time.perf_counter() - started:.0f} s", file=sys.stderr,
                  flush=True)

    thread = threading.Thread(target=beat, name="heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
