"""The results of the topology study: the graphs' table, the shares of each claim, the joint set, the candidate.

:func:`topology_results` turns what :func:`~retrofit_control.workflows.topologies.tasks.topology_tasks`
returned into the study's JSON-ready results (the keys of ``topologies.json``); :func:`summarize` computes the
shares, the joint set, the all-eleven answer and the claims that never hold together; :func:`candidate_key`
is the rule that chooses the candidate.  No file is written here.
"""

from __future__ import annotations

from dataclasses import asdict

from retrofit_control.workflows.reproduce.claims import PAPER_CLAIM_IDS
from retrofit_control.workflows.topologies.config import (
    ENVIRONMENT_CLAIMS,
    STUDY_CLAIMS,
    THEOREM_CLAIMS,
    TOPOLOGY_A,
    TopologiesConfig,
    claim_number,
)


def held(claims: dict, ids=STUDY_CLAIMS) -> int:
    """How many of the claims ``ids`` hold (``True``) in a ``{id: holds}`` map.

    Parameters
    ----------
    claims : dict
        Claim id → holds (``True``, ``False`` or ``None``).
    ids : sequence of str
        The claims counted (default :data:`STUDY_CLAIMS`).
    """
    return sum(1 for c in ids if claims.get(c) is True)


def candidate_key(entry: dict, environments, robust_eps=()) -> tuple:
    """The ranking of a graph as candidate: the smallest key wins.

    The rule, in order: (1) most study claims held in the primary environment at the study's ε;
    (2) most held at the other ε of ``robust_eps`` in the primary environment (summed; only for graphs
    re-judged there); (3) most held in the other environment families (summed); (4) fewest edges;
    (5) the enumeration order (the edge string, lexicographically).

    Parameters
    ----------
    entry : dict
        A graph's entry of the study (``edges``, ``full``: environment → ε → claims).
    environments : sequence of str
        The environment families; the first is the primary one.
    robust_eps : sequence of float
        The robustness ε.
    """
    full = entry.get("full", {})
    prim = full.get(environments[0], {})
    main = prim.get("main")
    if main is None:
        return (1, 0, 0, 0, entry["edges"].count(","), entry["edges"])
    rob = sum(held(prim.get(f"{e:g}") or {}) for e in robust_eps)
    other = sum(held((full.get(env) or {}).get("main") or {}) for env in environments[1:])
    return (0, -held(main), -rob, -other, entry["edges"].count(","), entry["edges"])


def topology_results(cfg: TopologiesConfig, value: dict) -> dict:
    """The study's results from its plan's value (the keys of ``topologies.json``).

    Parameters
    ----------
    cfg : TopologiesConfig
        The study's configuration.
    value : dict
        What :func:`~retrofit_control.workflows.topologies.tasks.topology_tasks` returned.

    Returns
    -------
    dict
        ``config``, ``claims``, ``n_graphs``, ``survivors``, ``judged``, ``environments``, ``graphs``,
        ``topology_a``, ``candidate``, ``ranking``, ``timing``, then :func:`summarize`'s ``shares``,
        ``joint``, ``all_eleven``, ``conflicts``.
    """
    envs = tuple(cfg.environments)
    names, entries = value["names"], value["entries"]
    result = {
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
        "claims": {
            "study": list(STUDY_CLAIMS),
            "environment": list(ENVIRONMENT_CLAIMS),
            "theorem": list(THEOREM_CLAIMS),
            "numbers": {c: claim_number(c) for c in PAPER_CLAIM_IDS},
        },
        "n_graphs": len(names),
        "survivors": {e: len(value["survivors"][e]) for e in envs},
        "judged": {e: len(value["full_set"][e]) for e in envs},
        "environments": value["env_info"],
        "graphs": [entries[n] for n in names],
        "topology_a": TOPOLOGY_A,
        "candidate": value["ranked"][0],
        "ranking": value["ranked"][:20],
        "timing": dict(value["timing"]),
    }
    result.update(summarize(result))
    return result


def _share(n: int, d: int) -> dict:
    return {"holds": n, "of": d, "share": (n / d) if d else None}


