//! The multi-body bearing model: state vector, forces, exact Jacobian, switching functions,
//! static equilibrium and output channels.
//!
//! # Bodies and state
//!
//! Positions q (31 for N = 8, plus the shaft angle when torque-driven):
//!
//! | index | meaning |
//! |---|---|
//! | 0, 1 | shaft (inner race) centre x, y |
//! | 2, 3 | pedestal (outer race) centre x, y |
//! | 4, 5, 6 | cage centre x, y and angle |
//! | 7 + 3j, 8 + 3j, 9 + 3j | ball j centre x, y and spin angle |
//! | 7 + 3N | shaft angle (torque drive only) |
//!
//! The state is y = (q, q̇); the equations are q̈ = M⁻¹ F(t, q, q̇) with a diagonal mass matrix
//! (masses and the inertias of SIMULATOR-NOTES item 10). In the velocity drive the shaft angle
//! and speed are functions of time given by the profile.
//!
//! # Forces (paper sections III–IV, with the notes' resolutions)
//!
//! - Ball–race contacts: [`crate::sim::contact`] (Hertz, damping, clamp, traction).
//! - Cage pins: an isotropic spring-damper (K_joint, R_joint) between ball j's centre and its pin
//!   point O_c + (D/2) e(θ_c + 2πj/N) (notes item 11). The cage touches nothing else.
//! - Supports: shaft K_s, R_s towards its anchor; pedestal K_p, R_p towards the origin.
//! - Gravity −m g ŷ on every body, and the reading of notes item 6: by default the shaft anchor
//!   sits where the shaft rests in static equilibrium, so the anchor carries no static load and
//!   the shaft weight goes through the balls (load zone at the bottom).
//! - Torque drive: J_s θ̈_s = c ω_profile(t) − c θ̇_s + Σ race torques.
//!
//! # Jacobian
//!
//! J = [[0, I], [M⁻¹ ∂F/∂q, M⁻¹ ∂F/∂q̇]], assembled from the contacts' analytic local
//! Jacobians and the linear terms; ∂f/∂t comes from the profile's acceleration. A test checks
//! it against central differences of the right-hand side.
//!
//! # Switching functions
//!
//! Per ball: the two contact deflections δ_i, δ_o (spall included), then one window function per
//! fault and contact it can meet (see [`crate::sim::faults`]). Their sign pattern is the active
//! set; the integrator never takes a long step across a change of it. The clamp P ≥ 0 of a
//! separating, damped contact is not an event: it is continuous in the force, and tracking it
//! (tried) doubled the rejected steps at 600 RPM.
//!
//! ```
//! use angle_diag::sim::{model::BearingModel, params::SimParams, profile::SpeedProfile};
//! let p = SimParams::default();
//! let m = BearingModel::new(&p, SpeedProfile::Constant { speed_rpm: 0.0 }.plan(1.0).unwrap()).unwrap();
//! let eq = m.static_state();
//! let loads = m.ball_loads_n(0.0, &eq);
//! let max = loads.iter().map(|l| l[0]).fold(0.0, f64::max);
//! assert!((max - 32.96).abs() < 0.5);
//! ```

#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use crate::sim::contact::{col, ContactGeometry, ContactLaw, ContactOutput, LocalJacobian};
use crate::sim::faults::{ball_spall_limit_m, race_spall_limit_m, window_dot, Race};
use crate::sim::integrator::OdeProblem;
use crate::sim::params::{DepthMode, Drive, FaultSite, GravityReading, SimParams, SpallEdge};
use crate::sim::profile::PlannedProfile;
use crate::sim::SimError;

/// Shaft x index.
pub const XS: usize = 0;
/// Shaft y index.
pub const YS: usize = 1;
/// Pedestal x index.
pub const XP: usize = 2;
/// Pedestal y index.
pub const YP: usize = 3;
/// Cage x index.
pub const XC: usize = 4;
/// Cage y index.
pub const YC: usize = 5;
/// Cage angle index.
pub const TC: usize = 6;

/// Index of ball j's x coordinate (y is +1, spin angle +2).
pub fn ball_index(j: usize) -> usize {
    7 + 3 * j
}

/// Receives ∂F_i/∂q_j (`velocity` false) or ∂F_i/∂q̇_j (true) contributions: (i, j, value,
/// velocity).
/// Generic rather than `dyn`, so that each use is inlined and the right-hand side (no sink)
/// compiles without the Jacobian code.
trait JacobianSink: FnMut(usize, usize, f64, bool) {}
impl<F: FnMut(usize, usize, f64, bool)> JacobianSink for F {}

/// The sink type of a call without a Jacobian.
type NoJacobian = fn(usize, usize, f64, bool);

/// A fault prepared for evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PreparedFault {
    site: FaultSite,
    centre_rad: f64,
    width_rad: f64,
    /// cos(width / 2), for the trigonometry-free window test.
    cos_half_width: f64,
    /// Unit vector of the centre angle.
    centre_unit: [f64; 2],
    /// Smooth edges: the window value over which the depth ramps up (None: step).
    ramp_window: Option<f64>,
    /// Effective depth at the inner and at the outer contact, m.
    depth_inner_m: f64,
    depth_outer_m: f64,
    ball: usize,
}

/// What a window switching function watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowEvent {
    /// Index into `SimParams::faults`.
    pub fault: usize,
    /// Ball index.
    pub ball: usize,
    /// Which contact.
    pub race: Race,
}

/// The planned model: parameters, derived constants and the profile.
#[derive(Debug, Clone)]
pub struct BearingModel {
    n_balls: usize,
    nq: usize,
    torque_drive: Option<f64>,
    mass: Vec<f64>,
    law: ContactLaw,
    r_i: f64,
    r_o: f64,
    r_b: f64,
    r_cage: f64,
    k_pin: f64,
    c_pin: f64,
    k_s: f64,
    c_s: f64,
    k_p: f64,
    c_p: f64,
    g: f64,
    m_s: f64,
    m_p: f64,
    m_c: f64,
    m_b: f64,
    shaft_anchor: [f64; 2],
    shaft_spring_on: bool,
    shaft_preload_n: [f64; 2],
    pedestal_preload_n: [f64; 2],
    external_load_n: [f64; 2],
    faults: Vec<PreparedFault>,
    windows: Vec<WindowEvent>,
    profile: PlannedProfile,
    equilibrium: Vec<f64>,
    /// True while solving the static equilibrium: the shaft stands still at angle 0.
    statics: bool,
    /// e(β_j), the pin directions at cage angle 0.
    pin_units: Vec<[f64; 2]>,
    /// Offer the arrowhead structure to the integrator (false: dense reduced solve).
    arrowhead: bool,
    /// 1 / mass, per coordinate.
    inv_mass: Vec<f64>,
}

/// Which angle turns a spall centre.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
enum TurnedBy {
    /// A fixed spall (outer race).
    #[default]
    None,
    /// The shaft angle (inner race).
    Shaft,
    /// The ball's spin angle.
    Ball,
}

/// A contact's spall depth and its slopes (non-zero only on a ramped edge).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct DepthInfo {
    depth_m: f64,
    d_depth_dd: [f64; 2],
    d_depth_dangle: f64,
    turned_by: TurnedBy,
}

