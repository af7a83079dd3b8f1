//! CSV ingest on arbitrary bytes: `read_csv` must return `Ok` or a typed error, never panic.
//!
//! The first byte picks the column specs (by name, by index, out of range, with a time column
//! or a sample rate), so one corpus exercises every path of the header resolution; the rest
//! is the file.
#![no_main]

use angle_diag::ingest::{read_csv, ColumnSpec, IngestConfig, TimeBase};
use libfuzzer_sys::fuzz_target;

fn config(selector: u8) -> IngestConfig {
    let name = |s: &str| ColumnSpec::Name(s.into());
    let time = match selector & 3 {
        0 => TimeBase::Column(name("time_s")),
        1 => TimeBase::Column(ColumnSpec::Index(0)),
        2 => TimeBase::SampleRate(5000.0),
        _ => TimeBase::Missing,
    };
    let (accel, angle) = match (selector >> 2) & 3 {
        0 => (name("accel_y_m_s2"), name("shaft_angle_deg")),
        1 => (ColumnSpec::Index(1), ColumnSpec::Index(2)),
        2 => (ColumnSpec::Index(0), ColumnSpec::Index(1)),
        _ => (ColumnSpec::Index(usize::MAX), name("")),
    };
    IngestConfig {
        time,
        accel,
        angle,
        interval_tolerance: if selector & 16 == 0 { 0.5 } else { 0.0 },
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&selector, csv)) = data.split_first() else {
        return;
    };
    let _ = read_csv(csv, "fuzz.csv".as_ref(), &config(selector));
});
