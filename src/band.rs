//! Automatic choice of the band-pass band: a kurtogram screen, then a re-score of the best few
//! bands by the evidence the angle histogram itself finds.
//!
//! The hits excite a structural resonance that can sit anywhere in the spectrum, often narrow
//! (damping 1–6 %). A band around it lets in far less noise than a wide band, so the band is the
//! biggest lever on the diagnosis. [`select_band`] chooses it in two stages.
//!
//! # Stage 1: the kurtogram screen
//!
//! Candidates follow the dyadic/triadic grid of Antoni's fast kurtogram (J. Antoni, "Fast
//! computation of the kurtogram for the detection of transient faults", *Mechanical Systems and
//! Signal Processing* 21 (2007) 108–124, §3): at level `k` the band [0, f_s/2] is cut into 2^k
//! bands of width f_s/2^(k+1); between levels `k` and `k+1` (k ≥ 1) the level `k + 0.6` cuts it
//! into 3·2^(k−1) bands. Levels run from 0 to [`BandSearchConfig::levels`]. A candidate's low
//! edge is raised to [`BandSearchConfig::min_low_hz`] (to stay above the shaft and structural
//! modes and the line hum) and its high edge lowered to 0.45 f_s (below the anti-aliasing
//! roll-off); a candidate clipped to less than half its nominal width, or narrower than
//! [`BandSearchConfig::min_width_hz`], is dropped.
//!
//! Each level is scored with the spectral kurtosis of a short-time Fourier transform whose bin
//! spacing is half that level's band width (J. Antoni and R. B. Randall, "The spectral kurtosis:
//! application to the vibratory surveillance and diagnostics of rotating machines", MSSP 20
//! (2006) 308–331, §2, where the kurtogram is built from STFTs of varying window length):
//!
//! SK(f) = ⟨|X(t,f)|⁴⟩_t / ⟨|X(t,f)|²⟩_t² − 2,
//!
//! with X(t,f) the STFT of a Hann window of N_w = 4·2^k samples (any length for the 1/3
//! levels; at least 16), hop N_w/2, over the whole record, computed once per level. SK is 0 for
//! stationary Gaussian noise, −1 for a pure tone and large for sparse transients. A candidate's
//! kurtosis is the mean SK of the STFT bins whose centre frequency lies in the (clipped) band.
//! This is the cheap screening equivalent of band-passing every candidate: one FFT pass per
//! level instead of one filter pass per band.
//!
//! # Stage 1b: the angle screen
//! The kurtosis is a moment over the whole record: a slow shaft with a handful of hits fills
//! well under 0.1 % of the STFT frames, and their excess fourth moment drowns in the
//! estimate's noise although the angle histogram, which gathers the hits by shaft angle, sees
//! them clearly. So a second screen asks the histogram's own question of log-spaced bands of
//! 6, 12 and 24 % of their centre, from one STFT: whitened band power, its largest value per
//! pass and angle band, the mean over passes (the strongest left out where three or more
//! cover a band), and the largest robust z over the angle bands. Its three best bands that
//! overlap no re-scored band by more than an intersection-over-union of 0.5 are re-scored too
//! ([`CandidateKind::AngleScreen`]). The screen only ranks; the re-score below tests.
//!
//! # Stage 2: the evidence re-score
//!
//! Candidates are ranked by their kurtosis over its standard error on stationary Gaussian
//! noise, 2/√(F·m) for the mean over m bins of F frames ([`BandCandidate::kurtosis_z`]): the
//! raw SK of a narrow band is a noisy estimate (few bins, and at deep levels few frames), and
//! ranking raw values lets that noise pick the bands on a recording with few hits. On the
//! dev evaluation this raised detection from 0.85 to 0.86 and "unidentified when not
//! isolable" from 0.66 to 0.69, isolation unchanged; taking the two rankings in turn gave
//! the same figures, so the simpler one is kept.
//!
//! Kurtosis alone is fooled by a single spurious impulse, and it does not know what the
//! diagnosis needs (hits that recur at the same shaft angle). So the
//! [`BandSearchConfig::rescored`] best candidates by that ranking (distinct bands: a candidate
//! overlapping an already picked one by an intersection-over-union above 0.7 is skipped), then,
//! for each of four log-spaced regions of [`BandSearchConfig::min_low_hz`, 0.45 f_s] that no
//! pick has its (geometric) centre in, that region's best candidate, plus the documented wide
//! default band of [`crate::diagnose`] as a safety net, and bands of 20, 35 and 50 % of their
//! centre around the two strongest peaks of a fine spectral kurtosis (512-sample STFT; the
//! grid's fixed edges often cut a narrow resonance in two), are run through the
//! actual pipeline stages: zero-phase Butterworth band-pass, amplitude, angle histogram,
//! [`peaks::find`]. Each gets an *evidence* score in units of the significance threshold
//! z_thr of its own histogram:
//!
//! - with significant groups: Σ min(z_g / z_thr, 3) over its (at most) three strongest groups,
//!   so a band that shows two groups (which isolation needs) beats one with one huge group;
//! - with none: min(max_k z_k / z_thr, 0.99), below any band with a group.
//!
//! The highest evidence wins; ties go to the higher standardised kurtosis.
//!
//! # Stage 3: bands fitted to the hits
//!
//! Every band above is chosen before anything is known about the hits, and the grid's cells
//! are often many times wider than a lightly damped mode. Once the best re-scored band shows
//! a peak group, the hits' shaft angles are known, and with them (pass by pass) their times:
//! their own spectrum shows the mode they excite (the private `hit_spectrum` module: the mean
//! power spectrum of short windows at the hit times over a robust noise spectrum, at three
//! window lengths, each proposing the half-power run of the excess within the best band).
//! Those bands are re-scored like every other candidate, and the multiple-testing correction
//! counts the three whether or not they are proposed ([`BandSearchConfig::hit_spectrum`]).
//!
//! Dev case 1067 (a ball fault, a 9.8 kHz mode with a 600 Hz half-power width, SNR 4.6): the
//! best band before this stage was the 6.4–11.5 kHz cell, where the second group (hits at half
//! the first's amplitude) stays at z 1.8 and the verdict is `unidentified`; the fitted 9.0–10.6
//! kHz band shows it at z 7.0 and the verdict is `ball`. On the dev set (300 cases) the stage
//! fixed two faults (1027, 1067) and turned one one-way inner-race record (1174) from
//! `unidentified` to `none`: its fitted band shows a second group, and two groups that were
//! each seen on one pass, with too weak a comb, are no evidence of a fault
//! ([`crate::matching`]). Isolation 0.60 → 0.61, detection 0.83 → 0.82, the other figures
//! unchanged.
//!
//! # Narrow bands on a fast shaft
//!
//! A band of width B gives about B independent envelope values per second; a shaft at speed
//! ω crosses an angle band of width w in w/ω seconds, so each pass-peak term is the maximum
//! of about k = B·w/ω independent values. The peak threshold allows for k exactly (the
//! max-of-n law of [`crate::peaks`], with n = 1 + 1.2·k): when k is small the maximum of so
//! few values has a much heavier tail than the Gumbel law of many. Before that law, a
//! threshold set by the Gumbel law gave false alarms on narrow bands of fast shafts (four of
//! 36 healthy one-way dev cases at 6–50 RPM chose bands of 150–200 Hz and reported groups),
//! and grid candidates giving fewer than 20 values per angle band were left out; on those
//! shafts that left only wide bands, in which faint hits drown (dev case 1188: 43 RPM, a
//! resonance at 7.5 kHz, only the 500–9000 Hz band left, verdict `none`).
//!
//! With the exact thresholds the floor is [`BandSearchConfig::min_independent_samples`] = 2
//! values per angle band (candidates narrower than 2·ω/w, ω the median speed of the moving
//! samples, are left out): below about one, the envelope changes more slowly than the shaft
//! crosses a band, neighbouring bands are no longer independent tests and a hit smears over
//! several. On the dev set (300 cases; isolation / detection / false alarms / unidentified
//! when not isolable) the floor of 20 with the exact thresholds gave 0.57 / 0.78 / 0.10 /
//! 0.70, a floor of 2 gave 0.60 / 0.83 / 0.10 / 0.70 (one-way rotation: isolation 0.58 → 0.72,
//! detection 0.65 → 0.84, false alarms 0.07 → 0.00) and a floor of 0.5 gave 0.61 / 0.82 / 0.12
//! / 0.68.
//!
//! # Multiple testing
//!
//! Choosing the band with the largest z among `m` re-scored bands inflates z on pure noise: the
//! maximum of `m` noise histograms is more often above a threshold set for one. The re-score
//! therefore runs [`peaks::find`] with the false-alarm probability divided by `m` (Bonferroni:
//! α / (n_angle_bands · m), as [`peaks`] already divides by the angle bands), and the diagnosis
//! must use the same corrected value ([`BandSelection::false_alarm_probability`]). Then a false
//! alarm in the chosen band needs a false alarm in at least one of the `m` re-scored bands,
//! which has probability at most m · α/m = α whatever the choice. The kurtosis screen does not
//! look at the histogram; it only picks which `m` bands are tested.
//!
//! # Conventions
//! Frequencies in Hz; bands `[lo_hz, hi_hz]` are the −3 dB edges of the Butterworth design, as
//! for a user-given band. Levels are Antoni's (0, 1, 1.6, 2, 2.6, …). The kurtogram grid
//! ([`BandSelection::kurtogram`]) has one row per level, top to bottom in increasing level, and
//! 3·2^levels columns of equal width over [0, f_s/2]; a cell holds the kurtosis of the
//! candidate covering it, NaN where no candidate does.
//!
//! Hand-written: there is no maintained Rust crate for the kurtogram; the STFT uses `realfft`.
//!
//! ```
//! use angle_diag::band::spectral_kurtosis;
//! // A tone in the middle of bin 8 of a 64-sample window: |X| is the same in every frame.
//! let x: Vec<f64> = (0..4096)
//!     .map(|i| (2.0 * std::f64::consts::PI * 8.0 * i as f64 / 64.0).cos())
//!     .collect();
//! let sk = spectral_kurtosis(&x, 64);
//! assert!((sk[8] + 1.0).abs() < 1e-9);
//! ```

