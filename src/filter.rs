//! Butterworth filter design as second-order sections, and causal and zero-phase filtering.
//!
//! The diagnosis band-passes the acceleration around a structural resonance before taking its
//! amplitude (paper, section 2: "band-pass filtering around the excited resonance"). This module
//! designs that filter and runs it.
//!
//! # Design
//!
//! The design follows SciPy's `scipy.signal.butter(N, Wn, btype, output='sos')` step by step, so
//! that the coefficients agree with SciPy's to rounding (checked against fixtures from
//! `scripts/make_filter_fixtures.py`):
//!
//! 1. Analog prototype: the `N` poles of the normalised Butterworth low-pass,
//!    `p_m = −exp(jπm / 2N)`, `m = −N+1, −N+3, …, N−1`, no finite zeros, gain 1
//!    (Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed., §7.2.3).
//! 2. Pre-warping: each edge `f` becomes the analog frequency `Ω = 2·f_s'·tan(π·W/f_s')` with
//!    `W = f / (f_s/2)` and SciPy's normalised rate `f_s' = 2`, so the bilinear transform maps
//!    it exactly back to `f` (O&S eq. 7.26).
//! 3. Frequency transform: low-pass `s → s/Ω_c`, high-pass `s → Ω_c/s`, band-pass
//!    `s → (s² + Ω_0²)/(s·B)` with `Ω_0 = √(Ω_lo·Ω_hi)` and `B = Ω_hi − Ω_lo`
//!    (O&S §7.4; SciPy `lp2lp_zpk`, `lp2hp_zpk`, `lp2bp_zpk`). A band-pass of order `N`
//!    therefore has `2N` poles, `N` zeros at `s = 0` and `N` at infinity.
//! 4. Bilinear transform `z = (2f_s' + s)/(2f_s' − s)`; zeros at infinity land on `z = −1`.
//! 5. Pairing into sections with SciPy's `zpk2sos(pairing='nearest')` rule: the pole closest to
//!    the unit circle goes last, each pole pair takes the zeros nearest to it, and the overall
//!    gain goes into the first section. Odd orders get a pole and a zero at the origin so every
//!    section is second order (`b2 = a2 = 0` in that section).
//!
//! Sections use SciPy's layout `[b0, b1, b2, 1, a1, a2]`, each section being
//! `H_k(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
//!
//! # Running the sections
//!
//! Each section runs as a direct-form-II-transposed biquad from the `biquad` crate, whose
//! `Coefficients` use the same sign convention for `a1`, `a2` as SciPy and whose state `s1, s2`
//! is SciPy's `zi[0], zi[1]`. The cascade is processed sample-major (each sample passes through
//! every section before the next sample is read): the sections' recursions are then independent
//! chains the CPU can overlap, where section-major processing serialises on one recursion at a
//! time. For up to ten sections the state lives in a fixed-size local array so it stays in
//! registers. Measured with `benches/filter.rs` (2²⁰ samples, a shared and loaded 2-core
//! machine, so absolute figures are low): 4 sections ran at 112 M samples/s sample-major with
//! the fixed array, 94 M/s sample-major with the state in a slice and 43 M/s section-major;
//! 8 sections at 54, 45 and 15 M/s. Only for 2 sections was section-major ahead (160 against
//! 110 M/s), too small a case to justify a second code path. Nothing allocates per sample.
//!
//! One cascade is bound by the arithmetic of its sections' recursions, which a single signal
//! cannot spread over vector lanes. Two independent signals can: [`SosFilter::filtfilt_pair_into`]
//! runs two cascades in lockstep with each lane's coefficients and state side by side, so each
//! step compiles to two-wide vector instructions, with the same operations in the same order
//! as the `biquad` step (results identical, tested). `benches/filter.rs` on the loaded 2-core
//! machine (load 6–7): order 4, 92 M samples/s for the pair against 57 M/s for one
//! `filtfilt`. The diagnosis itself applies the same zero-phase response in the frequency
//! domain ([`crate::spectral`]), which is tested against these time-domain filters.
//!
//! # Zero-phase filtering
//!
//! [`SosFilter::filtfilt`] reproduces SciPy's `sosfiltfilt` with its defaults (Gustafsson's
//! forward–backward method with steady-state initial conditions; F. Gustafsson, "Determining the
//! initial states in forward-backward filtering", IEEE Trans. Signal Process. 44(4), 1996):
//!
//! * the signal is extended at each end by an odd reflection of `pad_len` samples,
//!   `2·x[0] − x[k]` on the left and `2·x[n−1] − x[n−1−k]` on the right, with
//!   `pad_len = 3·(2·n_sections + 1 − m)` where `m` counts sections with `b2 = a2 = 0`
//!   (SciPy's `ntaps` correction);
//! * each section starts in the steady state of a unit step (SciPy `sosfilt_zi`), scaled by the
//!   first sample of the extended signal, for the forward pass, and by the last forward output
//!   for the backward pass;
//! * the padding is stripped. The signal must be longer than `pad_len`
//!   ([`SosFilter::min_len`]), as in SciPy; shorter signals give [`DiagnoseError::TooShort`].
//!
//! The result has zero phase and magnitude response `|H(f)|²`, so the −3 dB edges of the design
//! become −6 dB edges after `filtfilt`.
//!
//! # Conventions
//!
//! Frequencies are in Hz and must satisfy `0 < f < f_s/2`; band-pass edges `0 < lo < hi < f_s/2`.
//! `order` is SciPy's `N`: 1 to 10. The filter does not check its input for NaN or infinity; the
//! pipeline validates the recording before filtering.
//!
//! # Example
//!
//! ```
//! use angle_diag::filter::{bandpass_centre_hz, butterworth_bandpass};
//!
//! let fs = 20_000.0;
//! let bp = butterworth_bandpass(4, 2000.0, 4000.0, fs).unwrap();
//! assert_eq!(bp.sections().len(), 4);
//! // Unit gain at the band centre, −3 dB at the edges.
//! let centre = bandpass_centre_hz(2000.0, 4000.0, fs);
//! assert!((bp.response(centre).norm() - 1.0).abs() < 1e-9);
//! assert!((bp.response(2000.0).norm() - 0.5f64.sqrt()).abs() < 1e-9);
//!
//! let x: Vec<f64> = (0..2000).map(|i| (i as f64 * 0.3).sin()).collect();
//! let y = bp.filtfilt(&x).unwrap();
//! assert_eq!(y.len(), x.len());
//! ```

use std::f64::consts::PI;

use biquad::{Biquad, Coefficients, DirectForm2Transposed};
use rustfft::num_complex::Complex;

use crate::error::DiagnoseError;

/// Highest Butterworth order accepted by the design functions.
pub const MAX_ORDER: usize = 10;

type C64 = Complex<f64>;
type Section = DirectForm2Transposed<f64>;

/// A cascade of second-order IIR sections at a known sample rate.
///
/// Sections use SciPy's layout `[b0, b1, b2, 1, a1, a2]`. Build one with
/// [`butterworth_bandpass`], [`butterworth_lowpass`], [`butterworth_highpass`] or
/// [`SosFilter::from_sections`]; it is immutable and can filter any number of signals.
#[derive(Debug, Clone, PartialEq)]
pub struct SosFilter {
    sections: Vec<[f64; 6]>,
    sample_rate_hz: f64,
    /// Steady-state step response of each section (SciPy `sosfilt_zi`), per unit input.
    zi: Vec<[f64; 2]>,
    /// Samples of odd extension at each end for `filtfilt`.
    pad_len: usize,
}

