//! A targeted search for the companions of a lone peak group.
//!
//! One significant group shows that a fault is present but cannot isolate its type (paper
//! section VI). Yet each hypothesis predicts *where* the next hits must be: one, two, … of its
//! characteristic angles away from the group, on either side, within the window of expected
//! spacings ([`crate::matching::Hypotheses`]). Testing only those bands is a far smaller family
//! than the whole histogram, so a real but weaker hit that the histogram-wide test had to
//! reject can pass a test of the same family-wise false-alarm probability.
//!
//! # The test
//! The bands searched are the tested bands whose centres lie within the base tolerance of the
//! windows `c ± k·[α_lo, α_hi]`, `k = 1 … max_multiple`, for every fault, excluding the group's
//! own neighbourhood (the merge distance). With `n` the number of distinct bands searched, a
//! band is a companion when its z-score exceeds `max(Φ⁻¹(1 − α/n) + margin, G_T(α/n))`, with
//! `G_T` the extreme-value bound of a pass-peak band of `T` terms
//! ([`crate::peaks::pass_peak_thresholds`]) — the same law and margin as the histogram-wide
//! test, at the level of the smaller family — and is the largest band within ±2 bands. It must
//! also rise [`crate::peaks::PeakConfig::min_prominence`]-like above the floor: at least
//! [`CompanionConfig::min_rise`] of the largest band over its baseline, which keeps the ripple
//! of a nearly noise-free record (whose robust noise scale is almost zero) from passing. The
//! floor is 2 %, not the peak stage's 5 %: the load zone can make the lone group's hits
//! many times stronger than the next group's, and the floor is relative to the largest band.
//! Dev case 1017 (an inner-race spall, SNR 11): the second group's hits are 3 % of the
//! first's amplitude, at z 6.5 over a targeted threshold of 3.9, and rise 3.6 % of the largest
//! band; with the 5 % floor the verdict was `unidentified`, with 2 % it is `inner race`. On
//! the dev set (300 cases) that was the only verdict that changed (a floor of 0 gave the same).
//!
//! No search runs around a lone group that the cross-pass count ([`crate::consistency`])
//! calls inconsistent (struck on too few of the passes over it: a coincidence of one-off
//! impulses): its companions would type an impulse. On the dev set (300 cases) this turned
//! two healthy records' fault types (inner race, ball) into `unidentified` and one
//! non-isolable case from `inner race` to `unidentified`, and changed no other verdict.
//!
//! Companions join the group as single-peak groups for matching. They are reported as such,
//! with the fault and multiple that predicted them; they do not count as significant groups of
//! the histogram.
//!
//! ```
//! use angle_diag::companion::{CompanionConfig, CompanionSearch};
//! assert_eq!(CompanionConfig::default().mode, CompanionSearch::LoneGroup);
//! ```

use serde::Serialize;

use crate::bearing::FaultKind;
use crate::histogram::{AngleHistogram, BandStatistic};
use crate::matching::Hypotheses;
use crate::peaks::{normal_quantile, pass_peak_terms, pass_peak_thresholds_by_band, PeakAnalysis};

/// When to search for companions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CompanionSearch {
    /// Never.
    Off,
    /// When exactly one significant group is found (the default).
    LoneGroup,
}

/// Companion search settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompanionConfig {
    /// When to search. Default [`CompanionSearch::LoneGroup`].
    pub mode: CompanionSearch,
    /// Family-wise false-alarm probability over the bands searched. Default 0.01.
    pub false_alarm_probability: f64,
    /// Added to the Gaussian bound, as in the histogram-wide test. Default 0.5.
    pub z_margin: f64,
    /// Least rise of a companion above its baseline, as a fraction of the largest band
    /// (see the module docs). Default 0.02.
    pub min_rise: f64,
}

impl Default for CompanionConfig {
    fn default() -> Self {
        Self {
            mode: CompanionSearch::LoneGroup,
            false_alarm_probability: 0.01,
            z_margin: 0.5,
            min_rise: 0.02,
        }
    }
}

/// A band found where a hypothesis predicted a hit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Companion {
    /// The fault whose window predicted it.
    pub fault: FaultKind,
    /// Intervals from the lone group (negative: below it).
    pub multiple: i32,
    /// Band index.
    pub band: usize,
    /// Band centre, degrees.
    pub angle_deg: f64,
    /// Its z-score.
    pub z: f64,
    /// The threshold it passed.
    pub z_threshold: f64,
}

