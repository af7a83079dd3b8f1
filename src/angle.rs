//! The angle stage: calibration, unwrapping, smoothing, speed, direction and dwell.
//!
//! 1. **Calibration.** `angle_deg = raw × K + offset` for a potentiometer in volts (K in °/V),
//!    and `angle_deg = raw (converted to degrees) + offset` for degrees and radians.
//! 2. **Unwrapping.** An encoder that wraps at 360° (or 2π before conversion) jumps by about a
//!    full turn between two samples. No real shaft turns half a revolution in one sample period
//!    at the speeds this tool is for, so any step larger than 180° is taken as a wrap and undone
//!    by adding the multiple of 360° that makes the step smallest. A potentiometer never steps
//!    that far and passes through unchanged. No flag is needed.
//! 3. **Smoothing.** Potentiometer noise is removed with a symmetric (zero-phase) triangular
//!    kernel: two passes of a centred moving average of [`AngleConfig::smoothing_s`]. A
//!    symmetric kernel reproduces a linear ramp exactly, so the angle at which a hit is mapped
//!    is not shifted at constant speed. Near the ends the window shrinks symmetrically.
//!    Hand-written: it is ten lines of prefix sums, and a recursive filter would need padding to
//!    reach the same exact-ramp property.
//! 4. **Speed** is the centred difference of the smoothed angle over ± one smoothing window, in
//!    °/s. **Dwell** is any sample whose |speed| is below the dwell threshold: by default
//!    [`AngleConfig::dwell_fraction`] of the 95th percentile of |speed|, so it adapts to the
//!    recording. Each sample gets a [`Direction`].
//! 5. **Passes.** A pass is a sweep between two reversals: the samples that move in one
//!    direction, dwell samples excluded. A stop between two runs in the same direction does not
//!    split it (the shaft carries on over new bands; a slow encoder near a reversal, whose counts
//!    come seconds apart, would otherwise make a pass of every count). The histogram counts how
//!    many passes cover each band.
//! 6. **Noise.** A noisy potentiometer at a slow speed gives a speed noise far above the dwell
//!    threshold, which would flip the direction every few milliseconds and make thousands of
//!    passes; so the smoothing grows with the measured angle noise until the speed noise is a
//!    sixth of the threshold ([`smoothing_half_width_for_noise`]).
//!
//! ```
//! use angle_diag::angle::{unwrap_deg};
//! let wrapped = [350.0, 355.0, 0.0, 5.0, 10.0];
//! let (u, wraps) = unwrap_deg(&wrapped);
//! assert_eq!(u, vec![350.0, 355.0, 360.0, 365.0, 370.0]);
//! assert_eq!(wraps, 1);
//! ```

use serde::Serialize;

use crate::error::DiagnoseError;

/// The unit of the raw angle channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AngleUnit {
    /// Degrees.
    #[default]
    Degrees,
    /// Radians.
    Radians,
    /// Volts from a potentiometer; needs a gain in °/V.
    Volts,
}

/// How to turn the raw angle channel into degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AngleCalibration {
    /// Unit of the raw channel. Default: degrees.
    pub unit: AngleUnit,
    /// Potentiometer gain in degrees per volt; required for volts. Default: none.
    pub deg_per_volt: Option<f64>,
    /// Offset added after conversion, degrees. Default 0.
    pub offset_deg: f64,
}

impl Default for AngleCalibration {
    fn default() -> Self {
        Self {
            unit: AngleUnit::Degrees,
            deg_per_volt: None,
            offset_deg: 0.0,
        }
    }
}

impl AngleCalibration {
    /// Checks the settings: volts need a finite non-zero gain; the offset must be finite.
    pub fn validate(&self) -> Result<(), DiagnoseError> {
        if !self.offset_deg.is_finite() {
            return Err(DiagnoseError::Setting {
                name: "angle offset",
                value: self.offset_deg.to_string(),
                expected: "a finite number of degrees",
            });
        }
        match (self.unit, self.deg_per_volt) {
            (AngleUnit::Volts, None) => Err(DiagnoseError::Setting {
                name: "deg-per-volt",
                value: "(missing)".into(),
                expected: "a potentiometer gain in degrees per volt, e.g. --deg-per-volt 36, \
                           when --angle-unit volt",
            }),
            (AngleUnit::Volts, Some(k)) if !(k.is_finite() && k != 0.0) => {
                Err(DiagnoseError::Setting {
                    name: "deg-per-volt",
                    value: k.to_string(),
                    expected: "a finite, non-zero number of degrees per volt",
                })
            }
            _ => Ok(()),
        }
    }

    /// Converts raw values to degrees.
    pub fn apply(&self, raw: &[f64]) -> Result<Vec<f64>, DiagnoseError> {
        self.validate()?;
        let (scale, offset) = match self.unit {
            AngleUnit::Degrees => (1.0, self.offset_deg),
            AngleUnit::Radians => (180.0 / std::f64::consts::PI, self.offset_deg),
            AngleUnit::Volts => (self.deg_per_volt.unwrap_or(1.0), self.offset_deg),
        };
        Ok(raw.iter().map(|&r| r * scale + offset).collect())
    }

