"""Defaults of the design parameters, in one place.

The library functions, the case-file reader and the studies take their defaults from here, so a default
is changed in one line.
"""

#: Control weight α of eq. (Jalp): the paper's Section 2.3 and Fig. 8 (a1)–(a4).
ALPHA = 0.2
#: The paper's second control weight, Fig. 8 (b1)–(b4).
ALPHA_SMALL = 0.01
#: Regularization ε_n (measurement noise on (ŷ, ŵ)) and ε_x (state penalty) of the module-controller
#: synthesis: both 1e-3; the sensitivity table of ``retrofit reproduce`` shows their effect.
EPS_N = 1e-3
EPS_X = 1e-3
#: Relative gap at which the H∞ γ iteration stops.
GAP = 1e-3
#: Relative back-off of the H∞ design from a stiff optimum (:data:`BACKOFF_STIFFNESS`): K̂ is synthesized at
#: γ = (1 + GAMMA_MARGIN) × the smallest norm of the γ iteration.  Near the optimum the central controller's
#: state matrix blows up (I − γ⁻²XY nearly singular).  Measured at α = 0.01 (``benchmarks/hinf_conditioning.py``):
#: at the optimum ‖A_K‖₁ reaches 4.6e6 on the paper's network with unstable random models and 8.4e6 on 40
#: random problems; backed off by 1e-2, 1.5e5 and 2.6e5.  A margin of 1e-3 left 1.9e6 (random problems);
#: 3e-2 gains only 1.5× over 1e-2.  γ and J_α rise by ≤ 1 %.  0 designs at the optimum.
GAMMA_MARGIN = 1e-2
#: The back-off applies only when the optimal K̂ is stiff: ‖A_K‖₁ / max(1, ‖A⁺‖₁) (balanced) above this.
#: Measured: the paper's 160 sweep designs have at most 136 (median 57) and backing them off would raise the
#: true ‖T_zd‖∞ by up to 2.7× at α = 0.01 (γ̌⁺: the central controller at a larger γ rejects the model error
#: worse at low frequency); on 60 random α = 0.01 problems (median 9e3) the 29 above 1e4 back off for ≤ 2 %
#: in ‖T_zd‖∞ (median 0.8 %; with a threshold of 1e3, 50 back off for up to 13 %).
BACKOFF_STIFFNESS = 1e4

#: Usable ranges (inclusive) of the numeric parameters, checked by the case-file reader, the command line
#: and the library functions alike; a value outside is refused with a message naming the key and the
#: range, so that no synthesis or identification ever receives a value it cannot handle (a subnormal α
#: made SLICOT SB10FD spin for minutes).  Real ranges: α, ε_n, ε_x beyond them make the regularized plant
#: singular or let the regularization dominate J_α in double precision; a γ gap below 1e-9 is finer than
#: the certified norm (1e-10 relative); ``rcond``/``sv_rtol`` below 1e-15 are below rounding.  Integer
#: ranges bound the size (and time) of a job: ``max_order``/``order`` and ``horizon``/``arx_order`` of an
#: identification, the number of random ``environments`` of ``retrofit check`` (about 10 ms each on the
#: examples), the ``seed`` (a NumPy seed, stored in JSON).
RANGES: dict[str, tuple[float, float]] = {
    "alpha": (1e-6, 1e6),
    "eps_n": (1e-8, 1e3),
    "eps_x": (1e-8, 1e3),
    "gap": (1e-9, 0.5),
    "gamma_margin": (0.0, 1.0),
    "rcond": (1e-15, 0.5),
    "sv_rtol": (1e-15, 0.5),
    "order": (1, 500),
    "max_order": (1, 500),
    "horizon": (1, 1000),
    "arx_order": (1, 1000),
    "environments": (0, 10_000),
    "seed": (0, 2**63 - 1),
    "dt": (1e-12, 1e12),
    "holdout": (0.0, 0.9),
}
#: ``--jobs`` may ask for at most this many worker processes per CPU core (or -1: one per core).
JOBS_PER_CORE = 4
