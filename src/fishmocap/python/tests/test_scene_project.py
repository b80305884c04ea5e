"""Scene and project() against `fishmocap scene check` and `fishmocap
project`, and the refraction-free projection against a pinhole in numpy."""
import csv
import json
import os

import numpy as np
import pytest

import fishmocap
from conftest import TEST_DATA, run_cli

SCENE = os.path.join(TEST_DATA, "valid-two-cameras.json")


def test_check_prints_what_the_cli_prints():
    assert fishmocap.Scene.load(SCENE).check() == run_cli("scene", "check", SCENE).stdout


def test_cameras_are_those_of_the_file():
    with open(SCENE) as file:
        cameras = json.load(file)["cameras"]
    scene = fishmocap.Scene.load(SCENE)
    assert [c.name for c in scene.cameras] == [c["name"] for c in cameras]
    for camera, expected in zip(scene.cameras, cameras):
        assert (camera.width, camera.height) == (expected["width"], expected["height"])
        np.testing.assert_allclose(camera.K.ravel(), expected["K"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(camera.R.ravel(), expected["R"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(camera.t, expected["t"], rtol=0, atol=1e-12)


def sample_points(scene, count, seed):
    """Points in and around the water volume (some outside it)."""
    low, high = scene.water_volume
    rng = np.random.default_rng(seed)
    margin = 0.02
    return rng.uniform(low - margin, high + margin, size=(count, 3))


@pytest.mark.parametrize("refraction", ["exact", "paper", "none"])
@pytest.mark.parametrize("camera", ["front", "top"])
def test_project_matches_the_cli(tmp_path, refraction, camera):
    scene = fishmocap.Scene.load(SCENE)
    points = sample_points(scene, 500, seed=len(refraction) + len(camera))
    points_csv, pixels_csv = tmp_path / "points.csv", tmp_path / "pixels.csv"
    with open(points_csv, "w") as file:
        file.write("x,y,z\n")
        for point in points:
            file.write("{!r},{!r},{!r}\n".format(*point))
    run_cli("project", "--scene", SCENE, "--camera", camera, "--points", points_csv, "--refraction", refraction,
            "-o", pixels_csv)
    with open(pixels_csv) as file:
        rows = list(csv.DictReader(file))

    pixels, status = fishmocap.project(scene, camera, points, refraction=refraction)
    assert list(status) == [row["status"] for row in rows]
    assert (status == "ok").sum() > 50 and (status != "ok").sum() > 10
    ok = status == "ok"
    expected = np.array([[float(row["u"]), float(row["v"])] for row in rows if row["status"] == "ok"])
    np.testing.assert_allclose(pixels[ok], expected, rtol=0, atol=1e-6)  # the CLI writes 9 decimals
    assert np.isnan(pixels[~ok]).all()


def test_no_refraction_is_a_pinhole(tmp_path):
    with open(SCENE) as file:
        data = json.load(file)
    for camera in data["cameras"]:
        camera["distortion"] = [0.0] * 5
    scene_path = tmp_path / "scene.json"
    scene_path.write_text(json.dumps(data))
    scene = fishmocap.Scene.load(scene_path)
    points = sample_points(scene, 400, seed=7)
    for camera in data["cameras"]:
        pixels, status = fishmocap.project(scene, camera["name"], points, refraction="none")
        K, R, t = (np.array(camera[key], dtype=float) for key in ("K", "R", "t"))
        in_camera = points @ R.reshape(3, 3).T + t
        homogeneous = in_camera @ K.reshape(3, 3).T
        expected = homogeneous[:, :2] / homogeneous[:, 2:]
        ok = status == "ok"
        assert ok.sum() > 50
        np.testing.assert_allclose(pixels[ok], expected[ok], rtol=0, atol=1e-7)


def test_project_takes_any_array_like_and_a_camera_object():
    scene = fishmocap.Scene.load(SCENE)
    points = sample_points(scene, 20, seed=3)
    by_name = fishmocap.project(scene, "front", points)
    by_list = fishmocap.project(scene, scene.cameras[0], points.tolist())
    np.testing.assert_array_equal(by_name[0], by_list[0])
    assert fishmocap.project(scene, "front", np.zeros((0, 3)))[0].shape == (0, 2)


def test_project_rejects_another_shape():
    scene = fishmocap.Scene.load(SCENE)
    with pytest.raises(fishmocap.Error, match=r"points: expected an N×3 array, got shape \(4, 2\)"):
        fishmocap.project(scene, "front", np.zeros((4, 2)))
