//! The angle-band histogram: average amplitude per band of shaft angle (paper section VI).
//!
//! The range of (unwrapped) shaft angle actually traversed by moving samples is cut into bands
//! of `bin_width_deg`, aligned to multiples of the width. Every moving sample adds its amplitude
//! to the band its angle falls in; the band value is the mean. Samples at standstill
//! ([`Direction::Dwell`]) are left out: at standstill the angle does not change, so they would
//! pile the background of a long pause into one band.
//!
//! # Band statistic
//! [`BandStatistic::Mean`] is the paper's: the mean amplitude of all samples in the band. At
//! slow speed a band lasts far longer than a hit rings (at 1 RPM a 1° band lasts 170 ms, a hit
//! rings for about a millisecond), so the mean dilutes a hit a hundredfold into the noise.
//! [`BandStatistic::PassPeak`] keeps, for every pass, the largest amplitude in the band (a
//! peak-hold, as in shock-pulse and PeakVue practice for slow machines) and averages these
//! maxima over the passes that covered the band: a hit that recurs at the same angle on every
//! pass keeps its full height, while a one-off spurious impulse is divided by the number of
//! passes. Where the shaft moves slowly (near a reversal) a band holds more samples, and the
//! maximum of more noise samples is higher; so that every term is the maximum over the same
//! number of samples, each pass's samples in a band are split into `round(n / M)` consecutive
//! chunks, with M the median number of samples per band and pass, and the band value is the
//! mean of the chunk maxima. The maxima are averaged as squares and the band value is the
//! square root of that mean: in amplitude units for the figure, while the squared form
//! ([`AngleHistogram::test`]) is what the significance test uses, because the squared
//! envelope of Gaussian noise is exponential, and the maximum of the few independent values
//! a chunk holds follows the max-of-n law that [`crate::peaks`] models (the Gumbel law when
//! there are many). [`BandStatistic::Rms`] is the root mean square.
//!
//! # The strongest passes left out
//! For the pass-peak statistic the histogram also keeps, per band, the shares of the two
//! passes whose own means of squared maxima are the largest, and reports the band value
//! without the strongest one (three or four passes) or two (five or more passes;
//! [`AngleHistogram::trimmed`], [`trimmed_passes`]); bands of fewer than three passes get none. This is a leave-one-out (jackknife-style) check of
//! recurrence that keeps weak hits, unlike counting per-pass exceedances
//! ([`crate::consistency`]): a weak hit that recurs on every pass keeps the trimmed value
//! above the floor although no single pass clears a noise threshold, while an impulse that
//! struck during one pass only is removed whole.
//!
//! The two passes left out are the two strongest, whatever their directions. Leaving out the
//! strongest pass of each direction instead was tried (session 14): a spall edge is struck as
//! the strong exit one way only, and it kept such edges (dev case 1197), but it also kept one
//! of two one-off impulses in the same direction, and on an unseen dev slice (seeds
//! 1600–1899) it raised false alarms from 0.25 to 0.32 with isolation and detection
//! unchanged (README, "Three dev slices").
//!
//! Conventions:
//! - Band `k` covers `[origin_deg + k·w, origin_deg + (k+1)·w)`; its centre is reported.
//! - `normalised` divides the means by the largest mean over bands with coverage, as in the
//!   paper's Figs. 17–19; bands with no sample are 0.
//! - Rows of `by_direction` are `[forward, reverse]` ([`DIRECTION_ROWS`]).
//! - `passes[k]` counts the passes (runs in one direction) that put at least one sample in band
//!   k: a hit that recurs on every pass is evidence, a one-off spike is not.
//!
//! ```
//! use angle_diag::angle::Direction;
//! use angle_diag::histogram::{build, BandStatistic, HistogramConfig};
//! let angle = [0.2, 0.7, 1.4, 1.6, 2.5];
//! let amp = [1.0, 3.0, 2.0, 4.0, 5.0];
//! let dir = [Direction::Forward; 5];
//! let cfg = HistogramConfig { bin_width_deg: 1.0, statistic: BandStatistic::Mean };
//! let h = build(&angle, &amp, &dir, &[], &cfg).unwrap();
//! assert_eq!(h.counts, vec![2, 2, 1]);
//! assert_eq!(h.mean, vec![2.0, 3.0, 5.0]);
//! ```

use ndarray::Array2;
use serde::Serialize;

use crate::angle::{Direction, Pass};
use crate::error::DiagnoseError;

/// Row order of [`AngleHistogram::by_direction`].
pub const DIRECTION_ROWS: [Direction; 2] = [Direction::Forward, Direction::Reverse];

/// The statistic of the amplitude within a band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BandStatistic {
    /// Mean of all samples in the band (the paper's).
    Mean,
    /// Root mean square of all samples in the band.
    Rms,
    /// Largest sample of each pass in the band, averaged over the passes (the default).
    #[default]
    PassPeak,
}

impl BandStatistic {
    /// The name used in reports and figures: "pass-peak", "mean" or "RMS".
    pub fn label(self) -> &'static str {
        match self {
            BandStatistic::Mean => "mean",
            BandStatistic::Rms => "RMS",
            BandStatistic::PassPeak => "pass-peak",
        }
    }
}

/// Histogram settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HistogramConfig {
    /// Band width in degrees, 0.1–10. Default 1.0 (the paper uses 1–5).
    pub bin_width_deg: f64,
    /// Band statistic. Default: [`BandStatistic::PassPeak`], which finds hits the mean
    /// dilutes away at slow speed (see the module docs).
    pub statistic: BandStatistic,
}

impl Default for HistogramConfig {
    fn default() -> Self {
        Self {
            bin_width_deg: 1.0,
            statistic: BandStatistic::PassPeak,
        }
    }
}

impl HistogramConfig {
    /// Checks the band width.
    pub fn validate(&self) -> Result<(), DiagnoseError> {
        if !(self.bin_width_deg.is_finite() && (0.1..=10.0).contains(&self.bin_width_deg)) {
            return Err(DiagnoseError::BinWidth {
                bin_width_deg: self.bin_width_deg,
            });
        }
        Ok(())
    }
}

