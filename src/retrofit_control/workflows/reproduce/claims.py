"""The observations of the paper (Sections 2.3 and 4) and of the identification study, judged by stated rules.

Each claim is one small judge function: it takes the results of a sweep (or the identification study)
and returns that claim's row ``{"id", "claim", "source", "rule", "holds", "evidence"}``; ``holds`` is
``None`` when the numbers lack the points to judge.  :data:`PAPER_CLAIMS` and
:data:`IDENTIFICATION_CLAIMS` are the ordered tables; :func:`judge_claims` and
:func:`identification_claims` run them.

The rules' thresholds: :data:`COMPARABLE_RTOL` ("comparable"), :data:`MOST_FRACTION` ("most cases") and
:data:`GENERALLY_FRACTION` ("generally").
"""

from __future__ import annotations

from collections.abc import Callable

from retrofit_control.workflows.reproduce.config import FIG4_KC, RESPONSE_ALPHA

#: "Comparable" performance: within this relative distance of the assumed level γ̂⁺.
COMPARABLE_RTOL = 0.10
#: "Most cases": strictly more than this fraction.
MOST_FRACTION = 0.5
#: "Generally": at least this fraction of the cases.
GENERALLY_FRACTION = 0.8
#: ``source`` of every claim of the identification study.
IDENTIFICATION_SOURCE = "identification study (this package)"


# ----------------------------------------------------------------------------- helpers
def _claim(cid: str, claim: str, source: str, rule: str, holds: bool | None, evidence: str) -> dict:
    return {"id": cid, "claim": claim, "source": source, "rule": rule, "holds": holds, "evidence": evidence}


def _fmt(x) -> str:
    return "unstable" if x is None else f"{x:.3g}"


def _designed(results: dict) -> list[dict]:
    """The performance points that have a design (the H∞ synthesis did not fail)."""
    return [r for r in results["performance"] if not r.get("error")]


def _comparable(value, reference, rtol: float = COMPARABLE_RTOL) -> bool:
    return value is not None and reference is not None and abs(value - reference) <= rtol * reference


def _not_comparable(rows: list[dict]) -> list[dict]:
    """Rows where the retrofit or the simple ‖T_zd‖∞ is not comparable to γ̂⁺ (claims 5 and 6)."""
    return [
        r
        for r in rows
        if not (
            _comparable(r["retrofit"]["hinf"], r["retrofit"]["gamma_hat"])
            and _comparable(r["simple"]["hinf"], r["retrofit"]["gamma_hat"])
        )
    ]


def _failures(bad: list[dict], rows: list[dict]) -> str:
    n = len(rows)
    if n == 0:
        return "no points in the sweep"
    if not bad:
        return f"all {n} points within the tolerance"
    per = (
        " ["
        + ", ".join(
            f"α = {a:g}: {sum(1 for r in bad if r['alpha'] == a)}/{sum(1 for r in rows if r['alpha'] == a)} outside"
            for a in sorted({r["alpha"] for r in rows}, reverse=True)
        )
        + "]"
    )
    shown = "; ".join(
        f"k_c = {r['kc']:g}, α = {r['alpha']:g}: retrofit {_fmt(r['retrofit']['hinf'])}, "
        f"simple {_fmt(r['simple']['hinf'])}, γ̂⁺ {_fmt(r['retrofit']['gamma_hat'])}"
        for r in bad[:6]
    )
    more = f" (and {len(bad) - 6} more)" if len(bad) > 6 else ""
    return f"{len(bad)} of {n} points outside{per}: {shown}{more}"


def _comparable_claim(cid: str, claim: str, source: str, scope: str, rows: list[dict]) -> dict:
    """Claims 5 and 6: retrofit and simple ‖T_zd‖∞ within :data:`COMPARABLE_RTOL` of γ̂⁺ on ``rows``."""
    bad = _not_comparable(rows)
    return _claim(
        cid,
        claim,
        source,
        f"for every {scope} and both α, retrofit and simple ‖T_zd‖∞ are within {COMPARABLE_RTOL:.0%} of γ̂⁺",
        (not bad) if rows else None,
        _failures(bad, rows),
    )


