"""Soak of the three-valued stability verdicts (Theorem 3.3): ≥ 10⁴ seeded retrofit loops, all proven stable.

Random oscillator subsystems of 3–12 nodes (momentum-conserving and grounded, some with an unstable G; y
and z on all or some nodes, :mod:`verdict_networks`), approximate models (none, static, balanced truncation
of orders 1–8, random stable, random unstable, sign-flipped static), H∞ and H2 module controllers at
α = 0.2 and 0.01, and many admissible environments per design (the true one, random oscillator
environments, the random families of ``random_environments`` and the true one plus an integrator that v
cannot see, and the true one with a slow mode at −1e-6, a nearly unstable pre-existing network).  Every
retrofit controller written as a file with an appended state at +1 must be judged unstable.  Every retrofit
verdict must be "stable" (Theorem 3.3); every simple-controller verdict
"unstable" must be confirmed by the certified path alone; undecided verdicts are counted (none allowed for
retrofit loops).  The counts are printed (``pytest -s``) so they can be quoted; the rule the verdicts
replace (``stability_up_to_hidden_modes`` / ``stability_from_modal_form``) is evaluated alongside and its
disagreements counted.
"""

import collections
import time
import warnings

import numpy as np
import pytest

from retrofit_control.analysis.cascade import cascade, cascade_verdict
from retrofit_control.analysis.closed_loop import closed_loop, loop_verdict
from retrofit_control.errors import RetrofitError
from retrofit_control.linalg import verdicts as V
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import stability_from_modal_form, stability_up_to_hidden_modes
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from verdict_networks import MODEL_KINDS, environments, model, random_network

SEED = 20261222
N_NETWORKS = 48
DESIGNS_PER_NETWORK = 6
N_RANDOM_ENVIRONMENTS = 30
N_OSCILLATOR_ENVIRONMENTS = 8
SIMPLE_ENVIRONMENTS = 10  # simple-controller loops per design (the first environments)
COMBOS = [(k, m, a) for k in MODEL_KINDS for m in ("hinf", "h2") for a in (0.2, 0.01)]


def _with_hidden_states(K: LTI, eigs) -> LTI:
    """K with extra states x' = λ x that nothing drives or reads (a controller file with an appended state)."""
    k = len(eigs)
    A = np.block([[K.A, np.zeros((K.n_states, k))], [np.zeros((k, K.n_states)), np.diag(eigs)]])
    return LTI(A, np.vstack([K.B, np.zeros((k, K.B.shape[1]))]), np.hstack([K.C, np.zeros((K.C.shape[0], k))]), K.D)


def _old_rule(cas) -> bool:
    """The verdict the three-valued one replaces (evaluate_retrofit before): the cascade's modal form, else Schur."""
    T = cas.t_zd()
    out = stability_from_modal_form(cas.modal_forms[1], T.C)
    return out[0] if out is not None else stability_up_to_hidden_modes(T.A, T.C)[0]


@pytest.mark.slow
def test_verdict_soak():
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(SEED)
    V.reset_statistics()
    c = collections.Counter()
    fam_counts = collections.Counter()
    t0 = time.perf_counter()
    failures = []
    combo = 0
    for _ in range(N_NETWORKS):
        net = random_network(rng)
        c["networks"] += 1
        c["momentum networks"] += net.momentum
        c["unstable G"] += net.g_unstable
        envs = environments(rng, net, N_RANDOM_ENVIRONMENTS, N_OSCILLATOR_ENVIRONMENTS)
        for fam, _ in envs:
            fam_counts[fam] += 1
        for _ in range(DESIGNS_PER_NETWORK):
            kind, method, alpha = COMBOS[combo % len(COMBOS)]
            combo += 1
            M = model(rng, kind, net.E)
            try:
                K = (design_hinf if method == "hinf" else design_h2)(net.G, M, alpha=alpha)
            except RetrofitError:
                c["designs refused (model not stabilizable)"] += 1
                continue
            c["designs"] += 1
            c[f"designs {method} α={alpha}"] += 1
            big = np.linalg.norm(K.lti.A, 1) >= 3.9e5
            c["designs with ‖A_K‖₁ ≥ 3.9e5"] += big
            R = retrofit_controller(net.G, K, M)
            S = simple_controller(net.G, K)
            # the retrofit controller as a file with an appended state at +1 (and ‖A‖₁ = 2.1e8): refused
            hv = loop_verdict(net.G, envs[0][1], _with_hidden_states(R.lti, [1.0, -2.1e8]))
            c["files with a hidden state at +1"] += 1
            c["  of which unstable"] += hv.status == "unstable"
            for j, (fam, E) in enumerate(envs):
                cas = cascade(net.G, E, R)
                v = cascade_verdict(cas)
                c["retrofit loops"] += 1
                c[f"retrofit {v.status}"] += 1
                c["retrofit loops needing the certified path"] += v.certified
                if v.status != "stable":
                    failures.append((kind, method, alpha, fam, v.reason))
                if big or j < 4:
                    c["retrofit loops checked against the old rule"] += 1
                    c["  of which the old rule called unstable"] += not _old_rule(cas)
                if j < SIMPLE_ENVIRONMENTS:
                    loop = closed_loop(net.G, E, S)
                    s = loop_verdict(net.G, E, S, loop)
                    c["simple loops"] += 1
                    c[f"simple {s.status}"] += 1
                    if s.status == "unstable":
                        cert = V.certified_verdict(loop.A, null_mode=s.null_modes)
                        c["simple unstable confirmed by the certified path"] += cert.status == "unstable"
                        if cert.status != "unstable":
                            failures.append(("simple", kind, method, alpha, fam, s.reason, cert.reason))
    elapsed = time.perf_counter() - t0
    stats = V.certified_statistics()
    print(f"\nverdict soak (seed {SEED}, {elapsed:.0f} s):")
    for k, n in c.items():
        print(f"  {k:<52}{n:>8}")
    print("  environments per family:", dict(fam_counts))
    print(f"  certified path: {stats['certified']} runs of {stats['fast'] + stats['certified']} verdict steps, "
          f"{stats['certified_seconds']:.1f} s, {stats['undecided']} undecided")
    assert not failures, failures[:5]
    assert c["retrofit loops"] >= 10_000
    assert c["retrofit stable"] == c["retrofit loops"]
    assert c["simple unstable"] == c["simple unstable confirmed by the certified path"] > 0
    assert c["unstable G"] > 0 and 0 < c["momentum networks"] < c["networks"]
    assert fam_counts["hidden integrator"] > 0 and fam_counts["oscillator"] > 0 and fam_counts["slow -1e-6"] > 0
    assert c["  of which unstable"] == c["files with a hidden state at +1"]
