"""One write per port per loop iteration, the horizontal scanner's port last (docs/CONTRACT.md,
"Lockstep"): what a lockstep rig's ptys are given during an iteration waits in each port
(`PtyPort.flush_pending`) and goes out at the iteration's end."""

from __future__ import annotations

from typing import Protocol


class Deferring(Protocol):
    """A port that holds its output until told (`emulators.pty.PtyPort`)."""

    def flush_pending(self) -> None: ...


class OutputBatch:
    """Ports with deferred output, flushed in the order they were first written to, except
    `last`, flushed after every other. The event loop calls `flush` at the end of every
    iteration (`EventLoop.add_flush`).

    `last` is the port whose message completes a navigator's frame (the horizontal scanner): a
    navigator takes in what the other links hold when that message is complete, so whatever
    they were given in the same iteration (a telemetry message at the scan's own instant) must
    be there before it, not raced against the navigator's reading of the scan."""

    def __init__(self, last: Deferring | None = None) -> None:
        self._ports: list[Deferring] = []
        self.last = last

    def add(self, port: Deferring) -> None:
        self._ports.append(port)

    def flush(self) -> None:
        if not self._ports:
            return
        ports, self._ports = self._ports, []
        held = None
        for port in ports:
            if port is self.last:
                held = port
            else:
                port.flush_pending()
        if held is not None:
            held.flush_pending()
