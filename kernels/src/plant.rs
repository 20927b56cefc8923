//! The plant's 250 Hz step with the autopilot's outer loop before it, many steps in one call:
//! `emulators/pixhawk/flight.py` `control_step` (on its fast path: armed, in the air, a fixed
//! setpoint, no failsafe due), `control.py` `PositionController.update` and `vehicle.py`
//! `Vehicle.step`, the same IEEE operations in the same order on the same values, so every
//! state is the Python plant's bit for bit (tests/pixhawk/test_plant_kernel.py compares them).
//! Python's `math.hypot`, `%`, `min` and `max` are `pymath`'s; sin, cos, tan, asin, atan2 and
//! `np.hypot` are libm's on both sides.

use crate::pymath::{clip, hypot, py_max, py_min, wrap_pi};
use std::f64::consts::PI;

const G: f64 = 9.80665;
const FRESH_S: f64 = 0.5; // estimator.py FRESH_S

/// What stays fixed over the steps: the airframe, the setpoint, the gains, the estimator's frame
/// offset and the deadlines of the failsafes (emulators/pixhawk/ahead.py fills it).
#[repr(C)]
pub struct PlantC {
    pub dt: f64,
    pub t0: f64,
    pub tilt_tau_s: f64,
    pub tilt_max_rad: f64,
    pub thrust_tau_s: f64,
    pub vz_gain: f64,
    pub vz_int_gain: f64,
    pub az_max: f64,
    pub yaw_tau_s: f64,
    pub yaw_rate_max: f64,
    pub drag_per_s: f64,
    pub thrust_frac: f64,
    pub wind: [f64; 3],
    pub ground_z: f64,
    // The setpoint (NED, the estimate's frame; NaN where unused).
    pub sp_pos: [f64; 3],
    pub sp_vel: [f64; 3],
    pub sp_acc: [f64; 3],
    pub sp_yaw: f64,
    pub sp_yaw_rate: f64,
    // MPC_* gains and limits; `amax` is the controller's min(MPC_ACC_HOR, tilt limit).
    pub xy_p: f64,
    pub xy_cruise: f64,
    pub xy_vel_max: f64,
    pub xy_vel_p_acc: f64,
    pub xy_vel_i_acc: f64,
    pub amax: f64,
    pub z_p: f64,
    pub z_vel_max_up: f64,
    pub z_vel_max_dn: f64,
    // The estimate's frame: yaw offset and translation (estimator.py).
    pub delta: f64,
    pub t_off: [f64; 3],
    // Failsafe deadlines: offboard setpoints fresh while t < last_sp + loss_t (when checked),
    // vision fresh while t - last_fused <= FRESH_S (when checked).
    pub check_offboard: u8,
    pub last_sp: f64,
    pub loss_t: f64,
    pub check_fresh: u8,
    pub last_fused: f64,
}

/// The state one step carries to the next (the vehicle's, the controller's).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct StateC {
    pub steps: i64,
    pub t: f64,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub acc: [f64; 3],
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
    pub rates: [f64; 3],
    pub az_actual: f64,
    pub on_ground: f64, // 0 or 1
    pub landed: f64,    // 0 or 1
    pub vz_int: f64,
    pub vel_int: [f64; 2],
    pub yaw_sp: f64,
    pub has_yaw_sp: f64, // 0: the controller's None (no yaw setpoint yet)
}

/// The command the outer loop hands the plant (ENU): a vertical velocity, or with `az_mode` a
/// vertical acceleration instead (the other one is Python's None); the yaw is always given.
#[derive(Clone, Copy)]
pub struct Command {
    pub accel: [f64; 2], // east, north
    pub vz: f64,
    pub az: f64,
    pub az_mode: bool,
    pub yaw: f64,
}

/// Whether the outer loop's failsafes would act at `t` (then Python takes the step).
pub fn failsafe_due(p: &PlantC, t: f64) -> bool {
    // Python's conditions as written (a NaN makes them false, so a failsafe is due).
    let offboard_fresh = t < p.last_sp + p.loss_t;
    let vision_fresh = t - p.last_fused <= FRESH_S;
    (p.check_offboard != 0 && !offboard_fresh) || (p.check_fresh != 0 && !vision_fresh)
}

fn limit(x: f64, y: f64, max: f64) -> (f64, f64) {
    let n = x.hypot(y); // np.hypot: libm's
    if n > max {
        let f = max / n;
        (x * f, y * f)
    } else {
        (x, y)
    }
}

