"""Start-up of ``retrofit design --no-figures`` and of ``import retrofit_control.cli``, against floors measured in
the same run.

    nice .venv/bin/python benchmarks/startup.py [--runs 7] [--case examples/oscillator/case.toml] [--json FILE]
        [--against DIR]

Measured, each the median of ``--runs`` fresh processes (alternated, so that the load of a shared machine
falls on all of them alike):

* ``design``: ``retrofit design CASE --out DIR --no-figures`` (the console script's code path,
  ``retrofit_control.cli.main``), wall time of the whole process;
* ``design_control_first``: the same with python-control imported before the command runs: the controllers are
  then made as StateSpace objects at once (``model.convert.ControllerSystem``'s eager state), as every design
  made them before they were made lazily;
* ``design_against`` (with ``--against DIR``): the same command run by another version of the package, its
  ``DIR/src`` first on ``PYTHONPATH`` (e.g. ``git archive REV src | tar -x -C DIR``): the "before" of a change,
  measured in the same run;
* ``import_cli``: ``python -c "import retrofit_control.cli"``;
* floors: ``python -c pass``, the same with numpy and scipy.linalg imported (what any design needs), and the
  design itself in-process and warm (load the case, design, write the files: no import left to pay);
* ``import_control`` and ``import_optimize``: what importing python-control (with matplotlib and scipy.signal),
  and scipy.optimize, cost in a process that already holds the design path (medians of fresh processes).  A
  design no longer pays the first; it still pays the second (``brentq`` in the H∞ γ iteration,
  ``synthesis.hinf``).

The report prints each time, its ratio to the numpy + scipy.linalg floor of the same run (the load of the
machine inflates every time alike; the ratio is what compares runs), its excess over the floors, and the load
average before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CASE = ROOT / "examples" / "oscillator" / "case.toml"

#: The design command as the console script runs it (``retrofit = retrofit_control.cli:main``).
DESIGN = "import sys\n{pre}from retrofit_control.cli import main\nsys.exit(main(sys.argv[1:]))"


def wall(argv: list[str], env: dict | None = None) -> float:
    """Wall time of one fresh process, in seconds (it must exit 0).

    Parameters
    ----------
    argv : list of str
        The command.
    env : dict, optional
        Its environment (default: this one's).

    Returns
    -------
    float
    """
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    return time.perf_counter() - t0


def printed_seconds(code: str) -> float:
    """Run ``code`` in a fresh interpreter and read the float it prints last.

    Parameters
    ----------
    code : str
        Python source that prints one number (seconds) on its last line.

    Returns
    -------
    float
    """
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    return float(out.strip().splitlines()[-1])


def in_process_design(case: Path, out: Path, runs: int) -> float:
    """The design without its imports: median over ``runs`` repetitions in one warm process (after one
    untimed run), of load_case + design_case + write_design(figures=False).

    Parameters
    ----------
    case : pathlib.Path
        The case file.
    out : pathlib.Path
        A scratch output folder (replaced).
    runs : int
        Timed repetitions.

    Returns
    -------
    float
        Seconds.
    """
    code = f"""
import statistics, time
from pathlib import Path
from retrofit_control.files.case import load_case
from retrofit_control.reporting.design_report import write_design
from retrofit_control.workflows.design import design_case

def once():
    t0 = time.perf_counter()
    write_design(design_case(load_case({str(case)!r})), Path({str(out)!r}), figures=False, label="--out")
    return time.perf_counter() - t0

once()
print(statistics.median(once() for _ in range({runs})))
"""
    return printed_seconds(code)


#: Imports the design path holds before its first controller (``import_control``, ``import_optimize``).
DESIGN_PATH = ("retrofit_control.cli, retrofit_control.cli.design, retrofit_control.files.case, "
               "retrofit_control.workflows.design, retrofit_control.reporting.design_report")


def import_cost(module: str, runs: int) -> float:
    """Median over ``runs`` fresh processes of the time to import ``module`` after the design path.

    Parameters
    ----------
    module : str
        A dotted module name.
    runs : int
        Fresh processes.

    Returns
    -------
    float
        Seconds.
    """
    code = f"import time, {DESIGN_PATH}\nt0 = time.perf_counter()\nimport {module}\nprint(time.perf_counter() - t0)"
    return statistics.median(printed_seconds(code) for _ in range(runs))


def measure(case: Path, runs: int, against: Path | None = None) -> dict:
    """Every time of the module docstring, medians of ``runs``.

    Parameters
    ----------
    case : pathlib.Path
        The case file designed.
    runs : int
        Fresh processes per measurement.
    against : pathlib.Path, optional
        A folder holding another version's ``src``: its design is measured too (``design_against``).

    Returns
    -------
    dict
        Seconds by name, the runs, the case, the load averages and the command.
    """
    py = sys.executable
    names = ("design", "design_control_first", "import_cli", "floor_python", "floor_bare")
    names += ("design_against",) if against is not None else ()
    times: dict[str, list[float]] = {k: [] for k in names}
    other = None if against is None else dict(os.environ, PYTHONPATH=str(against.resolve() / "src"))
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        args = ["design", str(case), "--out", str(out), "--no-figures"]
        plain = [py, "-c", DESIGN.format(pre=""), *args]
        control_first = [py, "-c", DESIGN.format(pre="import control  # noqa\n"), *args]
        wall(plain)  # warm the file system cache (and the .pyc files) once, untimed
        if other is not None:
            wall(plain, other)
        for _ in range(runs):
            times["design"].append(wall(plain))
            times["design_control_first"].append(wall(control_first))
            if other is not None:
                times["design_against"].append(wall(plain, other))
            times["import_cli"].append(wall([py, "-c", "import retrofit_control.cli"]))
            times["floor_python"].append(wall([py, "-c", "import numpy, scipy.linalg"]))
            times["floor_bare"].append(wall([py, "-c", "pass"]))
        floor_design = in_process_design(case, out, runs)
    med = {k: statistics.median(v) for k, v in times.items()}
    med["floor_design_in_process"] = floor_design
    med["import_control"] = import_cost("control", runs)
    med["import_optimize"] = import_cost("scipy.optimize", runs)
    return {"seconds": med, "runs": runs, "case": str(case.relative_to(ROOT) if case.is_relative_to(ROOT) else case),
            "against": None if against is None else str(against),
            "load_average": {"before": load_before, "after": os.getloadavg()},
            "command": " ".join(["benchmarks/startup.py", *sys.argv[1:]])}


def report(result: dict) -> str:
    """The printed table.

    Parameters
    ----------
    result : dict
        :func:`measure`'s result.

    Returns
    -------
    str
    """
    s = result["seconds"]
    f = s["floor_python"]
    floor = f + s["floor_design_in_process"]
    lb, la = result["load_average"]["before"], result["load_average"]["after"]

    def row(label: str, t: float, note: str = "") -> str:
        return f"  {label:<42} {t:7.3f} s  {t / f:5.2f} x floor" + (f"   {note}" if note else "")

    lines = [
        f"retrofit design {result['case']} --no-figures, median of {result['runs']} fresh processes "
        f"(load average {lb[0]:.2f} before, {la[0]:.2f} after)",
        row("design (now)", s["design"]),
        row("design, python-control imported first", s["design_control_first"],
            f"(eager controllers: {s['design_control_first'] - s['design']:+.3f} s)"),
    ]
    if "design_against" in s:
        lines.append(row(f"design of {result['against']}", s["design_against"],
                         f"(now {s['design'] / s['design_against']:.2f} of it)"))
    lines += [
        row("floor: python + numpy + scipy.linalg", f),
        row("floor: the design in-process, warm", s["floor_design_in_process"]),
        row("design over the floors", s["design"] - floor, "(start-up beyond what any design needs)"),
        row("  import scipy.optimize after the design path", s["import_optimize"],
            "(paid: brentq of the H-infinity gamma iteration)"),
        row("  import control after the design path", s["import_control"], "(no longer paid)"),
        f"import retrofit_control.cli                 {s['import_cli']:7.3f} s   "
        f"({s['import_cli'] - s['floor_bare']:+.3f} s over python -c pass, {s['floor_bare']:.3f} s; "
        "numpy is not imported)",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line of the benchmark.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="fresh processes per measurement (median)")
    parser.add_argument("--case", type=Path, default=DEFAULT_CASE, help="the case file designed")
    parser.add_argument("--json", type=Path, help="also write the result as JSON")
    parser.add_argument("--against", type=Path, help="also time the design of the source tree DIR/src, alternated")
    args = parser.parse_args(argv)
    result = measure(args.case.resolve(), args.runs, args.against)
    print(report(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
