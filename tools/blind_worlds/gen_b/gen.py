#!/usr/bin/python3
"""gen_b -- independent simulator of driver-attention studies (suburban / arterial flavour).

Right-hand traffic, left-hand-drive ego car.  Each study is one world *family*; every
drive is one driver doing K laps; every lap passes through at least one site polygon.

Families (``--list-families``):

  roundabout          Two-lane suburban roundabout with four arms, zebra crossings on the
                      arms, cyclists in bike lanes and circulating, parked cars on the arms.
                      Ego enters from the south arm, yields to circulating traffic (from the
                      left) and takes the 1st/2nd/3rd exit.  Mid-quality sensors.
  arterial_merge      Fast arterial (60-70 km/h, two lanes each way, bike lanes, parking).
                      Ego comes down an on-ramp, accelerates along a merge lane, merges into
                      the kerb lane (mirror + shoulder check) and then passes a signal-less
                      side-road junction where cars wait to pull out.  Two sites.
                      LOW-QUALITY sensors: head tracker 15 Hz with 3-4 deg noise, perception
                      5 Hz with ~75 % detection.
  side_road           Same arterial; ego comes out of the signal-less side road, stops at the
                      give-way line and turns right (join westbound) or left (cross both
                      directions).  Traffic from both sides.  Good sensors.
  busy_fast_glancers  Dense traffic on either the roundabout or the side-road junction (drawn
                      per seed).  Inattentive drivers are mostly "fast" inattentive: they
                      shift gaze as often as, or more often than, the attentive ones, but to
                      empty directions / fixed in-car points.  Lower-quality sensors.

Truth: truth.csv (driver, lap, attention regular|low, scenario, behaviour).
Deterministic given (family, seed, laps, drivers).
"""
import sys, os, argparse, math, json, time

import numpy as np

D2R = math.pi / 180.0
R2D = 180.0 / math.pi
GRID = 10.0       # truth grid rate (Hz)
GZ = 100.0        # internal gaze rate (Hz)

# ----------------------------------------------------------------------------------------
# Families
# ----------------------------------------------------------------------------------------
LOW_KINDS = ['fast', 'daydream', 'phone', 'one_sided', 'late', 'static', 'partly']

FAMILIES = {
    'roundabout': dict(
        desc='two-lane 4-arm suburban roundabout, yield to circulating traffic, zebras, cyclists; mid sensors',
        layout='roundabout', routes={'rb_right': 0.3, 'rb_straight': 0.4, 'rb_left': 0.3},
        traffic=(0.05, 0.14), cyclists=(0.008, 0.025), peds=(0.03, 0.08), parked=(0.3, 0.7),
        vfree=(13.0, 15.0),
        head_rate=(25, 35), head_noise=(1.0, 2.0), head_out=(0.01, 0.03), head_range=(55, 68),
        head_gap=(20, 50),
        perc_rate=(10, 12), perc_det=(0.86, 0.93), perc_noise=(0.15, 0.3), perc_range=(55, 75),
        clutter=(0.05, 0.2), idsw=(0.005, 0.02), ego_rate=(20, 50),
        low_mix=dict(fast=.20, daydream=.15, phone=.20, one_sided=.15, late=.10, static=.10, partly=.10),
        reg_rate=(20, 75), fast_rate=(30, 85)),
    'arterial_merge': dict(
        desc='on-ramp merge into fast arterial then pass a side-road junction; LOW-QUALITY sensors (15 Hz head 3-4 deg, 5 Hz perception 75 %)',
        layout='arterial', routes={'merge_keep': 0.6, 'merge_change': 0.4},
        traffic=(0.06, 0.15), cyclists=(0.01, 0.03), peds=(0.02, 0.06), parked=(0.3, 0.6),
        vfree=(16.0, 18.5),
        head_rate=(15, 15), head_noise=(3.0, 4.0), head_out=(0.02, 0.05), head_range=(50, 60),
        head_gap=(15, 35),
        perc_rate=(5, 5), perc_det=(0.73, 0.77), perc_noise=(0.3, 0.5), perc_range=(40, 55),
        clutter=(0.15, 0.35), idsw=(0.01, 0.03), ego_rate=(10, 20),
        low_mix=dict(fast=.15, daydream=.20, phone=.25, one_sided=.10, late=.10, static=.05, partly=.15),
        reg_rate=(20, 70), fast_rate=(30, 80)),
    'side_road': dict(
        desc='exit a signal-less side road onto a fast arterial, turn right or left, traffic both ways; good sensors',
        layout='arterial', routes={'side_right': 0.5, 'side_left': 0.5},
        traffic=(0.03, 0.09), cyclists=(0.01, 0.03), peds=(0.03, 0.07), parked=(0.4, 0.8),
        vfree=(14.0, 16.5),
        head_rate=(50, 60), head_noise=(0.5, 1.2), head_out=(0.01, 0.02), head_range=(60, 70),
        head_gap=(30, 60),
        perc_rate=(15, 20), perc_det=(0.93, 0.97), perc_noise=(0.1, 0.2), perc_range=(65, 80),
        clutter=(0.03, 0.1), idsw=(0.003, 0.01), ego_rate=(50, 100),
        low_mix=dict(fast=.15, daydream=.10, phone=.15, one_sided=.25, late=.20, static=.05, partly=.10),
        reg_rate=(20, 80), fast_rate=(30, 90)),
    'busy_fast_glancers': dict(
        desc='dense traffic at roundabout or side-road junction (per seed); inattentive drivers mostly fast glancers (as many or more shifts than attentive); lower sensors',
        layout='choose', routes=None,
        traffic=(0.08, 0.16), cyclists=(0.02, 0.05), peds=(0.06, 0.12), parked=(0.6, 0.9),
        vfree=(14.0, 17.0),
        head_rate=(15, 20), head_noise=(2.5, 3.5), head_out=(0.02, 0.04), head_range=(52, 62),
        head_gap=(15, 40),
        perc_rate=(5, 8), perc_det=(0.74, 0.85), perc_noise=(0.25, 0.45), perc_range=(45, 60),
        clutter=(0.1, 0.3), idsw=(0.01, 0.03), ego_rate=(10, 25),
        low_mix=dict(fast=.60, daydream=.0, phone=.10, one_sided=.10, late=.0, static=.10, partly=.10),
        reg_rate=(20, 60), fast_rate=(50, 100)),
}

# ----------------------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------------------

def resample(poly, step=0.5):
    p = np.asarray(poly, float)
    d = np.hypot(*np.diff(p, axis=0).T)
    p = p[np.r_[True, d > 1e-6]]
    d = np.hypot(*np.diff(p, axis=0).T)
    s = np.r_[0.0, np.cumsum(d)]
    n = max(2, int(s[-1] / step) + 1)
    ss = np.linspace(0, s[-1], n)
    return np.c_[np.interp(ss, s, p[:, 0]), np.interp(ss, s, p[:, 1])]


def smooth(pts, sigma, step=0.5):
    k = int(3 * sigma / step)
    if sigma <= 0 or k < 1 or len(pts) < 3:
        return pts
    w = np.exp(-0.5 * (np.arange(-k, k + 1) * step / sigma) ** 2)
    w /= w.sum()
    d0 = pts[1] - pts[0]
    d1 = pts[-1] - pts[-2]
    pre = pts[0] - d0 * np.arange(k, 0, -1)[:, None]
    post = pts[-1] + d1 * np.arange(1, k + 1)[:, None]
    P = np.vstack([pre, pts, post])
    return np.c_[np.convolve(P[:, 0], w, 'valid'), np.convolve(P[:, 1], w, 'valid')]


class Path:
    def __init__(self, poly, sigma=4.0, step=0.5):
        p = resample(poly, step)
        if sigma > 0:
            p = resample(smooth(p, sigma, step), step)
        self.xy = p
        d = np.diff(p, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        self.s = np.r_[0.0, np.cumsum(seg)]
        h = np.arctan2(d[:, 1], d[:, 0])
        self.h = np.unwrap(np.r_[h, h[-1]])
        k = np.gradient(self.h, self.s) if len(self.s) > 2 else np.zeros(len(self.s))
        if len(k) > 9:
            k = np.convolve(np.r_[np.full(4, k[0]), k, np.full(4, k[-1])], np.ones(9) / 9, 'valid')
        self.kappa = k
        self.L = float(self.s[-1])

    def at(self, s):
        s = np.clip(s, 0, self.L)
        return (np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1]),
                np.interp(s, self.s, self.h))

    def closest(self, pt):
        d = np.hypot(self.xy[:, 0] - pt[0], self.xy[:, 1] - pt[1])
        i = int(np.argmin(d))
        return float(self.s[i]), float(d[i])


def speed_profile(path, vfree, alat, acc, dec, vmins=(), vfree_fn=None):
    """Vectorised forward/backward pass. vmins: list of (s, v)."""
    s = path.s
    v = np.minimum(vfree if vfree_fn is None else vfree_fn(s), np.sqrt(alat / np.maximum(np.abs(path.kappa), 1e-4)))
    for s0, v0 in vmins:
        i = int(np.clip(np.searchsorted(s, s0), 0, len(s) - 1))
        v[i] = min(v[i], v0)
    v2 = v * v
    f = 2 * acc * s + np.minimum.accumulate(v2 - 2 * acc * s)
    v2 = np.minimum(v2, f)
    b = -2 * dec * s + np.minimum.accumulate((v2 + 2 * dec * s)[::-1])[::-1]
    v2 = np.minimum(v2, b)
    return np.sqrt(np.maximum(v2, 0))


def time_knots(path, v, waits=()):
    """Return (T, S) knots; waits: list of (s_stop, wait_seconds)."""
    s = path.s
    va = np.maximum(0.5 * (v[1:] + v[:-1]), 0.05)
    t = np.r_[0.0, np.cumsum(np.diff(s) / va)]
    T, S = list(t), list(s)
    if waits:
        T = t.copy()
        Sx = s.copy()
        ins = []
        for s0, w in sorted(waits):
            i = int(np.clip(np.searchsorted(s, s0), 0, len(s) - 1))
            ins.append((i, w))
        Tl, Sl = [], []
        add = 0.0
        j0 = 0
        for i, w in ins:
            Tl.append(T[j0:i + 1] + add)
            Sl.append(Sx[j0:i + 1])
            add += w
            Tl.append(np.array([T[i] + add]))
            Sl.append(np.array([Sx[i]]))
            j0 = i + 1
        Tl.append(T[j0:] + add)
        Sl.append(Sx[j0:])
        T = np.concatenate(Tl)
        S = np.concatenate(Sl)
        keep = np.r_[True, np.diff(T) > 1e-9]
        return T[keep], S[keep]
    return np.asarray(T), np.asarray(S)


def compose(parts, step=0.5):
    """parts: list of (polyline, sigma); each smoothed on its own, then joined (parts must share
    end/start points on straight pieces)."""
    out = []
    for pts, sg in parts:
        p = resample(pts, step)
        p = smooth(p, sg, step)
        out.append(p if not out else p[1:])
    return np.vstack(out)


def circle_poly(c, r, n=40):
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return [[c[0] + r * math.cos(x), c[1] + r * math.sin(x)] for x in a]


def in_poly(x, y, poly):
    poly = np.asarray(poly)
    inside = np.zeros(np.shape(x), bool)
    n = len(poly)
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        cond = ((y1 > y) != (y2 > y))
        with np.errstate(divide='ignore', invalid='ignore'):
            xi = (x2 - x1) * (y - y1) / (y2 - y1 + 1e-12) + x1
        inside ^= cond & (x < xi)
    return inside


