"""Hosts emulated by Linux network namespaces, for tests/test_field_netns.py.

:class:`Hub` builds one namespace per host (each robot, the recorder) and one hub
namespace, with a veth pair from each host into the hub: host ``i`` is ``198.18.i.2/30``
on its ``eth0``, the hub ``198.18.i.1`` on its side (named after the host), the host's
default route points at the hub (its TCP retransmission timeout capped at
:data:`RTO_MAX_MS` where the kernel allows it), and IP forwarding is OFF in the hub, so
no packet crosses from one host to another through the kernel: hosts reach each other only through
a process listening in the hub (the relay of tests/netns_relay.py). 198.18.0.0/15 is the
range set aside for network tests (RFC 2544); it exists only inside these namespaces,
which the hub creates with names unique to it (``mascot-<pid>-<tag>-<host>``) and removes
on :meth:`Hub.close` (a context manager: also when the test fails), killing the
processes it started in them; those die with the test's process in any case, and a new
hub removes the namespaces of a test process that is gone (killed before it could).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from mascot.runtime.launch import die_with_parent

__all__ = [
    "Hub",
    "NetnsUnavailable",
    "netns_problem",
    "netem_available",
    "RTO_MAX_FILE",
    "RTO_MAX_MS",
]

RTO_MAX_FILE = Path("/proc/sys/net/ipv4/tcp_rto_max_ms")
RTO_MAX_MS = 1000
"""The hosts' and the hub's longest TCP retransmission timeout (ms: the smallest the kernel
takes; its default is 120 000), where the kernel lets a namespace set it. A connection
whose link was down backs its timer off, doubling it at each lost try: after a 2 s
partition its next try comes up to about 2 s after the link is back, and one of those
tries lost to the relay's random loss doubles that again, so that a message sent seconds
after the heal waited behind it (a 0.9 s transit of robot time in one run). Capped, a
healed link is tried again within a second, as on a robot network whose stack is tuned
for it."""


class NetnsUnavailable(RuntimeError):
    """Network namespaces cannot be made here (not root, no ``ip``, or no kernel support)."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    p = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30, check=False)
    if check and p.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {p.stderr.strip() or p.returncode}")
    return p


def netns_problem() -> str | None:
    """Why this machine cannot run the namespace test (one line), or None when it can."""
    name = f"mascot-probe-{uuid.uuid4().hex[:8]}"
    try:
        p = _ip("netns", "add", name, check=False)
    except FileNotFoundError:
        return "the ip command (iproute2) is not installed"
    if p.returncode != 0:
        why = p.stderr.strip() or p.returncode
        return f"ip netns add failed: {why} (it needs root and a kernel with CONFIG_NET_NS)"
    _ip("netns", "del", name, check=False)
    return None


def netem_available(ns: str, dev: str) -> bool:
    """Whether the kernel offers ``netem`` (tried on ``dev`` in namespace ``ns`` and removed)."""
    try:
        p = subprocess.run(
            ["tc", "-n", ns, "qdisc", "add", "dev", dev, "root", "netem", "delay", "1ms"],
            capture_output=True,
            text=True,
            check=False,
        )
    except FileNotFoundError:  # no tc program: no netem to use
        return False
    if p.returncode != 0:
        return False
    subprocess.run(["tc", "-n", ns, "qdisc", "del", "dev", dev, "root"], check=False)
    return True


