// End-to-end test of the `aomap serve` page in headless Chromium (driven by playwright-core,
// using the system's Chromium). Started by run.sh, which builds the binaries and runs the server.
//
// Environment: AOMAP_URL (the page), AOMAP_BIN (the aomap command), CHROMIUM (the browser),
// SAMPLE (the normal map to open), ARTEFACTS (where screenshots and downloads go) and, when set,
// DOCS_SCREENSHOT (a path where the 1280×720 screenshot for the documentation is written).

import { execFileSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

const env = (name) => {
  const v = process.env[name];
  if (!v) throw new Error(`${name} is not set (run tests/e2e/run.sh)`);
  return v;
};

const URL_ = env("AOMAP_URL");
const AOMAP = env("AOMAP_BIN");
const SAMPLE = env("SAMPLE");
const ART = env("ARTEFACTS");
const TIMEOUT = 30000;

let passed = 0;
let failed = 0;

function check(condition, what) {
  if (!condition) throw new Error("check failed: " + what);
}

async function step(name, fn) {
  const started = Date.now();
  try {
    await fn();
    passed += 1;
    console.log(`ok - ${name} (${Date.now() - started} ms)`);
  } catch (e) {
    failed += 1;
    console.log(`not ok - ${name}: ${e.message}`);
    throw e;
  }
}

const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "aomap-e2e-profile-"));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: env("CHROMIUM"),
  headless: true,
  acceptDownloads: true,
  viewport: { width: 1280, height: 720 },
  args: [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    // Software WebGL (SwiftShader) for the 3D preview on machines without a GPU.
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
  ],
});

const pageErrors = [];
const shot = (page, name) => page.screenshot({ path: path.join(ART, name) });

