"""A cache on disk of what Spot said about each formula, so a repeated ``mascot plan`` (or
run, or verify) of the same tasks does not import Spot at all.

Every answer the scenario's checks and the planner need from Spot is a pure function of
its arguments and of the Spot installed: the translated automaton of a formula
(:func:`~mascot.spot_adapter.translate`, Section II-A, a fresh-process translation, so
it depends on the formula and the options only), a formula's propositions, whether it
uses ``X``, its Manna-Pnueli class, and whether a region name needs quotes. They are kept
in one JSON file, ``$XDG_CACHE_HOME/mascot/spot-cache.json`` (``~/.cache/mascot/...``
when the variable is unset or not an absolute path), keyed by the query and stamped with
Spot's installation (the path, size and modification time of its package file, read
without importing it). ``MASCOT_NO_CACHE=1`` turns the cache off.

The file is read through :mod:`mascot.safe_input` (bounded, strict JSON) and every entry is
checked before use (types, and the automaton's own range checks): a missing, corrupt,
foreign or stale file, or a bad entry, is ignored and Spot answers instead; nothing here
raises. New answers are written once, at exit, atomically (a temporary file in the same
directory renamed over the old one), at most :data:`MAX_ENTRIES` of them (the oldest go
first).
"""

from __future__ import annotations

import atexit
import json
import logging
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..automaton import Automaton

__all__ = ["bypass", "cache_path", "get_automaton", "put_automaton", "get_fact", "put_fact"]

log = logging.getLogger(__name__)

FORMAT = "mascot-spot-cache"
VERSION = 1
MAX_BYTES = 16 * 1024 * 1024
"""The largest cache file read; a larger one is ignored (and replaced at exit)."""
MAX_ENTRIES = 4096
"""Entries kept; beyond this the oldest are dropped when the file is written."""


def cache_path() -> Path | None:
    """The cache file, or ``None`` when ``MASCOT_NO_CACHE`` is set (to anything but ``0``)."""
    if os.environ.get("MASCOT_NO_CACHE", "0") not in ("", "0"):
        return None
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if base and os.path.isabs(base) else Path.home() / ".cache"
    return root / "mascot" / "spot-cache.json"


def _spot_stamp() -> str | None:
    """Spot's installation as a string (path, size, mtime of its package file), or None."""
    import importlib.util  # noqa: PLC0415

    try:
        spec = importlib.util.find_spec("spot")
        if spec is None or not spec.origin:
            return None
        st = os.stat(spec.origin)
    except (ImportError, OSError, ValueError):
        return None
    return f"{spec.origin}|{st.st_size}|{st.st_mtime_ns}"


class _Store:
    """The entries of the cache file, loaded on first use and written at exit if changed."""

    def __init__(self) -> None:
        self.loaded = False
        self.path: Path | None = None
        self.stamp: str | None = None
        self.entries: dict[str, Any] = {}
        self.dirty = False

    def load(self) -> bool:
        """Read the file once; False when the cache is off or Spot is not installed."""
        if not self.loaded:
            self.loaded = True
            self.path = cache_path()
            self.stamp = _spot_stamp() if self.path is not None else None
            if self.path is not None and self.stamp is not None:
                self.entries = _read(self.path, self.stamp)
        return self.path is not None and self.stamp is not None

    def get(self, key: str) -> Any:
        return self.entries.get(key) if not _BYPASS and self.load() else None

    def put(self, key: str, value: Any) -> None:
        if _BYPASS or not self.load():
            return
        if not self.dirty:
            atexit.register(self.save)
        self.entries.pop(key, None)
        self.entries[key] = value
        while len(self.entries) > MAX_ENTRIES:  # a long-lived process stays bounded too
            del self.entries[next(iter(self.entries))]
        self.dirty = True

    def drop(self, key: str) -> None:
        if self.entries.pop(key, None) is not None and not self.dirty:
            atexit.register(self.save)
            self.dirty = True

    def save(self) -> None:
        """Write the entries atomically; a failure is logged, never raised."""
        if not self.dirty or self.path is None:
            return
        self.dirty = False
        items = dict(list(self.entries.items())[-MAX_ENTRIES:])
        doc = {"format": FORMAT, "version": VERSION, "spot": self.stamp, "entries": items}
        try:
            _write_atomic(self.path, json.dumps(doc, separators=(",", ":")).encode())
        except OSError as err:
            log.debug("spot cache %s not written: %s", self.path, err)


