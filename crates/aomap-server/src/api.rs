//! The routes: the embedded page and the JSON API under `/api/` (documented in
//! `docs/serve.md`).

use std::path::Path as FsPath;
use std::sync::Arc;
use std::time::Instant;

use aomap::{Convention, ScalarMap};
use aomap_io::{OutputFormat, ReadOptions};
use aomap_pipeline::decide::Decisions;
use aomap_pipeline::{Extras, Method, Settings};
use axum::body::{Body, Bytes};
use axum::extract::rejection::QueryRejection;
use axum::extract::{DefaultBodyLimit, FromRequest, Multipart, Path, Query, Request, State};
use axum::http::{header, HeaderValue, Method as HttpMethod, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::Deserialize;
use serde_json::{json, Value};

use crate::error::{human_bytes, ApiError};
use crate::methods::method_catalog;
use crate::state::{
    plane_bytes, AppState, ImageEntry, ImageInfo, Inner, Upload, UploadedHeight, UploadedMask,
};

/// Largest preset or settings body accepted (they are a few hundred bytes).
const MAX_SETTINGS_BYTES: usize = 1 << 20;

/// Longest lane name kept.
const MAX_LANE: usize = 64;

type ApiResult<T> = Result<T, ApiError>;

/// A settings or preset body: at most [`MAX_SETTINGS_BYTES`], refused with `413` as soon as its
/// declared length or the bytes read pass it (a huge body is not read into memory first).
struct SettingsBody(Bytes);

impl<S: Send + Sync> FromRequest<S> for SettingsBody {
    type Rejection = ApiError;

    async fn from_request(request: Request, _: &S) -> ApiResult<Self> {
        limited_body(
            request,
            MAX_SETTINGS_BYTES,
            "the body is larger than 1 MiB (settings and presets are a few hundred bytes)",
        )
        .await
        .map(SettingsBody)
    }
}

/// An uploaded file as the raw body: at most the server's upload limit.
struct UploadBody(Bytes);

impl FromRequest<AppState> for UploadBody {
    type Rejection = ApiError;

    async fn from_request(request: Request, state: &AppState) -> ApiResult<Self> {
        let max = state.inner.max_upload;
        let too_large = ApiError::upload_too_large(max).message;
        limited_body(request, max, &too_large).await.map(UploadBody)
    }
}

/// The body of `request`, refused with `413` and `too_large` beyond `limit` bytes (declared in
/// `Content-Length` or read).
async fn limited_body(request: Request, limit: usize, too_large: &str) -> ApiResult<Bytes> {
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    let refuse = || ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, too_large);
    if declared.is_some_and(|n| n > limit as u64) {
        return Err(refuse());
    }
    axum::body::to_bytes(request.into_body(), limit)
        .await
        .map_err(|e| match body_error(&e, limit) {
            ApiError { status, .. } if status == StatusCode::PAYLOAD_TOO_LARGE => refuse(),
            other => other,
        })
}

pub(crate) fn router(state: AppState) -> Router {
    // Multipart framing adds a little to the file itself; the file is checked on its own.
    let body_limit = state.inner.max_upload.saturating_add(64 << 10);
    Router::new()
        .route("/", get(crate::assets::index))
        .route("/index.html", get(crate::assets::index))
        .route("/assets/{name}", get(crate::assets::asset))
        .route("/api/info", get(info))
        .route("/api/methods", get(methods))
        .route("/api/images", post(upload).get(list_images))
        .route("/api/images/{id}", get(image_info).delete(delete_image))
        .route("/api/images/{id}/normal.png", get(normal_png))
        .route("/api/images/{id}/ao", post(preview_ao))
        .route("/api/images/{id}/progress", get(image_progress))
        .route(
            "/api/images/{id}/height",
            post(upload_height).delete(delete_height),
        )
        .route(
            "/api/images/{id}/mask",
            post(upload_mask).delete(delete_mask),
        )
        .route("/api/images/{id}/download", post(download_ao))
        .route("/api/presets/export", post(export_preset))
        .route("/api/presets/import", post(import_preset))
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(axum::middleware::from_fn(check_origin))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            check_host,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            crate::conn::body_deadline,
        ))
        .with_state(state)
}

