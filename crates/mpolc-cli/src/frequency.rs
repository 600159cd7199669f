//! `mpolc frf` and `mpolc stability`.

use std::fmt::Write as _;
use std::io::Write;

use anyhow::Result;
use mpolc_core::analysis::frequency::{Curve, linear_grid};
use mpolc_core::control::controller::{Compensation, Delay, Law};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::TruePlant;
use mpolc_core::study::config::{PlantVariant, Study};
use mpolc_core::study::scans::{
    delay_margins, lag_margins, responses_with_progress, scan_delays_with_progress, scan_work,
};
use mpolc_core::study::suite::{self, Design};

use crate::out::Target;
use crate::{FrfFormat, StabilityFormat};

/// Label of a configuration, as in the tables of `mpolc run`.
pub(crate) fn label(algorithm: &str, delay: Delay, compensation: &str, predictor: Option<&str>) -> String {
    match (algorithm, predictor) {
        ("none", _) => "uncontrolled".into(),
        (a, _) if delay == Delay::ZERO => a.to_uppercase(),
        ("olc", Some(p)) => format!("POLC ({p}) L={delay}"),
        (_, Some(p)) => format!("MPOLC ({p}) L={delay}"),
        (a, None) => format!("{} ({}) L={delay}", a.to_uppercase(), family(compensation)),
    }
}

/// The word a label gives a law without a predictor: `delayed` for the paper's delayed law
/// (`none`), else the compensation's name (`docs/compensation.md`).
pub(crate) fn family(compensation: &str) -> &str {
    if compensation == "none" { "delayed" } else { compensation }
}

/// What a linear analysis of the study's loop describes, when it is not the paper's loop:
/// the sensors, filter and actuators, and that a force limit is left out.
fn loop_note(study: &Study) -> Option<String> {
    let text = crate::output::describe_hardware(&study.hardware)?;
    let unsaturated = if study.hardware.actuators.force_limit_n.is_some() {
        " — the unsaturated loop: a force limit is not linear, and is left out here"
    } else {
        ""
    };
    Some(format!("Loop: {text}{unsaturated}"))
}

/// Frequency responses of every law of the study on a 0…`max_hz` grid.
/// With `out_dir`, also writes `frf.json` and `figures/frf_L*.svg` there (atomically).
pub fn frf(
    study: &Study,
    format: FrfFormat,
    points: usize,
    max_hz: f64,
    out_dir: Option<&Target>,
    out: &mut impl Write,
) -> Result<()> {
    let design = Design::new(study)?;
    let modes: Vec<f64> = study.model.modes().iter().map(|m| m.frequency_hz).collect();
    let grid = linear_grid(0.0, max_hz, points);
    let laws = suite::laws(study);
    // One step per curve: a loop's Schur reduction, O(N³), is most of the work.
    let bar = crate::sweep::progress_bar(
        ((laws.len() + 1) * study.plants.len()) as u64,
        "{bar:40} {pos}/{len} frequency responses, {eta} left",
    );
    let computed = (|| -> Result<Vec<_>> {
        let mut groups = Vec::new();
        for (variant, model) in &study.plants {
            let plant = TruePlant::new(model, &study.hardware, study.dt)?;
            let curves =
                responses_with_progress(&design, &laws, &plant, variant.true_delay(), &grid, &modes, &|| bar.inc(1))?;
            groups.push((*variant, curves));
        }
        Ok(groups)
    })();
    bar.finish_and_clear();
    let groups = computed?;
    let curves: Vec<(PlantVariant, &Curve)> =
        groups.iter().flat_map(|(v, cs)| cs.iter().map(move |c| (*v, c))).collect();
    let json = || {
        let curves: Vec<serde_json::Value> = curves
            .iter()
            .map(|(v, c)| {
                let mut j = serde_json::to_value(c).expect("curves serialise");
                j["stiffness_scale"] = v.stiffness_scale.into();
                j["damping_scale"] = v.damping_scale.into();
                j["delay_offset"] = v.delay_offset.into();
                j["true_delay_s"] = v.true_delay_s.into();
                j
            })
            .collect();
        let mut j = serde_json::json!({ "frequencies_hz": grid, "curves": curves });
        if let Some(note) = loop_note(study) {
            j["loop"] = note.into();
        }
        j
    };
    if let Some(target) = out_dir {
        let figure_groups: Vec<(String, Vec<&Curve>)> = groups
            .iter()
            .map(|(v, cs)| {
                let tag = if study.plants.len() > 1 { format!(", {}", variant_tag(v)) } else { String::new() };
                (tag, cs.iter().collect())
            })
            .collect();
        target.write_dir("frf", |dir| {
            std::fs::write(dir.join("frf.json"), serde_json::to_vec_pretty(&json())?)?;
            crate::plot::frf_figures(&dir.join("figures"), &grid, &figure_groups)
        })?;
    }
    match format {
        FrfFormat::Json => {
            serde_json::to_writer_pretty(&mut *out, &json())?;
            writeln!(out)?;
        }
        FrfFormat::Csv => {
            let mut s = String::from("frequency_hz");
            for (v, c) in &curves {
                write!(
                    s,
                    ",{}{}",
                    label(c.algorithm, c.delay, c.compensation, c.predictor).replace(' ', "_"),
                    variant_tag(v)
                )?;
            }
            s.push('\n');
            for (i, f) in grid.iter().enumerate() {
                write!(s, "{f}")?;
                for (_, c) in &curves {
                    write!(s, ",{}", c.magnitude[i])?;
                }
                s.push('\n');
            }
            out.write_all(s.as_bytes())?;
        }
        FrfFormat::Table => {
            if let Some(note) = loop_note(study) {
                writeln!(out, "{note}")?;
            }
            for (v, cs) in &groups {
                if study.plants.len() > 1 {
                    writeln!(out, "{}", variant_title(v))?;
                }
                write_frf_table(cs, &modes, out)?;
            }
        }
    }
    Ok(())
}

