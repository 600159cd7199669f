//! Ground-acceleration records: the plain text format and PEER NGA `.AT2` files, and
//! resampling to the control step.

use std::io::BufRead;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::STANDARD_GRAVITY;
use crate::limits::InputError;

/// Why a record could not be read.
#[derive(Debug, Error)]
pub enum RecordError {
    /// The file could not be opened or read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error (in the message, so not also a `source`).
        error: std::io::Error,
    },
    /// The plain format needs a `# dt_s: <seconds>` header line.
    #[error("{}: no `# dt_s: <seconds>` header line", path.display())]
    MissingDt {
        /// The file.
        path: PathBuf,
    },
    /// An AT2 file needs `NPTS=` and `DT=` on its fourth line.
    #[error("{}: line 4: expected `NPTS= <count>, DT= <seconds>` (PEER AT2 header)", path.display())]
    BadAt2Header {
        /// The file.
        path: PathBuf,
    },
    /// The time step is not a positive finite number. The messages of this enum name the
    /// line but never quote it: a file that is not a record at all (a study path pointing at
    /// the wrong file) must not have its content copied into logs.
    #[error("{}: line {line}: time step must be a positive finite number of seconds", path.display())]
    BadDt {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
    /// A sample is not a number.
    #[error("{}: line {line}: expected one acceleration value (a decimal number)", path.display())]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
    /// A sample is NaN or infinite.
    #[error("{}: line {line}: acceleration is not finite (NaN or infinite)", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
    /// A header (`# dt_s:` or `# npts:`) given twice: which one is meant is not clear.
    #[error("{}: line {line}: second `# {key}:` header (the first is on line {first})", path.display())]
    DuplicateHeader {
        /// The file.
        path: PathBuf,
        /// 1-based line of the second one.
        line: usize,
        /// 1-based line of the first one.
        first: usize,
        /// The header key.
        key: &'static str,
    },
    /// The file holds no samples.
    #[error("{}: no acceleration samples", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The count of samples differs from the count the header declares.
    #[error("{}: header declares {declared} samples, found {found}", path.display())]
    CountMismatch {
        /// The file.
        path: PathBuf,
        /// Declared by `npts` / `NPTS=`.
        declared: usize,
        /// Present.
        found: usize,
    },
}

/// A ground-acceleration record, uniformly sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Name (the file stem).
    pub name: String,
    /// Sample interval (s).
    pub dt: f64,
    /// Accelerations (m/s²), sample k at t = k·dt.
    pub acceleration: Vec<f64>,
}

/// Reads a record: a PEER NGA `.AT2` file (by extension, any case; values in g) or the
/// plain format (`# key: value` header lines with `dt_s`, then one value in m/s² per line;
/// an optional `npts` header is checked; each header at most once). CRLF line ends and a
/// UTF-8 BOM are accepted. Only a regular file of at most [`crate::limits::MAX_RECORD_BYTES`]
/// is read ([`crate::limits::read_regular_file`]).
///
/// # Errors
/// [`RecordError`] naming the file (and line) for every malformed input.
pub fn read_record(path: &Path) -> Result<Record, RecordError> {
    let bytes = crate::limits::read_regular_file(path, crate::limits::MAX_RECORD_BYTES)
        .map_err(|error| RecordError::Io { path: path.to_owned(), error })?;
    let reader = bytes.as_slice();
    let is_at2 = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("at2"));
    let (dt, acceleration) = if is_at2 { parse_at2(path, reader)? } else { parse_plain(path, reader)? };
    let name = path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    Ok(Record { name, dt, acceleration })
}

/// Calls `each` with the number (from 1) and text of every line, without its line ending
/// (and without a byte-order mark on line 1). One buffer serves every line: a record of 10⁶
/// samples is 10⁶ lines, and a string per line was most of the time of reading one.
fn for_each_line(
    path: &Path,
    mut reader: impl BufRead,
    mut each: impl FnMut(usize, &str) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    let mut buffer = String::new();
    for number in 1.. {
        buffer.clear();
        let read = reader.read_line(&mut buffer).map_err(|error| RecordError::Io { path: path.to_owned(), error })?;
        if read == 0 {
            break;
        }
        let mut line = buffer.strip_suffix('\n').unwrap_or(&buffer).trim_end_matches('\r');
        if number == 1 {
            line = line.strip_prefix('\u{feff}').unwrap_or(line);
        }
        each(number, line)?;
    }
    Ok(())
}