def _error_orders(err: list[dict]) -> list[str]:
    """The balanced-truncation models of the modeling-error table, by increasing order (claims 9 and 10)."""
    return [m for m in ("static", "bt2", "bt4", "bt8") if any(r["model"] == m for r in err)]


# ----------------------------------------------------------------------------- the paper's claims
def _retrofit_stable(results: dict) -> dict:
    """1. The retrofit controller is always stable."""
    failed = [r for r in results["performance"] if r.get("error")]
    perf = _designed(results)
    n_stable = sum(r["retrofit"]["stable"] for r in perf)
    return _claim(
        "retrofit_stable",
        "The retrofit controller keeps the network stable in every case.",
        "Sec. 2.3 (Fig. 4), Sec. 4 (Fig. 8)",
        "every (k_c, α, model) point of the sweep is internally stable",
        n_stable == len(perf) if perf else None,
        f"{n_stable} of {len(perf)} points stable"
        + (f"; {len(failed)} points without a design (H∞ synthesis failed)" if failed else ""),
    )


def _bounds(results: dict) -> dict:
    """2. The bounds of Theorem 3.2 (eq. Tul2)."""
    perf = _designed(results)
    n_b = sum(r["retrofit"]["bounds_hold"] for r in perf)
    return _claim(
        "bounds",
        "The bounds of Theorem 3.2 hold: ‖T_zd‖∞ lies between the difference and the sum of γ̂⁺ and γ̌⁺.",
        "Theorem 3.2, eq. (Tul2)",
        "both inequalities hold at every point (relative tolerance 1e-6)",
        n_b == len(perf) if perf else None,
        f"{n_b} of {len(perf)} points",
    )


def _simple_unstable_fig4(results: dict) -> dict:
    """3. Fig. 4: the simple controller is unstable at α = 0.2 without a model."""
    f4 = [r for r in _designed(results) if r["model"] == "none" and r["alpha"] == RESPONSE_ALPHA and r["kc"] in FIG4_KC]
    return _claim(
        "simple_unstable_fig4",
        "Without a model (α = 0.2), the simple controller u = K̂(y, w) destabilizes the network at k_c = 1, 4, 10.",
        "Sec. 2.3, Fig. 4",
        "the simple controller is unstable at each of k_c = 1, 4, 10 (α = 0.2, model none)",
        (all(not r["simple"]["stable"] for r in f4) if len(f4) == len(FIG4_KC) else None),
        "; ".join(
            f"k_c = {r['kc']:g}: simple "
            + (f"stable, ‖T_zd‖∞ = {_fmt(r['simple']['hinf'])}" if r["simple"]["stable"] else "unstable")
            for r in sorted(f4, key=lambda r: r["kc"])
        ),
    )


def _simple_unstable_most(results: dict) -> dict:
    """4. The simple controller is unstable in most cases with no or the static model."""
    ns = [r for r in _designed(results) if r["model"] in ("none", "static")]
    parts = []
    for m in ("none", "static"):
        for a in sorted({r["alpha"] for r in ns}, reverse=True):
            rows = [r for r in ns if r["model"] == m and r["alpha"] == a]
            if rows:
                parts.append(f"{m}, α = {a:g}: {sum(not r['simple']['stable'] for r in rows)}/{len(rows)} unstable")
    n_un = sum(not r["simple"]["stable"] for r in ns)
    return _claim(
        "simple_unstable_most",
        "The simple controller is unstable in (almost) all cases without a model or with the static model.",
        "Sec. 4, Fig. 8 (a1, a2, b1, b2)",
        f"more than {MOST_FRACTION:.0%} of the (k_c, α) points with model none or static are unstable",
        (n_un > MOST_FRACTION * len(ns)) if ns else None,
        f"{n_un} of {len(ns)} unstable ({', '.join(parts)})",
    )


