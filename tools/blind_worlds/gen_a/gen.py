#!/usr/bin/python3
"""gen_a -- independent simulator of urban driver-attention studies.

World flavour: urban streets, right-hand traffic, LEFT-HAND-DRIVE ego car (driver sits
on the left, eye point about +0.35 m to the left of the vehicle centre line).  The ego
often stops at give-way lines.

Families (--family NAME):
  urban_junction    T-junction.  Ego mostly comes up the minor stem and turns left or
                    right onto the major road after giving way (stops ~75 % of the
                    time); sometimes drives along the major road (straight, right into
                    the stem, or left into the stem across oncoming traffic).  Medium
                    traffic, parked cars, pedestrians on pavements and crossing the arms,
                    cyclists.  Medium sensors.  Low laps: phone, daydream, one-sided,
                    late, partly attentive, a little fast inattention.
  busy_crossing     Pedestrian (zebra) crossing on a busy shopping street: dense
                    pedestrians crossing and walking, cyclists in cycle lanes, parked cars
                    both sides, dense oncoming traffic.  Poorer perception (noisier,
                    lower detection rate, shorter range, more clutter, occlusion by parked
                    cars) and a noisier, slower head tracker with a narrower range.
                    Low laps: static-focused, phone, daydream, fast, late, partly.
  fast_inattention  Four-way cross-roads with give-way lines on the minor arms; ego
                    comes from a minor arm, goes straight / left / right.  Traffic sparse
                    to dense per lap.  Good sensors.  Low laps are dominated by fast
                    inattention (gaze shifts 30-90 /min to empty directions or between
                    fixed in-car directions), partly-fast laps and one-sided laps.
  mixed_city        Every lap picks one of the three sites; every behaviour kind; sensor
                    qualities drawn over the full ranges.

Run  python3 gen.py --help,  --list-families,  --self-test.
"""
import argparse
import math
import os
import sys
import time

import numpy as np

DEG = 180.0 / math.pi
FAMILIES = {
    'urban_junction': 'T-junction, ego gives way from the stem (or drives the major road); '
                      'medium traffic; phone/daydream/one-sided/late/partly low laps',
    'busy_crossing': 'zebra crossing on a busy street; dense pedestrians, cyclists, parked cars; '
                     'poor sensors; static-focused/phone/daydream/fast/late/partly low laps',
    'fast_inattention': 'four-way cross-roads with give-way lines; sparse..dense; good sensors; '
                        'low laps mostly fast inattention (as many gaze shifts as attentive)',
    'mixed_city': 'each lap at a random one of the three sites; all behaviours; sensors drawn '
                  'over the full ranges',
}
LOW_KINDS = ['fast', 'daydream', 'phone', 'one_sided', 'late', 'static', 'partly']
FAM_LOW = {
    'urban_junction': {'phone': .25, 'daydream': .2, 'one_sided': .2, 'late': .15, 'partly': .15, 'fast': .05},
    'busy_crossing': {'static': .3, 'phone': .2, 'daydream': .15, 'fast': .15, 'late': .1, 'partly': .1},
    'fast_inattention': {'fast': .6, 'partly': .25, 'one_sided': .15},
    'mixed_city': {'fast': .18, 'daydream': .14, 'phone': .16, 'one_sided': .13, 'late': .13,
                   'static': .12, 'partly': .14},
}
ARMS = {'E': (1.0, 0.0), 'N': (0.0, 1.0), 'W': (-1.0, 0.0), 'S': (0.0, -1.0)}
SITE_EXT = 75.0      # site polygon extends this far along each arm
SITE_HW = 11.0       # half width of site polygon
SIZES = {'car': (1.8, 4.5), 'van': (2.0, 5.6), 'ped': (0.6, 0.6), 'cyc': (0.7, 1.8)}
CLASS_OUT = {'car': 'vehicle', 'van': 'vehicle', 'ped': 'pedestrian', 'cyc': 'cyclist'}


class BadArg(Exception):
    pass


# ----------------------------------------------------------------------------- geometry
def right_of(v):
    return np.array([v[1], -v[0]])


def lane_pt(arm, d, inbound, off=1.75):
    u = np.array(ARMS[arm])
    v = -u if inbound else u
    return d * u + off * right_of(v)


def resample(pts, step=0.5):
    pts = np.asarray(pts, float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-6])
    pts = pts[keep]
    cum = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    n = max(2, int(cum[-1] / step) + 1)
    s = np.linspace(0, cum[-1], n)
    return np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], 1), s


def route(a, b, d_in, d_out, off=1.75, r0=6.0):
    """Path from arm a (inbound) to arm b (outbound) through the centre."""
    p0 = lane_pt(a, d_in, True, off)
    p1 = lane_pt(a, r0, True, off)
    q1 = lane_pt(b, r0, False, off)
    q0 = lane_pt(b, d_out, False, off)
    ua, ub = -np.array(ARMS[a]), np.array(ARMS[b])
    cross = ua[0] * ub[1] - ua[1] * ub[0]
    if abs(cross) < 1e-6:
        curve = [p1, q1]
    else:
        # intersection of the two lane lines
        A = np.array([ua, -ub]).T
        lam = np.linalg.solve(A, q1 - p1)
        c = p1 + lam[0] * ua
        tt = np.linspace(0, 1, 16)[:, None]
        curve = list((1 - tt) ** 2 * p1 + 2 * (1 - tt) * tt * c + tt ** 2 * q1)
    pts, cum = resample([p0] + curve + [q0])
    s_line = float(np.hypot(*(p1 - p0)))
    return pts, cum, s_line


def straight(p0, p1):
    return resample([p0, p1])


