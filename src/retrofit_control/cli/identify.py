"""``retrofit identify DATA.npz|DATA.mat --order N [--method era|n4sid] [--arx-order P] [--horizon H] --out model.npz``.

Reads arrays ``w`` (samples × dim w), ``v`` (samples × dim v) and ``dt`` from a NumPy ``.npz`` or MATLAB
``.mat`` file, as ``retrofit design`` reads its matrices (and, when present,
``feedthrough``: a known D₀, dim v × dim w, e.g. the stiffness of the operator's own links), identifies the
environment model Ḡ_apx : w → v (:func:`retrofit_control.envmodels.identification.identify_environment`) and
writes A, B, C, D (plus singular values, order, method, dt, hold, stability, fit) to ``--out``
atomically (a new or a regular file; see docs/reliability.md).  Beside it (stem + ``_validation``),
unless ``--no-report``: ``MODEL_validation.json`` (the validation report, the data advice and a key
``prediction``; :func:`retrofit_control.files.identification.save_validation`) and ``MODEL_validation.png``
(:func:`retrofit_control.reporting.identification_figures.validation_figure`); ``--truth ENV.npz`` adds the
error against a known environment, ``--holdout FRACTION`` (default 0.3) the held-out tail.
``--subsystem G.npz`` (the subsystem file as ``retrofit design`` reads it,
:func:`retrofit_control.files.matrices.load_subsystem`) runs the prediction-based choice
(:func:`retrofit_control.workflows.identification_choice.identification_choice`: candidates of every method at
``--order`` or 4, 8, 12, the kernel posterior ensemble, ``--draws``, ``--alpha``): ``prediction`` in the JSON
is the choice, and ``--out`` holds the *chosen* model (arrays ``choice_label``, ``choice_reason``); when the
prediction advises no controller ("none") ``--out`` holds the static model D₀, ``choice_label = "none"``,
a warning is printed and the exit status is 0 (nothing failed; do not install a controller).
Bad data and options out of their ranges (:data:`retrofit_control.defaults.RANGES`) give a one-line error
and exit status 2 before anything runs.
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
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from exc
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {n}")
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
    p.add_argument("--method", choices=("era", "n4sid", "iv", "kernel"), default="era",
                   help="identification method (default era; iv: instrumental variables, needs arrays u and/or d; "
                        "kernel: kernel-regularized FIR + ERA)")
    p.add_argument("--kernel", choices=("tc", "dc", "ss"), default=None,
                   help="prior of --method kernel (default tc; dc and ss are slower)")
    p.add_argument("--lags", type=_positive_int, default=None,
                   help="FIR length of --method kernel in samples (default round(30 s / dt))")
    p.add_argument("--hold", choices=("foh", "zoh"), default="foh", help="intersample behaviour of w (default foh)")
    p.add_argument("--max-order", type=_positive_int, default=12, help="cap of the automatic order (default 12)")
    p.add_argument("--dc-constraint", choices=("momentum",), default=None,
                   help="adjust D so that the DC gain has zero row and column sums (momentum conservation); "
                        "with --subsystem the choice's constraint (default: momentum or the null mode, where the "
                        "data support them)")
    p.add_argument("--rcond", type=float, default=None,
                   help="truncation of the ERA path's ARX least squares (default 3e-3; 1e-10 for noise-free data)")
    p.add_argument("--arx-order", type=_positive_int, default=None,
                   help="ARX order of the ERA path's Markov parameters (default 30, lowered for short records)")
    p.add_argument("--horizon", type=_positive_int, default=None,
                   help="block rows of the Hankel matrices (default: ERA 60, n4sid max(2·max-order, 30), "
                        "kernel a third of the lags)")
    p.add_argument("--out", required=True, metavar="MODEL",
                   help="output file with A, B, C, D (.npz, or .mat for MATLAB; a new or a regular file)")
    p.add_argument("--truth", metavar="ENV.npz", default=None,
                   help="a known environment (A, B, C, D, e.g. environment.npz of retrofit grid export): the report "
                        "adds its σ_max and the error ‖Ḡ − Ḡ_apx‖∞ over frequency")
    p.add_argument("--holdout", type=float, default=0.3, metavar="FRACTION",
                   help="fraction of the record held out at its end for the validation fit (default 0.3; 0: none)")
    p.add_argument("--no-report", action="store_true",
                   help="write only the model (no MODEL_validation.json and MODEL_validation.png)")
    p.add_argument("--subsystem", metavar="G.npz", default=None,
                   help="the subsystem G (arrays A, B, L, W, Gamma, S, C as for retrofit design): predict the retrofit "
                        "‖T_zd‖∞ of every candidate model, choose one (or none) and write the chosen model to --out")
    p.add_argument("--draws", type=_positive_int, default=None,
                   help="posterior draws of the prediction with --subsystem (default 100)")
    p.add_argument("--alpha", type=float, default=None,
                   help="control weight α of the designs the prediction compares, with --subsystem (default 0.2)")
    p.add_argument("--stand-in", choices=("kernel", "least-squares"), default=None,
                   help="with --subsystem: the prediction's model-error term drawn from the least-squares FIR of the "
                        "same lags (default; no prior: wider, calibrated intervals) or from the kernel posterior")
    p.set_defaults(func=run)


def run(args) -> int:
    """Handler of ``retrofit identify``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (0).
    """
    from retrofit_control.defaults import RANGES
    from retrofit_control.errors import ConfigError, IdentificationWarning
    from retrofit_control.files.atomic import output_file_target
    from retrofit_control.files.identification import (
        identify_from_file,
        load_model,
        save_model,
        validation_from_file,
        validation_paths,
    )
    from retrofit_control.linalg.checks import number_in_range

    options = {}
    for opt, key in (("--order", "order"), ("--max-order", "max_order"), ("--arx-order", "arx_order"),
                     ("--horizon", "horizon")):
        value = getattr(args, key)
        if value is not None:
            number_in_range(value, opt, RANGES[key], integer=True, error=ConfigError)
    for key in ("arx_order", "horizon"):
        if getattr(args, key) is not None:
            options[key] = getattr(args, key)
    if args.rcond is not None:
        options["rcond"] = number_in_range(args.rcond, "--rcond", RANGES["rcond"], error=ConfigError)
    if args.method == "n4sid" and ("rcond" in options or "arx_order" in options):
        raise ConfigError("--rcond and --arx-order belong to --method era; remove them for n4sid")
    if args.method == "kernel":
        if "rcond" in options or "arx_order" in options:
            raise ConfigError("--rcond and --arx-order belong to --method era; remove them for kernel")
        options["kernel"] = args.kernel or "tc"
        if args.lags is not None:
            options["n_lags"] = number_in_range(args.lags, "--lags", (1, 20_000), integer=True, error=ConfigError)
    elif args.kernel is not None or args.lags is not None:
        raise ConfigError(f"--kernel and --lags belong to --method kernel; remove them for {args.method}")
    report = not args.no_report
    holdout = number_in_range(args.holdout, "--holdout", RANGES["holdout"], error=ConfigError)
    if args.truth is not None and not report:
        raise ConfigError("--truth is compared with the model in the report; remove --no-report or --truth")
    choice_options = _choice_options(args, report)
    label = f"--out {args.out}"
    inputs = [args.data] + [p for p in (args.truth, args.subsystem) if p is not None]
    output_file_target(args.out, label, inputs=inputs)  # refused before the identification runs (data too)
    json_path, png_path = validation_paths(args.out)
    if report:
        for path in (json_path, png_path):
            output_file_target(path, f"{path} (beside --out)", inputs=inputs)
    truth = load_model(args.truth) if args.truth is not None else None
    subsystem = _checked_subsystem(args) if args.subsystem is not None else None
    with warnings.catch_warnings(record=True):  # the messages are in ident.warnings, printed below
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify_from_file(
            args.data, args.order, args.method, hold=args.hold, max_order=args.max_order,
            dc_constraint=args.dc_constraint, **options,
        )
    for msg in ident.warnings:
        print(f"retrofit: warning: {msg}", file=sys.stderr)
    if report:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            rep, advice = validation_from_file(
                args.data, ident, holdout=holdout, truth=truth, hold=args.hold, max_order=args.max_order,
                dc_constraint=args.dc_constraint, **options,
            )
    prediction = None
    if subsystem is None:
        save_model(args.out, ident, label=label)
        print(f"{args.out}: {ident.summary()}")
    else:
        prediction = _choose(args, ident, subsystem, choice_options, label)
    if report:
        _write_report(rep, advice, ident, args, json_path, png_path, prediction)
    return 0


def _choice_options(args, report: bool) -> dict:
    """The options of the prediction-based choice, checked before anything runs."""
    from retrofit_control import defaults
    from retrofit_control.defaults import RANGES
    from retrofit_control.errors import ConfigError
    from retrofit_control.linalg.checks import number_in_range

    if args.subsystem is None:
        if args.draws is not None or args.alpha is not None or args.stand_in is not None:
            raise ConfigError("--draws, --alpha and --stand-in belong to the prediction; add --subsystem G.npz or "
                              "remove them")
        return {}
    if not report:
        raise ConfigError("--subsystem writes its prediction into MODEL_validation.json; remove --no-report")
    alpha = defaults.ALPHA if args.alpha is None else number_in_range(args.alpha, "--alpha", RANGES["alpha"],
                                                                      error=ConfigError)  # fmt: skip
    draws = 100 if args.draws is None else number_in_range(args.draws, "--draws", (1, 100_000), integer=True,
                                                           error=ConfigError)  # fmt: skip
    return {"alpha": float(alpha), "n_draws": int(draws), **({"stand_in": args.stand_in} if args.stand_in else {})}


def _checked_subsystem(args):
    """G from ``--subsystem``, its dim w and dim v checked against the data's columns (exit 2 otherwise)."""
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.identification import load_identification_data
    from retrofit_control.files.matrices import load_subsystem

    G = load_subsystem(args.subsystem)
    w, v, _ = load_identification_data(args.data)
    if (w.shape[1], v.shape[1]) != (G.dims.w, G.dims.v):
        raise ConfigError(
            f"--subsystem {args.subsystem}: G has dim w = {G.dims.w} (rows of Gamma) and dim v = {G.dims.v} "
            f"(columns of L), but {args.data} has {w.shape[1]} w and {v.shape[1]} v column(s); give the subsystem "
            "the records were measured at"
        )
    return G


