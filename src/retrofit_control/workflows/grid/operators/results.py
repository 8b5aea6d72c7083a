"""The results of ``retrofit grid operators``: the judge's dict as it is (``timing`` is added by the runner)."""

from __future__ import annotations

from retrofit_control.workflows.grid.operators.config import OperatorsConfig


def results(config: OperatorsConfig, value: dict) -> dict:
    """The study's results: the dict of :func:`~retrofit_control.workflows.grid.operators.judge.judge_operators`.

    Parameters
    ----------
    config : OperatorsConfig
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
