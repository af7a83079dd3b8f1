//! Streaming diagnosis: the pipeline of [`crate::diagnose`] over a recording pushed in
//! chunks, in memory that does not grow with the recording.
//!
//! [`StreamDiagnoser`] takes the acceleration and the calibrated shaft angle chunk by chunk
//! (the CLI parses the CSV in chunks and pushes them; the library reads no file) and gives the
//! same [`Diagnosis`] as [`crate::diagnose::diagnose`] would on the whole recording:
//!
//! 1. **The selection prefix.** The first [`StreamConfig::selection_samples`] samples (default
//!    2²¹, 42 s at 50 kHz, 11.6 min at 3 kHz) are held in memory. On them run the stages that
//!    need a view of the whole signal: the automatic band search ([`crate::band`]), the dwell
//!    threshold (5 % of the 95th percentile of |speed|, [`crate::angle`]) and the pass-peak
//!    chunk length M (the median number of samples per band and pass,
//!    [`crate::histogram::median_samples_per_band_pass`]). A recording no longer than the prefix
//!    gets exactly the in-memory values; a longer one gets the values of its first
//!    `selection_samples` samples. The first `selection_samples` are used, not samples spread
//!    over the file, so that standard input works the same as a file. The prefix must
//!    therefore contain shaft motion: a recording that starts with a long standstill needs a
//!    larger prefix (or a fixed `--band`, which still needs motion in the prefix for the dwell
//!    threshold).
//! 2. **The stream.** Every sample, the prefix first, then flows through:
//!    - the zero-phase band-pass and the amplitude in one block FFT, overlapped by the
//!      filter's kernel, giving the amplitude of every `step`-th sample only
//!      ([`crate::spectral::BandAmplitudeStream`], [`crate::amplitude::envelope_step`]);
//!    - the angle: unwrapping with carried state ([`crate::angle::Unwrapper`], applied as the
//!      samples arrive), smoothing and speed in overlapped windows
//!      ([`crate::angle::SmoothedAngleStream`]), direction against the dwell threshold, pass
//!      segmentation ([`crate::angle::PassTracker`]);
//!    - the end guards, and the histogram ([`crate::histogram::HistogramAccumulator`]),
//!      over the picked samples (as the in-memory diagnosis reads them,
//!      [`crate::angle::ShaftAngle::decimated`]).
//!
//!    The band-pass and envelope run on the caller's thread; the angle smoothing, direction,
//!    passes and the accumulators on a second thread ([`StreamConfig::threads`]), fed the
//!    envelope and the unwrapped angles through a bounded channel, so the two halves of the
//!    work overlap on two cores. Each stage still takes its samples in order, so the diagnosis is bit for bit the
//!    one of a single thread.
//! 3. **The tail.** Peaks, matching and the explanation run on the finished histogram, in the
//!    same function as the in-memory diagnosis.
//!
//! The median speed in the motion summary is taken from a histogram of |speed| in bins of
//! 2⁻¹⁰ ≈ 0.1 % (relative, read off the numbers' bits), so it is exact to 0.05 %.
//!
//! # Memory
//! The prefix (two `f64` per sample: 32 MiB by default) plus the band search on it, then a
//! few chunks of samples in the stages, a few numbers per band of angle traversed, and the
//! pass-peak samples of the bands the shaft is in. None of it grows with the recording.
//!
//! ```
//! use angle_diag::diagnose::{diagnose, BandChoice, DiagnoseConfig};
//! use angle_diag::stream::{StreamConfig, StreamDiagnoser};
//! use angle_diag::synth::{generate, MotionProfile, SynthConfig};
//!
//! let synth = SynthConfig {
//!     profile: MotionProfile::Trapezoidal { speed_rpm: 6.0, stroke_s: 4.0, dwell_s: 1.0, ramp_s: 0.0 },
//!     duration_s: 10.0,
//!     sample_rate_hz: 5000.0,
//!     resonance_hz: 1500.0,
//!     ..SynthConfig::default()
//! };
//! let rec = generate(&synth).unwrap().recording;
//! let mut cfg = DiagnoseConfig::new(synth.geometry);
//! cfg.band = BandChoice::Fixed { lo_hz: 1000.0, hi_hz: 2000.0 };
//! let stream = StreamConfig { chunk_samples: 4096, ..StreamConfig::default() };
//! let mut s = StreamDiagnoser::new(rec.sample_rate_hz, &cfg, &stream).unwrap();
//! for (a, g) in rec.accel.chunks(1000).zip(rec.shaft_angle_deg.chunks(1000)) {
//!     s.push(a, g).unwrap();
//! }
//! let streamed = s.finish().unwrap();
//! assert_eq!(streamed.verdict, diagnose(&rec, &cfg).unwrap().verdict);
//! ```

