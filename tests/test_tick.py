"""The compiled tick computes what an independent reference of the law computes.

``tests/reference.py`` is plain numpy written from the equations; the package's functions
are the code the loop runs (``teleop_core.kernel.tick`` composes them). Checked: the law's
pieces on random inputs, the mapping, gravity against MuJoCo's, the contact depths
against ``mj_geomDistance``, and the whole tick of a running ``Teleoperator`` in every
mode against the reference at the plant's state.
"""

from __future__ import annotations

import numpy as np
import pytest
import reference

from teleop_core.law.contact import environment
from teleop_core.law.controller import (
    EULER_ANGLES,
    EULER_PARAMETERS,
    hand,
    master_torque,
    null_space_torque,
    orientation_gains,
    redundancy_torque,
    slave_coupling,
)
from teleop_core.math import euler_parameters as ep
from teleop_core.math.mapping import map_pose


def unit(rng, n=4):
    q = rng.normal(size=n)
    return q / np.linalg.norm(q)


def test_quaternions_from_matrices_match_the_reference(rng):
    for _ in range(200):
        R = ep.to_matrix(unit(rng))
        np.testing.assert_allclose(ep.from_matrix_unchecked(R), reference.quaternion(R), atol=1e-9)
    for axis in np.eye(3):  # 180 deg turns: Shepperd's other branches
        R = ep.to_matrix(np.concatenate(([0.0], axis)))
        np.testing.assert_allclose(ep.from_matrix_unchecked(R) @ [0, *axis], 1.0, atol=1e-13)


def random_law_inputs(rng, hold=False):
    R_o = ep.to_matrix(unit(rng))
    s = rng.uniform(0.5, 3.0)
    G = np.eye(3) - (lambda n: np.outer(n, n))(unit(rng, 3)) if rng.random() < 0.5 else np.eye(3)
    return (
        rng.normal(size=3),
        unit(rng),
        rng.normal(size=(6, 6)),
        G,
        hold,
        rng.normal(size=3),
        rng.normal(size=6),
        rng.normal(size=3),
        unit(rng),
        rng.normal(size=(6, 7)),
        rng.normal(size=7),
        rng.uniform(10, 3000, 6),
        rng.uniform(0, 100, 6),
        rng.uniform(0.1, 3.0),
        rng.normal(size=3),
        unit(rng),
        rng.normal(size=(6, 6)),
        rng.normal(size=3),
        unit(rng),
        rng.uniform(0, 500, 6),
        rng.uniform(0, 50, 6),
        rng.uniform(5.0, 300.0, 2) if rng.random() < 0.5 else np.full(2, np.inf),
        rng.normal(size=(3, 7)),
        rng.normal(size=3),
        rng.normal(size=3),
        rng.uniform(0, 1000, 3),
        rng.uniform(0, 5),
        rng.normal(size=6),
        rng.normal(size=7),
        s * R_o,
        R_o,
    )


def package_law(
    x_c,
    q_c,
    J_c,
    G,
    hold,
    fix_force,
    qd_m,
    x_s,
    q_s,
    J_s,
    qd_s,
    K_p,
    K_v,
    alpha,
    x_m,
    q_m,
    J_mfr,
    x_des,
    q_des,
    K_h,
    B_h,
    peak_h,
    J_elb,
    x_elb,
    x_elb_des,
    K_elb,
    k_damp,
    grav_m,
    grav_s,
    sR,
    R_o,
    orientation,
):
    """The package's pieces composed as ``tick.evaluate`` composes them, with no channel."""
    mode = EULER_PARAMETERS if orientation == "euler_parameters" else EULER_ANGLES
    twist = np.zeros(6) if hold else J_c @ qd_m
    e, e_dot, _, tau_c, on_command = slave_coupling(
        x_c,
        q_c,
        G @ twist[:3],
        twist[3:].copy(),
        x_s,
        q_s,
        J_s,
        qd_s,
        orientation_gains(K_p, mode),
        orientation_gains(K_v, mode),
        mode,
    )
    tau_m, reflected, artificial = master_torque(
        on_command, G, fix_force, alpha, sR, R_o, J_mfr, hold
    )
    tau_s = grav_s + redundancy_torque(J_elb, x_elb_des, x_elb, K_elb, k_damp, qd_s) + tau_c
    F_hand, e_h, limited = hand(x_des, q_des, x_m, q_m, J_mfr @ qd_m, K_h, B_h, peak_h)
    return (
        tau_m + grav_m,
        tau_s,
        J_mfr.T @ F_hand,
        e,
        e_dot,
        F_hand,
        e_h,
        reflected,
        artificial,
        limited,
    )


