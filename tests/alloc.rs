//! One full localization trial allocates nothing once its set-up exists.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use losloc::experiment::streams;
use losloc::localization::TrialInput;
use losloc::mechanism::Kinematics;
use losloc::{Localizer, Pose};

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn counter_sees_allocations() {
    // The check can fail: a Vec allocation is counted.
    let n = allocations_during(|| {
        let v: Vec<u64> = Vec::with_capacity(16);
        std::hint::black_box(v);
    });
    assert_eq!(n, 1);
}

#[test]
fn one_trial_allocates_nothing() {
    let loc = Localizer::paper();
    let start = loc.mechanism.home_pose();
    let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let input = TrialInput::new(&loc.mechanism, &start, &desired).unwrap();
    let mut rng = streams::actuation_rng(42, 7);
    let mut sensing = streams::sensing_rng(42, 7);
    // Warm-up outside the counted region (lazy statics, if any).
    loc.trial(&input, &mut rng, &mut sensing, &mut ());
    let n = allocations_during(|| {
        for _ in 0..10 {
            let r = loc.trial(&input, &mut rng, &mut sensing, &mut ());
            std::hint::black_box(r);
        }
    });
    assert_eq!(n, 0, "heap allocations in 10 trials");
}

#[test]
fn a_trial_with_sensor_models_and_every_estimator_allocates_nothing() {
    use losloc::estimation::Method;
    use losloc::sensing::{SensorNoise, Targets};
    let mut loc = Localizer::paper();
    loc.sensing.targets = Targets::ring(12, 6.0).unwrap();
    loc.sensing.noise = SensorNoise {
        psd_sigma_mm: 1e-4,
        resolution_mm: 1e-5,
        pointing_sigma_rad: 1e-7,
        readings_per_ray: 2,
    };
    loc.method = Method::Ml;
    // The full study: every estimator compared, the bound at every measurement.
    loc.study = losloc::localization::Study::FULL;
    let start = loc.mechanism.home_pose();
    let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let input = TrialInput::new(&loc.mechanism, &start, &desired).unwrap();
    let mut rng = streams::actuation_rng(42, 7);
    let mut sensing = streams::sensing_rng(42, 7);
    let mut records = Vec::with_capacity(64);
    loc.trial(&input, &mut rng, &mut sensing, &mut ());
    let n = allocations_during(|| {
        for _ in 0..5 {
            let r = loc.trial(&input, &mut rng, &mut sensing, &mut ());
            std::hint::black_box(r);
        }
    });
    assert_eq!(n, 0, "heap allocations in 5 noisy trials");
    // The trial really compared the estimators and bounded them.
    loc.trial(&input, &mut rng, &mut sensing, &mut records);
    let first = &records[0];
    assert!(first.crlb_std.is_some() && first.comparison.is_some());
    assert_eq!(first.comparison.unwrap().compared(), [true; 3]);
    // Without a study: the loop's estimator alone, still no allocation, nothing compared.
    loc.study = losloc::localization::Study::default();
    let n = allocations_during(|| {
        for _ in 0..5 {
            let r = loc.trial(&input, &mut rng, &mut sensing, &mut ());
            std::hint::black_box(r);
        }
    });
    assert_eq!(n, 0, "heap allocations in 5 noisy trials without a study");
    records.clear();
    let r = loc.trial(&input, &mut rng, &mut sensing, &mut records);
    assert!(
        r.desired_crlb_std.is_some(),
        "the bound at the desired pose"
    );
    assert!(records[0].crlb_std.is_none() && records[0].comparison.is_none());
}

#[test]
fn recording_a_trial_into_a_warm_map_bin_allocates_nothing() {
    use losloc::summary::map::{MapGeometry, MapState, PoseAxis};
    let loc = Localizer::paper();
    let start = loc.mechanism.home_pose();
    let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let input = TrialInput::new(&loc.mechanism, &start, &desired).unwrap();
    let mut rng = streams::actuation_rng(42, 7);
    let mut sensing = streams::sensing_rng(42, 7);
    let r = loc.trial(&input, &mut rng, &mut sensing, &mut ());
    assert!(r.final_offset.is_some());
    let mut map = MapState::new(MapGeometry {
        axes: [PoseAxis::X, PoseAxis::Z],
        bins: [24, 24],
        range: [[-15.0, 15.0], [-15.0, 15.0]],
    });
    // The first trial of a bin allocates it (and its histogram's slot).
    assert!(allocations_during(|| map.record(&desired.0, &r)) > 0);
    let n = allocations_during(|| {
        for _ in 0..10 {
            map.record(&desired.0, &r);
        }
    });
    assert_eq!(n, 0, "heap allocations recording 10 trials into a warm bin");
    assert_eq!(map.trials(), 11);
}
