"""SIGTERM handled like Ctrl-C: the run stops the same way and says which signal it was.

Inside :func:`terminate_as_interrupt` a SIGTERM raises :class:`Terminated`, a
``KeyboardInterrupt``, in the main thread, so every path that handles Ctrl-C (workers
stopped, temporary files removed, the manifest marked ``interrupted``) handles it too. The
exit codes follow the shell convention 128 + signal number: 130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator


class Terminated(KeyboardInterrupt):
    """Raised by SIGTERM while :func:`terminate_as_interrupt` is active."""


def exit_code(err: BaseException) -> int:
    return 128 + (signal.SIGTERM if isinstance(err, Terminated) else signal.SIGINT)


def signal_name(err: BaseException) -> str:
    return "terminated (SIGTERM)" if isinstance(err, Terminated) else "interrupted"


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` in this (main) thread; restore it afterwards.
    (SIGINT keeps its disposition: an inherited 'ignore', e.g. of a background job, stays.)"""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old_term = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def signals_blocked() -> Iterator[None]:
    """Hold back SIGINT and SIGTERM (delivered when the block ends), e.g. around
    ``os.fork``: a signal that arrives during the fork would otherwise be raised inside the
    interpreter's at-fork hooks, where the exception is printed and ignored, and Ctrl-C
    would be lost (seen in about half of the tries during plotting). A forked child inherits
    the block and must call :func:`unblock` after setting its own handlers."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def unblock() -> None:
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back in Python (their handlers only record them) until the
    block ends, then act on the first one as its handler would (KeyboardInterrupt,
    Terminated, or the default action re-delivered). Unlike :func:`signals_blocked` it holds
    in a process with other threads too, where the kernel hands a process-directed signal to
    any thread that does not block it. An ignored signal stays ignored. Main thread only
    (elsewhere a no-op: Python runs signal handlers in the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    old = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    for s, handler in old.items():
        if handler is not signal.SIG_IGN:
            signal.signal(s, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        for s, handler in old.items():
            if handler is not signal.SIG_IGN:
                signal.signal(s, handler)
        if pending:
            handler = old[pending[0]]
            if callable(handler):
                handler(pending[0], None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), pending[0])
