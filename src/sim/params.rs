//! Every parameter of the dynamic bearing model, with the paper's values as defaults.
//!
//! Sources of the defaults:
//! - Table I of the paper (masses, stiffnesses and dampings of ball, pedestal, cage with pin
//!   and shaft) and section V (ball radius 2 mm, pitch diameter 34 mm, N = 8, pre-compression
//!   0.2 µm, contact angle 0, spall depth 1 mm over 0.05 rad).
//! - SIMULATOR-NOTES (the resolutions of the paper's gaps): R_f = 100 N·s/m (item 4); inertias
//!   J_ball = 2/5 m r², J_cage = m r_m², J_shaft = ½ m r_i² (item 10); gravity reading "the
//!   shaft weight goes through the balls" (item 6); spall depth min(C_d, geometric limit)
//!   (item 3); fault placement in the load zone (item 13); solver tolerances ("What the
//!   numerics demand").
//!
//! Known oddities kept on purpose (the notes explain them): the ball mass 8.37e-5 kg is light
//! for a 2 mm-radius steel ball (2.6e-4 kg, item 9), and the ball contact damping equals the
//! shaft damping (item 5), which makes the ball translation the stiffest mode of the system.
//!
//! Conventions: SI units throughout; angles in radians, measured counter-clockwise from +x
//! with +y up (gravity along −y); the bottom of the bearing is at −π/2.
//!
//! Parameters can be read from TOML (`serde`): every field has a default, so a file names only
//! what it changes.
//!
//! ```
//! use angle_diag::sim::params::SimParams;
//! let p = SimParams::default();
//! p.validate().unwrap();
//! assert_eq!(p.balls, 8);
//! let q: SimParams = toml::from_str("balls = 9\nball_radius_m = 2.5e-3").unwrap();
//! assert_eq!(q.balls, 9);
//! assert_eq!(q.pitch_diameter_m, p.pitch_diameter_m);
//! ```

use serde::{Deserialize, Serialize};

use crate::bearing::FaultKind;
use crate::sim::SimError;

/// The surface a spall sits on (the simulator's own copy of [`FaultKind`], with serde both
/// ways, so that the diagnosis types stay untouched).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultSite {
    /// The stationary outer race.
    OuterRace,
    /// The rotating inner race.
    InnerRace,
    /// A rolling element.
    Ball,
}

impl From<FaultSite> for FaultKind {
    fn from(s: FaultSite) -> FaultKind {
        match s {
            FaultSite::OuterRace => FaultKind::OuterRace,
            FaultSite::InnerRace => FaultKind::InnerRace,
            FaultSite::Ball => FaultKind::Ball,
        }
    }
}

impl From<FaultKind> for FaultSite {
    fn from(k: FaultKind) -> FaultSite {
        match k {
            FaultKind::OuterRace => FaultSite::OuterRace,
            FaultKind::InnerRace => FaultSite::InnerRace,
            FaultKind::Ball => FaultSite::Ball,
        }
    }
}

/// Which rolling elements the bearing has; it sets the Hertz exponent n in P = K δ^n.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElementKind {
    /// Balls, point contact, n = 3/2.
    Ball,
    /// Rollers, line contact, n = 10/9.
    Roller,
}

impl ElementKind {
    /// The load–deflection exponent n (paper Eq. 8, Harris).
    pub fn exponent(self) -> f64 {
        match self {
            ElementKind::Ball => 1.5,
            ElementKind::Roller => 10.0 / 9.0,
        }
    }
}

/// How the normal contact force is damped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "law")]
pub enum ContactDamping {
    /// P = K δ^n + R_ball δ̇ (the paper's R element), clamped at ≥ 0.
    Linear,
    /// Hunt–Crossley: P = K δ^n (1 + χ δ̇), clamped at ≥ 0.
    HuntCrossley {
        /// χ, s/m. A restitution e at impact speed v gives χ ≈ 3(1 − e)/(2v); 1.5 s/m is e = 0.9
        /// at 0.1 m/s.
        chi_s_per_m: f64,
    },
}