use ndarray::Array2;
use realfft::RealFftPlanner;
use serde::Serialize;

use crate::amplitude::{envelope_step, AmplitudeKind};
use crate::angle::{Direction, ShaftAngle};
use crate::diagnose::{end_guard_samples, mark_end_guards, resolve_band, BandChoice};
use crate::error::DiagnoseError;
use crate::filter::{butterworth_bandpass, SosFilter};
use crate::histogram::{self, HistogramConfig};
use crate::peaks::{self, PeakAnalysis, PeakConfig};

mod angle_screen;
mod hit_spectrum;

/// Highest candidate edge as a fraction of the sample rate (below anti-aliasing roll-off).
const MAX_HIGH_FRACTION: f64 = 0.45;
/// Smallest STFT window, samples.
const MIN_WINDOW: usize = 16;
/// Candidates overlapping a picked one by more than this intersection-over-union are skipped.
const MAX_OVERLAP: f64 = 0.7;
/// Cap of one group's contribution to the evidence, threshold multiples.
const GROUP_CAP: f64 = 3.0;
/// Groups counted in the evidence.
const GROUPS_COUNTED: usize = 3;
/// Log-spaced frequency regions that each get at least one re-scored candidate.
const SPECTRAL_REGIONS: usize = 4;
/// STFT window of the fine spectral kurtosis whose peaks centre extra candidates, samples.
const CENTRED_WINDOW: usize = 512;
/// An angle-screen band overlapping a re-scored one by more than this intersection-over-union
/// is skipped.
const ANGLE_SCREEN_OVERLAP: f64 = 0.5;
/// Widths of the centred candidates, as fractions of their centre frequency.
const CENTRED_WIDTHS: [f64; 3] = [0.2, 0.35, 0.5];

/// Settings of the band search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandSearchConfig {
    /// Lowest allowed low edge, Hz: above shaft and structural modes and line hum. Default 500.
    pub min_low_hz: f64,
    /// Narrowest candidate band, Hz. Default 150.
    pub min_width_hz: f64,
    /// Least number of independent envelope values (band width × the time the shaft takes to
    /// cross one angle band at its median speed) a candidate must give each angle band, so
    /// that neighbouring angle bands are roughly independent tests (see the module docs; the
    /// threshold itself allows for any number). Default 2.
    pub min_independent_samples: f64,
    /// Deepest kurtogram level (bands of f_s/2^(levels+1)), 1–10. Default 7.
    pub levels: usize,
    /// Number of grid candidates re-scored through the pipeline (the wide default band is
    /// re-scored as well), 1–20. Default 5.
    pub rescored: usize,
    /// Whether the angle screen's best bands join the re-score (see the module docs).
    /// Default true.
    pub angle_screen: bool,
    /// Whether bands fitted to the spectrum of the best band's hits join the re-score (stage
    /// 3 in the module docs). Default true.
    pub hit_spectrum: bool,
}

impl Default for BandSearchConfig {
    fn default() -> Self {
        Self {
            min_low_hz: 500.0,
            min_width_hz: 150.0,
            min_independent_samples: 2.0,
            levels: 7,
            rescored: 5,
            angle_screen: true,
            hit_spectrum: true,
        }
    }
}

impl BandSearchConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), DiagnoseError> {
        let bad = |name, value: String, expected| {
            Err(DiagnoseError::Setting {
                name,
                value,
                expected,
            })
        };
        if !(self.min_low_hz.is_finite() && self.min_low_hz > 0.0) {
            return bad(
                "band search min_low_hz",
                self.min_low_hz.to_string(),
                "a positive number of Hz",
            );
        }
        if !(self.min_width_hz.is_finite() && self.min_width_hz > 0.0) {
            return bad(
                "band search min_width_hz",
                self.min_width_hz.to_string(),
                "a positive number of Hz",
            );
        }
        if !(self.min_independent_samples.is_finite() && self.min_independent_samples >= 0.0) {
            return bad(
                "band search min_independent_samples",
                self.min_independent_samples.to_string(),
                "a non-negative number",
            );
        }
        if !(1..=10).contains(&self.levels) {
            return bad(
                "band search levels",
                self.levels.to_string(),
                "between 1 and 10",
            );
        }
        if !(1..=20).contains(&self.rescored) {
            return bad(
                "band search rescored",
                self.rescored.to_string(),
                "between 1 and 20",
            );
        }
        Ok(())
    }
}

/// Where a candidate band comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CandidateKind {
    /// A cell of the kurtogram grid.
    Grid,
    /// The wide default band of [`crate::diagnose`], re-scored as a safety net.
    WideDefault,
    /// A band centred on a peak of the fine spectral kurtosis (a resonance the grid cuts).
    Centred,
    /// A band the angle screen ranks high: its angle histogram is peaky (see
    /// the module docs, stage 1b).
    AngleScreen,
    /// A band fitted to the spectrum of the best band's hits (stage 3 in the module docs).
    HitSpectrum,
}