impl BearingModel {
    /// Plans the model: validates the parameters, prepares the faults and solves the static
    /// equilibrium (which also places the shaft anchor for the default gravity reading).
    pub fn new(p: &SimParams, profile: PlannedProfile) -> Result<Self, SimError> {
        p.validate()?;
        let n_balls = p.balls;
        let torque_drive = match p.drive {
            Drive::Velocity => None,
            Drive::Torque {
                rotational_damping_n_m_s,
            } => Some(rotational_damping_n_m_s),
        };
        let nq = 7 + 3 * n_balls + usize::from(torque_drive.is_some());
        let mut mass = vec![0.0; nq];
        mass[XS] = p.shaft_mass_kg;
        mass[YS] = p.shaft_mass_kg;
        mass[XP] = p.pedestal_mass_kg;
        mass[YP] = p.pedestal_mass_kg;
        mass[XC] = p.cage_mass_kg;
        mass[YC] = p.cage_mass_kg;
        mass[TC] = p.cage_inertia();
        for j in 0..n_balls {
            let b = ball_index(j);
            mass[b] = p.ball_mass_kg;
            mass[b + 1] = p.ball_mass_kg;
            mass[b + 2] = p.ball_inertia();
        }
        if torque_drive.is_some() {
            mass[nq - 1] = p.shaft_inertia();
        }
        let (r_i, r_o, r_b) = (
            p.inner_race_radius_m(),
            p.outer_race_radius_m(),
            p.ball_radius_m,
        );
        let mut faults = Vec::new();
        let mut windows = Vec::new();
        for (index, f) in p.faults.iter().enumerate() {
            let (li, lo) = match f.kind {
                FaultSite::OuterRace => {
                    (0.0, race_spall_limit_m(Race::Outer, r_o, r_b, f.width_rad))
                }
                FaultSite::InnerRace => {
                    (race_spall_limit_m(Race::Inner, r_i, r_b, f.width_rad), 0.0)
                }
                FaultSite::Ball => (
                    ball_spall_limit_m(Race::Inner, r_i, r_b, f.width_rad),
                    ball_spall_limit_m(Race::Outer, r_o, r_b, f.width_rad),
                ),
            };
            let depth = |limit: f64| match p.depth_mode {
                DepthMode::GeometricLimit => f.depth_m.min(limit),
                DepthMode::Literal => f.depth_m,
            };
            let prepared = PreparedFault {
                site: f.kind,
                centre_rad: f.position_rad,
                width_rad: f.width_rad,
                cos_half_width: (0.5 * f.width_rad).cos(),
                centre_unit: [f.position_rad.cos(), f.position_rad.sin()],
                ramp_window: match p.spall_edge {
                    SpallEdge::Step => None,
                    SpallEdge::Ramp { fraction } => Some(
                        (0.5 * f.width_rad * (1.0 - fraction)).cos() - (0.5 * f.width_rad).cos(),
                    ),
                },
                depth_inner_m: if li > 0.0 { depth(li) } else { 0.0 },
                depth_outer_m: if lo > 0.0 { depth(lo) } else { 0.0 },
                ball: f.ball,
            };
            faults.push(prepared);
            match f.kind {
                FaultSite::OuterRace => {
                    for ball in 0..n_balls {
                        windows.push(WindowEvent {
                            fault: index,
                            ball,
                            race: Race::Outer,
                        });
                    }
                }
                FaultSite::InnerRace => {
                    for ball in 0..n_balls {
                        windows.push(WindowEvent {
                            fault: index,
                            ball,
                            race: Race::Inner,
                        });
                    }
                }
                FaultSite::Ball => {
                    for race in [Race::Inner, Race::Outer] {
                        windows.push(WindowEvent {
                            fault: index,
                            ball: f.ball,
                            race,
                        });
                    }
                }
            }
        }
        let g = p.gravity_m_s2;
        let (shaft_preload_n, pedestal_preload_n) = match p.gravity_reading {
            GravityReading::OwnSupports => {
                ([0.0, p.shaft_mass_kg * g], [0.0, p.pedestal_mass_kg * g])
            }
            _ => ([0.0; 2], [0.0; 2]),
        };
        let mut m = BearingModel {
            n_balls,
            nq,
            torque_drive,
            mass: mass.clone(),
            law: ContactLaw {
                stiffness: p.contact_stiffness,
                exponent: p.element.exponent(),
                damping_n_s_per_m: p.contact_damping_n_s_per_m,
                damping: p.contact_damping_law,
                traction_n_s_per_m: p.traction_n_s_per_m,
                traction: p.traction_law,
            },
            r_i,
            r_o,
            r_b,
            r_cage: p.pitch_diameter_m / 2.0,
            k_pin: p.pin_stiffness_n_per_m,
            c_pin: p.pin_damping_n_s_per_m,
            k_s: p.shaft_stiffness_n_per_m,
            c_s: p.shaft_damping_n_s_per_m,
            k_p: p.pedestal_stiffness_n_per_m,
            c_p: p.pedestal_damping_n_s_per_m,
            g,
            m_s: p.shaft_mass_kg,
            m_p: p.pedestal_mass_kg,
            m_c: p.cage_mass_kg,
            m_b: p.ball_mass_kg,
            shaft_anchor: [0.0; 2],
            shaft_spring_on: p.gravity_reading != GravityReading::ShaftThroughBalls,
            shaft_preload_n,
            pedestal_preload_n,
            external_load_n: p.external_load_n,
            faults,
            windows,
            profile,
            equilibrium: Vec::new(),
            statics: true,
            pin_units: Vec::new(),
            arrowhead: true,
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
        };
        m.pin_units = (0..n_balls)
            .map(|j| {
                let a = m.ball_pin_angle(j);
                [a.cos(), a.sin()]
            })
            .collect();
        let q = m.solve_static()?;
        m.statics = false;
        if !m.shaft_spring_on {
            m.shaft_anchor = [q[XS], q[YS]];
            m.shaft_spring_on = true;
        }
        m.equilibrium = q;
        Ok(m)
    }

    /// Chooses the stage solver offered to the integrator: the arrowhead Schur solve (true,
    /// the default) or the dense solve of the position-reduced system (false, the reference).
    pub fn set_arrowhead(&mut self, on: bool) {
        self.arrowhead = on;
    }

    /// Number of position coordinates.
    pub fn positions(&self) -> usize {
        self.nq
    }

    /// Number of balls.
    pub fn balls(&self) -> usize {
        self.n_balls
    }

    /// The planned speed profile.
    pub fn profile(&self) -> &PlannedProfile {
        &self.profile
    }

    /// What each window switching function watches (they follow the 2N contact functions).
    pub fn window_events(&self) -> &[WindowEvent] {
        &self.windows
    }

    /// What switching function `index` of [`OdeProblem::events`] watches, in words: a ball's
    /// contact with a race (the first 2N, inner then outer for each ball), or that contact's
    /// window on a spall. `None` past the last one.
    pub fn event_name(&self, index: usize) -> Option<String> {
        let contacts = 2 * self.n_balls;
        if index < contacts {
            let race = if index % 2 == 0 {
                Race::Inner
            } else {
                Race::Outer
            };
            return Some(format!(
                "ball {}'s {}-race contact",
                index / 2,
                race.as_str()
            ));
        }
        let w = self.windows.get(index - contacts)?;
        let site = match self.faults[w.fault].site {
            FaultSite::OuterRace => "outer-race",
            FaultSite::InnerRace => "inner-race",
            FaultSite::Ball => "ball",
        };
        Some(format!(
            "the edge of {site} spall {} (ball {}, {}-race contact)",
            w.fault,
            w.ball,
            w.race.as_str()
        ))
    }

