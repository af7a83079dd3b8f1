//! Simulator tests that run whole scenarios (the unit tests beside the code cover the pieces).
//!
//! Run times in the test profile (opt-level 2) on the 2-core machine are a few seconds in all;
//! the full 116 s paper scenario is `#[ignore]`d and runs with `cargo test -- --ignored`.

use angle_diag::bearing::FaultKind;
use angle_diag::sim::integrator::{Rodas4, Rodas4Options};
use angle_diag::sim::model::{ball_index, BearingModel, TC};
use angle_diag::sim::params::{Fault, FaultSite, SimParams};
use angle_diag::sim::profile::SpeedProfile;
use std::ops::ControlFlow;

use angle_diag::sim::{simulate, simulate_into, Edge, Impact, Sample, SimError, SimSink};

fn faulty(site: FaultSite) -> SimParams {
    let mut p = SimParams::default();
    p.faults.push(Fault::reference(site));
    p
}

fn entries(impacts: &[Impact]) -> Vec<f64> {
    impacts
        .iter()
        .filter(|i| i.edge == Edge::Entry)
        .map(|i| i.shaft_angle_deg)
        .collect()
}

fn spacings(a: &[f64]) -> Vec<f64> {
    a.windows(2).map(|w| w[1] - w[0]).collect()
}

/// SIMULATOR-NOTES reference figures: at 600 RPM the hits come every 102.0° (outer race),
/// 80.5° (inner race) and 42.9° (ball, both races). Tolerance ±0.5°.
#[test]
fn hit_angles_at_600_rpm_match_the_characteristic_angles() {
    let geometry = SimParams::default().geometry().unwrap();
    let expected = geometry.characteristic_angles_deg();
    let cases = [
        (
            FaultSite::OuterRace,
            0.08,
            expected.of(FaultKind::OuterRace),
        ),
        (
            FaultSite::InnerRace,
            0.07,
            expected.of(FaultKind::InnerRace),
        ),
        (FaultSite::Ball, 0.035, expected.of(FaultKind::Ball)),
    ];
    for (site, duration_s, want) in cases {
        let p = SimParams {
            sample_rate_hz: 10_000.0,
            ..faulty(site)
        };
        let out = simulate(
            &p,
            &SpeedProfile::Constant { speed_rpm: 600.0 },
            duration_s,
            |_| {},
        )
        .unwrap();
        let e = entries(&out.impacts);
        assert!(e.len() >= 3, "{site:?}: {e:?}");
        for s in spacings(&e) {
            assert!(
                (s - want).abs() < 0.5,
                "{site:?}: spacing {s} vs {want} ({e:?})"
            );
        }
        eprintln!("{site:?}: entries {e:?}, {:?}", out.stats);
    }
}

/// The first stroke of the paper scenario (1 RPM, 0 → 144°) with the reference outer spall:
/// hits near 0.6° and 7.1° (entry, exit), then 102.6° and 109.1° (notes, reference figures).
#[test]
fn paper_first_stroke_outer_race_hits() {
    let p = SimParams {
        sample_rate_hz: 5_000.0,
        ..faulty(FaultSite::OuterRace)
    };
    let out = simulate(&p, &SpeedProfile::paper(), 26.0, |_| {}).unwrap();
    let loaded: Vec<&Impact> = out.impacts.iter().filter(|i| i.load_n > 1.0).collect();
    let angles: Vec<(f64, Edge)> = loaded.iter().map(|i| (i.shaft_angle_deg, i.edge)).collect();
    assert_eq!(angles.len(), 4, "{angles:?}");
    let want = [
        (0.6, Edge::Entry),
        (7.1, Edge::Exit),
        (102.6, Edge::Entry),
        (109.1, Edge::Exit),
    ];
    for ((a, e), (wa, we)) in angles.iter().zip(want) {
        assert_eq!(*e, we);
        assert!((a - wa).abs() < 0.3, "{angles:?}");
    }
    // Entry to exit about 6.5°, group spacing 102 ± 1°.
    assert!((angles[1].0 - angles[0].0 - 6.5).abs() < 0.3);
    assert!((angles[2].0 - angles[0].0 - 102.0).abs() < 1.0);
    // Work snapshot: 6839 steps, 8524 attempts when written; 30 % headroom.
    assert!(
        out.stats.steps <= 8900 && out.stats.factorisations <= 11100,
        "{:?}",
        out.stats
    );
    eprintln!("paper first stroke: {:?}", out.stats);
}