/// True for `Host` values that name this machine: `localhost`, `127.x.x.x`, `[::1]`, with or
/// without a port.
fn is_loopback_host(host: &str) -> bool {
    let name = if let Some(rest) = host.strip_prefix('[') {
        rest.split(']').next().unwrap_or("")
    } else {
        host.rsplit_once(':').map_or(host, |(h, _)| h)
    };
    name.eq_ignore_ascii_case("localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// On a loopback-only server, refuses requests addressed to another host name: a web page
/// elsewhere cannot reach the server through a name that resolves to 127.0.0.1 (DNS
/// rebinding).
async fn check_host(
    State(state): State<AppState>,
    request: Request,
    next: axum::middleware::Next,
) -> Response {
    if state.inner.loopback_only {
        if let Some(host) = request.headers().get(header::HOST) {
            let ok = host.to_str().is_ok_and(is_loopback_host);
            if !ok {
                return ApiError::new(
                    StatusCode::FORBIDDEN,
                    "this server only answers requests addressed to localhost or 127.0.0.1",
                )
                .into_response();
            }
        }
    }
    next.run(request).await
}

/// True when a request that changes state may come from where its headers say it comes from:
/// its `Origin` is this server's own (`http://` + the `Host` it was sent to), or, without an
/// `Origin`, its `Sec-Fetch-Site` is `same-origin` or `none` (typed by the user). A request with
/// neither header comes from a program, not from a web page, and is allowed.
fn same_origin(headers: &axum::http::HeaderMap) -> bool {
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok());
    if let Some(origin) = headers.get(header::ORIGIN) {
        let Ok(origin) = origin.to_str() else {
            return false;
        };
        return match (origin.strip_prefix("http://"), host) {
            (Some(authority), Some(host)) => authority.eq_ignore_ascii_case(host),
            _ => false,
        };
    }
    match headers.get("sec-fetch-site").map(|v| v.to_str()) {
        Some(Ok(site)) => matches!(site, "same-origin" | "none"),
        Some(Err(_)) => false,
        None => true,
    }
}

/// Refuses requests that change state (uploads, computations, deletions) sent by another web
/// page in the user's browser: a cross-origin `POST` with a `text/plain` or form body is a
/// "simple" request that browsers send without asking the server first. The server sends no
/// CORS headers, so other pages cannot read its answers either.
async fn check_origin(request: Request, next: axum::middleware::Next) -> Response {
    let changes_state = !matches!(
        *request.method(),
        HttpMethod::GET | HttpMethod::HEAD | HttpMethod::OPTIONS
    );
    if changes_state && !same_origin(request.headers()) {
        return ApiError::new(
            StatusCode::FORBIDDEN,
            "cross-origin request refused: this server accepts changes only from its own page",
        )
        .into_response();
    }
    next.run(request).await
}

async fn not_found(method: HttpMethod, uri: Uri) -> ApiError {
    let path: String = uri.path().chars().take(200).collect();
    ApiError::new(
        StatusCode::NOT_FOUND,
        format!("no such endpoint: {method} {path} (see docs/serve.md for the API)"),
    )
}

async fn method_not_allowed(method: HttpMethod, uri: Uri) -> ApiError {
    let path: String = uri.path().chars().take(200).collect();
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        format!("{method} is not allowed on {path}"),
    )
}

/// `GET /api/info`: version and limits.
async fn info(State(state): State<AppState>) -> Json<Value> {
    let s = &state.inner;
    Json(json!({
        "name": "aomap",
        "version": env!("CARGO_PKG_VERSION"),
        "limits": {
            "max_upload_bytes": s.max_upload,
            "max_pixels": s.max_pixels,
            "max_concurrent": s.max_concurrent,
            "queue_wait_seconds": s.queue_wait.as_secs_f64(),
            "timeout_seconds": s.timeout.as_secs_f64(),
            "cache_bytes": s.images().capacity(),
            "max_images": s.max_images,
            "max_connections": s.max_connections,
            "max_header_bytes": s.max_header_bytes,
            "header_timeout_seconds": s.header_timeout.as_secs_f64(),
            "body_timeout_seconds": s.body_timeout.as_secs_f64(),
        },
        "input_extensions": aomap_io::INPUT_EXTENSIONS,
        "output_formats": ["png", "exr", "tif", "tga", "dds"],
    }))
}

/// `GET /api/methods`: every method with its parameters, the shared settings and the defaults.
async fn methods() -> Json<Value> {
    Json(method_catalog())
}

/// Runs `job` on a blocking thread while holding a computation slot. Waits at most
/// `queue_wait` for the slot (then 503) and `timeout` for the result (then 503; the work is
/// asked to stop, see [`crate::watch`], and keeps its slot until it has, so abandoned work is
/// counted).
async fn compute<T: Send + 'static>(
    inner: &Inner,
    job: impl FnOnce() -> ApiResult<T> + Send + 'static,
) -> ApiResult<T> {
    let permit = match inner.slots.clone().try_acquire_owned() {
        Ok(p) => p,
        Err(_) => {
            match tokio::time::timeout(inner.queue_wait, inner.slots.clone().acquire_owned()).await
            {
                Ok(Ok(p)) => p,
                _ => return Err(ApiError::busy()),
            }
        }
    };
    // Set when the request stops waiting: the computation then stops at its next check
    // (see `crate::watch`) and gives its slot back.
    let abandoned = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watch = Arc::new(crate::watch::Abandon(abandoned.clone()));
    // A client that goes away (the page's Cancel, a closed tab) drops this future: the guard
    // then asks the work to stop as a timeout does. After a normal answer it changes nothing.
    let _gone = crate::watch::StopOnDrop(abandoned.clone());
    let handle = tokio::task::spawn_blocking(move || {
        let _slot = permit;
        aomap::progress::observe(watch, job)
    });
    let result = tokio::time::timeout(inner.timeout, handle).await;
    if result.is_err() {
        abandoned.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    match result {
        Ok(Ok(result)) => result,
        Ok(Err(_)) => Err(ApiError::internal(
            "the computation failed unexpectedly; please report this image and settings",
        )),
        Err(_) => Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!(
                "the computation took longer than this server's limit of {} s",
                inner.timeout.as_secs_f64()
            ),
        )),
    }
}

fn find_image(state: &AppState, id: &str) -> ApiResult<Arc<ImageEntry>> {
    state
        .inner
        .images()
        .get(id)
        .ok_or_else(|| ApiError::unknown_image(id))
}

#[derive(Debug, Deserialize)]
struct UploadQuery {
    name: Option<String>,
}

