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

Jordan chains at 0 (issue 23, class 1): every momentum-conserving network is also made exactly
momentum-conserving and given a chain of 1, 2 or 3 integrators that v cannot see (:func:`jordan_case`: a
Jordan block at 0 of size 2–4), its data rounded to nearest or pushed 4 ulps either way, triangular or in a
dense realization.  Its pre-existing network (``check_admissible``), retrofit loops and simple-controller
loops are judged by the library and by the exact judge (:func:`exact_verdict`, rational arithmetic: the
minimal polynomial, rank A and rank A²); no verdict may be "stable" where the exact judge says otherwise.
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
from retrofit_control.model.interconnect import check_admissible, loop_matrices
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from verdict_networks import (
    MODEL_KINDS,
    environments,
    exact_preexisting,
    exact_simple_loop,
    exact_verdict,
    jordan_case,
    model,
    random_network,
)

SEED = 20261222
N_NETWORKS = 48
DESIGNS_PER_NETWORK = 6
N_RANDOM_ENVIRONMENTS = 30
N_OSCILLATOR_ENVIRONMENTS = 8
SIMPLE_ENVIRONMENTS = 10  # simple-controller loops per design (the first environments)
COMBOS = [(k, m, a) for k in MODEL_KINDS for m in ("hinf", "h2") for a in (0.2, 0.01)]
#: (integrators, ulps pushed, dense realization) of the Jordan-chain environments of each momentum network.
JORDAN = [(1, -4, False), (1, 0, False), (1, 4, False), (2, -4, False), (2, 4, False), (3, -4, False), (3, 4, False),
          (1, 0, True), (2, 0, True)]
JORDAN_RETROFIT_DESIGNS = 2  # retrofit loops per Jordan environment (the first designs of the network)
JORDAN_SIMPLE_DESIGNS = 1  # simple-controller loops per Jordan environment (each judged exactly too)


def _with_hidden_states(K: LTI, eigs) -> LTI:
    """K with extra states x' = λ x that nothing drives or reads (a controller file with an appended state)."""
    k = len(eigs)
    A = np.block([[K.A, np.zeros((K.n_states, k))], [np.zeros((k, K.n_states)), np.diag(eigs)]])
    return LTI(A, np.vstack([K.B, np.zeros((k, K.B.shape[1]))]), np.hstack([K.C, np.zeros((K.C.shape[0], k))]), K.D)


def _residue_sign(jc) -> int:
    """The sign of the common angle's eigenvalue in the pre-existing network the library forms (its double
    matrix read exactly, the integrators left out): +1 when rounding pushed it into the right half plane, −1
    into the left, 0 when it is exactly 0."""
    import flint

    A = loop_matrices(jc.G, jc.E)[: -jc.length, : -jc.length]  # triangular: the integrators are the last states
    poly = flint.fmpq_mat(A.shape[0], A.shape[1], [flint.fmpq(*float(a).as_integer_ratio()) for a in A.ravel()]).charpoly()
    coeffs = [poly[i] for i in range(poly.degree() + 1)]
    if coeffs[0] == 0:
        return 0
    with flint.ctx.workprec(256):
        roots = flint.fmpq_poly(coeffs).numer().complex_roots()
    z = min((r for r, _ in roots), key=lambda r: float(abs(r).mid()))
    return 1 if z.real > 0 else -1 if z.real < 0 else 0


def _jordan_loops(c, jordan, failures, net, designs, rng):
    """Judge the Jordan-chain environments of one network and its loops; count against the exact judge."""
    for length, push, dense in JORDAN:
        jc = jordan_case(rng, net, length, push, dense=dense)
        c["jordan networks"] += 1
        if not dense:
            sign = _residue_sign(jc)
            c[f"jordan networks with the common angle's residue {'+' if sign > 0 else '-' if sign < 0 else '0'}"] += 1
        A, Cz = exact_preexisting(jc.Gx, jc.Ex)
        ex, size, _ = exact_verdict(A, Cz)
        assert ex == "unstable" and size == 1 + length, (jc.label, ex, size)
        lib = check_admissible(jc.G, jc.E, raise_error=False).verdict.status
        jordan["pre-existing network (check_admissible)"][(ex, lib)] += 1
        if lib == "stable":
            failures.append(("jordan network", jc.label))
        for j, (K, M) in enumerate(designs):
            if j < JORDAN_RETROFIT_DESIGNS:
                v = cascade_verdict(cascade(jc.G, jc.E, retrofit_controller(jc.G, K, M))).status
                jordan["retrofit loops"][(ex, v)] += 1  # the cascade's spectrum holds the pre-existing network's
                if v == "stable":
                    failures.append(("jordan retrofit", jc.label))
            if j < JORDAN_SIMPLE_DESIGNS:
                S = simple_controller(jc.G, K)
                s = loop_verdict(jc.G, jc.E, S).status
                exs, _, _ = exact_verdict(*exact_simple_loop(jc.Gx, jc.Ex, S.lti))
                jordan["simple loops"][(exs, s)] += 1
                if s == "stable" and exs != "stable":
                    failures.append(("jordan simple", jc.label, exs))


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
    jordan = collections.defaultdict(collections.Counter)
    jrng = np.random.default_rng(SEED + 1)  # its own stream: the other counts stay those of the seed
    combo = 0
    for _ in range(N_NETWORKS):
        net = random_network(rng)
        c["networks"] += 1
        c["momentum networks"] += net.momentum
        c["unstable G"] += net.g_unstable
        envs = environments(rng, net, N_RANDOM_ENVIRONMENTS, N_OSCILLATOR_ENVIRONMENTS)
        for fam, _ in envs:
            fam_counts[fam] += 1
        designs = []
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
            designs.append((K, M))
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
        if net.momentum and designs:
            _jordan_loops(c, jordan, failures, net, designs, jrng)
    elapsed = time.perf_counter() - t0
    stats = V.certified_statistics()
    print(f"\nverdict soak (seed {SEED}, {elapsed:.0f} s):")
    for k, n in c.items():
        print(f"  {k:<52}{n:>8}")
    print("  environments per family:", dict(fam_counts))
    print(f"  certified path: {stats['certified']} runs of {stats['fast'] + stats['certified']} verdict steps, "
          f"{stats['certified_seconds']:.1f} s, {stats['undecided']} undecided")
    print("  Jordan chains at 0 (exact judge → library: stable / unstable / undecided):")
    for what, counts in jordan.items():
        for ex in ("stable", "unstable", "undecided"):
            row = [counts[(ex, lib)] for lib in ("stable", "unstable", "undecided")]
            if any(row):
                print(f"    {what:<42} exact {ex:<9} → {row[0]:>5} / {row[1]:>5} / {row[2]:>5}")
    assert not failures, failures[:5]
    assert c["retrofit loops"] >= 10_000
    assert c["retrofit stable"] == c["retrofit loops"]
    assert c["simple unstable"] == c["simple unstable confirmed by the certified path"] > 0
    assert c["unstable G"] > 0 and 0 < c["momentum networks"] < c["networks"]
    assert fam_counts["hidden integrator"] > 0 and fam_counts["oscillator"] > 0 and fam_counts["slow -1e-6"] > 0
    assert c["  of which unstable"] == c["files with a hidden state at +1"]
    assert c["jordan networks"] >= 200
    assert c["jordan networks with the common angle's residue +"] > 0
    assert c["jordan networks with the common angle's residue -"] > 0
    assert not any(counts[(ex, "stable")] for counts in jordan.values() for ex in ("unstable", "undecided"))
