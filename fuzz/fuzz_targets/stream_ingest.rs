//! Differential: [`CsvReader::read_chunk`] in fuzzer-chosen chunks of rows, fed through a
//! reader that hands out fuzzer-chosen numbers of bytes per `read` (so lines straddle the
//! line buffer's refills), must agree with [`read_csv`] on the whole slice: the same error
//! (kind, line and message) or the same values, sample rate and column names.
//!
//! Layout: 1 selector byte (column specs, as in `ingest_csv`), 1 byte of rows per chunk
//! (1–256), 1 byte of bytes per read (1–255; 0 for the whole rest at once), then the CSV.
#![no_main]

use std::io::Read;

use angle_diag::ingest::{read_csv, CsvReader, RawChunk};
use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
mod common;


/// A reader that returns at most `step` bytes per call.
struct Dribble<'a> {
    data: &'a [u8],
    step: usize,
}

impl Read for Dribble<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.step.min(buf.len()).min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

/// Bit-exact equality, NaN equal to NaN.
fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fuzz_target!(|data: &[u8]| {
    let [selector, rows, step, csv @ ..] = data else {
        return;
    };
    let cfg = common::ingest_config(*selector);
    let path = "fuzz.csv".as_ref();
    let rows = usize::from(*rows) + 1;
    let step = if *step == 0 {
        usize::MAX
    } else {
        usize::from(*step)
    };

    let whole = read_csv(csv, path, &cfg);

    let chunked = (|| {
        let mut rdr = CsvReader::new(Dribble { data: csv, step }, path, &cfg)?;
        let mut all = RawChunk::default();
        loop {
            let before = all.len();
            let got = rdr.read_chunk(rows, &mut all)?;
            assert!(got <= rows, "{got} rows for a chunk of {rows}");
            assert_eq!(
                all.len(),
                before + got,
                "read_chunk's count and its rows differ"
            );
            assert!(all.time_s.is_empty() || all.time_s.len() == all.len());
            assert_eq!(all.angle_raw.len(), all.len());
            if got == 0 {
                break;
            }
        }
        // After the end it stays at the end.
        assert_eq!(rdr.read_chunk(rows, &mut all)?, 0, "rows after the end");
        assert_eq!(rdr.rows(), all.len() as u64);
        Ok((all, rdr.sample_rate_hz(), rdr.columns()))
    })();

    match (whole, chunked) {
        (Ok(w), Ok((c, fs, columns))) => {
            assert!(same(&w.accel, &c.accel), "acceleration differs");
            assert!(same(&w.angle_raw, &c.angle_raw), "angle differs");
            if !c.time_s.is_empty() {
                assert!(same(&w.time_s, &c.time_s), "time differs");
            }
            assert!(
                same(&[w.sample_rate_hz], &[fs]),
                "{} vs {fs}",
                w.sample_rate_hz
            );
            assert_eq!(w.columns, columns);
        }
        (Err(w), Err(c)) => {
            assert_eq!(
                std::mem::discriminant(&w),
                std::mem::discriminant(&c),
                "{w} vs {c}"
            );
            assert_eq!(w.to_string(), c.to_string());
        }
        (Ok(_), Err(c)) => panic!("read_csv reads the file, read_chunk fails: {c}"),
        (Err(w), Ok(_)) => panic!("read_csv fails ({w}), read_chunk reads the file"),
    }
});
