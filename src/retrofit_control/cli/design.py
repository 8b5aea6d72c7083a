"""``retrofit design CASE.toml --out DIR``: design a retrofit controller from a case file.

Python API: :func:`retrofit_control.files.case.load_case`, :func:`retrofit_control.workflows.design.design_case`,
:func:`retrofit_control.reporting.design_report.write_design`.

A case with ``[[operator]]`` tables (several operators, docs/operators.md) designs every operator's controller
from its own subsystem and model and writes ``controller_<name>.npz`` / ``.mat``, ``simple_controller_<name>.npz``,
``report.json`` and ``report.md`` (:func:`retrofit_control.workflows.operators.case.design_multi_case`,
:func:`retrofit_control.reporting.operators_report.write_multi_design`).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def register(subparsers) -> None:
    """Add the ``design`` verb.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The verbs of the ``retrofit`` parser.
    """
    p = subparsers.add_parser(
        "design",
        help="design a retrofit controller from a case file (TOML)",
        description=(
            "Read CASE.toml (subsystem, optional true environment, environment model, module controller), "
            "design u = +K(y, w, v) (Theorem 3.3; positive feedback, feedback_sign = 1 in the files) and write "
            "controller.npz, controller.mat, simple_controller.npz, report.json and report.md (with figures) into "
            "DIR, atomically."
        ),
    )
    p.add_argument("case", metavar="CASE.toml", help="the case file; paths inside are relative to it")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder, replaced whole (created; may hold only files that design writes)")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the PNG figures of report.md (and, without --fault, the fault simulation of a [grid] case)")
    fault = p.add_mutually_exclusive_group()
    fault.add_argument("--fault", action="store_true", default=None,
                       help="a case with [grid]: simulate the grid study's fault (fault.npz, report.json's fault) even "
                       "with --no-figures (about 15 s of CPU); a case read by ANDES only with --fault (minutes)")
    fault.add_argument("--no-fault", dest="fault", action="store_false",
                       help="a case with [grid]: skip the fault simulation (fault.png, fault.npz)")
    p.add_argument("--sample-time", metavar="TS",
                   help="also write controller_discrete.npz: K discretized at TS seconds, its sampled-data loop "
                   "judged and the largest stable sample time per method in report.json")
    p.add_argument("--sample-method", metavar="METHOD", default=None,
                   help="discretization of --sample-time: tustin (default), zoh or foh")
    p.set_defaults(func=run)


def _num(x) -> str:
    return "—" if x is None else (f"{x:.6g}" if isinstance(x, float) else str(x))


def run(args: argparse.Namespace) -> int:
    """Handler of ``retrofit design``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (0).
    """
    from retrofit_control.files.atomic import check_output_dir
    from retrofit_control.files.case import load_case
    from retrofit_control.files.multi_case import is_multi_case
    from retrofit_control.files.run_inputs import case_inputs
    from retrofit_control.reporting.design_report import DESIGN_FILES, write_design
    from retrofit_control.workflows.design import design_case

    t0 = time.perf_counter()
    label = f"--out {args.out}"
    sample_time = _sample_time_option(args)
    inputs = case_inputs(args.case)  # the folder is replaced whole: none of the case's files may be in it
    if is_multi_case(args.case):
        if sample_time is not None:
            from retrofit_control.errors import ParameterError

            raise ParameterError("--sample-time: a case with [[operator]] tables has several controllers; discretize "
                                 "each with retrofit_control.synthesis.sampled.discretize_controller")
        check_output_dir(args.out, None, label=label, inputs=inputs)  # the names are checked once the case is read
        return _run_multi(args, Path(args.out), t0, inputs)
    check_output_dir(args.out, DESIGN_FILES, label=label, inputs=inputs)  # before the design: refused at once
    case = load_case(args.case)
    simulate = (not args.no_figures) if getattr(args, "fault", None) is None else bool(args.fault)
    if case.grid is not None and case.grid.kind == "andes" and args.fault is not True:
        simulate = False  # ANDES's own simulation takes minutes: only when asked for
    result = design_case(case, sample_time=sample_time, sample_method=args.sample_method or "tustin", fault=simulate)
    out = write_design(result, Path(args.out), figures=not args.no_figures, label=label)
    r = result.report()
    m, mc, ev = r["model"], r["module_controller"], r["evaluation"]
    print(f"model: {m['kind']}, order {m['order']}; ‖Ḡ − Ḡ_apx‖∞ = {_num(m['modeling_error_hinf'])}")
    print(f"module controller: {mc['method']}, {mc['states']} states, γ = {_num(mc['gamma'])}, J_α = {_num(mc['j_alpha'])}")
    print(f"retrofit controller: {r['controller']['states']} states, inputs (y, w, v), acting as u = +K(y, w, v)")
    act = r.get("actuator")
    if act:
        lim = ", ".join("inf" if x is None else f"{x:g}" for x in act["limit"])
        print(f"actuator: abs(u) ≤ {lim}, anti-windup {act['anti_windup']}, {act['states']} states; certificate "
              f"{act['certificate']['kind']}")  # fmt: skip
    if ev is not None:
        rr, sm = ev["retrofit"], ev["simple"]
        print(
            f"evaluation: no control {_num(ev['no_control_hinf'])}; retrofit stable={rr['stable']} "
            f"‖T_zd‖∞ = {_num(rr['hinf'])} (γ̂⁺ = {_num(rr['gamma_hat'])}, γ̌⁺ = {_num(rr['gamma_check'])}, "
            f"bounds hold: {rr['bounds_hold']}); simple stable={sm['stable']} ‖T_zd‖∞ = {_num(sm['hinf'])}"
        )
    sp = r.get("sampled")
    if sp:
        edge = ", ".join(f"{m} {x['largest_stable']:.4g} s" if x["largest_stable"] else f"{m} none"
                         for m, x in (sp["largest_stable"] or {}).items())
        print(f"sampled: Ts = {sp['dt']:g} s ({sp['method']}), sampled-data loop "
              f"{sp['verdict']['verdict'] if sp['verdict'] else 'not judged (no [environment])'}"
              + (f"; largest stable Ts found: {edge}" if edge else ""))
    fl = r.get("fault")
    if fl:
        _print_fault(fl)
    for w in r["warnings"]:
        print(f"warning: {w}")
    figs = "" if args.no_figures else ", impulse, bode and controller figures (.png, .pdf)"
    disc = ", controller_discrete.npz" if sp else ""
    if fl and fl.get("simulated"):
        disc += ", fault.npz" + ("" if args.no_figures else ", fault.png")
    print(
        f"wrote {out}/ (controller.npz, controller.mat, simple_controller.npz{disc}, report.json, report.md{figs}) "
        f"in {time.perf_counter() - t0:.1f} s"
    )
    return 0


def _print_fault(fl: dict) -> None:
    """The fault line of a ``[grid]`` case."""
    if not fl.get("simulated"):
        print(f"fault: {fl['note']}")
        return
    runs = fl["runs"]
    peaks = ", ".join(f"{n} {_num(m.get('peak_omega_k'))}" if "failed" not in m else f"{n} failed" for n, m in runs.items())
    print(f"fault at bus {fl['fault_bus']} (trip {fl['tripped'] or 'none'}, abs(u) ≤ {fl['limit']:g}): peak "
          f"abs(Δω{fl['generator_bus']}) {peaks}; retrofit {'no harm' if fl['no_harm'] else 'HARM'} against no "
          "control")  # fmt: skip


def _sample_time_option(args: argparse.Namespace) -> float | None:
    """``--sample-time`` and ``--sample-method`` checked before anything is read (ParameterError: exit 2)."""
    from retrofit_control.errors import ParameterError
    from retrofit_control.workflows.design import SAMPLED_METHODS

    if args.sample_method is not None and args.sample_method not in SAMPLED_METHODS:
        raise ParameterError(f"--sample-method must be one of {', '.join(SAMPLED_METHODS)}, got {args.sample_method!r}")
    if args.sample_time is None:
        if args.sample_method is not None:
            raise ParameterError("--sample-method needs --sample-time (the sample time to discretize K at)")
        return None
    from retrofit_control.synthesis.sampled import check_sample_time

    try:
        value = float(args.sample_time)
    except ValueError:
        value = args.sample_time
    return check_sample_time(value, name="--sample-time")


def _run_multi(args: argparse.Namespace, target: Path, t0: float, inputs: list) -> int:
    """``retrofit design`` on a case with ``[[operator]]`` tables."""
    from retrofit_control.errors import InputFileError
    from retrofit_control.files.atomic import check_output_dir
    from retrofit_control.files.multi_case import load_multi_case
    from retrofit_control.reporting.operators_report import multi_design_files, write_multi_design
    from retrofit_control.workflows.operators.case import design_multi_case

    label = f"--out {args.out}"
    case = load_multi_case(args.case)
    check_output_dir(target, multi_design_files(case.names), label=label, inputs=inputs)  # before the designs
    result = design_multi_case(case)
    try:
        out = write_multi_design(result, target, label=label)
    except OSError as exc:
        raise InputFileError(f"--out {args.out}: cannot write the results ({exc.strerror or exc})") from exc
    r = result.report()
    for o in r["operators"]:
        mc = o["module_controller"]
        print(f"{o['name']}: model {o['model']['kind']} (order {o['model']['order']}), {mc['method']} module controller, "
              f"J_α = {_num(mc['j_alpha'])}; retrofit controller {o['controller']['states']} states")
    ev = r["evaluation"]
    if ev is not None:
        n = len(ev["retrofit"])
        print(f"every subset: retrofit {sum(c['stable'] for c in ev['retrofit'])}/{n} stable, "
              f"simple {sum(c['stable'] for c in ev['simple'])}/{n} stable")
    for w in r["warnings"]:
        print(f"warning: {w}")
    print(f"wrote {out}/ (controller_<name>.npz/.mat, simple_controller_<name>.npz, report.json, report.md) "
          f"in {time.perf_counter() - t0:.1f} s")
    return 0