    /// [`AngleCalibration::apply`] into a caller-owned buffer (cleared first), so a stream of
    /// chunks allocates it once.
    ///
    /// # Errors
    ///
    /// As [`AngleCalibration::apply`].
    pub fn apply_into(&self, raw: &[f64], out: &mut Vec<f64>) -> Result<(), DiagnoseError> {
        self.validate()?;
        let (scale, offset) = match self.unit {
            AngleUnit::Degrees => (1.0, self.offset_deg),
            AngleUnit::Radians => (180.0 / std::f64::consts::PI, self.offset_deg),
            AngleUnit::Volts => (self.deg_per_volt.unwrap_or(1.0), self.offset_deg),
        };
        out.clear();
        out.extend(raw.iter().map(|&r| r * scale + offset));
        Ok(())
    }
}

/// Direction of shaft rotation at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Increasing angle.
    Forward,
    /// Decreasing angle.
    Reverse,
    /// Standstill: below the dwell threshold.
    Dwell,
}

/// Settings of the angle stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AngleConfig {
    /// Length of the smoothing window in seconds (each of two moving-average passes).
    /// Default 0.01 s: it removes potentiometer noise above ~100 Hz and shifts nothing.
    pub smoothing_s: f64,
    /// Dwell threshold as a fraction of the 95th percentile of |speed|. Default 0.05.
    pub dwell_fraction: f64,
    /// Absolute dwell threshold in °/s; used instead of the fraction when set. Default none.
    pub dwell_speed_deg_s: Option<f64>,
}

impl Default for AngleConfig {
    fn default() -> Self {
        Self {
            smoothing_s: 0.01,
            dwell_fraction: 0.05,
            dwell_speed_deg_s: None,
        }
    }
}

/// A maximal run of samples moving in one direction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pass {
    /// First sample index.
    pub start: usize,
    /// One past the last sample index.
    pub end: usize,
    /// Forward or reverse.
    pub direction: Direction,
    /// Angle at the start, degrees (smoothed, unwrapped).
    pub start_deg: f64,
    /// Angle at the end, degrees.
    pub end_deg: f64,
}

/// The processed shaft angle.
#[derive(Debug, Clone, PartialEq)]
pub struct ShaftAngle {
    /// Unwrapped, smoothed angle, degrees.
    pub angle_deg: Vec<f64>,
    /// Speed, degrees per second.
    pub speed_deg_s: Vec<f64>,
    /// Direction of every sample.
    pub direction: Vec<Direction>,
    /// The passes, in time order.
    pub passes: Vec<Pass>,
    /// Number of wraps undone.
    pub wraps: usize,
    /// The dwell threshold used, °/s.
    pub dwell_threshold_deg_s: f64,
    /// Fraction of samples at standstill.
    pub dwell_fraction: f64,
    /// Half-width in samples of each smoothing pass actually used
    /// ([`smoothing_half_width_for_noise`]).
    pub smoothing_half_width: usize,
    /// Sample-to-sample noise of the raw angle, degrees RMS, as estimated for the smoothing.
    pub angle_noise_deg: f64,
}

impl ShaftAngle {
    /// Every `step`-th sample (from the first), as the stages after the envelope read them
    /// ([`crate::amplitude::envelope_step`]): angle, speed and direction picked, the passes
    /// found afresh on the picked directions (so a pass is a run of picked samples, as a
    /// stream of picked samples segments them), and the dwell fraction counted over the picked
    /// samples. A step of 0 or 1 gives a copy.
    pub fn decimated(&self, step: usize) -> ShaftAngle {
        self.picked(step, true)
    }

    /// The shaft as the histogram stages read it at every `step`-th sample: this one for a
    /// step of 0 or 1, else [`ShaftAngle::decimated`] without the speeds, which they do not
    /// read.
    pub(crate) fn picked_for_histogram(&self, step: usize) -> std::borrow::Cow<'_, ShaftAngle> {
        if step <= 1 {
            std::borrow::Cow::Borrowed(self)
        } else {
            std::borrow::Cow::Owned(self.picked(step, false))
        }
    }

    /// [`ShaftAngle::decimated`], with the speeds left empty unless `with_speed`.
    fn picked(&self, step: usize, with_speed: bool) -> ShaftAngle {
        let step = step.max(1);
        if step == 1 && with_speed {
            return self.clone();
        }
        let angle_deg = crate::amplitude::every_nth(&self.angle_deg, step);
        let speed_deg_s = if with_speed {
            crate::amplitude::every_nth(&self.speed_deg_s, step)
        } else {
            Vec::new()
        };
        let direction = crate::amplitude::every_nth(&self.direction, step);
        let passes = find_passes(&direction, &angle_deg);
        let dwell = direction.iter().filter(|&&d| d == Direction::Dwell).count();
        ShaftAngle {
            dwell_fraction: dwell as f64 / direction.len().max(1) as f64,
            angle_deg,
            speed_deg_s,
            direction,
            passes,
            ..*self
        }
    }
}

