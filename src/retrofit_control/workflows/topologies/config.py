"""The configuration of the topology study (``retrofit topologies``): its options and the claims it judges.

:class:`TopologiesConfig` is checked when it is built (before any work); the claim groups
(:data:`STUDY_CLAIMS`, :data:`ENVIRONMENT_CLAIMS`, :data:`THEOREM_CLAIMS`) number the claims as the claims
table of ``retrofit reproduce`` does (:data:`~retrofit_control.workflows.reproduce.claims.PAPER_CLAIM_IDS`, Section 2.3
and Section 4 of the paper).
"""

from __future__ import annotations

from dataclasses import dataclass

from retrofit_control.defaults import EPS_N
from retrofit_control.model.oscillators import PAPER_SUBSYSTEM_EDGES
from retrofit_control.model.topologies import edges_string, parse_environment, validate_subsystem_edges
from retrofit_control.workflows.reproduce.claims import PAPER_CLAIM_IDS

#: The topology-dependent claims (3–7 and 11 of the claims table).
STUDY_CLAIMS = (
    "simple_unstable_fig4",
    "simple_unstable_most",
    "bt2_comparable_below_4",
    "bt8_comparable_all",
    "retrofit_better_than_none",
    "zcheck_grows_with_kc",
)
#: Claims that depend on the environment only (8–10, Fig. 7) and the theorems' claims (1, 2).
ENVIRONMENT_CLAIMS = ("bt8_error_30pct", "error_decreases_with_order", "error_increases_with_kc")
THEOREM_CLAIMS = ("retrofit_stable", "bounds")
#: The regularizations ε_n = ε_x of the robustness check.
ROBUST_EPS = (1e-4, 1e-2)
#: The environment families of the full study (the first is the primary one) and of ``--quick``.
ENVIRONMENTS = ("grid", "geometric-0")
QUICK_ENVIRONMENTS = ("grid", "geometric-0", "geometric-1")
#: Topology A, the reconstruction's guess.
TOPOLOGY_A = edges_string(validate_subsystem_edges(PAPER_SUBSYSTEM_EDGES))


def claim_number(claim_id: str) -> int:
    """The number of a claim in the claims table (1-based, as in ``retrofit reproduce``'s report).

    Parameters
    ----------
    claim_id : str
        One of :data:`~retrofit_control.workflows.reproduce.claims.PAPER_CLAIM_IDS`.
    """
    return PAPER_CLAIM_IDS.index(claim_id) + 1


@dataclass(frozen=True)
class TopologiesConfig:
    """What :func:`~retrofit_control.workflows.topologies.run_topology_study` computes.

    Attributes
    ----------
    sample : int or None
        ``None``: every connected graph on 1..6; otherwise a seeded sample of this many (topology A is
        always added).
    seed : int
        Seed of the graph sample and of the sample of first-pass failures.
    environments : tuple of str
        Environment families (:func:`~retrofit_control.model.topologies.parse_environment`); the first is
        the primary one (the candidate is chosen on it).
    eps : float
        Regularization ε_n = ε_x of the study (that of ``retrofit reproduce``).
    robust_eps : tuple of float
        The other regularizations of the robustness check.
    unconditional : int
        Per environment, graphs that fail the first pass but get the full claims anyway (seeded), to
        estimate each claim's share over all graphs.
    robust_top : int
        The best candidates whose full claims are re-judged at each of ``robust_eps``.
    max_secondary : int or None
        In every environment but the primary one, at most this many first-pass survivors (a seeded sample,
        plus the primary's best candidates) get the full claims; ``None``: all.
    chunk : int
        Graphs per first-pass task (fewer, larger tasks for the worker processes).
    """

    sample: int | None = None
    seed: int = 0
    environments: tuple = ENVIRONMENTS
    eps: float = EPS_N
    robust_eps: tuple = ROBUST_EPS
    unconditional: int = 40
    robust_top: int = 10
    max_secondary: int | None = 100
    chunk: int = 40

    def __post_init__(self) -> None:
        for env in self.environments:
            parse_environment(env)
        if not self.environments:
            raise ValueError("environments is empty; give at least one environment family (e.g. grid)")

    @classmethod
    def quick(cls) -> TopologiesConfig:
        """``--quick``: a seeded sample of 150 graphs, the grid and two geometric environments."""
        return cls(
            sample=150, environments=QUICK_ENVIRONMENTS, unconditional=8, robust_top=3, max_secondary=None, chunk=10
        )


__all__ = [
    "ENVIRONMENTS",
    "ENVIRONMENT_CLAIMS",
    "QUICK_ENVIRONMENTS",
    "ROBUST_EPS",
    "STUDY_CLAIMS",
    "THEOREM_CLAIMS",
    "TOPOLOGY_A",
    "TopologiesConfig",
    "claim_number",
]
