//! Matrix files (issue 27 §2, §4): each format read back, and each bad file refused with one
//! message naming the file and what was wrong. The `.npy` files are written here byte by
//! byte as NEP 1 describes them; `tests/python/test_reduce.py` reads files numpy and SciPy
//! wrote.

use std::path::{Path, PathBuf};

use mpolc_core::structure::matrix_file::{MatrixFileError, read_matrix};
use mpolc_core::study::config::Study;
use nalgebra::DMatrix;

/// A `.npy` file of version 1.0: magic, header dict padded with spaces to a multiple of 64
/// bytes and ended by a newline, then the data.
pub(crate) fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(data);
    bytes
}

pub(crate) fn f8(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn expected() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
}

#[test]
fn npy_in_every_supported_dtype_and_order() {
    let dir = tempfile::tempdir().unwrap();
    let c_order = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let f_order = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
    let cases: [(&str, bool, Vec<u8>); 5] = [
        ("<f8", false, f8(&c_order)),
        ("<f8", true, f8(&f_order)),
        ("<f4", false, c_order.iter().flat_map(|&v| (v as f32).to_le_bytes()).collect()),
        ("<i4", false, c_order.iter().flat_map(|&v| (v as i32).to_le_bytes()).collect()),
        ("<i8", true, f_order.iter().flat_map(|&v| (v as i64).to_le_bytes()).collect()),
    ];
    for (i, (descr, fortran, data)) in cases.into_iter().enumerate() {
        let path = write(dir.path(), &format!("m{i}.npy"), &npy(descr, fortran, "(2, 3)", &data));
        assert_eq!(read_matrix(&path).unwrap(), expected(), "{descr} fortran={fortran}");
    }
    let path = write(dir.path(), "v.npy", &npy("<f8", false, "(3,)", &f8(&[1.0, 2.0, 3.0])));
    assert_eq!(read_matrix(&path).unwrap(), DMatrix::from_column_slice(3, 1, &[1.0, 2.0, 3.0]));
}

#[test]
fn matrix_market_array_and_coordinate() {
    let dir = tempfile::tempdir().unwrap();
    let array = "%%MatrixMarket matrix array real general\n% a comment\n2 3\n1\n4\n2\n5\n3\n6\n";
    assert_eq!(read_matrix(&write(dir.path(), "a.mtx", array.as_bytes())).unwrap(), expected());
    let coo = "%%MatrixMarket matrix coordinate real general\n2 3 7\n1 1 1\n1 2 2\n1 3 3\n2 1 4\n2 2 5\n2 3 3\n2 3 3\n";
    assert_eq!(read_matrix(&write(dir.path(), "c.mtx", coo.as_bytes())).unwrap(), expected(), "repeats summed");
    let sym = "%%MatrixMarket matrix coordinate integer symmetric\n3 3 4\n1 1 2\n2 1 -1\n2 2 2\n3 3 1\n";
    let k = DMatrix::from_row_slice(3, 3, &[2.0, -1.0, 0.0, -1.0, 2.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(read_matrix(&write(dir.path(), "s.mtx", sym.as_bytes())).unwrap(), k);
    let sym_array = "%%MatrixMarket matrix array real symmetric\n3 3\n2\n-1\n0\n2\n0\n1\n";
    assert_eq!(read_matrix(&write(dir.path(), "sa.mtx", sym_array.as_bytes())).unwrap(), k);
}

#[test]
fn text_with_comments_commas_and_blank_lines() {
    let dir = tempfile::tempdir().unwrap();
    let text = "# M (kg)\n1 2 3\n\n4, 5, 6  # second row\n";
    for ext in ["txt", "csv", "dat"] {
        assert_eq!(read_matrix(&write(dir.path(), &format!("m.{ext}"), text.as_bytes())).unwrap(), expected());
    }
}

/// `read_matrix`'s error on `bytes` written as `name`, with the checks every message passes.
fn refused(name: &str, bytes: &[u8]) -> (MatrixFileError, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), name, bytes);
    let err = read_matrix(&path).unwrap_err();
    let text = err.to_string();
    assert!(text.starts_with(&path.display().to_string()), "names the file: {text}");
    assert!(!text.contains('\n'), "one line: {text}");
    (err, text)
}

