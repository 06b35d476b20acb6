"""Seeded random scenes for colour-table calibration, vision evaluation and tests."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from field_server.rendering.scene import Lighting, Scene, SceneRobot, robot_calibration
from spl.field import SPL_2011, FieldGeometry
from spl.nao import NAO


@dataclass
class SceneSpec:
    """Knobs of the random scene generator."""

    ball_in_view: float = 0.75
    """Probability that the ball is placed inside the camera's view."""
    ball_max_distance: float = 5500.0
    max_other_robots: int = 5
    bottom_camera: float = 0.2
    """Probability of the bottom camera."""
    head_turn: float = 0.15
    """Probability of a fast head turn (motion blur)."""
    calibration_sigma: float = math.radians(0.2)
    lighting_sigma: float = 0.05
    noise_levels: tuple[int, ...] = (3, 7)


def random_lighting(rng: np.random.Generator, sigma: float = 0.05, noise_levels=(3, 7)) -> Lighting:
    cast = tuple(float(c) for c in np.clip(1.0 + rng.normal(0.0, sigma * 0.8, 3), 0.85, 1.15))
    brightness = float(np.clip(1.0 + rng.normal(0.0, sigma), 0.85, 1.15))
    light = (float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.5, 0.5)), 1.0)
    return Lighting(brightness=brightness, cast=cast, noise=int(rng.choice(noise_levels)),  # type: ignore[arg-type]
                    light_direction=light)


def random_scene(rng: np.random.Generator, spec: SceneSpec | None = None,
                 field: FieldGeometry = SPL_2011) -> tuple[Scene, str]:
    """A random scene and the camera (top or bottom) to render it with."""
    s = spec or SceneSpec()
    hx, hy = field.half_length + 200.0, field.half_width + 200.0
    team = "blue" if rng.random() < 0.5 else "red"
    vx, vy = float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy))
    vtheta = float(rng.uniform(-math.pi, math.pi))
    camera = "bottom" if rng.random() < s.bottom_camera else "top"
    yaw = float(rng.uniform(-1.0, 1.0))
    pitch = float(rng.uniform(-0.2, 0.45)) if camera == "top" else float(rng.uniform(-0.35, 0.3))
    viewer = SceneRobot(team, 1, vx, vy, vtheta, yaw, pitch)
    robots = [viewer]
    n_other = int(rng.integers(0, s.max_other_robots + 1))
    for k in range(n_other):
        for _ in range(20):
            x, y = float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy))
            if all(math.hypot(x - r.x, y - r.y) > 450.0 for r in robots):
                break
        other_team = "red" if rng.random() < 0.5 else "blue"
        robots.append(SceneRobot(other_team, 2 + k, x, y, float(rng.uniform(-math.pi, math.pi)),
                                 float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.2, 0.4)),
                                 fallen=bool(rng.random() < 0.05)))
    scene = Scene(ball_x=0.0, ball_y=0.0, robots=robots, viewer=0,
                  calibration=robot_calibration(rng, s.calibration_sigma),
                  lighting=random_lighting(rng, s.lighting_sigma, s.noise_levels))
    if rng.random() < s.head_turn:
        scene.head_yaw_rate = float(rng.uniform(-3.0, 3.0))
    cam = scene.camera(camera)
    bx, by = None, None
    if rng.random() < s.ball_in_view:
        k = cam.intrinsics
        for _ in range(40):
            d = float(rng.uniform(250.0, s.ball_max_distance))
            bearing = cam.yaw + float(rng.uniform(-0.55, 0.55))
            x = cam.position[0] + d * math.cos(bearing)
            y = cam.position[1] + d * math.sin(bearing)
            if not field.inside_carpet(x, y):
                continue
            uv, depth = cam.project(np.array([[x, y, field.ball_radius]]))
            if not (depth[0] > 0 and 0 <= uv[0, 0] < k.width and 0 <= uv[0, 1] < k.height):
                continue
            if any(math.hypot(x - r.x, y - r.y) < 150.0 for r in robots):
                continue
            bx, by = x, y
            break
    if bx is None:
        bx = float(rng.uniform(-field.carpet_length / 2 + 100, field.carpet_length / 2 - 100))
        by = float(rng.uniform(-field.carpet_width / 2 + 100, field.carpet_width / 2 - 100))
    scene.ball_x, scene.ball_y = bx, by
    return scene, camera


def standing_camera_height() -> float:
    return NAO.standing_torso_height + NAO.neck_offset_z + NAO.top_camera_z