/// The traction law at the ball–race contacts (switched off when the contact opens).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "law")]
pub enum TractionLaw {
    /// Viscous traction F_t = R_f · slip speed (paper Eq. 7).
    Viscous,
    /// Load-dependent friction F_t = μ P tanh(slip / v₀) (SIMULATOR-NOTES item 4): it lets slip
    /// grow at low speed, which viscous traction cannot.
    LoadDependent {
        /// Friction coefficient μ, dimensionless (0.05 for a lubricated steel contact).
        friction_coefficient: f64,
        /// Creep speed v₀ at which the friction saturates, m/s (1e-4).
        creep_speed_m_s: f64,
    },
}

/// How gravity loads the bearing (SIMULATOR-NOTES item 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GravityReading {
    /// The shaft anchor carries no static load: the shaft weight goes through the balls into the
    /// pedestal, giving the load zone at the bottom that the paper discusses. The default.
    ShaftThroughBalls,
    /// Every spring is at rest at zero displacement: the pedestal hangs from the stiff shaft
    /// spring through the balls (load zone at the top).
    AllSpringsAtRest,
    /// Each weight goes into its own support; the bearing carries only the ball and cage
    /// weights.
    OwnSupports,
}

/// How deep a ball drops into a spall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthMode {
    /// min(C_d, the geometric limit of a circle in a notch). The default (notes item 3).
    GeometricLimit,
    /// The paper's literal depth C_d (Eqs. 11–12).
    Literal,
}

/// The shape of a spall's edges (SIMULATOR-NOTES item 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "shape")]
pub enum SpallEdge {
    /// The paper's step: the full depth applies as soon as the contact normal enters the window.
    /// Entry and exit are speed-independent "impacts", visible even at 1 RPM. The default.
    Step,
    /// A linear ramp in cos(angle from the centre): the depth grows from 0 at the edge to full
    /// depth `fraction` × half-width inside it. Smooth edges make the hits at 1 RPM almost
    /// quasi-static (the notes warn of this); the Jacobian includes the ramp's slope.
    /// Cost: at 1 RPM the ball rides the ramp for about a second at near-zero deflection,
    /// where the Hertz law is not smooth and the contact opens and closes often. That used to
    /// cost a cascade of event rejections per crossing (29 s of the paper scenario took 44 s of
    /// wall time); with the events located on the dense output it takes fewer steps than the
    /// step edges (4 149 against 6 847 for those 29 s at 20 kHz), though the output samples
    /// cost more, because the depth varies inside a step.
    Ramp {
        /// Part of the half-width taken by each ramp, in (0, 1].
        fraction: f64,
    },
}

/// How the shaft is driven.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "mode")]
pub enum Drive {
    /// The shaft angle and speed are prescribed by the speed profile (paper Fig. 5, SF: ω).
    Velocity,
    /// A torque source and a rotational damping (paper section IV.A): the applied torque is
    /// c · ω_profile(t), so the speed emerges and approaches the profile speed less the losses.
    Torque {
        /// Rotational damping c, N·m·s/rad. Default 0.05.
        rotational_damping_n_m_s: f64,
    },
}

/// One localised fault (a spall).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fault {
    /// Which surface carries the spall.
    pub kind: FaultSite,
    /// Angle of the spall centre, rad: outer race in the fixed frame; inner race on the shaft
    /// at shaft angle 0; ball in the ball's body frame at spin angle 0.
    pub position_rad: f64,
    /// Angular width of the spall on its own surface, rad. Default 0.05.
    pub width_rad: f64,
    /// Spall depth C_d, m. Default 1e-3 (the paper's 1 mm).
    pub depth_m: f64,
    /// For a ball fault, which ball (0-based; ball 0 starts at the bottom). Ignored otherwise.
    pub ball: usize,
}

