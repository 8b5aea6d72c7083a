"""The ``retrofit`` command line.  Each verb lives in its own module of this package.

A verb module defines ``register(subparsers)``, which adds its parser and sets ``func`` to a handler
``handler(args) -> int``.  :func:`main` is the only place that turns exceptions into exit codes, and
it never lets a traceback through:

====  =====================================================================================
0     success (``check``: every loop stable)
1     ``check`` and ``grid contingencies`` only (:data:`CHECK_VERBS`): an admissible environment is
      destabilized (FAIL)
2     bad input, refused up front: one line ``retrofit: error: ...`` on stderr naming the file, key,
      option or matrix (every :class:`~retrofit_control.errors.RetrofitError`, an unreadable or
      unwritable file, a job too large for the machine's memory, a standard output that cannot be
      written: ``retrofit: error: standard output: cannot write (No space left on device)``)
3     internal error: anything unforeseen, one line ``retrofit: internal error: ...`` (a bug: please
      report it with the command line); also an out-of-memory failure the estimates did not foresee
130   interrupted by Ctrl-C (SIGINT); 143 terminated (SIGTERM), 129 hang-up (SIGHUP): the same clean-up
      as Ctrl-C (no staging folder left, worker processes stopped)
====  =====================================================================================

Warnings are printed as one line each (``retrofit: warning: ...``).  Output is printed safely: characters
that stdout's encoding cannot hold (``PYTHONIOENCODING=ascii``) are printed as escapes, a closed stderr
(``2>&-``) swallows the messages (they never go to stdout), a stderr that cannot be written is ignored.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterator

from retrofit_control.errors import RetrofitError

#: Verb modules, in the order they appear in ``retrofit --help``.
VERBS = ("reproduce", "design", "check", "identify", "operators", "grid", "topologies", "bench")

#: Exit codes (see the module docstring).
EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: The verbs that check and may exit 1 (FAIL): ``check`` and ``grid contingencies`` (verb, sub-verb).
CHECK_VERBS = frozenset({("check", None), ("grid", "contingencies"), ("grid", "operators")})


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C's KeyboardInterrupt so that every clean-up path runs."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as for every refusal
        self.exit(2, f"retrofit: error: {message}\n")


def check_jobs(jobs: int) -> None:
    """Refuse a ``--jobs`` value other than -1 (all cores) or 1 … 4 × the machine's cores.

    Parameters
    ----------
    jobs : int
        The ``--jobs`` value.

    Raises
    ------
    retrofit_control.errors.ConfigError
        The value is out of that range.
    """
    from retrofit_control.workflows.parallel import check_jobs as check

    check(jobs, name="--jobs")


#: The signal that is stopping the command, once one is: from then on, what other threads raise is not reported, and
#: an exception the main thread raises while it unwinds is the stop (:func:`_stop_signal`).
_STOPPED_BY: list[int] = []


def _raise_stop(signum: int, frame) -> None:
    """The handler of SIGINT, SIGTERM and SIGHUP: keep the signal, raise its stop (:func:`_stop_signal`)."""
    _STOPPED_BY[:] = [signum]
    raise _stop_signal()


def _stop_signal() -> KeyboardInterrupt:
    """The stop of the signal kept: KeyboardInterrupt for SIGINT, else :class:`Terminated`; also raised for an
    exception while the command unwinds after it (a library's clean-up interrupted half-way, e.g. loky's process
    start: ``UnboundLocalError``)."""
    return KeyboardInterrupt() if _STOPPED_BY[0] == signal.SIGINT else Terminated(_STOPPED_BY[0])


def _quiet_when_stopping(previous):
    """A ``threading.excepthook`` that drops the exceptions of other threads once a signal stops the command.

    A worker pool torn down by Ctrl-C can fail in its own threads (loky's ExecutorManagerThread looking up a
    cancelled task: ``KeyError``); the command stops anyway and says so in one line.  Before a signal, every
    exception reaches ``previous``."""

    def hook(args) -> None:
        if not _STOPPED_BY:
            previous(args)

    return hook


@contextlib.contextmanager
def _signals() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated`, SIGINT KeyboardInterrupt, while the command runs (main thread
    only); after either, other threads' exceptions are not reported (:func:`_quiet_when_stopping`)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = [s for s in ("SIGTERM", "SIGHUP") if hasattr(signal, s)]
    old = {}
    for s in names:
        sig = getattr(signal, s)
        if signal.getsignal(sig) == signal.SIG_IGN:  # e.g. started under nohup: keep ignoring
            continue
        old[sig] = signal.signal(sig, _raise_stop)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not when SIGINT is ignored (background)
        old[signal.SIGINT] = signal.signal(signal.SIGINT, _raise_stop)
    previous_hook = threading.excepthook
    threading.excepthook = _quiet_when_stopping(previous_hook)
    _STOPPED_BY.clear()
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if not _STOPPED_BY:  # stopping: a pool's threads may still fail while the process exits
            threading.excepthook = previous_hook


class StreamWriteError(Exception):
    """Standard output could not be written (a full disk, ``> /dev/full``): exit 2, naming the stream."""

    def __init__(self, name: str, error: OSError) -> None:
        super().__init__(f"{name}: cannot write ({error.strerror or error})")
        self.error = error


class _SafeStream:
    """A text stream that prints what its encoding cannot hold as escapes (``PYTHONIOENCODING=ascii``) and
    turns a write failure into :class:`StreamWriteError` (stdout) or drops it (stderr: nowhere to report it).
    A closed reader (``BrokenPipeError``) passes through: it stops the run quietly."""

    def __init__(self, stream, name: str, *, report: bool) -> None:
        self._stream = stream
        self._name = name
        self._report = report

    def _call(self, fn, *args):
        try:
            return fn(*args)
        except BrokenPipeError:
            if self._report:
                raise
        except OSError as exc:
            if self._report:
                raise StreamWriteError(self._name, exc) from exc
        except ValueError:  # a stream closed under us (stderr of a closed terminal)
            if self._report:
                raise
        return None

    def write(self, text: str):
        try:
            text.encode(getattr(self._stream, "encoding", None) or "utf-8")
        except (UnicodeEncodeError, LookupError):
            enc = getattr(self._stream, "encoding", None) or "ascii"
            text = text.encode(enc, "backslashreplace").decode(enc, "replace")
        return self._call(self._stream.write, text)

    def flush(self) -> None:
        self._call(self._stream.flush)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


@contextlib.contextmanager
def _safe_streams() -> Iterator[None]:
    """stdout and stderr as :class:`_SafeStream` while the command runs; a closed stream (``2>&-``, which
    Python gives as ``None``) is replaced by the null device, so that nothing meant for stderr reaches stdout."""
    old = sys.stdout, sys.stderr
    opened = []
    streams = []
    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is None:
            stream = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 - closed below
            opened.append(stream)
        label = {"stdout": "standard output", "stderr": "standard error"}[name]
        streams.append(_SafeStream(stream, label, report=name == "stdout"))
    sys.stdout, sys.stderr = streams
    try:
        yield
    finally:
        sys.stdout, sys.stderr = old
        for f in opened:
            f.close()


def _say(text: str) -> None:
    """One line on stderr; never raises (a stderr that cannot be written has nowhere to report it)."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        print(text, file=sys.stderr)