#[test]
fn bad_files_name_the_file_and_what_was_wrong() {
    let nan = npy("<f8", false, "(2, 2)", &f8(&[1.0, 2.0, f64::NAN, 4.0]));
    let (err, _) = refused("nan.npy", &nan);
    assert!(matches!(err, MatrixFileError::NonFinite { row: 1, col: 0, .. }), "{err}");
    let (_, text) = refused("short.npy", &npy("<f8", false, "(2, 2)", &f8(&[1.0, 2.0, 3.0])));
    assert!(text.contains("24 bytes of data, the 2×2 <f8 array needs 32"), "{text}");
    let (_, text) = refused("big.npy", &npy(">f8", false, "(1, 1)", &f8(&[1.0])));
    assert!(text.contains("dtype \">f8\" is not supported"), "{text}");
    let (_, text) = refused("cube.npy", &npy("<f8", false, "(1, 1, 1)", &f8(&[1.0])));
    assert!(text.contains("3-D array"), "{text}");
    let (_, text) = refused("huge.npy", &npy("<f8", false, "(100000, 100000)", &[]));
    assert!(text.contains("larger than the 4000×4000"), "{text}");
    let (_, text) = refused("x.npy", b"not numpy");
    assert!(text.contains("bad header: not a .npy file"), "{text}");
    let (_, text) = refused("ragged.txt", b"1 2 3\n4 5\n");
    assert!(text.contains(":2: 2 numbers, but line 1 has 3"), "{text}");
    let (_, text) = refused("word.csv", b"1, x\n");
    assert!(text.contains(":1: \"x\" is not a number"), "{text}");
    let (err, _) = refused("nan.txt", b"1 nan\n");
    assert!(matches!(err, MatrixFileError::NonFinite { row: 0, col: 1, .. }), "{err}");
    let (_, text) = refused("out.mtx", b"%%MatrixMarket matrix coordinate real general\n2 2 1\n3 1 1.0\n");
    assert!(text.contains(":3: entry (3, 1) is outside the 1-based 2×2 matrix"), "{text}");
    let (_, text) = refused("few.mtx", b"%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1.0\n");
    assert!(text.contains("1 entries, the size line says 2"), "{text}");
    let (_, text) = refused("cplx.mtx", b"%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 1 0\n");
    assert!(text.contains("field \"complex\" is not supported"), "{text}");
    let (_, text) = refused("upper.mtx", b"%%MatrixMarket matrix coordinate real symmetric\n2 2 1\n1 2 1.0\n");
    assert!(text.contains("above the diagonal"), "{text}");
    let (_, text) = refused("m.xlsx", b"");
    assert!(text.contains("unknown matrix format \"xlsx\""), "{text}");
    let err = read_matrix(Path::new("/nonexistent/M.npy")).unwrap_err().to_string();
    assert!(err.starts_with("/nonexistent/M.npy: ") && err.contains("No such file"), "{err}");
}

/// A study of the shipped frame (configs/frame.toml) with `[model]` replaced by `model`, its
/// matrix files copied beside it into a temporary folder, loaded; the error message.
fn frame_study_error(model: &str, files: &[(&str, Vec<u8>)]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/models");
    for name in ["frame5x3_mass.npy", "frame5x3_stiffness.mtx", "frame5x3_damping.txt", "frame5x3_ground.txt"] {
        std::fs::copy(data.join(name), dir.path().join(name)).unwrap();
    }
    for (name, bytes) in files {
        write(dir.path(), name, bytes);
    }
    let text = format!(
        "{model}\n[control]\ndt = 0.01\ncontrol-weight = [[4.0e7]]\nalgorithms = [\"olc\"]\ndelays = [0]\n\
         compensation = [\"none\"]\n"
    );
    let path = dir.path().join("study.toml");
    let err = Study::from_toml(&text, &path).expect_err("refused").to_string();
    assert!(err.starts_with(&path.display().to_string()), "names the study: {err}");
    assert!(!err.contains('\n'), "one line: {err}");
    err
}

