"""The cache of Spot's answers (mascot.spot_adapter.cache): a hit needs no Spot, and a
corrupt, foreign or tampered file, or an unwritable directory, falls back to Spot."""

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


def test_a_hit_needs_no_spot(cache_home, monkeypatch):
    want = _fill()
    assert (cache_home / "mascot" / "spot-cache.json").is_file()
    _no_spot(monkeypatch)
    assert _ask() == want


def test_the_file_is_written_atomically(cache_home):
    _fill()
    folder = cache_home / "mascot"
    assert [p.name for p in folder.iterdir()] == ["spot-cache.json"]  # no temporary left
    doc = json.loads((folder / "spot-cache.json").read_text())
    assert doc["format"] == cache.FORMAT and doc["version"] == cache.VERSION


@pytest.mark.parametrize(
    "content",
    [b"\x00\xff not json", b'{"format": "mascot-spot-cache", "version": 1', b"[1, 2]", b"NaN"],
    ids=["binary", "truncated", "a list", "NaN"],
)
def test_a_corrupt_file_falls_back_to_spot(cache_home, content):
    want = _fill()
    path = cache_home / "mascot" / "spot-cache.json"
    path.write_bytes(content)
    assert _ask() == want
    cache._STORE.save()
    assert json.loads(path.read_text())["format"] == cache.FORMAT  # rewritten valid


def test_a_foreign_file_is_ignored(cache_home, monkeypatch):
    want = _fill()
    path = cache_home / "mascot" / "spot-cache.json"
    doc = json.loads(path.read_text())
    for change in ({"format": "other"}, {"version": 99}, {"spot": "another Spot"}):
        path.write_text(json.dumps({**doc, **change}))
        cache._reset()
        assert cache._STORE.load() and cache._STORE.entries == {}
    cache._reset()
    assert _ask() == want


def test_a_tampered_entry_falls_back_to_spot(cache_home):
    want = _fill()
    path = cache_home / "mascot" / "spot-cache.json"
    doc = json.loads(path.read_text())
    for key, entry in doc["entries"].items():
        if key.startswith("translate|"):
            entry["succ"][0][0] = [999]  # out of range: the Automaton refuses it
        elif isinstance(entry, bool):
            doc["entries"][key] = "yes"
        elif isinstance(entry, list):
            doc["entries"][key] = [1, 2]
        else:
            doc["entries"][key] = "Z"
    path.write_text(json.dumps(doc))
    assert _ask() == want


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
    cache._reset()
    assert cache.get_fact("props", "F R4", list) == ["R4"]
    assert cache.get_fact("props", "F R0", list) is None
