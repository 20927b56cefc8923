"""Byte links of the stub, all made by one factory from a connection string.

Forms (pymavlink's and MAVSDK's spellings both work):
- `udpout:HOST:PORT` / `udpout://HOST:PORT`: PX4-SITL style. Bind a local loopback port (0 picks
  one, or `local_port=`) and send to HOST:PORT; anyone who writes to the local port is a peer too.
- `udpin:HOST:PORT` / `udpin://HOST:PORT` / `udp:HOST:PORT`: listen there; every address heard
  from becomes a peer and gets everything sent (several clients on one link work).
- a device path, `serial:PATH[:BAUD]` or `serial://PATH:BAUD`: a pty (`PtyPort`) with PATH as its
  stable symlink (`pty:` alone, or an empty path, means no symlink), as every run has used;
  `pty:PATH[:BAUD]` says so explicitly.
- `serial:DEVICE[:BAUD]` where DEVICE exists and is a character device that is not one of our
  own pty links (a symlink into /dev/pts is a stale link and is replaced by a new pty): that
  existing device opened with pyserial (a USB-serial adapter to the onboard computer's UART,
  a USB gadget port), output paced at BAUD (`DeviceSerialLink`, docs/WIRING.md 2).
- `tcp:HOST:PORT` / `tcp://HOST:PORT`: a TCP server, one client at a time, a new one taking over
  (PX4 offers MAVLink over TCP the same way; `TcpLink`).

Only loopback addresses are accepted unless `allow_nonlocal=True`. Every link has a `tap`
(direction "rx"/"tx", bytes, simulated time) for the recorder, and `on_bytes(data, now)` set by
the stub. Each is a Device of the EventLoop (sockets and the pty master are watched there).
"""

from __future__ import annotations

import errno
import ipaddress
import os
import selectors
import socket
import stat
from collections.abc import Callable
from typing import Protocol

from emulators.loop import Device, LoopDevice
from emulators.pty import PtyPort
from emulators.transports import SerialDevicePort, TcpPort

Tap = Callable[[str, bytes, float], None]
Deliver = Callable[[bytes, float], None]  # bytes and the simulated time they pass at


class Link(Protocol):
    url: str
    on_bytes: Callable[[bytes, float], None] | None
    tap: Tap | None

    def send(self, data: bytes, now: float) -> None: ...

    def close(self) -> None: ...

    def describe(self) -> dict: ...

    def next_event_time(self) -> float | None: ...

    def advance(self, now: float) -> None: ...

    def selector_events(self) -> list[tuple[int, int]]: ...

    def on_ready(self, fd: int, events: int, now: float) -> None: ...

    def poll_connection(self, now: float) -> None: ...


class LinkFilter(Device, Protocol):
    """Something the stub's bytes pass through on one link (an impairment): `out` gets what the
    stub sends and calls `send` with what goes on the wire (now, later or never), `into` gets
    what arrived and calls `deliver` with what the stub should read. It is a device of the loop
    too, so it can act later (`LoopDevice` gives the no-op defaults)."""

    def out(self, data: bytes, now: float, send: Deliver) -> None: ...

    def into(self, data: bytes, now: float, deliver: Deliver) -> None: ...


class LinkError(ValueError):
    """A connection string that cannot be made into a link (says which and why)."""


def _check_host(host: str, allow_nonlocal: bool) -> str:
    host = host or "127.0.0.1"
    if host == "localhost":
        host = "127.0.0.1"
    try:
        addr = ipaddress.ip_address(host)
    except ValueError as e:
        raise LinkError(f"host {host!r}: expected a numeric IPv4 address") from e
    if not addr.is_loopback and not allow_nonlocal:
        raise LinkError(f"host {host!r}: only loopback is allowed (pass allow_nonlocal=True)")
    return host


