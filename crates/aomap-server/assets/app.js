// The aomap page: uploads a normal map, builds the controls from GET /api/methods, refreshes
// the AO on a downscaled proxy while a slider moves and at full resolution on release, and
// shows the maps in 2D (zoom, pan, split, tiling) and 3D.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);

  /** A lane name for this page: its requests supersede only each other on the server. */
  const LANE = "page-" + Math.random().toString(36).slice(2, 10);

  const state = {
    catalog: null,
    settings: null,
    image: null,          // the server's image info
    normalUrl: null,
    aoUrl: null,
    aoKind: null,         // "proxy" | "full"
    revision: 0,
    inflight: null,       // { controller, started, kind }
    pendingKind: null,
    pendingTimer: 0,
    view: "ao",
    zoom: { scale: 1, tx: 0, ty: 0, fit: true },
    split: 50,
    controls: new Map(),  // key -> { spec, set(value) }
  };

  // ---------------------------------------------------------------- messages

  function showError(message) {
    $("error-text").textContent = message;
    $("error").hidden = false;
  }

  function clearError() {
    $("error").hidden = true;
  }

  function setStatus(text, busy) {
    const s = $("status");
    s.textContent = text;
    s.classList.toggle("busy", !!busy);
  }

  /** fetch with the API's error convention: non-2xx answers carry { "error": "..." }. */
  async function api(path, options) {
    let response;
    try {
      response = await fetch(path, options);
    } catch (e) {
      if (e.name === "AbortError") throw e;
      throw new Error("The aomap server cannot be reached: is `aomap serve` still running?");
    }
    if (!response.ok) {
      let message = "The server answered " + response.status + " " + response.statusText + ".";
      try {
        const body = await response.json();
        if (body && body.error) message = body.error;
      } catch (e) { /* not JSON: keep the status line */ }
      const err = new Error(message);
      err.status = response.status;
      throw err;
    }
    return response;
  }

  function sentence(text) {
    const t = String(text || "Something went wrong.").trim();
    const cap = t.charAt(0).toUpperCase() + t.slice(1);
    return /[.!?]$/.test(cap) ? cap : cap + ".";
  }

  // ---------------------------------------------------------------- settings

  const clone = (v) => JSON.parse(JSON.stringify(v));

  function getPath(obj, key) {
    return key.split(".").reduce((o, k) => (o == null ? undefined : o[k]), obj);
  }

  function setPath(obj, key, value) {
    const parts = key.split(".");
    let o = obj;
    for (const p of parts.slice(0, -1)) {
      if (typeof o[p] !== "object" || o[p] === null) o[p] = {};
      o = o[p];
    }
    o[parts[parts.length - 1]] = value;
  }

  function controlId(key) {
    return "param-" + key.replace(/[^a-z0-9]+/gi, "-");
  }

  function decimals(step) {
    const s = String(step);
    return s.includes(".") ? s.split(".")[1].length : 0;
  }

  /** A slider + number field, checkbox or drop-down for one parameter spec. */
  function makeControl(spec) {
    const id = controlId(spec.key);
    const wrap = document.createElement("div");
    wrap.className = "param " + spec.kind;
    const usedBy = spec.methods && spec.methods.length ? " Used by: " + spec.methods.join(", ") + "." : "";
    if (spec.description || usedBy) wrap.title = (spec.description + usedBy).trim();
    const value = () => getPath(state.settings, spec.key);

    if (spec.kind === "bool") {
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.id = id;
      label.append(box, " " + spec.label);
      wrap.append(label);
      box.addEventListener("change", () => {
        setPath(state.settings, spec.key, box.checked);
        requestAo("full");
      });
      return { el: wrap, set: () => { box.checked = !!value(); } };
    }

    if (spec.kind === "choice") {
      wrap.className = "row";
      const label = document.createElement("label");
      label.htmlFor = id;
      label.textContent = spec.label;
      const select = document.createElement("select");
      select.id = id;
      for (const c of spec.choices) {
        const o = document.createElement("option");
        o.value = c;
        o.textContent = c === "opengl" ? "OpenGL (Y+)" : c === "directx" ? "DirectX (Y−)" : c === "auto" ? "Auto (detect)" : c.charAt(0).toUpperCase() + c.slice(1);
        select.append(o);
      }
      wrap.append(label, select);
      select.addEventListener("change", () => {
        setPath(state.settings, spec.key, select.value);
        if (spec.key === "convention" && viewer) viewer.setOptions({ directx: select.value === "directx" });
        requestAo("full");
      });
      return { el: wrap, set: () => { select.value = value(); } };
    }

    const isInt = spec.kind === "int";
    const step = spec.increment || (isInt ? 1 : 0.01);
    const head = document.createElement("div");
    head.className = "head";
    const label = document.createElement("label");
    label.htmlFor = id;
    label.id = id + "-label";
    label.textContent = spec.label;
    const number = document.createElement("input");
    number.type = "number";
    number.id = id;
    number.step = String(step);
    if (spec.min != null && spec.key.startsWith("post.")) number.min = String(spec.min);
    head.append(label, number);
    const range = document.createElement("input");
    range.type = "range";
    range.id = id + "-range";
    range.setAttribute("aria-labelledby", id + "-label");
    range.min = String(spec.min != null ? spec.min : 0);
    range.max = String(spec.max != null ? spec.max : 1);
    range.step = String(step);
    wrap.append(head, range);
    const digits = decimals(step);
    const show = (v) => {
      number.value = isInt ? String(Math.round(v)) : String(Number(Number(v).toFixed(Math.max(digits, 3))));
      range.value = String(v);
    };
    range.addEventListener("input", () => {
      const v = isInt ? Math.round(Number(range.value)) : Number(range.value);
      setPath(state.settings, spec.key, v);
      number.value = isInt ? String(v) : String(Number(v.toFixed(Math.max(digits, 3))));
      requestAo("proxy");
    });
    range.addEventListener("change", () => requestAo("full"));
    number.addEventListener("change", () => {
      const v = Number(number.value);
      if (!Number.isFinite(v) || number.value.trim() === "") {
        show(value());
        return;
      }
      setPath(state.settings, spec.key, isInt ? Math.round(v) : v);
      range.value = String(v);
      requestAo("full");
    });
    return { el: wrap, set: () => show(value()) };
  }

  function currentMethod() {
    return state.catalog.methods.find((m) => m.name === state.settings.method) || state.catalog.methods[0];
  }

  function buildMethodParams() {
    const method = currentMethod();
    $("method-description").textContent = method.description || "";
    const box = $("method-params");
    box.replaceChildren();
    for (const key of [...state.controls.keys()]) {
      if (state.controls.get(key).method) state.controls.delete(key);
    }
    for (const spec of method.params) {
      if (getPath(state.settings, spec.key) === undefined) setPath(state.settings, spec.key, clone(spec.default));
      const c = makeControl(spec);
      c.method = true;
      state.controls.set(spec.key, c);
      box.append(c.el);
      c.set();
    }
    if (!method.params.length) {
      const p = document.createElement("p");
      p.className = "hint";
      p.textContent = "This method has no parameters.";
      box.append(p);
    }
  }

  function buildControls() {
    const select = $("method");
    select.replaceChildren();
    for (const m of state.catalog.methods) {
      const o = document.createElement("option");
      o.value = m.name;
      o.textContent = m.label || m.name;
      select.append(o);
    }
    select.addEventListener("change", () => {
      state.settings.method = select.value;
      buildMethodParams();
      // A preview first (ray tracing at full resolution can take minutes), then the full map.
      requestAo("proxy");
    });
    for (const spec of state.catalog.common) {
      const c = makeControl(spec);
      state.controls.set(spec.key, c);
      (spec.key.startsWith("post.") ? $("levels-params") : $("sampling-params")).append(c.el);
    }
    syncControls();
  }

  /**
   * The download menu's choices: [format of the download API, bit depth it sets or null].
   * TGA has no 16-bit grey, so choosing it sets 8 bits.
   */
  const OUT_FORMATS = {
    png8: ["png", 8], png16: ["png", 16], tif8: ["tif", 8], tif16: ["tif", 16],
    tga: ["tga", 8], exr: ["exr", null], dds: ["dds", null],
  };

  /** Shows state.settings in every control. */
  function syncControls() {
    $("method").value = state.settings.method;
    buildMethodParams();
    for (const c of state.controls.values()) c.set();
    const bits = getPath(state.settings, "output.bits");
    const shown = OUT_FORMATS[$("out-format").value];
    if (shown && (shown[0] === "png" || shown[0] === "tif")) $("out-format").value = shown[0] + (bits === 16 ? "16" : "8");
    if (viewer) viewer.setOptions({ directx: state.settings.convention === "directx" });
  }

  // ---------------------------------------------------------------- AO requests

  /**
   * Asks for a new AO. "proxy" computes on the downscaled normals (while a slider moves),
   * "full" at full resolution. A request in flight is aborted when a newer one is sent; while
   * dragging, a new proxy waits until the one in flight is 100 ms old, so refreshes keep
   * arriving instead of every request being cancelled by the next mouse move.
   */
  function requestAo(kind) {
    if (!state.image) return;
    clearTimeout(state.pendingTimer);
    const f = state.inflight;
    if (kind === "proxy" && f && f.kind === "proxy") {
      const age = performance.now() - f.started;
      if (age < 100) {
        state.pendingKind = "proxy";
        state.pendingTimer = setTimeout(() => requestAo("proxy"), 100 - age);
        return;
      }
    }
    state.pendingKind = null;
    sendAo(kind);
  }

  async function sendAo(kind) {
    if (state.inflight) state.inflight.controller.abort();
    const controller = new AbortController();
    const me = { controller, started: performance.now(), kind };
    state.inflight = me;
    const image = state.image;
    let query = "?lane=" + LANE;
    if (kind === "proxy") query += "&proxy=" + $("proxy-size").value;
    setStatus(kind === "proxy" ? "Previewing…" : "Computing…", true);
    // A full-resolution computation can take a while (ray tracing, large maps): show its
    // stage and percentage, as the server reports them, until it answers.
    $("cancel-compute").hidden = kind === "proxy";
    const poll = kind === "proxy" ? null : setInterval(async () => {
      try {
        const r = await fetch("/api/images/" + image.id + "/progress");
        const p = await r.json();
        if (state.inflight !== me || !p.stage || p.lane !== LANE) return;
        const pct = p.done == null ? "" : " " + Math.round(100 * p.done) + "%";
        setStatus("Computing… " + p.stage + pct + " · " + Math.round(p.seconds) + " s", true);
      } catch (_) { /* the answer itself reports errors */ }
    }, 500);
    try {
      const response = await api("/api/images/" + image.id + "/ao" + query, {
        method: "POST",
        headers: { "content-type": "application/json" },
        body: JSON.stringify(state.settings),
        signal: controller.signal,
      });
      const blob = await response.blob();
      if (state.inflight !== me) return;
      const w = response.headers.get("x-aomap-width");
      const h = response.headers.get("x-aomap-height");
      const scale = Number(response.headers.get("x-aomap-scale") || 1);
      const ms = Number(response.headers.get("x-aomap-millis") || 0);
      const used = response.headers.get("x-aomap-convention") || "";
      if (viewer) viewer.setOptions({ directx: used.startsWith("directx") });
      await showAo(blob);
      if (state.inflight !== me) return;
      state.aoKind = scale > 1 ? "proxy" : "full";
      state.revision += 1;
      document.body.dataset.aoRevision = String(state.revision);
      document.body.dataset.aoKind = state.aoKind;
      clearError();
      const wrapUsed = response.headers.get("x-aomap-wrap") || "";
      const auto = (used.includes("auto") ? " · " + (used.startsWith("directx") ? "DirectX" : "OpenGL") + " detected" : "")
        + (wrapUsed.includes("auto") ? " · " + (wrapUsed.startsWith("clamp") ? "not tiling (clamp)" : "tiling (repeat)") + (wrapUsed.includes("weak") ? "?" : "") : "");
      setStatus((scale > 1 ? "Preview " : "Full ") + w + "×" + h + " · " + Math.round(ms) + " ms" + auto, false);
      state.inflight = null;
      if (state.pendingKind) requestAo(state.pendingKind);
      else if (kind === "proxy" && state.aoKind === "proxy" && !dragging()) requestAo("full");
    } catch (e) {
      if (state.inflight === me) state.inflight = null;
      if (e.name === "AbortError" || e.status === 409) return;
      setStatus("", false);
      showError(sentence(e.message));
    } finally {
      if (poll) clearInterval(poll);
      if (state.inflight === me || !state.inflight) $("cancel-compute").hidden = true;
    }
  }

  /** Stops the running full-resolution computation: the request is aborted, and the server,
   *  seeing its client gone, stops the work. The preview stays on screen. */
  function cancelCompute() {
    const f = state.inflight;
    if (!f || f.kind === "proxy") return;
    state.inflight = null;
    state.pendingKind = null;
    f.controller.abort();
    $("cancel-compute").hidden = true;
    setStatus("Cancelled: showing the preview", false);
  }

  /** True while a pointer is down on a slider (its release asks for the full resolution). */
  let pointerDown = false;
  function dragging() { return pointerDown; }
  document.addEventListener("pointerdown", () => { pointerDown = true; }, true);
  document.addEventListener("pointerup", () => { pointerDown = false; }, true);

  function showAo(blob) {
    const url = URL.createObjectURL(blob);
    const img = new Image();
    img.src = url;
    return img.decode().then(() => {
      const old = state.aoUrl;
      state.aoUrl = url;
      renderView();
      if (old) setTimeout(() => URL.revokeObjectURL(old), 1000);
      if (viewer) viewer.setAoMap(img);
    }, () => {
      URL.revokeObjectURL(url);
      throw new Error("The browser could not display the AO image.");
    });
  }

  // ---------------------------------------------------------------- images

  function describe(info) {
    const channels = { 2: "RG", 3: "RGB", 4: "RGBA" }[info.channels] || info.channels + " channels";
    return info.name + " · " + info.width + "×" + info.height + " · " + channels + " " + info.sample + " " + info.format;
  }

  async function openFile(file) {
    if (!file) return;
    clearError();
    setStatus("Uploading " + file.name + "…", true);
    try {
      const response = await api("/api/images?name=" + encodeURIComponent(file.name), {
        method: "POST",
        headers: { "content-type": "application/octet-stream" },
        body: file,
      });
      const info = await response.json();
      setStatus("Decoding…", true);
      const normal = await api("/api/images/" + info.id + "/normal.png");
      const blob = await normal.blob();
      const url = URL.createObjectURL(blob);
      const img = new Image();
      img.src = url;
      await img.decode();
      if (state.image) {
        fetch("/api/images/" + state.image.id, { method: "DELETE" }).catch(() => {});
      }
      if (state.normalUrl) URL.revokeObjectURL(state.normalUrl);
      if (state.aoUrl) URL.revokeObjectURL(state.aoUrl);
      state.image = info;
      state.normalUrl = url;
      state.aoUrl = null;
      state.zoom.fit = true;
      $("image-info").textContent = describe(info);
      $("image-info").title = describe(info);
      showHeight(null);
      showMask(null);
      $("height-button").disabled = false;
      $("mask-button").disabled = false;
      $("dropzone").hidden = true;
      $("download-ao").disabled = false;
      if (viewer) viewer.setNormalMap(img);
      renderView();
      requestAo("full");
    } catch (e) {
      setStatus("", false);
      showError(sentence(e.message));
    }
  }

  /** Shows the uploaded height map (the server's answer), or none. */
  function showHeight(info) {
    $("height-clear").hidden = !info;
    if (!info) {
      $("height-info").textContent = "Optional: horizon, raytrace and combined then use its depth, fitted to the normals.";
      $("height-info").title = "";
      return;
    }
    const fit = info.fit || {};
    const text = info.name + " · depth " + Number(fit.depth).toFixed(2) + " · fit r " + Number(fit.r).toFixed(2)
      + (fit.used ? "" : " · not used");
    $("height-info").textContent = text;
    $("height-info").title = fit.note || "Used by horizon, raytrace and combined; the depth is fitted to the normals";
  }

  /** Uploads `file` as the image's `kind` map ("height" or "mask"), shows the server's
   *  answer with `show`, and recomputes. */
  async function openExtra(kind, file, show) {
    if (!file || !state.image) return;
    if (kind === "height") setStatus("Fitting the height map…", true);
    try {
      const response = await api("/api/images/" + state.image.id + "/" + kind + "?name=" + encodeURIComponent(file.name), {
        method: "POST",
        headers: { "content-type": "application/octet-stream" },
        body: file,
      });
      const info = await response.json();
      show(info);
      if (info.fit && info.fit.note) showError(sentence(info.fit.note));
      requestAo("full");
    } catch (e) {
      setStatus("", false);
      showError(sentence(e.message));
    }
  }

  /** Forgets the image's `kind` map and recomputes. */
  async function clearExtra(kind, show) {
    if (!state.image) return;
    try {
      await api("/api/images/" + state.image.id + "/" + kind, { method: "DELETE" });
      show(null);
      requestAo("full");
    } catch (e) {
      showError(sentence(e.message));
    }
  }

  const MASK_HINT = "Optional: texels outside it neither occlude nor are occluded and get the no-data fill.";

  /** Shows the uploaded mask (the server's answer), or none. */
  function showMask(info) {
    $("mask-clear").hidden = !info;
    $("mask-info").textContent = info
      ? info.name + " · " + Math.round(100 * info.valid) + "% of the texels valid"
      : MASK_HINT;
  }

  function saveBlob(blob, name) {
    const url = URL.createObjectURL(blob);
    const a = document.createElement("a");
    a.href = url;
    a.download = name;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }

  function fileNameOf(response, fallback) {
    const cd = response.headers.get("content-disposition") || "";
    const m = /filename="([^"]+)"/.exec(cd);
    return m ? m[1] : fallback;
  }

  /** Applies the bit depth of the chosen download format to the settings; returns the format. */
  function applyOutFormat() {
    const [format, bits] = OUT_FORMATS[$("out-format").value] || ["png", null];
    if (bits !== null) setPath(state.settings, "output.bits", bits);
    return format;
  }

  async function downloadAo() {
    if (!state.image) return;
    const format = applyOutFormat();
    setStatus("Preparing the full-resolution AO…", true);
    try {
      const response = await api("/api/images/" + state.image.id + "/download?format=" + format, {
        method: "POST",
        headers: { "content-type": "application/json" },
        body: JSON.stringify(state.settings),
      });
      saveBlob(await response.blob(), fileNameOf(response, "ao." + format));
      setStatus("Downloaded", false);
    } catch (e) {
      setStatus("", false);
      showError(sentence(e.message));
    }
  }

  async function savePreset() {
    applyOutFormat();
    try {
      const response = await api("/api/presets/export", {
        method: "POST",
        headers: { "content-type": "application/json" },
        body: JSON.stringify(state.settings),
      });
      saveBlob(await response.blob(), fileNameOf(response, "aomap_preset.toml"));
    } catch (e) {
      showError(sentence(e.message));
    }
  }

  async function loadPreset(file) {
    if (!file) return;
    try {
      const text = await file.text();
      const response = await api("/api/presets/import", {
        method: "POST",
        headers: { "content-type": "application/toml" },
        body: text,
      });
      state.settings = await response.json();
      syncControls();
      clearError();
      setStatus("Preset " + file.name + " loaded", false);
      requestAo("full");
    } catch (e) {
      showError(sentence(file.name + ": " + e.message));
    }
  }

  // ---------------------------------------------------------------- 2D views

  const view2d = $("view2d");
  const paneA = $("pane-a"), paneB = $("pane-b");
  const contentA = $("content-a"), contentB = $("content-b");

  function layer(url, w, h, cls) {
    const img = document.createElement("img");
    img.src = url;
    img.width = w;
    img.height = h;
    img.alt = "";
    img.draggable = false;
    if (cls) img.className = cls;
    return img;
  }

  function label(text) {
    const l = document.createElement("span");
    l.className = "label";
    l.textContent = text;
    return l;
  }

  /** The size of what the 2D view shows, in texels. */
  function contentSize() {
    const { width, height } = state.image;
    return state.view === "tiled" ? [width * 3, height * 3] : [width, height];
  }

  function renderView() {
    const v = state.view;
    document.body.classList.toggle("mode-split", v === "split");
    document.body.classList.toggle("mode-tiled", v === "tiled");
    $("tools-2d").hidden = v === "3d";
    $("tools-3d").hidden = v !== "3d";
    view2d.hidden = v === "3d";
    $("view3d").hidden = v !== "3d";
    for (const b of document.querySelectorAll(".tabs button")) {
      b.setAttribute("aria-selected", String(b.dataset.view === v));
    }
    if (v === "3d") {
      if (viewer) viewer.requestRender();
      return;
    }
    paneB.hidden = v !== "side";
    $("split-line").hidden = v !== "split" || !state.image;
    for (const el of [contentA, contentB]) el.replaceChildren();
    for (const el of paneA.querySelectorAll(".clip, .label")) el.remove();
    for (const el of paneB.querySelectorAll(".label")) el.remove();
    if (!state.image) return;
    const { width: w, height: h } = state.image;
    const ao = state.aoUrl;
    const normal = state.normalUrl;
    if (v === "normal") {
      contentA.append(layer(normal, w, h));
    } else if (v === "ao") {
      if (ao) contentA.append(layer(ao, w, h));
    } else if (v === "side") {
      contentA.append(layer(normal, w, h));
      if (ao) contentB.append(layer(ao, w, h));
      paneA.append(label("Normal"));
      paneB.append(label("AO"));
    } else if (v === "split") {
      contentA.append(layer(normal, w, h));
      if (ao) {
        const clip = document.createElement("div");
        clip.className = "clip";
        clip.style.clipPath = "inset(0 0 0 " + state.split + "%)";
        const c = document.createElement("div");
        c.className = "content";
        c.id = "content-split";
        c.append(layer(ao, w, h));
        clip.append(c);
        paneA.append(clip);
      }
      paneA.append(label("Normal | AO"));
      $("split-line").style.left = state.split + "%";
    } else if (v === "tiled") {
      const url = $("tile-layer").value === "normal" ? normal : ao;
      if (url) {
        const tile = document.createElement("div");
        tile.className = "tile";
        tile.style.width = w * 3 + "px";
        tile.style.height = h * 3 + "px";
        tile.style.backgroundImage = "url(" + url + ")";
        tile.style.backgroundSize = w + "px " + h + "px";
        contentA.append(tile);
      }
    }
    applyZoom();
  }

  function fitZoom() {
    if (!state.image) return;
    const [cw, ch] = contentSize();
    const pw = paneA.clientWidth, ph = paneA.clientHeight;
    if (!pw || !ph) return;
    const s = Math.min(pw / cw, ph / ch) * 0.94;
    state.zoom = { scale: s, tx: (pw - cw * s) / 2, ty: (ph - ch * s) / 2, fit: true };
  }

  function applyZoom() {
    if (!state.image) return;
    if (state.zoom.fit) fitZoom();
    const { scale, tx, ty } = state.zoom;
    const t = "translate(" + tx + "px, " + ty + "px) scale(" + scale + ")";
    for (const el of view2d.querySelectorAll(".content")) el.style.transform = t;
    view2d.classList.toggle("pixelated", scale >= 1);
    $("zoom-level").textContent = Math.round(scale * 100) + "%";
  }

  function zoomBy(factor, cx, cy) {
    if (!state.image) return;
    const z = state.zoom;
    const ns = Math.max(0.02, Math.min(64, z.scale * factor));
    const k = ns / z.scale;
    if (cx === undefined) {
      cx = paneA.clientWidth / 2;
      cy = paneA.clientHeight / 2;
    }
    state.zoom = { scale: ns, tx: cx - (cx - z.tx) * k, ty: cy - (cy - z.ty) * k, fit: false };
    applyZoom();
  }

  function zoomTo(scale) {
    if (!state.image) return;
    state.zoom.fit = false;
    zoomBy(scale / state.zoom.scale);
  }

  function bindViewer2d() {
    let drag = null;
    view2d.addEventListener("wheel", (e) => {
      e.preventDefault();
      const pane = e.target.closest(".pane") || paneA;
      const r = pane.getBoundingClientRect();
      zoomBy(Math.exp(-e.deltaY * 0.0015), e.clientX - r.left, e.clientY - r.top);
    }, { passive: false });
    view2d.addEventListener("pointerdown", (e) => {
      if (e.target.id === "split-line") return;
      drag = [e.clientX, e.clientY];
      view2d.setPointerCapture(e.pointerId);
      view2d.classList.add("panning");
    });
    view2d.addEventListener("pointermove", (e) => {
      if (!drag) return;
      state.zoom.tx += e.clientX - drag[0];
      state.zoom.ty += e.clientY - drag[1];
      state.zoom.fit = false;
      drag = [e.clientX, e.clientY];
      applyZoom();
    });
    const end = () => { drag = null; view2d.classList.remove("panning"); };
    view2d.addEventListener("pointerup", end);
    view2d.addEventListener("pointercancel", end);
    view2d.addEventListener("keydown", (e) => {
      const pan = 40;
      const actions = {
        "+": () => zoomBy(1.25), "=": () => zoomBy(1.25), "-": () => zoomBy(0.8),
        "0": () => { state.zoom.fit = true; applyZoom(); }, "1": () => zoomTo(1),
        ArrowLeft: () => { state.zoom.tx += pan; }, ArrowRight: () => { state.zoom.tx -= pan; },
        ArrowUp: () => { state.zoom.ty += pan; }, ArrowDown: () => { state.zoom.ty -= pan; },
      };
      const act = actions[e.key];
      if (!act) return;
      e.preventDefault();
      if (e.key.startsWith("Arrow")) state.zoom.fit = false;
      act();
      applyZoom();
    });
    const line = $("split-line");
    line.addEventListener("pointerdown", (e) => {
      e.stopPropagation();
      line.setPointerCapture(e.pointerId);
      const move = (ev) => {
        const r = paneA.getBoundingClientRect();
        setSplit(((ev.clientX - r.left) / r.width) * 100);
      };
      line.addEventListener("pointermove", move);
      line.addEventListener("pointerup", () => line.removeEventListener("pointermove", move), { once: true });
    });
    $("split-position").addEventListener("input", (e) => setSplit(Number(e.target.value)));
  }

  function setSplit(p) {
    state.split = Math.max(0, Math.min(100, p));
    $("split-position").value = String(Math.round(state.split));
    const clip = paneA.querySelector(".clip");
    if (clip) clip.style.clipPath = "inset(0 0 0 " + state.split + "%)";
    $("split-line").style.left = state.split + "%";
  }

  // ---------------------------------------------------------------- 3D

  let viewer = null;

  function bind3d() {
    viewer = new window.AoViewer3D($("gl-canvas"), $("gl-message"));
    const opts = () => ({
      shape: $("shape").value,
      ao: $("ao-on").checked,
      azimuth: Number($("light-azimuth").value),
      elevation: Number($("light-elevation").value),
      ambient: Number($("ambient").value) / 100,
    });
    for (const id of ["shape", "ao-on", "light-azimuth", "light-elevation", "ambient"]) {
      $(id).addEventListener("input", () => viewer.setOptions(opts()));
      $(id).addEventListener("change", () => viewer.setOptions(opts()));
    }
    viewer.setOptions(opts());
  }

  // ---------------------------------------------------------------- wiring

  function bindPage() {
    $("open-button").addEventListener("click", () => $("file-input").click());
    $("choose-file").addEventListener("click", () => $("file-input").click());
    $("file-input").addEventListener("change", (e) => {
      openFile(e.target.files[0]);
      e.target.value = "";
    });
    $("height-button").addEventListener("click", () => $("height-input").click());
    $("height-input").addEventListener("change", (e) => {
      openExtra("height", e.target.files[0], showHeight);
      e.target.value = "";
    });
    $("height-clear").addEventListener("click", () => clearExtra("height", showHeight));
    $("mask-button").addEventListener("click", () => $("mask-input").click());
    $("mask-input").addEventListener("change", (e) => {
      openExtra("mask", e.target.files[0], showMask);
      e.target.value = "";
    });
    $("mask-clear").addEventListener("click", () => clearExtra("mask", showMask));
    $("cancel-compute").addEventListener("click", cancelCompute);
    $("download-ao").addEventListener("click", downloadAo);
    $("save-preset").addEventListener("click", savePreset);
    $("load-preset").addEventListener("click", () => $("preset-input").click());
    $("preset-input").addEventListener("change", (e) => {
      loadPreset(e.target.files[0]);
      e.target.value = "";
    });
    $("error-close").addEventListener("click", clearError);
    $("reset-settings").addEventListener("click", () => {
      state.settings = clone(state.catalog.defaults);
      syncControls();
      requestAo("full");
    });
    $("out-format").addEventListener("change", applyOutFormat);
    $("proxy-size").addEventListener("change", () => requestAo("proxy"));
    for (const b of document.querySelectorAll(".tabs button")) {
      b.addEventListener("click", () => {
        const fitNeeded = (b.dataset.view === "tiled") !== (state.view === "tiled");
        state.view = b.dataset.view;
        if (fitNeeded) state.zoom.fit = true;
        renderView();
      });
    }
    $("zoom-in").addEventListener("click", () => zoomBy(1.25));
    $("zoom-out").addEventListener("click", () => zoomBy(0.8));
    $("zoom-fit").addEventListener("click", () => { state.zoom.fit = true; applyZoom(); });
    $("zoom-1").addEventListener("click", () => zoomTo(1));
    $("tile-layer").addEventListener("change", renderView);
    window.addEventListener("resize", () => {
      applyZoom();
      if (viewer) viewer.requestRender();
    });

    let depth = 0;
    const overlay = $("drop-overlay");
    document.addEventListener("dragenter", (e) => {
      if (![...(e.dataTransfer ? e.dataTransfer.types : [])].includes("Files")) return;
      depth += 1;
      overlay.hidden = false;
    });
    document.addEventListener("dragleave", () => {
      depth = Math.max(0, depth - 1);
      if (!depth) overlay.hidden = true;
    });
    document.addEventListener("dragover", (e) => e.preventDefault());
    document.addEventListener("drop", (e) => {
      e.preventDefault();
      depth = 0;
      overlay.hidden = true;
      const file = e.dataTransfer && e.dataTransfer.files[0];
      if (!file) return;
      if (/\.toml$/i.test(file.name)) loadPreset(file);
      else openFile(file);
    });
  }

  async function start() {
    bindPage();
    bindViewer2d();
    bind3d();
    try {
      const response = await api("/api/methods");
      state.catalog = await response.json();
      state.settings = clone(state.catalog.defaults);
      buildControls();
      renderView();
      document.body.dataset.ready = "true";
    } catch (e) {
      showError(sentence(e.message));
    }
  }

  window.addEventListener("error", (e) => showError(sentence("The page hit an unexpected problem: " + (e.message || "unknown error"))));
  window.addEventListener("unhandledrejection", (e) => showError(sentence("The page hit an unexpected problem: " + ((e.reason && e.reason.message) || "unknown error"))));

  start();
})();
