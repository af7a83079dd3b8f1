//! Input decoding shared by the fuzz targets: the same selector byte or setting bytes mean the
//! same column specs and diagnosis settings in every target, so corpora carry over.

use angle_diag::amplitude::AmplitudeKind;
use angle_diag::diagnose::{BandChoice, DiagnoseConfig};
use angle_diag::histogram::BandStatistic;
use angle_diag::ingest::{ColumnSpec, IngestConfig, TimeBase};
use angle_diag::BearingGeometry;

/// Column specs from one selector byte: by name, by index, out of range, with a time column
/// or a sample rate, strict or loose interval tolerance.
pub fn ingest_config(selector: u8) -> IngestConfig {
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

/// The sample rate and diagnosis settings from 4 setting bytes: sample rate, band choice (any
/// band, valid or not: the pipeline must reject the bad ones with an error), upper band edge,
/// and bin width / statistic / amplitude. The paper's bearing.
pub fn diagnose_settings(head: &[u8; 4]) -> (f64, DiagnoseConfig) {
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
    (sample_rate_hz, cfg)
}

/// Samples of 4 bytes each: an i16 acceleration (1/100) and an i16 angle *step* (1/1000°), so
/// the shaft moves, dwells and reverses the way the fuzzer likes. Returns (accel, angle).
pub fn decode_samples(body: &[u8]) -> (Vec<f64>, Vec<f64>) {
    let mut angle = 0.0;
    let (mut accel, mut shaft_angle_deg) = (Vec::new(), Vec::new());
    for s in body.chunks_exact(4) {
        accel.push(f64::from(i16::from_le_bytes([s[0], s[1]])) / 100.0);
        angle += f64::from(i16::from_le_bytes([s[2], s[3]])) / 1000.0;
        shaft_angle_deg.push(angle);
    }
    (accel, shaft_angle_deg)
}
