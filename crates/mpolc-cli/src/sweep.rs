//! `mpolc sweep`: the [sweep] grid in parallel, with a progress bar on a terminal.

use std::io::{IsTerminal, Write};
use std::path::Path;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use mpolc_core::config::Study;
use mpolc_core::sweep::{SweepError, SweepReport, planned_runs, run_sweep};

use crate::{INTERRUPTED, Interrupted, SweepFormat, UsageError};

/// A progress bar of `len` units drawn on stderr with `template`, only when stderr is a
/// terminal and not in CI (a log or a pipe gets no bar).
pub(crate) fn progress_bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let visible = std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
    bar.set_draw_target(if visible { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() });
    bar.set_style(ProgressStyle::with_template(template).expect("valid template"));
    bar
}

fn csv(report: &SweepReport) -> String {
    let mut s = String::from(
        "record,algorithm,delay_steps,compensation,predictor,control_weight_factor,spectral_radius,stable,kd_percent,\
         ku_percent,peak_top_displacement_m\n",
    );
    let opt = |x: Option<f64>| x.map_or_else(String::new, |v| v.to_string());
    for r in &report.rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            r.record,
            r.algorithm,
            r.delay_steps,
            r.compensation,
            r.predictor.unwrap_or(""),
            r.control_weight_factor,
            r.spectral_radius,
            r.stable,
            opt(r.kd_percent),
            r.ku_percent.as_ref().map_or_else(String::new, |k| k
                .iter()
                .map(f64::to_string)
                .collect::<Vec<_>>()
                .join(";")),
            opt(r.peak_top_displacement_m),
        ));
    }
    s
}

/// Runs the sweep if it has at most `max_runs` runs (else refuses before any work, exit 2),
/// prints it in `format`, and with `out` also writes it to a new file (through a temporary
/// file renamed into place).
pub fn sweep(
    study: &Study,
    format: SweepFormat,
    max_runs: u64,
    out: Option<(&Path, bool)>,
    stdout: &mut impl Write,
) -> Result<()> {
    study.require_paper_loop("mpolc sweep")?;
    let sweep = study.sweep.as_ref().ok_or(SweepError::NoSweep)?;
    let total = planned_runs(study, sweep);
    let bar = progress_bar(total, "{bar:40} {pos}/{len} runs, {eta} left");
    let progress = |done: u64| bar.set_position(done);
    let report = run_sweep(study, max_runs, &progress, &INTERRUPTED);
    bar.finish_and_clear();
    let report = match report {
        Err(SweepError::Interrupted { .. }) => return Err(Interrupted.into()),
        Err(SweepError::TooManyRuns(e)) => return Err(UsageError(e.at("--max-runs").to_string()).into()),
        r => r?,
    };
    let text = match format {
        SweepFormat::Csv => csv(&report),
        SweepFormat::Json => serde_json::to_string_pretty(&report)? + "\n",
    };
    if let Some((path, force)) = out {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let mut tmp = tempfile::Builder::new()
            .prefix(".mpolc-sweep-")
            .tempfile_in(dir)
            .with_context(|| format!("--out {}: cannot create a temporary file beside it", path.display()))?;
        tmp.write_all(text.as_bytes())?;
        if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
            return Err(Interrupted.into());
        }
        let placed = if force { tmp.persist(path).map(drop) } else { tmp.persist_noclobber(path).map(drop) };
        placed
            .map_err(|e| e.error)
            .with_context(|| format!("--out {}: cannot move the summary into place", path.display()))?;
    }
    stdout.write_all(text.as_bytes())?;
    eprintln!(
        "{} runs, {} plant steps in {:.3} s on {} threads: {:.3e} steps/s",
        report.rows.len(),
        report.simulated_steps,
        report.seconds,
        report.threads,
        report.simulated_steps as f64 / report.seconds
    );
    Ok(())
}
