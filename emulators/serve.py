"""Serve devices on an event loop until SIGINT or SIGTERM, then close them: the one way every
standalone emulator (and `hil devices`) ends, so a Ctrl-C or a `kill` always removes the links.

    serve(loop, [dev.close, loop.close], ready=print_ready_line)

`ready` runs once the handlers are in place (a parent that signals as soon as it reads the ready
line must find them there). The ptys in `paced` write through an emitter while served (each
write at its own time, emulators/emitter.py); it ends after the closers. To catch signals while
the devices are still being built too, enter `StopSignals` first and hand it over:

    with StopSignals() as stop:
        dev = build_devices()
        serve(loop, [dev.close, loop.close], stop=stop, ready=print_ready_line)
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence
from types import FrameType, TracebackType

from emulators.emitter import pace
from emulators.loop import EventLoop
from emulators.pty import PtyPort

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """While entered, the signals set a flag instead of ending the process; call it to read the
    flag. The previous handlers come back on exit (after whatever closing ran inside)."""

    def __init__(self, signals: Sequence[int] = SIGNALS) -> None:
        self.signals = tuple(signals)
        self.received: int | None = None  # the first signal that asked to stop
        self._old: dict[int, object] = {}

    def __call__(self) -> bool:
        return self.received is not None

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if self.received is None:
            self.received = signum

    def __enter__(self) -> StopSignals:
        for s in self.signals:
            self._old[s] = signal.signal(s, self._on_signal)
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)  # type: ignore[arg-type]
        self._old.clear()


def serve(loop: EventLoop, closers: Sequence[Callable[[], None]] = (), *,
          stop: StopSignals | None = None, ready: Callable[[], None] | None = None,
          paced: Sequence[PtyPort] = ()) -> None:
    """Call `ready()`, run `loop` until a stop signal, then call `closers` in order (also if
    `ready` or the loop raised). With `stop` given its handlers are the caller's (entered already);
    otherwise they are installed for the call and restored after the closers ran."""
    if stop is None:
        with StopSignals() as own:
            serve(loop, closers, stop=own, ready=ready, paced=paced)
        return
    emitter = pace(loop, paced) if paced and loop.mode != "lockstep" else None
    try:
        if ready is not None:
            ready()
        loop.run(stop=stop)
    finally:
        try:
            for close in closers:
                close()
        finally:
            if emitter is not None:
                emitter.stop()
