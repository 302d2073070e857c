"""Ctrl-C during long fits whose inner loops are numba-compiled.

An interrupt that arrives while a compiled kernel runs reaches Python as a ``SystemError`` caused
by the ``KeyboardInterrupt``, and one raised in a callback while numba compiles is dropped.
:func:`interruptible` wraps a ``fit`` method so that either surfaces as the ``KeyboardInterrupt``
it is, within about a second; the ``lfdkit`` command then prints ``interrupted`` and exits 130.
"""

from __future__ import annotations

import signal
import sys
import threading
from functools import wraps
from typing import Any

__all__ = ["interruptible", "interrupt_behind", "SigintGuard", "INTERRUPT_RESEND_S"]


def interrupt_behind(exc: BaseException | None) -> bool:
    """Whether a ``KeyboardInterrupt`` is in the chain of causes of ``exc``."""
    for _ in range(100):
        if exc is None:
            return False
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


INTERRUPT_RESEND_S = 0.2
"""Seconds after which a Ctrl-C that did not stop an :func:`interruptible` fit is delivered again."""


class SigintGuard:
    """Ctrl-C handling of a fit in the main thread: an interrupt is never lost.

    numba calls back into Python while it compiles or loads its cache; a ``KeyboardInterrupt``
    raised in such a callback is printed as "Exception ignored" and dropped, and the fit runs
    on.  While installed, the first SIGINT starts a thread that delivers SIGINT again every
    :data:`INTERRUPT_RESEND_S` seconds until the interrupt has stopped the fit, and the dropped
    interrupts are not printed.
    """

    def __init__(self) -> None:
        self.pressed = threading.Event()
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        self._old_handler = signal.signal(signal.SIGINT, self._on_sigint)
        self._old_hook = sys.unraisablehook
        sys.unraisablehook = self._unraisable

    @classmethod
    def install(cls) -> SigintGuard | None:
        """A guard, or None outside the main thread or when SIGINT has a handler of the caller's."""
        if threading.current_thread() is not threading.main_thread() \
                or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
            return None
        return cls()

    def _on_sigint(self, signum: int, frame: Any) -> None:
        if not self.pressed.is_set():
            self.pressed.set()
            self._thread = threading.Thread(target=self._resend, name="lfdkit-sigint", daemon=True)
            self._thread.start()
        raise KeyboardInterrupt

    def _resend(self) -> None:
        while not self._done.wait(INTERRUPT_RESEND_S):
            signal.raise_signal(signal.SIGINT)

    def _unraisable(self, info: Any) -> None:
        if not (self.pressed.is_set() and isinstance(info.exc_value, KeyboardInterrupt)):
            self._old_hook(info)

    def remove(self) -> None:
        """Stop resending and restore the previous SIGINT handler and unraisable hook."""
        self._done.set()
        try:
            if self._thread is not None:
                self._thread.join()
        finally:
            signal.signal(signal.SIGINT, self._old_handler)
            sys.unraisablehook = self._old_hook


def interruptible(fit: Any) -> Any:
    """Make Ctrl-C during ``fit`` surface as ``KeyboardInterrupt``, within about a second.

    An interrupt that arrives while numba's compiled kernels run reaches Python as a
    ``SystemError`` (a function "returned a result with an exception set") caused by the
    ``KeyboardInterrupt``; it is raised as the ``KeyboardInterrupt`` it is.  One that numba
    drops (raised in a callback while it compiles) is delivered again (:class:`SigintGuard`).
    """

    @wraps(fit)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        guard = SigintGuard.install()
        try:
            out = fit(self, *args, **kwargs)
        except SystemError as exc:
            if not interrupt_behind(exc):
                raise
            raise KeyboardInterrupt() from None
        finally:
            if guard is not None:
                guard.remove()
        if guard is not None and guard.pressed.is_set():  # the fit ended before a resent interrupt landed
            raise KeyboardInterrupt()
        return out

    return wrapper
