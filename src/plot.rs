//! PNG figures: the angle-band histogram with its peaks, groups, characteristic-angle combs and
//! verdict, drawn as an engineer would put it in a report (paper Figs. 17–19).
//!
//! # What the histogram figure shows
//! - **Bars**: the normalised mean amplitude of every angle band
//!   ([`AngleHistogram::normalised`]) against shaft angle. Bands the peak test left out for too
//!   little coverage are drawn light grey: their height is shown, but it carries no evidence.
//! - **Floor**: a dashed line at [`PeakAnalysis::floor`], the median of the tested bands.
//!   The significance threshold is *not* drawn as a line. A band is significant when its robust
//!   z-score `(m_k − median)·√c_k / scale` passes [`PeakAnalysis::z_threshold`] (see
//!   [`crate::peaks`]); the `√c_k` weight makes the threshold a different height for every
//!   band, so one horizontal line would be wrong almost everywhere. Instead every significant
//!   peak carries a dark marker above its bar, and the legend states the threshold in z units.
//! - **Groups**: a shaded span from the first to the last peak of each
//!   [`PeakGroup`](crate::peaks::PeakGroup) (one band wide for a single peak), labelled with
//!   the group centre angle above the plot frame. Labels that would overlap are dropped,
//!   keeping the leftmost of each cluster.
//! - **Combs**: for each fault kind, vertical lines at `θ₀ + k·α` for every integer `k` (both
//!   directions) across the visible range, α its characteristic angle
//!   ([`CharacteristicAngles::of`]). The comb of the verdict's fault is drawn solid and
//!   strong; the others dashed and faint. Each comb is anchored at the first group of that
//!   fault's best-scoring pair in [`MatchResult::matches`] (the leftmost among equal scores),
//!   so the comb runs through the two groups that carry the verdict; that is the first group
//!   whenever the first group takes part in the best match. With a single group, at that
//!   group. Where the measured spacing differs from α (cage slip), the comb visibly drifts
//!   away from the groups further from its anchor, which is the honest picture. A comb
//!   whose lines would fall closer than [`MIN_COMB_SPACING_PX`] is not drawn (it would paint
//!   the plot solid) and the legend says so. When the verdict is the comb scan's
//!   ([`crate::comb_scan`]: the groups named no fault, [`HistogramFigure::comb_scan`] given),
//!   the solid comb is the scan's: anchored at its first tooth, at its fitted spacing.
//! - **Direction lines**: when the shaft moved both ways, thin lines give the forward and
//!   reverse histograms, divided by the same factor as the bars (the largest all-direction
//!   band mean), so the three are comparable. They are left out when bands are narrower than
//!   [`MIN_DIRECTION_BAND_PX`]: on a 300-band histogram their band-to-band noise only hides
//!   the bars (try 3–5° bands to see them).
//! - **Title**: the caller's title and subtitle and the verdict, with the measured and
//!   expected spacing of the best pair for a named fault (or the comb scan's spacing and
//!   p-value when the verdict is the scan's).
//!
//! # Conventions
//! - The x axis spans [`AngleHistogram::range_deg`], the band edges, in degrees.
//! - When there are more bands than half the plot's width in pixels, bands are aggregated per
//!   pixel column by their **maximum**, so that a one-band spike in a 20 000-band histogram
//!   stays visible; tested and untested bands are aggregated separately.
//! - Which bands were tested is recovered from [`PeakAnalysis::bands_tested`]: the coverage
//!   test is a threshold on the band's sample count, so the tested bands are exactly the
//!   `bands_tested` best-covered ones (bands tied at the threshold are all in or all out).
//! - Font sizes and line widths scale with the figure, relative to 1200 × 600 px.
//! - The font is DejaVu Sans, embedded in the binary (`assets/fonts`, with its license), and
//!   registered with plotters' `ab_glyph` backend, so no system font library is needed.
//!
//! The library never writes files: [`histogram_png`] renders into an in-memory RGB buffer
//! (`BitMapBackend::with_buffer`), calls `present()`, and encodes the buffer with the `png`
//! crate (plotters' own encoder only writes to a path); the caller writes the bytes.
//! [`draw_histogram`] draws onto any plotters backend.
//!
//! Hand-written here, because plotters has no such thing: the per-pixel-column aggregation
//! (plotters draws every element it is given, so 20 000 one-band bars would overdraw in an
//! order-dependent way) and the greedy thinning of group labels. Both are tested against
//! brute-force references.
//!
//! ```
//! use angle_diag::angle::Direction;
//! use angle_diag::bearing::BearingGeometry;
//! use angle_diag::histogram::{build, HistogramConfig};
//! use angle_diag::matching::{match_groups, GroupExtent, MatchConfig};
//! use angle_diag::peaks::{find, PeakConfig};
//! use angle_diag::plot::{histogram_png, HistogramFigure};
//!
//! let angle: Vec<f64> = (0..36_000).map(|i| i as f64 / 100.0).collect();
//! let amp: Vec<f64> = angle.iter().map(|a| 1.0 + (a * 7.3).sin().abs()).collect();
//! let dir = vec![Direction::Forward; angle.len()];
//! let h = build(&angle, &amp, &dir, &[], &HistogramConfig::default()).unwrap();
//! let peaks = find(&h, &PeakConfig::default());
//! let angles = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0)
//!     .unwrap()
//!     .characteristic_angles_deg();
//! let groups: Vec<GroupExtent> =
//!     peaks.groups.iter().map(|g| GroupExtent::point(g.angle_deg)).collect();
//! let matching = match_groups(&groups, &angles, &[], &MatchConfig::default());
//! let fig = HistogramFigure {
//!     histogram: &h,
//!     peaks: &peaks,
//!     matching: &matching,
//!     comb_scan: None,
//!     angles,
//!     title: "example.csv".into(),
//!     subtitle: "1° bands".into(),
//! };
//! let png = histogram_png(&fig, 800, 400).unwrap();
//! assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
//! ```

use std::sync::OnceLock;

use plotters::backend::RGBPixel;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::bearing::{CharacteristicAngles, FaultKind};
use crate::comb_scan::{self, CombScan, FaultCombScan};
use crate::error::PlotError;
use crate::histogram::{AngleHistogram, BandStatistic, DIRECTION_ROWS};
use crate::matching::{MatchResult, SpacingMatch, Verdict};
use crate::peaks::PeakAnalysis;

/// Smallest figure width the layout supports, pixels.
pub const MIN_WIDTH_PX: u32 = 400;
/// Smallest figure height the layout supports, pixels.
pub const MIN_HEIGHT_PX: u32 = 250;
/// Largest figure side, pixels (an RGB buffer of 16384² is already 800 MB).
pub const MAX_SIDE_PX: u32 = 16_384;
/// Comb lines closer than this, in pixels, are not drawn: the comb would paint the plot solid.
pub const MIN_COMB_SPACING_PX: f64 = 6.0;

/// Forward and reverse histograms are drawn only when bands are at least this wide, pixels:
/// on narrower bands their band-to-band noise hides the bars.
pub const MIN_DIRECTION_BAND_PX: f64 = 8.0;

/// The font family name the embedded font is registered under.
const FONT: &str = "sans-serif";
/// DejaVu Sans; its license is in `assets/fonts/DejaVuSans-LICENSE.txt`.
static FONT_BYTES: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

const BAR: RGBColor = RGBColor(76, 114, 176);
const UNTESTED: RGBColor = RGBColor(205, 205, 205);
const SPAN: RGBColor = RGBColor(255, 183, 77);
const FLOOR: RGBColor = RGBColor(70, 70, 70);
const MARKER: RGBColor = RGBColor(25, 25, 25);
const TEXT: RGBColor = RGBColor(20, 20, 20);
const MUTED: RGBColor = RGBColor(100, 100, 100);
const AXIS: RGBColor = RGBColor(90, 90, 90);
const GRID: RGBColor = RGBColor(232, 232, 232);
const FORWARD: RGBColor = RGBColor(0, 140, 150);
const REVERSE: RGBColor = RGBColor(150, 85, 60);
const UNIDENTIFIED: RGBColor = RGBColor(200, 110, 0);
const NO_FAULT: RGBColor = RGBColor(40, 120, 60);

/// Everything the histogram figure shows.
#[derive(Debug, Clone)]
pub struct HistogramFigure<'a> {
    /// The angle-band histogram.
    pub histogram: &'a AngleHistogram,
    /// Peaks and groups found in it.
    pub peaks: &'a PeakAnalysis,
    /// Spacing matches and the groups' verdict.
    pub matching: &'a MatchResult,
    /// The comb scan ([`crate::comb_scan`]), if it ran: where the groups name no fault, the
    /// figure shows its verdict and draws its comb.
    pub comb_scan: Option<&'a CombScan>,
    /// The bearing's fault characteristic angles, degrees.
    pub angles: CharacteristicAngles,
    /// First header line, e.g. the file name. The verdict follows on the second line.
    pub title: String,
    /// Third header line, e.g. "band 800–5000 Hz · 1° bands · envelope".
    pub subtitle: String,
}

/// Pixel geometry of a drawn histogram: how data coordinates map to pixels of the drawing
/// area. plotters maps `[lo, hi]` onto the pixel interval `[a, b]` (`b` the last pixel, not one
/// past it) by `a + ⌊(b − a)·f + 10⁻³⌋`, `f` the fraction of the range; so does this.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlotGeometry {
    /// Pixels of the left and right ends of the x range.
    x_px: (i32, i32),
    /// Pixels of the bottom and top ends of the y range.
    y_px: (i32, i32),
    /// Data range on x, degrees.
    x_deg: (f64, f64),
    /// Data range on y, normalised units.
    y_range: (f64, f64),
}

impl PlotGeometry {
    #[cfg(test)]
    fn map(v: f64, lo: f64, hi: f64, (a, b): (i32, i32)) -> i32 {
        let f = (v - lo) / (hi - lo);
        let len = f64::from(b - a);
        if len >= 0.0 {
            a + (len * f + 1e-3).floor() as i32
        } else {
            a + (len * f - 1e-3).ceil() as i32
        }
    }

    #[cfg(test)]
    fn pixel_x(&self, x_deg: f64) -> i32 {
        Self::map(x_deg, self.x_deg.0, self.x_deg.1, self.x_px)
    }

    #[cfg(test)]
    fn pixel_y(&self, y: f64) -> i32 {
        Self::map(y, self.y_range.0, self.y_range.1, self.y_px)
    }
}

