//! Peak detection in the angle histogram, and grouping of entry/exit peaks.
//!
//! # Significance
//! The baseline of band `k` is the running median of the tested bands within ±½
//! [`PeakConfig::baseline_window_deg`]: it follows slow changes of the background along the
//! angle (stroke ends, speed-dependent noise) but not a group, which is much narrower.
//! A band value is an average over `c` terms ([`AngleHistogram::terms`]: samples for the mean
//! and RMS statistics, chunk maxima for the pass-peak statistic), so under noise alone its spread shrinks like 1/√c. Each tested
//! band is standardised as `u_k = (v_k − baseline_k) · √c_k`, and the robust scale of `u`
//! (1.4826 × its median absolute deviation) turns it into a z-score that does not depend on
//! how long the shaft lingered in the band. Bands with less than
//! [`PeakConfig::min_coverage_fraction`] of the median sample count are not tested.
//!
//! The threshold allows for the number of bands tested (a Bonferroni correction): with `n`
//! bands and a family-wise false-alarm probability α, `z_thr = Φ⁻¹(1 − α / n) + margin`, with
//! Φ the standard normal distribution. α defaults to 0.01. The margin (default 0.5) allows
//! for what the Gaussian bound leaves out: band statistics of impulsive signals have heavier
//! tails than a normal. The error of the estimated scale is allowed for explicitly (below,
//! "The noise floor is itself estimated").
//!
//! The Gaussian bound is right for band means over many samples. The pass-peak statistic is
//! different: each term is the maximum of many noise samples, an extreme-value variable whose
//! right tail is exponential (a Gumbel law), and a band value is the mean of `T` such terms
//! ([`AngleHistogram::terms`]; `T = 1` on one-way rotation, where every band is passed once).
//! For it the threshold of band `k` is the `1 − α/n` quantile of the mean of `T_k` standard
//! Gumbel variables, expressed in the same median/MAD units as the z-scores
//! ([`gumbel_mean_z_quantile`], computed by repeated convolution on a grid). The larger of
//! the two thresholds is used.
//!
//! The z-scores of all bands share one baseline and one scale, whatever their number of
//! terms, so a band's threshold is its law's `1 − α/n` quantile expressed against the median
//! and the MAD of the *mixture* of the tested bands' laws, weighted by how many bands have
//! each number of terms ([`pass_peak_thresholds`]), not against its own law's. The
//! difference matters where the law is skewed: on a one-way record at ±50 % speed, where 8 %
//! of the bands hold two terms and the rest one, a band of two terms measured in its own
//! law's units had thresholds about one z lower than in the shared units, and pure noise
//! gave a group on 3 of 20 records at α = 0.01 (1 of 20 in the shared units).
//!
//! The Gumbel law is the limit of the maximum of many independent exponentials. A term's
//! samples are not independent: the envelope of a band `B` wide changes over about `1/B`
//! seconds, so a chunk of `M` samples at `f_s` holds about `k = M·B/f_s` independent values,
//! and where `k` is small (a narrow band on a fast shaft, which crosses a 1° band in a few
//! milliseconds) the maximum of so few values has a much heavier tail in median/MAD units
//! than the Gumbel law: at tail probability 10⁻⁴ the z quantile is 11.9 for one value, 9.5
//! at k = 1, 8.6 at k = 2, against 7.8 for the Gumbel law, and a threshold set by the Gumbel
//! law gives false alarms there. So the threshold uses the law of the maximum of `n`
//! independent standard exponentials ([`max_exp_mean_z_quantile`]) with
//! `n = 1 + 1.2·k` ([`independent_per_term`], [`PeakConfig::independent_per_term`]). The
//! factor was measured on this pipeline (Butterworth order 4 zero-phase band-pass, FFT
//! Hilbert envelope; Gaussian noise at 50 kHz, bands of 2 and 8 kHz, 16 M samples): the `n`
//! whose median/MAD ratio matches that of the chunk maxima is 1.1 at k = 0.1, 2.0–2.2 at
//! k = 1, 3.2–3.3 at k = 2, 6.5–6.8 at k = 5, 10.3–10.7 at k = 8 and 25.6 at k = 20, and the
//! law with that `n` matches the measured 10⁻⁴ and 10⁻³ quantiles within their scatter
//! (about 0.3 z) for k ≤ 3; for larger `k` the measured tail is at or a little below the
//! law's, so the threshold errs on the safe side. The Gumbel limit is used from n = 512 on.
//!
//! Besides being significant, a peak must rise [`PeakConfig::min_prominence`] above its local
//! baseline, in units of the largest band. On a nearly noise-free recording (a simulation)
//! the robust scale is almost zero and every ripple would be "significant"; no engineer would
//! act on a group a few percent above the floor.
//!
//! ## The noise floor is itself estimated
//! The thresholds above are quantiles in the *population's* median/MAD units, but a z-score
//! is formed with the median and MAD of the bands at hand. On a short stroke those are few (a
//! pitch bearing's slew of 16°, 16 bands), the sample MAD is often well below the population's,
//! and every z is inflated with it: the law's tail is exponential, so an error of the scale
//! changes the tail probability by a factor that grows with the threshold. In NumPy
//! simulations during development (bands of 4 Gumbel terms, the largest z of a histogram
//! against the threshold at 5·10⁻⁴/n), the law's threshold was exceeded by 1.6 % of 16-band
//! histograms (30 times the level), 0.5 % of 64-band ones and 0.08 % of 300-band ones with a
//! 31-band running median (1.7 times).
//!
//! So each threshold is the `z` that a band of its law exceeds with probability `p` *given*
//! the estimation ([`ScaleEstimate`]): the root of `E[S(z·e^η + δ)] = p`, with `S` the
//! band's survival function in population units, `η ~ N(0, 1.361/n)` the log of the MAD's
//! relative error over the `n` tested bands (the MAD's asymptotic efficiency of 36.7 % at the
//! normal, Rousseeuw & Croux, JASA 88 (1993), Table 1) and `δ ~ N(0, (π/2)(1/w + 1/n))` the
//! error of a median over the `w` bands of a baseline window and of the centre, in z units.
//! The log-normal form keeps the scale positive, which a normal error of the scale does not:
//! on 16 bands that form gave no root below z = 25. In the same simulations the allowance held
//! 0.18 %, 0.13 % and 0.050 % (16, 64 and 300 bands; the level 0.05 %). It is never below the
//! law's own quantile, and the Gaussian bound gets it too
//! ([`normal_threshold_estimated`], tested against a direct simulation of 16 normal bands).
//! At 5·10⁻⁴/n and bands of 4 Gumbel terms it raises the threshold from 5.98 to 9.13 on 16
//! bands, from 6.65 to 7.64 on 64 (31-band windows) and from 7.39 to 7.70 on 300.
//!
//! Measured (2026-12-25) as isolation / detection / false alarms / `unidentified` when not
//! isolable, against the build without it: dev seeds 1000–1299 0.65 / 0.80 / 0.03 / 0.72 →
//! 0.64 / 0.79 / 0.03 / 0.72, seeds 1300–1599 0.52 / 0.72 / 0.12 / 0.52 → 0.52 / 0.71 / 0.12
//! / 0.50, the simulator's dev set 0.50 / 0.71 / 0.10 / 0.63 → 0.50 / 0.71 / 0.07 / 0.63,
//! and the two slices whose false alarms prompted it (seeds 3700–4299) 0.61 / 0.77 / 0.26 /
//! 0.61 → 0.61 / 0.76 / 0.23 / 0.56 and 0.55 / 0.73 / 0.26 / 0.69 → 0.54 / 0.73 / 0.24 /
//! 0.67. Over the 1300 cases: four false alarms fewer (strokes of 10, 93 and 220° and a
//! simulated trapezoid), six isolations and four `unidentified` verdicts of cases that cannot
//! be isolated lost, mostly weak second groups on histograms of 250–475 bands, which the
//! stricter threshold now calls noise at the stated level. On a slice chosen on nothing (seeds
//! 4300–4599) 0.59 / 0.74 / 0.23 / 0.47 → 0.58 / 0.72 / 0.19 / 0.47; on the held-out sets
//! synthetic 0.67 / 0.86 / 0.15 / 0.73 both ways and simulated 0.46 / 0.69 / 0.15 / 0.68 →
//! 0.46 / 0.67 / 0.15 / 0.68. It trades about one false alarm for one or two weak detections;
//! kept because α is what the report promises, and on short strokes it was many times
//! exceeded.
//!
//! # Consistency across directions
//! A fault hit recurs at the same shaft angle on every pass over its spall, in both
//! directions of an oscillating stroke (entry and exit swap roles, so their heights differ, but
//! both edges are struck each way). A spurious impulse (a knock, a tool, an electrical spike)
//! happens once, during one pass, so it raises the histogram of one direction only, and the
//! pass-peak average does not dilute it much when a band has few passes. So, where both
//! directions cover a group, each direction's histogram ([`AngleHistogram::by_direction`]) is
//! standardised like the combined one (running-median baseline, √terms weighting, median/MAD
//! scale; a direction's terms are taken as the band's terms in proportion to its samples), and
//! a significant peak is kept only if each direction reaches
//! max([`PeakConfig::direction_consistency_z`], [`PeakConfig::direction_consistency_ratio`] ·
//! z) (defaults 2 and 0.25, z the peak's combined z) within its band ± 1 and
//! [`PeakConfig::direction_spread_deg`] (4° of race arc, as shaft angle: 9° for the paper's
//! bearing) more. The ± 1 allows for slip moving a
//! hit between passes; the reach, for the spall's two edges: an edge is struck as an exit,
//! the stronger hit, one way and as an entry the other way, whose exit lies at the other edge
//! a spall width away, and at low SNR only the exits clear the noise (dev case 1290: exits at
//! 63° going forward and at 61.5° going back, entries at 40 % of their height; the ± 1 check
//! dropped both). The relative part keeps the wider reach from letting noise vouch for an
//! impulse: a one-off impulse of combined z = 20 needs z ≥ 5 the other way. The check is per
//! peak, before grouping: a group spanning several bands would give noise more chances to
//! pass it. On the dev set (300 cases) this reach with ratio 0.25 against ± 1 alone:
//! detection 0.79 → 0.81, false alarms 0.17 → 0.15, "unidentified" when not isolable 0.68 →
//! 0.72, isolation 0.57 unchanged (a fixed 4° of shaft angle gave 0.80 / 0.15 / 0.70 and lost
//! the paper recording's entry edge, 7° from its exit); ratio 0.35 gave the same within a
//! case or two, and without the ratio the reach passed impulses (isolation 0.54).
//!
//! **Which side.** Entry comes before exit in time, and time runs with the angle on a
//! forward pass and against it on a reverse one. So a spall whose edges lie at shaft angles
//! `a < b` is struck hardest at `b` going forward and at `a` going back, and each
//! direction's exit lies on its own side of the other's: the forward row is searched over
//! the band ± 1 and the reach *above* it, the reverse row over the band ± 1 and the reach
//! *below* it. A strong peak going forward is then vouched for only by the other direction's
//! exit where the spall puts it, and an impulse by half as many noise bands and impulses as
//! a reach on both sides gave (the applicability, whether both directions cover the band ±
//! the reach, is unchanged). Measured (2026-12-25) against the reach on both sides,
//! isolation / detection / false alarms / `unidentified` when not isolable: dev seeds
//! 1000–1299 0.64 / 0.80 / 0.03 / 0.72 → 0.65 / 0.80 / 0.03 / 0.72, seeds 1300–1599 0.52 /
//! 0.72 / 0.13 / 0.55 → 0.52 / 0.72 / 0.12 / 0.52, the simulator's dev set 0.50 / 0.72 /
//! 0.12 / 0.65 → 0.50 / 0.71 / 0.10 / 0.63, and on a slice chosen on nothing (seeds
//! 3700–3999, `--first 2700`) 0.61 / 0.77 / 0.26 / 0.61 both ways (seven verdicts that were
//! wrong changed to other wrong ones). Over the four sets: two false alarms fewer (1332,
//! 2000068), one more fault isolated, two fewer cases that cannot be isolated called
//! `unidentified`; within noise. Kept because it is what the kinematics say, and a smaller
//! window lets fewer one-off impulses vouch for each other.
//!
//! **One pass each way.** Where at most two passes cover a peak's band (a stroke end, a
//! slew made once each way), each direction's band value is one pass's chunk maximum, a
//! heavy-tailed noise variable, and the reach spans about a dozen such bands (± 1 and 9° on
//! its side on the paper's bearing; about 20 when it spanned both sides); their maximum
//! often passes z = 2, so noise vouches for a one-off impulse on 7 of 20 seeds of the fixture
//! of `noise_within_the_reach_of_one_pass_vouches_less_for_an_impulse` (10 of 20 with the
//! reach on both sides). There the floor is [`PeakConfig::direction_single_pass_z`] (3.5; 3
//! of 20, 6 of 20 on both sides): the other direction's hit is an
//! exit, as strong as this direction's, so a fault's peak loses little. Bands of three or
//! more passes keep the floor of 2: their direction values average several passes, and a
//! floor of 3.5 there dropped real hits seen on half the passes. Measured (isolation /
//! detection / false alarms / `unidentified` when not isolable):
//! - the floor of 3.5 on every band: dev seeds 1000–1299 0.62 / 0.80 / 0.03 / 0.70 →
//!   0.63 / 0.79 / 0.03 / 0.67, seeds 1300–1599 0.49 / 0.72 / 0.17 / 0.59 → 0.51 / 0.71 /
//!   0.12 / 0.57 (four healthy records of a lone impulse on a band of one pass each way), but
//!   seeds 1600–1899 0.52 / 0.74 / 0.25 / 0.62 → 0.52 / 0.72 / 0.25 / 0.56 (three real hits
//!   seen on 2–3 of 5–6 passes lost) and the simulator's dev set 0.47 / 0.70 / 0.10 / 0.67 →
//!   0.47 / 0.68 / 0.07 / 0.65: rejected;
//! - a threshold calibrated on the direction's noise law over the reach (the `1 − β/W`
//!   quantile of its pass-peak law, `W` the bands searched) at β = 0.1: 0.63 / 0.79 / 0.03 /
//!   0.67 and 0.50 / 0.70 / 0.12 / 0.52 on the first two slices; β = 0.25: 0.51 / 0.71 / 0.14 /
//!   0.57 on the second; β = 0.05 with a Bonferroni over the candidates too: 0.63 / 0.77 /
//!   0.03 / 0.65 and 0.48 / 0.69 / 0.12 / 0.52. It cost more than the fixed floor for the
//!   same false alarms, and was not kept;
//! - the floor on bands of one pass each way only (the default), chosen on the three slices
//!   above and checked on the fourth, unseen one (seeds 1900–2199, `--first 900`):
//!   0.64 / 0.77 / 0.17 / 0.48 → 0.65 / 0.77 / 0.16 / 0.47 (one false alarm fewer, one outer
//!   race isolated, one case that cannot be isolated called `none`, one outer race
//!   `unidentified` → `ball`); seeds 1300–1599 0.49 / 0.72 / 0.17 / 0.59 → 0.50 / 0.71 / 0.13
//!   / 0.59; on the simulator's dev set no verdict changed.
//!
//! A coincidence of two one-off impulses, one each way within the reach, passes this check,
//! and on start-stop records rich in impulses it makes lone groups on the stroke ends' bands
//! of two passes (dev 4644, 4648, 4774: `unidentified` on healthy records). Counting such
//! coincidences as [`crate::consistency::PassConsistency::two_impulse_coincidences`] does
//! for three or four passes (`E = B₂ (2r + 1) p_e (s + 3) p_e`, `B₂` the bands of one pass
//! each way, `s` the reach in bands) and calling those groups unchecked where `E > 0.5` was
//! measured (session 22): on seeds 4600–4899 false alarms 0.25 → 0.15, but isolation 0.58 →
//! 0.57, detection 0.75 → 0.73 and `unidentified` when not isolable 0.48 → 0.43; on seeds
//! 1000–1299 detection 0.79 → 0.74 and `unidentified` when not isolable 0.72 → 0.63 for one
//! false alarm. `E` on the faults lost (0.7–51) overlapped that of the false alarms fixed
//! (2.1–6.1): a fault's own one-off hits raise `p_e` too. Not kept.
//!
//! Recordings with one direction only (one-way rotation) are not checked: every band is
//! passed once there, and the spacing test of [`crate::matching`] has to tell a comb of hits
//! from scattered impulses.
//!
//! # Recurrence without the strongest passes
//! The direction check cannot see an impulse on a one-direction record, nor two one-off
//! impulses that happen to strike the same band on a forward and a reverse pass (with
//! impulses every second or two, such coincidences are common). So, where at least three
//! passes cover a peak's band, the histogram with each band's strongest pass (two of five or more)
//! left out ([`AngleHistogram::trimmed`]) is standardised like the combined one, and the peak
//! is kept only if it reaches [`PeakConfig::strongest_pass_out_z`] (default 2) within its
//! band ± 1, and [`PeakConfig::strongest_pass_out_ratio`] (default 0.4) of its combined z. A
//! fault hit recurs on the passes that remain and keeps most of its z (about √((n − k)/n) with
//! k of n passes left out); a coincidence of one or two impulses is removed whole, or leaves
//! the weaker impulse of a coincidence, a small part of the combined z.
//!
//! The trimmed band must also clear its own noise threshold: the `1 − α/C` quantile of a
//! pass-peak band of its remaining terms, the law of the histogram-wide test, in the trimmed
//! histogram's z units ([`PeakConfig::strongest_pass_out_alpha`], α = 0.05; `C` the candidate
//! peaks, bands above their thresholds). What remains of a band without its strongest passes
//! is a mean of maxima, skewed upwards, so on a long stroke many noise bands reach a fixed z of
//! 2–3; dev case 1172 (healthy, an impulse a second) paired two one-off impulses 3° apart on a
//! forward and a reverse pass, which the direction check's reach let through, and whose
//! trimmed band sat at z 3.3 in that tail. On noise the threshold holds its level (0.0085,
//! 0.053 and 0.20 of the bands exceed it at p = 0.01, 0.05 and 0.2). On the dev set (300
//! cases) α = 0.05 removed that false alarm and changed one other verdict (1268, a ball fault,
//! from `unidentified` to a wrong type); α = 0.01 removed two false alarms but lost an outer
//! race and two `unidentified` verdicts of non-isolable cases.
//!
//! **A known bias (open).** Leaving the strongest passes out lowers a noise band's mean by
//! the mean excess of the passes left out, and that excess shrinks as a pass's mean averages
//! more chunks: with two of six passes out it is 0.49 of one term's standard deviation at one
//! chunk a pass and 0.17 at eight (simulated; Blom's normal scores give 0.477/√c). Where the
//! shaft lingers (a sine stroke's ends) a noise band of many chunks therefore sits above a
//! baseline set by bands of one, by about 2.6 z in the trimmed units at eight chunks, and the
//! check passes one-off impulses there (dev 4440: an impulse at a stroke end, trimmed z 4.33
//! on passes that are not raised). Adding the expected shift back (session 21) lowered that
//! z to 3.33 only and changed little (two of 42 false alarms on three dev slices, neutral on
//! two others), so it was not kept; the trimmed scale there is twice the terms' spread.
//! That is the trimming's own doing, not band-to-band differences that the √terms weighting
//! amplifies (session 22, 150 healthy sine and start-stop dev records with spurious impulses
//! and hum turned off, `EVAL_NO_SPUR=1 EVAL_NO_HUM=1`, every band's `(value − baseline)·√T`
//! in units of its histogram's robust scale): the combined histogram's spread is 1.00–1.02 at
//! every term count up to 55, but the trimmed one's is 1.12 at 5–13 terms and 1.35 at 21–34,
//! its median +1.06 there. With the impulses and hum on, the combined histogram's spread
//! at 34–55 terms is 1.6: the record's impulses strike the bands where the shaft lingers.
//! A fix would standardise each trimmed band against its own null law (its passes, chunks
//! per pass and passes left out), in scale as well as in centre.
//!
//! On three or four passes the trimmed band leaves one pass out, so a coincidence of two
//! one-off impulses keeps the weaker one, at a z of its own. Where the record's one-off
//! impulses are frequent enough for that to be expected somewhere
//! ([`crate::consistency::PassConsistency::two_impulse_coincidences`] above
//! [`PeakConfig::two_out_coincidences`], default 0.5), the diagnosis leaves two out from three
//! passes on ([`PeakConfig::two_out_from_passes`], [`AngleHistogram::trimmed_two`]): the pass
//! that remains must show the hit. Measured (2026-12-22), against the same build with the rule
//! off: dev 300 isolation 0.62 → 0.62, detection 0.82 → 0.80, false alarms 0.08 → 0.03,
//! `unidentified` for non-isolable 0.72 → 0.70; the simulator's dev set (200, `--set sim-dev`)
//! 0.45 → 0.47, 0.73 → 0.71, 0.24 → 0.12, 0.70 → 0.67. On records without frequent impulses
//! nothing changes: the one-off rate there is that of noise and of a fault's own one-off hits.
//!
//! **Slip drift.** A hit whose shaft angle drifts across bands from pass to pass (cage slip
//! that varies along the record) fails this check although it recurs: each band holds it on
//! one or two passes, which leaving the strongest out removes (dev case 1320: six passes,
//! bands at z 14 whose trimmed z is 0–1). So [`find_with_drift`], which the diagnosis uses,
//! keeps a peak this check drops when its band's drift test is below
//! [`PeakConfig::drift_alpha`] (0.01) over the candidate peaks: with the same passes left
//! out, a strict majority of the rest must stand above noise within the band ± 2
//! ([`crate::consistency::PassConsistency::drift_tail_at`]; see [`crate::consistency`],
//! "Slip drift"). The direction check still applies. Measured, against the same build without
//! it (isolation / detection / false alarms / `unidentified` when not isolable): dev seeds
//! 1000–1299 0.62 / 0.79 / 0.03 / 0.72 → 0.63 / 0.80 / 0.03 / 0.72, seeds 1300–1599 0.50 /
//! 0.71 / 0.13 / 0.59 → 0.51 / 0.71 / 0.13 / 0.57, and on a slice no rule had been chosen
//! on (seeds 2800–3099, `--first 1800`) 0.53 / 0.74 / 0.11 / 0.49 → 0.54 / 0.75 / 0.11 / 0.49:
//! over the three slices, ten faults isolated that were not and four lost; of the cases that
//! cannot be isolated, four given a type (three were `unidentified`, one `none`) and two
//! made `unidentified` (both were `none`). The simulator's dev set: 0.47 / 0.70 / 0.10 / 0.65
//! → 0.48 / 0.71 / 0.12 / 0.65, one ball fault isolated and one false alarm more (2000068, a
//! sine stroke with 36 impulses in 80 s: at a stroke end, where the shaft lingers, impulses
//! of three of four passes fell within the band ± 2; the null counts noise, not the
//! impulses a pass's time in the window exposes it to). The band search
//! ([`crate::band`]) scores candidates with [`find`], without it.
//!
//! Bands dropped by either check are listed in [`PeakAnalysis::rejected_as_impulse`]: the
//! companion search ([`crate::companion`]) takes them as companions only on records with
//! few of them.
//!
//! # Recurrence of a peak
//! Each peak records whether a check could test it ([`Recurrence`]): `Verified` where both
//! directions or at least three passes cover its band, `Unchecked` where neither does although
//! the checks apply over at least half of the record's bands (the ends of strokes), and
//! `Untestable` on records where they apply over less than half (one-way rotation, or the
//! checks turned off). [`crate::matching`] asks more of groups that could have been seen to
//! recur and were not.
//!
//! A group is `Verified` when one of its peaks is, unless the cross-pass count of
//! [`crate::consistency`] contradicts it: on a band that three or more passes covered, the
//! count saw the hit stand above the per-pass noise on exactly one of them, and on no other
//! within ± 1 band. That is what a one-off impulse gives, and what the checks above let
//! through where the trimmed band is biased upwards (a sine stroke's ends, "A known bias"
//! above) or where the drift test vouches for an impulse; such a group is `Unchecked`: it
//! could have been seen to recur, and was not. A count of none is no contradiction: a fault
//! below the per-pass noise raises every pass's mean without standing out on any, which is
//! what the mean-based checks see. Nor is a count on two passes, where a count cannot tell.
//! A lone group that is `Unchecked` is then no evidence of a fault ([`crate::matching`],
//! "Verdict"). Measured (2026-12-25, isolation / detection / false alarms / `unidentified`
//! when not isolable), against the same build without it:
//! - dev seeds 1000–1299 unchanged (0.64 / 0.79 / 0.03 / 0.72); seeds 1300–1599 0.52 / 0.71 /
//!   0.12 / 0.50 → 0.52 / 0.70 / 0.12 / 0.50 (a ball fault's `unidentified`, on three groups
//!   of which two were seen on one pass of one, lost);
//! - the slices the rule was read from (seeds 3700–4599): false alarms 0.23 → 0.20, 0.24 →
//!   0.21 and 0.19 → 0.15 (six healthy sine and start-stop records, lone groups seen on one
//!   of 4–10 passes), with one inner race's `unidentified` and one `unidentified` of a case
//!   that cannot be isolated lost;
//! - the simulator's dev set: 0.50 / 0.71 / 0.07 / 0.63 → 0.50 / 0.70 / 0.05 / 0.63;
//! - two slices no one had run, after the rule was chosen: seeds 4600–4899 (`--first 3600`)
//!   0.58 / 0.75 / 0.25 / 0.48 → 0.58 / 0.75 / 0.25 / 0.48, one ball fault's `unidentified`
//!   lost (a lone group seen on one pass of five) and no false alarm removed (its false
//!   alarms are groups on bands of two passes, which the count cannot judge); seeds
//!   4900–5199 (`--first 3900`) 0.57 / 0.73 / 0.20 / 0.56 → 0.57 / 0.73 / 0.16 / 0.56, two
//!   healthy sine records' `unidentified` made `none` and nothing lost.
//!
//! Over the eight sets, nine false alarms fewer for five fault or `unidentified` verdicts
//! lost: kept, since a lone group is the whole of such a verdict's evidence. On the held-out
//! sets, run afterwards to report: synthetic 0.67 / 0.86 / 0.15 / 0.73 → 0.67 / 0.86 / 0.12 /
//! 0.73, simulator 0.46 / 0.67 / 0.15 / 0.68 → 0.46 / 0.65 / 0.15 / 0.66 (three lone groups
//! of faults seen on one pass of several).
//!
//! # Groups
//! A spall gives two hits close together, the entry and the exit (paper Fig. 17: bands 27 and
//! 33). Peaks closer than [`PeakConfig::merge_deg`] are merged into one group. A group's centre
//! is the midpoint of its outermost peaks (or its only peak), and its width is their spacing.
//! The entry is often too weak for the test over the whole histogram: [`find_edges`] then
//! looks for it beside a single-peak group, with a targeted test over the few bands a spall's
//! width away.
//!
//! ```
//! use angle_diag::peaks::normal_quantile;
//! assert!((normal_quantile(0.975) - 1.959964).abs() < 1e-5);
//! ```

