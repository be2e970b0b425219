"""The environment's contact force is the gradient of the energy the watchdog counts.

``contact.environment`` pushes each shape out of a box with ``K d n`` (eq 28) and the
energy watchdog counts ``1/2 K d^2`` for it; the two agree only if the joint torque is
``-d(1/2 K d^2)/dq``. A capsule driven deep through a box near an edge has its deepest
point on the plane where two faces are equally near, and there the box's signed distance
has a ridge: either face's normal alone is not the gradient (the soak's trips that did not
shrink with the control period).
"""

import numpy as np

from teleop_core.arms.plant import Plant
from teleop_core.law.contact import environment
from teleop_core.math import euler_parameters as ep

K_WALL = 1000.0


def _rotation_taking(u, v):
    """A rotation matrix taking the unit vector u onto the unit vector v."""
    w, c = np.cross(u, v), float(u @ v)
    S = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + S + S @ S / (1.0 + c)


def _energy_and_torque(plant, shapes, center, R, half):
    """``1/2 K sum d^2`` (J) and the joint torque of the contacts of ``shapes`` in one box."""
    slave, d = plant.slave, plant.data
    half_length, radius, moving = slave.collision_shapes()
    n = len(shapes)
    buffers = (
        np.zeros(n, np.int64),
        np.zeros(n, np.int64),
        np.zeros((n, 3)),
        np.zeros((n, 3)),
        np.zeros(n),
    )
    tau = np.zeros(7)
    count = environment(
        d.geom_xpos,
        d.geom_xmat,
        slave.collision_geoms[shapes].astype(np.int64),
        half_length[shapes],
        radius[shapes],
        moving[shapes],
        d.xaxis,
        d.xanchor,
        slave.joint_ids.astype(np.int64),
        np.zeros(7),
        center[None],
        R[None],
        half[None],
        np.array([K_WALL]),
        np.zeros((1, n)),
        np.ones((1, n), np.bool_),
        *buffers,
        tau,
    )
    depths = buffers[4][:count]
    return 0.5 * K_WALL * float(depths @ depths), tau.copy(), count


def _gradient(plant, q, shapes, box, h=1e-6):
    """Central and one-sided differences of the contact energy over the slave's joints."""
    slave = plant.slave
    central, left, right = np.zeros(7), np.zeros(7), np.zeros(7)
    plant.data.qpos[slave.qpos_adr] = q
    plant.forward()
    V0 = _energy_and_torque(plant, shapes, *box)[0]
    for j in range(7):
        values = []
        for step in (h, -h):
            dq = np.zeros(7)
            dq[j] = step
            plant.data.qpos[slave.qpos_adr] = q + dq
            plant.forward()
            values.append(_energy_and_torque(plant, shapes, *box)[0])
        central[j] = (values[0] - values[1]) / (2 * h)
        right[j], left[j] = (values[0] - V0) / h, (V0 - values[1]) / h
    plant.data.qpos[slave.qpos_adr] = q
    plant.forward()
    return central, left, right


def test_a_capsule_through_a_box_edge_is_pushed_by_the_gradient_of_its_energy():
    """The soak's case at 76 s: the slave's forearm capsule 10 cm deep across a box's edge,
    its deepest point on the ridge between the bottom and the side face. The torque was
    ``K d J^T n`` with n the bottom's or the side's normal, in turn; it is ``-dV/dq``."""
    plant = Plant()
    slave = plant.slave
    q = np.array([0.3, 0.5, -0.2, 1.1, 0.2, 0.4, 0.1])
    plant.data.qpos[slave.qpos_adr] = q
    plant.forward()
    k = 4  # the forearm: a capsule 0.6 m long
    g = slave.collision_geoms[k]
    half_length = slave.collision_shapes()[0][k]
    axis = plant.data.geom_xmat[g].reshape(3, 3)[:, 2]
    a = plant.data.geom_xpos[g] - half_length * axis
    # where the axis lay in the box then (box frame), and the box
    a_local, b_local = np.array([-0.136, -0.011, -0.204]), np.array([-0.458, -0.037, 0.302])
    u_local = (b_local - a_local) / np.linalg.norm(b_local - a_local)
    R = _rotation_taking(u_local, axis)
    R = ep.to_matrix(ep.from_matrix(R))
    box = (a - R @ a_local, R, np.array([0.2477, 0.1791, 0.1043]))
    V, tau, count = _energy_and_torque(plant, [k], *box)
    assert count == 1 and V > 1.0  # some 95 mm deep
    central, left, right = _gradient(plant, q, [k], box)
    np.testing.assert_allclose(left, right, rtol=1e-4, atol=1e-3)  # d is smooth here
    np.testing.assert_allclose(tau, -central, rtol=1e-4, atol=1e-3)


def test_every_contact_force_is_the_gradient_of_its_energy(rng):
    """Random poses, random boxes about random shapes, deep and shallow: wherever the
    depth is smooth (its one-sided differences agree), the torque is ``-dV/dq``."""
    plant = Plant()
    slave = plant.slave
    n_shapes = slave.collision_geoms.size
    checked = 0
    for _ in range(300):
        q = rng.uniform(-1.0, 1.0, 7)
        plant.data.qpos[slave.qpos_adr] = q
        plant.forward()
        k = int(rng.integers(n_shapes))
        g = slave.collision_geoms[k]
        R = ep.to_matrix(ep.canonical(rng.normal(size=4)))
        box = (
            plant.data.geom_xpos[g] + rng.normal(scale=0.1, size=3),
            R,
            rng.uniform(0.05, 0.3, 3),
        )
        V, tau, count = _energy_and_torque(plant, list(range(n_shapes)), *box)
        if V < 1e-3:
            continue
        central, left, right = _gradient(plant, q, list(range(n_shapes)), box)
        scale = max(1.0, float(np.abs(central).max()))
        if np.abs(left - right).max() > 1e-4 * scale:
            continue  # a kink of the depth within the difference step
        np.testing.assert_allclose(tau, -central, rtol=0, atol=2e-4 * scale)
        checked += 1
    assert checked > 100
