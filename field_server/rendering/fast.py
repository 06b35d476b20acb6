"""The fast projective renderer: a NAO camera frame from a `Scene` with OpenCV and numpy.

Painter's algorithm over primitives that are culled to the view first: the room (walls, floor),
the carpet and its markings projected through the camera (polygons clipped at the near plane), then
goals, ball and robots far to near (objects, then their parts, sorted by depth). The ball is ray-cast
per pixel inside its bounding box (exact silhouette, Lambert shading). Materials take the camera's
brightness and colour cast; motion blur follows the camera's angular rate; the frame is converted
to YUYV and gets seeded sensor noise on every byte. An optional label map records which `Label`
each pixel shows.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from spl.camera import NAO_INTRINSICS, CameraModel, Intrinsics
from field_server.rendering.geometry import (
    Cylinder,
    Label,
    carpet_quad,
    field_markings,
    floor_quad,
    goal_primitives,
    robot_parts,
)
from field_server.rendering.geometry import wall_quads
from field_server.rendering.scene import Scene
from spl.field import SPL_2011, FieldGeometry

NEAR = 20.0  # mm, near clipping plane
SHIFT = 4  # sub-pixel bits for OpenCV polygon drawing
SCALE = float(1 << SHIFT)
FRAME_BYTES = 640 * 480 * 2
GUARD = 1024.0  # px beyond each image border that clipped polygons may reach

_BOX_FACES = np.array([  # corner k of `_BOX_SIGNS` has signs (x, y, z) = bits (4, 2, 1) of k
    [4, 5, 7, 6],  # +x
    [0, 2, 3, 1],  # -x
    [2, 6, 7, 3],  # +y
    [0, 1, 5, 4],  # -y
    [1, 3, 7, 5],  # +z
    [0, 4, 6, 2],  # -z
])
_BOX_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
_FACE_AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * math.pi, 16, endpoint=False)),
                    np.sin(np.linspace(0, 2 * math.pi, 16, endpoint=False))], axis=1)


def yuyv_to_bgr(yuyv: np.ndarray | bytes, width: int = 640, height: int = 480) -> np.ndarray:
    """A YUYV frame (bytes or (H, W, 2) / (H, 2W) uint8) as a BGR image."""
    a = np.frombuffer(yuyv, dtype=np.uint8) if isinstance(yuyv, (bytes, bytearray, memoryview)) else np.asarray(yuyv)
    return cv2.cvtColor(a.reshape(height, width, 2), cv2.COLOR_YUV2BGR_YUYV)


def bgr_to_yuyv(bgr: np.ndarray) -> np.ndarray:
    """A BGR image as a YUYV frame ((H, W, 2) uint8)."""
    return cv2.cvtColor(np.ascontiguousarray(bgr), cv2.COLOR_BGR2YUV_YUYV)


def _cylinder_rims(c: Cylinder) -> np.ndarray:
    """The 32 rim points of a cylinder (its two end rings of 16), world coordinates."""
    axis = c.rotation[:, 2]
    ring = (_CIRCLE[:, :1] * c.rotation[:, 0] + _CIRCLE[:, 1:] * c.rotation[:, 1]) * c.radius
    return np.vstack([c.centre + axis * c.half_length + ring, c.centre - axis * c.half_length + ring])


def _clip_near(poly: np.ndarray, near: float) -> np.ndarray:
    """Clip a convex polygon (N, 3) in OpenCV camera coordinates against z >= near."""
    out = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        ina, inb = a[2] >= near, b[2] >= near
        if ina:
            out.append(a)
        if ina != inb:
            t = (near - a[2]) / (b[2] - a[2])
            out.append(a + t * (b - a))
    return np.array(out) if out else np.empty((0, 3))


def _clip_planes(poly: list, dist: list, planes: list) -> list:
    """Clip a convex polygon (list of [x, y, z]) against half-spaces (Sutherland-Hodgman);
    `dist` holds each vertex's signed values for all planes."""
    pts = [(tuple(p), tuple(dv)) for p, dv in zip(poly, dist)]
    for k in range(len(planes)):
        if all(dv[k] >= 0.0 for _, dv in pts):
            continue
        a, b, c, e = planes[k]
        out = []
        n = len(pts)
        for i in range(n):
            pa, da = pts[i]
            pb, db = pts[(i + 1) % n]
            ina, inb = da[k] >= 0.0, db[k] >= 0.0
            if ina:
                out.append(pts[i])
            if ina != inb:
                t = da[k] / (da[k] - db[k])
                q = (pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1]), pa[2] + t * (pb[2] - pa[2]))
                dq = tuple(pl[0] * q[0] + pl[1] * q[1] + pl[2] * q[2] + pl[3] for pl in planes)
                out.append((q, dq))
        pts = out
        if len(pts) < 3:
            return []
    return [p for p, _ in pts]


