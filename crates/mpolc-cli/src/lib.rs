//! The `mpolc` command. All logic is here so it can be tested in-process; `main.rs` only
//! calls [`main_with_args`].
//!
//! Exit codes: [`EXIT_OK`] 0, [`EXIT_FAILURE`] 1 (a computation or output failed),
//! [`EXIT_USAGE`] 2 (bad arguments or a bad config/record: nothing was run or written),
//! [`EXIT_INTERRUPTED`] 130 (Ctrl-C, SIGTERM or SIGHUP: nothing was written).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, PoisonError};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use mpolc_core::numerics::linalg::to_rows;
use mpolc_core::study::config::{ConfigError, LoadOptions, Study};
use mpolc_core::study::criteria::Summary;
use mpolc_core::study::suite::{self, Design, Report};
use out::{Kind, Target};

mod compare;
mod criteria;
mod export;
mod frequency;
mod margins;
mod model;
mod out;
mod output;
mod plot;
mod stochastic;
mod sweep;

/// Success.
pub const EXIT_OK: u8 = 0;
/// A computation or an output failed.
pub const EXIT_FAILURE: u8 = 1;
/// Bad arguments, config or record: nothing was run or written.
pub const EXIT_USAGE: u8 = 2;
/// Interrupted (Ctrl-C, SIGTERM or SIGHUP): nothing was written.
pub const EXIT_INTERRUPTED: u8 = 130;

/// Set by the signal handler; long work polls it and output is not moved into place.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether the interruption was reported on stderr, by the handler or by `main_with_args`,
/// whichever comes first. A lock, not a flag: the handler must not end the process while
/// the main thread is writing the line.
static REPORTED: Mutex<bool> = Mutex::new(false);

/// The user pressed Ctrl-C, or the process got SIGTERM or SIGHUP.
#[derive(Debug, thiserror::Error)]
#[error("interrupted; nothing was written")]
pub struct Interrupted;

/// Writes one line on stderr, in one write so that lines of two threads do not mix.
/// `eprintln!` would panic if stderr were a closed pipe.
pub(crate) fn say(line: std::fmt::Arguments) {
    let _ = std::io::stderr().write_all(format!("{line}\n").as_bytes());
}

fn report_interrupted() {
    let mut reported = REPORTED.lock().unwrap_or_else(PoisonError::into_inner);
    if !*reported {
        say(format_args!("mpolc: error: {Interrupted}"));
        *reported = true;
    }
}