def _read(path: Path, stamp: str) -> dict[str, Any]:
    """The entries of the file at ``path`` if it is this format, version and Spot, else {}."""
    from ..safe_input import InputError, parse_json, read_bytes  # noqa: PLC0415

    try:
        doc = parse_json(read_bytes(path, MAX_BYTES))
    except FileNotFoundError:
        return {}
    except (InputError, OSError, ValueError, RecursionError) as err:
        log.debug("spot cache %s ignored: %s", path, err)
        return {}
    if (
        not isinstance(doc, dict)
        or doc.get("format") != FORMAT
        or doc.get("version") != VERSION
        or doc.get("spot") != stamp
        or not isinstance(doc.get("entries"), dict)
    ):
        log.debug("spot cache %s ignored: another format, version or Spot", path)
        return {}
    return dict(doc["entries"])


def _write_atomic(path: Path, data: bytes) -> None:
    """``data`` into ``path`` by a temporary file in the same directory and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


_STORE = _Store()
_BYPASS = False


@contextmanager
def bypass() -> Iterator[None]:
    """Within the block Spot answers every query and nothing is cached (the planning
    benchmark times Spot's translation, as the baseline's planner pays for its own)."""
    global _BYPASS
    old, _BYPASS = _BYPASS, True
    try:
        yield
    finally:
        _BYPASS = old


def _reset() -> None:
    """Forget what was loaded (tests point the cache elsewhere and start again)."""
    global _STORE
    _STORE = _Store()


def _is_int_list(v: Any) -> bool:
    return isinstance(v, list) and all(type(x) is int for x in v)


def _key(kind: str, *parts: Any) -> str:
    # The formula (free text) is the last part, so the key is unambiguous.
    return "|".join((kind, *map(str, parts)))


def get_automaton(formula: str, deterministic: bool, level: str) -> Automaton | None:
    """The cached translation of ``formula`` with these options, or ``None``.

    Parameters
    ----------
    formula
        LTL in Spot syntax, as given to :func:`~mascot.spot_adapter.translate`.
    deterministic, level
        The translation's options.
    """
    if _BYPASS:
        return None
    key = _key("translate", int(deterministic), level, formula)
    e = _STORE.get(key)
    if e is None:
        return None
    try:
        props, initial, accepting, succ = e["props"], e["initial"], e["accepting"], e["succ"]
        ok = (
            isinstance(props, list)
            and all(isinstance(p, str) for p in props)
            and _is_int_list(initial)
            and _is_int_list(accepting)
            and isinstance(succ, list)
            and all(isinstance(row, list) and all(_is_int_list(t) for t in row) for row in succ)
        )
        if not ok:
            raise ValueError("malformed entry")
        return Automaton(
            formula=formula,
            props=tuple(props),
            initial=tuple(initial),
            accepting=frozenset(accepting),
            succ=tuple(tuple(tuple(t) for t in row) for row in succ),
        )
    except (KeyError, TypeError, ValueError) as err:
        log.debug("spot cache entry %s ignored: %s", key, err)
        _STORE.drop(key)
        return None


def put_automaton(aut: Automaton, deterministic: bool, level: str) -> None:
    """Remember ``aut``, the translation of ``aut.formula`` with these options.

    Parameters
    ----------
    aut
        Spot's translation.
    deterministic, level
        Its options.
    """
    if _BYPASS:
        return
    _STORE.put(
        _key("translate", int(deterministic), level, aut.formula),
        {
            "props": list(aut.props),
            "initial": list(aut.initial),
            "accepting": sorted(aut.accepting),
            "succ": [[list(t) for t in row] for row in aut.succ],
        },
    )


def get_fact(kind: str, text: str, check: type) -> Any:
    """A cached fact ``kind`` about ``text`` if it is of type ``check``, else ``None``.

    Parameters
    ----------
    kind
        ``"props"`` (a list of names), ``"uses_next"``, ``"needs_quotes"`` (booleans) or
        ``"mp_class"`` (one letter).
    text
        The formula or name.
    check
        The type the value must have.
    """
    if _BYPASS:
        return None
    key = _key(kind, text)
    v = _STORE.get(key)
    if v is None:
        return None
    if type(v) is not check or (isinstance(v, list) and not all(isinstance(x, str) for x in v)):
        _STORE.drop(key)
        return None
    return v


def put_fact(kind: str, text: str, value: Any) -> None:
    """Remember the fact ``kind`` about ``text`` (see :func:`get_fact`).

    Parameters
    ----------
    kind
        The fact's name.
    text
        The formula or name.
    value
        Spot's answer (JSON data).
    """
    if not _BYPASS:
        _STORE.put(_key(kind, text), value)
