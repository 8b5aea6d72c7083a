"""Fixtures shared by the synthesis tests: the paper network at k_c = 4."""

import pytest

from retrofit_control.model.oscillators import paper_network


@pytest.fixture(scope="module")
def net():
    return paper_network(4.0)
