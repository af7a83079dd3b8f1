//! The paper's multi-body dynamic bearing simulator (sections III–V), with the resolutions of
//! SIMULATOR-NOTES.
//!
//! The model ([`model`]) has the shaft with the inner race (x, y, and the angle when
//! torque-driven), the pedestal with the outer race (x, y), the cage (x, y, θ) and N balls
//! (x, y, spin). Contacts are Hertzian with damping and traction ([`contact`]), spalls sit on the
//! races or a ball ([`faults`]), the shaft follows a speed profile ([`profile`]), and the
//! equations are integrated by an adaptive RODAS4 with an exact Jacobian ([`integrator`]).
//!
//! [`simulate`] runs a scenario and returns a [`SimOutput`]: the
//! [`crate::Recording`] that the diagnosis reads (time, pedestal y acceleration,
//! shaft angle), the other channels, the ground-truth list of spall crossings, and the solver's
//! work counters. The simulator does not depend on the diagnosis modules.
//!
//! Conventions: SI units, +y up, angles counter-clockwise from +x, the bottom of the bearing at
//! −90°. Sample k is at time k / sample_rate_hz, k = 0 … ⌊duration · rate⌋ − 1 (plus one at
//! the end when it falls exactly on the grid).
//!
//! Dependencies: `nalgebra` for the Jacobian storage, the reference LU in tests and the
//! eigenvalues of the linearised model; `toml` to read parameter files through `serde`. The
//! stage solves are hand-written ([`linsolve`]) because they exploit the model's structure.
//!
//! # Performance (`cargo bench --bench sim`, medians of 5 runs, release build)
//!
//! Measured in one run on the shared 2-core machine at a load average of 8–11 (the bench
//! prints the thread's CPU time beside the wall time):
//!
//! - Paper scenario, 116 s, 50 kHz output, outer spall: 2.29 s of wall time (1.53 s CPU;
//!   target ≤ 2.5 s); 27 980 steps, 5 349 rejected, 159 event rejections, 195 420 right-hand
//!   sides, 27 980 Jacobians.
//! - 600 RPM, outer spall, 50 kHz, 1 s: 1.03 simulated seconds per wall second (1.35 per CPU
//!   second; target ≥ 1.0); 46 871 steps, 13 385 rejected, 922 event rejections, 352 761
//!   right-hand sides, 46 871 Jacobians.
//!
//! Events (contact open/close, spall edges) are located on the dense output, one rejection
//! each; the stage systems are solved through the arrowhead structure with fixed-size blocks.
//! The remaining step count at 600 RPM comes from the unloaded balls rattling against the
//! inner race (about 170 contact changes per ball per second) and from the clamp P ≥ 0 of
//! separating damped contacts, which is continuous and not tracked (tracking it doubled the
//! rejections: the contact slides along the clamp).
//!
//! ```
//! use angle_diag::sim::{simulate, params::SimParams, profile::SpeedProfile};
//! let p = SimParams { sample_rate_hz: 10_000.0, ..SimParams::default() };
//! let out = simulate(&p, &SpeedProfile::Constant { speed_rpm: 60.0 }, 0.002, |_| {}).unwrap();
//! assert_eq!(out.recording.len(), 20);
//! assert!(out.recording.accel.iter().all(|a| a.is_finite()));
//! ```

pub mod contact;
pub mod faults;
pub mod integrator;
pub mod linsolve;
pub mod model;
pub mod params;
pub mod profile;

use std::ops::ControlFlow;

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use thiserror::Error;

use crate::error::GeometryError;
use crate::recording::Recording;
use faults::Race;
use integrator::{Rodas4, Rodas4Options, SolverError, SolverStats};
use model::BearingModel;
use params::{FaultSite, SimParams};
use profile::SpeedProfile;