/// Searches the bands that the hypotheses predict around the group at `centre_deg`.
/// `base_tolerance_deg` and `max_multiple` are the matching's; `exclude_deg` is the
/// neighbourhood of the group itself (the merge distance).
#[allow(clippy::too_many_arguments)]
pub fn search(
    h: &AngleHistogram,
    p: &PeakAnalysis,
    hyp: &Hypotheses,
    centre_deg: f64,
    exclude_deg: f64,
    base_tolerance_deg: f64,
    max_multiple: u32,
    cfg: &CompanionConfig,
) -> Vec<Companion> {
    // Candidate bands and the (fault, multiple) that predicted each, first prediction kept.
    let mut predicted: Vec<Option<(FaultKind, i32)>> = vec![None; h.len()];
    for f in &hyp.faults {
        for k in 1..=max_multiple.max(1) as i32 {
            for sign in [-1, 1] {
                let w = f.window_of(k as u32);
                let (a, b) = if sign > 0 {
                    (centre_deg + w[0], centre_deg + w[1])
                } else {
                    (centre_deg - w[1], centre_deg - w[0])
                };
                let (lo, hi) = (a - base_tolerance_deg, b + base_tolerance_deg);
                for (band, slot) in predicted.iter_mut().enumerate() {
                    let c = h.centre_deg(band);
                    if c >= lo
                        && c <= hi
                        && (c - centre_deg).abs() > exclude_deg
                        && p.tested.get(band) == Some(&true)
                        && slot.is_none()
                    {
                        *slot = Some((f.fault, sign * k));
                    }
                }
            }
        }
    }
    let n = predicted.iter().filter(|x| x.is_some()).count();
    if n == 0 {
        return Vec::new();
    }
    let alpha = cfg.false_alarm_probability.clamp(1e-12, 0.5);
    let p_band = alpha / n as f64;
    let gaussian = normal_quantile(1.0 - p_band) + cfg.z_margin;
    let baseline_amplitude = |k: usize| match h.statistic {
        BandStatistic::PassPeak => p.baseline[k].max(0.0).sqrt(),
        _ => p.baseline[k],
    };
    // The pass-peak thresholds in the z units of the histogram's own test, whose scale
    // is shared by every tested band (`peaks::pass_peak_thresholds`).
    let pass_peak: Vec<f64> = if h.statistic == BandStatistic::PassPeak {
        let tested: Vec<usize> = (0..h.len())
            .filter(|&k| p.tested.get(k) == Some(&true))
            .collect();
        pass_peak_thresholds_by_band(
            h.len(),
            &tested,
            |k| pass_peak_terms(h, k),
            p.independent_per_term,
            p_band,
            f64::NAN,
        )
    } else {
        Vec::new()
    };
    let mut out: Vec<Companion> = Vec::new();
    for (band, pred) in predicted.iter().enumerate() {
        let Some((fault, multiple)) = *pred else {
            continue;
        };
        let thr = match pass_peak.get(band) {
            Some(&z) => gaussian.max(z),
            None => gaussian,
        };
        let z = p.z[band];
        if z <= thr || h.normalised[band] - baseline_amplitude(band) < cfg.min_rise {
            continue;
        }
        let lo = band.saturating_sub(2);
        let hi = (band + 2).min(h.len() - 1);
        if (lo..=hi).any(|j| j != band && p.z[j] > z) {
            continue;
        }
        out.push(Companion {
            fault,
            multiple,
            band,
            angle_deg: h.centre_deg(band),
            z,
            z_threshold: thr,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::Direction;
    use crate::bearing::BearingGeometry;
    use crate::histogram::{build, HistogramConfig};
    use crate::matching::MatchConfig;
    use crate::peaks::{find, PeakConfig};

    fn hist(bumps: &[(f64, f64)], seed: u64) -> AngleHistogram {
        let mut next = crate::testutil::uniform_lcg(seed);
        let n = 60_000;
        let angle: Vec<f64> = (0..n).map(|i| i as f64 * 300.0 / n as f64).collect();
        let amp: Vec<f64> = angle
            .iter()
            .map(|&a| {
                // A Rayleigh envelope (the envelope of Gaussian noise).
                let mut x = (-2.0 * (1.0 - next()).ln()).sqrt();
                for &(at, height) in bumps {
                    if (a - at).abs() < 0.02 {
                        x += height;
                    }
                }
                x
            })
            .collect();
        let dir = vec![Direction::Forward; n];
        build(&angle, &amp, &dir, &[], &HistogramConfig::default()).unwrap()
    }

    fn hyp() -> Hypotheses {
        Hypotheses::new(
            &BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap(),
            &MatchConfig::default(),
        )
    }

    #[test]
    fn a_weak_hit_one_characteristic_angle_away_is_found() {
        // A strong hit at 60.5° and a weaker one 102° further, too weak for the whole-histogram
        // test, strong enough for the targeted one.
        let run = |hgt: f64| {
            let h = hist(&[(60.5, 8.0), (162.5, hgt)], 5);
            let p = find(&h, &PeakConfig::default());
            let c = search(
                &h,
                &p,
                &hyp(),
                60.5,
                14.0,
                1.5,
                4,
                &CompanionConfig::default(),
            );
            (p, c)
        };
        let weak = (1..200).map(|i| i as f64 * 0.05).find(|&hgt| {
            let (p, c) = run(hgt);
            p.groups.len() == 1 && c.iter().any(|c| (c.angle_deg - 162.5).abs() < 1.0)
        });
        let hgt = weak.expect("some height is found by the targeted test only");
        let (p, c) = run(hgt);
        let found = c
            .iter()
            .find(|c| (c.angle_deg - 162.5).abs() < 1.0)
            .unwrap();
        assert_eq!((found.fault, found.multiple), (FaultKind::OuterRace, 1));
        assert!(found.z_threshold < p.z_threshold_max);
    }

    #[test]
    fn noise_gives_few_companions() {
        // A lone strong hit and noise: companions at most at the stated rate.
        let mut with = 0;
        for seed in 0..40 {
            let h = hist(&[(150.5, 8.0)], 100 + seed);
            let p = find(&h, &PeakConfig::default());
            if !search(
                &h,
                &p,
                &hyp(),
                150.5,
                14.0,
                1.5,
                4,
                &CompanionConfig::default(),
            )
            .is_empty()
            {
                with += 1;
            }
        }
        assert!(with <= 2, "{with}");
    }
}
