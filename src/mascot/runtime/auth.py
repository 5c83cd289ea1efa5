"""Authentication of the runtime's payloads: a secret shared by the world and its agents.

Every payload a process publishes is *sealed*: an HMAC-SHA256 of the key expression it is
published on and of its bytes, under the team's secret, is appended to the JSON object as
its last field ``"mac"`` (64 hex digits). A receiver *unseals* it before it parses
anything: it recomputes the HMAC over the key the sample arrived on and the payload
without its ``mac`` field (the exact bytes that were sealed), and rejects the sample if
they differ. So a process that does not hold the secret can neither forge a payload nor
move a captured one to another key (a tick for agent 1 replayed on agent 2's key).
Replays on the same key are harmless by construction: ticks and results carry the period
``k`` and stale ones are ignored, messages carry their delivery number, and a status
names its run (docs/runtime.md, "Threat model").

Where the secret comes from (:func:`load_secret`): ``mascot launch`` draws a fresh one for
every run and hands it to its children in the environment variable :data:`SECRET_ENV`
(not on the command line, which other users of the machine can read); ``mascot world``
and ``mascot agent`` started by hand read it from that variable or from ``--secret-file``
(a file readable by its owner only). Without a secret, payloads are neither sealed nor
checked (the runtime then trusts the network; docs/runtime.md says what that allows).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import MascotError
from ..safe_input import InputError, read_text
from .wire import WireError

__all__ = [
    "SECRET_ENV",
    "MIN_SECRET",
    "MAX_SECRET_FILE_BYTES",
    "NO_SECRET",
    "new_secret",
    "load_secret",
    "seal",
    "unseal",
    "instance_name",
    "check_instance",
    "Sealed",
]

SECRET_ENV = "MASCOT_SECRET"
"""Environment variable holding the team's secret."""
MIN_SECRET = 16
"""Fewest characters of a secret."""
MAX_SECRET_FILE_BYTES = 64 * 2**10
"""Largest secret file read (64 KiB; the secret is its first line)."""
NO_SECRET = (
    "no secret (--secret-file or $MASCOT_SECRET): payloads are not authenticated; anyone "
    "on the network can control this process (docs/runtime.md, threat model)"
)
"""The warning a process without a secret logs when it starts."""
_TAIL = re.compile(rb'"mac":"([0-9a-f]{64})"\}')
_TAIL_LEN = 73  # len('"mac":"') + 64 + len('"}')


def new_secret() -> str:
    """A fresh secret (256 random bits, hex)."""
    return secrets.token_hex(32)


def load_secret(path: Path | None, environ: Mapping[str, str] | None = None) -> bytes | None:
    """The team's secret: the first line of ``path``, else ``$MASCOT_SECRET``, else None.

    Parameters
    ----------
    path
        A secret file (``--secret-file``); it must be a regular file that only its owner
        can read or write.
    environ
        The environment (default: ``os.environ``).

    Raises
    ------
    MascotError
        The file is missing, not a regular file, readable by others, or the secret is
        shorter than :data:`MIN_SECRET` characters.
    """
    env = os.environ if environ is None else environ
    if path is not None:
        try:
            st = path.stat()
        except OSError as err:
            raise MascotError(f"--secret-file {path}: {err.strerror}") from None
        if not stat.S_ISREG(st.st_mode):
            raise MascotError(f"--secret-file {path}: not a regular file")
        if st.st_mode & 0o077:
            raise MascotError(f"--secret-file {path}: readable by others (chmod 600 it)")
        try:
            lines = read_text(path, MAX_SECRET_FILE_BYTES).splitlines()
        except InputError as err:
            raise MascotError(f"--secret-file {path}: {err.reason}") from None
        text, where = (lines[0].strip() if lines else ""), f"--secret-file {path}"
    elif env.get(SECRET_ENV):
        text, where = env[SECRET_ENV].strip(), f"${SECRET_ENV}"
    else:
        return None
    if len(text) < MIN_SECRET:
        raise MascotError(f"{where}: the secret must have at least {MIN_SECRET} characters")
    return text.encode("utf-8")


