"""cli/__init__.py: once a signal stops the command, other threads' exceptions are not reported (a worker pool torn
down by Ctrl-C can fail in its own threads: loky's ExecutorManagerThread, ``KeyError``); before it, they are.

In-process and deterministic, the counterpart of the race that tests/system/test_signals.py can only hit by chance.
"""

from __future__ import annotations

import signal
import threading

import pytest

from retrofit_control import cli


def _raise_in_a_thread(exc: Exception) -> None:
    def target():
        raise exc

    t = threading.Thread(target=target, name="ExecutorManagerThread")
    t.start()
    t.join()


def test_other_threads_are_reported_until_a_signal_stops_the_command(monkeypatch):
    seen: list = []
    monkeypatch.setattr(threading, "excepthook", lambda args: seen.append(type(args.exc_value).__name__))
    with cli._signals():
        _raise_in_a_thread(ValueError("a real failure, before any signal"))
        assert seen == ["ValueError"]
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)  # what Ctrl-C delivers to the main thread
        _raise_in_a_thread(KeyError(1))  # the torn-down pool's thread: dropped
    assert seen == ["ValueError"]
    cli._STOPPED_BY.clear()


def test_sigterm_stops_too_and_a_later_command_reports_again(monkeypatch):
    seen: list = []
    monkeypatch.setattr(threading, "excepthook", lambda args: seen.append(type(args.exc_value).__name__))
    with pytest.raises(cli.Terminated), cli._signals():
        signal.raise_signal(signal.SIGTERM)
    _raise_in_a_thread(KeyError(2))  # the process is exiting: still quiet
    assert seen == []
    with cli._signals():  # the next command in this process starts reporting again
        _raise_in_a_thread(KeyError(3))
    assert seen == ["KeyError"]


def test_the_handlers_are_restored_after_the_command():
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with cli._signals():
        assert signal.getsignal(signal.SIGINT) is cli._raise_stop
    assert {s: signal.getsignal(s) for s in before} == before


@pytest.mark.parametrize("signum, code, line", [(signal.SIGINT, 130, "retrofit: interrupted"),
                                                (signal.SIGTERM, 143, "retrofit: terminated")])
def test_an_error_while_a_signal_unwinds_the_command_is_that_stop(monkeypatch, capsys, signum, code, line):
    """A library's clean-up cut half-way by the signal raises something else (loky's process start:
    ``UnboundLocalError``): the command still exits as stopped by that signal, in one line, not as an internal
    error; without a signal the same exception is an internal error (exit 3)."""

    def run(argv):
        try:
            signal.raise_signal(signum)
        except KeyboardInterrupt:
            raise UnboundLocalError("cannot access local variable 'parent_r'") from None

    monkeypatch.setattr(cli, "_run", run)
    assert cli.main(["design"]) == code
    assert capsys.readouterr().err.strip().splitlines()[-1] == line

    def broken(argv):
        raise UnboundLocalError("cannot access local variable 'parent_r'")

    monkeypatch.setattr(cli, "_run", broken)
    assert cli.main(["design"]) == 3
    assert "internal error: UnboundLocalError" in capsys.readouterr().err
