"""A cache on disk of what Spot said about each formula, so a repeated ``mascot plan`` (or
run, or verify) of the same tasks does not import Spot at all.

Every answer the scenario's checks and the planner need from Spot is a pure function of
its arguments and of the Spot installed: the translated automaton of a formula
(:func:`~mascot.spot_adapter.translate`, Section II-A, a fresh-process translation, so
it depends on the formula and the options only), a formula's propositions, whether it
uses ``X``, its Manna-Pnueli class, and whether a region name needs quotes.

Each answer is one small JSON file, ``$XDG_CACHE_HOME/mascot/spot/<S>/<K>.json``
(``~/.cache/mascot/...`` when the variable is unset or not an absolute path): ``S`` a
digest of Spot's installation (the path, size and modification time of its package file,
read without importing it), ``K`` a digest of the query. A lookup reads only its own file,
so the cost of a plan does not grow with what other runs cached (one file of every
answer would be parsed whole by every process: 16 ms at 2172 entries), workers of a sweep that
write at the same time do not overwrite each other's answers, and two installations of
Spot keep apart. ``MASCOT_NO_CACHE=1`` turns the cache off.

A file is read through :mod:`mascot.safe_input` (bounded, strict JSON) and checked before
use (its format, version, Spot and query, the value's types, and the automaton's own range
checks): a missing, corrupt, foreign or stale file, or a bad entry, is ignored (a bad one
is removed) and Spot answers instead; nothing here raises. New answers are written at
exit, each atomically (a temporary file in the same directory renamed over it; not
synced, since a lost answer is only asked again), and the oldest files beyond
:data:`MAX_ENTRIES` are removed then.
"""

from __future__ import annotations

import atexit
import hashlib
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
VERSION = 2
"""The format of an answer's file; a file of another version is ignored."""
MAX_BYTES = 4 * 1024 * 1024
"""The largest entry file read; a larger one is ignored (and replaced at exit)."""
MAX_ENTRIES = 4096
"""Entries kept for one Spot; beyond this the oldest files are removed at exit."""
_MISSING = object()


def cache_path() -> Path | None:
    """The cache's folder, or ``None`` when ``MASCOT_NO_CACHE`` is set (to anything but
    ``0``); the answers of one Spot are in a folder of it named by :func:`_spot_stamp`'s
    digest."""
    if os.environ.get("MASCOT_NO_CACHE", "0") not in ("", "0"):
        return None
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if base and os.path.isabs(base) else Path.home() / ".cache"
    return root / "mascot" / "spot"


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


def _digest(text: str, n: int) -> str:
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:n]


class _Store:
    """The answers asked for in this process: read from their files on first use, new
    ones written at exit."""

    def __init__(self) -> None:
        self.loaded = False
        self.folder: Path | None = None
        self.stamp: str | None = None
        self.entries: dict[str, Any] = {}
        """What each key asked for holds (:data:`_MISSING` where no valid file was)."""
        self.new: dict[str, Any] = {}
        """The answers to write at exit, in the order they came."""
        self.registered = False

    def load(self) -> bool:
        """Find the folder once; False when the cache is off or Spot is not installed."""
        if not self.loaded:
            self.loaded = True
            root = cache_path()
            self.stamp = _spot_stamp() if root is not None else None
            if root is not None and self.stamp is not None:
                self.folder = root / _digest(self.stamp, 16)
        return self.folder is not None

    def file_of(self, key: str) -> Path:
        assert self.folder is not None
        return self.folder / f"{_digest(key, 40)}.json"

    def get(self, key: str) -> Any:
        if _BYPASS or not self.load():
            return None
        v = self.entries.get(key, None)
        if v is None:
            v = self.entries[key] = _read(self.file_of(key), self.stamp or "", key)
            self._bound()
        return None if v is _MISSING else v

    def put(self, key: str, value: Any) -> None:
        if _BYPASS or not self.load():
            return
        if not self.registered:
            self.registered = True
            atexit.register(self.save)
        self.entries.pop(key, None)
        self.entries[key] = value
        self.new.pop(key, None)
        self.new[key] = value
        self._bound()

    def _bound(self) -> None:
        # a long-lived process stays bounded too
        while len(self.entries) > MAX_ENTRIES:
            old = next(iter(self.entries))
            del self.entries[old]
            self.new.pop(old, None)

    def drop(self, key: str) -> None:
        """Forget a bad entry and remove its file (best effort)."""
        self.entries[key] = _MISSING
        self.new.pop(key, None)
        if self.folder is not None:
            try:
                self.file_of(key).unlink(missing_ok=True)
            except OSError as err:
                log.debug("spot cache entry %s not removed: %s", key, err)

    def save(self) -> None:
        """Write the new answers, each atomically, then remove the oldest files beyond
        :data:`MAX_ENTRIES`; a failure is logged, never raised."""
        if not self.new or self.folder is None:
            return
        new, self.new = self.new, {}
        written: list[Path] = []
        try:
            for key, value in new.items():
                doc = {
                    "format": FORMAT,
                    "version": VERSION,
                    "spot": self.stamp,
                    "key": key,
                    "value": value,
                }
                path = self.file_of(key)
                _write_atomic(path, json.dumps(doc, separators=(",", ":")).encode())
                written.append(path)
            _prune(self.folder, written)
            # a single file of every answer (an older mascot's cache) is never read: remove it
            (self.folder.parent.parent / "spot-cache.json").unlink(missing_ok=True)
        except OSError as err:
            log.debug("spot cache %s not written: %s", self.folder, err)


def _read(path: Path, stamp: str, key: str) -> Any:
    """The value the file at ``path`` holds for ``key`` if it is this format, version,
    Spot and key, else :data:`_MISSING`."""
    from ..safe_input import InputError, parse_json, read_bytes  # noqa: PLC0415

    try:
        doc = parse_json(read_bytes(path, MAX_BYTES))
    except FileNotFoundError:
        return _MISSING
    except (InputError, OSError, ValueError, RecursionError) as err:
        log.debug("spot cache %s ignored: %s", path, err)
        return _MISSING
    if (
        not isinstance(doc, dict)
        or doc.get("format") != FORMAT
        or doc.get("version") != VERSION
        or doc.get("spot") != stamp
        or doc.get("key") != key
        or doc.get("value") is None
    ):
        log.debug("spot cache %s ignored: another format, version, Spot or query", path)
        return _MISSING
    return doc["value"]


def _prune(folder: Path, written: list[Path]) -> None:
    """Remove the oldest answer files of ``folder`` beyond :data:`MAX_ENTRIES`: other
    processes' by their modification time first, then this one's in the order written."""
    mine = set(written)
    others: list[tuple[int, str, Path]] = []
    with os.scandir(folder) as it:
        for e in it:
            p = Path(e.path)
            if e.name.endswith(".json") and p not in mine:
                try:
                    others.append((e.stat().st_mtime_ns, e.name, p))
                except OSError:
                    continue
    excess = len(others) + len(written) - MAX_ENTRIES
    if excess <= 0:
        return
    victims = [p for _, _, p in sorted(others)] + written
    for p in victims[:excess]:
        p.unlink(missing_ok=True)


def _write_atomic(path: Path, data: bytes) -> None:
    """``data`` into ``path`` by a temporary file in the same directory and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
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
