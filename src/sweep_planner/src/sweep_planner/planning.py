"""Grid planning for the capture sequencer. ROS-free.

What a camera sees at a turntable pose, and the pose that centres the board in it, come from the
calibration core through its binding (turntable_calibration_py: visibility.h's boardView and
centredPose, the one rule the predictor and the sim use too), with the NOMINAL rig: data-sheet
focal length / pixel size, principal point at the image centre, no distortion, the nominal mounts
and board placements, the ideal turntable.

Two plans:
  paper     per camera and placement an n_outer x n_inner grid at the lattice step, centred on the
            pose where the camera looks at the board centre (Xu et al. 2019: 4 x 4 at 3°).
  coverage  per camera and placement every pose of the lattice (anchored at that centred pose) that
            keeps all inner corners inside the image by the margin and stays within the soft
            limits; the union of their corners covers the image up to the margin ("all"), or the
            fewest of them that still reach every coverage cell ("greedy").

Poses are ordered serpentine (as in the paper: sweep the outer axis, step the inner axis once,
sweep back), each camera's block oriented so that it starts next to where the last one ended.
"""
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np
import turntable_calibration_py as tcp

from .rig import Rig


class PlanningError(ValueError):
    """No valid plan for this rig description; the message says which camera / placement."""


@dataclass
class Pose:
    index: int          # 0-based position in the whole plan
    segment: str        # board placement name
    camera: str         # the camera that faces the board and is triggered
    outer: float        # planned outer angle, rad
    inner: float        # planned inner angle, rad
    grid: Tuple[int, int] = (0, 0)  # lattice indices (outer, inner) relative to the centred pose

    @property
    def key(self):
        """Identity of the pose, independent of its position in the plan (used by --resume)."""
        return "%s/%s/%+.4f/%+.4f" % (self.segment, self.camera, math.degrees(self.outer),
                                      math.degrees(self.inner))

    @property
    def pose_id(self):
        return "%s/%s/%04d" % (self.segment, self.camera, self.index + 1)

    def to_dict(self):
        return {"index": self.index, "segment": self.segment, "camera": self.camera,
                "outer": self.outer, "inner": self.inner, "key": self.key}


@dataclass
class SweepRow:
    """One row of a continuous plan (issue 32): the turntable runs along one axis at constant speed
    while the free-running cameras stream. The sequencer moves (at full speed, settled) to
    `approach`, publishes a SweepRecord "start", moves to `depart` at `speed` on the swept axis,
    then publishes "end". [start, end] is the useful constant-speed span; approach/depart lie
    `run_up` beyond it on the swept axis (acceleration and deceleration happen outside the span).
    make_sim_bag's sweep file has one line per row (SweepRow.to_line / from_line)."""
    index: int                    # 0-based position of the row in the plan
    segment: str                  # board placement name
    camera: str                   # the camera whose block the row belongs to (it faces the board)
    axis: str                     # "outer" or "inner": the axis swept; the other stands still
    start: Tuple[float, float]    # (outer, inner) rad: start of the useful constant-speed span
    end: Tuple[float, float]      # (outer, inner) rad: its end (differs from start on `axis` only)
    speed: float                  # rad/s along the row (> 0)
    run_up: float                 # rad before start / after end on `axis` (accelerate, decelerate)
    cameras: Tuple[str, ...] = ()  # cameras whose frames are wanted along the row (default: camera)

    def _direction(self):
        k = 0 if self.axis == "outer" else 1
        return 1.0 if self.end[k] >= self.start[k] else -1.0, k

    @property
    def approach(self):
        d, k = self._direction()
        p = list(self.start)
        p[k] -= d * self.run_up
        return tuple(p)

    @property
    def depart(self):
        d, k = self._direction()
        p = list(self.end)
        p[k] += d * self.run_up
        return tuple(p)

    @property
    def wanted(self):
        return tuple(self.cameras) if self.cameras else (self.camera,)

    @property
    def key(self):
        """Identity of the row, independent of its position in the plan (used by --resume)."""
        return "%s/%s/sweep/%s/%+.4f/%+.4f/%+.4f/%+.4f" % (
            self.segment, self.camera, self.axis, math.degrees(self.start[0]), math.degrees(self.start[1]),
            math.degrees(self.end[0]), math.degrees(self.end[1]))

    def seconds_useful(self):
        k = 0 if self.axis == "outer" else 1
        return abs(self.end[k] - self.start[k]) / self.speed

    def to_dict(self):
        return {"index": self.index, "segment": self.segment, "camera": self.camera, "axis": self.axis,
                "start": list(self.start), "end": list(self.end), "speed": self.speed, "run_up": self.run_up,
                "cameras": list(self.wanted), "key": self.key}

    def to_line(self):
        """`segment camera axis start_outer start_inner end_outer end_inner speed run_up cams` (rad,
        rad/s; cams comma-separated): make_sim_bag's --sweep file."""
        return "%s %s %s %.12f %.12f %.12f %.12f %.12f %.12f %s" % (
            self.segment, self.camera, self.axis, self.start[0], self.start[1], self.end[0], self.end[1],
            self.speed, self.run_up, ",".join(self.wanted))

    @staticmethod
    def from_line(index, line):
        w = line.split()
        if len(w) != 10 or w[2] not in ("outer", "inner"):
            raise PlanningError("sweep row %d: expected `segment camera outer|inner start_outer start_inner "
                                "end_outer end_inner speed run_up cams`, got %r" % (index + 1, line))
        v = [float(x) for x in w[3:9]]
        return SweepRow(index, w[0], w[1], w[2], (v[0], v[1]), (v[2], v[3]), v[4], v[5], tuple(w[9].split(",")))


