//! Quick phenomenological test-signal generator: seeded, deterministic recordings of
//! acceleration and shaft angle with known ground truth (every hit's time, angle, ball, race,
//! edge and amplitude).
//!
//! It is not the dynamic bearing model (that is `sim`); it reproduces the phenomena the
//! diagnosis must cope with, fast enough to build large randomised evaluation sets
//! ([`random_scenario`] draws the nuisance parameters of such a set).
//!
//! # Model
//!
//! **Shaft.** θs(t) comes from a [`MotionProfile`], in closed form (see [`profile`]): the paper's
//! trapezoidal oscillation, sinusoidal slewing, one-way rotation with non-uniform speed, random
//! start-stop motion with reversals, or constant speed.
//!
//! **Cage, with slip.** Pure rolling with a stationary outer race turns the cage at
//! FTF = ½(1 − (d/D) cos ψ) of the shaft (paper Eqs. (1)–(3); [`crate::bearing`]). Slip makes the
//! cage lag the shaft *in the direction of motion*, so the generator integrates
//!
//! dθc = FTF · (1 − s(t)) · dθs,
//!
//! sample by sample. The slip fraction s(t) = `slip` · (1 + `slip_variation` · u(t)) with u a
//! smooth random process in [−1, 1] (raised-cosine interpolation between uniform random knots
//! every `slip_correlation_s`). Because s varies from pass to pass, the cage does not return to
//! the same place when an oscillating shaft does, and over a long recording the hit angles drift
//! a little, as they do on real slewing bearings. Cage slip at low speed and light load is the
//! effect the paper's abstract calls predominant; typical mean fractions are 0–3 %.
//!
//! **Balls.** Ball j sits at φ_j = θc + `cage_start_deg` + 2πj/N (angles from the +x axis,
//! counter-clockwise = positive shaft rotation, +y up, so the bottom is 270°).
//!
//! **Spalls.** A spall of angular width w (seen from the centre of the faulty part) is the
//! interval [φ_d − w/2, φ_d + w/2] around `fault_position_deg` = φ_d. A hit is emitted each time
//! a contact crosses an edge: *entry* when it crosses into the interval and *exit* (re-impact)
//! when it leaves, so which physical edge is the entry depends on the direction of motion.
//! - Outer race (fixed): ball j's relative angle φ_j − φ_d. Entry to exit takes w / (FTF (1 − s))
//!   of shaft rotation, 6.50° for the paper's 0.05 rad spall.
//! - Inner race (turns with the shaft, φ_d at θs = 0): relative angle φ_j − θs − φ_d.
//! - Ball (on ball `faulty_ball`, φ_d = its initial spin phase): the spin phase β relative to the
//!   cage. For pure rolling with a stationary outer race, the no-slip condition at the outer
//!   contact gives (ω_b − ω_c) r_b = −ω_c (D + d cos ψ)/2, i.e. the ball turns relative to the
//!   cage at −BSF · ω_s with BSF = D/(2d) (1 − ((d/D) cos ψ)²), against the shaft's direction.
//!   With cage slip the generator assumes the ball keeps rolling on the driving inner race, so
//!   β = φ_d − BSF · (θs − θc)/(1 − FTF), which is −BSF · θs at s = 0. The spall faces the outer
//!   race at β ≡ 0 and the inner race at β ≡ π, so it hits twice per spin revolution; its width w
//!   is seen from the ball centre.
//!
//! **Load.** The hit amplitude is scaled by the load on the contact at the ball's angle φ_j
//! (outer, inner and ball hits alike), the Stribeck–Harris radial load distribution (T. A. Harris
//! and M. N. Kotzalas, *Rolling Bearing Analysis*, 5th ed., on the distribution of internal
//! loading):
//!
//! q(φ)/q_max = [1 − (1 − cos(φ − φ_L)) / (2ε)]^n for a positive bracket, else 0,
//!
//! with φ_L = `load_direction_deg`, ε = `load_zone_extent` (0.5: half the bearing is loaded,
//! zero clearance) and n = `load_exponent` (1.5 for point contact, 10/9 for line contact). The
//! amplitude factor is `load_floor` + (1 − `load_floor`) · q/q_max, because a ball outside the
//! load zone still rattles through a spall under centrifugal and pre-load forces.
//!
//! **Amplitude.** A = `snr` · `noise_rms` · load · edge · jitter · speed, where edge is 1 at exit
//! and `entry_to_exit_ratio` at entry (re-impact is harsher than the release; typically 0.4–0.7),
//! jitter is e^{σ z} with z standard normal and σ = `amplitude_jitter`, and speed is
//! (|ωs| / max|ωs|)^`impact_speed_exponent` (0, the default, is the paper's speed-independent
//! step spall; 0.5–1 mimics impact velocity growing with speed).
//!
//! **Structure.** Each hit excites h(τ) = e^{−ζωτ} sin(ω_d τ), ω_d = ω√(1 − ζ²), the impulse
//! response of an under-damped single-degree-of-freedom oscillator (e.g. S. S. Rao, *Mechanical
//! Vibrations*), plus an optional second mode, normalised to peak 1. Each hit is rendered by a
//! complex recurrence, one multiplication per sample, and truncated where the envelope has
//! decayed to 1e-5, which is what makes long recordings cheap. Entry (a release) rings with
//! negative polarity, exit with positive polarity.
//!
//! **SNR.** `snr` = the peak of a full-load exit hit (kernel peak × amplitude at full load,
//! no jitter) over the noise RMS: impulse peak = `snr` · `noise_rms`. With `noise_rms` = 0 the
//! recording is noise-free and the impulse peak is `snr` m/s²
//! ([`SynthConfig::full_load_peak`]).
//!
//! **Disturbances.** White Gaussian noise of RMS `noise_rms`; spurious impulses as a Poisson
//! process of rate `spurious_impulses_per_s` with the same kernel, random polarity and a uniform
//! peak in [0, `spurious_peak_ratio`] (default 2) × the full-load hit; line hum Σ_k (A_h / k) sin(2π k f_h t + φ_k), k = 1 ..
//! `hum_harmonics`, with random phases.
//!
//! **Angle sensor.** [`Recording::shaft_angle_deg`] is the true, unwrapped, noise-free θs in
//! degrees. [`SynthOutput::raw_angle`] is what the sensor channel delivers: the reading
//! r = θs − `angle_offset_deg` + noise (Gaussian, σ = `angle_noise_deg`), floored to a multiple of
//! `angle_quantum_deg` when that is positive, then expressed in the [`AngleChannel`]'s unit. So
//! calibration reads true angle = reading (in degrees) + `angle_offset_deg`, for volts
//! θ = V · `deg_per_volt` + offset, after unwrapping for the wrapped channels.
//!
//! **Reproducibility.** Every random component draws from its own ChaCha8 stream of `seed`
//! (profile, slip, jitter, spurious, noise, angle noise, hum), so changing, for example, the fault
//! leaves the noise sample-for-sample identical.
//!
//! **Dependencies.** Randomness comes from `rand_chacha` (ChaCha8, reproducible across
//! platforms) and `rand_distr`; complex arithmetic from `num-complex` via `rustfft`. The rest is
//! hand-written because it is a handful of closed-form kinematic and vibration formulae for
//! which no crate exists.
//!
//! # Example
//!
//! ```
//! use angle_diag::synth::{generate, MotionProfile, SynthConfig};
//! use angle_diag::FaultKind;
//!
//! let cfg = SynthConfig {
//!     fault: Some(FaultKind::OuterRace),
//!     profile: MotionProfile::Constant { speed_rpm: 60.0 },
//!     duration_s: 2.0,
//!     sample_rate_hz: 10_000.0,
//!     ..SynthConfig::default()
//! };
//! let out = generate(&cfg).unwrap();
//! assert_eq!(out.recording.len(), 20_000);
//! // 2 revolutions / 102° per ball pass ≈ 7 passes, each with an entry and an exit hit.
//! assert!((13..=15).contains(&out.impacts.len()));
//! ```

