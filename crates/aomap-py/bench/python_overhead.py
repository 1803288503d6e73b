"""What the Python package costs on top of the `aomap` command, measured in one run.

    python crates/aomap-py/bench/python_overhead.py [--size 2048] [--runs 5] [--aomap target/release/aomap]

Prints medians of: the import time; the whole command `aomap IN -o OUT` against
`aomap.bake_file(IN, OUT)` (the same work, same process costs except Python's start) and against
`aomap.bake(array)` on a decoded array; a bake (on one of aomap's threads) beside a pure-Python
loop in another thread, against the two one after the other (the GIL released: close to the
longer of the two; held: their sum); and the peak memory of a 4096² bake from a uint8 array.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np


def normal_map(size: int) -> np.ndarray:
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) + 0.5
    t = 2 * np.pi / size
    hx = np.zeros_like(x)
    hy = np.zeros_like(x)
    for a, fx, fy in [(size / 40, 3, 1), (size / 90, 9, 5), (size / 300, 31, 17)]:
        c = np.cos(t * (fx * x + fy * y))
        hx += a * t * fx * c
        hy += a * t * fy * c
    n = np.stack([-hx, hy, np.ones_like(hx)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.round((n * 0.5 + 0.5) * 255).astype(np.uint8)


def median_time(f, runs: int) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def in_subprocess(code: str, env: dict | None = None) -> str:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, check=True, env={**os.environ, **(env or {})}).stdout


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--size", type=int, default=2048)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--aomap", default="target/release/aomap")
    p.add_argument("--method", default="differential")
    args = p.parse_args()
    from PIL import Image

    import aomap

    imports = [float(in_subprocess("import time; t = time.perf_counter(); import aomap; "
                                   "print(time.perf_counter() - t)")) for _ in range(args.runs)]
    print(f"import aomap: {statistics.median(imports) * 1e3:.0f} ms")

    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "map_normal.png")
        Image.fromarray(normal_map(args.size), "RGB").save(src)
        out = os.path.join(tmp, "ao.png")
        flags = [f"--method={args.method}"]
        cli = median_time(lambda: subprocess.run([args.aomap, src, "-o", out, "--overwrite", "-q", *flags],
                                                 check=True), args.runs)
        py_file = median_time(lambda: aomap.bake_file(src, out, overwrite=True, method=args.method),
                              args.runs)
        array = np.asarray(Image.open(src))
        py_array = median_time(lambda: aomap.bake(array, method=args.method), args.runs)
        print(f"{args.size}² {args.method}, median of {args.runs}:")
        print(f"  aomap IN -o OUT (whole command): {cli * 1e3:8.1f} ms")
        print(f"  aomap.bake_file(IN, OUT):        {py_file * 1e3:8.1f} ms  ({py_file / cli:.2f}× the command)")
        print(f"  aomap.bake(array) (no I/O):      {py_array * 1e3:8.1f} ms  ({py_array / cli:.2f}× the command)")

    threads = in_subprocess(f"""
        import statistics, threading, time
        import numpy as np, aomap
        rng = np.random.default_rng(1)
        n = np.full((768, 768, 3), 128, np.uint8); n[..., 2] = 255
        n[..., :2] += rng.integers(0, 40, (768, 768, 2), dtype=np.uint8)
        def bake():
            aomap.bake(n, method="horizon", radius=32)
        def python_work():
            s = 0
            for i in range(3_000_000):
                s += i * i
        def both():
            t = threading.Thread(target=bake); t.start(); python_work(); t.join()
        def med(f):
            out = []
            for _ in range({args.runs}):
                t = time.perf_counter(); f(); out.append(time.perf_counter() - t)
            return statistics.median(out)
        a, b, c = med(bake), med(python_work), med(both)
        print(f"{{a * 1e3:.0f}} {{b * 1e3:.0f}} {{c * 1e3:.0f}} {{c / max(a, b):.2f}}")
    """, env={"RAYON_NUM_THREADS": "1"})
    bake_ms, py_ms, both_ms, ratio = threads.split()
    print(f"GIL: a 768² horizon bake {bake_ms} ms, a pure-Python loop {py_ms} ms, both at once in "
          f"two threads {both_ms} ms ({ratio}× the longer; the sum would mean the GIL serialised them)")

    memory = in_subprocess("""
        import numpy as np, aomap
        def peak():  # this process's high-water mark (ru_maxrss would include the parent's)
            for line in open("/proc/self/status"):
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) // 1024
        n = np.full((4096, 4096, 3), 128, np.uint8); n[..., 2] = 255
        base = peak()
        ao = aomap.bake(n)
        print(base, peak(), n.nbytes >> 20, ao.nbytes >> 20)
    """)
    base, peak, inp, out = memory.split()
    print(f"memory, 4096² differential from uint8: peak {peak} MiB with the input ({inp} MiB) "
          f"in memory before the call ({base} MiB); the result owns {out} MiB")


if __name__ == "__main__":
    main()