/// An angle-band histogram.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleHistogram {
    /// Lower edge of band 0, degrees.
    pub origin_deg: f64,
    /// Band width, degrees.
    pub bin_width_deg: f64,
    /// The band statistic used.
    pub statistic: BandStatistic,
    /// The band statistic per band (0 where the band has no sample); named for the default.
    pub mean: Vec<f64>,
    /// Mean normalised to the largest band.
    pub normalised: Vec<f64>,
    /// Samples per band.
    pub counts: Vec<u64>,
    /// Mean amplitude per band and direction, rows as [`DIRECTION_ROWS`].
    pub by_direction: Array2<f64>,
    /// Samples per band and direction.
    pub counts_by_direction: Array2<u64>,
    /// Number of passes covering each band.
    pub passes: Vec<u32>,
    /// Number of terms averaged in each band: samples (mean, RMS) or chunk maxima (pass peak).
    pub terms: Vec<f64>,
    /// The values the significance test uses, normalised to the largest band: `normalised`
    /// for the mean and RMS statistics, the mean of squared chunk maxima for the pass peak.
    pub test: Vec<f64>,
    /// `test` with the strongest passes left out (pass-peak statistic only; empty otherwise):
    /// per band, the mean of the squared chunk maxima of every pass but the
    /// [`trimmed_passes`] whose own means are the largest, in the units of `test`. 0 where
    /// fewer than [`TRIMMED_MIN_PASSES`] passes cover the band.
    /// A hit that recurs on every pass barely moves; a one-off impulse vanishes (see the
    /// module docs and [`crate::peaks`]).
    pub trimmed: Vec<f64>,
    /// Number of terms behind `trimmed` (0 where the band has fewer than
    /// [`TRIMMED_MIN_PASSES`] passes).
    pub trimmed_terms: Vec<f64>,
    /// `test` with the two strongest passes left out, whatever the number of passes (at least
    /// [`TRIMMED_MIN_PASSES`]; 0 elsewhere, and empty for the other statistics): equal to
    /// `trimmed` from five passes on. [`crate::peaks`] uses it on three or four passes where
    /// one-off impulses are frequent enough that two of them strike one band
    /// ([`crate::peaks::PeakConfig::two_out_from_passes`]).
    pub trimmed_two: Vec<f64>,
    /// Number of terms behind `trimmed_two`.
    pub trimmed_two_terms: Vec<f64>,
}

impl AngleHistogram {
    /// Number of bands.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// True when there is no band.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// Centre of band `k`, degrees.
    pub fn centre_deg(&self, k: usize) -> f64 {
        self.origin_deg + (k as f64 + 0.5) * self.bin_width_deg
    }

    /// The band that holds an angle, if any.
    pub fn band_of(&self, angle_deg: f64) -> Option<usize> {
        let k = ((angle_deg - self.origin_deg) / self.bin_width_deg).floor();
        (k >= 0.0 && (k as usize) < self.len()).then_some(k as usize)
    }

    /// The angle range covered by the bands, degrees.
    pub fn range_deg(&self) -> [f64; 2] {
        [
            self.origin_deg,
            self.origin_deg + self.len() as f64 * self.bin_width_deg,
        ]
    }
}

/// Builds the histogram. `passes` gives the sample ranges of the passes; when it is empty the
/// whole recording counts as one pass. Samples outside every pass are left out.
///
/// This is [`HistogramAccumulator`] fed every sample: the chunk length of the pass-peak
/// statistic comes from [`median_samples_per_band_pass`] over the same samples.
pub fn build(
    angle_deg: &[f64],
    amplitude: &[f64],
    direction: &[Direction],
    passes: &[Pass],
    cfg: &HistogramConfig,
) -> Result<AngleHistogram, DiagnoseError> {
    check_inputs(angle_deg, amplitude, direction, cfg)?;
    let chunk_len = chunk_len(angle_deg, direction, passes, cfg)?;
    build_with_chunk_len(angle_deg, amplitude, direction, passes, cfg, chunk_len)
}

/// The settings, and slices of one length.
fn check_inputs(
    angle_deg: &[f64],
    amplitude: &[f64],
    direction: &[Direction],
    cfg: &HistogramConfig,
) -> Result<(), DiagnoseError> {
    cfg.validate()?;
    if angle_deg.len() != amplitude.len() || angle_deg.len() != direction.len() {
        return Err(DiagnoseError::LengthMismatch {
            accel: amplitude.len(),
            angle: angle_deg.len(),
        });
    }
    Ok(())
}

/// The passes, or the whole record as one pass when there are none.
fn passes_or_whole(passes: &[Pass], len: usize) -> std::borrow::Cow<'_, [Pass]> {
    if passes.is_empty() {
        std::borrow::Cow::Owned(vec![Pass {
            start: 0,
            end: len,
            direction: Direction::Forward,
            start_deg: 0.0,
            end_deg: 0.0,
        }])
    } else {
        std::borrow::Cow::Borrowed(passes)
    }
}
/// The chunk length [`build`] uses: M of the pass-peak statistic
/// ([`median_samples_per_band_pass`]; the whole record is one pass when `passes` is empty),
/// 1 for the other statistics. It does not depend on the amplitude, so it can be computed
/// while the amplitude is.
///
/// # Errors
///
/// [`DiagnoseError::BinWidth`] for a band width outside 0.1–10°.
pub fn chunk_len(
    angle_deg: &[f64],
    direction: &[Direction],
    passes: &[Pass],
    cfg: &HistogramConfig,
) -> Result<f64, DiagnoseError> {
    if cfg.statistic != BandStatistic::PassPeak {
        return Ok(1.0);
    }
    let passes = passes_or_whole(passes, angle_deg.len());
    median_samples_per_band_pass(angle_deg, direction, &passes, cfg.bin_width_deg)
}

/// [`build`] with its chunk length given ([`chunk_len`]).
///
/// # Errors
///
/// As [`build`]; [`DiagnoseError::Setting`] for a chunk length that is not a finite number
/// ≥ 1.
pub fn build_with_chunk_len(
    angle_deg: &[f64],
    amplitude: &[f64],
    direction: &[Direction],
    passes: &[Pass],
    cfg: &HistogramConfig,
    chunk_len: f64,
) -> Result<AngleHistogram, DiagnoseError> {
    check_inputs(angle_deg, amplitude, direction, cfg)?;
    let passes = passes_or_whole(passes, angle_deg.len());
    let mut acc = HistogramAccumulator::new(cfg, chunk_len)?;
    for (q, p) in passes.iter().enumerate() {
        let end = p.end.min(angle_deg.len());
        for i in p.start.min(end)..end {
            acc.push(angle_deg[i], amplitude[i], direction[i], q);
        }
    }
    acc.finish()
}

