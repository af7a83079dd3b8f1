//! An adaptive RODAS4 Rosenbrock integrator for stiff ODEs, with dense output, exact stops at
//! breakpoints, event-aware step rejection and work counters.
//!
//! # Method
//!
//! RODAS4 is the 6-stage, order-4(3), L-stable and stiffly accurate Rosenbrock method of
//! Hairer and Wanner (*Solving Ordinary Differential Equations II*, 2nd ed., Springer 1996,
//! section IV.7, Table 7.2 and the code `rodas.f`, coefficient set `METH = 1`). With
//! E = 1/(hγ) I − J, J = ∂f/∂y at the start of the step and f_t = ∂f/∂t, each stage solves
//!
//! ```text
//! E u_i = f(t0 + α_i h, y0 + Σ_{j<i} a_ij u_j) + Σ_{j<i} (c_ij / h) u_j + γ_i h f_t
//! ```
//!
//! The solution is y1 = y0 + Σ_{j≤5} a_6j u_j + u_6 (stiffly accurate: the last stage
//! evaluates at the new point), and u_6 itself is the embedded error estimate. The error norm
//! is the root-mean-square of u_6,i / (atol_i + rtol · max(|y0,i|, |y1,i|)), and the step
//! size follows h_new = h · clamp(0.9 · err^(−1/4), 0.2, 6).
//!
//! Dense output is the method's own third-order continuous extension (`rodas.f`, `CONTRO`):
//!
//! ```text
//! y(t0 + s h) = (1 − s) y0 + s (y1 + (1 − s) (q1 + s q2)),  q_k = Σ_i d_ki u_i
//! ```
//!
//! # Conventions
//!
//! - The Jacobian is supplied by the problem, dense, row-major in an `nalgebra` matrix. It is
//!   evaluated once per step attempt (at the start of the step) and factorised once per attempt.
//! - Breakpoints (times where f is discontinuous, such as speed-profile steps) are hit exactly:
//!   a step never crosses one, so the next step starts with a fresh Jacobian.
//! - Events: a problem may expose switching functions g(t, y) whose sign says which contact
//!   set is active. When a step that passed the error test ends with another sign pattern than
//!   it started with, the first change is located by bisection on the step's dense output (to
//!   a quarter of [`Rodas4Options::event_step_s`]); the step is rejected and retried to end
//!   just past that change. A step whose pattern changes only within its last `event_step_s`
//!   is accepted, so the Jacobian (taken at the start of the step) matches the active set
//!   everywhere but in that sliver. After such an event step the solver resumes with the step
//!   size that first met the event rather than growing back from the short step.
//! - Chattering: where the right-hand side jumps across a switching surface and both sides push
//!   the state back onto it (a Filippov sliding mode: a ball sitting on a step-edged spall's
//!   rim, or a contact that closes at zero load under linear damping), no step longer than a
//!   rounding error passes the error test and the pattern flips back and forth at every step.
//!   The solver watches [`Rodas4Options::chatter_attempts`] attempts in 25 windows: when each
//!   window advances less than `event_step_s / 100` per attempt on average while some
//!   switching function changes sign on 1 % of its attempts or more, it stops with
//!   [`SolverError::Chattering`], naming those functions, instead of spending the whole
//!   attempt budget at a crawl. On the case that showed it (a ball on an inner-race spall's
//!   step edge at a reversal, linear damping) the crawl was 2.5e-11 s per attempt, hours of
//!   wall time for the milliseconds the ball sat there. Regularised contacts (a ramped edge,
//!   Hunt–Crossley damping) pass the same spot at 2e-11 to 1e-8 s per attempt, but only for a
//!   few windows in a row, so they are let through.
//!
//! # Why hand-written
//!
//! The Rust ODE crates with Rosenbrock methods either lack dense output, breakpoint stops or
//! event-aware rejection, or bring large dependency trees; the method is 200 lines. The linear
//! algebra is `nalgebra`'s LU with partial pivoting.
//!
//! # Example
//!
//! ```
//! use angle_diag::sim::integrator::{OdeProblem, Rodas4, Rodas4Options};
//! use nalgebra::DMatrix;
//!
//! /// y' = −50 (y − cos t): stiff relaxation towards cos t.
//! struct Relax;
//! impl OdeProblem for Relax {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = -50.0 * (y[0] - t.cos()); }
//!     fn jacobian(&self, t: f64, _y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]) {
//!         jac[(0, 0)] = -50.0;
//!         dfdt[0] = -50.0 * t.sin();
//!     }
//! }
//! let mut solver = Rodas4::new(Rodas4Options::with_tolerances(1e-8, vec![1e-10]), 1).unwrap();
//! let mut y = vec![1.0];
//! let stats = solver.solve(&Relax, 0.0, &mut y, 2.0, &[], |_seg| {}).unwrap();
//! // The exact solution: 2500/2501 cos t + 50/2501 sin t + e^{−50 t}/2501.
//! let exact = (2500.0 * 2f64.cos() + 50.0 * 2f64.sin()) / 2501.0;
//! assert!((y[0] - exact).abs() < 1e-7);
//! assert!(stats.steps > 0);
//! ```

// Index loops over several parallel buffers read more clearly than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use std::ops::ControlFlow;

use nalgebra::DMatrix;
use thiserror::Error;

use crate::sim::linsolve::StageSolver;

