//! The streaming diagnosis on a fuzzed recording: [`StreamDiagnoser`] with small
//! [`StreamConfig`] values (so that a short input crosses many chunk boundaries and the end
//! of the selection prefix), fed in fuzzer-chosen pushes, must return `Ok` or a typed error
//! from `new`, `push` or `finish`, never panic.
//!
//! Layout: 4 setting bytes as in `pipeline` (sample rate, band, upper band edge, bin width /
//! statistic / amplitude), 1 byte of `chunk_samples` (1–256 times 16), 1 byte of
//! `selection_samples` (1–256 times 32), 1 byte seeding the push sizes (1–509 samples, varying
//! push to push), then samples of 4 bytes: an i16 acceleration (1/100) and an i16 angle step
//! (1/1000°).
#![no_main]

use angle_diag::stream::{StreamConfig, StreamDiagnoser};
use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
mod common;

fuzz_target!(|data: &[u8]| {
    if data.len() < 7 {
        return;
    }
    let (head, body) = data.split_at(7);
    let (sample_rate_hz, cfg) = common::diagnose_settings(&[head[0], head[1], head[2], head[3]]);
    let stream = StreamConfig {
        chunk_samples: (usize::from(head[4]) + 1) * 16,
        selection_samples: (usize::from(head[5]) + 1) * 32,
        ..StreamConfig::default()
    };
    let (accel, shaft_angle_deg) = common::decode_samples(body);
    let Ok(mut s) = StreamDiagnoser::new(sample_rate_hz, &cfg, &stream) else {
        return;
    };
    // Push sizes from a small LCG, so they vary and rarely line up with the chunks.
    let mut state = u32::from(head[6]) | 1;
    let mut i = 0;
    while i < accel.len() {
        state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        let n = ((state >> 16) as usize % 509 + 1).min(accel.len() - i);
        if s.push(&accel[i..i + n], &shaft_angle_deg[i..i + n])
            .is_err()
        {
            return;
        }
        i += n;
    }
    assert_eq!(s.samples(), accel.len());
    let _ = s.finish();
});
