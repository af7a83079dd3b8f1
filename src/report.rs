//! Reports of a [`Diagnosis`]: the JSON document and the human-readable text.
//!
//! The JSON schema is documented field by field in the README ("JSON report"); its version is
//! [`SCHEMA_VERSION`]. Angles are in degrees, frequencies in Hz, lengths in mm; amplitudes are
//! normalised to the largest histogram band.
//!
//! ```
//! use angle_diag::diagnose::{diagnose, BandChoice, DiagnoseConfig};
//! use angle_diag::synth::{generate, SynthConfig};
//!
//! let synth = SynthConfig { duration_s: 30.0, sample_rate_hz: 4000.0, resonance_hz: 1400.0, ..SynthConfig::default() };
//! let mut cfg = DiagnoseConfig::new(synth.geometry);
//! cfg.band = BandChoice::Fixed { lo_hz: 1000.0, hi_hz: 1800.0 };
//! let d = diagnose(&generate(&synth).unwrap().recording, &cfg).unwrap();
//! let json: serde_json::Value = serde_json::from_str(&angle_diag::report::json(&d, Some("rec.csv"))).unwrap();
//! assert_eq!(json["file"], "rec.csv");
//! assert!(angle_diag::report::text(&d, Some("rec.csv")).contains("verdict:"));
//! ```

use std::fmt::Write;

use serde::Serialize;

use crate::bearing::{CharacteristicAngles, FaultKind, Orders};
use crate::comb_scan::CombScan;
use crate::consistency::BandConsistency;
use crate::diagnose::{BandSource, Diagnosis, MotionSummary};
use crate::matching::CombEvidence;
use crate::order::OrderEvidence;
use crate::severity::{Severity, SpallSize};

/// Version of the JSON schema.
pub const SCHEMA_VERSION: u32 = 3;

/// The bearing geometry in user units.
#[derive(Debug, Clone, Serialize)]
pub struct GeometryJson {
    /// Number of rolling elements.
    pub balls: u32,
    /// Ball diameter, mm.
    pub ball_diameter_mm: f64,
    /// Pitch diameter, mm.
    pub pitch_diameter_mm: f64,
    /// Contact angle, degrees.
    pub contact_angle_deg: f64,
}

/// A peak group in the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct GroupJson {
    /// Centre, degrees.
    pub angle_deg: f64,
    /// Normalised amplitude of the strongest peak.
    pub amplitude: f64,
    /// Entry-to-exit width, degrees.
    pub width_deg: f64,
    /// Largest z-score.
    pub z: f64,
    /// Passes covering the centre.
    pub passes: u32,
    /// Angles of the peaks in the group, degrees.
    pub peak_angles_deg: Vec<f64>,
    /// Confidence in [0, 1] (0.5 on the threshold; see `confidence`).
    pub confidence: f64,
    /// The significance part of the confidence.
    pub significance: f64,
    /// The recurrence part (passes, forward/reverse balance).
    pub recurrence: f64,
    /// Forward/reverse balance, where both directions cover the group.
    pub direction_balance: Option<f64>,
    /// Whether the group was seen to recur: `verified` (a recurrence check applied and
    /// passed), `unchecked` (none could apply to its bands, although the record tests
    /// recurrence elsewhere, or the cross-pass count saw the hit on one pass only of three or
    /// more) or `untestable` (a record that tests recurrence over less than
    /// half of its bands, such as one-way rotation); see [`crate::peaks::Recurrence`].
    pub recurrence_check: crate::peaks::Recurrence,
    /// Cross-pass consistency: `passes_hit` of `passes`, the binomial tail and the verdict
    /// (`consistent`, `inconsistent`, `undetermined` under 3 passes); see
    /// [`crate::consistency`].
    pub pass_consistency: Option<BandConsistency>,
}

/// A fault hypothesis with its score and its evidence.
#[derive(Debug, Clone, Serialize)]
pub struct ScoreJson {
    /// Fault kind.
    pub fault: FaultKind,
    /// Sum of the pair scores.
    pub score: f64,
    /// Pairs within tolerance.
    pub pairs_within_tolerance: usize,
    /// Window of expected spacings (one interval; slip and contact angle), degrees.
    pub window_deg: [f64; 2],
    /// The comb that explains the most groups.
    pub comb: Option<CombEvidence>,
}

