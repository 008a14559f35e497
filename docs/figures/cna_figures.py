"""Regenerate the CNA figures of docs/cna.md: ``python docs/figures/cna_figures.py``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import graspkit
from graspkit.cna import ToteGeometry, plot

HERE = Path(__file__).resolve().parent


def lying_can(n: int = 20000, r: float = 0.0385, length: float = 0.25, seed: int = 2) -> np.ndarray:
    """The visible half of a tennis-ball can lying along x (1 mm noise)."""
    gen = np.random.default_rng(seed)
    t = gen.uniform(-length / 2, length / 2, n)
    th = gen.uniform(-np.pi / 2, np.pi / 2, n)
    p = np.column_stack([t, r * np.sin(th), r + r * np.cos(th)])
    return p + gen.normal(0, 0.001, p.shape)


def book_against_wall(n: int = 8000, seed: int = 4) -> np.ndarray:
    """A 22 x 15 cm book face leaning on the south wall of the tote, facing north 55 deg up."""
    gen = np.random.default_rng(seed)
    tilt = np.deg2rad(55)
    nrm = np.array([0.0, np.sin(tilt), np.cos(tilt)])
    u = np.array([1.0, 0.0, 0.0])
    v = np.cross(nrm, u)
    ab = gen.uniform(-0.5, 0.5, (n, 2)) * (0.22, 0.15)
    p = np.array([0.05, -0.13, 0.07]) + np.outer(ab[:, 0], u) + np.outer(ab[:, 1], v)
    return p + gen.normal(0, 0.0008, p.shape)


def main() -> None:
    plot(graspkit.read_cloud(graspkit.data.sample("pcd2")), HERE / "cna_pcd2.png", rng=0)
    plot(lying_can(), HERE / "cna_lying_can.png", rng=0)
    plot(book_against_wall(), HERE / "cna_stow_wall.png", mode="stow",
         tote=ToteGeometry(size=(0.6, 0.39, 0.33)), rng=0, view=(12, 5))


if __name__ == "__main__":
    main()
