//! Cross-pass consistency: does a peak recur on most passes, or did one pass make it?
//!
//! A fault hit recurs at (nearly) the same shaft angle on every pass over the spall: the balls
//! and the spall are where the shaft angle puts them, up to cage slip. A spurious impulse (a
//! knock, a tool, an electrical spike) lands on one pass. The pass-peak histogram divides a
//! one-off impulse by the number of passes, but an impulse twice as strong as the hits on a
//! band with ten passes still reaches 40 % of a hit's squared height, enough to pass the
//! histogram's significance test; so the histogram alone cannot tell the two apart. This
//! module counts, per angle band, on how many of the passes that covered it the envelope rose
//! above the noise, and asks whether that count is more than noise (and the recording's own
//! rate of spurious impulses) gives.
//!
//! # Statistic
//! 1. **Cells.** For every pass `p` and band `b` (bands of `bin_width_deg` aligned to
//!    multiples of the width, as in [`crate::histogram`]) the accumulator keeps the largest
//!    squared envelope `x²` and the number of samples `m` (moving samples only).
//! 2. **Noise scale.** Under Gaussian noise the squared envelope is exponential with mean `μ`,
//!    so the maximum of `m` samples has distribution `F(t) = (1 − e^{−t/μ})^m` (a Gumbel law
//!    for large `m`), whose median is `μ · (−ln(1 − 2^{−1/m}))`. `μ̂` is the median over all
//!    cells of `x² / (−ln(1 − 2^{−1/m}))`: robust, since hits and impulses fill few cells, and
//!    it allows for cells holding different numbers of samples (the shaft lingers near a
//!    reversal).
//! 3. **Exceedance.** The window `b − r ..= b + r` of a pass (`r` =
//!    [`ConsistencyConfig::neighbour_bands`], default 1: slip and the forward/reverse offset
//!    move a hit by up to a band between passes) is one cell of `m` = its samples and `x²` =
//!    its largest value, scored `u = −ln(1 − F(x²))`, computed as
//!    `−ln(−expm1(m · ln1p(−e^{−x²/μ̂})))`. Under independent noise `u` is a standard
//!    exponential; the envelope's samples are correlated over about one over the bandwidth,
//!    which shifts it, so the threshold is `q = median(u) / ln 2 · ln(1/π)` (exact for
//!    independent noise, self-scaled otherwise), with π
//!    [`ConsistencyConfig::cell_exceedance`] (default 0.05). Pass `p` *hits* band `b` when its
//!    window scores above `q`.
//! 4. **Count.** `n_b` is the number of passes with a sample in band `b`, `k_b` the number of
//!    them that hit it.
//! 5. **Self-calibrated rate.** Under noise alone a pass hits a band with probability
//!    `π`. Spurious impulses, hum residue and non-Gaussian noise
//!    raise it, so the rate used is `p0 = max(π, median_b k_b / n_b)` over bands with
//!    `n_b ≥` [`ConsistencyConfig::min_passes`]: the median is that of the background, since
//!    fault bands are few, and it absorbs the spurious-impulse rate of this recording.
//! 6. **Test.** `P_b = P(K ≥ k_b − 1 | n_b − 1, p0)`, the binomial upper tail (summed in log
//!    space with `lgamma`) with the strongest pass left out, so that one impulse does not count
//!    as its own recurrence. Band `b` is consistent when `P_b ≤ α / N`, α
//!    [`ConsistencyConfig::false_alarm_probability`] (default 0.01), with `N` (Bonferroni) the
//!    bands with `n_b ≥ min_passes` in [`ConsistencyAccumulator::finish`], and the candidate
//!    peaks tested in [`crate::peaks::require_consistency`] ([`PassConsistency::judge`]).
//!    A band where even a hit on every pass could not reach that level (`p0^(n_b − 1) > α / N`:
//!    three passes at p0 = 0.05 give 0.0025) is [`BandVerdict::Undetermined`], not
//!    inconsistent: its count cannot tell a hit from a one-off.
//!
//! # Measured (dev set, 100 cases, `scripts/evaluate.sh --count 100 --threads 2`)
//! With [`ConsistencyMode::Required`]: isolation 0.54 → 0.40, detection 0.81 → 0.66, false
//! alarms 0.09 → 0.00 (1 of 11 healthy cases → 0). Real hits at low SNR do not rise above the
//! per-pass noise on most passes (the pass-peak histogram averages over passes and sees them),
//! so the count test rejects them too. Hence the default [`ConsistencyMode::ReportOnly`].
//!
//! # One-off impulses
//! [`PassConsistency::one_off_rate`] is the share of cells significant on their own (score
//! over `ln(N/α)` in the self-scaled unit, `N` the cells) that no other pass matches within
//! ± `r` bands, among the cells of bands two or more passes cover: the rate of impulses that
//! struck once. [`PassConsistency::two_impulse_coincidences`] turns it into the expected
//! number of bands of three or four passes where two of them coincide, which
//! [`crate::peaks::PeakConfig::two_out_coincidences`] compares with its limit. Under noise
//! alone the rate is about α/N; a fault's hits that recur match each other and are not
//! counted, but a fault's hits that strike once (a ball spall facing a race on one pass) are.
//!
//! With fewer than `min_passes` (default 3) passes over a band (one-way rotation over a few
//! revolutions: every band is passed once or twice) a count cannot tell a recurring hit from
//! an impulse, and the band is [`BandVerdict::Undetermined`]; there the spacing test of
//! [`crate::matching`] (a comb of hits at the characteristic angle) is what rejects scattered
//! impulses.
//!
//! # Slip drift
//! Cage slip moves a hit's shaft angle from pass to pass: the balls fall behind their
//! kinematic place by an amount that varies along the record, so over a long record an edge
//! wanders over a few degrees (dev case 1320, an outer race spall struck on six passes: one
//! edge's hits between 99.2° and 101.5°, the other's between 93.3° and 95.6°). A 1° band then
//! holds the hit on one or two passes, and a check that leaves each band's strongest passes
//! out ([`crate::peaks`]) sees nothing recur. [`PassConsistency::drift`] keeps, per band and
//! pass, the score of the wider window `b ± R` ([`ConsistencyConfig::drift_bands`], default 2:
//! 5° at 1° bands), scored as in step 3 and self-scaled (divided by its median over all cells
//! / ln 2) so that noise gives standard exponentials. [`PassConsistency::drift_tail_at`] leaves
//! a band's `t` strongest passes out as possible impulses, whatever they hold, and asks
//! whether a strict majority of the rest stands above noise: with `x` the `m`-th largest
//! remaining score, `m = ⌊(n − t)/2⌋ + 1`, the tail is `P(K ≥ m)`, `K ~ Binomial(n − t,
//! e^{−x})`. An order statistic rather than a sum, so that one more strong impulse in the
//! window cannot carry the test: with the sum of the remaining scores, a third impulse
//! within ± 2 bands passed it on impulse-rich records (dev case 1172, healthy, an impulse a
//! second: three impulses within 3°). With the null taken over all `n` passes (`P(K ≥ t +
//! m)`, `K ~ Binomial(n, e^{−x})`), two impulses within the window left noise that passed on
//! 4 of 40 seeds at 0.01; the null over the `n − t` passes left, which are noise whatever the
//! strongest held, is the one the count test uses (its strongest pass left out).
//!
//! # Streaming
//! [`ConsistencyAccumulator::push`] takes a chunk of samples of one pass and may be called
//! chunk by chunk, in any order of passes; [`ConsistencyAccumulator::finish`] does the rest.
//! The memory is one cell per pass and band visited.
//!
//! Hand-written: the statistic is specific to this pipeline; the binomial tail uses
//! [`libm::lgamma`].
//!
//! ```
//! use angle_diag::angle::Direction;
//! use angle_diag::consistency::{ConsistencyAccumulator, ConsistencyConfig};
//! let mut acc = ConsistencyAccumulator::new(1.0).unwrap();
//! let angle: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
//! let env = vec![1.0; 100];
//! for pass in 0..4 {
//!     acc.push(&angle, &env, &[Direction::Forward; 100], pass).unwrap();
//! }
//! let c = acc.finish(&ConsistencyConfig::default());
//! assert_eq!(c.at(5.5).unwrap().passes, 4);
//! ```

