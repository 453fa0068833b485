"""The kernel's own sin and cos: the one source that shearer_codegen.libm prints into
shearer_core/_kernel.py (as it is: plain Python that numba also compiles) and into
shearer_core/_dostep.c (translated to C statement for statement).

Why: the platforms' libms differ by an ulp in some arguments (MinGW's x87 code, zig's
Windows libm), and the paper preset is chaotic, so a platform sin moved win64's 30 s
answers by percent. These functions use IEEE double + - * / only, plus operations that
are exact everywhere (comparisons, negation, abs, conversions between integers and
doubles that fit, integer arithmetic): no fma, no libm call, no bit access. So every
platform and compiler that keeps the operations' order (no -ffast-math, -ffp-contract=off)
gives the same bits, and Python, numba and C give the same bits too.

The algorithm and every coefficient are fdlibm's (Sun Microsystems, 1993; the notice
below, as fdlibm asks), as in FreeBSD msun and openlibm (JuliaMath/openlibm, src/):
- k_sin.c / k_cos.c: the minimax polynomials on [-pi/4, pi/4] (S1..S6, C1..C6),
  FreeBSD's form of __kernel_cos (no bit access), error < 1 ulp;
- e_rem_pio2.c, medium arguments (|x| < 2^20 pi/2, so n <= 2^20): Cody-Waite reduction
  with fdlibm's pio2_1, pio2_2, pio2_3, pio2_3t (pi/2 in pieces whose last 21 bits are
  zero but the last's, so n*pio2_k is exact for n < 2^21). fdlibm reads exponents from
  the bits to decide whether its 2nd and 3rd rounds are needed; here both are always
  taken, as exact two-sums (Knuth's TwoSum), which is at least as accurate and needs no
  bits;
- k_rem_pio2.c, large arguments (up to DBL_MAX): __kernel_rem_pio2 (Payne-Hanek with
  2/pi in 24-bit chunks, ipio2[]), prec = 1, transcribed; ilogb/scalbn/floor become exact
  scalings by powers of 2 and truncations of non-negative doubles.
sin(NaN) is that NaN; sin(+-Inf) is a quiet NaN constant (no operation, so no FE_INVALID);
the NaN test comes first and is an equality (C's ordered comparisons signal on NaN).

The subset (checked by shearer_codegen.libm's translator, which refuses anything else):
module constants (floats, float("nan"), tuples of ints or floats); functions whose
parameters and return are annotated float or int (or a return tuple[int, float, ...], the
reduction's n, y_hi, y_lo and sincos' pair), and whose locals are annotated where first
assigned (arrays: `name: list = [0.0] * N` at the top of the body; the targets of a tuple
call by a bare `name: float` before it); statements =, op=, if/elif/else, while, for over
range(), return, break; int() truncates, // and % only on non-negative ints, abs() only on
floats.

 * ====================================================
 * Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
 *
 * Developed at SunPro, a Sun Microsystems, Inc. business.
 * Permission to use, copy, modify, and distribute this
 * software is freely granted, provided that this notice
 * is preserved.
 * ====================================================
"""

LIBM_NAN = float("nan")
LIBM_DBL_MAX = 1.7976931348623157e308
LIBM_TINY = 7.450580596923828e-09           # 2^-27: sin(x) = x, cos(x) = 1 below it (rounded)
LIBM_PIO4_BOUND = 0.7853984832763672        # 0x3fe921fc00000000: fdlibm's |x| ~<= pi/4 (ix <= 0x3fe921fb)
LIBM_MEDIUM_BOUND = 1647100.0               # 0x413921fc00000000: fdlibm's |x| ~<= 2^20 pi/2 (ix <= 0x413921fb)
LIBM_TWO24 = 16777216.0
LIBM_TWON24 = 5.960464477539063e-08         # 2^-24

