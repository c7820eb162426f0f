"""float64 values as their shortest round-trip text, the text Python's ``repr`` gives, and BVH
frame rows of it, written in parallel blocks.

Digits: Ryu (Adams 2018), the shortest decimal that reads back to the same double and, of those,
the nearest to it (ties to an even last digit): the digits of ``repr`` (Gay's ``dtoa``, mode 0).
Layout as ``repr``: positional when the decimal point falls within 16 digits of the first digit
and at most 3 zeros behind it (``0.0001``, ``-1234.5``), else ``d.ddde+XX`` (``1e-05``,
``1.5e+16``, ``5e-324``); ``nan``, ``inf``, ``-inf``. Integral values lose ``repr``'s ``.0``
(``1``, ``-0``, ``1e+16`` stays), the BVH writer's spelling.

Most values of motion capture have a few decimals: those with at most eight and between 1e-4 and
2**25 are written by ``_put_eight_decimals`` (one multiply and one division to prove it, the digits eight at a
time in a uint64, stored with one unaligned write, ``store8``); ``few_decimals`` finds the digits of
the other short ones the same way, Ryu does the rest. The 128-bit products Ryu needs are LLVM's
(``mul_shift``).
"""

import numpy as np
from llvmlite import ir
from numba import types
from numba.cpython.unsafe.numbers import leading_zeros as _ctlz
from numba.extending import intrinsic, overload

from .jit import exact_kernel, prange

VALUE_BYTES = 25  # the longest value's text (``-2.2250738585072014e-308``: 24; no write reaches further) and its separator


def _tables():
    """Ryu's 125-bit multipliers as (low, high) uint64 pairs: ``2**k // 5**q + 1`` (``k`` the bit
    length of ``5**q`` + 124) for ``q < 342`` (positive binary exponents) and ``5**i`` cut to its top 125 bits for ``i < 326``."""
    inv, pow5 = [], []
    for q in range(342):
        p = 5**q
        v = (1 << (p.bit_length() - 1 + 125)) // p + 1
        inv.append((v & (2**64 - 1), v >> 64))
    for i in range(326):
        p = 5**i
        shift = p.bit_length() - 125
        v = p >> shift if shift >= 0 else p << -shift
        pow5.append((v & (2**64 - 1), v >> 64))
    return np.array(inv, np.uint64), np.array(pow5, np.uint64)


_POW5_INV, _POW5 = _tables()
_POW10 = np.array([10**k for k in range(20)], np.uint64)
_POW10_F = np.array([10.0**k for k in range(23)])  # all exact in float64
_PAIRS = np.frombuffer("".join(f"{k:02d}" for k in range(100)).encode(), np.uint8).copy()  # "00" .. "99"
_ONE = np.uint64(1)
_ZERO = np.uint64(0)
_FIVE = np.uint64(5)
_TEN = np.uint64(10)
_HUNDRED = np.uint64(100)
_MANTISSA = np.uint64((1 << 52) - 1)
# Divisors as constants: a division by one compiles to a multiply (by an array's element, to a divide).
_E4, _E8, _E9, _E16 = np.uint64(10**4), np.uint64(10**8), np.uint64(10**9), np.uint64(10**16)
_ASCII_ZEROS = np.uint64(0x3030303030303030)  # b"00000000"
_U8, _U10, _U16, _U20, _U32, _U103, _U10486 = (np.uint64(k) for k in (8, 10, 16, 20, 32, 103, 10486))
_LOW7_2X32, _LOW4_4X16 = np.uint64(0x7F0000007F), np.uint64(0x000F000F000F000F)


def mul_shift(m, lo_mul, hi_mul, j):
    """``(m * mul) >> j`` for a 125-bit ``mul = hi_mul * 2**64 + lo_mul``, ``m`` below 2**55 and
    ``64 < j < 128`` (Ryu's ``mulShift64``): uint64. Compiled, one 128-bit multiply."""
    return np.uint64((int(m) * (int(hi_mul) << 64 | int(lo_mul))) >> int(j))


