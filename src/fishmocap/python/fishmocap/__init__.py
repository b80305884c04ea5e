"""fishmocap from Python: scenes, refractive projection, the fish model and
track runs over the C++ library (docs/python.md).

Units are the library's: metres, radians and pixels in the API; the result
tables of read_result() carry their units in their column names (x_mm,
yaw_deg). Errors raise fishmocap.Error (a RuntimeError) with the one-line
message the command line prints after "fishmocap: error: ".
"""
import os

import numpy as np
import pandas as pd

from . import _fishmocap
from ._fishmocap import Camera, Error, Pose, Scene, set_log_level
from .results import Result, read_result

__all__ = ["Camera", "Error", "Model", "Pose", "Result", "Scene", "project", "read_result", "set_log_level",
           "track", "track_defaults", "VISIBILITY"]

# The status words of project(), in the order of the C++ Visibility codes.
VISIBILITY = tuple(_fishmocap._visibility_names())


def _camera_name(camera):
    return camera.name if isinstance(camera, Camera) else str(camera)


def project(scene, camera, points, refraction="exact"):
    """Pixels of world points (N×3, metres) in one camera of a Scene.

    camera: a name or a Camera of the scene; refraction: "exact", "paper" or
    "none". Returns (pixels, status): pixels N×2 (NaN where not visible) and
    status, a pandas Categorical of N words of VISIBILITY ("ok",
    "not_in_water", ...) as `fishmocap project` writes them (status == "ok"
    is a numpy bool array). One call of the C++ batch kernel.
    """
    pixels, codes = _fishmocap._project(scene, _camera_name(camera), points, refraction)
    return pixels, pd.Categorical.from_codes(codes, categories=VISIBILITY)


class Model:
    """A skinned fish model: a glTF file or a built-in species (docs/model.md)."""

    def __init__(self, source, forward="+z", up="+y"):
        self.source = os.fspath(source)
        self.forward, self.up = forward, up
        self._core = _fishmocap._Model(self.source, forward, up)

    @classmethod
    def load(cls, source, forward="+z", up="+y"):
        """Reads a glTF file, or makes a built-in species; forward and up are the
        file's axes (`--model-forward`, `--model-up`)."""
        return cls(source, forward, up)

    name = property(lambda self: self._core.name)
    joint_names = property(lambda self: self._core.joint_names, doc="glTF node names, root first")
    group_names = property(lambda self: self._core.group_names)
    num_bendable_joints = property(lambda self: self._core.num_bendable_joints,
                                   doc="the most lateral bend values a pose can have")

    def pose(self, position=(0.0, 0.0, 0.0), yaw=0.0, pitch=0.0, roll=0.0, bend=(), dorsoventral=(),
             scale=(1.0, 1.0, 1.0), degrees=False):
        """A Pose: root position (world, metres), yaw, pitch, roll, the K lateral
        and M dorso-ventral bend values (radians, or degrees with degrees=True,
        as in params.csv) and the scale along length, width and height."""
        to_radians = np.radians if degrees else (lambda value: value)
        pose = Pose()
        pose.root_position = np.asarray(position, dtype=float)
        pose.yaw, pose.pitch, pose.roll = (float(to_radians(a)) for a in (yaw, pitch, roll))
        pose.bend = [float(to_radians(b)) for b in bend]
        pose.dorsoventral = [float(to_radians(b)) for b in dorsoventral]
        pose.scale = np.asarray(scale, dtype=float)
        return pose

    def joints(self, pose):
        """World positions of the joints at a pose, J×3 metres, in joint_names' order."""
        return self._core.joints(pose)

    def vertices(self, pose):
        """Skinned world positions of the vertices at a pose, V×3 metres."""
        return self._core.vertices(pose)


def track_defaults():
    """The defaults of track()'s options: those of `fishmocap track`, read from
    the C++ TrackOptions and TrackSettings."""
    return _fishmocap._track_defaults()


def _range(value):
    return value if isinstance(value, str) else "{}:{}".format(*("" if v is None else v for v in value))


def _names(value):
    return value.split(",") if isinstance(value, str) else list(value)


def track(scene, model, inputs, output, progress=None, **options):
    """Runs `fishmocap track` in this process and returns read_result(output).

    scene: a Scene or a scene file. model: a Model, a glTF file or a species.
    inputs: {camera: path}, a file being a video and a folder a folder of
    masks, or {camera: (kind, path)} with kind "masks", "video" or "images".
    output: the result folder. progress: None or a callable
    progress(pass, done, total), pass being "size frames" or "frames".

    options: the flags of `fishmocap track` with "-" as "_" and their values
    in the flag's units, e.g. refraction="none", bend_params=7 or "full",
    bend_prior=90 (degrees), frames=(0, 10) or "0:10", depth_prior=(a, b),
    smooth=True/False/None, offset={camera: n}, groups=["body"],
    init_cache=False (--no-init-cache) or a file, threads=2, quiet=True.
    Unset options keep the command line's defaults (track_defaults()).
    """
    scene_path = scene.path if isinstance(scene, Scene) else scene
    if not isinstance(model, Model):
        model = Model(model, options.pop("model_forward", "+z"), options.pop("model_up", "+y"))
    views = []
    for camera, value in inputs.items():
        kind, path = value if isinstance(value, tuple) else (None, value)
        path = os.fspath(path)
        views.append((kind or ("masks" if os.path.isdir(path) else "video"), camera, path))
    values = dict(options)
    for key in ("bend_params", "size_uncertainty"):
        if key in values:
            values[key] = str(values[key])
    for key in ("frames", "depth_prior"):
        if key in values:
            values[key] = _range(values[key])
    for key in ("groups", "optional_groups"):
        if key in values:
            values[key] = _names(values[key])
    if values.get("init_cache", None) is False:
        del values["init_cache"]
        values["no_init_cache"] = True
    _fishmocap._track(os.fspath(scene_path), model.source, model.forward, model.up, views, values,
                      os.fspath(output), progress)
    return read_result(output)
