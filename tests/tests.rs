//! Integration tests, compiled as one binary (see STYLE: ripgrep's layout).

mod cli;
mod pipeline;
mod simulator;
mod stream;