/// One candidate band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandCandidate {
    /// Lower edge, Hz.
    pub lo_hz: f64,
    /// Upper edge, Hz.
    pub hi_hz: f64,
    /// Kurtogram level (0, 1, 1.6, 2, …); for the wide default band, the level whose band
    /// width is closest.
    pub level: f64,
    /// Mean spectral kurtosis over the band (stage 1).
    pub kurtosis: f64,
    /// `kurtosis` over its standard error on stationary Gaussian noise, 2/√(frames · bins)
    /// (stage 1's ranking; see the module docs).
    pub kurtosis_z: f64,
    /// Evidence in threshold units (stage 2), for re-scored candidates.
    pub evidence: Option<f64>,
    /// Grid cell or the wide default.
    pub kind: CandidateKind,
}

/// The outcome of the band search.
#[derive(Debug, Clone, PartialEq)]
pub struct BandSelection {
    /// The chosen band `[lo, hi]`, Hz.
    pub chosen: [f64; 2],
    /// Its evidence, threshold units (see the module docs).
    pub score: f64,
    /// Index of the chosen band in `candidates`.
    pub chosen_index: usize,
    /// Every candidate: the grid cells, then the wide default band.
    pub candidates: Vec<BandCandidate>,
    /// Indices into `candidates` of the re-scored ones, best evidence first.
    pub rescored: Vec<usize>,
    /// The family-wise false-alarm probability the re-score used, and the diagnosis in the
    /// chosen band must use: the configured one divided by the number re-scored.
    pub false_alarm_probability: f64,
    /// Kurtogram levels, one per row of `kurtogram`.
    pub levels: Vec<f64>,
    /// Kurtosis per level (rows) and frequency cell (columns over [0, f_s/2]); NaN where no
    /// candidate.
    pub kurtogram: Array2<f64>,
    /// Half the sample rate, Hz: the right edge of the kurtogram.
    pub nyquist_hz: f64,
    /// Narrowest grid band allowed, Hz: [`BandSearchConfig::min_width_hz`], raised for a
    /// fast shaft by [`BandSearchConfig::min_independent_samples`].
    pub min_width_hz: f64,
}

/// The pipeline stages that the re-score runs, with their settings.
#[derive(Debug, Clone, Copy)]
pub struct RescoreStages<'a> {
    /// The processed shaft angle, without end guards (they depend on the band).
    pub shaft: &'a ShaftAngle,
    /// Butterworth order.
    pub filter_order: usize,
    /// Amplitude measure.
    pub amplitude: AmplitudeKind,
    /// Histogram settings.
    pub histogram: &'a HistogramConfig,
    /// Peak settings, as the diagnosis uses them (merge distance already capped); the
    /// false-alarm probability is divided by the number of bands re-scored.
    pub peaks: &'a PeakConfig,
}

/// Spectral kurtosis of every bin `0..=window/2` of a Hann-windowed STFT with hop
/// `window / 2` (see the module docs). Bins with no power get 0. Fewer samples than one window
/// give all zeros.
pub fn spectral_kurtosis(x: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(2);
    let bins = window / 2 + 1;
    let mut s2 = vec![0.0; bins];
    let mut s4 = vec![0.0; bins];
    if x.len() < window {
        return vec![0.0; bins];
    }
    let hop = (window / 2).max(1);
    let w = hann(window);
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(window);
    let mut input = fft.make_input_vec();
    let mut output = fft.make_output_vec();
    let mut scratch = fft.make_scratch_vec();
    let mut frames = 0usize;
    let mut start = 0;
    while start + window <= x.len() {
        for ((o, &v), &wv) in input.iter_mut().zip(&x[start..start + window]).zip(&w) {
            *o = v * wv;
        }
        fft.process_with_scratch(&mut input, &mut output, &mut scratch)
            .expect("buffers come from the plan");
        for ((c, a2), a4) in output.iter().zip(&mut s2).zip(&mut s4) {
            let p = c.norm_sqr();
            *a2 += p;
            *a4 += p * p;
        }
        frames += 1;
        start += hop;
    }
    let f = frames as f64;
    s2.iter()
        .zip(&s4)
        .map(|(&a2, &a4)| {
            let m2 = a2 / f;
            if m2 > 0.0 {
                (a4 / f) / (m2 * m2) - 2.0
            } else {
                0.0
            }
        })
        .collect()
}

/// Periodic Hann window (the STFT convention: the frames tile without a repeated endpoint).
fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        .collect()
}

/// One kurtogram level: its label, number of bands and STFT window.
#[derive(Debug, Clone, Copy)]
struct Level {
    label: f64,
    bands: usize,
}

fn grid_levels(levels: usize) -> Vec<Level> {
    let mut out = vec![Level {
        label: 0.0,
        bands: 1,
    }];
    for k in 1..=levels {
        out.push(Level {
            label: k as f64,
            bands: 1 << k,
        });
        if k < levels {
            out.push(Level {
                label: k as f64 + 0.6,
                bands: 3 << (k - 1),
            });
        }
    }
    out
}

/// The STFT window of a kurtogram level of bands `width_hz` wide: bin spacing half the band
/// width, f_s / N_w = width / 2.
fn screen_window(sample_rate_hz: f64, width_hz: f64) -> usize {
    ((2.0 * sample_rate_hz / width_hz).round() as usize).max(MIN_WINDOW)
}

/// The spectral kurtoses the search needs, computed once per window (several levels, the
/// centred candidates and the wide band share windows) and on both cores.
struct SpectralKurtoses(Vec<(usize, Vec<f64>)>);

impl SpectralKurtoses {
    /// Those of the screen's levels and of `extra` windows.
    fn new(accel: &[f64], sample_rate_hz: f64, cfg: &BandSearchConfig, extra: &[usize]) -> Self {
        let nyquist = sample_rate_hz / 2.0;
        let mut windows: Vec<usize> = grid_levels(cfg.levels)
            .iter()
            .map(|lv| nyquist / lv.bands as f64)
            .filter(|&width| width >= cfg.min_width_hz)
            .map(|width| screen_window(sample_rate_hz, width))
            .chain(extra.iter().copied())
            .collect();
        windows.sort_unstable();
        windows.dedup();
        // Longest first: the costs differ, and the last item taken decides the wait.
        windows.reverse();
        let sks = crate::parallel::map(&windows, crate::parallel::threads(), |&w| {
            spectral_kurtosis(accel, w)
        });
        Self(windows.into_iter().zip(sks).collect())
    }

    /// The spectral kurtosis at `window` (computed here if it was not planned).
    fn of(&self, accel: &[f64], window: usize) -> std::borrow::Cow<'_, [f64]> {
        match self.0.iter().find(|(w, _)| *w == window) {
            Some((_, sk)) => std::borrow::Cow::Borrowed(sk),
            None => std::borrow::Cow::Owned(spectral_kurtosis(accel, window)),
        }
    }
}

/// Stage 1 only: the grid candidates with their kurtosis, and the kurtogram.
fn screen(
    accel: &[f64],
    sample_rate_hz: f64,
    cfg: &BandSearchConfig,
    sks: &SpectralKurtoses,
) -> (Vec<BandCandidate>, Vec<f64>, Array2<f64>) {
    let nyquist = sample_rate_hz / 2.0;
    let max_hi = MAX_HIGH_FRACTION * sample_rate_hz;
    let levels = grid_levels(cfg.levels);
    let columns = 3usize << cfg.levels;
    let mut grid = Array2::from_elem((levels.len(), columns), f64::NAN);
    let mut out = Vec::new();
    for (row, lv) in levels.iter().enumerate() {
        let width = nyquist / lv.bands as f64;
        if width < cfg.min_width_hz {
            continue;
        }
        let window = screen_window(sample_rate_hz, width);
        let sk = sks.of(accel, window);
        let bin_hz = sample_rate_hz / window as f64;
        for i in 0..lv.bands {
            let lo = (i as f64 * width).max(cfg.min_low_hz);
            let hi = ((i + 1) as f64 * width).min(max_hi);
            if hi - lo < cfg.min_width_hz.max(0.5 * width) {
                continue;
            }
            let Some((kurtosis, bins)) = band_kurtosis(&sk, bin_hz, [lo, hi]) else {
                continue;
            };
            let kurtosis_z = kurtosis * standard_error_scale(accel.len(), window, bins);
            out.push(BandCandidate {
                lo_hz: lo,
                hi_hz: hi,
                level: lv.label,
                kurtosis,
                kurtosis_z,
                evidence: None,
                kind: CandidateKind::Grid,
            });
            // Cells whose centre lies in the nominal band of this candidate.
            let cell_hz = nyquist / columns as f64;
            let c0 = (i as f64 * width / cell_hz).round() as usize;
            let c1 = (((i + 1) as f64 * width / cell_hz).round() as usize).min(columns);
            for c in c0..c1 {
                let centre = (c as f64 + 0.5) * cell_hz;
                if centre >= lo && centre <= hi {
                    grid[[row, c]] = kurtosis;
                }
            }
        }
    }
    (out, levels.iter().map(|l| l.label).collect(), grid)
}

