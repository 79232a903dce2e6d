"""numpy's single-precision standard normals, drawn by compiled code: the same numbers.

A sensor channel's noise is ``np.random.default_rng(seed).standard_normal(n,
dtype=np.float32)`` (:func:`rotorsmc.sensing.channel_draws`; the reference model draws them
so). numpy makes them at ~15 ns each through a function pointer per 32-bit word; a motion-capture
run draws half a million. :class:`NormalStream` makes the same values here with the generator
inlined: numpy's PCG64 (a 128-bit LCG with the XSL-RR output, its 64-bit outputs split into
two 32-bit words, low word first) and its float32 ziggurat (256 levels: 8 bits of the word
pick the level, one the sign, 23 the abscissa), whose tables numba ships for its own copy of
numpy's generators (``numba.np.random._constants``).

Equal to numpy's, bit for bit, wherever :func:`agrees_with_numpy` holds: it is checked once
per process (65 536 draws of one seed, the ziggurat's wedge and tail branches included) before
the first stream is made, and where it fails (a numpy or numba whose generator or tables
differ) every stream falls back to numpy's own generator. tests/test_normals.py pins the two
over seeds, counts and splits.
"""

from __future__ import annotations

import functools

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.extending import intrinsic

try:  # numba's copies of numpy's ziggurat tables (numpy keeps them in C)
    from numba.np.random._constants import (
        fi_double,
        fi_float,
        ki_double,
        ki_float,
        wi_double,
        wi_float,
    )
except ImportError:  # pragma: no cover - a numba without them: numpy draws everything
    fi_float = ki_float = wi_float = fi_double = ki_double = wi_double = None

_MASK64 = (1 << 64) - 1
# numpy's PCG64 multiplier (pcg64.h: PCG_DEFAULT_MULTIPLIER_128), as its two 64-bit halves
_MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341
_M_HIGH = np.uint64(_MULTIPLIER >> 64)
_M_LOW = np.uint64(_MULTIPLIER & _MASK64)
_ZIGGURAT_R = np.float32(3.6541528853610088)  # the base strip's right edge
_ZIGGURAT_INV_R = np.float32(0.27366123732975828)
_ZIGGURAT_R_DOUBLE = 3.6541528853610088
_ZIGGURAT_INV_R_DOUBLE = 0.27366123732975828

# A stream's state: the LCG state and increment (high, low halves), whether a 32-bit word is
# kept from the last 64-bit output, and that word (numpy's has_uint32 / uinteger).
ST_HIGH, ST_LOW, ST_INC_HIGH, ST_INC_LOW, ST_HAS_WORD, ST_WORD = range(6)
STATE_SIZE = 6


