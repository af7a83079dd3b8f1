//! The diagnosis pipeline: one function that runs every stage on a [`Recording`].
//!
//! Stages (paper section VI), each in its own module:
//! 1. [`crate::filter`]: zero-phase Butterworth band-pass around a structural resonance;
//! 2. [`crate::amplitude`]: the envelope (default) or the rectified signal;
//! 3. [`crate::angle`]: unwrap, smooth, speed, direction, dwell, passes;
//! 4. [`crate::histogram`]: mean amplitude per angle band, normalised, with coverage;
//! 5. [`crate::peaks`]: significant peaks and entry/exit groups;
//! 6. [`crate::matching`]: group spacings against the characteristic angles, and the verdict.
//!
//! [`diagnose`] holds the recording in memory; [`crate::stream::StreamDiagnoser`] runs the same
//! stages chunk by chunk in bounded memory (the CLI uses it), and both end in the same
//! function for everything after the histogram (peaks, matching, motion summary,
//! explanation).
//!
//! # Band
//! Without an explicit band the pipeline chooses one ([`BandChoice::Auto`], the default): a
//! kurtogram screen of candidate bands, then a re-score of the best few through the stages
//! below, by the evidence their histograms show ([`crate::band`]). The peak test in the chosen
//! band then uses the false-alarm probability divided by the number of bands re-scored, so the
//! search does not create false alarms. [`BandChoice::Default`] is a fixed wide band, 1 kHz to
//! min(0.4 fs, 20 kHz): above the rotational, line-frequency and structural modes (the paper's
//! pedestal and shaft modes lie at 0.26 and 1.75 kHz) and below the anti-aliasing roll-off;
//! the search always re-scores it too. The report always states the band and where it came
//! from.
//!
//! ```
//! use angle_diag::diagnose::{diagnose, BandChoice, DiagnoseConfig};
//! use angle_diag::matching::Verdict;
//! use angle_diag::synth::{generate, MotionProfile, SynthConfig};
//!
//! // The paper's stroke (144° and back) at 6 RPM with an outer-race spall.
//! let synth = SynthConfig {
//!     profile: MotionProfile::Trapezoidal { speed_rpm: 6.0, stroke_s: 4.0, dwell_s: 1.0, ramp_s: 0.0 },
//!     duration_s: 10.0,
//!     sample_rate_hz: 5000.0,
//!     resonance_hz: 1500.0,
//!     ..SynthConfig::default()
//! };
//! let recording = generate(&synth).unwrap().recording;
//! let mut cfg = DiagnoseConfig::new(synth.geometry);
//! cfg.band = BandChoice::Fixed { lo_hz: 1000.0, hi_hz: 2000.0 };
//! let d = diagnose(&recording, &cfg).unwrap();
//! assert_eq!(d.verdict, Verdict::OuterRace);
//! ```

use serde::Serialize;

use crate::amplitude::{envelope_step, AmplitudeKind};
use crate::angle::{self, AngleConfig, Direction, Pass};
use crate::band::{select_band, BandSearchConfig, BandSelection, RescoreStages};
use crate::bearing::{BearingGeometry, CharacteristicAngles, Orders};
use crate::comb_scan::{self, CombScan, CombScanConfig};
use crate::companion::{self, Companion, CompanionConfig, CompanionSearch};
use crate::confidence::{self, ConfidenceConfig, GroupConfidence};
use crate::consistency::{BandVerdict, ConsistencyAccumulator, PassConsistency};
use crate::error::DiagnoseError;
use crate::filter::{butterworth_bandpass, SosFilter};
use crate::histogram::{self, AngleHistogram, HistogramConfig};
use crate::matching::{self, GroupExtent, Hypotheses, MatchConfig, MatchResult, Verdict};
use crate::order::{OrderAccumulator, OrderConfig, OrderEvidence};
use crate::peaks::{self, PeakAnalysis, PeakConfig, PeakGroup, Recurrence};
use crate::recording::Recording;
use crate::severity::{self, Severity};

/// How the band-pass band is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum BandChoice {
    /// Chosen from the recording by [`crate::band::select_band`] (the default).
    Auto,
    /// The documented wide band (see the module docs).
    Default,
    /// A band given by the user, Hz.
    Fixed {
        /// Lower edge, Hz.
        lo_hz: f64,
        /// Upper edge, Hz.
        hi_hz: f64,
    },
}

/// Where the band used came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BandSource {
    /// Given by the user.
    User,
    /// The wide default band.
    Default,
    /// Chosen by the band search.
    Auto,
}

/// Everything the pipeline needs besides the recording.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnoseConfig {
    /// The bearing.
    pub geometry: BearingGeometry,
    /// The band-pass band. Default: [`BandChoice::Auto`].
    pub band: BandChoice,
    /// Band search settings, used with [`BandChoice::Auto`]. Default:
    /// [`BandSearchConfig::default`].
    pub band_search: BandSearchConfig,
    /// Butterworth order (SciPy's N; a band-pass has 2N poles). Default 4.
    pub filter_order: usize,
    /// Amplitude measure. Default: envelope.
    pub amplitude: AmplitudeKind,
    /// Angle stage settings.
    pub angle: AngleConfig,
    /// Histogram settings (band width default 1°).
    pub histogram: HistogramConfig,
    /// Peak settings. `merge_deg` is capped at a third of the smallest characteristic angle.
    pub peaks: PeakConfig,
    /// Matching settings.
    pub matching: MatchConfig,
    /// Targeted search for the companions of a lone group, or of groups that name no fault.
    /// Default: [`CompanionConfig::default`] ([`CompanionSearch::Unresolved`]).
    pub companion: CompanionConfig,
    /// Confidence settings.
    pub confidence: ConfidenceConfig,
    /// The comb scan of the histogram's z-profile ([`crate::comb_scan`]): isolates faint
    /// combs where the groups do not. Default: [`CombScanConfig::default`].
    pub comb_scan: CombScanConfig,
    /// Envelope order spectrum settings (the second line of evidence on one-way rotation).
    /// `samples_per_rev` is raised, if needed, to four times the highest fault order.
    pub order: OrderConfig,
}

impl DiagnoseConfig {
    /// The defaults for a bearing.
    pub fn new(geometry: BearingGeometry) -> Self {
        Self {
            geometry,
            band: BandChoice::Auto,
            band_search: BandSearchConfig::default(),
            filter_order: 4,
            amplitude: AmplitudeKind::Envelope,
            angle: AngleConfig::default(),
            histogram: HistogramConfig::default(),
            peaks: PeakConfig::default(),
            matching: MatchConfig::default(),
            companion: CompanionConfig::default(),
            confidence: ConfidenceConfig::default(),
            comb_scan: CombScanConfig::default(),
            order: OrderConfig::default(),
        }
    }
}

/// Summary of the shaft motion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotionSummary {
    /// Smallest and largest unwrapped angle of moving samples, degrees.
    pub angle_range_deg: [f64; 2],
    /// Angle covered by bands that were tested, degrees.
    pub coverage_deg: f64,
    /// Encoder wraps undone.
    pub wraps: usize,
    /// Fraction of samples at standstill (left out).
    pub dwell_fraction: f64,
    /// Number of passes (runs in one direction).
    pub passes: usize,
    /// Forward and reverse passes.
    pub passes_by_direction: [usize; 2],
    /// Median |speed| of moving samples, RPM.
    pub median_speed_rpm: f64,
    /// Total angle travelled, degrees.
    pub travel_deg: f64,
}