def _bt2_comparable_below_4(results: dict) -> dict:
    """5. The 2-dim model: comparable performance for k_c ≤ 4."""
    return _comparable_claim(
        "bt2_comparable_below_4",
        "With the 2-dim model, retrofit and simple controllers attain ‖T_zd‖∞ comparable to γ̂⁺ for k_c below about 4.",
        "Sec. 4, Fig. 8 (a3, b3)",
        "k_c ≤ 4",
        [r for r in _designed(results) if r["model"] == "bt2" and r["kc"] <= 4.0 + 1e-9],
    )


def _bt8_comparable_all(results: dict) -> dict:
    """6. The 8-dim model: comparable performance for every k_c."""
    return _comparable_claim(
        "bt8_comparable_all",
        "With the 8-dim model, retrofit and simple controllers attain comparable performance for all k_c in 0 to 10.",
        "Sec. 4, Fig. 8 (a4, b4)",
        "k_c",
        [r for r in _designed(results) if r["model"] == "bt8"],
    )


def _retrofit_better_than_none(results: dict) -> dict:
    """7. The retrofit controller generally performs better than no control."""
    perf = _designed(results)
    better = [r for r in perf if r["retrofit"]["hinf"] is not None and r["retrofit"]["hinf"] < r["no_control_hinf"]]
    per_alpha = []
    for a in sorted({r["alpha"] for r in perf}, reverse=True):
        rows = [r for r in perf if r["alpha"] == a]
        nb = sum(1 for r in rows if r in better)
        per_alpha.append(f"α = {a:g}: {nb}/{len(rows)}")
    return _claim(
        "retrofit_better_than_none",
        "The retrofit controller generally performs better than no control.",
        "Sec. 4, Fig. 8",
        f"retrofit ‖T_zd‖∞ < no-control ‖T_zd‖∞ in at least {GENERALLY_FRACTION:.0%} of the points",
        (len(better) >= GENERALLY_FRACTION * len(perf)) if perf else None,
        f"{len(better)} of {len(perf)} points better ({', '.join(per_alpha)})",
    )


def _bt8_error_30pct(results: dict) -> dict:
    """8. The 8-dim model has more than 30 % relative error at k_c = 10 (Fig. 7)."""
    e8 = [r for r in results["modeling_error"] if r["model"] == "bt8" and r["kc"] == 10.0]
    return _claim(
        "bt8_error_30pct",
        "Even the 8-dim model has more than 30 % worst-case error at k_c = 10.",
        "Sec. 4, Fig. 7",
        "‖Ḡ − Ḡ_apx‖∞ / ‖Ḡ‖∞ > 0.30 for bt8 at k_c = 10",
        (e8[0]["relative"] > 0.30) if e8 else None,
        f"relative error {e8[0]['relative']:.1%} (absolute {e8[0]['hinf']:.4g})" if e8 else "k_c = 10 not in sweep",
    )


def _error_decreases_with_order(results: dict) -> dict:
    """9. Modeling errors decrease with the model order (Fig. 7)."""
    err = results["modeling_error"]
    kcs = sorted({r["kc"] for r in err})
    err_hinf = {(r["kc"], r["model"]): r["hinf"] for r in err}
    orders = _error_orders(err)
    viol = []
    for kc in kcs:
        vals = [err_hinf[kc, m] for m in orders]
        for (ma, a), (mb, b) in zip(zip(orders, vals), zip(orders[1:], vals[1:])):
            if a is not None and b is not None and b > a * (1 + 1e-9):
                viol.append(f"k_c = {kc:g} ({ma} {a:.4g} < {mb} {b:.4g})")
    return _claim(
        "error_decreases_with_order",
        "Modeling errors decrease as the model dimension increases.",
        "Sec. 4, Fig. 7",
        f"at every k_c, ‖Ḡ − Ḡ_apx‖∞ is non-increasing along {' → '.join(orders)}",
        (not viol) if len(orders) > 1 else None,
        "non-increasing at every k_c" if not viol else f"violated at {', '.join(viol)}",
    )


