//! Matching group spacings to the fault characteristic angles, and the verdict.
//!
//! # Expected spacings: a window per fault
//! A fault of characteristic angle α is struck every α of shaft rotation only under pure rolling
//! at the nominal contact angle ψ. Two effects move the spacing, and both are modelled
//! explicitly as a *window* `[α_lo, α_hi]` of spacings per fault ([`Hypotheses`]):
//!
//! - **Cage slip.** The cage lags the shaft: `dθ_cage = FTF (1 − s) dθ_shaft` with
//!   `0 ≤ s ≤` [`MatchConfig::slip_fraction`] (the model of [`crate::synth`]; slip at low speed
//!   and light load is what the paper's abstract calls predominant). The balls then pass a point
//!   of the outer race less often, so the outer-race spacing grows by `1 / (1 − s)`; they pass a
//!   point of the inner race (which turns with the shaft at the rate `1 − FTF (1 − s)` relative
//!   to the cage) more often, so the inner-race spacing shrinks by
//!   `(1 − FTF) / (1 − FTF + FTF s)`. A ball's spin follows the race it keeps rolling on: the
//!   inner race (the inner-race factor) or the outer race (the outer-race factor); the ball's
//!   window is the union of both.
//! - **Contact angle.** Every angle depends on `d cos ψ / D` (see [`crate::bearing`]). When ψ is
//!   only known to ±δψ ([`MatchConfig::contact_angle_uncertainty_deg`], e.g. for an *estimated*
//!   catalogue entry, or an angular-contact bearing whose load changes ψ) the window spans the
//!   angles at `|ψ| − δψ` and `|ψ| + δψ` (cos ψ is monotonic on [0°, 90°], so the ends suffice).
//!
//! Both grow with the angle travelled: a spacing of `k` intervals has the window
//! `[k α_lo, k α_hi]`.
//!
//! # Pair scores
//! For every pair of groups (not only neighbours) and every fault, the spacing `s` is compared
//! with the windows of the multiples `k = 1 … max_multiple` (hits outside the load zone can be
//! missing, so a gap of two or three intervals is still evidence, but weaker). With `δ` the
//! distance from `s` to the window (0 inside) and `σ = base_tolerance_deg / 2` (band
//! quantisation and centre error), the pair score is
//!
//! `exp(−½ (δ / σ)²) / k`,
//!
//! best over `k`. A pair is *within tolerance* when `δ ≤ base_tolerance_deg`. The spacing of two
//! groups is measured centre to centre; when one of them shows a single peak (its weaker entry or
//! exit fell below the threshold), its centre is off by half the spall width, so the
//! first-to-first and last-to-last spacings are tried as well and the best kept: the peak that
//! was seen still lies one characteristic angle from its twin. Pair scores are the evidence
//! of the spacing table; the verdict weighs the comb (below).
//!
//! # Missing intermediate hits
//! A multiple `k ≥ 2` predicts `k − 1` hits in between. When such an angle lies in the covered
//! range and no group is within the tolerance of it, the pair score is multiplied, for each
//! missing hit, by a factor that follows the physics of the fault:
//! - outer race, 0.25: the spall is fixed in the load zone and every ball hits it at the same
//!   load, so a missing hit speaks strongly against the hypothesis;
//! - ball, 0.4: the spall moves with the cage, only about FTF × 43° between hits, so the load
//!   barely changes from one hit to the next;
//! - inner race, 0.85: the spall turns with the shaft, 80° further round the bearing at every
//!   hit, and often out of the load zone, so hits are expected to be missing.
//!
//! # A lone group the record should have seen again
//! The paper's "one group: a fault of unknown type" holds for a stroke too short to show the
//! next hit. Every fault strikes again, at about the same load, after a spacing of its own
//! ([`FaultAngle::repeat_multiple`]): the outer race after one interval (the spall is fixed
//! in the load zone, every ball meets it at the same load), a ball after two (the same race
//! one ball turn later, the ball FTF × 86° further round the bearing), the inner race after
//! the first multiple that brings the spall back within 45° of the same place (4 × 80.5° =
//! 322° for the paper's bearing: the spall is loaded about once a turn). On one side the
//! load is the same or higher. When the covered range holds those windows on *both* sides
//! for *all three* faults and neither the histogram nor the targeted companion search
//! ([`crate::companion`], which searches the multiples up to `max_multiple`) found a hit
//! there, the group is one transient, not a fault: the verdict is [`Verdict::None`], and
//! [`MatchResult::unrepeated_deg`] lists the spacings checked. A fault whose repeat multiple
//! exceeds `max_multiple` (an inner race whose spall takes more than four intervals to come
//! back) keeps the paper's rule. In practice this is a one-way record of a few turns with
//! a single impulse in its middle (sim-dev 2000048: one group over 966° of rotation).
//!
//! # Comb evidence: the score of a fault
//! Pair scores say which spacings fit; the *score* of a fault weighs all groups at once. Its
//! hits lie on a comb `φ + t·α` (integer teeth `t`, spacing `α` inside the fault's window),
//! with teeth missing where the load is low, and the other groups are spurious. For every
//! fault the search tries every pair of groups as two teeth `k = 1, 2, …` apart, by their
//! centres or, with `h` half the narrowest entry–exit width seen, by a lone peak ± h (its
//! twin stayed below the threshold) or a wide group's first peak + h and last peak − h (an
//! extra peak on one side moved its centre); it assigns
//! every group to the nearest tooth within `base_tolerance_deg` τ, refits `φ` and `α` by
//! least squares and keeps the comb with the most evidence:
//!
//! `E = (m − 1) ln(α / 2τ) + n_miss ln μ − ln(1 + (α_hi − α_lo) T / 2τ) − ln(n(n − 1)/2)`
//!
//! (plus the width term of the next section) with `m` groups on the comb, `n_miss` covered
//! teeth between its ends without a group, `μ` the fault's missing-hit factor, `T` teeth
//! spanned and `n` groups in all. It is the log of a likelihood ratio against groups placed
//! at random: after the first, each group on a tooth had the chance `2τ/α` of being there by
//! accident; each covered but empty tooth costs what the physics makes it cost (above); the
//! last two terms pay for the search, over the
//! distinguishable spacings in the window and over the pairs that could anchor a comb (the
//! look-elsewhere effect: a chance comb is easy among many groups).
//!
//! **Known optimism among many groups (measured, not changed).** The members past the two
//! anchors are counted as if they had been named in advance; a comb through many scattered
//! groups collects some by chance, which the binomial tail `P(K ≥ m − 2)`, `K ~ Binomial(n − 2,
//! 2τ/α)`, would charge. Of 400 draws of 18 groups uniform over 1000° of the paper's bearing,
//! 81 reach 2 nats as `E` stands, 1 with the tail. Built and measured (session 22): on the
//! dev slices of seeds 1000–1599, 3700–3999 and 4600–4899 it fixed no false alarm (the
//! healthy records' combs of six of 19 groups kept 2.15 nats) and made seven faults'
//! verdicts worse on records of 6–19 groups (five isolations lost, three of them to `none`;
//! two `unidentified` → `none`), against two wrong types and one type of a case that cannot
//! be isolated turned `unidentified`; so it was not kept. Above 40 groups, combs
//! are anchored only on pairs of near neighbours (8 by angle) at most 8 teeth apart, which
//! bounds the work on a long record full of impulses; the cost term is kept as it is, so
//! the evidence stays conservative. [`CombEvidence`] gives
//! the comb: its groups, their tooth indices, the fitted spacing, the apparent slip (fitted
//! over nominal, minus one), the RMS residual, the covered teeth with no group, and the
//! groups it leaves unexplained. The score of a fault is `max(E, 0)`.
//!
//! # Spall widths
//! One spall gives every hit of its fault the same entry–exit width, in shaft angle (the
//! shaft turns `w / FTF` for an outer-race spall of arc `w` to pass under a ball, and so on),
//! up to the slip between passes and the band quantisation. Two groups placed at random
//! rarely agree: a width is one of about `W / 2δ` distinguishable values between 0 and the
//! merge distance `W` ([`MatchConfig::max_width_deg`]), `δ` =
//! [`MatchConfig::width_tolerance_deg`]. So `E` gains `(a − 1) ln(W / 2δ)`, with `a` the
//! largest number of the comb's resolved members (groups of two or more peaks) whose widths
//! agree within `δ` of one of them. A lone peak (its twin below the threshold) says nothing
//! about the width and adds nothing; nor does a width that disagrees cost anything, since an
//! extra peak (ringing, an impulse) widens a group. On the dev set (300 cases) this took
//! isolation from 0.60 to 0.61 (two outer-race faults whose two resolved groups competed
//! with a pair of a resolved group and a weak lone peak), with no other verdict changed.
//!
//! # Verdict
//! - no group: [`Verdict::None`];
//! - groups none of which was seen to recur (none [`Recurrence::Verified`]): on a record that
//!   tests recurrence, groups at the unchecked ends of strokes, or seen on one pass only of
//!   three or more (see [`crate::peaks`], "Recurrence of a peak"); on one that cannot (one-way
//!   rotation, a single pass: [`Recurrence::Untestable`]), two or more groups seen in the
//!   histogram (a lone group with the companions of [`crate::companion`] keeps the rules
//!   below). Each could be a one-off impulse, so only a comb can show a fault: the fault
//!   with the most evidence if it reaches [`MatchConfig::unchecked_min_evidence`] and beats
//!   the runner-up by the margin, [`Verdict::Unidentified`] if it reaches it without the
//!   margin, else [`Verdict::None`].
//!   (On the dev set, 300 cases, holding one-way and one-pass records to this rule too took
//!   false alarms from 0.15 to 0.10, at a cost of detection 0.81 → 0.79 and isolation 0.58 →
//!   0.57: pairs of hits seen once, which chance pairs of impulses match as often.)
//! - one group: [`Verdict::Unidentified`] (a fault is present, its type cannot be isolated —
//!   paper section VI), unless the record should have seen it again (next section);
//! - otherwise the fault with the most evidence, if it reaches
//!   [`MatchConfig::min_evidence`] and beats the runner-up by
//!   [`MatchConfig::decisive_margin`]; else [`Verdict::Unidentified`].
//!
//! ```
//! use angle_diag::bearing::BearingGeometry;
//! use angle_diag::matching::{match_groups, GroupExtent, MatchConfig, Verdict};
//! let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
//! let groups = [GroupExtent::point(30.0), GroupExtent::point(132.0)];
//! let r = match_groups(&groups, &g.characteristic_angles_deg(), &[], &MatchConfig::default());
//! assert_eq!(r.verdict, Verdict::OuterRace);
//! ```