use serde::Serialize;

use crate::angle::Direction;
use crate::error::DiagnoseError;

/// Whether peaks must be consistent across passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConsistencyMode {
    /// A peak over a band covered by at least `min_passes` passes is kept only if the band is
    /// consistent.
    Required,
    /// The counts are computed and reported (and the confidence uses them), but no peak is
    /// dropped (the default: on the dev evaluation set `Required` removed the one false alarm
    /// of 100 cases but cost 0.15 of detection; see the module docs).
    ReportOnly,
}

/// Cross-pass consistency settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConsistencyConfig {
    /// Whether inconsistent peaks are dropped. Default [`ConsistencyMode::ReportOnly`].
    pub mode: ConsistencyMode,
    /// `π`: probability under noise that one cell (pass × band) exceeds. Default 0.05.
    pub cell_exceedance: f64,
    /// `r`: a pass hits band `b` if a cell within `b ± r` exceeds, bands. Default 1.
    pub neighbour_bands: usize,
    /// Bands covered by fewer passes are not tested. Default 3.
    pub min_passes: u32,
    /// Family-wise false-alarm probability of the test over the bands tested. Default 0.01.
    pub false_alarm_probability: f64,
    /// `R`: the reach of the slip-drift scores ([`PassConsistency::drift`]), bands: a pass's
    /// score for band `b` is that of its window `b ± R`. Default 2.
    pub drift_bands: usize,
}

impl Default for ConsistencyConfig {
    fn default() -> Self {
        Self {
            mode: ConsistencyMode::ReportOnly,
            cell_exceedance: 0.05,
            neighbour_bands: 1,
            min_passes: 3,
            false_alarm_probability: 0.01,
            drift_bands: 2,
        }
    }
}

/// What the test says of a band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BandVerdict {
    /// More passes hit the band than noise and impulses explain.
    Consistent,
    /// Enough passes, but too few hit it: a one-off.
    Inconsistent,
    /// Fewer than `min_passes` passes covered the band.
    Undetermined,
}

/// The counts of one band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandConsistency {
    /// `k`: passes that hit the band (a cell within ± r above the noise).
    pub passes_hit: u32,
    /// `n`: passes that covered the band.
    pub passes: u32,
    /// `P(K ≥ k | n, p0)`, the binomial upper tail.
    pub tail_probability: f64,
    /// The test's verdict.
    pub verdict: BandVerdict,
}

impl BandConsistency {
    /// The hit stood above the per-pass noise on exactly one of the three or more passes that
    /// covered the band: what a one-off impulse gives, and no sign of recurrence
    /// ([`crate::peaks`], "Recurrence of a peak").
    pub fn seen_on_one_pass_only(&self) -> bool {
        self.passes >= 3 && self.passes_hit == 1
    }
}

