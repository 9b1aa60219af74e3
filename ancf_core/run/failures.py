"""How an ``ancf`` command ends when it cannot finish: stopping signals, a missing optional
dependency, and the last resort for an error nobody expected.

Every such end is one line on stderr and an exit status (``128 + signal`` for a signal, 1 for a
failure); a run's ``run.json`` says ``"interrupted"`` or ``"failed"`` with the reason
(:func:`recorded`). ``ANCF_DEBUG=1`` in the environment adds the full traceback of an
unexpected error. Imports nothing of the package at module level: the CLI loads it first.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import sys
import threading
import traceback

DEBUG_ENV = "ANCF_DEBUG"
"""Environment variable: ``1`` prints the traceback of an unexpected error before its line."""

STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, n))  # SIGHUP: a closed terminal or ssh session
"""The signals that stop a run at its next output and keep what it computed."""


def exit_status(signum: int) -> int:
    """The status a shell reports for a command ended by signal ``signum``: 128 + signum
    (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP)."""
    return 128 + int(signum)


class Interrupted(KeyboardInterrupt):
    """A stopping signal arrived; ``signum`` says which (a KeyboardInterrupt, so that the
    integration and statics loops keep what they computed, as for Ctrl-C)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


def signal_of(err: BaseException) -> int:
    """The signal behind an interrupt: ``err.signum``, or SIGINT for a plain KeyboardInterrupt."""
    return getattr(err, "signum", signal.SIGINT)


class StopSignals:
    """Context manager: SIGINT, SIGTERM and SIGHUP stop the run at its next output (a batch
    system's kill or a closed terminal, not only Ctrl-C). The handler sets ``stop``, the stop
    request of this command's run (pass it to ``simulate(..., stop=signals.stop)``), and raises
    :class:`Interrupted` for whatever else is running (model build, statics). ``received`` is
    the last signal (or None), ``status`` its exit status, ``reason`` the words run.json
    records."""

    def __init__(self) -> None:
        self.received: int | None = None
        self.stop = threading.Event()
        self._previous: dict = {}

    @property
    def status(self) -> int:
        return exit_status(self.received or signal.SIGINT)

    @property
    def reason(self) -> str:
        return f"interrupted ({signal.Signals(self.received or signal.SIGINT).name})"

    def _handle(self, signum, frame) -> None:
        self.received = signum
        self.stop.set()
        raise Interrupted(signum)

    def __enter__(self) -> "StopSignals":
        try:
            self._previous = {s: signal.signal(s, self._handle) for s in STOP_SIGNALS}
        except ValueError:  # not the main thread: leave the signals alone
            self._previous = {}
        return self

    def __exit__(self, *exc) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)


class MissingExtra(ImportError):
    """An optional dependency of a command is not installed; the message names the pip extra."""


def require(modules: tuple[str, ...], command: str, extra: str) -> None:
    """Import ``modules`` or raise :class:`MissingExtra`: ``"ancf sweep needs dask: pip install
    'ancf-beam[sweep]'"``, told before anything is built or written."""
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError:
            raise MissingExtra(
                f"{command} needs {name}: pip install 'ancf-beam[{extra}]'") from None


@contextlib.contextmanager
def recorded(out):
    """Whatever ends the block by an exception (a crash, an interrupt, a full disk) is written
    into ``out/run.json`` as ``status`` ``"failed"`` or ``"interrupted"`` with the reason, then
    raised on: a run.json never says ``"running"`` or ``"ok"`` for a run that did not finish."""
    try:
        yield
    except BaseException as err:
        from ancf_core.run.results import record_end

        record_end(out, err)
        raise


def one_line(err: BaseException) -> str:
    """``<type>: <message>`` of ``err`` on one line (a message's line breaks become ``; ``)."""
    text = "; ".join(part.strip() for part in str(err).splitlines() if part.strip())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def last_resort(command: str, err: BaseException) -> int:
    """Tell an unexpected error of ``ancf <command>`` in one line on stderr (the traceback
    before it when ``ANCF_DEBUG=1``); return the exit status 1."""
    debug = os.environ.get(DEBUG_ENV, "") not in ("", "0")
    if debug:
        traceback.print_exception(err, file=sys.stderr)
    hint = "" if debug else f" (set {DEBUG_ENV}=1 for the traceback)"
    print(f"ancf: {command} failed: {one_line(err)}{hint}", file=sys.stderr)
    return 1
