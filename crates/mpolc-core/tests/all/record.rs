//! Record readers: the bundled PEER AT2 originals against their plain-format conversions,
//! resampling, and every malformed input refused with the file and line.

use std::path::{Path, PathBuf};

use mpolc_core::ground::record::{RecordError, read_record, resample};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/earthquakes").join(name)
}

#[test]
fn at2_originals_match_their_plain_conversions() {
    // scripts/bundle_records.py converts each AT2 file (units of g) with g = 9.80665 and
    // writes 10 significant digits; the two readers must agree to that precision.
    let pairs = [
        ("at2/RSN6_IMPVALL.I_I-ELC180-hor1.AT2", "elcentro_1940_rsn6_180.txt", 5372, 0.01),
        ("at2/RSN753_LOMAP_CLS000-hor1.AT2", "lomaprieta_1989_corralitos_000.txt", 7997, 0.005),
        ("at2/RSN77_SFERN_PUL164-hor1.AT2", "sanfernando_1971_pacoima_dam_164.txt", 4172, 0.01),
    ];
    for (at2, plain, npts, dt) in pairs {
        let a = read_record(&data(at2)).unwrap();
        let p = read_record(&data(plain)).unwrap();
        assert_eq!(a.acceleration.len(), npts, "{at2}");
        assert_eq!(p.acceleration.len(), npts, "{plain}");
        assert_eq!(a.dt, dt);
        assert_eq!(p.dt, dt);
        for (x, y) in a.acceleration.iter().zip(&p.acceleration) {
            assert!((x - y).abs() <= 1e-9 * x.abs().max(1e-3), "{at2}: {x} vs {y}");
        }
    }
    // PEER's published PGA of RSN6 180 is 0.281 g.
    let elcentro = read_record(&data("at2/RSN6_IMPVALL.I_I-ELC180-hor1.AT2")).unwrap();
    let pga = elcentro.acceleration.iter().fold(0.0f64, |m, x| m.max(x.abs())) / 9.80665;
    assert!((pga - 0.281).abs() < 0.001, "PGA {pga} g");
    assert_eq!(elcentro.name, "RSN6_IMPVALL.I_I-ELC180-hor1");
}