def _choose(args, ident, subsystem, options: dict, label: str) -> dict:
    """Run the choice on the data file, write the chosen model to ``--out`` and return the ``prediction`` dict."""
    import numpy as np

    from retrofit_control.errors import IdentificationError
    from retrofit_control.files.identification import (
        load_feedthrough,
        load_identification_data,
        load_instruments,
        save_model,
    )
    from retrofit_control.model.systems import Environment
    from retrofit_control.workflows.identification_choice import DC_CONSTRAINT, ORDERS, identification_choice

    w, v, dt = load_identification_data(args.data)
    D0 = load_feedthrough(args.data)
    D = np.zeros((v.shape[1], w.shape[1])) if D0 is None else D0
    orders = (int(args.order),) if args.order is not None else ORDERS
    # the --method kernel estimate is reused when it is the one the choice would make (known D0, default lags)
    est = ident.posterior if ident.method == "kernel" and args.lags is None and D0 is not None else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = identification_choice(w, v, dt, subsystem, feedthrough=D, instruments=load_instruments(args.data),
                                        orders=orders, estimate=est, dc_constraint=args.dc_constraint or DC_CONSTRAINT,
                                        **options)  # fmt: skip
        except IdentificationError as exc:
            out, nc = None, getattr(exc, "no_control", None)
            reason = f"nothing predicted ({exc}); no controller"
    if out is None:  # no_control: the pre-existing network's ‖T_zd‖∞ by the least-squares stand-in alone
        doc = {"chosen": "none", "reason": reason, "candidates": [], "ensemble": None,
               "no_control": None if nc is None else {"level": nc.level, **nc.as_json()["stand_in"]}}
        model = None
    else:
        doc = {**out["choice"], "posterior": out["posterior"], "notes": out["notes"], "settings": out["settings"]}
        model = out["_candidates"].get(doc["chosen"])
    chosen = doc["chosen"]
    if chosen == "static" or model is None:
        model = Environment.static(D, name="static model (D0)")
    extra = {"choice_label": np.array(chosen), "choice_reason": np.array(doc["reason"])}
    save_model(args.out, model, label=label, extra=extra)
    doc["written"] = {"file": args.out, "label": chosen, "order": int(model.n_states)}
    if chosen == "none":
        print(f"retrofit: warning: the prediction advises no controller: {doc['reason']}; {args.out} holds the "
              "static model D0 for reference only", file=sys.stderr)  # fmt: skip
    print(f"{args.out}: chosen {chosen} ({model.n_states} states): {doc['reason']}")
    return doc


