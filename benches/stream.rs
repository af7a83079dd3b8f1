//! The streaming diagnosis against the in-memory one, and the in-memory filter + histogram
//! stage, in samples per second, on the paper's stroke at 6 RPM and 50 kHz (1 M samples) with a
//! fixed band. Run with `cargo bench --bench stream`.

use std::hint::black_box;
use std::time::Duration;

use angle_diag::amplitude::{amplitude, AmplitudeKind};
use angle_diag::angle::{self, AngleConfig};
use angle_diag::diagnose::{diagnose, BandChoice, DiagnoseConfig};
use angle_diag::filter::butterworth_bandpass;
use angle_diag::histogram::{self, HistogramConfig};
use angle_diag::stream::{StreamConfig, StreamDiagnoser};
use angle_diag::synth::{generate, MotionProfile, SynthConfig};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn stream(c: &mut Criterion) {
    let synth = SynthConfig {
        profile: MotionProfile::Trapezoidal {
            speed_rpm: 6.0,
            stroke_s: 4.0,
            dwell_s: 1.0,
            ramp_s: 0.2,
        },
        duration_s: 20.0,
        sample_rate_hz: 50_000.0,
        resonance_hz: 3000.0,
        ..SynthConfig::default()
    };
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
    let shaft = angle::process(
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
                    &shaft.angle_deg,
                    &amp,
                    &shaft.direction,
                    &shaft.passes,
                    &HistogramConfig::default(),
                )
                .expect("histogram")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, stream);
criterion_main!(benches);