try {
  const page = context.pages()[0] || (await context.newPage());
  page.setDefaultTimeout(TIMEOUT);
  page.on("pageerror", (e) => pageErrors.push(e.message));
  page.on("console", (m) => {
    if (m.type() === "error") console.log("  browser console: " + m.text());
  });

  const revision = () => page.evaluate(() => Number(document.body.dataset.aoRevision || 0));
  const waitForRevision = (after, kind) =>
    page.waitForFunction(
      ([r, k]) => Number(document.body.dataset.aoRevision || 0) > r && (!k || document.body.dataset.aoKind === k),
      [after, kind],
    );

  await step("the page loads and builds its controls from /api/methods", async () => {
    await page.goto(URL_);
    await page.waitForSelector("body[data-ready=true]");
    check(await page.isVisible("#dropzone"), "the drop zone is shown before an image is opened");
    check(await page.isVisible("#param-step-range"), "the step slider exists");
    check((await page.locator("#method option").count()) >= 1, "methods are listed");
    await shot(page, "01-empty.png");
  });

  await step("a file that is not an image shows one readable sentence", async () => {
    await page.setInputFiles("#file-input", {
      name: "notes.png",
      mimeType: "image/png",
      buffer: Buffer.from("certainly not a PNG file"),
    });
    await page.waitForSelector("#error:not([hidden])");
    const text = (await page.textContent("#error-text")).trim();
    check(/not an image/.test(text), `error text: ${text}`);
    check(!text.includes("\n"), "one line");
    await page.click("#error-close");
  });

  await step("opening the sample computes its AO", async () => {
    const before = await revision();
    await page.setInputFiles("#file-input", SAMPLE);
    await waitForRevision(before, "full");
    const info = await page.textContent("#image-info");
    check(info.includes("512×512"), `image info: ${info}`);
    check(await page.isHidden("#dropzone"), "the drop zone is gone");
    await shot(page, "02-ao.png");
  });

  await step("dragging the step slider refreshes a proxy, then the full resolution", async () => {
    await page.evaluate(() => {
      window.__kinds = [];
      new MutationObserver(() => window.__kinds.push(document.body.dataset.aoKind)).observe(document.body, {
        attributes: true,
        attributeFilter: ["data-ao-revision"],
      });
    });
    // The sample is 512², so a 256 px live preview is a real (2×) downscale.
    await page.selectOption("#proxy-size", "256");
    // The observer's record, not the current state: a fast full-resolution refresh may
    // replace the proxy before a poll sees it.
    await page.waitForFunction(() => window.__kinds.includes("proxy"));
    await page.waitForFunction(() => !document.querySelector("#status.busy"));
    await page.evaluate(() => {
      window.__kinds = [];
    });
    const slider = page.locator("#param-step-range");
    const box = await slider.boundingBox();
    const [min, max] = await slider.evaluate((el) => [Number(el.min), Number(el.max)]);
    const xOf = (v) => box.x + 8 + ((v - min) / (max - min)) * (box.width - 16);
    const y = box.y + box.height / 2;
    const before = await revision();
    await page.mouse.move(xOf(1.0), y);
    await page.mouse.down();
    for (let i = 1; i <= 12; i++) {
      await page.mouse.move(xOf(1.0 + (i / 12) * 2.0), y);
      await page.waitForTimeout(60);
    }
    // Hold still until a proxy refresh has arrived, as an artist watching the preview would.
    await waitForRevision(before, "proxy");
    await page.mouse.up();
    await page.waitForFunction(() => document.body.dataset.aoKind === "full" && !document.querySelector("#status.busy"));
    const kinds = await page.evaluate(() => window.__kinds);
    check(kinds.includes("proxy"), `proxy refreshes seen: ${kinds.join(",")}`);
    check(kinds[kinds.length - 1] === "full", "the last refresh is full resolution");
    const step = Number(await page.inputValue("#param-step"));
    check(step > 1.5, `the step moved (now ${step})`);
    console.log(`  step is now ${step}; refreshes: ${kinds.join(",")}`);
    await shot(page, "03-after-drag.png");
  });

  const presetPath = path.join(ART, "preset.toml");
  const pageAo = path.join(ART, "ao_from_page.png");
  const cliAo = path.join(ART, "ao_from_cli.png");

  await step("the preset and the AO download", async () => {
    let wait = page.waitForEvent("download");
    await page.click("#save-preset");
    let download = await wait;
    await download.saveAs(presetPath);
    check(fs.readFileSync(presetPath, "utf8").includes("step = "), "the preset has the step");

    await page.selectOption("#out-format", "png8");
    wait = page.waitForEvent("download");
    await page.click("#download-ao");
    download = await wait;
    check(download.suggestedFilename() === "bricks_ao.png", `file name ${download.suggestedFilename()}`);
    await download.saveAs(pageAo);
  });

  await step("the downloaded AO is byte-identical to `aomap --preset`", async () => {
    fs.rmSync(cliAo, { force: true });
    execFileSync(AOMAP, ["--preset", presetPath, SAMPLE, "-o", cliAo, "--quiet"], { stdio: "inherit" });
    const a = fs.readFileSync(pageAo);
    const b = fs.readFileSync(cliAo);
    check(a.length > 1000, `the page's file has ${a.length} bytes`);
    check(a.equals(b), `page ${a.length} bytes vs CLI ${b.length} bytes differ`);
  });

  await step("the 2D views render", async () => {
    for (const view of ["normal", "side", "split", "tiled"]) {
      await page.click(`.tabs button[data-view=${view}]`);
      const count = await page.locator("#view2d img, #view2d .tile").count();
      check(count >= 1, `${view} shows images`);
      await shot(page, `04-view-${view}.png`);
    }
    await page.click(".tabs button[data-view=ao]");
    await page.focus("#view2d");
    await page.keyboard.press("1");
    check((await page.textContent("#zoom-level")).trim() === "100%", "1 zooms to 1:1");
    await page.keyboard.press("+");
    await page.keyboard.press("+");
    const pixelated = await page.evaluate(() => document.getElementById("view2d").classList.contains("pixelated"));
    check(pixelated, "zoomed-in views use nearest filtering");
    await shot(page, "05-zoomed.png");
    await page.keyboard.press("0");
  });

  await step("the 3D preview draws the shaded sphere", async () => {
    await page.click(".tabs button[data-view='3d']");
    check(await page.isHidden("#gl-message"), "WebGL2 is available (software rendering)");
    await page.waitForFunction(() => Number(document.getElementById("gl-canvas").dataset.frames || 0) > 0);
    await page.waitForTimeout(200);
    const stats = await page.evaluate(() => {
      const gl = document.getElementById("gl-canvas");
      const c = document.createElement("canvas");
      c.width = gl.width;
      c.height = gl.height;
      const ctx = c.getContext("2d");
      ctx.drawImage(gl, 0, 0);
      const d = ctx.getImageData(0, 0, c.width, c.height).data;
      let lit = 0, min = 255, max = 0;
      for (let i = 0; i < d.length; i += 4) {
        const v = (d[i] + d[i + 1] + d[i + 2]) / 3;
        if (Math.abs(d[i] - 19) + Math.abs(d[i + 1] - 20) + Math.abs(d[i + 2] - 23) > 30) lit += 1;
        min = Math.min(min, v);
        max = Math.max(max, v);
      }
      return { lit: lit / (d.length / 4), min, max };
    });
    console.log(`  3D canvas: ${(stats.lit * 100).toFixed(1)}% shaded pixels, values ${stats.min.toFixed(0)}–${stats.max.toFixed(0)}`);
    check(stats.lit > 0.05, "the sphere covers part of the canvas");
    check(stats.max - stats.min > 60, "the shading has contrast");
    await shot(page, "06-3d-sphere.png");
    await page.uncheck("#ao-on");
    await page.selectOption("#shape", "plane");
    await page.waitForTimeout(200);
    await shot(page, "07-3d-plane-no-ao.png");
    await page.check("#ao-on");
  });

  await step("presets load back into the controls", async () => {
    const text = fs.readFileSync(presetPath, "utf8").replace(/^step = .*$/m, "step = 4.5");
    const before = await revision();
    await page.setInputFiles("#preset-input", { name: "custom.toml", mimeType: "text/plain", buffer: Buffer.from(text) });
    await waitForRevision(before, "full");
    check((await page.inputValue("#param-step")) === "4.5", "the step shows the preset's value");
    await page.setInputFiles("#preset-input", { name: "typo.toml", mimeType: "text/plain", buffer: Buffer.from("strenght = 2\n") });
    await page.waitForSelector("#error:not([hidden])");
    const err = (await page.textContent("#error-text")).trim();
    check(/strenght/.test(err), `preset error: ${err}`);
    await page.click("#error-close");
  });

  await step("a height map is fitted and used by the horizon method", async () => {
    // The sample's own height field, as `aomap height` writes it (16-bit PNG).
    const heightPath = path.join(ART, "bricks_height.png");
    execFileSync(AOMAP, ["height", SAMPLE, "-o", heightPath, "--overwrite", "--quiet"], { stdio: "inherit" });
    await page.selectOption("#method", "horizon");
    await page.waitForFunction(() => !document.querySelector("#status.busy"));
    const before = await revision();
    await page.setInputFiles("#height-input", heightPath);
    await waitForRevision(before, "full");
    const info = (await page.textContent("#height-info")).trim();
    check(/bricks_height\.png · depth -?[0-9.]+ · fit r (0\.9[0-9]|1\.00)/.test(info), `height info: ${info}`);
    check(await page.isVisible("#height-clear"), "the height map can be removed");
    const cleared = await revision();
    await page.click("#height-clear");
    await waitForRevision(cleared, "full");
    check(await page.isHidden("#height-clear"), "removed");
    // A mask must have the normal map's size: a screenshot does not, and is refused in one
    // sentence.
    await page.setInputFiles("#mask-input", { name: "tiny.png", mimeType: "image/png", buffer: fs.readFileSync(path.join(ART, "01-empty.png")) });
    await page.waitForSelector("#error:not([hidden])");
    const err = (await page.textContent("#error-text")).trim();
    check(/tiny\.png: the mask is 1280x720 but the normal map is 512x512/i.test(err), `mask error: ${err}`);
    check(!err.includes("\n"), "one line");
    await page.click("#error-close");
    await page.selectOption("#method", "differential");
    await page.waitForFunction(() => !document.querySelector("#status.busy"));
  });

  await step("a long ray-traced computation shows its progress and can be cancelled", async () => {
    await page.selectOption("#method", "raytrace");
    await page.fill("#param-rays", "4096");
    await page.locator("#param-rays").blur(); // the change event, as a user leaving the field
    await page.waitForSelector("#cancel-compute:not([hidden])");
    try {
      await page.waitForFunction(() => /raytrace \d+%/.test(document.querySelector("#status").textContent), null, { timeout: 60000 });
    } catch (e) {
      throw new Error("no progress shown; the status says: " + (await page.textContent("#status")));
    }
    await page.click("#cancel-compute");
    await page.waitForFunction(() => /Cancelled/.test(document.querySelector("#status").textContent));
    check(await page.isHidden("#cancel-compute"), "the button is gone");
    // The server stopped the work: the next full computation is answered at once.
    await page.fill("#param-rays", "16");
    await page.locator("#param-rays").blur(); // the change event, as a user leaving the field
    const before = await revision();
    await page.selectOption("#method", "differential");
    await waitForRevision(before, "full");
  });

  await step("without WebGL2 the 3D view says so instead of a blank canvas", async () => {
    const p = await context.newPage();
    await p.addInitScript(() => {
      const original = HTMLCanvasElement.prototype.getContext;
      HTMLCanvasElement.prototype.getContext = function (kind, ...rest) {
        return kind === "webgl2" ? null : original.call(this, kind, ...rest);
      };
    });
    await p.goto(URL_);
    await p.waitForSelector("body[data-ready=true]");
    await p.click(".tabs button[data-view='3d']");
    const text = await p.textContent("#gl-message");
    check(await p.isVisible("#gl-message"), "the message is visible");
    check(/WebGL2/.test(text), `message: ${text}`);
    await p.close();
  });

  await step("the page stays usable at 800 px wide", async () => {
    await page.setViewportSize({ width: 800, height: 700 });
    await page.click(".tabs button[data-view=ao]");
    check(await page.isVisible("#param-step-range"), "settings visible");
    check(await page.isVisible("#download-ao"), "download visible");
    await shot(page, "08-800px.png");
    await page.setViewportSize({ width: 1280, height: 720 });
  });

  if (process.env.DOCS_SCREENSHOT) {
    await step("documentation screenshot", async () => {
      const before = await revision();
      await page.setInputFiles("#preset-input", { name: "docs.toml", mimeType: "text/plain", buffer: Buffer.from("step = 2.0\nstrength = 1.5\n") });
      await waitForRevision(before, "full");
      await page.click(".tabs button[data-view=split]");
      await page.waitForTimeout(200);
      await page.screenshot({ path: process.env.DOCS_SCREENSHOT });
    });
  }

  await step("no script errors", async () => {
    check(pageErrors.length === 0, "page errors: " + pageErrors.join(" | "));
  });
} finally {
  await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
  console.log(`${passed} passed, ${failed} failed`);
}

process.exit(failed ? 1 : 0);
