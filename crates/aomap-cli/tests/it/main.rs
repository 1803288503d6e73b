//! The command-line tests, one binary: each module tests one concern of the `aomap` command
//! through the built binary.

mod cli;
mod common;
mod odd_inputs;
mod options;
mod outputs;
mod pipeline;
mod scan;
