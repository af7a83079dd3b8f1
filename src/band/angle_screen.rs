//! The angle screen: which frequency bands make the shaft-angle histogram peaky.
//!
//! The kurtogram ([`super::spectral_kurtosis`]) scores a band by how impulsive its signal is
//! over the whole record. A slow shaft gives few hits (a 40 s record at 5 RPM with an outer-race
//! spall can hold eight), which fill well under 0.1 % of the STFT frames; their excess fourth
//! moment is then within the estimate's noise, and the screen misses a resonance that the
//! angle histogram, which gathers the hits by shaft angle, sees at z ≈ 17 (dev case 1288). The
//! angle screen asks the histogram's own question of every band, cheaply, from one STFT:
//!
//! 1. **STFT.** Periodic Hann frames ([`super::hann`]) of `W` samples (512, halved until a frame spans at most half an
//!    angle band at the median speed, down to 32), hop `W/2`; a frame belongs to the pass, the
//!    direction and the angle band of its centre sample, and dwell frames are skipped.
//! 2. **Whitening.** Each bin's power is divided by its mean over the moving frames, so every
//!    frequency has unit noise power whatever the spectrum's colour.
//! 3. **Candidates.** Log-spaced bands of [`WIDTHS`] (6, 12 and 24 % of their centre, centres
//!    a third of a width apart) between the search's edges, at least `min_width_hz` wide (see
//!    the module docs of [`super`] on narrow bands). A candidate's frame value is the mean
//!    whitened power of its bins (a prefix sum over the bins makes it one subtraction).
//! 4. **Pass-peak histogram.** Per pass and angle band, the largest frame value; per angle
//!    band, the mean over its passes with the strongest left out where three or more passes
//!    cover it, so that one spurious impulse does not make a band look good (the same idea as
//!    [`crate::peaks`]' strongest-pass-out check).
//! 5. **Score.** The largest robust z over the angle bands, (v − median) / (1.4826 · MAD).
//!
//! The [`TOP`] best candidates that overlap no better one by more than an intersection-over-union
//! of 0.5 join the re-scored set of [`super::select_band`], which runs the real pipeline on them
//! and applies the multiple-testing correction; the screen itself only ranks.
//!
//! Hand-written: the statistic is specific to this pipeline (no crate computes angle-domain
//! pass-peak histograms); the FFT is `realfft`'s.

use realfft::RealFftPlanner;

use crate::angle::{Direction, ShaftAngle};

/// Relative widths of the screened bands (fractions of the centre frequency).
pub(super) const WIDTHS: [f64; 3] = [0.06, 0.12, 0.24];
/// Candidates the screen passes on.
pub(super) const TOP: usize = 3;
/// Largest STFT window, samples.
const MAX_WINDOW: usize = 512;
/// Smallest STFT window, samples.
const MIN_WINDOW: usize = 32;
/// The screen is skipped when candidates × angle bands exceed this (a one-way record of many
/// revolutions, where the kurtogram sees the many hits anyway): its memory is 14 bytes a cell.
const MAX_CELLS: usize = 1 << 22;

/// One screened band and its score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ScreenedBand {
    pub lo_hz: f64,
    pub hi_hz: f64,
    /// Largest robust z of its pass-peak angle histogram.
    pub z: f64,
}

/// The screen's window for a shaft at `median_speed_deg_s`: the largest power of two up to
/// [`MAX_WINDOW`] whose frame spans at most half an angle band.
fn window_for(sample_rate_hz: f64, median_speed_deg_s: f64, bin_width_deg: f64) -> usize {
    let mut w = MAX_WINDOW;
    if median_speed_deg_s > 0.0 {
        let max_samples = 0.5 * bin_width_deg / median_speed_deg_s * sample_rate_hz;
        while w > MIN_WINDOW && w as f64 > max_samples {
            w /= 2;
        }
    }
    w
}

