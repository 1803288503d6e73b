//! Helpers of the command-line tests: the command and its error report; fixtures and readers
//! come from `aomap-testkit`.

use std::process::Output;

pub use aomap_testkit::*;
use assert_cmd::Command;

/// The `aomap` binary, with an environment that does not change its output.
pub fn aomap() -> Command {
    let mut cmd = Command::cargo_bin("aomap").expect("the aomap binary is built");
    cmd.env_remove("RUST_BACKTRACE");
    cmd
}

/// stderr as lines.
pub fn stderr_lines(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .map(str::to_owned)
        .collect()
}

/// The lines of stderr that report errors.
pub fn error_lines(out: &Output) -> Vec<String> {
    stderr_lines(out)
        .into_iter()
        .filter(|l| l.starts_with("error:"))
        .collect()
}

/// Asserts that the run failed with exit status `code` and exactly one error line, which
/// contains every one of `needles`; returns that line.
pub fn assert_one_error(out: &Output, code: i32, needles: &[&str]) -> String {
    assert_eq!(
        out.status.code(),
        Some(code),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let errors = error_lines(out);
    assert_eq!(errors.len(), 1, "expected one error line, got {errors:?}");
    for needle in needles {
        assert!(
            errors[0].contains(needle),
            "{:?} does not mention {needle:?}",
            errors[0]
        );
    }
    errors[0].clone()
}
