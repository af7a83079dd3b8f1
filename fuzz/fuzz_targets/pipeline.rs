//! The whole pipeline on a parsed recording: `diagnose` must return `Ok` or a typed error on
//! any recording ingest can produce, never panic.
//!
//! Layout of the input: 4 setting bytes (sample rate, band choice, bin width, statistic and
//! amplitude), then samples of 4 bytes each: an i16 acceleration and an i16 angle *step* in
//! thousandths of a degree, so the shaft moves, dwells and reverses the way the fuzzer likes.
#![no_main]

use angle_diag::amplitude::AmplitudeKind;
use angle_diag::diagnose::{diagnose, BandChoice, DiagnoseConfig};
use angle_diag::histogram::BandStatistic;
use angle_diag::{BearingGeometry, Recording};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (head, body) = data.split_at(4);
    let sample_rate_hz = [1000.0, 3000.0, 5000.0, 51200.0][(head[0] & 3) as usize];
    let nyquist = sample_rate_hz / 2.0;
    let band = match head[1] & 3 {
        0 => BandChoice::Auto,
        1 => BandChoice::Default,
        // Any band, valid or not: the pipeline must reject the bad ones with an error.
        _ => BandChoice::Fixed {
            lo_hz: f64::from(head[1] >> 2) / 64.0 * nyquist,
            hi_hz: f64::from(head[2]) / 255.0 * nyquist * 1.1,
        },
    };
    let mut angle = 0.0;
    let (mut accel, mut shaft_angle_deg) = (Vec::new(), Vec::new());
    for s in body.chunks_exact(4) {
        accel.push(f64::from(i16::from_le_bytes([s[0], s[1]])) / 100.0);
        angle += f64::from(i16::from_le_bytes([s[2], s[3]])) / 1000.0;
        shaft_angle_deg.push(angle);
    }
    let n = accel.len();
    let rec = Recording {
        sample_rate_hz,
        time_s: (0..n).map(|i| i as f64 / sample_rate_hz).collect(),
        accel,
        shaft_angle_deg,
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
    let _ = diagnose(&rec, &cfg);
});
