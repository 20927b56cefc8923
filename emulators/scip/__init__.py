"""Hokuyo SCIP 2.0 scanner emulators (UTM-30LX, URG-04LX, URG-04LX-UG01) on a pty.

Harness-facing API:

- `ScipDevice(model, clock, *, link=None, source=None, seed=0, instant=False,
  time_offset_ms=0, on_scan_written=None, out_limit=65536, baud=None, sink=None)`: a `Device`
  for `emulators.loop`. `model` is a `ScannerModel` or a name in `MODELS`; `source` anything
  with `cast(times, angles) -> (range_m, weak)` (default: `room.DefaultRoom`); `instant` answers
  at once instead of on the next scan boundary; `sink` takes the output instead of the pty and
  `feed(bytes)` gives input without one (tests, replay). `port` is its `PtyPort` (`port.path`
  is the link a client opens; `port.tap` sees every byte each way).
- State: `laser_on`, `streaming`, `remaining_scans`, `scip_version`, `time_adjust`,
  `time_offset_ms`, `error_code`, `timer_ms(t)`; counters `scans_sent`, `scans_dropped`,
  `port.dropped_bytes`; the hook `on_scan_written(device, t)`.
- Faults (`device.faults`, each with `at=` simulated time): `drop_scans`, `corrupt_next`,
  `tear_next`, `insert_garbage`, `stall`, `disconnect`, `enter_error`, `clear_error`,
  `jump_time`; fired faults are listed in `faults.log`. Call them from the loop's thread (or
  before it runs): the device is not thread safe.

Modules: `codec` (wire format), `models` (per-model tables), `commands` (one handler per command),
`scan` (ranges to data lines), `device` (state, timing, streaming), `faults`, `room` (default
range source), `__main__` (the standalone command).
"""

from emulators.scip.device import ScipDevice
from emulators.scip.models import MODELS, ScannerModel, model_named

__all__ = ["MODELS", "ScannerModel", "ScipDevice", "model_named"]