/// From rest, the cage and balls spin up to pure rolling: cage at FTF × shaft, ball spin
/// ω_s r_i / (2 r_b) backwards (viscous traction, drag-free cage; notes item 4). Within 1 %.
#[test]
fn steady_speed_kinematics_are_pure_rolling() {
    let p = SimParams::default();
    let model = BearingModel::new(
        &p,
        SpeedProfile::Constant { speed_rpm: 600.0 }
            .plan(1.0)
            .unwrap(),
    )
    .unwrap();
    let nq = model.positions();
    // Start from the static equilibrium at rest while the shaft already turns.
    let mut y = model.static_state();
    let atol: Vec<f64> = (0..2 * nq)
        .map(|i| if i < nq { 1e-11 } else { 1e-6 })
        .collect();
    let mut solver = Rodas4::new(
        Rodas4Options {
            max_step_s: 1e-3,
            ..Rodas4Options::with_tolerances(1e-5, atol)
        },
        2 * nq,
    )
    .unwrap();
    solver
        .solve(&model, 0.0, &mut y, 0.05, &[], |_| {})
        .unwrap();
    let ws = 600.0 * std::f64::consts::TAU / 60.0;
    let ftf = SimParams::default().geometry().unwrap().orders().ftf;
    let cage = y[nq + TC] / ws;
    assert!((cage - ftf).abs() / ftf < 0.01, "cage {cage} vs FTF {ftf}");
    let want_spin = -ws * p.inner_race_radius_m() / (2.0 * p.ball_radius_m);
    for j in 0..p.balls {
        let spin = y[nq + ball_index(j) + 2];
        assert!(
            (spin - want_spin).abs() / want_spin.abs() < 0.01,
            "ball {j}: {spin} vs {want_spin}"
        );
    }
    // Spin relative to the cage, in shaft orders: BSF ≈ 4.19 (notes item 4).
    let rel = (y[nq + ball_index(0) + 2] - y[nq + TC]) / ws;
    assert!((rel.abs() - 4.19).abs() < 0.05, "relative spin {rel}");
}

/// Small-vibration modes of the model linearised at static equilibrium: pedestal y near
/// 265 Hz and shaft near 1755 Hz (notes, reference figures), within 2 %.
#[test]
fn small_vibration_modes() {
    let p = SimParams::default();
    let model = BearingModel::new(
        &p,
        SpeedProfile::Constant { speed_rpm: 0.0 }.plan(1.0).unwrap(),
    )
    .unwrap();
    let j = model.linearisation(0.0, &model.static_state());
    let eig = j.complex_eigenvalues();
    let mut freqs: Vec<f64> = eig
        .iter()
        .filter(|z| z.im > 0.0)
        .map(|z| z.im / std::f64::consts::TAU)
        .collect();
    freqs.sort_by(f64::total_cmp);
    let near = |f: f64| {
        freqs
            .iter()
            .copied()
            .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()))
            .unwrap()
    };
    for want in [265.0, 1755.0, 241.0, 1747.0] {
        let got = near(want);
        assert!(
            (got - want).abs() / want < 0.02,
            "mode near {want} Hz: {got} Hz (all: {freqs:?})"
        );
    }
    // Every eigenvalue is stable, apart from rounding noise (|λ| < 1e-2 s⁻¹) on the rigid-body
    // modes: cage rotation and ball spin angles have no stiffness.
    assert!(eig.iter().all(|z| z.re < 1e-2), "{eig:?}");
    // The stiffest eigenvalue ≈ −3.41e7 s⁻¹ (ball translation, both contacts closed).
    let stiffest = eig.iter().map(|z| z.re).fold(0.0, f64::min);
    assert!((stiffest / -3.41e7 - 1.0).abs() < 0.02, "{stiffest}");
}

