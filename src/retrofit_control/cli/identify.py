"""``retrofit identify DATA.npz|DATA.mat --order N [--method era|n4sid] --out model.npz``.

Reads arrays ``w`` (samples × dim w), ``v`` (samples × dim v) and ``dt`` from a NumPy ``.npz`` or MATLAB
``.mat`` file, as ``retrofit design`` reads its matrices (and, when present,
``feedthrough``: a known D₀, dim v × dim w, e.g. the stiffness of the operator's own links), identifies the
environment model Ḡ_apx : w → v (:func:`retrofit_control.envmodels.identification.identify_environment`) and
writes A, B, C, D (plus singular values, order, method, dt, hold, stability, fit) to ``--out``
atomically.  Bad data give a one-line error and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
import warnings


def _positive_int(text: str) -> int:
    """``text`` as a positive integer, for argparse."""
    try:
        n = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"order must be a positive integer, got {text!r}") from exc
    if n < 1:
        raise argparse.ArgumentTypeError(f"order must be a positive integer, got {n}")
    return n


def register(subparsers) -> None:
    """Add the ``identify`` verb.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The verbs of the ``retrofit`` parser.
    """
    p = subparsers.add_parser(
        "identify",
        help="identify an environment model from measured w and v",
        description="Identify Ḡ_apx : w → v (continuous time, with feedthrough) from DATA.npz or DATA.mat (arrays "
        "w, v, dt; an optional array feedthrough fixes a known D).",
    )
    p.add_argument("data", metavar="DATA", help="NumPy .npz or MATLAB .mat: arrays w (samples × dim w), v, dt")
    p.add_argument("--order", type=_positive_int, default=None, help="model order (default: from the singular values)")
    p.add_argument("--method", choices=("era", "n4sid"), default="era", help="identification method (default era)")
    p.add_argument("--hold", choices=("foh", "zoh"), default="foh", help="intersample behaviour of w (default foh)")
    p.add_argument("--max-order", type=_positive_int, default=12, help="cap of the automatic order (default 12)")
    p.add_argument("--dc-constraint", choices=("momentum",), default=None,
                   help="adjust D so that the DC gain has zero row and column sums (momentum conservation)")
    p.add_argument("--rcond", type=float, default=None,
                   help="truncation of the ERA path's ARX least squares (default 3e-3; 1e-10 for noise-free data)")
    p.add_argument("--out", required=True, metavar="MODEL", help="output file with A, B, C, D (.npz, or .mat for MATLAB)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Handler of ``retrofit identify``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from retrofit_control.errors import IdentificationWarning
    from retrofit_control.files.identification import identify_from_file, save_model

    with warnings.catch_warnings(record=True):  # the messages are in ident.warnings, printed below
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify_from_file(
            args.data, args.order, args.method, hold=args.hold, max_order=args.max_order,
            dc_constraint=args.dc_constraint, **({} if args.rcond is None else {"rcond": args.rcond}),
        )
    for msg in ident.warnings:
        print(f"retrofit: warning: {msg}", file=sys.stderr)
    save_model(args.out, ident)
    print(f"{args.out}: {ident.summary()}")
    return 0
