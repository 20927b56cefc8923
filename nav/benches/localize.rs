//! One frame of localization (docs/METHOD.md section 5 steps 1-7) on synthetic 1081-beam office
//! scans of a UTM-30LX. Target: under 100 microseconds per frame. Prints the median of a plain
//! timing loop first, then hands over to criterion.

use criterion::{criterion_group, Criterion};
use orthonav::config::Config;
use orthonav::localizer::{Attitude, Localizer};
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::{Scan, ScanGeometry};
use std::hint::black_box;
use std::time::Instant;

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
}

impl Runner {
    fn new() -> Self {
        let (cfg, scans) = office_scans(400);
        let loc = Localizer::new(&cfg, ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
        Runner {
            loc,
            scans,
            k: 0,
            t: 0.0,
        }
    }
    fn frame(&mut self) -> f64 {
        let i = self.k % self.scans.len();
        self.k += 1;
        self.t += 0.025;
        self.scans[i].timestamp_s = self.t;
        self.loc
            .process_horizontal(&self.scans[i], Attitude::default())
            .x
    }
}

fn median_report() {
    let mut r = Runner::new();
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
        "localize one frame (1081 beams): median {:.1} us, p90 {:.1} us, max {:.1} us over {} frames",
        us[us.len() / 2],
        us[us.len() * 9 / 10],
        us[us.len() - 1],
        us.len()
    );
}

fn bench(c: &mut Criterion) {
    let mut r = Runner::new();
    c.bench_function("localize_frame_utm30lx_office", |b| {
        b.iter(|| black_box(r.frame()))
    });
}

criterion_group!(benches, bench);

fn main() {
    median_report();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
