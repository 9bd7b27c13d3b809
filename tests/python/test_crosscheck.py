"""The C++ physics against an independent build of the same scene with pybox2d.

pybox2d is Box2D 2.3, the core links Debian's Box2D 2.4: the solvers differ in details (2.4
reorganised the contact solver and the polygon radius handling), so the two are compared within a
tolerance, 1 cm and 0.05 rad over a 1 m push, which is a tenth of the push distance the oracle uses
and far above the ~0.5 mm the two actually differ by here."""

import numpy as np
import pytest
from conftest import obj, room

import langrrt

pytest.importorskip("Box2D")
from langrrt.crosscheck.pybox2d_world import PyBox2DWorld  # noqa: E402

POS_TOL = 0.01
ANGLE_TOL = 0.05


@pytest.mark.parametrize("shape, y, theta, turn", [
    ("block", 2.05, 0.3, 0.05),
    ("ball", 1.95, 0.0, -0.03),
    ("triangle", 2.1, 1.0, 0.0),
    ("cart", 2.0, 0.2, 0.02),
])
def test_push_displacement_matches_pybox2d(shape, y, theta, turn):
    size = "small" if shape != "cart" else "small"
    x = 1.5 if shape != "cart" else 1.6
    m = room(obj(0, shape, x, y, size=size, theta=theta))
    cxx, py = langrrt.World(m), PyBox2DWorld(m)
    s, q = cxx.initial_state(), py.initial_state()
    for _ in range(10):
        s = cxx.extend(s, (0.1, 0.0, turn))
        q = py.extend(q, (0.1, 0.0, turn))
        assert s is not None and q is not None
    moved = np.linalg.norm(s.object_poses[0, :2] - m["objects"][0]["pose"][:2])
    assert moved > 0.3  # a real push
    assert np.allclose(s.robot_pose, q[0], atol=1e-12)
    assert np.linalg.norm(s.object_poses[0, :2] - q[2][0, :2]) < POS_TOL
    assert abs(s.object_poses[0, 2] - q[2][0, 2]) < ANGLE_TOL


def test_both_worlds_render_the_same_view():
    m = room(obj(0, "block", 2.0, 2.3, size="big", color="green"), obj(1, "ball", 1.6, 1.5, color="purple"))
    cxx, py = langrrt.World(m), PyBox2DWorld(m)
    a = cxx.observe(cxx.initial_state())
    b = py.observe(py.initial_state())
    assert a.shape == b.shape
    # Rasterisers differ at edges; the bulk of the pixels agree.
    assert np.mean(np.all(a == b, axis=2)) > 0.9
