//! The envelope order spectrum: a second line of evidence on long one-way rotation.
//!
//! Over many revolutions in one direction the hits of a fault are periodic in shaft angle, so
//! the envelope, resampled at uniform steps of shaft angle, has a line at the fault's *order*
//! (events per revolution; [`crate::bearing::Orders`]): BPFO for the outer race, BPFI for the
//! inner race (with sidebands at ±1 shaft order, because the spall turns through the load
//! zone once per revolution), 2×BSF for a ball (with sidebands at ±FTF, the cage carrying the
//! ball through the load zone). This is the computed-order-tracking envelope spectrum (the
//! classic method for variable speed; R. B. Randall and J. Antoni, "Rolling element bearing
//! diagnostics — a tutorial", MSSP 25 (2011), section 4), reported beside the histogram match.
//!
//! # Resampling
//! The angle axis is cut into steps of `360° / samples_per_rev`; the resampled value of a step
//! is the mean of the envelope samples whose angle falls in it (a box filter, which is also
//! the anti-aliasing: the envelope is sampled far more densely in time than in angle on a slow
//! shaft). A step that the shaft crossed without a sample gets the linear interpolation of its
//! neighbours. A *run* ends where the direction reverses (the angle steps back by two steps or
//! more; a one-step jitter is absorbed in the current step); only one-way runs are analysed.
//!
//! # Averaging (Welch)
//! Each run is cut into segments of [`OrderConfig::segment_rev`] revolutions overlapping by
//! [`OrderConfig::overlap`]; every segment has its mean removed, is weighted by a Hann window,
//! and its periodogram `|X_k|²` (realfft) is added to the sum. Bin `k` is order
//! `k / segment_rev`. The accumulator ([`OrderAccumulator`]) takes the recording in chunks of
//! any size and gives the same spectrum as one call with all of it.
//!
//! # Significance
//! Under noise alone the average of `K` periodograms is, bin by bin, the local mean level times
//! `χ²(2K) / 2K`. The local level is estimated by the median of the bins within
//! [`OrderConfig::floor_halfwidth_bins`] of the line (the line's own search window left out),
//! divided by the median of `χ²(2K)/2K` (Wilson–Hilferty). For a peak `r` times the level the
//! tail probability is the regularised upper gamma function `Q(K, K r) = e^{−Kr} Σ_{j<K}
//! (Kr)^j / j!`; Hann segments overlapping by a half are not independent, so `K` is reduced to
//! `K / 1.06` (Welch's equivalent degrees of freedom for this window and overlap). The p-value
//! multiplies it by the number of bins searched. Each line is searched in the window of orders
//! the matching stage allows ([`crate::matching::Hypotheses`]: cage slip and contact angle),
//! widened by one bin.
//!
//! # When it applies
//! Only where at least [`OrderConfig::min_segments`] whole segments fit into one-way runs:
//! an oscillation of less than a revolution, or a short record, gives
//! [`OrderEvidence::NotApplicable`] with the longest one-way run, so the report can say why.
//!
//! ```
//! use angle_diag::order::{OrderAccumulator, OrderConfig};
//! // 20 revolutions at uniform speed, a line at order 3.5.
//! let n = 20 * 3600;
//! let angle: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
//! let env: Vec<f64> = angle.iter().map(|a| 1.0 + (3.5 * a.to_radians()).cos()).collect();
//! let mut acc = OrderAccumulator::new(OrderConfig::default()).unwrap();
//! acc.push(&angle, &env).unwrap();
//! let s = acc.finish();
//! let peak = (1..s.power.len()).max_by(|&a, &b| s.power[a].total_cmp(&s.power[b])).unwrap();
//! assert!((s.order_of(peak) - 3.5).abs() < 1e-9);
//! ```

use std::sync::Arc;

use realfft::{RealFftPlanner, RealToComplex};
use serde::Serialize;

use crate::bearing::{FaultKind, Orders};
use crate::error::DiagnoseError;
use crate::matching::Hypotheses;

