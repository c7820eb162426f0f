"""fabrik-mocap: edit motion capture with FABRIK inverse kinematics.

``load`` a BVH file into a ``Motion`` (a ``Skeleton`` and its frame rows), run ``Motion.fk`` for
world positions and rotations, ``save`` it back. Conventions everywhere: quaternions
``(w, x, y, z)``; radians inside (BVH rotation channels are degrees); Euler orders intrinsic, as
BVH channels are listed; frame ranges half-open ``[start, stop)``.
"""

from mocap.bvh_reader import BVHParseError, BVHWarning, parse
from mocap.bvh_stream import load
from mocap.motion import Motion, WorldPose
from mocap.skeleton import Skeleton
from mocap.bvh_writer import save
from mocap.chains import ChainSolution, Limit, solve_chains
from mocap.ik import IKReport, solve_chain, solve_tree

__all__ = ["BVHParseError", "BVHWarning", "ChainSolution", "IKReport", "Limit", "Motion", "Skeleton", "WorldPose", "load", "parse",
           "save", "solve_chain", "solve_chains", "solve_tree"]