use std::sync::mpsc;

use crate::amplitude::envelope_step;
use crate::angle::{self, classify, Direction, PassTracker, SmoothedAngleStream, Unwrapper};
use crate::consistency::ConsistencyAccumulator;
use crate::diagnose::{
    check_settings, choose_band, conclude, end_guard_samples, mark_end_guards, order_accumulator,
    pass_peak_independence, peak_config, resolve_band, BandOutcome, DiagnoseConfig, Diagnosis,
    MotionStats,
};
use crate::error::DiagnoseError;
use crate::filter::butterworth_bandpass;
use crate::histogram::{median_samples_per_band_pass, HistogramAccumulator};
use crate::order::OrderAccumulator;
use crate::peaks::PeakConfig;
use crate::spectral::BandAmplitudeStream;

/// Settings of the streaming diagnosis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamConfig {
    /// Samples per chunk of the filter and angle stages (each stage raises it to four of its
    /// overlaps). Default 2¹⁸ = 262 144.
    pub chunk_samples: usize,
    /// Samples at the start of the recording on which the band is chosen and the dwell
    /// threshold and pass-peak chunk length are measured (see the module docs). Default 2²¹.
    pub selection_samples: usize,
    /// Threads of the stream, capped at the cores available: 1 runs every stage on the
    /// caller's thread; 2 runs the accumulators on a thread of their own, beside the signal
    /// stages (see the module docs). The diagnosis is the same with either. (The band search
    /// shares its candidates out over the cores in any case, with the same result.) Default 2.
    pub threads: usize,
}

impl Default for StreamConfig {
    fn default() -> Self {
        Self {
            chunk_samples: 1 << 18,
            selection_samples: 1 << 21,
            threads: crate::parallel::MAX_THREADS,
        }
    }
}

/// A buffer of a stream that hands out windows: a core of `core` samples with `margin`
/// samples of context on each side (clipped at the record's start and, once the stream has
/// ended, at its end). Shared by the streaming stages.
#[derive(Debug, Clone)]
pub struct OverlapBuffer {
    core: usize,
    margin: usize,
    buf: Vec<f64>,
    buf_start: usize,
    written: usize,
}

/// One window of an [`OverlapBuffer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First sample of the window (stream index).
    pub start: usize,
    /// Samples in the window.
    pub len: usize,
    /// Offset of the core in the window.
    pub core_offset: usize,
    /// Samples in the core.
    pub core_len: usize,
}

impl OverlapBuffer {
    /// Windows of `core` samples (at least 1) with `margin` samples of context.
    pub fn new(core: usize, margin: usize) -> Self {
        Self {
            core: core.max(1),
            margin,
            buf: Vec::new(),
            buf_start: 0,
            written: 0,
        }
    }

    /// Appends samples.
    pub fn push(&mut self, x: &[f64]) {
        self.buf.extend_from_slice(x);
    }

    /// The next window whose core can be computed: one with its full right context, or, at
    /// the end of the stream (`eof`), the rest.
    pub fn next_window(&self, eof: bool) -> Option<Window> {
        self.window_from(self.written, eof)
    }

    fn window_from(&self, written: usize, eof: bool) -> Option<Window> {
        let total = self.buf_start + self.buf.len();
        if written >= total {
            return None;
        }
        let start = written.saturating_sub(self.margin);
        let core_end = written + self.core;
        let end = if core_end + self.margin <= total {
            core_end + self.margin
        } else if eof {
            total
        } else {
            return None;
        };
        Some(Window {
            start,
            len: end - start,
            core_offset: written - start,
            core_len: core_end.min(total) - written,
        })
    }

    /// The samples of a window.
    pub fn slice(&self, w: &Window) -> &[f64] {
        &self.buf[w.start - self.buf_start..w.start - self.buf_start + w.len]
    }

    /// Marks a window's core as done and drops the samples no later window needs.
    pub fn consume(&mut self, w: &Window) {
        self.written = w.start + w.core_offset + w.core_len;
        let keep_from = self.written.saturating_sub(self.margin);
        if keep_from > self.buf_start {
            self.buf.drain(..keep_from - self.buf_start);
            self.buf_start = keep_from;
        }
    }
}

/// The median of positive numbers from a histogram in log-spaced bins of 2⁻¹⁰ (0.098 %):
/// constant memory, exact to half a bin (0.049 %). A number's bin is read off its bits, the
/// exponent and the top 10 bits of the mantissa, which order positive doubles as their values
/// do, so no logarithm is taken per sample.
#[derive(Debug, Clone)]
struct LogMedian {
    counts: Vec<u64>,
}

