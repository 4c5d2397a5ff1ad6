"""The continuous sweep (issue 32): the turntable never stops while the cameras stream. ROS-free.

    plan = make_continuous_plan(rig, "paper")          # or "coverage", or blocks=...
    plan.rows                                          # SweepRow per row (planning.py, the contract)
    plan.poses()                                       # the expected exposures along the rows
    continuous_seconds(rig, plan)                      # turntable time
    used_frames(rig, plan)                             # the frames the live node will detect (detect_fps)

From a stop-and-go plan's lattice blocks (per camera and placement; the paper's 4 x 4 at the step,
or the coverage lattice), one row per inner lattice step, swept along the outer axis at a constant
speed over the block's outer extent in that row, serpentine: each row the other way from the one
before (over the plan every part of the lattice is seen turning both ways, which is what tells a
camera's time offset from its pose), each block oriented to start next to where the last one ended.
Rows with fewer than two lattice poses have no extent and are left out.

Speed: the fastest that keeps the motion blur of every corner during one exposure at or below
planning.continuous.max_blur_px (the corners' image speed per unit angular speed, px/rad, from the
core's visibility rule by finite differences at the block's lattice poses: f·(1 + x²/f²) and the
camera's lever arm, about f near the image centre; times the speed and exposure_s) and within the
axis' planning.best.max_velocity_deg_s; the plan says which limit chose it.

Run-up: the useful span [start, end] must be at constant speed, and so must the pairing's fit window
around its first and last exposure (config/solver.yaml pairing.moving_window, two joint states
more): run_up = v² / 2a (planning.best.acceleration_deg_s2) + v (window / 2 + 2 / joint-state rate +
exposure).

The plan's poses are the expected exposures: along each row a frame every 1 / frame_rate_hz s, its
angles those of its exposure's midpoint (what the moving pairing gives it), the row's camera; their
times on the plan's clock (frame_times) are what the predictor's moving pairing needs.
"""
import math
from dataclasses import dataclass

import numpy as np
import turntable_calibration_py as tcp

from .planning import (Plan, PlanningError, Pose, Segment, SweepRow, _blocks_coverage, _blocks_paper, board_view,
                       coverage_stats)

LATTICES = ("paper", "coverage")


@dataclass
class SpeedChoice:
    speed: float            # rad/s along the rows
    limit: str              # "blur" or "max velocity": what chose it
    blur_px: float          # the largest corner blur during one exposure at that speed, px
    px_per_rad: float       # the corners' largest image speed per unit angular speed, px/rad
    blur_speed: float       # rad/s: the speed at the blur budget


def settings(rig):
    """planning.continuous with planning.best's time model (speed, acceleration, settle)."""
    c = dict(rig.continuous)
    b = rig.best
    c["max_velocity"] = math.radians(b["max_velocity_deg_s"])
    c["acceleration"] = math.radians(b["acceleration_deg_s2"])
    c["settle_s"] = b["settle_s"]
    return c


def image_speed_px_per_rad(rig, camera, placement, angles, h=1e-4):
    """The largest image speed of the placement's board corners in `camera` per unit outer-axis
    speed (px/rad) over the poses `angles` [(outer, inner)]: finite differences of the nominal
    corners (the core's visibility rule, every corner in front of the camera)."""
    best = 0.0
    for (b, a) in angles:
        v0 = board_view(rig, camera, placement, b - h, a, margin=0.0, full_board=False, min_corners=0)
        v1 = board_view(rig, camera, placement, b + h, a, margin=0.0, full_board=False, min_corners=0)
        p0 = dict(zip(list(v0.corner_ids), np.asarray(v0.pixels).reshape(-1, 2)))
        for cid, uv in zip(list(v1.corner_ids), np.asarray(v1.pixels).reshape(-1, 2)):
            if cid in p0:
                best = max(best, float(np.linalg.norm(uv - p0[cid])) / (2 * h))
    if best <= 0.0:
        cam = rig.cameras[camera]
        best = cam.f_px  # no corner in the image at these poses: the focal length (f·ω·e)
    return best


