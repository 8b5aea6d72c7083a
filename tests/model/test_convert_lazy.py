"""A controller made before python-control is imported (model.convert.ControllerSystem's lazy state) behaves
exactly like one made after (the eager state): the same ``isinstance``, interconnections, responses, attributes,
pickles, copies and ``repr``, whichever use upgrades it first.

Here python-control is imported already, so a lazy twin is made as the constructor makes it when python-control
is not: a plain instance of the package's class, initialized with the same constructor arguments
(:func:`lazy_twin`).  The fresh-process test does it for real: controllers made in a process without
python-control, then python-control imported, then every use compared with controllers made after the import.
"""

from __future__ import annotations

import copy
import json
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from retrofit_control.model import convert
from retrofit_control.model.convert import ControllerSystem
from retrofit_control.synthesis.retrofit import RetrofitController, retrofit_controller, simple_controller
from retrofit_control.synthesis.sampled import SampledController, discretize_controller
from strategies import cases

TESTS = Path(__file__).resolve().parents[1]

#: The use that upgrades the lazy twin first (each takes another path: a forwarded operator, a StateSpace
#: attribute through ``__getattr__``, a python-control function, or none of them before the full comparison).
FIRST_USES = ("mul", "rmul", "add", "radd", "sub", "neg", "call", "getitem", "pow", "truediv", "rtruediv",
              "feedback", "forced_response", "evalfr", "A", "nstates", "dt", "poles", "dir", "isinstance", "pickle",
              "deepcopy", "repr", "lti")


def lazy_twin(K: ControllerSystem) -> ControllerSystem:
    """``K`` made again as :meth:`ControllerSystem.__new__` makes it while python-control is not imported: a plain
    instance of the package's class, initialized with ``K``'s constructor arguments (its pickled fields).

    Parameters
    ----------
    K : ControllerSystem
        An eager controller (a StateSpace subclass instance).

    Returns
    -------
    ControllerSystem
        Not yet upgraded.
    """
    plain = type(K)._plain_class
    obj = object.__new__(plain)
    plain.__init__(obj, **K._fields)
    assert type(obj) is plain and "A" not in vars(obj)
    return obj