mod kernel;
pub mod profile;
pub mod scenario;

pub use profile::{MotionProfile, SpeedModulation};
pub use scenario::random_scenario;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Exp1, StandardNormal};
use rustfft::num_complex::Complex64;
use serde::Serialize;
use thiserror::Error;

use crate::bearing::{BearingGeometry, FaultKind};
use crate::error::GeometryError;
use crate::recording::Recording;
use kernel::{Kernel, Mode};

use std::f64::consts::{PI, TAU};

/// Largest number of samples a single recording may have (2³⁰, 8 GiB per channel).
pub const MAX_SAMPLES: usize = 1 << 30;

/// Smallest accepted damping ratio. The kernel lasts ln(1e5) / (ζ ω) and each hit costs one
/// complex multiplication per kernel sample, so lighter damping would make long recordings slow;
/// real bearing housings lie around 0.005–0.1.
pub const MIN_DAMPING_RATIO: f64 = 1e-3;

/// Invalid generator settings.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SynthError {
    /// A parameter outside its valid range.
    #[error("synthetic signal: {name} = {value} is invalid; expected {expected}")]
    InvalidParameter {
        /// The field, as named in [`SynthConfig`].
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range.
        expected: &'static str,
    },
    /// Invalid bearing geometry.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// The sample rate cannot resolve the resonance.
    #[error(
        "sample rate {sample_rate_hz} Hz is too low for a resonance at {resonance_hz} Hz; \
         it needs at least 2.5 × that, {min_sample_rate_hz} Hz"
    )]
    SampleRateTooLow {
        /// Sample rate given, Hz.
        sample_rate_hz: f64,
        /// Highest resonance, Hz.
        resonance_hz: f64,
        /// Smallest usable sample rate, Hz.
        min_sample_rate_hz: f64,
    },
    /// The faulty ball index does not exist.
    #[error("faulty_ball = {ball}, but the bearing has {balls} balls (0-based index)")]
    FaultyBall {
        /// The index given.
        ball: usize,
        /// Number of balls.
        balls: u32,
    },
    /// Too few or too many samples.
    #[error(
        "{duration_s} s at {sample_rate_hz} Hz is {samples} samples; expected 2 ..= {max_samples}"
    )]
    SampleCount {
        /// Duration given, s.
        duration_s: f64,
        /// Sample rate given, Hz.
        sample_rate_hz: f64,
        /// Resulting number of samples.
        samples: f64,
        /// The limit, [`MAX_SAMPLES`].
        max_samples: usize,
    },
}

