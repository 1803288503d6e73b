//! The connection limits on a real socket: request heads too large or too slow, request bodies
//! too slow, too many connections.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use aomap_server::{AppState, ServeConfig};

/// A server on an ephemeral loopback port with `config`'s limits, stopped when dropped.
struct Server {
    addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    _runtime: tokio::runtime::Runtime,
}

impl Server {
    fn start(config: ServeConfig) -> Self {
        let runtime = tokio::runtime::Runtime::new().unwrap();
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let addr = runtime.block_on(async {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
            let addr = listener.local_addr().unwrap();
            let state = AppState::new(&config).unwrap();
            tokio::spawn(aomap_server::serve_on(listener, state, async {
                let _ = stopped.await;
            }));
            addr
        });
        Self {
            addr,
            stop: Some(stop),
            _runtime: runtime,
        }
    }

    fn connect(&self) -> TcpStream {
        let s = TcpStream::connect(self.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s
    }

    /// Sends `request` on a new connection and reads until the server closes it.
    fn exchange(&self, request: &[u8]) -> String {
        let mut s = self.connect();
        s.write_all(request).unwrap();
        read_all(&mut s)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
    }
}

/// Everything the server sends until it closes the connection (a reset counts as the end).
fn read_all(s: &mut TcpStream) -> String {
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => out.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => break,
            Err(e) => panic!("reading the answer: {e}"),
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn info_request() -> &'static [u8] {
    b"GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
}

#[test]
fn request_heads_over_the_limit_are_answered_431() {
    let server = Server::start(ServeConfig {
        max_header_bytes: 4096,
        ..ServeConfig::default()
    });
    let cookie = "a".repeat(8000);
    let request = format!(
        "GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\nCookie: {cookie}\r\nConnection: close\r\n\r\n"
    );
    let reply = server.exchange(request.as_bytes());
    assert!(reply.starts_with("HTTP/1.1 431"), "{reply}");
    // Within the limit it is served.
    let request =
        "GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\nCookie: a=1\r\nConnection: close\r\n\r\n";
    let reply = server.exchange(request.as_bytes());
    assert!(reply.starts_with("HTTP/1.1 200"), "{reply}");
    assert!(reply.contains("\"max_header_bytes\":4096"), "{reply}");
}

#[test]
fn slow_request_heads_and_idle_connections_are_closed() {
    let server = Server::start(ServeConfig {
        header_timeout: Duration::from_millis(300),
        ..ServeConfig::default()
    });
    // Half a request head, then nothing: closed without an answer once the time is up.
    let start = Instant::now();
    let reply = server.exchange(b"GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\n");
    assert_eq!(reply, "");
    assert!(
        start.elapsed() < Duration::from_secs(8),
        "{:?}",
        start.elapsed()
    );

    // A kept-alive connection is answered, then closed once idle for as long.
    let mut s = server.connect();
    s.write_all(b"GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .unwrap();
    let reply = read_all(&mut s);
    assert!(reply.starts_with("HTTP/1.1 200"), "{reply}");
}

#[test]
fn slow_request_bodies_are_answered_408() {
    let server = Server::start(ServeConfig {
        body_timeout: Duration::from_millis(300),
        ..ServeConfig::default()
    });
    // 10 of the 100 bytes announced, then nothing.
    let mut s = server.connect();
    s.write_all(
        b"POST /api/presets/import HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 100\r\n\r\nstep = 1.0",
    )
    .unwrap();
    let reply = read_all(&mut s);
    assert!(reply.starts_with("HTTP/1.1 408"), "{reply}");
    assert!(
        reply.contains("did not arrive within this server's limit of 0.3 s"),
        "{reply}"
    );
    // A body sent at once is not affected.
    let preset = "step = 2.0\n";
    let request = format!(
        "POST /api/presets/import HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{preset}",
        preset.len()
    );
    let reply = server.exchange(request.as_bytes());
    assert!(reply.starts_with("HTTP/1.1 200"), "{reply}");
}

#[test]
fn connections_over_the_limit_are_answered_503() {
    let server = Server::start(ServeConfig {
        max_connections: 2,
        ..ServeConfig::default()
    });
    // Two connections that hold their slots (they have sent nothing yet).
    let held: Vec<TcpStream> = (0..2).map(|_| server.connect()).collect();
    std::thread::sleep(Duration::from_millis(200));
    let reply = server.exchange(info_request());
    assert!(reply.starts_with("HTTP/1.1 503"), "{reply}");
    assert!(reply.contains("too many open connections"), "{reply}");
    // Once they close, connections are served again.
    drop(held);
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let reply = server.exchange(info_request());
        if reply.starts_with("HTTP/1.1 200") {
            break;
        }
        assert!(Instant::now() < deadline, "{reply}");
        std::thread::sleep(Duration::from_millis(50));
    }
}