/// The result of a diagnosis, with all its evidence.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    /// The verdict.
    pub verdict: Verdict,
    /// One or two sentences that explain the verdict.
    pub explanation: String,
    /// The bearing.
    pub geometry: BearingGeometry,
    /// Characteristic orders.
    pub orders: Orders,
    /// Characteristic angles, degrees.
    pub angles: CharacteristicAngles,
    /// Band used, Hz.
    pub band_hz: [f64; 2],
    /// Where the band came from.
    pub band_source: BandSource,
    /// The band search, when the band was chosen automatically.
    pub band_selection: Option<BandSelection>,
    /// Filter order used.
    pub filter_order: usize,
    /// Amplitude measure used.
    pub amplitude: AmplitudeKind,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples in the recording.
    pub samples: usize,
    /// Duration, seconds.
    pub duration_s: f64,
    /// Shaft motion.
    pub motion: MotionSummary,
    /// The histogram.
    pub histogram: AngleHistogram,
    /// Peaks and groups.
    pub peaks: PeakAnalysis,
    /// Matching and scores. Group indices past `peaks.groups` are the companions, in order.
    pub matching: MatchResult,
    /// Bands found by the targeted search around a lone group, or around groups that name no
    /// fault ([`crate::companion`]).
    pub companions: Vec<Companion>,
    /// Confidence of every group, in the order of `peaks.groups`.
    pub group_confidence: Vec<GroupConfidence>,
    /// Confidence of the verdict in [0, 1] (see [`crate::confidence`]).
    pub confidence: f64,
    /// The envelope order spectrum's evidence.
    pub order_evidence: OrderEvidence,
    /// The comb scan of the histogram's z-profile.
    pub comb_scan: CombScan,
    /// Spall size and hit locations.
    pub severity: Severity,
}

/// Samples left out at each end of the record for a band with lower edge `lo_hz`: the
/// band-pass and the envelope ring there. The longer of 10 ms and 10 periods of the lower
/// edge, at most a quarter of the record.
pub fn end_guard_samples(lo_hz: f64, sample_rate_hz: f64, len: usize) -> usize {
    ((0.01f64.max(10.0 / lo_hz) * sample_rate_hz) as usize).min(len / 4)
}

/// Marks as dwell the picked samples (every `step`-th of a record of `len` samples; one
/// direction each in `direction`) that lie within `guard` samples of either end of the record.
pub(crate) fn mark_end_guards(direction: &mut [Direction], step: usize, guard: usize, len: usize) {
    let step = step.max(1);
    for (j, d) in direction.iter_mut().enumerate() {
        let i = j * step;
        if i < guard || i + guard >= len {
            *d = Direction::Dwell;
        }
    }
}

/// Resolves the band, checking it against the sample rate. [`BandChoice::Auto`] needs the
/// recording; here it resolves to the wide band, which the search always re-scores.
pub fn resolve_band(
    choice: BandChoice,
    sample_rate_hz: f64,
) -> Result<([f64; 2], BandSource), DiagnoseError> {
    let nyquist = sample_rate_hz / 2.0;
    let (lo, hi, src) = match choice {
        BandChoice::Fixed { lo_hz, hi_hz } => (lo_hz, hi_hz, BandSource::User),
        BandChoice::Default | BandChoice::Auto => {
            let hi = (0.4 * sample_rate_hz).min(20_000.0);
            let lo = 1000.0f64.min(hi / 4.0);
            (lo, hi, BandSource::Default)
        }
    };
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi && hi < nyquist) {
        return Err(DiagnoseError::Band {
            lo_hz: lo,
            hi_hz: hi,
            sample_rate_hz,
            nyquist_hz: nyquist,
        });
    }
    Ok(([lo, hi], src))
}

/// Checks the settings that do not depend on the samples: the histogram band width, the filter
/// order and the band against the sample rate.
pub(crate) fn check_settings(
    cfg: &DiagnoseConfig,
    sample_rate_hz: f64,
) -> Result<(), DiagnoseError> {
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(DiagnoseError::Setting {
            name: "sample rate",
            value: sample_rate_hz.to_string(),
            expected: "a positive number of Hz",
        });
    }
    cfg.histogram.validate()?;
    if !(1..=10).contains(&cfg.filter_order) {
        return Err(DiagnoseError::FilterOrder {
            order: cfg.filter_order,
        });
    }
    resolve_band(cfg.band, sample_rate_hz)?;
    Ok(())
}

/// The peak settings the diagnosis uses: `merge_deg` capped at a third of the smallest
/// characteristic angle, and the cross-direction reach turned from a spall's arc on the race
/// into shaft angle: a ball crosses an outer-race spall at the cage's speed, FTF times the
/// shaft's, so the edges of a spall of arc β lie β / FTF of shaft angle apart (the widest of
/// the three kinds; an inner-race spall passes at (1 − FTF), a ball's spin is faster still).
pub(crate) fn peak_config(cfg: &DiagnoseConfig) -> PeakConfig {
    let angles = cfg.geometry.characteristic_angles_deg();
    let mut peak_cfg = cfg.peaks;
    let smallest = angles.outer_race.min(angles.inner_race).min(angles.ball);
    peak_cfg.merge_deg = peak_cfg.merge_deg.min(smallest / 3.0);
    let ftf = cfg.geometry.orders().ftf;
    if ftf > 0.0 && ftf.is_finite() {
        peak_cfg.direction_spread_deg =
            (peak_cfg.direction_spread_deg / ftf).min(peak_cfg.merge_deg);
    }
    peak_cfg
}

/// [`PeakConfig::independent_per_term`] for a pass-peak histogram of chunk length
/// `chunk_len` over the amplitude `kind` of `band_hz`: [`crate::peaks::independent_per_term`]
/// for the envelope. The rectified amplitude keeps the Gumbel limit: the law was measured on
/// the envelope.
pub(crate) fn pass_peak_independence(
    kind: AmplitudeKind,
    chunk_len: f64,
    band_hz: [f64; 2],
    sample_rate_hz: f64,
) -> f64 {
    match kind {
        AmplitudeKind::Envelope => {
            peaks::independent_per_term(chunk_len, band_hz[1] - band_hz[0], sample_rate_hz)
        }
        AmplitudeKind::Abs => f64::INFINITY,
    }
}