/// Everything that can go wrong in the simulator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A parameter that must be positive is not.
    #[error("{name} must be a positive finite number, got {value}")]
    NotPositive {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// A parameter that must not be negative is.
    #[error("{name} must be zero or positive and finite, got {value}")]
    Negative {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// Any other invalid setting.
    #[error("invalid setting {name} = {value}: expected {expected}")]
    Setting {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: String,
        /// What is expected.
        expected: &'static str,
    },
    /// Ball diameter not below the pitch diameter.
    #[error("ball diameter {ball_diameter_m} m must be smaller than the pitch diameter {pitch_diameter_m} m")]
    BallTooLarge {
        /// 2 r_b, m.
        ball_diameter_m: f64,
        /// D, m.
        pitch_diameter_m: f64,
    },
    /// Output sample rate too low.
    #[error("sample rate {sample_rate_hz} Hz is too low; at least {min_hz} Hz is needed to resolve the bearing's ringing")]
    SampleRateTooLow {
        /// Value given, Hz.
        sample_rate_hz: f64,
        /// Minimum, Hz.
        min_hz: f64,
    },
    /// Spall width out of range.
    #[error("fault {index}: width must lie in (0, 1) rad, got {width_rad}")]
    FaultWidth {
        /// Index in the fault list.
        index: usize,
        /// Value given, rad.
        width_rad: f64,
    },
    /// Spall depth not positive.
    #[error("fault {index}: depth must be a positive number of metres, got {depth_m}")]
    FaultDepth {
        /// Index in the fault list.
        index: usize,
        /// Value given, m.
        depth_m: f64,
    },
    /// A ball fault on a ball that does not exist.
    #[error("fault {index}: ball {ball} does not exist; the bearing has {balls} balls (0-based)")]
    FaultBall {
        /// Index in the fault list.
        index: usize,
        /// Ball asked for.
        ball: usize,
        /// Number of balls.
        balls: usize,
    },
    /// An invalid speed profile.
    #[error("speed profile: {0}")]
    Profile(String),
    /// Invalid geometry.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// No static equilibrium found.
    #[error("no static equilibrium: {reason} (residual {residual_n:e} N)")]
    Equilibrium {
        /// Remaining force imbalance, N.
        residual_n: f64,
        /// Why.
        reason: &'static str,
    },
    /// The output sink asked to stop (for example, it could not write).
    #[error("the output sink stopped the run at t = {time_s} s")]
    Stopped {
        /// Simulated time reached, s.
        time_s: f64,
    },
    /// The contacts chatter: a sliding mode on a discontinuity of the model (the solver's
    /// [`SolverError::Chattering`], with its switching functions named).
    #[error(
        "the solver stopped at t = {time_s} s: {watched} switch back and forth at every step \
         (a sliding mode at a step spall edge or at a contact closing under linear damping, \
         which the model cannot be integrated through); a ramped spall edge \
         (spall_edge = {{ shape = \"ramp\", fraction = 1e-6 }}) and Hunt–Crossley damping \
         (contact_damping_law = {{ law = \"hunt_crossley\", chi_s_per_m = 1.5 }}) remove \
         those discontinuities (both: SimParams::regularised); state at the last accepted \
         step: {state}"
    )]
    Chattering {
        /// Time of the last accepted step, s.
        time_s: f64,
        /// The chattering switching functions, in words (see [`BearingModel::event_name`]).
        watched: String,
        /// A summary of the state at the last accepted step.
        state: String,
    },
    /// The solver could not go on. Its error is part of this message, not a separate source,
    /// so a printed error chain says it once.
    #[error("the solver stopped: {solver}; state at the last accepted step: {state}")]
    Solver {
        /// The solver's error (it carries the time).
        solver: SolverError,
        /// A summary of the state at the last accepted step.
        state: String,
    },
}

pub use crate::recording::Edge;

/// One ground-truth spall crossing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Impact {
    /// Time, s (linear interpolation inside the accepted step).
    pub time_s: f64,
    /// Shaft angle at that time, degrees (unwrapped, starting at 0).
    pub shaft_angle_deg: f64,
    /// Ball index (0-based).
    pub ball: usize,
    /// Which contact met the spall.
    pub race: Race,
    /// Which surface carries the spall.
    pub site: FaultSite,
    /// Index of the fault in `SimParams::faults`.
    pub fault: usize,
    /// Entry or exit.
    pub edge: Edge,
    /// Hertz load the contact carried outside the spall at that moment, N (0: unloaded, the
    /// crossing makes no impact).
    pub load_n: f64,
}