def _mac(secret: bytes, key: str, payload: bytes) -> bytes:
    # HMAC-SHA256 from the secret's keyed state, copied (the key schedule runs once per
    # secret instead of once per payload); the same digest as hmac.new(secret, msg, sha256)
    keyed = _KEYED.get(secret)
    if keyed is None:
        if len(_KEYED) >= 64:  # a process has one secret; a test may try many
            _KEYED.clear()
        keyed = _KEYED[secret] = hmac.new(secret, digestmod=hashlib.sha256)
    h = keyed.copy()
    h.update(key.encode() + b"\n" + payload)
    return h.hexdigest().encode()


_KEYED: dict[bytes, hmac.HMAC] = {}
"""The keyed HMAC state of each secret a process has used (one, in practice)."""


def seal(secret: bytes | None, key: str, payload: bytes) -> bytes:
    """``payload`` (a JSON object) with its ``mac`` for ``key`` appended (unchanged if
    there is no secret).

    Parameters
    ----------
    secret
        The team's secret, or ``None`` for none.
    key
        The key expression the payload is published on.
    payload
        A JSON object, encoded.
    """
    if secret is None:
        return payload
    if not payload.endswith(b"}"):
        raise ValueError("only a JSON object can be sealed")
    mac = _mac(secret, key, payload)
    sep = b"" if payload.rstrip() == b"{}" else b","
    return payload[:-1] + sep + b'"mac":"' + mac + b'"}'


def unseal(secret: bytes | None, key: str, payload: bytes) -> bytes:
    """The payload that was sealed for ``key``, its ``mac`` checked and removed.

    Parameters
    ----------
    secret
        The team's secret, or ``None`` for none.
    key
        The key expression the payload arrived on.
    payload
        The received JSON object, encoded.

    Raises
    ------
    WireError
        No ``mac`` field at the end of the object, or a ``mac`` that does not match (not
        sealed with the team's secret, or sealed for another key).
    """
    if secret is None:
        return payload
    if not isinstance(payload, bytes):
        payload = bytes(payload)
    m = _TAIL.fullmatch(payload[-_TAIL_LEN:])
    head = payload[:-_TAIL_LEN]
    if m is None or (head != b"{" and not head.endswith(b",")):
        raise WireError("not authenticated: no mac (the sender does not hold the team's secret)")
    body = (head if head == b"{" else head[:-1]) + b"}"
    if not hmac.compare_digest(m.group(1), _mac(secret, key, body)):
        raise WireError("not authenticated: the mac does not match (wrong secret or key)")
    return body


def instance_name(secret: bytes | None, agent: str) -> str:
    """A fresh name for one process of ``agent`` (its liveliness token
    ``agent/<id>/alive/<instance>``): 12 random hex digits, and with a secret a tag (32
    hex digits of an HMAC of the id and those digits) that proves the process holds it.

    Parameters
    ----------
    secret
        The team's secret, or ``None`` for none.
    agent
        The agent id.
    """
    nonce = secrets.token_hex(6)
    if secret is None:
        return nonce
    return f"{nonce}-{_tag(secret, agent, nonce)}"


def check_instance(secret: bytes | None, agent: str, instance: str) -> bool:
    """Whether ``instance`` is a name :func:`instance_name` made for ``agent`` with
    ``secret`` (always true without a secret).

    Parameters
    ----------
    secret
        The team's secret, or ``None`` for none.
    agent
        The agent id.
    instance
        The instance name read from a liveliness token.
    """
    if secret is None:
        return True
    nonce, _, tag = instance.partition("-")
    return hmac.compare_digest(tag.encode(), _tag(secret, agent, nonce).encode())


def _tag(secret: bytes, agent: str, nonce: str) -> str:
    msg = f"alive\n{agent}\n{nonce}".encode()
    return hmac.new(secret, msg, hashlib.sha256).hexdigest()[:32]


class Sealed:
    """A bus whose ``put`` seals every payload; everything else is the bus's.

    Parameters
    ----------
    bus
        Anything with ``put(key, payload)`` (a :class:`~mascot.runtime.bus.Bus`).
    secret
        The team's secret (None: payloads go unsealed).
    """

    def __init__(self, bus: Any, secret: bytes | None) -> None:
        self._inner = bus
        self.secret = secret

    def put(self, key: str, payload: bytes, *, best_effort: bool = False) -> None:
        """Publish ``payload`` on ``key``, sealed.

        Parameters
        ----------
        key
            The key expression.
        payload
            A JSON object, encoded.
        best_effort
            Publish it best effort (:meth:`~mascot.runtime.bus.Bus.put`).
        """
        self._inner.put(key, seal(self.secret, key, payload), best_effort=best_effort)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)
