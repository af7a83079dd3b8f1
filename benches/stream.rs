//! The streaming diagnosis against the in-memory one, and the in-memory filter + histogram
//! stage, in samples per second, on the paper's stroke at 6 RPM and 50 kHz (1 M samples) with a
//! fixed band; the streamed diagnosis with the automatic band (the CLI's default) on 4 M
//! samples, so that the stream runs past the 2²¹-sample selection prefix; and a shaft that
//! reverses at nearly every sample (the bounded-cost case found by fuzzing). Run with
//! `cargo bench --bench stream`.

use std::hint::black_box;
use std::time::Duration;

use angle_diag::amplitude::{amplitude, envelope_step, AmplitudeKind};
use angle_diag::angle::{self, AngleConfig};
use angle_diag::diagnose::{band_histogram, diagnose, BandChoice, DiagnoseConfig};
use angle_diag::filter::butterworth_bandpass;
use angle_diag::histogram::{self, HistogramConfig};
use angle_diag::stream::{StreamConfig, StreamDiagnoser};
use angle_diag::synth::{generate, MotionProfile, SynthConfig};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

/// The paper's stroke at 6 RPM (4 s strokes, 1 s dwells), 50 kHz, resonance at 3 kHz.
fn strokes(duration_s: f64) -> SynthConfig {
    SynthConfig {
        profile: MotionProfile::Trapezoidal {
            speed_rpm: 6.0,
            stroke_s: 4.0,
            dwell_s: 1.0,
            ramp_s: 0.2,
        },
        duration_s,
        sample_rate_hz: 50_000.0,
        resonance_hz: 3000.0,
        ..SynthConfig::default()
    }
}

fn stream(c: &mut Criterion) {
    let synth = strokes(20.0);
    let rec = generate(&synth).expect("synth").recording;
    let mut cfg = DiagnoseConfig::new(synth.geometry);
    cfg.band = BandChoice::Fixed {
        lo_hz: 2000.0,
        hi_hz: 4000.0,
    };
    let mut group = c.benchmark_group("stream");
    group.throughput(Throughput::Elements(rec.len() as u64));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("in_memory_fixed_band", |b| {
        b.iter(|| diagnose(black_box(&rec), &cfg).expect("diagnose"))
    });
    let one = StreamConfig {
        threads: 1,
        ..StreamConfig::default()
    };
    group.bench_function("streamed_fixed_band_1thread", |b| {
        b.iter(|| {
            streamed_with(
                black_box(&rec.accel),
                &rec.shaft_angle_deg,
                rec.sample_rate_hz,
                &cfg,
                &one,
            )
        })
    });
    let scfg = StreamConfig::default();
    group.bench_function("streamed_fixed_band", |b| {
        b.iter(|| {
            let mut s = StreamDiagnoser::new(rec.sample_rate_hz, &cfg, &scfg).expect("new");
            for (a, g) in rec
                .accel
                .chunks(65_536)
                .zip(rec.shaft_angle_deg.chunks(65_536))
            {
                s.push(a, g).expect("push");
            }
            s.finish().expect("finish")
        })
    });
    let shaft_stage = angle::process(
        &rec.shaft_angle_deg,
        rec.sample_rate_hz,
        &AngleConfig::default(),
    )
    .expect("angle");
    let filter = butterworth_bandpass(4, 2000.0, 4000.0, rec.sample_rate_hz).expect("filter");
    for kind in [AmplitudeKind::Abs, AmplitudeKind::Envelope] {
        group.bench_function(format!("filter_{}_histogram", kind.label()), |b| {
            b.iter(|| {
                let y = filter.filtfilt(black_box(&rec.accel)).expect("filtfilt");
                let amp = amplitude(&y, kind);
                histogram::build(
                    &shaft_stage.angle_deg,
                    &amp,
                    &shaft_stage.direction,
                    &shaft_stage.passes,
                    &HistogramConfig::default(),
                )
                .expect("histogram")
            })
        });
        // The same stage as `diagnose` runs it: band-pass and amplitude in one block FFT
        // (`spectral`), beside the pass-peak chunk length. The 2 kHz band reads every sample.
        group.bench_function(format!("spectral_{}_histogram", kind.label()), |b| {
            b.iter(|| {
                band_histogram(
                    &filter,
                    black_box(&rec.accel),
                    &shaft_stage,
                    kind,
                    &HistogramConfig::default(),
                    1,
                )
                .expect("histogram")
            })
        });
    }
    // A resonance-wide band (400 Hz): the envelope is read at every 4th sample, and only
    // those samples are computed.
    let narrow = [2800.0, 3200.0];
    let step = envelope_step(AmplitudeKind::Envelope, narrow, rec.sample_rate_hz);
    let picked = shaft_stage.decimated(step);
    let filter = butterworth_bandpass(4, narrow[0], narrow[1], rec.sample_rate_hz).expect("filter");
    group.bench_function(format!("spectral_envelope_histogram_step{step}"), |b| {
        b.iter(|| {
            band_histogram(
                &filter,
                black_box(&rec.accel),
                &picked,
                AmplitudeKind::Envelope,
                &HistogramConfig::default(),
                step,
            )
            .expect("histogram")
        })
    });
    group.finish();
}