/// The band index of an angle: band `k` covers `[k·w, (k+1)·w)`.
#[inline]
fn band_index(angle_deg: f64, inv_w: f64) -> i64 {
    floor_to_i64(angle_deg * inv_w)
}

/// `x.floor() as i64`, by truncation: the baseline x86-64 target has no rounding instruction,
/// and the libm call showed in profiles of the streaming diagnosis. The same value for every
/// `x`, saturating at the ends of the `i64` range as the cast does (NaN gives 0).
#[inline]
pub(crate) fn floor_to_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// M, the median number of moving samples per band and pass (at least 1): the chunk length of
/// the pass-peak statistic (see the module docs).
///
/// # Errors
///
/// [`DiagnoseError::BinWidth`] for a band width outside 0.1–10°.
pub fn median_samples_per_band_pass(
    angle_deg: &[f64],
    direction: &[Direction],
    passes: &[Pass],
    bin_width_deg: f64,
) -> Result<f64, DiagnoseError> {
    HistogramConfig {
        bin_width_deg,
        statistic: BandStatistic::Mean,
    }
    .validate()?;
    let inv_w = 1.0 / bin_width_deg;
    let n = angle_deg.len().min(direction.len());
    // Counts per band, over the bands seen so far (grown as needed, so the samples are read
    // once: the record may be far larger than the cache); `touched` holds band numbers, which
    // growing to the left does not move.
    let mut base = 0i64;
    let mut n_in: Vec<u64> = Vec::new();
    let mut touched: Vec<i64> = Vec::new();
    let mut per_pass: Vec<f64> = Vec::new();
    for p in passes {
        let end = p.end.min(n);
        let start = p.start.min(end);
        for (&a, &d) in angle_deg[start..end].iter().zip(&direction[start..end]) {
            if d == Direction::Dwell {
                continue;
            }
            let band = band_index(a, inv_w);
            if n_in.is_empty() {
                base = band;
                n_in.resize(16, 0);
            }
            if band < base {
                let extra = ((base - band) as usize).max(n_in.len());
                n_in.splice(0..0, std::iter::repeat(0).take(extra));
                base -= extra as i64;
            }
            let k = (band - base) as usize;
            if k >= n_in.len() {
                n_in.resize((k + 1).max(2 * n_in.len()), 0);
            }
            if n_in[k] == 0 {
                touched.push(band);
            }
            n_in[k] += 1;
        }
        for &band in &touched {
            let k = (band - base) as usize;
            per_pass.push(n_in[k] as f64);
            n_in[k] = 0;
        }
        touched.clear();
    }
    if per_pass.is_empty() {
        return Ok(1.0);
    }
    let mid = per_pass.len() / 2;
    Ok(per_pass
        .select_nth_unstable_by(mid, |a, b| a.total_cmp(b))
        .1
        .max(1.0))
}

/// A pass-peak segment: the samples of one pass in one band, kept until the pass has left the
/// band, because the number of chunks depends on how many samples the segment holds.
#[derive(Debug, Clone)]
struct Segment {
    band: i64,
    row: usize,
    amplitude: Vec<f64>,
}

/// Bands a pass must have moved beyond a band before that band's segment is closed. Within a
/// pass the smoothed angle is monotonic, so a pass never comes back to a band it left by more
/// than sample jitter; closing early keeps memory bounded on a long one-way pass.
const CLOSE_DISTANCE_BANDS: i64 = 2;

/// The histogram built one sample at a time, in bounded memory: [`build`] is this accumulator
/// fed a whole record, and the streaming diagnosis feeds it chunk by chunk.
///
/// Memory: a few numbers per band of angle traversed, plus, for the pass-peak statistic, the
/// samples of the bands the current pass is in (a pass that lingers in a band at a speed just
/// above the dwell threshold holds `bin_width / threshold` seconds of samples there).
///
/// ```
/// use angle_diag::angle::Direction;
/// use angle_diag::histogram::{build, HistogramAccumulator, HistogramConfig};
/// let angle = [0.2, 0.7, 1.4, 1.6, 2.5];
/// let amp = [1.0, 3.0, 2.0, 4.0, 5.0];
/// let cfg = HistogramConfig::default();
/// let mut acc = HistogramAccumulator::new(&cfg, 2.0).unwrap();
/// for (&a, &x) in angle.iter().zip(&amp) {
///     acc.push(a, x, Direction::Forward, 0);
/// }
/// let h = acc.finish().unwrap();
/// assert_eq!(h, build(&angle, &amp, &[Direction::Forward; 5], &[], &cfg).unwrap());
/// ```
#[derive(Debug, Clone)]
pub struct HistogramAccumulator {
    cfg: HistogramConfig,
    inv_w: f64,
    chunk_len: f64,
    /// Band index of storage slot 0.
    base: i64,
    /// Per direction row and slot: the sum of the statistic's terms, their number, samples.
    sums: [Vec<f64>; 2],
    weights: [Vec<f64>; 2],
    counts: [Vec<u64>; 2],
    pass_cover: Vec<u32>,
    /// Per slot: the strongest pass's share of `sums` and `weights`, and the current one's.
    strongest: Vec<PassShare>,
    /// Per slot: 1 + the last pass that touched the band (0: none).
    last_pass: Vec<u64>,
    /// Per slot: index into `open` of the band's open segment, or `u32::MAX`.
    open_slot: Vec<u32>,
    open: Vec<Segment>,
    spare: Vec<Vec<f64>>,
    current_pass: Option<usize>,
    last_band: i64,
    range: Option<(i64, i64)>,
    /// Where the last sample went, for the next one if it falls in the same band, pass and
    /// row (nearly every sample at slow speed: a 1° band holds thousands).
    hot: Option<Hot>,
}

