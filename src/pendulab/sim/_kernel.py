"""The compiled core of the engine: signals, measurement chain, laws, RK4 with sub-steps, events.

:func:`advance` is the whole loop, written in numba over float64/int64 arrays.  It advances a
*block* of NB runs laid out across runs: every per-run array the inner loops touch (parameters P,
float state S, integer state IST, the stage scratch) has the run index innermost, row r of run b
at ``r * NB + b``, and every loop over the runs is innermost, so the compiler vectorizes the stage
state, the law, the plant's rhs and the RK4 update over the runs (measured on the SIP: 1.5× the
throughput per core of the previous lockstep kernel, which kept each run's row apart).  NB is a
constant of each generated kernel: 1 for a :class:`~pendulab.sim.engine.Simulator` and the lab
(the loops over runs vanish), :data:`BATCH_LANES` for a Monte Carlo batch.  A run computes
exactly the same floating-point operations in any lane of any block, alone or in chunks (tests
check it bit for bit): no fast-math, the same arithmetic sin/cos (:func:`vsin`) in every lane;
each run's law is its own (the per-run block L), so one batch runs a map over gains.

The plant's right-hand side is written into the loop: :func:`kernel_for` generates, once per
plant, number of lanes and version of this file, a module in the code cache (next to the plant's
generated code) whose ``run`` is the source of :func:`advance` with the body of the plant's
``rhs_rows`` rewritten to the lanes' columns in place of the call and NB and the plant's
dimensions as constants; numba compiles it with an explicit signature, ``error_model="numpy"``
(a division by zero gives inf, caught as divergence, and no branch blocks vectorization) and
caches it on disk (first use ~10–20 s per plant and lane count, later imports ~0.1 s).  ``run``
releases the GIL, so batches run in parallel on a thread pool.  The arguments are packed into a
dozen arrays (:data:`ARGS`, :func:`pack_config`); :mod:`pendulab.sim.state` names the per-run
ones.

Adding a law kind (e.g. a hybrid switching law): see docs/simulation.md, "Adding a law kind".
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import math
import re
import sys
import textwrap
from pathlib import Path
from types import ModuleType
from typing import Any

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# the layout of the per-run arrays (P, S, IST, L, EV) is named in pendulab.sim.state
from pendulab.sim.state import (  # noqa: F401 (the generated kernels import these from here)
    EV_INDEX,
    EV_KIND,
    EV_MARK,
    EV_MODE,
    EV_NONFINITE,
    EV_STOP,
    EV_T,
    EV_VALUE,
    IST_CAM,
    IST_K,
    IST_MODE,
    IST_NEV,
    IST_NOISE,
    IST_NREC,
    IST_NS,
    IST_SIZE,
    IST_STATUS,
    IST_VFINIT,
    L_BLOCKS,
    S_BLOCKS,
    STATUS_NONFINITE,
    STATUS_RUNNING,
    STATUS_STOPPED,
)

f1 = types.float64[::1]
f2 = types.float64[:, ::1]
f3 = types.float64[:, :, ::1]
i1 = types.int64[::1]


# The kernel takes few arrays (every array argument costs registers in the loop and unboxing at
# the call): per run P (parameters), S (float state, packed by named blocks), IST (int state),
# L (the law's constants, named blocks), NOISE, EV (events), REC (records); shared CF (floats)
# and CI (ints: sizes and the offsets of every block in S, L, CF and CI), and the encoded
# signals.  :func:`pack_config` builds CF and CI.

#: arrays packed into CF after its header (dt, tol, cam_fps), in order (the law's are per run: L)
CF_ARRAYS = (
    "sat",
    "dead",
    "q_step",
    "n_std",
    "vf_mat",
    "cam_mask",
    "lim_lo",
    "lim_hi",
    "fr_par",
    "Ec",  # law-output feedback: xc⁺ (or ẋc) += Ec u (n_c × n_u, row-major; observers)
    "sw",  # hybrid swing-up law: constants in the order of control.swingup.SW_FIELDS
    "wrap",  # hybrid: 1.0 for each state the law sees wrapped to [−π, π)
    "xr",  # hybrid: stabilizer state on take-over, xc = xr · y (n_c × n_x)
    "pnom",  # hybrid: the design's parameter row for the partial feedback linearization
)
#: arrays packed into CI after its header, in order
CI_ARRAYS = ("fr_q", "fr_v", "vf_pos", "vf_vel", "lim_act", "sw_i")
CI_SIZES = ("nx", "nc", "nu", "nr", "nq", "m", "n_sub", "stride", "dly", "nvf", "nf", "has_ec", "hyb")
CI_HEADER = (
    *CI_SIZES,
    *(f"s_{n}" for n in S_BLOCKS),
    *(f"l_{n}" for n in L_BLOCKS),
    *(f"f_{n}" for n in CF_ARRAYS),
    *(f"i_{n}" for n in CI_ARRAYS),
)
# positions in CI (module constants: numba compiles them in)
_AT = {name: i for i, name in enumerate(CI_HEADER)}
(C_NX, C_NC, C_NU, C_NR, C_NQ, C_M, C_NSUB, C_STRIDE, C_DLY, C_NVF, C_NF, C_EC, C_HYB) = (
    _AT[n] for n in CI_SIZES
)
(S_X, S_XC, S_UH, S_YM, S_RS, S_CAM, S_VF, S_DB, S_PEAK, S_UPEAK) = (_AT[f"s_{n}"] for n in S_BLOCKS)
(L_AC, L_BC, L_CC, L_DC, L_ULO, L_UHI, L_AW) = (_AT[f"l_{n}"] for n in L_BLOCKS)
(F_SAT, F_DEAD, F_QS, F_NSTD, F_VF, F_CAM, F_LLO, F_LHI, F_FR) = (_AT[f"f_{n}"] for n in CF_ARRAYS[:9])
(F_EC, F_SW, F_WRAP, F_XR, F_PN) = (_AT[f"f_{n}"] for n in CF_ARRAYS[9:])
(I_FRQ, I_FRV, I_VFP, I_VFV, I_LACT, I_SWI) = (_AT[f"i_{n}"] for n in CI_ARRAYS)
CF_HEADER = ("dt", "tol", "cam_fps")

#: The kernel's arguments in order, with their numba types.
ARGS: tuple[tuple[str, Any], ...] = (
    ("P", f1),  # per-run arrays: 1-D, row r of run b at r * NB + b (RunState's arrays, flat)
    ("S", f1),
    ("IST", i1),  # IST_* then one "beyond its limit" flag per state
    ("L", f1),  # the law's constants (L_BLOCKS: Ac, Bc, Cc, Dc, limits, anti-windup flags)
    ("NOISE", f3),  # standard normal draws, one row per controller sample
    ("EV", f3),  # events: t, index, kind, value
    ("REC", f3),  # one row per record_stride steps: x, u commanded, u applied, y, r, xc
    ("CF", f1),
    ("CI", i1),
    ("spec", f2),
    ("table", f1),
    ("ext", f2),
    ("n_steps", types.int64),
)
ARG_NAMES = tuple(a for a, _ in ARGS)
assert len(CI_HEADER) == I_SWI + 1
SIGNATURE = types.int64(*(t for _, t in ARGS))


def pack_config(
    sizes: dict[str, int],
    s_offsets: dict[str, int],
    l_offsets: dict[str, int],
    floats: dict[str, np.ndarray],
    ints: dict[str, np.ndarray],
    dt: float,
    tol: float,
    cam_fps: float,
) -> tuple[np.ndarray, np.ndarray]:
    """CF and CI for the kernel from named sizes, S and L offsets and arrays (see the names above)."""
    head = {**sizes, **{f"s_{k}": int(v) for k, v in s_offsets.items()}}
    head |= {f"l_{k}": int(v) for k, v in l_offsets.items()}
    cf = [np.array([dt, tol, cam_fps])]
    pos = len(CF_HEADER)
    for name in CF_ARRAYS:
        a = np.ascontiguousarray(floats[name], dtype=np.float64).reshape(-1)
        head[f"f_{name}"] = pos
        cf.append(a)
        pos += a.size
    ci_parts = []
    pos = len(CI_HEADER)
    for name in CI_ARRAYS:
        ia = np.ascontiguousarray(ints[name], dtype=np.int64).reshape(-1)
        head[f"i_{name}"] = pos
        ci_parts.append(ia)
        pos += ia.size
    CI = np.concatenate([np.array([head[k] for k in CI_HEADER], dtype=np.int64), *ci_parts])
    return np.concatenate(cf), CI


@nb.njit(cache=True, inline="always")
def _on(t: float, t0: float, left: bool, tol: float) -> bool:
    # right-continuous switch at t0; the left limit at t0 is still "off"
    if left:
        return t > t0 + tol
    return t >= t0 - tol


@nb.njit(cache=True)
def eval_signals(spec, table, ext, ext_row, t, left, tol, out):  # type: ignore[no-untyped-def]
    """Sum every encoded term (see :mod:`pendulab.sim.signals`) into ``out[target]``."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    for i in range(spec.shape[0]):
        tg = int(spec[i, 0])
        kind = int(spec[i, 1])
        a0 = spec[i, 2]
        a1 = spec[i, 3]
        a2 = spec[i, 4]
        a3 = spec[i, 5]
        a4 = spec[i, 6]
        v = 0.0
        if kind == 0:
            v = a0
        elif kind == 1:
            v = a2 if _on(t, a0, left, tol) else a1
        elif kind == 2:
            lo, hi, P, t0, duty = a0, a1, a2, a3, a4
            v = lo
            if _on(t, t0, left, tol):
                s = t - t0
                if left:
                    ph = s - P * (math.ceil((s - tol) / P) - 1.0)
                    if ph <= duty * P + tol:
                        v = hi
                else:
                    ph = s - P * math.floor((s + tol) / P)
                    if ph < duty * P - tol:
                        v = hi
        elif kind == 3:
            v = a3
            if _on(t, a4, left, tol):
                v = a3 + a0 * math.sin(2.0 * math.pi * a1 * (t - a4) + a2)
        elif kind == 4:
            tt = min(max(t, a1), a3)
            v = a2 + a0 * (tt - a1)
        elif kind == 5:
            off = int(a0)
            n = int(a1)
            if a2 == 0.0:
                v = table[off + n]
                for j in range(n):
                    if _on(t, table[off + j], left, tol):
                        v = table[off + n + j]
            else:
                if t <= table[off]:
                    v = table[off + n]
                elif t >= table[off + n - 1]:
                    v = table[off + 2 * n - 1]
                else:
                    for j in range(n - 1):
                        ta = table[off + j]
                        tb = table[off + j + 1]
                        if ta <= t <= tb:
                            va = table[off + n + j]
                            vb = table[off + n + j + 1]
                            v = va + (vb - va) * (t - ta) / (tb - ta)
                            break
        elif kind == 6:
            if _on(t, a1, left, tol) and not _on(t, a2, left, tol):
                v = a0
        elif kind == 7:
            v = ext[ext_row, int(a0)]
        out[tg] += v


