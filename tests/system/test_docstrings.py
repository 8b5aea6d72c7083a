"""Every public function, method and class of the package documents exactly its parameters (numpydoc), as
python-control's docstrings_test checks its own: no parameter left out, none documented that is not there."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import warnings

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import retrofit_control

#: Modules whose members are not part of the documented API (the console entry point's plumbing).
SKIP_MODULES = ("retrofit_control.cli.__main__",)


def _modules():
    names = ["retrofit_control"] + [
        m.name for m in pkgutil.walk_packages(retrofit_control.__path__, "retrofit_control.") if m.name not in SKIP_MODULES
    ]
    return [importlib.import_module(n) for n in names]


def _documented(doc, section: str) -> list[str]:
    out = []
    for p in doc[section]:
        out += [n.strip() for n in p.name.split(",") if n.strip()]
    return out


def _expected(func) -> list[str]:
    out = []
    for p in inspect.signature(func).parameters.values():
        if p.name in ("self", "cls"):
            continue
        out.append({p.VAR_POSITIONAL: f"*{p.name}", p.VAR_KEYWORD: f"**{p.name}"}.get(p.kind, p.name))
    return out


def _public_callables():
    seen = set()
    for mod in _modules():
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__ or id(obj) in seen:
                continue
            if inspect.isfunction(obj):
                seen.add(id(obj))
                yield f"{mod.__name__}.{name}", obj, "function"
            elif inspect.isclass(obj) and not issubclass(obj, BaseException | Warning):
                seen.add(id(obj))
                yield f"{mod.__name__}.{name}", obj, "class"
                for mname, member in vars(obj).items():
                    if mname.startswith("_"):
                        continue
                    func = member.__func__ if isinstance(member, classmethod | staticmethod) else member
                    if inspect.isfunction(func):
                        yield f"{mod.__name__}.{name}.{mname}", func, "function"


CALLABLES = sorted(_public_callables(), key=lambda c: c[0])


def _problem(qualname: str, obj, kind: str) -> str | None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpydoc warns about unknown sections; the check below is ours
        if kind == "class":
            init = obj.__dict__.get("__init__")
            if init is None and not hasattr(obj, "__dataclass_fields__"):
                return None  # no constructor of its own
            func = init if init is not None else obj.__init__
            doc = ClassDoc(obj, config={"show_class_members": False})
            have = _documented(doc, "Parameters") or _documented(doc, "Attributes")
        else:
            func, doc = obj, FunctionDoc(obj)
            have = _documented(doc, "Parameters")
    want = _expected(func)
    if not inspect.getdoc(obj):
        return f"{qualname}: no docstring"
    if kind == "class" and hasattr(obj, "__dataclass_fields__"):
        # a dataclass documents its fields (the constructor's parameters); extra Attributes may be properties
        missing = [n for n in want if n not in have]
        return f"{qualname}: fields {missing} not documented" if missing else None
    if sorted(have) != sorted(want):
        missing = [n for n in want if n not in have]
        extra = [n for n in have if n not in want]
        return f"{qualname}: parameters not documented {missing}, documented but absent {extra}"
    return None


def test_every_public_callable_documents_exactly_its_parameters():
    problems = [p for p in (_problem(*c) for c in CALLABLES) if p]
    assert not problems, f"{len(problems)} of {len(CALLABLES)} public callables:\n" + "\n".join(problems)


def test_the_check_reads_docstrings():
    """The checker finds a missing and a stale parameter (it is not vacuous)."""

    def f(a, b, *rest, **options):
        """Do.

        Parameters
        ----------
        a, c : int
            Numbers.
        *rest
            More.
        """

    assert _problem("f", f, "function") == "f: parameters not documented ['b', '**options'], documented but absent ['c']"
    assert len(CALLABLES) > 150


@pytest.mark.parametrize("name", sorted(retrofit_control._API))
def test_curated_api_is_documented(name):
    obj = getattr(retrofit_control, name)
    assert inspect.getdoc(obj), name
