//! Throughput of the band-pass and envelope stages, and the cascade processing orders compared
//! (see the `filter` module docs). Run with `cargo bench --bench filter`.

use std::hint::black_box;
use std::time::Duration;

use angle_diag::amplitude::{EnvelopeConfig, EnvelopeDetector};
use angle_diag::filter::{butterworth_bandpass, run_cascade_with, CascadeOrder, SosFilter};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 1 << 20;

fn signal() -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..N).map(|_| rng.random_range(-1.0..1.0)).collect()
}

fn cascade(c: &mut Criterion) {
    let x = signal();
    let mut group = c.benchmark_group("cascade");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(3));
    for order in [2, 4, 8] {
        let bp = butterworth_bandpass(order, 2000.0, 8000.0, 51_200.0).unwrap();
        for (name, how) in [
            ("section_major", CascadeOrder::SectionMajor),
            ("sample_major", CascadeOrder::SampleMajor),
            ("sample_major_fixed", CascadeOrder::SampleMajorFixed),
        ] {
            let mut buf = x.clone();
            group.bench_function(BenchmarkId::new(name, order), |b| {
                b.iter(|| {
                    buf.copy_from_slice(&x);
                    run_cascade_with(&bp, black_box(&mut buf), how);
                })
            });
        }
    }
    group.finish();
}

fn stages(c: &mut Criterion) {
    let x = signal();
    let mut out = vec![0.0; N];
    let mut group = c.benchmark_group("stages");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(3));
    let bp = butterworth_bandpass(4, 2000.0, 8000.0, 51_200.0).unwrap();
    group.bench_function("filtfilt_order4", |b| {
        b.iter(|| bp.filtfilt_into(black_box(&x), &mut out).unwrap())
    });
    let mut out2 = vec![0.0; N];
    let bp2 = butterworth_bandpass(4, 3000.0, 5000.0, 51_200.0).unwrap();
    group.throughput(Throughput::Elements(2 * N as u64));
    group.bench_function("filtfilt_pair_order4", |b| {
        b.iter(|| {
            SosFilter::filtfilt_pair_into(
                [&bp, &bp2],
                [black_box(&x), black_box(&x)],
                [&mut out, &mut out2],
            )
            .unwrap()
        })
    });
    group.throughput(Throughput::Elements(N as u64));
    let mut detector = EnvelopeDetector::new(EnvelopeConfig::default()).unwrap();
    group.bench_function("envelope", |b| {
        b.iter(|| detector.envelope_into(black_box(&x), &mut out).unwrap())
    });
    group.finish();
}

criterion_group!(benches, cascade, stages);
criterion_main!(benches);