/// Mantissa bits kept in a [`LogMedian`] bin index.
const LOG_MEDIAN_MANTISSA_BITS: u32 = 10;
/// Smallest and largest binary exponent binned (2⁻³⁰ ≈ 10⁻⁹, 2⁴⁰ ≈ 10¹²); numbers outside
/// go into the end bins.
const LOG_MEDIAN_MIN_EXP: i64 = -30;
const LOG_MEDIAN_MAX_EXP: i64 = 40;
const LOG_MEDIAN_BINS: usize =
    ((LOG_MEDIAN_MAX_EXP - LOG_MEDIAN_MIN_EXP) as usize) << LOG_MEDIAN_MANTISSA_BITS;
const LOG_MEDIAN_SHIFT: u32 = 52 - LOG_MEDIAN_MANTISSA_BITS;
/// The bits, shifted, of the smallest binned number 2^LOG_MEDIAN_MIN_EXP.
const LOG_MEDIAN_FIRST: i64 = (LOG_MEDIAN_MIN_EXP + 1023) << LOG_MEDIAN_MANTISSA_BITS;

impl LogMedian {
    fn new() -> Self {
        Self {
            counts: vec![0; LOG_MEDIAN_BINS],
        }
    }

    #[inline]
    fn push(&mut self, v: f64) {
        // Positive doubles (and +0) order as their bits; negatives are not pushed.
        let k = (v.abs().to_bits() >> LOG_MEDIAN_SHIFT) as i64 - LOG_MEDIAN_FIRST;
        self.counts[k.clamp(0, LOG_MEDIAN_BINS as i64 - 1) as usize] += 1;
    }

    /// The value of rank `total / 2` (as the in-memory median picks it), at its bin's centre.
    fn median(&self) -> f64 {
        // The count of numbers is summed here, not kept per push.
        let total: u64 = self.counts.iter().sum();
        if total == 0 {
            return 0.0;
        }
        let rank = total / 2;
        let mut seen = 0;
        for (k, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen > rank {
                let edge = |k: usize| {
                    f64::from_bits(((k as i64 + LOG_MEDIAN_FIRST) as u64) << LOG_MEDIAN_SHIFT)
                };
                return 0.5 * (edge(k) + edge(k + 1));
            }
        }
        0.0
    }
}

/// The stages after the prefix: the signal stages, which run on their own thread, and the
/// accumulators they feed.
struct Running {
    upstream: Upstream,
    sink: SinkRunner,
    /// An emptied batch to fill next.
    spare: Batch,
}

/// The stages that turn pushed samples into amplitudes: each carries its state from chunk
/// to chunk, so they run ahead of the [`Sink`], on another core (see
/// [`StreamDiagnoser::feed`]).
struct Upstream {
    /// Band-pass and amplitude of the picked samples in one ([`BandAmplitudeStream`]).
    band: BandAmplitudeStream,
    /// The output of the last run, for the sink.
    amp_new: Vec<f64>,
}

/// Work for the [`Sink`]: the amplitudes of one [`Upstream`] run, the unwrapped angles
/// pushed with its samples, the number of samples pushed so far, and whether the stream has
/// ended.
#[derive(Default)]
struct Batch {
    amps: Vec<f64>,
    unwrapped: Vec<f64>,
    n_total: usize,
    eof: bool,
}

/// Where the [`Sink`] runs: on the caller's thread, or on its own, fed batches through a
/// channel (bounded, so memory stays bounded) that it hands back emptied for reuse.
enum SinkRunner {
    Inline(Box<Sink>),
    Thread {
        tx: Option<mpsc::SyncSender<Batch>>,
        back: mpsc::Receiver<Batch>,
        handle: Option<std::thread::JoinHandle<Result<Sink, DiagnoseError>>>,
    },
}

/// Batches that may wait for the sink thread. The band-pass gives its output a block at a
/// time (up to 2¹⁶ samples, often fewer picked ones), so the signal stages can run a few
/// pushes ahead of the sink for the two to overlap. A batch holds at most one chunk of angles
/// (larger pushes are split), so the queue holds at most eight chunks of angles and their
/// amplitudes.
const SINK_QUEUE_BATCHES: usize = 8;

