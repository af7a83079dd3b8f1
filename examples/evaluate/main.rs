//! Randomised evaluation of the diagnosis on synthetic recordings (issue 4's acceptance set).
//!
//! ```sh
//! scripts/evaluate.sh                       # dev set, 200 cases
//! cargo run --release --example evaluate -- --set dev --count 200
//! cargo run --release --example evaluate -- --set dev --case 1007   # one case in detail
//! cargo run --release --example evaluate -- --set dev --first 300 --count 300  # seeds 1300-1599
//! ```
//!
//! Every case is drawn from a seeded generator. The recording is written as CSV text (with
//! varied column names and order, some without a time column) and read back with the same
//! `ingest` and calibration code the CLI uses, then diagnosed with the default settings. The
//! `dev` set uses seeds from 1000 and the `heldout` set seeds from 9 000 000; tune only on
//! `dev`.
//!
//! Sessions 1–13 studied the dev set's first 300 cases (seeds 1000–1299) only, and the rules
//! chosen there fit them better than the distribution: on 2026-12-24 the same build scored
//! 0.62 / 0.80 / 0.03 / 0.70 (isolation, detection, false alarms, `unidentified` when not
//! isolable) on them, 0.49 / 0.72 / 0.17 / 0.59 on the next 300 (`--first 300`, seeds
//! 1300–1599, never looked at before), 0.52 / 0.74 / 0.25 / 0.62 on the 300 after
//! (`--first 600`) and 0.65 / 0.86 / 0.17 / 0.70 on the held-out 200. So choose a change on
//! the first two slices (and on `sim-dev`), and check it on the third before keeping it; the
//! README says how the first change so checked failed. Session 15 checked its change on
//! `--first 900` (seeds 1900–2199); `--first 1200` is the next unseen slice.
//!
//! `--set sim-dev` and `--set sim-heldout` draw their cases from the paper's multi-body
//! simulator instead (module `sim`, whose docs say what is drawn): physics the pipeline was
//! not built against. Study on `sim-dev`; `sim-heldout` only measures.
//!
//! # What is drawn (U uniform)
//! - bearing: with `--bearings mixed` (the default) the catalogue (every entry equally likely)
//!   with probability 3/4, the paper's bearing otherwise;
//! - fault: none with probability 0.2, else outer race, inner race or ball equally likely;
//!   spall position U 0–360°, width U 1–4° (the paper's 2.9° default lies inside);
//! - motion, each with probability 1/4, long enough for 1.4–3 × the largest characteristic
//!   angle (for 5 % of the faulty cases only 0.3–0.8 × the smallest, so that one hit group
//!   at most is seen; with a narrow or misplaced load zone longer strokes can show one group
//!   too):
//!   trapezoidal oscillation (0.5–10 RPM, dwell U 0.5–5 s, ramps up to 20 % of the stroke),
//!   sinusoidal oscillation (period U 5–40 s), one-way rotation (1–60 RPM, either sign, speed
//!   variation U 0–50 %, smooth random), start-stop with reversals (1–10 RPM);
//! - sample rate from {10, 12.8, 20, 25.6, 48, 50, 51.2} kHz; resonance U 1.5–10 kHz (at most
//!   fs / 2.6), ζ U 0.01–0.06; a second, low mode (U 150–600 Hz) with probability 1/2;
//! - SNR (peak of the strongest actual hit over the noise RMS) in four levels: 1.5–2 (p 0.15),
//!   2–4 (0.30), 4–8 (0.30), 8–12 (0.25), uniform within a level;
//! - slip U 0–3 %, its variation U 0–0.8; load direction 270 ± 20° (p 0.7) or anywhere; load
//!   zone extent U 0.4–0.8, floor U 0.02–0.15; entry/exit ratio U 0.4–0.7; amplitude jitter
//!   U 0.05–0.25; speed exponent U 0–1;
//! - angle channel (each p 1/5): degrees, radians, wrapped degrees, wrapped radians (half of
//!   the wrapped ones quantised to 4096 counts per turn), potentiometer volts (20–60 °/V,
//!   noise U 0–0.3°); offset U ±180°;
//! - disturbances, on healthy and faulty cases alike: spurious impulses with probability 1/2
//!   (rate U 0–1 /s, peaks U 0–2 × the strongest actual hit), line hum with probability 1/2 (50 or
//!   60 Hz, 1–5 harmonics, fundamental U 0–2 × the noise RMS).
//!
//! # Ground truth
//! From the generator's impact list: impacts closer than min(15°, 0.4 α) form one hit group (α
//! the fault's characteristic angle: on a large slewing bearing α is a few degrees, and a
//! fixed 15° merged its distinct hit locations into one; dev case 1296), a group counts
//! when its strongest impact reaches a third of the strongest overall, and a faulty case is
//! *identifiable* with two or more groups, *not isolable* with one, or when another fault kind's
//! characteristic angle lies within the largest slip (3 %) of the true one's, so that no
//! spacing can tell the two apart (dev case 1028: 3.77° and 3.69° on a pitch bearing).
//!
//! # Options
//! `--set dev|heldout|sim-dev|sim-heldout`, `--count N`, `--statistic mean|rms|peak`, `--bearings
//! mixed|catalogue|paper`, `--threads N`, `--direction-z Z` (the peak stage's cross-direction consistency threshold;
//! `-inf` turns it off), `--trim-z Z` and `--trim-ratio R` (the strongest-pass-out check's
//! absolute and relative thresholds), `--trim-alpha A` (its significance level; 0: off), `--min-independent K` (the band search's narrowest band
//! on a fast shaft, in independent envelope values per angle band), `--unchecked-evidence E` (the comb evidence groups need
//! when none was seen to recur), `--band LO:HI` (a fixed band for every case), `--oracle-band`
//! (each case's band from its true resonance, ± max(2ζf, 150 Hz): the band search's share of
//! the misses; with `ORACLE_M=M` in the environment its false-alarm probability is divided by
//! M, as if M bands had been searched), `--consistency required|report` (the cross-pass consistency test of
//! `angle_diag::consistency`: drop inconsistent peaks, the default, or only report the counts),
//! `--consistency-pi P` and `--consistency-alpha A` (its cell exceedance and level),
//! `--verbose` (one line per case), `--case SEED` (one
//! case in detail, of the simulator's sets too; `--png PATH` draws its histogram; with `EVAL_DUMP=1` in the environment
//! it also lists the histogram bands around each group and companion, and around the
//! angles listed in `EVAL_DUMP_AT=A,B,…`; with `EVAL_DUMP_ALL=FILE` it writes every band of
//! the histogram to a CSV: value, terms, trimmed values and terms, passes, samples, z),
//! `--write DIR` (write every case as
//! `SEED.csv` plus `SEED-impacts.csv`, and an index `cases.csv` with the `angle-diag diagnose`
//! flags that read it; the CSVs can be large). To measure what a disturbance costs, the
//! environment variables `EVAL_NO_SLIP`, `EVAL_NO_SPUR` and `EVAL_NO_HUM` set every case's
//! slip, spurious-impulse rate or hum to 0 (the other draws unchanged). `EXP_MIN_RISE=R`,
//! `EXP_COMP_MARGIN=M` and `EXP_MIN_PROM=P` override the companion search's rise floor and z
//! margin and the peak stage's prominence floor, `EXP_NO_HIT_SPECTRUM` turns the band
//! search's hit-spectrum stage off, `EXP_COMP_LONE` limits the companion search to a lone
//! group, `EXP_NO_EDGES` turns the peak stage's edge search off, and `EXP_NO_TWO_OUT` the peak
//! stage's two-passes-out rule for records of frequent one-off impulses; `EXP_DRIFT_ALPHA=A` and `EXP_DRIFT_BANDS=R` set
//! the peak stage's slip-drift level and window (`PeakConfig::drift_alpha`,
//! `ConsistencyConfig::drift_bands`; α = 0 turns it off). With `--verbose` each group's cross-pass count carries its
//! consistency verdict (`c` consistent, `i` inconsistent, `u` undetermined). Below the table
//! the summary gives the 95 % Wilson intervals of the four rates over the whole set (a few
//! hundred cases leave each rate uncertain by ± 0.05–0.15: 6 false alarms in 41 healthy
//! records is 0.07–0.28), and it ends with how the verdicts of the cases that cannot be
//! isolated split (the simulated fault is known, so a typed verdict can be checked).