/// The delays with ρ < 1 as ranges, e.g. `0-1, 29-60` (stability need not be monotone in L).
fn stable_ranges(radii: &[Option<f64>]) -> String {
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for (l, rho) in radii.iter().enumerate() {
        if rho.is_some_and(|r| r < 1.0) {
            match ranges.last_mut() {
                Some((_, end)) if *end + 1 == l => *end = l,
                _ => ranges.push((l, l)),
            }
        }
    }
    if ranges.is_empty() {
        return "none".into();
    }
    ranges.iter().map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}-{b}") }).collect::<Vec<_>>().join(", ")
}

/// `_k0.9_c1_d+2` for a mismatched plant, empty for the nominal one.
fn variant_tag(v: &PlantVariant) -> String {
    if *v == PlantVariant::NOMINAL {
        String::new()
    } else {
        match v.true_delay_s {
            Some(t) => format!("_k{}_c{}_tau{}ms", v.stiffness_scale, v.damping_scale, crate::margins::ms(t)),
            None => format!("_k{}_c{}_d{:+}", v.stiffness_scale, v.damping_scale, v.delay_offset),
        }
    }
}

fn variant_title(v: &PlantVariant) -> String {
    crate::output::plant_title(v)
}

fn write_frf_table(curves: &[Curve], modes: &[f64], out: &mut impl Write) -> Result<()> {
    let mut s = String::from(
        "Top-floor displacement per ground acceleration |H| (s² = m per m/s²); ρ = closed-loop spectral radius\n",
    );
    write!(s, "{:<28} {:>9} {:>9} {:>11}", "configuration", "ρ", "peak Hz", "peak |H|")?;
    for f in modes {
        write!(s, " {:>11}", format!("|H|@{f:.2}"))?;
    }
    s.push('\n');
    for c in curves {
        let stable = c.spectral_radius < 1.0;
        write!(s, "{:<28} {:>9.6}", label(c.algorithm, c.delay, c.compensation, c.predictor), c.spectral_radius)?;
        if stable {
            write!(s, " {:>9.3} {:>11.4e}", c.peak_hz, c.peak_magnitude)?;
            for m in &c.magnitude_at_modes {
                write!(s, " {m:>11.4e}")?;
            }
        } else {
            write!(s, " {:>9} {:>11}", "unstable", "-")?;
        }
        s.push('\n');
    }
    out.write_all(s.as_bytes())?;
    Ok(())
}