def summarize(study: dict) -> dict:
    """The shares of each claim, the joint set, the all-eleven answer and the claims that never hold together.

    Per environment family and claim: ``first_pass`` claim 3 over every graph; ``survivors`` each study
    claim among the judged graphs that pass claim 3 (all of them, or a seeded sample where
    ``max_secondary`` capped them); ``failures_sample`` among the seeded sample of first-pass failures;
    ``estimated_share`` the two combined, weighted by their counts, over all graphs.  The **joint set** is
    the judged graphs where all six study claims hold: a subset of the survivors, so exact when every
    survivor was judged (``exact``).

    Parameters
    ----------
    study : dict
        From :func:`run_topology_study` (``graphs``, ``environments``, ``config``).

    Returns
    -------
    dict
        ``shares``, ``joint``, ``all_eleven``, ``conflicts`` (per environment: pairs of study claims that each
        hold somewhere but never together, every pair's counts, the most claims held, and ``by_alpha``: per α,
        on how many judged graphs each claim holds by its rule on that α's points alone).
    """
    envs = study["config"]["environments"]
    graphs = study["graphs"]
    shares, joint, all_eleven, conflicts = {}, {}, {}, {}
    for e in envs:
        fp = [g["first_pass"]["main"][e]["holds"] for g in graphs]
        n_pass = sum(x is True for x in fp)
        n_judged = sum(x is not None for x in fp)
        judged = [g for g in graphs if (g["full"].get(e) or {}).get("main")]
        surv_all = [g for g in judged if g["first_pass"]["main"][e]["holds"] is True]
        surv = [g for g in surv_all if e not in (g.get("capped_extra") or [])]  # the unbiased sample
        fails = [g for g in judged if (g.get("sampled_failure") or {}).get(e)]
        n_fail = n_judged - n_pass
        per = {}
        for c in STUDY_CLAIMS:
            s_hold = sum(g["full"][e]["main"].get(c) is True for g in surv)
            f_hold = sum(g["full"][e]["main"].get(c) is True for g in fails)
            est = None
            if n_judged and (surv or n_pass == 0) and (fails or n_fail == 0):
                est = ((s_hold / len(surv) * n_pass if surv else 0.0) + (f_hold / len(fails) * n_fail if fails else 0.0))
                est /= n_judged
            per[c] = {
                "survivors": _share(s_hold, len(surv)),
                "failures_sample": _share(f_hold, len(fails)),
                "estimated_share": est,
            }
        per["simple_unstable_fig4"]["first_pass"] = _share(n_pass, n_judged)
        # the robustness of claim 3: survivors at the main ε that keep it at every other ε
        robust_keys = [f"{x:g}" for x in study["config"]["robust_eps"]]
        keep = [
            g["edges"]
            for g in graphs
            if g["first_pass"]["main"][e]["holds"] is True
            and all((g["first_pass"].get(k) or {}).get(e, {}).get("holds") is True for k in robust_keys)
        ]
        per["simple_unstable_fig4"]["robust"] = {"eps": robust_keys, "holds_at_every_eps": len(keep), "of": n_pass}
        shares[e] = per
        jset = [g["edges"] for g in surv_all if all(g["full"][e]["main"].get(c) is True for c in STUDY_CLAIMS)]
        joint[e] = {"graphs": jset, "count": len(jset), "exact": len(surv) == n_pass, "survivors_judged": len(surv)}
        env_ok = all(study["environments"][e]["claims"].get(c) is True for c in ENVIRONMENT_CLAIMS)
        eleven = [
            g
            for g in jset
            if all(next(x for x in graphs if x["edges"] == g)["full"][e]["main"].get(c) is True for c in THEOREM_CLAIMS)
        ]
        all_eleven[e] = {
            "graphs": eleven if env_ok else [],
            "environment_claims_hold": env_ok,
            "environment_claims": study["environments"][e]["claims"],
        }
        # which pairs of study claims never hold together among the judged graphs
        pairs = []
        for i, a in enumerate(STUDY_CLAIMS):
            for b in STUDY_CLAIMS[i + 1 :]:
                both = sum(g["full"][e]["main"].get(a) is True and g["full"][e]["main"].get(b) is True for g in judged)
                na = sum(g["full"][e]["main"].get(a) is True for g in judged)
                nb = sum(g["full"][e]["main"].get(b) is True for g in judged)
                pairs.append({"a": a, "b": b, "both": both, "a_holds": na, "b_holds": nb, "judged": len(judged)})
        best = max((sum(g["full"][e]["main"].get(c) is True for c in STUDY_CLAIMS) for g in judged), default=0)
        alphas = sorted({a for g in judged for a in ((g.get("by_alpha") or {}).get(e) or {})}, key=float, reverse=True)
        per_alpha = {
            a: {
                c: sum(((g.get("by_alpha") or {}).get(e) or {}).get(a, {}).get(c) is True for g in judged)
                for c in STUDY_CLAIMS
            }
            for a in alphas
        }
        model_points = {}
        for label, group in (("pass_claim_3", surv_all), ("fail_claim_3", [g for g in judged if g not in surv_all])):
            agg: dict = {}
            for g in group:
                for a, cnt in ((g.get("model_points") or {}).get(e) or {}).items():
                    slot = agg.setdefault(a, dict.fromkeys(cnt, 0) | {"graphs": 0})
                    for k, v in cnt.items():
                        slot[k] += v
                    slot["graphs"] += 1
            model_points[label] = agg
        conflicts[e] = {
            "model_points": model_points,
            "never_together": [p for p in pairs if p["both"] == 0 and p["a_holds"] and p["b_holds"]],
            "pairs": pairs,
            "max_study_claims_held": best,
            "judged": len(judged),
            "by_alpha": per_alpha,
        }
    return {"shares": shares, "joint": joint, "all_eleven": all_eleven, "conflicts": conflicts}


__all__ = ["candidate_key", "held", "summarize", "topology_results"]
