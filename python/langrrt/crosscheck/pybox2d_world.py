"""The world's motion written in Python, as a careful Python user would: the `box2d` package
(pybox2d, Box2D 2.3) for the physics, numpy for the geometry, Pillow's ImageDraw for the view.

It mirrors the C++ extension for moves without gripper commands — the same constants, the same
fresh-world-per-move rebuild, the same skip of Box2D when nothing movable is in reach, the same
static-geometry checks along the motion — so that `langrrt bench` compares like with like and the
physics cross-check compares the two Box2D versions on one scenario. Lids, cup contents and
grasping are not modelled here (the benchmark's moves do not use them).
"""

from __future__ import annotations

import math

import numpy as np

from .. import _core
from ..shapes import COLOR_RGB, SHAPE_TABLE

try:  # optional: only the benchmark and the cross-check need it
    import Box2D as _b2
except ImportError:  # pragma: no cover
    _b2 = None

_C = _core.constants()


def _box(cx, cy, length, width):
    hl, hw = length / 2, width / 2
    return np.array([[cx - hl, cy - hw], [cx + hl, cy - hw], [cx + hl, cy + hw], [cx - hl, cy + hw]])


def robot_boxes(opening: float) -> list[np.ndarray]:
    """Palm, left finger, right finger in the robot frame (as in cpp/world/robot.cpp)."""
    fy = opening / 2 + _C["finger_thickness"] / 2
    fl, ft = _C["finger_length"], _C["finger_thickness"]
    return [_box(-_C["palm_depth"] / 2, 0.0, _C["palm_depth"], _C["palm_width"]),
            _box(fl / 2, fy, fl, ft), _box(fl / 2, -fy, fl, ft)]