use serde::Serialize;

use crate::consistency::{
    BandConsistency, BandVerdict, ConsistencyConfig, ConsistencyMode, PassConsistency,
};
use crate::histogram::{AngleHistogram, BandStatistic};

/// Peak-finding settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeakConfig {
    /// Family-wise false-alarm probability over all bands tested. Default 0.01.
    pub false_alarm_probability: f64,
    /// Bands with fewer samples than this fraction of the median band count are not tested.
    /// Default 0.25.
    pub min_coverage_fraction: f64,
    /// Peaks closer than this are one group (entry and exit), degrees. Default 12; the
    /// diagnosis narrows it to a third of the smallest characteristic angle.
    pub merge_deg: f64,
    /// Width of the running-median baseline, degrees (at least 7 bands). Default 30.
    pub baseline_window_deg: f64,
    /// Added to the Bonferroni z threshold. Default 0.5.
    pub z_margin: f64,
    /// Least rise above the local baseline, as a fraction of the largest band. Default 0.05.
    pub min_prominence: f64,
    /// Cross-direction consistency: where both directions cover a peak's band, each
    /// direction's own histogram must reach this robust z within ± 1 band of it, or the peak
    /// is dropped as a one-off impulse (see the module docs). `f64::NEG_INFINITY` turns the
    /// check off. Default 2.0.
    pub direction_consistency_z: f64,
    /// Cross-direction consistency where at most two passes (one each way) cover the peak's
    /// band: the floor that replaces `direction_consistency_z` there. Each direction's band
    /// is then one pass's chunk maximum, whose noise tail is heavy, and the reach of
    /// `direction_spread_deg` spans many such bands (12 on the paper's bearing): their noise
    /// maximum often passes z = 2 and so vouches for a one-off impulse (see the
    /// module docs, "One pass each way"). Default 3.5.
    pub direction_single_pass_z: f64,
    /// Cross-direction consistency, relative part: each direction must also reach this
    /// fraction of the peak's combined z, so that noise in the other direction cannot vouch
    /// for a one-off impulse of large z. 0 turns this part off. Default 0.25.
    pub direction_consistency_ratio: f64,
    /// Cross-direction consistency, reach: the other direction is searched over the peak's
    /// band ± 1 and this many degrees of shaft angle more. A spall edge is struck as an exit
    /// (the stronger hit) one way and as an entry the other way, whose exit lies at the
    /// spall's other edge, a spall width away; at low SNR only the exits clear the noise.
    /// Default 4. [`crate::diagnose`] reads it as the widest spall's arc on the race (4°
    /// holds [`crate::synth`]'s range and the paper's 2.9°) and turns it into shaft angle
    /// for the bearing (arc / FTF, at most `merge_deg`).
    pub direction_spread_deg: f64,
    /// Recurrence with the strongest passes left out: where at least three passes cover a peak's
    /// band, the histogram without each band's strongest passes ([`AngleHistogram::trimmed`]),
    /// standardised like the combined one, must reach this robust z within ± 1 band of it, or
    /// the peak is dropped as an impulse that struck during one pass (see the module docs).
    /// `f64::NEG_INFINITY` turns the check off. Default 2.0.
    pub strongest_pass_out_z: f64,
    /// Recurrence with the strongest passes left out, relative part: the trimmed z must also
    /// reach this fraction of the peak's combined z. A hit that recurs keeps most of its z
    /// (about √((n − k)/n) of it with k of n passes left out); a one-off impulse of combined
    /// z = 20 leaves noise (z ≈ 2) and is dropped. 0 turns this part off. Default 0.4 (a
    /// sweep of 0.25 and 0.4 on the dev set: false alarms 0.22 → 0.15, isolation 0.56 → 0.54).
    pub strongest_pass_out_ratio: f64,
    /// Recurrence with the strongest passes left out, significance part: the trimmed band
    /// must also clear its own noise threshold (the `1 − α/C` quantile of a pass-peak band of
    /// its remaining terms, in the trimmed histogram's z units, `C` the candidate peaks), at
    /// this family-wise level `α`. Noise in the passes that remain is skewed upwards (each
    /// term is a maximum), so a fixed z of 2 is reached by many noise bands, and so by the
    /// weaker impulse of a coincidence. 0 turns this part off. Default 0.05.
    pub strongest_pass_out_alpha: f64,
    /// Recurrence with the strongest passes left out: bands that at least this many passes
    /// cover leave two out ([`AngleHistogram::trimmed_two`]), fewer leave
    /// [`crate::histogram::trimmed_passes`] out. Default 5 (the histogram's own choice: two
    /// of five or more). [`crate::diagnose`] lowers it to 3 where the record's one-off
    /// impulses are frequent enough that two of them strike one band (see
    /// `two_out_coincidences`).
    pub two_out_from_passes: u32,
    /// Where the expected number of bands in which two one-off impulses of different passes
    /// coincide ([`crate::consistency::PassConsistency::two_impulse_coincidences`], `E₂`)
    /// exceeds this, [`crate::diagnose`] leaves two passes out from three on
    /// (`two_out_from_passes` = 3): leaving one out keeps the other impulse, and the band
    /// stays a group. Default 0.5: a coincidence about as likely as not. `E₂` counts the
    /// one-off hits of a fault too (a ball spall that faces a race on one pass of several),
    /// which is why the limit is not the family-wise α: on the dev set (300 cases) α = 0.01
    /// took false alarms from 0.08 to 0.03 but detection from 0.82 to 0.78; 0.5 keeps the
    /// false alarms at 0.03 with detection 0.80. `f64::INFINITY` turns it off.
    pub two_out_coincidences: f64,
    /// Slip drift: a peak the strongest-pass-out check rejects is kept when the passes that
    /// hit its band within ± [`ConsistencyConfig::drift_bands`]
    /// ([`crate::consistency::PassConsistency::drift`]), with the strongest left out, are more
    /// than the background explains at this family-wise level over the candidate peaks (see
    /// the module docs, "Slip drift"). Only [`find_with_drift`] applies it. 0 turns it off.
    /// Default 0.01.
    pub drift_alpha: f64,
    /// Cross-pass consistency, applied by [`require_consistency`] (see
    /// [`crate::consistency`]). Default [`ConsistencyConfig::default`].
    pub pass_consistency: ConsistencyConfig,
    /// Pass-peak statistic: how many independent squared-envelope values one term (a chunk
    /// maximum) is the maximum of, `n` of the max-of-n law the band thresholds use (see the
    /// module docs). `f64::INFINITY` (the default) is the Gumbel limit; the diagnosis sets
    /// it from the chunk length and the band ([`independent_per_term`]).
    pub independent_per_term: f64,
    /// Edge search ([`find_edges`]): family-wise false-alarm probability of the targeted test
    /// for the other edge of a single-peak group, over all the bands searched. 0 turns the
    /// search off. Default 0.01.
    pub edge_alpha: f64,
}

impl Default for PeakConfig {
    fn default() -> Self {
        Self {
            false_alarm_probability: 0.01,
            min_coverage_fraction: 0.25,
            merge_deg: 12.0,
            baseline_window_deg: 30.0,
            z_margin: 0.5,
            min_prominence: 0.05,
            direction_consistency_z: 2.0,
            direction_consistency_ratio: 0.25,
            direction_single_pass_z: 3.5,
            direction_spread_deg: 4.0,
            strongest_pass_out_z: 2.0,
            strongest_pass_out_ratio: 0.4,
            strongest_pass_out_alpha: 0.05,
            two_out_from_passes: 5,
            two_out_coincidences: 0.5,
            drift_alpha: 0.01,
            pass_consistency: ConsistencyConfig::default(),
            independent_per_term: f64::INFINITY,
            edge_alpha: 0.01,
        }
    }
}

/// One significant local maximum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    /// Band index.
    pub band: usize,
    /// Band centre, degrees.
    pub angle_deg: f64,
    /// Normalised amplitude (largest band = 1).
    pub amplitude: f64,
    /// Robust z-score.
    pub z: f64,
    /// Whether a recurrence check could test the peak.
    pub recurrence: Recurrence,
}