fn parse_value(path: &Path, line: usize, text: &str) -> Result<f64, RecordError> {
    let v: f64 = text.parse().map_err(|_| RecordError::BadValue { path: path.to_owned(), line })?;
    if !v.is_finite() {
        return Err(RecordError::NonFinite { path: path.to_owned(), line });
    }
    Ok(v)
}

fn parse_dt(path: &Path, line: usize, text: &str) -> Result<f64, RecordError> {
    match text.trim().parse::<f64>() {
        Ok(dt) if dt.is_finite() && dt > 0.0 => Ok(dt),
        _ => Err(RecordError::BadDt { path: path.to_owned(), line }),
    }
}

/// Sets a header seen on line `number` that must appear once (`slot` holds the line of the
/// first one and its value).
fn once<T>(
    path: &Path,
    key: &'static str,
    number: usize,
    slot: &mut Option<(usize, T)>,
    value: T,
) -> Result<(), RecordError> {
    if let Some((first, _)) = slot {
        return Err(RecordError::DuplicateHeader { path: path.to_owned(), line: number, first: *first, key });
    }
    *slot = Some((number, value));
    Ok(())
}

fn parse_plain(path: &Path, reader: impl BufRead) -> Result<(f64, Vec<f64>), RecordError> {
    let mut dt = None;
    let mut npts = None;
    let mut values = Vec::new();
    for_each_line(path, reader, |number, line| {
        let text = line.trim();
        if let Some(header) = text.strip_prefix('#') {
            if let Some((key, value)) = header.split_once(':') {
                match key.trim() {
                    "dt_s" => once(path, "dt_s", number, &mut dt, parse_dt(path, number, value)?)?,
                    "npts" => once(path, "npts", number, &mut npts, value.trim().parse::<usize>().ok())?,
                    _ => {}
                }
            }
        } else if !text.is_empty() {
            values.push(parse_value(path, number, text)?);
        }
        Ok(())
    })?;
    let (_, dt) = dt.ok_or_else(|| RecordError::MissingDt { path: path.to_owned() })?;
    finish(path, dt, npts.and_then(|(_, n)| n), values)
}

fn finish(path: &Path, dt: f64, declared: Option<usize>, values: Vec<f64>) -> Result<(f64, Vec<f64>), RecordError> {
    if values.is_empty() {
        return Err(RecordError::Empty { path: path.to_owned() });
    }
    match declared {
        Some(declared) if declared != values.len() => {
            Err(RecordError::CountMismatch { path: path.to_owned(), declared, found: values.len() })
        }
        _ => Ok((dt, values)),
    }
}

/// The number after `key=` in an AT2 header line such as `NPTS=   5372, DT=   .0100 SEC`.
fn header_field<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let upper = line.to_ascii_uppercase();
    let start = upper.find(key)? + key.len();
    let rest = line[start..].trim_start().trim_start_matches('=').trim_start();
    let end = rest.find(|c: char| c == ',' || c.is_whitespace()).unwrap_or(rest.len());
    Some(&rest[..end])
}

fn parse_at2(path: &Path, reader: impl BufRead) -> Result<(f64, Vec<f64>), RecordError> {
    let bad_header = || RecordError::BadAt2Header { path: path.to_owned() };
    let mut dt = None;
    let mut npts = None;
    let mut values = Vec::new();
    for_each_line(path, reader, |number, line| {
        match number {
            1..=3 => {}
            4 => {
                npts = Some(header_field(line, "NPTS").and_then(|s| s.parse::<usize>().ok()).ok_or_else(bad_header)?);
                dt = Some(parse_dt(path, number, header_field(line, "DT").ok_or_else(bad_header)?)?);
            }
            _ => {
                for token in line.split_whitespace() {
                    values.push(parse_value(path, number, token)? * STANDARD_GRAVITY);
                }
            }
        }
        Ok(())
    })?;
    finish(path, dt.ok_or_else(bad_header)?, npts, values)
}