/// The candidate bands `[lo, hi]` between `lo_hz` and `hi_hz`, at least `min_width_hz` wide.
fn candidate_bands(lo_hz: f64, hi_hz: f64, min_width_hz: f64) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    if !(lo_hz > 0.0 && hi_hz > lo_hz) {
        return out;
    }
    for rel in WIDTHS {
        let step = 1.0 + rel / 3.0;
        let mut centre = lo_hz / (1.0 - rel / 2.0);
        while centre * (1.0 + rel / 2.0) <= hi_hz {
            let band = [centre * (1.0 - rel / 2.0), centre * (1.0 + rel / 2.0)];
            if band[1] - band[0] >= min_width_hz {
                out.push(band);
            }
            centre *= step;
        }
    }
    out
}

/// Median of `v` (reordered); 0 for an empty slice.
pub(super) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
}

/// The robust z of the largest of `values`, (top − median) / (1.4826 · MAD); `None` when the
/// MAD is 0. `values` is reordered; `dev` is scratch.
fn top_robust_z(values: &mut [f64], dev: &mut Vec<f64>) -> Option<f64> {
    let top = values.iter().cloned().fold(f64::MIN, f64::max);
    let med = median(values);
    dev.clear();
    dev.extend(values.iter().map(|v| (v - med).abs()));
    let scale = 1.4826 * median(dev);
    (scale > 0.0).then(|| (top - med) / scale)
}