use serde::Serialize;

use crate::bearing::{BearingGeometry, CharacteristicAngles, FaultKind};
use crate::peaks::Recurrence;

/// Matching settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MatchConfig {
    /// Tolerance outside the window of expected spacings, degrees: band quantisation and centre
    /// error. Default 1.5.
    pub base_tolerance_deg: f64,
    /// Largest cage slip fraction `s` allowed (see the module docs): the window of expected
    /// spacings spans `0 ≤ s ≤ slip_fraction`. Default 0.03 (3 % slip).
    pub slip_fraction: f64,
    /// Uncertainty of the contact angle, ± degrees: widens the window of expected spacings.
    /// Default 0 (the contact angle is known).
    pub contact_angle_uncertainty_deg: f64,
    /// Largest multiple of the characteristic angle considered. Default 4.
    pub max_multiple: u32,
    /// A fault needs at least this comb evidence (natural log of the likelihood ratio, see the
    /// module docs) to be named. Default 1.0: two groups one outer-race angle apart, on an
    /// otherwise empty record, are enough (about 2.6); the same pair among seven groups is not.
    pub min_evidence: f64,
    /// The best evidence must exceed the runner-up's by this much (natural log). Default
    /// ln 3 ≈ 1.1: the best comb is three times likelier.
    pub decisive_margin: f64,
    /// When no group was seen to recur (none [`Recurrence::Verified`]: at the ends of strokes,
    /// on two passes in one direction, or, with two or more groups seen in the histogram, on
    /// a record that cannot test recurrence: one-way rotation, one pass), a one-off impulse
    /// cannot be told from a hit by its group; only a comb can show a fault. The verdict is
    /// then `none` unless the best comb reaches this evidence (natural log). A lone
    /// untestable group, with or without companions, keeps the ordinary rules. Default 2.0:
    /// about 7 times likelier than chance; two or three impulses that happen to fit a comb
    /// among several reach 0.5–1.5.
    pub unchecked_min_evidence: f64,
    /// Score factors for each covered but missing intermediate hit: outer race, inner race,
    /// ball. Default [0.25, 0.85, 0.4] (see the module docs).
    pub missing_hit_factor: [f64; 3],
    /// Entry–exit widths of two groups agree when they differ by at most this, degrees (see
    /// the module docs on spall widths). Default 1.5: one band of 1° either way, and slip.
    pub width_tolerance_deg: f64,
    /// The widest a group of an entry and an exit peak can be, degrees: the peak finding's
    /// merge distance, which [`crate::diagnose`] sets. Default 12 (that of
    /// [`crate::peaks::PeakConfig`]).
    pub max_width_deg: f64,
}

impl Default for MatchConfig {
    fn default() -> Self {
        Self {
            base_tolerance_deg: 1.5,
            slip_fraction: 0.03,
            contact_angle_uncertainty_deg: 0.0,
            max_multiple: 4,
            min_evidence: 1.0,
            decisive_margin: 3f64.ln(),
            unchecked_min_evidence: 2.0,
            missing_hit_factor: [0.25, 0.85, 0.4],
            width_tolerance_deg: 1.5,
            max_width_deg: 12.0,
        }
    }
}

/// The outcome of a diagnosis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Outer-race fault.
    OuterRace,
    /// Inner-race fault.
    InnerRace,
    /// Rolling-element fault.
    Ball,
    /// No significant peak group: no fault seen.
    None,
    /// A fault is present but its type cannot be isolated.
    Unidentified,
}

impl Verdict {
    /// The snake-case name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::OuterRace => "outer_race",
            Verdict::InnerRace => "inner_race",
            Verdict::Ball => "ball",
            Verdict::None => "none",
            Verdict::Unidentified => "unidentified",
        }
    }

    /// The fault kind named, if any.
    pub fn fault(self) -> Option<FaultKind> {
        match self {
            Verdict::OuterRace => Some(FaultKind::OuterRace),
            Verdict::InnerRace => Some(FaultKind::InnerRace),
            Verdict::Ball => Some(FaultKind::Ball),
            _ => None,
        }
    }
}

