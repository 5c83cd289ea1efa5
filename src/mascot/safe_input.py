"""Safe input: bounded reads of regular files and strict JSON, for everything mascot reads
from outside (scenario files, run directories, secrets, payloads from the network).

Every failure is an :class:`InputError` carrying a one-line ``reason`` (and, where known,
the ``line``); the caller names the file or field and raises its own error
(:class:`~mascot.errors.ScenarioError`, :class:`~mascot.errors.RunDirError`, a wire
error), so a bad input is one line, never a traceback, and nothing hangs or exhausts
memory:

* devices, FIFOs and sockets are refused before they are read (``/dev/zero`` cannot
  exhaust memory, a FIFO without a writer cannot hang the reader), and again after
  opening (the path may have been swapped since the ``stat``);
* no more than ``limit + 1`` bytes are ever read;
* JSON is strict: ``NaN`` / ``Infinity``, numbers that overflow a float (``1e400``),
  integers of more than :data:`MAX_INT_DIGITS` digits and nesting too deep for the parser
  are refused.

Public API
----------
InputError, read_bytes, read_text, decode_utf8, parse_json, MAX_INT_DIGITS
"""

from __future__ import annotations

import functools
import json
import math
import os
import stat
from typing import Any, NoReturn

__all__ = ["InputError", "read_bytes", "read_text", "decode_utf8", "parse_json", "MAX_INT_DIGITS"]

MAX_INT_DIGITS = 64
"""The most digits an integer of strict JSON may have (a larger one is refused: it is no
count, id or time stamp, and parsing huge integers is quadratic)."""

PathLike = str | os.PathLike[str]


class InputError(ValueError):
    """Why an input cannot be read, in one line.

    Parameters
    ----------
    reason
        What is wrong, without the file's name (the caller adds it).
    line
        The 1-based line of the input the reason concerns, when known.
    """

    def __init__(self, reason: str, line: int | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.line = line


def read_bytes(path: PathLike, limit: int) -> bytes:
    """The bytes of a regular file (a symlink to one is followed) of at most ``limit`` bytes.

    Parameters
    ----------
    path
        The file.
    limit
        The largest size accepted (bytes).

    Returns
    -------
    bytes
        The file's content.

    Raises
    ------
    InputError
        No such file, a directory, not a regular file, unreadable, or larger than ``limit``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> _ = p.write_bytes(b"12345")
    >>> read_bytes(p, 10)
    b'12345'
    >>> read_bytes(p, 4)
    Traceback (most recent call last):
    ...
    mascot.safe_input.InputError: 5 bytes, more than the limit of 4 bytes
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        _fail("file not found")
    except (OSError, ValueError) as err:
        _fail(f"cannot be read ({_why(err)})")
    _check_regular(st.st_mode)
    if st.st_size > limit:
        _fail(f"{st.st_size} bytes, more than the limit of {limit} bytes")
    try:
        # O_NONBLOCK: should the path have been swapped for a FIFO since the stat, opening
        # it does not wait for a writer; the fstat below then refuses it.
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
        fd = os.open(path, flags)
        with os.fdopen(fd, "rb") as fh:
            _check_regular(os.fstat(fh.fileno()).st_mode)
            data = fh.read(limit + 1)
    except FileNotFoundError:
        _fail("file not found")
    except OSError as err:
        _fail(f"cannot be read ({_why(err)})")
    if len(data) > limit:
        _fail(f"more than the limit of {limit} bytes")
    return data


def read_text(path: PathLike, limit: int) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes (see :func:`read_bytes`).

    Parameters
    ----------
    path
        The file.
    limit
        The largest size accepted (bytes).

    Returns
    -------
    str
        The decoded text.

    Raises
    ------
    InputError
        As :func:`read_bytes`, or the bytes are not UTF-8 (``line`` is set).
    """
    return decode_utf8(read_bytes(path, limit))


def decode_utf8(data: bytes) -> str:
    """``data`` as UTF-8 text.

    Parameters
    ----------
    data
        The bytes.

    Returns
    -------
    str
        The text.

    Raises
    ------
    InputError
        Not UTF-8: the reason names the byte, ``line`` its line.
    """
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte {err.start})", line) from None


def parse_json(text: str | bytes, *, max_int_digits: int = MAX_INT_DIGITS) -> Any:
    """The value of strict JSON text.

    Parameters
    ----------
    text
        The JSON text (bytes are decoded as UTF-8).
    max_int_digits
        The most digits an integer may have (default :data:`MAX_INT_DIGITS`; the wire
        format's integers fit in 64 bits, so it allows fewer).

    Returns
    -------
    Any
        What :func:`json.loads` gives.

    Raises
    ------
    InputError
        Not JSON (``line`` is set), ``NaN`` / ``Infinity``, a number that overflows a float,
        an integer of more than ``max_int_digits`` digits, or nesting too deep.

    Examples
    --------
    >>> parse_json('{"t": 1.5, "n": [1, 2]}')
    {'t': 1.5, 'n': [1, 2]}
    >>> parse_json('[1e400]')
    Traceback (most recent call last):
    ...
    mascot.safe_input.InputError: not valid JSON (1e400 is not a finite number)
    """
    if isinstance(text, bytes):
        text = decode_utf8(text)
    try:
        if text.startswith("\ufeff"):  # what json.loads checks before decoding
            raise json.JSONDecodeError("Unexpected UTF-8 BOM (decode using utf-8-sig)", text, 0)
        return _decoder(max_int_digits).decode(text)
    except InputError:
        raise
    except json.JSONDecodeError as err:
        raise InputError(f"not valid JSON ({err.msg} at column {err.colno})", err.lineno) from None
    except RecursionError:
        raise InputError("not valid JSON (nested too deeply)") from None
    except (ValueError, MemoryError) as err:
        raise InputError(f"not valid JSON ({str(err)[:80]})") from None


@functools.cache
def _decoder(max_int_digits: int) -> json.JSONDecoder:
    """The strict decoder of :func:`parse_json` for one digit limit, built once
    (``json.loads`` with these hooks would build one on every call)."""
    return json.JSONDecoder(
        parse_constant=_reject_constant,
        parse_float=_finite_float,
        parse_int=functools.partial(_bounded_int, limit=max_int_digits),
    )


def _reject_constant(name: str) -> NoReturn:
    raise InputError(f"not valid JSON ({name} is not a finite number)")


def _finite_float(s: str) -> float:
    f = float(s)
    if not math.isfinite(f):
        raise InputError(f"not valid JSON ({s[:40]} is not a finite number)")
    return f


def _bounded_int(s: str, limit: int) -> int:
    digits = len(s.lstrip("-"))
    if digits > limit:
        raise InputError(f"not valid JSON (an integer of {digits} digits)")
    return int(s)


def _check_regular(mode: int) -> None:
    if stat.S_ISDIR(mode):
        _fail("is a directory, not a file")
    if not stat.S_ISREG(mode):
        _fail("not a regular file (a device, FIFO or socket)")


def _why(err: BaseException) -> str:
    return str(getattr(err, "strerror", None) or err)


def _fail(reason: str) -> NoReturn:
    raise InputError(reason)
