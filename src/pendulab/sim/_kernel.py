"""The compiled core of the engine: signals, measurement chain, laws, RK4 with sub-steps, events.

Everything here is numba ``njit(cache=True)`` code working on float64/int64 arrays; the plant's
right-hand side arrives as a first-class function of type ``void(x, u, w, p, dx)`` (all
``float64[::1]``), so this module compiles once for every plant and is cached on disk.  The entry
points :func:`run` (one trajectory, a chunk of steps) and :func:`run_batch` (many trajectories in
parallel threads) have explicit signatures for that reason.  See :mod:`pendulab.sim.engine` for the
meaning of every array; the Python side owns all state, so a run split into chunks performs exactly
the same floating-point operations as one whole run.
"""

from __future__ import annotations

import math
import warnings

import numba as nb
import numpy as np
from numba import types

# the plant rhs is passed as a first-class function (numba marks the feature experimental)
warnings.filterwarnings("ignore", category=nb.NumbaExperimentalFeatureWarning, module=__name__)
warnings.filterwarnings("ignore", message="First-class function type feature is experimental")

f1 = types.float64[::1]
f2 = types.float64[:, ::1]
f3 = types.float64[:, :, ::1]
i1 = types.int64[::1]
i2 = types.int64[:, ::1]
RHS_TYPE = types.FunctionType(types.void(f1, f1, f1, f1, f1))

# ist layout (int64 per run)
IST_K, IST_NS, IST_CAM, IST_NEV, IST_STATUS, IST_VFINIT, IST_NOISE, IST_NREC = range(8)
IST_SIZE = 8
STATUS_RUNNING, STATUS_STOPPED, STATUS_NONFINITE = 0, 1, 2
EV_MARK, EV_STOP, EV_NONFINITE = 1, 2, 3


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


@nb.njit(cache=True)
def _plant_rhs(rhs, xs, ua, w, p, dx, fr_q, fr_v, fr_par, G, tmp, wt, fM, fb, ff, stuck):  # type: ignore[no-untyped-def]
    """Plant derivative with Karnopp friction on the coordinates fr_q (velocity states fr_v)."""
    rhs(xs, ua, w, p, dx)
    nf = fr_q.shape[0]
    if nf == 0:
        return
    nx = xs.shape[0]
    # unit-force responses: ẋ is affine in each generalized force
    for i in range(nf):
        for k in range(w.shape[0]):
            wt[k] = w[k]
        wt[fr_q[i]] += 1.0
        rhs(xs, ua, wt, p, tmp)
        for k in range(nx):
            G[i, k] = tmp[k] - dx[k]
    for i in range(nf):
        vel = xs[fr_v[i]]
        if abs(vel) > fr_par[i, 2]:
            ff[i] = -fr_par[i, 0] if vel > 0.0 else fr_par[i, 0]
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
            acc = dx[fr_v[i]]
            for j in range(nf):
                if stuck[j] != 1:
                    acc += ff[j] * G[j, fr_v[i]]
            fb[r] = -acc
            c = 0
            for j in range(nf):
                if stuck[j] == 1:
                    fM[r, c] = G[j, fr_v[i]]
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
            if ok and abs(need) <= fr_par[i, 1]:
                ff[i] = need
            else:
                # breakaway: Coulomb level opposing the applied force (the needed force's sign)
                ff[i] = fr_par[i, 0] if need > 0.0 else -fr_par[i, 0]
                stuck[i] = 2
                broke = True
        if not broke:
            break
        for i in range(nf):
            if stuck[i] == 1:
                ff[i] = 0.0
    for i in range(nf):
        for k in range(nx):
            dx[k] += ff[i] * G[i, k]


