//! Differential: the CSV reader's fast path (hand-written splitter and number parser, the
//! line buffer's refills) against an independent reference (`src/ingest/reference.rs`: the
//! `csv` crate on every line plus `str::parse::<f64>`). For every input both must accept it
//! with bit-identical values, or reject it at the same line with the same fault (ragged, or
//! which column is not a number), or both reject the header. A time check the reader fails
//! must concern a line the reference read. See the reference's docs for where the two
//! legitimately differ (lines over 16 MiB, out of reach of `-max_len`).
//!
//! Layout: 1 selector byte (column specs, as in `ingest_csv`), 1 byte of rows per chunk
//! (1–256), 1 byte of bytes per read (1–255; 0 for the whole rest at once), then the CSV.
#![no_main]

use angle_diag::ingest::{ColumnSpec, CsvReader, IngestConfig, RawChunk, TimeBase};
use angle_diag::IngestError;
use libfuzzer_sys::fuzz_target;

#[path = "../../src/ingest/reference.rs"]
#[allow(dead_code)]
mod reference;

fn config(selector: u8) -> IngestConfig {
    let name = |s: &str| ColumnSpec::Name(s.into());
    let time = match selector & 3 {
        0 => TimeBase::Column(name("time_s")),
        1 => TimeBase::Column(ColumnSpec::Index(0)),
        2 => TimeBase::SampleRate(5000.0),
        _ => TimeBase::SampleRate(1.0),
    };
    let (accel, angle) = match (selector >> 2) & 7 {
        0 => (name("accel_y_m_s2"), name("shaft_angle_deg")),
        1 => (ColumnSpec::Index(1), ColumnSpec::Index(2)),
        2 => (ColumnSpec::Index(0), ColumnSpec::Index(1)),
        3 => (ColumnSpec::Index(2), ColumnSpec::Index(2)),
        4 => (ColumnSpec::Index(3), ColumnSpec::Index(1)),
        5 => (ColumnSpec::Index(0), ColumnSpec::Index(0)),
        6 => (ColumnSpec::Index(1), ColumnSpec::Index(0)),
        _ => (ColumnSpec::Index(usize::MAX), name("")),
    };
    IngestConfig {
        time,
        accel,
        angle,
        interval_tolerance: if selector & 32 == 0 { 0.5 } else { 10.0 },
    }
}

fuzz_target!(|data: &[u8]| {
    let [selector, rows, step, csv @ ..] = data else {
        return;
    };
    let rows = usize::from(*rows) + 1;
    let step = if *step == 0 {
        usize::MAX
    } else {
        usize::from(*step)
    };
    if let Err(m) = reference::check(csv, &config(*selector), step, rows) {
        panic!("{m}");
    }
});
