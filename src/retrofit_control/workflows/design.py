"""Design from a case file and check a controller: the Python API behind ``retrofit design``/``check``.

* :func:`design_case` — Ḡ_apx (Section 3) → K̂ for G⁺ (eq. Jalp) → u = K(y, w, v) (Theorem 3.3,
  eq. ssK), and, when the true environment is known, the numbers of Theorem 3.2 (eq. Tul2);
* :func:`write_design` — ``controller.npz``, ``controller.mat``, ``simple_controller.npz``,
  ``report.json`` and ``report.md`` (with figures), written atomically;
* :func:`check_controller` — the closed loop of any controller u = K(y, w, v) under the given and
  under random admissible environments (Definition 2.1).

This module does not import matplotlib; the figures live in :mod:`.design_figures`.
"""

from __future__ import annotations

import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from retrofit_control.analysis.evaluation import (
    Cascade,
    Performance,
    cascade,
    evaluate_controller,
    evaluate_loop,
    evaluate_retrofit,
    no_control_hinf,
)
from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.errors import RetrofitError, ShapeError, prefixed
from retrofit_control.files.atomic import atomic_write_bytes, staged_directory
from retrofit_control.files.case import Case
from retrofit_control.files.matrices import load_matrices
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import spectral_abscissa
from retrofit_control.model.random_environments import random_environments
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    Regularization,
    design_h2,
    design_hinf,
    module_controller_from_matrices,
)
from retrofit_control.synthesis.retrofit import RetrofitController, retrofit_controller, simple_controller
from retrofit_control.version import __version__

CONTROLLER_ARRAYS = ("A", "B", "C", "D")


# ------------------------------------------------------------------------------------ design
@dataclass(frozen=True, eq=False)
class Evaluation:
    """Numbers of the design under the true environment Ḡ (Theorem 3.2, eq. Tul2).

    Attributes
    ----------
    preexisting_stable : bool
        The network without control is stable (Definition 2.1); always true for a loaded case.
    no_control_hinf : float
        ‖T_zd‖∞ without control.
    retrofit : Performance
        Stability, ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bound check of eq. (Tul2) for the retrofit controller.
    simple_stable : bool
        Stability of the simple controller u = K̂(y, w) (eq. worec) of the same K̂.
    simple_hinf : float
        Its ‖T_zd‖∞ (inf when unstable).
    modeling_error_hinf : float
        ‖Ḡ − Ḡ_apx‖∞ (eq. modeler; inf when the difference is unstable).
    cascade : Cascade
        ẑ and ž of eq. (sstzd), for the figures.
    """

    preexisting_stable: bool
    no_control_hinf: float
    retrofit: Performance
    simple_stable: bool
    simple_hinf: float
    modeling_error_hinf: float
    cascade: Cascade


