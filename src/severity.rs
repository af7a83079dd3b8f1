//! Severity and location: the spall width from the entry-to-exit spacing, and where the hits are.
//!
//! A rolling element that crosses a spall strikes twice: when it drops in (entry) and when it
//! is re-stressed at the far edge (exit). The two hits form one peak group whose width is the
//! shaft rotation Δθ between them (paper section VI, Fig. 17: bands 27 and 33, "the difference
//! 6 degrees corresponds to the fault width, i.e. the angle the inner race must turn so that a
//! rolling element enters and exits from a spall"). [`BearingGeometry::spall_arc_m`] turns Δθ
//! into the arc the contact travels on the faulty surface:
//!
//! - outer race: `FTF · Δθ · (D + d cos ψ)/2`;
//! - inner race: `(1 − FTF) · Δθ · (D − d cos ψ)/2`;
//! - ball: `BSF · Δθ · d/2`.
//!
//! The angular width of the spall, seen from the centre of the faulty part, is that arc over the
//! contact radius (`(D ± d cos ψ)/2`, or `d/2` for a ball).
//!
//! # Which groups, and how sure
//! The width is the median over the groups on the winning comb that show two or more peaks
//! (entry and exit resolved). Its resolution is one histogram band: the range reported is
//! `Δθ ± bin width`. Where no group resolves entry and exit (typical of a ball, whose spin
//! carries the spall across the contact in a fraction of a degree, paper Fig. 19), the size is
//! [`SpallSize::Unresolved`] with an upper bound of two bands. Cage slip makes the cage lag, so
//! the shaft turns further between entry and exit: an outer-race width can read up to the slip
//! fraction (≤ 3 %) too large. Without a fault type (`none`, `unidentified`) no size is given,
//! because the conversion depends on the faulty part.
//!
//! # Location
//! The shaft angles of every group centre and every peak (the hits) are reported as measured
//! (unwrapped, with the angle calibration's origin). They locate the hits on the stroke, for
//! example to check that they fall in the loaded part of a slewing stroke.
//!
//! ```
//! use angle_diag::bearing::{BearingGeometry, FaultKind};
//! use angle_diag::severity::spall_from_width;
//! let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
//! // The paper's 0.05 rad outer-race spall spans about 6.5° of shaft rotation.
//! let s = spall_from_width(&g, FaultKind::OuterRace, 6.5, 1.0);
//! assert!((s.angular_width_deg - 0.05f64.to_degrees()).abs() < 0.2);
//! ```

use serde::Serialize;

use crate::bearing::{BearingGeometry, FaultKind};
use crate::peaks::PeakGroup;

/// A spall size from an entry-to-exit spacing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpallEstimate {
    /// Entry-to-exit shaft rotation, degrees.
    pub entry_exit_deg: f64,
    /// Arc on the faulty surface, mm.
    pub arc_mm: f64,
    /// Arc range for `entry_exit_deg ± resolution`, mm.
    pub arc_range_mm: [f64; 2],
    /// Angular width seen from the centre of the faulty part, degrees.
    pub angular_width_deg: f64,
}

/// The size of the spall, when it can be measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status")]
pub enum SpallSize {
    /// Entry and exit resolved in at least one group.
    Estimated {
        /// The estimate.
        #[serde(flatten)]
        estimate: SpallEstimate,
        /// Groups whose entry and exit were resolved.
        groups_resolved: usize,
    },
    /// No group resolves entry and exit: the spall is narrower than about two bands.
    Unresolved {
        /// Upper bound of the arc (two bands of shaft rotation), mm.
        arc_upper_bound_mm: f64,
    },
    /// No fault type: the conversion depends on the faulty part.
    NoFaultType,
}

/// Severity and location of the fault.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Severity {
    /// The fault type the size refers to.
    pub fault: Option<FaultKind>,
    /// The spall size.
    pub size: SpallSize,
    /// Resolution of the entry-to-exit spacing (one band), degrees.
    pub resolution_deg: f64,
    /// Shaft angle of every group centre, degrees.
    pub group_angles_deg: Vec<f64>,
    /// Shaft angle of every hit (significant peak), degrees.
    pub hit_angles_deg: Vec<f64>,
}

/// Contact radius on the faulty part, m.
fn contact_radius_m(g: &BearingGeometry, kind: FaultKind) -> f64 {
    let dc = g.ball_diameter_m * g.contact_angle_rad.cos();
    match kind {
        FaultKind::OuterRace => (g.pitch_diameter_m + dc) / 2.0,
        FaultKind::InnerRace => (g.pitch_diameter_m - dc) / 2.0,
        FaultKind::Ball => g.ball_diameter_m / 2.0,
    }
}

/// The spall size for an entry-to-exit spacing of `entry_exit_deg` of shaft rotation, with a
/// resolution of `resolution_deg`.
pub fn spall_from_width(
    g: &BearingGeometry,
    kind: FaultKind,
    entry_exit_deg: f64,
    resolution_deg: f64,
) -> SpallEstimate {
    let arc = |deg: f64| g.spall_arc_m(kind, deg.max(0.0).to_radians()) * 1e3;
    let arc_mm = arc(entry_exit_deg);
    SpallEstimate {
        entry_exit_deg,
        arc_mm,
        arc_range_mm: [
            arc(entry_exit_deg - resolution_deg),
            arc(entry_exit_deg + resolution_deg),
        ],
        angular_width_deg: (arc_mm * 1e-3 / contact_radius_m(g, kind)).to_degrees(),
    }
}

