"""Lost, corrupted and late MAVLink messages on the companion link: a `LinkFilter` the stub is
given (`PixhawkStub(..., companion_filter=LinkImpairment(rng))`), transparent while inactive.

The stub writes one message per send, and the navigator's bytes arrive in the chunks the pty
delivers, so loss and corruption act on whole messages going out and on chunks coming in.
Latency holds the autopilot's messages back on simulated time (a Timeline on the loop: the stub
adds this device after its own) and keeps their order. Only the way to the navigator is delayed:
in lockstep the harness waits for the navigator's answer to each scan, which a delay on the way
back would hold forever. Randomness comes from the generator it is handed, drawn only for bytes
that pass while it is active.
"""

from __future__ import annotations

import math

import numpy as np

from emulators.pixhawk.links import Deliver
from emulators.timeline import Timeline, TimelineDevice

# Late bytes go out when the loop reaches their time (the loop's own slack for "due").
LATE_TOLERANCE_S = 1e-12


class LinkImpairment(TimelineDevice):
    """Set `loss`, `corrupt` (probabilities), `latency_s` and `until` (active while now < until);
    `both_ways` also spoils what the navigator sends. `lost` and `corrupted` count what it did."""

    def __init__(self, rng: np.random.Generator) -> None:
        super().__init__(Timeline(LATE_TOLERANCE_S, stamp="now"))
        self.rng = rng
        self.loss = 0.0
        self.corrupt = 0.0
        self.latency_s = 0.0
        self.until = -math.inf
        self.both_ways = False  # loss and corruption also on what the navigator sends
        self.lost = 0
        self.corrupted = 0
        self._last_due = -math.inf

    def active(self, now: float) -> bool:
        return now < self.until

    def _spoil(self, data: bytes) -> bytes | None:
        if self.loss and self.rng.random() < self.loss:
            self.lost += 1
            return None
        if self.corrupt and self.rng.random() < self.corrupt and data:
            b = bytearray(data)
            i = int(self.rng.integers(0, len(b)))
            b[i] ^= 1 << int(self.rng.integers(0, 8))
            self.corrupted += 1
            return bytes(b)
        return data

    # --- LinkFilter ------------------------------------------------------------------------------

    def out(self, data: bytes, now: float, send: Deliver) -> None:
        active = self.active(now)
        spoiled = self._spoil(data) if active else data
        if spoiled is None:
            return
        delay = self.latency_s if active else 0.0
        if delay <= 0 and not len(self.timeline):
            send(spoiled, now)
            return
        # Late bytes keep their order: none overtakes what is already waiting.
        due = max(now + delay, self._last_due)
        self._last_due = due
        self.timeline.at(due, lambda t, data=spoiled: send(data, t), "late")

    def into(self, data: bytes, now: float, deliver: Deliver) -> None:
        spoiled = self._spoil(data) if self.active(now) and self.both_ways else data
        if spoiled is not None:
            deliver(spoiled, now)