/// A display name from a client-supplied file name: its last component, printable, short.
fn display_name(raw: Option<&str>) -> String {
    let raw = raw.unwrap_or("");
    let last = raw.rsplit(['/', '\\']).next().unwrap_or("");
    let clean: String = last.chars().filter(|c| !c.is_control()).take(120).collect();
    if clean.trim().is_empty() {
        "upload".to_owned()
    } else {
        clean
    }
}

/// The conventional name of the uploaded file's format, as `format` in the image information.
fn format_name(bytes: &[u8]) -> String {
    use image::ImageFormat as F;
    match image::guess_format(bytes) {
        Ok(F::Png) => "PNG",
        Ok(F::Jpeg) => "JPEG",
        Ok(F::Tiff) => "TIFF",
        Ok(F::Bmp) => "BMP",
        Ok(F::WebP) => "WebP",
        Ok(F::OpenExr) => "OpenEXR",
        Ok(F::Dds) => "DDS",
        Ok(F::Tga) | Err(_) => "TGA",
        Ok(other) => return format!("{other:?}"),
    }
    .to_owned()
}

/// `POST /api/images`: the image file as the raw body (`?name=` for its name) or as a
/// multipart form field; answers 201 with its id and what was detected.
async fn upload(
    State(state): State<AppState>,
    query: Result<Query<UploadQuery>, QueryRejection>,
    request: Request,
) -> ApiResult<(StatusCode, Json<ImageInfo>)> {
    let inner = &state.inner;
    let max = inner.max_upload;
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > max as u64 + (64 << 10)) {
        return Err(ApiError::upload_too_large(max));
    }
    let is_multipart = request
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.to_ascii_lowercase().starts_with("multipart/form-data"));
    let query_name = query.ok().and_then(|q| q.0.name);
    let (bytes, name) = if is_multipart {
        read_multipart(request, &state).await?
    } else {
        let body = axum::body::to_bytes(request.into_body(), max)
            .await
            .map_err(|e| body_error(&e, max))?;
        (body, query_name.clone())
    };
    if bytes.len() > max {
        return Err(ApiError::upload_too_large(max));
    }
    if bytes.is_empty() {
        return Err(ApiError::bad_request(
            "the upload is empty: send the image file as the request body or as a multipart \
             form field",
        ));
    }
    let name = display_name(name.as_deref().or(query_name.as_deref()));
    let id = inner.new_id();
    let max_pixels = inner.max_pixels;
    let capacity = inner.images().capacity();
    let entry = compute(inner, move || {
        let opts = ReadOptions {
            convention: Convention::OpenGl,
            max_pixels,
        };
        let normals = aomap_io::decode_packed_normals(&bytes, FsPath::new(&name), &opts)?;
        let sample = match normals.data() {
            aomap::PackedData::U8(_) => "8-bit",
            aomap::PackedData::U16(_) => "16-bit",
            aomap::PackedData::F32(_) => "32-bit float",
        };
        let info = ImageInfo {
            id: id.clone(),
            name,
            width: normals.width(),
            height: normals.height(),
            channels: normals.channels(),
            sample,
            format: format_name(&bytes),
            bytes: bytes.len(),
        };
        let entry = ImageEntry::new(info, normals);
        if entry.budget_bytes() > capacity {
            return Err(ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                format!(
                    "{}: the decoded image and its AO need {}, more than this server's image \
                     memory of {}",
                    entry.info.name,
                    human_bytes(entry.budget_bytes()),
                    human_bytes(capacity)
                ),
            ));
        }
        Ok(Arc::new(entry))
    })
    .await?;
    let info = entry.info.clone();
    inner.images().insert(info.id.clone(), entry);
    Ok((StatusCode::CREATED, Json(info)))
}

fn body_error(e: &axum::Error, max: usize) -> ApiError {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(s) = source {
        if s.is::<http_body_util::LengthLimitError>() || s.to_string().contains("length limit") {
            return ApiError::upload_too_large(max);
        }
        source = s.source();
    }
    ApiError::bad_request(format!("the request body could not be read: {e}"))
}

/// The first file field of a multipart form (or the first field, if none has a file name).
async fn read_multipart(request: Request, state: &AppState) -> ApiResult<(Bytes, Option<String>)> {
    let max = state.inner.max_upload;
    let mut form = Multipart::from_request(request, state)
        .await
        .map_err(|e| ApiError::bad_request(format!("invalid multipart form: {}", e.body_text())))?;
    loop {
        let field = form.next_field().await.map_err(|e| {
            if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::upload_too_large(max)
            } else {
                ApiError::bad_request(format!("invalid multipart form: {}", e.body_text()))
            }
        })?;
        let Some(field) = field else {
            return Err(ApiError::bad_request(
                "the multipart form has no file field: send the image as a field named 'file'",
            ));
        };
        let file_name = field.file_name().map(str::to_owned);
        if file_name.is_none() && field.name() != Some("file") {
            continue;
        }
        let bytes = field.bytes().await.map_err(|e| {
            if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::upload_too_large(max)
            } else {
                ApiError::bad_request(format!("invalid multipart form: {}", e.body_text()))
            }
        })?;
        return Ok((bytes, file_name));
    }
}