impl Fault {
    /// The reference placement of each kind, so that the paper's scenario shows at least two
    /// loaded hit groups (notes item 13). The outer and the ball spall sit in the load zone at
    /// the bottom, a little ahead of ball 0 in the sense of positive rotation. The inner spall
    /// turns with the shaft and is 80.5° further round the bearing at every hit, so it starts
    /// 60° before the bottom (at −150°): in the paper's 144° stroke it then meets ball 7 at a
    /// shaft angle of about 27° (contact 33° before the bottom) and ball 0 at about 107°
    /// (contact 47° past it), both inside the load zone.
    pub fn reference(kind: FaultSite) -> Fault {
        let half = std::f64::consts::FRAC_PI_2;
        let width_rad = 0.05;
        // Leading edge 5 mrad ahead of the ball; the outer spall is met by the ball moving at cage
        // speed, the inner spall (moving faster than the cage) catches the ball from behind, and
        // the ball spall turns with the spin, which runs opposite to the shaft.
        let lead = 0.005;
        let position_rad = match kind {
            FaultSite::OuterRace => -half + lead + width_rad / 2.0,
            FaultSite::InnerRace => -150f64.to_radians(),
            FaultSite::Ball => -half + lead + width_rad / 2.0,
        };
        Fault {
            kind,
            position_rad,
            width_rad,
            depth_m: 1e-3,
            ball: 0,
        }
    }
}

