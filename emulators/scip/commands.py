"""SCIP command handlers: one function per command symbol, each turning a command line into the
device's reply bytes and the state change it implies (docs/SCIP.md sections 1.4, 2 and 4).

The handlers read and change the device (a `context.Scanner`) through its plain attributes; timing (when a reply is
due) and streaming (the scan messages after an MD acknowledgement) live in `device.py`.
"""

from __future__ import annotations

from collections.abc import Callable

from emulators.scip import codec
from emulators.scip.codec import frame, info_line
from emulators.scip.context import Scanner

# Parameter length of each command (docs/SCIP.md 2): start(4) end(4) cluster(2) [interval(1)
# count(2)] for the data commands.
PARAM_LEN = {
    "VV": 0, "PP": 0, "II": 0, "BM": 0, "QT": 0, "RS": 0,
    "TM": 1, "SS": 6, "CR": 2, "HS": 1,
    "GD": 10, "GS": 10, "GE": 10, "MD": 13, "MS": 13, "ME": 13,
    "RB": 0, "%ST": 0,
}  # fmt: skip
# In time-adjust mode only these are served; anything else answers 0E, which is what urg_library
# expects for QT there (docs/SCIP.md 1.4, pitfall 2). RS keeps TM mode (docs/SCIP.md 2.5). Serving
# VV/PP/II there is INFERRED (the spec only says "other commands refused").
TM_MODE_COMMANDS = frozenset({"TM", "VV", "PP", "II", "RS", "%ST"})
# RB reboots only when a second one follows within this long ([SIM], [LX] `reboot`).
RB_WINDOW_S = 1.0
# %ST's state codes ([LX] `laser_states`): standby, time adjustment, single scan, multi scan,
# error detected.
ST_STANDBY, ST_TIME_ADJUST, ST_SINGLE, ST_MULTI, ST_ERROR = "000", "002", "003", "004", "900"
# Bit rates SS knows at all (docs/SCIP.md 2.7); the model's own subset decides 04.
SS_RATES = frozenset({19200, 38400, 57600, 115200, 250000, 500000, 750000})

Handler = Callable[[Scanner, bytes, bytes, float], bytes]


def _digits(b: bytes) -> int | None:
    return int(b) if b.isdigit() else None


def execute(dev: Scanner, line: bytes, now: float) -> bytes:
    """The reply to one command line (terminator and NULs already removed)."""
    if dev.scip_version == "1.1":
        return _execute_scip11(dev, line)
    cmd, sep, tag = line.partition(b";")
    if len(cmd) < 2:
        # Too short to hold a command symbol: "insufficient parameters 2" (INFERRED, docs/SCIP.md
        # 1.4 lists 0F without saying when it is used).
        return frame(line, b"0F")
    # The UST series' extra commands are `%` and two letters ([LX] `_send_cmd`).
    sym = cmd[:3 if cmd[:1] == b"%" else 2].decode("latin-1")
    if sym not in dev.model.commands or sym not in HANDLERS:
        return frame(line, b"0E")  # unknown, or unsupported on this model (pitfall 11)
    if sep and (bad := codec.tag_error(tag)) is not None:
        return frame(line, bad)
    if dev.time_adjust and sym not in TM_MODE_COMMANDS:
        return frame(line, b"0E")
    params = cmd[len(sym):]
    want = PARAM_LEN[sym]
    if len(params) < want:
        return frame(line, b"0C")  # too short ([SIM]'s rule, docs/SCIP.md 1.4)
    if len(params) > want:
        return frame(line, b"0D")  # longer, without a `;`
    return HANDLERS[sym](dev, line, params, now)


def _execute_scip11(dev: Scanner, line: bytes) -> bytes:
    # docs/SCIP.md 4 and pitfall 12: SCIP2.0 switches; V answers like SCIP 1.1 (unsummed lines,
    # INFERRED); anything else gets the one-character status E.
    if line == b"SCIP2.0":
        dev.scip_version = "2.0"
        return codec.frame_scip11(line, b"0")
    if line == b"V":
        fields = [f"{k}:{v}".encode("latin-1") for k, v in dev.model.vv]
        fields[3] = b"PROT:SCIP 1.1"
        return codec.frame_scip11(line, b"0", fields)
    return codec.frame_scip11(line, b"E")