/// Band-pass Butterworth filter of order `order` (2·`order` poles, `order` sections) with
/// −3 dB edges `lo_hz` and `hi_hz`, as SciPy's `butter(order, [lo, hi], 'bandpass', fs=…)`.
///
/// # Errors
///
/// [`DiagnoseError::FilterOrder`] unless `1 ≤ order ≤ 10`; [`DiagnoseError::Band`] unless
/// `0 < lo_hz < hi_hz < sample_rate_hz / 2` with all values finite;
/// [`DiagnoseError::Setting`] if the sample rate is not a finite positive number.
pub fn butterworth_bandpass(
    order: usize,
    lo_hz: f64,
    hi_hz: f64,
    sample_rate_hz: f64,
) -> Result<SosFilter, DiagnoseError> {
    check_order(order)?;
    check_rate(sample_rate_hz)?;
    let nyquist_hz = sample_rate_hz / 2.0;
    let valid = lo_hz.is_finite()
        && hi_hz.is_finite()
        && lo_hz > 0.0
        && lo_hz < hi_hz
        && hi_hz < nyquist_hz;
    if !valid {
        return Err(DiagnoseError::Band {
            lo_hz,
            hi_hz,
            sample_rate_hz,
            nyquist_hz,
        });
    }
    let lo = prewarp(lo_hz, sample_rate_hz);
    let hi = prewarp(hi_hz, sample_rate_hz);
    let zpk = lowpass_to_bandpass(butter_prototype(order), (lo * hi).sqrt(), hi - lo);
    Ok(SosFilter::from_zpk(bilinear(zpk), sample_rate_hz))
}

/// Low-pass Butterworth filter of order `order` with −3 dB cutoff `cutoff_hz`, as SciPy's
/// `butter(order, cutoff, 'lowpass', fs=…)`.
///
/// # Errors
///
/// [`DiagnoseError::FilterOrder`] unless `1 ≤ order ≤ 10`; [`DiagnoseError::Setting`] unless
/// `0 < cutoff_hz < sample_rate_hz / 2` and the sample rate is a finite positive number.
pub fn butterworth_lowpass(
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
) -> Result<SosFilter, DiagnoseError> {
    check_order(order)?;
    check_rate(sample_rate_hz)?;
    check_cutoff(cutoff_hz, sample_rate_hz)?;
    let zpk = lowpass_to_lowpass(butter_prototype(order), prewarp(cutoff_hz, sample_rate_hz));
    Ok(SosFilter::from_zpk(bilinear(zpk), sample_rate_hz))
}

/// High-pass Butterworth filter of order `order` with −3 dB cutoff `cutoff_hz`, as SciPy's
/// `butter(order, cutoff, 'highpass', fs=…)`.
///
/// # Errors
///
/// As [`butterworth_lowpass`].
pub fn butterworth_highpass(
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
) -> Result<SosFilter, DiagnoseError> {
    check_order(order)?;
    check_rate(sample_rate_hz)?;
    check_cutoff(cutoff_hz, sample_rate_hz)?;
    let zpk = lowpass_to_highpass(butter_prototype(order), prewarp(cutoff_hz, sample_rate_hz));
    Ok(SosFilter::from_zpk(bilinear(zpk), sample_rate_hz))
}

/// The frequency at which a Butterworth band-pass with edges `lo_hz`, `hi_hz` has unit gain,
/// Hz: the digital image of the analog centre `Ω_0 = √(Ω_lo·Ω_hi)`,
/// `f_0 = (f_s/π)·atan(√(tan(π·lo/f_s)·tan(π·hi/f_s)))`. It lies slightly above the geometric
/// mean `√(lo·hi)` because the bilinear transform compresses high frequencies.
pub fn bandpass_centre_hz(lo_hz: f64, hi_hz: f64, sample_rate_hz: f64) -> f64 {
    let t = |f: f64| (PI * f / sample_rate_hz).tan();
    sample_rate_hz / PI * (t(lo_hz) * t(hi_hz)).sqrt().atan()
}

impl SosFilter {
    /// A filter from explicit sections in SciPy's layout `[b0, b1, b2, a0, a1, a2]`. Each section
    /// is divided through by its `a0`.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::Setting`] if there are no sections, a coefficient is not finite or an
    /// `a0` is zero, or the sample rate is not a finite positive number.
    pub fn from_sections(
        sections: &[[f64; 6]],
        sample_rate_hz: f64,
    ) -> Result<SosFilter, DiagnoseError> {
        check_rate(sample_rate_hz)?;
        if sections.is_empty() {
            return Err(DiagnoseError::Setting {
                name: "sections",
                value: "[]".to_string(),
                expected: "at least one second-order section",
            });
        }
        let mut normalised = Vec::with_capacity(sections.len());
        for s in sections {
            if s.iter().any(|c| !c.is_finite()) || s[3] == 0.0 {
                return Err(DiagnoseError::Setting {
                    name: "sections",
                    value: format!("{s:?}"),
                    expected: "finite coefficients [b0, b1, b2, a0, a1, a2] with a0 != 0",
                });
            }
            let a0 = s[3];
            normalised.push([s[0] / a0, s[1] / a0, s[2] / a0, 1.0, s[4] / a0, s[5] / a0]);
        }
        Ok(SosFilter::new(normalised, sample_rate_hz))
    }

    fn new(sections: Vec<[f64; 6]>, sample_rate_hz: f64) -> SosFilter {
        let zi = steady_state(&sections);
        // SciPy's sosfiltfilt: ntaps = 2·n_sections + 1, less one per section that is really
        // first order (b2 = 0 and a2 = 0), and pads by 3·ntaps.
        let b2_zero = sections.iter().filter(|s| s[2] == 0.0).count();
        let a2_zero = sections.iter().filter(|s| s[5] == 0.0).count();
        let ntaps = 2 * sections.len() + 1 - b2_zero.min(a2_zero);
        SosFilter {
            sections,
            sample_rate_hz,
            zi,
            pad_len: 3 * ntaps,
        }
    }

    fn from_zpk(zpk: Zpk, sample_rate_hz: f64) -> SosFilter {
        SosFilter::new(zpk_to_sos_nearest(zpk), sample_rate_hz)
    }

    /// The sections, SciPy layout `[b0, b1, b2, 1, a1, a2]`, in processing order.
    pub fn sections(&self) -> &[[f64; 6]] {
        &self.sections
    }

    /// The sample rate the filter was designed for, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }

    /// Samples of odd extension added at each end by [`SosFilter::filtfilt`].
    pub fn pad_len(&self) -> usize {
        self.pad_len
    }

    /// Fewest samples [`SosFilter::filtfilt`] accepts: `pad_len + 1`, as in SciPy.
    pub fn min_len(&self) -> usize {
        self.pad_len + 1
    }

    /// Frequency response `H(e^{jω})`, `ω = 2π·freq_hz / sample_rate_hz`, of the causal cascade.
    pub fn response(&self, freq_hz: f64) -> Complex<f64> {
        let w = 2.0 * PI * freq_hz / self.sample_rate_hz;
        let z1 = C64::from_polar(1.0, -w); // z⁻¹
        let z2 = z1 * z1;
        self.sections.iter().fold(C64::new(1.0, 0.0), |h, s| {
            h * (s[0] + z1 * s[1] + z2 * s[2]) / (s[3] + z1 * s[4] + z2 * s[5])
        })
    }

    /// Causal filtering from zero initial state (SciPy `sosfilt` without `zi`).
    pub fn filter(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        self.filter_in_place(&mut y);
        y
    }

