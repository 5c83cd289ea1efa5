"""The cache of Spot's answers (mascot.spot_adapter.cache): a hit needs no Spot; a lookup
reads only its own file; a corrupt, foreign or tampered file, or an unwritable directory,
falls back to Spot."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from mascot import spot_adapter
from mascot.spot_adapter import _spot as spot_mod
from mascot.spot_adapter import cache, formulas, translation

from .conftest import CASE_STUDY

FORMULA = "GF R3 & F(R2 & F R5)"


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    """A fresh, empty cache directory for one test."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("MASCOT_NO_CACHE", raising=False)
    cache._reset()
    spot_mod._needs_quotes.cache_clear()
    yield tmp_path
    cache._reset()
    spot_mod._needs_quotes.cache_clear()


def _no_spot(monkeypatch):
    """Make any use of Spot fail, so only the cache can answer."""

    def boom():
        raise AssertionError("Spot was used")

    for mod in (translation, formulas, spot_mod):
        monkeypatch.setattr(mod, "require_spot", boom)
    monkeypatch.setattr(spot_mod, "_parse", lambda text: boom())
    monkeypatch.setattr(formulas, "_parse", lambda text: boom())


def _fill():
    """Ask Spot everything once and write the cache; returns the answers."""
    answers = (
        spot_adapter.translate(FORMULA),
        spot_adapter.translate("F R1", deterministic=True),
        spot_adapter.formula_props(FORMULA),
        spot_adapter.uses_next(FORMULA),
        spot_adapter.is_cosafe(FORMULA),
        spot_adapter.quote_props(FORMULA, ["R2", "R3", "FR5"]),
    )
    spot_adapter.check_formula(FORMULA)
    cache._STORE.save()
    cache._reset()
    spot_mod._needs_quotes.cache_clear()
    return answers


def _ask():
    spot_adapter.check_formula(FORMULA)
    return (
        spot_adapter.translate(FORMULA),
        spot_adapter.translate("F R1", deterministic=True),
        spot_adapter.formula_props(FORMULA),
        spot_adapter.uses_next(FORMULA),
        spot_adapter.is_cosafe(FORMULA),
        spot_adapter.quote_props(FORMULA, ["R2", "R3", "FR5"]),
    )


def _entries(cache_home):
    """The answer files of the cache under ``cache_home`` (one Spot: one folder)."""
    folders = list((cache_home / "mascot" / "spot").iterdir())
    assert len(folders) == 1
    return sorted(folders[0].iterdir())


def test_a_hit_needs_no_spot(cache_home, monkeypatch):
    want = _fill()
    assert len(_entries(cache_home)) >= 6
    _no_spot(monkeypatch)
    assert _ask() == want


def test_each_answer_is_a_file_written_atomically(cache_home):
    _fill()
    files = _entries(cache_home)
    assert all(p.suffix == ".json" and not p.name.startswith(".") for p in files)  # no temporary
    docs = [json.loads(p.read_text()) for p in files]
    assert {(d["format"], d["version"]) for d in docs} == {(cache.FORMAT, cache.VERSION)}
    assert any(d["key"].startswith("translate|") for d in docs)


def test_a_lookup_reads_only_its_own_file(cache_home, monkeypatch):
    """The cost of a plan does not grow with what earlier runs cached: 3000 other answers
    on disk, and the case study's queries read one file each."""
    want = _fill()
    for i in range(3000):
        cache.put_fact("props", f"F R{i} & G !Q{i}", [f"R{i}"])
    cache._STORE.save()
    cache._reset()
    spot_mod._needs_quotes.cache_clear()
    from mascot import safe_input

    read: list[str] = []
    real = safe_input.read_bytes
    monkeypatch.setattr(safe_input, "read_bytes", lambda p, n: read.append(str(p)) or real(p, n))
    _no_spot(monkeypatch)
    assert _ask() == want
    assert 0 < len(read) == len(set(read)) <= 12


@pytest.mark.parametrize(
    "content",
    [b"\x00\xff not json", b'{"format": "mascot-spot-cache", "version": 2', b"[1, 2]", b"NaN"],
    ids=["binary", "truncated", "a list", "NaN"],
)
def test_a_corrupt_file_falls_back_to_spot(cache_home, content):
    want = _fill()
    for path in _entries(cache_home):
        path.write_bytes(content)
    assert _ask() == want
    cache._STORE.save()
    for path in _entries(cache_home):
        assert json.loads(path.read_text())["format"] == cache.FORMAT  # rewritten valid


