"""Real-time scan cadence: the median period of an MD stream, as a client on the pty sees it.

Both scanners stream at once (about 8 s in all). The figure is printed; the bound is loose
(5 ms) because a loaded CI machine must not fail it; the target is 0.5 ms.
"""

import statistics
import threading
import time

import pytest

from emulators.scip.codec import parse_reply

SCANS = 81  # 80 periods


def _measure(dev, c, cmd: bytes, out: dict) -> None:
    if dev.model.starts_scip11:
        c.send(b"SCIP2.0\n")
        c.read_message()
    c.reply(cmd)
    arrivals, stamps = [], []
    for _ in range(SCANS):
        r = parse_reply(c.read_message())
        arrivals.append(time.monotonic())
        stamps.append(r.timestamp)
    out["wall"] = statistics.median(b - a for a, b in zip(arrivals, arrivals[1:], strict=False))
    out["stamp"] = {b - a for a, b in zip(stamps, stamps[1:], strict=False)}
    out["n"] = len(arrivals) - 1


@pytest.mark.benchmark
def test_realtime_scan_period(scip, client):
    results: dict[str, dict] = {"UTM-30LX": {}, "URG-04LX": {}}
    cmds = {"UTM-30LX": b"MD0000108001000", "URG-04LX": b"MD0044072501000"}
    threads = []
    for model, out in results.items():
        dev, _ = scip(model, instant=False)
        c = client(dev.port.path, timeout=2.0)
        threads.append(threading.Thread(target=_measure, args=(dev, c, cmds[model], out)))
    for t in threads:
        t.start()
    for t in threads:
        t.join(20)
    for model, period_ms in (("UTM-30LX", 25.0), ("URG-04LX", 100.0)):
        out = results[model]
        assert out.get("n") == SCANS - 1, f"{model}: stream did not complete"
        median_ms = out["wall"] * 1000
        print(f"\n{model}: median scan period {median_ms:.3f} ms over {out['n']} periods "
              f"(target {period_ms} ms), timestamp steps {sorted(out['stamp'])} ms")
        assert abs(median_ms - period_ms) < 5.0
        assert out["stamp"] == {int(period_ms)}