impl SinkRunner {
    fn new(sink: Sink, sample_rate_hz: f64, threads: usize) -> Self {
        if threads < 2 {
            return SinkRunner::Inline(Box::new(sink));
        }
        let (tx, rx) = mpsc::sync_channel::<Batch>(SINK_QUEUE_BATCHES);
        let (back_tx, back) = mpsc::channel::<Batch>();
        let mut sink = sink;
        let handle = std::thread::spawn(move || {
            for mut b in rx {
                sink.take(&mut b, sample_rate_hz)?;
                // A batch that carried a burst of the filter goes back without its burst-sized
                // buffer: the buffers circulate, and would all grow to a burst.
                if b.amps.capacity() > b.unwrapped.capacity().max(1 << 16) {
                    b.amps = Vec::new();
                }
                // The stream may have ended: then the buffers are simply dropped.
                let _ = back_tx.send(b);
            }
            Ok(sink)
        });
        SinkRunner::Thread {
            tx: Some(tx),
            back,
            handle: Some(handle),
        }
    }

    /// Hands a batch to the sink and returns an empty one to fill next.
    fn send(&mut self, mut batch: Batch, sample_rate_hz: f64) -> Result<Batch, DiagnoseError> {
        match self {
            SinkRunner::Inline(sink) => {
                sink.take(&mut batch, sample_rate_hz)?;
                Ok(batch)
            }
            SinkRunner::Thread { tx, back, handle } => {
                let sent = tx.as_ref().map(|t| t.send(batch));
                if !matches!(sent, Some(Ok(()))) {
                    // The sink thread stopped on an error: fetch it.
                    tx.take();
                    return Err(Self::join(handle).err().unwrap_or(DiagnoseError::Setting {
                        name: "stream",
                        value: "a stream that has ended".into(),
                        expected: "no push after an error",
                    }));
                }
                Ok(back.try_recv().unwrap_or_default())
            }
        }
    }

    fn join(
        handle: &mut Option<std::thread::JoinHandle<Result<Sink, DiagnoseError>>>,
    ) -> Result<Sink, DiagnoseError> {
        let h = handle.take().ok_or(DiagnoseError::Setting {
            name: "stream",
            value: "a stream that has ended".into(),
            expected: "no push after an error",
        })?;
        // A panic in the sink is a bug; pass it on.
        h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))
    }

    /// Waits for the sink to take every batch sent, and returns it.
    fn finish(self) -> Result<Sink, DiagnoseError> {
        match self {
            SinkRunner::Inline(sink) => Ok(*sink),
            SinkRunner::Thread { tx, mut handle, .. } => {
                drop(tx);
                Self::join(&mut handle)
            }
        }
    }
}

impl Upstream {
    /// Runs the stages on the next samples (`eof`: the stream has ended, and they are empty).
    fn run(&mut self, accel: &[f64], eof: bool) {
        self.amp_new.clear();
        if eof {
            self.band.finish(&mut self.amp_new);
        } else {
            self.band.push(accel, &mut self.amp_new);
        }
    }
}

/// The angle smoothing, direction, passes, end guards, the motion summary and the
/// accumulators.
struct Sink {
    angle: SmoothedAngleStream,
    threshold_deg_s: f64,
    passes: PassTracker,
    histogram: HistogramAccumulator,
    /// The envelope order spectrum, fed the same samples as the histogram.
    orders: OrderAccumulator,
    /// The per-pass recurrence of every band, fed the same samples.
    consistency: ConsistencyAccumulator,
    /// Moving samples of one pass waiting for the order and consistency accumulators, which
    /// take slices: angle, envelope, direction, and the pass they belong to.
    moving: (Vec<f64>, Vec<f64>, Vec<Direction>),
    moving_pass: usize,
    band: BandOutcome,
    peak_cfg: PeakConfig,
    /// End guard at the start, and its largest value at the end (before the record's length
    /// is known).
    guard_start: usize,
    guard_end_max: usize,
    /// Every how many samples one is read ([`crate::amplitude::envelope_step`]): the sink
    /// sees the picked samples only, and counts them.
    step: usize,
    /// Amplitudes and (smoothed angle, speed) from picked sample `next` on, waiting for each
    /// other.
    amp_out: Vec<f64>,
    angle_out: Vec<(f64, f64)>,
    /// Index of the next picked sample to go into the histogram (its stream index is `step`
    /// times this).
    next: usize,
    dwell: usize,
    range: [f64; 2],
    speeds: LogMedian,
    by_direction: [usize; 2],
    travel_deg: f64,
}