@dataclass
class Segment:
    name: str
    prompt: str
    poses: List[Pose]


@dataclass
class Plan:
    kind: str
    segments: List[Segment]
    coverage: Dict[Tuple[str, str], dict] = field(default_factory=dict)  # (segment, camera) -> stats
    rows: List[SweepRow] = field(default_factory=list)  # a continuous plan's rows (kind "continuous"); empty: stop-and-go

    @property
    def continuous(self):
        return bool(self.rows)

    def poses(self):
        return [p for s in self.segments for p in s.poses]

    def digest(self):
        # a continuous plan is its rows (its poses are the exposures expected along them)
        keys = [r.key for r in self.rows] if self.rows else [p.key for p in self.poses()]
        return hashlib.sha1(json.dumps([self.kind] + keys).encode()).hexdigest()[:16]

    def to_dict(self):
        d = {"kind": self.kind, "digest": self.digest(),
             "segments": [{"name": s.name, "prompt": s.prompt,
                           "poses": [p.to_dict() for p in s.poses]} for s in self.segments]}
        if self.rows:
            d["rows"] = [r.to_dict() for r in self.rows]
        return d


# ---------------------------------------------------------------------------------------------
# What the nominal camera sees (the core's visibility rule, through the binding)


def core_camera(rig, camera):
    """The nominal camera as the core's CameraIntrinsics (data sheet, no distortion)."""
    return rig.cameras[camera].intrinsics()


def core_board(rig, placement=None):
    """The core's BoardSpec of a placement's board (the rig's board without a placement)."""
    if placement is not None:
        return rig.placement_board(placement).spec
    return tcp.BoardSpec(cols=rig.corners_cols, rows=rig.corners_rows, square_size=rig.square_size)


def board_view(rig, camera, placement, outer, inner, margin=None, full_board=True, min_corners=4):
    """What the camera sees of the placement's board at (outer, inner) (rad): a tcp.BoardView with
    visible, corner_ids, pixels (N, 2) and, when not visible, the reason in words. A board with ids
    (ChArUco, AprilGrid) counts in part, with min_corners (the core's rule)."""
    opts = tcp.VisibilityOptions(margin_px=rig.margin_px if margin is None else margin,
                                 require_full_board=full_board, min_corners=min_corners)
    return tcp.boardView(core_camera(rig, camera), rig.cameras[camera].T_platform_camera, core_board(rig, placement),
                         placement.T_base_board, outer, inner, tcp.TurntableErrorModel(), opts)