/// `GET /api/images`: the images in memory, most recent last.
async fn list_images(State(state): State<AppState>) -> Json<Value> {
    let images = state.inner.images();
    let mut entries: Vec<_> = images.entries.values().collect();
    entries.sort_by_key(|(_, _, tick)| *tick);
    let infos: Vec<&ImageInfo> = entries.iter().map(|(e, _, _)| &e.info).collect();
    Json(json!({
        "images": infos,
        "memory": { "used": images.used(), "capacity": images.capacity() },
    }))
}

/// `GET /api/images/{id}`.
async fn image_info(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<ImageInfo>> {
    Ok(Json(find_image(&state, &id)?.info.clone()))
}

/// `DELETE /api/images/{id}`: frees the image's memory.
async fn delete_image(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<StatusCode> {
    if state.inner.images().remove(&id) {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::unknown_image(&id))
    }
}

fn png_response(bytes: Vec<u8>, extra: &[(&'static str, String)]) -> Response {
    let mut response = (
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        Body::from(bytes),
    )
        .into_response();
    for (name, value) in extra {
        if let Ok(v) = HeaderValue::from_str(value) {
            response.headers_mut().insert(*name, v);
        }
    }
    response
}

/// `GET /api/images/{id}/normal.png`: the normal map as 8-bit RGB PNG, for display.
async fn normal_png(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Response> {
    let entry = find_image(&state, &id)?;
    let bytes = compute(&state.inner, move || {
        let normals = entry.normals(Convention::OpenGl);
        encode_normals_rgb8(&normals)
    })
    .await?;
    Ok(png_response(bytes, &[]))
}

/// The normals as the RGB8 image they were stored as (OpenGL frame, as uploaded).
fn encode_normals_rgb8(normals: &aomap::PackedNormals) -> ApiResult<Vec<u8>> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{ExtendedColorType, ImageEncoder};
    let (w, h) = (normals.width(), normals.height());
    let (mut xs, mut ys, mut zs) = (vec![0.0; w], vec![0.0; w], vec![0.0; w]);
    let mut rgb = Vec::with_capacity(w * h * 3);
    let enc = |c: f32| (((c + 1.0) * 0.5).clamp(0.0, 1.0) * 255.0).round() as u8;
    for y in 0..h {
        normals.decode_row(y, &mut xs, &mut ys, &mut zs);
        for ((&x, &y), &z) in xs.iter().zip(&ys).zip(&zs) {
            rgb.extend([enc(x), enc(y), enc(z)]);
        }
    }
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(&rgb, w as u32, h as u32, ExtendedColorType::Rgb8)
        .map_err(|e| ApiError::internal(format!("cannot encode the normal map: {e}")))?;
    Ok(out)
}

/// Parses a settings JSON body: every field optional (defaults as in a preset), unknown fields
/// refused, values validated. Returns the settings and their complete JSON.
pub(crate) fn parse_settings(body: &[u8]) -> ApiResult<(Settings, Value)> {
    if body.len() > MAX_SETTINGS_BYTES {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "the settings are larger than 1 MiB",
        ));
    }
    let value: Value = if body.iter().all(u8::is_ascii_whitespace) {
        json!({})
    } else {
        serde_json::from_slice(body)
            .map_err(|e| ApiError::bad_request(format!("the settings are not valid JSON: {e}")))?
    };
    if !value.is_object() {
        return Err(ApiError::bad_request(
            "the settings must be a JSON object such as {\"method\": \"differential\"}",
        ));
    }
    match value.get("method") {
        None => {}
        Some(Value::String(name)) => {
            name.parse::<Method>().map_err(ApiError::unprocessable)?;
        }
        Some(_) => {
            return Err(ApiError::unprocessable(
                "the method must be a name such as \"differential\"",
            ))
        }
    }
    let settings: Settings = serde_json::from_value(value)
        .map_err(|e| ApiError::unprocessable(format!("invalid settings: {e}")))?;
    settings.validate()?;
    let complete = serde_json::to_value(&settings)
        .map_err(|e| ApiError::internal(format!("cannot serialise settings: {e}")))?;
    Ok((settings, complete))
}

/// The settings for a proxy downscaled by `f`: the method's texel distances (the settings
/// whose declaration says `texels`) divided by `f`, whole numbers rounded and kept ≥ 1.
fn proxy_settings(settings: &Settings, f: usize) -> ApiResult<Settings> {
    let mut out = settings.clone();
    for spec in Settings::specs() {
        if !spec.meta.texels || !spec.meta.uses.includes(settings.method) {
            continue;
        }
        let scaled = match spec.get(settings) {
            aomap_pipeline::Value::Float(v) => aomap_pipeline::Value::Float(v / f as f64),
            aomap_pipeline::Value::Int(v) => {
                aomap_pipeline::Value::Int(((v as f64 / f as f64).round() as i64).max(1))
            }
            _ => continue,
        };
        spec.set(&mut out, &scaled).map_err(|e| {
            ApiError::internal(format!("cannot scale settings for the preview: {e}"))
        })?;
    }
    Ok(out)
}

/// The key under which a full-resolution AO is cached: the settings without the output table.
fn compute_key(complete: &Value, entry: &ImageEntry) -> String {
    let mut v = complete.clone();
    if let Some(obj) = v.as_object_mut() {
        obj.remove("output");
    }
    let height = entry.height().map_or(0, |h| h.revision);
    let mask = entry.mask().map_or(0, |m| m.revision);
    format!("{v} height {height} mask {mask}")
}

/// The pipeline's decisions for this image and `settings` ([`aomap_pipeline::decide::decide`]),
/// the automatic ones made once per image on its full-resolution normals and kept, so that
/// proxies and downloads see the decisions of the full map.
fn decisions_for(entry: &ImageEntry, settings: &Settings) -> Decisions {
    let normals = entry.normals(settings.read_options().convention);
    aomap_pipeline::decide::decide(settings, Extras::default(), &normals, &entry.decisions)
}

/// The AO of `normals` (in their decided convention) with the decided `wrap` and the image's
/// uploaded height map and mask, as `aomap --height FILE --mask FILE` computes it
/// ([`aomap_pipeline::run::run_with_maps`]).
fn ao_of(
    settings: &Settings,
    normals: &aomap::PackedNormals,
    wrap: aomap::Wrap,
    height: Option<&aomap_pipeline::height_map::RawHeight>,
    mask: Option<&ScalarMap>,
) -> ApiResult<ScalarMap> {
    let (outputs, _) = aomap_pipeline::run::run_with_maps(
        settings,
        normals,
        Some(wrap),
        mask,
        height.map(std::borrow::Cow::Borrowed),
        Extras::default(),
    )?;
    Ok(outputs.ao)
}

/// The full-resolution AO for `settings`, exactly what `aomap` computes, reusing the last one when
/// the settings are the same.
fn full_ao(entry: &ImageEntry, settings: &Settings, key: String) -> ApiResult<Arc<ScalarMap>> {
    if let Some((k, ao)) = &*entry.last_full.lock().unwrap_or_else(|p| p.into_inner()) {
        if *k == key {
            return Ok(ao.clone());
        }
    }
    let (w, h) = (entry.info.width as u64, entry.info.height as u64);
    if w * h > settings.output.max_pixels {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!(
                "{}: {w}×{h} texels is more than the settings' max_pixels of {}",
                entry.info.name, settings.output.max_pixels
            ),
        ));
    }
    let decided = decisions_for(entry, settings);
    let normals = entry.normals(decided.convention);
    let height = entry.height();
    let mask = entry.mask();
    let ao = ao_of(
        settings,
        &normals,
        decided.wrap,
        height.as_ref().map(|h| &h.raw),
        mask.as_ref().map(|m| &m.map),
    )?;
    let ao = Arc::new(ao);
    *entry.last_full.lock().unwrap_or_else(|p| p.into_inner()) = Some((key, ao.clone()));
    Ok(ao)
}