/// Active control of buildings under earthquakes with a delayed control loop
/// (OLC, MOLC, POLC, MPOLC).
#[derive(Debug, Parser)]
#[command(name = "mpolc", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run every record × algorithm × delay × compensation of a study (and the uncontrolled
    /// structure) and print K_d and K_u (Tables 2 and 3 of the paper).
    Run {
        /// Study file (TOML).
        config: PathBuf,
        /// Output format on stdout.
        #[arg(long, value_enum, default_value_t = RunFormat::Table)]
        format: RunFormat,
        /// Also write summary.json and per-run time histories (CSV) to this new directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace --out DIR if it exists.
        #[arg(long, requires = "out")]
        force: bool,
        /// Skip record files that cannot be read (with a warning; listed in the JSON output).
        #[arg(long)]
        keep_going: bool,
        /// Also give the RMS columns of the evaluation-criteria table. The table always gives
        /// each law's K_d and peak drift, acceleration, base shear, force and stroke against
        /// the uncontrolled building (the largest over the records); JSON (`criteria` per law
        /// and per run) and CSV (a column per criterion) always carry every criterion.
        #[arg(long)]
        criteria: bool,
    },
    /// Frequency response |H| from ground acceleration to top-floor displacement of the
    /// uncontrolled structure and of every law of a study (the paper's Fig. 9).
    Frf {
        /// Study file (TOML).
        config: PathBuf,
        /// Output format on stdout.
        #[arg(long, value_enum, default_value_t = FrfFormat::Table)]
        format: FrfFormat,
        /// Number of grid frequencies from 0 to --max-hz.
        #[arg(long, default_value_t = 2001, value_parser = clap::value_parser!(u32).range(2..=1_000_000))]
        points: u32,
        /// Highest grid frequency (Hz), at most the Nyquist frequency 1/(2·dt) [default: twice
        /// the structure's highest natural frequency, or the Nyquist frequency if lower].
        #[arg(long)]
        max_hz: Option<f64>,
        /// Also write frf.json and figures (SVG) to this new directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace --out DIR if it exists.
        #[arg(long, requires = "out")]
        force: bool,
    },
    /// Closed-loop spectral radius for L = 0…max and the critical delay of each law family.
    Stability {
        /// Study file (TOML).
        config: PathBuf,
        /// Largest delay (steps) to check, at most 300 (the scan costs about max⁴).
        #[arg(long, default_value_t = 60, allow_negative_numbers = true)]
        max_delay: i64,
        /// Output format on stdout.
        #[arg(long, value_enum, default_value_t = StabilityFormat::Table)]
        format: StabilityFormat,
        /// Also map ρ of every law over these true delays (e.g. 0ms:100ms:0.5ms; units s, ms,
        /// us, or a bare number of steps) and give the intervals of true delay over which each
        /// law is stable, located to 1 µs.
        #[arg(long, value_name = "FROM:TO:STEP", allow_hyphen_values = true)]
        true_delay: Option<String>,
        /// Also map ρ of every law over the time constant of an actuator lag the laws do not
        /// know (on every actuator; e.g. 0ms:30ms:0.5ms), and give its stable intervals.
        #[arg(long, value_name = "FROM:TO:STEP", allow_hyphen_values = true)]
        true_lag: Option<String>,
        /// Also write stability.json and spectral_radius.svg (and stability_map.svg with
        /// --true-delay, lag_map.svg with --true-lag) to this new directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace --out DIR if it exists.
        #[arg(long, requires = "out")]
        force: bool,
    },
    /// Run the [sweep] grid of a study (records × algorithms × delays × compensations ×
    /// control-weight factors) in parallel and print one row per run.
    Sweep {
        /// Study file (TOML) with a [sweep] table.
        config: PathBuf,
        /// Output format on stdout (and of --out).
        #[arg(long, value_enum, default_value_t = SweepFormat::Csv)]
        format: SweepFormat,
        /// Also write the summary to this new file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace --out FILE if it exists.
        #[arg(long, requires = "out")]
        force: bool,
        /// Skip record files that cannot be read (with a warning; listed in the JSON output).
        #[arg(long)]
        keep_going: bool,
        /// Refuse a grid of more than N runs (default 1000000, at most 10000000).
        #[arg(long, value_name = "N", allow_negative_numbers = true)]
        max_runs: Option<i64>,
    },
    /// Exact stationary RMS response (covariance analysis) of the structure and every law of
    /// a study under its [excitation.kanai-tajimi] random ground motion.
    Rms {
        /// Study file (TOML) with an [excitation.kanai-tajimi] table.
        config: PathBuf,
        /// Output format on stdout.
        #[arg(long, value_enum, default_value_t = stochastic::RmsFormat::Table)]
        format: stochastic::RmsFormat,
        /// Accepted for older scripts; does nothing: the RMS evaluation criteria of every law
        /// (ratios to the uncontrolled structure) are always given, a table after the
        /// responses or `criteria` in JSON.
        #[arg(long)]
        criteria: bool,
    },
    /// Every law of a study side by side: K_d, K_u, peak drift and acceleration against the
    /// uncontrolled building, the stationary K_d (with [excitation]), the critical design
    /// delay and the true delays each law survives around a design delay.
    Compare {
        /// Study file (TOML).
        config: PathBuf,
        /// Output format on stdout.
        #[arg(long, value_enum, default_value_t = compare::CompareFormat::Table)]
        format: compare::CompareFormat,
        /// Largest design delay (steps) of the critical-delay scan, at most 300.
        #[arg(long, default_value_t = 60, allow_negative_numbers = true)]
        max_delay: i64,
        /// The design delay whose stable true-delay interval is given (a delay: 30ms, 0.03s,
        /// or steps).
        #[arg(long, default_value = "30ms", allow_hyphen_values = true)]
        margin_at: String,
        /// The true delays the interval is sought over.
        #[arg(long, value_name = "FROM:TO:STEP", default_value = "0ms:150ms:0.5ms", allow_hyphen_values = true)]
        true_delay: String,
    },
    /// Synthesise a ground-acceleration record from a Kanai–Tajimi (Clough–Penzien) filter,
    /// in the plain record format.
    Synth(stochastic::SynthArgs),
    /// Write one law of a study as a self-contained C99 controller, with the engine's run over
    /// the study's first record as test vectors, a replay program and a README.
    Export(export::ExportArgs),
    /// Print the model a study builds: DOFs, frequencies, damping ratios and each mode's
    /// mass participation; with [model.reduce], the full model's frequencies beside them.
    Model {
        /// Study file (TOML); only its [model] is validated.
        config: PathBuf,
        /// Output format on stdout.
        #[arg(long, value_enum, default_value_t = model::ModelFormat::Table)]
        format: model::ModelFormat,
    },
    /// Print the discrete plant and the OLC and MOLC gains of a study.
    Gains {
        /// Study file (TOML).
        config: PathBuf,
        /// Output format on stdout.
        #[arg(long, value_enum, default_value_t = GainsFormat::Json)]
        format: GainsFormat,
    },
}