/// Halving rtol changes the pedestal acceleration by less than 1e-3 relative rms.
#[test]
fn halving_rtol_changes_pedestal_acceleration_little() {
    let run = |rtol: f64| {
        let p = SimParams {
            rtol,
            sample_rate_hz: 50_000.0,
            ..faulty(FaultSite::OuterRace)
        };
        simulate(
            &p,
            &SpeedProfile::Constant { speed_rpm: 600.0 },
            0.01,
            |_| {},
        )
        .unwrap()
    };
    let (a, b) = (run(1e-5), run(5e-6));
    let (x, y) = (&a.recording.accel, &b.recording.accel);
    assert_eq!(x.len(), y.len());
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let rms = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
    let diff = (x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
    assert!(diff / rms < 1e-3, "relative rms change {}", diff / rms);
    eprintln!("convergence: relative rms change {:.2e}", diff / rms);
}

#[test]
fn noise_is_seeded_and_output_is_finite() {
    let run = |seed: u64| {
        let p = SimParams {
            seed,
            noise_rms_m_s2: 0.5,
            sample_rate_hz: 20_000.0,
            ..SimParams::default()
        };
        simulate(
            &p,
            &SpeedProfile::Constant { speed_rpm: 60.0 },
            0.005,
            |_| {},
        )
        .unwrap()
    };
    let (a, b, c) = (run(7), run(7), run(8));
    assert_eq!(a.recording, b.recording);
    assert_ne!(a.recording.accel, c.recording.accel);
    assert_eq!(a.recording.len(), 100);
    assert_eq!(a.channels.pot_v.len(), 100);
    assert!(a.recording.accel.iter().all(|v| v.is_finite()));
    assert!((a.recording.time_s[1] - 5e-5).abs() < 1e-15);
    // The potentiometer: offset + gain × angle plus its own noise (1e-3 V rms by default);
    // the rms of 100 draws is within 30 % (over 4 standard errors) of it.
    let p = SimParams::default();
    let resid: Vec<f64> = (0..a.recording.len())
        .map(|k| {
            a.channels.pot_v[k]
                - p.pot_offset_v
                - p.pot_gain_v_per_deg * a.recording.shaft_angle_deg[k]
        })
        .collect();
    let rms = (resid.iter().map(|r| r * r).sum::<f64>() / resid.len() as f64).sqrt();
    assert!(
        (rms - p.pot_noise_rms_v).abs() < 0.3 * p.pot_noise_rms_v,
        "pot noise rms {rms}"
    );
}

#[test]
fn bad_input_gets_a_clear_error() {
    let p = SimParams {
        pedestal_mass_kg: -12.0,
        ..SimParams::default()
    };
    let e = simulate(&p, &SpeedProfile::paper(), 1.0, |_| {}).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::NotPositive {
                name: "pedestal_mass_kg",
                ..
            }
        ),
        "{e}"
    );
    let e = simulate(
        &SimParams::default(),
        &SpeedProfile::AngleTable {
            time_s: vec![0.0, 2.0, 1.0],
            angle_rad: vec![0.0; 3],
        },
        1.0,
        |_| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("does not increase"), "{e}");
}

/// The full paper scenario (116 s, 50 kHz) with the reference outer spall: group spacing
/// 102 ± 1°, entry to exit about 6.5°, mirrored on the return strokes. Slow (about 10 s);
/// run with `cargo test -- --ignored`.
#[test]
#[ignore]
fn paper_scenario_outer_race_full() {
    let p = faulty(FaultSite::OuterRace);
    let t0 = std::time::Instant::now();
    let out = simulate(&p, &SpeedProfile::paper(), 116.0, |_| {}).unwrap();
    eprintln!("paper scenario: wall {:?}, {:?}", t0.elapsed(), out.stats);
    assert_eq!(out.recording.len(), 5_800_000);
    let loaded: Vec<&Impact> = out.impacts.iter().filter(|i| i.load_n > 1.0).collect();
    // Two cycles × two strokes × two groups × (entry + exit).
    assert_eq!(loaded.len(), 16, "{loaded:?}");
    for i in &loaded {
        let a = i.shaft_angle_deg;
        let ok = [0.6, 7.1, 102.6, 109.1].iter().any(|w| (a - w).abs() < 0.5);
        assert!(ok, "{i:?}");
    }
}

