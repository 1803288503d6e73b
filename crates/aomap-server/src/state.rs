//! Shared server state: the limits, the computation slots and the in-memory image cache.

use std::collections::HashMap;
use std::hash::{BuildHasher, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use aomap::{Convention, PackedData, PackedNormals, ScalarMap};
use serde::Serialize;
use tokio::sync::Semaphore;

use crate::{ServeConfig, ServeError};

/// The application state shared by every request: cheap to clone (an `Arc`).
#[derive(Clone)]
pub struct AppState {
    pub(crate) inner: Arc<Inner>,
}

pub(crate) struct Inner {
    pub max_upload: usize,
    pub max_pixels: u64,
    pub max_concurrent: usize,
    pub queue_wait: Duration,
    pub timeout: Duration,
    /// Refuse requests whose `Host` is not a loopback name (set when listening on loopback).
    pub loopback_only: bool,
    pub slots: Arc<Semaphore>,
    pub images: Mutex<ImageStore>,
    /// Connections served at once (see [`crate::conn`]).
    pub connections: Arc<Semaphore>,
    pub max_connections: usize,
    pub max_images: usize,
    pub max_header_bytes: usize,
    pub header_timeout: Duration,
    pub body_timeout: Duration,
    /// Source of image ids: a per-process random key hashed with a counter.
    ids: (std::collections::hash_map::RandomState, AtomicU64),
}

impl AppState {
    /// State with `config`'s limits and an empty image cache.
    pub fn new(config: &ServeConfig) -> Result<Self, ServeError> {
        if config.max_concurrent == 0 {
            return Err(ServeError::Config(
                "max_concurrent must be at least 1".to_owned(),
            ));
        }
        if config.max_upload == 0
            || config.max_pixels == 0
            || config.cache_bytes == 0
            || config.max_images == 0
            || config.max_connections == 0
        {
            return Err(ServeError::Config(
                "max_upload, max_pixels, cache_bytes, max_images and max_connections must be \
                 greater than zero"
                    .to_owned(),
            ));
        }
        Ok(Self {
            inner: Arc::new(Inner {
                max_upload: config.max_upload,
                max_pixels: config.max_pixels,
                max_concurrent: config.max_concurrent,
                queue_wait: config.queue_wait,
                timeout: config.timeout,
                loopback_only: config.bind.is_loopback(),
                slots: Arc::new(Semaphore::new(config.max_concurrent)),
                images: Mutex::new(ImageStore::new(config.cache_bytes, config.max_images)),
                connections: Arc::new(Semaphore::new(config.max_connections)),
                max_connections: config.max_connections,
                max_images: config.max_images,
                max_header_bytes: config.max_header_bytes,
                header_timeout: config.header_timeout,
                body_timeout: config.body_timeout,
                ids: (Default::default(), AtomicU64::new(1)),
            }),
        })
    }

    /// The computation slots (one permit per computation running). Exposed so embedders and
    /// tests can watch or hold the server's capacity.
    pub fn compute_slots(&self) -> Arc<Semaphore> {
        self.inner.slots.clone()
    }

    /// Number of images currently held in memory.
    pub fn cached_images(&self) -> usize {
        self.inner.images().entries.len()
    }

    /// Bytes the images in memory are counted for (their pixels, AO, preview proxies, uploaded
    /// height maps and masks, and a fixed overhead each), at most the configured image memory
    /// but for one image that alone grew past it.
    pub fn cached_bytes(&self) -> u64 {
        self.inner.images().used()
    }
}

impl Inner {
    pub fn images(&self) -> MutexGuard<'_, ImageStore> {
        self.images.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub fn new_id(&self) -> String {
        let n = self.ids.1.fetch_add(1, Ordering::Relaxed);
        let mut h = self.ids.0.build_hasher();
        h.write_u64(n);
        format!("{:016x}", h.finish())
    }
}

/// What the server tells about an uploaded image.
#[derive(Debug, Clone, Serialize)]
pub struct ImageInfo {
    pub id: String,
    /// The file name given with the upload (display only; never used as a path).
    pub name: String,
    pub width: usize,
    pub height: usize,
    /// Channels in the file: 2 (RG), 3 (RGB) or 4 (RGBA).
    pub channels: usize,
    /// Sample type: `8-bit`, `16-bit` or `32-bit float`.
    pub sample: &'static str,
    /// Container format recognised from the bytes (`PNG`, `OpenEXR`...).
    pub format: String,
    /// Size of the uploaded file.
    pub bytes: usize,
}

/// An uploaded, decoded image and what is derived from it.
pub(crate) struct ImageEntry {
    pub info: ImageInfo,
    /// The decoded normals, in the convention last asked for (rebuilt when it changes).
    normals: Mutex<Arc<PackedNormals>>,
    /// Preview proxies by (convention, downscale factor).
    proxies: Mutex<Vec<(Convention, usize, Arc<PackedNormals>)>>,
    /// The latest full-resolution AO and the settings (JSON, output table removed) it was
    /// computed with, so a download right after the page's refresh is not computed twice.
    pub last_full: Mutex<Option<(String, Arc<ScalarMap>)>>,
    /// The automatic decisions for this image (made on the full-resolution normals on first
    /// use, so that proxies and downloads decide alike).
    pub decisions: aomap_pipeline::decide::DecisionCache,
    /// Per-lane request counters: a newer request in the same lane supersedes older ones.
    lanes: Mutex<HashMap<String, u64>>,
    /// The stage and progress of the running full-resolution computation, if any.
    pub progress: Arc<Mutex<Option<crate::watch::Progress>>>,
    /// The height map uploaded for this image, if any (used by the height-based methods).
    pub height: Mutex<Option<Arc<UploadedHeight>>>,
    /// The validity mask uploaded for this image, if any (white = the surface is there).
    pub mask: Mutex<Option<Arc<UploadedMask>>>,
}

/// A validity mask uploaded for an image, the normal map's size, with a revision number as
/// [`UploadedHeight`]'s.
pub(crate) struct UploadedMask {
    pub name: String,
    pub map: aomap::ScalarMap,
    pub revision: u64,
}

/// A height (displacement) map uploaded for an image: its values as decoded, and a revision
/// number that changes with every upload (part of the cache key of the full-resolution AO).
pub(crate) struct UploadedHeight {
    pub name: String,
    pub raw: aomap_pipeline::height_map::RawHeight,
    pub revision: u64,
}

/// The two maps a client can upload for an image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Upload {
    Height,
    Mask,
}

