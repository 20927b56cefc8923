"""The scanner as the command handlers and the fault injector see it, as Protocols.

`ScipDevice` satisfies both; `commands` and `faults` import only these, so the device sits on top
of them and nothing below imports the device."""

from __future__ import annotations

from typing import Protocol

from emulators.pty import PtyPort
from emulators.scip.models import ScannerModel


class Scanner(Protocol):
    """What a command reads and changes (commands.py)."""

    model: ScannerModel
    scip_version: str
    laser_on: bool
    time_adjust: bool
    bitrate: int
    motor_level: int
    high_sensitivity: bool
    error_code: int | None

    @property
    def streaming(self) -> bool: ...

    def timer_ms(self, t: float) -> int: ...

    def reset_timer(self, now: float) -> None: ...

    def start_stream(self, kind: str, echo: bytes, start: int, end: int, cluster: int,
                     skip: int, count: int, now: float) -> None: ...

    def stop_stream(self) -> None: ...

    def single_scan_lines(self, kind: str, start: int, end: int, size: int,
                          now: float) -> list[bytes]: ...


class FaultTarget(Protocol):
    """What a fault changes when it fires (faults.py)."""

    port: PtyPort
    stalled_until: float
    error_code: int | None
    time_offset_ms: int

    @property
    def now(self) -> float: ...

    def emit(self, data: bytes, now: float) -> bool: ...

    def power_on(self, now: float) -> None: ...

    def stop_stream(self) -> None: ...
