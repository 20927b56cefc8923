"""What the stub keeps per link (its encoder, parser, peers and streams) and the counters the
harness reads. Below the stub and its helpers, so all of them can name these types."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from emulators.pixhawk.links import Link, LinkFilter

M = mavlink
SYSID, COMPID = 1, 1


@dataclass
class Counters:
    """What the harness reads to see the link working."""

    vision: int = 0  # VISION_POSITION_ESTIMATE / ODOMETRY / ATT_POS_MOCAP received
    setpoints: int = 0  # SET_POSITION_TARGET_LOCAL_NED accepted
    bad_frames: int = 0  # bad CRC, bad length, unknown id, garbage runs
    bad_bytes: int = 0
    messages: int = 0  # valid messages received on all links
    commands: int = 0
    handler_errors: int = 0  # valid messages whose content a handler could not use
    rx: Counter = field(default_factory=Counter)  # per message type


class LinkState:
    """One link with its own MAVLink encoder (sequence numbers are per link, as in PX4), its
    own parser, its peers, and its streams."""

    def __init__(self, link: Link, kind: str, rates_hz: dict[int, float], now: float,
                 filter: LinkFilter | None = None) -> None:
        self.link = link
        self.kind = kind  # "companion" | "gcs"
        self.filter = filter  # what the bytes pass through both ways (an impairment), if any
        self.mav = M.MAVLink(None, srcSystem=SYSID, srcComponent=COMPID)
        self.parser = M.MAVLink(None, srcSystem=SYSID, srcComponent=COMPID)
        self.parser.robust_parsing = True
        self.peers: set[tuple[int, int]] = set()
        self.intervals: dict[int, float] = {k: 1.0 / v for k, v in rates_hz.items()}
        self.next_due: dict[int, float] = {k: now for k in rates_hz}
        self._first_due: float | None = None  # min(next_due), kept until next_due changes
        self.tx_counts: Counter = Counter()

    def first_due(self) -> float:
        """When the earliest stream message is due (inf with none); asked at every instant."""
        if self._first_due is None:
            self._first_due = min(self.next_due.values(), default=math.inf)
        return self._first_due

    def reschedule(self, msg_id: int, due: float) -> None:
        self.next_due[msg_id] = due
        self._first_due = None

    def transmit(self, data: bytes, now: float) -> None:
        """Bytes to the wire, through the filter if there is one."""
        if self.filter is None:
            self.link.send(data, now)
        else:
            self.filter.out(data, now, self.link.send)

    def set_interval(self, msg_id: int, interval_s: float | None, now: float) -> None:
        self._first_due = None
        if interval_s is None:
            self.intervals.pop(msg_id, None)
            self.next_due.pop(msg_id, None)
        else:
            self.intervals[msg_id] = interval_s
            self.next_due[msg_id] = now