/// Consistency of every band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PassConsistency {
    /// Band width, degrees.
    pub bin_width_deg: f64,
    /// Absolute index (`floor(angle / width)`) of `bands[0]`.
    pub first_band: i64,
    /// One entry per band from `first_band` on.
    pub bands: Vec<BandConsistency>,
    /// `μ̂`: the noise mean of the squared envelope.
    pub noise_mean_sq: f64,
    /// `p0`: the per-pass hit rate of the background.
    pub background_rate: f64,
    /// `N`: the bands tested.
    pub bands_tested: usize,
    /// `α / N`: a band's tail probability must not exceed this.
    pub tail_threshold: f64,
    /// `p_e`: the share of cells (pass × band, over bands that two or more passes cover)
    /// holding a *one-off impulse*: a cell significant on its own (at the family-wise level
    /// α over all cells) with no such cell on another pass within ± `r` bands.
    pub one_off_rate: f64,
    /// `E₂ = Σ_b C(n_b, 2) ((2r + 1) p_e)²` over the bands of three or four passes: the
    /// expected number of such bands in which two one-off impulses of different passes
    /// strike within ± `r` of each other. Leaving the strongest pass out does not remove
    /// such a coincidence, so where `E₂` exceeds
    /// [`crate::peaks::PeakConfig::two_out_coincidences`] the diagnosis leaves two out there
    /// (see the module docs).
    pub two_impulse_coincidences: f64,
    /// The slip-drift scores of every band (from `first_band` on, as `bands`): one per pass
    /// that covered it, the window `b ± R` ([`ConsistencyConfig::drift_bands`]) scored as in
    /// the count test and self-scaled to a standard exponential under noise (divided by
    /// median/ln 2), largest first. [`PassConsistency::drift_tail_at`] tests them.
    pub drift: Vec<Vec<f64>>,
}

impl PassConsistency {
    /// The counts of the band holding an angle, if any pass covered it.
    pub fn at(&self, angle_deg: f64) -> Option<&BandConsistency> {
        self.index_of(angle_deg)
            .and_then(|b| self.bands.get(b))
            .filter(|c| c.passes > 0)
    }

    /// The index into `bands` (and `drift`) of the band holding an angle, if at or after
    /// `first_band`.
    fn index_of(&self, angle_deg: f64) -> Option<usize> {
        usize::try_from((angle_deg / self.bin_width_deg).floor() as i64 - self.first_band).ok()
    }

    /// The slip-drift test of the band holding an angle ([`PassConsistency::drift`]), its
    /// `leave_out` strongest passes (`t`) left out as possible one-off impulses: the number of
    /// passes `n` that covered it, and the probability that noise alone puts a strict
    /// majority of the passes that remain, `m = ⌊(n − t)/2⌋ + 1` of them, as high as the
    /// `m`-th largest score `x` among them: `P(K ≥ m)` for `K ~ Binomial(n − t, e^{−x})` (a
    /// score exceeds `x` with probability `e^{−x}` under noise). The passes left out are
    /// taken as impulses, whatever they hold, and the rest as noise: the null of the count
    /// test with its strongest pass left out. `None` where no pass remains.
    pub fn drift_tail_at(&self, angle_deg: f64, leave_out: usize) -> Option<(usize, f64)> {
        let scores = self.index_of(angle_deg).and_then(|b| self.drift.get(b))?;
        let n = scores.len();
        if n <= leave_out {
            return None;
        }
        let rest = n - leave_out;
        let m = rest / 2 + 1;
        let x = scores[leave_out + m - 1];
        Some((n, binomial_upper_tail(m as u32, rest as u32, (-x).exp())))
    }
}

/// The cells of one pass: contiguous bands from `first_band`.
#[derive(Debug, Clone, Default)]
struct PassCells {
    first_band: i64,
    max_sq: Vec<f64>,
    count: Vec<u32>,
}

impl PassCells {
    fn add(&mut self, band: i64, x_sq: f64) {
        if self.count.is_empty() {
            self.first_band = band;
        }
        if band < self.first_band {
            let extra = (self.first_band - band) as usize;
            self.max_sq.splice(0..0, std::iter::repeat(0.0).take(extra));
            self.count.splice(0..0, std::iter::repeat(0).take(extra));
            self.first_band = band;
        }
        let i = (band - self.first_band) as usize;
        if i >= self.count.len() {
            self.max_sq.resize(i + 1, 0.0);
            self.count.resize(i + 1, 0);
        }
        self.count[i] += 1;
        if x_sq > self.max_sq[i] {
            self.max_sq[i] = x_sq;
        }
    }
}

/// Accumulates the per-pass band maxima chunk by chunk.
#[derive(Debug, Clone)]
pub struct ConsistencyAccumulator {
    bin_width_deg: f64,
    passes: Vec<PassCells>,
}

impl ConsistencyAccumulator {
    /// A new accumulator for bands of `bin_width_deg`.
    pub fn new(bin_width_deg: f64) -> Result<Self, DiagnoseError> {
        if !(bin_width_deg.is_finite() && bin_width_deg > 0.0) {
            return Err(DiagnoseError::Setting {
                name: "consistency band width",
                value: bin_width_deg.to_string(),
                expected: "a positive number of degrees",
            });
        }
        Ok(Self {
            bin_width_deg,
            passes: Vec::new(),
        })
    }