    /// Causal filtering in place from zero initial state.
    pub fn filter_in_place(&self, buf: &mut [f64]) {
        let mut state = self.states();
        run_cascade(&mut state, buf.iter_mut());
    }

    /// Zero-phase forward–backward filtering with SciPy `sosfiltfilt` semantics (see the module
    /// docs). Returns a signal of the same length.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::TooShort`] if `x.len() < self.min_len()`.
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>, DiagnoseError> {
        let mut out = vec![0.0; x.len()];
        self.filtfilt_into(x, &mut out)?;
        Ok(out)
    }

    /// As [`SosFilter::filtfilt`], writing into a caller-owned buffer of the same length as `x`.
    ///
    /// Only `out` and two buffers of `pad_len` samples are used: the padding is generated on the
    /// fly and the backward pass stops at the start of `x`, because the backward output over the
    /// left padding is discarded anyway. The arithmetic is the same as filtering the full
    /// extended signal.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::TooShort`] if `x.len() < self.min_len()`;
    /// [`DiagnoseError::Setting`] if `out.len() != x.len()`.
    pub fn filtfilt_into(&self, x: &[f64], out: &mut [f64]) -> Result<(), DiagnoseError> {
        let n = x.len();
        if n < self.min_len() {
            return Err(DiagnoseError::TooShort {
                samples: n,
                needed: self.min_len(),
            });
        }
        if out.len() != n {
            return Err(DiagnoseError::Setting {
                name: "out.len()",
                value: out.len().to_string(),
                expected: "an output buffer as long as the input",
            });
        }
        let pad = self.pad_len;
        // Odd extension, SciPy `odd_ext`: left[k] = 2·x[0] − x[pad − k], k = 0..pad;
        // right[k] = 2·x[n−1] − x[n−2−k].
        let mut left: Vec<f64> = (0..pad).map(|k| 2.0 * x[0] - x[pad - k]).collect();
        let mut right: Vec<f64> = (0..pad).map(|k| 2.0 * x[n - 1] - x[n - 2 - k]).collect();

        let first = if pad > 0 { left[0] } else { x[0] };
        let mut state = self.states_scaled(first);
        run_cascade(&mut state, left.iter_mut());
        out.copy_from_slice(x);
        run_cascade(&mut state, out.iter_mut());
        run_cascade(&mut state, right.iter_mut());

        let last = if pad > 0 { right[pad - 1] } else { out[n - 1] };
        let mut state = self.states_scaled(last);
        run_cascade(&mut state, right.iter_mut().rev());
        run_cascade(&mut state, out.iter_mut().rev());
        Ok(())
    }

    /// [`SosFilter::filtfilt_into`] of two signals at once, in lockstep: `filters[l]` filters
    /// `x[l]` into `out[l]`. The two filters must have the same number of sections and the two
    /// signals the same length. The result is bit for bit that of two calls of
    /// [`SosFilter::filtfilt_into`] (same operations in the same order), but each step
    /// advances two independent recursions, which the CPU overlaps: one recursion is bound by
    /// the latency of its multiply–add chain, not by arithmetic throughput (see the module
    /// docs for the figures).
    ///
    /// # Errors
    ///
    /// As [`SosFilter::filtfilt_into`]; [`DiagnoseError::Setting`] for filters of different
    /// section counts or signals of different lengths.
    pub fn filtfilt_pair_into(
        filters: [&SosFilter; 2],
        x: [&[f64]; 2],
        out: [&mut [f64]; 2],
    ) -> Result<(), DiagnoseError> {
        let [f0, f1] = filters;
        let n = x[0].len();
        if f0.sections.len() != f1.sections.len() || f0.pad_len != f1.pad_len || x[1].len() != n {
            return Err(DiagnoseError::Setting {
                name: "filter pair",
                value: format!(
                    "{} and {} sections, {} and {} samples",
                    f0.sections.len(),
                    f1.sections.len(),
                    n,
                    x[1].len()
                ),
                expected: "two filters of the same order and two signals of the same length",
            });
        }
        for (f, o) in [f0, f1].into_iter().zip(out.iter()) {
            if n < f.min_len() {
                return Err(DiagnoseError::TooShort {
                    samples: n,
                    needed: f.min_len(),
                });
            }
            if o.len() != n {
                return Err(DiagnoseError::Setting {
                    name: "out.len()",
                    value: o.len().to_string(),
                    expected: "an output buffer as long as the input",
                });
            }
        }
        let pad = f0.pad_len;
        let [out0, out1] = out;
        // The same odd extension and initial states as `filtfilt_into`, per lane.
        let ext = |x: &[f64]| -> (Vec<f64>, Vec<f64>) {
            (
                (0..pad).map(|k| 2.0 * x[0] - x[pad - k]).collect(),
                (0..pad).map(|k| 2.0 * x[n - 1] - x[n - 2 - k]).collect(),
            )
        };
        let (mut left0, mut right0) = ext(x[0]);
        let (mut left1, mut right1) = ext(x[1]);
        let first = |left: &[f64], x: &[f64]| if pad > 0 { left[0] } else { x[0] };
        let mut lanes = PairCascade::new([f0, f1], [first(&left0, x[0]), first(&left1, x[1])]);
        lanes.run(&mut left0, &mut left1, false);
        out0.copy_from_slice(x[0]);
        out1.copy_from_slice(x[1]);
        lanes.run(out0, out1, false);
        lanes.run(&mut right0, &mut right1, false);

        let last = |right: &[f64], o: &[f64]| if pad > 0 { right[pad - 1] } else { o[n - 1] };
        let mut lanes = PairCascade::new([f0, f1], [last(&right0, out0), last(&right1, out1)]);
        lanes.run(&mut right0, &mut right1, true);
        lanes.run(out0, out1, true);
        Ok(())
    }

    fn states(&self) -> Vec<Section> {
        self.sections
            .iter()
            .map(|s| {
                Section::new(Coefficients {
                    a1: s[4],
                    a2: s[5],
                    b0: s[0],
                    b1: s[1],
                    b2: s[2],
                })
            })
            .collect()
    }

    fn states_scaled(&self, x0: f64) -> Vec<Section> {
        let mut st = self.states();
        for (s, zi) in st.iter_mut().zip(&self.zi) {
            s.s1 = zi[0] * x0;
            s.s2 = zi[1] * x0;
        }
        st
    }
}

impl SosFilter {
    /// The largest pole radius of the cascade: each section's poles are the roots of
    /// `z² + a1·z + a2`.
    pub fn max_pole_radius(&self) -> f64 {
        self.sections
            .iter()
            .map(|s| {
                let (a1, a2) = (s[4], s[5]);
                let disc = a1 * a1 - 4.0 * a2;
                if disc < 0.0 {
                    a2.sqrt()
                } else {
                    let r = disc.sqrt();
                    ((-a1 + r) / 2.0).abs().max(((-a1 - r) / 2.0).abs())
                }
            })
            .fold(0.0, f64::max)
    }

    /// Samples after which a wrong initial state of the cascade (the edge of a chunk) has
    /// decayed below `tolerance` of the signal: the state error of a pole of radius `r` falls
    /// as `r^n`, so `n = ln(tolerance) / ln(r)`; it is doubled because a band-pass cascade has
    /// its poles in close pairs, whose response grows like `n·r^n` before it decays, and the
    /// odd extension's length is added.
    pub fn transient_len(&self, tolerance: f64) -> usize {
        let r = self.max_pole_radius();
        let n = if r <= 0.0 {
            0.0
        } else if r >= 1.0 {
            f64::INFINITY
        } else {
            tolerance.ln() / r.ln()
        };
        (2.0 * n).min(1e9).ceil() as usize + self.pad_len
    }
}

