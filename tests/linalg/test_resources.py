"""linalg/resources.py: the memory available (including an RLIMIT_AS) and the refusal of jobs that do not fit."""

from __future__ import annotations

import resource
import subprocess
import sys

import pytest

from retrofit_control.errors import ResourceLimitError
from retrofit_control.linalg import resources


def test_available_memory_sees_the_address_space_limit():
    code = "from retrofit_control.linalg.resources import available_memory; print(available_memory())"

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (800 << 20, 800 << 20))

    free = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    capped = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                  preexec_fn=limit).stdout)
    assert 0 < capped < 800 << 20 and capped < free


def test_require_memory_refuses_with_the_estimate(monkeypatch):
    monkeypatch.setattr(resources, "available_memory", lambda: 1e9)
    resources.require_memory(0.5e9, "job", "hint")
    with pytest.raises(ResourceLimitError, match=r"^job needs about 2.0 GB of memory, more than this machine offers "
                                                 r"\(1.0 GB available\); hint$"):
        resources.require_memory(2e9, "job", "hint")
    with pytest.raises(ResourceLimitError):
        resources.require_dense(10_000, "a dense job", factor=10, hint="smaller")


@pytest.mark.parametrize(
    ("n", "text"), [(0, "0 B"), (999, "999 B"), (1500, "1.5 kB"), (2.5e6, "2.5 MB"), (7.2e12, "7.2 TB")]
)
def test_format_bytes(n, text):
    assert resources.format_bytes(n) == text