/// A spacing match in the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct MatchJson {
    /// Fault kind compared with.
    pub fault: FaultKind,
    /// Indices of the two groups.
    pub groups: [usize; 2],
    /// Measured spacing, degrees.
    pub spacing_deg: f64,
    /// Multiple of the characteristic angle.
    pub multiple: u32,
    /// Expected spacing, degrees.
    pub expected_deg: f64,
    /// Spacing minus expected, degrees.
    pub error_deg: f64,
    /// Tolerance around the window's middle, degrees.
    pub tolerance_deg: f64,
    /// Window of expected spacings at this multiple, degrees.
    pub window_deg: [f64; 2],
    /// Distance from the spacing to the window, degrees.
    pub distance_deg: f64,
    /// Covered intermediate hits missing.
    pub missing_hits: u32,
    /// Pair score in [0, 1].
    pub score: f64,
}

/// One band that the automatic selection re-scored through the pipeline.
#[derive(Debug, Clone, Serialize)]
pub struct BandCandidateJson {
    /// [lo, hi], Hz.
    pub band_hz: [f64; 2],
    /// Spectral kurtosis of the band.
    pub kurtosis: f64,
    /// Histogram evidence (threshold units; ≥ 1 means a significant group).
    pub evidence: Option<f64>,
    /// True for the band that was chosen.
    pub chosen: bool,
}

/// The automatic band selection in the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct BandSelectionJson {
    /// Chosen band, Hz.
    pub chosen_hz: [f64; 2],
    /// Its evidence score.
    pub score: f64,
    /// Candidates screened by spectral kurtosis.
    pub candidates_screened: usize,
    /// Family-wise false-alarm probability per re-scored band.
    pub false_alarm_probability: f64,
    /// The re-scored bands, best evidence first.
    pub rescored: Vec<BandCandidateJson>,
}

/// The histogram in the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct HistogramJson {
    /// Lower edge of band 0, degrees.
    pub origin_deg: f64,
    /// Band width, degrees.
    pub bin_width_deg: f64,
    /// Normalised mean amplitude per band.
    pub normalised: Vec<f64>,
    /// Samples per band.
    pub counts: Vec<u64>,
    /// Passes per band.
    pub passes: Vec<u32>,
}

/// The whole JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct JsonReport {
    /// Schema version.
    pub schema_version: u32,
    /// Input file, if known.
    pub file: Option<String>,
    /// Verdict: outer_race, inner_race, ball, none or unidentified.
    pub fault: &'static str,
    /// Confidence of the verdict in [0, 1] (0.5 on the decision threshold).
    pub confidence: f64,
    /// Why, in one or two sentences.
    pub explanation: String,
    /// The bearing.
    pub geometry: GeometryJson,
    /// Characteristic orders (events per shaft revolution).
    pub orders: Orders,
    /// Characteristic angles, degrees.
    pub characteristic_angles_deg: CharacteristicAngles,
    /// Band used, Hz.
    pub band_hz: [f64; 2],
    /// user or default.
    pub band_source: BandSource,
    /// Butterworth order.
    pub filter_order: usize,
    /// envelope or abs.
    pub amplitude: crate::amplitude::AmplitudeKind,
    /// Band width, degrees.
    pub bin_width_deg: f64,
    /// Moving-sample angle range, degrees.
    pub angle_range_deg: [f64; 2],
    /// Angle covered by tested bands, degrees.
    pub coverage_deg: f64,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples.
    pub samples: usize,
    /// Duration, s.
    pub duration_s: f64,
    /// Shaft motion.
    pub motion: MotionSummary,
    /// Band statistic: pass_peak, mean or rms.
    pub statistic: crate::histogram::BandStatistic,
    /// Smallest significance threshold of a tested band (z).
    pub z_threshold: f64,
    /// Largest significance threshold of a tested band (z).
    pub z_threshold_max: f64,
    /// Bands tested.
    pub bands_tested: usize,
    /// Peak groups.
    pub peak_groups: Vec<GroupJson>,
    /// Per-fault scores with their evidence, best first.
    pub scores: Vec<ScoreJson>,
    /// Every pair against every fault kind.
    pub matches: Vec<MatchJson>,
    /// The automatic band selection; null when the band was given.
    pub band_selection: Option<BandSelectionJson>,
    /// Bands found by the targeted search around a lone group, or around groups that name no
    /// fault; in `matches` and combs their indices follow the peak groups'.
    pub companions: Vec<crate::companion::Companion>,
    /// Spall size and hit locations.
    pub severity: Severity,
    /// The envelope order spectrum's evidence (status `applied` or `not_applicable`).
    pub order_spectrum: OrderEvidence,
    /// The comb scan of the histogram's z-profile (see [`crate::comb_scan`]).
    pub comb_scan: CombScan,
    /// The histogram itself.
    pub histogram: HistogramJson,
}

