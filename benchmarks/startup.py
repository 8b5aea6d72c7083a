"""Start-up of ``retrofit design --no-figures`` and of ``import retrofit_control.cli``, against floors measured in
the same run.

    .venv/bin/python benchmarks/startup.py [--runs 5] [--case examples/oscillator/case.toml] [--json FILE]

Measured, each the median of ``--runs`` fresh processes (alternated, so that the load of a shared machine
falls on all of them alike):

* ``design``: ``retrofit design CASE --out DIR --no-figures`` (the console script's code path,
  ``retrofit_control.cli.main``), wall time of the whole process;
* ``design_heavy_first``: the same with slycot and networkx imported before the command runs, as the design
  path imported them at start-up before they were made lazy (slycot on the first SLICOT call, networkx with the
  grid studies): the "before" of this change, measured now;
* ``import_cli``: ``python -c "import retrofit_control.cli"``;
* floors: ``python -c pass``, the same with numpy and scipy.linalg imported (what any design needs), and the
  design itself in-process and warm (load the case, design, write the files: no import left to pay);
* ``import_control``: what importing python-control costs in a process that already holds the design path
  (the package's controllers *are* ``control.StateSpace`` objects, so a design pays it at its first
  controller; it brings matplotlib and scipy.signal).

The report prints each time, its excess over the floors, and the load average before and after.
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


def wall(argv: list[str]) -> float:
    """Wall time of one fresh process, in seconds (it must exit 0).

    Parameters
    ----------
    argv : list of str
        The command.

    Returns
    -------
    float
    """
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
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


def measure(case: Path, runs: int) -> dict:
    """Every time of the module docstring, medians of ``runs``.

    Parameters
    ----------
    case : pathlib.Path
        The case file designed.
    runs : int
        Fresh processes per measurement.

    Returns
    -------
    dict
        Seconds by name, the runs, the case, the load averages and the command.
    """
    py = sys.executable
    names = ("design", "design_heavy_first", "import_cli", "floor_python", "floor_bare")
    times: dict[str, list[float]] = {k: [] for k in names}
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        plain = [py, "-c", DESIGN.format(pre=""), "design", str(case), "--out", str(out), "--no-figures"]
        heavy = [py, "-c", DESIGN.format(pre="import slycot, networkx  # noqa\n"), "design", str(case), "--out",
                 str(out), "--no-figures"]
        wall(plain)  # warm the file system cache (and the .pyc files) once, untimed
        for _ in range(runs):
            times["design"].append(wall(plain))
            times["design_heavy_first"].append(wall(heavy))
            times["import_cli"].append(wall([py, "-c", "import retrofit_control.cli"]))
            times["floor_python"].append(wall([py, "-c", "import numpy, scipy.linalg"]))
            times["floor_bare"].append(wall([py, "-c", "pass"]))
        floor_design = in_process_design(case, out, runs)
    control_code = ("import time, retrofit_control.cli, retrofit_control.cli.design, retrofit_control.files.case, "
                    "retrofit_control.workflows.design, retrofit_control.reporting.design_report\n"
                    "t0 = time.perf_counter()\nimport control\nprint(time.perf_counter() - t0)")
    import_control = statistics.median(printed_seconds(control_code) for _ in range(runs))
    med = {k: statistics.median(v) for k, v in times.items()}
    med["floor_design_in_process"] = floor_design
    med["import_control"] = import_control
    return {"seconds": med, "runs": runs, "case": str(case.relative_to(ROOT) if case.is_relative_to(ROOT) else case),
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
    floor = s["floor_python"] + s["floor_design_in_process"]
    lb, la = result["load_average"]["before"], result["load_average"]["after"]
    lines = [
        f"retrofit design {result['case']} --no-figures, median of {result['runs']} fresh processes "
        f"(load average {lb[0]:.2f} before, {la[0]:.2f} after)",
        f"  design (now)                         {s['design']:7.3f} s",
        f"  design, slycot+networkx imported first {s['design_heavy_first']:5.3f} s   (before the lazy imports; "
        f"now {s['design_heavy_first'] - s['design']:+.3f} s saved)",
        f"  floor: python + numpy + scipy.linalg {s['floor_python']:7.3f} s",
        f"  floor: the design in-process, warm   {s['floor_design_in_process']:7.3f} s",
        f"  design over the floors               {s['design'] - floor:7.3f} s   (start-up not needed by the design)",
        f"    of which import control (+matplotlib, scipy.signal) {s['import_control']:.3f} s: the controllers are "
        "control.StateSpace objects",
        f"import retrofit_control.cli            {s['import_cli']:7.3f} s   "
        f"({s['import_cli'] - s['floor_bare']:+.3f} s over python -c pass, {s['floor_bare']:.3f} s; "
        f"{s['import_cli'] - s['floor_python']:+.3f} s over the numpy + scipy.linalg floor: it imports neither)",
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
    parser.add_argument("--runs", type=int, default=5, help="fresh processes per measurement (median)")
    parser.add_argument("--case", type=Path, default=DEFAULT_CASE, help="the case file designed")
    parser.add_argument("--json", type=Path, help="also write the result as JSON")
    args = parser.parse_args(argv)
    result = measure(args.case.resolve(), args.runs)
    print(report(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