/// Samples at the start of a recording from which the angle noise and the speed that set the
/// smoothing are estimated; the same for a whole record and for a stream (whose prefix holds
/// at least this many), so that both smooth alike.
pub const NOISE_ESTIMATE_SAMPLES: usize = 1 << 20;

/// Longest smoothing half-width the noise may ask for, seconds.
const MAX_NOISE_HALF_WIDTH_S: f64 = 0.5;

/// Sample-to-sample noise of an unwrapped angle, degrees RMS, from the second differences of
/// the first [`NOISE_ESTIMATE_SAMPLES`]: for white noise of RMS σ, `x[i+1] − 2x[i] + x[i−1]`
/// has variance 6σ², while the motion's own second difference (acceleration × dt²) is
/// negligible at these speeds; the median absolute value (× 1.4826) makes the estimate robust
/// to wraps, steps and hits. A quantised encoder, whose second differences are mostly zero,
/// gives 0.
pub fn angle_noise_deg(unwrapped_deg: &[f64]) -> f64 {
    let x = &unwrapped_deg[..unwrapped_deg.len().min(NOISE_ESTIMATE_SAMPLES)];
    if x.len() < 3 {
        return 0.0;
    }
    let mut d2: Vec<f64> = x
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    let mid = d2.len() / 2;
    let mad = *d2.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    1.4826 * mad / 6f64.sqrt()
}

/// The smoothing half-width for a noisy angle: at least [`smoothing_half_width`], and enough
/// that the speed noise stays a sixth of the dwell threshold, so that noise neither flips the
/// direction nor breaks a pass into fragments.
///
/// Two moving averages of width `w = 2h + 1` leave `σ_s ≈ σ √(2 / 3w)` of white noise σ, and
/// the centred difference over ± h turns it into a speed noise `σ_v ≈ σ f_s / (√6 h^{3/2})`.
/// The threshold is [`AngleConfig::dwell_fraction`] of the 95th percentile of a coarse speed
/// (differences over ± 0.25 s of the raw angle, where the noise hardly counts) or the fixed
/// [`AngleConfig::dwell_speed_deg_s`], so `σ_v ≤ threshold / 6` gives
/// `h = (√6 σ f_s / threshold)^{2/3}`, at most 0.5 s and a quarter of the record. Both the
/// noise and the speed come from the first [`NOISE_ESTIMATE_SAMPLES`].
pub fn smoothing_half_width_for_noise(
    unwrapped_deg: &[f64],
    cfg: &AngleConfig,
    sample_rate_hz: f64,
    len: usize,
) -> (usize, f64) {
    let base = smoothing_half_width(cfg, sample_rate_hz, len);
    let sigma = angle_noise_deg(unwrapped_deg);
    if sigma.is_nan() || sigma <= 0.0 {
        return (base, sigma.max(0.0));
    }
    let x = &unwrapped_deg[..unwrapped_deg.len().min(NOISE_ESTIMATE_SAMPLES)];
    let threshold = match cfg.dwell_speed_deg_s {
        Some(v) => v.abs(),
        None => {
            let lag = ((0.25 * sample_rate_hz) as usize).max(1);
            let step = (lag / 8).max(1);
            let mut speeds: Vec<f64> = (lag..x.len().saturating_sub(lag))
                .step_by(step)
                .map(|i| ((x[i + lag] - x[i - lag]) * sample_rate_hz / (2 * lag) as f64).abs())
                .collect();
            if speeds.is_empty() {
                return (base, sigma);
            }
            let k = ((speeds.len() as f64 * 0.95) as usize).min(speeds.len() - 1);
            cfg.dwell_fraction * *speeds.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
        }
    };
    if threshold.is_nan() || threshold <= 0.0 {
        return (base, sigma);
    }
    let wanted = (6f64.sqrt() * sigma * sample_rate_hz / threshold).powf(2.0 / 3.0);
    let cap = (MAX_NOISE_HALF_WIDTH_S * sample_rate_hz) as usize;
    let h = (wanted.ceil() as usize).min(cap).min(len / 4);
    (base.max(h), sigma)
}

/// Undoes wraps: any step larger than 180° is reduced by a multiple of 360°.
/// Returns the unwrapped angle and the number of wraps undone.
pub fn unwrap_deg(angle_deg: &[f64]) -> (Vec<f64>, usize) {
    let mut u = Unwrapper::default();
    let out = angle_deg.iter().map(|&a| u.next(a)).collect();
    (out, u.wraps())
}

/// The state of [`unwrap_deg`], carried from one chunk of a recording to the next, so that a
/// stream unwraps exactly as the whole record would.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Unwrapper {
    shift_deg: f64,
    wraps: usize,
    prev_deg: Option<f64>,
}