# fdlibm's kernels (k_sin.c, k_cos.c) and a three-part π/2 (e_rem_pio2.c): |error| ≤ 1 ulp
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32


@intrinsic
def _fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """a·b + c rounded once (LLVM's llvm.fma.f64: the CPU's fused multiply-add, or an exact
    software fallback), so the same result on every machine and in every lane, scalar or vector."""
    if not all(isinstance(v, (types.Float, types.Integer)) for v in (a, b, c)):
        return None
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        dbl = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(dbl, [dbl] * 3), "llvm.fma.f64")
        vals = [context.cast(builder, v, t, types.float64) for v, t in zip(args, signature.args)]
        return builder.call(fn, vals)

    return sig, codegen


fma: Any = _fma  # (typed as Any: called from jitted code only)


# fdlibm's polynomials evaluated by Horner's rule in fused multiply-adds: half the operations and
# half the latency of a multiply and an add per term (measured on the SIP: 101.6 -> 95.8 ns a step
# in one lane), and at least as accurate (one rounding a term)
@nb.njit(cache=True, inline="always", error_model="numpy")
def _ksin(r):  # type: ignore[no-untyped-def]
    z = r * r
    p = fma(z, fma(z, fma(z, fma(z, fma(z, _S6, _S5), _S4), _S3), _S2), _S1)
    return fma(r * z, p, r)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _kcos(r):  # type: ignore[no-untyped-def]
    z = r * r
    hz = 0.5 * z
    w = 1.0 - hz
    p = fma(z, fma(z, fma(z, fma(z, fma(z, _C6, _C5), _C4), _C3), _C2), _C1)
    return w + fma(z * z, p, (1.0 - w) - hz)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _reduce(x):  # type: ignore[no-untyped-def]
    # x − n·π/2 in three parts (Cody–Waite), each product subtracted exactly by the fused operation
    y = x * _INV_PIO2 + 0.5
    if 0.0 <= y < 1.0:
        # n = 0 (|x| ≲ π/4, e.g. a pendulum near upright): the three steps below would give x
        # itself, bit for bit; skipping them takes the float → integer → float round trip off
        # the critical path (SIP, one lane: 84 → 68 ns a step; 16 lanes 38.8 → 37.6 ns)
        return x, 0
    fn = math.floor(y)  # (an integer in numba)
    mf = -float(fn)
    r = fma(mf, _PIO2_1, x)
    r = fma(mf, _PIO2_2, r)
    r = fma(mf, _PIO2_3, r)
    return r, int(fn) & 3


@nb.njit(cache=True, inline="always", error_model="numpy")
def vsin(x):  # type: ignore[no-untyped-def]
    """sin x in arithmetic only (no call), so that a loop over lanes vectorizes: ≤ 1 ulp from
    libm for |x| < 100, ≤ 2 ulp (absolute error ≤ 1.2e-16) up to 1e6 (measured on 1e6 points)."""
    r, q = _reduce(x)
    s = _ksin(r)
    c = _kcos(r)
    v = s if (q & 1) == 0 else c
    return v if q < 2 else -v


@nb.njit(cache=True, inline="always", error_model="numpy")
def vcos(x):  # type: ignore[no-untyped-def]
    """cos x in arithmetic only (see :func:`vsin`)."""
    r, q = _reduce(x)
    s = _ksin(r)
    c = _kcos(r)
    v = c if (q & 1) == 0 else s
    return v if (q == 0 or q == 3) else -v


def _stack_array(dtype: Any) -> Any:
    """An intrinsic ``f(n)`` giving a zeroed 1-D array of ``n`` (a literal int) ``dtype`` items on
    the stack of the function it is inlined in.

    The kernel's scratch lives there: LLVM knows that such memory aliases no argument, so it keeps
    a single run's scratch in registers (scalar replacement of the constant-index accesses) and
    vectorizes a batch's lane loops without run-time overlap checks — heap arrays (np.zeros) might
    alias S or REC, and every store to those reloaded them (measured on the SIP: 132 → 109 ns a
    step with the same results bit for bit).  The generated kernels write ``n`` as a number.
    """
    arrty = types.Array(dtype, 1, "C")

    @intrinsic(prefer_literal=True)
    def stack(typingctx: Any, n: Any) -> Any:
        if not isinstance(n, types.IntegerLiteral):
            return None
        size = int(n.literal_value)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            intp = context.get_value_type(types.intp)
            ptr = cgutils.alloca_once(builder, context.get_value_type(dtype), size=intp(max(size, 1)))
            cgutils.memset(builder, ptr, intp(max(size, 1) * 8), 0)
            ary = context.make_array(arrty)(context, builder)
            item = context.get_constant(types.intp, 8)
            shape = cgutils.pack_array(builder, [context.get_constant(types.intp, size)])
            strides = cgutils.pack_array(builder, [item])
            context.populate_array(ary, data=ptr, shape=shape, strides=strides, itemsize=item, meminfo=None)
            return ary._getvalue()

        return arrty(n), codegen

    return stack


_stack_f = _stack_array(types.float64)
_stack_i = _stack_array(types.int64)
#: a scratch allocation in advance(); the generator writes its size as a number
_STACK = re.compile(r"_stack_([fi])\(((?:[^()]|\([^()]*\))*)\)")


@nb.njit(cache=True, inline="always")
def _actuator(u: float, limit: float, dead: float) -> float:
    """The actuator: saturation at ±limit, then a dead band of half-width ``dead``."""
    if u > limit:
        u = limit
    elif u < -limit:
        u = -limit
    if dead > 0.0:
        if abs(u) <= dead:
            return 0.0
        return u - dead if u > 0.0 else u + dead
    return u


@nb.njit(cache=True)
def _solve_small(M, b, n):  # type: ignore[no-untyped-def]
    """Gaussian elimination with partial pivoting in place; returns False when singular."""
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[piv, c]):
                piv = r
        if abs(M[piv, c]) < 1e-300:
            return False
        if piv != c:
            for k in range(n):
                tmp = M[c, k]
                M[c, k] = M[piv, k]
                M[piv, k] = tmp
            tmp = b[c]
            b[c] = b[piv]
            b[piv] = tmp
        for r in range(c + 1, n):
            f = M[r, c] / M[c, c]
            for k in range(c, n):
                M[r, k] -= f * M[c, k]
            b[r] -= f * b[c]
    for c in range(n - 1, -1, -1):
        s = b[c]
        for k in range(c + 1, n):
            s -= M[c, k] * b[k]
        b[c] = s / M[c, c]
    return True