mod sim;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use angle_diag::angle::{AngleCalibration, AngleUnit};
use angle_diag::catalogue;
use angle_diag::consistency::ConsistencyMode;
use angle_diag::diagnose::{diagnose, DiagnoseConfig};
use angle_diag::histogram::BandStatistic;
use angle_diag::ingest::{read_csv, ColumnSpec, IngestConfig, TimeBase};
use angle_diag::matching::Verdict;
use angle_diag::synth::{
    self, AngleChannel, MotionProfile, ResonanceMode, SpeedModulation, SynthConfig,
};
use angle_diag::{BearingGeometry, FaultKind, Recording};

/// Impacts closer than this form one ground-truth hit group (at most; see [`truth`]).
const MERGE_DEG: f64 = 15.0;
/// The largest cage slip the set draws (3 %).
const MAX_SLIP: f64 = 0.03;

/// `--direction-z`: overrides [`angle_diag::peaks::PeakConfig::direction_consistency_z`].
static DIRECTION_Z: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
/// `--trim-z`: overrides [`angle_diag::peaks::PeakConfig::strongest_pass_out_z`] (`-inf`: off).
static TRIM_Z: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
/// `--no-angle-screen`: leaves the angle screen out of the band search.
static NO_ANGLE_SCREEN: std::sync::OnceLock<()> = std::sync::OnceLock::new();
/// `--trim-ratio`: overrides [`angle_diag::peaks::PeakConfig::strongest_pass_out_ratio`].
static TRIM_RATIO: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
/// `--trim-alpha`: overrides [`angle_diag::peaks::PeakConfig::strongest_pass_out_alpha`] (0: off).
static TRIM_ALPHA: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
/// `--min-independent K`: overrides
/// [`angle_diag::band::BandSearchConfig::min_independent_samples`].
static MIN_INDEPENDENT: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
/// `--unchecked-evidence`: overrides [`angle_diag::matching::MatchConfig::unchecked_min_evidence`].
static UNCHECKED_EVIDENCE: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
/// `--band LO:HI`: a fixed band instead of the automatic choice (to study the band search).
static BAND: std::sync::OnceLock<[f64; 2]> = std::sync::OnceLock::new();
/// `--oracle-band`: every case's band from its true resonance (to study the band search).
static ORACLE_BAND: std::sync::OnceLock<()> = std::sync::OnceLock::new();

/// `--consistency`: overrides the cross-pass consistency mode.
static CONSISTENCY: std::sync::OnceLock<ConsistencyMode> = std::sync::OnceLock::new();
/// `--consistency-pi P`, `--consistency-alpha A`: the cell exceedance and the test's level.
static CONSISTENCY_PI: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
static CONSISTENCY_ALPHA: std::sync::OnceLock<f64> = std::sync::OnceLock::new();

/// The diagnosis settings of every case: the defaults, with the `--statistic` and
/// `--direction-z` overrides.
/// A number from the environment (the module docs list the variables).
fn env_f64(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|s| s.parse().ok())
}

fn diagnose_config(case: &Case, statistic: BandStatistic) -> DiagnoseConfig {
    let mut cfg = settings(case.cfg.geometry, statistic);
    if ORACLE_BAND.get().is_some() {
        // The resonance's half-power band (± ζ f), widened to at least ± 150 Hz: what a
        // perfect band search would pick. Only to measure the band search's share of misses.
        let (f, z) = (case.cfg.resonance_hz, case.cfg.damping_ratio);
        let half = (2.0 * z * f).max(150.0);
        cfg.band = angle_diag::diagnose::BandChoice::Fixed {
            lo_hz: f - half,
            hi_hz: (f + half).min(0.45 * case.cfg.sample_rate_hz),
        };
        if let Some(m) = env_f64("ORACLE_M") {
            cfg.peaks.false_alarm_probability /= m;
        }
    }
    cfg
}

/// The diagnosis settings for a bearing: the defaults, with the command line's and the
/// environment's overrides (all but `--oracle-band`, which needs the synthetic case).
fn settings(geometry: BearingGeometry, statistic: BandStatistic) -> DiagnoseConfig {
    let mut cfg = DiagnoseConfig::new(geometry);
    cfg.histogram.statistic = statistic;
    if let Some(v) = env_f64("EXP_MIN_RISE") {
        cfg.companion.min_rise = v;
    }
    if let Some(v) = env_f64("EXP_COMP_MARGIN") {
        cfg.companion.z_margin = v;
    }
    if let Some(v) = env_f64("EXP_DRIFT_ALPHA") {
        cfg.peaks.drift_alpha = v;
    }
    if let Some(v) = env_f64("EXP_DRIFT_BANDS") {
        cfg.peaks.pass_consistency.drift_bands = v as usize;
    }
    if let Some(v) = env_f64("EXP_MIN_PROM") {
        cfg.peaks.min_prominence = v;
    }
    if std::env::var_os("EXP_COMP_LONE").is_some() {
        cfg.companion.mode = angle_diag::companion::CompanionSearch::LoneGroup;
    }
    if std::env::var_os("EXP_NO_EDGES").is_some() {
        cfg.peaks.edge_alpha = 0.0;
    }
    if std::env::var_os("EXP_NO_TWO_OUT").is_some() {
        cfg.peaks.two_out_coincidences = f64::INFINITY;
    }
    if std::env::var_os("EXP_NO_HIT_SPECTRUM").is_some() {
        cfg.band_search.hit_spectrum = false;
    }
    if let Some(&z) = DIRECTION_Z.get() {
        cfg.peaks.direction_consistency_z = z;
    }
    if let Some(&z) = TRIM_Z.get() {
        cfg.peaks.strongest_pass_out_z = z;
    }
    if NO_ANGLE_SCREEN.get().is_some() {
        cfg.band_search.angle_screen = false;
    }
    if let Some(&r) = TRIM_RATIO.get() {
        cfg.peaks.strongest_pass_out_ratio = r;
    }
    if let Some(&a) = TRIM_ALPHA.get() {
        cfg.peaks.strongest_pass_out_alpha = a;
    }
    if let Some(&k) = MIN_INDEPENDENT.get() {
        cfg.band_search.min_independent_samples = k;
    }

    if let Some(&e) = UNCHECKED_EVIDENCE.get() {
        cfg.matching.unchecked_min_evidence = e;
    }
    if let Some(&[lo_hz, hi_hz]) = BAND.get() {
        cfg.band = angle_diag::diagnose::BandChoice::Fixed { lo_hz, hi_hz };
    }
    if let Some(&m) = CONSISTENCY.get() {
        cfg.peaks.pass_consistency.mode = m;
    }
    if let Some(&p) = CONSISTENCY_PI.get() {
        cfg.peaks.pass_consistency.cell_exceedance = p;
    }
    if let Some(&a) = CONSISTENCY_ALPHA.get() {
        cfg.peaks.pass_consistency.false_alarm_probability = a;
    }
    cfg
}

