"""The Zenoh adapter: the one module of mascot that imports ``zenoh``.

:class:`Bus` is a Zenoh session reduced to what the runtime needs: put bytes on a key,
subscribe a callback to a key expression, liveliness tokens and their changes. No Zenoh
object leaks out: callbacks receive ``(key: str, payload: bytes)`` or
``(key: str, alive: bool)``.

Configuration (:class:`BusConfig`): peer mode, explicit endpoints (``tcp/127.0.0.1:7447``),
multicast scouting off unless asked for, and optionally a Zenoh configuration file (JSON5;
TLS, user/password authentication, access control: docs/runtime.md) that the explicit
settings are applied on top of. Publications are reliable with blocking congestion
control, so a lockstep run loses nothing on a busy machine (the runtime's fault model, not
Zenoh, drops messages); a publication asked for *best effort* (latest-value data, a field
robot's pose broadcast) is neither retransmitted nor waited for.

Links: a Zenoh session holds one transport per peer, and the transport may hold several
links (``transport/unicast/max_links``, :attr:`BusConfig.max_links`). Each message takes
the link whose reliability matches its own (Zenoh's transmission side selects by
reliability, then priority): with a ``tcp/`` and a ``udp/`` link to a peer, reliable
publications go over TCP and best-effort ones over UDP, where a lost datagram costs one
sample instead of a TCP retransmission stall. With one link, every message takes it.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from ..errors import MascotError

__all__ = ["BusConfig", "Bus", "BusError", "protocol_of"]

log = logging.getLogger(__name__)


CONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}
"""``connect/retry`` unless a configuration file is given."""


class BusError(MascotError):
    """The Zenoh session cannot be opened or configured."""


@dataclass(frozen=True)
class BusConfig:
    """How a process joins the team's Zenoh network.

    Attributes
    ----------
    connect
        Endpoints to connect to, e.g. ``("tcp/127.0.0.1:7447",)``.
    listen
        Endpoints to listen on.
    mode
        Zenoh mode: ``peer`` (default) or ``client`` (through a router).
    multicast_scouting
        Zenoh's multicast discovery (``scouting/multicast/enabled``); off by default so
        that processes find each other only through the explicit endpoints.
    config_file
        A Zenoh configuration file (JSON5) read first; the fields above override it.
    max_links
        Links per peer (``transport/unicast/max_links``); None: the file's or Zenoh's
        default (1). Both ends of a transport need more than one for a second link.
    settings
        Further Zenoh settings, ``(path, value)`` pairs such as
        ``("transport/unicast/open_timeout", 2000)``, applied last.
    """

    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    mode: str = "peer"
    multicast_scouting: bool = False
    config_file: Path | None = None
    max_links: int | None = None
    settings: tuple[tuple[str, Any], ...] = ()

    def zenoh_config(self) -> zenoh.Config:
        """The Zenoh configuration (an object of this module only)."""
        try:
            conf = (
                zenoh.Config.from_file(str(self.config_file))
                if self.config_file
                else zenoh.Config()
            )
            conf.insert_json5("mode", json.dumps(self.mode))
            if self.config_file is None:
                # retry a connection that failed (the other side not up yet) soon: processes
                # of a run start together (Zenoh's default starts at 1 s, doubling to 4 s)
                conf.insert_json5("connect/retry", json.dumps(CONNECT_RETRY))
            conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
            if self.connect:
                conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
            if self.listen:
                conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
            if self.max_links is not None:
                conf.insert_json5("transport/unicast/max_links", json.dumps(self.max_links))
            for path, value in self.settings:
                conf.insert_json5(path, json.dumps(value))
        except Exception as err:  # zenoh.ZError and file errors
            raise BusError(f"invalid Zenoh configuration: {err}") from None
        return conf


class Bus:
    """One Zenoh session. Close it (or use it as a context manager): a session left open
    keeps the interpreter from exiting."""

    def __init__(self, config: BusConfig) -> None:
        self.config = config
        try:
            self._session = zenoh.open(config.zenoh_config())
        except Exception as err:
            raise BusError(
                f"cannot open a Zenoh session ({err}); "
                f"endpoints {list(config.listen or config.connect)}"
            ) from None
        self._publishers: dict[str, Any] = {}
        self._handles: list[Any] = []
        self._lock = threading.Lock()
        self._closed = False

    # ------------------------------------------------------------ publish
    def put(
        self,
        key: str,
        payload: bytes,
        attachment: bytes | None = None,
        *,
        best_effort: bool = False,
    ) -> None:
        """Publish ``payload`` on ``key`` (express; reliable with blocking congestion
        control, or best effort).

        Parameters
        ----------
        key
            The key expression.
        payload
            The bytes to publish.
        attachment
            Bytes the sample carries beside its payload (Zenoh's attachment), if any.
        best_effort
            Publish best effort, dropped rather than waited for under congestion: for
            latest-value data, where the next sample replaces a lost one. It takes a
            best-effort link (``udp/``) to a peer that has one. A key keeps the kind of
            its first publication.
        """
        pub = self._publishers.get(key)
        if pub is None:
            with self._lock:
                pub = self._publishers.get(key)
                if pub is None:
                    cc, rel = (
                        (zenoh.CongestionControl.DROP, zenoh.Reliability.BEST_EFFORT)
                        if best_effort
                        else (zenoh.CongestionControl.BLOCK, zenoh.Reliability.RELIABLE)
                    )
                    pub = self._session.declare_publisher(
                        key, congestion_control=cc, reliability=rel, express=True
                    )
                    self._publishers[key] = pub
        if attachment is None:
            pub.put(payload)
        else:
            pub.put(payload, attachment=attachment)

    # ------------------------------------------------------------ subscribe
    def subscribe(
        self, key_expr: str, callback: Callable[[str, bytes], None]
    ) -> Callable[[], None]:
        """Call ``callback(key, payload)`` (on a Zenoh thread) for every sample on
        ``key_expr``. Exceptions in the callback are logged, never propagated. Returns a
        function that ends the subscription.

        Parameters
        ----------
        key_expr
            The key expression (wildcards allowed).
        callback
            Called as ``callback(key, payload)``.
        """

        def on_sample(sample: Any) -> None:
            try:
                callback(str(sample.key_expr), sample.payload.to_bytes())
            except Exception:  # a bad sample must never take the process down
                log.exception("callback for %s failed", key_expr)

        handle = self._session.declare_subscriber(key_expr, on_sample)
        self._handles.append(handle)

        def unsubscribe() -> None:
            if handle in self._handles:
                self._handles.remove(handle)
                handle.undeclare()

        return unsubscribe

    def zid(self) -> str:
        """The session's Zenoh id (its hex string)."""
        return str(self._session.zid())

    def links(self) -> list[str]:
        """The session's links now, one line each: ``<src> -> <dst> (<reliability>)``,
        e.g. ``udp/10.0.0.2:7447 -> udp/10.0.0.3:41234 (best effort)``."""
        out = []
        for link in self._session.info.links():
            rel = "reliable" if link.reliability == zenoh.Reliability.RELIABLE else "best effort"
            out.append(f"{link.src} -> {link.dst} ({rel})")
        return sorted(out)

    def wait_for_links(self, endpoints: Sequence[str], timeout: float) -> list[str]:
        """Wait until the session holds, for each protocol, at least as many links as
        ``endpoints`` name (those it connects to); the protocols still short after
        ``timeout`` seconds (empty: all are up).

        Parameters
        ----------
        endpoints
            The endpoints connected to (``tcp/...``, ``udp/...``).
        timeout
            Seconds to wait at most.
        """
        want = Counter(protocol_of(e) for e in endpoints)
        deadline = time.monotonic() + timeout
        while True:
            have = Counter(protocol_of(str(link.src)) for link in self._session.info.links())
            short = sorted(p for p, n in want.items() if have.get(p, 0) < n)
            if not short or time.monotonic() >= deadline:
                return short
            time.sleep(0.02)

    def declare_token(self, key: str) -> None:
        """A liveliness token on ``key``: present while this session lives.

        Parameters
        ----------
        key
            The token's key expression.
        """
        self._handles.append(self._session.liveliness().declare_token(key))

    def watch_liveliness(self, key_expr: str, callback: Callable[[str, bool], None]) -> None:
        """Call ``callback(key, alive)`` for tokens matching ``key_expr``: ``True`` when one
        appears (also for those already present), ``False`` when it goes (its session closed
        or its process died).

        Parameters
        ----------
        key_expr
            The key expression (wildcards allowed).
        callback
            Called as ``callback(key, alive)``.
        """

        def on_sample(sample: Any) -> None:
            try:
                callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)
            except Exception:
                log.exception("liveliness callback for %s failed", key_expr)

        self._handles.append(
            self._session.liveliness().declare_subscriber(key_expr, on_sample, history=True)
        )

    def tokens(self, key_expr: str, timeout: float = 1.0) -> list[str]:
        """Keys of the liveliness tokens matching ``key_expr`` present now.

        Parameters
        ----------
        key_expr
            The key expression (wildcards allowed).
        timeout
            How long to wait for the replies (s).
        """
        out = []
        for reply in self._session.liveliness().get(key_expr, timeout=timeout):
            try:
                ok = reply.ok
                if ok is not None:  # None: an error reply
                    out.append(str(ok.key_expr))
            except Exception:  # an error reply
                continue
        return out

    # ------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._session.close()
        except Exception:  # pragma: no cover - closing twice, or a dying process
            log.debug("closing the Zenoh session failed", exc_info=True)

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def protocol_of(locator: str) -> str:
    """The link protocol a Zenoh locator names (``tcp``, ``udp``, ``tls``, ...), lower case.

    Parameters
    ----------
    locator
        E.g. ``udp/10.0.0.2:7447``.
    """
    return locator.partition("/")[0].lower()


def endpoints(values: Sequence[str] | None) -> tuple[str, ...]:
    """Endpoints from the command line (comma-separated or repeated)."""
    out: list[str] = []
    for v in values or ():
        out.extend(x.strip() for x in v.split(",") if x.strip())
    return tuple(out)
