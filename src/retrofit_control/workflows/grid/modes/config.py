"""The configuration of ``retrofit grid modes``: how many modes, the band, the default design (:class:`ModesConfig`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ConfigError
from retrofit_control.model.power.andes_case import is_andes_case
from retrofit_control.workflows.grid.export import GRID_ALPHA, GRID_ORDER

#: Least damped oscillatory modes listed per loop.
N_MODES = 10
#: Dominant states listed per mode.
TOP_STATES = 3


def check_band(band: Sequence[float] | None) -> tuple[float, float] | None:
    """``--band LOW HIGH`` (Hz) checked: two finite numbers with 0 ≤ LOW < HIGH.

    Parameters
    ----------
    band : sequence of float or None
        The option's values.

    Raises
    ------
    ConfigError
        Not two numbers with 0 ≤ LOW < HIGH.
    """
    if band is None:
        return None
    lo, hi = (float(x) for x in band)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
        raise ConfigError(f"--band {lo:g} {hi:g}: give a frequency band LOW HIGH in Hz with 0 ≤ LOW < HIGH, e.g. 0.1 1")
    return lo, hi


@dataclass(frozen=True)
class ModesConfig:
    """What ``retrofit grid modes`` tabulates, checked when built.

    Parameters
    ----------
    source : str, path-like or object
        ``"ieee68"`` or a folder of grid CSV files (or the grid at its operating point), or a case read by ANDES
        (``CASE.xlsx``, ``CASE.json``, an ``AndesCase``, a loaded ``AndesGrid``).
    generator : int or str
        Bus number of the generator (of an ANDES case: or the machine's idx, ``idx:NAME``).
    controller : RetrofitController, LTI, path-like or None
        The controller to judge, or its file; ``None``: the default grid design's retrofit and simple controllers.
    n_modes : int
        Least damped oscillatory modes listed per loop (1 to 200).
    band_hz : (float, float), optional
        Only modes in this frequency band (Hz).
    order : int
        Order of the balanced truncation of the default design.
    alpha : float
        α of the default design.

    Raises
    ------
    ConfigError
        ``n_modes`` is not an integer from 1 to 200, a bad band, or an ANDES idx with a GUILDA grid.
    """

    source: object = "ieee68"
    generator: int | str = 13
    controller: object = None
    n_modes: int = N_MODES
    band_hz: tuple[float, float] | None = None
    order: int = GRID_ORDER
    alpha: float = GRID_ALPHA

    def __post_init__(self) -> None:
        n = self.n_modes
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= 200:
            raise ConfigError(f"--modes {n!r}: give how many modes to list, an integer from 1 to 200")
        if isinstance(self.generator, str) and not is_andes_case(self.source):
            raise ConfigError(f"--generator {self.generator} (an ANDES idx) needs a case read by ANDES (.raw, .xlsx, "
                              f".json); {self.source} is a GUILDA grid: give the generator's bus number")  # fmt: skip
        object.__setattr__(self, "band_hz", check_band(self.band_hz))


__all__ = ["N_MODES", "TOP_STATES", "ModesConfig", "check_band"]
