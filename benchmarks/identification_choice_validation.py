"""Validate the prediction-based model choice against the true loops (not a speed benchmark).

``python benchmarks/identification_choice_validation.py [--part paper|grid|all] [--draws N] [--orders 8]
[--kcs 1,4,10] [--lengths 100,300,1000] [--seeds 1,2] [--generators 9,13,15] [--no-stand-in | --stand-in S]
[--collapsed prior|refuse|zero] [--dc-constraint-grid C] [--dc-constraint-paper C]
[--snr-reference windowed|detrended] --json FILE``

Runs :func:`retrofit_control.workflows.identification_choice.validate_choice`: simulated records of the paper
network (k_c = 1, 4, 10; dt 0.1 s, 40 dB) and of the IEEE 68-bus splits (dt 0.05 s; 200 s at 40 dB and
1800 s at 20 dB; the SNR of a fixed sensor, ``--snr-reference windowed``, as in the identification table), the
kernel posterior ensemble, the candidates at ``--orders``, the choice; per case the
chosen candidate's predicted interval against its true ‖T_zd‖∞, its true ratio to no control and to the
balanced truncation of the same order.  The predicted interval is the envelope of the ensemble on bases and
the nonparametric stand-in (the model-error term), by default drawn from the least-squares FIR
(``--stand-in kernel``: from the kernel posterior); ``--no-stand-in`` runs the rule
without it (the ensemble alone, as before that term); ``--collapsed`` is what a collapsed kernel means for the
draws (:data:`~retrofit_control.workflows.identification_choice.COLLAPSED_RULES`: ``prior``, the default, draws
its path from a kept prior; ``zero``, the rule before, drops it from every draw; ``refuse`` chooses "none").
``--dc-constraint-grid`` and ``--dc-constraint-paper`` force the DC constraint of the estimates (default
``auto-null``, the choice's default; ``momentum`` is the experiment of docs/guide/identification.md). Writes every
case to ``--json`` as it finishes and prints the table (with the ensemble's own interval of the chosen candidate)
and the summary (coverage of the envelope, of the ensemble alone and of the stand-in alone, interval widths
high/low, fall-backs, worst chosen ratio, worst chosen/BT).
"""

from __future__ import annotations

import argparse
import json
import warnings


def _floats(text: str) -> tuple:
    return tuple(float(x) for x in text.split(",") if x)


def _ints(text: str) -> tuple:
    return tuple(int(x) for x in text.split(",") if x)


def _row(c: dict) -> str:
    t = c["chosen_truth"]
    where = f"paper k_c={c['kc']:g}" if c["network"] == "paper" else f"68-bus gen {c['generator']}"
    bt = c.get("bt_ratio") or {}
    order = c["chosen"].split(" ")[1] if " " in c["chosen"] else None
    ref = bt.get(order, next(iter(bt.values()), float("nan")))
    post = c.get("posterior") or {}
    adm = f"{post.get('n_admissible', 0)}/{post.get('n_draws', 0)}"
    lo, hi = t["low"], t["high"]
    elo, ehi = t.get("ensemble_low", float("nan")), t.get("ensemble_high", float("nan"))
    return (f"| {where} | {c['duration']:g} s | {c['snr_db']:g} dB | {c['seed']} | {c['chosen']} | {adm} | "
            f"[{lo:.3g}, {hi:.3g}] | [{elo:.3g}, {ehi:.3g}] | {t['true_hinf']:.3g} | "
            f"{'yes' if t['covered'] else 'no'} | "
            f"{t['true_ratio']:.3f} | {ref:.3f} | {t['true_ratio'] / ref:.2f} |")


def main(argv=None) -> dict:
    from retrofit_control.workflows.identification_choice import summarize_validation, validate_choice

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("paper", "grid", "all"), default="all")
    ap.add_argument("--draws", type=int, default=30)
    ap.add_argument("--orders", type=_ints, default=(8,))
    ap.add_argument("--kcs", type=_floats, default=(1.0, 4.0, 10.0))
    ap.add_argument("--lengths", type=_floats, default=(100.0, 300.0, 1000.0))
    ap.add_argument("--seeds", type=_ints, default=(1, 2))
    ap.add_argument("--generators", type=_ints, default=(9, 13, 15))
    ap.add_argument("--no-stand-in", action="store_true", help="the ensemble on bases alone (no model-error term)")
    ap.add_argument("--stand-in", choices=("kernel", "least-squares"), default="least-squares",
                    help="the stand-in's draws: the least-squares FIR (default) or the kernel posterior")
    ap.add_argument("--collapsed", choices=("prior", "refuse", "zero"), default="prior",
                    help="a collapsed kernel: drawn from a kept prior (default), refused, or zero (the rule before)")
    ap.add_argument("--dc-constraint-grid", choices=("auto", "auto-null", "momentum", "null", "none"), default="auto-null",
                    help="the grid estimates' DC constraint (default auto-null)")
    ap.add_argument("--dc-constraint-paper", choices=("auto", "auto-null", "momentum", "null", "none"),
                    default="auto-null", help="the paper network estimates' DC constraint (default auto-null)")
    ap.add_argument("--snr-reference", choices=("windowed", "detrended"), default="windowed",
                    help="what the records' SNR is relative to (default windowed: a fixed sensor's noise)")
    ap.add_argument("--json", required=True)
    a = ap.parse_args(argv)
    done: list = []

    def progress(c):
        done.append(c)
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump({"cases": done, "summary": summarize_validation(done)}, f, indent=1, default=float)
        print(_row(c), flush=True)

    print("| network | record | SNR | seed | chosen | admissible | predicted ‖T_zd‖∞ | ensemble alone | true | covered | "
          "true ratio | BT ratio | chosen/BT |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    dcg = None if a.dc_constraint_grid == "none" else a.dc_constraint_grid
    dcp = None if a.dc_constraint_paper == "none" else a.dc_constraint_paper
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = validate_choice(paper_kcs=a.kcs if a.part != "grid" else (), paper_lengths=a.lengths, seeds=a.seeds,
                              grid_generators=a.generators if a.part != "paper" else (), n_draws=a.draws,
                              orders=a.orders, progress=progress,
                              stand_in=False if a.no_stand_in else a.stand_in,
                              collapsed=a.collapsed, dc_constraint_grid=dcg, dc_constraint_paper=dcp,
                              snr_reference=a.snr_reference)  # fmt: skip
    summary = res["summary"]
    with open(a.json, "w", encoding="utf-8") as f:
        json.dump({"cases": done, "summary": summary, "seconds": res["seconds"]}, f, indent=1, default=float)
    print(json.dumps({k: v for k, v in summary.items() if k not in ("chosen", "chosen_over_bt")}, indent=1))
    return summary


if __name__ == "__main__":
    main()