/// The band, pass and row of the last sample [`HistogramAccumulator::push`] took, and its
/// slot and open segment (pass-peak only), valid until a sample lands elsewhere: only such a
/// sample grows the storage or closes segments, which move slots and segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Hot {
    band: i64,
    pass: usize,
    row: usize,
    slot: usize,
    segment: usize,
}

impl HistogramAccumulator {
    /// An empty histogram. `chunk_len` is M of the pass-peak statistic (see the module docs and
    /// [`median_samples_per_band_pass`]); other statistics ignore it.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::BinWidth`] for a band width outside 0.1–10°; [`DiagnoseError::Setting`]
    /// for a chunk length that is not a finite number ≥ 1.
    pub fn new(cfg: &HistogramConfig, chunk_len: f64) -> Result<Self, DiagnoseError> {
        cfg.validate()?;
        if !(chunk_len.is_finite() && chunk_len >= 1.0) {
            return Err(DiagnoseError::Setting {
                name: "chunk length",
                value: chunk_len.to_string(),
                expected: "a finite number of samples, at least 1",
            });
        }
        Ok(Self {
            cfg: *cfg,
            inv_w: 1.0 / cfg.bin_width_deg,
            chunk_len,
            base: 0,
            sums: [Vec::new(), Vec::new()],
            weights: [Vec::new(), Vec::new()],
            counts: [Vec::new(), Vec::new()],
            pass_cover: Vec::new(),
            strongest: Vec::new(),
            last_pass: Vec::new(),
            open_slot: Vec::new(),
            open: Vec::new(),
            spare: Vec::new(),
            current_pass: None,
            last_band: i64::MIN,
            range: None,
            hot: None,
        })
    }

    /// The slot of `band`, growing the storage when it has none.
    #[inline]
    fn slot(&mut self, band: i64) -> usize {
        // Nearly every sample lands in a band that already has a slot.
        let k = band.wrapping_sub(self.base);
        if k >= 0 && (k as usize) < self.pass_cover.len() {
            return k as usize;
        }
        self.grow(band)
    }

    /// Grows the storage so that `band` has a slot, and returns the slot.
    #[cold]
    fn grow(&mut self, band: i64) -> usize {
        let len = self.pass_cover.len() as i64;
        if len == 0 {
            self.base = band;
        }
        if band < self.base {
            // Grow to the left with room to spare, so a slow drift costs amortised O(1).
            let extra = ((self.base - band) as usize)
                .max(self.pass_cover.len())
                .max(16);
            fn front<T: Clone>(v: &mut Vec<T>, extra: usize, fill: T) {
                let mut grown = vec![fill; extra];
                grown.append(v);
                *v = grown;
            }
            for r in 0..2 {
                front(&mut self.sums[r], extra, 0.0);
                front(&mut self.weights[r], extra, 0.0);
                front(&mut self.counts[r], extra, 0);
            }
            front(&mut self.pass_cover, extra, 0);
            front(&mut self.strongest, extra, PassShare::default());
            front(&mut self.last_pass, extra, 0);
            front(&mut self.open_slot, extra, u32::MAX);
            self.base -= extra as i64;
        }
        let k = (band - self.base) as usize;
        if k >= self.pass_cover.len() {
            let new_len = (k + 1).max(2 * self.pass_cover.len()).max(16);
            for r in 0..2 {
                self.sums[r].resize(new_len, 0.0);
                self.weights[r].resize(new_len, 0.0);
                self.counts[r].resize(new_len, 0);
            }
            self.pass_cover.resize(new_len, 0);
            self.strongest.resize(new_len, PassShare::default());
            self.last_pass.resize(new_len, 0);
            self.open_slot.resize(new_len, u32::MAX);
        }
        k
    }

    /// Adds one sample: its smoothed angle, amplitude, direction and the 0-based number of the
    /// pass it belongs to (pass numbers must not decrease). Dwell samples are left out.
    #[inline]
    pub fn push(&mut self, angle_deg: f64, amplitude: f64, direction: Direction, pass: usize) {
        let row = match direction {
            Direction::Forward => 0,
            Direction::Reverse => 1,
            Direction::Dwell => return,
        };
        let band = band_index(angle_deg, self.inv_w);
        if let Some(h) = self
            .hot
            .filter(|h| h.band == band && h.pass == pass && h.row == row)
        {
            // The sample before went to the same band, pass and row: the range holds the
            // band, the band's pass is counted, and its slot and segment are known.
            self.add_sample(row, h.slot, h.segment, amplitude);
            return;
        }
        if self.current_pass != Some(pass) {
            self.close_all();
            self.current_pass = Some(pass);
        }
        self.range = Some(match self.range {
            None => (band, band),
            Some((lo, hi)) => (lo.min(band), hi.max(band)),
        });
        let k = self.slot(band);
        if self.last_pass[k] != pass as u64 + 1 {
            self.last_pass[k] = pass as u64 + 1;
            self.pass_cover[k] += 1;
        }
        let segment = if self.cfg.statistic == BandStatistic::PassPeak {
            if band != self.last_band {
                self.close_far(band);
                self.last_band = band;
            }
            match self.open_slot[k] {
                u32::MAX => {
                    self.open_slot[k] = self.open.len() as u32;
                    self.open.push(Segment {
                        band,
                        row,
                        amplitude: self.spare.pop().unwrap_or_default(),
                    });
                    self.open.len() - 1
                }
                s => s as usize,
            }
        } else {
            0
        };
        self.add_sample(row, k, segment, amplitude);
        self.hot = Some(Hot {
            band,
            pass,
            row,
            slot: k,
            segment,
        });
    }

    /// Adds one sample's terms to slot `k` of `row` (and, for the pass-peak statistic, to its
    /// open segment `segment`).
    #[inline]
    fn add_sample(&mut self, row: usize, k: usize, segment: usize, amplitude: f64) {
        self.counts[row][k] += 1;
        match self.cfg.statistic {
            BandStatistic::Mean => {
                self.sums[row][k] += amplitude;
                self.weights[row][k] += 1.0;
            }
            BandStatistic::Rms => {
                self.sums[row][k] += amplitude * amplitude;
                self.weights[row][k] += 1.0;
            }
            BandStatistic::PassPeak => self.open[segment].amplitude.push(amplitude),
        }
    }

