"""Four lanes at once, written as LLVM vector IR where numba's vectorizers leave the loop scalar.

``place_four`` is the step of a FABRIK pass (``fabrik._reach_through``) on four chains side by
side: numba's loop and SLP vectorizers do not take the lanes' loop of a pass (they cannot prove
that the point read and the point written do not overlap), so it is lowered by hand, one
``<4 x double>`` operation for each scalar one, in the scalar code's order. Compiled in a
fast-math kernel the operations take the kernel's flags and contract as the scalar ones do: the
same bits, at about twice the speed (``bench/results/chain-preparation.md``). Un-jitted, the
plain Python body runs.
"""

import math

from llvmlite import ir
from numba.core import cgutils, types
from numba.core.errors import TypingError
from numba.extending import intrinsic, overload

TINY = 1e-12  # a distance below this has no direction: +x is taken (FABRIK's, ``fabrik._TINY``)
_VEC = ir.VectorType(ir.DoubleType(), 4)


def place_four(points, lengths, i, j, k, lane):
    """Point ``i`` of lanes ``lane .. lane + 3`` of ``points`` (n, 3, L) onto the ray from point
    ``j`` (the one just placed) through it, at distance ``lengths[k, lane]`` ((n - 1, L)); two
    coincident points give the point along +x."""
    for m in range(lane, lane + 4):
        x, y, z = points[j, 0, m], points[j, 1, m], points[j, 2, m]
        dx, dy, dz = points[i, 0, m] - x, points[i, 1, m] - y, points[i, 2, m] - z
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r < TINY:
            dx, dy, dz, r = 1.0, 0.0, 0.0, 1.0
        s = lengths[k, m] / r
        points[i, 0, m], points[i, 1, m], points[i, 2, m] = x + dx * s, y + dy * s, z + dz * s


@intrinsic
def _place_four_ir(typingctx, points, lengths, i, j, k, lane):
    if not (isinstance(points, types.Array) and points.layout == "C" and points.ndim == 3 and isinstance(lengths, types.Array)
            and lengths.layout == "C" and lengths.ndim == 2 and points.dtype == lengths.dtype == types.float64):
        raise TypingError("place_four takes C-contiguous float64 points (n, 3, L) and lengths (n - 1, L)")

    def codegen(context, builder, signature, args):
        arrays = [context.make_array(t)(context, builder, a) for t, a in zip(signature.args[:2], args[:2])]
        i, j, k, lane = (context.cast(builder, v, t, types.intp) for v, t in zip(args[2:], signature.args[2:]))

        def four(array, *index):  # a <4 x double>* to array[index], index (..., lane)
            item = cgutils.get_item_pointer2(context, builder, array.data, cgutils.unpack_tuple(builder, array.shape),
                                             cgutils.unpack_tuple(builder, array.strides), "C", index, wraparound=False)
            return builder.bitcast(item, _VEC.as_pointer())

        def constant(c):
            return ir.Constant(_VEC, [c] * 4)

        axes = [ir.Constant(cgutils.intp_t, a) for a in range(3)]
        placed = [builder.load(four(arrays[0], j, a, lane), align=8) for a in axes]
        targets = [four(arrays[0], i, a, lane) for a in axes]
        d = [builder.fsub(builder.load(t, align=8), p) for t, p in zip(targets, placed)]
        square = builder.fadd(builder.fadd(builder.fmul(d[0], d[0]), builder.fmul(d[1], d[1])), builder.fmul(d[2], d[2]))
        sqrt = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_VEC, [_VEC]), "llvm.sqrt.v4f64")
        r = builder.call(sqrt, [square])
        tiny = builder.fcmp_ordered("<", r, constant(TINY))
        d = [builder.select(tiny, constant(c), v) for c, v in zip((1.0, 0.0, 0.0), d)]
        s = builder.fdiv(builder.load(four(arrays[1], k, lane), align=8), builder.select(tiny, constant(1.0), r))
        for t, p, v in zip(targets, placed, d):
            builder.store(builder.fadd(p, builder.fmul(v, s)), t, align=8)
        return context.get_dummy_value()

    return types.void(points, lengths, i, j, k, lane), codegen


@overload(place_four, inline="always")
def _place_four_jit(points, lengths, i, j, k, lane):
    def impl(points, lengths, i, j, k, lane):
        _place_four_ir(points, lengths, i, j, k, lane)
    return impl