/// Screens every candidate band (see the module docs) and returns them with their scores,
/// best first. Empty when the record is too short for a window, no shaft sample moves, or the
/// shaft's record does not match the signal's.
pub(super) fn screen(
    accel: &[f64],
    sample_rate_hz: f64,
    shaft: &ShaftAngle,
    bin_width_deg: f64,
    band_hz: [f64; 2],
    min_width_hz: f64,
    median_speed_deg_s: f64,
) -> Vec<ScreenedBand> {
    let n = accel.len();
    if shaft.angle_deg.len() != n
        || shaft.direction.len() != n
        || bin_width_deg.is_nan()
        || bin_width_deg <= 0.0
    {
        return Vec::new();
    }
    let window = window_for(sample_rate_hz, median_speed_deg_s, bin_width_deg);
    if n < 4 * window {
        return Vec::new();
    }
    let hop = window / 2;
    let bin_hz = sample_rate_hz / window as f64;
    let bands: Vec<[f64; 2]> = candidate_bands(band_hz[0], band_hz[1], min_width_hz)
        .into_iter()
        // Whole bins: a band of no bin has nothing to score.
        .filter(|b| (b[0] / bin_hz).ceil() <= (b[1] / bin_hz).floor())
        .collect();
    if bands.is_empty() {
        return Vec::new();
    }
    let bins = window / 2 + 1;
    let ranges: Vec<(usize, usize)> = bands
        .iter()
        .map(|b| {
            let first = ((b[0] / bin_hz).ceil() as usize).min(bins - 1);
            let last = ((b[1] / bin_hz).floor() as usize).min(bins - 1);
            (first, last + 1)
        })
        .collect();

    // The frames, pass by pass: their start and angle band.
    let lowest = shaft
        .angle_deg
        .iter()
        .zip(&shaft.direction)
        .filter(|(_, &d)| d != Direction::Dwell)
        .map(|(&a, _)| a)
        .fold(f64::INFINITY, f64::min);
    if !lowest.is_finite() {
        return Vec::new();
    }
    let origin = (lowest / bin_width_deg).floor();
    let mut frames: Vec<Vec<(usize, usize)>> = Vec::with_capacity(shaft.passes.len());
    let mut angle_bands = 0usize;
    for pass in &shaft.passes {
        let mut list = Vec::new();
        let mut start = pass.start.saturating_sub(window / 2).div_ceil(hop) * hop;
        while start + window <= n {
            let centre = start + window / 2;
            if centre >= pass.end {
                break;
            }
            if centre >= pass.start && shaft.direction[centre] != Direction::Dwell {
                let band = (shaft.angle_deg[centre] / bin_width_deg).floor() - origin;
                if band.is_finite() && band >= 0.0 {
                    angle_bands = angle_bands.max(band as usize + 1);
                    list.push((start, band as usize));
                }
            }
            start += hop;
        }
        frames.push(list);
    }
    let total: usize = frames.iter().map(Vec::len).sum();
    if total < 16 || angle_bands < 7 || bands.len().saturating_mul(angle_bands) > MAX_CELLS {
        return Vec::new();
    }

    let w = super::hann(window);
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(window);
    let mut input = fft.make_input_vec();
    let mut output = fft.make_output_vec();
    let mut scratch = fft.make_scratch_vec();
    let mut spectrum = |start: usize, power: &mut [f64]| -> bool {
        for ((o, &v), &wv) in input.iter_mut().zip(&accel[start..start + window]).zip(&w) {
            *o = v * wv;
        }
        if fft
            .process_with_scratch(&mut input, &mut output, &mut scratch)
            .is_err()
        {
            return false;
        }
        for (p, c) in power.iter_mut().zip(&output) {
            *p = c.norm_sqr();
        }
        true
    };

    // First pass over the frames: each bin's mean power (the whitening). The spectra are
    // computed again in the second pass rather than kept: storing them would cost frames ×
    // bins values, growing with the record, for FFTs that take a few per cent of the screen.
    let mut power = vec![0.0f64; bins];
    let mut mean = vec![0.0f64; bins];
    for &(start, _) in frames.iter().flatten() {
        if !spectrum(start, &mut power) {
            return Vec::new();
        }
        for (m, p) in mean.iter_mut().zip(&power) {
            *m += p;
        }
    }
    let inv_mean: Vec<f64> = mean
        .iter()
        .map(|&m| if m > 0.0 { total as f64 / m } else { 0.0 })
        .collect();

    // Second pass: per candidate and angle band, the pass's largest frame value, folded into
    // the sum, count and largest over the passes when the pass ends.
    let cells = bands.len() * angle_bands;
    let mut current = vec![f32::NEG_INFINITY; cells];
    let mut sum = vec![0.0f32; cells];
    let mut count = vec![0u16; cells];
    let mut strongest = vec![f32::NEG_INFINITY; cells];
    let mut prefix = vec![0.0f64; bins + 1];
    for list in &frames {
        for &(start, band) in list {
            if !spectrum(start, &mut power) {
                return Vec::new();
            }
            for k in 0..bins {
                prefix[k + 1] = prefix[k] + power[k] * inv_mean[k];
            }
            for (c, &(a, b)) in ranges.iter().enumerate() {
                let v = ((prefix[b] - prefix[a]) / (b - a) as f64) as f32;
                let slot = &mut current[c * angle_bands + band];
                if v > *slot {
                    *slot = v;
                }
            }
        }
        for i in 0..cells {
            let v = current[i];
            if v.is_finite() {
                sum[i] += v;
                count[i] = count[i].saturating_add(1);
                strongest[i] = strongest[i].max(v);
                current[i] = f32::NEG_INFINITY;
            }
        }
    }

    let mut out: Vec<ScreenedBand> = Vec::with_capacity(bands.len());
    let mut values: Vec<f64> = Vec::with_capacity(angle_bands);
    let mut dev: Vec<f64> = Vec::with_capacity(angle_bands);
    for (c, band) in bands.iter().enumerate() {
        values.clear();
        for i in c * angle_bands..(c + 1) * angle_bands {
            let (s, k) = (f64::from(sum[i]), count[i]);
            match k {
                0 => {}
                1 | 2 => values.push(s / f64::from(k)),
                _ => values.push((s - f64::from(strongest[i])) / f64::from(k - 1)),
            }
        }
        if values.len() < 7 {
            continue;
        }
        if let Some(z) = top_robust_z(&mut values, &mut dev) {
            out.push(ScreenedBand {
                lo_hz: band[0],
                hi_hz: band[1],
                z,
            });
        }
    }
    out.sort_by(|a, b| b.z.total_cmp(&a.z));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{self, MotionProfile, SynthConfig};
    use crate::FaultKind;
    use std::collections::BTreeMap;

    /// Slow reference of [`screen`]: every candidate's frame value summed bin by bin, every
    /// (pass, angle band) cell's frame values kept, the statistic taken from them directly.
    fn screen_direct(
        accel: &[f64],
        fs: f64,
        shaft: &ShaftAngle,
        band_hz: [f64; 2],
        min_width_hz: f64,
        speed: f64,
    ) -> Vec<ScreenedBand> {
        let window = window_for(fs, speed, 1.0);
        let hop = window / 2;
        let bin_hz = fs / window as f64;
        let bins = window / 2 + 1;
        let lowest = (0..accel.len())
            .filter(|&i| shaft.direction[i] != Direction::Dwell)
            .map(|i| shaft.angle_deg[i])
            .fold(f64::INFINITY, f64::min);
        // Frames: (pass, angle band, power spectrum).
        let mut frames = Vec::new();
        for (p, pass) in shaft.passes.iter().enumerate() {
            for start in (0..accel.len()).step_by(hop) {
                let centre = start + window / 2;
                if start + window > accel.len()
                    || centre < pass.start
                    || centre >= pass.end
                    || shaft.direction[centre] == Direction::Dwell
                {
                    continue;
                }
                let band = (shaft.angle_deg[centre].floor() - lowest.floor()) as usize;
                let mut planner = RealFftPlanner::<f64>::new();
                let fft = planner.plan_fft_forward(window);
                let w = crate::band::hann(window);
                let mut input: Vec<f64> = (0..window).map(|i| accel[start + i] * w[i]).collect();
                let mut output = fft.make_output_vec();
                fft.process(&mut input, &mut output).unwrap();
                let power: Vec<f64> = output.iter().map(|c| c.norm_sqr()).collect();
                frames.push((p, band, power));
            }
        }
        let mean: Vec<f64> = (0..bins)
            .map(|k| frames.iter().map(|f| f.2[k]).sum::<f64>() / frames.len() as f64)
            .collect();
        let mut out = Vec::new();
        for band in candidate_bands(band_hz[0], band_hz[1], min_width_hz) {
            let ks: Vec<usize> = (0..bins)
                .filter(|&k| {
                    let f = k as f64 * bin_hz;
                    f >= band[0] - 1e-9 && f <= band[1] + 1e-9
                })
                .collect();
            if ks.is_empty() {
                continue;
            }
            let mut cells: BTreeMap<(usize, usize), f64> = BTreeMap::new();
            for (p, b, power) in &frames {
                let v = ks.iter().map(|&k| power[k] / mean[k]).sum::<f64>() / ks.len() as f64;
                let e = cells.entry((*b, *p)).or_insert(f64::MIN);
                *e = e.max(v);
            }
            let mut by_band: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
            for ((b, _), v) in cells {
                by_band.entry(b).or_default().push(v);
            }
            let mut values: Vec<f64> = by_band
                .into_values()
                .map(|mut v| {
                    v.sort_by(f64::total_cmp);
                    if v.len() >= 3 {
                        v.pop();
                    }
                    v.iter().sum::<f64>() / v.len() as f64
                })
                .collect();
            if values.len() < 7 {
                continue;
            }
            if let Some(z) = top_robust_z(&mut values, &mut Vec::new()) {
                out.push(ScreenedBand {
                    lo_hz: band[0],
                    hi_hz: band[1],
                    z,
                });
            }
        }
        out.sort_by(|a, b| b.z.total_cmp(&a.z));
        out
    }

    /// A slow oscillation with a few weak outer-race hits at 5.5 kHz (dev case 1288's kind).
    fn sparse_hits(seed: u64) -> (synth::SynthOutput, ShaftAngle) {
        let cfg = SynthConfig {
            fault: Some(FaultKind::OuterRace),
            fault_width_deg: 1.5,
            profile: MotionProfile::Trapezoidal {
                speed_rpm: 4.0,
                stroke_s: 6.0,
                dwell_s: 2.0,
                ramp_s: 0.0,
            },
            duration_s: 32.0,
            sample_rate_hz: 25_600.0,
            resonance_hz: 5_500.0,
            damping_ratio: 0.027,
            snr: 2.0,
            seed,
            ..SynthConfig::default()
        };
        let out = synth::generate(&cfg).unwrap();
        let shaft = crate::testutil::shaft_of(&out.recording);
        (out, shaft)
    }

    #[test]
    fn screen_matches_the_direct_reference() {
        let (out, shaft) = sparse_hits(3);
        let rec = &out.recording;
        let speed = 24.0;
        let band = [500.0, 0.45 * rec.sample_rate_hz];
        let fast = screen(
            &rec.accel,
            rec.sample_rate_hz,
            &shaft,
            1.0,
            band,
            300.0,
            speed,
        );
        let slow = screen_direct(&rec.accel, rec.sample_rate_hz, &shaft, band, 300.0, speed);
        assert_eq!(fast.len(), slow.len());
        assert!(fast.len() > 50, "{}", fast.len());
        for s in &slow {
            let f = fast
                .iter()
                .find(|f| f.lo_hz == s.lo_hz && f.hi_hz == s.hi_hz)
                .expect("same candidates");
            // f32 cells: agreement to about 1e-6 of the values, so 1e-4 of z.
            assert!((f.z - s.z).abs() < 1e-4 * (1.0 + s.z.abs()), "{f:?} {s:?}");
        }
    }

    #[test]
    fn a_few_weak_hits_put_the_resonance_on_top() {
        for seed in [1, 2, 4] {
            let (out, shaft) = sparse_hits(seed);
            let rec = &out.recording;
            assert!(out.impacts.len() < 40, "{}", out.impacts.len());
            let ranked = screen(
                &rec.accel,
                rec.sample_rate_hz,
                &shaft,
                1.0,
                [500.0, 0.45 * rec.sample_rate_hz],
                300.0,
                24.0,
            );
            // The selection re-scores the top few: one of them holds the resonance.
            assert!(
                ranked[..TOP]
                    .iter()
                    .any(|b| b.lo_hz < 5_500.0 && 5_500.0 < b.hi_hz),
                "seed {seed}: {:?}",
                &ranked[..TOP]
            );
        }
    }

    #[test]
    fn no_moving_shaft_or_a_short_record_gives_nothing() {
        let (out, mut shaft) = sparse_hits(1);
        let rec = &out.recording;
        let band = [500.0, 10_000.0];
        assert!(screen(&rec.accel[..100], 25_600.0, &shaft, 1.0, band, 300.0, 24.0).is_empty());
        for d in &mut shaft.direction {
            *d = Direction::Dwell;
        }
        assert!(screen(&rec.accel, 25_600.0, &shaft, 1.0, band, 300.0, 24.0).is_empty());
    }

    #[test]
    fn bands_are_log_spaced_within_the_edges_and_wide_enough() {
        let bands = candidate_bands(500.0, 22_500.0, 300.0);
        assert!(!bands.is_empty());
        for b in &bands {
            assert!(b[0] >= 500.0 - 1e-9 && b[1] <= 22_500.0 + 1e-9, "{b:?}");
            assert!(b[1] - b[0] >= 300.0);
        }
        // Every frequency of the range lies in some 24 % band.
        for f in [2_000.0, 5_000.0, 20_000.0] {
            assert!(bands.iter().any(|b| b[0] <= f && f <= b[1]), "{f}");
        }
    }

    #[test]
    fn the_window_spans_at_most_half_an_angle_band() {
        // 6 °/s at 50 kHz: half a 1° band is 4167 samples, so the largest window.
        assert_eq!(window_for(50_000.0, 6.0, 1.0), MAX_WINDOW);
        // 360 °/s: 69 samples, so 64.
        assert_eq!(window_for(50_000.0, 360.0, 1.0), 64);
        assert_eq!(window_for(10_000.0, 3600.0, 1.0), MIN_WINDOW);
    }
}
