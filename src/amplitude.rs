//! The amplitude stage: the band-passed acceleration becomes a non-negative amplitude that the
//! angle-band histogram averages.
//!
//! Two amplitudes are offered ([`AmplitudeKind`]):
//!
//! * **Abs**: the rectified signal `|x[n]|`. Cheap; it carries the carrier ripple at twice the
//!   band frequency, which averaging over an angle band mostly removes.
//! * **Envelope** (default): the magnitude of the analytic signal,
//!   `e[n] = |x[n] + j·H{x}[n]| = √(x[n]² + H{x}[n]²)`, where `H` is the Hilbert transform
//!   (Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed., §12.4; the usual
//!   envelope-analysis amplitude for bearing diagnosis, Randall & Antoni, "Rolling element
//!   bearing diagnostics — a tutorial", MSSP 25(2), 2011, §3.2). For
//!   `x = a(t)·cos(2πf_c t)` with the spectrum of `a` below `f_c` the envelope is exactly
//!   `|a(t)|` (Bedrosian's theorem).
//!
//! # The Hilbert transform, by FFT
//!
//! Over one block of `L` samples with DFT `X[k]`, the Hilbert transform is the inverse DFT of
//! `−j·sgn(k)·X[k]`, with the DC bin and (for even `L`) the Nyquist bin set to zero. This is the
//! imaginary part of SciPy's `scipy.signal.hilbert` (which doubles the positive bins and zeroes
//! the negative ones); its real part is `x` itself. Because `H{x}` is real, it is computed with
//! a real-to-complex forward FFT and a complex-to-real inverse (`realfft`), half the work of a
//! full complex inverse. Normalisation: the inverse is divided by `L`.
//!
//! # Blocks, and why
//!
//! Recordings of 10⁷–10⁸ samples should not need one FFT of their full length (memory for the
//! complex spectrum, and poor cache behaviour). [`EnvelopeDetector`] works in overlapping blocks
//! of [`EnvelopeConfig::block_len`] samples (default 65 536), planned once:
//!
//! * consecutive blocks overlap by `2·overlap` samples (default `overlap` = 4096); of each block
//!   only the centre is kept, discarding `overlap` samples at each interior edge;
//! * before its FFT a block has the record's mean removed and its interior edges tapered to zero
//!   over the `overlap` samples that are discarded, with the smooth ramp
//!   `w(u) = ½ − ½·cos(π·(½ − ½·cos(πu)))`, `u ∈ [0, 1)`.
//!
//! A plain rectangular block would make the FFT see a jump where its ends wrap around, and the
//! Hilbert kernel `2/(πn)` decays so slowly that the jump reaches deep into the kept samples.
//! With the taper the
//! block ends meet smoothly at zero; the error of the kept samples is then the Bedrosian
//! mismatch of a smooth ramp against the band: measured against one full-length FFT on
//! band-limited noise (the unit tests), about 2·10⁻¹³ of full scale for a band at 0.1–0.2 of
//! the sample rate, 6·10⁻¹⁰ for 500–1500 Hz at 51.2 kHz and 7·10⁻⁷ for 100–300 Hz at 51.2 kHz
//! (the ramp spans only about ten periods there; lower bands need a larger `overlap`). In NumPy
//! experiments during development this ramp beat a plain Hann ramp (100 to 1000 times worse)
//! and a C∞ `exp(−1/u)` ramp (8 times worse in the lowest band); a rectangular block (no taper)
//! was at about 3·10⁻⁵.
//!
//! The last block is shifted left so that it ends on the last sample, so every block has the
//! same length and one pair of FFT plans serves the whole recording. A recording of at most
//! `block_len` samples is transformed in one FFT of its own length and matches
//! `scipy.signal.hilbert` exactly.
//!
//! # The envelope's own sample rate
//!
//! The envelope of a signal band-passed to a band of width `B` carries nothing faster than
//! the band is wide: its spectrum lies within about ±B (Bedrosian again, and the skirts of the
//! zero-phase Butterworth response, which is down by 48 dB at one band width from the band's
//! centre and by 80 dB at 1.6 band widths). So the stages after the amplitude, which only
//! read the envelope (the angle histogram, the pass-by-pass counts, the order spectrum), lose
//! nothing by taking every `step`-th sample of it ([`envelope_step`]): the largest power of
//! two at most [`MAX_ENVELOPE_STEP`] that leaves [`ENVELOPE_RATE_PER_HZ`] = 16 samples per
//! second per hertz of band width, eight times the rate of the ±B spectrum. The envelope's
//! largest sample in an interval (the pass-peak statistic) is then within about 0.5 % of the
//! full-rate largest: a peak shaped like `cos(πBt)`, the fastest the band allows, sampled at
//! `16B` is missed by at most half a sample, and `1 − cos(π/32) ≈ 0.005`. (At 8 samples per
//! hertz, 2 %, the dev evaluation lost three of its 111 isolations against full rate; at 16,
//! one.) The paper's band of 261 Hz at 50 kHz keeps every 8th sample; a wide band keeps every
//! sample. The rectified
//! amplitude carries its carrier and is never decimated. The pipeline computes the picked
//! samples only, in the band-pass's own FFT ([`crate::spectral`]).
//!
//! # Conventions and end effects
//!
//! * The input should be band-passed (as the pipeline does): the block taper leaks energy near
//!   DC and near Nyquist into the Hilbert part. The record's mean is removed first (it has no
//!   Hilbert transform), so a constant offset is harmless; slow drifts are not.
//! * The record's own ends are not tapered: near the first and last samples the envelope shows
//!   the end effect of any finite-length Hilbert transform, as `scipy.signal.hilbert` does.
//!   With blocks this effect stays inside the first and last block; interior blocks do not see
//!   the record's ends.
//! * Output has the input's length; an empty input gives an empty output.
//!
//! # Example
//!
//! ```
//! use angle_diag::amplitude::{amplitude, AmplitudeKind};
//!
//! // 50 whole cycles of a cosine of amplitude 2: the envelope is 2 everywhere.
//! let n = 1000;
//! let x: Vec<f64> = (0..n)
//!     .map(|i| 2.0 * (2.0 * std::f64::consts::PI * 50.0 * i as f64 / n as f64).cos())
//!     .collect();
//! let e = amplitude(&x, AmplitudeKind::Envelope);
//! assert!(e.iter().all(|v| (v - 2.0).abs() < 1e-9));
//! let r = amplitude(&x, AmplitudeKind::Abs);
//! assert_eq!(r[0], 2.0);
//! ```

