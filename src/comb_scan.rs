//! Comb scan: faint hits that line up on a comb of a characteristic angle, found in the
//! histogram's z-profile before any threshold is applied.
//!
//! # Why
//! The peak stage ([`crate::peaks`]) tests every band on its own, at a threshold that allows
//! for all the bands tested (z ≈ 5–8). A fault whose hits are weak, or struck on one pass
//! each (a ball spall moving with the cage, a start-stop record, one-way rotation), leaves
//! bands at z ≈ 3–6: each one could be noise, but several of them one characteristic angle
//! apart could not. Dev case 1083 (a ball fault, SNR 7.9) shows it: one hit at z = 58 on
//! one pass (rightly dropped as a possible impulse) and hits at z = 5.9, 5.3 and 3.6 one
//! ball angle (43°) apart from it and from each other, all below the threshold of 8.3, so
//! the verdict was `none`.
//!
//! # The statistic
//! Every tested band contributes `c = clamp(z − z₀, 0, z_cap − z₀)` (`z₀` =
//! [`CombScanConfig::z_floor`], `z_cap` the histogram-wide threshold): a band below `z₀`
//! adds nothing, and no single band, an impulse say, can add more than a band on the
//! threshold. A tooth at angle `x` takes the largest `c` within ± [`CombScanConfig::reach_deg`]
//! (at least one band: slip moves hits between passes, and the entry and exit of a spall lie
//! a band or two apart). For every fault, a comb `φ + t·α` (`t` = 0, 1, … across the covered
//! range) scores the sum of its teeth, counted only when at least two teeth contribute; `α`
//! runs over the fault's window of spacings ([`crate::matching::Hypotheses`], slip and contact
//! angle) in steps small enough that the last tooth moves by at most half a band, and `φ`
//! over every band of one period. The fault's score `S` is the best comb's.
//!
//! # Calibration: a permutation test
//! Under the null hypothesis (no comb) the tested bands' contributions are exchangeable, so
//! their positions are shuffled among the tested bands (untested bands stay empty) and the
//! same maximum is taken; the p-value of fault `f` is `(1 + #{S_null ≥ S}) / (1 + B)` over `B`
//! shuffles ([`CombScanConfig::permutations`]). The recording's own impulses and noise are in
//! every shuffle, so the test needs no model of them. Shuffling single bands splits a
//! spall's entry and exit into two values at random places, which gives the null more
//! chances and makes the test conservative. A fault whose shuffles beat its score
//! [`CombScanConfig::early_stop`] times is clearly not significant and its shuffles stop
//! there (a sequential test, Besag & Clifford 1991, *Biometrika* 78(2), 301–304).
//!
//! A fault is **significant** when `p ≤ α / 3` (α = [`CombScanConfig::false_alarm_probability`],
//! Bonferroni over the three faults). The scan is **decisive** for the fault of the smallest
//! p when that one is significant and its standardised score `(S − mean S_null) / sd S_null`
//! exceeds every other fault's by [`CombScanConfig::decisive_margin`]: the comb of one fault
//! always matches part of another's (two hits 80° apart fit no 43° comb, but two of three
//! teeth of an 86° comb do), so a significant p alone does not isolate.
//!
//! # Use in the verdict
//! [`crate::diagnose`] runs the scan after matching. Where the groups already name a fault,
//! the scan is reported beside it. Where they do not (`unidentified` or `none`), a decisive
//! scan names the fault, and a significant one that is not decisive turns `none` into
//! `unidentified`.
//!
//! # Cost
//! About `n_α · n` tooth lookups per fault and shuffle for `n` bands, with `n_α ≈ 0.06 n + 1`
//! at 3 % slip: 17 000 per shuffle for a 300° stroke at 1° bands. The shuffles of a fault are
//! capped so that it costs at most [`CombScanConfig::max_lookups`]; a fault that cannot get
//! enough shuffles to reach its significance level is not scanned ([`FaultCombScan::skipped`]).
//!
//! Hand-written: the scan is specific to the angle histogram; the shuffles use `rand_chacha`
//! with a fixed seed, so the result is reproducible.
//!
//! ```
//! use angle_diag::comb_scan::{scan, CombScanConfig};
//! use angle_diag::matching::{Hypotheses, MatchConfig};
//! use angle_diag::BearingGeometry;
//! let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
//! let hyp = Hypotheses::new(&g, &MatchConfig::default());
//! // 300 bands of 1° of noise-free z = 0, with faint hits one ball angle (42.95°) apart.
//! let mut z = vec![0.0; 300];
//! for t in 0..6 {
//!     z[(20.0 + 42.95 * t as f64).round() as usize] = 4.5;
//! }
//! let s = scan(&z, &vec![true; 300], 0.0, 1.0, &hyp, 6.0, &CombScanConfig::default());
//! assert_eq!(s.decisive, Some(angle_diag::FaultKind::Ball));
//! ```

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::bearing::FaultKind;
use crate::matching::{FaultAngle, Hypotheses, Verdict};

