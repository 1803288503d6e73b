#!/usr/bin/env python3
"""When one `aomap` command leaves a core idle, and what the other core does then.

    cargo build --release -p aomap-cli
    target/release/aomap-eval sample --size 4096 --out /tmp/s4096.png
    python3 scripts/perf-timeline.py target/release/aomap \
        /tmp/s4096.png --method horizon -o /tmp/o.png --overwrite -q

Runs the command under `perf record` (2 000 samples per second on every thread, with call
chains), counts each thread's samples in bins of 5 ms, and takes the bins where exactly one
thread ran as time when only one core worked. Prints that time, in all and from `FROM_MS`
(default 0) on, and the functions those samples were in: the innermost frame of the `aomap`
crates if there is one, else the innermost frame. On a noisy virtual machine a bin can also
lose a thread to the host (no samples while its virtual core is not running): the functions
tell the two apart, and a rerun moves the second kind.
"""
import collections
import os
import subprocess
import sys
import tempfile

RATE = 2000
BIN_MS = 5


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    start = float(os.environ.get("FROM_MS", "0"))
    with tempfile.TemporaryDirectory() as work:
        data = os.path.join(work, "perf.data")
        subprocess.run(["perf", "record", "-F", str(RATE), "-g", "-o", data, "--", *sys.argv[1:]],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        text = subprocess.run(["perf", "script", "-i", data, "-F", "tid,time,ip,sym"],
                              check=True, capture_output=True, text=True).stdout
    samples, cur = [], None
    for line in text.splitlines():
        if not line.strip():
            continue
        if not line.startswith("\t"):
            tid, t = line.split()[:2]
            cur = [tid, float(t.rstrip(":")), []]
            samples.append(cur)
        elif cur is not None:
            parts = line.strip().split(None, 1)
            if len(parts) > 1:
                cur[2].append(parts[1])
    if not samples:
        sys.exit("no samples")
    t0 = samples[0][1]
    bin_of = lambda t: int((t - t0) * 1000 / BIN_MS)
    threads = collections.defaultdict(set)
    for tid, t, _ in samples:
        threads[bin_of(t)].add(tid)
    alone = [s for s in samples if len(threads[bin_of(s[1])]) == 1]
    later = [s for s in alone if (s[1] - t0) * 1000 >= start]
    ms = lambda n: n * 1000 / RATE
    print(f"{ms(len(samples)):.0f} ms of samples in {(samples[-1][1] - t0) * 1000:.0f} ms; "
          f"one thread alone: {ms(len(alone)):.0f} ms, {ms(len(later)):.0f} ms of it from {start:.0f} ms on")
    where = collections.Counter()
    for _, _, stack in later:
        ours = [f for f in stack if f.startswith("aomap") and "rayon" not in f]
        where[(ours or stack or ["?"])[0][:100]] += 1
    for frame, n in where.most_common(15):
        print(f"{ms(n):7.1f} ms  {frame}")


if __name__ == "__main__":
    main()
