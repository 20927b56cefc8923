"""Conformance with the real client: MAVSDK 4.1 (native, asyncio) against the stub, over UDP and
over the companion pty. The stub's loop runs in a thread (real time where rates are measured,
4x accelerated elsewhere); vehicle motion is judged in simulated time."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest
from pixhawk_helpers import (
    StubRunner,
    bounded,
    first,
    free_udp_port,
    quiet_mavsdk,
    run_mavsdk,
    set_command_timeout,
)

from emulators.pixhawk import PixhawkStub, Vehicle

mavsdk_asyncio = pytest.importorskip("mavsdk.asyncio")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError, ActionResult  # noqa: E402
from mavsdk.asyncio.plugins.failure import (  # noqa: E402
    FailureAsync,
    FailureError,
    FailureResult,
    FailureType,
    FailureUnit,
)
from mavsdk.asyncio.plugins.mocap import (  # noqa: E402
    AngleBody,
    Covariance,
    MocapAsync,
    PositionBody,
    VisionPositionEstimate,
)
from mavsdk.asyncio.plugins.offboard import (  # noqa: E402
    AccelerationNed,
    OffboardAsync,
    PositionNedYaw,
    VelocityNedYaw,
)
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync  # noqa: E402

pytestmark = pytest.mark.mavsdk
quiet_mavsdk()


def _gcs() -> Configuration:
    return Configuration.create_with_component_type(ComponentType.GROUND_STATION)


async def _connect(m: Mavsdk, url: str) -> tuple[object, float]:
    t0 = time.monotonic()
    await bounded(m.add_any_connection(url))
    system = await bounded(m.first_autopilot(timeout_s=5.0), 6.0)
    assert system is not None, f"no autopilot discovered on {url}"
    set_command_timeout(m, 0.25)  # a missing ack fails in 1 s, not 2
    return system, time.monotonic() - t0


async def _feed_vision(mocap: MocapAsync, stub: PixhawkStub, stop: asyncio.Event) -> None:
    """A perfect navigator: the true pose, NED, as VISION_POSITION_ESTIMATE through mocap."""
    while not stop.is_set():
        p, yaw = stub.true_ned()
        await bounded(mocap.set_vision_position_estimate(VisionPositionEstimate(
            0, PositionBody(*map(float, p)), AngleBody(0.0, 0.0, float(yaw)),
            Covariance([math.nan]), 0)))
        await asyncio.sleep(0.02)


async def _count(agen: object, wall_s: float) -> int:
    n = 0
    end = asyncio.get_running_loop().time() + wall_s

    async def scan() -> None:
        nonlocal n
        async for _ in agen:  # type: ignore[attr-defined]
            n += 1
            if asyncio.get_running_loop().time() >= end:
                return

    try:
        await asyncio.wait_for(scan(), wall_s + 2.0)
    finally:
        await agen.aclose()  # type: ignore[attr-defined]
    return n


def test_udp_discovery_streams_health_and_arming():
    port = free_udp_port()
    stub = PixhawkStub(gcs=f"udpout:127.0.0.1:{port}", position_source="vision")
    figures: dict[str, float] = {}

    async def main() -> None:
        async with Mavsdk(_gcs()) as m:
            system, figures["discovery_s"] = await _connect(m, f"udpin://127.0.0.1:{port}")
            tel, action, mocap = TelemetryAsync(system), ActionAsync(system), MocapAsync(system)
            figures["attitude_hz"] = await _count(tel.subscribe_attitude_euler(), 1.0) / 1.0
            # No vision yet: no local position, not armable, and PX4 refuses to arm.
            health = await first(tel.subscribe_health())
            assert not health.is_local_position_ok and not health.is_armable
            with pytest.raises(ActionError) as err:
                await bounded(action.arm())
            assert err.value.result == ActionResult.COMMAND_DENIED
            stop = asyncio.Event()
            feeder = asyncio.create_task(_feed_vision(mocap, stub, stop))
            try:
                health = await first(tel.subscribe_health(), lambda h: (
                    h.is_local_position_ok and h.is_armable and h.is_home_position_ok), 5.0)
                assert health.is_gyrometer_calibration_ok and health.is_accelerometer_calibration_ok
                figures["position_hz"] = await _count(tel.subscribe_position_velocity_ned(), 1.0)
                await bounded(action.arm())
                assert await first(tel.subscribe_armed(), lambda a: a, 3.0)
                await bounded(action.disarm())
                assert await first(tel.subscribe_armed(), lambda a: not a, 3.0) is False
                landed = await first(tel.subscribe_landed_state())
                assert landed.name == "ON_GROUND"
            finally:
                stop.set()
                await feeder

    with StubRunner(stub, mode="realtime"):
        run_mavsdk(main)
    print(f"\nmeasured: {figures}")
    assert figures["discovery_s"] < 1.5
    assert 17.0 <= figures["attitude_hz"] <= 23.0  # GCS profile: 20 Hz
    assert 26.0 <= figures["position_hz"] <= 34.0  # 30 Hz
    assert stub.counters.vision > 0


def test_serial_offboard_position_velocity_acceleration():
    stub = PixhawkStub(Vehicle((1.0, -2.0, 0.0, 0.4)), companion="pty:", position_source="truth")
    # At 4x, MAVSDK's 20 Hz (wall) setpoints are 5 Hz simulated, and a busy machine can hold its
    # server for a wall quarter second: that would be the offboard loss this test is not about
    # (test_offboard_loss_switches_to_hold is).
    stub.params.set("COM_OF_LOSS_T", 5.0)
    reached: dict[str, float] = {}

    async def main() -> None:
        async with Mavsdk(_gcs()) as m:
            system, _ = await _connect(m, f"serial://{stub.links[0].link.path}:921600")
            tel, action, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
            await first(tel.subscribe_health(), lambda h: h.is_armable, 5.0)
            await bounded(action.arm())
            p0, _ = stub.true_ned()
            target = np.array([p0[0] + 2.0, p0[1], -1.5])
            await bounded(off.set_position_ned(PositionNedYaw(*map(float, target), 30.0)))
            await bounded(off.start())
            assert await first(tel.subscribe_flight_mode(), lambda f: f == FlightMode.OFFBOARD, 3.0)
            t0 = next(t for t, e in stub.events if e.startswith("mode OFFBOARD"))
            ok = await asyncio.to_thread(runner.wait_sim, lambda: float(
                np.linalg.norm(stub.true_ned()[0] - target)) < 0.1, 20.0, 0.5)
            assert ok, f"position setpoint not reached: at {stub.true_ned()[0]}, target {target}"
            reached["position_s"] = runner.now - 0.5 - t0  # first time within 0.1 m
            assert abs(math.degrees(stub.true_ned()[1]) - 30.0) < 2.0
            # Velocity: 1 m/s east, height held.
            await bounded(off.set_velocity_ned(VelocityNedYaw(0.0, 1.0, 0.0, 30.0)))
            ok = await asyncio.to_thread(runner.wait_sim, lambda: abs(
                stub.estimated_position()[1][1] - 1.0) < 0.05, 8.0, 0.5)
            assert ok, f"velocity not tracked: {stub.estimated_position()[1]}"
            # Acceleration: 0.5 m/s^2 north from rest in the north axis.
            await bounded(off.set_acceleration_ned(AccelerationNed(0.5, 0.0, 0.0)))
            # Measured from the setpoint's arrival at the stub, not from the call: the server
            # may take a wall second (4 simulated) to pass it on.
            ok = await asyncio.to_thread(runner.wait_sim, lambda: stub.setpoint is not None
                                         and not math.isnan(stub.setpoint.acc[0]), 10.0)
            assert ok, f"the acceleration setpoint never reached the stub: {stub.setpoint}"
            v_before = stub.estimated_position()[1][0]
            t_before = runner.now
            await asyncio.to_thread(runner.wait_sim, lambda: False, 1.5)
            dv = stub.estimated_position()[1][0] - v_before
            dt = runner.now - t_before
            assert stub.mode_name() == "OFFBOARD", stub.events[-3:]
            assert 0.25 * dt < dv < 0.6 * dt, f"north speed grew {dv:.2f} m/s in {dt:.2f} s"
            await bounded(off.stop())
            assert await first(tel.subscribe_flight_mode(), lambda f: f == FlightMode.HOLD, 3.0)
            await bounded(action.land())
            assert await first(tel.subscribe_armed(), lambda a: not a, 15.0) is False

    with StubRunner(stub, speed=4.0) as runner:
        run_mavsdk(main)
    print(f"\nposition setpoint 2 m away reached within 0.1 m after {reached} (sim)")
    assert stub.counters.handler_errors == 0, stub.last_handler_error
    assert stub.counters.setpoints > 20  # 20 Hz wall while offboard, 4x faster sim
    modes = [e for _, e in stub.events if e.startswith("mode")]
    assert "mode OFFBOARD (command)" in modes and "mode AUTO.LAND (command)" in modes


def test_offboard_loss_switches_to_hold():
    port = free_udp_port()
    stub = PixhawkStub(companion="pty:", gcs=f"udpin://127.0.0.1:{port}", position_source="truth")
    figures: dict[str, float] = {}

    async def main() -> None:
        async with Mavsdk(_gcs()) as ground:
            gsys, figures["udpin_discovery_s"] = await _connect(ground,
                                                                f"udpout://127.0.0.1:{port}")
            gtel = TelemetryAsync(gsys)
            texts: list[str] = []

            async def collect() -> None:
                async for t in gtel.subscribe_status_text():
                    texts.append(t.text)

            collector = asyncio.create_task(collect())
            cfg = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
            companion = Mavsdk(cfg)
            try:
                csys, figures["serial_discovery_s"] = await _connect(
                    companion, f"serial://{stub.links[0].link.path}:921600")
                action, off = ActionAsync(csys), OffboardAsync(csys)
                await bounded(action.arm())
                p0, _ = stub.true_ned()
                await bounded(off.set_position_ned(PositionNedYaw(p0[0], p0[1], -1.0, 0.0)))
                await bounded(off.start())
                assert await first(gtel.subscribe_flight_mode(),
                                   lambda f: f == FlightMode.OFFBOARD, 3.0)
                ok = await asyncio.to_thread(runner.wait_sim, lambda: stub.true_ned()[0][2] < -0.9,
                                             10.0)
                assert ok
            finally:
                companion.destroy()  # the companion dies: setpoints stop mid-flight
            assert await first(gtel.subscribe_flight_mode(), lambda f: f == FlightMode.HOLD, 5.0)
            await asyncio.sleep(0.2)
            collector.cancel()
            assert any("offboard signal lost" in t and "Hold" in t for t in texts), texts

    with StubRunner(stub, speed=4.0) as runner:
        run_mavsdk(main)
    print(f"\nmeasured: {figures}")
    assert figures["udpin_discovery_s"] < 0.5 and figures["serial_discovery_s"] < 0.5
    assert stub.mode_name() == "AUTO.LOITER" and stub.armed
    assert abs(stub.true_ned()[0][2] + 1.0) < 0.3  # it holds where it was


def test_failure_injection_and_parameters():
    port = free_udp_port()
    stub = PixhawkStub(gcs=f"udpout:127.0.0.1:{port}", position_source="vision",
                       params={"MIS_TAKEOFF_ALT": 1.5})

    async def main() -> None:
        async with Mavsdk(_gcs()) as m:
            system, _ = await _connect(m, f"udpin://127.0.0.1:{port}")
            tel, action, mocap = TelemetryAsync(system), ActionAsync(system), MocapAsync(system)
            param = ParamAsync(system)
            # Parameters: read by name (bytewise ints), set, read back, list.
            assert await bounded(param.get_param_float("MPC_XY_CRUISE")) == pytest.approx(5.0)
            assert await bounded(param.get_param_int("EKF2_EV_CTRL")) == 15
            await bounded(param.set_param_float("MPC_XY_CRUISE", 3.0))
            assert await bounded(param.get_param_float("MPC_XY_CRUISE")) == pytest.approx(3.0)
            everything = await bounded(param.get_all_params(), 10.0)
            assert len(everything.int_params) + len(everything.float_params) == len(stub.params)
            # SYS_FAILURE_EN = 0 (PX4's default): MAVSDK refuses locally.
            failure = FailureAsync(system)
            await asyncio.sleep(0.5)  # the plugin reads SYS_FAILURE_EN when it is created
            assert await tel_connected(system)
            with pytest.raises(FailureError) as err:
                await bounded(failure.inject(FailureUnit.SENSOR_VIO, FailureType.OFF, 0))
            assert err.value.result == FailureResult.DISABLED
            await bounded(param.set_param_int("SYS_FAILURE_EN", 1))
            failure = FailureAsync(system)
            await asyncio.sleep(0.5)
            stop = asyncio.Event()
            feeder = asyncio.create_task(_feed_vision(mocap, stub, stop))
            try:
                await first(tel.subscribe_health(), lambda h: h.is_armable, 5.0)
                await bounded(action.arm())
                await bounded(action.takeoff(), 8.0)  # reads MIS_TAKEOFF_ALT first
                ok = await asyncio.to_thread(runner.wait_sim, lambda: stub.mode_name() ==
                                             "AUTO.LOITER" and stub.true_ned()[0][2] < -1.3, 15.0)
                assert ok, f"takeoff: {stub.mode_name()} at {stub.true_ned()[0]}"
                assert await tel_connected(system)  # inject() hangs if the system is gone
                await bounded(failure.inject(FailureUnit.SENSOR_VIO, FailureType.OFF, 0))
                await first(tel.subscribe_health(), lambda h: not h.is_local_position_ok, 4.0)
                assert await first(tel.subscribe_flight_mode(),
                                   lambda f: f == FlightMode.LAND, 4.0)
                assert await first(tel.subscribe_armed(), lambda a: not a, 20.0) is False
                assert await tel_connected(system)
                with pytest.raises(FailureError) as err:
                    await bounded(failure.inject(FailureUnit.SENSOR_AIRSPEED, FailureType.OFF, 0))
                assert err.value.result == FailureResult.UNSUPPORTED
            finally:
                stop.set()
                await feeder

    async def tel_connected(system: object) -> bool:
        return await bounded(system.is_connected())  # type: ignore[attr-defined]

    with StubRunner(stub, speed=4.0) as runner:
        run_mavsdk(main, 60.0)
    texts = [t for _, _, t in stub.statustexts]
    assert any("no local position" in t for t in texts)
    assert stub.vehicle.state.landed and not stub.vehicle.state.crashed
