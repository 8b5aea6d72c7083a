"""Tutorial: a retrofit controller for a 10-mass chain written in python-control.

Run it with ``.venv/bin/python examples/tutorial.py [FOLDER]``; with FOLDER it also saves the Bode plot of
the controller and an impulse response there.  The test suite runs it (tests/system/test_documentation.py).

The steps follow the paper (Ishizaki, Kawaguchi, Sasahara, Imura, *Retrofit Control with Approximate
Environment Modeling*): the subsystem G and its environment Ḡ (Section 2), an approximate model Ḡ_apx,
the module controller K̂ designed for G⁺ = G closed with Ḡ_apx (eq. Jalp), the retrofit controller
K = K̂ ∘ XR (Theorem 3.3), and its performance bounds (Theorem 3.2).
"""

import sys
from pathlib import Path

import control as ct
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import retrofit_control as rc  # noqa: E402


def chain(n, k=1.0, k0=0.5, c=0.2):
    """State matrix of n masses in a row: springs k between neighbours, k0 to the ground, dampers c; x = (θ, θ̇)."""
    L = k * (np.diag([1.0] + [2.0] * (n - 2) + [1.0]) - np.eye(n, k=1) - np.eye(n, k=-1)) + k0 * np.eye(n)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-L, -c * np.eye(n)]])


def main(folder: Path | None = None) -> None:
    # 1. The network in python-control.  Masses 0-2 are ours (G): a disturbance force d on mass 0, control
    #    forces u1, u2 on masses 1 and 2, measured positions th1, th2, performance = the three velocities.
    #    The spring between masses 2 and 3 couples G to the environment (masses 3-9): G sends w = θ2, and
    #    receives the spring force v = θ3 − θ2.
    eye = np.eye(6)
    G_ss = ct.ss(chain(3), eye[:, [5, 3, 4, 5]], eye[[2, 1, 2, 3, 4, 5]], 0, inputs=["v", "d", "u1", "u2"],
                 outputs=["w", "th1", "th2", "om0", "om1", "om2"])
    Ae = chain(7)
    Ae[7, 0] -= 1.0  # the coupling spring also pulls mass 3
    E_ss = ct.ss(Ae, np.eye(14)[:, [7]], np.eye(14)[[0]], -1.0, inputs="w", outputs="v")
    print("1. the network: G has", G_ss.nstates, "states, the environment", E_ss.nstates)

    # 2. Tell the package which signals are which (v, d, u in; w, z, y out).  A bare StateSpace does not
    #    say it, so the functions that take a subsystem ask for this split.
    G = rc.Subsystem.from_statespace(G_ss, inputs={"v": ["v"], "d": ["d"], "u": ["u1", "u2"]},
                                     outputs={"w": ["w"], "y": ["th1", "th2"], "z": ["om0", "om1", "om2"]})
    print("2.", G.dims, "-", rc.check_admissible(G, E_ss).message)

    # 3. Environment models: none, the static part, balanced truncation of order 2.  Any model works,
    #    even a bad or unstable one: stability does not depend on it (Theorem 3.3), performance does.
    models = {"no model": None, "static": rc.static_model(E_ss).model, "order 2": rc.balanced_truncation(E_ss, 2).model}
    print(f"3. no control: ‖T_zd‖∞ = {rc.evaluate_loop(G, E_ss).hinf:.3f}")
    for name, model in models.items():
        khat = rc.design_hinf(G, model, alpha=0.2)               # K̂ for G⁺ = G closed with the model
        K = rc.retrofit_controller(G, khat, model)                # u = +K(y, w, v)
        p = rc.evaluate_retrofit(G, E_ss, K)                      # Theorem 3.2: |γ̌⁺ − γ̂⁺| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺
        simple = rc.evaluate_loop(G, E_ss, rc.simple_controller(G, khat))  # K̂ without the rectifier
        print(f"   {name:9s} retrofit stable {p.stable}, ‖T_zd‖∞ {p.hinf:.3f} (γ̂⁺ {p.gamma_hat:.3f}, "
              f"γ̌⁺ {p.gamma_check:.3f}, bounds hold {p.bounds_hold}); simple controller ‖T_zd‖∞ {simple.hinf:.3f}")
    model = models["order 2"]
    K = rc.retrofit_controller(G, rc.design_hinf(G, model), model)

    # 4. The controller is a labelled control.StateSpace: python-control's functions take it as it is.
    resp = ct.frequency_response(K, [0.1, 1.0, 10.0])
    print(f"4. K: {K.nstates} states, inputs {list(K.input_labels)}, outputs {list(K.output_labels)}; "
          f"|K(j·1)| from th1 to u1: {abs(resp.complex[0, 0, 1]):.3f}")
    ct.bode(K)
    if folder is not None:
        plt.gcf().savefig(folder / "tutorial_bode.png", dpi=200)
    plt.close("all")

    # 5. The sign: u = +K(y, w, v), positive feedback.  Close the loop by signal name with gain +1, or
    #    with ct.feedback(..., sign=1).  The default sign=-1 (as in MATLAB) gives another, unstable loop.
    names = ["om0", "om1", "om2", "th1", "th2", "w", "v"]
    net = ct.interconnect([G_ss, E_ss], inplist=["d", "u1", "u2"], outlist=names, inputs=["d", "u1", "u2"], outputs=names)
    loop = rc.interconnect_controller(net, K, inputs=["d"], outputs=["om0", "om1", "om2"])
    plant = net[["th1", "th2", "w", "v"], ["u1", "u2"]]
    positive, negative = ct.feedback(plant, K, sign=1), ct.feedback(plant, K)
    print(f"5. closed in python-control: ‖T_zd‖∞ = {rc.hinf_norm(loop):.3f}; max Re λ with sign=+1 "
          f"{max(positive.poles().real):.3f}, with sign=-1 {max(negative.poles().real):.1f}")

    # 6. Theorem 3.3 at work: the same controller under other admissible environments.
    others = rc.random_environments(G, 12, seed=0, reference=E_ss)
    stable = sum(rc.evaluate_loop(G, e.environment, K).stable for e in others)
    print(f"6. under {len(others)} random admissible environments the retrofit controller is stable in {stable}")

    # 7. A time response: an impulse in d; z = ẑ + ž (eq. sstzd).
    t = np.linspace(0.0, 30.0, 601)
    r = rc.simulate(G, E_ss, K, t, impulse=0)
    print(f"7. impulse in d: peak |z| {np.abs(r.z).max():.3f}, z = ẑ + ž to {np.abs(r.z - r.zhat - r.zcheck).max():.1e}")
    if folder is not None:
        fig, ax = plt.subplots(figsize=(6.4, 3.2))
        ax.plot(t, r.z)
        ax.set(xlabel="time $t$ [s]", ylabel=r"$\dot\theta$ [rad/s]", title="impulse in d, retrofit control")
        fig.tight_layout()
        fig.savefig(folder / "tutorial_impulse.png", dpi=200)
        plt.close(fig)
    ok = stable == len(others) and rc.evaluate_retrofit(G, E_ss, K).stable
    print("the retrofit controller is stable in every case" if ok else "UNEXPECTED: an unstable loop")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