@intrinsic
def _mul_shift_128(typingctx, m, lo_mul, hi_mul, j):
    def codegen(context, builder, signature, args):
        m, lo_mul, hi_mul, j = (builder.zext(a, ir.IntType(128)) for a in args)
        product = builder.add(builder.lshr(builder.mul(m, lo_mul), ir.Constant(ir.IntType(128), 64)), builder.mul(m, hi_mul))
        return builder.trunc(builder.lshr(product, builder.sub(j, ir.Constant(ir.IntType(128), 64))), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64, types.uint64, types.int64), codegen


@overload(mul_shift, jit_options={"cache": True, "nogil": True})
def _mul_shift(m, lo_mul, hi_mul, j):
    return lambda m, lo_mul, hi_mul, j: _mul_shift_128(m, lo_mul, hi_mul, j)


def store8(buf, p, word):
    """The 8 bytes of the uint64 ``word``, least significant first, at ``buf[p:p + 8]`` (uint8).
    Compiled, one unaligned store."""
    buf[p:p + 8] = np.frombuffer(np.array(word, "<u8").tobytes(), np.uint8)


@intrinsic
def _store8_unaligned(typingctx, buf, p, word):
    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        builder.store(args[2], builder.bitcast(builder.gep(data, [args[1]]), ir.IntType(64).as_pointer()), align=1)
        return context.get_dummy_value()

    return types.void(buf, types.int64, types.uint64), codegen


@overload(store8, jit_options={"cache": True, "nogil": True})
def _store8(buf, p, word):
    return lambda buf, p, word: _store8_unaligned(buf, p, word)


def leading_zeros(v):
    """Leading zero bits of the uint64 ``v`` (64 for 0). Compiled, one ``lzcnt``."""
    return 64 - int(v).bit_length()


@overload(leading_zeros, jit_options={"cache": True, "nogil": True})
def _leading_zeros(v):
    return lambda v: np.int64(_ctlz(v))


@exact_kernel
def _pow5_factor(v):
    """How many times 5 divides ``v`` (> 0)."""
    count = 0
    while v % _FIVE == _ZERO:
        v //= _FIVE
        count += 1
    return count


@exact_kernel(inline=True)
def _drop(vr, vp, vm, removed, round_up, n, scale):
    """Ryu's digit removal, ``n`` digits (``scale = 10**n``) at a time, if the interval
    ``(vm, vp]`` still holds a number with them dropped: whether the last dropped rounds up."""
    if vp // scale > vm // scale:
        return vr // scale, vp // scale, vm // scale, removed + n, vr % scale >= scale // np.uint64(2)
    return vr, vp, vm, removed, round_up


@exact_kernel(inline=True)
def _drop_one(vr, vp, vm, last, vr_trailing_zeros, removed):
    """Ryu's general case: one digit dropped from ``vr``, ``vp`` and ``vm``; ``last`` the digit
    dropped from ``vr``, ``vr_trailing_zeros`` whether every digit dropped before it was 0."""
    return vr // _TEN, vp // _TEN, vm // _TEN, vr % _TEN, vr_trailing_zeros & (last == _ZERO), removed + 1


@exact_kernel(inline=True)
def _strip(n, power, zeros, scale):
    """``n * 10**power`` with ``zeros`` trailing zeros (``scale = 10**zeros``) taken off ``n`` if it has them."""
    if n % scale == _ZERO:
        return n // scale, power + zeros
    return n, power