def choose_speed(rig, px_per_rad, st=None):
    """The fastest speed whose blur px_per_rad · ω · exposure_s stays within max_blur_px, and within
    the axis' max velocity."""
    st = st or settings(rig)
    e = st["exposure_s"]
    blur_speed = st["max_blur_px"] / (px_per_rad * e) if e > 0 else float("inf")
    if blur_speed < st["max_velocity"]:
        speed, limit = blur_speed, "blur"
    else:
        speed, limit = st["max_velocity"], "max velocity"
    return SpeedChoice(speed, limit, px_per_rad * speed * e, px_per_rad, blur_speed)


def run_up(speed, st):
    """Run-up (and run-out) beyond the useful span, rad: the acceleration's distance plus the
    constant-speed stretch the pairing's fit window needs around the first and last exposure."""
    return (speed * speed / (2.0 * st["acceleration"])
            + speed * (0.5 * st["moving_window_s"] + 2.0 / st["joint_state_rate_hz"] + st["exposure_s"]))


def _rows_of_block(block):
    """{j: (min outer, max outer, inner)} of a lattice block [(i, j, outer, inner)], rows with an extent."""
    rows = {}
    for (_, j, b, a) in block:
        lo, hi, _ = rows.get(j, (b, b, a))
        rows[j] = (min(lo, b), max(hi, b), a)
    return {j: r for j, r in rows.items() if r[1] - r[0] > 1e-9}


def _oriented_rows(block, here):
    """The block's rows [(start_outer, end_outer, inner)] serpentine, of the four orientations the one
    whose first row's start is nearest `here`."""
    rows = _rows_of_block(block)
    js = sorted(rows)
    best, best_d = None, None
    for rows_up in (True, False):
        for first_up in (True, False):
            out, up = [], first_up
            for j in (js if rows_up else js[::-1]):
                lo, hi, a = rows[j]
                out.append((lo, hi, a) if up else (hi, lo, a))
                up = not up
            if not out:
                continue
            d = max(abs(out[0][0] - here[0]), abs(out[0][2] - here[1]))
            if best is None or d < best_d - 1e-12:
                best, best_d = out, d
    return best or []


def lattice_blocks(rig, lattice, cameras=None, placements=None):
    """{(placement name, camera): block} of a stop-and-go plan's lattice ("paper": the 4 x 4 at the
    step, "coverage": the coverage lattice)."""
    if lattice not in LATTICES:
        raise PlanningError("continuous plan: unknown lattice %r (expected %s)" % (lattice, " or ".join(LATTICES)))
    names = list(rig.cameras) if cameras is None else list(cameras)
    out = {}
    for pl in (rig.placements if placements is None else placements):
        for cam in names:
            blk = (_blocks_paper if lattice == "paper" else _blocks_coverage)(rig, cam, pl)
            if blk:
                out[(pl.name, cam)] = blk
    return out


def block_speeds(rig, blocks, st=None):
    """{(placement, camera): SpeedChoice} of lattice blocks: the corners' image speed at the ends of
    the block's rows (where a corner is nearest the image border; at most 16 rows looked at)."""
    st = st or settings(rig)
    by_pl = {p.name: p for p in rig.placements}
    out = {}
    for (pn, cam), blk in blocks.items():
        rows = _rows_of_block(blk)
        js = sorted(rows)
        js = js[::max(1, int(math.ceil(len(js) / 16.0)))] + js[-1:] if js else js
        angles = [(rows[j][x], rows[j][2]) for j in js for x in (0, 1)]
        out[(pn, cam)] = choose_speed(rig, image_speed_px_per_rad(rig, cam, by_pl[pn], angles), st)
    return out


