"""Errors raise fishmocap.Error with the message the command line prints."""
import os

import numpy as np
import pytest

import fishmocap
from conftest import TEST_DATA, run_cli

PREFIX = "fishmocap: error: "


def cli_message(*args):
    result = run_cli(*args, check=False)
    assert result.returncode == 1 and result.stderr.startswith(PREFIX), result.stderr
    return result.stderr[len(PREFIX):].rstrip("\n")


@pytest.mark.parametrize("name", ["bad-malformed.json", "bad-several-problems.json", "bad-camera-in-water.json",
                                  "no-such-scene.json"])
def test_bad_scene(name):
    path = os.path.join(TEST_DATA, name)
    with pytest.raises(fishmocap.Error) as error:
        fishmocap.Scene.load(path)
    assert str(error.value) == cli_message("scene", "check", path)
    assert isinstance(error.value, RuntimeError)


def test_unknown_camera(tmp_path):
    scene_path = os.path.join(TEST_DATA, "valid-two-cameras.json")
    points = tmp_path / "points.csv"
    points.write_text("x,y,z\n0.1,0.1,0.1\n")
    expected = cli_message("project", "--scene", scene_path, "--camera", "side", "--points", points, "-o",
                           tmp_path / "out.csv")
    with pytest.raises(fishmocap.Error) as error:
        fishmocap.project(fishmocap.Scene.load(scene_path), "side", np.zeros((1, 3)))
    assert str(error.value) == expected


def test_unknown_species():
    with pytest.raises(fishmocap.Error) as error:
        fishmocap.Model.load("no_such_fish")
    assert str(error.value) == cli_message("model", "info", "no_such_fish")


@pytest.mark.parametrize("forward", ["+q", "+y"])  # not an axis; the same axis as up
def test_bad_axes(dataset, forward):
    path = os.path.join(dataset, "model.glb")
    with pytest.raises(fishmocap.Error) as error:
        fishmocap.Model.load(path, forward=forward)
    assert str(error.value) == cli_message("model", "info", path, "--model-forward", forward)


def test_bad_track_option(dataset, tmp_path):
    scene, model = os.path.join(dataset, "scene.json"), os.path.join(dataset, "model.glb")
    masks = os.path.join(dataset, "masks", "front")
    with pytest.raises(fishmocap.Error) as error:
        fishmocap.track(scene, model, {"front": masks}, tmp_path / "out", frames="x")
    assert str(error.value) == cli_message("track", "--scene", scene, "--model", model, "--masks", "front=" + masks,
                                           "--frames", "x", "-o", tmp_path / "out")