/// Whether a peak was seen to recur across passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Recurrence {
    /// A recurrence check applied and passed: both directions cover the band, or at least three
    /// passes do (see the module docs).
    Verified,
    /// No check could apply to this band (the end of a stroke, two passes in one direction),
    /// although they apply over most of the record: the peak may be a one-off impulse. Also a
    /// group whose hit the cross-pass count saw on one pass only of three or more (see the
    /// module docs, "Recurrence of a peak").
    Unchecked,
    /// The record tests recurrence over less than half of its bands (one-way rotation over a
    /// few turns, or the checks turned off): only the spacing of the groups can tell hits from
    /// impulses ([`crate::matching`]).
    Untestable,
}

/// A group of peaks: the entry and exit of one spall, or a single hit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeakGroup {
    /// Centre, degrees: midpoint of the outermost peaks.
    pub angle_deg: f64,
    /// Spacing of the outermost peaks, degrees (0 for a single peak).
    pub width_deg: f64,
    /// Largest normalised amplitude in the group.
    pub amplitude: f64,
    /// Largest z-score in the group.
    pub z: f64,
    /// Passes that covered the group's centre.
    pub passes: u32,
    /// [`Recurrence::Verified`] when any of its peaks is.
    pub recurrence: Recurrence,
    /// Cross-pass consistency of the group's most consistent peak (`k` of `n` passes), when
    /// [`require_consistency`] ran.
    pub pass_consistency: Option<BandConsistency>,
    /// The peaks, by angle.
    pub peaks: Vec<Peak>,
}

/// The result of peak finding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeakAnalysis {
    /// Median of the tested band values, in the units of [`AngleHistogram::test`].
    pub floor: f64,
    /// Running-median baseline of every band ([`AngleHistogram::test`] units; 0 where not
    /// tested).
    pub baseline: Vec<f64>,
    /// The smallest z-score threshold of any tested band (the Gaussian bound).
    pub z_threshold: f64,
    /// The largest threshold of any tested band (the extreme-value bound where a band holds
    /// few pass-peak terms).
    pub z_threshold_max: f64,
    /// Number of bands tested.
    pub bands_tested: usize,
    /// Which bands were tested (enough coverage).
    pub tested: Vec<bool>,
    /// Robust z-score of every band (0 where not tested).
    pub z: Vec<f64>,
    /// Significant peaks, by angle.
    pub peaks: Vec<Peak>,
    /// Groups, by angle.
    pub groups: Vec<PeakGroup>,
    /// Bands that cleared their threshold but failed a recurrence check (the direction check
    /// or the strongest-pass-out check): possible one-off impulses, one flag per band.
    /// [`crate::companion`] takes companions from them only on records with few of them.
    pub rejected_as_impulse: Vec<bool>,
    /// [`PeakConfig::independent_per_term`] of the thresholds (pass-peak statistic).
    pub independent_per_term: f64,
    /// Bands in one running-median baseline window (at most the bands tested): with
    /// `bands_tested`, how well the z units are known ([`ScaleEstimate`]).
    pub baseline_bands: usize,
}

impl PeakAnalysis {
    /// The tested bands as angle intervals `[lo, hi]` in degrees, contiguous bands merged.
    pub fn covered_intervals(&self, h: &AngleHistogram) -> Vec<[f64; 2]> {
        let mut out: Vec<[f64; 2]> = Vec::new();
        for (k, _) in self.tested.iter().enumerate().filter(|(_, &t)| t) {
            let lo = h.origin_deg + k as f64 * h.bin_width_deg;
            let hi = lo + h.bin_width_deg;
            match out.last_mut() {
                Some(last) if (last[1] - lo).abs() < 1e-9 * h.bin_width_deg.max(1.0) => {
                    last[1] = hi
                }
                _ => out.push([lo, hi]),
            }
        }
        out
    }
}

/// Inverse of the standard normal distribution function, by bisection on `erfc` (libm).
/// Accurate to about 1e-10 for 1e-300 < p < 1 − 1e-16.
pub fn normal_quantile(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let cdf = |x: f64| 0.5 * libm::erfc(-x / std::f64::consts::SQRT_2);
    let (mut lo, mut hi) = (-40.0, 40.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The `1 − p` quantile of the mean of `t` independent standard Gumbel variables, in units
/// of its robust z-score: (quantile − median) / (1.4826 × median absolute deviation).
///
/// The law of the mean is computed on a grid of step 0.02: the probability
/// mass of one Gumbel variable convolved `t` times (by FFT). Beyond `t = 12` the body is
/// taken as normal and the tail quantile from the Cornish–Fisher expansion with the mean's
/// skewness 1.1395/√t and excess kurtosis 2.4/t.
pub fn gumbel_mean_z_quantile(t: u32, p: f64) -> f64 {
    max_exp_mean_z_quantile(t, f64::INFINITY, p)
}

/// The `1 − p` quantile of the mean of `t` independent maxima of `n` standard exponential
/// variables, in units of its robust z-score, as [`gumbel_mean_z_quantile`] (which is the
/// limit `n → ∞`, used from `n` = 512 on, where the two differ by less than 0.05).
///
/// The maximum of `n` standard exponentials has the distribution function
/// `F(x) = (1 − e^{−x})^n` (any real `n ≥ 1`; smaller `n` is taken as 1). It is tabulated at
/// `n = 2^{j/4}` and interpolated linearly in `ln n` between (the quantile moves by about one
/// z unit per doubling of `n` where `n` is small, so the interpolation error is a few
/// hundredths). Beyond 12 terms the Cornish–Fisher expansion uses the law's exact cumulants:
/// the maximum of `n` exponentials is the sum of independent exponentials of means 1/j,
/// j = 1…n (Rényi's representation), so κ_r = (r − 1)! Σ_j j^{−r}, extended to real `n` as
/// Σ_{j ≥ 1} (j^{−r} − (j + n)^{−r}).
pub fn max_exp_mean_z_quantile(t: u32, n: f64, p: f64) -> f64 {
    // A histogram of bands of `t` terms only: the shared units are the law's own.
    pass_peak_thresholds(&[t], n, p)[0]
}

/// The band thresholds of a pass-peak histogram: for each of `terms` (a tested band's
/// number of terms), the `1 − p` quantile of its band value under noise, in the z units
/// [`find`] gives it (see the module docs). Those units are shared by all bands: the
/// baseline is the median of bands of every term count and the scale is the MAD of
/// `(value − baseline)·√terms` over all of them, so each band's quantile is expressed
/// against the median and MAD of the mixture of the tested bands' laws, not of its own law
/// (which, for a band of two terms among bands of one, sets a threshold about one z unit
/// too low: 12.2 against 13.2 at n = 4 and p = 3.7·10⁻⁸, 11.3 against 12.0 for the Gumbel
/// law).
pub fn pass_peak_thresholds(terms: &[u32], n: f64, p: f64) -> Vec<f64> {
    thresholds_of_terms(terms, n, p, None)
}

/// [`pass_peak_thresholds`] allowing for the z scale's own estimation error (see the module
/// docs, "The noise floor is itself estimated"): each band's threshold is the z that a band of
/// its law exceeds with probability `p` when the median/MAD scale comes from `terms.len()`
/// bands and each baseline from `baseline_bands`. Never below the exact law's.
pub fn pass_peak_thresholds_estimated(
    terms: &[u32],
    n: f64,
    p: f64,
    baseline_bands: usize,
) -> Vec<f64> {
    let est = ScaleEstimate {
        scale_bands: terms.len(),
        baseline_bands,
    };
    thresholds_of_terms(terms, n, p, Some(est))
}

/// How the z units of a histogram are estimated: the MAD over `scale_bands` tested bands, each
/// band's baseline the median of `baseline_bands` (the running-median window).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScaleEstimate {
    /// Bands whose MAD gives the scale.
    pub scale_bands: usize,
    /// Bands in one running-median baseline window.
    pub baseline_bands: usize,
}

/// Asymptotic variance of the sample MAD's logarithm times the sample size, for a normal law
/// (the MAD's efficiency is 36.7 %: 1 / (2 · 0.3674)); P. J. Rousseeuw and C. Croux,
/// "Alternatives to the median absolute deviation", JASA 88 (1993) 1273–1283, Table 1.
const MAD_LOG_VARIANCE: f64 = 1.361;
/// Asymptotic variance of the sample median times the sample size, in units of the squared
/// robust scale, for a normal law: π/2.
const MEDIAN_VARIANCE: f64 = std::f64::consts::FRAC_PI_2;

/// The `z` that a band exceeds with probability `p` when its z-score is computed with an
/// estimated scale and baseline ([`ScaleEstimate`]): the root of
/// `E[S(z·e^η + δ)] = p` with `S` the band's survival function in the population's z units,
/// `η ~ N(0, 1.361/scale_bands)` (the log of the MAD's relative error) and
/// `δ ~ N(0, (π/2)(1/baseline_bands + 1/scale_bands))` (the baseline's and the centre's
/// error, in z units), the expectation by the trapezoidal rule over ±5 and ±4.5 standard
/// deviations. At least `nominal`, the root of `S(z) = p`.
fn estimated_upper_z(
    survival: impl Fn(f64) -> f64,
    p: f64,
    nominal: f64,
    est: ScaleEstimate,
) -> f64 {
    if !(nominal.is_finite() && p > 0.0 && p < 1.0) || est.scale_bands == 0 {
        return nominal;
    }
    let n_scale = est.scale_bands as f64;
    let n_base = est.baseline_bands.clamp(1, est.scale_bands) as f64;
    let sd_eta = (MAD_LOG_VARIANCE / n_scale).sqrt();
    let sd_delta = (MEDIAN_VARIANCE * (1.0 / n_base + 1.0 / n_scale)).sqrt();
    let nodes = |half_width: f64, count: usize| -> Vec<(f64, f64)> {
        let step = 2.0 * half_width / (count - 1) as f64;
        let raw: Vec<(f64, f64)> = (0..count)
            .map(|i| {
                let x = -half_width + step * i as f64;
                (x, (-0.5 * x * x).exp())
            })
            .collect();
        let total: f64 = raw.iter().map(|r| r.1).sum();
        raw.into_iter().map(|(x, w)| (x, w / total)).collect()
    };
    let eta: Vec<(f64, f64)> = nodes(5.0, 26)
        .into_iter()
        .map(|(x, w)| ((sd_eta * x).exp(), w))
        .collect();
    let delta: Vec<(f64, f64)> = nodes(4.5, 13)
        .into_iter()
        .map(|(x, w)| (sd_delta * x, w))
        .collect();
    let expected = |z: f64| -> f64 {
        eta.iter()
            .map(|&(e, we)| {
                we * delta
                    .iter()
                    .map(|&(d, wd)| wd * survival(z * e + d))
                    .sum::<f64>()
            })
            .sum()
    };
    if expected(nominal) <= p {
        return nominal;
    }
    // The expectation falls with z; find an upper end, then bisect.
    let mut hi = 2.0 * nominal.abs().max(1.0);
    let mut grow = 0;
    while expected(hi) > p && grow < 20 {
        hi *= 2.0;
        grow += 1;
    }
    let (mut a, mut b) = (nominal, hi);
    for _ in 0..48 {
        let m = 0.5 * (a + b);
        if expected(m) > p {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The Gaussian bound allowing for the estimated scale: the `z` that a standard normal band
/// value exceeds with probability `p` when its z-score uses the median and MAD of `est`'s bands
/// (see the module docs, "The noise floor is itself estimated"). At least `Φ⁻¹(1 − p)`.
///
/// ```
/// use angle_diag::peaks::{normal_quantile, normal_threshold_estimated, ScaleEstimate};
/// let few = ScaleEstimate { scale_bands: 16, baseline_bands: 16 };
/// let many = ScaleEstimate { scale_bands: 100_000, baseline_bands: 100_000 };
/// let p = 1e-4;
/// assert!(normal_threshold_estimated(p, few) > normal_quantile(1.0 - p) + 1.0);
/// assert!((normal_threshold_estimated(p, many) - normal_quantile(1.0 - p)).abs() < 0.01);
/// ```
pub fn normal_threshold_estimated(p: f64, est: ScaleEstimate) -> f64 {
    let nominal = normal_quantile(1.0 - p);
    estimated_upper_z(
        |z| 0.5 * libm::erfc(z / std::f64::consts::SQRT_2),
        p,
        nominal,
        est,
    )
}

/// The thresholds of `terms`' bands, with or without the scale allowance.
fn thresholds_of_terms(terms: &[u32], n: f64, p: f64, est: Option<ScaleEstimate>) -> Vec<f64> {
    // Distinct term counts and how many bands have each.
    let mut counts: Vec<(u32, usize)> = Vec::new();
    for &t in terms {
        let t = t.max(1);
        match counts.iter_mut().find(|(tt, _)| *tt == t) {
            Some(c) => c.1 += 1,
            None => counts.push((t, 1)),
        }
    }
    let z = by_node(n, |laws| mixture_thresholds(laws, &counts, p, est));
    terms
        .iter()
        .map(|&t| {
            let t = t.max(1);
            counts
                .iter()
                .zip(&z)
                .find(|(c, _)| c.0 == t)
                .map_or(f64::NAN, |(_, &z)| z)
        })
        .collect()
}

/// The threshold of each of `counts`' term counts (with the number of bands holding it) at
/// tail probability `p`, in the units of the mixture of their laws (see
/// [`pass_peak_thresholds`]).
fn mixture_thresholds(
    laws: &MeanLaws,
    counts: &[(u32, usize)],
    p: f64,
    est: Option<ScaleEstimate>,
) -> Vec<f64> {
    let total: f64 = counts.iter().map(|c| c.1 as f64).sum();
    let mix: Vec<(std::sync::Arc<MeanLaw>, f64, f64)> = counts
        .iter()
        .map(|&(t, c)| (laws.of(t), c as f64 / total, f64::from(t).sqrt()))
        .collect();
    let cdf = |x: f64| -> f64 { mix.iter().map(|(l, w, _)| w * l.cdf(x)).sum() };
    let med = bisect(laws.support[0], laws.support[1], |x| cdf(x) < 0.5);
    // MAD of u = (v − med)·√t over the mixture.
    let within = |d: f64| -> f64 {
        mix.iter()
            .map(|(l, w, r)| w * (l.cdf(med + d / r) - l.cdf(med - d / r)))
            .sum()
    };
    let mad = bisect(0.0, laws.support[1] - laws.support[0], |d| within(d) < 0.5);
    let unit = 1.4826 * mad;
    mix.iter()
        .map(|(l, _, r)| {
            let nominal = (l.upper_quantile(p) - med) * r / unit;
            match est {
                Some(est) => {
                    estimated_upper_z(|z| 1.0 - l.cdf(med + z * unit / r), p, nominal, est)
                }
                None => nominal,
            }
        })
        .collect()
}

/// `f` of the laws at the nodes around `n`, interpolated linearly in ln n (∞, NaN and
/// n ≥ 512: the Gumbel laws).
fn by_node(n: f64, f: impl Fn(&MeanLaws) -> Vec<f64>) -> Vec<f64> {
    if n.is_nan() || n >= GUMBEL_MIN_INDEPENDENT {
        return f(&mean_laws(f64::INFINITY));
    }
    let x = n.max(1.0).log2() * NODES_PER_OCTAVE;
    let j = x.floor();
    let node = |j: f64| {
        let v = (j / NODES_PER_OCTAVE).exp2();
        if v >= GUMBEL_MIN_INDEPENDENT {
            f64::INFINITY
        } else {
            v
        }
    };
    let a = f(&mean_laws(node(j)));
    let frac = x - j;
    if frac <= 0.0 {
        return a;
    }
    let b = f(&mean_laws(node(j + 1.0)));
    a.iter().zip(&b).map(|(a, b)| a + frac * (b - a)).collect()
}

/// `n` of the max-of-n law ([`max_exp_mean_z_quantile`]) for pass-peak terms that are
/// maxima over `chunk_len` samples of the envelope of a band `bandwidth_hz` wide, sampled at
/// `sample_rate_hz`: `1 + 1.2 · chunk_len · bandwidth_hz / sample_rate_hz` (measured; see the
/// module docs). ∞ (the Gumbel limit) for inputs that are not finite and positive.
pub fn independent_per_term(chunk_len: f64, bandwidth_hz: f64, sample_rate_hz: f64) -> f64 {
    let k = chunk_len * bandwidth_hz / sample_rate_hz;
    if chunk_len > 0.0 && bandwidth_hz > 0.0 && k.is_finite() {
        1.0 + INDEPENDENT_PER_SAMPLE_BANDWIDTH * k
    } else {
        f64::INFINITY
    }
}

/// Independent envelope maxima per unit of `M·B/f_s` (see [`independent_per_term`]).
const INDEPENDENT_PER_SAMPLE_BANDWIDTH: f64 = 1.2;

/// Where `below` turns from true to false on `[lo, hi]` (it must be monotone there): 100
/// halvings.
fn bisect(lo: f64, hi: f64, below: impl Fn(f64) -> bool) -> f64 {
    let (mut a, mut b) = (lo, hi);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if below(m) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The number of pass-peak terms of band `k`, as the thresholds take it (at least 1).
pub(crate) fn pass_peak_terms(h: &AngleHistogram, k: usize) -> u32 {
    h.terms[k].round().max(1.0) as u32
}

/// Maxima of at least this many independent exponentials are taken as Gumbel variables.
const GUMBEL_MIN_INDEPENDENT: f64 = 512.0;
/// Nodes per doubling of `n` at which [`max_exp_mean_z_quantile`] tabulates its law.
const NODES_PER_OCTAVE: f64 = 4.0;
/// Largest number of terms whose law is computed on the grid.
const GRID_MAX_TERMS: u32 = 12;
/// Grid step of one variable, in units of the exponential's mean.
const GRID_STEP: f64 = 0.02;
/// The grid reaches this far past `ln n` (survival e^{−50}): every tail probability used.
const GRID_TAIL: f64 = 50.0;
/// Laws kept, one per node of `n` (about 0.5 MB each).
const LAWS_KEPT: usize = 16;

/// The laws of the mean of `t = 1..=12` independent copies of one variable (the maximum of
/// `n` standard exponentials, or a standard Gumbel variable for `n` = ∞) on a grid, and the
/// moments for more terms.
struct MeanLaws {
    grid: Vec<std::sync::Arc<MeanLaw>>,
    /// Mean, variance, skewness and excess kurtosis of one variable.
    moments: [f64; 4],
    /// Where one variable lives (its grid), for bisections.
    support: [f64; 2],
}

impl MeanLaws {
    /// The law of the mean of `t` variables.
    fn of(&self, t: u32) -> std::sync::Arc<MeanLaw> {
        let t = t.max(1);
        if t <= GRID_MAX_TERMS {
            return self.grid[t as usize - 1].clone();
        }
        let [mean, var, skew, kurt] = self.moments;
        let tf = f64::from(t);
        std::sync::Arc::new(MeanLaw::Normal {
            mean,
            sd: (var / tf).sqrt(),
            skew: skew / tf.sqrt(),
            kurt: kurt / tf,
        })
    }
}

/// The law of a mean of `t` variables: on a grid (cumulative and survival masses at cell
/// edges) or, beyond 12 terms, a normal body with a Cornish–Fisher tail.
enum MeanLaw {
    Grid {
        /// Value of the mean at the left edge of cell 0, and the cell width (of the mean).
        lo: f64,
        step: f64,
        /// `cum[i]`: mass of cells `0..=i`; `sf[i]`: mass of cells `i+1..`.
        cum: Vec<f64>,
        sf: Vec<f64>,
    },
    Normal {
        mean: f64,
        sd: f64,
        skew: f64,
        kurt: f64,
    },
}

impl MeanLaw {
    fn cdf(&self, x: f64) -> f64 {
        match self {
            MeanLaw::Grid { lo, step, cum, .. } => {
                let f = (x - lo) / step - 1.0;
                if f < -1.0 {
                    return 0.0;
                }
                if f < 0.0 {
                    return (f + 1.0) * cum[0];
                }
                let i = f.floor() as usize;
                if i + 1 >= cum.len() {
                    return 1.0;
                }
                cum[i] + (f - i as f64) * (cum[i + 1] - cum[i])
            }
            MeanLaw::Normal { mean, sd, .. } => {
                0.5 * libm::erfc(-(x - mean) / (sd * std::f64::consts::SQRT_2))
            }
        }
    }

    /// The value exceeded with probability `p`.
    fn upper_quantile(&self, p: f64) -> f64 {
        match self {
            MeanLaw::Grid { lo, step, sf, .. } => {
                // sf decreases; the first cell edge whose survival is at most p.
                let i = sf.partition_point(|&s| s > p).min(sf.len() - 1);
                let edge = |k: usize| lo + (k as f64 + 1.0) * step;
                let (s0, v0) = if i == 0 {
                    (1.0, *lo)
                } else {
                    (sf[i - 1], edge(i - 1))
                };
                let (s1, v1) = (sf[i], edge(i));
                if s0 > s1 {
                    v0 + (s0 - p) / (s0 - s1) * (v1 - v0)
                } else {
                    v1
                }
            }
            MeanLaw::Normal {
                mean,
                sd,
                skew,
                kurt,
            } => {
                let z = normal_quantile(1.0 - p);
                let (g1, g2) = (*skew, *kurt);
                let w = z + (z * z - 1.0) * g1 / 6.0 + (z.powi(3) - 3.0 * z) * g2 / 24.0
                    - (2.0 * z.powi(3) - 5.0 * z) * g1 * g1 / 36.0;
                mean + sd * w
            }
        }
    }
}

type LawCache = Vec<(u64, std::sync::Arc<MeanLaws>)>;
static LAWS: std::sync::Mutex<LawCache> = std::sync::Mutex::new(Vec::new());

/// The laws at node `n` (∞: Gumbel), from the cache or computed.
fn mean_laws(n: f64) -> std::sync::Arc<MeanLaws> {
    let key = n.to_bits();
    {
        let cache = LAWS
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, l)) = cache.iter().find(|(k, _)| *k == key) {
            return l.clone();
        }
    }
    let laws = std::sync::Arc::new(compute_laws(n));
    let mut cache = LAWS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if cache.len() >= LAWS_KEPT {
        cache.remove(0);
    }
    cache.push((key, laws.clone()));
    laws
}

/// [`MeanLaws`] of the maximum of `n` standard exponentials (∞: the standard Gumbel law):
/// one variable's cell masses from its survival function, and the law of the sum of `t` of
/// them as the inverse FFT of the `t`-th power of their transform (`realfft`), zero-padded
/// so that the sums do not wrap.
fn compute_laws(n: f64) -> MeanLaws {
    let h = GRID_STEP;
    let (lo, hi) = if n.is_finite() {
        (0.0, n.ln() + GRID_TAIL)
    } else {
        (-4.0, GRID_TAIL)
    };
    let m = ((hi - lo) / h).ceil() as usize;
    let survival = |x: f64| -> f64 {
        if n.is_finite() {
            if x <= 0.0 {
                1.0
            } else {
                -(n * (-(-x).exp()).ln_1p()).exp_m1()
            }
        } else {
            -(-(-x).exp()).exp_m1()
        }
    };
    let one: Vec<f64> = (0..m)
        .map(|i| survival(lo + i as f64 * h) - survival(lo + (i as f64 + 1.0) * h))
        .collect();
    let len = (GRID_MAX_TERMS as usize * m).next_power_of_two();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(len);
    let inv = planner.plan_fft_inverse(len);
    let mut buf = vec![0.0; len];
    buf[..m].copy_from_slice(&one);
    let mut spec = fwd.make_output_vec();
    fwd.process(&mut buf, &mut spec)
        .expect("buffers sized by the plan");
    let mut power = spec.clone();
    let mut grid = Vec::with_capacity(GRID_MAX_TERMS as usize);
    for t in 1..=GRID_MAX_TERMS as usize {
        let masses: Vec<f64> = if t == 1 {
            one.clone()
        } else {
            for (p, s) in power.iter_mut().zip(&spec) {
                *p *= s;
            }
            let mut sp = power.clone();
            let mut out = vec![0.0; len];
            inv.process(&mut sp, &mut out)
                .expect("buffers sized by the plan");
            // The sum of t cells spans t·m − t + 1 cells; FFT round-off leaves tiny
            // negative values, which are no mass.
            out.truncate(t * (m - 1) + 1);
            out.iter().map(|&v| (v / len as f64).max(0.0)).collect()
        };
        // Cells of the mean: the sum's cells (of h / t in the mean) gathered t at a time, so
        // that every law keeps about m cells of h.
        let masses: Vec<f64> = masses.chunks(t).map(|c| c.iter().sum()).collect();
        let total: f64 = masses.iter().sum();
        let mut acc = 0.0;
        let cum: Vec<f64> = masses
            .iter()
            .map(|&x| {
                acc += x / total;
                acc
            })
            .collect();
        let mut acc = 0.0;
        let mut sf: Vec<f64> = masses
            .iter()
            .rev()
            .map(|&x| {
                let before = acc;
                acc += x / total;
                before
            })
            .collect();
        sf.reverse();
        grid.push(std::sync::Arc::new(MeanLaw::Grid {
            lo,
            step: h,
            cum,
            sf,
        }));
    }
    MeanLaws {
        grid,
        moments: max_exp_moments(n),
        support: [lo, hi],
    }
}

/// Mean, variance, skewness and excess kurtosis of the maximum of `n` standard exponentials
/// (∞: the standard Gumbel law, mean γ, variance π²/6, 1.1395 and 2.4), from its cumulants
/// κ₁ = Σ 1/j, κ₂ = Σ 1/j², κ₃ = 2 Σ 1/j³, κ₄ = 6 Σ 1/j⁴ (see [`max_exp_mean_z_quantile`]).
fn max_exp_moments(n: f64) -> [f64; 4] {
    if !n.is_finite() {
        return [
            0.577_215_664_901_532_9,
            std::f64::consts::PI.powi(2) / 6.0,
            1.1395,
            2.4,
        ];
    }
    // Σ_{j ≥ 1} (j^{−r} − (j + n)^{−r}): 4096 terms, then the integral of the rest.
    let h = |r: i32| -> f64 {
        const TERMS: usize = 4096;
        let direct: f64 = (1..=TERMS)
            .map(|j| {
                let j = j as f64;
                j.powi(-r) - (j + n).powi(-r)
            })
            .sum();
        let a = TERMS as f64 + 0.5;
        let rest = if r == 1 {
            ((a + n) / a).ln()
        } else {
            (a.powi(1 - r) - (a + n).powi(1 - r)) / f64::from(r - 1)
        };
        direct + rest
    };
    let (k1, k2, k3, k4) = (h(1), h(2), 2.0 * h(3), 6.0 * h(4));
    [k1, k2, k3 / k2.powf(1.5), k4 / (k2 * k2)]
}

/// Skewness and excess kurtosis of the maximum of `n` standard exponentials.
#[cfg(test)]
fn max_exp_shape(n: f64) -> (f64, f64) {
    let [_, _, s, k] = max_exp_moments(n);
    (s, k)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
}

/// Robust z-scores of one direction's histogram (row `row` of
/// [`AngleHistogram::by_direction`]), `None` where that direction does not cover the band
/// well enough to test it. Standardised as the combined histogram is in [`find`].
fn direction_z(h: &AngleHistogram, row: usize, cfg: &PeakConfig, half: usize) -> Vec<Option<f64>> {
    let n = h.len();
    let counts: Vec<u64> = (0..n).map(|k| h.counts_by_direction[[row, k]]).collect();
    let mut covered: Vec<f64> = counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| c as f64)
        .collect();
    if covered.is_empty() {
        return vec![None; n];
    }
    let min_count = (cfg.min_coverage_fraction * median(&mut covered)).max(1.0);
    let tested: Vec<usize> = (0..n).filter(|&k| counts[k] as f64 >= min_count).collect();
    // Fewer bands than a baseline window: no robust scale to speak of.
    if tested.len() < 7 {
        return vec![None; n];
    }
    let value = |k: usize| {
        let v = h.by_direction[[row, k]];
        match h.statistic {
            BandStatistic::PassPeak => v * v,
            _ => v,
        }
    };
    let terms = |k: usize| {
        if h.counts[k] == 0 {
            0.0
        } else {
            h.terms[k] * counts[k] as f64 / h.counts[k] as f64
        }
    };
    standardise(n, &tested, value, terms, half)
}

/// Robust z-scores of `value` over the `tested` bands (`None` elsewhere), standardised as the
/// combined histogram is in [`find`]: running-median baseline over ± `half` tested bands,
/// √terms weighting, median/MAD scale.
fn standardise(
    n: usize,
    tested: &[usize],
    value: impl Fn(usize) -> f64,
    terms: impl Fn(usize) -> f64,
    half: usize,
) -> Vec<Option<f64>> {
    let mut out = vec![None; n];
    let mut window: Vec<f64> = Vec::with_capacity(2 * half + 1);
    let u: Vec<f64> = tested
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            window.clear();
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(tested.len());
            window.extend(tested[a..b].iter().map(|&j| value(j)));
            (value(k) - median(&mut window)) * terms(k).sqrt()
        })
        .collect();
    let u_med = median(&mut u.clone());
    let mut dev: Vec<f64> = u.iter().map(|x| (x - u_med).abs()).collect();
    let u_max = u.iter().cloned().fold(0.0, f64::max);
    let scale = (1.4826 * median(&mut dev)).max(1e-3 * (u_max - u_med));
    if scale > 0.0 {
        for (i, &k) in tested.iter().enumerate() {
            out[k] = Some((u[i] - u_med) / scale);
        }
    }
    out
}

