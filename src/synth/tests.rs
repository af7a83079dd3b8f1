//! Tests of the generator against closed-form kinematics and the configured statistics.

use super::*;

/// Constant speed, no noise-dependent randomness in the hits.
fn constant(fault: FaultKind, speed_rpm: f64, duration_s: f64) -> SynthConfig {
    SynthConfig {
        fault: Some(fault),
        profile: MotionProfile::Constant { speed_rpm },
        duration_s,
        sample_rate_hz: 10_000.0,
        amplitude_jitter: 0.0,
        ..SynthConfig::default()
    }
}

fn select(impacts: &[Impact], race: Option<Race>, edge: Edge) -> Vec<Impact> {
    impacts
        .iter()
        .filter(|i| i.edge == edge && race.map_or(true, |r| i.race == r))
        .copied()
        .collect()
}

fn spacings(hits: &[Impact]) -> Vec<f64> {
    hits.windows(2)
        .map(|w| w[1].shaft_angle_deg - w[0].shaft_angle_deg)
        .collect()
}

fn assert_all_near(values: &[f64], expected: f64, tol: f64, what: &str) {
    assert!(!values.is_empty(), "{what}: nothing to check");
    for v in values {
        assert!(
            (v - expected).abs() <= tol,
            "{what}: {v} vs {expected} ± {tol}"
        );
    }
}

#[test]
fn same_seed_same_output_and_other_seed_other_noise() {
    let cfg = SynthConfig {
        duration_s: 3.0,
        profile: MotionProfile::StartStop {
            max_rpm: 30.0,
            mean_segment_s: 0.5,
        },
        slip: 0.02,
        spurious_impulses_per_s: 2.0,
        hum_amplitude: 0.3,
        angle_noise_deg: 0.05,
        ..SynthConfig::default()
    };
    let a = generate(&cfg).unwrap();
    let b = generate(&cfg).unwrap();
    assert_eq!(a, b);
    let c = generate(&SynthConfig { seed: 1, ..cfg }).unwrap();
    let differing = a
        .recording
        .accel
        .iter()
        .zip(&c.recording.accel)
        .filter(|(x, y)| x != y)
        .count();
    assert!(differing > a.recording.len() * 99 / 100, "{differing}");
    assert_ne!(a.raw_angle, c.raw_angle);
}

