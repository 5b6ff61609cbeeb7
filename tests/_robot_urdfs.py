"""Small URDFs written by the tests (a chain of links, each with its own joint)."""

from __future__ import annotations

from pathlib import Path

INERTIA = 'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"'


def link(name: str, mass: float | None = 1.0, inertia: str = INERTIA, com: str = "0 0 0.1") -> str:
    if mass is None:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
        f"<inertia {inertia}/></inertial></link>"
    )


def joint(name: str, parent: str, child: str, kind: str = "revolute", axis: str = "0 1 0", extra: str = "") -> str:
    limit = '<limit lower="-3" upper="3" effort="100" velocity="10"/>' if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.2"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def robot(*elements: str, name: str = "test_arm") -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(elements) + "\n</robot>\n"


def two_link(kind1: str = "revolute", kind2: str = "revolute", mass2: float | None = 1.0, **kw) -> str:
    """base -> (j1) -> l1 -> (j2) -> l2."""
    return robot(
        link("base", None),
        joint("j1", "base", "l1", kind1, kw.get("axis1", "0 1 0"), kw.get("extra1", "")),
        link("l1", kw.get("mass1", 1.0), kw.get("inertia1", INERTIA)),
        joint("j2", "l1", "l2", kind2, kw.get("axis2", "0 1 0"), kw.get("extra2", "")),
        link("l2", mass2, kw.get("inertia2", INERTIA)),
    )


def write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path
