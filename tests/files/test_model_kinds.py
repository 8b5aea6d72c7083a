"""The registry of environment-model kinds of case files (files/model_kinds.py)."""

from __future__ import annotations

import numpy as np
import pytest

from case_files import small_case
from retrofit_control.files.case import load_case


def test_model_kind_registry_extension(tmp_path):
    """A colleague's model kind plugs in through MODEL_KINDS without touching the parser."""
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.model_kinds import MODEL_KINDS, BuiltModel, ModelKind, register_model_kind
    from retrofit_control.model.systems import Environment

    def build(ctx):
        d = ctx.subsystem.dims
        gain = ctx.table.get("gain", 1.0)
        return BuiltModel(Environment.static(-gain * np.ones((d.v, d.w))), 0)

    register_model_kind(ModelKind("test_gain", ("gain",), build, "a test kind"))
    try:
        case = load_case(small_case(tmp_path, 'kind = "test_gain"\ngain = 2.0', 'method = "h2"'))
        np.testing.assert_array_equal(case.model.model.D, [[-2.0]])
        with pytest.raises(ConfigError, match=r"\[model\] order"):
            load_case(small_case(tmp_path, 'kind = "test_gain"\norder = 1', 'method = "h2"'))
    finally:
        del MODEL_KINDS["test_gain"]
