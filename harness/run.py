"""One run: scenario -> rig and navigator -> drive the clock to an end -> evidence -> verdict.

Whatever happens (a pass, a failure, a crash of the navigator, a timeout, Ctrl-C), the cleanup
runs: the navigator's whole process group is ended, every pty and link is removed, and the MCAP
recording is finalized with the verdict in it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from harness import golden as goldens
from harness.cli import UsageError
from harness.faults import validate as validate_fault
from harness.frames import mission_to_map_toml
from harness.judge import Evidence, Line, Verdict, judge
from harness.process import NavigatorError, NavProcess, expand
from harness.record import Recorder
from harness.report import table, write_junit, write_markdown, write_metrics
from harness.rig import Rig
from harness.scenario import Scenario, load_scenario

REPO = Path(__file__).resolve().parent.parent
ORTHONAV = REPO / "nav" / "target" / "release" / "orthonav"
DEFAULT_NAV = (
    f"{ORTHONAV} --lidar-h {{lidar_h}} --lidar-v {{lidar_v}} --mavlink {{mavlink}} "
    "--mission {mission} --alpha {alpha} --rate {rate} --trajectory-out {workdir}/orthonav.tum"
)
# Sim seconds the navigator gets after landing and disarming to exit on its own.
EXIT_GRACE_S = 5.0
# Consecutive lockstep stalls after which the navigator counts as not answering.
MAX_CONSECUTIVE_STALLS = 3
ESTIMATE_ONLY_DONE = "mission complete (estimate only: the harness flew, the navigator localized)"
# Wall seconds a navigator gets to open its devices.
OPEN_TIMEOUT_S = 20.0


@dataclass
class RunOptions:
    nav: str | None = None
    mode: str | None = None
    speed: float | None = None
    seed: int | None = None
    out: Path | None = None
    quiet: bool = False
    gcs: str | None = None
    golden: bool = True
    stall_timeout_s: float | None = None
    golden_root: Path = goldens.GOLDEN_ROOT
    # Run the navigator under libfaketime at the loop's speed (for navigators that time
    # themselves from the wall clock; realtime or accelerated modes only).
    faketime: bool = False
    # Benchmarks only: called with the rig once it is built (to attach wall-clock probes).
    probe: Callable[[Rig], None] | None = None


@dataclass
class RunResult:
    scenario: str
    passed: bool
    verdict: Verdict
    out: Path
    files: dict[str, Path] = field(default_factory=dict)
    end_reason: str = ""
    nav_exit: int | None = None
    nav_stderr_tail: str = ""
    wall_s: float = 0.0
    sim_s: float = 0.0
    link_dir: Path | None = None  # where the device links were; removed by the run

    @property
    def metrics(self) -> dict:
        return self.verdict.metrics

    def summary(self) -> str:
        title = (
            f"{self.scenario}: {self.end_reason} after {self.sim_s:.1f} s simulated "
            f"({self.wall_s:.1f} s wall)"
        )
        out = [table(self.verdict, title)]
        if self.nav_exit not in (None, 0) and self.nav_stderr_tail:
            out.append("  navigator stderr (last lines):")
            out += ["    " + x for x in self.nav_stderr_tail.splitlines()]
        out += [f"  {k}: {v}" for k, v in self.files.items()]
        return "\n".join(out)


def faketime_argv(mode: str, speed: float) -> list[str]:
    """The prefix that runs a navigator's wall clock at the loop's rate (Debian's faketime)."""
    if mode == "lockstep":
        raise UsageError("--faketime suits realtime and accelerated runs, not lockstep "
                         "(lockstep's simulated time does not run at any fixed rate)")
    exe = shutil.which("faketime")
    if exe is None:
        raise UsageError("--faketime: faketime not found: install Debian's faketime package")
    return [exe, "-f", f"+0 x{speed if mode == 'accelerated' else 1.0:g}"]


def find_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario file, or the name of one in fixtures/scenarios (fault scenarios as fault_NAME)."""
    p = Path(name_or_path)
    if not p.exists() and p.suffix == "":
        root = REPO / "fixtures" / "scenarios"
        for cand in (root / f"{p.name}.toml", root / "faults" / f"{p.name.removeprefix('fault_')}.toml"):
            if cand.exists():
                p = cand
                break
    return load_scenario(p)


def versions() -> dict[str, str]:
    out = {"harness": "0.1.0", "python": sys.version.split()[0], "numpy": np.__version__}
    try:
        out["commit"] = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, check=False,
        ).stdout.strip() or "unknown"
    except OSError:
        out["commit"] = "unknown"
    if ORTHONAV.exists():
        try:
            out["orthonav"] = subprocess.run(
                [str(ORTHONAV), "--version"], capture_output=True, text=True, timeout=10, check=False
            ).stdout.strip()
        except (OSError, subprocess.TimeoutExpired):
            out["orthonav"] = "unknown"
    return out


def _criteria(sc: Scenario) -> dict:
    c = {k: v for k, v in asdict(sc.criteria).items() if v is not None and v is not False}
    c.pop("golden_tolerance_m", None)
    c.pop("may_abort", None)
    return c


def run_scenario(sc: Scenario, opts: RunOptions) -> RunResult:
    seed = sc.seed if opts.seed is None else opts.seed
    mode = opts.mode or sc.timing.mode
    speed = opts.speed or sc.timing.speed
    stall_timeout = opts.stall_timeout_s or sc.timing.stall_timeout_s
    quiet = opts.quiet or os.environ.get("CI") == "true"
    for i, entry in enumerate(sc.faults):
        validate_fault(entry, f"{sc.path}: faults[{i}]")  # a bad fault is a usage error, before anything starts
    wrapper = faketime_argv(mode, speed) if opts.faketime else []
    # Absolute: the navigator runs in its work directory and is handed paths inside `out`.
    out = (opts.out or REPO / "runs" / f"{sc.name}-{seed}").resolve()
    out.mkdir(parents=True, exist_ok=True)
    workdir = out / "nav"
    workdir.mkdir(exist_ok=True)
    link_dir = Path(tempfile.mkdtemp(prefix="hil-"))
    files = {"mcap": out / "run.mcap"}
    meta = {
        "scenario": {"name": sc.name, "path": str(sc.path.resolve()), "toml": sc.path.read_text()},
        "run": {"seed": str(seed), "mode": mode, "speed": str(speed), "nav": opts.nav or "orthonav"},
        "versions": versions(),
    }
    recorder = Recorder(files["mcap"], meta)
    wall0 = time.monotonic()
    rig: Rig | None = None
    nav: NavProcess | None = None
    end_reason = "not started"
    interrupted = False
    extra_lines: list[Line] = []
    try:
        rig = Rig(sc, seed=seed, mode=mode, speed=speed, link_dir=link_dir, recorder=recorder,
                  stall_timeout_s=stall_timeout, gcs=opts.gcs)
        if opts.probe is not None:
            opts.probe(rig)
        mission_file = workdir / "mission.toml"
        mission_file.write_text(mission_to_map_toml(sc))
        values = {
            "lidar_h": rig.lidar_h_path,
            "lidar_v": rig.lidar_v_path,
            "mavlink": f"serial:{rig.mavlink_path}:921600",
            "mission": str(mission_file),
            "alpha": f"{sc.navigator.alpha_deg:g}",
            "rate": f"{sc.devices.lidar_h.rate_hz:g}",
            "workdir": str(workdir),
        }
        template = opts.nav or sc.navigator.command or (
            DEFAULT_NAV + " --localize-only" if sc.estimate_only else DEFAULT_NAV
        )
        env = {f"HIL_{k.upper()}": v for k, v in values.items()}
        argv = wrapper + expand(template, values)
        nav = NavProcess(argv, env, workdir)
        recorder.add_metadata("navigator", {"template": template, "alpha": values["alpha"], "rate": values["rate"],
                                            "mission": mission_file.read_text()})
        recorder.log(0.0, "harness", f"navigator: {nav.command_line}")
        nav.start()
        end_reason = _drive(sc, rig, nav, quiet)
        if not quiet and mode != "lockstep":
            print(file=sys.stderr)  # end the progress line
    except KeyboardInterrupt:
        interrupted = True
        end_reason = "interrupted"
    except NavigatorError as e:
        end_reason = str(e)
        extra_lines.append(Line("navigator_start", "failed", "starts", False, str(e)))
    finally:
        nav_exit = nav.stop() if nav is not None else None
        if rig is not None:
            rig.close()
        shutil.rmtree(link_dir, ignore_errors=True)
        try:
            result = _finish(sc, opts, rig, nav, nav_exit, end_reason, extra_lines, recorder, out,
                             files, wall0)
        finally:
            recorder.finish()
    result.link_dir = link_dir
    if interrupted:
        raise KeyboardInterrupt
    return result


def _drive(sc: Scenario, rig: Rig, nav: NavProcess, quiet: bool) -> str:
    """Run the clock until the mission ends, the time limit, a crash, or the navigator's exit."""
    loop = rig.loop
    done_at: float | None = None
    wall_start = time.monotonic()
    last_progress = 0.0
    consecutive_stalls = 0
    stalls_seen = 0
    while True:
        rig.gate()
        loop.run_once()
        now = loop.clock.now
        code = nav.poll()
        if code is not None:
            # Let the loop take in whatever the navigator wrote last.
            for _ in range(3):
                loop.run_once()
            if code == 0 and (done_at is not None or rig.mission_done()):
                return "mission complete, navigator exited 0"
            return f"navigator exited with status {code}"
        if rig.crash is not None:
            return f"crash: {rig.crash['what']} at t={rig.crash['t']:.2f}s"
        if now >= sc.time_limit_s:
            return f"time limit {sc.time_limit_s:g} s reached"
        if loop.stats.stalls > stalls_seen:
            consecutive_stalls += loop.stats.stalls - stalls_seen
            stalls_seen = loop.stats.stalls
            if consecutive_stalls >= MAX_CONSECUTIVE_STALLS:
                return f"navigator not answering: {consecutive_stalls} lockstep stalls in a row"
        elif rig.answers_changed():
            consecutive_stalls = 0
        if not rig.navigator_connected() and time.monotonic() - wall_start > OPEN_TIMEOUT_S:
            return f"navigator never opened its devices within {OPEN_TIMEOUT_S:g} s"
        if done_at is None and rig.mission_done():
            done_at = now
            if rig.estimate_only:
                return ESTIMATE_ONLY_DONE
        if done_at is not None and now - done_at > EXIT_GRACE_S:
            return "mission complete, navigator did not exit"
        if not quiet and loop.mode != "lockstep" and time.monotonic() - last_progress > 1.0:
            last_progress = time.monotonic()
            print(f"\r  t={now:6.1f}s  {rig.progress()}", end="", file=sys.stderr, flush=True)


def _finish(
    sc: Scenario,
    opts: RunOptions,
    rig: Rig | None,
    nav: NavProcess | None,
    nav_exit: int | None,
    end_reason: str,
    extra_lines: list[Line],
    recorder: Recorder,
    out: Path,
    files: dict[str, Path],
    wall0: float,
) -> RunResult:
    from harness.plots import write_run_png

    if rig is not None:
        ev = rig.evidence()
    else:
        from harness.trajectory import Trajectory

        ev = Evidence(Trajectory.empty(), Trajectory.empty(), np.zeros((0, 3)),
                      math.radians(sc.navigator.alpha_deg))
    # A navigator the harness ended itself (estimate-only, or after the mission) is not judged on
    # that exit; one that ended on its own is.
    ev.nav_exit = nav_exit if "exited" in end_reason else None
    if sc.criteria.may_abort and ev.nav_exit not in (None, 0) and ev.landed and ev.disarmed:
        # A fatal fault: ending with an error after landing safely is the expected outcome.
        extra_lines.append(Line("fails_safe", f"exit {ev.nav_exit} after landing", "landed, disarmed", True))
        ev.nav_exit = None
    ev.end_reason = end_reason
    verdict = judge(ev, _criteria(sc))
    verdict.lines.extend(extra_lines)
    if end_reason.startswith("navigator not answering") or end_reason.startswith("navigator never"):
        verdict.lines.append(Line("navigator_answers", "no", "yes", False, end_reason))
    if end_reason == "mission complete, navigator did not exit":
        verdict.lines.append(Line("navigator_exit", "still running", "exits 0 after landing", False,
                                  f"still running {EXIT_GRACE_S:g} s after landing and disarming"))
    if end_reason.startswith("time limit"):
        verdict.lines.append(Line("ends_in_time", f">= {sc.time_limit_s:g} s", "mission ends", False, end_reason))

    files["truth"] = out / "truth.tum"
    files["estimate"] = out / "estimate.tum"
    ev.truth.write_tum(files["truth"])
    ev.estimate.write_tum(files["estimate"])
    files["metrics"] = out / "metrics.json"
    write_metrics(files["metrics"], verdict, {"scenario": sc.name, "end_reason": end_reason})
    gold = goldens.golden_dir(sc.name, opts.golden_root)
    if opts.golden and gold.exists():
        tol = {}
        if sc.criteria.golden_tolerance_m is not None:
            tol["trajectory_m"] = sc.criteria.golden_tolerance_m
        verdict.lines.extend(goldens.compare(out, gold, tol))
        write_metrics(files["metrics"], verdict, {"scenario": sc.name, "end_reason": end_reason})
    files["junit"] = out / "junit.xml"
    write_junit(files["junit"], verdict, sc.name, ev.sim_time_s)
    files["png"] = out / "flight.png"
    try:
        write_run_png(sc, ev, rig.scan_points() if rig is not None else None, files["png"])
    except Exception as e:  # a plot must never cost the verdict  # noqa: BLE001
        files.pop("png")
        print(f"hil: could not draw the flight: {e}", file=sys.stderr)
    files["report"] = out / "report.md"
    write_markdown(files["report"], verdict, f"{sc.name}: {end_reason}", {k: str(v) for k, v in files.items()})
    recorder.json("/verdict", ev.sim_time_s, json.loads(json.dumps(verdict.to_dict(), default=str)))
    if nav is not None and nav.stderr_path.exists():
        recorder.log(ev.sim_time_s, "navigator.stderr", nav.stderr_path.read_text(errors="replace")[-20000:])
    return RunResult(
        scenario=sc.name,
        passed=verdict.passed,
        verdict=verdict,
        out=out,
        files=files,
        end_reason=end_reason,
        nav_exit=nav_exit,
        nav_stderr_tail=nav.stderr_tail() if nav is not None else "",
        wall_s=time.monotonic() - wall0,
        sim_s=ev.sim_time_s,
    )


def update_golden(scenario: str, why: str, nav: str | None = None) -> int:
    """`hil golden update`: run the scenario in lockstep and accept it as the new golden."""
    sc = find_scenario(scenario)
    with tempfile.TemporaryDirectory(prefix="hil-golden-") as tmp:
        result = run_scenario(sc, RunOptions(nav=nav, mode="lockstep", out=Path(tmp), golden=False, quiet=True))
        print(result.summary())
        if not result.passed:
            print(f"hil: {sc.name} did not pass; golden left unchanged", file=sys.stderr)
            return 1
        goldens.update(result.out, goldens.golden_dir(sc.name), why, versions())
    print(f"golden updated: {goldens.golden_dir(sc.name)}")
    return 0