/// All output channels, sample for sample with the recording.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SimChannels {
    /// Pedestal x acceleration with measurement noise, m/s².
    pub pedestal_accel_x_m_s2: Vec<f64>,
    /// Pedestal y acceleration with measurement noise, m/s² (the recording's signal).
    pub pedestal_accel_y_m_s2: Vec<f64>,
    /// Force of the balls on the outer race, x, N.
    pub bearing_force_x_n: Vec<f64>,
    /// Force of the balls on the outer race, y, N.
    pub bearing_force_y_n: Vec<f64>,
    /// Force into the ground, x, N.
    pub ground_force_x_n: Vec<f64>,
    /// Force into the ground, y, N.
    pub ground_force_y_n: Vec<f64>,
    /// Potentiometer voltage with its own noise, V.
    pub pot_v: Vec<f64>,
    /// Shaft speed, rad/s.
    pub shaft_speed_rad_s: Vec<f64>,
    /// Cage angle, degrees.
    pub cage_angle_deg: Vec<f64>,
}

/// The result of [`simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimOutput {
    /// Time, pedestal y acceleration (m/s², with noise) and shaft angle (degrees).
    pub recording: Recording,
    /// Every channel.
    pub channels: SimChannels,
    /// Spall crossings in time order.
    pub impacts: Vec<Impact>,
    /// Solver work counters.
    pub stats: SolverStats,
}

/// One output sample with every channel (the row of [`SimChannels`] at one time).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Sample {
    /// Time, s (sample k is at k / sample_rate_hz).
    pub time_s: f64,
    /// Pedestal x acceleration with measurement noise, m/s².
    pub accel_x_m_s2: f64,
    /// Pedestal y acceleration with measurement noise, m/s² (the recording's signal).
    pub accel_y_m_s2: f64,
    /// Force of the balls on the outer race (x, y), N.
    pub bearing_force_n: [f64; 2],
    /// Force into the ground (x, y), N.
    pub ground_force_n: [f64; 2],
    /// Shaft angle, degrees (unwrapped, starting at 0).
    pub shaft_angle_deg: f64,
    /// Potentiometer voltage with its own noise, V.
    pub pot_v: f64,
    /// Shaft speed, rad/s.
    pub shaft_speed_rad_s: f64,
    /// Cage angle, degrees.
    pub cage_angle_deg: f64,
}

/// Receives a run's output while the integrator produces it, so that a long run needs no
/// memory for its output ([`simulate_into`]). The simulator itself does no I/O: a sink that
/// writes files lives in the caller.
pub trait SimSink {
    /// One sample, in time order; every value is finite. `Break` stops the run.
    fn sample(&mut self, sample: &Sample) -> ControlFlow<()>;
    /// One ground-truth spall crossing, in time order. A crossing is passed on once no later
    /// one can cancel it (1 µs after it), so it may arrive after samples later than itself.
    /// `Break` stops the run.
    fn impact(&mut self, impact: &Impact) -> ControlFlow<()>;
}

/// What [`simulate_into`] returns: counts and the solver's work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SimSummary {
    /// Samples passed to the sink.
    pub samples: usize,
    /// Spall crossings passed to the sink.
    pub impacts: usize,
    /// Solver work counters.
    pub stats: SolverStats,
}

/// The sink behind [`simulate`]: collects everything in memory.
#[derive(Debug, Default)]
struct Collector {
    time_s: Vec<f64>,
    angle_deg: Vec<f64>,
    channels: SimChannels,
    impacts: Vec<Impact>,
}

impl SimSink for Collector {
    fn sample(&mut self, s: &Sample) -> ControlFlow<()> {
        let ch = &mut self.channels;
        self.time_s.push(s.time_s);
        self.angle_deg.push(s.shaft_angle_deg);
        ch.pedestal_accel_x_m_s2.push(s.accel_x_m_s2);
        ch.pedestal_accel_y_m_s2.push(s.accel_y_m_s2);
        ch.bearing_force_x_n.push(s.bearing_force_n[0]);
        ch.bearing_force_y_n.push(s.bearing_force_n[1]);
        ch.ground_force_x_n.push(s.ground_force_n[0]);
        ch.ground_force_y_n.push(s.ground_force_n[1]);
        ch.pot_v.push(s.pot_v);
        ch.shaft_speed_rad_s.push(s.shaft_speed_rad_s);
        ch.cage_angle_deg.push(s.cage_angle_deg);
        ControlFlow::Continue(())
    }

