//! API errors: an HTTP status and one readable sentence, sent as `{ "error": "..." }`.

use aomap_io::{IoError, IoErrorKind};
use aomap_pipeline::PipelineError;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;

/// An API failure: the status code and a one-line message for people.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApiError {
    pub status: StatusCode,
    pub message: String,
}

impl ApiError {
    /// An error with `status` and `message` (trimmed to one line).
    pub fn new(status: StatusCode, message: impl Into<String>) -> Self {
        let message: String = message.into();
        let one_line = message.split_whitespace().collect::<Vec<_>>().join(" ");
        Self {
            status,
            message: one_line,
        }
    }

    /// 400: a request that cannot be understood (bad JSON, bad query).
    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, message)
    }

    /// 422: understood, but a value is refused (unknown method, out-of-range setting).
    pub fn unprocessable(message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, message)
    }

    /// 404 for an image id that is unknown (never uploaded, deleted, or dropped from the cache).
    pub fn unknown_image(id: &str) -> Self {
        let shown: String = id.chars().take(40).collect();
        Self::new(
            StatusCode::NOT_FOUND,
            format!(
                "no image with id '{shown}': it was never uploaded or has been dropped from \
                 memory; upload it again"
            ),
        )
    }

    /// 413: the upload is larger than the server accepts.
    pub fn upload_too_large(limit: usize) -> Self {
        Self::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!(
                "the upload is larger than this server's limit of {}",
                human_bytes(limit as u64)
            ),
        )
    }

    /// 503: every computation slot stayed busy.
    pub fn busy() -> Self {
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "the server is busy with other computations; try again in a moment",
        )
    }

    /// 500 for failures that are the server's fault.
    pub fn internal(message: impl Into<String>) -> Self {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, message)
    }
}

impl std::fmt::Display for ApiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ApiError {}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (
            self.status,
            Json(serde_json::json!({ "error": self.message })),
        )
            .into_response()
    }
}

impl From<IoError> for ApiError {
    fn from(e: IoError) -> Self {
        let status = match e.kind() {
            IoErrorKind::NotAnImage | IoErrorKind::UnsupportedFormat(_) => {
                StatusCode::UNSUPPORTED_MEDIA_TYPE
            }
            &IoErrorKind::TooManyPixels { width, height, max } => {
                return Self::new(
                    StatusCode::PAYLOAD_TOO_LARGE,
                    format!(
                        "{}: {width}×{height} texels is more than this server's limit of {max} \
                         texels",
                        e.path().display()
                    ),
                )
            }
            IoErrorKind::Corrupt(_) | IoErrorKind::SingleChannel | IoErrorKind::Invalid(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            IoErrorKind::UnsupportedOutput(_) => StatusCode::UNPROCESSABLE_ENTITY,
            _ => StatusCode::INTERNAL_SERVER_ERROR,
        };
        Self::new(status, e.to_string())
    }
}

impl From<PipelineError> for ApiError {
    fn from(e: PipelineError) -> Self {
        match e {
            PipelineError::Io(io) => io.into(),
            PipelineError::Preset(_)
            | PipelineError::InvalidSetting(_)
            | PipelineError::Compute(_)
            | PipelineError::NotANormalMap { .. } => Self::unprocessable(e.to_string()),
        }
    }
}

/// `1.5 GiB`, `256 MiB`, `12 KiB`, `100 bytes`.
pub(crate) fn human_bytes(n: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (unit, size) in UNITS {
        if n >= size {
            let v = n as f64 / size as f64;
            return if v.fract() == 0.0 {
                format!("{v:.0} {unit}")
            } else {
                format!("{v:.1} {unit}")
            };
        }
    }
    format!("{n} bytes")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_well() {
        assert_eq!(human_bytes(256 << 20), "256 MiB");
        assert_eq!(human_bytes(1536 << 20), "1.5 GiB");
        assert_eq!(human_bytes(10), "10 bytes");
    }

    #[test]
    fn messages_are_one_line() {
        let e = ApiError::bad_request("a\nb   c");
        assert_eq!(e.message, "a b c");
    }
}