def make_continuous_plan(rig, lattice=None, cameras=None, blocks=None, passes=1, kind="continuous", speeds=None,
                         with_coverage=True):
    """The continuous plan over the lattice blocks (default: those of planning.continuous.lattice,
    "paper"; or `blocks` {(placement, camera): [(i, j, outer, inner)]}), swept `passes` times (each
    pass the rows of the one before backwards). Returns a Plan of kind "continuous" with rows;
    `speeds` (block_speeds) when known; with_coverage=False leaves the coverage figures out."""
    st = settings(rig)
    lattice = lattice or st["lattice"]
    names = list(rig.cameras) if cameras is None else list(cameras)
    for n in names:
        if n not in rig.cameras:
            raise PlanningError("camera %r is not in the rig description %s (cameras: %s)"
                                % (n, rig.source, ", ".join(rig.cameras)))
    if blocks is None:
        blocks = lattice_blocks(rig, lattice, names)
    given_speeds = speeds
    segments, coverage, rows, speeds = [], {}, [], {}
    here = (0.0, 0.0)
    for pl in rig.placements:
        pblocks = {c: blocks[(pl.name, c)] for c in names if (pl.name, c) in blocks and _rows_of_block(blocks[(pl.name, c)])}
        if not pblocks:
            continue
        for cam, blk in pblocks.items():
            if with_coverage:
                coverage[(pl.name, cam)] = coverage_stats(rig, cam, pl, [(b, a) for (_, _, b, a) in blk])
            if given_speeds is not None and (pl.name, cam) in given_speeds:
                speeds[(pl.name, cam)] = given_speeds[(pl.name, cam)]
            else:
                speeds.update(block_speeds(rig, {(pl.name, cam): blk}, st))
        seg_rows = []
        remaining = list(pblocks)
        while remaining:
            ordered = {c: _oriented_rows(pblocks[c], here) for c in remaining}
            cam = min(remaining, key=lambda c: max(abs(ordered[c][0][0] - here[0]), abs(ordered[c][0][2] - here[1])))
            remaining.remove(cam)
            sc = speeds[(pl.name, cam)]
            ru = run_up(sc.speed, st)
            for (s0, s1, a) in ordered[cam]:
                seg_rows.append(SweepRow(0, pl.name, cam, "outer", (s0, a), (s1, a), sc.speed, ru, (cam,)))
            here = (seg_rows[-1].end[0], seg_rows[-1].end[1])
        one = list(seg_rows)
        for k in range(1, max(1, int(passes))):
            back = [SweepRow(0, r.segment, r.camera, r.axis, r.end, r.start, r.speed, r.run_up, r.cameras)
                    for r in reversed(one)]
            seg_rows += back
            one = back
        for r in seg_rows:
            r.index = len(rows)
            rows.append(r)
        segments.append(Segment(pl.name, pl.prompt, []))
    if not rows:
        raise PlanningError("continuous plan: no camera has a lattice row (two lattice poses along the outer axis) "
                            "in any placement; check the rig description %s" % rig.source)
    plan = Plan(kind, segments, coverage, rows)
    plan.speeds = speeds
    _fill_poses(rig, plan, st)
    return plan


def _row_frames(row, st):
    """[(offset s from passing `start`, outer, inner)] of a row's exposures: a frame every 1 / frame_rate,
    each at its exposure's midpoint, every midpoint within the useful span."""
    k = 0 if row.axis == "outer" else 1
    span = abs(row.end[k] - row.start[k])
    d = 1.0 if row.end[k] >= row.start[k] else -1.0
    dt = 1.0 / st["frame_rate_hz"]
    n = int(math.floor(span / row.speed / dt + 1e-9)) + 1
    out = []
    for i in range(n):
        tm = i * dt
        x = row.start[k] + d * row.speed * tm
        p = list(row.start)
        p[k] = x
        out.append((tm, p[0], p[1]))
    return out