/// Order-spectrum settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderConfig {
    /// Resampled values per shaft revolution (even, ≥ 16). Default 256 (orders up to 128).
    pub samples_per_rev: usize,
    /// Segment length, revolutions (its inverse is the order resolution). Default 8.
    pub segment_rev: f64,
    /// Overlap of consecutive segments, fraction in [0, 0.9]. Default 0.5.
    pub overlap: f64,
    /// Whole segments needed for the spectrum to count as evidence. Default 2.
    pub min_segments: usize,
    /// Bins on each side of a line used for its noise floor. Default 24 (3 orders at 8 rev).
    pub floor_halfwidth_bins: usize,
    /// A line is significant when its p-value is below this. Default 0.01.
    pub false_alarm_probability: f64,
}

impl Default for OrderConfig {
    fn default() -> Self {
        Self {
            samples_per_rev: 256,
            segment_rev: 8.0,
            overlap: 0.5,
            min_segments: 2,
            floor_halfwidth_bins: 24,
            false_alarm_probability: 0.01,
        }
    }
}

impl OrderConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), DiagnoseError> {
        let bad = |name: &'static str, value: String, expected: &'static str| {
            Err(DiagnoseError::Setting {
                name,
                value,
                expected,
            })
        };
        if self.samples_per_rev < 16 || self.samples_per_rev % 2 != 0 {
            return bad(
                "order samples per revolution",
                self.samples_per_rev.to_string(),
                "an even number ≥ 16",
            );
        }
        if !(self.segment_rev.is_finite() && self.segment_rev >= 1.0) {
            return bad(
                "order segment length",
                self.segment_rev.to_string(),
                "at least 1 revolution",
            );
        }
        if !(0.0..=0.9).contains(&self.overlap) {
            return bad(
                "order segment overlap",
                self.overlap.to_string(),
                "a fraction in [0, 0.9]",
            );
        }
        Ok(())
    }

    /// Values per segment.
    pub fn segment_len(&self) -> usize {
        (self.segment_rev * self.samples_per_rev as f64).round() as usize
    }
}

/// Accumulates the Welch-averaged envelope order spectrum chunk by chunk.
pub struct OrderAccumulator {
    cfg: OrderConfig,
    step_deg: f64,
    seg_len: usize,
    hop: usize,
    fft: Arc<dyn RealToComplex<f64>>,
    window: Vec<f64>,
    scratch_in: Vec<f64>,
    scratch_out: Vec<realfft::num_complex::Complex<f64>>,
    // The current run: resampled values not yet consumed by whole segments.
    run: Vec<f64>,
    run_steps: usize,
    run_dir: i64,
    // The step being filled.
    step: Option<i64>,
    step_sum: f64,
    step_count: u64,
    last_value: Option<f64>,
    sum_power: Vec<f64>,
    segments: usize,
    longest_run_steps: usize,
    one_way_steps: usize,
}