/// The unit and form in which the angle sensor delivers the shaft angle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AngleChannel {
    /// Unwrapped degrees.
    Degrees,
    /// Unwrapped radians.
    Radians,
    /// An encoder's degrees, wrapped into [0, 360).
    WrappedDegrees,
    /// Radians wrapped into [0, 2π).
    WrappedRadians,
    /// A potentiometer's voltage: reading in degrees / `deg_per_volt`.
    Volts {
        /// Calibration factor, degrees per volt (finite, non-zero).
        deg_per_volt: f64,
    },
}

/// An extra structural mode excited by every hit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ResonanceMode {
    /// Natural frequency, Hz (> 0, ≤ sample rate / 2.5).
    pub frequency_hz: f64,
    /// Damping ratio ζ (0.001 ≤ ζ < 1).
    pub damping_ratio: f64,
    /// Gain relative to the main mode (finite).
    pub relative_gain: f64,
}

/// Everything the generator needs. `Default` is the paper's scenario (section V): the 8-ball,
/// 4 mm / 34 mm bearing with a 0.05 rad outer-race spall at the bottom, ±1 RPM strokes of 24 s
/// with 5 s dwells, two cycles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthConfig {
    /// Bearing geometry. Default: the paper's, 8 balls of 4 mm on a 34 mm pitch, ψ = 0.
    pub geometry: BearingGeometry,
    /// Fault to seed, `None` for a healthy bearing. Default: `Some(OuterRace)`.
    pub fault: Option<FaultKind>,
    /// Spall centre, degrees: outer race, the fixed angle; inner race, the angle on the shaft at
    /// θs = 0; ball, the spin phase at t = 0 (0 = facing the outer race). Default: 270 (bottom).
    pub fault_position_deg: f64,
    /// Spall angular width seen from the centre of the faulty part (race or ball), degrees,
    /// 0 < w < min(360/N, 90). Default: 0.05 rad = 2.865°.
    pub fault_width_deg: f64,
    /// Index of the faulty ball for ball faults (0-based, < N). Default: 0.
    pub faulty_ball: usize,
    /// Angle of ball 0 at t = 0, degrees. Default: −1.7, which puts ball 6 just ahead of the
    /// default spall, so the first hits come at shaft angles of 0.6° and 7.1° as in the
    /// reference study (SIMULATOR-NOTES, item 13).
    pub cage_start_deg: f64,
    /// Shaft motion. Default: trapezoidal, 1 RPM, 24 s strokes, 5 s dwells, no ramp.
    pub profile: MotionProfile,
    /// Recording length, s (> 0). Default: 116 (two paper cycles).
    pub duration_s: f64,
    /// Sample rate, Hz (≥ 2.5 × the highest resonance). Default: 20 000.
    pub sample_rate_hz: f64,
    /// Main structural resonance, Hz (> 0). Default: 1750 (the shaft mode of the paper's
    /// model, SIMULATOR-NOTES "Modes").
    pub resonance_hz: f64,
    /// Damping ratio of the main resonance (0.001 ≤ ζ < 1). Default: 0.02.
    pub damping_ratio: f64,
    /// Optional second mode (e.g. the pedestal, 265 Hz, ζ 0.08). Default: `None`.
    pub second_mode: Option<ResonanceMode>,
    /// Peak of a full-load exit hit over the noise RMS (≥ 0). Default: 10.
    pub snr: f64,
    /// RMS of the white Gaussian noise, m/s² (≥ 0; 0 = noise-free, hits then peak at `snr`).
    /// Default: 1.
    pub noise_rms: f64,
    /// Mean cage slip fraction s̄ (0 ≤ s̄ ≤ 0.2; typically 0–0.03). Default: 0 (pure rolling,
    /// the steady state of the paper's viscous-traction model).
    pub slip: f64,
    /// Relative variation of the slip around its mean (0 ..= 1). Default: 0.5.
    pub slip_variation: f64,
    /// Correlation time of the slip variation (knot spacing), s (> 0). Default: 5.
    pub slip_correlation_s: f64,
    /// Direction of the radial load, degrees. Default: 270 (gravity, bottom).
    pub load_direction_deg: f64,
    /// Load-zone extent ε (> 0): 0.5 loads half the bearing (±90°); smaller is a narrower zone
    /// (clearance), larger a wider one (pre-load). Default: 0.5.
    pub load_zone_extent: f64,
    /// Load–deflection exponent n of the distribution (> 0): 1.5 balls, 10/9 rollers.
    /// Default: 1.5.
    pub load_exponent: f64,
    /// Amplitude factor outside the load zone (0 ..= 1). Default: 0.05.
    pub load_floor: f64,
    /// Entry-hit amplitude over exit-hit amplitude (≥ 0). Default: 0.55.
    pub entry_to_exit_ratio: f64,
    /// Standard deviation σ of the log-normal per-hit amplitude jitter e^{σz} (0 ..= 1).
    /// Default: 0.1.
    pub amplitude_jitter: f64,
    /// Exponent p of the speed dependence (|ω| / max|ω|)^p of hit amplitudes (0 ..= 3).
    /// Default: 0 (speed-independent, the paper's step spall).
    pub impact_speed_exponent: f64,
    /// Form and unit of the angle channel. Default: `Degrees`.
    pub angle_channel: AngleChannel,
    /// Shaft angle at which the sensor reads zero, degrees (finite). Default: 0.
    pub angle_offset_deg: f64,
    /// Standard deviation of white angle-sensor noise, degrees (≥ 0). Default: 0.
    pub angle_noise_deg: f64,
    /// Angle-sensor resolution, degrees (≥ 0; 0 = continuous). Default: 0.
    pub angle_quantum_deg: f64,
    /// Mean rate of spurious impulses, per second (≥ 0). Default: 0.
    pub spurious_impulses_per_s: f64,
    /// Largest peak of a spurious impulse over the full-load hit peak (≥ 0): peaks are uniform
    /// in [0, this] × the full-load hit. Default: 2.
    pub spurious_peak_ratio: f64,
    /// Line frequency of the hum, Hz (> 0 when the hum is on; harmonics below Nyquist).
    /// Default: 50.
    pub hum_hz: f64,
    /// Peak of the hum's fundamental, m/s² (≥ 0; 0 = no hum). Default: 0.
    pub hum_amplitude: f64,
    /// Number of hum harmonics including the fundamental (≥ 1 when the hum is on). Default: 3.
    pub hum_harmonics: usize,
    /// Seed of every random component. Default: 0.
    pub seed: u64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            geometry: BearingGeometry {
                balls: 8,
                ball_diameter_m: 4.0e-3,
                pitch_diameter_m: 34.0e-3,
                contact_angle_rad: 0.0,
            },
            fault: Some(FaultKind::OuterRace),
            fault_position_deg: 270.0,
            fault_width_deg: 0.05f64.to_degrees(),
            faulty_ball: 0,
            cage_start_deg: -1.7,
            profile: MotionProfile::Trapezoidal {
                speed_rpm: 1.0,
                stroke_s: 24.0,
                dwell_s: 5.0,
                ramp_s: 0.0,
            },
            duration_s: 116.0,
            sample_rate_hz: 20_000.0,
            resonance_hz: 1750.0,
            damping_ratio: 0.02,
            second_mode: None,
            snr: 10.0,
            noise_rms: 1.0,
            slip: 0.0,
            slip_variation: 0.5,
            slip_correlation_s: 5.0,
            load_direction_deg: 270.0,
            load_zone_extent: 0.5,
            load_exponent: 1.5,
            load_floor: 0.05,
            entry_to_exit_ratio: 0.55,
            amplitude_jitter: 0.1,
            impact_speed_exponent: 0.0,
            angle_channel: AngleChannel::Degrees,
            angle_offset_deg: 0.0,
            angle_noise_deg: 0.0,
            angle_quantum_deg: 0.0,
            spurious_impulses_per_s: 0.0,
            spurious_peak_ratio: 2.0,
            hum_hz: 50.0,
            hum_amplitude: 0.0,
            hum_harmonics: 3,
            seed: 0,
        }
    }
}