/// An extra map uploaded for an image (`POST /api/images/{id}/height` or `/mask`): the raw
/// body decoded by `decode` (named after `?name=`, under the server's pixel budget) and kept by
/// `keep`, on a computation slot; answers what `keep` returns. The image's memory is then
/// counted again with the map (an `f32` plane), which may drop older images; an image whose
/// pixels, AO and maps would need more than the whole image memory is refused with 413.
async fn upload_map(
    state: &AppState,
    id: &str,
    query: Result<Query<UploadQuery>, QueryRejection>,
    body: Bytes,
    kind: Upload,
    decode: fn(&[u8], &FsPath, &ReadOptions) -> Result<ScalarMap, aomap_io::IoError>,
    keep: impl FnOnce(&ImageEntry, String, ScalarMap) -> ApiResult<Value> + Send + 'static,
) -> ApiResult<Json<Value>> {
    let entry = find_image(state, id)?;
    let name = display_name(query.ok().and_then(|q| q.0.name).as_deref());
    let options = ReadOptions {
        max_pixels: state.inner.max_pixels,
        ..ReadOptions::default()
    };
    let capacity = state.inner.images().capacity();
    let answer = compute(&state.inner, move || {
        let map = decode(&body, FsPath::new(&name), &options)?;
        let needed = entry.budget_bytes() - entry.upload_bytes(kind) + plane_bytes(&map);
        if needed > capacity {
            return Err(ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                format!(
                    "{name}: the image with this map needs {}, more than this server's image \
                     memory of {}",
                    human_bytes(needed),
                    human_bytes(capacity)
                ),
            ));
        }
        keep(&entry, name, map)
    })
    .await?;
    state.inner.images().refresh(id);
    Ok(Json(answer))
}

/// Forgets the image's uploaded height map or mask (`204`) and gives its bytes back to the
/// image memory.
fn clear_upload(state: &AppState, id: &str, kind: Upload) -> ApiResult<StatusCode> {
    let entry = find_image(state, id)?;
    match kind {
        Upload::Height => *entry.height.lock().unwrap_or_else(|p| p.into_inner()) = None,
        Upload::Mask => *entry.mask.lock().unwrap_or_else(|p| p.into_inner()) = None,
    }
    state.inner.images().refresh(id);
    Ok(StatusCode::NO_CONTENT)
}

