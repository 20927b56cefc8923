//! One frame of localization (docs/METHOD.md section 5 steps 1-7) on synthetic 1081-beam office
//! scans of a UTM-30LX, with the autopilot's yaw rate (what a flight has; target: under 100
//! microseconds per frame) and without it (laser only: every point aligned with the keyframe's
//! surfaces, a few times dearer). Prints the median of a plain timing loop for each first, then
//! hands over to criterion.

use criterion::{criterion_group, Criterion};
use orthonav::config::Config;
use orthonav::localizer::{Attitude, Localizer};
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::{Scan, ScanGeometry};
use std::hint::black_box;
use std::time::Instant;

const FRAMES: usize = 400;
const PERIOD_S: f64 = 0.025;

/// The loop's yaw rate at frame `k` (rad/s): d/dt of 0.3 sin(th), th advancing a turn in FRAMES.
fn yaw_rate(k: usize) -> f64 {
    let th = std::f64::consts::TAU * k as f64 / FRAMES as f64;
    0.3 * th.cos() * std::f64::consts::TAU / (FRAMES as f64 * PERIOD_S)
}

/// Scans along a closed loop, so cycling through them never jumps.
fn office_scans(n: usize) -> (Config, Vec<Scan>) {
    let cfg = Config::default();
    let world = World::office();
    let g = ScanGeometry::utm30lx();
    let scans = (0..n)
        .map(|k| {
            let th = std::f64::consts::TAU * k as f64 / n as f64;
            let pose = Pose {
                x: 4.0 + 1.5 * th.cos(),
                y: 2.5 + 1.0 * th.sin(),
                z: 1.0,
                yaw: 0.3 * th.sin(),
                ..Pose::default()
            };
            world.scan(&g, &cfg.horizontal_mount, &pose, 0.0, 0.03, k as u64)
        })
        .collect();
    (cfg, scans)
}

struct Runner {
    loc: Localizer,
    scans: Vec<Scan>,
    k: usize,
    t: f64,
    gyro: bool,
}

impl Runner {
    fn new(gyro: bool) -> Self {
        let (cfg, scans) = office_scans(FRAMES);
        let loc = Localizer::new(&cfg, ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
        Runner {
            loc,
            scans,
            k: 0,
            t: 0.0,
            gyro,
        }
    }
    fn frame(&mut self) -> f64 {
        let i = self.k % self.scans.len();
        self.k += 1;
        self.t += PERIOD_S;
        self.scans[i].timestamp_s = self.t;
        let attitude = Attitude {
            yaw_rate: self.gyro.then(|| yaw_rate(i)),
            ..Attitude::default()
        };
        self.loc.process_horizontal(&self.scans[i], attitude).x
    }
}

fn median_report(gyro: bool) {
    let mut r = Runner::new(gyro);
    for _ in 0..400 {
        black_box(r.frame());
    }
    let mut us: Vec<f64> = (0..2000)
        .map(|_| {
            let t0 = Instant::now();
            black_box(r.frame());
            t0.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    us.sort_by(f64::total_cmp);
    println!(
        "localize one frame (1081 beams, {}): median {:.1} us, p90 {:.1} us, max {:.1} us over {} frames",
        if gyro { "with the yaw rate" } else { "laser only" },
        us[us.len() / 2],
        us[us.len() * 9 / 10],
        us[us.len() - 1],
        us.len()
    );
}

fn bench(c: &mut Criterion) {
    let mut r = Runner::new(true);
    c.bench_function("localize_frame_utm30lx_office", |b| {
        b.iter(|| black_box(r.frame()))
    });
    let mut r = Runner::new(false);
    c.bench_function("localize_frame_utm30lx_office_laser_only", |b| {
        b.iter(|| black_box(r.frame()))
    });
}

criterion_group!(benches, bench);

fn main() {
    median_report(true);
    median_report(false);
    benches();
    Criterion::default().configure_from_args().final_summary();
}