    /// The static-equilibrium state (positions; velocities zero).
    pub fn static_state(&self) -> Vec<f64> {
        let mut y = vec![0.0; 2 * self.nq];
        y[..self.nq].copy_from_slice(&self.equilibrium);
        y
    }

    /// The static equilibrium with kinematic rolling velocities at the profile's speed at t = 0
    /// (notes item 13): the cage turns at ω_s r_i / D, each ball at ω_s r_i / (2 r_b) backwards.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut y = self.static_state();
        let nq = self.nq;
        let ws = self.profile.speed_rad_s(0.0);
        let wc = ws * self.r_i / (2.0 * self.r_cage);
        y[nq + TC] = wc;
        for j in 0..self.n_balls {
            let b = ball_index(j);
            let (x, yy) = (y[b], y[b + 1]);
            y[nq + b] = -wc * yy;
            y[nq + b + 1] = wc * x;
            y[nq + b + 2] = -ws * self.r_i / (2.0 * self.r_b);
        }
        if self.torque_drive.is_some() {
            y[nq + nq - 1] = ws;
        }
        y
    }

    /// Shaft angle (rad) and speed (rad/s) at (t, y).
    pub fn shaft_motion(&self, t: f64, y: &[f64]) -> (f64, f64) {
        if self.statics {
            (0.0, 0.0)
        } else if self.torque_drive.is_some() {
            (y[self.nq - 1], y[2 * self.nq - 1])
        } else {
            (self.profile.angle_rad(t), self.profile.speed_rad_s(t))
        }
    }

    fn ball_pin_angle(&self, j: usize) -> f64 {
        // Ball 0 at the bottom.
        -std::f64::consts::FRAC_PI_2 + std::f64::consts::TAU * j as f64 / self.n_balls as f64
    }

    /// Window switching function of fault `f` at ball j's contact with `race`: positive inside
    /// the spall. Uses the dot-product form of [`crate::sim::faults::window_dot`]; `shaft` is
    /// (cos θ_s, sin θ_s).
    fn window_value(
        &self,
        f: &PreparedFault,
        j: usize,
        race: Race,
        q: &[f64],
        shaft: [f64; 2],
    ) -> f64 {
        let b = ball_index(j);
        let unit = |x: f64, y: f64| {
            let l = (x * x + y * y).sqrt();
            [x / l, y / l]
        };
        let rot = |a: [f64; 2], c: f64, s: f64| [a[0] * c - a[1] * s, a[0] * s + a[1] * c];
        let centre = f.centre_unit;
        match f.site {
            FaultSite::OuterRace => window_dot(
                unit(q[b] - q[XP], q[b + 1] - q[YP]),
                centre,
                f.cos_half_width,
            ),
            FaultSite::InnerRace => {
                // The spall centre turns with the shaft.
                let c = rot(centre, shaft[0], shaft[1]);
                window_dot(unit(q[b] - q[XS], q[b + 1] - q[YS]), c, f.cos_half_width)
            }
            FaultSite::Ball => {
                // Contact direction from the ball centre, in the ball's body frame: rotate the
                // spall centre by the spin angle instead.
                let (sn, cs) = q[b + 2].sin_cos();
                let c = rot(centre, cs, sn);
                let dir = match race {
                    Race::Inner => unit(q[XS] - q[b], q[YS] - q[b + 1]),
                    Race::Outer => unit(q[b] - q[XP], q[b + 1] - q[YP]),
                };
                window_dot(dir, c, f.cos_half_width)
            }
        }
    }

    /// Spall depth at ball j's contact with `race`, m, and its derivatives: with respect to
    /// d = C − O of that contact, and with respect to the angle that turns the spall centre
    /// (the shaft angle for an inner-race spall, the ball's spin angle for a ball spall). The
    /// derivatives are zero for step edges. Several spalls: the deepest applies.
    fn depth_at(&self, j: usize, race: Race, q: &[f64], shaft_unit: [f64; 2]) -> DepthInfo {
        let mut info = DepthInfo::default();
        // Most contacts meet no spall at all: skip the geometry for them.
        let applies = |f: &PreparedFault| match (f.site, race) {
            (FaultSite::OuterRace, Race::Outer) | (FaultSite::InnerRace, Race::Inner) => true,
            (FaultSite::Ball, _) => f.ball == j,
            _ => false,
        };
        if !self.faults.iter().any(applies) {
            return info;
        }
        let b = ball_index(j);
        let (ox, oy) = match race {
            Race::Inner => (XS, YS),
            Race::Outer => (XP, YP),
        };
        let d = [q[b] - q[ox], q[b + 1] - q[oy]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let n = [d[0] / l, d[1] / l];
        let t = [-n[1], n[0]];
        let rot = |a: [f64; 2], c: f64, s: f64| [a[0] * c - a[1] * s, a[0] * s + a[1] * c];
        for f in &self.faults {
            let (full, dir_sign, centre, angle) = match (f.site, race) {
                (FaultSite::OuterRace, Race::Outer) => {
                    (f.depth_outer_m, 1.0, f.centre_unit, TurnedBy::None)
                }
                (FaultSite::InnerRace, Race::Inner) => (
                    f.depth_inner_m,
                    1.0,
                    rot(f.centre_unit, shaft_unit[0], shaft_unit[1]),
                    TurnedBy::Shaft,
                ),
                (FaultSite::Ball, _) if f.ball == j => {
                    let (sn, cs) = q[b + 2].sin_cos();
                    // The contact direction seen from the ball: −n_i or +n_o.
                    let sign = if race == Race::Inner { -1.0 } else { 1.0 };
                    let full = if race == Race::Inner {
                        f.depth_inner_m
                    } else {
                        f.depth_outer_m
                    };
                    (full, sign, rot(f.centre_unit, cs, sn), TurnedBy::Ball)
                }
                _ => continue,
            };
            let dir = [dir_sign * n[0], dir_sign * n[1]];
            let gw = dir[0] * centre[0] + dir[1] * centre[1] - f.cos_half_width;
            if gw <= 0.0 {
                continue;
            }
            let (depth, slope) = match f.ramp_window {
                Some(r) if gw < r => (full * gw / r, full / r),
                _ => (full, 0.0),
            };
            if depth > info.depth_m {
                info.depth_m = depth;
                // ∂(dir·c)/∂d = dir_sign (c·t) t / L; ∂(dir·c)/∂φ = dir·c⊥.
                let ct = centre[0] * t[0] + centre[1] * t[1];
                info.d_depth_dd = [
                    slope * dir_sign * ct * t[0] / l,
                    slope * dir_sign * ct * t[1] / l,
                ];
                info.d_depth_dangle = slope * (dir[0] * -centre[1] + dir[1] * centre[0]);
                info.turned_by = angle;
            }
        }
        info
    }

    /// Shaft angle as a unit vector and shaft speed; one sin_cos per evaluation.
    fn shaft_unit(&self, t: f64, y: &[f64]) -> ([f64; 2], f64) {
        let (theta, omega) = self.shaft_motion(t, y);
        if self.faults.is_empty() {
            return ([1.0, 0.0], omega);
        }
        let (sn, cs) = theta.sin_cos();
        ([cs, sn], omega)
    }

    /// One contact of ball j.
    fn contact(&self, y: &[f64], j: usize, shaft: ([f64; 2], f64), race: Race) -> ContactOutput {
        self.contact_with_depth(y, j, shaft, race, None).0
    }

    /// One contact of ball j, with the spall depth it used (and its local Jacobian if asked).
    fn contact_with_depth(
        &self,
        y: &[f64],
        j: usize,
        shaft: ([f64; 2], f64),
        race: Race,
        jacobian: Option<&mut LocalJacobian>,
    ) -> (ContactOutput, DepthInfo) {
        let nq = self.nq;
        let (q, v) = (&y[..nq], &y[nq..]);
        let (shaft_unit, omega_s) = shaft;
        let b = ball_index(j);
        let info = self.depth_at(j, race, q, shaft_unit);
        let depth = info.depth_m;
        let out = match race {
            Race::Inner => self.law.evaluate(
                &ContactGeometry {
                    sign: -1.0,
                    reference_m: self.r_i + self.r_b - depth,
                    contact_radius_m: self.r_i,
                    ball_radius_m: self.r_b,
                },
                [q[b] - q[XS], q[b + 1] - q[YS]],
                [v[b] - v[XS], v[b + 1] - v[YS]],
                v[b + 2],
                omega_s,
                jacobian,
            ),
            Race::Outer => self.law.evaluate(
                &ContactGeometry {
                    sign: 1.0,
                    reference_m: self.r_o - self.r_b + depth,
                    contact_radius_m: self.r_o,
                    ball_radius_m: self.r_b,
                },
                [q[b] - q[XP], q[b + 1] - q[YP]],
                [v[b] - v[XP], v[b + 1] - v[YP]],
                v[b + 2],
                0.0,
                jacobian,
            ),
        };
        (out, info)
    }

    /// Generalised forces F(t, q, q̇) into `f` (length nq); if `jac` is given, adds
    /// ∂F/∂q into its (row, col) block via `kq(i, j, v)` and ∂F/∂q̇ via `cv(i, j, v)`, and
    /// ∂F/∂ω_s (velocity drive) into `dw[..nq]` and ∂F/∂θ_s into `dw[nq..]`.
    fn forces<S: JacobianSink>(
        &self,
        t: f64,
        y: &[f64],
        f: &mut [f64],
        mut jac: Option<(&mut S, &mut [f64])>,
    ) {
        let nq = self.nq;
        let (q, v) = (&y[..nq], &y[nq..]);
        f.fill(0.0);
        let (theta_c, omega_c) = (q[TC], v[TC]);
        let ts = if self.torque_drive.is_some() {
            Some(nq - 1)
        } else {
            None
        };
        let shaft = self.shaft_unit(t, y);
        let (sc, cc) = theta_c.sin_cos();
        for j in 0..self.n_balls {
            let b = ball_index(j);
            for race in [Race::Inner, Race::Outer] {
                let mut local: LocalJacobian = [[0.0; 7]; 4];
                let want = if jac.is_some() {
                    Some(&mut local)
                } else {
                    None
                };
                let (c, dinfo) = self.contact_with_depth(y, j, shaft, race, want);
                let (c, dinfo) = (&c, &dinfo);
                let (ox, oy) = match race {
                    Race::Inner => (XS, YS),
                    Race::Outer => (XP, YP),
                };
                f[b] += c.force_on_ball_n[0];
                f[b + 1] += c.force_on_ball_n[1];
                f[b + 2] += c.torque_on_ball_n_m;
                f[ox] -= c.force_on_ball_n[0];
                f[oy] -= c.force_on_ball_n[1];
                if race == Race::Inner {
                    if let Some(ts) = ts {
                        f[ts] += c.torque_on_race_n_m;
                    }
                }
                if let Some((add, dw)) = jac.as_mut() {
                    if c.load_n == 0.0 && c.traction_n == 0.0 && c.deflection_m <= 0.0 {
                        continue;
                    }
                    // On a ramped spall edge the depth moves with d and with the angle that
                    // turns the spall (δ = s(L − R_base) − depth): fold ∂/∂δ into the columns.
                    let adjusted = |jr: usize| {
                        let jrow = &local[jr];
                        let k = jrow[col::DELTA];
                        (
                            jrow[col::DX] - k * dinfo.d_depth_dd[0],
                            jrow[col::DY] - k * dinfo.d_depth_dd[1],
                            -k * dinfo.d_depth_dangle,
                        )
                    };
                    // Rows: ball x, y, spin, race x, y (negated force), race spin (inner).
                    let rows: [(usize, usize, f64); 5] = [
                        (b, 0, 1.0),
                        (b + 1, 1, 1.0),
                        (b + 2, 2, 1.0),
                        (ox, 0, -1.0),
                        (oy, 1, -1.0),
                    ];
                    // Plus the shaft-angle row for the inner race of a torque-driven shaft.
                    let extra = match (race, ts) {
                        (Race::Inner, Some(ts)) => Some((ts, 3, 1.0)),
                        _ => None,
                    };
                    for &(row, jr, sg) in rows.iter().chain(extra.iter()) {
                        let jrow = &local[jr];
                        let (dx, dy, dang) = adjusted(jr);
                        // d = C − O, w = v_C − v_O
                        add(row, b, sg * dx, false);
                        add(row, b + 1, sg * dy, false);
                        add(row, ox, -sg * dx, false);
                        add(row, oy, -sg * dy, false);
                        add(row, b, sg * jrow[col::WX], true);
                        add(row, b + 1, sg * jrow[col::WY], true);
                        add(row, ox, -sg * jrow[col::WX], true);
                        add(row, oy, -sg * jrow[col::WY], true);
                        add(row, b + 2, sg * jrow[col::OB], true);
                        if race == Race::Inner {
                            match ts {
                                Some(ts) => add(row, ts, sg * jrow[col::OR], true),
                                None => dw[row] += sg * jrow[col::OR],
                            }
                        }
                        if dang != 0.0 {
                            match (dinfo.turned_by, ts) {
                                (TurnedBy::Ball, _) => add(row, b + 2, sg * dang, false),
                                (TurnedBy::Shaft, Some(ts)) => add(row, ts, sg * dang, false),
                                (TurnedBy::Shaft, None) => dw[nq + row] += sg * dang,
                                (TurnedBy::None, _) => {}
                            }
                        }
                    }
                }
            }
            // Cage pin.
            // e(θ_c + β_j) by rotating the precomputed e(β_j).
            let u = self.pin_units[j];
            let e = [u[0] * cc - u[1] * sc, u[0] * sc + u[1] * cc];
            let ep = [-e[1], e[0]];
            let pin = [q[XC] + self.r_cage * e[0], q[YC] + self.r_cage * e[1]];
            let pin_v = [
                v[XC] + self.r_cage * omega_c * ep[0],
                v[YC] + self.r_cage * omega_c * ep[1],
            ];
            let fp = [
                -self.k_pin * (q[b] - pin[0]) - self.c_pin * (v[b] - pin_v[0]),
                -self.k_pin * (q[b + 1] - pin[1]) - self.c_pin * (v[b + 1] - pin_v[1]),
            ];
            f[b] += fp[0];
            f[b + 1] += fp[1];
            f[XC] -= fp[0];
            f[YC] -= fp[1];
            // Torque on the cage: (r e) × (−F).
            f[TC] -= self.r_cage * (e[0] * fp[1] - e[1] * fp[0]);
            if let Some((add, _)) = jac.as_mut() {
                let (k, c, r) = (self.k_pin, self.c_pin, self.r_cage);
                // ∂F_pin/∂θ_c = K r e⊥ − R r ω_c e ; ∂F_pin/∂ω_c = R r e⊥
                let dft = [
                    k * r * ep[0] - c * r * omega_c * e[0],
                    k * r * ep[1] - c * r * omega_c * e[1],
                ];
                let dfw = [c * r * ep[0], c * r * ep[1]];
                for a in 0..2 {
                    add(b + a, b + a, -k, false);
                    add(b + a, XC + a, k, false);
                    add(b + a, b + a, -c, true);
                    add(b + a, XC + a, c, true);
                    add(b + a, TC, dft[a], false);
                    add(b + a, TC, dfw[a], true);
                    add(XC + a, b + a, k, false);
                    add(XC + a, XC + a, -k, false);
                    add(XC + a, b + a, c, true);
                    add(XC + a, XC + a, -c, true);
                    add(XC + a, TC, -dft[a], false);
                    add(XC + a, TC, -dfw[a], true);
                }
                // τ = −r (e_x F_y − e_y F_x): ∂τ/∂x = −r (e_x ∂F_y − e_y ∂F_x); for θ_c also the
                // e′ = e⊥ term.
                // ∂F/∂(ball x) = (−k, 0), ∂F/∂(ball y) = (0, −k); cage x, y: +k; velocities alike.
                add(TC, b, -r * (-e[1] * -k), false);
                add(TC, b + 1, -r * (e[0] * -k), false);
                add(TC, XC, -r * (-e[1] * k), false);
                add(TC, YC, -r * (e[0] * k), false);
                add(TC, b, -r * (-e[1] * -c), true);
                add(TC, b + 1, -r * (e[0] * -c), true);
                add(TC, XC, -r * (-e[1] * c), true);
                add(TC, YC, -r * (e[0] * c), true);
                let d_theta =
                    -r * ((ep[0] * fp[1] - ep[1] * fp[0]) + (e[0] * dft[1] - e[1] * dft[0]));
                add(TC, TC, d_theta, false);
                add(TC, TC, -r * (e[0] * dfw[1] - e[1] * dfw[0]), true);
            }
            f[b + 1] -= self.m_b * self.g;
        }
        // Supports, gravity, loads.
        let ks = if self.shaft_spring_on { self.k_s } else { 0.0 };
        let cs = if self.shaft_spring_on { self.c_s } else { 0.0 };
        for a in 0..2 {
            f[XS + a] += -ks * (q[XS + a] - self.shaft_anchor[a]) - cs * v[XS + a]
                + self.shaft_preload_n[a]
                + self.external_load_n[a];
            f[XP + a] += -self.k_p * q[XP + a] - self.c_p * v[XP + a] + self.pedestal_preload_n[a];
        }
        f[YS] -= self.m_s * self.g;
        f[YP] -= self.m_p * self.g;
        f[YC] -= self.m_c * self.g;
        if let Some((add, _)) = jac.as_mut() {
            for a in 0..2 {
                add(XS + a, XS + a, -ks, false);
                add(XS + a, XS + a, -cs, true);
                add(XP + a, XP + a, -self.k_p, false);
                add(XP + a, XP + a, -self.c_p, true);
            }
        }
        if let (Some(ts), Some(c), false) = (ts, self.torque_drive, self.statics) {
            f[ts] += c * self.profile.speed_rad_s(t) - c * v[ts];
            if let Some((add, _)) = jac.as_mut() {
                add(ts, ts, -c, true);
            }
        }
    }

    /// Static equilibrium by damped Newton iteration on the translational coordinates (angles
    /// held at 0, velocities zero, traction off since nothing slides).
    fn solve_static(&self) -> Result<Vec<f64>, SimError> {
        let nq = self.nq;
        let unknowns: Vec<usize> = (0..nq)
            .filter(|&i| {
                // Translations only: no cage angle, no spins, no shaft angle.
                i < 7 + 3 * self.n_balls && i != TC && (i < 7 || (i - 7) % 3 != 2)
            })
            .collect();
        let mut y = vec![0.0; 2 * nq];
        for j in 0..self.n_balls {
            let b = ball_index(j);
            let a = self.ball_pin_angle(j);
            y[b] = self.r_cage * a.cos();
            y[b + 1] = self.r_cage * a.sin();
        }
        let m = unknowns.len();
        let mut f = vec![0.0; nq];
        let mut dw = vec![0.0; 2 * nq];
        let residual = |y: &[f64], f: &mut [f64]| -> f64 {
            self.static_forces(y, f);
            unknowns.iter().map(|&i| f[i] * f[i]).sum::<f64>().sqrt()
        };
        let mut norm = residual(&y, &mut f);
        for _ in 0..200 {
            if norm < 1e-9 {
                return Ok(y[..nq].to_vec());
            }
            let mut kq = DMatrix::<f64>::zeros(nq, nq);
            {
                let mut add = |i: usize, j: usize, v: f64, vel: bool| {
                    if !vel {
                        kq[(i, j)] += v;
                    }
                };
                dw.fill(0.0);
                self.forces(0.0, &y, &mut f, Some((&mut add, &mut dw)));
            }
            let mut a = DMatrix::<f64>::zeros(m, m);
            let mut r = DVector::<f64>::zeros(m);
            for (ii, &i) in unknowns.iter().enumerate() {
                r[ii] = -f[i];
                for (jj, &j) in unknowns.iter().enumerate() {
                    a[(ii, jj)] = kq[(i, j)];
                }
            }
            let Some(dx) = a.lu().solve(&r) else {
                return Err(SimError::Equilibrium {
                    residual_n: norm,
                    reason: "singular stiffness matrix",
                });
            };
            let mut step = 1.0;
            loop {
                let mut trial = y.clone();
                for (ii, &i) in unknowns.iter().enumerate() {
                    trial[i] += step * dx[ii];
                }
                let n2 = residual(&trial, &mut f);
                if n2 < norm || step < 1e-6 {
                    y = trial;
                    norm = n2;
                    break;
                }
                step *= 0.5;
            }
        }
        if norm < 1e-6 {
            return Ok(y[..nq].to_vec());
        }
        Err(SimError::Equilibrium {
            residual_n: norm,
            reason: "Newton iteration did not converge",
        })
    }

    fn static_forces(&self, y: &[f64], f: &mut [f64]) {
        self.forces::<NoJacobian>(0.0, y, f, None);
    }

    /// Inner and outer normal loads of each ball at (t, y), N.
    pub fn ball_loads_n(&self, t: f64, y: &[f64]) -> Vec<[f64; 2]> {
        let shaft = self.shaft_unit(t, y);
        (0..self.n_balls)
            .map(|j| {
                [
                    self.contact(y, j, shaft, Race::Inner).load_n,
                    self.contact(y, j, shaft, Race::Outer).load_n,
                ]
            })
            .collect()
    }

    /// Hertz load of ball j's contact with `race` ignoring any spall (K δ^n, no damping), N;
    /// the load the contact carried when it meets a spall edge.
    pub fn unfaulted_load_n(&self, y: &[f64], j: usize, race: Race) -> f64 {
        let b = ball_index(j);
        let (ox, oy, s, r0) = match race {
            Race::Inner => (XS, YS, -1.0, self.r_i + self.r_b),
            Race::Outer => (XP, YP, 1.0, self.r_o - self.r_b),
        };
        let l = ((y[b] - y[ox]).powi(2) + (y[b + 1] - y[oy]).powi(2)).sqrt();
        let d = s * (l - r0);
        if d > 0.0 {
            self.law.stiffness * d.powf(self.law.exponent)
        } else {
            0.0
        }
    }

    /// Output channels at (t, y).
    pub fn channels(&self, t: f64, y: &[f64]) -> Channels {
        let shaft = self.shaft_unit(t, y);
        let mut bearing = [0.0; 2];
        for j in 0..self.n_balls {
            // Only the outer contacts load the pedestal.
            let c = self.contact(y, j, shaft, Race::Outer);
            bearing[0] -= c.force_on_ball_n[0];
            bearing[1] -= c.force_on_ball_n[1];
        }
        self.finish_channels(t, y, bearing)
    }

    /// Plans the output of one accepted step from its switching functions at both ends: which
    /// outer contacts can carry load during the step (closed at either end) and at which spall
    /// depth (the active set is constant inside a step, except in the tiny event-crossing
    /// steps, where the start's set is used). [`BearingModel::channels_planned`] then skips the
    /// open contacts and the window tests, which makes the 50 kHz output cheap.
    ///
    /// Returns false when no plan is possible (ramped spall edges: the depth varies inside a
    /// step); use [`BearingModel::channels`] then.
    pub fn output_plan(&self, g0: &[f64], g1: &[f64], plan: &mut Vec<(usize, f64)>) -> bool {
        plan.clear();
        if self.faults.iter().any(|f| f.ramp_window.is_some()) {
            return false;
        }
        let base = 2 * self.n_balls;
        for j in 0..self.n_balls {
            if g0[2 * j + 1] <= 0.0 && g1[2 * j + 1] <= 0.0 {
                continue;
            }
            let mut depth = 0.0f64;
            for (k, w) in self.windows.iter().enumerate() {
                if w.ball == j && w.race == Race::Outer && g0[base + k] > 0.0 {
                    depth = depth.max(self.faults[w.fault].depth_outer_m);
                }
            }
            plan.push((j, depth));
        }
        true
    }

    /// [`BearingModel::channels`] for the contacts and depths of an [`BearingModel::output_plan`].
    pub fn channels_planned(&self, t: f64, y: &[f64], plan: &[(usize, f64)]) -> Channels {
        let nq = self.nq;
        let (q, v) = (&y[..nq], &y[nq..]);
        let mut bearing = [0.0; 2];
        for &(j, depth) in plan {
            let b = ball_index(j);
            let c = self.law.evaluate(
                &ContactGeometry {
                    sign: 1.0,
                    reference_m: self.r_o - self.r_b + depth,
                    contact_radius_m: self.r_o,
                    ball_radius_m: self.r_b,
                },
                [q[b] - q[XP], q[b + 1] - q[YP]],
                [v[b] - v[XP], v[b + 1] - v[YP]],
                v[b + 2],
                0.0,
                None,
            );
            bearing[0] -= c.force_on_ball_n[0];
            bearing[1] -= c.force_on_ball_n[1];
        }
        self.finish_channels(t, y, bearing)
    }

    fn finish_channels(&self, t: f64, y: &[f64], bearing: [f64; 2]) -> Channels {
        let nq = self.nq;
        let (q, v) = (&y[..nq], &y[nq..]);
        let ground = [
            self.k_p * q[XP] + self.c_p * v[XP] - self.pedestal_preload_n[0],
            self.k_p * q[YP] + self.c_p * v[YP] - self.pedestal_preload_n[1],
        ];
        let accel = [
            (bearing[0] - ground[0]) / self.m_p,
            (bearing[1] - ground[1] - self.m_p * self.g) / self.m_p,
        ];
        let (theta_s, omega_s) = self.shaft_motion(t, y);
        Channels {
            pedestal_accel_m_s2: accel,
            bearing_force_n: bearing,
            ground_force_n: ground,
            shaft_angle_rad: theta_s,
            shaft_speed_rad_s: omega_s,
            cage_angle_rad: q[TC],
        }
    }

    /// The linearised system matrix ∂f/∂y at (t, y), for modal analysis.
    pub fn linearisation(&self, t: f64, y: &[f64]) -> DMatrix<f64> {
        let n = 2 * self.nq;
        let mut j = DMatrix::zeros(n, n);
        let mut dfdt = vec![0.0; n];
        self.jacobian(t, y, &mut j, &mut dfdt);
        j
    }
}

