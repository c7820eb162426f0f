"""fabrik-mocap: edit motion capture with FABRIK inverse kinematics.

``load`` a BVH file into a ``Motion`` (a ``Skeleton`` and its frame rows), run ``Motion.fk`` for
world positions and rotations, ``save`` it back. Conventions everywhere: quaternions
``(w, x, y, z)``; radians inside (BVH rotation channels are degrees); Euler orders upper-case
intrinsic, as BVH channels are listed (lower-case extrinsic, as scipy's); frame ranges half-open
``[start, stop)``. The solves (``solve_chain(motion, effector, targets, base)``,
``solve_tree(motion, targets, base)``, ``solve_chains(positions, targets)``) share their
settings: ``tolerance`` (default ``TOLERANCE`` times the chain's length), ``max_iterations``,
``min_change`` (see ``mocap.chains``).
"""

from mocap.bvh_reader import BVHParseError, BVHWarning, parse
from mocap.bvh_stream import load
from mocap.motion import Motion, WorldPose
from mocap.skeleton import Skeleton
from mocap.bvh_writer import save
from mocap.chains import TOLERANCE, ChainSolution, Limit, LimitKind, solve_chains
from mocap.ik import IKReport, solve_chain, solve_tree

__all__ = ["TOLERANCE", "BVHParseError", "BVHWarning", "ChainSolution", "IKReport", "Limit", "LimitKind", "Motion", "Skeleton",
           "WorldPose", "load", "parse", "save", "solve_chain", "solve_chains", "solve_tree"]
