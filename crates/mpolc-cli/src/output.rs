//! Text, CSV and directory outputs of `mpolc run`.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use mpolc_core::analysis::metrics::actuator_force_factors;
use mpolc_core::devices::assembly::Hardware;
use mpolc_core::study::config::{PlantVariant, Study};
use mpolc_core::study::suite::{Report, RunResult};

/// How a table cell is written from a run (`None`: no value).
type CellText = Box<dyn Fn(&RunResult) -> Option<String>>;

/// One row of Tables 2–3: a law family; L = 0 shows the ideal law, L ≥ 1 the family.
struct Row {
    label: String,
    algorithm: &'static str,
    compensation: &'static str,
    predictor: Option<&'static str>,
}

fn rows(report: &Report) -> Vec<Row> {
    let mut rows: Vec<Row> = Vec::new();
    for r in report.results.iter().filter(|r| r.algorithm != "none" && r.delay_steps > 0) {
        if rows
            .iter()
            .any(|x| x.algorithm == r.algorithm && x.compensation == r.compensation && x.predictor == r.predictor)
        {
            continue;
        }
        // The paper's names: POLC and MPOLC are the predictive OLC and MOLC.
        let label = match (r.algorithm, r.predictor) {
            ("olc", Some(p)) => format!("POLC ({p})"),
            (_, Some(p)) => format!("MPOLC ({p})"),
            (a, None) => format!("{} (delayed)", a.to_uppercase()),
        };
        rows.push(Row { label, algorithm: r.algorithm, compensation: r.compensation, predictor: r.predictor });
    }
    // A study with only L = 0 still gets one row per algorithm.
    for r in report.results.iter().filter(|r| r.algorithm != "none" && r.delay_steps == 0) {
        if !rows.iter().any(|x| x.algorithm == r.algorithm) {
            rows.push(Row {
                label: r.algorithm.to_uppercase(),
                algorithm: r.algorithm,
                compensation: "none",
                predictor: None,
            });
        }
    }
    rows
}

fn find<'a>(report: &'a Report, row: &Row, delay: usize, record: &str) -> Option<&'a RunResult> {
    report.results.iter().find(|r| {
        r.record == record
            && r.algorithm == row.algorithm
            && r.delay_steps == delay
            && (delay == 0 || (r.compensation == row.compensation && r.predictor == row.predictor))
    })
}

fn cell(result: Option<&RunResult>, value: impl Fn(&RunResult) -> Option<String>) -> String {
    match result {
        None => "-".into(),
        Some(r) if !r.stable => "unstable".into(),
        Some(r) => value(r).unwrap_or_else(|| "-".into()),
    }
}

/// Whether `r` ran on the true plant `v` (the uncontrolled run has no delay to offset).
fn belongs(r: &RunResult, v: &PlantVariant) -> bool {
    let offset = r.actual_delay_steps as i64 - r.delay_steps as i64;
    r.stiffness_scale == v.stiffness_scale
        && r.damping_scale == v.damping_scale
        && (r.algorithm == "none" || offset == v.delay_offset)
}

/// K_d and K_u tables in the layout of the paper's Tables 2 and 3, one pair per true plant.
pub fn write_tables(study: &Study, report: &Report, out: &mut impl Write) -> Result<()> {
    let f = &report.model;
    writeln!(
        out,
        "Model: natural frequencies {} Hz, damping {} %",
        f.frequencies_hz.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", "),
        f.damping_ratios.iter().map(|x| format!("{:.3}", x * 100.0)).collect::<Vec<_>>().join(", ")
    )?;
    if let Some(loop_text) = describe_hardware(&study.hardware) {
        writeln!(out, "Loop: {loop_text}")?;
    }
    for (variant, _) in &study.plants {
        let results: Vec<RunResult> = report.results.iter().filter(|r| belongs(r, variant)).cloned().collect();
        if study.plants.len() > 1 {
            writeln!(
                out,
                "\nTrue plant: stiffness × {}, damping × {}, delay = design delay {:+} steps",
                variant.stiffness_scale, variant.damping_scale, variant.delay_offset
            )?;
        }
        write_variant_tables(
            study,
            &Report { model: report.model.clone(), results, skipped_records: Vec::new() },
            out,
        )?;
    }
    writeln!(out, "\nL = 0 columns show the ideal law (no delay); \"unstable\" marks a diverged run.")?;
    Ok(())
}