def timeline(rig, plan, st=None):
    """(per row the time, s on the plan's clock, at which the turntable passes the row's start at
    speed; the plan's turntable seconds): from the zero pose to each row's approach at full speed
    (both axes, the slower counts), settled, swept to its depart (trapezoid at the row's speed), back
    to zero at the end."""
    st = st or settings(rig)
    vmax, acc = math.degrees(st["max_velocity"]), math.degrees(st["acceleration"])
    t, here, starts = 0.0, (0.0, 0.0), []
    for r in plan.rows:
        q = r.approach
        t += max(tcp.trapezoidMoveSeconds(math.degrees(q[0] - here[0]), vmax, acc),
                 tcp.trapezoidMoveSeconds(math.degrees(q[1] - here[1]), vmax, acc)) + st["settle_s"]
        v, a = r.speed, st["acceleration"]
        ramp = v * v / (2 * a)
        starts.append(t + v / a + max(0.0, r.run_up - ramp) / v)
        t += tcp.trapezoidMoveSeconds(math.degrees(abs(r.depart[0] - r.approach[0]) + abs(r.depart[1] - r.approach[1])),
                                      math.degrees(v), acc)
        here = r.depart
    t += max(tcp.trapezoidMoveSeconds(math.degrees(-here[0]), vmax, acc),
             tcp.trapezoidMoveSeconds(math.degrees(-here[1]), vmax, acc))
    return starts, t


def continuous_seconds(rig, plan):
    """Turntable seconds of a continuous plan (timeline)."""
    return timeline(rig, plan)[1]


def _fill_poses(rig, plan, st):
    starts, _ = timeline(rig, plan, st)
    by_seg = {s.name: s for s in plan.segments}
    times, index = [], 0
    for r, t0 in zip(plan.rows, starts):
        for fi, (tm, b, a) in enumerate(_row_frames(r, st)):
            by_seg[r.segment].poses.append(Pose(index, r.segment, r.camera, b, a, (r.index, fi)))
            # the exposure starts half an exposure before its midpoint
            times.append(t0 + tm - 0.5 * st["exposure_s"])
            index += 1
    plan.frame_times = times


def frame_times(rig, plan):
    """The exposure start times (s, the plan's clock) of plan.poses(), in order."""
    if getattr(plan, "frame_times", None) is None or len(plan.frame_times) != len(plan.poses()):
        st = settings(rig)
        starts, _ = timeline(rig, plan, st)
        times = []
        for r, t0 in zip(plan.rows, starts):
            times += [t0 + tm - 0.5 * st["exposure_s"] for (tm, _, _) in _row_frames(r, st)]
        plan.frame_times = times
    return plan.frame_times


def kept_fraction(rig, plan):
    """The fraction of the wanted frames the live node detects: planning.continuous.detect_fps over
    what the rows stream (frame_rate_hz per wanted camera), at most 1 (detect_fps 0: every frame)."""
    st = settings(rig)
    fps = st["detect_fps"]
    if fps <= 0:
        return 1.0
    wanted = max(len(r.wanted) for r in plan.rows) if plan.rows else 1
    return min(1.0, fps / (st["frame_rate_hz"] * wanted))


def used_frames(rig, plan):
    """[(pose, exposure start time)] the live node will use: along each row the frames kept evenly
    at kept_fraction (every frame offline)."""
    q = kept_fraction(rig, plan)
    times = frame_times(rig, plan)
    out = []
    for p, t in zip(plan.poses(), times):
        k = p.grid[1]
        if q >= 1.0 or math.floor((k + 1) * q + 1e-9) > math.floor(k * q + 1e-9):
            out.append((p, t))
    return out


def summary(rig, plan):
    """Figures of a continuous plan: turntable seconds, useful seconds, frames, frames used, images
    per minute of turntable time, the speeds and their limits."""
    tt = continuous_seconds(rig, plan)
    used = used_frames(rig, plan)
    useful = sum(r.seconds_useful() for r in plan.rows)
    return {"turntable_s": tt, "useful_s": useful, "rows": len(plan.rows), "frames": len(plan.poses()),
            "frames_used": len(used), "images_per_minute": 60.0 * len(used) / tt if tt > 0 else 0.0,
            "kept_fraction": kept_fraction(rig, plan)}