/// Robust z-scores of the histogram with each band's strongest pass left out
/// ([`AngleHistogram::trimmed`]), `None` where fewer than three passes cover the band, it is
/// poorly covered, or the statistic keeps no trimmed values.
fn trimmed_z(h: &AngleHistogram, two_from: u32, min_count: f64, half: usize) -> Vec<Option<f64>> {
    let n = h.len();
    if h.trimmed.len() != n || h.trimmed_terms.len() != n {
        return vec![None; n];
    }
    let tested: Vec<usize> = (0..n)
        .filter(|&k| trimmed_at(h, two_from, k).1 > 0.0 && h.counts[k] as f64 >= min_count)
        .collect();
    // Fewer bands than a baseline window: no robust scale to speak of.
    if tested.len() < 7 {
        return vec![None; n];
    }
    standardise(
        n,
        &tested,
        |k| trimmed_at(h, two_from, k).0,
        |k| trimmed_at(h, two_from, k).1,
        half,
    )
}

/// Band `k`'s value and terms with its strongest passes left out: two of them where at least
/// `two_from` passes cover it ([`AngleHistogram::trimmed_two`]), else
/// [`crate::histogram::trimmed_passes`] ([`AngleHistogram::trimmed`]). `h` holds trimmed
/// values.
fn trimmed_at(h: &AngleHistogram, two_from: u32, k: usize) -> (f64, f64) {
    match (h.trimmed_two.get(k), h.trimmed_two_terms.get(k)) {
        (Some(&v), Some(&t)) if h.passes[k] >= two_from => (v, t),
        _ => (h.trimmed[k], h.trimmed_terms[k]),
    }
}

/// [`pass_peak_thresholds_estimated`] of the given `bands` (each of `terms_of(band)` terms, all
/// sharing one z scale, estimated from these bands and baselines of `baseline_bands`), as a
/// vector over all `len` bands, `fill` elsewhere.
pub(crate) fn pass_peak_thresholds_by_band(
    len: usize,
    bands: &[usize],
    terms_of: impl Fn(usize) -> u32,
    n: f64,
    p: f64,
    fill: f64,
    baseline_bands: usize,
) -> Vec<f64> {
    let mut out = vec![fill; len];
    let terms: Vec<u32> = bands.iter().map(|&k| terms_of(k)).collect();
    for (&k, z) in bands
        .iter()
        .zip(pass_peak_thresholds_estimated(&terms, n, p, baseline_bands))
    {
        out[k] = z;
    }
    out
}

/// The noise threshold of every band of the trimmed histogram (`trimmed`, from
/// [`trimmed_z`]) at tail probability `p`: the pass-peak law of its remaining terms, allowing
/// for the trimmed histogram's estimated scale ([`pass_peak_thresholds_estimated`]); `-inf`
/// where the band has no trimmed value, or for other statistics.
fn trimmed_thresholds(
    h: &AngleHistogram,
    two_from: u32,
    trimmed: &[Option<f64>],
    n: f64,
    p: f64,
    baseline_bands: usize,
) -> Vec<f64> {
    if h.statistic != BandStatistic::PassPeak || p.is_nan() || p <= 0.0 {
        return vec![f64::NEG_INFINITY; trimmed.len()];
    }
    let bands: Vec<usize> = (0..trimmed.len())
        .filter(|&k| trimmed[k].is_some())
        .collect();
    pass_peak_thresholds_by_band(
        trimmed.len(),
        &bands,
        |k| trimmed_at(h, two_from, k).1.round().max(1.0) as u32,
        n,
        p,
        f64::NEG_INFINITY,
        baseline_bands,
    )
}

/// Whether any band of `band ± 1` that at least three passes cover reaches both `z_min` and
/// its own noise threshold (`thresholds`, `-inf` for none) with its strongest passes left out;
/// `None` when no such band is covered by three passes (no test).
fn recurs_without_strongest_pass(
    band: usize,
    trimmed: &[Option<f64>],
    thresholds: &[f64],
    z_min: f64,
) -> Option<bool> {
    let lo = band.saturating_sub(1);
    let hi = (band + 1).min(trimmed.len().saturating_sub(1));
    let window = trimmed.get(lo..=hi)?;
    let mut any = None;
    for (i, z) in window.iter().enumerate() {
        if let Some(z) = *z {
            let t = thresholds.get(lo + i).copied().unwrap_or(f64::NEG_INFINITY);
            let pass = z >= z_min && z >= t;
            any = Some(any.unwrap_or(false) || pass);
        }
    }
    any
}

/// Whether both directions reach `z_min` near `band`, each on its own side: the forward row
/// over `band − 1 ..= band + 1 + spread`, the reverse row over `band − 1 − spread ..= band +
/// 1` (a spall's exit, its stronger hit, lies at its upper edge going forward and at its
/// lower edge going back; see the module docs). `None` when one direction covers none of
/// `band ± (1 + spread)` (no test).
fn consistent_across_directions(
    band: usize,
    spread: usize,
    rows: &[Vec<Option<f64>>; 2],
    z_min: f64,
) -> Option<bool> {
    let n = rows[0].len();
    if n == 0 {
        return None;
    }
    let best = |r: &[Option<f64>], lo: usize, hi: usize| {
        r[lo..=hi.min(n - 1)]
            .iter()
            .flatten()
            .cloned()
            .fold(None, |m: Option<f64>, z| Some(m.map_or(z, |m| m.max(z))))
    };
    let (lo, hi) = (band.saturating_sub(1 + spread), band + 1 + spread);
    if best(&rows[0], lo, hi).is_none() || best(&rows[1], lo, hi).is_none() {
        return None;
    }
    let forward = best(&rows[0], band.saturating_sub(1), hi);
    let reverse = best(&rows[1], lo, band + 1);
    Some(forward.is_some_and(|a| a >= z_min) && reverse.is_some_and(|b| b >= z_min))
}

