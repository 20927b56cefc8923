"""Where a device's bytes go, chosen by one string (docs/WIRING.md 1):

- `tcp:HOST:PORT` (`tcp:HOST`, `tcp:PORT`, `tcp://...`): a TCP server port as Hokuyo's Ethernet
  models offer (default port 10940), one client at a time (`TcpPort`); `?second=wait` keeps a
  second client waiting instead of letting it take over. HOST defaults to 127.0.0.1; any other
  address, 0.0.0.0 included, is bound only when written out.
- `serial:DEVICE[:BAUD]`: an existing serial device opened with pyserial, paced at BAUD when one
  is given (`SerialDevicePort`).
- `pty:PATH`, or a path: a pseudo-terminal with PATH as its stable symlink (`PtyPort`), what
  every device has used so far; `pty:` alone means no symlink.

Every port has what a device uses of `PtyPort`: `write`, `on_bytes`/`on_connect`/
`on_disconnect`, `connected`/`connects`, the loop's Device methods, `close`, `path`.
`attach(device, link)` moves a device built on a pty (a `ScipDevice`) onto another port, keeping
its callbacks, so the device's code does not change.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from emulators.pty import PtyPort
from emulators.transports.serial import SerialDevicePort
from emulators.transports.tcp import DEFAULT_PORT, SECOND_POLICIES, TcpPort

__all__ = ["LinkSpec", "Port", "PtyPort", "SerialDevicePort", "TcpPort", "TransportError",
           "attach", "make_port", "parse_link"]


class TransportError(ValueError):
    """A link string that names no transport (says which and why)."""


class Port(Protocol):
    on_bytes: Callable[[bytes, float], None] | None
    on_connect: Callable[[float], None] | None
    on_disconnect: Callable[[float], None] | None
    connected: bool
    connects: int

    @property
    def path(self) -> str: ...

    def write(self, data: bytes, now: float) -> bool: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class LinkSpec:
    kind: str  # "tcp", "serial" or "pty"
    target: str  # host, device or symlink path ("" for a pty without a link)
    number: int | None = None  # TCP port, or serial bit rate
    second: str = "takeover"

    @property
    def url(self) -> str:
        if self.kind == "tcp":
            return f"tcp:{self.target}:{self.number}"
        if self.kind == "serial":
            return f"serial:{self.target}" + (f":{self.number}" if self.number else "")
        return f"pty:{self.target}"


def _tcp(rest: str, link: str) -> LinkSpec:
    rest, _, query = rest.partition("?")
    second = "takeover"
    if query:
        key, _, value = query.partition("=")
        if key != "second" or value not in SECOND_POLICIES:
            raise TransportError(f"link {link!r}: the only option is ?second=takeover|wait")
        second = value
    host, sep, port = rest.rpartition(":")
    if not sep:
        host, port = (("", rest) if rest.isdigit() else (rest, ""))
    if port and not port.isdigit():
        raise TransportError(f"link {link!r}: expected tcp:HOST:PORT")
    host = host or "127.0.0.1"
    if host == "localhost":
        host = "127.0.0.1"
    return LinkSpec("tcp", host, int(port) if port else DEFAULT_PORT, second)


def _with_baud(rest: str) -> tuple[str, int | None]:
    head, sep, tail = rest.rpartition(":")
    if sep and tail.isdigit() and head:
        return head, int(tail)
    return rest, None


def parse_link(link: str | os.PathLike[str]) -> LinkSpec:
    """The transport a link string names (see the module docstring)."""
    text = os.fspath(link)
    scheme, sep, rest = text.partition(":")
    if sep and rest.startswith("//"):
        rest = rest[2:]
    if scheme == "tcp" and sep:
        return _tcp(rest, text)
    if scheme == "serial" and sep:
        device, baud = _with_baud(rest)
        if not device:
            raise TransportError(f"link {text!r}: expected serial:DEVICE[:BAUD]")
        return LinkSpec("serial", device, baud)
    if scheme == "pty" and sep:
        return LinkSpec("pty", rest)
    if text and ":" not in text:
        return LinkSpec("pty", text)
    raise TransportError(f"link {text!r}: expected tcp:HOST:PORT, serial:DEVICE[:BAUD], "
                         "pty:PATH or a path")


def make_port(link: str | os.PathLike[str], *, out_limit: int = 65536, baud: int | None = None,
              on_bytes: Callable[[bytes, float], None] | None = None,
              on_connect: Callable[[float], None] | None = None,
              on_disconnect: Callable[[float], None] | None = None) -> PtyPort | TcpPort | SerialDevicePort:
    """The port a link string names. `baud` paces a pty (an RS-232 model); a serial link's own
    rate wins over it."""
    spec = parse_link(link)
    cb = {"on_bytes": on_bytes, "on_connect": on_connect, "on_disconnect": on_disconnect}
    if spec.kind == "tcp":
        return TcpPort(spec.target, DEFAULT_PORT if spec.number is None else spec.number,
                       out_limit=out_limit,
                       second=spec.second, **cb)
    if spec.kind == "serial":
        return SerialDevicePort(spec.target, spec.number or baud, out_limit=out_limit, **cb)
    return PtyPort(spec.target or None, out_limit=out_limit, baud=baud, **cb)


class _HasPort(Protocol):
    port: PtyPort


def attach(device: _HasPort, link: str | os.PathLike[str]) -> None:
    """Move `device` (built on a pty, for example `ScipDevice(..., link=None)`) onto the port
    `link` names, with the same callbacks; the pty it had is closed. A pty link keeps a pty."""
    old = device.port
    port = make_port(link, out_limit=old.out_limit, baud=old.baud, on_bytes=old.on_bytes,
                     on_connect=old.on_connect, on_disconnect=old.on_disconnect)
    port.tap = old.tap
    old.close()
    device.port = port  # type: ignore[assignment]