def _error_increases_with_kc(results: dict) -> dict:
    """10. Modeling errors increase with the coupling constant (Fig. 7)."""
    err = results["modeling_error"]
    kcs = sorted({r["kc"] for r in err})
    err_hinf = {(r["kc"], r["model"]): r["hinf"] for r in err}
    viol = []
    for m in _error_orders(err):
        vals = [err_hinf[kc, m] for kc in kcs]
        if any(a is not None and b is not None and b < a * (1 - 1e-9) for a, b in zip(vals, vals[1:])):
            viol.append(m)
    return _claim(
        "error_increases_with_kc",
        "Modeling errors increase as the coupling constant increases.",
        "Sec. 4, Fig. 7",
        "for each model, ‖Ḡ − Ḡ_apx‖∞ is non-decreasing along the k_c grid",
        (not viol) if len(kcs) > 1 else None,
        "non-decreasing for every model" if not viol else f"not monotone for {', '.join(viol)}",
    )


def _zcheck_grows_with_kc(results: dict) -> dict:
    """11. Without a model, ẑ (γ̂⁺) does not depend on k_c while ž (γ̌⁺) grows with it (Fig. 4)."""
    nm = sorted([r for r in _designed(results) if r["model"] == "none"], key=lambda r: (r["alpha"], r["kc"]))
    ok_hat = all(
        len({round(r["retrofit"]["gamma_hat"], 6) for r in nm if r["alpha"] == a}) <= 1 for a in {r["alpha"] for r in nm}
    )
    grow = None
    ev = []
    for a in sorted({r["alpha"] for r in nm}, reverse=True):
        g = [r["retrofit"]["gamma_check"] for r in nm if r["alpha"] == a]
        g4 = [r["retrofit"]["gamma_check"] for r in nm if r["alpha"] == a and r["kc"] in FIG4_KC]
        mono = all(b >= a_ * (1 - 1e-9) for a_, b in zip(g, g[1:]))
        mono4 = all(b >= a_ * (1 - 1e-9) for a_, b in zip(g4, g4[1:]))
        if a == RESPONSE_ALPHA and len(g4) == len(FIG4_KC):
            grow = mono4
        ev.append(
            f"α = {a:g}: γ̌⁺ at k_c = 1, 4, 10: {', '.join(f'{x:.3g}' for x in g4)}; over the whole grid "
            f"{min(g):.3g} to {max(g):.3g}, {'monotone' if mono else 'not monotone'}"
        )
    return _claim(
        "zcheck_grows_with_kc",
        "Without a model, ẑ is the same for every k_c while ž (γ̌⁺) grows with k_c.",
        "Sec. 2.3, Fig. 4",
        "γ̂⁺ is independent of k_c, and at α = 0.2 γ̌⁺ increases along Fig. 4's k_c = 1, 4, 10 (model none)",
        (ok_hat and grow) if (nm and grow is not None) else None,
        ("γ̂⁺ constant; " if ok_hat else "γ̂⁺ varies; ") + "; ".join(ev),
    )


#: The paper's claims, in the order of ``results["claims"]``.
PAPER_CLAIMS: tuple[Callable[[dict], dict], ...] = (
    _retrofit_stable,
    _bounds,
    _simple_unstable_fig4,
    _simple_unstable_most,
    _bt2_comparable_below_4,
    _bt8_comparable_all,
    _retrofit_better_than_none,
    _bt8_error_30pct,
    _error_decreases_with_order,
    _error_increases_with_kc,
    _zcheck_grows_with_kc,
)


#: The ids of :data:`PAPER_CLAIMS`, in order (claim k of the report is ``PAPER_CLAIM_IDS[k - 1]``).
PAPER_CLAIM_IDS = (
    "retrofit_stable",
    "bounds",
    "simple_unstable_fig4",
    "simple_unstable_most",
    "bt2_comparable_below_4",
    "bt8_comparable_all",
    "retrofit_better_than_none",
    "bt8_error_30pct",
    "error_decreases_with_order",
    "error_increases_with_kc",
    "zcheck_grows_with_kc",
)


