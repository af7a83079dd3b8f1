//! CSV ingest on arbitrary bytes: `read_csv` must return `Ok` or a typed error, never panic.
//!
//! The first byte picks the column specs (by name, by index, out of range, with a time column
//! or a sample rate), so one corpus exercises every path of the header resolution; the rest
//! is the file.
#![no_main]

use angle_diag::ingest::read_csv;
use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
mod common;


fuzz_target!(|data: &[u8]| {
    let Some((&selector, csv)) = data.split_first() else {
        return;
    };
    let _ = read_csv(csv, "fuzz.csv".as_ref(), &common::ingest_config(selector));
});
