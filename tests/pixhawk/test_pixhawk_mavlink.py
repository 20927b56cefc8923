"""The stub through pymavlink on the companion pty, in lockstep: the navigator's setpoints, the
estimate-frame rotation, commands and acks, streams and intervals, params, failures, bad bytes."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pixhawk_helpers import MavPeer
from pymavlink.dialects.v20 import common as M

from emulators.loop import LoopDevice
from emulators.pixhawk import PixhawkStub, Vehicle
from emulators.pixhawk.frames import rot_z

NAV_MASK = 2335  # acceleration x/y, velocity z, yaw (CONTRACT.md)


@pytest.fixture
def truth_peer():
    peer = MavPeer(PixhawkStub(Vehicle((0.0, 0.0, 0.0, 0.0)), companion="pty:",
                               position_source="truth"))
    peer.run(0.05)
    yield peer
    peer.close()
    assert peer.stub.counters.handler_errors == 0, peer.stub.last_handler_error


@pytest.fixture
def vision_peer():
    peer = MavPeer(PixhawkStub(Vehicle((3.0, 1.0, 0.0, 0.2)), companion="pty:",
                               position_source="vision", params={"SYS_FAILURE_EN": 1}))
    peer.run(0.05)
    yield peer
    peer.close()
    assert peer.stub.counters.handler_errors == 0, peer.stub.last_handler_error


def _nav_setpoint(peer: MavPeer, ax: float, ay: float, vz: float, yaw: float) -> None:
    peer.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, NAV_MASK,
                                                0, 0, 0, 0, 0, vz, ax, ay, 0, yaw, 0)


def _arm_offboard(peer: MavPeer, each) -> None:
    peer.run(0.1, each=each)
    ack = peer.command(M.MAV_CMD_DO_SET_MODE, 1, 6, each=each)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    ack = peer.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, each=each)
    assert ack.result == M.MAV_RESULT_ACCEPTED


def test_heartbeat_is_px4_shaped_and_streams_run_at_companion_rates(truth_peer):
    got = truth_peer.run(2.0)
    hbs = [m for m in got if m.get_type() == "HEARTBEAT"]
    assert hbs and all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in hbs)
    hb = hbs[-1]
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == (4 << 16) | (3 << 24)  # PX4 boots in AUTO.LOITER (HOLD)
    assert len(hbs) in (2, 3)  # 1 Hz (plus one for the new peer)
    rates = {t: sum(m.get_type() == t for m in got) / 2.0 for t in
             ("ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "HIGHRES_IMU")}
    assert rates["ATTITUDE"] == pytest.approx(100, abs=3)
    assert rates["ATTITUDE_QUATERNION"] == pytest.approx(100, abs=3)
    assert rates["LOCAL_POSITION_NED"] == pytest.approx(30, abs=2)
    assert rates["HIGHRES_IMU"] == pytest.approx(50, abs=2)
    imu = [m for m in got if m.get_type() == "HIGHRES_IMU"][-1]
    assert imu.zacc == pytest.approx(-9.80665, abs=1e-3)  # FRD specific force at rest


def test_set_message_interval_and_request_message(truth_peer):
    p = truth_peer
    ack = p.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 100_000)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    got = p.run(2.0)
    assert sum(m.get_type() == "ATTITUDE" for m in got) == pytest.approx(20, abs=1)
    ack = p.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, -1)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert not [m for m in p.run(1.0) if m.get_type() == "LOCAL_POSITION_NED"]
    ack = p.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 0)
    assert [m for m in p.run(1.0) if m.get_type() == "LOCAL_POSITION_NED"]
    p.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    got = p.run(0.2)
    ver = [m for m in got if m.get_type() == "AUTOPILOT_VERSION"]
    assert ver and ver[0].capabilities == 0xE4EF
    p.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION,
                            0, 0, 0, 0, 0, 0)
    assert [m for m in p.run(0.2) if m.get_type() == "HOME_POSITION"]
    ack = p.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, 0, 0, 0)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    ack = p.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED


def test_timesync_and_ping_answered(truth_peer):
    p = truth_peer
    p.run(0.5)
    p.mav.timesync_send(0, 123456789)
    p.mav.ping_send(42, 7, 0, 0)
    got = p.run(0.05)
    ts = [m for m in got if m.get_type() == "TIMESYNC" and m.ts1 == 123456789]
    assert ts and ts[0].tc1 == pytest.approx(p.now * 1e9, abs=0.1e9)
    pings = [m for m in got if m.get_type() == "PING"]
    assert pings and (pings[0].time_usec, pings[0].seq, pings[0].target_system) == (42, 7, 245)


def test_params_bytewise_by_name_and_index_and_set(truth_peer):
    p = truth_peer
    p.mav.param_request_read_send(1, 1, b"SYS_FAILURE_EN", -1)
    got = [m for m in p.run(0.1) if m.get_type() == "PARAM_VALUE"]
    assert got[0].param_id == "SYS_FAILURE_EN" and got[0].param_type == M.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", got[0].param_value))[0] == 0
    index = got[0].param_index
    p.mav.param_request_read_send(1, 1, b"", index)
    assert [m for m in p.run(0.1) if m.get_type() == "PARAM_VALUE"][0].param_id == "SYS_FAILURE_EN"
    one = struct.unpack("<f", struct.pack("<i", 1))[0]
    p.mav.param_set_send(1, 1, b"SYS_FAILURE_EN", one, M.MAV_PARAM_TYPE_INT32)
    p.mav.param_set_send(1, 1, b"MPC_XY_CRUISE", 2.5, M.MAV_PARAM_TYPE_REAL32)
    echoed = [m for m in p.run(0.1) if m.get_type() == "PARAM_VALUE"]
    assert {m.param_id for m in echoed} == {"SYS_FAILURE_EN", "MPC_XY_CRUISE"}
    assert p.stub.params["SYS_FAILURE_EN"] == 1 and p.stub.params["MPC_XY_CRUISE"] == 2.5
    p.mav.param_request_list_send(1, 1)
    listed = [m for m in p.run(0.2) if m.get_type() == "PARAM_VALUE"]
    assert len({m.param_id for m in listed}) == len(p.stub.params)
    p.mav.param_request_read_send(1, 1, b"NO_SUCH_PARAM", -1)
    assert not [m for m in p.run(0.1) if m.get_type() == "PARAM_VALUE"]  # PX4: silence


def test_navigator_setpoints_2335_fly_the_vehicle(truth_peer):
    p = truth_peer
    _arm_offboard(p, lambda t: _nav_setpoint(p, 0.0, 0.0, -0.5, 0.0))
    p.run(3.0, step=0.025, each=lambda t: _nav_setpoint(p, 0.0, 0.0, -0.5, 0.0))
    s = p.stub.vehicle.state
    assert s.vel[2] == pytest.approx(0.5, abs=0.02)  # climbing (ENU up) as commanded
    assert not s.landed
    # Acceleration north (NED x) with height held and a yaw to 0.6 rad (NED).
    v0 = s.vel.copy()
    p.run(1.0, step=0.025, each=lambda t: _nav_setpoint(p, 0.8, 0.0, 0.0, 0.6))
    dv = p.stub.vehicle.state.vel - v0
    assert dv[1] == pytest.approx(0.8 * 1.0, rel=0.3)  # north is ENU y; drag and the tilt lag
    assert abs(dv[0]) < 0.05
    p.run(2.0, step=0.025, each=lambda t: _nav_setpoint(p, 0.0, 0.0, 0.0, 0.6))
    assert p.stub.true_ned()[1] == pytest.approx(0.6, abs=0.02)
    lpn = [m for m in p.drain() + p.run(0.1) if m.get_type() == "LOCAL_POSITION_NED"][-1]
    assert lpn.vx > 0.3 and lpn.z < -1.0  # moving north, above the floor
    assert p.stub.counters.setpoints > 200


def test_estimate_frame_rotates_setpoints_into_the_true_frame(vision_peer):
    """The navigator's map frame is the truth rotated by 90 degrees and shifted: an acceleration
    along map-north must come out along the true direction that map-north is."""
    p, stub = vision_peer, vision_peer.stub
    delta, offset = math.pi / 2, np.array([-3.0, 5.0, 0.0])

    def vision(t: float) -> None:
        pt, yaw = stub.true_ned()
        pe = rot_z(delta, pt) + offset
        p.mav.vision_position_estimate_send(int(t * 1e6), *pe, 0.0, 0.0, yaw + delta)

    def nav(ax: float, vz: float) -> callable:
        return lambda t: (vision(t), _nav_setpoint(p, ax, 0.0, vz, delta + 0.2))

    _arm_offboard(p, nav(0.0, -0.5))
    p.run(3.0, step=0.025, each=nav(0.0, -0.5))
    v0 = stub.vehicle.state.vel.copy()
    p.run(1.0, step=0.025, each=nav(0.8, 0.0))
    dv_ned = np.array([stub.vehicle.state.vel[1] - v0[1], stub.vehicle.state.vel[0] - v0[0]])
    # True direction of map-north: Rz(-delta) (1, 0) = (0, -1): true west.
    assert dv_ned[1] == pytest.approx(-0.8, rel=0.3) and abs(dv_ned[0]) < 0.05
    est_p, est_v = stub.estimated_position()
    assert est_v[0] == pytest.approx(-dv_ned[1] + 0.0, abs=0.1)  # the estimate sees map-north
    assert stub.estimated_yaw() == pytest.approx(delta + 0.2, abs=0.03)
    assert stub.true_ned()[1] == pytest.approx(0.2, abs=0.03)
    pt, _ = stub.true_ned()
    assert np.allclose(est_p, rot_z(delta, pt) + offset, atol=0.05)


def test_arming_refused_without_position_and_offboard_without_setpoints(vision_peer):
    p = vision_peer
    assert p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert p.command(M.MAV_CMD_DO_SET_MODE, 1, 6).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert p.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4).result == M.MAV_RESULT_UNSUPPORTED  # MISSION
    status = [m for m in p.run(1.0) if m.get_type() == "SYS_STATUS"][-1]
    assert not status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert not status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_VISION_POSITION
    assert not [m for m in p.rx if m.get_type() == "LOCAL_POSITION_NED"]
    texts = [m.text for m in p.rx if m.get_type() == "STATUSTEXT"]
    assert any("Arming denied" in t for t in texts)


def _hover_with_vision(p: MavPeer) -> callable:
    stub = p.stub

    def each(t: float) -> None:
        pt, yaw = stub.true_ned()
        p.mav.vision_position_estimate_send(int(t * 1e6), *pt, 0.0, 0.0, yaw)
        p.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 2552, pt[0],
                                                 pt[1], -1.5, 0, 0, 0, 0, 0, 0, 0, 0)

    _arm_offboard(p, each)
    p.run(4.0, step=0.025, each=each)
    assert stub.true_ned()[0][2] == pytest.approx(-1.5, abs=0.1)
    return each


def test_vio_failures_and_position_loss_failsafe(vision_peer):
    p, stub = vision_peer, vision_peer.stub
    each = _hover_with_vision(p)
    # Delayed: the estimate lags the truth while the vehicle moves, but stays valid.
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 6, 6, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    p.run(0.6, step=0.025, each=each)
    stub.vehicle.shove((1.0, 0.0, 0.0))
    lag = []
    p.run(0.4, step=0.025, each=lambda t: (each(t), lag.append(
        abs(stub.estimated_position()[0][1] - stub.true_ned()[0][1]))))
    assert max(lag) > 0.1  # the estimate trails the moving truth
    assert stub.estimator.position_valid(p.now) and stub.mode_name() == "OFFBOARD"
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 6, 0, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    # Stuck: the same pose repeats; the estimate stops following a shove.
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 6, 2, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    est_before = stub.estimated_position()[0].copy()
    p.run(0.5, step=0.025, each=each)
    stub.vehicle.shove((0.5, 0.0, 0.0))
    p.run(0.5, step=0.025, each=each)
    true_move = abs(stub.true_ned()[0][1] - est_before[1])
    assert np.linalg.norm(stub.estimated_position()[0] - est_before) < true_move
    # Off: vision is ignored -> vision bit unhealthy -> LAND after COM_POS_FS_DELAY.
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 6, 1, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    got = p.run(2.0, step=0.025, each=each)
    assert stub.mode_name() == "AUTO.LAND"
    texts = [m.text for m in got if m.get_type() == "STATUSTEXT"]
    assert "Failsafe: no local position, landing" in texts
    modes = {m.custom_mode for m in got if m.get_type() == "HEARTBEAT"}
    assert (4 << 16) | (6 << 24) in modes
    p.run(6.0, step=0.025, each=each)
    assert stub.vehicle.state.landed and not stub.armed


def test_sensor_failures_corrupt_the_reported_attitude(vision_peer):
    p, stub = vision_peer, vision_peer.stub
    each = _hover_with_vision(p)

    def attitudes(got: list) -> np.ndarray:
        return np.array([(m.roll, m.pitch) for m in got if m.get_type() == "ATTITUDE"])

    calm = attitudes(p.run(0.5, step=0.025, each=each))
    assert np.abs(calm).max() < 0.05
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 0, 3, 0, each=each).result == M.MAV_RESULT_ACCEPTED  # garbage
    noisy = attitudes(p.run(0.5, step=0.025, each=each))
    assert noisy.std() > 0.2
    status = [m for m in p.rx if m.get_type() == "SYS_STATUS"][-1]
    assert not status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 0, 0, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 1, 2, 0, each=each).result == M.MAV_RESULT_ACCEPTED  # stuck
    stub.vehicle.shove((2.0, 0.0, 0.0))  # the airframe tilts to stop; the report does not move
    stuck = attitudes(p.run(0.5, step=0.025, each=each))
    assert np.ptp(stuck, axis=0).max() == 0.0
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 1, 0, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 3, 1, 0, each=each).result == M.MAV_RESULT_UNSUPPORTED  # baro
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 6, 3, 0, each=each).result == M.MAV_RESULT_UNSUPPORTED


def test_mavlink_signal_and_motor_failures(vision_peer):
    p, stub = vision_peer, vision_peer.stub
    each = _hover_with_vision(p)
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 105, 1, 0, each=each) is None  # silent at once, no ack
    assert not p.run(0.5, step=0.025, each=each)
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 105, 0, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    assert [m for m in p.run(0.2) if m.get_type() == "ATTITUDE"]
    assert p.command(M.MAV_CMD_INJECT_FAILURE, 101, 1, 0, each=each).result == M.MAV_RESULT_ACCEPTED
    p.run(1.0, step=0.025, each=each)
    assert stub.vehicle.state.landed or stub.vehicle.state.vel[2] < -1.0  # falling


def test_failure_injection_denied_when_disabled(truth_peer):
    ack = truth_peer.command(M.MAV_CMD_INJECT_FAILURE, 6, 1, 0)
    assert ack.result == M.MAV_RESULT_DENIED
    assert truth_peer.stub.failures.active == {}


def test_offboard_loss_goes_to_hold_and_land_and_takeoff_commands(truth_peer):
    p, stub = truth_peer, truth_peer.stub

    def each(t: float) -> None:
        p.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 2552, 0, 0,
                                                 -1.0, 0, 0, 0, 0, 0, 0, 0, 0)

    _arm_offboard(p, each)
    p.run(4.0, step=0.05, each=each)
    got = p.run(1.5)  # no setpoints: COM_OF_LOSS_T = 1 s
    assert stub.mode_name() == "AUTO.LOITER"
    assert any(m.get_type() == "STATUSTEXT" and "offboard signal lost" in m.text for m in got)
    z_hold = stub.true_ned()[0][2]
    p.run(2.0)
    assert stub.true_ned()[0][2] == pytest.approx(z_hold, abs=0.05)
    assert p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == \
        M.MAV_RESULT_TEMPORARILY_REJECTED  # in the air
    assert p.command(M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_ACCEPTED
    got = p.run(6.0)
    states = {m.landed_state for m in got if m.get_type() == "EXTENDED_SYS_STATE"}
    assert M.MAV_LANDED_STATE_LANDING in states and stub.vehicle.state.landed
    p.run(2.5)
    assert not stub.armed  # COM_DISARM_LAND
    assert p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert p.command(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED
    p.run(5.0)
    assert stub.mode_name() == "AUTO.LOITER"
    assert stub.true_ned()[0][2] == pytest.approx(-2.5, abs=0.15)  # MIS_TAKEOFF_ALT
    assert p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == M.MAV_RESULT_ACCEPTED


def test_malformed_bytes_are_counted_and_never_crash(truth_peer):
    p, stub = truth_peer, truth_peer.stub
    rng = np.random.default_rng(3)
    good = M.MAVLink(None, 245, 190)
    hb = good.heartbeat_encode(6, 8, 0, 0, 4).pack(good)
    bad_crc = bytearray(hb)
    bad_crc[-1] ^= 0xFF
    cmd = good.command_long_encode(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    p.write(rng.integers(0, 256, 2000, dtype=np.uint8).tobytes())
    p.write(bytes(bad_crc))
    p.write(hb[:7])  # truncated: swallows the start of what follows
    p.write(hb + hb + bytes([0xFD, 0xFF, 0x00]) + bytes(300))
    p.run(0.2)
    before = stub.counters.bad_frames
    assert before >= 3 and stub.counters.handler_errors == 0
    p.write(cmd.pack(good))
    got = p.run(0.2)
    assert [m for m in got if m.get_type() == "COMMAND_ACK" and m.command == 512]
    assert [m for m in got if m.get_type() == "AUTOPILOT_VERSION"]


class _NullLink(LoopDevice):
    url = "null"
    on_bytes = None
    tap = None

    def send(self, data: bytes, now: float) -> None:
        pass

    def close(self) -> None:
        pass

    def describe(self) -> dict:
        return {}


_fuzz_stub = PixhawkStub(position_source="truth")
_fuzz_link = _fuzz_stub.add_link(_NullLink(), "companion")
_frames = [m.pack(M.MAVLink(None, 245, 190)) for m in (
    M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
    M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
    M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 2335, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                                    0, 0),
    M.MAVLink_vision_position_estimate_message(0, 1, 2, 3, 0, 0, 0, [math.nan] * 21, 0),
)]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.one_of(st.binary(max_size=80), st.sampled_from(_frames),
                          st.tuples(st.sampled_from(_frames), st.integers(0, 60),
                                    st.integers(0, 255)).map(
                              lambda f: f[0][:f[1]] + bytes([f[2]]) + f[0][f[1] + 1:])),
                max_size=12))
def test_fuzzed_byte_streams_never_raise(chunks):
    for c in chunks:
        _fuzz_stub.on_bytes(_fuzz_link, bytes(c), 1.0)
    assert _fuzz_stub.counters.handler_errors == 0, _fuzz_stub.last_handler_error


@pytest.mark.parametrize("mask", [0x800, 0x9C0])  # pos+vel+acc (+yaw), pos+vel+yaw
def test_combined_mavsdk_type_masks_track_position_with_feed_forward(truth_peer, mask):
    p, stub = truth_peer, truth_peer.stub

    def each(t: float) -> None:
        p.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask, 1.0, 2.0,
                                                 -1.2, 0, 0, 0, 0, 0, 0, 1.0, 0)

    _arm_offboard(p, each)
    p.run(10.0, step=0.05, each=each)
    assert np.allclose(stub.true_ned()[0], [1.0, 2.0, -1.2], atol=0.05)
    assert stub.true_ned()[1] == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("kind", ["ODOMETRY", "ATT_POS_MOCAP"])
def test_odometry_and_mocap_are_fused_like_vision(vision_peer, kind):
    p, stub = vision_peer, vision_peer.stub
    seen: list[str] = []
    stub.on_companion_message = lambda m, t: seen.append(m.get_type())
    yaw_map = 0.7
    q = [math.cos(yaw_map / 2), 0.0, 0.0, math.sin(yaw_map / 2)]

    def each(t: float) -> None:
        if kind == "ODOMETRY":
            p.mav.odometry_send(int(t * 1e6), M.MAV_FRAME_LOCAL_FRD, M.MAV_FRAME_BODY_FRD,
                                4.0, -1.0, -0.0, q, 0, 0, 0, 0, 0, 0,
                                [math.nan] * 21, [math.nan] * 21, 0, M.MAV_ESTIMATOR_TYPE_VIO, 100)
        else:
            p.mav.att_pos_mocap_send(int(t * 1e6), q, 4.0, -1.0, -0.0, [math.nan] * 21)

    p.run(0.5, step=0.025, each=each)
    assert stub.counters.vision >= 15 and kind in seen
    est, _ = stub.estimated_position()
    assert np.allclose(est, [4.0, -1.0, 0.0], atol=1e-6)
    assert stub.estimated_yaw() == pytest.approx(yaw_map, abs=1e-6)
    lpn = [m for m in p.rx if m.get_type() == "LOCAL_POSITION_NED"][-1]
    assert (lpn.x, lpn.y) == pytest.approx((4.0, -1.0), abs=1e-4)
    att = [m for m in p.rx if m.get_type() == "ATTITUDE"][-1]
    assert att.yaw == pytest.approx(yaw_map, abs=1e-4)  # EV yaw fusion: heading in the map frame
    assert p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, each=each).result == \
        M.MAV_RESULT_ACCEPTED
    assert p.command(M.MAV_CMD_DO_SET_MODE, 1, 3, each=each).result == M.MAV_RESULT_ACCEPTED
    assert stub.mode_name() == "POSCTL"


def test_a_stub_without_a_gyro_says_so():
    """docs/CONTRACT.md: no 3D_GYRO in SYS_STATUS, no gyro bits in HIGHRES_IMU, NaN rates."""
    import math

    from pymavlink.dialects.v20 import common as M

    from emulators.pixhawk import PixhawkStub
    from emulators.pixhawk import streams as S
    from emulators.pixhawk.linkstate import LinkState

    for has_gyro in (True, False):
        stub = PixhawkStub(companion=None, gcs=None, has_gyro=has_gyro)
        lk = LinkState(None, "companion", {}, 0.0)  # the builders read the stub alone
        status = S.sys_status(stub, lk, 0.0).message()
        imu = S.highres_imu(stub, lk, 0.0).message()
        att = S.attitude(stub, lk, 0.0).message()
        gyro_bit = M.MAV_SYS_STATUS_SENSOR_3D_GYRO
        for field in ("onboard_control_sensors_present", "onboard_control_sensors_enabled",
                      "onboard_control_sensors_health"):
            assert bool(getattr(status, field) & gyro_bit) == has_gyro, field
        assert bool(imu.fields_updated & 0x38) == has_gyro
        rates = (att.rollspeed, att.pitchspeed, att.yawspeed, imu.xgyro, imu.ygyro, imu.zgyro)
        assert all(math.isnan(r) for r in rates) == (not has_gyro)
        assert all(math.isfinite(r) for r in rates) == has_gyro