fn write_variant_tables(study: &Study, report: &Report, out: &mut impl Write) -> Result<()> {
    let records: Vec<&str> = study.records.iter().map(|r| r.name.as_str()).collect();
    let rows = rows(report);
    let width = records.iter().map(|r| r.len()).max().unwrap_or(0).max(9);
    let label_width = rows.iter().map(|r| r.label.len()).max().unwrap_or(0).max(18);
    let mut s = String::new();
    let mut tables: Vec<(&str, CellText)> = vec![
        (
            "Table 2. K_d (%): reduction of the RMS top-floor displacement (Eq. 46)",
            Box::new(|r| r.kd_percent.map(|k| format!("{k:.2}"))),
        ),
        (
            "Table 3. K_u (%): RMS control force / (tr(M) g) (Eq. 47)",
            Box::new(|r| {
                r.ku_percent.as_ref().map(|k| k.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join("/"))
            }),
        ),
    ];
    if study.hardware.actuators.force_limit_n.is_some() {
        tables.push((
            "Saturation (%): steps with the applied force at the actuator's limit",
            Box::new(|r| {
                r.saturation_percent.as_ref().map(|k| k.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join("/"))
            }),
        ));
    }
    for (title, value) in &tables {
        writeln!(s, "\n{title}")?;
        let mut header = format!("{:label_width$}", "");
        for &l in &study.delays {
            // Each record column is " " + width characters, after the " |" separator.
            let span = (width + 1) * records.len() - 1;
            write!(header, " | {:<span$}", format!("L={l}"))?;
        }
        write!(s, "{}\n{:label_width$}", header.trim_end(), "law")?;
        for _ in &study.delays {
            write!(s, " |")?;
            for r in &records {
                write!(s, " {r:>width$}")?;
            }
        }
        writeln!(s)?;
        for row in &rows {
            write!(s, "{:label_width$}", row.label)?;
            for &l in &study.delays {
                write!(s, " |")?;
                for r in &records {
                    write!(s, " {:>width$}", cell(find(report, row, l, r), value))?;
                }
            }
            writeln!(s)?;
        }
    }
    out.write_all(s.as_bytes())?;
    Ok(())
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(String::new, |v| format!("{v}"))
}

fn opt_list(x: Option<&Vec<f64>>) -> String {
    x.map_or_else(String::new, |v| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(";"))
}

/// The loop's sensors and actuators in words, `None` for the paper's loop.
pub fn describe_hardware(hw: &Hardware) -> Option<String> {
    if hw.is_ideal() {
        return None;
    }
    let list = |v: &[f64]| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", ");
    let mut parts = Vec::new();
    match &hw.sensors {
        None => parts.push("full state measured exactly".to_owned()),
        Some(s) => parts.push(format!(
            "Kalman filter on {} (noise RMS {}; ground modelled as white noise of RMS {} m/s², noise seed {})",
            s.outputs.iter().map(ToString::to_string).collect::<Vec<_>>().join(", "),
            list(&s.noise_rms),
            s.ground_noise_rms,
            s.seed
        )),
    }
    let a = &hw.actuators;
    if let Some(l) = &a.force_limit_n {
        parts.push(format!("force limit {} N", list(l)));
    }
    if !a.lagged().is_empty() {
        let design = if a.design_for_dynamics { "designed for" } else { "not designed for" };
        parts.push(format!("actuator lag {} s ({design})", list(&a.time_constant_s)));
    }
    Some(parts.join("; "))
}

