#!/usr/bin/env python3
"""Capture speed of every output format: 24 frames of CesiumMan at 512x512 per run, formats
taken in turn round after round (so a busy machine slows them alike), medians printed.

    cargo build --release && python3 tools/capture_speed.py [ROUNDS [EXTRA CAPTURE FLAGS...]]

frames/s is marrow's own figure (the frame loop, from the first frame drawn to the last one
stored, loading excluded). CPU ms/frame is the user + system time of marrow and the ffmpeg it
runs, less that of a one-frame run of the same format (loading, start-up), over the 23 frames
more.
"""
import os, re, statistics, subprocess, sys, tempfile

MARROW = os.environ.get("MARROW", os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "release", "marrow"))
MODEL = "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb"
FORMATS = ["png", "apng", "gif", "mp4", "webm"]
OUT = {"png": "frames", "apng": "clip.png", "gif": "clip.gif", "mp4": "clip.mp4", "webm": "clip.webm"}


def run(fmt, frames, extra, folder):
    out = os.path.join(folder, f"{fmt}-{frames}-" + OUT[fmt])
    args = [MARROW, "capture", MODEL, "--frames", str(frames), "--size", "512x512",
            "--format", fmt, "--out", out, *extra]
    child = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = child.communicate()
    # communicate() has reaped the child; its rusage (ffmpeg included) is in RUSAGE_CHILDREN.
    if child.returncode != 0:
        sys.exit(f"{' '.join(args)}: {stderr.strip()}")
    fps = float(re.search(r"([\d.]+) frames/s", stdout).group(1))
    return fps


def cpu():
    r = os.times()
    return r.children_user + r.children_system


def main():
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    extra = sys.argv[2:]
    fps = {f: [] for f in FORMATS}
    cost = {f: [] for f in FORMATS}
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(rounds):
            for f in FORMATS:
                before = cpu()
                run(f, 1, extra, folder)
                one = cpu() - before
                before = cpu()
                fps[f].append(run(f, 24, extra, folder))
                many = cpu() - before
                cost[f].append((many - one) / 23 * 1000)
    png = statistics.median(fps["png"])
    print(f"{'format':<6} {'frames/s':>9} {'of PNG':>7} {'CPU ms/frame':>13}   ({rounds} rounds, medians)")
    for f in FORMATS:
        m = statistics.median(fps[f])
        print(f"{f:<6} {m:>9.1f} {m / png:>6.0%} {statistics.median(cost[f]):>13.1f}")


main()
