//! The localizer allocates nothing per frame in steady state: every buffer is held in it and
//! cleared, the keyframe is swapped, not copied. Counted with a global allocator that counts.
//! A test binary of its own, not a module of `tests/it/`: the counter sees every thread of the
//! process, and nothing else runs in this one.

use orthonav::config::Config;
use orthonav::localizer::{Attitude, Localizer};
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::ScanGeometry;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn steady_state_frames_do_not_allocate() {
    let cfg = Config::default();
    let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let world = World::office();
    let pose = |k: usize| {
        let th = k as f64 * 0.01;
        Pose {
            x: 4.0 + 1.5 * th.cos(),
            y: 2.5 + th.sin(),
            z: 1.0 + 0.1 * th.sin(),
            yaw: 0.3 * th.sin(),
            ..Pose::default()
        }
    };
    let h: Vec<_> = (0..600)
        .map(|k| {
            world.scan(
                &gh,
                &cfg.horizontal_mount,
                &pose(k),
                k as f64 * 0.025,
                0.01,
                k as u64,
            )
        })
        .collect();
    let v: Vec<_> = (0..600)
        .map(|k| {
            world.scan(
                &gv,
                &cfg.vertical_mount,
                &pose(k),
                k as f64 * 0.025,
                0.01,
                k as u64,
            )
        })
        .collect();
    let mut loc = Localizer::new(&cfg, gh, gv);
    let att = Attitude {
        roll: 0.01,
        pitch: -0.02,
        yaw_rate: Some(0.0),
    };
    for k in 0..300 {
        loc.process_vertical(&v[k], att);
        loc.process_horizontal(&h[k], att);
    }
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 300..600 {
        loc.process_vertical(&v[k], att);
        loc.process_horizontal(&h[k], att);
    }
    let n = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(n, 0, "{n} allocations in 300 steady-state frames");
    assert!(loc.estimate().heading_ok && loc.estimate().height_ok);
}