@pytest.mark.parametrize("orientation", ["euler_parameters", "euler_angles"])
def test_the_compiled_law_equals_the_reference(rng, orientation):
    names = (
        "tau_master",
        "tau_slave",
        "tau_hand",
        "e",
        "e_dot",
        "F_hand",
        "e_h",
        "reflected",
        "artificial",
        "hand_held",
    )
    held = 0
    for k in range(100):
        args = random_law_inputs(rng, hold=(k % 5 == 0))
        got = package_law(*args, orientation=orientation)
        expected = reference.law(*args, orientation=orientation)
        for name, a, b in zip(names, got, expected):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-8, err_msg=name)
        held += bool(got[-1])
    assert 10 < held < 90  # the hand's bound acted in some draws, not in others


def test_the_null_space_projection_equals_the_reference(rng):
    for _ in range(50):
        A = rng.normal(size=(7, 7))
        M, J, tau0 = A @ A.T + 0.1 * np.eye(7), rng.normal(size=(6, 7)), rng.normal(size=7)
        np.testing.assert_allclose(
            null_space_torque(tau0, J, M), reference.null_space(tau0, J, M), rtol=1e-8, atol=1e-9
        )


def test_the_compiled_mapping_equals_the_mapping_module(rng):
    from teleop_core.math.mapping import WorkspaceMapping

    for _ in range(50):
        m = WorkspaceMapping(
            offset=rng.normal(size=3),
            scale=rng.uniform(0.5, 3),
            rotation=unit(rng),
            tool_rotation=unit(rng),
        )
        x, R, J, qd = (
            rng.normal(size=3),
            ep.to_matrix(unit(rng)),
            rng.normal(size=(6, 6)),
            rng.normal(size=6),
        )
        x2, R2, q2, v2 = map_pose(
            x, R, J @ qd, m.offset, m.scaled_rotation, m.rotation_matrix, m.tool_rotation_matrix
        )
        np.testing.assert_allclose(x2, m.position(x), atol=1e-12)
        np.testing.assert_allclose(R2, m.orientation_matrix(R), atol=1e-12)
        np.testing.assert_allclose(q2, ep.from_matrix(m.orientation_matrix(R)), atol=1e-12)
        np.testing.assert_allclose(v2, m.jacobian(J) @ qd, atol=1e-12)


def test_the_compiled_gravity_equals_mujocos(rng):
    from teleop_core.arms.plant import Plant

    plant = Plant()
    for _ in range(20):
        plant.data.qpos[plant.slave.qpos_adr] = rng.uniform(-1, 1, 7)
        plant.data.qvel[:] = 0.0
        plant.forward()
        np.testing.assert_allclose(
            plant.slave.gravity_torque(), plant.data.qfrc_bias[plant.slave.dof_adr], atol=1e-9
        )