    /// Closes the open segments more than [`CLOSE_DISTANCE_BANDS`] bands from `band`.
    fn close_far(&mut self, band: i64) {
        let mut i = 0;
        while i < self.open.len() {
            if (self.open[i].band - band).abs() > CLOSE_DISTANCE_BANDS {
                self.close(i);
            } else {
                i += 1;
            }
        }
    }

    fn close_all(&mut self) {
        while !self.open.is_empty() {
            self.close(self.open.len() - 1);
        }
    }

    /// Closes open segment `i`: its samples, cut into round(n / M) chunks in time order, add
    /// their squared maxima to the band.
    fn close(&mut self, i: usize) {
        let seg = self.open.swap_remove(i);
        if i < self.open.len() {
            let moved = self.open[i].band;
            let ks = (moved - self.base) as usize;
            self.open_slot[ks] = i as u32;
        }
        let k = (seg.band - self.base) as usize;
        self.open_slot[k] = u32::MAX;
        let n = seg.amplitude.len() as u64;
        let chunks = ((n as f64 / self.chunk_len).round() as u64).max(1);
        let mut current = 0u64;
        let mut max = f64::NEG_INFINITY;
        let (mut sum, mut weight) = (0.0, 0.0);
        for (j, &x) in seg.amplitude.iter().enumerate() {
            let c = (j as u64 * chunks / n).min(chunks - 1);
            if c != current {
                sum += max * max;
                weight += 1.0;
                max = f64::NEG_INFINITY;
                current = c;
            }
            if x > max {
                max = x;
            }
        }
        if max > f64::NEG_INFINITY {
            sum += max * max;
            weight += 1.0;
        }
        self.sums[seg.row][k] += sum;
        self.weights[seg.row][k] += weight;
        let pass = self.current_pass.map_or(0, |p| p as u64 + 1);
        self.strongest[k].add(pass, sum, weight);
        let mut amps = seg.amplitude;
        amps.clear();
        if self.spare.len() < 8 {
            self.spare.push(amps);
        }
    }

    /// The finished histogram, over the bands from the lowest to the highest that received a
    /// moving sample.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::ShaftStill`] when no moving sample was pushed.
    pub fn finish(mut self) -> Result<AngleHistogram, DiagnoseError> {
        self.close_all();
        let Some((lo, hi)) = self.range else {
            return Err(DiagnoseError::ShaftStill { range_deg: 0.0 });
        };
        let w = self.cfg.bin_width_deg;
        let nbins = (hi - lo + 1) as usize;
        let off = (lo - self.base) as usize;
        let slice = off..off + nbins;
        let statistic = self.cfg.statistic;
        let finish = |sum: f64, weight: f64| -> f64 {
            if weight <= 0.0 {
                0.0
            } else if statistic != BandStatistic::Mean {
                (sum / weight).sqrt()
            } else {
                sum / weight
            }
        };
        let mut by_direction = Array2::<f64>::zeros((2, nbins));
        let mut counts = Array2::<u64>::zeros((2, nbins));
        let mut mean = vec![0.0; nbins];
        let mut total = vec![0u64; nbins];
        let mut terms = vec![0.0; nbins];
        for (k, s) in slice.clone().enumerate() {
            terms[k] = self.weights[0][s] + self.weights[1][s];
            for r in 0..2 {
                by_direction[[r, k]] = finish(self.sums[r][s], self.weights[r][s]);
                counts[[r, k]] = self.counts[r][s];
                total[k] += self.counts[r][s];
            }
            mean[k] = finish(
                self.sums[0][s] + self.sums[1][s],
                self.weights[0][s] + self.weights[1][s],
            );
        }
        let peak = mean.iter().cloned().fold(0.0, f64::max);
        let normalised: Vec<f64> = if peak > 0.0 {
            mean.iter().map(|m| m / peak).collect()
        } else {
            vec![0.0; nbins]
        };
        let test = if statistic == BandStatistic::PassPeak {
            normalised.iter().map(|v| v * v).collect()
        } else {
            normalised.clone()
        };
        let (mut trimmed, mut trimmed_terms) = (Vec::new(), Vec::new());
        let (mut trimmed_two, mut trimmed_two_terms) = (Vec::new(), Vec::new());
        if statistic == BandStatistic::PassPeak {
            let scale = if peak > 0.0 { 1.0 / (peak * peak) } else { 0.0 };
            trimmed.reserve(nbins);
            trimmed_terms.reserve(nbins);
            trimmed_two.reserve(nbins);
            trimmed_two_terms.reserve(nbins);
            for (k, s) in slice.clone().enumerate() {
                let passes = self.pass_cover[s] as usize;
                for (left_out, values, weights) in [
                    (trimmed_passes(passes), &mut trimmed, &mut trimmed_terms),
                    (2, &mut trimmed_two, &mut trimmed_two_terms),
                ] {
                    let (max_sum, max_weight) = self.strongest[s].strongest(left_out);
                    let weight = terms[k] - max_weight;
                    if passes >= TRIMMED_MIN_PASSES && weight > 0.0 {
                        let sum = self.sums[0][s] + self.sums[1][s] - max_sum;
                        values.push((sum / weight).max(0.0) * scale);
                        weights.push(weight);
                    } else {
                        values.push(0.0);
                        weights.push(0.0);
                    }
                }
            }
        }
        Ok(AngleHistogram {
            origin_deg: lo as f64 * w,
            bin_width_deg: w,
            statistic,
            mean,
            normalised,
            counts: total,
            by_direction,
            counts_by_direction: counts,
            passes: self.pass_cover[slice].to_vec(),
            terms,
            test,
            trimmed,
            trimmed_terms,
            trimmed_two,
            trimmed_two_terms,
        })
    }
}

/// Fewest passes over a band for [`AngleHistogram::trimmed`]: with two, leaving one out
/// leaves a single pass (for an oscillating stroke, the cross-direction check of
/// [`crate::peaks`] already asks each pass to show the hit, at its own, better-scaled z), and a
/// weak entry edge seen on one pass would be lost.
pub const TRIMMED_MIN_PASSES: usize = 3;

