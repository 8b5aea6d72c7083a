"""linalg.checks.moved_names: the PEP 562 hook of split modules (their old paths keep the names they defined)."""

import pytest

from retrofit_control.linalg import modal
from retrofit_control.linalg.checks import moved_names


def test_a_moved_name_is_the_new_module_s_object_and_others_are_attribute_errors():
    hook = moved_names("old.place", {"modal_hinf_norm": "retrofit_control.linalg.modal_norm"})
    from retrofit_control.linalg import modal_norm

    assert hook("modal_hinf_norm") is modal_norm.modal_hinf_norm
    with pytest.raises(AttributeError, match="module 'old.place' has no attribute 'nothing'"):
        hook("nothing")


def test_the_split_modules_use_it():
    with pytest.raises(AttributeError, match="module 'retrofit_control.linalg.modal' has no attribute 'nothing'"):
        modal.nothing  # noqa: B018