/// `PositionController.update`'s horizontal part: acceleration (north, east), integral updated.
fn horizontal(p: &PlantC, s: &mut StateC, pos: [f64; 3], vel: [f64; 3]) -> (f64, f64) {
    let [spx, spy, _] = p.sp_pos;
    let [svx, svy, _] = p.sp_vel;
    let [sax, say, _] = p.sp_acc;
    let has_pos = !(spx.is_nan() || spy.is_nan());
    let has_vel = !(svx.is_nan() || svy.is_nan());
    let has_acc = !(sax.is_nan() || say.is_nan());
    let (ffx, ffy) = if has_acc { (sax, say) } else { (0.0, 0.0) };
    if !(has_pos || has_vel) {
        s.vel_int = [0.0, 0.0];
        return (ffx, ffy);
    }
    let (mut vx_sp, mut vy_sp) = (0.0, 0.0);
    if has_pos {
        (vx_sp, vy_sp) = (p.xy_p * (spx - pos[0]), p.xy_p * (spy - pos[1]));
        (vx_sp, vy_sp) = limit(vx_sp, vy_sp, p.xy_cruise);
    }
    if has_vel {
        (vx_sp, vy_sp) = (vx_sp + svx, vy_sp + svy);
    }
    (vx_sp, vy_sp) = limit(vx_sp, vy_sp, p.xy_vel_max);
    let (ex, ey) = (vx_sp - vel[0], vy_sp - vel[1]);
    let [ix, iy] = s.vel_int;
    let accx = p.xy_vel_p_acc * ex + p.xy_vel_i_acc * ix + ffx;
    let accy = p.xy_vel_p_acc * ey + p.xy_vel_i_acc * iy + ffy;
    let n = accx.hypot(accy);
    if n > p.amax {
        let f = p.amax / n;
        return (accx * f, accy * f);
    }
    s.vel_int = [ix + ex * p.dt, iy + ey * p.dt];
    (accx, accy)
}

/// `PositionController.update`'s vertical part: (vz, az, whether az is the one given), NED.
fn vertical(p: &PlantC, pos: [f64; 3]) -> (f64, f64, bool) {
    let vz = if !p.sp_pos[2].is_nan() {
        let v = p.z_p * (p.sp_pos[2] - pos[2]);
        if p.sp_vel[2].is_nan() {
            v
        } else {
            v + p.sp_vel[2]
        }
    } else if !p.sp_vel[2].is_nan() {
        p.sp_vel[2]
    } else if !p.sp_acc[2].is_nan() {
        return (0.0, p.sp_acc[2], true);
    } else {
        0.0
    };
    (clip(vz, -p.z_vel_max_up, p.z_vel_max_dn), 0.0, false)
}

/// `flight.control_step` on its fast path: the estimate, the controller, the command (ENU).
pub fn control(p: &PlantC, s: &mut StateC) -> Command {
    let (c, sn) = (p.delta.cos(), p.delta.sin());
    let [x, y, z] = s.pos;
    let [vx, vy, vz] = s.vel;
    let (pn, pe, pd, vn, ve, vd) = (y, x, -z, vy, vx, -vz); // ENU -> NED
    let pos = [
        c * pn - sn * pe + p.t_off[0],
        sn * pn + c * pe + p.t_off[1],
        pd + p.t_off[2],
    ];
    let vel = [c * vn - sn * ve, sn * vn + c * ve, vd];
    let yaw_est = wrap_pi(wrap_pi(PI / 2.0 - s.yaw) + p.delta);
    let (an, ae) = horizontal(p, s, pos, vel);
    let (out_vz, out_az, az_mode) = vertical(p, pos);
    if !p.sp_yaw.is_nan() {
        s.yaw_sp = p.sp_yaw;
    } else if !p.sp_yaw_rate.is_nan() {
        let base = if s.has_yaw_sp == 0.0 {
            yaw_est
        } else {
            s.yaw_sp
        };
        s.yaw_sp = base + p.sp_yaw_rate * p.dt;
    } else if s.has_yaw_sp == 0.0 {
        s.yaw_sp = yaw_est;
    }
    s.has_yaw_sp = 1.0;
    let (ct, st) = ((-p.delta).cos(), (-p.delta).sin());
    let (north, east) = (ct * an - st * ae, st * an + ct * ae);
    Command {
        accel: [east, north],
        vz: -out_vz,
        az: -out_az,
        az_mode,
        yaw: wrap_pi(PI / 2.0 - wrap_pi(s.yaw_sp - p.delta)),
    }
}

