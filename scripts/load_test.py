#!/usr/bin/env python3
"""Bounded load test of `aomap serve` on loopback (Python 3 standard library only).

Starts `aomap serve --port 0` (the binary in $AOMAP, else target/release/aomap under
$CARGO_TARGET_DIR or ./target), uploads a few generated normal maps, then runs N concurrent
clients for S seconds, each sending a random mix of previews (`/ao?proxy=`), full-size AO
(`/ao`) and downloads (`/download?format=`). Every status and latency is recorded and the
server's memory is sampled from /proc. Then a table of malformed requests is sent and each
answer is checked against the status docs/serve.md documents, and finally `GET /` must still
serve the page.

Exits 1 when an answer is a 5xx other than 503, a connection fails, a malformed request gets
another status than the documented one, or the page is not served afterwards.

    python3 scripts/load_test.py                         # 64 clients, 30 s, three 1K maps
    python3 scripts/load_test.py --seconds 3 --clients 8 # a short smoke run
    python3 scripts/load_test.py --markdown              # also print the tables for the docs
"""

import argparse
import http.client
import json
import os
import random
import re
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib
from concurrent.futures import ThreadPoolExecutor
from math import cos, sin, sqrt


def png_rgb8(width, height, pixel):
    """An 8-bit RGB PNG whose texel (x, y) is pixel(x, y) -> (r, g, b)."""
    rows = bytearray()
    for y in range(height):
        rows.append(0)
        for x in range(width):
            rows.extend(pixel(x, y))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(bytes(rows), 6))
        + chunk(b"IEND", b"")
    )


def normal_map(size, seed):
    """A bumpy tangent-space normal map of size x size texels, different for each seed."""
    fx, fy = 0.05 + 0.013 * seed, 0.04 + 0.017 * seed

    def pixel(x, y):
        nx = 0.5 * sin(x * fx + seed) * cos(y * 0.011)
        ny = 0.45 * cos(y * fy - seed) * sin(x * 0.007 + 1.0)
        nz = sqrt(max(0.0, 1.0 - nx * nx - ny * ny))
        return bytes(max(0, min(255, round((c + 1.0) * 127.5))) for c in (nx, ny, nz))

    return png_rgb8(size, size, pixel)


def find_binary():
    if os.environ.get("AOMAP"):
        return os.environ["AOMAP"]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
    return os.path.join(target, "release", "aomap")


class Server:
    """`aomap serve --port 0` in a child process."""

    def __init__(self, binary, jobs, max_memory):
        command = [binary, "serve", "--port", "0"]
        if jobs:
            command += ["--jobs", str(jobs)]
        if max_memory:
            command += ["--max-memory", str(max_memory)]
        self.proc = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        line = self.proc.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        if not match:
            self.proc.kill()
            sys.exit(f"the server did not print its address: {line!r}")
        self.port = int(match.group(1))
        self.origin = f"http://127.0.0.1:{self.port}"
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self):
        for _ in self.proc.stdout:
            pass

    def memory(self):
        """(VmRSS, VmHWM) in bytes, from /proc (None where it cannot be read)."""
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                text = f.read()
        except OSError:
            return None, None
        values = {}
        for key in ("VmRSS", "VmHWM"):
            m = re.search(rf"^{key}:\s+(\d+) kB", text, re.M)
            values[key] = int(m.group(1)) * 1024 if m else None
        return values["VmRSS"], values["VmHWM"]

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def request(conn, origin, method, path, body=None, headers=None):
    """Sends one request on `conn`; returns (status, headers, body bytes)."""
    h = {"Origin": origin}
    if body is not None and "Content-Type" not in (headers or {}):
        h["Content-Type"] = "application/json"
    h.update(headers or {})
    conn.request(method, path, body=body, headers=h)
    r = conn.getresponse()
    data = r.read()
    return r.status, r.headers, data


def random_settings(rng):
    """Settings for one request: a few values each, so some full-size requests hit the cache
    of the latest full-resolution AO and most do not."""
    if rng.random() < 0.6:
        return {
            "method": "differential",
            "step": rng.choice([0.5, 1.0, 2.0, 3.0]),
            "strength": rng.choice([0.5, 1.0, 1.5]),
        }
    return {
        "method": "horizon",
        "radius": rng.choice([8.0, 16.0]),
        "directions": rng.choice([4, 8]),
    }


