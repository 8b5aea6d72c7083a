"""The results of ``retrofit grid contingencies``: the sweep (:class:`ContingencySweep`: its summary and rows, as
``--json`` writes them) and the printed table (:func:`format_table`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from retrofit_control.files.paths import display_path
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.model.power.andes_case import AndesSplit
from retrofit_control.workflows.grid.contingencies.config import ContingenciesConfig
from retrofit_control.workflows.grid.contingencies.judge import Verdict


@dataclass(frozen=True)
class ContingencySweep:
    """The rows of :func:`~retrofit_control.workflows.grid.contingencies.contingency_sweep`, with the generator and the
    controllers' files.

    Attributes
    ----------
    generator_bus : int
        Bus number of the retrofitted generator.
    rows : list of ContingencyRow
        The nominal environment, the outages in branch order, then the load step.
    controller : str
        File of the retrofit controller (as displayed).
    simple_controller : str or None
        File of the simple controller (``None`` when none was judged).
    info : dict
        Settings of the sweep (load step, how the operating point is held).
    """

    generator_bus: int
    rows: list
    controller: str
    simple_controller: str | None
    info: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Counts: cases, admissible, inadmissible, stable loops per controller, worst norms."""
        adm = [r for r in self.rows if r.admissible]

        def count(key):
            return sum(1 for r in adm if getattr(r, key) is not None and getattr(r, key).stable)

        def worst(key):
            vals = [getattr(r, key).hinf for r in adm if getattr(r, key) is not None and getattr(r, key).stable]
            return finite_or_none(max(vals)) if vals else None

        return {
            "generator_bus": self.generator_bus,
            "cases": len(self.rows),
            "admissible": len(adm),
            "inadmissible": len(self.rows) - len(adm),
            "retrofit_stable": count("retrofit"),
            "simple_stable": count("simple") if self.simple_controller else None,
            "simple_failures": (len(adm) - count("simple")) if self.simple_controller else None,
            "none_stable": count("none"),
            "worst_retrofit_hinf": worst("retrofit"),
            "worst_simple_hinf": worst("simple"),
            "worst_none_hinf": worst("none"),
            "max_g_deviation": finite_or_none(max((r.g_deviation for r in adm), default=0.0)),
            "standard": self.standard_summary(),
            **self._andes_summary(adm),
        }

    def _andes_summary(self, adm: list) -> dict:
        """A case read by ANDES: the range of generator k's operating-point change (the compensation the held
        variant assumes) over the admissible contingencies, and the worst closure identity; nothing otherwise."""
        rows = [r for r in self.rows if r.point_change is not None]
        if not rows:
            return {}
        keys = ("dP", "dQ", "dV", "dtheta", "ddelta", "dload_angle")
        held = [r for r in adm if r.point_change is not None]
        return {"point_change_range": {k: [finite_or_none(min(r.point_change[k] for r in held)),
                                           finite_or_none(max(r.point_change[k] for r in held))] if held else None
                                       for k in keys},
                "max_closure": finite_or_none(max(r.closure for r in rows))}  # fmt: skip

    def standard_summary(self) -> dict:
        """Counts of the standard N−1 (re-solved power flow, G re-linearized): a check, not a guarantee."""
        solved = [r.standard for r in self.rows if r.standard is not None and r.standard.solved]
        pre = [s for s in solved if s.preexisting == "stable"]

        def by_status(key):
            out = {"stable": 0, "unstable": 0, "undecided": 0}
            for s in pre:
                v = getattr(s, key)
                if v is not None:
                    out[v.status or ("stable" if v.stable else "unstable")] += 1
            return out

        vals = [s.retrofit.hinf for s in pre if s.retrofit is not None and s.retrofit.stable]
        return {"solved": len(solved), "preexisting_stable": len(pre), "retrofit": by_status("retrofit"),
                "simple": by_status("simple") if self.simple_controller else None, "none": by_status("none"),
                "worst_retrofit_hinf": finite_or_none(max(vals)) if vals else None,
                "max_g_change": finite_or_none(max((s.g_change for s in solved), default=0.0)),
                "max_compensation": finite_or_none(max((abs(r.compensation) for r in self.rows), default=0.0))}

    def as_json(self) -> dict:
        """Summary and rows (JSON-safe)."""
        return {"summary": self.summary(), "controller": self.controller, "simple_controller": self.simple_controller,
                "info": self.info, "rows": [r.as_json() for r in self.rows]}  # fmt: skip


