//! The simulator set: cases from the paper's multi-body dynamic model ([`angle_diag::sim`])
//! instead of the phenomenological generator.
//!
//! The synthetic set and the pipeline share their author's idea of what a hit looks like:
//! an impulse response of one or two modes, entry and exit at fixed ratios, a Stribeck load
//! zone. The simulator makes its hits from Hertz contacts, traction, cage pins and the
//! pedestal's and shaft's dynamics, so it checks the pipeline against physics that nobody
//! tuned it on. `--set sim-dev` (seeds from 2 000 000) is for study, `--set sim-heldout`
//! (seeds from 8 000 000) only to measure.
//!
//! # What is drawn (U uniform)
//! - bearing: the paper's (the model's masses, stiffnesses and damping are its Table I);
//! - fault: none with probability 0.2, else outer race, inner race or ball equally likely;
//!   spall width U 0.03–0.08 rad on its surface (the paper's 0.05 inside), 1 mm deep;
//!   position: outer race in the load zone (the bottom ± 40°) with probability 0.7, else
//!   anywhere; inner race anywhere on the shaft; ball: any ball, any spin phase;
//! - motion, each with probability 1/4, strokes of 1.4–3 × the outer-race angle (102°):
//!   trapezoidal oscillation (peak U 2–10 RPM, ramps U 0.05–0.5 s, dwell U 0.5–3 s, two
//!   cycles), sinusoidal oscillation (peak speed U 12–60 °/s, two periods, at most 80 s),
//!   one-way rotation (U 3–30 RPM, either sign, 1.5–3 revolutions, at most 60 s), and the
//!   trapezoid with the torque drive (the speed emerges from a torque source and damping);
//! - sample rate from {20, 25.6, 50} kHz;
//! - SNR (peak of the strongest actual hit over the noise RMS) in the synthetic set's four
//!   levels; the model runs without noise, each hit's peak is read off the clean signal (the
//!   largest |a| from the crossing to 20 ms later or the next crossing), and Gaussian noise is
//!   added;
//! - disturbances, on healthy and faulty cases alike: spurious impulses with probability 1/2
//!   (rate U 0–1 /s, each a copy of the model's response to one spall exit, 20 ms, scaled
//!   to U 0–2 × the strongest actual hit, random sign; on a healthy case the response comes
//!   from the same motion with an outer-race spall), line hum with probability 1/2 (50 or
//!   60 Hz, 1–5 harmonics, fundamental U 0–2 × the noise RMS);
//! - angle channel: the exact shaft angle in degrees, or (p 1/2) the model's potentiometer
//!   (10 V a turn, 1 mV noise) turned back into degrees.
//!
//! The ground truth is the synthetic set's rule ([`super::truth_of`]) on the hits' angles and
//! peaks.
//!
//! # Chattering cases are run again, regularised
//! `sim-heldout` case 8000089 (an inner-race spall, a ±144° sine of 40 s at 20 kHz) holds
//! ball 5 on the spall's step edge just after the first reversal (t = 10.15 s): its contact
//! and its spall window flip at every step of about 10⁻¹² s, a sliding mode of the paper's
//! step edge and linear damping. The solver stops such a run with a chattering error
//! ([`angle_diag::sim::SimError::Chattering`]). A case that chatters is simulated again with
//! the two regularisations that error names ([`SimParams::regularised`]: a ramped edge over
//! 10⁻⁶ of the half-width, Hunt–Crossley damping with χ = 1.5 s/m); its line says
//! `regularised`. Reproduce with
//! `angle-diag simulate --profile sine:143.67469100807708:0.024980420535689676 --duration 11
//! --sample-rate 20000 --params P.toml`, `P.toml` holding the case's `[[faults]]` (inner race
//! at 0.9796367683963921 rad, 0.04791870580925048 rad wide, depth 1e-3 m).

use angle_diag::diagnose::diagnose;
use angle_diag::histogram::BandStatistic;
use angle_diag::sim::params::{Drive, Fault, FaultSite, SimParams};
use angle_diag::sim::profile::SpeedProfile;
use angle_diag::sim::{self, SimError, SimOutput};
use angle_diag::{FaultKind, Recording};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::{settings, truth_of, Draw, Outcome, Truth};