/// Processing order for [`run_cascade_with`]; exposed for the benchmark.
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CascadeOrder {
    /// Every section over the whole buffer, one section after the other.
    SectionMajor,
    /// Each sample through every section, state in a heap slice.
    SampleMajor,
    /// Each sample through every section, state copied into a fixed-size local array.
    SampleMajorFixed,
}

/// Causal filtering in place from zero state with a chosen processing order; exposed for
/// `benches/filter.rs` to compare the strategies. All three give identical results.
#[doc(hidden)]
pub fn run_cascade_with(filter: &SosFilter, buf: &mut [f64], order: CascadeOrder) {
    let mut st = filter.states();
    match order {
        CascadeOrder::SectionMajor => {
            for s in st.iter_mut() {
                for v in buf.iter_mut() {
                    *v = s.run(*v);
                }
            }
        }
        CascadeOrder::SampleMajor => run_dynamic(&mut st, buf.iter_mut()),
        CascadeOrder::SampleMajorFixed => run_cascade(&mut st, buf.iter_mut()),
    }
}

/// Runs the cascade sample-major over `buf`, carrying the state in `st`.
fn run_cascade<'a, I>(st: &mut [Section], buf: I)
where
    I: Iterator<Item = &'a mut f64>,
{
    // Monomorphise the common sizes so the state is a local array the optimiser can keep in
    // registers and the section loop unrolls.
    match st.len() {
        1 => run_fixed::<1, I>(st, buf),
        2 => run_fixed::<2, I>(st, buf),
        3 => run_fixed::<3, I>(st, buf),
        4 => run_fixed::<4, I>(st, buf),
        5 => run_fixed::<5, I>(st, buf),
        6 => run_fixed::<6, I>(st, buf),
        7 => run_fixed::<7, I>(st, buf),
        8 => run_fixed::<8, I>(st, buf),
        9 => run_fixed::<9, I>(st, buf),
        10 => run_fixed::<10, I>(st, buf),
        _ => run_dynamic(st, buf),
    }
}

fn run_fixed<'a, const N: usize, I>(st: &mut [Section], buf: I)
where
    I: Iterator<Item = &'a mut f64>,
{
    let mut local: [Section; N] = st.try_into().expect("caller matched the length");
    for v in buf {
        let mut y = *v;
        for s in local.iter_mut() {
            y = s.run(y);
        }
        *v = y;
    }
    st.copy_from_slice(&local);
}

fn run_dynamic<'a, I>(st: &mut [Section], buf: I)
where
    I: Iterator<Item = &'a mut f64>,
{
    for v in buf {
        let mut y = *v;
        for s in st.iter_mut() {
            y = s.run(y);
        }
        *v = y;
    }
}

/// Two cascades with the same number of sections run in lockstep, one per lane, each section
/// the direct-form-II-transposed step of the `biquad` crate written out with the same
/// operations in the same order (so the results are identical to [`run_cascade`]'s).
struct PairCascade {
    /// Per section: `[b0, b1, b2, a1, a2]`, each as `[lane 0, lane 1]` (lane-minor, so the
    /// two lanes' operations sit side by side and compile to two-wide vector instructions).
    coefficients: Vec<[[f64; 2]; 5]>,
    /// Per section: `[s1, s2]`, each as `[lane 0, lane 1]`.
    state: Vec<[[f64; 2]; 2]>,
}

impl PairCascade {
    /// The cascades in the steady state of a step of height `x0[l]` (as `states_scaled`).
    fn new(filters: [&SosFilter; 2], x0: [f64; 2]) -> Self {
        let n = filters[0].sections.len();
        let coefficients = (0..n)
            .map(|k| {
                let (s, t) = (filters[0].sections[k], filters[1].sections[k]);
                [0, 1, 2, 4, 5].map(|j| [s[j], t[j]])
            })
            .collect();
        let state = (0..n)
            .map(|k| {
                let (z, w) = (filters[0].zi[k], filters[1].zi[k]);
                [[z[0] * x0[0], w[0] * x0[1]], [z[1] * x0[0], w[1] * x0[1]]]
            })
            .collect();
        Self {
            coefficients,
            state,
        }
    }

