"""What a replay may be asked, checked before anything runs: a bad value is a one-line usage
error (exit 2), never a replay that ends in a meaningless score."""

from __future__ import annotations

import math
from dataclasses import dataclass

from harness.errors import UsageError
from harness.logs import Bound

DEFAULT_MAX_ATE_M = 0.5
SENSORS = ("all", "laser-only")
# --sweep-s bounds: SCAN is a whole number of rpm, at least 1; 60000 rpm is far beyond any scanner.
MIN_SWEEP_S, MAX_SWEEP_S = 0.001, 60.0


@dataclass(frozen=True)
class ReplayOptions:
    max_ate_m: float = DEFAULT_MAX_ATE_M
    alpha_deg: float | None = None  # None: from the log, else 90
    scan_order_hz: float | None = None  # --timestamps scan-order RATE
    start: Bound | None = None
    end: Bound | None = None
    sensors: str = "all"  # "laser-only" withholds odometry and IMU
    sweep_s: float | None = None  # --sweep-s: one revolution of the recorded sensor; None: the log's
    stall_timeout_s: float = 5.0

    def check(self) -> ReplayOptions:
        """Raises UsageError naming the first bad value."""
        if not (math.isfinite(self.max_ate_m) and self.max_ate_m > 0):
            raise UsageError(f"--max-ate {self.max_ate_m:g}: must be a positive number of metres")
        if self.alpha_deg is not None and not (math.isfinite(self.alpha_deg) and 0 < self.alpha_deg <= 180):
            raise UsageError(f"--alpha {self.alpha_deg:g}: the wall grid angle must be in (0, 180] degrees")
        if self.scan_order_hz is not None and not (
                math.isfinite(self.scan_order_hz) and 0 < self.scan_order_hz <= 1000):
            raise UsageError(f"--timestamps scan-order {self.scan_order_hz:g}: the rate must be in "
                             "(0, 1000] Hz")
        if self.sensors not in SENSORS:
            raise UsageError(f"--sensors {self.sensors!r}: expected one of {', '.join(SENSORS)}")
        if self.sweep_s is not None and not (
                math.isfinite(self.sweep_s) and MIN_SWEEP_S <= self.sweep_s <= MAX_SWEEP_S):
            raise UsageError(f"--sweep-s {self.sweep_s:g}: one revolution of the scanner must take "
                             f"{MIN_SWEEP_S:g} to {MAX_SWEEP_S:g} seconds")
        if not (math.isfinite(self.stall_timeout_s) and self.stall_timeout_s > 0):
            raise UsageError(f"stall timeout {self.stall_timeout_s:g} s: must be positive")
        s, e = self.start, self.end
        if s is not None and e is not None and s.index == e.index and e.value <= s.value:
            unit = "scan" if s.index else " s"
            raise UsageError(f"--end {e.value:g}{unit} is not after --start {s.value:g}{unit}")
        return self


def parse_bound(flag: str, text: str | None) -> Bound | None:
    """`--start`/`--end` as a Bound, or UsageError."""
    if text is None:
        return None
    try:
        return Bound.parse(text)
    except ValueError as e:
        raise UsageError(f"{flag} {e}") from None


def parse_timestamps(words: list[str] | None) -> float | None:
    """`--timestamps recorded` (None) or `--timestamps scan-order RATE` (the rate)."""
    if not words or words == ["recorded"]:
        return None
    if len(words) == 2 and words[0] == "scan-order":
        try:
            return float(words[1])
        except ValueError:
            raise UsageError(f"--timestamps scan-order {words[1]!r}: the rate is not a number") from None
    raise UsageError(f"--timestamps {' '.join(words)}: expected 'recorded' or 'scan-order RATE'")
