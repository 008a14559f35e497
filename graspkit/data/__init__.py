"""Bundled data: trained models, the ARC'17 work cell and item catalog, and sample clouds.

>>> import graspkit
>>> path = graspkit.data.sample("pcd2")       # a real single-object cloud, robot frame, z up
>>> cloud = graspkit.read_cloud(path)          # doctest: +SKIP

Sources and licences are listed in ``graspkit/data/README.md``.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidParameterError

__all__ = ["SAMPLES", "sample", "samples"]

_HERE = Path(__file__).resolve().parent

#: Sample name -> (file inside ``graspkit/data``, what it is).
SAMPLES: dict[str, tuple[str, str]] = {
    "pcd2": ("demo_pcd2.pcd", "haf_grasping pcd2: one object on a table (removed), robot frame, z up; 5,088 points"),
    "krylon": ("samples/krylon.pcd", "gpd krylon: a spray can, object frame, z along the can; 4,467 points"),
    "test0": ("samples/test0.pcd", "PCL mOSD test0: boxes on a table, Kinect camera frame (z forward); "
                                   "organized 640 x 480"),
}


def samples() -> dict[str, str]:
    """The bundled sample clouds.

    Returns
    -------
    dict of str to str
        Sample name -> a one-line description (frame, content, size).
    """
    return {name: what for name, (_, what) in SAMPLES.items()}


def sample(name: str) -> Path:
    """Path of a bundled sample cloud.

    Parameters
    ----------
    name : str
        One of :data:`SAMPLES`: ``"pcd2"``, ``"krylon"`` or ``"test0"``.

    Returns
    -------
    pathlib.Path
        The PCD file (metres), ready for :func:`graspkit.read_cloud`.

    Raises
    ------
    InvalidParameterError
        For an unknown name; the message lists the valid ones.
    """
    if name not in SAMPLES:
        raise InvalidParameterError(f"unknown sample {name!r}; valid: {', '.join(sorted(SAMPLES))}")
    return _HERE / SAMPLES[name][0]