use std::f64::consts::PI;
use std::fmt;
use std::sync::{Arc, OnceLock};

use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex;

use crate::error::DiagnoseError;

/// Which amplitude the histogram averages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AmplitudeKind {
    /// The rectified signal `|x|`.
    Abs,
    /// The magnitude of the analytic signal (Hilbert envelope).
    #[default]
    Envelope,
}

impl AmplitudeKind {
    /// The name used in reports and figures: "envelope" or "rectified".
    pub fn label(self) -> &'static str {
        match self {
            AmplitudeKind::Envelope => "envelope",
            AmplitudeKind::Abs => "rectified",
        }
    }
}

/// The largest envelope step ([`envelope_step`]).
pub const MAX_ENVELOPE_STEP: usize = 64;

/// Envelope samples kept per second per hertz of band width ([`envelope_step`]).
pub const ENVELOPE_RATE_PER_HZ: f64 = 16.0;

/// Every how many samples the amplitude of a signal band-passed to `band_hz` at
/// `sample_rate_hz` is read (see the module docs): for the envelope, the largest power of two
/// `d ≤` [`MAX_ENVELOPE_STEP`] with `sample_rate_hz / d ≥` [`ENVELOPE_RATE_PER_HZ`] `· (hi − lo)`;
/// 1 for the rectified signal and for a band that is not a finite positive interval.
///
/// ```
/// use angle_diag::amplitude::{envelope_step, AmplitudeKind};
/// assert_eq!(envelope_step(AmplitudeKind::Envelope, [3906.0, 4167.0], 50_000.0), 8);
/// assert_eq!(envelope_step(AmplitudeKind::Envelope, [1000.0, 20_000.0], 50_000.0), 1);
/// assert_eq!(envelope_step(AmplitudeKind::Abs, [3906.0, 4167.0], 50_000.0), 1);
/// ```
pub fn envelope_step(kind: AmplitudeKind, band_hz: [f64; 2], sample_rate_hz: f64) -> usize {
    if kind == AmplitudeKind::Abs {
        return 1;
    }
    let width_hz = band_hz[1] - band_hz[0];
    let room = sample_rate_hz / (ENVELOPE_RATE_PER_HZ * width_hz);
    if !(room.is_finite() && width_hz > 0.0) {
        return 1;
    }
    let mut step = 1;
    while 2 * step <= MAX_ENVELOPE_STEP && (2 * step) as f64 <= room {
        step *= 2;
    }
    step
}