/// Formats of `mpolc run`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RunFormat {
    /// K_d and K_u laid out like Tables 2 and 3.
    Table,
    /// One JSON object: model and results.
    Json,
    /// One CSV row per run.
    Csv,
}

/// Formats of `mpolc frf`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrfFormat {
    /// Aligned text.
    Table,
    /// One JSON object.
    Json,
    /// One column per curve.
    Csv,
}

/// Formats of `mpolc stability`: the one list behind both `--help` and the parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StabilityFormat {
    /// Aligned text.
    Table,
    /// One JSON object.
    Json,
}

/// Formats of `mpolc sweep`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SweepFormat {
    /// One row per run.
    Csv,
    /// One JSON object with the rows and the throughput.
    Json,
}

/// Formats of `mpolc gains`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GainsFormat {
    /// Row-major nested arrays.
    Json,
}

/// The clap command, for `--help` rendering and its self-check in tests.
pub fn command() -> clap::Command {
    <Cli as clap::CommandFactory>::command()
}

/// Parses `args` (program name first), runs, prints errors on stderr and returns the exit code.
pub fn main_with_args<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version on stdout (exit 0) and usage errors on stderr (exit 2).
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { EXIT_USAGE } else { EXIT_OK });
        }
    };
    // Ctrl-C, SIGTERM and SIGHUP raise a flag, which the sweep's workers and every writer
    // of an output poll (a writer then removes its temporary directory). The handler waits
    // for any writer to finish that, and ends the process: a computation that does not poll
    // the flag stops at once too, with nothing written.
    let _ = ctrlc::set_handler(|| {
        INTERRUPTED.store(true, Ordering::SeqCst);
        let _writing = out::WRITING.lock().unwrap_or_else(PoisonError::into_inner);
        report_interrupted();
        std::process::exit(EXIT_INTERRUPTED.into());
    });
    // Buffered: stdout alone is line-buffered, one system call per line of a JSON report.
    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
    match run(cli, &mut stdout).and_then(|()| Ok(stdout.flush()?)) {
        Ok(()) => ExitCode::from(EXIT_OK),
        // `mpolc … | head`: a reader that stopped reading is not an error.
        Err(e) if is_broken_pipe(&e) => ExitCode::from(EXIT_OK),
        Err(e) => {
            let code = exit_code(&e);
            if code == EXIT_INTERRUPTED {
                report_interrupted();
            } else {
                say(format_args!("mpolc: error: {e:#}"));
            }
            ExitCode::from(code)
        }
    }
}

/// Whether `e` comes from writing to a closed pipe, directly or through serde_json (whose
/// error wraps the I/O error rather than being one).
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    let broken = |kind: Option<std::io::ErrorKind>| kind == Some(std::io::ErrorKind::BrokenPipe);
    e.chain().any(|c| {
        broken(c.downcast_ref::<std::io::Error>().map(std::io::Error::kind))
            || broken(c.downcast_ref::<serde_json::Error>().and_then(serde_json::Error::io_error_kind))
    })
}

