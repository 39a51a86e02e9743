"""Explicit integrator: leapfrog (central differences), velocities at half steps.

Contract: one call of :func:`gather_kick_drift` completes each disc's force sum (its own pair
rows were summed by the pair kernel; here the pairs in which it is the second member are
gathered through the transposed list, so no two threads write one disc), then

    v(n+1/2) = [ (1 - a dt/2) v(n-1/2) + dt F(n)/m ] / (1 + a dt/2),   x(n+1) = x(n) + dt v(n+1/2)

with global (absolute-velocity) damping a (1/s) taken semi-implicitly so it is stable for any a,
gravity g acting in -y, and, during turn-on only, Cundall's non-viscous local damping
F - alpha |F| sign(v). Held discs (free = 0) do not move. It returns, per chunk of discs, the
largest squared displacement since the neighbour lists were built. Leapfrog is symplectic: with
no damping the energy (with KE = m v(n-1/2).v(n+1/2)/2) shows no secular drift.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from . import (
    _jit,  # noqa: F401  (sets the kernel cache before any kernel is defined)
    contacts,
)
from .contacts import FASTMATH

_JIT: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": FASTMATH}


@nb.njit(inline="always", **_JIT)
def _local(f, v, alpha):
    if v > 0.0:
        return f - alpha * abs(f)
    if v < 0.0:
        return f + alpha * abs(f)
    return f


@nb.njit(parallel=True, **_JIT)
def gather_kick_drift(
    nchunks,
    x,
    y,
    th,
    vx,
    vy,
    om,
    r,
    inv_m,
    inv_i,
    free,
    kax,
    kay,
    trow_start,
    tpair,
    pfx,
    pfy,
    pft,
    fx,
    fy,
    tq,
    gx,
    gy,
    g,
    dt,
    alpha_g,
    alpha_loc,
    rotate,
    frictional,
    drift,
    save_prev,
    vxp,
    vyp,
    omp,
    x_ref,
    y_ref,
    track,
    diss,
    work,
    dash,
    pdx,
    pdy,
    pdt,
    dfx,
    dfy,
    dtq,
    out_disp2,
):
    """Gather forces, kick, and (if ``drift``) move. See the module docstring. SI units;
    (gx, gy) is the body acceleration (gravity and base-frame inertia), g gravity's size.

    With ``dash`` it gathers the dashpot part of each disc's force the same way (dfx, dfy, dtq
    started by the contact kernels, pdx, pdy, pdt per pair) and books its power with the
    step's mean velocity, -F_d . (v(n-1/2) + v(n+1/2))/2 dt: the work it does in leapfrog,
    exactly, so that the dashpots' books are as accurate as the kinetic energy's."""
    n = x.size
    h = 0.5 * alpha_g * dt
    c0 = (1.0 - h) / (1.0 + h)
    c1 = dt / (1.0 + h)
    for c in nb.prange(nchunks):
        lo = c * n // nchunks
        hi = (c + 1) * n // nchunks
        dmax = 0.0
        for i in range(lo, hi):
            fxi = fx[i]
            fyi = fy[i]
            tqi = tq[i]
            for m in range(trow_start[i], trow_start[i + 1]):
                k = tpair[m]
                fxi -= pfx[k]
                fyi -= pfy[k]
                if frictional:
                    tqi += r[i] * pft[k]
            fx[i] = fxi
            fy[i] = fyi
            tq[i] = tqi
            if free[i] == 0:
                continue
            dxi = 0.0
            dyi = 0.0
            dti = 0.0
            if dash:
                dxi = dfx[i]
                dyi = dfy[i]
                dti = dtq[i]
                for m in range(trow_start[i], trow_start[i + 1]):
                    k = tpair[m]
                    dxi -= pdx[k]
                    dyi -= pdy[k]
                    dti += r[i] * pdt[k]
            if save_prev:
                vxp[i] = vx[i]
                vyp[i] = vy[i]
                omp[i] = om[i]
            im = inv_m[i]
            if free[i] == 2:
                # Prescribed acceleration (fixed or zero): the disc ignores its forces; what
                # drives it does work m a - F_contact - m g on it, booked as input.
                vxo = vx[i]
                vyo = vy[i]
                vx[i] += kax[i] * dt
                vy[i] += kay[i] * dt
                if track:
                    vmx = 0.5 * (vxo + vx[i])
                    vmy = 0.5 * (vyo + vy[i])
                    work[i] += ((kax[i] - gx) / im - fxi) * vmx * dt
                    work[i] += ((kay[i] - gy) / im - fyi) * vmy * dt
                    if dash:
                        # Its spin is not integrated: it turns at om (if at all).
                        diss[i] -= (dxi * vmx + dyi * vmy + dti * om[i]) * dt
                if drift:
                    x[i] += vx[i] * dt
                    y[i] += vy[i] * dt
                    d2 = (x[i] - x_ref[i]) ** 2 + (y[i] - y_ref[i]) ** 2
                    if d2 > dmax:
                        dmax = d2
                continue
            # Gravity, plus the inertial force of base shaking in the base frame.
            fxi += gx / im
            fyi += gy / im
            if alpha_loc > 0.0:
                fxi = _local(fxi, vx[i], alpha_loc)
                fyi = _local(fyi, vy[i], alpha_loc)
            vxo = vx[i]
            vyo = vy[i]
            vx[i] = c0 * vxo + c1 * fxi * im
            vy[i] = c0 * vyo + c1 * fyi * im
            if track:
                vmx = 0.5 * (vxo + vx[i])
                vmy = 0.5 * (vyo + vy[i])
                if alpha_g > 0.0:
                    diss[i] += alpha_g / im * (vmx * vmx + vmy * vmy) * dt
                if dash:
                    diss[i] -= (dxi * vmx + dyi * vmy) * dt
                # Work of the base-shaking inertial force (gravity is in the potential).
                work[i] += (gx * vmx + (gy + g) * vmy) / im * dt
            if rotate:
                if alpha_loc > 0.0:
                    tqi = _local(tqi, om[i], alpha_loc)
                omo = om[i]
                om[i] = c0 * omo + c1 * tqi * inv_i[i]
                if track and alpha_g > 0.0 and inv_i[i] > 0.0:
                    wm = 0.5 * (omo + om[i])
                    diss[i] += alpha_g / inv_i[i] * wm * wm * dt
                if dash:
                    diss[i] -= dti * 0.5 * (omo + om[i]) * dt
            if drift:
                x[i] += vx[i] * dt
                y[i] += vy[i] * dt
                th[i] += om[i] * dt
                ddx = x[i] - x_ref[i]
                ddy = y[i] - y_ref[i]
                d2 = ddx * ddx + ddy * ddy
                if d2 > dmax:
                    dmax = d2
        out_disp2[c] = dmax


@nb.njit(parallel=True, **_JIT)
def drift_only(nchunks, x, y, th, vx, vy, om, free, dt, x_ref, y_ref, out_disp2):
    """Move discs by v dt (the second half of a step split at a recording point)."""
    n = x.size
    for c in nb.prange(nchunks):
        lo = c * n // nchunks
        hi = (c + 1) * n // nchunks
        dmax = 0.0
        for i in range(lo, hi):
            if free[i] == 0:
                continue
            x[i] += vx[i] * dt
            y[i] += vy[i] * dt
            th[i] += om[i] * dt
            d2 = (x[i] - x_ref[i]) ** 2 + (y[i] - y_ref[i]) ** 2
            if d2 > dmax:
                dmax = d2
        out_disp2[c] = dmax


@nb.njit(parallel=True, **_JIT)
def finite_check(x, y, vx, vy):
    """Index of the first disc with a non-finite position or velocity, or -1."""
    n = x.size
    bad = np.full(n, False)
    for i in nb.prange(n):
        bad[i] = not (
            math.isfinite(x[i])
            and math.isfinite(y[i])
            and math.isfinite(vx[i])
            and math.isfinite(vy[i])
        )
    for i in range(n):
        if bad[i]:
            return i
    return -1


@nb.njit(**_JIT)
def _lists_stale(disp2, skin):
    return 2.0 * math.sqrt(disp2.max()) > skin


@nb.njit(**_JIT)
def run_steps(
    nsteps,
    stop_before_drift,
    drift_pending,
    skin,
    nchunks,
    x,
    y,
    th,
    vx,
    vy,
    om,
    r,
    inv_m,
    inv_i,
    mat,
    free,
    kax,
    kay,
    row_start,
    pair_j,
    trow_start,
    tpair,
    hist,
    pfx,
    pfy,
    pft,
    fx,
    fy,
    tq,
    diss,
    work,
    estart,
    eelem,
    corners,
    ecen,
    evel,
    eom,
    emat,
    ehist,
    efx,
    efy,
    eqx,
    eqy,
    laws,
    thickness,
    dt,
    g,
    alpha_g,
    alpha_loc,
    frictional,
    frictional_e,
    rotate,
    damped,
    track,
    store,
    has_elements,
    vxp,
    vyp,
    omp,
    x_ref,
    y_ref,
    disp2,
    kin,
    mass_dashpot=False,
):
    """Up to ``nsteps`` whole steps (drift if pending, contact forces, gather + kick + drift)
    without returning to Python. Returns (steps done, drift pending, lists stale): it stops
    early, before computing forces on stale lists, as soon as a disc has moved more than half
    the skin since the lists were built; the caller rebuilds them and calls again.
    ``mass_dashpot`` reads the dashpot tables as rates gamma (1/s), c = m_eff gamma (the LAMMPS
    convention, see :mod:`tsunami2d.contacts`); by default they are damping ratios."""
    moving, k_next, m_elem, m_start, m_tab, pivot, corners0, corners_ref, base, b_tab = kin
    gx = 0.0
    gy = -g
    # The dashpots' books (see gather_kick_drift): scratch that each step's contact kernels
    # overwrite before the gather reads it, only when the budget is tracked and dashpots exist.
    dash = track and damped
    npd = pair_j.size if dash else 0
    nd = x.size if dash else 0
    pdx = np.empty(npd)
    pdy = np.empty(npd)
    pdt = np.empty(npd)
    dfx = np.empty(nd)
    dfy = np.empty(nd)
    dtq = np.empty(nd)
    e2 = 0.0
    done = 0
    while done < nsteps:
        if drift_pending:
            drift_only(nchunks, x, y, th, vx, vy, om, free, dt, x_ref, y_ref, disp2)
            drift_pending = False
            if _lists_stale(disp2, skin):
                return done, False, True
        t = (k_next + done) * dt  # time of this step's forces
        if moving:
            e2 = move_elements(t, m_elem, m_start, m_tab, pivot, corners0, corners, ecen, evel,
                               eom, corners_ref)  # fmt: skip
            if _elements_stale(disp2, e2, skin):
                return done, False, True
        if base:
            gx = -_interp(b_tab, 0, b_tab.shape[0], t, 1)
            gy = -g - _interp(b_tab, 0, b_tab.shape[0], t, 2)
        contacts.pair_forces(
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
            mass_dashpot,
        )
        if has_elements:
            contacts.element_forces(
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
                frictional_e,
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
                mass_dashpot,
            )
        hold = stop_before_drift and done == nsteps - 1
        gather_kick_drift(
            nchunks,
            x,
            y,
            th,
            vx,
            vy,
            om,
            r,
            inv_m,
            inv_i,
            free,
            kax,
            kay,
            trow_start,
            tpair,
            pfx,
            pfy,
            pft,
            fx,
            fy,
            tq,
            gx,
            gy,
            g,
            dt,
            alpha_g,
            alpha_loc,
            rotate,
            frictional,
            not hold,
            hold,
            vxp,
            vyp,
            omp,
            x_ref,
            y_ref,
            track,
            diss,
            work,
            dash,
            pdx,
            pdy,
            pdt,
            dfx,
            dfy,
            dtq,
            disp2,
        )
        done += 1
        if hold:
            drift_pending = True
        elif _elements_stale(disp2, e2, skin):
            return done, False, True
    return done, drift_pending, False


@nb.njit(**_JIT)
def _elements_stale(disp2, e2, skin):
    d = math.sqrt(disp2.max())
    return max(2.0 * d, d + math.sqrt(e2)) > skin


@nb.njit(inline="always", **_JIT)
def _interp(tab, lo, hi, t, col):
    """Linear interpolation of column ``col`` of rows lo..hi-1 of ``tab`` (column 0: time),
    held constant outside the table."""
    if t <= tab[lo, 0]:
        return tab[lo, col]
    if t >= tab[hi - 1, 0]:
        return tab[hi - 1, col]
    a = lo
    b = hi - 1
    while b - a > 1:
        m = (a + b) // 2
        if tab[m, 0] <= t:
            a = m
        else:
            b = m
    w = (t - tab[a, 0]) / (tab[b, 0] - tab[a, 0])
    return tab[a, col] + w * (tab[b, col] - tab[a, col])


@nb.njit(**_JIT)
def move_elements(t, m_elem, m_start, m_tab, pivot, corners0, corners, ecen, evel, eom,
                  corners_ref):  # fmt: skip
    """Place each moving element at time t (s): its reference corners shifted by (dx, dy) and
    turned by theta about its pivot, with the velocity (vx, vy) of the pivot's image and the
    angular velocity omega. Table columns: t, dx, dy, theta, vx, vy, omega. Returns the
    largest squared corner displacement since the lists were built."""
    e2 = 0.0
    for k in range(m_elem.size):
        e = m_elem[k]
        lo = m_start[k]
        hi = m_start[k + 1]
        dx = _interp(m_tab, lo, hi, t, 1)
        dy = _interp(m_tab, lo, hi, t, 2)
        th = _interp(m_tab, lo, hi, t, 3)
        vx = _interp(m_tab, lo, hi, t, 4)
        vy = _interp(m_tab, lo, hi, t, 5)
        w = _interp(m_tab, lo, hi, t, 6)
        c = math.cos(th)
        s = math.sin(th)
        px = pivot[e, 0]
        py = pivot[e, 1]
        cx = 0.0
        cy = 0.0
        for j in range(4):
            ax = corners0[e, j, 0] + dx - px
            ay = corners0[e, j, 1] + dy - py
            corners[e, j, 0] = px + c * ax - s * ay
            corners[e, j, 1] = py + s * ax + c * ay
            cx += corners[e, j, 0]
            cy += corners[e, j, 1]
            d2 = (corners[e, j, 0] - corners_ref[e, j, 0]) ** 2 + (
                corners[e, j, 1] - corners_ref[e, j, 1]) ** 2  # fmt: skip
            if d2 > e2:
                e2 = d2
        cx *= 0.25
        cy *= 0.25
        ecen[e, 0] = cx
        ecen[e, 1] = cy
        # Velocity of the centre: the turned translation rate plus omega x (centre - pivot).
        evel[e, 0] = c * vx - s * vy - w * (cy - py)
        evel[e, 1] = s * vx + c * vy + w * (cx - px)
        eom[e] = w
    return e2
