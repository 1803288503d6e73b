//! The page: HTML, CSS and JavaScript compiled into the binary, served with a content security
//! policy that forbids any request outside this server.

use axum::extract::Path;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::error::ApiError;

const INDEX: &str = include_str!("../assets/index.html");

/// Embedded files under `/assets/`: name, content type, content.
const ASSETS: &[(&str, &str, &str)] = &[
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/app.js"),
    ),
    (
        "viewer3d.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/viewer3d.js"),
    ),
    (
        "style.css",
        "text/css; charset=utf-8",
        include_str!("../assets/style.css"),
    ),
    (
        "icon.svg",
        "image/svg+xml",
        include_str!("../assets/icon.svg"),
    ),
];

/// Same-origin only: scripts, styles, fetches and images come from this server (images also
/// from `blob:` URLs the page makes of API responses).
const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; \
                   img-src 'self' blob: data:; connect-src 'self'; base-uri 'none'; \
                   form-action 'none'; frame-ancestors 'none'";

fn page_response(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CONTENT_SECURITY_POLICY, CSP),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

/// `GET /`: the page.
pub(crate) async fn index() -> Response {
    page_response("text/html; charset=utf-8", INDEX)
}

/// `GET /assets/{name}`: the page's scripts, styles and icon.
pub(crate) async fn asset(Path(name): Path<String>) -> Response {
    match ASSETS.iter().find(|(n, _, _)| *n == name) {
        Some((_, mime, body)) => page_response(mime, body),
        None => ApiError::new(StatusCode::NOT_FOUND, "no such page asset").into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::INDEX;

    #[test]
    fn the_page_offers_every_output_format_and_reads_dds() {
        for value in ["png8", "png16", "tif8", "tif16", "tga", "exr", "dds"] {
            assert!(
                INDEX.contains(&format!("<option value=\"{value}\">")),
                "{value}"
            );
        }
        let accept = INDEX
            .split("id=\"file-input\"")
            .nth(1)
            .and_then(|rest| rest.split("accept=\"").nth(1))
            .and_then(|rest| rest.split('"').next())
            .unwrap();
        for ext in aomap_io::INPUT_EXTENSIONS {
            assert!(accept.contains(&format!(".{ext},")), "{ext}: {accept}");
        }
    }
}