/// The streaming diagnosis (see the module docs): push chunks, then finish.
pub struct StreamDiagnoser {
    cfg: DiagnoseConfig,
    stream: StreamConfig,
    sample_rate_hz: f64,
    unwrap: Unwrapper,
    /// The unwrapped angles of the last push (kept for its buffer).
    unwrapped: Vec<f64>,
    prefix_accel: Vec<f64>,
    prefix_angle: Vec<f64>,
    pushed: usize,
    min_len: usize,
    running: Option<Running>,
}

impl std::fmt::Debug for StreamDiagnoser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamDiagnoser")
            .field("sample_rate_hz", &self.sample_rate_hz)
            .field("pushed", &self.pushed)
            .field("running", &self.running.is_some())
            .finish_non_exhaustive()
    }
}

impl StreamDiagnoser {
    /// Checks the settings against the sample rate and prepares the stream.
    ///
    /// # Errors
    ///
    /// As [`crate::diagnose::diagnose`] for the settings; [`DiagnoseError::Setting`] for a
    /// chunk or selection size of zero.
    pub fn new(
        sample_rate_hz: f64,
        cfg: &DiagnoseConfig,
        stream: &StreamConfig,
    ) -> Result<Self, DiagnoseError> {
        check_settings(cfg, sample_rate_hz)?;
        if stream.chunk_samples == 0 || stream.selection_samples == 0 {
            return Err(DiagnoseError::Setting {
                name: "stream chunk",
                value: format!("{stream:?}"),
                expected: "chunk_samples and selection_samples of at least 1",
            });
        }
        let (band_hz, _) = resolve_band(cfg.band, sample_rate_hz)?;
        let min_len =
            butterworth_bandpass(cfg.filter_order, band_hz[0], band_hz[1], sample_rate_hz)?
                .min_len();
        Ok(Self {
            cfg: cfg.clone(),
            stream: *stream,
            sample_rate_hz,
            unwrap: Unwrapper::default(),
            unwrapped: Vec::new(),
            prefix_accel: Vec::new(),
            prefix_angle: Vec::new(),
            pushed: 0,
            min_len,
            running: None,
        })
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> usize {
        self.pushed
    }

    /// Takes the next samples: acceleration and calibrated shaft angle in degrees (possibly
    /// wrapped), of equal length.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::LengthMismatch`], [`DiagnoseError::NonFinite`] (with the sample's index
    /// in the recording), and, when the prefix is complete, the errors of the band search and
    /// the angle stage ([`DiagnoseError::ShaftStill`] when the prefix never moves).
    pub fn push(&mut self, accel: &[f64], shaft_angle_deg: &[f64]) -> Result<(), DiagnoseError> {
        if accel.len() != shaft_angle_deg.len() {
            return Err(DiagnoseError::LengthMismatch {
                accel: accel.len(),
                angle: shaft_angle_deg.len(),
            });
        }
        if let Some(i) = accel.iter().position(|a| !a.is_finite()) {
            return Err(DiagnoseError::NonFinite {
                channel: "acceleration",
                index: self.pushed + i,
            });
        }
        if let Some(i) = shaft_angle_deg.iter().position(|a| !a.is_finite()) {
            return Err(DiagnoseError::NonFinite {
                channel: "shaft angle",
                index: self.pushed + i,
            });
        }
        let mut unwrapped = std::mem::take(&mut self.unwrapped);
        unwrapped.clear();
        unwrapped.extend(shaft_angle_deg.iter().map(|&a| self.unwrap.next(a)));
        self.pushed += accel.len();
        if self.running.is_none() {
            self.prefix_accel.extend_from_slice(accel);
            self.prefix_angle.extend_from_slice(&unwrapped);
            self.unwrapped = unwrapped;
            if self.prefix_accel.len() >= self.stream.selection_samples {
                self.start(false)?;
            }
            return Ok(());
        }
        let fed = self.feed(accel, &unwrapped, false);
        self.unwrapped = unwrapped;
        fed
    }

    /// Ends the stream and returns the diagnosis.
    ///
    /// # Errors
    ///
    /// [`DiagnoseError::TooShort`] for a recording shorter than the filter needs, and the
    /// errors of [`StreamDiagnoser::push`].
    pub fn finish(mut self) -> Result<Diagnosis, DiagnoseError> {
        if self.running.is_none() {
            if self.pushed < self.min_len {
                return Err(DiagnoseError::TooShort {
                    samples: self.pushed,
                    needed: self.min_len,
                });
            }
            self.start(true)?;
        }
        self.feed(&[], &[], true)?;
        let n = self.pushed;
        let run = self.running.take().expect("started above").sink.finish()?;
        let stats = MotionStats {
            angle_range_deg: run.range,
            median_speed_deg_s: run.speeds.median(),
            passes_by_direction: run.by_direction,
            travel_deg: run.travel_deg,
            wraps: self.unwrap.wraps(),
            dwell_fraction: run.dwell as f64 / n.div_ceil(run.step).max(1) as f64,
        };
        let hist = run.histogram.finish()?;
        Ok(conclude(
            &self.cfg,
            &run.peak_cfg,
            hist,
            run.consistency.finish(&run.peak_cfg.pass_consistency),
            run.orders,
            &stats,
            run.band,
            self.sample_rate_hz,
            n,
        ))
    }

    /// Runs the prefix stages and starts the stream. `eof`: the prefix is the whole recording.
    fn start(&mut self, eof: bool) -> Result<(), DiagnoseError> {
        let fs = self.sample_rate_hz;
        let cfg = &self.cfg;
        let shaft = angle::process(&self.prefix_angle, fs, &cfg.angle)?;
        let mut peak_cfg = peak_config(cfg);
        let (band_hz, band_source, band_selection) =
            choose_band(&self.prefix_accel, fs, &shaft, cfg, &mut peak_cfg)?;
        let filter = butterworth_bandpass(cfg.filter_order, band_hz[0], band_hz[1], fs)?;

        // Lower bound of the record's length: exact when the prefix is the whole of it.
        let n_known = self.prefix_accel.len();
        let guard_start = end_guard_samples(band_hz[0], fs, n_known);
        let guard_end_max = end_guard_samples(band_hz[0], fs, usize::MAX);
        let step = envelope_step(cfg.amplitude, band_hz, fs);
        // The picked samples of the prefix, as the sink will see them.
        let picked = shaft.picked_for_histogram(step);
        let mut direction = picked.direction.clone();
        // Before the end the record's length is unknown: only the start's guard is marked.
        let len = if eof { n_known } else { usize::MAX };
        mark_end_guards(&mut direction, step, guard_start, len);
        let chunk_len = if cfg.histogram.statistic == crate::histogram::BandStatistic::PassPeak {
            median_samples_per_band_pass(
                &picked.angle_deg,
                &direction,
                &picked.passes,
                cfg.histogram.bin_width_deg,
            )?
        } else {
            1.0
        };
        drop(picked);
        peak_cfg.independent_per_term =
            pass_peak_independence(cfg.amplitude, chunk_len, band_hz, fs / step as f64);
        // The prefix's smoothing: the noise that sets it is estimated on the same first
        // samples as for a whole record (`angle::NOISE_ESTIMATE_SAMPLES`).
        let half_width = shaft.smoothing_half_width;
        let core = self.stream.chunk_samples;
        self.running = Some(Running {
            upstream: Upstream {
                band: BandAmplitudeStream::new(&filter, cfg.amplitude, step)?,
                amp_new: Vec::new(),
            },
            spare: Batch::default(),
            sink: SinkRunner::new(
                Sink {
                    angle: SmoothedAngleStream::new(half_width, fs, core).with_step(step),
                    threshold_deg_s: shaft.dwell_threshold_deg_s,
                    passes: PassTracker::new(),
                    histogram: HistogramAccumulator::new(&cfg.histogram, chunk_len)?,
                    orders: order_accumulator(&cfg.geometry, &cfg.order)?,
                    consistency: ConsistencyAccumulator::new(cfg.histogram.bin_width_deg)?,
                    band: BandOutcome {
                        band_hz,
                        band_source,
                        band_selection,
                    },
                    peak_cfg,
                    guard_start,
                    guard_end_max,
                    step,
                    amp_out: Vec::new(),
                    angle_out: Vec::new(),
                    moving: (Vec::new(), Vec::new(), Vec::new()),
                    moving_pass: 0,
                    next: 0,
                    dwell: 0,
                    range: [f64::INFINITY, f64::NEG_INFINITY],
                    speeds: LogMedian::new(),
                    by_direction: [0, 0],
                    travel_deg: 0.0,
                },
                fs,
                self.stream.threads.min(crate::parallel::threads()),
            ),
        });
        drop(shaft);
        let accel = std::mem::take(&mut self.prefix_accel);
        let angle = std::mem::take(&mut self.prefix_angle);
        // The prefix goes through the stages in chunks too, so it is never copied whole.
        let step = self.stream.chunk_samples.max(1);
        for (a, g) in accel.chunks(step).zip(angle.chunks(step)) {
            self.feed(a, g, false)?;
        }
        Ok(())
    }

    /// Pushes samples through the stages and into the histogram, as far as they are final.
    ///
    /// The band-pass and envelope ([`Upstream`]) run here; their output and the unwrapped
    /// angles go to the angle smoothing and the accumulators ([`Sink`]), on a thread of their
    /// own when there are two, which take one burst of the filter while this thread computes
    /// the next ([`SINK_QUEUE_BATCHES`]). Every stage still sees its samples in order, so the result is the
    /// same as one after the other, on any number of cores.
    fn feed(&mut self, accel: &[f64], unwrapped: &[f64], eof: bool) -> Result<(), DiagnoseError> {
        let n_total = self.pushed;
        let fs = self.sample_rate_hz;
        let run = self.running.as_mut().expect("started");
        // Pieces of at most one chunk, so that a batch is bounded whatever the push.
        let step = self.stream.chunk_samples;
        let pieces = accel.len().div_ceil(step).max(1);
        for k in 0..pieces {
            let (a, b) = (k * step, ((k + 1) * step).min(accel.len()));
            let last = k + 1 == pieces;
            run.upstream.run(&accel[a..b], eof && last);
            let mut batch = std::mem::take(&mut run.spare);
            std::mem::swap(&mut batch.amps, &mut run.upstream.amp_new);
            batch.unwrapped.clear();
            batch.unwrapped.extend_from_slice(&unwrapped[a..b]);
            batch.n_total = n_total;
            batch.eof = eof && last;
            run.spare = run.sink.send(batch, fs)?;
        }
        Ok(())
    }
}

impl Sink {
    /// Takes a batch (leaving its buffers empty): every sample in it that is final goes in.
    fn take(&mut self, b: &mut Batch, sample_rate_hz: f64) -> Result<(), DiagnoseError> {
        self.amp_out.extend_from_slice(&b.amps);
        if b.eof {
            self.angle.finish(&mut self.angle_out);
        } else {
            self.angle.push(&b.unwrapped, &mut self.angle_out);
        }
        b.amps.clear();
        b.unwrapped.clear();
        self.consume(b.n_total, sample_rate_hz, b.eof)?;
        if b.eof {
            if let Some(p) = self.passes.finish() {
                self.count_pass(&p);
            }
        }
        Ok(())
    }