/// The real binary: writes the recording and the impact list atomically, prints the summary,
/// and fails with a clear message on a malformed profile file.
#[test]
fn cli_simulate_writes_recording_and_impacts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.csv");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_angle-diag"))
        .args([
            "simulate",
            "--profile",
            "constant:600",
            "--duration",
            "0.004",
            "--seed",
            "3",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary = String::from_utf8_lossy(&run.stdout);
    assert!(
        summary.contains("200 samples") && summary.contains("steps"),
        "{summary}"
    );
    // Quiet when stderr is not a terminal.
    assert!(
        run.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("time_s,accel_y_m_s2,shaft_angle_deg,pot_v")
    );
    assert_eq!(lines.count(), 200);
    let impacts = std::fs::read_to_string(dir.path().join("rec.impacts.csv")).unwrap();
    assert!(impacts.starts_with("time_s,shaft_angle_deg,ball,race,site,fault,edge,load_n\n"));
    assert!(impacts.contains(",outer,outer_race,0,entry,"), "{impacts}");
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["rec.csv", "rec.impacts.csv"],
        "temporaries left behind"
    );

    let profile = dir.path().join("profile.csv");
    std::fs::write(&profile, "time_s,speed_rpm\n0,1\n1,oops\n").unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_angle-diag"))
        .arg("simulate")
        .arg("--profile")
        .arg(&profile)
        .arg("--out")
        .arg(dir.path().join("bad.csv"))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("line 3") && err.contains("oops"), "{err}");

    // Profiles read from time–angle and time–speed files; the duration is the file's last time.
    let sim = |profile: &std::path::Path, out: &str, extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_angle-diag"))
            .arg("simulate")
            .arg("--profile")
            .arg(profile)
            .args(["--sample-rate", "10000"])
            .args(extra)
            .arg("--out")
            .arg(dir.path().join(out))
            .output()
            .unwrap()
    };
    let angle = dir.path().join("angle.csv");
    std::fs::write(&angle, "time_s,angle_deg\n0,0\n0.01,36\n").unwrap();
    let run = sim(&angle, "a.csv", &[]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(dir.path().join("a.csv")).unwrap();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    // 100 samples, the last at 9.9 ms: 36° × 0.99.
    assert_eq!(text.lines().count(), 101);
    assert!((last[2] - 35.64).abs() < 1e-6, "{last:?}");
    let speed = dir.path().join("speed.csv");
    std::fs::write(&speed, "time_s,speed_rpm\n0,600\n0.005,600\n").unwrap();
    let run = sim(&speed, "s.csv", &["--drive", "torque"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(String::from_utf8_lossy(&run.stdout).contains("50 samples"));

    // An error once the outputs are open (the noise level is checked by the model) leaves
    // neither the outputs nor their temporary files behind.
    let run = sim(&speed, "low.csv", &["--noise-rms=-1"]);
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("noise_rms_m_s2") && err.contains("-1"),
        "{err}"
    );
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let f = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!f.contains("low."), "{f} left behind");
    }
}

/// The arrowhead Schur solve (fast path) against the dense LU of the full 62 × 62 stage
/// matrix (reference), on the bearing model's own Jacobian at a running state with an outer
/// spall, for step sizes from 1e-8 s to 1e-2 s.
#[test]
fn arrowhead_solver_matches_dense_solver_on_the_model() {
    use angle_diag::sim::integrator::OdeProblem;
    use angle_diag::sim::linsolve::StageSolver;
    let p = faulty(FaultSite::OuterRace);
    let model = BearingModel::new(
        &p,
        SpeedProfile::Constant { speed_rpm: 600.0 }
            .plan(1.0)
            .unwrap(),
    )
    .unwrap();
    let y = model.initial_state();
    let n = y.len();
    let mut jac = nalgebra::DMatrix::zeros(n, n);
    let mut dfdt = vec![0.0; n];
    model.jacobian(0.0, &y, &mut jac, &mut dfdt);
    let mut f = vec![0.0; n];
    model.rhs(0.0, &y, &mut f);
    for h in [1e-8, 1e-6, 1e-4, 1e-2] {
        let c = 1.0 / (0.25 * h);
        let mut dense = StageSolver::new(n, None);
        let mut fast = StageSolver::arrowhead(model.positions(), model.arrowhead_layout().unwrap());
        assert!(dense.factor(&jac, c) && fast.factor(&jac, c));
        let (mut a, mut b) = (f.clone(), f.clone());
        dense.solve(&mut a);
        fast.solve(&mut b);
        // The stage matrix is badly conditioned (contact stiffness over a light ball against
        // the cage inertia), so compare normwise backward errors:
        // ‖E x − r‖∞ / (‖E‖∞ ‖x‖∞ + ‖r‖∞).
        let residual = |x: &[f64]| {
            let (mut res, mut e_norm): (f64, f64) = (0.0, 0.0);
            for i in 0..n {
                let (mut ex, mut row) = (c * x[i], c);
                for j in 0..n {
                    ex -= jac[(i, j)] * x[j];
                    row += jac[(i, j)].abs();
                }
                res = res.max((ex - f[i]).abs());
                e_norm = e_norm.max(row);
            }
            let xn = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let rn = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            res / (e_norm * xn + rn)
        };
        let (ra, rb) = (residual(&a), residual(&b));
        assert!(
            ra < 1e-12 && rb < 1e-12,
            "h {h}: dense {ra:e}, arrowhead {rb:e}"
        );
        // And the solutions agree to the conditioning: 1e-6 relative of the largest entry.
        let norm = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..n {
            assert!(
                (a[i] - b[i]).abs() <= 1e-6 * a[i].abs() + 1e-9 * norm,
                "h {h}, {i}: {} vs {}",
                a[i],
                b[i]
            );
        }
    }
}