def board_fully_visible(rig, camera, placement, outer, inner, margin=None):
    """True when every inner corner is in front of the camera and inside the image by the margin,
    and the camera sees the board's front (the side facing the rig)."""
    return board_view(rig, camera, placement, outer, inner, margin).visible


def corner_pixels(rig, camera, placement, outer, inner):
    """Pixels (N, 2) of the board corners inside the image (no margin) at (outer, inner)."""
    return board_view(rig, camera, placement, outer, inner, margin=0.0, full_board=False, min_corners=0).pixels


def within_limits(rig, outer, inner, eps=1e-9):
    """Inside the soft limits, or beyond one by at most eps (rad): the rounding of a lattice pose
    on a limit (20 x 3 deg is 60.00000000000001 deg); clamp_to_limits puts such a pose on it."""
    return (rig.outer_limits[0] - eps <= outer <= rig.outer_limits[1] + eps
            and rig.inner_limits[0] - eps <= inner <= rig.inner_limits[1] + eps)


def clamp_to_limits(rig, outer, inner):
    """(outer, inner) inside the soft limits: a pose within_limits took within its eps beyond a
    limit is put on the limit, which the driver accepts (it refuses 1e-16 rad beyond: no motion)."""
    return (min(max(outer, rig.outer_limits[0]), rig.outer_limits[1]),
            min(max(inner, rig.inner_limits[0]), rig.inner_limits[1]))


def centred_pose(rig, camera, placement):
    """(outer, inner) where the board centre projects onto the principal point (the core's
    centredPose: the board centre on the optical axis)."""
    try:
        return tcp.centredPose(rig.cameras[camera].T_platform_camera, placement.T_base_board,
                               rig.placement_board(placement).centre())
    except tcp.NoCentredPose:
        raise PlanningError("camera %s, placement %s: no turntable pose brings the board centre onto "
                            "the image centre with the nominal rig description" % (camera, placement.name))


# ---------------------------------------------------------------------------------------------
# Coverage


def coverage_stats(rig, camera, placement, angles):
    """How the union of observed corners covers the image: cells hit, the four corner cells, extent."""
    cam = rig.cameras[camera]
    ncol, nrow = rig.coverage_cells
    hit = np.zeros((nrow, ncol), dtype=bool)
    umin = vmin = float("inf")
    umax = vmax = -float("inf")
    for outer, inner in angles:
        uv = corner_pixels(rig, camera, placement, outer, inner)
        if not len(uv):
            continue
        ci = np.clip((uv[:, 0] / cam.width * ncol).astype(int), 0, ncol - 1)
        ri = np.clip((uv[:, 1] / cam.height * nrow).astype(int), 0, nrow - 1)
        hit[ri, ci] = True
        umin, umax = min(umin, uv[:, 0].min()), max(umax, uv[:, 0].max())
        vmin, vmax = min(vmin, uv[:, 1].min()), max(vmax, uv[:, 1].max())
    return {"cells_hit": int(hit.sum()), "cells_total": int(hit.size),
            "corner_cells_hit": bool(hit[0, 0] and hit[0, -1] and hit[-1, 0] and hit[-1, -1]),
            "extent_px": [umin, vmin, umax, vmax] if angles else None, "cells": hit}


def _cells_of(rig, camera, placement, outer, inner):
    cam = rig.cameras[camera]
    ncol, nrow = rig.coverage_cells
    uv = corner_pixels(rig, camera, placement, outer, inner)
    ci = np.clip((uv[:, 0] / cam.width * ncol).astype(int), 0, ncol - 1)
    ri = np.clip((uv[:, 1] / cam.height * nrow).astype(int), 0, nrow - 1)
    return set(zip(ri.tolist(), ci.tolist()))


# The detector's rule for views of part of a board (turntable_calibration_core detection.h,
# DetectionOptions::min_line_spread, config/solver.yaml detection.min_line_spread): the corners'
# board positions must spread at least this many corner pitches from their best-fitting line.
MIN_LINE_SPREAD = 0.4


