//! Confidence of every peak group and of the verdict: numbers in [0, 1] with a stated meaning.
//!
//! The significance test ([`crate::peaks`]) answers yes or no at a family-wise false-alarm
//! probability. An engineer also wants to know *how clearly* a group or a verdict stands out,
//! in one number that reads the same way everywhere. These confidences are such a scale, not
//! calibrated probabilities: they are built from margins over the decision thresholds, so that
//! **0.5 means "on the threshold"** (as good as a coin toss between the verdict and its
//! nearest alternative) and values near 1 mean a wide margin.
//!
//! # The margin scale
//! A relative margin `x` (0 at the threshold, 1 at twice it) maps to
//! `L(x) = 1 − ½ e^{−x/τ}` for `x ≥ 0` and `½ e^{x/τ}` below: the distribution function of a
//! Laplace law of scale τ = [`ConfidenceConfig::margin_scale`] (0.25). So 25 % over the
//! threshold reads 0.82, 50 % reads 0.93, twice the threshold 0.99.
//!
//! # A group
//! `c_group = L(z / z_thr − 1) · R`, where `z_thr` is the largest band threshold of the
//! histogram ([`crate::peaks::PeakAnalysis::z_threshold_max`]; conservative where bands hold
//! different numbers of pass-peak terms) and `R` is its recurrence:
//! - passes: `R_p = 1 − 2^{−(p + 1)}` for a group covered by `p` passes (0.75 for one pass,
//!   0.875 for two, 0.97 for four): a hit seen once cannot be told from a one-off impulse.
//!   Where the cross-pass consistency test ran on the group ([`crate::consistency`]) and
//!   enough passes covered it, `p` is the number of passes that *hit* it (`k` of `n`), not
//!   of those that covered it: a group the envelope rose at on 3 of 12 passes is weaker
//!   evidence than one it rose at on all 12;
//! - directions: where both the forward and the reverse strokes cover the group, a real fault
//!   hit shows in both (the same spall is struck whichever way the shaft turns), a spurious
//!   impulse in one only. With `e_f`, `e_r` the rises of the strongest band within ±2 bands
//!   of the group's peaks above the median of each direction's histogram row, the balance is
//!   `B = min(e_f, e_r) / max(e_f, e_r)` (0 when one does not rise), and `R = R_p (½ + ½ B)`.
//!   Without both directions, `R = R_p`.
//!
//! # The verdict
//! - a fault type: `C = G · (1 + S) / 2`, with `G` the mean confidence of the groups on the
//!   winning comb ([`crate::matching::CombEvidence`]) and `S = 1 − e^(runner-up − best)` the
//!   separation of the scores, which are log likelihood ratios (2/3 at the decisive margin of ln 3, 1 when nothing else scores);
//! - a fault type named by the comb scan ([`crate::comb_scan`], where the groups name none):
//!   `L(min(x_p, x_s))` from its margins under the p-value threshold and over the runner-up's
//!   standardised score ([`comb_scan`]);
//! - `unidentified`: the confidence that a fault is present, the largest group confidence (or,
//!   when only the comb scan shows a fault, its margin under the p-value threshold,
//!   [`comb_scan_presence`]);
//! - `none`: the confidence that nothing rises, `L(1 − z_max / z_thr)` with `z_max` the
//!   largest z of any tested band (0.5 when the largest band touches the threshold).
//!
//! `z_thr` is the same reference for groups and for `none`: the largest band threshold. Bands
//! have thresholds of their own (a pass-peak band of few terms needs a higher z), which
//! [`PeakAnalysis`] does not keep; the largest is conservative for a group and lenient for
//! `none`.
//!
//! ```
//! use angle_diag::confidence::margin_confidence;
//! assert_eq!(margin_confidence(0.0, 0.25), 0.5);
//! assert!((margin_confidence(1.0, 0.25) - 0.99).abs() < 0.01);
//! ```

use serde::Serialize;

use crate::bearing::FaultKind;
use crate::comb_scan::CombScan;
use crate::consistency::BandVerdict;
use crate::histogram::AngleHistogram;
use crate::matching::{MatchResult, Verdict};
use crate::peaks::{PeakAnalysis, PeakGroup};

/// Confidence settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConfidenceConfig {
    /// Scale τ of the margin map, in relative margin units. Default 0.25.
    pub margin_scale: f64,
    /// Bands on each side of a peak searched for its rise in each direction's row. Default 2.
    pub direction_search_bands: usize,
}