/// Every `step`-th sample of `x`, from the first (all of them for a step of 0 or 1).
pub fn every_nth<T: Copy>(x: &[T], step: usize) -> Vec<T> {
    x.iter().step_by(step.max(1)).copied().collect()
}

/// The rectified signal `|x[n]|`.
pub fn rectify(x: &[f64]) -> Vec<f64> {
    x.iter().map(|v| v.abs()).collect()
}

/// The Hilbert envelope `|x + j·H{x}|` with the default [`EnvelopeConfig`].
pub fn envelope(x: &[f64]) -> Vec<f64> {
    if x.len() <= EnvelopeConfig::default().block_len {
        // One FFT of the signal's own length; no need to plan the block FFTs.
        let mut out = vec![0.0; x.len()];
        hilbert_whole(x, &mut out);
        magnitude_in_place(x, &mut out);
        return out;
    }
    let mut detector = EnvelopeDetector::new(EnvelopeConfig::default())
        .expect("the default envelope configuration is valid");
    let mut out = vec![0.0; x.len()];
    detector
        .envelope_into_threads(x, &mut out, crate::parallel::threads())
        .expect("output buffer has the input's length");
    out
}

/// The amplitude of kind `kind` of `x`.
pub fn amplitude(x: &[f64], kind: AmplitudeKind) -> Vec<f64> {
    match kind {
        AmplitudeKind::Abs => rectify(x),
        AmplitudeKind::Envelope => envelope(x),
    }
}

/// Block settings of the Hilbert envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnvelopeConfig {
    /// FFT length of one block, samples. A power of two is fastest. Default 65 536.
    pub block_len: usize,
    /// Samples tapered and discarded at each interior edge of a block. At least 16 and at most
    /// a quarter of `block_len`. Default 4096.
    pub overlap: usize,
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        EnvelopeConfig {
            block_len: 65_536,
            overlap: 4096,
        }
    }
}

/// The block FFTs (forward, inverse) and the rising half of the taper of a configuration.
type Plans = (
    Arc<dyn RealToComplex<f64>>,
    Arc<dyn ComplexToReal<f64>>,
    Vec<f64>,
);

fn plans(config: EnvelopeConfig) -> Plans {
    let mut planner = RealFftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(config.block_len);
    let inverse = planner.plan_fft_inverse(config.block_len);
    let ramp = (0..config.overlap)
        .map(|k| {
            let u = k as f64 / config.overlap as f64;
            let inner = 0.5 - 0.5 * (PI * u).cos();
            0.5 - 0.5 * (PI * inner).cos()
        })
        .collect();
    (forward, inverse, ramp)
}

/// Hilbert transform and envelope in overlapping, tapered blocks, planned once and run on any
/// number of signals (see the module docs for the method).
pub struct EnvelopeDetector {
    config: EnvelopeConfig,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    block: Vec<f64>,
    spectrum: Vec<Complex<f64>>,
    transformed: Vec<f64>,
    scratch_forward: Vec<Complex<f64>>,
    scratch_inverse: Vec<Complex<f64>>,
    /// Rising half of the taper, `overlap` samples, from 0 towards 1.
    ramp: Vec<f64>,
}