/// First stroke of the paper scenario (1 RPM, 0 → 144°) with the reference inner-race and ball
/// spalls: at least two loaded hit groups each, spaced by the characteristic angle (±1°), and,
/// unlike the outer race, hits at different load-zone positions carry different loads (the
/// paper's point about the amplitude of the inner-race and ball groups).
#[test]
fn paper_first_stroke_inner_race_and_ball_hits() {
    let geometry = SimParams::default().geometry().unwrap();
    let angles = geometry.characteristic_angles_deg();
    for (site, spacing) in [
        (FaultSite::InnerRace, angles.of(FaultKind::InnerRace)),
        (FaultSite::Ball, angles.of(FaultKind::Ball)),
    ] {
        let p = SimParams {
            sample_rate_hz: 5_000.0,
            ..faulty(site)
        };
        let out = simulate(&p, &SpeedProfile::paper(), 24.0, |_| {}).unwrap();
        let loaded: Vec<&Impact> = out
            .impacts
            .iter()
            .filter(|i| i.edge == Edge::Entry && i.load_n > 1.0)
            .collect();
        assert!(loaded.len() >= 2, "{site:?}: {loaded:?}");
        for w in loaded.windows(2) {
            let d = w[1].shaft_angle_deg - w[0].shaft_angle_deg;
            assert!(
                (d - spacing).abs() < 1.0,
                "{site:?}: spacing {d} vs {spacing}"
            );
        }
        let (lo, hi) = loaded.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), i| {
            (lo.min(i.load_n), hi.max(i.load_n))
        });
        assert!(
            hi > 1.2 * lo,
            "{site:?}: loads {lo}..{hi} do not vary with the load zone"
        );
        eprintln!(
            "{site:?}: loaded entries at {:?} deg, loads {:?} N",
            loaded.iter().map(|i| i.shaft_angle_deg).collect::<Vec<_>>(),
            loaded.iter().map(|i| i.load_n).collect::<Vec<_>>()
        );
    }
}

/// Torque drive: with the torque c·ω_profile and rotational damping c, the speed emerges and
/// settles at the profile speed less the bearing's (here tiny) losses, within 1 %.
#[test]
fn torque_drive_speed_emerges() {
    let p = SimParams {
        drive: angle_diag::sim::params::Drive::Torque {
            rotational_damping_n_m_s: 0.05,
        },
        sample_rate_hz: 10_000.0,
        ..SimParams::default()
    };
    let out = simulate(&p, &SpeedProfile::Constant { speed_rpm: 60.0 }, 0.1, |_| {}).unwrap();
    let ws = std::f64::consts::TAU;
    let last = *out.channels.shaft_speed_rad_s.last().unwrap();
    assert!(
        (last - ws).abs() < 0.01 * ws,
        "shaft speed {last} vs profile {ws}"
    );
    // The recorded angle is the integral of the emerging speed (36° after 0.1 s at 60 RPM).
    let angle = *out.recording.shaft_angle_deg.last().unwrap();
    assert!((angle - 36.0).abs() < 0.36, "{angle}");
    assert!(out.channels.shaft_speed_rad_s.iter().all(|w| w.is_finite()));
}

/// The paper's scenario (one cycle: 24 s forward, dwell, 24 s back) simulated and run through
/// `diagnose` with the notes' band of 0.8–5 kHz: the outer-race groups are 102 ± 1° apart with
/// entry to exit about 6.5° and comparable amplitudes (paper Fig. 17); the inner-race groups
/// are 80.5 ± 1° apart and the ball groups 42.9 ± 1°, and both differ in amplitude because
/// their hits fall at different places in the load zone (paper Figs. 18 and 19).
#[test]
fn paper_scenario_through_diagnose() {
    through_diagnose(false);
}

/// [`paper_scenario_through_diagnose`] with seeded Gaussian measurement noise on the
/// acceleration, 1/20 of each fault's largest impact at 1 RPM (outer race about 5.2 m/s²,
/// inner race 3.2 m/s², ball 0.56 m/s², measured noise-free at 20 kHz), and the
/// potentiometer's own noise: the same verdicts, spacings and amplitude pattern.
#[test]
fn paper_scenario_through_diagnose_with_measurement_noise() {
    through_diagnose(true);
}

