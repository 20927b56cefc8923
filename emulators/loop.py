"""One clock and one single-threaded scheduler for every emulated device.

Devices never read the wall clock: they read `SimClock.now` and tell the loop when their next event
is due. The loop relates simulated time to the wall in one of three modes:

- `realtime`: sleeps (in `select`) until the wall reaches the next event;
- `accelerated`: the same, `speed` times faster;
- in both, with `lead_s` > 0, events run that many wall seconds before their time and ports hand
  their output to an `emitter.Emitter`, which writes it at its time (`wall_at`);
- `lockstep`: never sleeps for time; it jumps from event to event. A `hold` (set by the harness
  after each horizontal scan) stops simulated time until the navigator has answered, or until a
  wall-clock timeout that is counted as a stall.

Readiness of ptys and sockets is polled with `selectors`; bytes that arrive are stamped with the
current simulated time. Lockstep suits navigators that time themselves from sensor timestamps.
With `read_only_while_held`, a connected client's hang-up is taken in only during a hold that its
last bytes leave standing (emulators/hangups.py), as its bytes are only read during holds.
"""

from __future__ import annotations

import selectors
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol

from emulators.hangups import HangUps
from emulators.hold import LOOK_S, Hold
from emulators.instants import InstantBatch, Runner

MODES = ("realtime", "accelerated", "lockstep")
# While nothing is due, the loop still wakes this often (wall seconds) to poll pty hang-ups.
IDLE_WAKE_S = LOOK_S


class SimClock:
    """Simulated time in seconds since the start of the run. Only the loop moves it."""

    def __init__(self, start: float = 0.0) -> None:
        self.now = start


class Device(Protocol):
    """What the loop needs from a device (an emulator, the plant, the recorder's sampler)."""

    def next_event_time(self) -> float | None: ...

    def advance(self, now: float) -> None: ...

    def selector_events(self) -> list[tuple[int, int]]: ...

    def on_ready(self, fd: int, events: int, now: float) -> None: ...

    def poll_connection(self, now: float) -> None: ...


class LoopDevice:
    """A `Device` that does nothing until told otherwise: no events, no fds, no connection to
    watch. Subclasses override what they use (timed ones `next_event_time` and `advance`,
    those with fds `selector_events` and `on_ready`)."""

    def next_event_time(self) -> float | None:
        return None

    def advance(self, now: float) -> None:
        pass

    def selector_events(self) -> list[tuple[int, int]]:
        return []

    def on_ready(self, fd: int, events: int, now: float) -> None:
        pass

    def poll_connection(self, now: float) -> None:
        pass


@dataclass
class LoopStats:
    iterations: int = 0
    events: int = 0
    holds: int = 0
    stalls: int = 0
    stall_times: list[float] = field(default_factory=list)
    max_lag_s: float = 0.0  # realtime modes: how far the loop fell behind the wall


