//! Delays in seconds on the command line (issue 26): a study with fractional delays, the
//! true-delay map of `mpolc stability --true-delay`, and its bad inputs.

use std::path::{Path, PathBuf};

use super::common::{mpolc, root, stderr};

/// `configs/elcentro.toml` with `delays = …` replaced, written to a temporary folder.
fn study_with_delays(dir: &Path, delays: &str) -> PathBuf {
    config_with_delays("elcentro.toml", dir, delays)
}

/// `configs/<config>` with `delays = …` replaced, written to a temporary folder.
fn config_with_delays(config: &str, dir: &Path, delays: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("configs").join(config)).unwrap();
    let line = text.lines().find(|l| l.starts_with("delays")).unwrap().to_owned();
    let text = text.replacen(&line, &format!("delays = {delays}"), 1);
    // The record path is relative to the study: keep it pointing at the bundled data.
    let text = text.replace("\"../data/", &format!("\"{}/data/", root().display()));
    let path = dir.join("study.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn fractional_delays_run_and_report_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_with_delays(dir.path(), r#"[0, 3, "35 ms"]"#);
    let o = mpolc(&["run", study.to_str().unwrap(), "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let results = v["results"].as_array().unwrap();
    let fractional: Vec<_> = results.iter().filter(|r| r["delay_s"] == 0.035).collect();
    assert!(!fractional.is_empty());
    for r in &fractional {
        assert!(r["delay_steps"].is_null(), "{r}");
        assert_eq!(r["actual_delay_s"], 0.035, "{r}");
        assert!(r["kd_percent"].is_number() || r["stable"] == false, "{r}");
    }
    let whole = results.iter().find(|r| r["delay_steps"] == 3).unwrap();
    assert!((whole["delay_s"].as_f64().unwrap() - 0.03).abs() < 1e-15);
    // The table names the fractional delay in steps.
    let o = mpolc(&["run", study.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("L=3.5"));
}

/// Issue 29: a fractional design delay on the loop as built, which `mpolc` used to refuse
/// (`control.delays[1]: … runs on the paper's loop only`): the sensor study's accelerometers,
/// Kalman filter, force limit and unmodelled lag at 105 ms (10.5 steps) run, are stable
/// where the whole-step laws beside them are, and saturate; `stability` maps them.
#[test]
fn fractional_design_delays_run_on_the_loop_as_built() {
    let dir = tempfile::tempdir().unwrap();
    let study = config_with_delays("kobe-sensors.toml", dir.path(), r#"[10, "105 ms"]"#);
    let o = mpolc(&["run", study.to_str().unwrap(), "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let results = v["results"].as_array().unwrap();
    let fractional: Vec<_> = results.iter().filter(|r| r["delay_s"] == 0.105).collect();
    assert_eq!(fractional.len(), 4, "{results:?}");
    for r in &fractional {
        assert!(r["delay_steps"].is_null(), "{r}");
        assert!(r["saturation_percent"][0].is_number(), "{r}");
        let whole = results
            .iter()
            .find(|w| {
                w["delay_steps"] == 10 && w["algorithm"] == r["algorithm"] && w["compensation"] == r["compensation"]
            })
            .unwrap();
        assert_eq!(r["stable"], whole["stable"], "{r} vs {whole}");
    }
    assert!(fractional.iter().any(|r| r["stable"] == true && r["compensation"] == "predictive"));
    let o = mpolc(&["stability", study.to_str().unwrap(), "--true-delay", "90ms:120ms:1ms", "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["margins"].as_array().unwrap().iter().any(|m| m["design_delay_s"] == 0.105), "{v}");
}

#[test]
fn stability_maps_the_true_delay() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = mpolc(&[
        "stability",
        "configs/paper.toml",
        "--max-delay",
        "3",
        "--true-delay",
        "0ms:50ms:0.5ms",
        "--format",
        "json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let map = v["map"].as_array().unwrap();
    let margins = v["margins"].as_array().unwrap();
    // paper.toml: 2 algorithms × (ideal + 3 delays × 2 compensations) laws, 101 true delays.
    assert_eq!(margins.len(), 14);
    assert_eq!(map.len(), 14 * 101);
    for key in ["algorithm", "compensation", "predictor", "design_delay_s", "true_delay_s", "rho"] {
        assert!(map[0].get(key).is_some(), "{key} missing in {}", map[0]);
    }
    // The ideal OLC is stable from no delay up to some true delay, within the grid.
    let olc = &margins[0];
    assert_eq!((olc["algorithm"].as_str(), olc["design_delay_s"].as_f64()), (Some("olc"), Some(0.0)));
    let intervals = olc["stable_true_delay_s"].as_array().unwrap();
    assert_eq!(intervals[0][0], 0.0);
    let hi = intervals[0][1].as_f64().unwrap();
    assert!(hi > 0.0 && hi < 0.05, "{olc}");
    // Each map row of that law at a true delay inside its interval is stable, outside not.
    for row in map.iter().filter(|r| r["algorithm"] == "olc" && r["design_delay_s"] == 0.0) {
        let (t, rho) = (row["true_delay_s"].as_f64().unwrap(), row["rho"].as_f64().unwrap());
        assert_eq!(rho < 1.0, t <= hi, "{row}");
    }
    for name in ["stability.json", "stability_map.svg"] {
        assert!(out.join(name).is_file(), "{name} written");
    }
}

#[test]
fn bad_true_delays_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    for (grid, says) in [
        ("0ms:100mss:1ms", "100mss"),
        ("0ms:100ms:0ms", "STEP must be positive"),
        ("0ms:100ms", "three parts"),
        ("50ms:10ms:1ms", "TO must not be before FROM"),
        ("0ms:10s:0.00001ms", "1000000001 points is more than the 2000"),
        ("-5ms:10ms:1ms", "-0.005 s"),
        ("0ms:nan ms:1ms", "got NaN s"),
    ] {
        let out = dir.path().join("out");
        let o = mpolc(&["stability", "configs/paper.toml", "--true-delay", grid, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{grid}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("--true-delay") && e.contains(says), "{grid}: {e}");
        assert_eq!(e.trim().lines().count(), 1, "{grid}: one line: {e}");
        assert!(!out.exists(), "{grid}: nothing written");
    }
}

#[test]
fn compare_puts_every_law_side_by_side() {
    let o = mpolc(&["compare", "configs/compare.toml", "--format", "json", "--max-delay", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let laws = v["laws"].as_array().unwrap();
    // OLC: ideal + 4 delays × (none, 2 predictors, smith, latency-gain, augmented, pade,
    // thiran); MOLC: ideal + 4 delays × (none, 2 predictors, smith).
    assert_eq!(laws.len(), (1 + 4 * 8) + (1 + 4 * 4));
    for key in
        ["kd_percent", "ku_percent", "peak_drift_ratio", "peak_acceleration_ratio", "stationary_kd_percent", "delay_s"]
    {
        assert!(laws.iter().all(|l| l.get(key).is_some()), "{key}");
    }
    // 25 ms at Δt = 10 ms is 2.5 steps: fractional.
    assert!(laws.iter().any(|l| l["delay_s"] == 0.025 && l["delay_steps"].is_null()));
    let families = v["families"].as_array().unwrap();
    assert_eq!(families.len(), 8 + 4);
    let mpolc_zoh = families.iter().find(|f| f["algorithm"] == "molc" && f["predictor"] == "zoh").unwrap();
    let [lo, hi] = [0, 1].map(|i| mpolc_zoh["stable_true_delay_s"][i].as_f64().unwrap());
    assert!(lo < 0.03 && 0.03 < hi, "{mpolc_zoh}");
    // The table marks a law whose peaks exceed the uncontrolled building's.
    let o = mpolc(&["compare", "configs/compare20.toml", "--max-delay", "10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.lines().any(|l| l.starts_with("MOLC none") && l.contains('!')), "{text}");
    let o = mpolc(&["compare", "configs/compare.toml", "--margin-at", "35 mss"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--margin-at"), "{}", stderr(&o));
}

#[test]
fn stability_maps_an_unknown_actuator_lag_on_the_loop_as_built() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // The README's sensor study: accelerometers, Kalman filter, force limit, 15 ms lag.
    let args = ["stability", "configs/kobe-sensors.toml", "--max-delay", "2", "--true-lag", "0ms:30ms:1ms"];
    let o = mpolc(&[&args[..], &["--format", "json", "--out", out.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (map, margins) = (v["lag_map"].as_array().unwrap(), v["lag_margins"].as_array().unwrap());
    assert_eq!(margins.len(), 14);
    assert_eq!(map.len(), 14 * 31);
    assert!(map[0].get("true_lag_s").is_some() && margins[0].get("stable_lag_s").is_some());
    assert!(v.get("map").is_none(), "no true-delay map without --true-delay");
    // At the study's own 15 ms lag each law's ρ is the loop's the study runs.
    for row in map.iter().filter(|r| r["true_lag_s"] == 0.015) {
        let m = margins
            .iter()
            .find(|m| ["algorithm", "compensation", "design_delay_s"].iter().all(|k| m[k] == row[k]))
            .unwrap();
        let inside = m["stable_lag_s"].as_array().unwrap().iter().any(|i| {
            let [lo, hi] = [0, 1].map(|j| i[j].as_f64().unwrap());
            lo <= 0.015 && 0.015 <= hi
        });
        assert_eq!(inside, row["rho"].as_f64().unwrap() < 1.0, "{row} {m}");
    }
    assert!(out.join("lag_map.svg").is_file() && !out.join("stability_map.svg").exists());
    // The table gives MOLC's stable lags: with accelerometers read before the actuator
    // update, a short lag is stable, from no lag on (issue 29 §1; before, no lag at all).
    let o = mpolc(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(table.contains("Stable actuator lag time constant (ms)"), "{table}");
    let lags = table.split("Stable actuator lag").nth(1).unwrap();
    let molc = lags.lines().find(|l| l.starts_with("MOLC  ")).unwrap();
    assert!(molc.ends_with("[0, 5.769]"), "{molc}");
    // A bad grid names the flag, before anything is written.
    let o = mpolc(&["stability", "configs/paper.toml", "--true-lag", "0ms:30ms", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--true-lag") && stderr(&o).contains("three parts"), "{}", stderr(&o));
}

/// Issue 29 §1: the true-delay map runs on the loop as built (accelerometers, Kalman
/// filter, the 15 ms lag the design does not know; the unsaturated loop), and at each
/// design delay its ρ is the spectral radius of `stability`'s own scan of that law.
#[test]
fn the_true_delay_map_of_the_sensor_study_is_its_loop_as_built() {
    let args = ["stability", "configs/kobe-sensors.toml", "--max-delay", "30", "--true-delay", "0ms:400ms:2ms"];
    let o = mpolc(&[&args[..], &["--format", "json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (map, margins) = (v["map"].as_array().unwrap(), v["margins"].as_array().unwrap());
    assert_eq!(margins.len(), 14);
    assert_eq!(map.len(), 14 * 201);
    let mut compared = 0;
    for row in map.iter().filter(|r| r["true_delay_s"] == r["design_delay_s"]) {
        let steps = (row["design_delay_s"].as_f64().unwrap() / 0.01).round() as u64;
        let scan = v["spectral_radius"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| {
                ["algorithm", "compensation"].iter().all(|k| s[k] == row[k])
                    && s["delay_steps"] == steps
                    && (steps == 0 || s["predictor"] == row["predictor"])
            })
            .unwrap_or_else(|| panic!("{row}"));
        assert_eq!(scan["rho"], row["rho"], "{row}");
        compared += 1;
    }
    assert_eq!(compared, 14);
    // POLC designed for 100 ms is stable around its design delay, on a fractional interval.
    let polc = margins
        .iter()
        .find(|m| m["algorithm"] == "olc" && m["compensation"] == "predictive" && m["design_delay_s"] == 0.1)
        .unwrap();
    let [lo, hi] = [0, 1].map(|j| polc["stable_true_delay_s"][0][j].as_f64().unwrap());
    assert!(lo < 0.1 && 0.1 < hi && (lo * 1e5).fract() != 0.0, "{polc}");
    let table = String::from_utf8_lossy(&mpolc(&args).stdout).into_owned();
    assert!(table.contains("Stable true delay (ms)") && table.contains("the unsaturated loop"), "{table}");
}

/// Issue 29 §1: `sweep` runs the study's `[plant]` (here a true delay of 95.5 ms, a fraction
/// of a step, on the loop as built), each row the numbers of `run` to the bit.
#[test]
fn sweep_rows_are_run_on_the_study_s_true_plant() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(root().join("configs/kobe-sensors.toml")).unwrap();
    let record = root().join("data/earthquakes/kobe_1995_nishi_akashi_000.txt");
    let base = base.replace("../data/earthquakes/kobe_1995_nishi_akashi_000.txt", record.to_str().unwrap())
        + "\n[plant]\ndelay = [\"95.5 ms\"]\nstiffness-scale = [1.0, 1.05]\n";
    let study = dir.path().join("plant.toml");
    std::fs::write(&study, format!("{base}[sweep]\ncontrol-weight-factor = {{ from = 1.0, to = 1.0, count = 1 }}\n"))
        .unwrap();
    let o = mpolc(&["sweep", study.to_str().unwrap(), "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let sweep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let o = mpolc(&["run", study.to_str().unwrap(), "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let controlled: Vec<_> = run["results"].as_array().unwrap().iter().filter(|r| r["algorithm"] != "none").collect();
    let rows = sweep["rows"].as_array().unwrap();
    assert_eq!(rows.len(), controlled.len());
    assert_eq!(rows.len(), 2 * 14);
    let keys = ["algorithm", "delay_steps", "compensation", "predictor", "actual_delay_steps", "actual_delay_s"];
    let numbers = ["stiffness_scale", "spectral_radius", "stable", "kd_percent", "ku_percent", "criteria"];
    for (row, r) in rows.iter().zip(controlled) {
        for k in keys.iter().chain(&numbers) {
            assert_eq!(row[k], r[k], "{k}: {row} / {r}");
        }
        assert!((row["actual_delay_s"].as_f64().unwrap() - 0.0955).abs() < 1e-15, "{row}");
        assert!(row["actual_delay_steps"].is_null());
    }
    assert!(rows.iter().any(|r| r["stable"] == true), "POLC at 100 ms keeps 95.5 ms");
    let csv = String::from_utf8(mpolc(&["sweep", study.to_str().unwrap()]).stdout).unwrap();
    assert!(csv.starts_with("record,algorithm,delay_steps,delay_s,actual_delay_steps,actual_delay_s,stiffness_scale,"));
    // The criteria table names the true delay, which is no offset of whole steps.
    let table = String::from_utf8(mpolc(&["run", study.to_str().unwrap()]).stdout).unwrap();
    assert!(table.contains("K×1.05 C×1 95.5 ms") && !table.contains(" d+"), "{table}");
}