def u(th):
    return np.array([math.cos(th), math.sin(th)])


def arc(c, r, a0, a1, step_deg=2.0):
    n = max(2, int(abs(a1 - a0) / (step_deg * D2R)) + 1)
    a = np.linspace(a0, a1, n)
    return np.c_[c[0] + r * np.cos(a), c[1] + r * np.sin(a)]


# ----------------------------------------------------------------------------------------
# Objects
# ----------------------------------------------------------------------------------------
class Obj:
    """A road user. Either on a Path with (T, S) knots relative to t0, or static."""
    __slots__ = ('cls', 'w', 'l', 'path', 't0', 'T', 'S', 'pos', 'kind', 'smin', 'smax', 'off')

    def __init__(self, cls, w, l, kind, path=None, t0=0.0, T=None, S=None, pos=None,
                 smin=-1e9, smax=1e9, off=0.0):
        self.cls, self.w, self.l, self.kind = cls, w, l, kind
        self.path, self.t0, self.T, self.S, self.pos = path, t0, T, S, pos
        self.smin, self.smax, self.off = smin, smax, off

    def sample(self, t):
        if self.path is None:
            n = len(t)
            return (np.full(n, self.pos[0]), np.full(n, self.pos[1]), np.full(n, self.pos[2]),
                    np.ones(n, bool))
        tr = t - self.t0
        s = np.interp(tr, self.T, self.S)
        valid = (tr >= self.T[0]) & (tr <= self.T[-1]) & (s >= self.smin) & (s <= self.smax) \
            & (s >= 0) & (s <= self.path.L)
        x, y, h = self.path.at(s)
        if self.off:
            x = x - self.off * np.sin(h)
            y = y + self.off * np.cos(h)
        return x, y, h, valid

    def t_at_s(self, s):
        return self.t0 + float(np.interp(s, self.S, self.T))


def veh_size(rng):
    r = rng.random()
    if r < 0.75:
        return 'vehicle', rng.uniform(1.7, 1.95), rng.uniform(4.0, 4.9)
    if r < 0.93:
        return 'vehicle', rng.uniform(1.9, 2.1), rng.uniform(5.0, 6.0)
    return 'vehicle', rng.uniform(2.4, 2.6), rng.uniform(8.0, 12.0)


# ----------------------------------------------------------------------------------------
# Layouts
# ----------------------------------------------------------------------------------------
class Layout:
    """Holds the site polygons, route paths (cached) and traffic generators."""
    def __init__(self, world, rng):
        self.w = world
        self.rng = rng
        self.cache = {}
        self.prof_cache = {}

    def traffic_profile(self, key, path, vfree, vmins=()):
        k = (key, round(vfree * 2) / 2, tuple(vmins))
        if k not in self.prof_cache:
            v = speed_profile(path, round(vfree * 2) / 2, 2.6, 2.0, 2.5, vmins)
            self.prof_cache[k] = time_knots(path, v)
        return self.prof_cache[k]

    def ped_path(self, pts, speed, wait_at=None, wait=0.0):
        p = Path(pts, sigma=0)
        if wait_at is None or wait <= 0:
            T = np.array([0.0, p.L / speed])
            S = np.array([0.0, p.L])
        else:
            T = np.array([0.0, wait_at / speed, wait_at / speed + wait, p.L / speed + wait])
            S = np.array([0.0, wait_at, wait_at, p.L])
        return p, T, S

    def poisson(self, rate, t0, t1):
        n = self.rng.poisson(max(rate, 0) * (t1 - t0))
        return np.sort(self.rng.uniform(t0, t1, n))


class Roundabout(Layout):
    RC = (17.5, 21.0)   # circulating lane radii (inner, outer)
    RB = 23.6            # cyclists
    LARM = 185.0
    RSTART = 135.0
    RLOOP = 225.0
    SITE_R = 100.0
    ARMS = {'S': -90.0, 'E': 0.0, 'N': 90.0, 'W': 180.0}
    OFF = 2.0
    BIKE = 4.1
    PARK = 6.3
    WALK = 8.6
    ZEBRA = 34.0

    def __init__(self, world, rng):
        super().__init__(world, rng)
        self.sites = [('roundabout', circle_poly((0, 0), self.SITE_R, 48))]
        self.entry = 'S'
        self.routes_prob = world['routes']
        # parked cars along arms: fixed per study with per-lap occupancy
        self.park_slots = []
        for a, th in self.ARMS.items():
            t = th * D2R
            R = np.array([-math.sin(t), math.cos(t)])
            for side in (1, -1):
                r = 48.0
                while r < 160:
                    p = r * u(t) + side * self.PARK * R
                    h = t + math.pi if side == 1 else t
                    self.park_slots.append((p[0], p[1], h))
                    r += rng.uniform(5.5, 7.5)

    def lane_pt(self, arm, r, incoming, off=None):
        t = self.ARMS[arm] * D2R
        R = np.array([-math.sin(t), math.cos(t)])
        o = self.OFF if off is None else off
        return r * u(t) + (o if incoming else -o) * R

    def route_poly(self, a_in, a_out, rc, off=None, r_in=None, r_out=None, rj=27.0):
        ti = self.ARMS[a_in] * D2R
        to = self.ARMS[a_out] * D2R
        dth = (to - ti) % (2 * math.pi)
        if dth < 1e-3:
            dth = 2 * math.pi
        aoff = 22 * D2R
        pts = [self.lane_pt(a_in, r_in or self.LARM, True, off), self.lane_pt(a_in, rj, True, off)]
        pts += list(arc((0, 0), rc, ti + aoff, ti + dth - aoff))
        pts += [self.lane_pt(a_out, rj, False, off), self.lane_pt(a_out, r_out or self.LARM, False, off)]
        return np.array(pts)

    def route_path(self, a_in, a_out, rc, kind='veh'):
        key = (a_in, a_out, rc, kind)
        if key not in self.cache:
            off = self.BIKE if kind == 'cyc' else None
            self.cache[key] = Path(self.route_poly(a_in, a_out, rc, off), sigma=4.0 if kind == 'veh' else 3.0)
        return self.cache[key]

    def ego_route(self, name):
        """Return (path, events, scenario, s_site) for an ego lap route, cached."""
        if name in self.cache:
            return self.cache[name]
        a_out = {'rb_right': 'E', 'rb_straight': 'N', 'rb_left': 'W'}[name]
        rc = self.RC[1] if name != 'rb_left' else self.RC[0]
        if name == 'rb_straight' and self.rng.random() < 0.0:
            rc = self.RC[0]
        site = self.route_poly('S', a_out, rc, r_in=self.RSTART, r_out=self.RSTART)
        to = self.ARMS[a_out] * D2R
        ts = self.ARMS['S'] * D2R
        d = (ts - to) % (2 * math.pi)
        if d > math.pi:
            d -= 2 * math.pi           # go the shorter way
        if abs(abs(d) - math.pi) < 1e-3:
            d = -math.pi               # straight: go clockwise via east
        ret = [self.lane_pt(a_out, self.RSTART, False), self.lane_pt(a_out, self.LARM, False)]
        ret += list(arc((0, 0), self.RLOOP, to, to + d, 3.0))
        ret += [self.lane_pt('S', self.LARM, True), self.lane_pt('S', self.RSTART, True)]
        path = Path(compose([(site, 4.0), (np.array(ret), 12.0)]), sigma=0)
        path.s_ret0 = path.closest(ret[0])[0]
        stop_pt = self.lane_pt('S', 28.8, True)
        s_stop, _ = path.closest(stop_pt)
        cp = [self.RC[0] * u(ts + 16 * D2R), self.RC[1] * u(ts + 16 * D2R), self.RB * u(ts + 16 * D2R)]
        ev = [dict(type='giveway', s=s_stop, conf=cp, always_stop=False, gadd=0.0,
                   checks={'left': self.RC[1] * u(ts - 45 * D2R), 'right': self.RC[1] * u(ts + 70 * D2R)},
                   need={'left': True, 'right': False}, s_from=s_stop - 45.0)]
        # pedestrian crossing on exit arm: look for it
        res = (path, ev, 'roundabout_' + name.split('_')[1])
        self.cache[name] = res
        return res

    def gen_traffic(self, ego_path, T0, T1, dens, rng):
        W = self.w
        objs = []
        arms = list(self.ARMS)
        for a in arms:
            if a == self.entry:
                continue
            for t in self.poisson(W['traffic'] * dens, T0 - 40, T1):
                outs = [b for b in arms if b != a]
                b = outs[rng.integers(len(outs))]
                dth = (self.ARMS[b] - self.ARMS[a]) % 360
                rc = self.RC[1] if dth <= 90 or rng.random() < 0.3 else self.RC[0]
                p = self.route_path(a, b, rc)
                vf = rng.uniform(*W['vfree']) * rng.uniform(0.9, 1.08)
                T, S = self.traffic_profile((a, b, rc), p, vf)
                cls, w, l = veh_size(rng)
                objs.append(Obj(cls, w, l, 'moving', p, t, T, S))
        # vehicles leaving towards the south arm are oncoming for the ego (already above)
        # cyclists from all arms (incl. ego arm: ego overtakes them)
        for a in arms:
            for t in self.poisson(W['cyclists'] * dens, T0 - 60, T1):
                outs = [b for b in arms if b != a]
                b = outs[rng.integers(len(outs))]
                p = self.route_path(a, b, self.RB, 'cyc')
                v = rng.uniform(3.8, 6.5)
                T = np.array([0.0, p.L / v])
                S = np.array([0.0, p.L])
                objs.append(Obj('cyclist', rng.uniform(0.55, 0.7), rng.uniform(1.6, 1.9), 'moving', p,
                                t - rng.uniform(0, 20), T, S))
        # pedestrians: pavements and zebras
        for a in arms:
            th = self.ARMS[a] * D2R
            R = np.array([-math.sin(th), math.cos(th)])
            for t in self.poisson(W['peds'] * dens, T0 - 60, T1):
                side = 1 if rng.random() < 0.5 else -1
                r0, r1 = rng.uniform(28, 150), rng.uniform(28, 150)
                pts = [r0 * u(th) + side * self.WALK * R, r1 * u(th) + side * self.WALK * R]
                v = rng.uniform(1.1, 1.6)
                p, T, S = self.ped_path(pts, v)
                objs.append(Obj('pedestrian', 0.5, 0.45, 'ped', p, t - rng.uniform(0, 30), T, S))
            for t in self.poisson(W['peds'] * dens * 0.5, T0 - 20, T1):
                side = 1 if rng.random() < 0.5 else -1
                rz = self.ZEBRA + rng.uniform(-1, 1)
                pts = [rz * u(th) + side * (self.WALK + 3) * R, rz * u(th) + side * self.WALK * R,
                       rz * u(th) - side * self.WALK * R, rz * u(th) - side * (self.WALK + 3) * R]
                v = rng.uniform(1.1, 1.7)
                p, T, S = self.ped_path(pts, v, 3.0, rng.uniform(0, 3))
                objs.append(Obj('pedestrian', 0.5, 0.45, 'ped', p, t, T, S))
        # parked cars
        occ = W['parked'] * rng.uniform(0.7, 1.2)
        for (x, y, h) in self.park_slots:
            if rng.random() < occ:
                cls, w, l = veh_size(rng)
                if l > 7:
                    l = 4.6
                objs.append(Obj('vehicle', w, l, 'parked', pos=(x, y, h + rng.normal(0, 0.03))))
        return objs


