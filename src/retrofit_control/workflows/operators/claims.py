"""The claims of the several-operators study (``retrofit operators``), each a judge function of the study's points.

Each row says what the cascade argument predicts (``expected``) and what was measured (``holds``); the study
itself is :func:`retrofit_control.workflows.operators.results.run_operators_study`.
"""

from __future__ import annotations

from collections.abc import Callable

from retrofit_control.workflows.operators.config import OMEGA

#: Tolerance of the transfer-function identities (claims B and C): relative, on :data:`OMEGA`.
IDENTITY_TOL = 1e-9


# ------------------------------------------------------------------------------------ claims
def _row(cid, claim, expected, rule, holds, evidence) -> dict:
    return {"id": cid, "claim": claim, "expected": expected, "rule": rule, "holds": holds, "evidence": evidence}


def _ok(points):
    return [p for p in points if not p.get("error")]


def claim_a_subsets(points, _ident_res, _exact) -> dict:
    """Claim A: every subset of the retrofit controllers keeps the network stable, over all points.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _ident_res : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _exact : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    pts = _ok(points)
    n = sum(len(p["retrofit"]) for p in pts)
    bad = [(p["task"], c["members"]) for p in pts for c in p["retrofit"] if not c["stable"]]
    return _row("A", "every subset of the operators' retrofit controllers keeps the network stable", True,
                "all subsets of all points stable", not bad if pts else None,
                f"{n - len(bad)}/{n} subsets stable over {len(pts)} points" + (f"; unstable: {bad[:3]}" if bad else ""))


def claim_a_mixed(points, _i, _e) -> dict:
    """Claim A, mixed: adding retrofit controllers never changes the verdict of the simple ones alone.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    pts = _ok(points)
    tot = sum(p["mixed"]["assignments"] for p in pts)
    agree = sum(p["mixed"]["agree"] for p in pts)
    return _row("A-mixed", "adding retrofit controllers never changes the stability of the network with the others' "
                "simple controllers (the retrofit loops only add their stable upstream spectra)", True,
                "verdict with the retrofit controllers = verdict of the simple ones alone, every assignment",
                agree == tot if pts else None, f"{agree}/{tot} assignments (none / retrofit / simple per operator) agree")


def claim_b_env(points, _i, _e) -> dict:
    """Claim B: Ḡ_i is unchanged when the others install retrofit controllers (simple ones for contrast).

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    pts = _ok(points)
    worst = max((p["claim_b"]["retrofit_env_change"] for p in pts), default=None)
    simple = [x for p in pts for x in p["claim_b"]["simple_env_change"]]
    return _row("B", "Ḡ_i (the map w_i → v_i operator i sees) is unchanged when the others install retrofit controllers",
                True, f"relative change ≤ {IDENTITY_TOL:g} on {len(OMEGA)} frequencies, every operator, every set of others",
                None if worst is None else worst <= IDENTITY_TOL,
                f"max relative change {worst:.2g}; with the others' simple controllers instead: "
                f"{min(simple):.2g} … {max(simple):.2g}" if pts else "no points")


def claim_b_intinv(points, _i, _e) -> dict:
    """Claim B, eq. (intinv): v_i → w_i stays G_i,wv and u_i does not respond to v_i.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    pts = _ok(points)
    rows = [r for p in pts for r in p["claim_b"]["intinv"]]
    wv = max((r["retrofit"]["wv_change"] for r in rows), default=None)
    vu = max((r["retrofit"]["vu_peak"] for r in rows), default=None)
    swv = min((r["simple"]["wv_change"] for r in rows), default=None)
    return _row("B-intinv", "each retrofit controller keeps v_i → w_i equal to G_i,wv (eq. intinv) and does not "
                "respond to v_i at all (u_i = 0 when d_i = 0)", True,
                f"relative change of v_i → w_i ≤ {IDENTITY_TOL:g}; max σ̄(v_i → u_i) ≤ {10 * IDENTITY_TOL:g}",
                None if wv is None else (wv <= IDENTITY_TOL and vu <= 10 * IDENTITY_TOL),
                f"v→w change ≤ {wv:.2g}, v→u peak ≤ {vu:.2g}; simple controllers: v→w change ≥ {swv:.2g}"
                if rows else "no points")


