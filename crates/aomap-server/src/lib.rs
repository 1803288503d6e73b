//! # aomap-server — `aomap serve`: make AO maps by eye in a local web page
//!
//! A small HTTP server with an embedded single-page tool (HTML, CSS and JavaScript compiled into
//! the binary; the page makes no request outside this server) and the JSON API it uses, which
//! scripts can call too (see `docs/serve.md`).
//!
//! * [`ServeConfig`] — port, bind address and the limits (upload size, pixel budget, concurrent
//!   computations, time limit, image cache size).
//! * [`serve`] — binds, prints the URL, serves until Ctrl-C, then shuts down gracefully.
//! * [`run`] — the same from synchronous code (starts its own Tokio runtime): the entry point of
//!   the `aomap serve` subcommand.
//! * [`router`] and [`AppState`] — the application without a socket, for tests and embedding.
//!
//! Every AO map is computed by [`aomap_pipeline::compute_ao`] and every file download is encoded by
//! [`aomap_io::encode_scalar_map`] with the settings' bit depth and compression, so a download
//! is byte-identical to what `aomap --preset` writes from the same preset. Uploaded images are
//! kept in memory only (a small cache bounded in bytes); nothing is written to disk and no path
//! from a client reaches the file system.

use std::future::Future;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Duration;

mod api;
mod assets;
mod conn;
mod error;
mod methods;
mod proxy;
mod state;
mod watch;

pub use error::ApiError;
pub use methods::{method_catalog, MethodSpec, ParamSpec};
pub use state::AppState;

/// Everything `aomap serve` can be told. [`Default`] gives the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeConfig {
    /// TCP port (default 8080; 0 picks a free one, and the printed URL shows it).
    pub port: u16,
    /// Address to listen on (default 127.0.0.1: only this machine can connect).
    pub bind: IpAddr,
    /// Largest accepted upload in bytes (default 256 MiB).
    pub max_upload: usize,
    /// Largest accepted image in texels (width × height), checked from the file header before
    /// the pixels are decoded (default 8192 × 8192).
    pub max_pixels: u64,
    /// Computations (decodes and AO maps) running at once (default: the number of cores).
    pub max_concurrent: usize,
    /// How long a request may wait for a free computation slot before it is answered
    /// 503 Service Unavailable (default 30 s).
    pub queue_wait: Duration,
    /// Longest a single computation may take before the request is answered 503 (default 120 s).
    pub timeout: Duration,
    /// Bytes of decoded images (and their latest full-resolution AO) kept in memory; the least
    /// recently used images are dropped beyond it (default 2 GiB).
    pub cache_bytes: u64,
    /// Images kept in memory at most, whatever their size; the least recently used are dropped
    /// beyond it (default 1024).
    pub max_images: usize,
    /// Connections served at once (default 256); one more is answered 503 and closed.
    pub max_connections: usize,
    /// Largest request head (request line and headers) in bytes (default 64 KiB); a larger
    /// one is answered 431.
    pub max_header_bytes: usize,
    /// How long a client may take to send a request head, counted from when the connection is
    /// ready for it (new, or kept alive after an answer); the connection is then closed, which
    /// also closes idle kept-alive connections (default 10 s).
    pub header_timeout: Duration,
    /// How long a client may take to send a request body, counted from when its head arrived;
    /// the request is then answered 408 (default 120 s).
    pub body_timeout: Duration,
    /// Open the page in the default browser once the server listens.
    pub open: bool,
}

impl Default for ServeConfig {
    fn default() -> Self {
        Self {
            port: 8080,
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            max_upload: 256 << 20,
            max_pixels: 8192 * 8192,
            max_concurrent: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(2),
            queue_wait: Duration::from_secs(30),
            timeout: Duration::from_secs(120),
            cache_bytes: 2 << 30,
            max_images: 1024,
            max_connections: 256,
            max_header_bytes: 64 << 10,
            header_timeout: Duration::from_secs(10),
            body_timeout: Duration::from_secs(120),
            open: false,
        }
    }
}

