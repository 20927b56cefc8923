"""`make bench`: every figure of docs/BENCHMARKS.md, measured side by side in one run.

- per-scan localization cost of orthonav (its criterion bench and its own timing over runs)
  against the peers' matchers on the same scans (estimate-only runs: identical flights);
- accuracy (ATE, heading RMSE) of each navigator in estimate-only runs of every fixture, with and
  without fast yaw;
- the paper's figures 4-6: translation from points, lines and both on office_loop;
- the harness itself: lockstep speed per fixture on one core, beside the same flights by an
  earlier commit's harness (tools/bench_lockstep.py `BASELINE`); in real time
  (`tools/bench_realtime.py`), scan period jitter, the stub's attitude rate and the latency from
  a scan to the setpoint that answers it, idle and under load, through the emitter and the loop's
  own writes.
- real recordings: every available log x every navigator through `hil replay-log`
  (tools/bench_logs.py).

Nothing here is a timed assertion: it prints and writes figures.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))  # run as a script from the checkout: `python tools/bench.py`

import bench_doc  # noqa: E402
import bench_lockstep  # noqa: E402
import bench_realtime  # noqa: E402
import numpy as np  # noqa: E402
from bench_logs import real_recordings, section  # noqa: E402

from emulators import ptyworkers  # noqa: E402
from harness.fixtures import DEFAULT_NAV, REPO, find_scenario  # noqa: E402
from harness.render import render_world  # noqa: E402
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
    """Each fixture flown in lockstep by this checkout and by the baseline commit's harness, one
    after the other, pinned to one CPU with the navigator (its cost counts, as on one core)."""
    (tmp / "baseline").mkdir()
    tree = bench_lockstep.export_tree(bench_lockstep.BASELINE, tmp / "baseline")
    cpus = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(cpus)})
    rows = []
    try:
        nav = str(REPO / "nav/target/release/orthonav")
        for name in FIXTURES:
            # The verdict and the navigator's cost from a flight here; the speed from a flight in
            # a process of its own, as the baseline's (a flight here after the first skips the
            # imports a process pays: the comparison would favour this checkout).
            res = bench_lockstep.fly(name, None, tmp / f"ls-{name}")["result"]
            now = bench_lockstep.fly_process(REPO, name, nav)
            base = bench_lockstep.fly_process(tree, name, nav)
            # Again with the kernel's pty deliveries on the same CPU: all of the flight on one core.
            with ptyworkers.unbound_work_on({min(cpus)}) as confined:
                one = bench_lockstep.fly_process(REPO, name, nav) if confined else None
            med, p99 = _cost_ms(res)
            rows.append({"scenario": name, "sim_s": res.sim_s, "wall_s": now["wall"],
                         "speed": res.sim_s / now["wall"], "cpu_s": now["cpu"],
                         "nav_cpu_s": now["nav_cpu"],
                         "per_cpu": res.sim_s / (now["cpu"] + now["nav_cpu"]),
                         "base_wall_s": base["wall"], "base_speed": base["sim"] / base["wall"],
                         "base_cpu_s": base["cpu"], "base_nav_cpu_s": base["nav_cpu"],
                         "base_per_cpu": base["sim"] / (base["cpu"] + base["nav_cpu"]),
                         "one_core_wall_s": one["wall"] if one else math.nan,
                         "one_core_speed": one["sim"] / one["wall"] if one else math.nan,
                         "passed": res.passed and now["passed"] and base["passed"],
                         "cost_ms": med, "cost_p99_ms": p99})
            print(f"  lockstep {name:12s} {res.sim_s:6.1f} s simulated in {now['wall']:5.1f} s wall "
                  f"({res.sim_s / now['wall']:.1f}x), CPU {now['cpu']:.2f} s + navigator "
                  f"{now['nav_cpu']:.2f} s; baseline {base['wall']:5.1f} s "
                  f"({base['sim'] / base['wall']:.1f}x), CPU {base['cpu']:.2f} s + "
                  f"{base['nav_cpu']:.2f} s", flush=True)
    finally:
        os.sched_setaffinity(0, cpus)
    return rows


def criterion() -> str:
    r = subprocess.run(["cargo", "bench", "--locked", "--features", "bench", "--bench", "localize"],
                       cwd=REPO / "nav", capture_output=True, text=True)
    m = re.findall(r"time:\s+\[([^\]]+)\]", r.stdout)
    if len(m) < 2:
        return f"(criterion did not report both: {r.stderr[-300:]})"
    # The bench's two functions, in order: with the autopilot's yaw rate (a flight's frame), and
    # laser only (every point aligned with the keyframe's surfaces).
    return f"with the yaw rate {m[0]}; laser only {m[1]}"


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
        rt = bench_realtime.run_all(tmp)
        print("real recordings ...", flush=True)
        logs = real_recordings(tmp, {"orthonav": None, "kiss-icp": NAVIGATORS["kiss-icp"],
                                     "small_gicp": NAVIGATORS["small_gicp"]})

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
        f"Each fixture flown by this checkout and by the harness of commit "
        f"{bench_lockstep.BASELINE[:8]} (before the second round of lockstep speed-ups; its compiled kernels built; "
        "the same navigator binary), one after the other, each flight a process of its own, pinned to "
        "one CPU with the navigator; \"all on one core\": flown a third time with the kernel's unbound work "
        "(which carries every pty's bytes) confined to that CPU too, where permitted. Wall time is the whole run (set-up, flight, judge, report, PNG); "
        f"harness CPU is the run's (`run_scenario`), less the navigator's. Machine load (1-minute average) when this was written: {os.getloadavg()[0]:.1f}.",
        "",
        *_table(ls, [("scenario", "scenario", ""), ("simulated s", "sim_s", ".1f"),
                     ("wall s before", "base_wall_s", ".1f"), ("wall s", "wall_s", ".1f"),
                     ("speed x before", "base_speed", ".1f"), ("speed x", "speed", ".1f"),
                     ("wall s, all on one core", "one_core_wall_s", ".1f"),
                     ("speed x, all on one core", "one_core_speed", ".1f"),
                     ("harness CPU s before", "base_cpu_s", ".2f"), ("harness CPU s", "cpu_s", ".2f"),
                     ("navigator CPU s before", "base_nav_cpu_s", ".2f"), ("navigator CPU s", "nav_cpu_s", ".2f"),
                     ("simulated s per CPU s before", "base_per_cpu", ".1f"),
                     ("simulated s per CPU s", "per_cpu", ".1f"),
                     ("passed", "passed", ""), ("orthonav cost median ms", "cost_ms", ".3f")]),
        "",
        *bench_realtime.section(rt, started),
        "",
        *section(logs),
    ]
    out = REPO / "docs" / "BENCHMARKS.md"
    bench_doc.write(bench_doc.split("\n".join(doc)), out)  # the written sections kept
    print(f"written: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