/// Finds significant peaks and groups them.
pub fn find(h: &AngleHistogram, cfg: &PeakConfig) -> PeakAnalysis {
    find_with_drift(h, cfg, None)
}

/// [`find`], with the slip-drift test of `consistency` ([`PeakConfig::drift_alpha`]): a
/// peak whose recurrence the strongest-pass-out check denies is kept when, with the same
/// passes left out, a majority of the rest shows it within a wider window (see the module
/// docs, "Slip drift").
pub fn find_with_drift(
    h: &AngleHistogram,
    cfg: &PeakConfig,
    consistency: Option<&PassConsistency>,
) -> PeakAnalysis {
    let n = h.len();
    let mut counts: Vec<f64> = h
        .counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| c as f64)
        .collect();
    let median_count = median(&mut counts);
    let min_count = (cfg.min_coverage_fraction * median_count).max(1.0);
    let tested: Vec<usize> = (0..n)
        .filter(|&k| h.counts[k] as f64 >= min_count)
        .collect();

    let mut vals: Vec<f64> = tested.iter().map(|&k| h.test[k]).collect();
    let floor = median(&mut vals);
    let bands_per_window = cfg.baseline_window_deg / h.bin_width_deg / 2.0;
    let half = if bands_per_window.is_finite() {
        (bands_per_window.round() as usize).clamp(3, tested.len().max(3))
    } else {
        3
    };
    let mut baseline = vec![0.0; n];
    let mut window: Vec<f64> = Vec::with_capacity(2 * half + 1);
    for (i, &k) in tested.iter().enumerate() {
        window.clear();
        let a = i.saturating_sub(half);
        let b = (i + half + 1).min(tested.len());
        window.extend(tested[a..b].iter().map(|&j| h.test[j]));
        baseline[k] = median(&mut window);
    }
    let weight = |k: usize| -> f64 { h.terms[k].sqrt() };
    let u: Vec<f64> = tested
        .iter()
        .map(|&k| (h.test[k] - baseline[k]) * weight(k))
        .collect();
    let u_med = median(&mut u.clone());
    let mut dev: Vec<f64> = u.iter().map(|x| (x - u_med).abs()).collect();
    // Floor the scale so that a noise-free (simulated) histogram gives z of at most ~1000
    // instead of astronomically large numbers.
    let u_max = u.iter().cloned().fold(0.0, f64::max);
    let scale = (1.4826 * median(&mut dev)).max(1e-3 * (u_max - u_med));
    let mut z = vec![0.0; n];
    if scale > 0.0 {
        for (i, &k) in tested.iter().enumerate() {
            z[k] = (u[i] - u_med) / scale;
        }
    }

    let bands_tested = tested.len();
    let alpha = cfg.false_alarm_probability.clamp(1e-12, 0.5);
    let p_band = alpha / bands_tested.max(1) as f64;
    let est = ScaleEstimate {
        scale_bands: tested.len(),
        baseline_bands: (2 * half + 1).min(tested.len()),
    };
    let gaussian = gaussian_bound(p_band, cfg.z_margin, est);
    let band_threshold =
        band_thresholds(h, &tested, cfg.independent_per_term, p_band, gaussian, est);
    let z_threshold = tested
        .iter()
        .map(|&k| band_threshold[k])
        .fold(gaussian, f64::min);
    let z_threshold_max = tested
        .iter()
        .map(|&k| band_threshold[k])
        .fold(gaussian, f64::max);

    // Local maxima above threshold; among maxima closer than 2 bands keep the larger.
    let mut peaks: Vec<Peak> = Vec::new();
    // The baseline in the units of `normalised` (the pass-peak test values are squares).
    let baseline_amplitude = |k: usize| match h.statistic {
        BandStatistic::PassPeak => baseline[k].max(0.0).sqrt(),
        _ => baseline[k],
    };
    let check_directions = cfg.direction_consistency_z > f64::NEG_INFINITY;
    // Bands beyond ± 1 over which the other direction may show the hit: up to a spall's width.
    let spread = if cfg.direction_spread_deg > 0.0 && h.bin_width_deg > 0.0 {
        (cfg.direction_spread_deg / h.bin_width_deg)
            .round()
            .min(n as f64) as usize
    } else {
        0
    };
    let rows = if check_directions {
        [direction_z(h, 0, cfg, half), direction_z(h, 1, cfg, half)]
    } else {
        [Vec::new(), Vec::new()]
    };
    let check_trimmed = cfg.strongest_pass_out_z > f64::NEG_INFINITY;
    let trimmed = if check_trimmed {
        trimmed_z(h, cfg.two_out_from_passes, min_count, half)
    } else {
        Vec::new()
    };
    // Whether the record can test recurrence: over at least half of its tested bands, one of
    // the checks applies.
    let applies = |k: usize| {
        consistent_across_directions(k, 0, &rows, cfg.direction_consistency_z).is_some()
            || recurs_without_strongest_pass(k, &trimmed, &[], cfg.strongest_pass_out_z).is_some()
    };
    let testable = tested.iter().filter(|&&k| applies(k)).count();
    // The trimmed test is made once per candidate peak (a band above its threshold); with
    // none, no peak is checked.
    let candidates = tested.iter().filter(|&&k| z[k] > band_threshold[k]).count();
    let trimmed_threshold = if check_trimmed && cfg.strongest_pass_out_alpha > 0.0 && candidates > 0
    {
        trimmed_thresholds(
            h,
            cfg.two_out_from_passes,
            &trimmed,
            cfg.independent_per_term,
            (cfg.strongest_pass_out_alpha / candidates as f64).min(0.5),
            est.baseline_bands,
        )
    } else {
        Vec::new()
    };
    let untested = if 2 * testable >= tested.len() && testable > 0 {
        Recurrence::Unchecked
    } else {
        Recurrence::Untestable
    };
    // Slip drift: the band's drift test at α over the candidates, leaving out the passes that
    // `trimmed_at` leaves out.
    let drift_level = cfg.drift_alpha.clamp(0.0, 1.0) / candidates.max(1) as f64;
    let drifts = |k: usize| {
        cfg.drift_alpha > 0.0
            && consistency
                .and_then(|c| {
                    let leave_out = if h.passes[k] >= cfg.two_out_from_passes {
                        2
                    } else {
                        crate::histogram::trimmed_passes(h.passes[k] as usize)
                    };
                    c.drift_tail_at(h.centre_deg(k), leave_out)
                })
                .is_some_and(|(_, p)| p <= drift_level)
    };
    let mut rejected_as_impulse = vec![false; n];
    for &k in &tested {
        if z[k] <= band_threshold[k] || h.normalised[k] - baseline_amplitude(k) < cfg.min_prominence
        {
            continue;
        }
        let directions = if check_directions {
            consistent_across_directions(
                k,
                spread,
                &rows,
                if h.passes[k] <= 2 {
                    cfg.direction_single_pass_z
                } else {
                    cfg.direction_consistency_z
                }
                .max(cfg.direction_consistency_ratio * z[k]),
            )
        } else {
            None
        };
        if directions == Some(false) {
            rejected_as_impulse[k] = true;
            continue;
        }
        let trimmed_min = cfg
            .strongest_pass_out_z
            .max(cfg.strongest_pass_out_ratio * z[k]);
        let without_strongest = if check_trimmed {
            recurs_without_strongest_pass(k, &trimmed, &trimmed_threshold, trimmed_min)
        } else {
            None
        };
        if without_strongest == Some(false) && !drifts(k) {
            rejected_as_impulse[k] = true;
            continue;
        }
        let recurrence = if directions.is_some() || without_strongest.is_some() {
            Recurrence::Verified
        } else {
            untested
        };
        let left = if k > 0 { h.normalised[k - 1] } else { f64::MIN };
        let right = if k + 1 < n {
            h.normalised[k + 1]
        } else {
            f64::MIN
        };
        if h.normalised[k] < left || h.normalised[k] < right {
            continue;
        }
        let p = Peak {
            band: k,
            angle_deg: h.centre_deg(k),
            amplitude: h.normalised[k],
            z: z[k],
            recurrence,
        };
        match peaks.last_mut() {
            Some(last) if k - last.band <= 2 => {
                if p.amplitude > last.amplitude {
                    *last = p;
                }
            }
            _ => peaks.push(p),
        }
    }

    let groups = group_peaks(h, &peaks, cfg.merge_deg, None);

    let mut tested_mask = vec![false; n];
    for &k in &tested {
        tested_mask[k] = true;
    }
    PeakAnalysis {
        floor,
        baseline,
        tested: tested_mask,
        z_threshold,
        z_threshold_max,
        bands_tested,
        z,
        peaks,
        groups,
        rejected_as_impulse,
        independent_per_term: cfg.independent_per_term,
        baseline_bands: est.baseline_bands,
    }
}

/// Merges peaks closer than `merge_deg` into groups. A group is [`Recurrence::Verified`] when
/// one of its peaks is, unless the cross-pass `consistency` saw its hit on one only of three
/// or more passes ([`BandConsistency::seen_on_one_pass_only`]; see the module docs,
/// "Recurrence of a peak"): then [`Recurrence::Unchecked`].
fn group_peaks(
    h: &AngleHistogram,
    peaks: &[Peak],
    merge_deg: f64,
    consistency: Option<&PassConsistency>,
) -> Vec<PeakGroup> {
    let mut groups: Vec<PeakGroup> = Vec::new();
    let mut current: Vec<Peak> = Vec::new();
    let flush = |current: &mut Vec<Peak>, groups: &mut Vec<PeakGroup>| {
        if current.is_empty() {
            return;
        }
        let first = current[0].angle_deg;
        let last = current[current.len() - 1].angle_deg;
        let centre = 0.5 * (first + last);
        let band = h.band_of(centre).unwrap_or(current[0].band);
        // The group's consistency is that of its most consistent peak.
        let pass_consistency = consistency.and_then(|c| {
            current
                .iter()
                .filter_map(|p| c.at(p.angle_deg).copied())
                .min_by(|a, b| a.tail_probability.total_cmp(&b.tail_probability))
        });
        groups.push(PeakGroup {
            angle_deg: centre,
            width_deg: last - first,
            amplitude: current.iter().map(|p| p.amplitude).fold(0.0, f64::max),
            z: current.iter().map(|p| p.z).fold(f64::MIN, f64::max),
            passes: h.passes[band],
            recurrence: match (
                current.iter().any(|p| p.recurrence == Recurrence::Verified),
                pass_consistency.is_some_and(|c| c.seen_on_one_pass_only()),
            ) {
                (true, false) => Recurrence::Verified,
                (true, true) => Recurrence::Unchecked,
                (false, _) => current[0].recurrence,
            },
            pass_consistency,
            peaks: std::mem::take(current),
        });
    };
    for p in peaks {
        if let Some(last) = current.last() {
            if p.angle_deg - last.angle_deg > merge_deg {
                flush(&mut current, &mut groups);
            }
        }
        current.push(*p);
    }
    flush(&mut current, &mut groups);
    groups
}

/// Applies the cross-pass consistency test ([`crate::consistency`]) to the peaks of
/// [`find`]: with [`ConsistencyMode::Required`], a peak over a band that enough passes covered
/// is dropped unless the band is consistent, at the level `α / N` with `N` the candidate peaks
/// tested; bands with too few passes keep their peaks. The groups are rebuilt and carry their
/// counts.
pub fn require_consistency(
    h: &AngleHistogram,
    mut analysis: PeakAnalysis,
    consistency: &PassConsistency,
    cfg: &PeakConfig,
) -> PeakAnalysis {
    let cc = &cfg.pass_consistency;
    // The test is repeated once per candidate peak that enough passes covered (Bonferroni).
    let tests = analysis
        .peaks
        .iter()
        .filter(|p| {
            consistency
                .at(p.angle_deg)
                .is_some_and(|c| c.passes >= cc.min_passes.max(1))
        })
        .count();
    let mut judged = consistency.clone();
    judged.judge(tests, cc);
    if cc.mode == ConsistencyMode::Required {
        analysis.peaks.retain(|p| {
            judged
                .at(p.angle_deg)
                .map_or(true, |c| c.verdict != BandVerdict::Inconsistent)
        });
    }
    analysis.groups = group_peaks(h, &analysis.peaks, cfg.merge_deg, Some(&judged));
    analysis
}

/// The z threshold of every band for a targeted test of `n` bands at family-wise level
/// `alpha`: the larger of the Gaussian bound at α/n ([`gaussian_bound`]) and `G_T(α/n)`, the
/// pass-peak law of the band's terms ([`pass_peak_thresholds_estimated`]), both allowing for
/// the estimated scale of the histogram-wide test, whose z units every tested band shares. The same law and margin as the histogram-wide test, at the
/// level of the smaller family. Bands that were not tested get the Gaussian bound.
pub(crate) fn targeted_thresholds(
    h: &AngleHistogram,
    p: &PeakAnalysis,
    n: usize,
    alpha: f64,
    z_margin: f64,
) -> Vec<f64> {
    let p_band = alpha.clamp(1e-12, 0.5) / n.max(1) as f64;
    let tested: Vec<usize> = (0..h.len())
        .filter(|&k| p.tested.get(k) == Some(&true))
        .collect();
    let est = ScaleEstimate {
        scale_bands: tested.len(),
        baseline_bands: p.baseline_bands,
    };
    let gaussian = gaussian_bound(p_band, z_margin, est);
    band_thresholds(h, &tested, p.independent_per_term, p_band, gaussian, est)
}

/// The Gaussian bound at tail probability `p_band`: `Φ⁻¹(1 − p_band) + z_margin`, or the
/// bound allowing for the estimated scale ([`normal_threshold_estimated`]) where that is
/// higher.
fn gaussian_bound(p_band: f64, z_margin: f64, est: ScaleEstimate) -> f64 {
    (normal_quantile(1.0 - p_band) + z_margin).max(normal_threshold_estimated(p_band, est))
}

/// The threshold of every band at tail probability `p_band`: the larger of the Gaussian bound
/// `gaussian` ([`gaussian_bound`] of `est`) and, for the pass-peak statistic, the law of the
/// band's terms over the `tested` bands allowing for `est` ([`pass_peak_thresholds_estimated`]);
/// `gaussian` for bands not tested and for other statistics.
fn band_thresholds(
    h: &AngleHistogram,
    tested: &[usize],
    independent_per_term: f64,
    p_band: f64,
    gaussian: f64,
    est: ScaleEstimate,
) -> Vec<f64> {
    if h.statistic != BandStatistic::PassPeak {
        return vec![gaussian; h.len()];
    }
    pass_peak_thresholds_by_band(
        h.len(),
        tested,
        |k| pass_peak_terms(h, k),
        independent_per_term,
        p_band,
        gaussian,
        est.baseline_bands,
    )
    .into_iter()
    .map(|z| gaussian.max(z))
    .collect()
}