def corner_spread(board, corner_ids):
    """RMS distance of the corners' board positions from their best-fitting line, in corner
    pitches (the detector's measure)."""
    pts = np.asarray(board.spec.cornerPositions())[np.asarray(corner_ids, dtype=int), :2]
    if len(pts) < 2:
        return 0.0
    d = pts - pts.mean(axis=0)
    lam = np.linalg.eigvalsh(d.T @ d / len(pts))[0]
    pitch = board.spec.square_size
    if board.spec.type == "aprilgrid":
        pitch = 0.5 * (1.0 + board.keys.get("tag_spacing", 0.3)) * board.spec.square_size
    return math.sqrt(max(0.0, lam)) / pitch


def view_counts(rig, camera, placement, outer, inner):
    """True when the pose gives a usable view: the whole board inside the image by the margin, or,
    for a board with ids (ChArUco, AprilGrid), at least planning.best.min_corners of its corners,
    not near one line (the detector's detection.min_line_spread, MIN_LINE_SPREAD): the planner
    never asks for a view the detector would refuse."""
    board = rig.placement_board(placement)
    if board.partial:
        v = board_view(rig, camera, placement, outer, inner, full_board=False,
                       min_corners=int(rig.best.get("min_corners", 8)))
        return v.visible and corner_spread(board, v.corner_ids) >= MIN_LINE_SPREAD
    return board_fully_visible(rig, camera, placement, outer, inner)


def _lattice_candidates(rig, camera, placement, step=None, search_range=None):
    bc, ac = centred_pose(rig, camera, placement)
    step = rig.step if step is None else step
    rng = rig.search_range if search_range is None else search_range
    n = int(math.floor(rng / step + 1e-9))
    cand = []
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            b, a = bc + i * step, ac + j * step
            if within_limits(rig, b, a):
                b, a = clamp_to_limits(rig, b, a)
                if view_counts(rig, camera, placement, b, a):
                    cand.append((i, j, b, a))
    return cand


def _greedy_cover(rig, camera, placement, cand):
    cells = [_cells_of(rig, camera, placement, b, a) for (_, _, b, a) in cand]
    reachable = set().union(*cells) if cells else set()
    chosen, covered = [], set()
    while covered != reachable:
        k = max(range(len(cand)), key=lambda q: (len(cells[q] - covered), -abs(cand[q][0]) - abs(cand[q][1])))
        chosen.append(cand[k])
        covered |= cells[k]
    return chosen


# ---------------------------------------------------------------------------------------------
# Ordering


def serpentine(block, start=None):
    """Orders lattice poses [(i, j, outer, inner), ...]: rows of equal inner index j, the outer axis
    swept alternately up and down. Of the four orientations the one starting nearest `start`
    (outer, inner) is chosen; returns the ordered list."""
    if not block:
        return []
    rows = sorted(set(j for (_, j, _, _) in block))
    best, best_d = None, None
    for rows_up in (True, False):
        for first_up in (True, False):
            order = []
            up = first_up
            for j in (rows if rows_up else rows[::-1]):
                row = sorted((p for p in block if p[1] == j), key=lambda p: p[0], reverse=not up)
                order.extend(row)
                up = not up
            d = 0.0 if start is None else max(abs(order[0][2] - start[0]), abs(order[0][3] - start[1]))
            if best is None or d < best_d - 1e-12:
                best, best_d = order, d
    return best


def path_length(angles, start=(0.0, 0.0)):
    """Sum of per-move max(|Δouter|, |Δinner|) (both axes move together), from `start`."""
    total, prev = 0.0, start
    for a in angles:
        total += max(abs(a[0] - prev[0]), abs(a[1] - prev[1]))
        prev = a
    return total


# ---------------------------------------------------------------------------------------------
# Plans