def _write_report(rep, advice, ident, args, json_path: str, png_path: str, prediction: dict | None = None) -> None:
    """Write ``MODEL_validation.json`` and ``.png`` and print the held-out fit, the warnings and the advice."""
    from retrofit_control.files.identification import save_validation
    from retrofit_control.reporting.identification_figures import validation_figure

    doc = save_validation(json_path, rep, advice=advice, prediction=prediction,
                          inputs={"data": args.data, "truth": args.truth,
                                  **({"subsystem": args.subsystem} if args.subsystem is not None else {})},
                          label=f"{json_path} (beside --out)")
    validation_figure(doc, png_path, label=f"{png_path} (beside --out)")
    for msg in rep.warnings:
        if msg not in ident.warnings:
            print(f"retrofit: warning: {msg}", file=sys.stderr)
    for a in advice:
        print(f"retrofit: advice: {a.message}", file=sys.stderr)
    held = doc["holdout"] or {}
    fit = "none" if held.get("fit_mean") is None else f"{held['fit_mean']:.3f} (last {100 * held['fraction']:.0f} %)"
    err = doc["error"] or {}
    extra = ""
    if args.truth is not None:
        extra = ", ‖Ḡ − Ḡ_apx‖∞ = " + ("inf" if err.get("hinf") is None else f"{err['hinf']:.3g}")
    print(f"{json_path}, {png_path}: held-out fit {fit}{extra}, {len(advice)} advice")
