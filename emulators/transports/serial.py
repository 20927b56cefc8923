"""A device on an existing serial line, opened with pyserial: a USB-serial adapter wired to the
onboard computer's UART or adapter, a USB gadget port (`/dev/ttyGS0`, which the onboard
computer sees as a `/dev/ttyACM*`), or one end of a pty pair in tests.

It has the interface of `emulators.pty.PtyPort` that the devices use, so a device built for a
pty serves the line unchanged. Differences from a pty (docs/WIRING.md 2):

- a serial line has no "client opened it": the port counts as connected from the moment it is
  opened (one connect) until the line fails (EIO, hang-up: an adapter unplugged), after which it
  is reopened every REOPEN_S of simulated time;
- with a bit rate (`serial:DEVICE:BAUD`) output is paced at the line's throughput, 10 bits per
  byte in bursts of 64 bytes, so the emulator never fills the kernel's buffer faster than the
  wire drains it (a real UART paces anyway; a gadget port or a pty would not). Without one it is
  not paced (USB moves bytes at USB speed).
"""

from __future__ import annotations

import errno
import os
import select
from collections.abc import Callable

import serial

from emulators.outqueue import OutQueue, Tap
from emulators.transports.queue import QueuedPort

REOPEN_S = 0.2  # simulated seconds between attempts to reopen a failed line
OPEN_BAUD = 115200  # set on the line when no rate is given (a gadget port ignores it)


class SerialDevicePort(QueuedPort):
    """One existing serial device. Not thread safe: driven by one event loop."""

    def __init__(
        self,
        device: str,
        baud: int | None = None,
        *,
        out_limit: int = 65536,
        on_bytes: Callable[[bytes, float], None] | None = None,
        on_connect: Callable[[float], None] | None = None,
        on_disconnect: Callable[[float], None] | None = None,
        tap: Tap | None = None,
    ) -> None:
        self.device = device
        self.baud = baud
        self.on_bytes = on_bytes
        self.on_connect = on_connect
        self.on_disconnect = on_disconnect
        self.tap = tap
        self.out = OutQueue(out_limit, baud)
        self.rx_bytes = 0
        self.connects = 0
        self.connected = False
        self.failures = 0
        self._ser: serial.Serial | None = None
        self._fd: int | None = None
        self._announced = False  # on_connect runs at the first poll, when the time is known
        self._retry_at = 0.0
        self._unplugged = False
        self._open()  # the first open must work: a wrong path is the caller's error

    # --- lifecycle -------------------------------------------------------------------------

    def _open(self) -> None:
        ser = serial.Serial(self.device, baudrate=self.baud or OPEN_BAUD, timeout=0,
                            write_timeout=0)
        self._ser = ser
        self._fd = ser.fileno()
        os.set_blocking(self._fd, False)
        self.connected = True
        self.connects += 1
        self._announced = False

    @property
    def path(self) -> str:
        return f"serial:{self.device}" + (f":{self.baud}" if self.baud else "")

    @property
    def slave_path(self) -> str:
        return self.device

    @property
    def is_open(self) -> bool:
        return self._ser is not None

    def describe(self) -> dict:
        return {"url": self.path, "device": self.device, "baud": self.baud}

    def _lose(self, now: float | None) -> None:
        ser, self._ser, self._fd = self._ser, None, None
        self.out.clear()
        was = self.connected
        self.connected = False
        if ser is not None:
            ser.close()
        if was and now is not None:
            self.failures += 1
            self._retry_at = now + REOPEN_S
            if self.on_disconnect is not None and self._announced:
                self.on_disconnect(now)

    def close(self) -> None:
        self._lose(None)
        self._unplugged = True

    def unplug(self, now: float) -> None:
        """A fault: the line goes dead until `replug` (the device itself stays)."""
        self._lose(now)
        self._unplugged = True

    def replug(self) -> None:
        self._unplugged = False
        self._retry_at = 0.0

    def __enter__(self) -> SerialDevicePort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- connection state ------------------------------------------------------------------

    def poll_connection(self, now: float) -> None:
        if self._fd is None:
            if self._unplugged or now < self._retry_at:
                return
            try:
                self._open()
            except (serial.SerialException, OSError):
                self._retry_at = now + REOPEN_S
                return
        if not self._announced:
            self._announced = True
            if self.on_connect is not None:
                self.on_connect(now)
        assert self._fd is not None
        p = select.poll()
        p.register(self._fd, select.POLLIN | select.POLLHUP | select.POLLERR)
        revents = 0
        for _fd, ev in p.poll(0):
            revents |= ev
        if revents & (select.POLLHUP | select.POLLERR):
            self._read_available(now)
            self._lose(now)

    # --- data --------------------------------------------------------------------------------

    def _fileno(self) -> int | None:
        return self._fd

    def _raw_write(self, chunk: bytes) -> int:
        assert self._fd is not None
        return os.write(self._fd, chunk)

    def _write_failed(self, now: float) -> None:
        self._lose(now)

    def _read_available(self, now: float) -> None:
        while self._fd is not None:
            try:
                data = os.read(self._fd, 65536)
            except BlockingIOError:
                return
            except OSError as e:
                if e.errno in (errno.EIO, errno.ENODEV, errno.ENXIO, errno.EBADF):
                    self._lose(now)
                    return
                raise
            if not data:
                return
            self._received(data, now)