/// How many of a band's strongest passes [`AngleHistogram::trimmed`] leaves out: one of two to
/// four passes, two of five or more (two one-off impulses that happen to strike the same band
/// in different passes are common when impulses are frequent; three are rare). Not two of
/// four: slip moves a hit across a band edge between passes, so a band may hold a real hit on
/// only two of four passes, and leaving both out dropped clear hits (dev set: isolation 0.54 →
/// 0.56 with one of four).
pub fn trimmed_passes(passes: usize) -> usize {
    if passes >= 5 {
        2
    } else {
        1
    }
}

/// One band's record of its two strongest passes: the sum and weight of the squared chunk
/// maxima of the pass being accumulated, and of the two passes with the largest means so far.
#[derive(Debug, Clone, Copy, Default)]
struct PassShare {
    /// 1 + the pass being accumulated (0: none yet).
    pass: u64,
    sum: f64,
    weight: f64,
    /// The strongest and the second strongest pass: (sum, weight); weight 0 when absent.
    top: [(f64, f64); 2],
}

impl PassShare {
    fn add(&mut self, pass: u64, sum: f64, weight: f64) {
        if pass != self.pass {
            self.settle();
            self.pass = pass;
        }
        self.sum += sum;
        self.weight += weight;
    }

    /// Ranks the current pass among the two strongest so far and starts afresh.
    fn settle(&mut self) {
        let stronger = |a: (f64, f64), b: (f64, f64)| b.1 == 0.0 || a.0 * b.1 > b.0 * a.1;
        let cur = (self.sum, self.weight);
        if cur.1 > 0.0 {
            if stronger(cur, self.top[0]) {
                self.top[1] = self.top[0];
                self.top[0] = cur;
            } else if stronger(cur, self.top[1]) {
                self.top[1] = cur;
            }
        }
        self.sum = 0.0;
        self.weight = 0.0;
    }