    /// Adds a chunk of samples of pass `pass_index`: shaft angle (degrees, unwrapped), envelope
    /// and direction per sample. Dwell samples are skipped.
    pub fn push(
        &mut self,
        angle_deg: &[f64],
        envelope: &[f64],
        direction: &[Direction],
        pass_index: usize,
    ) -> Result<(), DiagnoseError> {
        if angle_deg.len() != envelope.len() || angle_deg.len() != direction.len() {
            return Err(DiagnoseError::LengthMismatch {
                accel: envelope.len(),
                angle: angle_deg.len(),
            });
        }
        if pass_index >= self.passes.len() {
            self.passes.resize_with(pass_index + 1, PassCells::default);
        }
        let inv_w = 1.0 / self.bin_width_deg;
        let cells = &mut self.passes[pass_index];
        for ((&a, &x), &d) in angle_deg.iter().zip(envelope).zip(direction) {
            if d == Direction::Dwell || !a.is_finite() || !x.is_finite() {
                continue;
            }
            cells.add(crate::histogram::floor_to_i64(a * inv_w), x * x);
        }
        Ok(())
    }

    /// Counts and tests every band.
    pub fn finish(self, cfg: &ConsistencyConfig) -> PassConsistency {
        let empty = PassConsistency {
            bin_width_deg: self.bin_width_deg,
            first_band: 0,
            bands: Vec::new(),
            noise_mean_sq: 0.0,
            background_rate: 0.0,
            bands_tested: 0,
            tail_threshold: 0.0,
            one_off_rate: 0.0,
            two_impulse_coincidences: 0.0,
            drift: Vec::new(),
        };
        let mut scaled: Vec<f64> = Vec::new();
        let (mut lo, mut hi) = (i64::MAX, i64::MIN);
        for p in &self.passes {
            for (i, (&x, &m)) in p.max_sq.iter().zip(&p.count).enumerate() {
                if m > 0 {
                    scaled.push(x / max_median_factor(m));
                    lo = lo.min(p.first_band + i as i64);
                    hi = hi.max(p.first_band + i as i64);
                }
            }
        }
        if scaled.is_empty() {
            return empty;
        }
        let mu = median(&mut scaled).max(f64::MIN_POSITIVE);
        let pi = cfg.cell_exceedance.clamp(1e-12, 1.0);
        let r = cfg.neighbour_bands;
        let nb = (hi - lo + 1) as usize;
        let (scores, med) = self.window_scores(mu, r);
        // Under noise the score is a standard exponential (−ln of a uniform tail), whose
        // 1 − π quantile is ln(1/π) = ln(1/π)/ln 2 × its median. The envelope's samples are
        // correlated over about 1 / bandwidth, which shifts the scores, so the scale is taken
        // from the median of all cells (robust: hits and impulses fill few) rather than
        // assumed.
        let q = med / std::f64::consts::LN_2 * (1.0 / pi).ln();
        let mut n = vec![0u32; nb];
        let mut k = vec![0u32; nb];
        for (p, row) in self.passes.iter().zip(&scores) {
            for (i, &u) in row.iter().enumerate() {
                if u.is_nan() {
                    continue;
                }
                let b = (p.first_band + i as i64 - lo) as usize;
                n[b] += 1;
                if u > q {
                    k[b] += 1;
                }
            }
        }
        let mut rates: Vec<f64> = (0..nb)
            .filter(|&b| n[b] >= cfg.min_passes.max(1))
            .map(|b| k[b] as f64 / n[b] as f64)
            .collect();
        let bands_tested = rates.len();
        let p0 = if rates.is_empty() {
            pi
        } else {
            pi.max(median(&mut rates))
        }
        .min(1.0);
        let bands = (0..nb)
            .map(|b| BandConsistency {
                passes_hit: k[b],
                passes: n[b],
                // The strongest pass is left out: one impulse must not count for itself.
                tail_probability: binomial_upper_tail(
                    k[b].saturating_sub(1),
                    n[b].saturating_sub(1),
                    p0,
                ),
                verdict: BandVerdict::Undetermined,
            })
            .collect();
        let drift = self.drift_scores(mu, lo, nb, cfg.drift_bands);
        let one_off_rate = self.one_off_rate(mu, lo, &n, r, cfg.false_alarm_probability);
        let window = (2 * r + 1) as f64;
        let two_impulse_coincidences: f64 = n
            .iter()
            .filter(|&&nb| nb == 3 || nb == 4)
            .map(|&nb| {
                let pairs = f64::from(nb * (nb - 1) / 2);
                pairs * (window * one_off_rate).powi(2)
            })
            .sum();
        let mut out = PassConsistency {
            first_band: lo,
            bands,
            noise_mean_sq: mu,
            background_rate: p0,
            bands_tested,
            tail_threshold: 0.0,
            one_off_rate,
            two_impulse_coincidences,
            drift,
            ..empty
        };
        out.judge(bands_tested, cfg);
        out
    }

    /// Step 3 of the module docs for windows `b ± r`: every covered cell's window as one cell
    /// (its maximum and its samples), scored as `u = −ln P(noise maximum above it)`, per pass
    /// and band of the pass (NaN where the pass has no sample), and the median of all scores.
    fn window_scores(&self, mu: f64, r: usize) -> (Vec<Vec<f64>>, f64) {
        let mut scores: Vec<Vec<f64>> = Vec::with_capacity(self.passes.len());
        let mut all_scores: Vec<f64> = Vec::new();
        for p in &self.passes {
            let mut row = vec![f64::NAN; p.count.len()];
            for (i, score) in row.iter_mut().enumerate() {
                if p.count[i] == 0 {
                    continue;
                }
                let a = i.saturating_sub(r);
                let z = (i + r).min(p.count.len() - 1);
                let x = p.max_sq[a..=z].iter().cloned().fold(0.0, f64::max);
                let m: u32 = p.count[a..=z].iter().sum();
                *score = -max_tail(m, x / mu).max(f64::MIN_POSITIVE).ln();
                all_scores.push(*score);
            }
            scores.push(row);
        }
        let med = median(&mut all_scores);
        (scores, med)
    }