impl From<FaultKind> for Verdict {
    fn from(k: FaultKind) -> Self {
        match k {
            FaultKind::OuterRace => Verdict::OuterRace,
            FaultKind::InnerRace => Verdict::InnerRace,
            FaultKind::Ball => Verdict::Ball,
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The spacings one fault kind can produce between consecutive hits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FaultAngle {
    /// The fault kind.
    pub fault: FaultKind,
    /// Characteristic angle at the nominal contact angle without slip, degrees.
    pub nominal_deg: f64,
    /// Smallest and largest spacing under the slip and contact-angle ranges, degrees.
    pub window_deg: [f64; 2],
}

impl FaultAngle {
    /// The window of `k` intervals, degrees.
    pub fn window_of(&self, k: u32) -> [f64; 2] {
        let k = f64::from(k);
        [k * self.window_deg[0], k * self.window_deg[1]]
    }

    /// Half the width of the one-interval window, degrees.
    pub fn half_width_deg(&self) -> f64 {
        0.5 * (self.window_deg[1] - self.window_deg[0])
    }

    /// The multiple at which a fault struck once must strike again at about the same load, if
    /// there is one up to `max_multiple` (see the module docs, "A lone group the record should
    /// have seen again"): outer race 1 (the spall is fixed, every ball strikes it at the same
    /// load); ball 2 (the same race again, one ball turn later, the ball FTF × 86° further round
    /// the bearing); inner race the first k with k·α within 45° of a whole turn (the spall back
    /// near the same place in the load zone).
    pub fn repeat_multiple(&self, max_multiple: u32) -> Option<u32> {
        let k = match self.fault {
            FaultKind::OuterRace => 1,
            FaultKind::Ball => 2,
            FaultKind::InnerRace => (1..=max_multiple).find(|&k| {
                let turned = (f64::from(k) * self.nominal_deg).rem_euclid(360.0);
                turned.min(360.0 - turned) <= 45.0
            })?,
        };
        (k <= max_multiple).then_some(k)
    }
}

/// The three fault hypotheses with their windows of expected spacings (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Hypotheses {
    /// Outer race, inner race, ball (both races), in [`FaultKind::ALL`] order.
    pub faults: [FaultAngle; 3],
}

impl Hypotheses {
    /// Windows from the bearing geometry: cage slip `0 … cfg.slip_fraction` and contact angle
    /// `|ψ| ± cfg.contact_angle_uncertainty_deg`.
    pub fn new(geometry: &BearingGeometry, cfg: &MatchConfig) -> Self {
        let nominal = geometry.characteristic_angles_deg();
        let psi = geometry.contact_angle_rad.abs().to_degrees();
        let du = cfg.contact_angle_uncertainty_deg.abs();
        let psis = [(psi - du).max(0.0), psi, (psi + du).min(89.0)];
        let s = cfg.slip_fraction.clamp(0.0, 0.5);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in psis {
            let g = BearingGeometry {
                contact_angle_rad: p.to_radians(),
                ..*geometry
            };
            let a = g.characteristic_angles_deg();
            let ftf = g.orders().ftf;
            // Spacing factors at slip 0 and at the largest slip (both are monotonic in s).
            let outer = 1.0 / (1.0 - s);
            let inner = (1.0 - ftf) / (1.0 - ftf + ftf * s);
            let cands = [
                [a.outer_race, a.outer_race * outer],
                [a.inner_race * inner, a.inner_race],
                [a.ball * inner.min(outer), a.ball * inner.max(outer)],
            ];
            for i in 0..3 {
                lo[i] = lo[i].min(cands[i][0]).min(cands[i][1]);
                hi[i] = hi[i].max(cands[i][0]).max(cands[i][1]);
            }
        }
        let mk = |i: usize, kind: FaultKind| FaultAngle {
            fault: kind,
            nominal_deg: nominal.of(kind),
            window_deg: [lo[i], hi[i]],
        };
        Self {
            faults: [
                mk(0, FaultKind::OuterRace),
                mk(1, FaultKind::InnerRace),
                mk(2, FaultKind::Ball),
            ],
        }
    }

    /// Windows without the geometry: `α (1 ± slip_fraction)` around each angle (the contact
    /// angle is taken as known).
    pub fn symmetric(angles: &CharacteristicAngles, cfg: &MatchConfig) -> Self {
        let s = cfg.slip_fraction.abs();
        let mk = |kind: FaultKind| {
            let a = angles.of(kind);
            FaultAngle {
                fault: kind,
                nominal_deg: a,
                window_deg: [a * (1.0 - s), a * (1.0 + s)],
            }
        };
        Self {
            faults: FaultKind::ALL.map(mk),
        }
    }

    /// The hypothesis of a fault kind.
    pub fn of(&self, kind: FaultKind) -> &FaultAngle {
        &self.faults[FaultKind::ALL
            .iter()
            .position(|&k| k == kind)
            .expect("ALL holds every kind")]
    }
}

/// Where a group lies: its first and last peak, degrees, and whether it was seen to recur.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GroupExtent {
    /// First (lowest-angle) peak, degrees.
    pub first_deg: f64,
    /// Last (highest-angle) peak, degrees.
    pub last_deg: f64,
    /// Whether a recurrence check passed ([`crate::peaks::Recurrence`]).
    pub recurrence: Recurrence,
    /// Found by the targeted search around a lone group ([`crate::companion`]) rather than
    /// seen in the histogram.
    pub companion: bool,
}

impl GroupExtent {
    /// A group of one peak, seen to recur.
    pub fn point(angle_deg: f64) -> Self {
        Self::span(angle_deg, angle_deg)
    }

    /// A group from its first to its last peak, seen to recur.
    pub fn span(first_deg: f64, last_deg: f64) -> Self {
        Self {
            first_deg,
            last_deg,
            recurrence: Recurrence::Verified,
            companion: false,
        }
    }

    /// The same group, with another recurrence status.
    pub fn with_recurrence(self, recurrence: Recurrence) -> Self {
        Self { recurrence, ..self }
    }

    /// The same group, marked as a companion.
    pub fn as_companion(self) -> Self {
        Self {
            companion: true,
            ..self
        }
    }

    /// Midpoint, degrees.
    pub fn centre_deg(&self) -> f64 {
        0.5 * (self.first_deg + self.last_deg)
    }
}

/// One pair of groups compared with one fault kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpacingMatch {
    /// Index of the first group.
    pub first: usize,
    /// Index of the second group.
    pub second: usize,
    /// The fault kind compared with.
    pub fault: FaultKind,
    /// Measured spacing, degrees (the best of centre, first-peak and last-peak spacing).
    pub spacing_deg: f64,
    /// The multiple of the characteristic angle that fits best.
    pub multiple: u32,
    /// `multiple ×` the nominal characteristic angle, degrees.
    pub expected_deg: f64,
    /// `spacing − expected`, degrees.
    pub error_deg: f64,
    /// The window of expected spacings at this multiple (slip and contact angle), degrees.
    pub window_deg: [f64; 2],
    /// Distance from the spacing to the window (0 inside), degrees.
    pub distance_deg: f64,
    /// Half the window plus the base tolerance: how far from the window's middle a spacing
    /// may lie and still count as within tolerance, degrees.
    pub tolerance_deg: f64,
    /// Pair score in [0, 1], after the missing-hit factors.
    pub score: f64,
    /// Covered intermediate hits that the multiple predicts and no group shows.
    pub missing_hits: u32,
}

impl SpacingMatch {
    /// True when the spacing lies within the base tolerance of the window.
    pub fn within_tolerance(&self, cfg: &MatchConfig) -> bool {
        self.distance_deg <= cfg.base_tolerance_deg
    }
}

/// A fault hypothesis and its total score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FaultScore {
    /// The fault kind.
    pub fault: FaultKind,
    /// Comb evidence: natural log of the likelihood ratio of the best comb against groups at
    /// random, at least 0 (see the module docs).
    pub score: f64,
    /// Pairs whose spacing is within tolerance.
    pub pairs_within_tolerance: usize,
}

/// The comb of one fault kind that explains the most groups (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CombEvidence {
    /// The fault kind.
    pub fault: FaultKind,
    /// The groups on the comb, by angle (indices into the groups).
    pub groups: Vec<usize>,
    /// Tooth index of each of those groups (the first is 0).
    pub teeth: Vec<i64>,
    /// The pairs within tolerance that link them, [first, second].
    pub pairs: Vec<[usize; 2]>,
    /// Least-squares spacing of the comb, degrees (None with fewer than two groups).
    pub spacing_deg: Option<f64>,
    /// The nominal characteristic angle, degrees.
    pub nominal_deg: f64,
    /// `spacing / nominal − 1`: the apparent slip (negative for a short spacing).
    pub apparent_slip: Option<f64>,
    /// RMS distance of the groups from the fitted comb, degrees.
    pub residual_deg: Option<f64>,
    /// Covered teeth between the first and the last with no group.
    pub missing_teeth: usize,
    /// Groups not on the comb.
    pub unexplained_groups: usize,
}

/// The result of matching.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MatchResult {
    /// The verdict.
    pub verdict: Verdict,
    /// Scores of every fault kind, best first.
    pub scores: Vec<FaultScore>,
    /// Every pair against every fault kind, by pair then fault (in [`FaultKind::ALL`] order).
    pub matches: Vec<SpacingMatch>,
    /// The comb of every fault kind, in [`FaultKind::ALL`] order.
    pub combs: Vec<CombEvidence>,
    /// The hypotheses the groups were matched against.
    pub hypotheses: Hypotheses,
    /// A lone group where every fault would have struck again within the covered range, on
    /// both sides, and nothing was seen: the repeat spacing checked for each fault, in
    /// [`FaultKind::ALL`] order, degrees (see the module docs). Empty otherwise.
    pub unrepeated_deg: Vec<f64>,
}

impl MatchResult {
    /// The comb evidence of a fault kind.
    pub fn comb(&self, kind: FaultKind) -> Option<&CombEvidence> {
        self.combs.iter().find(|c| c.fault == kind)
    }

    /// The score of a fault kind.
    pub fn score_of(&self, kind: FaultKind) -> f64 {
        self.scores
            .iter()
            .find(|s| s.fault == kind)
            .map_or(0.0, |s| s.score)
    }
}