pub use crate::recording::{Edge, Race};

/// One hit: the ground truth for detection tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Impact {
    /// Time of the edge crossing, s.
    pub time_s: f64,
    /// True (unwrapped) shaft angle at the hit, degrees.
    pub shaft_angle_deg: f64,
    /// Ball index (0-based).
    pub ball: usize,
    /// Race struck.
    pub race: Race,
    /// Spall edge.
    pub edge: Edge,
    /// Peak magnitude of the hit's ringing, m/s².
    pub amplitude: f64,
    /// Absolute angle of the contact (the ball's angle), degrees in [0, 360).
    pub contact_position_deg: f64,
    /// Load factor applied, in [`SynthConfig::load_floor`] ..= 1.
    pub load_factor: f64,
}

/// A spurious impulse (not from the bearing fault).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpuriousImpulse {
    /// Time, s.
    pub time_s: f64,
    /// Peak of the ringing, signed by its polarity, m/s².
    pub amplitude: f64,
}

/// A generated recording and its ground truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthOutput {
    /// Acceleration and the TRUE (unwrapped, noise-free) shaft angle in degrees.
    pub recording: Recording,
    /// The angle channel as the sensor delivers it, in its unit (see [`AngleChannel`]).
    pub raw_angle: Vec<f64>,
    /// Every fault hit, in time order.
    pub impacts: Vec<Impact>,
    /// Every spurious impulse, in time order.
    pub spurious: Vec<SpuriousImpulse>,
}

/// Independent random streams of one seed.
#[derive(Clone, Copy)]
enum Stream {
    Profile = 1,
    Slip = 2,
    Jitter = 3,
    Spurious = 4,
    Noise = 5,
    AngleNoise = 6,
    Hum = 7,
}

