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
//! # Bands rejected as impulses
//! The peak stage drops bands that clear their threshold but fail a recurrence check (seen in
//! one direction only, or gone with the strongest passes left out:
//! [`crate::peaks::PeakAnalysis::rejected_as_impulse`]). Such a band is strong, so the
//! targeted test alone would take it back as a companion, and on a record full of one-off
//! impulses some always lie where one hypothesis or another predicts a hit: dev case 1464
//! (an outer race fault on a sinusoidal stroke, 53 impulses in 74 s) got seven companions,
//! four of them impulses at z 16–82, and was called `ball`. Yet a real edge struck hard on
//! one pass is rejected the same way, and on a clean record it is the lone group's best
//! companion (dev 1142: z 157, one outer race angle away). Which of the two it is depends on
//! how many rejected bands the record holds: with `r` clusters of them (bands within two of
//! each other counted once) over `N` tested bands, `n · r / N` land among the `n` bands
//! searched by chance. Rejected bands are taken as companions only where that is at most
//! [`CompanionConfig::max_chance_impulses`] (0.5: less than an even chance of one).
//!
//! Measured (2026-12-24) on the first two dev slices (300 cases each, `--first 0` and
//! `--first 300`) and the simulator's dev set (200), against the same build taking every
//! rejected band, and then checked on a fifth dev slice no rule had been chosen on
//! (`--first 1200`, seeds 2200–2499); isolation / detection / false alarms / `unidentified`
//! when not isolable:
//!
//! | rule | slice 1 | slice 2 | simulator dev | slice 5 |
//! |---|---|---|---|---|
//! | every rejected band may be a companion (before) | 0.62 / 0.79 / 0.03 / 0.68 | 0.50 / 0.71 / 0.13 / 0.59 | 0.47 / 0.70 / 0.10 / 0.67 | 0.62 / 0.80 / 0.16 / 0.52 |
//! | no rejected band may be | 0.60 / 0.79 / 0.03 / 0.72 | 0.50 / 0.71 / 0.13 / 0.59 | 0.47 / 0.70 / 0.10 / 0.67 | – |
//! | where `n · r / N ≤ 0.5` (kept) | 0.62 / 0.79 / 0.03 / 0.72 | 0.50 / 0.71 / 0.13 / 0.59 | 0.47 / 0.70 / 0.10 / 0.65 | 0.63 / 0.80 / 0.16 / 0.59 |
//!
//! Excluding every rejected band turned five wrong fault types into `unidentified` (1056,
//! 1268, 1411, 1413, 1464) and two non-isolable cases' types into `unidentified`, but lost
//! four correct types whose companion was a lone rejected band (1026, 1142, 1163, 1182). Over
//! the cases whose verdict changed, `n · r / N` was 0.08–0.30 where a single rejected band
//! was the companion and 1.0–3.9 where the record was full of impulses. With the kept rule:
//! - slices 1–2: the same five wrong types became `unidentified`, one `unidentified` became a
//!   wrong type (1302, through a companion below the histogram-wide threshold, which no
//!   recurrence check sees), one right type became `unidentified` (1026, `n · r / N` = 0.78)
//!   and one `unidentified` right (1249); two non-isolable cases went from a type to
//!   `unidentified`;
//! - simulator dev: one wrong type became `unidentified`, one non-isolable case was typed;
//! - slice 5 (unseen): a wrong type and an `unidentified` became right, a right type
//!   `unidentified`, and three non-isolable cases went from a type to `unidentified`.
//!
//! # Groups that name no fault
//! Two or more groups may name no fault either: on a one-way record every group is seen
//! once, and two of them one inner race turn apart are short of the evidence such groups need
//! (2 nats, [`crate::matching::MatchConfig::unchecked_min_evidence`]) while the hits between
//! them, weaker away from the load zone, stayed below the histogram-wide threshold. With
//! [`CompanionSearch::Unresolved`] (the default) the search then runs around every group the
//! cross-pass count does not call inconsistent, as one family: the bands any of them predicts,
//! none within the merge distance of a group, one threshold at α over all of them
//! ([`search_around`]). The companions are kept only when matching with them names a fault with
//! at least that same evidence of 2 nats: a search over many more bands finds more by chance,
//! and a typed verdict must not rest on a chance band.
//!
//! Measured (2026-12-25, the build with the edge search of [`crate::peaks::find_edges`]) as
//! isolation / detection / false alarms / `unidentified` when not isolable, against the lone
//! group search only: dev slice 1 (`--first 0`) gained two right types (1052, 1174: one-way
//! inner race faults), slice 2 (`--first 300`) 0.52 / 0.71 / 0.13 / 0.57 → 0.52 / 0.72 / 0.13 /
//! 0.55 (1409, a one-way ball fault, `none` → `ball`; 1380, a non-isolable case with spurious
//! impulses on two passes, `unidentified` → `inner race` on 2.7 nats), the simulator's dev set
//! unchanged, and slice 9 (`--first 2400`, chosen on nothing) 0.58 / 0.78 → 0.59 / 0.79 (3630,
//! a one-way inner race fault, `none` → `inner race`). Without the 2-nat floor, slices 1–2
//! also typed a healthy record (1575, 1.6 nats) and a non-isolable one (1003, 1.1 nats), and
//! one ball fault went from `unidentified` to `none`.
//!
//! Companions join the group as single-peak groups for matching. They are reported as such,
//! with the fault and multiple that predicted them; they do not count as significant groups of
//! the histogram.
//!
//! ```
//! use angle_diag::companion::{CompanionConfig, CompanionSearch};
//! assert_eq!(CompanionConfig::default().mode, CompanionSearch::Unresolved);
//! ```

