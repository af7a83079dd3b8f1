//! Band-pass and amplitude in one block FFT: the zero-phase Butterworth band-pass, the
//! analytic signal and the picked samples of [`crate::amplitude::envelope_step`], all from
//! each block's spectrum (overlap-save).
//!
//! # The method
//!
//! Forward–backward filtering with a Butterworth cascade `H` (`filtfilt`) is, away from the
//! record's ends, the linear zero-phase filter of frequency response `|H(f)|²` (Gustafsson,
//! "Determining the initial states in forward-backward filtering", IEEE Trans. Signal
//! Processing 44(4), 1996). Its analytic signal (band-passed signal plus `j` times its Hilbert
//! transform, [`crate::amplitude`]) is the linear filter of response `2·|H(f)|²` for
//! `0 < f < f_s/2` and 0 for negative frequencies. Both kernels decay as fast as the
//! cascade's slowest pole (radius `r`, as `n·rⁿ`): `|H|²` is smooth and vanishes at DC and
//! at Nyquist, so the analytic kernel has none of the slow `1/n` tail that a Hilbert
//! transform of a wide-band signal has. So one FFT per block computes both, by overlap-save
//! (Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed., §8.7.3):
//!
//! - the record is cut into blocks of `L` samples that overlap by `2K`, where `K` covers
//!   the kernel down to [`KERNEL_TOLERANCE`] of its peak (`K = 2·ln(tol)/ln(r)`, rounded up
//!   to a multiple of [`crate::amplitude::MAX_ENVELOPE_STEP`]; `L` the larger of 65 536 and
//!   the power of two at least `4K`);
//! - each block's real FFT is multiplied by the analytic response, so the block's circular
//!   convolution equals the linear one on the block's centre `[K, L − K)`, which is kept;
//! - the samples before the record's start and after its end are zeros: the result is the
//!   linear zero-phase filter of the record as it is, with no extension (`filtfilt` extends
//!   the record by its odd reflection; the two differ within `K` samples of each end, where
//!   the diagnosis's end guards and the filter's own transient are).
//!
//! At every `step`-th sample the block's inverse DFT folds to `M = L/step` bins: with `Z[k]`
//! the block's spectrum times the analytic response,
//! `z[step·t] = (1/L) Σ_m Y[m] e^{2πj·m·t/M}` with `Y[m] = Σ_q Z[m + q·M]`, because
//! `e^{2πj·k·step·t/L}` repeats with period `M` in `k`. This is exact for any signal (no band
//! limit is assumed). Only the bins where the response is above 10⁻¹⁶ of its peak are
//! visited: per block one real FFT of `L` samples and one complex FFT of `M`. This replaces
//! the time-domain cascade run forward and backward over every sample, and the envelope's
//! own pair of block FFTs.
//!
//! # Conventions
//! The envelope is `|z|`; the rectified amplitude is `|Re z|` (the band-passed signal itself,
//! at every sample). Tested against the time-domain reference (`filtfilt`, then
//! [`crate::amplitude::amplitude`], then every `step`-th sample) to 10⁻⁸ of the signal's
//! scale away from the ends.
//!
//! Hand-written: overlap-save with a zero-phase response and a folded inverse is a few
//! lines over `realfft`/`rustfft`; no crate offers it.
//!
//! ```
//! use angle_diag::amplitude::AmplitudeKind;
//! use angle_diag::filter::butterworth_bandpass;
//! use angle_diag::spectral::band_amplitude;
//!
//! // A 4 kHz tone of amplitude 2 at 50 kHz, in a band around it: its envelope is 2.
//! let fs = 50_000.0;
//! let x: Vec<f64> = (0..200_000)
//!     .map(|i| 2.0 * (2.0 * std::f64::consts::PI * 4000.0 * i as f64 / fs).sin())
//!     .collect();
//! let filter = butterworth_bandpass(4, 3800.0, 4200.0, fs).unwrap();
//! let env = band_amplitude(&filter, &x, AmplitudeKind::Envelope, 16).unwrap();
//! assert_eq!(env.len(), 200_000 / 16);
//! assert!(env[2000..10_000].iter().all(|e| (e - 2.0).abs() < 1e-6));
//! ```

