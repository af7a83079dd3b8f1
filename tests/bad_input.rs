//! One test per bad-input case of docs/bad-input.md: the real binary exits with code 2, prints
//! one line that names the file, line or column and the fix, does not panic, and leaves no
//! output file behind.

use std::path::{Path, PathBuf};
use std::process::Command;

const FS: f64 = 5000.0;

/// A good row `i`: time, a noisy signal, and a shaft turning at 36°/s.
fn row(i: usize) -> String {
    format!(
        "{},{},{}",
        i as f64 / FS,
        (i as f64 * 1.3).sin(),
        i as f64 / FS * 36.0
    )
}

fn good_rows(n: usize) -> Vec<String> {
    (0..n).map(row).collect()
}

/// Writes a CSV with header `t,a,g` and the given rows into `dir`.
fn csv(dir: &Path, name: &str, rows: &[String]) -> PathBuf {
    let p = dir.join(name);
    let mut s = String::from("t,a,g\n");
    for r in rows {
        s += r;
        s.push('\n');
    }
    std::fs::write(&p, s).unwrap();
    p
}

const COLUMNS: [&str; 8] = [
    "--bearing",
    "paper",
    "--time-col",
    "t",
    "--accel-col",
    "a",
    "--angle-col",
    "g",
];

/// Runs `diagnose FILE args…` with `--png` and `--json` into a fresh directory; checks exit
/// code 2, one line on stderr, no panic, and that the directory stays empty. Returns stderr.
fn fails(file: &Path, args: &[&str]) -> String {
    let out = tempfile::tempdir().unwrap();
    let png = out.path().join("h.png");
    let json = out.path().join("r.json");
    let o = Command::new(env!("CARGO_BIN_EXE_angle-diag"))
        .arg("diagnose")
        .arg(file)
        .args(args)
        .arg("--png")
        .arg(&png)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(e.starts_with("angle-diag: error: "), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(
        std::fs::read_dir(out.path()).unwrap().count(),
        0,
        "left a file: {e}"
    );
    e
}

fn with_columns(extra: &[&'static str]) -> Vec<&'static str> {
    [&COLUMNS[..], extra].concat()
}

fn good_file(dir: &Path) -> PathBuf {
    csv(dir, "good.csv", &good_rows(20_000))
}

#[test]
fn missing_file() {
    let e = fails(Path::new("/no/such/rec.csv"), &COLUMNS);
    assert!(
        e.contains("/no/such/rec.csv: cannot read (check the path"),
        "{e}"
    );
    assert!(e.contains("No such file"), "{e}");
}

#[test]
fn empty_file() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("empty.csv");
    std::fs::write(&p, "").unwrap();
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("empty.csv: the file is empty; expected a header row"),
        "{e}"
    );
}

#[test]
fn header_only() {
    let d = tempfile::tempdir().unwrap();
    let p = csv(d.path(), "header.csv", &[]);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("header.csv: has a header row but no data rows"),
        "{e}"
    );
}

#[test]
fn binary_junk() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("junk.csv");
    let junk: Vec<u8> = (0..3000u32).map(|i| (i * 7919 % 251) as u8).collect();
    std::fs::write(&p, junk).unwrap();
    let e = fails(&p, &COLUMNS);
    assert!(e.contains("junk.csv: line 1: header field"), "{e}");
    assert!(e.contains("not text (binary data or invalid UTF-8)"), "{e}");
}

#[test]
fn invalid_utf8_in_a_cell() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("utf.csv");
    std::fs::write(&p, b"t,a,g\n0,1,2\n0.0002,\xff\xfe,2\n").unwrap();
    let e = fails(&p, &COLUMNS);
    assert!(e.contains("utf.csv: line 3, column 'a'"), "{e}");
    assert!(e.contains("not text"), "{e}");
}