def judge_claim(claim_id: str, results: dict) -> dict:
    """Judge one claim of :data:`PAPER_CLAIMS` by its id, with the same rule as :func:`judge_claims`.

    Only the parts of ``results`` the claim's rule reads are needed (e.g. ``performance`` rows of model
    ``"none"`` at α = 0.2 for ``"simple_unstable_fig4"``).

    Parameters
    ----------
    claim_id : str
        One of :data:`PAPER_CLAIM_IDS`.
    results : dict
        Sweep results (``performance`` and/or ``modeling_error``).

    Returns
    -------
    dict
        The claim's row, as in :func:`judge_claims`.

    Raises
    ------
    KeyError
        An unknown id.
    """
    if claim_id not in PAPER_CLAIM_IDS:
        raise KeyError(f"unknown claim {claim_id!r}; use one of {', '.join(PAPER_CLAIM_IDS)}")
    return PAPER_CLAIMS[PAPER_CLAIM_IDS.index(claim_id)](results)


def judge_claims(results: dict) -> list[dict]:
    """Judge each observation of Sections 2.3 and 4 from the numbers, each by a stated rule.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.reproduce.run_experiments` (``performance`` and
        ``modeling_error`` are read).

    Returns
    -------
    list of dict
        One row ``{"id", "claim", "source", "rule", "holds", "evidence"}`` per entry of
        :data:`PAPER_CLAIMS`; ``holds`` is ``None`` when the sweep lacks the points to judge.
    """
    return [judge(results) for judge in PAPER_CLAIMS]


# ----------------------------------------------------------------------------- the identification study's claims
def _identified_loops(study: dict) -> list[dict]:
    """Every designed retrofit loop of the study on an identified model: ``{"where", "stable", "model_stable"}``."""
    loops = []
    for r in study["record_length"]["rows"]:
        loops.append({"where": f"record length {r['length']:g} s, k_c = {r['kc']:g}", **r})
    for r in study["order"]["rows"]:
        loops.append({"where": f"order {r['order']}, k_c = {r['kc']:g}", **r["identified"]})
    for r in study["stress"]["rows"]:
        loops.append({"where": f"stress: {r['case']}, k_c = {r['kc']:g}, seed {r['seed']}", **r})
    for r in study["grounding"]["rows"]:
        if r["model"] != "balanced truncation":
            loops.append({"where": f"grounding: {r['model']}, k_c = {r['kc']:g}", **r})
    return [x for x in loops if x.get("design_ok")]


def _identified_retrofit_stable(study: dict) -> dict:
    """The retrofit loop is stable with every identified model, unstable models included."""
    loops = _identified_loops(study)
    unstable = [x for x in loops if not x["model_stable"]]
    bad = [x["where"] for x in loops if not x["retrofit_stable"]]
    return _claim(
        "identified_retrofit_stable",
        "The retrofit controller keeps the network stable with every identified model, including unstable ones.",
        IDENTIFICATION_SOURCE,
        "every designed retrofit loop on an identified model (record length, order, stress, grounding) is stable",
        (not bad) if loops else None,
        f"{len(loops) - len(bad)} of {len(loops)} loops stable, {sum(x['retrofit_stable'] for x in unstable)} of "
        f"{len(unstable)} on unstable identified models" + (f"; unstable: {'; '.join(bad)}" if bad else ""),
    )


def _identified_approaches_bt(study: dict) -> dict:
    """With the longest record, identified models perform like balanced truncation of the same order."""
    rl = study["record_length"]
    longest = max(rl["lengths"]) if rl["lengths"] else None
    parts, ok = [], []
    for kc in rl["kcs"]:
        ref = rl["balanced_truncation"][str(kc)]["tzd"]
        row = next((r for r in rl["rows"] if r["kc"] == kc and r["length"] == longest), None)
        if row is None or ref is None:
            continue
        ok.append(row["tzd"] is not None and row["tzd"] <= ref * (1 + COMPARABLE_RTOL))
        parts.append(f"k_c = {kc:g}: {_fmt(row['tzd'])} vs {_fmt(ref)}")
    return _claim(
        "identified_approaches_bt",
        f"With enough data (here {longest:g} s), identified models reach the performance of balanced truncation of "
        "the same order."
        if longest
        else "With enough data, identified models reach balanced-truncation performance.",
        IDENTIFICATION_SOURCE,
        f"retrofit ‖T_zd‖∞ with the longest record is within {COMPARABLE_RTOL:.0%} of (or below) that with balanced "
        f"truncation of order {rl['order']}, at every k_c",
        all(ok) if ok else None,
        "; ".join(parts) or "no rows",
    )


