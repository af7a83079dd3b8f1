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

/// A seeded stream of standard normal samples for test signals: Box–Muller on
/// [`uniform_lcg`], `√(−2 ln(1 − u))·cos(2πv)`.
pub(crate) fn normal_lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = uniform_lcg(seed);
    move || {
        let (u, v) = (1.0 - rng(), rng());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A Rayleigh sample (the envelope of unit Gaussian noise) from a uniform `u` in [0, 1), by
/// inversion.
pub(crate) fn rayleigh(u: f64) -> f64 {
    (-2.0 * (1.0 - u).ln()).sqrt()
}

/// The histogram (default settings) of one forward pass over 0–300°, 200 samples a degree, of
/// a Rayleigh envelope (the envelope of unit Gaussian noise) plus bumps `(angle, height)` a
/// few samples wide.
pub(crate) fn one_pass_hist(bumps: &[(f64, f64)], seed: u64) -> crate::histogram::AngleHistogram {
    one_pass_hist_with(rayleigh, 0.02, bumps, seed)
}

/// [`one_pass_hist`] with its noise (`noise` of a uniform draw in [0, 1)) and the half-width
/// of its bumps, degrees, given.
pub(crate) fn one_pass_hist_with(
    noise: fn(f64) -> f64,
    bump_half_width_deg: f64,
    bumps: &[(f64, f64)],
    seed: u64,
) -> crate::histogram::AngleHistogram {
    let mut next = uniform_lcg(seed);
    let n = 60_000;
    let angle: Vec<f64> = (0..n).map(|i| i as f64 * 300.0 / n as f64).collect();
    let amp: Vec<f64> = angle
        .iter()
        .map(|&a| {
            let mut x = noise(next());
            for &(at, height) in bumps {
                if (a - at).abs() < bump_half_width_deg {
                    x += height;
                }
            }
            x
        })
        .collect();
    let dir = vec![crate::angle::Direction::Forward; n];
    crate::histogram::build(
        &angle,
        &amp,
        &dir,
        &[],
        &crate::histogram::HistogramConfig::default(),
    )
    .unwrap()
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

/// The histogram of passes over `0..span_deg` in the given directions (a reverse pass runs
/// from `span_deg` down), `per_pass` samples each of the noise `noise(u)` of a uniform `u` in
/// [0, 1) plus `signal(pass, direction, angle)`, with the default histogram settings.
pub(crate) fn stroke_passes_hist(
    directions: &[crate::angle::Direction],
    span_deg: f64,
    per_pass: usize,
    noise: fn(f64) -> f64,
    seed: u64,
    signal: impl Fn(usize, crate::angle::Direction, f64) -> f64,
) -> crate::histogram::AngleHistogram {
    let mut next = uniform_lcg(seed);
    let (mut angle, mut amp, mut dir, mut passes) = (vec![], vec![], vec![], vec![]);
    for (p, &d) in directions.iter().enumerate() {
        let start = angle.len();
        for i in 0..per_pass {
            let a = i as f64 * span_deg / per_pass as f64;
            let a = if d == crate::angle::Direction::Reverse {
                span_deg - a
            } else {
                a
            };
            angle.push(a);
            amp.push(noise(next()) + signal(p, d, a));
            dir.push(d);
        }
        passes.push(pass_to_end(start, &angle, &dir));
    }
    crate::histogram::build(
        &angle,
        &amp,
        &dir,
        &passes,
        &crate::histogram::HistogramConfig::default(),
    )
    .unwrap()
}
