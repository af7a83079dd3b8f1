//! Error types, one enum per layer. Each variant carries what a user needs to fix the input:
//! the file, the line and column, the bad value and what was expected.

use std::path::PathBuf;

use thiserror::Error;

/// Invalid bearing geometry.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    /// Fewer than three rolling elements.
    #[error("a bearing needs at least 3 rolling elements, got {balls}")]
    TooFewBalls {
        /// The number given.
        balls: u32,
    },
    /// Ball diameter not positive.
    #[error("ball diameter must be a positive number of mm, got {ball_diameter_mm}")]
    BallDiameter {
        /// The value given, mm.
        ball_diameter_mm: f64,
    },
    /// Pitch diameter not larger than the ball diameter.
    #[error(
        "pitch diameter ({pitch_diameter_mm} mm) must be larger than the ball diameter \
         ({ball_diameter_mm} mm)"
    )]
    PitchDiameter {
        /// Ball diameter, mm.
        ball_diameter_mm: f64,
        /// Pitch diameter, mm.
        pitch_diameter_mm: f64,
    },
    /// Contact angle outside (−90°, 90°).
    #[error("contact angle must lie strictly between -90 and 90 degrees, got {contact_angle_deg}")]
    ContactAngle {
        /// The value given, degrees.
        contact_angle_deg: f64,
    },
    /// Unknown catalogue name.
    #[error("unknown bearing '{name}'; `angle-diag bearings` lists the catalogue")]
    UnknownBearing {
        /// The name asked for.
        name: String,
    },
}

/// Failure to read a recording.
#[derive(Debug, Error)]
pub enum IngestError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read (check the path and its permissions)")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file holds no header row.
    #[error("{path}: the file is empty; expected a header row naming the columns")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A header but no data.
    #[error("{path}: has a header row but no data rows; expected one row of numbers per sample below the header")]
    NoData {
        /// The file.
        path: PathBuf,
    },
    /// The CSV parser rejected the file (invalid UTF-8 in the header, for example).
    #[error("{path}: line {line}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What the parser said.
        message: String,
    },
    /// No column with this name.
    #[error("{path}: no column named '{name}' for the {role}; the header has: {header}")]
    UnknownColumn {
        /// The file.
        path: PathBuf,
        /// Which channel it was meant to be.
        role: &'static str,
        /// The name asked for.
        name: String,
        /// The columns that exist.
        header: String,
    },
    /// Column index beyond the header.
    #[error(
        "{path}: column index {index} for the {role} is out of range; the header has {columns} \
         columns (0-based indices 0..{columns})"
    )]
    ColumnOutOfRange {
        /// The file.
        path: PathBuf,
        /// Which channel.
        role: &'static str,
        /// The index asked for.
        index: usize,
        /// How many columns exist.
        columns: usize,
    },
    /// A row with a different number of fields than the header.
    #[error("{path}: line {line}: has {found} fields, the header has {expected}; every row needs one value per header column")]
    Ragged {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Fields in the header.
        expected: usize,
        /// Fields in this row.
        found: usize,
    },
    /// A cell that is not a finite number.
    #[error("{path}: line {line}, column '{column}': expected a finite number, found '{value}'")]
    BadNumber {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Column name.
        column: String,
        /// The cell text (truncated).
        value: String,
    },
    /// Neither a time column nor a sample rate.
    #[error("{path}: no time column and no sample rate; pass --time-col NAME or --sample-rate HZ")]
    NoTimeBase {
        /// The file.
        path: PathBuf,
    },
    /// Time that does not increase.
    #[error(
        "{path}: line {line}: time {time_s} s does not increase (previous {previous_s} s); \
         sort the file or remove duplicate rows"
    )]
    TimeNotIncreasing {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// This row's time.
        time_s: f64,
        /// The previous row's time.
        previous_s: f64,
    },
    /// A sampling interval much longer than the median: samples are missing.
    #[error(
        "{path}: line {line}: a gap in time from {from_s:.6} s to {to_s:.6} s (about {missing} \
         missing samples at the median interval {median_s:.3e} s); split the file at the gap, \
         or fill it"
    )]
    TimeGap {
        /// The file.
        path: PathBuf,
        /// The line after the gap.
        line: u64,
        /// Time before the gap, s.
        from_s: f64,
        /// Time after the gap, s.
        to_s: f64,
        /// Samples missing, at the median interval.
        missing: u64,
        /// The median interval, s.
        median_s: f64,
    },
    /// Sampling that is not uniform.
    #[error(
        "{path}: line {line}: sampling interval {interval_s:.3e} s at t = {time_s:.6} s departs \
         from the median interval {median_s:.3e} s by more than {tolerance_pct}%: the sampling is \
         irregular. Resample the recording to a uniform rate, or pass --sample-rate HZ instead \
         of --time-col if only the time stamps jitter"
    )]
    IrregularSampling {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Time at the offending row.
        time_s: f64,
        /// The interval found.
        interval_s: f64,
        /// The median interval.
        median_s: f64,
        /// Allowed departure, percent.
        tolerance_pct: f64,
    },
    /// Sample rate not usable.
    #[error("sample rate must be a positive number of Hz, got {sample_rate_hz}")]
    BadSampleRate {
        /// Value given.
        sample_rate_hz: f64,
    },
}