impl Unwrapper {
    /// Unwraps the next sample.
    #[inline]
    pub fn next(&mut self, a: f64) -> f64 {
        if let Some(p) = self.prev_deg {
            let step = a - p;
            if step.abs() > 180.0 {
                self.shift_deg -= 360.0 * (step / 360.0).round();
                self.wraps += 1;
            }
        }
        self.prev_deg = Some(a);
        a + self.shift_deg
    }

    /// Wraps undone so far.
    pub fn wraps(&self) -> usize {
        self.wraps
    }
}

/// Centred moving average of half-width `h` samples (window 2h + 1), shrinking symmetrically
/// at the ends so that the kernel stays centred.
pub fn centred_moving_average(x: &[f64], h: usize) -> Vec<f64> {
    let mut out = Vec::new();
    centred_moving_average_into(x, h, &mut Vec::new(), &mut out);
    out
}

/// [`centred_moving_average`] into `out` (cleared first), with `prefix` as scratch: the same
/// arithmetic, without allocating once the buffers have grown.
pub(crate) fn centred_moving_average_into(
    x: &[f64],
    h: usize,
    prefix: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    out.clear();
    let n = x.len();
    if h == 0 || n < 3 {
        out.extend_from_slice(x);
        return;
    }
    // Prefix sums relative to the first value keep the sums small for long one-way rotation.
    let x0 = x[0];
    prefix.clear();
    prefix.reserve(n + 1);
    prefix.push(0.0);
    let mut s = 0.0;
    for &v in x {
        s += v - x0;
        prefix.push(s);
    }
    let prefix = &prefix[..];
    let at = |i: usize| {
        let k = h.min(i).min(n - 1 - i);
        let (lo, hi) = (i - k, i + k + 1);
        x0 + (prefix[hi] - prefix[lo]) / (hi - lo) as f64
    };
    // The interior, where the window is full, in a loop without the end cases (the same
    // arithmetic, but one the compiler can vectorise).
    let (a, b) = (h.min(n), n.saturating_sub(h).max(h.min(n)));
    out.reserve(n);
    out.extend((0..a).map(at));
    let width = (2 * h + 1) as f64;
    if b > a {
        out.extend(
            prefix[a + h + 1..b + h + 1]
                .iter()
                .zip(&prefix[a - h..b - h])
                .map(|(&hi, &lo)| x0 + (hi - lo) / width),
        );
    }
    out.extend((b..n).map(at));
}

/// Runs the angle stage on a calibrated angle.
pub fn process(
    angle_deg: &[f64],
    sample_rate_hz: f64,
    cfg: &AngleConfig,
) -> Result<ShaftAngle, DiagnoseError> {
    if !(cfg.smoothing_s.is_finite() && cfg.smoothing_s >= 0.0) {
        return Err(DiagnoseError::Setting {
            name: "angle smoothing",
            value: cfg.smoothing_s.to_string(),
            expected: "a non-negative number of seconds",
        });
    }
    if let Some(i) = angle_deg.iter().position(|a| !a.is_finite()) {
        return Err(DiagnoseError::NonFinite {
            channel: "shaft angle",
            index: i,
        });
    }
    let n = angle_deg.len();
    let (unwrapped, wraps) = unwrap_deg(angle_deg);
    let (h, noise) = smoothing_half_width_for_noise(&unwrapped, cfg, sample_rate_hz, n);
    let smoothed = centred_moving_average(&centred_moving_average(&unwrapped, h), h);

    let (lo, hi) = smoothed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        });
    let range = hi - lo;
    if n == 0 || range < 0.5 {
        return Err(DiagnoseError::ShaftStill {
            range_deg: if n == 0 { 0.0 } else { range },
        });
    }

    let d = h.max(1);
    let speed = centred_speed(&smoothed, sample_rate_hz, d);

    let threshold = match cfg.dwell_speed_deg_s {
        Some(v) => v.abs(),
        None => {
            let mut mags: Vec<f64> = speed.iter().map(|v| v.abs()).collect();
            let k = ((mags.len() as f64 * 0.95) as usize).min(mags.len() - 1);
            let p95 = *mags.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1;
            cfg.dwell_fraction * p95
        }
    };
    let direction: Vec<Direction> = speed.iter().map(|&v| classify(v, threshold)).collect();
    let dwell_count = direction.iter().filter(|&&d| d == Direction::Dwell).count();
    let passes = find_passes(&direction, &smoothed);

    Ok(ShaftAngle {
        angle_deg: smoothed,
        speed_deg_s: speed,
        direction,
        passes,
        wraps,
        dwell_threshold_deg_s: threshold,
        dwell_fraction: dwell_count as f64 / n as f64,
        smoothing_half_width: h,
        angle_noise_deg: noise,
    })
}

