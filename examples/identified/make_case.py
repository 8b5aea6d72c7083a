"""Regenerate the files of this example: the paper's network at k_c = 4 and a measured record of (w, v).

Run from anywhere:  .venv/bin/python examples/identified/make_case.py
(case.toml is kept in the repository as written).

``data.npz`` is what an operator could record (Assumption 2.2): the pre-existing network, without
controller, excited through the operator's own inputs u and d by unit white noise held over each
sample, w = θ and v (the link forces) at nodes 1, 5, 6 sampled every 0.1 s for 300 s, with Gaussian
measurement noise at 40 dB SNR (seed 1).  ``feedthrough`` is the known stiffness of the operator's own
links (−k_c I, the static model); ``environment.npz`` (the truth) is used only to evaluate the design.
"""

from pathlib import Path

import numpy as np

from retrofit_control.envmodels.identification import generate_data
from retrofit_control.model.oscillators import paper_network

HERE = Path(__file__).resolve().parent


def main(kc: float = 4.0, duration: float = 300.0, dt: float = 0.1, snr_db: float = 40.0, seed: int = 1) -> None:
    net = paper_network(kc)
    G, E = net.subsystem, net.environment
    np.savez(HERE / "subsystem.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    np.savez(HERE / "environment.npz", A=E.A, B=E.B, C=E.C, D=E.D)
    ex = generate_data(net, duration=duration, dt=dt, excite=("u", "d"), snr_db=snr_db, seed=seed)
    np.savez(HERE / "data.npz", w=ex.w, v=ex.v, dt=np.array(ex.dt), feedthrough=E.D)
    print(
        f"wrote {HERE / 'subsystem.npz'} ({G.n} states), {HERE / 'environment.npz'} ({E.n_states} states) and "
        f"{HERE / 'data.npz'} ({ex.w.shape[0]} samples of w {ex.w.shape[1]}, v {ex.v.shape[1]}, dt {ex.dt:g} s)"
    )


if __name__ == "__main__":
    main()