class FastRenderer:
    """Renders scenes on one field; reusable across frames and robots, one instance per thread."""

    def __init__(self, field: FieldGeometry = SPL_2011, intrinsics: Intrinsics = NAO_INTRINSICS,
                 noise_seed: int = 20110):
        self.field = field
        self.noise_seed = noise_seed
        self._pools: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._palettes: dict[tuple, dict[int, np.ndarray]] = {}
        self.k = intrinsics
        self.width, self.height = intrinsics.width, intrinsics.height
        self._walls = np.stack([q.points for q in wall_quads(field)])
        self._floor = floor_quad(field).points[None]
        self._carpet = carpet_quad(field).points
        marks = field_markings(field)
        # circle pieces share edges only and fill in one call; strips overlap and fill one by one
        n_circle = sum(1 for m in marks if np.allclose(np.linalg.norm(m.points[:, :2], axis=1).max(),
                                                        field.centre_circle_radius + field.line_width / 2))
        self._circle = np.stack([m.points for m in marks[len(field.lines):len(field.lines) + n_circle]])
        self._strips = np.stack([m.points for m in marks[:len(field.lines)] + marks[len(field.lines) + n_circle:]])
        # the static quads in one array, projected in one pass per frame: walls, floor, carpet,
        # circle pieces, strips
        groups = [self._walls, self._floor, self._carpet[None], self._circle, self._strips]
        self._static = np.concatenate(groups)
        self._static_bounds = np.cumsum([0] + [len(g) for g in groups]).tolist()
        self._goals = goal_primitives(field)
        self._goal_centres = [np.mean([c.centre for c in parts], axis=0) for _, parts in self._goals]
        # the goals' cylinders do not move: their rim points (two rings of 16) computed once
        self._rims = {id(c): _cylinder_rims(c) for _, parts in self._goals for c in parts}
        # half-spaces a . p + b >= 0 in OpenCV camera coordinates: near plane, guard band sides
        k = intrinsics
        self._view_planes = np.array([
            [0.0, 0.0, 1.0, -NEAR],
            [k.fx, 0.0, k.cx + GUARD, 0.0],
            [-k.fx, 0.0, self.width + GUARD - k.cx, 0.0],
            [0.0, k.fy, k.cy + GUARD, 0.0],
            [0.0, -k.fy, self.height + GUARD - k.cy, 0.0],
        ])
        self._planes_l = self._view_planes.tolist()

    def _noise_pool(self, bits: int) -> tuple[np.ndarray, np.ndarray]:
        """Uniform noise bytes in [0, 2^bits) (two independent pools); each frame adds one window of
        the first and subtracts one of the second at offsets drawn from the frame's generator."""
        pool = self._pools.get(bits)
        if pool is None:
            gen = np.random.default_rng(self.noise_seed + bits)
            size = self.width * self.height * 2 + (1 << 18)
            raw = np.frombuffer(gen.bytes(2 * size), dtype=np.uint8)
            pool = self._pools[bits] = (raw[:size] & ((1 << bits) - 1), raw[size:] & ((1 << bits) - 1))
        return pool

    # ---------------------------------------------------------------------------- helpers ---
    def _palette(self, scene: Scene) -> dict[int, np.ndarray]:
        """Every label's colour under the scene's light; one object per light and materials (a
        robot's camera keeps its light, so its palette and the robots' colour rows are reused)."""
        light = scene.lighting
        key = (tuple(light.cast), light.brightness, tuple((k, tuple(v)) for k, v in sorted(scene.materials.items())))
        pal = self._palettes.get(key)
        if pal is None:
            gain = np.array(light.cast, dtype=float) * light.brightness
            pal = {lab: np.clip(np.array(c, dtype=float) * gain, 0, 255) for lab, c in scene.material_colours().items()}
            if len(self._palettes) > 256:
                self._palettes.clear()
            self._palettes[key] = pal
        return pal

    def _to_cv(self, pts: np.ndarray) -> np.ndarray:
        return (pts - self._t) @ self._rcv.T

    def _pix(self, cv_pts: np.ndarray) -> np.ndarray:
        """OpenCV camera points (N, 3) with z > 0 to fixed-point pixel coordinates (N, 2) int32."""
        z = cv_pts[:, 2]
        out = np.empty((len(z), 2))
        out[:, 0] = (self.k.fx * cv_pts[:, 0] / z + self.k.cx) * SCALE
        out[:, 1] = (self.k.fy * cv_pts[:, 1] / z + self.k.cy) * SCALE
        # np.clip's and round's values, without their wrappers' cost
        np.maximum(out, -2e8, out=out)
        np.minimum(out, 2e8, out=out)
        return np.rint(out, out=out).astype(np.int32)

    def _project_groups(self, polys: np.ndarray, bounds: list[int]) -> list[list[np.ndarray]]:
        """World polygons (P, N, 3) -> fixed-point image polygons, culled and clipped to the view,
        for each group polys[bounds[k]:bounds[k + 1]] (all groups in one pass).

        Clipping is against the near plane and a guard band around the image (`GUARD` px on every
        side), so the polygons handed to OpenCV stay within a few image sizes: the clipped edges lie
        outside the image and the pixels inside it are those of the unclipped polygon."""
        cv_pts = self._to_cv(polys.reshape(-1, 3)).reshape(polys.shape)
        d = cv_pts @ self._view_planes[:, :3].T + self._view_planes[:, 3]  # (P, N, 5) signed plane values
        inside = d >= 0.0
        all_in = inside.all(axis=2).all(axis=1)
        culled = (~inside).all(axis=1).any(axis=1)
        zz = cv_pts[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.k.fx * cv_pts[..., 0] / zz + self.k.cx
            v = self.k.fy * cv_pts[..., 1] / zz + self.k.cy
        visible = all_in & ~((u.max(axis=1) < -1) | (u.min(axis=1) > self.width) |
                             (v.max(axis=1) < -1) | (v.min(axis=1) > self.height))
        fixed = np.empty(u.shape + (2,))
        fixed[..., 0] = u
        fixed[..., 1] = v
        vis = np.flatnonzero(visible).tolist()
        fx = list(np.round(fixed[vis] * SCALE).astype(np.int32)) if vis else []
        to_clip = np.flatnonzero(~all_in & ~culled).tolist()
        out = []
        k_vis = k_clip = 0
        for a, b in zip(bounds[:-1], bounds[1:]):
            group = []
            while k_vis < len(vis) and vis[k_vis] < b:
                group.append(fx[k_vis])
                k_vis += 1
            while k_clip < len(to_clip) and to_clip[k_clip] < b:
                i = to_clip[k_clip]
                clipped = _clip_planes(cv_pts[i].tolist(), d[i].tolist(), self._planes_l)
                if len(clipped) >= 3:
                    group.append(self._pix(np.array(clipped)))
                k_clip += 1
            out.append(group)
        return out

    def _fill(self, polys: list[np.ndarray], colour, label: int) -> None:
        if not polys:
            return
        cv2.fillPoly(self._img, polys, tuple(float(c) for c in colour), cv2.LINE_8, SHIFT)
        if self._lab is not None:
            cv2.fillPoly(self._lab, polys, int(label), cv2.LINE_8, SHIFT)

    def _fill_convex(self, poly: np.ndarray, colour, label: int) -> None:
        cv2.fillConvexPoly(self._img, poly, tuple(float(c) for c in colour), cv2.LINE_8, SHIFT)
        if self._lab is not None:
            cv2.fillConvexPoly(self._lab, poly, int(label), cv2.LINE_8, SHIFT)

    def _shade(self, normal: np.ndarray, ambient: float = 0.62) -> float:
        return ambient + (1.0 - ambient) * max(0.0, float(normal @ self._light))

    def _sphere_visible(self, centre: np.ndarray, radius: float) -> bool:
        c = self._to_cv(centre[None])[0]
        if c[2] < -radius:
            return False
        if c[2] <= radius + NEAR:
            return True
        rad = self.k.fx * radius / (c[2] - radius)
        u = self.k.fx * c[0] / c[2] + self.k.cx
        v = self.k.fy * c[1] / c[2] + self.k.cy
        return -rad <= u <= self.width + rad and -rad <= v <= self.height + rad

    # --------------------------------------------------------------------------- objects ---
    def _draw_cylinder(self, c: Cylinder, pal) -> None:
        axis = c.rotation[:, 2]
        pts = self._rims.get(id(c))
        if pts is None:
            pts = _cylinder_rims(c)
        cv_p = self._to_cv(pts)
        if (cv_p[:, 2] < NEAR).any():
            cv_p = cv_p[cv_p[:, 2] >= NEAR]
            if len(cv_p) < 3:
                return
        hull = cv2.convexHull(self._pix(cv_p))
        to_cam = self._cam_pos - c.centre
        side = to_cam - axis * (to_cam @ axis)
        n = np.linalg.norm(side)
        shade = self._shade(side / n, 0.82) if n > 1e-6 else 0.9
        self._fill_convex(hull, pal[c.label] * shade, c.label)

    def _draw_ball(self, scene: Scene, pal) -> None:
        r = scene.field.ball_radius
        centre = np.array([scene.ball_x, scene.ball_y, r])
        c = self._to_cv(centre[None])[0]
        d2 = c @ c
        if c[2] <= r + NEAR or d2 <= r * r:
            return
        # bounding box of the silhouette from the tangent cone
        u0 = self.k.fx * c[0] / c[2] + self.k.cx
        v0 = self.k.fy * c[1] / c[2] + self.k.cy
        rad = self.k.fx * r / math.sqrt(d2 - r * r) * (math.sqrt(d2) / c[2]) ** 2 + 2
        x0, x1 = max(0, int(u0 - rad)), min(self.width, int(u0 + rad) + 2)
        y0, y1 = max(0, int(v0 - rad)), min(self.height, int(v0 + rad) + 2)
        if x0 >= x1 or y0 >= y1:
            return
        us = (np.arange(x0, x1, dtype=np.float32) - self.k.cx) / self.k.fx
        vs = (np.arange(y0, y1, dtype=np.float32) - self.k.cy) / self.k.fy
        dx, dy = np.meshgrid(us, vs)
        dd = dx * dx + dy * dy + 1.0
        dc = dx * c[0] + dy * c[1] + c[2]
        disc = dc * dc - dd * (d2 - r * r)
        hit = disc >= 0
        if not hit.any():
            return
        t = (dc - np.sqrt(np.maximum(disc, 0))) / dd
        nx = (t * dx - c[0]) / r
        ny = (t * dy - c[1]) / r
        nz = (t - c[2]) / r
        lam = np.maximum(0.0, nx * self._light_cv[0] + ny * self._light_cv[1] + nz * self._light_cv[2])
        shade = (0.45 + 0.6 * lam)[..., None]
        colour = np.clip(pal[Label.BALL][None, None, :] * shade, 0, 255).astype(np.uint8)
        roi = self._img[y0:y1, x0:x1]
        roi[hit] = colour[hit]
        if self._lab is not None:
            self._lab[y0:y1, x0:x1][hit] = Label.BALL

    # ---------------------------------------------------------------------------- render ---
    def render(
        self,
        scene: Scene,
        camera: str = "top",
        rng: np.random.Generator | None = None,
        labels: bool = False,
        camera_model: CameraModel | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The YUYV frame ((480, 640, 2) uint8; `.tobytes()` is the NAO's 614 400-byte layout) and,
        when asked, the label map ((480, 640) uint8 of `Label`). `rng` draws the sensor noise
        (no noise without it)."""
        cam = camera_model or scene.camera(camera)
        self._rcv = cam.world_to_cv
        self._t = cam.position
        self._cam_pos = cam.position
        light = np.array(scene.lighting.light_direction, dtype=float)
        self._light = light / np.linalg.norm(light)
        self._light_cv = self._rcv @ self._light
        pal = self._palette(scene)
        h, w = self.height, self.width
        self._img = np.empty((h, w, 3), np.uint8)
        cv2.rectangle(self._img, (0, 0), (w, h), pal[Label.SURROUNDINGS].tolist(), -1)
        self._lab = np.zeros((h, w), np.uint8) if labels else None

        walls, floor, carpet, circle, strips = self._project_groups(self._static, self._static_bounds)
        self._fill(walls, pal[Label.WALL], Label.WALL)
        self._fill(floor, pal[Label.FLOOR], Label.FLOOR)
        self._fill(carpet, pal[Label.CARPET], Label.CARPET)
        self._fill(circle, pal[Label.LINE], Label.LINE)
        for poly in strips:
            self._fill_convex(poly, pal[Label.LINE], Label.LINE)

        objects: list[tuple[float, str, object]] = []
        for (colour, parts), centre in zip(self._goals, self._goal_centres):
            if not self._sphere_visible(centre, scene.field.goal_width / 2.0 + 150.0):
                continue
            for p in parts:
                objects.append((float(np.linalg.norm(p.centre - cam.position)), "cylinder", p))
        if scene.ball_visible:
            ball = np.array([scene.ball_x, scene.ball_y, scene.field.ball_radius])
            objects.append((float(np.linalg.norm(ball - cam.position)), "ball", None))
        for i, r in enumerate(scene.robots):
            if i == scene.viewer:
                continue
            centre = np.array([r.x, r.y, 100.0 if r.fallen else 290.0])
            if not self._sphere_visible(centre, 380.0):
                continue
            dist = float(np.linalg.norm(centre - cam.position))
            objects.append((dist, "robot", (r, dist)))
        objects.sort(key=lambda o: -o[0])
        robots = [obj for _, kind, obj in objects if kind == "robot"]
        prepared = self._prepare_robots(robots, pal) if robots else None
        k_robot = 0
        for _, kind, obj in objects:
            if kind == "cylinder":
                self._draw_cylinder(obj, pal)
            elif kind == "ball":
                self._draw_ball(scene, pal)
            else:
                self._draw_prepared(prepared, k_robot)
                k_robot += 1

        img = self._img
        blur_x = abs(scene.head_yaw_rate) * scene.lighting.exposure * self.k.fx
        blur_y = abs(scene.head_pitch_rate) * scene.lighting.exposure * self.k.fy
        kx, ky = int(round(blur_x)), int(round(blur_y))
        if kx >= 2 or ky >= 2:
            img = cv2.blur(img, (max(1, kx), max(1, ky)))
        yuyv = cv2.cvtColor(img, cv2.COLOR_BGR2YUV_YUYV)
        noise = int(scene.lighting.noise)
        if rng is not None and noise > 0:
            bits = max(1, min(4, int(noise).bit_length()))
            pos, neg = self._noise_pool(bits)
            n = yuyv.size
            o1, o2 = (int(x) for x in rng.integers(0, len(pos) - n, 2))
            cv2.add(yuyv, pos[o1:o1 + n].reshape(yuyv.shape), dst=yuyv)
            cv2.subtract(yuyv, neg[o2:o2 + n].reshape(yuyv.shape), dst=yuyv)
        lab = self._lab
        self._img = self._lab = None
        return yuyv, lab

    def _prepare_robots(self, robots: list, pal) -> dict:
        """What `_draw_prepared` draws for each robot of `robots` ((robot, distance) pairs): the
        faces and spheres of every robot in its painter's order, with their pixels and colours.
        Per robot only its transform is computed alone; the rest runs on the parts of all robots at
        once (the same element-wise arithmetic, one numpy call for all)."""
        rcv, light, cam_pos = self._rcv, self._light, self._cam_pos
        cv_list, cam_locals, shades, centres, bias, radii, labs = [], [], [], [], [], [], []
        box_rows, sph_rows, sph_labs, normals, face_centres, face_drawn = [], [], [], [], [], []
        n_boxes, n_parts = [], []
        for r, dist in robots:
            parts = robot_parts(r.team, r.head_yaw, r.head_pitch, r.joint_angles, r.torso_height, r.fallen,
                                detail=dist < 3500.0)
            g = _robot_geometry(parts)
            nb, ns = g.n_boxes, len(parts.sphere_centres)
            # the robot's placement folded into the camera transform: local point p -> rcv (Rz p + t - cam)
            c, s = math.cos(r.theta), math.sin(r.theta)
            rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            t = np.array([r.x, r.y, 0.0])
            m = rcv @ rz
            cv_list.append(g.points @ m.T + rcv @ (t - self._t))  # box corners, then sphere centres
            cam_local = rz.T @ (cam_pos - t)
            shades.append(0.8 + 0.2 * np.maximum(0.0, g.normals @ (rz.T @ light)))  # (B, 6)
            cam_locals.append(cam_local)
            centres.append(g.part_centres)
            bias.append(g.part_bias)
            radii.append(parts.sphere_radii)
            labs.append(g.box_labels_arr)
            box_rows.append(g.palette_rows(pal))
            sph_rows.append(g.sphere_palette_rows(pal))
            sph_labs.append(parts.sphere_labels)
            normals.append(g.normals)
            face_centres.append(g.face_centres)
            face_drawn.append(g.face_drawn)
            n_boxes.append(nb)
            n_parts.append(nb + ns)
        nbs = np.array(n_boxes)
        nps = np.array(n_parts)
        nss = nps - nbs
        cv_c = np.concatenate([cv[:8 * nb] for cv, nb in zip(cv_list, n_boxes)]).reshape(-1, 8, 3)
        sc = np.concatenate([cv[8 * nb:] for cv, nb in zip(cv_list, n_boxes)]).reshape(-1, 3)
        cam_part = np.repeat(np.array(cam_locals), nps, axis=0)
        # part k of the concatenation: robot, box or sphere, and its index among the boxes / spheres
        robot_of = np.repeat(np.arange(len(robots)), nps)
        first_part = np.concatenate([[0], np.cumsum(nps)[:-1]])
        local = np.arange(len(robot_of)) - first_part[robot_of]
        is_box_part = local < nbs[robot_of]
        box_first = np.concatenate([[0], np.cumsum(nbs)[:-1]])
        sph_first = np.concatenate([[0], np.cumsum(nss)[:-1]])
        index_of = np.where(is_box_part, box_first[robot_of] + local, sph_first[robot_of] + local - nbs[robot_of])
        cam_box = cam_part[is_box_part]
        # faces towards the camera
        facing = np.einsum("bfi,bfi->bf", np.concatenate(normals), cam_box[:, None, :] - np.concatenate(face_centres)) > 0
        shade = np.concatenate(shades)
        z = cv_c[..., 2]
        front = (z >= NEAR).all(axis=1)
        zc = np.maximum(z, NEAR)
        # (np.clip's values, without its wrapper's cost)
        pu = np.minimum(np.maximum((self.k.fx * cv_c[..., 0] / zc + self.k.cx) * SCALE, -2e8), 2e8)
        pv = np.minimum(np.maximum((self.k.fy * cv_c[..., 1] / zc + self.k.cy) * SCALE, -2e8), 2e8)
        pix = np.empty(pu.shape + (2,))
        pix[..., 0] = pu
        pix[..., 1] = pv
        pix = np.rint(pix, out=pix).astype(np.int32)  # (B, 8, 2)
        # boxes wholly outside the image (and in front of the camera) are not drawn
        lim_u, lim_v = (self.width + 1) * SCALE, (self.height + 1) * SCALE
        outside = front & ((pu.max(axis=1) < -SCALE) | (pu.min(axis=1) > lim_u) |
                           (pv.max(axis=1) < -SCALE) | (pv.min(axis=1) > lim_v))
        # spheres in front of the camera
        radii = np.concatenate(radii)
        sph_ok = sc[:, 2] > radii + NEAR
        # painter's order over all parts of each robot (band and joints drawn over coincident
        # parts), flattened to one entry per drawn face or sphere: faces of a box in face order;
        # distances as np.linalg.norm computes them (square root of the summed squares)
        rel = np.concatenate(centres) - cam_part
        d_all = np.sqrt(np.add.reduce(rel * rel, axis=1)) - np.concatenate(bias)
        order = np.lexsort((-d_all, robot_of))  # stable: per robot as argsort(-d, kind="stable")
        drawn = np.zeros((len(robot_of), 6), dtype=bool)
        drawn[is_box_part] = facing & ~outside[:, None] & np.concatenate(face_drawn)
        drawn[~is_box_part, 0] = sph_ok
        row, face = np.nonzero(drawn[order])
        part = order[row]
        is_box = is_box_part[part]
        bp, bf = index_of[part[is_box]], face[is_box]
        sp = index_of[part[~is_box]]
        c_s, r_s = sc[sp], radii[sp]
        entries = np.bincount(robot_of[part], minlength=len(robots))
        box_entries = np.bincount(robot_of[part[is_box]], minlength=len(robots))
        return {
            "is_box": is_box.tolist(),
            "entry_first": np.concatenate([[0], np.cumsum(entries)]).tolist(),
            "box_first": np.concatenate([[0], np.cumsum(box_entries)]).tolist(),
            "sph_first": np.concatenate([[0], np.cumsum(entries - box_entries)]).tolist(),
            "cv_c": cv_c, "bp": bp, "bf": bf,
            "box_polys": list(np.ascontiguousarray(pix[bp[:, None], _BOX_FACES[bf]])),  # (K, 4, 2) each
            "box_cols": (np.concatenate(box_rows)[bp] * shade[bp, bf][:, None]).tolist(),
            "box_front": front[bp].tolist(),
            "box_lab": np.concatenate(labs)[bp].tolist(),
            "su": np.rint((self.k.fx * c_s[:, 0] / c_s[:, 2] + self.k.cx) * SCALE).astype(np.int64).tolist(),
            "sv": np.rint((self.k.fy * c_s[:, 1] / c_s[:, 2] + self.k.cy) * SCALE).astype(np.int64).tolist(),
            "srad": np.maximum(1, np.rint(self.k.fx * r_s / np.sqrt(c_s[:, 2] ** 2 - r_s ** 2) * SCALE)
                               ).astype(np.int64).tolist(),
            "sph_col": (np.concatenate(sph_rows)[sp] * 0.9).tolist(),
            "sph_lab": np.concatenate(sph_labs)[sp].tolist(),
        }

    def _draw_prepared(self, prep: dict, k: int) -> None:
        """Draw robot `k` of a `_prepare_robots` result."""
        box_polys, box_cols, box_front, box_lab = prep["box_polys"], prep["box_cols"], prep["box_front"], prep["box_lab"]
        su, sv, srad, sph_col, sph_lab = prep["su"], prep["sv"], prep["srad"], prep["sph_col"], prep["sph_lab"]
        lab_img = self._lab
        img = self._img
        fill = cv2.fillConvexPoly
        circle = cv2.circle
        ib, js = prep["box_first"][k], prep["sph_first"][k]
        for box in prep["is_box"][prep["entry_first"][k]:prep["entry_first"][k + 1]]:
            if box:
                if box_front[ib]:
                    poly = box_polys[ib]
                else:
                    poly = None
                    clipped = _clip_near(prep["cv_c"][prep["bp"][ib], _BOX_FACES[prep["bf"][ib]]], NEAR)
                    if len(clipped) >= 3:
                        poly = self._pix(clipped)
                if poly is not None:
                    fill(img, poly, box_cols[ib], cv2.LINE_8, SHIFT)
                    if lab_img is not None:
                        fill(lab_img, poly, box_lab[ib], cv2.LINE_8, SHIFT)
                ib += 1
            else:
                centre = (su[js], sv[js])
                circle(img, centre, srad[js], sph_col[js], -1, cv2.LINE_8, SHIFT)
                if lab_img is not None:
                    circle(lab_img, centre, srad[js], sph_lab[js], -1, cv2.LINE_8, SHIFT)
                js += 1


class _RobotGeometry:
    """Per-posture arrays derived once from `RobotParts` (robot ground frame): box corners and
    sphere centres stacked for one transform, face normals and centres, painter's bias per box."""

    __slots__ = ("parts", "n_boxes", "points", "normals", "face_centres", "box_centres", "box_bias", "box_labels_arr",
                 "face_drawn", "part_centres", "part_bias", "_pal", "_rows", "_sph_rows")

    def __init__(self, parts) -> None:
        self.parts = parts
        nb = len(parts.box_centres)
        self.n_boxes = nb
        local = _BOX_SIGNS[None, :, :] * parts.box_halves[:, None, :]  # (B, 8, 3)
        corners = parts.box_centres[:, None, :] + np.einsum("bij,bkj->bki", parts.box_rotations, local)
        self.points = np.vstack([corners.reshape(-1, 3), parts.sphere_centres.reshape(-1, 3)])
        self.normals = np.einsum("bij,fj->bfi", parts.box_rotations, _FACE_AXES)  # (B, 6, 3)
        extent = (np.abs(_FACE_AXES)[None, :, :] * parts.box_halves[:, None, :]).sum(axis=2)  # (B, 6)
        self.face_centres = parts.box_centres[:, None, :] + self.normals * extent[..., None]
        self.box_centres = parts.box_centres
        band = (parts.box_labels == Label.BAND_RED) | (parts.box_labels == Label.BAND_BLUE)
        self.box_bias = np.where(band, 60.0, 0.0)
        # all parts (boxes, then spheres): centres and painter's bias (spheres 15 mm)
        self.part_centres = np.concatenate([parts.box_centres, parts.sphere_centres.reshape(-1, 3)])
        self.part_bias = np.concatenate([self.box_bias, np.full(len(parts.sphere_centres), 15.0)])
        # a band is painted over the torso it wraps (the bias): only its sides, which lie outside
        # the torso, not its top and bottom, which would cover the torso's own faces
        self.face_drawn = np.ones((nb, 6), dtype=bool)
        self.face_drawn[band, 4:] = False
        self.box_labels_arr = np.asarray(parts.box_labels, dtype=np.int64)
        self._pal = None
        self._rows = self._sph_rows = None

    def _palette(self, pal) -> None:
        if self._pal is not pal:
            self._pal = pal
            self._rows = np.array([pal[int(lab)] for lab in self.parts.box_labels], dtype=float).reshape(-1, 3)
            self._sph_rows = np.array([pal[int(lab)] for lab in self.parts.sphere_labels], dtype=float).reshape(-1, 3)

    def palette_rows(self, pal) -> np.ndarray:
        """Material colour (B, 3) of each box under palette `pal`."""
        self._palette(pal)
        return self._rows

    def sphere_palette_rows(self, pal) -> np.ndarray:
        self._palette(pal)
        return self._sph_rows


_GEOMETRY_CACHE: dict[int, _RobotGeometry] = {}


def _robot_geometry(parts) -> _RobotGeometry:
    g = _GEOMETRY_CACHE.get(id(parts))
    if g is None or g.parts is not parts:
        if len(_GEOMETRY_CACHE) > 4096:
            _GEOMETRY_CACHE.clear()
        g = _GEOMETRY_CACHE[id(parts)] = _RobotGeometry(parts)
    return g


_DEFAULT: dict[tuple, FastRenderer] = {}


def render_camera(scene: Scene, camera: str = "top", rng: np.random.Generator | None = None,
                  labels: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """Render one camera frame of `scene` with a shared `FastRenderer` for its field.

    Returns the YUYV frame ((480, 640, 2) uint8, `.tobytes()` gives the 614 400 NAO bytes) and the
    label map when `labels` is true.
    """
    key = (id(scene.field),)
    r = _DEFAULT.get(key)
    if r is None:
        r = _DEFAULT[key] = FastRenderer(scene.field)
    return r.render(scene, camera, rng, labels)
