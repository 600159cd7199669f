//! `mpolc sweep`: the [sweep] grid in parallel, with a progress bar on a terminal.

use std::io::{IsTerminal, Write};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use mpolc_core::study::config::Study;
use mpolc_core::study::sweep::{SweepError, SweepReport, planned_runs, run_sweep};

use crate::out::Target;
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
    let mut s = format!(
        "record,algorithm,delay_steps,delay_s,actual_delay_steps,actual_delay_s,stiffness_scale,damping_scale,\
         compensation,predictor,control_weight_factor,noise_rms_factor,force_limit_n,\
         time_constant_s,spectral_radius,stable,kd_percent,\
         ku_percent,{},peak_top_displacement_m\n",
        mpolc_core::analysis::criteria::RunCriteria::COLUMNS.join(",")
    );
    let opt = |x: Option<f64>| x.map_or_else(String::new, |v| v.to_string());
    for r in &report.rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            crate::output::csv_field(&r.record),
            r.algorithm,
            crate::output::whole_steps(r.delay),
            r.delay_s,
            crate::output::whole_steps(r.actual_delay),
            r.actual_delay_s,
            r.stiffness_scale,
            r.damping_scale,
            r.compensation,
            r.predictor.unwrap_or(""),
            r.control_weight_factor,
            opt(r.devices.noise_rms_factor),
            opt(r.devices.force_limit_n),
            opt(r.devices.time_constant_s),
            r.spectral_radius,
            r.stable,
            opt(r.kd_percent),
            r.ku_percent.as_ref().map_or_else(String::new, |k| k
                .iter()
                .map(f64::to_string)
                .collect::<Vec<_>>()
                .join(";")),
            crate::criteria::csv_fields(r.criteria.as_ref()),
            opt(r.peak_top_displacement_m),
        ));
    }
    s
}

/// Runs the sweep if it has at most `max_runs` runs (else refuses before any work, exit 2),
/// prints it in `format`, and with `out` also writes it there (through a temporary file
/// renamed into place).
pub fn sweep(
    study: &Study,
    format: SweepFormat,
    max_runs: u64,
    out: Option<&Target>,
    stdout: &mut impl Write,
) -> Result<()> {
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
    if let Some(target) = out {
        target.write_file(text.as_bytes())?;
    }
    stdout.write_all(text.as_bytes())?;
    crate::say(format_args!(
        "{} runs, {} plant steps in {:.3} s on {} threads: {:.3e} steps/s",
        report.rows.len(),
        report.simulated_steps,
        report.seconds,
        report.threads,
        report.simulated_steps as f64 / report.seconds
    ));
    Ok(())
}