/// Largest characteristic angle of the paper's bearing that a stroke must span, degrees
/// (the outer race's).
const OUTER_DEG: f64 = 102.0;
/// How long after a crossing its hit is read, s.
const HIT_WINDOW_S: f64 = 0.02;
/// The solver's work budget per case: about 30 times what the longest cases need (80 s of
/// motion take about 10⁵ attempts). A case that exhausts it is reported as an error of the
/// set.
const MAX_SOLVER_ATTEMPTS: u64 = 3_000_000;

/// One drawn case of the simulator set.
#[derive(Debug, Clone)]
pub(super) struct SimCase {
    pub params: SimParams,
    pub profile: SpeedProfile,
    pub duration_s: f64,
    pub fault: Option<FaultKind>,
    pub motion: &'static str,
    pub snr: f64,
    pub snr_level: &'static str,
    pub spurious_per_s: f64,
    /// Hum: frequency, Hz; fundamental over the noise RMS; harmonics.
    pub hum: Option<(f64, f64, u32)>,
    pub pot: bool,
    pub seed: u64,
}

/// Draws case `seed` (see the module docs).
pub(super) fn draw(seed: u64) -> SimCase {
    let mut d = Draw(seed.wrapping_mul(0x9FB2_1C65_1E98_DF25) ^ 0x2F5B_3C1D_6E4A_8B07);
    let mut params = SimParams {
        max_solver_attempts: MAX_SOLVER_ATTEMPTS,
        ..SimParams::default()
    };
    let fault = if d.chance(0.2) {
        None
    } else {
        Some(d.pick(&[FaultKind::OuterRace, FaultKind::InnerRace, FaultKind::Ball]))
    };
    if let Some(kind) = fault {
        let site = match kind {
            FaultKind::OuterRace => FaultSite::OuterRace,
            FaultKind::InnerRace => FaultSite::InnerRace,
            FaultKind::Ball => FaultSite::Ball,
        };
        let mut f = Fault::reference(site);
        f.width_rad = d.range(0.03, 0.08);
        let tau = std::f64::consts::TAU;
        match kind {
            FaultKind::OuterRace if d.chance(0.7) => {
                f.position_rad = (-90.0 + d.range(-40.0, 40.0)).to_radians()
            }
            FaultKind::OuterRace | FaultKind::InnerRace => f.position_rad = d.range(0.0, tau),
            FaultKind::Ball => {
                f.ball = (d.next() % params.balls as u64) as usize;
                f.position_rad = d.range(0.0, tau);
            }
        }
        params.faults = vec![f];
    }
    params.sample_rate_hz = d.pick(&[20_000.0, 25_600.0, 50_000.0]);
    let stroke_deg = d.range(1.4, 3.0) * OUTER_DEG;
    let u = d.unit();
    let (motion, profile, duration_s) = if u < 0.5 {
        let peak_rpm = d.range(2.0, 10.0);
        let ramp_s = d.range(0.05, 0.5);
        // A stroke is two ramps (half the peak speed on average) and the hold.
        let hold_s = (stroke_deg / (6.0 * peak_rpm) - ramp_s).max(0.1);
        let dwell_s = d.range(0.5, 3.0);
        let torque = u >= 0.25;
        if torque {
            params.drive = Drive::Torque {
                rotational_damping_n_m_s: 0.05,
            };
        }
        let cycle = 2.0 * (2.0 * ramp_s + hold_s + dwell_s);
        (
            if torque { "torque" } else { "trapezoid" },
            SpeedProfile::Trapezoid {
                peak_rpm,
                ramp_s,
                hold_s,
                dwell_s,
            },
            2.0 * cycle,
        )
    } else if u < 0.75 {
        let amplitude_deg = stroke_deg / 2.0;
        let peak_deg_s = d.range(12.0, 60.0);
        let frequency_hz = peak_deg_s / (std::f64::consts::TAU * amplitude_deg);
        (
            "sine",
            SpeedProfile::Sinusoid {
                amplitude_deg,
                frequency_hz,
            },
            (2.0 / frequency_hz).min(80.0),
        )
    } else {
        let rpm = d.range(3.0, 30.0);
        let revs = d.range(1.5, 3.0);
        let sign = if d.chance(0.5) { 1.0 } else { -1.0 };
        (
            "oneway",
            SpeedProfile::Constant {
                speed_rpm: sign * rpm,
            },
            (revs * 60.0 / rpm).min(60.0),
        )
    };
    let (snr_level, snr) = d.snr();
    let spurious_per_s = if d.chance(0.5) {
        d.range(0.0, 1.0)
    } else {
        0.0
    };
    let hum = if d.chance(0.5) {
        Some((
            d.pick(&[50.0, 60.0]),
            d.range(0.0, 2.0),
            1 + (d.next() % 5) as u32,
        ))
    } else {
        None
    };
    let pot = d.chance(0.5);
    SimCase {
        params,
        profile,
        duration_s,
        fault,
        motion,
        snr,
        snr_level,
        spurious_per_s,
        hum,
        pot,
        seed,
    }
}

