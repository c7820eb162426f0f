"""Four lanes at once, written as LLVM vector IR where numba's vectorizers leave the loop scalar.

numba's loop and SLP vectorizers do not take loops whose iterations are other frames or other
chains (they cannot prove what one iteration reads and another writes apart), and code they do
vectorize across such loops reorders its arithmetic (fast-math ``reassoc``, ``contract``), which
changes the last bits. Here the lanes are explicit instead:

- ``Lanes``: four float64 as one ``<4 x double>`` value. ``+ - * /``, unary ``-`` and the
  comparisons (giving a ``Mask``, combined with ``| &``) take lanes and floats and are one vector
  instruction each, lowered in the caller's function so they take its fast-math flags: a scalar
  helper (``rotations.quat_mul``...) called with lanes runs its operations in its own order, and
  contracts them as the scalar code does: the same bits, four at a time.
- Width-generic access, so one helper serves a (C,) scratch row (floats) and a (C, 4) scratch
  block (lanes): ``row``, ``set_row``, ``fill``; ``where`` and ``floor`` take floats or lanes.
- Moving lanes to and from frame-major arrays: ``columns`` (four rows' columns, transposed in
  registers), ``store_rows`` (lanes back as rows).
- ``place_four``: the step of a FABRIK pass (``fabrik._reach_through``) on four chains.

Un-jitted, the plain Python bodies run on numpy (4,) arrays.
"""

import math
import operator

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.core.errors import TypingError
from numba.core.typing.templates import AbstractTemplate, infer_global, signature
from numba.extending import intrinsic, lower_builtin, models, overload, register_model

WIDTH = 4  # lanes a value holds (AVX2's four doubles)
TINY = 1e-12  # a distance below this has no direction: +x is taken (FABRIK's, ``fabrik._TINY``)
_VEC = ir.VectorType(ir.DoubleType(), WIDTH)
_MASK = ir.VectorType(ir.IntType(1), WIDTH)


class Lanes(types.Type):
    """Four float64 lanes as one vector value."""

    def __init__(self):
        super().__init__(name="Lanes4")


class Mask(types.Type):
    """Four booleans, a comparison of lanes."""

    def __init__(self):
        super().__init__(name="Mask4")


lanes_t, mask_t = Lanes(), Mask()


@register_model(Lanes)
class _LanesModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _VEC)


@register_model(Mask)
class _MaskModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _MASK)


def _splat(context, builder, typ, value):
    """``value`` of numba type ``typ`` as lanes (a float broadcast)."""
    if isinstance(typ, Lanes):
        return value
    x = builder.insert_element(ir.Constant(_VEC, ir.Undefined), context.cast(builder, value, typ, types.float64),
                               ir.Constant(ir.IntType(32), 0))
    return _shuffle(builder, x, ir.Constant(_VEC, ir.Undefined), [0] * WIDTH)


def _shuffle(builder, a, b, mask):
    return builder.shuffle_vector(a, b, ir.Constant(ir.VectorType(ir.IntType(32), len(mask)), mask))


def _binary(op, result, lower):
    """Type and lower ``op`` on lanes and floats (at least one lanes) as ``lower(builder, a, b)``."""
    @infer_global(op)
    class _Typing(AbstractTemplate):
        def generic(self, args, kws):
            if (len(args) == 2 and any(isinstance(a, Lanes) for a in args)
                    and all(isinstance(a, (Lanes, types.Number)) for a in args)):
                return signature(result, *args)

    def impl(context, builder, sig, args):
        return lower(builder, *(_splat(context, builder, t, v) for t, v in zip(sig.args, args)))

    for sig in ((Lanes, Lanes), (Lanes, types.Number), (types.Number, Lanes)):
        lower_builtin(op, *sig)(impl)


for _op, _name in ((operator.add, "fadd"), (operator.sub, "fsub"), (operator.mul, "fmul"), (operator.truediv, "fdiv")):
    _binary(_op, lanes_t, lambda builder, a, b, _name=_name: getattr(builder, _name)(a, b))
