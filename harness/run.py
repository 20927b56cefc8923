"""One run: scenario -> rig and navigator (a session) -> drive to a typed end -> evidence -> verdict.

Whatever happens (a pass, a failure, a crash of the navigator, a timeout, Ctrl-C), the cleanup
runs: the navigator's whole process group is ended, every pty and link is removed, and the MCAP
recording is finalized with the verdict in it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from emulators.pixhawk.links import LinkError, make_link
from emulators.transports import TransportError, parse_link
from harness import golden as goldens
from harness.errors import UsageError
from harness.faults import validate_all
from harness.fixtures import REPO, navigator_template
from harness.judge import Evidence, Line, Verdict, judge
from harness.mission import mission_to_map_toml
from harness.process import NavigatorError
from harness.record import STAMPS, Recorder
from harness.report import table, timing, write_junit, write_markdown, write_metrics
from harness.rig import Rig
from harness.safety import UNSAFE, judge_safety
from harness.scenario import Scenario
from harness.session import (
    EXIT_GRACE_S,
    INTERRUPTED,
    NOT_STARTED,
    End,
    EndKind,
    Session,
    signals_held,
)
from harness.trajectory import Trajectory
from harness.versions import versions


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
    # Attach (`hil run --attach`): the navigator is started elsewhere (an onboard computer on
    # real links). The devices are served on `links` (lidar_h, lidar_v, mavlink: transport
    # strings over the scenario's `[devices.*] link`), `on_attach` is called with where they
    # are once they are up, and a navigator must open one within `attach_timeout_s`.
    attach: bool = False
    links: dict[str, str | None] = field(default_factory=dict)
    attach_timeout_s: float = 20.0
    on_attach: Callable[[dict], None] | None = None


@dataclass
class RunResult:
    scenario: str
    passed: bool
    verdict: Verdict
    out: Path
    files: dict[str, Path] = field(default_factory=dict)
    end: End = NOT_STARTED
    nav_exit: int | None = None
    nav_stderr_tail: str = ""
    wall_s: float = 0.0
    sim_s: float = 0.0
    link_dir: Path | None = None  # where the device links were; removed by the run

    @property
    def end_reason(self) -> str:
        return self.end.text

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


ATTACH_REALTIME = ("--attach runs in realtime only: lockstep holds simulated time until the "
                   "navigator answers and accelerated runs it faster than the wall, and a "
                   "navigator on another machine, timed by its own clock over real links, can be "
                   "held to neither (leave --mode out, or give --mode realtime)")


def attach_links(sc: Scenario, opts: RunOptions) -> dict:
    """The transports of an attached run: the command line's over the scenario's. The stub's
    link is made here, where an address written out is taken as leave to bind it (the stub
    alone binds loopback only); the rig closes it with the stub."""
    d = sc.devices
    scenario = {"lidar_h": d.lidar_h.link, "lidar_v": d.lidar_v.link, "mavlink": d.mavlink}
    links: dict = {k: opts.links.get(k) or v for k, v in scenario.items()}
    try:
        for name in ("lidar_h", "lidar_v"):
            parse_link(links[name] or "pty:")
        if links["mavlink"]:
            links["mavlink"] = make_link(links["mavlink"], allow_nonlocal=True)
    except (TransportError, LinkError, OSError) as e:
        raise UsageError(f"--attach: {e}") from None
    return links


def _navigator_end(url: str) -> str | None:
    """What a navigator on this machine would open to reach a link served as `url`."""
    scheme, _, rest = url.partition(":")
    return {"tcp": url, "udpin": f"udpout:{rest}", "udp": f"udpout:{rest}",
            "udpout": f"udp:{rest}"}.get(scheme)


def where(rig: Rig) -> dict:
    """One JSON-able line: each device's link as served, and the navigator's end of it."""
    out = {}
    for name, port in (("lidar_h", rig.lidar_h.port), ("lidar_v", rig.lidar_v.port)):
        out[name] = {"url": port.path, "navigator": _navigator_end(port.path) or port.path}
    link = rig.stub.links[0].link
    out["mavlink"] = {"url": link.url, "navigator": _navigator_end(link.url) or link.url}
    return out


def run_scenario(sc: Scenario, opts: RunOptions) -> RunResult:
    seed = sc.seed if opts.seed is None else opts.seed
    mode = opts.mode or ("realtime" if opts.attach else sc.timing.mode)
    if opts.attach and mode != "realtime":
        raise UsageError(f"--mode {mode}: {ATTACH_REALTIME}")
    speed = opts.speed or sc.timing.speed
    stall_timeout = opts.stall_timeout_s or sc.timing.stall_timeout_s
    quiet = opts.quiet or os.environ.get("CI") == "true"
    validate_all(sc)  # a bad fault is a usage error, before anything starts
    wrapper = faketime_argv(mode, speed) if opts.faketime else []
    # Absolute: the navigator runs in its work directory and is handed paths inside `out`.
    out = (opts.out or REPO / "runs" / f"{sc.name}-{seed}").resolve()
    out.mkdir(parents=True, exist_ok=True)
    workdir = out / "nav"
    workdir.mkdir(exist_ok=True)
    files = {"mcap": out / "run.mcap"}
    meta = {
        "scenario": {"name": sc.name, "path": str(sc.path.resolve()), "toml": sc.path.read_text()},
        "run": {"seed": str(seed), "mode": mode, "speed": str(speed), "nav": opts.nav or "orthonav"},
        "versions": versions(),
    }
    recorder = Recorder(files["mcap"], meta)
    wall0 = time.monotonic()
    session = Session(workdir)
    rig: Rig | None = None
    end = NOT_STARTED
    extra_lines: list[Line] = []
    try:
        links = attach_links(sc, opts) if opts.attach else None
        try:
            rig = Rig(sc, seed=seed, mode=mode, speed=speed, link_dir=session.link_dir,
                      recorder=recorder, stall_timeout_s=stall_timeout, gcs=opts.gcs, links=links)
        except BaseException:
            if links and links["mavlink"] is not None:
                links["mavlink"].close()  # the rig never took it
            raise
        if opts.probe is not None:
            opts.probe(rig)
        mission_file = workdir / "mission.toml"
        mission_file.write_text(mission_to_map_toml(sc))
        values = {**rig.link_values(), "mission": str(mission_file),
                  "alpha": f"{sc.navigator.alpha_deg:g}", "rate": f"{sc.devices.lidar_h.rate_hz:g}",
                  "estimate_only": "1" if sc.estimate_only else "0"}
        template = navigator_template(opts.nav or sc.navigator.command, sc.estimate_only)
        recorder.add_metadata("navigator", {"template": template, "alpha": values["alpha"],
                                            "rate": values["rate"], "mission": mission_file.read_text()})
        if opts.attach:
            nav = session.attach(values, opts.attach_timeout_s)
            if opts.on_attach is not None:
                opts.on_attach(where(rig))
            rig.loop.resync_wall()  # the flight's time starts now, not while devices came up
        else:
            nav = session.start(template, values, wrapper)
        recorder.log(0.0, "harness", f"navigator: {nav.command_line}")
        end = session.drive(rig, quiet)
        if not quiet and mode != "lockstep":
            print(file=sys.stderr)  # end the progress line
    except KeyboardInterrupt:
        end = INTERRUPTED
    except NavigatorError as e:
        end = End(EndKind.START_FAILED, str(e))
        extra_lines.append(Line("navigator_start", "failed", "starts", False, str(e)))
    finally:
        with signals_held():
            nav_exit = session.close(rig, interrupted=end.kind is EndKind.INTERRUPTED)
            try:
                result = _finish(sc, opts, rig, session, nav_exit, end, extra_lines, recorder, out,
                                 files, wall0)
            finally:
                recorder.finish()
    result.link_dir = session.link_dir
    if end.kind is EndKind.INTERRUPTED:
        raise KeyboardInterrupt
    return result


def _verdict(sc: Scenario, ev: Evidence, end: End, extra_lines: list[Line]) -> Verdict:
    if sc.criteria.may_abort and ev.nav_exit not in (None, 0) and ev.landed and ev.disarmed:
        # A fatal fault: ending with an error after landing safely is the expected outcome.
        extra_lines.append(Line("fails_safe", f"exit {ev.nav_exit} after landing", "landed, disarmed", True))
        ev.nav_exit = None
    verdict = judge(ev, sc.criteria.judged())
    verdict.lines.extend(extra_lines)
    _add_end_lines(sc, verdict, end)
    safety = judge_safety(ev, verdict.passed)
    verdict.metrics["safety"] = safety.outcome
    verdict.lines.append(Line("safety", safety.outcome, "never unsafe", safety.outcome != UNSAFE,
                              safety.reason))
    return verdict


def _add_end_lines(sc: Scenario, verdict: Verdict, end: End) -> None:
    if end.navigator_silent:
        verdict.lines.append(Line("navigator_answers", "no", "yes", False, end.text))
    if end.kind is EndKind.DID_NOT_EXIT:
        verdict.lines.append(Line("navigator_exit", "still running", "exits 0 after landing", False,
                                  f"still running {EXIT_GRACE_S:g} s after landing and disarming"))
    if end.kind is EndKind.TIME_LIMIT:
        verdict.lines.append(Line("ends_in_time", f">= {sc.time_limit_s:g} s", "mission ends", False, end.text))


def _finish(
    sc: Scenario,
    opts: RunOptions,
    rig: Rig | None,
    session: Session,
    nav_exit: int | None,
    end: End,
    extra_lines: list[Line],
    recorder: Recorder,
    out: Path,
    files: dict[str, Path],
    wall0: float,
) -> RunResult:
    if rig is not None:
        ev = rig.evidence()
    else:
        ev = Evidence(Trajectory.empty(), Trajectory.empty(), np.zeros((0, 3)),
                      math.radians(sc.navigator.alpha_deg))
    # A navigator the harness ended itself (estimate-only, or after the mission) is not judged on
    # that exit; one that ended on its own is.
    ev.nav_exit = nav_exit if end.nav_exited else None
    ev.end_reason = end.text
    verdict = _verdict(sc, ev, end, extra_lines)
    files["truth"] = out / "truth.tum"
    files["estimate"] = out / "estimate.tum"
    ev.truth.write_tum(files["truth"])
    ev.estimate.write_tum(files["estimate"])
    files["metrics"] = out / "metrics.json"
    # Wall time up to the verdict; the files and the picture written after it are not counted.
    wall_s = time.monotonic() - wall0
    extra = {"scenario": sc.name, "end_reason": end.text, **timing(ev.sim_time_s, wall_s)}
    write_metrics(files["metrics"], verdict, extra)
    gold = goldens.golden_dir(sc.name, opts.golden_root)
    # A golden is the scenario flown in lockstep at its own seed (`hil golden update`): another
    # seed or timing mode is another flight, judged against the truth alone.
    same_flight = (opts.seed in (None, sc.seed)) and (opts.mode or sc.timing.mode) == "lockstep"
    if opts.golden and gold.exists() and same_flight:
        tol = {}
        if sc.criteria.golden_tolerance_m is not None:
            tol["trajectory_m"] = sc.criteria.golden_tolerance_m
        verdict.lines.extend(goldens.compare(out, gold, tol))
        write_metrics(files["metrics"], verdict, extra)
    files["junit"] = out / "junit.xml"
    write_junit(files["junit"], verdict, sc.name, ev.sim_time_s, wall_s)
    # After Ctrl-C someone waits for the prompt: the picture (seconds of plotting on a busy
    # machine) is left to `hil report`, which rebuilds it from the finalized recording.
    if end.kind is not EndKind.INTERRUPTED:
        from harness.plots import write_run_png  # matplotlib: imported only to draw

        files["png"] = out / "flight.png"
        try:
            write_run_png(sc, ev, rig.scan_points() if rig is not None else None, files["png"])
        except Exception as e:  # a plot must never cost the verdict  # noqa: BLE001
            files.pop("png")
            print(f"hil: could not draw the flight: {e}", file=sys.stderr)
    files["report"] = out / "report.md"
    write_markdown(files["report"], verdict,
                   f"{sc.name}: {end.text} after {ev.sim_time_s:.1f} s simulated "
                   f"({wall_s:.1f} s wall)", {k: str(v) for k, v in files.items()},
                   timing(ev.sim_time_s, wall_s))
    recorder.json(STAMPS, ev.sim_time_s, {"estimate": ev.estimate_stamps.tolist(),
                                           "scans": ev.scan_times.tolist()})
    recorder.json("/verdict", ev.sim_time_s, json.loads(json.dumps(verdict.to_dict(), default=str)))
    nav = session.nav
    if nav is not None and nav.stderr_path.exists():
        recorder.log(ev.sim_time_s, "navigator.stderr", nav.stderr_path.read_text(errors="replace")[-20000:])
    return RunResult(
        scenario=sc.name,
        passed=verdict.passed,
        verdict=verdict,
        out=out,
        files=files,
        end=end,
        nav_exit=nav_exit,
        nav_stderr_tail=nav.stderr_tail() if nav is not None else "",
        wall_s=time.monotonic() - wall0,
        sim_s=ev.sim_time_s,
    )