/// A system y' = f(t, y) with an exact Jacobian.
pub trait OdeProblem {
    /// Number of state components.
    fn dim(&self) -> usize;
    /// Writes f(t, y) into `dy`.
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]);
    /// Writes ∂f/∂y into `jac` (dim × dim, overwrite every entry) and ∂f/∂t into `dfdt`.
    fn jacobian(&self, t: f64, y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]);
    /// `Some(nq)` when the state is y = (q, v) with q' = v exactly (n = 2 nq), so that the
    /// Jacobian's top rows are [0, I] and the stage systems can be reduced to the positions
    /// ([`crate::sim::linsolve`]). `None` by default.
    fn second_order_positions(&self) -> Option<usize> {
        None
    }
    /// With [`OdeProblem::second_order_positions`], the block structure of the reduced stage
    /// matrix, for the arrowhead solver. `None` by default (dense).
    fn arrowhead_layout(&self) -> Option<crate::sim::linsolve::ArrowheadLayout> {
        None
    }
    /// Number of switching functions (0 by default).
    fn event_count(&self) -> usize {
        0
    }
    /// Writes the switching functions at (t, y) into `g`; the active set is their sign pattern.
    fn events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
}

/// Solver settings. Defaults follow SIMULATOR-NOTES ("What the numerics demand").
#[derive(Debug, Clone, PartialEq)]
pub struct Rodas4Options {
    /// Relative tolerance, dimensionless. Default 1e-5.
    pub rtol: f64,
    /// Absolute tolerance per component (one value, or one per component), in the component's
    /// unit. Default `[1e-8]`.
    pub atol: Vec<f64>,
    /// First step size, s; 0 picks h0 = 1e-6 · max(1, |t_end − t0|) capped by `max_step_s`.
    /// Default 0.
    pub initial_step_s: f64,
    /// Largest step, s. Default +∞.
    pub max_step_s: f64,
    /// Smallest step below which the solver gives up with [`SolverError::StepSizeTooSmall`],
    /// s. Default 1e-15.
    pub min_step_s: f64,
    /// Step length below which a step that changes the active set (an event crossing) is
    /// accepted, s. Default 1e-8.
    pub event_step_s: f64,
    /// Maximum number of step attempts per call of [`Rodas4::solve`]. Default 50 000 000.
    pub max_attempts: u64,
    /// The run of step attempts watched for chattering, in 25 windows: when every window
    /// advances less than `event_step_s / 100` per attempt while a switching function flips on
    /// 1 % of its attempts or more, the solver stops with [`SolverError::Chattering`].
    /// Default 500 000, about 15 s of the bearing model's work (an event located in the
    /// ordinary way takes a few attempts and flips its function once).
    pub chatter_attempts: u64,
}

impl Default for Rodas4Options {
    fn default() -> Self {
        Self {
            rtol: 1e-5,
            atol: vec![1e-8],
            initial_step_s: 0.0,
            max_step_s: f64::INFINITY,
            min_step_s: 1e-15,
            event_step_s: 1e-8,
            max_attempts: 50_000_000,
            chatter_attempts: 500_000,
        }
    }
}

impl Rodas4Options {
    /// Defaults with the given tolerances.
    pub fn with_tolerances(rtol: f64, atol: Vec<f64>) -> Self {
        Self {
            rtol,
            atol,
            ..Self::default()
        }
    }
}

/// Why the solver stopped or refused to start.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolverError {
    /// A setting is out of range.
    #[error("invalid solver setting {name} = {value}: {expected}")]
    Setting {
        /// Setting name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is expected.
        expected: &'static str,
    },
    /// The step size fell below the minimum.
    #[error("step size {step_s:e} s at t = {time_s} s fell below the minimum; the problem is too stiff or discontinuous here")]
    StepSizeTooSmall {
        /// Time at which the solver gave up, s.
        time_s: f64,
        /// The step size, s.
        step_s: f64,
    },
    /// The right-hand side or the state became NaN or infinite.
    #[error("state component {index} is not finite at t = {time_s} s")]
    NonFinite {
        /// Time of the last accepted step, s.
        time_s: f64,
        /// First non-finite component.
        index: usize,
    },
    /// The iteration matrix could not be factorised.
    #[error("the iteration matrix is singular at t = {time_s} s (step {step_s:e} s)")]
    Singular {
        /// Time, s.
        time_s: f64,
        /// Step, s.
        step_s: f64,
    },
    /// The step callback asked to stop.
    #[error("stopped by the caller at t = {time_s} s")]
    Interrupted {
        /// End of the last accepted step, s.
        time_s: f64,
    },
    /// The active set chatters: a sliding mode on a switching surface (see the module docs).
    #[error(
        "the active set chatters at t = {time_s} s: switching functions {events:?} flipped back \
         and forth while {attempts} step attempts advanced only {time_advanced_s:e} s (a \
         sliding mode on a discontinuity of the right-hand side)"
    )]
    Chattering {
        /// Time of the last accepted step, s.
        time_s: f64,
        /// Indices of the switching functions that changed sign on 1 % of the last window's
        /// attempts or more.
        events: Vec<usize>,
        /// The attempts watched ([`Rodas4Options::chatter_attempts`]).
        attempts: u64,
        /// The time they advanced, s: less than `attempts × event_step_s / 100`.
        time_advanced_s: f64,
    },
    /// Too many step attempts.
    #[error("gave up after {attempts} step attempts at t = {time_s} s")]
    TooManySteps {
        /// Time reached, s.
        time_s: f64,
        /// Attempts made.
        attempts: u64,
    },
}

/// Work counters of one or more `solve` calls.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: u64,
    /// Steps rejected by the error test.
    pub rejected: u64,
    /// Steps rejected because they crossed an event (a change of the active set).
    pub event_rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Jacobian evaluations.
    pub jacobian_evals: u64,
    /// LU factorisations.
    pub factorisations: u64,
}

impl SolverStats {
    /// Adds another run's counters.
    pub fn add(&mut self, o: &SolverStats) {
        self.steps += o.steps;
        self.rejected += o.rejected;
        self.event_rejected += o.event_rejected;
        self.rhs_evals += o.rhs_evals;
        self.jacobian_evals += o.jacobian_evals;
        self.factorisations += o.factorisations;
    }
}

