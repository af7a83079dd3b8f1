//! The whole pipeline on a parsed recording: `diagnose` must return `Ok` or a typed error on
//! any recording ingest can produce, never panic.
//!
//! Layout of the input: 4 setting bytes (sample rate, band choice, bin width, statistic and
//! amplitude), then samples of 4 bytes each: an i16 acceleration and an i16 angle *step* in
//! thousandths of a degree, so the shaft moves, dwells and reverses the way the fuzzer likes.
#![no_main]

use angle_diag::diagnose::diagnose;
use angle_diag::Recording;
use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
mod common;

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (head, body) = data.split_at(4);
    let (sample_rate_hz, cfg) = common::diagnose_settings(&[head[0], head[1], head[2], head[3]]);
    let (accel, shaft_angle_deg) = common::decode_samples(body);
    let n = accel.len();
    let rec = Recording {
        sample_rate_hz,
        time_s: (0..n).map(|i| i as f64 / sample_rate_hz).collect(),
        accel,
        shaft_angle_deg,
    };
    let _ = diagnose(&rec, &cfg);
});
