"""A NAO-like robot description (URDF) written from `spl.nao`'s dimensions.

18 revolute joints (head yaw/pitch, shoulder pitch/roll, six per leg), boxes, spheres and
capsules only. Collision shapes are given to the torso, the tibias and the feet: enough for
robots to block each other, to push the ball and to kick it, and cheap to simulate.
The team marker (waist band) takes the team colour.
"""

from __future__ import annotations

import math
import os
import tempfile

from spl.nao import JOINT_LIMITS, NAO

TEAM_RGBA = {"blue": (0.10, 0.25, 0.95, 1.0), "red": (0.95, 0.25, 0.55, 1.0)}
WHITE = (0.92, 0.92, 0.92, 1.0)
GREY = (0.35, 0.35, 0.38, 1.0)

# masses (kg), summing to NAO.mass
MASSES = {
    "torso": 1.25, "head": 0.60, "upper_arm": 0.25, "lower_arm": 0.20,
    "hip": 0.10, "thigh": 0.40, "tibia": 0.30, "ankle": 0.05, "foot": 0.18,
}


def _m(mm: float) -> float:
    return mm / 1000.0


def _inertia_box(m: float, x: float, y: float, z: float) -> str:
    ixx = m * (y * y + z * z) / 12.0
    iyy = m * (x * x + z * z) / 12.0
    izz = m * (x * x + y * y) / 12.0
    return f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/>'


def _rgba(c: tuple[float, float, float, float]) -> str:
    return " ".join(f"{v:.3f}" for v in c)


def _link(name: str, mass: float, visuals: list[str], collision: str | None, size=(0.05, 0.05, 0.05), com=(0, 0, 0)) -> str:
    inertial = (
        f'<inertial><origin xyz="{com[0]:.4f} {com[1]:.4f} {com[2]:.4f}"/><mass value="{mass:.4f}"/>'
        f"{_inertia_box(mass, *size)}</inertial>"
    )
    return f'<link name="{name}">{inertial}{"".join(visuals)}{collision or ""}</link>'


def _visual(geom: str, xyz=(0, 0, 0), rpy=(0, 0, 0), rgba=WHITE) -> str:
    return (
        f'<visual><origin xyz="{xyz[0]:.4f} {xyz[1]:.4f} {xyz[2]:.4f}" rpy="{rpy[0]:.4f} {rpy[1]:.4f} {rpy[2]:.4f}"/>'
        f"<geometry>{geom}</geometry>\n<material name=\"c{'_'.join(str(int(v * 1000)) for v in rgba)}\"><color rgba=\"{_rgba(rgba)}\"/></material></visual>"
    )


def _collision(geom: str, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    return (
        f'<collision><origin xyz="{xyz[0]:.4f} {xyz[1]:.4f} {xyz[2]:.4f}" rpy="{rpy[0]:.4f} {rpy[1]:.4f} {rpy[2]:.4f}"/>'
        f"<geometry>{geom}</geometry></collision>"
    )


def _box(x: float, y: float, z: float) -> str:
    return f'<box size="{x:.4f} {y:.4f} {z:.4f}"/>'


def _cyl(r: float, length: float) -> str:
    return f'<cylinder radius="{r:.4f}" length="{length:.4f}"/>'


def _sphere(r: float) -> str:
    return f'<sphere radius="{r:.4f}"/>'


def _joint(name: str, parent: str, child: str, xyz, axis, effort=20.0, velocity=7.0) -> str:
    lo, hi = JOINT_LIMITS[name]
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]:.4f} {xyz[1]:.4f} {xyz[2]:.4f}" rpy="0 0 0"/>'
        f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
        f'<limit lower="{lo:.4f}" upper="{hi:.4f}" effort="{effort}" velocity="{velocity}"/></joint>'
    )