/// The edge search: the other edge of every single-peak group, found by a targeted test.
///
/// A spall is struck twice, at its entry and at its exit, one fault width apart (paper
/// Fig. 17), and the entry hit is often the weaker one: where the histogram-wide test finds
/// only one of the two, the other lies within a spall's width of it. Testing only those bands
/// is a far smaller family than the whole histogram, so the weaker edge can pass a test of
/// the same family-wise false-alarm probability ([`PeakConfig::edge_alpha`]), as the
/// companion search does for the next group ([`crate::companion`]).
///
/// The bands searched are the tested bands 3 to `reach_deg` degrees (rounded to bands) from
/// the peak of each group that holds a single peak, on both sides; bands within two of
/// another peak, and bands the peak stage rejected as possible impulses, are left out. With
/// `n` the number of distinct bands searched, a band is the group's other edge when its z
/// exceeds the targeted threshold at `edge_alpha / n` (the law and margin of the
/// histogram-wide test, as in [`crate::companion`]), it is the largest within ± 2 bands, it
/// rises [`PeakConfig::min_prominence`] of the largest band above its baseline, and it is
/// the group's best such band. It joins the group as a peak, so the group's centre becomes
/// the midpoint of the two edges and its width their spacing: the width that
/// [`crate::matching`] compares across groups (one spall gives all its hits one width) and
/// [`crate::severity`] turns into the spall's size. The new peak is
/// [`Recurrence::Unchecked`] (or `Untestable` in a group that is): no recurrence check ran
/// on it; the group keeps its own recurrence. [`crate::diagnose`] takes `reach_deg` from
/// [`PeakConfig::direction_spread_deg`], the widest spall as shaft angle for the bearing.
///
/// Simulator dev case 2000085 (an inner-race spall on a one-way record of 1.8 turns) shows
/// why: the exits of two hits one turn apart stand at z 36 and 21, their entries 6° away at
/// z 10.4 and 10.8, under the histogram-wide threshold of 12.7 that 643 bands on a fast
/// shaft require; with two single-peak groups the inner race comb's evidence was 1.55 nats,
/// short of the 2 that groups seen once need, and with their widths it is 2.94.
///
/// Measured (2026-12-25) against the same build without it, as isolation / detection /
/// false alarms / `unidentified` when not isolable: dev slice 1 (`--first 0`) 0.63 / 0.80 /
/// 0.03 / 0.72 both (one right type gained, 1144, one `unidentified` ball fault typed
/// wrongly, 1091, a record with 60 impulses on two passes); slice 2 (`--first 300`) 0.51 →
/// 0.52, the rest unchanged; the simulator's dev set 0.48 / 0.71 → 0.50 / 0.72 (three right
/// types gained, none lost); and slice 9 (`--first 2400`), chosen on nothing, 0.57 → 0.58
/// (two right types gained, none lost).
pub fn find_edges(
    h: &AngleHistogram,
    mut analysis: PeakAnalysis,
    reach_deg: f64,
    cfg: &PeakConfig,
) -> PeakAnalysis {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if cfg.edge_alpha <= 0.0 || !positive(h.bin_width_deg) || !positive(reach_deg) {
        return analysis;
    }
    let n = h.len();
    let reach = (reach_deg / h.bin_width_deg).round().min(n as f64) as usize;
    if reach < EDGE_MIN_BANDS {
        return analysis;
    }
    let near_peak = |j: usize, own: usize| {
        analysis
            .peaks
            .iter()
            .any(|q| q.band != own && q.band.abs_diff(j) <= 2)
    };
    let candidates_of = |k: usize| -> Vec<usize> {
        let lo = k.saturating_sub(reach);
        let hi = (k + reach).min(n - 1);
        (lo..=hi)
            .filter(|&j| {
                j.abs_diff(k) >= EDGE_MIN_BANDS
                    && analysis.tested[j]
                    && !analysis.rejected_as_impulse[j]
                    && !near_peak(j, k)
            })
            .collect()
    };
    let mut searched = vec![false; n];
    // Every single-peak group with the bands searched beside it.
    let singles: Vec<(usize, Vec<usize>)> = analysis
        .groups
        .iter()
        .enumerate()
        .filter(|(_, g)| g.peaks.len() == 1)
        .map(|(i, g)| (i, candidates_of(g.peaks[0].band)))
        .collect();
    for j in singles.iter().flat_map(|(_, c)| c) {
        searched[*j] = true;
    }
    let family = searched.iter().filter(|&&s| s).count();
    if family == 0 {
        return analysis;
    }
    let thresholds = targeted_thresholds(h, &analysis, family, cfg.edge_alpha, cfg.z_margin);
    let baseline_amplitude = |k: usize| match h.statistic {
        BandStatistic::PassPeak => analysis.baseline[k].max(0.0).sqrt(),
        _ => analysis.baseline[k],
    };
    let mut found: Vec<(usize, Peak)> = Vec::new();
    for (i, candidates) in singles {
        let g = &analysis.groups[i];
        let best = candidates
            .into_iter()
            .filter(|&j| {
                let z = analysis.z[j];
                z > thresholds[j]
                    && h.normalised[j] - baseline_amplitude(j) >= cfg.min_prominence
                    && (j.saturating_sub(2)..=(j + 2).min(n - 1))
                        .all(|m| m == j || analysis.z[m] <= z)
            })
            .max_by(|&a, &b| analysis.z[a].total_cmp(&analysis.z[b]));
        if let Some(j) = best {
            let recurrence = if g.recurrence == Recurrence::Untestable {
                Recurrence::Untestable
            } else {
                Recurrence::Unchecked
            };
            found.push((
                i,
                Peak {
                    band: j,
                    angle_deg: h.centre_deg(j),
                    amplitude: h.normalised[j],
                    z: analysis.z[j],
                    recurrence,
                },
            ));
        }
    }
    for (i, p) in found {
        let g = &mut analysis.groups[i];
        g.peaks.push(p);
        g.peaks.sort_by(|a, b| a.angle_deg.total_cmp(&b.angle_deg));
        let (first, last) = (g.peaks[0].angle_deg, g.peaks[g.peaks.len() - 1].angle_deg);
        g.angle_deg = 0.5 * (first + last);
        g.width_deg = last - first;
        g.amplitude = g.amplitude.max(p.amplitude);
        if let Some(band) = h.band_of(g.angle_deg) {
            g.passes = h.passes[band];
        }
        analysis.peaks.push(p);
    }
    analysis
        .peaks
        .sort_by(|a, b| a.angle_deg.total_cmp(&b.angle_deg));
    analysis
}

