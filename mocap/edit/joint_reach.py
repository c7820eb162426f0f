"""Reaches on a skeleton no humanoid mapping fits: each task's joint (named as the skeleton
names it) moved onto its target by ``mocap.solve_chain`` on the chain from its grandparent
(``mocap.humanoid.joint_limb``), eased in and out over the task's window as ``mocap.edit``
eases (the captured position blended towards the target), tasks applied in turn.
"""

import numpy as np

from mocap.messages import shown
from mocap.edit.tasks import Reach, ease_frames, window, window_weights
from mocap.humanoid import joint_limb
from mocap.ik import solve_chain


def joint_tasks(motion, tasks):
    """Whether ``tasks`` are all reaches by joints of ``motion``'s skeleton (what ``reach_joints`` edits)."""
    return bool(tasks) and all(isinstance(t, Reach) and t.effector in motion.skeleton._index for t in tasks)


def reach_joints(motion, tasks):
    """``(Motion, report)``: ``tasks`` (``Reach`` of joint names; no ``via``) applied in order.
    report: ``{"mapping": None, "tasks": [{"type", "effector", "base", "window", "reached",
    "max_residual"}], "unmet": [lines]}``, reached the share of the window's frames within the
    solve's tolerance (``mocap.TOLERANCE`` of the chain), the residual in the skeleton's units."""
    sk = motion.skeleton
    out = {"mapping": None, "tasks": [], "unmet": []}
    for i, task in enumerate(tasks, 1):
        if not joint_tasks(motion, [task]):
            raise ValueError(f"task {i}: {shown(getattr(task, 'effector', task))} is not a joint of this skeleton "
                             "(without a humanoid mapping, only joints' reaches can be edited)")
        if len(task.via):
            raise ValueError(f"task {i} (reach {task.effector}): waypoints need a humanoid mapping (--map)")
        start, stop = window(task, motion.n_frames)
        j = sk.index(task.effector)
        base = joint_limb(sk, j)
        weight = window_weights(motion.n_frames, start, stop, *ease_frames(task, motion.frame_time))[start:stop, None]
        captured = motion.fk(slice(start, stop), joints=[j]).positions[:, -1]
        goal = captured + weight * (np.broadcast_to(np.asarray(task.target, np.float64), captured.shape) - captured)
        motion, ik = solve_chain(motion, j, goal, base, frames=slice(start, stop))
        reached = float(ik.reached.mean())
        out["tasks"].append({"type": "Reach", "effector": task.effector, "base": sk.names[base], "window": [start, stop],
                             "reached": reached, "max_residual": float(ik.residual.max())})
        if reached < 1.0:
            out["unmet"].append(f"task {i} (reach {task.effector}) reached in {reached:.1%} of its frames")
    return motion, out