/// `Vehicle.step`'s attitude part: desired roll and pitch, the rates, the new attitude. Returns
/// the tilt lag's factor `k`.
fn attitude(p: &PlantC, s: &mut StateC, c: &Command, powered: bool) -> f64 {
    let landed = s.landed != 0.0;
    let (ax, ay) = if powered && !landed {
        (c.accel[0], c.accel[1])
    } else {
        (0.0, 0.0)
    };
    let (cy, sy) = (s.yaw.cos(), s.yaw.sin());
    let (mut a_f, mut a_l) = (cy * ax + sy * ay, -sy * ax + cy * ay);
    let t_z = py_max(G + s.az_actual, 0.5);
    let horiz = hypot(a_f, a_l);
    let max_h = t_z * p.tilt_max_rad.tan();
    if horiz > max_h {
        (a_f, a_l) = (a_f * max_h / horiz, a_l * max_h / horiz);
    }
    let n = (a_f * a_f + a_l * a_l + t_z * t_z).sqrt();
    let roll_d = py_max(-1.0, py_min(1.0, -a_l / n)).asin();
    let pitch_d = a_f.atan2(t_z);
    let mut yaw_rate = 0.0;
    if powered && !landed {
        yaw_rate = wrap_pi(c.yaw - s.yaw) / p.yaw_tau_s;
        yaw_rate = clip(yaw_rate, -p.yaw_rate_max, p.yaw_rate_max);
    }
    let k = py_min(1.0, p.dt / p.tilt_tau_s);
    let roll_rate = (roll_d - s.roll) * k / p.dt;
    let pitch_rate = (pitch_d - s.pitch) * k / p.dt;
    s.roll += roll_rate * p.dt;
    s.pitch += pitch_rate * p.dt;
    s.yaw = wrap_pi(s.yaw + yaw_rate * p.dt);
    s.rates = [roll_rate, pitch_rate, yaw_rate];
    k
}

/// `Vehicle.step` (without turbulence, which the fast path leaves to Python).
pub fn step(p: &PlantC, s: &mut StateC, c: &Command) {
    let dt = p.dt;
    let powered = p.thrust_frac > 0.0;
    let [vx, vy, vz] = s.vel;
    let mut az_target = if c.az_mode {
        s.vz_int = 0.0;
        c.az
    } else {
        let cvz = if c.vz == 0.0 { 0.0 } else { c.vz }; // `c.vz or 0.0`: -0.0 is 0.0
        let err = cvz - vz;
        let target = p.vz_gain * err + p.vz_int_gain * s.vz_int;
        if target.abs() < p.az_max && s.landed == 0.0 {
            s.vz_int += err * dt;
        }
        target
    };
    az_target = clip(az_target, -p.az_max, p.az_max);
    if !powered {
        az_target = -G;
        s.vz_int = 0.0;
    }
    s.az_actual += (az_target - s.az_actual) * py_min(1.0, dt / p.thrust_tau_s);
    let k = attitude(p, s, c, powered);
    let (cr, sr) = (s.roll.cos(), s.roll.sin());
    let (cp, sp) = (s.pitch.cos(), s.pitch.sin());
    let (cy, sy) = (s.yaw.cos(), s.yaw.sin());
    let (bx, by, bz) = (cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp);
    let thrust = if powered {
        py_max(0.0, (G + s.az_actual) / py_max(bz, 0.2)) * p.thrust_frac
    } else {
        0.0
    };
    let [wx, wy, wz] = p.wind;
    let drag = p.drag_per_s;
    let mut acc = [
        thrust * bx - drag * (vx - wx),
        thrust * by - drag * (vy - wy),
        thrust * bz - drag * (vz - wz),
    ];
    acc[2] -= G;
    let mut vel = [vx + acc[0] * dt, vy + acc[1] * dt, vz + acc[2] * dt];
    let mut pos = [
        s.pos[0] + vel[0] * dt,
        s.pos[1] + vel[1] * dt,
        s.pos[2] + vel[2] * dt,
    ];
    let ground = p.ground_z;
    if pos[2] <= ground {
        pos[2] = ground;
        if vel[2] < 0.0 {
            vel[2] = 0.0;
        }
        s.on_ground = 1.0;
    } else if pos[2] > ground + 1e-4 {
        s.on_ground = 0.0;
    }
    let lifting = powered && thrust * bz > G;
    s.landed = if s.on_ground != 0.0 && !lifting {
        1.0
    } else {
        0.0
    };
    if s.landed != 0.0 {
        vel = [0.0; 3];
        acc = [0.0; 3];
        s.roll *= 1.0 - k;
        s.pitch *= 1.0 - k;
    }
    (s.acc, s.vel, s.pos) = (acc, vel, pos);
    s.steps += 1;
    s.t = p.t0 + s.steps as f64 * dt;
}