/// The edge search leaves out the group's own peak and its two neighbours on each side (one
/// hit spread over adjacent bands; peaks closer than that are merged by the peak stage).
const EDGE_MIN_BANDS: usize = 3;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::Direction;
    use crate::histogram::{build, HistogramConfig};
    use crate::testutil::rayleigh;

    /// Twelve passes of a 120° stroke, 40 samples a degree, Rayleigh noise; a hit of height 5
    /// at 60° on every pass, and one impulse of height 10 (twice the hit) on one pass each at
    /// 25°, 95° and 105°. Returns the peaks' angles with the cross-pass check in `mode`.
    fn one_off_impulses(mode: ConsistencyMode) -> Vec<f64> {
        let impulses = [(1usize, 25.0), (4, 95.0), (7, 105.0)];
        let hits: Vec<(usize, f64, f64)> = (0..12)
            .map(|p| (p, 60.0, 5.0))
            .chain(impulses.iter().map(|&(p, a)| (p, a, 10.0)))
            .collect();
        let (h, cons) = passes_with_hits(12, &hits, 0x9e3779b97f4a7c15);
        let mut cfg = PeakConfig {
            direction_consistency_z: f64::NEG_INFINITY,
            strongest_pass_out_z: f64::NEG_INFINITY,
            ..PeakConfig::default()
        };
        cfg.pass_consistency.mode = mode;
        let found = require_consistency(&h, find(&h, &cfg), &cons, &cfg);
        let g = found
            .groups
            .iter()
            .find(|g| (g.angle_deg - 60.0).abs() < 1.5)
            .expect("the recurring hit is found");
        let c = g.pass_consistency.expect("counts");
        assert_eq!(c.passes, 12);
        assert!(c.passes_hit >= 11, "{c:?}");
        found.peaks.iter().map(|p| p.angle_deg).collect()
    }

    #[test]
    fn a_weak_other_edge_joins_its_group() {
        // A spall's exit at 60.5° stands far above the noise; its entry 6° away is too weak for
        // the test over all 300 bands, not for the test over the dozen bands beside the exit.
        let cfg = PeakConfig::default();
        let run = |entry: f64| {
            let h = crate::testutil::one_pass_hist(&[(60.5, 12.0), (66.5, entry)], 7);
            let p = find(&h, &cfg);
            let with_edges = find_edges(&h, p.clone(), 10.0, &cfg);
            (h, p, with_edges)
        };
        let height = (1..200)
            .map(|i| i as f64 * 0.05)
            .find(|&e| {
                let (_, p, q) = run(e);
                p.groups.len() == 1 && p.groups[0].peaks.len() == 1 && q.groups[0].peaks.len() == 2
            })
            .expect("some entry height is found by the edge search only");
        let (h, p, q) = run(height);
        let k = h.band_of(66.5).unwrap();
        assert!(
            p.z[k] < p.z_threshold_max,
            "z {} threshold {}",
            p.z[k],
            p.z_threshold_max
        );
        let g = &q.groups[0];
        assert_eq!((g.width_deg, g.angle_deg), (6.0, 63.5));
        assert_eq!(g.peaks[1].recurrence, Recurrence::Untestable);
        assert_eq!(q.peaks.len(), 2);
        // The same entry further than the reach is not searched.
        let h_far = crate::testutil::one_pass_hist(&[(60.5, 12.0), (74.5, height)], 7);
        let none = find_edges(&h_far, find(&h_far, &cfg), 10.0, &cfg);
        assert_eq!(none.groups[0].peaks.len(), 1);
        // Turned off, nothing changes.
        let off = PeakConfig {
            edge_alpha: 0.0,
            ..cfg
        };
        assert_eq!(find_edges(&h, p.clone(), 10.0, &off), p);
    }

    #[test]
    fn noise_beside_a_lone_hit_rarely_passes_as_its_other_edge() {
        // The edge test is made at α = 0.01 over the bands searched: beside a hit with no
        // entry, noise must pass it on about one record in a hundred.
        let cfg = PeakConfig::default();
        let mut given = 0;
        for seed in 0..100 {
            let h = crate::testutil::one_pass_hist(&[(150.5, 12.0)], 1000 + seed);
            let p = find(&h, &cfg);
            assert_eq!(p.groups.len(), 1, "seed {seed}");
            if find_edges(&h, p, 10.0, &cfg).groups[0].peaks.len() > 1 {
                given += 1;
            }
        }
        assert!(
            given <= 4,
            "{given} of 100 noise records gave the hit an edge"
        );
    }

    fn has_impulse(peaks: &[f64]) -> bool {
        peaks
            .iter()
            .any(|a| [25.0, 95.0, 105.0].iter().any(|c| (a - c).abs() < 1.5))
    }

    #[test]
    fn pass_consistency_rejects_one_off_impulses_and_keeps_a_recurring_hit() {
        let kept = one_off_impulses(ConsistencyMode::Required);
        assert!(kept.iter().any(|a| (a - 60.0).abs() < 1.5), "{kept:?}");
        assert!(!has_impulse(&kept), "{kept:?}");
        // Without the check the impulses are significant peaks: the test above needs it.
        let all = one_off_impulses(ConsistencyMode::ReportOnly);
        assert!(has_impulse(&all), "{all:?}");
    }

    /// `passes_n` passes over a 120° stroke (alternately forward and back), 40 samples a
    /// degree, Rayleigh noise, and hits `(pass, angle, height)`; the histogram (1° bands,
    /// pass-peak) and the per-pass consistency.
    fn passes_with_hits(
        passes_n: usize,
        hits: &[(usize, f64, f64)],
        seed: u64,
    ) -> (AngleHistogram, PassConsistency) {
        let (stroke, per_deg) = (120.0, 40usize);
        let n = (stroke * per_deg as f64) as usize;
        let mut uniform = crate::testutil::uniform_lcg(seed);
        let (mut angle, mut amp, mut dir, mut passes) = (vec![], vec![], vec![], vec![]);
        for p in 0..passes_n {
            let forward = p % 2 == 0;
            let start = angle.len();
            for i in 0..n {
                let x = (i as f64 + 0.5) / per_deg as f64;
                let a = if forward { x } else { stroke - x };
                let mut e = rayleigh(uniform());
                for &(hp, ha, hh) in hits {
                    if hp == p && (a - ha).abs() < 0.6 / per_deg as f64 {
                        e += hh;
                    }
                }
                angle.push(a);
                amp.push(e);
                dir.push(if forward {
                    Direction::Forward
                } else {
                    Direction::Reverse
                });
            }
            passes.push(crate::testutil::pass_to_end(start, &angle, &dir));
        }
        let h = build(&angle, &amp, &dir, &passes, &HistogramConfig::default()).unwrap();
        let mut acc = crate::consistency::ConsistencyAccumulator::new(1.0).unwrap();
        for (i, p) in passes.iter().enumerate() {
            let r = p.start..p.end;
            acc.push(&angle[r.clone()], &amp[r.clone()], &dir[r], i)
                .unwrap();
        }
        let cons = acc.finish(&PeakConfig::default().pass_consistency);
        (h, cons)
    }

    fn peak_near(a: &PeakAnalysis, angle_deg: f64) -> bool {
        a.peaks
            .iter()
            .any(|p| (p.angle_deg - angle_deg).abs() < 2.6)
    }

    #[test]
    fn a_hit_that_slip_drifts_across_bands_is_kept_by_the_drift_window() {
        // A hit on every pass that drifts by 0.8° a pass, 58.2° to 62.2°: each 1° band holds
        // it on one or two passes, so leaving the two strongest out leaves noise there.
        let hits: Vec<(usize, f64, f64)> =
            (0..6).map(|p| (p, 58.2 + 0.8 * p as f64, 9.0)).collect();
        let cfg = PeakConfig::default();
        let mut kept = 0;
        for seed in 1..=10 {
            let (h, cons) = passes_with_hits(6, &hits, seed);
            let plain = find(&h, &cfg);
            assert!(
                !peak_near(&plain, 60.2),
                "seed {seed}: the plain check kept it"
            );
            let drift = find_with_drift(&h, &cfg, Some(&cons));
            kept += usize::from(peak_near(&drift, 60.2));
            let off = PeakConfig {
                drift_alpha: 0.0,
                ..cfg
            };
            assert_eq!(find_with_drift(&h, &off, Some(&cons)), plain);
        }
        // The plain check keeps it on none of them.
        assert!(kept >= 7, "kept on {kept} of 10 seeds");
    }

    #[test]
    fn two_impulses_within_the_drift_window_are_not_kept() {
        // Two strong one-off impulses 1.5° apart on a forward and a reverse pass.
        let hits = [(1usize, 40.2, 12.0), (4, 41.7, 12.0)];
        let cfg = PeakConfig::default();
        for seed in 1..=40 {
            let (h, cons) = passes_with_hits(6, &hits, seed);
            let drift = find_with_drift(&h, &cfg, Some(&cons));
            assert!(!peak_near(&drift, 41.0), "seed {seed}: {:?}", drift.peaks);
        }
    }

    /// 200 samples per degree over 0..300°, uniform noise in [0, 1), plus bumps 1° wide.
    fn noisy_hist(bumps: &[(f64, f64)], seed: u64) -> AngleHistogram {
        crate::testutil::one_pass_hist_with(|u| u, 0.5, bumps, seed)
    }

    #[test]
    fn quantile_matches_known_values() {
        assert!(normal_quantile(0.5).abs() < 1e-9);
        assert!((normal_quantile(0.8413447460685429) - 1.0).abs() < 1e-7);
        assert!((normal_quantile(1.0 - 1e-6) - 4.753424).abs() < 1e-5);
    }

    /// The robust-z `1 − p` quantile of the maximum of `n` standard exponentials, from its
    /// closed-form distribution function (MAD by bisection): the reference for one term.
    fn max_exp_z_exact(n: f64, p: f64) -> f64 {
        let cdf = |x: f64| {
            if x <= 0.0 {
                0.0
            } else {
                (1.0 - (-x).exp()).powf(n)
            }
        };
        let quantile = |q: f64| -(1.0 - q.powf(1.0 / n)).ln();
        let med = quantile(0.5);
        let (mut a, mut b) = (0.0, 50.0);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if cdf(med + m) - cdf(med - m) < 0.5 {
                a = m;
            } else {
                b = m;
            }
        }
        (quantile(1.0 - p) - med) / (1.4826 * 0.5 * (a + b))
    }

    #[test]
    fn max_of_n_quantiles_match_the_closed_form_and_join_the_gumbel_law() {
        for p in [1e-3, 1e-6] {
            // At the table's nodes (2^(j/4)) and between them (interpolated in ln n).
            for (n, tol) in [
                (1.0, 0.03),
                (2.0, 0.03),
                (2f64.powf(0.25), 0.03),
                (3.0, 0.06),
                (40.0, 0.06),
            ] {
                let (got, want) = (max_exp_mean_z_quantile(1, n, p), max_exp_z_exact(n, p));
                assert!((got - want).abs() < tol, "p {p} n {n}: {got} vs {want}");
            }
            // Fewer independent values, heavier tail; the Gumbel law is the limit.
            let z: Vec<f64> = [1.0, 2.0, 8.0, 64.0, 500.0]
                .iter()
                .map(|&n| max_exp_mean_z_quantile(3, n, p))
                .collect();
            assert!(z.windows(2).all(|w| w[0] > w[1]), "{z:?}");
            let g = gumbel_mean_z_quantile(3, p);
            assert!((z[4] - g).abs() < 0.05, "{} vs {g}", z[4]);
            assert_eq!(max_exp_mean_z_quantile(3, f64::INFINITY, p), g);
            assert_eq!(max_exp_mean_z_quantile(3, f64::NAN, p), g);
            // Below one value counts as one.
            assert_eq!(
                max_exp_mean_z_quantile(2, 0.3, p),
                max_exp_mean_z_quantile(2, 1.0, p)
            );
        }
    }

    #[test]
    fn max_of_n_means_match_a_simulation_and_the_expansion_joins_the_grid() {
        // Means of 3 maxima of 2 exponentials, simulated: the 10⁻³ quantile in median/MAD units.
        let mut rng = crate::testutil::uniform_lcg(11);
        let mut exp = || -(1.0 - rng()).ln();
        let mut v: Vec<f64> = (0..400_000)
            .map(|_| (0..3).map(|_| exp().max(exp())).sum::<f64>() / 3.0)
            .collect();
        v.sort_by(f64::total_cmp);
        let med = v[v.len() / 2];
        let mut d: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
        d.sort_by(f64::total_cmp);
        let mad = d[d.len() / 2];
        let simulated = (v[(0.999 * v.len() as f64) as usize] - med) / (1.4826 * mad);
        let grid = max_exp_mean_z_quantile(3, 2.0, 1e-3);
        assert!((grid - simulated).abs() < 0.1, "{grid} vs {simulated}");
        // The shape of the law: an exponential (n = 1) has skewness 2 and excess kurtosis 6.
        let (s1, k1) = max_exp_shape(1.0);
        assert!(
            (s1 - 2.0).abs() < 1e-6 && (k1 - 6.0).abs() < 1e-5,
            "{s1} {k1}"
        );
        let (sg, kg) = max_exp_shape(1e7);
        assert!(
            (sg - 1.1395).abs() < 1e-3 && (kg - 2.4).abs() < 1e-2,
            "{sg} {kg}"
        );
        // Beyond 12 terms the expansion takes over without a jump.
        for n in [1.0, 4.0, 100.0] {
            let (a, b) = (
                max_exp_mean_z_quantile(12, n, 1e-4),
                max_exp_mean_z_quantile(13, n, 1e-4),
            );
            assert!((a - b).abs() < 0.3, "n {n}: {a} {b}");
        }
    }

    #[test]
    fn thresholds_of_mixed_term_counts_hold_their_tail_probability() {
        // 200 000 bands, 90 % of one term and 10 % of two, each term the maximum of 3
        // exponentials; z as `find` forms it (shared median, MAD of (v − median)·√t).
        let (n, p) = (3.0, 1e-3);
        let mut rng = crate::testutil::uniform_lcg(5);
        let mut exp = || -(1.0 - rng()).ln();
        let mut term = || exp().max(exp()).max(exp());
        let bands: Vec<(u32, f64)> = (0..200_000)
            .map(|i| {
                let t = if i % 10 == 0 { 2 } else { 1 };
                (t, (0..t).map(|_| term()).sum::<f64>() / f64::from(t))
            })
            .collect();
        let med = median(&mut bands.iter().map(|b| b.1).collect::<Vec<_>>());
        let u: Vec<f64> = bands
            .iter()
            .map(|&(t, v)| (v - med) * f64::from(t).sqrt())
            .collect();
        let mad = median(&mut u.iter().map(|x| x.abs()).collect::<Vec<_>>());
        let terms: Vec<u32> = bands.iter().map(|b| b.0).collect();
        let thr = pass_peak_thresholds(&terms, n, p);
        let own = max_exp_mean_z_quantile(2, n, p);
        let (mut mixed, mut by_own, mut twos) = (0, 0, 0);
        for ((&(t, _), &ui), &th) in bands.iter().zip(&u).zip(&thr) {
            if t == 2 {
                twos += 1;
                let z = ui / (1.4826 * mad);
                mixed += usize::from(z > th);
                by_own += usize::from(z > own);
            }
        }
        // About p · 20 000 = 20 exceedances; the band's own units give about twice as many.
        let expected = p * f64::from(twos);
        assert!(
            (mixed as f64) < 2.0 * expected && (mixed as f64) > 0.4 * expected,
            "{mixed} of {twos}"
        );
        assert!(
            by_own as f64 > 1.6 * expected,
            "own units: {by_own} of {twos}, mixed {mixed}"
        );
    }

    #[test]
    fn the_scale_allowance_holds_the_tail_probability_of_a_studentised_band() {
        // The slow reference: 16 normal bands, z of the first against the sample median and
        // 1.4826 × MAD of all 16, as `find` forms it when one baseline window spans them all.
        let (bands, p) = (16usize, 1e-3);
        let est = ScaleEstimate {
            scale_bands: bands,
            baseline_bands: bands,
        };
        let allowed = normal_threshold_estimated(p, est);
        let nominal = normal_quantile(1.0 - p);
        let mut normal = crate::testutil::normal_lcg(11);
        let reps = 200_000;
        let (mut over_allowed, mut over_nominal) = (0usize, 0usize);
        for _ in 0..reps {
            let v: Vec<f64> = (0..bands).map(|_| normal()).collect();
            let med = median(&mut v.clone());
            let mad = median(&mut v.iter().map(|x| (x - med).abs()).collect::<Vec<_>>());
            let z = (v[0] - med) / (1.4826 * mad);
            over_allowed += usize::from(z > allowed);
            over_nominal += usize::from(z > nominal);
        }
        let expected = p * reps as f64;
        // The known-scale quantile is exceeded several times too often; the allowance holds
        // the level within its Monte Carlo scatter and the approximation's error. Measured:
        // z > 3.09 in 866 of 200 000 (4.3 p), z > 4.54 (the allowance) in 117 (0.6 p).
        assert_allowance_holds((over_nominal, over_allowed), expected, 3.0, [0.5, 1.6]);
    }

    /// Exceedance counts `(nominal, allowed)` against the `expected` count: the known-scale
    /// threshold's more than `nominal_over` times it, the allowance's within `allowed` times.
    fn assert_allowance_holds(
        (nominal, allowed): (usize, usize),
        expected: f64,
        nominal_over: f64,
        [lo, hi]: [f64; 2],
    ) {
        assert!(
            nominal as f64 > nominal_over * expected,
            "nominal: {nominal}, expected {expected}"
        );
        assert!(
            (allowed as f64) < hi * expected && (allowed as f64) > lo * expected,
            "allowed: {allowed}, expected {expected}"
        );
    }

    #[test]
    fn the_scale_allowance_vanishes_on_many_bands_and_grows_on_few() {
        let p = 1e-5;
        let at = |bands: usize| {
            let est = ScaleEstimate {
                scale_bands: bands,
                baseline_bands: bands,
            };
            (
                normal_threshold_estimated(p, est),
                pass_peak_thresholds_estimated(&vec![4; bands], f64::INFINITY, p, bands)[0],
            )
        };
        let exact = (
            normal_quantile(1.0 - p),
            pass_peak_thresholds(&[4], f64::INFINITY, p)[0],
        );
        let huge = at(10_000_000);
        assert!((huge.0 - exact.0).abs() < 0.01 && (huge.1 - exact.1).abs() < 0.02);
        let (mut last_normal, mut last_law) = huge;
        for bands in [1000, 300, 100, 30, 16] {
            let (zn, zl) = at(bands);
            assert!(
                zn > last_normal && zl > last_law,
                "{bands} bands: {zn}, {zl}"
            );
            (last_normal, last_law) = (zn, zl);
        }
        // 16 bands: the allowance is several z units.
        assert!(last_law - exact.1 > 2.0, "{last_law} against {}", exact.1);
    }

    #[test]
    fn noise_histograms_of_few_bands_raise_candidates_near_the_nominal_level() {
        // Four passes over 16° (16 bands of 4 terms) of pure noise, 1000 seeds: how often does
        // any band exceed its threshold at α = 0.01? With the known-scale law's threshold four
        // times as often as α; with the allowance half as often.
        let dirs = [
            Direction::Forward,
            Direction::Reverse,
            Direction::Forward,
            Direction::Reverse,
        ];
        let alpha = 0.01;
        let cfg = PeakConfig {
            false_alarm_probability: alpha,
            ..PeakConfig::default()
        };
        let seeds = 1000;
        let (mut allowed, mut nominal) = (0usize, 0usize);
        for seed in 0..seeds {
            let h = crate::testutil::stroke_passes_hist(
                &dirs,
                16.0,
                3200,
                rayleigh,
                seed,
                |_, _, _| 0.0,
            );
            let a = find(&h, &cfg);
            assert_eq!(a.bands_tested, 16);
            let top = a.z.iter().cloned().fold(f64::MIN, f64::max);
            allowed += usize::from(top > a.z_threshold_max);
            let exact = pass_peak_thresholds(&[4], f64::INFINITY, alpha / 16.0)[0]
                .max(normal_quantile(1.0 - alpha / 16.0) + cfg.z_margin);
            nominal += usize::from(top > exact);
        }
        let expected = alpha * seeds as f64;
        // Measured: 40 and 5 of 1000.
        assert_allowance_holds((nominal, allowed), expected, 2.5, [0.2, 1.6]);
    }

    #[test]
    fn independent_values_per_term_follow_the_band_and_chunk() {
        // 1° crossed in 77 samples at 20 kHz by a 300 Hz band: k = 1.16.
        let n = independent_per_term(77.0, 300.0, 20_000.0);
        assert!((n - (1.0 + 1.2 * 77.0 * 300.0 / 20_000.0)).abs() < 1e-12);
        assert_eq!(independent_per_term(0.0, 300.0, 20_000.0), f64::INFINITY);
        assert_eq!(
            independent_per_term(77.0, f64::NAN, 20_000.0),
            f64::INFINITY
        );
        assert_eq!(independent_per_term(77.0, 300.0, 0.0), f64::INFINITY);
    }

    /// A healthy fast shaft seen through a narrow band: one pass at 258°/s over 800° at
    /// 20 kHz, the envelope of Gaussian noise band-passed to 300 Hz (k = 1.2 independent values
    /// per 1° band). Returns how many of `seeds` records show a significant group at a
    /// family-wise false-alarm probability of 0.2, with the thresholds of `n`.
    fn narrow_band_false_alarms(seeds: u64, n: f64) -> usize {
        let fs = 20_000.0;
        let filter = crate::filter::butterworth_bandpass(4, 4850.0, 5150.0, fs).unwrap();
        let len = (800.0 / 258.0 * fs) as usize;
        let angle: Vec<f64> = (0..len).map(|i| i as f64 * 258.0 / fs).collect();
        let dir = vec![Direction::Forward; len];
        let cfg = PeakConfig {
            false_alarm_probability: 0.2,
            independent_per_term: n,
            ..PeakConfig::default()
        };
        (0..seeds)
            .filter(|&seed| {
                let mut normal = crate::testutil::normal_lcg(seed + 100);
                let x: Vec<f64> = (0..len).map(|_| normal()).collect();
                let y = filter.filtfilt(&x).unwrap();
                let env =
                    crate::amplitude::amplitude(&y, crate::amplitude::AmplitudeKind::Envelope);
                let h = build(&angle, &env, &dir, &[], &HistogramConfig::default()).unwrap();
                !find(&h, &cfg).groups.is_empty()
            })
            .count()
    }

    #[test]
    fn a_narrow_band_on_a_fast_shaft_keeps_its_false_alarm_rate() {
        let seeds = 30;
        let m = 20_000.0 / 258.0;
        let exact = narrow_band_false_alarms(seeds, independent_per_term(m, 300.0, 20_000.0));
        let gumbel = narrow_band_false_alarms(seeds, f64::INFINITY);
        // At α = 0.2 about 6 of 30 may alarm; the Gumbel law's thresholds give far more.
        assert!(exact <= 11, "max-of-n law: {exact} of {seeds}");
        assert!(
            gumbel > exact + 5,
            "Gumbel law: {gumbel}, max-of-n law: {exact}"
        );
    }

    #[test]
    fn gumbel_quantiles_match_closed_forms() {
        // One Gumbel: quantile −ln(−ln(1 − p)), median −ln ln 2, MAD 0.767049 (Gumbel scale 1).
        let p = 1e-4;
        let exact = (-(-(1.0f64 - p).ln()).ln() - (-(2.0f64.ln()).ln())) / (1.4826 * 0.767049);
        assert!(
            (gumbel_mean_z_quantile(1, p) - exact).abs() < 0.02,
            "{}",
            gumbel_mean_z_quantile(1, p)
        );
        // The mean of many approaches the normal; few are heavier-tailed than normal.
        let z = normal_quantile(1.0 - p);
        assert!(gumbel_mean_z_quantile(2, p) > gumbel_mean_z_quantile(8, p));
        assert!(gumbel_mean_z_quantile(8, p) > z);
        assert!((gumbel_mean_z_quantile(64, p) - z) / z < 0.15);
        // The expansion used beyond 12 terms joins the convolution smoothly.
        let (a, b) = (gumbel_mean_z_quantile(12, p), gumbel_mean_z_quantile(13, p));
        assert!((a - b).abs() < 0.25, "{a} {b}");
    }

    #[test]
    fn pure_noise_gives_no_peak_on_most_seeds() {
        let false_alarms = (0..50)
            .filter(|&s| {
                !find(&noisy_hist(&[], s + 1), &PeakConfig::default())
                    .peaks
                    .is_empty()
            })
            .count();
        // α = 0.01 family-wise: 50 trials should give at most a couple.
        assert!(false_alarms <= 2, "{false_alarms}");
    }

    #[test]
    fn entry_and_exit_merge_into_groups() {
        let h = noisy_hist(&[(30.5, 0.3), (36.5, 0.4), (132.5, 0.3), (138.5, 0.35)], 7);
        let a = find(&h, &PeakConfig::default());
        assert_eq!(a.groups.len(), 2, "{:?}", a.groups);
        assert!((a.groups[0].angle_deg - 33.5).abs() < 1e-9);
        assert!((a.groups[0].width_deg - 6.0).abs() < 1e-9);
        assert!((a.groups[1].angle_deg - a.groups[0].angle_deg - 102.0).abs() < 1e-9);
        assert_eq!(a.groups[0].peaks.len(), 2);
    }

    /// Four passes over 0–200° (forward, reverse, forward, reverse), 100 samples per degree of
    /// uniform noise in [0, 1); a hit of `hit` at 50.5° on every pass, and a one-off impulse of
    /// `spike` at 120.5° during the first pass only.
    fn oscillating_hist(hit: f64, spike: f64, seed: u64) -> AngleHistogram {
        use Direction::{Forward, Reverse};
        passes_hist(&[Forward, Reverse, Forward, Reverse], hit, spike, 0, seed)
    }

    /// Passes over 0–200° in the given directions, 100 samples per degree of uniform noise in
    /// [0, 1); a hit of `hit` at 50.5° on every pass, and a one-off impulse of `spike` at
    /// 120.5° during pass `spike_pass` only.
    fn passes_hist(
        directions: &[Direction],
        hit: f64,
        spike: f64,
        spike_pass: usize,
        seed: u64,
    ) -> AngleHistogram {
        spiked_passes_hist(directions, hit, &[(spike_pass, spike)], |u| u, seed)
    }

    /// Whether a group lies within 1° of `deg`.
    fn group_near(a: &PeakAnalysis, deg: f64) -> bool {
        a.groups.iter().any(|g| (g.angle_deg - deg).abs() < 1.0)
    }

    /// Whether the fixtures' hit (50.5°) and impulse (120.5°) are groups.
    fn hit_and_impulse(a: &PeakAnalysis) -> (bool, bool) {
        (group_near(a, 50.5), group_near(a, 120.5))
    }

    /// As [`passes_hist`], with impulses of the given heights at 120.5° on the given passes,
    /// and the noise `noise(u)` of a uniform `u` in [0, 1).
    fn spiked_passes_hist(
        directions: &[Direction],
        hit: f64,
        spikes: &[(usize, f64)],
        noise: fn(f64) -> f64,
        seed: u64,
    ) -> AngleHistogram {
        built_passes_hist(directions, noise, seed, |p, _, a| {
            let mut x = 0.0;
            if (a - 50.5).abs() < 0.02 {
                x += hit;
            }
            if (a - 120.5).abs() < 0.02 {
                x += spikes
                    .iter()
                    .filter(|&&(sp, _)| sp == p)
                    .map(|&(_, h)| h)
                    .sum::<f64>();
            }
            x
        })
    }

    /// Passes over 0–200° in the given directions, 100 samples per degree of the noise
    /// `noise(u)` of a uniform `u` in [0, 1), plus `signal(pass, direction, angle)`.
    fn built_passes_hist(
        directions: &[Direction],
        noise: fn(f64) -> f64,
        seed: u64,
        signal: impl Fn(usize, Direction, f64) -> f64,
    ) -> AngleHistogram {
        crate::testutil::stroke_passes_hist(directions, 200.0, 20_000, noise, seed, signal)
    }

    /// The trimmed histogram's noise thresholds ([`trimmed_thresholds`]) hold their level: on
    /// noise alone (six passes, two left out of each band), the fraction of bands whose
    /// trimmed z reaches the `1 − p` threshold is close to `p` — not above it, which would
    /// let coincidences through, and not far below, which would drop weak recurring hits.
    #[test]
    fn trimmed_thresholds_hold_their_level_on_noise() {
        let dirs = [
            Direction::Forward,
            Direction::Reverse,
            Direction::Forward,
            Direction::Reverse,
            Direction::Forward,
            Direction::Reverse,
        ];
        for p in [0.01, 0.05, 0.2] {
            let (mut over, mut total) = (0usize, 0usize);
            for seed in 1..=20 {
                let h = built_passes_hist(&dirs, rayleigh, 700 + seed, |_, _, _| 0.0);
                let two_from = PeakConfig::default().two_out_from_passes;
                let trimmed = trimmed_z(&h, two_from, 1.0, 15);
                let thr = trimmed_thresholds(&h, two_from, &trimmed, f64::INFINITY, p, 31);
                for (z, t) in trimmed.iter().zip(&thr) {
                    if let Some(z) = z {
                        total += 1;
                        over += usize::from(*z >= *t);
                    }
                }
            }
            // Measured: 0.0072, 0.047 and 0.195 of 4020 bands (0.0085, 0.053 and 0.201 without
            // the scale allowance: 200 bands, baseline windows of 31).
            let rate = over as f64 / total as f64;
            assert!(
                rate <= 1.5 * p && rate >= 0.5 * p,
                "p {p}: {over} of {total}"
            );
        }
    }

    /// One forward and one reverse pass over 0–200° with a spall from 50.5° to 57.5° struck
    /// at its exit each way (57.5° going forward, 50.5° going back, `exit` over Rayleigh
    /// noise) and a one-off impulse of `spike` at 130.5° during the forward pass.
    fn one_pass_each_way_hist(exit: f64, spike: f64, seed: u64) -> AngleHistogram {
        use Direction::{Forward, Reverse};
        built_passes_hist(&[Forward, Reverse], rayleigh, seed, |p, d, a| {
            let exit_deg = if d == Forward { 57.5 } else { 50.5 };
            let mut x = 0.0;
            if (a - exit_deg).abs() < 0.02 {
                x += exit;
            }
            if p == 0 && (a - 130.5).abs() < 0.02 {
                x += spike;
            }
            x
        })
    }

    /// With one pass each way the other direction is searched over the peak's band ± 1 and a
    /// spall's width more on its side (9° here, the paper's bearing): 12 bands of one term
    /// each, whose noise maximum often passes a floor of z = 2 and so vouches for a one-off
    /// impulse (kept on 7 of 20 seeds). The single-pass floor of 3.5 keeps it on 3; the
    /// spall, whose exit is struck each way, stays on every seed.
    #[test]
    fn noise_within_the_reach_of_one_pass_vouches_less_for_an_impulse() {
        let cfg = |floor: f64| PeakConfig {
            direction_spread_deg: 9.0,
            direction_single_pass_z: floor,
            ..PeakConfig::default()
        };
        let spall = |a: &PeakAnalysis| {
            a.groups
                .iter()
                .any(|g| g.angle_deg > 49.5 && g.angle_deg < 58.5)
        };
        let (mut kept_before, mut kept_now) = (0, 0);
        for seed in 1..=20 {
            let h = one_pass_each_way_hist(7.0, 5.0, seed);
            let before = find(&h, &cfg(2.0));
            let now = find(&h, &cfg(PeakConfig::default().direction_single_pass_z));
            assert!(spall(&before), "seed {seed}: {:?}", before.groups);
            assert!(spall(&now), "seed {seed}: {:?}", now.groups);
            kept_before += usize::from(group_near(&before, 130.5));
            kept_now += usize::from(group_near(&now, 130.5));
        }
        assert!(
            kept_before >= 5,
            "the floor of 2 kept the impulse on {kept_before} of 20"
        );
        assert!(kept_now <= 4, "kept the impulse on {kept_now} of 20");
    }

    /// Each direction is searched on its own side: a spall's exit lies above the other
    /// direction's exit going forward and below it going back. One pass each way, the spall
    /// of [`one_pass_each_way_hist`], and two pairs of strong one-off impulses 5° apart, within the
    /// reach (9°): going forward at 130.5° and back at 135.5° (each on the wrong side of the
    /// other, as no spall strikes), and going forward at 160.5° and back at 155.5° (where a
    /// spall from 155.5° to 160.5° would strike). The first pair is dropped on every seed; the
    /// second, which the kinematics cannot tell from a spall, and the spall are kept.
    #[test]
    fn the_other_direction_vouches_only_from_the_side_where_its_exit_lies() {
        use Direction::{Forward, Reverse};
        let cfg = PeakConfig {
            direction_spread_deg: 9.0,
            ..PeakConfig::default()
        };
        for seed in 1..=10 {
            let h = built_passes_hist(&[Forward, Reverse], rayleigh, seed, |_, d, a| {
                let at = |deg: f64| (a - deg).abs() < 0.02;
                let hits: &[f64] = if d == Forward {
                    &[57.5, 130.5, 160.5]
                } else {
                    &[50.5, 135.5, 155.5]
                };
                if at(hits[0]) {
                    7.0
                } else if hits[1..].iter().any(|&deg| at(deg)) {
                    // Strong enough that the noise the other way cannot vouch for them
                    // (a quarter of their z is well above the single-pass floor).
                    10.0
                } else {
                    0.0
                }
            });
            let a = find(&h, &cfg);
            let near = |lo: f64, hi: f64| {
                a.groups
                    .iter()
                    .any(|g| g.angle_deg > lo && g.angle_deg < hi)
            };
            assert!(near(49.5, 58.5), "seed {seed}: {:?}", a.groups);
            assert!(!near(128.5, 137.5), "seed {seed}: {:?}", a.groups);
            assert!(near(154.5, 161.5), "seed {seed}: {:?}", a.groups);
        }
    }

    /// A group a check verified is `Unchecked` when the cross-pass count contradicts it: on a
    /// band that three or more passes covered, the hit stood above the per-pass noise on
    /// exactly one of them, as a one-off impulse does. A hit the count saw on two or more
    /// passes, or on none (a fault below the per-pass noise raises every pass's mean), stays
    /// verified, and so does one on a band of two passes, where a count cannot tell.
    #[test]
    fn a_group_the_count_saw_on_one_pass_only_is_not_verified() {
        // Six passes over 120°: an impulse on pass 2 at 60.2°, a hit on every pass at 90.2°.
        let hits: Vec<(usize, f64, f64)> = std::iter::once((2, 60.2, 40.0))
            .chain((0..6).map(|p| (p, 90.2, 40.0)))
            .collect();
        let (h, cons) = passes_with_hits(6, &hits, 3);
        let verified_peak = |angle: f64| {
            let band = h.band_of(angle).unwrap();
            Peak {
                band,
                angle_deg: h.centre_deg(band),
                amplitude: 1.0,
                z: 10.0,
                recurrence: Recurrence::Verified,
            }
        };
        let group_at = |angle: f64, c: &PassConsistency| {
            let g = group_peaks(&h, &[verified_peak(angle)], 5.0, Some(c));
            assert_eq!(g.len(), 1);
            (g[0].recurrence, g[0].pass_consistency.unwrap())
        };
        let (impulse, counts) = group_at(60.5, &cons);
        assert_eq!((counts.passes_hit, counts.passes), (1, 6));
        assert_eq!(impulse, Recurrence::Unchecked);
        let (hit, counts) = group_at(90.5, &cons);
        assert_eq!((counts.passes_hit, counts.passes), (6, 6));
        assert_eq!(hit, Recurrence::Verified);
        // Counts set by hand: (passes hit, passes) → the group's recurrence.
        for (passes_hit, passes, want) in [
            (1, 3, Recurrence::Unchecked),
            (1, 8, Recurrence::Unchecked),
            (0, 6, Recurrence::Verified),
            (2, 6, Recurrence::Verified),
            (1, 2, Recurrence::Verified),
        ] {
            let band = BandConsistency {
                passes_hit,
                passes,
                tail_probability: 1.0,
                verdict: BandVerdict::Inconsistent,
            };
            let c = PassConsistency {
                bands: vec![band; cons.bands.len()],
                ..cons.clone()
            };
            assert_eq!(group_at(60.5, &c).0, want, "{passes_hit} of {passes}");
        }
        // Without counts (the band search) a verified peak makes a verified group.
        let g = group_peaks(&h, &[verified_peak(60.5)], 5.0, None);
        assert_eq!(g[0].recurrence, Recurrence::Verified);
    }

    /// The strongest-passes-out check needs a band of the window to reach both the z floor
    /// and its own noise threshold: a trimmed z of 3 clears the floor of 2 but not a
    /// threshold of 3.6 (dev case 1172: two one-off impulses on a forward and a reverse pass,
    /// 3° apart, whose trimmed bands sat at the noise tail); a band of no trimmed value is no
    /// test.
    #[test]
    fn the_trimmed_band_must_clear_its_own_threshold() {
        let window = [Some(1.0), Some(3.0), Some(0.5)];
        assert_eq!(
            recurs_without_strongest_pass(1, &window, &[], 2.0),
            Some(true)
        );
        assert_eq!(
            recurs_without_strongest_pass(1, &window, &[3.6; 3], 2.0),
            Some(false)
        );
        assert_eq!(
            recurs_without_strongest_pass(1, &window, &[3.6, 2.5, 3.6], 2.0),
            Some(true)
        );
        assert_eq!(
            recurs_without_strongest_pass(1, &window, &[3.6; 3], 3.5),
            Some(false)
        );
        assert_eq!(
            recurs_without_strongest_pass(1, &[None, None, None], &[0.0; 3], 2.0),
            None
        );
    }

    /// Three passes: a hit at 50.3° on each, and two impulses, twice its height, that strike
    /// 120.3° on the first two passes (one each way, so the direction check passes too).
    /// Leaving one pass out keeps the second impulse and the band stays a group; leaving two
    /// out (`two_out_from_passes` = 3) drops it and keeps the hit.
    #[test]
    fn leaving_two_passes_out_drops_a_two_impulse_coincidence() {
        let dirs = [Direction::Forward, Direction::Reverse, Direction::Forward];
        for seed in 1..6 {
            let h = built_passes_hist(&dirs, rayleigh, 40 + seed, |p, _, a| {
                let near = |c: f64| (a - c).abs() < 0.05;
                if near(50.3) {
                    6.0
                } else if p < 2 && near(120.3) {
                    12.0
                } else {
                    0.0
                }
            });
            let one_out = find(&h, &PeakConfig::default());
            assert!(group_near(&one_out, 50.5), "{seed}: {:?}", one_out.groups);
            assert!(group_near(&one_out, 120.5), "{seed}: {:?}", one_out.groups);
            let two_out = find(
                &h,
                &PeakConfig {
                    two_out_from_passes: 3,
                    ..PeakConfig::default()
                },
            );
            assert!(group_near(&two_out, 50.5), "{seed}: {:?}", two_out.groups);
            assert!(!group_near(&two_out, 120.5), "{seed}: {:?}", two_out.groups);
        }
    }

    #[test]
    fn a_one_off_impulse_is_dropped_and_a_recurring_hit_kept() {
        for seed in 1..6 {
            let h = oscillating_hist(2.0, 6.0, seed);
            let off = PeakConfig {
                direction_consistency_z: f64::NEG_INFINITY,
                strongest_pass_out_z: f64::NEG_INFINITY,
                ..PeakConfig::default()
            };
            // Without the check both bumps are significant groups: the test can fail.
            let all = find(&h, &off);
            let at = group_near;
            assert_eq!(
                hit_and_impulse(&all),
                (true, true),
                "{seed}: {:?}",
                all.groups
            );
            let checked = find(&h, &PeakConfig::default());
            assert!(at(&checked, 50.5), "{seed}: {:?}", checked.groups);
            assert!(!at(&checked, 120.5), "{seed}: {:?}", checked.groups);
            assert!(checked
                .peaks
                .iter()
                .all(|p| (p.angle_deg - 120.5).abs() > 1.0));
        }
    }

    /// Five forward passes (a crane slewing one way and returning fast), a weak hit of `hit`
    /// on every pass and an impulse of `spike` during the third pass only.
    fn same_direction_hist(hit: f64, spike: f64, seed: u64) -> AngleHistogram {
        passes_hist(&[Direction::Forward; 5], hit, spike, 2, seed)
    }

    #[test]
    fn an_impulse_of_one_pass_is_dropped_with_the_strongest_pass_left_out() {
        // Under noise alone a band reaches z = 2 within ± 1 band with probability about 0.07,
        // so the impulse may survive now and then; the hit must survive always.
        let mut dropped = 0;
        for seed in 1..11 {
            // The hit is weak (0.8 over noise in [0, 1)): no single pass needs to clear a
            // noise threshold for it to survive.
            let h = same_direction_hist(0.8, 8.0, seed);
            let at = group_near;
            let off = PeakConfig {
                strongest_pass_out_z: f64::NEG_INFINITY,
                ..PeakConfig::default()
            };
            // One direction only: the direction check cannot tell them apart, so without the
            // new check both are significant groups.
            let all = find(&h, &off);
            assert_eq!(
                hit_and_impulse(&all),
                (true, true),
                "{seed}: {:?}",
                all.groups
            );
            let checked = find(&h, &PeakConfig::default());
            assert!(at(&checked, 50.5), "{seed}: {:?}", checked.groups);
            if !at(&checked, 120.5) {
                dropped += 1;
            }
        }
        assert!(
            dropped >= 8,
            "the impulse was dropped on {dropped} of 10 seeds"
        );
    }

    /// Oscillating passes over 0–200° with a spall from 50.5° to 53.5° whose exits only
    /// (`exit` high) clear the noise: at 53.5° going forward, at 50.5° going back; plus a
    /// one-off impulse of `spike` at 120.5° during the first pass, and a small bump of `bump`
    /// at 118.5° on the reverse passes (below the impulse, where a reverse exit would lie).
    fn spall_edges_hist(exit: f64, spike: f64, bump: f64, seed: u64) -> AngleHistogram {
        use Direction::{Forward, Reverse};
        built_passes_hist(
            &[Forward, Reverse, Forward, Reverse],
            |u| u,
            seed,
            |p, d, a| {
                let exit_deg = if d == Forward { 53.5 } else { 50.5 };
                let mut x = 0.0;
                if (a - exit_deg).abs() < 0.02 {
                    x += exit;
                }
                if p == 0 && (a - 120.5).abs() < 0.02 {
                    x += spike;
                }
                if d == Reverse && (a - 118.5).abs() < 0.02 {
                    x += bump;
                }
                x
            },
        )
    }

    #[test]
    fn a_spall_seen_by_its_exits_only_is_kept_and_an_impulse_still_dropped() {
        for seed in [1, 2, 3] {
            let h = spall_edges_hist(2.0, 6.0, 0.0, seed);
            let a = find(&h, &PeakConfig::default());
            let spall = a
                .groups
                .iter()
                .any(|g| g.angle_deg > 49.5 && g.angle_deg < 54.5);
            assert!(spall, "seed {seed}: {:?}", a.groups);
            assert!(!group_near(&a, 120.5), "seed {seed}: {:?}", a.groups);
            // Each exit lacks a partner within ± 1 band the other way: the narrow check
            // drops the spall.
            let narrow = find(
                &h,
                &PeakConfig {
                    direction_spread_deg: 0.0,
                    ..PeakConfig::default()
                },
            );
            assert!(
                !narrow
                    .groups
                    .iter()
                    .any(|g| g.angle_deg > 49.5 && g.angle_deg < 54.5),
                "seed {seed}: {:?}",
                narrow.groups
            );
        }
    }

    #[test]
    fn a_weak_bump_the_other_way_does_not_vouch_for_a_strong_impulse() {
        // Two bands from a one-off impulse the reverse passes show a small bump (z of a few):
        // within the wide reach, it would pass the impulse without the relative part.
        for seed in [1, 2, 3] {
            let h = spall_edges_hist(0.0, 8.0, 0.3, seed);
            let cfg = |ratio: f64| PeakConfig {
                direction_consistency_ratio: ratio,
                strongest_pass_out_z: f64::NEG_INFINITY,
                ..PeakConfig::default()
            };
            let default_ratio = PeakConfig::default().direction_consistency_ratio;
            assert!(
                !group_near(&find(&h, &cfg(default_ratio)), 120.5),
                "seed {seed}"
            );
            assert!(group_near(&find(&h, &cfg(0.0)), 120.5), "seed {seed}");
        }
    }

    #[test]
    fn one_direction_only_is_not_checked() {
        // One-way data: the check has nothing to compare and keeps the group.
        let h = noisy_hist(&[(80.5, 0.6)], 9);
        let a = find(&h, &PeakConfig::default());
        assert!(a.groups.iter().any(|g| (g.angle_deg - 80.5).abs() < 1.0));
    }

    #[test]
    fn poorly_covered_bands_are_not_tested() {
        let mut h = noisy_hist(&[], 3);
        h.counts[100] = 3;
        h.normalised[100] = 10.0;
        let a = find(&h, &PeakConfig::default());
        assert!(a.peaks.iter().all(|p| p.band != 100));
    }

    /// Three forward passes of Rayleigh noise (an envelope's): a hit of 5 on each, and two
    /// impulses that happen to strike the same band on two passes (16 and 6). Leaving the strongest pass out keeps the weaker impulse,
    /// well above z = 2; only the relative part of the check
    /// ([`PeakConfig::strongest_pass_out_ratio`]) sees that the band lost most of its z.
    #[test]
    fn two_coincident_impulses_are_dropped_by_the_relative_check() {
        let at =
            |a: &PeakAnalysis, deg: f64| a.groups.iter().any(|g| (g.angle_deg - deg).abs() < 1.0);
        for seed in 1..6 {
            let h = spiked_passes_hist(
                &[Direction::Forward; 3],
                5.0,
                &[(0, 16.0), (1, 6.0)],
                rayleigh,
                seed,
            );
            let absolute_only = PeakConfig {
                strongest_pass_out_ratio: 0.0,
                ..PeakConfig::default()
            };
            let kept = find(&h, &absolute_only);
            assert_eq!(
                hit_and_impulse(&kept),
                (true, true),
                "{seed}: {:?}",
                kept.groups
            );
            let checked = find(&h, &PeakConfig::default());
            assert!(at(&checked, 50.5), "{seed}: {:?}", checked.groups);
            assert!(!at(&checked, 120.5), "{seed}: {:?}", checked.groups);
        }
    }

    #[test]
    fn recurrence_is_verified_where_a_check_applies_and_untestable_on_one_way_data() {
        let h = oscillating_hist(2.0, 0.0, 4);
        let a = find(&h, &PeakConfig::default());
        let g = a
            .groups
            .iter()
            .find(|g| (g.angle_deg - 50.5).abs() < 1.0)
            .unwrap();
        assert_eq!(g.recurrence, Recurrence::Verified);
        // With the checks off nothing is verified, and the record counts as untestable.
        let off = PeakConfig {
            direction_consistency_z: f64::NEG_INFINITY,
            strongest_pass_out_z: f64::NEG_INFINITY,
            ..PeakConfig::default()
        };
        let a = find(&h, &off);
        assert!(a
            .groups
            .iter()
            .all(|g| g.recurrence == Recurrence::Untestable));
        let one_way = find(&noisy_hist(&[(80.5, 0.6)], 9), &PeakConfig::default());
        assert!(!one_way.groups.is_empty());
        assert!(one_way
            .groups
            .iter()
            .all(|g| g.recurrence == Recurrence::Untestable));
    }

    /// Slip moves a hit across a band edge between passes, so of four passes a band may see
    /// it on two only, at the same height: with one of four passes left out
    /// ([`crate::histogram::trimmed_passes`]) the band keeps it.
    #[test]
    fn a_hit_on_two_of_four_passes_survives_the_strongest_pass_out_check() {
        for seed in 1..6 {
            let h = spiked_passes_hist(
                &[Direction::Forward; 4],
                5.0,
                &[(0, 5.0), (2, 5.0)],
                rayleigh,
                seed,
            );
            let a = find(&h, &PeakConfig::default());
            assert!(group_near(&a, 120.5), "{seed}: {:?}", a.groups);
        }
        assert_eq!(crate::histogram::trimmed_passes(4), 1);
        assert_eq!(crate::histogram::trimmed_passes(5), 2);
    }
}
