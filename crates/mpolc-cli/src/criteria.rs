//! The benchmark evaluation criteria as a table, after Tables 2 and 3 of `mpolc run` and in
//! `mpolc rms`, and as CSV fields of `mpolc run` and `mpolc sweep` (the numbers come from
//! `mpolc_core::analysis::criteria` and `mpolc_core::study::criteria`).

use std::io::Write;

use anyhow::Result;
use mpolc_core::analysis::criteria::{Ratios, RunCriteria};
use mpolc_core::study::criteria::Criteria;

/// The criteria fields of a CSV row, in the order of [`RunCriteria::COLUMNS`] (the header's
/// names); empty for a run without criteria (unstable).
pub fn csv_fields(c: Option<&RunCriteria>) -> String {
    match c {
        Some(c) => c.values().iter().map(f64::to_string).collect::<Vec<_>>().join(","),
        None => vec![""; RunCriteria::COLUMNS.len()].join(","),
    }
}

/// A response ratio with three decimals, flagged `!` when above 1: the law makes that
/// response worse than the uncontrolled building's.
pub fn flagged(ratio: f64) -> String {
    if ratio > 1.0 { format!("{ratio:.3}!") } else { format!("{ratio:.3}") }
}

/// The five cells of one kind of ratios, or "unstable" across them.
fn cells(r: Option<&Ratios>) -> String {
    match r {
        Some(r) => format!(
            "{:>9} {:>9} {:>9} {:>8.3} {:>8.3}",
            flagged(r.drift),
            flagged(r.acceleration),
            flagged(r.base_shear),
            r.force_percent_weight,
            r.stroke
        ),
        None => format!("{:>47}", "unstable"),
    }
}

/// One row per law: K_d (the worst record) and the peak ratios, if the criteria have peaks,
/// then the RMS ratios when `with_rms` or when there are no peaks (a stationary analysis).
pub fn write_table(title: &str, criteria: &[Criteria], with_rms: bool, out: &mut impl Write) -> Result<()> {
    writeln!(out, "\n{title}")?;
    writeln!(
        out,
        "drift, acc., shear: controlled / uncontrolled (! above 1: worse than the uncontrolled building); \
         force: % of the weight tr(M)·g; stroke: u / uncontrolled peak (RMS) floor displacement"
    )?;
    let peaks = criteria.iter().any(|c| c.peak.is_some());
    let rms = with_rms || !peaks;
    let head = || format!("{:>9} {:>9} {:>9} {:>8} {:>8}", "drift", "acc.", "shear", "force%", "stroke");
    let mut header = format!("{:<26} {:<15}", "law", "true plant");
    if peaks {
        header += &format!(" | {:>8} | peak: {}", "K_d %", head());
    }
    if rms {
        header += &format!(" | RMS: {}", head());
    }
    writeln!(out, "{header}")?;
    for c in criteria {
        // The true delay as an offset of whole steps where it is one, else in ms (a true
        // delay of 28 ms at Δt = 10 ms is no offset: it showed as "d+2").
        let delay = if c.actual_delay.is_whole() && c.delay.is_whole() {
            format!("d{:+}", c.actual_delay.whole_steps() as i64 - c.delay.whole_steps() as i64)
        } else {
            format!("{} ms", crate::margins::ms(c.actual_delay_s))
        };
        let plant = format!("K×{} C×{} {delay}", c.stiffness_scale, c.damping_scale);
        let mut row =
            format!("{:<26} {:<15}", crate::frequency::label(c.algorithm, c.delay, c.compensation, c.predictor), plant);
        if peaks {
            let kd = c.kd_percent.map_or_else(|| "-".to_owned(), |k| format!("{k:.2}"));
            row += &format!(" | {kd:>8} |       {}", cells(c.peak.as_ref()));
        }
        if rms {
            row += &format!(" |      {}", cells(c.rms.as_ref()));
        }
        writeln!(out, "{row}")?;
    }
    Ok(())
}