for _op, _pred in ((operator.eq, "=="), (operator.lt, "<"), (operator.le, "<="), (operator.gt, ">"), (operator.ge, ">=")):
    _binary(_op, mask_t, lambda builder, a, b, _pred=_pred: builder.fcmp_ordered(_pred, a, b))


@infer_global(operator.neg)
class _Negate(AbstractTemplate):
    def generic(self, args, kws):
        if len(args) == 1 and isinstance(args[0], Lanes):
            return signature(lanes_t, *args)


@lower_builtin(operator.neg, Lanes)
def _negate(context, builder, sig, args):
    return builder.fneg(args[0])


for _op, _name in ((operator.or_, "or_"), (operator.and_, "and_")):
    @infer_global(_op)
    class _Logic(AbstractTemplate):
        def generic(self, args, kws):
            if len(args) == 2 and all(isinstance(a, Mask) for a in args):
                return signature(mask_t, *args)

    lower_builtin(_op, Mask, Mask)(lambda context, builder, sig, args, _name=_name: getattr(builder, _name)(*args))


def _pointer(context, builder, arraytype, array, index):
    """A ``<4 x double>*`` to ``array[index]`` (``index``: LLVM intp values, one per axis)."""
    a = context.make_array(arraytype)(context, builder, array)
    item = cgutils.get_item_pointer2(context, builder, a.data, cgutils.unpack_tuple(builder, a.shape),
                                     cgutils.unpack_tuple(builder, a.strides), arraytype.layout, index, wraparound=False)
    return builder.bitcast(item, _VEC.as_pointer())


def _intp(context, builder, values, typs):
    return [context.cast(builder, v, t, types.intp) for v, t in zip(values, typs)]


def _is_block(array):
    """A C-contiguous float64 2-d array: a (n, 4) scratch block whose rows are lanes, or rows of columns."""
    return isinstance(array, types.Array) and array.ndim == 2 and array.layout == "C" and array.dtype == types.float64


def row(array, i):
    """Row ``i``: a float of a (n,) array, four lanes of a (n, 4) block."""
    return array[i].copy() if np.ndim(array) == 2 else array[i]


def set_row(array, i, value):
    """``array[i] = value``: a float into a (n,) array, lanes into a (n, 4) block."""
    array[i] = value


def fill(like, value):
    """``value`` as ``row(like, i)`` would give it: a float for a (n,) array, four lanes for a (n, 4) block."""
    return np.full(WIDTH, float(value)) if np.ndim(like) == 2 else float(value)


def where(mask, a, b):
    """``a`` where ``mask``, else ``b``: of floats or of lanes."""
    return np.where(mask, a, b) if np.ndim(mask) else (a if mask else b)


def floor(x):
    """The floor of a float or of lanes."""
    return np.floor(x)


def columns(array, rows, c):
    """Columns ``c .. c + 3`` of ``rows`` (four row indices) of ``array`` (F, C): four lanes, lane ``l``
    of the ``a``-th from ``array[rows[l], c + a]`` (a 4 x 4 block transposed in registers)."""
    return tuple(np.array([array[r, c + a] for r in rows]) for a in range(WIDTH))


def store_rows(array, n, m, k, values):
    """``array[n + l, k, a] = values[a][l]`` for the first ``m`` lanes ``l``: lanes back as rows of
    ``array`` (N, K, A), ``values`` a tuple of A = 3 or 4 lanes."""
    for lane in range(m):
        for a in range(len(values)):
            array[n + lane, k, a] = values[a][lane]


@intrinsic
def _load_row(typingctx, array, i):
    def codegen(context, builder, sig, args):
        zero = ir.Constant(cgutils.intp_t, 0)
        return builder.load(_pointer(context, builder, sig.args[0], args[0], _intp(context, builder, args[1:], sig.args[1:]) + [zero]), align=8)
    return lanes_t(array, i), codegen