@exact_kernel
def few_decimals(x, exponent):
    """``shortest(...)`` of the positive double ``x`` (biased binary ``exponent``) when its text
    needs at most ``d`` decimals, ``d`` the most with ``10**-d`` above its ulp (1 <= d <= 22:
    ``6e-8 <= x < 5.6e14``): ``n = round(x * 10**d)`` is then the only multiple of ``10**-d``
    that can read back to ``x``, and so the shortest text if it does (``n / 10**d == x``, one
    correctly rounded IEEE division of exact operands). Else ``(0, 0)``: Ryu decides."""
    e = exponent - 1023
    if e > 48 or e < -24:
        return _ZERO, 0
    d = ((52 - e) * 78913) >> 18
    y = np.rint(x * _POW10_F[d])
    if y / _POW10_F[d] != x:
        return _ZERO, 0
    n = np.uint64(y)
    power = -d
    n, power = _strip(n, power, 16, _E16)
    n, power = _strip(n, power, 8, _E8)
    n, power = _strip(n, power, 4, _E4)
    n, power = _strip(n, power, 2, _HUNDRED)
    return _strip(n, power, 1, _TEN)


@exact_kernel
def shortest(mantissa, exponent):
    """The shortest round-trip decimal ``digits * 10**power`` of the positive double with IEEE
    fields ``mantissa`` (52 bits, uint64) and biased ``exponent`` (1..2046 or 0: subnormal), not
    zero: ``(digits uint64, power int)``."""
    if exponent == 0:
        e2 = 1 - 1023 - 52 - 2
        m2 = mantissa
    else:
        e2 = exponent - 1023 - 52 - 2
        m2 = (_ONE << np.uint64(52)) | mantissa
    accept_bounds = (m2 & _ONE) == _ZERO
    mv = np.uint64(4) * m2
    mm_shift = np.uint64(1) if (mantissa != _ZERO or exponent <= 1) else np.uint64(0)
    mp = mv + np.uint64(2)
    mm = mv - _ONE - mm_shift
    vm_trailing_zeros = False
    vr_trailing_zeros = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)
        e10 = q
        k = 125 + ((q * 1217359) >> 19)  # 125 + the bit length of 5**q, less 1
        i = -e2 + q + k
        lo, hi = _POW5_INV[q, 0], _POW5_INV[q, 1]
        vr, vp, vm = mul_shift(mv, lo, hi, i), mul_shift(mp, lo, hi, i), mul_shift(mm, lo, hi, i)
        if q <= 21:
            if mv % _FIVE == _ZERO:
                vr_trailing_zeros = _pow5_factor(mv) >= q
            elif accept_bounds:
                vm_trailing_zeros = _pow5_factor(mm) >= q
            elif _pow5_factor(mp) >= q:
                vp -= _ONE
    else:
        q = ((-e2 * 732923) >> 20) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        k = ((i * 1217359) >> 19) + 1 - 125
        j = q - k
        lo, hi = _POW5[i, 0], _POW5[i, 1]
        vr, vp, vm = mul_shift(mv, lo, hi, j), mul_shift(mp, lo, hi, j), mul_shift(mm, lo, hi, j)
        if q <= 1:
            vr_trailing_zeros = True
            if accept_bounds:
                vm_trailing_zeros = mm_shift == _ONE
            else:
                vp -= _ONE
        elif q < 63:
            vr_trailing_zeros = (mv & ((_ONE << np.uint64(q)) - _ONE)) == _ZERO
    removed = 0
    if vm_trailing_zeros or vr_trailing_zeros:  # the rare general case
        last = _ZERO
        while vp // _TEN > vm // _TEN:
            vm_trailing_zeros &= vm % _TEN == _ZERO
            vr, vp, vm, last, vr_trailing_zeros, removed = _drop_one(vr, vp, vm, last, vr_trailing_zeros, removed)
        if vm_trailing_zeros:
            while vm % _TEN == _ZERO:
                vr, vp, vm, last, vr_trailing_zeros, removed = _drop_one(vr, vp, vm, last, vr_trailing_zeros, removed)
        if vr_trailing_zeros and last == _FIVE and vr % np.uint64(2) == _ZERO:
            last = np.uint64(4)  # exactly halfway: round to even
        if (vr == vm and (not accept_bounds or not vm_trailing_zeros)) or last >= _FIVE:
            vr += _ONE
    else:  # the common case: the last digit dropped rounds
        round_up = False
        vr, vp, vm, removed, round_up = _drop(vr, vp, vm, removed, round_up, 16, _E16)
        vr, vp, vm, removed, round_up = _drop(vr, vp, vm, removed, round_up, 8, _E8)
        vr, vp, vm, removed, round_up = _drop(vr, vp, vm, removed, round_up, 4, _E4)
        vr, vp, vm, removed, round_up = _drop(vr, vp, vm, removed, round_up, 2, _HUNDRED)
        vr, vp, vm, removed, round_up = _drop(vr, vp, vm, removed, round_up, 1, _TEN)
        if vr == vm or round_up:
            vr += _ONE
    return vr, e10 + removed