/// The band to use, where it came from, and the band search when there was one. With
/// [`BandChoice::Auto`] the search runs on `accel` and `shaft`, and `peak_cfg`'s false-alarm
/// probability is corrected for the number of bands it re-scored.
pub(crate) fn choose_band(
    accel: &[f64],
    sample_rate_hz: f64,
    shaft: &angle::ShaftAngle,
    cfg: &DiagnoseConfig,
    peak_cfg: &mut PeakConfig,
) -> Result<([f64; 2], BandSource, Option<BandSelection>), DiagnoseError> {
    let (band_hz, band_source) = resolve_band(cfg.band, sample_rate_hz)?;
    if cfg.band != BandChoice::Auto {
        return Ok((band_hz, band_source, None));
    }
    let stages = RescoreStages {
        shaft,
        filter_order: cfg.filter_order,
        amplitude: cfg.amplitude,
        histogram: &cfg.histogram,
        peaks: peak_cfg,
    };
    let sel = select_band(accel, sample_rate_hz, &stages, &cfg.band_search)?;
    // The search tested several bands: the chosen one is tested at the corrected level.
    peak_cfg.false_alarm_probability = sel.false_alarm_probability;
    Ok((sel.chosen, BandSource::Auto, Some(sel)))
}

/// Runs the whole pipeline on a recording in memory. [`crate::stream::StreamDiagnoser`] runs
/// the same stages on a recording too long for memory.
pub fn diagnose(rec: &Recording, cfg: &DiagnoseConfig) -> Result<Diagnosis, DiagnoseError> {
    if rec.accel.len() != rec.shaft_angle_deg.len() {
        return Err(DiagnoseError::LengthMismatch {
            accel: rec.accel.len(),
            angle: rec.shaft_angle_deg.len(),
        });
    }
    if let Some(i) = rec.accel.iter().position(|a| !a.is_finite()) {
        return Err(DiagnoseError::NonFinite {
            channel: "acceleration",
            index: i,
        });
    }
    check_settings(cfg, rec.sample_rate_hz)?;
    let (band_hz, _) = resolve_band(cfg.band, rec.sample_rate_hz)?;
    // The filter's minimum length depends on its order only, so the check holds for any band.
    let filter =
        butterworth_bandpass(cfg.filter_order, band_hz[0], band_hz[1], rec.sample_rate_hz)?;
    if rec.len() < filter.min_len() {
        return Err(DiagnoseError::TooShort {
            samples: rec.len(),
            needed: filter.min_len(),
        });
    }

    // Angle first: it fails fast on a shaft that never moved.
    let shaft = angle::process(&rec.shaft_angle_deg, rec.sample_rate_hz, &cfg.angle)?;
    let mut peak_cfg = peak_config(cfg);
    let (band_hz, band_source, band_selection) =
        choose_band(&rec.accel, rec.sample_rate_hz, &shaft, cfg, &mut peak_cfg)?;
    let filter =
        butterworth_bandpass(cfg.filter_order, band_hz[0], band_hz[1], rec.sample_rate_hz)?;

    // The stages after the envelope read every `step`-th sample of it (see
    // `amplitude::envelope_step`), and of the shaft angle.
    let step = envelope_step(cfg.amplitude, band_hz, rec.sample_rate_hz);
    let guard = end_guard_samples(band_hz[0], rec.sample_rate_hz, rec.len());
    let mut shaft = if step > 1 {
        shaft.decimated(step)
    } else {
        shaft
    };
    mark_end_guards(&mut shaft.direction, step, guard, rec.len());
    let threads = crate::parallel::threads();
    // The pass-peak chunk length needs no amplitude: it is counted while the filter runs.
    let (amp, chunk_len) = crate::parallel::join(
        threads,
        || band_amplitude(&filter, &rec.accel, cfg.amplitude, step),
        || {
            histogram::chunk_len(
                &shaft.angle_deg,
                &shaft.direction,
                &shaft.passes,
                &cfg.histogram,
            )
        },
    );
    let amp = amp?;
    let chunk_len = chunk_len?;
    peak_cfg.independent_per_term = pass_peak_independence(
        cfg.amplitude,
        chunk_len,
        band_hz,
        rec.sample_rate_hz / step as f64,
    );
    // The histogram, and the per-pass and order accumulators, read the same samples.
    let (hist, accumulators) = crate::parallel::join(
        threads,
        || {
            histogram::build_with_chunk_len(
                &shaft.angle_deg,
                &amp,
                &shaft.direction,
                &shaft.passes,
                &cfg.histogram,
                chunk_len,
            )
        },
        || -> Result<_, DiagnoseError> {
            let consistency =
                pass_consistency(&shaft, &amp, cfg.histogram.bin_width_deg, &peak_cfg)?;
            let mut orders_acc = order_accumulator(&cfg.geometry, &cfg.order)?;
            push_moving(&mut orders_acc, &shaft.angle_deg, &amp, &shaft.direction)?;
            Ok((consistency, orders_acc))
        },
    );
    let hist = hist?;
    let (consistency, orders_acc) = accumulators?;
    drop(amp);
    let stats = MotionStats::of(&shaft);
    let band = BandOutcome {
        band_hz,
        band_source,
        band_selection,
    };
    Ok(conclude(
        cfg,
        &peak_cfg,
        hist,
        consistency,
        orders_acc,
        &stats,
        band,
        rec.sample_rate_hz,
        rec.len(),
    ))
}

/// The amplitude of a record band-passed by `filter` at every `step`-th sample
/// ([`crate::amplitude::envelope_step`]), the DSP of [`diagnose`] before the histogram: the
/// zero-phase band-pass and the amplitude in one block FFT ([`crate::spectral`]), as the
/// stream computes it.
///
/// # Errors
///
/// [`DiagnoseError::TooShort`] for a record shorter than the filter needs.
pub fn band_amplitude(
    filter: &SosFilter,
    accel: &[f64],
    kind: AmplitudeKind,
    step: usize,
) -> Result<Vec<f64>, DiagnoseError> {
    if accel.len() < filter.min_len() {
        return Err(DiagnoseError::TooShort {
            samples: accel.len(),
            needed: filter.min_len(),
        });
    }
    crate::spectral::band_amplitude(filter, accel, kind, step)
}

/// The filter + amplitude + histogram stage of [`diagnose`], on both cores:
/// [`band_amplitude`] at every `step`-th sample, with the pass-peak chunk length
/// ([`histogram::chunk_len`]) counted beside the filter, then the histogram. `shaft` holds the
/// picked samples ([`angle::ShaftAngle::decimated`] by `step`) with the end guards marked as
/// dwell already. ([`diagnose`] runs the same pieces, with the consistency and order
/// accumulators beside the histogram.)
///
/// # Errors
///
/// As [`band_amplitude`] and [`histogram::build`].
pub fn band_histogram(
    filter: &SosFilter,
    accel: &[f64],
    shaft: &angle::ShaftAngle,
    kind: AmplitudeKind,
    cfg: &HistogramConfig,
    step: usize,
) -> Result<AngleHistogram, DiagnoseError> {
    let (amp, chunk_len) = crate::parallel::join(
        crate::parallel::threads(),
        || band_amplitude(filter, accel, kind, step),
        || histogram::chunk_len(&shaft.angle_deg, &shaft.direction, &shaft.passes, cfg),
    );
    histogram::build_with_chunk_len(
        &shaft.angle_deg,
        &amp?,
        &shaft.direction,
        &shaft.passes,
        cfg,
        chunk_len?,
    )
}

/// The band used and how it was chosen.
pub(crate) struct BandOutcome {
    pub band_hz: [f64; 2],
    pub band_source: BandSource,
    pub band_selection: Option<BandSelection>,
}

