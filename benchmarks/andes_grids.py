"""Grids read by ANDES: checks, timings per step and a design at one generator of each shipped case.

    .venv/bin/python benchmarks/andes_grids.py [--cases kundur ieee14 ...] [--json FILE] [--no-design] [--checks-only]

Per case (Kundur's two-area system, IEEE 14, IEEE 39, NPCC 140, WECC 179, as shipped with ANDES): the load
(ANDES's power flow and initialization, our Jacobians, folding, index reduction), the split at the chosen
generator, the closure identity (G with Ḡ against the whole DAE's Schur complement, and against ANDES's own
``EIG.calc_As`` where its states are the same), B and W against a nonlinear finite difference, the
three-valued verdict of the pre-existing grid, and ``retrofit grid export`` → ``retrofit design`` (defaults:
balanced truncation of order 8, H∞, α = 0.05).  The baseline measured in the same run is ANDES's own
eigenvalue analysis (``EIG.calc_As`` and the eigenvalues) of the same loaded case.  Needs the ``andes`` extra.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

CASES = {
    "kundur": ("kundur/kundur_full.xlsx", None, 1),
    "ieee14": ("ieee14/ieee14.raw", "ieee14/ieee14.dyr", 1),
    "ieee39": ("ieee39/ieee39_full.xlsx", None, 30),
    "npcc": ("npcc/npcc.raw", "npcc/npcc_full.dyr", None),
    "wecc": ("wecc/wecc.raw", "wecc/wecc_full.dyr", None),
}


def run_case(name: str, design: bool, checks_only: bool = False) -> dict:
    import andes

    from retrofit_control.cli import main
    from retrofit_control.errors import InadmissibleEnvironmentError
    from retrofit_control.model.power import andes_case as ac
    from retrofit_control.workflows.grid.andes import andes_split

    case, dyr, bus = CASES[name]
    path, dyr_path = andes.get_case(case), andes.get_case(dyr) if dyr else None
    t0 = time.perf_counter()
    grid = ac.load_andes_grid(path, dyr_path)
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            As = ac.andes_state_matrix(grid)
            lam_andes = np.linalg.eigvals(As)
            andes_rel = float(np.linalg.norm(grid.A - As) / np.linalg.norm(As))
        except Exception as exc:  # noqa: BLE001 - reported (the index reduction makes the states differ)
            andes_rel, lam_andes = f"not comparable ({type(exc).__name__})", None
    t_andes = time.perf_counter() - t0
    lam = np.linalg.eigvals(grid.A)
    machines = [m for m in grid.machines if m.exciter is not None]
    mach = next((m for m in machines if bus is not None and str(m.bus) == str(bus)), machines[0])
    row = {"case": name, "states": grid.n_states, "machines": len(grid.machines), "with_exciter": len(machines),
           "folded": len(grid.folded), "index_reduced": len(grid.reduced), "dead": len(grid.dead),
           "constrained": len(grid.constrained), "regularized": len(grid.regularized),
           "measurement_only": len(grid.measurement), "max_real": float(lam.real.max()),
           "generator": f"{mach.model} {mach.idx} (bus {mach.bus})", "andes_state_matrix_rel": andes_rel,
           "seconds": {"load": t_load, "baseline_andes_eig": t_andes}}  # fmt: skip
    if lam_andes is not None:
        row["andes_max_real"] = float(lam_andes.real.max())
    if checks_only:  # the split and its checks, without the verdict (which can take very long: WECC)
        t0 = time.perf_counter()
        split, _ = andes_split(grid, mach, check=False)
        row["seconds"]["split"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        row.update(closure=ac.closure_error(split), input_u=ac.input_check(split, "u"), admissible=None,
                   input_d=ac.input_check(split, "d") if split.inputs["d"] is not None else None,
                   G_states=split.subsystem.n, environment_states=split.environment.n_states)  # fmt: skip
        row["seconds"]["checks"] = time.perf_counter() - t0
        return row
    try:
        split, info = andes_split(grid, mach)
        row.update(closure=info["closure"], input_u=info["input_u"], input_d=info["input_d"], admissible=True,
                   G_states=split.subsystem.n, environment_states=split.environment.n_states)  # fmt: skip
        row["seconds"].update({k: v for k, v in info["seconds"].items() if k != "load"})
    except InadmissibleEnvironmentError as exc:
        split, _ = andes_split(grid, mach, check=False)
        row.update(closure=ac.closure_error(split), input_u=ac.input_check(split, "u"), admissible=False,
                   refused=str(exc), G_states=split.subsystem.n, environment_states=split.environment.n_states)  # fmt: skip
        return row
    if design:
        with tempfile.TemporaryDirectory() as tmp:
            gen = f"idx:{mach.idx}"
            args = ["grid", "export", path, "--generator", gen, "--out", f"{tmp}/case"]
            args += ["--dyr", dyr_path] if dyr else []
            t0 = time.perf_counter()
            assert main(args) == 0
            row["seconds"]["export_cli"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            rc = main(["design", f"{tmp}/case/case.toml", "--out", f"{tmp}/design", "--no-figures"])
            row["seconds"]["design"] = time.perf_counter() - t0
            rep = json.loads(Path(f"{tmp}/design/report.json").read_text()) if rc == 0 else {}
        ev = rep.get("evaluation", {})
        row["design"] = {"exit": rc, "controller_states": rep.get("module_controller", {}).get("states"),
                         "retrofit_stable": ev.get("retrofit", {}).get("stable"),
                         "retrofit_hinf": ev.get("retrofit", {}).get("hinf"), "no_control_hinf": ev.get("no_control_hinf"),
                         "bounds_hold": ev.get("retrofit", {}).get("bounds_hold"),
                         "simple_stable": ev.get("simple", {}).get("stable")}  # fmt: skip
    return row


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--json", default=None)
    p.add_argument("--no-design", action="store_true")
    p.add_argument("--checks-only", action="store_true", help="the split, closure and B only: no verdict, no design")
    a = p.parse_args(argv)
    rows = []
    for name in a.cases:
        r = run_case(name, design=not a.no_design, checks_only=a.checks_only)
        rows.append(r)
        print(json.dumps(r, default=str), flush=True)
    print("\n| case | states | G / Ḡ | closure | B | W | verdict | design: K̂ states, ‖T_zd‖∞ (none) | load | split | "
          "checks | verdict | ANDES EIG (baseline) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        s, d = r["seconds"], r.get("design", {})
        des = (f"{d.get('controller_states')}, {d.get('retrofit_hinf'):.3g} ({d.get('no_control_hinf'):.3g})"
               if d.get("retrofit_hinf") is not None else ("refused" if r["admissible"] is False else "—"))
        wd = r.get("input_d")
        verdict = {True: "stable", False: "refused", None: "not judged"}[r["admissible"]]
        print(f"| {r['case']} | {r['states']} | {r['G_states']} / {r['environment_states']} | {r['closure']:.1e} | "
              f"{r['input_u']:.1e} | {'—' if wd is None else f'{wd:.1e}'} | "
              f"{verdict} | {des} | {s['load']:.2f} s | {s.get('split', 0):.2f} s | "
              f"{s.get('checks', 0):.2f} s | {s.get('verdict', float('nan')):.2f} s | {s['baseline_andes_eig']:.2f} s |")
    if a.json:
        Path(a.json).write_text(json.dumps({"rows": rows, "command": " ".join(sys.argv)}, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
