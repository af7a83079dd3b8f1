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

use angle_diag::amplitude::AmplitudeKind;
use angle_diag::diagnose::{BandChoice, DiagnoseConfig};
use angle_diag::histogram::BandStatistic;
use angle_diag::stream::{StreamConfig, StreamDiagnoser};
use angle_diag::BearingGeometry;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 7 {
        return;
    }
    let (head, body) = data.split_at(7);
    let sample_rate_hz = [1000.0, 3000.0, 5000.0, 51200.0][(head[0] & 3) as usize];
    let nyquist = sample_rate_hz / 2.0;
    let band = match head[1] & 3 {
        0 => BandChoice::Auto,
        1 => BandChoice::Default,
        _ => BandChoice::Fixed {
            lo_hz: f64::from(head[1] >> 2) / 64.0 * nyquist,
            hi_hz: f64::from(head[2]) / 255.0 * nyquist * 1.1,
        },
    };
    let geometry = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).expect("the paper's bearing");
    let mut cfg = DiagnoseConfig::new(geometry);
    cfg.band = band;
    cfg.histogram.bin_width_deg = [0.1, 1.0, 5.0, 10.0][(head[3] & 3) as usize];
    cfg.histogram.statistic = match (head[3] >> 2) & 3 {
        0 => BandStatistic::Mean,
        1 => BandStatistic::Rms,
        _ => BandStatistic::PassPeak,
    };
    cfg.amplitude = if head[3] & 16 == 0 {
        AmplitudeKind::Envelope
    } else {
        AmplitudeKind::Abs
    };
    let stream = StreamConfig {
        chunk_samples: (usize::from(head[4]) + 1) * 16,
        selection_samples: (usize::from(head[5]) + 1) * 32,
    };
    let mut angle = 0.0;
    let (mut accel, mut shaft_angle_deg) = (Vec::new(), Vec::new());
    for s in body.chunks_exact(4) {
        accel.push(f64::from(i16::from_le_bytes([s[0], s[1]])) / 100.0);
        angle += f64::from(i16::from_le_bytes([s[2], s[3]])) / 1000.0;
        shaft_angle_deg.push(angle);
    }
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