/// What the diagnosis reports about the shaft motion, reduced to numbers that a stream can
/// accumulate.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MotionStats {
    /// Smallest and largest angle of moving samples (end guards excluded), degrees.
    pub angle_range_deg: [f64; 2],
    /// Median |speed| of moving samples, °/s.
    pub median_speed_deg_s: f64,
    /// Forward and reverse passes.
    pub passes_by_direction: [usize; 2],
    /// Total angle travelled over the passes, degrees.
    pub travel_deg: f64,
    /// Wraps undone.
    pub wraps: usize,
    /// Fraction of samples at standstill.
    pub dwell_fraction: f64,
}

impl MotionStats {
    /// From a processed shaft angle whose end guards are already marked as dwell.
    fn of(shaft: &angle::ShaftAngle) -> Self {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let mut speeds = Vec::new();
        for ((&a, &d), &v) in shaft
            .angle_deg
            .iter()
            .zip(&shaft.direction)
            .zip(&shaft.speed_deg_s)
        {
            if d != Direction::Dwell {
                lo = lo.min(a);
                hi = hi.max(a);
                speeds.push(v.abs());
            }
        }
        let median_speed = if speeds.is_empty() {
            0.0
        } else {
            let mid = speeds.len() / 2;
            *speeds.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
        };
        let count = |dir: Direction| shaft.passes.iter().filter(|p| p.direction == dir).count();
        let travel: f64 = shaft
            .passes
            .iter()
            .map(|p: &Pass| (p.end_deg - p.start_deg).abs())
            .sum();
        MotionStats {
            angle_range_deg: [lo, hi],
            median_speed_deg_s: median_speed,
            passes_by_direction: [count(Direction::Forward), count(Direction::Reverse)],
            travel_deg: travel,
            wraps: shaft.wraps,
            dwell_fraction: shaft.dwell_fraction,
        }
    }
}

/// Everything after the histogram, shared by [`diagnose`] and the streaming diagnosis: peaks,
/// matching and the rest of the evidence ([`assess`]), the motion summary, the explanation
/// and the [`Diagnosis`]. `orders` has been fed the moving samples' envelope, `consistency`
/// is the per-pass recurrence of every band ([`crate::consistency`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn conclude(
    cfg: &DiagnoseConfig,
    peak_cfg: &PeakConfig,
    hist: AngleHistogram,
    consistency: PassConsistency,
    orders: OrderAccumulator,
    stats: &MotionStats,
    band: BandOutcome,
    sample_rate_hz: f64,
    samples: usize,
) -> Diagnosis {
    let angles = cfg.geometry.characteristic_angles_deg();
    // Frequent one-off impulses: leave two passes out on three or four (see `PeakConfig`).
    let mut peak_cfg = *peak_cfg;
    if consistency.two_impulse_coincidences > peak_cfg.two_out_coincidences {
        peak_cfg.two_out_from_passes = peak_cfg
            .two_out_from_passes
            .min(histogram::TRIMMED_MIN_PASSES as u32);
    }
    let peak_cfg = &peak_cfg;
    let peaks = peaks::find_with_drift(&hist, peak_cfg, Some(&consistency));
    let peaks = peaks::require_consistency(&hist, peaks, &consistency, peak_cfg);
    let peaks = peaks::find_edges(&hist, peaks, peak_cfg.direction_spread_deg, peak_cfg);
    let motion = summarise_motion(stats, &hist, &peaks);
    let ev = assess(cfg, &hist, &peaks, orders);
    let explanation = explain(
        &ev,
        &peaks,
        &angles,
        &motion,
        cfg.matching.unchecked_min_evidence,
    );
    Diagnosis {
        verdict: ev.verdict,
        explanation,
        geometry: cfg.geometry,
        orders: cfg.geometry.orders(),
        angles,
        band_hz: band.band_hz,
        band_source: band.band_source,
        band_selection: band.band_selection,
        filter_order: cfg.filter_order,
        amplitude: cfg.amplitude,
        sample_rate_hz,
        samples,
        duration_s: samples as f64 / sample_rate_hz,
        motion,
        histogram: hist,
        peaks,
        matching: ev.matching,
        companions: ev.companions,
        group_confidence: ev.group_confidence,
        confidence: ev.confidence,
        order_evidence: ev.order_evidence,
        comb_scan: ev.comb_scan,
        severity: ev.severity,
    }
}

/// Per-pass band maxima of the envelope ([`crate::consistency`]), pass by pass; a recording
/// without passes counts as one.
fn pass_consistency(
    shaft: &angle::ShaftAngle,
    amp: &[f64],
    bin_width_deg: f64,
    peak_cfg: &PeakConfig,
) -> Result<PassConsistency, DiagnoseError> {
    let mut acc = ConsistencyAccumulator::new(bin_width_deg)?;
    let n = amp.len().min(shaft.angle_deg.len());
    if shaft.passes.is_empty() {
        acc.push(&shaft.angle_deg[..n], &amp[..n], &shaft.direction[..n], 0)?;
    }
    for (i, p) in shaft.passes.iter().enumerate() {
        let end = p.end.min(n);
        let start = p.start.min(end);
        acc.push(
            &shaft.angle_deg[start..end],
            &amp[start..end],
            &shaft.direction[start..end],
            i,
        )?;
    }
    Ok(acc.finish(&peak_cfg.pass_consistency))
}

/// The order-spectrum accumulator for a bearing: `samples_per_rev` raised to at least four
/// times the highest order of interest (BPFI + 1 or 2×BSF + FTF), as a power of two.
pub fn order_accumulator(
    geometry: &BearingGeometry,
    cfg: &OrderConfig,
) -> Result<OrderAccumulator, DiagnoseError> {
    let o = geometry.orders();
    let top = (o.bpfi + 1.0).max(o.two_bsf + o.ftf);
    let mut c = *cfg;
    c.samples_per_rev = c
        .samples_per_rev
        .max(((4.0 * top).ceil() as usize).next_power_of_two());
    OrderAccumulator::new(c)
}

/// Feeds the moving samples (not dwell, not the end guards) to the order accumulator, run by
/// run.
pub fn push_moving(
    acc: &mut OrderAccumulator,
    shaft_angle_deg: &[f64],
    envelope: &[f64],
    direction: &[Direction],
) -> Result<(), DiagnoseError> {
    let n = shaft_angle_deg
        .len()
        .min(envelope.len())
        .min(direction.len());
    let mut i = 0;
    while i < n {
        if direction[i] == Direction::Dwell {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && direction[i] != Direction::Dwell {
            i += 1;
        }
        acc.push(&shaft_angle_deg[start..i], &envelope[start..i])?;
    }
    Ok(())
}

/// Everything the diagnosis concludes from the histogram's peaks and the order spectrum.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// The verdict: the groups' ([`MatchResult::verdict`]), or the comb scan's where the
    /// groups name no fault (see [`crate::comb_scan`]).
    pub verdict: Verdict,
    /// Matching and scores.
    pub matching: MatchResult,
    /// Companions of a lone group, or of groups that name no fault.
    pub companions: Vec<Companion>,
    /// Confidence of every group.
    pub group_confidence: Vec<GroupConfidence>,
    /// Confidence of the verdict.
    pub confidence: f64,
    /// The order spectrum's evidence.
    pub order_evidence: OrderEvidence,
    /// The comb scan of the histogram's z-profile.
    pub comb_scan: CombScan,
    /// Spall size and hit locations.
    pub severity: Severity,
}