/// Why the server could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The address is taken or not available on this machine.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: std::io::Error,
    },
    /// A configuration value is unusable (e.g. `max_concurrent = 0`).
    #[error("invalid server configuration: {0}")]
    Config(String),
    /// The runtime or the listening socket failed while serving.
    #[error("server error: {0}")]
    Io(#[from] std::io::Error),
}

/// The application: the page, its assets and the `/api/` endpoints, with `state`'s limits.
pub fn router(state: AppState) -> axum::Router {
    api::router(state)
}

/// Binds `config.bind:config.port`, prints the page's URL, serves until Ctrl-C (or SIGTERM),
/// then stops accepting connections and lets the requests in progress finish.
pub async fn serve(config: ServeConfig) -> Result<(), ServeError> {
    let listener = bind(&config).await?;
    let addr = listener.local_addr()?;
    let url = page_url(addr);
    println!("aomap serve: {url}  (Ctrl-C stops)");
    if !addr.ip().is_loopback() {
        println!(
            "aomap serve: listening on {}, reachable from other machines; the server has no \
             authentication",
            addr.ip()
        );
    }
    if config.open {
        open_browser(&url);
    }
    let state = AppState::new(&config)?;
    serve_on(listener, state, shutdown_signal()).await?;
    println!("aomap serve: stopped");
    Ok(())
}

/// [`serve`] from synchronous code: starts a multi-threaded Tokio runtime and blocks until the
/// server stops. This is what `aomap serve [--port N] [--bind ADDR] [--open]` calls.
pub fn run(config: ServeConfig) -> Result<(), ServeError> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?
        .block_on(serve(config))
}

/// Serves the application on an already bound `listener` until `shutdown` completes, then
/// finishes the requests in progress. Tests use it with an ephemeral port. The connection
/// limits of `state` apply (connections at once, request head size and time).
pub async fn serve_on(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    conn::serve(listener, router(state.clone()), state, shutdown).await?;
    Ok(())
}

/// The URL to open for a listening address (`localhost`-style numeric host).
pub fn page_url(addr: SocketAddr) -> String {
    let host = match addr.ip() {
        ip if ip.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        ip => ip,
    };
    format!("http://{}/", SocketAddr::new(host, addr.port()))
}

async fn bind(config: &ServeConfig) -> Result<tokio::net::TcpListener, ServeError> {
    let addr = SocketAddr::new(config.bind, config.port);
    tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| ServeError::Bind { addr, source })
}

/// Completes on Ctrl-C, or on SIGTERM on Unix (how service managers and scripts stop servers).
async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
    println!("aomap serve: stopping");
}

/// Asks the desktop to open `url` in the default browser; failures are reported, not fatal.
fn open_browser(url: &str) {
    #[cfg(target_os = "macos")]
    let mut command = std::process::Command::new("open");
    #[cfg(target_os = "windows")]
    let mut command = {
        let mut c = std::process::Command::new("cmd");
        c.args(["/C", "start", ""]);
        c
    };
    #[cfg(not(any(target_os = "macos", target_os = "windows")))]
    let mut command = std::process::Command::new("xdg-open");
    command
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
    if let Err(e) = command.spawn() {
        eprintln!("aomap serve: could not open a browser ({e}); open {url} yourself");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_name_a_reachable_host() {
        let any: SocketAddr = "0.0.0.0:8080".parse().unwrap();
        assert_eq!(page_url(any), "http://127.0.0.1:8080/");
        let v6: SocketAddr = "[::1]:9000".parse().unwrap();
        assert_eq!(page_url(v6), "http://[::1]:9000/");
    }

    #[test]
    fn defaults_are_the_documented_ones() {
        let c = ServeConfig::default();
        assert_eq!(c.port, 8080);
        assert!(c.bind.is_loopback());
        assert_eq!(c.max_upload, 256 << 20);
        assert!(c.max_concurrent >= 1);
        assert_eq!(c.max_images, 1024);
        assert_eq!(c.max_connections, 256);
        assert_eq!(c.max_header_bytes, 64 << 10);
        assert_eq!(c.header_timeout, Duration::from_secs(10));
        assert_eq!(c.body_timeout, Duration::from_secs(120));
        assert!(!c.open);
    }
}
