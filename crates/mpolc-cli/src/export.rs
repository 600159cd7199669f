//! `mpolc export CONFIG --algorithm … --delay … [--precision …] --out DIR`: one law of a
//! study as a C99 controller with the engine's run over the study's first record as test
//! vectors, a replay program and a README ([`mpolc_core::study::export`] makes the files;
//! this parses the flags and writes them through `--out`'s temporary directory).

use anyhow::{Context, Result, bail};
use mpolc_core::control::compensators::CompensatorError;
use mpolc_core::control::controller::{Algorithm, Compensation, ControllerError, Delay, Law, Precision};
use mpolc_core::control::law::by_name;
use mpolc_core::control::predictor::Predictor;
use mpolc_core::ground::record::resample;
use mpolc_core::structure::delay::DelaySpec;
use mpolc_core::study::export::{Replay, Request, export_c};
use mpolc_core::study::suite::{Design, SuiteError};
use serde::Deserialize;

use crate::UsageError;
use crate::frequency::label;

/// What `export` was asked for, as given on the command line.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Study file (TOML): the model, dt, weights and force limits of the law.
    pub config: std::path::PathBuf,
    /// `olc` or `molc`.
    #[arg(long)]
    pub algorithm: String,
    /// The design delay: steps (`20`) or a time (`35ms`, `0.2 s`).
    #[arg(long, default_value = "0", allow_hyphen_values = true)]
    pub delay: String,
    /// `none`, `predictive`, `smith`, `latency-gain`, `augmented`, `pade` or `thiran` (the
    /// last four for OLC; as the study file names them).
    #[arg(long, default_value = "none")]
    pub compensation: String,
    /// `trapezoid` or `zoh`, for `predictive`.
    #[arg(long, default_value = "trapezoid")]
    pub predictor: String,
    /// `double` (the engine's forces to the bit) or `single` (`float`, within the bound
    /// its README states).
    #[arg(long, default_value = "double")]
    pub precision: String,
    /// The new directory to write.
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Replace --out DIR if it exists.
    #[arg(long)]
    pub force: bool,
}

/// A name as the study file spells it, parsed by the core's serde names.
fn name<'de, T: Deserialize<'de>>(flag: &str, text: &'de str) -> Result<T, UsageError> {
    by_name(text).map_err(|e| UsageError(format!("{flag}: {e}")))
}

/// The law of `args` in a study of step `dt` (s).
fn law(args: &ExportArgs, dt: f64) -> Result<Law, UsageError> {
    let bad = |e: &dyn std::fmt::Display| UsageError(format!("--delay: {e}"));
    // A bare number is steps, as in `--true-delay`.
    let seconds = DelaySpec::read(&args.delay, dt).map_err(|e| bad(&e))?;
    let delay = Delay::from_seconds(seconds, dt).map_err(|e| bad(&e))?;
    Ok(Law {
        algorithm: name::<Algorithm>("--algorithm", &args.algorithm)?,
        delay,
        compensation: name::<Compensation>("--compensation", &args.compensation)?,
        predictor: name::<Predictor>("--predictor", &args.predictor)?,
    })
}

/// Writes the export of `args` (see the module doc).
pub fn export(args: &ExportArgs) -> Result<()> {
    let study = crate::load(&args.config, false)?;
    let law = law(args, study.dt)?;
    let precision = name::<Precision>("--precision", &args.precision)?;
    if !study.algorithms.iter().any(|(a, _)| *a == law.algorithm) {
        bail!(UsageError(format!("--algorithm: the study does not run {}", law.algorithm.as_str())));
    }
    let target = crate::out_target(Some(&args.out), crate::out::Kind::Dir, args.force, &study)?;
    let target = target.expect("--out is given");
    let origin = args.config.display().to_string();
    let design = Design::new(&study).with_context(|| origin.clone())?;
    // A compensation asked of an algorithm it is not defined for is the flags' fault.
    let controller = design.loop_controller(law).map_err(|e| match e {
        SuiteError::Controller(ControllerError::Compensator(e @ CompensatorError::OlcOnly { .. })) => {
            UsageError(format!("--compensation: {e}")).into()
        }
        other => anyhow::Error::from(other).context(origin.clone()),
    })?;
    let name = label(
        law.algorithm.as_str(),
        law.delay,
        law.compensation.as_str(),
        law.effective_predictor().map(|p| p.as_str()),
    );
    let r = &study.records[0];
    let ground = resample(&r.record.acceleration, r.record.dt, study.dt, r.scale)?;
    let records = [Replay { name: &r.name, ground: &ground }];
    let request = Request { name: &name, origin: &origin, records: &records, precision };
    let export = export_c(&design, &study.model, &controller, &request).with_context(|| origin.clone())?;
    target.write_dir("export", |dir| Ok(export.write_into(dir)?))
}
