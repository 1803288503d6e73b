//! HTTP tests of the API, driven through the router without a socket (and once on a real
//! ephemeral port).

use std::io::{Cursor, Read, Write};
use std::path::Path;
use std::time::Duration;

use aomap_io::OutputFormat;
use aomap_pipeline::{compute_ao, Extras, Method, Settings};
use aomap_server::{router, AppState, ServeConfig};
use axum::body::Body;
use axum::http::{Request, StatusCode};
use axum::Router;
use http_body_util::BodyExt;
use serde_json::{json, Value};
use tower::ServiceExt;

/// A bumpy tangent-space normal map (RGB8 PNG) of `w × h` texels.
fn normal_png(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let nx = (x as f32 * 0.31).sin() * 0.5;
        let ny = (y as f32 * 0.23).cos() * 0.45;
        let nz = (1.0 - nx * nx - ny * ny).sqrt();
        image::Rgb([nx, ny, nz].map(|c| ((c + 1.0) * 127.5).round() as u8))
    });
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

/// A flat normal map (every texel (128, 128, 255)): tiny once compressed.
fn flat_png(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_pixel(w, h, image::Rgb([128, 128, 255]));
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

fn grey_png(w: u32, h: u32) -> Vec<u8> {
    let img = image::GrayImage::from_fn(w, h, |x, y| image::Luma([(x * 7 + y * 3) as u8]));
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

fn app_with(config: ServeConfig) -> (Router, AppState) {
    let state = AppState::new(&config).unwrap();
    (router(state.clone()), state)
}

fn app() -> Router {
    app_with(ServeConfig::default()).0
}

struct Reply {
    status: StatusCode,
    headers: axum::http::HeaderMap,
    body: Vec<u8>,
}

impl Reply {
    fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "not JSON ({e}): {}",
                String::from_utf8_lossy(&self.body[..self.body.len().min(200)])
            )
        })
    }

    /// The error sentence of a JSON error reply.
    fn error(&self) -> String {
        let v = self.json();
        let msg = v["error"].as_str().expect("an error field").to_owned();
        assert!(!msg.is_empty() && !msg.contains('\n'), "{msg}");
        msg
    }
}

async fn send(app: &Router, request: Request<Body>) -> Reply {
    let response = app.clone().oneshot(request).await.unwrap();
    let status = response.status();
    let headers = response.headers().clone();
    let body = response.into_body().collect().await.unwrap().to_bytes();
    Reply {
        status,
        headers,
        body: body.to_vec(),
    }
}

async fn get(app: &Router, uri: &str) -> Reply {
    send(app, Request::get(uri).body(Body::empty()).unwrap()).await
}

async fn post(app: &Router, uri: &str, body: impl Into<Body>) -> Reply {
    send(app, Request::post(uri).body(body.into()).unwrap()).await
}