# k_sin.c: sin(x) ~ x + S1 x^3 + ... + S6 x^13 on [-pi/4, pi/4]
LIBM_S1 = -1.66666666666666324348e-01       # 0xBFC55555, 0x55555549
LIBM_S2 = 8.33333333332248946124e-03        # 0x3F811111, 0x1110F8A6
LIBM_S3 = -1.98412698298579493134e-04       # 0xBF2A01A0, 0x19C161D5
LIBM_S4 = 2.75573137070700676789e-06        # 0x3EC71DE3, 0x57B1FE7D
LIBM_S5 = -2.50507602534068634195e-08       # 0xBE5AE5E6, 0x8A2B9CEB
LIBM_S6 = 1.58969099521155010221e-10        # 0x3DE5D93A, 0x5ACFD57C
# k_cos.c: cos(x) ~ 1 - x^2/2 + C1 x^4 + ... + C6 x^14 on [-pi/4, pi/4]
LIBM_C1 = 4.16666666666666019037e-02        # 0x3FA55555, 0x5555554C
LIBM_C2 = -1.38888888888741095749e-03       # 0xBF56C16C, 0x16C15177
LIBM_C3 = 2.48015872894767294178e-05        # 0x3EFA01A0, 0x19CB1590
LIBM_C4 = -2.75573143513906633035e-07       # 0xBE927E4F, 0x809C52AD
LIBM_C5 = 2.08757232129817482790e-09        # 0x3E21EE9E, 0xBDB4B1C4
LIBM_C6 = -1.13596475577881948265e-11       # 0xBDA8FAE9, 0xBE8838D4
# e_rem_pio2.c
LIBM_INVPIO2 = 6.36619772367581382433e-01   # 0x3FE45F30, 0x6DC9C883: 53 bits of 2/pi
LIBM_PIO2_1 = 1.57079632673412561417e+00    # 0x3FF921FB, 0x54400000: first 33 bits of pi/2
LIBM_PIO2_2 = 6.07710050630396597660e-11    # 0x3DD0B461, 0x1A600000: second 33 bits
LIBM_PIO2_3 = 2.02226624871116645580e-21    # 0x3BA3198A, 0x2E000000: third 33 bits
LIBM_PIO2_3T = 8.47842766036889956997e-32   # 0x397B839A, 0x252049C1: pi/2 - (pio2_1 + pio2_2 + pio2_3)
# k_rem_pio2.c: 2/pi in 24-bit chunks (the 66 that doubles need), and pi/2 in 24-bit pieces
LIBM_IPIO2 = (
    0xA2F983, 0x6E4E44, 0x1529FC, 0x2757D1, 0xF534DD, 0xC0DB62,
    0x95993C, 0x439041, 0xFE5163, 0xABDEBB, 0xC561B7, 0x246E3A,
    0x424DD2, 0xE00649, 0x2EEA09, 0xD1921C, 0xFE1DEB, 0x1CB129,
    0xA73EE8, 0x8235F5, 0x2EBB44, 0x84E99C, 0x7026B4, 0x5F7E41,
    0x3991D6, 0x398353, 0x39F49C, 0x845F8B, 0xBDF928, 0x3B1FF8,
    0x97FFDE, 0x05980F, 0xEF2F11, 0x8B5A0A, 0x6D1F6D, 0x367ECF,
    0x27CB09, 0xB74F46, 0x3F669E, 0x5FEA2D, 0x7527BA, 0xC7EBE5,
    0xF17B3D, 0x0739F7, 0x8A5292, 0xEA6BFB, 0x5FB11F, 0x8D5D08,
    0x560330, 0x46FC7B, 0x6BABF0, 0xCFBC20, 0x9AF436, 0x1DA9E3,
    0x91615E, 0xE61B08, 0x659985, 0x5F14A0, 0x68408D, 0xFFD880,
    0x4D7327, 0x310606, 0x1556CA, 0x73A8C9, 0x60E27B, 0xC08C6B,
)
LIBM_PIO2_PIECES = (
    1.57079625129699707031e+00,     # 0x3FF921FB, 0x40000000
    7.54978941586159635335e-08,     # 0x3E74442D, 0x00000000
    5.39030252995776476554e-15,     # 0x3CF84698, 0x80000000
    3.28200341580791294123e-22,     # 0x3B78CC51, 0x60000000
    1.27065575308067607349e-29,     # 0x39F01B83, 0x80000000
    1.22933308981111328932e-36,     # 0x387A2520, 0x40000000
    2.73370053816464559624e-44,     # 0x36E38222, 0x80000000
    2.16741683877804819444e-51,     # 0x3569F31D, 0x00000000
)