impl OrderAccumulator {
    /// Plans the FFT and the window.
    pub fn new(cfg: OrderConfig) -> Result<Self, DiagnoseError> {
        cfg.validate()?;
        let seg_len = cfg.segment_len();
        let hop = ((seg_len as f64) * (1.0 - cfg.overlap)).round().max(1.0) as usize;
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(seg_len);
        // Periodic Hann (the usual choice for Welch averaging).
        let window: Vec<f64> = (0..seg_len)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / seg_len as f64).cos())
            .collect();
        Ok(Self {
            step_deg: 360.0 / cfg.samples_per_rev as f64,
            seg_len,
            hop,
            scratch_in: fft.make_input_vec(),
            scratch_out: fft.make_output_vec(),
            fft,
            window,
            run: Vec::new(),
            run_steps: 0,
            run_dir: 0,
            step: None,
            step_sum: 0.0,
            step_count: 0,
            last_value: None,
            sum_power: vec![0.0; seg_len / 2 + 1],
            segments: 0,
            longest_run_steps: 0,
            one_way_steps: 0,
            cfg,
        })
    }

    /// Adds a chunk of samples: shaft angle (unwrapped, degrees) and envelope, of equal length.
    pub fn push(&mut self, shaft_angle_deg: &[f64], envelope: &[f64]) -> Result<(), DiagnoseError> {
        if shaft_angle_deg.len() != envelope.len() {
            return Err(DiagnoseError::LengthMismatch {
                accel: envelope.len(),
                angle: shaft_angle_deg.len(),
            });
        }
        for (&a, &e) in shaft_angle_deg.iter().zip(envelope) {
            if !(a.is_finite() && e.is_finite()) {
                continue;
            }
            let b = crate::histogram::floor_to_i64(a / self.step_deg);
            let Some(cur) = self.step else {
                self.step = Some(b);
                self.step_sum = e;
                self.step_count = 1;
                continue;
            };
            let delta = b - cur;
            if delta == 0 || (delta.abs() == 1 && delta.signum() == -self.run_dir) {
                // Same step, or a one-step jitter against the run: stays in the current step.
                self.step_sum += e;
                self.step_count += 1;
                continue;
            }
            let dir = delta.signum();
            if self.run_dir != 0 && dir != self.run_dir {
                // Reversal: the run ends; the current step starts the next run.
                self.end_run();
                self.step = Some(b);
                self.step_sum = e;
                self.step_count = 1;
                self.run_dir = dir;
                continue;
            }
            self.run_dir = dir;
            let value = self.step_sum / self.step_count as f64;
            self.emit(value);
            // Steps crossed without a sample: linear interpolation towards this sample.
            for m in 1..delta.abs() {
                let f = m as f64 / delta.abs() as f64;
                self.emit(value + f * (e - value));
            }
            self.step = Some(b);
            self.step_sum = e;
            self.step_count = 1;
        }
        Ok(())
    }

    fn emit(&mut self, value: f64) {
        self.last_value = Some(value);
        self.run.push(value);
        self.run_steps += 1;
        self.one_way_steps += 1;
        self.longest_run_steps = self.longest_run_steps.max(self.run_steps);
        while self.run.len() >= self.seg_len {
            self.segment();
            self.run.drain(..self.hop);
        }
    }

    fn segment(&mut self) {
        let seg = &self.run[..self.seg_len];
        let mean = seg.iter().sum::<f64>() / self.seg_len as f64;
        for ((x, &v), &w) in self.scratch_in.iter_mut().zip(seg).zip(&self.window) {
            *x = (v - mean) * w;
        }
        self.fft
            .process(&mut self.scratch_in, &mut self.scratch_out)
            .expect("buffers come from the plan");
        for (p, c) in self.sum_power.iter_mut().zip(&self.scratch_out) {
            *p += c.norm_sqr();
        }
        self.segments += 1;
    }

    fn end_run(&mut self) {
        self.run.clear();
        self.run_steps = 0;
        self.run_dir = 0;
        self.last_value = None;
    }

    /// Segments averaged so far.
    pub fn segments(&self) -> usize {
        self.segments
    }

    /// The averaged spectrum.
    pub fn finish(mut self) -> OrderSpectrum {
        if self.step_count > 0 && self.run_dir != 0 {
            let v = self.step_sum / self.step_count as f64;
            self.emit(v);
        }
        let k = self.segments.max(1) as f64;
        OrderSpectrum {
            power: self.sum_power.iter().map(|p| p / k).collect(),
            segments: self.segments,
            segment_rev: self.cfg.segment_rev,
            samples_per_rev: self.cfg.samples_per_rev,
            longest_run_rev: self.longest_run_steps as f64 / self.cfg.samples_per_rev as f64,
            one_way_rev: self.one_way_steps as f64 / self.cfg.samples_per_rev as f64,
            config: self.cfg,
        }
    }
}

