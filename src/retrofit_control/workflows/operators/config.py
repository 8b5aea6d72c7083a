"""The configuration of ``retrofit operators``: the grid of study points, the counterexample and the
identification check, checked when it is built (before any work).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.errors import ConfigError

#: Frequencies (rad/s) of the transfer-function identities of claims B and C.
OMEGA = np.geomspace(1e-2, 30.0, 41)
#: Frequencies of the identification figure's spectra.
PLOT_OMEGA = np.geomspace(1e-2, 30.0, 300)
#: Operators on the study's grid (west, east, north, south).
OPERATOR_COUNTS = (2, 3, 4)
#: Model specifications of a study point besides ``"bt<k>"`` and ``"dc<k>"`` (as
#: :func:`~retrofit_control.workflows.operators.design.operator_model`).
POINT_MODELS = ("none", "static", "exact", "identified")


def _check_model(spec: object, where: str) -> None:
    ok = isinstance(spec, str) and (spec in POINT_MODELS or any(
        spec.startswith(p) and spec[len(p):].isdigit() and int(spec[len(p):]) > 0 for p in ("bt", "dc")))
    if not ok:
        raise ConfigError(f"{where}: unknown model {spec!r}; use one of {', '.join(POINT_MODELS)}, 'bt<k>' or 'dc<k>'")


def _check_network(n: object, kc: object, alpha: object, where: str) -> None:
    if n not in OPERATOR_COUNTS or isinstance(n, bool):
        raise ConfigError(f"{where}: n_operators = {n!r}; the study's grid has 2, 3 or 4 operators")
    for name, x in (("k_c", kc), ("alpha", alpha)):
        if isinstance(x, bool) or not isinstance(x, int | float) or not (math.isfinite(x) and x > 0):
            raise ConfigError(f"{where}: {name} = {x!r}; give a positive finite number")


@dataclass(frozen=True)
class OperatorsConfig:
    """The grid of the study.

    Attributes
    ----------
    points : tuple of (n_operators, k_c, α, model)
        The study points (model: an :func:`~retrofit_control.workflows.operators.design.operator_model` spec).
    rows, cols : int
        The grid of the rest of the network.
    exact : tuple (n_operators, k_c, α)
        The network of the exact-model counterexample.
    identification : dict
        Settings of :func:`~retrofit_control.workflows.operators.experiments.identification_check`.
    quick : bool
        The quick grid (``--quick``).

    Raises
    ------
    ConfigError
        A point, the exact case or the grid out of range (checked on construction).
    """

    points: tuple
    rows: int = 6
    cols: int = 7
    exact: tuple = (4, 4.0, 0.2)
    identification: dict = field(default_factory=dict)
    quick: bool = False

    def __post_init__(self) -> None:
        for name in ("rows", "cols"):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, int) or x < 3:
                raise ConfigError(f"OperatorsConfig: {name} = {x!r}; the grid needs an integer of at least 3 (three "
                                  "links per side)")
        for k, p in enumerate(self.points):
            if not isinstance(p, tuple | list) or len(p) != 4:
                raise ConfigError(f"OperatorsConfig: points[{k}] = {p!r}; give (n_operators, k_c, alpha, model)")
            _check_network(p[0], p[1], p[2], f"OperatorsConfig: points[{k}]")
            _check_model(p[3], f"OperatorsConfig: points[{k}]")
        if not isinstance(self.exact, tuple | list) or len(self.exact) != 3:
            raise ConfigError(f"OperatorsConfig: exact = {self.exact!r}; give (n_operators, k_c, alpha)")
        _check_network(*self.exact, "OperatorsConfig: exact")
        if not isinstance(self.identification, dict):
            raise ConfigError(f"OperatorsConfig: identification = {self.identification!r}; give a dict of settings")

    @classmethod
    def full(cls) -> OperatorsConfig:
        """N ∈ {2, 3, 4} × k_c ∈ {1, 4, 10} × α ∈ {0.2, 0.01} × models {none, static, bt2, bt8}: 72 points."""
        pts = tuple((n, kc, a, m) for n in (2, 3, 4) for kc in (1.0, 4.0, 10.0) for a in (0.2, 0.01)
                    for m in ("none", "static", "bt2", "bt8"))
        return cls(points=pts, identification={"durations": (300.0, 1000.0), "ambient": (0.0, 0.5, 1.0), "seeds": (1, 2)})

    @classmethod
    def quick_config(cls) -> OperatorsConfig:
        """Four points: N = 4 and N = 3 at k_c = 4 with 8-state models (α = 0.2, 0.01), N = 3 static, N = 2 none."""
        pts = ((4, 4.0, 0.2, "bt8"), (3, 4.0, 0.01, "bt8"), (3, 10.0, 0.2, "static"), (2, 1.0, 0.2, "none"))
        return cls(points=pts, identification={"durations": (300.0,), "ambient": (0.0, 0.5), "seeds": (1, 2)}, quick=True)

    def tasks(self) -> list[dict]:
        """The point tasks of :func:`~retrofit_control.workflows.operators.point.operators_point`."""
        return [{"n_operators": n, "kc": kc, "alpha": a, "model": m, "rows": self.rows, "cols": self.cols}
                for n, kc, a, m in self.points]

    def settings(self) -> dict:
        """The configuration as written to ``results.json`` (``settings``, without the tolerance and ω)."""
        return {"quick": self.quick, "rows": self.rows, "cols": self.cols, "points": [list(p) for p in self.points],
                "exact": list(self.exact), "identification": dict(self.identification)}


__all__ = ["OMEGA", "OPERATOR_COUNTS", "OperatorsConfig", "PLOT_OMEGA", "POINT_MODELS"]