def plant_for(K, seed: int):
    """A random proper plant P with K's outputs as inputs and K's inputs as outputs (and K's sample time); ``K``
    is the eager controller."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 4))
    m, p = K.noutputs, K.ninputs
    A = rng.standard_normal((n, n)) - 2 * np.eye(n)
    if K.dt:
        A = 0.3 * A / max(1.0, np.max(np.abs(np.linalg.eigvals(A)), initial=0.0))
    return ct.ss(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), 0.1 * rng.standard_normal((p, m)),
                 K.dt, inputs=K.output_labels, outputs=K.input_labels, name="P")


def use(K, how: str, P):
    """One use of a controller: its result, or the class of the exception it raised (python-control refuses some
    of them for some sizes, e.g. ``K ** 2`` of a non-square K: the lazy controller must refuse them alike)."""
    try:
        return _use(K, how, P)
    except Exception as exc:  # noqa: BLE001 - compared between the two states
        return ("raised", type(exc).__name__)


def _use(K, how: str, P):
    if how == "mul":
        return K * P
    if how == "rmul":
        return P * K
    if how == "add":
        return K + K
    if how == "radd":
        return 2.0 + K
    if how == "sub":
        return K - K
    if how == "neg":
        return -K
    if how == "call":
        return K(0.3 + 1.7j)
    if how == "getitem":
        return K[0, :]
    if how == "pow":
        return K**2
    if how == "truediv":
        return K / 2.0
    if how == "rtruediv":
        return 1.0 / K
    if how == "feedback":
        return ct.feedback(K, P, sign=1)
    if how == "forced_response":
        T = np.arange(8) * (K.dt or 0.05)
        U = np.sin(np.outer(np.arange(1, K.lti.n_inputs + 1), T))
        return ct.forced_response(K, T, U).outputs
    if how == "evalfr":
        return ct.evalfr(K, np.exp(0.2j) if K.dt else 0.4j)
    if how == "A":
        return K.A
    if how == "nstates":
        return K.nstates
    if how == "dt":
        return K.dt
    if how == "poles":
        return np.sort_complex(K.poles())
    if how == "dir":
        return sorted(dir(K))
    if how == "isinstance":
        return [isinstance(K, c) for c in (ct.StateSpace, ct.LTI, ct.InputOutputSystem, ct.NonlinearIOSystem,
                                           ControllerSystem, type(K)._plain_class or type(K), ct.TransferFunction)]
    if how == "pickle":
        return pickle.loads(pickle.dumps(K))
    if how == "deepcopy":
        return copy.deepcopy(K)
    if how == "repr":
        return [repr(K), str(K)]
    if how == "lti":
        return [K.lti.A, K.lti.B, K.lti.C, K.lti.D, K.lti.inputs, K.lti.outputs, K.n_states, K.feedback_sign, K.kind]
    raise AssertionError(how)


def value(x) -> object:
    """``x`` as plain data to compare: a system by its class name, matrices, sizes, sample time and labels."""
    if isinstance(x, ct.StateSpace):
        return {"class": type(x).__name__, "A": x.A, "B": x.B, "C": x.C, "D": x.D, "dt": x.dt,
                "inputs": x.input_labels, "outputs": x.output_labels, "states": x.nstates,
                "repr": repr(x) if isinstance(x, ControllerSystem) else None}
    if isinstance(x, list | tuple):
        return [value(v) for v in x]
    return x


def assert_same(a, b, where: str = "") -> None:
    """Equal to 1e-12 (relative and absolute) for numbers, equal otherwise."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (p, q) in enumerate(zip(a, b)):
            assert_same(p, q, f"{where}[{i}]")
    elif isinstance(a, np.ndarray | complex | float | np.number) and not isinstance(a, bool):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=where)
    else:
        assert a == b, where


def state(K) -> dict:
    """Every instance attribute of an upgraded controller but python-control's generic name (``sys[i]``,
    numbered when the StateSpace is made: at the upgrade for a lazy one)."""
    return {k: value(v) if isinstance(v, ct.StateSpace) else v for k, v in vars(K).items() if k != "name"}


def assert_states_equal(a, b) -> None:
    """The same instance attributes with the same values (the package's own compared by their pickles)."""
    sa, sb = state(a), state(b)
    assert sa.keys() == sb.keys()
    for k in sa:
        if k in ("_lti", "_fields"):
            assert pickle.dumps(sa[k]) == pickle.dumps(sb[k]), k
        elif isinstance(sa[k], np.ndarray):
            assert_same(sa[k], sb[k], k)
        elif callable(sa[k]):  # python-control's per-instance closures (updfcn, outfcn)
            assert sa[k].__qualname__ == sb[k].__qualname__, k
        else:
            assert sa[k] == sb[k], k


def check_twins(lazy, eager, first: str, seed: int) -> None:
    """The lazy controller, upgraded by ``first``, then every use, equals the eager one."""
    P = plant_for(eager, seed)
    assert isinstance(lazy, ct.StateSpace)
    assert_same(value(use(lazy, first, P)), value(use(eager, first, P)), first)
    for how in FIRST_USES:
        assert_same(value(use(lazy, how, P)), value(use(eager, how, P)), how)
    assert type(lazy) is type(eager) and lazy.__class__ is type(lazy)
    assert_states_equal(lazy, eager)
    assert pickle.dumps(lazy) == pickle.dumps(eager)


def controllers_of(case, kind: str):
    """A controller of the package made from a random case: the retrofit, simple, module or sampled one (each
    freshly made: nothing memoized on it yet)."""
    if kind == "module":
        return case.module_controller
    if kind == "simple":
        return simple_controller(case.G, case.module_controller)
    K = retrofit_controller(case.G, case.module_controller, case.model)
    return K if kind == "retrofit" else discretize_controller(K, 0.01, "zoh")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(cases(max_n=4), st.sampled_from(("retrofit", "simple", "module", "sampled")), st.sampled_from(FIRST_USES),
       st.integers(0, 2**31 - 1))