@dataclass(frozen=True, eq=False)
class DesignResult:
    """Everything :func:`design_case` computed.

    Attributes
    ----------
    case : Case
    module_controller : ModuleController
        K̂ : (ŷ, ŵ) → u.
    controller : RetrofitController
        u = K(y, w, v) = K̂ ∘ XR (Theorem 3.3, eq. ssK), inputs ordered (y, w, v).
    simple : RetrofitController
        The simple controller u = K̂(y, w) of eq. (worec) with zero v columns (not a retrofit controller).
    evaluation : Evaluation or None
        ``None`` when the case has no ``[environment]``.
    zhat : LTI
        d → ẑ (G⁺ closed with K̂), available with or without an environment.
    """

    case: Case
    module_controller: ModuleController
    controller: RetrofitController
    simple: RetrofitController
    evaluation: Evaluation | None
    zhat: LTI
    warnings: list[str] = field(default_factory=list)

    def report(self) -> dict:
        """The content of ``report.json`` (JSON-safe: non-finite numbers become ``null``)."""
        case, mc, ev = self.case, self.module_controller, self.evaluation
        reg = mc.regularization
        d = case.subsystem.dims
        model = {
            "kind": case.model_kind,
            "order": case.model.order,
            "modeling_error_hinf": finite_or_none(ev.modeling_error_hinf) if ev else None,
            "modeling_error_finite": bool(math.isfinite(ev.modeling_error_hinf)) if ev else None,
            "file": case.model.file,
            "stable": spectral_abscissa(case.model.model.A) < 0,  # -inf for a static model
            "warnings": list(case.model.warnings),
            **case.model.info,
        }
        module = {
            "method": mc.method,
            "states": mc.n_states,
            "gamma": finite_or_none(mc.gamma) if mc.method == "hinf" else None,
            "gamma_lower": finite_or_none(mc.gamma_lower) if mc.method == "hinf" else None,
            "j_alpha": finite_or_none(mc.j_alpha),
            "alpha": finite_or_none(mc.alpha),
            "eps_n": reg.eps_n if reg else None,
            "eps_x": reg.eps_x if reg else None,
            "gap": case.module_controller.gap,
            "iterations": mc.iterations if mc.method == "hinf" else None,
            "file": display_path(case.module_controller.file) if case.module_controller.file else None,
        }
        evaluation = None
        if ev is not None:
            r = ev.retrofit
            evaluation = {
                "preexisting_stable": ev.preexisting_stable,
                "no_control_hinf": finite_or_none(ev.no_control_hinf),
                "retrofit": {
                    "stable": r.stable,
                    "hinf": finite_or_none(r.hinf) if r.stable else None,
                    "gamma_hat": finite_or_none(r.gamma_hat),
                    "gamma_check": finite_or_none(r.gamma_check),
                    "bounds_hold": r.bounds_hold,
                    "max_real": finite_or_none(r.max_real),
                },
                "simple": {"stable": ev.simple_stable, "hinf": finite_or_none(ev.simple_hinf) if ev.simple_stable else None},
            }
        return {
            "retrofit_control_version": __version__,
            "case": str(case.path),
            "subsystem": {"file": case.files["subsystem"], **d.as_dict()},
            "environment": (
                {"file": case.files["environment"], "states": case.environment.n_states} if case.environment else None
            ),
            "model": model,
            "module_controller": module,
            "controller": {
                "states": self.controller.n_states,
                "inputs": list(self.controller.lti.inputs),
                "outputs": list(self.controller.lti.outputs),
                "files": ["controller.npz", "controller.mat"],
                "simple_controller_file": "simple_controller.npz",
            },
            "evaluation": evaluation,
            "warnings": list(self.warnings),
        }


def _module_controller(case: Case) -> ModuleController:
    spec = case.module_controller
    G, model = case.subsystem, case.model.model
    where = case.where("module_controller", "method") + f" = {spec.method!r}"
    try:
        if spec.method == "hinf":
            return design_hinf(
                G, model, alpha=spec.alpha, regularization=Regularization(spec.eps_n, spec.eps_x), gap=spec.gap
            )
        if spec.method == "h2":
            return design_h2(G, model, alpha=spec.alpha, regularization=Regularization(spec.eps_n, spec.eps_x))
    except RetrofitError as exc:
        raise prefixed(where, exc) from exc
    shown = display_path(spec.file)
    mats = load_matrices(spec.file, CONTROLLER_ARRAYS)
    try:
        return module_controller_from_matrices(G, mats["A"], mats["B"], mats["C"], mats["D"], model=model, method="file")
    except RetrofitError as exc:
        raise prefixed(f"{case.where('module_controller', 'file')} = {shown}", exc) from exc


