"""Ctrl-C and SIGTERM in every command: one line ``error: interrupted``, exit 130 (SIGINT) or 143 (SIGTERM).

Both signals raise KeyboardInterrupt in the main thread, so that the ``finally`` blocks run (worker
pools stopped, files closed, map.json written) instead of the process ending where it stands, which
is SIGTERM's default and leaves a pool's semaphores to the resource tracker's "leaked semaphore"
warning. The signal is also recorded: a solver that swallows the KeyboardInterrupt (IPOPT stops with
a status, CVODES reports a failed right-hand side) and turns it into an error or a result still
ends as "interrupted", not as the failure it caused.
"""

from __future__ import annotations

import signal
import threading

from ..optimise.nlp import defer_interrupt

_received: list[int] = []
SIGNALS = (signal.SIGINT, signal.SIGTERM)


def handle(signum, frame) -> None:
    """The handler of both signals: record it, then interrupt the main thread, at once or, inside an
    IPOPT solve, as the solve returns (optimise.nlp.defer_interrupt: raised inside, CasADi prints a
    warning line of its own)."""
    _received.append(signum)
    if not defer_interrupt():
        raise KeyboardInterrupt


def install() -> dict:
    """Handle SIGINT and SIGTERM (``handle``) from now on, with no signal recorded yet; the previous
    handlers, for ``restore``. Outside the main thread (where signals cannot be handled) nothing changes."""
    _received.clear()
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.signal(sig, handle) for sig in SIGNALS}


def restore(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def received() -> int | None:
    """The first signal received since ``install``, or None."""
    return _received[0] if _received else None


def exit_code() -> int:
    """128 + the signal's number, as a shell reports a process ended by it: 130 for SIGINT (also for a
    KeyboardInterrupt without a signal), 143 for SIGTERM."""
    return 128 + (received() or signal.SIGINT)