@nb.njit(cache=True)
def _run(
    rhs,
    p,
    x,
    xc,
    uh,
    ym,
    rs,
    ist,
    dt,
    n_sub,
    m,
    n_steps,
    tol,
    n_q,
    A,
    B,
    C,
    D,
    ulo,
    uhi,
    aw,
    spec,
    table,
    ext,
    n_r,
    sat,
    dead,
    fr_q,
    fr_v,
    fr_par,
    q_step,
    n_std,
    noise,
    dbuf,
    dly,
    vf_pos,
    vf_vel,
    vf_mat,
    vf_state,
    cam_mask,
    cam_fps,
    cam_hold,
    lim_lo,
    lim_hi,
    lim_act,
    lim_in,
    ev,
    stride,
    rec_x,
    rec_uc,
    rec_ua,
    rec_y,
    rec_r,
    rec_xc,
):  # type: ignore[no-untyped-def]
    """Advance one trajectory by up to n_steps steps of dt; returns the number of steps done."""
    nx = x.shape[0]
    nc = xc.shape[0]
    nu = uh.shape[0]
    continuous = m == 0
    nf = fr_q.shape[0]
    sig = np.zeros(n_r + n_q)
    uc = np.empty(nu)
    ua = np.empty(nu)
    uc0 = np.empty(nu)
    ua0 = np.empty(nu)
    w = np.zeros(n_q)
    wt = np.zeros(n_q)
    kk = np.empty((4, nx))
    cc = np.zeros((4, nc))
    dx = np.empty(nx)
    dxc = np.zeros(nc)
    n_spec = spec.shape[0]
    xt = np.empty(nx)
    xct = np.empty(nc)
    xold = np.empty(nx)
    xcold = np.empty(nc)
    mcur = np.empty(nx)
    tmp = np.empty(nx)
    nfa = max(nf, 1)
    G = np.empty((nfa, nx))
    fM = np.empty((nfa, nfa))
    fb = np.empty(nfa)
    ff = np.empty(nfa)
    stuck = np.empty(nfa, dtype=np.int64)
    xnext = np.empty(nc)
    h = dt / n_sub
    done = 0
    if ist[IST_STATUS] != STATUS_RUNNING:
        return 0
    for j in range(n_steps):
        kg = ist[IST_K]
        t = kg * dt
        # camera frames: the frame index changes at multiples of 1/fps
        if cam_fps > 0.0:
            fi = int(math.floor(t * cam_fps + 1e-9))
            if fi > ist[IST_CAM]:
                ist[IST_CAM] = fi
                for i in range(nx):
                    if cam_mask[i] != 0.0:
                        cam_hold[i] = x[i]
        if not continuous and kg % m == 0:
            # One sample of the measurement chain (camera hold → quantization → noise → delay →
            # velocity filter) and of the discrete law, written out here: helper calls with
            # array arguments cost reference counting on every sample.
            for i in range(nx):
                val = cam_hold[i] if cam_mask[i] != 0.0 else x[i]
                qs = q_step[i]
                if qs > 0.0:
                    aq = math.floor(abs(val) / qs + 0.5) * qs
                    val = aq if val >= 0.0 else -aq
                if n_std[i] > 0.0:
                    val += n_std[i] * noise[ist[IST_NOISE], i]
                mcur[i] = val
            if noise.shape[0] > 0:
                ist[IST_NOISE] += 1
            ns = ist[IST_NS]
            nb_ = dly + 1
            wslot = ns % nb_
            for i in range(nx):
                dbuf[wslot, i] = mcur[i]
            rslot = (ns - dly) % nb_ if ns >= dly else 0
            for i in range(nx):
                ym[i] = dbuf[rslot, i]
            for kf in range(vf_pos.shape[0]):
                u0f = ym[vf_pos[kf]]
                if ist[IST_VFINIT] == 0:
                    vf_state[kf, 0] = vf_mat[9] * u0f
                    vf_state[kf, 1] = vf_mat[10] * u0f
                s0 = vf_state[kf, 0]
                s1 = vf_state[kf, 1]
                ym[vf_vel[kf]] = vf_mat[6] * s0 + vf_mat[7] * s1 + vf_mat[8] * u0f
                vf_state[kf, 0] = vf_mat[0] * s0 + vf_mat[1] * s1 + vf_mat[4] * u0f
                vf_state[kf, 1] = vf_mat[2] * s0 + vf_mat[3] * s1 + vf_mat[5] * u0f
            ist[IST_VFINIT] = 1
            ist[IST_NS] = ns + 1
            if n_spec > 0:
                eval_signals(spec, table, ext, j * n_sub * 3, t, False, tol, sig)
            for i in range(n_r):
                rs[i] = sig[i]
            # u = sat(C xc + D [r; y]), xc⁺ = A xc + B [r; y], conditional-integration anti-windup
            for jj in range(nu):
                acc = 0.0
                for i in range(nc):
                    acc += C[jj, i] * xc[i]
                for i in range(n_r):
                    acc += D[jj, i] * sig[i]
                for i in range(nx):
                    acc += D[jj, n_r + i] * ym[i]
                uh[jj] = acc
            for i in range(nc):
                acc = 0.0
                for kq in range(nc):
                    acc += A[i, kq] * xc[kq]
                for kq in range(n_r):
                    acc += B[i, kq] * sig[kq]
                for kq in range(nx):
                    acc += B[i, n_r + kq] * ym[kq]
                xnext[i] = acc
            for jj in range(nu):
                d = 0.0
                if uh[jj] > uhi[jj]:
                    uh[jj] = uhi[jj]
                    d = 1.0
                elif uh[jj] < ulo[jj]:
                    uh[jj] = ulo[jj]
                    d = -1.0
                if d != 0.0:
                    for i in range(nc):
                        if aw[i] != 0.0 and (xnext[i] - xc[i]) * C[jj, i] * d > 0.0:
                            xnext[i] = xc[i]
            for i in range(nc):
                xc[i] = xnext[i]
        for i in range(nx):
            xold[i] = x[i]
        for i in range(nc):
            xcold[i] = xc[i]
        for s in range(n_sub):
            ts = t + s * h
            te = t + dt if s == n_sub - 1 else ts + h
            row = (j * n_sub + s) * 3
            # The four RK4 stages in one loop, written out with no helper calls but the plant's
            # rhs: every call with array arguments costs reference counting on the hot path.
            for st in range(4):
                if st == 0:
                    tt, left, a, roff = ts, False, 0.0, 0
                    for i in range(nx):
                        xt[i] = x[i]
                    for i in range(nc):
                        xct[i] = xc[i]
                else:
                    if st == 3:
                        tt, left, a, roff = te, True, h, 2
                    else:
                        tt, left, a, roff = ts + 0.5 * h, False, 0.5 * h, 1
                    for i in range(nx):
                        xt[i] = x[i] + a * kk[st - 1, i]
                    if continuous:
                        for i in range(nc):
                            xct[i] = xc[i] + a * cc[st - 1, i]
                # stages 2 and 3 share their instant: their signals are the same
                if n_spec > 0 and st != 2:
                    eval_signals(spec, table, ext, row + roff, tt, left, tol, sig)
                if continuous:
                    # u = sat(C xc + D [r; x]) and ẋc = A xc + B [r; x] with anti-windup
                    for jj in range(nu):
                        acc = 0.0
                        for i in range(nc):
                            acc += C[jj, i] * xct[i]
                        for i in range(n_r):
                            acc += D[jj, i] * sig[i]
                        for i in range(nx):
                            acc += D[jj, n_r + i] * xt[i]
                        uc[jj] = acc
                    for i in range(nc):
                        acc = 0.0
                        for kq in range(nc):
                            acc += A[i, kq] * xct[kq]
                        for kq in range(n_r):
                            acc += B[i, kq] * sig[kq]
                        for kq in range(nx):
                            acc += B[i, n_r + kq] * xt[kq]
                        dxc[i] = acc
                    for jj in range(nu):
                        d = 0.0
                        if uc[jj] > uhi[jj]:
                            uc[jj] = uhi[jj]
                            d = 1.0
                        elif uc[jj] < ulo[jj]:
                            uc[jj] = ulo[jj]
                            d = -1.0
                        if d != 0.0:
                            for i in range(nc):
                                if aw[i] != 0.0 and dxc[i] * C[jj, i] * d > 0.0:
                                    dxc[i] = 0.0
                else:
                    for jj in range(nu):
                        uc[jj] = uh[jj]
                # actuator: saturation, then dead band
                for jj in range(nu):
                    uu = uc[jj]
                    if uu > sat[jj]:
                        uu = sat[jj]
                    elif uu < -sat[jj]:
                        uu = -sat[jj]
                    if dead[jj] > 0.0:
                        if abs(uu) <= dead[jj]:
                            uu = 0.0
                        elif uu > 0.0:
                            uu -= dead[jj]
                        else:
                            uu += dead[jj]
                    ua[jj] = uu
                for kq in range(n_q):
                    w[kq] = sig[n_r + kq]
                if nf == 0:
                    rhs(xt, ua, w, p, dx)
                else:
                    _plant_rhs(rhs, xt, ua, w, p, dx, fr_q, fr_v, fr_par, G, tmp, wt, fM, fb, ff, stuck)
                for i in range(nx):
                    kk[st, i] = dx[i]
                if continuous:
                    for i in range(nc):
                        cc[st, i] = dxc[i]
                if st == 0 and s == 0:
                    for i in range(nu):
                        uc0[i] = uc[i]
                        ua0[i] = ua[i]
                    if continuous:
                        for i in range(n_r):
                            rs[i] = sig[i]
            for i in range(nx):
                x[i] += h / 6.0 * (kk[0, i] + 2.0 * kk[1, i] + 2.0 * kk[2, i] + kk[3, i])
            if continuous:
                for i in range(nc):
                    xc[i] += h / 6.0 * (cc[0, i] + 2.0 * cc[1, i] + 2.0 * cc[2, i] + cc[3, i])
            if nf > 0:
                # Karnopp: a coordinate that the friction now holds is at rest — its velocity,
                # inside the window, is set to zero instead of creeping on.
                _plant_rhs(rhs, x, ua, w, p, dx, fr_q, fr_v, fr_par, G, tmp, wt, fM, fb, ff, stuck)
                for i in range(nf):
                    if stuck[i] == 1:
                        x[fr_v[i]] = 0.0
        # divergence: keep the last finite state, record, stop
        bad = -1
        for i in range(nx):
            if not math.isfinite(x[i]):
                bad = i
                break
        if bad < 0:
            for i in range(nc):
                if not math.isfinite(xc[i]):
                    bad = nx + i
                    break
        if bad >= 0:
            for i in range(nx):
                x[i] = xold[i]
            for i in range(nc):
                xc[i] = xcold[i]
            ne = ist[IST_NEV]
            if ne < ev.shape[0]:
                ev[ne, 0] = t + dt
                ev[ne, 1] = bad
                ev[ne, 2] = EV_NONFINITE
                ev[ne, 3] = np.nan
            ist[IST_NEV] = ne + 1
            ist[IST_STATUS] = STATUS_NONFINITE
            return done
        # record the step's start values (x_k, inputs in effect over [t_k, t_k+1))
        if kg % stride == 0:
            r = ist[IST_NREC]
            if r < rec_x.shape[0]:
                for i in range(nx):
                    rec_x[r, i] = xold[i]
                    rec_y[r, i] = ym[i] if not continuous else xold[i]
                for i in range(nu):
                    rec_uc[r, i] = uc0[i]
                    rec_ua[r, i] = ua0[i]
                for i in range(n_r):
                    rec_r[r, i] = rs[i]
                for i in range(nc):
                    rec_xc[r, i] = xcold[i]
            ist[IST_NREC] = r + 1
        ist[IST_K] = kg + 1
        done += 1
        stop = False
        for i in range(nx):
            act = lim_act[i]
            if act == 0:
                continue
            hi = x[i] > lim_hi[i]
            lo = x[i] < lim_lo[i]
            if hi or lo:
                if lim_in[i] == 0:
                    b = lim_hi[i] if hi else lim_lo[i]
                    dxs = x[i] - xold[i]
                    frac = (b - xold[i]) / dxs if dxs != 0.0 else 1.0
                    frac = min(max(frac, 0.0), 1.0)
                    ne = ist[IST_NEV]
                    if ne < ev.shape[0]:
                        ev[ne, 0] = t + frac * dt
                        ev[ne, 1] = i
                        ev[ne, 2] = act
                        ev[ne, 3] = x[i]
                    ist[IST_NEV] = ne + 1
                    lim_in[i] = 1
                    if act == EV_STOP:
                        stop = True
            else:
                lim_in[i] = 0
        if stop:
            ist[IST_STATUS] = STATUS_STOPPED
            return done
    return done