@nb.njit(cache=True, inline="always")
def _plant_rhs(rhs_rows, Z, b, ox, ou, ow, P, od, CF, CI, nx, nq, z_wt, z_tmp, G, fM, fb, ff, stuck):  # type: ignore[no-untyped-def]
    """ẋ of run b into Z[b, od:od + nx], with Karnopp friction on the coordinates of CI[i_fr_q].

    ẋ is affine in each generalized force, so the friction forces follow from the unit-force
    responses G: a coordinate inside its velocity window is held (the force that keeps it at rest,
    if within the breakaway force) or breaks away (Coulomb force against the applied one).
    """
    rhs_rows(Z, b, ox, ou, ow, P, od)
    nf = CI[C_NF]
    if nf == 0:
        return
    i_frq = CI[I_FRQ]
    i_frv = CI[I_FRV]
    f_fr = CI[F_FR]
    for i in range(nf):
        for k in range(nq):
            Z[b, z_wt + k] = Z[b, ow + k]
        Z[b, z_wt + CI[i_frq + i]] += 1.0
        rhs_rows(Z, b, ox, ou, z_wt, P, z_tmp)
        for k in range(nx):
            G[i, k] = Z[b, z_tmp + k] - Z[b, od + k]
    for i in range(nf):
        vel = Z[b, ox + CI[i_frv + i]]
        if abs(vel) > CF[f_fr + 3 * i + 2]:
            ff[i] = -CF[f_fr + 3 * i] if vel > 0.0 else CF[f_fr + 3 * i]
            stuck[i] = 0
        else:
            ff[i] = 0.0
            stuck[i] = 1
    for _it in range(nf + 1):
        ns = 0
        for i in range(nf):
            if stuck[i] == 1:
                ns += 1
        if ns == 0:
            break
        # force needed to keep the stuck coordinates at rest: Σ_j G_j[v_i] f_j = −a_i
        r = 0
        for i in range(nf):
            if stuck[i] != 1:
                continue
            vi = CI[i_frv + i]
            acc = Z[b, od + vi]
            for j in range(nf):
                if stuck[j] != 1:
                    acc += ff[j] * G[j, vi]
            fb[r] = -acc
            c = 0
            for j in range(nf):
                if stuck[j] == 1:
                    fM[r, c] = G[j, vi]
                    c += 1
            r += 1
        ok = _solve_small(fM, fb, ns)
        broke = False
        r = 0
        for i in range(nf):
            if stuck[i] != 1:
                continue
            need = fb[r] if ok else 0.0
            r += 1
            if ok and abs(need) <= CF[f_fr + 3 * i + 1]:
                ff[i] = need
            else:
                # breakaway: Coulomb level opposing the applied force (the needed force's sign)
                ff[i] = CF[f_fr + 3 * i] if need > 0.0 else -CF[f_fr + 3 * i]
                stuck[i] = 2
                broke = True
        if not broke:
            break
        for i in range(nf):
            if stuck[i] == 1:
                ff[i] = 0.0
    for i in range(nf):
        for k in range(nx):
            Z[b, od + k] += ff[i] * G[i, k]


@nb.njit(cache=True, inline="always")
def _rhs_columns(rhs_rows, RH, ALIVE, ZR, PR, nx, nu, nq):  # type: ignore[no-untyped-def]
    """The plant's rhs for every running lane by calls on run-major rows (a plant whose rhs is not
    written into the loop): RH's x, u, w columns are copied into ZR, ẋ back into RH."""
    NB = ALIVE.shape[0]
    od = nx + nu + nq
    for b in range(NB):
        if ALIVE[b] == 0:
            continue
        for i in range(od):
            ZR[b, i] = RH[i * NB + b]
        rhs_rows(ZR, b, 0, nx, nx + nu, PR, od)
        for i in range(nx):
            RH[(od + i) * NB + b] = ZR[b, od + i]


@nb.njit(cache=True)
def _hybrid_mode(b, NB, t, S, IST, EV, CF, CI, nx, nc):  # type: ignore[no-untyped-def]
    """The hybrid swing-up law at a sample instant of lane b (see :mod:`pendulab.control.swingup`).

    Wraps the listed angles of the measurement and switches the mode with hysteresis (an event per
    change; the stabilizer's state reset to xr·y on take-over).  Returns, in swing-up mode, the
    actuated coordinate's desired acceleration q̈_d of the energy law; NaN in stabilizer mode.
    (The caller turns q̈_d into u with the plant's rhs: a numba function passed as an argument
    would make the kernel uncachable.)
    """
    s_ym, s_xc = CI[S_YM], CI[S_XC]
    f_sw, f_wrap, f_xr = CI[F_SW], CI[F_WRAP], CI[F_XR]
    i_sw = CI[I_SWI]
    for i in range(nx):
        if CF[f_wrap + i] != 0.0:
            v = S[(s_ym + i) * NB + b]
            S[(s_ym + i) * NB + b] = (v + math.pi) % (2.0 * math.pi) - math.pi
    ia, iw, iq, iqd = CI[i_sw], CI[i_sw + 1], CI[i_sw + 2], CI[i_sw + 3]
    al = S[(s_ym + ia) * NB + b]
    om = S[(s_ym + iw) * NB + b]
    J, mgl, E0, kE, a_max = CF[f_sw], CF[f_sw + 1], CF[f_sw + 2], CF[f_sw + 3], CF[f_sw + 4]
    E = 0.5 * J * om * om + mgl * (math.cos(al) - 1.0)
    mode = IST[IST_MODE * NB + b]
    new = mode
    if mode == 0:
        if abs(al) <= CF[f_sw + 8] and abs(E - E0) <= CF[f_sw + 9]:
            if abs(S[(s_ym + iq) * NB + b]) <= CF[f_sw + 11]:
                new = 1
    elif abs(al) > CF[f_sw + 10]:
        new = 0
    if new != mode:
        IST[IST_MODE * NB + b] = new
        ne = IST[IST_NEV * NB + b]
        if ne < EV.shape[1]:
            EV[b, ne, EV_T] = t
            EV[b, ne, EV_INDEX] = ia
            EV[b, ne, EV_KIND] = EV_MODE
            EV[b, ne, EV_VALUE] = new
        IST[IST_NEV * NB + b] = ne + 1
        if new == 1:
            for i in range(nc):
                acc = 0.0
                for k in range(nx):
                    acc += CF[f_xr + i * nx + k] * S[(s_ym + k) * NB + b]
                S[(s_xc + i) * NB + b] = acc
    if new == 1:
        return np.nan
    c_q, k_p, k_d = CF[f_sw + 5], CF[f_sw + 6], CF[f_sw + 7]
    sg = 1.0 if om * math.cos(al) >= 0.0 else -1.0
    acc = kE * (E0 - E) * sg
    if acc > a_max:
        acc = a_max
    elif acc < -a_max:
        acc = -a_max
    return c_q * acc - k_p * S[(s_ym + iq) * NB + b] - k_d * S[(s_ym + iqd) * NB + b]


@nb.njit(cache=True, inline="always")
def _count_limits(CI, i_lact, nx):  # type: ignore[no-untyped-def]
    """The number of states with a limit (an event or a stop)."""
    n = 0
    for i in range(nx):
        if CI[i_lact + i] != 0:
            n += 1
    return n