impl fmt::Debug for EnvelopeDetector {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EnvelopeDetector")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl EnvelopeDetector {
    /// Tapers the loaded block's interior edges (`left`, `right`: the block has context on
    /// that side) and puts its Hilbert transform into `transformed`. Shared by the one-thread
    /// and the two-thread envelope, so both treat a block alike.
    fn taper_and_transform(&mut self, left: bool, right: bool) {
        if left {
            for (b, w) in self.block.iter_mut().zip(&self.ramp) {
                *b *= w;
            }
        }
        if right {
            for (b, w) in self.block.iter_mut().rev().zip(&self.ramp) {
                *b *= w;
            }
        }
        transform_block(
            self.forward.as_ref(),
            self.inverse.as_ref(),
            &mut self.block,
            &mut self.spectrum,
            &mut self.transformed,
            &mut self.scratch_forward,
            &mut self.scratch_inverse,
        );
    }

    /// Plans the block FFTs.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::Setting`] unless `16 ≤ overlap` and `4·overlap ≤ block_len`.
    pub fn new(config: EnvelopeConfig) -> Result<EnvelopeDetector, DiagnoseError> {
        if config.overlap < 16 {
            return Err(DiagnoseError::Setting {
                name: "overlap",
                value: config.overlap.to_string(),
                expected: "at least 16 samples",
            });
        }
        if config.block_len / 4 < config.overlap {
            return Err(DiagnoseError::Setting {
                name: "block_len",
                value: config.block_len.to_string(),
                expected: "at least four times the overlap",
            });
        }
        let (forward, inverse, ramp) = if config == EnvelopeConfig::default() {
            // The default plans, made once per process: every band the search re-scores and
            // every diagnosis uses them.
            static DEFAULT: OnceLock<Plans> = OnceLock::new();
            let (f, i, r) = DEFAULT.get_or_init(|| plans(EnvelopeConfig::default()));
            (Arc::clone(f), Arc::clone(i), r.clone())
        } else {
            plans(config)
        };
        Ok(EnvelopeDetector {
            block: forward.make_input_vec(),
            spectrum: forward.make_output_vec(),
            transformed: inverse.make_output_vec(),
            scratch_forward: forward.make_scratch_vec(),
            scratch_inverse: inverse.make_scratch_vec(),
            forward,
            inverse,
            config,
            ramp,
        })
    }

    /// The settings this detector was planned with.
    pub fn config(&self) -> EnvelopeConfig {
        self.config
    }

    /// Writes the envelope `√(x² + H{x}²)` of `x` into `out`.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::Setting`] if `out.len() != x.len()`.
    pub fn envelope_into(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), DiagnoseError> {
        self.hilbert_into(x, out)?;
        magnitude_in_place(x, out);
        Ok(())
    }

    /// A detector with this one's FFT plans and taper, and buffers of its own.
    fn fork(&self) -> EnvelopeDetector {
        EnvelopeDetector {
            config: self.config,
            forward: Arc::clone(&self.forward),
            inverse: Arc::clone(&self.inverse),
            block: self.forward.make_input_vec(),
            spectrum: self.forward.make_output_vec(),
            transformed: self.inverse.make_output_vec(),
            scratch_forward: self.forward.make_scratch_vec(),
            scratch_inverse: self.inverse.make_scratch_vec(),
            ramp: self.ramp.clone(),
        }
    }

    /// The blocks of a record of `n` samples, in order, as [`EnvelopeDetector::hilbert_into`]
    /// takes them: (start, end, first sample kept, end of the samples kept).
    fn blocks(&self, n: usize) -> Vec<[usize; 4]> {
        let block_len = self.config.block_len;
        let margin = self.config.overlap;
        let mut blocks = Vec::new();
        let mut written = 0;
        while written < n {
            let start = written.saturating_sub(margin).min(n - block_len);
            let end = start + block_len;
            let keep_end = if end < n { end - margin } else { n };
            blocks.push([start, end, written, keep_end]);
            written = keep_end;
        }
        blocks
    }

    /// The envelope over `blocks` (consecutive, from [`EnvelopeDetector::blocks`]) of `x`
    /// with `mean` removed, into `out`, which holds the samples they keep.
    fn envelope_blocks(&mut self, x: &[f64], mean: f64, blocks: &[[usize; 4]], out: &mut [f64]) {
        let n = x.len();
        let Some(first) = blocks.first() else {
            return;
        };
        let origin = first[2];
        for &[start, end, written, keep_end] in blocks {
            for (b, &v) in self.block.iter_mut().zip(&x[start..end]) {
                *b = v - mean;
            }
            self.taper_and_transform(start > 0, end < n);
            out[written - origin..keep_end - origin]
                .copy_from_slice(&self.transformed[written - start..keep_end - start]);
        }
        magnitude_in_place(&x[origin..origin + out.len()], out);
    }