/// What an image costs besides its pixels: its information, locks, lanes and the store's
/// bookkeeping, rounded up. Counted so that a flood of tiny images is bounded by the image
/// memory too, not only by the image count.
pub(crate) const ENTRY_OVERHEAD: u64 = 4 << 10;

/// Bytes of a packed normal map's samples.
fn packed_bytes(n: &PackedNormals) -> u64 {
    match n.data() {
        PackedData::U8(v) => v.len() as u64,
        PackedData::U16(v) => v.len() as u64 * 2,
        PackedData::F32(v) => v.len() as u64 * 4,
    }
}

/// Bytes of a plane of `f32`s.
pub(crate) fn plane_bytes(m: &ScalarMap) -> u64 {
    (m.width() * m.height() * 4) as u64
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl ImageEntry {
    pub fn new(info: ImageInfo, normals: PackedNormals) -> Self {
        Self {
            info,
            normals: Mutex::new(Arc::new(normals)),
            proxies: Mutex::new(Vec::new()),
            last_full: Mutex::new(None),
            decisions: Default::default(),
            lanes: Mutex::new(HashMap::new()),
            progress: Arc::new(Mutex::new(None)),
            height: Mutex::new(None),
            mask: Mutex::new(None),
        }
    }

    /// Bytes the entry may hold: a fixed overhead, the decoded pixels, one full-resolution AO,
    /// the preview proxies built so far and the uploaded height map and mask.
    pub fn budget_bytes(&self) -> u64 {
        let normals = packed_bytes(&lock(&self.normals).clone());
        let ao = (self.info.width * self.info.height * 4) as u64;
        let proxies: u64 = lock(&self.proxies)
            .iter()
            .map(|(_, _, p)| packed_bytes(p))
            .sum();
        ENTRY_OVERHEAD
            + normals
            + ao
            + proxies
            + self.upload_bytes(Upload::Height)
            + self.upload_bytes(Upload::Mask)
    }

    /// Bytes the uploaded height map or mask holds (0 when there is none).
    pub fn upload_bytes(&self, kind: Upload) -> u64 {
        match kind {
            Upload::Height => self.height().map_or(0, |h| plane_bytes(&h.raw.map)),
            Upload::Mask => self.mask().map_or(0, |m| plane_bytes(&m.map)),
        }
    }

    /// The normals decoded with `convention` (the same as decoding the file with it).
    pub fn normals(&self, convention: Convention) -> Arc<PackedNormals> {
        let mut current = lock(&self.normals);
        if current.convention() != convention {
            let n = &**current;
            let rebuilt = PackedNormals::new(
                n.width(),
                n.height(),
                n.channels(),
                n.data().clone(),
                convention,
            )
            .expect("the same data in another convention is valid");
            *current = Arc::new(rebuilt);
            lock(&self.proxies).clear();
        }
        current.clone()
    }

    /// The preview proxy with downscale factor `f` for `convention`, built on first use.
    pub fn proxy(&self, convention: Convention, f: usize) -> Arc<PackedNormals> {
        if let Some((_, _, p)) = lock(&self.proxies)
            .iter()
            .find(|(c, k, _)| *c == convention && *k == f)
        {
            return p.clone();
        }
        let built = Arc::new(crate::proxy::downscale(&self.normals(convention), f));
        let mut proxies = lock(&self.proxies);
        if proxies.len() >= 4 {
            proxies.remove(0);
        }
        proxies.push((convention, f, built.clone()));
        built
    }

    /// The uploaded mask, if any.
    pub fn mask(&self) -> Option<Arc<UploadedMask>> {
        lock(&self.mask).clone()
    }

    /// The uploaded height map, if any.
    pub fn height(&self) -> Option<Arc<UploadedHeight>> {
        lock(&self.height).clone()
    }

    /// Registers a request in `lane` and returns its ticket.
    pub fn enter_lane(&self, lane: &str) -> u64 {
        let mut lanes = lock(&self.lanes);
        if lanes.len() > 64 && !lanes.contains_key(lane) {
            lanes.clear();
        }
        let counter = lanes.entry(lane.to_owned()).or_insert(0);
        *counter += 1;
        *counter
    }

    /// True when a newer request than `ticket` has entered `lane`.
    pub fn superseded(&self, lane: &str, ticket: u64) -> bool {
        lock(&self.lanes)
            .get(lane)
            .is_some_and(|&latest| latest != ticket)
    }
}

/// Uploaded images, least recently used dropped first, bounded in bytes and in number.
pub(crate) struct ImageStore {
    capacity: u64,
    max_images: usize,
    used: u64,
    tick: u64,
    /// Each image with the bytes it is counted for and when it was last used.
    pub entries: HashMap<String, (Arc<ImageEntry>, u64, u64)>,
}

impl ImageStore {
    fn new(capacity: u64, max_images: usize) -> Self {
        Self {
            capacity,
            max_images,
            used: 0,
            tick: 0,
            entries: HashMap::new(),
        }
    }

    /// The cache's capacity in bytes.
    pub fn capacity(&self) -> u64 {
        self.capacity
    }

    /// Bytes the stored images are counted for.
    pub fn used(&self) -> u64 {
        self.used
    }

    /// Adds an entry, dropping the least recently used ones to make room. Entries larger than
    /// the whole capacity are refused (the caller checks [`Self::capacity`] first).
    pub fn insert(&mut self, id: String, entry: Arc<ImageEntry>) {
        let size = entry.budget_bytes();
        while !self.entries.is_empty()
            && (self.used + size > self.capacity || self.entries.len() >= self.max_images)
        {
            if !self.drop_oldest_but(None) {
                break;
            }
        }
        self.tick += 1;
        self.used += size;
        self.entries.insert(id, (entry, size, self.tick));
    }

    /// Counts `id` again after what it holds changed (a height map or mask uploaded or
    /// cleared, a preview proxy built), dropping the least recently used other images while the
    /// store is over its capacity. Nothing happens when `id` is no longer stored.
    pub fn refresh(&mut self, id: &str) {
        let Some((entry, size, _)) = self.entries.get_mut(id) else {
            return;
        };
        let now = entry.budget_bytes();
        self.used = self.used - *size + now;
        *size = now;
        while self.used > self.capacity {
            if !self.drop_oldest_but(Some(id)) {
                break;
            }
        }
    }

    /// Drops the least recently used image other than `keep`; false when there is none.
    fn drop_oldest_but(&mut self, keep: Option<&str>) -> bool {
        let oldest = self
            .entries
            .iter()
            .filter(|(k, _)| Some(k.as_str()) != keep)
            .min_by_key(|(_, (_, _, t))| *t)
            .map(|(k, _)| k.clone());
        match oldest {
            Some(k) => self.remove(&k),
            None => false,
        }
    }

    /// The entry for `id`, marked as just used.
    pub fn get(&mut self, id: &str) -> Option<Arc<ImageEntry>> {
        self.tick += 1;
        let tick = self.tick;
        self.entries.get_mut(id).map(|(e, _, t)| {
            *t = tick;
            e.clone()
        })
    }

    /// Drops `id`; true when it was there.
    pub fn remove(&mut self, id: &str) -> bool {
        match self.entries.remove(id) {
            Some((_, size, _)) => {
                self.used -= size;
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(w: usize, h: usize) -> Arc<ImageEntry> {
        let data = PackedData::U8([128u8, 128, 255].repeat(w * h));
        let normals = PackedNormals::new(w, h, 3, data, Convention::OpenGl).unwrap();
        let info = ImageInfo {
            id: String::new(),
            name: "t.png".into(),
            width: w,
            height: h,
            channels: 3,
            sample: "8-bit",
            format: "PNG".into(),
            bytes: 0,
        };
        Arc::new(ImageEntry::new(info, normals))
    }

    /// What a 10×10 RGB8 entry is counted for: overhead, 300 bytes of pixels, 400 of AO.
    const SMALL: u64 = ENTRY_OVERHEAD + 300 + 400;

    #[test]
    fn least_recently_used_images_go_first() {
        let mut store = ImageStore::new(2 * SMALL + 100, 100);
        store.insert("a".into(), entry(10, 10));
        store.insert("b".into(), entry(10, 10));
        assert!(store.get("a").is_some());
        store.insert("c".into(), entry(10, 10));
        assert!(store.get("b").is_none());
        assert!(store.get("a").is_some());
        assert!(store.get("c").is_some());
        assert!(store.remove("a"));
        assert!(!store.remove("a"));
        assert_eq!(store.used, SMALL);
    }

    #[test]
    fn the_image_count_is_capped_too() {
        let mut store = ImageStore::new(u64::MAX / 2, 3);
        for id in ["a", "b", "c", "d", "e"] {
            store.insert(id.into(), entry(1, 1));
        }
        assert_eq!(store.entries.len(), 3);
        assert!(store.get("b").is_none());
        assert!(store.get("c").is_some());
        assert_eq!(store.used, 3 * (ENTRY_OVERHEAD + 3 + 4));
    }

    fn height_of(w: usize, h: usize) -> Arc<UploadedHeight> {
        Arc::new(UploadedHeight {
            name: "h.png".into(),
            raw: aomap_pipeline::height_map::RawHeight {
                map: ScalarMap::filled(w, h, 0.5).unwrap(),
                origin: aomap_pipeline::height_map::Origin::Memory,
            },
            revision: 1,
        })
    }

    #[test]
    fn uploads_push_old_images_out_and_clearing_gives_the_bytes_back() {
        // Room for three plain images; a 10×10 height map (400 bytes) and mask (400) on the
        // newest push the store over, so the least recently used image goes.
        let mut store = ImageStore::new(3 * SMALL + 500, 100);
        for id in ["a", "b", "c"] {
            store.insert(id.into(), entry(10, 10));
        }
        assert_eq!(store.used, 3 * SMALL);
        let c = store.get("c").unwrap();
        *lock(&c.height) = Some(height_of(10, 10));
        assert_eq!(c.upload_bytes(Upload::Height), 400);
        store.refresh("c");
        assert_eq!(store.entries.len(), 3, "400 more bytes still fit");
        assert_eq!(store.used, 3 * SMALL + 400);
        *lock(&c.mask) = Some(Arc::new(UploadedMask {
            name: "m.png".into(),
            map: ScalarMap::filled(10, 10, 1.0).unwrap(),
            revision: 2,
        }));
        store.refresh("c");
        assert!(store.get("a").is_none(), "the oldest image was dropped");
        assert!(store.get("b").is_some());
        assert_eq!(store.used, 2 * SMALL + 800);
        assert_eq!(store.entries["c"].1, SMALL + 800);

        // Clearing both gives their bytes back.
        *lock(&c.height) = None;
        store.refresh("c");
        assert_eq!(store.used, 2 * SMALL + 400);
        *lock(&c.mask) = None;
        store.refresh("c");
        assert_eq!(store.used, 2 * SMALL);
        assert_eq!(c.budget_bytes(), SMALL);

        // An image dropped meanwhile is not counted again.
        assert!(store.remove("c"));
        store.refresh("c");
        assert_eq!(store.used, SMALL);
    }

    #[test]
    fn preview_proxies_are_counted() {
        let mut store = ImageStore::new(u64::MAX / 2, 100);
        store.insert("a".into(), entry(10, 10));
        let a = store.get("a").unwrap();
        // A 5×5 proxy of encoded floats: 75 samples of 4 bytes.
        let proxy = a.proxy(Convention::OpenGl, 2);
        assert_eq!((proxy.width(), proxy.height()), (5, 5));
        store.refresh("a");
        assert_eq!(store.used, SMALL + 300);
    }

    #[test]
    fn lanes_supersede_older_tickets() {
        let e = entry(2, 2);
        let first = e.enter_lane("page");
        assert!(!e.superseded("page", first));
        let second = e.enter_lane("page");
        assert!(e.superseded("page", first));
        assert!(!e.superseded("page", second));
        let other = e.enter_lane("script");
        assert!(!e.superseded("script", other));
        assert!(!e.superseded("page", second));
    }

    #[test]
    fn conventions_rebuild_the_same_data() {
        let e = entry(3, 2);
        let gl = e.normals(Convention::OpenGl);
        let dx = e.normals(Convention::DirectX);
        assert_eq!(dx.convention(), Convention::DirectX);
        assert_eq!(gl.data(), dx.data());
    }
}
