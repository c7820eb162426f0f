"""Numba kernels over structure-of-arrays buffers: arrays in, arrays out (outputs first).

- ``kernels.jit``: the jit policy every kernel uses;
- ``kernels.rotations``: Euler / quaternion / matrix conversions;
- ``kernels.fk``: batch forward kinematics from BVH channel rows;
- ``kernels.bvh_text``: the parallel, exact parser of BVH motion rows (and of the usual hierarchy nodes);
- ``kernels.byte_blocks``: bytes 64 at a time as class bit masks (SIMD compares), for the text kernels;
- ``kernels.bvh_format``: float64s as their shortest round-trip text (``repr``'s), BVH frame rows in parallel blocks;
- ``kernels.prepare``: a chain's preparation inside the solves (offsets from its base, scaled; checks; far targets);
- ``kernels.fabrik``: FABRIK on chains, batched over problems and along target paths;
- ``kernels.fabrik_tree``: FABRIK on trees with several effectors and centroid sub-bases;
- ``kernels.fabrik_limits``: FABRIK on chains with cone and hinge joint limits;
- ``kernels.pose``: solved positions back to rotations (twist kept) and continuous Euler angles;
- ``kernels.feet``: which of a foot's heel and toe holds it on the ground, and when it is down;
- ``kernels.limb``: three-joint limbs' poles, twists and their closed-form solve;
- ``kernels.anatomy``: joints outside their anatomical limits, the body frames' mean directions, the head's median rise;
- ``kernels.leg``: a solved leg written into the working pose and checked against its limits in one pass;
- ``kernels.carry``: how fast points travel and how far a shoulder falls short, for the pelvis's carry and the eases;
- ``kernels.collide``: distances between limb segments, and how deep a limb goes into a box.
- ``kernels.measures``: measures over a clip's frames (the largest turn a frame, gaps between two clips' joints);
- ``kernels.look``: a head's turn followed over frames (a target passing behind, jumps eased);
- ``kernels.reach``: the eased hand's carry tries, each measured and the one kept picked in one pass; the trunk's lean timed;
- ``kernels.filters``: low-pass filters run frame by frame (the one-euro filter);
- ``kernels.smoothing``: the edit's 1-D smoothing filters, ``scipy.ndimage``'s numbers to the bit;
- ``kernels.from_positions``: joint positions to joint rotations (``mocap from-positions``).

Kernels trust their inputs; ``mocap`` validates. ``warmup()`` compiles everything (the compiled
code is cached on disk, so this is slow once per install). ``PUBLIC``: the kernels a tool may call
from its own numba code, with the argument order the README's Kernels section gives; the others
may change.
"""

PUBLIC = ("fk.forward_kinematics", "fk.local_rotations", "fabrik.solve_chains", "fabrik_tree.solve_trees",
          "fabrik_limits.solve_chains_limited", "fabrik_limits.limits_of", "fabrik_limits.neutral_frames",
          "rotations.euler_to_quat", "rotations.quat_to_euler", "rotations.quat_mul_rows", "rotations.quat_rotate_rows",
          "feet.hold_contacts", "anatomy.hinge_outside", "anatomy.cone_outside")