fn band_selection_json(d: &Diagnosis) -> Option<BandSelectionJson> {
    let b = d.band_selection.as_ref()?;
    let mut rescored: Vec<BandCandidateJson> = b
        .rescored
        .iter()
        .filter_map(|&i| b.candidates.get(i).map(|c| (i, c)))
        .map(|(i, c)| BandCandidateJson {
            band_hz: [c.lo_hz, c.hi_hz],
            kurtosis: c.kurtosis,
            evidence: c.evidence,
            chosen: i == b.chosen_index,
        })
        .collect();
    rescored.sort_by(|x, y| {
        y.chosen.cmp(&x.chosen).then(
            y.evidence
                .unwrap_or(0.0)
                .total_cmp(&x.evidence.unwrap_or(0.0)),
        )
    });
    Some(BandSelectionJson {
        chosen_hz: b.chosen,
        score: b.score,
        candidates_screened: b.candidates.len(),
        false_alarm_probability: b.false_alarm_probability,
        rescored,
    })
}

/// Builds the JSON report.
pub fn json_report(d: &Diagnosis, file: Option<&str>) -> JsonReport {
    JsonReport {
        schema_version: SCHEMA_VERSION,
        file: file.map(str::to_string),
        fault: d.verdict.as_str(),
        confidence: d.confidence,
        explanation: d.explanation.clone(),
        geometry: GeometryJson {
            balls: d.geometry.balls,
            ball_diameter_mm: d.geometry.ball_diameter_m * 1e3,
            pitch_diameter_mm: d.geometry.pitch_diameter_m * 1e3,
            contact_angle_deg: d.geometry.contact_angle_rad.to_degrees(),
        },
        orders: d.orders,
        characteristic_angles_deg: d.angles,
        band_hz: d.band_hz,
        band_source: d.band_source,
        filter_order: d.filter_order,
        amplitude: d.amplitude,
        bin_width_deg: d.histogram.bin_width_deg,
        angle_range_deg: d.motion.angle_range_deg,
        coverage_deg: d.motion.coverage_deg,
        sample_rate_hz: d.sample_rate_hz,
        samples: d.samples,
        duration_s: d.duration_s,
        motion: d.motion.clone(),
        statistic: d.histogram.statistic,
        z_threshold: d.peaks.z_threshold,
        z_threshold_max: d.peaks.z_threshold_max,
        bands_tested: d.peaks.bands_tested,
        peak_groups: d
            .peaks
            .groups
            .iter()
            .zip(0..)
            .map(|(g, i): (_, usize)| (g, d.group_confidence.get(i)))
            .map(|(g, c)| GroupJson {
                angle_deg: g.angle_deg,
                amplitude: g.amplitude,
                width_deg: g.width_deg,
                z: g.z,
                passes: g.passes,
                peak_angles_deg: g.peaks.iter().map(|p| p.angle_deg).collect(),
                confidence: c.map_or(0.0, |c| c.confidence),
                significance: c.map_or(0.0, |c| c.significance),
                recurrence: c.map_or(0.0, |c| c.recurrence),
                direction_balance: c.and_then(|c| c.direction_balance),
                recurrence_check: g.recurrence,
                pass_consistency: g.pass_consistency,
            })
            .collect(),
        scores: d
            .matching
            .scores
            .iter()
            .map(|sc| ScoreJson {
                fault: sc.fault,
                score: sc.score,
                pairs_within_tolerance: sc.pairs_within_tolerance,
                window_deg: d.matching.hypotheses.of(sc.fault).window_deg,
                comb: d.matching.comb(sc.fault).cloned(),
            })
            .collect(),
        matches: d
            .matching
            .matches
            .iter()
            .map(|m| MatchJson {
                fault: m.fault,
                groups: [m.first, m.second],
                spacing_deg: m.spacing_deg,
                multiple: m.multiple,
                expected_deg: m.expected_deg,
                error_deg: m.error_deg,
                tolerance_deg: m.tolerance_deg,
                window_deg: m.window_deg,
                distance_deg: m.distance_deg,
                missing_hits: m.missing_hits,
                score: m.score,
            })
            .collect(),
        band_selection: band_selection_json(d),
        companions: d.companions.clone(),
        severity: d.severity.clone(),
        order_spectrum: d.order_evidence.clone(),
        comb_scan: d.comb_scan.clone(),
        histogram: HistogramJson {
            origin_deg: d.histogram.origin_deg,
            bin_width_deg: d.histogram.bin_width_deg,
            normalised: d.histogram.normalised.clone(),
            counts: d.histogram.counts.clone(),
            passes: d.histogram.passes.clone(),
        },
    }
}