@nb.njit(cache=True, inline="always")
def advance(rhs_rows, P, S, IST, L, NOISE, EV, REC, CF, CI, spec, table, ext, n_steps):  # type: ignore[no-untyped-def]
    """Advance every running run of the block by up to n_steps steps of dt.

    The block has NB runs (a constant of each generated kernel: 1 for a Simulator and the lab,
    :data:`BATCH_LANES` in a batch), laid out across runs: every per-run array is 1-D with the run
    index innermost (row r of run b at ``r * NB + b``), so the loops over the runs — the stage
    state, the law, the plant's rhs (written into the loop), the RK4 update — run over
    consecutive memory and the compiler vectorizes them.  A run computes the same floating-point
    operations in any lane and any block, alone or in chunks.  The running runs of a block are at
    the same step; a stopped run's lane is computed but never written back.  Returns the number
    of steps the block advanced (fewer than n_steps once every run has stopped).  Each step:
    camera frame; at a sample instant the measurement chain and the discrete law; n_sub RK4
    sub-steps (a continuous law is evaluated at every stage); divergence check; record; limits.
    """
    NB = 1  # runs per block: each generated kernel writes its own constant here
    nx, nc, nu, nr, nq = CI[C_NX], CI[C_NC], CI[C_NU], CI[C_NR], CI[C_NQ]
    m, n_sub, stride, dly, nvf, nf = CI[C_M], CI[C_NSUB], CI[C_STRIDE], CI[C_DLY], CI[C_NVF], CI[C_NF]
    s_x, s_xc, s_uh, s_ym, s_rs = CI[S_X], CI[S_XC], CI[S_UH], CI[S_YM], CI[S_RS]
    s_cam, s_vf, s_db, s_peak, s_upeak = CI[S_CAM], CI[S_VF], CI[S_DB], CI[S_PEAK], CI[S_UPEAK]
    l_ac, l_bc, l_cc, l_dc = CI[L_AC], CI[L_BC], CI[L_CC], CI[L_DC]
    l_ulo, l_uhi, l_aw, f_sat, f_dead = CI[L_ULO], CI[L_UHI], CI[L_AW], CI[F_SAT], CI[F_DEAD]
    f_qs, f_nstd, f_vf, f_cam, f_llo, f_lhi = CI[F_QS], CI[F_NSTD], CI[F_VF], CI[F_CAM], CI[F_LLO], CI[F_LHI]
    i_vfp, i_vfv, i_lact = CI[I_VFP], CI[I_VFV], CI[I_LACT]
    dt, tol, cam_fps = CF[0], CF[1], CF[2]
    has_ec, hyb, f_ec = CI[C_EC] != 0, CI[C_HYB] != 0, CI[F_EC]
    nrx = nr + nx  # columns of Bc and Dc
    continuous = m == 0
    n_spec = spec.shape[0]
    n_p = P.shape[0] // NB
    # scratch, one column per run: stage state, inputs, forces, RK4 slopes, step start
    # RH: the rhs's rows — stage state x (rows 0 … nx−1), applied input u (o_ut …), forces w
    # (o_wt …), ẋ (o_dx …): one array with constant offsets, so that the compiler sees the rhs
    # loop's loads and stores apart and vectorizes it
    o_ut = nx
    o_wt = nx + nu
    o_dx = nx + nu + nq
    RH = _stack_f((2 * nx + nu + nq) * NB)
    UC = _stack_f(nu * NB)  # the law's output
    KK = _stack_f(4 * nx * NB)
    CC = np.zeros(4 * nc * NB)
    XCT = np.zeros(nc * NB)
    DXC = np.zeros(nc * NB)
    XOLD = _stack_f(nx * NB)
    XCOLD = np.zeros(nc * NB)
    UC0 = _stack_f(nu * NB)
    UA0 = _stack_f(nu * NB)
    ALIVE = _stack_i(NB)
    OK = _stack_i(NB)  # alive and finite after the step
    FIN = _stack_f(NB)  # Σ (v − v) over a lane's states: 0 when all are finite
    # the plant state and the peaks, worked on in copies of S's blocks (copied back on return)
    XS = _stack_f(nx * NB)
    PK = _stack_f(nx * NB)
    UPK = _stack_f(nu * NB)
    # run-major copies for the calls (friction; a plant whose rhs is not written in): parameters,
    # and a row of stage x, u, w, ẋ, unit-force and Karnopp temporaries per run
    PR = np.empty((NB, n_p))
    for b in range(NB):
        for jp in range(n_p):
            PR[b, jp] = P[jp * NB + b]
    z_od = nx + nu + nq
    z_wt = z_od + nx
    z_tmp = z_wt + nq
    z_x2 = z_tmp + nx
    z_dxs = z_x2 + nx
    ZR = np.zeros((NB, z_dxs + nx))
    sig = np.zeros(nr + nq)
    mcur = _stack_f(nx)
    xnext = np.empty(nc)
    nfa = max(nf, 1)
    G = np.empty((nfa, nx))
    fM = np.empty((nfa, nfa))
    fb = np.empty(nfa)
    ff = np.empty(nfa)
    stuck = np.empty(nfa, dtype=np.int64)
    # the hybrid law's model: the design's parameter row (not the run's P, which a Monte Carlo
    # perturbs), one row per lane for the rhs calls
    PN = np.empty((NB if hyb else 1, n_p))
    if hyb:
        f_pn = CI[F_PN]
        for b in range(NB):
            for jp in range(n_p):
                PN[b, jp] = CF[f_pn + jp]
    h = dt / n_sub
    h6 = h / 6.0
    n_lim = _count_limits(CI, i_lact, nx)
    # limits on the law's output (anti-windup) and on the actuator, if any: skipped when none
    law_limited = False
    actuator_limited = False
    for jj in range(nu):
        for b in range(NB):
            if L[(l_uhi + jj) * NB + b] < np.inf or L[(l_ulo + jj) * NB + b] > -np.inf:
                law_limited = True
        if CF[f_sat + jj] < np.inf or CF[f_dead + jj] > 0.0:
            actuator_limited = True
    k0 = -1
    for b in range(NB):
        IST[IST_NOISE * NB + b] = 0  # the rows of NOISE and REC of this call
        IST[IST_NREC * NB + b] = 0
    for b in range(NB):
        if IST[IST_STATUS * NB + b] == STATUS_RUNNING:
            k0 = IST[IST_K * NB + b]
            break
    if k0 < 0:
        return 0
    for i in range(nx):
        for b in range(NB):
            XS[i * NB + b] = S[(s_x + i) * NB + b]
            PK[i * NB + b] = S[(s_peak + i) * NB + b]
    for i in range(nu):
        for b in range(NB):
            UPK[i * NB + b] = S[(s_upeak + i) * NB + b]
    done = 0
    for j in range(n_steps):
        kg = k0 + j
        t = kg * dt
        sample = (not continuous) and kg % m == 0
        record = kg % stride == 0  # (one integer division a step, not one a run)
        if sample and n_spec > 0:
            eval_signals(spec, table, ext, j * n_sub * 3, t, False, tol, sig)
        active = 0
        for b in range(NB):
            if IST[IST_STATUS * NB + b] != STATUS_RUNNING:
                ALIVE[b] = 0
                continue
            ALIVE[b] = 1
            active += 1
            # camera frames: the frame index changes at multiples of 1/fps
            if cam_fps > 0.0:
                fi = int(math.floor(t * cam_fps + 1e-9))
                if fi > IST[IST_CAM * NB + b]:
                    IST[IST_CAM * NB + b] = fi
                    for i in range(nx):
                        if CF[f_cam + i] != 0.0:
                            S[(s_cam + i) * NB + b] = XS[i * NB + b]
            if sample:
                # the measurement chain: camera hold → quantization → noise → delay → velocity
                # filter
                for i in range(nx):
                    val = S[(s_cam + i) * NB + b] if CF[f_cam + i] != 0.0 else XS[i * NB + b]
                    qs = CF[f_qs + i]
                    if qs > 0.0:
                        aq = math.floor(abs(val) / qs + 0.5) * qs
                        val = aq if val >= 0.0 else -aq
                    if CF[f_nstd + i] > 0.0:
                        val += CF[f_nstd + i] * NOISE[b, IST[IST_NOISE * NB + b], i]
                    mcur[i] = val
                if NOISE.shape[1] > 0:
                    IST[IST_NOISE * NB + b] += 1
                ns = IST[IST_NS * NB + b]
                nbuf = dly + 1
                wslot = ns % nbuf
                for i in range(nx):
                    S[(s_db + wslot * nx + i) * NB + b] = mcur[i]
                rslot = (ns - dly) % nbuf if ns >= dly else 0
                for i in range(nx):
                    S[(s_ym + i) * NB + b] = S[(s_db + rslot * nx + i) * NB + b]
                for kf in range(nvf):
                    u0f = S[(s_ym + CI[i_vfp + kf]) * NB + b]
                    o = s_vf + 2 * kf
                    if IST[IST_VFINIT * NB + b] == 0:
                        S[o * NB + b] = CF[f_vf + 9] * u0f
                        S[(o + 1) * NB + b] = CF[f_vf + 10] * u0f
                    s0 = S[o * NB + b]
                    s1 = S[(o + 1) * NB + b]
                    S[(s_ym + CI[i_vfv + kf]) * NB + b] = (
                        CF[f_vf + 6] * s0 + CF[f_vf + 7] * s1 + CF[f_vf + 8] * u0f
                    )
                    S[o * NB + b] = CF[f_vf] * s0 + CF[f_vf + 1] * s1 + CF[f_vf + 4] * u0f
                    S[(o + 1) * NB + b] = CF[f_vf + 2] * s0 + CF[f_vf + 3] * s1 + CF[f_vf + 5] * u0f
                IST[IST_VFINIT * NB + b] = 1
                IST[IST_NS * NB + b] = ns + 1
                for i in range(nr):
                    S[(s_rs + i) * NB + b] = sig[i]
                swung = False
                if hyb:
                    want = _hybrid_mode(b, NB, t, S, IST, EV, CF, CI, nx, nc)
                    if want == want:  # swing-up mode: u from q̈_d by partial feedback linearization
                        swung = True  # on the design's model (q̈ is affine in u: two rhs calls)
                        iqd = CI[CI[I_SWI] + 3]
                        for i in range(nx):
                            ZR[b, i] = S[(s_ym + i) * NB + b]
                        for i in range(nu + nq):
                            ZR[b, nx + i] = 0.0
                        rhs_rows(ZR, b, 0, nx, nx + nu, PN, z_od)
                        a0 = ZR[b, z_od + iqd]
                        ZR[b, nx] = 1.0
                        rhs_rows(ZR, b, 0, nx, nx + nu, PN, z_od)
                        uu = (want - a0) / (ZR[b, z_od + iqd] - a0)
                        if uu != uu:  # a1 == a0 and q̈_d == a0: no input changes q̈
                            uu = 0.0
                        S[s_uh * NB + b] = min(max(uu, L[l_ulo * NB + b]), L[l_uhi * NB + b])
                if not swung:
                    # the discrete law: u = sat(Cc xc + Dc [r; y]), xc⁺ = Ac xc + Bc [r; y], with
                    # conditional-integration anti-windup
                    for jj in range(nu):
                        acc = 0.0
                        for i in range(nc):
                            acc += L[(l_cc + jj * nc + i) * NB + b] * S[(s_xc + i) * NB + b]
                        for i in range(nr):
                            acc += L[(l_dc + jj * nrx + i) * NB + b] * sig[i]
                        for i in range(nx):
                            acc += L[(l_dc + jj * nrx + nr + i) * NB + b] * S[(s_ym + i) * NB + b]
                        S[(s_uh + jj) * NB + b] = acc
                    for i in range(nc):
                        acc = 0.0
                        for kq in range(nc):
                            acc += L[(l_ac + i * nc + kq) * NB + b] * S[(s_xc + kq) * NB + b]
                        for kq in range(nr):
                            acc += L[(l_bc + i * nrx + kq) * NB + b] * sig[kq]
                        for kq in range(nx):
                            acc += L[(l_bc + i * nrx + nr + kq) * NB + b] * S[(s_ym + kq) * NB + b]
                        xnext[i] = acc
                    for jj in range(nu):
                        d = 0.0
                        if S[(s_uh + jj) * NB + b] > L[(l_uhi + jj) * NB + b]:
                            S[(s_uh + jj) * NB + b] = L[(l_uhi + jj) * NB + b]
                            d = 1.0
                        elif S[(s_uh + jj) * NB + b] < L[(l_ulo + jj) * NB + b]:
                            S[(s_uh + jj) * NB + b] = L[(l_ulo + jj) * NB + b]
                            d = -1.0
                        if d != 0.0:
                            for i in range(nc):
                                step = xnext[i] - S[(s_xc + i) * NB + b]
                                if (
                                    L[(l_aw + i) * NB + b] != 0.0
                                    and step * L[(l_cc + jj * nc + i) * NB + b] * d > 0.0
                                ):
                                    xnext[i] = S[(s_xc + i) * NB + b]
                    if has_ec:
                        # law-output feedback: an observer sees the command after the law's limits
                        for i in range(nc):
                            acc = 0.0
                            for jj in range(nu):
                                acc += CF[f_ec + i * nu + jj] * S[(s_uh + jj) * NB + b]
                            xnext[i] += acc
                    for i in range(nc):
                        S[(s_xc + i) * NB + b] = xnext[i]
            if not continuous:
                # the held command through the actuator (saturation, then dead band): the
                # plant's input for the whole step
                for jj in range(nu):
                    uu = _actuator(S[(s_uh + jj) * NB + b], CF[f_sat + jj], CF[f_dead + jj])
                    RH[(o_ut + jj) * NB + b] = uu
                    UC0[jj * NB + b] = S[(s_uh + jj) * NB + b]
                    UA0[jj * NB + b] = uu
            for i in range(nx):
                XOLD[i * NB + b] = XS[i * NB + b]
            if nc > 0:
                for i in range(nc):
                    XCOLD[i * NB + b] = S[(s_xc + i) * NB + b]
        if active == 0:
            break
        for s in range(n_sub):
            ts = t + s * h
            te = t + dt if s == n_sub - 1 else ts + h
            row = (j * n_sub + s) * 3
            # the four RK4 stages; every loop over the lanes b is innermost (vectorized)
            for st in range(4):
                if st == 0:
                    tt, left, a, roff = ts, False, 0.0, 0
                elif st == 3:
                    tt, left, a, roff = te, True, h, 2
                else:
                    tt, left, a, roff = ts + 0.5 * h, False, 0.5 * h, 1
                # stages 2 and 3 share their instant: their signals are the same
                if n_spec > 0 and st != 2:
                    eval_signals(spec, table, ext, row + roff, tt, left, tol, sig)
                o_in = (st - 1) * nx
                o_out = st * nx
                if st == 0:
                    for i in range(nx):
                        for b in range(NB):
                            RH[i * NB + b] = XS[i * NB + b]
                else:
                    for i in range(nx):
                        for b in range(NB):
                            RH[i * NB + b] = XS[i * NB + b] + a * KK[(o_in + i) * NB + b]
                if continuous:
                    # u = sat(Cc xc + Dc [r; x]) and ẋc = Ac xc + Bc [r; x] with anti-windup;
                    # a loop that may run zero times is guarded: in a loop this size each
                    # loop's set-up costs more than its few iterations
                    if nc > 0:
                        if st == 0:
                            for i in range(nc):
                                for b in range(NB):
                                    XCT[i * NB + b] = S[(s_xc + i) * NB + b]
                        else:
                            for i in range(nc):
                                for b in range(NB):
                                    XCT[i * NB + b] = (
                                        S[(s_xc + i) * NB + b] + a * CC[((st - 1) * nc + i) * NB + b]
                                    )
                        for i in range(nc):
                            for b in range(NB):
                                DXC[i * NB + b] = 0.0
                            for kq in range(nc):
                                o = (l_ac + i * nc + kq) * NB
                                for b in range(NB):
                                    DXC[i * NB + b] += L[o + b] * XCT[kq * NB + b]
                            if nr > 0:
                                for kq in range(nr):
                                    o = (l_bc + i * nrx + kq) * NB
                                    for b in range(NB):
                                        DXC[i * NB + b] += L[o + b] * sig[kq]
                            for kq in range(nx):
                                o = (l_bc + i * nrx + nr + kq) * NB
                                for b in range(NB):
                                    DXC[i * NB + b] += L[o + b] * RH[kq * NB + b]
                    for jj in range(nu):
                        for b in range(NB):
                            UC[jj * NB + b] = 0.0
                        if nc > 0:
                            for i in range(nc):
                                o = (l_cc + jj * nc + i) * NB
                                for b in range(NB):
                                    UC[jj * NB + b] += L[o + b] * XCT[i * NB + b]
                        if nr > 0:
                            for i in range(nr):
                                o = (l_dc + jj * nrx + i) * NB
                                for b in range(NB):
                                    UC[jj * NB + b] += L[o + b] * sig[i]
                        for i in range(nx):
                            o = (l_dc + jj * nrx + nr + i) * NB
                            for b in range(NB):
                                UC[jj * NB + b] += L[o + b] * RH[i * NB + b]
                        if law_limited:
                            for b in range(NB):
                                acc = UC[jj * NB + b]
                                d = 0.0
                                if acc > L[(l_uhi + jj) * NB + b]:
                                    acc = L[(l_uhi + jj) * NB + b]
                                    d = 1.0
                                elif acc < L[(l_ulo + jj) * NB + b]:
                                    acc = L[(l_ulo + jj) * NB + b]
                                    d = -1.0
                                if d != 0.0 and nc > 0:
                                    for i in range(nc):
                                        aw_on = L[(l_aw + i) * NB + b] != 0.0
                                        cc = L[(l_cc + jj * nc + i) * NB + b]
                                        if aw_on and DXC[i * NB + b] * cc * d > 0.0:
                                            DXC[i * NB + b] = 0.0
                                UC[jj * NB + b] = acc
                        if actuator_limited:
                            lim = CF[f_sat + jj]
                            dead = CF[f_dead + jj]
                            for b in range(NB):
                                RH[(o_ut + jj) * NB + b] = _actuator(UC[jj * NB + b], lim, dead)
                        else:
                            for b in range(NB):
                                RH[(o_ut + jj) * NB + b] = UC[jj * NB + b]
                    if nc > 0:
                        if has_ec:  # law-output feedback: ẋc += Ec u, u after the law's limits
                            for i in range(nc):
                                for jj in range(nu):
                                    c = CF[f_ec + i * nu + jj]
                                    for b in range(NB):
                                        DXC[i * NB + b] += c * UC[jj * NB + b]
                        for i in range(nc):
                            for b in range(NB):
                                CC[(st * nc + i) * NB + b] = DXC[i * NB + b]
                    if st == 0 and s == 0:
                        for i in range(nu):
                            for b in range(NB):
                                UC0[i * NB + b] = UC[i * NB + b]
                                UA0[i * NB + b] = RH[(o_ut + i) * NB + b]
                        if nr > 0:
                            for b in range(NB):
                                if ALIVE[b] != 0:
                                    for i in range(nr):
                                        S[(s_rs + i) * NB + b] = sig[i]
                if n_spec > 0:
                    for kq in range(nq):
                        w_k = sig[nr + kq]
                        for b in range(NB):
                            RH[(o_wt + kq) * NB + b] = w_k
                # the plant's rhs for every lane: ẋ into RH's rows o_dx …, then KK's rows o_out …
                if nf == 0:
                    _rhs_columns(rhs_rows, RH, ALIVE, ZR, PR, nx, nu, nq)
                    for i in range(nx):
                        for b in range(NB):
                            KK[(o_out + i) * NB + b] = RH[(o_dx + i) * NB + b]
                else:
                    for b in range(NB):
                        if ALIVE[b] == 0:
                            continue
                        for i in range(nx):
                            ZR[b, i] = RH[i * NB + b]
                        for i in range(nu):
                            ZR[b, nx + i] = RH[(o_ut + i) * NB + b]
                        for i in range(nq):
                            ZR[b, nx + nu + i] = RH[(o_wt + i) * NB + b]
                        _plant_rhs(
                            rhs_rows, ZR, b, 0, nx, nx + nu, PR, z_od,
                            CF, CI, nx, nq, z_wt, z_tmp, G, fM, fb, ff, stuck,
                        )  # fmt: skip
                        for i in range(nx):
                            KK[(o_out + i) * NB + b] = ZR[b, z_od + i]
            # the RK4 update of the running lanes
            for i in range(nx):
                for b in range(NB):
                    k1 = KK[i * NB + b]
                    k2 = KK[(nx + i) * NB + b]
                    k3 = KK[(2 * nx + i) * NB + b]
                    k4 = KK[(3 * nx + i) * NB + b]
                    xo = XS[i * NB + b]
                    xn = xo + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                    XS[i * NB + b] = xn if ALIVE[b] != 0 else xo
            if continuous and nc > 0:
                for i in range(nc):
                    for b in range(NB):
                        k1 = CC[i * NB + b]
                        k2 = CC[(nc + i) * NB + b]
                        k3 = CC[(2 * nc + i) * NB + b]
                        k4 = CC[(3 * nc + i) * NB + b]
                        xo = S[(s_xc + i) * NB + b]
                        xn = xo + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                        S[(s_xc + i) * NB + b] = xn if ALIVE[b] != 0 else xo
            if nf > 0:
                # Karnopp: a coordinate that the friction now holds is at rest — its
                # velocity, inside the window, is set to zero instead of creeping on.
                for b in range(NB):
                    if ALIVE[b] == 0:
                        continue
                    for i in range(nx):
                        ZR[b, z_x2 + i] = XS[i * NB + b]
                    _plant_rhs(
                        rhs_rows, ZR, b, z_x2, nx, nx + nu, PR, z_dxs,
                        CF, CI, nx, nq, z_wt, z_tmp, G, fM, fb, ff, stuck,
                    )  # fmt: skip
                    for i in range(nf):
                        if stuck[i] == 1:
                            XS[CI[CI[I_FRV] + i] * NB + b] = 0.0
        # divergence, over the lanes at once: v − v is 0 for a finite v, NaN otherwise, so the
        # sum over the states is 0 exactly when all are finite (one test a lane, not one a state)
        for b in range(NB):
            FIN[b] = 0.0
        for i in range(nx):
            for b in range(NB):
                v = XS[i * NB + b]
                FIN[b] += v - v
        for i in range(nc):
            for b in range(NB):
                v = S[(s_xc + i) * NB + b]
                FIN[b] += v - v
        for b in range(NB):
            OK[b] = ALIVE[b] if FIN[b] == 0.0 else 0
        # the largest |x_i| and |u_j| so far of the live, finite lanes, every step (a batch needs
        # no records)
        for i in range(nx):
            for b in range(NB):
                v = abs(XS[i * NB + b])
                pk = PK[i * NB + b]
                PK[i * NB + b] = v if (v > pk and OK[b] != 0) else pk
        for i in range(nu):
            for b in range(NB):
                v = abs(UA0[i * NB + b])
                pk = UPK[i * NB + b]
                UPK[i * NB + b] = v if (v > pk and OK[b] != 0) else pk
        if not record and n_lim == 0:  # the usual step of a batch: only the step count is kept
            n_ok = 0
            for b in range(NB):
                if OK[b] != 0:
                    IST[IST_K * NB + b] = kg + 1
                    n_ok += 1
            if n_ok > 0:
                done = j + 1
            if n_ok == active:
                continue  # no lane diverged: none needs the per-lane pass below
        for b in range(NB):
            if ALIVE[b] == 0 or (OK[b] != 0 and not record and n_lim == 0):
                continue
            # divergence: keep the last finite state, record the event, stop this run
            bad = -1
            if OK[b] == 0:  # (alive, so something became non-finite)
                for i in range(nx):
                    if not math.isfinite(XS[i * NB + b]):
                        bad = i
                        break
            if bad < 0 and OK[b] == 0 and nc > 0:
                for i in range(nc):
                    if not math.isfinite(S[(s_xc + i) * NB + b]):
                        bad = nx + i
                        break
            if bad >= 0:
                for i in range(nx):
                    XS[i * NB + b] = XOLD[i * NB + b]
                for i in range(nc):
                    S[(s_xc + i) * NB + b] = XCOLD[i * NB + b]
                ne = IST[IST_NEV * NB + b]
                if ne < EV.shape[1]:
                    EV[b, ne, EV_T] = t + dt
                    EV[b, ne, EV_INDEX] = bad
                    EV[b, ne, EV_KIND] = EV_NONFINITE
                    EV[b, ne, EV_VALUE] = np.nan
                IST[IST_NEV * NB + b] = ne + 1
                IST[IST_STATUS * NB + b] = STATUS_NONFINITE
                continue
            # record the step's start values (x_k, inputs in effect over [t_k, t_k+1))
            if record:
                r = IST[IST_NREC * NB + b]
                if r < REC.shape[1]:
                    c = 0
                    for i in range(nx):
                        REC[b, r, c + i] = XOLD[i * NB + b]
                    c += nx
                    for i in range(nu):
                        REC[b, r, c + i] = UC0[i * NB + b]
                    c += nu
                    for i in range(nu):
                        REC[b, r, c + i] = UA0[i * NB + b]
                    c += nu
                    for i in range(nx):
                        REC[b, r, c + i] = XOLD[i * NB + b] if continuous else S[(s_ym + i) * NB + b]
                    c += nx
                    if nr > 0:
                        for i in range(nr):
                            REC[b, r, c + i] = S[(s_rs + i) * NB + b]
                    c += nr
                    if nc > 0:
                        for i in range(nc):
                            REC[b, r, c + i] = XCOLD[i * NB + b]
                IST[IST_NREC * NB + b] = r + 1
            IST[IST_K * NB + b] = kg + 1
            done = j + 1
            if n_lim == 0:
                continue
            for i in range(nx):
                act = CI[i_lact + i]
                if act == 0:
                    continue
                xi = XS[i * NB + b]
                hi = xi > CF[f_lhi + i]
                lo = xi < CF[f_llo + i]
                if hi or lo:
                    if IST[(IST_SIZE + i) * NB + b] == 0:
                        bound = CF[f_lhi + i] if hi else CF[f_llo + i]
                        x_old = XOLD[i * NB + b]
                        dxs = xi - x_old
                        frac = (bound - x_old) / dxs if dxs != 0.0 else 1.0
                        frac = min(max(frac, 0.0), 1.0)
                        ne = IST[IST_NEV * NB + b]
                        if ne < EV.shape[1]:
                            EV[b, ne, EV_T] = t + frac * dt
                            EV[b, ne, EV_INDEX] = i
                            EV[b, ne, EV_KIND] = act
                            EV[b, ne, EV_VALUE] = xi
                        IST[IST_NEV * NB + b] = ne + 1
                        IST[(IST_SIZE + i) * NB + b] = 1
                        if act == EV_STOP:
                            IST[IST_STATUS * NB + b] = STATUS_STOPPED
                else:
                    IST[(IST_SIZE + i) * NB + b] = 0
    for i in range(nx):
        for b in range(NB):
            S[(s_x + i) * NB + b] = XS[i * NB + b]
            S[(s_peak + i) * NB + b] = PK[i * NB + b]
    for i in range(nu):
        for b in range(NB):
            S[(s_upeak + i) * NB + b] = UPK[i * NB + b]
    return done