def libm_pow2(n: int) -> float:
    """2^n, exactly (-1022 <= n <= 1023), by exact multiplications: scalbn without bits."""
    p: float = 1.0
    while n >= 24:
        p = p * LIBM_TWO24
        n = n - 24
    while n <= -24:
        p = p * LIBM_TWON24
        n = n + 24
    while n > 0:
        p = p * 2.0
        n = n - 1
    while n < 0:
        p = p * 0.5
        n = n + 1
    return p


def libm_kernel_sin(x: float, y: float, iy: int) -> float:
    """sin(x + y) on [-pi/4, pi/4], y the tail of x (iy = 0: y is 0): fdlibm __kernel_sin."""
    z: float = x * x
    w: float = z * z
    r: float = LIBM_S2 + z * (LIBM_S3 + z * LIBM_S4) + z * w * (LIBM_S5 + z * LIBM_S6)
    v: float = z * x
    if iy == 0:
        return x + v * (LIBM_S1 + z * r)
    return x - ((z * (0.5 * y - v * r) - y) - v * LIBM_S1)


def libm_kernel_cos(x: float, y: float) -> float:
    """cos(x + y) on [-pi/4, pi/4], y the tail of x: fdlibm __kernel_cos (FreeBSD's form)."""
    z: float = x * x
    w: float = z * z
    r: float = z * (LIBM_C1 + z * (LIBM_C2 + z * LIBM_C3)) + w * w * (LIBM_C4 + z * (LIBM_C5 + z * LIBM_C6))
    hz: float = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


def libm_quadrant(q: int, y_hi: float, y_lo: float) -> float:
    """sin(q pi/2 + y_hi + y_lo), |y_hi + y_lo| <= pi/4 (cos is q + 1)."""
    if q == 0:
        return libm_kernel_sin(y_hi, y_lo, 1)
    if q == 1:
        return libm_kernel_cos(y_hi, y_lo)
    if q == 2:
        return -libm_kernel_sin(y_hi, y_lo, 1)
    return -libm_kernel_cos(y_hi, y_lo)


