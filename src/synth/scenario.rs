//! Random scenarios for evaluation sets: a seeded draw of every nuisance parameter of a
//! [`SynthConfig`] over documented, physically plausible ranges.
//!
//! [`random_scenario`] keeps the experimental factors of a base configuration (geometry, fault,
//! faulty ball, duration, sample rate, noise RMS) and draws everything else, so that an
//! evaluation can stratify by the factors it cares about and override any field afterwards:
//!
//! ```
//! use angle_diag::synth::{generate, random_scenario, SynthConfig};
//! use angle_diag::FaultKind;
//!
//! let base = SynthConfig {
//!     fault: Some(FaultKind::InnerRace),
//!     duration_s: 1.0,
//!     sample_rate_hz: 20_000.0,
//!     ..SynthConfig::default()
//! };
//! // Fix the SNR of the study, randomise the rest.
//! let cfg = SynthConfig { snr: 6.0, ..random_scenario(&base, 42) };
//! assert_eq!(cfg.fault, Some(FaultKind::InnerRace));
//! let out = generate(&cfg).unwrap();
//! assert_eq!(out.recording.len(), 20_000);
//! ```
//!
//! Ranges (U uniform, LU log-uniform):
//! - profile, each kind with probability 1/5:
//!   trapezoidal (speed LU 0.5–10 RPM, stroke U 5–30 s, dwell U 0–5 s, ramp U 0–min(1 s, stroke/4));
//!   sinusoidal (amplitude U 60–360°, period U 5–60 s);
//!   one-way (mean LU 5–300 RPM, either sign, variation U 0–0.5, modulation period U 1–20 s,
//!   sinusoidal or smooth random);
//!   start-stop (max LU 2–100 RPM, mean segment U 1–10 s);
//!   constant (LU 1–600 RPM, either sign).
//! - spall: position U 0–360°, width U 1–4°, cage start U over one ball spacing.
//! - resonance U 1–6 kHz (capped at fs/3), ζ U 0.01–0.08; a second mode with probability 1/2
//!   (U 150–600 Hz, ζ U 0.03–0.12, relative gain U 0.2–1).
//! - SNR LU 2–30.
//! - slip U 0–0.03, variation U 0–0.8, correlation time U 1–20 s.
//! - load: direction 270° ± U 20° with probability 0.7, else U 0–360°; extent U 0.3–0.8;
//!   exponent 1.5; floor U 0.02–0.15.
//! - entry/exit ratio U 0.4–0.7; jitter σ U 0.05–0.25; speed exponent U 0–1.
//! - angle channel, each form with probability 1/5 (volts at 36 or 72 °/V); offset U 0–360°;
//!   noise U 0–0.2°; wrapped channels quantised to 4096 counts/rev with probability 1/2.
//! - spurious impulses with probability 1/2, rate U 0–1 /s; hum with probability 1/2,
//!   50 or 60 Hz, 1–5 harmonics (below Nyquist), fundamental U 0–1 × noise RMS.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{AngleChannel, MotionProfile, ResonanceMode, SpeedModulation, SynthConfig};

/// Stream of the scenario draw, distinct from the generator's own streams of the same seed.
const SCENARIO_STREAM: u64 = 100;

fn log_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..=hi.ln())).exp()
}

fn either_sign(rng: &mut ChaCha8Rng, v: f64) -> f64 {
    if rng.random_bool(0.5) {
        v
    } else {
        -v
    }
}