def _discard_stdout() -> None:
    """Point fd 1 at the null device, so that the interpreter's last flush of stdout cannot fail again."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    text = str(message).replace("\n", " ").strip()
    _say(f"retrofit: warning: {text} ({category.__name__})")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available verb."""
    from retrofit_control.version import __version__

    parser = _Parser(prog="retrofit", description="Retrofit control with approximate environment models.")
    parser.add_argument("--version", action="version", version=f"retrofit-control {__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    for verb in VERBS:
        try:
            module = importlib.import_module(f"{__name__}.{verb}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{verb}":
                continue
            raise
        module.register(sub)
    return parser


def _run(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    code = int(args.func(args) or 0)
    if code == EXIT_FAIL and (args.verb, getattr(args, "grid_verb", None)) not in CHECK_VERBS:
        code = EXIT_INTERNAL  # exit 1 means a failed check, nothing else
    sys.stdout.flush()  # a stdout that cannot be written is reported here, not by the interpreter at exit
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``retrofit`` console script: run one verb and return its exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (see the module docstring).  ``--help`` and ``--version`` and option errors of
        argparse exit through :class:`SystemExit` (0 and 2).
    """
    with _safe_streams():
        return _guarded(argv)


def _guarded(argv: list[str] | None) -> int:
    """:func:`main` inside the safe streams: the one mapping of exceptions to exit codes."""
    try:
        with _signals(), warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            try:
                return _run(argv)
            except Exception as exc:  # raised while a signal stops the command: that stop, not an error
                if _STOPPED_BY:
                    raise _stop_signal() from exc
                raise
    except Terminated as exc:
        _say("retrofit: terminated" + (" (hang-up)" if exc.signum == getattr(signal, "SIGHUP", None) else ""))
        return 128 + exc.signum
    except KeyboardInterrupt:
        _say("retrofit: interrupted")
        return EXIT_INTERRUPTED
    except RetrofitError as exc:
        _say(_one_line(f"retrofit: error: {exc}"))
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # the reader of stdout went away (retrofit ... | head): stop quietly
        _discard_stdout()
        return 128 + getattr(signal, "SIGPIPE", 13)
    except StreamWriteError as exc:  # stdout is a full disk (> /dev/full): say so, on stderr
        _discard_stdout()
        _say(_one_line(f"retrofit: error: {exc}"))
        return EXIT_BAD_INPUT
    except MemoryError:
        _say("retrofit: internal error: ran out of memory (the job is larger than the checks before it "
             "estimated); give it a smaller problem or more memory, and please report it")
        return EXIT_INTERNAL
    except OSError as exc:  # a file the user named cannot be read or written
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        _say(_one_line(f"retrofit: error: {exc.strerror or exc}{where}"))
        return EXIT_BAD_INPUT
    except SystemExit:  # --help, --version, argparse's refusals: their text must reach stdout too
        try:
            sys.stdout.flush()
        except StreamWriteError as exc:
            _discard_stdout()
            _say(_one_line(f"retrofit: error: {exc}"))
            return EXIT_BAD_INPUT
        except BrokenPipeError:
            _discard_stdout()
            return 128 + getattr(signal, "SIGPIPE", 13)
        raise
    except Exception as exc:  # noqa: BLE001 - the last resort: one line, never a traceback
        detail = _one_line(str(exc))[:300]
        _say(
            f"retrofit: internal error: {type(exc).__name__}: {detail} (this is a bug; please report it with "
            "the command line)"
        )
        return EXIT_INTERNAL


__all__ = ["CHECK_VERBS", "EXIT_BAD_INPUT", "EXIT_FAIL", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_OK", "StreamWriteError",
           "Terminated", "build_parser", "check_jobs", "main"]

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
