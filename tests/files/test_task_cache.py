"""The task cache (files/task_cache.py): content keys, atomic entries, refusals of foreign folders."""

import os
import pickle
import subprocess
import sys
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.errors import OutputFileError, TaskCacheWarning
from retrofit_control.files.task_cache import MARKER, TaskCache, canonical_bytes, check_cache_dir, task_key

# JSON-like task arguments with NumPy arrays, tuples and sets: what the studies' tasks are made of
_leaf = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=False), st.text(max_size=6),
    st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=4).map(np.array),
)
_task = st.recursive(
    _leaf,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.tuples(inner, inner), st.dictionaries(st.text(max_size=4), inner, max_size=3),
        st.frozensets(st.text(max_size=4), max_size=3),
    ),
    max_leaves=8,
)


def _f(task):
    return task


def _g(task):
    return task


def _equal(a, b):
    """Deep equality that also compares NumPy arrays (values, dtype and shape) and types."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    if isinstance(a, dict):
        return list(a) == list(b) and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    return a == b


@settings(max_examples=60, deadline=None)
@given(_task)
def test_a_hit_returns_the_stored_object(tmp_path_factory, task):
    cache = TaskCache(tmp_path_factory.mktemp("c") / "cache")
    key = task_key(_f, task)
    assert cache.get(key) == (False, None)
    cache.put(key, _f, task)
    hit, value = cache.get(key)
    assert hit and _equal(value, task)
    assert (cache.directory / MARKER).is_file()


@settings(max_examples=100, deadline=None)
@given(_task, _task)
def test_different_arguments_have_different_keys(a, b):
    if not _equal(a, b):  # (equal values may still differ in bytes: 0.0 and -0.0 are encoded apart)
        assert canonical_bytes(a) != canonical_bytes(b)
        assert task_key(_f, a) != task_key(_f, b)
    assert task_key(_f, a) == task_key(_f, pickle.loads(pickle.dumps(a)))  # a copy has the same key


def test_function_version_and_dict_order_are_part_of_the_key():
    task = {"alpha": 0.2, "kc": 4.0}
    assert task_key(_f, task) != task_key(_g, task)
    assert task_key(_f, task) != task_key(_f, task, version="0.0.0")
    assert task_key(_f, task) != task_key(_f, {"kc": 4.0, "alpha": 0.2})  # a task may depend on the order
    assert task_key(_f, task) != task_key(_f, {"alpha": 0.2, "kc": np.nextafter(4.0, 5.0)})  # one ulp apart
    assert task_key(_f, np.zeros(3)) != task_key(_f, np.zeros(3, dtype=np.float32))
    assert task_key(_f, np.zeros((2, 3))) != task_key(_f, np.zeros((3, 2)))


def test_a_set_has_the_same_key_in_every_process():
    code = ("from retrofit_control.files.task_cache import task_key; "
            "print(task_key(print, {'s': frozenset({'grid', 'geometric-0', 'geometric-1', 'ring'})}))")
    keys = {
        subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONHASHSEED": seed}, capture_output=True,
                       text=True, check=True).stdout.strip()
        for seed in ("1", "2")
    }
    assert len(keys) == 1


@pytest.mark.parametrize("damage", ["truncated", "foreign", "garbage"])
def test_a_damaged_entry_is_a_miss_with_a_warning(tmp_path, damage):
    cache = TaskCache(tmp_path / "cache")
    key, other = task_key(_f, 1), task_key(_f, 2)
    cache.put(key, _f, {"x": 1})
    path = cache.directory / key[:2] / f"{key}.pkl"
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:-7])
    elif damage == "foreign":  # a valid entry of another task copied under this name
        cache.put(other, _f, {"x": 2})
        path.write_bytes((cache.directory / other[:2] / f"{other}.pkl").read_bytes())
    else:
        path.write_bytes(b"not a pickle")
    with pytest.warns(TaskCacheWarning, match=key[:2]):
        assert cache.get(key) == (False, None)


def test_cache_folder_checks(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(OutputFileError, match="inside the output"):
        check_cache_dir(out / "cache", outputs=[out])
    with pytest.raises(OutputFileError, match="holds the output"):
        check_cache_dir(tmp_path, outputs=[out])
    data = tmp_path / "inputs" / "data.npz"
    data.parent.mkdir()
    data.write_bytes(b"x")
    with pytest.raises(OutputFileError, match="input"):
        check_cache_dir(data.parent, inputs=[data])
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(OutputFileError, match="not a task cache"):
        TaskCache(foreign)
    assert (foreign / "notes.txt").read_text() == "mine" and len(list(foreign.iterdir())) == 1
    plain = tmp_path / "file"
    plain.write_text("x")
    with pytest.raises(OutputFileError, match="folder"):
        check_cache_dir(plain)
    empty = tmp_path / "empty"
    empty.mkdir()
    cache = TaskCache(empty)
    cache.put(task_key(_f, 0), _f, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert TaskCache(empty).get(task_key(_f, 0)) == (True, 0)  # a cache folder is accepted again


def test_python_control_generated_names_are_not_part_of_the_key():
    control = pytest.importorskip("control")
    a = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    b = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    assert a.name != b.name  # sys[k] and sys[k+1]: a per-process counter
    assert task_key(_f, a) == task_key(_f, b)
    assert task_key(_f, a) != task_key(_f, control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], name="plant"))
    assert task_key(_f, a) != task_key(_f, control.ss([[-2.0]], [[1.0]], [[1.0]], [[0.0]]))