const FRAME: &str = "[model]\nmass = { file = \"frame5x3_mass.npy\" }\nstiffness = { file = \"frame5x3_stiffness.mtx\" }\n\
    damping = { file = \"frame5x3_damping.txt\" }\nground-influence = { file = \"frame5x3_ground.txt\" }\n\
    control-location = [[1.0], [0.0], [0.0], [0.0], [0.0]]\n[model.reduce]\nkeep = [0, 12, 24, 36, 48]\n";

#[test]
fn the_frame_study_loads_and_its_bad_inputs_name_the_file_or_key() {
    let study_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let study = Study::load(&study_dir.join("frame.toml")).unwrap();
    assert_eq!(study.model.dofs(), 5);
    // A non-symmetric K from a file.
    let asym = "%%MatrixMarket matrix coordinate real general\n60 60 61\n".to_owned()
        + &(1..=60).map(|i| format!("{i} {i} 1e8\n")).collect::<String>()
        + "1 2 1e7\n";
    let err =
        frame_study_error(&FRAME.replace("frame5x3_stiffness.mtx", "asym.mtx"), &[("asym.mtx", asym.into_bytes())]);
    assert!(err.contains("model.stiffness: not symmetric") && err.contains("asym.mtx"), "{err}");
    // A file of the wrong shape.
    let err = frame_study_error(&FRAME.replace("frame5x3_damping.txt", "c.txt"), &[("c.txt", b"1 2\n3 4\n".to_vec())]);
    assert!(err.contains("model.damping: expected a 60×60 matrix, found 2×2") && err.contains("c.txt"), "{err}");
    // NaN in a .npy.
    let nan = npy("<f8", false, "(2, 2)", &f8(&[1.0, f64::NAN, 0.0, 1.0]));
    let err = frame_study_error(&FRAME.replace("frame5x3_mass.npy", "nan.npy"), &[("nan.npy", nan)]);
    assert!(err.contains("model.mass.file: ") && err.contains("nan.npy: entry (0, 1) is NaN"), "{err}");
    // A kept DOF out of range.
    let err = frame_study_error(&FRAME.replace("keep = [0, 12, 24, 36, 48]", "keep = [0, 12, 24, 36, 60]"), &[]);
    assert!(err.contains("model.reduce.keep[4]: DOF 60 is out of range: the model has DOFs 0…59"), "{err}");
    // A singular K_ss: floor 5's beam-column rotations free (a mechanism), by zeroing one
    // rotational DOF's stiffness in a copy of K.
    let mut k =
        read_matrix(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/models/frame5x3_stiffness.mtx")).unwrap();
    for j in 0..60 {
        k[(50, j)] = 0.0;
        k[(j, 50)] = 0.0;
    }
    let mtx = "%%MatrixMarket matrix array real general\n60 60\n".to_owned()
        + &k.iter().map(|x| format!("{x:e}\n")).collect::<String>();
    let err =
        frame_study_error(&FRAME.replace("frame5x3_stiffness.mtx", "mech.mtx"), &[("mech.mtx", mtx.into_bytes())]);
    assert!(err.contains("model.reduce.keep: the condensed DOFs are a mechanism") && err.contains("DOFs 50"), "{err}");
    // Both and neither of load-location and ground-influence.
    let err = frame_study_error(&FRAME.replace("[model.reduce]", "load-location = [[1.0]]\n[model.reduce]"), &[]);
    assert!(err.contains("model.ground-influence: given together with load-location"), "{err}");
    let err = frame_study_error(
        &FRAME.replace("[model.reduce]\nkeep = [0, 12, 24, 36, 48]", "[model.reduce]\nkeep = [0]\nmodes = 3"),
        &[],
    );
    assert!(err.contains("model.reduce: give exactly one of keep"), "{err}");
    let err = frame_study_error(&FRAME.replace("keep = [0, 12, 24, 36, 48]", "kept = [0]"), &[]);
    assert!(err.contains("model.reduce") && err.contains("unknown field `kept`"), "{err}");
}