/// Invalid diagnosis settings, or a recording the diagnosis cannot work on.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DiagnoseError {
    /// Invalid geometry.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A band that cannot be realised.
    #[error(
        "band {lo_hz}:{hi_hz} Hz is not usable at a sample rate of {sample_rate_hz} Hz; it needs \
         0 < LO < HI < {nyquist_hz} Hz (the Nyquist frequency)"
    )]
    Band {
        /// Lower edge, Hz.
        lo_hz: f64,
        /// Upper edge, Hz.
        hi_hz: f64,
        /// Sample rate, Hz.
        sample_rate_hz: f64,
        /// Half the sample rate, Hz.
        nyquist_hz: f64,
    },
    /// Filter order outside 1..=10.
    #[error("filter order must be between 1 and 10, got {order}")]
    FilterOrder {
        /// Value given.
        order: usize,
    },
    /// Bin width outside the supported range.
    #[error("bin width must be between 0.1 and 10 degrees, got {bin_width_deg}")]
    BinWidth {
        /// Value given.
        bin_width_deg: f64,
    },
    /// Too few samples to filter.
    #[error(
        "the recording has {samples} samples; at least {needed} are needed to run the band-pass \
         filter: use a longer recording, or a lower --filter-order"
    )]
    TooShort {
        /// Samples present.
        samples: usize,
        /// Samples needed.
        needed: usize,
    },
    /// Channel lengths differ.
    #[error("acceleration has {accel} samples but the shaft angle has {angle}")]
    LengthMismatch {
        /// Acceleration samples.
        accel: usize,
        /// Angle samples.
        angle: usize,
    },
    /// A sample that is NaN or infinite.
    #[error("the {channel} channel holds a non-finite value at sample {index}")]
    NonFinite {
        /// Which channel.
        channel: &'static str,
        /// Sample index.
        index: usize,
    },
    /// The shaft did not move.
    #[error(
        "the shaft angle never moves (range {range_deg:.3} degrees): the shaft stood still, or \
         the angle column or its calibration is wrong"
    )]
    ShaftStill {
        /// Range of the angle, degrees.
        range_deg: f64,
    },
    /// Any other invalid setting.
    #[error("invalid setting {name} = {value}: {expected}")]
    Setting {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: String,
        /// What is expected.
        expected: &'static str,
    },
}

/// Failure to draw a figure.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The drawing backend failed.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// Encoding the PNG failed.
    #[error("cannot encode PNG: {0}")]
    Encode(String),
    /// A figure size the layout cannot work with.
    #[error(
        "figure size {width_px}x{height_px} px is not supported; the width must lie in \
         {min_w}..={max} px and the height in {min_h}..={max} px",
        min_w = crate::plot::MIN_WIDTH_PX,
        min_h = crate::plot::MIN_HEIGHT_PX,
        max = crate::plot::MAX_SIDE_PX
    )]
    Size {
        /// Width asked for, pixels.
        width_px: u32,
        /// Height asked for, pixels.
        height_px: u32,
    },
}
