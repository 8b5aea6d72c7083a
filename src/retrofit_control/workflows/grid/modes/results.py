"""The results of ``retrofit grid modes``: the judge's tables as they are (``timing`` is added by the runner)."""

from __future__ import annotations

from retrofit_control.workflows.grid.modes.config import ModesConfig


def results(config: ModesConfig, value: dict) -> dict:
    """The study's results: the tables of :func:`~retrofit_control.workflows.grid.modes.judge.judge_modes`.

    Parameters
    ----------
    config : ModesConfig
        The study's configuration.
    value : dict
        The judge's result.

    Returns
    -------
    dict
        A copy of ``value`` (JSON-ready).
    """
    return dict(value)


__all__ = ["results"]