/// Exit code for an error: [`EXIT_USAGE`] when the input was at fault.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| {
        c.is::<Interrupted>() || c.is::<mpolc_core::study::sweep::SweepError>() && INTERRUPTED.load(Ordering::SeqCst)
    }) {
        EXIT_INTERRUPTED
    } else if e.chain().any(|c| c.is::<ConfigError>() || c.is::<UsageError>()) {
        EXIT_USAGE
    } else {
        EXIT_FAILURE
    }
}

/// A problem with the command-line arguments found after parsing.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(String);

/// Runs a parsed command, writing its result to `stdout`.
///
/// # Errors
/// Any failure, with its context chain; see [`exit_code`].
pub fn run(cli: Cli, stdout: &mut impl Write) -> Result<()> {
    match cli.command {
        Command::Export(args) => export::export(&args),
        Command::Run { config, format, out, force, keep_going, criteria } => {
            let study = load(&config, keep_going)?;
            if out.is_some() {
                out::check_file_stems(&study).with_context(|| format!("{}", config.display()))?;
            }
            let target = out_target(out.as_deref(), Kind::Dir, force, &study)?;
            // A bar on a terminal: a study of many or long records, or of a tall model, runs for seconds.
            let bar = sweep::progress_bar(suite::run_work(&study), "{bar:40} {percent}% of the runs, {eta} left");
            let report = suite::run_with_progress(&study, target.is_some(), &|done| bar.inc(done));
            bar.finish_and_clear();
            let report = report.with_context(|| format!("{}", config.display()))?;
            if let Some(target) = &target {
                target.write_dir("run", |dir| output::write_run_dir(dir, &study, &report))?;
            }
            print_report(&study, &report, format, criteria, stdout)
        }
        Command::Frf { config, format, points, max_hz, out, force } => {
            let study = load(&config, false)?;
            let top_mode = study.model.modes().iter().map(|m| m.frequency_hz).fold(f64::NAN, f64::max);
            let max_hz = mpolc_core::limits::grid_top(max_hz, top_mode, study.dt, "control.dt")
                .map_err(|e| UsageError(e.at("--max-hz").to_string()))?;
            let target = out_target(out.as_deref(), Kind::Dir, force, &study)?;
            frequency::frf(&study, format, points as usize, max_hz, target.as_ref(), stdout)
                .with_context(|| format!("{}", config.display()))
        }
        Command::Stability { config, max_delay, true_delay, true_lag, format, out, force } => {
            let max_delay =
                mpolc_core::limits::scan_delay(max_delay).map_err(|e| UsageError(e.at("--max-delay").to_string()))?;
            let study = load(&config, false)?;
            let grid = true_delay
                .map(|text| mpolc_core::structure::delay::delay_grid(&text, study.dt))
                .transpose()
                .map_err(|e| UsageError(e.at("--true-delay").to_string()))?;
            let lags = true_lag
                .map(|text| mpolc_core::structure::delay::delay_grid(&text, study.dt))
                .transpose()
                .map_err(|e| UsageError(e.at("--true-lag").to_string()))?;
            let target = out_target(out.as_deref(), Kind::Dir, force, &study)?;
            frequency::stability(&study, max_delay, grid.as_deref(), lags.as_deref(), format, target.as_ref(), stdout)
                .with_context(|| format!("{}", config.display()))
        }
        Command::Sweep { config, format, out, force, keep_going, max_runs } => {
            let max_runs =
                mpolc_core::limits::runs_cap(max_runs).map_err(|e| UsageError(e.at("--max-runs").to_string()))?;
            let study = load(&config, keep_going)?;
            let target = out_target(out.as_deref(), Kind::File, force, &study)?;
            sweep::sweep(&study, format, max_runs, target.as_ref(), stdout)
                .with_context(|| format!("{}", config.display()))
        }
        Command::Rms { config, format, criteria: _ } => {
            let study = load(&config, false)?;
            stochastic::rms(&study, format, stdout).with_context(|| format!("{}", config.display()))
        }
        Command::Compare { config, format, max_delay, margin_at, true_delay } => {
            let max_delay =
                mpolc_core::limits::scan_delay(max_delay).map_err(|e| UsageError(e.at("--max-delay").to_string()))?;
            let study = load(&config, false)?;
            let usage = |key: &str, e: mpolc_core::limits::InputError| UsageError(e.at(key).to_string());
            let grid = mpolc_core::structure::delay::delay_grid(&true_delay, study.dt)
                .map_err(|e| usage("--true-delay", e))?;
            let margin = mpolc_core::structure::delay::DelaySpec::read(&margin_at, study.dt)
                .and_then(|s| mpolc_core::structure::delay::Delay::from_seconds(s, study.dt).map(|_| s))
                .map_err(|e| usage("--margin-at", e.into()))?;
            compare::run(&study, max_delay, margin, grid, format, stdout)
                .with_context(|| format!("{}", config.display()))
        }
        Command::Synth(args) => stochastic::synth(args, stdout),
        Command::Model { config, format } => model::model(&config, format, stdout),
        Command::Gains { config, format: GainsFormat::Json } => {
            let study = load(&config, false)?;
            let design = Design::new(&study).with_context(|| format!("{}", config.display()))?;
            serde_json::to_writer_pretty(&mut *stdout, &gains_json(&design))?;
            writeln!(stdout)?;
            Ok(())
        }
    }
}