    /// Filters `a` (lane 0) and `b` (lane 1), of equal length, in place, backwards when
    /// `reverse`.
    fn run(&mut self, a: &mut [f64], b: &mut [f64], reverse: bool) {
        macro_rules! fixed {
            ($($n:literal)*) => {
                match self.coefficients.len() {
                    $($n => self.run_fixed::<$n>(a, b, reverse),)*
                    _ => self.run_dynamic(a, b, reverse),
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8 9 10)
    }

    /// One sample of both lanes through one section: the `biquad` crate's
    /// `DirectForm2Transposed::run`, operation for operation.
    #[inline(always)]
    fn section(c: &[[f64; 2]; 5], st: &mut [[f64; 2]; 2], x: [f64; 2]) -> [f64; 2] {
        let [b0, b1, b2, a1, a2] = *c;
        let [s1, s2] = *st;
        let out = [s1[0] + b0[0] * x[0], s1[1] + b0[1] * x[1]];
        st[0] = [
            s2[0] + b1[0] * x[0] - a1[0] * out[0],
            s2[1] + b1[1] * x[1] - a1[1] * out[1],
        ];
        st[1] = [b2[0] * x[0] - a2[0] * out[0], b2[1] * x[1] - a2[1] * out[1]];
        out
    }

    fn run_fixed<const N: usize>(&mut self, a: &mut [f64], b: &mut [f64], reverse: bool) {
        let c: [[[f64; 2]; 5]; N] = self.coefficients[..]
            .try_into()
            .expect("caller matched the length");
        let mut st: [[[f64; 2]; 2]; N] = self.state[..]
            .try_into()
            .expect("caller matched the length");
        let step = |va: &mut f64, vb: &mut f64, st: &mut [[[f64; 2]; 2]; N]| {
            let mut x = [*va, *vb];
            for k in 0..N {
                x = Self::section(&c[k], &mut st[k], x);
            }
            *va = x[0];
            *vb = x[1];
        };
        if reverse {
            for (va, vb) in a.iter_mut().rev().zip(b.iter_mut().rev()) {
                step(va, vb, &mut st);
            }
        } else {
            for (va, vb) in a.iter_mut().zip(b.iter_mut()) {
                step(va, vb, &mut st);
            }
        }
        self.state.copy_from_slice(&st);
    }

    fn run_dynamic(&mut self, a: &mut [f64], b: &mut [f64], reverse: bool) {
        let n = a.len().min(b.len());
        for i in 0..n {
            let j = if reverse { n - 1 - i } else { i };
            let mut x = [a[j], b[j]];
            for (c, st) in self.coefficients.iter().zip(self.state.iter_mut()) {
                x = Self::section(c, st, x);
            }
            a[j] = x[0];
            b[j] = x[1];
        }
    }
}

/// Steady state of each section for a unit step at the cascade input (SciPy `sosfilt_zi`).
///
/// For one DF2T section with state `(s1, s2)` a constant input `u` with output `y = H(1)·u`
/// is at rest when `s1 = y − b0·u` and `s2 = b2·u − a2·y`. SciPy solves the same 2×2 system
/// `(I − Aᵀ) zi = b[1:] − a[1:]·b0` (`lfilter_zi`); its closed form is
/// `zi0 = (B0 + B1)/(1 + a1 + a2)`, `zi1 = B1 − a2·zi0`. Each section sees the DC gain of the
/// sections before it as its input level.
fn steady_state(sections: &[[f64; 6]]) -> Vec<[f64; 2]> {
    let mut scale = 1.0;
    sections
        .iter()
        .map(|s| {
            let (b0, b1, b2, a1, a2) = (s[0], s[1], s[2], s[4], s[5]);
            let big_b0 = b1 - a1 * b0;
            let big_b1 = b2 - a2 * b0;
            let zi0 = (big_b0 + big_b1) / (1.0 + a1 + a2);
            let zi1 = big_b1 - a2 * zi0;
            let zi = [scale * zi0, scale * zi1];
            scale *= (b0 + b1 + b2) / (1.0 + a1 + a2);
            zi
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Design in zero-pole-gain form, following SciPy's `butter` → `iirfilter` path.
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone)]
struct Zpk {
    zeros: Vec<C64>,
    poles: Vec<C64>,
    gain: f64,
}

/// SciPy normalises frequencies to a sample rate of 2 (Nyquist = 1) before designing.
const NORMALISED_RATE: f64 = 2.0;

fn check_order(order: usize) -> Result<(), DiagnoseError> {
    if (1..=MAX_ORDER).contains(&order) {
        Ok(())
    } else {
        Err(DiagnoseError::FilterOrder { order })
    }
}

fn check_rate(sample_rate_hz: f64) -> Result<(), DiagnoseError> {
    if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
        Ok(())
    } else {
        Err(DiagnoseError::Setting {
            name: "sample_rate_hz",
            value: sample_rate_hz.to_string(),
            expected: "a finite positive number of Hz",
        })
    }
}

fn check_cutoff(cutoff_hz: f64, sample_rate_hz: f64) -> Result<(), DiagnoseError> {
    if cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < sample_rate_hz / 2.0 {
        Ok(())
    } else {
        Err(DiagnoseError::Setting {
            name: "cutoff_hz",
            value: cutoff_hz.to_string(),
            expected: "a frequency strictly between 0 and half the sample rate (Nyquist), Hz",
        })
    }
}

/// Analog frequency (rad/s at the normalised rate) that the bilinear transform maps to `f_hz`.
fn prewarp(f_hz: f64, sample_rate_hz: f64) -> f64 {
    let wn = f_hz / (sample_rate_hz / 2.0);
    2.0 * NORMALISED_RATE * (PI * wn / NORMALISED_RATE).tan()
}

/// Normalised analog Butterworth low-pass (SciPy `buttap`).
fn butter_prototype(order: usize) -> Zpk {
    let n = order as f64;
    let poles = (0..order)
        .map(|i| {
            let m = -(n - 1.0) + 2.0 * i as f64;
            -C64::from_polar(1.0, PI * m / (2.0 * n))
        })
        .collect();
    Zpk {
        zeros: Vec::new(),
        poles,
        gain: 1.0,
    }
}

fn lowpass_to_lowpass(zpk: Zpk, wo: f64) -> Zpk {
    let degree = zpk.poles.len() - zpk.zeros.len();
    Zpk {
        zeros: zpk.zeros.iter().map(|z| z * wo).collect(),
        poles: zpk.poles.iter().map(|p| p * wo).collect(),
        gain: zpk.gain * wo.powi(degree as i32),
    }
}

fn lowpass_to_highpass(zpk: Zpk, wo: f64) -> Zpk {
    let degree = zpk.poles.len() - zpk.zeros.len();
    let mut zeros: Vec<C64> = zpk.zeros.iter().map(|z| wo / z).collect();
    zeros.resize(zeros.len() + degree, C64::new(0.0, 0.0));
    let num: C64 = zpk.zeros.iter().map(|z| -z).product();
    let den: C64 = zpk.poles.iter().map(|p| -p).product();
    Zpk {
        zeros,
        poles: zpk.poles.iter().map(|p| wo / p).collect(),
        gain: zpk.gain * (num / den).re,
    }
}

fn lowpass_to_bandpass(zpk: Zpk, wo: f64, bw: f64) -> Zpk {
    let degree = zpk.poles.len() - zpk.zeros.len();
    let split = |roots: &[C64]| -> Vec<C64> {
        let scaled: Vec<C64> = roots.iter().map(|r| r * (bw / 2.0)).collect();
        let root = |r: &C64| (r * r - wo * wo).sqrt();
        let plus = scaled.iter().map(|r| r + root(r));
        let minus = scaled.iter().map(|r| r - root(r));
        plus.chain(minus).collect()
    };
    let mut zeros = split(&zpk.zeros);
    zeros.resize(zeros.len() + degree, C64::new(0.0, 0.0));
    Zpk {
        zeros,
        poles: split(&zpk.poles),
        gain: zpk.gain * bw.powi(degree as i32),
    }
}

/// Bilinear transform at the normalised rate (SciPy `bilinear_zpk`).
fn bilinear(zpk: Zpk) -> Zpk {
    let fs2 = 2.0 * NORMALISED_RATE;
    let degree = zpk.poles.len() - zpk.zeros.len();
    let map = |s: &C64| (fs2 + s) / (fs2 - s);
    let mut zeros: Vec<C64> = zpk.zeros.iter().map(map).collect();
    zeros.resize(zeros.len() + degree, C64::new(-1.0, 0.0));
    let num: C64 = zpk.zeros.iter().map(|z| fs2 - z).product();
    let den: C64 = zpk.poles.iter().map(|p| fs2 - p).product();
    Zpk {
        zeros,
        poles: zpk.poles.iter().map(map).collect(),
        gain: zpk.gain * (num / den).re,
    }
}

/// One of each conjugate pair (positive imaginary part), sorted by real part, followed by the
/// real roots sorted (SciPy `_cplxreal`, without its error checks: the roots here come from our
/// own design and are conjugate-symmetric by construction). Real roots get an exact zero
/// imaginary part so later "is real" tests are exact, as in SciPy.
fn complex_then_real(roots: &[C64]) -> Vec<C64> {
    let tol = 100.0 * f64::EPSILON;
    let is_real = |r: &C64| r.im.abs() <= tol * r.norm();
    let mut complex: Vec<C64> = roots
        .iter()
        .filter(|r| !is_real(r) && r.im > 0.0)
        .copied()
        .collect();
    let mut real: Vec<C64> = roots
        .iter()
        .filter(|r| is_real(r))
        .map(|r| C64::new(r.re, 0.0))
        .collect();
    let key = |a: &C64, b: &C64| {
        a.re.total_cmp(&b.re)
            .then(a.im.abs().total_cmp(&b.im.abs()))
    };
    complex.sort_by(key);
    real.sort_by(key);
    complex.extend(real);
    complex
}

#[derive(Clone, Copy, PartialEq)]
enum Which {
    Real,
    Complex,
    Any,
}

/// Index of the element of `from` nearest to `to` among the kind asked for (SciPy
/// `_nearest_real_complex_idx`). Ties go to the lowest index; tied candidates in a Butterworth
/// design are equal values, so the choice does not change the sections.
fn nearest(from: &[C64], to: C64, which: Which) -> Option<usize> {
    from.iter()
        .enumerate()
        .filter(|(_, z)| match which {
            Which::Any => true,
            Which::Real => z.im == 0.0,
            Which::Complex => z.im != 0.0,
        })
        .min_by(|a, b| (a.1 - to).norm().total_cmp(&(b.1 - to).norm()))
        .map(|(i, _)| i)
}

/// Index of the pole closest to the unit circle (first on ties, like `np.argmin`).
fn worst(poles: &[C64], only_real: bool) -> Option<usize> {
    poles
        .iter()
        .enumerate()
        .filter(|(_, p)| !only_real || p.im == 0.0)
        .min_by(|a, b| {
            let da = (1.0 - a.1.norm()).abs();
            let db = (1.0 - b.1.norm()).abs();
            da.total_cmp(&db)
        })
        .map(|(i, _)| i)
}

/// Section `[b0, b1, b2, 1, a1, a2]` with up to two zeros and two poles, right-aligned like
/// SciPy's `_single_zpksos` (a single root gives `[0, 1, −r]`).
fn single_section(zeros: &[C64], poles: &[C64]) -> [f64; 6] {
    fn poly(roots: &[C64]) -> [f64; 3] {
        match roots {
            [] => [0.0, 0.0, 1.0],
            [r] => [0.0, 1.0, -r.re],
            [r1, r2] => [1.0, -(r1 + r2).re, (r1 * r2).re],
            _ => unreachable!("a section has at most two roots"),
        }
    }
    let b = poly(zeros);
    let a = poly(poles);
    [b[0], b[1], b[2], a[0], a[1], a[2]]
}

/// SciPy `zpk2sos(z, p, k, pairing='nearest')` for a digital filter.
fn zpk_to_sos_nearest(zpk: Zpk) -> Vec<[f64; 6]> {
    let zero = C64::new(0.0, 0.0);
    let mut z = zpk.zeros;
    let mut p = zpk.poles;
    // Equal numbers of poles and zeros, padded to an even count with roots at the origin.
    while z.len() < p.len() {
        z.push(zero);
    }
    while p.len() < z.len() {
        p.push(zero);
    }
    let n_sections = p.len().div_ceil(2);
    if p.len() % 2 == 1 {
        p.push(zero);
        z.push(zero);
    }
    let mut z = complex_then_real(&z);
    let mut p = complex_then_real(&p);
    let is_real = |c: &C64| c.im == 0.0;

    let mut sos = vec![[0.0; 6]; n_sections];
    for si in (0..n_sections).rev() {
        let p1 = p.remove(worst(&p, false).expect("one pole pair per section"));
        let reals_left = p.iter().filter(|c| is_real(c)).count();
        if is_real(&p1) && reals_left == 0 {
            // Last remaining real pole: pair with the nearest real zero and the origin.
            let z1 = z.remove(nearest(&z, p1, Which::Real).expect("a real zero remains"));
            sos[si] = single_section(&[z1, zero], &[p1, zero]);
        } else if p.len() + 1 == z.len()
            && !is_real(&p1)
            && reals_left == 1
            && z.iter().filter(|c| is_real(c)).count() == 1
        {
            // One real pole and one real zero left: this complex pole must take complex zeros.
            let z1 = z.remove(nearest(&z, p1, Which::Complex).expect("a complex zero remains"));
            sos[si] = single_section(&[z1, z1.conj()], &[p1, p1.conj()]);
        } else {
            let p2 = if is_real(&p1) {
                p.remove(worst(&p, true).expect("a second real pole remains"))
            } else {
                p1.conj()
            };
            sos[si] = match nearest(&z, p1, Which::Any) {
                None => single_section(&[], &[p1, p2]),
                Some(i) => {
                    let z1 = z.remove(i);
                    if !is_real(&z1) {
                        single_section(&[z1, z1.conj()], &[p1, p2])
                    } else {
                        match nearest(&z, p1, Which::Real) {
                            Some(j) => {
                                let z2 = z.remove(j);
                                single_section(&[z1, z2], &[p1, p2])
                            }
                            None => single_section(&[z1], &[p1, p2]),
                        }
                    }
                }
            };
        }
    }
    for c in &mut sos[0][..3] {
        *c *= zpk.gain;
    }
    sos
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use serde_json::Value;

    const FIXTURE: &str = include_str!("../testdata/filter/butterworth.json");

    fn floats(v: &Value) -> Vec<f64> {
        v.as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    }

    fn design(case: &Value) -> SosFilter {
        let order = case["order"].as_u64().unwrap() as usize;
        let fs = case["sample_rate_hz"].as_f64().unwrap();
        let edges = floats(&case["edges_hz"]);
        match case["btype"].as_str().unwrap() {
            "bandpass" => butterworth_bandpass(order, edges[0], edges[1], fs).unwrap(),
            "lowpass" => butterworth_lowpass(order, edges[0], fs).unwrap(),
            "highpass" => butterworth_highpass(order, edges[0], fs).unwrap(),
            other => panic!("unknown btype {other}"),
        }
    }

    fn cases() -> Vec<Value> {
        let doc: Value = serde_json::from_str(FIXTURE).unwrap();
        doc["cases"].as_array().unwrap().clone()
    }

    fn max_abs(x: &[f64]) -> f64 {
        x.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    /// Slow reference: each section as the textbook direct-form-I difference equation,
    /// `y[n] = b0 x[n] + b1 x[n−1] + b2 x[n−2] − a1 y[n−1] − a2 y[n−2]`, one after the other.
    fn reference_filter(sections: &[[f64; 6]], x: &[f64]) -> Vec<f64> {
        let mut signal = x.to_vec();
        for s in sections {
            let input = signal.clone();
            for n in 0..input.len() {
                let at = |v: &[f64], k: usize| if n >= k { v[n - k] } else { 0.0 };
                signal[n] = s[0] * input[n] + s[1] * at(&input, 1) + s[2] * at(&input, 2)
                    - s[4] * at(&signal, 1)
                    - s[5] * at(&signal, 2);
            }
        }
        signal
    }

    #[test]
    fn sections_match_scipy() {
        for case in cases() {
            let ours = design(&case);
            let theirs: Vec<Vec<f64>> =
                case["sos"].as_array().unwrap().iter().map(floats).collect();
            assert_eq!(ours.sections().len(), theirs.len(), "{}", case["name"]);
            for (a, b) in ours.sections().iter().zip(&theirs) {
                let scale = max_abs(b);
                for (x, y) in a.iter().zip(b) {
                    assert!(
                        (x - y).abs() <= 1e-9 * scale,
                        "{}: section {a:?} vs SciPy {b:?}",
                        case["name"]
                    );
                }
            }
        }
    }

    #[test]
    fn response_matches_scipy() {
        for case in cases() {
            let f = design(&case);
            for point in case["response"].as_array().unwrap() {
                let freq = point["freq_hz"].as_f64().unwrap();
                let want = C64::new(point["re"].as_f64().unwrap(), point["im"].as_f64().unwrap());
                let got = f.response(freq);
                assert!(
                    (got - want).norm() <= 1e-9 * want.norm() + 1e-15,
                    "{} at {freq} Hz: {got} vs SciPy {want}",
                    case["name"]
                );
            }
        }
    }

    #[test]
    fn edges_are_minus_3_db_and_centre_is_unity() {
        for case in cases() {
            let f = design(&case);
            let edges = floats(&case["edges_hz"]);
            for &e in &edges {
                assert!(
                    (f.response(e).norm() - 0.5f64.sqrt()).abs() < 1e-9,
                    "{}",
                    case["name"]
                );
            }
            if edges.len() == 2 {
                let fs = f.sample_rate_hz();
                let centre = bandpass_centre_hz(edges[0], edges[1], fs);
                assert!(
                    (f.response(centre).norm() - 1.0).abs() < 1e-12,
                    "{}",
                    case["name"]
                );
            }
            // Butterworth: maximally flat, never above unit gain.
            let nyquist = f.sample_rate_hz() / 2.0;
            for k in 1..1000 {
                let g = f.response(nyquist * k as f64 / 1000.0).norm();
                assert!(g <= 1.0 + 1e-12, "{}: gain {g}", case["name"]);
            }
        }
    }

    #[test]
    fn filtfilt_matches_scipy() {
        let doc: Value = serde_json::from_str(FIXTURE).unwrap();
        let x = floats(&doc["input"]);
        for case in cases() {
            let want = floats(&case["filtfilt"]);
            let got = design(&case).filtfilt(&x).unwrap();
            let scale = max_abs(&want);
            let err = got
                .iter()
                .zip(&want)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                err <= 1e-8 * scale,
                "{}: max error {err:e} of {scale}",
                case["name"]
            );
        }
    }

    #[test]
    fn cascade_matches_difference_equation() {
        let x = noise(5000, 7);
        let bp = butterworth_bandpass(6, 500.0, 20_000.0, 50_000.0).unwrap();
        // Eleven sections exercise the dynamic-length path as well as the fixed-size ones.
        let mut eleven = bp.sections().to_vec();
        eleven.extend_from_slice(&butterworth_lowpass(10, 3000.0, 50_000.0).unwrap().sections);
        let eleven = SosFilter::from_sections(&eleven, 50_000.0).unwrap();
        assert_eq!(eleven.sections().len(), 11);
        for f in [&bp, &eleven] {
            let want = reference_filter(f.sections(), &x);
            let scale = max_abs(&want);
            for order in [
                CascadeOrder::SectionMajor,
                CascadeOrder::SampleMajor,
                CascadeOrder::SampleMajorFixed,
            ] {
                let mut got = x.clone();
                run_cascade_with(f, &mut got, order);
                let err = got
                    .iter()
                    .zip(&want)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(err <= 1e-12 * scale, "{order:?}: {err:e}");
            }
            let err = f
                .filter(&x)
                .iter()
                .zip(&want)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err <= 1e-12 * scale);
        }
    }

    /// Slow reference for `filtfilt`: SciPy's recipe written out literally, with the whole
    /// extended signal materialised, plain DF2T loops section by section, and explicit reversal.
    fn reference_filtfilt(f: &SosFilter, x: &[f64]) -> Vec<f64> {
        let pad = f.pad_len();
        let n = x.len();
        let mut ext: Vec<f64> = (1..=pad).rev().map(|k| 2.0 * x[0] - x[k]).collect();
        ext.extend_from_slice(x);
        ext.extend((1..=pad).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
        let pass = |signal: &[f64], level: f64| -> Vec<f64> {
            let mut y = signal.to_vec();
            for (s, zi) in f.sections().iter().zip(&f.zi) {
                let (mut z0, mut z1) = (zi[0] * level, zi[1] * level);
                for v in y.iter_mut() {
                    let input = *v;
                    let out = s[0] * input + z0;
                    z0 = s[1] * input - s[4] * out + z1;
                    z1 = s[2] * input - s[5] * out;
                    *v = out;
                }
            }
            y
        };
        let forward = pass(&ext, ext[0]);
        let reversed: Vec<f64> = forward.iter().rev().copied().collect();
        let backward = pass(&reversed, reversed[0]);
        let y: Vec<f64> = backward.into_iter().rev().collect();
        y[pad..pad + n].to_vec()
    }

    #[test]
    fn filtfilt_matches_the_literal_recipe() {
        let x = noise(5000, 11);
        for f in [
            butterworth_bandpass(4, 2000.0, 4000.0, 20_000.0).unwrap(),
            butterworth_lowpass(5, 500.0, 10_000.0).unwrap(),
            butterworth_highpass(3, 500.0, 51_200.0).unwrap(),
        ] {
            let want = reference_filtfilt(&f, &x);
            let got = f.filtfilt(&x).unwrap();
            let err = got
                .iter()
                .zip(&want)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err <= 1e-12 * max_abs(&want), "{err:e}");
            // And at the shortest accepted length.
            let short = &x[..f.min_len()];
            let want = reference_filtfilt(&f, short);
            let got = f.filtfilt(short).unwrap();
            let err = got
                .iter()
                .zip(&want)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err <= 1e-12 * max_abs(&want), "{err:e}");
        }
    }