use std::sync::{Arc, Mutex, OnceLock};

use realfft::{RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex;

use crate::amplitude::{AmplitudeKind, MAX_ENVELOPE_STEP};
use crate::error::DiagnoseError;
use crate::filter::SosFilter;

/// Size of the kernel's tail, relative to its peak, beyond which the blocks' overlap stops.
pub const KERNEL_TOLERANCE: f64 = 1e-10;

/// Shortest block, samples.
const MIN_BLOCK: usize = 1 << 16;

/// Longest kernel half-width covered, samples (a band far narrower than any resonance).
const MAX_KERNEL: usize = 1 << 21;

/// Relative response below which a bin is left out of the fold.
const BIN_FLOOR: f64 = 1e-16;

/// The FFT plans of a block of `len` samples and of its folded inverse of `folded` bins,
/// planned once per process: the band search builds a stream for every band it re-scores,
/// and planning (the twiddle factors) would cost as much as the blocks of a short record.
fn plans(len: usize, folded: usize) -> (Arc<dyn RealToComplex<f64>>, Arc<dyn rustfft::Fft<f64>>) {
    type Planners = (RealFftPlanner<f64>, rustfft::FftPlanner<f64>);
    static PLANNERS: OnceLock<Mutex<Planners>> = OnceLock::new();
    let planners =
        PLANNERS.get_or_init(|| Mutex::new((RealFftPlanner::new(), rustfft::FftPlanner::new())));
    // A poisoned lock only means another thread panicked while planning; the planners'
    // caches are still valid.
    let mut guard = planners.lock().unwrap_or_else(|e| e.into_inner());
    let forward = guard.0.plan_fft_forward(len);
    let inverse = guard.1.plan_fft_inverse(folded);
    (forward, inverse)
}

/// The band-passed amplitude of a stream at every `step`-th sample (see the module docs).
/// Push samples, then finish; the output of the picked samples (stream indices that are
/// multiples of `step`) comes in order.
pub struct BandAmplitudeStream {
    kind: AmplitudeKind,
    step: usize,
    block_len: usize,
    half: usize,
    /// The analytic response of bins `first..first + gain.len()`.
    first: usize,
    gain: Vec<f64>,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn rustfft::Fft<f64>>,
    block: Vec<f64>,
    spectrum: Vec<Complex<f64>>,
    folded: Vec<Complex<f64>>,
    scratch_forward: Vec<Complex<f64>>,
    scratch_inverse: Vec<Complex<f64>>,
    /// Samples from stream index `buf_start` on (never before 0).
    buf: Vec<f64>,
    buf_start: usize,
    /// The next block's first kept sample (its block starts `half` before).
    next: usize,
    /// Samples pushed.
    pushed: usize,
}

impl std::fmt::Debug for BandAmplitudeStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BandAmplitudeStream")
            .field("kind", &self.kind)
            .field("step", &self.step)
            .field("block_len", &self.block_len)
            .field("half", &self.half)
            .finish_non_exhaustive()
    }
}