@intrinsic
def _store_row(typingctx, array, i, value):
    def codegen(context, builder, sig, args):
        zero = ir.Constant(cgutils.intp_t, 0)
        builder.store(_splat(context, builder, sig.args[2], args[2]),
                      _pointer(context, builder, sig.args[0], args[0], _intp(context, builder, args[1:2], sig.args[1:2]) + [zero]), align=8)
        return context.get_dummy_value()
    return types.void(array, i, value), codegen


@intrinsic
def _splat_ir(typingctx, value):
    def codegen(context, builder, sig, args):
        return _splat(context, builder, sig.args[0], args[0])
    return lanes_t(value), codegen


@intrinsic
def _where_ir(typingctx, mask, a, b):
    lanes = isinstance(mask, Mask)

    def codegen(context, builder, sig, args):
        if lanes:
            a, b = (_splat(context, builder, t, v) for t, v in zip(sig.args[1:], args[1:]))
        else:
            a, b = (context.cast(builder, v, t, types.float64) for t, v in zip(sig.args[1:], args[1:]))
        return builder.select(args[0], a, b)
    return (lanes_t if lanes else types.float64)(mask, a, b), codegen


@intrinsic
def _floor_ir(typingctx, x):
    def codegen(context, builder, sig, args):
        floor = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_VEC, [_VEC]), "llvm.floor.v4f64")
        return builder.call(floor, [args[0]])
    return lanes_t(x), codegen


def _transpose(builder, vecs):
    """Four lanes values as the rows of a 4 x 4 block, transposed: lane ``l`` of result ``a`` is lane ``a`` of ``vecs[l]``."""
    t0, t1 = _shuffle(builder, vecs[0], vecs[1], [0, 4, 2, 6]), _shuffle(builder, vecs[0], vecs[1], [1, 5, 3, 7])
    t2, t3 = _shuffle(builder, vecs[2], vecs[3], [0, 4, 2, 6]), _shuffle(builder, vecs[2], vecs[3], [1, 5, 3, 7])
    return [_shuffle(builder, t0, t2, [0, 1, 4, 5]), _shuffle(builder, t1, t3, [0, 1, 4, 5]),
            _shuffle(builder, t0, t2, [2, 3, 6, 7]), _shuffle(builder, t1, t3, [2, 3, 6, 7])]


@intrinsic
def _columns_ir(typingctx, array, rows, c):
    if not (_is_block(array)
            and isinstance(rows, types.UniTuple) and rows.count == WIDTH and isinstance(rows.dtype, types.Integer)):
        raise TypingError("columns takes a C-contiguous float64 (F, C) array and a tuple of four row indices")

    def codegen(context, builder, sig, args):
        c = context.cast(builder, args[2], sig.args[2], types.intp)
        loaded = [builder.load(_pointer(context, builder, sig.args[0], args[0], [r, c]), align=8)
                  for r in _intp(context, builder, cgutils.unpack_tuple(builder, args[1]), [rows.dtype] * WIDTH)]
        return context.make_tuple(builder, sig.return_type, _transpose(builder, loaded))
    return types.UniTuple(lanes_t, WIDTH)(array, rows, c), codegen