/// All parameters of the simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// Number of rolling elements N. Default 8.
    pub balls: usize,
    /// Rolling-element radius r_b, m. Default 2e-3.
    pub ball_radius_m: f64,
    /// Pitch diameter D, m (diameter of the circle through the ball centres). Default 34e-3.
    pub pitch_diameter_m: f64,
    /// Total interference per ball δ_p, m, applied through r_o = r_i + 2 r_b − δ_p. Default 0.2e-6.
    pub pre_compression_m: f64,
    /// Balls or rollers (Hertz exponent 3/2 or 10/9). Default balls.
    pub element: ElementKind,
    /// Ball mass m_b, kg. Default 8.37e-5 (Table I).
    pub ball_mass_kg: f64,
    /// Hertz load–deflection factor K_ball, N/m^n (N/m^1.5 for balls). Default 9.92e9.
    pub contact_stiffness: f64,
    /// Contact damping R_ball, N·s/m (linear law). Default 1376.8 (Table I).
    pub contact_damping_n_s_per_m: f64,
    /// Contact damping law. Default linear.
    pub contact_damping_law: ContactDamping,
    /// Viscous traction coefficient R_f, N·s/m. Default 100 (notes item 4).
    pub traction_n_s_per_m: f64,
    /// Traction law. Default viscous.
    pub traction_law: TractionLaw,
    /// Pedestal (with outer race) mass, kg. Default 12.638.
    pub pedestal_mass_kg: f64,
    /// Pedestal support stiffness, N/m, in x and y. Default 15.1e6.
    pub pedestal_stiffness_n_per_m: f64,
    /// Pedestal support damping, N·s/m. Default 2210.7.
    pub pedestal_damping_n_s_per_m: f64,
    /// Cage mass, kg. Default 0.05.
    pub cage_mass_kg: f64,
    /// Cage pin stiffness K_joint, N/m (isotropic, per pin). Default 1e5.
    pub pin_stiffness_n_per_m: f64,
    /// Cage pin damping R_joint, N·s/m. Default 100.
    pub pin_damping_n_s_per_m: f64,
    /// Shaft (with inner race) mass, kg. Default 6.2638.
    pub shaft_mass_kg: f64,
    /// Shaft support (bending) stiffness, N/m. Default 7.42e8.
    pub shaft_stiffness_n_per_m: f64,
    /// Shaft support damping, N·s/m. Default 1376.8.
    pub shaft_damping_n_s_per_m: f64,
    /// Ball spin inertia, kg·m²; `None` means 2/5 m_b r_b². Default `None`.
    pub ball_inertia_kg_m2: Option<f64>,
    /// Cage inertia, kg·m²; `None` means m_cage (D/2)² (thin ring). Default `None`.
    pub cage_inertia_kg_m2: Option<f64>,
    /// Shaft inertia, kg·m²; `None` means ½ m_shaft r_i². Default `None`.
    pub shaft_inertia_kg_m2: Option<f64>,
    /// Gravitational acceleration, m/s² (acts along −y). Default 9.81.
    pub gravity_m_s2: f64,
    /// How gravity loads the bearing. Default: the shaft weight goes through the balls.
    pub gravity_reading: GravityReading,
    /// External radial load on the shaft, N, as (x, y); (0, −100) pushes down. Default (0, 0).
    pub external_load_n: [f64; 2],
    /// The faults, any combination. Default: none.
    pub faults: Vec<Fault>,
    /// Spall depth rule. Default geometric limit.
    pub depth_mode: DepthMode,
    /// Spall edge shape. Default the paper's step.
    pub spall_edge: SpallEdge,
    /// Shaft drive. Default velocity-driven.
    pub drive: Drive,
    /// Output sample rate, Hz. Default 50 000.
    pub sample_rate_hz: f64,
    /// RMS of the Gaussian noise added to the acceleration outputs, m/s². Default 0.
    pub noise_rms_m_s2: f64,
    /// Potentiometer gain, V per degree of shaft angle. Default 10/360 (10 V per turn).
    pub pot_gain_v_per_deg: f64,
    /// Potentiometer output at shaft angle 0, V. Default 5.
    pub pot_offset_v: f64,
    /// RMS of the potentiometer's own Gaussian noise, V. Default 1e-3.
    pub pot_noise_rms_v: f64,
    /// Seed of the measurement-noise generator (ChaCha8). Default 1.
    pub seed: u64,
    /// Solver relative tolerance. Default 1e-5.
    pub rtol: f64,
    /// Absolute tolerance on positions, m. Default 1e-11.
    pub atol_position_m: f64,
    /// Absolute tolerance on translational velocities, m/s. Default 1e-8.
    pub atol_velocity_m_s: f64,
    /// Absolute tolerance on angles (cage, ball spin, shaft), rad. Default 1e-8.
    pub atol_angle_rad: f64,
    /// Absolute tolerance on angular velocities, rad/s. Default 1e-5.
    pub atol_spin_rad_s: f64,
    /// Step length below which a step crossing a contact or spall-edge event is accepted, s.
    /// Default 1e-8.
    pub event_step_s: f64,
    /// Largest solver step, s. Default 1e-2 (at 1 RPM a quiet stretch needs no smaller step;
    /// 1e-3 gives the same pedestal acceleration to 4e-6 relative rms with 4× the steps).
    pub max_step_s: f64,
    /// Work budget: the solver gives up after this many step attempts, with a typed error that
    /// carries the time reached and a summary of the state. Default 50 000 000 (far beyond the
    /// paper's scenario, about 33 000).
    pub max_solver_attempts: u64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            balls: 8,
            ball_radius_m: 2e-3,
            pitch_diameter_m: 34e-3,
            pre_compression_m: 0.2e-6,
            element: ElementKind::Ball,
            ball_mass_kg: 8.37e-5,
            contact_stiffness: 9.92e9,
            contact_damping_n_s_per_m: 1376.8,
            contact_damping_law: ContactDamping::Linear,
            traction_n_s_per_m: 100.0,
            traction_law: TractionLaw::Viscous,
            pedestal_mass_kg: 12.638,
            pedestal_stiffness_n_per_m: 15.1e6,
            pedestal_damping_n_s_per_m: 2210.7,
            cage_mass_kg: 0.05,
            pin_stiffness_n_per_m: 1e5,
            pin_damping_n_s_per_m: 100.0,
            shaft_mass_kg: 6.2638,
            shaft_stiffness_n_per_m: 7.42e8,
            shaft_damping_n_s_per_m: 1376.8,
            ball_inertia_kg_m2: None,
            cage_inertia_kg_m2: None,
            shaft_inertia_kg_m2: None,
            gravity_m_s2: 9.81,
            gravity_reading: GravityReading::ShaftThroughBalls,
            external_load_n: [0.0, 0.0],
            faults: Vec::new(),
            depth_mode: DepthMode::GeometricLimit,
            spall_edge: SpallEdge::Step,
            drive: Drive::Velocity,
            sample_rate_hz: 50_000.0,
            noise_rms_m_s2: 0.0,
            pot_gain_v_per_deg: 10.0 / 360.0,
            pot_offset_v: 5.0,
            pot_noise_rms_v: 1e-3,
            seed: 1,
            rtol: 1e-5,
            atol_position_m: 1e-11,
            atol_velocity_m_s: 1e-8,
            atol_angle_rad: 1e-8,
            atol_spin_rad_s: 1e-5,
            event_step_s: 1e-8,
            max_step_s: 1e-2,
            max_solver_attempts: 50_000_000,
        }
    }
}

