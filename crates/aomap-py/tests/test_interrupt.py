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


def test_ctrl_c_stops_one_long_bake():
    script = textwrap.dedent(
        """
        import os, signal, threading
        import numpy as np
        import aomap
        rng = np.random.default_rng(1)
        normals = rng.integers(0, 256, (192, 192, 3), dtype=np.uint8)
        normals[..., 2] = 255
        # Minutes of ray tracing; Ctrl-C comes after a fraction of a second.
        threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            aomap.bake(normals, method="raytrace", rays=4096, radius=96)
            print("finished")
        except KeyboardInterrupt:
            print("interrupted")
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600)
    assert done.stdout.split() == ["interrupted"], done.stdout + done.stderr


def test_progress_reports_stages_and_fractions():
    seen = []
    ao = aomap.bake(normal_map("waves", 96), method="horizon",
                    progress=lambda stage, done: seen.append((stage, done)))
    assert ao.shape == (96, 96)
    stages = [s for s, _ in seen]
    assert "integrate" in stages and "horizon" in stages
    fractions = [d for s, d in seen if s == "horizon" and d is not None]
    assert fractions and fractions == sorted(fractions) and 0.0 <= fractions[0] <= fractions[-1] <= 1.0
    # The same result as without a callback.
    assert np.array_equal(ao, aomap.bake(normal_map("waves", 96), method="horizon"))


def test_a_file_bake_reports_its_reading_first_and_its_writing_last(tmp_path):
    png = write_png(tmp_path / "w_normal.png", normal_map("waves", 64))
    seen = []
    aomap.bake_file(png, tmp_path / "w_ao.png", method="horizon",
                    progress=lambda stage, done: seen.append(stage))
    assert seen[0] == "read" and seen[-1] == "write", seen
    assert "horizon" in seen, seen


def test_an_exception_in_the_callback_stops_the_bake(tmp_path):
    class Stop(Exception):
        pass

    def stop(stage, done):
        if stage == "raytrace":
            raise Stop(stage)

    try:
        aomap.bake(normal_map("waves", 128), method="raytrace", rays=2048, progress=stop)
        raise AssertionError("the bake did not stop")
    except Stop as e:
        assert str(e) == "raytrace"
    png = write_png(tmp_path / "w_normal.png", normal_map("waves", 64))
    out = tmp_path / "w_ao.png"
    try:
        aomap.bake_file(png, out, method="raytrace", rays=2048, progress=stop)
        raise AssertionError("the bake did not stop")
    except Stop:
        pass
    assert not out.exists(), "nothing is written"