/// The stages after peak finding: matching against the slip- and contact-angle-aware
/// hypotheses, confidences, the order-spectrum evidence and the severity.
pub fn assess(
    cfg: &DiagnoseConfig,
    hist: &AngleHistogram,
    peaks: &PeakAnalysis,
    orders_acc: OrderAccumulator,
) -> Assessment {
    let extents: Vec<GroupExtent> = peaks
        .groups
        .iter()
        .map(|g| {
            GroupExtent::span(g.peaks[0].angle_deg, g.peaks[g.peaks.len() - 1].angle_deg)
                .with_recurrence(g.recurrence)
        })
        .collect();
    let covered = peaks.covered_intervals(hist);
    let hyp = Hypotheses::new(&cfg.geometry, &cfg.matching);
    // The merge distance of the peak finding (`peak_config`): a group's neighbourhood, and the
    // widest entry–exit width.
    let merge = peak_config(cfg).merge_deg;
    let mut extents = extents;
    // A group that too few of its passes showed (a coincidence of one-off impulses, by the
    // cross-pass count) anchors no companion search: its companions would type an impulse.
    let may_anchor = |g: &PeakGroup| {
        g.pass_consistency
            .map_or(true, |c| c.verdict != BandVerdict::Inconsistent)
    };
    let mut companions = match (cfg.companion.mode, peaks.groups.as_slice()) {
        (CompanionSearch::LoneGroup | CompanionSearch::Unresolved, [g]) if may_anchor(g) => {
            companion::search(
                hist,
                peaks,
                &hyp,
                g.angle_deg,
                merge,
                cfg.matching.base_tolerance_deg,
                cfg.matching.max_multiple,
                &cfg.companion,
            )
        }
        _ => Vec::new(),
    };
    // Companions were found by a targeted search, not seen to recur: they count as the record
    // allows (unchecked where it tests recurrence).
    let unseen = if peaks
        .groups
        .iter()
        .any(|g| g.recurrence == Recurrence::Untestable)
    {
        Recurrence::Untestable
    } else {
        Recurrence::Unchecked
    };
    let companion_extent = |c: &Companion| {
        GroupExtent::point(c.angle_deg)
            .with_recurrence(unseen)
            .as_companion()
    };
    extents.extend(companions.iter().map(companion_extent));
    let match_cfg = MatchConfig {
        max_width_deg: merge,
        ..cfg.matching
    };
    let mut matching = matching::match_hypotheses(&extents, &hyp, &covered, &match_cfg);
    if cfg.companion.mode == CompanionSearch::Unresolved
        && peaks.groups.len() >= 2
        && matching.verdict.fault().is_none()
    {
        let centres: Vec<f64> = peaks
            .groups
            .iter()
            .filter(|g| may_anchor(g))
            .map(|g| g.angle_deg)
            .collect();
        let found = companion::search_around(
            hist,
            peaks,
            &hyp,
            &centres,
            merge,
            cfg.matching.base_tolerance_deg,
            cfg.matching.max_multiple,
            &cfg.companion,
        );
        if !found.is_empty() {
            let mut with_found = extents.clone();
            with_found.extend(found.iter().map(companion_extent));
            let rematched = matching::match_hypotheses(&with_found, &hyp, &covered, &match_cfg);
            let strong = rematched
                .verdict
                .fault()
                .is_some_and(|f| rematched.score_of(f) >= cfg.matching.unchecked_min_evidence);
            if strong {
                matching = rematched;
                companions = found;
            }
        }
    }
    let group_confidence = confidence::groups(hist, peaks, &cfg.confidence);
    // Companions count in the verdict's confidence by their margin over their own threshold.
    let mut with_companions = group_confidence.clone();
    with_companions.extend(companions.iter().map(|c| {
        let significance =
            confidence::margin_confidence(c.z / c.z_threshold - 1.0, cfg.confidence.margin_scale);
        let recurrence = 1.0 - 0.5f64.powi(hist.passes[c.band] as i32 + 1);
        GroupConfidence {
            confidence: significance * recurrence,
            significance,
            recurrence,
            direction_balance: None,
        }
    }));
    let mut confidence = confidence::verdict(&matching, peaks, &with_companions, &cfg.confidence);
    let order_evidence = orders_acc.finish().evidence(&cfg.geometry.orders(), &hyp);
    let comb_scan = comb_scan::scan(
        &peaks.z,
        &peaks.tested,
        hist.origin_deg,
        hist.bin_width_deg,
        &hyp,
        peaks.z_threshold,
        &cfg.comb_scan,
    );
    let verdict = comb_scan::combine(matching.verdict, &comb_scan);
    if verdict != matching.verdict {
        confidence = match verdict.fault() {
            Some(f) => confidence::comb_scan(&comb_scan, f, &cfg.confidence),
            None => confidence::comb_scan_presence(&comb_scan, &cfg.confidence),
        };
    }
    let fault = verdict.fault();
    let on_comb = fault
        .and_then(|f| matching.comb(f))
        .map(|c| c.groups.clone())
        .unwrap_or_default();
    let severity = severity::estimate(
        &cfg.geometry,
        fault,
        &peaks.groups,
        &on_comb,
        hist.bin_width_deg,
    );
    Assessment {
        verdict,
        matching,
        companions,
        group_confidence,
        confidence,
        order_evidence,
        comb_scan,
        severity,
    }
}

fn summarise_motion(
    stats: &MotionStats,
    hist: &AngleHistogram,
    peaks: &PeakAnalysis,
) -> MotionSummary {
    MotionSummary {
        angle_range_deg: stats.angle_range_deg,
        coverage_deg: peaks.bands_tested as f64 * hist.bin_width_deg,
        wraps: stats.wraps,
        dwell_fraction: stats.dwell_fraction,
        passes: stats.passes_by_direction[0] + stats.passes_by_direction[1],
        passes_by_direction: stats.passes_by_direction,
        median_speed_rpm: stats.median_speed_deg_s / 6.0,
        travel_deg: stats.travel_deg,
    }
}

/// A fault's name for sentences: "outer race", "inner race", "ball".
fn spoken(kind: crate::bearing::FaultKind) -> String {
    kind.as_str().replace('_', " ")
}

/// What the order spectrum says, as a clause for the explanation.
fn order_clause(ev: &OrderEvidence, verdict: Verdict) -> String {
    match ev {
        OrderEvidence::NotApplicable { .. } => String::new(),
        OrderEvidence::Applied { best, lines, .. } => match (best, verdict.fault()) {
            (Some(b), Some(f)) if *b == f => {
                let l = ev.line(f).expect("the best line exists");
                format!(
                    " The envelope order spectrum agrees: a line at order {:.2} stands {:.1}× \
                     above its floor.",
                    l.peak_order, l.peak_to_floor
                )
            }
            (Some(b), Some(_)) => format!(
                " The envelope order spectrum disagrees: its strongest line is the {}'s.",
                spoken(*b)
            ),
            (Some(b), None) => {
                let l = ev.line(*b).expect("the best line exists");
                format!(
                    " The envelope order spectrum points to the {} (order {:.2}, {:.1}× its \
                     floor).",
                    spoken(*b),
                    l.peak_order,
                    l.peak_to_floor
                )
            }
            (None, _) if !lines.is_empty() => {
                " The envelope order spectrum shows no significant line at a fault order."
                    .to_string()
            }
            _ => String::new(),
        },
    }
}