def _blocks_paper(rig, camera, placement):
    bc, ac = centred_pose(rig, camera, placement)
    no, ni = rig.paper_grid
    block = []
    for i in range(no):
        for j in range(ni):
            oi, oj = i - (no - 1) / 2.0, j - (ni - 1) / 2.0
            b, a = bc + oi * rig.step, ac + oj * rig.step
            if not within_limits(rig, b, a):
                raise PlanningError("paper plan, camera %s, placement %s: pose outer %.3f° inner %.3f° is "
                                    "beyond the soft limits" % (camera, placement.name, math.degrees(b),
                                                                math.degrees(a)))
            b, a = clamp_to_limits(rig, b, a)
            if not board_fully_visible(rig, camera, placement, b, a):
                raise PlanningError("paper plan, camera %s, placement %s: at outer %.3f° inner %.3f° the "
                                    "board is not fully inside the image (margin %.0f px)"
                                    % (camera, placement.name, math.degrees(b), math.degrees(a), rig.margin_px))
            block.append((int(round(2 * oi)), int(round(2 * oj)), b, a))
    return block


def _blocks_coverage(rig, camera, placement):
    cand = _lattice_candidates(rig, camera, placement)
    if rig.coverage_select == "greedy" and cand:
        cand = _greedy_cover(rig, camera, placement, cand)
    return cand


def make_plan(rig, kind, cameras=None):
    """Builds the plan `kind` ("paper" or "coverage") for the given cameras (default: all)."""
    if kind not in ("paper", "coverage"):
        raise PlanningError("unknown plan %r (expected paper or coverage)" % kind)
    names = list(rig.cameras) if cameras is None else list(cameras)
    for n in names:
        if n not in rig.cameras:
            raise PlanningError("camera %r is not in the rig description %s (cameras: %s)"
                                % (n, rig.source, ", ".join(rig.cameras)))
    segments, coverage = [], {}
    index = 0
    here = (0.0, 0.0)
    for placement in rig.placements:
        blocks = {}
        for cam in names:
            block = (_blocks_paper if kind == "paper" else _blocks_coverage)(rig, cam, placement)
            if block:
                blocks[cam] = block
                coverage[(placement.name, cam)] = coverage_stats(rig, cam, placement,
                                                                 [(b, a) for (_, _, b, a) in block])
        poses = []
        remaining = list(blocks)
        while remaining:
            # next: the camera block whose best orientation starts nearest to where we are
            ordered = {c: serpentine(blocks[c], here) for c in remaining}
            cam = min(remaining, key=lambda c: max(abs(ordered[c][0][2] - here[0]),
                                                   abs(ordered[c][0][3] - here[1])))
            remaining.remove(cam)
            for (i, j, b, a) in ordered[cam]:
                poses.append(Pose(index, placement.name, cam, b, a, (i, j)))
                index += 1
            here = (poses[-1].outer, poses[-1].inner)
        segments.append(Segment(placement.name, placement.prompt, poses))
    seen = set(c for (_, c) in coverage)
    missing = [c for c in names if c not in seen]
    if missing:
        raise PlanningError("%s plan: camera(s) %s never see the whole board in any placement within the "
                            "soft limits; check the rig description %s" % (kind, ", ".join(missing), rig.source))
    return Plan(kind, segments, coverage)


def format_plan(plan, rig=None):
    """Human-readable plan: one line per pose, with a coverage summary per camera."""
    poses = plan.poses()
    lines = ["plan %s: %d poses in %d segment(s), digest %s, motion %.1f°"
             % (plan.kind, len(poses), len(plan.segments), plan.digest(),
                math.degrees(path_length([(p.outer, p.inner) for p in poses])))]
    for seg in plan.segments:
        lines.append("segment %s (%d poses)%s" % (seg.name, len(seg.poses),
                                                 (": " + seg.prompt) if seg.prompt else ""))
        for p in seg.poses:
            lines.append("  %4d  %-8s outer %+9.3f°  inner %+9.3f°" % (p.index + 1, p.camera,
                                                                      math.degrees(p.outer),
                                                                      math.degrees(p.inner)))
    for (seg, cam), st in plan.coverage.items():
        ext = st["extent_px"]
        lines.append("coverage %s/%s: %d of %d cells, image corners %s, corners seen u %.0f..%.0f v %.0f..%.0f px"
                     % (seg, cam, st["cells_hit"], st["cells_total"],
                        "covered" if st["corner_cells_hit"] else "NOT covered", ext[0], ext[2], ext[1], ext[3]))
    return "\n".join(lines)
