//! The hit spectrum: the band the detected hits themselves excite.
//!
//! The kurtogram and the angle screen look for the resonance before anything is known about
//! where the hits are. Once a re-scored band shows a peak group, the hits' shaft angles are
//! known, and so (pass by pass) are their times. Their spectrum then shows the resonance they
//! excite directly, and a band fitted to it lets in far less noise than the grid's cells, whose
//! fixed edges are often several times wider than a lightly damped mode (dev case 1067: a
//! 9.8 kHz mode with a 600 Hz half-power width, the best grid band 6.4–11.5 kHz; there the
//! second group at half the first's amplitude stays at z 1.8, and in a band of twice the
//! half-power width it reaches z 7.8).
//!
//! 1. **Hit times.** For every peak of every group of the best band, and every pass, the
//!    sample with the largest amplitude (in that band) within one angle band of the peak.
//! 2. **Spectra.** A periodic Hann window of `L` samples that puts each hit time a third of
//!    the way in (where the taper is 0.75; a hit at a window's start would be tapered away, and
//!    its ring decays after it): the mean power spectrum over the hits, `H(f)`. The reference
//!    `N(f)` is the median over the record's windows of the same length (consecutive, at most
//!    4096 spread evenly), over ln 2 (the mean of an exponential from its median), robust to
//!    the hits and to spurious impulses, which fill few windows.
//! 3. **Band.** The ratio `R(f) = H(f)/N(f)`, smoothed over three bins, is about 1 where the
//!    hits add nothing. Within the best band, its largest value `R*` over its median `R̃`
//!    marks the resonance; the band is the contiguous run of bins around it where `R − R̃`
//!    stays above half of `R* − R̃` (the half-power width of the excess), at least three bins.
//! 4. **Windows.** A window short enough to hold little noise besides the hit blurs the
//!    spectrum; a long one resolves a narrow mode but dilutes a short ring in noise. So three
//!    lengths are tried: the first has bins an eighth of the best band's width (at least 64
//!    samples), the others twice and four times as long. Each proposes its run.
//!
//! [`super::select_band`] re-scores every proposed band (at least the narrowest candidate
//! width) through the pipeline, with the multiple-testing correction counting [`WINDOWS`]
//! bands whether or not they are proposed; the histogram's evidence decides, as for every
//! other candidate.
//!
//! Hand-written: the statistic is specific to this pipeline; the FFT is `realfft`'s.

use realfft::RealFftPlanner;

use crate::angle::ShaftAngle;

/// The first window's bins are this many times finer than the band it refines.
const ZOOM: f64 = 8.0;
/// Window lengths tried: the first and its doublings.
pub(super) const WINDOWS: usize = 3;
/// Shortest and longest window, samples.
const MIN_WINDOW: usize = 64;
const MAX_WINDOW: usize = 4096;
/// Most windows in the noise reference.
const MAX_SEGMENTS: usize = 4096;
/// A band needs at least this many hit windows.
const MIN_HITS: usize = 2;

/// The hits' sample indices: for every angle in `peak_angles_deg` and every pass of `shaft`,
/// the picked sample (`amp` holds the amplitude at every `step`-th sample) with the largest
/// amplitude within `bin_width_deg` of it; sorted, without repeats.
pub(super) fn hit_times(
    shaft: &ShaftAngle,
    amp: &[f64],
    step: usize,
    peak_angles_deg: &[f64],
    bin_width_deg: f64,
) -> Vec<usize> {
    let step = step.max(1);
    let n = shaft.angle_deg.len();
    let mut hits: Vec<usize> = Vec::new();
    for &a in peak_angles_deg {
        for p in &shaft.passes {
            let first = p.start.div_ceil(step);
            let last = p.end.min(n).div_ceil(step).min(amp.len());
            let best = (first..last)
                .filter(|&i| (shaft.angle_deg[i * step] - a).abs() <= bin_width_deg)
                .max_by(|&i, &j| amp[i].total_cmp(&amp[j]));
            if let Some(i) = best {
                hits.push(i * step);
            }
        }
    }
    hits.sort_unstable();
    hits.dedup();
    hits
}

/// The resonance the hits at samples `hits` of `accel` excite: for each window length tried
/// (see the module docs), the `[lo_hz, hi_hz]` of the excess's half-power run within
/// `edges_hz`. Empty without enough hits, or where no bin shows an excess.
pub(super) fn resonance(
    accel: &[f64],
    sample_rate_hz: f64,
    hits: &[usize],
    edges_hz: [f64; 2],
) -> Vec<[f64; 2]> {
    let n = accel.len();
    if hits.iter().any(|&h| h >= n) || edges_hz[1] <= edges_hz[0] || edges_hz[0].is_nan() {
        return Vec::new();
    }
    // Windows whose bins resolve an eighth of the band, and two finer zooms.
    let first = ((ZOOM * sample_rate_hz / (edges_hz[1] - edges_hz[0]).max(1.0)) as usize)
        .next_power_of_two()
        .clamp(MIN_WINDOW, MAX_WINDOW);
    (0..WINDOWS)
        .map(|k| first << k)
        .filter(|&w| w <= MAX_WINDOW)
        .filter_map(|w| fit(accel, sample_rate_hz, hits, w, edges_hz))
        .collect()
}