class EventLoop:
    def __init__(
        self,
        clock: SimClock | None = None,
        mode: str = "realtime",
        speed: float = 1.0,
        wall: Callable[[], float] = time.monotonic,
        read_only_while_held: bool = False,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"timing mode {mode!r}: expected one of {', '.join(MODES)}")
        if mode == "accelerated" and not speed > 0:
            raise ValueError(f"speed {speed!r}: expected a positive factor")
        self.clock = clock or SimClock()
        self.mode = mode
        self.speed = 1.0 if mode == "realtime" else speed
        # Realtime modes: how far (wall seconds) events run ahead of their time. Only for ports
        # whose output an emitter holds back until its time (emulators/emitter.py).
        self.lead_s = 0.0
        self._wall = wall
        self._devices: list[Device] = []
        self._devices_changed = 0  # a batch that saw the list change ends
        self._hold: Hold | None = None
        self._wall0 = wall()
        self._sim0 = self.clock.now
        self._sel = selectors.DefaultSelector()
        self._registered: dict[int, tuple[int, Device]] = {}
        self.stats = LoopStats()
        self.on_stall: Callable[[Hold, float], None] | None = None
        # Lockstep: what a navigator sends while simulated time runs would be stamped with
        # whatever instant the loop had reached when it arrived, and that depends on how fast
        # this machine is. Read only while time stands still (a hold), so every byte is taken
        # in at an instant set by the data: the hold it arrived in, or the next one.
        self.read_only_while_held = read_only_while_held and mode == "lockstep"
        # Called at the end of every iteration: deferred output goes out (`pty.OutputBatch`).
        self._flushes: list[Callable[[], None]] = []
        # Lockstep with reads only while held: hang-ups too (emulators/hangups.py).
        self._hangups = HangUps()
        self._batch: InstantBatch | None = None

    def add(self, device: Device) -> None:
        self._devices.append(device)
        self._devices_changed += 1

    def remove(self, device: Device) -> None:
        self._devices.remove(device)
        self._devices_changed += 1

    def batch_while_alone(self, devices: Device | Iterable[Device],
                          unobserved: Callable[[], bool], steady: Iterable[Device] = (),
                          ahead: Callable[[float | None], None] | None = None,
                          runner: Runner | None = None,
                          horizon: Callable[[], float] | None = None) -> None:
        """Lockstep: run the events of `devices` (the plant's fixed steps, the autopilot's
        streams, the truth sampler) one instant after another in one iteration while only they
        are due and `unobserved()` says nothing outside the loop would act on the instants in
        between (whoever calls `run_once` checks its state only between iterations). Each instant
        is dispatched exactly as an iteration of its own would be; what is skipped between them
        is the readiness poll, which in lockstep without a hold only depends on the wall clock,
        and the flush: their output goes out at the end of the batch, one tap per instant, in
        one write per port. `run(until=...)` may then pass `until` by a batch.

        `steady` devices are those whose next event time nothing the members do can change
        (they act on their own events and on bytes read, and a batch reads none): the batch asks
        them once, not at every instant.

        `ahead(horizon)` is called as a batch starts, with the earliest event of a device
        outside it (inf if none): nothing from outside acts on the members before then, so a
        member may compute its events up to it in advance; `ahead(None)` as the batch ends,
        whatever ended it, so that nothing computed in advance outlives it.

        `runner`, a member, takes a stretch of instants at which it alone is due in one call,
        before `horizon()`: the simulated time up to which `unobserved()` stays true while
        only members act (emulators/instants.py)."""
        members = (devices,) if not isinstance(devices, Iterable) else tuple(devices)
        self._batch = InstantBatch(frozenset(map(id, members)), unobserved,
                                   frozenset(map(id, steady)), ahead, runner, horizon)

    def add_flush(self, flush: Callable[[], None]) -> None:
        """`flush()` runs at the end of every iteration, before the loop next waits."""
        self._flushes.append(flush)

    def hold(self, released: Callable[[], bool], timeout_s: float, label: str = "",
             poll_s: float = IDLE_WAKE_S, on_timeout: Callable[[], None] | None = None) -> None:
        """Lockstep only: freeze simulated time until `released()` (checked as bytes arrive, and
        every `poll_s` of wall time); `on_timeout()` when it ends as a stall instead. A hold
        asked while one stands joins it: time moves once both are released."""
        if self.mode != "lockstep":
            return
        hold = Hold(released, timeout_s, self._wall() + timeout_s, label, poll_s, on_timeout)
        self._hold = hold if self._hold is None else self._hold.joined(hold)
        self.stats.holds += 1

    @property
    def holding(self) -> bool:
        return self._hold is not None

    def close(self) -> None:
        self._sel.close()

    # --- one iteration ---------------------------------------------------------------------

    def _next_due(self) -> float | None:
        times = [t for d in self._devices if (t := d.next_event_time()) is not None]
        return min(times) if times else None

    def _sim_from_wall(self) -> float:
        return self._sim0 + (self._wall() - self._wall0 + self.lead_s) * self.speed

    def wall_at(self, t: float) -> float:
        """The wall instant (the loop's wall clock) simulated time `t` belongs to in the realtime
        modes, without the lead: when an emitter writes what was sent at `t`."""
        return self._wall0 + (t - self._sim0) / self.speed

    def _sync_selector(self) -> None:
        wanted: dict[int, tuple[int, Device]] = {}
        for d in self._devices:
            for fd, ev in d.selector_events():
                wanted[fd] = (ev, d)
        for fd in list(self._registered):
            if fd not in wanted:
                self._sel.unregister(fd)
                self._hangups.forget(fd)
                del self._registered[fd]
        for fd, (ev, d) in wanted.items():
            old = self._registered.get(fd)
            if old is None:
                self._sel.register(fd, ev)
                self._hangups.watch(fd)
            elif old[0] != ev:
                self._sel.modify(fd, ev)
            self._registered[fd] = (ev, d)

    def run_once(self) -> None:
        """Wait for I/O or the next event (as the mode allows), then dispatch both."""
        try:
            self._iterate()
        finally:
            for flush in self._flushes:
                flush()

    def _iterate(self) -> None:
        self.stats.iterations += 1
        now = self.clock.now
        deferred = self.read_only_while_held
        listening = {id(d) for _ev, d in self._registered.values()} if deferred else ()
        # With reads only while held, a connected device's hang-up waits for a hold
        # (emulators/hangups.py); one without a client may see one arrive at any time.
        self._poll_connections(listening, now)
        due = self._next_due()
        self._sync_selector()

        if self._hold is not None:
            if self._hold.released():
                self._hold = None
            elif self._wall() >= self._hold.deadline:
                stalled, self._hold = self._hold, None
                self.stats.stalls += 1
                self.stats.stall_times.append(now)
                if self.on_stall is not None:
                    self.on_stall(stalled, now)
                if stalled.on_timeout is not None:
                    stalled.on_timeout()

        if self._hold is not None:
            timeout = min(self._hold.poll_s, max(0.0, self._hold.deadline - self._wall()))
        elif self.mode == "lockstep":
            timeout = 0.0 if due is not None else IDLE_WAKE_S
        else:
            wall_due = (
                IDLE_WAKE_S if due is None else (due - self._sim_from_wall()) / self.speed
            )
            timeout = min(IDLE_WAKE_S, max(0.0, wall_due))

        ready = self._sel.select(timeout) if self._registered else _sleep(timeout)
        # Bytes arriving now are stamped with the simulated time they arrived at, which never
        # passes the next due event (that event has not happened yet).
        if self.mode == "lockstep" or self._hold is not None:
            t_io = self.clock.now
        else:
            t_io = max(self.clock.now, self._sim_from_wall())
            if due is not None:
                t_io = min(t_io, due)
            self.clock.now = t_io
        defer_reads = self.read_only_while_held and self._hold is None
        for key, events in ready:
            entry = self._registered.get(key.fd)
            if defer_reads:
                events &= ~selectors.EVENT_READ  # still written to: output never waits
            if entry is not None and events:
                entry[1].on_ready(key.fd, events, t_io)

        if self._hold is not None and deferred:
            # A client that opened its port before writing what releases the hold (a scanner
            # opened again, then the answer to a scan) is seen at this hold, not at whichever
            # iteration looked next: the hold may depend on it (a handshake to wait for).
            self._poll_connections(listening, t_io)
        if self._hold is not None and self._hold.released():
            self._hold = None
        if self._hold is not None and self.read_only_while_held:
            if self._hangups.look(self._registered, self._devices, self._hold.released, t_io):
                self._hold = None
        if self._hold is not None or due is None:
            return
        if self.mode != "lockstep":
            wall_sim = self._sim_from_wall()
            if wall_sim < due:
                return
            self.stats.max_lag_s = max(self.stats.max_lag_s, (wall_sim - due) / self.speed)
        self.clock.now = max(self.clock.now, due)
        self.dispatch()
        if self._batch is not None and self.mode == "lockstep":
            self._batch.run(self, self._devices)

    def _poll_connections(self, listening: set[int] | tuple[()], now: float) -> None:
        """Each device's connection looked at, but those whose hang-ups wait for a hold."""
        for d in self._devices:
            if id(d) not in listening:
                d.poll_connection(now)

    @property
    def devices_version(self) -> int:
        """Changes whenever a device is added or removed (a batch then ends)."""
        return self._devices_changed

    def dispatch(self, devices: Iterable[Device] | None = None) -> None:
        """One instant: every device due at the clock's time advances, in the loop's order."""
        self.stats.events += 1
        for d in list(self._devices) if devices is None else devices:
            t = d.next_event_time()
            if t is not None and t <= self.clock.now:
                d.advance(self.clock.now)
                # A device may ask to hold here (for example a scan was just written): the
                # others' events at this same instant still run, in order, before time stands
                # still.

    def run(self, until: float | None = None, stop: Callable[[], bool] | None = None) -> None:
        """Run until simulated time reaches `until`, or `stop()` is true."""
        while True:
            if stop is not None and stop():
                return
            if until is not None and self.clock.now >= until and not self.holding:
                return
            self.run_once()

    def resync_wall(self) -> None:
        """Re-anchor wall and simulated time (after a pause, or when starting to pace)."""
        self._wall0 = self._wall()
        self._sim0 = self.clock.now


def _sleep(timeout: float) -> list:
    if timeout > 0:
        time.sleep(timeout)
    return []


class Periodic(LoopDevice):
    """A device that calls `fn(now)` every `period` seconds of simulated time, from `start`."""

    def __init__(self, period: float, fn: Callable[[float], None], start: float = 0.0) -> None:
        self.period = period
        self.fn = fn
        self._n = 0
        self._start = start

    def next_event_time(self) -> float | None:
        # Computed from a counter, not by adding periods, so the phase never drifts.
        return self._start + self._n * self.period

    def advance(self, now: float) -> None:
        while self.next_event_time() <= now + 1e-12:
            t = self.next_event_time()
            self._n += 1
            self.fn(t)
