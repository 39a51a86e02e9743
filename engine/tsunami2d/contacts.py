"""Contact laws: disc-disc and disc-element springs, dashpots and Mohr-Coulomb slip.

Contract (sign convention stated here once; the paper takes tension positive, we report the
normal force as a compressive magnitude fn >= 0, the same law):
- Normal: fn = kn * overlap - cn * vn, clipped at 0 (no tension; a dashpot cannot pull).
  vn > 0 is separation. cn = 2 zeta_n sqrt(m_eff kn); the shear dashpot cs = 2 zeta_s
  sqrt(m_eff ks). With ``mass_dashpot`` the tables zeta_n, zeta_s hold instead rates gamma_n,
  gamma_s (1/s) and cn = m_eff gamma_n, cs = m_eff gamma_s: the dashpot of LAMMPS
  gran/hooke/history and fix wall/gran (with its ``limit_damping``, which clips tension the same
  way), for a like-for-like comparison (benchmarks/vs_lammps.py). m_eff = mi mj / (mi + mj) for a
  pair, the disc's mass against an element.
- Shear: a spring on the accumulated tangential displacement, s += ks * vt * dt (incremental,
  so the scalar rides with the contact as it rotates), plus a dashpot cs * vt; the total
  |s + cs vt| is capped by the strength c * A + fn * tan(phi) (or a curved envelope tau(sigma)
  on sigma = fn / A), and on slip the spring is reset so that spring + dashpot = cap (as LAMMPS
  gran/hooke/history does). A = 2 r_min t is the contact area of the cohesion.
- Disc-disc pair (i, j): n points from i to j, t = (-ny, nx). Force on i: -fn n + fs t, on j the
  opposite; torques ri fs on i and rj fs on j.
- Disc-element: n points from the element to the disc. Force on the disc fn n + fs t, torque
  -r fs; the element takes the opposite force at the contact point q.
Material pair tables are (nm, nm) arrays indexed by the zones' material ids, passed together as
``laws`` = (kn, ks, mu = tan phi, cohesion, zeta_n, zeta_s, envelope count, envelope sigma,
envelope tau); the plan decides whether the frictional (shear) branch and the dashpots run.
Energy books (with ``track``): slip is booked here, with the trapezoid rule, and so is the
energy of a shear spring dropped as its contact opens; the dashpots' power is booked by the
gather with the step's mean velocity, from the dashpot forces stored here (``dash``).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from . import _jit  # noqa: F401  (sets the kernel cache before any kernel is defined)

# fastmath without nnan/ninf: the watchdog's NaN checks must survive optimisation. Without
# reassoc/contract too: with them, a kernel compiled inside the step loop and the same kernel
# loaded from the cache rounded differently, and a chaotic assembly then diverged between a
# first and a second run of the same scene. Results are bitwise reproducible this way.
FASTMATH = {"nsz", "arcp", "afn"}
_JIT: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": FASTMATH}


@nb.njit(inline="always", **_JIT)
def shear_strength(fn, rmin, thickness, mu, coh, env_n, env_sig, env_tau):
    """Largest shear force a contact carries, N: c A + fn tan(phi), or tau(sigma) A."""
    area = 2.0 * rmin * thickness
    if env_n == 0:
        return coh * area + mu * fn
    sigma = fn / area
    k = env_n - 1
    for m in range(1, env_n):
        if sigma <= env_sig[m]:
            k = m
            break
    s0 = env_sig[k - 1]
    s1 = env_sig[k]
    t0 = env_tau[k - 1]
    t1 = env_tau[k]
    tau = t0 + (t1 - t0) * (sigma - s0) / (s1 - s0)
    return max(tau, 0.0) * area


@nb.njit(inline="always", **_JIT)
def shear_update(s, vt, dt, ks, cs, fmax):
    """New spring force and total shear force (spring + dashpot) after Coulomb capping; and the
    energy the cap dissipated, J."""
    s_trial = s + ks * vt * dt
    fs = s_trial + cs * vt
    lost = 0.0
    if abs(fs) > fmax:
        fs = math.copysign(fmax, fs)
        s_new = fs - cs * vt
        if ks > 0.0:
            # The spring force over the step (trapezoid, (s + s_new) / 2) times the slip,
            # (s_trial - s_new) / ks: the work the spring did, (s + s_new) / 2 vt dt, less the
            # change of its stored energy. It is the form in which an elastic step books
            # exactly its stored energy, so that both telescope against the work leapfrog
            # does, s_n (vt(n-1/2) + vt(n+1/2)) / 2 dt: second order. (With s_new vt dt the
            # error was (s_new - s) vt dt / 2 per step of slip, first order;
            # (s_trial^2 - s_new^2) / 2 ks books 1/2 ks (vt dt)^2 more per step of slip.)
            lost = 0.5 * (s + s_new) * (s_trial - s_new) / ks
        return s_new, fs, lost
    return s_trial, fs, lost


@nb.njit(inline="always", **_JIT)
def unloaded(s, ks):
    """Energy (J) of a shear spring holding force s that is dropped as its contact opens:
    dissipated. (On slip the spring is reset so that spring + dashpot = cap, so near
    separation, where the cap goes to zero, it holds -cs vt: 2 zeta^2 m vt^2 of energy.)"""
    return 0.5 * s * s / ks if ks > 0.0 else 0.0


@nb.njit(parallel=True, **_JIT)
def pair_forces(
    x,
    y,
    vx,
    vy,
    om,
    r,
    inv_m,
    mat,
    row_start,
    pair_j,
    laws,
    thickness,
    dt,
    frictional,
    damped,
    track,
    hist,
    pfx,
    pfy,
    pft,
    fx,
    fy,
    tq,
    diss,
    dash,
    pdx,
    pdy,
    pdt,
    dfx,
    dfy,
    dtq,
    mass_dashpot=False,
):
    """Forces of every listed disc pair. Writes the pair force on the first disc (pfx, pfy) and
    the shear scalar (pft) for the gather, and starts each row owner's force sum (fx, fy, tq).

    With ``dash`` (dashpots on and the energy budget tracked) it does the same for the dashpot
    part of the force (pdx, pdy, pdt per pair; dfx, dfy, dtq per row owner), whose power the
    gather books with the step's mean velocity (:func:`tsunami2d.integrate.gather_kick_drift`).
    The dashpot part is the spring force minus the force applied: cn vn and cs vt, or, when the
    normal force is clipped at zero, kn overlap (the dashpot then cancels the spring, and takes
    the energy the spring gives up). Without ``dash`` those arrays may be empty."""
    kn_t, ks_t, mu_t, coh_t, zn_t, zs_t, env_n, env_sig, env_tau = laws
    n = x.size
    for i in nb.prange(n):
        fxi = 0.0
        fyi = 0.0
        tqi = 0.0
        di = 0.0
        dxi = 0.0
        dyi = 0.0
        dti = 0.0
        xi = x[i]
        yi = y[i]
        ri = r[i]
        mi = mat[i]
        for k in range(row_start[i], row_start[i + 1]):
            j = pair_j[k]
            dx = x[j] - xi
            dy = y[j] - yi
            rsum = ri + r[j]
            d2 = dx * dx + dy * dy
            if d2 >= rsum * rsum:
                pfx[k] = 0.0
                pfy[k] = 0.0
                pft[k] = 0.0
                if track and frictional and hist[k] != 0.0:
                    di += unloaded(hist[k], ks_t[mi, mat[j]])
                hist[k] = 0.0  # contact lost: the shear spring is unloaded
                if dash:
                    pdx[k] = 0.0
                    pdy[k] = 0.0
                    pdt[k] = 0.0
                continue
            d = math.sqrt(d2)
            nx = dx / d
            ny = dy / d
            overlap = rsum - d
            mj = mat[j]
            kn = kn_t[mi, mj]
            rvx = vx[j] - vx[i]
            rvy = vy[j] - vy[i]
            vn = rvx * nx + rvy * ny
            fn = kn * overlap
            cn = 0.0
            if damped:
                meff = 1.0 / (inv_m[i] + inv_m[j])
                if mass_dashpot:
                    cn = zn_t[mi, mj] * meff
                else:
                    cn = 2.0 * zn_t[mi, mj] * math.sqrt(meff * kn)
                fn -= cn * vn
            if fn < 0.0:
                fn = 0.0
            fs = 0.0
            fds = 0.0
            if frictional:
                w = ri * om[i] + r[j] * om[j]
                vt = -rvx * ny + rvy * nx - w
                ks = ks_t[mi, mj]
                cs = 0.0
                if damped:
                    if mass_dashpot:
                        cs = zs_t[mi, mj] * meff
                    else:
                        cs = 2.0 * zs_t[mi, mj] * math.sqrt(meff * ks)
                fmax = shear_strength(
                    fn,
                    min(ri, r[j]),
                    thickness,
                    mu_t[mi, mj],
                    coh_t[mi, mj],
                    env_n[mi, mj],
                    env_sig[mi, mj],
                    env_tau[mi, mj],
                )
                s_new, fs, lost = shear_update(hist[k], vt, dt, ks, cs, fmax)
                hist[k] = s_new
                fds = fs - s_new
                if track:
                    di += lost
            if dash:
                # Dashpot part of the force on i: +fdn n + fds t.
                fdn = kn * overlap - fn
                dxk = fdn * nx - fds * ny
                dyk = fdn * ny + fds * nx
                pdx[k] = dxk
                pdy[k] = dyk
                pdt[k] = fds
                dxi += dxk
                dyi += dyk
                dti += ri * fds
            fxk = -fn * nx - fs * ny
            fyk = -fn * ny + fs * nx
            pfx[k] = fxk
            pfy[k] = fyk
            pft[k] = fs
            fxi += fxk
            fyi += fyk
            tqi += ri * fs
        fx[i] = fxi
        fy[i] = fyi
        tq[i] = tqi
        if track:
            diss[i] += di
        if dash:
            dfx[i] = dxi
            dfy[i] = dyi
            dtq[i] = dti


@nb.njit(**_JIT)
def disc_pairs(x, y, vx, vy, om, r, inv_m, mat, row_start, pair_j, laws, thickness, dt,
               frictional, damped, track, hist, pfx, pfy, pft, fx, fy, tq, diss,
               mass_dashpot=False):  # fmt: skip
    """:func:`pair_forces` without the dashpots' books (``dash`` off): the forces of one
    evaluation. With ``track`` only slip is booked; the step loop books the dashpots."""
    e = np.zeros(0)
    pair_forces(x, y, vx, vy, om, r, inv_m, mat, row_start, pair_j, laws, thickness, dt,
                frictional, damped, track, hist, pfx, pfy, pft, fx, fy, tq, diss, False, e, e,
                e, e, e, e, mass_dashpot)  # fmt: skip


@nb.njit(inline="always", **_JIT)
def closest_on_quad(px, py, c):
    """Contact of point p with convex CCW quad c (4,2): (distance, nx, ny, qx, qy), distance
    negative when p is inside (then n is the normal of the nearest edge)."""
    inside = True
    best_s = -1e300
    bnx = 0.0
    bny = 0.0
    for e in range(4):
        ax = c[e, 0]
        ay = c[e, 1]
        bx = c[(e + 1) % 4, 0]
        by = c[(e + 1) % 4, 1]
        ex = bx - ax
        ey = by - ay
        ln = math.sqrt(ex * ex + ey * ey)
        onx = ey / ln
        ony = -ex / ln
        s = (px - ax) * onx + (py - ay) * ony
        if s > 0.0:
            inside = False
        if s > best_s:
            best_s = s
            bnx = onx
            bny = ony
    if inside:
        return best_s, bnx, bny, px - best_s * bnx, py - best_s * bny
    best_d2 = 1e300
    qx = 0.0
    qy = 0.0
    for e in range(4):
        ax = c[e, 0]
        ay = c[e, 1]
        ex = c[(e + 1) % 4, 0] - ax
        ey = c[(e + 1) % 4, 1] - ay
        t = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
        t = min(max(t, 0.0), 1.0)
        cx = ax + t * ex
        cy = ay + t * ey
        d2 = (px - cx) ** 2 + (py - cy) ** 2
        if d2 < best_d2:
            best_d2 = d2
            qx = cx
            qy = cy
    d = math.sqrt(best_d2)
    if d > 0.0:
        return d, (px - qx) / d, (py - qy) / d, qx, qy
    return 0.0, bnx, bny, qx, qy


@nb.njit(parallel=True, **_JIT)
def element_forces(
    x,
    y,
    vx,
    vy,
    om,
    r,
    inv_m,
    mat,
    estart,
    eelem,
    corners,
    ecen,
    evel,
    eom,
    emat,
    laws,
    thickness,
    dt,
    frictional,
    damped,
    track,
    store,
    ehist,
    efx,
    efy,
    eqx,
    eqy,
    fx,
    fy,
    tq,
    diss,
    work,
    dash,
    dfx,
    dfy,
    dtq,
    mass_dashpot=False,
):
    """Add disc-element contact forces to each disc's sum. With ``store``, keep each contact's
    force on the disc and its point for wall-force recorders. ``work`` accumulates the work
    moving elements do on the disc (J) when ``track``. With ``dash``, the dashpot part of the
    force on the disc (defined as in :func:`disc_pairs`) is added to (dfx, dfy, dtq) for the
    gather, which books its power with the disc's mean velocity; the element's share, at the
    element's velocity at t_n (as its work is booked), is booked here."""
    kn_t, ks_t, mu_t, coh_t, zn_t, zs_t, env_n, env_sig, env_tau = laws
    n = x.size
    for i in nb.prange(n):
        k0 = estart[i]
        k1 = estart[i + 1]
        if k0 == k1:
            continue
        ri = r[i]
        mi = mat[i]
        for k in range(k0, k1):
            e = eelem[k]
            dist, nx, ny, qx, qy = closest_on_quad(x[i], y[i], corners[e])
            overlap = ri - dist
            if overlap <= 0.0:
                if track and frictional and ehist[k] != 0.0:
                    diss[i] += unloaded(ehist[k], ks_t[mi, emat[e]])
                ehist[k] = 0.0
                if store:
                    efx[k] = 0.0
                    efy[k] = 0.0
                continue
            me = emat[e]
            kn = kn_t[mi, me]
            # Element velocity at the contact point (rigid motion about its centre).
            wvx = evel[e, 0] - eom[e] * (qy - ecen[e, 1])
            wvy = evel[e, 1] + eom[e] * (qx - ecen[e, 0])
            rvx = vx[i] - wvx
            rvy = vy[i] - wvy
            vn = rvx * nx + rvy * ny
            fn = kn * overlap
            cn = 0.0
            if damped:
                meff = 1.0 / inv_m[i] if inv_m[i] > 0.0 else 0.0
                if mass_dashpot:
                    cn = zn_t[mi, me] * meff
                else:
                    cn = 2.0 * zn_t[mi, me] * math.sqrt(meff * kn)
                fn -= cn * vn
            if fn < 0.0:
                fn = 0.0
            fs = 0.0
            fds = 0.0
            if frictional:
                # Tangential slip of the disc's contact point relative to the element.
                vt = -rvx * ny + rvy * nx - ri * om[i]
                ks = ks_t[mi, me]
                cs = 0.0
                if damped:
                    if mass_dashpot:
                        cs = zs_t[mi, me] * meff
                    else:
                        cs = 2.0 * zs_t[mi, me] * math.sqrt(meff * ks)
                fmax = shear_strength(
                    fn,
                    ri,
                    thickness,
                    mu_t[mi, me],
                    coh_t[mi, me],
                    env_n[mi, me],
                    env_sig[mi, me],
                    env_tau[mi, me],
                )
                s_new, fsr, lost = shear_update(ehist[k], vt, dt, ks, cs, fmax)
                ehist[k] = s_new
                # The spring resists the disc's slip: force on the disc is -fs along t.
                fs = -fsr
                fds = s_new - fsr
                if track:
                    diss[i] += lost
            if dash:
                # Dashpot part of the force on the disc: -fdn n + fds t (torque -r fds).
                fdn = kn * overlap - fn
                dxk = -fdn * nx - fds * ny
                dyk = -fdn * ny + fds * nx
                dfx[i] += dxk
                dfy[i] += dyk
                dtq[i] -= ri * fds
                # The element takes the opposite force at q: its share of the dashpot's power.
                diss[i] += (dxk * wvx + dyk * wvy) * dt
            fxk = fn * nx - fs * ny
            fyk = fn * ny + fs * nx
            fx[i] += fxk
            fy[i] += fyk
            tq[i] += -ri * fs
            if store:
                efx[k] = fxk
                efy[k] = fyk
                eqx[k] = qx
                eqy[k] = qy
            if track:
                work[i] += (fxk * wvx + fyk * wvy) * dt


