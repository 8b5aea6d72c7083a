"""The configuration of ``retrofit grid operators``: the owners' buses, their model, α (:class:`OperatorsConfig`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from retrofit_control.errors import ConfigError
from retrofit_control.model.power.andes_case import is_andes_case
from retrofit_control.workflows.grid.export import GRID_ALPHA

#: Least damped oscillatory modes listed per loop.
N_MODES = 5


def parse_generators(text: str | Sequence[int | str]) -> tuple[int | str, ...]:
    """``--generators 13,14,15,16`` as keys: at least two distinct ones, each a positive bus number or, for a case
    read by ANDES, a machine's ANDES idx written ``idx:NAME`` (e.g. ``idx:GENROU_2``, where a bus holds two machines;
    :func:`~retrofit_control.model.power.andes_split.resolve_generator`).

    Parameters
    ----------
    text : str or sequence of int or str
        Comma-separated keys, or the keys.

    Returns
    -------
    tuple of int or str
        Bus numbers as int, ``idx:NAME`` keys as given.

    Raises
    ------
    ConfigError
        Not at least two distinct keys, or a key that is neither a positive integer nor ``idx:NAME``.
    """
    parts = [p.strip() for p in text.split(",")] if isinstance(text, str) else list(text)
    keys: list[int | str] = []
    for p in parts:
        if isinstance(p, str) and p.startswith("idx:") and p[4:].strip():
            keys.append(f"idx:{p[4:].strip()}")
            continue
        try:
            keys.append(int(p))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"--generators {text!r}: give bus numbers separated by commas, e.g. 13,14,15,16 (of a "
                              "case read by ANDES also machines' idx, e.g. 1,idx:GENROU_2)") from exc  # fmt: skip
    buses = tuple(keys)
    if len(buses) < 2 or len(set(buses)) != len(buses) or min((b for b in buses if isinstance(b, int)), default=1) < 1:
        raise ConfigError(f"--generators {text!r}: give at least two different bus numbers, e.g. 13,14,15,16")
    return buses


@dataclass(frozen=True)
class OperatorsConfig:
    """What ``retrofit grid operators`` runs, checked when built.

    Parameters
    ----------
    source : str, path-like or object
        ``"ieee68"``, a folder of grid CSV files, or the grid at its operating point; or a case read by ANDES
        (``CASE.xlsx``, ``CASE.json``, an ``AndesCase`` naming ``CASE.raw`` and its ``.dyr``, a loaded ``AndesGrid``).
    generators : sequence of int or str
        Bus numbers of the owners' generators, at least two (``"13,14"`` is parsed); of an ANDES case also
        ``idx:NAME`` (:func:`parse_generators`).
    model : str
        Each owner's model of their own environment (``"bt<k>"``, ``"dc<k>"``, ``"static"``, ``"none"``,
        ``"exact"``).
    alpha : float
        Control weight of eq. (Jalp).
    method : {"hinf", "h2"}
        Synthesis of the module controllers.
    n_modes : int
        Least damped oscillatory modes listed per loop.
    n1 : bool
        Run the N−1 stage for the set of owners (:mod:`~retrofit_control.workflows.grid.operators.n1`).
    outages : sequence of int or str, optional
        Only these outages in the N−1 stage: branch indices or labels ``"17-36"`` (of a case read by ANDES: the
        branches' idx or the buses of their ends, :func:`~.andes_n1.andes_outage_keys`; default every branch).

    Raises
    ------
    ConfigError
        Not at least two distinct positive bus numbers (or ``idx:NAME`` keys of an ANDES case).
    """

    source: object = "ieee68"
    generators: Sequence[int] | str = (13, 14, 15, 16)
    model: str = "bt8"
    alpha: float = GRID_ALPHA
    method: str = "hinf"
    n_modes: int = N_MODES
    n1: bool = True
    outages: Sequence[int | str] | None = None

    def __post_init__(self) -> None:
        named = [g for g in parse_generators(self.generators) if isinstance(g, str)]
        if named and not is_andes_case(self.source):  # an ANDES idx names a machine of a case read by ANDES only
            raise ConfigError(f"--generators {named[0]} (an ANDES idx) needs a case read by ANDES (.raw, .xlsx, "
                              f".json); {self.source} is a GUILDA grid: give the generators' bus numbers")  # fmt: skip
        object.__setattr__(self, "generators", parse_generators(self.generators))
        if self.outages is not None:  # the N−1 stage's outages, checked against the grid by the plan
            one = isinstance(self.outages, int | str)
            object.__setattr__(self, "outages", (self.outages,) if one else tuple(self.outages))


__all__ = ["N_MODES", "OperatorsConfig", "parse_generators"]