/// The best multiple for one spacing against one hypothesis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpacingScore {
    /// Multiple of the characteristic angle.
    pub multiple: u32,
    /// The window of that multiple, degrees.
    pub window_deg: [f64; 2],
    /// Distance from the spacing to the window (0 inside), degrees.
    pub distance_deg: f64,
    /// Score in [0, 1]: `exp(−½ (distance / σ)²) / multiple`, σ = base tolerance / 2.
    pub score: f64,
}

/// Scores one spacing against one hypothesis (before the missing-hit factors).
pub fn score_spacing(spacing_deg: f64, h: &FaultAngle, cfg: &MatchConfig) -> SpacingScore {
    let s = spacing_deg.abs();
    let sigma = (cfg.base_tolerance_deg / 2.0).max(1e-9);
    let mut best = SpacingScore {
        multiple: 1,
        window_deg: h.window_of(1),
        distance_deg: f64::INFINITY,
        score: -1.0,
    };
    for k in 1..=cfg.max_multiple.max(1) {
        let w = h.window_of(k);
        let d = (w[0] - s).max(s - w[1]).max(0.0);
        let score = (-0.5 * (d / sigma).powi(2)).exp() / f64::from(k);
        if score > best.score {
            best = SpacingScore {
                multiple: k,
                window_deg: w,
                distance_deg: d,
                score,
            };
        }
    }
    best
}

/// Matches groups against the characteristic angles, with windows
/// [`Hypotheses::symmetric`]. See [`match_hypotheses`].
pub fn match_groups(
    groups: &[GroupExtent],
    angles: &CharacteristicAngles,
    covered: &[[f64; 2]],
    cfg: &MatchConfig,
) -> MatchResult {
    match_hypotheses(groups, &Hypotheses::symmetric(angles, cfg), covered, cfg)
}

/// Matches groups against the hypotheses. `covered` lists the angle intervals `[lo, hi]`
/// (degrees) where a hit would have been seen; with an empty slice no intermediate hit counts as
/// missing.
pub fn match_hypotheses(
    groups: &[GroupExtent],
    hyp: &Hypotheses,
    covered: &[[f64; 2]],
    cfg: &MatchConfig,
) -> MatchResult {
    let is_covered = |a: f64| covered.iter().any(|c| a >= c[0] && a <= c[1]);
    let seen_near = |at: f64, tol: f64| {
        groups
            .iter()
            .any(|g| (g.centre_deg() - at).abs() <= tol + 0.5 * (g.last_deg - g.first_deg))
    };
    let mut matches = Vec::new();
    let mut scores: Vec<FaultScore> = FaultKind::ALL
        .iter()
        .map(|&fault| FaultScore {
            fault,
            score: 0.0,
            pairs_within_tolerance: 0,
        })
        .collect();
    for i in 0..groups.len() {
        for j in i + 1..groups.len() {
            let (a, b) = (groups[i], groups[j]);
            let single = a.first_deg == a.last_deg || b.first_deg == b.last_deg;
            let centre = (b.centre_deg() - a.centre_deg()).abs();
            let candidates = if single {
                vec![
                    centre,
                    (b.first_deg - a.first_deg).abs(),
                    (b.last_deg - a.last_deg).abs(),
                ]
            } else {
                vec![centre]
            };
            let (lo, hi) = if a.centre_deg() <= b.centre_deg() {
                (a, b)
            } else {
                (b, a)
            };
            for (fi, (h, fs)) in hyp.faults.iter().zip(scores.iter_mut()).enumerate() {
                let (s, best) = candidates
                    .iter()
                    .map(|&s| (s, score_spacing(s, h, cfg)))
                    .max_by(|x, y| x.1.score.total_cmp(&y.1.score))
                    .expect("at least one candidate");
                let k = best.multiple;
                let mut score = best.score;
                // Hits the multiple predicts in between: covered, and no group there?
                let step = (hi.centre_deg() - lo.centre_deg()) / f64::from(k);
                let mut missing = 0;
                for m in 1..k {
                    let at = lo.centre_deg() + f64::from(m) * step;
                    let tol = cfg.base_tolerance_deg + f64::from(m) * h.half_width_deg();
                    if !seen_near(at, tol) && is_covered(at) {
                        score *= cfg.missing_hit_factor[fi];
                        missing += 1;
                    }
                }
                let m = SpacingMatch {
                    first: i,
                    second: j,
                    fault: h.fault,
                    spacing_deg: s,
                    multiple: k,
                    expected_deg: f64::from(k) * h.nominal_deg,
                    error_deg: s - f64::from(k) * h.nominal_deg,
                    window_deg: best.window_deg,
                    distance_deg: best.distance_deg,
                    tolerance_deg: cfg.base_tolerance_deg
                        + 0.5 * (best.window_deg[1] - best.window_deg[0]),
                    score,
                    missing_hits: missing,
                };
                if m.within_tolerance(cfg) {
                    fs.pairs_within_tolerance += 1;
                }
                matches.push(m);
            }
        }
    }
    let mut combs: Vec<CombEvidence> = Vec::with_capacity(3);
    for (fi, (h, fs)) in hyp.faults.iter().zip(scores.iter_mut()).enumerate() {
        let (c, evidence) = fit_comb(groups, h, fi, &matches, &is_covered, cfg);
        fs.score = evidence;
        combs.push(c);
    }
    scores.sort_by(|a, b| b.score.total_cmp(&a.score));
    // Groups the record could have seen recur, and none did: a comb must show the fault.
    let unverified = !groups.iter().any(|g| g.recurrence == Recurrence::Verified)
        && groups.iter().any(|g| g.recurrence == Recurrence::Unchecked);
    let (best, second) = (scores[0], scores[1].score);
    let decisive = best.score - second >= cfg.decisive_margin;
    // Several groups none of which could be checked for recurrence (one-way rotation, one
    // pass): each could be a one-off impulse, as on a stroke's unchecked ends. A lone group
    // stays `unidentified` (it is what a fault shows on a short record), and a lone group
    // with companions keeps the ordinary rules: companions are evidence of a type, found where
    // a hypothesis predicted them, not groups seen on their own.
    let seen = groups.iter().filter(|g| !g.companion).count();
    let untestable = seen >= 2
        && groups
            .iter()
            .all(|g| g.recurrence == Recurrence::Untestable);
    let unverified = unverified || untestable;
    // A lone group where every fault would have struck again, on both sides, within the
    // covered range: no bearing fault strikes once.
    let unrepeated_deg: Vec<f64> = match groups {
        [g] if !unverified => {
            let c = g.centre_deg();
            let window_covered = |a: f64, b: f64| covered.iter().any(|iv| iv[0] <= a && b <= iv[1]);
            let tol = cfg.base_tolerance_deg;
            let repeats: Option<Vec<f64>> = hyp
                .faults
                .iter()
                .map(|h| {
                    let k = h.repeat_multiple(cfg.max_multiple)?;
                    let [lo, hi] = h.window_of(k);
                    let both = window_covered(c + lo - tol, c + hi + tol)
                        && window_covered(c - hi - tol, c - lo + tol);
                    both.then_some(0.5 * (lo + hi))
                })
                .collect();
            repeats.unwrap_or_default()
        }
        _ => Vec::new(),
    };
    let verdict = match groups.len() {
        0 => Verdict::None,
        1 if !unrepeated_deg.is_empty() => Verdict::None,
        _ if unverified => {
            if best.score < cfg.unchecked_min_evidence {
                Verdict::None
            } else if decisive {
                best.fault.into()
            } else {
                Verdict::Unidentified
            }
        }
        1 => Verdict::Unidentified,
        _ => {
            if best.score >= cfg.min_evidence && decisive {
                best.fault.into()
            } else {
                Verdict::Unidentified
            }
        }
    };
    MatchResult {
        verdict,
        scores,
        matches,
        combs,
        hypotheses: *hyp,
        unrepeated_deg,
    }
}

/// Most teeth a comb may span: bounds the search on long one-way recordings.
const MAX_COMB_TEETH: i64 = 64;
/// Above this many groups, combs are anchored on near neighbours only (see [`fit_comb`]).
const MANY_GROUPS: usize = 40;
/// With many groups: the neighbours (by angle) a group anchors combs with, and the most teeth
/// between two anchors.
const MANY_GROUPS_NEIGHBOURS: usize = 8;
const MANY_GROUPS_ANCHOR_TEETH: i64 = 8;

/// A comb candidate: phase, spacing, and its members with their tooth and matched position.
struct Fit {
    phi: f64,
    alpha: f64,
    /// (group, tooth, matched position), by group.
    members: Vec<(usize, i64, f64)>,
}