def nao_urdf(team: str) -> str:
    """URDF text of one robot with the team's waist band colour."""
    band = TEAM_RGBA[team]
    tw, td, th = _m(NAO.torso_width), _m(NAO.torso_depth), _m(NAO.torso_height)
    tz = _m(45.0)  # torso box centre above the torso origin
    links: list[str] = []
    joints: list[str] = []
    torso_vis = [
        _visual(_box(td, tw, th), xyz=(0, 0, tz)),
        _visual(_box(td * 1.04, tw * 1.04, _m(30)), xyz=(0, 0, _m(-30)), rgba=band),  # waist band
    ]
    links.append(_link("torso", MASSES["torso"], torso_vis, _collision(_box(td, tw, th), xyz=(0, 0, tz)), size=(td, tw, th), com=(0, 0, 0)))
    # head
    links.append(_link("neck", 0.05, [], None, size=(0.02, 0.02, 0.02)))
    joints.append(_joint("HeadYaw", "torso", "neck", (0, 0, _m(NAO.neck_offset_z)), (0, 0, 1)))
    hr = _m(NAO.head_radius)
    head_vis = [_visual(_sphere(hr), xyz=(0, 0, _m(50))), _visual(_box(_m(20), _m(90), _m(25)), xyz=(_m(50), 0, _m(45)), rgba=GREY)]
    links.append(_link("head", MASSES["head"], head_vis, None, size=(2 * hr, 2 * hr, 2 * hr), com=(0, 0, _m(50))))
    joints.append(_joint("HeadPitch", "neck", "head", (0, 0, 0), (0, 1, 0)))
    # arms
    for side, s in (("L", 1), ("R", -1)):
        sh = f"{side}_shoulder"
        links.append(_link(sh, 0.05, [], None, size=(0.02, 0.02, 0.02)))
        joints.append(_joint(f"{side}ShoulderPitch", "torso", sh, (0, s * _m(NAO.shoulder_offset_y), _m(NAO.shoulder_offset_z)), (0, 1, 0)))
        arm_len = _m(NAO.upper_arm_length + NAO.lower_arm_length)
        arm_vis = [
            _visual(_cyl(_m(25), arm_len), xyz=(arm_len / 2, 0, 0), rpy=(0, math.pi / 2, 0)),
            _visual(_sphere(_m(28)), rgba=GREY),
        ]
        links.append(_link(f"{side}_arm", MASSES["upper_arm"] + MASSES["lower_arm"], arm_vis, None, size=(arm_len, 0.05, 0.05), com=(arm_len / 2, 0, 0)))
        joints.append(_joint(f"{side}ShoulderRoll", sh, f"{side}_arm", (0, 0, 0), (0, 0, 1)))
    # legs
    thigh, tibia = _m(NAO.thigh_length), _m(NAO.tibia_length)
    fl, fw, fh = _m(NAO.foot_length), _m(NAO.foot_width), _m(20.0)
    for side, s in (("L", 1), ("R", -1)):
        p = f"{side}_"
        links.append(_link(p + "pelvis", 0.05, [], None, size=(0.02, 0.02, 0.02)))
        joints.append(_joint(f"{side}HipYawPitch", "torso", p + "pelvis", (0, s * _m(NAO.hip_offset_y), -_m(NAO.hip_offset_z)), (0, 0, 1)))
        links.append(_link(p + "hip", MASSES["hip"], [], None, size=(0.03, 0.03, 0.03)))
        joints.append(_joint(f"{side}HipRoll", p + "pelvis", p + "hip", (0, 0, 0), (1, 0, 0)))
        thigh_vis = [_visual(_cyl(_m(40), thigh), xyz=(0, 0, -thigh / 2)), _visual(_sphere(_m(38)), rgba=GREY)]
        links.append(_link(p + "thigh", MASSES["thigh"], thigh_vis, None, size=(0.08, 0.08, thigh), com=(0, 0, -thigh / 2)))
        joints.append(_joint(f"{side}HipPitch", p + "hip", p + "thigh", (0, 0, 0), (0, 1, 0)))
        tib_geom = _box(_m(70), _m(70), tibia)
        tib_vis = [_visual(tib_geom, xyz=(0, 0, -tibia / 2)), _visual(_sphere(_m(36)), rgba=GREY)]
        links.append(_link(p + "tibia", MASSES["tibia"], tib_vis, _collision(tib_geom, xyz=(0, 0, -tibia / 2)), size=(0.07, 0.07, tibia), com=(0, 0, -tibia / 2)))
        joints.append(_joint(f"{side}KneePitch", p + "thigh", p + "tibia", (0, 0, -thigh), (0, 1, 0)))
        links.append(_link(p + "ankle", MASSES["ankle"], [], None, size=(0.02, 0.02, 0.02)))
        joints.append(_joint(f"{side}AnklePitch", p + "tibia", p + "ankle", (0, 0, -tibia), (0, 1, 0)))
        fz = -_m(NAO.foot_height) + fh / 2
        foot_geom = _box(fl, fw, fh)
        foot_vis = [_visual(_box(fl, fw, _m(NAO.foot_height)), xyz=(_m(NAO.foot_forward), 0, -_m(NAO.foot_height) / 2))]
        links.append(_link(p + "foot", MASSES["foot"], foot_vis, _collision(_box(fl, fw, _m(NAO.foot_height)), xyz=(_m(NAO.foot_forward), 0, -_m(NAO.foot_height) / 2)), size=(fl, fw, fh), com=(_m(NAO.foot_forward), 0, fz)))
        joints.append(_joint(f"{side}AnkleRoll", p + "ankle", p + "foot", (0, 0, 0), (1, 0, 0)))
    body = "\n".join(links + joints)
    return f'<?xml version="1.0"?>\n<robot name="nao_{team}">\n{body}\n</robot>\n'


_CACHE: dict[str, str] = {}


def urdf_path(team: str) -> str:
    """Path of the written URDF for this team (written once per process, in a temp folder)."""
    if team not in _CACHE:
        folder = tempfile.mkdtemp(prefix="spl_urdf_")
        path = os.path.join(folder, f"nao_{team}.urdf")
        with open(path, "w") as fh:
            fh.write(nao_urdf(team))
        _CACHE[team] = path
    return _CACHE[team]