def libm_large(t: float) -> tuple[int, float, float]:
    """(n, y_hi, y_lo), t = n pi/2 + y_hi + y_lo with |y_hi + y_lo| <= pi/4, for 2^20 pi/2 <= t < Inf:
    fdlibm's large-argument __ieee754_rem_pio2 and __kernel_rem_pio2 (prec = 1: jk = jp = 4)."""
    x: list = [0.0] * 3
    f: list = [0.0] * 20
    q: list = [0.0] * 20
    fq: list = [0.0] * 20
    iq: list = [0] * 20
    # t = z 2^e0 with 2^23 <= z < 2^24 (e0 = ilogb(t) - 23), then z in 3 chunks of 24 bits
    z: float = t
    e0: int = -23
    while z >= LIBM_TWO24 * LIBM_TWO24:
        z = z * LIBM_TWON24
        e0 = e0 + 24
    while z >= 2.0:
        z = z * 0.5
        e0 = e0 + 1
    z = z * 8388608.0
    for i in range(2):
        x[i] = float(int(z))
        z = (z - x[i]) * LIBM_TWO24
    x[2] = z
    nx: int = 3
    while x[nx - 1] == 0.0:
        nx = nx - 1
    jk: int = 4
    jp: int = jk
    jx: int = nx - 1
    jv: int = (e0 - 3) // 24 if e0 >= 3 else 0
    q0: int = e0 - 24 * (jv + 1)
    # f[0] .. f[jx + jk], f[jx + jk] = ipio2[jv + jk]
    j: int = jv - jx
    m: int = jx + jk
    for i in range(m + 1):
        f[i] = 0.0 if j < 0 else float(LIBM_IPIO2[j])
        j = j + 1
    fw: float = 0.0
    for i in range(jk + 1):
        fw = 0.0
        for j in range(jx + 1):
            fw = fw + x[j] * f[jx + i - j]
        q[i] = fw
    jz: int = jk
    n: int = 0
    ih: int = 0
    k: int = 0
    carry: int = 0
    while True:
        # distill q[] into iq[] reversingly
        i: int = 0
        j = jz
        z = q[jz]
        while j > 0:
            fw = float(int(LIBM_TWON24 * z))
            iq[i] = int(z - LIBM_TWO24 * fw)
            z = q[j - 1] + fw
            i = i + 1
            j = j - 1
        # n: trim the integer part to below 8 (z >= 0: truncation is floor)
        z = z * libm_pow2(q0)
        z = z - 8.0 * float(int(z * 0.125))
        n = int(z)
        z = z - float(n)
        ih = 0
        if q0 > 0:
            i = iq[jz - 1] >> (24 - q0)
            n = n + i
            iq[jz - 1] = iq[jz - 1] - (i << (24 - q0))
            ih = iq[jz - 1] >> (23 - q0)
        elif q0 == 0:
            ih = iq[jz - 1] >> 23
        elif z >= 0.5:
            ih = 2
        if ih > 0:
            # q > 0.5: take 1 - q
            n = n + 1
            carry = 0
            for i in range(jz):
                j = iq[i]
                if carry == 0:
                    if j != 0:
                        carry = 1
                        iq[i] = 16777216 - j
                else:
                    iq[i] = 16777215 - j
            if q0 == 1:
                iq[jz - 1] = iq[jz - 1] & 8388607
            elif q0 == 2:
                iq[jz - 1] = iq[jz - 1] & 4194303
            if ih == 2:
                z = 1.0 - z
                if carry != 0:
                    z = z - libm_pow2(q0)
        # recompute with more terms of 2/pi if the fraction came out all zero
        if z != 0.0:
            break
        j = 0
        for i in range(jz - 1, jk - 1, -1):
            j = j | iq[i]
        if j != 0:
            break
        k = 1
        while iq[jk - k] == 0:
            k = k + 1
        for i in range(jz + 1, jz + k + 1):
            f[jx + i] = float(LIBM_IPIO2[jv + i])
            fw = 0.0
            for j in range(jx + 1):
                fw = fw + x[j] * f[jx + i - j]
            q[i] = fw
        jz = jz + k
    # chop off zero terms, or break z into 24 bits
    if z == 0.0:
        jz = jz - 1
        q0 = q0 - 24
        while iq[jz] == 0:
            jz = jz - 1
            q0 = q0 - 24
    else:
        z = z * libm_pow2(-q0)
        if z >= LIBM_TWO24:
            fw = float(int(LIBM_TWON24 * z))
            iq[jz] = int(z - LIBM_TWO24 * fw)
            jz = jz + 1
            q0 = q0 + 24
            iq[jz] = int(fw)
        else:
            iq[jz] = int(z)
    # the integer chunks as doubles, times pi/2 in pieces
    fw = libm_pow2(q0)
    for i in range(jz, -1, -1):
        q[i] = fw * float(iq[i])
        fw = fw * LIBM_TWON24
    for i in range(jz, -1, -1):
        fw = 0.0
        k = 0
        while k <= jp and k <= jz - i:
            fw = fw + LIBM_PIO2_PIECES[k] * q[i + k]
            k = k + 1
        fq[jz - i] = fw
    # compress fq[] into y_hi + y_lo
    fw = 0.0
    for i in range(jz, -1, -1):
        fw = fw + fq[i]
    y_hi: float = fw if ih == 0 else -fw
    fw = fq[0] - fw
    for i in range(1, jz + 1):
        fw = fw + fq[i]
    y_lo: float = fw if ih == 0 else -fw
    return n, y_hi, y_lo


