"""``retrofit grid operators`` output: ``results.json`` and ``report.md`` written atomically.

The report answers, for several owners of generators on one grid, what the several-operator study answers on
oscillator networks (:mod:`retrofit_control.workflows.grid.operators`): every subset of retrofit controllers is
stable together; each owner's environment and own T_{z_i d_i} do not depend on the others' retrofit controllers;
what each owner gains; what the set does to the grid's least damped modes; N−1 for the set (every outage with all
the owners' retrofit controllers, held and standard).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from retrofit_control.files.atomic import atomic_write_bytes, atomic_write_text, staged_directory
from retrofit_control.files.matrices import controller_arrays, environment_arrays, npz_bytes, subsystem_arrays
from retrofit_control.reporting.grid_events_report import write_results_files

#: Every file ``retrofit grid operators`` writes at the top of ``--out`` (an existing ``--out`` may hold only these).
GRID_OPERATORS_FILES = ("results.json", "report.md")
#: The folder of the owners' case (:func:`write_owners_case`): a case file with ``[[operator]]`` tables that
#: ``retrofit check`` reads with the owners' controllers.
OWNERS_CASE_DIR = "owners"


def owner_file_name(name: str, taken: set[str]) -> str:
    """An operator name for the case file (letters, digits, ``_``, ``-``, ``.``; unique), from an owner's name
    such as ``"generator 13"`` (→ ``generator_13``).

    Parameters
    ----------
    name : str
        The owner's name in the study.
    taken : set of str
        Names already given (the result is added to it).

    Returns
    -------
    str
    """
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", name)[:60] or "owner"
    if not re.match(r"[A-Za-z0-9_]", base):
        base = "_" + base
    out, k = base, 2
    while out in taken:
        out, k = f"{base}_{k}", k + 1
    taken.add(out)
    return out


def write_owners_case(case: dict, folder: Path) -> list[str]:
    """The owners' network and controllers as a case for ``retrofit check`` (:mod:`retrofit_control.files.multi_case`).

    ``case.toml`` with ``[rest]`` (``rest.npz``: the grid without the owners' machines, w → v) and one
    ``[[operator]]`` table per owner (``subsystem_<name>.npz``: G_i; ``[operator.model]`` ``kind = "file"``,
    ``model_<name>.npz``: the owner's Ḡ_apx,i; the module controller's method and α), and each owner's controllers
    ``controller_<name>.npz`` and ``simple_controller_<name>.npz`` (the format of ``retrofit design``), so that
    ``retrofit check owners/case.toml --controllers owners/controller_*.npz --subsets`` certifies every subset
    again, and ``retrofit design owners/case.toml`` designs from the same data.

    Parameters
    ----------
    case : dict
        ``network`` (the owners' :class:`~retrofit_control.model.multi.MultiNetwork`), ``retrofit`` and ``simple``
        (per owner), ``method``, ``alpha`` (the judge's ``_case``).
    folder : pathlib.Path
        The (staged) folder to write into; created.

    Returns
    -------
    list of str
        The files written, relative to ``folder``'s parent (``owners/...``), sorted.
    """
    folder.mkdir(parents=True, exist_ok=True)
    net = case["network"]
    taken: set[str] = set()
    names = [owner_file_name(n, taken) for n in net.names]
    files = {"rest.npz": npz_bytes(environment_arrays(net.rest))}
    lines = ["# The owners of `retrofit grid operators` as a case with [[operator]] tables:",
             "#   retrofit check case.toml --controllers " + " ".join(f"controller_{n}.npz" for n in names)
             + " --subsets", "", "[rest]", 'file = "rest.npz"', ""]  # fmt: skip
    for name, owner, G, K, S in zip(names, net.names, net.subsystems, case["retrofit"], case["simple"], strict=True):
        files[f"subsystem_{name}.npz"] = npz_bytes(subsystem_arrays(G))
        files[f"model_{name}.npz"] = npz_bytes(environment_arrays(K.model))
        files[f"controller_{name}.npz"] = npz_bytes(controller_arrays(K))
        if S is not None:
            files[f"simple_controller_{name}.npz"] = npz_bytes(controller_arrays(S))
        lines += ["[[operator]]", f'name = "{name}"  # {owner}', f'subsystem = "subsystem_{name}.npz"',
                  "[operator.model]", 'kind = "file"', f'file = "model_{name}.npz"', "[operator.module_controller]",
                  f'method = "{case["method"]}"', f"alpha = {case['alpha']!r}", ""]  # fmt: skip
    for fname, data in files.items():
        atomic_write_bytes(folder / fname, data)
    atomic_write_text(folder / "case.toml", "\n".join(lines))
    return sorted(f"{folder.name}/{f}" for f in [*files, "case.toml"])


def _num(x, fmt: str = ".4g") -> str:
    return "—" if x is None else format(x, fmt)


def report_markdown(results: dict, command: str) -> str:
    """``report.md`` of ``retrofit grid operators``.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.operators.grid_operators`.
    command : str
        The command line, quoted.
    """
    retro = results["retrofit"]
    n_stable = sum(1 for c in retro if c["stable"])
    L = [f"# Several owners on the {results['grid']} grid: generators {', '.join(map(str, results['buses']))}", "",
         f"Command: `{command}` (retrofit-control {results['retrofit_control_version']}; "
         f"{results['timing']['total_seconds']:.1f} s).", "",
         f"Each owner designs alone from their own G_i and their own model ({results['task']['model']}) of their own "
         f"environment Ḡ_i (the other owners' machines are part of it), H∞ with α = {results['task']['alpha']:g}. "
         f"Closure: the owners' network reproduces the grid's state matrix to {results['closure']:.1e} (relative).", "",
         "## Every subset of retrofit controllers", "",
         f"{n_stable} of {len(retro)} subsets proven stable (the empty set is the grid without control).", "",
         "| controllers | stable | ‖T_zd‖∞ (all d → all z) |", "|---|---|---|"]  # fmt: skip
    for c in retro:
        L.append(f"| {', '.join(c['members']) or 'none'} | {c['stable']} | {_num(c['hinf'])} |")
    sc = results["simple_counts"]
    L += ["", f"Simple controllers (same K̂_i, no rectifier): {sc['unstable']} of {sc['eligible']} subsets of two or "
          "more unstable.", "",
          "## Independence", "",
          f"* Ḡ_i with any set of the others' retrofit controllers against Ḡ_i without: largest relative change "
          f"{results['claim_b']['retrofit_env_change']:.1e} (with the others' simple controllers: "
          f"{', '.join(f'{x:.2g}' for x in results['claim_b']['simple_env_change'])}).",
          f"* Each owner's T_{{z_i d_i}} with every retrofit controller against with their own alone: largest relative "
          f"change {results['claim_c']['own_change']:.1e}.", "",
          "## What each owner gains", "", "| owner | ‖T_{z_i d_i}‖∞ no control | own controller | all controllers | gain |",
          "|---|---|---|---|---|"]  # fmt: skip
    for g in results["gain"]:
        L.append(f"| {g['owner']} | {_num(g['no_control'])} | {_num(g['alone'])} | {_num(g['together'])} | "
                 f"{_num(g['gain'], '.3g')} |")  # fmt: skip
    L += ["", "## Least damped modes", "", "| loop | frequency (Hz) | damping (%) |", "|---|---|---|"]
    for name, rows in results["modes"].items():
        for r in rows:
            L.append(f"| {name} | {r['frequency_hz']:.3f} | {100 * r['damping']:.2f} |")
    kept = results["preexisting_kept"]
    L += ["", f"Every eigenvalue of the grid without control is an eigenvalue of the loop with every retrofit controller "
          f"to a relative distance of {kept['retrofit']:.1e} (Theorem 3.2's cascade, one owner after another); the "
          f"simple controllers move them by up to {kept['simple']:.2g}.", ""]  # fmt: skip
    L += n1_markdown(results)
    return "\n".join(L)


def _verdict(v: dict | None) -> str:
    if v is None or not v.get("verdict"):
        return "—"
    return v["verdict"] if v["verdict"] == "stable" else v["verdict"].upper()


def _worst_own(v: dict | None, key: str) -> str:
    vals = [x for x in (v or {}).get(key) or () if x is not None]
    return _num(max(vals)) if vals else "—"


def _held_how(rows: list, s: dict) -> str:
    """How the held variant keeps every G_i: compensators in the power flow (GUILDA), or the nominal G_i paired with
    the contingency's rest of the grid (a case read by ANDES, whose rows carry each owner's ``point_change``)."""
    if any("point_change" in r for r in rows):
        return ("the nominal G_i paired with the contingency's rest of the grid, so that only the rest changes; each "
                "owner's operating point moves in the re-solved power flow, and abs(ΔP + jΔQ) at its bus is the "
                "compensation this pairing assumes (it is not the grid's own linearization)")
    return ("every owner's operating point held by a fictitious compensator at its strongest neighbour, so that every "
            f"G_i is the nominal one — largest change {_num(s['held_g_change'], '.1e')} — and only the rest of the grid "
            "changes")


def n1_markdown(results: dict) -> list[str]:
    """The "N−1 for the set" section of ``report.md`` (lines), or the line saying it was not run.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.operators.grid_operators` (its ``n1`` and ``n1_summary``).
    """
    if "n1" not in results:
        return ["## N−1 for the set", "", "Not run (`--no-n1`).", ""]
    s, rows = results["n1_summary"], results["n1"]
    held, std, comp = s["held"], s["standard"], s["compensation"]
    aside = ", ".join(f"{n} {k}" for k, n in s["set_aside"].items()) or "none"
    L = ["## N−1 for the set", "",
         f"{s['cases']} cases (the nominal grid, every single-branch outage, the load step) with every owner's retrofit "
         f"controller in place. {s['admissible']} admissible, {s['cases'] - s['admissible']} set aside ({aside}).", "",
         f"* **held** ({_held_how(rows, s)}; Theorem 3.3 guarantees the loop on every admissible case): "
         f"{held['stable']} proven stable, {held['unstable']} proven unstable, {held['undecided']} undecided. The "
         f"compensation takes up to {_num(comp['max_abs'], '.3g')} p.u. (active {_num(comp['max_p'], '.3g')}, reactive "
         f"{_num(comp['max_q'], '.3g')}): how far the held grid is from the real one.",
         f"* **standard** (power flow re-solved, every G_i re-linearized — largest relative change "
         f"{_num(s['standard_g_change'], '.2g')} — each owner measuring v_i in its own bus's frame, the controllers "
         f"as designed on the base case; a check, not a guarantee): power flow solved in {std['solved']}, pre-existing "
         f"grid stable in {std['preexisting_stable']}; loop {std['stable']} stable, {std['unstable']} unstable, "
         f"{std['undecided']} undecided.", "",
         "| owner | ‖T_{z_i d_i}‖∞ nominal, all controllers (no control) | worst held, all controllers (no control) | "
         "worst standard, all controllers (no control) |", "|---|---|---|---|"]  # fmt: skip
    for o in s["owners"]:
        L.append(f"| {o['owner']} | {_num(o['nominal'])} ({_num(o['nominal_no_control'])}) | {_num(o['held_worst'])} "
                 f"({_num(o['held_worst_no_control'])}) | {_num(o['standard_worst'])} "
                 f"({_num(o['standard_worst_no_control'])}) |")  # fmt: skip
    L += ["", "Per case: the verdict of the loop with every controller and the largest owner's ‖T_{z_i d_i}‖∞ with "
          "every controller (without control), held and standard; the largest compensator abs(S_c).", "",
          "| contingency | held | held max_i ‖T_{z_i d_i}‖∞ | standard | standard max_i ‖T_{z_i d_i}‖∞ | "
          "compensation (p.u.) | note |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        if not r["admissible"]:
            continue
        h, sd = r["held"], r["standard"]
        cmax = max((abs(complex(*c)) for c in r["compensation"]), default=0.0)
        note = f"std: {sd['reason']}" if sd is not None and sd.get("reason") else ""
        L.append(f"| {r['name']} | {_verdict(h)} | {_worst_own(h, 'own')} ({_worst_own(h, 'own_no_control')}) | "
                 f"{_verdict(sd)} | {_worst_own(sd, 'own')} ({_worst_own(sd, 'own_no_control')}) | {cmax:.3g} | "
                 f"{note} |")  # fmt: skip
    out = [f"{r['name']} ({r['reason']})" for r in rows if not r["admissible"]]
    if out:
        L += ["", "Set aside: " + "; ".join(out) + "."]
    L.append("")
    return L


def write_operators(results: dict, out: str | os.PathLike, *, command: str, label: str | None = None) -> list[str]:
    """Write ``results.json`` and ``report.md`` into ``out`` atomically.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.operators.grid_operators`.
    out : path-like
        The folder (replaced whole; nothing in it changes if a step fails).
    command : str
        The command line, quoted in ``report.md``.
    label : str, optional
        How to name ``out`` in messages.

    Returns
    -------
    list of str
        The files written, sorted.
    """
    with staged_directory(out, owned=GRID_OPERATORS_FILES, owned_dirs=(OWNERS_CASE_DIR,), label=label) as stage:
        return write_operators_files(results, stage, command=command)


def write_operators_files(results: dict, stage, *, command: str) -> list[str]:
    """Write the files of :func:`write_operators` into the (staged) folder ``stage``.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.operators.grid_operators`.
    stage : pathlib.Path
        The folder (e.g. :func:`~retrofit_control.files.atomic.staged_directory`'s).
    command : str
        The command line, quoted in ``report.md``.

    Returns
    -------
    list of str
        The files written, sorted.
    """
    write_results_files(stage, results, "operators.npz")  # results.json (no arrays: the npz is not written)
    atomic_write_text(stage / "report.md", report_markdown(results, command))
    owners = write_owners_case(results["_case"], Path(stage) / OWNERS_CASE_DIR) if results.get("_case") else []
    return sorted(GRID_OPERATORS_FILES) + owners


__all__ = [
    "GRID_OPERATORS_FILES",
    "OWNERS_CASE_DIR",
    "n1_markdown",
    "owner_file_name",
    "report_markdown",
    "write_operators",
    "write_operators_files",
    "write_owners_case",
]
