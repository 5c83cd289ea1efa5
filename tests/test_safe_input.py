"""mascot.safe_input: bounded reads of regular files and strict JSON, every failure one
line naming the reason."""

from __future__ import annotations

import os

import pytest

from mascot.safe_input import MAX_INT_DIGITS, InputError, parse_json, read_bytes, read_text


def test_reads_a_regular_file_within_the_limit(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("héllo\n")
    assert read_text(p, 100) == "héllo\n"
    assert read_bytes(p, 7) == "héllo\n".encode()


@pytest.mark.parametrize(
    ("make", "reason"),
    [
        (lambda d: d / "missing", "file not found"),
        (lambda d: d, "is a directory, not a file"),
        (lambda d: "/dev/zero", "not a regular file (a device, FIFO or socket)"),
    ],
)
def test_refuses_what_is_not_a_readable_regular_file(tmp_path, make, reason):
    with pytest.raises(InputError) as err:
        read_bytes(make(tmp_path), 10)
    assert err.value.reason == reason
    assert str(err.value) == reason


def test_refuses_a_fifo_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        read_bytes(fifo, 10)


def test_refuses_a_file_over_the_limit(tmp_path):
    p = tmp_path / "big"
    p.write_bytes(b"x" * 11)
    with pytest.raises(InputError, match="^11 bytes, more than the limit of 10 bytes$"):
        read_bytes(p, 10)


def test_names_the_line_of_bytes_that_are_not_utf8(tmp_path):
    p = tmp_path / "bad"
    p.write_bytes(b"ok\nok\n\xff\n")
    with pytest.raises(InputError) as err:
        read_text(p, 100)
    assert (err.value.reason, err.value.line) == ("not UTF-8 text (byte 6)", 3)


def test_parses_strict_json():
    assert parse_json(b'{"a": [1, 2.5, "x", null, true]}') == {"a": [1, 2.5, "x", None, True]}


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("[NaN]", "not valid JSON (NaN is not a finite number)"),
        ("[-Infinity]", "not valid JSON (-Infinity is not a finite number)"),
        ("[1e400]", "not valid JSON (1e400 is not a finite number)"),
        (
            "[" + "9" * (MAX_INT_DIGITS + 1) + "]",
            f"not valid JSON (an integer of {MAX_INT_DIGITS + 1} digits)",
        ),
        ("[" * 100_000, "not valid JSON (nested too deeply)"),
    ],
)
def test_refuses_what_strict_json_does_not_allow(text, reason):
    with pytest.raises(InputError) as err:
        parse_json(text)
    assert err.value.reason == reason


def test_a_syntax_error_names_its_line():
    with pytest.raises(InputError) as err:
        parse_json('{\n"a": 1,\n}')
    assert err.value.line == 3
    assert err.value.reason.startswith("not valid JSON (")