/// Comb-scan settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CombScanConfig {
    /// Whether the scan runs. Default true.
    pub enabled: bool,
    /// `z₀`: bands below it add nothing. Default 2.
    pub z_floor: f64,
    /// A tooth takes the best band within ± this, degrees (at least one band). Default 1.
    pub reach_deg: f64,
    /// Shuffles per fault (`B`). Default 999.
    pub permutations: usize,
    /// A fault's shuffles stop once this many beat its score. Default 20.
    pub early_stop: usize,
    /// α, family-wise over the three faults. Default 0.01.
    pub false_alarm_probability: f64,
    /// Standardised-score margin of the best fault over the others for a decisive scan.
    /// Default 2.
    pub decisive_margin: f64,
    /// Most tooth lookups per fault (observed scan and shuffles together). Default 10⁸
    /// (about a tenth of a second).
    pub max_lookups: f64,
    /// Seed of the shuffles.
    pub seed: u64,
}

impl Default for CombScanConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            z_floor: 2.0,
            reach_deg: 1.0,
            permutations: 999,
            early_stop: 20,
            false_alarm_probability: 0.01,
            decisive_margin: 2.0,
            max_lookups: 1e8,
            seed: 0x5eed_c0b5,
        }
    }
}

/// The scan of one fault.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultCombScan {
    /// The fault.
    pub fault: FaultKind,
    /// `S`: the best comb's sum of tooth contributions (0 when no comb has two teeth).
    pub score: f64,
    /// The best comb's spacing, degrees.
    pub spacing_deg: f64,
    /// Angles of the teeth that contributed, degrees.
    pub teeth_deg: Vec<f64>,
    /// Shuffles run.
    pub permutations: usize,
    /// `(1 + #{S_null ≥ S}) / (1 + shuffles)`.
    pub p_value: f64,
    /// `(S − mean S_null) / sd S_null` (0 without shuffles).
    pub standardised: f64,
    /// `p ≤ α / 3`.
    pub significant: bool,
    /// Why the fault was not scanned, if it was not.
    pub skipped: Option<String>,
}

/// The scan of all three faults.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CombScan {
    /// Outer race, inner race, ball ([`FaultKind::ALL`] order).
    pub faults: Vec<FaultCombScan>,
    /// The fault the scan isolates, if it is decisive (see the module docs).
    pub decisive: Option<FaultKind>,
    /// Whether any fault is significant.
    pub any_significant: bool,
    /// `α / 3`: a fault's p-value must not exceed it.
    pub p_threshold: f64,
    /// The standardised-score margin a decisive scan needs
    /// ([`CombScanConfig::decisive_margin`]).
    pub decisive_margin: f64,
}

impl CombScan {
    /// A scan that did not run (turned off, or nothing to scan).
    pub fn not_run(hyp: &Hypotheses, why: &str, cfg: &CombScanConfig) -> Self {
        Self {
            faults: hyp
                .faults
                .iter()
                .map(|h| FaultCombScan {
                    fault: h.fault,
                    score: 0.0,
                    spacing_deg: h.nominal_deg,
                    teeth_deg: Vec::new(),
                    permutations: 0,
                    p_value: 1.0,
                    standardised: 0.0,
                    significant: false,
                    skipped: Some(why.to_string()),
                })
                .collect(),
            decisive: None,
            any_significant: false,
            p_threshold: cfg.false_alarm_probability / 3.0,
            decisive_margin: cfg.decisive_margin,
        }
    }

    /// The scan of a fault.
    pub fn of(&self, kind: FaultKind) -> Option<&FaultCombScan> {
        self.faults.iter().find(|f| f.fault == kind)
    }
}