impl BandAmplitudeStream {
    /// A stream of amplitude `kind` of the signal filtered forward and backward by `filter`,
    /// at every `step`-th sample (rounded down to a power of two at most
    /// [`MAX_ENVELOPE_STEP`]; 1 for the rectified amplitude, which needs every sample).
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::Setting`] for a filter with a pole on or outside the unit circle.
    pub fn new(
        filter: &SosFilter,
        kind: AmplitudeKind,
        step: usize,
    ) -> Result<Self, DiagnoseError> {
        let step = match kind {
            AmplitudeKind::Abs => 1,
            AmplitudeKind::Envelope => {
                let mut s = 1;
                while 2 * s <= step.min(MAX_ENVELOPE_STEP) {
                    s *= 2;
                }
                s
            }
        };
        let r = filter.max_pole_radius();
        if !(r.is_finite() && r < 1.0) {
            return Err(DiagnoseError::Setting {
                name: "band-pass filter",
                value: format!("largest pole radius {r}"),
                expected: "a stable filter (all poles inside the unit circle)",
            });
        }
        let kernel = if r <= 0.0 {
            1.0
        } else {
            2.0 * KERNEL_TOLERANCE.ln() / r.ln()
        };
        let half = (kernel.ceil() as usize)
            .clamp(1, MAX_KERNEL)
            .next_multiple_of(MAX_ENVELOPE_STEP);
        let block_len = MIN_BLOCK.max((4 * half).next_power_of_two());
        let fs = filter.sample_rate_hz();
        let bins = block_len / 2 + 1;
        let full: Vec<f64> = (0..bins)
            .map(|k| {
                let h = filter.response(k as f64 * fs / block_len as f64).norm_sqr();
                let weight = if k == 0 || k == bins - 1 { 1.0 } else { 2.0 };
                weight * h
            })
            .collect();
        let peak = full.iter().cloned().fold(0.0, f64::max);
        let floor = BIN_FLOOR * peak;
        let first = full.iter().position(|&g| g > floor).unwrap_or(0);
        let last = full.iter().rposition(|&g| g > floor).unwrap_or(0);
        let gain = full[first..=last.max(first)].to_vec();
        let (forward, inverse) = plans(block_len, block_len / step);
        Ok(Self {
            kind,
            step,
            block_len,
            half,
            first,
            gain,
            block: forward.make_input_vec(),
            spectrum: forward.make_output_vec(),
            scratch_forward: forward.make_scratch_vec(),
            folded: vec![Complex::new(0.0, 0.0); block_len / step],
            scratch_inverse: vec![Complex::new(0.0, 0.0); inverse.get_inplace_scratch_len()],
            forward,
            inverse,
            buf: Vec::new(),
            buf_start: 0,
            next: 0,
            pushed: 0,
        })
    }

    /// The step actually used: every how many samples one amplitude is given.
    pub fn step(&self) -> usize {
        self.step
    }

    /// Samples of overlap on each side of a block (the kernel's half-width).
    pub fn overlap(&self) -> usize {
        self.half
    }

    /// Takes the next samples and appends the amplitudes of the picked samples that are now
    /// final.
    pub fn push(&mut self, x: &[f64], out: &mut Vec<f64>) {
        self.buf.extend_from_slice(x);
        self.pushed += x.len();
        let hop = self.block_len - 2 * self.half;
        // A block is complete once its last sample has arrived.
        while self.next + hop + self.half <= self.pushed {
            self.run_block(out);
        }
        self.trim();
    }

    /// Ends the stream and appends the remaining amplitudes (the record continues with zeros).
    pub fn finish(&mut self, out: &mut Vec<f64>) {
        while self.next < self.pushed {
            self.run_block(out);
        }
        self.buf.clear();
    }

    /// Drops the samples no later block reads.
    fn trim(&mut self) {
        let keep_from = self.next.saturating_sub(self.half);
        if keep_from > self.buf_start + self.block_len {
            self.buf.drain(..keep_from - self.buf_start);
            self.buf_start = keep_from;
        }
    }

    /// The block whose kept samples start at `next`: loads it (zeros outside the record),
    /// filters it in its spectrum, and appends its kept picked amplitudes.
    fn run_block(&mut self, out: &mut Vec<f64>) {
        let (l, half, step) = (self.block_len, self.half, self.step);
        let hop = l - 2 * half;
        // Block [start, start + l) in stream indices, possibly starting before 0.
        let start = self.next as i64 - half as i64;
        self.block.fill(0.0);
        let lo = start.max(self.buf_start as i64);
        let hi = (start + l as i64).min(self.pushed as i64);
        if hi > lo {
            let (src, dst) = ((lo as usize - self.buf_start), (lo - start) as usize);
            let len = (hi - lo) as usize;
            self.block[dst..dst + len].copy_from_slice(&self.buf[src..src + len]);
        }
        self.forward
            .process_with_scratch(
                &mut self.block,
                &mut self.spectrum,
                &mut self.scratch_forward,
            )
            .expect("buffers were made by the plan");
        let m = self.folded.len();
        self.folded.fill(Complex::new(0.0, 0.0));
        // Bin k goes to k mod m; the index wraps as k counts up (no division per bin).
        let mut j = self.first % m;
        for (&x, &g) in self.spectrum[self.first..].iter().zip(&self.gain) {
            self.folded[j] += x * g;
            j += 1;
            if j == m {
                j = 0;
            }
        }
        self.inverse
            .process_with_scratch(&mut self.folded, &mut self.scratch_inverse);
        let scale = 1.0 / l as f64;
        // Kept: block offsets [half, half + hop), clipped to the record; all multiples of
        // `step` (half and hop are), so offset `o` is folded bin `o / step`.
        let end = (half + hop).min((self.pushed as i64 - start) as usize);
        let bins = half / step..end.div_ceil(step);
        match self.kind {
            AmplitudeKind::Envelope => out.extend(
                self.folded[bins]
                    .iter()
                    .map(|z| (z.re * z.re + z.im * z.im).sqrt() * scale),
            ),
            AmplitudeKind::Abs => out.extend(self.folded[bins].iter().map(|z| z.re.abs() * scale)),
        }
        self.next += hop;
    }
}

/// The band-passed amplitude of a whole record at every `step`-th sample: a
/// [`BandAmplitudeStream`] over it (the same values as streamed).
///
/// # Errors
///
/// As [`BandAmplitudeStream::new`].
pub fn band_amplitude(
    filter: &SosFilter,
    x: &[f64],
    kind: AmplitudeKind,
    step: usize,
) -> Result<Vec<f64>, DiagnoseError> {
    let mut stream = BandAmplitudeStream::new(filter, kind, step)?;
    let mut out = Vec::with_capacity(x.len().div_ceil(stream.step()));
    for piece in x.chunks(MIN_BLOCK) {
        stream.push(piece, &mut out);
    }
    stream.finish(&mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::amplitude::{amplitude, every_nth};
    use crate::filter::butterworth_bandpass;

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = crate::testutil::uniform_lcg(seed);
        (0..n).map(|_| 2.0 * rng() - 1.0).collect()
    }

    /// The analytic signal's amplitude by one FFT of the whole record, zero-padded by
    /// `pad` on each side: the linear zero-phase filter, obviously (and slowly) computed.
    fn whole_record(filter: &SosFilter, x: &[f64], kind: AmplitudeKind, pad: usize) -> Vec<f64> {
        let len = x.len() + 2 * pad;
        let mut z: Vec<Complex<f64>> = vec![Complex::new(0.0, 0.0); len];
        for (c, &v) in z[pad..].iter_mut().zip(x) {
            c.re = v;
        }
        let mut planner = rustfft::FftPlanner::<f64>::new();
        planner.plan_fft_forward(len).process(&mut z);
        let fs = filter.sample_rate_hz();
        for (k, c) in z.iter_mut().enumerate() {
            let weight = if k == 0 || 2 * k == len {
                1.0
            } else if 2 * k < len {
                2.0
            } else {
                0.0
            };
            *c *= weight * filter.response(k as f64 * fs / len as f64).norm_sqr();
        }
        planner.plan_fft_inverse(len).process(&mut z);
        z[pad..pad + x.len()]
            .iter()
            .map(|c| match kind {
                AmplitudeKind::Envelope => c.norm() / len as f64,
                AmplitudeKind::Abs => c.re.abs() / len as f64,
            })
            .collect()
    }

    fn max_err(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    }

    /// The blocks against one FFT of the whole zero-padded record: white noise with strong
    /// impulses (hits), narrow and wide bands, several steps, every sample to 10⁻⁹ of the
    /// scale, the ends included.
    #[test]
    fn blocks_equal_one_fft_of_the_whole_record() {
        let fs = 50_000.0;
        let n = 400_003;
        let mut x = noise(n, 7);
        for i in (5000..n).step_by(37_001) {
            x[i] += 40.0;
        }
        for (band, kind, step) in [
            ([3906.0, 4167.0], AmplitudeKind::Envelope, 16),
            ([3906.0, 4167.0], AmplitudeKind::Envelope, 1),
            ([1000.0, 20_000.0], AmplitudeKind::Envelope, 1),
            ([2000.0, 6000.0], AmplitudeKind::Envelope, 4),
            ([2000.0, 6000.0], AmplitudeKind::Abs, 1),
        ] {
            let filter = butterworth_bandpass(4, band[0], band[1], fs).unwrap();
            let fast = band_amplitude(&filter, &x, kind, step).unwrap();
            let pad = BandAmplitudeStream::new(&filter, kind, step)
                .unwrap()
                .overlap();
            let reference = every_nth(&whole_record(&filter, &x, kind, 2 * pad), step);
            assert_eq!(fast.len(), reference.len(), "{band:?} {kind:?} {step}");
            let scale = reference.iter().cloned().fold(0.0, f64::max);
            let err = max_err(&fast, &reference);
            assert!(
                err <= 1e-9 * scale,
                "{band:?} {kind:?} {step}: {err:e} of {scale}"
            );
        }
    }

    /// Against the time-domain pipeline it replaces: `filtfilt`, then the amplitude
    /// ([`crate::amplitude::amplitude`], one FFT for a record this short), every `step`-th
    /// sample. The record fades in and out, and the comparison leaves out the filter's
    /// transient at each end, where `filtfilt` cuts its forward pass's ringing off.
    #[test]
    fn spectral_band_amplitude_equals_filtfilt_then_amplitude() {
        let fs = 50_000.0;
        let n = 60_000;
        let mut x = noise(n, 11);
        for i in (3000..n).step_by(9_001) {
            x[i] += 30.0;
        }
        let fade = 12_000;
        for k in 0..fade {
            let w = 0.5 - 0.5 * (std::f64::consts::PI * k as f64 / fade as f64).cos();
            x[k] *= w;
            x[n - 1 - k] *= w;
        }
        for (band, kind, step) in [
            ([3906.0, 4167.0], AmplitudeKind::Envelope, 16),
            ([2000.0, 6000.0], AmplitudeKind::Envelope, 4),
            ([2000.0, 6000.0], AmplitudeKind::Abs, 1),
        ] {
            let filter = butterworth_bandpass(4, band[0], band[1], fs).unwrap();
            let reference = every_nth(&amplitude(&filter.filtfilt(&x).unwrap(), kind), step);
            let fast = band_amplitude(&filter, &x, kind, step).unwrap();
            assert_eq!(fast.len(), reference.len(), "{band:?} {kind:?} {step}");
            let scale = reference.iter().cloned().fold(0.0, f64::max);
            // Away from the ends, where `filtfilt` cuts its forward pass's ringing off.
            let edge = filter.transient_len(1e-12).div_ceil(step);
            let m = fast.len();
            let err = max_err(&fast[edge..m - edge], &reference[edge..m - edge]);
            assert!(
                err <= 1e-8 * scale,
                "{band:?} {kind:?} {step}: {err:e} of {scale}"
            );
        }
    }

    /// Pushed in pieces of any size, the stream gives the same bits as one push, and a record
    /// shorter than one block still gets every picked sample.
    #[test]
    fn pieces_do_not_change_the_stream() {
        let fs = 20_000.0;
        let filter = butterworth_bandpass(4, 2000.0, 2600.0, fs).unwrap();
        for n in [1, 999, 70_001, 300_000] {
            let x = noise(n, n as u64);
            let whole = band_amplitude(&filter, &x, AmplitudeKind::Envelope, 8).unwrap();
            assert_eq!(whole.len(), n.div_ceil(8));
            let mut s = BandAmplitudeStream::new(&filter, AmplitudeKind::Envelope, 8).unwrap();
            let mut out = Vec::new();
            for piece in x.chunks(7_919) {
                s.push(piece, &mut out);
            }
            s.finish(&mut out);
            assert_eq!(out, whole, "n {n}");
        }
    }

    #[test]
    fn steps_are_powers_of_two_and_the_rectified_amplitude_reads_every_sample() {
        let filter = butterworth_bandpass(4, 2000.0, 2600.0, 20_000.0).unwrap();
        let s = BandAmplitudeStream::new(&filter, AmplitudeKind::Envelope, 12).unwrap();
        assert_eq!(s.step(), 8);
        assert_eq!(s.overlap() % MAX_ENVELOPE_STEP, 0);
        let s = BandAmplitudeStream::new(&filter, AmplitudeKind::Abs, 12).unwrap();
        assert_eq!(s.step(), 1);
        let s = BandAmplitudeStream::new(&filter, AmplitudeKind::Envelope, 1000).unwrap();
        assert_eq!(s.step(), MAX_ENVELOPE_STEP);
    }
}