/// One accepted step, with what is needed to interpolate inside it.
#[derive(Debug)]
pub struct StepSegment<'a> {
    /// Start time, s.
    pub t0: f64,
    /// End time, s.
    pub t1: f64,
    /// State at `t0`.
    pub y0: &'a [f64],
    /// State at `t1`.
    pub y1: &'a [f64],
    /// Switching functions at the start (empty when the problem has none).
    pub g0: &'a [f64],
    /// Switching functions at the end.
    pub g1: &'a [f64],
    q1: &'a [f64],
    q2: &'a [f64],
}

impl StepSegment<'_> {
    /// Writes the dense-output state at time `t` (t0 ≤ t ≤ t1) into `out`.
    pub fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.t1 - self.t0;
        let s = if h > 0.0 { (t - self.t0) / h } else { 1.0 };
        for i in 0..out.len() {
            out[i] = (1.0 - s) * self.y0[i]
                + s * (self.y1[i] + (1.0 - s) * (self.q1[i] + s * self.q2[i]));
        }
    }

    /// The dense-output value of component `i` at time `t`.
    pub fn component(&self, t: f64, i: usize) -> f64 {
        let h = self.t1 - self.t0;
        let s = if h > 0.0 { (t - self.t0) / h } else { 1.0 };
        (1.0 - s) * self.y0[i] + s * (self.y1[i] + (1.0 - s) * (self.q1[i] + s * self.q2[i]))
    }
}

// RODAS4 coefficients, Hairer & Wanner, rodas.f (METH = 1).
const GAMMA: f64 = 0.25;
const C2: f64 = 0.386;
const C3: f64 = 0.21;
const C4: f64 = 0.63;
const D1: f64 = 0.25;
const D2: f64 = -0.1043;
const D3: f64 = 0.1035;
const D4: f64 = -0.362_000_000_000_002_3e-1;
const A21: f64 = 0.1544e1;
const A31: f64 = 0.946_678_528_081_582_6;
const A32: f64 = 0.255_701_169_898_328_4;
const A41: f64 = 0.331_482_518_706_852_1e1;
const A42: f64 = 0.289_612_401_597_220_1e1;
const A43: f64 = 0.998_641_913_997_781_7;
const A51: f64 = 0.122_122_450_922_664_1e1;
const A52: f64 = 0.601_913_448_128_862_9e1;
const A53: f64 = 0.125_370_833_293_208_7e2;
const A54: f64 = -0.687_886_036_105_895;
const C21: f64 = -0.56688e1;
const C31: f64 = -0.243_009_335_683_387_5e1;
const C32: f64 = -0.206_359_915_709_191_5;
const C41: f64 = -0.107_352_905_815_137_5;
const C42: f64 = -0.959_456_225_102_335_5e1;
const C43: f64 = -0.204_702_861_480_961_6e2;
const C51: f64 = 0.749_644_331_396_764_7e1;
const C52: f64 = -0.102_468_043_146_435_2e2;
const C53: f64 = -0.339_999_035_281_990_5e2;
const C54: f64 = 0.117_089_089_320_616e2;
const C61: f64 = 0.808_324_679_592_152_2e1;
const C62: f64 = -0.798_113_298_806_489_3e1;
const C63: f64 = -0.315_215_943_287_437_1e2;
const C64: f64 = 0.163_193_054_312_313_6e2;
const C65: f64 = -0.605_881_823_883_405_4e1;
const DD21: f64 = 0.101_262_350_834_458_6e2;
const DD22: f64 = -0.748_799_587_761_016_7e1;
const DD23: f64 = -0.348_009_186_155_574_7e2;
const DD24: f64 = -0.799_277_170_756_882_3e1;
const DD25: f64 = 0.102_513_772_329_566_2e1;
const DD31: f64 = -0.676_280_339_280_125_3;
const DD32: f64 = 0.608_771_465_168_001_5e1;
const DD33: f64 = 0.164_308_432_089_247_8e2;
const DD34: f64 = 0.247_672_251_141_838_6e2;
const DD35: f64 = -0.659_438_912_571_687_2e1;

/// The RODAS4 solver with its work buffers, planned once for a problem size.
#[derive(Debug)]
pub struct Rodas4 {
    opts: Rodas4Options,
    n: usize,
    jac: DMatrix<f64>,
    dfdt: Vec<f64>,
    f0: Vec<f64>,
    fs: Vec<f64>,
    u: [Vec<f64>; 6],
    ytmp: Vec<f64>,
    y1: Vec<f64>,
    q1: Vec<f64>,
    q2: Vec<f64>,
    g0: Vec<f64>,
    g1: Vec<f64>,
    /// Switching functions and state at a trial time inside a step (event location).
    gtmp: Vec<f64>,
    /// Sign changes per switching function on the steps accepted in the current window of the
    /// chattering watch.
    flips: Vec<u64>,
    ydense: Vec<f64>,
    rhsb: Vec<f64>,
    linear: StageSolver,
    /// Step size to try next, carried between calls, s.
    next_step_s: f64,
}