/// A small deterministic generator for drawing cases (SplitMix64).
struct Draw(u64);
impl Draw {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[(self.next() % xs.len() as u64) as usize]
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// An SNR level and a value in it (see the module docs): 1.5–2 (p 0.15), 2–4 (0.30),
    /// 4–8 (0.30), 8–12 (0.25), uniform within the level.
    fn snr(&mut self) -> (&'static str, f64) {
        let u = self.unit();
        if u < 0.15 {
            ("1.5-2", self.range(1.5, 2.0))
        } else if u < 0.45 {
            ("2-4", self.range(2.0, 4.0))
        } else if u < 0.75 {
            ("4-8", self.range(4.0, 8.0))
        } else {
            ("8-12", self.range(8.0, 12.0))
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Truth {
    Fault(FaultKind),
    NotIsolable,
    Healthy,
    /// The case could not be generated or simulated, so it has no truth; it counts only as
    /// an error.
    Unknown,
}

impl Truth {
    fn label(self) -> &'static str {
        match self {
            Truth::Fault(FaultKind::OuterRace) => "outer race",
            Truth::Fault(FaultKind::InnerRace) => "inner race",
            Truth::Fault(FaultKind::Ball) => "ball",
            Truth::NotIsolable => "not isolable",
            Truth::Healthy => "healthy",
            Truth::Unknown => "unknown (failed)",
        }
    }
}

/// Where the bearings of the set come from.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Bearings {
    /// Catalogue with probability 3/4, the paper's bearing otherwise.
    Mixed,
    Catalogue,
    Paper,
}

struct Case {
    cfg: SynthConfig,
    bearing: &'static str,
    motion: &'static str,
    snr_level: &'static str,
    csv_style: usize,
}

fn draw_case(seed: u64, bearings: Bearings) -> Case {
    let mut d = Draw(seed.wrapping_mul(0x2545F4914F6CDD1D) ^ 0x5851F42D4C957F2D);
    let mut cfg = SynthConfig {
        seed,
        ..SynthConfig::default()
    };
    let from_catalogue = match bearings {
        Bearings::Paper => false,
        Bearings::Catalogue => true,
        Bearings::Mixed => d.chance(0.75),
    };
    let bearing = if from_catalogue {
        let entries = catalogue::entries();
        let e = &entries[(d.next() % entries.len() as u64) as usize];
        cfg.geometry = e.geometry();
        e.name
    } else {
        "paper"
    };
    cfg.fault = if d.chance(0.2) {
        None
    } else {
        Some(d.pick(&FaultKind::ALL))
    };
    cfg.fault_position_deg = d.range(0.0, 360.0);
    let ball_spacing_deg = 360.0 / f64::from(cfg.geometry.balls.max(1));
    cfg.fault_width_deg = d.range(1.0, 4.0).min(0.9 * ball_spacing_deg.min(90.0));
    cfg.cage_start_deg = d.range(0.0, 360.0);
    cfg.faulty_ball = (d.next() % u64::from(cfg.geometry.balls)) as usize;
    let angles = cfg.geometry.characteristic_angles_deg();
    let largest = angles.outer_race.max(angles.inner_race);
    // Strokes long enough for two groups most of the time; for 5 % of the faulty cases too
    // short for more than one (the load zone makes about as many again not isolable).
    let short = cfg.fault.is_some() && d.chance(0.05);
    let sweep = if short {
        d.range(0.3, 0.8) * angles.ball.min(angles.inner_race)
    } else {
        d.range(1.4, 3.0) * largest
    };
    let (motion, profile, duration) = match d.next() % 4 {
        0 => {
            let rpm = d.range(0.5, 10.0);
            let stroke_s = sweep / (rpm * 6.0);
            let dwell = d.range(0.5, 5.0);
            (
                "trapezoid",
                MotionProfile::Trapezoidal {
                    speed_rpm: rpm,
                    stroke_s,
                    dwell_s: dwell,
                    ramp_s: d.range(0.0, 0.2) * stroke_s,
                },
                2.0 * (stroke_s + dwell) * d.range(1.0, 2.0),
            )
        }
        1 => {
            let period = d.range(5.0, 40.0);
            (
                "sine",
                MotionProfile::Sinusoidal {
                    amplitude_deg: sweep / 2.0,
                    period_s: period,
                },
                period * d.range(1.5, 3.0),
            )
        }
        2 => {
            let rpm = d.range(1.0, 60.0);
            let revs = d.range(1.5, 4.0) * largest / 360.0 + if short { 0.0 } else { 1.0 };
            (
                "oneway",
                MotionProfile::OneWay {
                    mean_rpm: if d.chance(0.5) { rpm } else { -rpm },
                    variation: d.range(0.0, 0.5),
                    modulation_period_s: d.range(1.0, 10.0),
                    modulation: SpeedModulation::SmoothRandom,
                },
                (if short { sweep / 360.0 } else { revs }) * 60.0 / rpm,
            )
        }
        _ => {
            let rpm = d.range(1.0, 10.0);
            (
                "startstop",
                MotionProfile::StartStop {
                    max_rpm: rpm,
                    mean_segment_s: d.range(1.0, 4.0),
                },
                (sweep * 2.5 / (rpm * 6.0 * 0.5)).max(8.0),
            )
        }
    };
    cfg.profile = profile;
    cfg.sample_rate_hz = d.pick(&[
        10_000.0, 12_800.0, 20_000.0, 25_600.0, 48_000.0, 50_000.0, 51_200.0,
    ]);
    cfg.resonance_hz = d.range(1500.0, 10_000.0f64.min(cfg.sample_rate_hz / 2.6));
    cfg.damping_ratio = d.range(0.01, 0.06);
    cfg.second_mode = if d.chance(0.5) {
        Some(ResonanceMode {
            frequency_hz: d.range(150.0, 600.0),
            damping_ratio: d.range(0.03, 0.12),
            relative_gain: d.range(0.2, 1.0),
        })
    } else {
        None
    };
    // Keep recordings within a few million samples.
    cfg.duration_s = duration.clamp(2.0, 4.0e6 / cfg.sample_rate_hz);
    let (snr_level, snr) = d.snr();
    cfg.snr = snr;
    cfg.slip = d.range(0.0, MAX_SLIP);
    cfg.slip_variation = d.range(0.0, 0.8);
    cfg.load_direction_deg = if d.chance(0.7) {
        270.0 + d.range(-20.0, 20.0)
    } else {
        d.range(0.0, 360.0)
    };
    cfg.load_zone_extent = d.range(0.4, 0.8);
    cfg.load_floor = d.range(0.02, 0.15);
    cfg.entry_to_exit_ratio = d.range(0.4, 0.7);
    cfg.amplitude_jitter = d.range(0.05, 0.25);
    cfg.impact_speed_exponent = d.range(0.0, 1.0);
    cfg.angle_channel = match d.next() % 5 {
        0 => AngleChannel::Degrees,
        1 => AngleChannel::Radians,
        2 => AngleChannel::WrappedDegrees,
        3 => AngleChannel::WrappedRadians,
        _ => AngleChannel::Volts {
            deg_per_volt: d.range(20.0, 60.0),
        },
    };
    let wrapped = matches!(
        cfg.angle_channel,
        AngleChannel::WrappedDegrees | AngleChannel::WrappedRadians
    );
    cfg.angle_quantum_deg = if wrapped && d.chance(0.5) {
        360.0 / 4096.0
    } else {
        0.0
    };
    cfg.angle_offset_deg = d.range(-180.0, 180.0);
    cfg.angle_noise_deg = if matches!(cfg.angle_channel, AngleChannel::Volts { .. }) {
        d.range(0.0, 0.3)
    } else {
        0.0
    };
    cfg.spurious_impulses_per_s = if d.chance(0.5) {
        d.range(0.0, 1.0)
    } else {
        0.0
    };
    cfg.hum_hz = if d.chance(0.5) { 50.0 } else { 60.0 };
    cfg.hum_harmonics = 1 + (d.next() % 5) as usize;
    cfg.hum_amplitude = if d.chance(0.5) {
        d.range(0.0, 2.0) * cfg.noise_rms
    } else {
        0.0
    };
    Case {
        cfg,
        bearing,
        motion,
        snr_level,
        csv_style: (d.next() % 3) as usize,
    }
}

fn truth(out: &synth::SynthOutput, fault: Option<FaultKind>, geometry: &BearingGeometry) -> Truth {
    let hits: Vec<(f64, f64)> = out
        .impacts
        .iter()
        .map(|h| (h.shaft_angle_deg, h.amplitude))
        .collect();
    truth_of(&hits, fault, geometry)
}

/// The ground truth of a case from its hits, each as (shaft angle in degrees, peak
/// amplitude): see the module docs.
fn truth_of(hits: &[(f64, f64)], fault: Option<FaultKind>, geometry: &BearingGeometry) -> Truth {
    let Some(kind) = fault else {
        return Truth::Healthy;
    };
    // Impacts closer than this are one group: 15°, or less on a bearing whose hits are
    // closer than 37.5° (a large slewing bearing's rollers hit every few degrees, and 15°
    // would merge its distinct hit locations into one "group").
    let angles = geometry.characteristic_angles_deg();
    let spacing = match kind {
        FaultKind::OuterRace => angles.outer_race,
        FaultKind::InnerRace => angles.inner_race,
        FaultKind::Ball => angles.ball,
    };
    let merge_deg = MERGE_DEG.min(0.4 * spacing);
    let max = hits.iter().map(|h| h.1).fold(0.0, f64::max);
    let mut strong: Vec<f64> = hits
        .iter()
        .filter(|h| h.1 >= max / 3.0)
        .map(|h| h.0)
        .collect();
    strong.sort_by(|a, b| a.total_cmp(b));
    let mut groups = 0;
    let mut last = f64::NEG_INFINITY;
    for a in strong {
        if a - last > merge_deg {
            groups += 1;
        }
        last = a;
    }
    // Two kinds whose characteristic angles lie closer than the largest slip the set draws
    // space their hits alike: no spacing test can tell them apart (the outer and inner race
    // of a large slewing bearing, 3.77° and 3.69° on the pitch-5mw; dev case 1028).
    let alike = [angles.outer_race, angles.inner_race, angles.ball]
        .iter()
        .any(|&other| other != spacing && (spacing / other - 1.0).abs() < MAX_SLIP);
    match groups {
        0 => Truth::Healthy,
        1 => Truth::NotIsolable,
        _ if alike => Truth::NotIsolable,
        _ => Truth::Fault(kind),
    }
}

/// The CSV a logger might write, and how to read it back (as `IngestConfig` and as the CLI's
/// flags).
struct CsvCase {
    text: String,
    ingest: IngestConfig,
    calibration: AngleCalibration,
    cli_flags: String,
}

fn write_csv(out: &synth::SynthOutput, case: &Case) -> CsvCase {
    let rec = &out.recording;
    let (unit, k, unit_flag) = match case.cfg.angle_channel {
        AngleChannel::Degrees | AngleChannel::WrappedDegrees => (AngleUnit::Degrees, None, "deg"),
        AngleChannel::Radians | AngleChannel::WrappedRadians => (AngleUnit::Radians, None, "rad"),
        AngleChannel::Volts { deg_per_volt } => (AngleUnit::Volts, Some(deg_per_volt), "volt"),
    };
    let mut s = String::with_capacity(rec.len() * 32);
    let (header, with_time) = match case.csv_style {
        0 => ("time_s,accel_y_m_s2,shaft_angle", true),
        1 => ("Angle [raw], Time (s), Acc Y [g]", true),
        _ => ("acc,angle", false),
    };
    s += header;
    s += "\n";
    for i in 0..rec.len() {
        let (t, a, g) = (rec.time_s[i], rec.accel[i], out.raw_angle[i]);
        let _ = match case.csv_style {
            0 => writeln!(s, "{t:.7},{a:.5},{g:.6}"),
            1 => writeln!(s, "{g:.6}, {t:.7}, {a:.5}"),
            _ => writeln!(s, "{a:.5},{g:.6}"),
        };
    }
    let ingest = IngestConfig {
        time: if with_time {
            TimeBase::Column(if case.csv_style == 0 {
                ColumnSpec::Name("time_s".into())
            } else {
                ColumnSpec::Index(1)
            })
        } else {
            TimeBase::SampleRate(rec.sample_rate_hz)
        },
        accel: match case.csv_style {
            0 => ColumnSpec::Name("accel_y_m_s2".into()),
            1 => ColumnSpec::Name("Acc Y [g]".into()),
            _ => ColumnSpec::Index(0),
        },
        angle: match case.csv_style {
            0 => ColumnSpec::Index(2),
            1 => ColumnSpec::Name("Angle [raw]".into()),
            _ => ColumnSpec::Name("angle".into()),
        },
        ..IngestConfig::default()
    };
    let columns = match case.csv_style {
        0 => "--time-col time_s --accel-col accel_y_m_s2 --angle-col 2".to_string(),
        1 => "--time-col 1 --accel-col 'Acc Y [g]' --angle-col 'Angle [raw]'".to_string(),
        _ => format!(
            "--sample-rate {} --accel-col 0 --angle-col angle",
            rec.sample_rate_hz
        ),
    };
    let mut cli_flags = format!(
        "{columns} --angle-unit {unit_flag} --angle-offset={}",
        case.cfg.angle_offset_deg
    );
    if let Some(k) = k {
        let _ = write!(cli_flags, " --deg-per-volt {k}");
    }
    CsvCase {
        text: s,
        ingest,
        calibration: AngleCalibration {
            unit,
            deg_per_volt: k,
            offset_deg: case.cfg.angle_offset_deg,
        },
        cli_flags,
    }
}

/// Reads the CSV back like the CLI.
fn read_back(csv: &CsvCase) -> Result<Recording, String> {
    let raw = read_csv(csv.text.as_bytes(), Path::new("case.csv"), &csv.ingest)
        .map_err(|e| e.to_string())?;
    let angle = csv
        .calibration
        .apply(&raw.angle_raw)
        .map_err(|e| e.to_string())?;
    Ok(Recording {
        sample_rate_hz: raw.sample_rate_hz,
        time_s: raw.time_s,
        accel: raw.accel,
        shaft_angle_deg: angle,
    })
}

fn impacts_csv(out: &synth::SynthOutput) -> String {
    let mut s = String::from("time_s,shaft_angle_deg,ball,race,edge,amplitude\n");
    for h in &out.impacts {
        let _ = writeln!(
            s,
            "{:.7},{:.4},{},{:?},{:?},{:.4}",
            h.time_s, h.shaft_angle_deg, h.ball, h.race, h.edge, h.amplitude
        );
    }
    s
}

struct Outcome {
    truth: Truth,
    /// The fault simulated (also for a case that cannot be isolated).
    fault: Option<FaultKind>,
    verdict: Result<Verdict, String>,
    motion: &'static str,
    snr_level: &'static str,
    line: String,
    index_row: String,
}

/// Generates the case so that its strongest actual hit has the drawn SNR (impulse peak over
/// noise RMS): a spall outside the load zone hits weakly, and the drawn SNR must describe the
/// recording, not a full-load hit that never happens.
///
/// A start-stop draw can stand still for a whole short recording; such a draw is redrawn
/// (with another seed of the generator's random streams), since "the shaft never moves" is an
/// input error, not a diagnosis case.
fn generate(case: &mut Case) -> Result<synth::SynthOutput, synth::SynthError> {
    // Ablations (see the module docs): the draws are made, then zeroed.
    if std::env::var_os("EVAL_NO_SLIP").is_some() {
        case.cfg.slip = 0.0;
    }
    if std::env::var_os("EVAL_NO_SPUR").is_some() {
        case.cfg.spurious_impulses_per_s = 0.0;
    }
    if std::env::var_os("EVAL_NO_HUM").is_some() {
        case.cfg.hum_amplitude = 0.0;
    }
    let mut out = synth::generate(&case.cfg)?;
    for _ in 0..8 {
        let a = &out.recording.shaft_angle_deg;
        let (lo, hi) = a
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        if hi - lo >= 10.0 {
            break;
        }
        case.cfg.seed = case.cfg.seed.wrapping_add(1 << 32);
        out = synth::generate(&case.cfg)?;
    }
    let strongest = out.impacts.iter().map(|h| h.amplitude).fold(0.0, f64::max);
    if strongest <= 0.0 {
        return Ok(out);
    }
    let wanted = case.cfg.snr * case.cfg.noise_rms;
    let drawn_snr = case.cfg.snr;
    case.cfg.snr *= wanted / strongest;
    // Spurious impulses up to twice the strongest actual hit, not twice a full-load hit that
    // may never happen (the generator scales them by the full-load peak).
    case.cfg.spurious_peak_ratio = 2.0 * drawn_snr / case.cfg.snr;
    synth::generate(&case.cfg)
}

fn write_file(dir: &Path, name: &str, text: &str) -> Result<(), String> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn run_case(
    seed: u64,
    bearings: Bearings,
    statistic: BandStatistic,
    write_dir: Option<&Path>,
) -> Outcome {
    let mut case = draw_case(seed, bearings);
    let drawn_snr = case.cfg.snr;
    let out = match generate(&mut case) {
        Ok(o) => o,
        Err(e) => {
            return Outcome {
                truth: Truth::Unknown,
                fault: case.cfg.fault,
                verdict: Err(format!("synth: {e}")),
                motion: case.motion,
                snr_level: case.snr_level,
                line: format!("seed {seed}: synth error {e}"),
                index_row: String::new(),
            }
        }
    };
    let t = truth(&out, case.cfg.fault, &case.cfg.geometry);
    let csv = write_csv(&out, &case);
    let mut evidence = String::new();
    let mut verdict = read_back(&csv).and_then(|rec| {
        diagnose(&rec, &diagnose_config(&case, statistic))
            .map(|d| {
                let scores: Vec<String> = d
                    .matching
                    .scores
                    .iter()
                    .map(|s| format!("{}={:.2}", s.fault.as_str(), s.score))
                    .collect();
                let scan: Vec<String> = d
                    .comb_scan
                    .faults
                    .iter()
                    .map(|f| {
                        format!(
                            "{}={:.3}/{:.1}",
                            f.fault.as_str(),
                            f.p_value,
                            f.standardised
                        )
                    })
                    .collect();
                let hits: Vec<String> = d
                    .peaks
                    .groups
                    .iter()
                    .map(|g| match g.pass_consistency {
                        Some(c) => format!(
                            "{}/{}{}",
                            c.passes_hit,
                            c.passes,
                            match c.verdict {
                                angle_diag::consistency::BandVerdict::Consistent => "c",
                                angle_diag::consistency::BandVerdict::Inconsistent => "i",
                                angle_diag::consistency::BandVerdict::Undetermined => "u",
                            }
                        ),
                        None => "-".to_string(),
                    })
                    .collect();
                let conf: Vec<String> = d
                    .group_confidence
                    .iter()
                    .map(|g| {
                        format!(
                            "{:.2}/{:.2}/{:.2}/{}",
                            g.confidence,
                            g.significance,
                            g.recurrence,
                            g.direction_balance
                                .map_or("-".to_string(), |b| format!("{b:.2}"))
                        )
                    })
                    .collect();
                evidence = format!(
                    " passes {} groups {} companions {} scores {} comb scan {} groups' verdict {} conf {} passes hit {}",
                    d.motion.passes,
                    d.peaks.groups.len(),
                    d.companions.len(),
                    scores.join(","),
                    scan.join(","),
                    d.matching.verdict,
                    conf.join(","),
                    hits.join(",")
                );
                d.verdict
            })
            .map_err(|e| e.to_string())
    });
    if let Some(dir) = write_dir {
        let written = write_file(dir, &format!("{seed}.csv"), &csv.text)
            .and_then(|()| write_file(dir, &format!("{seed}-impacts.csv"), &impacts_csv(&out)));
        if let Err(e) = written {
            verdict = Err(e);
        }
    }
    let extras = format!(
        "{}{}",
        if case.cfg.spurious_impulses_per_s > 0.0 {
            format!(" spur {:.2}/s", case.cfg.spurious_impulses_per_s)
        } else {
            String::new()
        },
        if case.cfg.hum_amplitude > 0.0 {
            format!(" hum {:.1}", case.cfg.hum_amplitude)
        } else {
            String::new()
        }
    );
    let line = format!(
        "seed {seed:>7} {:<9} {:<8} {} snr {:>5.2} (full load {:>6.1}) res {:>5.0} Hz fs {:>5.0} slip {:.3}{extras} truth {:<12} verdict {:?}{evidence}",
        case.motion,
        case.bearing,
        match case.cfg.angle_channel {
            AngleChannel::Volts { .. } => format!("pot {:.2}°", case.cfg.angle_noise_deg),
            AngleChannel::Degrees | AngleChannel::Radians => "abs".to_string(),
            _ if case.cfg.angle_quantum_deg > 0.0 => "enc4096".to_string(),
            _ => "wrapped".to_string(),
        },
        drawn_snr,
        case.cfg.snr,
        case.cfg.resonance_hz,
        case.cfg.sample_rate_hz,
        case.cfg.slip,
        t.label(),
        verdict
    );
    let index_row = format!(
        "{seed},{},{},{},{},{:.3},{:.0},{:.0},{:.4},{:.3},{:.2},\"{seed}.csv --bearing {} {}\"",
        case.bearing,
        t.label(),
        case.motion,
        case.snr_level,
        drawn_snr,
        case.cfg.resonance_hz,
        case.cfg.sample_rate_hz,
        case.cfg.slip,
        case.cfg.spurious_impulses_per_s,
        case.cfg.hum_amplitude,
        case.bearing,
        csv.cli_flags.replace('\'', "")
    );
    Outcome {
        truth: t,
        fault: case.cfg.fault,
        verdict,
        motion: case.motion,
        snr_level: case.snr_level,
        line,
        index_row,
    }
}

/// The 95 % Wilson score interval of a proportion of `k` in `n` (E. B. Wilson, "Probable
/// inference, the law of succession, and statistical inference", JASA 22 (1927) 209–212):
/// `(p + z²/2n ± z √(p(1 − p)/n + z²/4n²)) / (1 + z²/n)` with z = 1.96; `None` for n = 0.
fn wilson_95(k: usize, n: usize) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let (n, z) = (n as f64, 1.959_964);
    let p = k as f64 / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

#[derive(Default, Clone, Copy)]
struct Tally {
    ident: usize,
    isolated: usize,
    faulty: usize,
    detected: usize,
    healthy: usize,
    false_alarm: usize,
    not_isolable: usize,
    said_unidentified: usize,
    errors: usize,
}

impl Tally {
    fn add(&mut self, o: &Outcome) {
        let v = match &o.verdict {
            Ok(v) => *v,
            Err(_) => {
                self.errors += 1;
                return;
            }
        };
        match o.truth {
            Truth::Fault(k) => {
                self.ident += 1;
                self.faulty += 1;
                if v == Verdict::from(k) {
                    self.isolated += 1;
                }
                if v != Verdict::None {
                    self.detected += 1;
                }
            }
            Truth::NotIsolable => {
                self.faulty += 1;
                self.not_isolable += 1;
                if v != Verdict::None {
                    self.detected += 1;
                }
                if v == Verdict::Unidentified {
                    self.said_unidentified += 1;
                }
            }
            Truth::Healthy => {
                self.healthy += 1;
                if v != Verdict::None {
                    self.false_alarm += 1;
                }
            }
            // Its verdict is always an error, counted above.
            Truth::Unknown => {}
        }
    }
    /// The 95 % Wilson score intervals of the four rates over the whole set: how far the
    /// figures of a few hundred cases can be trusted.
    fn intervals(&self) -> String {
        let i = |a: usize, b: usize| match wilson_95(a, b) {
            Some((lo, hi)) => format!("{lo:.2}–{hi:.2}"),
            None => "–".to_string(),
        };
        format!(
            "95 % intervals (Wilson): isolation {}, detection {}, false alarms {}, unidentified when not isolable {}",
            i(self.isolated, self.ident),
            i(self.detected, self.faulty),
            i(self.false_alarm, self.healthy),
            i(self.said_unidentified, self.not_isolable)
        )
    }
    fn row(&self, name: &str) -> String {
        let r = |a: usize, b: usize| {
            if b == 0 {
                "    –".to_string()
            } else {
                format!("{:>5.2}", a as f64 / b as f64)
            }
        };
        format!(
            "| {name:<17} | {:>4} | {} ({:>3}) | {} ({:>3}) | {} ({:>3}) | {} ({:>3}) | {:>3} |",
            self.ident + self.healthy + self.not_isolable + self.errors,
            r(self.isolated, self.ident),
            self.ident,
            r(self.detected, self.faulty),
            self.faulty,
            r(self.false_alarm, self.healthy),
            self.healthy,
            r(self.said_unidentified, self.not_isolable),
            self.not_isolable,
            self.errors
        )
    }
}

const VERDICTS: [Verdict; 5] = [
    Verdict::OuterRace,
    Verdict::InnerRace,
    Verdict::Ball,
    Verdict::Unidentified,
    Verdict::None,
];

/// `--case`: what the report leaves out (the band search's candidates, each group's
/// recurrence and cross-pass counts, with `EVAL_DUMP` the histogram bands around each group,
/// companion and `EVAL_DUMP_AT` angle), and with `--png` the histogram figure.
fn print_details(d: &angle_diag::diagnose::Diagnosis, seed: u64, png: Option<String>) {
    if let Some(sel) = &d.band_selection {
        if std::env::var_os("EVAL_ALL_CANDIDATES").is_some() {
            for c in &sel.candidates {
                println!(
                    "  candidate {:7.0}-{:7.0} Hz {:?} kurtosis {:7.3} z {:7.1}",
                    c.lo_hz, c.hi_hz, c.kind, c.kurtosis, c.kurtosis_z
                );
            }
        }
        for &i in &sel.rescored {
            let c = &sel.candidates[i];
            println!(
                "  rescored {:7.0}-{:7.0} Hz {:?} kurtosis {:7.3} z {:7.1} evidence {:?}",
                c.lo_hz, c.hi_hz, c.kind, c.kurtosis, c.kurtosis_z, c.evidence
            );
        }
    }
    for g in &d.peaks.groups {
        println!(
            "group {:8.2}°: recurrence {:?}, pass consistency {:?}",
            g.angle_deg, g.recurrence, g.pass_consistency
        );
    }
    if std::env::var_os("EVAL_DUMP").is_some() {
        let h = &d.histogram;
        let centres: Vec<f64> = d
            .peaks
            .groups
            .iter()
            .map(|g| g.angle_deg)
            .chain(d.companions.iter().map(|c| c.angle_deg))
            .chain(
                std::env::var("EVAL_DUMP_AT")
                    .ok()
                    .into_iter()
                    .flat_map(|v| {
                        v.split(',')
                            .filter_map(|x| x.parse::<f64>().ok())
                            .collect::<Vec<_>>()
                    }),
            )
            .collect();
        let top: Vec<String> = (0..h.len())
            .filter(|&k| d.peaks.z[k] > 2.5)
            .map(|k| format!("{:.1}°:{:.1}", h.centre_deg(k), d.peaks.z[k]))
            .collect();
        println!("  bands above z 2.5: {}", top.join(" "));
        for &centre in &centres {
            println!("  -- around {centre:.1}°");
            let c = h.band_of(centre).unwrap_or(0);
            for k in c.saturating_sub(6)..(c + 7).min(h.len()) {
                println!(
                    "  band {:4} {:7.1}° test {:9.4} trimmed {:9.4} terms {:5.1} tterms {:5.1} passes {:2} z {:6.2} fwd {:8.4} rev {:8.4}{}",
                    k, h.centre_deg(k), h.test[k], h.trimmed.get(k).copied().unwrap_or(f64::NAN),
                    h.terms[k], h.trimmed_terms.get(k).copied().unwrap_or(f64::NAN), h.passes[k], d.peaks.z[k],
                    h.by_direction[[0, k]], h.by_direction[[1, k]],
                    if d.peaks.rejected_as_impulse.get(k) == Some(&true) { " rejected as an impulse" } else { "" }
                );
            }
        }
    }
    if let Ok(path) = std::env::var("EVAL_DUMP_ALL") {
        let h = &d.histogram;
        let mut out = String::from(
            "band,centre_deg,test,terms,trimmed,trimmed_terms,trimmed_two,trimmed_two_terms,\
             passes,samples,z\n",
        );
        for k in 0..h.len() {
            out += &format!(
                "{},{},{},{},{},{},{},{},{},{},{}\n",
                k,
                h.centre_deg(k),
                h.test[k],
                h.terms[k],
                h.trimmed.get(k).copied().unwrap_or(f64::NAN),
                h.trimmed_terms.get(k).copied().unwrap_or(f64::NAN),
                h.trimmed_two.get(k).copied().unwrap_or(f64::NAN),
                h.trimmed_two_terms.get(k).copied().unwrap_or(f64::NAN),
                h.passes[k],
                h.counts[k],
                d.peaks.z[k]
            );
        }
        std::fs::write(path, out).expect("write dump");
    }
    if let Some(png) = png {
        let fig = angle_diag::plot::HistogramFigure {
            histogram: &d.histogram,
            peaks: &d.peaks,
            matching: &d.matching,
            comb_scan: Some(&d.comb_scan),
            angles: d.angles,
            title: format!("case {seed}"),
            subtitle: String::new(),
        };
        std::fs::write(
            png,
            angle_diag::plot::histogram_png(&fig, 1200, 600).expect("png"),
        )
        .expect("write");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let set = get("--set").unwrap_or_else(|| "dev".into());
    let count: u64 = get("--count").and_then(|s| s.parse().ok()).unwrap_or(100);
    let threads: usize = get("--threads").and_then(|s| s.parse().ok()).unwrap_or(2);
    let verbose = args.iter().any(|a| a == "--verbose");
    let bearings = match get("--bearings").as_deref() {
        None | Some("mixed") => Bearings::Mixed,
        Some("catalogue") => Bearings::Catalogue,
        Some("paper") => Bearings::Paper,
        Some(other) => {
            eprintln!("unknown --bearings {other}: expected mixed, catalogue or paper");
            std::process::exit(2);
        }
    };
    let statistic = match get("--statistic").as_deref() {
        Some("mean") => BandStatistic::Mean,
        Some("rms") => BandStatistic::Rms,
        Some("peak") => BandStatistic::PassPeak,
        _ => {
            DiagnoseConfig::new(SynthConfig::default().geometry)
                .histogram
                .statistic
        }
    };
    let base = match set.as_str() {
        "dev" => 1_000u64,
        "heldout" => 9_000_000u64,
        "sim-dev" => 2_000_000u64,
        "sim-heldout" => 8_000_000u64,
        other => {
            eprintln!("unknown --set {other}: expected dev, heldout, sim-dev or sim-heldout");
            std::process::exit(2);
        }
    };
    let simulated = set.starts_with("sim-");
    if let Some(z) = get("--direction-z").and_then(|s| s.parse::<f64>().ok()) {
        let _ = DIRECTION_Z.set(z);
    }
    if let Some(z) = get("--trim-z").and_then(|s| s.parse::<f64>().ok()) {
        let _ = TRIM_Z.set(z);
    }
    if args.iter().any(|a| a == "--no-angle-screen") {
        let _ = NO_ANGLE_SCREEN.set(());
    }
    if let Some(r) = get("--trim-ratio").and_then(|s| s.parse::<f64>().ok()) {
        let _ = TRIM_RATIO.set(r);
    }
    if let Some(a) = get("--trim-alpha").and_then(|s| s.parse::<f64>().ok()) {
        let _ = TRIM_ALPHA.set(a);
    }
    if let Some(k) = get("--min-independent").and_then(|s| s.parse::<f64>().ok()) {
        let _ = MIN_INDEPENDENT.set(k);
    }
    if let Some(e) = get("--unchecked-evidence").and_then(|s| s.parse::<f64>().ok()) {
        let _ = UNCHECKED_EVIDENCE.set(e);
    }
    if args.iter().any(|a| a == "--oracle-band") {
        let _ = ORACLE_BAND.set(());
    }
    if let Some(b) = get("--band") {
        let parts: Vec<f64> = b.split(':').filter_map(|x| x.parse().ok()).collect();
        let [lo, hi] = parts[..] else {
            eprintln!("--band {b}: expected LO:HI in Hz, e.g. 2300:2800");
            std::process::exit(2);
        };
        let _ = BAND.set([lo, hi]);
    }
    if let Some(p) = get("--consistency-pi").and_then(|s| s.parse::<f64>().ok()) {
        let _ = CONSISTENCY_PI.set(p);
    }
    if let Some(a) = get("--consistency-alpha").and_then(|s| s.parse::<f64>().ok()) {
        let _ = CONSISTENCY_ALPHA.set(a);
    }
    match get("--consistency").as_deref() {
        None => {}
        Some("required") => {
            let _ = CONSISTENCY.set(ConsistencyMode::Required);
        }
        Some("report") => {
            let _ = CONSISTENCY.set(ConsistencyMode::ReportOnly);
        }
        Some(other) => {
            eprintln!("unknown --consistency {other}: expected required or report");
            std::process::exit(2);
        }
    }
    let write_dir = get("--write").map(PathBuf::from);
    if let Some(dir) = &write_dir {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("{}: cannot create: {e}", dir.display());
            std::process::exit(2);
        }
    }
    if let (true, Some(seed)) = (simulated, get("--case").and_then(|s| s.parse::<u64>().ok())) {
        let case = sim::draw(seed);
        println!("{case:#?}");
        let sim::Rendered {
            recording: rec,
            hits,
            spurious,
            regularised,
        } = sim::render(&case).expect("simulate");
        let geometry = case.params.geometry().expect("paper bearing");
        if regularised {
            println!(
                "the run chattered: simulated again with a ramped edge and Hunt–Crossley damping"
            );
        }
        println!(
            "truth {:?}; {} crossings, {spurious} spurious impulses",
            truth_of(&hits, case.fault, &geometry),
            hits.len()
        );
        for h in hits.iter().take(40) {
            println!("  angle {:8.2} peak {:.3}", h.0, h.1);
        }
        let d = diagnose(&rec, &settings(geometry, statistic)).expect("diagnose");
        println!("{}", angle_diag::report::text(&d, None));
        print_details(&d, seed, get("--png"));
        return;
    }
    if let Some(seed) = get("--case").and_then(|s| s.parse::<u64>().ok()) {
        let mut case = draw_case(seed, bearings);
        println!("bearing {}; {:#?}", case.bearing, case.cfg);
        let out = generate(&mut case).expect("synth");
        println!(
            "truth {:?}; {} impacts, {} spurious; first impacts:",
            truth(&out, case.cfg.fault, &case.cfg.geometry),
            out.impacts.len(),
            out.spurious.len()
        );
        for h in out.impacts.iter().take(40) {
            println!(
                "  t {:8.3} angle {:8.2} {:?} {:?} amp {:.2}",
                h.time_s, h.shaft_angle_deg, h.race, h.edge, h.amplitude
            );
        }
        let fs = case.cfg.sample_rate_hz;
        for sp in out.spurious.iter().take(40) {
            let i = ((sp.time_s * fs) as usize).min(out.recording.len().saturating_sub(1));
            println!(
                "  spurious t {:8.3} angle {:8.2} amp {:.2}",
                sp.time_s, out.recording.shaft_angle_deg[i], sp.amplitude
            );
        }
        let csv = write_csv(&out, &case);
        let rec = read_back(&csv).expect("round trip");
        let d = diagnose(&rec, &diagnose_config(&case, statistic)).expect("diagnose");
        println!("{}", angle_diag::report::text(&d, None));
        print_details(&d, seed, get("--png"));
        return;
    }
    let started = Instant::now();
    // `--first N` starts N cases into the set: a fresh slice of the same distribution.
    let first: u64 = get("--first").and_then(|s| s.parse().ok()).unwrap_or(0);
    let seeds: Vec<u64> = (first..first + count).map(|i| base + i).collect();
    let mut outcomes: Vec<(u64, Outcome)> = Vec::new();
    std::thread::scope(|s| {
        let chunks: Vec<&[u64]> = seeds.chunks(seeds.len().div_ceil(threads).max(1)).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|c| {
                let dir = write_dir.as_deref();
                s.spawn(move || {
                    c.iter()
                        .map(|&seed| {
                            if simulated {
                                (seed, sim::run(seed, statistic))
                            } else {
                                (seed, run_case(seed, bearings, statistic, dir))
                            }
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            outcomes.extend(h.join().expect("worker"));
        }
    });
    outcomes.sort_by_key(|(s, _)| *s);
    if let Some(dir) = &write_dir {
        let mut index = String::from(
            "seed,bearing,truth,motion,snr_level,snr,resonance_hz,sample_rate_hz,slip,spurious_per_s,hum_amplitude,diagnose_args\n",
        );
        for (_, o) in &outcomes {
            index += &o.index_row;
            index += "\n";
        }
        if let Err(e) = write_file(dir, "cases.csv", &index) {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
    let mut all = Tally::default();
    let mut by_truth: BTreeMap<Truth, Tally> = BTreeMap::new();
    let mut by_motion: BTreeMap<&str, Tally> = BTreeMap::new();
    let mut by_snr: BTreeMap<&str, Tally> = BTreeMap::new();
    let mut confusion: BTreeMap<Truth, [usize; 6]> = BTreeMap::new();
    for (_, o) in &outcomes {
        if verbose {
            println!("{}", o.line);
        }
        all.add(o);
        by_truth.entry(o.truth).or_default().add(o);
        by_motion.entry(o.motion).or_default().add(o);
        by_snr.entry(o.snr_level).or_default().add(o);
        let col = match &o.verdict {
            Ok(v) => VERDICTS.iter().position(|x| x == v).unwrap_or(5),
            Err(_) => 5,
        };
        confusion.entry(o.truth).or_default()[col] += 1;
    }
    println!(
        "set {set}, {count} cases, statistic {statistic:?}, bearings {bearings:?}, {:.0} s",
        started.elapsed().as_secs_f64()
    );
    println!("| subset            |    n | isolation (n) | detection (n) | false alarm (n) | unidentified when not isolable (n) | errors |");
    println!("|---|---|---|---|---|---|---|");
    println!("{}", all.row("all"));
    for (k, t) in &by_truth {
        println!("{}", t.row(&format!("truth {}", k.label())));
    }
    for (k, t) in &by_motion {
        println!("{}", t.row(k));
    }
    // Levels in increasing order (the map sorts "1.5-2" < "2-4" < "4-8" < "8-12" already).
    for (k, t) in &by_snr {
        println!("{}", t.row(&format!("SNR {k}")));
    }
    println!();
    println!("{}", all.intervals());
    println!();
    println!("| truth \\ verdict | outer race | inner race | ball | unidentified | none | error |");
    println!("|---|---|---|---|---|---|---|");
    for (k, row) in &confusion {
        println!(
            "| {} | {} | {} | {} | {} | {} | {} |",
            k.label(),
            row[0],
            row[1],
            row[2],
            row[3],
            row[4],
            row[5]
        );
    }
    // A case the truth rule calls not isolable can still be typed right (a companion the
    // rule's third-of-the-strongest threshold did not count): how its verdicts split.
    let mut split = [0usize; 4];
    for (_, o) in &outcomes {
        if let (Truth::NotIsolable, Some(kind), Ok(v)) = (o.truth, o.fault, &o.verdict) {
            let k = match *v {
                Verdict::Unidentified => 0,
                Verdict::None => 3,
                v if v == Verdict::from(kind) => 1,
                _ => 2,
            };
            split[k] += 1;
        }
    }
    println!();
    println!(
        "not isolable: {} unidentified, {} the simulated fault's type, {} another type, {} none",
        split[0], split[1], split[2], split[3]
    );
    for (seed, o) in &outcomes {
        if let Err(e) = &o.verdict {
            println!("error, seed {seed}: {e}");
        }
    }
}