    fn impact(&mut self, i: &Impact) -> ControlFlow<()> {
        self.impacts.push(*i);
        ControlFlow::Continue(())
    }
}

/// Runs the model with `params` under `profile` for `duration_s` seconds, calling
/// `progress(fraction)` now and then (fraction of the simulated time done), and returns the
/// whole output in memory. For long runs prefer [`simulate_into`].
pub fn simulate(
    params: &SimParams,
    profile: &SpeedProfile,
    duration_s: f64,
    progress: impl FnMut(f64),
) -> Result<SimOutput, SimError> {
    let mut c = Collector::default();
    let n = ((duration_s * params.sample_rate_hz) + 1e-9).floor();
    if n.is_finite() && n > 0.0 && n < 1e9 {
        let n = n as usize;
        c.time_s.reserve(n);
        c.angle_deg.reserve(n);
        let ch = &mut c.channels;
        for v in [
            &mut ch.pedestal_accel_x_m_s2,
            &mut ch.pedestal_accel_y_m_s2,
            &mut ch.bearing_force_x_n,
            &mut ch.bearing_force_y_n,
            &mut ch.ground_force_x_n,
            &mut ch.ground_force_y_n,
            &mut ch.pot_v,
            &mut ch.shaft_speed_rad_s,
            &mut ch.cage_angle_deg,
        ] {
            v.reserve(n);
        }
    }
    let summary = simulate_into(params, profile, duration_s, &mut c, progress)?;
    let recording = Recording {
        sample_rate_hz: params.sample_rate_hz,
        time_s: c.time_s,
        accel: c.channels.pedestal_accel_y_m_s2.clone(),
        shaft_angle_deg: c.angle_deg,
    };
    Ok(SimOutput {
        recording,
        channels: c.channels,
        impacts: c.impacts,
        stats: summary.stats,
    })
}

