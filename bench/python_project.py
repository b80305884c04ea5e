#!/usr/bin/env python3
"""Points per second of fishmocap.project() from Python against the C++ batch
call it wraps (RefractiveCamera::ProjectPoints, timed inside the extension),
on the same points in one run (docs/python.md, "Speed of project").

    PYTHONPATH=build/python python3 bench/python_project.py [--points N] [--repeats R] [--refraction M ...]
"""
import argparse
import os
import time

import numpy as np

import fishmocap
from fishmocap import _fishmocap

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=os.path.join(ROOT, "tests", "data", "valid-two-cameras.json"))
    parser.add_argument("--camera", default="front")
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=5, help="the best of this many calls is reported")
    parser.add_argument("--refraction", nargs="+", default=["exact", "none"], choices=["exact", "paper", "none"])
    args = parser.parse_args()

    fishmocap.set_log_level("warning")
    scene = fishmocap.Scene.load(args.scene)
    low, high = scene.water_volume
    points = np.random.default_rng(1).uniform(low, high, size=(args.points, 3))
    print(f"{args.points} points in the water, camera '{args.camera}', best of {args.repeats}")
    print(f"{'refraction':<10} {'C++ batch (points/s)':>22} {'Python project() (points/s)':>28} {'ratio':>6}")
    for refraction in args.refraction:
        cxx = _fishmocap._time_project_points(scene, args.camera, points, refraction, args.repeats)
        python = float("inf")
        for _ in range(args.repeats):
            start = time.perf_counter()
            fishmocap.project(scene, args.camera, points, refraction=refraction)
            python = min(python, time.perf_counter() - start)
        print(f"{refraction:<10} {args.points / cxx:>22.3e} {args.points / python:>28.3e} {cxx / python:>6.2f}")


if __name__ == "__main__":
    main()
