//! File names made from names the user gives (a record's `name`): what `mpolc run --out`
//! and the figures write per record, kept inside the output directory whatever the name.

use std::fmt::Write as _;

/// Longest file-name stem made from a record name, in bytes: with the longest suffix of a
/// run's files (`__molc_L1000_predictive_trapezoid.csv`) it stays under the 255 bytes that
/// file systems allow.
pub const STEM_MAX_BYTES: usize = 120;

/// The stem of the files of record `name` in an `--out` directory. Letters, digits, `-`,
/// `_` and `.` are kept and every other character (`/`, `\`, spaces, controls) becomes `_`,
/// as do leading dots (no hidden files, no `..`), so the files stay inside the directory. A
/// stem longer than [`STEM_MAX_BYTES`] is cut and ends in `-` and the 32-bit FNV-1a hash of
/// the whole name, so that long names which differ only at the end stay apart.
pub fn file_stem(name: &str) -> String {
    let mut stem: String =
        name.chars().map(|c| if c.is_alphanumeric() || matches!(c, '-' | '_' | '.') { c } else { '_' }).collect();
    let dots = stem.len() - stem.trim_start_matches('.').len();
    stem.replace_range(..dots, &"_".repeat(dots));
    if stem.is_empty() {
        stem.push('_');
    }
    if stem.len() > STEM_MAX_BYTES {
        let hash = name.bytes().fold(0x811c_9dc5_u32, |h, b| (h ^ u32::from(b)).wrapping_mul(0x0100_0193));
        // Nine bytes for the hash; back to a character boundary (at most three steps).
        let mut cut = STEM_MAX_BYTES - 9;
        while !stem.is_char_boundary(cut) {
            cut -= 1;
        }
        stem.truncate(cut);
        write!(stem, "-{hash:08x}").expect("writing to a String");
    }
    stem
}