/// `POST /api/images/{id}/height?name=FILE`: a height (displacement) map of the same surface
/// as the raw body, in any supported format and bit depth (any size of the same aspect ratio).
/// The height-based methods then use it as `aomap --height FILE` does. Answers the map's size
/// and the depth fit against this image's normals with the default settings (`depth` in
/// texels per unit, negative when white is deep, `r` the fit's correlation, `note` when the fit
/// is poor); every AO fits again with its own settings.
async fn upload_height(
    State(state): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<UploadQuery>, QueryRejection>,
    UploadBody(body): UploadBody,
) -> ApiResult<Json<Value>> {
    upload_map(
        &state,
        &id,
        query,
        body,
        Upload::Height,
        aomap_io::decode_grey_map,
        |entry, name, map| {
            let raw = aomap_pipeline::height_map::RawHeight {
                map,
                origin: aomap_pipeline::height_map::Origin::Given(name.clone().into()),
            };
            let settings = Settings::default();
            let decided = decisions_for(entry, &settings);
            let normals = entry.normals(decided.convention);
            let lent =
                aomap::WithWrap::new(&*normals, aomap_pipeline::height_map::fit_wrap(&settings));
            let (_, report) = aomap_pipeline::height_map::prepare(
                &settings,
                std::borrow::Cow::Borrowed(&raw),
                &lent,
            )?;
            let answer = json!({
                "name": name,
                "width": raw.map.width(),
                "height": raw.map.height(),
                "fit": report,
            });
            *entry.height.lock().unwrap_or_else(|p| p.into_inner()) =
                Some(Arc::new(UploadedHeight {
                    name,
                    raw,
                    revision: crate::watch::next_id(),
                }));
            Ok(answer)
        },
    )
    .await
}

/// `POST /api/images/{id}/mask?name=FILE`: a validity mask (white = the surface is there) of
/// the normal map's size as the raw body. Every AO of the image then treats the texels outside
/// it as `aomap --mask FILE` does: they neither occlude nor are occluded, and get `fill`.
/// Answers the mask's name, size and share of valid texels.
async fn upload_mask(
    State(state): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<UploadQuery>, QueryRejection>,
    UploadBody(body): UploadBody,
) -> ApiResult<Json<Value>> {
    upload_map(
        &state,
        &id,
        query,
        body,
        Upload::Mask,
        aomap_io::decode_mask_bytes,
        |entry, name, map| {
            let (w, h) = (entry.info.width, entry.info.height);
            aomap_pipeline::run::mask_fits(&map, w, h)
                .map_err(|m| ApiError::unprocessable(format!("{name}: {m}")))?;
            let valid = aomap::coverage::Coverage::from_mask(&map).missing();
            let share = 1.0 - valid as f64 / (w * h).max(1) as f64;
            let answer = json!({ "name": name, "width": w, "height": h, "valid": share });
            *entry.mask.lock().unwrap_or_else(|p| p.into_inner()) = Some(Arc::new(UploadedMask {
                name,
                map,
                revision: crate::watch::next_id(),
            }));
            Ok(answer)
        },
    )
    .await
}