# --- information ------------------------------------------------------------------------------


def _vv(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    return frame(line, b"00", [info_line(k, v) for k, v in dev.model.vv])


def _pp(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    return frame(line, b"00", [info_line(k, v) for k, v in dev.model.pp])


def _ii(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    m = dev.model
    if dev.motor_level == 0:
        scsp = m.scsp_default
    else:
        # UNVERIFIED text, in the `<level>...(<rpm>[rpm])` form hokuyoaist parses; the emulated
        # period stays at the standard speed (the real slow-down per level is not documented).
        scsp = f"Level {dev.motor_level:02d}({m.scan_rpm}[rpm])"
    if dev.error_code is not None:
        stat = f"Abnormal state, error {dev.error_code:02d}"
    else:
        stat = m.stat_ok
    if m.mesm_by_state is not None:  # the Ethernet models name the state ([SIM])
        mesm = m.mesm_by_state[2 if dev.streaming else 1 if dev.laser_on else 0]
    else:
        mesm = m.mesm if dev.laser_on else "IDLE"  # IDLE when off, as [WIKI] shows
    fields = [
        ("MODL", m.modl),
        ("LASR", "ON" if dev.laser_on else "OFF"),
        ("SCSP", scsp),
        ("MESM", mesm),
        ("SBPS", m.sbps(dev.bitrate)),
        ("TIME", f"{dev.timer_ms(now):06X}"),  # hex, same counter as TM1 (docs/SCIP.md 3.4)
        ("STAT", stat),
    ]
    return frame(line, b"00", [info_line(k, v) for k, v in fields])


# --- laser, reset, time -----------------------------------------------------------------------


def _bm(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    if dev.error_code is not None:
        return frame(line, b"01")  # laser malfunction (docs/SCIP.md 2.3)
    if dev.laser_on:
        return frame(line, b"02")
    dev.laser_on = True
    return frame(line, b"00")


def _qt(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    dev.stop_stream()
    dev.laser_on = False
    return frame(line, b"00")


def _rs(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    # Laser off, default motor speed and bit rate, timer reset (docs/SCIP.md 2.5).
    dev.stop_stream()
    dev.laser_on = False
    dev.motor_level = 0
    dev.bitrate = dev.model.default_bitrate
    dev.reset_timer(now)
    return frame(line, b"00")


def _tm(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    code = params.decode("latin-1")
    if code == "0":
        if dev.time_adjust:
            return frame(line, b"02")
        dev.stop_stream()
        dev.laser_on = False
        dev.time_adjust = True
        return frame(line, b"00")
    if code == "1":
        if not dev.time_adjust:
            return frame(line, b"04")  # per the spec; [SIM] says real ones answer anyway
        return frame(line, b"00", [codec.timestamp_line(dev.timer_ms(now))])
    if code == "2":
        if not dev.time_adjust:
            return frame(line, b"03")
        dev.time_adjust = False
        return frame(line, b"00")
    return frame(line, b"01")


def _st(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    """`%ST` (UST series): the sensor state as a 3-digit code with its sum ([LX] `laser_state`)."""
    if dev.error_code is not None:
        state = ST_ERROR
    elif dev.time_adjust:
        state = ST_TIME_ADJUST
    elif dev.streaming:
        state = ST_MULTI
    elif dev.laser_on:
        state = ST_SINGLE
    else:
        state = ST_STANDBY
    code = state.encode()
    return frame(line, b"00", [code + codec.checksum(code)])


def _rb(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    """RB: the first asks (01), a second within RB_WINDOW_S reboots: laser off, timer zeroed,
    defaults back ([SIM], [LX] `reboot`). The emulated reboot is at once (INFERRED: the real
    one takes about a second, with the link down)."""
    # The first RB's time is kept on the device itself (set here, read only here).
    last = getattr(dev, "rb_requested_at", None)
    if last is None or now - last > RB_WINDOW_S:
        dev.rb_requested_at = now  # type: ignore[attr-defined]
        return frame(line, b"01")
    dev.rb_requested_at = None  # type: ignore[attr-defined]
    dev.stop_stream()
    dev.laser_on = False
    dev.time_adjust = False
    dev.motor_level = 0
    dev.bitrate = dev.model.default_bitrate
    dev.reset_timer(now)
    return frame(line, b"00")


# --- link and motor ---------------------------------------------------------------------------


def _ss(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    rate = _digits(params)
    if rate is None:
        return frame(line, b"01")
    if rate not in SS_RATES:
        return frame(line, b"02")
    if rate == dev.bitrate:
        return frame(line, b"03")
    if rate not in dev.model.bitrates:
        return frame(line, b"04")
    dev.bitrate = rate  # over USB this changes nothing on the link (docs/SCIP.md 2.7 note 3)
    return frame(line, b"00")


def _cr(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    if not dev.model.cr_supported:
        return frame(line, b"04")  # UTM-30LX: CR00 -> 04T (docs/SCIP.md 2.8, VERIFIED)
    level = _digits(params)
    if level is None:
        return frame(line, b"01")
    if level == 99:
        level = 0
    if level > 10:
        return frame(line, b"02")
    if level == dev.motor_level:
        return frame(line, b"03")  # URG-04LX: CR00 -> 03S (VERIFIED)
    dev.motor_level = level
    return frame(line, b"00")


def _hs(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    if not dev.model.hs_supported:
        return frame(line, b"03")
    if params not in (b"0", b"1"):
        return frame(line, b"01")
    on = params == b"1"
    if on == dev.high_sensitivity:
        return frame(line, b"02")
    dev.high_sensitivity = on
    return frame(line, b"00")


# --- measurement ------------------------------------------------------------------------------


def _scan_params(dev: Scanner, params: bytes) -> tuple[bytes, tuple[int, ...]]:
    """Check start/end/cluster[/interval/count]; returns (status, values). Codes 01-07 in the
    order of docs/SCIP.md 2.12's MD table; end beyond the last step is 04, end < start 05."""
    fields = [(params[0:4], b"01"), (params[4:8], b"02"), (params[8:10], b"03")]
    if len(params) == 13:
        fields += [(params[10:11], b"06"), (params[11:13], b"07")]
    values = []
    for text, code in fields:
        v = _digits(text)
        if v is None:
            return code, ()
        values.append(v)
    start, end = values[0], values[1]
    if end > dev.model.last_step:
        return b"04", ()
    if start > end:
        return b"05", ()
    return b"00", tuple(values)


def _gd(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    status, v = _scan_params(dev, params)
    if status != b"00":
        return frame(line, status)
    if dev.error_code is not None:
        return frame(line, b"%02d" % dev.error_code)
    if not dev.laser_on:
        return frame(line, b"10")  # "Laser is off" (docs/SCIP.md 2.11)
    start, end, size = v
    kind = line[1:2].decode("latin-1")
    return frame(line, b"00", dev.single_scan_lines(kind, start, end, size, now))


def _md(dev: Scanner, line: bytes, params: bytes, now: float) -> bytes:
    status, v = _scan_params(dev, params)
    if status != b"00":
        return frame(line, status)
    if dev.error_code is not None:
        return frame(line, b"%02d" % dev.error_code)
    start, end, size, skip, count = v
    dev.start_stream(line[1:2].decode("latin-1"), line, start, end, size, skip, count, now)
    return frame(line, b"00")


HANDLERS: dict[str, Handler] = {
    "VV": _vv, "PP": _pp, "II": _ii, "BM": _bm, "QT": _qt, "RS": _rs, "TM": _tm,
    "SS": _ss, "CR": _cr, "HS": _hs,
    "GD": _gd, "GS": _gd, "GE": _gd, "MD": _md, "MS": _md, "ME": _md,
    "RB": _rb, "%ST": _st,
}  # fmt: skip