/// Mean SK of the bins whose centre lies in `band`, and their number; `None` when no bin does.
fn band_kurtosis(sk: &[f64], bin_hz: f64, band: [f64; 2]) -> Option<(f64, usize)> {
    let first = (band[0] / bin_hz).ceil() as usize;
    let last = ((band[1] / bin_hz).floor() as usize).min(sk.len().saturating_sub(1));
    (first <= last && !sk.is_empty()).then(|| {
        let m = last - first + 1;
        (sk[first..=last].iter().sum::<f64>() / m as f64, m)
    })
}

/// 1 / (standard error of a mean SK over `bins` bins on Gaussian noise) = √(frames·bins)/2:
/// the squared magnitude of a complex Gaussian STFT coefficient is exponential, whose
/// E[p²]/E[p]² estimate from F frames has standard deviation ≈ 2/√F; bins and
/// half-overlapping frames are treated as independent (which overstates the precision
/// a little, uniformly across levels).
fn standard_error_scale(samples: usize, window: usize, bins: usize) -> f64 {
    let hop = (window / 2).max(1);
    let frames = if samples >= window {
        (samples - window) / hop + 1
    } else {
        0
    };
    ((frames * bins) as f64).sqrt() / 2.0
}

fn overlap(a: &BandCandidate, b: &BandCandidate) -> f64 {
    let inter = (a.hi_hz.min(b.hi_hz) - a.lo_hz.max(b.lo_hz)).max(0.0);
    let union = a.hi_hz.max(b.hi_hz) - a.lo_hz.min(b.lo_hz);
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// The evidence of one band's peak analysis, in threshold units (see the module docs).
pub fn evidence(p: &PeakAnalysis) -> f64 {
    let thr = p.z_threshold;
    if !(thr.is_finite() && thr > 0.0) {
        return 0.0;
    }
    if p.groups.is_empty() {
        let max_z = p.z.iter().cloned().fold(0.0, f64::max);
        return (max_z / thr).clamp(0.0, 0.99);
    }
    let mut zs: Vec<f64> = p.groups.iter().map(|g| g.z).collect();
    zs.sort_by(|a, b| b.total_cmp(a));
    zs.iter()
        .take(GROUPS_COUNTED)
        .map(|z| (z / thr).min(GROUP_CAP))
        .sum()
}

/// Runs band-pass, amplitude, histogram and peak finding in one band and returns the peaks.
/// The stages after the amplitude read every `step`-th sample of it, as the diagnosis does
/// ([`crate::amplitude::envelope_step`]).
pub fn analyse_band(
    accel: &[f64],
    sample_rate_hz: f64,
    band_hz: [f64; 2],
    stages: &RescoreStages,
    false_alarm_probability: f64,
) -> Result<PeakAnalysis, DiagnoseError> {
    analyse_band_with(
        accel,
        sample_rate_hz,
        band_hz,
        stages,
        false_alarm_probability,
        &[],
    )
}

/// [`analyse_band`] with the pass-peak chunk lengths counted already.
fn analyse_band_with(
    accel: &[f64],
    sample_rate_hz: f64,
    band_hz: [f64; 2],
    stages: &RescoreStages,
    false_alarm_probability: f64,
    chunk_lens: &ChunkLens,
) -> Result<PeakAnalysis, DiagnoseError> {
    let filter = band_filter(accel, sample_rate_hz, band_hz, stages)?;
    let step = envelope_step(stages.amplitude, band_hz, sample_rate_hz);
    let amp = crate::spectral::band_amplitude(&filter, accel, stages.amplitude, step)?;
    analyse_amplitude(
        &amp,
        sample_rate_hz,
        band_hz,
        stages,
        false_alarm_probability,
        chunk_lens,
    )
}

/// The pass-peak chunk length ([`histogram::chunk_len`]) of each (end guard, step), samples:
/// it depends on the band only through these, which many bands share, so the search counts
/// it once per (guard, step) rather than once per band.
type ChunkLens = [((usize, usize), Result<f64, DiagnoseError>)];

/// The directions of `shaft` (picked every `step`-th sample of a record of `len`) with the
/// picked samples within `guard` of either end marked as dwell.
fn guarded_direction(shaft: &ShaftAngle, step: usize, guard: usize, len: usize) -> Vec<Direction> {
    let mut direction = shaft.direction.clone();
    mark_end_guards(&mut direction, step, guard, len);
    direction
}

/// The band-pass of one band, checked against the record's length and the shaft's.
fn band_filter(
    accel: &[f64],
    sample_rate_hz: f64,
    band_hz: [f64; 2],
    stages: &RescoreStages,
) -> Result<SosFilter, DiagnoseError> {
    let filter = butterworth_bandpass(stages.filter_order, band_hz[0], band_hz[1], sample_rate_hz)?;
    if accel.len() < filter.min_len() {
        return Err(DiagnoseError::TooShort {
            samples: accel.len(),
            needed: filter.min_len(),
        });
    }
    let n = stages.shaft.direction.len();
    if n != accel.len() {
        return Err(DiagnoseError::LengthMismatch {
            accel: accel.len(),
            angle: n,
        });
    }
    Ok(filter)
}

/// Histogram and peak finding of the amplitude `amp` of a signal band-passed to `band_hz`,
/// at every `step`-th sample of the record ([`crate::amplitude::envelope_step`]).
fn analyse_amplitude(
    amp: &[f64],
    sample_rate_hz: f64,
    band_hz: [f64; 2],
    stages: &RescoreStages,
    false_alarm_probability: f64,
    chunk_lens: &ChunkLens,
) -> Result<PeakAnalysis, DiagnoseError> {
    let n = stages.shaft.direction.len();
    let step = envelope_step(stages.amplitude, band_hz, sample_rate_hz);
    let guard = end_guard_samples(band_hz[0], sample_rate_hz, n);
    let shaft = stages.shaft.picked_for_histogram(step);
    let direction = guarded_direction(&shaft, step, guard, n);
    let chunk_len = match chunk_lens.iter().find(|(k, _)| *k == (guard, step)) {
        Some((_, len)) => len.clone()?,
        None => histogram::chunk_len(
            &shaft.angle_deg,
            &direction,
            &shaft.passes,
            stages.histogram,
        )?,
    };
    let hist = histogram::build_with_chunk_len(
        &shaft.angle_deg,
        amp,
        &direction,
        &shaft.passes,
        stages.histogram,
        chunk_len,
    )?;
    let mut cfg = *stages.peaks;
    cfg.false_alarm_probability = false_alarm_probability;
    cfg.independent_per_term = crate::diagnose::pass_peak_independence(
        stages.amplitude,
        chunk_len,
        band_hz,
        sample_rate_hz / step as f64,
    );
    Ok(peaks::find(&hist, &cfg))
}

/// Chooses the band-pass band (see the module docs).
///
/// Errors: invalid settings; a record too short to filter in any re-scored band; the
/// errors of the pipeline stages.
pub fn select_band(
    accel: &[f64],
    sample_rate_hz: f64,
    stages: &RescoreStages,
    cfg: &BandSearchConfig,
) -> Result<BandSelection, DiagnoseError> {
    cfg.validate()?;
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(DiagnoseError::Setting {
            name: "sample rate",
            value: sample_rate_hz.to_string(),
            expected: "a positive number of Hz",
        });
    }
    let nyquist = sample_rate_hz / 2.0;
    let min_width_hz = cfg.min_width_hz.max(
        cfg.min_independent_samples * median_speed_deg_s(stages.shaft)
            / stages.histogram.bin_width_deg,
    );
    let screen_cfg = BandSearchConfig {
        min_width_hz,
        ..*cfg
    };
    let sks = SpectralKurtoses::new(
        accel,
        sample_rate_hz,
        &screen_cfg,
        &[CENTRED_WINDOW, MIN_WINDOW],
    );
    let (mut candidates, levels, kurtogram) = screen(accel, sample_rate_hz, &screen_cfg, &sks);

    // The re-score set: the best distinct grid bands by standardised kurtosis, then the wide
    // default band.
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    order.sort_by(|&a, &b| {
        candidates[b]
            .kurtosis_z
            .total_cmp(&candidates[a].kurtosis_z)
    });
    let mut picked: Vec<usize> = Vec::new();
    for i in order {
        if picked.len() == cfg.rescored {
            break;
        }
        if picked
            .iter()
            .all(|&j| overlap(&candidates[i], &candidates[j]) <= MAX_OVERLAP)
        {
            picked.push(i);
        }
    }
    // Region by region, the best candidate whose centre lies in a region no pick covers yet:
    // a low structural mode or a hum harmonic can hold the top kurtosis ranks while the
    // resonance the hits excite ranks lower, so every part of the spectrum gets a re-score.
    let regions = spectral_regions(cfg.min_low_hz, MAX_HIGH_FRACTION * sample_rate_hz);
    let region_of = |c: &BandCandidate| {
        let centre = (c.lo_hz * c.hi_hz).sqrt();
        regions.iter().position(|r| centre >= r[0] && centre < r[1])
    };
    for r in 0..regions.len() {
        if picked.iter().any(|&j| region_of(&candidates[j]) == Some(r)) {
            continue;
        }
        let best = (0..candidates.len())
            .filter(|&i| region_of(&candidates[i]) == Some(r))
            .filter(|&i| {
                picked
                    .iter()
                    .all(|&j| overlap(&candidates[i], &candidates[j]) <= MAX_OVERLAP)
            })
            .max_by(|&a, &b| {
                candidates[a]
                    .kurtosis_z
                    .total_cmp(&candidates[b].kurtosis_z)
            });
        if let Some(i) = best {
            picked.push(i);
        }
    }
    // Bands centred on the strongest peaks of a fine spectral kurtosis: the dyadic grid puts
    // its edges at fixed frequencies, so a narrow resonance often straddles two cells and
    // neither holds most of its energy.
    let hi_limit = MAX_HIGH_FRACTION * sample_rate_hz;
    let fine_sk = sks.of(accel, CENTRED_WINDOW);
    // A candidate outside the grid, with the fine spectral kurtosis of its bins.
    let fine_candidate = |lo: f64, hi: f64, kind: CandidateKind| {
        let sk = band_kurtosis(&fine_sk, sample_rate_hz / CENTRED_WINDOW as f64, [lo, hi])
            .unwrap_or((0.0, 1));
        BandCandidate {
            lo_hz: lo,
            hi_hz: hi,
            level: (nyquist / (hi - lo)).log2().max(0.0),
            kurtosis: sk.0,
            kurtosis_z: sk.0 * standard_error_scale(accel.len(), CENTRED_WINDOW, sk.1),
            evidence: None,
            kind,
        }
    };
    for (centre, _) in kurtosis_peaks(
        &fine_sk,
        accel.len(),
        sample_rate_hz,
        cfg.min_low_hz,
        hi_limit,
    ) {
        for rel in CENTRED_WIDTHS {
            let half = 0.5 * rel * centre;
            let (lo, hi) = (
                (centre - half).max(cfg.min_low_hz),
                (centre + half).min(hi_limit),
            );
            if hi - lo < min_width_hz.max(0.5 * rel * centre) {
                // Too narrow for the shaft speed (see the module docs), or clipped.
                continue;
            }
            let c = fine_candidate(lo, hi, CandidateKind::Centred);
            // They refine the grid, so only other centred bands can make one redundant.
            if picked
                .iter()
                .filter(|&&j| candidates[j].kind == CandidateKind::Centred)
                .all(|&j| overlap(&c, &candidates[j]) <= MAX_OVERLAP)
            {
                candidates.push(c);
                picked.push(candidates.len() - 1);
            }
        }
    }
    // The angle screen's best bands: a record with few hits can hide its resonance from the
    // kurtosis, not from the angle histogram.
    if cfg.angle_screen {
        let screened = angle_screen::screen(
            accel,
            sample_rate_hz,
            stages.shaft,
            stages.histogram.bin_width_deg,
            [cfg.min_low_hz, hi_limit],
            min_width_hz,
            median_speed_deg_s(stages.shaft),
        );
        let mut taken = 0;
        for b in screened {
            if taken == angle_screen::TOP {
                break;
            }
            let c = fine_candidate(b.lo_hz, b.hi_hz, CandidateKind::AngleScreen);
            // A band much like one already re-scored adds nothing.
            if picked
                .iter()
                .all(|&j| overlap(&c, &candidates[j]) <= ANGLE_SCREEN_OVERLAP)
            {
                candidates.push(c);
                picked.push(candidates.len() - 1);
                taken += 1;
            }
        }
    }
    let (wide, _) = resolve_band(BandChoice::Default, sample_rate_hz)?;
    // The screen's estimate for the wide band, from the coarsest STFT.
    let wide_kurtosis = band_kurtosis(
        &sks.of(accel, MIN_WINDOW),
        sample_rate_hz / MIN_WINDOW as f64,
        wide,
    )
    .unwrap_or((0.0, 1));
    candidates.push(BandCandidate {
        lo_hz: wide[0],
        hi_hz: wide[1],
        level: (nyquist / (wide[1] - wide[0])).log2().max(0.0),
        kurtosis: wide_kurtosis.0,
        kurtosis_z: wide_kurtosis.0
            * standard_error_scale(accel.len(), MIN_WINDOW, wide_kurtosis.1),
        evidence: None,
        kind: CandidateKind::WideDefault,
    });
    picked.push(candidates.len() - 1);

    // Every band stage 3 may add counts in the correction, added or not.
    let budget = if cfg.hit_spectrum {
        hit_spectrum::WINDOWS
    } else {
        0
    };
    let alpha = stages.peaks.false_alarm_probability / (picked.len() + budget) as f64;
    // The pairs are independent: they run on both cores (two pairs at a time, so four
    // record-long buffers), and their results are applied in order, so the choice is the
    // same on any number of cores.
    let threads = crate::parallel::threads();
    let n = stages.shaft.direction.len();
    let mut keys: Vec<(usize, usize)> = picked
        .iter()
        .map(|&i| {
            let band = [candidates[i].lo_hz, candidates[i].hi_hz];
            (
                end_guard_samples(band[0], sample_rate_hz, n),
                envelope_step(stages.amplitude, band, sample_rate_hz),
            )
        })
        .collect();
    keys.sort_unstable();
    keys.dedup();
    // Only where the shaft's record matches the signal (else every band fails alike).
    let chunk_lens: Vec<((usize, usize), Result<f64, DiagnoseError>)> = if n == accel.len() {
        let lens = crate::parallel::map(&keys, threads, |&(guard, step)| {
            let shaft = stages.shaft.picked_for_histogram(step);
            let direction = guarded_direction(&shaft, step, guard, n);
            histogram::chunk_len(
                &shaft.angle_deg,
                &direction,
                &shaft.passes,
                stages.histogram,
            )
        });
        keys.into_iter().zip(lens).collect()
    } else {
        Vec::new()
    };
    let band = |i: usize| [candidates[i].lo_hz, candidates[i].hi_hz];
    let results = crate::parallel::map(&picked, threads, |&i| {
        let r = analyse_band_with(accel, sample_rate_hz, band(i), stages, alpha, &chunk_lens);
        (i, r)
    });
    let mut last_error = None;
    let mut analyses: Vec<Option<PeakAnalysis>> = vec![None; candidates.len()];
    for (i, r) in results {
        match r {
            Ok(p) => {
                candidates[i].evidence = Some(evidence(&p));
                analyses[i] = Some(p);
            }
            Err(e) => last_error = Some(e),
        }
    }
    let mut rescored: Vec<usize> = picked
        .into_iter()
        .filter(|&i| candidates[i].evidence.is_some())
        .collect();
    rank(&mut rescored, &candidates);
    // Stage 3: bands fitted to the spectrum of the best band's hits.
    if let (true, Some(&top)) = (cfg.hit_spectrum, rescored.first()) {
        let band = [candidates[top].lo_hz, candidates[top].hi_hz];
        let edges = [band[0].max(cfg.min_low_hz), band[1].min(hi_limit)];
        let fitted = analyses[top].as_ref().map_or_else(Vec::new, |p| {
            fitted_to_hits(accel, sample_rate_hz, stages, band, p, edges)
        });
        if !fitted.is_empty() {
            let mut added: Vec<usize> = Vec::new();
            for [f_lo, f_hi] in fitted {
                let mid = 0.5 * (f_lo + f_hi);
                let w = (f_hi - f_lo).max(min_width_hz);
                let (lo, hi) = (
                    (mid - 0.5 * w).max(cfg.min_low_hz),
                    (mid + 0.5 * w).min(hi_limit),
                );
                if hi - lo < min_width_hz {
                    continue;
                }
                let c = fine_candidate(lo, hi, CandidateKind::HitSpectrum);
                if added
                    .iter()
                    .any(|&j| overlap(&c, &candidates[j]) > MAX_OVERLAP)
                {
                    continue;
                }
                candidates.push(c);
                added.push(candidates.len() - 1);
            }
            let bands: Vec<[f64; 2]> = added
                .iter()
                .map(|&i| [candidates[i].lo_hz, candidates[i].hi_hz])
                .collect();
            let results = crate::parallel::map(&bands, threads, |&b| {
                analyse_band_with(accel, sample_rate_hz, b, stages, alpha, &chunk_lens)
            });
            for (&i, r) in added.iter().zip(results) {
                match r {
                    Ok(p) => {
                        candidates[i].evidence = Some(evidence(&p));
                        rescored.push(i);
                    }
                    Err(e) => last_error = Some(e),
                }
            }
            rank(&mut rescored, &candidates);
        }
    }
    let Some(&best) = rescored.first() else {
        return Err(last_error.unwrap_or(DiagnoseError::Band {
            lo_hz: cfg.min_low_hz,
            hi_hz: MAX_HIGH_FRACTION * sample_rate_hz,
            sample_rate_hz,
            nyquist_hz: nyquist,
        }));
    };
    Ok(BandSelection {
        chosen: [candidates[best].lo_hz, candidates[best].hi_hz],
        score: candidates[best].evidence.unwrap_or(0.0),
        chosen_index: best,
        candidates,
        rescored,
        false_alarm_probability: alpha,
        levels,
        kurtogram,
        nyquist_hz: nyquist,
        min_width_hz,
    })
}