/// The comb scan in one line: each fault's p-value, or why it was not scanned, and what the
/// scan concludes.
fn comb_scan_line(c: &CombScan) -> String {
    if let Some(why) = c.faults.iter().find_map(|f| f.skipped.as_deref()) {
        if c.faults.iter().all(|f| f.skipped.is_some()) {
            return format!("not run: {why}");
        }
    }
    let parts: Vec<String> = c
        .faults
        .iter()
        .map(|f| match &f.skipped {
            Some(why) => format!("{} not scanned ({why})", nice(f.fault)),
            None if f.score > 0.0 => format!(
                "{} p = {:.3} ({} teeth, {:.1}°)",
                nice(f.fault),
                f.p_value,
                f.teeth_deg.len(),
                f.spacing_deg
            ),
            None => format!("{} no comb", nice(f.fault)),
        })
        .collect();
    let outcome = match (c.decisive, c.any_significant) {
        (Some(f), _) => format!("; isolates {}", nice(f)),
        (None, true) => "; a comb is significant but isolates no fault".to_string(),
        (None, false) => format!("; nothing significant (p ≤ {:.4} needed)", c.p_threshold),
    };
    format!("{}{outcome}", parts.join(", "))
}

/// The JSON report as pretty-printed text.
pub fn json(d: &Diagnosis, file: Option<&str>) -> String {
    serde_json::to_string_pretty(&json_report(d, file)).unwrap_or_else(|e| {
        // Serialising plain numbers and strings cannot fail except on non-finite floats,
        // which serde_json writes as null; keep a valid document either way.
        format!("{{\"error\": \"{e}\"}}")
    })
}

fn nice(kind: FaultKind) -> &'static str {
    match kind {
        FaultKind::OuterRace => "outer race",
        FaultKind::InnerRace => "inner race",
        FaultKind::Ball => "ball",
    }
}

/// One fault's comb for the text report.
fn comb_line(c: &CombEvidence) -> String {
    match (c.spacing_deg, c.apparent_slip, c.residual_deg) {
        (Some(sp), Some(slip), Some(res)) => {
            let ids: Vec<String> = c.groups.iter().map(|g| g.to_string()).collect();
            let count = |n: usize, one: &str, many: &str| match n {
                0 => format!("no {one}"),
                1 => format!("1 {one}"),
                n => format!("{n} {many}"),
            };
            format!(
                "comb of groups {} at {:.1}° (nominal {:.1}°, {:+.1} %), residual {:.1}°, {} missing, {} off the comb",
                ids.join(", "),
                sp,
                c.nominal_deg,
                100.0 * slip,
                res,
                count(c.missing_teeth, "covered tooth", "covered teeth"),
                count(c.unexplained_groups, "group", "groups"),
            )
        }
        _ => "no pair within tolerance".to_string(),
    }
}

/// The order spectrum for the text report.
fn order_line(ev: &OrderEvidence) -> String {
    match ev {
        OrderEvidence::NotApplicable {
            longest_run_rev,
            needed_rev,
        } => format!(
            "not applicable: the longest one-way run is {longest_run_rev:.2} rev, the spectrum needs {needed_rev:.0} rev"
        ),
        OrderEvidence::Applied {
            segments,
            resolution_order,
            lines,
            ..
        } => {
            let parts: Vec<String> = lines
                .iter()
                .map(|l| {
                    format!(
                        "{} {:.2} ({:.1}× floor, p {:.1e}{})",
                        nice(l.fault),
                        l.peak_order,
                        l.peak_to_floor,
                        l.p_value,
                        if l.significant { ", significant" } else { "" }
                    )
                })
                .collect();
            format!(
                "{segments} segments, resolution {resolution_order:.3} order; {}",
                parts.join("; ")
            )
        }
    }
}

