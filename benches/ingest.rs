//! The CSV parser alone ([`CsvReader::read_chunk`], the parser thread of `diagnose`), in bytes
//! per second, on in-memory CSVs shaped like a logger export: 3 M rows of a two-column file
//! without a time column (`-0.17713,12.345678`, about 19 bytes a row, as `synth --no-time`
//! writes) and of a three-column file with a time column (whose interval checks run too).
//! The first goes through the two-column loop (`plain_pair` in `src/ingest.rs`), the second
//! through the general one. Rows per second = bytes per second / the bytes per row printed
//! before each group. For
//! comparison, `csv_crate_byte_records` reads the two-column file with the `csv` crate's
//! `ByteRecord` reader and `fast-float2`, and `time_accel_angle_semicolon_decimal_comma` the
//! three-column file written with `;` and decimal commas (the transcoding pass of
//! `src/ingest.rs` on top of the general loop).
//! Run with `cargo bench --bench ingest`.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use angle_diag::ingest::{ColumnSpec, CsvReader, IngestConfig, RawChunk, TimeBase};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const ROWS: usize = 3_000_000;

/// A seeded uniform stream on [0, 1) (Knuth's MMIX LCG), so the bench file is the same on
/// every run.
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The CSV text: noise-like acceleration with 5 decimals, an angle ramp with 6, and
/// optionally a time column at 50 kHz with 7 decimals.
fn csv(with_time: bool) -> Vec<u8> {
    use std::fmt::Write;
    let mut u = lcg(21);
    let mut s = String::with_capacity(ROWS * 30);
    s += if with_time {
        "time_s,accel_y_m_s2,shaft_angle_deg\n"
    } else {
        "accel_y_m_s2,shaft_angle_deg\n"
    };
    for i in 0..ROWS {
        let a = (u() - 0.5) * 2.0 * (1.0 + 9.0 * u() * u());
        let g = (i as f64 * 0.00012) % 360.0;
        if with_time {
            let _ = writeln!(s, "{:.7},{a:.5},{g:.6}", i as f64 / 50_000.0);
        } else {
            let _ = writeln!(s, "{a:.5},{g:.6}");
        }
    }
    s.into_bytes()
}

fn parse_all(data: &[u8], cfg: &IngestConfig, chunk: &mut RawChunk) -> u64 {
    let mut rdr = CsvReader::new(data, Path::new("bench.csv"), cfg).expect("header");
    loop {
        chunk.clear();
        if rdr.read_chunk(1 << 16, chunk).expect("rows") == 0 {
            break;
        }
        black_box(&chunk.accel);
    }
    rdr.rows()
}

fn csv_crate(data: &[u8]) -> u64 {
    let mut rdr = csv::ReaderBuilder::new().from_reader(data);
    let mut record = csv::ByteRecord::new();
    let (mut accel, mut angle) = (Vec::new(), Vec::new());
    while rdr.read_byte_record(&mut record).expect("record") {
        accel.push(fast_float2::parse::<f64, _>(&record[0]).expect("number"));
        angle.push(fast_float2::parse::<f64, _>(&record[1]).expect("number"));
    }
    black_box(&angle);
    accel.len() as u64
}

fn ingest(c: &mut Criterion) {
    let mut group = c.benchmark_group("ingest");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(10));
    for with_time in [false, true] {
        let data = csv(with_time);
        let cfg = IngestConfig {
            time: if with_time {
                TimeBase::Column(ColumnSpec::Name("time_s".into()))
            } else {
                TimeBase::SampleRate(50_000.0)
            },
            accel: ColumnSpec::Name("accel_y_m_s2".into()),
            angle: ColumnSpec::Name("shaft_angle_deg".into()),
            ..IngestConfig::default()
        };
        let name = if with_time {
            "time_accel_angle"
        } else {
            "accel_angle"
        };
        eprintln!(
            "ingest/{name}: {} rows, {:.2} bytes per row",
            ROWS,
            data.len() as f64 / ROWS as f64
        );
        let mut chunk = RawChunk::default();
        assert_eq!(parse_all(&data, &cfg, &mut chunk), ROWS as u64);
        group.throughput(Throughput::Bytes(data.len() as u64));
        group.bench_function(name, |b| b.iter(|| parse_all(&data, &cfg, &mut chunk)));
        if !with_time {
            // For comparison: the csv crate's byte records with `fast_float2` on each cell,
            // the obvious alternative to the hand-written splitter.
            group.bench_function("csv_crate_byte_records", |b| b.iter(|| csv_crate(&data)));
        } else {
            // The same file as a European logger writes it (`;` and decimal commas): the
            // transcoding pass on top of the general loop.
            let semi: Vec<u8> = data
                .iter()
                .map(|&c| match c {
                    b',' => b';',
                    b'.' => b',',
                    c => c,
                })
                .collect();
            assert_eq!(parse_all(&semi, &cfg, &mut chunk), ROWS as u64);
            group.throughput(Throughput::Bytes(semi.len() as u64));
            group.bench_function("time_accel_angle_semicolon_decimal_comma", |b| {
                b.iter(|| parse_all(&semi, &cfg, &mut chunk))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, ingest);
criterion_main!(benches);