/// Draws the histogram figure onto a drawing area of at least
/// [`MIN_WIDTH_PX`] × [`MIN_HEIGHT_PX`]. The caller calls `present()`.
pub fn draw_histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &HistogramFigure,
) -> Result<(), PlotError> {
    draw_impl(area, fig).map(|_| ())
}

/// Renders the histogram figure and returns the encoded PNG bytes (8-bit RGB).
pub fn histogram_png(
    fig: &HistogramFigure,
    width_px: u32,
    height_px: u32,
) -> Result<Vec<u8>, PlotError> {
    let (rgb, _) = render_rgb(fig, width_px, height_px)?;
    encode_png(&rgb, width_px, height_px)
}

fn check_size(width_px: u32, height_px: u32) -> Result<(), PlotError> {
    if !(MIN_WIDTH_PX..=MAX_SIDE_PX).contains(&width_px)
        || !(MIN_HEIGHT_PX..=MAX_SIDE_PX).contains(&height_px)
    {
        return Err(PlotError::Size {
            width_px,
            height_px,
        });
    }
    Ok(())
}

/// Renders into a row-major RGB8 buffer, `present()`ed.
fn render_rgb(
    fig: &HistogramFigure,
    width_px: u32,
    height_px: u32,
) -> Result<(Vec<u8>, PlotGeometry), PlotError> {
    check_size(width_px, height_px)?;
    let mut buf = vec![255u8; width_px as usize * height_px as usize * 3];
    let geometry = {
        let backend =
            BitMapBackend::<RGBPixel>::with_buffer_and_format(&mut buf, (width_px, height_px))
                .map_err(|e| PlotError::Draw(e.to_string()))?;
        let root = backend.into_drawing_area();
        let g = draw_impl(&root, fig)?;
        root.present().map_err(draw_err)?;
        g
    };
    Ok((buf, geometry))
}

fn encode_png(rgb: &[u8], width_px: u32, height_px: u32) -> Result<Vec<u8>, PlotError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width_px, height_px);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        writer
            .finish()
            .map_err(|e| PlotError::Encode(e.to_string()))?;
    }
    Ok(out)
}

fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Registers the embedded font once per process.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw("the embedded font cannot be parsed".into()))
    }
}

/// Human name of a fault kind for labels.
fn fault_name(kind: FaultKind) -> &'static str {
    match kind {
        FaultKind::OuterRace => "outer race",
        FaultKind::InnerRace => "inner race",
        FaultKind::Ball => "ball",
    }
}

fn comb_colour(kind: FaultKind) -> RGBColor {
    match kind {
        FaultKind::OuterRace => RGBColor(214, 39, 40),
        FaultKind::InnerRace => RGBColor(120, 80, 190),
        FaultKind::Ball => RGBColor(30, 150, 60),
    }
}

/// Where the bands sit on the x axis. Normally the histogram's own origin and width; values
/// that cannot be plotted (non-finite, a width ≤ 0, an origin so large that the bands round
/// to one point) are replaced so the figure still draws, with every element placed by the
/// same axis, never outside it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BandAxis {
    origin_deg: f64,
    width_deg: f64,
    bands: usize,
}

impl BandAxis {
    fn of(h: &AngleHistogram) -> Self {
        let bands = h.len();
        let mut width_deg = h.bin_width_deg;
        if !(width_deg.is_finite() && width_deg > 0.0 && (bands as f64 * width_deg).is_finite()) {
            width_deg = 1.0;
        }
        let mut origin_deg = h.origin_deg;
        let span = bands.max(1) as f64 * width_deg;
        // Band edges must survive being added to the origin (to 1 % of a band), or bars
        // would collapse onto one another.
        let step = (origin_deg + width_deg) - origin_deg;
        if !(origin_deg.is_finite()
            && (origin_deg + span).is_finite()
            && (step - width_deg).abs() <= 0.01 * width_deg)
        {
            origin_deg = 0.0;
        }
        BandAxis {
            origin_deg,
            width_deg,
            bands,
        }
    }

    /// The x range: the band edges (one band wide when there is none).
    fn range(&self) -> (f64, f64) {
        let span = self.bands.max(1) as f64 * self.width_deg;
        (self.origin_deg, self.origin_deg + span)
    }

    fn lower(&self, k: usize) -> f64 {
        self.origin_deg + k as f64 * self.width_deg
    }

    fn centre(&self, k: usize) -> f64 {
        self.origin_deg + (k as f64 + 0.5) * self.width_deg
    }
}

/// A value fit to plot: finite and not negative.
fn clean(v: f64) -> f64 {
    if v.is_finite() {
        v.max(0.0)
    } else {
        0.0
    }
}

/// Which bands the peak test used; see the module docs for why this is exact.
fn tested_mask(h: &AngleHistogram, peaks: &PeakAnalysis) -> Vec<bool> {
    let n = h.len().min(h.counts.len());
    let wanted = peaks.bands_tested.min(n);
    if wanted == 0 {
        return vec![false; h.len()];
    }
    let mut sorted: Vec<u64> = h.counts[..n].to_vec();
    sorted.sort_unstable_by(|a, b| b.cmp(a));
    let threshold = sorted[wanted - 1].max(1);
    let mut mask: Vec<bool> = h.counts[..n].iter().map(|&c| c >= threshold).collect();
    mask.resize(h.len(), false);
    mask
}

/// One filled bar, in data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bar {
    x0: f64,
    x1: f64,
    height: f64,
    tested: bool,
}

/// The bars to draw: one per band when bands are at least two pixels wide, otherwise one or
/// two per pixel column (the maximum of the tested and of the untested bands in it).
fn bars(h: &AngleHistogram, tested: &[bool], axis: &BandAxis, plot_width_px: u32) -> Vec<Bar> {
    let n = h.len().min(h.normalised.len());
    let w = axis.width_deg;
    let x = axis.range();
    let value = |k: usize| clean(h.normalised[k]);
    let is_tested = |k: usize| tested.get(k).copied().unwrap_or(false);
    let columns = plot_width_px.max(1) as usize;
    if n * 2 <= columns {
        let band_px = columns as f64 / n.max(1) as f64;
        // A hairline gap between bars once they are wide enough to afford it.
        let gap = if band_px >= 6.0 { 0.08 * w } else { 0.0 };
        return (0..n)
            .filter(|&k| value(k) > 0.0)
            .map(|k| {
                let lo = axis.lower(k);
                Bar {
                    x0: lo + gap,
                    x1: lo + w - gap,
                    height: value(k),
                    tested: is_tested(k),
                }
            })
            .collect();
    }
    let dx = (x.1 - x.0) / columns as f64;
    let mut best = vec![[0.0f64; 2]; columns];
    for k in 0..n {
        let c = ((axis.centre(k) - x.0) / dx).floor();
        let c = if c.is_finite() {
            (c.max(0.0) as usize).min(columns - 1)
        } else {
            0
        };
        let slot = usize::from(!is_tested(k));
        best[c][slot] = best[c][slot].max(value(k));
    }
    let mut out = Vec::new();
    for (c, [t, u]) in best.into_iter().enumerate() {
        let x0 = x.0 + c as f64 * dx;
        // The bitmap backend fills [left, right) × [top, bottom): exactly pixel column c.
        let x1 = x0 + dx;
        // Grey goes first, underneath, so a tested band is never hidden by an untested one.
        if u > t {
            out.push(Bar {
                x0,
                x1,
                height: u,
                tested: false,
            });
        }
        if t > 0.0 {
            out.push(Bar {
                x0,
                x1,
                height: t,
                tested: true,
            });
        }
    }
    out
}

/// Positions `anchor + k·alpha` inside `[lo, hi]`, or `None` when there would be more than
/// `max_lines` of them (or the inputs are not usable).
fn comb_positions(anchor: f64, alpha: f64, lo: f64, hi: f64, max_lines: usize) -> Option<Vec<f64>> {
    if !(anchor.is_finite() && alpha.is_finite() && alpha > 0.0 && lo.is_finite() && hi > lo) {
        return None;
    }
    let k0 = ((lo - anchor) / alpha).ceil();
    let k1 = ((hi - anchor) / alpha).floor();
    if k1 < k0 {
        return Some(Vec::new());
    }
    if k1 - k0 + 1.0 > max_lines as f64 {
        return None;
    }
    Some(
        (k0 as i64..=k1 as i64)
            .map(|k| anchor + k as f64 * alpha)
            .collect(),
    )
}

/// The best-scoring pair for a fault kind; among equal scores the first (leftmost) pair.
fn best_match(fig: &HistogramFigure, kind: FaultKind) -> Option<SpacingMatch> {
    fig.matching
        .matches
        .iter()
        .filter(|m| m.fault == kind && m.score.is_finite())
        .fold(None, |best: Option<SpacingMatch>, m| match best {
            Some(b) if b.score >= m.score => Some(b),
            _ => Some(*m),
        })
}

/// Where each fault's comb starts: the first group of its best pair, else the first group.
fn comb_anchor(fig: &HistogramFigure, kind: FaultKind) -> Option<f64> {
    let groups = &fig.peaks.groups;
    let best = best_match(fig, kind).filter(|m| m.first < groups.len());
    match best {
        Some(m) => Some(groups[m.first].angle_deg),
        None => groups.first().map(|g| g.angle_deg),
    }
    .filter(|a| a.is_finite())
}

/// The verdict shown: the groups', or the comb scan's where the groups name no fault.
fn shown_verdict(fig: &HistogramFigure) -> Verdict {
    fig.comb_scan.map_or(fig.matching.verdict, |c| {
        comb_scan::combine(fig.matching.verdict, c)
    })
}

/// The comb scan's comb, when the verdict's fault is the scan's rather than the groups'.
fn scan_comb<'a>(fig: &HistogramFigure<'a>) -> Option<&'a FaultCombScan> {
    let fault = shown_verdict(fig).fault()?;
    if fig.matching.verdict.fault() == Some(fault) {
        return None;
    }
    fig.comb_scan?.of(fault).filter(|c| !c.teeth_deg.is_empty())
}