/// The positions a group may be matched by: its centre; for a group of one peak also the peak
/// ± half the typical entry–exit width (its twin may have stayed below the threshold); for a
/// group of several peaks also its first peak + and its last peak − that half width (an extra
/// peak on one side, ringing or an impulse, moves the centre).
fn positions(g: &GroupExtent, half_width_deg: f64) -> Vec<f64> {
    let c = g.centre_deg();
    if half_width_deg <= 0.0 {
        vec![c]
    } else if g.first_deg == g.last_deg {
        vec![c, c - half_width_deg, c + half_width_deg]
    } else if g.last_deg - g.first_deg > 2.0 * half_width_deg + 1e-9 {
        vec![c, g.first_deg + half_width_deg, g.last_deg - half_width_deg]
    } else {
        vec![c]
    }
}

/// Assigns every group to its nearest tooth of `φ + t·α` within `tol_deg`; of two groups on one
/// tooth the nearer stays.
fn assign(pos: &[Vec<f64>], phi: f64, alpha: f64, tol_deg: f64) -> Vec<(usize, i64, f64)> {
    let mut members: Vec<(usize, i64, f64, f64)> = Vec::new();
    for (g, ps) in pos.iter().enumerate() {
        let mut best: Option<(i64, f64, f64)> = None;
        for &p in ps {
            let t = ((p - phi) / alpha).round();
            if t.abs() > MAX_COMB_TEETH as f64 {
                continue;
            }
            let d = (p - phi - t * alpha).abs();
            if d <= tol_deg && best.map_or(true, |b| d < b.2) {
                best = Some((t as i64, p, d));
            }
        }
        if let Some((t, p, d)) = best {
            match members.iter_mut().find(|m| m.1 == t) {
                Some(m) if d < m.3 => *m = (g, t, p, d),
                Some(_) => {}
                None => members.push((g, t, p, d)),
            }
        }
    }
    members.sort_by_key(|m| m.0);
    members.into_iter().map(|(g, t, p, _)| (g, t, p)).collect()
}