/// Slow reference for constant speed: every edge crossing in closed form. With θs = ωt and no
/// slip the contact coordinate is linear in t, x(t) = x0 + k ω t, and it meets the level
/// L + 2πm/lattice at t = (L + 2πm/lattice − x0) / (k ω).
fn closed_form_hits(cfg: &SynthConfig, speed_rpm: f64) -> Vec<(f64, Race, Edge, usize)> {
    let o = cfg.geometry.orders();
    let n = cfg.geometry.balls as usize;
    let w = speed_rpm / 60.0 * TAU;
    let hw = cfg.fault_width_deg.to_radians() / 2.0;
    let phi = cfg.fault_position_deg.to_radians();
    let cage0 = cfg.cage_start_deg.to_radians();
    // (x0, dx/dθs, [(level, race, lower)], lattice)
    let (x0, k, levels, lattice) = match cfg.fault.unwrap() {
        FaultKind::OuterRace => (
            cage0 - phi,
            o.ftf,
            vec![(-hw, Race::Outer, true), (hw, Race::Outer, false)],
            n,
        ),
        FaultKind::InnerRace => (
            cage0 - phi,
            o.ftf - 1.0,
            vec![(-hw, Race::Inner, true), (hw, Race::Inner, false)],
            n,
        ),
        FaultKind::Ball => (
            phi,
            -o.bsf,
            vec![
                (-hw, Race::Outer, true),
                (hw, Race::Outer, false),
                (PI - hw, Race::Inner, true),
                (PI + hw, Race::Inner, false),
            ],
            1,
        ),
    };
    let rate = k * w;
    let mut out = Vec::new();
    for (level, race, lower) in levels {
        for m in -20_000i64..20_000 {
            let target = level + TAU * m as f64 / lattice as f64;
            let t = (target - x0) / rate;
            if t > 0.0 && t < cfg.duration_s - 1.0 / cfg.sample_rate_hz {
                let ball = if lattice > 1 {
                    (-m).rem_euclid(n as i64) as usize
                } else {
                    cfg.faulty_ball
                };
                let increasing = rate > 0.0;
                let edge = if lower == increasing {
                    Edge::Entry
                } else {
                    Edge::Exit
                };
                out.push((t, race, edge, ball));
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

#[test]
fn hits_match_closed_form_kinematics_at_constant_speed() {
    for fault in FaultKind::ALL {
        // The last case crosses several spall edges per sample step.
        for (speed_rpm, duration_s) in [(37.0, 6.0), (-23.0, 6.0), (150_000.0, 0.05)] {
            let cfg = SynthConfig {
                faulty_ball: 3,
                fault_position_deg: 200.0,
                ..constant(fault, speed_rpm, duration_s)
            };
            let got = generate(&cfg).unwrap().impacts;
            let want = closed_form_hits(&cfg, speed_rpm);
            assert_eq!(got.len(), want.len(), "{fault} at {speed_rpm} rpm");
            if duration_s < 1.0 {
                // More hits than samples: several crossings per step really happened.
                assert!(got.len() > 500, "{}", got.len());
            }
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g.time_s - w.0).abs() < 1e-9,
                    "{fault}: {} vs {}",
                    g.time_s,
                    w.0
                );
                assert_eq!(
                    (g.race, g.edge, g.ball),
                    (w.1, w.2, w.3),
                    "{fault} at {}",
                    w.0
                );
                let angle = speed_rpm * 6.0 * g.time_s;
                assert!((g.shaft_angle_deg - angle).abs() < 1e-6 * angle.abs().max(1.0));
            }
        }
    }
}

#[test]
fn same_edge_hits_are_spaced_by_the_characteristic_angle() {
    let a = SynthConfig::default().geometry.characteristic_angles_deg();
    for (fault, expected) in [
        (FaultKind::OuterRace, 102.0),
        (FaultKind::InnerRace, 80.526),
        (FaultKind::Ball, 42.947),
    ] {
        assert!((a.of(fault) - expected).abs() < 1e-3);
        let out = generate(&constant(fault, 60.0, 8.0)).unwrap();
        for edge in [Edge::Entry, Edge::Exit] {
            // Ball: hits on both races together.
            let hits = select(&out.impacts, None, edge);
            assert!(hits.len() > 20, "{fault} {edge:?}: {}", hits.len());
            assert_all_near(&spacings(&hits), a.of(fault), 0.05, fault.as_str());
        }
    }
    // Ball, once per race: 85.9°, and the two races alternate.
    let out = generate(&constant(FaultKind::Ball, 60.0, 8.0)).unwrap();
    for race in [Race::Outer, Race::Inner] {
        let hits = select(&out.impacts, Some(race), Edge::Exit);
        assert_all_near(
            &spacings(&hits),
            a.ball_once_per_race,
            0.05,
            "ball per race",
        );
    }
    let exits = select(&out.impacts, None, Edge::Exit);
    assert!(exits.windows(2).all(|w| w[0].race != w[1].race));
}

#[test]
fn outer_race_entry_to_exit_is_6_5_degrees_in_either_direction() {
    for speed_rpm in [60.0, -60.0] {
        let out = generate(&constant(FaultKind::OuterRace, speed_rpm, 4.0)).unwrap();
        // Each entry is followed, on the same ball, by its exit 6.5° further on.
        let mut pairs = 0;
        for w in out.impacts.windows(2) {
            if w[0].edge == Edge::Entry {
                assert_eq!((w[1].edge, w[1].ball), (Edge::Exit, w[0].ball));
                let travel = (w[1].shaft_angle_deg - w[0].shaft_angle_deg) * speed_rpm.signum();
                assert!((travel - 6.50).abs() < 0.05, "{travel}");
                pairs += 1;
            }
        }
        assert!(pairs >= 10);
    }
    // Inner race: the race moves under the balls at (1 − FTF), so the spacing is w / (1 − FTF).
    let out = generate(&constant(FaultKind::InnerRace, 60.0, 4.0)).unwrap();
    let ftf = SynthConfig::default().geometry.orders().ftf;
    let expected = 0.05f64.to_degrees() / (1.0 - ftf);
    let gaps: Vec<f64> = out
        .impacts
        .windows(2)
        .filter(|w| w[0].edge == Edge::Entry)
        .map(|w| w[1].shaft_angle_deg - w[0].shaft_angle_deg)
        .collect();
    assert_all_near(&gaps, expected, 1e-6, "inner entry to exit");
}

#[test]
fn paper_scenario_hits_recur_at_the_same_angles_every_pass() {
    let cfg = SynthConfig {
        sample_rate_hz: 5_000.0,
        ..SynthConfig::default()
    };
    let out = generate(&cfg).unwrap();
    // 4 strokes, each crossing 2 ball passes with entry and exit: 16 hits.
    assert_eq!(out.impacts.len(), 16);
    let mut first: Vec<f64> = out.impacts[..4].iter().map(|i| i.shaft_angle_deg).collect();
    first.sort_by(f64::total_cmp);
    // SIMULATOR-NOTES reference: 0.6°, 7.1°, 102.6°, 109.1°.
    for (got, want) in first.iter().zip([0.6, 7.1, 102.6, 109.1]) {
        assert!((got - want).abs() < 0.05, "{got} vs {want}");
    }
    for stroke in out.impacts.chunks(4) {
        let mut angles: Vec<f64> = stroke.iter().map(|i| i.shaft_angle_deg).collect();
        angles.sort_by(f64::total_cmp);
        for (a, b) in angles.iter().zip(&first) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
    }
    // On the return stroke the roles of the physical edges swap: the hit at 109.1° is an entry.
    let back = &out.impacts[4..8];
    let at_109 = back
        .iter()
        .find(|i| (i.shaft_angle_deg - 109.1).abs() < 0.05)
        .unwrap();
    assert_eq!(at_109.edge, Edge::Entry);
}

#[test]
fn slip_lengthens_outer_spacing_by_one_over_one_minus_slip() {
    let o = SynthConfig::default().geometry.orders();
    let slip = 0.03;
    let cfg = |variation: f64, fault| SynthConfig {
        slip,
        slip_variation: variation,
        ..constant(fault, 60.0, 20.0)
    };
    let outer = generate(&cfg(0.0, FaultKind::OuterRace)).unwrap();
    let hits = select(&outer.impacts, None, Edge::Exit);
    assert_all_near(&spacings(&hits), 102.0 / (1.0 - slip), 0.05, "outer, slip");
    // The cage lags in the direction of motion, so turning the other way lengthens it too.
    let reverse = generate(&SynthConfig {
        profile: MotionProfile::Constant { speed_rpm: -60.0 },
        ..cfg(0.0, FaultKind::OuterRace)
    })
    .unwrap();
    let gaps: Vec<f64> = spacings(&select(&reverse.impacts, None, Edge::Exit))
        .iter()
        .map(|g| -g)
        .collect();
    assert_all_near(&gaps, 102.0 / (1.0 - slip), 0.05, "outer, slip, reverse");
    // Inner race: the race overtakes the lagging balls faster, 360 / (N (1 − FTF (1 − s))).
    let inner = generate(&cfg(0.0, FaultKind::InnerRace)).unwrap();
    let hits = select(&inner.impacts, None, Edge::Exit);
    let expected = 360.0 / (8.0 * (1.0 - o.ftf * (1.0 - slip)));
    assert_all_near(&spacings(&hits), expected, 0.05, "inner, slip");
    // Varying slip: individual spacings scatter, their mean stays at 1/(1 − s̄).
    let varied = generate(&cfg(1.0, FaultKind::OuterRace)).unwrap();
    let gaps = spacings(&select(&varied.impacts, None, Edge::Exit));
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    assert!((mean - 102.0 / (1.0 - slip)).abs() < 0.5, "{mean}");
    let spread = gaps.iter().fold(0.0f64, |m, g| m.max((g - mean).abs()));
    assert!(
        spread > 0.3,
        "slip variation should move the hits: {spread}"
    );
}

#[test]
fn varying_slip_makes_oscillating_hits_drift_a_little() {
    let cfg = SynthConfig {
        slip: 0.02,
        slip_variation: 0.8,
        slip_correlation_s: 3.0,
        duration_s: 232.0,
        sample_rate_hz: 5_000.0,
        ..SynthConfig::default()
    };
    let out = generate(&cfg).unwrap();
    let exits_between = |t0: f64, t1: f64| -> Vec<f64> {
        out.impacts
            .iter()
            .filter(|i| i.edge == Edge::Exit && i.time_s > t0 && i.time_s < t1)
            .map(|i| i.shaft_angle_deg)
            .collect()
    };
    let first = exits_between(0.0, 24.0);
    let last_cycle = 3.0 * 58.0;
    let last = exits_between(last_cycle, last_cycle + 24.0);
    assert_eq!(first.len(), 2);
    assert!(!last.is_empty());
    // How far each hit of the last forward stroke is from the nearest hit of the first one.
    let drift = last
        .iter()
        .map(|b| {
            first
                .iter()
                .map(|a| (a - b).abs())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    // Slip of 2 % ± 1.6 % over 4 cycles of ±144° moves the cage by tenths of a degree to a
    // few degrees; a robust diagnosis must tolerate that, but it must not scramble the groups.
    assert!(drift > 0.05 && drift < 10.0, "drift {drift}°");
}

#[test]
fn inner_race_amplitudes_follow_the_load_zone_and_outer_ones_are_constant() {
    let cfg = constant(FaultKind::InnerRace, 60.0, 8.0);
    let out = generate(&cfg).unwrap();
    let exits = select(&out.impacts, None, Edge::Exit);
    let (lo, hi) = exits.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), i| {
        (lo.min(i.amplitude), hi.max(i.amplitude))
    });
    assert!(
        hi > 0.95 * cfg.snr && lo < 2.0 * cfg.load_floor * cfg.snr,
        "{lo} .. {hi}"
    );
    for i in &out.impacts {
        // Independent evaluation of the Stribeck–Harris law at the contact angle.
        let d = (i.contact_position_deg - 270.0).to_radians();
        let bracket: f64 = 1.0 - (1.0 - d.cos()) / (2.0 * 0.5);
        let q = if bracket > 0.0 {
            bracket.powf(1.5)
        } else {
            0.0
        };
        let load = 0.05 + 0.95 * q;
        let edge = if i.edge == Edge::Exit { 1.0 } else { 0.55 };
        assert!((i.amplitude - cfg.snr * load * edge).abs() < 1e-9);
    }
    // The contact of an inner-race hit is at the ball: the balls' angles at the hit.
    let o = cfg.geometry.orders();
    for i in &out.impacts {
        let ball_deg = -1.7 + o.ftf * i.shaft_angle_deg + 45.0 * i.ball as f64;
        let diff = (ball_deg - i.contact_position_deg).rem_euclid(360.0);
        assert!(diff.min(360.0 - diff) < 1e-6);
    }

    let outer = generate(&constant(FaultKind::OuterRace, 60.0, 8.0)).unwrap();
    let exits = select(&outer.impacts, None, Edge::Exit);
    let a0 = exits[0].amplitude;
    assert!(exits.iter().all(|i| (i.amplitude - a0).abs() < 1e-9 * a0));
    // At the bottom of the default load zone: almost full load.
    assert!(a0 > 0.999 * 10.0 && a0 <= 10.0);
}

#[test]
fn ball_hits_are_modulated_at_the_cage_rate() {
    let cfg = constant(FaultKind::Ball, 60.0, 10.0);
    let out = generate(&cfg).unwrap();
    let o = cfg.geometry.orders();
    for i in &out.impacts {
        assert_eq!(i.ball, cfg.faulty_ball);
        let ball_deg = -1.7 + o.ftf * i.shaft_angle_deg;
        let diff = (ball_deg - i.contact_position_deg).rem_euclid(360.0);
        assert!(diff.min(360.0 - diff) < 1e-6);
    }
    // 10 revolutions at FTF 0.441: the faulty ball passes the load zone 4 times; its hits are
    // strong there and weak elsewhere.
    let strong = out.impacts.iter().filter(|i| i.load_factor > 0.9).count();
    let weak = out.impacts.iter().filter(|i| i.load_factor < 0.1).count();
    assert!(strong > 5 && weak > 20, "{strong} strong, {weak} weak");
}

#[test]
fn raw_angle_channel_converts_back_to_the_true_angle() {
    let base = SynthConfig {
        profile: MotionProfile::Sinusoidal {
            amplitude_deg: 400.0,
            period_s: 2.0,
        },
        duration_s: 2.0,
        sample_rate_hz: 5_000.0,
        angle_offset_deg: 33.0,
        fault: None,
        ..SynthConfig::default()
    };
    for channel in [
        AngleChannel::Degrees,
        AngleChannel::Radians,
        AngleChannel::WrappedDegrees,
        AngleChannel::WrappedRadians,
        AngleChannel::Volts { deg_per_volt: 36.0 },
        AngleChannel::Volts {
            deg_per_volt: -72.0,
        },
    ] {
        let out = generate(&SynthConfig {
            angle_channel: channel,
            ..base.clone()
        })
        .unwrap();
        let reading_deg: Vec<f64> = match channel {
            AngleChannel::Degrees | AngleChannel::WrappedDegrees => out.raw_angle.clone(),
            AngleChannel::Radians | AngleChannel::WrappedRadians => {
                out.raw_angle.iter().map(|r| r.to_degrees()).collect()
            }
            AngleChannel::Volts { deg_per_volt } => {
                out.raw_angle.iter().map(|v| v * deg_per_volt).collect()
            }
        };
        let wrapped = matches!(
            channel,
            AngleChannel::WrappedDegrees | AngleChannel::WrappedRadians
        );
        if wrapped {
            assert!(reading_deg.iter().all(|a| (0.0..360.0 + 1e-9).contains(a)));
        }
        // Unwrap by the shortest step, then add the offset.
        let mut turns = 0.0;
        let mut prev = reading_deg[0];
        let truth = &out.recording.shaft_angle_deg;
        // The first sample is at θ = 0, so the reading is −offset (wrapped: 327°).
        let start_turns = ((truth[0] - 33.0 - reading_deg[0]) / 360.0).round();
        for (r, t) in reading_deg.iter().zip(truth) {
            if wrapped {
                let step = r - prev;
                if step > 180.0 {
                    turns -= 1.0;
                } else if step < -180.0 {
                    turns += 1.0;
                }
            }
            prev = *r;
            let recovered = r + 360.0 * (turns + start_turns) + 33.0;
            assert!(
                (recovered - t).abs() < 1e-9,
                "{channel:?}: {recovered} vs {t}"
            );
        }
    }
}

#[test]
fn angle_noise_and_quantisation_have_the_configured_size() {
    let cfg = SynthConfig {
        fault: None,
        duration_s: 4.0,
        sample_rate_hz: 10_000.0,
        angle_noise_deg: 0.1,
        ..SynthConfig::default()
    };
    let out = generate(&cfg).unwrap();
    let err: Vec<f64> = out
        .raw_angle
        .iter()
        .zip(&out.recording.shaft_angle_deg)
        .map(|(r, t)| r - t)
        .collect();
    let rms = (err.iter().map(|e| e * e).sum::<f64>() / err.len() as f64).sqrt();
    assert!((rms - 0.1).abs() < 0.002, "{rms}");
    let q = generate(&SynthConfig {
        angle_noise_deg: 0.0,
        angle_quantum_deg: 360.0 / 4096.0,
        ..cfg
    })
    .unwrap();
    for (r, t) in q.raw_angle.iter().zip(&q.recording.shaft_angle_deg) {
        let counts = r / (360.0 / 4096.0);
        assert!((counts - counts.round()).abs() < 1e-6);
        assert!(t - r >= -1e-9 && t - r < 360.0 / 4096.0 + 1e-9);
    }
}

#[test]
fn noise_rms_and_impulse_peak_match_the_configuration() {
    let cfg = SynthConfig {
        duration_s: 20.0,
        sample_rate_hz: 20_000.0,
        profile: MotionProfile::Constant { speed_rpm: 10.0 },
        snr: 7.0,
        noise_rms: 0.25,
        amplitude_jitter: 0.0,
        ..SynthConfig::default()
    };
    let faulty = generate(&cfg).unwrap();
    let healthy = generate(&SynthConfig {
        fault: None,
        ..cfg.clone()
    })
    .unwrap();
    let n = healthy.recording.len() as f64;
    let rms = (healthy.recording.accel.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    assert!((rms - 0.25).abs() < 0.01 * 0.25, "noise rms {rms}");
    // Separate random streams: the noise is identical, so the difference is the hits alone.
    let hits: Vec<f64> = faulty
        .recording
        .accel
        .iter()
        .zip(&healthy.recording.accel)
        .map(|(a, b)| a - b)
        .collect();
    let fs = cfg.sample_rate_hz;
    let exits = select(&faulty.impacts, None, Edge::Exit);
    assert!(exits.len() >= 10);
    for i in &exits {
        let start = (i.time_s * fs) as usize;
        let window = &hits[start..(start + 100).min(hits.len())];
        let peak = window.iter().fold(0.0f64, |m, v| m.max(*v));
        // Sampling the peak of a 1750 Hz ringing at 20 kHz loses at most 1 − cos(π·1750/20000).
        assert!(
            peak <= i.amplitude * 1.001 && peak > i.amplitude * 0.95,
            "{peak} vs {}",
            i.amplitude
        );
        // Full-load exit hit: snr × noise_rms.
        assert!((i.amplitude - 7.0 * 0.25).abs() < 0.01 * 7.0 * 0.25);
    }
}

#[test]
fn spurious_impulses_and_hum_are_as_configured() {
    let cfg = SynthConfig {
        fault: None,
        duration_s: 50.0,
        sample_rate_hz: 5_000.0,
        spurious_impulses_per_s: 4.0,
        ..SynthConfig::default()
    };
    let out = generate(&cfg).unwrap();
    // Poisson with mean 200: within 4 standard deviations.
    let count = out.spurious.len() as f64;
    assert!((count - 200.0).abs() < 4.0 * 200f64.sqrt(), "{count}");
    assert!(out
        .spurious
        .iter()
        .all(|s| s.amplitude.abs() <= 2.0 * cfg.snr && s.time_s < cfg.duration_s));
    assert!(out.spurious.windows(2).all(|w| w[0].time_s <= w[1].time_s));
    assert!(out.spurious.iter().any(|s| s.amplitude < 0.0));
    assert!(out.impacts.is_empty());
    // The peak ratio scales every impulse and keeps their times (same random draws).
    let small = generate(&SynthConfig {
        spurious_peak_ratio: 0.5,
        ..cfg.clone()
    })
    .unwrap();
    assert_eq!(small.spurious.len(), out.spurious.len());
    for (a, b) in small.spurious.iter().zip(&out.spurious) {
        assert_eq!(a.time_s, b.time_s);
        assert!((a.amplitude - 0.25 * b.amplitude).abs() <= 1e-12 * b.amplitude.abs());
    }

    let quiet = SynthConfig {
        spurious_impulses_per_s: 0.0,
        duration_s: 3.0,
        ..cfg
    };
    let off = generate(&quiet).unwrap();
    let on = generate(&SynthConfig {
        hum_amplitude: 0.8,
        hum_hz: 60.0,
        hum_harmonics: 3,
        ..quiet.clone()
    })
    .unwrap();
    let hum: Vec<f64> = on
        .recording
        .accel
        .iter()
        .zip(&off.recording.accel)
        .map(|(a, b)| a - b)
        .collect();
    // Slow reference: least-squares fit of sin/cos at each harmonic gives amplitude 0.8 / k,
    // and the residual is round-off.
    let fs = quiet.sample_rate_hz;
    let mut residual = hum.clone();
    for k in 1..=3 {
        let w = TAU * 60.0 * k as f64;
        let (mut s, mut c) = (0.0, 0.0);
        for (i, h) in hum.iter().enumerate() {
            let t = i as f64 / fs;
            s += h * (w * t).sin();
            c += h * (w * t).cos();
        }
        let (s, c) = (2.0 * s / hum.len() as f64, 2.0 * c / hum.len() as f64);
        let amplitude = s.hypot(c);
        assert!(
            (amplitude - 0.8 / k as f64).abs() < 1e-6,
            "harmonic {k}: {amplitude}"
        );
        for (i, r) in residual.iter_mut().enumerate() {
            let t = i as f64 / fs;
            *r -= s * (w * t).sin() + c * (w * t).cos();
        }
    }
    let worst = residual.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    assert!(worst < 1e-9, "hum residual {worst}");
}

#[test]
fn speed_exponent_weakens_slow_hits() {
    let cfg = SynthConfig {
        fault: Some(FaultKind::InnerRace),
        profile: MotionProfile::OneWay {
            mean_rpm: 60.0,
            variation: 0.5,
            modulation_period_s: 2.0,
            modulation: SpeedModulation::Sinusoidal,
        },
        duration_s: 6.0,
        sample_rate_hz: 5_000.0,
        amplitude_jitter: 0.0,
        load_floor: 1.0,
        impact_speed_exponent: 1.0,
        ..SynthConfig::default()
    };
    let out = generate(&cfg).unwrap();
    let max_w = 1.5 * 60.0 / 60.0 * TAU;
    for i in &out.impacts {
        let w = 60.0 / 60.0 * TAU * (1.0 + 0.5 * (TAU * i.time_s / 2.0).sin());
        let edge = if i.edge == Edge::Exit { 1.0 } else { 0.55 };
        // The profile's sampled maximum is within 1e-6 of the analytic 1.5 ω̄.
        assert!((i.amplitude - cfg.snr * edge * w / max_w).abs() < 1e-5);
    }
}

#[test]
fn every_profile_generates_and_one_way_hits_keep_their_angle_spacing() {
    for profile in [
        MotionProfile::Sinusoidal {
            amplitude_deg: 200.0,
            period_s: 3.0,
        },
        MotionProfile::OneWay {
            mean_rpm: 40.0,
            variation: 0.5,
            modulation_period_s: 1.0,
            modulation: SpeedModulation::SmoothRandom,
        },
        MotionProfile::StartStop {
            max_rpm: 40.0,
            mean_segment_s: 0.7,
        },
        MotionProfile::Trapezoidal {
            speed_rpm: 30.0,
            stroke_s: 1.0,
            dwell_s: 0.2,
            ramp_s: 0.2,
        },
    ] {
        let cfg = SynthConfig {
            profile,
            duration_s: 8.0,
            sample_rate_hz: 10_000.0,
            ..SynthConfig::default()
        };
        let out = generate(&cfg).unwrap();
        assert!(!out.impacts.is_empty(), "{profile:?}");
        assert!(out.recording.accel.iter().all(|v| v.is_finite()));
        if matches!(profile, MotionProfile::OneWay { .. }) {
            // Non-uniform speed, no slip: the angle spacing is still exactly 102°.
            let exits = select(&out.impacts, None, Edge::Exit);
            assert_all_near(&spacings(&exits), 102.0, 0.05, "one-way");
        }
    }
}

#[test]
fn invalid_settings_are_rejected_with_the_bad_value() {
    let ok = SynthConfig::default();
    ok.validate().unwrap();
    let err = |cfg: SynthConfig| generate(&cfg).unwrap_err();
    assert_eq!(
        err(SynthConfig {
            slip: 0.3,
            ..ok.clone()
        }),
        SynthError::InvalidParameter {
            name: "slip",
            value: 0.3,
            expected: "0 ≤ slip ≤ 0.2"
        }
    );
    assert!(matches!(
        err(SynthConfig {
            sample_rate_hz: 4000.0,
            ..ok.clone()
        }),
        SynthError::SampleRateTooLow {
            min_sample_rate_hz,
            ..
        } if min_sample_rate_hz == 4375.0
    ));
    assert_eq!(
        err(SynthConfig {
            faulty_ball: 8,
            ..ok.clone()
        }),
        SynthError::FaultyBall { ball: 8, balls: 8 }
    );
    assert!(matches!(
        err(SynthConfig {
            duration_s: 1e-9,
            ..ok.clone()
        }),
        SynthError::SampleCount { .. }
    ));
    let mut bad_geometry = ok.clone();
    bad_geometry.geometry.balls = 2;
    assert!(matches!(err(bad_geometry), SynthError::Geometry(_)));
    for cfg in [
        SynthConfig {
            duration_s: f64::NAN,
            ..ok.clone()
        },
        SynthConfig {
            fault_width_deg: 50.0,
            ..ok.clone()
        },
        SynthConfig {
            damping_ratio: 1.0,
            ..ok.clone()
        },
        SynthConfig {
            noise_rms: -1.0,
            ..ok.clone()
        },
        SynthConfig {
            angle_channel: AngleChannel::Volts { deg_per_volt: 0.0 },
            ..ok.clone()
        },
        SynthConfig {
            hum_amplitude: 1.0,
            hum_hz: 5000.0,
            ..ok.clone()
        },
        SynthConfig {
            second_mode: Some(ResonanceMode {
                frequency_hz: 9000.0,
                damping_ratio: 0.1,
                relative_gain: 0.5,
            }),
            ..ok.clone()
        },
        SynthConfig {
            profile: MotionProfile::Constant {
                speed_rpm: f64::INFINITY,
            },
            ..ok.clone()
        },
    ] {
        assert!(generate(&cfg).is_err(), "{cfg:?}");
    }
}

#[test]
fn error_messages_name_the_field_and_value() {
    let e = SynthConfig {
        load_floor: 1.5,
        ..SynthConfig::default()
    }
    .validate()
    .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("load_floor") && msg.contains("1.5"), "{msg}");
}

/// Regression: a trapezoid with no ramp and a stroke that is not a whole number of samples
/// gave an infinite angle where rounding put the time a hair past the end of a stroke.
#[test]
fn trapezoid_without_ramp_stays_finite_at_stroke_ends() {
    let cfg = SynthConfig {
        profile: MotionProfile::Trapezoidal {
            speed_rpm: 6.0,
            stroke_s: 1.667,
            dwell_s: 1.0,
            ramp_s: 0.0,
        },
        duration_s: 10.0,
        sample_rate_hz: 5000.0,
        resonance_hz: 1500.0,
        ..SynthConfig::default()
    };
    let out = generate(&cfg).expect("generates");
    assert!(out.recording.shaft_angle_deg.iter().all(|a| a.is_finite()));
    let max = out
        .recording
        .shaft_angle_deg
        .iter()
        .cloned()
        .fold(f64::MIN, f64::max);
    assert!((max - 36.0 * 1.667).abs() < 0.01, "{max}");
}

#[test]
fn noise_free_recordings_are_the_hits_alone() {
    let cfg = SynthConfig {
        noise_rms: 0.0,
        snr: 4.0,
        amplitude_jitter: 0.0,
        duration_s: 4.0,
        sample_rate_hz: 20_000.0,
        profile: MotionProfile::Constant { speed_rpm: 20.0 },
        ..SynthConfig::default()
    };
    let out = generate(&cfg).unwrap();
    let peak = out
        .recording
        .accel
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    // Full-load exit hits peak at snr (sampled at 20 kHz: within 4 %).
    assert!(peak <= 4.0 && peak > 0.96 * 4.0, "{peak}");
    // Before the first hit the signal is exactly zero.
    let first = (out.impacts[0].time_s * 20_000.0) as usize;
    assert!(out.recording.accel[..first].iter().all(|v| *v == 0.0));
}