    /// Feeds the accumulators every sample whose amplitude and angle are both known, up to
    /// the last end guard: of `n_total` samples at the end of the stream (`eof`), else of the
    /// longest guard.
    fn consume(
        &mut self,
        n_total: usize,
        sample_rate_hz: f64,
        eof: bool,
    ) -> Result<(), DiagnoseError> {
        // Samples in the last guard are only known once the length is; hold them back.
        let (limit, guard_end) = if eof {
            let g = end_guard_samples(self.band.band_hz[0], sample_rate_hz, n_total);
            (n_total, g)
        } else {
            (
                n_total.saturating_sub(self.guard_end_max),
                self.guard_end_max,
            )
        };
        let ready = self.amp_out.len().min(self.angle_out.len());
        // Picked samples before `limit`: those of stream index below it.
        let step = self.step;
        let count = ready.min(limit.div_ceil(step).saturating_sub(self.next));
        let amps = std::mem::take(&mut self.amp_out);
        let angles = std::mem::take(&mut self.angle_out);
        // The per-sample counters in locals (written back below), so that they stay in
        // registers beside the accumulators' stores.
        let (mut dwell, mut range) = (self.dwell, self.range);
        let first = self.next;
        for (i, (&amp, &(angle_deg, speed))) in
            (first..).zip(amps[..count].iter().zip(&angles[..count]))
        {
            let dir = classify(speed, self.threshold_deg_s);
            let (pass, done) = self.passes.push(i, dir, angle_deg);
            if let Some(p) = done {
                self.count_pass(&p);
            }
            if dir == Direction::Dwell {
                dwell += 1;
                continue;
            }
            // Before the end, `limit` keeps every sample clear of the last guard.
            let at = i * step;
            if at < self.guard_start || (eof && at + guard_end >= n_total) {
                continue;
            }
            range[0] = range[0].min(angle_deg);
            range[1] = range[1].max(angle_deg);
            self.speeds.push(speed.abs());
            let pass = pass.expect("a moving sample has a pass");
            self.histogram.push(angle_deg, amp, dir, pass);
            if pass != self.moving_pass {
                self.flush_moving()?;
                self.moving_pass = pass;
            }
            self.moving.0.push(angle_deg);
            self.moving.1.push(amp);
            self.moving.2.push(dir);
        }
        self.next = first + count;
        self.dwell = dwell;
        self.range = range;
        self.amp_out = amps;
        self.amp_out.drain(..count);
        self.angle_out = angles;
        self.angle_out.drain(..count);
        self.flush_moving()
    }

