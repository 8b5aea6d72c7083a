"""Regenerate the matrix files of this example: three operators (west, east, north) of the study's grid at k_c = 4.

Run from anywhere:  .venv/bin/python examples/operators/make_case.py
(case.toml is kept in the repository as written).
"""

from pathlib import Path

import numpy as np

from retrofit_control.model.multi_oscillators import operators_network

HERE = Path(__file__).resolve().parent


def main(kc: float = 4.0) -> None:
    net = operators_network(kc, 3)
    for name, G in zip(net.names, net.subsystems):
        np.savez(HERE / f"{name}.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    R = net.rest
    np.savez(HERE / "rest.npz", A=R.A, B=R.B, C=R.C, D=R.D)
    print(f"wrote {', '.join(net.names)} ({net.subsystems[0].n} states each) and rest.npz ({R.n_states} states)")


if __name__ == "__main__":
    main()