class Hub:
    """A hub namespace and one namespace per host, linked to it.

    Parameters
    ----------
    hosts
        The hosts' names (short: letters and digits; a host's link is named after it in
        the hub).
    """

    def __init__(self, hosts: Sequence[str]) -> None:
        remove_stale()
        tag = f"{os.getpid()}-{uuid.uuid4().hex[:4]}"
        self.hub = f"mascot-{tag}-hub"
        self.ns = {h: f"mascot-{tag}-{h}" for h in hosts}
        self.index = {h: i + 1 for i, h in enumerate(hosts)}
        self.procs: list[subprocess.Popen[bytes]] = []
        self._files: list[IO[bytes]] = []
        self._made: list[str] = []
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------ addresses
    def address(self, host: str) -> str:
        """The host's own address (on its ``eth0``)."""
        return f"198.18.{self.index[host]}.2"

    def hub_address(self, host: str) -> str:
        """The hub's address on ``host``'s link (where the relay listens for it)."""
        return f"198.18.{self.index[host]}.1"

    # ------------------------------------------------------------ building
    def _build(self) -> None:
        for ns in (self.hub, *self.ns.values()):
            _ip("netns", "add", ns)
            self._made.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        self._sysctl(self.hub, "net/ipv4/ip_forward", "0")
        if RTO_MAX_FILE.exists():  # Linux 6.15 and later
            for ns in (self.hub, *self.ns.values()):
                self._sysctl(ns, "net/ipv4/tcp_rto_max_ms", str(RTO_MAX_MS))
        for h, ns in self.ns.items():
            _ip(
                "link",
                "add",
                "eth0",
                "netns",
                ns,
                "type",
                "veth",
                "peer",
                "name",
                h,
                "netns",
                self.hub,
            )
            _ip("-n", ns, "addr", "add", f"{self.address(h)}/30", "dev", "eth0")
            _ip("-n", self.hub, "addr", "add", f"{self.hub_address(h)}/30", "dev", h)
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", self.hub, "link", "set", h, "up")
            _ip("-n", ns, "route", "add", "default", "via", self.hub_address(h))

    def _sysctl(self, ns: str, key: str, value: str) -> None:
        subprocess.run(
            ["ip", "netns", "exec", ns, "sh", "-c", f"echo {value} > /proc/sys/{key}"],
            check=True,
            timeout=30,
        )

    def sysctl(self, ns: str, key: str) -> str:
        """``/proc/sys/<key>`` in namespace ``ns``."""
        return self.read(ns, f"/proc/sys/{key}").strip()

    def read(self, ns: str, path: str) -> str:
        """A file as seen from namespace ``ns`` (``/proc/net/...`` is the namespace's)."""
        return subprocess.run(
            ["ip", "netns", "exec", ns, "cat", path],
            capture_output=True,
            text=True,
            check=True,
            timeout=30,
        ).stdout

    def tcp_retransmits(self, ns: str) -> int:
        """TCP segments retransmitted in namespace ``ns`` so far (``RetransSegs``)."""
        lines = [
            ln.split()
            for ln in self.read(ns, "/proc/net/snmp").splitlines()
            if ln.startswith("Tcp:")
        ]
        head, values = lines[0], lines[1]
        return int(values[head.index("RetransSegs")])

    def udp_datagrams(self, ns: str) -> tuple[int, int]:
        """UDP datagrams sent and received in namespace ``ns`` so far (``OutDatagrams``,
        ``InDatagrams``)."""
        lines = [
            ln.split()
            for ln in self.read(ns, "/proc/net/snmp").splitlines()
            if ln.startswith("Udp:")
        ]
        head, values = lines[0], lines[1]
        return int(values[head.index("OutDatagrams")]), int(values[head.index("InDatagrams")])

    def listening(self, ns: str, port: int) -> bool:
        """Whether a TCP socket listens on ``port`` in namespace ``ns``."""
        for line in self.read(ns, "/proc/net/tcp").splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.split(":")[1], 16) == port:  # 0A: LISTEN
                return True
        return False

    def peers(self, ns: str) -> set[str]:
        """The remote IPv4 addresses of the established TCP connections in namespace ``ns``."""
        out = set()
        for line in self.read(ns, "/proc/net/tcp").splitlines()[1:]:
            remote, state = line.split()[2], line.split()[3]
            if state == "01":  # ESTABLISHED; the address is 4 bytes, little-endian hex
                out.add(".".join(str(b) for b in reversed(bytes.fromhex(remote.split(":")[0]))))
        return out

    # ------------------------------------------------------------ links
    def cut(self, host: str) -> None:
        """Take ``host``'s link down at the hub (the host is cut off)."""
        _ip("-n", self.hub, "link", "set", host, "down")

    def heal(self, host: str) -> None:
        """Bring ``host``'s link up again (its routes as before)."""
        _ip("-n", self.hub, "link", "set", host, "up")
        _ip("-n", self.ns[host], "route", "replace", "default", "via", self.hub_address(host))

    # ------------------------------------------------------------ processes
    def start(
        self, ns: str, cmd: Sequence[str], log: Path, env: dict[str, str] | None = None
    ) -> subprocess.Popen[bytes]:
        """Run ``cmd`` in namespace ``ns`` (its own session), output to ``log``."""
        fh = open(log, "ab")
        self._files.append(fh)
        p = subprocess.Popen(
            ["ip", "netns", "exec", ns, *cmd],
            stdin=subprocess.DEVNULL,
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=die_with_parent,  # ip netns exec execs: the command dies with us
            env=env,
        )
        self.procs.append(p)
        return p

    def stop(self, p: subprocess.Popen[Any], timeout: float = 10.0) -> int:
        """SIGTERM ``p``'s session, SIGKILL it after ``timeout``; its exit status."""
        if p.poll() is None:
            _signal(p, signal.SIGTERM)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                _signal(p, signal.SIGKILL)
                p.wait(timeout)
        return int(p.returncode)

    # ------------------------------------------------------------ teardown
    def close(self) -> None:
        """Kill what was started here and remove every namespace made (idempotent)."""
        for p in self.procs:
            if p.poll() is None:
                _signal(p, signal.SIGKILL)
                p.wait(10)
        self.procs.clear()
        for fh in self._files:
            fh.close()
        self._files.clear()
        for ns in self._made:
            _ip("netns", "del", ns, check=False)
        self._made.clear()

    def __enter__(self) -> Hub:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_NAME = re.compile(r"^mascot-(\d+)-[0-9a-f]{4}-\w+$")


def remove_stale() -> None:
    """Remove the namespaces of hubs whose test process is gone."""
    p = _ip("netns", "list", check=False)
    for line in p.stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        m = _NAME.match(name)
        if m and not os.path.exists(f"/proc/{m.group(1)}"):
            _ip("netns", "del", name, check=False)


def _signal(p: subprocess.Popen[Any], sig: int) -> None:
    try:
        os.killpg(p.pid, sig)
    except OSError:
        pass