def test_the_contact_kernel_finds_mujocos_penetration_depths(rng):
    """Our capsule and sphere against box depth equals mj_geomDistance's, for random poses.

    For touching and shallow contact (up to 1 cm, what a stiff wall allows) the two
    agree; deep inside a box, MuJoCo's box-capsule collider reports a contact of its
    own choosing rather than a depth, so the kernel's shallow contacts are checked.
    """
    from teleop_core.arms.plant import Plant
    from teleop_core.law.walls import Wall

    plant = Plant()
    slave = plant.slave
    half_length, radius, moving = slave.collision_shapes()
    checked = 0
    for _ in range(2000):
        plant.data.qpos[slave.qpos_adr] = rng.uniform(-1.0, 1.0, 7)
        plant.forward()
        k = rng.integers(slave.collision_geoms.size)
        g = slave.collision_geoms[k]
        wall = Wall(
            plant.data.geom_xpos[g] + rng.normal(scale=0.12, size=3),
            rng.uniform(0.05, 0.4, 3),
            unit(rng),
        )
        plant.set_wall(0, wall.center, wall.wxyz, wall.size)
        expected, _, _ = plant.wall_distance(0, g, 1.0)
        d = plant.data
        buffers = (
            np.zeros(1, np.int64),
            np.zeros(1, np.int64),
            np.zeros((1, 3)),
            np.zeros((1, 3)),
            np.zeros(1),
        )
        walls, found, points, forces, depths = buffers
        tau = np.zeros(7)
        count = environment(
            d.geom_xpos,
            d.geom_xmat,
            slave.collision_geoms[k : k + 1].astype(np.int64),
            half_length[k : k + 1],
            radius[k : k + 1],
            moving[k : k + 1],
            d.xaxis,
            d.xanchor,
            slave.joint_ids.astype(np.int64),
            np.zeros(7),
            wall.center[None],
            wall.rotation[None],
            0.5 * wall.size[None],
            np.array([1000.0]),
            np.zeros((1, 1)),
            np.ones((1, 1), np.bool_),
            *buffers,
            tau,
        )
        if count and 1e-4 < depths[0] < 0.01:
            assert depths[0] == pytest.approx(-expected, abs=1e-6)
            # the force is K d along the normal, and acts through the point's Jacobian
            J = slave.point_jacobian(points[0], slave.body_ids[moving[k] - 1], world=True)
            np.testing.assert_allclose(tau, J.T @ forces[0], atol=1e-9)
            checked += 1
        elif expected > 1e-4:
            assert count == 0
    assert checked > 30


MODES = [
    ("euler_parameters", "elbow", False, False),
    ("euler_angles", "elbow", False, False),
    ("euler_parameters", "null_space", False, False),
    ("euler_parameters", "off", False, False),
    ("euler_parameters", "elbow", True, False),
    ("euler_parameters", "elbow", False, True),
    ("euler_angles", "null_space", False, True),
]


@pytest.mark.parametrize(("orientation", "redundancy", "clutched", "artificial"), MODES)
def test_the_tick_in_every_mode_equals_the_reference(
    rng, orientation, redundancy, clutched, artificial
):
    """One path for every mode: a running loop's law, at the plant's state, is the
    reference's (the artificial walls' projection is ``fixtures.project``'s, tested there)."""
    from teleop_core import Teleoperator
    from teleop_core.law.fixtures import project

    tele = Teleoperator(orientation=orientation, redundancy=redundancy)
    s = tele.state
    if artificial:
        tele.add_wall(s.slave.tool_position + [0.09, 0, 0], [0.05, 0.5, 0.5], kind="artificial")
    tele.set_hand_target(
        s.hand_target_position + [0.1, 0.02, 0.03],
        ep.multiply([np.cos(0.2), 0, np.sin(0.2), 0], s.hand_target_wxyz),
    )
    tele.step(300)
    if clutched:
        tele.clutch(True)
        tele.step(50)
    ev = tele._snapshots.current()
    plant, g, m = tele.plant, tele.gains, tele.mapping
    master, slave = plant.master, plant.slave
    x_m, R_m = master.tool_frame()
    J_mfr, qd_m = master.tool_jacobian(), master.qd
    J_c = m.jacobian(J_mfr)
    G, fix_force = np.eye(3), np.zeros(3)
    if clutched:
        x_c, q_c = tele._data.hold
    else:
        fix = project(
            m.position(x_m),
            (J_c @ qd_m)[:3],
            tele._data.wall_forms.fixtures,
            g.alpha,
            tele._walls.faces,
        )
        x_c, q_c = fix.point, reference.quaternion(m.orientation_matrix(R_m))
        G = np.eye(3) if fix.G is None else fix.G
        fix_force = fix.force
        assert not artificial or fix.active  # the command presses on the wall
    x_s, R_s = slave.tool_frame()
    J_elb, x_elb = slave.elbow_jacobian(), slave.elbow_position()
    K_elb = np.zeros(3) if redundancy == "off" else np.asarray(g.K_pselb)
    x_des, q_des = tele._snapshots.target_in_master_base()
    expected = reference.law(
        x_c,
        q_c,
        J_c,
        G,
        clutched,
        fix_force,
        qd_m,
        x_s,
        reference.quaternion(R_s),
        slave.tool_jacobian(),
        slave.qd,
        g.stiffness_slave(),
        g.damping_slave(),
        g.alpha,
        x_m,
        reference.quaternion(R_m),
        J_mfr,
        x_des,
        q_des,
        g.stiffness_hand(),
        g.damping_hand(),
        tele._data.hand_peak,
        J_elb,
        x_elb,
        tele._data.elbow_target,
        K_elb,
        g.k_damp,
        master.gravity_torque(),
        slave.gravity_torque(),
        m.scaled_rotation,
        m.rotation_matrix,
        orientation=orientation,
    )
    tau_slave = expected[1]
    if redundancy == "null_space":  # the elbow's spring through Khatib's projection
        spring = J_elb.T @ (K_elb * (tele._data.elbow_target - x_elb))
        tau_slave = (
            tau_slave
            - spring
            + reference.null_space(spring, slave.tool_jacobian(), slave.mass_matrix())
        )
    for name, got, want in (
        ("law_master", ev.law_master, expected[0]),
        ("law_slave", ev.law_slave, tau_slave),
        ("error", ev.error, expected[3]),
        ("error_rate", ev.error_rate, expected[4]),
        ("hand_wrench", ev.hand_wrench, expected[5]),
    ):
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-8, err_msg=name)


