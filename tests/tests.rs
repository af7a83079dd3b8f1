//! Integration tests, compiled as one binary (see STYLE: ripgrep's layout).

mod bad_input;
mod batch;
mod cli;
mod common;
mod pipeline;
mod simulator;
mod stream;
