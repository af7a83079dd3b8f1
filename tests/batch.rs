//! `angle-diag batch` and the usability flags, through the real executable.

use std::path::Path;

use crate::common::{bin, data, run, stderr};

/// A fresh folder holding copies of the named testdata recordings.
fn folder_with(files: &[&str]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for f in files {
        std::fs::copy(data(f), dir.path().join(f)).unwrap();
    }
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

const COLUMNS: [&str; 6] = [
    "--time-col",
    "time_s",
    "--accel-col",
    "accel_y_m_s2",
    "--angle-col",
    "shaft_angle_deg",
];

/// A fixed band keeps the tests fast (no band search); the band suits every bundled file.
const BAND: [&str; 2] = ["--band", "1000:2000"];

fn lines(p: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn batch_writes_the_diagnose_json_per_file_and_a_summary_and_skips_a_bad_file() {
    let dir = folder_with(&["healthy_oscillating.csv", "outer_race_short_stroke.csv"]);
    std::fs::write(
        dir.path().join("broken.csv"),
        "time_s,accel_y_m_s2,shaft_angle_deg\n0,1,2\n0.001,oops,2\n",
    )
    .unwrap();
    let out = tempfile::tempdir().unwrap();
    let (jsonl, summary) = (out.path().join("r.jsonl"), out.path().join("s.csv"));
    let mut args = vec!["batch", s(dir.path()), "--bearing", "paper", "--jobs", "2"];
    args.extend(COLUMNS);
    args.extend(BAND);
    args.extend(["--jsonl", s(&jsonl), "--summary", s(&summary)]);
    let o = run(&args);
    // One file failed: exit 3, one stderr line naming it; the others were diagnosed.
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    let skipped: Vec<&str> = err.lines().filter(|l| l.contains("skipped")).collect();
    assert_eq!(skipped.len(), 1, "{err}");
    assert!(
        skipped[0].contains("broken.csv")
            && skipped[0].contains("line 3")
            && skipped[0].contains("oops"),
        "{err}"
    );
    assert!(o.stdout.is_empty(), "JSON lines went to --jsonl");

    // Input order (sorted folder listing), whatever the jobs.
    let v = lines(&jsonl);
    let names: Vec<&str> = v.iter().map(|x| x["file"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 3);
    assert!(
        names[0].ends_with("broken.csv")
            && names[1].ends_with("healthy_oscillating.csv")
            && names[2].ends_with("outer_race_short_stroke.csv"),
        "{names:?}"
    );
    assert!(v[0]["error"].as_str().unwrap().contains("oops"));
    assert_eq!(v[1]["fault"], "none");
    assert_eq!(v[2]["fault"], "unidentified");

    // Each line is exactly the object `diagnose --json` writes for that file.
    let file = dir.path().join("outer_race_short_stroke.csv");
    let mut args = vec!["diagnose", s(&file), "--bearing", "paper", "--json", "-"];
    args.extend(COLUMNS);
    args.extend(BAND);
    let d = run(&args);
    assert!(d.status.success(), "{}", stderr(&d));
    let single: serde_json::Value = serde_json::from_slice(&d.stdout).unwrap();
    assert_eq!(v[2], single);

    // The summary: a header and one row per file, the bad one marked.
    let text = std::fs::read_to_string(&summary).unwrap();
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = rdr.headers().unwrap().iter().map(str::to_string).collect();
    for col in [
        "file",
        "verdict",
        "confidence",
        "band_lo_hz",
        "band_hi_hz",
        "groups",
        "error",
    ] {
        assert!(header.iter().any(|h| h == col), "{col} in {header:?}");
    }
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = rdr.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 3);
    assert_eq!(&rows[0][col("verdict")], "error");
    assert!(rows[0][col("error")].contains("oops"));
    assert_eq!(&rows[1][col("verdict")], "none");
    assert_eq!(&rows[2][col("verdict")], "unidentified");
    assert_eq!(&rows[2][col("band_lo_hz")], "1000.0");
    assert_eq!(&rows[2][col("band_hi_hz")], "2000.0");
    assert_eq!(
        rows[2][col("groups")].parse::<usize>().unwrap(),
        v[2]["peak_groups"].as_array().unwrap().len()
    );
    // The verdict's confidence, as the JSON report gives it.
    let confidence = v[2]["confidence"].as_f64().unwrap();
    assert!((rows[2][col("confidence")].parse::<f64>().unwrap() - confidence).abs() < 1e-3);
    // Written atomically: no temporary files left beside the outputs.
    assert_eq!(files_in(out.path()), ["r.jsonl", "s.csv"]);
}

#[test]
fn batch_output_does_not_depend_on_the_number_of_jobs() {
    let dir = folder_with(&[
        "healthy_oscillating.csv",
        "outer_race_short_stroke.csv",
        "ball_oscillating.csv",
    ]);
    let pattern = format!("{}/*.csv", s(dir.path()));
    let go = |jobs: &str| {
        let mut args = vec![
            "batch",
            &pattern,
            "--bearing",
            "paper",
            "--jobs",
            jobs,
            "--quiet",
        ];
        args.extend(COLUMNS);
        args.extend(BAND);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        // --quiet: nothing on stderr when all went well.
        assert!(o.stderr.is_empty(), "{}", stderr(&o));
        o.stdout
    };
    let one = go("1");
    assert_eq!(String::from_utf8_lossy(&one).lines().count(), 3);
    assert_eq!(one, go("3"));
}

#[test]
fn sidecar_and_mapping_file_give_each_recording_its_settings() {
    // The potentiometer file (volts, no time column) is set up by its sidecar; the encoder
    // file by a mapping entry; the flags give the bearing only.
    let dir = folder_with(&["inner_race_pot_volts.csv", "outer_race_oneway_encoder.csv"]);
    std::fs::write(
        dir.path().join("inner_race_pot_volts.toml"),
        "# written by the logger\nsample_rate_hz = 5000\naccel_col = \"accel_y_m_s2\"\n\
         angle_col = \"pot_v\"\nangle_unit = \"volt\"\ndeg_per_volt = 36\nangle_offset_deg = -170\n",
    )
    .unwrap();
    let map = dir.path().join("loggers.toml");
    std::fs::write(
        &map,
        "[[recording]]\nglob = \"*.csv\"\ntime_col = \"time_s\"\naccel_col = \"accel_y_m_s2\"\n\
         angle_col = \"wrong\"\n\n[[recording]]\nglob = \"*encoder*.csv\"\nangle_col = \"encoder_deg\"\n",
    )
    .unwrap();
    let o = run(&[
        "batch",
        s(dir.path()),
        "--bearing",
        "paper",
        "--config",
        s(&map),
        "--band",
        "1000:2000",
        "--verbose",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(v[0]["fault"], "inner_race", "{}", v[0]["explanation"]);
    // The sidecar's calibration was applied: the sine stroke spans ±150° around 0.
    let r = v[0]["angle_range_deg"].as_array().unwrap();
    assert!((r[0].as_f64().unwrap() + 150.0).abs() < 2.0, "{r:?}");
    assert_eq!(v[0]["sample_rate_hz"], 5000.0);
    assert_eq!(v[1]["fault"], "outer_race", "{}", v[1]["explanation"]);
    // --verbose says where each file's settings came from.
    let e = stderr(&o);
    assert!(
        e.contains("sidecar") && e.contains("inner_race_pot_volts.toml"),
        "{e}"
    );
    assert!(e.contains("--config '*encoder*.csv'"), "{e}");
    assert!(e.contains("2 recordings") && e.contains("0 failed"), "{e}");
}

#[test]
fn bad_settings_are_reported_with_file_and_key() {
    let dir = folder_with(&["outer_race_short_stroke.csv", "healthy_oscillating.csv"]);
    // A bad sidecar fails its own recording only.
    std::fs::write(
        dir.path().join("healthy_oscillating.csv.toml"),
        "angle_unit = \"degrees\"\n",
    )
    .unwrap();
    let mut args = vec!["batch", s(dir.path()), "--bearing", "paper"];
    args.extend(COLUMNS);
    args.extend(BAND);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("healthy_oscillating.csv.toml")
            && e.contains("key `angle_unit`")
            && e.contains("`deg`"),
        "{e}"
    );
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 2);

    // A bad mapping file stops the run before any work, with exit code 2.
    let map = dir.path().join("m.toml");
    std::fs::write(
        &map,
        "[[recording]]\nglob = \"*.csv\"\nband_hz = [5000, 800]\n",
    )
    .unwrap();
    let out = dir.path().join("never.jsonl");
    let o = run(&[
        "batch",
        s(dir.path()),
        "--config",
        s(&map),
        "--jsonl",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("m.toml") && e.contains("key `band_hz`") && e.contains("LO < HI"),
        "{e}"
    );
    assert!(!out.exists());

    // No bearing anywhere: each file says what to give.
    let o = run(&[
        "batch",
        s(&dir.path().join("outer_race_short_stroke.csv")),
        "--accel-col",
        "1",
        "--angle-col",
        "2",
        "--sample-rate",
        "5000",
    ]);
    assert_eq!(o.status.code(), Some(3));
    assert!(
        stderr(&o).contains("no bearing: give --bearing"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn batch_exit_codes() {
    let dir = folder_with(&["healthy_oscillating.csv", "outer_race_short_stroke.csv"]);
    let healthy = dir.path().join("healthy_oscillating.csv");
    let base = |extra: &[&str]| {
        let mut args = vec!["batch", "--bearing", "paper", "--quiet"];
        args.extend(COLUMNS);
        args.extend(BAND);
        args.extend(extra);
        run(&args).status.code()
    };
    // All diagnosed: 0 whatever the verdicts; 1 with --fail-on-fault when a fault is found.
    assert_eq!(base(&[s(dir.path())]), Some(0));
    assert_eq!(base(&[s(dir.path()), "--fail-on-fault"]), Some(1));
    assert_eq!(base(&[s(&healthy), "--fail-on-fault"]), Some(0));
    // A missing file is a failed recording (3), and wins over a fault.
    assert_eq!(
        base(&[s(dir.path()), "/no/such.csv", "--fail-on-fault"]),
        Some(3)
    );
    // Nothing to do, or an output that cannot be written: 2, before any work.
    let empty = tempfile::tempdir().unwrap();
    assert_eq!(base(&[s(empty.path())]), Some(2));
    assert_eq!(
        base(&[s(dir.path()), "--summary", "/no/such/dir/s.csv"]),
        Some(2)
    );
    assert_eq!(
        files_in(dir.path()),
        ["healthy_oscillating.csv", "outer_race_short_stroke.csv"]
    );
}

#[test]
fn every_command_has_examples_and_the_exit_codes_are_in_the_help() {
    let top = run(&["--help"]);
    let t = String::from_utf8_lossy(&top.stdout);
    assert!(
        t.contains("Exit codes") && t.contains("--fail-on-fault") && t.contains("3  batch"),
        "{t}"
    );
    assert!(t.contains("--quiet") && t.contains("--verbose"), "{t}");
    for cmd in [
        "diagnose", "batch", "angles", "bearings", "synth", "simulate",
    ] {
        let o = run(&[cmd, "--help"]);
        assert!(o.status.success(), "{cmd}");
        let h = String::from_utf8_lossy(&o.stdout);
        assert!(
            h.contains("Examples:") && h.contains(&format!("angle-diag {cmd}")),
            "{cmd}: {h}"
        );
    }
    let h = String::from_utf8_lossy(&run(&["batch", "--help"]).stdout).into_owned();
    assert!(h.contains("Exit codes") && h.contains("sidecar"), "{h}");
}

#[test]
fn piped_stderr_gets_no_progress_bar_and_verbose_adds_timings() {
    let file = data("outer_race_short_stroke.csv");
    let mut args = vec!["diagnose", s(&file), "--bearing", "paper", "--json", "-"];
    args.extend(COLUMNS);
    args.extend(BAND);
    let o = run(&args);
    assert!(o.status.success());
    // Piped: no bar, no carriage returns or escape codes, nothing at all on stderr.
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    args.push("--verbose");
    let o = run(&args);
    let e = stderr(&o);
    assert!(
        e.contains("read and diagnosed 50000 samples in") && e.contains("MB/s"),
        "{e}"
    );
    assert!(!e.contains('\r') && !e.contains('\u{1b}'), "{e:?}");
    // --quiet and --verbose together make no sense.
    args.push("--quiet");
    assert_eq!(run(&args).status.code(), Some(2));
}

#[test]
fn mapping_file_can_come_from_standard_input() {
    use std::io::Write;
    let dir = folder_with(&["outer_race_short_stroke.csv"]);
    let mut child = bin()
        .args([
            "batch",
            s(dir.path()),
            "--bearing",
            "paper",
            "--config",
            "-",
        ])
        .args(BAND)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"[[recording]]\nglob = \"*\"\ntime_col = 0\naccel_col = 1\nangle_col = 2\n")
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fault"], "unidentified");
}

// `diagnose` resolves a recording's settings exactly as `batch` does: flags < matching
// --config entries < the sidecar.

/// Runs `angle-diag diagnose FILE ARGS --json -`; returns the exit code, the report without
/// its `file` field (which names the path) and stderr.
fn diagnose_json(file: &Path, args: &[&str]) -> (Option<i32>, serde_json::Value, String) {
    let o = run(&[&["diagnose", s(file), "--json", "-"], args].concat());
    let mut v: serde_json::Value = if o.status.success() {
        serde_json::from_slice(&o.stdout).expect("stdout is JSON")
    } else {
        serde_json::Value::Null
    };
    if let Some(m) = v.as_object_mut() {
        m.remove("file");
    }
    (o.status.code(), v, stderr(&o))
}

/// The potentiometer recording with its acceleration column renamed `vib`, in a fresh folder.
fn pot_file_with_vib_column() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(data("inner_race_pot_volts.csv")).unwrap();
    let (header, rest) = text.split_once('\n').unwrap();
    assert_eq!(header, "accel_y_m_s2,pot_v");
    let file = dir.path().join("pot.csv");
    std::fs::write(&file, format!("vib,pot_v\n{rest}")).unwrap();
    (dir, file)
}

const POT_FLAGS: [&str; 12] = [
    "--bearing",
    "paper",
    "--sample-rate",
    "5000",
    "--angle-col",
    "pot_v",
    "--angle-unit",
    "volt",
    "--deg-per-volt",
    "36",
    "--band",
    "1000:2000",
];

#[test]
fn diagnose_takes_columns_and_calibration_from_the_sidecar_over_the_flags() {
    let (dir, file) = pot_file_with_vib_column();
    // With the flags alone, the fleet's column name is not in this file.
    let fleet = [
        &POT_FLAGS[..],
        &["--accel-col", "accel_y_m_s2", "--angle-offset=-100"],
    ]
    .concat();
    let (code, _, e) = diagnose_json(&file, &fleet);
    assert_eq!(code, Some(2), "{e}");
    assert!(e.contains("accel_y_m_s2"), "{e}");
    // Everything on the command line: the reference diagnosis.
    let (code, want, e) = diagnose_json(
        &file,
        &[
            &POT_FLAGS[..],
            &["--accel-col", "vib", "--angle-offset=-170"],
        ]
        .concat(),
    );
    assert_eq!(code, Some(0), "{e}");
    assert_eq!(want["fault"], "inner_race", "{}", want["explanation"]);
    // The sidecar names the column and corrects the offset: it wins over both flags, and the
    // report is the one the flags give.
    std::fs::write(
        dir.path().join("pot.csv.toml"),
        "accel_col = \"vib\"\nangle_offset_deg = -170\n",
    )
    .unwrap();
    let (code, got, e) = diagnose_json(&file, &[&fleet[..], &["--verbose"]].concat());
    assert_eq!(code, Some(0), "{e}");
    assert_eq!(got, want);
    // The calibration is the sidecar's: the sine stroke spans ±150° around 0, not -80..220.
    let r = got["angle_range_deg"].as_array().unwrap();
    assert!((r[0].as_f64().unwrap() + 150.0).abs() < 2.0, "{r:?}");
    assert!(
        e.contains("settings: flags < sidecar") && e.contains("pot.csv.toml"),
        "{e}"
    );
}

#[test]
fn diagnose_applies_the_matching_config_entries() {
    let dir = folder_with(&["outer_race_short_stroke.csv"]);
    let file = dir.path().join("outer_race_short_stroke.csv");
    let map = dir.path().join("loggers.toml");
    std::fs::write(
        &map,
        "[[recording]]\nglob = \"*.csv\"\ntime_col = \"time_s\"\naccel_col = \"accel_y_m_s2\"\n\
         angle_col = \"wrong\"\n\n[[recording]]\nglob = \"*stroke*.csv\"\n\
         angle_col = \"shaft_angle_deg\"\n\n[[recording]]\nglob = \"other*.csv\"\n\
         accel_col = \"nowhere\"\n",
    )
    .unwrap();
    let (code, want, e) = diagnose_json(
        &file,
        &[&["--bearing", "paper"][..], &COLUMNS, &BAND].concat(),
    );
    assert_eq!(code, Some(0), "{e}");
    // One group of hits: a fault, whose type a stroke this short cannot isolate.
    assert_eq!(want["fault"], "unidentified", "{}", want["explanation"]);
    let (code, got, e) = diagnose_json(
        &file,
        &[
            &["--bearing", "paper", "--config", s(&map), "--verbose"][..],
            &BAND,
        ]
        .concat(),
    );
    assert_eq!(code, Some(0), "{e}");
    assert_eq!(got, want);
    // Both matching entries applied, in file order; the third does not match.
    assert!(
        e.contains("settings: flags < --config '*.csv' < --config '*stroke*.csv'\n"),
        "{e}"
    );
    // Without the mapping file, the columns are missing, and the message says where to give
    // them.
    let (code, _, e) = diagnose_json(&file, &["--bearing", "paper"]);
    assert_eq!(code, Some(2));
    assert!(
        e.contains("no acceleration column: give --accel-col, or `accel_col` in a --config"),
        "{e}"
    );
}

#[test]
fn diagnose_with_a_bad_sidecar_fails_with_file_line_and_key_and_writes_nothing() {
    let dir = folder_with(&["outer_race_short_stroke.csv"]);
    let file = dir.path().join("outer_race_short_stroke.csv");
    let sidecar = dir.path().join("outer_race_short_stroke.toml");
    std::fs::write(
        &sidecar,
        "accel_col = \"accel_y_m_s2\"\nangle_unit = \"degrees\"\n",
    )
    .unwrap();
    let out = tempfile::tempdir().unwrap();
    let (json, png) = (out.path().join("r.json"), out.path().join("h.png"));
    let o = run(&[
        &[
            "diagnose",
            s(&file),
            "--bearing",
            "paper",
            "--json",
            s(&json),
            "--png",
            s(&png),
        ][..],
        &COLUMNS,
        &BAND,
    ]
    .concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(
        e.starts_with("angle-diag: error: ")
            && e.contains(s(&sidecar))
            && e.contains("line 2, key `angle_unit`")
            && e.contains("`deg`, `rad`, `volt`"),
        "{e}"
    );
    assert!(o.stdout.is_empty());
    assert_eq!(files_in(out.path()), Vec::<String>::new());
    // A band fixed by the sidecar leaves no band search for --band-png to draw: refused
    // before the work, as clap refuses --band with --band-png.
    std::fs::write(&sidecar, "band_hz = [1000, 2000]\n").unwrap();
    let band_png = out.path().join("band.png");
    let o = run(&[
        &[
            "diagnose",
            s(&file),
            "--bearing",
            "paper",
            "--band-png",
            s(&band_png),
        ][..],
        &COLUMNS,
    ]
    .concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--band-png: the band is fixed (settings: flags < sidecar"),
        "{}",
        stderr(&o)
    );
    assert_eq!(files_in(out.path()), Vec::<String>::new());
}

#[test]
fn diagnose_of_standard_input_ignores_sidecars_and_config_entries() {
    use std::io::Write;
    // In the working folder: a would-be sidecar of `-` that is not even valid, and a mapping
    // entry matching every name with a wrong column. Neither may apply to standard input.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("-.toml"), "angle_unit = \"degrees\"\n").unwrap();
    std::fs::write(dir.path().join("-.csv.toml"), "accel_col = \"nowhere\"\n").unwrap();
    let map = dir.path().join("m.toml");
    std::fs::write(
        &map,
        "[[recording]]\nglob = \"*\"\naccel_col = \"nowhere\"\n",
    )
    .unwrap();
    let csv = std::fs::read(data("outer_race_short_stroke.csv")).unwrap();
    let mut child = bin()
        .current_dir(dir.path())
        .args([
            "diagnose",
            "-",
            "--bearing",
            "paper",
            "--json",
            "-",
            "--verbose",
        ])
        .args(["--config", "m.toml"])
        .args(COLUMNS)
        .args(BAND)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&csv).unwrap();
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v.as_object_mut().unwrap().remove("file");
    let file = data("outer_race_short_stroke.csv");
    let (_, want, _) = diagnose_json(
        &file,
        &[&["--bearing", "paper"][..], &COLUMNS, &BAND].concat(),
    );
    assert_eq!(v, want, "standard input gets the flags' diagnosis");
    assert!(
        e.contains("-: settings: flags (standard input has no sidecar"),
        "{e}"
    );
    // The recording and the mapping file cannot both come from standard input.
    let o = run(&[
        &["diagnose", "-", "--bearing", "paper", "--config", "-"][..],
        &COLUMNS,
    ]
    .concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--config -: standard input already holds"),
        "{}",
        stderr(&o)
    );
}