/// Draws a random scenario around `base` (see the module docs for what is kept and the ranges).
/// The result's `seed` is `seed`, so the noise differs between scenarios too. The result
/// validates whenever `base` does.
pub fn random_scenario(base: &SynthConfig, seed: u64) -> SynthConfig {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(SCENARIO_STREAM);
    let r = &mut rng;

    let profile = match r.random_range(0..5u8) {
        0 => {
            let stroke_s = r.random_range(5.0..=30.0);
            MotionProfile::Trapezoidal {
                speed_rpm: log_uniform(r, 0.5, 10.0),
                stroke_s,
                dwell_s: r.random_range(0.0..=5.0),
                ramp_s: r.random_range(0.0..=(stroke_s / 4.0).min(1.0)),
            }
        }
        1 => MotionProfile::Sinusoidal {
            amplitude_deg: r.random_range(60.0..=360.0),
            period_s: r.random_range(5.0..=60.0),
        },
        2 => {
            let mean = log_uniform(r, 5.0, 300.0);
            MotionProfile::OneWay {
                mean_rpm: either_sign(r, mean),
                variation: r.random_range(0.0..=0.5),
                modulation_period_s: r.random_range(1.0..=20.0),
                modulation: if r.random_bool(0.5) {
                    SpeedModulation::Sinusoidal
                } else {
                    SpeedModulation::SmoothRandom
                },
            }
        }
        3 => MotionProfile::StartStop {
            max_rpm: log_uniform(r, 2.0, 100.0),
            mean_segment_s: r.random_range(1.0..=10.0),
        },
        _ => {
            let speed = log_uniform(r, 1.0, 600.0);
            MotionProfile::Constant {
                speed_rpm: either_sign(r, speed),
            }
        }
    };

    let fs = base.sample_rate_hz;
    let top_hz = (fs / 3.0).min(6000.0);
    let resonance_hz = if top_hz > 1000.0 {
        r.random_range(1000.0..=top_hz)
    } else {
        top_hz
    };
    let second_mode = if r.random_bool(0.5) {
        Some(ResonanceMode {
            frequency_hz: r.random_range(150.0f64..=600.0).min(top_hz),
            damping_ratio: r.random_range(0.03..=0.12),
            relative_gain: r.random_range(0.2..=1.0),
        })
    } else {
        None
    };

    let load_direction_deg = if r.random_bool(0.7) {
        270.0 + r.random_range(-20.0..=20.0)
    } else {
        r.random_range(0.0..360.0)
    };

    let angle_channel = match r.random_range(0..5u8) {
        0 => AngleChannel::Degrees,
        1 => AngleChannel::Radians,
        2 => AngleChannel::WrappedDegrees,
        3 => AngleChannel::WrappedRadians,
        _ => AngleChannel::Volts {
            deg_per_volt: if r.random_bool(0.5) { 36.0 } else { 72.0 },
        },
    };
    let wrapped = matches!(
        angle_channel,
        AngleChannel::WrappedDegrees | AngleChannel::WrappedRadians
    );
    let angle_quantum_deg = if wrapped && r.random_bool(0.5) {
        360.0 / 4096.0
    } else {
        0.0
    };

    let spurious_impulses_per_s = if r.random_bool(0.5) {
        r.random_range(0.0..=1.0)
    } else {
        0.0
    };
    let hum_hz = if r.random_bool(0.5) { 50.0 } else { 60.0 };
    let max_harmonics = ((fs / 2.0 / hum_hz).ceil() as usize)
        .saturating_sub(1)
        .clamp(1, 5);
    let hum_harmonics = r.random_range(1..=max_harmonics);
    let hum_amplitude = if r.random_bool(0.5) && hum_hz * (hum_harmonics as f64) < fs / 2.0 {
        r.random_range(0.0..=1.0) * base.noise_rms
    } else {
        0.0
    };

    let ball_spacing_deg = 360.0 / f64::from(base.geometry.balls.max(1));
    let max_width = ball_spacing_deg.min(90.0);
    SynthConfig {
        geometry: base.geometry,
        fault: base.fault,
        fault_position_deg: r.random_range(0.0..360.0),
        fault_width_deg: r.random_range(1.0f64..=4.0).min(0.9 * max_width),
        faulty_ball: base.faulty_ball,
        cage_start_deg: r.random_range(0.0..ball_spacing_deg),
        profile,
        duration_s: base.duration_s,
        sample_rate_hz: fs,
        resonance_hz,
        damping_ratio: r.random_range(0.01..=0.08),
        second_mode,
        snr: log_uniform(r, 2.0, 30.0),
        noise_rms: base.noise_rms,
        slip: r.random_range(0.0..=0.03),
        slip_variation: r.random_range(0.0..=0.8),
        slip_correlation_s: r.random_range(1.0..=20.0),
        load_direction_deg,
        load_zone_extent: r.random_range(0.3..=0.8),
        load_exponent: 1.5,
        load_floor: r.random_range(0.02..=0.15),
        entry_to_exit_ratio: r.random_range(0.4..=0.7),
        amplitude_jitter: r.random_range(0.05..=0.25),
        impact_speed_exponent: r.random_range(0.0..=1.0),
        angle_channel,
        angle_offset_deg: r.random_range(0.0..360.0),
        angle_noise_deg: r.random_range(0.0..=0.2),
        angle_quantum_deg,
        spurious_impulses_per_s,
        spurious_peak_ratio: 2.0,
        hum_hz,
        hum_amplitude,
        hum_harmonics,
        seed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bearing::FaultKind;

    fn base() -> SynthConfig {
        SynthConfig {
            fault: Some(FaultKind::Ball),
            faulty_ball: 5,
            duration_s: 0.5,
            sample_rate_hz: 12_000.0,
            noise_rms: 0.3,
            ..SynthConfig::default()
        }
    }

    #[test]
    fn scenarios_validate_keep_the_factors_and_are_reproducible() {
        let b = base();
        let mut kinds = [0usize; 5];
        for seed in 0..400 {
            let cfg = random_scenario(&b, seed);
            cfg.validate()
                .unwrap_or_else(|e| panic!("seed {seed}: {e}: {cfg:?}"));
            assert_eq!(cfg, random_scenario(&b, seed));
            assert_eq!(
                (cfg.geometry, cfg.fault, cfg.faulty_ball, cfg.seed),
                (b.geometry, b.fault, 5, seed)
            );
            assert_eq!(
                (cfg.duration_s, cfg.sample_rate_hz, cfg.noise_rms),
                (0.5, 12_000.0, 0.3)
            );
            assert!(cfg.resonance_hz <= 4000.0);
            kinds[match cfg.profile {
                MotionProfile::Trapezoidal { .. } => 0,
                MotionProfile::Sinusoidal { .. } => 1,
                MotionProfile::OneWay { .. } => 2,
                MotionProfile::StartStop { .. } => 3,
                MotionProfile::Constant { .. } => 4,
            }] += 1;
        }
        // 400 draws of 1/5 each: mean 80, σ 8.
        assert!(kinds.iter().all(|&k| (45..=115).contains(&k)), "{kinds:?}");
        assert_ne!(random_scenario(&b, 1), random_scenario(&b, 2));
    }

    #[test]
    fn low_sample_rates_still_give_valid_scenarios() {
        for fs in [500.0, 2_000.0, 3_500.0] {
            let b = SynthConfig {
                sample_rate_hz: fs,
                resonance_hz: fs / 3.0,
                duration_s: 2.0,
                ..SynthConfig::default()
            };
            for seed in 0..100 {
                random_scenario(&b, seed).validate().unwrap();
            }
        }
    }

    #[test]
    fn a_few_scenarios_generate() {
        for seed in 0..6 {
            let out = super::super::generate(&random_scenario(&base(), seed)).unwrap();
            assert!(out.recording.accel.iter().all(|v| v.is_finite()));
        }
    }
}
