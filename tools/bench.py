"""`make bench`: every figure of docs/BENCHMARKS.md, measured side by side in one run.

- per-scan localization cost of orthonav (its criterion bench and its own timing over runs)
  against the peers' matchers on the same scans (estimate-only runs: identical flights);
- accuracy (ATE, heading RMSE) of each navigator in estimate-only runs of every fixture, with and
  without fast yaw;
- the paper's figures 4-6: translation from points, lines and both on office_loop;
- the harness itself: lockstep speed per fixture; in real time, scan period jitter, the stub's
  attitude rate and the latency from a scan's last byte to the setpoint that answers it.

Nothing here is a timed assertion: it prints and writes figures.
"""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))  # run as a script from the checkout: `python tools/bench.py`

import numpy as np  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from harness.fixtures import DEFAULT_NAV, REPO, find_scenario  # noqa: E402
from harness.render import render_world  # noqa: E402
from harness.rig import Rig  # noqa: E402
from harness.run import RunOptions, RunResult, run_scenario  # noqa: E402
from harness.scenario import Scenario, Spin  # noqa: E402
from harness.trajectory import Trajectory  # noqa: E402

FIXTURES = ("office_loop", "imav2014", "corridor", "hall45", "clutter", "tables", "spin")
PEER = (f"env PYTHONPATH={REPO} {sys.executable} -m examples.peers.{{mod}} --lidar-h {{{{lidar_h}}}} "
        "--lidar-v {{lidar_v}} --mavlink {{mavlink}} --mission {{mission}} --alpha {{alpha}} "
        "--rate {{rate}} --trajectory-out {{workdir}}/peer.tum")
NAVIGATORS = {
    "orthonav": DEFAULT_NAV + " --localize-only",
    "kiss-icp": PEER.format(mod="kiss_icp_nav"),
    "small_gicp": PEER.format(mod="gicp_nav"),
}
FAST_YAW = Spin(((0.0, 60.0),))  # a steady 60 deg/s turn for the whole flight


def _cost_ms(res: RunResult) -> tuple[float, float]:
    """(median, p99) per-scan cost in ms as the navigator reported it on stderr."""
    text = (res.out / "nav" / "nav.stderr").read_text(errors="replace")
    m = re.search(r"median (\d+) us, p99 (\d+) us", text)
    if m:
        return int(m.group(1)) / 1000, int(m.group(2)) / 1000
    m = re.search(r"matcher median ([\d.]+) ms, p99 ([\d.]+) ms", text)
    if m:
        return float(m.group(1)), float(m.group(2))
    return math.nan, math.nan


def _run(sc: Scenario, nav: str | None, out: Path, **kw: object) -> RunResult:
    return run_scenario(sc, RunOptions(nav=nav, out=out, quiet=True, golden=False, **kw))


def estimate_only(tmp: Path) -> list[dict]:
    rows = []
    for name in FIXTURES:
        base = find_scenario(name)
        for yaw in ("normal", "fast yaw"):
            sc = dataclasses.replace(base, estimate_only=True,
                                     spin=FAST_YAW if yaw == "fast yaw" else base.spin)
            for nav, cmd in NAVIGATORS.items():
                res = _run(sc, cmd, tmp / f"eo-{name}-{yaw.replace(' ', '')}-{nav}")
                med, p99 = _cost_ms(res)
                m = res.metrics
                rows.append({"scenario": name, "yaw": yaw, "navigator": nav, "ate_rmse_m": m["ate_rmse_m"],
                             "heading_rmse_deg": m["heading_rmse_deg"], "cost_ms": med, "cost_p99_ms": p99,
                             "estimates": m["estimates"]})
                print(f"  estimate-only {name:12s} {yaw:9s} {nav:11s} ATE {m['ate_rmse_m']:.3f} m, "
                      f"heading {m['heading_rmse_deg']:.2f} deg, {med:.3f} ms/scan", flush=True)
    return rows


def translation_modes(tmp: Path) -> tuple[list[dict], Path]:
    sc = dataclasses.replace(find_scenario("office_loop"), estimate_only=True)
    rows, paths = [], {}
    for mode in ("points", "lines", "both"):
        res = _run(sc, NAVIGATORS["orthonav"] + f" --translation {mode}", tmp / f"tr-{mode}")
        m = res.metrics
        rows.append({"mode": mode, "ate_rmse_m": m["ate_rmse_m"], "ate_max_m": m["ate_max_m"],
                     "heading_rmse_deg": m["heading_rmse_deg"]})
        frame = sc.map_frame
        est = Trajectory.read_tum(res.files["estimate"])
        paths[f"estimate ({mode})"] = frame.map_to_world(est.xyz)[:, :2]
        if "true path" not in paths:
            paths["true path"] = frame.map_to_world(Trajectory.read_tum(res.files["truth"]).xyz)[:, :2]
        print(f"  translation {mode:6s}: ATE {m['ate_rmse_m']:.3f} m (max {m['ate_max_m']:.3f})", flush=True)
    png = REPO / "docs" / "translation_modes.png"
    render_world(sc.world, png, paths=paths, title="office_loop: translation from points, lines, both")
    return rows, png