/// The smoothing and speed of [`process`] on a stream, in overlapped windows: each window of
/// the unwrapped angle is smoothed and differenced with `3h + 1` samples of context on each
/// side (two moving averages of half-width `h` and a difference over ± `max(h, 1)` samples
/// reach that far), and only its centre is kept. At the record's ends the window edge is the
/// record's edge, where the kernels shrink as they do over a whole record, so the result
/// equals [`process`]'s to rounding.
#[derive(Debug, Clone)]
pub struct SmoothedAngleStream {
    half_width: usize,
    sample_rate_hz: f64,
    /// Only every `step`-th sample's value is given ([`SmoothedAngleStream::with_step`]).
    step: usize,
    window: crate::stream::OverlapBuffer,
    /// Buffers reused from window to window: prefix sums, first and second smoothing pass.
    prefix: Vec<f64>,
    once: Vec<f64>,
    twice: Vec<f64>,
}

impl SmoothedAngleStream {
    /// A stream smoothing with half-width `half_width` (see [`smoothing_half_width`]) in
    /// windows of at least `core` samples.
    pub fn new(half_width: usize, sample_rate_hz: f64, core: usize) -> Self {
        let margin = 3 * half_width + 1;
        Self {
            half_width,
            sample_rate_hz,
            step: 1,
            window: crate::stream::OverlapBuffer::new(core.max(4 * margin), margin),
            prefix: Vec::new(),
            once: Vec::new(),
            twice: Vec::new(),
        }
    }

    /// The same stream giving the values of every `step`-th sample only (from the first; see
    /// [`ShaftAngle::decimated`]): the smoothing and speed are still those of the full-rate
    /// record, read at the picked samples. A step of 0 counts as 1.
    pub fn with_step(mut self, step: usize) -> Self {
        self.step = step.max(1);
        self
    }

    /// Takes the next unwrapped angles and appends every (smoothed angle °, speed °/s) that is
    /// now final to `out` (of every `step`-th sample, [`SmoothedAngleStream::with_step`]).
    pub fn push(&mut self, unwrapped_deg: &[f64], out: &mut Vec<(f64, f64)>) {
        self.window.push(unwrapped_deg);
        self.drain(false, out);
    }

    /// Ends the stream and appends the remaining values to `out`.
    pub fn finish(&mut self, out: &mut Vec<(f64, f64)>) {
        self.drain(true, out);
    }

    fn drain(&mut self, eof: bool, out: &mut Vec<(f64, f64)>) {
        let h = self.half_width;
        while let Some(w) = self.window.next_window(eof) {
            let x = self.window.slice(&w);
            centred_moving_average_into(x, h, &mut self.prefix, &mut self.once);
            centred_moving_average_into(&self.once, h, &mut self.prefix, &mut self.twice);
            let smoothed = &self.twice;
            // The speed of the core only, as `centred_speed` computes it over the window.
            let (n, d, fs) = (smoothed.len(), h.max(1), self.sample_rate_hz);
            // The core's first picked sample: the first whose stream index is a multiple of
            // the step.
            let first = w.start + w.core_offset;
            let skip = (self.step - first % self.step) % self.step;
            let core = w.core_offset + skip.min(w.core_len)..w.core_offset + w.core_len;
            out.extend(core.step_by(self.step).map(|i| {
                let a = i.saturating_sub(d);
                let b = (i + d).min(n - 1);
                let speed = if b == a {
                    0.0
                } else {
                    (smoothed[b] - smoothed[a]) * fs / (b - a) as f64
                };
                (smoothed[i], speed)
            }));
            self.window.consume(&w);
        }
    }
}

/// Half-width in samples of each moving-average pass: half the smoothing window, at most a
/// quarter of a record of `len` samples.
pub fn smoothing_half_width(cfg: &AngleConfig, sample_rate_hz: f64, len: usize) -> usize {
    ((cfg.smoothing_s * sample_rate_hz / 2.0).round() as usize).min(len / 4)
}

/// Speed by centred difference over ± `d` samples, °/s; the difference shrinks to one side at
/// the ends of the slice.
pub fn centred_speed(smoothed_deg: &[f64], sample_rate_hz: f64, d: usize) -> Vec<f64> {
    let n = smoothed_deg.len();
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(d);
            let b = (i + d).min(n - 1);
            if b == a {
                0.0
            } else {
                (smoothed_deg[b] - smoothed_deg[a]) * sample_rate_hz / (b - a) as f64
            }
        })
        .collect()
}

/// The direction of a sample moving at `speed_deg_s`, for a dwell threshold in °/s.
#[inline]
pub fn classify(speed_deg_s: f64, threshold_deg_s: f64) -> Direction {
    if speed_deg_s.abs() <= threshold_deg_s {
        Direction::Dwell
    } else if speed_deg_s > 0.0 {
        Direction::Forward
    } else {
        Direction::Reverse
    }
}

/// Splits the recording into passes: a change of direction starts one; a dwell does not.
fn find_passes(direction: &[Direction], angle: &[f64]) -> Vec<Pass> {
    let mut tracker = PassTracker::new();
    let mut passes = Vec::new();
    for (i, (&d, &a)) in direction.iter().zip(angle).enumerate() {
        if let (_, Some(done)) = tracker.push(i, d, a) {
            passes.push(done);
        }
    }
    passes.extend(tracker.finish());
    passes
}