/// Least-squares phase and spacing through the members (spacing kept within `alpha_range`).
fn refit(members: &[(usize, i64, f64)], alpha_range: [f64; 2]) -> Option<(f64, f64)> {
    if members.len() < 2 {
        return None;
    }
    let n = members.len() as f64;
    let mx = members.iter().map(|m| m.1 as f64).sum::<f64>() / n;
    let my = members.iter().map(|m| m.2).sum::<f64>() / n;
    let sxx: f64 = members.iter().map(|m| (m.1 as f64 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let a = members
        .iter()
        .map(|m| (m.1 as f64 - mx) * (m.2 - my))
        .sum::<f64>()
        / sxx;
    let a = a.clamp(alpha_range[0], alpha_range[1]);
    Some((my - a * mx, a))
}

/// The evidence of the members' entry–exit widths: one spall gives every hit of a comb the
/// same width, so each resolved member (two or more peaks) beyond the first whose width
/// agrees with the largest set of agreeing widths adds `ln(W / 2δ)` (see the module docs).
fn width_evidence(groups: &[GroupExtent], members: &[(usize, i64, f64)], cfg: &MatchConfig) -> f64 {
    let tol = cfg.width_tolerance_deg.max(1e-6);
    let widths: Vec<f64> = members
        .iter()
        .map(|m| groups[m.0].last_deg - groups[m.0].first_deg)
        .filter(|&w| w > 0.0)
        .collect();
    let agreeing = widths
        .iter()
        .map(|&w| widths.iter().filter(|&&v| (v - w).abs() <= tol).count())
        .max()
        .unwrap_or(0);
    let per_member = (cfg.max_width_deg / (2.0 * tol)).ln().max(0.0);
    agreeing.saturating_sub(1) as f64 * per_member
}

/// The comb of one fault with the most evidence, and that evidence (see the module docs).
fn fit_comb(
    groups: &[GroupExtent],
    h: &FaultAngle,
    fault_index: usize,
    matches: &[SpacingMatch],
    is_covered: &dyn Fn(f64) -> bool,
    cfg: &MatchConfig,
) -> (CombEvidence, f64) {
    let n = groups.len();
    let tol = cfg.base_tolerance_deg.max(1e-6);
    // The typical entry–exit width: the narrowest group of several peaks (a wider one may
    // hold an extra peak).
    let half_width = groups
        .iter()
        .filter(|g| g.last_deg > g.first_deg)
        .map(|g| 0.5 * (g.last_deg - g.first_deg))
        .fold(f64::INFINITY, f64::min);
    let half_width = if half_width.is_finite() {
        half_width
    } else {
        0.0
    };
    let pos: Vec<Vec<f64>> = groups.iter().map(|g| positions(g, half_width)).collect();
    let [lo, hi] = h.window_deg;
    let lo = lo.max(1e-6);
    let pairs_log = if n >= 2 {
        ((n * (n - 1)) as f64 / 2.0).ln()
    } else {
        0.0
    };
    let evidence_of = |fit: &Fit| -> (f64, usize) {
        let teeth: Vec<i64> = fit.members.iter().map(|m| m.1).collect();
        let (t0, t1) = (
            *teeth.iter().min().unwrap_or(&0),
            *teeth.iter().max().unwrap_or(&0),
        );
        let missing = (t0 + 1..t1)
            .filter(|t| !teeth.contains(t) && is_covered(fit.phi + fit.alpha * *t as f64))
            .count();
        let m = fit.members.len() as f64;
        let per_tooth = (fit.alpha / (2.0 * tol)).ln().max(0.0);
        let spacings = 1.0 + (hi - lo) * (t1 - t0) as f64 / (2.0 * tol);
        let e = (m - 1.0) * per_tooth
            + width_evidence(groups, &fit.members, cfg)
            + missing as f64 * cfg.missing_hit_factor[fault_index].max(1e-9).ln()
            - spacings.ln()
            - pairs_log;
        (e, missing)
    };
    let mut best: Option<(Fit, f64, usize)> = None;
    // Many groups (a long one-way record full of impulses): anchor combs on near neighbours
    // only, a few teeth apart, so the search stays about quadratic in the groups, not quartic.
    let many = n > MANY_GROUPS;
    let max_anchor_teeth = if many {
        MANY_GROUPS_ANCHOR_TEETH
    } else {
        MAX_COMB_TEETH
    };
    let mut by_angle: Vec<usize> = (0..n).collect();
    by_angle.sort_by(|&a, &b| groups[a].centre_deg().total_cmp(&groups[b].centre_deg()));
    let mut rank = vec![0; n];
    for (r, &g) in by_angle.iter().enumerate() {
        rank[g] = r;
    }
    for i in 0..n {
        for j in 0..n {
            if i == j || groups[j].centre_deg() < groups[i].centre_deg() {
                continue;
            }
            if many && rank[j].abs_diff(rank[i]) > MANY_GROUPS_NEIGHBOURS {
                continue;
            }
            for &pi in &pos[i] {
                for &pj in &pos[j] {
                    let d = pj - pi;
                    if d <= 0.0 {
                        continue;
                    }
                    let k_lo = ((d - tol) / hi).ceil().max(1.0) as i64;
                    let k_hi = (((d + tol) / lo).floor() as i64).min(max_anchor_teeth);
                    for k in k_lo..=k_hi {
                        let kf = k as f64;
                        let alpha = (d / kf).clamp(lo, hi);
                        if (d - kf * alpha).abs() > tol {
                            continue;
                        }
                        let mut fit = Fit {
                            phi: pi,
                            alpha,
                            members: assign(&pos, pi, alpha, tol),
                        };
                        if let Some((phi, a)) = refit(&fit.members, [lo, hi]) {
                            let again = assign(&pos, phi, a, tol);
                            if again.len() >= fit.members.len() {
                                fit = Fit {
                                    phi,
                                    alpha: a,
                                    members: again,
                                };
                            }
                        }
                        if fit.members.len() < 2 {
                            continue;
                        }
                        let (e, missing) = evidence_of(&fit);
                        let better = best.as_ref().map_or(true, |b| {
                            e > b.1 + 1e-12
                                || (e > b.1 - 1e-12 && fit.members.len() > b.0.members.len())
                        });
                        if better {
                            best = Some((fit, e, missing));
                        }
                    }
                }
            }
        }
    }
    let Some((fit, evidence, missing)) = best else {
        let groups_on: Vec<usize> = if n > 0 { vec![0] } else { Vec::new() };
        return (
            CombEvidence {
                fault: h.fault,
                unexplained_groups: n.saturating_sub(groups_on.len()),
                teeth: groups_on.iter().map(|_| 0).collect(),
                groups: groups_on,
                pairs: Vec::new(),
                spacing_deg: None,
                nominal_deg: h.nominal_deg,
                apparent_slip: None,
                residual_deg: None,
                missing_teeth: 0,
            },
            0.0,
        );
    };
    let t0 = fit.members.iter().map(|m| m.1).min().unwrap_or(0);
    let members: Vec<usize> = fit.members.iter().map(|m| m.0).collect();
    let ss: f64 = fit
        .members
        .iter()
        .map(|m| (m.2 - fit.phi - fit.alpha * m.1 as f64).powi(2))
        .sum();
    let pairs: Vec<[usize; 2]> = matches
        .iter()
        .filter(|e| {
            e.fault == h.fault
                && e.within_tolerance(cfg)
                && members.contains(&e.first)
                && members.contains(&e.second)
        })
        .map(|e| [e.first, e.second])
        .collect();
    (
        CombEvidence {
            fault: h.fault,
            unexplained_groups: n - members.len(),
            teeth: fit.members.iter().map(|m| m.1 - t0).collect(),
            groups: members,
            pairs,
            spacing_deg: Some(fit.alpha),
            nominal_deg: h.nominal_deg,
            apparent_slip: Some(fit.alpha / h.nominal_deg - 1.0),
            residual_deg: Some((ss / fit.members.len() as f64).sqrt()),
            missing_teeth: missing,
        },
        evidence.max(0.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bearing::BearingGeometry;

    fn angles() -> CharacteristicAngles {
        BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0)
            .unwrap()
            .characteristic_angles_deg()
    }

    fn pts(c: &[f64]) -> Vec<GroupExtent> {
        c.iter().map(|&x| GroupExtent::point(x)).collect()
    }

    #[test]
    fn agreeing_entry_exit_widths_single_out_the_comb_of_one_spall() {
        // Groups 0 and 2 each show a spall's entry and exit, 6° apart, and lie one
        // outer-race angle apart; group 1, a lone peak, lies one ball angle (both races)
        // from group 0. Both pairs fit a comb; only the first has agreeing widths.
        let two_spans = [
            GroupExtent::span(-3.0, 3.0),
            GroupExtent::point(43.0),
            GroupExtent::span(99.0, 105.0),
        ];
        let cfg = MatchConfig::default();
        let r = match_groups(&two_spans, &angles(), &[], &cfg);
        assert_eq!(r.verdict, Verdict::OuterRace);
        let outer = r.comb(FaultKind::OuterRace).unwrap();
        assert_eq!(outer.groups, vec![0, 2]);
        // Widths that disagree (6° against 10°) are no such evidence: ball's comb of 0 and 1
        // then competes and nothing is decisive.
        let disagree = [
            GroupExtent::span(-3.0, 3.0),
            GroupExtent::point(43.0),
            GroupExtent::span(97.0, 107.0),
        ];
        let r = match_groups(&disagree, &angles(), &[], &cfg);
        assert_eq!(r.verdict, Verdict::Unidentified);
        // The evidence of the agreement is ln(W / 2δ) for the one member beyond the first.
        let with = match_groups(&two_spans, &angles(), &[], &cfg).score_of(FaultKind::OuterRace);
        let without = match_groups(
            &two_spans,
            &angles(),
            &[],
            &MatchConfig {
                max_width_deg: 2.0 * cfg.width_tolerance_deg,
                ..cfg
            },
        )
        .score_of(FaultKind::OuterRace);
        let want = (cfg.max_width_deg / (2.0 * cfg.width_tolerance_deg)).ln();
        assert!((with - without - want).abs() < 1e-9, "{with} {without}");
    }

    #[test]
    fn a_missing_entry_peak_is_matched_exit_to_exit() {
        // Group 0 has entry and exit 6° apart; group 1 shows only its exit.
        let groups = [GroupExtent::span(-74.5, -68.5), GroupExtent::point(33.5)];
        let r = match_groups(&groups, &angles(), &[], &MatchConfig::default());
        assert_eq!(r.verdict, Verdict::OuterRace);
        assert!((r.matches[0].spacing_deg - 102.0).abs() < 1e-9);
    }

    #[test]
    fn each_fault_is_matched_from_its_spacing() {
        let a = angles();
        let cfg = MatchConfig::default();
        assert_eq!(
            match_groups(&pts(&[10.0, 112.4]), &a, &[], &cfg).verdict,
            Verdict::OuterRace
        );
        assert_eq!(
            match_groups(&pts(&[45.0, 126.0]), &a, &[], &cfg).verdict,
            Verdict::InnerRace
        );
        assert_eq!(
            match_groups(&pts(&[40.0, 83.0, 126.0]), &a, &[], &cfg).verdict,
            Verdict::Ball
        );
    }

    #[test]
    fn multiples_count_when_a_hit_is_missing() {
        // Inner-race hits two intervals apart (one hit lost outside the load zone).
        let r = match_groups(&pts(&[0.0, 161.0]), &angles(), &[], &MatchConfig::default());
        assert_eq!(r.verdict, Verdict::InnerRace);
        let m = r
            .matches
            .iter()
            .find(|m| m.fault == FaultKind::InnerRace)
            .unwrap();
        assert_eq!(m.multiple, 2);
    }

    #[test]
    fn slip_is_tolerated_but_random_spacing_is_not() {
        let a = angles();
        let cfg = MatchConfig::default();
        // 2.5 % slip on an outer-race spacing.
        assert_eq!(
            match_groups(&pts(&[0.0, 104.5]), &a, &[], &cfg).verdict,
            Verdict::OuterRace
        );
        // 62° matches nothing.
        assert_eq!(
            match_groups(&pts(&[0.0, 62.0]), &a, &[], &cfg).verdict,
            Verdict::Unidentified
        );
    }

    #[test]
    fn a_covered_but_missing_intermediate_hit_counts_against_a_multiple() {
        // 85° fits 2 × ball (85.9°) and, less well, the inner race (80.5°). With 43° covered
        // and no group there, the ball hypothesis loses its claim.
        let a = angles();
        let cfg = MatchConfig::default();
        let groups = pts(&[20.0, 105.0]);
        let open = match_groups(&groups, &a, &[], &cfg);
        assert_eq!(open.verdict, Verdict::Ball);
        let covered = match_groups(&groups, &a, &[[0.0, 144.0]], &cfg);
        assert_ne!(covered.verdict, Verdict::Ball);
        let ball = covered
            .scores
            .iter()
            .find(|s| s.fault == FaultKind::Ball)
            .unwrap();
        let ball_open = open
            .scores
            .iter()
            .find(|s| s.fault == FaultKind::Ball)
            .unwrap();
        assert!(ball.score < 0.5 * ball_open.score);
        // With a group where the intermediate hit belongs, the ball is back.
        let three = match_groups(&pts(&[20.0, 62.9, 105.8]), &a, &[[0.0, 144.0]], &cfg);
        assert_eq!(three.verdict, Verdict::Ball);
    }

    #[test]
    fn zero_and_one_group() {
        let a = angles();
        let cfg = MatchConfig::default();
        assert_eq!(
            match_groups(&pts(&[]), &a, &[], &cfg).verdict,
            Verdict::None
        );
        assert_eq!(
            match_groups(&pts(&[33.0]), &a, &[], &cfg).verdict,
            Verdict::Unidentified
        );
    }

    fn paper_hypotheses(cfg: &MatchConfig) -> Hypotheses {
        Hypotheses::new(
            &BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap(),
            cfg,
        )
    }

    #[test]
    fn a_long_comb_beats_a_chance_pair() {
        // A one-way pass over a 6205 (inner-race angle 66.5°): four hits of an inner-race
        // spall, 2, 3 and 1 teeth apart at 1 % slip (65.7°; the rest fell outside the load
        // zone), and two impulses 75° apart, close to the ball angle (76.4°). A pair alone
        // would name the ball; the comb of four names the inner race.
        let g = BearingGeometry::from_mm_deg(9, 7.94, 39.04, 0.0).unwrap();
        let cfg = MatchConfig::default();
        let h = Hypotheses::new(&g, &cfg);
        let groups = pts(&[-493.5, -362.5, -300.5, -225.5, -165.5, -99.5]);
        let r = match_hypotheses(&groups, &h, &[[-549.5, -4.5]], &cfg);
        assert_eq!(r.verdict, Verdict::InnerRace, "{:?}", r.scores);
        let comb = r.comb(FaultKind::InnerRace).unwrap();
        assert_eq!(comb.groups, vec![0, 1, 4, 5]);
        assert_eq!(comb.teeth, vec![0, 2, 5, 6]);
        assert_eq!(comb.unexplained_groups, 2);
        let pair = match_hypotheses(&pts(&[-300.5, -225.5]), &h, &[[-549.5, -4.5]], &cfg);
        assert_eq!(pair.verdict, Verdict::Ball, "{:?}", pair.scores);
        assert!((comb.spacing_deg.unwrap() - 65.7).abs() < 0.5, "{comb:?}");
        assert!(r.score_of(FaultKind::InnerRace) > r.score_of(FaultKind::Ball) + 3.0);
    }

    #[test]
    fn an_extra_peak_beside_a_group_does_not_hide_the_spacing() {
        // Entry and exit 7° apart at 0.5/7.5° and 102.5/109.5° (outer race, 102°), with ringing
        // adding a peak at 97.5° to the second group: its centre moves to 103.5°, 99.5° from the
        // first, but its last peak less half the entry–exit width still lies on the comb.
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        let groups = [GroupExtent::span(0.5, 7.5), GroupExtent::span(97.5, 109.5)];
        let r = match_hypotheses(&groups, &h, &[[0.0, 144.0]], &cfg);
        assert_eq!(r.verdict, Verdict::OuterRace, "{:?}", r.scores);
        let comb = r.comb(FaultKind::OuterRace).unwrap();
        assert!((comb.spacing_deg.unwrap() - 102.0).abs() < 0.5, "{comb:?}");
    }

    #[test]
    fn hundreds_of_scattered_groups_give_consistent_combs() {
        // A long one-way record full of impulses: 300 groups at random over 30 000°. The
        // search anchors on near neighbours only (bounded work); every comb it returns must
        // still be a comb: each member within the tolerance of its tooth of the fitted
        // spacing, teeth increasing with angle, and the spacing inside the fault's window.
        let mut next = crate::testutil::uniform_lcg(17);
        let mut at: Vec<f64> = (0..300)
            .map(|_| (next() * 30_000.0).round() + 0.5)
            .collect();
        at.sort_by(f64::total_cmp);
        at.dedup();
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        let r = match_hypotheses(&pts(&at), &h, &[[0.0, 30_000.0]], &cfg);
        assert_eq!(r.combs.len(), 3);
        for c in &r.combs {
            let Some(alpha) = c.spacing_deg else { continue };
            let w = h.of(c.fault).window_deg;
            assert!(alpha >= w[0] - 1e-9 && alpha <= w[1] + 1e-9, "{c:?}");
            assert!(c.teeth.windows(2).all(|t| t[0] < t[1]), "{c:?}");
            let phi = at[c.groups[0]];
            for (&g, &t) in c.groups.iter().zip(&c.teeth) {
                let d = (at[g] - phi - alpha * t as f64).abs();
                // Two tolerances: the first member may itself sit τ off the fitted phase.
                assert!(
                    d <= 2.0 * cfg.base_tolerance_deg + 1e-9,
                    "{g} {t} {d} {c:?}"
                );
            }
        }
    }

    #[test]
    fn a_lone_pair_among_many_groups_is_not_enough() {
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        // Alone, two groups one outer-race angle (102°) apart name the outer race.
        let alone = match_hypotheses(&pts(&[10.0, 112.0]), &h, &[], &cfg);
        assert_eq!(alone.verdict, Verdict::OuterRace);
        // The same pair among six scattered groups could be chance: the search over 28 pairs
        // costs ln 28 of evidence.
        let many = pts(&[10.0, 31.0, 112.0, 150.0, 187.0, 233.0, 254.0, 296.0]);
        let r = match_hypotheses(&many, &h, &[], &cfg);
        let e = r.score_of(FaultKind::OuterRace);
        assert!(
            (alone.score_of(FaultKind::OuterRace) - e - 28f64.ln()).abs() < 1e-9 || e == 0.0,
            "{e}"
        );
        assert_ne!(r.verdict, Verdict::OuterRace, "{:?}", r.scores);
    }

    #[test]
    fn slip_windows_follow_the_cage_lag() {
        // Cage lag lengthens outer-race spacings by 1/(1 − s) and shortens inner-race ones by
        // (1 − FTF)/(1 − FTF + FTF s); the ball's window covers both.
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        let a = angles();
        let ftf = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0)
            .unwrap()
            .orders()
            .ftf;
        let outer = h.of(FaultKind::OuterRace).window_deg;
        assert!((outer[0] - a.outer_race).abs() < 1e-9);
        assert!((outer[1] - a.outer_race / 0.97).abs() < 1e-9);
        let inner = h.of(FaultKind::InnerRace).window_deg;
        let shrink = (1.0 - ftf) / (1.0 - ftf + ftf * 0.03);
        assert!((inner[0] - a.inner_race * shrink).abs() < 1e-9);
        assert!((inner[1] - a.inner_race).abs() < 1e-9);
        let ball = h.of(FaultKind::Ball).window_deg;
        assert!((ball[0] - a.ball * shrink).abs() < 1e-9);
        assert!((ball[1] - a.ball / 0.97).abs() < 1e-9);
        // A window of k intervals is k times as wide: slip accumulates with the angle travelled.
        let w3 = h.of(FaultKind::OuterRace).window_of(3);
        assert!((w3[1] - w3[0] - 3.0 * (outer[1] - outer[0])).abs() < 1e-9);
    }

    #[test]
    fn a_slipping_outer_race_scores_fully_and_a_long_inner_race_spacing_does_not() {
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        // 3 % slip on an outer-race spacing lies inside the window.
        let r = match_hypotheses(&pts(&[0.0, 105.0]), &h, &[], &cfg);
        assert_eq!(r.verdict, Verdict::OuterRace);
        // Two groups one tooth apart: E = ln(α / 2τ) − ln(1 + (α_hi − α_lo) / 2τ).
        let o = h.of(FaultKind::OuterRace);
        let tau = cfg.base_tolerance_deg;
        let want = (105.0 / (2.0 * tau)).ln()
            - (1.0 + (o.window_deg[1] - o.window_deg[0]) / (2.0 * tau)).ln();
        let got = r.score_of(FaultKind::OuterRace);
        assert!((got - want).abs() < 1e-9, "{got} {want}");
        // An inner-race spacing 3 % *longer* than nominal is not what slip does to it.
        let long = match_hypotheses(&pts(&[0.0, 80.53 * 1.03]), &h, &[], &cfg);
        let m = long
            .matches
            .iter()
            .find(|m| m.fault == FaultKind::InnerRace)
            .unwrap();
        assert!(!m.within_tolerance(&cfg), "{m:?}");
        assert_ne!(long.verdict, Verdict::InnerRace);
    }

    #[test]
    fn an_uncertain_contact_angle_widens_the_window() {
        // An angular-contact bearing at a nominal 40°; the hits come at the spacing of 30°.
        let nominal = BearingGeometry::from_mm_deg(12, 8.1, 38.5, 40.0).unwrap();
        let actual = BearingGeometry::from_mm_deg(12, 8.1, 38.5, 30.0).unwrap();
        let s = actual.characteristic_angles_deg().outer_race;
        let cfg = MatchConfig {
            slip_fraction: 0.0,
            ..MatchConfig::default()
        };
        let groups = pts(&[10.0, 10.0 + s, 10.0 + 2.0 * s]);
        let known = Hypotheses::new(&nominal, &cfg);
        let d_known = match_hypotheses(&groups, &known, &[], &cfg);
        let loose_cfg = MatchConfig {
            contact_angle_uncertainty_deg: 10.0,
            ..cfg
        };
        let loose = Hypotheses::new(&nominal, &loose_cfg);
        let d_loose = match_hypotheses(&groups, &loose, &[], &loose_cfg);
        let w = loose.of(FaultKind::OuterRace).window_deg;
        assert!(w[0] <= s && s <= w[1], "{w:?} {s}");
        assert!(
            d_loose.score_of(FaultKind::OuterRace) > 2.0 * d_known.score_of(FaultKind::OuterRace),
            "{} {}",
            d_loose.score_of(FaultKind::OuterRace),
            d_known.score_of(FaultKind::OuterRace)
        );
        assert_eq!(d_loose.verdict, Verdict::OuterRace);
    }

    #[test]
    fn the_comb_fits_every_group_and_leaves_a_stray_one_out() {
        // Outer-race hits at 2 % slip on four teeth, one tooth missing (outside the load zone)
        // and a spurious group at 150°.
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        let a = 102.0 * 1.02;
        let groups = pts(&[5.0, 5.0 + a, 150.0, 5.0 + 3.0 * a, 5.0 + 4.0 * a]);
        let r = match_hypotheses(&groups, &h, &[[0.0, 500.0]], &cfg);
        assert_eq!(r.verdict, Verdict::OuterRace);
        let c = r.comb(FaultKind::OuterRace).unwrap();
        assert_eq!(c.groups, vec![0, 1, 3, 4]);
        assert_eq!(c.teeth, vec![0, 1, 3, 4]);
        assert_eq!(c.unexplained_groups, 1);
        assert_eq!(c.missing_teeth, 1);
        assert!((c.spacing_deg.unwrap() - a).abs() < 1e-9);
        assert!((c.apparent_slip.unwrap() - 0.02).abs() < 1e-9);
        assert!(c.residual_deg.unwrap() < 1e-9);
        // Against a brute-force least-squares fit of noisy centres.
        let noisy = pts(&[5.0, 5.3 + a, 4.8 + 2.0 * a, 5.4 + 3.0 * a]);
        let r = match_hypotheses(&noisy, &h, &[], &cfg);
        let c = r.comb(FaultKind::OuterRace).unwrap();
        let ys = [5.0, 5.3 + a, 4.8 + 2.0 * a, 5.4 + 3.0 * a];
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..20_000 {
            let sp = a - 1.0 + i as f64 * 1e-4;
            let phi = (0..4).map(|t| ys[t] - sp * t as f64).sum::<f64>() / 4.0;
            let ss: f64 = (0..4).map(|t| (ys[t] - phi - sp * t as f64).powi(2)).sum();
            if ss < best.0 {
                best = (ss, sp);
            }
        }
        assert!(
            (c.spacing_deg.unwrap() - best.1).abs() < 2e-4,
            "{c:?} {best:?}"
        );
        assert!((c.residual_deg.unwrap() - (best.0 / 4.0).sqrt()).abs() < 1e-3);
    }

    /// The repeat multiples follow the physics: outer race 1, ball 2, and for the paper's inner
    /// race (80.5°) the fourth interval, 322°, the first within 45° of a whole turn.
    #[test]
    fn each_fault_has_the_repeat_multiple_of_its_physics() {
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        let k: Vec<Option<u32>> = h.faults.iter().map(|f| f.repeat_multiple(4)).collect();
        assert_eq!(k, vec![Some(1), Some(4), Some(2)]);
        // Brute force over the multiples: the inner race's is the first k with k·α within 45°
        // of a multiple of 360°.
        let inner = h.faults[1].nominal_deg;
        let first = (1..=20u32)
            .find(|&k| {
                let a = f64::from(k) * inner;
                (0..=20).any(|m| (a - 360.0 * f64::from(m)).abs() <= 45.0)
            })
            .unwrap();
        assert_eq!(first, 4);
        // Beyond max_multiple it is unknown, and the lone-group rule does not apply.
        assert_eq!(h.faults[1].repeat_multiple(3), None);
    }

    /// A lone group is a one-off transient when the covered range holds every fault's repeat
    /// windows on both sides; cut one of them short and the paper's `unidentified` returns.
    #[test]
    fn a_lone_group_the_record_should_have_seen_again_is_no_fault() {
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        let lone = [GroupExtent::point(0.0).with_recurrence(Recurrence::Untestable)];
        let run = |covered: &[[f64; 2]]| match_hypotheses(&lone, &h, covered, &cfg);
        // One-way over ±500°: every repeat window (104°, 322°, 86°) lies inside on both sides.
        let wide = run(&[[-500.0, 500.0]]);
        assert_eq!(wide.verdict, Verdict::None);
        assert_eq!(wide.unrepeated_deg.len(), 3);
        assert!(
            (wide.unrepeated_deg[1] - 4.0 * 80.5).abs() < 4.0,
            "{:?}",
            wide.unrepeated_deg
        );
        // The inner race's 322° window is cut on one side: it could have been missed.
        for covered in [[-500.0, 300.0], [-300.0, 500.0], [-144.0, 144.0]] {
            let m = run(&[covered]);
            assert_eq!(m.verdict, Verdict::Unidentified, "{covered:?}");
            assert!(m.unrepeated_deg.is_empty());
        }
        // A gap in the coverage over one window counts as uncovered.
        let gapped = run(&[[-500.0, 90.0], [110.0, 500.0]]);
        assert_eq!(gapped.verdict, Verdict::Unidentified);
        // Two groups, or a group with a companion, keep the ordinary rules.
        let pair = [
            GroupExtent::point(0.0).with_recurrence(Recurrence::Untestable),
            GroupExtent::point(102.0)
                .with_recurrence(Recurrence::Untestable)
                .as_companion(),
        ];
        let m = match_hypotheses(&pair, &h, &[[-500.0, 500.0]], &cfg);
        assert!(m.unrepeated_deg.is_empty());
        assert_ne!(m.verdict, Verdict::None);
    }

    /// On a record that tests recurrence, groups none of which was seen to recur need a comb
    /// of `unchecked_min_evidence`; a lone one is no evidence of a fault. Two or more
    /// untestable groups (one-way records) need the same comb; a lone one, and verified
    /// groups, keep the ordinary rules.
    #[test]
    fn unverified_groups_need_a_stronger_comb() {
        let cfg = MatchConfig::default();
        let h = paper_hypotheses(&cfg);
        let verdict = |groups: &[GroupExtent]| match_hypotheses(groups, &h, &[], &cfg).verdict;
        for (r, lone) in [
            (Recurrence::Verified, Verdict::Unidentified),
            (Recurrence::Untestable, Verdict::Unidentified),
            (Recurrence::Unchecked, Verdict::None),
        ] {
            assert_eq!(
                verdict(&[GroupExtent::point(40.5).with_recurrence(r)]),
                lone,
                "{r:?}"
            );
        }
        // One outer-race angle apart on an empty record: about 2.6 nats, enough either way.
        let pair = [
            GroupExtent::point(0.5).with_recurrence(Recurrence::Unchecked),
            GroupExtent::point(102.5).with_recurrence(Recurrence::Unchecked),
        ];
        let m = match_hypotheses(&pair, &h, &[], &cfg);
        assert!(
            m.scores[0].score > cfg.unchecked_min_evidence,
            "{:?}",
            m.scores
        );
        assert_eq!(m.verdict, Verdict::OuterRace);
        // The same pair with a stricter bar: not enough without recurrence, but enough for
        // groups that recur.
        let strict = MatchConfig {
            unchecked_min_evidence: m.scores[0].score + 0.5,
            ..cfg
        };
        assert_eq!(
            match_hypotheses(&pair, &h, &[], &strict).verdict,
            Verdict::None
        );
        let verified = pair.map(|g| g.with_recurrence(Recurrence::Verified));
        assert_eq!(
            match_hypotheses(&verified, &h, &[], &strict).verdict,
            Verdict::OuterRace
        );
        // One verified group among them is enough to lift the bar.
        let mixed = [pair[0], verified[1]];
        assert_eq!(
            match_hypotheses(&mixed, &h, &[], &strict).verdict,
            Verdict::OuterRace
        );
        // Two or more groups that no check could test (one-way rotation) face the same bar:
        // each was seen once, like an impulse. A lone one stays unidentified (above).
        let untestable = pair.map(|g| g.with_recurrence(Recurrence::Untestable));
        assert_eq!(
            match_hypotheses(&untestable, &h, &[], &strict).verdict,
            Verdict::None
        );
        assert_eq!(
            match_hypotheses(&untestable, &h, &[], &cfg).verdict,
            Verdict::OuterRace
        );
        // A lone group and a companion found where the outer race predicted it: the ordinary
        // rules, as for the lone group alone.
        let with_companion = [untestable[0], untestable[1].as_companion()];
        assert_eq!(
            match_hypotheses(&with_companion, &h, &[], &strict).verdict,
            Verdict::OuterRace
        );
    }
}