    /// Hands the buffered moving samples of `moving_pass` to the order and consistency
    /// accumulators.
    fn flush_moving(&mut self) -> Result<(), DiagnoseError> {
        let (angle, amp, dir) = &mut self.moving;
        if !angle.is_empty() {
            self.orders.push(angle, amp)?;
            self.consistency.push(angle, amp, dir, self.moving_pass)?;
            angle.clear();
            amp.clear();
            dir.clear();
        }
        Ok(())
    }

    fn count_pass(&mut self, p: &angle::Pass) {
        match p.direction {
            Direction::Forward => self.by_direction[0] += 1,
            Direction::Reverse => self.by_direction[1] += 1,
            Direction::Dwell => {}
        }
        self.travel_deg += (p.end_deg - p.start_deg).abs();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::diagnose;
    use crate::matching::Verdict;
    use crate::synth::SynthConfig;
    use crate::Recording;

    /// A shaft reversing at nearly every sample, as found by fuzzing (2000 such samples took
    /// 1.3 s): `n` samples at 1 kHz of a zigzag turning every third sample with no angle
    /// smoothing, random acceleration, bands of 1°, and so thousands of tiny passes over a
    /// range of a thousand degrees. Each band then holds a different small number of pass maxima,
    /// whose peak thresholds ([`crate::peaks::pass_peak_thresholds`]) were computed afresh
    /// for every band and call.
    fn reversing(n: usize) -> (Recording, DiagnoseConfig) {
        let mut rng = crate::testutil::uniform_lcg(5);
        let mut a = 0.0;
        // A zigzag of 10° steps that turns every third sample, drifting 0.02° a sample: steps
        // this regular have zero second differences between the turns, so the angle does not
        // look noisy and the smoothing stays off (`angle::smoothing_half_width_for_noise`).
        let shaft_angle_deg: Vec<f64> = (0..n)
            .map(|i| {
                a += if (i / 3) % 2 == 0 { 10.0 } else { -10.0 } + 0.02;
                a
            })
            .collect();
        let accel: Vec<f64> = (0..n).map(|_| 2.0 * rng() - 1.0).collect();
        let fs = 1000.0;
        let mut cfg = DiagnoseConfig::new(SynthConfig::default().geometry);
        cfg.histogram.bin_width_deg = 1.0;
        cfg.angle.smoothing_s = 0.0;
        let rec = Recording {
            sample_rate_hz: fs,
            time_s: (0..n).map(|i| i as f64 / fs).collect(),
            accel,
            shaft_angle_deg,
        };
        (rec, cfg)
    }

    #[test]
    fn log_median_is_the_exact_median_to_half_a_bin() {
        let mut rng = crate::testutil::uniform_lcg(3);
        for (n, decades) in [
            (1, 1.0),
            (2, 1.0),
            (1001, 0.01),
            (20_000, 6.0),
            (4096, 12.0),
        ] {
            let v: Vec<f64> = (0..n)
                .map(|_| 10f64.powf(decades * (rng() - 0.5)) * 37.0)
                .collect();
            let mut m = LogMedian::new();
            for &x in &v {
                m.push(x);
            }
            let mut sorted = v.clone();
            sorted.sort_by(f64::total_cmp);
            let exact = sorted[n / 2];
            let rel = (m.median() - exact).abs() / exact;
            assert!(
                rel <= 0.5 / 1024.0 * 1.0001,
                "n {n}: {} vs {exact}",
                m.median()
            );
        }
        assert_eq!(LogMedian::new().median(), 0.0);
    }

    #[test]
    fn a_shaft_reversing_at_nearly_every_sample_gets_a_sane_diagnosis() {
        let (rec, cfg) = reversing(50_000);
        let mut s = StreamDiagnoser::new(rec.sample_rate_hz, &cfg, &StreamConfig::default())
            .expect("valid settings");
        for (a, g) in rec.accel.chunks(4096).zip(rec.shaft_angle_deg.chunks(4096)) {
            s.push(a, g).expect("push");
        }
        let streamed = s.finish().expect("a diagnosis");
        let whole = diagnose(&rec, &cfg).expect("a diagnosis");
        // Thousands of passes, random amplitude: nothing recurs at an angle.
        assert!(
            streamed.motion.passes > 10_000,
            "{}",
            streamed.motion.passes
        );
        assert_eq!(streamed.motion.passes, whole.motion.passes);
        assert_eq!(streamed.verdict, Verdict::None);
        assert_eq!(whole.verdict, Verdict::None);
        assert_eq!(streamed.band_hz, whole.band_hz);
    }
}