#[test]
fn too_few_samples_for_the_filter() {
    let d = tempfile::tempdir().unwrap();
    let p = csv(d.path(), "short.csv", &good_rows(10));
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("short.csv: the recording has 10 samples; at least"),
        "{e}"
    );
    assert!(e.contains("--filter-order"), "{e}");
}

#[test]
fn output_path_that_cannot_be_written() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    let e = fails(&p, &with_columns(&["--band-png", "/no/such/dir/b.png"]));
    assert!(
        e.contains("/no/such/dir/b.png: cannot write: the directory /no/such/dir does not exist"),
        "{e}"
    );
    let dir = d.path().to_str().unwrap().to_string();
    let e = fails(&p, &[&COLUMNS[..], &["--band-png", &dir]].concat());
    assert!(e.contains("cannot write: it is a directory"), "{e}");
}

#[test]
fn unknown_column_name() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    let mut args = COLUMNS.to_vec();
    args[5] = "acc";
    let e = fails(&p, &args);
    assert!(
        e.contains("good.csv: no column named 'acc' for the acceleration; the header has: t, a, g"),
        "{e}"
    );
}

#[test]
fn column_index_out_of_range() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    let mut args = COLUMNS.to_vec();
    args[7] = "7";
    let e = fails(&p, &args);
    assert!(e.contains("good.csv: column index 7 for the shaft angle is out of range; the header has 3 columns"), "{e}");
}

#[test]
fn non_numeric_cell() {
    let d = tempfile::tempdir().unwrap();
    let mut rows = good_rows(100);
    rows[1] = "0.0002,oops,1".into();
    let p = csv(d.path(), "text.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("text.csv: line 3, column 'a': expected a finite number, found 'oops'"),
        "{e}"
    );
}

#[test]
fn nan_and_inf() {
    let d = tempfile::tempdir().unwrap();
    let mut rows = good_rows(100);
    rows[5] = "0.001,NaN,1".into();
    let p = csv(d.path(), "nan.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("nan.csv: line 7, column 'a': expected a finite number, found 'NaN'"),
        "{e}"
    );
    let mut rows = good_rows(100);
    rows[5] = "0.001,1,-inf".into();
    let p = csv(d.path(), "inf.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("inf.csv: line 7, column 'g': expected a finite number, found '-inf'"),
        "{e}"
    );
}

#[test]
fn ragged_rows() {
    let d = tempfile::tempdir().unwrap();
    let mut rows = good_rows(100);
    rows[5] = "0.001,1".into();
    let p = csv(d.path(), "ragged.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("ragged.csv: line 7: has 2 fields, the header has 3; every row needs"),
        "{e}"
    );
}

#[test]
fn thousands_separator_in_a_decimal_comma_file() {
    let d = tempfile::tempdir().unwrap();
    let mut rows: Vec<String> = good_rows(100)
        .iter()
        .map(|r| r.replace(',', ";").replace('.', ","))
        .collect();
    rows[5] = "0,001;1.234,5;1".into();
    let p = d.path().join("comma.csv");
    std::fs::write(&p, format!("t;a;g\n{}\n", rows.join("\n"))).unwrap();
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("comma.csv: line 7, column 'a': expected a finite number, found '1.234,5'"),
        "{e}"
    );
}

#[test]
fn duplicate_or_decreasing_time() {
    let d = tempfile::tempdir().unwrap();
    let mut rows = good_rows(100);
    rows[5] = rows[4].clone();
    let p = csv(d.path(), "dup.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains(
            "dup.csv: line 7: time 0.0008 s does not increase (previous 0.0008 s); sort the file"
        ),
        "{e}"
    );
    let mut rows = good_rows(100);
    rows[5] = "0.0001,0,0".into();
    let p = csv(d.path(), "back.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("back.csv: line 7: time 0.0001 s does not increase"),
        "{e}"
    );
}