/// Spectral radius for L = 0…`max_delay` and the critical delay of each law family, and
/// with `true_delay` (s) each law's ρ over those true delays and its stable intervals (with
/// `true_lag`, s, the same over an actuator lag the laws do not know).
/// With `out_dir`, also writes `stability.json` and `spectral_radius*.svg` there (and
/// `stability_map.svg`), atomically.
pub fn stability(
    study: &Study,
    max_delay: usize,
    true_delay: Option<&[f64]>,
    true_lag: Option<&[f64]>,
    format: StabilityFormat,
    out_dir: Option<&Target>,
    out: &mut impl Write,
) -> Result<()> {
    let design = Design::new(study)?;
    let mut families = Vec::new();
    for (algorithm, _) in &study.algorithms {
        families.push(Law {
            algorithm: *algorithm,
            delay: Delay::ZERO,
            compensation: Compensation::None,
            predictor: Predictor::Trapezoid,
        });
        for &p in &study.predictors {
            families.push(Law {
                algorithm: *algorithm,
                delay: Delay::ZERO,
                compensation: Compensation::Predictive,
                predictor: p,
            });
        }
        // The study's compensations of docs/compensation.md, each a family of its own.
        for &c in study.compensation.iter().filter(|c| c.is_lti()) {
            families.push(Law {
                algorithm: *algorithm,
                delay: Delay::ZERO,
                compensation: c,
                predictor: Predictor::Trapezoid,
            });
        }
    }
    // Only the JSON (printed or in --out) shows the implementation's radii; the table needs
    // the law's alone, which cost a third as much.
    let realized = format == StabilityFormat::Json || out_dir.is_some();
    // The bar counts work in proportion to each delay's eigenvalue problem (∝ (L + 1)³), so
    // that its time left holds although the last delays cost the most.
    let total = scan_work(max_delay).saturating_mul((study.plants.len() * families.len()) as u64);
    let bar = crate::sweep::progress_bar(total, "{bar:40} {percent}% of the delay scan, {eta} left");
    let progress = |work: u64| bar.inc(work);
    let scanned = (|| -> Result<Vec<_>> {
        let mut scans = Vec::new();
        for (variant, model) in &study.plants {
            let plant = TruePlant::new(model, &study.hardware, study.dt)?;
            for &f in &families {
                scans.push((
                    *variant,
                    scan_delays_with_progress(
                        &design,
                        f,
                        max_delay,
                        &plant,
                        variant.true_delay(),
                        realized,
                        &progress,
                    )?,
                ));
            }
        }
        Ok(scans)
    })();
    bar.finish_and_clear();
    let scans = scanned?;
    let margins = true_delay
        .map(|grid| -> Result<_> {
            let plant =
                TruePlant::new_or_reuse(&study.model, &study.hardware, study.dt, &study.model, &design.discrete)?;
            Ok(delay_margins(&design, &suite::laws(study), &plant, grid)?)
        })
        .transpose()?;
    let lags = true_lag.map(|grid| lag_margins(&design, &suite::laws(study), &study.model, grid)).transpose()?;
    use crate::margins::{DELAY, LAG};
    let json = || {
        let rows: Vec<_> = scans
            .iter()
            .flat_map(|(v, s)| {
                s.spectral_radius.iter().zip(&s.realized_spectral_radius).enumerate().map(move |(l, (rho, real))| {
                    let mut row = serde_json::json!({"algorithm": s.algorithm, "delay_steps": l,
                            "compensation": s.compensation, "predictor": s.predictor, "rho": rho,
                            "stiffness_scale": v.stiffness_scale, "damping_scale": v.damping_scale,
                            "delay_offset": v.delay_offset, "true_delay_s": v.true_delay_s});
                    // Only where the implementation's running sum adds modes of its own.
                    if let Some(real) = real {
                        row["realized_spectral_radius"] = serde_json::json!(real);
                    }
                    row
                })
            })
            .collect();
        let critical: Vec<_> = scans
            .iter()
            .map(|(v, s)| {
                serde_json::json!({"algorithm": s.algorithm, "compensation": s.compensation, "predictor": s.predictor,
                        "critical_delay": s.critical_delay, "max_delay_checked": s.max_delay_checked,
                        "stiffness_scale": v.stiffness_scale, "damping_scale": v.damping_scale,
                        "delay_offset": v.delay_offset, "true_delay_s": v.true_delay_s})
            })
            .collect();
        let mut j = serde_json::json!({"spectral_radius": rows, "critical_delays": critical});
        if let Some(m) = &margins {
            j["map"] = crate::margins::map_rows(m, DELAY).into();
            j["margins"] = crate::margins::margin_rows(m, DELAY).into();
        }
        if let Some(m) = &lags {
            j["lag_map"] = crate::margins::map_rows(m, LAG).into();
            j["lag_margins"] = crate::margins::margin_rows(m, LAG).into();
        }
        if let Some(note) = loop_note(study) {
            j["loop"] = note.into();
        }
        j
    };
    if let Some(target) = out_dir {
        target.write_dir("stability", |dir| {
            std::fs::write(dir.join("stability.json"), serde_json::to_vec_pretty(&json())?)?;
            for (variant, _) in &study.plants {
                let series: Vec<(String, Vec<Option<f64>>)> = scans
                    .iter()
                    .filter(|(v, _)| v == variant)
                    .map(|(_, s)| {
                        (
                            label(s.algorithm, Delay::steps(1), s.compensation, s.predictor).replace(" L=1", ""),
                            s.spectral_radius.clone(),
                        )
                    })
                    .collect();
                let title =
                    format!("Spectral radius of each law's closed loop against the delay{}", variant_tag(variant));
                let name = format!("spectral_radius{}.svg", variant_tag(variant));
                crate::plot::stability_figure(&dir.join(name), &title, &series)?;
            }
            if let Some(m) = &margins {
                crate::margins::heat_map(&dir.join("stability_map.svg"), m, DELAY, study.dt)?;
            }
            if let Some(m) = &lags {
                crate::margins::heat_map(&dir.join("lag_map.svg"), m, LAG, study.dt)?;
            }
            Ok(())
        })?;
    }
    match format {
        StabilityFormat::Json => {
            serde_json::to_writer_pretty(&mut *out, &json())?;
            writeln!(out)?;
        }
        StabilityFormat::Table => {
            let mut s = format!(
                "Critical delay: smallest design delay L (steps of {} s) whose closed loop has spectral radius ρ ≥ 1\n",
                study.dt
            );
            if let Some(note) = loop_note(study) {
                writeln!(s, "{note}")?;
            }
            let mut last = None;
            for (v, scan) in &scans {
                if last != Some(*v) {
                    if study.plants.len() > 1 {
                        writeln!(s, "{}", variant_title(v))?;
                    }
                    writeln!(s, "{:<22} {:>15} {:>12}  stable for L in", "law", "critical delay", "max ρ")?;
                    last = Some(*v);
                }
                let name =
                    label(scan.algorithm, Delay::steps(1), scan.compensation, scan.predictor).replace(" L=1", "");
                let critical =
                    scan.critical_delay.map_or_else(|| format!("> {}", scan.max_delay_checked), |l| l.to_string());
                let max = scan.spectral_radius.iter().flatten().copied().fold(0.0, f64::max);
                writeln!(s, "{name:<22} {critical:>15} {max:>12.6}  {}", stable_ranges(&scan.spectral_radius))?;
            }
            if let Some(m) = &margins {
                s.push_str(&crate::margins::table(m, DELAY, study.dt)?);
            }
            if let Some(m) = &lags {
                s.push_str(&crate::margins::table(m, LAG, study.dt)?);
            }
            out.write_all(s.as_bytes())?;
        }
    }
    Ok(())
}
