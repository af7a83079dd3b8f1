//! Tests that run the real `angle-diag` executable.

use std::process::{Command, Output};

use crate::common::{bin, data, run, stderr, stdout};

const PAPER_COLUMNS: [&str; 8] = [
    "--bearing",
    "paper",
    "--time-col",
    "time_s",
    "--accel-col",
    "accel_y_m_s2",
    "--angle-col",
    "shaft_angle_deg",
];

fn diagnose(file: &str, extra: &[&str]) -> Output {
    let path = data(file);
    let mut args = vec!["diagnose", path.to_str().unwrap()];
    args.extend_from_slice(&PAPER_COLUMNS);
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn json_report_has_the_documented_schema() {
    let o = diagnose("outer_race_paper.csv", &["--json", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    assert_eq!(v["fault"], "outer_race");
    assert_eq!(v["schema_version"], 3);
    let a = &v["characteristic_angles_deg"];
    assert!((a["outer_race"].as_f64().unwrap() - 102.0).abs() < 0.01);
    assert!((a["inner_race"].as_f64().unwrap() - 80.53).abs() < 0.01);
    assert!((a["ball"].as_f64().unwrap() - 42.95).abs() < 0.01);
    assert_eq!(v["band_hz"].as_array().unwrap().len(), 2);
    assert_eq!(v["bin_width_deg"], 1.0);
    let range = v["angle_range_deg"].as_array().unwrap();
    assert!(range[0].as_f64().unwrap() < 1.0 && range[1].as_f64().unwrap() > 143.0);
    let groups = v["peak_groups"].as_array().unwrap();
    assert!(groups.len() >= 2);
    for g in groups {
        for key in ["angle_deg", "amplitude", "width_deg"] {
            assert!(g[key].is_number(), "{key} in {g}");
        }
    }
    // The paper's Fig. 17: groups 102° apart, entry to exit about 6.5°.
    let first = groups[0]["angle_deg"].as_f64().unwrap();
    let last = groups[groups.len() - 1]["angle_deg"].as_f64().unwrap();
    assert!((last - first - 102.0).abs() < 1.5, "{first} {last}");
    assert!((groups[0]["width_deg"].as_f64().unwrap() - 6.5).abs() < 1.5);
    let m = v["matches"].as_array().unwrap();
    assert!(!m.is_empty());
    for key in ["fault", "spacing_deg", "expected_deg", "error_deg", "score"] {
        assert!(!m[0][key].is_null(), "{key}");
    }
    assert!(v["explanation"].as_str().unwrap().contains("outer-race"));
    // Schema 2: confidences, score evidence, severity and the order spectrum.
    let c = v["confidence"].as_f64().unwrap();
    assert!(c > 0.5 && c <= 1.0, "{c}");
    for g in groups {
        let gc = g["confidence"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&gc), "{g}");
    }
    let best = &v["scores"][0];
    assert_eq!(best["fault"], "outer_race");
    let comb = &best["comb"];
    assert!(comb["groups"].as_array().unwrap().len() >= 2, "{comb}");
    assert!(
        (comb["spacing_deg"].as_f64().unwrap() - 102.0).abs() < 1.5,
        "{comb}"
    );
    assert_eq!(best["window_deg"].as_array().unwrap().len(), 2);
    let size = &v["severity"]["size"];
    assert_eq!(size["status"], "estimated", "{size}");
    // The paper's 0.05 rad spall on a 19 mm contact radius: about 0.95 mm of arc.
    assert!(
        (size["arc_mm"].as_f64().unwrap() - 0.95).abs() < 0.25,
        "{size}"
    );
    assert!(v["severity"]["hit_angles_deg"].as_array().unwrap().len() >= 2);
    // 144° strokes: far less than the revolutions an order spectrum needs.
    assert_eq!(v["order_spectrum"]["status"], "not_applicable");
    assert!(v["coverage_deg"].as_f64().unwrap() > 100.0);
    // Schema 3: the comb scan. Two groups are two teeth, too few to be significant: the
    // verdict comes from the groups.
    let scan = &v["comb_scan"];
    let faults = scan["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 3);
    for f in faults {
        for key in ["score", "spacing_deg", "p_value", "standardised"] {
            assert!(f[key].is_number(), "{key} in {f}");
        }
        assert!(f["teeth_deg"].is_array(), "{f}");
    }
    assert_eq!(scan["any_significant"], false);
    assert!(scan["decisive"].is_null());
    // No --band: the band was chosen automatically, around the 1.1 kHz resonance.
    assert_eq!(v["band_source"], "auto");
    let sel = &v["band_selection"];
    let chosen = sel["chosen_hz"].as_array().unwrap();
    let (lo, hi) = (chosen[0].as_f64().unwrap(), chosen[1].as_f64().unwrap());
    assert!(lo < 1100.0 && hi > 1100.0, "{lo}–{hi}");
    assert!(sel["rescored"].as_array().unwrap().len() >= 2);
    // With --band, there is no selection.
    let o = diagnose(
        "outer_race_paper.csv",
        &["--band", "800:1400", "--json", "-"],
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["band_source"], "user");
    assert!(v["band_selection"].is_null());
}

#[test]
fn text_report_png_and_json_file() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("hist.png");
    let json = dir.path().join("report.json");
    let o = diagnose(
        "inner_race_oscillating.csv",
        &[
            "--png",
            png.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in [
        "char. angles",
        "band",
        "peak groups",
        "spacings",
        "verdict: inner_race",
    ] {
        assert!(text.contains(needle), "missing {needle} in\n{text}");
    }
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let reader = decoder.read_info().unwrap();
    assert_eq!((reader.info().width, reader.info().height), (1200, 600));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["fault"], "inner_race");
    // Nothing but the two outputs is left in the directory (no temporary files).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn each_bundled_recording_gets_its_verdict() {
    for (file, verdict) in [
        ("ball_oscillating.csv", "ball"),
        ("healthy_oscillating.csv", "none"),
        ("outer_race_short_stroke.csv", "unidentified"),
    ] {
        let o = diagnose(file, &["--json", "-"]);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["fault"], verdict, "{file}");
    }
}

#[test]
fn wrapped_encoder_and_potentiometer_volts_with_negative_offset() {
    let path = data("outer_race_oneway_encoder.csv");
    let o = run(&[
        "diagnose",
        path.to_str().unwrap(),
        "--bearing",
        "paper",
        "--time-col",
        "0",
        "--accel-col",
        "1",
        "--angle-col",
        "encoder_deg",
        "--json",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fault"], "outer_race");
    assert!(v["motion"]["wraps"].as_u64().unwrap() >= 5);

    let path = data("inner_race_pot_volts.csv");
    let o = run(&[
        "diagnose",
        path.to_str().unwrap(),
        "--balls",
        "8",
        "--ball-diameter",
        "4",
        "--pitch-diameter",
        "34",
        "--sample-rate",
        "5000",
        "--accel-col",
        "accel_y_m_s2",
        "--angle-col",
        "pot_v",
        "--angle-unit",
        "volt",
        "--deg-per-volt",
        "36",
        "--angle-offset=-170",
        "--json",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fault"], "inner_race");
    // The sine stroke spans ±150° around 0 once calibrated.
    let r = v["angle_range_deg"].as_array().unwrap();
    assert!((r[0].as_f64().unwrap() + 150.0).abs() < 2.0, "{r:?}");
}

#[test]
fn standard_input_is_read_with_a_dash() {
    let csv = std::fs::read(data("outer_race_paper.csv")).unwrap();
    let mut child = bin()
        .args(["diagnose", "-"])
        .args(PAPER_COLUMNS)
        .args(["--json", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child.stdin.take().unwrap().write_all(&csv).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fault"], "outer_race");
}

/// The paper's recording as a European logger writes it (semicolons, decimal commas), as a
/// tab-separated export, and with a units row under the header: the same diagnosis as the
/// comma file, field for field.
#[test]
fn logger_dialects_and_units_rows_get_the_diagnosis_of_the_comma_file() {
    let text = std::fs::read_to_string(data("outer_race_paper.csv")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let report = |path: &std::path::Path| {
        let mut args = vec!["diagnose", path.to_str().unwrap()];
        args.extend_from_slice(&PAPER_COLUMNS);
        args.extend_from_slice(&["--json", "-"]);
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v.as_object_mut().unwrap().remove("file");
        v
    };
    let want = report(&data("outer_race_paper.csv"));
    assert_eq!(want["fault"], "outer_race");
    let with_units = text.replacen('\n', "\ns,m/s²,°\n", 1);
    for (name, converted) in [
        ("semicolon.csv", text.replace(',', ";").replace('.', ",")),
        ("tab.csv", text.replace(',', "\t")),
        ("units.csv", with_units),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, converted).unwrap();
        assert_eq!(report(&p), want, "{name}");
    }
    // `--verbose` says how the file was read.
    for (name, says) in [
        (
            "semicolon.csv",
            "; read as semicolon-separated, decimal commas",
        ),
        ("units.csv", "line 2 skipped as the units row: s, m/s², °"),
    ] {
        let p = dir.path().join(name);
        let mut args = vec!["-v", "diagnose", p.to_str().unwrap()];
        args.extend_from_slice(&PAPER_COLUMNS);
        let e = stderr(&run(&args));
        assert!(e.contains(says), "{name}: {e}");
    }
}

#[test]
fn exit_codes() {
    // Default: 0 whatever the verdict.
    assert_eq!(diagnose("outer_race_paper.csv", &[]).status.code(), Some(0));
    // --fail-on-fault: 1 for a fault, 0 for a healthy bearing.
    let o = diagnose("outer_race_paper.csv", &["--fail-on-fault"]);
    assert_eq!(o.status.code(), Some(1));
    let o = diagnose("healthy_oscillating.csv", &["--fail-on-fault"]);
    assert_eq!(o.status.code(), Some(0));
    // Usage errors and bad input: 2.
    assert_eq!(run(&["diagnose"]).status.code(), Some(2));
    assert_eq!(run(&["frobnicate"]).status.code(), Some(2));
}

/// Runs a diagnosis that must fail with exit code 2, with `--png` pointing into a fresh
/// directory; returns stderr and checks that nothing was written.
fn fails(args: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("out.png");
    let o = run(&[args, &["--png", png.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "{args:?} left a file"
    );
    let e = stderr(&o);
    assert!(
        e.starts_with("angle-diag: error:") || e.contains("error:"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn bad_input_gets_a_clear_error_and_leaves_nothing() {
    let good = data("outer_race_paper.csv");
    let good = good.to_str().unwrap();
    let base = |extra: &[&'static str]| -> Vec<String> {
        let mut v: Vec<String> = vec!["diagnose".into(), good.into()];
        v.extend(PAPER_COLUMNS.iter().map(|s| s.to_string()));
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let call = |v: Vec<String>| fails(&v.iter().map(String::as_str).collect::<Vec<_>>());

    let e = fails(&[
        "diagnose",
        "/no/such/file.csv",
        "--bearing",
        "paper",
        "--sample-rate",
        "1000",
        "--accel-col",
        "0",
        "--angle-col",
        "1",
    ]);
    assert!(
        e.contains("/no/such/file.csv") && e.contains("cannot read"),
        "{e}"
    );

    let mut v = base(&[]);
    v[7] = "acc".into(); // --accel-col acc
    let e = call(v);
    assert!(
        e.contains("no column named 'acc'") && e.contains("accel_y_m_s2"),
        "{e}"
    );

    let e = call(base(&["--band", "100:40000"]));
    assert!(e.contains("Nyquist"), "{e}");
    let e = call(base(&["--band", "5000:100"]));
    assert!(e.contains("band"), "{e}");
    let e = call(base(&["--bin-width", "20"]));
    assert!(e.contains("bin width"), "{e}");
    let e = call(base(&["--angle-unit", "volt"]));
    assert!(e.contains("deg-per-volt"), "{e}");

    let e = fails(&[
        "diagnose",
        good,
        "--balls",
        "8",
        "--ball-diameter",
        "40",
        "--pitch-diameter",
        "34",
        "--time-col",
        "time_s",
        "--accel-col",
        "1",
        "--angle-col",
        "2",
    ]);
    assert!(e.contains("pitch diameter"), "{e}");
    let e = fails(&[
        "diagnose",
        good,
        "--bearing",
        "nosuch",
        "--time-col",
        "0",
        "--accel-col",
        "1",
        "--angle-col",
        "2",
    ]);
    assert!(e.contains("unknown bearing"), "{e}");

    // A malformed file: a non-numeric cell, named by line and column.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        "time_s,accel_y_m_s2,shaft_angle_deg\n0,1,2\n0.001,oops,2\n",
    )
    .unwrap();
    let e = fails(&[
        "diagnose",
        bad.to_str().unwrap(),
        "--bearing",
        "paper",
        "--time-col",
        "time_s",
        "--accel-col",
        "accel_y_m_s2",
        "--angle-col",
        "shaft_angle_deg",
    ]);
    assert!(
        e.contains("line 3") && e.contains("accel_y_m_s2") && e.contains("oops"),
        "{e}"
    );

    // A shaft that never moves.
    let still = dir.path().join("still.csv");
    let mut s = String::from("t,a,g\n");
    for i in 0..5000 {
        s += &format!("{},{},{}\n", i as f64 / 5000.0, (i % 7) as f64 - 3.0, 12.0);
    }
    std::fs::write(&still, s).unwrap();
    let e = fails(&[
        "diagnose",
        still.to_str().unwrap(),
        "--bearing",
        "paper",
        "--time-col",
        "t",
        "--accel-col",
        "a",
        "--angle-col",
        "g",
    ]);
    assert!(e.contains("never moves"), "{e}");
}

#[test]
fn angles_command_text_and_json() {
    let o = run(&[
        "angles",
        "--balls",
        "8",
        "--ball-diameter",
        "4",
        "--pitch-diameter",
        "34",
        "--contact-angle",
        "0",
    ]);
    assert!(o.status.success());
    let t = stdout(&o);
    assert!(
        t.contains("102.00") && t.contains("80.53") && t.contains("42.95"),
        "{t}"
    );
    let o = run(&[
        "angles",
        "--bearing",
        "cwru-de",
        "--speed-rpm",
        "1797",
        "--json",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let bpfo_hz = v["frequencies_hz"]["bpfo"].as_f64().unwrap();
    // CWRU: BPFO = 3.5848 × shaft speed.
    assert!((bpfo_hz - 3.5848 * 1797.0 / 60.0).abs() < 0.2, "{bpfo_hz}");
    let o = run(&["angles", "--bearing", "SKF 6205-2RS"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["angles"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--bearing"));
}

#[test]
fn bearings_lists_the_catalogue_with_sources() {
    let o = run(&["bearings"]);
    assert!(o.status.success());
    let t = stdout(&o);
    for name in ["paper", "6205", "6312", "cwru-de"] {
        assert!(t.lines().any(|l| l.starts_with(name)), "{name} missing");
    }
    assert!(t.contains("published:") && t.contains("ESTIMATED:"));
}

#[test]
fn synth_writes_a_recording_that_diagnose_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.csv");
    let o = run(&[
        "synth",
        "--fault",
        "outer_race",
        "--profile",
        "trapezoid:6:4:1",
        "--duration",
        "10",
        "--sample-rate",
        "5000",
        "--resonance",
        "1500",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("rec.impacts.csv").exists());
    let o = run(&[
        "diagnose",
        out.to_str().unwrap(),
        "--bearing",
        "paper",
        "--time-col",
        "time_s",
        "--accel-col",
        "accel_y_m_s2",
        "--angle-col",
        "shaft_angle_deg",
        "--json",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fault"], "outer_race");
}

#[test]
fn contact_angle_uncertainty_widens_the_windows_and_is_checked() {
    let window = |extra: &[&str]| -> [f64; 2] {
        let o = diagnose(
            "outer_race_paper.csv",
            &[&["--band", "800:1400", "--json", "-"], extra].concat(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let s = v["scores"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["fault"] == "outer_race")
            .unwrap()
            .clone();
        [
            s["window_deg"][0].as_f64().unwrap(),
            s["window_deg"][1].as_f64().unwrap(),
        ]
    };
    let known = window(&[]);
    let loose = window(&["--contact-angle-uncertainty", "20"]);
    // ψ = 0 ± 20°: cos ψ down to 0.94 shortens the outer-race angle.
    assert!(
        loose[0] < known[0] - 0.3 && loose[1] >= known[1] - 1e-9,
        "{known:?} {loose:?}"
    );
    let path = data("outer_race_paper.csv");
    let mut args = vec!["diagnose", path.to_str().unwrap()];
    args.extend_from_slice(&PAPER_COLUMNS);
    args.extend_from_slice(&["--contact-angle-uncertainty", "90"]);
    let e = fails(&args);
    assert!(e.contains("--contact-angle-uncertainty"), "{e}");
}

/// A named pipe (like a device such as `/dev/null`) is written directly: renaming a temporary
/// over it would replace it with a regular file.
#[cfg(unix)]
#[test]
fn a_pipe_output_stays_a_pipe() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("report.json");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("mkfifo is not available; skipped");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let o = diagnose(
        "outer_race_paper.csv",
        &["--json", fifo.to_str().unwrap(), "--band", "1000:1400"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let kind = std::fs::metadata(&fifo).unwrap().file_type();
    assert!(kind.is_fifo(), "the pipe was replaced by a regular file");
    let text = reader.join().unwrap();
    assert!(text.contains("\"schema_version\""), "{text}");
}
