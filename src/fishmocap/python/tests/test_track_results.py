"""track() against the `fishmocap track` run on the same dataset and against
its ground truth; read_result() against the files parsed with csv and json."""
import csv
import json
import os
import re

import numpy as np
import pandas as pd
import pytest

import fishmocap
from conftest import CAMERAS, run_cli


@pytest.fixture(scope="session")
def python_track(dataset, work):
    calls = []
    result = fishmocap.track(
        fishmocap.Scene.load(os.path.join(dataset, "scene.json")), os.path.join(dataset, "model.glb"),
        {camera: os.path.join(dataset, "masks", camera) for camera in CAMERAS},
        output=os.path.join(work, "track_python"), init_cache=False, quiet=True,
        progress=lambda *call: calls.append(call))
    return result, calls


def read_rows(path):
    with open(path) as file:
        return list(csv.DictReader(file))


def test_track_writes_what_the_cli_writes(python_track, cli_track):
    result, _ = python_track
    for name in ("params.csv", "joints.csv", "views.csv"):
        assert_same_rows(result.folder, cli_track, name)
    with open(os.path.join(cli_track, "summary.json")) as file:
        cli_summary = json.load(file)
    for key in ("frames", "frames_per_status", "tracks"):
        assert result.summary[key] == cli_summary[key]
    ignore = {"scene"}
    assert {k: v for k, v in result.summary["settings"].items() if k not in ignore} == \
        {k: v for k, v in cli_summary["settings"].items() if k not in ignore}


def test_track_follows_the_ground_truth(python_track, dataset):
    result, _ = python_track
    truth = fishmocap.read_result(os.path.join(dataset, "gt"))
    merged = result.joints.merge(truth.joints, on=["frame", "fish", "joint"], suffixes=("", "_gt"))
    assert len(merged) == len(truth.joints) > 0  # every ground-truth joint was tracked
    error_mm = np.linalg.norm(merged[["x_mm", "y_mm", "z_mm"]].to_numpy() -
                              merged[["x_mm_gt", "y_mm_gt", "z_mm_gt"]].to_numpy(), axis=1)
    assert error_mm.mean() < 0.3 and error_mm.max() < 1.0, error_mm  # measured: 0.034 and 0.13 mm


def test_track_reports_progress(python_track, dataset):
    _, calls = python_track
    frames = [call for call in calls if call[0] == "frames"]
    assert frames and frames == [("frames", n, len(frames)) for n in range(1, len(frames) + 1)]
    assert len(frames) == len(os.listdir(os.path.join(dataset, "masks", "front")))


def test_track_rejects_an_unknown_option(dataset, work):
    with pytest.raises(fishmocap.Error, match="track: unknown option 'no_such_option'"):
        fishmocap.track(os.path.join(dataset, "scene.json"), os.path.join(dataset, "model.glb"),
                        {"front": os.path.join(dataset, "masks", "front")}, os.path.join(work, "never"),
                        no_such_option=1)


def test_track_defaults_are_those_of_the_cli():
    help_lines = run_cli("track", "--help").stdout.splitlines()
    defaults = fishmocap.track_defaults()
    for flag, key in (("--loss", "loss"),
                      ("--bend-params", "bend_params"), ("--bend-prior", "bend_prior"),
                      ("--init-candidates", "init_candidates"), ("--init-step", "init_step"),
                      ("--loss-scale", "loss_scale"), ("--threads", "threads")):
        line = next(line for line in help_lines if line.strip().startswith(flag + " "))
        value = defaults[key]
        # "--bend-prior FLOAT:>= 0=90  Bend prior ...", "--loss-scale FLOAT:> 0=0.25 Scale ..."
        shown = re.match(r"\s*--[\w-]+ \S+(?: \d+)?=(\S+)", line).group(1)
        assert shown == ("{:g}".format(value) if isinstance(value, float) else str(value)), line