/// One CSV row per run (lists joined with `;`, absent values empty).
pub fn write_csv(report: &Report, out: &mut impl Write) -> Result<()> {
    writeln!(
        out,
        "record,algorithm,delay_steps,actual_delay_steps,stiffness_scale,damping_scale,compensation,predictor,stable,\
         unstable_step,spectral_radius,kd_percent,ku_percent,rms_top_displacement_m,peak_top_displacement_m,\
         rms_control_force_n,saturation_percent"
    )?;
    for r in &report.results {
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.record,
            r.algorithm,
            r.delay_steps,
            r.actual_delay_steps,
            r.stiffness_scale,
            r.damping_scale,
            r.compensation,
            r.predictor.unwrap_or(""),
            r.stable,
            r.unstable_step.map_or_else(String::new, |s| s.to_string()),
            r.spectral_radius,
            opt(r.kd_percent),
            opt_list(r.ku_percent.as_ref()),
            opt(r.rms_top_displacement_m),
            opt(r.peak_top_displacement_m),
            opt_list(r.rms_control_force_n.as_ref()),
            opt_list(r.saturation_percent.as_ref()),
        )?;
    }
    Ok(())
}

/// File name of a run's time history.
fn history_name(r: &RunResult) -> String {
    let law = match (r.algorithm, r.predictor) {
        ("none", _) => "uncontrolled".to_owned(),
        (a, Some(p)) => format!("{a}_L{}_predictive_{p}", r.delay_steps),
        (a, None) => format!("{a}_L{}_{}", r.delay_steps, r.compensation),
    };
    format!("{}__{law}.csv", r.record)
}

/// Time history CSV: t, ground acceleration, each floor displacement, each actuator force.
fn write_history(study: &Study, r: &RunResult, path: &Path) -> Result<()> {
    let sim = r.simulation.as_ref().context("time history was not kept")?;
    let n = study.model.dofs();
    let factors = actuator_force_factors(&study.model);
    let mut s = String::from("t_s,ground_acceleration_m_s2");
    for i in 1..=n {
        write!(s, ",x{i}_m")?;
    }
    for j in 1..=factors.len() {
        write!(s, ",force{j}_n")?;
    }
    s.push('\n');
    for k in 0..sim.steps() {
        write!(s, "{},{}", k as f64 * sim.dt, sim.ground[k])?;
        for x in &sim.state(k)[..n] {
            write!(s, ",{x}")?;
        }
        for (u, b) in sim.input(k).iter().zip(&factors) {
            write!(s, ",{}", u * b)?;
        }
        s.push('\n');
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Fills a fresh temporary directory beside `dir` with `fill`, then renames it to `dir`
/// (replacing an existing `dir` only with `force`), so `dir` is either complete or absent.
pub fn atomic_dir(dir: &Path, force: bool, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(parent).with_context(|| format!("--out {}: cannot create its parent", dir.display()))?;
    let tmp = tempfile::Builder::new()
        .prefix(".mpolc-out-")
        .tempdir_in(parent)
        .with_context(|| format!("--out {}: cannot create a temporary directory beside it", dir.display()))?;
    fill(tmp.path())?;
    if crate::INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
        return Err(crate::Interrupted.into());
    }
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!(crate::UsageError(format!("--out {}: exists and is not a directory", dir.display())));
    }
    if force && dir.exists() {
        std::fs::remove_dir_all(dir).with_context(|| format!("--out {}: cannot replace it", dir.display()))?;
    }
    let tmp = tmp.keep();
    std::fs::rename(&tmp, dir).with_context(|| format!("--out {}: cannot move results into place", dir.display()))?;
    Ok(())
}

/// `summary.json`, `histories/*.csv` and `figures/*.svg` of a run.
pub fn write_run_dir(dir: &Path, study: &Study, report: &Report) -> Result<()> {
    std::fs::write(dir.join("summary.json"), serde_json::to_vec_pretty(report)?).context("writing summary.json")?;
    let histories = dir.join("histories");
    std::fs::create_dir(&histories)?;
    for r in &report.results {
        write_history(study, r, &histories.join(history_name(r)))?;
    }
    crate::plot::run_figures(&dir.join("figures"), study, report)
}