def claim_b_identification(_p, ident, _e) -> dict:
    """Claim B with data: a model identified before the others' controllers stays valid after.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    _p : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point` (unused).
    ident : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    if not ident:
        return _row("B-data", "a model identified before the others install retrofit controllers stays valid after", True,
                    "", None, "not run")
    own = [r for r in ident["rows"] if r["after"] == "retrofit" and r["ambient"] == 0]
    amb = [r for r in ident["rows"] if r["after"] == "retrofit" and r["ambient"] > 0]
    simp = [r for r in ident["rows"] if r["after"] == "simple"]
    worst = max(r["model_change"] for r in own)
    fit = max(abs(r["fit_before_model_after"] - r["fit_before_model_before"]) for r in own)
    ev = (f"own excitation: records change ≤ {max(r['record_change'] for r in own):.2g}, identified models ≤ {worst:.2g}, "
          f"validation fit of the before-model changes by ≤ {fit:.2g}")
    if amb:
        ev += "; with the others' disturbances as noise: model change " + ", ".join(
            f"{r['model_change']:.2g} (seed spread {r['seed_spread']:.2g}, ambient {r['ambient']:g})" for r in amb)
    if simp:
        r = simp[0]
        ev += (f"; others' simple controllers ({'+'.join(r['others'])}) instead: the true Ḡ_i changes by "
               f"{r['true_change']:.2g}, the before-model's error against it goes {r['error_before']:.2g} → "
               f"{r['error_after']:.2g}")
    return _row("B-data", "a model identified from (w_i, v_i) before the others install retrofit controllers stays valid "
                "after (same records, same model)", True,
                "own excitation: identified models differ ≤ 1e-6 (relative) and the fit of the before-model is "
                "unchanged (≤ 1e-6)",
                worst <= 1e-6 and fit <= 1e-6, ev)


def claim_c_own(points, _i, _e) -> dict:
    """Claim C, own term: T_{z_i d_i}, γ̂⁺_i, γ̌⁺_i and the bounds do not depend on the others' controllers.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    pts = _ok(points)
    worst = max((p["claim_c"]["own_change"] for p in pts), default=None)
    own = [o for p in pts for o in p["claim_c"]["own"]]
    gam = max((abs(o["gamma_check_together"] - o["gamma_check_alone"]) / max(1.0, o["gamma_check_alone"]) for o in own
               if o["gamma_check_alone"] is not None and o["gamma_check_together"] is not None), default=0.0)
    return _row("C-own", "T_{z_i d_i} (operator i's own performance) is unchanged when the others install retrofit "
                "controllers, and so are γ̂⁺_i, γ̌⁺_i and the bounds of Theorem 3.2", True,
                f"relative change of T_{{z_i d_i}} ≤ {IDENTITY_TOL:g} over all subsets; bounds hold alone and together",
                None if worst is None else worst <= IDENTITY_TOL and all(o["bounds_hold"] for o in own),
                f"max relative change {worst:.2g}; γ̌⁺ alone vs together differ ≤ {gam:.2g}; bounds hold in "
                f"{sum(o['bounds_hold'] for o in own)}/{len(own)} operator-points" if pts else "no points")


def claim_c_columns(points, _i, _e) -> dict:
    """Claim C, columns: every cross term T_{z_j d_i} depends on K_i only.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    pts = _ok(points)
    worst = max((p["claim_c"]["cross_change"] for p in pts), default=None)
    return _row("C-columns", "every cross term T_{z_j d_i} depends on operator i's controller only (not on which other "
                "retrofit controllers are installed)", True, f"relative change ≤ {IDENTITY_TOL:g} over all subsets",
                None if worst is None else worst <= IDENTITY_TOL, f"max relative change {worst:.2g}" if pts else "no points")


def claim_c_split(points, _i, exact) -> dict:
    """Claim C, split: the two-sided bound of Theorem 3.2 holds for every cross term.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    exact : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case`.

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    rows = [r for p in _ok(points) for r in p.get("cross_terms", [])]
    ok = sum(bool(r["bounds_hold"]) for r in rows)
    return _row("C-split", "the two-sided bound of Theorem 3.2 carries over to T_{z_j d_i} with "
                "γ̂_ji = ‖E_{z_j w_i} T̂⁺_{w_i d_i}‖∞ (Δ-free part) and γ̌_ji (∝ Δ_i)", True,
                "|γ̌_ji − γ̂_ji| ≤ ‖T_{z_j d_i}‖∞ ≤ γ̂_ji + γ̌_ji for every cross term", ok == len(rows) if rows else None,
                f"{ok}/{len(rows)} cross terms")


def claim_c_gap(points, _i, exact) -> dict:
    """Hypothesis C-gap (expected false): the cross terms are bounded by the own gap γ̌⁺_i when Δ_i = 0.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    exact : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case`.

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    rows = (exact or {}).get("cross_terms", [])
    own = (exact or {}).get("own", {})
    gap = own.get("gamma_check")
    bad = [r for r in rows if r["total"] is not None and gap is not None and r["total"] > gap]
    ev = "not run"
    if rows:
        ev = (f"operator {exact['operator']} with its exact environment (Δ = 0, {exact['model_order']} states): γ̌⁺ = "
              f"{own['gamma_check']:.2g}, ‖T_zd‖∞ = γ̂⁺ = {own['gamma_hat']:.4g}; cross terms ‖T_{{z_j d_i}}‖∞ = "
              + ", ".join(f"{r['total']:.3g} ({r['to']})" for r in rows)
              + ", each equal to its Δ-free part E_{z_j w_i} T̂⁺_{w_i d_i} to "
              + f"{max(r['hat_difference'] for r in rows):.1g}")
    return _row("C-gap", "hypothesis: the leak of operator i's disturbance into the others is bounded by its own gap, "
                "‖T_{z_j d_i}‖∞ ≤ γ̌⁺_i, so that accurate modeling (Δ_i → 0) removes it", False,
                "holds if no cross term exceeds γ̌⁺_i with Δ_i = 0", (not bad) if rows else None, ev)


