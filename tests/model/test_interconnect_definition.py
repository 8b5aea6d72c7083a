"""check_admissible cites the paper's admissibility definition as the documentation does: Definition 2.1
(its state-space form is Definition 3.1; there is no Definition 3.2 in the paper)."""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest

import retrofit_control as rc
from case_files import small_network
from retrofit_control.errors import InadmissibleEnvironmentError
from retrofit_control.model import interconnect

ROOT = Path(__file__).resolve().parents[2]


def test_check_admissible_cites_definition_2_1_like_the_docs():
    docs = [inspect.getdoc(rc.check_admissible), inspect.getdoc(interconnect.Admissibility),
            inspect.getdoc(InadmissibleEnvironmentError), interconnect.__doc__]
    for doc in docs:
        assert "Definition 2.1" in doc and "Definition 3.2" not in doc, doc
    assert "(`check_admissible`, Definition 2.1)" in (ROOT / "docs" / "guide" / "verdicts.md").read_text(encoding="utf-8")


def test_the_refusal_cites_definition_2_1():
    net = small_network()
    G = net.subsystem
    E = rc.Environment.static(100.0 * np.ones((G.dims.v, G.dims.w)))  # v = +100 w: a strong positive feedback
    with pytest.raises(InadmissibleEnvironmentError, match=r"Definition 2\.1") as e:
        rc.check_admissible(G, E)
    assert "Definition 3.2" not in str(e.value)