def test_a_lazy_controller_behaves_like_an_eager_one(case, kind, first, seed):
    """Random admissible problems (tests/strategies.py), each controller kind, each first use."""
    assume(case is not None)
    eager = controllers_of(case, kind)
    assert type(eager)._plain_class is not None  # python-control is imported: made eager
    check_twins(lazy_twin(eager), eager, first, seed)


@pytest.fixture(scope="module")
def seeded_cases() -> list:
    from strategies import make_case, random_case_kwargs

    rng, out = np.random.default_rng(11), []
    while len(out) < 4:
        c = make_case(rng, **random_case_kwargs(rng, max_n=4))
        if c is not None:
            out.append(c)
    return out


def test_every_first_use_upgrades_alike(seeded_cases):
    """Each first use of :data:`FIRST_USES` once (the property test draws them at random), the kinds in turn."""
    kinds = ("retrofit", "simple", "module", "sampled")
    for i, first in enumerate(FIRST_USES):
        eager = controllers_of(seeded_cases[i % len(seeded_cases)], kinds[i % len(kinds)])
        check_twins(lazy_twin(eager), eager, first, i)


def test_the_package_s_own_uses_do_not_upgrade():
    """``lti``, ``n_states``, ``repr``, pickling, copying, ``dt`` and ``isinstance`` leave a lazy controller as it
    is (they never need python-control); a StateSpace attribute upgrades it.  The test can fail: it sees the
    upgrade."""
    rng = np.random.default_rng(1)
    case = None
    while case is None:
        from strategies import make_case

        case = make_case(rng)
    K = lazy_twin(retrofit_controller(case.G, case.module_controller, case.model))
    assert isinstance(K, ct.StateSpace) and isinstance(K, RetrofitController) and not isinstance(K, ct.TransferFunction)
    _ = (K.lti, K.n_states, repr(K), str(K), pickle.dumps(K), copy.deepcopy(K), copy.copy(K), K.dt, K.kind,
         K.module_controller, K.stabilization, K.feedback_sign, hasattr(K, "__deepcopy__"), K.to_statespace())
    assert type(K) is RetrofitController and "A" not in vars(K)
    assert K.nstates == K.lti.n_states
    assert type(K) is not RetrofitController and "A" in vars(K)


def test_a_task_with_a_controller_has_one_cache_key(seeded_cases):
    """files.task_cache keys a task by its content: a lazy controller, the same upgraded, and the eager one give
    the same key (their constructor arguments), another controller another key."""
    from retrofit_control.files.task_cache import task_key

    eager = controllers_of(seeded_cases[0], "retrofit")
    lazy = lazy_twin(eager)
    key = task_key(lazy_twin, {"K": lazy})
    assert key == task_key(lazy_twin, {"K": eager})
    _ = lazy.A  # upgraded
    assert task_key(lazy_twin, {"K": lazy}) == key
    assert task_key(lazy_twin, {"K": controllers_of(seeded_cases[1], "retrofit")}) != key


def test_a_sampled_controller_keeps_its_sample_time():
    """SampledController sets ``dt`` after the base constructor: the upgrade sets it again after StateSpace's."""
    rng = np.random.default_rng(2)
    from strategies import make_case

    case = None
    while case is None:
        case = make_case(rng)
    eager = discretize_controller(retrofit_controller(case.G, case.module_controller, case.model), 0.02, "tustin")
    lazy = lazy_twin(eager)
    assert isinstance(lazy, SampledController) and lazy.dt == 0.02 and type(lazy) is SampledController
    assert ct.isdtime(lazy, strict=True) and lazy.dt == eager.dt == 0.02
    check_twins(lazy, eager, "A", 3)