class Arterial(Layout):
    XJ = 120.0
    LANES_E = (-1.75, -5.25)
    LANES_W = (1.75, 5.25)
    BIKE = 7.75
    PARK = 9.8
    WALK = 12.5
    SIDE_PARK = 5.3
    SIDE_WALK = 8.0
    X0, X1 = -420.0, 420.0

    def __init__(self, world, rng):
        super().__init__(world, rng)
        XJ = self.XJ
        self.sites = [('merge_zone', [[-290, -58], [-40, -58], [-40, 9], [-290, 9]]),
                      ('side_junction', [[25, -14], [215, -14], [215, 95], [25, 95]])]
        self.park_slots = []
        for (xa, xb, side) in [(-60, 95, 1), (145, 400, 1), (-40, 100, -1), (140, 400, -1), (-420, -300, 1)]:
            x = xa
            while x < xb:
                self.park_slots.append((x, side * self.PARK, 0.0 if side < 0 else math.pi))
                x += rng.uniform(5.5, 8.0)
        for side in (1, -1):
            y = 30.0
            while y < 190:
                self.park_slots.append((XJ + side * self.SIDE_PARK, y, -math.pi / 2 if side < 0 else math.pi / 2))
                y += rng.uniform(5.5, 8.0)

    # ---- ego routes
    def ego_route(self, name):
        if name in self.cache:
            return self.cache[name]
        XJ = self.XJ
        ev = []
        if name.startswith('merge'):
            lane = -5.25 if name == 'merge_keep' else -1.75
            poly = [(-300, -50), (-262, -50), (-232, -8.75), (-150, -8.75), (-100, -5.25)]
            if name == 'merge_change':
                poly += [(-10, -5.25), (30, -1.75)]
            poly += [(232, lane)]
            ret = [(232, lane), (290, lane), (306, -20), (306, -76), (290, -92), (-360, -92), (-378, -76),
                   (-378, -66), (-360, -50), (-300, -50)]
            path = Path(compose([(np.array(poly), 5.0), (np.array(ret), 12.0)]), sigma=0)
            path.s_ret0 = path.closest(ret[0])[0]
            s_m, _ = path.closest((-125, -7.0))
            ev.append(dict(type='merge', s=s_m, s_from=s_m - 70, s_to=s_m + 25,
                           conf=[], checks={}, need={}))
            s_p, _ = path.closest((XJ - 4, lane))
            ev.append(dict(type='pass', s=s_p, s_from=s_p - 60, s_to=s_p + 5, conf=[],
                           checks={'left': np.array([XJ, 35.0])}, need={'left': True}))
            scen = 'merge'
        else:
            xs = XJ - 1.75
            poly = [(xs, 200), (xs, 14), (xs, 9.5)]
            if name == 'side_right':
                poly += [(xs - 2.5, 6.5), (XJ - 9, 5.25), (0, 5.25)]
                ret = [(0, 5.25), (-45, 5.25), (-64, 25), (-64, 252), (-45, 270), (xs, 270), (xs, 200)]
                conf = [np.array([XJ - 5, 5.25]), np.array([XJ - 5, self.BIKE])]
                gadd = 0.0
            else:
                poly += [(xs + 0.5, 4.0), (XJ + 4, -0.5), (XJ + 10, -1.75), (XJ + 45, -1.75), (XJ + 75, -5.25),
                         (250, -5.25)]
                ret = [(250, -5.25), (300, -5.25), (322, 15), (322, 250), (300, 270), (xs, 270), (xs, 200)]
                conf = [np.array([XJ, 5.25]), np.array([XJ, 1.75]), np.array([XJ + 4, -1.75]),
                        np.array([XJ + 4, -5.25]), np.array([XJ, self.BIKE]), np.array([XJ + 4, -self.BIKE])]
                gadd = 1.2
            path = Path(compose([(np.array(poly), 3.5), (np.array(ret), 12.0)]), sigma=0)
            path.s_ret0 = path.closest(ret[0])[0]
            s_stop, _ = path.closest((xs, 13.5))
            ev.append(dict(type='giveway', s=s_stop, conf=conf, always_stop=True, gadd=gadd,
                           checks={'left': np.array([XJ + 45, 3.5]), 'right': np.array([XJ - 45, -3.5])},
                           need={'left': True, 'right': True}, s_from=s_stop - 45))
            scen = 'sideroad_' + name.split('_')[1]
        res = (path, ev, scen)
        self.cache[name] = res
        return res

    def lane_path(self, y, east, key):
        if key not in self.cache:
            pts = [(self.X0, y), (self.X1, y)] if east else [(self.X1, y), (self.X0, y)]
            self.cache[key] = Path(np.array(pts), sigma=0)
        return self.cache[key]

    def side_path(self, kind):
        """Traffic using the side road: out_right/out_left (leave side road), in_from_e/in_from_w."""
        key = ('side', kind)
        if key in self.cache:
            return self.cache[key]
        XJ = self.XJ
        xs, xn = XJ - 1.75, XJ + 1.75
        if kind == 'out_right':
            poly = [(xs, 200), (xs, 9.5), (xs - 2.5, 6.5), (XJ - 9, 5.25), (self.X0, 5.25)]
        elif kind == 'out_left':
            poly = [(xs, 200), (xs, 9.5), (xs + 0.5, 4.0), (XJ + 4, -0.5), (XJ + 10, -1.75), (XJ + 40, -5.25), (self.X1, -5.25)]
        elif kind == 'in_from_w':      # eastbound turning left into side road
            poly = [(self.X0, -1.75), (XJ - 10, -1.75), (XJ - 3, 0.5), (xn, 8), (xn, 200)]
        else:                          # westbound turning right into side road
            poly = [(self.X1, 5.25), (XJ + 8, 5.25), (xn + 0.5, 8.0), (xn, 12), (xn, 200)]
        p = Path(np.array(poly), sigma=3.5)
        self.cache[key] = p
        return p

    def gen_traffic(self, ego_path, T0, T1, dens, rng):
        W = self.w
        objs = []
        for y, east in [(-1.75, True), (-5.25, True), (1.75, False), (5.25, False)]:
            p = self.lane_path(y, east, ('lane', y))
            rate = W['traffic'] * dens * (0.8 if abs(y) > 3 else 1.0)
            for t in self.poisson(rate, T0 - 60, T1):
                vf = rng.uniform(*W['vfree']) * rng.uniform(0.92, 1.12)
                T, S = self.traffic_profile(('lane', y), p, vf)
                cls, w, l = veh_size(rng)
                objs.append(Obj(cls, w, l, 'moving', p, t, T, S))
        for kind in ('out_right', 'out_left', 'in_from_w', 'in_from_e'):
            p = self.side_path(kind)
            for t in self.poisson(W['traffic'] * dens * 0.15, T0 - 40, T1):
                vf = rng.uniform(11, 14)
                vm = ((p.closest((self.XJ - 1.75, 13.0))[0], 0.0),) if kind.startswith('out') else ()
                T, S = self.traffic_profile(('side', kind), p, vf, vm)
                if kind.startswith('out'):
                    s0 = vm[0][0]
                    w = rng.uniform(0.5, 4.0)
                    i = int(np.searchsorted(S, s0))
                    T = np.r_[T[:i + 1], T[i:] + w]
                    S = np.r_[S[:i + 1], S[i:]]
                    keep = np.r_[True, np.diff(T) > 1e-9]
                    T, S = T[keep], S[keep]
                cls, w_, l = veh_size(rng)
                objs.append(Obj(cls, w_, l, 'moving', p, t, T, S))
        for y, east in [(-self.BIKE, True), (self.BIKE, False)]:
            p = self.lane_path(y, east, ('bike', y))
            for t in self.poisson(W['cyclists'] * dens * 2, T0 - 120, T1):
                v = rng.uniform(4.0, 7.5)
                T = np.array([0.0, p.L / v])
                S = np.array([0.0, p.L])
                objs.append(Obj('cyclist', rng.uniform(0.55, 0.7), rng.uniform(1.6, 1.9), 'moving', p, t, T, S))
        # pedestrians along the arterial pavements and side road, crossings at the side road mouth
        XJ = self.XJ
        for t in self.poisson(W['peds'] * dens * 2, T0 - 60, T1):
            side = 1 if rng.random() < 0.5 else -1
            x0 = rng.uniform(-250, 350)
            x1 = x0 + rng.choice([-1, 1]) * rng.uniform(30, 120)
            p, T, S = self.ped_path([(x0, side * self.WALK), (x1, side * self.WALK)], rng.uniform(1.1, 1.6))
            objs.append(Obj('pedestrian', 0.5, 0.45, 'ped', p, t - 30, T, S))
        for t in self.poisson(W['peds'] * dens * 0.6, T0 - 40, T1):
            side = 1 if rng.random() < 0.5 else -1
            y0 = rng.uniform(15, 160)
            p, T, S = self.ped_path([(XJ + side * self.SIDE_WALK, y0),
                                     (XJ + side * self.SIDE_WALK, y0 + rng.choice([-1, 1]) * rng.uniform(20, 60))],
                                    rng.uniform(1.1, 1.6))
            objs.append(Obj('pedestrian', 0.5, 0.45, 'ped', p, t - 20, T, S))
        for t in self.poisson(W['peds'] * dens * 0.5, T0 - 20, T1):
            side = 1 if rng.random() < 0.5 else -1
            yc = 21.0 + rng.uniform(-1, 1)
            pts = [(XJ + side * (self.SIDE_WALK + 3), yc), (XJ + side * self.SIDE_WALK, yc),
                   (XJ - side * self.SIDE_WALK, yc), (XJ - side * (self.SIDE_WALK + 3), yc)]
            p, T, S = self.ped_path(pts, rng.uniform(1.1, 1.6), 3.0, rng.uniform(0, 2.5))
            objs.append(Obj('pedestrian', 0.5, 0.45, 'ped', p, t, T, S))
        # occasional mid-block crossing of the arterial
        for t in self.poisson(W['peds'] * dens * 0.15, T0 - 20, T1):
            xc = rng.uniform(-30, 330)
            if abs(xc - XJ) < 15:
                continue
            side = 1 if rng.random() < 0.5 else -1
            p, T, S = self.ped_path([(xc, side * self.WALK), (xc + rng.uniform(-3, 3), -side * self.WALK)],
                                    rng.uniform(1.2, 1.8))
            objs.append(Obj('pedestrian', 0.5, 0.45, 'ped', p, t, T, S))
        occ = W['parked'] * rng.uniform(0.7, 1.2)
        for (x, y, h) in self.park_slots:
            if rng.random() < occ:
                cls, w, l = veh_size(rng)
                if l > 7:
                    l = 4.6
                objs.append(Obj('vehicle', w, l, 'parked', pos=(x, y, h + rng.normal(0, 0.03))))
        return objs


# ----------------------------------------------------------------------------------------
# World / drivers
# ----------------------------------------------------------------------------------------

def U(rng, ab):
    return float(rng.uniform(ab[0], ab[1]))