/// Loads a study; with `keep_going` unreadable record files are skipped, each with a
/// warning on stderr, as are the study's own warnings (stable modes the sensors miss).
fn load(config: &Path, keep_going: bool) -> Result<Study> {
    let study = Study::load_with(config, &LoadOptions { keep_going, records: None })?;
    for s in &study.skipped_records {
        say(format_args!("mpolc: warning: skipped record {}: {}", s.path.display(), s.reason));
    }
    for w in &study.warnings {
        say(format_args!("mpolc: warning: {w}"));
    }
    Ok(study)
}

/// The `--out` of a command on `study`, checked before any work ([`Target::check`]); the
/// study file and its record files are its inputs.
fn out_target(out: Option<&Path>, kind: Kind, force: bool, study: &Study) -> Result<Option<Target>, UsageError> {
    let Some(path) = out else { return Ok(None) };
    let mut inputs = vec![study.source.as_path()];
    inputs.extend(study.records.iter().map(|r| r.path.as_path()));
    Target::check(path, kind, force, &inputs).map(Some)
}

fn print_report(
    study: &Study,
    report: &Report,
    format: RunFormat,
    with_rms_criteria: bool,
    stdout: &mut impl Write,
) -> Result<()> {
    match format {
        RunFormat::Json => {
            serde_json::to_writer_pretty(&mut *stdout, &Summary::new(report))?;
            writeln!(stdout)?;
        }
        RunFormat::Csv => output::write_csv(report, stdout)?,
        RunFormat::Table => {
            output::write_tables(study, report, stdout)?;
            let title = "Evaluation criteria (each the worst over the records)";
            criteria::write_table(title, &Summary::new(report).criteria, with_rms_criteria, stdout)?;
        }
    }
    Ok(())
}

fn gains_json(design: &Design) -> serde_json::Value {
    let d = &design.discrete;
    let mut v = serde_json::json!({
        "dt_s": d.dt,
        "A": to_rows(&d.a),
        "B": to_rows(&d.b),
        "E": to_rows(&d.e),
    });
    if let Some(olc) = &design.olc {
        v["Kss"] = to_rows(&olc.kss).into();
        v["P"] = to_rows(&olc.dare.p).into();
        v["dare_residual"] = olc.dare.residual.into();
    }
    if let Some(molc) = &design.molc {
        v["K1"] = to_rows(&molc.k1).into();
        v["K2"] = to_rows(&molc.k2).into();
        v["G1"] = to_rows(&molc.g1).into();
        v["G2"] = to_rows(&molc.g2).into();
        v["P_molc_zu"] = to_rows(&molc.dare.p).into();
        v["molc_dare_residual"] = molc.dare.residual.into();
    }
    v
}
