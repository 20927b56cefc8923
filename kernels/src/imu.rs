//! What the stub's accelerometer reads (emulators/pixhawk/streams.py `specific_force_frd`, whose
//! numpy path this is, bit for bit): the world acceleration plus gravity, rotated into the body
//! (R = Rz Ry Rx transposed) and turned from FLU to FRD. numpy's `r.T @ f` for a 3x3 matrix
//! goes to BLAS's gemv, which on this machine sums each component from zero in fused
//! multiply-adds and adds the sum to the zeroed output, that is
//! `fma(r2, f2, fma(r1, f1, fma(r0, f0, 0))) + 0` (tests/pixhawk/test_imu_kernel.py checks that
//! numpy still does); the sines and cosines are libm's, as numpy's are.

/// Standard gravity (emulators/pixhawk/vehicle.py `G`).
const G: f64 = 9.80665;

/// The specific force in the body frame (FRD) for the world acceleration `acc` (ENU) at the
/// attitude `roll`, `pitch`, `yaw` (radians, body FLU).
pub fn specific_force_frd(acc: [f64; 3], roll: f64, pitch: f64, yaw: f64) -> [f64; 3] {
    // numpy adds [0, 0, G] to every component: -0.0 + 0.0 is 0.0.
    let f = [acc[0] + 0.0, acc[1] + 0.0, acc[2] + G];
    let (cr, sr) = (roll.cos(), roll.sin());
    let (cp, sp) = (pitch.cos(), pitch.sin());
    let (cy, sy) = (yaw.cos(), yaw.sin());
    let r = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ];
    // fma(r0, f0, 0) is r0 f0 + 0: one rounding, and -0.0 turned to 0.0.
    let column =
        |j: usize| r[2][j].mul_add(f[2], r[1][j].mul_add(f[1], r[0][j] * f[0] + 0.0)) + 0.0;
    [column(0), -column(1), -column(2)]
}