def design_case(case: Case) -> DesignResult:
    """Design the retrofit controller of a case (Theorem 3.3) and evaluate it (Theorem 3.2).

    Steps: K̂ for G⁺ = G closed with Ḡ_apx (eq. Jalp; H∞, H2 or read from a file and checked to
    stabilize G⁺, eq. localstab) → K = K̂ ∘ XR, a state-space realization of eq. (ssK) with inputs
    (y, w, v) → with ``[environment]``: ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bounds of eq. (Tul2), the simple
    controller of eq. (worec) for comparison, and ‖Ḡ − Ḡ_apx‖∞ (eq. modeler).

    Parameters
    ----------
    case : Case
        From :func:`retrofit_control.case.load_case`.

    Returns
    -------
    DesignResult

    Raises
    ------
    UnstabilizableError
        G⁺ cannot be stabilized (message names ``[module_controller]``), or a K̂ from a file does not
        stabilize it.
    SynthesisError
        The synthesis failed.
    ShapeError, NonFiniteError, InputFileError
        A module-controller file is unreadable or its sizes do not fit.
    """
    G, model = case.subsystem, case.model.model
    khat = _module_controller(case)
    K = retrofit_controller(G, khat, model)
    S = simple_controller(G, khat)
    warns = list(case.model.warnings)
    evaluation = None
    if case.environment is not None:
        E = case.environment
        cas = cascade(G, E, K)
        perf = evaluate_retrofit(G, E, K, cas)
        s_stable, s_hinf, _ = evaluate_controller(G, E, S)
        evaluation = Evaluation(
            preexisting_stable=True,
            no_control_hinf=no_control_hinf(G, E),
            retrofit=perf,
            simple_stable=s_stable,
            simple_hinf=s_hinf,
            modeling_error_hinf=modeling_error_hinf(E, model),
            cascade=cas,
        )
        if not perf.stable:  # Theorem 3.3 says this cannot happen; report it loudly if rounding says otherwise
            warns.append("the retrofit closed loop was judged unstable under the given environment (Theorem 3.3)")
        zhat = evaluation.cascade.zhat
    else:
        zhat = cascade(G, model, K).zhat  # ẑ does not depend on the environment
    return DesignResult(case, khat, K, S, evaluation, zhat, warns)


# ---------------------------------------------------------------------------------- writing
def controller_arrays(controller: RetrofitController | LTI) -> dict[str, np.ndarray]:
    """Arrays A, B, C, D of u = K(y, w, v) and the signal names ``inputs``, ``outputs`` (strings)."""
    lti = controller.lti if isinstance(controller, RetrofitController) else controller
    kind = controller.kind if isinstance(controller, RetrofitController) else "controller"
    return {
        "A": lti.A,
        "B": lti.B,
        "C": lti.C,
        "D": lti.D,
        "inputs": np.array(lti.inputs, dtype=str),
        "outputs": np.array(lti.outputs, dtype=str),
        "kind": np.array(kind),
    }