    /// [`PassConsistency::drift`]: per band (from `lo`, `nb` of them) the window scores
    /// (`b ± r`) of the passes that covered it, self-scaled, largest first.
    fn drift_scores(&self, mu: f64, lo: i64, nb: usize, r: usize) -> Vec<Vec<f64>> {
        let (scores, med) = self.window_scores(mu, r);
        let unit = (med / std::f64::consts::LN_2).max(f64::MIN_POSITIVE);
        let mut out: Vec<Vec<f64>> = vec![Vec::new(); nb];
        for (p, row) in self.passes.iter().zip(&scores) {
            for (i, &u) in row.iter().enumerate() {
                if !u.is_nan() {
                    out[(p.first_band + i as i64 - lo) as usize].push(u / unit);
                }
            }
        }
        for band in &mut out {
            band.sort_unstable_by(|a, b| b.total_cmp(a));
        }
        out
    }

    /// `p_e` of [`PassConsistency::one_off_rate`]: single cells whose score
    /// `u = −ln P(noise maximum above x²)`, self-scaled by its median over the cells as in
    /// the window test (`s = median(u) / ln 2`), exceeds `ln(N / α)` (`N` the cells), and
    /// that no other pass matches within ± `r` bands; over the cells of bands that two or
    /// more passes cover (`n`, indexed from band `lo`).
    fn one_off_rate(&self, mu: f64, lo: i64, n: &[u32], r: usize, alpha: f64) -> f64 {
        let mut cells: Vec<(i64, usize, f64)> = Vec::new();
        for (pass, p) in self.passes.iter().enumerate() {
            for (i, (&x, &m)) in p.max_sq.iter().zip(&p.count).enumerate() {
                if m > 0 {
                    let u = -max_tail(m, x / mu).max(f64::MIN_POSITIVE).ln();
                    cells.push((p.first_band + i as i64, pass, u));
                }
            }
        }
        let shared = |band: i64| {
            usize::try_from(band - lo)
                .ok()
                .and_then(|b| n.get(b))
                .is_some_and(|&nb| nb >= 2)
        };
        let in_shared = cells.iter().filter(|c| shared(c.0)).count();
        if in_shared == 0 {
            return 0.0;
        }
        let mut us: Vec<f64> = cells.iter().map(|c| c.2).collect();
        let unit = (median(&mut us) / std::f64::consts::LN_2).max(f64::MIN_POSITIVE);
        let limit = (cells.len() as f64 / alpha.clamp(1e-12, 1.0)).ln();
        let mut events: Vec<(i64, usize)> = cells
            .iter()
            .filter(|c| c.2 / unit > limit && shared(c.0))
            .map(|c| (c.0, c.1))
            .collect();
        events.sort_unstable();
        let reach = r as i64;
        // By band: an event's matches lie within ± reach of it in the sorted order.
        let one_off = (0..events.len())
            .filter(|&i| {
                let (b, p) = events[i];
                let before = events[..i]
                    .iter()
                    .rev()
                    .take_while(|e| b - e.0 <= reach)
                    .any(|e| e.1 != p);
                let after = events[i + 1..]
                    .iter()
                    .take_while(|e| e.0 - b <= reach)
                    .any(|e| e.1 != p);
                !(before || after)
            })
            .count();
        one_off as f64 / in_shared as f64
    }
}

impl PassConsistency {
    /// Sets every band's verdict for a test repeated `tests` times: a band covered by at least
    /// `min_passes` passes is consistent when its tail probability is at most `α / tests`.
    /// [`ConsistencyAccumulator::finish`] judges with `tests` the bands covered by enough
    /// passes; [`crate::peaks::require_consistency`] judges again with the number of
    /// candidate peaks it tests.
    pub fn judge(&mut self, tests: usize, cfg: &ConsistencyConfig) {
        let alpha = cfg.false_alarm_probability.clamp(1e-12, 1.0);
        self.tail_threshold = alpha / tests.max(1) as f64;
        let p0 = self.background_rate;
        for b in &mut self.bands {
            // With the strongest pass left out, the best a band can show is k − 1 = n − 1 hits
            // of n − 1, probability p0^(n−1): where even that misses the level, the count
            // cannot tell a hit from a one-off, whatever it is.
            let best = p0.powi(b.passes.saturating_sub(1) as i32);
            b.verdict = if b.passes < cfg.min_passes.max(1) || best > self.tail_threshold {
                BandVerdict::Undetermined
            } else if b.tail_probability <= self.tail_threshold {
                BandVerdict::Consistent
            } else {
                BandVerdict::Inconsistent
            };
        }
    }
}

/// Median of the maximum of `m` standard exponential variables: `−ln(1 − 2^{−1/m})`.
fn max_median_factor(m: u32) -> f64 {
    let one_minus = -(-std::f64::consts::LN_2 / m as f64).exp_m1();
    -one_minus.ln()
}

/// `P(max of m standard exponentials > t) = 1 − (1 − e^{−t})^m`, accurate in both tails.
fn max_tail(m: u32, t: f64) -> f64 {
    -(m as f64 * (-(-t).exp()).ln_1p()).exp_m1()
}

