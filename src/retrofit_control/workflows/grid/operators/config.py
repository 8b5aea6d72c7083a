"""The configuration of ``retrofit grid operators``: the owners' buses, their model, α (:class:`OperatorsConfig`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.grid.export import GRID_ALPHA

#: Least damped oscillatory modes listed per loop.
N_MODES = 5


def parse_generators(text: str | Sequence[int]) -> tuple[int, ...]:
    """``--generators 13,14,15,16`` as bus numbers: at least two, distinct positive integers.

    Parameters
    ----------
    text : str or sequence of int
        Comma-separated bus numbers, or the numbers.

    Raises
    ------
    ConfigError
        Not at least two distinct positive integers.
    """
    parts = [p.strip() for p in text.split(",")] if isinstance(text, str) else list(text)
    try:
        buses = tuple(int(p) for p in parts)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"--generators {text!r}: give bus numbers separated by commas, e.g. 13,14,15,16") from exc
    if len(buses) < 2 or len(set(buses)) != len(buses) or min(buses) < 1:
        raise ConfigError(f"--generators {text!r}: give at least two different bus numbers, e.g. 13,14,15,16")
    return buses


@dataclass(frozen=True)
class OperatorsConfig:
    """What ``retrofit grid operators`` runs, checked when built.

    Parameters
    ----------
    source : str, path-like or PowerSystem
        ``"ieee68"``, a folder of grid CSV files, or the grid at its operating point.
    generators : sequence of int or str
        Bus numbers of the owners' generators (at least two; ``"13,14"`` is parsed).
    model : str
        Each owner's model of their own environment (``"bt<k>"``, ``"dc<k>"``, ``"static"``, ``"none"``,
        ``"exact"``).
    alpha : float
        Control weight of eq. (Jalp).
    method : {"hinf", "h2"}
        Synthesis of the module controllers.
    n_modes : int
        Least damped oscillatory modes listed per loop.

    Raises
    ------
    ConfigError
        Not at least two distinct positive bus numbers.
    """

    source: object = "ieee68"
    generators: Sequence[int] | str = (13, 14, 15, 16)
    model: str = "bt8"
    alpha: float = GRID_ALPHA
    method: str = "hinf"
    n_modes: int = N_MODES

    def __post_init__(self) -> None:
        object.__setattr__(self, "generators", parse_generators(self.generators))


__all__ = ["N_MODES", "OperatorsConfig", "parse_generators"]
