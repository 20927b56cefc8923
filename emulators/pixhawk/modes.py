"""PX4 flight modes as they travel in HEARTBEAT.custom_mode (main << 16 | sub << 24)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

MANUAL, ALTCTL, POSCTL, AUTO, ACRO, OFFBOARD, STABILIZED = 1, 2, 3, 4, 5, 6, 7
AUTO_READY, AUTO_TAKEOFF, AUTO_LOITER, AUTO_MISSION, AUTO_RTL, AUTO_LAND = 1, 2, 3, 4, 5, 6

# (main, sub) -> the name PX4's commander prints.
NAMES: dict[tuple[int, int], str] = {
    (POSCTL, 0): "POSCTL",
    (OFFBOARD, 0): "OFFBOARD",
    (AUTO, AUTO_LOITER): "AUTO.LOITER",
    (AUTO, AUTO_LAND): "AUTO.LAND",
    (AUTO, AUTO_TAKEOFF): "AUTO.TAKEOFF",
}
SUPPORTED = set(NAMES)


def custom_mode(main: int, sub: int) -> int:
    return (main << 16) | (sub << 24)


def split_custom_mode(value: int) -> tuple[int, int]:
    return (value >> 16) & 0xFF, (value >> 24) & 0xFF


def base_mode(main: int, armed: bool) -> int:
    """The base_mode flags PX4 sets for a main mode (custom-mode flag always)."""
    flags = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    if main in (AUTO, OFFBOARD):
        flags |= (mavlink.MAV_MODE_FLAG_AUTO_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
                  | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED)
    elif main in (POSCTL, ALTCTL, MANUAL, STABILIZED):
        flags |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    return flags