use serde::Serialize;

use crate::bearing::FaultKind;
use crate::histogram::{AngleHistogram, BandStatistic};
use crate::matching::Hypotheses;
use crate::peaks::{targeted_thresholds, PeakAnalysis};

/// When to search for companions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CompanionSearch {
    /// Never.
    Off,
    /// When exactly one significant group is found.
    LoneGroup,
    /// As `LoneGroup`, and also around every group when two or more name no fault (the
    /// default; see the module docs, "Groups that name no fault").
    Unresolved,
}

/// Companion search settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompanionConfig {
    /// When to search. Default [`CompanionSearch::Unresolved`].
    pub mode: CompanionSearch,
    /// Family-wise false-alarm probability over the bands searched. Default 0.01.
    pub false_alarm_probability: f64,
    /// Added to the Gaussian bound, as in the histogram-wide test. Default 0.5.
    pub z_margin: f64,
    /// Least rise of a companion above its baseline, as a fraction of the largest band
    /// (see the module docs). Default 0.02.
    pub min_rise: f64,
    /// A band the peak stage rejected as a possible impulse may be a companion only when
    /// the expected number of such bands among those searched, were they scattered at
    /// random, is at most this: `n · r / N` for `n` bands searched, `r` clusters of rejected
    /// bands and `N` bands tested (see the module docs). Default 0.5.
    pub max_chance_impulses: f64,
}

impl Default for CompanionConfig {
    fn default() -> Self {
        Self {
            mode: CompanionSearch::Unresolved,
            false_alarm_probability: 0.01,
            z_margin: 0.5,
            min_rise: 0.02,
            max_chance_impulses: 0.5,
        }
    }
}

/// A band found where a hypothesis predicted a hit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Companion {
    /// The fault whose window predicted it.
    pub fault: FaultKind,
    /// Intervals from the group that predicted it first (negative: below it).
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
    search_around(
        h,
        p,
        hyp,
        &[centre_deg],
        exclude_deg,
        base_tolerance_deg,
        max_multiple,
        cfg,
    )
}

