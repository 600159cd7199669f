//! Ground-motion models and synthetic records: the Kanai–Tajimi variance against its closed
//! form, validation, the generator's published stream, the statistics of long records
//! against the filter's exact covariance, envelopes, scaling, and the record file format.

use mpolc_core::ground::excitation::{
    Amplitude, CloughPenzien, Envelope, ExcitationError, KanaiTajimi, SplitMix64, SynthSpec, synthesize, write_record,
};
use mpolc_core::ground::record::read_record;
use mpolc_core::numerics::lyapunov::sampled_noise;

fn kt(rms: f64) -> KanaiTajimi {
    KanaiTajimi::new(15.6, 0.6, Some(rms), None, None).unwrap()
}

fn spec(duration: f64, seed: u64, envelope: Option<Envelope>, amplitude: Amplitude) -> SynthSpec {
    SynthSpec { duration, dt: 0.01, seed, envelope, amplitude }
}

#[test]
fn kanai_tajimi_variance_has_its_closed_form() {
    // σ² = π s₀ ω_g (1 + 4ζ_g²) / (2ζ_g) (e.g. Lutes & Sarkani, Random Vibrations, 2004, §5).
    for (w, z) in [(15.6, 0.6), (5.0, 0.1), (30.0, 1.0)] {
        let m = KanaiTajimi::new(w, z, None, Some(0.02), None).unwrap();
        let exact = (std::f64::consts::PI * 0.02 * w * (1.0 + 4.0 * z * z) / (2.0 * z)).sqrt();
        let got = m.stationary_rms().unwrap();
        assert!((got - exact).abs() <= 1e-12 * exact, "ω {w} ζ {z}: {got} vs {exact}");
        let from_rms = KanaiTajimi::new(w, z, Some(exact), None, None).unwrap();
        assert!((from_rms.s0 - 0.02).abs() <= 1e-12 * 0.02, "rms → s0: {}", from_rms.s0);
    }
}