def test_a_foreign_file_is_ignored(cache_home, monkeypatch):
    want = _fill()
    files = _entries(cache_home)
    docs = {p: json.loads(p.read_text()) for p in files}
    for change in ({"format": "other"}, {"version": 1}, {"spot": "another Spot"}, {"key": "x"}):
        for p, doc in docs.items():
            p.write_text(json.dumps({**doc, **change}))
        cache._reset()
        assert all(cache._STORE.get(doc["key"]) is None for doc in docs.values())
    cache._reset()
    assert _ask() == want


def test_a_tampered_entry_falls_back_to_spot(cache_home):
    want = _fill()
    for path in _entries(cache_home):
        doc = json.loads(path.read_text())
        entry = doc["value"]
        if doc["key"].startswith("translate|"):
            entry["succ"][0][0] = [999]  # out of range: the Automaton refuses it
        elif isinstance(entry, bool):
            doc["value"] = "yes"
        elif isinstance(entry, list):
            doc["value"] = [1, 2]
        else:
            doc["value"] = "Z"
        path.write_text(json.dumps(doc))
    assert _ask() == want


def test_the_old_single_file_is_removed(cache_home):
    old = cache_home / "mascot" / "spot-cache.json"
    old.parent.mkdir(parents=True)
    old.write_text('{"format": "mascot-spot-cache", "version": 1, "entries": {}}')
    _fill()
    assert not old.exists()


def test_an_unwritable_directory_is_no_error(cache_home):
    (cache_home / "mascot").write_text("a file where the folder should be")
    assert _ask() == _ask()
    cache._STORE.save()  # logged, not raised


def test_the_cache_can_be_turned_off(cache_home, monkeypatch):
    monkeypatch.setenv("MASCOT_NO_CACHE", "1")
    cache._reset()
    _ask()
    cache._STORE.save()
    assert not (cache_home / "mascot").exists()


def test_a_repeated_plan_does_not_import_spot(cache_home):
    code = (
        "import sys; from mascot.cli.main import main; rc = main(['plan', sys.argv[1], '--json']);"
        "print('SPOT' if 'spot' in sys.modules else 'NOSPOT', file=sys.stderr); sys.exit(rc)"
    )
    env = {**os.environ, "XDG_CACHE_HOME": str(cache_home)}
    runs = [
        subprocess.run(
            [sys.executable, "-c", code, str(CASE_STUDY)], env=env, capture_output=True, text=True
        )
        for _ in range(2)
    ]
    assert [r.returncode for r in runs] == [0, 0]
    assert [r.stderr.split()[-1] for r in runs] == ["SPOT", "NOSPOT"]

    def plans(r):
        agents = json.loads(r.stdout)["agents"]
        return [{k: v for k, v in a.items() if k != "plan_ms"} for a in agents]

    assert plans(runs[0]) == plans(runs[1])


def test_bypass_asks_spot_and_keeps_nothing(cache_home, monkeypatch):
    _fill()
    with cache.bypass():
        assert cache._STORE.get(cache._key("props", FORMULA)) is None
        spot_adapter.translate("F R4")
    assert cache._STORE.get(cache._key("translate", 0, "low", "F R4")) is None


def test_the_cache_keeps_at_most_max_entries(cache_home, monkeypatch):
    monkeypatch.setattr(cache, "MAX_ENTRIES", 3)
    for i in range(5):
        cache.put_fact("props", f"F R{i}", [f"R{i}"])
    assert list(cache._STORE.entries) == [cache._key("props", f"F R{i}") for i in (2, 3, 4)]
    cache._STORE.save()
    assert len(_entries(cache_home)) == 3
    cache._reset()
    assert cache.get_fact("props", "F R4", list) == ["R4"]
    assert cache.get_fact("props", "F R0", list) is None
    # a later process's answers push out older files, never its own (files written in one
    # save may share a modification time: which of them goes first is not pinned)
    cache.put_fact("props", "F R9", ["R9"])
    cache._STORE.save()
    cache._reset()
    assert len(_entries(cache_home)) == 3
    assert cache.get_fact("props", "F R9", list) == ["R9"]
    kept = [cache.get_fact("props", f"F R{i}", list) for i in (2, 3, 4)]
    assert sorted(map(bool, kept)) == [False, True, True]
