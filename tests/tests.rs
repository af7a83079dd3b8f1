//! Integration tests, compiled as one binary (see STYLE: ripgrep's layout).

mod batch;
mod cli;
mod pipeline;
mod simulator;