def draw_world(fam_name, rng):
    F = FAMILIES[fam_name]
    W = dict(family=fam_name)
    layout = F['layout']
    routes = F['routes']
    if layout == 'choose':
        if rng.random() < 0.5:
            layout, routes = 'roundabout', {'rb_right': 0.3, 'rb_straight': 0.4, 'rb_left': 0.3}
        else:
            layout, routes = 'arterial', {'side_right': 0.5, 'side_left': 0.5}
    W['layout'] = layout
    W['routes'] = routes
    for k in ('traffic', 'cyclists', 'peds', 'parked'):
        W[k] = U(rng, F[k])
    W['vfree'] = F['vfree']
    W['head_rate'] = U(rng, F['head_rate'])
    W['head_noise'] = U(rng, F['head_noise'])
    W['head_out'] = U(rng, F['head_out'])
    W['head_range'] = U(rng, F['head_range'])
    W['head_gap_every'] = U(rng, F['head_gap'])
    W['perc_rate'] = U(rng, F['perc_rate'])
    W['perc_det'] = U(rng, F['perc_det'])
    W['perc_noise'] = U(rng, F['perc_noise'])
    W['perc_range'] = U(rng, F['perc_range'])
    W['clutter'] = U(rng, F['clutter'])
    W['idsw'] = U(rng, F['idsw'])
    W['ego_rate'] = U(rng, F['ego_rate'])
    W['eye'] = [round(U(rng, (0.1, 0.45)), 2), round(U(rng, (0.33, 0.40)), 2)]
    W['mirror_left'] = U(rng, (42, 56))
    W['mirror_right'] = -U(rng, (32, 46))
    W['mirror_rear'] = -U(rng, (16, 24))
    W['cluster_yaw'] = U(rng, (-2, 4))
    W['screen_yaw'] = -U(rng, (18, 28))
    W['low_mix'] = F['low_mix']
    W['reg_rate'] = F['reg_rate']
    W['fast_rate'] = F['fast_rate']
    return W


def draw_drivers(W, n, laps, rng):
    drivers = []
    types = []
    for i in range(n):
        r = rng.random()
        types.append('mostly_regular' if r < 0.38 else ('mostly_low' if r < 0.72 else 'mixed'))
    if n >= 2 and 'mostly_regular' not in types:
        types[0] = 'mostly_regular'
    if n >= 3 and 'mostly_low' not in types:
        types[-1] = 'mostly_low'
    mix = np.array([W['low_mix'][k] for k in LOW_KINDS])
    for i in range(n):
        name = chr(ord('A') + i) if i < 26 else 'D%02d' % i
        p_low = {'mostly_regular': rng.uniform(0.08, 0.25), 'mostly_low': rng.uniform(0.65, 0.88),
                 'mixed': rng.uniform(0.35, 0.6)}[types[i]]
        kw = mix * rng.dirichlet(np.full(len(mix), 1.5)) + 1e-6
        kw = np.where(mix > 0, kw, 0)
        kw /= kw.sum()
        d = dict(name=name, type=types[i], p_low=float(p_low),
                 gain=U(rng, (0.6, 1.0)), lag=U(rng, (0.0, 0.3)), tau_head=U(rng, (0.03, 0.09)),
                 pitch_gain=U(rng, (0.7, 0.95)), pitch_base=U(rng, (-3, 3)), yaw_bias=float(rng.normal(0, 1.2)),
                 rate=U(rng, W['reg_rate']), fast_rate=U(rng, W['fast_rate']),
                 long_look=bool(rng.random() < 0.35), side_bias=int(rng.choice([0, 0, 1, -1])),
                 bias_strength=U(rng, (0.5, 2.0)), temp=U(rng, (0.7, 2.6)), ahead_w=U(rng, (0.8, 1.6)),
                 t_la=U(rng, (1.2, 2.4)), mirror_iv=(U(rng, (4, 7)), U(rng, (9, 15))),
                 instr_iv=U(rng, (10, 30)), gcrit=U(rng, (3.5, 5.5)), kinds=kw.tolist(),
                 one_side=int(rng.choice([1, -1])), fast_style=str(rng.choice(['scenery', 'fixed', 'mixed'])),
                 p_ahead_fast=U(rng, (0.25, 0.45)))
        drivers.append(d)
    # lap labels
    labels = {}
    for d in drivers:
        labels[d['name']] = [bool(rng.random() < d['p_low']) for _ in range(laps)]
    total = n * laps
    allk = [(d['name'], j) for d in drivers for j in range(laps)]
    for _ in range(10 * total):
        nl = sum(sum(v) for v in labels.values())
        frac = nl / total
        if total >= 2 and (nl == 0 or nl == total):
            pass
        elif 0.3 <= frac <= 0.6 or total < 4:
            break
        # flip a lap of the driver whose type agrees with the direction
        want_low = frac < 0.3 or nl == 0
        cand = [(nm, j) for nm, j in allk if labels[nm][j] != want_low]
        wts = np.array([next(dd['p_low'] for dd in drivers if dd['name'] == nm) for nm, j in cand])
        wts = wts if want_low else (1 - wts)
        wts = wts / wts.sum()
        nm, j = cand[rng.choice(len(cand), p=wts)]
        labels[nm][j] = want_low
    return drivers, labels


# ----------------------------------------------------------------------------------------
# Lap simulation
# ----------------------------------------------------------------------------------------
CLASS_W = {'vehicle': 1.0, 'cyclist': 1.35, 'pedestrian': 1.2}