    /// The sum and weight of the `n` (1 or 2) strongest passes, the current pass included.
    fn strongest(mut self, n: usize) -> (f64, f64) {
        self.settle();
        self.top
            .iter()
            .take(n)
            .fold((0.0, 0.0), |a, t| (a.0 + t.0, a.1 + t.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slow reference: for each band, scan all samples.
    fn brute(angle: &[f64], amp: &[f64], dir: &[Direction], w: f64) -> (f64, Vec<f64>, Vec<u64>) {
        let moving: Vec<usize> = (0..angle.len())
            .filter(|&i| dir[i] != Direction::Dwell)
            .collect();
        let lo = moving
            .iter()
            .map(|&i| angle[i])
            .fold(f64::INFINITY, f64::min);
        let hi = moving
            .iter()
            .map(|&i| angle[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let origin = (lo / w).floor() * w;
        let mut means = Vec::new();
        let mut counts = Vec::new();
        let mut k = 0;
        loop {
            let (a, b) = (origin + k as f64 * w, origin + (k + 1) as f64 * w);
            if a > hi {
                break;
            }
            let inside: Vec<f64> = moving
                .iter()
                .filter(|&&i| angle[i] >= a && angle[i] < b)
                .map(|&i| amp[i])
                .collect();
            counts.push(inside.len() as u64);
            means.push(if inside.is_empty() {
                0.0
            } else {
                inside.iter().sum::<f64>() / inside.len() as f64
            });
            k += 1;
        }
        (origin, means, counts)
    }

    #[test]
    fn matches_brute_force_on_seeded_random_input() {
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for &w in &[0.5, 1.0, 2.5, 5.0] {
            let n = 5000;
            let angle: Vec<f64> = (0..n).map(|_| next() * 300.0 - 123.4).collect();
            let amp: Vec<f64> = (0..n).map(|_| next()).collect();
            let dir: Vec<Direction> = (0..n)
                .map(|_| match (next() * 3.0) as u32 {
                    0 => Direction::Forward,
                    1 => Direction::Reverse,
                    _ => Direction::Dwell,
                })
                .collect();
            let h = build(
                &angle,
                &amp,
                &dir,
                &[],
                &HistogramConfig {
                    bin_width_deg: w,
                    statistic: BandStatistic::Mean,
                },
            )
            .unwrap();
            let (origin, means, counts) = brute(&angle, &amp, &dir, w);
            assert!((h.origin_deg - origin).abs() < 1e-12);
            assert_eq!(h.counts, counts);
            for (a, b) in h.mean.iter().zip(&means) {
                assert!((a - b).abs() < 1e-12);
            }
            let max = means.iter().cloned().fold(0.0, f64::max);
            assert!((h.normalised.iter().cloned().fold(0.0, f64::max) - 1.0).abs() < 1e-12);
            assert!((h.normalised[3] - means[3] / max).abs() < 1e-12);
            let fwd: u64 = h.counts_by_direction.row(0).sum();
            let rev: u64 = h.counts_by_direction.row(1).sum();
            assert_eq!(fwd + rev, counts.iter().sum::<u64>());
        }
    }

    /// Slow reference for the pass-peak statistic: per pass and band, the samples in time
    /// order, cut into round(n / M) equal chunks; the band value is the mean of chunk maxima.
    fn brute_pass_peak(angle: &[f64], amp: &[f64], passes: &[Pass], w: f64) -> Vec<f64> {
        let lo = angle.iter().cloned().fold(f64::INFINITY, f64::min);
        let origin = (lo / w).floor() * w;
        let band = |a: f64| ((a - origin) / w).floor() as usize;
        let nb = angle.iter().map(|&a| band(a)).max().unwrap() + 1;
        let mut per: Vec<Vec<Vec<f64>>> = Vec::new();
        for p in passes {
            let mut b: Vec<Vec<f64>> = vec![Vec::new(); nb];
            for i in p.start..p.end {
                b[band(angle[i])].push(amp[i]);
            }
            per.push(b);
        }
        let mut sizes: Vec<usize> = per
            .iter()
            .flatten()
            .map(Vec::len)
            .filter(|&n| n > 0)
            .collect();
        sizes.sort();
        let m = sizes[sizes.len() / 2].max(1) as f64;
        (0..nb)
            .map(|k| {
                let mut maxima = Vec::new();
                for b in &per {
                    let xs = &b[k];
                    if xs.is_empty() {
                        continue;
                    }
                    let chunks = ((xs.len() as f64 / m).round() as usize).max(1);
                    for c in 0..chunks {
                        let part: Vec<f64> = (0..xs.len())
                            .filter(|&j| (j * chunks / xs.len()).min(chunks - 1) == c)
                            .map(|j| xs[j])
                            .collect();
                        if let Some(mx) = part.iter().cloned().reduce(f64::max) {
                            maxima.push(mx);
                        }
                    }
                }
                if maxima.is_empty() {
                    0.0
                } else {
                    (maxima.iter().map(|m| m * m).sum::<f64>() / maxima.len() as f64).sqrt()
                }
            })
            .collect()
    }

    #[test]
    fn pass_peak_matches_brute_force_with_uneven_speed() {
        // Oscillation whose speed varies along the stroke, so that bands near the ends hold
        // several times the median number of samples and are split into chunks.
        let mut next = crate::testutil::uniform_lcg(77u64);
        let n = 6000;
        let angle: Vec<f64> = (0..n)
            .map(|i| 40.0 * (i as f64 * std::f64::consts::TAU / 2000.0).sin())
            .collect();
        let amp: Vec<f64> = (0..n).map(|_| next()).collect();
        // Passes run between the turning points at 500, 1500, … samples.
        let bounds = [0, 500, 1500, 2500, 3500, 4500, 5500, n];
        let mut dir = vec![Direction::Forward; n];
        let passes: Vec<Pass> = bounds
            .windows(2)
            .enumerate()
            .map(|(q, b)| {
                let d = if q % 2 == 0 {
                    Direction::Forward
                } else {
                    Direction::Reverse
                };
                dir[b[0]..b[1]].fill(d);
                Pass {
                    start: b[0],
                    end: b[1],
                    direction: d,
                    start_deg: angle[b[0]],
                    end_deg: angle[b[1] - 1],
                }
            })
            .collect();
        let cfg = HistogramConfig {
            bin_width_deg: 2.0,
            statistic: BandStatistic::PassPeak,
        };
        let h = build(&angle, &amp, &dir, &passes, &cfg).unwrap();
        let slow = brute_pass_peak(&angle, &amp, &passes, 2.0);
        assert_eq!(h.mean.len(), slow.len());
        for (k, (a, b)) in h.mean.iter().zip(&slow).enumerate() {
            assert!((a - b).abs() < 1e-12, "band {k}: {a} vs {b}");
        }
    }

    #[test]
    fn the_strongest_passes_left_out_match_brute_force() {
        // Five passes of uneven speed over 0–30°; each band's trimmed value must equal the
        // mean of the squared chunk maxima of all passes but the two with the largest means
        // (the strongest one where only two or three passes cover it), computed pass by pass.
        let mut next = crate::testutil::uniform_lcg(5);
        let (mut angle, mut amp, mut dir, mut passes) = (vec![], vec![], vec![], vec![]);
        for p in 0..5 {
            let start = angle.len();
            let n = 3000 + 1000 * p;
            // Passes 3 and 4 cover only 0–18°, so some bands have three passes, some five.
            let span = if p < 3 { 30.0 } else { 18.0 };
            for i in 0..n {
                let u = i as f64 / n as f64;
                let a = span * (u + 0.2 * (6.0 * u).sin() / 6.0);
                let a = if p % 2 == 0 { a } else { span - a };
                angle.push(a);
                amp.push(
                    next()
                        + if p == 1 && (a - 12.5).abs() < 0.3 {
                            5.0
                        } else {
                            0.0
                        },
                );
                dir.push(if p % 2 == 0 {
                    Direction::Forward
                } else {
                    Direction::Reverse
                });
            }
            passes.push(crate::testutil::pass_to_end(start, &angle, &dir));
        }
        let cfg = HistogramConfig::default();
        let h = build(&angle, &amp, &dir, &passes, &cfg).unwrap();
        let m = median_samples_per_band_pass(&angle, &dir, &passes, cfg.bin_width_deg).unwrap();
        // Per pass and band: (sum of squared chunk maxima, number of chunks).
        let per_pass: Vec<Vec<(f64, f64)>> = passes
            .iter()
            .map(|p| {
                let mut out = vec![(0.0, 0.0); h.len()];
                let mut k_prev = usize::MAX;
                let mut seg: Vec<f64> = Vec::new();
                let mut flush = |k: usize, seg: &mut Vec<f64>| {
                    if seg.is_empty() {
                        return;
                    }
                    let n = seg.len();
                    let chunks = ((n as f64 / m).round() as usize).max(1);
                    // Sample j belongs to chunk floor(j · chunks / n), as in the module docs.
                    let mut maxima = vec![f64::NEG_INFINITY; chunks];
                    for (j, &x) in seg.iter().enumerate() {
                        let c = j * chunks / n;
                        maxima[c] = maxima[c].max(x);
                    }
                    for mx in maxima.into_iter().filter(|m| m.is_finite()) {
                        out[k].0 += mx * mx;
                        out[k].1 += 1.0;
                    }
                    seg.clear();
                };
                for i in p.start..p.end {
                    let k = ((angle[i] - h.origin_deg) / h.bin_width_deg).floor() as usize;
                    if k != k_prev {
                        if k_prev != usize::MAX {
                            flush(k_prev, &mut seg);
                        }
                        k_prev = k;
                    }
                    seg.push(amp[i]);
                }
                flush(k_prev, &mut seg);
                out
            })
            .collect();
        let peak = h.mean.iter().cloned().fold(0.0, f64::max);
        let mut checked = [0; 6];
        for k in 0..h.len() {
            let mut ranked: Vec<(f64, f64)> = per_pass
                .iter()
                .map(|p| p[k])
                .filter(|&(_, w)| w > 0.0)
                .collect();
            if ranked.len() < TRIMMED_MIN_PASSES {
                assert_eq!(h.trimmed_terms[k], 0.0);
                assert_eq!(h.trimmed_two_terms[k], 0.0);
                continue;
            }
            // Weakest first; keep all but the strongest `trimmed_passes`, and all but two.
            ranked.sort_by(|a, b| (a.0 / a.1).total_cmp(&(b.0 / b.1)));
            for (left_out, values, terms) in [
                (trimmed_passes(ranked.len()), &h.trimmed, &h.trimmed_terms),
                (2, &h.trimmed_two, &h.trimmed_two_terms),
            ] {
                let keep = ranked.len() - left_out;
                let (s, w) = ranked[..keep]
                    .iter()
                    .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
                let want = s / w / (peak * peak);
                assert!(
                    (values[k] - want).abs() < 1e-9 * want.max(1.0),
                    "band {k}, {left_out} left out"
                );
                assert_eq!(terms[k], w);
            }
            checked[ranked.len()] += 1;
        }
        assert!(checked[3] > 5 && checked[5] > 10, "{checked:?}");
        // The burst of pass 1 at 12.5° is gone from the trimmed histogram only.
        let k = h.band_of(12.5).unwrap();
        assert!(
            h.test[k] > 3.0 * h.trimmed[k],
            "{} {}",
            h.test[k],
            h.trimmed[k]
        );
    }

    #[test]
    fn passes_are_counted_per_band() {
        // Up from 0° to 9.5°, then down to 4.2°.
        let mut angle: Vec<f64> = (0..20).map(|i| i as f64 * 0.5).collect();
        angle.extend((0..12).map(|i| 9.5 - i as f64 * 0.45));
        let n = angle.len();
        let dir: Vec<Direction> = (0..n)
            .map(|i| {
                if i < 20 {
                    Direction::Forward
                } else {
                    Direction::Reverse
                }
            })
            .collect();
        let passes = [
            Pass {
                start: 0,
                end: 20,
                direction: Direction::Forward,
                start_deg: 0.0,
                end_deg: 9.5,
            },
            Pass {
                start: 20,
                end: n,
                direction: Direction::Reverse,
                start_deg: 9.5,
                end_deg: 4.55,
            },
        ];
        let h = build(
            &angle,
            &vec![1.0; n],
            &dir,
            &passes,
            &HistogramConfig::default(),
        )
        .unwrap();
        assert_eq!(h.passes, vec![1, 1, 1, 1, 2, 2, 2, 2, 2, 2]);
    }

    #[test]
    fn pass_peak_averages_the_maximum_of_each_pass() {
        // Two passes over the same two bands; band 0 peaks at 5 on pass one and 3 on pass two.
        let angle = [0.1, 0.5, 1.5, 1.6, 0.2, 0.9];
        let amp = [1.0, 5.0, 2.0, 2.0, 3.0, 1.0];
        let dir = [
            Direction::Forward,
            Direction::Forward,
            Direction::Forward,
            Direction::Reverse,
            Direction::Reverse,
            Direction::Reverse,
        ];
        let passes = [
            Pass {
                start: 0,
                end: 3,
                direction: Direction::Forward,
                start_deg: 0.1,
                end_deg: 1.5,
            },
            Pass {
                start: 3,
                end: 6,
                direction: Direction::Reverse,
                start_deg: 1.6,
                end_deg: 0.2,
            },
        ];
        let cfg = HistogramConfig {
            statistic: BandStatistic::PassPeak,
            ..Default::default()
        };
        let h = build(&angle, &amp, &dir, &passes, &cfg).unwrap();
        // Band 0: maxima 5 and 3, quadratic mean √17; band 1: 2 and 2.
        assert!((h.mean[0] - 17.0f64.sqrt()).abs() < 1e-12);
        assert!((h.mean[1] - 2.0).abs() < 1e-12);
        assert_eq!(h.by_direction[[0, 0]], 5.0);
        assert_eq!(h.by_direction[[1, 0]], 3.0);
        assert!((h.test[1] - 4.0 / 17.0).abs() < 1e-12);
        assert_eq!(h.passes, vec![2, 2]);
        let cfg = HistogramConfig {
            statistic: BandStatistic::Rms,
            ..Default::default()
        };
        let h = build(&angle, &amp, &dir, &passes, &cfg).unwrap();
        assert!((h.mean[0] - ((1.0 + 25.0 + 9.0 + 1.0) / 4.0f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn floor_by_truncation_is_floor() {
        for x in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999,
            -2.999,
            1e15 + 0.5,
            -1e15 - 0.5,
            1e30,
            -1e30,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ] {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn bin_width_is_validated() {
        for w in [0.0, 0.05, 11.0, f64::NAN] {
            assert!(matches!(
                build(
                    &[0.0],
                    &[1.0],
                    &[Direction::Forward],
                    &[],
                    &HistogramConfig {
                        bin_width_deg: w,
                        ..Default::default()
                    }
                ),
                Err(DiagnoseError::BinWidth { .. })
            ));
        }
    }

    /// A long one-way pass over 200 bands with uneven speed: the accumulator closes each
    /// band's segment once the pass has moved on (bounded memory) and still equals the
    /// brute-force pass peak, pushed in any chunking.
    #[test]
    fn accumulator_on_a_long_pass_matches_brute_force() {
        let mut next = crate::testutil::uniform_lcg(99u64);
        let n = 40_000;
        let angle: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                200.0 * t + 3.0 * (t * 40.0).sin() / 40.0
            })
            .collect();
        let amp: Vec<f64> = (0..n).map(|_| next()).collect();
        let dir = vec![Direction::Forward; n];
        let passes = [Pass {
            start: 0,
            end: n,
            direction: Direction::Forward,
            start_deg: angle[0],
            end_deg: angle[n - 1],
        }];
        let cfg = HistogramConfig::default();
        let m = median_samples_per_band_pass(&angle, &dir, &passes, 1.0).unwrap();
        let mut acc = HistogramAccumulator::new(&cfg, m).unwrap();
        for i in 0..n {
            acc.push(angle[i], amp[i], dir[i], 0);
            assert!(
                acc.open.len() <= 4,
                "open segments at {i}: {}",
                acc.open.len()
            );
        }
        let h = acc.finish().unwrap();
        assert_eq!(h, build(&angle, &amp, &dir, &passes, &cfg).unwrap());
        let slow = brute_pass_peak(&angle, &amp, &passes, 1.0);
        for (k, (a, b)) in h.mean.iter().zip(&slow).enumerate() {
            assert!((a - b).abs() < 1e-12, "band {k}: {a} vs {b}");
        }
    }
}
