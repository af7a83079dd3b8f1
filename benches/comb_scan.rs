//! The comb scan ([`angle_diag::comb_scan::scan`]) on z-profiles of the sizes it meets: a
//! 300° stroke and a 2000° record at 1° bands, noise with a few strong impulses and a faint
//! ball comb, so that one fault runs its shuffles to the end (a significant comb) and the
//! others stop early. The larger one is near the scan's cost cap
//! ([`angle_diag::comb_scan::CombScanConfig::max_lookups`]).
//! Run with `cargo bench --bench comb_scan`.

use std::hint::black_box;
use std::time::Duration;

use angle_diag::comb_scan::{scan, CombScanConfig};
use angle_diag::matching::{Hypotheses, MatchConfig};
use angle_diag::{BearingGeometry, FaultKind};
use criterion::{criterion_group, criterion_main, Criterion};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Gaussian noise, five strong impulses and faint hits one ball
/// angle apart.
fn profile(n: usize, ball_deg: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let mut z: Vec<f64> = (0..n).map(|_| rng.sample(StandardNormal)).collect();
    for _ in 0..5 {
        z[rng.random_range(0..n)] += 20.0;
    }
    let mut x = 10.0;
    while x < n as f64 - 1.0 {
        z[x.round() as usize] += 4.5;
        x += ball_deg;
    }
    z
}

fn bench(c: &mut Criterion) {
    let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
    let hyp = Hypotheses::new(&g, &MatchConfig::default());
    let ball = hyp.of(FaultKind::Ball).nominal_deg;
    let mut group = c.benchmark_group("comb_scan");
    group.measurement_time(Duration::from_secs(10));
    group.sample_size(10);
    for n in [300usize, 2000] {
        let z = profile(n, ball);
        let tested = vec![true; n];
        group.bench_function(format!("{n}_bands"), |b| {
            b.iter(|| {
                black_box(scan(
                    black_box(&z),
                    &tested,
                    0.0,
                    1.0,
                    &hyp,
                    6.0,
                    &CombScanConfig::default(),
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