class LapSim:
    def __init__(self, W, layout, drv, rng, route, low, kind_plan):
        self.W, self.L, self.d, self.rng = W, layout, drv, rng
        self.route, self.low, self.kind_plan = route, low, kind_plan

    # ---------------- ego
    def ego_timeline(self, dens):
        W, rng, d = self.W, self.rng, self.d
        path, events, scen = self.L.ego_route(self.route)
        self.path, self.events, self.scenario = path, [dict(e) for e in events], scen
        vf = U(rng, W['vfree']) * rng.uniform(0.95, 1.05)
        self.vfree = vf
        alat = rng.uniform(2.0, 2.8)
        acc, dec = rng.uniform(1.4, 2.2), rng.uniform(1.8, 2.6)
        site_polys = [p for _, p in self.L.sites]
        xs, ys = path.xy[:, 0], path.xy[:, 1]
        insite = np.zeros(len(xs), bool)
        for p in site_polys:
            insite |= in_poly(xs, ys, p)
        vret = min(vf + 4.5, 22.0)

        s_r0 = getattr(path, 's_ret0', path.L)

        def vfn(s):
            return np.where((s > s_r0 + 20) & (s < path.L - 70), vret, vf)

        gws = [e for e in self.events if e['type'] == 'giveway']
        vroll = rng.uniform(3.0, 5.0)
        # free (rolling) profile
        vm = [(e['s'], 0.0 if e['always_stop'] else vroll) for e in gws]
        v = speed_profile(path, vf, alat, acc, dec, vm, vfn)
        T, S = time_knots(path, v)
        self.T_free, self.S_free = T, S
        T1 = T[-1] + 35
        objs = self.L.gen_traffic(path, 0.0, T1, dens, rng)
        waits = []
        for e in gws:
            t_arr_roll = float(np.interp(e['s'], S, T))
            conf_t = []
            for j, o in enumerate(objs):
                if o.path is None or o.kind == 'ped':
                    continue
                for c in e['conf']:
                    sc, dist = o.path.closest(c)
                    if dist < 3.0:
                        conf_t.append((o.t_at_s(sc), j))
                        break
            g = d['gcrit'] + e['gadd']
            ct = np.array(sorted(t for t, _ in conf_t)) if conf_t else np.zeros(0)

            def blocked(tg):
                return np.any((ct > tg - 1.5) & (ct < tg + g))
            must_stop = e['always_stop'] or blocked(t_arr_roll)
            if must_stop:
                v2 = speed_profile(path, vf, alat, acc, dec, [(e['s'], 0.0)], vfn)
                T2, S2 = time_knots(path, v2)
                t_arr = float(np.interp(e['s'], S2, T2))
                tmin = t_arr + (rng.uniform(0.5, 2.0) if e['always_stop'] else rng.uniform(0.3, 1.0))
                cands = [tmin] + [c + 1.5 for c in ct if c + 1.5 > tmin]
                tgo = None
                for c in sorted(cands):
                    if not blocked(c):
                        tgo = c
                        break
                cap = t_arr + max(3.0, min(rng.uniform(12, 22), 112.0 - float(T[-1])))
                if tgo is None or tgo > cap:
                    tgo = max(tmin, min(cap, tgo if tgo else cap))
                    # remove conflicting vehicles that would violate the gap
                    bad = set(j for (tc, j) in conf_t if tgo - 1.5 < tc < tgo + g)
                    objs = [o for j, o in enumerate(objs) if j not in bad]
                # tiny extra reaction time
                tgo += rng.uniform(0.0, 0.6)
                waits.append((e['s'], tgo - t_arr))
                e['t_arr'], e['t_go'], e['stopped'] = t_arr, tgo, True
            else:
                e['t_arr'] = e['t_go'] = t_arr_roll
                e['stopped'] = False
        if waits:
            vmm = [(e['s'], 0.0) if e['stopped'] else (e['s'], vroll) for e in gws]
            v = speed_profile(path, vf, alat, acc, dec, vmm, vfn)
            T, S = time_knots(path, v, [(s, w) for s, w in waits])
        self.T, self.S = T, S
        s_r0 = getattr(path, 's_ret0', path.L)
        self.dur = float(T[-1])
        for e in self.events:
            if e['type'] != 'giveway':
                e['t_arr'] = e['t_go'] = float(np.interp(e['s'], S, T))
            e['t_from'] = float(np.interp(e.get('s_from', e['s'] - 40), S, T))
            e['t_to'] = float(np.interp(e.get('s_to', e['s'] + 5), S, T))
        # leader and follower on the ego path
        sx = path.xy
        ins = np.where(insite)[0]
        s_site_out = float(path.s[ins[-1]]) if len(ins) else path.L
        if rng.random() < 0.55 * min(1.0, dens + 0.2):
            dt = rng.uniform(2.5, 6.0)
            gap = rng.uniform(6, 12)
            cls, w, l = veh_size(rng)
            objs.append(Obj(cls, w, l, 'leader', path, -dt, self.T_free, self.S_free + gap,
                            smax=s_site_out + rng.uniform(20, 80)))
        if rng.random() < 0.6 * min(1.0, dens + 0.2):
            dt = rng.uniform(1.5, 3.5)
            gap = rng.uniform(6.5, 10)
            cls, w, l = veh_size(rng)
            objs.append(Obj(cls, w, l, 'follower', path, dt, T, S - gap, smin=rng.uniform(40, 150),
                            smax=s_site_out + rng.uniform(10, 60)))
        # return-loop traffic: oncoming cars and parked cars along the non-site part of the path
        out_idx = np.where(~insite)[0]
        if len(out_idx):
            n_on = rng.poisson(self.dur * 0.06 * dens)
            pr = Path(sx[::-1].copy(), sigma=0)
            for _ in range(n_on):
                t0 = rng.uniform(-20, self.dur)
                vv = rng.uniform(12, 18)
                Tq = np.array([0.0, pr.L / vv])
                Sq = np.array([0.0, pr.L])
                cls, w, l = veh_size(rng)
                objs.append(Obj(cls, w, l, 'oncoming_ret', pr, t0 - rng.uniform(0, pr.L / vv), Tq, Sq,
                                off=-3.5, smin=0.0, smax=max(0.0, path.L - s_r0 - 15.0)))
            self.ret_oncoming = pr
            for _ in range(rng.poisson(6 * dens)):
                i = out_idx[rng.integers(len(out_idx))]
                x, y = sx[i]
                h = path.h[i]
                cls, w, l = veh_size(rng)
                if l > 7:
                    l = 4.6
                x2, y2 = x + 3.4 * math.sin(h), y - 3.4 * math.cos(h)
                if not any(in_poly(np.array([x2]), np.array([y2]), p)[0] for p in site_polys):
                    objs.append(Obj('vehicle', w, l, 'parked', pos=(x2, y2, h)))
        self.objs = objs
        self.insite_path = insite

    def ego_pose(self, t):
        s = np.interp(t, self.T, self.S)
        x, y, h = self.path.at(s)
        return x, y, h, s

    # ---------------- world on truth grid
    def build_grid(self):
        tk = np.arange(0.0, self.dur + 1e-9, 1.0 / GRID)
        self.tk = tk
        ex, ey, eh, es = self.ego_pose(tk)
        self.ex, self.ey, self.eh, self.es = ex, ey, eh, es
        self.ev = np.gradient(es, tk)
        n = len(self.objs)
        X = np.zeros((n, len(tk)))
        Y = np.zeros_like(X)
        H = np.zeros_like(X)
        V = np.zeros(X.shape, bool)
        for j, o in enumerate(self.objs):
            X[j], Y[j], H[j], V[j] = o.sample(tk)
        # outlier-safe relative geometry; drop colliding moving objects
        dx, dy = X - ex, Y - ey
        dist_c = np.hypot(dx, dy)
        keep = np.ones(n, bool)
        for j, o in enumerate(self.objs):
            if o.kind in ('moving', 'ped', 'oncoming_ret'):
                thr = {'vehicle': 4.6, 'cyclist': 2.0, 'pedestrian': 1.6}[o.cls]
                dd = np.where(V[j], dist_c[j], np.inf)
                if dd.min() < thr:
                    keep[j] = False
            if not np.any(V[j] & (dist_c[j] < 90.0)):
                keep[j] = False
            if o.kind == 'oncoming_ret':
                # oncoming on the return loop: offset to the left of the ego's travel direction
                pass
        self.objs = [o for j, o in enumerate(self.objs) if keep[j]]
        X, Y, H, V = X[keep], Y[keep], H[keep], V[keep]
        self.X, self.Y, self.H, self.V = X, Y, H, V
        c, s = np.cos(eh), np.sin(eh)
        dx, dy = X - ex, Y - ey
        xv = c * dx + s * dy
        yv = -s * dx + c * dy
        self.xv, self.yv = xv, yv
        e0, e1 = self.W['eye']
        self.ang = np.arctan2(yv - e1, xv - e0) * R2D
        self.dist = np.hypot(xv - e0, yv - e1)
        spd = np.zeros_like(X)
        if X.shape[1] > 1:
            spd = np.hypot(np.gradient(X, axis=1), np.gradient(Y, axis=1)) * GRID
        self.spd = spd
        self.moving = np.array([o.kind not in ('parked',) for o in self.objs], bool)
        # future min distance (0..6 s)
        Tn = len(tk)
        dmin = np.full(X.shape, np.inf)
        tmin = np.zeros(X.shape)
        for q in range(0, 61, 5):
            idx = np.minimum(np.arange(Tn) + q, Tn - 1)
            dq = np.hypot(X[:, idx] - ex[idx], Y[:, idx] - ey[idx])
            dq = np.where(V[:, idx] & V, dq, np.inf)
            better = dq < dmin - 1e-6
            dmin = np.where(better, dq, dmin)
            tmin = np.where(better, q / GRID, tmin)
        self.dmin, self.tmin = dmin, tmin
        cw = np.array([CLASS_W[o.cls] for o in self.objs])[:, None] if len(self.objs) else np.zeros((0, 1))
        mv = np.where(self.moving[:, None] & (spd > 0.4), 1.0, 0.12) if len(self.objs) else np.zeros((0, 1))
        rel = cw * mv * (np.exp(-dmin / 7.0) / (1 + tmin / 2.5) + 0.3 * np.exp(-self.dist / 18.0))
        self.vis = V & (self.dist < 70) & (np.abs(self.ang) < 115) & (self.dist > 1.0)
        self.rel = np.where(self.vis, rel, 0.0)
        # road-ahead angle series for 3 lookahead factors
        self.ahead = []
        v = np.maximum(self.ev, 0)
        for f in (0.6, 1.0, 1.5):
            L = np.clip(v * self.d['t_la'] * f, 7.0, 45.0)
            ax, ay, _ = self.path.at(es + L)
            dx, dy = ax - ex, ay - ey
            xa = c * dx + s * dy - e0
            ya = -s * dx + c * dy - e1
            self.ahead.append(np.arctan2(ya, xa) * R2D)
        # site intervals
        ins = np.zeros(len(tk), bool)
        for _, p in self.L.sites:
            ins |= in_poly(ex, ey, p)
        self.insite = ins
        if ins.any():
            i = np.where(ins)[0]
            self.ts0, self.ts1 = tk[i[0]], tk[i[-1]]
        else:
            self.ts0, self.ts1 = 0.0, self.dur
        # roadside points (shop fronts, signs) for static-focused gaze
        rp = []
        for sg in np.arange(5, self.path.L, 25.0):
            x, y, h = self.path.at(sg)
            side = 1 if self.rng.random() < 0.5 else -1
            off = self.rng.uniform(9, 18)
            rp.append((x - side * off * math.sin(h), y + side * off * math.cos(h)))
        self.roadside = np.array(rp)

    def map_angle(self, pt, t):
        """Vehicle-frame yaw (deg) from the eye to map point pt at times t (array)."""
        x, y, h, _ = self.ego_pose(t)
        dx, dy = pt[0] - x, pt[1] - y
        c, s = np.cos(h), np.sin(h)
        xv = c * dx + s * dy - self.W['eye'][0]
        yv = -s * dx + c * dy - self.W['eye'][1]
        return np.arctan2(yv, xv) * R2D, np.hypot(xv, yv)

    # ---------------- behaviour plan
    def plan_modes(self):
        rng, d = self.rng, self.d
        if not self.low:
            self.segments = [(0.0, self.dur + 1, 'regular')]
            self.behaviour = 'attentive'
            if d['long_look']:
                self.behaviour = 'attentive_longlook'
            elif d['side_bias']:
                self.behaviour = 'attentive_sidebias'
            elif d['temp'] > 1.9:
                self.behaviour = 'attentive_randompick'
            return
        prim = self.kind_plan[0]
        site_len = self.ts1 - self.ts0
        if prim == 'partly':
            inner = self.kind_plan[1]
            f = rng.uniform(0.15, 0.45)
            if rng.random() < 0.5:
                ts = self.ts0 + f * site_len
                self.segments = [(0.0, ts, 'regular'), (ts, self.dur + 1, inner)]
                self.behaviour = 'partly_then_' + inner
            else:
                ts = self.ts1 - f * site_len
                self.segments = [(0.0, ts, inner), (ts, self.dur + 1, 'regular')]
                self.behaviour = 'partly_' + inner + '_then_attentive'
            return
        self.segments = [(0.0, self.dur + 1, prim)]
        self.behaviour = prim
        if len(self.kind_plan) > 1 and self.kind_plan[1] != prim:
            sec = self.kind_plan[1]
            fl = rng.uniform(0.2, 0.4) * site_len
            a = rng.uniform(self.ts0, max(self.ts0, self.ts1 - fl))
            self.segments = [(0.0, a, prim), (a, a + fl, sec), (a + fl, self.dur + 1, prim)]
            self.behaviour = prim + '+' + sec

    def mode_at(self, t):
        for a, b, m in self.segments:
            if a <= t < b:
                return m
        return self.segments[-1][2]

    # ---------------- gaze
    def gen_gaze(self):
        rng, d, W = self.rng, self.d, self.W
        N = int(self.dur * GZ) + 1
        tg = np.arange(N) / GZ
        yaw = np.zeros(N)
        pit = np.zeros(N)
        gmul = np.ones(N)
        st = dict(next_mirror=rng.uniform(1, d['mirror_iv'][1]), next_instr=rng.uniform(3, d['instr_iv']),
                  last_check={'left': -99.0, 'right': -99.0}, cur=None, lapse_done=rng.random() < 0.5,
                  shoulder_done=False, fixed_pts=None, stare=None, phone_down=False, n_fix=0)
        i = 0
        cy, cp = float(self.ahead[1][0]), -2.0
        self.targets_log = []
        while i < N:
            t = i / GZ
            mode = self.mode_at(t)
            k = min(int(t * GRID), len(self.tk) - 1)
            tgt, dur = self.choose(mode, t, k, st)
            amp = abs(self._tgt_angle(tgt, np.array([t]))[0][0] - cy)
            D = float(np.clip(0.03 + 0.0024 * amp + rng.uniform(0, 0.03), 0.05, 0.3)) if amp > 1.0 else 0.0
            n_s = int(round(D * GZ))
            n_f = max(1, int(round(dur * GZ)))
            j1 = min(N, i + n_s + n_f)
            ts = tg[i:j1]
            ty, tp, ok = self._tgt_angle(tgt, ts)
            # cut pursuit when target disappears
            if not ok.all():
                bad = np.where(~ok)[0]
                cut = max(bad[0], n_s + 5)
                if cut < len(ts):
                    j1 = i + cut
                    ts, ty, tp = ts[:cut], ty[:cut], tp[:cut]
            m = len(ts)
            if m == 0:
                i += 1
                continue
            # fixation noise: drift + tremor
            drift = np.cumsum(rng.normal(0, 0.45 / math.sqrt(GZ), m))
            drift -= drift[min(n_s, m - 1)]
            fy = ty + drift + rng.normal(0, 0.12, m)
            fp = tp + 0.6 * drift[::-1] * 0.5 + rng.normal(0, 0.1, m)
            if n_s > 0:
                ns = min(n_s, m)
                x = np.arange(1, ns + 1) / ns
                mj = 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5
                fy[:ns] = cy + (fy[ns - 1] - cy) * mj
                fp[:ns] = cp + (fp[ns - 1] - cp) * mj
            yaw[i:i + m] = fy
            pit[i:i + m] = fp
            gmul[i:i + m] = max(0.3, 1 + rng.normal(0, 0.04))
            cy, cp = float(fy[-1]), float(fp[-1])
            st['cur'] = tgt
            st['n_fix'] += 1
            self.targets_log.append((t, m / GZ, tgt[0] if tgt[0] != 'vf' else 'vf', mode))
            i += m
        self.gaze_yaw, self.gaze_pitch, self.gmul = yaw, pit, gmul
        self.shift_rate = st['n_fix'] / max(self.dur, 1) * 60

    def _tgt_angle(self, tgt, ts):
        kind = tgt[0]
        m = len(ts)
        if kind == 'obj':
            j = tgt[1]
            y = np.interp(ts, self.tk, self.ang[j])
            dd = np.interp(ts, self.tk, self.dist[j])
            ok = np.interp(ts, self.tk, self.V[j].astype(float)) > 0.5
            ok &= np.abs(y) < 150
            p = -np.arctan2(1.0, np.maximum(dd, 1.0)) * R2D + tgt[2]
            return y + tgt[3], p, ok
        if kind == 'ahead':
            y = np.interp(ts, self.tk, self.ahead[tgt[1]]) + tgt[2]
            return y, np.full(m, -2.0 + tgt[3]), np.ones(m, bool)
        if kind == 'map':
            y, dd = self.map_angle(tgt[1], ts)
            return y + tgt[2], -np.arctan2(1.0, np.maximum(dd, 1.0)) * R2D, np.ones(m, bool)
        # vehicle-frame fixed direction
        return np.full(m, tgt[1]), np.full(m, tgt[2]), np.ones(m, bool)

    def _dwell(self, rate, shape=2.5):
        mu = max(0.15, 60.0 / rate - 0.08)
        return float(np.clip(self.rng.gamma(shape, mu / shape), 0.12, 8.0))

    def _ahead(self, small=False):
        r = self.rng
        return ('ahead', int(r.choice([0, 1, 1, 2])), float(r.normal(0, 1.5 if small else 3.0)),
                float(r.normal(0, 1.0)))

    def _mirror(self, which):
        W, r = self.W, self.rng
        if which == 'left':
            return ('vf', W['mirror_left'] + r.normal(0, 2), -6 + r.normal(0, 1.5))
        if which == 'right':
            return ('vf', W['mirror_right'] + r.normal(0, 2), -7 + r.normal(0, 1.5))
        return ('vf', W['mirror_rear'] + r.normal(0, 1.5), 8 + r.normal(0, 1.5))

    def _empty_dir(self, k):
        r = self.rng
        vis = np.where(self.vis[:, k])[0] if len(self.objs) else []
        angs = self.ang[vis, k] if len(vis) else np.zeros(0)
        for _ in range(12):
            yv = r.uniform(-75, 75)
            if not len(angs) or np.min(np.abs(angs - yv)) > 10:
                break
        return ('vf', yv, r.uniform(-10, 8))

    def _fixed_points(self, st):
        if st['fixed_pts'] is None:
            W, r = self.W, self.rng
            pts = [('vf', W['screen_yaw'] + r.normal(0, 2), -14 + r.normal(0, 2)),       # infotainment
                   ('vf', -48 + r.normal(0, 6), -4 + r.normal(0, 2)),                   # passenger
                   ('vf', 72 + r.normal(0, 6), -2 + r.normal(0, 2)),                    # side window
                   ('vf', -68 + r.normal(0, 5), -1 + r.normal(0, 2))]                   # right window
            idx = r.choice(4, size=int(r.integers(2, 5)), replace=False)
            st['fixed_pts'] = [pts[i] for i in idx]
        return st['fixed_pts']

    def _active_event(self, t):
        for e in self.events:
            if e['t_from'] <= t <= e['t_go'] + 0.7:
                return e
        return None

    def choose(self, mode, t, k, st):
        rng, d = self.rng, self.d
        if mode in ('regular', 'one_sided', 'late'):
            return self._choose_attn(mode, t, k, st)
        if mode == 'fast':
            rate = d['fast_rate']
            if rng.random() < d['p_ahead_fast']:
                st['fixed_idx'] = None
                return self._ahead(), self._dwell(rate)
            style = d['fast_style']
            if style == 'mixed':
                style = 'scenery' if rng.random() < 0.5 else 'fixed'
            if style == 'fixed':
                pts = self._fixed_points(st)
                cand = [q for q in range(len(pts)) if q != st.get('fixed_idx')]
                q = cand[rng.integers(len(cand))] if cand else 0
                st['fixed_idx'] = q
                p = pts[q]
                return ('vf', p[1] + rng.normal(0, 1.5), p[2] + rng.normal(0, 1)), self._dwell(rate)
            st['fixed_idx'] = None
            return self._empty_dir(k), self._dwell(rate)
        if mode == 'daydream':
            if st['cur'] is not None and st['cur'][0] == 'stare' or rng.random() < 0.25:
                # brief shift away from the stare
                tg = self._empty_dir(k) if rng.random() < 0.6 else self._ahead(True)
                st['cur'] = None
                return tg, rng.uniform(0.3, 1.2)
            yv = rng.normal(0, 5) if rng.random() < 0.75 else rng.uniform(-35, 35)
            return ('vf', yv, rng.normal(-1.5, 2)), rng.uniform(4.0, 12.0)
        if mode == 'phone':
            st['phone_down'] = not st['phone_down']
            if st['phone_down']:
                return ('vf', rng.uniform(-6, 20), rng.uniform(-46, -28)), rng.uniform(1.0, 4.0)
            if rng.random() < 0.12:
                return self._mirror(rng.choice(['rear', 'left'])), rng.uniform(0.3, 0.7)
            return self._ahead(True), rng.uniform(0.4, 2.2)
        if mode == 'static':
            r = rng.random()
            if r < 0.3:
                return self._ahead(), self._dwell(d['rate'])
            parked = [j for j in np.where(self.vis[:, k])[0] if not self.moving[j]] if len(self.objs) else []
            if parked and r < 0.75:
                w = np.exp(-self.dist[parked, k] / 15.0)
                j = int(np.array(parked)[rng.choice(len(parked), p=w / w.sum())])
                return ('obj', j, rng.normal(0, 1), rng.normal(0, 0.8)), self._dwell(d['rate'] * 0.8)
            if len(self.roadside):
                ang, dd = self.map_angle_multi(self.roadside, t)
                okk = np.where((np.abs(ang) < 100) & (dd < 60) & (dd > 4))[0]
                if len(okk):
                    q = okk[rng.integers(len(okk))]
                    return ('map', self.roadside[q], rng.normal(0, 1)), self._dwell(d['rate'] * 0.8)
            return self._empty_dir(k), self._dwell(d['rate'])
        return self._ahead(), 1.0

    def map_angle_multi(self, pts, t):
        x, y, h, _ = self.ego_pose(np.array([t]))
        dx, dy = pts[:, 0] - x[0], pts[:, 1] - y[0]
        c, s = math.cos(h[0]), math.sin(h[0])
        xv = c * dx + s * dy - self.W['eye'][0]
        yv = -s * dx + c * dy - self.W['eye'][1]
        return np.arctan2(yv, xv) * R2D, np.hypot(xv, yv)

    def _choose_attn(self, mode, t, k, st):
        rng, d, W = self.rng, self.d, self.W
        speed = max(self.ev[k], 0.0)
        ev = self._active_event(t)
        side_only = d['one_side'] if mode == 'one_sided' else 0
        late = mode == 'late'
        # --- mirrors and instruments
        if t >= st['next_mirror'] and not (ev and ev['type'] == 'giveway' and ev.get('stopped') and t > ev['t_arr']):
            st['next_mirror'] = t + rng.uniform(*d['mirror_iv'])
            if mode == 'regular' or rng.random() < 0.7:
                r = rng.random()
                which = 'rear' if r < 0.5 else ('left' if r < 0.82 else 'right')
                if side_only == 1 and which == 'right':
                    which = 'left'
                if side_only == -1 and which == 'left':
                    which = 'right'
                return self._mirror(which), rng.uniform(0.35, 1.0)
        if t >= st['next_instr'] and ev is None:
            st['next_instr'] = t + rng.uniform(0.5, 1.5) * d['instr_iv']
            return ('vf', W['cluster_yaw'] + rng.normal(0, 2), rng.uniform(-26, -15)), rng.uniform(0.3, 0.9)
        if mode == 'regular' and not st['lapse_done'] and ev is None and t > 8 and rng.random() < 0.02:
            st['lapse_done'] = True
            return ('vf', W['screen_yaw'] + rng.normal(0, 2), -14 + rng.normal(0, 2)), rng.uniform(0.4, 1.1)
        # --- junction / merge checks
        if ev is not None:
            if ev['type'] == 'merge' and not late:
                if not st['shoulder_done'] and t > ev['t_from'] + 2 and side_only != -1:
                    if rng.random() < 0.5:
                        st['shoulder_done'] = True
                        return ('vf', rng.uniform(78, 100), rng.uniform(-4, 2)), rng.uniform(0.4, 0.9)
                    return self._mirror('left'), rng.uniform(0.4, 1.0)
            elif ev['checks']:
                before = t <= ev['t_go']
                if (before and not late) or (late and t > ev['t_go'] + 0.1):
                    sides = list(ev['checks'])
                    if side_only:
                        sides = [s for s in sides if (s == 'left') == (side_only == 1)]
                    recheck = 2.5 if ev.get('stopped') else 3.5
                    cand = []
                    for sd in sides:
                        since = t - st['last_check'][sd]
                        if since < recheck:
                            continue
                        pw = 0.45 if ev['need'].get(sd) else 0.15
                        if d['side_bias'] and mode == 'regular':
                            pw *= (1 + d['bias_strength']) if (sd == 'left') == (d['side_bias'] == 1) else 0.6
                        # must look at least once before going
                        if (mode == 'regular' and ev['need'].get(sd) and st['last_check'][sd] < ev['t_from']
                                and t > ev['t_go'] - 3.0):
                            pw = 1.0
                        cand.append((sd, pw))
                    for sd, pw in cand:
                        if rng.random() < pw:
                            st['last_check'][sd] = t
                            tg = ('map', ev['checks'][sd], rng.normal(0, 4))
                            dur = rng.uniform(2.0, 4.5) if (d['long_look'] and ev.get('stopped') and mode == 'regular') \
                                else rng.uniform(0.4, 1.3)
                            return tg, dur
        # --- weighted choice: road ahead vs road users
        n = len(self.objs)
        rel = self.rel[:, k].copy() if n else np.zeros(0)
        if n:
            if late:
                over = (self.tmin[:, k] == 0) & (self.dmin[:, k] < 40)
                if ev is not None and t < ev['t_go']:
                    over &= self.xv[:, k] < 0
                rel = np.where(over, rel, 0.0)
            if side_only:
                a = self.ang[:, k]
                rel = np.where((a * side_only < -8), 0.0, rel)
            if d['side_bias'] and mode == 'regular':
                a = self.ang[:, k]
                on = (a * d['side_bias']) > 0
                rel = np.where(on, rel * (1 + d['bias_strength']), np.where(rel > 0.3, rel, rel * 0.5))
            if st['cur'] is not None and st['cur'][0] == 'obj':
                rel[st['cur'][1]] *= 0.15
        stopped = speed < 0.5
        wa = d['ahead_w'] * (1.0 + speed / 5.0) * (0.35 if stopped else 1.0)
        if st['cur'] is not None and st['cur'][0] == 'ahead':
            wa *= 0.6
        wo = 5.0 * rel
        wo = wo / (1.0 + wo.sum() / 8.0)     # attention is limited: many road users do not crowd out the road ahead
        wts = np.r_[wa, wo] ** (1.0 / d['temp']) if n else np.array([1.0])
        wts = np.where(np.r_[True, wo > 1e-4] if n else np.array([True]), wts, 0)
        p = wts / wts.sum()
        c = int(rng.choice(len(p), p=p))
        if c == 0:
            return self._ahead(), self._dwell(d['rate'])
        j = c - 1
        rmax = rel.max() if n else 1
        dur = self._dwell(d['rate']) * (0.75 + 0.7 * rel[j] / max(rmax, 1e-6))
        if d['long_look'] and stopped and rel[j] > 0.35 * rmax and mode == 'regular':
            dur = rng.uniform(2.0, 5.0)
        return ('obj', j, rng.normal(0, 0.8), rng.normal(0, 1.0)), dur

    # ---------------- perception
    def perceive(self, tp, id_alloc):
        """tp: perception times (relative to lap start). Returns rows list of arrays."""
        W, rng = self.W, self.rng
        n = len(self.objs)
        ex, ey, eh, _ = self.ego_pose(tp)
        c, s = np.cos(eh), np.sin(eh)
        out = []
        if n:
            X = np.array([np.interp(tp, self.tk, self.X[j]) for j in range(n)])
            Y = np.array([np.interp(tp, self.tk, self.Y[j]) for j in range(n)])
            Vv = np.array([np.interp(tp, self.tk, self.V[j].astype(float)) > 0.5 for j in range(n)])
            dx, dy = X - ex, Y - ey
            xv = c * dx + s * dy
            yv = -s * dx + c * dy
            r = np.hypot(xv, yv)
            phi = np.arctan2(yv, xv)
            size = np.array([max(o.w, o.l) if o.cls == 'vehicle' else o.w for o in self.objs])
            isveh = np.array([o.cls == 'vehicle' for o in self.objs])
            Rm = W['perc_range']
            inr = Vv & (r < Rm) & (xv > -Rm * 0.6)
            # occlusion by closer vehicles, evaluated at 5 Hz on the truth grid (changes slowly)
            xq, yq, vq = self.xv[:, ::2], self.yv[:, ::2], self.V[:, ::2]
            rq = np.hypot(xq, yq)
            phq = np.arctan2(yq, xq)
            halfq = np.arctan2(0.5 * size[:, None], np.maximum(rq, 0.5))
            inq = vq & (rq < Rm)
            occq = np.zeros(inq.shape, bool)
            occl_ok = isveh[:, None] & inq & (rq < 45.0)
            for q in range(inq.shape[1]):
                ci = np.where(inq[:, q])[0]
                oj = np.where(occl_ok[:, q])[0]
                if len(ci) < 2 or not len(oj):
                    continue
                dphi = phq[ci, q][:, None] - phq[oj, q][None, :]
                dphi = np.abs(np.where(dphi > np.pi, dphi - 2 * np.pi, np.where(dphi < -np.pi, dphi + 2 * np.pi, dphi)))
                cover = (dphi < halfq[oj, q][None, :] - 0.5 * halfq[ci, q][:, None]) & \
                    (rq[oj, q][None, :] < rq[ci, q][:, None] - 1.0)
                occq[ci, q] = cover.any(axis=1)
            qi = np.clip(np.round(tp * GRID / 2).astype(int), 0, occq.shape[1] - 1)
            occ = occq[:, qi]
            pdet = W['perc_det'] * (1.08 - 0.25 * (r / Rm) ** 2)
            pdet *= np.array([0.92 if o.cls == 'pedestrian' else 1.0 for o in self.objs])[:, None]
            det = inr & ~occ & (rng.random(r.shape) < np.minimum(pdet, 0.995))
            sig = W['perc_noise'] * (1 + r / 40.0)
            dt = np.median(np.diff(tp)) if len(tp) > 1 else 0.1
            for j in range(n):
                fr = np.where(det[j])[0]
                if not len(fr):
                    continue
                o = self.objs[j]
                gaps = np.r_[True, np.diff(tp[fr]) > 1.0]
                newid = gaps & (rng.random(len(fr)) < np.where(np.arange(len(fr)) == 0, 1.0, 0.6))
                sw = rng.random(len(fr)) < W['idsw'] * dt
                inc = np.cumsum(newid | sw)
                ids = id_alloc[0] + inc
                id_alloc[0] += int(inc[-1]) + 1
                bias = rng.normal(0, W['perc_noise'] * 0.4, 2)
                xo = xv[j, fr] + bias[0] + rng.normal(0, 1, len(fr)) * sig[j, fr]
                yo = yv[j, fr] + bias[1] + rng.normal(0, 1, len(fr)) * sig[j, fr] * 0.7
                cls = np.full(len(fr), o.cls, dtype=object)
                if o.cls in ('cyclist', 'pedestrian') and rng.random() < 0.06:
                    cls[:] = 'pedestrian' if o.cls == 'cyclist' else 'cyclist'
                wo = o.w * (1 + rng.normal(0, 0.05)) + rng.normal(0, 0.05, len(fr))
                lo = o.l * (1 + rng.normal(0, 0.07)) + rng.normal(0, 0.08, len(fr))
                out.append((tp[fr], ids, cls, xo, yo, np.maximum(wo, 0.2), np.maximum(lo, 0.2)))
        # clutter: short false tracks
        nfalse = rng.poisson(W['clutter'] * (tp[-1] - tp[0] if len(tp) > 1 else 0))
        for _ in range(nfalse):
            i0 = int(rng.integers(len(tp)))
            ln = int(rng.integers(1, max(2, int(1.5 * W['perc_rate']))))
            fr = np.arange(i0, min(len(tp), i0 + ln))
            x0, y0 = rng.uniform(-10, W['perc_range'] * 0.8), rng.uniform(-18, 18)
            vx, vy = rng.normal(0, 1.5, 2)
            tt = tp[fr] - tp[fr[0]]
            cl = rng.choice(['vehicle', 'pedestrian', 'cyclist'], p=[0.5, 0.35, 0.15])
            ww, ll = (1.8, 4.3) if cl == 'vehicle' else ((0.5, 0.5) if cl == 'pedestrian' else (0.6, 1.7))
            ids = np.full(len(fr), id_alloc[0])
            id_alloc[0] += 1
            out.append((tp[fr], ids, np.full(len(fr), cl, dtype=object),
                        x0 + vx * tt + rng.normal(0, 0.3, len(fr)), y0 + vy * tt + rng.normal(0, 0.3, len(fr)),
                        np.full(len(fr), ww) * rng.uniform(0.7, 1.3), np.full(len(fr), ll) * rng.uniform(0.7, 1.3)))
        return out


