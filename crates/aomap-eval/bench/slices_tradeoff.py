"""What fewer slices would cost in agreement with the baked AO, and what they would save in time.

    pip install numpy pillow
    cargo build --release -p aomap-cli -p aomap-eval
    python3 crates/aomap-eval/bench/slices_tradeoff.py ../shared/testdata/materials [SLICES...]

For every slice count (default 16, 12, 8): each material's normal map through the `aomap`
command (`--method horizon` and `--method combined`, `--height none`, the convention of the
set's index, 16-bit PNG out), scored as `aomap-eval real` scores it (Pearson r against the
baked AO, read as luminance in [0, 1]); the horizon AO of a field of isolated pins (3 texels
wide, 16 tall, given as the height) against the same with 64 slices, where the sparse slices of
few directions draw each pin's shadow as a star of rays (the largest and the mean absolute
difference); then the whole command on a synthetic 4096² map (`aomap-eval sample`), the three
methods interleaved, five runs, medians. Prints one Markdown row per slice count. The defaults
are 16 slices; this measures a trade-off, it changes none.
"""
import glob
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
AOMAP = os.path.join(ROOT, "target", "release", "aomap")
EVAL = os.path.join(ROOT, "target", "release", "aomap-eval")
RUNS = 5


def grey(path):
    img = Image.open(path)
    if img.mode in ("I;16", "I;16B", "I"):
        return np.asarray(img, dtype=np.float64) / 65535.0
    rgb = np.asarray(img.convert("RGB"), dtype=np.float64) / 255.0
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def materials(folder):
    rows = []
    with open(os.path.join(folder, "index.tsv")) as f:
        header = f.readline().rstrip("\n").split("\t")
        for line in f:
            rec = dict(zip(header, line.rstrip("\n").split("\t")))
            d = os.path.join(folder, rec["name"])
            normal = glob.glob(os.path.join(d, "normal.*"))[0]
            ao = glob.glob(os.path.join(d, "ao.*"))[0]
            conv = "directx" if rec["convention"].lower().startswith("directx") else "opengl"
            rows.append((rec["name"], normal, ao, conv))
    return rows


def score(mats, method, slices, work):
    rs = []
    for name, normal, ao, conv in mats:
        out = os.path.join(work, f"{name}_{method}_{slices}.png")
        subprocess.run(
            [AOMAP, normal, "-o", out, "--overwrite", "-q", "--method", method, "--height", "none",
             "--convention", conv, "--directions", str(slices), "--bits", "16"],
            check=True)
        a, b = grey(out).ravel(), grey(ao).ravel()
        rs.append(float(np.corrcoef(a, b)[0, 1]))
    return statistics.mean(rs)


def pins(work):
    """A 256² field of five pins and a thin wall, its height as 16-bit PNG (1 = 16 texels) and
    its normals by central differences (OpenGL): paths of the two files."""
    n = 256
    yy, xx = np.mgrid[0:n, 0:n]
    h = np.zeros((n, n))
    for y, x in [(64, 64), (64, 192), (192, 64), (192, 192), (128, 128)]:
        h = np.maximum(h, np.clip(1.5 - np.hypot(yy - y, xx - x), 0, 1))
    h[100:156, 40] = 1.0
    hp, np_ = os.path.join(work, "pins_h.png"), os.path.join(work, "pins_n.png")
    Image.fromarray((h * 65535).astype(np.uint16)).save(hp)
    gy, gx = np.gradient(h * 16)
    nn = np.dstack([-gx, gy, np.ones_like(h)])
    nn /= np.linalg.norm(nn, axis=2, keepdims=True)
    Image.fromarray(((nn * 0.5 + 0.5) * 255).round().astype(np.uint8)).save(np_)
    return hp, np_


def pins_ao(paths, slices, work):
    hp, np_ = paths
    out = os.path.join(work, f"pins_ao_{slices}.png")
    subprocess.run(
        [AOMAP, np_, "-o", out, "--overwrite", "-q", "--method", "horizon", "--height", hp,
         "--height-depth", "16", "--convention", "opengl", "--directions", str(slices), "--bits", "16"],
        check=True)
    return grey(out)


def wall(args):
    t = time.perf_counter()
    subprocess.run(args, check=True)
    return time.perf_counter() - t


def main():
    folder = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "..", "shared", "testdata", "materials")
    counts = [int(s) for s in sys.argv[2:]] or [16, 12, 8]
    mats = materials(folder)
    with tempfile.TemporaryDirectory() as work:
        sample = os.path.join(work, "s4096.png")
        subprocess.run([EVAL, "sample", "--size", "4096", "--out", sample], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        field = pins(work)
        reference = pins_ao(field, 64, work)
        print("| slices | mean r, horizon | mean r, combined | pins: max, mean abs. difference to 64 slices "
              "| 4096² differential | horizon | ÷ | combined | ÷ |")
        print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        for n in counts:
            rh, rc = score(mats, "horizon", n, work), score(mats, "combined", n, work)
            err = np.abs(pins_ao(field, n, work) - reference)
            times = {m: [] for m in ("differential", "horizon", "combined")}
            out = os.path.join(work, "o.png")
            for _ in range(RUNS):
                for m in times:
                    times[m].append(wall([AOMAP, sample, "-o", out, "--overwrite", "-q", "--method", m,
                                          "--directions", str(n)]))
            d, h, c = (statistics.median(times[m]) for m in ("differential", "horizon", "combined"))
            print(f"| {n} | {rh:.3f} | {rc:.3f} | {err.max():.3f}, {err.mean():.4f} | {d:.2f} s | {h:.2f} s "
                  f"| {h / d:.2f} | {c:.2f} s | {c / d:.2f} |")


if __name__ == "__main__":
    main()