/// `P(K ≥ k)` for `K ~ Binomial(n, p)`, summed in log space.
pub fn binomial_upper_tail(k: u32, n: u32, p: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if k > n {
        return 0.0;
    }
    if p <= 0.0 {
        return 0.0;
    }
    if p >= 1.0 {
        return 1.0;
    }
    let (lp, lq) = (p.ln(), (-p).ln_1p());
    let ln_n1 = libm::lgamma(n as f64 + 1.0);
    let sum: f64 = (k..=n)
        .map(|j| {
            let ln_c = ln_n1 - libm::lgamma(j as f64 + 1.0) - libm::lgamma((n - j) as f64 + 1.0);
            (ln_c + j as f64 * lp + (n - j) as f64 * lq).exp()
        })
        .sum();
    sum.min(1.0)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The slow reference: per (pass, band) maxima straight from the samples, then the same
    /// formulas written out in the most direct way.
    fn reference(
        passes: &[(Vec<f64>, Vec<f64>, Vec<Direction>)],
        w: f64,
        cfg: &ConsistencyConfig,
    ) -> (Vec<(i64, u32, u32)>, f64) {
        let band = |a: f64| (a / w).floor() as i64;
        let mut all: Vec<i64> = passes
            .iter()
            .flat_map(|(a, _, d)| {
                a.iter()
                    .zip(d)
                    .filter(|(_, &d)| d != Direction::Dwell)
                    .map(|(&a, _)| band(a))
                    .collect::<Vec<_>>()
            })
            .collect();
        all.sort();
        all.dedup();
        let cell = |p: usize, b: i64| -> Option<(f64, u32)> {
            let (a, e, d) = &passes[p];
            let mut m = 0;
            let mut x: f64 = 0.0;
            for i in 0..a.len() {
                if d[i] != Direction::Dwell && band(a[i]) == b {
                    m += 1;
                    x = x.max(e[i] * e[i]);
                }
            }
            (m > 0).then_some((x, m))
        };
        let mut scaled = Vec::new();
        for p in 0..passes.len() {
            for &b in &all {
                if let Some((x, m)) = cell(p, b) {
                    let med = -(1.0 - 0.5f64.powf(1.0 / m as f64)).ln();
                    scaled.push(x / med);
                }
            }
        }
        let mu = median(&mut scaled);
        let r = cfg.neighbour_bands as i64;
        let window_score = |p: usize, b: i64| -> f64 {
            let (mut x, mut m) = (0.0f64, 0u32);
            for bb in b - r..=b + r {
                if let Some((xx, mm)) = cell(p, bb) {
                    x = x.max(xx);
                    m += mm;
                }
            }
            let tail = 1.0 - (1.0 - (-x / mu).exp()).powi(m as i32);
            -tail.max(f64::MIN_POSITIVE).ln()
        };
        let mut scores: Vec<f64> = Vec::new();
        for p in 0..passes.len() {
            for &b in &all {
                if cell(p, b).is_some() {
                    scores.push(window_score(p, b));
                }
            }
        }
        scores.sort_by(|a, b| a.total_cmp(b));
        let q = scores[scores.len() / 2] / 2f64.ln() * (1.0 / cfg.cell_exceedance).ln();
        let window_exceeds = |p: usize, b: i64| window_score(p, b) > q;
        let out = all
            .iter()
            .map(|&b| {
                let mut n = 0;
                let mut k = 0;
                for p in 0..passes.len() {
                    if cell(p, b).is_some() {
                        n += 1;
                        if window_exceeds(p, b) {
                            k += 1;
                        }
                    }
                }
                (b, k, n)
            })
            .collect();
        (out, mu)
    }

    /// A deterministic pseudo-random generator (xorshift), uniform in (0, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        /// A Rayleigh envelope of unit-variance complex Gaussian noise.
        fn envelope(&mut self) -> f64 {
            (-2.0 * self.next().ln()).sqrt()
        }
    }

    /// `passes` strokes over 0..`stroke_deg` and back, `per_deg` samples a degree; the hits
    /// `(pass, angle, height)` are added to the noise envelope.
    fn strokes(
        passes: usize,
        stroke_deg: f64,
        per_deg: usize,
        hits: &[(usize, f64, f64)],
        seed: u64,
    ) -> Vec<(Vec<f64>, Vec<f64>, Vec<Direction>)> {
        let mut rng = Rng(seed);
        let n = (stroke_deg * per_deg as f64) as usize;
        (0..passes)
            .map(|p| {
                let forward = p % 2 == 0;
                let mut a = Vec::with_capacity(n);
                let mut e = Vec::with_capacity(n);
                for i in 0..n {
                    let x = i as f64 / per_deg as f64;
                    let ang = if forward { x } else { stroke_deg - x };
                    let mut env = rng.envelope();
                    for &(hp, ha, hh) in hits {
                        if hp == p && (ang - ha).abs() < 0.5 / per_deg as f64 {
                            env += hh;
                        }
                    }
                    a.push(ang);
                    e.push(env);
                }
                let d = if forward {
                    Direction::Forward
                } else {
                    Direction::Reverse
                };
                // The first samples of every pass are dwell, as at a reversal.
                let mut dir = vec![d; n];
                dir[..3].fill(Direction::Dwell);
                (a, e, dir)
            })
            .collect()
    }

    fn run(
        data: &[(Vec<f64>, Vec<f64>, Vec<Direction>)],
        w: f64,
        cfg: &ConsistencyConfig,
        chunk: usize,
    ) -> PassConsistency {
        let mut acc = ConsistencyAccumulator::new(w).unwrap();
        // Passes fed in reverse order and in chunks, as a stream might.
        for (p, (a, e, d)) in data.iter().enumerate().rev() {
            for s in (0..a.len()).step_by(chunk) {
                let t = (s + chunk).min(a.len());
                acc.push(&a[s..t], &e[s..t], &d[s..t], p).unwrap();
            }
        }
        acc.finish(cfg)
    }

    #[test]
    fn counts_match_the_brute_force_reference() {
        let cfg = ConsistencyConfig::default();
        let hits: Vec<(usize, f64, f64)> = (0..8).map(|p| (p, 20.3, 6.0)).collect();
        let data = strokes(8, 40.0, 25, &hits, 7);
        let c = run(&data, 2.0, &cfg, 37);
        let (want, mu) = reference(&data, 2.0, &cfg);
        assert!(
            (c.noise_mean_sq - mu).abs() <= 1e-12 * mu,
            "{} {mu}",
            c.noise_mean_sq
        );
        assert_eq!(c.bands.len(), want.len());
        for (b, k, n) in want {
            let got = c.bands[(b - c.first_band) as usize];
            assert_eq!((got.passes_hit, got.passes), (k, n), "band {b}");
        }
        // The recurring hit's band is hit on every pass.
        let hit = c.at(20.3).unwrap();
        assert_eq!((hit.passes_hit, hit.passes), (8, 8));
        assert_eq!(hit.verdict, BandVerdict::Consistent);
    }

    #[test]
    fn binomial_tail_matches_direct_sums() {
        fn direct(k: u32, n: u32, p: f64) -> f64 {
            let mut c = 1.0f64;
            let mut total = 0.0;
            for j in 0..=n {
                if j > 0 {
                    c = c * (n - j + 1) as f64 / j as f64;
                }
                if j >= k {
                    total += c * p.powi(j as i32) * (1.0 - p).powi((n - j) as i32);
                }
            }
            total
        }
        for &(k, n, p) in &[
            (0, 5, 0.3),
            (1, 1, 0.2),
            (3, 10, 0.15),
            (9, 12, 0.1),
            (20, 40, 0.5),
        ] {
            let (a, b) = (binomial_upper_tail(k, n, p), direct(k, n, p));
            assert!(
                (a - b).abs() <= 1e-12 + 1e-10 * b,
                "{k} {n} {p}: {a} vs {b}"
            );
        }
        assert_eq!(binomial_upper_tail(4, 3, 0.5), 0.0);
    }

    #[test]
    fn noise_scale_and_exceedance_rate_are_calibrated() {
        // Pure noise: μ̂ ≈ 2 (Rayleigh with σ = 1), and the background rate near p_noise.
        let data = strokes(10, 100.0, 20, &[], 11);
        let cfg = ConsistencyConfig::default();
        let c = run(&data, 1.0, &cfg, 1000);
        assert!((c.noise_mean_sq - 2.0).abs() < 0.15, "{}", c.noise_mean_sq);
        let p_noise = cfg.cell_exceedance;
        assert!(
            c.background_rate <= 1.5 * p_noise,
            "{} vs {p_noise}",
            c.background_rate
        );
        // No band of noise alone is consistent (α = 0.01 family-wise).
        assert!(c.bands.iter().all(|b| b.verdict != BandVerdict::Consistent));
    }

    #[test]
    fn few_passes_are_undetermined() {
        let data = strokes(2, 30.0, 20, &[(0, 10.0, 9.0), (1, 10.0, 9.0)], 3);
        let c = run(&data, 1.0, &ConsistencyConfig::default(), 64);
        assert!(c
            .bands
            .iter()
            .all(|b| b.verdict == BandVerdict::Undetermined));
        assert_eq!(c.bands_tested, 0);
    }

    #[test]
    fn a_hit_on_every_one_of_three_passes_is_not_called_inconsistent() {
        // Three passes, a clear hit at 10° on each: with the strongest pass left out the best
        // count is 2 of 2, p0² = 0.0025, which cannot reach α/N over 30 bands. The count
        // cannot tell, so the verdict is undetermined, not "a one-off".
        let hits: Vec<(usize, f64, f64)> = (0..3).map(|p| (p, 10.0, 9.0)).collect();
        let data = strokes(3, 30.0, 20, &hits, 5);
        let c = run(&data, 1.0, &ConsistencyConfig::default(), 64);
        let hit = c.at(10.0).unwrap();
        assert_eq!((hit.passes_hit, hit.passes), (3, 3));
        assert_eq!(hit.verdict, BandVerdict::Undetermined);
        // With eight passes the same hit is consistent.
        let hits: Vec<(usize, f64, f64)> = (0..8).map(|p| (p, 10.0, 9.0)).collect();
        let data = strokes(8, 30.0, 20, &hits, 5);
        let c = run(&data, 1.0, &ConsistencyConfig::default(), 64);
        assert_eq!(c.at(10.0).unwrap().verdict, BandVerdict::Consistent);
    }

    /// Slow reference for `one_off_rate` and `two_impulse_coincidences`, from the impulses
    /// placed: `(pass, angle)` one-offs over bands of 1°, every band covered by all passes.
    fn expected_rates(passes: usize, bands: usize, one_offs: usize) -> (f64, f64) {
        let p_e = one_offs as f64 / (passes * bands) as f64;
        let pairs = (passes * (passes - 1) / 2) as f64;
        let e2 = if passes == 3 || passes == 4 {
            bands as f64 * pairs * (3.0 * p_e).powi(2)
        } else {
            0.0
        };
        (p_e, e2)
    }

    #[test]
    fn one_off_impulses_are_counted_and_recurring_hits_are_not() {
        // Four passes over 60°: a hit on every pass at 30°, and six strong impulses, each on
        // one pass, at least 3° from any other pass's.
        let mut hits: Vec<(usize, f64, f64)> = (0..4).map(|p| (p, 30.2, 12.0)).collect();
        let impulses = [
            (0, 5.2),
            (1, 12.2),
            (2, 19.2),
            (3, 40.2),
            (0, 47.2),
            (2, 54.2),
        ];
        hits.extend(impulses.iter().map(|&(p, a)| (p, a, 14.0)));
        let data = strokes(4, 60.0, 20, &hits, 9);
        let cfg = ConsistencyConfig::default();
        let c = run(&data, 1.0, &cfg, 97);
        let (p_e, e2) = expected_rates(4, c.bands.len(), impulses.len());
        assert!(
            (c.one_off_rate - p_e).abs() < 1e-12,
            "{} vs {p_e}",
            c.one_off_rate
        );
        assert!((c.two_impulse_coincidences - e2).abs() < 1e-9 * e2);
        // Noise alone: no cell is significant on its own.
        let c = run(&strokes(4, 60.0, 20, &[], 9), 1.0, &cfg, 97);
        assert_eq!((c.one_off_rate, c.two_impulse_coincidences), (0.0, 0.0));
        // Two impulses of different passes a band apart match each other: neither is a
        // one-off (the peak finding's ± 1 band would see them as one recurring hit).
        let data = strokes(4, 60.0, 20, &[(0, 20.2, 14.0), (3, 21.2, 14.0)], 9);
        assert_eq!(run(&data, 1.0, &cfg, 97).one_off_rate, 0.0);
        // On a single pass no band is shared: nothing is counted.
        let data = strokes(1, 60.0, 20, &[(0, 20.2, 14.0)], 9);
        assert_eq!(run(&data, 1.0, &cfg, 97).one_off_rate, 0.0);
    }

    #[test]
    fn drift_tail_is_the_tail_of_a_majority_of_the_weaker_passes() {
        // The slow reference: t passes hold impulses (scores far above noise), the other
        // n − t noise (standard exponentials); count how often a strict majority of those
        // n − t exceeds x.
        let mut rng = Rng(0x5eed);
        for &(n, t, x) in &[(3usize, 1usize, 0.3), (4, 1, 0.8), (6, 2, 0.5), (9, 2, 0.8)] {
            let m = (n - t) / 2 + 1;
            let draws = 200_000;
            let over = (0..draws)
                .filter(|_| {
                    let e: Vec<f64> = (0..n - t).map(|_| -rng.next().ln()).collect();
                    e.iter().filter(|&&u| u > x).count() >= m
                })
                .count();
            // The band's scores, largest first: t impulses, m − 1 passes above x, x, and the
            // rest below it; the test reads the m-th largest after the impulses.
            let scores: Vec<f64> = (0..n)
                .map(|i| match i {
                    i if i < t => 100.0 - i as f64,
                    i if i < t + m - 1 => x + 10.0 - i as f64 * 0.1,
                    i if i == t + m - 1 => x,
                    _ => 0.5 * x,
                })
                .collect();
            let c = PassConsistency {
                bin_width_deg: 1.0,
                first_band: 0,
                bands: Vec::new(),
                noise_mean_sq: 1.0,
                background_rate: 0.05,
                bands_tested: 0,
                tail_threshold: 0.0,
                one_off_rate: 0.0,
                two_impulse_coincidences: 0.0,
                drift: vec![scores],
            };
            let (passes, p) = c.drift_tail_at(0.5, t).unwrap();
            let simulated = over as f64 / draws as f64;
            assert_eq!(passes, n);
            assert!((p - simulated).abs() < 0.01, "n {n}: {p} vs {simulated}");
        }
    }

    #[test]
    fn a_hit_that_drifts_across_bands_recurs_within_the_drift_window() {
        // Eight passes over 60°, 1° bands: a hit on every pass that drifts by 0.75° a pass
        // from 27.2° to 32.45°, so that no band holds it on more than two passes. Two impulses
        // on other passes at 45.2° and 46.2°.
        let hits: Vec<(usize, f64, f64)> = (0..8)
            .map(|p| (p, 27.2 + 0.75 * p as f64, 8.0))
            .chain([(1, 45.2, 14.0), (6, 46.2, 14.0)])
            .collect();
        let cfg = ConsistencyConfig::default();
        for seed in 1..=10 {
            let c = run(&strokes(8, 60.0, 20, &hits, seed), 1.0, &cfg, 53);
            // The ± 1 count misses the drifting hit on most passes...
            assert!(c.at(29.5).unwrap().passes_hit <= 5, "seed {seed}");
            // ...the drift window sees it on 7 of 8 passes, far beyond noise.
            let (passes, p) = c.drift_tail_at(29.5, 2).unwrap();
            assert_eq!(passes, 8);
            assert!(p < 1e-6, "seed {seed}: {p}");
            // Two impulses in the window leave noise once the two strongest passes are out: not
            // significant at the level the diagnosis uses with ten candidate peaks (0.01 / 10).
            let (_, p) = c.drift_tail_at(45.5, 2).unwrap();
            assert!(p > 1e-3, "seed {seed}: {p}");
        }
    }

    #[test]
    fn bad_width_is_an_error() {
        assert!(ConsistencyAccumulator::new(0.0).is_err());
        assert!(ConsistencyAccumulator::new(f64::NAN).is_err());
        let mut acc = ConsistencyAccumulator::new(1.0).unwrap();
        assert!(acc
            .push(&[1.0], &[1.0, 2.0], &[Direction::Forward], 0)
            .is_err());
    }
}