# -- the per-plant kernel module ----------------------------------------------------------------
# ``run`` is :func:`advance` with the number of lanes NB and the plant's dimensions written in as
# constants (the short loops unroll, the loops over lanes get a constant stride) and, when its
# source allows, the body of the plant's rhs_rows written into the stage loop as a loop over the
# lanes, its row-major indexing Z[b, ox + k] / P[b, j] rewritten to the columns RH[k * NB + b] /
# P[j * NB + b]: no call (no argument passing, no reference counting of the arrays four times a
# step), and the whole rhs vectorized over the lanes.  The friction path calls a function of its
# own on run-major rows.  A plant whose rhs_rows cannot be pasted (its source is not available, or
# its names clash with the loop's) gets calls on run-major rows; one without rhs_rows gets its rhs
# on row views.
_HEADER = """\
# Generated by pendulab.sim._kernel for {module}.{name} (key {key}, {nb}). Do not edit.
from numba import njit

from pendulab.sim._kernel import {kernel_names}
{rhs_import}
{rhs_globals}


{friction}


@njit(SIGNATURE, cache=True, nogil=True, error_model="numpy")
"""
_ROWS_WRAPPER = '''

@njit
def rhs_rows(Z, b, ox, ou, ow, P, od):
    """The plant's rhs(x, u, w, p, dx) on row b of the kernel's scratch (a plant without rhs_rows)."""
    _rhs(Z[b, ox : ox + {n_x}], Z[b, ou : ou + {n_u}], Z[b, ow : ow + {n_q}], P[b], Z[b, od : od + {n_x}])
'''
_RHS_PARAMS = ["Z", "b", "ox", "ou", "ow", "P", "od"]
_SIZES_LINE = "    nx, nc, nu, nr, nq = CI[C_NX], CI[C_NC], CI[C_NU], CI[C_NR], CI[C_NQ]"
_NB_LINE = "    NB = 1  # runs per block: each generated kernel writes its own constant here"
#: The plain kernel (see :func:`kernel_for`): lines of :func:`advance` → the constants they take in
#: a run without the features they switch on (no controller state, no reference or signals, no
#: measurement delay, velocity filter, friction, camera, law-output feedback, hybrid law or limit).
#: With them constant the compiler drops those paths and keeps the step's state in registers
#: (measured on the SIP, one lane: 101 → 89 ns a step, the same results bit for bit).
_PLAIN_FOLDS = (
    (
        "    m, n_sub, stride, dly, nvf, nf = CI[C_M], CI[C_NSUB], CI[C_STRIDE], "
        "CI[C_DLY], CI[C_NVF], CI[C_NF]",
        "    m, n_sub, stride, dly, nvf, nf = CI[C_M], CI[C_NSUB], CI[C_STRIDE], 0, 0, 0",
    ),
    ("    dt, tol, cam_fps = CF[0], CF[1], CF[2]", "    dt, tol, cam_fps = CF[0], CF[1], 0.0"),
    (
        "    has_ec, hyb, f_ec = CI[C_EC] != 0, CI[C_HYB] != 0, CI[F_EC]",
        "    has_ec, hyb, f_ec = False, False, CI[F_EC]",
    ),
    ("    n_spec = spec.shape[0]", "    n_spec = 0"),
    ("    n_lim = _count_limits(CI, i_lact, nx)", "    n_lim = 0"),
)
#: CI entries that are 0 in a plain run (with nc and nr, folded in the sizes line)
_PLAIN_ZERO = (C_NC, C_NR, C_DLY, C_NVF, C_NF, C_EC, C_HYB)