_SIG_RUN = types.int64(
    RHS_TYPE,
    f1,
    f1,
    f1,
    f1,
    f1,
    f1,
    i1,
    types.float64,
    types.int64,
    types.int64,
    types.int64,
    types.float64,
    types.int64,
    f2,
    f2,
    f2,
    f2,
    f1,
    f1,
    f1,
    f2,
    f1,
    f2,
    types.int64,
    f1,
    f1,
    i1,
    i1,
    f2,
    f1,
    f1,
    f2,
    f2,
    types.int64,
    i1,
    i1,
    f1,
    f2,
    f1,
    types.float64,
    f1,
    f1,
    f1,
    i1,
    i1,
    f2,
    types.int64,
    f2,
    f2,
    f2,
    f2,
    f2,
    f2,
)


@nb.njit(_SIG_RUN, cache=True, nogil=True)
def run(
    rhs,
    p,
    x,
    xc,
    uh,
    ym,
    rs,
    ist,
    dt,
    n_sub,
    m,
    n_steps,
    tol,
    n_q,
    A,
    B,
    C,
    D,
    ulo,
    uhi,
    aw,
    spec,
    table,
    ext,
    n_r,
    sat,
    dead,
    fr_q,
    fr_v,
    fr_par,
    q_step,
    n_std,
    noise,
    dbuf,
    dly,
    vf_pos,
    vf_vel,
    vf_mat,
    vf_state,
    cam_mask,
    cam_fps,
    cam_hold,
    lim_lo,
    lim_hi,
    lim_act,
    lim_in,
    ev,
    stride,
    rec_x,
    rec_uc,
    rec_ua,
    rec_y,
    rec_r,
    rec_xc,
):  # type: ignore[no-untyped-def]
    """One trajectory, one chunk (see :func:`_run`)."""
    return _run(
        rhs,
        p,
        x,
        xc,
        uh,
        ym,
        rs,
        ist,
        dt,
        n_sub,
        m,
        n_steps,
        tol,
        n_q,
        A,
        B,
        C,
        D,
        ulo,
        uhi,
        aw,
        spec,
        table,
        ext,
        n_r,
        sat,
        dead,
        fr_q,
        fr_v,
        fr_par,
        q_step,
        n_std,
        noise,
        dbuf,
        dly,
        vf_pos,
        vf_vel,
        vf_mat,
        vf_state,
        cam_mask,
        cam_fps,
        cam_hold,
        lim_lo,
        lim_hi,
        lim_act,
        lim_in,
        ev,
        stride,
        rec_x,
        rec_uc,
        rec_ua,
        rec_y,
        rec_r,
        rec_xc,
    )


