//! The streaming diagnosis against the in-memory one: same verdict, same histogram.

use std::fs::File;
use std::path::Path;

use angle_diag::angle::{AngleCalibration, AngleUnit};
use angle_diag::bearing::BearingGeometry;
use angle_diag::diagnose::{diagnose, BandChoice, DiagnoseConfig, Diagnosis};
use angle_diag::ingest::{read_csv, ColumnSpec, IngestConfig, TimeBase};
use angle_diag::stream::{StreamConfig, StreamDiagnoser};
use angle_diag::synth::{generate, MotionProfile, SynthConfig};
use angle_diag::{FaultKind, Recording};

fn paper() -> BearingGeometry {
    BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap()
}

fn streamed(
    rec: &Recording,
    cfg: &DiagnoseConfig,
    stream: &StreamConfig,
    piece: usize,
) -> Diagnosis {
    let mut s = StreamDiagnoser::new(rec.sample_rate_hz, cfg, stream).unwrap();
    for (a, g) in rec
        .accel
        .chunks(piece)
        .zip(rec.shaft_angle_deg.chunks(piece))
    {
        s.push(a, g).unwrap();
    }
    s.finish().unwrap()
}

/// Checks that the sample counts per band agree: in total exactly, and band by band to one
/// sample per pass over the band. Synthetic angles land exactly on band edges (at 6°/s and
/// 3 kHz every 500th sample is a whole degree), where the 1e-13° rounding of the smoothing,
/// whose prefix sums start at a different sample in each window, decides the band.
fn assert_counts_agree(a: &Diagnosis, b: &Diagnosis, name: &str) {
    let total = |d: &Diagnosis| d.histogram.counts.iter().sum::<u64>();
    assert_eq!(total(a), total(b), "{name}");
    for (k, (x, y)) in a
        .histogram
        .counts
        .iter()
        .zip(&b.histogram.counts)
        .enumerate()
    {
        let passes = u64::from(b.histogram.passes[k]);
        assert!(
            x.abs_diff(*y) <= passes,
            "{name}: band {k}: {x} vs {y} samples"
        );
    }
}