@intrinsic
def _store_rows_ir(typingctx, array, n, m, k, values):
    if not (isinstance(array, types.Array) and array.ndim == 3 and array.layout == "C" and array.dtype == types.float64
            and isinstance(values, types.UniTuple) and isinstance(values.dtype, Lanes) and values.count in (3, 4)):
        raise TypingError("store_rows takes a C-contiguous float64 (N, K, A) array and a tuple of 3 or 4 lanes")

    def codegen(context, builder, sig, args):
        n, m, k = _intp(context, builder, args[1:4], sig.args[1:4])
        vecs = list(cgutils.unpack_tuple(builder, args[4]))
        rows = _transpose(builder, vecs + [ir.Constant(_VEC, ir.Undefined)] * (WIDTH - len(vecs)))
        zero, two = ir.Constant(cgutils.intp_t, 0), ir.VectorType(ir.DoubleType(), 2)
        for index, r in enumerate(rows):
            lane = ir.Constant(cgutils.intp_t, index)
            with builder.if_then(builder.icmp_signed("<", lane, m), likely=True):
                at = _pointer(context, builder, sig.args[0], args[0], [builder.add(n, lane), k, zero])
                if len(vecs) == WIDTH:
                    builder.store(r, at, align=8)
                else:  # three: two and one (a fourth would land on the next row, perhaps written already)
                    at = builder.bitcast(at, ir.DoubleType().as_pointer())
                    builder.store(_shuffle(builder, r, r, [0, 1]), builder.bitcast(at, two.as_pointer()), align=8)
                    builder.store(builder.extract_element(r, ir.Constant(ir.IntType(32), 2)),
                                  builder.gep(at, [ir.Constant(cgutils.intp_t, 2)]), align=8)
        return context.get_dummy_value()
    return types.void(array, n, m, k, values), codegen


@overload(row, inline="always")
def _row_jit(array, i):
    if _is_block(array):
        return lambda array, i: _load_row(array, i)
    return lambda array, i: array[i]


@overload(set_row, inline="always")
def _set_row_jit(array, i, value):
    if _is_block(array):
        return lambda array, i, value: _store_row(array, i, value)

    def impl(array, i, value):
        array[i] = value
    return impl


@overload(fill, inline="always")
def _fill_jit(like, value):
    if _is_block(like):
        return lambda like, value: _splat_ir(value)
    return lambda like, value: float(value)


@overload(where, inline="always")
def _where_jit(mask, a, b):  # (a select either way: inlined, ``a if mask else b`` set off numba's scope check)
    return lambda mask, a, b: _where_ir(mask, a, b)


@overload(floor, inline="always")
def _floor_jit(x):
    if isinstance(x, Lanes):
        return lambda x: _floor_ir(x)
    return lambda x: np.floor(x)


@overload(columns, inline="always")
def _columns_jit(array, rows, c):
    return lambda array, rows, c: _columns_ir(array, rows, c)


@overload(store_rows, inline="always")
def _store_rows_jit(array, n, m, k, values):
    return lambda array, n, m, k, values: _store_rows_ir(array, n, m, k, values)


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
        i, j, k, lane = _intp(context, builder, args[2:], signature.args[2:])

        def constant(c):
            return ir.Constant(_VEC, [c] * 4)

        def at(a, index):  # a <4 x double>* into argument a (0: points, 1: lengths)
            return _pointer(context, builder, signature.args[a], args[a], index)

        axes = [ir.Constant(cgutils.intp_t, a) for a in range(3)]
        placed = [builder.load(at(0, [j, a, lane]), align=8) for a in axes]
        targets = [at(0, [i, a, lane]) for a in axes]
        d = [builder.fsub(builder.load(t, align=8), p) for t, p in zip(targets, placed)]
        square = builder.fadd(builder.fadd(builder.fmul(d[0], d[0]), builder.fmul(d[1], d[1])), builder.fmul(d[2], d[2]))
        sqrt = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_VEC, [_VEC]), "llvm.sqrt.v4f64")
        r = builder.call(sqrt, [square])
        tiny = builder.fcmp_ordered("<", r, constant(TINY))
        d = [builder.select(tiny, constant(c), v) for c, v in zip((1.0, 0.0, 0.0), d)]
        s = builder.fdiv(builder.load(at(1, [k, lane]), align=8), builder.select(tiny, constant(1.0), r))
        for t, p, v in zip(targets, placed, d):
            builder.store(builder.fadd(p, builder.fmul(v, s)), t, align=8)
        return context.get_dummy_value()

    return types.void(points, lengths, i, j, k, lane), codegen


@overload(place_four, inline="always")
def _place_four_jit(points, lengths, i, j, k, lane):
    def impl(points, lengths, i, j, k, lane):
        _place_four_ir(points, lengths, i, j, k, lane)
    return impl
