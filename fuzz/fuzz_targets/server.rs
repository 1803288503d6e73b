//! The server's request parsing, driven through its router in-process (`aomap_server::router`,
//! no socket): byte 0 picks the route, the rest is the request body.
//!
//! * uploads (`POST /api/images`) as a raw body and as a multipart form;
//! * settings JSON for a preview (`/ao`, on a proxy and at full resolution), a download
//!   (`/download`, every output format) and a preset export;
//! * a TOML preset for the import;
//! * a height map and a mask for an image (`/height`, `/mask`).
//!
//! No panic, and every answer a documented status: 2xx, 4xx or 503, never 500.
#![no_main]

use std::io::Cursor;
use std::sync::OnceLock;
use std::time::Duration;

use aomap_server::{router, AppState, ServeConfig};
use axum::body::Body;
use axum::http::{Request, StatusCode};
use axum::Router;
use http_body_util::BodyExt;
use libfuzzer_sys::fuzz_target;
use tokio::runtime::Runtime;
use tower::ServiceExt;

/// The multipart boundary the fuzzed forms are sent with.
const BOUNDARY: &str = "aomapfuzz";

struct Server {
    runtime: Runtime,
    app: Router,
    /// The normal map every settings request computes on.
    normals: Vec<u8>,
    /// Its id, uploaded once.
    id: String,
}

/// A 16 × 16 bumpy normal map as an RGB8 PNG.
fn normal_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(16, 16, |x, y| {
        let nx = (x as f32 * 0.7).sin() * 0.5;
        let ny = (y as f32 * 0.5).cos() * 0.4;
        let nz = (1.0 - nx * nx - ny * ny).sqrt();
        image::Rgb([nx, ny, nz].map(|c| ((c + 1.0) * 127.5).round() as u8))
    });
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
        .expect("encodes");
    out
}

fn server() -> &'static Server {
    static SERVER: OnceLock<Server> = OnceLock::new();
    SERVER.get_or_init(|| {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("a runtime");
        let config = ServeConfig {
            max_upload: 1 << 20,
            max_pixels: 1 << 16,
            max_concurrent: 1,
            queue_wait: Duration::from_secs(30),
            timeout: Duration::from_secs(60),
            cache_bytes: 256 << 20,
            ..ServeConfig::default()
        };
        let app = router(AppState::new(&config).expect("a valid configuration"));
        let normals = normal_png();
        let id = runtime
            .block_on(upload(&app, &normals))
            .expect("the base image uploads");
        Server {
            runtime,
            app,
            normals,
            id,
        }
    })
}

/// Sends `request` and checks the answer's status; returns it with the body.
async fn send(app: &Router, request: Request<Body>) -> (StatusCode, Vec<u8>) {
    let what = format!("{} {}", request.method(), request.uri());
    let response = app.clone().oneshot(request).await.expect("infallible");
    let status = response.status();
    let body = response
        .into_body()
        .collect()
        .await
        .expect("the body is readable")
        .to_bytes()
        .to_vec();
    assert!(
        status.is_success()
            || (status.is_client_error() && status != StatusCode::FORBIDDEN)
            || status == StatusCode::SERVICE_UNAVAILABLE,
        "{what}: {status} {}",
        String::from_utf8_lossy(&body)
    );
    (status, body)
}

fn post(uri: &str, content_type: &str, body: &[u8]) -> Request<Body> {
    Request::post(uri)
        .header("content-type", content_type)
        .body(Body::from(body.to_vec()))
        .expect("a valid request")
}

/// Uploads `bytes` as an image; its id when it was accepted.
async fn upload(app: &Router, bytes: &[u8]) -> Option<String> {
    let request = post(
        "/api/images?name=fuzz.png",
        "application/octet-stream",
        bytes,
    );
    created_id(send(app, request).await)
}

fn created_id((status, body): (StatusCode, Vec<u8>)) -> Option<String> {
    if status != StatusCode::CREATED {
        return None;
    }
    let info: serde_json::Value = serde_json::from_slice(&body).expect("JSON image information");
    Some(info["id"].as_str().expect("an id").to_owned())
}

async fn delete(app: &Router, id: &str) {
    let request = Request::delete(format!("/api/images/{id}"))
        .body(Body::empty())
        .expect("a valid request");
    let (status, _) = send(app, request).await;
    assert_eq!(status, StatusCode::NO_CONTENT);
}

const FORMATS: [&str; 6] = ["png", "exr", "tif", "tga", "dds", "bmp"];

fuzz_target!(|data: &[u8]| {
    let Some((&op, body)) = data.split_first() else {
        return;
    };
    let s = server();
    let app = &s.app;
    let id = &s.id;
    s.runtime.block_on(async {
        match op % 9 {
            0 => {
                let request = post("/api/images?name=a.png", "image/png", body);
                if let Some(new) = created_id(send(app, request).await) {
                    delete(app, &new).await;
                }
            }
            1 => {
                let content_type = format!("multipart/form-data; boundary={BOUNDARY}");
                let request = post("/api/images", &content_type, body);
                if let Some(new) = created_id(send(app, request).await) {
                    delete(app, &new).await;
                }
            }
            2 => {
                let uri = format!("/api/images/{id}/ao?proxy=8&lane=fuzz");
                send(app, post(&uri, "application/json", body)).await;
            }
            3 => {
                let uri = format!("/api/images/{id}/ao");
                send(app, post(&uri, "application/json", body)).await;
            }
            4 => {
                let format = FORMATS[(op / 9) as usize % FORMATS.len()];
                let uri = format!("/api/images/{id}/download?format={format}");
                send(app, post(&uri, "application/json", body)).await;
            }
            5 => {
                send(app, post("/api/presets/export", "application/json", body)).await;
            }
            6 => {
                send(app, post("/api/presets/import", "application/toml", body)).await;
            }
            op => {
                // A fresh image, so that no height map or mask stays for the other requests.
                let image = upload(app, &s.normals).await.expect("the image uploads");
                let map = if op == 7 { "height" } else { "mask" };
                let uri = format!("/api/images/{image}/{map}?name=map.png");
                send(app, post(&uri, "application/octet-stream", body)).await;
                delete(app, &image).await;
            }
        }
    });
});
