"""Reading a scenario: the TOML file, then the document it holds.

Validation runs in stages:

1. the file itself (:func:`load_scenario`): a regular file of at most
   :data:`~mascot.scenario.limits.MAX_FILE_BYTES`, UTF-8 (read by
   :mod:`mascot.safe_input`), no dotted key deeper than
   :data:`~mascot.scenario.limits.MAX_KEY_PARTS`, TOML that :mod:`tomllib` parses (every
   parser failure, including recursion and integers too long to convert, is a
   :class:`~mascot.errors.ScenarioError`);
2. the sizes of what it asks for (:func:`_check_sizes`): at most ``MAX_REGIONS``
   regions, ``MAX_AGENTS`` agents, ``MAX_REQUESTS`` requests;
3. types and ranges of each field (:mod:`mascot.scenario.schema`, its errors worded by
   :mod:`mascot.scenario.messages`);
4. the cross-field rules of Sections III-A to III-C (:mod:`mascot.scenario.checks`).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .. import safe_input
from ..errors import ScenarioError
from .checks import check_rules
from .limits import MAX_AGENTS, MAX_FILE_BYTES, MAX_KEY_PARTS, MAX_REGIONS, MAX_REQUESTS
from .messages import scenario_error
from .schema import Scenario

__all__ = ["load_scenario", "parse_scenario"]

# A chain of more than MAX_KEY_PARTS dot-separated key parts (bare or quoted), anywhere.
# Possessive quantifiers and the look-behind keep the scan linear in the file size.
_KEY_PART = r"""(?:[A-Za-z0-9_-]++|"(?:[^"\\\n]|\\.)*+"|'[^'\n]*+')"""
_DEEP_KEY = re.compile(
    rf"(?<![A-Za-z0-9_-]){_KEY_PART}(?:[ \t]*+\.[ \t]*+{_KEY_PART}){{{MAX_KEY_PARTS},}}"
)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Only a regular file of at most :data:`MAX_FILE_BYTES` bytes is read (a FIFO, a device
    or a directory is refused before it is opened for reading, so none can hang or exhaust
    memory); any failure of the TOML parser is reported, never raised as is.

    Parameters
    ----------
    path
        The scenario file.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        One line naming the file, the field and the reason.
    """
    p = Path(path)
    text = _read_text(p)
    deep = _DEEP_KEY.search(text)
    if deep is not None:
        line = text.count("\n", 0, deep.start()) + 1
        raise ScenarioError(
            str(p), "", f"line {line}: a dotted key of more than {MAX_KEY_PARTS} parts"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(str(p), "", f"TOML syntax error: {err}") from None
    except RecursionError:
        raise ScenarioError(str(p), "", "TOML nested too deeply") from None
    except MemoryError:
        raise ScenarioError(str(p), "", "TOML too large to parse") from None
    except (ValueError, OverflowError) as err:  # e.g. an integer of more than 4300 digits
        raise ScenarioError(str(p), "", f"TOML value cannot be read: {err}") from None
    return parse_scenario(data, source=str(p))


def _read_text(p: Path) -> str:
    """The file's text: a regular file, at most MAX_FILE_BYTES, UTF-8
    (:func:`mascot.safe_input.read_text`), its failure worded as scenario errors are."""
    try:
        return safe_input.read_text(p, MAX_FILE_BYTES)
    except safe_input.InputError as err:
        raise ScenarioError(str(p), "", _file_reason(err.reason)) from None


def _file_reason(reason: str) -> str:
    """A :class:`~mascot.safe_input.InputError` reason in the words of a scenario error."""
    if reason == "file not found":
        return "no such file"
    if reason.startswith("cannot be read (") and reason.endswith(")"):
        return f"cannot read: {reason[len('cannot be read (') : -1]}"
    if reason.startswith(("is a directory", "not a regular file")):
        return "not a regular file (a directory, FIFO or device)"
    if reason.endswith(f"the limit of {MAX_FILE_BYTES} bytes"):
        size = reason.split(" ", 1)[0]
        shown = size if size.isdecimal() else str(MAX_FILE_BYTES + 1)  # grew while read
        return f"file of {shown} bytes exceeds the limit of {MAX_FILE_BYTES} bytes"
    return reason  # "not UTF-8 text (byte n)"


def parse_scenario(data: Mapping[str, Any], *, source: str = "<scenario>") -> Scenario:
    """Validate scenario data (the TOML document as a dict).

    Parameters
    ----------
    data
        The document.
    source
        The file it came from, for messages.

    Returns
    -------
    Scenario
        The validated scenario; tasks whose region names Spot would misread are returned
        with those names quoted (see :func:`mascot.spot_adapter.quote_props`).

    Raises
    ------
    ScenarioError
        One line naming the file, the field and the reason.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(source, "", "a scenario is a table of fields")
    if "source" in data:
        raise ScenarioError(source, "source", "unknown field")
    _check_sizes(data, source)
    try:
        sc = Scenario.model_validate({**data, "source": source})
    except ValidationError as err:
        raise scenario_error(err, data, source) from None
    except RecursionError:
        raise ScenarioError(source, "", "nested too deeply") from None
    return check_rules(sc)


def _check_sizes(data: Mapping[str, Any], source: str) -> None:
    """Counts first, before any per-item work (MAX_REGIONS, MAX_AGENTS, MAX_REQUESTS)."""
    for key, limit in (("regions", MAX_REGIONS), ("agents", MAX_AGENTS)):
        items = data.get(key)
        if isinstance(items, list) and not 1 <= len(items) <= limit:
            raise ScenarioError(
                source, key, f"{len(items)} given: between 1 and {limit} are allowed"
            )
    items = data.get("requests")
    if isinstance(items, list) and len(items) > MAX_REQUESTS:
        raise ScenarioError(
            source, "requests", f"{len(items)} given: at most {MAX_REQUESTS} are allowed"
        )