def claim_c_worsen(points, _i, _e) -> dict:
    """Hypothesis C-worsen (expected false): a retrofit controller never increases a cross term.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    rows = [(p["task"], r) for p in _ok(points) for r in p.get("cross_terms", [])]
    worse = [(t, r) for t, r in rows
             if r["total"] is not None and r["no_control"] is not None and r["total"] > r["no_control"]]
    ev = f"{len(worse)}/{len(rows)} cross terms grow"
    if worse:
        t, r = max(worse, key=lambda x: x[1]["total"] / x[1]["no_control"])
        ev += (f"; largest: N = {t['n_operators']}, k_c = {t['kc']:g}, α = {t['alpha']:g}, {t['model']}: "
               f"{r['from']} → {r['to']} {r['no_control']:.3g} → {r['total']:.3g}")
        by_alpha = {}
        for t, _ in worse:
            by_alpha[t["alpha"]] = by_alpha.get(t["alpha"], 0) + 1
        ev += " (" + ", ".join(f"α = {a:g}: {n}" for a, n in sorted(by_alpha.items(), reverse=True)) + ")"
    return _row("C-worsen", "hypothesis: a retrofit controller never worsens the other operators: ‖T_{z_j d_i}‖∞ with K_i "
                "≤ without control", False, "holds if no cross term grows", (not worse) if rows else None, ev)


def claim_c_rows(points, _i, _e) -> dict:
    """Hypothesis C-rows (expected false): ‖T_{z_i d}‖∞ is unchanged by the others' controllers.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    own = [(p["task"], o) for p in _ok(points) for o in p["claim_c"]["own"]]
    changed = [(t, o) for t, o in own if o["row_alone"] is not None and o["row_together"] is not None
               and abs(o["row_together"] - o["row_alone"]) > 1e-6 * max(1.0, o["row_alone"])]
    worse = [x for x in changed if x[1]["row_together"] > x[1]["row_alone"]]
    return _row("C-rows", "hypothesis: operator i's performance against all disturbances, ‖T_{z_i d}‖∞, is unchanged when "
                "the others install retrofit controllers", False, "holds if alone = together (relative 1e-6) everywhere",
                (not changed) if own else None,
                f"{len(changed)}/{len(own)} operator-points change ({len(worse)} get worse): the others' controllers "
                "change the columns T_{z_i d_j} of their own disturbances")


def claim_simple(points, _i, _e) -> dict:
    """Contrast: simple controllers, each stable alone, can destabilize in combination.

    A row of :data:`CLAIMS` (:func:`judge` adds ``matches``).

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    _i : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (empty when
        not run; unused).
    _e : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case` (unused).

    Returns
    -------
    dict
        ``id``, ``claim``, ``expected`` (what the cascade predicts), ``rule``, ``holds`` (``None``: not judged)
        and ``evidence``.
    """
    pts = _ok(points)
    elig = sum(p["simple_counts"]["eligible"] for p in pts)
    bad = sum(p["simple_counts"]["unstable"] for p in pts)
    alone = [x for p in pts for x in p["simple_counts"]["alone"]]
    ex = next((e for p in pts for e in p["simple_counts"]["examples"]), None)
    return _row("simple", "simple controllers u_i = K̂_i(y_i, w_i), each stable alone, can destabilize in combination",
                True, "at least one combination of simple controllers that are each stable alone is unstable",
                bad > 0 if pts else None,
                f"{bad}/{elig} such combinations unstable; {sum(alone)}/{len(alone)} simple controllers stable alone"
                + (f"; e.g. {'+'.join(ex['members'])} (max Re λ = {ex['max_real']:.3g})" if ex else ""))


#: The claims, in report order: ``judge(points, identification, exact) -> row``.
CLAIMS: tuple[Callable[[list, dict, dict], dict], ...] = (
    claim_a_subsets, claim_a_mixed, claim_b_env, claim_b_intinv, claim_b_identification, claim_c_own,
    claim_c_columns, claim_c_split, claim_c_gap, claim_c_worsen, claim_c_rows, claim_simple,
)


def judge(points: list, identification: dict, exact: dict) -> list[dict]:
    """Every row of :data:`CLAIMS`; ``matches`` says whether the verdict is what the cascade predicts.

    Parameters
    ----------
    points : list
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point`.
    identification : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check`.
    exact : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.exact_model_case`.

    Returns
    -------
    list of dict
        The claim rows in :data:`CLAIMS` order, each with ``matches`` (``None`` when not judged).
    """
    out = []
    for f in CLAIMS:
        r = f(points, identification, exact)
        r["matches"] = None if r["holds"] is None else r["holds"] == r["expected"]
        out.append(r)
    return out


__all__ = [
    "CLAIMS",
    "IDENTITY_TOL",
    "claim_a_mixed",
    "claim_a_subsets",
    "claim_b_env",
    "claim_b_identification",
    "claim_b_intinv",
    "claim_c_columns",
    "claim_c_gap",
    "claim_c_own",
    "claim_c_rows",
    "claim_c_split",
    "claim_c_worsen",
    "claim_simple",
    "judge",
]