def _npz_bytes(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _mat_bytes(arrays: dict) -> bytes:
    import scipy.io

    mat = {}
    for k, v in arrays.items():
        if v.dtype.kind == "U":  # strings as MATLAB cell arrays (cellstr), scalars as char
            mat[k] = np.array(list(v), dtype=object) if v.ndim else str(v)
        else:
            mat[k] = v
    buf = io.BytesIO()
    scipy.io.savemat(buf, mat, oned_as="row")
    return buf.getvalue()


def save_controller(controller: RetrofitController | LTI, path: str | os.PathLike) -> None:
    """Write a controller as ``.npz`` or MATLAB ``.mat`` (by suffix), atomically."""
    path = Path(path)
    arrays = controller_arrays(controller)
    data = _mat_bytes(arrays) if path.suffix.lower() == ".mat" else _npz_bytes(arrays)
    atomic_write_bytes(path, data)


def write_design(result: DesignResult, out_dir: str | os.PathLike, *, figures: bool = True) -> Path:
    """Write the design's files into ``out_dir`` atomically (nothing changes there if a step fails).

    Files: ``controller.npz`` and ``controller.mat`` (arrays A, B, C, D of u = K(y, w, v), eq. ssK,
    inputs ordered (y, w, v); string arrays ``inputs``, ``outputs`` and ``kind``),
    ``simple_controller.npz`` (the simple controller of eq. worec, same format), ``report.json``,
    ``report.md`` and, with ``figures``, ``impulse.png`` and ``bode.png`` (ẑ and ž of eq. sstzd).

    Returns
    -------
    pathlib.Path
        ``out_dir``.
    """
    out = Path(out_dir)
    report = result.report()
    text = json.dumps(report, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    arrays = controller_arrays(result.controller)
    with staged_directory(out) as stage:
        (stage / "controller.npz").write_bytes(_npz_bytes(arrays))
        (stage / "controller.mat").write_bytes(_mat_bytes(arrays))
        (stage / "simple_controller.npz").write_bytes(_npz_bytes(controller_arrays(result.simple)))
        (stage / "report.json").write_text(text, encoding="utf-8")
        names = {}
        if figures:
            from retrofit_control.reporting.design_figures import bode_figure, impulse_figure

            names["impulse"] = impulse_figure(result, stage / "impulse.png")
            names["bode"] = bode_figure(result, stage / "bode.png")
        (stage / "report.md").write_text(report_markdown(result, report, names), encoding="utf-8")
    return out


def _fmt(x, digits: int = 6) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _cell(s) -> str:
    return str(s).replace("|", "\\|")


def report_markdown(result: DesignResult, report: dict | None = None, figures: dict | None = None) -> str:
    """``report.md``: the design for people, numbers from ``report.json``."""
    r = report or result.report()
    m, mc, ev = r["model"], r["module_controller"], r["evaluation"]
    s = r["subsystem"]
    lines = [
        "# Retrofit controller design",
        "",
        f"Case `{r['case']}` (retrofit-control {r['retrofit_control_version']}).",
        "",
        f"Subsystem `{s['file']}`: {s['x']} states, u {s['u']}, v {s['v']}, d {s['d']}, w {s['w']}, z {s['z']}, y {s['y']}.",
        "",
        "## Controller",
        "",
        "u = K(y, w, v) = K̂ ∘ XR (Theorem 3.3, eq. ssK): the module controller K̂ acts on the rectified "
        "signals (ŷ, ŵ). Whatever the environment, the network stays stable as long as it was stable "
        "without the controller (Definition 2.1).",
        "",
        "| item | value |",
        "|---|---|",
        f"| environment model | {m['kind']}, order {m['order']}" + (f" (`{m['file']}`)" if m["file"] else "") + " |",
    ]
    ident = m.get("identification")
    if ident:
        fit = ident.get("fit_mean")
        lines.append(
            f"| identification | {ident['method']}, order {ident['chosen_order']} ({_cell(ident['order_rule'])}), "
            + ("stable" if ident["stable"] else "**unstable** (allowed: Theorem 3.3)")
            + (f", fit {fit:.3f} on the identification data" if fit is not None else "")
            + (f", DC constraint {ident['dc_constraint']}" if ident.get("dc_constraint") else "")
            + " |"
        )
        sv = ", ".join(_fmt(x, 3) for x in ident["singular_values"][:8])
        lines.append(f"| leading singular values | {sv} |")
    lines += [
        f"| module controller | {mc['method']}, {mc['states']} states" + (f" (`{mc['file']}`)" if mc["file"] else "") + " |",
    ]
    if mc["method"] in ("hinf", "h2"):
        lines.append(f"| α, ε_n, ε_x | {_fmt(mc['alpha'])}, {_fmt(mc['eps_n'])}, {_fmt(mc['eps_x'])} |")
    if mc["gamma"] is not None:
        lines.append(f"| γ (verified, regularized plant) | {_fmt(mc['gamma'])} |")
    if mc["j_alpha"] is not None:
        lines.append(f"| J_α of G⁺ with K̂ (eq. Jalp) | {_fmt(mc['j_alpha'])} |")
    lines += [
        f"| retrofit controller | {r['controller']['states']} states, inputs (y, w, v) |",
        "",
        "Files: `controller.npz`, `controller.mat` (arrays `A`, `B`, `C`, `D`, `inputs`, `outputs`), "
        "`simple_controller.npz` (u = K̂(y, w), eq. worec, for comparison only).",
        "",
        "## Evaluation",
        "",
    ]
    if ev is None:
        lines += ["No `[environment]` in the case: no closed-loop numbers. ẑ below is G⁺ closed with K̂.", ""]
    else:
        rr, sm = ev["retrofit"], ev["simple"]
        lines += [
            "| quantity | value |",
            "|---|---|",
            f"| ‖Ḡ − Ḡ_apx‖∞ (eq. modeler) | {_fmt(m['modeling_error_hinf']) if m['modeling_error_finite'] else '∞'} |",
            f"| pre-existing network stable | {_fmt(ev['preexisting_stable'])} |",
            f"| ‖T_zd‖∞ without control | {_fmt(ev['no_control_hinf'])} |",
            f"| retrofit: stable | {_fmt(rr['stable'])} |",
            f"| retrofit: ‖T_zd‖∞ | {_fmt(rr['hinf'])} |",
            f"| γ̂⁺ = ‖T̂⁺_zd‖∞ | {_fmt(rr['gamma_hat'])} |",
            f"| γ̌⁺ (eq. Tul2) | {_fmt(rr['gamma_check'])} |",
            f"| \\|γ̌⁺ − γ̂⁺\\| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺ (Theorem 3.2) | {_fmt(rr['bounds_hold'])} |",
            f"| simple controller: stable | {_fmt(sm['stable'])} |",
            f"| simple controller: ‖T_zd‖∞ | {_fmt(sm['hinf']) if sm['stable'] else 'unstable'} |",
            "",
        ]
    figures = figures or {}
    if "impulse" in figures:
        lines += [
            "## Responses",
            "",
            f"Impulse response to {figures['impulse']}: z = ẑ + ž, where ẑ is G⁺ closed with K̂ and ž is driven "
            "by the modeling error (eq. sstzd).",
            "",
            "![impulse response](impulse.png)",
            "",
        ]
    if "bode" in figures:
        lines += [
            "Largest singular value of T̂⁺_zd (d → ẑ) and of d → ž over frequency.",
            "",
            "![Bode magnitude](bode.png)",
            "",
        ]
    if r["warnings"]:
        lines += ["## Warnings", ""] + [f"- {w}" for w in r["warnings"]] + [""]
    return "\n".join(lines)


# ------------------------------------------------------------------------------------ check
def load_controller(path: str | os.PathLike, case: Case) -> LTI:
    """Read u = K(y, w, v) from a ``.npz``/``.mat`` file with arrays A, B, C, D (inputs ordered (y, w, v)).

    Raises
    ------
    InputFileError
        Missing or unreadable file, or missing arrays.
    ShapeError, NonFiniteError
        Inconsistent matrices, NaN/inf, or sizes that do not fit the case's subsystem.
    """
    path = Path(path)
    shown = display_path(path)
    mats = load_matrices(path, CONTROLLER_ARRAYS)
    try:
        K = LTI(mats["A"], mats["B"], mats["C"], mats["D"])
    except RetrofitError as exc:
        raise prefixed(shown, exc) from exc
    d = case.subsystem.dims
    n_in = d.y + d.w + d.v
    if K.n_inputs != n_in or K.n_outputs != d.u:
        raise ShapeError(
            f"{shown}: matrix D has shape {K.D.shape}, expected ({d.u}, {n_in}): the controller must map "
            f"(y, w, v) of size {d.y} + {d.w} + {d.v} to u of size {d.u}"
        )
    return K


@dataclass(frozen=True)
class CheckRow:
    """One environment of a check.

    Attributes
    ----------
    name, family : str
        How the environment was obtained (``family`` is ``"given"`` for the case's environment).
    order : int
    stable : bool
        The closed loop with the controller is internally stable.
    max_real : float
        Largest real part of the closed-loop eigenvalues that z can see.
    hinf : float
        ‖T_zd‖∞ (inf when unstable).
    eigenvalue : complex
        The closed-loop eigenvalue with real part ``max_real``.
    """

    name: str
    family: str
    order: int
    stable: bool
    max_real: float
    hinf: float
    eigenvalue: complex = complex("nan")

    def as_json(self) -> dict:
        """The row as written by ``retrofit check --json`` (non-finite numbers become ``None``)."""
        lam = self.eigenvalue
        return {
            "name": self.name,
            "family": self.family,
            "order": self.order,
            "stable": self.stable,
            "max_real": finite_or_none(self.max_real),
            "eigenvalue": [lam.real, lam.imag] if math.isfinite(lam.real) else None,
            "hinf": finite_or_none(self.hinf) if self.stable else None,
        }


@dataclass(frozen=True)
class CheckResult:
    """Result of :func:`check_controller`.

    Attributes
    ----------
    rows : list of CheckRow
        The given environment (if any) first, then the random ones.
    n_environments : int
        Number of admissible environments checked.
    n_stable : int
    worst_max_real : float
        Largest real part of a visible closed-loop eigenvalue over all environments.
    worst_hinf : float
        Largest ‖T_zd‖∞ over the stable loops.
    seed : int
    """

    rows: list
    seed: int

    @property
    def n_environments(self) -> int:
        """Number of admissible environments checked."""
        return len(self.rows)

    @property
    def n_stable(self) -> int:
        """How many closed loops are stable."""
        return sum(r.stable for r in self.rows)

    @property
    def passed(self) -> bool:
        """No admissible environment is destabilized."""
        return self.n_stable == self.n_environments

    @property
    def worst_max_real(self) -> float:
        """Largest closed-loop real part over all environments."""
        return max((r.max_real for r in self.rows), default=-math.inf)

    @property
    def worst_hinf(self) -> float:
        """Largest ‖T_zd‖∞ over the stable loops."""
        return max((r.hinf for r in self.rows if r.stable), default=math.nan)

    def summary(self) -> dict:
        """JSON-safe summary: counts, worst eigenvalue real part, worst norm, per-family counts."""
        fam: dict[str, dict] = {}
        for r in self.rows:
            f = fam.setdefault(r.family, {"environments": 0, "stable": 0, "worst_max_real": -math.inf, "worst_hinf": None})
            f["environments"] += 1
            f["stable"] += int(r.stable)
            f["worst_max_real"] = max(f["worst_max_real"], r.max_real)
            if r.stable:
                f["worst_hinf"] = max(f["worst_hinf"] or 0.0, r.hinf)
        for f in fam.values():
            f["worst_max_real"] = finite_or_none(f["worst_max_real"])
            f["worst_hinf"] = finite_or_none(f["worst_hinf"])
        worst = max(self.rows, key=lambda r: r.max_real, default=None)
        lam = worst.eigenvalue if worst is not None else complex("nan")
        return {
            "passed": self.passed,
            "environments": self.n_environments,
            "stable": self.n_stable,
            "destabilized": self.n_environments - self.n_stable,
            "worst_max_real": finite_or_none(self.worst_max_real),
            "worst_eigenvalue": [finite_or_none(lam.real), finite_or_none(lam.imag)] if worst is not None else None,
            "worst_environment": worst.name if worst is not None else None,
            "worst_hinf": finite_or_none(self.worst_hinf),
            "seed": self.seed,
            "families": fam,
        }


def check_controller(
    case: Case,
    controller: str | os.PathLike | LTI | RetrofitController,
    n_environments: int = 20,
    seed: int = 0,
    *,
    max_order: int = 8,
) -> CheckResult:
    """Empirical check of Definition 2.1: is the loop stable under every admissible environment tried?

    The controller (any u = K(y, w, v), inputs ordered (y, w, v)) is closed with G and with the case's
    environment (if any) and with ``n_environments`` random admissible environments
    (:func:`~retrofit_control.random_environments.random_environments`, seeded).  By Theorem 3.3 a
    retrofit controller (eq. ssK) passes whatever the environments; the simple controller of eq.
    (worec) usually does not.

    Parameters
    ----------
    case : Case
    controller : path-like or LTI or RetrofitController
        A ``.npz``/``.mat`` file (arrays A, B, C, D) or a controller object.
    n_environments : int
        Number of random admissible environments.
    seed : int
        Seed of the random environments.
    max_order : int
        Largest order of the random dynamic environments.

    Returns
    -------
    CheckResult
    """
    if isinstance(controller, str | os.PathLike):
        K = load_controller(controller, case)
    else:
        K = controller.lti if isinstance(controller, RetrofitController) else controller
    G = case.subsystem
    envs: list[tuple[str, str, Environment]] = []
    if case.environment is not None:
        envs.append((case.files["environment"] or "environment", "given", case.environment))
    for re_ in random_environments(G, n_environments, seed=seed, reference=case.environment, max_order=max_order):
        envs.append((re_.environment.name, re_.family, re_.environment))
    rows = []
    for name, family, E in envs:
        v = evaluate_loop(G, E, K)
        rows.append(CheckRow(name, family, E.n_states, v.stable, float(v.max_real), float(v.hinf), v.worst_eigenvalue))
    return CheckResult(rows=rows, seed=seed)


__all__ = [
    "CheckResult",
    "CheckRow",
    "DesignResult",
    "Evaluation",
    "check_controller",
    "controller_arrays",
    "design_case",
    "load_controller",
    "report_markdown",
    "save_controller",
    "write_design",
]