#[test]
fn large_time_gap_is_reported_where_it_is() {
    let d = tempfile::tempdir().unwrap();
    let rows: Vec<String> = (0..20_000)
        .map(|i| row(if i < 3000 { i } else { i + 500 }))
        .collect();
    let p = csv(d.path(), "gap.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(e.contains("gap.csv: line 3002: a gap in time from 0.599800 s to 0.700000 s (about 500 missing samples"), "{e}");
    assert!(e.contains("split the file at the gap"), "{e}");
}

#[test]
fn irregular_sampling_beyond_the_tolerance() {
    let d = tempfile::tempdir().unwrap();
    let mut rows = good_rows(20_000);
    rows[3000] = format!("{},0,{}", 2999.3 / FS, 3000.0 / FS * 36.0);
    let p = csv(d.path(), "jitter.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains("jitter.csv: line 3002: sampling interval 6.000e-5 s"),
        "{e}"
    );
    assert!(
        e.contains("by more than 50%: the sampling is irregular"),
        "{e}"
    );
}

#[test]
fn no_time_column_and_no_sample_rate() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    let e = fails(
        &p,
        &["--bearing", "paper", "--accel-col", "a", "--angle-col", "g"],
    );
    assert!(
        e.contains(
            "good.csv: no time column and no sample rate; pass --time-col NAME or --sample-rate HZ"
        ),
        "{e}"
    );
}

#[test]
fn constant_angle_says_the_shaft_never_moved() {
    let d = tempfile::tempdir().unwrap();
    let rows: Vec<String> = (0..20_000)
        .map(|i| format!("{},{},12.5", i as f64 / FS, (i as f64 * 1.3).sin()))
        .collect();
    let p = csv(d.path(), "still.csv", &rows);
    let e = fails(&p, &COLUMNS);
    assert!(
        e.contains(
            "still.csv: the shaft angle never moves (range 0.000 degrees): the shaft stood still"
        ),
        "{e}"
    );
}

#[test]
fn volt_without_deg_per_volt() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    let e = fails(&p, &with_columns(&["--angle-unit", "volt"]));
    assert!(
        e.contains("deg-per-volt = (missing)") && e.contains("e.g. --deg-per-volt 36"),
        "{e}"
    );
}

#[test]
fn invalid_geometry() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    let cols = ["--time-col", "t", "--accel-col", "a", "--angle-col", "g"];
    let e = fails(
        &p,
        &[
            &[
                "--balls",
                "8",
                "--ball-diameter",
                "40",
                "--pitch-diameter",
                "34",
            ][..],
            &cols,
        ]
        .concat(),
    );
    assert!(
        e.contains("pitch diameter (34 mm) must be larger than the ball diameter (40 mm)"),
        "{e}"
    );
    let e = fails(
        &p,
        &[
            &[
                "--balls",
                "2",
                "--ball-diameter",
                "4",
                "--pitch-diameter",
                "34",
            ][..],
            &cols,
        ]
        .concat(),
    );
    assert!(
        e.contains("a bearing needs at least 3 rolling elements, got 2"),
        "{e}"
    );
}

#[test]
fn band_above_nyquist_or_inverted() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    let e = fails(&p, &with_columns(&["--band", "1000:3000"]));
    assert!(e.contains("good.csv: band 1000:3000 Hz is not usable at a sample rate of 5000 Hz; it needs 0 < LO < HI < 2500 Hz"), "{e}");
    let e = fails(&p, &with_columns(&["--band", "2000:1000"]));
    assert!(e.contains("band 2000:1000 Hz is not usable"), "{e}");
}

#[test]
fn bin_width_outside_the_range() {
    let d = tempfile::tempdir().unwrap();
    let p = good_file(d.path());
    for w in ["0.05", "20"] {
        let e = fails(&p, &with_columns(&["--bin-width", w]));
        assert!(
            e.contains(&format!(
                "bin width must be between 0.1 and 10 degrees, got {w}"
            )),
            "{e}"
        );
    }
}
