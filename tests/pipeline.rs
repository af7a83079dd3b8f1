//! End-to-end diagnoses of synthetic noisy recordings through the library.

use angle_diag::bearing::BearingGeometry;
use angle_diag::companion::CompanionSearch;
use angle_diag::diagnose::{diagnose, DiagnoseConfig};
use angle_diag::matching::Verdict;
use angle_diag::synth::{generate, MotionProfile, SpeedModulation, SynthConfig};
use angle_diag::FaultKind;

fn paper() -> BearingGeometry {
    BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap()
}

/// The paper's profile (1 RPM, 24 s strokes, 5 s dwells), one cycle, at a moderate SNR of 8
/// (impulse peak over noise RMS).
fn paper_case(fault: Option<FaultKind>, seed: u64) -> SynthConfig {
    let mut c = SynthConfig {
        fault,
        duration_s: 58.0,
        sample_rate_hz: 4000.0,
        resonance_hz: 1400.0,
        snr: 8.0,
        slip: 0.01,
        seed,
        ..SynthConfig::default()
    };
    // Spalls placed so that at least two hit groups fall in the load zone.
    match fault {
        Some(FaultKind::InnerRace) => c.fault_position_deg = 210.0,
        Some(FaultKind::Ball) => {
            c.faulty_ball = 6;
            c.fault_position_deg = 90.0;
        }
        _ => {}
    }
    c
}

fn verdict(cfg: &SynthConfig) -> (Verdict, angle_diag::diagnose::Diagnosis) {
    let out = generate(cfg).expect("synth");
    let d = diagnose(&out.recording, &DiagnoseConfig::new(cfg.geometry)).expect("diagnose");
    (d.verdict, d)
}

#[test]
fn each_fault_is_found_on_the_paper_profile() {
    for (fault, expected, spacing) in [
        (FaultKind::OuterRace, Verdict::OuterRace, 102.0),
        (FaultKind::InnerRace, Verdict::InnerRace, 80.5),
        (FaultKind::Ball, Verdict::Ball, 42.9),
    ] {
        for seed in [1, 2] {
            let (v, d) = verdict(&paper_case(Some(fault), seed));
            assert_eq!(v, expected, "{fault} seed {seed}:\n{}", d.explanation);
            let best = d
                .matching
                .matches
                .iter()
                .filter(|m| m.fault == fault)
                .max_by(|a, b| a.score.total_cmp(&b.score))
                .unwrap();
            assert!(
                (best.spacing_deg / f64::from(best.multiple) - spacing).abs() < 2.0,
                "{fault}: {best:?}"
            );
        }
    }
}

#[test]
fn outer_race_peaks_sit_where_the_hits_are() {
    // SIMULATOR-NOTES: hits at about 0.6° and 7.1°, then 102.6° and 109.1°.
    let cfg = paper_case(Some(FaultKind::OuterRace), 3);
    let out = generate(&cfg).unwrap();
    let d = diagnose(&out.recording, &DiagnoseConfig::new(paper())).unwrap();
    assert_eq!(d.verdict, Verdict::OuterRace);
    let g = &d.peaks.groups;
    assert_eq!(g.len(), 2, "{g:?}");
    for p in g.iter().flat_map(|g| &g.peaks) {
        let nearest = out
            .impacts
            .iter()
            .map(|h| (h.shaft_angle_deg - p.angle_deg).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 1.5,
            "peak at {} is {nearest}° from every hit",
            p.angle_deg
        );
    }
    assert!(g.iter().all(|g| g.passes == 2));
}