/// The verdict sentence and its colour.
fn verdict_line(fig: &HistogramFigure) -> (String, RGBColor) {
    let groups = fig.peaks.groups.len();
    if let Some(c) = scan_comb(fig) {
        let name = fault_name(c.fault);
        return (
            format!(
                "Verdict: {name} — faint hits on a comb {:.1}° apart (expected {:.1}°; comb scan, \
                 p = {:.3})",
                c.spacing_deg,
                fig.angles.of(c.fault),
                c.p_value
            ),
            comb_colour(c.fault),
        );
    }
    match shown_verdict(fig) {
        Verdict::None => (
            "Verdict: no fault seen — no significant peak group".to_string(),
            NO_FAULT,
        ),
        Verdict::Unidentified => {
            let detail = match groups {
                0 => String::new(),
                1 => format!(
                    " — one peak group, at {:.1}°; a spacing needs two",
                    fig.peaks.groups[0].angle_deg
                ),
                n => format!(" — {n} peak groups, no spacing decisively matches a fault"),
            };
            (
                format!("Verdict: fault present, type not identified{detail}"),
                UNIDENTIFIED,
            )
        }
        v => {
            let kind = v.fault().unwrap_or(FaultKind::OuterRace);
            let name = fault_name(kind);
            let text = match best_match(fig, kind) {
                Some(m) if m.multiple > 1 => format!(
                    "Verdict: {name} — groups {:.1}° apart (expected {} × {:.1}° = {:.1}°)",
                    m.spacing_deg,
                    m.multiple,
                    fig.angles.of(kind),
                    m.expected_deg
                ),
                Some(m) => format!(
                    "Verdict: {name} — groups {:.1}° apart (expected {:.1}°)",
                    m.spacing_deg, m.expected_deg
                ),
                None => format!("Verdict: {name}"),
            };
            (text, comb_colour(kind))
        }
    }
}

/// A font size in pixels, scaled and rounded to an even number. plotters 0.3.7 places each
/// glyph of the `ab_glyph` backend at `size / 2 + top` truncated to an integer, so at odd sizes
/// the glyphs that reach the top (digits) and those that do not (the decimal point) round
/// differently, and "33.5" reads "33·5". Even sizes make the sum exact.
fn font_px(size: f64, scale: f64) -> f64 {
    ((size * scale / 2.0).round() * 2.0).max(8.0)
}

/// The longest prefix of `text` (whole characters, with "…" appended when cut) that fits in
/// `max_px` pixels in this style.
fn fit_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle,
    max_px: u32,
) -> Result<String, PlotError> {
    let width = |t: &str| area.estimate_text_size(t, style).map(|(w, _)| w);
    if width(text).map_err(draw_err)? <= max_px {
        return Ok(text.to_string());
    }
    let chars: Vec<char> = text.chars().collect();
    // Binary search on the number of characters kept; width grows with the prefix.
    let (mut lo, mut hi) = (0usize, chars.len());
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        let candidate: String = chars[..mid].iter().chain(['…'].iter()).collect();
        if width(&candidate).map_err(draw_err)? <= max_px {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    Ok(chars[..lo].iter().chain(['…'].iter()).collect())
}

/// Scale of fonts and strokes relative to the 1200 × 600 reference layout.
fn layout_scale(width_px: u32, height_px: u32) -> f64 {
    (f64::from(width_px) / 1200.0)
        .min(f64::from(height_px) / 600.0)
        .clamp(0.5, 4.0)
}

fn draw_impl<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &HistogramFigure,
) -> Result<PlotGeometry, PlotError> {
    ensure_font()?;
    let (width_px, height_px) = area.dim_in_pixel();
    check_size(width_px, height_px)?;
    let s = layout_scale(width_px, height_px);
    let px = |v: f64| (v * s).round() as i32;
    let font = |size: f64| (FONT, font_px(size, s)).into_font();

    area.fill(&WHITE).map_err(draw_err)?;
    let (header, body) = area.split_vertically(px(88.0));
    let legend_w = px(270.0).min(width_px as i32 / 3);
    let (chart_area, legend_area) = body.split_horizontally(width_px as i32 - legend_w);

    // Header: title, verdict, subtitle, each cut to the width with an ellipsis.
    let (verdict, verdict_colour) = verdict_line(fig);
    let left = px(16.0);
    let room = (width_px as i32 - 2 * left).max(1) as u32;
    let lines = [
        (fig.title.as_str(), font(22.0).color(&TEXT), px(10.0)),
        (
            verdict.as_str(),
            font(18.0).color(&verdict_colour),
            px(38.0),
        ),
        (fig.subtitle.as_str(), font(16.0).color(&MUTED), px(64.0)),
    ];
    for (text, style, y) in lines {
        let text = fit_text(&header, text, &style, room)?;
        header
            .draw_text(&text, &style, (left, y))
            .map_err(draw_err)?;
    }

    let h = fig.histogram;
    let axis = BandAxis::of(h);
    let x = axis.range();
    let y_top = h.normalised.iter().map(|&v| clean(v)).fold(1.0, f64::max) * 1.16;
    let span = x.1 - x.0;
    let step = span / 10.0;
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil().clamp(1.0, 6.0) as usize
    };
    let x_fmt = move |v: &f64| format!("{v:.decimals$}");
    let y_fmt = |v: &f64| format!("{v:.1}");

    let mut chart = ChartBuilder::on(&chart_area)
        .margin_left(px(8.0))
        .margin_right(px(20.0))
        .margin_top(px(26.0))
        .margin_bottom(px(6.0))
        .x_label_area_size(px(54.0))
        .y_label_area_size(px(76.0))
        .build_cartesian_2d(x.0..x.1, 0.0..y_top)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .max_light_lines(0)
        .bold_line_style(GRID.stroke_width(px(1.0).max(1) as u32))
        .axis_style(AXIS.stroke_width(px(1.0).max(1) as u32))
        .x_labels(10)
        .y_labels(7)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(font(14.0).color(&TEXT))
        .axis_desc_style(font(16.0).color(&TEXT))
        .x_desc("Shaft angle (°)")
        .y_desc(format!(
            "Normalised {} amplitude",
            fig.histogram.statistic.label()
        ))
        .draw()
        .map_err(draw_err)?;

    let area_base = area.get_base_pixel();
    let corner_lo = chart.backend_coord(&(x.0, 0.0));
    let corner_hi = chart.backend_coord(&(x.1, y_top));
    let geometry = PlotGeometry {
        x_px: (corner_lo.0 - area_base.0, corner_hi.0 - area_base.0),
        y_px: (corner_lo.1 - area_base.1, corner_hi.1 - area_base.1),
        x_deg: x,
        y_range: (0.0, y_top),
    };
    // The number of whole pixel steps across the x range: data column c then lands on pixel
    // column c exactly (see PlotGeometry).
    let plot_w = (corner_hi.0 - corner_lo.0).max(1) as u32;
    let deg_per_px = span / f64::from(plot_w);
    let w = axis.width_deg;

    // Group spans, behind everything else.
    let groups = &fig.peaks.groups;
    chart
        .draw_series(groups.iter().filter_map(|g| {
            let first = g.peaks.first().map_or(g.angle_deg, |p| p.angle_deg);
            let last = g.peaks.last().map_or(g.angle_deg, |p| p.angle_deg);
            // At least a band and two pixels wide, so a narrow group is still seen.
            let half = 0.5 * w.max(2.0 * deg_per_px);
            let (a, b) = (first.min(last) - half, first.max(last) + half);
            // Outside the range (peaks from another histogram) nothing is drawn.
            (a < x.1 && b > x.0).then(|| {
                Rectangle::new(
                    [(a.max(x.0), 0.0), (b.min(x.1), y_top)],
                    SPAN.mix(0.28).filled(),
                )
            })
        }))
        .map_err(draw_err)?;

    // Combs: faint ones behind the bars, the verdict's on top.
    let matched = shown_verdict(fig).fault();
    let max_lines = (span / (MIN_COMB_SPACING_PX * deg_per_px)).floor().max(0.0) as usize;
    let mut comb_drawn = [false; 3];
    for (i, &kind) in FaultKind::ALL.iter().enumerate() {
        if Some(kind) == matched {
            continue;
        }
        let Some(anchor) = comb_anchor(fig, kind) else {
            continue;
        };
        let Some(lines) = comb_positions(anchor, fig.angles.of(kind), x.0, x.1, max_lines) else {
            continue;
        };
        comb_drawn[i] = true;
        let style = comb_colour(kind)
            .mix(0.55)
            .stroke_width(px(1.0).max(1) as u32);
        chart
            .draw_series(lines.into_iter().map(|at| {
                DashedPathElement::new(vec![(at, 0.0), (at, y_top)], px(6.0), px(4.0), style)
            }))
            .map_err(draw_err)?;
    }

    // Bars.
    let tested = tested_mask(h, fig.peaks);
    let bar_list = bars(h, &tested, &axis, plot_w);
    chart
        .draw_series(bar_list.iter().map(|b| {
            let colour = if b.tested { BAR } else { UNTESTED };
            Rectangle::new([(b.x0, 0.0), (b.x1, b.height)], colour.filled())
        }))
        .map_err(draw_err)?;

    // Forward and reverse histograms, same normaliser as the bars.
    let draw_directions = direction_lines_wanted(h, plot_w);
    if draw_directions {
        let norm = h.mean.iter().map(|&m| clean(m)).fold(0.0, f64::max);
        for (row, colour) in [FORWARD, REVERSE].into_iter().enumerate() {
            for run in direction_runs(h, &axis, row, norm, y_top) {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        run,
                        colour.mix(0.7).stroke_width(px(1.0).max(1) as u32),
                    )))
                    .map_err(draw_err)?;
            }
        }
    }

    // Floor.
    let floor = clean(floor_of(fig)).min(y_top);
    chart
        .draw_series(std::iter::once(DashedPathElement::new(
            vec![(x.0, floor), (x.1, floor)],
            px(9.0),
            px(6.0),
            FLOOR.stroke_width(px(1.5).max(1) as u32),
        )))
        .map_err(draw_err)?;

    // The matched comb: the groups', or the comb scan's at its fitted spacing.
    if let Some(kind) = matched {
        let i = FaultKind::ALL.iter().position(|&k| k == kind).unwrap_or(0);
        let (anchor, alpha) = match scan_comb(fig) {
            Some(c) => (c.teeth_deg.first().copied(), c.spacing_deg),
            None => (comb_anchor(fig, kind), fig.angles.of(kind)),
        };
        if let Some(lines) = anchor.and_then(|a| comb_positions(a, alpha, x.0, x.1, max_lines)) {
            comb_drawn[i] = true;
            let style = comb_colour(kind)
                .mix(0.9)
                .stroke_width(px(2.0).max(1) as u32);
            chart
                .draw_series(
                    lines
                        .into_iter()
                        .map(|at| PathElement::new(vec![(at, 0.0), (at, y_top)], style)),
                )
                .map_err(draw_err)?;
        }
    }

    // Significant peaks: a downward triangle just above the bar.
    let m = |v: f64| px(v);
    chart
        .draw_series(
            fig.peaks
                .peaks
                .iter()
                .filter(|p| (x.0..=x.1).contains(&p.angle_deg))
                .map(|p| {
                    EmptyElement::at((p.angle_deg, clean(p.amplitude).min(y_top)))
                        + Polygon::new(
                            vec![(-m(5.0), -m(13.0)), (m(5.0), -m(13.0)), (0, -m(4.0))],
                            MARKER.filled(),
                        )
                }),
        )
        .map_err(draw_err)?;

    // Group centre labels above the plot frame, dropping any that would overlap the previous
    // one. They go on the chart area, outside the plotting area, so no line runs through them.
    let label_style = font(14.0)
        .color(&TEXT)
        .pos(Pos::new(HPos::Center, VPos::Bottom));
    let chart_base = chart_area.get_base_pixel();
    let label_y = corner_hi.1 - chart_base.1 - px(4.0);
    let mut labels = Vec::new();
    for g in groups.iter().filter(|g| (x.0..=x.1).contains(&g.angle_deg)) {
        let text = format!("{:.1}°", g.angle_deg);
        let (tw, _) = chart_area
            .estimate_text_size(&text, &label_style)
            .map_err(draw_err)?;
        let cx = chart.backend_coord(&(g.angle_deg, y_top)).0 - chart_base.0;
        let half = tw as i32 / 2 + px(4.0);
        labels.push((text, cx, (cx - half, cx + half)));
    }
    labels.sort_by_key(|l| l.1);
    let extents: Vec<(i32, i32)> = labels.iter().map(|l| l.2).collect();
    for ((text, cx, _), keep) in labels.iter().zip(keep_labels(&extents)) {
        if keep {
            chart_area
                .draw_text(text, &label_style, (*cx, label_y))
                .map_err(draw_err)?;
        }
    }

    let aggregated = h.len() * 2 > plot_w as usize;
    draw_legend(
        &legend_area,
        fig,
        s,
        &comb_drawn,
        draw_directions,
        aggregated,
    )?;
    Ok(geometry)
}