def is_plain(CF: np.ndarray, CI: np.ndarray, n_spec: int) -> bool:
    """True when a run packed as CF, CI with ``n_spec`` signal terms can use the plain kernel
    (every switch of :data:`_PLAIN_FOLDS` off)."""
    if n_spec or CF[2] != 0.0 or any(CI[i] for i in _PLAIN_ZERO):
        return False
    i_lact = int(CI[I_LACT])
    return not CI[i_lact : i_lact + int(CI[C_NX])].any()


_CALL = re.compile(r"^(\s*)_rhs_columns\(rhs_rows, RH, ALIVE, ZR, PR, nx, nu, nq\)\s*$", re.M)
_FRICTION_CALL = re.compile(r"_plant_rhs\(\s*rhs_rows,\s*")
#: the rows of RH the rhs body's row-major offsets map to (Z[b, ou + k] → RH[(o_ut + k) * NB + b], ...)
_COLUMNS = {"ox": ("RH", None), "ou": ("RH", "o_ut"), "ow": ("RH", "o_wt"), "od": ("RH", "o_dx")}
#: lanes of the batch kernel (runs advanced together by one call in a Monte Carlo batch): more lanes
#: give the processor more independent work to overlap the divisions' latency with (SIP, plain
#: kernel, one process: 16 lanes 34.5, 32 lanes 30.1 ns a run-step); monte_carlo's default block
#: and study.sweeps.LANES are this number (a test checks it)
BATCH_LANES = 32
_KERNELS: dict[tuple[str, str, bool, int, bool], Any] = {}