def test_an_edited_source_drops_the_packages_compiled_caches(tmp_path):
    """numba keys a cache on its own file only, so a cached tick would keep running an
    edited callee: ``compiled.drop_stale_caches`` drops the package's caches when any of its
    sources changed, and only then."""
    import os

    from teleop_core.compiled import FINGERPRINT, drop_stale_caches

    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 1\n")
    cache = tmp_path / "__pycache__"
    assert not drop_stale_caches(tmp_path)  # first sight: nothing cached yet, fingerprinted
    assert (cache / FINGERPRINT).is_file()
    cached = [cache / "a.f-2.py311.nbi", cache / "a.f-2.py311.1.nbc"]
    for f in cached:
        f.write_bytes(b"cached")
    assert not drop_stale_caches(tmp_path) and all(f.exists() for f in cached)  # unchanged
    b = tmp_path / "b.py"
    b.write_text("y = 2\n")  # the callee edited (same size, a later time)
    os.utime(b, ns=(b.stat().st_atime_ns, b.stat().st_mtime_ns + 1_000_000))
    assert drop_stale_caches(tmp_path) and not any(f.exists() for f in cached)
    assert not drop_stale_caches(tmp_path)  # and fingerprinted afresh


def test_an_edited_source_in_one_layer_drops_the_caches_of_every_layer(tmp_path):
    """The tick (kernel) compiles in the law's functions (law): an edit in any subpackage
    drops the cached code of all of them, and the fingerprint names each source by its
    path in the package."""
    import os

    from teleop_core.compiled import FINGERPRINT, drop_stale_caches

    for sub in ("law", "kernel"):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "__init__.py").write_text("")
    (tmp_path / "law" / "contact.py").write_text("x = 1\n")
    (tmp_path / "kernel" / "tick.py").write_text("y = 1\n")
    assert not drop_stale_caches(tmp_path)
    assert "law/contact.py" in (tmp_path / "__pycache__" / FINGERPRINT).read_text()
    cached = [
        tmp_path / "kernel" / "__pycache__" / "tick.evaluate-9.py311.nbi",
        tmp_path / "law" / "__pycache__" / "contact.environment-5.py311.1.nbc",
    ]
    for f in cached:
        f.parent.mkdir(exist_ok=True)
        f.write_bytes(b"cached")
    assert not drop_stale_caches(tmp_path) and all(f.exists() for f in cached)
    edited = tmp_path / "law" / "contact.py"
    os.utime(edited, ns=(edited.stat().st_atime_ns, edited.stat().st_mtime_ns + 1_000_000))
    assert drop_stale_caches(tmp_path) and not any(f.exists() for f in cached)