fn write(dir: &tempfile::TempDir, name: &str, text: &[u8]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn plain_format_accepts_crlf_bom_and_checks_npts() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(&dir, "r.txt", b"\xef\xbb\xbf# dt_s: 0.02\r\n# npts: 3\r\n1.0\r\n-2.5e-1\r\n3\r\n");
    let r = read_record(&path).unwrap();
    assert_eq!(r.dt, 0.02);
    assert_eq!(r.acceleration, vec![1.0, -0.25, 3.0]);
    let path = write(&dir, "short.txt", b"# dt_s: 0.02\n# npts: 4\n1.0\n2.0\n");
    match read_record(&path) {
        Err(RecordError::CountMismatch { declared: 4, found: 2, .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_records_are_refused_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[u8], &str); 10] = [
        ("empty.txt", b"", "no `# dt_s: <seconds>` header line"),
        ("nodt.txt", b"# npts: 1\n1.0\n", "no `# dt_s: <seconds>` header line"),
        ("nodata.txt", b"# dt_s: 0.01\n", "no acceleration samples"),
        ("text.txt", b"# dt_s: 0.01\n1.0\nabc\n", "line 3: expected one acceleration value (a decimal number)"),
        ("nan.txt", b"# dt_s: 0.01\nNaN\n", "line 2: acceleration is not finite"),
        ("inf.txt", b"# dt_s: 0.01\n1\ninf\n", "line 3: acceleration is not finite"),
        ("baddt.txt", b"# dt_s: -0.01\n1\n", "line 1: time step must be a positive finite number of seconds"),
        ("head.AT2", b"a\nb\nc\nNPTS= 2\n1 2\n", "line 4: expected `NPTS= <count>, DT= <seconds>`"),
        ("count.AT2", b"a\nb\nc\nNPTS= 3, DT= .01 SEC\n1 2\n", "header declares 3 samples, found 2"),
        ("more.AT2", b"a\nb\nc\nNPTS= 1, DT= .01 SEC\n1 2\n", "header declares 1 samples, found 2"),
    ];
    for (name, text, expected) in cases {
        let path = write(&dir, name, text);
        let message = read_record(&path).expect_err(name).to_string();
        assert!(message.starts_with(&path.display().to_string()), "{message}");
        assert!(message.contains(expected), "{name}: {message}");
    }
    let missing = read_record(&dir.path().join("absent.txt")).unwrap_err().to_string();
    assert!(missing.contains("absent.txt"), "{missing}");
    let directory = read_record(dir.path()).unwrap_err().to_string();
    assert!(directory.contains("directory"), "{directory}");
}

#[test]
fn resampling_interpolates_linearly_up_to_the_last_sample() {
    // 0.02 s record onto a 0.01 s grid: midpoints are averages; t runs to 0.06 s inclusive.
    let acc = [0.0, 1.0, -1.0, 2.0];
    let r = resample(&acc, 0.02, 0.01, 2.0).unwrap();
    let expected = [0.0, 1.0, 2.0, 0.0, -2.0, 1.0, 4.0];
    assert_eq!(r.len(), expected.len());
    for (x, y) in r.iter().zip(expected) {
        assert!((x - y).abs() < 1e-12, "{r:?}");
    }
    // Same grid: identity. Coarser grid: every other sample.
    assert_eq!(resample(&acc, 0.01, 0.01, 1.0).unwrap(), acc.to_vec());
    assert_eq!(resample(&acc, 0.01, 0.02, 1.0).unwrap(), vec![0.0, -1.0]);
    // A step absurdly short for the record is refused, not allocated.
    assert!(resample(&acc, 0.01, 1e-300, 1.0).is_err());
    // A whole-number ratio takes samples (fast path); a ratio a rounding away from one
    // interpolates onto the same samples.
    let long: Vec<f64> = (0..1001).map(|k| (k as f64 * 0.37).sin()).collect();
    for (dt, stride) in [(0.01, 1), (0.02, 2), (0.05, 5)] {
        let r = resample(&long, 0.01, dt, -1.5).unwrap();
        let expected: Vec<f64> = long.iter().step_by(stride).map(|a| -1.5 * a).collect();
        assert_eq!(r, expected, "dt = {dt}");
    }
    let near = resample(&long, 0.01, 0.03, 1.0).unwrap(); // 0.03 / 0.01 = 2.9999999999999996
    let taken: Vec<f64> = long.iter().step_by(3).copied().collect();
    assert_eq!(near.len(), taken.len());
    assert!(near.iter().zip(&taken).all(|(x, y)| (x - y).abs() < 1e-12));
}

#[test]
fn wildcards_and_globs() {
    use mpolc_core::ground::record::{glob, wildcard_match};
    for (pattern, name, want) in [
        ("*.AT2", "a.AT2", true),
        ("*.AT2", "a.at2", false),
        ("*.AT2", ".AT2", true),
        ("RSN?_*", "RSN6_x.AT2", true),
        ("RSN?_*", "RSN66_x.AT2", false),
        ("*a*b*c", "xxaybbzc", true),
        ("*a*b*c", "xxaybbzcd", false),
        ("abc", "abc", true),
        ("abc", "abcd", false),
        ("", "", true),
        ("**", "anything", true),
    ] {
        assert_eq!(wildcard_match(pattern, name), want, "{pattern} vs {name}");
    }
    let dir = tempfile::tempdir().unwrap();
    for name in ["b.AT2", "a.AT2", "c.txt"] {
        write(&dir, name, b"x");
    }
    std::fs::create_dir(dir.path().join("d.AT2")).unwrap();
    let found = glob(dir.path(), "*.AT2").unwrap();
    let names: Vec<_> = found.iter().map(|p| p.file_name().unwrap().to_str().unwrap()).collect();
    assert_eq!(names, ["a.AT2", "b.AT2"], "sorted, files only");
    assert!(glob(dir.path(), "absent/*.AT2").is_err());
}