/// Stage 3 (see the module docs): the bands [`hit_spectrum`] fits to the hits of `analysis`'s
/// groups, found in `band` (its amplitude is computed again: the re-score keeps no
/// record-long buffer per band), within `edges_hz`. Empty without a group.
fn fitted_to_hits(
    accel: &[f64],
    sample_rate_hz: f64,
    stages: &RescoreStages,
    band: [f64; 2],
    analysis: &PeakAnalysis,
    edges_hz: [f64; 2],
) -> Vec<[f64; 2]> {
    let angles: Vec<f64> = analysis
        .groups
        .iter()
        .flat_map(|g| g.peaks.iter().map(|k| k.angle_deg))
        .collect();
    if angles.is_empty() {
        return Vec::new();
    }
    let Ok(filter) = band_filter(accel, sample_rate_hz, band, stages) else {
        return Vec::new();
    };
    let step = envelope_step(stages.amplitude, band, sample_rate_hz);
    let Ok(amp) = crate::spectral::band_amplitude(&filter, accel, stages.amplitude, step) else {
        return Vec::new();
    };
    let hits = hit_spectrum::hit_times(
        stages.shaft,
        &amp,
        step,
        &angles,
        stages.histogram.bin_width_deg,
    );
    hit_spectrum::resonance(accel, sample_rate_hz, &hits, edges_hz)
}