@intrinsic
def _mul_high(typingctx, a, b):
    """The high 64 bits of the 128-bit product of two uint64 (one ``mul`` on x86-64)."""
    sig = types.uint64(types.uint64, types.uint64)

    def codegen(context, builder, signature, operands):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(operands[0], wide), builder.zext(operands[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return sig, codegen


@njit(cache=True, _nrt=False, inline="always")
def _advance(high, low, inc_high, inc_low):
    """One PCG64 step, state · multiplier + increment (mod 2¹²⁸), and its 64-bit output
    (XSL-RR: the halves' xor rotated right by the state's top 6 bits)."""
    new_low = low * _M_LOW
    new_high = _mul_high(low, _M_LOW) + low * _M_HIGH + high * _M_LOW
    low = new_low + inc_low
    high = new_high + inc_high + (np.uint64(1) if low < new_low else np.uint64(0))
    word = high ^ low
    turn = high >> np.uint64(58)
    return high, low, (word >> turn) | (word << ((np.uint64(64) - turn) & np.uint64(63)))


@njit(cache=True, _nrt=False, inline="always")
def _next_word(state):
    """The stream's next 32-bit word (numpy's pcg64_next32)."""
    if state[ST_HAS_WORD] != 0:
        state[ST_HAS_WORD] = 0
        return np.uint32(state[ST_WORD])
    high, low, out = _advance(state[ST_HIGH], state[ST_LOW], state[ST_INC_HIGH], state[ST_INC_LOW])
    state[ST_HIGH] = high
    state[ST_LOW] = low
    state[ST_HAS_WORD] = 1
    state[ST_WORD] = out >> np.uint64(32)
    return np.uint32(out & np.uint64(0xFFFFFFFF))


@njit(cache=True, _nrt=False, inline="always")
def _next_float(state):
    """A float32 uniform on [0, 1) from the top 24 bits of a word (numpy's next_float)."""
    return np.float32((_next_word(state) >> np.uint32(8)) * np.float32(1.0 / 16777216.0))


@njit(cache=True, _nrt=False)
def _rejected(state, word, x, levels_f):
    """The ziggurat's rare branches for a word whose abscissa fell outside its level's box
    (~1 % of draws): the base strip's tail, else the wedge test. Returns (accepted, value)."""
    level = word & np.uint32(0xFF)
    if level == 0:
        while True:
            xx = np.float32(-_ZIGGURAT_INV_R * np.log1p(-_next_float(state)))
            yy = np.float32(-np.log1p(-_next_float(state)))
            if np.float32(yy + yy) > np.float32(xx * xx):
                tail = np.float32(_ZIGGURAT_R + xx)
                return True, -tail if (word >> np.uint32(17)) & np.uint32(1) else tail
    wedge = (levels_f[level - 1] - levels_f[level]) * _next_float(state) + levels_f[level]
    return wedge < np.float32(np.exp(-np.float32(0.5) * x * x)), x


@njit(cache=True, _nrt=False)
def fill_normals(state, out, widths, bounds, levels_f):
    """Fill ``out`` (float32 or float64) with the stream's next ``out.size`` standard normals
    (numpy's random_standard_normal_f, its float32 values); ``state`` advances. The common
    case (~99 %: the abscissa inside its level's box) stays in this loop with the generator's
    state in registers."""
    high, low = state[ST_HIGH], state[ST_LOW]
    inc_high, inc_low = state[ST_INC_HIGH], state[ST_INC_LOW]
    has_word, kept = state[ST_HAS_WORD], state[ST_WORD]
    i = 0
    n = out.size
    while i < n:
        if has_word != 0:
            has_word = np.uint64(0)
            word = np.uint32(kept)
        else:
            high, low, full = _advance(high, low, inc_high, inc_low)
            has_word = np.uint64(1)
            kept = full >> np.uint64(32)
            word = np.uint32(full & np.uint64(0xFFFFFFFF))
        level = word & np.uint32(0xFF)
        abscissa = (word >> np.uint32(9)) & np.uint32(0x007FFFFF)
        # The sign without a branch (a coin toss: half such branches mispredict, which made
        # this loop 1.6 x slower); a product with ±1 is exact, -0.0 included.
        sign = np.float32(1.0) - np.float32(2.0) * np.float32((word >> np.uint32(8)) & np.uint32(1))
        x = np.float32(np.float32(abscissa) * widths[level]) * sign
        if abscissa < bounds[level]:
            out[i] = x
            i += 1
            continue
        state[ST_HIGH], state[ST_LOW] = high, low
        state[ST_HAS_WORD], state[ST_WORD] = has_word, kept
        accepted, value = _rejected(state, word, x, levels_f)
        if accepted:
            out[i] = value
            i += 1
        high, low = state[ST_HIGH], state[ST_LOW]
        has_word, kept = state[ST_HAS_WORD], state[ST_WORD]
    state[ST_HIGH], state[ST_LOW] = high, low
    state[ST_HAS_WORD], state[ST_WORD] = has_word, kept


@njit(cache=True, _nrt=False, inline="always")
def _next_double(state):
    """A float64 uniform on [0, 1) from the top 53 bits of a 64-bit output (numpy's
    next_double; a kept 32-bit word stays kept, as in numpy)."""
    high, low, out = _advance(state[ST_HIGH], state[ST_LOW], state[ST_INC_HIGH], state[ST_INC_LOW])
    state[ST_HIGH] = high
    state[ST_LOW] = low
    return (out >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, _nrt=False)
def _rejected_double(state, r, x, levels_f):
    """The float64 ziggurat's rare branches (as :func:`_rejected`): (accepted, value)."""
    level = r & np.uint64(0xFF)
    if level == 0:
        rabs = (r >> np.uint64(9)) & np.uint64(0x000FFFFFFFFFFFFF)
        while True:
            xx = -_ZIGGURAT_INV_R_DOUBLE * np.log1p(-_next_double(state))
            yy = -np.log1p(-_next_double(state))
            if yy + yy > xx * xx:
                tail = _ZIGGURAT_R_DOUBLE + xx
                return True, -tail if (rabs >> np.uint64(8)) & np.uint64(1) else tail
    wedge = (levels_f[level - 1] - levels_f[level]) * _next_double(state) + levels_f[level]
    return wedge < np.exp(-0.5 * x * x), x


@njit(cache=True, _nrt=False)
def fill_normals_double(state, out, widths, bounds, levels_f):
    """Fill ``out`` (float64) with the stream's next standard normals in double precision
    (numpy's random_standard_normal: a 64-bit output per draw, 8 bits the level, one the
    sign, 52 the abscissa); ``state`` advances, a kept 32-bit word untouched."""
    high, low = state[ST_HIGH], state[ST_LOW]
    inc_high, inc_low = state[ST_INC_HIGH], state[ST_INC_LOW]
    i = 0
    n = out.size
    while i < n:
        high, low, r = _advance(high, low, inc_high, inc_low)
        level = r & np.uint64(0xFF)
        abscissa = (r >> np.uint64(9)) & np.uint64(0x000FFFFFFFFFFFFF)
        sign = 1.0 - 2.0 * np.float64((r >> np.uint64(8)) & np.uint64(1))  # exact, as above
        x = np.float64(abscissa) * widths[level] * sign
        if abscissa < bounds[level]:
            out[i] = x
            i += 1
            continue
        state[ST_HIGH], state[ST_LOW] = high, low
        accepted, value = _rejected_double(state, r, x, levels_f)
        if accepted:
            out[i] = value
            i += 1
        high, low = state[ST_HIGH], state[ST_LOW]
    state[ST_HIGH], state[ST_LOW] = high, low


def _tables(widths, bounds, levels, real: type, whole: type) -> tuple[np.ndarray, ...] | None:
    """A ziggurat's tables as the compiled fills read them: the levels' widths, the bounds of
    their boxes (integers, compared with the abscissa) and the density at each level."""
    if widths is None:
        return None
    return (
        np.asarray(widths, dtype=real),
        np.asarray(bounds, dtype=whole),
        np.asarray(levels, dtype=real),
    )


_TABLES = _tables(wi_float, ki_float, fi_float, np.float32, np.uint32)
_TABLES_DOUBLE = _tables(wi_double, ki_double, fi_double, np.float64, np.uint64)


def pcg64_state(seed: np.random.SeedSequence) -> np.ndarray:
    """The state numpy's ``PCG64(seed)`` starts in, as a stream's (numpy seeds it)."""
    return _state_array(np.random.PCG64(seed).state)


@functools.cache
def agrees_with_numpy() -> bool:
    """Whether the compiled generator gives numpy's draws here (checked once per process on
    65 536 draws, made in two calls)."""
    if _TABLES is None:
        return False
    seed = np.random.SeedSequence(20261225)
    expected = np.random.default_rng(seed).standard_normal(65536, dtype=np.float32)
    state = pcg64_state(seed)
    got = np.empty(65536)  # float64, the sensor tables' type: one signature compiled, not two
    fill_normals(state, got[:1001], *_TABLES)
    fill_normals(state, got[1001:], *_TABLES)
    return bool(np.array_equal(got, expected.astype(np.float64)))


class NormalStream:
    """A generator's float32 standard normals, those of ``np.random.default_rng(seed)``'s
    ``standard_normal(n, dtype=np.float32)`` calls, however many are asked for at a time;
    drawn by :func:`fill_normals` where :func:`agrees_with_numpy`, else by numpy."""

    __slots__ = ("_state", "_numpy")

    def __init__(self, seed: np.random.SeedSequence) -> None:
        if agrees_with_numpy():
            self._state, self._numpy = pcg64_state(seed), None
        else:
            self._state, self._numpy = None, np.random.default_rng(seed)

    def fill(self, out: np.ndarray) -> np.ndarray:
        """``out`` (float32 or float64, contiguous) filled with the next ``out.size`` draws."""
        if self._numpy is not None:
            out[...] = self._numpy.standard_normal(out.size, dtype=np.float32)
        elif out.size:
            fill_normals(self._state, out, *_TABLES)
        return out

    def draw(self, count: int) -> np.ndarray:
        """The next ``count`` draws, float32."""
        return self.fill(np.empty(count, dtype=np.float32))


def _state_array(full: dict) -> np.ndarray:
    """A PCG64 bit generator's ``state`` dict as a stream's state array."""
    value, inc = full["state"]["state"], full["state"]["inc"]
    return np.array(
        [value >> 64, value & _MASK64, inc >> 64, inc & _MASK64, full["has_uint32"],
         full["uinteger"]],
        dtype=np.uint64,
    )  # fmt: skip


def _state_of(generator: np.random.Generator) -> np.ndarray | None:
    """A PCG64 generator's state as a stream's (None for another bit generator)."""
    full = generator.bit_generator.state
    return _state_array(full) if full.get("bit_generator") == "PCG64" else None


def _set_state(generator: np.random.Generator, state: np.ndarray) -> None:
    generator.bit_generator.state = {
        "bit_generator": "PCG64",
        "state": {
            "state": int(state[ST_HIGH]) << 64 | int(state[ST_LOW]),
            "inc": int(state[ST_INC_HIGH]) << 64 | int(state[ST_INC_LOW]),
        },
        "has_uint32": int(state[ST_HAS_WORD]),
        "uinteger": int(state[ST_WORD]),
    }


@functools.cache
def agrees_with_numpy_double() -> bool:
    """:func:`agrees_with_numpy` for the double-precision normals: 65 536 draws of one seed in
    two calls, each through the generator's state and back, then the generator goes on where
    numpy's does."""
    if _TABLES_DOUBLE is None:
        return False
    reference = np.random.default_rng(20261225)
    expected = reference.standard_normal(65536)
    generator = np.random.default_rng(20261225)
    got = np.empty(65536)
    for part in (got[:1001], got[1001:]):
        state = _state_of(generator)
        fill_normals_double(state, part, *_TABLES_DOUBLE)
        _set_state(generator, state)
    return bool(np.array_equal(got, expected)) and generator.random() == reference.random()


def standard_normal_into(generator: np.random.Generator, out: np.ndarray) -> np.ndarray:
    """``out`` (float64, contiguous) filled with ``generator.standard_normal(out.shape)``'s
    numbers, the generator advanced as that call would have: drawn by
    :func:`fill_normals_double` for a PCG64 generator where :func:`agrees_with_numpy_double`,
    else by numpy."""
    state = _state_of(generator) if agrees_with_numpy_double() else None
    if state is None:
        out[...] = generator.standard_normal(out.shape)
    elif out.size:
        fill_normals_double(state, out.reshape(-1), *_TABLES_DOUBLE)
        _set_state(generator, state)
    return out