/// [`search`] around several groups at once: the bands any of them predicts, one family
/// (one threshold over all the bands searched), none within `exclude_deg` of any group.
#[allow(clippy::too_many_arguments)]
pub fn search_around(
    h: &AngleHistogram,
    p: &PeakAnalysis,
    hyp: &Hypotheses,
    centres_deg: &[f64],
    exclude_deg: f64,
    base_tolerance_deg: f64,
    max_multiple: u32,
    cfg: &CompanionConfig,
) -> Vec<Companion> {
    // Candidate bands and the (fault, multiple) that predicted each, first prediction kept.
    let mut predicted: Vec<Option<(FaultKind, i32)>> = vec![None; h.len()];
    let near_a_group = |c: f64| centres_deg.iter().any(|g| (c - g).abs() <= exclude_deg);
    for &centre_deg in centres_deg {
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
                            && !near_a_group(c)
                            && p.tested.get(band) == Some(&true)
                            && slot.is_none()
                        {
                            *slot = Some((f.fault, sign * k));
                        }
                    }
                }
            }
        }
    }
    let n = predicted.iter().filter(|x| x.is_some()).count();
    if n == 0 {
        return Vec::new();
    }
    // Bands the peak stage rejected as possible impulses may be companions only where so few
    // of them lie scattered over the record that one landing among the bands searched by
    // chance is unlikely (see the module docs).
    let tested_bands = p.tested.iter().filter(|&&t| t).count();
    let rejected = rejected_clusters(&p.rejected_as_impulse);
    let chance_impulses = n as f64 * rejected as f64 / tested_bands.max(1) as f64;
    let take_rejected = chance_impulses <= cfg.max_chance_impulses;
    let thresholds = targeted_thresholds(h, p, n, cfg.false_alarm_probability, cfg.z_margin);
    let baseline_amplitude = |k: usize| match h.statistic {
        BandStatistic::PassPeak => p.baseline[k].max(0.0).sqrt(),
        _ => p.baseline[k],
    };
    let mut out: Vec<Companion> = Vec::new();
    for (band, pred) in predicted.iter().enumerate() {
        let Some((fault, multiple)) = *pred else {
            continue;
        };
        let thr = thresholds[band];
        let z = p.z[band];
        if (!take_rejected && p.rejected_as_impulse.get(band) == Some(&true))
            || z <= thr
            || h.normalised[band] - baseline_amplitude(band) < cfg.min_rise
        {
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

/// Clusters of bands rejected as impulses: runs of flagged bands, those within
/// [`CLUSTER_GAP_BANDS`] of each other counted once (an impulse lifts its band and its
/// neighbours).
fn rejected_clusters(rejected: &[bool]) -> usize {
    let mut clusters = 0;
    let mut last: Option<usize> = None;
    for (k, _) in rejected.iter().enumerate().filter(|(_, &r)| r) {
        if last.map_or(true, |l| k - l > CLUSTER_GAP_BANDS) {
            clusters += 1;
        }
        last = Some(k);
    }
    clusters
}

/// Rejected bands this close (in bands) are one cluster: the ± 2 bands within which a
/// companion must be the largest.
const CLUSTER_GAP_BANDS: usize = 2;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::Direction;
    use crate::bearing::BearingGeometry;
    use crate::matching::MatchConfig;
    use crate::peaks::{find, PeakConfig};
    use crate::testutil::rayleigh;

    fn hist(bumps: &[(f64, f64)], seed: u64) -> AngleHistogram {
        crate::testutil::one_pass_hist(bumps, seed)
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
            companions_of_the_hit(&h)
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

    /// Four passes over 0–300° (forward, reverse, forward, reverse) of Rayleigh noise, 100
    /// samples per degree; a hit of height 8 at 60.5° on every pass, and at 162.5° (one outer
    /// race angle further) a bump of `far` on the passes in `far_passes`; and one-off impulses
    /// of height 24 at `(angle, pass)`.
    fn passes_hist(
        far: f64,
        far_passes: &[usize],
        impulses: &[(f64, usize)],
        seed: u64,
    ) -> AngleHistogram {
        use Direction::{Forward, Reverse};
        crate::testutil::stroke_passes_hist(
            &[Forward, Reverse, Forward, Reverse],
            300.0,
            30_000,
            rayleigh,
            seed,
            |p, _, a| {
                let mut x = 0.0;
                if (a - 60.5).abs() < 0.02 {
                    x += 8.0;
                }
                if (a - 162.5).abs() < 0.02 && far_passes.contains(&p) {
                    x += far;
                }
                if impulses
                    .iter()
                    .any(|&(at, pass)| pass == p && (a - at).abs() < 0.02)
                {
                    x += 24.0;
                }
                x
            },
        )
    }

    fn companions_of_the_hit(h: &AngleHistogram) -> (PeakAnalysis, Vec<Companion>) {
        let p = find(h, &PeakConfig::default());
        let c = search(
            h,
            &p,
            &hyp(),
            60.5,
            14.0,
            1.5,
            4,
            &CompanionConfig::default(),
        );
        (p, c)
    }

    /// Twelve one-off impulses scattered over the stroke, one pass each.
    const SCATTERED: [(f64, usize); 12] = [
        (15.5, 1),
        (33.5, 2),
        (88.5, 3),
        (110.5, 0),
        (131.5, 1),
        (190.5, 2),
        (207.5, 3),
        (228.5, 0),
        (246.5, 1),
        (265.5, 2),
        (281.5, 3),
        (295.5, 0),
    ];

    #[test]
    fn among_scattered_impulses_a_rejected_band_is_no_companion() {
        // A one-off impulse, three times the hit, one outer race angle from the lone group, on
        // a record where a dozen more strike elsewhere: the peak stage drops each as an
        // impulse (one pass of four), and with so many about, one landing where a hypothesis
        // predicts a hit is to be expected by chance. The targeted search must not take it
        // back as the group's companion, which would type the fault.
        for seed in 0..10 {
            let h = passes_hist(24.0, &[0], &SCATTERED, 300 + seed);
            let (p, c) = companions_of_the_hit(&h);
            assert_eq!(p.groups.len(), 1, "seed {seed}");
            let k = h.band_of(162.5).unwrap();
            assert!(p.z[k] > p.z_threshold_max, "seed {seed}: z {}", p.z[k]);
            assert!(p.rejected_as_impulse[k], "seed {seed}");
            assert!(
                c.iter().all(|c| !p.rejected_as_impulse[c.band]),
                "seed {seed}: {c:?}"
            );
        }
        // The same bump struck on every pass is a hit: a group of its own.
        let h = passes_hist(24.0, &[0, 1, 2, 3], &SCATTERED, 300);
        assert_eq!(companions_of_the_hit(&h).0.groups.len(), 2);
    }

    #[test]
    fn a_lone_rejected_band_where_a_hypothesis_predicts_is_a_companion() {
        // The same bump on one pass of a record with no other impulse: one rejected band,
        // and it lies exactly where the outer race predicts the next hit. Chance would put
        // it among the bands searched rarely, so it counts (dev cases 1142, 1163, 1182: an
        // edge struck strongly on one pass, the lone group's companion).
        for seed in 0..10 {
            let h = passes_hist(24.0, &[0], &[], 300 + seed);
            let (p, c) = companions_of_the_hit(&h);
            let k = h.band_of(162.5).unwrap();
            assert!(p.rejected_as_impulse[k], "seed {seed}");
            assert!(
                c.iter()
                    .any(|c| c.band == k && (c.fault, c.multiple) == (FaultKind::OuterRace, 1)),
                "seed {seed}: {c:?}"
            );
        }
    }

    #[test]
    fn a_weak_hit_on_every_pass_is_never_taken_for_an_impulse() {
        // Where the far hit recurs on every pass, near the histogram-wide threshold, the
        // recurrence checks never call it an impulse, and the targeted search finds it on
        // some of the seeds where the histogram-wide test missed it.
        let (mut missed, mut found) = (0, 0);
        for seed in 0..20 {
            let h = passes_hist(2.2, &[0, 1, 2, 3], &[], 400 + seed);
            let (p, c) = companions_of_the_hit(&h);
            let k = h.band_of(162.5).unwrap();
            assert!(!p.rejected_as_impulse[k], "seed {seed}");
            if p.groups.len() == 1 {
                missed += 1;
                if c.iter().any(|c| (c.angle_deg - 162.5).abs() < 1.0) {
                    found += 1;
                }
            }
        }
        assert!(missed >= 10 && found >= 3, "missed {missed}, found {found}");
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

    #[test]
    fn a_search_around_two_groups_tests_their_union_at_one_level() {
        // Strong hits at 40.5° and 244.5° (two outer race angles apart) and a weaker one at
        // 142.5° between them, one angle from each: too weak for the histogram-wide test, it
        // is found by the search around both groups, at a threshold over the union of the
        // bands they predict.
        let cfg = CompanionConfig::default();
        let run = |height: f64| {
            let h = hist(&[(40.5, 8.0), (244.5, 8.0), (142.5, height)], 11);
            let p = find(&h, &PeakConfig::default());
            let both = search_around(&h, &p, &hyp(), &[40.5, 244.5], 14.0, 1.5, 4, &cfg);
            (h, p, both)
        };
        let at = |h: &AngleHistogram, c: &[Companion]| {
            let k = h.band_of(142.5).unwrap();
            c.iter().find(|c| c.band == k).copied()
        };
        let height = (1..200)
            .map(|i| i as f64 * 0.05)
            .find(|&x| {
                let (h, p, both) = run(x);
                p.groups.len() == 2 && at(&h, &both).is_some()
            })
            .expect("some height is found by the search around both groups only");
        let (h, p, both) = run(height);
        let b = at(&h, &both).unwrap();
        assert_eq!(b.fault, FaultKind::OuterRace);
        assert!(b.z_threshold < p.z_threshold_max, "{b:?}");
        // More bands searched, a higher bar: the union's threshold is above one group's.
        let one = search(&h, &p, &hyp(), 40.5, 14.0, 1.5, 4, &cfg);
        let o = at(&h, &one).expect("one group's search finds it too");
        assert!(b.z_threshold > o.z_threshold, "{b:?} {o:?}");
        // No band within the merge distance of either group is searched.
        assert!(both
            .iter()
            .all(|c| (c.angle_deg - 40.5).abs() > 14.0 && (c.angle_deg - 244.5).abs() > 14.0));
    }
}
