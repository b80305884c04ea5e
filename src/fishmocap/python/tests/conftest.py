"""Fixtures shared by the tests: the fishmocap binary (the C++ results every
test compares with), the repository's test data, and one small synthetic
dataset with its `fishmocap track` run, made once per session.

ctest sets FISHMOCAP_BINARY, FISHMOCAP_SOURCE_DIR, FISHMOCAP_TEST_WORK and
PYTHONPATH (src/fishmocap/python/CMakeLists.txt)."""
import os
import shutil
import subprocess

import pytest

BINARY = os.environ.get("FISHMOCAP_BINARY", "fishmocap")
SOURCE_DIR = os.environ.get("FISHMOCAP_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", "..", "..", ".."))
WORK = os.environ.get("FISHMOCAP_TEST_WORK", os.path.join(os.getcwd(), "python_test_work"))
TEST_DATA = os.path.join(SOURCE_DIR, "tests", "data")

# The dataset of the track tests: 16 frames of paper-dataset-1 (1920×1080; its
# first 10 frames show no fish), masks only.
DATASET_ARGS = ["--preset", "paper-dataset-1", "--frames", "16", "--no-images"]
CAMERAS = ("front", "top")


def run_cli(*args, check=True):
    """Runs the fishmocap binary; returns the CompletedProcess (text)."""
    return subprocess.run([BINARY, "-q", *map(str, args)], capture_output=True, text=True, check=check)


@pytest.fixture(scope="session")
def work():
    os.makedirs(WORK, exist_ok=True)
    return WORK


@pytest.fixture(scope="session")
def dataset(work):
    folder = os.path.join(work, "dataset")
    shutil.rmtree(folder, ignore_errors=True)
    run_cli("synth", *DATASET_ARGS, "-o", folder)
    return folder


def track_cli_args(dataset):
    args = ["--scene", os.path.join(dataset, "scene.json"), "--model", os.path.join(dataset, "model.glb")]
    for camera in CAMERAS:
        args += ["--masks", "{}={}".format(camera, os.path.join(dataset, "masks", camera))]
    return args + ["--no-init-cache"]


@pytest.fixture(scope="session")
def cli_track(dataset, work):
    """The result folder of `fishmocap track` on the dataset."""
    folder = os.path.join(work, "track_cli")
    shutil.rmtree(folder, ignore_errors=True)
    run_cli("track", *track_cli_args(dataset), "-o", folder)
    return folder
