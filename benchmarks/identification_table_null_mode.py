"""The identification table under a chosen DC constraint and stand-in of the prediction-based choice:
``python benchmarks/identification_table_null_mode.py [--jobs 2] [--quick] [--dc-constraint C]
[--stand-in least-squares|kernel] [--no-fallback] --json FILE``.

:func:`retrofit_control.workflows.identification_table.run_identification_table` with the choice run under
``dc_constraint=C`` (default ``"auto-null"``: momentum where the posterior of the DC gain supports it, as
``"auto"``; where it rejects momentum, the null mode I − G_wv(0) Ḡ(0) singular, when its own test does not
reject it; ``workflows.posterior_ensemble``) and ``stand_in`` (default ``"least-squares"``: the model-error term
drawn from the least-squares FIR). The defaults are the choice's own, so that run is the table of ``retrofit
bench --cases identification_table``; ``--dc-constraint auto --stand-in kernel`` is the choice before
(the comparison is in docs/guide/identification.md); ``--no-fallback``: no fall-back basis orders. Prints the
table's Markdown, writes it to ``--json``. About 20-30 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="the table's quick variant (4 rows)")
    ap.add_argument("--dc-constraint", choices=("auto", "auto-null", "momentum", "null", "none"), default="auto-null")
    ap.add_argument("--stand-in", choices=("kernel", "least-squares"), default="least-squares")
    ap.add_argument("--no-fallback", action="store_true",
                    help="no fall-back basis orders (identification_choice(fallback_orders=()), the rule before)")
    ap.add_argument("--json", required=True)
    a = ap.parse_args(argv)
    out = Path(a.json)
    if out.exists() and not out.is_file():
        ap.error(f"--json {out} exists and is not a regular file")
    from retrofit_control.linalg.checks import jsonable
    from retrofit_control.reporting.identification_table_report import identification_table_markdown
    from retrofit_control.workflows.identification_table import run_identification_table

    dcc = None if a.dc_constraint == "none" else a.dc_constraint
    choice = {"dc_constraint": dcc, "stand_in": a.stand_in, **({"fallback_orders": ()} if a.no_fallback else {})}
    table = run_identification_table(a.quick, choice=choice, jobs=a.jobs)
    print(identification_table_markdown(table))
    out.write_text(json.dumps(jsonable(table, dataclasses=False), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