def test_the_channel_sends_one_message_a_tick_however_often_the_law_is_evaluated():
    """A channel of 2 ticks' delay delivers, each tick, the last message sent 2 ticks
    before, though the law is evaluated three times at each instant (as a command
    evaluates it again); before the first arrives, each side holds the first message sent
    to it. It moves on once per tick (``advance``)."""
    from teleop_core.channel.link import COMMAND_SIZE, WRENCH_SIZE, Channel, advance, transmit

    channel = Channel(delay=2e-3, control_period=1e-3)
    arrays = channel.arrays()
    for tick in range(8):
        for again in range(3):
            command = transmit(arrays, 0, np.full(COMMAND_SIZE, 10.0 * tick + again))
            wrench = transmit(arrays, 1, np.full(WRENCH_SIZE, -10.0 * tick - again))
        sent = 10.0 * (tick - 2) + 2 if tick >= 2 else 2.0  # the last of its tick's three
        assert command[0] == sent and wrench[0] == -sent
        advance(arrays)
    assert channel.counters[:, 0].tolist() == [8, 8]


def test_a_borrowed_array_is_the_same_memory_without_its_reference_count():
    """``compiled.borrowed``, as ``run.run`` takes the loop's arrays: views of it read and
    write the caller's array itself."""
    from numba import njit

    from teleop_core.compiled import borrowed

    @njit
    def scale_rows(a, k):
        b = borrowed(a)
        for i in range(b.shape[0]):
            row = b[i]  # a view of a view: no count either
            row *= k
        return b.sum()

    a = np.arange(6.0).reshape(3, 2)
    assert scale_rows(a, 2.0) == 30.0
    np.testing.assert_array_equal(a, 2.0 * np.arange(6.0).reshape(3, 2))


