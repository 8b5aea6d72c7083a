"""Start-up of ``retrofit design --no-figures`` and of ``import retrofit_control.cli``, against floors measured in
the same run.

    nice .venv/bin/python benchmarks/startup.py [--runs 7] [--case examples/oscillator/case.toml] [--json FILE]
        [--against DIR] [--no-pyc]

Every interpreter runs from compiled modules, as an installed package does: ``PYTHONDONTWRITEBYTECODE`` is
dropped from its environment and ``PYTHONPYCACHEPREFIX`` points to a scratch folder (the source trees are not
written to), filled by an untimed first run of each command.  ``--no-pyc`` measures as an environment with
``PYTHONDONTWRITEBYTECODE=1`` and no ``.pyc`` runs: every module of the package compiled in every process.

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
  design pays neither any more: not the first since the lazy controllers, not the second since the H∞ γ
  iteration's estimate of the next trial γ (``synthesis.hinf``) finds its root by grid refinement instead of
  scipy.optimize's ``brentq``.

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


def printed_seconds(code: str, env: dict | None = None) -> float:
    """Run ``code`` in a fresh interpreter and read the float it prints last.

    Parameters
    ----------
    code : str
        Python source that prints one number (seconds) on its last line.
    env : dict, optional
        Its environment (default: this one's).

    Returns
    -------
    float
    """
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env).stdout
    return float(out.strip().splitlines()[-1])


def in_process_design(case: Path, out: Path, runs: int, env: dict | None = None) -> float:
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
    env : dict, optional
        The interpreter's environment.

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
    return printed_seconds(code, env)


#: Imports the design path holds before its first controller (``import_control``, ``import_optimize``).
DESIGN_PATH = ("retrofit_control.cli, retrofit_control.cli.design, retrofit_control.files.case, "
               "retrofit_control.workflows.design, retrofit_control.reporting.design_report")


def import_cost(module: str, runs: int, env: dict | None = None) -> float:
    """Median over ``runs`` fresh processes of the time to import ``module`` after the design path (after one
    untimed run).

    Parameters
    ----------
    module : str
        A dotted module name.
    runs : int
        Fresh processes.
    env : dict, optional
        Their environment.

    Returns
    -------
    float
        Seconds.
    """
    code = f"import time, {DESIGN_PATH}\nt0 = time.perf_counter()\nimport {module}\nprint(time.perf_counter() - t0)"
    printed_seconds(code, env)
    return statistics.median(printed_seconds(code, env) for _ in range(runs))


def python_env(tmp: Path, pyc: bool, base: dict | None = None) -> dict:
    """The environment of the measured interpreters.

    Parameters
    ----------
    tmp : pathlib.Path
        A scratch folder: with ``pyc``, the compiled modules go to ``tmp/pycache`` (``PYTHONPYCACHEPREFIX``: the
        source trees are not written to), written by the untimed first run of each command.
    pyc : bool
        Run as an installed package runs, from compiled modules (``PYTHONDONTWRITEBYTECODE`` dropped); ``False``:
        as this environment runs them (with ``PYTHONDONTWRITEBYTECODE=1`` every module of the package is
        compiled from source in every process).
    base : dict, optional
        The environment to start from (default: this one's).

    Returns
    -------
    dict
    """
    env = dict(os.environ if base is None else base)
    if pyc:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
    return env


def measure(case: Path, runs: int, against: Path | None = None, pyc: bool = True) -> dict:
    """Every time of the module docstring, medians of ``runs``.

    Parameters
    ----------
    case : pathlib.Path
        The case file designed.
    runs : int
        Fresh processes per measurement.
    against : pathlib.Path, optional
        A folder holding another version's ``src``: its design is measured too (``design_against``).
    pyc : bool
        Compiled modules (:func:`python_env`).

    Returns
    -------
    dict
        Seconds by name, the runs, the case, the load averages and the command.
    """
    py = sys.executable
    names = ("design", "design_control_first", "import_cli", "floor_python", "floor_bare")
    names += ("design_against",) if against is not None else ()
    times: dict[str, list[float]] = {k: [] for k in names}
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        env = python_env(Path(tmp), pyc)
        other = None if against is None else python_env(Path(tmp) / "against", pyc,
                                                         dict(os.environ, PYTHONPATH=str(against.resolve() / "src")))
        out = Path(tmp) / "out"
        args = ["design", str(case), "--out", str(out), "--no-figures"]
        plain = [py, "-c", DESIGN.format(pre=""), *args]
        control_first = [py, "-c", DESIGN.format(pre="import control  # noqa\n"), *args]
        commands = {"design": (plain, env), "design_control_first": (control_first, env),
                    "design_against": (plain, other), "import_cli": ([py, "-c", "import retrofit_control.cli"], env),
                    "floor_python": ([py, "-c", "import numpy, scipy.linalg"], env), "floor_bare": ([py, "-c", "pass"], env)}
        for name in names:  # warm the file system cache (and write the compiled modules) once, untimed
            wall(*commands[name])
        for _ in range(runs):
            for name in names:
                times[name].append(wall(*commands[name]))
        floor_design = in_process_design(case, out, runs, env)
        import_control = import_cost("control", runs, env)
        import_optimize = import_cost("scipy.optimize", runs, env)
    med = {k: statistics.median(v) for k, v in times.items()}
    med["floor_design_in_process"] = floor_design
    med["import_control"] = import_control
    med["import_optimize"] = import_optimize
    return {"seconds": med, "runs": runs, "case": str(case.relative_to(ROOT) if case.is_relative_to(ROOT) else case),
            "against": None if against is None else str(against), "compiled_modules": pyc,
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
        f"(load average {lb[0]:.2f} before, {la[0]:.2f} after; "
        + ("from compiled modules)" if result["compiled_modules"] else "every module compiled from source)"),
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
            "(no longer paid: brentq of the H-infinity gamma iteration)"),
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
    parser.add_argument("--no-pyc", action="store_true",
                        help="run as with PYTHONDONTWRITEBYTECODE=1: every module compiled in every process")
    args = parser.parse_args(argv)
    result = measure(args.case.resolve(), args.runs, args.against, pyc=not args.no_pyc)
    print(report(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