/// Which labels to draw, given their pixel extents `[left, right]` in order of position:
/// greedily from the left, each label that clears the last one kept. No two kept labels
/// overlap, and every dropped label overlaps a kept one.
fn keep_labels(extents: &[(i32, i32)]) -> Vec<bool> {
    let mut last_right = i32::MIN;
    extents
        .iter()
        .map(|&(left, right)| {
            let keep = left > last_right;
            if keep {
                last_right = right;
            }
            keep
        })
        .collect()
}

/// Direction lines are drawn when the shaft moved both ways and bands are at least
/// [`MIN_DIRECTION_BAND_PX`] wide.
fn direction_lines_wanted(h: &AngleHistogram, plot_w: u32) -> bool {
    let n = h.len();
    let shape_ok = h.by_direction.dim() == (DIRECTION_ROWS.len(), n)
        && h.counts_by_direction.dim() == (DIRECTION_ROWS.len(), n);
    shape_ok
        && n >= 2
        && n as f64 * MIN_DIRECTION_BAND_PX <= f64::from(plot_w)
        && (0..DIRECTION_ROWS.len()).all(|r| h.counts_by_direction.row(r).iter().any(|&c| c > 0))
}

/// Runs of consecutive covered bands in one direction row, as polylines through band centres.
fn direction_runs(
    h: &AngleHistogram,
    axis: &BandAxis,
    row: usize,
    norm: f64,
    y_top: f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    if norm <= 0.0 {
        return runs;
    }
    let mut current = Vec::new();
    for k in 0..h.len() {
        if h.counts_by_direction[[row, k]] > 0 {
            current.push((
                axis.centre(k),
                clean(h.by_direction[[row, k]] / norm).min(y_top),
            ));
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

/// The noise floor in the figure's units. [`PeakAnalysis::floor`] is in the units of the
/// significance test, which for the pass-peak statistic is the square of the figure's.
fn floor_of(fig: &HistogramFigure) -> f64 {
    match fig.histogram.statistic {
        BandStatistic::PassPeak => fig.peaks.floor.max(0.0).sqrt(),
        _ => fig.peaks.floor,
    }
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &HistogramFigure,
    s: f64,
    comb_drawn: &[bool; 3],
    directions: bool,
    aggregated: bool,
) -> Result<(), PlotError> {
    let px = |v: f64| (v * s).round() as i32;
    let font = |size: f64| (FONT, font_px(size, s)).into_font();
    let text = font(14.0)
        .color(&TEXT)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let muted = font(14.0)
        .color(&MUTED)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let heading = font(14.0)
        .color(&MUTED)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let x0 = px(6.0);
    let sw = px(26.0);
    let tx = x0 + sw + px(10.0);
    let row = px(23.0);
    let mut y = px(18.0);
    let de = draw_err::<DB::ErrorType>;

    let swatch = |y: i32, colour: RGBAColor| {
        area.draw(&Rectangle::new(
            [(x0, y - px(6.0)), (x0 + sw, y + px(6.0))],
            colour.filled(),
        ))
    };

    area.draw_text("Bands", &heading, (x0, y)).map_err(de)?;
    y += row;
    swatch(y, BAR.to_rgba()).map_err(de)?;
    let stat = format!("{} amplitude", fig.histogram.statistic.label());
    let bar_label = if aggregated {
        format!("{stat}, max per pixel")
    } else {
        stat.to_string()
    };
    area.draw_text(&bar_label, &text, (tx, y)).map_err(de)?;
    y += row;
    swatch(y, UNTESTED.to_rgba()).map_err(de)?;
    area.draw_text("not tested (low coverage)", &text, (tx, y))
        .map_err(de)?;
    y += row;
    area.draw(&Polygon::new(
        vec![
            (x0 + sw / 2 - px(5.0), y - px(5.0)),
            (x0 + sw / 2 + px(5.0), y - px(5.0)),
            (x0 + sw / 2, y + px(4.0)),
        ],
        MARKER.filled(),
    ))
    .map_err(de)?;
    let z_thr = fig.peaks.z_threshold;
    let z_max = fig.peaks.z_threshold_max;
    let peak_label = if z_thr.is_finite() && z_max.is_finite() && z_max > z_thr + 0.005 {
        format!("significant peak (z > {z_thr:.1}–{z_max:.1})")
    } else if z_thr.is_finite() {
        format!("significant peak (z > {z_thr:.2})")
    } else {
        "significant peak".to_string()
    };
    area.draw_text(&peak_label, &text, (tx, y)).map_err(de)?;
    y += row;
    area.draw(&DashedPathElement::new(
        vec![(x0, y), (x0 + sw, y)],
        px(7.0),
        px(4.0),
        FLOOR.stroke_width(px(1.5).max(1) as u32),
    ))
    .map_err(de)?;
    area.draw_text(
        &format!("floor: median, {:.2}", clean(floor_of(fig))),
        &text,
        (tx, y),
    )
    .map_err(de)?;
    y += row;
    swatch(y, SPAN.mix(0.35)).map_err(de)?;
    area.draw_text("peak group, centre on top", &text, (tx, y))
        .map_err(de)?;
    if directions {
        for (label, colour) in [
            ("forward pass only", FORWARD),
            ("reverse pass only", REVERSE),
        ] {
            y += row;
            area.draw(&PathElement::new(
                vec![(x0, y), (x0 + sw, y)],
                colour.stroke_width(px(1.5).max(1) as u32),
            ))
            .map_err(de)?;
            area.draw_text(label, &text, (tx, y)).map_err(de)?;
        }
    }

    y += row + px(8.0);
    area.draw_text("Characteristic angles", &heading, (x0, y))
        .map_err(de)?;
    let matched = shown_verdict(fig).fault();
    for (i, &kind) in FaultKind::ALL.iter().enumerate() {
        y += row;
        let colour = comb_colour(kind);
        let strong = Some(kind) == matched;
        if strong {
            area.draw(&PathElement::new(
                vec![(x0, y), (x0 + sw, y)],
                colour.stroke_width(px(2.5).max(1) as u32),
            ))
            .map_err(de)?;
        } else {
            area.draw(&DashedPathElement::new(
                vec![(x0, y), (x0 + sw, y)],
                px(6.0),
                px(4.0),
                colour.mix(0.6).stroke_width(px(1.5).max(1) as u32),
            ))
            .map_err(de)?;
        }
        let mut label = format!("{} {:.1}°", fault_name(kind), fig.angles.of(kind));
        if strong {
            label.push_str("  (matched)");
        }
        if !comb_drawn[i] && !fig.peaks.groups.is_empty() {
            label.push_str("  (too dense)");
        }
        area.draw_text(&label, &text, (tx, y)).map_err(de)?;
    }

    if !fig.matching.scores.is_empty() && fig.peaks.groups.len() >= 2 {
        y += row + px(8.0);
        area.draw_text("Match scores", &heading, (x0, y))
            .map_err(de)?;
        for sc in &fig.matching.scores {
            y += row;
            let pairs = match sc.pairs_within_tolerance {
                1 => "1 pair".to_string(),
                n => format!("{n} pairs"),
            };
            area.draw_text(
                &format!(
                    "{} {:.2}  ({pairs} in tolerance)",
                    fault_name(sc.fault),
                    sc.score
                ),
                &muted,
                (x0, y),
            )
            .map_err(de)?;
        }
    }

    y += row + px(8.0);
    let groups = match fig.peaks.groups.len() {
        1 => "1 group".to_string(),
        n => format!("{n} groups"),
    };
    area.draw_text(
        &format!(
            "{} of {} bands tested · {groups}",
            fig.peaks.bands_tested.min(fig.histogram.len()),
            fig.histogram.len(),
        ),
        &muted,
        (x0, y),
    )
    .map_err(de)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::Direction;
    use crate::bearing::BearingGeometry;
    use crate::histogram::{build, HistogramConfig};
    use crate::matching::{match_groups, GroupExtent, MatchConfig};
    use crate::peaks::{find, PeakConfig};
    use ndarray::Array2;

    const W: u32 = 1200;
    const H: u32 = 600;

    /// Deterministic uniform numbers in [0, 1) (a 64-bit LCG).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn paper_angles() -> CharacteristicAngles {
        BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0)
            .unwrap()
            .characteristic_angles_deg()
    }

    /// Everything a figure borrows.
    struct Case {
        h: AngleHistogram,
        peaks: PeakAnalysis,
        matching: MatchResult,
    }

    impl Case {
        fn new(h: AngleHistogram) -> Self {
            let peaks = find(&h, &PeakConfig::default());
            let groups: Vec<GroupExtent> = peaks
                .groups
                .iter()
                .map(|g| GroupExtent::point(g.angle_deg))
                .collect();
            let matching = match_groups(&groups, &paper_angles(), &[], &MatchConfig::default());
            Case { h, peaks, matching }
        }

        fn figure(&self) -> HistogramFigure<'_> {
            HistogramFigure {
                histogram: &self.h,
                peaks: &self.peaks,
                matching: &self.matching,
                comb_scan: None,
                angles: paper_angles(),
                title: "synthetic-oscillation.csv".into(),
                subtitle: "band 800–5000 Hz · 1° bands · envelope".into(),
            }
        }
    }

    /// An oscillating shaft (0–300°, several cycles) with noise and, at each `(angle, height)`,
    /// a hit one degree wide: the paper's Fig. 17 situation.
    fn oscillating(hits: &[(f64, f64)], seed: u64) -> AngleHistogram {
        let mut rng = Lcg(seed);
        let n = 240_000;
        let cycles = 6.0;
        let mut angle = Vec::with_capacity(n);
        let mut amp = Vec::with_capacity(n);
        let mut dir = Vec::with_capacity(n);
        for i in 0..n {
            let phase = std::f64::consts::TAU * cycles * i as f64 / n as f64;
            let a = 150.0 - 150.0 * phase.cos();
            let speed = phase.sin();
            angle.push(a);
            dir.push(if speed.abs() < 0.02 {
                Direction::Dwell
            } else if speed > 0.0 {
                Direction::Forward
            } else {
                Direction::Reverse
            });
            let mut x = rng.next();
            for &(at, height) in hits {
                if (a - at).abs() < 0.5 {
                    x += height;
                }
            }
            amp.push(x);
        }
        build(&angle, &amp, &dir, &[], &HistogramConfig::default()).unwrap()
    }

    /// Entry and exit 6° apart at three outer-race positions, 102° apart.
    fn outer_race_case() -> Case {
        let hits = [
            (30.5, 0.35),
            (36.5, 0.45),
            (132.5, 0.4),
            (138.5, 0.35),
            (234.5, 0.3),
            (240.5, 0.4),
        ];
        Case::new(oscillating(&hits, 11))
    }

    /// A histogram built by hand from band values and counts, one direction.
    fn hand(values: &[f64], counts: &[u64]) -> AngleHistogram {
        let n = values.len();
        let mut by_direction = Array2::zeros((2, n));
        let mut counts_by_direction = Array2::zeros((2, n));
        for k in 0..n {
            by_direction[[0, k]] = values[k];
            counts_by_direction[[0, k]] = counts[k];
        }
        AngleHistogram {
            origin_deg: 0.0,
            bin_width_deg: 1.0,
            mean: values.to_vec(),
            normalised: values.to_vec(),
            counts: counts.to_vec(),
            by_direction,
            counts_by_direction,
            passes: vec![1; n],
            statistic: BandStatistic::Mean,
            terms: counts.iter().map(|&c| c as f64).collect(),
            test: values.to_vec(),
            trimmed: Vec::new(),
            trimmed_terms: Vec::new(),
            trimmed_two: Vec::new(),
            trimmed_two_terms: Vec::new(),
        }
    }

    fn pixel(buf: &[u8], x: i32, y: i32) -> [u8; 3] {
        let i = (y as usize * W as usize + x as usize) * 3;
        [buf[i], buf[i + 1], buf[i + 2]]
    }

    fn rgb(c: RGBColor) -> [u8; 3] {
        [c.0, c.1, c.2]
    }

    fn non_white_fraction(buf: &[u8]) -> f64 {
        let non_white = buf.chunks(3).filter(|p| p != &[255, 255, 255]).count();
        non_white as f64 / (buf.len() / 3) as f64
    }

    #[test]
    fn bars_stand_where_the_histogram_has_mass_and_nowhere_else() {
        // Alternating full and empty bands; no peak can be significant among so few.
        let values: Vec<f64> = (0..60)
            .map(|k| {
                if k % 2 == 0 {
                    0.6 + 0.004 * k as f64
                } else {
                    0.0
                }
            })
            .collect();
        let counts: Vec<u64> = (0..60).map(|k| if k % 2 == 0 { 100 } else { 0 }).collect();
        let case = Case::new(hand(&values, &counts));
        let (buf, g) = render_rgb(&case.figure(), W, H).unwrap();
        assert!(non_white_fraction(&buf) > 0.05);
        let y = g.pixel_y(0.2);
        for (k, &v) in values.iter().enumerate().take(50).skip(10) {
            let x = g.pixel_x(case.h.centre_deg(k));
            let p = pixel(&buf, x, y);
            if k % 2 == 0 {
                assert_eq!(p, rgb(BAR), "band {k} should have a bar");
                // Above the bar's top there is no bar.
                let above = pixel(&buf, x, g.pixel_y(v + 0.05));
                assert_ne!(above, rgb(BAR), "band {k}: bar too tall");
            } else {
                assert_ne!(p, rgb(BAR), "band {k} is empty but has a bar");
            }
        }
    }

    #[test]
    fn poorly_covered_bands_are_grey() {
        let values = vec![0.5; 80];
        let mut counts = vec![400u64; 80];
        counts[40] = 5; // far below a quarter of the median count
        let case = Case::new(hand(&values, &counts));
        assert_eq!(case.peaks.bands_tested, 79);
        let (buf, g) = render_rgb(&case.figure(), W, H).unwrap();
        let y = g.pixel_y(0.2);
        assert_eq!(
            pixel(&buf, g.pixel_x(case.h.centre_deg(40)), y),
            rgb(UNTESTED)
        );
        assert_eq!(pixel(&buf, g.pixel_x(case.h.centre_deg(20)), y), rgb(BAR));
    }

    #[test]
    fn title_region_holds_text_only_when_there_is_a_title() {
        let case = outer_race_case();
        let dark_in_title_strip = |title: &str| {
            let mut fig = case.figure();
            fig.title = title.into();
            let (buf, _) = render_rgb(&fig, W, H).unwrap();
            // The title line occupies roughly y 10–34 at 1200 × 600.
            (0..34)
                .flat_map(|y| (0..W as i32 / 2).map(move |x| (x, y)))
                .filter(|&(x, y)| pixel(&buf, x, y).iter().all(|&c| c < 110))
                .count()
        };
        assert!(dark_in_title_strip("synthetic-oscillation.csv") > 200);
        assert_eq!(dark_in_title_strip(""), 0);
    }

    #[test]
    fn a_long_title_is_cut_to_the_width() {
        let case = outer_race_case();
        let mut fig = case.figure();
        fig.title = "very-long-recording-name-".repeat(20);
        let (buf, _) = render_rgb(&fig, W, H).unwrap();
        // Nothing of the title in the last 10 px of the image's width.
        let dark_at_right_edge = (0..34)
            .flat_map(|y| (W as i32 - 10..W as i32).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(&buf, x, y).iter().all(|&c| c < 110))
            .count();
        assert_eq!(dark_at_right_edge, 0);
        let dark_left_half = (0..34)
            .flat_map(|y| (0..W as i32 / 2).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(&buf, x, y).iter().all(|&c| c < 110))
            .count();
        assert!(dark_left_half > 500);
    }

    #[test]
    fn outer_race_case_is_diagnosed_and_its_comb_drawn_through_the_groups() {
        let case = outer_race_case();
        assert_eq!(case.matching.verdict, Verdict::OuterRace);
        assert_eq!(case.peaks.groups.len(), 3);
        let (text, colour) = verdict_line(&case.figure());
        assert!(
            text.starts_with("Verdict: outer race — groups 102.0° apart"),
            "{text}"
        );
        assert!(text.contains("(expected 102.0°)"), "{text}");
        assert_eq!(colour, comb_colour(FaultKind::OuterRace));

        let (buf, g) = render_rgb(&case.figure(), W, H).unwrap();
        // The strong comb passes through every group centre, above the bars and the labels'
        // strip lies higher still.
        let y = g.pixel_y(1.04);
        for grp in &case.peaks.groups {
            let [r, gr, b] = pixel(&buf, g.pixel_x(grp.angle_deg), y);
            assert!(r > 180 && gr < 110 && b < 110, "{:?}", [r, gr, b]);
        }
        // Half-way between two comb lines there is no red.
        let between = 0.5 * (case.peaks.groups[0].angle_deg + case.peaks.groups[1].angle_deg);
        let [r, gr, _] = pixel(&buf, g.pixel_x(between), y);
        assert!(!(r > 180 && gr < 110));
    }

    #[test]
    fn verdict_lines_for_the_other_outcomes() {
        let none = Case::new(oscillating(&[], 5));
        assert_eq!(none.matching.verdict, Verdict::None);
        assert!(verdict_line(&none.figure()).0.contains("no fault seen"));
        let one = Case::new(oscillating(&[(100.5, 0.5)], 5));
        assert_eq!(one.peaks.groups.len(), 1);
        let (text, _) = verdict_line(&one.figure());
        assert!(text.contains("one peak group, at 100.5°"), "{text}");
    }

    /// Where the groups name no fault and the comb scan does, the figure shows the scan's
    /// verdict and draws its comb through the scan's teeth, at the scan's spacing.
    #[test]
    fn a_comb_scan_verdict_is_shown_and_its_comb_drawn() {
        let none = Case::new(oscillating(&[], 5));
        assert_eq!(none.matching.verdict, Verdict::None);
        let ball = |significant| FaultCombScan {
            fault: FaultKind::Ball,
            score: 12.0,
            spacing_deg: 42.0,
            teeth_deg: vec![20.5, 62.5, 104.5, 146.5],
            permutations: 999,
            p_value: if significant { 0.001 } else { 0.4 },
            standardised: 6.0,
            significant,
            skipped: None,
        };
        let scan = |significant: bool| {
            let other = |fault| FaultCombScan {
                fault,
                score: 0.0,
                teeth_deg: Vec::new(),
                p_value: 1.0,
                standardised: 0.0,
                significant: false,
                ..ball(false)
            };
            CombScan {
                faults: vec![
                    other(FaultKind::OuterRace),
                    other(FaultKind::InnerRace),
                    ball(significant),
                ],
                decisive: significant.then_some(FaultKind::Ball),
                any_significant: significant,
                p_threshold: 0.01 / 3.0,
                decisive_margin: 2.0,
            }
        };
        let decisive = scan(true);
        let fig = HistogramFigure {
            comb_scan: Some(&decisive),
            ..none.figure()
        };
        let (text, colour) = verdict_line(&fig);
        assert!(
            text.contains("ball") && text.contains("comb scan"),
            "{text}"
        );
        assert_eq!(colour, comb_colour(FaultKind::Ball));
        // The comb is drawn solid in the ball's colour at the teeth, not between them.
        let (buf, g) = render_rgb(&fig, 1200, 600).unwrap();
        let y = (g.y_px.0 + g.y_px.1) / 2;
        let is_ball = |x: f64| {
            let [r, gr, b] = pixel(&buf, g.pixel_x(x), y);
            let c = comb_colour(FaultKind::Ball);
            (i32::from(r) - i32::from(c.0)).abs() < 40
                && (i32::from(gr) - i32::from(c.1)).abs() < 40
                && (i32::from(b) - i32::from(c.2)).abs() < 40
        };
        assert!(is_ball(104.5) && is_ball(146.5));
        assert!(!is_ball(125.5));
        // A scan that is not significant changes nothing; nor does no scan.
        let quiet = scan(false);
        for fig in [
            HistogramFigure {
                comb_scan: Some(&quiet),
                ..none.figure()
            },
            none.figure(),
        ] {
            assert!(verdict_line(&fig).0.contains("no fault seen"));
        }
    }

    #[test]
    fn png_bytes_decode_to_the_rendered_image() {
        let case = outer_race_case();
        let fig = case.figure();
        let bytes = histogram_png(&fig, 900, 450).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut decoded = vec![0u8; reader.output_buffer_size()];
        let info = reader.next_frame(&mut decoded).unwrap();
        assert_eq!((info.width, info.height), (900, 450));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let (raw, _) = render_rgb(&fig, 900, 450).unwrap();
        assert!(decoded[..info.buffer_size()] == raw[..]);
    }

    #[test]
    fn unsupported_sizes_are_errors() {
        let case = outer_race_case();
        for (w, h) in [(0, 600), (1200, 0), (100, 100), (MAX_SIDE_PX + 1, 600)] {
            assert!(matches!(
                histogram_png(&case.figure(), w, h),
                Err(PlotError::Size { width_px, height_px }) if (width_px, height_px) == (w, h)
            ));
        }
    }

    #[test]
    fn degenerate_inputs_render_without_panicking() {
        let cases = [
            hand(&[], &[]),
            hand(&[1.0], &[10]),
            hand(&[0.0; 50], &[10; 50]),
            hand(&[f64::NAN, 1.0, f64::INFINITY, -3.0], &[10; 4]),
        ];
        for h in cases {
            let case = Case::new(h);
            let fig = case.figure();
            let (buf, _) = render_rgb(&fig, W, H).unwrap();
            assert!(non_white_fraction(&buf) > 0.01);
            histogram_png(&fig, 640, 320).unwrap();
        }
        // Peaks and matches from another histogram: indices out of range must be ignored.
        let big = outer_race_case();
        let small = hand(&[0.5; 3], &[10; 3]);
        let mut fig = big.figure();
        fig.histogram = &small;
        render_rgb(&fig, W, H).unwrap();
        // Origins so far out that bands round together, and non-finite settings.
        for origin in [1e17, 1e300, -f64::MAX] {
            let mut far = hand(&[0.5, 0.9, 0.4], &[10; 3]);
            far.origin_deg = origin;
            let axis = BandAxis::of(&far);
            assert_eq!(axis.origin_deg, 0.0, "{origin}");
            let case = Case::new(far);
            render_rgb(&case.figure(), W, H).unwrap();
        }
        let mut near = hand(&[0.5; 3], &[10; 3]);
        near.origin_deg = 1e12;
        assert_eq!(BandAxis::of(&near).origin_deg, 1e12);
        let mut odd = hand(&[0.5; 5], &[10; 5]);
        odd.origin_deg = f64::NAN;
        odd.bin_width_deg = 0.0;
        let case = Case::new(odd);
        render_rgb(&case.figure(), W, H).unwrap();
    }

    #[test]
    fn twenty_thousand_bands_keep_one_band_spikes_visible() {
        // One-way rotation over 20 000°, ten samples per band, five single-band spikes at
        // irregular places.
        let spikes = [1234.5, 5555.5, 9876.5, 14321.5, 18888.5];
        let mut rng = Lcg(3);
        let n = 200_000;
        let angle: Vec<f64> = (0..n).map(|i| i as f64 * 20_000.0 / n as f64).collect();
        let amp: Vec<f64> = angle
            .iter()
            .map(|&a| {
                let hit = spikes.iter().any(|&s| (a - s).abs() < 0.5);
                rng.next() + if hit { 3.0 } else { 0.0 }
            })
            .collect();
        let dir = vec![Direction::Forward; n];
        let h = build(&angle, &amp, &dir, &[], &HistogramConfig::default()).unwrap();
        assert_eq!(h.len(), 20_000);
        let case = Case::new(h);
        let (buf, g) = render_rgb(&case.figure(), W, H).unwrap();
        if let Ok(dir) = std::env::var("ANGLE_DIAG_PLOT_OUT") {
            let png = encode_png(&buf, W, H).unwrap();
            std::fs::write(format!("{dir}/plot-twenty-thousand-bands.png"), png).unwrap();
        }
        for &s in &spikes {
            let x = g.pixel_x(s);
            let hit = (-1..=1).any(|dx| pixel(&buf, x + dx, g.pixel_y(0.9)) == rgb(BAR));
            assert!(hit, "spike at {s}° not drawn to full height");
        }
        // The noise floor (normalised ≈ 0.14) is drawn across the whole range.
        let y = g.pixel_y(0.03);
        let covered = (g.x_px.0 + 2..g.x_px.1 - 2)
            .filter(|&x| pixel(&buf, x, y) == rgb(BAR))
            .count();
        assert!(covered as f64 > 0.95 * f64::from(g.x_px.1 - g.x_px.0 - 4));
    }

    #[test]
    fn column_aggregation_matches_brute_force_maximum() {
        let mut rng = Lcg(9);
        let n = 5000;
        let values: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let counts: Vec<u64> = (0..n).map(|_| 1 + (rng.next() * 100.0) as u64).collect();
        let mut h = hand(&values, &counts);
        h.origin_deg = -17.0;
        h.bin_width_deg = 0.5;
        let tested: Vec<bool> = (0..n).map(|_| rng.next() < 0.8).collect();
        let axis = BandAxis::of(&h);
        assert_eq!(axis.range(), (-17.0, -17.0 + 2500.0));
        let x = axis.range();
        let columns = 777u32;
        let got = bars(&h, &tested, &axis, columns);
        let dx = (x.1 - x.0) / f64::from(columns);
        for c in 0..columns as usize {
            let (lo, hi) = (x.0 + c as f64 * dx, x.0 + (c + 1) as f64 * dx);
            let inside = |want: bool| {
                (0..n)
                    .filter(|&k| tested[k] == want)
                    .filter(|&k| h.centre_deg(k) >= lo && h.centre_deg(k) < hi)
                    .map(|k| values[k])
                    .fold(0.0, f64::max)
            };
            let (t, u) = (inside(true), inside(false));
            let here: Vec<&Bar> = got.iter().filter(|b| (b.x0 - lo).abs() < 1e-9).collect();
            let tested_bar = here.iter().find(|b| b.tested).map_or(0.0, |b| b.height);
            let grey_bar = here.iter().find(|b| !b.tested).map_or(0.0, |b| b.height);
            assert!((tested_bar - t).abs() < 1e-12, "column {c}");
            assert!(
                (grey_bar - if u > t { u } else { 0.0 }).abs() < 1e-12,
                "column {c}"
            );
        }
        // Few bands: one bar per non-empty band, at its edges.
        let few = hand(&[0.2, 0.0, 0.7], &[5, 0, 5]);
        let b = bars(&few, &[true, false, true], &BandAxis::of(&few), 800);
        assert_eq!(b.len(), 2);
        assert!(b[1].x0 > 2.0 && b[1].x1 < 3.0 && b[1].height == 0.7);
    }

    #[test]
    fn kept_labels_never_overlap_and_dropped_ones_would() {
        let mut rng = Lcg(17);
        for _ in 0..100 {
            let mut left = 0;
            let extents: Vec<(i32, i32)> = (0..40)
                .map(|_| {
                    left += (rng.next() * 60.0) as i32;
                    (left, left + 20 + (rng.next() * 40.0) as i32)
                })
                .collect();
            let keep = keep_labels(&extents);
            let kept: Vec<(i32, i32)> = extents
                .iter()
                .zip(&keep)
                .filter(|(_, &k)| k)
                .map(|(e, _)| *e)
                .collect();
            let overlap = |a: (i32, i32), b: (i32, i32)| a.0 <= b.1 && b.0 <= a.1;
            for i in 0..kept.len() {
                for j in i + 1..kept.len() {
                    assert!(!overlap(kept[i], kept[j]));
                }
            }
            for (e, _) in extents.iter().zip(&keep).filter(|(_, &k)| !k) {
                assert!(kept.iter().any(|&k| overlap(k, *e)));
            }
            assert!(keep[0]);
        }
    }

    #[test]
    fn comb_positions_match_brute_force() {
        let mut rng = Lcg(21);
        for _ in 0..200 {
            let anchor = rng.next() * 2000.0 - 1000.0;
            let alpha = 5.0 + rng.next() * 120.0;
            let lo = rng.next() * 1000.0 - 500.0;
            let hi = lo + rng.next() * 1500.0;
            let got = comb_positions(anchor, alpha, lo, hi, 10_000).unwrap();
            let want: Vec<f64> = (-2000..=2000)
                .map(|k| anchor + f64::from(k) * alpha)
                .filter(|&a| a >= lo && a <= hi)
                .collect();
            assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(&want) {
                assert!((a - b).abs() < 1e-9);
            }
        }
        assert!(comb_positions(0.0, 1.0, 0.0, 1000.0, 100).is_none());
        assert!(comb_positions(0.0, 0.0, 0.0, 10.0, 100).is_none());
        assert!(comb_positions(f64::NAN, 10.0, 0.0, 10.0, 100).is_none());
    }

    #[test]
    fn tested_mask_reproduces_the_peak_coverage_test() {
        // The peak stage tests a band when count ≥ max(fraction × median count, 1).
        let mut rng = Lcg(4);
        for trial in 0..20 {
            let n = 300;
            let counts: Vec<u64> = (0..n)
                .map(|k| match (rng.next() * 10.0) as u32 {
                    0 => 0,
                    1 => (rng.next() * 20.0) as u64,
                    _ => 50 + (rng.next() * 100.0) as u64 + (k % 3) as u64,
                })
                .collect();
            let values: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let h = hand(&values, &counts);
            let cfg = PeakConfig::default();
            let peaks = find(&h, &cfg);
            let mut covered: Vec<u64> = counts.iter().copied().filter(|&c| c > 0).collect();
            covered.sort_unstable();
            let median = covered[covered.len() / 2] as f64;
            let min_count = (cfg.min_coverage_fraction * median).max(1.0);
            let want: Vec<bool> = counts.iter().map(|&c| c as f64 >= min_count).collect();
            assert_eq!(tested_mask(&h, &peaks), want, "trial {trial}");
        }
    }

    /// Renders the demonstration figures; with `ANGLE_DIAG_PLOT_OUT=dir` it also writes them
    /// there as PNG, for looking at.
    #[test]
    fn example_figures() {
        let outer = outer_race_case();
        let one = Case::new(oscillating(&[(100.5, 0.5)], 5));
        let none = Case::new(oscillating(&[], 5));
        let unidentified = Case::new(oscillating(&[(60.5, 0.5), (122.5, 0.5)], 8));
        assert_eq!(unidentified.matching.verdict, Verdict::Unidentified);
        // 5° bands: wide enough for the forward and reverse lines.
        let coarse = {
            let mut rng = Lcg(2);
            let n = 120_000;
            let mut angle = Vec::new();
            let mut amp = Vec::new();
            let mut dir = Vec::new();
            for i in 0..n {
                let phase = std::f64::consts::TAU * 4.0 * i as f64 / n as f64;
                let a = 150.0 - 150.0 * phase.cos();
                angle.push(a);
                dir.push(if phase.sin() > 0.0 {
                    Direction::Forward
                } else {
                    Direction::Reverse
                });
                let hit = [47.5, 149.5, 251.5].iter().any(|&h| (a - h).abs() < 2.5);
                amp.push(rng.next() + if hit { 0.4 } else { 0.0 });
            }
            let cfg = HistogramConfig {
                bin_width_deg: 5.0,
                ..HistogramConfig::default()
            };
            Case::new(build(&angle, &amp, &dir, &[], &cfg).unwrap())
        };
        let mut sparse = oscillating(&[(30.5, 0.35), (36.5, 0.45), (132.5, 0.4)], 11);
        for k in 250..300 {
            sparse.counts[k] = 3;
        }
        let sparse = Case::new(sparse);
        let figures: [(&str, &Case, u32, u32); 7] = [
            ("outer-race", &outer, W, H),
            ("outer-race-large", &outer, 2400, 1200),
            ("outer-race-small", &outer, 640, 320),
            ("one-group", &one, W, H),
            ("no-fault", &none, W, H),
            ("unidentified", &unidentified, W, H),
            ("coarse-bands", &coarse, W, H),
        ];
        let out = std::env::var("ANGLE_DIAG_PLOT_OUT").ok();
        let crowded_hits: Vec<(f64, f64)> =
            (0..20).map(|i| (10.5 + 14.0 * i as f64, 0.4)).collect();
        let crowded = Case::new(oscillating(&crowded_hits, 6));
        let one_band = Case::new(hand(&[1.0], &[10]));
        let all_zero = Case::new(hand(&[0.0; 50], &[10; 50]));
        let extra = [
            ("sparse", &sparse, W, H),
            ("one-band", &one_band, W, H),
            ("all-zero", &all_zero, W, H),
            ("crowded", &crowded, W, H),
        ];
        for (name, case, w, h) in figures.into_iter().chain(extra) {
            let bytes = histogram_png(&case.figure(), w, h).unwrap();
            assert!(bytes.len() > 5_000, "{name}");
            if let Some(dir) = &out {
                std::fs::write(format!("{dir}/plot-{name}.png"), &bytes).unwrap();
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The band-search figure: a kurtogram-style map of the candidate bands.
// ---------------------------------------------------------------------------------------------

/// Everything the band-search figure shows.
///
/// The map has one row per kurtogram level (level 0, the whole band, at the top) and frequency
/// across; each candidate band is a cell coloured by its spectral kurtosis (a viridis scale,
/// from 0 or the smallest value up to the largest; a colour bar gives the values). Cells no
/// candidate covers (below the lowest allowed edge, above 0.45 f_s, too narrow) are light
/// grey. Bands re-scored through the pipeline are outlined and labelled with their evidence;
/// the chosen band is outlined heavily and its edges are drawn as dashed lines across all
/// levels (so the chosen band shows even when it is the wide default band, which is not a grid
/// cell).
#[derive(Debug, Clone)]
pub struct BandFigure<'a> {
    /// The band search.
    pub selection: &'a crate::band::BandSelection,
    /// First header line (e.g. the file name).
    pub title: String,
    /// Third header line.
    pub subtitle: String,
}

const CHOSEN: RGBColor = RGBColor(230, 40, 40);
const NO_CELL: RGBColor = RGBColor(225, 225, 225);

/// Viridis at nine equally spaced points (matplotlib's `viridis` colour map, van der Walt and
/// Smith, 2015), interpolated linearly; `t` is clamped to [0, 1].
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The colour scale's range: from min(0, smallest) to the largest kurtosis of the map.
fn kurtosis_range(sel: &crate::band::BandSelection) -> (f64, f64) {
    let finite = || sel.kurtogram.iter().cloned().filter(|v| v.is_finite());
    let lo = finite().fold(0.0, f64::min);
    let hi = finite().fold(f64::NEG_INFINITY, f64::max);
    if hi.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (lo, lo + 1.0)
    }
}

/// Draws the band-search figure onto a drawing area of at least
/// [`MIN_WIDTH_PX`] × [`MIN_HEIGHT_PX`]. The caller calls `present()`.
pub fn draw_band_scores<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &BandFigure,
) -> Result<(), PlotError> {
    ensure_font()?;
    let (width_px, height_px) = area.dim_in_pixel();
    check_size(width_px, height_px)?;
    let s = layout_scale(width_px, height_px);
    let px = |v: f64| (v * s).round() as i32;
    let font = |size: f64| (FONT, font_px(size, s)).into_font();
    let sel = fig.selection;
    let chosen = sel.candidates.get(sel.chosen_index);

    area.fill(&WHITE).map_err(draw_err)?;
    let (header, body) = area.split_vertically(px(88.0));
    let bar_w = px(120.0).min(width_px as i32 / 4);
    let (chart_area, bar_area) = body.split_horizontally(width_px as i32 - bar_w);

    let chosen_line = match chosen {
        Some(c) => format!(
            "Chosen band {:.0}–{:.0} Hz ({}), evidence {:.2}, spectral kurtosis {:.2}",
            c.lo_hz,
            c.hi_hz,
            match c.kind {
                crate::band::CandidateKind::Grid => format!("level {:.1}", c.level),
                crate::band::CandidateKind::WideDefault => "the wide default band".into(),
                crate::band::CandidateKind::Centred => "centred on a kurtosis peak".into(),
                crate::band::CandidateKind::AngleScreen => "from the angle screen".into(),
                crate::band::CandidateKind::HitSpectrum => "fitted to the hits' spectrum".into(),
            },
            sel.score,
            c.kurtosis
        ),
        None => "No band chosen".into(),
    };
    let runners: Vec<String> = sel
        .rescored
        .iter()
        .skip(1)
        .take(4)
        .map(|&i| {
            let c = &sel.candidates[i];
            format!(
                "{:.0}–{:.0} Hz: {:.2}",
                c.lo_hz,
                c.hi_hz,
                c.evidence.unwrap_or(0.0)
            )
        })
        .collect();
    let subtitle = if fig.subtitle.is_empty() {
        format!("runners-up (evidence): {}", runners.join(" · "))
    } else {
        format!(
            "{} · runners-up (evidence): {}",
            fig.subtitle,
            runners.join(" · ")
        )
    };
    let left = px(16.0);
    let room = (width_px as i32 - 2 * left).max(1) as u32;
    let lines = [
        (fig.title.as_str(), font(22.0).color(&TEXT), px(10.0)),
        (chosen_line.as_str(), font(18.0).color(&CHOSEN), px(38.0)),
        (subtitle.as_str(), font(16.0).color(&MUTED), px(64.0)),
    ];
    for (text, style, y) in lines {
        let text = fit_text(&header, text, &style, room)?;
        header
            .draw_text(&text, &style, (left, y))
            .map_err(draw_err)?;
    }

    // Levels with no candidate at all (narrower than allowed) are left out of the map.
    let shown: Vec<usize> = (0..sel.kurtogram.nrows().min(sel.levels.len()))
        .filter(|&r| sel.kurtogram.row(r).iter().any(|v| v.is_finite()))
        .collect();
    let rows = shown.len().max(1);
    let n = rows as f64;
    let f_max = if sel.nyquist_hz.is_finite() && sel.nyquist_hz > 0.0 {
        sel.nyquist_hz / 1000.0
    } else {
        1.0
    };
    let mut chart = ChartBuilder::on(&chart_area)
        .margin_left(px(8.0))
        .margin_right(px(16.0))
        .margin_top(px(12.0))
        .margin_bottom(px(6.0))
        .x_label_area_size(px(54.0))
        .y_label_area_size(px(76.0))
        .build_cartesian_2d(0.0..f_max, 0.0..n)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .axis_style(AXIS.stroke_width(px(1.0).max(1) as u32))
        .x_labels(12)
        .y_labels(0)
        .x_label_formatter(&|v: &f64| format!("{v:.1}"))
        .label_style(font(14.0).color(&TEXT))
        .axis_desc_style(font(16.0).color(&TEXT))
        .x_desc("Frequency (kHz)")
        .y_desc("Kurtogram level")
        .draw()
        .map_err(draw_err)?;

    // Shown row j (level sel.levels[shown[j]]) spans y in [n − j − 1, n − j]: level 0 at the
    // top.
    let (k_lo, k_hi) = kurtosis_range(sel);
    let cols = sel.kurtogram.ncols().max(1);
    let cell_khz = f_max / cols as f64;
    let mut cells = Vec::new();
    for (j, &r) in shown.iter().enumerate() {
        let y0 = n - j as f64 - 1.0;
        let mut c = 0;
        // Runs of equal cells become one rectangle (one candidate spans many columns).
        while c < cols {
            let v = sel.kurtogram[[r, c]];
            let mut e = c + 1;
            while e < cols && sel.kurtogram[[r, e]].to_bits() == v.to_bits() {
                e += 1;
            }
            let colour = if v.is_finite() {
                viridis((v - k_lo) / (k_hi - k_lo))
            } else {
                NO_CELL
            };
            cells.push(Rectangle::new(
                [(c as f64 * cell_khz, y0), (e as f64 * cell_khz, y0 + 1.0)],
                colour.filled(),
            ));
            c = e;
        }
    }
    chart.draw_series(cells).map_err(draw_err)?;
    // Thin white lines between rows, so levels read as rows.
    chart
        .draw_series((1..rows).map(|r| {
            PathElement::new(
                vec![(0.0, r as f64), (f_max, r as f64)],
                WHITE.stroke_width(px(1.0).max(1) as u32),
            )
        }))
        .map_err(draw_err)?;

    // Level labels, in the label area left of the plot.
    let chart_base = chart_area.get_base_pixel();
    let level_style = font(14.0)
        .color(&TEXT)
        .pos(Pos::new(HPos::Right, VPos::Center));
    let label_every = (rows as f64 * font_px(16.0, s) / f64::from(height_px.max(1)) * 2.0)
        .ceil()
        .max(1.0) as usize;
    for (j, &r) in shown.iter().enumerate() {
        if j % label_every != 0 {
            continue;
        }
        let level = sel.levels[r];
        let (x, y) = chart.backend_coord(&(0.0, n - j as f64 - 0.5));
        chart_area
            .draw_text(
                &format!("{level:.1}"),
                &level_style,
                (x - chart_base.0 - px(6.0), y - chart_base.1),
            )
            .map_err(draw_err)?;
    }

    // Re-scored grid candidates: outlined, labelled with their evidence.
    let row_of = |level: f64| {
        shown
            .iter()
            .position(|&r| (sel.levels[r] - level).abs() < 1e-9)
    };
    let evidence_style = font(13.0)
        .color(&WHITE)
        .pos(Pos::new(HPos::Center, VPos::Center));
    // Worst first, so the chosen band's outline (the best) is drawn on top.
    for &i in sel.rescored.iter().rev() {
        let c = &sel.candidates[i];
        let Some(r) = row_of(c.level).filter(|_| c.kind == crate::band::CandidateKind::Grid) else {
            continue;
        };
        let y0 = n - r as f64 - 1.0;
        let (a, b) = (c.lo_hz / 1000.0, c.hi_hz / 1000.0);
        let is_chosen = i == sel.chosen_index;
        let style = if is_chosen {
            CHOSEN.stroke_width(px(3.0).max(2) as u32)
        } else {
            WHITE.stroke_width(px(2.0).max(1) as u32)
        };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y0 + 1.0)],
                style,
            )))
            .map_err(draw_err)?;
        let text = format!("{:.1}", c.evidence.unwrap_or(0.0));
        let (tw, _) = chart_area
            .estimate_text_size(&text, &evidence_style)
            .map_err(draw_err)?;
        let (x0p, _) = chart.backend_coord(&(a, y0));
        let (x1p, _) = chart.backend_coord(&(b, y0));
        if (x1p - x0p) as u32 > tw + px(4.0) as u32 {
            let (cx, cy) = chart.backend_coord(&(0.5 * (a + b), y0 + 0.5));
            chart_area
                .draw_text(
                    &text,
                    &evidence_style,
                    (cx - chart_base.0, cy - chart_base.1),
                )
                .map_err(draw_err)?;
        }
    }
    // The chosen band's edges across every level.
    if let Some(c) = chosen {
        for f in [c.lo_hz / 1000.0, c.hi_hz / 1000.0] {
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    vec![(f, 0.0), (f, n)],
                    px(8.0),
                    px(5.0),
                    CHOSEN.stroke_width(px(2.0).max(1) as u32),
                )))
                .map_err(draw_err)?;
        }
    }

    // Colour bar with ticks.
    let bar_top = px(12.0) + px(4.0);
    let bar_bottom = body.dim_in_pixel().1 as i32 - px(54.0) - px(6.0);
    let bar_left = px(14.0);
    let strip = px(22.0);
    let steps = (bar_bottom - bar_top).max(1);
    for i in 0..steps {
        let t = 1.0 - f64::from(i) / f64::from(steps);
        bar_area
            .draw(&Rectangle::new(
                [(bar_left, bar_top + i), (bar_left + strip, bar_top + i + 1)],
                viridis(t).filled(),
            ))
            .map_err(draw_err)?;
    }
    bar_area
        .draw(&Rectangle::new(
            [(bar_left, bar_top), (bar_left + strip, bar_bottom)],
            AXIS.stroke_width(1),
        ))
        .map_err(draw_err)?;
    let tick_style = font(13.0)
        .color(&TEXT)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for j in 0..=4 {
        let t = f64::from(j) / 4.0;
        let y = bar_bottom - (t * f64::from(bar_bottom - bar_top)).round() as i32;
        bar_area
            .draw(&PathElement::new(
                vec![(bar_left + strip, y), (bar_left + strip + px(4.0), y)],
                AXIS.stroke_width(1),
            ))
            .map_err(draw_err)?;
        bar_area
            .draw_text(
                &format!("{:.2}", k_lo + t * (k_hi - k_lo)).replace("-0.00", "0.00"),
                &tick_style,
                (bar_left + strip + px(6.0), y),
            )
            .map_err(draw_err)?;
    }
    let title_style = font(14.0)
        .color(&TEXT)
        .pos(Pos::new(HPos::Center, VPos::Top))
        .transform(FontTransform::Rotate270);
    bar_area
        .draw_text(
            "Spectral kurtosis",
            &title_style,
            (bar_w - px(18.0), (bar_top + bar_bottom) / 2),
        )
        .map_err(draw_err)?;
    Ok(())
}