#[test]
fn clough_penzien_lowers_the_variance() {
    // The high-pass filter removes power below ω_f, so the RMS drops, and more for larger ω_f.
    let base = kt(1.0);
    let rms = |wf: f64| {
        KanaiTajimi { clough_penzien: Some(CloughPenzien { omega_f: wf, zeta_f: 0.6 }), ..base }
            .stationary_rms()
            .unwrap()
    };
    assert!(rms(0.5) < 1.0 && rms(0.5) > 0.99, "{}", rms(0.5));
    assert!(rms(5.0) < rms(1.5) && rms(1.5) < rms(0.5));
    let cp = KanaiTajimi::new(15.6, 0.6, Some(1.0), None, Some(CloughPenzien { omega_f: 1.5, zeta_f: 0.6 })).unwrap();
    assert!((cp.stationary_rms().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn bad_parameters_are_refused_with_their_key() {
    let err = |r: Result<KanaiTajimi, ExcitationError>| r.unwrap_err().to_string();
    assert!(err(KanaiTajimi::new(0.0, 0.6, Some(1.0), None, None)).starts_with("omega-g:"));
    assert!(err(KanaiTajimi::new(-3.0, 0.6, Some(1.0), None, None)).starts_with("omega-g:"));
    assert!(err(KanaiTajimi::new(15.6, 0.0, Some(1.0), None, None)).starts_with("zeta-g:"));
    assert!(err(KanaiTajimi::new(15.6, 1.2, Some(1.0), None, None)).starts_with("zeta-g:"));
    assert!(KanaiTajimi::new(15.6, 1.0, Some(1.0), None, None).is_ok(), "ζ = 1 is allowed");
    assert_eq!(KanaiTajimi::new(15.6, 0.6, Some(1.0), Some(1.0), None).unwrap_err(), ExcitationError::BothIntensities);
    assert_eq!(KanaiTajimi::new(15.6, 0.6, None, None, None).unwrap_err(), ExcitationError::NoIntensity);
    assert!(err(KanaiTajimi::new(15.6, 0.6, Some(-1.0), None, None)).starts_with("rms:"));
    assert!(err(KanaiTajimi::new(15.6, 0.6, None, Some(f64::NAN), None)).starts_with("s0:"));
    let cp = Some(CloughPenzien { omega_f: 1.5, zeta_f: 0.0 });
    assert!(err(KanaiTajimi::new(15.6, 0.6, Some(1.0), None, cp)).starts_with("clough-penzien.zeta-f:"));

    let m = kt(1.0);
    let synth_err = |s: SynthSpec| synthesize(&m, &s).unwrap_err().to_string();
    assert!(synth_err(spec(-1.0, 1, None, Amplitude::Model)).starts_with("duration:"));
    assert!(synth_err(SynthSpec { dt: 0.0, ..spec(10.0, 1, None, Amplitude::Model) }).starts_with("dt:"));
    let long = Envelope { rise: 2.0, plateau: 6.0, decay: 4.0 };
    assert!(synth_err(spec(10.0, 1, Some(long), Amplitude::Model)).starts_with("envelope:"));
    let negative = Envelope { rise: -1.0, plateau: 1.0, decay: 1.0 };
    assert!(synth_err(spec(10.0, 1, Some(negative), Amplitude::Model)).starts_with("envelope.rise:"));
    assert!(synth_err(spec(10.0, 1, None, Amplitude::Pga(0.0))).starts_with("pga:"));
}

#[test]
fn splitmix64_is_the_published_stream() {
    // Vigna's splitmix64.c from state 1234567.
    let mut r = SplitMix64::new(1234567);
    let got: Vec<u64> = (0..5).map(|_| r.next_u64()).collect();
    assert_eq!(
        got,
        [6457827717110365317, 3203168211198807973, 9817491932198370423, 4593380528125082431, 16408922859458223821]
    );
}

#[test]
fn same_seed_same_record_other_seed_other_record() {
    let m = kt(1.0);
    let a = synthesize(&m, &spec(20.0, 7, None, Amplitude::Model)).unwrap();
    let b = synthesize(&m, &spec(20.0, 7, None, Amplitude::Model)).unwrap();
    let c = synthesize(&m, &spec(20.0, 8, None, Amplitude::Model)).unwrap();
    assert_eq!(a.len(), 2000);
    assert_eq!(a, b);
    assert!(a.iter().zip(&c).filter(|(x, y)| x != y).count() > 1990);
}

#[test]
fn long_record_has_the_filter_statistics() {
    // 2²⁰ samples: variance and lag-1 autocovariance against the exact H P Hᵀ and H Φ P Hᵀ.
    // The correlation time is ~1/(ζ_g ω_g) = 0.1 s, so ~10⁵ independent samples: a 1 %
    // band is > 5 standard errors.
    let m = kt(1.5);
    let n = 1 << 20;
    let acc = synthesize(&m, &SynthSpec { duration: n as f64 * 0.01, ..spec(1.0, 3, None, Amplitude::Model) }).unwrap();
    assert_eq!(acc.len(), n);
    let mean = acc.iter().sum::<f64>() / n as f64;
    let var = acc.iter().map(|a| a * a).sum::<f64>() / n as f64;
    let lag1 = acc.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64;
    let filter = m.filter();
    let p = m.state_covariance().unwrap();
    let (phi, _) = sampled_noise(&filter.f, &filter.state_noise(), 0.01).unwrap();
    let exact_var = (&filter.h * &p * filter.h.transpose())[(0, 0)];
    let exact_lag1 = (&filter.h * &phi * &p * filter.h.transpose())[(0, 0)];
    eprintln!("var {var:.5} (exact {exact_var:.5}), lag-1 {lag1:.5} (exact {exact_lag1:.5}), mean {mean:.2e}");
    assert!((exact_var - 2.25).abs() < 1e-12);
    assert!((var / exact_var - 1.0).abs() < 0.01, "variance {var} vs {exact_var}");
    assert!((lag1 / exact_lag1 - 1.0).abs() < 0.01, "lag-1 {lag1} vs {exact_lag1}");
    assert!(mean.abs() < 0.02, "mean {mean}");
}

#[test]
fn envelope_and_scaling() {
    let m = kt(1.0);
    let env = Envelope { rise: 2.0, plateau: 5.0, decay: 3.0 };
    assert_eq!(env.at(0.0), 0.0);
    assert_eq!(env.at(1.0), 0.25);
    assert_eq!(env.at(4.0), 1.0);
    assert!((env.at(10.0) - (-3.0f64).exp()).abs() < 1e-15);
    let pga = synthesize(&m, &spec(12.0, 11, Some(env), Amplitude::Pga(3.0))).unwrap();
    assert_eq!(pga[0], 0.0);
    let peak = pga.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!((peak - 3.0).abs() < 1e-12, "PGA {peak}");
    // The strong part is the plateau: its peak is where the record's peak is.
    let arg = pga.iter().position(|x| x.abs() == peak).unwrap() as f64 * 0.01;
    assert!(arg > 1.0 && arg < 9.0, "peak at {arg} s");
    let rms = synthesize(&m, &spec(12.0, 11, Some(env), Amplitude::Rms(0.5))).unwrap();
    let r = (rms.iter().map(|x| x * x).sum::<f64>() / rms.len() as f64).sqrt();
    assert!((r - 0.5).abs() < 1e-12, "RMS {r}");
    // Same seed: scaling changes the amplitude only.
    let ratio = rms[500] / pga[500];
    assert!(rms.iter().zip(&pga).all(|(a, b)| (a - ratio * b).abs() <= 1e-12 * a.abs().max(1e-300)));
}

#[test]
fn written_record_reads_back() {
    let m = KanaiTajimi::new(15.6, 0.6, None, Some(0.01), Some(CloughPenzien { omega_f: 1.5, zeta_f: 0.6 })).unwrap();
    let s = spec(5.0, 42, Some(Envelope { rise: 1.0, plateau: 2.0, decay: 2.0 }), Amplitude::Pga(2.0));
    let acc = synthesize(&m, &s).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("synthetic.txt");
    let mut text = Vec::new();
    write_record(&mut text, &m, &s, &acc).unwrap();
    std::fs::write(&path, &text).unwrap();
    let text = String::from_utf8(text).unwrap();
    assert!(text.contains("# seed: 42"), "{text}");
    assert!(text.contains("Kanai-Tajimi omega_g = 15.6"), "{text}");
    assert!(text.contains("Clough-Penzien omega_f = 1.5"), "{text}");
    let rec = read_record(&path).unwrap();
    assert_eq!(rec.dt, 0.01);
    assert_eq!(rec.acceleration.len(), 500);
    for (a, b) in rec.acceleration.iter().zip(&acc) {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-12), "{a} vs {b}");
    }
}