def warmup():
    """Compile every kernel on tiny inputs."""
    import numpy as np

    from . import (anatomy, bvh_format, bvh_text, carry, collide, fabrik, fabrik_limits, fabrik_tree, feet, filters, fk,
                   from_positions, leg, limb, look, measures, pose, reach, retarget, rotations, smoothing)

    q = np.zeros((1, 1, 4))
    a = np.zeros((1, 1, 3))
    axes = np.array([[2, 1, 0]], np.int32)
    rotations.euler_to_quat(q, a, axes)
    rotations.quat_to_euler(a, q + 1.0, axes)
    m = np.zeros((1, 3, 3))
    rotations.quat_to_matrix(m, q[:, 0] + 1.0)
    rotations.matrix_to_quat(q[:, 0], m)
    rotations.quat_mul_rows(q[:, 0], q[:, 0] + 1.0, q[:, 0] + 1.0)
    rotations.quat_rotate_rows(a[:, 0], q[:, 0] + 1.0, a[:, 0])
    rotations.cross_rows(a[:, 0], a[:, 0] + 1.0, a[:, 0])
    one = np.zeros(1, np.int32)
    layout = fk.Layout(one - 1, np.zeros((1, 3)), axes, axes, axes)
    fk.forward_kinematics(np.empty((1, 1, 3)), np.empty((1, 1, 4)), np.zeros((1, 3)), np.zeros(1, np.int64), one, one - 1, layout)
    fk.local_rotations(np.empty((1, 1, 4)), np.zeros((1, 3)), layout, np.zeros(1, np.int64))
    fk.forward_kinematics_local(np.zeros((1, 1, 3)), q + [1.0, 0, 0, 0], layout, np.zeros((1, 1, 3)), np.zeros(1, np.int64),
                                q + [1.0, 0, 0, 0], np.zeros(1, np.int64), np.zeros(1, np.int64))
    joint, first = np.zeros(1, np.int64), np.zeros(1, np.int64)
    fk.working_pose(np.empty((1, 1, 3)), np.empty((1, 1, 4)), np.empty((1, 1, 4)), np.empty((1, 1, 3)), np.empty((1, 1, 3)),
                    np.empty((1, 1, 4)), np.zeros((1, 3)), layout, joint, first)
    pose.largest_turns(np.empty(1), np.ones((2, 1, 4)), joint)
    flag = np.zeros((1, 1), np.bool_)
    pose.set_local(np.zeros((1, 1, 3)), q + [1.0, 0, 0, 0], q + [1.0, 0, 0, 0], flag, flag.copy(), layout, np.zeros((1, 1, 3)),
                   first, first, joint, q + [1.0, 0, 0, 0], 1e-12, joint)
    pose.translate(np.zeros((1, 1, 3)), q + [1.0, 0, 0, 0], np.zeros((1, 1, 3)), flag, layout, first, first, 0, np.zeros((1, 3)), joint)
    pose.take(np.empty((1, 1, 4)), q, first, joint)
    filters.one_euro(np.empty((2, 1)), np.zeros((2, 1)), 0.01, 1.0, 0.0, 1.0)
    smoothing.uniform_nearest(np.empty((2, 1)), np.zeros((1, 2)), 3)
    smoothing.smooth_up(np.empty(2), np.zeros(2), 3, np.ones(3) / 3.0)
    look.follow_yaw(np.empty(2), np.empty(2, np.bool_), np.zeros(2), 1.0, 1.0)
    look.ease_jumps(np.empty(2), np.zeros(2), np.ones(2, np.bool_), 0.1)
    feet.ankle_rest(np.zeros((2, 2, 3)), np.arange(2), 1, 1.0, 5.0)
    feet.sole_floor(np.zeros((2, 2, 3)), np.arange(2), np.zeros(2), 1, 1.0, 2.0)
    feet.pivots(np.empty(2, np.int64), np.ones((2, 2), np.bool_), np.ones((2, 2), np.bool_), np.ones((2, 2)), 1.5)
    feet.hold_contacts(np.empty(2, np.bool_), np.ones(2, np.bool_), np.ones(2, np.bool_), 1, 1)
    feet.hold_offsets(np.empty((2, 3)), np.empty(2), np.empty(2, np.int64), np.zeros((2, 2, 3)), np.zeros(2, np.int64),
                      np.zeros(1, np.int64), np.ones(1, np.int64), 1, 1.0, 0, 2)
    feet.landing_bends(np.ones((2, 3)), np.ones((2, 3)), np.array([1, -1]), np.ones(2), np.zeros((2, 3)), np.ones((2, 3)), 1.0, 1.0)
    buf = np.frombuffer(b"1 2 3\n", np.uint8)
    bounds = np.empty(2, np.int64)
    bvh_text.line_bounds(bounds, buf, 0, len(buf))
    lines = np.empty(1, np.int64)
    bvh_text.count_lines(lines, buf, bounds)
    values, flags = np.empty((1, 3)), np.zeros((1, 3), np.uint8)
    status = [np.empty(1, np.int64) for _ in range(6)]  # status, err_pos, outside_pos, slow_count, rows, breaks
    first = np.zeros(1, np.int64)
    bvh_text.parse_rows(values, flags, *status, buf, bounds, first, 1e12)
    bvh_text.compact_rows(values, flags, first, status[4])
    flags[0, 0], values[0, 0] = bvh_text.FLAG_SLOW, 0.0
    bvh_text.convert_slow(values, flags, buf, 1e12)
    bvh_format.format_rows(np.empty((1, 3 * bvh_format.VALUE_BYTES + 1), np.uint8), np.empty(1, np.int64), np.ones((1, 3)), 1)
    node = np.frombuffer(b"ROOT a { OFFSET 0 0 0 CHANNELS 1 Xrotation }\n", np.uint8)
    bvh_text.scan_nodes(node, 0, len(node), 0, 1e12, np.empty(1, np.int8), np.empty((1, 2), np.int64), np.empty((1, 3)),
                        np.empty((1, 7), np.int8), np.empty(1, np.int64))
    chain = np.zeros((1, 3, 3))
    chain[0, :, 0] = [0.0, 1.0, 2.0]
    its, res, status = np.empty(1, np.int64), np.empty(1), np.empty(1, np.int64)
    for solve in (fabrik.solve_chains, fabrik.solve_few):
        solve(np.empty((1,) + chain.shape), its[None], res[None], status, chain, np.ones((1, 1, 3)), np.zeros((0, 1, 3)), 1e-3, 0.0,
              10, 0.0)
    quats = np.zeros((1, 3, 4))
    quats[..., 0] = 1.0
    aim = np.array([1, 2, -1], np.int32)
    parents = np.array([-1, 0, 1], np.int32)
    pose.positions_to_rotations(np.empty_like(chain), np.empty_like(quats), np.empty_like(quats), quats, chain,
                                chain, np.zeros((1, 3)), parents, aim)
    pose.quats_to_euler_continuous(np.empty((1, 3, 3)), quats, np.tile(axes, (3, 1)), np.zeros((1, 3, 3)), np.ones(1, np.bool_))
    unit = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    retarget.compose(np.empty((1, 3, 4)), np.empty((1, 3, 4)), quats, np.array([0, -1, -1]), unit, parents.astype(np.int64),
                     np.array([-1, 2, -1]), np.full(3, 0.5), unit, unit)
    limb.capture_poles(np.empty((1, 3)), chain, np.ones((1, 3)), np.ones((1, 3)), True, 0.1)
    limb.bend_twists(np.empty(1), chain, chain, 0.1)
    limb.ramped(np.empty(2), np.ones(2), np.zeros(2, np.int8), 0.1)
    limb.two_bone(np.empty((1, 3, 4)), np.empty(1), np.zeros((1, 4, 3)), np.ones((1, 4, 4)), np.ones((1, 3)), np.ones((1, 3)),
                  np.ones(1, np.int8), np.zeros((0, 3)), np.ones(1), False, np.zeros(0), 0.03, 0.0, 0.5)
    flags = np.empty(1, np.bool_)
    anatomy.cone_outside(flags, chain, quats, 0, 1, 0, np.eye(3), 1.0, 0, np.ones(4))
    anatomy.hinge_outside(flags, chain, 0, 1, 2, 0.0, 1.0)
    anatomy.limits_outside(np.empty((2, 1), np.bool_), chain, quats, np.array([False, True]), np.array([[0, 1, 0], [0, 1, 2]]),
                           np.tile(np.eye(3), (2, 1, 1)), np.ones(2), np.zeros(2, np.int64), np.ones((2, 4)))
    leg.set_and_check(np.empty((2, 1), np.bool_), np.zeros((1, 1, 3)), q + [1.0, 0, 0, 0], q + [1.0, 0, 0, 0], flag, flag.copy(),
                      layout, np.zeros((1, 1, 3)), first, first, first, q + [1.0, 0, 0, 0], 1e-12, first, np.array([False, True]),
                      np.array([[0, 0, 0], [0, 0, 0]]), np.tile(np.eye(3), (2, 1, 1)), np.ones(2), np.zeros(2, np.int64),
                      np.ones((2, 4)), np.zeros((2, 1), np.bool_), 0)
    anatomy.direction_sums(np.empty((1, 3)), chain, quats, np.array([[0, 1, 0, 1]]), 1)
    carry.travel_steps(np.empty(2), np.empty(1), chain[0], 1, 0.1, 0.01)
    carry.shortfall(np.empty((3, 3)), chain[0], 0.5, 1, 1.0)
    carry.smooth_nearest(np.empty((3, 3)), chain[0], np.ones(3) / 3.0)
    carry.peak_relative_step(chain, 1, 0, 0)
    carry.leaned_shoulder(np.empty((3, 3)), chain, 0, 1, chain[0], 0.5, 0.5)
    anatomy.median_rise(np.empty(3), chain, 2, 0, 1)
    rotations.box(np.empty(3), np.empty(3), chain[0])
    collide.segment_gaps(np.empty((1, 1)), chain, chain, np.array([[0, 1, 1, 2]], np.int64))
    collide.chain_box(np.empty(1), np.empty((1, 6)), chain, np.zeros(3), np.ones(3))
    collide.arms_inside(np.empty((1, 1), np.bool_), chain, chain, np.zeros(1, np.int64), np.arange(3), np.array([0, 3]),
                        np.array([[0, 1, 2]]), np.ones((1, 1)), 0, 1, 2, 0.1, 1e-6)
    one64 = np.zeros(1, np.int64)
    flags, limb = np.zeros((1, 3), np.bool_), np.arange(1, 3)
    limb.flags.writeable = False  # (as ``Humanoid.path`` gives them)
    reach.carry_tries(np.ones((1, 1, 2, 4)), quats + 1.0, flags, flags.copy(), chain, quats + 1.0, np.zeros((1, 0, 3)),
                      np.full(3, -1, np.int64), np.ones((3, 3)), 0, limb, 1, one64, 0, 1, np.ones(2), 0.01, np.ones(3), 1.0,
                      np.zeros(1), 0.1, 1e-12)
    reach.carried_rows(np.empty((1, 2)), np.ones(2), 0, 1, np.ones(1))
    reach.eased_turns(np.empty(2), quats + 1.0, quats + 1.0, quats[0, :2, None].repeat(2, 1) + 1.0, limb, 0, one64, one64, 0.1)
    reach.held_miss(chain, one64, np.zeros((1, 3)), limb, 0.1)
    reach.lean_timing(np.empty(2), 0, 2, 0, 0, np.zeros((2, 3)), 0.1)
    reach.blend_over(quats + 1.0, limb, 0, 1, np.ones(2), 0.01)
    two, pair = np.arange(2), np.zeros((1, 2))
    reach.timed_leans(np.empty((1, 3, 3)), np.empty((1, 2, 1, 4)), np.empty((1, 2), np.bool_), np.empty((1, 1)), np.empty((3, 2, 1, 4)),
                      np.empty((3, 3)), np.empty(3), np.zeros((3, 3)), one64, two[1:] + 1, np.ones(1), np.ones(1, np.bool_),
                      pair.astype(np.int64), pair, np.ones(2), np.ones((2, 3)), np.ones(1), two, quats[0, :2, None] + 1.0, two[1:],
                      np.repeat(quats, 3, axis=0), two[:1], 1, 0.01)
    pose.write_nearest_euler(np.zeros((1, 9)), quats, np.ones((1, 3), np.bool_), np.arange(9, dtype=np.int32).reshape(3, 3),
                             np.tile(axes, (3, 1)))
    pose.angular_rates(np.empty((0, 3)), np.empty((0, 3)), quats, np.arange(3), 0.01)
    measures.lengths(np.empty(3), chain[0])
    measures.lengths(np.empty(2), chain[0, ::2])
    measures.largest_local_turns(np.empty(1), np.zeros((2, 3)), layout, np.zeros(1, np.int64))
    measures.turn_gaps(np.empty(1), quats, quats, np.zeros(1, np.int64), np.zeros(1, np.int64), 0)
    measures.direction_gaps(np.empty(1), chain, chain, np.array([[0, 1]]), np.array([[0, 1]]))
    measures.position_gaps(chain, chain, np.zeros(1, np.int64), np.zeros(1, np.int64), 0, 0, 1.0, 1.0)
    limbs, rows = np.array([[0, 1, 2]]), np.zeros((1, 1))
    measures.written_pose(np.empty((1, 1, 3)), np.empty((1, 1, 4)), np.empty((1, 1, 4)), np.empty((1, 1), np.bool_), np.zeros((1, 3)),
                          np.ones((1, 3)), np.ones(1, np.bool_), np.zeros((1, 1, 3)), q + [1.0, 0, 0, 0], q + [1.0, 0, 0, 0], layout,
                          np.zeros(1, np.int64))  # (one joint)
    measures.changed_cells(np.empty(1, np.bool_), np.empty(1, np.bool_), rows, rows)
    measures.limb_scales(np.empty(1), chain[0], limbs)
    measures.bend_angles(rows.copy(), chain, np.zeros(1, np.int64), limbs, rows, np.ones(1))
    measures.sharp_dips(np.empty((1, 1), np.bool_), rows, 1, 5.0)
    measures.written_rates(np.empty((1, 1)), np.empty((0, 1)), q + [1.0, 0, 0, 0], np.ones((1, 1), np.bool_), np.zeros((1, 1)),
                           np.zeros((0, 1)), 0.01)
    pose.write_translations(np.zeros((1, 3)), np.zeros((1, 1, 3)), np.ones((1, 1), np.bool_), np.zeros((1, 3), np.int32))
    dots, one = np.empty((1, 1)), np.zeros(1, np.int64)
    measures.hinge_dots(dots, chain, quats, limbs, np.ones((1, 3)))
    measures.hinge_flags(np.empty((1, 1), np.bool_), np.empty((2, 1, 1), np.bool_), dots, dots, chain, chain, one, limbs, one, 0, 1,
                         5.0, 0.1)
    measures.continuity(np.empty((4, 1)), np.empty((1, 1), np.bool_), rows, rows[:0], rows[:0], rows, np.ones(2, np.bool_), 0)
    measures.ground_speed(np.empty(1), chain, 0, -1, np.array([0, 2]), 0.1)
    measures.skate(np.zeros(1), np.ones(1, np.bool_), 1.0)
    measures.travel_over(np.empty(1, np.bool_), chain[:, 0], 1, 0.1, 0.01, 0, 1.0, 1.0)
    measures.top_percentiles(np.empty(1), rows, 0, 99.5)
    flags = np.ones(1, np.bool_)
    measures.foot_measures(np.empty(6), np.empty(6, np.int64), chain, chain[0, :1], np.ones(1), flags, flags, flags, np.zeros(1), one, 0, -1,
                           np.array([0, 2]), 0.1, 1.0, 0.1)
    measures.reach_measures(np.empty(1), np.empty(7), np.empty(2, np.int64), chain, chain[0, :1], chain[0, :1], chain[0, :1],
                            chain[0, :1], one, one, 0, 0, 1, 0, 0, 0.1)
    measures.torso_line(np.empty((1, 2, 3)), chain, 0, 1, 2)
    measures.edited_bones(flags.repeat(3), flags.repeat(3), flags.repeat(3), np.ones(9, np.bool_), axes.repeat(3, 0), parents, 0)
    measures.new_breaks(np.empty((1, 2), np.int64), flags[None], flags[None], one)
    joints, none = np.array([0]), np.array([1, -1, -1])
    from_positions.side_frames(np.empty((1, 1, 3, 3)), chain, joints, none, joints - 1, joints - 1)
    from_positions.solve_rotations(np.empty_like(quats), np.empty_like(quats), chain, parents.astype(np.int64), none, none, none,
                                   chain[0], np.zeros((3, 3, 3)))
    effector_of = np.array([-1, -1, 0], np.int32)
    fabrik_tree.solve_trees(np.empty_like(chain), its, res, status, chain, np.ones((1, 3)), parents, effector_of, np.ones(3),
                            np.ones((1, 1, 3)), 1e-3, 10, 0.0)
    frames = np.empty((1, 2, 3, 3))
    fabrik_limits.neutral_frames(frames, chain)
    lim = fabrik_limits.limits_of(np.array([1, 2]), np.ones((2, 6)))
    for given in (frames, frames[:0]):
        fabrik_limits.solve_chains_limited(np.empty((1,) + chain.shape), np.empty((1, 1, 2)), its[None], res[None], status, chain,
                                           np.ones((1, 1, 3)), given, given, lim, 1e-3, 0.0, 10, 0.0)