impl Rodas4 {
    /// Plans a solver for problems of dimension `n`, validating the options.
    pub fn new(opts: Rodas4Options, n: usize) -> Result<Self, SolverError> {
        if !(opts.rtol.is_finite() && opts.rtol > 0.0 && opts.rtol < 1.0) {
            return Err(SolverError::Setting {
                name: "rtol",
                value: opts.rtol,
                expected: "0 < rtol < 1",
            });
        }
        if opts.atol.is_empty() || (opts.atol.len() != 1 && opts.atol.len() != n) {
            return Err(SolverError::Setting {
                name: "atol.len",
                value: opts.atol.len() as f64,
                expected: "one value, or one per state component",
            });
        }
        if let Some(&a) = opts.atol.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
            return Err(SolverError::Setting {
                name: "atol",
                value: a,
                expected: "positive and finite",
            });
        }
        for (name, v) in [
            ("event_step_s", opts.event_step_s),
            ("min_step_s", opts.min_step_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SolverError::Setting {
                    name,
                    value: v,
                    expected: "positive and finite",
                });
            }
        }
        if opts.chatter_attempts < CHATTER_WINDOWS {
            return Err(SolverError::Setting {
                name: "chatter_attempts",
                value: opts.chatter_attempts as f64,
                expected: "at least 25 (it is watched in 25 windows)",
            });
        }
        if opts.max_step_s.is_nan() || opts.max_step_s <= 0.0 {
            return Err(SolverError::Setting {
                name: "max_step_s",
                value: opts.max_step_s,
                expected: "positive",
            });
        }
        let v = || vec![0.0; n];
        Ok(Self {
            n,
            jac: DMatrix::zeros(n, n),
            dfdt: v(),
            f0: v(),
            fs: v(),
            u: [v(), v(), v(), v(), v(), v()],
            ytmp: v(),
            y1: v(),
            q1: v(),
            q2: v(),
            g0: Vec::new(),
            g1: Vec::new(),
            gtmp: Vec::new(),
            flips: Vec::new(),
            ydense: v(),
            rhsb: vec![0.0; n],
            linear: StageSolver::new(n, None),
            next_step_s: opts.initial_step_s,
            opts,
        })
    }

    /// The options in force.
    pub fn options(&self) -> &Rodas4Options {
        &self.opts
    }

    /// Integrates `problem` from `t0` to `t_end`, updating `y` in place, calling `on_step` for
    /// every accepted step, and never stepping across a time in `breakpoints` (any order; those
    /// outside (t0, t_end) are ignored). Returns this call's work counters.
    pub fn solve<P: OdeProblem + ?Sized>(
        &mut self,
        problem: &P,
        t0: f64,
        y: &mut [f64],
        t_end: f64,
        breakpoints: &[f64],
        mut on_step: impl FnMut(&StepSegment<'_>),
    ) -> Result<SolverStats, SolverError> {
        self.solve_controlled(problem, t0, y, t_end, breakpoints, |seg| {
            on_step(seg);
            ControlFlow::Continue(())
        })
    }

    /// [`Rodas4::solve`], with a callback that can stop the integration: when `on_step`
    /// returns `Break`, `y` holds the state at the end of that step and the call returns
    /// [`SolverError::Interrupted`] with its time.
    pub fn solve_controlled<P: OdeProblem + ?Sized>(
        &mut self,
        problem: &P,
        t0: f64,
        y: &mut [f64],
        t_end: f64,
        breakpoints: &[f64],
        mut on_step: impl FnMut(&StepSegment<'_>) -> ControlFlow<()>,
    ) -> Result<SolverStats, SolverError> {
        let n = self.n;
        assert_eq!(
            problem.dim(),
            n,
            "problem dimension differs from the planned solver"
        );
        assert_eq!(
            y.len(),
            n,
            "state length differs from the problem dimension"
        );
        let mut stats = SolverStats::default();
        if let Some(index) = y.iter().position(|v| !v.is_finite()) {
            return Err(SolverError::NonFinite { time_s: t0, index });
        }
        let mut stops: Vec<f64> = breakpoints
            .iter()
            .copied()
            .filter(|&b| b > t0 && b < t_end)
            .collect();
        stops.sort_by(f64::total_cmp);
        stops.push(t_end);
        let mut next_stop = 0usize;
        let positions = problem.second_order_positions();
        let layout = problem.arrowhead_layout();
        let planned = matches!(
            (&self.linear, positions, &layout),
            (
                StageSolver::Arrowhead(_) | StageSolver::Balls(_),
                Some(_),
                Some(_)
            ) | (StageSolver::Reduced(_), Some(_), None)
                | (StageSolver::Dense(_), None, _)
        );
        if !planned {
            self.linear = match (positions, layout) {
                (Some(nq), Some(l)) if 2 * nq == n => StageSolver::arrowhead(nq, l),
                _ => StageSolver::new(n, positions),
            };
        }
        let ne = problem.event_count();
        self.g0.resize(ne, 0.0);
        self.g1.resize(ne, 0.0);
        self.gtmp.resize(ne, 0.0);

        let mut t = t0;
        let mut h = if self.next_step_s > 0.0 {
            self.next_step_s
        } else {
            1e-6 * (t_end - t0).abs().max(1.0)
        }
        .min(self.opts.max_step_s);
        let mut attempts = 0u64;
        let mut need_jac = true;
        let mut fac_prev_rejected = false;
        // Gustafsson's predictive controller (Hairer & Wanner IV.8, rodas.f PRED): the last
        // accepted step and its error.
        let mut last_accepted: Option<(f64, f64)> = None;
        // The step size that first met the event being located, to resume with after it.
        let mut pre_event_step: Option<f64> = None;
        // Chattering watch, over windows of 1/CHATTER_WINDOWS of `chatter_attempts` attempts:
        // the time at the window's start, how often each switching function changed sign on
        // the steps accepted in it, and how many windows in a row crawled.
        let window = (self.opts.chatter_attempts / CHATTER_WINDOWS).max(1);
        let mut window_attempts = 0u64;
        let mut crawling_windows = 0u64;
        let mut window_start = t;
        let mut crawl_start = t;
        self.flips.clear();
        self.flips.resize(ne, 0);

        while t < t_end {
            while next_stop < stops.len() && stops[next_stop] <= t {
                next_stop += 1;
            }
            let stop = stops[next_stop.min(stops.len() - 1)];
            let mut hit_stop = false;
            if t + h >= stop || (stop - t - h) < 1e-12 * h {
                h = stop - t;
                hit_stop = true;
            }
            if h < self.opts.min_step_s {
                return Err(SolverError::StepSizeTooSmall {
                    time_s: t,
                    step_s: h,
                });
            }
            if attempts >= self.opts.max_attempts {
                // The budget is spent: `attempts` were made, none more is.
                return Err(SolverError::TooManySteps {
                    time_s: t,
                    attempts,
                });
            }
            attempts += 1;
            window_attempts += 1;
            if window_attempts > window {
                // The window is complete: did it crawl (advance less than event_step_s / 100 per
                // attempt) while some switching function flipped on 1 % of them or more?
                let slow = t - window_start < window as f64 * 1e-2 * self.opts.event_step_s;
                let often = (window / 100).max(2);
                if slow && self.flips.iter().any(|&c| c >= often) {
                    crawling_windows += 1;
                    if crawling_windows == CHATTER_WINDOWS {
                        return Err(SolverError::Chattering {
                            time_s: t,
                            events: (0..ne).filter(|&i| self.flips[i] >= often).collect(),
                            attempts: CHATTER_WINDOWS * window,
                            time_advanced_s: t - crawl_start,
                        });
                    }
                } else {
                    crawling_windows = 0;
                    crawl_start = t;
                }
                window_attempts = 1;
                window_start = t;
                self.flips.fill(0);
            }
            if need_jac {
                problem.rhs(t, y, &mut self.f0);
                stats.rhs_evals += 1;
                if let Some(index) = self.f0.iter().position(|v| !v.is_finite()) {
                    return Err(SolverError::NonFinite { time_s: t, index });
                }
                problem.jacobian(t, y, &mut self.jac, &mut self.dfdt);
                stats.jacobian_evals += 1;
                if ne > 0 {
                    problem.events(t, y, &mut self.g0);
                }
                need_jac = false;
            }
            // E = 1/(hγ) I − J, factorised once for the six stages.
            let fac = 1.0 / (h * GAMMA);
            stats.factorisations += 1;
            if !self.linear.factor(&self.jac, fac) {
                return Err(SolverError::Singular {
                    time_s: t,
                    step_s: h,
                });
            }
            // Stages at the end of a step that stops on a breakpoint see the left limit of f there:
            // problems are right-continuous, so the time is nudged one ulp to the left.
            let t_last = if hit_stop { prev_float(stop) } else { t + h };
            let ok = self.stages(problem, t, h, t_last, y, &mut stats);
            if !ok {
                // A non-finite stage: treat like a failed error test with a strong cut.
                stats.rejected += 1;
                h *= 0.1;
                fac_prev_rejected = true;
                continue;
            }
            // Error estimate: u6.
            let mut err = 0.0;
            for i in 0..n {
                let atol = if self.opts.atol.len() == 1 {
                    self.opts.atol[0]
                } else {
                    self.opts.atol[i]
                };
                let sk = atol + self.opts.rtol * y[i].abs().max(self.y1[i].abs());
                let r = self.u[5][i] / sk;
                err += r * r;
            }
            err = (err / n as f64).sqrt();
            if !err.is_finite() {
                stats.rejected += 1;
                h *= 0.1;
                fac_prev_rejected = true;
                continue;
            }
            let mut factor = (0.9 * err.powf(-0.25)).clamp(0.2, 6.0);
            if err > 1.0 {
                stats.rejected += 1;
                h *= factor;
                fac_prev_rejected = true;
                continue;
            }
            // Event check: does the end state have another active set than the start?
            let mut event_step = false;
            if ne > 0 {
                problem.events(t + h, &self.y1, &mut self.g1);
                if h <= self.opts.event_step_s && !same_pattern(&self.g0, &self.g1) {
                    event_step = true;
                } else if !same_pattern(&self.g0, &self.g1) {
                    // Where does the active set change? The step passed the error test, so its
                    // dense output is accurate up to the first change (the Jacobian matched the
                    // set until then): find the first change on it by bisection.
                    let eps = self.opts.event_step_s;
                    let (t_end, last) = (t + h, t + h - eps);
                    if self.pattern_at(problem, t, h, last, y) {
                        // The set changes only in the last event_step_s of the step: accept it,
                        // the Jacobian matched the active set everywhere else.
                        event_step = true;
                    } else {
                        // Bracket [a, b]: the set at a is the start's, at b it is not.
                        let (mut a, mut b) = (t, last);
                        while b - a > 0.25 * eps {
                            let m = 0.5 * (a + b);
                            if self.pattern_at(problem, t, h, m, y) {
                                a = m;
                            } else {
                                b = m;
                            }
                        }
                        stats.event_rejected += 1;
                        if pre_event_step.is_none() {
                            pre_event_step = Some(h);
                        }
                        // End just past the change, so the step is accepted as an event step
                        // and the next one starts in the new set.
                        h = (b - t + 0.5 * eps).min(t_end - t - 0.5 * eps);
                        continue;
                    }
                }
            }
            // Accept.
            stats.steps += 1;
            if ne > 0 {
                for (i, count) in self.flips.iter_mut().enumerate() {
                    if (self.g0[i] > 0.0) != (self.g1[i] > 0.0) {
                        *count += 1;
                    }
                }
            }
            let pre_event = pre_event_step.take();
            let t1 = if hit_stop { stop } else { t + h };
            {
                let seg = StepSegment {
                    t0: t,
                    t1,
                    y0: y,
                    y1: &self.y1,
                    g0: &self.g0,
                    g1: &self.g1,
                    q1: &self.q1,
                    q2: &self.q2,
                };
                if on_step(&seg).is_break() {
                    y.copy_from_slice(&self.y1);
                    return Err(SolverError::Interrupted { time_s: t1 });
                }
            }
            y.copy_from_slice(&self.y1);
            std::mem::swap(&mut self.g0, &mut self.g1);
            t = t1;
            need_jac = true;
            if let Some((h_acc, err_acc)) = last_accepted {
                let gus = (h / h_acc) * (err_acc / (err * err).max(1e-300)).powf(0.25) * 0.9;
                factor = factor.min(gus.clamp(0.2, 6.0));
            }
            last_accepted = Some((h, err.max(1e-2)));
            if fac_prev_rejected {
                // No growth right after a rejection (Hairer & Wanner IV.8).
                factor = factor.min(1.0);
            }
            fac_prev_rejected = false;
            if event_step {
                // The step was cut short to end at an event: its error says nothing about the
                // step the solution allows. Resume with the step that met the event, and
                // restart the predictive controller.
                let resume = pre_event.unwrap_or(h);
                last_accepted = None;
                h = resume.max(h).min(self.opts.max_step_s);
                if hit_stop {
                    h = (h * 0.5)
                        .max(self.next_step_s * 0.5)
                        .min(self.opts.max_step_s);
                }
                self.next_step_s = h;
            } else if !hit_stop {
                h = (h * factor).min(self.opts.max_step_s);
                self.next_step_s = h;
            } else {
                // After a breakpoint, restart from the step size that was working before it,
                // but cautiously (the derivative may have jumped).
                h = (self.next_step_s.max(h) * 0.5).min(self.opts.max_step_s);
            }
        }
        self.next_step_s = h;
        Ok(stats)
    }

    /// Whether the active set (the sign pattern of the switching functions) at time `tm` inside
    /// the step attempt [t, t + h] from `y0`, read from that attempt's dense output, is the
    /// step start's.
    fn pattern_at<P: OdeProblem + ?Sized>(
        &mut self,
        problem: &P,
        t: f64,
        h: f64,
        tm: f64,
        y0: &[f64],
    ) -> bool {
        let s = (tm - t) / h;
        for i in 0..self.n {
            self.ydense[i] =
                (1.0 - s) * y0[i] + s * (self.y1[i] + (1.0 - s) * (self.q1[i] + s * self.q2[i]));
        }
        problem.events(tm, &self.ydense, &mut self.gtmp);
        same_pattern(&self.g0, &self.gtmp)
    }

    /// Computes the six stages into `self.u`, the new state into `self.y1` and the dense
    /// output coefficients. Returns false if a stage is not finite.
    #[allow(clippy::too_many_arguments)]
    fn stages<P: OdeProblem + ?Sized>(
        &mut self,
        problem: &P,
        t: f64,
        h: f64,
        t_last: f64,
        y: &[f64],
        stats: &mut SolverStats,
    ) -> bool {
        let n = self.n;
        let inv_h = 1.0 / h;
        // Stage coefficients, row by row: (α_i, γ_i, a_i·, c_i·).
        let a: [&[f64]; 6] = [
            &[],
            &[A21],
            &[A31, A32],
            &[A41, A42, A43],
            &[A51, A52, A53, A54],
            &[A51, A52, A53, A54, 1.0],
        ];
        let c: [&[f64]; 6] = [
            &[],
            &[C21],
            &[C31, C32],
            &[C41, C42, C43],
            &[C51, C52, C53, C54],
            &[C61, C62, C63, C64, C65],
        ];
        let alpha = [0.0, C2, C3, C4, 1.0, 1.0];
        let gam = [D1, D2, D3, D4, 0.0, 0.0];
        for s in 0..6 {
            // f at the stage point (stage 0 reuses f0).
            if s > 0 {
                // Whole-vector updates (axpy) rather than a gather per component: they
                // vectorise.
                self.ytmp.copy_from_slice(y);
                for (j, &aij) in a[s].iter().enumerate() {
                    axpy(&mut self.ytmp, aij, &self.u[j]);
                }
                let ts = if s >= 4 { t_last } else { t + alpha[s] * h };
                problem.rhs(ts, &self.ytmp, &mut self.fs);
                stats.rhs_evals += 1;
            } else {
                self.fs.copy_from_slice(&self.f0);
            }
            let gh = gam[s] * h;
            for i in 0..n {
                self.rhsb[i] = self.fs[i] + gh * self.dfdt[i];
            }
            for (j, &cij) in c[s].iter().enumerate() {
                axpy(&mut self.rhsb, cij * inv_h, &self.u[j]);
            }
            self.linear.solve(&mut self.rhsb);
            for i in 0..n {
                let v = self.rhsb[i];
                if !v.is_finite() {
                    return false;
                }
                self.u[s][i] = v;
            }
        }
        for i in 0..n {
            // ytmp holds y0 + Σ a_6j u_j (the last stage point); add u6.
            self.y1[i] = self.ytmp[i] + self.u[5][i];
            let u = |k: usize| self.u[k][i];
            self.q1[i] = DD21 * u(0) + DD22 * u(1) + DD23 * u(2) + DD24 * u(3) + DD25 * u(4);
            self.q2[i] = DD31 * u(0) + DD32 * u(1) + DD33 * u(2) + DD34 * u(3) + DD35 * u(4);
        }
        true
    }
}

/// The windows a run of [`Rodas4Options::chatter_attempts`] is watched in.
const CHATTER_WINDOWS: u64 = 25;

/// y += a x.
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// Whether two vectors of switching functions have the same sign pattern (active set).
fn same_pattern(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| (*x > 0.0) == (*y > 0.0))
}