# ----------------------------------------------------------------------------------------
# Study generation
# ----------------------------------------------------------------------------------------

def pick_kinds(drv, rng):
    kw = np.array(drv['kinds'])
    prim = LOW_KINDS[int(rng.choice(len(kw), p=kw))]
    sub = [k for k in LOW_KINDS if k not in ('partly', 'one_sided', 'late')]
    subw = np.array([kw[LOW_KINDS.index(k)] for k in sub]) + 0.02
    subw /= subw.sum()
    if prim == 'partly':
        return [prim, sub[int(rng.choice(len(sub), p=subw))]]
    if rng.random() < 0.3:
        others = [k for k in LOW_KINDS if k not in ('partly', prim)]
        ow = np.array([kw[LOW_KINDS.index(k)] for k in others]) + 0.02
        ow /= ow.sum()
        return [prim, others[int(rng.choice(len(others), p=ow))]]
    return [prim]


def fmt_rows(cols, fmts):
    f = ','.join(fmts) + '\n'
    return ''.join(f % r for r in zip(*cols))


class Clock:
    """Sensor clock with small interval jitter, produced lap by lap (strictly increasing)."""
    def __init__(self, rng, t0, rate, jitter):
        self.rng, self.t, self.rate, self.jit = rng, t0 + rng.uniform(0, 1.0 / rate), rate, jitter

    def upto(self, t1):
        n = int((t1 - self.t) * self.rate * 1.2) + 10
        dt = (1.0 / self.rate) * np.clip(1 + self.rng.normal(0, self.jit, n), 0.5, 1.5)
        t = self.t + np.r_[0.0, np.cumsum(dt)]
        out = t[t < t1]
        self.t = t[len(out)]
        return out