def format_continuous(rig, plan, per_row=True):
    """The lines plan_sweep and the sequencer's dry run print for a continuous plan."""
    st = settings(rig)
    s = summary(rig, plan)
    lines = ["plan %s: %d rows in %d segment(s), %d frames expected (%.0f Hz, %.1f ms exposure), digest %s"
             % (plan.kind, s["rows"], len(plan.segments), s["frames"], st["frame_rate_hz"], 1e3 * st["exposure_s"],
                plan.digest())]
    lines.append("turntable time %.1f s (%.1f s of it sweeping the useful spans); %d frames used%s: %.0f images per "
                 "minute of turntable time"
                 % (s["turntable_s"], s["useful_s"], s["frames_used"],
                    "" if s["kept_fraction"] >= 1 else " (the live node detects %.0f fps: %.0f %% of them)"
                    % (st["detect_fps"], 100 * s["kept_fraction"]), s["images_per_minute"]))
    for (seg, cam), sc in (getattr(plan, "speeds", None) or {}).items():
        lines.append("  %s/%s: speed %.2f°/s, limited by %s (blur budget %.2g px: %.2f°/s; max velocity %.2f°/s); "
                     "blur %.2f px per exposure (corners' image speed up to %.0f px/rad)"
                     % (seg, cam, math.degrees(sc.speed), sc.limit, st["max_blur_px"], math.degrees(sc.blur_speed),
                        math.degrees(st["max_velocity"]), sc.blur_px, sc.px_per_rad))
    if per_row:
        frames = {}
        for p in plan.poses():
            frames[p.grid[0]] = frames.get(p.grid[0], 0) + 1
        for r in plan.rows:
            k = 0 if r.axis == "outer" else 1
            lines.append("  row %3d  %-8s %-5s from %+8.3f° to %+8.3f° at %s %+8.3f°, %.2f°/s, %.2f s useful, "
                         "run-up %.2f°, %d frames"
                         % (r.index + 1, r.camera, r.axis, math.degrees(r.start[k]), math.degrees(r.end[k]),
                            "inner" if k == 0 else "outer", math.degrees(r.start[1 - k]), math.degrees(r.speed),
                            r.seconds_useful(), math.degrees(r.run_up), frames.get(r.index, 0)))
    for (seg, cam), cs in plan.coverage.items():
        ext = cs["extent_px"]
        lines.append("coverage %s/%s (the lattice swept): %d of %d cells, corners seen u %.0f..%.0f v %.0f..%.0f px"
                     % (seg, cam, cs["cells_hit"], cs["cells_total"], ext[0], ext[2], ext[1], ext[3]))
    return "\n".join(lines)


def plan_from_rows(rig, rows, where="rows"):
    """A continuous Plan from rows (a plan file's): checked against the rig (cameras, placements, the
    soft limits of every approach and depart), its expected exposures filled in."""
    from .planning import within_limits
    names = [p.name for p in rig.placements]
    segs = []
    for k, r in enumerate(rows):
        w = "%s[%d]" % (where, k)
        for c in (r.camera,) + tuple(r.wanted):
            if c not in rig.cameras:
                raise PlanningError("%s: camera %r is not in %s" % (w, c, rig.source))
        if r.segment not in names:
            raise PlanningError("%s: segment %r is not a placement of %s (%s)" % (w, r.segment, rig.source,
                                                                                 ", ".join(names)))
        for what, q in (("approach (start - run-up)", r.approach), ("depart (end + run-up)", r.depart)):
            if not within_limits(rig, q[0], q[1]):
                raise PlanningError("%s: the %s outer %.3f° inner %.3f° is beyond the soft limits"
                                    % (w, what, math.degrees(q[0]), math.degrees(q[1])))
        r.index = k
        if r.segment not in segs:
            segs.append(r.segment)
    by = {p.name: p for p in rig.placements}
    plan = Plan("continuous", [Segment(s, by[s].prompt, []) for s in segs], {}, list(rows))
    _fill_poses(rig, plan, settings(rig))
    return plan