class UdpLink(LoopDevice):
    """A UDP socket with a set of peers. Sends never block: a full buffer drops and counts."""

    def __init__(self, mode: str, host: str, port: int, *, local_port: int = 0,
                 tap: Tap | None = None, allow_nonlocal: bool = False) -> None:
        if mode not in ("in", "out"):
            raise LinkError(f"udp mode {mode!r}: expected 'in' or 'out'")
        host = _check_host(host, allow_nonlocal)
        self.mode = mode
        self.tap = tap
        self.on_bytes: Callable[[bytes, float], None] | None = None
        self.peers: list[tuple[str, int]] = []
        self.dropped = 0
        self.tx_bytes = 0
        self.rx_bytes = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        if mode == "in":
            self.sock.bind((host, port))
        else:
            self.sock.bind(("127.0.0.1" if not allow_nonlocal else "0.0.0.0", local_port))
            self.peers.append((host, port))
        self.local = self.sock.getsockname()
        self.url = f"udp{mode}:{host}:{port if mode == 'out' else self.local[1]}"
        self.heard: set[tuple[str, int]] = set()  # addresses something arrived from

    # What the harness asks of a link's port (DeviceGate): a UDP link is "connected" once a
    # datagram has arrived from someone, and counts each address it heard from.
    @property
    def port(self) -> UdpLink:
        return self

    @property
    def connected(self) -> bool:
        return bool(self.heard)

    @property
    def connects(self) -> int:
        return len(self.heard)

    @property
    def path(self) -> str:
        return self.url

    def send(self, data: bytes, now: float) -> None:
        if self.sock.fileno() < 0:
            return
        for peer in self.peers:
            try:
                self.sock.sendto(data, peer)
            except OSError as e:
                # Nobody listening yet (ICMP refusals) or a full buffer: a lost datagram.
                if e.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENOBUFS):
                    raise
                self.dropped += 1
                continue
            self.tx_bytes += len(data)
            if self.tap is not None:
                self.tap("tx", data, now)

    def close(self) -> None:
        self.sock.close()

    def describe(self) -> dict:
        return {"url": self.url, "local": f"{self.local[0]}:{self.local[1]}",
                "peers": [f"{h}:{p}" for h, p in self.peers]}

    def selector_events(self) -> list[tuple[int, int]]:
        return [] if self.sock.fileno() < 0 else [(self.sock.fileno(), selectors.EVENT_READ)]

    def on_ready(self, fd: int, events: int, now: float) -> None:
        for _ in range(256):  # bounded, so one flooding peer cannot starve the loop
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as e:
                if e.errno == errno.ECONNREFUSED:
                    continue  # an earlier send was refused; nothing to read
                raise
            if addr not in self.peers:
                self.peers.append(addr)
            self.heard.add(addr)
            self.rx_bytes += len(data)
            if self.tap is not None:
                self.tap("rx", data, now)
            if self.on_bytes is not None:
                self.on_bytes(data, now)


class PortLink:
    """MAVLink over any byte port of emulators.transports (a pty, a TCP server, an existing
    serial device): the stub's side of the port's callbacks."""

    port: PtyPort | TcpPort | SerialDevicePort
    url: str

    def _init_callbacks(self) -> None:
        self.on_bytes: Callable[[bytes, float], None] | None = None
        self.on_connect: Callable[[float], None] | None = None

    @property
    def tap(self) -> Tap | None:
        return self.port.tap

    @tap.setter
    def tap(self, fn: Tap | None) -> None:
        self.port.tap = fn

    @property
    def path(self) -> str:
        return self.port.path

    def _rx(self, data: bytes, now: float) -> None:
        if self.on_bytes is not None:
            self.on_bytes(data, now)

    def _connected(self, now: float) -> None:
        if self.on_connect is not None:
            self.on_connect(now)

    def send(self, data: bytes, now: float) -> None:
        self.port.write(data, now)

    def close(self) -> None:
        self.port.close()

    def describe(self) -> dict:
        return {"url": self.url, "path": self.port.path, "pty": self.port.slave_path}

    def next_event_time(self) -> float | None:
        return self.port.next_event_time()

    def advance(self, now: float) -> None:
        self.port.advance(now)

    def selector_events(self) -> list[tuple[int, int]]:
        return self.port.selector_events()

    def on_ready(self, fd: int, events: int, now: float) -> None:
        self.port.on_ready(fd, events, now)

    def poll_connection(self, now: float) -> None:
        self.port.poll_connection(now)