/// A Welch-averaged envelope order spectrum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OrderSpectrum {
    /// Mean periodogram per bin; bin `k` is order `k / segment_rev`.
    pub power: Vec<f64>,
    /// Segments averaged.
    pub segments: usize,
    /// Segment length, revolutions.
    pub segment_rev: f64,
    /// Resampled values per revolution.
    pub samples_per_rev: usize,
    /// Longest one-way run, revolutions.
    pub longest_run_rev: f64,
    /// Revolutions travelled in one-way runs, in all.
    pub one_way_rev: f64,
    /// The settings used.
    pub config: OrderConfig,
}

/// The evidence for one fault at its order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderLine {
    /// The fault kind.
    pub fault: FaultKind,
    /// Nominal order of the line (BPFO, BPFI, 2×BSF).
    pub order: f64,
    /// Order of the largest bin in the search window.
    pub peak_order: f64,
    /// Peak power over the local noise level.
    pub peak_to_floor: f64,
    /// Probability that noise alone gives such a peak in the window (Bonferroni over its bins).
    pub p_value: f64,
    /// p-value below [`OrderConfig::false_alarm_probability`].
    pub significant: bool,
    /// Mean of the two sidebands' peak-to-floor ratios (inner race: ±1 shaft order; ball:
    /// ±FTF; none for the outer race).
    pub sideband_to_floor: Option<f64>,
}

/// The order-spectrum evidence of a diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum OrderEvidence {
    /// Enough one-way travel: the lines at the fault orders.
    Applied {
        /// Segments averaged.
        segments: usize,
        /// Segment length, revolutions.
        segment_rev: f64,
        /// Order resolution (1 / segment length).
        resolution_order: f64,
        /// Outer race, inner race, ball.
        lines: Vec<OrderLine>,
        /// The significant line with the smallest p-value, if any.
        best: Option<FaultKind>,
    },
    /// Too little one-way travel for the spectrum.
    NotApplicable {
        /// Longest one-way run, revolutions.
        longest_run_rev: f64,
        /// One-way travel needed: `segment_rev × (1 + (min_segments − 1)(1 − overlap))`.
        needed_rev: f64,
    },
}

impl OrderEvidence {
    /// The line of a fault kind, when the spectrum applies.
    pub fn line(&self, kind: FaultKind) -> Option<&OrderLine> {
        match self {
            OrderEvidence::Applied { lines, .. } => lines.iter().find(|l| l.fault == kind),
            OrderEvidence::NotApplicable { .. } => None,
        }
    }
}

/// Regularised upper incomplete gamma function `Q(k, x)` for integer `k ≥ 1`: the probability
/// that a χ²(2k)/2 variable exceeds `x`.
pub fn gamma_q_integer(k: u32, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    // e^{−x} Σ_{j<k} x^j / j!, summed in logs to avoid overflow for large x.
    let mut term = (-x).exp();
    if term == 0.0 {
        let mut log_term = -x;
        let mut sum = 0.0;
        for j in 0..k {
            if j > 0 {
                log_term += x.ln() - f64::from(j).ln();
            }
            sum += log_term.exp();
        }
        return sum.min(1.0);
    }
    let mut sum = term;
    for j in 1..k {
        term *= x / f64::from(j);
        sum += term;
    }
    sum.min(1.0)
}

impl OrderSpectrum {
    /// Order of bin `k`.
    pub fn order_of(&self, k: usize) -> f64 {
        k as f64 / self.segment_rev
    }

    /// Bin nearest to an order.
    pub fn bin_of(&self, order: f64) -> usize {
        (order * self.segment_rev).round().max(0.0) as usize
    }

    fn dof_segments(&self) -> u32 {
        // Welch: Hann segments overlapping by a half carry about 1/1.06 of the independent
        // degrees of freedom; without overlap all of them.
        let factor = if self.config.overlap >= 0.25 {
            1.06
        } else {
            1.0
        };
        ((self.segments as f64 / factor).floor() as u32).max(1)
    }