/// Lowest accepted output sample rate, Hz: twice the shaft mode (1.75 kHz) with margin, so the
/// ringing the diagnosis looks for is not aliased.
pub const MIN_SAMPLE_RATE_HZ: f64 = 4000.0;

impl SimParams {
    /// The same model without the two discontinuities that let a contact chatter (see
    /// [`crate::sim::SimError::Chattering`]): a ramped spall edge over 10⁻⁶ of the half-width
    /// instead of the step, and Hunt–Crossley damping (χ = 1.5 s/m) instead of linear damping.
    pub fn regularised(&self) -> SimParams {
        SimParams {
            spall_edge: SpallEdge::Ramp { fraction: 1e-6 },
            contact_damping_law: ContactDamping::HuntCrossley { chi_s_per_m: 1.5 },
            ..self.clone()
        }
    }

    /// Inner-race contact radius r_i = D/2 − r_b + δ_p/2, m (the pre-compression is shared
    /// between the two contacts, so a ball on the pitch circle has δ_p/2 at each).
    pub fn inner_race_radius_m(&self) -> f64 {
        self.pitch_diameter_m / 2.0 - self.ball_radius_m + self.pre_compression_m / 2.0
    }

    /// Outer-race contact radius r_o = r_i + 2 r_b − δ_p, m (paper, after Eq. 10).
    pub fn outer_race_radius_m(&self) -> f64 {
        self.inner_race_radius_m() + 2.0 * self.ball_radius_m - self.pre_compression_m
    }

    /// Ball spin inertia, kg·m².
    pub fn ball_inertia(&self) -> f64 {
        self.ball_inertia_kg_m2
            .unwrap_or(0.4 * self.ball_mass_kg * self.ball_radius_m.powi(2))
    }

    /// Cage inertia, kg·m².
    pub fn cage_inertia(&self) -> f64 {
        self.cage_inertia_kg_m2
            .unwrap_or(self.cage_mass_kg * (self.pitch_diameter_m / 2.0).powi(2))
    }

    /// Shaft inertia, kg·m².
    pub fn shaft_inertia(&self) -> f64 {
        self.shaft_inertia_kg_m2
            .unwrap_or(0.5 * self.shaft_mass_kg * self.inner_race_radius_m().powi(2))
    }

    /// The bearing geometry of the diagnosis side (for characteristic angles).
    pub fn geometry(&self) -> Result<crate::bearing::BearingGeometry, SimError> {
        crate::bearing::BearingGeometry::new(
            self.balls as u32,
            2.0 * self.ball_radius_m,
            self.pitch_diameter_m,
            0.0,
        )
        .map_err(SimError::Geometry)
    }

