"""read_result(): a track result folder (docs/file-formats.md) as pandas
DataFrames, with the units in the column names."""
import json
import os

import pandas as pd

from . import _fishmocap

# params.csv's and joints.csv's lengths are metres; the tables give them in mm.
_METRES = ("x", "y", "z")


class Result:
    """A result folder: params and joints (DataFrames), views (DataFrame or
    None without views.csv), summary (summary.json as a dict, None for a
    ground-truth folder) and folder."""

    def __init__(self, folder, params, joints, views, summary):
        self.folder, self.params, self.joints, self.views, self.summary = folder, params, joints, views, summary

    def __repr__(self):
        return "<fishmocap.Result {!r}: {} params rows, {} joints rows>".format(
            self.folder, len(self.params), len(self.joints))


def _lengths_in_mm(table):
    for column in _METRES:
        table[column] = table[column] * 1000.0
    return table.rename(columns={column: column + "_mm" for column in _METRES})


def read_params(path):
    """params.csv as a DataFrame: x_mm, y_mm, z_mm (from metres), yaw_deg,
    pitch_deg, roll_deg, bend_k_deg, the scales, rms_px, iterations, status
    (a categorical of every status word, in the documented order) and the
    sigma_* columns as written (empty fields are NaN)."""
    table = pd.read_csv(path, keep_default_na=False, na_values=[""])
    table = _lengths_in_mm(table)
    table = table.rename(columns={c: c + "_deg" for c in table.columns if c.startswith("bend_")})
    table["status"] = pd.Categorical(table["status"], categories=_fishmocap._track_status_names())
    return table


def read_joints(path):
    """joints.csv as a DataFrame: frame, fish, joint, x_mm, y_mm, z_mm (from metres)."""
    return _lengths_in_mm(pd.read_csv(path, dtype={"joint": str}))


def read_result(folder):
    """Reads params.csv, joints.csv, and views.csv and summary.json when present,
    of a `track` output folder or a synthetic dataset's gt/ folder."""
    folder = os.fspath(folder)
    views_path, summary_path = os.path.join(folder, "views.csv"), os.path.join(folder, "summary.json")
    views = pd.read_csv(views_path) if os.path.exists(views_path) else None
    summary = None
    if os.path.exists(summary_path):
        with open(summary_path) as file:
            summary = json.load(file)
    return Result(folder, read_params(os.path.join(folder, "params.csv")),
                  read_joints(os.path.join(folder, "joints.csv")), views, summary)