/// The explanation of a verdict the comb scan gave (see [`assess`]: the groups named no
/// fault), if it gave one. `counted` names the groups ("3 peak groups").
fn comb_scan_explanation(
    ev: &Assessment,
    no_groups: bool,
    counted: &str,
    angles: &CharacteristicAngles,
    orders: &str,
) -> Option<String> {
    let scan = &ev.comb_scan;
    let groups_verdict = ev.matching.verdict;
    if ev.verdict == groups_verdict {
        return None;
    }
    // How the groups fell short, when there are any.
    let lead = |groups_fell_short: String| {
        if no_groups {
            "No band of the histogram is significant on its own".to_string()
        } else {
            groups_fell_short
        }
    };
    if let Some(b) = ev.verdict.fault().and_then(|f| scan.of(f)) {
        return Some(format!(
            "{}, but the histogram's bands line up on a comb of the {} characteristic angle: {} \
             teeth {:.1}° apart (nominal {:.1}°), p = {:.3} against the same bands shuffled \
             ({:.4} needed), clearly ahead of the other faults' combs. Confidence \
             {:.2}.{orders}",
            lead(format!("The {counted} do not single out a fault type")),
            spoken(b.fault),
            b.teeth_deg.len(),
            b.spacing_deg,
            angles.of(b.fault),
            b.p_value,
            scan.p_threshold,
            ev.confidence
        ));
    }
    let b = scan
        .faults
        .iter()
        .min_by(|a, b| a.p_value.total_cmp(&b.p_value))
        .filter(|_| ev.verdict == Verdict::Unidentified && groups_verdict == Verdict::None)?;
    Some(format!(
        "{}, but bands line up on a comb more than chance allows (best: the {} angle, {} teeth \
         {:.1}° apart, p = {:.3}, {:.4} needed), so a fault is present; the combs of the fault \
         types are too close to isolate it (confidence {:.2}).{orders}",
        lead(format!(
            "The {counted} were not seen to recur and make no comb of their own"
        )),
        spoken(b.fault),
        b.teeth_deg.len(),
        b.spacing_deg,
        b.p_value,
        scan.p_threshold,
        ev.confidence
    ))
}