@exact_kernel(inline=True)
def _put_digits(buf, p, v, n):
    """The ``n`` (1..17) decimal digits of ``v`` at ``buf[p:p + n]``; the position after them.
    Branch-free: 17 digits are written (``v`` scaled to them), so ``buf`` needs 17 bytes from ``p``."""
    v *= _POW10[17 - n]
    high = v // _E9  # 8 digits
    low = v - high * _E9  # 9 digits
    buf[p + 16] = np.uint64(48) + low % _TEN
    low //= _TEN
    for t in range(3, -1, -1):
        hp, lp = np.int64(high % _HUNDRED) * 2, np.int64(low % _HUNDRED) * 2
        high //= _HUNDRED
        low //= _HUNDRED
        buf[p + 2 * t], buf[p + 2 * t + 1] = _PAIRS[hp], _PAIRS[hp + 1]
        buf[p + 8 + 2 * t], buf[p + 9 + 2 * t] = _PAIRS[lp], _PAIRS[lp + 1]
    return p + n


@exact_kernel(inline=True)
def _eight_digits(n):
    """The 8 decimal digits of ``n`` (uint64 < 10**8, leading zeros included) one a byte of a uint64,
    the first in the lowest byte (as they go in memory), not yet ASCII: SWAR, no division."""
    merged = n // _E4 | (n % _E4) << _U32  # two 32-bit lanes of 4 digits
    high = ((merged * _U10486) >> _U20) & _LOW7_2X32  # each lane // 100
    pairs = ((merged - _HUNDRED * high) << _U16) + high  # four 16-bit lanes of 2 digits
    tens = ((pairs * _U103) >> _U10) & _LOW4_4X16  # each lane // 10
    return tens + ((pairs - _TEN * tens) << _U8)


@exact_kernel(inline=True)
def _put_eight_decimals(buf, p, x):
    """The text of ``x`` (> 0) at ``buf[p:]`` (at most 17 bytes; 18 written) when it has at most
    eight decimals and ``1e-4 <= x < 2**25``: the position after it, else -1 (then nothing that
    counts is written). ``n = round(x * 10**8)`` is then the only multiple of ``10**-8`` that can
    read back to ``x`` (its ulp is below 4e-9), and its text the shortest if it does
    (``n / 10**8 == x``, one correctly rounded division of exact operands); ``repr`` writes such
    values positionally."""
    if not (1e-4 <= x < 33554432.0):
        return -1
    y = np.rint(x * 1e8)
    if y / 1e8 != x:
        return -1
    n = np.uint64(y)
    whole = n // _E8
    fraction = n - whole * _E8
    k = 1
    for t in range(1, 8):
        k += whole >= _POW10[t]
    store8(buf, p, (_eight_digits(whole) >> np.uint64(8 * (8 - k))) + _ASCII_ZEROS)
    p += k
    if fraction == _ZERO:
        return p
    buf[p] = 46
    decimals = _eight_digits(fraction)
    store8(buf, p + 1, decimals + _ASCII_ZEROS)
    return p + 9 - leading_zeros(decimals) // 8