/// Orders re-scored candidate indices best first: by evidence, ties by standardised kurtosis.
fn rank(rescored: &mut [usize], candidates: &[BandCandidate]) {
    rescored.sort_by(|&a, &b| {
        let (ca, cb) = (&candidates[a], &candidates[b]);
        cb.evidence
            .unwrap_or(0.0)
            .total_cmp(&ca.evidence.unwrap_or(0.0))
            .then(cb.kurtosis_z.total_cmp(&ca.kurtosis_z))
    });
}

/// The two strongest peaks `(frequency, kurtosis)` of the spectral kurtosis `sk` of a record
/// of `samples` at [`CENTRED_WINDOW`] samples per window, smoothed over three bins, between `lo_hz` and `hi_hz`; the second
/// at least 25 % away from the first. Only positive (impulsive) peaks count.
fn kurtosis_peaks(
    sk: &[f64],
    samples: usize,
    sample_rate_hz: f64,
    lo_hz: f64,
    hi_hz: f64,
) -> Vec<(f64, f64)> {
    if samples < 4 * CENTRED_WINDOW || sk.len() < 3 {
        return Vec::new();
    }
    let bin_hz = sample_rate_hz / CENTRED_WINDOW as f64;
    let smooth: Vec<(f64, f64)> = (1..sk.len() - 1)
        .map(|k| (k as f64 * bin_hz, (sk[k - 1] + sk[k] + sk[k + 1]) / 3.0))
        .filter(|&(f, v)| f >= lo_hz && f <= hi_hz && v > 0.0)
        .collect();
    let mut out: Vec<(f64, f64)> = Vec::new();
    if let Some(&first) = smooth.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
        out.push(first);
        if let Some(&second) = smooth
            .iter()
            .filter(|(f, _)| (f / first.0).ln().abs() > 1.25f64.ln())
            .max_by(|a, b| a.1.total_cmp(&b.1))
        {
            out.push(second);
        }
    }
    out
}

/// [`SPECTRAL_REGIONS`] log-spaced frequency regions `[lo, hi)` between `lo_hz` and `hi_hz`.
fn spectral_regions(lo_hz: f64, hi_hz: f64) -> Vec<[f64; 2]> {
    if !(lo_hz > 0.0 && hi_hz > lo_hz) {
        return Vec::new();
    }
    let step = (hi_hz / lo_hz).powf(1.0 / SPECTRAL_REGIONS as f64);
    (0..SPECTRAL_REGIONS)
        .map(|k| {
            let a = lo_hz * step.powi(k as i32);
            [a, a * step]
        })
        .collect()
}