/// Each crossing's hit: (shaft angle, peak |a| of the clean signal from the crossing to
/// [`HIT_WINDOW_S`] later or the next crossing).
fn hits(out: &SimOutput) -> Vec<(f64, f64)> {
    let a = &out.recording.accel;
    let fs = out.recording.sample_rate_hz;
    let index = |t: f64| ((t * fs).round().max(0.0) as usize).min(a.len());
    out.impacts
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let start = index(h.time_s);
            let mut end = index(h.time_s + HIT_WINDOW_S);
            if let Some(next) = out.impacts.get(i + 1) {
                end = end.min(index(next.time_s).max(start + 1));
            }
            let peak = a[start..end.min(a.len())]
                .iter()
                .fold(0.0f64, |m, x| m.max(x.abs()));
            (h.shaft_angle_deg, peak)
        })
        .collect()
}

/// The model's response to one spall exit under this case's motion, [`HIT_WINDOW_S`] long:
/// the kernel of the spurious impulses. From the case's own clean signal when it has an
/// exit with a hit, else from the same motion with the reference outer-race spall.
fn impulse_kernel(case: &SimCase, out: &SimOutput) -> Result<Vec<f64>, String> {
    let strongest_exit = |o: &SimOutput| -> Option<Vec<f64>> {
        let fs = o.recording.sample_rate_hz;
        let n = (HIT_WINDOW_S * fs).round() as usize;
        let a = &o.recording.accel;
        o.impacts
            .iter()
            .filter(|h| h.edge == sim::Edge::Exit && h.load_n > 0.0)
            .filter_map(|h| {
                let start = (h.time_s * fs).round() as usize;
                a.get(start..start + n).map(|w| w.to_vec())
            })
            .max_by(|x, y| peak(x).total_cmp(&peak(y)))
            .filter(|w| peak(w) > 0.0)
    };
    if let Some(k) = strongest_exit(out) {
        return Ok(k);
    }
    let mut params = case.params.clone();
    params.faults = vec![Fault::reference(FaultSite::OuterRace)];
    let (reference, _) = simulate(&params, case).map_err(|e| format!("simulator (kernel): {e}"))?;
    strongest_exit(&reference).ok_or_else(|| "no loaded exit to copy a kernel from".into())
}

fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Simulates `params` over the case's motion; a run that chatters is run again regularised
/// (see the module docs), and the flag says so.
fn simulate(params: &SimParams, case: &SimCase) -> Result<(SimOutput, bool), SimError> {
    match sim::simulate(params, &case.profile, case.duration_s, |_| {}) {
        Err(SimError::Chattering { .. }) => sim::simulate(
            &params.regularised(),
            &case.profile,
            case.duration_s,
            |_| {},
        )
        .map(|o| (o, true)),
        other => other.map(|o| (o, false)),
    }
}

/// A simulated case, ready to diagnose.
pub(super) struct Rendered {
    /// With noise and disturbances.
    pub recording: Recording,
    /// Every crossing's hit: (shaft angle, degrees; peak of the clean signal).
    pub hits: Vec<(f64, f64)>,
    /// Spurious impulses added.
    pub spurious: usize,
    /// Whether the run chattered and was simulated again regularised.
    pub regularised: bool,
}

