"""What the reproduction sweep computes: the paper's grids and model names, and :class:`SweepConfig`.

The grids of Sections 2.3 and 4 (k_c, α, the environment models of Figs. 7 and 8, the regularization
sensitivity and steady-state tables, the impulse responses of Figs. 4 and 9) as constants, and
:class:`SweepConfig`, the set of them one run of :func:`retrofit_control.workflows.reproduce.run_experiments`
uses (the full sweep or ``--quick``).

Model names: ``"none"``, ``"static"``, ``"bt<n>"`` (balanced truncation of order n), ``"dc<n>"``
(DC-matched singular-perturbation reduction of order n); see
:func:`retrofit_control.workflows.reproduce.judge.build_model`.
"""

from __future__ import annotations

from dataclasses import dataclass

from retrofit_control.defaults import ALPHA, ALPHA_SMALL, EPS_N
from retrofit_control.model.oscillators import PAPER_SUBSYSTEM_EDGES
from retrofit_control.model.topologies import parse_environment, parse_subsystem_edges, validate_subsystem_edges

#: The paper's four model families of Fig. 8 (columns).
PAPER_MODELS = ("none", "static", "bt2", "bt8")
#: Extra models of the full sweep.
EXTRA_MODELS = ("bt4", "dc8")
#: Models of the modeling-error figure (Fig. 7): orders 0, 2, 4, 8 and the DC-matched ones.
ERROR_MODELS = ("static", "bt2", "bt4", "bt8", "dc2", "dc8")
#: Full k_c grid: 0.5, 1.0, …, 10.
FULL_KC = tuple(0.5 * k for k in range(1, 21))
QUICK_KC = (1.0, 4.0, 10.0)
#: The paper's two control weights α of eq. (Jalp): Fig. 8 (a) and (b).
ALPHAS = (ALPHA, ALPHA_SMALL)
SENSITIVITY_EPS = (1e-4, 1e-3, 1e-2, 1e-1)
SENSITIVITY_KC = (1.0, 4.0, 10.0)
DC_MODELS = ("bt2", "dc2", "bt8", "dc8")
DC_KC = (1.0, 4.0, 10.0)
#: The steady-state (ω = 0) analysis is at the small α of Fig. 8 (b).
DC_ALPHA = ALPHA_SMALL
#: Impulse responses: Fig. 4 (no model, k_c = 1, 4, 10) and Fig. 9 (k_c = 10, static / bt2 / bt8), α = 0.2.
FIG4_KC = (1.0, 4.0, 10.0)
FIG9_MODELS = ("static", "bt2", "bt8")
RESPONSE_ALPHA = ALPHA
#: Time grid (start, stop, samples) of the impulse responses.
RESPONSE_T = (0.0, 20.0, 1001)
#: Values of :attr:`SweepConfig.identification`.
IDENTIFICATION_MODES = ("full", "quick", None)


@dataclass(frozen=True)
class SweepConfig:
    """What :func:`retrofit_control.workflows.reproduce.run_experiments` computes.

    Attributes
    ----------
    kcs : tuple of float
        Coupling constants k_c of the performance and modeling-error sweeps.
    alphas : tuple of float
        Control weights α of eq. (Jalp).
    models : tuple of str
        Environment models of the performance sweep.
    error_models : tuple of str
        Models of the modeling-error table.
    eps : float
        Regularization ε_n = ε_x of the main designs.
    sensitivity_eps, sensitivity_kc : tuple of float
        The regularization sensitivity table.
    dc_models, dc_kc : tuple
        The steady-state (ω = 0) analysis, at α = 0.01.
    responses : bool
        Compute the impulse responses of Figs. 4 and 9.
    identification : {"full", "quick", None}
        The identification study: its full grid, its quick grid, or none.
    subsystem_edges : tuple of (int, int) or str
        The subsystem's internal edges on nodes 1..6, as pairs or an edge string ``"1-2,2-3,…"`` (default:
        the reconstruction's topology A, :data:`~retrofit_control.model.oscillators.PAPER_SUBSYSTEM_EDGES`);
        normalized on creation to sorted pairs.
    environment : str
        Environment family: ``"grid"`` (default) or ``"geometric-<seed>"``
        (:mod:`retrofit_control.model.topologies`).
    """

    kcs: tuple = FULL_KC
    alphas: tuple = ALPHAS
    models: tuple = PAPER_MODELS + EXTRA_MODELS
    error_models: tuple = ERROR_MODELS
    eps: float = EPS_N
    sensitivity_eps: tuple = SENSITIVITY_EPS
    sensitivity_kc: tuple = SENSITIVITY_KC
    dc_models: tuple = DC_MODELS
    dc_kc: tuple = DC_KC
    responses: bool = True
    identification: str | None = "full"
    subsystem_edges: tuple = PAPER_SUBSYSTEM_EDGES
    environment: str = "grid"

    def __post_init__(self) -> None:
        if self.identification not in IDENTIFICATION_MODES:
            raise ValueError(f"identification must be one of {IDENTIFICATION_MODES}, got {self.identification!r}")
        edges = self.subsystem_edges
        edges = parse_subsystem_edges(edges) if isinstance(edges, str) else validate_subsystem_edges(edges)
        object.__setattr__(self, "subsystem_edges", edges)
        parse_environment(self.environment)

    @property
    def network(self) -> dict:
        """Keywords of :func:`~retrofit_control.model.oscillators.paper_network` for this run's network."""
        return {"subsystem_edges": self.subsystem_edges, "environment": self.environment}

    @classmethod
    def quick(cls, **changes) -> SweepConfig:
        """``--quick``: k_c ∈ {1, 4, 10}, both α, the four paper models, the quick identification study
        (every table and figure kept).

        Parameters
        ----------
        **changes
            Other fields (e.g. ``subsystem_edges``).
        """
        return cls(**{"kcs": QUICK_KC, "models": PAPER_MODELS, "identification": "quick", **changes})


__all__ = [
    "ALPHAS",
    "DC_ALPHA",
    "ERROR_MODELS",
    "EXTRA_MODELS",
    "FIG4_KC",
    "FIG9_MODELS",
    "FULL_KC",
    "PAPER_MODELS",
    "QUICK_KC",
    "RESPONSE_ALPHA",
    "RESPONSE_T",
    "SweepConfig",
]