def _transform(poly: np.ndarray, pose) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return poly @ np.array([[c, s], [-s, c]]) + np.array([pose[0], pose[1]])


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test of two convex polygons (numpy)."""
    for p in (a, b):
        e = np.roll(p, -1, axis=0) - p
        axes = np.stack([e[:, 1], -e[:, 0]], axis=1)
        pa, pb = a @ axes.T, b @ axes.T
        if np.any((pa.max(0) < pb.min(0)) | (pb.max(0) < pa.min(0))):
            return False
    return True


class PyBox2DWorld:
    """A map's world with pybox2d physics. States are (robot pose, opening, object poses)."""

    def __init__(self, map_json: dict):
        if _b2 is None:
            raise ImportError("the box2d package is not installed (pip install box2d)")
        self.map = map_json
        t_static = []
        for w in map_json["walls"]:
            a, b = np.array(w["a"], float), np.array(w["b"], float)
            d = b - a
            L = float(np.linalg.norm(d))
            ang = math.atan2(d[1], d[0])
            c = (a + b) / 2
            t_static.append(_transform(_box(0, 0, L, w["thickness"]), (c[0], c[1], ang)))
        for o in map_json["obstacles"]:
            t_static.append(np.array(o["polygon"], float))
        door = map_json.get("door")
        if door:
            a, b = np.array(door["a"], float), np.array(door["b"], float)
            d = b - a
            c = (a + b) / 2
            t_static.append(_transform(_box(0, 0, float(np.linalg.norm(d)), door["thickness"]),
                                       (c[0], c[1], math.atan2(d[1], d[0]))))
            bs = _C["button_size"]
            t_static.append(_box(door["button"][0], door["button"][1], bs, bs))
        self.objects = []
        for o in map_json["objects"]:
            row = SHAPE_TABLE[o["shape"]]
            local = np.array(row["footprint_" + o["size"]], float)
            radius = row["radius_" + o["size"]]
            self.objects.append({"shape": o["shape"], "local": local, "radius": radius,
                                 "round": o["shape"] == "ball", "pushable": row["pushable"],
                                 "fixed": row["fixed"], "inside": o["inside"] is not None,
                                 "color": COLOR_RGB[o["color"]]})
            if row["fixed"]:
                t_static.append(_transform(local, o["pose"]))
        self.static = t_static
        self.static_boxes = np.array([[p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()]
                                      for p in t_static]).reshape(-1, 4)
        self.bounds = map_json["bounds"]

    def initial_state(self):
        r = self.map["robot"]
        return (tuple(r["pose"]), r["opening"], np.array([o["pose"] for o in self.map["objects"]], float))

    def _blocked(self, pose, opening) -> bool:
        for part in robot_boxes(opening):
            p = _transform(part, pose)
            lo, hi = p.min(0), p.max(0)
            b = self.bounds
            if lo[0] < b[0] or lo[1] < b[1] or hi[0] > b[2] or hi[1] > b[3]:
                return True
            sb = self.static_boxes
            near = np.nonzero((sb[:, 0] <= hi[0]) & (sb[:, 2] >= lo[0]) & (sb[:, 1] <= hi[1]) & (sb[:, 3] >= lo[1]))[0]
            for i in near:
                if _overlap(p, self.static[i]):
                    return True
        return False

    def extend(self, state, move):
        """(state after the move) or None when the robot would enter static geometry."""
        pose, opening, obj = state
        fwd, lat, turn = move
        c, s = math.cos(pose[2]), math.sin(pose[2])
        dx, dy = c * fwd - s * lat, s * fwd + c * lat
        n = _C["substeps"]
        path = [(pose[0] + dx * k / n, pose[1] + dy * k / n, math.remainder(pose[2] + turn * k / n, 2 * math.pi))
                for k in range(n + 1)]
        # One swept box for the whole motion: statics and objects outside it need no test.
        pts = np.concatenate([_transform(b, p) for p in path for b in robot_boxes(opening)])
        lo, hi = pts.min(0), pts.max(0)
        b = self.bounds
        if lo[0] < b[0] or lo[1] < b[1] or hi[0] > b[2] or hi[1] > b[3]:
            return None
        sb = self.static_boxes
        if np.any((sb[:, 0] <= hi[0]) & (sb[:, 2] >= lo[0]) & (sb[:, 1] <= hi[1]) & (sb[:, 3] >= lo[1])):
            for k in range(1, n + 1):
                if self._blocked(path[k], opening):
                    return None
        # Skip the physics when nothing movable is within the swept box.
        lo, hi = lo - 0.01, hi + 0.01
        free = [i for i, o in enumerate(self.objects) if o["pushable"] and not o["inside"]]
        near = any(lo[0] - self.objects[i]["radius"] <= obj[i, 0] <= hi[0] + self.objects[i]["radius"]
                   and lo[1] - self.objects[i]["radius"] <= obj[i, 1] <= hi[1] + self.objects[i]["radius"]
                   for i in free)
        new_obj = obj
        if near:
            new_obj = self._simulate(path, opening, obj, free)
            if new_obj is None:
                return None
        return (path[-1], opening, new_obj)

    def _simulate(self, path, opening, obj, free):
        k = _C["box2d_scale"]
        world = _b2.b2World(gravity=(0, 0), doSleep=False)
        ground = world.CreateStaticBody()
        for p in self.static:
            ground.CreatePolygonFixture(vertices=[(float(x) * k, float(y) * k) for x, y in p],
                                        friction=_C["friction"])
        robot = world.CreateKinematicBody(position=(path[0][0] * k, path[0][1] * k), angle=path[0][2])
        for b in robot_boxes(opening):
            robot.CreatePolygonFixture(vertices=[(float(x) * k, float(y) * k) for x, y in b],
                                       friction=_C["friction"])
        bodies = []
        for i in free:
            o = self.objects[i]
            body = world.CreateDynamicBody(position=(obj[i, 0] * k, obj[i, 1] * k), angle=float(obj[i, 2]),
                                           linearDamping=_C["linear_damping"],
                                           angularDamping=_C["angular_damping"])
            if o["round"]:
                body.CreateCircleFixture(radius=o["radius"] * k, density=_C["density"], friction=_C["friction"])
            else:
                body.CreatePolygonFixture(vertices=[(float(x) * k, float(y) * k) for x, y in o["local"]],
                                          density=_C["density"], friction=_C["friction"])
            bodies.append(body)
        n = len(path) - 1
        dt = _C["move_duration"] / n
        for j in range(1, n + 1):
            a, b = path[j - 1], path[j]
            robot.transform = ((a[0] * k, a[1] * k), a[2])
            robot.linearVelocity = ((b[0] - a[0]) / dt * k, (b[1] - a[1]) / dt * k)
            robot.angularVelocity = math.remainder(b[2] - a[2], 2 * math.pi) / dt
            world.Step(dt, _C["velocity_iterations"], _C["position_iterations"])
        out = obj.copy()
        for i, body in zip(free, bodies):
            out[i] = (body.position[0] / k, body.position[1] / k, math.remainder(body.angle, 2 * math.pi))
        return out

    def observe(self, state, size: int = 64, extent: float = 4.0) -> np.ndarray:
        """The egocentric view with Pillow, drawn like the C++ renderer (same colours, same frame)."""
        from PIL import Image, ImageDraw

        pose, opening, obj = state
        ppm = size / extent
        c, s = math.cos(pose[2]), math.sin(pose[2])
        half = size / 2

        def to_px(p: np.ndarray) -> list[tuple[float, float]]:
            d = p - np.array([pose[0], pose[1]])
            xr = c * d[:, 0] + s * d[:, 1]
            yr = -s * d[:, 0] + c * d[:, 1]
            return list(zip((half - ppm * yr).tolist(), (half - ppm * xr).tolist()))

        img = Image.new("RGB", (size, size), (45, 45, 45))
        draw = ImageDraw.Draw(img)
        b = self.bounds
        draw.polygon(to_px(np.array([[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]])), fill=(236, 234, 222))
        reach = extent * 0.75
        for p in self.static:
            if np.abs(p.mean(0) - pose[:2]).max() < reach + np.ptp(p, 0).max():
                draw.polygon(to_px(p), fill=(105, 105, 110))
        for i, o in enumerate(self.objects):
            if o["inside"] or abs(obj[i, 0] - pose[0]) > reach or abs(obj[i, 1] - pose[1]) > reach:
                continue
            if o["round"]:
                (cx, cy), = to_px(obj[i, None, :2])
                r = o["radius"] * ppm
                draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=o["color"])
            else:
                draw.polygon(to_px(_transform(o["local"], obj[i])), fill=o["color"])
        for j, part in enumerate(robot_boxes(opening)):
            draw.polygon(to_px(_transform(part, pose)), fill=(70, 70, 80) if j == 0 else (0, 170, 170))
        return np.asarray(img)