def generate(out, family, seed, laps, ndrivers, quiet=False):
    t_start = time.time()
    fam_i = list(FAMILIES).index(family)
    ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, fam_i, 7919])
    rng = np.random.default_rng(ss)
    W = draw_world(family, rng)
    layout = Roundabout(W, rng) if W['layout'] == 'roundabout' else Arterial(W, rng)
    drivers, labels = draw_drivers(W, ndrivers, laps, rng)
    os.makedirs(out, exist_ok=True)
    truth = ['driver,lap,attention,scenario,behaviour\n']
    world_lines = ['family: %s' % family, 'seed: %d' % seed, 'description: %s' % FAMILIES[family]['desc'],
                   'layout: %s' % W['layout'], 'routes: %s' % json.dumps(W['routes']),
                   'sites: %s' % ', '.join(n for n, _ in layout.sites)]
    for k in ('traffic', 'cyclists', 'peds', 'parked', 'head_rate', 'head_noise', 'head_out', 'head_range',
              'head_gap_every', 'perc_rate', 'perc_det', 'perc_noise', 'perc_range', 'clutter', 'idsw', 'ego_rate',
              'mirror_left', 'mirror_right', 'mirror_rear', 'cluster_yaw', 'screen_yaw'):
        world_lines.append('%s: %.4g' % (k, W[k]))
    world_lines.append('vfree_range_mps: %s' % (list(W['vfree']),))
    world_lines.append('eye_point_m: %s' % W['eye'])
    world_lines.append('low_mix: %s' % json.dumps(W['low_mix']))
    nlow = 0
    for di, drv in enumerate(drivers):
        drng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, fam_i, 101 + di]))
        name = drv['name']
        world_lines.append('driver %s: ' % name + ', '.join(
            '%s=%s' % (k, ('%.3g' % v) if isinstance(v, float) else v) for k, v in drv.items()
            if k not in ('name', 'kinds')) + ', low_kind_weights=' +
            json.dumps(dict(zip(LOW_KINDS, [round(x, 3) for x in drv['kinds']]))))
        t0 = 1.7e9 + 86400.0 * (seed % 997) + 3600.0 * di + 1800.0 * fam_i + round(drng.uniform(0, 600), 2)
        tcur = t0
        routes = list(W['routes'])
        rp = np.array([W['routes'][r] for r in routes])
        lap_recs = []
        gz_t, gz_y, gz_p, gz_m = [], [], [], []
        ego_rows, obj_rows = [], []
        id_alloc = [int(drng.integers(1, 500))]
        ego_clock = Clock(drng, t0, W['ego_rate'], 0.01)
        perc_clock = Clock(drng, t0, W['perc_rate'], 0.02)
        for lap in range(1, laps + 1):
            low = labels[name][lap - 1]
            kinds = pick_kinds(drv, drng) if low else []
            route = routes[int(drng.choice(len(routes), p=rp))]
            dens = float(np.clip(drng.lognormal(0, 0.35), 0.4, 2.2))
            sim = LapSim(W, layout, drv, drng, route, low, kinds)
            sim.ego_timeline(dens)
            sim.build_grid()
            sim.plan_modes()
            sim.gen_gaze()
            dur = sim.dur
            lap_recs.append((lap, tcur, tcur + dur))
            # gaze (internal 100 Hz, lap-relative) -> global
            ng_l = len(sim.gaze_yaw)
            tl = tcur + np.arange(ng_l) / GZ
            keep_l = tl < tcur + dur - 1e-6
            gz_t.append(tl[keep_l])
            gz_y.append(sim.gaze_yaw[keep_l])
            gz_p.append(sim.gaze_pitch[keep_l])
            gz_m.append(sim.gmul[keep_l])
            # ego
            te = ego_clock.upto(tcur + dur)
            x, y, h, s = sim.ego_pose(te - tcur)
            v = np.interp(te - tcur, sim.tk, np.maximum(sim.ev, 0))
            hh = (h + drng.normal(0, 0.003, len(te)) + np.pi) % (2 * np.pi) - np.pi
            ego_rows.append((te, x + drng.normal(0, 0.03, len(te)), y + drng.normal(0, 0.03, len(te)), hh,
                             np.maximum(v + drng.normal(0, 0.05, len(te)), 0)))
            # perception
            tp = perc_clock.upto(tcur + dur)
            if len(tp):
                for rows in sim.perceive(tp - tcur, id_alloc):
                    obj_rows.append((rows[0] + tcur,) + rows[1:])
            in_site = float(sim.insite.sum()) / GRID
            truth.append('%s,%d,%s,%s,%s\n' % (name, lap, 'low' if low else 'regular', sim.scenario, sim.behaviour))
            nlow += int(low)
            world_lines.append('  lap %s/%d: route=%s density=%.2f dur=%.1fs in_site=%.1fs objects=%d behaviour=%s '
                               'gaze_shifts_per_min=%.0f waits=%s' % (
                                   name, lap, route, dens, dur, in_site, len(sim.objs), sim.behaviour,
                                   sim.shift_rate,
                                   ','.join('%.1f' % (e['t_go'] - e['t_arr']) for e in sim.events
                                            if e['type'] == 'giveway') or '-'))
            tcur += dur
        # ---- head tracker
        gy = np.concatenate(gz_y)
        gp = np.concatenate(gz_p)
        gm = np.concatenate(gz_m)
        tgz = np.concatenate(gz_t)
        hy = drv['gain'] * gm * gy
        hp = drv['pitch_gain'] * gp
        # first-order head smoothing (causal exponential kernel)
        tau = drv['tau_head']
        kk = np.exp(-np.arange(int(5 * tau * GZ) + 1) / (tau * GZ))
        kk /= kk.sum()
        hy = np.convolve(np.r_[np.full(len(kk) - 1, hy[0]), hy], kk, 'valid')
        hp = np.convolve(np.r_[np.full(len(kk) - 1, hp[0]), hp], kk, 'valid')
        th = Clock(drng, t0, W['head_rate'], 0.03).upto(tcur)
        hyt = np.interp(th - drv['lag'], tgz, hy) + drv['yaw_bias']
        hpt = np.interp(th - drv['lag'], tgz, hp) + drv['pitch_base']
        nh = len(th)
        ym = hyt + drng.normal(0, W['head_noise'], nh)
        pm = hpt + drng.normal(0, W['head_noise'] * 0.8, nh)
        outl = drng.random(nh) < W['head_out']
        ym[outl] += drng.choice([-1, 1], outl.sum()) * drng.uniform(12, 45, outl.sum())
        pm[outl] += drng.normal(0, 10, outl.sum())
        conf = np.clip(drng.normal(0.9, 0.05, nh), 0.55, 1.0)
        conf[outl] = np.clip(drng.uniform(0.45, 0.9, outl.sum()), 0, 1)
        rng_lim = W['head_range']
        edge = np.abs(hyt) > rng_lim - 8
        conf[edge] = np.clip(conf[edge] - drng.uniform(0, 0.3, edge.sum()), 0, 1)
        beyond = np.abs(hyt) > rng_lim
        nanm = beyond & (drng.random(nh) < 0.7)
        conf[beyond] = drng.uniform(0.0, 0.45, beyond.sum())
        down = hpt < -28
        lowd = down & (drng.random(nh) < 0.25)
        conf[lowd] = drng.uniform(0.1, 0.5, lowd.sum())
        # random short gaps
        ngaps = drng.poisson((tcur - t0) / W['head_gap_every'])
        gapm = np.zeros(nh, bool)
        for _ in range(ngaps):
            a = drng.uniform(t0, tcur)
            gapm |= (th >= a) & (th < a + drng.uniform(0.1, 1.5))
        nanm |= gapm
        conf[gapm] = 0.0
        ys = np.char.mod('%.2f', ym).astype(object)
        ps = np.char.mod('%.2f', pm).astype(object)
        ys[nanm] = 'nan'
        ps[nanm] = 'nan'
        ddir = os.path.join(out, 'drive_%s' % name)
        os.makedirs(ddir, exist_ok=True)
        with open(os.path.join(ddir, 'head.csv'), 'w') as f:
            f.write('t,yaw_deg,pitch_deg,confidence\n')
            f.write(fmt_rows([th, ys, ps, conf], ['%.3f', '%s', '%s', '%.2f']))
        with open(os.path.join(ddir, 'ego.csv'), 'w') as f:
            f.write('t,x_m,y_m,heading_rad,speed_mps\n')
            for r in ego_rows:
                f.write(fmt_rows(r, ['%.3f', '%.3f', '%.3f', '%.5f', '%.3f']))
        with open(os.path.join(ddir, 'objects.csv'), 'w') as f:
            f.write('t,id,class,x_m,y_m,width_m,length_m\n')
            if obj_rows:
                cols = [np.concatenate([r[q] for r in obj_rows]) for q in range(7)]
                order = np.argsort(cols[0], kind='stable')
                cols = [c[order] for c in cols]
                f.write(fmt_rows(cols, ['%.3f', '%d', '%s', '%.2f', '%.2f', '%.2f', '%.2f']))
        with open(os.path.join(ddir, 'drive.yaml'), 'w') as f:
            f.write('drive: drive_%s\ndriver: %s\neye_point_m: [%.2f, %.2f]\nlaps:\n' % (name, name, W['eye'][0], W['eye'][1]))
            for lap, a, b in lap_recs:
                f.write('  - {lap: %d, start: %.3f, end: %.3f}\n' % (lap, a, b))
    with open(os.path.join(out, 'truth.csv'), 'w') as f:
        f.write(''.join(truth))
    feats = [{'type': 'Feature', 'properties': {'name': n},
              'geometry': {'type': 'Polygon', 'coordinates': [[list(map(float, p)) for p in poly] + [list(map(float, poly[0]))]]}}
             for n, poly in layout.sites]
    with open(os.path.join(out, 'sites.geojson'), 'w') as f:
        json.dump({'type': 'FeatureCollection', 'features': feats}, f, indent=1)
    el = time.time() - t_start
    with open(os.path.join(out, 'world.txt'), 'w') as f:
        f.write('\n'.join(world_lines) + '\n')
    tot = laps * ndrivers
    if not quiet:
        print('gen_b: family=%s seed=%d layout=%s drivers=%d laps=%d low=%d (%.0f%%) -> %s in %.1fs' % (
            family, seed, W['layout'], ndrivers, tot, nlow, 100.0 * nlow / max(tot, 1), out, el))
    return dict(nlow=nlow, total=tot, seconds=el)