#[test]
fn each_fault_is_found_on_non_uniform_one_way_rotation() {
    for (fault, expected) in [
        (FaultKind::OuterRace, Verdict::OuterRace),
        (FaultKind::InnerRace, Verdict::InnerRace),
        (FaultKind::Ball, Verdict::Ball),
    ] {
        let cfg = SynthConfig {
            fault: Some(fault),
            profile: MotionProfile::OneWay {
                mean_rpm: 20.0,
                variation: 0.5,
                modulation_period_s: 3.0,
                modulation: SpeedModulation::SmoothRandom,
            },
            duration_s: 15.0,
            sample_rate_hz: 10_000.0,
            resonance_hz: 2500.0,
            snr: 6.0,
            slip: 0.01,
            seed: 7,
            ..SynthConfig::default()
        };
        let (v, d) = verdict(&cfg);
        assert_eq!(v, expected, "{fault}:\n{}", d.explanation);
    }
}

#[test]
fn healthy_recordings_give_none() {
    for seed in 10..14 {
        let (v, d) = verdict(&paper_case(None, seed));
        assert_eq!(v, Verdict::None, "seed {seed}: {}", d.explanation);
    }
    // Also on one-way rotation, where every band is passed once.
    let cfg = SynthConfig {
        fault: None,
        profile: MotionProfile::OneWay {
            mean_rpm: 30.0,
            variation: 0.5,
            modulation_period_s: 2.0,
            modulation: SpeedModulation::SmoothRandom,
        },
        duration_s: 20.0,
        sample_rate_hz: 10_000.0,
        resonance_hz: 2500.0,
        seed: 5,
        ..SynthConfig::default()
    };
    let (v, d) = verdict(&cfg);
    assert_eq!(v, Verdict::None, "{}", d.explanation);
}

#[test]
fn a_stroke_shorter_than_the_characteristic_angle_is_unidentified() {
    let cfg = SynthConfig {
        profile: MotionProfile::Trapezoidal {
            speed_rpm: 6.0,
            stroke_s: 1.7,
            dwell_s: 1.0,
            ramp_s: 0.0,
        },
        duration_s: 12.0,
        sample_rate_hz: 5000.0,
        resonance_hz: 1500.0,
        snr: 8.0,
        ..SynthConfig::default()
    };
    let (v, d) = verdict(&cfg);
    assert_eq!(v, Verdict::Unidentified, "{}", d.explanation);
    assert_eq!(d.peaks.groups.len(), 1);
}

#[test]
fn the_paper_s_mean_statistic_still_works_at_high_snr() {
    let mut cfg = paper_case(Some(FaultKind::OuterRace), 4);
    cfg.snr = 12.0;
    let out = generate(&cfg).unwrap();
    let mut dc = DiagnoseConfig::new(paper());
    dc.histogram.statistic = angle_diag::histogram::BandStatistic::Mean;
    let d = diagnose(&out.recording, &dc).unwrap();
    assert_eq!(d.verdict, Verdict::OuterRace, "{}", d.explanation);
}

/// The envelope order spectrum on a long one-way recording (40 revolutions at ±50 % speed):
/// each fault's line stands out at its order, and agrees with the histogram's verdict.
/// 40 revolutions of one-way rotation at 60 RPM ± 50 %, 10 kHz, resonance at 2.5 kHz.
fn one_way_40_rev(seed: u64) -> SynthConfig {
    SynthConfig {
        profile: MotionProfile::OneWay {
            mean_rpm: 60.0,
            variation: 0.5,
            modulation_period_s: 3.0,
            modulation: SpeedModulation::SmoothRandom,
        },
        duration_s: 40.0,
        sample_rate_hz: 10_000.0,
        resonance_hz: 2500.0,
        seed,
        ..SynthConfig::default()
    }
}