@exact_kernel(inline=True)
def put_value(buf, p, value, bits):
    """The text of ``value`` (float64; ``bits``: its IEEE bits, uint64) at ``buf[p:]`` (at most
    24 bytes); the position after it."""
    exponent = np.int64((bits >> np.uint64(52)) & np.uint64(0x7FF))
    mantissa = bits & _MANTISSA
    if exponent == 0x7FF:
        if mantissa != _ZERO:
            buf[p], buf[p + 1], buf[p + 2] = 110, 97, 110  # nan
            return p + 3
        if bits >> np.uint64(63):
            buf[p] = 45
            p += 1
        buf[p], buf[p + 1], buf[p + 2] = 105, 110, 102  # inf
        return p + 3
    buf[p] = 45  # kept for negative values
    p += np.int64(bits >> np.uint64(63))
    if exponent == 0 and mantissa == _ZERO:
        buf[p] = 48
        return p + 1
    end = _put_eight_decimals(buf, p, abs(value))
    if end >= 0:
        return end
    digits, power = few_decimals(abs(value), exponent)
    if digits == _ZERO:
        digits, power = shortest(mantissa, exponent)
    n = 1
    for k in range(1, 17):
        n += digits >= _POW10[k]
    point = n + power  # digits before the decimal point (<= 0: zeros after it)
    if point <= 0 and point > -4:
        buf[p], buf[p + 1] = 48, 46
        p += 2
        for _ in range(-point):
            buf[p] = 48
            p += 1
        return _put_digits(buf, p, digits, n)
    if n <= point <= 16:
        p = _put_digits(buf, p, digits, n)
        for _ in range(point - n):
            buf[p] = 48
            p += 1
        return p
    # the digits one place on, then those before the point moved back in front of it
    head = point if 0 < point <= 16 else 1
    end = _put_digits(buf, p + 1, digits, n)
    for k in range(head):
        buf[p + k] = buf[p + k + 1]
    if head == n:  # one digit, exponent form
        end -= 1
    else:
        buf[p + head] = 46
    if head == point:
        return end
    p = end
    e = point - 1
    buf[p] = 101
    buf[p + 1] = 45 if e < 0 else 43
    e = abs(e)
    if e >= 100:
        buf[p + 2] = 48 + e // 100
        p += 1
    buf[p + 2], buf[p + 3] = _PAIRS[2 * (e % 100)], _PAIRS[2 * (e % 100) + 1]
    return p + 4


@exact_kernel
def count_outside(values, limit):
    """How many of ``values`` (R, C) float64 are NaN or beyond ``+-limit`` (the writer's refusals),
    in one pass."""
    count = 0
    for r in range(values.shape[0]):
        for c in range(values.shape[1]):
            count += not abs(values[r, c]) <= limit
    return count


@exact_kernel(parallel=True)
def format_rows(out, ends, values, rows_per_block):
    """BVH frame rows: ``values (R, C)`` float64, C-contiguous, as text, values
    separated by a space, each row ending in LF. Block ``b`` (rows ``[b * rows_per_block, ...)``)
    goes to ``out[b, :ends[b]]``; ``out (B, >= rows_per_block * (C * VALUE_BYTES + 1))`` uint8,
    ``B = ceil(R / rows_per_block)``; ``ends (B,)`` int64."""
    n_rows, n_cols = values.shape
    bits = values.view(np.uint64)
    for b in prange(out.shape[0]):
        buf = out[b]
        p = 0
        for r in range(b * rows_per_block, min(n_rows, (b + 1) * rows_per_block)):
            for c in range(n_cols):
                if c:
                    buf[p] = 32
                    p += 1
                p = put_value(buf, p, values[r, c], bits[r, c])
            buf[p] = 10
            p += 1
        ends[b] = p