    #[test]
    fn narrow_high_order_band_is_stable_and_centred() {
        // Order 10, 95-105 Hz at 51.2 kHz: poles within 0.2 % of the unit circle.
        let fs = 51_200.0;
        let bp = butterworth_bandpass(10, 95.0, 105.0, fs).unwrap();
        for s in bp.sections() {
            // A real-coefficient quadratic 1 + a1 z⁻¹ + a2 z⁻² has both roots inside the unit
            // circle iff |a2| < 1 and |a1| < 1 + a2.
            assert!(
                s[5].abs() < 1.0 && s[4].abs() < 1.0 + s[5],
                "unstable section {s:?}"
            );
        }
        let centre = bandpass_centre_hz(95.0, 105.0, fs);
        assert!((bp.response(centre).norm() - 1.0).abs() < 1e-9);
        assert!((bp.response(95.0).norm() - 0.5f64.sqrt()).abs() < 1e-9);
        assert!(bp.response(50.0).norm() < 1e-9);
    }

    /// Least-squares amplitude of the sinusoid at `w` rad/sample in `y`.
    fn fitted_amplitude(y: &[f64], w: f64, first: usize) -> f64 {
        let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (n, &v) in y.iter().enumerate().skip(first) {
            let (s, c) = (w * n as f64).sin_cos();
            ss += s * s;
            sc += s * c;
            cc += c * c;
            ys += v * s;
            yc += v * c;
        }
        let det = ss * cc - sc * sc;
        let a = (ys * cc - yc * sc) / det;
        let b = (yc * ss - ys * sc) / det;
        a.hypot(b)
    }