@nb.njit(**_JIT)
def disc_elements(x, y, vx, vy, om, r, inv_m, mat, estart, eelem, corners, ecen, evel, eom,
                  emat, laws, thickness, dt, frictional, damped, track, store, ehist, efx, efy,
                  eqx, eqy, fx, fy, tq, diss, work, mass_dashpot=False):  # fmt: skip
    """:func:`element_forces` without the dashpots' books (``dash`` off), as
    :func:`disc_pairs`."""
    e = np.zeros(0)
    element_forces(x, y, vx, vy, om, r, inv_m, mat, estart, eelem, corners, ecen, evel, eom,
                   emat, laws, thickness, dt, frictional, damped, track, store, ehist, efx, efy,
                   eqx, eqy, fx, fy, tq, diss, work, False, e, e, e, mass_dashpot)  # fmt: skip


@nb.njit(parallel=True, **_JIT)
def max_overlap_ratio(x, y, r, row_start, pair_j):
    """Per disc, the largest overlap of its listed pairs over the smaller radius; and the
    partner of that pair (-1 if none). Used by turn-on and the watchdog."""
    n = x.size
    ratio = np.zeros(n)
    partner = np.full(n, -1, np.int64)
    for i in nb.prange(n):
        for k in range(row_start[i], row_start[i + 1]):
            j = pair_j[k]
            d = math.sqrt((x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2)
            q = (r[i] + r[j] - d) / min(r[i], r[j])
            if q > ratio[i]:
                ratio[i] = q
                partner[i] = j
    return ratio, partner


@nb.njit(parallel=True, **_JIT)
def element_gaps(x, y, r, ci, ce, corners):
    """For disc ci[k] and element ce[k]: the gap (distance - r, negative = overlap, m) and
    the nearest point q on the element."""
    m = ci.size
    gap = np.empty(m)
    qx = np.empty(m)
    qy = np.empty(m)
    for k in nb.prange(m):
        i = ci[k]
        d, _nx, _ny, a, b = closest_on_quad(x[i], y[i], corners[ce[k]])
        gap[k] = d - r[i]
        qx[k] = a
        qy[k] = b
    return gap, qx, qy


def element_overlaps(x, y, r, ci, ce, corners):
    """Overlap (>= 0, m) of each listed disc-element couple."""
    gap, _, _ = element_gaps(x, y, r, ci, ce, corners)
    return np.maximum(-gap, 0.0)