/// Renders the band-search figure and returns the encoded PNG bytes (8-bit RGB).
pub fn band_png(fig: &BandFigure, width_px: u32, height_px: u32) -> Result<Vec<u8>, PlotError> {
    check_size(width_px, height_px)?;
    let mut buf = vec![255u8; width_px as usize * height_px as usize * 3];
    {
        let backend =
            BitMapBackend::<RGBPixel>::with_buffer_and_format(&mut buf, (width_px, height_px))
                .map_err(|e| PlotError::Draw(e.to_string()))?;
        let root = backend.into_drawing_area();
        draw_band_scores(&root, fig)?;
        root.present().map_err(draw_err)?;
    }
    encode_png(&buf, width_px, height_px)
}

#[cfg(test)]
mod band_figure_tests {
    use super::*;
    use crate::band::{BandCandidate, BandSelection, CandidateKind};
    use ndarray::Array2;

    fn selection() -> BandSelection {
        // Two levels over 0–10 kHz: level 0 one band, level 1 two bands; 6 columns.
        let mut kurtogram = Array2::from_elem((3, 6), f64::NAN);
        kurtogram.row_mut(0).fill(0.1);
        for c in 0..3 {
            kurtogram[[1, c]] = 0.0;
            kurtogram[[1, c + 3]] = 2.0;
        }
        let cand = |lo_hz, hi_hz, level, kurtosis, evidence| BandCandidate {
            lo_hz,
            hi_hz,
            level,
            kurtosis,
            kurtosis_z: kurtosis * 10.0,
            evidence,
            kind: CandidateKind::Grid,
        };
        BandSelection {
            chosen: [5000.0, 9000.0],
            score: 2.5,
            chosen_index: 2,
            candidates: vec![
                cand(500.0, 9000.0, 0.0, 0.1, Some(0.5)),
                cand(500.0, 5000.0, 1.0, 0.0, None),
                cand(5000.0, 9000.0, 1.0, 2.0, Some(2.5)),
            ],
            rescored: vec![2, 0],
            false_alarm_probability: 0.005,
            levels: vec![0.0, 1.0, 1.6],
            kurtogram,
            nyquist_hz: 10_000.0,
            min_width_hz: 150.0,
        }
    }