    /// [`EnvelopeDetector::envelope_into`] with the blocks shared out over two threads when
    /// `threads` ≥ 2: bit for bit the same result (each block is computed alike, wherever it
    /// runs).
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::Setting`] if `out.len() != x.len()`.
    pub fn envelope_into_threads(
        &mut self,
        x: &[f64],
        out: &mut [f64],
        threads: usize,
    ) -> Result<(), DiagnoseError> {
        let n = x.len();
        if threads < 2 || n <= 2 * self.config.block_len || out.len() != n {
            return self.envelope_into(x, out);
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        let blocks = self.blocks(n);
        let (left, right) = blocks.split_at(blocks.len() / 2);
        let (out_left, out_right) = out.split_at_mut(right[0][2]);
        let mut other = self.fork();
        crate::parallel::join(
            threads,
            || self.envelope_blocks(x, mean, left, out_left),
            || other.envelope_blocks(x, mean, right, out_right),
        );
        Ok(())
    }

    /// Writes the Hilbert transform `H{x}` (the imaginary part of the analytic signal) into
    /// `out`.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::Setting`] if `out.len() != x.len()`.
    pub fn hilbert_into(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), DiagnoseError> {
        if out.len() != x.len() {
            return Err(DiagnoseError::Setting {
                name: "out.len()",
                value: out.len().to_string(),
                expected: "an output buffer as long as the input",
            });
        }
        let n = x.len();
        let block_len = self.config.block_len;
        if n <= block_len {
            hilbert_whole(x, out);
            return Ok(());
        }
        let margin = self.config.overlap;
        // Remove the record's mean, not each block's: a tapered constant has a Hilbert transform
        // with slowly decaying tails, so a constant must not enter the blocks, and a block mean
        // of a zero-mean band-passed signal is such a constant (about 10⁻⁵ of full scale for
        // band-limited noise, which measurably spoils the kept samples).
        let mean = x.iter().sum::<f64>() / n as f64;
        let mut written = 0;
        while written < n {
            // Block [start, end): `margin` samples of left context, except at the record's
            // start, and shifted left at the record's end so every block is full length.
            let start = written.saturating_sub(margin).min(n - block_len);
            let end = start + block_len;
            let keep_end = if end < n { end - margin } else { n };

            for (b, &v) in self.block.iter_mut().zip(&x[start..end]) {
                *b = v - mean;
            }
            self.taper_and_transform(start > 0, end < n);
            out[written..keep_end]
                .copy_from_slice(&self.transformed[written - start..keep_end - start]);
            written = keep_end;
        }
        Ok(())
    }
}

/// `h ← √(x² + h²)`: the analytic signal's magnitude from its real and imaginary parts.
fn magnitude_in_place(x: &[f64], h: &mut [f64]) {
    for (o, &v) in h.iter_mut().zip(x) {
        *o = (v * v + *o * *o).sqrt();
    }
}

/// Hilbert transform of a whole signal in one FFT of its own length.
fn hilbert_whole(x: &[f64], out: &mut [f64]) {
    if x.is_empty() {
        return;
    }
    let mut planner = RealFftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(x.len());
    let inverse = planner.plan_fft_inverse(x.len());
    let mut block = x.to_vec();
    let mut spectrum = forward.make_output_vec();
    let mut scratch_forward = forward.make_scratch_vec();
    let mut scratch_inverse = inverse.make_scratch_vec();
    transform_block(
        forward.as_ref(),
        inverse.as_ref(),
        &mut block,
        &mut spectrum,
        out,
        &mut scratch_forward,
        &mut scratch_inverse,
    );
}