/// The verdict from the groups' verdict ([`crate::matching::MatchResult::verdict`]) and the
/// scan (see the module docs): where the groups name no fault, a decisive scan names it, and a
/// significant one turns `none` into `unidentified`.
pub fn combine(groups: Verdict, scan: &CombScan) -> Verdict {
    match (groups, scan.decisive) {
        (Verdict::None | Verdict::Unidentified, Some(f)) => f.into(),
        (Verdict::None, None) if scan.any_significant => Verdict::Unidentified,
        (v, _) => v,
    }
}

/// The spacings (in bands) a fault's combs are tried at.
fn spacings_bands(h: &FaultAngle, n: usize, bin_width_deg: f64) -> Vec<f64> {
    let lo = h.window_deg[0] / bin_width_deg;
    let hi = h.window_deg[1] / bin_width_deg;
    if lo <= 0.0 || !lo.is_finite() || !hi.is_finite() || hi < lo {
        return Vec::new();
    }
    // Intervals the longest comb spans; the last tooth may move half a band per step.
    let intervals = (n as f64 / lo).floor().max(1.0);
    let step = 0.5 / intervals;
    let count = ((hi - lo) / step).ceil() as usize + 1;
    (0..count).map(|i| (lo + i as f64 * step).min(hi)).collect()
}

/// Tooth lookups of one scan of a fault over `n` bands.
fn lookups(spacings: &[f64], n: usize) -> f64 {
    spacings
        .iter()
        .map(|&a| {
            let phases = a.ceil().max(1.0);
            phases * (n as f64 / a + 1.0)
        })
        .sum()
}

/// The best comb over `tooth` (the per-band tooth values): its score, spacing (bands) and
/// phase (bands).
fn best_comb(tooth: &[f64], spacings: &[f64]) -> (f64, f64, f64) {
    let n = tooth.len();
    let mut best = (0.0, spacings.first().copied().unwrap_or(0.0), 0.0);
    for &a in spacings {
        let phases = a.ceil().max(1.0) as usize;
        for p in 0..phases {
            let mut sum = 0.0;
            let mut teeth = 0;
            let mut pos = p as f64;
            while pos < n as f64 - 0.5 {
                // `pos ≥ 0`: rounds as `pos.round()` does, without the library call (a sixth of
                // the scan's time in a profile).
                let v = tooth[(pos + 0.5) as usize];
                if v > 0.0 {
                    sum += v;
                    teeth += 1;
                }
                pos += a;
            }
            if teeth >= 2 && sum > best.0 {
                best = (sum, a, p as f64);
            }
        }
    }
    best
}

/// Per-band tooth values: the largest contribution within ± `reach` bands.
fn tooth_values(c: &[f64], reach: usize, out: &mut Vec<f64>) {
    let n = c.len();
    out.clear();
    out.extend((0..n).map(|j| {
        let a = j.saturating_sub(reach);
        let b = (j + reach).min(n.saturating_sub(1));
        c[a..=b].iter().copied().fold(0.0, f64::max)
    }));
}