    /// Peak over the noise floor in `[lo, hi]` orders: (peak bin, ratio, bins searched).
    fn line_in(&self, lo: f64, hi: f64) -> Option<(usize, f64, usize)> {
        let n = self.power.len();
        let a = ((lo * self.segment_rev).floor() as usize)
            .saturating_sub(1)
            .max(1);
        let b = (((hi * self.segment_rev).ceil() as usize) + 1).min(n.saturating_sub(1));
        if a > b || b >= n {
            return None;
        }
        let peak = (a..=b).max_by(|&x, &y| self.power[x].total_cmp(&self.power[y]))?;
        let w = self.config.floor_halfwidth_bins.max(4);
        let mut floor: Vec<f64> = (a.saturating_sub(w).max(1)..(b + w + 1).min(n))
            .filter(|&k| k < a || k > b)
            .map(|k| self.power[k])
            .collect();
        if floor.len() < 4 {
            return None;
        }
        let mid = floor.len() / 2;
        let median = *floor.select_nth_unstable_by(mid, |x, y| x.total_cmp(y)).1;
        // Median of χ²(ν)/ν by Wilson–Hilferty, ν = 2K.
        let nu = 2.0 * f64::from(self.dof_segments());
        let median_factor = (1.0 - 2.0 / (9.0 * nu)).powi(3);
        let level = median / median_factor;
        if level <= 0.0 {
            return None;
        }
        Some((peak, self.power[peak] / level, b - a + 1))
    }

    /// The evidence at the fault orders. The search windows come from the hypotheses' windows
    /// of characteristic angles (order = 360° / angle).
    pub fn evidence(&self, orders: &Orders, hyp: &Hypotheses) -> OrderEvidence {
        let cfg = &self.config;
        let needed =
            cfg.segment_rev * (1.0 + (cfg.min_segments.max(1) - 1) as f64 * (1.0 - cfg.overlap));
        if self.segments < cfg.min_segments.max(1) {
            return OrderEvidence::NotApplicable {
                longest_run_rev: self.longest_run_rev,
                needed_rev: needed,
            };
        }
        let k = self.dof_segments();
        let mut lines = Vec::new();
        for h in &hyp.faults {
            let (order, sidebands) = match h.fault {
                FaultKind::OuterRace => (orders.bpfo, None),
                FaultKind::InnerRace => (orders.bpfi, Some(1.0)),
                FaultKind::Ball => (orders.two_bsf, Some(orders.ftf)),
            };
            // The angle window [lo, hi] maps to the order window [360/hi, 360/lo].
            let (olo, ohi) = (360.0 / h.window_deg[1], 360.0 / h.window_deg[0]);
            let Some((peak, ratio, bins)) = self.line_in(olo, ohi) else {
                continue;
            };
            let p = (gamma_q_integer(k, f64::from(k) * ratio) * bins as f64).min(1.0);
            let sideband_to_floor = sidebands.and_then(|sb| {
                let lower = self.line_in(olo - sb, ohi - sb).map(|x| x.1);
                let upper = self.line_in(olo + sb, ohi + sb).map(|x| x.1);
                match (lower, upper) {
                    (Some(l), Some(u)) => Some(0.5 * (l + u)),
                    (Some(x), None) | (None, Some(x)) => Some(x),
                    _ => None,
                }
            });
            lines.push(OrderLine {
                fault: h.fault,
                order,
                peak_order: self.order_of(peak),
                peak_to_floor: ratio,
                p_value: p,
                significant: p < cfg.false_alarm_probability,
                sideband_to_floor,
            });
        }
        let best = lines
            .iter()
            .filter(|l| l.significant)
            .min_by(|a, b| {
                a.p_value
                    .total_cmp(&b.p_value)
                    .then(b.peak_to_floor.total_cmp(&a.peak_to_floor))
            })
            .map(|l| l.fault);
        OrderEvidence::Applied {
            segments: self.segments,
            segment_rev: self.segment_rev,
            resolution_order: 1.0 / self.segment_rev,
            lines,
            best,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bearing::BearingGeometry;
    use crate::matching::MatchConfig;

    /// A seeded uniform generator for test noise.
    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        crate::testutil::uniform_lcg(seed)
    }

    /// One-way rotation with ±40 % speed variation: 0.1°/sample on average.
    fn trajectory(n: usize) -> Vec<f64> {
        let mut a = 0.0;
        (0..n)
            .map(|i| {
                let v = 0.1 * (1.0 + 0.4 * (i as f64 * 2e-5).sin());
                a += v;
                a
            })
            .collect()
    }

    /// The slow reference: resample by brute force (mean per step), cut into segments, and
    /// take a direct O(n²) DFT of each.
    fn reference(angle: &[f64], env: &[f64], cfg: &OrderConfig) -> Vec<f64> {
        let step = 360.0 / cfg.samples_per_rev as f64;
        let first = (angle[0] / step).floor() as i64;
        let last = (angle[angle.len() - 1] / step).floor() as i64;
        let mut values = Vec::new();
        // Every step but the last (still being filled when the run is cut) holds samples here.
        for b in first..last {
            let (mut s, mut c) = (0.0, 0);
            for (&a, &e) in angle.iter().zip(env) {
                if (a / step).floor() as i64 == b {
                    s += e;
                    c += 1;
                }
            }
            assert!(c > 0);
            values.push(s / c as f64);
        }
        values.push({
            let (s, c) = angle
                .iter()
                .zip(env)
                .filter(|(&a, _)| (a / step).floor() as i64 == last)
                .fold((0.0, 0), |(s, c), (_, &e)| (s + e, c + 1));
            s / c as f64
        });
        let len = cfg.segment_len();
        let hop = ((len as f64) * (1.0 - cfg.overlap)).round() as usize;
        let mut power = vec![0.0; len / 2 + 1];
        let mut segs = 0;
        let mut start = 0;
        while start + len <= values.len() {
            let seg = &values[start..start + len];
            let mean = seg.iter().sum::<f64>() / len as f64;
            for (k, p) in power.iter_mut().enumerate() {
                let (mut re, mut im) = (0.0, 0.0);
                for (i, &v) in seg.iter().enumerate() {
                    let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / len as f64).cos();
                    let ph = -2.0 * std::f64::consts::PI * (k * i) as f64 / len as f64;
                    re += (v - mean) * w * ph.cos();
                    im += (v - mean) * w * ph.sin();
                }
                *p += re * re + im * im;
            }
            segs += 1;
            start += hop;
        }
        power.iter().map(|p| p / segs.max(1) as f64).collect()
    }