/// Severity and location from the groups. `on_comb` lists the groups that support the fault
/// (the winning comb); `bin_width_deg` is the histogram's band width.
pub fn estimate(
    g: &BearingGeometry,
    fault: Option<FaultKind>,
    groups: &[PeakGroup],
    on_comb: &[usize],
    bin_width_deg: f64,
) -> Severity {
    let group_angles_deg = groups.iter().map(|x| x.angle_deg).collect();
    let hit_angles_deg = groups
        .iter()
        .flat_map(|x| x.peaks.iter().map(|p| p.angle_deg))
        .collect();
    let size = match fault {
        None => SpallSize::NoFaultType,
        Some(kind) => {
            // Entry and exit are resolved when the outermost peaks are at least two bands
            // apart (adjacent bands can be one hit split by the band edge).
            let mut widths: Vec<f64> = on_comb
                .iter()
                .filter_map(|&i| groups.get(i))
                .filter(|x| x.peaks.len() >= 2 && x.width_deg >= 2.0 * bin_width_deg - 1e-9)
                .map(|x| x.width_deg)
                .collect();
            if widths.is_empty() {
                SpallSize::Unresolved {
                    arc_upper_bound_mm: g.spall_arc_m(kind, (2.0 * bin_width_deg).to_radians())
                        * 1e3,
                }
            } else {
                widths.sort_by(|a, b| a.total_cmp(b));
                let n = widths.len();
                let median = if n % 2 == 1 {
                    widths[n / 2]
                } else {
                    0.5 * (widths[n / 2 - 1] + widths[n / 2])
                };
                SpallSize::Estimated {
                    estimate: spall_from_width(g, kind, median, bin_width_deg),
                    groups_resolved: n,
                }
            }
        }
    };
    Severity {
        fault,
        size,
        resolution_deg: bin_width_deg,
        group_angles_deg,
        hit_angles_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::peaks::Peak;

    fn paper() -> BearingGeometry {
        BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap()
    }

    fn group(peaks_deg: &[f64]) -> PeakGroup {
        let first = peaks_deg[0];
        let last = peaks_deg[peaks_deg.len() - 1];
        PeakGroup {
            angle_deg: 0.5 * (first + last),
            width_deg: last - first,
            amplitude: 1.0,
            z: 10.0,
            passes: 2,
            recurrence: crate::peaks::Recurrence::Verified,
            pass_consistency: None,
            peaks: peaks_deg
                .iter()
                .map(|&a| Peak {
                    band: a.floor() as usize,
                    angle_deg: a,
                    amplitude: 1.0,
                    z: 10.0,
                    recurrence: crate::peaks::Recurrence::Verified,
                })
                .collect(),
        }
    }

    #[test]
    fn the_papers_outer_race_spall_is_recovered_from_its_entry_and_exit() {
        // SIMULATOR-NOTES: entry and exit 6.5° apart for the paper's 0.05 rad spall; groups at
        // 0.6/7.1° and 102.6/109.1°.
        let groups = [group(&[0.6, 7.1]), group(&[102.6, 109.1])];
        let s = estimate(&paper(), Some(FaultKind::OuterRace), &groups, &[0, 1], 1.0);
        let SpallSize::Estimated {
            estimate,
            groups_resolved,
        } = s.size
        else {
            panic!("{s:?}");
        };
        assert_eq!(groups_resolved, 2);
        assert!((estimate.entry_exit_deg - 6.5).abs() < 1e-9);
        // 0.05 rad on a 19 mm contact radius: 0.95 mm of arc, 2.86° seen from the centre.
        assert!((estimate.arc_mm - 0.95).abs() < 0.05, "{estimate:?}");
        assert!(
            (estimate.angular_width_deg - 2.865).abs() < 0.15,
            "{estimate:?}"
        );
        assert!(
            estimate.arc_range_mm[0] < estimate.arc_mm
                && estimate.arc_mm < estimate.arc_range_mm[1]
        );
        assert_eq!(s.hit_angles_deg, vec![0.6, 7.1, 102.6, 109.1]);
        assert_eq!(
            s.group_angles_deg,
            vec![groups[0].angle_deg, groups[1].angle_deg]
        );
    }

    #[test]
    fn inner_race_conversion_uses_the_inner_contact() {
        // The same shaft rotation crosses a much longer inner-race arc: the ball moves at
        // (1 − FTF) of the shaft relative to the inner race, against FTF for the outer race.
        let g = paper();
        let o = spall_from_width(&g, FaultKind::OuterRace, 5.0, 1.0);
        let i = spall_from_width(&g, FaultKind::InnerRace, 5.0, 1.0);
        let ftf = g.orders().ftf;
        let expected = (1.0 - ftf) * 15e-3 / (ftf * 19e-3);
        assert!((i.arc_mm / o.arc_mm - expected).abs() < 1e-9);
        // Angular width: (1 − FTF) Δθ seen from the shaft centre.
        assert!((i.angular_width_deg - (1.0 - ftf) * 5.0).abs() < 1e-9);
    }

    #[test]
    fn single_peaks_and_unknown_types_give_no_size() {
        let groups = [group(&[40.0]), group(&[83.0, 83.5])];
        let ball = estimate(&paper(), Some(FaultKind::Ball), &groups, &[0, 1], 1.0);
        assert!(
            matches!(ball.size, SpallSize::Unresolved { arc_upper_bound_mm } if arc_upper_bound_mm > 0.0)
        );
        let none = estimate(&paper(), None, &groups, &[], 1.0);
        assert_eq!(none.size, SpallSize::NoFaultType);
        assert_eq!(none.hit_angles_deg.len(), 3);
    }
}