fn rng_for(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

fn invalid(name: &'static str, value: f64, expected: &'static str) -> SynthError {
    SynthError::InvalidParameter {
        name,
        value,
        expected,
    }
}

fn check(
    ok: bool,
    name: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<(), SynthError> {
    if ok {
        Ok(())
    } else {
        Err(invalid(name, value, expected))
    }
}

/// `lo <= v <= hi`, false for NaN.
fn within(v: f64, lo: f64, hi: f64) -> bool {
    v >= lo && v <= hi
}

impl SynthConfig {
    /// Checks every field; [`generate`] calls it first.
    pub fn validate(&self) -> Result<(), SynthError> {
        let g = self.geometry;
        BearingGeometry::new(
            g.balls,
            g.ball_diameter_m,
            g.pitch_diameter_m,
            g.contact_angle_rad,
        )?;
        let max_width = (360.0 / f64::from(g.balls)).min(90.0);
        check(
            self.fault_width_deg > 0.0 && self.fault_width_deg < max_width,
            "fault_width_deg",
            self.fault_width_deg,
            "0 < width < min(360 / balls, 90) degrees",
        )?;
        if self.faulty_ball >= g.balls as usize {
            return Err(SynthError::FaultyBall {
                ball: self.faulty_ball,
                balls: g.balls,
            });
        }
        for (name, v) in [
            ("fault_position_deg", self.fault_position_deg),
            ("cage_start_deg", self.cage_start_deg),
            ("load_direction_deg", self.load_direction_deg),
            ("angle_offset_deg", self.angle_offset_deg),
        ] {
            check(v.is_finite(), name, v, "a finite number")?;
        }
        self.profile.validate()?;
        for (name, v) in [
            ("duration_s", self.duration_s),
            ("sample_rate_hz", self.sample_rate_hz),
            ("resonance_hz", self.resonance_hz),
            ("slip_correlation_s", self.slip_correlation_s),
            ("load_zone_extent", self.load_zone_extent),
            ("load_exponent", self.load_exponent),
        ] {
            check(v.is_finite() && v > 0.0, name, v, "a finite number > 0")?;
        }
        let samples = (self.duration_s * self.sample_rate_hz).round();
        if !(2.0..=MAX_SAMPLES as f64).contains(&samples) {
            return Err(SynthError::SampleCount {
                duration_s: self.duration_s,
                sample_rate_hz: self.sample_rate_hz,
                samples,
                max_samples: MAX_SAMPLES,
            });
        }
        check(
            self.damping_ratio >= MIN_DAMPING_RATIO && self.damping_ratio < 1.0,
            "damping_ratio",
            self.damping_ratio,
            "0.001 ≤ ζ < 1",
        )?;
        let mut top_hz = self.resonance_hz;
        if let Some(m) = self.second_mode {
            check(
                m.frequency_hz.is_finite() && m.frequency_hz > 0.0,
                "second_mode.frequency_hz",
                m.frequency_hz,
                "a finite number > 0",
            )?;
            check(
                m.damping_ratio >= MIN_DAMPING_RATIO && m.damping_ratio < 1.0,
                "second_mode.damping_ratio",
                m.damping_ratio,
                "0.001 ≤ ζ < 1",
            )?;
            check(
                m.relative_gain.is_finite(),
                "second_mode.relative_gain",
                m.relative_gain,
                "a finite number",
            )?;
            top_hz = top_hz.max(m.frequency_hz);
        }
        if self.sample_rate_hz < 2.5 * top_hz {
            return Err(SynthError::SampleRateTooLow {
                sample_rate_hz: self.sample_rate_hz,
                resonance_hz: top_hz,
                min_sample_rate_hz: 2.5 * top_hz,
            });
        }
        for (name, v) in [
            ("snr", self.snr),
            ("noise_rms", self.noise_rms),
            ("entry_to_exit_ratio", self.entry_to_exit_ratio),
            ("angle_noise_deg", self.angle_noise_deg),
            ("angle_quantum_deg", self.angle_quantum_deg),
            ("spurious_impulses_per_s", self.spurious_impulses_per_s),
            ("spurious_peak_ratio", self.spurious_peak_ratio),
            ("hum_amplitude", self.hum_amplitude),
        ] {
            check(v.is_finite() && v >= 0.0, name, v, "a finite number ≥ 0")?;
        }
        check(
            within(self.slip, 0.0, 0.2),
            "slip",
            self.slip,
            "0 ≤ slip ≤ 0.2",
        )?;
        for (name, v, hi, expected) in [
            (
                "slip_variation",
                self.slip_variation,
                1.0,
                "a number in [0, 1]",
            ),
            ("load_floor", self.load_floor, 1.0, "a number in [0, 1]"),
            (
                "amplitude_jitter",
                self.amplitude_jitter,
                1.0,
                "a number in [0, 1]",
            ),
            (
                "impact_speed_exponent",
                self.impact_speed_exponent,
                3.0,
                "a number in [0, 3]",
            ),
        ] {
            check(within(v, 0.0, hi), name, v, expected)?;
        }
        if let AngleChannel::Volts { deg_per_volt } = self.angle_channel {
            check(
                deg_per_volt.is_finite() && deg_per_volt != 0.0,
                "angle_channel.deg_per_volt",
                deg_per_volt,
                "a finite non-zero number",
            )?;
        }
        if self.hum_amplitude > 0.0 {
            check(
                self.hum_harmonics >= 1,
                "hum_harmonics",
                self.hum_harmonics as f64,
                "at least 1 when hum_amplitude > 0",
            )?;
            let top = self.hum_hz * self.hum_harmonics as f64;
            check(
                self.hum_hz > 0.0 && top < self.sample_rate_hz / 2.0,
                "hum_hz",
                self.hum_hz,
                "> 0, with hum_hz × hum_harmonics below the Nyquist frequency",
            )?;
        }
        Ok(())
    }

    /// Peak of a full-load exit hit without jitter, m/s²: `snr` × `noise_rms`, or `snr` alone
    /// for a noise-free recording (`noise_rms` = 0), so that clean test signals stay possible.
    pub fn full_load_peak(&self) -> f64 {
        if self.noise_rms > 0.0 {
            self.snr * self.noise_rms
        } else {
            self.snr
        }
    }

    /// The normalised load factor at an absolute contact angle (see the module docs).
    pub fn load_factor(&self, contact_angle_deg: f64) -> f64 {
        let c = (contact_angle_deg - self.load_direction_deg)
            .to_radians()
            .cos();
        let bracket = 1.0 - (1.0 - c) / (2.0 * self.load_zone_extent);
        let q = if bracket > 0.0 {
            bracket.powf(self.load_exponent)
        } else {
            0.0
        };
        self.load_floor + (1.0 - self.load_floor) * q
    }

    fn kernel(&self) -> Kernel {
        let mut modes = vec![Mode {
            frequency_hz: self.resonance_hz,
            damping_ratio: self.damping_ratio,
            gain: 1.0,
        }];
        if let Some(m) = self.second_mode {
            modes.push(Mode {
                frequency_hz: m.frequency_hz,
                damping_ratio: m.damping_ratio,
                gain: m.relative_gain,
            });
        }
        Kernel::new(modes, self.sample_rate_hz)
    }
}

/// A level crossing watched by the hit detector: the contact coordinate x (rad) crosses
/// `level + 2πk/lattice` for integer k.
struct EdgeWatch {
    level_rad: f64,
    /// N for race spalls (any of the N balls), 1 for a ball spall.
    lattice: f64,
    /// True for the lower edge of the spall interval, where increasing x means entry.
    lower: bool,
    race: Race,
    prev_q: f64,
    /// floor(prev_q), kept so that the per-sample test needs no `floor` call (a libm call on
    /// baseline x86-64, and the hottest instruction of the scan).
    prev_floor: f64,
}

impl EdgeWatch {
    fn q(&self, x: f64) -> f64 {
        (x - self.level_rad) * (self.lattice / TAU)
    }
}

/// The slowly varying slip is evaluated once per block of this many samples (under 2 ms at
/// 20 kHz, against a correlation time of seconds), which keeps a `cos` out of the per-sample
/// loop.
const SLIP_BLOCK: usize = 32;

/// A hit found by the scan, before amplitudes are assigned.
struct RawHit {
    time_s: f64,
    shaft_angle_rad: f64,
    contact_rad: f64,
    ball: usize,
    race: Race,
    edge: Edge,
    speed_rad_s: f64,
}

/// Generates a recording and its ground truth. Validates `cfg` first.
pub fn generate(cfg: &SynthConfig) -> Result<SynthOutput, SynthError> {
    cfg.validate()?;
    let fs = cfg.sample_rate_hz;
    let n = (cfg.duration_s * fs).round() as usize;
    let profile = cfg
        .profile
        .plan(cfg.duration_s, &mut rng_for(cfg.seed, Stream::Profile));

    // Shaft angle, and (for faults) the cage integration and the edge-crossing scan.
    let (shaft_angle_deg, raw_hits, max_speed) = scan(cfg, &profile, n);

    let full_amplitude = cfg.full_load_peak();
    let mut jitter_rng = rng_for(cfg.seed, Stream::Jitter);
    let impacts: Vec<Impact> = raw_hits
        .iter()
        .map(|h| {
            let contact_deg = wrap(h.contact_rad.to_degrees(), 360.0);
            let load = cfg.load_factor(contact_deg);
            let edge = match h.edge {
                Edge::Exit => 1.0,
                Edge::Entry => cfg.entry_to_exit_ratio,
            };
            let z: f64 = jitter_rng.sample(StandardNormal);
            let speed = if cfg.impact_speed_exponent > 0.0 && max_speed > 0.0 {
                (h.speed_rad_s.abs() / max_speed).powf(cfg.impact_speed_exponent)
            } else {
                1.0
            };
            Impact {
                time_s: h.time_s,
                shaft_angle_deg: h.shaft_angle_rad.to_degrees(),
                ball: h.ball,
                race: h.race,
                edge: h.edge,
                amplitude: full_amplitude * load * edge * (cfg.amplitude_jitter * z).exp() * speed,
                contact_position_deg: contact_deg,
                load_factor: load,
            }
        })
        .collect();

    let spurious = draw_spurious(cfg, full_amplitude);

    let kernel = cfg.kernel();
    let mut accel = vec![0.0; n];
    for imp in &impacts {
        let polarity = match imp.edge {
            Edge::Entry => -1.0,
            Edge::Exit => 1.0,
        };
        kernel.add(&mut accel, imp.time_s, polarity * imp.amplitude);
    }
    for s in &spurious {
        kernel.add(&mut accel, s.time_s, s.amplitude);
    }
    add_noise(cfg, &mut accel);
    add_hum(cfg, &mut accel);

    let raw_angle = angle_channel(cfg, &shaft_angle_deg);
    Ok(SynthOutput {
        recording: Recording::from_uniform(fs, accel, shaft_angle_deg),
        raw_angle,
        impacts,
        spurious,
    })
}

/// Samples the shaft angle and finds every edge crossing. Returns the angle in degrees, the
/// hits in time order and the largest |ωs| seen (for the speed dependence of amplitudes).
fn scan(
    cfg: &SynthConfig,
    profile: &profile::PlannedProfile,
    n: usize,
) -> (Vec<f64>, Vec<RawHit>, f64) {
    let fs = cfg.sample_rate_hz;
    let orders = cfg.geometry.orders();
    let (ftf, bsf) = (orders.ftf, orders.bsf);
    let balls = cfg.geometry.balls as usize;
    let half_width = cfg.fault_width_deg.to_radians() / 2.0;
    let phi_d = cfg.fault_position_deg.to_radians();
    let cage0 = cfg.cage_start_deg.to_radians();

    let edges_for = |race: Race, centre: f64, lattice: f64| {
        [
            EdgeWatch {
                level_rad: centre - half_width,
                lattice,
                lower: true,
                race,
                prev_q: 0.0,
                prev_floor: 0.0,
            },
            EdgeWatch {
                level_rad: centre + half_width,
                lattice,
                lower: false,
                race,
                prev_q: 0.0,
                prev_floor: 0.0,
            },
        ]
    };
    let n_balls = balls as f64;
    let mut edges: Vec<EdgeWatch> = match cfg.fault {
        None => Vec::new(),
        Some(FaultKind::OuterRace) => edges_for(Race::Outer, 0.0, n_balls).into(),
        Some(FaultKind::InnerRace) => edges_for(Race::Inner, 0.0, n_balls).into(),
        Some(FaultKind::Ball) => {
            let mut e: Vec<EdgeWatch> = edges_for(Race::Outer, 0.0, 1.0).into();
            e.extend(edges_for(Race::Inner, PI, 1.0));
            e
        }
    };
    // The contact coordinate whose crossings of the edge levels are hits (module docs) is
    // linear in the shaft and cage angles: x = x0 + ks θs + kc θc.
    let (x0, ks, kc) = match cfg.fault {
        Some(FaultKind::OuterRace) | None => (cage0 - phi_d, 0.0, 1.0),
        Some(FaultKind::InnerRace) => (cage0 - phi_d, -1.0, 1.0),
        Some(FaultKind::Ball) => (phi_d, -bsf / (1.0 - ftf), bsf / (1.0 - ftf)),
    };

    let slip = if cfg.slip > 0.0 && cfg.slip_variation > 0.0 {
        let (mean, var) = (cfg.slip, cfg.slip_variation);
        Some(profile::Piecewise::smooth_random(
            cfg.duration_s,
            cfg.slip_correlation_s,
            &mut rng_for(cfg.seed, Stream::Slip),
            |u| mean * (1.0 + var * u),
        ))
    } else {
        None
    };

    let mut angle_deg = Vec::with_capacity(n);
    let mut hits = Vec::new();
    let mut max_speed: f64 = 0.0;
    let track_speed = cfg.impact_speed_exponent > 0.0;
    let mut s = cfg.slip;
    let (mut th_prev, mut thc_prev) = (0.0, 0.0);
    for e in &mut edges {
        e.prev_q = e.q(x0);
        e.prev_floor = fast_floor(e.prev_q);
    }
    for i in 0..n {
        let t = i as f64 / fs;
        let th = profile.angle_rad(t);
        if track_speed {
            max_speed = max_speed.max(profile.speed_rad_s(t).abs());
        }
        angle_deg.push(th.to_degrees());
        if i == 0 {
            th_prev = th;
            continue;
        }
        let dth = th - th_prev;
        if let Some(p) = &slip {
            if (i - 1) % SLIP_BLOCK == 0 {
                s = p.value((i as f64 - 1.0 + SLIP_BLOCK as f64 / 2.0) / fs);
            }
        }
        let thc = thc_prev + ftf * (1.0 - s) * dth;
        if !edges.is_empty() {
            let x = x0 + ks * th + kc * thc;
            for e in &mut edges {
                let q = e.q(x);
                if q < e.prev_floor || q >= e.prev_floor + 1.0 {
                    let (f0, f1) = (e.prev_floor, fast_floor(q));
                    let increasing = q > e.prev_q;
                    // Levels crossed, in time order.
                    let levels: Vec<f64> = if increasing {
                        ((f0 as i64 + 1)..=(f1 as i64)).map(|k| k as f64).collect()
                    } else {
                        ((f1 as i64 + 1)..=(f0 as i64))
                            .rev()
                            .map(|k| k as f64)
                            .collect()
                    };
                    for level in levels {
                        let frac = (level - e.prev_q) / (q - e.prev_q);
                        let time_s = (i as f64 - 1.0 + frac) / fs;
                        let ball = if e.lattice > 1.0 {
                            (-(level as i64)).rem_euclid(balls as i64) as usize
                        } else {
                            cfg.faulty_ball
                        };
                        let theta_c = thc_prev + frac * (thc - thc_prev);
                        let edge = if e.lower == increasing {
                            Edge::Entry
                        } else {
                            Edge::Exit
                        };
                        hits.push(RawHit {
                            time_s,
                            shaft_angle_rad: th_prev + frac * dth,
                            contact_rad: cage0 + theta_c + TAU * ball as f64 / n_balls,
                            ball,
                            race: e.race,
                            edge,
                            speed_rad_s: profile.speed_rad_s(time_s),
                        });
                    }
                    e.prev_floor = f1;
                }
                e.prev_q = q;
            }
        }
        th_prev = th;
        thc_prev = thc;
    }
    // Edges are scanned one after another within a sample step; restore time order.
    hits.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    (angle_deg, hits, max_speed)
}

/// floor(x) for |x| < 2⁶³ without the libm call that `f64::floor` becomes on baseline x86-64.
pub(crate) fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `x` mod `m` in [0, m) (`rem_euclid` alone can round up to `m` for tiny negative `x`).
fn wrap(x: f64, m: f64) -> f64 {
    let r = x - m * fast_floor(x / m);
    if (0.0..m).contains(&r) {
        r
    } else {
        0.0
    }
}

fn draw_spurious(cfg: &SynthConfig, full_amplitude: f64) -> Vec<SpuriousImpulse> {
    let mut out = Vec::new();
    if cfg.spurious_impulses_per_s <= 0.0 {
        return out;
    }
    let mut rng = rng_for(cfg.seed, Stream::Spurious);
    let mut t = 0.0;
    loop {
        let gap: f64 = rng.sample(Exp1);
        t += gap / cfg.spurious_impulses_per_s;
        if t >= cfg.duration_s {
            return out;
        }
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        out.push(SpuriousImpulse {
            time_s: t,
            amplitude: sign * full_amplitude * rng.random_range(0.0..=cfg.spurious_peak_ratio),
        });
    }
}

fn add_noise(cfg: &SynthConfig, accel: &mut [f64]) {
    if cfg.noise_rms == 0.0 {
        return;
    }
    let mut rng = rng_for(cfg.seed, Stream::Noise);
    for y in accel.iter_mut() {
        let z: f64 = rng.sample(StandardNormal);
        *y += cfg.noise_rms * z;
    }
}

/// Adds the hum by complex rotation, re-anchored exactly every `RESYNC` samples so that
/// round-off cannot build up over long recordings.
fn add_hum(cfg: &SynthConfig, accel: &mut [f64]) {
    const RESYNC: usize = 4096;
    if cfg.hum_amplitude == 0.0 {
        return;
    }
    let mut rng = rng_for(cfg.seed, Stream::Hum);
    let dt = 1.0 / cfg.sample_rate_hz;
    let harmonics: Vec<(f64, f64, f64)> = (1..=cfg.hum_harmonics)
        .map(|k| {
            let phase: f64 = rng.random_range(0.0..TAU);
            (
                TAU * k as f64 * cfg.hum_hz,
                phase,
                cfg.hum_amplitude / k as f64,
            )
        })
        .collect();
    for (start, chunk) in (0..).step_by(RESYNC).zip(accel.chunks_mut(RESYNC)) {
        for &(w, phase, a) in &harmonics {
            let t0 = start as f64 * dt;
            let mut z = Complex64::from_polar(a, w * t0 + phase);
            let r = Complex64::from_polar(1.0, w * dt);
            for y in chunk.iter_mut() {
                *y += z.im;
                z *= r;
            }
        }
    }
}

/// The sensor's view of the true angle (module docs, "Angle sensor").
fn angle_channel(cfg: &SynthConfig, true_deg: &[f64]) -> Vec<f64> {
    let mut rng = rng_for(cfg.seed, Stream::AngleNoise);
    true_deg
        .iter()
        .map(|&a| {
            let mut r = a - cfg.angle_offset_deg;
            if cfg.angle_noise_deg > 0.0 {
                let z: f64 = rng.sample(StandardNormal);
                r += cfg.angle_noise_deg * z;
            }
            if cfg.angle_quantum_deg > 0.0 {
                r = (r / cfg.angle_quantum_deg).floor() * cfg.angle_quantum_deg;
            }
            match cfg.angle_channel {
                AngleChannel::Degrees => r,
                AngleChannel::Radians => r.to_radians(),
                AngleChannel::WrappedDegrees => wrap(r, 360.0),
                AngleChannel::WrappedRadians => wrap(r.to_radians(), TAU),
                AngleChannel::Volts { deg_per_volt } => r / deg_per_volt,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