/// Runs the model like [`simulate`], passing each sample and spall crossing to `sink` as
/// soon as the integrator has produced it; memory use does not grow with the duration.
///
/// A sample that is not finite is never passed on: the run stops with
/// [`SimError::Solver`] (holding [`SolverError::NonFinite`]) at its time. When the sink breaks,
/// the run stops with [`SimError::Stopped`].
pub fn simulate_into(
    params: &SimParams,
    profile: &SpeedProfile,
    duration_s: f64,
    sink: &mut impl SimSink,
    mut progress: impl FnMut(f64),
) -> Result<SimSummary, SimError> {
    let planned = profile.plan(duration_s)?;
    let breakpoints = planned.breakpoints();
    let model = BearingModel::new(params, planned)?;
    let nq = model.positions();
    let mut atol = vec![0.0; 2 * nq];
    for i in 0..nq {
        let angle = i == model::TC
            || (i >= 7 && i < 7 + 3 * model.balls() && (i - 7) % 3 == 2)
            || i >= 7 + 3 * model.balls();
        atol[i] = if angle {
            params.atol_angle_rad
        } else {
            params.atol_position_m
        };
        atol[nq + i] = if angle {
            params.atol_spin_rad_s
        } else {
            params.atol_velocity_m_s
        };
    }
    let opts = Rodas4Options {
        rtol: params.rtol,
        atol,
        initial_step_s: 1e-6,
        max_step_s: params.max_step_s,
        event_step_s: params.event_step_s,
        max_attempts: params.max_solver_attempts,
        ..Rodas4Options::default()
    };
    let mut solver = Rodas4::new(opts, 2 * nq).map_err(|solver| SimError::Solver {
        solver,
        state: String::new(),
    })?;

    let rate = params.sample_rate_hz;
    let n_samples = ((duration_s * rate) + 1e-9).floor() as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(params.seed);
    let accel_noise = Normal::new(0.0, params.noise_rms_m_s2).map_err(|_| SimError::Negative {
        name: "noise_rms_m_s2",
        value: params.noise_rms_m_s2,
    })?;
    let pot_noise = Normal::new(0.0, params.pot_noise_rms_v).map_err(|_| SimError::Negative {
        name: "pot_noise_rms_v",
        value: params.pot_noise_rms_v,
    })?;
    let mut y = model.initial_state();
    let mut scratch = vec![0.0; 2 * nq];
    let mut next = 0usize;
    let n_contact_events = 2 * model.balls();
    let mut steps_seen = 0u64;
    let mut plan: Vec<(usize, f64)> = Vec::with_capacity(model.balls());
    // Why the run stopped early, if it did.
    enum Stop {
        Sink(f64),
        NonFinite(f64),
    }
    let mut stop: Option<Stop> = None;
    let mut summary = SimSummary::default();
    let emit = |t: f64,
                state: &[f64],
                plan: Option<&[(usize, f64)]>,
                rng: &mut rand_chacha::ChaCha8Rng,
                sink: &mut dyn SimSink|
     -> Option<Stop> {
        let c = match plan {
            Some(p) => model.channels_planned(t, state, p),
            None => model.channels(t, state),
        };
        // Draw only when there is noise, so a noise-free run costs no random numbers.
        let (nx, ny) = if params.noise_rms_m_s2 > 0.0 {
            (accel_noise.sample(rng), accel_noise.sample(rng))
        } else {
            (0.0, 0.0)
        };
        let np = if params.pot_noise_rms_v > 0.0 {
            pot_noise.sample(rng)
        } else {
            0.0
        };
        let deg = c.shaft_angle_rad.to_degrees();
        let s = Sample {
            time_s: t,
            accel_x_m_s2: c.pedestal_accel_m_s2[0] + nx,
            accel_y_m_s2: c.pedestal_accel_m_s2[1] + ny,
            bearing_force_n: c.bearing_force_n,
            ground_force_n: c.ground_force_n,
            shaft_angle_deg: deg,
            pot_v: params.pot_offset_v + params.pot_gain_v_per_deg * deg + np,
            shaft_speed_rad_s: c.shaft_speed_rad_s,
            cage_angle_deg: c.cage_angle_rad.to_degrees(),
        };
        let finite = [
            s.accel_x_m_s2,
            s.accel_y_m_s2,
            s.bearing_force_n[0],
            s.bearing_force_n[1],
            s.ground_force_n[0],
            s.ground_force_n[1],
            s.shaft_angle_deg,
            s.pot_v,
            s.shaft_speed_rad_s,
            s.cage_angle_deg,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !finite {
            return Some(Stop::NonFinite(t));
        }
        sink.sample(&s).is_break().then_some(Stop::Sink(t))
    };
    // Crossings wait here until no later crossing can cancel them (see below).
    let mut pending: Vec<Impact> = Vec::new();
    let result = {
        if n_samples > 0 {
            stop = emit(0.0, &y, None, &mut rng, sink);
            next = 1;
            summary.samples = usize::from(stop.is_none());
        }
        if stop.is_some() {
            Ok(SolverStats::default())
        } else {
            solver.solve_controlled(&model, 0.0, &mut y, duration_s, &breakpoints, |seg| {
                let mut planned = false;
                if next < n_samples && (next as f64 / rate) <= seg.t1 {
                    planned = model.output_plan(seg.g0, seg.g1, &mut plan);
                }
                while next < n_samples {
                    let t = next as f64 / rate;
                    if t > seg.t1 {
                        break;
                    }
                    seg.interpolate(t, &mut scratch);
                    let p = if planned { Some(plan.as_slice()) } else { None };
                    if let Some(s) = emit(t, &scratch, p, &mut rng, sink) {
                        stop = Some(s);
                        return ControlFlow::Break(());
                    }
                    summary.samples += 1;
                    next += 1;
                }
                for (k, w) in model.window_events().iter().enumerate() {
                    let (a, b) = (seg.g0[n_contact_events + k], seg.g1[n_contact_events + k]);
                    if (a > 0.0) != (b > 0.0) {
                        // The integrator ends a step within event_step_s after a change of the
                        // active set (or takes a step no longer than that), so the crossing lies
                        // in [max(t0, t1 − event_step_s), t1]: take the middle.
                        let lo = seg.t0.max(seg.t1 - params.event_step_s);
                        let t = 0.5 * (lo + seg.t1);
                        seg.interpolate(t, &mut scratch);
                        let (theta, _) = model.shaft_motion(t, &scratch);
                        let edge = if b > 0.0 { Edge::Entry } else { Edge::Exit };
                        // A contact sitting on a spall edge can flip across it and back within
                        // nanoseconds (rounding in the window function while the ball climbs
                        // out). Such a pair is not a new impact: cancel it against the previous
                        // crossing of the same contact and spall if that came less than 1 µs
                        // earlier with the opposite edge.
                        if let Some(pos) = pending.iter().rposition(|i: &Impact| {
                            i.ball == w.ball && i.fault == w.fault && i.race == w.race
                        }) {
                            let prev = pending[pos];
                            if prev.edge != edge && t - prev.time_s < 1e-6 {
                                pending.remove(pos);
                                continue;
                            }
                        }
                        pending.push(Impact {
                            time_s: t,
                            shaft_angle_deg: theta.to_degrees(),
                            ball: w.ball,
                            race: w.race,
                            site: params.faults[w.fault].kind,
                            fault: w.fault,
                            edge,
                            load_n: model.unfaulted_load_n(seg.y0, w.ball, w.race),
                        });
                    }
                }
                // Pass on the crossings that nothing can cancel any more.
                let ripe = pending
                    .iter()
                    .take_while(|i| seg.t1 - i.time_s >= 1e-6)
                    .count();
                for i in pending.drain(..ripe) {
                    if sink.impact(&i).is_break() {
                        stop = Some(Stop::Sink(seg.t1));
                        return ControlFlow::Break(());
                    }
                    summary.impacts += 1;
                }
                steps_seen += 1;
                if steps_seen % 2000 == 0 {
                    progress(seg.t1 / duration_s);
                }
                ControlFlow::Continue(())
            })
        }
    };
    match (result, stop) {
        (_, Some(Stop::Sink(time_s))) => return Err(SimError::Stopped { time_s }),
        (_, Some(Stop::NonFinite(time_s))) => {
            return Err(SimError::Solver {
                solver: SolverError::NonFinite { time_s, index: 0 },
                state: state_summary(&model, &y),
            })
        }
        (
            Err(SolverError::Chattering {
                time_s, ref events, ..
            }),
            None,
        ) => {
            let names: Vec<String> = events
                .iter()
                .map(|&i| model.event_name(i).unwrap_or_else(|| format!("event {i}")))
                .collect();
            return Err(SimError::Chattering {
                time_s,
                watched: names.join(" and "),
                state: state_summary(&model, &y),
            });
        }
        (Err(solver), None) => {
            return Err(SimError::Solver {
                solver,
                state: state_summary(&model, &y),
            })
        }
        (Ok(stats), None) => summary.stats = stats,
    }
    for i in pending {
        if sink.impact(&i).is_break() {
            return Err(SimError::Stopped { time_s: duration_s });
        }
        summary.impacts += 1;
    }
    progress(1.0);
    Ok(summary)
}

fn state_summary(model: &BearingModel, y: &[f64]) -> String {
    let nq = model.positions();
    format!(
        "shaft ({:.4e}, {:.4e}) m, pedestal ({:.4e}, {:.4e}) m, cage ({:.4e}, {:.4e}) m at {:.4} rad, \
         cage speed {:.4e} rad/s, pedestal velocity ({:.4e}, {:.4e}) m/s",
        y[model::XS],
        y[model::YS],
        y[model::XP],
        y[model::YP],
        y[model::XC],
        y[model::YC],
        y[model::TC],
        y[nq + model::TC],
        y[nq + model::XP],
        y[nq + model::YP],
    )
}