def lockstep_speed(tmp: Path) -> list[dict]:
    rows = []
    for name in FIXTURES:
        res = _run(find_scenario(name), None, tmp / f"ls-{name}")
        med, p99 = _cost_ms(res)
        rows.append({"scenario": name, "sim_s": res.sim_s, "wall_s": res.wall_s,
                     "speed": res.sim_s / res.wall_s, "passed": res.passed, "cost_ms": med, "cost_p99_ms": p99})
        print(f"  lockstep {name:12s} {res.sim_s:6.1f} s simulated in {res.wall_s:5.1f} s wall "
              f"({res.sim_s / res.wall_s:.1f}x)", flush=True)
    return rows


class WallProbe:
    """Wall-clock probes on a realtime run: when each horizontal scan left, when each setpoint
    arrived, and when each ATTITUDE went to the navigator."""

    def __init__(self) -> None:
        self.scans: list[float] = []
        self.setpoints: list[float] = []
        self.attitudes: list[float] = []
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True

    def attach(self, rig: Rig) -> None:
        on_scan, on_msg = rig.lidar_h.on_scan_written, rig.stub.on_companion_message
        link = rig.stub.links[0].link
        tap = link.tap

        def scan(dev: object, now: float) -> None:
            self.scans.append(time.monotonic())
            on_scan(dev, now)

        def msg(m: mavlink.MAVLink_message, now: float) -> None:
            if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                self.setpoints.append(time.monotonic())
            on_msg(m, now)

        def raw(direction: str, data: bytes, now: float) -> None:
            if direction == "tx":
                for m in self._parser.parse_buffer(data) or []:
                    if m.get_type() == "ATTITUDE":
                        self.attitudes.append(time.monotonic())
            tap(direction, data, now)

        rig.lidar_h.on_scan_written = scan
        rig.stub.on_companion_message = msg
        link.tap = raw

    def figures(self, nominal_s: float) -> dict:
        periods = np.diff(self.scans) * 1000
        sp = np.asarray(self.setpoints)
        lat = []
        for t in self.scans:
            i = np.searchsorted(sp, t)
            if i < len(sp):
                lat.append((sp[i] - t) * 1000)
        att = np.asarray(self.attitudes)
        rate = (len(att) - 1) / (att[-1] - att[0]) if len(att) > 1 else math.nan
        return {
            "scans": len(self.scans),
            "period_p50_ms": float(np.median(periods)) if len(periods) else math.nan,
            "jitter_p50_ms": float(np.median(np.abs(periods - nominal_s * 1000))) if len(periods) else math.nan,
            "jitter_p99_ms": float(np.percentile(np.abs(periods - nominal_s * 1000), 99)) if len(periods) else math.nan,
            "attitude_hz": rate,
            "latency_p50_ms": float(np.median(lat)) if lat else math.nan,
            "latency_p99_ms": float(np.percentile(lat, 99)) if lat else math.nan,
        }


def realtime(tmp: Path) -> list[dict]:
    rows = []
    hop = find_scenario(REPO / "tests" / "e2e" / "data" / "hop.toml")
    for rate, skip in ((40, 0), (10, 3)):
        sc = dataclasses.replace(hop, devices=dataclasses.replace(
            hop.devices, lidar_h=dataclasses.replace(hop.devices.lidar_h, skip=skip)))
        probe = WallProbe()
        res = _run(sc, None, tmp / f"rt-{rate}", mode="realtime", probe=probe.attach)
        f = probe.figures((skip + 1) * 0.025)
        rows.append({"rate_hz": rate, "passed": res.passed, **f})
        print(f"  realtime {rate} Hz: period p50 {f['period_p50_ms']:.2f} ms, jitter p50/p99 "
              f"{f['jitter_p50_ms']:.2f}/{f['jitter_p99_ms']:.2f} ms, attitude {f['attitude_hz']:.1f} Hz, "
              f"scan-to-setpoint p50/p99 {f['latency_p50_ms']:.2f}/{f['latency_p99_ms']:.2f} ms", flush=True)
    return rows


def criterion() -> str:
    r = subprocess.run(["cargo", "bench", "--locked", "--bench", "localize"], cwd=REPO / "nav",
                       capture_output=True, text=True)
    m = re.findall(r"time:\s+\[([^\]]+)\]", r.stdout)
    return m[0] if m else f"(criterion did not report: {r.stderr[-300:]})"