/// Pushes a recording through a [`StreamDiagnoser`] in chunks of 65 536 samples, as the CLI
/// does.
fn streamed(
    accel: &[f64],
    angle_deg: &[f64],
    fs: f64,
    cfg: &DiagnoseConfig,
) -> angle_diag::diagnose::Diagnosis {
    streamed_with(accel, angle_deg, fs, cfg, &StreamConfig::default())
}

/// [`streamed`] with the given stream settings.
fn streamed_with(
    accel: &[f64],
    angle_deg: &[f64],
    fs: f64,
    cfg: &DiagnoseConfig,
    stream: &StreamConfig,
) -> angle_diag::diagnose::Diagnosis {
    let mut s = StreamDiagnoser::new(fs, cfg, stream).expect("new");
    for (a, g) in accel.chunks(65_536).zip(angle_deg.chunks(65_536)) {
        s.push(a, g).expect("push");
    }
    s.finish().expect("finish")
}

fn stream_auto(c: &mut Criterion) {
    let synth = strokes(80.0);
    let rec = generate(&synth).expect("synth").recording;
    let cfg = DiagnoseConfig::new(synth.geometry);
    let mut group = c.benchmark_group("stream");
    group.throughput(Throughput::Elements(rec.len() as u64));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(15));
    group.bench_function("streamed_auto_band_4M", |b| {
        b.iter(|| {
            streamed(
                black_box(&rec.accel),
                &rec.shaft_angle_deg,
                rec.sample_rate_hz,
                &cfg,
            )
        })
    });
    group.finish();
}

/// A shaft that reverses at nearly every sample: 50 000 samples at 1 kHz of random steps of
/// up to ±20°, no angle smoothing, bands of 1°, the automatic band (as the unit test
/// `a_shaft_reversing_at_nearly_every_sample_gets_a_sane_diagnosis` in `src/stream.rs`).
fn stream_reversing(c: &mut Criterion) {
    let n = 50_000;
    let fs = 1000.0;
    let mut state = 5u64;
    let mut rng = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut a = 0.0;
    let angle: Vec<f64> = (0..n)
        .map(|_| {
            a += 20.0 * (2.0 * rng() - 1.0) + 0.02;
            a
        })
        .collect();
    let accel: Vec<f64> = (0..n).map(|_| 2.0 * rng() - 1.0).collect();
    let mut cfg = DiagnoseConfig::new(SynthConfig::default().geometry);
    cfg.histogram.bin_width_deg = 1.0;
    cfg.angle = AngleConfig {
        smoothing_s: 0.0,
        ..AngleConfig::default()
    };
    let mut group = c.benchmark_group("stream");
    group.throughput(Throughput::Elements(n as u64));
    group.sample_size(10);
    group.bench_function("streamed_reversing_50k", |b| {
        b.iter(|| streamed(black_box(&accel), &angle, fs, &cfg))
    });
    group.finish();
}

criterion_group!(benches, stream, stream_auto, stream_reversing);
criterion_main!(benches);
