"""`make bench`'s real recordings: every log the benchmark has, replayed (`hil replay-log`, laser
only: no odometry, no IMU, the autopilot says it has no gyro) into every navigator, from one run.

The logs: the development log where the shared data beside the checkout holds it (a public
office log, not shipped with the project), and logs generated here every time from the
simulated room of the log tests (`tests/logs/log_recordings.py`): as a UTM-30LX at 10 Hz
(ROBOTLASER1 lines, CARMEN's Hokuyo laser type: one revolution per scan) and as a 180-degree,
361-beam SICK at 4 Hz (FLASER lines, the public logs' form; each scan one 75 Hz revolution). Figures per log and
navigator: ATE RMSE and heading max after origin alignment, the relative error over 1 m of path
(mean translation and rotation; frame-free), and the per-scan cost each navigator reports.

Run alone (`python tools/bench_logs.py`) it prints the table; `tools/bench.py` puts it into
docs/BENCHMARKS.md. Nothing here asserts anything: it measures.
"""

from __future__ import annotations

import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))  # run as a script from the checkout
sys.path.insert(0, str(REPO_ROOT / "tests" / "logs"))  # the log tests' recording generator

import log_recordings as rec  # noqa: E402

from harness.logreplay.options import ReplayOptions  # noqa: E402
from harness.logreplay.run import load, replay  # noqa: E402

DEV_LOG = "freiburg079-first2100.log.gz"
LASER_ONLY = ReplayOptions(sensors="laser-only", max_ate_m=1.0)


@dataclass(frozen=True)
class BenchLog:
    name: str
    path: Path


def development_log(shared: Path) -> BenchLog | None:
    """The development log when `shared` (the shared folder beside the checkout) holds it."""
    path = shared / "data" / DEV_LOG
    return BenchLog("freiburg079 (first 2100 scans)", path) if path.is_file() else None


def generated_logs(tmp: Path) -> list[BenchLog]:
    """The simulated room as a UTM-30LX at 10 Hz and as a 361-beam SICK at 4 Hz, written to `tmp`."""
    utm = rec.write_carmen(rec.simulate(), tmp / "room-utm30lx-10hz.log")
    sick = rec.write_flaser(rec.simulate(rate_hz=4.0, angle_min=-math.pi / 2, angle_inc=math.pi / 360,
                                         beams=361, sweep_s=rec.SICK_SWEEP_S),
                            tmp / "room-sick361-4hz.log")
    return [BenchLog("room, UTM-30LX 10 Hz (generated)", utm),
            BenchLog("room, SICK 361 beams 4 Hz (generated)", sick)]


def available_logs(tmp: Path, shared: Path = REPO_ROOT.parent / "shared") -> list[BenchLog]:
    """Every log of the benchmark: the development log first where it exists, then the generated ones."""
    dev = development_log(shared)
    return ([dev] if dev is not None else []) + generated_logs(tmp)


def replay_row(log: BenchLog, navigator: str, command: str | None, out: Path) -> dict:
    """One replay of `log` into `command` (None: the reference navigator), laser only."""
    laser_log, pp = load(log.path, None, None, LASER_ONLY)
    res = replay(laser_log, pp, log.path, command, out, LASER_ONLY)
    d = res.doc
    nan = math.nan

    def num(key: str) -> float:
        v = d.get(key)
        return float(v) if isinstance(v, int | float) else nan

    return {"log": log.name, "navigator": navigator, "scans": d["scans"], "answered": d["answered"],
            "ate_rmse_m": num("ate_rmse_m"), "heading_max_deg": num("heading_max_deg"),
            "rpe_1m_m": num("rpe_1m_m"), "rpe_1m_deg": num("rpe_1m_deg"),
            "cost_ms": num("cost_median_ms")}


def real_recordings(tmp: Path, navigators: dict[str, str | None]) -> list[dict]:
    """Every available log x every navigator (name -> `--nav` template), one replay each."""
    rows = []
    for log in available_logs(tmp):
        for nav, cmd in navigators.items():
            row = replay_row(log, nav, cmd, tmp / f"log-{log.path.stem}-{nav}")
            rows.append(row)
            print(f"  {log.name:38s} {nav:11s} ATE {row['ate_rmse_m']:.3f} m, heading max "
                  f"{row['heading_max_deg']:.1f} deg, RPE 1 m {row['rpe_1m_m']:.3f} m / "
                  f"{row['rpe_1m_deg']:.2f} deg, {row['cost_ms']:.3f} ms/scan", flush=True)
    return rows


def section(rows: list[dict]) -> list[str]:
    """The benchmark's 'real recordings' section in Markdown."""
    head = ("| log | navigator | ATE RMSE m | heading max deg | RPE 1 m (m) | RPE 1 m (deg) | "
            "cost median ms | answered |")
    lines = ["## Real recordings: every log x every navigator (replay-log, laser only)", "",
             head, "|" + "---|" * 8]
    for r in rows:
        lines.append(f"| {r['log']} | {r['navigator']} | {r['ate_rmse_m']:.3f} | "
                     f"{r['heading_max_deg']:.1f} | {r['rpe_1m_m']:.3f} | {r['rpe_1m_deg']:.2f} | "
                     f"{r['cost_ms']:.3f} | {r['answered']}/{r['scans']} |")
    lines += ["", "Laser only: the autopilot reports no gyro, as a log without IMU leaves it. ATE and "
              "heading after origin alignment; RPE 1 m: evo's relative pose error over consecutive "
              "metres of the reference path (mean), which no early error inflates. The development "
              "log appears only where the shared data beside the checkout holds it."]
    return lines


def main() -> int:
    from bench import NAVIGATORS

    with tempfile.TemporaryDirectory(prefix="hil-bench-logs-") as t:
        rows = real_recordings(Path(t), {"orthonav": None, **{k: v for k, v in NAVIGATORS.items()
                                                               if k != "orthonav"}})
    print("\n".join(section(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
