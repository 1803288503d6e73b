"""Ctrl-C stops a batch before its next file, and the GIL is free while aomap computes."""

import subprocess
import sys
import textwrap
import threading

import numpy as np

import aomap
from conftest import normal_map, write_png


def test_ctrl_c_stops_a_batch_at_the_next_file(tmp_path):
    for i in range(24):
        write_png(tmp_path / f"m{i:02}_normal.png", normal_map("waves", 128))
    script = textwrap.dedent(
        f"""
        import glob, os, signal, threading, time
        import aomap
        inputs = sorted(glob.glob({str(tmp_path)!r} + "/*_normal.png"))
        out = {str(tmp_path / "out")!r}
        # Ctrl-C shortly after the batch starts: each file takes far longer than this.
        threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            aomap.bake_files(inputs, out, method="raytrace", rays=256, radius=64)
            print("finished")
        except KeyboardInterrupt:
            print("interrupted", len(os.listdir(out)))
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600, env={"RAYON_NUM_THREADS": "1", **__import__("os").environ})
    words = done.stdout.split()
    assert words[:1] == ["interrupted"], done.stdout + done.stderr
    assert int(words[1]) < 24


def test_python_threads_run_while_aomap_computes():
    """With a huge switch interval the interpreter never takes the GIL from a thread: another
    thread runs only when the one holding it lets go. The main thread counts while the bake
    runs; had the bake kept the GIL, it could not count once before the bake finished."""
    normals = normal_map("waves", 256)
    started = threading.Event()
    finished = threading.Event()

    def work():
        started.set()
        aomap.bake(normals, method="raytrace", rays=64, radius=32)
        finished.set()

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        worker = threading.Thread(target=work)
        worker.start()
        started.wait()
        ticks = 0
        while not finished.wait(0.001):  # waiting lets go of the GIL too
            ticks += 1
        worker.join()
    finally:
        sys.setswitchinterval(interval)
    print(f"main-thread turns during one bake: {ticks}")
    assert ticks > 0
