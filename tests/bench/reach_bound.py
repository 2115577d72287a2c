"""A lower bound on a leg's flight time with the turns in it: the reachable set of the
double integrator on a grid, over-approximated (issue 11, Helsinki).

The corner-blind bound (``planner.lower_bound``) flies the shortest way at full speed
round every corner. This one propagates every state (position, velocity) a flight
within the limits can be in, sampled h seconds apart from the flown entry state,
as a set of grid cells (position cells dp, velocity cells dv), and returns the
first sample time at which the set can hold a state at the leg's end (within the
hover margin at the rest speed). Every step marks every cell that a true state
could be in, so the set only grows against the truth; a flight that arrives sooner
would have to be in it earlier: **the leg takes longer than the time returned**.

One step, for a true state p in cell c, v in velocity cell j, |a| <= A, |v| <= V:

- v' = v + dv with |dv| <= A h: every velocity cell within A h of cell j's box;
- p' = p + h v + e with |e| <= A h^2 / 2: every position cell within that of the
  box c + h v_j +- (dp + h dv) / 2 (dp = h dv, so the shift is whole cells);
- p' in free space: cells not wholly inside the buildings grown by the clearance
  less 0.5 ft (the buildings the leg's map counts, as the corner-blind bound);
- the way between samples is within A h^2 / 8 of its chord (|p''| <= A), so points
  of the chord are within that of free space; checked at fractions of the chord from
  either end, with the cells' and the step's slack added to the tolerance;
- a state too far from the end (straight line) to reach it at rest in the time left,
  from any speed (``reach_ft``), is dropped: it cannot matter to a flight that arrives
  by ``--t-max``.

The set is bits: (vx, vy, north, east/64) uint64. Slack makes the bound lower than
the true least time (velocity cells add about dv / h to the acceleration, position
cells and the step's free displacement e let the set creep about dp / h + A h / 2
sideways); it is a bound all the same.

Measured (session 16, this 2-core VM): too loose at the grids it can afford to say
anything of Helsinki. Open space, rest to rest (dv 2, h 2): 100 ft in 4 s (the true
least time 7.41 s), 400 ft in 12 s (15.42 s). KRUUNU from its flown entry (dv 3,
h 2, 652 x 619 cells, 4.4 min, 3 GB): 26 s, under the corner-blind bound's 27.9 s.

Usage: python tests/bench/reach_bound.py MISSION LEG LOG [--dv 2] [--h 2] [--t-max S]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import shapely

sys.path.insert(0, str(Path(__file__).parent))
from kinematic_bound import entry_state  # noqa: E402

from ctgplan.missions.loader import load_mission  # noqa: E402
from ctgplan.planner.lower_bound import counted_footprints, kinematics  # noqa: E402
from ctgplan.terrain.world import World  # noqa: E402


def shift(a: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """a moved by (dx, dy) cells along its last two axes (north rows, east bits), zeros in."""
    out = np.zeros_like(a)
    nx = a.shape[-2]
    if abs(dx) >= nx:
        return out
    src = a[..., max(-dx, 0):nx - max(dx, 0), :]
    dst = out[..., max(dx, 0):nx - max(-dx, 0), :]
    wq, b = divmod(dy, 64)          # python divmod: b in [0, 64)
    nw = a.shape[-1]
    if abs(wq) > nw:
        return out
    if b == 0:
        if wq >= 0:
            dst[..., wq:] = src[..., :nw - wq]
        else:
            dst[..., :nw + wq] = src[..., -wq:]
        return out
    lo = src << np.uint64(b)
    hi = src >> np.uint64(64 - b)
    # bit k of the result's word w: (word w - wq) << b | (word w - wq - 1) >> (64 - b)
    for part, off in ((lo, wq), (hi, wq + 1)):
        if off >= 0:
            if off < nw:
                dst[..., off:] |= part[..., :nw - off]
        elif -off < nw:
            dst[..., :nw + off] |= part[..., -off:]
    return out


def dilate_axis(a: np.ndarray, axis: int, r: int) -> np.ndarray:
    """OR of a shifted by -r..r along a (non-bit) axis."""
    if r <= 0:
        return a
    out = a.copy()
    n = a.shape[axis]
    for d in range(1, r + 1):
        if d >= n:
            break
        sl_dst = [slice(None)] * a.ndim
        sl_src = [slice(None)] * a.ndim
        sl_dst[axis], sl_src[axis] = slice(d, None), slice(None, n - d)
        out[tuple(sl_dst)] |= a[tuple(sl_src)]
        sl_dst[axis], sl_src[axis] = slice(None, n - d), slice(d, None)
        out[tuple(sl_dst)] |= a[tuple(sl_src)]
    return out


def rows_of(radius: float, box: float) -> list[tuple[int, int]]:
    """The lattice offsets d with |max(|d| - box, 0)| <= radius as rectangles (a, b):
    |dx| <= a, |dy| <= b, whose union is the set."""
    r = int(np.floor(radius + box)) + 1
    rects: list[tuple[int, int]] = []
    for dy in range(r + 1):
        ey = max(dy - box, 0.0)
        if ey > radius:
            break
        ax = int(np.floor(box + np.sqrt(radius * radius - ey * ey) + 1e-9))
        rects.append((ax, dy))
    # keep the corners of the staircase: (a, b) with no (a' >= a, b' >= b) after it
    out = []
    for i, (ax, dy) in enumerate(rects):
        if i + 1 == len(rects) or rects[i + 1][0] < ax:
            out.append((ax, dy))
    return out


def dilate_rects(a: np.ndarray, ax0: int, ax1: int, rects: list[tuple[int, int]],
                 bits: bool = False) -> np.ndarray:
    """a dilated by the union of the rectangles, over axes ax0 and ax1 (ax1 the bit axis
    when ``bits``)."""
    core = min(min(r[0] for r in rects), min(r[1] for r in rects))
    base = dilate_axis(a, ax0, core)
    base = dilate_bits(base, core) if bits else dilate_axis(base, ax1, core)
    out = np.zeros_like(a)
    for rx, ry in rects:
        t = dilate_axis(base, ax0, rx - core)
        t = dilate_bits(t, ry - core) if bits else dilate_axis(t, ax1, ry - core)
        out |= t
    return out


def dilate_bits(a: np.ndarray, r: int) -> np.ndarray:
    out = a.copy()
    for d in range(1, r + 1):
        out |= shift(a, 0, d)
        out |= shift(a, 0, -d)
    return out


def pack(mask: np.ndarray) -> np.ndarray:
    """(nx, ny) bool -> (nx, ceil(ny / 64)) uint64, bit k of word w = column 64 w + k."""
    nx, ny = mask.shape
    nw = -(-ny // 64)
    m = np.zeros((nx, nw * 64), bool)
    m[:, :ny] = mask
    b = np.packbits(m, axis=-1, bitorder="little")
    return b.reshape(nx, nw, 8).copy().view("<u8").reshape(nx, nw).astype(np.uint64)


def reach_ft(v0: float, vmax: float, acc: float, t_s: float) -> float:
    """The longest way flown in ``t_s`` from speed ``v0`` to rest (|v| <= vmax, |a| <= acc)."""
    if t_s <= 0:
        return 0.0
    # speed up to u (<= vmax) for ta, hold, brake u / acc: the best u is the largest
    # that fits, so bisect on the time to rest
    best = 0.0
    for u in np.linspace(0, vmax, 2001):
        ta = abs(u - v0) / acc
        tb = u / acc
        if ta + tb > t_s + 1e-9:
            continue
        d = (u * u - v0 * v0) / (2 * acc) if u >= v0 else (v0 * v0 - u * u) / (2 * acc)
        best = max(best, d + u * (t_s - ta - tb) + u * u / (2 * acc))
    # from v0 straight to rest if that is all the time allows
    if v0 / acc >= t_s:
        best = max(best, v0 * t_s - acc * t_s * t_s / 2)
    return best


def occupied(block: np.ndarray, cells: list[tuple[int, int]], bv: tuple[int, ...], r: int):
    """(position bits: a view, velocity index jx, jy) of the velocity cells in ``block``
    (velocity range ``bv``, index r is 0 ft/s) that hold states."""
    for ix, iy in cells:
        if bv[0] <= ix < bv[1] and bv[2] <= iy < bv[3]:
            a = block[ix - bv[0], iy - bv[2]]
            if a.any():
                yield a, ix - r, iy - r


def leg_obstacles(world: World, leg: int) -> shapely.Geometry:
    """The footprints the leg's map counts, grown by the clearance less 0.5 ft."""
    m, c = world.mission, world.mission.params.ctg
    wp = m.waypoints[leg]
    fps = counted_footprints(world, wp, world.position_ft(m.waypoints[leg - 1]),
                             world.position_ft(wp))
    return shapely.union_all([shapely.buffer(fp, c.clearance_ft - 0.5, quad_segs=8) for fp in fps])


