"""The help of the verbs that design and read controllers states the sign: u = +K(y, w, v)."""

from __future__ import annotations

import pytest

from retrofit_control import cli


@pytest.mark.parametrize("verb", ["design", "check"])
def test_help_states_the_positive_sign(verb, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main([verb, "--help"])
    assert e.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the description anywhere
    assert "u = +K(y, w, v)" in text
    assert "u = K(y, w, v)" not in text
