"""Model.joints against the joints.csv that `fishmocap synth` writes for its
ground-truth params.csv, and Model.vertices against rigid motion in numpy and
the size `fishmocap model info` reports."""
import csv
import os
import re

import numpy as np
import pytest

import fishmocap
from conftest import run_cli


def read_rows(path):
    with open(path) as file:
        return list(csv.DictReader(file))


def test_joints_match_the_ground_truth_joints_csv(dataset):
    model = fishmocap.Model.load(os.path.join(dataset, "model.glb"))
    params = read_rows(os.path.join(dataset, "gt", "params.csv"))
    joints = read_rows(os.path.join(dataset, "gt", "joints.csv"))
    assert params and len(joints) == len(params) * len(model.joint_names)
    bend_columns = sorted((c for c in params[0] if c.startswith("bend_")), key=lambda c: int(c[5:]))
    for index, row in enumerate(params):
        pose = model.pose(position=[float(row[k]) for k in "xyz"], yaw=float(row["yaw_deg"]),
                          pitch=float(row["pitch_deg"]), roll=float(row["roll_deg"]),
                          bend=[float(row[c]) for c in bend_columns],
                          scale=[float(row["scale_" + k]) for k in "xyz"], degrees=True)
        rows = joints[index * len(model.joint_names):(index + 1) * len(model.joint_names)]
        assert [r["joint"] for r in rows] == model.joint_names
        assert all(r["frame"] == row["frame"] and r["fish"] == row["fish"] for r in rows)
        expected = np.array([[float(r[k]) for k in "xyz"] for r in rows])
        # The files hold 9 significant digits (params in degrees as well).
        np.testing.assert_allclose(model.joints(pose), expected, rtol=0, atol=2e-7)


def test_vertices_move_rigidly_with_position_and_yaw():
    model = fishmocap.Model.load("sailfin_molly_female")
    rest = model.vertices(model.pose())
    position, yaw = np.array([0.1, 0.05, 0.08]), 0.7
    moved = model.vertices(model.pose(position=position, yaw=yaw))
    rotation = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    np.testing.assert_allclose(moved, rest @ rotation.T + position, rtol=0, atol=1e-12)


def test_vertices_span_the_length_model_info_reports():
    model = fishmocap.Model.load("sailfin_molly_female")
    info = run_cli("model", "info", "sailfin_molly_female").stdout
    vertices = model.vertices(model.pose())
    assert vertices.shape[1] == 3 and len(vertices) > 500
    extent = vertices.max(axis=0) - vertices.min(axis=0)
    match = re.search(r"size: length ([0-9.]+) m, width ([0-9.]+) m, height ([0-9.]+) m", info)
    assert match, info
    np.testing.assert_allclose(extent, [float(g) for g in match.groups()], rtol=0, atol=6e-5)  # 4 decimals


def test_joint_names_are_the_species_chain():
    model = fishmocap.Model.load("sailfin_molly_female")
    assert model.joint_names[0] == "head" and model.num_bendable_joints == 7
    with pytest.raises(fishmocap.Error):
        model.joints(model.pose(bend=[0.0] * 8))
