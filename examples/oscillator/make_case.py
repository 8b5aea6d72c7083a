"""Regenerate subsystem.npz and environment.npz of this example from the paper's network at k_c = 4.

Run from anywhere:  .venv/bin/python examples/oscillator/make_case.py
(case.toml is kept in the repository as written).
"""

from pathlib import Path

import numpy as np

from retrofit_control.model.oscillators import paper_network

HERE = Path(__file__).resolve().parent


def main(kc: float = 4.0) -> None:
    net = paper_network(kc)
    G, E = net.subsystem, net.environment
    np.savez(HERE / "subsystem.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    np.savez(HERE / "environment.npz", A=E.A, B=E.B, C=E.C, D=E.D)
    print(f"wrote {HERE / 'subsystem.npz'} ({G.n} states) and {HERE / 'environment.npz'} ({E.n_states} states)")


if __name__ == "__main__":
    main()
