//! Connections: the HTTP/1.1 server under the application, with the limits that keep clients
//! from holding the server with connections or request heads.
//!
//! * At most [`crate::ServeConfig::max_connections`] connections are served at once. One more is
//!   answered `503` (after its request head is read, so the client sees the answer) and closed;
//!   beyond twice the limit connections are closed at once.
//! * A request head (the request line and headers) must arrive within
//!   [`crate::ServeConfig::header_timeout`], counted from when the connection is ready for it:
//!   a new connection, or a kept-alive one after its previous answer. Otherwise the connection is
//!   closed. This also closes idle kept-alive connections.
//! * A request head larger than [`crate::ServeConfig::max_header_bytes`], or with more than 100
//!   header fields, is answered `431` and the connection closed.
//! * A request body must arrive within [`crate::ServeConfig::body_timeout`] ([`BodyDeadline`]):
//!   otherwise the request is answered `408`.

use std::convert::Infallible;
use std::future::Future;
use std::pin::{pin, Pin};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::extract::{Request, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use hyper::body::{Frame, SizeHint};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;

use crate::error::ApiError;
use crate::state::AppState;

/// How long a connection over the limit may take to send its request head before it is closed
/// without an answer.
const OVERFLOW_HEAD_TIMEOUT: Duration = Duration::from_secs(2);

/// Serves `app` on `listener` until `shutdown` completes, then stops accepting and waits for the
/// connections in progress to finish their requests.
pub(crate) async fn serve(
    listener: TcpListener,
    app: axum::Router,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let limits = &state.inner;
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut shutdown = pin!(shutdown);
    let overflow = Arc::new(tokio::sync::Semaphore::new(limits.max_connections));
    loop {
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(e) => {
                    accept_error(e).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let _ = stream.set_nodelay(true);
        let stop = stop_rx.clone();
        if let Ok(permit) = limits.connections.clone().try_acquire_owned() {
            let app = TowerToHyperService::new(app.clone());
            let builder = builder(limits.header_timeout, limits.max_header_bytes, true);
            tokio::spawn(async move {
                serve_connection(builder, stream, app, stop).await;
                drop(permit);
            });
        } else if let Ok(permit) = overflow.clone().try_acquire_owned() {
            let max = limits.max_connections;
            let busy =
                hyper::service::service_fn(move |_: hyper::Request<hyper::body::Incoming>| {
                    let response = ApiError::new(
                        StatusCode::SERVICE_UNAVAILABLE,
                        format!(
                            "the server has too many open connections (its limit is {max}); try \
                         again in a moment"
                        ),
                    )
                    .into_response();
                    async move { Ok::<_, Infallible>(response) }
                });
            let builder = builder(OVERFLOW_HEAD_TIMEOUT, limits.max_header_bytes, false);
            tokio::spawn(async move {
                serve_connection(builder, stream, busy, stop).await;
                drop(permit);
            });
        }
        // Beyond both limits the stream is dropped here: the connection is closed unanswered.
    }
    drop(listener);
    let _ = stop_tx.send(true);
    drop(stop_rx);
    stop_tx.closed().await;
    Ok(())
}

/// An HTTP/1.1 connection builder with the server's head limits.
fn builder(
    header_timeout: Duration,
    max_header_bytes: usize,
    keep_alive: bool,
) -> hyper::server::conn::http1::Builder {
    let mut b = hyper::server::conn::http1::Builder::new();
    b.timer(TokioTimer::new())
        .header_read_timeout(header_timeout)
        .max_header_size(max_header_bytes)
        .keep_alive(keep_alive);
    b
}

/// Serves one connection until it closes, or finishes its request in progress once `stop`
/// turns true.
async fn serve_connection<S>(
    builder: hyper::server::conn::http1::Builder,
    stream: TcpStream,
    service: S,
    mut stop: watch::Receiver<bool>,
) where
    S: hyper::service::Service<hyper::Request<hyper::body::Incoming>, Response = Response>,
    S::Future: Send + 'static,
    S::Error: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    let mut conn = pin!(builder.serve_connection(TokioIo::new(stream), service));
    let mut stopping = false;
    loop {
        tokio::select! {
            _ = conn.as_mut() => break,
            changed = stop.changed(), if !stopping => {
                stopping = true;
                if changed.is_ok() {
                    conn.as_mut().graceful_shutdown();
                }
            }
        }
    }
}

/// Waits out an error of `accept`: a connection that failed before it was accepted is skipped;
/// running out of file descriptors (or memory) is waited out a moment, as other connections
/// close.
async fn accept_error(e: std::io::Error) {
    use std::io::ErrorKind as K;
    if matches!(
        e.kind(),
        K::ConnectionAborted | K::ConnectionReset | K::ConnectionRefused | K::Interrupted
    ) {
        return;
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
}

/// Middleware: a request body that has not arrived in full within the server's `body_timeout`
/// (counted from when its head arrived) stops the request, which is answered `408`.
pub(crate) async fn body_deadline(
    State(state): State<AppState>,
    request: Request,
    next: axum::middleware::Next,
) -> Response {
    let limit = state.inner.body_timeout;
    let expired = Arc::new(AtomicBool::new(false));
    let (parts, body) = request.into_parts();
    let body = Body::new(BodyDeadline {
        inner: body,
        deadline: Box::pin(tokio::time::sleep(limit)),
        expired: expired.clone(),
    });
    let response = next.run(Request::from_parts(parts, body)).await;
    if expired.load(Ordering::Relaxed) {
        return ApiError::new(
            StatusCode::REQUEST_TIMEOUT,
            format!(
                "the request body did not arrive within this server's limit of {} s",
                limit.as_secs_f64()
            ),
        )
        .into_response();
    }
    response
}

/// A request body that fails once its deadline passes before its end has arrived.
struct BodyDeadline {
    inner: Body,
    deadline: Pin<Box<tokio::time::Sleep>>,
    expired: Arc<AtomicBool>,
}

/// The error a [`BodyDeadline`] ends with.
#[derive(Debug, thiserror::Error)]
#[error("the request body did not arrive in time")]
struct BodyTimedOut;

impl hyper::body::Body for BodyDeadline {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        let this = self.get_mut();
        if let Poll::Ready(frame) = Pin::new(&mut this.inner).poll_frame(cx) {
            return Poll::Ready(frame);
        }
        if this.deadline.as_mut().poll(cx).is_ready() {
            this.expired.store(true, Ordering::Relaxed);
            return Poll::Ready(Some(Err(axum::Error::new(BodyTimedOut))));
        }
        Poll::Pending
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.inner.size_hint()
    }
}