def _table(rows: list[dict], cols: list[tuple[str, str, str]]) -> list[str]:
    out = ["| " + " | ".join(h for h, _, _ in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for _, key, fmt in cols:
            v = r[key]
            cells.append(format(v, fmt) if isinstance(v, int | float) and not isinstance(v, bool) else str(v))
        out.append("| " + " | ".join(cells) + " |")
    return out


def main() -> int:
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    with tempfile.TemporaryDirectory(prefix="hil-bench-") as t:
        tmp = Path(t)
        print("criterion bench of one frame ...", flush=True)
        crit = criterion()
        print(f"  {crit}")
        print("estimate-only runs ...", flush=True)
        eo = estimate_only(tmp)
        print("translation modes ...", flush=True)
        tr, png = translation_modes(tmp)
        print("lockstep speed ...", flush=True)
        ls = lockstep_speed(tmp)
        print("realtime ...", flush=True)
        rt = realtime(tmp)

    def mean(nav: str, key: str, yaw: str | None = None) -> float:
        v = [r[key] for r in eo if r["navigator"] == nav and (yaw is None or r["yaw"] == yaw) and math.isfinite(r[key])]
        return float(np.mean(v)) if v else math.nan

    ref = mean("orthonav", "cost_ms")
    doc = [
        "# Benchmarks",
        "",
        f"Measured by `make bench` on {started}, all in one run on this machine "
        f"(2 cores, shared). Estimate-only runs: the harness flies the same flight for every navigator, "
        "so every navigator sees the same scans.",
        "",
        "## Ratios first",
        "",
        f"- Per-scan cost: kiss-icp {mean('kiss-icp', 'cost_ms') / ref:.0f}x and small_gicp "
        f"{mean('small_gicp', 'cost_ms') / ref:.0f}x orthonav's "
        f"(means over all estimate-only runs: orthonav {ref:.3f} ms, kiss-icp {mean('kiss-icp', 'cost_ms'):.2f} ms, "
        f"small_gicp {mean('small_gicp', 'cost_ms'):.2f} ms).",
        f"- ATE RMSE, mean over the fixtures without fast yaw: orthonav {mean('orthonav', 'ate_rmse_m', 'normal'):.3f} m, "
        f"kiss-icp {mean('kiss-icp', 'ate_rmse_m', 'normal'):.3f} m, small_gicp {mean('small_gicp', 'ate_rmse_m', 'normal'):.3f} m.",
        f"- Criterion bench of one orthonav frame (1081-beam synthetic office scan): {crit}.",
        "",
        "Costs are what each navigator measured around its own localization call (orthonav: "
        "segmentation through position update; the peers: the matcher call only, their scan "
        "decoding and deskew excluded), so they compare the methods, not the programs.",
        "",
        "## Accuracy and cost in estimate-only runs",
        "",
        *_table(eo, [("scenario", "scenario", ""), ("yaw", "yaw", ""), ("navigator", "navigator", ""),
                     ("ATE RMSE m", "ate_rmse_m", ".3f"), ("heading RMSE deg", "heading_rmse_deg", ".2f"),
                     ("cost median ms", "cost_ms", ".3f"), ("cost p99 ms", "cost_p99_ms", ".3f"),
                     ("estimates", "estimates", "d")]),
        "",
        "Fast yaw: a steady 60 deg/s turn for the whole flight (the sweep of a real scan bends).",
        "",
        "## The paper's figures 4-6: translation from points, lines, both (office_loop, estimate only)",
        "",
        *_table(tr, [("mode", "mode", ""), ("ATE RMSE m", "ate_rmse_m", ".3f"), ("ATE max m", "ate_max_m", ".3f"),
                     ("heading RMSE deg", "heading_rmse_deg", ".2f")]),
        "",
        f"![translation modes]({png.name})",
        "",
        "## The harness: lockstep speed with the reference navigator (flying)",
        "",
        *_table(ls, [("scenario", "scenario", ""), ("simulated s", "sim_s", ".1f"), ("wall s", "wall_s", ".1f"),
                     ("speed x", "speed", ".1f"), ("passed", "passed", ""), ("orthonav cost median ms", "cost_ms", ".3f")]),
        "",
        "## The harness in real time (hop scenario)",
        "",
        *_table(rt, [("scan rate Hz", "rate_hz", "d"), ("scans", "scans", "d"), ("period p50 ms", "period_p50_ms", ".2f"),
                     ("jitter p50 ms", "jitter_p50_ms", ".2f"), ("jitter p99 ms", "jitter_p99_ms", ".2f"),
                     ("attitude Hz", "attitude_hz", ".1f"), ("scan to setpoint p50 ms", "latency_p50_ms", ".2f"),
                     ("scan to setpoint p99 ms", "latency_p99_ms", ".2f")]),
        "",
        "Jitter: |period - nominal| of the wall times at which the emulator wrote each horizontal scan. "
        "Latency: from that write to the arrival of the navigator's next setpoint at the stub.",
    ]
    out = REPO / "docs" / "BENCHMARKS.md"
    out.write_text("\n".join(doc) + "\n")
    print(f"written: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