/// Scans the z-profile of a histogram (`z[k]` of band `k`, `tested[k]` whether it was
/// tested; bands `bin_width_deg` wide from `origin_deg`) for combs of every fault's
/// characteristic angle. `z_cap` is the histogram-wide significance threshold. See the module
/// docs.
pub fn scan(
    z: &[f64],
    tested: &[bool],
    origin_deg: f64,
    bin_width_deg: f64,
    hyp: &Hypotheses,
    z_cap: f64,
    cfg: &CombScanConfig,
) -> CombScan {
    let n = z.len().min(tested.len());
    if !cfg.enabled {
        return CombScan::not_run(hyp, "turned off", cfg);
    }
    if n < 3 || bin_width_deg <= 0.0 || !bin_width_deg.is_finite() {
        return CombScan::not_run(hyp, "too few bands", cfg);
    }
    let cap = (z_cap - cfg.z_floor).max(0.0);
    let c: Vec<f64> = (0..n)
        .map(|k| {
            if tested[k] && z[k].is_finite() {
                (z[k] - cfg.z_floor).clamp(0.0, cap)
            } else {
                0.0
            }
        })
        .collect();
    let reach = ((cfg.reach_deg / bin_width_deg).round() as usize).max(1);
    let tested_idx: Vec<usize> = (0..n).filter(|&k| tested[k]).collect();
    let p_threshold = cfg.false_alarm_probability / 3.0;
    // Shuffles needed for a p-value to reach the threshold.
    let needed = (1.0 / p_threshold).ceil() as usize;
    let mut observed = Vec::new();
    tooth_values(&c, reach, &mut observed);

    let mut faults = Vec::with_capacity(3);
    for (fi, h) in hyp.faults.iter().enumerate() {
        let spacings = spacings_bands(h, n, bin_width_deg);
        let work = lookups(&spacings, n);
        let budget = if work > 0.0 {
            ((cfg.max_lookups / work).floor() as usize).saturating_sub(1)
        } else {
            0
        };
        let shuffles = cfg.permutations.min(budget);
        // Too costly to calibrate: not even the observed comb is searched.
        let affordable = !spacings.is_empty() && shuffles + 1 >= needed;
        let (score, a, p) = if affordable {
            best_comb(&observed, &spacings)
        } else {
            (0.0, h.nominal_deg / bin_width_deg, 0.0)
        };
        let teeth_deg = if score > 0.0 {
            let mut t = Vec::new();
            let mut pos = p;
            while pos < n as f64 - 0.5 {
                let j = pos.round() as usize;
                if observed[j] > 0.0 {
                    // The band within reach that gave the tooth its value.
                    let lo = j.saturating_sub(reach);
                    let hi = (j + reach).min(n - 1);
                    let k = (lo..=hi)
                        .max_by(|&x, &y| c[x].total_cmp(&c[y]))
                        .unwrap_or(j);
                    t.push(origin_deg + (k as f64 + 0.5) * bin_width_deg);
                }
                pos += a;
            }
            t
        } else {
            Vec::new()
        };
        let mut fs = FaultCombScan {
            fault: h.fault,
            score,
            spacing_deg: a * bin_width_deg,
            teeth_deg,
            permutations: 0,
            p_value: 1.0,
            standardised: 0.0,
            significant: false,
            skipped: None,
        };
        if spacings.is_empty() {
            fs.skipped = Some("no spacing in the covered range".into());
        } else if shuffles + 1 < needed {
            fs.skipped = Some(format!(
                "too costly: {shuffles} shuffles fit the budget, {needed} are needed"
            ));
        } else if score > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ ((fi as u64 + 1) * 0x9e37_79b9));
            let mut shuffled = c.clone();
            let mut values: Vec<f64> = tested_idx.iter().map(|&k| c[k]).collect();
            let mut tooth = Vec::with_capacity(n);
            let (mut beat, mut run) = (0usize, 0usize);
            let (mut sum, mut sum_sq) = (0.0, 0.0);
            while run < shuffles && beat < cfg.early_stop.max(1) {
                // Fisher–Yates over the tested bands' contributions.
                for i in (1..values.len()).rev() {
                    let j = rng.random_range(0..=i);
                    values.swap(i, j);
                }
                for (&k, &v) in tested_idx.iter().zip(&values) {
                    shuffled[k] = v;
                }
                tooth_values(&shuffled, reach, &mut tooth);
                let (s, _, _) = best_comb(&tooth, &spacings);
                if s >= score {
                    beat += 1;
                }
                sum += s;
                sum_sq += s * s;
                run += 1;
            }
            fs.permutations = run;
            fs.p_value = (1 + beat) as f64 / (1 + run) as f64;
            let mean = sum / run.max(1) as f64;
            let var = (sum_sq / run.max(1) as f64 - mean * mean).max(0.0);
            fs.standardised = if var > 0.0 {
                (score - mean) / var.sqrt()
            } else if score > mean {
                f64::INFINITY
            } else {
                0.0
            };
            fs.significant = fs.p_value <= p_threshold;
        }
        faults.push(fs);
    }
    let any_significant = faults.iter().any(|f| f.significant);
    let decisive = faults
        .iter()
        .filter(|f| f.significant)
        .min_by(|a, b| {
            a.p_value
                .total_cmp(&b.p_value)
                .then(b.standardised.total_cmp(&a.standardised))
        })
        .filter(|best| {
            // NaN (both infinite) is not decisive.
            faults
                .iter()
                .filter(|f| f.fault != best.fault)
                .all(|f| best.standardised - f.standardised >= cfg.decisive_margin)
        })
        .map(|f| f.fault);
    CombScan {
        faults,
        decisive,
        any_significant,
        p_threshold,
        decisive_margin: cfg.decisive_margin,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matching::MatchConfig;
    use crate::BearingGeometry;
    use rand_distr::StandardNormal;

    /// The paper's bearing: outer race 102.0°, inner race 80.5°, ball 43.0° (both races).
    fn hyp() -> Hypotheses {
        let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
        Hypotheses::new(&g, &MatchConfig::default())
    }

    /// Every band tested, 1° bands from 0°, a threshold of z = 6, the default settings.
    fn scan_all(z: &[f64], h: &Hypotheses) -> CombScan {
        let tested = vec![true; z.len()];
        scan(z, &tested, 0.0, 1.0, h, 6.0, &CombScanConfig::default())
    }

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| rng.sample::<f64, _>(StandardNormal))
            .collect()
    }

    /// Adds `z_hit` at every tooth of a comb of `spacing_deg` from `start_deg`, moving each
    /// tooth by up to ± 1 band at random (slip).
    fn add_comb(z: &mut [f64], start_deg: f64, spacing_deg: f64, z_hit: f64, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xabc);
        let mut x = start_deg;
        while x < z.len() as f64 - 1.0 {
            let j = (x.round() as i64 + rng.random_range(-1i64..=1)).clamp(0, z.len() as i64 - 1);
            z[j as usize] += z_hit;
            x += spacing_deg;
        }
    }

    #[test]
    fn faint_hits_one_ball_angle_apart_isolate_the_ball() {
        let h = hyp();
        let ball = h.of(FaultKind::Ball).nominal_deg;
        let mut isolated = 0;
        for seed in 0..10 {
            // A 300° stroke at 1° bands; hits at z ≈ 4.5, below a threshold of 6, with 1 % slip.
            let mut z = noise(300, seed);
            add_comb(&mut z, 15.0 + seed as f64, ball * 1.01, 4.5, seed);
            let s = scan_all(&z, &h);
            if s.decisive == Some(FaultKind::Ball) {
                isolated += 1;
            }
            assert!(
                s.decisive.is_none() || s.decisive == Some(FaultKind::Ball),
                "seed {seed}: {s:?}"
            );
        }
        assert!(isolated >= 8, "isolated on {isolated} of 10 seeds");
    }

    #[test]
    fn an_outer_race_comb_is_told_from_the_others() {
        let h = hyp();
        let outer = h.of(FaultKind::OuterRace).nominal_deg;
        let mut isolated = 0;
        for seed in 0..10 {
            let mut z = noise(420, 100 + seed);
            add_comb(&mut z, 10.0 + 3.0 * seed as f64, outer, 5.0, seed);
            let s = scan_all(&z, &h);
            assert!(
                s.decisive.is_none() || s.decisive == Some(FaultKind::OuterRace),
                "seed {seed}: {s:?}"
            );
            isolated += usize::from(s.decisive == Some(FaultKind::OuterRace));
        }
        assert!(isolated >= 7, "isolated on {isolated} of 10 seeds");
    }

    #[test]
    fn noise_with_impulses_is_significant_at_about_the_nominal_rate() {
        // α = 0.01 over the three faults: about 1 in 100 noise records is significant. Allow
        // sampling error (≤ 4 of 100) but not a broken calibration.
        let h = hyp();
        let mut significant = 0;
        for seed in 0..100 {
            let mut z = noise(250, 1000 + seed);
            // A few strong impulses anywhere, as on a healthy record with knocks.
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..rng.random_range(0..6) {
                let j = rng.random_range(0..250);
                z[j] += rng.random_range(5.0..40.0);
            }
            let s = scan_all(&z, &h);
            significant += usize::from(s.any_significant);
        }
        assert!(
            significant <= 4,
            "{significant} of 100 noise records significant"
        );
    }

    #[test]
    fn one_strong_group_is_not_a_comb() {
        let h = hyp();
        for seed in 0..10 {
            let mut z = noise(300, 2000 + seed);
            // Entry and exit of one spall, far above any threshold.
            z[140] += 40.0;
            z[143] += 25.0;
            let s = scan_all(&z, &h);
            assert!(!s.any_significant, "seed {seed}: {s:?}");
        }
    }

    #[test]
    fn untested_bands_add_nothing_and_teeth_are_reported_from_the_origin() {
        let h = hyp();
        let ball = h.of(FaultKind::Ball).nominal_deg;
        let mut z = vec![0.0; 300];
        let mut tested = vec![true; 300];
        for t in 0..6 {
            z[(20.0 + ball * t as f64).round() as usize] = 4.5;
        }
        let from_origin =
            |tested: &[bool]| scan(&z, tested, -150.0, 1.0, &h, 6.0, &CombScanConfig::default());
        let s = from_origin(&tested);
        let b = s.of(FaultKind::Ball).unwrap();
        assert_eq!(s.decisive, Some(FaultKind::Ball));
        assert_eq!(b.teeth_deg.len(), 6);
        assert!(
            (b.teeth_deg[0] - (-150.0 + 20.5)).abs() < 1e-9,
            "{:?}",
            b.teeth_deg
        );
        // The same bands untested: nothing to scan.
        for t in 0..6 {
            tested[(20.0 + ball * t as f64).round() as usize] = false;
        }
        let s = from_origin(&tested);
        assert!(!s.any_significant);
        assert_eq!(s.of(FaultKind::Ball).unwrap().score, 0.0);
    }

    #[test]
    fn a_scan_over_budget_is_skipped_and_says_why() {
        let h = hyp();
        let z = noise(300, 5);
        let cfg = CombScanConfig {
            max_lookups: 1e4,
            ..CombScanConfig::default()
        };
        let s = scan(&z, &[true; 300], 0.0, 1.0, &h, 6.0, &cfg);
        assert!(s.faults.iter().all(|f| f.skipped.is_some()), "{s:?}");
        // Not even the observed comb was searched: it would cost as much as one shuffle.
        assert!(s
            .faults
            .iter()
            .all(|f| f.score == 0.0 && f.teeth_deg.is_empty()));
        assert!(!s.any_significant);
        let off = CombScanConfig {
            enabled: false,
            ..CombScanConfig::default()
        };
        let s = scan(&z, &[true; 300], 0.0, 1.0, &h, 6.0, &off);
        assert_eq!(s.faults[0].skipped.as_deref(), Some("turned off"));
    }

    #[test]
    fn the_spacing_grid_moves_the_last_tooth_by_at_most_half_a_band() {
        let h = hyp();
        for f in &h.faults {
            for n in [50, 300, 2000] {
                let s = spacings_bands(f, n, 1.0);
                assert!((s[0] - f.window_deg[0]).abs() < 1e-12);
                assert!((s[s.len() - 1] - f.window_deg[1]).abs() < 1e-12);
                let intervals = (n as f64 / f.window_deg[0]).floor().max(1.0);
                for w in s.windows(2) {
                    assert!((w[1] - w[0]) * intervals <= 0.5 + 1e-9);
                }
            }
        }
    }

    #[test]
    fn best_comb_matches_a_brute_force_search_over_tooth_sets() {
        // The slow reference: every spacing of the grid, every phase, teeth summed one by
        // one from an explicit list of positions.
        let h = hyp();
        let f = h.of(FaultKind::Ball);
        for seed in 0..5 {
            let z = noise(200, 300 + seed);
            let c: Vec<f64> = z.iter().map(|v| (v - 1.0).clamp(0.0, 3.0)).collect();
            let mut tooth = Vec::new();
            tooth_values(&c, 1, &mut tooth);
            let spacings = spacings_bands(f, 200, 1.0);
            let (fast, _, _) = best_comb(&tooth, &spacings);
            let mut slow = 0.0f64;
            for &a in &spacings {
                for p in 0..(a.ceil() as usize) {
                    let positions: Vec<usize> = (0..)
                        .map(|t| p as f64 + t as f64 * a)
                        .take_while(|&x| x < 199.5)
                        .map(|x| x.round() as usize)
                        .collect();
                    let vals: Vec<f64> = positions
                        .iter()
                        .map(|&j| {
                            let lo = j.saturating_sub(1);
                            let hi = (j + 1).min(199);
                            (lo..=hi).map(|k| c[k]).fold(0.0, f64::max)
                        })
                        .filter(|&v| v > 0.0)
                        .collect();
                    if vals.len() >= 2 {
                        slow = slow.max(vals.iter().sum());
                    }
                }
            }
            assert!((fast - slow).abs() < 1e-9, "seed {seed}: {fast} vs {slow}");
        }
    }
}
