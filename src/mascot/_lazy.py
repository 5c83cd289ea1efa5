"""Names of a package imported on first access (PEP 562), for ``mascot``,
``mascot.control`` and ``mascot.sim``: importing the package then costs only what the
caller uses.

Each such package writes its public names once, in its table ``_LAZY`` (name -> the
submodule that defines it), from which its ``__all__``, ``__getattr__`` (through
:func:`load_lazy`) and ``__dir__`` follow; its ``if TYPE_CHECKING:`` imports, in the
``from .m import X as X`` form that re-exports ``X``, say the same for type checkers, and
tests/test_control_docs.py checks that they agree with the table."""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:
    from collections.abc import Mapping, MutableMapping

__all__ = ["load_lazy"]


def load_lazy(
    package: str, table: Mapping[str, str], namespace: MutableMapping[str, object], name: str
) -> object:
    """The public ``name`` of ``package``, imported from its submodule on first access and
    kept in ``namespace`` (so later accesses skip the package's ``__getattr__``).

    Parameters
    ----------
    package
        The package's ``__name__``.
    table
        Public name -> the submodule (relative to ``package``) that defines it.
    namespace
        The package's ``globals()``.
    name
        The name asked for.

    Raises
    ------
    AttributeError
        If ``name`` is not in ``table``.
    """
    module = table.get(name)
    if module is None:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", package), name)
    namespace[name] = value
    return value