def blocked(grown: shapely.Geometry, xs: np.ndarray, ys: np.ndarray, tol_ft: float) -> np.ndarray:
    """Cells whose centre is more than ``tol_ft`` inside the grown obstacles."""
    core = shapely.buffer(grown, -tol_ft) if tol_ft > 0 else grown
    shapely.prepare(core)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return shapely.contains_xy(core, gx.ravel(), gy.ravel()).reshape(gx.shape)


def bound(world: World, leg: int, p0: np.ndarray, v0: np.ndarray, dv: float, h: float,
          t_max: float, fractions: int = 4) -> dict:
    """The bound of a mission's leg (to a hover waypoint) from the entry state."""
    p, g = world.mission.params, world.mission.params.guidance
    k = kinematics(p)
    wp = world.mission.waypoints[leg]
    assert wp.type.hover, "a hover waypoint's leg (the set ends at rest)"
    out = reach_time(leg_obstacles(world, leg), p0, v0, world.position_ft(wp)[:2],
                     g.hover_margin_h_ft, g.rest_speed_fps, k.accel_h_fps2, k.speed_h_fps,
                     dv, h, t_max, fractions)
    return {"leg": wp.name} | out


def reach_time(grown: shapely.Geometry, p0: np.ndarray, v0: np.ndarray, goal: np.ndarray,
               margin: float, rest: float, acc: float, vmax: float, dv: float, h: float,
               t_max: float, fractions: int = 4) -> dict:
    """The first sample time at which the over-approximated set can be at ``goal`` (within
    ``margin``, at most ``rest`` fast): any flight from (p0, v0) outside ``grown`` takes
    longer than ``bound_s``; ``bound_s`` = ``t_max`` when none is there by then."""
    dp = h * dv
    p0, v0, goal = (np.asarray(z, float) for z in (p0, v0, goal))
    # the region: a flight through a cell flies at least d(start, cell) + d(cell, end)
    longest = reach_ft(float(np.hypot(*v0)), vmax, acc, t_max) + 2 * dp
    semi = longest / 2
    lo = (p0 + goal) / 2 - semi
    xs = np.arange(lo[0] - 40, lo[0] + 2 * semi + 40 + dp, dp)
    ys = np.arange(lo[1] - 40, lo[1] + 2 * semi + 40 + dp, dp)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    # (and a margin for the chord checks' points near the way)
    inside = np.hypot(gx - p0[0], gy - p0[1]) + np.hypot(gx - goal[0], gy - goal[1]) <= longest + 60
    rows, cols = np.nonzero(inside.any(1))[0], np.nonzero(inside.any(0))[0]
    xs, ys = xs[rows[0]:rows[-1] + 1], ys[cols[0]:cols[-1] + 1]
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    d_goal = np.hypot(gx - goal[0], gy - goal[1])
    nx, ny = gx.shape
    t0 = time.perf_counter()
    half_diag = dp / np.sqrt(2)
    free = pack(~blocked(grown, xs, ys, half_diag))
    chord = acc * h * h / 8
    step_slack = h * dv / np.sqrt(2) + acc * h * h / 2
    fr = [(i + 1) / (2 * fractions) for i in range(fractions)]   # (0, 1/2] from either end
    tol_masks = {s: pack(~blocked(grown, xs, ys, chord + 2 * half_diag + s * step_slack))
                 for s in fr}
    R = int(np.ceil(vmax / dv - 0.5))
    jv = np.arange(-R, R + 1)
    vx, vy = np.meshgrid(jv * dv, jv * dv, indexing="ij")
    ex, ey = np.maximum(np.abs(vx) - dv / 2, 0), np.maximum(np.abs(vy) - dv / 2, 0)
    vin = np.hypot(ex, ey) <= vmax
    cells = [(int(a), int(b)) for a, b in zip(*np.nonzero(vin))]
    nv = 2 * R + 1
    nw = free.shape[1]
    t_pre = time.perf_counter() - t0
    prect = rows_of(acc * h * h / 2 / dp, 1.5)
    vrect = rows_of(acc * h / dv, 1.0)
    goal_pos = pack(d_goal <= margin + half_diag)
    goal_vel = np.hypot(ex, ey) <= rest
    S = np.zeros((nv, nv, nx, nw), np.uint64)
    for ix, iy in cells:
        if np.all(np.abs(v0 - np.array([ix - R, iy - R]) * dv) <= dv / 2 + 1e-9):
            box = (np.abs(gx - p0[0]) <= dp / 2 + 1e-9) & (np.abs(gy - p0[1]) <= dp / 2 + 1e-9)
            S[ix, iy] |= pack(box)
    log = []
    out = {"h_s": h, "dv_fps": dv, "dp_ft": dp, "grid": [nx, ny], "pre_s": round(t_pre, 1),
           "entry": [list(map(float, p0)), list(map(float, v0))]}
    n_steps = int(np.ceil(t_max / h))
    for step in range(1, n_steps + 1):
        ts = time.perf_counter()
        # work on the block that holds states, grown by what one step can reach
        vocc = S.any(axis=(2, 3))
        pocc = S.any(axis=(0, 1))
        if not vocc.any():
            break
        vi, vj = np.nonzero(vocc)
        pi, pw = np.nonzero(pocc)
        jmax = int(max(np.abs(vi - R).max(), np.abs(vj - R).max()))
        grow_v = max(r[0] for r in vrect)
        grow_p = jmax + max(r[0] for r in prect) + 1
        bv = (max(vi.min() - grow_v, 0), min(vi.max() + grow_v + 1, nv),
              max(vj.min() - grow_v, 0), min(vj.max() + grow_v + 1, nv))
        bp = (max(pi.min() - grow_p, 0), min(pi.max() + grow_p + 1, nx),
              max(pw.min() - grow_p // 64 - 1, 0), min(pw.max() + grow_p // 64 + 2, nw))
        sub = (slice(bv[0], bv[1]), slice(bv[2], bv[3]), slice(bp[0], bp[1]), slice(bp[2], bp[3]))
        fsub = (slice(bp[0], bp[1]), slice(bp[2], bp[3]))
        # the chord masks from a block larger by their largest shift (no zeros shifted in)
        e = jmax // 2 + 2
        ox0, ox1 = max(bp[0] - e, 0), min(bp[1] + e, nx)
        ow0, ow1 = max(bp[2] - e // 64 - 1, 0), min(bp[3] + e // 64 + 1, nw)
        crop = (slice(bp[0] - ox0, bp[1] - ox0), slice(bp[2] - ow0, bp[3] - ow0))
        outer = {q: m[ox0:ox1, ow0:ow1] for q, m in tol_masks.items()}

        Ssub = S[sub]
        M = np.zeros_like(Ssub)
        for a, jx, jy in occupied(Ssub, cells, bv, R):
            for q in fr:        # the chord's first half, from the start's cell
                a = a & shift(outer[q], -int(round(q * jx)), -int(round(q * jy)))[crop]
            M[jx + R - bv[0], jy + R - bv[2]] = shift(a, jx, jy)
        M = dilate_rects(M, 2, 3, prect, bits=True)
        for a, jx, jy in occupied(M, cells, bv, R):
            for q in fr:        # its second half, from the end's cell
                a &= shift(outer[q], int(round(q * jx)), int(round(q * jy)))[crop]
            a &= free[fsub]
        S = np.zeros_like(S)
        S[sub] = dilate_rects(M, 0, 1, vrect)
        del M
        S[~vin] = 0
        left = t_max - step * h
        far = pack(d_goal - margin - half_diag > reach_ft(min(vmax, acc * left), vmax, acc, left))
        S &= ~far[None, None]
        hit = bool((S[goal_vel] & goal_pos[None]).any())
        count = int(np.bitwise_count(S).sum())
        log.append({"step": step, "t_s": step * h, "states": count,
                    "s": round(time.perf_counter() - ts, 2)})
        print(json.dumps(log[-1]), flush=True)
        if hit:
            return out | {"bound_s": (step - 1) * h, "hit_step": step, "log": log}
        if count == 0:
            break
    return out | {"bound_s": t_max, "hit_step": None, "log": log,
                  "note": f"no state reaches the end within {t_max} s"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission")
    ap.add_argument("leg", type=int)
    ap.add_argument("log", type=Path)
    ap.add_argument("--dv", type=float, default=2.0)
    ap.add_argument("--h", type=float, default=2.0)
    ap.add_argument("--t-max", type=float, default=60.0)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    world = World.from_mission(load_mission(args.mission))
    p0, v0 = entry_state(args.log, world.mission.waypoints[args.leg].name)
    out = bound(world, args.leg, p0, v0, args.dv, args.h, args.t_max)
    print(json.dumps({k: v for k, v in out.items() if k != "log"}))
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