/// `out = IDFT(−j·sgn(k)·DFT(block)) / L`. Destroys `block`.
fn transform_block(
    forward: &dyn RealToComplex<f64>,
    inverse: &dyn ComplexToReal<f64>,
    block: &mut [f64],
    spectrum: &mut [Complex<f64>],
    out: &mut [f64],
    scratch_forward: &mut [Complex<f64>],
    scratch_inverse: &mut [Complex<f64>],
) {
    let len = block.len();
    forward
        .process_with_scratch(block, spectrum, scratch_forward)
        .expect("buffers were made by the plan");
    let scale = 1.0 / len as f64;
    // −j·X = (im, −re); DC and, for even lengths, Nyquist carry no Hilbert component.
    for c in spectrum.iter_mut() {
        *c = Complex::new(c.im * scale, -c.re * scale);
    }
    spectrum[0] = Complex::new(0.0, 0.0);
    if len % 2 == 0 {
        let last = spectrum.len() - 1;
        spectrum[last] = Complex::new(0.0, 0.0);
    }
    inverse
        .process_with_scratch(spectrum, out, scratch_inverse)
        .expect("DC and Nyquist bins are real");
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rustfft::FftPlanner;

    fn max_abs(x: &[f64]) -> f64 {
        x.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    fn max_err(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
    }

    /// −j·sgn(k) for DFT bin `k` of `n`: +1 on positive, −1 on negative frequencies, 0 at DC
    /// and Nyquist.
    fn sign(k: usize, n: usize) -> f64 {
        if k == 0 || 2 * k == n {
            0.0
        } else if 2 * k < n {
            1.0
        } else {
            -1.0
        }
    }

    /// Slowest, most obvious reference: the Hilbert transform by a direct O(n²) DFT and inverse.
    fn naive_hilbert(x: &[f64]) -> Vec<f64> {
        let n = x.len();
        let spectrum: Vec<Complex<f64>> = (0..n)
            .map(|k| {
                x.iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        v * Complex::from_polar(1.0, -2.0 * PI * (k * i % n) as f64 / n as f64)
                    })
                    .sum()
            })
            .collect();
        (0..n)
            .map(|i| {
                let sum: Complex<f64> = spectrum
                    .iter()
                    .enumerate()
                    .map(|(k, &c)| {
                        Complex::new(0.0, -sign(k, n))
                            * c
                            * Complex::from_polar(1.0, 2.0 * PI * (k * i % n) as f64 / n as f64)
                    })
                    .sum();
                sum.re / n as f64
            })
            .collect()
    }

    /// Full-length reference: SciPy's `hilbert` recipe with one complex FFT of the whole signal
    /// (double the positive bins, zero the negative ones); returns the imaginary part.
    fn full_fft_hilbert(x: &[f64]) -> Vec<f64> {
        let n = x.len();
        let mut planner = FftPlanner::<f64>::new();
        let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
        planner.plan_fft_forward(n).process(&mut buf);
        for (k, c) in buf.iter_mut().enumerate() {
            let h = if k == 0 || 2 * k == n {
                1.0
            } else if 2 * k < n {
                2.0
            } else {
                0.0
            };
            *c *= h;
        }
        planner.plan_fft_inverse(n).process(&mut buf);
        buf.iter().map(|c| c.im / n as f64).collect()
    }

    /// Band-limited noise: random bins between `lo` and `hi` cycles/sample, exactly periodic,
    /// then faded in and out over `fade` samples so the record starts and ends at zero.
    fn band_noise(n: usize, lo: f64, hi: f64, fade: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut planner = RealFftPlanner::<f64>::new();
        let inverse = planner.plan_fft_inverse(n);
        let mut spectrum = inverse.make_input_vec();
        for (k, c) in spectrum.iter_mut().enumerate() {
            let f = k as f64 / n as f64;
            if f >= lo && f <= hi {
                *c = Complex::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            }
        }
        let mut x = inverse.make_output_vec();
        inverse.process(&mut spectrum, &mut x).unwrap();
        for k in 0..fade {
            let w = 0.5 - 0.5 * (PI * k as f64 / fade as f64).cos();
            x[k] *= w;
            x[n - 1 - k] *= w;
        }
        x
    }

    fn hilbert_with(config: EnvelopeConfig, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        EnvelopeDetector::new(config)
            .unwrap()
            .hilbert_into(x, &mut out)
            .unwrap();
        out
    }

    const SMALL: EnvelopeConfig = EnvelopeConfig {
        block_len: 4096,
        overlap: 512,
    };

    #[test]
    fn references_agree_with_each_other() {
        // The full-length FFT reference against the O(n²) DFT, on even and odd lengths.
        for n in [1, 2, 3, 64, 65, 200, 201] {
            let x: Vec<f64> = {
                let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
                (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
            };
            let err = max_err(&full_fft_hilbert(&x), &naive_hilbert(&x));
            assert!(err < 1e-12, "n = {n}: {err:e}");
        }
    }

    #[test]
    fn single_block_matches_the_naive_dft() {
        for n in [0, 1, 2, 3, 64, 65, 200, 201] {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + n as u64);
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let got = hilbert_with(EnvelopeConfig::default(), &x);
            let err = max_err(&got, &naive_hilbert(&x));
            assert!(err < 1e-12, "n = {n}: {err:e}");
        }
    }

    /// The blocks shared out over two threads give the one-thread envelope, bit for bit, on
    /// lengths with an even and an odd number of blocks and a last block shifted left.
    #[test]
    fn envelope_on_two_threads_equals_one_thread_bit_for_bit() {
        for n in [3 * 4096 + 1, 40_000, 40_001, 100_000] {
            let x = band_noise(n, 0.05, 0.2, 1024, n as u64);
            let mut det = EnvelopeDetector::new(SMALL).unwrap();
            let mut one = vec![0.0; n];
            det.envelope_into(&x, &mut one).unwrap();
            for threads in [1, 2] {
                let mut two = vec![0.0; n];
                det.envelope_into_threads(&x, &mut two, threads).unwrap();
                assert_eq!(two, one, "n = {n}, {threads} threads");
            }
        }
    }

    #[test]
    fn blocks_match_the_full_length_transform() {
        // Interior: away from the test signal's own fade-in and fade-out.
        let cases = [
            (SMALL, 4097, 0.05, 0.2),
            (SMALL, 9000, 0.1, 0.3),
            (SMALL, 40_000, 0.05, 0.45),
            (EnvelopeConfig::default(), 300_000, 0.1, 0.2),
            // A low band, 500-1500 Hz at 51.2 kHz: the hardest case for the taper.
            (
                EnvelopeConfig::default(),
                300_000,
                500.0 / 51_200.0,
                1500.0 / 51_200.0,
            ),
            // And lower still, 100-300 Hz at 51.2 kHz: the ramp spans about ten periods.
            (
                EnvelopeConfig::default(),
                300_000,
                100.0 / 51_200.0,
                300.0 / 51_200.0,
            ),
        ];
        for (i, &(config, n, lo, hi)) in cases.iter().enumerate() {
            let fade = 4 * config.overlap;
            let x = band_noise(n, lo, hi, fade, i as u64);
            let want = full_fft_hilbert(&x);
            let got = hilbert_with(config, &x);
            let scale = max_abs(&want);
            let err = max_err(&got[fade..n - fade], &want[fade..n - fade]);
            assert!(
                err < 1e-6 * scale,
                "case {i}: {:e} of full scale",
                err / scale
            );
        }
    }

    #[test]
    fn envelope_of_a_cosine_is_its_amplitude() {
        // Whole cycles in one block: exact everywhere.
        let n = 5000;
        let x: Vec<f64> = (0..n)
            .map(|i| 1.5 * (2.0 * PI * 321.0 * i as f64 / n as f64 + 0.3).cos())
            .collect();
        let e = envelope(&x);
        assert!(e.iter().all(|v| (v - 1.5).abs() < 1e-9));

        // Many blocks and a frequency with no whole number of cycles: the record's ends show
        // the usual end effect, confined to the first and last block.
        let n = 300_000;
        let w = 2.0 * PI * 0.0613;
        let x: Vec<f64> = (0..n).map(|i| 0.7 * (w * i as f64).cos()).collect();
        let e = envelope(&x);
        let b = EnvelopeConfig::default().block_len;
        let err = e[b..n - b]
            .iter()
            .fold(0.0f64, |m, v| m.max((v - 0.7).abs()));
        assert!(err < 1e-6 * 0.7, "{err:e}");
    }

    #[test]
    fn envelope_of_an_am_signal_is_the_modulation() {
        let n = 300_000;
        let (fc, fm, m) = (0.1, 0.0021, 0.6);
        let modulation = |i: usize| 1.0 + m * (2.0 * PI * fm * i as f64).cos();
        let x: Vec<f64> = (0..n)
            .map(|i| modulation(i) * (2.0 * PI * fc * i as f64).cos())
            .collect();
        let e = envelope(&x);
        let b = EnvelopeConfig::default().block_len;
        let err = (b..n - b).fold(0.0f64, |acc, i| acc.max((e[i] - modulation(i)).abs()));
        assert!(err < 1e-6, "{err:e}");
    }

    #[test]
    fn a_constant_offset_does_not_leak_into_the_hilbert_part() {
        let n = 40_000;
        let x = band_noise(n, 0.1, 0.2, SMALL.overlap, 9);
        let shifted: Vec<f64> = x.iter().map(|v| v + 5.0).collect();
        let a = hilbert_with(SMALL, &x);
        let b = hilbert_with(SMALL, &shifted);
        let scale = max_abs(&a);
        assert!(max_err(&a, &b) < 1e-9 * scale);
    }

    #[test]
    fn kinds_and_rectify() {
        let x = [-2.0, 0.5, -0.0, 3.0];
        assert_eq!(rectify(&x), vec![2.0, 0.5, 0.0, 3.0]);
        assert_eq!(amplitude(&x, AmplitudeKind::Abs), rectify(&x));
        assert_eq!(amplitude(&x, AmplitudeKind::Envelope), envelope(&x));
        assert_eq!(AmplitudeKind::default(), AmplitudeKind::Envelope);
        assert_eq!(
            serde_json::to_string(&AmplitudeKind::Abs).unwrap(),
            "\"abs\""
        );
        assert_eq!(
            serde_json::to_string(&AmplitudeKind::Envelope).unwrap(),
            "\"envelope\""
        );
        assert!(envelope(&[]).is_empty());
        // The envelope never falls below the rectified signal.
        let y = band_noise(10_000, 0.05, 0.3, 100, 3);
        let e = envelope(&y);
        assert!(e.iter().zip(&y).all(|(e, v)| *e >= v.abs()));
    }

    #[test]
    fn invalid_settings_are_rejected() {
        for (block_len, overlap) in [(4096, 8), (4096, 1025), (100, 64)] {
            assert!(matches!(
                EnvelopeDetector::new(EnvelopeConfig { block_len, overlap }),
                Err(DiagnoseError::Setting { .. })
            ));
        }
        let mut d = EnvelopeDetector::new(SMALL).unwrap();
        assert!(matches!(
            d.envelope_into(&[1.0, 2.0], &mut [0.0]),
            Err(DiagnoseError::Setting {
                name: "out.len()",
                ..
            })
        ));
    }

    #[test]
    fn envelope_step_leaves_sixteen_samples_per_hertz_of_band() {
        // 50 kHz / (16 · 261 Hz) = 12.0: the power of two below is 8.
        assert_eq!(
            envelope_step(AmplitudeKind::Envelope, [3906.0, 4167.0], 50_000.0),
            8
        );
        // Narrow bands are capped.
        assert_eq!(
            envelope_step(AmplitudeKind::Envelope, [1000.0, 1010.0], 51_200.0),
            64
        );
        for (band, fs) in [([2000.0, 2600.0], 10_000.0), ([500.0, 700.0], 25_600.0)] {
            let step = envelope_step(AmplitudeKind::Envelope, band, fs);
            let rate = fs / step as f64;
            assert!(rate >= 16.0 * (band[1] - band[0]), "{band:?} {fs}: {step}");
            assert!(
                step == 1 || rate < 32.0 * (band[1] - band[0]),
                "{band:?} {fs}: {step}"
            );
        }
        assert_eq!(
            envelope_step(AmplitudeKind::Envelope, [f64::NAN, 1.0], 1e3),
            1
        );
        assert_eq!(envelope_step(AmplitudeKind::Envelope, [3.0, 1.0], 1e3), 1);
    }
}