/// Pass segmentation one sample at a time, as [`process`] does it for a whole record: a pass
/// is a run of samples in one direction, and a dwell between two runs in the same direction
/// does not split it. Memory is constant: only the open pass is kept.
#[derive(Debug, Clone, Default)]
pub struct PassTracker {
    open: Option<Pass>,
    count: usize,
}

impl PassTracker {
    /// A tracker with no pass open.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes sample `index` (indices must increase) with its direction and smoothed angle.
    /// Returns the 0-based number of the pass the sample belongs to (none for a dwell
    /// sample), and the previous pass when this sample closed it.
    #[inline]
    pub fn push(
        &mut self,
        index: usize,
        direction: Direction,
        angle_deg: f64,
    ) -> (Option<usize>, Option<Pass>) {
        if direction == Direction::Dwell {
            return (None, None);
        }
        if let Some(p) = self.open.as_mut() {
            if p.direction == direction {
                p.end = index + 1;
                p.end_deg = angle_deg;
                return (Some(self.count - 1), None);
            }
        }
        let done = self.open.replace(Pass {
            start: index,
            end: index + 1,
            direction,
            start_deg: angle_deg,
            end_deg: angle_deg,
        });
        self.count += 1;
        (Some(self.count - 1), done)
    }

    /// Closes the open pass, if any.
    pub fn finish(&mut self) -> Option<Pass> {
        self.open.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_volts_and_radians() {
        let cal = AngleCalibration {
            unit: AngleUnit::Volts,
            deg_per_volt: Some(36.0),
            offset_deg: -170.0,
        };
        assert_eq!(cal.apply(&[0.0, 5.0]).unwrap(), vec![-170.0, 10.0]);
        let cal = AngleCalibration {
            unit: AngleUnit::Radians,
            deg_per_volt: None,
            offset_deg: 10.0,
        };
        let d = cal.apply(&[std::f64::consts::PI]).unwrap();
        assert!((d[0] - 190.0).abs() < 1e-12);
        let cal = AngleCalibration {
            unit: AngleUnit::Volts,
            ..AngleCalibration::default()
        };
        assert!(matches!(
            cal.apply(&[1.0]),
            Err(DiagnoseError::Setting {
                name: "deg-per-volt",
                ..
            })
        ));
    }

    #[test]
    fn unwrap_of_wrapped_encoder_recovers_the_ramp() {
        // Three turns forward then one back, sampled coarsely, wrapped to [0, 360) and to
        // (-180, 180].
        let truth: Vec<f64> = (0..2000)
            .map(|i| {
                let t = i as f64;
                if t < 1500.0 {
                    t * 0.73
                } else {
                    1500.0 * 0.73 - (t - 1500.0) * 0.73
                }
            })
            .collect();
        for wrap in [
            |a: f64| a.rem_euclid(360.0),
            |a: f64| {
                let w = a.rem_euclid(360.0);
                if w > 180.0 {
                    w - 360.0
                } else {
                    w
                }
            },
        ] {
            let wrapped: Vec<f64> = truth.iter().map(|&a| wrap(a)).collect();
            let (u, wraps) = unwrap_deg(&wrapped);
            assert!(wraps >= 3);
            let off = u[0] - truth[0];
            for (a, b) in u.iter().zip(&truth) {
                assert!((a - off - b).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn smoothing_does_not_shift_a_ramp() {
        let x: Vec<f64> = (0..1000).map(|i| 0.3 * i as f64 - 40.0).collect();
        let y = centred_moving_average(&centred_moving_average(&x, 25), 25);
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn moving_average_matches_brute_force() {
        let x: Vec<f64> = (0..300)
            .map(|i| ((i * 37 % 101) as f64).sin() * 3.0)
            .collect();
        for (n, h) in [
            (300, 7),
            (15, 7),
            (14, 7),
            (10, 7),
            (3, 5),
            (300, 1),
            (300, 149),
        ] {
            let x = &x[..n];
            let fast = centred_moving_average(x, h);
            assert_eq!(fast.len(), n);
            for i in 0..n {
                let k = h.min(i).min(n - 1 - i);
                let slow: f64 = x[i - k..=i + k].iter().sum::<f64>() / (2 * k + 1) as f64;
                assert!((fast[i] - slow).abs() < 1e-10, "n {n} h {h} i {i}");
            }
        }
    }

    #[test]
    fn trapezoid_directions_dwell_and_passes() {
        // 6°/s forward for 2 s, dwell 1 s, back for 2 s, at 1 kHz, with a little noise.
        let fs = 1000.0;
        let mut a = Vec::new();
        let mut theta = 0.0;
        for i in 0..5000 {
            let t = i as f64 / fs;
            let w = if t < 2.0 {
                6.0
            } else if t < 3.0 {
                0.0
            } else {
                -6.0
            };
            theta += w / fs;
            a.push(theta + 0.01 * ((i * 7919 % 1000) as f64 / 1000.0 - 0.5));
        }
        let s = process(&a, fs, &AngleConfig::default()).unwrap();
        assert_eq!(s.passes.len(), 2);
        assert_eq!(s.passes[0].direction, Direction::Forward);
        assert_eq!(s.passes[1].direction, Direction::Reverse);
        assert_eq!(s.direction[1000], Direction::Forward);
        assert_eq!(s.direction[2500], Direction::Dwell);
        assert_eq!(s.direction[4000], Direction::Reverse);
        assert!((s.speed_deg_s[1000] - 6.0).abs() < 0.05);
        assert!(
            (s.dwell_fraction - 0.2).abs() < 0.02,
            "{}",
            s.dwell_fraction
        );
    }

    #[test]
    fn still_shaft_is_reported() {
        let a = vec![12.0; 1000];
        assert!(matches!(
            process(&a, 1000.0, &AngleConfig::default()),
            Err(DiagnoseError::ShaftStill { .. })
        ));
    }

    /// The windowed smoothing and speed against [`process`] on a wrapped, noisy oscillation,
    /// unwrapped sample by sample with [`Unwrapper`]: equal to 1e-9° and 1e-6 °/s.
    #[test]
    fn smoothed_angle_stream_matches_process() {
        let fs = 2000.0;
        let raw: Vec<f64> = (0..50_000)
            .map(|i| {
                let t = i as f64 / fs;
                (400.0 * (t * 0.3).sin() + 0.02 * ((i * 7919 % 1000) as f64 / 1000.0 - 0.5))
                    .rem_euclid(360.0)
            })
            .collect();
        let cfg = AngleConfig::default();
        let whole = process(&raw, fs, &cfg).unwrap();
        let mut u = Unwrapper::default();
        let h = whole.smoothing_half_width;
        let mut s = SmoothedAngleStream::new(h, fs, 500);
        let mut out = Vec::new();
        for piece in raw.chunks(3001) {
            let un: Vec<f64> = piece.iter().map(|&a| u.next(a)).collect();
            s.push(&un, &mut out);
        }
        s.finish(&mut out);
        assert_eq!(u.wraps(), whole.wraps);
        assert_eq!(out.len(), raw.len());
        for (i, (a, v)) in out.iter().enumerate() {
            assert!((a - whole.angle_deg[i]).abs() < 1e-9, "angle at {i}");
            assert!((v - whole.speed_deg_s[i]).abs() < 1e-6, "speed at {i}");
        }
    }

    /// The picked samples (every `step`-th) of the smoothed stream are those of the full
    /// stream, and [`ShaftAngle::decimated`] picks the same values and finds the passes the
    /// picked directions make, which a [`PassTracker`] fed the picked samples finds too.
    #[test]
    fn picked_samples_are_the_full_streams_every_nth() {
        let fs = 2000.0;
        let raw: Vec<f64> = (0..40_001)
            .map(|i| 300.0 * (i as f64 / fs * 0.4).sin() + 0.01 * ((i * 7919 % 1000) as f64))
            .collect();
        let whole = process(&raw, fs, &AngleConfig::default()).unwrap();
        let h = whole.smoothing_half_width;
        for step in [1, 3, 8] {
            let mut s = SmoothedAngleStream::new(h, fs, 500).with_step(step);
            let mut out = Vec::new();
            for piece in raw.chunks(2999) {
                s.push(piece, &mut out);
            }
            s.finish(&mut out);
            let picked = whole.decimated(step);
            assert_eq!(out.len(), raw.len().div_ceil(step), "step {step}");
            assert_eq!(picked.angle_deg.len(), out.len());
            for (j, (a, v)) in out.iter().enumerate() {
                assert!(
                    (a - picked.angle_deg[j]).abs() < 1e-9,
                    "step {step} angle at {j}"
                );
                assert!(
                    (v - picked.speed_deg_s[j]).abs() < 1e-6,
                    "step {step} speed at {j}"
                );
                assert_eq!(picked.direction[j], whole.direction[j * step]);
            }
            let mut tracker = PassTracker::new();
            let mut passes = Vec::new();
            for (j, (&d, &a)) in picked.direction.iter().zip(&picked.angle_deg).enumerate() {
                passes.extend(tracker.push(j, d, a).1);
            }
            passes.extend(tracker.finish());
            assert_eq!(passes, picked.passes, "step {step}");
            assert!(
                picked.passes.len() >= 3,
                "step {step}: {}",
                picked.passes.len()
            );
            let dwell = picked
                .direction
                .iter()
                .filter(|&&d| d == Direction::Dwell)
                .count();
            assert_eq!(picked.dwell_fraction, dwell as f64 / out.len() as f64);
        }
    }

    /// A slow trapezoid (3.84 °/s, 60° strokes, 3 s dwells) at 20 kHz: forward, back, forward.
    fn slow_strokes(noise_deg: f64, seed: u64) -> (Vec<f64>, f64) {
        let fs = 20_000.0;
        let speed = 3.84;
        let stroke_s = 60.0 / speed;
        let mut rng = crate::testutil::uniform_lcg(seed);
        let mut gauss = move || {
            // Box–Muller.
            let (u, v) = (rng(), rng());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let mut theta = 0.0;
        let mut out = Vec::new();
        let segments = [speed, 0.0, -speed, 0.0, speed];
        let lengths = [stroke_s, 3.0, stroke_s, 3.0, stroke_s];
        for (&w, &len) in segments.iter().zip(&lengths) {
            for _ in 0..(len * fs) as usize {
                theta += w / fs;
                out.push(theta + noise_deg * gauss());
            }
        }
        (out, fs)
    }

    /// A potentiometer with 0.25° of white noise per sample at a slow speed: with the fixed
    /// 10 ms smoothing the speed noise (about 1 °/s) dwarfs the dwell threshold (0.19 °/s) and
    /// the direction flips every few milliseconds; the noise-aware smoothing finds the three
    /// strokes.
    #[test]
    fn a_noisy_potentiometer_at_a_slow_speed_gives_its_strokes() {
        let (raw, fs) = slow_strokes(0.25, 7);
        let sigma = angle_noise_deg(&raw);
        assert!((sigma - 0.25).abs() < 0.01, "noise estimate {sigma}");
        let s = process(&raw, fs, &AngleConfig::default()).unwrap();
        // Where the record starts and ends the smoothing window shrinks, and the noise may make
        // a sliver of a pass there (under 1°, inside the diagnosis's end guards); between
        // them, the strokes.
        let (strokes, slivers): (Vec<Pass>, Vec<Pass>) = s
            .passes
            .iter()
            .partition(|p| (p.end_deg - p.start_deg).abs() > 1.0);
        assert!(slivers.len() <= 2, "{slivers:?}");
        for p in &slivers {
            assert!(p.start < 1000 || p.end + 1000 > raw.len(), "{p:?}");
        }
        assert_eq!(strokes.len(), 3, "{strokes:?}");
        let dirs: Vec<Direction> = strokes.iter().map(|p| p.direction).collect();
        assert_eq!(
            dirs,
            [Direction::Forward, Direction::Reverse, Direction::Forward]
        );
        for p in &strokes {
            assert!(
                ((p.end_deg - p.start_deg).abs() - 60.0).abs() < 1.0,
                "{p:?}"
            );
        }
        assert!(s.smoothing_half_width > 1000, "{}", s.smoothing_half_width);
        // The fixed smoothing alone: the failure this guards against.
        let h = smoothing_half_width(&AngleConfig::default(), fs, raw.len());
        let smoothed = centred_moving_average(&centred_moving_average(&unwrap_deg(&raw).0, h), h);
        let speed = centred_speed(&smoothed, fs, h);
        let flips = speed
            .windows(2)
            .filter(|w| (w[0] > 0.19) != (w[1] > 0.19))
            .count();
        assert!(flips > 100, "{flips}");
    }

    /// A clean angle keeps the configured smoothing; so does a quantised encoder, whose second
    /// differences are mostly zero.
    #[test]
    fn clean_and_quantised_angles_keep_the_configured_smoothing() {
        let (raw, fs) = slow_strokes(0.0, 1);
        let base = smoothing_half_width(&AngleConfig::default(), fs, raw.len());
        assert_eq!(
            process(&raw, fs, &AngleConfig::default())
                .unwrap()
                .smoothing_half_width,
            base
        );
        let q = 360.0 / 4096.0;
        let counts: Vec<f64> = raw.iter().map(|a| (a / q).round() * q).collect();
        assert_eq!(angle_noise_deg(&counts), 0.0);
        let s = process(&counts, fs, &AngleConfig::default()).unwrap();
        assert_eq!(s.smoothing_half_width, base);
        assert_eq!(s.passes.len(), 3);
    }

    /// A stop between two runs in one direction does not split the pass: the shaft carries on
    /// over new bands.
    #[test]
    fn a_stop_in_one_direction_does_not_split_the_pass() {
        let mut t = PassTracker::new();
        let mut closed = Vec::new();
        let mut push = |i: usize, d: Direction| {
            let (_, done) = t.push(i, d, i as f64);
            closed.extend(done);
        };
        for i in 0..100 {
            push(i, Direction::Forward);
        }
        for i in 100..50_000 {
            push(i, Direction::Dwell);
        }
        for i in 50_000..50_100 {
            push(i, Direction::Forward);
        }
        for i in 50_100..50_200 {
            push(i, Direction::Reverse);
        }
        assert_eq!(closed.len(), 1);
        assert_eq!((closed[0].start, closed[0].end), (0, 50_100));
        let open = t.finish().unwrap();
        assert_eq!((open.start, open.direction), (50_100, Direction::Reverse));
    }
}