fn explain(
    ev: &Assessment,
    peaks: &PeakAnalysis,
    angles: &CharacteristicAngles,
    motion: &MotionSummary,
    unchecked_min_evidence: f64,
) -> String {
    let m = &ev.matching;
    let groups = &peaks.groups;
    let orders = order_clause(&ev.order_evidence, m.verdict);
    // Matching indices past the groups are the companions.
    let angle_of = |i: usize| {
        groups.get(i).map(|g| g.angle_deg).unwrap_or_else(|| {
            ev.companions
                .get(i - groups.len())
                .map_or(f64::NAN, |c| c.angle_deg)
        })
    };
    let counted = if ev.companions.is_empty() {
        format!(
            "{} peak group{}",
            groups.len(),
            if groups.len() == 1 { "" } else { "s" }
        )
    } else {
        let at: Vec<String> = ev
            .companions
            .iter()
            .map(|c| format!("{:.1}°", c.angle_deg))
            .collect();
        format!(
            "{} peak group{} and {} companion{} at {} found by the targeted search",
            groups.len(),
            if groups.len() == 1 { "" } else { "s" },
            ev.companions.len(),
            if ev.companions.len() == 1 { "" } else { "s" },
            at.join(", ")
        )
    };
    if let Some(text) = comb_scan_explanation(ev, groups.is_empty(), &counted, angles, &orders) {
        return text;
    }
    match m.verdict {
        Verdict::None if groups.len() == 1 && !m.unrepeated_deg.is_empty() => {
            let spoken_repeats: Vec<String> = crate::bearing::FaultKind::ALL
                .iter()
                .zip(&m.unrepeated_deg)
                .map(|(f, d)| format!("{} {d:.0}°", spoken(*f)))
                .collect();
            format!(
                "One peak group at {:.1}° rises above the noise floor, but no bearing fault \
                 strikes once: within the {:.0}° of shaft angle covered, each would have \
                 struck again on either side of it ({}), and nothing was seen there. It is \
                 taken for a one-off transient, and no fault is named (confidence {:.2}).{orders}",
                groups[0].angle_deg,
                motion.coverage_deg,
                spoken_repeats.join(", "),
                ev.confidence
            )
        }
        Verdict::None if !groups.is_empty() => {
            let best = m.scores.first();
            // Where the groups lie: unchecked bands, or bands the count saw hit on one pass.
            let once = groups
                .iter()
                .filter(|g| {
                    g.pass_consistency
                        .is_some_and(|c| c.seen_on_one_pass_only())
                })
                .count();
            let (one, rise, none) = if groups.len() == 1 && ev.companions.is_empty() {
                ("it", "rises", "it was not")
            } else {
                ("each", "rise", "none was")
            };
            let covering = match (groups.as_slice(), once) {
                ([g], 1) => g
                    .pass_consistency
                    .map_or("three or more".to_string(), |c| c.passes.to_string()),
                _ => "three or more".to_string(),
            };
            let unchecked =
                "lies where a single pass, or passes in one direction only, covered the shaft";
            let why = if once == groups.len() {
                format!("{one} stood out on one pass only of the {covering} that covered it")
            } else if once == 0 {
                format!("{one} {unchecked}")
            } else {
                format!("{one} {unchecked}, or stood out on one pass only of the three or more that did")
            };
            format!(
                "{counted} {rise} above the noise floor, but {none} seen to recur: {why}, so \
                 it cannot be told from a one-off impulse, and no comb strong enough to show a \
                 fault is seen (best: {} with {:.2} nats, {:.2} needed). No fault is named \
                 (confidence {:.2}).{orders}",
                best.map_or("none".to_string(), |b| spoken(b.fault)),
                best.map_or(0.0, |b| b.score),
                unchecked_min_evidence,
                ev.confidence
            )
        }
        Verdict::None => format!(
            "No band of the histogram rises significantly above the noise floor (threshold z = \
             {:.1} over {} bands), so no fault is seen over the {:.0}° of shaft angle covered \
             (confidence {:.2}).{orders}",
            peaks.z_threshold, peaks.bands_tested, motion.coverage_deg, ev.confidence
        ),
        Verdict::Unidentified if groups.len() == 1 && ev.companions.is_empty() => {
            let largest = angles.outer_race.max(angles.inner_race);
            format!(
                "One significant peak group at {:.1}° (confidence {:.2}) shows that a fault is \
                 present, but a single group cannot isolate its type: a stroke longer than {:.0}° \
                 (the largest characteristic angle) would show a second group.{orders}",
                groups[0].angle_deg, ev.confidence, largest
            )
        }
        Verdict::Unidentified => {
            let best = m.scores[0];
            let second = m.scores[1];
            format!(
                "{counted} show that a fault is present (confidence {:.2}), but their spacings \
                 do not single out a fault type: the best hypothesis, {} (score {:.2}), does not \
                 clearly beat {} (score {:.2}).{orders}",
                ev.confidence,
                spoken(best.fault),
                best.score,
                spoken(second.fault),
                second.score
            )
        }
        v => {
            let fault = v.fault().expect("a fault verdict names a fault");
            let best = m
                .matches
                .iter()
                .filter(|x| x.fault == fault)
                .max_by(|a, b| a.score.total_cmp(&b.score))
                .expect("a fault verdict has at least one pair");
            let runner = m
                .scores
                .iter()
                .find(|s| s.fault != fault)
                .map_or(0.0, |s| s.score);
            let comb = m
                .comb(fault)
                .filter(|c| c.groups.len() > 2)
                .map(|c| format!(" ({} groups on one comb)", c.groups.len()))
                .unwrap_or_default();
            format!(
                "{counted}; the spacing {:.1}° between the groups at {:.1}° and {:.1}° \
                 matches {}× the {} characteristic angle ({:.1}°, error {:+.1}°){comb}. Score \
                 {:.2} against {:.2} for the next hypothesis, confidence {:.2}.{orders}",
                best.spacing_deg,
                angle_of(best.first),
                angle_of(best.second),
                best.multiple,
                fault.as_str().replace('_', "-"),
                angles.of(fault),
                best.error_deg,
                m.scores[0].score,
                runner,
                ev.confidence
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{generate, MotionProfile, SynthConfig};

    #[test]
    fn two_groups_seen_once_get_the_companions_that_type_them() {
        // Dev case 3630: an inner-race spall on a one-way record of 1.8 turns. Two hits one
        // turn apart (four inner race angles, 322°) stand out, each seen once, short of the
        // 2 nats such groups need; a weaker hit one inner race angle from the first lies
        // under the histogram-wide threshold. The search around both groups finds it.
        let cfg = SynthConfig {
            geometry: crate::BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap(),
            fault: Some(crate::FaultKind::InnerRace),
            fault_position_deg: 185.9001332510872,
            fault_width_deg: 1.432699467436792,
            faulty_ball: 0,
            cage_start_deg: 78.37656097673022,
            profile: MotionProfile::OneWay {
                mean_rpm: -16.512799124443998,
                variation: 0.24575646191272982,
                modulation_period_s: 5.1066865096608725,
                modulation: crate::synth::SpeedModulation::SmoothRandom,
            },
            duration_s: 6.345316073568709,
            sample_rate_hz: 25600.0,
            resonance_hz: 1853.9557557802975,
            damping_ratio: 0.017616368827449137,
            second_mode: Some(crate::synth::ResonanceMode {
                frequency_hz: 440.2062855258919,
                damping_ratio: 0.07736607547609614,
                relative_gain: 0.5575216582847675,
            }),
            snr: 4.453942054261329,
            slip: 0.022093477286121783,
            slip_variation: 0.42571900717283573,
            load_direction_deg: 215.56833389559134,
            load_zone_extent: 0.47467555575594056,
            load_floor: 0.03897608972913873,
            entry_to_exit_ratio: 0.4706873806693304,
            amplitude_jitter: 0.21219521973214123,
            impact_speed_exponent: 0.3935548225672616,
            hum_hz: 60.0,
            hum_amplitude: 1.6454698518560418,
            hum_harmonics: 4,
            seed: 3630,
            ..SynthConfig::default()
        };
        let rec = generate(&cfg).unwrap().recording;
        let mut dc = DiagnoseConfig::new(cfg.geometry);
        dc.band = BandChoice::Fixed {
            lo_hz: 1600.0,
            hi_hz: 2000.0,
        };
        let d = diagnose(&rec, &dc).unwrap();
        assert_eq!(d.verdict, Verdict::InnerRace, "{}", d.explanation);
        assert_eq!(d.peaks.groups.len(), 2);
        assert_eq!(d.companions.len(), 1, "{:?}", d.companions);
        assert!(d.matching.score_of(crate::FaultKind::InnerRace) >= 2.0);
        // The lone-group search alone leaves the two groups unresolved.
        dc.companion.mode = CompanionSearch::LoneGroup;
        let d = diagnose(&rec, &dc).unwrap();
        assert!(d.companions.is_empty());
        assert_eq!(d.verdict, Verdict::None, "{}", d.explanation);
    }

    #[test]
    fn a_lone_group_of_coinciding_impulses_gets_no_companions() {
        // A healthy paper profile (two cycles, four passes over 0–144°) with one-off impulses
        // added: at 50° on the first forward and the first reverse pass (a coincidence that
        // passes the direction and strongest-pass-out checks), and once each at 50° + 43°
        // and 50° + 86°, where the ball predicts its next hits. The cross-pass count shows
        // 50° on two passes of four: the group is a coincidence, and a search for its
        // companions would only type impulses.
        let cfg = healthy_paper_profile();
        let mut rec = generate(&cfg).unwrap().recording;
        for (pass, deg) in [(0, 50.0), (1, 50.0), (2, 93.0), (3, 136.0)] {
            knock(&mut rec, pass, deg, cfg.resonance_hz);
        }
        // The four knocks are one-off impulses frequent enough on four passes that two are
        // expected to coincide somewhere: by default two passes are left out, and the
        // coincidence is no group at all.
        let d = diagnose(&rec, &DiagnoseConfig::new(cfg.geometry)).unwrap();
        assert!(d.peaks.groups.is_empty(), "{:?}", d.peaks.groups);
        assert_eq!(d.verdict, Verdict::None);
        // With one pass left out it stays a group, and the companion gate must hold.
        let mut one_out = DiagnoseConfig::new(cfg.geometry);
        one_out.peaks.two_out_coincidences = f64::INFINITY;
        let d = diagnose(&rec, &one_out).unwrap();
        let lone = match d.peaks.groups.as_slice() {
            [g] => g,
            other => panic!("{} groups: {}", other.len(), d.explanation),
        };
        assert!((lone.angle_deg - 50.0).abs() < 3.0, "{}", lone.angle_deg);
        assert_eq!(
            lone.pass_consistency.map(|c| c.verdict),
            Some(BandVerdict::Inconsistent)
        );
        assert!(d.companions.is_empty(), "{:?}", d.companions);
        assert_eq!(d.verdict, Verdict::Unidentified);
    }

    /// A healthy record of the paper's profile (two cycles, four passes over 0–144°) at
    /// 4 kHz, its resonance at 1400 Hz: the ground the knock tests add impulses to.
    fn healthy_paper_profile() -> SynthConfig {
        SynthConfig {
            fault: None,
            sample_rate_hz: 4000.0,
            resonance_hz: 1400.0,
            seed: 3,
            ..SynthConfig::default()
        }
    }

    /// The first sample of pass `pass` (0 forward, 1 reverse, 2 forward, ...) at `deg`.
    fn pass_sample(rec: &Recording, pass: usize, deg: f64) -> usize {
        let a = &rec.shaft_angle_deg;
        let mut seen = 0;
        for i in 1..a.len() {
            let (lo, hi) = (a[i - 1].min(a[i]), a[i - 1].max(a[i]));
            if lo < deg && deg <= hi && a[i] != a[i - 1] {
                if seen == pass {
                    return i;
                }
                seen += 1;
            }
        }
        panic!("pass {pass} does not reach {deg}°");
    }

    /// Adds a knock (a decaying ring of amplitude 30 at the resonance) where pass `pass`
    /// reaches `deg`.
    fn knock(rec: &mut Recording, pass: usize, deg: f64, resonance_hz: f64) {
        let i0 = pass_sample(rec, pass, deg);
        let fs = rec.sample_rate_hz;
        for j in 0..400.min(rec.accel.len() - i0) {
            let t = j as f64 / fs;
            let w = 2.0 * std::f64::consts::PI * resonance_hz;
            rec.accel[i0 + j] += 30.0 * (-0.02 * w * t).exp() * (w * t).sin();
        }
    }

    /// A lone group the recurrence checks pass (here by turning their floors down, as the
    /// trimmed band's bias at a sine stroke's end does in practice) but that the cross-pass
    /// count saw on one pass of four is no evidence of a fault: the verdict is `none`, and the
    /// explanation says why. The same knock on every pass is a group that recurs: a fault
    /// of unknown type.
    #[test]
    fn a_lone_group_seen_on_one_pass_of_four_names_no_fault() {
        let cfg = healthy_paper_profile();
        let mut dc = DiagnoseConfig::new(cfg.geometry);
        dc.peaks.direction_consistency_z = -100.0;
        dc.peaks.direction_consistency_ratio = 0.0;
        dc.peaks.strongest_pass_out_z = -100.0;
        dc.peaks.strongest_pass_out_ratio = 0.0;
        dc.peaks.strongest_pass_out_alpha = 0.0;
        let lone = |d: &Diagnosis| match d.peaks.groups.as_slice() {
            [g] => g.clone(),
            other => panic!("{} groups: {}", other.len(), d.explanation),
        };
        let mut once = generate(&cfg).unwrap().recording;
        knock(&mut once, 1, 50.0, cfg.resonance_hz);
        let d = diagnose(&once, &dc).unwrap();
        let g = lone(&d);
        assert!((g.angle_deg - 50.0).abs() < 3.0, "{}", g.angle_deg);
        let counts = g.pass_consistency.unwrap();
        assert_eq!((counts.passes_hit, counts.passes), (1, 4));
        assert_eq!(g.recurrence, Recurrence::Unchecked);
        assert_eq!(d.verdict, Verdict::None, "{}", d.explanation);
        assert!(
            d.explanation
                .starts_with("1 peak group rises above the noise floor")
                && d.explanation
                    .contains("it stood out on one pass only of the 4 that covered it"),
            "{}",
            d.explanation
        );
        let mut every = generate(&cfg).unwrap().recording;
        for pass in 0..4 {
            knock(&mut every, pass, 50.0, cfg.resonance_hz);
        }
        let d = diagnose(&every, &dc).unwrap();
        let g = lone(&d);
        assert_eq!(g.pass_consistency.unwrap().passes_hit, 4);
        assert_eq!(g.recurrence, Recurrence::Verified);
        assert_eq!(d.verdict, Verdict::Unidentified, "{}", d.explanation);
    }

    /// The paper's bearing: FTF 0.4412, so a 4° spall arc spans 9.07° of shaft angle (its
    /// recording shows entry and exit 7° apart), within a third of the smallest angle.
    #[test]
    fn the_cross_direction_reach_is_the_spall_arc_in_shaft_angle() {
        let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
        let cfg = DiagnoseConfig::new(g);
        let p = peak_config(&cfg);
        let ftf = g.orders().ftf;
        assert!((ftf - 0.4412).abs() < 1e-4);
        assert!((p.direction_spread_deg - 4.0 / ftf).abs() < 1e-9, "{p:?}");
        assert!(p.direction_spread_deg > 7.0 && p.direction_spread_deg <= p.merge_deg);
    }

    /// The stage as [`diagnose`] runs it ([`band_histogram`]: band-pass and amplitude in one
    /// block FFT, [`crate::spectral`], the chunk length beside it) against the time-domain
    /// stage it replaced (whole-record `filtfilt`, [`crate::amplitude::amplitude`] in
    /// tapered blocks, every `step`-th sample, [`histogram::build`]): the same sample counts
    /// and passes per band, and means within 10⁻⁵ of the largest (the tapered blocks' own
    /// error near a strong hit; the spectral tests bound the new path's at 10⁻⁹).
    #[test]
    fn band_histogram_matches_the_time_domain_stage() {
        let synth = SynthConfig {
            profile: MotionProfile::Trapezoidal {
                speed_rpm: 6.0,
                stroke_s: 4.0,
                dwell_s: 1.0,
                ramp_s: 0.2,
            },
            duration_s: 30.0,
            sample_rate_hz: 20_000.0,
            resonance_hz: 3000.0,
            ..SynthConfig::default()
        };
        let rec = generate(&synth).unwrap().recording;
        let fs = rec.sample_rate_hz;
        let full = angle::process(&rec.shaft_angle_deg, fs, &AngleConfig::default()).unwrap();
        let guard = end_guard_samples(2000.0, fs, rec.len());
        let filter = butterworth_bandpass(4, 2000.0, 4000.0, fs).unwrap();
        // Every sample, and every 8th (a narrower band's step): the picked stage against the
        // full-rate amplitude picked afterwards.
        for (kind, step) in [
            (AmplitudeKind::Envelope, 1),
            (AmplitudeKind::Abs, 1),
            (AmplitudeKind::Envelope, 8),
        ] {
            let mut shaft = full.decimated(step);
            mark_end_guards(&mut shaft.direction, step, guard, rec.len());
            for cfg in [
                HistogramConfig::default(),
                HistogramConfig {
                    statistic: histogram::BandStatistic::Mean,
                    ..HistogramConfig::default()
                },
            ] {
                let amp = crate::amplitude::every_nth(
                    &crate::amplitude::amplitude(&filter.filtfilt(&rec.accel).unwrap(), kind),
                    step,
                );
                let one = histogram::build(
                    &shaft.angle_deg,
                    &amp,
                    &shaft.direction,
                    &shaft.passes,
                    &cfg,
                )
                .unwrap();
                let two = band_histogram(&filter, &rec.accel, &shaft, kind, &cfg, step).unwrap();
                assert_eq!(two.counts, one.counts, "{kind:?} {cfg:?}");
                assert_eq!(two.passes, one.passes, "{kind:?} {cfg:?}");
                let peak = one.mean.iter().fold(0.0f64, |m, v| m.max(*v));
                let err = two
                    .mean
                    .iter()
                    .zip(&one.mean)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(err <= 1e-5 * peak, "{kind:?} {cfg:?}: {err:e} of {peak}");
            }
        }
    }
}
