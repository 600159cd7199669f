//! The sensors' normal deviates (`Ziggurat::sample`, numerics/random.rs) against the
//! standard normal distribution: moments, the CDF at points across the range and the tail
//! beyond the base layer's edge r = 3.44 (the branch that draws from the tail), over 2²²
//! draws. Φ(t) from Abramowitz & Stegun (1964), Table 26.1; each check allows five standard
//! errors of its estimate, so a wrong layer or tail (a few % of the mass moved) fails.

use mpolc_core::devices::sensors::Noise;
use mpolc_core::numerics::random::{SplitMix64, Ziggurat};

const DRAWS: usize = 1 << 22;

fn draws(seed: u64) -> Vec<f64> {
    let (mut rng, normal) = (SplitMix64::new(seed), Ziggurat::new());
    (0..DRAWS).map(|_| normal.sample(&mut rng)).collect()
}

#[test]
fn ziggurat_deviates_have_the_normal_moments() {
    let x = draws(1);
    let n = DRAWS as f64;
    let moment = |k: i32| x.iter().map(|v| v.powi(k)).sum::<f64>() / n;
    let (mean, second, fourth) = (moment(1), moment(2), moment(4));
    println!("mean {mean:.2e}, E[x²] {second:.5}, E[x⁴] {fourth:.4}");
    // Standard errors: 1/√n, √2/√n and √96/√n (Var x⁴ = 105 − 9).
    assert!(mean.abs() < 5.0 / n.sqrt(), "mean {mean}");
    assert!((second - 1.0).abs() < 5.0 * 2f64.sqrt() / n.sqrt(), "E[x²] {second}");
    assert!((fourth - 3.0).abs() < 5.0 * 96f64.sqrt() / n.sqrt(), "E[x⁴] {fourth}");
    assert!(x.iter().all(|v| v.is_finite()));
}

#[test]
fn ziggurat_deviates_follow_the_normal_cdf_and_tail() {
    let x = draws(2);
    let n = DRAWS as f64;
    // (t, Φ(t)), A&S Table 26.1.
    let cdf = [
        (-4.0, 3.167_124e-5),
        (-3.5, 2.326_291e-4),
        (-3.0, 1.349_898e-3),
        (-2.0, 2.275_013e-2),
        (-1.0, 0.158_655_25),
        (-0.5, 0.308_537_54),
        (0.0, 0.5),
        (0.25, 0.598_706_33),
        (1.0, 0.841_344_75),
        (2.0, 0.977_249_87),
        (3.0, 0.998_650_10),
        (3.5, 0.999_767_37),
        (4.0, 0.999_968_33),
    ];
    for (t, phi) in cdf {
        let measured = x.iter().filter(|&&v| v <= t).count() as f64 / n;
        let error = (phi * (1.0 - phi) / n).sqrt();
        println!("P(x ≤ {t}) = {measured:.6e}, Φ = {phi:.6e} ({:+.1} σ)", (measured - phi) / error);
        assert!((measured - phi).abs() < 5.0 * error, "P(x ≤ {t}) = {measured}, Φ({t}) = {phi}");
    }
}

#[test]
fn a_seed_gives_the_same_deviates() {
    assert_eq!(draws(7)[..1000], draws(7)[..1000]);
    assert_ne!(draws(7)[..1000], draws(8)[..1000]);
}

/// The stream of a seed is part of a study's result: a change of arithmetic in the sampler
/// (such as the 2⁻⁵³ folded into the layers' table) must leave every deviate as it was. The
/// FNV-1a hash of the bits of the 2²² deviates of seed 7, as the sampler of commit e29f24a
/// gave them.
#[test]
fn the_deviates_of_a_seed_are_those_of_earlier_versions() {
    let hash = draws(7).iter().fold(0xcbf2_9ce4_8422_2325u64, |h, x| (h ^ x.to_bits()).wrapping_mul(0x0100_0000_01b3));
    assert_eq!(hash, 0x9ff1_0ad5_cdd8_b771);
}

/// The sensors' noise (`Noise::sample`, which the loop as built calls a step ahead of the
/// reading it adds to) must be the sampler's own sequence, deviate after deviate, whatever the
/// number of outputs, rejected draws and draws from the tail included (unit RMS: v_i is the
/// deviate itself).
#[test]
fn the_sensors_noise_is_the_samplers_stream_for_any_number_of_outputs() {
    for outputs in [1, 3, 4, 5, 8, 9] {
        let (mut noise, mut v) = (Noise::new(&vec![1.0; outputs], 7), vec![0.0; outputs]);
        let mut noisy = Vec::with_capacity(DRAWS);
        while noisy.len() + outputs <= DRAWS {
            noise.sample(&mut v);
            noisy.extend_from_slice(&v);
        }
        let sequential = draws(7);
        let first_difference = noisy.iter().zip(&sequential).position(|(a, b)| a.to_bits() != b.to_bits());
        assert_eq!(first_difference, None, "{outputs} outputs");
        // The stream went through the rare branch: deviates beyond r come only from its tail.
        assert!(noisy.iter().any(|v| v.abs() > 3.5), "{outputs} outputs: no tail draw");
    }
}