/// `DELETE /api/images/{id}/mask`: forgets the image's mask (`204`).
async fn delete_mask(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<StatusCode> {
    clear_upload(&state, &id, Upload::Mask)
}

/// `DELETE /api/images/{id}/height`: forgets the image's height map (`204`).
async fn delete_height(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<StatusCode> {
    clear_upload(&state, &id, Upload::Height)
}

/// `GET /api/images/{id}/progress`: the stage of the image's running full-resolution
/// computation (`stage`, `done` for the stages that report a fraction, `seconds`, `lane`), or
/// `{"stage": null}` when none runs.
async fn image_progress(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<Value>> {
    let entry = find_image(&state, &id)?;
    let progress = entry
        .progress
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .clone();
    Ok(Json(match progress {
        Some(mut p) => {
            p.seconds = p.started.elapsed().as_secs_f64();
            serde_json::to_value(p).unwrap_or(Value::Null)
        }
        None => json!({ "stage": null }),
    }))
}

#[derive(Debug, Deserialize)]
struct PreviewQuery {
    /// Longest side of the preview proxy; absent for full resolution.
    proxy: Option<usize>,
    /// Requests in the same lane supersede older ones still waiting.
    lane: Option<String>,
}

fn superseded_error() -> ApiError {
    ApiError::new(
        StatusCode::CONFLICT,
        "superseded by a newer request in the same lane",
    )
}

/// `POST /api/images/{id}/ao?proxy=N&lane=L` with a settings JSON body: the AO as an 8-bit
/// grey PNG for display, computed on a downscaled proxy when `proxy` is given.
async fn preview_ao(
    State(state): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<PreviewQuery>, QueryRejection>,
    SettingsBody(body): SettingsBody,
) -> ApiResult<Response> {
    let Query(query) =
        query.map_err(|e| ApiError::bad_request(format!("invalid query: {}", e.body_text())))?;
    let entry = find_image(&state, &id)?;
    let (settings, complete) = parse_settings(&body)?;
    if query.proxy == Some(0) {
        return Err(ApiError::bad_request("proxy must be at least 1 texel"));
    }
    let lane = query
        .lane
        .map(|l| l.chars().take(MAX_LANE).collect::<String>());
    let ticket = lane.as_ref().map(|l| (l.clone(), entry.enter_lane(l)));
    let ticket_lane = lane.clone();
    // The uploaded height map this AO uses, named in a header (empty when none).
    let height_used = entry
        .height()
        .filter(|_| settings.uses_height())
        .map(|h| h.name.clone())
        .unwrap_or_default();
    let mask_used = entry.mask().map(|m| m.name.clone()).unwrap_or_default();
    let is_stale = {
        let entry = entry.clone();
        move || {
            ticket
                .as_ref()
                .is_some_and(|(lane, t)| entry.superseded(lane, *t))
        }
    };
    let computed = compute(&state.inner, move || {
        if is_stale() {
            return Err(superseded_error());
        }
        let start = Instant::now();
        let Decisions {
            convention,
            convention_decision: decision,
            wrap,
            wrap_decision,
        } = decisions_for(&entry, &settings);
        let f = query
            .proxy
            .map(|p| crate::proxy::factor(entry.info.width, entry.info.height, p))
            .unwrap_or(1);
        let ao = if f > 1 {
            let scaled = proxy_settings(&settings, f)?;
            let normals = entry.proxy(convention, f);
            // The height map brought to the proxy's size directly (its aspect ratio was
            // checked against the full image; the proxy's rounds a little).
            let height = match entry.height() {
                Some(h) if scaled.uses_height() => Some(aomap_pipeline::height_map::RawHeight {
                    map: aomap::depth::resample(
                        &h.raw.map,
                        normals.width(),
                        normals.height(),
                        aomap::Wrap::Clamp,
                    )
                    .map_err(|e| ApiError::unprocessable(e.to_string()))?,
                    origin: h.raw.origin.clone(),
                }),
                _ => None,
            };
            // The mask brought to the proxy's size the same way (a texel of the proxy is valid
            // where the resampled mask is above one half).
            let mask = match entry.mask() {
                Some(m) => Some(
                    aomap::depth::resample(
                        &m.map,
                        normals.width(),
                        normals.height(),
                        aomap::Wrap::Clamp,
                    )
                    .map_err(|e| ApiError::unprocessable(e.to_string()))?,
                ),
                None => None,
            };
            Arc::new(ao_of(
                &scaled,
                &normals,
                wrap,
                height.as_ref(),
                mask.as_ref(),
            )?)
        } else {
            // Watched: the page shows its progress, and a newer request in the lane stops it.
            let watch = Arc::new(crate::watch::Watch::new(
                aomap::progress::current(),
                Box::new(is_stale.clone()),
                entry.progress.clone(),
                ticket_lane.clone(),
            ));
            let result = aomap::progress::observe(watch.clone(), || {
                full_ao(&entry, &settings, compute_key(&complete, &entry))
            });
            watch.finish();
            match result {
                Err(_) if is_stale() => return Err(superseded_error()),
                other => other?,
            }
        };
        if is_stale() {
            return Err(superseded_error());
        }
        let png = aomap_io::encode_scalar_map(
            &ao,
            OutputFormat::Png,
            &aomap_io::WriteOptions::default(),
        )?;
        let millis = start.elapsed().as_secs_f64() * 1000.0;
        let used = match decision {
            Some(d) if d.fallback => format!("{} (auto: weak evidence)", d.convention),
            Some(d) => format!("{} (auto)", d.convention),
            None => convention.name().to_owned(),
        };
        let wrap_used = match wrap_decision {
            Some(d) if d.fallback => format!("{} (auto: weak evidence)", d.wrap),
            Some(d) => format!("{} (auto)", d.wrap),
            None => wrap.name().to_owned(),
        };
        Ok((png, ao.width(), ao.height(), f, millis, (used, wrap_used)))
    })
    .await;
    if query.proxy.is_some() {
        // A preview may have built a proxy: the image holds more now.
        state.inner.images().refresh(&id);
    }
    let (png, w, h, f, millis, used) = computed?;
    let (used, wrap_used) = used;
    Ok(png_response(
        png,
        &[
            ("x-aomap-convention", used),
            ("x-aomap-wrap", wrap_used),
            ("x-aomap-width", w.to_string()),
            ("x-aomap-height", h.to_string()),
            ("x-aomap-scale", f.to_string()),
            ("x-aomap-millis", format!("{millis:.1}")),
            ("x-aomap-height", height_used),
            ("x-aomap-mask", mask_used),
        ],
    ))
}

#[derive(Debug, Deserialize)]
struct DownloadQuery {
    format: Option<String>,
}

/// The download's file name: the pipeline's output name
/// ([`aomap_pipeline::naming::output_name`]), with the characters a `Content-Disposition`
/// header cannot carry safely replaced by `_`.
fn output_name(input: &str, suffix: &str, ext: &str) -> String {
    aomap_pipeline::naming::output_name(input, suffix, ext)
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-+".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn attachment(name: &str) -> String {
    format!("attachment; filename=\"{name}\"")
}

/// `POST /api/images/{id}/download?format=png|exr|tif|tga|dds` with a settings JSON body: the
/// full-resolution AO file, the exact bytes `aomap --preset` writes with these settings.
async fn download_ao(
    State(state): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<DownloadQuery>, QueryRejection>,
    SettingsBody(body): SettingsBody,
) -> ApiResult<Response> {
    let Query(query) =
        query.map_err(|e| ApiError::bad_request(format!("invalid query: {}", e.body_text())))?;
    let entry = find_image(&state, &id)?;
    let (settings, complete) = parse_settings(&body)?;
    let format = match query
        .format
        .as_deref()
        .unwrap_or("png")
        .to_ascii_lowercase()
        .as_str()
    {
        "png" => OutputFormat::Png,
        "exr" => OutputFormat::Exr,
        "tif" | "tiff" => OutputFormat::Tiff,
        "tga" => OutputFormat::Tga,
        "dds" => OutputFormat::Dds,
        other => {
            let shown: String = other.chars().take(20).collect();
            return Err(ApiError::unprocessable(format!(
                "unknown output format '{shown}' (expected png, exr, tif, tga or dds)"
            )));
        }
    };
    let name = output_name(
        &entry.info.name,
        &settings.output.suffix,
        format.extension(),
    );
    let bytes = compute(&state.inner, move || {
        let watch = Arc::new(crate::watch::Watch::new(
            aomap::progress::current(),
            Box::new(|| false),
            entry.progress.clone(),
            None,
        ));
        let ao = aomap::progress::observe(watch.clone(), || {
            full_ao(&entry, &settings, compute_key(&complete, &entry))
        });
        watch.finish();
        let ao = ao?;
        Ok(aomap_pipeline::encode_ao(&settings, &ao, format)?)
    })
    .await?;
    let mime = match format {
        OutputFormat::Png => "image/png",
        OutputFormat::Exr => "image/x-exr",
        OutputFormat::Tiff => "image/tiff",
        OutputFormat::Tga => "image/x-tga",
        OutputFormat::Dds => "image/vnd-ms.dds",
    };
    Ok((
        [
            (header::CONTENT_TYPE, mime.to_owned()),
            (header::CONTENT_DISPOSITION, attachment(&name)),
            (header::CACHE_CONTROL, "no-store".to_owned()),
        ],
        bytes,
    )
        .into_response())
}

/// `POST /api/presets/export` with a settings JSON body: the TOML preset.
async fn export_preset(SettingsBody(body): SettingsBody) -> ApiResult<Response> {
    let (settings, _) = parse_settings(&body)?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/toml; charset=utf-8"),
            (
                header::CONTENT_DISPOSITION,
                "attachment; filename=\"aomap_preset.toml\"",
            ),
        ],
        settings.to_toml(),
    )
        .into_response())
}