/// Resamples `acc` (sample interval `dt_record`, s) to the control step `dt` (s) by linear
/// interpolation at t = k·dt for k = 0, 1, … while t ≤ the last sample time, after
/// multiplying by `scale`. A 1e-9·dt slack keeps the last sample when the two grids meet.
/// The output has [`resampled_len`](crate::limits::resampled_len) samples.
///
/// # Errors
/// [`InputError::TooManySteps`] if that is more than [`MAX_STEPS`](crate::limits::MAX_STEPS)
/// ([`crate::limits::resampled_steps`]).
pub fn resample(acc: &[f64], dt_record: f64, dt: f64, scale: f64) -> Result<Vec<f64>, InputError> {
    if acc.is_empty() {
        return Ok(Vec::new());
    }
    let steps = crate::limits::resampled_steps(acc.len(), dt_record, dt)?;
    let ratio = dt / dt_record;
    // A control step that is a whole number of sample intervals (the record's own step, as
    // usual) lands on samples: take them, as the interpolation below would, without its
    // rounding per step (a tenth of the cost of a simulated step otherwise).
    if ratio.fract() == 0.0 && ratio <= (1u64 << 52) as f64 {
        let stride = ratio as usize;
        return Ok(if stride == 1 {
            // The record's own step, as one vectorised pass (`step_by` is not).
            acc.iter().take(steps).map(|a| scale * a).collect()
        } else {
            acc.iter().step_by(stride).take(steps).map(|a| scale * a).collect()
        });
    }
    Ok((0..steps)
        .map(|k| {
            let mut x = (k as f64 * ratio).min((acc.len() - 1) as f64);
            // On a shared grid point take the sample itself, not an interpolation of rounding.
            if (x - x.round()).abs() < 1e-9 {
                x = x.round();
            }
            let i = (x.floor() as usize).min(acc.len() - 1);
            let frac = x - i as f64;
            let next = acc.get(i + 1).copied().unwrap_or(acc[i]);
            scale * (acc[i] + frac * (next - acc[i]))
        })
        .collect())
}

/// Whether `name` matches `pattern`, where `*` stands for any run of characters (also
/// none) and `?` for any one character; everything else matches itself.
pub fn wildcard_match(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    // Greedy matching with one backtrack point (the last `*`): each pass of the loop
    // advances `i` through the name or moves the backtrack point forward, so it ends after
    // at most (|name| + 1)·(|pattern| + 1) passes.
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while i < n.len() {
        if j < p.len() && (p[j] == '?' || (p[j] != '*' && p[j] == n[i])) {
            i += 1;
            j += 1;
        } else if j < p.len() && p[j] == '*' {
            star = Some((j, i));
            j += 1;
        } else if let Some((sj, si)) = star {
            star = Some((sj, si + 1));
            i = si + 1;
            j = sj + 1;
        } else {
            return false;
        }
    }
    p[j..].iter().all(|&c| c == '*')
}

/// The files matching `pattern` (a path whose last component may hold `*` and `?`, e.g.
/// `records/*.AT2`; the folders before it are literal), relative to `base`, sorted by path.
///
/// # Errors
/// The I/O error of listing the folder.
pub fn glob(base: &Path, pattern: &str) -> std::io::Result<Vec<PathBuf>> {
    let full = base.join(pattern);
    let dir = full.parent().map_or_else(|| base.to_owned(), Path::to_owned);
    let name_pattern = full.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    // A study given as `study.toml` has the empty path as its folder, which `read_dir`
    // refuses: list `.` then, and keep the matches relative (`top_1.txt`, not `./top_1.txt`)
    // as a `path` would be.
    let listed = if dir.as_os_str().is_empty() { Path::new(".") } else { dir.as_path() };
    let mut files: Vec<PathBuf> = std::fs::read_dir(listed)?
        .filter_map(Result::ok)
        .map(|e| dir.join(e.file_name()))
        .filter(|p| p.is_file())
        .filter(|p| p.file_name().is_some_and(|n| wildcard_match(&name_pattern, &n.to_string_lossy())))
        .collect();
    files.sort();
    Ok(files)
}

/// Reads every file of `paths` in parallel ([`read_record`]), results in the same order.
pub fn read_records(paths: &[PathBuf]) -> Vec<Result<Record, RecordError>> {
    use rayon::prelude::*;
    paths.par_iter().map(|p| read_record(p)).collect()
}