def _fmt(v: Verdict | None) -> str:
    if v is None:
        return "—"
    if v.stable:
        return f"{v.hinf:.4g}"
    return "UNDECIDED" if v.status == "undecided" else "UNSTABLE"


def format_table(sweep: ContingencySweep) -> str:
    """The printed table: one line per contingency.

    Parameters
    ----------
    sweep : ContingencySweep
        The sweep to print.
    """
    width = max([18, *(len(r.name) for r in sweep.rows)])  # the 68-bus names fit 18; ANDES's branch idx may not
    head = (f"{'contingency':<{width}} {'admissible':<10} {'retrofit':>10} {'simple':>10} {'no control':>10} "
            f"{'std retro':>10} {'std none':>10}  note")
    lines = [f"generator at bus {sweep.generator_bus}: ‖T_zd‖∞ per contingency (held operating point; std: standard "
             "N−1, re-solved power flow and G re-linearized, a check)", head, "-" * len(head)]  # fmt: skip
    for r in sweep.rows:
        note = r.reason if not r.admissible else (f"compensator {r.compensation:+.3f} p.u." if r.kind != "nominal" else "")
        if r.admissible and r.point_change is not None and r.kind != "nominal":
            c = r.point_change
            note = f"held needs ΔP {c['dP']:+.3f} ΔQ {c['dQ']:+.3f} ΔV {c['dV']:+.4f} Δ(δ−θ) {c['dload_angle']:+.4f}"
        std = r.standard
        if std is not None and std.retrofit is not None:
            scols = f"{_fmt(std.retrofit):>10} {_fmt(std.none):>10}"
        else:
            scols = f"{'—':>10} {'—':>10}"
            if std is not None and std.reason:
                note = (note + "; " if note else "") + f"std: {std.reason}"
        cols = f"{_fmt(r.retrofit):>10} {_fmt(r.simple):>10} {_fmt(r.none):>10} {scols}"
        lines.append(f"{r.name:<{width}} {str(r.admissible):<10} {cols}  {note}")
    lines.append("held: the generator's G with each contingency's Ḡ (Theorem 3.3: a retrofit loop unstable on an "
                 "admissible case fails); std: reported, not a failure")
    return "\n".join(lines)


def results(config: ContingenciesConfig, value: tuple) -> dict:
    """The study's results: :meth:`ContingencySweep.as_json` and the sweep itself under ``"_sweep"``.

    Parameters
    ----------
    config : ContingenciesConfig
        The study's configuration.
    value : tuple
        What :func:`~retrofit_control.workflows.grid.contingencies.tasks.tasks` returned.

    Returns
    -------
    dict
        JSON-ready but for ``"_sweep"`` (the :class:`ContingencySweep`).
    """
    split, rows, path, simple = value
    info = {"load_step": config.load_step,
            "hold": "generator operating point held, compensator at its strongest neighbour"}  # fmt: skip
    if isinstance(split, AndesSplit):
        info = {"load_step": config.load_step, "grid": split.grid.name, "engine": "andes",
                "generator": f"{split.machine.model} {split.machine.idx}",
                "hold": "held: the nominal G with each contingency's Ḡ (power flow re-solved by ANDES); point_change "
                        "is the change of the generator's operating point that holding it would take"}  # fmt: skip
    sweep = ContingencySweep(
        generator_bus=split.bus_number,
        rows=rows,
        controller=display_path(path) if path is not None else "",
        simple_controller=display_path(simple) if simple is not None else None,
        info=info,
    )
    return {**sweep.as_json(), "_sweep": sweep}


__all__ = ["ContingencySweep", "format_table", "results"]
