"""The ``retrofit`` command line.  Each verb lives in its own module of this package.

A verb module defines ``register(subparsers)``, which adds its parser and sets ``func`` to a handler
``handler(args) -> int``.  Errors derived from :class:`retrofit_control.errors.RetrofitError` are
printed as one line on stderr, with exit status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from retrofit_control.errors import ConfigError, RetrofitError

#: Verb modules, in the order they appear in ``retrofit --help``.
VERBS = ("reproduce", "design", "check", "identify", "grid", "bench")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as for every refusal
        self.exit(2, f"retrofit: error: {message}\n")


def check_jobs(jobs: int) -> None:
    """Refuse a ``--jobs`` value other than a positive integer or -1 (all cores)."""
    if jobs == 0 or jobs < -1:
        raise ConfigError(f"--jobs must be a positive integer or -1 (all cores), got {jobs}")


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


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``retrofit`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except RetrofitError as exc:
        print(f"retrofit: error: {exc}".replace("\n", " "), file=sys.stderr)
        return 2
    except OSError as exc:  # a file the user named cannot be read or written
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"retrofit: error: {exc.strerror or exc}{where}".replace("\n", " "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("retrofit: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