    /// Checks every parameter; the first problem found is returned.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.balls < 3 || self.balls > 64 {
            return Err(SimError::Setting {
                name: "balls",
                value: self.balls.to_string(),
                expected: "between 3 and 64",
            });
        }
        let positive: [(&'static str, f64); 18] = [
            ("ball_radius_m", self.ball_radius_m),
            ("pitch_diameter_m", self.pitch_diameter_m),
            ("ball_mass_kg", self.ball_mass_kg),
            ("contact_stiffness", self.contact_stiffness),
            ("pedestal_mass_kg", self.pedestal_mass_kg),
            (
                "pedestal_stiffness_n_per_m",
                self.pedestal_stiffness_n_per_m,
            ),
            ("cage_mass_kg", self.cage_mass_kg),
            ("pin_stiffness_n_per_m", self.pin_stiffness_n_per_m),
            ("shaft_mass_kg", self.shaft_mass_kg),
            ("shaft_stiffness_n_per_m", self.shaft_stiffness_n_per_m),
            ("ball_inertia_kg_m2", self.ball_inertia()),
            ("cage_inertia_kg_m2", self.cage_inertia()),
            ("shaft_inertia_kg_m2", self.shaft_inertia()),
            ("sample_rate_hz", self.sample_rate_hz),
            ("rtol", self.rtol),
            ("atol_position_m", self.atol_position_m),
            ("event_step_s", self.event_step_s),
            ("max_step_s", self.max_step_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::NotPositive { name, value: v });
            }
        }
        let non_negative: [(&'static str, f64); 10] = [
            ("pre_compression_m", self.pre_compression_m),
            ("contact_damping_n_s_per_m", self.contact_damping_n_s_per_m),
            ("traction_n_s_per_m", self.traction_n_s_per_m),
            (
                "pedestal_damping_n_s_per_m",
                self.pedestal_damping_n_s_per_m,
            ),
            ("pin_damping_n_s_per_m", self.pin_damping_n_s_per_m),
            ("shaft_damping_n_s_per_m", self.shaft_damping_n_s_per_m),
            ("gravity_m_s2", self.gravity_m_s2),
            ("noise_rms_m_s2", self.noise_rms_m_s2),
            ("pot_noise_rms_v", self.pot_noise_rms_v),
            ("atol_velocity_m_s", self.atol_velocity_m_s),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::Negative { name, value: v });
            }
        }
        for (name, v) in [
            ("atol_velocity_m_s", self.atol_velocity_m_s),
            ("atol_angle_rad", self.atol_angle_rad),
            ("atol_spin_rad_s", self.atol_spin_rad_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::NotPositive { name, value: v });
            }
        }
        if self.max_solver_attempts == 0 {
            return Err(SimError::Setting {
                name: "max_solver_attempts",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        if self.rtol >= 0.1 {
            return Err(SimError::Setting {
                name: "rtol",
                value: self.rtol.to_string(),
                expected: "below 0.1",
            });
        }
        if 2.0 * self.ball_radius_m >= self.pitch_diameter_m {
            return Err(SimError::BallTooLarge {
                ball_diameter_m: 2.0 * self.ball_radius_m,
                pitch_diameter_m: self.pitch_diameter_m,
            });
        }
        if self.pre_compression_m >= 0.1 * self.ball_radius_m {
            return Err(SimError::Setting {
                name: "pre_compression_m",
                value: self.pre_compression_m.to_string(),
                expected: "well below the ball radius (< 0.1 r_b)",
            });
        }
        if self.sample_rate_hz < MIN_SAMPLE_RATE_HZ {
            return Err(SimError::SampleRateTooLow {
                sample_rate_hz: self.sample_rate_hz,
                min_hz: MIN_SAMPLE_RATE_HZ,
            });
        }
        if !(self.external_load_n.iter().all(|v| v.is_finite())) {
            return Err(SimError::Setting {
                name: "external_load_n",
                value: format!("{:?}", self.external_load_n),
                expected: "finite numbers",
            });
        }
        if !(self.pot_gain_v_per_deg.is_finite() && self.pot_offset_v.is_finite()) {
            return Err(SimError::Setting {
                name: "pot_gain_v_per_deg / pot_offset_v",
                value: format!("{} / {}", self.pot_gain_v_per_deg, self.pot_offset_v),
                expected: "finite numbers",
            });
        }
        match self.contact_damping_law {
            ContactDamping::Linear => {}
            ContactDamping::HuntCrossley { chi_s_per_m } => {
                if !(chi_s_per_m.is_finite() && chi_s_per_m >= 0.0) {
                    return Err(SimError::Negative {
                        name: "contact_damping_law.chi_s_per_m",
                        value: chi_s_per_m,
                    });
                }
            }
        }
        match self.traction_law {
            TractionLaw::Viscous => {}
            TractionLaw::LoadDependent {
                friction_coefficient,
                creep_speed_m_s,
            } => {
                if !(friction_coefficient.is_finite() && friction_coefficient >= 0.0) {
                    return Err(SimError::Negative {
                        name: "traction_law.friction_coefficient",
                        value: friction_coefficient,
                    });
                }
                if !(creep_speed_m_s.is_finite() && creep_speed_m_s > 0.0) {
                    return Err(SimError::NotPositive {
                        name: "traction_law.creep_speed_m_s",
                        value: creep_speed_m_s,
                    });
                }
            }
        }
        if let SpallEdge::Ramp { fraction } = self.spall_edge {
            if !(fraction.is_finite() && fraction > 0.0 && fraction <= 1.0) {
                return Err(SimError::Setting {
                    name: "spall_edge.fraction",
                    value: fraction.to_string(),
                    expected: "a fraction in (0, 1]",
                });
            }
        }
        if let Drive::Torque {
            rotational_damping_n_m_s,
        } = self.drive
        {
            if !(rotational_damping_n_m_s.is_finite() && rotational_damping_n_m_s > 0.0) {
                return Err(SimError::NotPositive {
                    name: "drive.rotational_damping_n_m_s",
                    value: rotational_damping_n_m_s,
                });
            }
        }
        for (index, f) in self.faults.iter().enumerate() {
            if !(f.width_rad.is_finite() && f.width_rad > 0.0 && f.width_rad < 1.0) {
                return Err(SimError::FaultWidth {
                    index,
                    width_rad: f.width_rad,
                });
            }
            if !(f.depth_m.is_finite() && f.depth_m > 0.0) {
                return Err(SimError::FaultDepth {
                    index,
                    depth_m: f.depth_m,
                });
            }
            if !f.position_rad.is_finite() {
                return Err(SimError::Setting {
                    name: "faults.position_rad",
                    value: f.position_rad.to_string(),
                    expected: "a finite angle",
                });
            }
            if f.kind == FaultSite::Ball && f.ball >= self.balls {
                return Err(SimError::FaultBall {
                    index,
                    ball: f.ball,
                    balls: self.balls,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_table_one() {
        let p = SimParams::default();
        p.validate().unwrap();
        assert_eq!(p.pedestal_mass_kg, 12.638);
        assert!((p.outer_race_radius_m() - p.inner_race_radius_m() - 4e-3 + 0.2e-6).abs() < 1e-15);
        // J_ball = 2/5 m r²
        assert!((p.ball_inertia() - 0.4 * 8.37e-5 * 4e-6).abs() < 1e-20);
    }

    #[test]
    fn invalid_parameters_name_the_field_and_value() {
        let mut p = SimParams {
            ball_mass_kg: -1.0,
            ..SimParams::default()
        };
        assert_eq!(
            p.validate(),
            Err(SimError::NotPositive {
                name: "ball_mass_kg",
                value: -1.0
            })
        );
        p = SimParams {
            ball_radius_m: 17e-3,
            ..SimParams::default()
        };
        assert!(matches!(p.validate(), Err(SimError::BallTooLarge { .. })));
        p = SimParams::default();
        p.faults.push(Fault {
            width_rad: 0.0,
            ..Fault::reference(FaultSite::OuterRace)
        });
        assert!(matches!(
            p.validate(),
            Err(SimError::FaultWidth { index: 0, .. })
        ));
        p = SimParams {
            sample_rate_hz: 1000.0,
            ..SimParams::default()
        };
        assert!(matches!(
            p.validate(),
            Err(SimError::SampleRateTooLow { .. })
        ));
        p = SimParams::default();
        p.faults.push(Fault {
            ball: 8,
            ..Fault::reference(FaultSite::Ball)
        });
        assert!(matches!(p.validate(), Err(SimError::FaultBall { .. })));
    }

    #[test]
    fn toml_round_trip_and_unknown_fields() {
        let mut p = SimParams::default();
        p.faults.push(Fault::reference(FaultSite::InnerRace));
        p.drive = Drive::Torque {
            rotational_damping_n_m_s: 0.1,
        };
        let text = toml::to_string(&p).unwrap();
        let q: SimParams = toml::from_str(&text).unwrap();
        assert_eq!(p, q);
        assert!(toml::from_str::<SimParams>("bals = 3").is_err());
    }
}