#[test]
fn order_spectrum_names_each_fault_on_long_one_way_rotation() {
    use angle_diag::diagnose::BandChoice;
    use angle_diag::order::OrderEvidence;
    for fault in FaultKind::ALL {
        let cfg = SynthConfig {
            fault: Some(fault),
            snr: 6.0,
            slip: 0.01,
            ..one_way_40_rev(21)
        };
        let out = generate(&cfg).unwrap();
        let mut dc = DiagnoseConfig::new(cfg.geometry);
        dc.band = BandChoice::Fixed {
            lo_hz: 1800.0,
            hi_hz: 3200.0,
        };
        let d = diagnose(&out.recording, &dc).unwrap();
        let OrderEvidence::Applied { best, segments, .. } = &d.order_evidence else {
            panic!("{fault}: {:?}", d.order_evidence);
        };
        assert!(*segments >= 7, "{segments}");
        assert_eq!(*best, Some(fault), "{fault}: {:?}", d.order_evidence);
        let line = d.order_evidence.line(fault).unwrap();
        assert!(line.significant && line.peak_to_floor > 3.0, "{line:?}");
        assert!(
            d.explanation.contains("order spectrum"),
            "{}",
            d.explanation
        );
    }
    // Healthy: no significant line.
    let cfg = SynthConfig {
        fault: None,
        ..one_way_40_rev(22)
    };
    let d = diagnose(
        &generate(&cfg).unwrap().recording,
        &DiagnoseConfig::new(cfg.geometry),
    )
    .unwrap();
    assert_eq!(d.verdict, Verdict::None, "{}", d.explanation);
    assert!(d.confidence > 0.5, "{}", d.confidence);
    if let angle_diag::order::OrderEvidence::Applied { best, .. } = &d.order_evidence {
        assert_eq!(*best, None, "{:?}", d.order_evidence);
    }
}

/// Faint ball hits on a slow start-stop record (0–1.5 RPM with reversals, SNR 3): each hit
/// group is seen on few passes and mostly below the significance threshold, so the groups
/// alone cannot name the fault; the comb scan finds the hits one ball angle apart and does.
/// The same record without the fault shows no significant comb. (By default the companion
/// search around the groups finds the fault first; it is limited to a lone group here so
/// that the comb scan's path is the one tested.)
#[test]
fn the_comb_scan_names_a_fault_whose_groups_alone_cannot() {
    let case = |fault| SynthConfig {
        fault,
        profile: MotionProfile::StartStop {
            max_rpm: 1.5,
            mean_segment_s: 2.0,
        },
        duration_s: 150.0,
        sample_rate_hz: 20_000.0,
        resonance_hz: 4000.0,
        snr: 3.0,
        slip: 0.01,
        seed: 4,
        ..SynthConfig::default()
    };
    let run_with = |cfg: &SynthConfig, companions: CompanionSearch| {
        let out = generate(cfg).expect("synth");
        let mut dc = DiagnoseConfig::new(cfg.geometry);
        dc.band = angle_diag::diagnose::BandChoice::Fixed {
            lo_hz: 3500.0,
            hi_hz: 4500.0,
        };
        dc.companion.mode = companions;
        diagnose(&out.recording, &dc).expect("diagnose")
    };
    let run = |cfg: &SynthConfig| run_with(cfg, CompanionSearch::LoneGroup);
    // By default the groups and their companions name the fault.
    let d = run_with(&case(Some(FaultKind::Ball)), CompanionSearch::Unresolved);
    assert_eq!(d.matching.verdict, Verdict::Ball, "{}", d.explanation);
    assert!(!d.companions.is_empty());
    let d = run(&case(Some(FaultKind::Ball)));
    assert_ne!(d.matching.verdict, Verdict::Ball, "{}", d.explanation);
    assert_eq!(
        d.comb_scan.decisive,
        Some(FaultKind::Ball),
        "{:?}",
        d.comb_scan
    );
    assert_eq!(d.verdict, Verdict::Ball, "{}", d.explanation);
    assert!(
        d.explanation.contains("comb of the ball"),
        "{}",
        d.explanation
    );
    let ball = d.comb_scan.of(FaultKind::Ball).unwrap();
    assert!(ball.teeth_deg.len() >= 4, "{ball:?}");
    assert!((ball.spacing_deg - 42.95).abs() < 0.05 * 42.95, "{ball:?}");

    let h = run(&case(None));
    assert!(!h.comb_scan.any_significant, "{:?}", h.comb_scan);
    assert_eq!(h.verdict, Verdict::None, "{}", h.explanation);
}