async fn post_json(app: &Router, uri: &str, body: &Value) -> Reply {
    let request = Request::post(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap();
    send(app, request).await
}

async fn upload(app: &Router, bytes: Vec<u8>) -> Value {
    let reply = post(app, "/api/images?name=wall_normal.png", bytes).await;
    assert_eq!(reply.status, StatusCode::CREATED, "{:?}", reply.json());
    reply.json()
}

/// What the CLI writes for these settings: `encode_scalar_map(compute_ao(...))`.
fn expected_file(png: &[u8], settings: &Settings, format: OutputFormat) -> Vec<u8> {
    let normals =
        aomap_io::decode_packed_normals(png, Path::new("x.png"), &settings.read_options()).unwrap();
    // As `aomap` does: the convention is resolved (detected for `auto`) when it matters.
    let normals = if settings.convention_matters(Extras::default()) {
        aomap_pipeline::resolve_convention(settings.convention, normals).0
    } else {
        normals
    };
    let ao = compute_ao(settings, &normals).unwrap();
    aomap_io::encode_scalar_map(&ao, format, &settings.write_options(false)).unwrap()
}

/// Downloads the AO of image `id` with the JSON settings `body` and checks that it is the file
/// the CLI writes for them (PNG).
async fn assert_download_is_the_cli_file(app: &Router, id: &str, png: &[u8], body: &Value) {
    let settings: Settings = serde_json::from_value(body.clone()).unwrap();
    let reply = post_json(app, &format!("/api/images/{id}/download"), body).await;
    assert_eq!(reply.status, StatusCode::OK, "{body}");
    assert_eq!(
        reply.body,
        expected_file(png, &settings, OutputFormat::Png),
        "{body}"
    );
}

/// A window cut out of a tileable synthetic rock map (`crop = None`: the whole map), as PNG.
fn rock_png(crop: Option<(usize, usize)>) -> Vec<u8> {
    use aomap_synth::{generate, normals_from_height, Kind};
    let map = normals_from_height(&generate(Kind::Rock, 128, 96, 6), aomap::Wrap::Repeat);
    let (w, h) = crop.unwrap_or((128, 96));
    let mut img = image::RgbImage::new(w as u32, h as u32);
    let rgb = map.to_rgb8(aomap::Convention::OpenGl);
    for y in 0..h {
        for x in 0..w {
            let i = ((y + 4) % 96 * 128 + (x + 7) % 128) * 3;
            img.put_pixel(
                x as u32,
                y as u32,
                image::Rgb([rgb[i], rgb[i + 1], rgb[i + 2]]),
            );
        }
    }
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

#[tokio::test]
async fn auto_wrap_is_decided_once_on_the_full_map() {
    let app = app();
    for (crop, wrap) in [(Some((90, 70)), "clamp"), (None, "repeat")] {
        let png = rock_png(crop);
        let id = upload(&app, png.clone()).await["id"]
            .as_str()
            .unwrap()
            .to_owned();
        let body = json!({ "wrap": "auto", "method": "horizon", "radius": 6.0, "directions": 4 });
        assert_download_is_the_cli_file(&app, &id, &png, &body).await;
        for query in ["", "?proxy=32"] {
            let shown = post_json(&app, &format!("/api/images/{id}/ao{query}"), &body).await;
            assert_eq!(shown.status, StatusCode::OK);
            let used = shown.headers["x-aomap-wrap"].to_str().unwrap();
            assert_eq!(used, format!("{wrap} (auto)"), "{query}");
        }
        let fixed = post_json(&app, &format!("/api/images/{id}/ao"), &json!({})).await;
        assert_eq!(fixed.headers["x-aomap-wrap"].to_str().unwrap(), "repeat");
    }
}

#[tokio::test]
async fn upload_reports_what_was_detected() {
    let app = app();
    let info = upload(&app, normal_png(40, 24)).await;
    assert_eq!(info["width"], 40);
    assert_eq!(info["height"], 24);
    assert_eq!(info["channels"], 3);
    assert_eq!(info["sample"], "8-bit");
    assert_eq!(info["format"], "PNG");
    assert_eq!(info["name"], "wall_normal.png");
    let id = info["id"].as_str().unwrap();
    let again = get(&app, &format!("/api/images/{id}")).await;
    assert_eq!(again.status, StatusCode::OK);
    assert_eq!(again.json(), info);
    let list = get(&app, "/api/images").await.json();
    assert_eq!(list["images"][0]["id"], info["id"]);
}

#[tokio::test]
async fn multipart_uploads_work() {
    let app = app();
    let png = normal_png(16, 16);
    let boundary = "XbOuNdArYx";
    let mut body = Vec::new();
    write!(
        body,
        "--{boundary}\r\nContent-Disposition: form-data; name=\"note\"\r\n\r\nhello\r\n\
         --{boundary}\r\nContent-Disposition: form-data; name=\"file\"; \
         filename=\"dir/rock_nrm.png\"\r\nContent-Type: image/png\r\n\r\n"
    )
    .unwrap();
    body.extend_from_slice(&png);
    write!(body, "\r\n--{boundary}--\r\n").unwrap();
    let request = Request::post("/api/images")
        .header(
            "content-type",
            format!("multipart/form-data; boundary={boundary}"),
        )
        .body(Body::from(body))
        .unwrap();
    let reply = send(&app, request).await;
    assert_eq!(reply.status, StatusCode::CREATED, "{:?}", reply.json());
    assert_eq!(reply.json()["name"], "rock_nrm.png");
    assert_eq!(reply.json()["width"], 16);
}

#[tokio::test]
async fn every_method_computes_and_downloads_match_the_cli_bytes() {
    let app = app();
    let png = normal_png(48, 32);
    let id = upload(&app, png.clone()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    for &method in Method::ALL {
        let settings = Settings {
            method,
            strength: 3.0,
            ..Settings::default()
        };
        let body = serde_json::to_value(&settings).unwrap();
        let preview = post_json(&app, &format!("/api/images/{id}/ao"), &body).await;
        assert_eq!(
            preview.status,
            StatusCode::OK,
            "{method}: {}",
            preview.error()
        );
        assert_eq!(preview.headers["content-type"], "image/png");
        assert_eq!(preview.headers["x-aomap-width"], "48");
        let shown = image::load_from_memory(&preview.body).unwrap();
        assert_eq!((shown.width(), shown.height()), (48, 32));
        let proxy = post_json(&app, &format!("/api/images/{id}/ao?proxy=24"), &body).await;
        assert_eq!(proxy.status, StatusCode::OK, "{method}: {}", proxy.error());
        assert_eq!(proxy.headers["x-aomap-scale"], "2");

        for (format, bits, query) in [
            (OutputFormat::Png, 8, "png"),
            (OutputFormat::Png, 16, "png"),
            (OutputFormat::Exr, 8, "exr"),
            (OutputFormat::Tiff, 16, "tif"),
            (OutputFormat::Dds, 8, "dds"),
        ] {
            let mut s = settings.clone();
            s.output.bits = if bits == 16 {
                aomap_io::BitDepth::Sixteen
            } else {
                aomap_io::BitDepth::Eight
            };
            let body = serde_json::to_value(&s).unwrap();
            let reply = post_json(
                &app,
                &format!("/api/images/{id}/download?format={query}"),
                &body,
            )
            .await;
            assert_eq!(reply.status, StatusCode::OK, "{method} {query}");
            assert_eq!(
                reply.body,
                expected_file(&png, &s, format),
                "{method} {query} {bits}-bit"
            );
            let disposition = reply.headers["content-disposition"].to_str().unwrap();
            assert!(
                disposition.contains(&format!("wall_ao.{}", format.extension())),
                "{disposition}"
            );
        }
    }
}

#[tokio::test]
async fn settings_are_applied_like_the_cli() {
    let app = app();
    let png = normal_png(30, 30);
    let id = upload(&app, png.clone()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    // A partial settings object: the rest keep their defaults, as in a preset.
    let body = json!({
        "step": 2.5,
        "wrap": "clamp",
        "convention": "directx",
        "post": { "gamma": 2.2, "invert": true }
    });
    assert_download_is_the_cli_file(&app, &id, &png, &body).await;
    // Back to OpenGL: the normals are decoded again with that convention.
    let mut gl = body.clone();
    gl["convention"] = json!("opengl");
    assert_download_is_the_cli_file(&app, &id, &png, &gl).await;
    // A method that depends on the convention: fixed and detected.
    for convention in ["auto", "directx", "opengl"] {
        let body = json!({ "method": "horizon", "radius": 6.0, "directions": 4, "convention": convention });
        assert_download_is_the_cli_file(&app, &id, &png, &body).await;
        let shown = post_json(&app, &format!("/api/images/{id}/ao"), &body).await;
        let used = shown.headers["x-aomap-convention"].to_str().unwrap();
        assert!(
            used.contains(if convention == "directx" {
                "directx"
            } else {
                ""
            }),
            "{used}"
        );
        if convention == "auto" {
            assert!(used.contains("auto"), "{used}");
        }
    }
}

#[tokio::test]
async fn proxies_are_downscaled_normals() {
    let app = app();
    let id = upload(&app, normal_png(200, 120)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let reply = post_json(
        &app,
        &format!("/api/images/{id}/ao?proxy=64&lane=page"),
        &json!({"step": 3.0}),
    )
    .await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.error());
    assert_eq!(reply.headers["x-aomap-scale"], "4");
    let shown = image::load_from_memory(&reply.body).unwrap();
    assert_eq!((shown.width(), shown.height()), (50, 30));
    // A proxy at least as large as the image is the image itself.
    let reply = post_json(&app, &format!("/api/images/{id}/ao?proxy=4096"), &json!({})).await;
    assert_eq!(reply.headers["x-aomap-scale"], "1");
    assert_eq!(reply.headers["x-aomap-width"], "200");
}

#[tokio::test]
async fn presets_round_trip() {
    let app = app();
    let settings = json!({
        "method": "differential",
        "step": 1.75,
        "strength": 0.3,
        "post": { "black": 0.05, "white": 0.95 },
        "output": { "bits": 16 }
    });
    let reply = post_json(&app, "/api/presets/export", &settings).await;
    assert_eq!(reply.status, StatusCode::OK);
    let toml = String::from_utf8(reply.body).unwrap();
    let parsed = Settings::from_toml(&toml).unwrap();
    assert_eq!(parsed.step, 1.75);
    assert_eq!(parsed.output.bits, aomap_io::BitDepth::Sixteen);
    assert_eq!(toml, parsed.to_toml());

    let reply = post(&app, "/api/presets/import", toml.clone()).await;
    assert_eq!(reply.status, StatusCode::OK);
    let back: Settings = serde_json::from_value(reply.json()).unwrap();
    assert_eq!(back, parsed);

    let reply = post(&app, "/api/presets/import", "step = 2.0\nstrenght = 1\n").await;
    assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY);
    let msg = reply.error();
    assert!(msg.contains("line 2") && msg.contains("strenght"), "{msg}");
    let reply = post(&app, "/api/presets/import", "step = 0.0\n").await;
    assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY);
    reply.error();
}

#[tokio::test]
async fn methods_describe_every_method() {
    let app = app();
    let reply = get(&app, "/api/methods").await;
    assert_eq!(reply.status, StatusCode::OK);
    let v = reply.json();
    let names: Vec<&str> = v["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    let expected: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    assert_eq!(names, expected);
    assert_eq!(
        v["defaults"],
        serde_json::to_value(Settings::default()).unwrap()
    );
    for m in v["methods"].as_array().unwrap() {
        for p in m["params"].as_array().unwrap() {
            assert!(p["key"].is_string() && p["label"].is_string());
        }
    }
    assert_eq!(get(&app, "/api/info").await.json()["name"], "aomap");
}

#[tokio::test]
async fn bad_uploads_are_refused_with_a_sentence() {
    let app = app();
    let reply = post(&app, "/api/images", b"this is not an image at all".to_vec()).await;
    assert_eq!(reply.status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert!(reply.error().contains("not an image"));

    let reply = post(&app, "/api/images", grey_png(8, 8)).await;
    assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(reply.error().contains("single-channel"));

    let reply = post(&app, "/api/images", Vec::<u8>::new()).await;
    assert_eq!(reply.status, StatusCode::BAD_REQUEST);
    reply.error();

    let mut truncated = normal_png(64, 64);
    truncated.truncate(truncated.len() / 2);
    let reply = post(&app, "/api/images", truncated).await;
    assert!(reply.status.is_client_error(), "{}", reply.status);
    reply.error();
}

#[tokio::test]
async fn limits_are_enforced() {
    let (app, _) = app_with(ServeConfig {
        max_upload: 2000,
        max_pixels: 50 * 50,
        ..ServeConfig::default()
    });
    let big = normal_png(200, 200);
    assert!(big.len() > 2000);
    let reply = post(&app, "/api/images", big.clone()).await;
    assert_eq!(reply.status, StatusCode::PAYLOAD_TOO_LARGE);
    assert!(reply.error().contains("limit"));

    // A declared Content-Length over the limit is refused before the body is read.
    let request = Request::post("/api/images")
        .header("content-length", big.len().to_string())
        .body(Body::from(big))
        .unwrap();
    let reply = send(&app, request).await;
    assert_eq!(reply.status, StatusCode::PAYLOAD_TOO_LARGE);
    reply.error();

    // Small in bytes, too many texels.
    let wide = flat_png(60, 60);
    assert!(wide.len() <= 2000, "{}", wide.len());
    let reply = post(&app, "/api/images", wide).await;
    assert_eq!(reply.status, StatusCode::PAYLOAD_TOO_LARGE);
    assert!(reply.error().contains("texels"));
}

#[tokio::test]
async fn bad_settings_and_ids_are_refused_with_a_sentence() {
    let app = app();
    let id = upload(&app, normal_png(16, 16)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let ao = format!("/api/images/{id}/ao");

    let reply = post_json(&app, &ao, &json!({"method": "voodoo"})).await;
    assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(reply.error().contains("unknown method 'voodoo'"));

    for bad in [
        json!({"step": 0.0}),
        json!({"step": -2.0}),
        json!({"post": {"gamma": 0.0}}),
        json!({"post": {"black": 0.8, "white": 0.2}}),
        json!({"output": {"bits": 12}}),
        json!({"strenght": 2.0}),
        json!({"step": "far"}),
    ] {
        let reply = post_json(&app, &ao, &bad).await;
        assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY, "{bad}");
        reply.error();
    }

    let reply = post(&app, &ao, "{not json").await;
    assert_eq!(reply.status, StatusCode::BAD_REQUEST);
    reply.error();

    let reply = post_json(
        &app,
        &format!("/api/images/{id}/download?format=jpeg"),
        &json!({}),
    )
    .await;
    assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(reply.error().contains("jpeg"));

    for uri in [
        "/api/images/0123456789abcdef/ao",
        "/api/images/..%2F..%2Fetc%2Fpasswd/download",
    ] {
        let reply = post_json(&app, uri, &json!({})).await;
        assert_eq!(reply.status, StatusCode::NOT_FOUND, "{uri}");
        assert!(reply.error().contains("no image"));
    }
    let reply = get(&app, "/api/images/nope/normal.png").await;
    assert_eq!(reply.status, StatusCode::NOT_FOUND);
    reply.error();

    let reply = get(&app, "/api/nothing").await;
    assert_eq!(reply.status, StatusCode::NOT_FOUND);
    reply.error();
    let reply = send(
        &app,
        Request::delete("/api/methods").body(Body::empty()).unwrap(),
    )
    .await;
    assert_eq!(reply.status, StatusCode::METHOD_NOT_ALLOWED);
    reply.error();

    let reply = send(
        &app,
        Request::delete(format!("/api/images/{id}"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(reply.status, StatusCode::NO_CONTENT);
    let reply = post_json(&app, &ao, &json!({})).await;
    assert_eq!(reply.status, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn a_full_server_answers_busy() {
    let (app, state) = app_with(ServeConfig {
        max_concurrent: 1,
        queue_wait: Duration::from_millis(50),
        ..ServeConfig::default()
    });
    let id = upload(&app, normal_png(16, 16)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let slots = state.compute_slots();
    let held = slots.clone().acquire_owned().await.unwrap();
    let reply = post_json(&app, &format!("/api/images/{id}/ao"), &json!({})).await;
    assert_eq!(reply.status, StatusCode::SERVICE_UNAVAILABLE);
    assert!(reply.error().contains("busy"));
    drop(held);
    let reply = post_json(&app, &format!("/api/images/{id}/ao"), &json!({})).await;
    assert_eq!(reply.status, StatusCode::OK);
}

#[tokio::test]
async fn newer_requests_in_a_lane_supersede_waiting_ones() {
    let (app, state) = app_with(ServeConfig {
        max_concurrent: 1,
        ..ServeConfig::default()
    });
    let id = upload(&app, normal_png(16, 16)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let held = state.compute_slots().acquire_owned().await.unwrap();
    let uri = format!("/api/images/{id}/ao?lane=drag&proxy=8");
    let older = {
        let (app, uri) = (app.clone(), uri.clone());
        tokio::spawn(async move { post_json(&app, &uri, &json!({"step": 1.0})).await })
    };
    tokio::time::sleep(Duration::from_millis(50)).await;
    let newer = {
        let (app, uri) = (app.clone(), uri.clone());
        tokio::spawn(async move { post_json(&app, &uri, &json!({"step": 2.0})).await })
    };
    tokio::time::sleep(Duration::from_millis(50)).await;
    drop(held);
    let older = older.await.unwrap();
    let newer = newer.await.unwrap();
    assert_eq!(older.status, StatusCode::CONFLICT);
    assert!(older.error().contains("superseded"));
    assert_eq!(newer.status, StatusCode::OK);
}

#[tokio::test]
async fn twenty_concurrent_requests_are_all_answered() {
    let (app, _) = app_with(ServeConfig {
        max_concurrent: 2,
        ..ServeConfig::default()
    });
    let png = normal_png(64, 64);
    let id = upload(&app, png.clone()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let mut tasks = Vec::new();
    for i in 0..20 {
        let (app, id) = (app.clone(), id.clone());
        tasks.push(tokio::spawn(async move {
            let settings = Settings {
                step: 0.5 + i as f64 * 0.25,
                strength: 1.0 + (i % 3) as f64,
                ..Settings::default()
            };
            let body = serde_json::to_value(&settings).unwrap();
            let reply = post_json(&app, &format!("/api/images/{id}/download"), &body).await;
            (settings, reply)
        }));
    }
    for task in tasks {
        let (settings, reply) = task.await.unwrap();
        assert_eq!(reply.status, StatusCode::OK);
        assert_eq!(
            reply.body,
            expected_file(&png, &settings, OutputFormat::Png)
        );
    }
}

#[tokio::test]
async fn the_page_is_served_without_outside_requests() {
    let app = app();
    let page = get(&app, "/").await;
    assert_eq!(page.status, StatusCode::OK);
    let html = String::from_utf8(page.body.clone()).unwrap();
    assert!(html.contains("<title>"));
    let csp = page.headers["content-security-policy"].to_str().unwrap();
    assert!(csp.contains("connect-src 'self'"));
    for asset in ["app.js", "viewer3d.js", "style.css"] {
        let reply = get(&app, &format!("/assets/{asset}")).await;
        assert_eq!(reply.status, StatusCode::OK, "{asset}");
        let text = String::from_utf8(reply.body).unwrap();
        assert!(
            !text.contains("http://") && !text.contains("https://"),
            "{asset}"
        );
    }
    assert!(!html.contains("https://"));
    assert_eq!(
        get(&app, "/assets/nope.js").await.status,
        StatusCode::NOT_FOUND
    );
}

#[tokio::test]
async fn other_host_names_are_refused_on_loopback() {
    let app = app();
    for (host, status) in [
        ("127.0.0.1:8080", StatusCode::OK),
        ("localhost:8080", StatusCode::OK),
        ("rebound.example:8080", StatusCode::FORBIDDEN),
    ] {
        let request = Request::get("/api/info")
            .header("host", host)
            .body(Body::empty())
            .unwrap();
        let reply = send(&app, request).await;
        assert_eq!(reply.status, status, "{host}");
        if status != StatusCode::OK {
            reply.error();
        }
    }
}

#[tokio::test]
async fn other_web_pages_cannot_change_state() {
    let app = app();
    let body = || Body::from("text/plain body a page can send without asking");
    let post = |origin: Option<&str>, site: Option<&str>| {
        let mut r = Request::post("/api/images")
            .header("host", "127.0.0.1:8080")
            .header("content-type", "text/plain");
        if let Some(o) = origin {
            r = r.header("origin", o);
        }
        if let Some(s) = site {
            r = r.header("sec-fetch-site", s);
        }
        r.body(body()).unwrap()
    };
    for (origin, site) in [
        (Some("http://evil.example"), None),
        (Some("http://127.0.0.1:9999"), None),
        (Some("https://127.0.0.1:8080"), None),
        (Some("null"), None),
        (None, Some("cross-site")),
        (None, Some("same-site")),
    ] {
        let reply = send(&app, post(origin, site)).await;
        assert_eq!(reply.status, StatusCode::FORBIDDEN, "{origin:?} {site:?}");
        assert!(reply.error().contains("cross-origin"));
        assert!(!reply.headers.contains_key("access-control-allow-origin"));
    }
    // The page itself, and programs (no Origin, no Sec-Fetch-Site), get through to the
    // handler (which refuses this body as not multipart).
    for (origin, site) in [
        (Some("http://127.0.0.1:8080"), Some("same-origin")),
        (None, Some("same-origin")),
        (None, None),
    ] {
        let reply = send(&app, post(origin, site)).await;
        assert_ne!(reply.status, StatusCode::FORBIDDEN, "{origin:?} {site:?}");
    }
    // Reads are not state changes.
    let read = Request::get("/api/info")
        .header("host", "127.0.0.1:8080")
        .header("origin", "http://evil.example")
        .body(Body::empty())
        .unwrap();
    let reply = send(&app, read).await;
    assert_eq!(reply.status, StatusCode::OK);
    assert!(!reply.headers.contains_key("access-control-allow-origin"));
}

#[tokio::test]
async fn normal_map_is_served_for_display() {
    let app = app();
    let png = normal_png(20, 10);
    let id = upload(&app, png.clone()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let reply = get(&app, &format!("/api/images/{id}/normal.png")).await;
    assert_eq!(reply.status, StatusCode::OK);
    let shown = image::load_from_memory(&reply.body).unwrap().to_rgb8();
    let original = image::load_from_memory(&png).unwrap().to_rgb8();
    assert_eq!(shown, original);
}

#[test]
fn a_real_socket_serves_and_shuts_down() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let state = AppState::new(&ServeConfig::default()).unwrap();
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let server = tokio::spawn(aomap_server::serve_on(listener, state, async {
            let _ = stopped.await;
        }));
        let reply = tokio::task::spawn_blocking(move || {
            let mut s = std::net::TcpStream::connect(addr).unwrap();
            s.write_all(b"GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
                .unwrap();
            let mut text = String::new();
            s.read_to_string(&mut text).unwrap();
            text
        })
        .await
        .unwrap();
        assert!(reply.starts_with("HTTP/1.1 200"), "{reply}");
        assert!(reply.contains("\"max_pixels\""), "{reply}");
        stop.send(()).unwrap();
        tokio::time::timeout(Duration::from_secs(5), server)
            .await
            .expect("graceful shutdown")
            .unwrap()
            .unwrap();
    });
}

#[tokio::test]
async fn image_memory_is_bounded() {
    // Each 32×32 RGB8 image is counted for 4 KiB of overhead, 3 KiB of pixels and 4 KiB of AO.
    let (app, state) = app_with(ServeConfig {
        cache_bytes: 24 << 10,
        ..ServeConfig::default()
    });
    let mut ids = Vec::new();
    for _ in 0..4 {
        ids.push(upload(&app, normal_png(32, 32)).await["id"].clone());
    }
    assert_eq!(state.cached_images(), 2);
    let first = ids[0].as_str().unwrap();
    assert_eq!(
        get(&app, &format!("/api/images/{first}")).await.status,
        StatusCode::NOT_FOUND
    );
    let last = ids[3].as_str().unwrap();
    assert_eq!(
        get(&app, &format!("/api/images/{last}")).await.status,
        StatusCode::OK
    );
    let reply = post(&app, "/api/images", normal_png(64, 64)).await;
    assert_eq!(reply.status, StatusCode::PAYLOAD_TOO_LARGE);
    reply.error();
}

#[tokio::test]
async fn the_number_of_images_is_bounded() {
    let (app, state) = app_with(ServeConfig {
        max_images: 2,
        ..ServeConfig::default()
    });
    let mut ids = Vec::new();
    for _ in 0..3 {
        ids.push(upload(&app, flat_png(4, 4)).await["id"].clone());
    }
    assert_eq!(state.cached_images(), 2);
    let first = ids[0].as_str().unwrap();
    let reply = get(&app, &format!("/api/images/{first}")).await;
    assert_eq!(reply.status, StatusCode::NOT_FOUND);
    reply.error();
    let info = get(&app, "/api/info").await.json();
    assert_eq!(info["limits"]["max_images"], 2);
}

#[tokio::test]
async fn uploaded_height_maps_and_masks_count_in_the_image_memory() {
    // Each 32×32 RGB8 image is counted for 11 KiB (4 KiB of overhead, 3 KiB of pixels, 4 KiB
    // of AO); a 32×32 height map or mask for 4 KiB more (one f32 plane).
    let (app, state) = app_with(ServeConfig {
        cache_bytes: 28 << 10,
        ..ServeConfig::default()
    });
    let png = normal_png(32, 32);
    let first = upload(&app, png.clone()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let second = upload(&app, png).await["id"].as_str().unwrap().to_owned();
    assert_eq!(state.cached_bytes(), 22 << 10);

    let reply = post(
        &app,
        &format!("/api/images/{second}/height?name=h.png"),
        grey_png(32, 32),
    )
    .await;
    assert_eq!(reply.status, StatusCode::OK, "{:?}", reply.json());
    assert_eq!(state.cached_bytes(), 26 << 10);
    assert_eq!(state.cached_images(), 2);

    // The mask does not fit beside both images: the least recently used one is dropped.
    let reply = post(
        &app,
        &format!("/api/images/{second}/mask?name=m.png"),
        grey_png(32, 32),
    )
    .await;
    assert_eq!(reply.status, StatusCode::OK, "{:?}", reply.json());
    assert_eq!(state.cached_images(), 1);
    assert_eq!(state.cached_bytes(), 19 << 10);
    let gone = get(&app, &format!("/api/images/{first}")).await;
    assert_eq!(gone.status, StatusCode::NOT_FOUND);

    // Clearing them gives their bytes back.
    for (kind, left) in [("height", 15 << 10), ("mask", 11 << 10)] {
        let reply = send(
            &app,
            Request::delete(format!("/api/images/{second}/{kind}"))
                .body(Body::empty())
                .unwrap(),
        )
        .await;
        assert_eq!(reply.status, StatusCode::NO_CONTENT);
        assert_eq!(state.cached_bytes(), left, "{kind}");
    }

    // A height map that cannot fit beside its image even alone is refused.
    let reply = post(
        &app,
        &format!("/api/images/{second}/height?name=big.png"),
        grey_png(80, 80),
    )
    .await;
    assert_eq!(reply.status, StatusCode::PAYLOAD_TOO_LARGE);
    assert!(reply.error().contains("image memory"), "{}", reply.error());
    assert_eq!(state.cached_bytes(), 11 << 10);
}

#[tokio::test]
async fn huge_settings_bodies_are_refused_before_they_are_read() {
    let app = app();
    let id = upload(&app, flat_png(8, 8)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let huge = format!("{{\"step\": 1.0, \"pad\": \"{}\"}}", "x".repeat(2 << 20));
    for uri in [
        format!("/api/images/{id}/ao"),
        format!("/api/images/{id}/download"),
        "/api/presets/export".to_owned(),
        "/api/presets/import".to_owned(),
    ] {
        // Declared in Content-Length, and streamed without one.
        let declared = Request::post(&uri)
            .header("content-type", "application/json")
            .header("content-length", huge.len().to_string())
            .body(Body::from(huge.clone()))
            .unwrap();
        let reply = send(&app, declared).await;
        assert_eq!(reply.status, StatusCode::PAYLOAD_TOO_LARGE, "{uri}");
        assert!(reply.error().contains("1 MiB"), "{uri}: {}", reply.error());
        let reply = post(&app, &uri, huge.clone()).await;
        assert_eq!(reply.status, StatusCode::PAYLOAD_TOO_LARGE, "{uri}");
        reply.error();
    }
}

#[tokio::test]
async fn a_superseded_full_computation_stops_and_shows_its_progress_meanwhile() {
    // Long enough to run for minutes if nothing stopped it; the server's timeout would then
    // answer 503 instead of the 409 of a cancelled computation.
    let (app, _) = app_with(ServeConfig {
        max_concurrent: 2,
        timeout: Duration::from_secs(60),
        ..ServeConfig::default()
    });
    let id = upload(&app, normal_png(160, 160)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let idle = get(&app, &format!("/api/images/{id}/progress")).await;
    assert_eq!(idle.status, StatusCode::OK);
    assert!(idle.json()["stage"].is_null());
    let uri = format!("/api/images/{id}/ao?lane=page");
    let slow = json!({"method": "raytrace", "rays": 1024, "radius": 64.0});
    let older = {
        let (app, uri) = (app.clone(), uri.clone());
        tokio::spawn(async move { post_json(&app, &uri, &slow).await })
    };
    // The page polls the progress while it waits.
    let mut seen = Value::Null;
    for _ in 0..400 {
        let p = get(&app, &format!("/api/images/{id}/progress"))
            .await
            .json();
        if p["stage"] == "raytrace" {
            seen = p;
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    assert_eq!(seen["stage"], "raytrace", "{seen}");
    assert_eq!(seen["lane"], "page");
    assert!(seen["seconds"].as_f64().unwrap() >= 0.0);
    let newer = post_json(&app, &format!("{uri}&proxy=8"), &json!({})).await;
    assert_eq!(newer.status, StatusCode::OK);
    let older = older.await.unwrap();
    assert_eq!(older.status, StatusCode::CONFLICT, "{:?}", older.json());
    assert!(older.error().contains("superseded"));
    let done = get(&app, &format!("/api/images/{id}/progress"))
        .await
        .json();
    assert!(done["stage"].is_null(), "{done}");
}

#[tokio::test]
async fn an_uploaded_height_map_is_used_as_the_command_line_uses_it() {
    let app = app();
    // Bumps of a few texels' relief: the normal map and, at half the size (the same aspect
    // ratio: resampled to the normal map's), its height map as 8-bit grey.
    let bumps = |x: f32, y: f32| 3.0 * (x * 0.35).sin() * (y * 0.3).cos();
    let surface = aomap::ScalarMap::from_fn(48, 32, |x, y| bumps(x as f32, y as f32)).unwrap();
    let rgb =
        aomap::normals_from_height(&surface, aomap::Wrap::Clamp).to_rgb8(aomap::Convention::OpenGl);
    let mut png = Vec::new();
    image::RgbImage::from_raw(48, 32, rgb)
        .unwrap()
        .write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let grey = image::GrayImage::from_fn(24, 16, |x, y| {
        let v = bumps(2.0 * x as f32 + 0.5, 2.0 * y as f32 + 0.5);
        image::Luma([(127.5 + 40.0 * v).round() as u8])
    });
    let mut height = Vec::new();
    grey.write_to(&mut Cursor::new(&mut height), image::ImageFormat::Png)
        .unwrap();
    let id = upload(&app, png.clone()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let uri = format!("/api/images/{id}/height?name=wall_height.png");
    let reply = post(&app, &uri, height.clone()).await;
    assert_eq!(reply.status, StatusCode::OK, "{:?}", reply.json());
    let info = reply.json();
    assert_eq!(
        (info["width"].as_u64(), info["height"].as_u64()),
        (Some(24), Some(16))
    );
    assert_eq!(info["name"], "wall_height.png");
    assert!(info["fit"]["r"].as_f64().unwrap() > 0.5, "{info}");
    assert_eq!(info["fit"]["resampled"], true);
    assert_eq!(info["fit"]["used"], true);

    for method in ["horizon", "combined"] {
        let body = json!({ "method": method });
        let reply = post_json(&app, &format!("/api/images/{id}/download"), &body).await;
        assert_eq!(reply.status, StatusCode::OK);
        // What `aomap --height wall_height.png` writes.
        let settings: Settings = serde_json::from_value(body.clone()).unwrap();
        let normals =
            aomap_io::decode_packed_normals(&png, Path::new("x.png"), &settings.read_options())
                .unwrap();
        let raw = aomap_pipeline::height_map::RawHeight {
            map: aomap_io::decode_grey_map(&height, Path::new("h.png"), &Default::default())
                .unwrap(),
            origin: aomap_pipeline::height_map::Origin::Memory,
        };
        let baked = aomap_pipeline::bake_normals(
            &settings,
            normals,
            None,
            Some(std::borrow::Cow::Owned(raw)),
            Extras::default(),
        )
        .unwrap();
        let expected = aomap_io::encode_scalar_map(
            &baked.outputs.ao,
            OutputFormat::Png,
            &settings.write_options(false),
        )
        .unwrap();
        assert_eq!(reply.body, expected, "{method}");
        let shown = post_json(&app, &format!("/api/images/{id}/ao"), &body).await;
        assert_eq!(shown.headers["x-aomap-height"], "wall_height.png");
        assert_ne!(
            reply.body,
            expected_file(&png, &settings, OutputFormat::Png),
            "{method}: the height map changes the AO"
        );
    }
    // Differential ignores it; a proxy uses it too; removing it restores the plain AO.
    let shown = post_json(
        &app,
        &format!("/api/images/{id}/ao"),
        &json!({"method": "differential"}),
    )
    .await;
    assert_eq!(shown.headers["x-aomap-height"], "");
    let proxy = post_json(
        &app,
        &format!("/api/images/{id}/ao?proxy=16"),
        &json!({"method": "horizon"}),
    )
    .await;
    assert_eq!(proxy.status, StatusCode::OK);
    assert_eq!(proxy.headers["x-aomap-height"], "wall_height.png");
    let gone = send(
        &app,
        Request::delete(format!("/api/images/{id}/height"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(gone.status, StatusCode::NO_CONTENT);
    let body = json!({ "method": "horizon" });
    assert_download_is_the_cli_file(&app, &id, &png, &body).await;
    // Not an image: a clear refusal.
    let bad = post(&app, &uri, b"not an image".to_vec()).await;
    assert!(bad.status.is_client_error(), "{}", bad.status);
    assert!(bad.error().contains("wall_height.png"), "{}", bad.error());
}

#[tokio::test]
async fn an_uploaded_mask_is_used_as_the_command_line_uses_it() {
    let app = app();
    let png = normal_png(40, 24);
    let id = upload(&app, png.clone()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    // The left half is the surface.
    let mask_img =
        image::GrayImage::from_fn(40, 24, |x, _| image::Luma([if x < 20 { 255 } else { 0 }]));
    let mut mask = Vec::new();
    mask_img
        .write_to(&mut Cursor::new(&mut mask), image::ImageFormat::Png)
        .unwrap();
    let uri = format!("/api/images/{id}/mask?name=wall_mask.png");
    let reply = post(&app, &uri, mask.clone()).await;
    assert_eq!(reply.status, StatusCode::OK, "{:?}", reply.json());
    assert_eq!(reply.json()["valid"], 0.5);
    for body in [
        json!({}),
        json!({"method": "horizon", "post": {"fill": 0.25}}),
    ] {
        let reply = post_json(&app, &format!("/api/images/{id}/download"), &body).await;
        assert_eq!(
            reply.status,
            StatusCode::OK,
            "{:?}",
            String::from_utf8_lossy(&reply.body)
        );
        // What `aomap --mask wall_mask.png` writes.
        let settings: Settings = serde_json::from_value(body.clone()).unwrap();
        let normals =
            aomap_io::decode_packed_normals(&png, Path::new("x.png"), &settings.read_options())
                .unwrap();
        let normals = if settings.convention_matters(Extras::default()) {
            aomap_pipeline::resolve_convention(settings.convention, normals).0
        } else {
            normals
        };
        let m =
            aomap_io::decode_mask_bytes(&mask, Path::new("m.png"), &Default::default()).unwrap();
        let out =
            aomap_pipeline::run::compute_covered(&settings, &normals, Some(&m), Extras::default())
                .unwrap();
        let expected =
            aomap_io::encode_scalar_map(&out.ao, OutputFormat::Png, &settings.write_options(false))
                .unwrap();
        assert_eq!(reply.body, expected, "{body}");
        let shown = post_json(&app, &format!("/api/images/{id}/ao?proxy=16"), &body).await;
        assert_eq!(shown.status, StatusCode::OK);
        assert_eq!(shown.headers["x-aomap-mask"], "wall_mask.png");
    }
    // A mask of another size is refused with a sentence naming it.
    let small = grey_png(20, 12);
    let bad = post(&app, &uri, small).await;
    assert_eq!(bad.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        bad.error().contains("wall_mask.png: the mask is 20x12"),
        "{}",
        bad.error()
    );
    let gone = send(
        &app,
        Request::delete(format!("/api/images/{id}/mask"))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(gone.status, StatusCode::NO_CONTENT);
    assert_download_is_the_cli_file(&app, &id, &png, &json!({})).await;
}

#[tokio::test]
async fn a_request_whose_client_goes_away_gives_its_slot_back() {
    // One slot; the first request would hold it for minutes. Its client goes away (the task
    // that waits is aborted, as a closed connection drops the handler): the computation stops
    // and the next request gets the slot within the queue wait, instead of a 503.
    let (app, _) = app_with(ServeConfig {
        max_concurrent: 1,
        queue_wait: Duration::from_secs(3),
        ..ServeConfig::default()
    });
    let id = upload(&app, normal_png(160, 160)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let slow = json!({"method": "raytrace", "rays": 4096, "radius": 96.0});
    let waiting = {
        let (app, uri) = (app.clone(), format!("/api/images/{id}/ao"));
        tokio::spawn(async move { post_json(&app, &uri, &slow).await })
    };
    for _ in 0..400 {
        let p = get(&app, &format!("/api/images/{id}/progress"))
            .await
            .json();
        if p["stage"] == "raytrace" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    waiting.abort();
    let next = post_json(&app, &format!("/api/images/{id}/ao?proxy=8"), &json!({})).await;
    assert_eq!(
        next.status,
        StatusCode::OK,
        "{:?}",
        String::from_utf8_lossy(&next.body)
    );
}
