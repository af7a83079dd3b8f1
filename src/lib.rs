#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod amplitude;
pub mod angle;
pub mod band;
pub mod bearing;
pub mod catalogue;
pub mod comb_scan;
pub mod companion;
pub mod confidence;
pub mod consistency;
pub mod diagnose;
pub mod error;
pub mod filter;
pub mod histogram;
pub mod ingest;
pub mod matching;
pub mod order;
mod parallel;
pub mod peaks;
pub mod plot;
pub mod recording;
pub mod report;
pub mod severity;
pub mod sim;
pub mod spectral;
pub mod stream;
pub mod synth;

pub use bearing::{BearingGeometry, CharacteristicAngles, FaultKind, Orders};
pub use error::{DiagnoseError, GeometryError, IngestError, PlotError};
pub use recording::Recording;

#[cfg(test)]
mod testutil;