_SIG_BATCH = types.void(
    RHS_TYPE,
    f2,
    f2,
    f2,
    f2,
    f2,
    f2,
    i2,
    types.float64,
    types.int64,
    types.int64,
    types.int64,
    types.float64,
    types.int64,
    f2,
    f2,
    f2,
    f2,
    f1,
    f1,
    f1,
    f2,
    f1,
    f2,
    types.int64,
    f1,
    f1,
    i1,
    i1,
    f2,
    f1,
    f1,
    f3,
    f3,
    types.int64,
    i1,
    i1,
    f1,
    f3,
    f1,
    types.float64,
    f2,
    f1,
    f1,
    i1,
    i2,
    f3,
    types.int64,
    f3,
    f3,
    f3,
    f3,
    f3,
    f3,
)


@nb.njit(_SIG_BATCH, cache=True, parallel=True)
def run_batch(
    rhs,
    p,
    x,
    xc,
    uh,
    ym,
    rs,
    ist,
    dt,
    n_sub,
    m,
    n_steps,
    tol,
    n_q,
    A,
    B,
    C,
    D,
    ulo,
    uhi,
    aw,
    spec,
    table,
    ext,
    n_r,
    sat,
    dead,
    fr_q,
    fr_v,
    fr_par,
    q_step,
    n_std,
    noise,
    dbuf,
    dly,
    vf_pos,
    vf_vel,
    vf_mat,
    vf_state,
    cam_mask,
    cam_fps,
    cam_hold,
    lim_lo,
    lim_hi,
    lim_act,
    lim_in,
    ev,
    stride,
    rec_x,
    rec_uc,
    rec_ua,
    rec_y,
    rec_r,
    rec_xc,
):  # type: ignore[no-untyped-def]
    """Many trajectories of the same structure (row i of every 2-D/3-D argument is run i)."""
    for i in nb.prange(p.shape[0]):
        _run(
            rhs,
            p[i],
            x[i],
            xc[i],
            uh[i],
            ym[i],
            rs[i],
            ist[i],
            dt,
            n_sub,
            m,
            n_steps,
            tol,
            n_q,
            A,
            B,
            C,
            D,
            ulo,
            uhi,
            aw,
            spec,
            table,
            ext,
            n_r,
            sat,
            dead,
            fr_q,
            fr_v,
            fr_par,
            q_step,
            n_std,
            noise[i],
            dbuf[i],
            dly,
            vf_pos,
            vf_vel,
            vf_mat,
            vf_state[i],
            cam_mask,
            cam_fps,
            cam_hold[i],
            lim_lo,
            lim_hi,
            lim_act,
            lim_in[i],
            ev[i],
            stride,
            rec_x[i],
            rec_uc[i],
            rec_ua[i],
            rec_y[i],
            rec_r[i],
            rec_xc[i],
        )