/// Simulates the case and adds noise and disturbances.
pub(super) fn render(case: &SimCase) -> Result<Rendered, String> {
    let (out, regularised) = simulate(&case.params, case).map_err(|e| format!("simulator: {e}"))?;
    let hits = hits(&out);
    let strongest = hits.iter().map(|h| h.1).fold(0.0, f64::max);
    let kernel = impulse_kernel(case, &out)?;
    // A healthy record has no hit to scale by: its noise is set against the kernel's peak,
    // as if a hit of the drawn SNR had happened.
    let reference_peak = if strongest > 0.0 {
        strongest
    } else {
        peak(&kernel)
    };
    let noise_rms = reference_peak / case.snr;
    let fs = out.recording.sample_rate_hz;
    let mut rng = ChaCha8Rng::seed_from_u64(case.seed ^ 0x51A7_E0F0);
    let mut accel = out.recording.accel.clone();
    let n = accel.len();
    let mut spurious = 0;
    if case.spurious_per_s > 0.0 {
        let kp = peak(&kernel);
        let mut t = 0.0;
        loop {
            let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
            t += -u.ln() / case.spurious_per_s;
            let start = (t * fs).round() as usize;
            if start >= n {
                break;
            }
            let size: f64 = rng.random_range(0.0..=2.0);
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let scale = sign * size * reference_peak / kp;
            for (a, k) in accel[start..].iter_mut().zip(&kernel) {
                *a += scale * k;
            }
            spurious += 1;
        }
    }
    let phases: Vec<f64> = (0..5)
        .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
        .collect();
    for (i, a) in accel.iter_mut().enumerate() {
        let t = i as f64 / fs;
        let e: f64 = StandardNormal.sample(&mut rng);
        *a += noise_rms * e;
        if let Some((hz, amp, harmonics)) = case.hum {
            for k in 1..=harmonics {
                let kf = f64::from(k);
                *a += amp * noise_rms / kf
                    * (std::f64::consts::TAU * kf * hz * t + phases[k as usize - 1]).sin();
            }
        }
    }
    let angle = if case.pot {
        let (gain, offset) = (case.params.pot_gain_v_per_deg, case.params.pot_offset_v);
        out.channels
            .pot_v
            .iter()
            .map(|v| (v - offset) / gain)
            .collect()
    } else {
        out.recording.shaft_angle_deg.clone()
    };
    let rec = Recording {
        sample_rate_hz: fs,
        time_s: out.recording.time_s.clone(),
        accel,
        shaft_angle_deg: angle,
    };
    Ok(Rendered {
        recording: rec,
        hits,
        spurious,
        regularised,
    })
}

/// Runs case `seed`: draw, simulate, diagnose.
pub(super) fn run(seed: u64, statistic: BandStatistic) -> Outcome {
    let case = draw(seed);
    let geometry = case
        .params
        .geometry()
        .expect("the paper's bearing is valid");
    let rendered = render(&case);
    let (truth, verdict, spurious, regularised) = match &rendered {
        Ok(Rendered {
            recording: rec,
            hits,
            spurious,
            regularised,
        }) => {
            let t = truth_of(hits, case.fault, &geometry);
            let v = diagnose(rec, &settings(geometry, statistic))
                .map(|d| d.verdict)
                .map_err(|e| e.to_string());
            (t, v, *spurious, *regularised)
        }
        Err(e) => (Truth::Unknown, Err(e.clone()), 0, false),
    };
    let line = format!(
        "seed {seed:>7} {:<9} {} snr {:>5.2} fs {:>5.0} {:.1} s spur {spurious} hum {}{} truth {:<12} verdict {:?}",
        case.motion,
        if case.pot { "pot" } else { "deg" },
        case.snr,
        case.params.sample_rate_hz,
        case.duration_s,
        case.hum.map_or("-".to_string(), |h| format!("{:.1}", h.1)),
        if regularised { " regularised" } else { "" },
        truth.label(),
        verdict
    );
    Outcome {
        truth,
        fault: case.fault,
        verdict,
        motion: case.motion,
        snr_level: case.snr_level,
        line,
        index_row: String::new(),
    }
}