class _Columns(ast.NodeTransformer):
    """Z[b, ox + k] → RH[k * NB + b] (ou, ow, od: RH's rows o_ut, o_wt, o_dx), P[b, j] →
    P[j * NB + b]; ``ok`` stays True only when every use of Z, P and b is one of these."""

    def __init__(self) -> None:
        self.ok = True

    def visit_Subscript(self, node: ast.Subscript) -> Any:
        if not isinstance(node.value, ast.Name) or node.value.id not in ("Z", "P"):
            return self.generic_visit(node)
        sl = node.slice
        if not (isinstance(sl, ast.Tuple) and len(sl.elts) == 2 and isinstance(sl.elts[0], ast.Name)):
            self.ok = False
            return node
        if sl.elts[0].id != "b":
            self.ok = False
            return node
        col = sl.elts[1]
        if node.value.id == "P":
            return ast.Subscript(ast.Name("P", ast.Load()), _lane(col), node.ctx)
        if (
            isinstance(col, ast.BinOp)
            and isinstance(col.op, ast.Add)
            and isinstance(col.left, ast.Name)
            and col.left.id in _COLUMNS
        ):
            arr, base = _COLUMNS[col.left.id]
            row = col.right if base is None else ast.BinOp(ast.Name(base, ast.Load()), ast.Add(), col.right)
            return ast.Subscript(ast.Name(arr, ast.Load()), _lane(row), node.ctx)
        self.ok = False
        return node

    def visit_Name(self, node: ast.Name) -> Any:
        if node.id in ("Z", "P", "b", *_COLUMNS):
            self.ok = False  # a use other than the indexing above
        return node


class _Trig(ast.NodeTransformer):
    """math.sin / math.cos → vsin / vcos: arithmetic, so the loop over lanes vectorizes them."""

    def visit_Call(self, node: ast.Call) -> Any:
        self.generic_visit(node)
        f = node.func
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "math":
            if f.attr in ("sin", "cos"):
                node.func = ast.Name("v" + f.attr, ast.Load())
        return node


def _lane(row: ast.expr) -> ast.expr:
    """``row * NB + b``."""
    return ast.BinOp(
        ast.BinOp(row, ast.Mult(), ast.Name("NB", ast.Load())), ast.Add(), ast.Name("b", ast.Load())
    )


def _column_body(fn: Any) -> tuple[str, set[str], set[str]] | None:
    """The body of an rhs_rows rewritten to the kernel's columns, its stored and loaded names."""
    try:
        rhs_src = textwrap.dedent(inspect.getsource(fn.py_func))
    except (OSError, TypeError, AttributeError):
        return None
    tree = ast.parse(rhs_src).body[0]
    if not isinstance(tree, ast.FunctionDef) or [a.arg for a in tree.args.args] != _RHS_PARAMS:
        return None
    if any(isinstance(n, (ast.Return, ast.FunctionDef, ast.Lambda)) for n in ast.walk(tree) if n is not tree):
        return None
    names = [n for st in tree.body for n in ast.walk(st) if isinstance(n, ast.Name)]
    stored = {n.id for n in names if isinstance(n.ctx, ast.Store)}
    loaded = {n.id for n in names if isinstance(n.ctx, ast.Load)}
    cols = _Columns()
    body = [_Trig().visit(cols.visit(st)) for st in tree.body]
    if not cols.ok:
        return None
    module = ast.fix_missing_locations(ast.Module(body=body, type_ignores=[]))
    return ast.unparse(module), stored, loaded - set(_RHS_PARAMS)