    #[test]
    fn sinusoid_gain_is_unity_at_centre_and_half_power_at_edges() {
        let fs = 20_000.0;
        let (lo, hi) = (2000.0, 4000.0);
        let bp = butterworth_bandpass(4, lo, hi, fs).unwrap();
        let n = 20_000;
        let centre = bandpass_centre_hz(lo, hi, fs);
        for (freq, gain) in [(centre, 1.0), (lo, 0.5f64.sqrt()), (hi, 0.5f64.sqrt())] {
            let w = 2.0 * PI * freq / fs;
            let x: Vec<f64> = (0..n).map(|i| (w * i as f64).sin()).collect();
            // Causal: skip the start-up transient (poles have |p| < 0.92, so 2000 samples is
            // far beyond its decay).
            let causal = fitted_amplitude(&bp.filter(&x), w, 2000);
            assert!(
                (causal - gain).abs() < 1e-6,
                "{freq} Hz: causal gain {causal}"
            );
            // Zero phase: the gain is squared; keep away from both ends.
            let y = bp.filtfilt(&x).unwrap();
            let two_way = fitted_amplitude(&y[..n - 2000], w, 2000);
            assert!(
                (two_way - gain * gain).abs() < 1e-6,
                "{freq} Hz: filtfilt gain {two_way}"
            );
        }
    }