/// The largest float below `x` (x finite).
fn prev_float(x: f64) -> f64 {
    if x > 0.0 {
        f64::from_bits(x.to_bits() - 1)
    } else if x < 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        -f64::from_bits(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x'' + 2ζω x' + ω² x = 0, x(0) = 1, x'(0) = 0, with the exact solution.
    struct Oscillator {
        omega: f64,
        zeta: f64,
    }

    impl Oscillator {
        fn exact(&self, t: f64) -> (f64, f64) {
            let (w, z) = (self.omega, self.zeta);
            let wd = w * (1.0 - z * z).sqrt();
            let e = (-z * w * t).exp();
            let x = e * ((wd * t).cos() + z * w / wd * (wd * t).sin());
            let v = -e * (w * w / wd) * (wd * t).sin();
            (x, v)
        }
    }

    impl OdeProblem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -self.omega * self.omega * y[0] - 2.0 * self.zeta * self.omega * y[1];
        }
        fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]) {
            jac[(0, 0)] = 0.0;
            jac[(0, 1)] = 1.0;
            jac[(1, 0)] = -self.omega * self.omega;
            jac[(1, 1)] = -2.0 * self.zeta * self.omega;
            dfdt.fill(0.0);
        }
    }

    /// The oscillator again, declaring its second-order structure, so the reduced stage
    /// solver is used.
    struct SecondOrder(Oscillator);

    impl OdeProblem for SecondOrder {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            self.0.rhs(t, y, dy)
        }
        fn jacobian(&self, t: f64, y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]) {
            self.0.jacobian(t, y, jac, dfdt)
        }
        fn second_order_positions(&self) -> Option<usize> {
            Some(1)
        }
    }

    #[test]
    fn reduced_stage_solver_reproduces_the_dense_one() {
        let osc = || Oscillator {
            omega: 40.0,
            zeta: 0.3,
        };
        let run = |p: &dyn OdeProblem| {
            let mut s = Rodas4::new(Rodas4Options::with_tolerances(1e-7, vec![1e-9]), 2).unwrap();
            let mut y = vec![1.0, 0.0];
            let st = s.solve(p, 0.0, &mut y, 0.5, &[], |_| {}).unwrap();
            (y, st)
        };
        let (yd, sd) = run(&osc());
        let (yr, sr) = run(&SecondOrder(osc()));
        assert_eq!(sd.steps, sr.steps);
        for k in 0..2 {
            assert!(
                (yd[k] - yr[k]).abs() < 1e-12 * (1.0 + yd[k].abs()),
                "{yd:?} {yr:?}"
            );
        }
    }

    struct Robertson;

    impl OdeProblem for Robertson {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
            dy[1] = 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] * y[1];
            dy[2] = 3e7 * y[1] * y[1];
        }
        fn jacobian(&self, _t: f64, y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]) {
            jac.fill(0.0);
            jac[(0, 0)] = -0.04;
            jac[(0, 1)] = 1e4 * y[2];
            jac[(0, 2)] = 1e4 * y[1];
            jac[(1, 0)] = 0.04;
            jac[(1, 1)] = -1e4 * y[2] - 6e7 * y[1];
            jac[(1, 2)] = -1e4 * y[1];
            jac[(2, 1)] = 6e7 * y[1];
            dfdt.fill(0.0);
        }
    }

    #[test]
    fn damped_oscillator_matches_exact_solution_and_dense_output() {
        let p = Oscillator {
            omega: 2.0 * std::f64::consts::PI * 5.0,
            zeta: 0.05,
        };
        let mut s = Rodas4::new(Rodas4Options::with_tolerances(1e-8, vec![1e-10]), 2).unwrap();
        let mut y = vec![1.0, 0.0];
        let mut worst_dense: f64 = 0.0;
        let stats = s
            .solve(&p, 0.0, &mut y, 1.0, &[], |seg| {
                for k in 1..4 {
                    let t = seg.t0 + (seg.t1 - seg.t0) * k as f64 / 4.0;
                    let x = seg.component(t, 0);
                    worst_dense = worst_dense.max((x - p.exact(t).0).abs());
                }
            })
            .unwrap();
        let (x, v) = p.exact(1.0);
        // Tolerance: global error at rtol 1e-8 over 5 periods, with a factor 100 of margin.
        assert!((y[0] - x).abs() < 1e-6, "x {} vs {}", y[0], x);
        assert!((y[1] - v).abs() < 1e-6 * p.omega, "v {} vs {}", y[1], v);
        // The third-order dense output stays within 1e-5 of the exact solution.
        assert!(worst_dense < 1e-5, "dense error {worst_dense}");
        assert!(stats.steps > 20 && stats.steps < 2000, "{stats:?}");
        assert_eq!(stats.rhs_evals, 6 * stats.steps + 5 * stats.rejected);
    }

    #[test]
    fn order_of_accuracy_is_about_four() {
        // Global error against the tolerance: RODAS4 error scales as rtol^(4/4)... checked
        // instead with fixed steps: halving h divides the error by about 2^4 = 16.
        let p = Oscillator {
            omega: 3.0,
            zeta: 0.1,
        };
        let run = |h: f64| {
            let mut o = Rodas4Options::with_tolerances(0.5, vec![1e3]);
            o.initial_step_s = h;
            o.max_step_s = h;
            let mut s = Rodas4::new(o, 2).unwrap();
            let mut y = vec![1.0, 0.0];
            s.solve(&p, 0.0, &mut y, 2.0, &[], |_| {}).unwrap();
            (y[0] - p.exact(2.0).0).abs()
        };
        let (e1, e2) = (run(0.02), run(0.01));
        let ratio = e1 / e2;
        assert!(ratio > 12.0 && ratio < 24.0, "ratio {ratio}, {e1} {e2}");
    }

    #[test]
    fn robertson_matches_radau_reference_table() {
        let table = include_str!("../../testdata/sim/robertson.csv");
        let mut s = Rodas4::new(Rodas4Options::with_tolerances(1e-8, vec![1e-14]), 3).unwrap();
        let mut y = vec![1.0, 0.0, 0.0];
        let mut t = 0.0;
        let mut total = SolverStats::default();
        for line in table.lines().skip(1) {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            let st = s.solve(&Robertson, t, &mut y, v[0], &[], |_| {}).unwrap();
            total.add(&st);
            t = v[0];
            for k in 0..3 {
                // Relative 1e-5 of each component (y2 is tiny), atol 1e-13 for y2.
                let tol = 1e-5 * v[k + 1].abs() + 1e-13;
                assert!(
                    (y[k] - v[k + 1]).abs() < tol,
                    "t {t}: y{} = {} vs {}",
                    k + 1,
                    y[k],
                    v[k + 1]
                );
            }
        }
        // Work snapshot: a stiff problem over 4e5 s needs only a few hundred steps.
        assert!(total.steps < 1500, "{total:?}");
    }

    /// y' = 1 for t < 1, y' = −1 afterwards: the step lands exactly on the breakpoint.
    struct Kink;
    impl OdeProblem for Kink {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, _y: &[f64], dy: &mut [f64]) {
            dy[0] = if t < 1.0 { 1.0 } else { -1.0 };
        }
        fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]) {
            jac[(0, 0)] = 0.0;
            dfdt[0] = 0.0;
        }
        fn event_count(&self) -> usize {
            1
        }
        fn events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0] - 0.5;
        }
    }

    #[test]
    fn breakpoints_are_hit_exactly_and_events_are_bracketed() {
        let mut o = Rodas4Options::with_tolerances(1e-6, vec![1e-9]);
        o.event_step_s = 1e-9;
        let mut s = Rodas4::new(o, 1).unwrap();
        let mut y = vec![0.0];
        let mut ends = Vec::new();
        let mut crossings = Vec::new();
        let st = s
            .solve(&Kink, 0.0, &mut y, 2.0, &[1.0], |seg| {
                ends.push(seg.t1);
                if (seg.g0[0] > 0.0) != (seg.g1[0] > 0.0) {
                    crossings.push((seg.t0, seg.t1));
                }
            })
            .unwrap();
        assert!(ends.contains(&1.0), "{ends:?}");
        assert!(y[0].abs() < 1e-12, "{}", y[0]);
        // y = 0.5 on the way up (t = 0.5) and on the way down (t = 1.5).
        assert_eq!(crossings.len(), 2, "{crossings:?}");
        // Each crossing lies in the last event_step_s (1e-9 s) of the step that crosses it, so
        // the step's Jacobian matched the active set everywhere else.
        for ((a, b), tc) in crossings.into_iter().zip([0.5, 1.5]) {
            assert!(a <= tc && b >= tc - 1e-12 && b - tc <= 1e-9, "{a} {b}");
        }
        // Located on the dense output: one rejection per event, and the steps around an event
        // are not cut down to the event step.
        assert!(st.event_rejected >= 1 && st.event_rejected <= 4, "{st:?}");
        assert!(st.steps < 60, "{st:?}");
    }

    /// y' = −F sign(y): y falls onto 0 at t = y0 / F and would stay there, but each side of
    /// the surface pushes y across it (a sliding mode, like a ball on a step-edged spall rim).
    struct Sliding {
        force: f64,
    }
    impl OdeProblem for Sliding {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = if y[0] > 0.0 { -self.force } else { self.force };
        }
        fn jacobian(&self, _t: f64, _y: &[f64], jac: &mut DMatrix<f64>, dfdt: &mut [f64]) {
            jac[(0, 0)] = 0.0;
            dfdt[0] = 0.0;
        }
        fn event_count(&self) -> usize {
            1
        }
        fn events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0];
        }
    }

    #[test]
    fn a_sliding_mode_stops_with_a_chattering_error_not_at_the_attempt_budget() {
        // F = 1e7 against atol 1e-6: a step across the surface errs by about F h, so only steps
        // of ~1e-13 s pass, far below event_step_s / 100 = 1e-10 s, and each flips the sign.
        let p = Sliding { force: 1e7 };
        let mut s = Rodas4::new(Rodas4Options::with_tolerances(1e-6, vec![1e-6]), 1).unwrap();
        let mut y = vec![1.0];
        let mut last = 0.0;
        let err = s
            .solve(&p, 0.0, &mut y, 1.0, &[], |seg| last = seg.t1)
            .unwrap_err();
        match err {
            SolverError::Chattering {
                time_s,
                events,
                attempts,
                time_advanced_s,
            } => {
                assert_eq!(events, vec![0]);
                assert_eq!(attempts, Rodas4Options::default().chatter_attempts);
                assert!(time_advanced_s < 500_000.0 * 1e-10, "{time_advanced_s}");
                // It stopped where y reached the surface (t = 1e-7 s), not somewhere later.
                assert!((time_s - 1e-7).abs() < 1e-8, "{time_s}");
                assert_eq!(time_s, last);
            }
            other => panic!("expected chattering, got {other:?}"),
        }
        assert!(y[0].abs() < 1e-6, "{}", y[0]);
        // The same problem with a weak force slides at steps of event_step_s or longer: slow, but
        // not chattering by this measure, so it runs to the budget instead.
        let mut o = Rodas4Options::with_tolerances(1e-6, vec![1e-6]);
        o.max_attempts = 2 * o.chatter_attempts;
        let mut s = Rodas4::new(o, 1).unwrap();
        let mut y = vec![1e-3];
        let weak = Sliding { force: 1.0 };
        assert!(matches!(
            s.solve(&weak, 0.0, &mut y, 1.0, &[], |_| {}),
            Err(SolverError::TooManySteps { .. })
        ));
    }

    #[test]
    fn bad_settings_and_non_finite_states_are_errors() {
        assert!(matches!(
            Rodas4::new(Rodas4Options::with_tolerances(0.0, vec![1e-8]), 1),
            Err(SolverError::Setting { name: "rtol", .. })
        ));
        assert!(Rodas4::new(Rodas4Options::with_tolerances(1e-6, vec![1.0, 2.0]), 3).is_err());
        let mut s = Rodas4::new(Rodas4Options::default(), 2).unwrap();
        let p = Oscillator {
            omega: 1.0,
            zeta: 0.1,
        };
        let mut y = vec![f64::NAN, 0.0];
        assert!(matches!(
            s.solve(&p, 0.0, &mut y, 1.0, &[], |_| {}),
            Err(SolverError::NonFinite { index: 0, .. })
        ));
    }
}