/// Severity and location for the text report.
fn severity_line(sv: &Severity) -> String {
    let hits: Vec<String> = sv
        .hit_angles_deg
        .iter()
        .take(12)
        .map(|a| format!("{a:.1}"))
        .collect();
    let more = if sv.hit_angles_deg.len() > 12 {
        format!(" … ({} in all)", sv.hit_angles_deg.len())
    } else {
        String::new()
    };
    let size = match (&sv.size, sv.fault) {
        (
            SpallSize::Estimated {
                estimate,
                groups_resolved,
            },
            Some(f),
        ) => format!(
            "{} spall about {:.2} mm of arc ({:.2}–{:.2} mm; {:.1}° wide seen from the centre), from entry to exit {:.1}° apart in {} group{}",
            nice(f),
            estimate.arc_mm,
            estimate.arc_range_mm[0],
            estimate.arc_range_mm[1],
            estimate.angular_width_deg,
            estimate.entry_exit_deg,
            groups_resolved,
            if *groups_resolved == 1 { "" } else { "s" }
        ),
        (SpallSize::Unresolved { arc_upper_bound_mm }, Some(f)) => format!(
            "entry and exit not resolved: {} spall under about {:.2} mm of arc",
            nice(f),
            arc_upper_bound_mm
        ),
        _ => "no size without a fault type".to_string(),
    };
    if hits.is_empty() {
        size
    } else {
        format!("{size}; hits at {}°{more}", hits.join(", "))
    }
}