/// `POST /api/presets/import` with a TOML preset body: the complete settings JSON.
async fn import_preset(SettingsBody(body): SettingsBody) -> ApiResult<Json<Value>> {
    if body.len() > MAX_SETTINGS_BYTES {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "the preset is larger than 1 MiB",
        ));
    }
    let text = std::str::from_utf8(&body)
        .map_err(|_| ApiError::unprocessable("invalid preset: the file is not UTF-8 text"))?;
    let settings = Settings::from_toml(text)?;
    let value = serde_json::to_value(&settings)
        .map_err(|e| ApiError::internal(format!("cannot serialise settings: {e}")))?;
    Ok(Json(value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_names_are_the_conventional_ones() {
        for (head, name) in [
            (&b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"[..], "PNG"),
            (b"\xff\xd8\xff\xe0\0\x10JFIF", "JPEG"),
            (b"II*\0\x08\0\0\0", "TIFF"),
            (b"BM\0\0\0\0\0\0\0\0", "BMP"),
            (b"RIFF\0\0\0\0WEBPVP8L", "WebP"),
            (b"v/1\x01\x02\0\0\0", "OpenEXR"),
            (b"DDS |\0\0\0\x07\x10\0\0", "DDS"),
            (b"\0\0\x02\0\0\0\0\0\0\0\0\0\x04\0\x03\0\x18\x20", "TGA"),
        ] {
            assert_eq!(format_name(head), name);
        }
    }

    #[test]
    fn output_names_follow_the_cli_convention() {
        assert_eq!(
            output_name("bricks_normal.png", "_ao", "png"),
            "bricks_ao.png"
        );
        assert_eq!(output_name("Rock_NRM.tga", "_ao", "exr"), "Rock_ao.exr");
        assert_eq!(output_name("n.png", "_ao", "png"), "n_ao.png");
        assert_eq!(output_name("a b\"c.png", "_ao", "png"), "a_b_c_ao.png");
    }

    #[test]
    fn loopback_hosts_are_recognised() {
        for host in [
            "localhost",
            "localhost:8080",
            "127.0.0.1:9",
            "[::1]:80",
            "[::1]",
            "LOCALHOST",
        ] {
            assert!(is_loopback_host(host), "{host}");
        }
        for host in [
            "evil.example",
            "evil.example:8080",
            "10.0.0.1:8080",
            "localhost.evil",
        ] {
            assert!(!is_loopback_host(host), "{host}");
        }
    }

    #[test]
    fn display_names_drop_paths() {
        assert_eq!(display_name(Some("../../etc/x.png")), "x.png");
        assert_eq!(display_name(Some("C:\\maps\\y.tga")), "y.tga");
        assert_eq!(display_name(None), "upload");
    }

    #[test]
    fn settings_bodies_are_checked() {
        let (s, v) = parse_settings(b"").unwrap();
        assert_eq!(s, Settings::default());
        assert_eq!(v["step"], json!(1.0));
        assert_eq!(
            parse_settings(b"{\"method\":\"nope\"}").unwrap_err().status,
            StatusCode::UNPROCESSABLE_ENTITY
        );
        assert_eq!(
            parse_settings(b"{\"step\":0}").unwrap_err().status,
            StatusCode::UNPROCESSABLE_ENTITY
        );
        assert_eq!(
            parse_settings(b"{\"strenght\":1}").unwrap_err().status,
            StatusCode::UNPROCESSABLE_ENTITY
        );
        assert_eq!(
            parse_settings(b"{").unwrap_err().status,
            StatusCode::BAD_REQUEST
        );
    }

    #[test]
    fn proxies_scale_texel_distances() {
        let (s, _) = parse_settings(b"{\"step\": 4.0, \"strength\": 2.0}").unwrap();
        let p = proxy_settings(&s, 2).unwrap();
        assert_eq!(p.step, 2.0);
        assert_eq!(p.strength, 1.0);
        assert_eq!(p.post, s.post);
    }
}
