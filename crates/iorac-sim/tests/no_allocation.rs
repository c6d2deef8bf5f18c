//! The real-time calls of this crate allocate nothing: `MultiSine::eval`,
//! `MultiSine::eval_value`, `Rk4::step` and `Recorder::push_row` within capacity.
//!
//! A counting global allocator counts allocations made by the test thread while a flag is
//! set; this file holds a single test so that no other test thread allocates meanwhile.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DVector;

use iorac_sim::integrate::Rk4;
use iorac_sim::recorder::Recorder;
use iorac_sim::signals::{AmplitudeConfig, FrequencyConfig, SignalConfig};

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn count_allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn real_time_calls_allocate_nothing() {
    // The counter itself works.
    assert!(count_allocations(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);

    let seeded = |dims, base, lo_hz, hi_hz, n, seed| SignalConfig {
        frequencies: FrequencyConfig::Linspace { lo_hz, hi_hz, n },
        amplitudes: AmplitudeConfig::Seeded { dims, base, seed },
        scale: None,
        offset: None,
    };
    let reference = SignalConfig {
        scale: Some(vec![1.0, 1.0, 0.5, 1.0]),
        offset: Some(vec![0.5, -1.0, -0.8, 1.0]),
        ..seeded(4, 0.4, 0.2, 0.3, 10, 1)
    }
    .build()
    .expect("reference");
    let tremor = seeded(2, 0.2, 3.0, 6.0, 7, 2).build().expect("tremor");
    let mut value = DVector::zeros(4);
    let mut rate = DVector::zeros(4);
    let mut acceleration = DVector::zeros(4);
    let mut tremor_value = [0.0; 2];
    let mut rk4 = Rk4::new(8);
    let mut state = DVector::from_element(8, 0.1);
    let mut recorder = Recorder::new(["t", "x0", "x1", "r0"], 1000).expect("recorder");
    let mut row = [0.0; 4];

    let allocations = count_allocations(|| {
        for k in 0..1000 {
            let t = k as f64 * 0.002;
            reference
                .eval(
                    t,
                    value.as_mut_slice(),
                    rate.as_mut_slice(),
                    acceleration.as_mut_slice(),
                )
                .expect("eval");
            tremor.eval_value(t, &mut tremor_value).expect("eval_value");
            // Input held over the step: captured once, used by all four stages.
            let input = value[0] + tremor_value[0];
            rk4.step(
                |_t, x, dx| {
                    for i in 0..4 {
                        dx[i] = x[i + 4];
                        dx[i + 4] = -4.0 * x[i] - 0.5 * x[i + 4] + input;
                    }
                },
                t,
                0.002,
                &mut state,
            )
            .expect("step");
            row[0] = t;
            row[1] = state[0];
            row[2] = state[1];
            row[3] = value[0];
            recorder.push_row(&row).expect("push");
        }
    });
    assert_eq!(allocations, 0, "allocations in the real-time loop");
    assert_eq!(recorder.len(), 1000);
    assert!(state.iter().all(|x| x.is_finite()));
}