/// Median |speed| of the moving samples, °/s (0 when none moves).
fn median_speed_deg_s(shaft: &ShaftAngle) -> f64 {
    let mut v: Vec<f64> = shaft
        .speed_deg_s
        .iter()
        .zip(&shaft.direction)
        .filter(|(_, &d)| d != Direction::Dwell)
        .map(|(s, _)| s.abs())
        .collect();
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{self, MotionProfile, SynthConfig};
    use crate::FaultKind;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn white(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| StandardNormal.sample(&mut rng)).collect()
    }

    /// Slow reference: every frame's DFT by the definition, O(N_w²) per frame.
    fn spectral_kurtosis_direct(x: &[f64], window: usize) -> Vec<f64> {
        let hop = window / 2;
        let bins = window / 2 + 1;
        let w = hann(window);
        let (mut s2, mut s4, mut frames) = (vec![0.0; bins], vec![0.0; bins], 0.0);
        let mut start = 0;
        while start + window <= x.len() {
            for k in 0..bins {
                let (mut re, mut im) = (0.0, 0.0);
                for n in 0..window {
                    let ph = -2.0 * std::f64::consts::PI * (k * n) as f64 / window as f64;
                    let v = x[start + n] * w[n];
                    re += v * ph.cos();
                    im += v * ph.sin();
                }
                let p = re * re + im * im;
                s2[k] += p;
                s4[k] += p * p;
            }
            frames += 1.0;
            start += hop;
        }
        (0..bins)
            .map(|k| {
                let m2 = s2[k] / frames;
                (s4[k] / frames) / (m2 * m2) - 2.0
            })
            .collect()
    }

    #[test]
    fn spectral_kurtosis_matches_direct_dft() {
        // Noise with sparse bursts, so SK is far from 0 in some bins.
        let mut x = white(3000, 11);
        for start in [400, 1700, 2600] {
            for i in 0..40 {
                x[start + i] += 8.0 * (0.9 * i as f64).sin() * (-(i as f64) / 10.0).exp();
            }
        }
        for window in [16, 48, 64] {
            let fast = spectral_kurtosis(&x, window);
            let slow = spectral_kurtosis_direct(&x, window);
            for (k, (a, b)) in fast.iter().zip(&slow).enumerate() {
                // Relative to the moments' scale: only rounding differs.
                assert!(
                    (a - b).abs() < 1e-9 * (1.0 + b.abs()),
                    "{window} {k}: {a} {b}"
                );
            }
        }
    }

    #[test]
    fn spectral_kurtosis_of_analytic_cases() {
        // White Gaussian noise: SK ≈ 0. 2^16 samples, window 64: ~2000 frames, so the
        // standard error of one bin is about 2/√2000 ≈ 0.045 (frames overlap, a little
        // more); the mean over 31 interior bins is well inside 0.05.
        let sk = spectral_kurtosis(&white(1 << 16, 3), 64);
        let mean = sk[1..32].iter().sum::<f64>() / 31.0;
        assert!(mean.abs() < 0.05, "{mean}");
        assert!(sk[1..32].iter().all(|v| v.abs() < 0.3), "{sk:?}");
        // A tone on a bin centre: constant |X|, SK = −1 exactly.
        let x: Vec<f64> = (0..8192)
            .map(|i| (2.0 * std::f64::consts::PI * 5.0 * i as f64 / 32.0 + 0.3).sin())
            .collect();
        assert!((spectral_kurtosis(&x, 32)[5] + 1.0).abs() < 1e-9);
    }

    #[test]
    fn grid_follows_antoni_levels() {
        let l = grid_levels(3);
        let labels: Vec<f64> = l.iter().map(|v| v.label).collect();
        assert_eq!(labels, vec![0.0, 1.0, 1.6, 2.0, 2.6, 3.0]);
        let bands: Vec<usize> = l.iter().map(|v| v.bands).collect();
        assert_eq!(bands, vec![1, 2, 3, 4, 6, 8]);
    }

    #[test]
    fn screen_respects_edges_and_widths() {
        let cfg = BandSearchConfig::default();
        let fs = 20_000.0;
        let x = white(1 << 15, 5);
        let sks = SpectralKurtoses::new(&x, fs, &cfg, &[]);
        let (cands, levels, grid) = screen(&x, fs, &cfg, &sks);
        assert_eq!(grid.nrows(), levels.len());
        assert_eq!(grid.ncols(), 3 << cfg.levels);
        assert!(!cands.is_empty());
        for c in &cands {
            assert!(c.lo_hz >= cfg.min_low_hz, "{c:?}");
            assert!(c.hi_hz <= MAX_HIGH_FRACTION * fs + 1e-9, "{c:?}");
            assert!(c.hi_hz - c.lo_hz >= cfg.min_width_hz, "{c:?}");
        }
    }

    /// The re-scored candidates of one kind, best first.
    fn rescored_of(sel: &BandSelection, kind: CandidateKind) -> Vec<&BandCandidate> {
        sel.rescored
            .iter()
            .map(|&i| &sel.candidates[i])
            .filter(|c| c.kind == kind)
            .collect()
    }

    fn rescore_on(out: &synth::SynthOutput) -> BandSelection {
        rescore_with(out, &BandSearchConfig::default())
    }

    fn rescore_with(out: &synth::SynthOutput, cfg: &BandSearchConfig) -> BandSelection {
        let rec = &out.recording;
        let shaft = crate::testutil::shaft_of(rec);
        let stages = RescoreStages {
            shaft: &shaft,
            filter_order: 4,
            amplitude: AmplitudeKind::Envelope,
            histogram: &HistogramConfig::default(),
            peaks: &PeakConfig::default(),
        };
        select_band(&rec.accel, rec.sample_rate_hz, &stages, cfg).unwrap()
    }

    /// A slow trapezoidal stroke (5 RPM, 8 s strokes, 1 s dwells) for 20 s at 25.6 kHz, the
    /// mode at 2 % damping.
    pub(super) fn faulty(
        resonance_hz: f64,
        snr: f64,
        fault: Option<FaultKind>,
        seed: u64,
    ) -> SynthConfig {
        SynthConfig {
            fault,
            profile: MotionProfile::Trapezoidal {
                speed_rpm: 5.0,
                stroke_s: 8.0,
                dwell_s: 1.0,
                ramp_s: 0.0,
            },
            duration_s: 20.0,
            sample_rate_hz: 25_600.0,
            resonance_hz,
            damping_ratio: 0.02,
            snr,
            seed,
            ..SynthConfig::default()
        }
    }

    #[test]
    fn chosen_band_contains_the_resonance() {
        for (res, seed) in [(3000.0, 1), (7000.0, 2)] {
            let out = synth::generate(&faulty(res, 4.0, Some(FaultKind::OuterRace), seed)).unwrap();
            let sel = rescore_on(&out);
            assert!(
                sel.chosen[0] < res && res < sel.chosen[1],
                "resonance {res}: chose {:?}",
                sel.chosen
            );
            // Narrower than the wide band, with significant groups (evidence ≥ 1).
            assert!(sel.chosen[1] - sel.chosen[0] < 5000.0, "{:?}", sel.chosen);
            assert!(sel.score >= 1.0, "{}", sel.score);
            // The best kurtosis is near the resonance too.
            let best = sel
                .candidates
                .iter()
                .max_by(|a, b| a.kurtosis.total_cmp(&b.kurtosis))
                .unwrap();
            assert!(best.lo_hz < res * 1.1 && res * 0.9 < best.hi_hz, "{best:?}");
        }
    }

    #[test]
    fn a_resonance_on_a_grid_edge_gets_a_centred_band() {
        // At 25.6 kHz the level-3 cells have edges at multiples of 1600 Hz: a resonance at
        // 3200 Hz is cut in two by the grid. The fine kurtosis finds it and a centred band
        // around it is re-scored.
        let out = synth::generate(&faulty(3200.0, 4.0, Some(FaultKind::OuterRace), 7)).unwrap();
        let sel = rescore_on(&out);
        let centred = rescored_of(&sel, CandidateKind::Centred);
        assert!(
            centred
                .iter()
                .any(|c| c.lo_hz < 3000.0 && c.hi_hz > 3400.0 && c.evidence.is_some()),
            "{centred:?}"
        );
        // The chosen band holds the resonance.
        assert!(
            sel.chosen[0] < 3200.0 && sel.chosen[1] > 3200.0,
            "{:?}",
            sel.chosen
        );
    }

    #[test]
    fn bands_fitted_to_the_hits_join_the_rescore() {
        // A mode of 2ζf = 160 Hz at 4 kHz: the grid's cells are many times wider. Once a
        // re-scored band shows a group, bands fitted to its hits' spectrum are re-scored too,
        // hold the mode, and are narrower than the grid band they came from.
        let cfg = faulty(4000.0, 3.0, Some(FaultKind::OuterRace), 21);
        let out = synth::generate(&cfg).unwrap();
        let sel = rescore_on(&out);
        let fitted = rescored_of(&sel, CandidateKind::HitSpectrum);
        assert!(!fitted.is_empty(), "{:?}", sel.rescored);
        assert!(fitted.len() <= hit_spectrum::WINDOWS);
        // The best band before stage 3: the best of the others.
        let source = sel
            .rescored
            .iter()
            .map(|&i| &sel.candidates[i])
            .find(|c| c.kind != CandidateKind::HitSpectrum)
            .unwrap();
        for c in &fitted {
            assert!(c.lo_hz < 4000.0 && 4000.0 < c.hi_hz, "{c:?}");
            assert!(
                c.hi_hz - c.lo_hz < source.hi_hz - source.lo_hz,
                "{c:?} {source:?}"
            );
            assert!(c.evidence.is_some());
        }
        let m = sel.rescored.len() - fitted.len() + hit_spectrum::WINDOWS;
        assert!((sel.false_alarm_probability - 0.01 / m as f64).abs() < 1e-15);
        // Turned off, the stage adds nothing and counts nothing.
        let off = BandSearchConfig {
            hit_spectrum: false,
            ..BandSearchConfig::default()
        };
        let plain = rescore_with(&out, &off);
        assert!(plain
            .candidates
            .iter()
            .all(|c| c.kind != CandidateKind::HitSpectrum));
        assert!((plain.false_alarm_probability - 0.01 / plain.rescored.len() as f64).abs() < 1e-15);
    }

    #[test]
    fn white_noise_gives_a_low_score() {
        // Healthy bearing: noise only. No re-scored band shows a group.
        for seed in [3, 4] {
            let out = synth::generate(&faulty(3000.0, 4.0, None, seed)).unwrap();
            let sel = rescore_on(&out);
            assert!(sel.score < 1.0, "{seed}: {}", sel.score);
            let grid_max = sel
                .candidates
                .iter()
                .map(|c| c.kurtosis)
                .fold(f64::MIN, f64::max);
            assert!(grid_max < 0.3, "{grid_max}");
            // The kurtosis ranking's picks and the wide band, plus at most one per spectral
            // region and the centred bands.
            let base = BandSearchConfig::default().rescored + 1;
            let most = base + SPECTRAL_REGIONS + 2 * CENTRED_WIDTHS.len();
            assert!(
                (base..=most).contains(&sel.rescored.len()),
                "{}",
                sel.rescored.len()
            );
            // No group, so no band fitted to hits; the correction still counts the bands that
            // stage could have added.
            assert!(sel
                .candidates
                .iter()
                .all(|c| c.kind != CandidateKind::HitSpectrum));
            let m = (sel.rescored.len() + hit_spectrum::WINDOWS) as f64;
            assert!((sel.false_alarm_probability - 0.01 / m).abs() < 1e-15);
        }
    }

    /// Regression (dev evaluation, seeds 1027, 1099, 1113, 1122): healthy one-way recordings
    /// at 6–50 RPM chose 150–200 Hz bands and reported groups under the Gumbel thresholds.
    /// With the max-of-n thresholds they stay healthy, and the chosen band gives each 1° band
    /// at least the floor of independent values.
    #[test]
    fn fast_healthy_shafts_do_not_get_false_alarms_from_narrow_bands() {
        use crate::diagnose::{diagnose, BandSource, DiagnoseConfig};
        use crate::matching::Verdict;
        use crate::synth::SpeedModulation;
        for (rpm, seed) in [(45.0, 1), (25.0, 2), (6.0, 3)] {
            let cfg = SynthConfig {
                fault: None,
                profile: MotionProfile::OneWay {
                    mean_rpm: rpm,
                    variation: 0.2,
                    modulation_period_s: 4.0,
                    modulation: SpeedModulation::SmoothRandom,
                },
                duration_s: 720.0 / (rpm * 6.0),
                sample_rate_hz: 20_000.0,
                seed,
                ..SynthConfig::default()
            };
            let out = synth::generate(&cfg).unwrap();
            let d = diagnose(&out.recording, &DiagnoseConfig::new(cfg.geometry)).unwrap();
            assert_eq!(d.band_source, BandSource::Auto);
            assert_eq!(d.verdict, Verdict::None, "{rpm} RPM: band {:?}", d.band_hz);
            let sel = d.band_selection.unwrap();
            // 2 values × ω / 1°, ω the median speed (within the ±20 % modulation).
            assert!(
                sel.min_width_hz >= 2.0 * rpm * 6.0 * 0.75,
                "{}",
                sel.min_width_hz
            );
            assert!(d.band_hz[1] - d.band_hz[0] >= sel.min_width_hz * 0.999);
        }
    }

    #[test]
    fn evidence_ranks_groups_above_none() {
        let mut p = PeakAnalysis {
            floor: 0.0,
            baseline: vec![],
            z_threshold: 4.0,
            z_threshold_max: 4.0,
            bands_tested: 10,
            tested: vec![],
            z: vec![1.0, 3.0, 2.0],
            peaks: vec![],
            groups: vec![],
            rejected_as_impulse: vec![],
            independent_per_term: f64::INFINITY,
            baseline_bands: 10,
        };
        assert!((evidence(&p) - 0.75).abs() < 1e-12);
        let g = |z: f64| crate::peaks::PeakGroup {
            angle_deg: 0.0,
            width_deg: 0.0,
            amplitude: 1.0,
            z,
            passes: 1,
            recurrence: crate::peaks::Recurrence::Unchecked,
            pass_consistency: None,
            peaks: vec![],
        };
        p.groups = vec![g(100.0)];
        assert!((evidence(&p) - GROUP_CAP).abs() < 1e-12);
        p.groups = vec![g(8.0), g(8.0), g(4.4), g(30.0)];
        // Three strongest: 30 (capped at 3), 8, 8 → 3 + 2 + 2.
        assert!((evidence(&p) - 7.0).abs() < 1e-12);
    }

    #[test]
    fn invalid_settings_are_rejected() {
        let bad = BandSearchConfig {
            levels: 0,
            ..BandSearchConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(DiagnoseError::Setting { name, .. }) if name.contains("levels")
        ));
        let bad = BandSearchConfig {
            min_low_hz: f64::NAN,
            ..BandSearchConfig::default()
        };
        assert!(bad.validate().is_err());
    }
}