def _kernel_source(
    fn: Any,
    module: str,
    key: str,
    dims: tuple[int, int, int],
    nb: int,
    paste: bool,
    rows_fn: bool = True,
    plain: bool = False,
) -> str:
    """Source of the module whose ``run`` is :func:`advance` for this plant and NB = ``nb`` lanes.

    ``fn`` is the plant's rhs_rows (or its rhs, for a plant without one); with ``paste`` its body
    is written into the stage loop when its source allows; with ``plain`` the switches of
    :data:`_PLAIN_FOLDS` are constants.
    """
    adv_src = textwrap.dedent(inspect.getsource(advance.py_func))
    code = advance.py_func.__code__
    here = sys.modules[__name__]
    rhs_globals: list[str] = []
    got = _column_body(fn) if (paste and rows_fn) else None
    if got is not None:
        body, stored, loaded = got
        taken = set(code.co_varnames) | set(code.co_names) | {"rhs_rows"}
        g = fn.py_func.__globals__
        rhs_globals = sorted(loaded - stored - {"NB", "RH", "o_ut", "o_wt", "o_dx"})
        clash = bool(stored & taken)
        for name in rhs_globals:  # e.g. math: must be the same object as the kernel's, or new
            if name not in g or (hasattr(here, name) and getattr(here, name) is not g[name]):
                clash = True
        matches = list(_CALL.finditer(adv_src))
        if not clash and len(matches) == 1:
            ind = matches[0].group(1)
            lines = [f"{ind}for b in range(NB):  # {fn.__name__}, written out over the lanes"]
            lines += [ind + "    " + ln if ln.strip() else "" for ln in body.splitlines()]
            adv_src = adv_src[: matches[0].start()] + "\n".join(lines) + adv_src[matches[0].end() :]
        else:
            rhs_globals = []
    # the lanes and the plant's dimensions as constants: the short loops unroll
    nx, nu, nq = dims
    if adv_src.count(_SIZES_LINE) != 1 or adv_src.count(_NB_LINE) != 1:
        raise RuntimeError("pendulab.sim._kernel: advance() lost its sizes or NB line")
    nc, nr = ("0", "0") if plain else ("CI[C_NC]", "CI[C_NR]")
    adv_src = adv_src.replace(_SIZES_LINE, f"    nx, nc, nu, nr, nq = {nx}, {nc}, {nu}, {nr}, {nq}")
    adv_src = adv_src.replace(_NB_LINE, f"    NB = {int(nb)}")
    for line, folded in _PLAIN_FOLDS if plain else ():
        if adv_src.count(line + "\n") != 1:
            raise RuntimeError(f"pendulab.sim._kernel: advance() lost the line {line.strip()!r}")
        adv_src = adv_src.replace(line + "\n", folded + "\n")
    consts = {"nx": nx, "nu": nu, "nq": nq, "NB": int(nb)}

    def literal(mt: re.Match[str]) -> str:
        size = eval(compile(mt.group(2), "<scratch size>", "eval"), {"__builtins__": {}}, dict(consts))
        return f"_stack_{mt.group(1)}({int(size)})"

    adv_src, n_stack = _STACK.subn(literal, adv_src)
    if n_stack == 0:
        raise RuntimeError("pendulab.sim._kernel: advance() lost its scratch allocations")
    start = adv_src.index("def advance(")
    colon = adv_src.index("\n", start)
    adv_src = f"def run({', '.join(ARG_NAMES)}):" + adv_src[colon:]
    # the friction path calls a function of its own (the plant's rhs_rows bound as a global):
    # inlined, it made the loop a third slower to compile and ~4 % slower to run
    fr_src = textwrap.dedent(inspect.getsource(_plant_rhs.py_func))
    fr_src = "@njit(cache=True)\n" + fr_src[fr_src.index("def _plant_rhs(") :]
    fr_src = fr_src.replace("def _plant_rhs(rhs_rows, ", "def _friction(", 1)
    adv_src, n_calls = _FRICTION_CALL.subn("_friction(", adv_src)
    if n_calls != 2:
        raise RuntimeError("pendulab.sim._kernel: advance() must call _plant_rhs twice")
    used = (
        set(code.co_names) | set(_plant_rhs.py_func.__code__.co_names) | set(rhs_globals) | {"vsin", "vcos"}
    )
    used -= {"_plant_rhs", "rhs_rows"}
    kernel_names = ", ".join(["SIGNATURE", *sorted(n for n in used if hasattr(here, n))])
    imports = "\n".join(f"from {module} import {n}" for n in rhs_globals if not hasattr(here, n))
    if rows_fn:
        rhs_import = f"from {module} import {fn.__name__} as rhs_rows"
    else:
        rhs_import = f"from {module} import {fn.__name__} as _rhs" + _ROWS_WRAPPER.format(
            n_x=nx, n_u=nu, n_q=nq
        )
    head = _HEADER.format(
        module=module,
        name=fn.__name__,
        key=key,
        nb=f"{nb} lane(s){', plain' if plain else ''}",
        kernel_names=kernel_names,
        rhs_import=rhs_import,
        rhs_globals=imports,
        friction=fr_src,
    )
    return head + adv_src


_SOURCE_HASH: list[str] = []


def _source_hash() -> str:
    """A hash of this file and of the state layout: a change of either compiles anew."""
    if not _SOURCE_HASH:
        from pendulab.sim import state

        h = hashlib.sha256(Path(__file__).read_bytes())
        h.update(Path(state.__file__).read_bytes())
        _SOURCE_HASH.append(h.hexdigest())
    return _SOURCE_HASH[0]


def kernel_for(compiled: Any, *, paste: bool = True, lanes: int = 1, plain: bool = False) -> Any:
    """The compiled ``run`` of the kernel specialized to a plant (a ``CompiledPlant``) and a
    number of lanes (1: a Simulator, the lab; :data:`BATCH_LANES`: a batch).

    ``plain``: the kernel for runs without controller state, reference, signals, delay, velocity
    filter, friction, camera, hybrid law or limits (:func:`is_plain`; e.g. a state-feedback
    regulator, with or without saturation, quantization and noise) — those switches are
    constants (:data:`_PLAIN_FOLDS`), the rest is the same code, so a plain run gives the same
    results bit for bit in either kernel.  The engine picks it by itself.

    The plant's ``rhs_rows`` is written into the loop when its source allows (and ``paste``), else
    called; a plant without ``rhs_rows`` has its ``rhs`` called on row views.  Both must be
    module-level numba functions.  The module is generated into the code cache on first use, keyed
    by this file's source, so a change of the kernel compiles anew (~10-20 s once per plant and
    lane count; ~0.1 s to load from the cache).  The single-lane kernel is compiled without LLVM's
    loop vectorizer (it turned the short loops into vector code with run-time checks, ~10 %
    slower); the batch kernel with it, for the loops over the lanes.
    """
    if not isinstance(lanes, int) or lanes < 1:
        raise ValueError(f"lanes={lanes!r} must be an integer >= 1")
    fn = compiled.rhs_rows if getattr(compiled, "rhs_rows", None) is not None else compiled.rhs
    module, name = fn.__module__, fn.__name__
    got = _KERNELS.get((module, name, paste, lanes, plain))
    if got is not None:
        return got
    from pendulab.mechanics.cache import load_or_generate

    if sys.modules.get(module) is None or getattr(sys.modules[module], name, None) is not fn:
        raise TypeError(f"the plant's {name} must be a module-level numba function (found in {module!r})")
    key = hashlib.sha256(
        f"{_source_hash()}\0{module}\0{name}\0{paste}\0{lanes}\0{plain}\0{nb.__version__}".encode()
    )
    key_s = key.hexdigest()[:16]
    dims = (int(compiled.n_x), int(compiled.n_u), int(compiled.n_q))
    rows_fn = fn is getattr(compiled, "rhs_rows", None)

    def make_source() -> str:  # only on a cache miss: the pasting parses sources
        return _kernel_source(fn, module, key_s, dims, lanes, paste, rows_fn, plain)

    safe = "".join(ch if ch.isalnum() else "_" for ch in module)[-60:]
    from numba.core import config
    from numba.core.compiler_lock import global_compiler_lock

    # LLVM's loop vectorizer: off for a single lane (see above), on for the lanes of a batch.
    # Switched under numba's compiler lock, so no other compile sees the switch.
    with global_compiler_lock:
        vectorize = getattr(config, "LOOP_VECTORIZE")  # noqa: B009 (numba sets it at import)
        setattr(config, "LOOP_VECTORIZE", lanes > 1)  # noqa: B010
        try:
            suffix = ("" if lanes == 1 else f"_x{lanes}") + ("_plain" if plain else "")
            mod: ModuleType = load_or_generate(f"kernel_{safe}{suffix}", key_s, make_source)
        finally:
            setattr(config, "LOOP_VECTORIZE", vectorize)  # noqa: B010
    run = mod.run
    entry = run.overloads[run.signatures[0]].entry_point
    _KERNELS[(module, name, paste, lanes, plain)] = entry
    return entry
