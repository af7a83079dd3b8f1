//! Helpers for the unit tests only.

/// A deterministic uniform generator on [0, 1) for test signals: Knuth's MMIX linear
/// congruential step, top 53 bits. Tests need a seeded, dependency-free stream whose values are
/// the same on every platform; its statistical quality is ample for noise fixtures.
pub(crate) fn uniform_lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The pass of the samples `start..` to the end of `angle_deg` so far, in the direction of its
/// first sample: what a fixture that builds passes one after the other appends.
pub(crate) fn pass_to_end(
    start: usize,
    angle_deg: &[f64],
    direction: &[crate::angle::Direction],
) -> crate::angle::Pass {
    crate::angle::Pass {
        start,
        end: angle_deg.len(),
        direction: direction[start],
        start_deg: angle_deg[start],
        end_deg: angle_deg[angle_deg.len() - 1],
    }
}

/// The shaft stage of a recording with the default angle settings.
pub(crate) fn shaft_of(rec: &crate::Recording) -> crate::angle::ShaftAngle {
    crate::angle::process(
        &rec.shaft_angle_deg,
        rec.sample_rate_hz,
        &crate::angle::AngleConfig::default(),
    )
    .unwrap()
}
