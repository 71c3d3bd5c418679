"""The robot catalog: arms described as data in ``ik/data/robots.json``, one source note
per robot (the PUMA 560 is the paper's Table 4, the general 3R its Table 1).
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources
from typing import Any

import numpy as np

from optframe.errors import UnknownNameError, suggest

from .arm import Arm, Joint


@functools.lru_cache(maxsize=1)
def _catalog() -> dict[str, dict[str, Any]]:
    text = resources.files("optframe.ik").joinpath("data/robots.json").read_text(encoding="utf-8")
    entries: dict[str, dict[str, Any]] = json.loads(text)["robots"]
    return entries


def robot_names() -> list[str]:
    """Names of the robots in the catalog."""
    return sorted(_catalog())


def robot_entry(name: str) -> dict[str, Any]:
    """The catalog's raw entry for ``name`` (a copy)."""
    catalog = _catalog()
    if name not in catalog:
        raise UnknownNameError(suggest(name, catalog, "robot"))
    entries: dict[str, Any] = json.loads(json.dumps(catalog[name]))
    return entries


def get_robot(name: str | Arm) -> Arm:
    """An :class:`Arm` from the catalog (an Arm passes through). Arms are read-only and
    built once per name.
    """
    if isinstance(name, Arm):
        return name
    if not isinstance(name, str):
        raise TypeError(f"a robot is an Arm or a catalog name, got {type(name).__name__}")
    return _built(name)


@functools.cache
def _built(name: str) -> Arm:
    return arm_from_dict(robot_entry(name), name=name)


def list_robots() -> list[dict[str, Any]]:
    """One row per robot: name, dof, joint kinds, DH convention, title, source (for
    ``optframe list robots``).
    """
    rows = []
    for name in robot_names():
        entry = _catalog()[name]
        arm = get_robot(name)
        rows.append(
            {
                "name": name,
                "dof": arm.n,
                "joints": arm.describe()["joints"],
                "convention": arm.convention,
                "title": entry.get("title", ""),
                "source": entry.get("source", ""),
            }
        )
    return rows


def arm_from_dict(entry: dict[str, Any], name: str | None = None) -> Arm:
    """Build an arm from a catalog-style dict (see the ``_format`` note in robots.json)."""
    angle = _unit(entry.get("angle_unit", "deg"))
    limit = _unit(entry.get("limit_unit", "deg"))
    joints = []
    for i, j in enumerate(entry["joints"]):
        kind = j.get("type", "revolute")
        lo, hi = (-math.inf, math.inf) if j.get("limits") is None else j["limits"]
        scale = limit if kind == "revolute" else 1.0
        joints.append(
            Joint(
                a=float(j.get("a", 0.0)),
                alpha=angle * float(j.get("alpha", 0.0)),
                d=float(j.get("d", 0.0)),
                theta=angle * float(j.get("theta", 0.0)),
                kind=kind,
                lower=scale * float(lo),
                upper=scale * float(hi),
                name=j.get("name", f"q{i + 1}"),
            )
        )
    return Arm(
        joints,
        convention=entry.get("convention", "standard"),
        base=_transform(entry.get("base")),
        tool=_transform(entry.get("tool")),
        name=name or entry.get("name", "arm"),
        source=entry.get("source", ""),
        max_solutions=entry.get("max_solutions"),
    )


def _unit(unit: str) -> float:
    if unit == "deg":
        return math.pi / 180.0
    if unit == "rad":
        return 1.0
    raise ValueError(f"angle unit must be 'deg' or 'rad', got {unit!r}")


def _transform(spec: dict[str, Any] | None) -> np.ndarray | None:
    """``{xyz: [m], rpy: [deg]}`` -> 4x4, with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    if spec is None:
        return None
    roll, pitch, yaw = np.radians(spec.get("rpy", [0.0, 0.0, 0.0]))
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = (
        np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    )
    T[:3, 3] = spec.get("xyz", [0.0, 0.0, 0.0])
    return T
