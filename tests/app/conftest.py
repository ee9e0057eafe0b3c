"""Fixtures of the app tests: Romeo's model, and the derived URDF loaded in PyBullet (DIRECT mode)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import pytest

from app.robot.description import romeo_urdf_path
from app.robot.model import RomeoModel


@pytest.fixture(scope="session")
def romeo_model() -> RomeoModel:
    """The true (nominal) model, built once: it is immutable."""
    return RomeoModel.build()


class BulletRomeo(NamedTuple):
    """Romeo's derived URDF in a PyBullet DIRECT client (fixed base)."""

    client: int
    body: int
    joint_index: dict[str, int]
    """PyBullet joint index by joint name (all joints, fixed ones too)."""
    link_index: dict[str, int]
    """PyBullet link index by child-link name (= the index of the joint that carries it)."""
    movable: list[str]
    """Names of the movable joints, in PyBullet's Jacobian column order."""


@pytest.fixture(scope="module")
def bullet_romeo() -> Iterator[BulletRomeo]:
    """The derived URDF loaded once per test module in PyBullet (~0.6 s); disconnected after."""
    import pybullet as p

    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(romeo_urdf_path()), useFixedBase=True, physicsClientId=client)
        joint_index, link_index, movable = {}, {}, []
        for i in range(p.getNumJoints(body, physicsClientId=client)):
            info = p.getJointInfo(body, i, physicsClientId=client)
            name, kind, link = info[1].decode(), info[2], info[12].decode()
            joint_index[name] = i
            link_index[link] = i
            if kind != p.JOINT_FIXED:
                movable.append(name)
        yield BulletRomeo(client, body, joint_index, link_index, movable)
    finally:
        p.disconnect(client)
