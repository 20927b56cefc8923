"""The autopilot as its helpers see it: the state and operations `commands`, `dispatch`,
`flight`, `handlers` and `streams` use, as a Protocol. `PixhawkStub` satisfies it; the helpers import only
this, so the stub sits on top of them and nothing below imports the stub."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators.pixhawk.control import PositionController, Setpoint
from emulators.pixhawk.failures import FailureHost
from emulators.pixhawk.framing import Fields
from emulators.pixhawk.linkstate import Counters, LinkState

Message = mavlink.MAVLink_message


class Autopilot(FailureHost, Protocol):
    controller: PositionController
    counters: Counters
    links: list[LinkState]
    t_boot: float
    on_companion_message: Callable[[Message, float], None] | None
    last_handler_error: str
    # Modes, arming and the setpoint the outer loop tracks (flight.py).
    armed: bool
    has_gyro: bool
    main_mode: int
    sub_mode: int
    setpoint: Setpoint | None
    last_setpoint_t: float | None
    hold_target: Setpoint | None
    home: np.ndarray | None
    armed_at: float | None
    was_airborne: bool
    landed_since: float | None
    pos_lost_since: float | None
    reject_offboard_until: float

    # Sending and receiving.
    def send(self, lk: LinkState, msg: Message, now: float) -> None: ...

    def send_heartbeat(self, now: float, only: LinkState | None = None) -> None: ...

    def handle(self, lk: LinkState, m: Message, now: float) -> None: ...

    def send_fields(self, lk: LinkState, fields: Fields, now: float) -> None: ...

    def send_message(self, lk: LinkState, msg_id: int, now: float) -> bool: ...

    def send_param(self, lk: LinkState, index: int, now: float) -> None: ...

    def heartbeat_message(self, lk: LinkState) -> Message: ...

    def targets_us(self, m: Message) -> bool: ...

    def on_param_changed(self, name: str) -> None: ...

    # State the streams and the outer loop read.
    def boot_ms(self, now: float) -> int: ...

    def true_ned(self) -> tuple[np.ndarray, float]: ...

    def estimated_position(self) -> tuple[np.ndarray, np.ndarray]: ...

    def estimated_state(self) -> tuple[tuple[float, ...], tuple[float, ...]]: ...

    def estimated_yaw(self) -> float: ...

    def reported_attitude(self, now: float) -> tuple[float, float, float, list[float]]: ...

    def reported_imu(self, now: float) -> tuple[list[float], list[float]]: ...

    def landed_state(self) -> int: ...

    def arming_blocker(self, now: float) -> str | None: ...

    def set_home(self) -> None: ...

    # Modes and arming.
    def offboard_signal_fresh(self, now: float) -> bool: ...

    def set_mode(self, main: int, sub: int, now: float, reason: str = "") -> None: ...

    def set_armed(self, armed: bool, now: float, reason: str = "") -> None: ...
