#!/usr/bin/env python3
"""Where one `aomap` command spends its CPU time, by stage of the code, from `perf` samples.

    CARGO_PROFILE_RELEASE_DEBUG=line-tables-only \
        cargo build --release -p aomap-cli --target-dir target-prof
    target/release/aomap-eval sample --size 4096 --out /tmp/s4096.png
    python3 scripts/perf-breakdown.py target-prof/release/aomap \
        /tmp/s4096.png --method horizon -o /tmp/o.png --overwrite -q

Runs the command under `perf record` (2 000 samples per second on every thread), maps each
sample in the binary to its chain of inlined functions (`addr2line -i`), and counts it in the
first category below whose pattern occurs in that chain; samples in the kernel and in shared
libraries are counted by library. The line-table build is the release build with line
information added, so the code is the same as the release binary's.

Prints each category's share of the samples and its CPU time. With `DETAIL=PATH` (a part of
a source path, e.g. `DETAIL=simd/runs.rs`), also the CPU time of the samples whose inline chain
passes through that file, by the line there and the first line outside it that called it.
"""
import collections
import os
import re
import subprocess
import sys
import tempfile

RATE = 2000

# (category, substrings of the source paths and function names of a sample's inline chain);
# the first match wins, so the kernels come before the code they are inlined into.
CATEGORIES = [
    ("horizon: direct search", ["aomap/src/simd/search.rs"]),
    ("horizon: hull walk", ["aomap/src/simd/hull.rs", "aomap/src/horizon/sweep.rs"]),
    ("horizon: strip runs (reads, writes, interpolation)", ["aomap/src/simd/runs.rs"]),
    ("horizon: visibility and accumulation",
     ["aomap/src/horizon/visibility.rs", "aomap/src/simd/planes.rs", "accumulate<"]),
    ("horizon: strip layouts", ["aomap/src/horizon/layout.rs"]),
    ("horizon: driver (filling the lines, delivering the horizons, the loop)",
     ["aomap/src/horizon/driver.rs", "aomap/src/horizon/direction.rs"]),
    ("height: transforms", ["/rustfft-", "/realfft-"]),
    ("height: gradients, filter, scatter", ["aomap/src/height.rs"]),
    ("combined: blur, cavity, fuse", ["aomap/src/filter.rs", "aomap/src/combined.rs"]),
    ("differential", ["aomap/src/differential.rs"]),
    ("convention and tiling detection", ["aomap/src/detect/"]),
    ("decoding the image", ["/png-", "fdeflate::decompress", "/decompress.rs",
                            "aomap/src/packed.rs", "aomap-io/src/read"]),
    ("encoding the output", ["/compress.rs", "/miniz_oxide-", "aomap-io/src/write",
                             "aomap/src/scalar_map.rs"]),
]


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    binary, args = os.path.realpath(sys.argv[1]), sys.argv[2:]
    tmp = tempfile.mkdtemp()
    data = os.path.join(tmp, "perf.data")
    subprocess.run(["perf", "record", "-q", "-F", str(RATE), "-o", data, binary, *args],
                   check=True)
    script = subprocess.run(["perf", "script", "-i", data, "-F", "pid,ip,dso",
                             "--show-mmap-events"],
                            check=True, capture_output=True, text=True).stdout
    # A sample's address is where the binary was mapped in its process: less the mapping's
    # start, plus its file offset, plus the text segment's shift from file offsets to the
    # virtual addresses addr2line expects.
    shift = text_shift(binary)
    mapped = {}
    counts, libraries, total = collections.Counter(), collections.Counter(), 0
    for line in script.splitlines():
        if "PERF_RECORD_MMAP" in line:
            m = re.search(r"^\s*(\d+) .*\[0x([0-9a-f]+)\(0x[0-9a-f]+\) @ 0x([0-9a-f]+)[^\]]*\]: "
                          r"r-xp (\S+)", line)
            if m and os.path.realpath(m.group(4)) == binary:
                mapped[m.group(1)] = int(m.group(2), 16) - int(m.group(3), 16)
            continue
        parts = line.split()
        if len(parts) < 3:
            continue
        total += 1
        pid, ip, dso = parts[0], int(parts[1], 16), parts[-1].strip("()")
        if os.path.realpath(dso) == binary and pid in mapped:
            counts[ip - mapped[pid] + shift] += 1
        else:
            libraries[os.path.basename(dso)] += 1
    chains = inline_chains(binary, list(counts))
    cat = collections.Counter()
    for address, n in counts.items():
        functions = " ".join(chains.get(address, []))
        for category, patterns in CATEGORIES:
            if any(p in functions for p in patterns):
                cat[category] += n
                break
        else:
            cat["other code of the binary (threads, allocation, glue)"] += n
    for lib, n in libraries.items():
        cat["outside the binary: " + lib] += n
    print(f"{total} samples, {total / RATE:.2f} s of CPU time")
    for category, n in cat.most_common():
        print(f"{100 * n / total:5.1f} %  {n / RATE:6.2f} s  {category}")
    detail = os.environ.get("DETAIL")
    if detail:
        lines = collections.Counter()
        for address, n in counts.items():
            # The chain alternates function names and `file:line` locations, innermost first.
            locs = [l.split("/src/")[-1].split(" ")[0] for l in chains.get(address, [])[1::2]]
            inside = [i for i, l in enumerate(locs) if detail in l]
            if inside:
                last = inside[-1]
                caller = next((l for l in locs[last + 1:] if "/rustc/" not in l), "?")
                lines[f"{locs[last]} <- {caller}"] += n
        print(f"samples through {detail}:")
        for where, n in lines.most_common(12):
            print(f"{n / RATE:6.3f} s  {where}")


def text_shift(binary):
    out = subprocess.run(["readelf", "-lW", binary], check=True, capture_output=True,
                         text=True).stdout
    for line in out.splitlines():
        fields = line.split()
        if fields[:1] == ["LOAD"] and "E" in fields[-2:-1][0]:
            return int(fields[2], 16) - int(fields[1], 16)
    return 0


def inline_chains(binary, addresses):
    chains, current = {}, None
    for start in range(0, len(addresses), 5000):
        batch = addresses[start:start + 5000]
        out = subprocess.run(["addr2line", "-e", binary, "-i", "-f", "-C", "-a"]
                             + [hex(a) for a in batch],
                             check=True, capture_output=True, text=True).stdout
        lines = out.splitlines()
        for line in lines:
            if re.fullmatch(r"0x[0-9a-f]+", line):
                current = int(line, 16)
                chains[current] = []
            elif current is not None:
                chains[current].append(line)
    return chains


if __name__ == "__main__":
    main()
