"""``retrofit grid study --quick``: every generator, the N−1 tables, the fault run and the report (slow: ~50 s)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from retrofit_control.cli import main


@pytest.mark.slow
def test_quick_study_end_to_end(tmp_path):
    out = tmp_path / "study"
    assert main(["grid", "study", "ieee68", "--out", str(out), "--quick"]) == 0
    r = json.loads((out / "results.json").read_text())
    gens = r["generators"]
    assert len(gens) == 16 and [g["bus"] for g in gens] == list(range(1, 17))
    designs = [d for g in gens for d in g["designs"].values() if d["designed"]]
    assert designs and all(d["retrofit_stable"] and d["bounds_hold"] for d in designs)  # Theorem 3.3, eq. Tul2
    # balanced truncation errors shrink with the order, at every generator
    for g in gens:
        e = g["modeling_errors"]
        assert e["bt16"] < e["bt8"] < e["bt2"]
    # the retrofit loop keeps the pre-existing eigenvalues (cascade)
    assert max(g["designs"]["bt8"]["preexisting_eigs_kept"] for g in gens) < 1e-6
    # the two generators of largest benefit have N−1 tables; every admissible retrofit loop is stable
    assert len(r["n1"]) == 2 and [int(b) for b in r["n1"]] == r["ranking"][:2]
    for rows in r["n1"].values():
        adm = [x for x in rows if x["admissible"]]
        assert len(adm) >= 50 and all(x["retrofit"]["stable"] for x in adm)
    f = r["fault"]
    assert f is not None and set(f["runs"]) == {"none", "retrofit", "simple"}
    # the honest split at the fault's generator (quick subset): its own ΔP_m step and the fault, behind the limit
    ev = r["events"]
    assert ev is not None and [g["bus"] for g in ev["generators"]] == [f["generator_bus"]]
    assert set(ev["generators"][0]["events"]) == {"pm_step", "fault"}
    assert set(ev["summary"]) == {"bt8_polar_rt", "grounded_mr_polar_rt"}
    with np.load(out / "fault.npz") as z:
        assert z["omega_none"].shape == (z["t"].size, 16) and abs(z["t"][-1] - 20.0) < 1e-9
        # the fault figure's other traces: generator k's E_fd and abs(V_k), u raw and applied (p.u.)
        for name in ("none", "retrofit", "simple"):
            assert z[f"efd_{name}"].shape == z[f"vabs_{name}"].shape == (z["t"].size,)
        assert z["u_raw_retrofit"].shape == z["u_retrofit"].shape == (z["t"].size,)
        assert np.all(np.abs(z["u_retrofit"]) <= f["u_limit"] + 1e-12)
        assert 0.0 < float(np.min(z["vabs_none"])) < 1.0 < float(np.max(z["efd_none"]) + 1.0)
    md = (out / "report.md").read_text()
    assert md.count("held and standard N−1 side by side") == len(r["n1"])
    for section in ("## Every generator", "## N−1 contingencies", "## Nonlinear fault simulation", "grid_fault.png"):
        assert section in md
    for fig in ("grid_errors.png", "grid_performance.png", "grid_fault.png"):
        assert (out / fig).stat().st_size > 10_000
