//! Bad input never crashes the method or poisons its state (docs/METHOD.md section 9): arbitrary
//! ranges, layouts, timestamps and attitudes in, finite estimates out.

use orthonav::config::Config;
use orthonav::localizer::{Attitude, Localizer};
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::{Scan, ScanGeometry};
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -10.0f64..10.0,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-1e300),
        Just(0.0)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn garbage_scans_never_panic_or_poison(
        frames in proptest::collection::vec(
            (proptest::collection::vec(0u32..40000, 0..1300), 0u32..1200, 0u32..5,
             any_f64(), any_f64(), proptest::option::of(any_f64()), -1.0f64..1.0),
            1..6)
    ) {
        let cfg = Config::default();
        let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
        let mut loc = Localizer::new(&cfg, gh, gv);
        let world = World::office();
        let good = |t: f64| world.scan(&gh, &cfg.horizontal_mount,
            &Pose { x: 4.0, y: 2.5, z: 1.0, ..Pose::default() }, t, 0.03, 1);
        loc.process_horizontal(&good(0.0), Attitude::default());
        let mut t = 0.0;
        for (ranges, first_step, cluster, roll, pitch, yaw_rate, dt) in frames {
            t += dt;
            // now and then a timestamp that is no number at all
            let stamp = if dt > 0.9 { f64::NAN } else { t };
            let scan = Scan { timestamp_s: stamp, first_step, cluster, ranges_mm: ranges };
            let att = Attitude { roll, pitch, yaw_rate };
            loc.process_vertical(&scan, att);
            let e = loc.process_horizontal(&scan, att);
            prop_assert!(e.x.is_finite() && e.y.is_finite() && e.yaw.is_finite(), "{e:?}");
            prop_assert!(e.t.is_finite());
            prop_assert!(e.vx.is_finite() && e.vy.is_finite() && e.z.is_finite() && e.vz.is_finite());
        }
        // and it still localizes on a good scan afterwards
        let e = loc.process_horizontal(&good(t + 0.025), Attitude::default());
        prop_assert!(e.heading_ok && e.x.is_finite());
    }
}