    #[test]
    fn matches_a_direct_dft_of_the_resampled_signal() {
        let cfg = OrderConfig {
            samples_per_rev: 32,
            segment_rev: 4.0,
            ..OrderConfig::default()
        };
        let angle = trajectory(60_000); // about 16.7 revolutions
        let mut noise = lcg(5);
        let env: Vec<f64> = angle
            .iter()
            .map(|a| 1.0 + 0.5 * (3.5 * a.to_radians()).cos() + noise())
            .collect();
        let mut acc = OrderAccumulator::new(cfg).unwrap();
        acc.push(&angle, &env).unwrap();
        let fast = acc.finish();
        let slow = reference(&angle, &env, &cfg);
        assert!(fast.segments >= 6, "{}", fast.segments);
        let scale = slow.iter().cloned().fold(0.0, f64::max);
        for (k, (f, s)) in fast.power.iter().zip(&slow).enumerate() {
            assert!((f - s).abs() <= 1e-9 * scale, "bin {k}: {f} vs {s}");
        }
        // The line is where it belongs: order 3.5 is bin 14 at 4 revolutions per segment.
        let peak = (1..fast.power.len())
            .max_by(|&a, &b| fast.power[a].total_cmp(&fast.power[b]))
            .unwrap();
        assert_eq!(peak, 14);
    }

