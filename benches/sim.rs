//! Simulator benchmarks.
//!
//! `cargo bench --bench sim` first runs, five times each, the figures the issue asks for and
//! prints their medians with the solver's work counters (the counters are deterministic):
//! - the paper scenario (116 s, 50 kHz output, outer spall): wall time;
//! - 600 RPM with an outer spall for 1 s at 50 kHz: simulated seconds per wall second.
//!
//! Both stream their samples into a sink that only sums them ([`simulate_into`]), as the CLI
//! does minus the CSV formatting, so the figures do not include holding 5.8 million samples in
//! memory. Then two short criterion benchmarks follow (10 ms at 600 RPM, the first 2 s of the
//! paper scenario) for regression tracking.
use std::hint::black_box;
use std::ops::ControlFlow;
use std::time::Instant;

use angle_diag::sim::integrator::SolverStats;
use angle_diag::sim::params::{Fault, FaultSite, SimParams};
use angle_diag::sim::profile::SpeedProfile;
use angle_diag::sim::{simulate, simulate_into, Impact, Sample, SimSink};
use criterion::{criterion_group, Criterion};

fn outer() -> SimParams {
    let mut p = SimParams::default();
    p.faults.push(Fault::reference(FaultSite::OuterRace));
    p
}

/// Sums what it gets, so that nothing is optimised away.
#[derive(Default)]
struct Sum(f64, usize);

impl SimSink for Sum {
    fn sample(&mut self, s: &Sample) -> ControlFlow<()> {
        self.0 += s.accel_y_m_s2;
        ControlFlow::Continue(())
    }
    fn impact(&mut self, _: &Impact) -> ControlFlow<()> {
        self.1 += 1;
        ControlFlow::Continue(())
    }
}

/// CPU time of this thread, s, from /proc (Linux; 10 ms resolution); NaN elsewhere. On a
/// shared machine it shows what the run costs on a free core.
fn thread_cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/thread-self/stat") else {
        return f64::NAN;
    };
    // Fields after the ")" that closes the command name: utime and stime are the 12th and
    // 13th, in clock ticks (100 per second on Linux).
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |k: usize| {
        f.get(k)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

/// Median wall and CPU times of `runs` runs, and the counters of the last.
fn median_run(
    p: &SimParams,
    profile: &SpeedProfile,
    duration_s: f64,
    runs: usize,
) -> (f64, f64, SolverStats, usize) {
    let (mut walls, mut cpus) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..runs {
        let mut sink = Sum::default();
        let (t0, c0) = (Instant::now(), thread_cpu_s());
        let s = simulate_into(p, profile, duration_s, &mut sink, |_| {}).unwrap();
        walls.push(t0.elapsed().as_secs_f64());
        cpus.push(thread_cpu_s() - c0);
        black_box(sink.0);
        last = Some(s);
    }
    walls.sort_by(f64::total_cmp);
    cpus.sort_by(f64::total_cmp);
    let s = last.unwrap();
    (walls[runs / 2], cpus[runs / 2], s.stats, s.samples)
}

fn figures() {
    let p = outer();
    let (wall, cpu, stats, samples) = median_run(&p, &SpeedProfile::paper(), 116.0, 5);
    println!(
        "paper scenario 116 s, 50 kHz, outer spall: median wall {wall:.2} s ({:.1}x real time), \
         CPU {cpu:.2} s, {samples} samples, {stats:?}",
        116.0 / wall
    );
    let (wall, cpu, stats, samples) =
        median_run(&p, &SpeedProfile::Constant { speed_rpm: 600.0 }, 1.0, 5);
    println!(
        "600 RPM, outer spall, 1 s, 50 kHz: median wall {wall:.2} s, {:.2} simulated s per wall s \
         ({:.2} per CPU s), {samples} samples, {stats:?}",
        1.0 / wall,
        1.0 / cpu
    );
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim");
    g.sample_size(10);
    let p = outer();
    g.bench_function("600rpm_outer_10ms", |b| {
        b.iter(|| {
            simulate(
                &p,
                &SpeedProfile::Constant { speed_rpm: 600.0 },
                0.01,
                |_| {},
            )
            .unwrap()
        })
    });
    g.bench_function("paper_outer_first_2s", |b| {
        b.iter(|| simulate(&p, &SpeedProfile::paper(), 2.0, |_| {}).unwrap())
    });
    g.finish();
}

criterion_group!(sim_benches, benches);

fn main() {
    figures();
    sim_benches();
    Criterion::default().configure_from_args().final_summary();
}