class SerialLink(PortLink):
    """The companion link: MAVLink over a pty, optionally behind a stable symlink."""

    def __init__(self, symlink: str | None = None, *, baud: int | None = None,
                 tap: Tap | None = None) -> None:
        self._init_callbacks()
        self.baud_nominal = baud
        self.port = PtyPort(symlink or None, tap=tap, on_bytes=self._rx,
                            on_connect=self._connected)
        self.url = f"serial:{self.port.path}:{baud or 921600}"


class DeviceSerialLink(PortLink):
    """The companion link on an existing serial device (pyserial), paced at `baud`."""

    def __init__(self, device: str, *, baud: int | None = None, tap: Tap | None = None) -> None:
        self._init_callbacks()
        self.baud_nominal = baud
        self.port = SerialDevicePort(device, baud, on_bytes=self._rx, on_connect=self._connected)
        self.port.tap = tap
        self.url = self.port.path

    def describe(self) -> dict:
        return {"url": self.url, "path": self.port.path, "device": self.port.device}


class TcpLink(PortLink):
    """The companion link as a TCP server (one client, a new one takes over)."""

    def __init__(self, host: str, port: int, *, tap: Tap | None = None,
                 allow_nonlocal: bool = False) -> None:
        self._init_callbacks()
        self.port = TcpPort(_check_host(host, allow_nonlocal), port, on_bytes=self._rx,
                            on_connect=self._connected)
        self.port.tap = tap
        self.url = self.port.path

    def describe(self) -> dict:
        return {"url": self.url, "path": self.port.path, "peer": self.port.describe()["peer"]}


def is_existing_device(path: str) -> bool:
    """Whether `path` is an existing serial device to open with pyserial, rather than the place
    for a pty's stable link: a character device, reached directly or through a symlink that
    does not point into /dev/pts (such a link is an emulator's, stale or live)."""
    try:
        if os.path.islink(path) and os.path.realpath(path).startswith("/dev/pts/"):
            return False
        return stat.S_ISCHR(os.stat(path).st_mode)
    except OSError:
        return False


def _host_port(rest: str, url: str) -> tuple[str, int]:
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        raise LinkError(f"link {url!r}: expected HOST:PORT after the scheme")
    return host, int(port)


def make_link(url: str, *, tap: Tap | None = None, allow_nonlocal: bool = False,
              local_port: int = 0) -> UdpLink | PortLink:
    """One factory for every link the stub serves (see the module docstring for the forms)."""
    scheme, sep, rest = url.partition(":")
    if sep and rest.startswith("//"):
        rest = rest[2:]
    if scheme in ("udpout", "udpin", "udp") and sep:
        host, port = _host_port(rest, url)
        mode = "out" if scheme == "udpout" else "in"
        return UdpLink(mode, host, port, local_port=local_port, tap=tap,
                       allow_nonlocal=allow_nonlocal)
    if scheme == "tcp" and sep:
        host, port = _host_port(rest, url)
        return TcpLink(host, port, tap=tap, allow_nonlocal=allow_nonlocal)
    if scheme in ("serial", "pty") and sep:
        path, baud = rest, None
        head, sep2, tail = rest.rpartition(":")
        if sep2 and tail.isdigit():
            path, baud = head, int(tail)
        if scheme == "serial" and path and is_existing_device(path):
            return DeviceSerialLink(path, baud=baud, tap=tap)
        return SerialLink(path or None, baud=baud, tap=tap)
    if scheme == "pty" and not sep:
        return SerialLink(None, tap=tap)
    if url.startswith("/") or url.startswith("."):
        path, baud = url, None
        head, sep2, tail = url.rpartition(":")
        if sep2 and tail.isdigit():
            path, baud = head, int(tail)
        return SerialLink(path, baud=baud, tap=tap)
    raise LinkError(f"link {url!r}: expected udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, "
                    "serial:PATH[:BAUD], pty:PATH or a device path")
