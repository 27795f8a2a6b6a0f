"""Plain HDF5 attribute values: numbers, strings and numeric arrays (None as an empty
attribute); nothing is pickled or evaluated on load."""
from __future__ import annotations

import h5py
import numpy as np


def to_attr(name, value):
    if value is None:
        return h5py.Empty("f8")
    if isinstance(value, (bool, np.bool_, str)):
        return value
    if isinstance(value, (int, float, np.integer, np.floating)):
        return value
    if isinstance(value, (tuple, list, np.ndarray)):
        arr = np.asarray(value)
        if arr.dtype.kind in "biuf":
            return arr
    raise ValueError(f"{name}={value!r} is not a plain value: it must be None, a number, "
                     "a string or a sequence of numbers")


def from_attr(value):
    if isinstance(value, h5py.Empty):
        return None
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return tuple(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_attrs(group, values: dict) -> None:
    for key, value in values.items():
        group.attrs[key] = to_attr(key, value)


def read_attrs(group) -> dict:
    return {key: from_attr(group.attrs[key]) for key in group.attrs}
