"""A lockstep hold: simulated time stands still until a condition is met, or until a wall-clock
timeout that the loop counts as a stall (emulators/loop.py, `EventLoop.hold`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

# Wall seconds between looks at a hold's condition when no bytes arrive to prompt one (the
# loop's idle wake).
LOOK_S = 0.005


@dataclass
class Hold:
    """Simulated time stands still until `released()` or the wall timeout (a stall)."""

    released: Callable[[], bool]
    timeout_s: float
    deadline: float = 0.0
    label: str = ""
    # Wall seconds between looks at `released()` when no bytes arrive to prompt one: a hold
    # released by something other than bytes (a navigator going quiet) wants a shorter one.
    poll_s: float = LOOK_S
    on_timeout: Callable[[], None] | None = None

    def joined(self, other: Hold) -> Hold:
        """One hold for two asked at one instant (a scan written, a port unplugged): released
        once both are. Both conditions are looked at every time, since one may act once met."""
        def released() -> bool:
            a, b = self.released(), other.released()
            return a and b

        def on_timeout() -> None:
            for h in (self, other):
                if h.on_timeout is not None:
                    h.on_timeout()

        return Hold(released, max(self.timeout_s, other.timeout_s),
                    max(self.deadline, other.deadline), f"{self.label}; {other.label}",
                    min(self.poll_s, other.poll_s), on_timeout)