fn through_diagnose(noisy: bool) {
    use angle_diag::diagnose::{diagnose, BandChoice, DiagnoseConfig};
    use angle_diag::matching::Verdict;
    for (site, verdict, alpha, noise_rms_m_s2) in [
        (FaultSite::OuterRace, Verdict::OuterRace, 102.0, 0.25),
        (FaultSite::InnerRace, Verdict::InnerRace, 80.53, 0.15),
        (FaultSite::Ball, Verdict::Ball, 42.95, 0.03),
    ] {
        let mut p = faulty(site);
        p.sample_rate_hz = 20_000.0;
        if noisy {
            p.noise_rms_m_s2 = noise_rms_m_s2;
            p.seed = 11;
        }
        let out = simulate(&p, &SpeedProfile::paper(), 58.0, |_| {}).unwrap();
        let mut cfg = DiagnoseConfig::new(p.geometry().unwrap());
        cfg.band = BandChoice::Fixed {
            lo_hz: 800.0,
            hi_hz: 5000.0,
        };
        let d = diagnose(&out.recording, &cfg).unwrap();
        assert_eq!(d.verdict, verdict, "{site:?}: {}", d.explanation);
        let g = &d.peaks.groups;
        for w in g.windows(2) {
            let s = w[1].angle_deg - w[0].angle_deg;
            let k = (s / alpha).round();
            assert!(
                (s - k * alpha).abs() <= 1.0 + 0.5 * k,
                "{site:?}: spacing {s}"
            );
        }
        let amps: Vec<f64> = g.iter().map(|g| g.amplitude).collect();
        let spread =
            amps.iter().cloned().fold(0.0, f64::max) - amps.iter().cloned().fold(1.0, f64::min);
        match site {
            FaultSite::OuterRace => {
                assert_eq!(g.len(), 2);
                assert!((g[0].width_deg - 6.5).abs() <= 1.0, "{}", g[0].width_deg);
                assert!(spread < 0.1, "outer groups should be comparable: {amps:?}");
            }
            _ => assert!(spread > 0.2, "{site:?} groups should differ: {amps:?}"),
        }
    }
}

/// A sink that keeps what it gets and breaks after `limit` samples.
struct Keep {
    samples: Vec<Sample>,
    impacts: Vec<Impact>,
    limit: usize,
}

