//! The real-time step never touches the heap: a counting global allocator watches
//! `Controller::step` for every law over 2·10⁴ steps. (Its own test binary, so no other
//! test's allocations are counted.)

// A global allocator can only be written with `unsafe`.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use mpolc_core::config::energy_weight;
use mpolc_core::controller::{Algorithm, Compensation, Controller, Gains, Law};
use mpolc_core::discretize::discretize;
use mpolc_core::gains::{molc_gains, olc_gains};
use mpolc_core::model::Model;
use mpolc_core::predictor::Predictor;
use nalgebra::DMatrix;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_step_does_not_allocate() {
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let q = energy_weight(&model);
    let r = DMatrix::from_element(1, 1, 1488400.0);
    let olc = olc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    let molc = molc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    let laws = [
        (0, Compensation::None, Predictor::Trapezoid),
        (30, Compensation::None, Predictor::Trapezoid),
        (30, Compensation::Predictive, Predictor::Trapezoid),
        (30, Compensation::Predictive, Predictor::Zoh),
    ];
    // The counter is live: a heap allocation is seen.
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    drop(std::hint::black_box(vec![1u8; 16]));
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before, "counting allocator is not installed");
    let mut checked = 0;
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        let gains = match algorithm {
            Algorithm::Olc => Gains::Olc(&olc),
            Algorithm::Molc => Gains::Molc(&molc),
        };
        for (delay_steps, compensation, predictor) in laws {
            let law = Law { algorithm, delay_steps, compensation, predictor };
            let mut controller = Controller::new(&ss, &plant, gains, law).unwrap();
            let mut z = [0.0; 6];
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            let mut sum = 0.0;
            for step in 0..20_000 {
                let d = ((step as f64) * 0.37).sin();
                z[step % 6] = 1e-3 * d;
                sum += controller.step(&z, d)[0];
            }
            let after = ALLOCATIONS.load(Ordering::SeqCst);
            assert!(sum.is_finite());
            assert_eq!(after - before, 0, "{law:?} allocated {} times in 20000 steps", after - before);
            // The fixed-size controller, and a sweep's plant update on stack matrices.
            let mut fixed = controller.fixed::<6, 1>().unwrap();
            let a = nalgebra::SMatrix::<f64, 6, 6>::from_iterator(plant.a.iter().copied());
            let b = nalgebra::SVector::<f64, 6>::from_iterator(plant.b.iter().copied());
            let mut zf = nalgebra::SVector::<f64, 6>::zeros();
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            for step in 0..20_000 {
                let d = ((step as f64) * 0.37).sin();
                let u = fixed.step(zf.as_slice(), d)[0];
                zf = a * zf * 0.5 + b * (u * 1e-9);
            }
            assert_eq!(ALLOCATIONS.load(Ordering::SeqCst) - before, 0, "{law:?} fixed-size step allocated");
            checked += 1;
        }
    }
    assert_eq!(checked, 8);

    // The sweep path, `simulate`: its allocations (history buffers sized up front) do not
    // grow with the number of steps.
    let law = Law {
        algorithm: Algorithm::Molc,
        delay_steps: 30,
        compensation: Compensation::Predictive,
        predictor: Predictor::Trapezoid,
    };
    let mut controller = Controller::new(&ss, &plant, Gains::Molc(&molc), law).unwrap();
    let mut count = |steps: usize| {
        let ground: Vec<f64> = (0..steps).map(|k| (k as f64 * 0.1).sin()).collect();
        controller.reset();
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let sim = mpolc_core::simulate::simulate(&plant, &ground, Some(&mut controller), f64::INFINITY);
        let n = ALLOCATIONS.load(Ordering::SeqCst) - before;
        assert_eq!(sim.steps(), steps);
        n
    };
    let (short, long) = (count(1_000), count(50_000));
    assert_eq!(short, long, "simulate allocates per step ({short} allocations for 1000 steps, {long} for 50000)");
}