def test_read_result_matches_the_files(cli_track):
    result = fishmocap.read_result(cli_track)
    params = read_rows(os.path.join(cli_track, "params.csv"))
    assert len(result.params) == len(params)
    for column in params[0]:
        if column == "status":
            assert list(result.params["status"]) == [row["status"] for row in params]
            continue
        name = column + "_mm" if column in ("x", "y", "z") else column + "_deg" if column.startswith("bend_") \
            else column
        factor = 1000.0 if column in ("x", "y", "z") else 1.0
        expected = np.array([float(row[column]) if row[column] != "" else np.nan for row in params]) * factor
        np.testing.assert_allclose(result.params[name].to_numpy(dtype=float), expected, rtol=1e-15, atol=0)
    assert isinstance(result.params["status"].dtype, pd.CategoricalDtype)
    assert "ok" in result.params["status"].cat.categories and "lost" in result.params["status"].cat.categories

    joints = read_rows(os.path.join(cli_track, "joints.csv"))
    assert list(result.joints["joint"]) == [row["joint"] for row in joints]
    for axis in "xyz":
        np.testing.assert_allclose(result.joints[axis + "_mm"], [float(row[axis]) * 1000 for row in joints],
                                   rtol=1e-15, atol=0)
    with open(os.path.join(cli_track, "summary.json")) as file:
        assert result.summary == json.load(file)
    assert list(result.views["camera"]) == [row["camera"] for row in read_rows(os.path.join(cli_track, "views.csv"))]


def test_an_exception_in_progress_ends_the_run(dataset, work):
    class Stop(Exception):
        pass

    def stop_at_five(stage, done, total):
        if done == 5:
            raise Stop(stage)

    with pytest.raises(Stop, match="frames"):
        fishmocap.track(os.path.join(dataset, "scene.json"), os.path.join(dataset, "model.glb"),
                        {camera: os.path.join(dataset, "masks", camera) for camera in CAMERAS},
                        os.path.join(work, "track_stopped"), init_cache=False, quiet=True, progress=stop_at_five)


def assert_same_rows(ours_folder, theirs_folder, name):
    ours, theirs = read_rows(os.path.join(ours_folder, name)), read_rows(os.path.join(theirs_folder, name))
    assert len(ours) == len(theirs) > 0 and list(ours[0]) == list(theirs[0])
    for a, b in zip(ours, theirs):
        for column in a:
            try:
                np.testing.assert_allclose(float(a[column] or "nan"), float(b[column] or "nan"), rtol=1e-6, atol=1e-9,
                                           err_msg="{} {}".format(name, column))
            except ValueError:
                assert a[column] == b[column], (name, column)


def test_options_mean_what_the_flags_mean(dataset, work):
    from conftest import track_cli_args
    options = dict(refraction="none", bend_params="full", bend_prior=45, frames=(11, 16), smooth=True, loss="huber",
                   loss_scale=0.5, size_uncertainty=0.02, init_step=4, optional_groups="fins", threads=2)
    flags = ["--refraction", "none", "--bend-params", "full", "--bend-prior", "45", "--frames", "11:16", "--smooth",
             "--loss", "huber", "--loss-scale", "0.5", "--size-uncertainty", "0.02", "--init-step", "4",
             "--optional-groups", "fins", "--threads", "2"]
    cli_folder, python_folder = os.path.join(work, "options_cli"), os.path.join(work, "options_python")
    run_cli("track", *track_cli_args(dataset), *flags, "-o", cli_folder)
    result = fishmocap.track(os.path.join(dataset, "scene.json"), os.path.join(dataset, "model.glb"),
                             {camera: os.path.join(dataset, "masks", camera) for camera in CAMERAS}, python_folder,
                             init_cache=False, quiet=True, **options)
    with open(os.path.join(cli_folder, "summary.json")) as file:
        cli_settings = json.load(file)["settings"]
    assert result.summary["settings"] == cli_settings
    assert cli_settings["refraction"] == "none" and cli_settings["frames"] == [11, 16] and cli_settings["smooth"]
    assert_same_rows(python_folder, cli_folder, "params.csv")
    assert_same_rows(python_folder, cli_folder, "joints.csv")
