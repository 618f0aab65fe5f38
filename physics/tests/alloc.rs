//! The physics step allocates nothing of its own in steady state: its contact, event and scratch buffers
//! are reused. (Rapier's collision pipeline allocates on every step — its change lists and joint sets — so
//! the test compares with the bare Rapier queries on the same poses.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use ringside_physics::bench::capture_bout;
use ringside_physics::{ContactWorld, Mode, Physics, PhysicsConfig};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    f();
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

#[test]
fn detect_allocates_nothing_beyond_rapier_in_steady_state() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/mocap/Boxing_Toes.bvh");
    let bout = capture_bout(&path, 30.0, 1.0, 0.9).unwrap();
    let (a, b) = (bout.models[0].clone(), bout.models[1].clone());
    let mut world = ContactWorld::new(a.clone(), b.clone(), PhysicsConfig::default().contact_margin_m);
    let mut physics = Physics::new(a, b, PhysicsConfig { mode: Mode::Detect, ..Default::default() }).unwrap();
    let mut frames = bout.frames.clone();
    // First passes: buffers grow to their working size.
    for poses in frames.iter_mut() {
        physics.step(poses, 1.0 / 30.0).unwrap();
        world.contacts(&poses[0], &poses[1]);
    }
    physics.reset();
    let rapier = count(|| {
        for f in &bout.frames {
            world.contacts(&f[0], &f[1]);
        }
    });
    let ours = count(|| {
        for poses in frames.iter_mut() {
            physics.step(poses, 1.0 / 30.0).unwrap();
        }
    });
    let n = bout.frames.len() as f64;
    println!("allocations per frame: Rapier query {:.2}, detect step {:.2}", rapier as f64 / n, ours as f64 / n);
    assert!(ours <= rapier, "the step allocates {} more than its Rapier queries over {n} frames", ours - rapier);
}