def test_each_out_form_writes_into_out_what_the_plain_form_returns(rng):
    """The tick hands its functions their slots of its output (``out=``) so that it makes few
    new arrays: each then fills every element of ``out`` (set to NaN first), bit for bit
    what it returns without ``out``."""
    from teleop_core import compiled
    from teleop_core.arms.gravity import MIXED, PLAIN, holding_torque
    from teleop_core.law.fixtures import ACTIVE_SIZE, project_walls
    from teleop_core.law.walls import contact_force
    from teleop_core.math.mapping import unmap_wrench

    def walls_args(x):  # x inside one box, held on no face yet
        return (
            x,
            rng.normal(size=3),
            (x + rng.uniform(-0.05, 0.05, 3)).reshape(1, 3),
            ep.to_matrix(unit(rng)).reshape(1, 3, 3),
            np.full((1, 3), 0.1),
            np.zeros(1, dtype=bool),
            np.full(1, 2000.0),
            np.full(1, 20.0),
            0.5,
            np.array([[-1.0, 0.0]]),
            np.zeros((1, 2)),
            np.zeros((1, ACTIVE_SIZE)),
        )

    for _ in range(20):
        (
            x_c,
            q_c,
            J_c,
            G,
            _,
            fix_force,
            qd_m,
            x_s,
            q_s,
            J_s,
            qd_s,
            K_p,
            K_v,
            alpha,
            x_m,
            q_m,
            J_mfr,
            x_des,
            q_des,
            K_h,
            B_h,
            peak_h,
            J_elb,
            x_elb,
            x_elb_des,
            K_elb,
            k_damp,
            _,
            _,
            sR,
            R_o,
        ) = random_law_inputs(rng)
        A, B, v6 = rng.normal(size=(6, 7)), rng.normal(size=(7, 3)), rng.normal(size=6)
        R, R_t = ep.to_matrix(unit(rng)), ep.to_matrix(unit(rng))
        n7 = [rng.normal(size=(7, 3)) for _ in range(4)]
        cases = [
            (compiled.mv, (A, qd_s), (6,)),
            (compiled.mtv, (A, v6), (7,)),
            (compiled.mm, (A, B), (6, 3)),
            (ep.from_matrix_unchecked, (R,), (4,)),
            (map_pose, (x_m, R, v6, x_c, sR, R_o, R_t), [(3,), (3, 3), (4,), (6,)]),
            (unmap_wrench, (v6, sR, R_o), (6,)),
            (
                holding_torque,
                (
                    int(rng.choice([PLAIN, MIXED])),
                    *n7[:3],
                    rng.uniform(0, 5, 7),
                    n7[3],
                    rng.uniform(0, 5, 7),
                    np.array([0.0, 0.0, -9.81]),
                ),
                (7,),
            ),
            (contact_force, (0.01, rng.normal(), unit(rng, 3), 3000.0, 30.0), (3,)),
            (redundancy_torque, (J_elb, x_elb_des, x_elb, K_elb, k_damp, qd_s), (7,)),
            (master_torque, (v6, G, fix_force, alpha, sR, R_o, J_mfr, False), [(6,), (6,), (6,)]),
            (hand, (x_des, q_des, x_m, q_m, v6, K_h, B_h, peak_h), [(6,), (6,)]),
            (project_walls, walls_args(rng.normal(size=3)), [(3,), (3, 3), (3,)]),
        ]
        for mode in (EULER_PARAMETERS, EULER_ANGLES):
            gains = orientation_gains(K_p, mode), orientation_gains(K_v, mode)
            cases.append(
                (
                    slave_coupling,
                    (x_c, q_c, v6[:3], v6[3:], x_s, q_s, J_s, qd_s, *gains, mode),
                    [(6,), (6,), (6,), (7,), (6,)],
                )
            )
        for function, args, shapes in cases:
            name = function.__name__
            plain = function(*args)
            single = not isinstance(shapes, list)
            outs = [np.full(s, np.nan) for s in ([shapes] if single else shapes)]
            got = function(*args, outs[0] if single else tuple(outs))
            plain, got = ((plain,), (got,)) if single else (plain, got)
            for k, out in enumerate(outs):
                np.testing.assert_array_equal(out, plain[k], err_msg=f"{name} out[{k}]")
                assert np.shares_memory(got[k], out), f"{name} returned out[{k}]"
            for a, b in zip(plain[len(outs) :], got[len(outs) :]):
                assert a == b, name


def test_a_tick_makes_few_new_arrays_in_every_mode():
    """Each new array in the compiled tick is a malloc and a free (some 30 ns): counted by
    numba's runtime (``NUMBA_NRT_STATS=1``, in a fresh interpreter), a tick of the bench's
    scenes makes 15 in the default scene on the table (it made 48 before the ``out=``
    forms) and at most 23 in any mode."""
    import os
    import subprocess
    import sys

    from teleop_core.studies import bench

    script = """if True:
        from numba.core.runtime import rtsys
        from teleop_core.studies import bench
        for mode in bench.MODES:
            tele = bench.build(mode)
            before = rtsys.get_allocation_stats().alloc
            tele.step(1000)
            print(mode, (rtsys.get_allocation_stats().alloc - before) / 1000)
    """
    run = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        env={**os.environ, "NUMBA_NRT_STATS": "1"},
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    per_tick = {
        mode: float(count)
        for mode, count in (line.rsplit(" ", 1) for line in run.stdout.splitlines())
    }
    assert set(per_tick) == set(bench.MODES), run.stdout
    assert per_tick["default contact"] <= 16, per_tick
    assert max(per_tick.values()) <= 24, per_tick


def test_the_first_wall_leaves_the_compiled_loops_types_as_they_were():
    """The loop's arrays have the same numba types with no wall as with some, so the first
    wall costs no compile on the simulation thread (a float 'covers' when empty made the
    real-time demo fall a second behind at its first wall)."""
    import numba

    from teleop_core import Teleoperator

    tele = Teleoperator()
    tele.step(1)
    before = numba.typeof(tele._data.wall_forms.loop)
    tele.add_wall(tele.state.slave.tool_position - [0, 0, 0.07], [0.5, 0.5, 0.1])
    tele.step(1)
    assert numba.typeof(tele._data.wall_forms.loop) == before
