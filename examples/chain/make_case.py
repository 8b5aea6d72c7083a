"""Regenerate the .npz files of this example: a chain of 10 masses, the first two (or one) the subsystem.

Run from anywhere:  .venv/bin/python examples/chain/make_case.py
(case.toml and one_mass.toml are kept in the repository as written).
"""

from pathlib import Path

import numpy as np

from retrofit_control.model.oscillators import chain_network

HERE = Path(__file__).resolve().parent


def main() -> None:
    for masses, suffix in ((2, ""), (1, "_1")):
        net = chain_network(10, masses)
        G, E = net.subsystem, net.environment
        np.savez(HERE / f"subsystem{suffix}.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
        np.savez(HERE / f"environment{suffix}.npz", A=E.A, B=E.B, C=E.C, D=E.D)
        print(f"wrote subsystem{suffix}.npz ({G.n} states) and environment{suffix}.npz ({E.n_states} states)")


if __name__ == "__main__":
    main()