/// The excess's half-power run from windows of `window` samples, or `None`.
fn fit(
    accel: &[f64],
    sample_rate_hz: f64,
    hits: &[usize],
    window: usize,
    edges_hz: [f64; 2],
) -> Option<[f64; 2]> {
    let n = accel.len();
    if n < 4 * window {
        return None;
    }
    let mut hits = hits.to_vec();
    hits.dedup_by(|a, b| a.abs_diff(*b) < window / 2);
    if hits.len() < MIN_HITS {
        return None;
    }
    // 2. Spectra.
    let taper = super::hann(window);
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(window);
    let mut input = fft.make_input_vec();
    let mut output = fft.make_output_vec();
    let bins = output.len();
    let mut power = |start: usize, out: &mut Vec<f64>| {
        for (k, x) in input.iter_mut().enumerate() {
            *x = accel[start + k] * taper[k];
        }
        out.clear();
        if fft.process(&mut input, &mut output).is_ok() {
            out.extend(output.iter().map(|c| c.norm_sqr()));
        }
    };
    let mut spectrum = Vec::with_capacity(bins);
    let mut hit_mean = vec![0.0; bins];
    let mut counted = 0usize;
    for &h in &hits {
        let start = h.saturating_sub(window / 3).min(n - window);
        power(start, &mut spectrum);
        if spectrum.len() == bins && spectrum.iter().all(|v| v.is_finite()) {
            for (m, v) in hit_mean.iter_mut().zip(&spectrum) {
                *m += v;
            }
            counted += 1;
        }
    }
    if counted < MIN_HITS {
        return None;
    }
    for m in &mut hit_mean {
        *m /= counted as f64;
    }
    // At most MAX_SEGMENTS windows, evenly spread (a long record needs no more for a median).
    let segments = n / window;
    let used = segments.min(MAX_SEGMENTS);
    let mut per_bin: Vec<Vec<f64>> = vec![Vec::with_capacity(used); bins];
    for s in 0..used {
        power(s * segments / used * window, &mut spectrum);
        if spectrum.len() == bins {
            for (b, v) in per_bin.iter_mut().zip(&spectrum) {
                b.push(*v);
            }
        }
    }
    let reference: Vec<f64> = per_bin
        .iter_mut()
        .map(|v| super::angle_screen::median(v) / std::f64::consts::LN_2)
        .collect();
    // 3. Band.
    let bin_hz = sample_rate_hz / window as f64;
    let ratio: Vec<f64> = hit_mean
        .iter()
        .zip(&reference)
        .map(|(&h, &r)| if r > 0.0 && h.is_finite() { h / r } else { 1.0 })
        .collect();
    let smooth: Vec<f64> = (0..bins)
        .map(|k| {
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(bins - 1);
            ratio[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64
        })
        .collect();
    let inside = |k: usize| {
        let f = k as f64 * bin_hz;
        f >= edges_hz[0] && f <= edges_hz[1]
    };
    let top = (0..bins)
        .filter(|&k| inside(k))
        .max_by(|&a, &b| smooth[a].total_cmp(&smooth[b]))?;
    let mut spread: Vec<f64> = (0..bins)
        .filter(|&k| inside(k))
        .map(|k| smooth[k])
        .collect();
    if spread.len() < 8 {
        return None;
    }
    let centre = super::angle_screen::median(&mut spread);
    let mut dev: Vec<f64> = spread.iter().map(|v| (v - centre).abs()).collect();
    // A ratio without spread (a noise-free record, or every window alike) shows no excess.
    let mad = 1.4826 * super::angle_screen::median(&mut dev);
    let excess = smooth[top] - centre;
    if !(excess > 0.0 && mad > 0.0) {
        return None;
    }
    let keep = |k: usize| inside(k) && smooth[k] - centre >= 0.5 * excess;
    let mut lo = top;
    while lo > 0 && keep(lo - 1) {
        lo -= 1;
    }
    let mut hi = top;
    while hi + 1 < bins && keep(hi + 1) {
        hi += 1;
    }
    let (lo, hi) = (lo.min(top.saturating_sub(1)), hi.max(top + 1).min(bins - 1));
    // Bin k covers about [k − ½, k + ½] bins.
    let f_lo = (lo as f64 - 0.5).max(0.0) * bin_hz;
    let f_hi = (hi as f64 + 0.5) * bin_hz;
    Some([f_lo, f_hi])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::amplitude::AmplitudeKind;
    use crate::filter::butterworth_bandpass;
    use crate::synth::{self, SynthConfig};
    use crate::FaultKind;

    /// A slow oscillating shaft with an outer-race spall whose hits ring a lightly damped
    /// mode (half-power width 2ζf = 240 Hz at 6 kHz).
    fn record(fault: Option<FaultKind>, seed: u64) -> synth::SynthOutput {
        synth::generate(&SynthConfig {
            duration_s: 30.0,
            ..super::super::tests::faulty(6000.0, 3.0, fault, seed)
        })
        .unwrap()
    }

    /// The envelope in `band`, every sample.
    fn envelope(out: &synth::SynthOutput, band: [f64; 2]) -> Vec<f64> {
        let rec = &out.recording;
        let f = butterworth_bandpass(4, band[0], band[1], rec.sample_rate_hz).unwrap();
        crate::spectral::band_amplitude(&f, &rec.accel, AmplitudeKind::Envelope, 1).unwrap()
    }

    /// A grid-like band twenty times wider than the mode.
    const WIDE: [f64; 2] = [2000.0, 10_000.0];

    /// The record, its processed shaft angle and its envelope in [`WIDE`], every sample.
    fn setup(fault: Option<FaultKind>, seed: u64) -> (synth::SynthOutput, ShaftAngle, Vec<f64>) {
        let out = record(fault, seed);
        let shaft = crate::testutil::shaft_of(&out.recording);
        let amp = envelope(&out, WIDE);
        (out, shaft, amp)
    }

    #[test]
    fn the_hits_show_their_resonance_inside_a_wide_band() {
        let (out, shaft, amp) = setup(Some(FaultKind::OuterRace), 11);
        let (rec, wide) = (&out.recording, WIDE);
        // The hits' true angles.
        let mut angles: Vec<f64> = out.impacts.iter().map(|h| h.shaft_angle_deg).collect();
        angles.sort_by(f64::total_cmp);
        angles.dedup_by(|a, b| (*a - *b).abs() < 1.0);
        let hits = hit_times(&shaft, &amp, 1, &angles, 1.0);
        let bands = resonance(&rec.accel, rec.sample_rate_hz, &hits, wide);
        assert_eq!(bands.len(), WINDOWS, "{bands:?}");
        for b in &bands {
            // Each window's run holds the mode and is far narrower than the band searched.
            assert!(b[0] < 6000.0 && 6000.0 < b[1], "{b:?}");
            assert!(b[1] - b[0] < 0.25 * (wide[1] - wide[0]), "{b:?}");
        }
        // The longest window resolves the mode to within a few half-power widths.
        let last = bands[WINDOWS - 1];
        assert!(last[1] - last[0] < 5.0 * 240.0, "{last:?}");
    }

    #[test]
    fn times_without_hits_show_no_resonance() {
        // A healthy record, "hits" at angles the shaft passes: the windows hold noise only, and
        // whatever run they propose is not concentrated at the mode.
        let (out, shaft, amp) = setup(None, 12);
        let (rec, wide) = (&out.recording, WIDE);
        let hits = hit_times(&shaft, &amp, 1, &[20.0, 60.0], 1.0);
        assert!(hits.len() >= 2 * MIN_HITS, "{hits:?}");
        let bands = resonance(&rec.accel, rec.sample_rate_hz, &hits, wide);
        let at_mode = bands
            .iter()
            .filter(|b| b[0] < 6000.0 && 6000.0 < b[1])
            .count();
        assert!(at_mode <= 1, "{bands:?}");
    }

    #[test]
    fn angles_the_shaft_never_reaches_give_nothing() {
        let (out, shaft, amp) = setup(Some(FaultKind::OuterRace), 13);
        let (rec, wide) = (&out.recording, WIDE);
        assert!(hit_times(&shaft, &amp, 1, &[1.0e4], 1.0).is_empty());
        let fs = rec.sample_rate_hz;
        assert!(resonance(&rec.accel, fs, &[], wide).is_empty());
        // One hit is too few; so are inverted edges, and hits beyond the record.
        let hits = hit_times(&shaft, &amp, 1, &[20.0], 1.0);
        assert!(hits.len() >= MIN_HITS);
        assert!(resonance(&rec.accel, fs, &hits[..1], wide).is_empty());
        assert!(resonance(&rec.accel, fs, &hits, [5e3, 4e3]).is_empty());
        assert!(resonance(&rec.accel, fs, &hits, [f64::NAN, 4e3]).is_empty());
        let short = &rec.accel[..hits[hits.len() - 1]];
        assert!(resonance(short, fs, &hits, wide).is_empty());
    }

    #[test]
    fn hit_times_follow_the_envelope_and_the_step() {
        // On every 4th sample the strongest amplitude within the angle band is the hit.
        let (out, shaft, every) = setup(Some(FaultKind::OuterRace), 14);
        let rec = &out.recording;
        let amp: Vec<f64> = every.iter().step_by(4).copied().collect();
        let first = out
            .impacts
            .iter()
            .max_by(|a, b| a.amplitude.total_cmp(&b.amplitude))
            .unwrap();
        let hits = hit_times(&shaft, &amp, 4, &[first.shaft_angle_deg], 1.0);
        assert!(hits.iter().all(|h| h % 4 == 0));
        let t = (first.time_s * rec.sample_rate_hz) as usize;
        assert!(hits.iter().any(|&h| h.abs_diff(t) < 64), "{hits:?} vs {t}");
    }
}
