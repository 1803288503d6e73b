//! Runs the server the way `aomap serve` does: `cargo run -p aomap-server --example serve --
//! [--port N] [--bind ADDR] [--open]`.

use std::process::ExitCode;

fn main() -> ExitCode {
    let mut config = aomap_server::ServeConfig::default();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = |name: &str| args.next().ok_or_else(|| format!("{name} needs a value"));
        let parsed = match arg.as_str() {
            "--port" => value("--port").and_then(|v| {
                v.parse()
                    .map(|p| config.port = p)
                    .map_err(|e| format!("--port: {e}"))
            }),
            "--bind" => value("--bind").and_then(|v| {
                v.parse()
                    .map(|a| config.bind = a)
                    .map_err(|e| format!("--bind: {e}"))
            }),
            "--open" => {
                config.open = true;
                Ok(())
            }
            other => Err(format!(
                "unknown argument '{other}' (expected --port, --bind, --open)"
            )),
        };
        if let Err(e) = parsed {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    match aomap_server::run(config) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