# ----------------------------------------------------------------------------------------
# Self-test
# ----------------------------------------------------------------------------------------

def read_csv(path):
    with open(path) as f:
        hdr = f.readline().strip().split(',')
        rows = [ln.rstrip('\n').split(',') for ln in f if ln.strip()]
    return hdr, rows


def check_study(d, errs):
    import glob
    sites = json.load(open(os.path.join(d, 'sites.geojson')))
    polys = [f['geometry']['coordinates'][0] for f in sites['features']]
    names = [f['properties']['name'] for f in sites['features']]
    if len(set(names)) != len(names):
        errs.append('site names not unique')
    hdr, truth = read_csv(os.path.join(d, 'truth.csv'))
    if hdr != ['driver', 'lap', 'attention', 'scenario', 'behaviour']:
        errs.append('truth header')
    att = set(r[2] for r in truth)
    if att != {'regular', 'low'}:
        errs.append('both labels not present: %s' % att)
    stats = []
    for dd in sorted(glob.glob(os.path.join(d, 'drive_*'))):
        hh, head = read_csv(os.path.join(dd, 'head.csv'))
        if hh != ['t', 'yaw_deg', 'pitch_deg', 'confidence']:
            errs.append('head header %s' % dd)
        th = np.array([float(r[0]) for r in head])
        if not np.all(np.diff(th) > 0):
            errs.append('head t not increasing %s' % dd)
        cf = np.array([float(r[3]) for r in head])
        if cf.min() < 0 or cf.max() > 1:
            errs.append('confidence range')
        he, ego = read_csv(os.path.join(dd, 'ego.csv'))
        if he != ['t', 'x_m', 'y_m', 'heading_rad', 'speed_mps']:
            errs.append('ego header')
        E = np.array(ego, float)
        if not np.all(np.diff(E[:, 0]) > 0):
            errs.append('ego t not increasing %s' % dd)
        ho, objs = read_csv(os.path.join(dd, 'objects.csv'))
        if ho != ['t', 'id', 'class', 'x_m', 'y_m', 'width_m', 'length_m']:
            errs.append('objects header')
        to = np.array([float(r[0]) for r in objs])
        if len(to) and not np.all(np.diff(to) >= 0):
            errs.append('objects t decreasing')
        if set(r[2] for r in objs) - {'vehicle', 'pedestrian', 'cyclist'}:
            errs.append('bad class')
        _ = [int(r[1]) for r in objs]
        y = open(os.path.join(dd, 'drive.yaml')).read()
        laps = []
        for ln in y.splitlines():
            if ln.strip().startswith('- {lap:'):
                parts = ln.strip()[3:-1].split(',')
                kv = dict(p.split(':') for p in parts)
                laps.append((int(kv['lap']), float(kv[' start']), float(kv[' end'])))
        prev = -1
        for lap, a, b in laps:
            if a < prev or b <= a:
                errs.append('laps overlap %s' % dd)
            prev = b
            m = (E[:, 0] >= a) & (E[:, 0] < b)
            ins = np.zeros(m.sum(), bool)
            for p in polys:
                ins |= in_poly(E[m, 1], E[m, 2], p)
            if not ins.any():
                errs.append('lap %d of %s never inside a site' % (lap, dd))
            dt = np.median(np.diff(E[m, 0]))
            stats.append((b - a, ins.sum() * dt))
            if not (30 <= b - a <= 120) or not (15 <= ins.sum() * dt <= 60):
                errs.append('lap %d of %s duration %.1f / in-site %.1f out of range' % (lap, dd, b - a, ins.sum() * dt))
    return stats


def self_test():
    import tempfile
    errs = []
    with tempfile.TemporaryDirectory() as tmp:
        for fam in FAMILIES:
            for seed in (1, 2):
                d = os.path.join(tmp, '%s_%d' % (fam, seed))
                generate(d, fam, seed, 4, 3, quiet=True)
                e = []
                st = check_study(d, e)
                durs = [a for a, _ in st]
                ins = [b for _, b in st]
                print('  %-20s seed %d: laps %d  dur %.0f-%.0f s  in-site %.0f-%.0f s  %s' % (
                    fam, seed, len(st), min(durs), max(durs), min(ins), max(ins), 'OK' if not e else e))
                errs += e
        # determinism
        a = os.path.join(tmp, 'det_a')
        b = os.path.join(tmp, 'det_b')
        generate(a, 'roundabout', 5, 2, 2, quiet=True)
        generate(b, 'roundabout', 5, 2, 2, quiet=True)
        for fn in ('truth.csv', 'world.txt', 'drive_A/head.csv', 'drive_B/objects.csv', 'drive_B/ego.csv'):
            if open(os.path.join(a, fn)).read() != open(os.path.join(b, fn)).read():
                errs.append('not deterministic: ' + fn)
    print('self-test: %s' % ('PASS' if not errs else 'FAIL (%d problems)' % len(errs)))
    return 0 if not errs else 1


# ----------------------------------------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(description='gen_b driver-attention study generator (suburban/arterial)')
    ap.add_argument('--out')
    ap.add_argument('--seed', type=int)
    ap.add_argument('--family', default='roundabout')
    ap.add_argument('--laps-per-driver', type=int, default=20)
    ap.add_argument('--drivers', type=int, default=5)
    ap.add_argument('--list-families', action='store_true')
    ap.add_argument('--self-test', action='store_true')
    a = ap.parse_args(argv)
    if a.list_families:
        for k, v in FAMILIES.items():
            print('%-20s %s' % (k, v['desc']))
        return 0
    if a.self_test:
        return self_test()
    if a.out is None or a.seed is None:
        ap.error('--out DIR and --seed N are required')
    if a.family not in FAMILIES:
        ap.error('unknown family %r (choose from: %s)' % (a.family, ', '.join(FAMILIES)))
    if not (1 <= a.laps_per_driver <= 500):
        ap.error('--laps-per-driver must be between 1 and 500')
    if not (1 <= a.drivers <= 26):
        ap.error('--drivers must be between 1 and 26')
    if a.seed < 0:
        ap.error('--seed must be a non-negative integer')
    if os.path.exists(a.out) and not os.path.isdir(a.out):
        ap.error('--out %s exists and is not a directory' % a.out)
    generate(a.out, a.family, a.seed, a.laps_per_driver, a.drivers)
    return 0


if __name__ == '__main__':
    sys.exit(main())