impl SimSink for Keep {
    fn sample(&mut self, s: &Sample) -> ControlFlow<()> {
        self.samples.push(*s);
        if self.samples.len() >= self.limit {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
    fn impact(&mut self, i: &Impact) -> ControlFlow<()> {
        self.impacts.push(*i);
        ControlFlow::Continue(())
    }
}

/// The streaming API hands out, in time order, exactly what `simulate` collects (samples with
/// every channel, and the spall crossings), and a sink that breaks stops the run at once with
/// `SimError::Stopped`.
#[test]
fn streaming_sink_gets_the_collected_output_and_can_stop_the_run() {
    let p = SimParams {
        sample_rate_hz: 20_000.0,
        noise_rms_m_s2: 0.1,
        ..faulty(FaultSite::OuterRace)
    };
    let profile = SpeedProfile::Constant { speed_rpm: 600.0 };
    let whole = simulate(&p, &profile, 0.03, |_| {}).unwrap();
    let mut keep = Keep {
        samples: Vec::new(),
        impacts: Vec::new(),
        limit: usize::MAX,
    };
    let summary = simulate_into(&p, &profile, 0.03, &mut keep, |_| {}).unwrap();
    assert_eq!(summary.samples, 600);
    assert_eq!(summary.stats, whole.stats);
    assert_eq!(keep.impacts, whole.impacts);
    assert!(keep.impacts.len() >= 2, "{:?}", keep.impacts);
    assert!(keep.impacts.windows(2).all(|w| w[0].time_s <= w[1].time_s));
    for (k, s) in keep.samples.iter().enumerate() {
        assert_eq!(s.time_s, whole.recording.time_s[k]);
        assert_eq!(s.accel_y_m_s2, whole.recording.accel[k]);
        assert_eq!(s.shaft_angle_deg, whole.recording.shaft_angle_deg[k]);
        assert_eq!(s.pot_v, whole.channels.pot_v[k]);
        assert_eq!(s.bearing_force_n[1], whole.channels.bearing_force_y_n[k]);
    }
    let mut stop = Keep {
        samples: Vec::new(),
        impacts: Vec::new(),
        limit: 10,
    };
    let e = simulate_into(&p, &profile, 0.03, &mut stop, |_| {}).unwrap_err();
    assert!(
        matches!(e, SimError::Stopped { time_s } if time_s < 0.001),
        "{e}"
    );
    assert_eq!(stop.samples.len(), 10);
}

/// Ramped (smooth) spall edges at 1 RPM: the ball rides each ramp for about a second at
/// near-zero deflection. The crossings are still found where the step edges put them (the
/// ramp starts at the window edge), and the work stays bounded: 885 steps and 6 225
/// right-hand sides for these 3 s when written (it used to be a cascade of event rejections
/// costing over 100× the step-edge run); 40 % headroom.
#[test]
fn ramped_spall_edges_at_1_rpm_stay_cheap() {
    use angle_diag::sim::params::SpallEdge;
    let p = SimParams {
        sample_rate_hz: 5_000.0,
        spall_edge: SpallEdge::Ramp { fraction: 0.2 },
        ..faulty(FaultSite::OuterRace)
    };
    let out = simulate(&p, &SpeedProfile::paper(), 3.0, |_| {}).unwrap();
    let angles: Vec<f64> = out.impacts.iter().map(|i| i.shaft_angle_deg).collect();
    assert_eq!(angles.len(), 2, "{:?}", out.impacts);
    assert!(
        (angles[0] - 0.6).abs() < 0.3 && (angles[1] - 7.1).abs() < 0.3,
        "{angles:?}"
    );
    assert!(
        out.stats.steps <= 1250 && out.stats.rhs_evals <= 8800,
        "{:?}",
        out.stats
    );
}

/// A solver that cannot go on (here: its work budget is spent) stops with a typed error that
/// carries the time reached and a summary of the state, and writes nothing that is not finite;
/// through the CLI it exits with code 2 and leaves no output behind.
#[test]
fn a_solver_that_cannot_go_on_reports_time_and_state() {
    use angle_diag::sim::integrator::SolverError;
    let p = SimParams {
        max_solver_attempts: 40,
        ..SimParams::default()
    };
    let mut samples = Vec::new();
    struct Keep<'a>(&'a mut Vec<Sample>);
    impl SimSink for Keep<'_> {
        fn sample(&mut self, s: &Sample) -> std::ops::ControlFlow<()> {
            self.0.push(*s);
            std::ops::ControlFlow::Continue(())
        }
        fn impact(&mut self, _: &Impact) -> std::ops::ControlFlow<()> {
            std::ops::ControlFlow::Continue(())
        }
    }
    let e = simulate_into(
        &p,
        &SpeedProfile::Constant { speed_rpm: 600.0 },
        0.5,
        &mut Keep(&mut samples),
        |_| {},
    )
    .unwrap_err();
    match &e {
        SimError::Solver {
            solver: SolverError::TooManySteps { time_s, attempts },
            state,
        } => {
            assert_eq!(*attempts, 40);
            assert!(*time_s > 0.0 && *time_s < 0.5, "{e}");
            assert!(!state.is_empty(), "{e}");
        }
        other => panic!("expected the solver's budget error, got {other}"),
    }
    assert!(samples.iter().all(|s| s.accel_y_m_s2.is_finite()));

    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("p.toml");
    std::fs::write(&params, "max_solver_attempts = 40\n").unwrap();
    let out = dir.path().join("r.csv");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_angle-diag"))
        .args(["simulate", "--profile", "constant:600", "--duration", "0.5"])
        .arg("--params")
        .arg(&params)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("step attempts at t =") && err.contains("state"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["p.toml"], "outputs left behind");
}