/// Largest difference of the normalised histograms, which must cover the same bands.
fn histogram_difference(a: &Diagnosis, b: &Diagnosis) -> f64 {
    assert_eq!(a.histogram.origin_deg, b.histogram.origin_deg);
    assert_eq!(a.histogram.len(), b.histogram.len());
    a.histogram
        .normalised
        .iter()
        .zip(&b.histogram.normalised)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn testdata(name: &str, time: Option<&str>, angle: &str, cal: AngleCalibration) -> Recording {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("testdata")
        .join(name);
    let cfg = IngestConfig {
        time: match time {
            Some(t) => TimeBase::Column(ColumnSpec::Name(t.into())),
            None => TimeBase::SampleRate(5000.0),
        },
        accel: ColumnSpec::Name("accel_y_m_s2".into()),
        angle: ColumnSpec::Name(angle.into()),
        ..IngestConfig::default()
    };
    let raw = read_csv(File::open(&path).unwrap(), &path, &cfg).unwrap();
    Recording {
        sample_rate_hz: raw.sample_rate_hz,
        time_s: raw.time_s,
        shaft_angle_deg: cal.apply(&raw.angle_raw).unwrap(),
        accel: raw.accel,
    }
}

/// Every bundled recording, with the automatic band, streamed in chunks of 4096 samples (so
/// that every stage crosses dozens of chunk boundaries) with the whole file in the selection
/// prefix: the same band, the same verdict, the same pass counts, the same sample counts (to
/// samples on band edges, see below), and normalised histograms within 0.01 (a sample that changes band can change its band's peak).
#[test]
fn streaming_equals_in_memory_on_every_bundled_recording() {
    let deg = AngleCalibration::default();
    let volts = AngleCalibration {
        unit: AngleUnit::Volts,
        deg_per_volt: Some(36.0),
        offset_deg: -170.0,
    };
    let cases = [
        (
            "outer_race_paper.csv",
            Some("time_s"),
            "shaft_angle_deg",
            deg,
        ),
        (
            "inner_race_oscillating.csv",
            Some("time_s"),
            "shaft_angle_deg",
            deg,
        ),
        (
            "ball_oscillating.csv",
            Some("time_s"),
            "shaft_angle_deg",
            deg,
        ),
        (
            "healthy_oscillating.csv",
            Some("time_s"),
            "shaft_angle_deg",
            deg,
        ),
        (
            "outer_race_oneway_encoder.csv",
            Some("time_s"),
            "encoder_deg",
            deg,
        ),
        (
            "outer_race_short_stroke.csv",
            Some("time_s"),
            "shaft_angle_deg",
            deg,
        ),
        ("inner_race_pot_volts.csv", None, "pot_v", volts),
    ];
    let stream = StreamConfig {
        chunk_samples: 4096,
        ..StreamConfig::default()
    };
    for (name, time, angle, cal) in cases {
        let rec = testdata(name, time, angle, cal);
        let cfg = DiagnoseConfig::new(paper());
        let whole = diagnose(&rec, &cfg).unwrap();
        let s = streamed(&rec, &cfg, &stream, 5000);
        assert_eq!(s.band_hz, whole.band_hz, "{name}");
        assert_eq!(s.verdict, whole.verdict, "{name}");
        assert_counts_agree(&s, &whole, name);
        assert_eq!(s.histogram.passes, whole.histogram.passes, "{name}");
        assert_eq!(s.peaks.groups.len(), whole.peaks.groups.len(), "{name}");
        assert_eq!(s.motion.passes, whole.motion.passes, "{name}");
        assert_eq!(s.motion.wraps, whole.motion.wraps, "{name}");
        // The per-pass recurrence of every group, and the order spectrum's applicability,
        // come from the same samples on both paths.
        for (gs, gw) in s.peaks.groups.iter().zip(&whole.peaks.groups) {
            let k = |g: &angle_diag::peaks::PeakGroup| {
                g.pass_consistency.map(|c| (c.passes_hit, c.passes))
            };
            assert_eq!(k(gs), k(gw), "{name}: group at {}°", gw.angle_deg);
        }
        assert_eq!(
            std::mem::discriminant(&s.order_evidence),
            std::mem::discriminant(&whole.order_evidence),
            "{name}"
        );
        let rel = (s.motion.median_speed_rpm / whole.motion.median_speed_rpm - 1.0).abs();
        assert!(rel < 5e-4, "{name}: median speed {rel:e}");
        let diff = histogram_difference(&s, &whole);
        eprintln!("{name}: normalised histograms differ by at most {diff:e}");
        assert!(diff < 1e-2, "{name}: histograms differ by {diff:e}");
    }
}

fn long_case(duration_s: f64, seed: u64) -> (Recording, DiagnoseConfig) {
    let synth = SynthConfig {
        fault: Some(FaultKind::OuterRace),
        profile: MotionProfile::Trapezoidal {
            speed_rpm: 6.0,
            stroke_s: 4.0,
            dwell_s: 1.0,
            ramp_s: 0.2,
        },
        duration_s,
        sample_rate_hz: 5000.0,
        resonance_hz: 1500.0,
        snr: 6.0,
        seed,
        ..SynthConfig::default()
    };
    let rec = generate(&synth).unwrap().recording;
    let mut cfg = DiagnoseConfig::new(synth.geometry);
    cfg.band = BandChoice::Fixed {
        lo_hz: 1000.0,
        hi_hz: 2000.0,
    };
    (rec, cfg)
}

/// A recording four times longer than the selection prefix: the dwell threshold and the
/// pass-peak chunk length come from the first quarter. Same verdict, same bands and counts,
/// and normalised histograms within 0.02.
#[test]
fn streaming_with_a_short_prefix_keeps_the_verdict() {
    let (rec, cfg) = long_case(60.0, 3);
    let whole = diagnose(&rec, &cfg).unwrap();
    let stream = StreamConfig {
        chunk_samples: 2048,
        selection_samples: rec.len() / 4,
        ..StreamConfig::default()
    };
    let s = streamed(&rec, &cfg, &stream, 3333);
    assert_eq!(s.verdict, whole.verdict);
    assert_counts_agree(&s, &whole, "synthetic");
    let diff = histogram_difference(&s, &whole);
    eprintln!("normalised histograms differ by at most {diff:e}");
    assert!(diff < 0.02, "histograms differ by {diff}");
}

/// Half an hour at 5 kHz (9 million samples, 360 strokes), through a prefix of 2^20 samples
/// and chunks of 8192: same verdict and normalised histograms within 0.02.
#[test]
#[ignore = "slow: 9 M samples; run with --release -- --ignored"]
fn streaming_a_long_recording_keeps_the_verdict() {
    let (rec, cfg) = long_case(1800.0, 4);
    let whole = diagnose(&rec, &cfg).unwrap();
    let stream = StreamConfig {
        chunk_samples: 8192,
        selection_samples: 1 << 20,
        ..StreamConfig::default()
    };
    let s = streamed(&rec, &cfg, &stream, 100_000);
    assert_eq!(s.verdict, whole.verdict);
    assert_counts_agree(&s, &whole, "synthetic");
    let diff = histogram_difference(&s, &whole);
    eprintln!("normalised histograms differ by at most {diff:e}");
    assert!(diff < 0.02, "histograms differ by {diff}");
}

/// The stages on two threads (the accumulators on their own, the band search's candidates
/// shared out) against all of them on one: the same diagnosis to the last bit, with the
/// automatic band chosen on a prefix a quarter of the record, pushes that do not line up with
/// the chunks, and on one bundled recording whose selection prefix is the whole file.
#[test]
fn streaming_on_two_threads_equals_one_thread_bit_for_bit() {
    let (rec, mut cfg) = long_case(40.0, 5);
    cfg.band = BandChoice::Auto;
    let on = |threads: usize, selection_samples: usize, rec: &Recording, cfg: &DiagnoseConfig| {
        let stream = StreamConfig {
            chunk_samples: 4096,
            selection_samples,
            threads,
        };
        format!("{:?}", streamed(rec, cfg, &stream, 3001))
    };
    let one = on(1, rec.len() / 4, &rec, &cfg);
    assert_eq!(on(2, rec.len() / 4, &rec, &cfg), one);
    let file = testdata(
        "ball_oscillating.csv",
        Some("time_s"),
        "shaft_angle_deg",
        AngleCalibration::default(),
    );
    let cfg = DiagnoseConfig::new(paper());
    assert_eq!(on(2, 1 << 21, &file, &cfg), on(1, 1 << 21, &file, &cfg));
}
