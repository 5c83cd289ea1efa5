"""Every public name of every module has a docstring, and every parameter is documented.

The parameter check parses each docstring with numpydoc's ``docscrape`` (as python-control's
``docstrings_test`` does): for every function in a module's ``__all__`` defined in that module,
and every public method of every class in ``__all__``, each parameter of the signature (except
``self``/``cls``, ``*args``/``**kwargs`` and private ``_name`` parameters) must appear in the
``Parameters`` or ``Other Parameters`` section, and no documented parameter may be absent from
the signature.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from numpydoc.docscrape import FunctionDoc

import mascot

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(mascot.__path__, "mascot.")
    if not m.name.endswith("__main__")
)

# Modules whose parameter documentation is still to be written: empty, every module is
# checked. Only the parameter check skips the names listed here.
PENDING_MODULES: frozenset[str] = frozenset()


@pytest.mark.parametrize("name", MODULES)
def test_public_names_are_documented(name):
    mod = importlib.import_module(name)
    assert (mod.__doc__ or "").strip(), f"{name} has no module docstring"
    missing = []
    for attr in getattr(mod, "__all__", ()):
        obj = getattr(mod, attr)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            if not (inspect.getdoc(obj) or "").strip():
                missing.append(attr)
    assert not missing, f"{name}: undocumented public names {missing}"


def _public_callables(mod: Any) -> Iterator[tuple[str, Callable[..., Any]]]:
    """The functions of ``mod.__all__`` defined in ``mod`` and the public methods of its classes.

    Parameters
    ----------
    mod : module
        The imported module.

    Yields
    ------
    tuple of (str, callable)
        The qualified name and the plain function (unwrapped from ``staticmethod``,
        ``classmethod`` and ``property``).
    """
    for attr in getattr(mod, "__all__", ()):
        obj = getattr(mod, attr, None)
        if inspect.isfunction(obj) and obj.__module__ == mod.__name__:
            yield attr, obj
        elif inspect.isclass(obj) and obj.__module__ == mod.__name__:
            # a dataclass field's default (e.g. ``feasible: Callable = lambda task: True``) is
            # an attribute documented in the class's Attributes section, not a method
            fields = (
                {f.name for f in dataclasses.fields(obj)} if dataclasses.is_dataclass(obj) else ()
            )
            for meth_name, member in vars(obj).items():
                if meth_name.startswith("_") or meth_name in fields:
                    continue
                if isinstance(member, staticmethod | classmethod):
                    member = member.__func__
                elif isinstance(member, property):
                    member = member.fget
                # pydantic sets e.g. ``model_post_init`` on the class: not mascot's to document
                if inspect.isfunction(member) and member.__module__ == mod.__name__:
                    yield f"{attr}.{meth_name}", member


def _signature_names(fn: Callable[..., Any]) -> tuple[list[str], set[str]]:
    """The parameters that must be documented, and every name that may be.

    Parameters
    ----------
    fn : callable
        The plain function.

    Returns
    -------
    required : list of str
        The parameters other than ``self``/``cls``, ``*args``/``**kwargs`` and ``_private``.
    allowed : set of str
        Every parameter name of the signature (a documented ``**kwargs`` is allowed).
    """
    params = inspect.signature(fn).parameters.values()
    required = [
        p.name
        for p in params
        if p.name not in ("self", "cls")
        and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        and not p.name.startswith("_")
    ]
    return required, {p.name for p in params}


def _documented_names(fn: Callable[..., Any]) -> set[str]:
    """The parameter names of the numpy-style ``Parameters`` and ``Other Parameters`` sections.

    Parameters
    ----------
    fn : callable
        The plain function.

    Returns
    -------
    set of str
        The names, with ``a, b : float`` counted as two and leading ``*`` stripped.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = FunctionDoc(fn)
    names = set()
    for section in ("Parameters", "Other Parameters"):
        for param in doc[section]:
            for n in param.name.replace(" ", "").split(","):
                if n:
                    names.add(n.lstrip("*"))
    return names


def _parameter_problems(qualname: str, fn: Callable[..., Any]) -> list[str]:
    """What is wrong with the parameter documentation of ``fn`` (nothing: ``[]``).

    Parameters
    ----------
    qualname
        The name used in the messages.
    fn
        The plain function.

    Returns
    -------
    list of str
        One line for the undocumented parameters, one for documented names not in the
        signature.
    """
    required, allowed = _signature_names(fn)
    documented = _documented_names(fn)
    missing = [p for p in required if p not in documented]
    extra = sorted(documented - allowed)
    problems = []
    if missing:
        problems.append(f"{qualname}: undocumented parameters {missing}")
    if extra:
        problems.append(f"{qualname}: documents parameters not in the signature {extra}")
    return problems


CHECKED = [name for name in MODULES if name not in PENDING_MODULES]


@pytest.mark.parametrize("name", CHECKED)
def test_parameters_are_documented(name):
    mod = importlib.import_module(name)
    problems = []
    for qualname, fn in _public_callables(mod):
        problems += _parameter_problems(f"{name}.{qualname}", fn)
    assert not problems, "\n".join(problems)


def test_pending_modules_exist():
    """A stale name in PENDING_MODULES would silently skip nothing: each must be a module."""
    assert PENDING_MODULES <= set(MODULES), sorted(PENDING_MODULES - set(MODULES))


def _documented_ok(a, b, *args, c=1, _private=None, **kwargs):
    """A fixture.

    Parameters
    ----------
    a, b
        Two names on one line.
    **kwargs
        Documented, though it need not be.

    Other Parameters
    ----------------
    c
        In the other section.
    """


def _undocumented(a, b):
    """A fixture that forgets ``b`` and documents a name it does not take.

    Parameters
    ----------
    a
        Documented.
    gone
        Not in the signature.
    """


def _no_section(self, x):
    """A fixture without a Parameters section."""


def test_the_parameter_check_can_fail():
    """The judge itself: it passes a complete docstring and names what is wrong otherwise."""
    assert _parameter_problems("ok", _documented_ok) == []
    assert _parameter_problems("bad", _undocumented) == [
        "bad: undocumented parameters ['b']",
        "bad: documents parameters not in the signature ['gone']",
    ]
    assert _parameter_problems("none", _no_section) == ["none: undocumented parameters ['x']"]