/// The load-dependent friction law (an option beside the paper's viscous traction) runs end to
/// end: finite output, the cage carried round near its kinematic speed (FTF × shaft) by the
/// loaded balls, and a cage motion that differs from the viscous law's, so the option is
/// really in force.
#[test]
fn load_dependent_friction_runs_end_to_end() {
    use angle_diag::sim::params::TractionLaw;
    let cage_speed = |law: TractionLaw| {
        let p = SimParams {
            traction_law: law,
            sample_rate_hz: 10_000.0,
            ..SimParams::default()
        };
        let out = simulate(&p, &SpeedProfile::Constant { speed_rpm: 60.0 }, 0.6, |_| {}).unwrap();
        assert!(out.recording.accel.iter().all(|a| a.is_finite()));
        let cage = &out.channels.cage_angle_deg;
        let n = cage.len();
        // Over the last half: degrees per second against the shaft's 360 °/s.
        let rate = (cage[n - 1] - cage[n / 2]) / ((n - 1 - n / 2) as f64 / 10_000.0);
        rate / 360.0
    };
    let ftf = SimParams::default().geometry().unwrap().orders().ftf;
    let viscous = cage_speed(TractionLaw::Viscous);
    let friction = cage_speed(TractionLaw::LoadDependent {
        friction_coefficient: 0.05,
        creep_speed_m_s: 1e-4,
    });
    // Measured: viscous 0.441216, friction 0.441223 against FTF 0.441176 (1e-4 apart).
    for r in [viscous, friction] {
        assert!((r - ftf).abs() < 0.01 * ftf, "cage ratio {r} vs FTF {ftf}");
    }
    assert!(
        (viscous - friction).abs() > 1e-6 * ftf,
        "{viscous} {friction}"
    );
}

/// sim-heldout case 8000089: an inner-race spall whose edge meets ball 5 just after the first
/// reversal of a ±144° sine. Under the paper's step edge and linear damping the ball is held on
/// the edge (its contact and its spall window flip at every step of about 1e-12 s).
fn ball_on_the_edge() -> (SimParams, SpeedProfile) {
    let p = SimParams {
        sample_rate_hz: 20_000.0,
        faults: vec![Fault {
            kind: FaultSite::InnerRace,
            position_rad: 0.9796367683963921,
            width_rad: 0.04791870580925048,
            depth_m: 1e-3,
            ball: 0,
        }],
        ..SimParams::default()
    };
    let profile = SpeedProfile::Sinusoid {
        amplitude_deg: 143.67469100807708,
        frequency_hz: 0.024980420535689676,
    };
    (p, profile)
}

#[test]
#[ignore = "about 20 s in release (minutes in debug); .ci/run runs it with --ignored"]
fn a_ball_held_on_a_step_edge_is_a_named_chattering_error_and_the_named_remedy_runs() {
    let (p, profile) = ball_on_the_edge();
    let t0 = std::time::Instant::now();
    let err = simulate(&p, &profile, 11.0, |_| {}).unwrap_err();
    // It stops where the ball reached the edge, in seconds of work rather than at the attempt
    // budget (5e7 attempts, about 25 minutes).
    match &err {
        SimError::Chattering {
            time_s, watched, ..
        } => {
            assert!((time_s - 10.1508).abs() < 1e-3, "{time_s}");
            assert!(
                watched.contains("ball 5's inner-race contact")
                    && watched.contains("the edge of inner-race spall 0 (ball 5"),
                "{watched}"
            );
        }
        other => panic!("expected chattering, got {other}"),
    }
    let message = err.to_string();
    assert!(
        message.contains("hunt_crossley") && message.contains("ramp"),
        "{message}"
    );
    assert!(t0.elapsed().as_secs() < 120, "{:?}", t0.elapsed());
    // The remedy the message names runs through the same spot, and the hits before it are the
    // step edge's.
    let smooth = p.regularised();
    let out = simulate(&smooth, &profile, 11.0, |_| {}).unwrap();
    assert_eq!(out.recording.accel.len(), 220_000);
    // Every hit of the step edge before the reversal has its twin (same ball, same edge,
    // within 0.1 ms); the regularised run may add crossings only where the ball dwells on the
    // edge, within 0.1° of the stroke's end.
    let step = simulate(&p, &profile, 10.0, |_| {}).unwrap();
    let before = |o: &angle_diag::sim::SimOutput| -> Vec<Impact> {
        o.impacts
            .iter()
            .filter(|i| i.time_s < 10.0)
            .copied()
            .collect()
    };
    let (a, b) = (before(&step), before(&out));
    assert!(a.len() >= 4, "{a:?}");
    for i in &a {
        assert!(
            b.iter().any(|j| j.ball == i.ball
                && j.edge == i.edge
                && (j.time_s - i.time_s).abs() < 1e-4),
            "{i:?} has no twin in {b:?}"
        );
    }
    for j in &b {
        let twin = a
            .iter()
            .any(|i| j.ball == i.ball && j.edge == i.edge && (j.time_s - i.time_s).abs() < 1e-4);
        assert!(
            twin || j.shaft_angle_deg > 143.57,
            "{j:?} is new, away from the stroke's end"
        );
    }
}