def heading_of(pts):
    d = np.gradient(pts, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


# ----------------------------------------------------------------------------- agents
class Agent:
    __slots__ = ('kind', 'typ', 'pts', 'cum', 'tk', 'sk', 'w', 'l', 'static')

    def __init__(self, kind, typ, pts, cum, tk, sk, static=False):
        self.kind, self.typ = kind, typ
        self.pts, self.cum = pts, cum
        self.tk, self.sk = np.asarray(tk, float), np.asarray(sk, float)
        w, l = SIZES[typ]
        self.w, self.l = w, l
        self.static = static

    def pos(self, t):
        t = np.asarray(t, float)
        s = np.interp(t, self.tk, self.sk)
        valid = (t >= self.tk[0]) & (t <= self.tk[-1])
        x = np.interp(s, self.cum, self.pts[:, 0])
        y = np.interp(s, self.cum, self.pts[:, 1])
        return x, y, valid

    def speed(self, t):
        dt = 0.2
        s1 = np.interp(t + dt, self.tk, self.sk)
        s0 = np.interp(t - dt, self.tk, self.sk)
        return (s1 - s0) / (2 * dt)


def const_motion(t0, L, v):
    return [t0, t0 + L / v], [0.0, L]


def parked(p, heading_vec, typ='car'):
    p = np.asarray(p, float)
    u = np.asarray(heading_vec, float)
    pts = np.array([p - 0.01 * u, p + 0.01 * u])
    return Agent('parked', typ, pts, np.array([0, 0.02]), [-1e6, 1e6], [0.01, 0.01], static=True)


def simulate(t0, s_end, v_cruise, s_line, v_line, zone, stop_prob, occ, win, min_wait,
             max_wait, dt, rng, acc=1.8, dec=2.2, s0=0.0, cap=None):
    """Longitudinal driver model with give-way logic. occ: list of (t0,t1) intervals when the
    conflict area is occupied by road users with priority; win=(a,b) time window relative
    to departure that must be free.  Returns times, s, wait-interval."""
    s, v, t = s0, v_cruise, t0
    state, decided, plan_stop, t_dep = 'app', False, False, None
    za, zb, vz = zone
    T, S = [t], [s]
    wait = None
    a, b = win

    def busy(tc):
        for o0, o1 in occ:
            if o1 > tc + a and o0 < tc + b:
                return True
        return False

    def clear_from(tc):
        for _ in range(200):
            hit = [o1 for o0, o1 in occ if o1 > tc + a and o0 < tc + b]
            if not hit:
                return tc
            tc = max(hit) - a + 0.1
        return tc
    n = 0
    while s < s_end and n < 200000:
        n += 1
        vt = v_cruise
        if cap is not None:
            if cap[0] - 40 < s < cap[1]:
                vt = min(vt, max(cap[2], math.sqrt(cap[2] ** 2 + 2 * 1.2 * max(cap[0] - s, 0.0))))
        if state == 'app':
            dist = s_line - s
            if not decided and dist < max(25.0, v * v / (2 * dec) + 10.0):
                decided = True
                t_arr = t + max(dist, 0) / max((v + max(v_line, 1.0)) / 2, 1.0)
                plan_stop = (rng.random() < stop_prob) or busy(t_arr)
            if dist > 0:
                if decided and plan_stop:
                    vt = min(vt, math.sqrt(2 * dec * max(dist - 0.3, 0.0)) + 0.05)
                else:
                    vt = min(vt, math.sqrt(v_line ** 2 + 2 * dec * dist))
            if decided and plan_stop and dist < 0.8 and v < 0.8:
                state, v = 'wait', 0.0
                t_dep = clear_from(t + min_wait)
                if t_dep > t + 0.5 * max_wait:
                    # impatience: accept a shorter gap after a long wait
                    a, b = min(a, 0.0), max(0.6 * b, 1.5)
                    t_dep = min(t_dep, clear_from(t + 0.5 * max_wait))
                if t_dep > t + max_wait:
                    a, b = 0.0, 1.2
                    t_dep = min(clear_from(t + max_wait), t + max_wait + 2.0)
                wait = (t, t_dep)
            elif dist <= 0:
                state = 'go'
        if state == 'wait':
            v = 0.0
            if t >= t_dep:
                state = 'go'
        if state != 'wait':
            if za <= s <= zb or (state == 'app' and s_line - s < 1 and s_line - s > -1):
                vt = min(vt, vz)
            if vt > v:
                v = min(vt, v + acc * dt)
            else:
                v = max(vt, v - 3.5 * dt)
        s += v * dt
        t += dt
        T.append(t)
        S.append(s)
    return np.array(T), np.array(S), wait


def occupancy(agents, zpts, radius, t_grid):
    """Intervals when any agent is within radius of any of zpts."""
    out = []
    zc = zpts.mean(0)
    zr = float(np.max(np.hypot(*(zpts - zc).T))) + radius
    for ag in agents:
        m0 = (t_grid >= ag.tk[0]) & (t_grid <= ag.tk[-1])
        if not m0.any():
            continue
        tv = t_grid[m0]
        x, y, val = ag.pos(tv)
        near = np.hypot(x - zc[0], y - zc[1]) < zr
        if not near.any():
            continue
        tv, x, y = tv[near], x[near], y[near]
        d2 = np.min((x[:, None] - zpts[None, :, 0]) ** 2 + (y[:, None] - zpts[None, :, 1]) ** 2, axis=1)
        m = d2 < radius * radius
        if m.any():
            idx = np.flatnonzero(m)
            br = np.flatnonzero(np.diff(tv[idx]) > 0.15)
            starts = np.concatenate([[idx[0]], idx[br + 1]])
            ends = np.concatenate([idx[br], [idx[-1]]])
            for i0, i1 in zip(starts, ends):
                out.append((tv[i0] - 0.1, tv[i1] + 0.1))
    out.sort()
    return out


def poisson_times(rng, rate_per_min, t0, t1, min_gap=0.0):
    lam = rate_per_min / 60.0
    ts, t = [], t0
    if lam <= 0:
        return ts
    while True:
        t += rng.exponential(1.0 / lam)
        if ts and t - ts[-1] < min_gap:
            t = ts[-1] + min_gap + rng.exponential(0.5)
        if t > t1:
            return ts
        ts.append(t)


# ----------------------------------------------------------------------------- lap world
class LapWorld:
    pass


def parked_along(rng, arms, density, d0, d1, lat, skip=None):
    out = []
    for arm in arms:
        u = np.array(ARMS[arm])
        for side in (+1, -1):
            if rng.random() < 0.25 * (1 - density):
                continue
            n = right_of(u) * side
            d = d0 + rng.uniform(0, 6)
            while d < d1:
                typ = 'van' if rng.random() < 0.15 else 'car'
                L = SIZES[typ][1]
                if skip is None or not skip(arm, d):
                    out.append(parked(d * u + lat * n, u * (1 if rng.random() < .5 else -1), typ))
                d += L + 1.0 + rng.exponential(1.0 + 25.0 * (1 - density) ** 2)
    return out


def build_lap(site, man, fam_p, rng):
    """site: tjunction/crossroads/zebra; man: manoeuvre e.g. 'S-W'."""
    W = LapWorld()
    W.site, W.man = site, man
    dens = float(np.clip(fam_p['density'] * rng.uniform(0.5, 1.5), 0.05, 1.0))
    W.density = dens
    T0, T1 = -45.0, 150.0
    tg = np.arange(T0, T1, 0.1)
    prio, others = [], []
    a, b = man.split('-')
    d_in = rng.uniform(180, 240)
    d_out = rng.uniform(160, 200)
    cruise = rng.uniform(10.5, 13.5)
    if site == 'zebra':
        cruise = rng.uniform(7.5, 9.5)
    E = 30.0
    # ---------------- traffic with priority
    if site in ('tjunction', 'crossroads'):
        arms = ['E', 'W', 'S'] + (['N'] if site == 'crossroads' else [])
        W.vs = {}
        for src, dst_main in (('W', 'E'), ('E', 'W')):
            vs = rng.uniform(9.0, 13.0)
            W.vs[src] = W.vs[dst_main + 'x'] = vs
            last_turn = -1e9
            for t0 in poisson_times(rng, dens * rng.uniform(3, 11), T0, T1, 2.0):
                if t0 - last_turn < 4.0:
                    continue
                r = rng.random()
                dst = dst_main
                if r < 0.18:
                    dst = 'S'
                elif r < 0.30 and site == 'crossroads':
                    dst = 'N'
                pts, cum, sl = route(src, dst, 160, 160)
                typ = 'van' if rng.random() < 0.15 else 'car'
                if dst == dst_main:
                    v = vs + rng.normal(0, 0.3)
                    tk, sk = const_motion(t0, cum[-1], v)
                else:
                    last_turn = t0
                    tk, sk, _ = simulate(t0, cum[-1], vs, sl, 4.0, (sl, sl + 15, 4.5), 0.0, [], (0, 0),
                                         0, 0, 0.2, rng)
                prio.append(Agent('veh', typ, pts, cum, tk, sk))
            for t0 in poisson_times(rng, dens * rng.uniform(0.5, 2.5), T0, T1, 3.0):
                pts, cum, sl = route(src, dst_main, 160, 160, off=3.2)
                tk, sk = const_motion(t0, cum[-1], rng.uniform(3.8, 6.5))
                prio.append(Agent('cyc', 'cyc', pts, cum, tk, sk))
        # pedestrians crossing arms near the junction (priority over turning cars)
        xarms = [x for x in arms if x != a]     # not across the ego's approach arm
        for t0 in poisson_times(rng, dens * rng.uniform(1, 5), T0, T1):
            arm = xarms[rng.integers(len(xarms))]
            u = np.array(ARMS[arm])
            n = right_of(u)
            dd = rng.uniform(8.5, 10.5)
            sd = 1 if rng.random() < .5 else -1
            p0 = dd * u + sd * 7.5 * n + rng.uniform(2, 8) * u
            p1 = dd * u + sd * 7.0 * n
            p2 = dd * u - sd * 7.0 * n
            p3 = p2 + rng.uniform(2, 10) * u
            pts, cum = resample([p0, p1, p2, p3])
            tk, sk = const_motion(t0, cum[-1], rng.uniform(1.0, 1.6))
            prio.append(Agent('pedx', 'ped', pts, cum, tk, sk))
        # traffic on the other minor arm (crossroads), yields to major
        if site == 'crossroads':
            last = -1e9
            major = [g for g in prio if g.kind in ('veh', 'cyc')]
            om = 'N' if a == 'S' else 'S'
            for t0 in poisson_times(rng, dens * rng.uniform(1, 4), T0, T1, 12.0):
                r = rng.random()
                dst = {'N': 'S', 'S': 'N'}[om] if r < .6 else (('W', 'E') if om == 'N' else ('E', 'W'))[int(r < .8)]
                pts, cum, sl = route(om, dst, 160, 160)
                zp = pts[(cum > sl) & (cum < sl + 14)]
                occ = occupancy(major, zp, 3.0, tg)
                t0 = max(t0, last + 2.0)
                vz = 6.5 if dst == 'S' else 4.5
                tk, sk, wt = simulate(t0, cum[-1], rng.uniform(9, 12), sl, 3.0, (sl, sl + 14, vz), 0.5, occ,
                                      (-0.5, 4.5), 0.5, 20, 0.2, rng)
                last = float(np.interp(sl + 14, sk, tk))
                prio.append(Agent('veh', 'car', pts, cum, tk, sk))
        # pavement walkers
        for t0 in poisson_times(rng, dens * rng.uniform(4, 12), T0, T1):
            arm = arms[rng.integers(len(arms))]
            u = np.array(ARMS[arm])
            n = right_of(u) * (1 if rng.random() < .5 else -1)
            lat = rng.uniform(7.0, 9.0)
            da, db = rng.uniform(10, 120), rng.uniform(10, 120)
            pts, cum = straight(da * u + lat * n, db * u + lat * n)
            tk, sk = const_motion(t0, max(cum[-1], 1.0), rng.uniform(1.0, 1.6))
            others.append(Agent('pedw', 'ped', pts, cum, tk, sk))
        others += parked_along(rng, arms, dens, 16.0, 160.0, 4.6)
        # ego
        pts, cum, s_line = route(a, b, d_in + E, d_out + E)
        turn = (a, b) not in (('S', 'N'), ('N', 'S'), ('W', 'E'), ('E', 'W'))
        lt = 13.0 if turn else 12.0
        W.zone_s = (s_line, s_line + lt)
        zp = pts[(cum > s_line - 1) & (cum < s_line + lt + 6)]
        minor = a in ('S', 'N')
        if minor:
            stop_p = fam_p['stop_prob']
            pr = prio
            v_line = 2.5
        else:  # on the major road
            stop_p = 0.0
            v_line = 4.0 if turn else 7.0
            if b == 'S' and a == 'E':   # left turn across oncoming
                pr = [g for g in prio if g.kind == 'pedx' or (g.kind in ('veh', 'cyc') and
                                                               np.hypot(*(g.pts[0] - lane_pt('W', 160, True))) < 3)]
            else:
                pr = [g for g in prio if g.kind == 'pedx']
        occ = occupancy(pr, zp, 3.0, tg)
        vz = (4.0 if b == {'S': 'E', 'N': 'W', 'W': 'S', 'E': 'N'}[a] else 5.0) if turn else (6.5 if minor else 7.0)
        W.check = {}
        if minor:
            W.check = {'left': lane_pt({'S': 'W', 'N': 'E'}[a], 35, True),
                       'right': lane_pt({'S': 'E', 'N': 'W'}[a], 35, True)}
        elif a == 'E' and b == 'S':
            W.check = {'ahead': lane_pt('W', 45, True)}
        W.zone = ('disc', 10.0)
        gap = fam_p['gap']
    else:  # zebra
        arms = ['N', 'S']
        for tg0 in poisson_times(rng, dens * rng.uniform(2.5, 7), T0, T1):
            # pedestrians arrive at the crossing alone or in small groups
            sd = 1 if rng.random() < .5 else -1
            yg = rng.uniform(-1.2, 1.2)
            vg = rng.uniform(1.0, 1.5)
            for m in range(1 + rng.poisson(0.8)):
                t0 = tg0 + (rng.uniform(0, 1.5) if m else 0.0)
                yz = float(np.clip(yg + rng.normal(0, 0.4), -1.6, 1.6))
                along = rng.uniform(3, 15) * (1 if rng.random() < .5 else -1)
                p0 = np.array([sd * 8.5, yz + along])
                p1 = np.array([sd * 7.5, yz])
                p2 = np.array([-sd * 7.5, yz])
                p3 = np.array([-sd * 8.5, yz + rng.uniform(3, 15) * (1 if rng.random() < .5 else -1)])
                pts, cum = resample([p0, p1, p2, p3])
                v = vg * rng.uniform(0.92, 1.08)
                l1 = np.hypot(*(p1 - p0))
                wt = rng.uniform(0, 2.0)
                tk = [t0, t0 + l1 / v, t0 + l1 / v + wt, t0 + wt + cum[-1] / v]
                sk = [0, l1, l1 + 0.01, cum[-1]]
                prio.append(Agent('pedx', 'ped', pts, cum, tk, sk))
        peds = list(prio)
        # cyclists in cycle lanes (yield at zebra)
        for sd, (p0, p1) in ((1, ((4.25, -170), (4.25, 170))), (-1, ((-4.25, 170), (-4.25, -170)))):
            zp = np.array([[sd * x, 0.0] for x in np.linspace(2.5, 6.0, 5)])
            occ = occupancy(peds, zp, 2.2, tg)
            for t0 in poisson_times(rng, dens * rng.uniform(1, 4), T0, T1, 3):
                pts, cum = straight(p0, p1)
                sl = 170 - 4.0
                tk, sk, _ = simulate(t0, cum[-1], rng.uniform(4, 6.5), sl, 3.0, (sl, sl + 5, 5.0), 0.0, occ,
                                     (-0.3, 1.5), 0.3, 20, 0.2, rng)
                prio.append(Agent('cyc', 'cyc', pts, cum, tk, sk))
        # oncoming vehicles (yield to pedestrians)
        last_clear = -1e9
        zp = np.array([[x, 0.0] for x in np.linspace(-4.0, 0.5, 6)])
        occ_on = occupancy(peds, zp, 2.3, tg)
        for t0 in poisson_times(rng, dens * rng.uniform(5, 13), T0, T1, 2.5):
            pts, cum = straight((-1.75, 170), (-1.75, -170))
            sl = 170 - 5.5
            v = rng.uniform(7, 10)
            t0 = max(t0, last_clear + 2.5 - sl / v)
            tk, sk, _ = simulate(t0, cum[-1], v, sl, 5.0, (sl, sl + 8, 6.0), 0.0, occ_on, (-0.3, 2.5),
                                 0.3, 25, 0.2, rng)
            last_clear = float(np.interp(sl + 8, sk, tk))
            prio.append(Agent('veh', 'van' if rng.random() < .15 else 'car', pts, cum, tk, sk))
        for t0 in poisson_times(rng, dens * rng.uniform(8, 22), T0, T1):
            sd = 1 if rng.random() < .5 else -1
            x = sd * rng.uniform(8.0, 10.5)
            ya, yb = rng.uniform(-130, 130), rng.uniform(-130, 130)
            pts, cum = straight((x, ya), (x, yb))
            tk, sk = const_motion(t0, max(cum[-1], 1.0), rng.uniform(0.9, 1.6))
            others.append(Agent('pedw', 'ped', pts, cum, tk, sk))
        others += parked_along(rng, ['N', 'S'], max(dens, 0.5), 9.0, 165.0, 6.0)
        pts, cum = straight((1.75, -(d_in + E)), (1.75, d_out + E))
        s_line = d_in + E - 5.5
        W.zone_s = (s_line, s_line + 9.0)
        zp = np.array([[x, 0.0] for x in np.linspace(-0.5, 4.0, 5)])
        occ = occupancy(peds, zp, 2.0, tg)
        stop_p, v_line, vz = 0.0, 4.5, 6.0
        W.check = {'left': np.array([-8.0, 0.5]), 'right': np.array([8.0, -0.5])}
        W.zone = ('rect', 9.5, 3.0)
        gap = (-0.3, fam_p['gap'][1] * 0.5)
    # ---------------- ego
    cap = None
    if site != 'zebra':
        # do not run into the major-road stream ahead
        for k in (a, b + 'x'):
            if k in W.vs:
                cruise = min(cruise, W.vs[k] - 0.4)
        cap = (s_line - SITE_EXT - 2, s_line + SITE_EXT + 10, rng.uniform(7.5, 9.5))
    tk, sk, wait = simulate(0.0, cum[-1], cruise, s_line, v_line, (W.zone_s[0], W.zone_s[1], vz),
                            stop_p, occ, gap, rng.uniform(0.4, 1.5), 18.0 if site == 'zebra' else 28.0, 0.04, rng,
                            acc=rng.uniform(1.4, 2.2), cap=cap)
    W.ego_pts, W.ego_cum, W.ego_hd = pts, cum, heading_of(pts)
    W.etk, W.esk = tk, sk
    W.s_line = s_line
    W.wait = wait
    W.rec = (0.0, float(tk[-1]))
    W.lap = (float(np.interp(20.0, sk, tk)), float(np.interp(cum[-1] - 20.0, sk, tk)))
    # vehicles that end up behind the ego in its lane keep a gap (car following)
    for g in prio:
        if g.kind == 'veh':
            keep_behind(W, g)
    prio = drop_conflicting(W, prio)
    # lead / following vehicles derived from the ego profile (no collisions)
    wdur = (wait[1] - wait[0]) if wait else 0.0
    ext_v = cruise

    if rng.random() < 0.3 + 0.5 * dens:
        h = wdur + rng.uniform(3.0, 9.0)
        ttk = np.concatenate([[tk[0] - h - 60], tk - h, [tk[-1] - h + 60]])
        ssk = np.concatenate([[sk[0] - 60 * cruise], sk, [sk[-1] + 60 * ext_v]])
        epts = np.vstack([pts[0] - (pts[1] - pts[0]) / 0.5 * 900, pts, pts[-1] + (pts[-1] - pts[-2]) / 0.5 * 900])
        ecum = np.concatenate([[-900], cum, [cum[-1] + 900]])
        others.append(Agent('lead', 'car', epts, ecum, ttk, ssk))
    if rng.random() < 0.2 + 0.5 * dens:
        h = rng.uniform(1.8, 4.0)
        tt = np.arange(tk[0] - 10, tk[-1] + 10, 0.1)
        se = np.interp(tt, tk, sk, left=None)
        se = np.where(tt < tk[0], sk[0] + (tt - tk[0]) * cruise, se)
        se = np.where(tt > tk[-1], sk[-1] + (tt - tk[-1]) * cruise, se)
        sp = np.interp(tt - h, tk, sk)
        sp = np.where(tt - h < tk[0], sk[0] + (tt - h - tk[0]) * cruise, sp)
        sf = np.minimum(sp, se - 7.5)
        sf = np.maximum.accumulate(sf)
        epts = np.vstack([pts[0] - (pts[1] - pts[0]) / 0.5 * 900, pts])
        ecum = np.concatenate([[-900], cum])
        others.append(Agent('follow', 'car', epts, ecum, tt, sf))
    # keep only agents alive during the recording
    r0, r1 = W.rec
    agents = [g for g in prio + others if g.tk[-1] > r0 and g.tk[0] < r1]
    W.agents = agents
    W.scenario = {'tjunction': 'tjunc', 'crossroads': 'xroads', 'zebra': 'zebra'}[site] + '_' + \
        (man_word(a, b))
    return W


def keep_behind(W, g, gap=8.0):
    r0, r1 = W.rec
    t0, t1 = max(g.tk[0], r0), min(g.tk[-1], r1)
    if t1 <= t0:
        return
    tt = np.arange(t0, t1, 0.1)
    ex, ey, eh, _ = ego_pose(W, tt)
    bx, by = ex - gap * np.cos(eh), ey - gap * np.sin(eh)
    # cheap test: is the agent ever near and behind the ego in its lane?
    x, y, v = g.pos(tt)
    c, s_ = np.cos(eh), np.sin(eh)
    dx = c * (x - ex) + s_ * (y - ey)
    dy = -s_ * (x - ex) + c * (y - ey)
    if not np.any((dx < 0) & (dx > -gap - 2) & (np.abs(dy) < 1.2)):
        return
    # project the point 'gap' behind the ego onto the agent path
    d2 = (bx[:, None] - g.pts[None, :, 0]) ** 2 + (by[:, None] - g.pts[None, :, 1]) ** 2
    k = np.argmin(d2, 1)
    on = d2[np.arange(len(tt)), k] < 1.0
    s_own = np.interp(tt, g.tk, g.sk)
    s_lim = np.where(on & (g.cum[k] >= s_own - gap - 3), g.cum[k], np.inf)
    if not np.isfinite(s_lim).any():
        return
    T = np.concatenate([g.tk[g.tk < t0], tt, g.tk[g.tk > t1]])
    S = np.concatenate([g.sk[g.tk < t0], np.minimum(s_own, s_lim), g.sk[g.tk > t1]])
    S = np.minimum.accumulate(S[::-1])[::-1]
    g.tk, g.sk = T, S


def drop_conflicting(W, agents):
    """Remove moving road users that would overlap the ego or an earlier road user
    (such a road user simply never came)."""
    r0, r1 = W.rec
    tt = np.arange(r0, r1, 0.1)
    ex, ey, eh, _ = ego_pose(W, tt)
    c, s_ = np.cos(eh), np.sin(eh)
    keep, P = [], []
    mov = [g for g in agents if g.kind in ('veh', 'cyc')]
    rest = []
    for g in agents:
        if g.kind == 'pedx':
            x, y, v = g.pos(tt)
            dx = c * (x - ex) + s_ * (y - ey)
            dy = -s_ * (x - ex) + c * (y - ey)
            if np.any(v & (np.abs(dx) < 3.0) & (np.abs(dy) < 1.4)):
                continue
        if g.kind not in ('veh', 'cyc'):
            rest.append(g)
    mov.sort(key=lambda g: g.tk[0])
    for g in mov:
        x, y, v = g.pos(tt)
        dx = c * (x - ex) + s_ * (y - ey)
        dy = -s_ * (x - ex) + c * (y - ey)
        lx, ly = (4.4, 1.75) if g.typ != 'cyc' else (3.2, 1.25)
        if np.any(v & (np.abs(dx) < lx) & (np.abs(dy) < ly)):
            continue
        bad = False
        for (x2, y2, v2, cyc2) in P:
            lim = 2.2 if (cyc2 or g.typ == 'cyc') else 3.2
            if np.any(v & v2 & (np.hypot(x - x2, y - y2) < lim)):
                bad = True
                break
        if bad:
            continue
        keep.append(g)
        P.append((x, y, v, g.typ == 'cyc'))
    return keep + rest


def man_word(a, b):
    if (a, b) in (('S', 'N'), ('N', 'S'), ('W', 'E'), ('E', 'W')):
        return 'straight'
    left = {'S': 'W', 'N': 'E', 'W': 'N', 'E': 'S'}
    return 'left' if left[a] == b else 'right'


def ego_pose(W, t):
    s = np.interp(t, W.etk, W.esk)
    x = np.interp(s, W.ego_cum, W.ego_pts[:, 0])
    y = np.interp(s, W.ego_cum, W.ego_pts[:, 1])
    h = np.interp(s, W.ego_cum, W.ego_hd)
    return x, y, h, s


def to_vehicle(W, t, x, y):
    ex, ey, eh, _ = ego_pose(W, t)
    dx, dy = x - ex, y - ey
    c, s = np.cos(eh), np.sin(eh)
    return c * dx + s * dy, -s * dx + c * dy


# ----------------------------------------------------------------------------- context
class Ctx:
    pass


def build_context(W, drv):
    C = Ctx()
    r0, r1 = W.rec
    g = np.arange(r0, r1 + 0.05, 0.1)
    C.g0, C.g = r0, g
    N = len(W.agents)
    ex, ey = drv['eye']
    X = np.zeros((len(g), N))
    Y = np.zeros((len(g), N))
    V = np.zeros((len(g), N), bool)
    SP = np.zeros((len(g), N))
    PX = np.zeros((len(g), N))
    PY = np.zeros((len(g), N))
    for j, ag in enumerate(W.agents):
        x, y, v = ag.pos(g)
        PX[:, j], PY[:, j] = x, y
        X[:, j], Y[:, j] = to_vehicle(W, g, x, y)
        V[:, j] = v
        SP[:, j] = ag.speed(g)
    xe, ye = X - ex, Y - ey
    dist = np.hypot(xe, ye)
    yaw = np.arctan2(ye, xe) * DEG
    if W.zone[0] == 'disc':
        inside = np.hypot(PX, PY) < W.zone[1]
    else:
        inside = (np.abs(PX) < W.zone[1]) & (np.abs(PY) < W.zone[2])
    inside &= V
    cs = np.vstack([np.zeros((1, N)), np.cumsum(inside, 0)])
    k = 60
    fut = (cs[np.minimum(np.arange(len(g)) + k, len(g)), :] - cs[:len(g), :]) > 0
    past = (np.maximum.accumulate(inside, 0) & ~inside)
    appr = -np.gradient(dist, axis=0) / 0.1 if len(g) > 1 else np.zeros_like(dist)
    kinds = [ag.kind for ag in W.agents]
    cw = np.array([{'veh': 1.0, 'cyc': 1.3, 'pedx': 1.3, 'pedw': 0.5, 'parked': 0.05, 'lead': 0.8,
                    'follow': 0.3}[k_] for k_ in kinds])
    moving = SP > 0.4
    vis = V & (dist < 100) & (np.abs(yaw) < 115) & (dist > 0.5)
    rel = cw[None, :] * np.exp(-dist / 30.0) * (0.4 + np.clip(appr / 5.0, 0, 1)) * \
        (1 + 2.5 * (fut & ~past)) * np.where(moving, 1.0, 0.12) * np.where(xe > 0, 1.0, 0.25)
    rel = np.where(vis, rel, 0.0)
    C.X, C.Y, C.V, C.dist, C.yaw, C.rel, C.vis, C.past = X, Y, V, dist, yaw, rel, vis, past
    C.fut, C.moving = fut, moving
    C.static = np.array([ag.static for ag in W.agents], bool)
    C.kinds = kinds
    _, _, _, es = ego_pose(W, g)
    C.es = es
    ph = np.full(len(g), 'exit', dtype=object)
    ph[es < W.s_line - 35] = 'approach'
    ph[(es >= W.s_line - 35) & (es < W.s_line - 0.3)] = 'near'
    ph[(es >= W.s_line - 0.3) & (es < W.zone_s[1])] = 'in'
    if W.wait:
        ph[(g >= W.wait[0]) & (g < W.wait[1])] = 'stopped'
    C.phase = ph
    return C


# ----------------------------------------------------------------------------- gaze targets
def target_angles(W, drv, tgt, t):
    ex, ey = drv['eye']
    typ = tgt[0]
    if typ == 'dir':
        return np.full(len(t), tgt[1]), np.full(len(t), tgt[2])
    if typ == 'obj':
        ag = W.agents[tgt[1]]
        x, y, v = ag.pos(t)
        if not v.any():
            return target_angles(W, drv, ('road', 0.0), t)
        idx = np.where(v, np.arange(len(t)), 0)
        idx = np.maximum.accumulate(idx)
        first = np.argmax(v)
        idx[:first] = first
        x, y = x[idx], y[idx]
        xv, yv = to_vehicle(W, t, x, y)
        h = 1.0 if ag.typ == 'ped' else 0.6
        d = np.hypot(xv - ex, yv - ey)
        return np.arctan2(yv - ey, xv - ex) * DEG, np.arctan2(h - 1.2, np.maximum(d, 2.0)) * DEG
    if typ == 'road':
        ex_, ey_, eh, es = ego_pose(W, t)
        v = np.gradient(es) / max(t[1] - t[0], 1e-3) if len(t) > 1 else np.full(len(t), 5.0)
        la = np.clip(np.abs(v) * drv['look_t'], 9.0, 40.0)
        sl = es + la
        x = np.interp(sl, W.ego_cum, W.ego_pts[:, 0])
        y = np.interp(sl, W.ego_cum, W.ego_pts[:, 1])
        xv, yv = to_vehicle(W, t, x, y)
        d = np.hypot(xv - ex, yv - ey)
        return np.arctan2(yv - ey, xv - ex) * DEG + tgt[1], np.arctan2(-1.2, d) * DEG - 1.0
    if typ == 'wpt':
        p = tgt[1]
        xv, yv = to_vehicle(W, t, np.full(len(t), p[0]), np.full(len(t), p[1]))
        d = np.hypot(xv - ex, yv - ey)
        return np.arctan2(yv - ey, xv - ex) * DEG, np.arctan2(tgt[2] - 1.2, np.maximum(d, 2.0)) * DEG
    raise ValueError(tgt)


def lognorm(rng, mean, sig=0.5):
    return float(rng.lognormal(math.log(max(mean, 0.05)) - sig * sig / 2, sig))


class Gazer:
    """Produces a sequence of (target, duration) for one lap."""

    def __init__(self, W, C, drv, modes, rng):
        self.W, self.C, self.d, self.modes, self.rng = W, C, drv, modes, rng
        self.last_mirror = -rng.uniform(0, 8)
        self.mirror_int = rng.uniform(*drv['mirror'])
        self.last_side = {'left': -10.0, 'right': -10.0, 'ahead': -10.0}
        self.phone_down = False
        self.fixed_pt = None
        self.side = drv['one_side']

    def mode_at(self, t):
        for a, b, m in self.modes:
            if a <= t < b:
                return m
        return self.modes[-1][2]

    def gi(self, t):
        return int(min(max(round((t - self.C.g0) * 10), 0), len(self.C.g) - 1))

    def mirror(self, t):
        d, rng = self.d, self.rng
        self.last_mirror = t
        self.mirror_int = rng.uniform(*d['mirror'])
        r = rng.random()
        if r < 0.35:
            m = d['mir_l']
        elif r < 0.6:
            m = d['mir_r']
        else:
            m = d['mir_c']
        return ('dir', m[0] + rng.normal(0, 1.5), m[1] + rng.normal(0, 1.0)), rng.uniform(0.35, 0.9)

    def pick_obj(self, i, w, beta):
        w = np.where(w > 1e-4, w, 0.0)
        if w.sum() <= 0:
            return None
        p = w ** beta
        p /= p.sum()
        return int(self.rng.choice(len(p), p=p))

    def next(self, t):
        m = self.mode_at(t)
        return getattr(self, 'g_' + m)(t)

    # ---- attentive
    def g_regular(self, t, only_side=None):
        d, rng, C, W = self.d, self.rng, self.C, self.W
        i = self.gi(t)
        ph = C.phase[i]
        mean_fix = 60.0 / d['rate'] - 0.12
        if t - self.last_mirror > self.mirror_int and ph != 'in' and (only_side is None or rng.random() < .4):
            return self.mirror(t)
        if rng.random() < d['p_instr'] and ph in ('approach', 'exit'):
            return ('dir', d['instr'][0] + rng.normal(0, 2), d['instr'][1] + rng.normal(0, 2)), rng.uniform(0.3, 1.0)
        rel = C.rel[i].copy()
        yaw = C.yaw[i]
        b = d['bias']
        rel *= np.where(yaw > 0, 1 + b, 1 - b)
        if only_side == 'left':
            rel[yaw < 10] *= 0.0 if ph in ('near', 'stopped') else 0.3
        elif only_side == 'right':
            rel[yaw > -10] *= 0.0 if ph in ('near', 'stopped') else 0.3
        if W.check and ph in ('near', 'stopped'):
            sides = sorted(W.check.keys(), key=lambda k: self.last_side[k])
            for sd in sides:
                if only_side and sd != only_side and sd != 'ahead':
                    continue
                tcheck = d['tcheck'] * (1.6 if (b > 0.2 and sd == 'right') or (b < -0.2 and sd == 'left') else 1.0)
                if t - self.last_side[sd] > tcheck:
                    self.last_side[sd] = t
                    m = (yaw > 20) if sd == 'left' else ((yaw < -20) if sd == 'right' else (np.abs(yaw) < 20))
                    w = np.where(m, rel, 0)
                    if w.max() > 0.02:
                        j = int(np.argmax(w))
                        hold = (d['style'] == 'hold' and ph == 'stopped')
                        return ('obj', j), (rng.uniform(2.0, 5.0) if hold else lognorm(rng, max(mean_fix, .5) * 1.2))
                    return ('wpt', W.check[sd], 0.8), lognorm(rng, max(mean_fix * 0.8, 0.35))
        p_road = {'approach': .45, 'near': .3, 'stopped': .2, 'in': .4, 'exit': .5}[ph]
        if rel.max() < 0.01:
            p_road = 0.85
        if rng.random() < p_road or rel.max() <= 0:
            if rel.max() <= 0 and rng.random() < 0.15:
                return ('dir', rng.uniform(-35, 35), rng.normal(0, 3)), lognorm(rng, mean_fix)
            return ('road', rng.normal(0, 2.0)), lognorm(rng, mean_fix * 1.2)
        j = self.pick_obj(i, rel, d['beta'])
        if j is None:
            return ('road', rng.normal(0, 2.0)), lognorm(rng, mean_fix)
        if yaw[j] > 25:
            self.last_side['left'] = t
        elif yaw[j] < -25:
            self.last_side['right'] = t
        dur = lognorm(rng, mean_fix) * (1.3 if C.moving[i, j] else 1.0)
        if d['style'] == 'hold' and ph == 'stopped' and rel[j] >= 0.6 * rel.max():
            dur = rng.uniform(2.0, 5.0)
        return ('obj', j), dur

    # ---- inattentive kinds
    def g_one_sided(self, t):
        return self.g_regular(t, only_side=self.side)

    def g_fast(self, t):
        d, rng, C = self.d, self.rng, self.C
        i = self.gi(t)
        mean_fix = max(60.0 / d['low_rate'] - 0.12, 0.35)
        r = rng.random()
        if r < 0.45:
            k = rng.integers(len(d['fixed']))
            f = d['fixed'][k]
            return ('dir', f[0] + rng.normal(0, 2.5), f[1] + rng.normal(0, 2)), lognorm(rng, mean_fix)
        if r < 0.78:
            vy = C.yaw[i][C.vis[i] & ~C.static]
            for _ in range(6):
                y = rng.uniform(-75, 75)
                if vy.size == 0 or np.min(np.abs(vy - y)) > 10 or rng.random() < 0.15:
                    break
            return ('dir', y, rng.uniform(-12, 10)), lognorm(rng, mean_fix)
        if r < 0.93:
            return ('dir', rng.normal(0, 4), rng.normal(-2, 2)), lognorm(rng, mean_fix)
        if r < 0.97:
            return self.mirror(t)
        return ('dir', d['info'][0], d['info'][1]), lognorm(rng, mean_fix)

    def g_daydream(self, t):
        d, rng = self.d, self.rng
        r = rng.random()
        if r < 0.45:
            return ('dir', rng.normal(0, 5), rng.normal(-1, 2.5)), rng.uniform(3.0, 11.0)
        if r < 0.7:
            if self.fixed_pt is not None:
                fy, _ = target_angles(self.W, d, ('wpt', self.fixed_pt, 0.0), np.array([t, t + 0.01]))
            if self.fixed_pt is None or rng.random() < 0.3 or abs(fy[0]) > 30:
                ex, ey, eh, es = ego_pose(self.W, np.array([t]))
                ang = eh[0] + rng.normal(0, 0.5)
                dd = rng.uniform(60, 200)
                self.fixed_pt = np.array([ex[0] + dd * math.cos(ang), ey[0] + dd * math.sin(ang)])
            return ('wpt', self.fixed_pt, rng.uniform(0, 5)), rng.uniform(2.5, 8.0)
        if r < 0.9:
            return ('road', rng.normal(0, 3)), rng.uniform(0.4, 1.5)
        return ('dir', rng.uniform(-40, 40), rng.normal(0, 4)), rng.uniform(0.8, 3.0)

    def g_phone(self, t):
        d, rng, C = self.d, self.rng, self.C
        self.phone_down = not self.phone_down
        if self.phone_down:
            return ('dir', d['phone'][0] + rng.normal(0, 3), d['phone'][1] + rng.normal(0, 3)), rng.uniform(1.0, 4.0)
        r = rng.random()
        if r < 0.55:
            return ('road', rng.normal(0, 3)), rng.uniform(0.5, 2.2)
        if r < 0.7:
            i = self.gi(t)
            j = self.pick_obj(i, C.rel[i], 0.5)
            if j is not None:
                return ('obj', j), rng.uniform(0.4, 1.2)
        if r < 0.78:
            return self.mirror(t)
        return ('dir', rng.normal(0, 4), rng.normal(-2, 2)), rng.uniform(0.5, 2.0)

    def g_late(self, t):
        d, rng, C, W = self.d, self.rng, self.C, self.W
        i = self.gi(t)
        mean_fix = 60.0 / d['rate'] - 0.12
        entered = C.es[i] > W.s_line + 1.0
        if not entered:
            r = rng.random()
            if r < 0.5:
                return ('dir', rng.normal(0, 5), rng.normal(-2, 2)), lognorm(rng, mean_fix * 1.3)
            if r < 0.62:
                return ('dir', d['instr'][0], d['instr'][1]), rng.uniform(0.4, 1.2)
            if r < 0.82:
                w = np.where(C.vis[i] & (C.past[i] | (C.X[i] < 1.0)), np.exp(-C.dist[i] / 25), 0)
                j = self.pick_obj(i, w, 1.0)
                if j is not None:
                    return ('obj', j), lognorm(rng, mean_fix)
            return ('dir', rng.uniform(-40, 40), rng.normal(0, 3)), lognorm(rng, mean_fix)
        w = np.where(C.vis[i] & (C.past[i] | (C.X[i] < 2.0) | C.static), C.rel[i] + 0.02 * np.exp(-C.dist[i] / 20), 0)
        w = np.where(C.fut[i] & ~C.past[i] & (C.X[i] > 2.0), 0, w)
        if rng.random() < 0.55:
            j = self.pick_obj(i, w, 1.0)
            if j is not None:
                return ('obj', j), lognorm(rng, mean_fix * 1.2)
        return ('road', rng.normal(0, 3)), lognorm(rng, mean_fix)

    def g_static(self, t):
        d, rng, C, W = self.d, self.rng, self.C, self.W
        i = self.gi(t)
        mean_fix = 60.0 / d['rate'] - 0.12
        r = rng.random()
        if r < 0.45:
            w = np.where(C.vis[i] & C.static & (C.dist[i] < 45) & (C.X[i] > 7.0), np.exp(-C.dist[i] / 18), 0)
            j = self.pick_obj(i, w, 1.0)
            if j is not None:
                return ('obj', j), lognorm(rng, mean_fix * 1.3)
        if r < 0.72:
            ex, ey, eh, es = ego_pose(W, np.array([t]))
            ahead = rng.uniform(10, 40)
            lat = rng.choice([-1, 1]) * rng.uniform(8, 13)
            p = np.array([ex[0] + ahead * math.cos(eh[0]) - lat * math.sin(eh[0]),
                          ey[0] + ahead * math.sin(eh[0]) + lat * math.cos(eh[0])])
            return ('wpt', p, rng.uniform(0.5, 3.0)), lognorm(rng, mean_fix * 1.3)
        if r < 0.9:
            return ('road', rng.normal(0, 3)), lognorm(rng, mean_fix)
        if r < 0.95:
            return self.mirror(t)
        j = self.pick_obj(i, C.vis[i].astype(float), 1.0)
        if j is not None:
            return ('obj', j), lognorm(rng, mean_fix)
        return ('road', 0.0), lognorm(rng, mean_fix)


def gaze_series(W, C, drv, modes, rng):
    r0, r1 = W.rec
    n = int((r1 - r0) / 0.01) + 1
    tg = r0 + np.arange(n) * 0.01
    gy = np.zeros(n)
    gp = np.zeros(n)
    G = Gazer(W, C, drv, modes, rng)
    t = r0
    py, pp = 0.0, -2.0
    i = 0
    nfix = 0
    while i < n:
        tgt, dur = G.next(t)
        dur = max(dur, 0.12)
        # saccade duration from the amplitude
        ty0, tp0 = target_angles(W, drv, tgt, np.array([t + 0.1, t + 0.11]))
        amp = math.hypot(ty0[0] - py, tp0[0] - pp)
        sac = min(0.3, max(0.05, 0.03 + 0.0025 * amp)) * rng.uniform(0.85, 1.2)
        j = min(n, i + max(1, int(round((sac + dur) / 0.01))))
        ts = tg[i:j]
        ay, ap = target_angles(W, drv, tgt, ts)
        if tgt[0] in ('obj', 'wpt'):
            # a road user / point moving out of the field of view ends the fixation
            off = np.flatnonzero(np.abs(ay) > 100)
            if off.size and off[0] > 0:
                cut = max(int(off[0]), min(len(ts), int(sac / 0.01) + 5))
                j = i + cut
                ts, ay, ap = ts[:cut], ay[:cut], ap[:cut]
            elif off.size:
                ay = np.clip(ay, -100, 100)
        k = np.arange(j - i) * 0.01
        drift = np.cumsum(rng.normal(0, 0.05, j - i))
        tremor = rng.normal(0, 0.12, j - i)
        ay = ay + drift + tremor
        ap = ap + 0.5 * drift + rng.normal(0, 0.12, j - i)
        ramp = np.clip(k / sac, 0, 1)
        ramp = ramp * ramp * (3 - 2 * ramp)
        gy[i:j] = py + (ay - py) * ramp
        gp[i:j] = pp + (ap - pp) * ramp
        py, pp = gy[j - 1], gp[j - 1]
        t = tg[j - 1] + 0.01
        i = j
        nfix += 1
    return tg, gy, gp, nfix


def head_from_gaze(tg, gy, gp, drv):
    lag = drv['lag']
    hy = drv['gain'] * np.interp(tg - lag, tg, gy)
    hp = drv['pgain'] * np.interp(tg - lag, tg, gp)
    tau = drv['tau']
    k = np.exp(-np.arange(0, 5 * tau, 0.01) / tau)
    k /= k.sum()
    pad = len(k)
    hy = np.convolve(np.concatenate([np.full(pad, hy[0]), hy]), k)[pad:pad + len(tg)]
    hp = np.convolve(np.concatenate([np.full(pad, hp[0]), hp]), k)[pad:pad + len(tg)]
    return hy + drv['yaw_off'], hp


# ----------------------------------------------------------------------------- sensors
def sense_head(tg, hy, hp, sens, rng, T_abs):
    f = sens['head_hz']
    r0, r1 = tg[0], tg[-1]
    th = np.arange(r0, r1, 1.0 / f)
    th = th + rng.uniform(0, 0.25 / f, len(th))
    y = np.interp(th, tg, hy)
    p = np.interp(th, tg, hp)
    n = len(th)
    sd = sens['head_sd']
    ym = y + rng.normal(0, sd, n)
    pm = p + rng.normal(0, sd * 0.8, n)
    conf = np.clip(rng.normal(0.9, 0.05, n) - 0.004 * np.abs(y), 0.55, 1.0)
    out = rng.random(n) < sens['outlier']
    ym[out] += rng.normal(0, 25, out.sum())
    pm[out] += rng.normal(0, 10, out.sum())
    rng_lim = sens['head_range']
    beyond = np.abs(y) > rng_lim + rng.normal(0, 2, n)
    gaps = np.zeros(n, bool)
    tt = r0
    while True:
        tt += rng.exponential(sens['gap_every'])
        if tt > r1:
            break
        gaps |= (th >= tt) & (th < tt + rng.uniform(0.1, 0.9))
    lowc = rng.random(n) < 0.01
    conf[lowc] = rng.uniform(0.1, 0.49, lowc.sum())
    bad = beyond | gaps
    if sens['drop_mode'] == 'nan':
        ym[bad] = np.nan
        pm[bad] = np.nan
        conf[bad] = 0.0
    else:
        conf[bad] = rng.uniform(0.05, 0.45, bad.sum())
        ym[beyond] = np.sign(y[beyond]) * (rng_lim + rng.uniform(-5, 3, beyond.sum()))
    return th + T_abs, ym, pm, conf


def sense_objects(W, sens, rng, T_abs, id_counter):
    f = sens['obj_hz']
    r0, r1 = W.rec
    to = np.arange(r0, r1, 1.0 / f) + rng.uniform(0, 0.02)
    N = len(W.agents)
    T = len(to)
    X = np.zeros((T, N))
    Y = np.zeros((T, N))
    V = np.zeros((T, N), bool)
    for j, ag in enumerate(W.agents):
        x, y, v = ag.pos(to)
        X[:, j], Y[:, j] = to_vehicle(W, to, x, y)
        V[:, j] = v
    R = np.hypot(X, Y)
    rmax = sens['range']
    inr = V & (R < np.where(X > 0, rmax, 0.6 * rmax)) & (R > 1.0)
    keep = inr.any(0)
    idx = np.flatnonzero(keep)
    X, Y, V, R, inr = X[:, idx], Y[:, idx], V[:, idx], R[:, idx], inr[:, idx]
    ags = [W.agents[j] for j in idx]
    n = len(ags)
    rows = []
    if n:
        B = np.arctan2(Y, X)
        isveh = np.array([a.typ in ('car', 'van') for a in ags])
        # occlusion by nearer vehicles, evaluated every ~0.4 s and held
        step = max(1, int(round(0.4 * f)))
        sub = np.arange(0, T, step)
        vj = np.flatnonzero(isveh)
        occl = np.zeros((T, n), bool)
        if len(vj):
            oc = np.zeros((len(sub), n), bool)
            for q, fi in enumerate(sub):
                ci = np.flatnonzero(inr[fi])
                oj = vj[inr[fi, vj]]
                if len(ci) == 0 or len(oj) == 0:
                    continue
                Bc, Rc = B[fi, ci], R[fi, ci]
                Bo, Ro = B[fi, oj], R[fi, oj]
                hw = np.arctan2(1.1, np.maximum(Ro, 1.0))
                dB = np.abs((Bc[:, None] - Bo[None, :] + np.pi) % (2 * np.pi) - np.pi)
                oc[q, ci] = ((dB < 0.85 * hw[None, :]) & (Ro[None, :] < Rc[:, None] - 1.5)).any(1)
            occl = oc[np.minimum(np.arange(T) // step, len(sub) - 1)]
        det = inr & ~occl & (rng.random((T, n)) < sens['p_det'])
        ids = []
        for a in ags:
            life = a.tk[-1] - a.tk[0] if not a.static else (r1 - r0)
            ns = rng.poisson(min(life, r1 - r0) / sens['idswitch_s'])
            sw = np.sort(rng.uniform(r0, r1, ns))
            ids.append((np.arange(ns + 1) + id_counter[0], sw))
            id_counter[0] += ns + 1
        sd = sens['pos_sd']
        ti, ji = np.nonzero(det)
        nx = X[ti, ji] + rng.normal(0, sd, len(ti)) * (1 + R[ti, ji] / 60)
        ny = Y[ti, ji] + rng.normal(0, sd, len(ti)) * (1 + R[ti, ji] / 60)
        tid = np.empty(len(ti), int)
        order = np.argsort(ji, kind='stable')
        bounds = np.searchsorted(ji[order], np.arange(n + 1))
        for a_i in range(n):
            if bounds[a_i + 1] > bounds[a_i]:
                rows_i = order[bounds[a_i]:bounds[a_i + 1]]
                base, sw = ids[a_i]
                tid[rows_i] = base[np.searchsorted(sw, to[ti[rows_i]])]
        cls = np.array([CLASS_OUT[a.typ] for a in ags])[ji]
        wl = np.array([[a.w, a.l] for a in ags])[ji]
        wl = wl * rng.normal(1, 0.05, wl.shape)
        rows.append((to[ti], tid, cls, nx, ny, wl[:, 0], wl[:, 1]))
    # clutter
    nc = rng.poisson((r1 - r0) * sens['clutter_hz'])
    for _ in range(nc):
        t0 = rng.uniform(r0, r1)
        m = (to >= t0) & (to < t0 + rng.uniform(0.2, 1.5))
        k = m.sum()
        if k == 0:
            continue
        c = rng.choice(['vehicle', 'pedestrian', 'cyclist'], p=[.5, .35, .15])
        x = rng.uniform(3, rmax * 0.8) + np.cumsum(rng.normal(0, 0.2, k))
        y = rng.uniform(-15, 15) + np.cumsum(rng.normal(0, 0.2, k))
        w, l = {'vehicle': (1.8, 4.2), 'pedestrian': (0.6, 0.6), 'cyclist': (0.7, 1.7)}[c]
        rows.append((to[m], np.full(k, id_counter[0]), np.full(k, c), x, y, np.full(k, w), np.full(k, l)))
        id_counter[0] += 1
    if not rows:
        return []
    t = np.concatenate([r[0] for r in rows])
    o = np.argsort(t, kind='stable')
    cols = [np.concatenate([r[c] for r in rows])[o] for c in range(7)]
    cols[0] = cols[0] + T_abs
    return cols


# ----------------------------------------------------------------------------- study
def draw_family(fam, rng):
    p = {'family': fam}
    U = rng.uniform
    if fam == 'urban_junction':
        p.update(sites=['tjunction'], density=U(0.4, 0.7), stop_prob=U(0.65, 0.85),
                 obj_hz=10.0, pos_sd=U(0.15, 0.3), p_det=U(0.85, 0.95), range=U(60, 80),
                 clutter_hz=U(0.1, 0.3), idswitch_s=U(40, 90), ego_hz=50.0, head_hz=30.0,
                 head_sd=U(1.0, 2.0), outlier=U(0.015, 0.03), head_range=U(60, 70),
                 gap_every=U(20, 40), drop_mode='nan', p_low=U(0.35, 0.5))
    elif fam == 'busy_crossing':
        p.update(sites=['zebra'], density=U(0.7, 1.0), stop_prob=0.0,
                 obj_hz=float(rng.choice([5.0, 8.0, 10.0])), pos_sd=U(0.3, 0.5), p_det=U(0.7, 0.85),
                 range=U(40, 55), clutter_hz=U(0.4, 1.0), idswitch_s=U(15, 40), ego_hz=20.0,
                 head_hz=float(rng.choice([15.0, 20.0, 25.0])), head_sd=U(2.5, 4.0), outlier=U(0.03, 0.05),
                 head_range=U(50, 60), gap_every=U(8, 20), drop_mode='lowconf', p_low=U(0.35, 0.55))
    elif fam == 'fast_inattention':
        p.update(sites=['crossroads'], density=U(0.2, 0.9), stop_prob=U(0.6, 0.8),
                 obj_hz=float(rng.choice([15.0, 20.0])), pos_sd=U(0.1, 0.2), p_det=U(0.9, 0.98),
                 range=U(65, 80), clutter_hz=U(0.05, 0.2), idswitch_s=U(60, 150), ego_hz=100.0,
                 head_hz=60.0, head_sd=U(0.5, 1.5), outlier=U(0.01, 0.02), head_range=U(62, 70),
                 gap_every=U(25, 60), drop_mode='nan', p_low=U(0.4, 0.6))
    elif fam == 'mixed_city':
        p.update(sites=['tjunction', 'crossroads', 'zebra'], density=U(0.2, 1.0), stop_prob=U(0.55, 0.85),
                 obj_hz=float(rng.choice([5.0, 10.0, 12.5, 20.0])), pos_sd=U(0.1, 0.5), p_det=U(0.7, 0.98),
                 range=U(40, 80), clutter_hz=U(0.05, 1.0), idswitch_s=U(15, 150),
                 ego_hz=float(rng.choice([10.0, 25.0, 50.0, 100.0])),
                 head_hz=float(rng.choice([15.0, 30.0, 45.0, 60.0])), head_sd=U(0.5, 4.0),
                 outlier=U(0.01, 0.05), head_range=U(50, 70), gap_every=U(8, 60),
                 drop_mode=str(rng.choice(['nan', 'lowconf'])), p_low=U(0.3, 0.6))
    else:
        raise BadArg('unknown family %r (use --list-families)' % fam)
    p['gap'] = (-0.5, U(4.0, 6.5))
    p['low_mix'] = FAM_LOW[fam]
    return p


def draw_driver(name, p_low, fam, rng):
    U = rng.uniform
    style = str(rng.choice(['hold', 'scan', 'biased', 'random']))
    rate = {'hold': U(20, 40), 'scan': U(50, 80), 'biased': U(30, 60), 'random': U(30, 60)}[style]
    beta = {'hold': U(2.0, 3.0), 'scan': U(1.2, 2.0), 'biased': U(1.5, 2.5), 'random': U(0.1, 0.5)}[style]
    bias = (rng.choice([-1, 1]) * U(0.3, 0.55)) if style == 'biased' else U(-0.1, 0.1)
    nfix = int(rng.integers(2, 5))
    pool = [(-45 + rng.normal(0, 5), -2 + rng.normal(0, 2)),     # passenger
            (-20 + rng.normal(0, 3), -22 + rng.normal(0, 3)),    # infotainment screen
            (78 + rng.normal(0, 6), 0 + rng.normal(0, 2)),       # left side window
            (30 + rng.normal(0, 8), 3 + rng.normal(0, 2)),       # scenery left
            (-30 + rng.normal(0, 8), 4 + rng.normal(0, 2)),      # scenery right
            (0 + rng.normal(0, 3), 12 + rng.normal(0, 3))]       # sun visor / up
    fixed = [pool[k] for k in rng.choice(len(pool), nfix, replace=False)]
    lm = FAM_LOW[fam]
    kinds = list(lm.keys())
    w = np.array([lm[k] for k in kinds]) * rng.uniform(0.3, 1.7, len(kinds))
    return {
        'name': name, 'style': style, 'rate': rate, 'beta': beta, 'bias': bias,
        'low_rate': U(30, 90) if fam != 'fast_inattention' else U(max(30, rate - 10), min(90, rate + 25)),
        'gain': U(0.6, 1.0), 'pgain': U(0.75, 1.0), 'lag': U(0.0, 0.3), 'tau': U(0.04, 0.12),
        'yaw_off': rng.normal(0, 1.0),
        'eye': (round(U(0.1, 0.4), 2), round(U(0.32, 0.42), 2)),
        'look_t': U(1.4, 2.6), 'mirror': (U(4, 7), U(10, 15)), 'tcheck': U(1.5, 3.5),
        'p_instr': U(0.02, 0.06), 'p_low': p_low,
        'mir_l': (U(42, 58), U(-6, -2)), 'mir_r': (-U(32, 48), U(-6, -2)), 'mir_c': (-U(15, 25), U(5, 10)),
        'instr': (U(-4, 4), -U(20, 30)), 'info': (-U(15, 25), -U(20, 30)), 'phone': (-U(3, 15), -U(25, 40)),
        'fixed': fixed, 'one_side': str(rng.choice(['left', 'right'])),
        'low_kinds': kinds, 'low_w': w / w.sum(),
    }


def lap_modes(drv, low, lap, rng, fam_mix):
    a, b = lap
    if not low:
        return [(-1e9, 1e9, 'regular')], 'attentive_' + drv['style']
    k = str(rng.choice(drv['low_kinds'], p=drv['low_w']))
    plain = [x for x in drv['low_kinds'] if x != 'partly'] or ['daydream']
    if k == 'partly':
        k2 = str(rng.choice(plain))
        frac = rng.uniform(0.2, 0.5)
        L = b - a
        if rng.random() < 0.5:
            cut = a + frac * L
            return [(-1e9, cut, 'regular'), (cut, 1e9, k2)], 'partly_' + k2
        cut = b - frac * L
        return [(-1e9, cut, k2), (cut, 1e9, 'regular')], 'partly_' + k2
    if rng.random() < 0.25 and len(plain) > 1:
        k2 = str(rng.choice([x for x in plain if x != k]))
        L = b - a
        s0 = a + rng.uniform(0.1, 0.6) * L
        s1 = s0 + rng.uniform(0.15, 0.35) * L
        return [(-1e9, s0, k), (s0, s1, k2), (s1, 1e9, k)], k + '+' + k2
    return [(-1e9, 1e9, k)], k


def pick_manoeuvre(site, rng):
    if site == 'tjunction':
        return str(rng.choice(['S-W', 'S-E', 'W-E', 'W-S', 'E-S'], p=[.36, .36, .12, .08, .08]))
    if site == 'crossroads':
        a = 'S' if rng.random() < 0.6 else 'N'
        others = {'S': ['N', 'W', 'E'], 'N': ['S', 'E', 'W']}[a]
        return a + '-' + str(rng.choice(others))
    return 'S-N'


def site_polys(sites, offsets):
    feats = []
    for site in sites:
        rot, off = offsets[site]
        if site == 'zebra':
            loc = [(-SITE_HW, -SITE_EXT), (SITE_HW, -SITE_EXT), (SITE_HW, SITE_EXT), (-SITE_HW, SITE_EXT)]
        else:
            e, h = SITE_EXT, SITE_HW
            north = site == 'crossroads'
            loc = [(-e, -h), (-h, -h), (-h, -e), (h, -e), (h, -h), (e, -h), (e, h)]
            if north:
                loc += [(h, h), (h, e), (-h, e), (-h, h)]
            loc += [(-e, h)]
        c, s = math.cos(rot), math.sin(rot)
        ring = [[round(off[0] + c * x - s * y, 3), round(off[1] + s * x + c * y, 3)] for x, y in loc]
        ring.append(ring[0])
        name = {'tjunction': 'tjunction_give_way', 'crossroads': 'crossroads_give_way',
                'zebra': 'zebra_busy_street'}[site]
        feats.append('{"type":"Feature","properties":{"name":"%s","kind":"%s"},'
                     '"geometry":{"type":"Polygon","coordinates":[%s]}}' % (name, site, str(ring)))
    return '{"type":"FeatureCollection","features":[\n' + ',\n'.join(feats) + '\n]}\n'


def write_csv(path, header, cols, fmt):
    with open(path, 'w') as fh:
        fh.write(header + '\n')
        if not cols or len(cols[0]) == 0:
            return
        lists = [np.asarray(c).tolist() for c in cols]
        fh.write('\n'.join(map(fmt.__mod__, zip(*lists))))
        fh.write('\n')


def generate(out, seed, fam, laps_per_driver=20, n_drivers=5, quiet=False):
    t_start = time.time()
    rng = np.random.default_rng([seed, sum(ord(c) * 131 ** i for i, c in enumerate(fam)) % (2 ** 31)])
    P = draw_family(fam, rng)
    os.makedirs(out, exist_ok=True)
    offsets = {}
    for k, site in enumerate(['tjunction', 'crossroads', 'zebra']):
        offsets[site] = (rng.uniform(-math.pi, math.pi),
                         (rng.uniform(-500, 500) + 2000 * k, rng.uniform(-500, 500) + 1000 * k))
    names = [chr(ord('A') + i) for i in range(n_drivers)] if n_drivers <= 26 else ['D%02d' % i for i in range(n_drivers)]
    base = np.array([0.1, 0.25, 0.45, 0.7, 0.88])
    pl = np.clip(np.resize(base, n_drivers) + rng.uniform(-0.07, 0.07, n_drivers), 0.03, 0.95)
    pl = pl * (P['p_low'] / pl.mean()) if pl.mean() > 0 else pl
    pl = np.clip(pl, 0.03, 0.95)
    rng.shuffle(pl)
    drivers = [draw_driver(nm, float(pl[i]), fam, rng) for i, nm in enumerate(names)]
    labels = []
    for d in drivers:
        labels.append(rng.random(laps_per_driver) < d['p_low'])
    allv = np.concatenate(labels) if labels else np.array([])
    if allv.size >= 2 and (allv.all() or not allv.any()):
        labels[0][0] = not labels[0][0]
    truth = ['driver,lap,attention,scenario,behaviour']
    wl = ['gen_a world parameters', 'family: %s  seed: %d' % (fam, seed), 'family description: ' + FAMILIES[fam]]
    for k, v in P.items():
        if k != 'low_mix':
            wl.append('  %s: %s' % (k, (round(v, 3) if isinstance(v, float) else v)))
    wl.append('  low-kind mix: ' + ', '.join('%s %.2f' % kv for kv in P['low_mix'].items()))
    for site, (rot, off) in offsets.items():
        if site in P['sites']:
            wl.append('  site %s: map rotation %.3f rad, centre (%.1f, %.1f)' % (site, rot, off[0], off[1]))
    n_low = 0
    total_fix = 0
    total_t = 0.0
    for di, d in enumerate(drivers):
        drng = np.random.default_rng([seed, di, 7])
        ddir = os.path.join(out, 'drive_%s' % d['name'])
        os.makedirs(ddir, exist_ok=True)
        wl.append('driver %s: style %s, gaze rate %.0f/min, beta %.2f, side bias %+.2f, low rate %.0f/min, '
                  'head gain %.2f, lag %.2f s, eye %s, p_low %.2f, one-side %s, low kinds %s' %
                  (d['name'], d['style'], d['rate'], d['beta'], d['bias'], d['low_rate'], d['gain'], d['lag'],
                   list(d['eye']), d['p_low'], d['one_side'],
                   ', '.join('%s %.2f' % (k, w) for k, w in zip(d['low_kinds'], d['low_w']))))
        T = 1.7e9 + di * 86400.0 + float(drng.uniform(0, 3600))
        ego_rows, head_rows, obj_rows, lap_lines = [], [], [], []
        id_counter = [1]
        for li in range(laps_per_driver):
            site = str(drng.choice(P['sites']))
            man = pick_manoeuvre(site, drng)
            W = build_lap(site, man, P, drng)
            rot, off = offsets[site]
            low = bool(labels[di][li])
            modes, beh = lap_modes(d, low, W.lap, drng, P['low_mix'])
            n_low += low
            C = build_context(W, d)
            tg, gy, gp, nfix = gaze_series(W, C, d, modes, drng)
            total_fix += nfix
            total_t += W.rec[1] - W.rec[0]
            hy, hp = head_from_gaze(tg, gy, gp, d)
            head_rows.append(sense_head(tg, hy, hp, P, drng, T))
            obj = sense_objects(W, P, drng, T, id_counter)
            if obj:
                obj_rows.append(obj)
            te = np.arange(W.rec[0], W.rec[1], 1.0 / P['ego_hz'])
            ex, ey, eh, es = ego_pose(W, te)
            sp = np.interp(te, W.etk[1:], np.diff(W.esk) / np.diff(W.etk))
            c, s = math.cos(rot), math.sin(rot)
            mx = off[0] + c * ex - s * ey + drng.normal(0, 0.03, len(te))
            my = off[1] + s * ex + c * ey + drng.normal(0, 0.03, len(te))
            mh = (eh + rot + drng.normal(0, 0.003, len(te)) + math.pi) % (2 * math.pi) - math.pi
            ego_rows.append((te + T, mx, my, mh, np.maximum(sp + drng.normal(0, 0.05, len(te)), 0)))
            lap_lines.append('  - {lap: %d, start: %.3f, end: %.3f}' % (li + 1, T + W.lap[0], T + W.lap[1]))
            truth.append('%s,%d,%s,%s,%s' % (d['name'], li + 1, 'low' if low else 'regular', W.scenario, beh))
            T += W.rec[1] + float(drng.uniform(8, 35))
        cat = lambda rows, k: np.concatenate([r[k] for r in rows])
        write_csv(os.path.join(ddir, 'ego.csv'), 't,x_m,y_m,heading_rad,speed_mps',
                  [cat(ego_rows, k) for k in range(5)], '%.3f,%.3f,%.3f,%.5f,%.3f')
        hcols = [cat(head_rows, k) for k in range(4)]
        hcols[1] = np.round(hcols[1], 2)
        hcols[2] = np.round(hcols[2], 2)
        write_csv(os.path.join(ddir, 'head.csv'), 't,yaw_deg,pitch_deg,confidence',
                  hcols, '%.3f,%s,%s,%.2f')
        if obj_rows:
            ocols = [np.concatenate([r[k] for r in obj_rows]) for k in range(7)]
        else:
            ocols = []
        write_csv(os.path.join(ddir, 'objects.csv'), 't,id,class,x_m,y_m,width_m,length_m',
                  ocols, '%.3f,%d,%s,%.2f,%.2f,%.2f,%.2f')
        with open(os.path.join(ddir, 'drive.yaml'), 'w') as fh:
            fh.write('drive: drive_%s\ndriver: %s\neye_point_m: [%.2f, %.2f]\nlaps:\n' %
                     (d['name'], d['name'], d['eye'][0], d['eye'][1]))
            fh.write('\n'.join(lap_lines) + '\n')
    with open(os.path.join(out, 'sites.geojson'), 'w') as fh:
        fh.write(site_polys(P['sites'], offsets))
    with open(os.path.join(out, 'truth.csv'), 'w') as fh:
        fh.write('\n'.join(truth) + '\n')
    wl.append('laps: %d, low: %d, mean gaze shifts %.1f /min' % (len(truth) - 1, n_low,
                                                                  60 * total_fix / max(total_t, 1)))
    with open(os.path.join(out, 'world.txt'), 'w') as fh:
        fh.write('\n'.join(wl) + '\n')
    nl = len(truth) - 1
    if not quiet:
        print('gen_a: family=%s seed=%d drivers=%d laps=%d low=%d (%.0f%%) sites=%s -> %s in %.1f s' %
              (fam, seed, n_drivers, nl, n_low, 100.0 * n_low / max(nl, 1), '/'.join(P['sites']), out,
               time.time() - t_start))
    return nl, n_low


# ----------------------------------------------------------------------------- self test
def point_in_poly(x, y, ring):
    ring = np.asarray(ring)
    inside = np.zeros(len(x), bool)
    for k in range(len(ring) - 1):
        x1, y1 = ring[k]
        x2, y2 = ring[k + 1]
        cond = (y1 > y) != (y2 > y)
        xi = x1 + (y - y1) * (x2 - x1) / ((y2 - y1) if y2 != y1 else 1e-12)
        inside ^= cond & (x < xi)
    return inside


def read_csv(path):
    with open(path) as fh:
        hdr = fh.readline().strip().split(',')
        rows = [l.rstrip('\n').split(',') for l in fh if l.strip()]
    return hdr, rows


def self_test():
    import json
    import re
    import tempfile
    ok = True

    def check(c, msg):
        nonlocal ok
        if not c:
            ok = False
            print('FAIL:', msg)
    for fam in FAMILIES:
        out = tempfile.mkdtemp(prefix='gen_a_test_')
        generate(out, 3, fam, laps_per_driver=3, n_drivers=3, quiet=True)
        gj = json.load(open(os.path.join(out, 'sites.geojson')))
        rings = [f['geometry']['coordinates'][0] for f in gj['features']]
        names = [f['properties']['name'] for f in gj['features']]
        check(len(set(names)) == len(names), 'unique site names')
        hdr, tr = read_csv(os.path.join(out, 'truth.csv'))
        check(hdr == ['driver', 'lap', 'attention', 'scenario', 'behaviour'], 'truth header')
        att = {r[2] for r in tr}
        check(att <= {'regular', 'low'}, 'attention values')
        check(att == {'regular', 'low'}, 'both labels present (%s)' % fam)
        for dd in sorted(os.listdir(out)):
            if not dd.startswith('drive_'):
                continue
            p = os.path.join(out, dd)
            h, e = read_csv(os.path.join(p, 'ego.csv'))
            check(h == ['t', 'x_m', 'y_m', 'heading_rad', 'speed_mps'], 'ego header')
            e = np.array(e, float)
            check(np.all(np.diff(e[:, 0]) > 0), 'ego t strictly increasing')
            h, hd = read_csv(os.path.join(p, 'head.csv'))
            check(h == ['t', 'yaw_deg', 'pitch_deg', 'confidence'], 'head header')
            ht = np.array([r[0] for r in hd], float)
            check(np.all(np.diff(ht) > 0), 'head t strictly increasing')
            conf = np.array([r[3] for r in hd], float)
            check(conf.min() >= 0 and conf.max() <= 1, 'confidence range')
            hy = np.array([r[1] for r in hd], float)
            check(np.isfinite(hy).mean() > 0.5, 'head mostly present')
            h, ob = read_csv(os.path.join(p, 'objects.csv'))
            check(h == ['t', 'id', 'class', 'x_m', 'y_m', 'width_m', 'length_m'], 'objects header')
            ot = np.array([r[0] for r in ob], float)
            check(np.all(np.diff(ot) >= 0), 'objects t non-decreasing')
            check({r[2] for r in ob} <= {'vehicle', 'pedestrian', 'cyclist'}, 'object classes')
            check(all(re.fullmatch(r'-?\d+', r[1]) for r in ob[:2000]), 'integer ids')
            y = open(os.path.join(p, 'drive.yaml')).read()
            laps = [(int(a), float(b), float(c)) for a, b, c in
                    re.findall(r'\{lap: (\d+), start: ([\d.]+), end: ([\d.]+)\}', y)]
            check(len(laps) == 3 and 'eye_point_m: [' in y and 'driver: ' in y, 'drive.yaml content')
            prev = -1
            for lap, a, b in laps:
                check(a >= prev and b > a, 'laps ordered, non-overlapping')
                prev = b
                check(30 <= b - a <= 120, 'lap length %.1f s' % (b - a))
                m = (e[:, 0] >= a) & (e[:, 0] < b)
                ins = np.zeros(m.sum(), bool)
                for ring in rings:
                    ins |= point_in_poly(e[m, 1], e[m, 2], ring)
                dt = np.median(np.diff(e[:, 0]))
                tin = ins.sum() * dt
                check(tin > 0, 'lap %d of %s inside a site' % (lap, dd))
                check(15 <= tin <= 60, '%s %s lap %d: %.1f s inside site (want 15-60)' % (fam, dd, lap, tin))
                hm = (ht >= a) & (ht < b)
                check(hm.sum() > 15 * (b - a) * 0.9, 'head rows in lap')
        print('self-test %s: %s' % (fam, 'ok' if ok else 'problems'))
    print('SELF-TEST', 'PASSED' if ok else 'FAILED')
    return 0 if ok else 1


def main(argv=None):
    ap = argparse.ArgumentParser(description='gen_a: urban driver-attention study generator (LHD car).')
    ap.add_argument('--out')
    ap.add_argument('--seed', type=int)
    ap.add_argument('--family', default='urban_junction')
    ap.add_argument('--laps-per-driver', type=int, default=20)
    ap.add_argument('--drivers', type=int, default=5)
    ap.add_argument('--list-families', action='store_true')
    ap.add_argument('--self-test', action='store_true')
    a = ap.parse_args(argv)
    if a.list_families:
        for k, v in FAMILIES.items():
            print('%-17s %s' % (k, v))
        return 0
    if a.self_test:
        return self_test()
    if a.out is None or a.seed is None:
        ap.error('--out DIR and --seed N are required')
    if a.family not in FAMILIES:
        ap.error('unknown family %r; choose one of: %s' % (a.family, ', '.join(FAMILIES)))
    if a.laps_per_driver < 1 or a.laps_per_driver > 1000:
        ap.error('--laps-per-driver must be 1..1000')
    if a.drivers < 1 or a.drivers > 26:
        ap.error('--drivers must be 1..26')
    if a.seed < 0:
        ap.error('--seed must be >= 0')
    generate(a.out, a.seed, a.family, a.laps_per_driver, a.drivers)
    return 0


if __name__ == '__main__':
    sys.exit(main())