def client(worker, port, origin, ids, deadline, results, lock):
    rng = random.Random(worker)
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=180)
    while time.monotonic() < deadline:
        image = rng.choice(ids)
        body = json.dumps(random_settings(rng))
        roll = rng.random()
        if roll < 0.6:
            kind = "preview"
            path = f"/api/images/{image}/ao?proxy={rng.choice([256, 512])}"
        elif roll < 0.8:
            kind = "full AO"
            path = f"/api/images/{image}/ao"
        else:
            kind = "download"
            path = f"/api/images/{image}/download?format={rng.choice(['png', 'exr', 'tif'])}"
        start = time.monotonic()
        try:
            status, _, _ = request(conn, origin, "POST", path, body)
        except (OSError, http.client.HTTPException) as e:
            status = f"connection error: {type(e).__name__}"
            conn.close()
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=180)
        elapsed = time.monotonic() - start
        with lock:
            results.append((kind, status, elapsed))
    conn.close()


def percentile(values, p):
    if not values:
        return float("nan")
    values = sorted(values)
    k = min(len(values) - 1, max(0, round(p / 100.0 * (len(values) - 1))))
    return values[k]


def raw_exchange(port, data, timeout=10.0):
    """Sends raw bytes on a new connection; returns the status code of the answer (None when the
    server closed the connection without one) and the answer's body. A request with
    `Expect: 100-continue` sends its body only once the server has asked for it (as curl does
    for large bodies), so that an early refusal is seen rather than lost to the reset a close
    with unread data causes."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        head, _, body = data.partition(b"\r\n\r\n")
        if b"\r\nExpect: 100-continue" in head:
            s.sendall(head + b"\r\n\r\n")
            first = s.recv(65536)
            if first.startswith(b"HTTP/1.1 100"):
                s.sendall(body)
                data = b""
                first = first.split(b"\r\n\r\n", 1)[1]
            chunks = [first]
        else:
            s.sendall(data)
            chunks = []
        try:
            while True:
                b = s.recv(65536)
                if not b:
                    break
                chunks.append(b)
        except (ConnectionResetError, socket.timeout):
            pass
    text = b"".join(chunks)
    m = re.match(rb"HTTP/1\.1 (\d{3})", text)
    body = text.split(b"\r\n\r\n", 1)[1] if b"\r\n\r\n" in text else b""
    return (int(m.group(1)) if m else None), body


def malformed_table(server, image_id, png):
    """(what was sent, expected statuses, the request) for each malformed or hostile request."""
    port, origin = server.port, server.origin
    host = f"127.0.0.1:{port}"
    half = png[: len(png) // 2]
    boundary = "aomapload"
    truncated_form = (
        f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; "
        f"filename=\"a.png\"\r\nContent-Type: image/png\r\n\r\n"
    ).encode() + half
    bad_name_form = (
        f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\""
    ).encode() + b"\xff\xfe\xc3(.png\"\r\nContent-Type: image/png\r\n\r\n" + png + (
        f"\r\n--{boundary}--\r\n"
    ).encode()

    def http_req(method, path, body=b"", headers=None, extra=b""):
        h = {"Host": host, "Origin": origin, "Connection": "close"}
        h.update(headers or {})
        if body is not None:
            h.setdefault("Content-Length", str(len(body)))
        head = f"{method} {path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items())
        return head.encode() + extra + b"\r\n" + (body or b"")

    img = f"/api/images/{image_id}"
    deep = b"[" * 100000 + b"]" * 100000
    return [
        ("multipart upload cut off in the middle of the file", {400},
         http_req("POST", "/api/images", truncated_form,
                  {"Content-Type": f"multipart/form-data; boundary={boundary}"})),
        ("multipart upload without a boundary", {400},
         http_req("POST", "/api/images", png, {"Content-Type": "multipart/form-data"})),
        ("multipart upload with no file field", {400},
         http_req("POST", "/api/images",
                  f"--{boundary}\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\n1\r\n--{boundary}--\r\n".encode(),
                  {"Content-Type": f"multipart/form-data; boundary={boundary}"})),
        ("upload of text declared as text/plain", {415},
         http_req("POST", "/api/images?name=a.png", b"hello, not an image",
                  {"Content-Type": "text/plain"})),
        ("upload of half a PNG", {422},
         http_req("POST", "/api/images?name=a.png", half)),
        ("empty upload", {400},
         http_req("POST", "/api/images?name=a.png", b"")),
        ("settings sent as a form (step=2)", {400},
         http_req("POST", f"{img}/ao?proxy=64", b"step=2",
                  {"Content-Type": "application/x-www-form-urlencoded"})),
        ("settings that are a JSON array", {400},
         http_req("POST", f"{img}/ao?proxy=64", b"[1, 2]")),
        ("a JSON preset sent to the TOML import", {422},
         http_req("POST", "/api/presets/import", b"{\"step\": 2}")),
        ("a preset that is not UTF-8", {422},
         http_req("POST", "/api/presets/import", b"step = \xff\xfe")),
        ("2 MiB of JSON settings", {413},
         http_req("POST", f"{img}/ao?proxy=64",
                  b"{\"pad\": \"" + b"x" * (2 << 20) + b"\"}", {"Expect": "100-continue"})),
        ("an upload over the limit (Content-Length: 300 MiB)", {413},
         http_req("POST", "/api/images?name=big.png", b"",
                  {"Content-Length": str(300 << 20), "Expect": "100-continue"})),
        ("JSON nested 100 000 deep (200 KB)", {400},
         http_req("POST", "/api/presets/export", deep)),
        ("JSON nested 1 000 deep", {400},
         http_req("POST", "/api/presets/export", b"[" * 1000 + b"]" * 1000)),
        ("unknown method in the settings", {422},
         http_req("POST", f"{img}/ao?proxy=64", b"{\"method\": \"voodoo\"}")),
        ("a setting out of range (step 0)", {422},
         http_req("POST", f"{img}/ao?proxy=64", b"{\"step\": 0}")),
        ("an unknown settings field", {422},
         http_req("POST", f"{img}/ao?proxy=64", b"{\"strenght\": 1}")),
        ("a bad query (proxy=abc)", {400},
         http_req("POST", f"{img}/ao?proxy=abc", b"{}")),
        ("an unknown download format", {422},
         http_req("POST", f"{img}/download?format=gif", b"{}")),
        ("a name that is not UTF-8 (?name=%FF%FE.png)", {201},
         http_req("POST", "/api/images?name=%FF%FE.png", png)),
        ("a multipart file name that is not UTF-8", {201},
         http_req("POST", "/api/images", bad_name_form,
                  {"Content-Type": f"multipart/form-data; boundary={boundary}"})),
        ("raw UTF-8 bytes in the request line (?name=ÿ.png unescaped)", {201},
         http_req("POST", "/api/images?name=\xff.png", png)),
        ("a control character in the request line", {400},
         http_req("GET", "/api/info?a\x01b", None)),
        ("a path-traversal name (?name=../../etc/passwd)", {201},
         http_req("POST", "/api/images?name=..%2F..%2Fetc%2Fpasswd", png)),
        ("a path-traversal asset (/assets/..%2F..%2Fetc%2Fpasswd)", {404},
         http_req("GET", "/assets/..%2F..%2Fetc%2Fpasswd", None)),
        ("a path-traversal URL (/../../etc/passwd)", {404},
         http_req("GET", "/../../etc/passwd", None)),
        ("an unknown image id", {404},
         http_req("GET", "/api/images/0123456789abcdef", None)),
        ("AO of an unknown image id", {404},
         http_req("POST", "/api/images/does-not-exist/ao", b"{}")),
        ("deleting an unknown image id", {404},
         http_req("DELETE", "/api/images/does-not-exist", None)),
        ("a 40-character id of quotes and slashes", {404},
         http_req("GET", "/api/images/%22%2F%5C" + "x" * 37, None)),
        ("an unknown endpoint", {404},
         http_req("GET", "/api/nothing", None)),
        ("a method the endpoint does not take (PUT /api/images)", {405},
         http_req("PUT", "/api/images", b"")),
        ("a change from another web page (Origin: http://evil.example)", {403},
         http_req("POST", "/api/presets/export", b"{}", {"Origin": "http://evil.example"})),
        ("another host name (DNS rebinding)", {403},
         http_req("GET", "/api/info", None, {"Host": f"evil.example:{port}"})),
        ("100 KiB of request headers", {431},
         http_req("GET", "/api/info", None, {"Cookie": "a" * (100 << 10)})),
        ("200 header fields", {431},
         http_req("GET", "/api/info", None, {f"X-Pad-{i}": "1" for i in range(200)})),
        ("a request line that is not HTTP", {400},
         b"HELLO\r\n\r\n"),
    ]


def run(args):
    binary = find_binary()
    if not os.path.exists(binary):
        sys.exit(f"{binary} does not exist: build it with `cargo build --release -p aomap-cli` "
                 "or name it in AOMAP=")
    maps = [normal_map(args.size, seed) for seed in range(args.maps)]
    server = Server(binary, args.jobs, args.max_memory)
    failures = []
    try:
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
        ids = []
        for n, png in enumerate(maps):
            status, _, data = request(conn, server.origin, "POST",
                                      f"/api/images?name=load_{n}_normal.png", png,
                                      {"Content-Type": "image/png"})
            if status != 201:
                sys.exit(f"upload {n} failed: {status} {data[:200]!r}")
            ids.append(json.loads(data)["id"])
        status, _, data = request(conn, server.origin, "GET", "/api/info")
        limits = json.loads(data)["limits"]
        conn.close()
        rss_idle, _ = server.memory()

        results, lock = [], threading.Lock()
        peak = [0]
        sampling = threading.Event()

        def sample():
            while not sampling.is_set():
                rss, _ = server.memory()
                if rss:
                    peak[0] = max(peak[0], rss)
                time.sleep(0.1)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        start = time.monotonic()
        deadline = start + args.seconds
        with ThreadPoolExecutor(max_workers=args.clients) as pool:
            for w in range(args.clients):
                pool.submit(client, w, server.port, server.origin, ids, deadline, results, lock)
        elapsed = time.monotonic() - start
        sampling.set()
        sampler.join()
        _, hwm = server.memory()

        by_kind = {}
        statuses = {}
        for kind, status, latency in results:
            by_kind.setdefault(kind, []).append((status, latency))
            statuses[status] = statuses.get(status, 0) + 1
            if not isinstance(status, int) or (status >= 500 and status != 503):
                failures.append(f"{kind}: {status}")
        summary = {
            "clients": args.clients,
            "seconds": round(elapsed, 1),
            "map_size": args.size,
            "maps": args.maps,
            "limits": limits,
            "requests": len(results),
            "requests_per_second": round(len(results) / elapsed, 1),
            "statuses": {str(k): v for k, v in sorted(statuses.items(), key=str)},
            "kinds": {},
            "rss_idle_mib": round((rss_idle or 0) / 2**20, 1),
            "rss_peak_sampled_mib": round(peak[0] / 2**20, 1),
            "vm_hwm_mib": round((hwm or 0) / 2**20, 1),
        }
        for kind, rows in sorted(by_kind.items()):
            ok = [lat for s, lat in rows if s == 200]
            every = [lat for _, lat in rows]
            counts = {}
            for s, _ in rows:
                counts[str(s)] = counts.get(str(s), 0) + 1
            summary["kinds"][kind] = {
                "requests": len(rows),
                "statuses": counts,
                "p50_ms_200": round(percentile(ok, 50) * 1000, 1),
                "p99_ms_200": round(percentile(ok, 99) * 1000, 1),
                "p50_ms_all": round(percentile(every, 50) * 1000, 1),
                "p99_ms_all": round(percentile(every, 99) * 1000, 1),
            }

        if args.flood:
            # Uploads beyond the image memory: the least recently used images are dropped and
            # the memory stays bounded.
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
            flood_statuses = {}
            flood_start = time.monotonic()
            for n in range(args.flood):
                status, _, _ = request(conn, server.origin, "POST",
                                       f"/api/images?name=flood_{n}_normal.png", maps[0],
                                       {"Content-Type": "image/png"})
                flood_statuses[str(status)] = flood_statuses.get(str(status), 0) + 1
                if status != 201:
                    failures.append(f"flood upload {n}: {status}")
            flood_seconds = time.monotonic() - flood_start
            _, _, data = request(conn, server.origin, "GET", "/api/images")
            listing = json.loads(data)
            conn.close()
            rss, hwm_after = server.memory()
            summary["flood"] = {
                "uploads": args.flood,
                "seconds": round(flood_seconds, 1),
                "statuses": flood_statuses,
                "images_kept": len(listing["images"]),
                "memory_used_mib": round(listing["memory"]["used"] / 2**20, 1),
                "memory_capacity_mib": round(listing["memory"]["capacity"] / 2**20, 1),
                "rss_after_mib": round((rss or 0) / 2**20, 1),
                "vm_hwm_after_mib": round((hwm_after or 0) / 2**20, 1),
            }

        # A fresh image for the table (the flood may have dropped the first ones).
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
        status, _, data = request(conn, server.origin, "POST", "/api/images?name=table.png",
                                  maps[0], {"Content-Type": "image/png"})
        conn.close()
        if status != 201:
            failures.append(f"upload for the malformed-request table: {status}")
        table_id = json.loads(data).get("id", "none") if status == 201 else "none"
        table = []
        for what, expected, raw in malformed_table(server, table_id, maps[0]):
            try:
                status, body = raw_exchange(server.port, raw)
            except OSError as e:
                status, body = None, str(e).encode()
            try:
                answer = json.loads(body)
                sentence = answer.get("error") or (
                    f"(created; shown as {answer['name']!r})" if "name" in answer else "")
            except (ValueError, KeyError, TypeError, AttributeError):
                sentence = ""
            ok = status in expected
            if not ok:
                failures.append(f"malformed: {what}: {status} (expected {sorted(expected)})")
            table.append({"request": what, "status": status, "expected": sorted(expected),
                          "error": sentence, "ok": ok})
        summary["malformed"] = table

        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
        conn.request("GET", "/")
        r = conn.getresponse()
        page = r.read()
        summary["page_after"] = r.status
        if r.status != 200 or b"<html" not in page.lower():
            failures.append(f"GET / after the test: {r.status}")
        conn.close()
    finally:
        server.stop()

    summary["failures"] = failures
    print(json.dumps(summary, indent=2))
    if args.markdown:
        print_markdown(summary)
    return 1 if failures else 0


def print_markdown(s):
    print()
    print(f"{s['requests']} requests in {s['seconds']} s from {s['clients']} clients: "
          f"**{s['requests_per_second']} requests/s**; statuses "
          + ", ".join(f"`{k}` × {v}" for k, v in s["statuses"].items())
          + f"; server memory {s['rss_idle_mib']} MiB idle, peak {s['vm_hwm_mib']} MiB (VmHWM).")
    print()
    print("| request | answered | statuses | p50 (200) | p99 (200) | p50 (all) | p99 (all) |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: |")
    for kind, k in s["kinds"].items():
        counts = ", ".join(f"{c} × {n}" for c, n in sorted(k["statuses"].items()))
        print(f"| {kind} | {k['requests']} | {counts} | {k['p50_ms_200']} ms | "
              f"{k['p99_ms_200']} ms | {k['p50_ms_all']} ms | {k['p99_ms_all']} ms |")
    if "flood" in s:
        f = s["flood"]
        print()
        print(f"Then {f['uploads']} more uploads of a {s['map_size']}² map in {f['seconds']} s "
              f"(statuses {f['statuses']}): {f['images_kept']} images kept, counted for "
              f"{f['memory_used_mib']} MiB of {f['memory_capacity_mib']} MiB; server RSS "
              f"{f['rss_after_mib']} MiB, peak {f['vm_hwm_after_mib']} MiB.")
    print()
    print("| request | status | error |")
    print("| --- | ---: | --- |")
    for row in s["malformed"]:
        status = row["status"] if row["status"] is not None else "closed"
        error = row["error"].replace("|", "\\|") if row["error"] else "(no body)"
        print(f"| {row['request']} | {status} | {error} |")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--clients", type=int, default=64)
    p.add_argument("--maps", type=int, default=3, help="normal maps uploaded (default 3)")
    p.add_argument("--size", type=int, default=1024, help="their side in texels (default 1024)")
    p.add_argument("--jobs", type=int, default=0,
                   help="the server's computation slots (default: its own, the core count)")
    p.add_argument("--max-memory", type=int, default=0,
                   help="the server's image memory in MiB (default: its own, 2048)")
    p.add_argument("--flood", type=int, default=0,
                   help="after the load, upload map 0 this many more times (default 0)")
    p.add_argument("--markdown", action="store_true", help="also print the tables for the docs")
    sys.exit(run(p.parse_args()))


if __name__ == "__main__":
    main()
