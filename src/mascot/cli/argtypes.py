"""argparse types the commands share: a bad value is an argparse error naming its option."""

from __future__ import annotations

import argparse

__all__ = ["positive_seconds"]


def positive_seconds(text: str) -> float:
    """A duration given on the command line: a number of seconds in ``(0, 1e9)``.

    Parameters
    ----------
    text
        The option's value.

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, or not positive (``nan`` and ``inf`` included).
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 < value < 1e9:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number of seconds")
    return value
