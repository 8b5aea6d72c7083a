"""LTI (linalg/lti.py): series connection and signal names."""

import pytest

from retrofit_control.linalg.lti import LTI, series


def test_lti_series_signal_names():
    first = LTI([[-1.0]], [[1.0]], [[2.0]], [[0.5]], inputs=("a",), outputs=("b",))
    second = LTI([[-3.0]], [[1.0]], [[1.0]], [[1.0]], inputs=("b",), outputs=("c",))
    s = series(first, second)
    w = 0.4
    assert s.freqresp(w)[0, 0] == pytest.approx(second.freqresp(w)[0, 0] * first.freqresp(w)[0, 0])
    assert s.inputs == ("a",) and s.outputs == ("c",)