def libm_rem_pio2(t: float) -> tuple[int, float, float]:
    """(n, y_hi, y_lo), t = n pi/2 + y_hi + y_lo with |y_hi + y_lo| <= pi/4, for pi/4 < t < Inf:
    the one argument reduction of sin, cos and sincos."""
    if t >= LIBM_MEDIUM_BOUND:
        return libm_large(t)
    n: int = int(t * LIBM_INVPIO2 + 0.5)
    fn: float = float(n)
    r: float = t - fn * LIBM_PIO2_1            # exact (Sterbenz), n pio2_1 exact
    # r - n (pio2_2 + pio2_3) as hi + lo, each subtraction a TwoSum (n pio2_k exact)
    w: float = fn * LIBM_PIO2_2
    hi: float = r - w
    b: float = hi - r
    lo: float = (r - (hi - b)) - (w + b)
    w = fn * LIBM_PIO2_3
    r = hi
    hi = r - w
    b = hi - r
    lo = lo + ((r - (hi - b)) - (w + b))
    lo = lo - fn * LIBM_PIO2_3T
    y_hi: float = hi + lo
    y_lo: float = (hi - y_hi) + lo
    return n, y_hi, y_lo


def libm_reduced(t: float, shift: int) -> float:
    """sin(t + shift pi/2) for pi/4 < t (Inf: NaN), by t = n pi/2 + y_hi + y_lo."""
    if t > LIBM_DBL_MAX:
        return LIBM_NAN
    n: int
    y_hi: float
    y_lo: float
    n, y_hi, y_lo = libm_rem_pio2(t)
    return libm_quadrant((n + shift) & 3, y_hi, y_lo)


def libm_near_zero(x: float, shift: int) -> float:
    """sin(x + shift pi/2), shift 0 (sin) or 1 (cos), for |x| < pi/4: the kernels, x itself or 1
    below LIBM_TINY."""
    t: float = abs(x)
    if shift == 0:
        return x if t < LIBM_TINY else libm_kernel_sin(x, 0.0, 0)
    return 1.0 if t < LIBM_TINY else libm_kernel_cos(x, 0.0)


def libm_sin_shifted(x: float, shift: int) -> float:
    """sin(x + shift pi/2), shift 0 (sin) or 1 (cos), for every double (error < 1 ulp; NaN for NaN
    and +-Inf): sin is odd, cos even, so both reduce |x|."""
    if x != x:
        return x
    t: float = abs(x)
    if t < LIBM_PIO4_BOUND:
        return libm_near_zero(x, shift)
    v: float = libm_reduced(t, shift)
    return -v if x < 0.0 and shift == 0 else v


def shearer_sin(x: float) -> float:
    """sin(x) for every double (error < 1 ulp; NaN for NaN and +-Inf)."""
    return libm_sin_shifted(x, 0)


def shearer_cos(x: float) -> float:
    """cos(x) for every double (error < 1 ulp; NaN for NaN and +-Inf)."""
    return libm_sin_shifted(x, 1)


def shearer_sincos(x: float) -> tuple[float, float]:
    """(sin(x), cos(x)) from one argument reduction.

    The bits of shearer_sin(x) and shearer_cos(x), by their very operations; the kernel calls it
    where it needs both of one angle."""
    if x != x:
        return x, x
    t: float = abs(x)
    if t < LIBM_PIO4_BOUND:
        return libm_near_zero(x, 0), libm_near_zero(x, 1)
    s: float = LIBM_NAN
    c: float = LIBM_NAN
    n: int
    y_hi: float
    y_lo: float
    if t <= LIBM_DBL_MAX:
        n, y_hi, y_lo = libm_rem_pio2(t)
        s = libm_quadrant(n & 3, y_hi, y_lo)
        c = libm_quadrant((n + 1) & 3, y_hi, y_lo)
    return (-s if x < 0.0 else s), c
