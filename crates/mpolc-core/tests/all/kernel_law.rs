//! The no_std kernel's law step (`mpolc_kernel::law::LawStep`) driven directly, without
//! mpolc-core's `Controller` around it, from the matrices of designed laws (the predictor's
//! `PredictionMatrices`, the gains, a compensation's `LtiLaw`), gives `Controller::step`'s
//! forces bit for bit over El Centro in closed loop, on dynamic and on fixed sizes, clipped
//! and not: the kernel's step and the core's cannot part ways.

use std::path::Path;

use mpolc_core::control::compensators;
use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Delay, Gains, Law};
use mpolc_core::control::gains::{molc_gains, olc_gains};
use mpolc_core::control::predictor::{self, Feedback, PredictionMatrices, Predictor};
use mpolc_core::ground::record::{read_record, resample};
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::energy_weight;
use mpolc_kernel::law::{LawStep, LtiStep, OwnedGains, Prediction, Running};
use nalgebra::{Const, DMatrix, Dim, OMatrix, OVector, U1};

/// `m` in sizes `rows` × `cols`.
fn sized<R: Dim, K: Dim>(m: &DMatrix<f64>, rows: R, cols: K) -> OMatrix<f64, R, K>
where
    nalgebra::DefaultAllocator: nalgebra::allocator::Allocator<R, K>,
{
    OMatrix::from_column_slice_generic(rows, cols, m.as_slice())
}

/// The kernel's law from the design's matrices: identities left out (the step copies
/// instead), the running sum's weights A^i X for i = 0…L−1 (A times the one before).
fn kernel_law<S: Dim, C: Dim>(
    p: &PredictionMatrices,
    fb: Feedback<'_>,
    delay: usize,
    lti: Option<LtiStep>,
    (s, c): (S, C),
) -> LawStep<S, C>
where
    nalgebra::DefaultAllocator: mpolc_kernel::law::LawStorage<S, C>,
{
    let square = |m: &DMatrix<f64>| (!m.is_identity(0.0)).then(|| sized(m, s, s));
    let input = |m: &Option<DMatrix<f64>>| m.as_ref().map(|m| sized(m, s, c));
    let prediction = Prediction {
        pz: square(&p.pz),
        pd: OVector::from_column_slice_generic(s, U1, p.pd.as_slice()),
        running: p.running.as_ref().map(|r| Running {
            a: sized(&r.a, s, s),
            powers: (0..delay)
                .scan(r.input.clone(), |term, _| {
                    let power = sized(term, s, c);
                    *term = &r.a * &*term;
                    Some(power)
                })
                .collect(),
            readout: square(&r.readout),
        }),
        w_oldest: input(&p.w_oldest),
        w_newest: input(&p.w_newest),
        w_applied: input(&p.w_applied),
    };
    let feedback = match fb {
        Feedback::Olc { kss } => OwnedGains::Olc { kss: sized(kss, c, s) },
        Feedback::Molc { g1, g2 } => OwnedGains::Molc { g1: sized(g1, c, s), g2: sized(g2, c, s) },
    };
    LawStep::new(prediction, feedback, delay, lti)
}

#[test]
fn the_kernel_law_driven_alone_is_controller_step_bit_for_bit() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/earthquakes/elcentro_1940_rsn6_180.txt");
    let rec = read_record(&path).unwrap();
    let ground = resample(&rec.acceleration, rec.dt, 0.01, 1.0).unwrap();
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let (q, r) = (energy_weight(&model), DMatrix::from_element(1, 1, 1488400.0));
    let (olc, molc) = (olc_gains(&plant.a, &plant.b, &q, &r).unwrap(), molc_gains(&plant.a, &plant.b, &q, &r).unwrap());
    let laws = [
        (Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid),
        (Algorithm::Molc, 30, Compensation::Predictive, Predictor::Zoh),
        (Algorithm::Olc, 30, Compensation::Predictive, Predictor::Trapezoid),
        (Algorithm::Molc, 10, Compensation::None, Predictor::Trapezoid),
        (Algorithm::Olc, 10, Compensation::Smith, Predictor::Trapezoid),
    ];
    let mut compared = 0;
    for (algorithm, steps, compensation, predictor) in laws {
        let law = Law { algorithm, delay: Delay::steps(steps), compensation, predictor };
        let (gains, fb) = match algorithm {
            Algorithm::Olc => (Gains::Olc(&olc), Feedback::Olc { kss: &olc.kss }),
            Algorithm::Molc => (Gains::Molc(&molc), Feedback::Molc { g1: &molc.g1, g2: &molc.g2 }),
        };
        let (p, lti) = match compensation {
            Compensation::Predictive => (predictor::predictive(&ss, &plant, fb, predictor, law.delay).unwrap(), None),
            Compensation::None => (predictor::uncompensated(6), None),
            _ => {
                let built = compensators::build(&ss, &plant, fb, law, None).unwrap();
                (predictor::uncompensated(6), Some(LtiStep::new(built)))
            }
        };
        // No limit, then half the unclipped law's peak force over El Centro.
        let mut peak = 0.0_f64;
        for limited in [false, true] {
            let limit = limited.then_some(peak / 2.0);
            let mut controller = Controller::new(&ss, &plant, gains, law).unwrap();
            let mut dynamic = kernel_law(&p, fb, steps, lti.clone(), (nalgebra::Dyn(6), nalgebra::Dyn(1)));
            let mut fixed = kernel_law(&p, fb, steps, lti.clone(), (Const::<6>, Const::<1>));
            if let Some(l) = limit {
                controller = controller.with_input_limits(&[l]);
                dynamic.set_limits(Some(&[l]));
                fixed.set_limits(Some(&[l]));
            }
            let (mut z, mut clipped) = (DMatrix::<f64>::zeros(6, 1), 0);
            for &d in &ground {
                let u = controller.step(z.as_slice(), d).to_vec();
                for kernel in [dynamic.step(z.as_slice(), d), fixed.step(z.as_slice(), d)] {
                    assert_eq!(
                        kernel[0].to_bits(),
                        u[0].to_bits(),
                        "{law:?}, limit {limit:?}: kernel {kernel:?}, core {u:?}"
                    );
                }
                clipped += usize::from(limit == Some(u[0].abs()));
                peak = peak.max(u[0].abs());
                z = &plant.a * &z + &plant.b * DMatrix::from_row_slice(1, 1, &u) + &plant.e * d;
                compared += 1;
            }
            assert_eq!(limited, clipped > 0, "{law:?}: the limit is reached exactly when there is one");
        }
    }
    assert_eq!(compared, laws.len() * 2 * ground.len());
}