    #[test]
    fn filtfilt_does_not_shift_a_tone_burst() {
        let fs = 20_000.0;
        let bp = butterworth_bandpass(4, 2000.0, 4000.0, fs).unwrap();
        let n = 4001;
        let centre = 2000.0;
        let width = 80.0;
        let w = 2.0 * PI * 2828.0 / fs;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 - centre;
                (-(t * t) / (2.0 * width * width)).exp() * (w * t).cos()
            })
            .collect();
        let y = bp.filtfilt(&x).unwrap();
        // Envelope by the quadrature pair; a zero-phase filter keeps the cosine phase, so the
        // burst stays symmetric and its peak sample stays at the centre.
        let peak = |v: &[f64]| {
            v.iter()
                .enumerate()
                .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                .map(|(i, _)| i)
                .unwrap()
        };
        let shift = peak(&y) as f64 - peak(&x) as f64;
        assert!(shift.abs() <= 1.0, "peak moved by {shift} samples");
        // Symmetry about the centre is the sharper statement of zero phase.
        let scale = max_abs(&y);
        for k in 1..1500 {
            let a = y[centre as usize - k];
            let b = y[centre as usize + k];
            assert!(
                (a - b).abs() < 1e-6 * scale,
                "asymmetric at ±{k}: {a} vs {b}"
            );
        }
        // A causal filter, by contrast, delays it.
        let causal = bp.filter(&x);
        assert!(peak(&causal) as f64 - centre > 3.0);
    }

    #[test]
    fn filtfilt_holds_a_constant() {
        // Steady-state initial conditions: a constant through a low-pass comes out unchanged,
        // with no start-up transient at either end.
        let lp = butterworth_lowpass(5, 500.0, 10_000.0).unwrap();
        let y = lp.filtfilt(&[3.25; 300]).unwrap();
        assert!(y.iter().all(|v| (v - 3.25).abs() < 1e-12), "{:?}", &y[..5]);
        let hp = butterworth_highpass(3, 500.0, 10_000.0).unwrap();
        let y = hp.filtfilt(&[3.25; 300]).unwrap();
        assert!(y.iter().all(|v| v.abs() < 1e-12));
    }

    #[test]
    fn length_limits() {
        let bp = butterworth_bandpass(4, 2000.0, 4000.0, 20_000.0).unwrap();
        assert_eq!(bp.pad_len(), 27);
        assert_eq!(bp.min_len(), 28);
        assert!(bp.filtfilt(&noise(28, 1)).is_ok());
        assert_eq!(
            bp.filtfilt(&noise(27, 1)),
            Err(DiagnoseError::TooShort {
                samples: 27,
                needed: 28
            })
        );
        assert!(matches!(
            bp.filtfilt(&[]),
            Err(DiagnoseError::TooShort { samples: 0, .. })
        ));
        // SciPy's ntaps correction: an odd low-pass has one first-order section.
        let lp = butterworth_lowpass(5, 500.0, 10_000.0).unwrap();
        assert_eq!(lp.pad_len(), 3 * (2 * 3 + 1 - 1));
        let mut out = vec![0.0; 10];
        assert!(matches!(
            bp.filtfilt_into(&noise(100, 1), &mut out),
            Err(DiagnoseError::Setting { .. })
        ));
    }

    #[test]
    fn invalid_designs_are_rejected_with_the_values() {
        for order in [0, 11] {
            assert_eq!(
                butterworth_bandpass(order, 1.0, 2.0, 10.0),
                Err(DiagnoseError::FilterOrder { order })
            );
            assert_eq!(
                butterworth_lowpass(order, 1.0, 10.0),
                Err(DiagnoseError::FilterOrder { order })
            );
        }
        for (lo, hi) in [
            (0.0, 1000.0),
            (-5.0, 1000.0),
            (2000.0, 1000.0),
            (1000.0, 1000.0),
            (1000.0, 5000.0),
            (1000.0, 7000.0),
            (f64::NAN, 1000.0),
            (1000.0, f64::INFINITY),
        ] {
            match butterworth_bandpass(4, lo, hi, 10_000.0) {
                Err(DiagnoseError::Band {
                    lo_hz,
                    hi_hz,
                    sample_rate_hz,
                    nyquist_hz,
                }) => {
                    assert!(lo_hz.to_bits() == lo.to_bits() && hi_hz.to_bits() == hi.to_bits());
                    assert_eq!((sample_rate_hz, nyquist_hz), (10_000.0, 5000.0));
                }
                other => panic!("{lo}..{hi}: {other:?}"),
            }
        }
        for cutoff in [0.0, 5000.0, f64::NAN] {
            assert!(matches!(
                butterworth_highpass(2, cutoff, 10_000.0),
                Err(DiagnoseError::Setting {
                    name: "cutoff_hz",
                    ..
                })
            ));
        }
        for fs in [0.0, -1.0, f64::NAN] {
            assert!(matches!(
                butterworth_lowpass(2, 100.0, fs),
                Err(DiagnoseError::Setting {
                    name: "sample_rate_hz",
                    ..
                })
            ));
        }
        assert!(SosFilter::from_sections(&[], 1000.0).is_err());
        assert!(SosFilter::from_sections(&[[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]], 1000.0).is_err());
    }

    #[test]
    fn from_sections_normalises_a0() {
        let f = SosFilter::from_sections(&[[2.0, 4.0, 2.0, 2.0, 1.0, 0.5]], 1000.0).unwrap();
        assert_eq!(f.sections(), &[[1.0, 2.0, 1.0, 1.0, 0.5, 0.25]]);
    }

    /// The chunked zero-phase filter against whole-record `filtfilt`, on noise pushed in
    /// uneven pieces, for a wide and a narrow band and a high order: every sample agrees to
    /// 1e-9 of the output's peak (the chunk edges, where the transient was cut off at 1e-12,
    /// and the record's ends, which both filter alike).
    #[test]
    fn filtfilt_pair_is_two_filtfilts_bit_for_bit() {
        for order in [1, 4, 10] {
            let f0 = butterworth_bandpass(order, 1000.0, 3000.0, 20_000.0).unwrap();
            let f1 = butterworth_bandpass(order, 4000.0, 4400.0, 20_000.0).unwrap();
            let (x0, x1) = (noise(5000, 1), noise(5000, 2));
            let (mut y0, mut y1) = (vec![0.0; 5000], vec![0.0; 5000]);
            SosFilter::filtfilt_pair_into([&f0, &f1], [&x0, &x1], [&mut y0, &mut y1]).unwrap();
            assert_eq!(y0, f0.filtfilt(&x0).unwrap(), "order {order}");
            assert_eq!(y1, f1.filtfilt(&x1).unwrap(), "order {order}");
        }
        let f = butterworth_bandpass(4, 1000.0, 3000.0, 20_000.0).unwrap();
        let g = butterworth_bandpass(3, 1000.0, 3000.0, 20_000.0).unwrap();
        let x = noise(100, 3);
        let (mut a, mut b) = (vec![0.0; 100], vec![0.0; 100]);
        assert!(SosFilter::filtfilt_pair_into([&f, &g], [&x, &x], [&mut a, &mut b]).is_err());
        let mut c = vec![0.0; 99];
        assert!(SosFilter::filtfilt_pair_into([&f, &f], [&x, &x[1..]], [&mut a, &mut c]).is_err());
        assert!(matches!(
            SosFilter::filtfilt_pair_into(
                [&f, &f],
                [&x[..10], &x[..10]],
                [&mut a[..10], &mut b[..10]]
            ),
            Err(DiagnoseError::TooShort { .. })
        ));
    }

    /// The overlap follows the slowest pole: a narrower band rings longer.
    #[test]
    fn transient_length_grows_as_the_band_narrows() {
        let wide = butterworth_bandpass(4, 1000.0, 4000.0, 20_000.0).unwrap();
        let narrow = butterworth_bandpass(4, 1000.0, 1100.0, 20_000.0).unwrap();
        assert!(wide.max_pole_radius() < narrow.max_pole_radius());
        assert!(narrow.max_pole_radius() < 1.0);
        assert!(narrow.transient_len(1e-12) > 3 * wide.transient_len(1e-12));
    }
}