impl Default for ConfidenceConfig {
    fn default() -> Self {
        Self {
            margin_scale: 0.25,
            direction_search_bands: 2,
        }
    }
}

/// The confidence of one group, with its parts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GroupConfidence {
    /// `c_group` in [0, 1].
    pub confidence: f64,
    /// `L(z / z_thr − 1)`.
    pub significance: f64,
    /// `R`, the recurrence factor.
    pub recurrence: f64,
    /// `B`, the forward/reverse balance, where both directions cover the group.
    pub direction_balance: Option<f64>,
}

/// The margin map `L(x)` of the module docs.
pub fn margin_confidence(x: f64, scale: f64) -> f64 {
    let t = scale.max(1e-9);
    if !x.is_finite() {
        return if x > 0.0 { 1.0 } else { 0.0 };
    }
    if x >= 0.0 {
        1.0 - 0.5 * (-x / t).exp()
    } else {
        0.5 * (x / t).exp()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
}

/// The confidence of every group.
pub fn groups(
    h: &AngleHistogram,
    peaks: &PeakAnalysis,
    cfg: &ConfidenceConfig,
) -> Vec<GroupConfidence> {
    let thr = peaks.z_threshold_max.max(peaks.z_threshold).max(1e-9);
    let rows = h.by_direction.nrows().min(2);
    // Median of each direction's row over the tested bands it covers.
    let row_median: Vec<f64> = (0..rows)
        .map(|r| {
            median(
                (0..h.len())
                    .filter(|&k| peaks.tested.get(k) == Some(&true))
                    .filter(|&k| h.counts_by_direction[[r, k]] > 0)
                    .map(|k| h.by_direction[[r, k]])
                    .collect(),
            )
        })
        .collect();
    peaks
        .groups
        .iter()
        .map(|g| group_confidence(h, g, thr, &row_median, cfg))
        .collect()
}

fn group_confidence(
    h: &AngleHistogram,
    g: &PeakGroup,
    thr: f64,
    row_median: &[f64],
    cfg: &ConfidenceConfig,
) -> GroupConfidence {
    let significance = margin_confidence(g.z / thr - 1.0, cfg.margin_scale);
    let seen = match g.pass_consistency {
        Some(c) if c.verdict != BandVerdict::Undetermined => c.passes_hit,
        _ => g.passes,
    };
    let rp = 1.0 - 0.5f64.powi(seen as i32 + 1);
    let w = cfg.direction_search_bands;
    let rise = |r: usize| -> Option<f64> {
        let mut best: Option<f64> = None;
        for p in &g.peaks {
            let lo = p.band.saturating_sub(w);
            let hi = (p.band + w).min(h.len().saturating_sub(1));
            for k in lo..=hi {
                if h.counts_by_direction[[r, k]] > 0 {
                    let e = h.by_direction[[r, k]] - row_median[r];
                    best = Some(best.map_or(e, |b: f64| b.max(e)));
                }
            }
        }
        best
    };
    let balance = if row_median.len() == 2 {
        match (rise(0), rise(1)) {
            (Some(f), Some(r)) => {
                let (a, b) = (f.max(0.0), r.max(0.0));
                Some(if a.max(b) > 0.0 {
                    a.min(b) / a.max(b)
                } else {
                    0.0
                })
            }
            _ => None,
        }
    } else {
        None
    };
    let recurrence = rp * balance.map_or(1.0, |b| 0.5 + 0.5 * b);
    GroupConfidence {
        confidence: significance * recurrence,
        significance,
        recurrence,
        direction_balance: balance,
    }
}

/// The confidence of a verdict the comb scan isolated ([`crate::comb_scan`]): `L(min(x_p,
/// x_s))`, with `x_p = log₁₀(p_thr / p)` (0 on the p-value threshold, 1 ten times below it)
/// and `x_s` the standardised-score margin over the runner-up relative to the decisive margin,
/// minus one (0 on the margin, 1 at twice it).
pub fn comb_scan(scan: &CombScan, fault: FaultKind, cfg: &ConfidenceConfig) -> f64 {
    let Some(best) = scan.of(fault) else {
        return 0.0;
    };
    let x_p = (scan.p_threshold / best.p_value.max(1e-12)).log10();
    let runner = scan
        .faults
        .iter()
        .filter(|f| f.fault != fault)
        .map(|f| f.standardised)
        .fold(f64::NEG_INFINITY, f64::max);
    let x_s = if scan.decisive_margin > 0.0 {
        (best.standardised - runner) / scan.decisive_margin - 1.0
    } else {
        1.0
    };
    margin_confidence(x_p.min(x_s.min(4.0)), cfg.margin_scale)
}

/// The confidence that a fault is present from a significant comb scan that isolates none:
/// `L(x_p)` of the most significant fault (see [`comb_scan`]).
pub fn comb_scan_presence(scan: &CombScan, cfg: &ConfidenceConfig) -> f64 {
    let p = scan
        .faults
        .iter()
        .map(|f| f.p_value)
        .fold(1.0, f64::min)
        .max(1e-12);
    margin_confidence((scan.p_threshold / p).log10(), cfg.margin_scale)
}

/// The confidence of the verdict from the groups (see the module docs).
pub fn verdict(
    m: &MatchResult,
    peaks: &PeakAnalysis,
    groups: &[GroupConfidence],
    cfg: &ConfidenceConfig,
) -> f64 {
    match m.verdict {
        Verdict::None => {
            // The same reference threshold as for groups (see the module docs).
            let thr = peaks.z_threshold_max.max(peaks.z_threshold).max(1e-9);
            let z_max = peaks
                .z
                .iter()
                .zip(&peaks.tested)
                .filter(|(_, &t)| t)
                .map(|(&z, _)| z)
                .fold(f64::NEG_INFINITY, f64::max);
            if z_max.is_finite() {
                margin_confidence(1.0 - z_max / thr, cfg.margin_scale)
            } else {
                // Nothing was tested: no evidence either way.
                0.5
            }
        }
        Verdict::Unidentified => groups.iter().map(|g| g.confidence).fold(0.0, f64::max),
        v => {
            let fault = v.fault().expect("a fault verdict names a fault");
            let best = m.score_of(fault);
            let runner = m
                .scores
                .iter()
                .filter(|s| s.fault != fault)
                .map(|s| s.score)
                .fold(0.0, f64::max);
            // Scores are log likelihood ratios: the best comb is e^(best − runner) times likelier.
            let separation = if best > 0.0 {
                (1.0 - (runner - best).exp()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let on_comb: Vec<f64> = m
                .comb(fault)
                .map(|c| c.groups.clone())
                .unwrap_or_default()
                .iter()
                .filter_map(|&i| groups.get(i).map(|g| g.confidence))
                .collect();
            let g = if on_comb.is_empty() {
                groups.iter().map(|g| g.confidence).sum::<f64>() / groups.len().max(1) as f64
            } else {
                on_comb.iter().sum::<f64>() / on_comb.len() as f64
            };
            g * (1.0 + separation) / 2.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::{Direction, Pass};
    use crate::bearing::BearingGeometry;
    use crate::histogram::{build, HistogramConfig};
    use crate::matching::{match_groups, GroupExtent, MatchConfig};
    use crate::peaks::{find, PeakConfig};

    #[test]
    fn margin_map_is_monotonic_and_centred() {
        let t = 0.25;
        assert_eq!(margin_confidence(0.0, t), 0.5);
        let xs = [-2.0, -0.5, -0.1, 0.0, 0.1, 0.25, 0.5, 1.0, 3.0];
        for w in xs.windows(2) {
            assert!(margin_confidence(w[0], t) < margin_confidence(w[1], t));
        }
        assert!((margin_confidence(0.25, t) - (1.0 - 0.5 * (-1.0f64).exp())).abs() < 1e-12);
        assert!(margin_confidence(-10.0, t) >= 0.0 && margin_confidence(10.0, t) <= 1.0);
        assert_eq!(margin_confidence(f64::INFINITY, t), 1.0);
    }

    /// A forward and a reverse pass over 0..300°, uniform noise, bumps at the given angles in
    /// the given passes (0 forward, 1 reverse).
    fn two_pass_hist(bumps: &[(f64, f64, usize)], seed: u64) -> AngleHistogram {
        let mut next = crate::testutil::uniform_lcg(seed);
        let n = 60_000;
        let mut angle = Vec::with_capacity(2 * n);
        let mut amp = Vec::with_capacity(2 * n);
        let mut dir = Vec::with_capacity(2 * n);
        for pass in 0..2 {
            for i in 0..n {
                let a = if pass == 0 {
                    i as f64 * 300.0 / n as f64
                } else {
                    300.0 - (i as f64 + 0.5) * 300.0 / n as f64
                };
                let mut x = next();
                for &(at, height, p) in bumps {
                    if p == pass && (a - at).abs() < 0.02 {
                        x += height;
                    }
                }
                angle.push(a);
                amp.push(x);
                dir.push(if pass == 0 {
                    Direction::Forward
                } else {
                    Direction::Reverse
                });
            }
        }
        let passes = [
            Pass {
                start: 0,
                end: n,
                direction: Direction::Forward,
                start_deg: 0.0,
                end_deg: 300.0,
            },
            Pass {
                start: n,
                end: 2 * n,
                direction: Direction::Reverse,
                start_deg: 300.0,
                end_deg: 0.0,
            },
        ];
        build(&angle, &amp, &dir, &passes, &HistogramConfig::default()).unwrap()
    }

    #[test]
    fn a_hit_in_both_directions_is_more_credible_than_a_one_off_impulse() {
        // A spall hit at 40.5° on both strokes; an impulse at 200.5° on the forward stroke only,
        // made strong enough to be significant.
        let h = two_pass_hist(&[(40.5, 6.0, 0), (40.5, 6.0, 1), (200.5, 12.0, 0)], 11);
        // The peak finder's own direction check would drop the one-off impulse; here it must
        // survive so that its confidence can be compared.
        let no_direction_check = PeakConfig {
            direction_consistency_z: f64::NEG_INFINITY,
            strongest_pass_out_z: f64::NEG_INFINITY,
            ..PeakConfig::default()
        };
        let p = find(&h, &no_direction_check);
        let c = groups(&h, &p, &ConfidenceConfig::default());
        let at = |deg: f64| {
            p.groups
                .iter()
                .position(|g| (g.angle_deg - deg).abs() < 1.5)
                .unwrap_or_else(|| panic!("no group at {deg}: {:?}", p.groups))
        };
        let (real, spurious) = (c[at(40.5)], c[at(200.5)]);
        assert!(real.direction_balance.unwrap() > 0.7, "{real:?}");
        assert!(spurious.direction_balance.unwrap() < 0.2, "{spurious:?}");
        assert!(
            real.confidence > spurious.confidence,
            "{real:?} {spurious:?}"
        );
        for g in &c {
            assert!((0.0..=1.0).contains(&g.confidence));
        }
    }

    #[test]
    fn verdict_confidence_follows_separation_and_the_none_margin() {
        let h = two_pass_hist(
            &[
                (40.5, 6.0, 0),
                (40.5, 6.0, 1),
                (142.5, 6.0, 0),
                (142.5, 6.0, 1),
            ],
            4,
        );
        let p = find(&h, &PeakConfig::default());
        let c = groups(&h, &p, &ConfidenceConfig::default());
        let angles = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0)
            .unwrap()
            .characteristic_angles_deg();
        let ext: Vec<GroupExtent> = p
            .groups
            .iter()
            .map(|g| GroupExtent::point(g.angle_deg))
            .collect();
        let m = match_groups(&ext, &angles, &[], &MatchConfig::default());
        assert_eq!(m.verdict, Verdict::OuterRace);
        let v = verdict(&m, &p, &c, &ConfidenceConfig::default());
        // Nothing else scores: separation 1 − e^(−best), and the verdict carries its groups'
        // confidence scaled by (1 + separation) / 2.
        let mean = c.iter().map(|g| g.confidence).sum::<f64>() / c.len() as f64;
        let best = m.score_of(crate::bearing::FaultKind::OuterRace);
        let want = mean * (2.0 - (-best).exp()) / 2.0;
        assert!((v - want).abs() < 1e-9 && v > 0.75, "{v} {want}");

        // Pure noise: verdict none, with a confidence above one half on most seeds.
        let quiet = two_pass_hist(&[], 8);
        let pq = find(&quiet, &PeakConfig::default());
        let mq = match_groups(&[], &angles, &[], &MatchConfig::default());
        let vq = verdict(&mq, &pq, &[], &ConfidenceConfig::default());
        assert!(pq.groups.is_empty());
        assert!(vq > 0.5 && vq <= 1.0, "{vq}");
    }
}