    #[test]
    fn chunked_pushes_give_the_same_spectrum() {
        let angle = trajectory(200_000);
        let mut noise = lcg(9);
        let env: Vec<f64> = angle.iter().map(|_| noise()).collect();
        let mut whole = OrderAccumulator::new(OrderConfig::default()).unwrap();
        whole.push(&angle, &env).unwrap();
        let mut chunked = OrderAccumulator::new(OrderConfig::default()).unwrap();
        let mut i = 0;
        let mut len = 1;
        while i < angle.len() {
            let j = (i + len).min(angle.len());
            chunked.push(&angle[i..j], &env[i..j]).unwrap();
            i = j;
            len = len * 7 % 9973 + 1;
        }
        assert_eq!(whole.finish(), chunked.finish());
    }

    #[test]
    fn reversals_end_runs_and_short_oscillation_does_not_apply() {
        // ±100° oscillation: never a whole revolution one way.
        let n = 400_000;
        let angle: Vec<f64> = (0..n)
            .map(|i| 100.0 * (i as f64 * 2.0 * std::f64::consts::PI / 40_000.0).sin())
            .collect();
        let env = vec![1.0; n];
        let mut acc = OrderAccumulator::new(OrderConfig::default()).unwrap();
        acc.push(&angle, &env).unwrap();
        let s = acc.finish();
        assert_eq!(s.segments, 0);
        assert!(
            s.longest_run_rev < 0.6 && s.longest_run_rev > 0.5,
            "{}",
            s.longest_run_rev
        );
        let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
        let ev = s.evidence(&g.orders(), &Hypotheses::new(&g, &MatchConfig::default()));
        assert!(
            matches!(ev, OrderEvidence::NotApplicable { needed_rev, .. } if (needed_rev - 12.0).abs() < 1e-9)
        );
    }

    #[test]
    fn gamma_tail_matches_closed_forms() {
        // K = 1: exponential tail; K = 2: (1 + x) e^{−x}.
        assert!((gamma_q_integer(1, 3.0) - (-3.0f64).exp()).abs() < 1e-15);
        assert!((gamma_q_integer(2, 3.0) - 4.0 * (-3.0f64).exp()).abs() < 1e-15);
        // Large x: no NaN, monotonic.
        assert!(gamma_q_integer(50, 800.0) < 1e-200);
        assert!(gamma_q_integer(50, 800.0) >= 0.0);
        assert!(gamma_q_integer(3, 10.0) > gamma_q_integer(3, 11.0));
    }

    #[test]
    fn an_impulse_train_at_bpfo_is_significant_and_noise_is_not() {
        let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
        let o = g.orders();
        let hyp = Hypotheses::new(&g, &MatchConfig::default());
        let angle = trajectory(1_500_000); // about 417 revolutions
        let alpha = 360.0 / o.bpfo;
        let mut noise = lcg(3);
        let env: Vec<f64> = angle
            .iter()
            .map(|&a| {
                let phase = (a / alpha).fract();
                noise() + if phase < 0.01 { 1.0 } else { 0.0 }
            })
            .collect();
        let mut acc = OrderAccumulator::new(OrderConfig::default()).unwrap();
        acc.push(&angle, &env).unwrap();
        let ev = acc.finish().evidence(&o, &hyp);
        let OrderEvidence::Applied { best, lines, .. } = &ev else {
            panic!("{ev:?}");
        };
        assert_eq!(*best, Some(FaultKind::OuterRace), "{lines:?}");
        let outer = ev.line(FaultKind::OuterRace).unwrap();
        assert!(
            (outer.peak_order - o.bpfo).abs() <= 0.125 + 1e-9,
            "{outer:?}"
        );

        // Noise only: false alarms at most at the stated rate (3 lines × 20 seeds × 0.01).
        let mut alarms = 0;
        for seed in 0..20 {
            let mut noise = lcg(100 + seed);
            let env: Vec<f64> = angle[..400_000].iter().map(|_| noise()).collect();
            let mut acc = OrderAccumulator::new(OrderConfig::default()).unwrap();
            acc.push(&angle[..400_000], &env).unwrap();
            if let OrderEvidence::Applied { lines, .. } = acc.finish().evidence(&o, &hyp) {
                alarms += lines.iter().filter(|l| l.significant).count();
            }
        }
        assert!(alarms <= 2, "{alarms}");
    }
}