/// The human-readable report.
pub fn text(d: &Diagnosis, file: Option<&str>) -> String {
    let mut s = String::new();
    let g = &d.geometry;
    let a = &d.angles;
    let _ = writeln!(
        s,
        "angle-diag diagnosis{}",
        file.map(|f| format!(": {f}")).unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "  recording     {} samples at {:.0} Hz ({:.1} s)",
        d.samples, d.sample_rate_hz, d.duration_s
    );
    let _ = writeln!(
        s,
        "  bearing       {} balls, d = {:.3} mm, D = {:.3} mm, contact angle {:.1}°",
        g.balls,
        g.ball_diameter_m * 1e3,
        g.pitch_diameter_m * 1e3,
        g.contact_angle_rad.to_degrees()
    );
    let _ = writeln!(
        s,
        "  char. angles  outer race {:.2}°  inner race {:.2}°  ball {:.2}° (both races; {:.2}° once per race)",
        a.outer_race, a.inner_race, a.ball, a.ball_once_per_race
    );
    let o = &d.orders;
    let _ = writeln!(
        s,
        "  orders        FTF {:.4}  BPFO {:.4}  BPFI {:.4}  BSF {:.4}  2×BSF {:.4}",
        o.ftf, o.bpfo, o.bpfi, o.bsf, o.two_bsf
    );
    let src = match d.band_source {
        BandSource::User => "given with --band",
        BandSource::Default => "default wide band; set one with --band LO:HI",
        BandSource::Auto => {
            "chosen automatically (kurtogram, then histogram evidence); set one with --band LO:HI"
        }
    };
    let _ = writeln!(
        s,
        "  band          {:.0}–{:.0} Hz, Butterworth order {} zero-phase ({src}); amplitude: {}",
        d.band_hz[0],
        d.band_hz[1],
        d.filter_order,
        d.amplitude.label()
    );
    if let Some(b) = band_selection_json(d) {
        let others: Vec<String> = b
            .rescored
            .iter()
            .filter(|c| !c.chosen)
            .take(4)
            .map(|c| {
                format!(
                    "{:.0}–{:.0} Hz ({:.2})",
                    c.band_hz[0],
                    c.band_hz[1],
                    c.evidence.unwrap_or(0.0)
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "  band search   evidence {:.2} from {} candidates; runners-up: {}",
            b.score,
            b.candidates_screened,
            others.join(", ")
        );
    }
    let m = &d.motion;
    let _ = writeln!(
        s,
        "  shaft         {:.1}° to {:.1}°, {} passes ({} forward, {} reverse), median {:.3} RPM, {:.0}% dwell dropped{}",
        m.angle_range_deg[0],
        m.angle_range_deg[1],
        m.passes,
        m.passes_by_direction[0],
        m.passes_by_direction[1],
        m.median_speed_rpm,
        m.dwell_fraction * 100.0,
        if m.wraps > 0 { format!(", {} encoder wraps undone", m.wraps) } else { String::new() }
    );
    let stat = d.histogram.statistic.label();
    let thresholds = if d.peaks.z_threshold_max > d.peaks.z_threshold + 0.005 {
        format!(
            "{:.2} to {:.2}",
            d.peaks.z_threshold, d.peaks.z_threshold_max
        )
    } else {
        format!("{:.2}", d.peaks.z_threshold)
    };
    let _ = writeln!(
        s,
        "  histogram     {} bands of {}° ({stat} statistic), {} tested ({:.0}° covered), significance z > {thresholds}",
        d.histogram.len(),
        d.histogram.bin_width_deg,
        d.peaks.bands_tested,
        m.coverage_deg,
    );
    let _ = writeln!(s);
    if d.peaks.groups.is_empty() {
        let _ = writeln!(s, "peak groups: none");
    } else {
        let _ = writeln!(s, "peak groups:");
        let _ = writeln!(
            s,
            "  #   centre °   width °   amplitude      z   passes   conf.   peaks °"
        );
        for (i, g) in d.peaks.groups.iter().enumerate() {
            let peaks: Vec<String> = g
                .peaks
                .iter()
                .map(|p| format!("{:.1}", p.angle_deg))
                .collect();
            let _ = writeln!(
                s,
                "  {:<3} {:>8.1}  {:>8.1}  {:>10.3}  {:>5.1}  {:>7}   {:>5.2}   {}",
                i,
                g.angle_deg,
                g.width_deg,
                g.amplitude,
                g.z,
                g.passes,
                d.group_confidence.get(i).map_or(0.0, |c| c.confidence),
                peaks.join(", ")
            );
        }
    }
    for (i, c) in d.companions.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {:<3} {:>8.1}  companion: z {:.1} over the targeted threshold {:.1}, where the {} predicts a hit {}× away",
            d.peaks.groups.len() + i,
            c.angle_deg,
            c.z,
            c.z_threshold,
            nice(c.fault),
            c.multiple
        );
    }
    if d.peaks.groups.len() + d.companions.len() >= 2 {
        let _ = writeln!(s);
        let _ = writeln!(s, "spacings (best multiple of each characteristic angle):");
        let _ = writeln!(
            s,
            "  groups   spacing °   outer race      inner race      ball"
        );
        let n = FaultKind::ALL.len();
        for chunk in d.matching.matches.chunks(n) {
            let mut line = format!(
                "  {}–{}     {:>8.1}  ",
                chunk[0].first, chunk[0].second, chunk[0].spacing_deg
            );
            for mm in chunk {
                let _ = write!(
                    line,
                    " {}×{:>6.1} ({:+.1}) {:.2}",
                    mm.multiple, mm.expected_deg, mm.error_deg, mm.score
                );
            }
            let _ = writeln!(s, "{line}");
        }
        let _ = writeln!(s);
        let scores: Vec<String> = d
            .matching
            .scores
            .iter()
            .map(|x| format!("{} {:.2}", nice(x.fault), x.score))
            .collect();
        let _ = writeln!(s, "scores: {}", scores.join(", "));
        for sc in &d.matching.scores {
            if let Some(c) = d.matching.comb(sc.fault) {
                let _ = writeln!(s, "  {:<11} {}", nice(sc.fault), comb_line(c));
            }
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "order spectrum: {}", order_line(&d.order_evidence));
    let _ = writeln!(s, "comb scan:      {}", comb_scan_line(&d.comb_scan));
    let _ = writeln!(s, "severity:       {}", severity_line(&d.severity));
    let _ = writeln!(s);
    let _ = writeln!(s, "verdict: {} (confidence {:.2})", d.verdict, d.confidence);
    let _ = writeln!(s, "  {}", d.explanation);
    s
}