/// Output channels at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channels {
    /// Pedestal acceleration (x, y), m/s², +y up.
    pub pedestal_accel_m_s2: [f64; 2],
    /// Force of the balls on the outer race (x, y), N.
    pub bearing_force_n: [f64; 2],
    /// Force from the pedestal into the ground, K_p q + R_p q̇ (x, y), N (static weight
    /// included).
    pub ground_force_n: [f64; 2],
    /// Shaft angle, rad.
    pub shaft_angle_rad: f64,
    /// Shaft speed, rad/s.
    pub shaft_speed_rad_s: f64,
    /// Cage angle, rad.
    pub cage_angle_rad: f64,
}

impl OdeProblem for BearingModel {
    fn dim(&self) -> usize {
        2 * self.nq
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let nq = self.nq;
        dy[..nq].copy_from_slice(&y[nq..]);
        let (_, acc) = dy.split_at_mut(nq);
        self.forces::<NoJacobian>(t, y, acc, None);
        for i in 0..nq {
            acc[i] *= self.inv_mass[i];
        }
    }

    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]) {
        let nq = self.nq;
        jac.as_mut_slice().fill(0.0);
        for i in 0..nq {
            jac[(i, nq + i)] = 1.0;
        }
        let mut f = vec![0.0; nq];
        // ∂F/∂ω_s, then ∂F/∂θ_s (velocity drive: both are functions of time).
        let mut dw = vec![0.0; 2 * nq];
        {
            let inv_mass = &self.inv_mass;
            let n = 2 * nq;
            // Column-major storage: entry (r, c) at c·n + r.
            let data = jac.as_mut_slice();
            let mut add = |i: usize, j: usize, v: f64, vel: bool| {
                let c = if vel { nq + j } else { j };
                data[c * n + nq + i] += v * inv_mass[i];
            };
            self.forces(t, y, &mut f, Some((&mut add, &mut dw)));
        }
        dfdt.fill(0.0);
        if self.torque_drive.is_none() {
            let alpha = self.profile.accel_rad_s2(t);
            let omega = self.profile.speed_rad_s(t);
            for i in 0..nq {
                dfdt[nq + i] = (dw[i] * alpha + dw[nq + i] * omega) * self.inv_mass[i];
            }
        } else if let Some(c) = self.torque_drive {
            dfdt[2 * nq - 1] = c * self.profile.accel_rad_s2(t) / self.mass[nq - 1];
        }
    }

    fn second_order_positions(&self) -> Option<usize> {
        Some(self.nq)
    }

    fn arrowhead_layout(&self) -> Option<crate::sim::linsolve::ArrowheadLayout> {
        if !self.arrowhead {
            return None;
        }
        let mut globals: Vec<usize> = (0..7).collect();
        if self.torque_drive.is_some() {
            globals.push(self.nq - 1);
        }
        Some(crate::sim::linsolve::ArrowheadLayout {
            globals,
            blocks: (0..self.n_balls)
                .map(|j| (ball_index(j)..ball_index(j) + 3).collect())
                .collect(),
        })
    }

    fn event_count(&self) -> usize {
        2 * self.n_balls + self.windows.len()
    }

    fn events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        let nq = self.nq;
        let q = &y[..nq];
        let (shaft_unit, _) = self.shaft_unit(t, y);
        for j in 0..self.n_balls {
            let b = ball_index(j);
            let di = self.depth_at(j, Race::Inner, q, shaft_unit).depth_m;
            let d_o = self.depth_at(j, Race::Outer, q, shaft_unit).depth_m;
            let li = ((q[b] - q[XS]).powi(2) + (q[b + 1] - q[YS]).powi(2)).sqrt();
            let lo = ((q[b] - q[XP]).powi(2) + (q[b + 1] - q[YP]).powi(2)).sqrt();
            g[2 * j] = (self.r_i + self.r_b - di) - li;
            g[2 * j + 1] = lo - (self.r_o - self.r_b + d_o);
        }
        let base = 2 * self.n_balls;
        for (k, w) in self.windows.iter().enumerate() {
            let f = &self.faults[w.fault];
            g[base + k] = self.window_value(f, w.ball, w.race, q, shaft_unit);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::params::{ContactDamping, Fault, TractionLaw};
    use crate::sim::profile::SpeedProfile;

    fn model(p: &SimParams, rpm: f64) -> BearingModel {
        BearingModel::new(
            p,
            SpeedProfile::Constant { speed_rpm: rpm }.plan(1.0).unwrap(),
        )
        .unwrap()
    }

    /// Harris's rigid-ring load distribution: find δ_r with Σ K (δ_r cos ψ_j + δ_p)^1.5 cos ψ_j =
    /// F_r by bisection (slow and obviously correct), return the largest ball load.
    fn harris_max_load(p: &SimParams, radial_n: f64) -> f64 {
        let total = |dr: f64| -> f64 {
            (0..p.balls)
                .map(|j| {
                    let psi = std::f64::consts::TAU * j as f64 / p.balls as f64;
                    let d = dr * psi.cos() + p.pre_compression_m;
                    // Two contacts in series: each carries P at δ/2 per contact... the total
                    // interference δ splits equally, so P = K (δ/2)^1.5.
                    if d > 0.0 {
                        p.contact_stiffness * (d / 2.0).powf(1.5) * psi.cos()
                    } else {
                        0.0
                    }
                })
                .sum()
        };
        let (mut lo, mut hi) = (0.0, 1e-4);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if total(mid) < radial_n {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        p.contact_stiffness * ((lo + p.pre_compression_m) / 2.0).powf(1.5)
    }

    #[test]
    fn static_equilibrium_matches_harris_load_distribution() {
        let p = SimParams::default();
        let m = model(&p, 0.0);
        let y = m.static_state();
        let loads = m.ball_loads_n(0.0, &y);
        let max_inner = loads.iter().map(|l| l[0]).fold(0.0, f64::max);
        let harris = harris_max_load(&p, p.shaft_mass_kg * p.gravity_m_s2);
        // The notes: Harris 32.96 N; our model includes ball weights and pins, so within 0.5 %.
        assert!((harris - 32.96).abs() < 0.05, "harris {harris}");
        assert!(
            (max_inner - 32.96).abs() / 32.96 < 0.005,
            "max ball load {max_inner} N"
        );
        // The bottom ball (ball 0) carries it, and the shaft anchor carries nothing.
        assert!((loads[0][0] - max_inner).abs() < 1e-9);
        let mut f = vec![0.0; m.positions()];
        m.static_forces(&y, &mut f);
        assert!(f.iter().all(|v| v.abs() < 1e-6), "{f:?}");
    }

    #[test]
    fn external_radial_load_adds_to_the_shaft_weight() {
        // 100 N more, straight down: Harris with F_r = m_s g + 100 N, within 0.5 %.
        let p = SimParams {
            external_load_n: [0.0, -100.0],
            ..SimParams::default()
        };
        let m = model(&p, 0.0);
        let loads = m.ball_loads_n(0.0, &m.static_state());
        let max = loads.iter().map(|l| l[0]).fold(0.0, f64::max);
        let harris = harris_max_load(&p, p.shaft_mass_kg * p.gravity_m_s2 + 100.0);
        assert!(harris > 80.0, "harris {harris}");
        assert!((max - harris).abs() / harris < 0.005, "{max} vs {harris}");
        assert!((loads[0][0] - max).abs() < 1e-9, "{loads:?}");
    }

    #[test]
    fn depth_is_limited_by_geometry_unless_literal_and_faults_combine() {
        let mut p = SimParams::default();
        for site in [FaultSite::OuterRace, FaultSite::InnerRace, FaultSite::Ball] {
            p.faults.push(Fault::reference(site));
        }
        let m = model(&p, 0.0);
        let f = &m.faults;
        // The notes (item 3): about 51 µm (outer race), 40 µm (inner race), and 0.71 µm /
        // 0.56 µm for a ball spall at the inner / outer contact, instead of the paper's 1 mm.
        assert!((f[0].depth_outer_m - 51e-6).abs() < 2e-6, "{:?}", f[0]);
        assert!((f[1].depth_inner_m - 40e-6).abs() < 2e-6, "{:?}", f[1]);
        assert!((f[2].depth_inner_m - 0.71e-6).abs() < 0.03e-6, "{:?}", f[2]);
        assert!((f[2].depth_outer_m - 0.56e-6).abs() < 0.03e-6, "{:?}", f[2]);
        // Every fault gets its window functions: N for each race fault, two for the ball.
        assert_eq!(m.window_events().len(), 2 * p.balls + 2);
        p.depth_mode = DepthMode::Literal;
        let m = model(&p, 0.0);
        assert_eq!(m.faults[0].depth_outer_m, 1e-3);
        assert_eq!(m.faults[1].depth_inner_m, 1e-3);
        assert_eq!(m.faults[2].depth_inner_m, 1e-3);
        assert_eq!(m.faults[2].depth_outer_m, 1e-3);
    }

    #[test]
    fn gravity_readings_move_the_load_zone() {
        let p = SimParams {
            gravity_reading: GravityReading::AllSpringsAtRest,
            ..SimParams::default()
        };
        let m = model(&p, 0.0);
        let loads = m.ball_loads_n(0.0, &m.static_state());
        // Ball 4 sits at the top: the pedestal hangs from the shaft, about 59 N at the top.
        let top = loads[4][0];
        assert!(top > loads[0][0] && top > 20.0, "{loads:?}");
        let p = SimParams {
            gravity_reading: GravityReading::OwnSupports,
            ..SimParams::default()
        };
        let m = model(&p, 0.0);
        let loads = m.ball_loads_n(0.0, &m.static_state());
        let max = loads.iter().map(|l| l[0].max(l[1])).fold(0.0, f64::max);
        assert!(max < 1.0, "{loads:?}");
    }

    fn check_jacobian(p: &SimParams, rpm: f64, y: &[f64], t: f64) {
        let m = BearingModel::new(
            p,
            SpeedProfile::SpeedTable {
                time_s: vec![0.0, 1.0],
                speed_rad_s: vec![
                    rpm * crate::sim::profile::RPM,
                    2.0 * rpm * crate::sim::profile::RPM,
                ],
            }
            .plan(1.0)
            .unwrap(),
        )
        .unwrap();
        let n = m.dim();
        let mut jac = DMatrix::zeros(n, n);
        let mut dfdt = vec![0.0; n];
        m.jacobian(t, y, &mut jac, &mut dfdt);
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let h = if k < m.positions() { 1e-10 } else { 1e-7 };
            let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
            yp[k] += h;
            ym[k] -= h;
            m.rhs(t, &yp, &mut fp);
            m.rhs(t, &ym, &mut fm);
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let an = jac[(i, k)];
                // Scale: the entry, or 1e-3 of its row's largest entry. The difference quotient of
                // an entry that is tiny against its row is swamped by cancellation (slip speed is
                // a difference of two ~0.1 m/s terms), and the solve only sees the row as a whole.
                let row_max = (0..n).map(|c| jac[(i, c)].abs()).fold(0.0, f64::max);
                let scale = 1.0 + an.abs().max(fd.abs()).max(1e-3 * row_max);
                let rel = (fd - an).abs() / scale;
                worst = worst.max(rel);
                assert!(rel < 1e-4, "J[{i},{k}]: analytic {an} vs fd {fd}");
            }
        }
        // ∂f/∂t against a time difference.
        let h = 1e-6;
        m.rhs(t + h, y, &mut fp);
        m.rhs(t - h, y, &mut fm);
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                (fd - dfdt[i]).abs() <= 1e-4 * (1.0 + fd.abs()),
                "df/dt[{i}]: {} vs {fd}",
                dfdt[i]
            );
        }
        assert!(worst < 1e-4);
    }

    fn perturbed_running_state(p: &SimParams, rpm: f64) -> Vec<f64> {
        let m = model(p, rpm);
        let mut y = m.initial_state();
        // Deterministic perturbations so that every term (slip, normal velocity, cage offset)
        // is exercised.
        let nq = m.positions();
        for (i, v) in y.iter_mut().enumerate() {
            let s = ((i as f64) * 1.7).sin();
            if i < nq {
                *v += 2e-7 * s;
            } else {
                *v += 1e-3 * s;
            }
        }
        y
    }

    #[test]
    fn planned_output_equals_full_output() {
        // Ball 0 inside a shallow outer spall (0.5 µm, so it stays in contact), the top balls
        // out of contact.
        let mut p = SimParams::default();
        let mut f = Fault::reference(FaultSite::OuterRace);
        f.position_rad = -std::f64::consts::FRAC_PI_2;
        f.depth_m = 0.5e-6;
        p.faults.push(f);
        let m = model(&p, 60.0);
        let y = perturbed_running_state(&p, 60.0);
        let mut g = vec![0.0; m.event_count()];
        m.events(0.0, &y, &mut g);
        let mut plan = Vec::new();
        assert!(m.output_plan(&g, &g, &mut plan));
        assert!(plan.len() < p.balls, "some contacts are open: {plan:?}");
        assert!(plan.iter().any(|&(j, d)| j == 0 && d > 0.0), "{plan:?}");
        let (a, b) = (m.channels(0.0, &y), m.channels_planned(0.0, &y, &plan));
        assert_eq!(a, b);
    }

    #[test]
    fn analytic_jacobian_matches_central_differences_on_ramped_spall_edges() {
        use crate::sim::params::SpallEdge;
        let t = 0.3;
        let rpm = 60.0;
        let probe = model(&SimParams::default(), rpm);
        let _ = probe;
        // Shaft angle at t in check_jacobian's profile (speed 60 → 120 RPM over 1 s).
        let w0 = rpm * crate::sim::profile::RPM;
        let theta_s = w0 * t + 0.5 * w0 * t * t;
        let half = std::f64::consts::FRAC_PI_2;
        let cases = [
            (FaultSite::OuterRace, -half + 0.01, Drive::Velocity),
            (
                FaultSite::InnerRace,
                -half - theta_s + 0.01,
                Drive::Velocity,
            ),
            (
                FaultSite::InnerRace,
                -half - w0 * t + 0.01,
                Drive::Torque {
                    rotational_damping_n_m_s: 0.05,
                },
            ),
            (FaultSite::Ball, -half + 0.01, Drive::Velocity),
        ];
        for (site, centre, drive) in cases {
            let mut p = SimParams {
                spall_edge: SpallEdge::Ramp { fraction: 1.0 },
                drive,
                ..SimParams::default()
            };
            let mut f = Fault::reference(site);
            f.position_rad = centre;
            f.depth_m = 0.2e-6;
            p.faults.push(f);
            let mut y = perturbed_running_state(&p, rpm);
            if let Drive::Torque { .. } = drive {
                // The torque-driven shaft angle is a state: put it at w0·t.
                let nq = 7 + 3 * p.balls + 1;
                y[nq - 1] = w0 * t;
            }
            // The ball sits on the ramp: depth strictly between 0 and full.
            let m = model(&p, rpm);
            let info = m.depth_at(
                0,
                if site == FaultSite::InnerRace {
                    Race::Inner
                } else {
                    Race::Outer
                },
                &y[..m.positions()],
                {
                    let th = if let Drive::Torque { .. } = drive {
                        w0 * t
                    } else {
                        theta_s
                    };
                    [th.cos(), th.sin()]
                },
            );
            assert!(
                info.depth_m > 0.0 && info.depth_m < 0.2e-6,
                "{site:?}: {info:?}"
            );
            check_jacobian(&p, rpm, &y, t);
        }
    }

    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let mut p = SimParams::default();
        p.faults.push(Fault::reference(FaultSite::OuterRace));
        let y = perturbed_running_state(&p, 60.0);
        check_jacobian(&p, 60.0, &y, 0.3);
        let p = SimParams {
            contact_damping_law: ContactDamping::HuntCrossley { chi_s_per_m: 1.5 },
            traction_law: TractionLaw::LoadDependent {
                friction_coefficient: 0.05,
                creep_speed_m_s: 1e-3,
            },
            drive: Drive::Torque {
                rotational_damping_n_m_s: 0.05,
            },
            ..SimParams::default()
        };
        let y = perturbed_running_state(&p, 60.0);
        check_jacobian(&p, 60.0, &y, 0.3);
    }
}