def test_unknown_attributes_are_refused_as_before():
    """A missing attribute raises AttributeError in both states; a missing special name does not upgrade."""
    rng = np.random.default_rng(3)
    from strategies import make_case

    case = None
    while case is None:
        case = make_case(rng)
    eager = retrofit_controller(case.G, case.module_controller, case.model)
    lazy = lazy_twin(eager)
    for K in (lazy, eager):
        with pytest.raises(AttributeError):
            K.__array_interface__  # noqa: B018
    assert type(lazy) is RetrofitController  # a special name is not StateSpace's: no upgrade
    for K in (lazy, eager):
        with pytest.raises(AttributeError, match="no_such_attribute"):
            K.no_such_attribute  # noqa: B018


def test_the_forwarded_special_methods_are_statespace_s():
    """Every special method of control.StateSpace that the package class does not define itself is forwarded by
    the lazy class (or read on the instance, :data:`convert._INSTANCE_DUNDERS`), and the StateSpace subclass
    has StateSpace's own, not the forwarders.  Fails when a python-control release adds one."""
    own = {"__init__", "__repr__", "__str__", "__dict__", "__weakref__", "__doc__", "__module__"}
    dunders = {k for c in ct.StateSpace.__mro__[:-1] for k in vars(c) if k.startswith("__") and k.endswith("__")}
    assert dunders - own == set(convert._FORWARDED) | convert._INSTANCE_DUNDERS
    sub = convert._statespace_class(RetrofitController)
    assert convert._statespace_class(sub) is sub and sub.__mro__[1] is RetrofitController
    for name in convert._FORWARDED:
        assert getattr(sub, name) is getattr(ct.StateSpace, name), name
        assert getattr(RetrofitController, name) is not getattr(ct.StateSpace, name), name


#: Run in a fresh interpreter: controllers made without python-control, then compared after importing it.
FRESH = textwrap.dedent("""
    import copy, json, pickle, sys
    sys.path[:0] = [{tests!r}, {model!r}]
    import numpy as np
    from strategies import make_case, random_case_kwargs
    from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller

    rng = np.random.default_rng({seed})
    made = []
    while len(made) < {count}:
        c = make_case(rng, **random_case_kwargs(rng, max_n=4))
        if c is not None:
            K = retrofit_controller(c.G, c.module_controller, c.model)
            made.append((c, K, simple_controller(c.G, c.module_controller)))
    own = [(repr(K), pickle.dumps(K), copy.deepcopy(K).n_states, K.lti.n_states, K.dt) for _, K, S in made]
    report = {{"lazy": [type(K).__name__ + "/" + type(K).__mro__[1].__name__ for _, K, _ in made],
              "control_before": "control" in sys.modules}}
    import control
    report["isinstance_before_upgrade"] = all(isinstance(K, control.StateSpace) for _, K, _ in made)
    report["upgraded_by_isinstance"] = any("A" in vars(K) for _, K, _ in made)
    from test_convert_lazy import FIRST_USES, check_twins
    for i, (c, K, S) in enumerate(made):
        eager = retrofit_controller(c.G, c.module_controller, c.model)
        assert type(eager)._plain_class is type(K)
        assert pickle.loads(own[i][1]).__class__ is type(eager)
        check_twins(K, eager, FIRST_USES[i % len(FIRST_USES)], i)
        check_twins(S, simple_controller(c.G, c.module_controller), FIRST_USES[-1 - i % len(FIRST_USES)], i)
    report["compared"] = len(made)
    print(json.dumps(report))
""")


@pytest.mark.slow
def test_in_a_fresh_process_without_control():
    """The brief's sequence for real: make K (python-control not imported), import control, then isinstance,
    K * G, feedback, forced_response, evalfr, K.A, K.nstates, pickle, deepcopy, repr, each equal to the
    controller made after the import (1e-12); the package's own uses before the import do not import it."""
    code = FRESH.format(tests=str(TESTS), model=str(TESTS / "model"), seed=7, count=4)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["control_before"] is False
    assert report["lazy"] == ["RetrofitController/ControllerSystem"] * 4  # plain classes, not StateSpace's
    assert report["isinstance_before_upgrade"] is True and report["upgraded_by_isinstance"] is False
    assert report["compared"] == 4