    fn render(sel: &BandSelection, w: u32, h: u32) -> Vec<u8> {
        let fig = BandFigure {
            selection: sel,
            title: "t".into(),
            subtitle: "s".into(),
        };
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::<RGBPixel>::with_buffer_and_format(&mut buf, (w, h))
                .unwrap()
                .into_drawing_area();
            draw_band_scores(&root, &fig).unwrap();
            root.present().unwrap();
        }
        buf
    }

    fn count(buf: &[u8], c: RGBColor) -> usize {
        buf.chunks_exact(3)
            .filter(|p| p[0] == c.0 && p[1] == c.1 && p[2] == c.2)
            .count()
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(0.5), RGBColor(33, 144, 141));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
    }

    #[test]
    fn map_shows_cells_chosen_band_and_leaves_out_empty_levels() {
        let sel = selection();
        let buf = render(&sel, 800, 400);
        // The 2.0 cell (top of the scale) is a large block of the top colour; the 0.0 cell
        // of the bottom colour (the scale starts at min(0, smallest) = 0).
        let top = count(&buf, viridis(1.0));
        let bottom = count(&buf, viridis(0.0));
        assert!(top > 5000, "{top}");
        assert!(bottom > 5000, "{bottom}");
        assert!(count(&buf, CHOSEN) > 200);
        // Level 1.6 has no candidate: only two rows are drawn, so the two cells of level 1
        // fill about half the plot height each; with three rows they would be a third.
        let mut sel3 = sel.clone();
        sel3.kurtogram.row_mut(2).fill(0.1);
        let top3 = count(&render(&sel3, 800, 400), viridis(1.0));
        assert!((top as f64 / top3 as f64 - 1.5).abs() < 0.1, "{top} {top3}");
    }

    #[test]
    fn band_png_checks_its_size() {
        let sel = selection();
        let fig = BandFigure {
            selection: &sel,
            title: String::new(),
            subtitle: String::new(),
        };
        assert!(matches!(
            band_png(&fig, 10, 10),
            Err(PlotError::Size { .. })
        ));
        let png = band_png(&fig, 1200, 600).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
}
