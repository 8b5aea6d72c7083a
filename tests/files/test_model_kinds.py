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


# ------------------------------------------------------------- kind = "dc_matched" and kind = "grounded"
# (order 2 of the four-oscillator chain cuts between nearly equal Hankel singular values: warned, reported)
@pytest.mark.filterwarnings("ignore::retrofit_control.errors.TruncationWarning")
def test_dc_matched_kind_is_the_singular_perturbation_model(tmp_path):
    from case_files import small_network
    from retrofit_control.envmodels.reduction import dc_matched_reduction

    case = load_case(small_case(tmp_path, 'kind = "dc_matched"\norder = 2', 'method = "h2"'))
    ref = dc_matched_reduction(small_network().environment, 2).model
    assert case.model_kind == "dc_matched" and case.model.order == 2 and case.model.info == {}
    for k in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(case.model.model, k), getattr(ref, k))


@pytest.mark.filterwarnings("ignore::retrofit_control.errors.TruncationWarning")
def test_grounded_kind_records_the_correction(tmp_path):
    from case_files import small_network
    from retrofit_control.envmodels.reduction import GROUNDED_MARGIN, grounded_reduction
    from retrofit_control.linalg.verdicts import judge
    from retrofit_control.model.interconnect import plus_subsystem

    net = small_network()
    tables = (('kind = "grounded"\norder = 2', GROUNDED_MARGIN), ('kind = "grounded"\norder = 2\nmargin = 0.05', 0.05))
    for table, margin in tables:
        case = load_case(small_case(tmp_path, table, 'method = "h2"'))
        ref = grounded_reduction(net.environment, 2, net.subsystem, margin=margin)
        np.testing.assert_array_equal(case.model.model.D, ref.model.D)
        info = case.model.info["grounded"]
        assert info["margin"] == margin and info["correction"] == ref.correction.tolist()
        assert info["correction_norm"] == pytest.approx(np.linalg.norm(ref.correction))
        assert len(info["moved_modes"]) == 1 and abs(info["moved_modes"][0][0]) < 1e-8
        v = judge(plus_subsystem(case.subsystem, case.model.model).A)
        assert v.stable and -margin * 1.00001 <= v.max_real <= -margin
        assert info["plus_abscissa_upper"] < 0


@pytest.mark.parametrize(
    "table, words",
    [
        ('kind = "dc_matched"', r'\[model\] order is missing: kind = "dc_matched" needs an order from 0 to 4'),
        ('kind = "grounded"', r'\[model\] order is missing: kind = "grounded" needs an order from 0 to 4'),
        ('kind = "dc_matched"\norder = 5', r"\[model\] order = 5 exceeds the environment's 4 states"),
        ('kind = "grounded"\norder = 9', r"\[model\] order = 9 exceeds the environment's 4 states"),
        ('kind = "dc_matched"\norder = -1', r"\[model\] order"),
        ('kind = "grounded"\norder = 2\nmargin = 0', r"\[model\] margin"),
        ('kind = "grounded"\norder = 2\nmargin = "fast"', r"\[model\] margin"),
        ('kind = "grounded"\norder = 2\nmargin = 1e9', r"\[model\] margin"),
        ('kind = "dc_matched"\norder = 2\nmargin = 0.1', r"unknown key \[model\] margin for kind = 'dc_matched'"),
        # a margin no static correction reaches: the message names the mode and the best margin
        ('kind = "grounded"\norder = 2\nmargin = 5.0',
         r"\[model\] margin = 5\.0: .*mode λ = .* cannot be moved to −5 .*choose margin ≤ 0\.\d+"),
    ],
)  # fmt: skip
def test_reduction_kinds_refuse_bad_tables(tmp_path, table, words):
    from retrofit_control.errors import ConfigError

    with pytest.raises(ConfigError, match=words):
        load_case(small_case(tmp_path, table, 'method = "h2"'))


@pytest.mark.parametrize("kind", ["dc_matched", "grounded"])
def test_reduction_kinds_need_a_stable_environment(tmp_path, kind):
    """A pre-existing network stabilized by an unstable Ḡ is admissible, but has no DC-matched model."""
    from case_files import environment_arrays, subsystem_arrays
    from retrofit_control.errors import ConfigError
    from strategies import make_case

    rng = np.random.default_rng(0)
    c = None
    while c is None or np.max(np.linalg.eigvals(c.env.A).real) < 0:
        c = make_case(rng, env_kind="stabilizer", model_kind="zero")
    np.savez(tmp_path / "subsystem.npz", **subsystem_arrays(c.G))
    np.savez(tmp_path / "environment.npz", **environment_arrays(c.env))
    (tmp_path / "case.toml").write_text(
        '[subsystem]\nfile = "subsystem.npz"\n[environment]\nfile = "environment.npz"\n'
        f'[model]\nkind = "{kind}"\norder = 1\n[module_controller]\nmethod = "h2"\n'
    )
    with pytest.raises(ConfigError, match=rf"\[model\] kind = '{kind}' needs a stable \[environment\].*balanced_truncation"):
        load_case(tmp_path / "case.toml")
    with pytest.raises(ConfigError, match=r"no \[environment\] table"):
        load_case(small_case(tmp_path, f'kind = "{kind}"\norder = 1', 'method = "h2"', env=False))