def _identified_simple_unstable_stress(study: dict) -> dict:
    """In the stress cases, the simple controller of the same K̂ is mostly unstable."""
    st = [r for r in study["stress"]["rows"] if r["design_ok"]]
    n_su = sum(not r["simple_stable"] for r in st)
    return _claim(
        "identified_simple_unstable_stress",
        "In the stress cases (bad data), the simple controller u = K̂(y, w) of the same K̂ destabilizes the network.",
        IDENTIFICATION_SOURCE,
        f"the simple controller is unstable in more than {MOST_FRACTION:.0%} of the designed stress cases",
        (n_su > MOST_FRACTION * len(st)) if st else None,
        f"{n_su} of {len(st)} simple loops unstable; retrofit stable in "
        f"{sum(bool(r['retrofit_stable']) for r in st)} of {len(st)}",
    )


def _identified_grounding_fixed(study: dict) -> dict:
    """Identified models ground the environment; the momentum constraint removes it."""
    gr = study["grounding"]["rows"]
    plain = [r for r in gr if r["model"] == "identified"]
    fixed = [r for r in gr if r["model"] == "identified + momentum constraint"]
    return _claim(
        "identified_grounding_fixed",
        "Identified models ground the momentum-conserving environment too, and the momentum constraint removes it.",
        IDENTIFICATION_SOURCE,
        "every unconstrained identified model has momentum residual > 1e-3 and loses the zero mode of G⁺; every "
        "constrained one has residual < 1e-8 and keeps it",
        (
            all(r["momentum_residual"] > 1e-3 and not r["zero_mode_kept"] for r in plain)
            and all(r["momentum_residual"] < 1e-8 and r["zero_mode_kept"] for r in fixed)
        )
        if plain and fixed
        else None,
        "; ".join(
            f"k_c = {a['kc']:g}: residual {a['momentum_residual']:.2g} → {b['momentum_residual']:.2g}, zero mode "
            f"{'kept' if a['zero_mode_kept'] else 'lost'} → {'kept' if b['zero_mode_kept'] else 'lost'}, ‖T_zd‖∞ "
            f"{_fmt(a['tzd'])} → {_fmt(b['tzd'])}"
            for a, b in zip(plain, fixed)
        )
        or "no rows",
    )


#: The identification study's claims, in the order of ``study["claims"]``.
IDENTIFICATION_CLAIMS: tuple[Callable[[dict], dict], ...] = (
    _identified_retrofit_stable,
    _identified_approaches_bt,
    _identified_simple_unstable_stress,
    _identified_grounding_fixed,
)


def identification_claims(study: dict) -> list[dict]:
    """Judge the identification study by stated rules, like :func:`judge_claims`.

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.workflows.reproduce.identification.run_identification_study`.

    Returns
    -------
    list of dict
        One row ``{"id", "claim", "source", "rule", "holds", "evidence"}`` per entry of
        :data:`IDENTIFICATION_CLAIMS`; ``holds`` is ``None`` when the study lacks the rows to judge.  These
        are claims of the package's identification study, not of the paper.
    """
    return [judge(study) for judge in IDENTIFICATION_CLAIMS]


__all__ = [
    "COMPARABLE_RTOL",
    "GENERALLY_FRACTION",
    "IDENTIFICATION_CLAIMS",
    "MOST_FRACTION",
    "PAPER_CLAIMS",
    "PAPER_CLAIM_IDS",
    "identification_claims",
    "judge_claim",
    "judge_claims",
]
