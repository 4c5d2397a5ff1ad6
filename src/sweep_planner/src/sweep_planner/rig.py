"""Nominal rig description (config/rig_nominal.yaml): loading and validation. ROS-free.

Every key is checked: an unknown key, a missing key or a wrong type raises ConfigError with a
message that names the file and the key path (e.g. ``rig.yaml: cameras.cam1.pixel_size_um``).
"""
import copy
import math
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np
import turntable_calibration_py as tcp
import yaml
from turntable_calibration_files import yaml_keys


class ConfigError(ValueError):
    """The rig description is invalid; the message names the file and the key."""


def transform(translation, rpy_deg):
    """4x4 homogeneous transform from a translation and [roll, pitch, yaw] in degrees:
    R = Rz(yaw)·Ry(pitch)·Rx(roll) (the core's poseFromRpy)."""
    r, p, y = (math.radians(v) for v in rpy_deg)
    return tcp.poseFromRpy(np.asarray(translation, dtype=float), r, p, y)


@dataclass
class CameraNominal:
    name: str
    width: int
    height: int
    focal_length_mm: float
    pixel_size_um: float
    trigger: bool
    T_platform_camera: np.ndarray  # 4x4, maps camera-frame points into the platform frame
    trigger_service: str = ""      # a vendor driver's std_srvs/Trigger service that fires one exposure
    trigger_topic: str = ""        # a vendor driver's std_msgs/Empty topic that fires one exposure

    @property
    def f_px(self):
        return self.focal_length_mm * 1e-3 / (self.pixel_size_um * 1e-6)

    @property
    def cx(self):
        return (self.width - 1) / 2.0

    def intrinsics(self):
        """The nominal model as the core's CameraIntrinsics: data-sheet focal length, principal
        point at the image centre, no distortion."""
        return tcp.CameraIntrinsics.fromDataSheet(self.width, self.height, self.focal_length_mm * 1e-3,
                                                  self.pixel_size_um * 1e-6)

    @property
    def cy(self):
        return (self.height - 1) / 2.0


@dataclass
class Board:
    """A board the lab owns (`boards:` of the rig description): its name, the core's BoardSpec and
    the board keys as written (the predictor and the solver config read them with the core's one
    board reader, board_yaml.h)."""
    name: str
    spec: object          # tcp.BoardSpec
    keys: dict            # type, inner_corners / squares, square_size, marker_size, ... as given

    def __deepcopy__(self, memo):
        # the core's BoardSpec is not copied (a value the planner never changes)
        return Board(self.name, self.spec, copy.deepcopy(self.keys, memo))

    @property
    def partial(self):
        """True when a view of part of the board can be used (ChArUco, AprilGrid: corners with ids)."""
        return self.spec.partialViews()

    def centre(self):
        """The board centre in its own frame: the middle of its corner grid."""
        return np.array([(self.spec.cols - 1) * self.spec.square_size / 2.0,
                         (self.spec.rows - 1) * self.spec.square_size / 2.0, 0.0])

    def describe(self):
        return self.spec.describe()


@dataclass
class Placement:
    name: str
    T_base_board: np.ndarray  # 4x4, maps board-frame points into the base frame
    prompt: str = ""
    board: Optional[Board] = None  # None: the rig's board (board.inner_corners, board.square_size_m)


@dataclass
class Rig:
    cameras: Dict[str, CameraNominal]
    corners_cols: int
    corners_rows: int
    square_size: float
    placements: List[Placement]
    outer_limits: Tuple[float, float]  # rad
    inner_limits: Tuple[float, float]  # rad
    step: float  # rad
    paper_grid: Tuple[int, int]
    margin_px: float
    coverage_cells: Tuple[int, int]
    coverage_select: str
    search_range: float  # rad
    source: str = ""
    raw: dict = field(default_factory=dict)
    boards: List[Board] = field(default_factory=list)  # the boards the lab owns (--plan best)
    corner_sigma_px: Optional[float] = None            # planning.corner_sigma_px (None: not given)
    best: dict = field(default_factory=dict)           # planning.best (the time-budget plan)
    encoder_sigma_arcsec: float = 0.0                  # turntable.encoder_sigma_arcsec (0: not counted)
    continuous: dict = field(default_factory=dict)     # planning.continuous (the continuous sweep, issue 32)

    def board_points(self):
        """Inner corners in the board frame, (N, 3): corner (r, c) at (c·s, r·s, 0)."""
        pts = [(c * self.square_size, r * self.square_size, 0.0)
               for r in range(self.corners_rows) for c in range(self.corners_cols)]
        return np.array(pts, dtype=float)

    def board_centre(self):
        return np.array([(self.corners_cols - 1) * self.square_size / 2.0,
                         (self.corners_rows - 1) * self.square_size / 2.0, 0.0])

    def placement_board(self, placement):
        """The Board standing at a placement (the rig's own board when the placement names none)."""
        if placement.board is not None:
            return placement.board
        return Board("board", tcp.BoardSpec(cols=self.corners_cols, rows=self.corners_rows,
                                            square_size=self.square_size),
                     {"inner_corners": [self.corners_cols, self.corners_rows], "square_size": self.square_size})


# planning.best: the time-budget plan (--plan best --minutes M), every key with its default.
BEST_DEFAULTS = {
    "distances_m": [0.5, 0.7, 0.9, 1.2],  # board centre distances from the facing camera tried
    "facing": [],                        # cameras a board may be placed in front of ([] = every camera)
    "operator_s": 60.0,                  # operator's time per placement change, s
    "max_velocity_deg_s": 10.0,          # turntable speed (config/turntable.yaml joints.*)
    "acceleration_deg_s2": 20.0,         # turntable acceleration
    "settle_s": 0.7,                     # settling after a move (dwell, ringing), s
    "exposure_s": 0.3,                   # exposure and image delivery per pose, s
    "min_corners": 8,                    # a partial view needs this many corners (detection.min_corners)
    "partial_step_deg": 6.0,             # lattice step of boards seen in part (ChArUco, AprilGrid)
    "placement_shift_m": 0.01,           # how far from the instruction the operator puts a board (1-sigma per axis)
    "placement_tilt_deg": 1.0,           # ... and how much turned
    "max_placements": 6,                 # placements the search may choose at most
    "target_rotation_arcsec": 5.0,       # the goal: what "best" weighs rotation and translation by
    "target_translation_mm": 0.02,
}

# planning.continuous: the continuous sweep (--plan continuous, issue 32), every key with its default.
CONTINUOUS_DEFAULTS = {
    "frame_rate_hz": 30.0,          # the free-running cameras' frame rate
    "exposure_s": 0.002,            # their exposure time
    "max_blur_px": 1.0,             # the motion blur (focal length x angular speed x exposure) the corners carry
    "joint_state_rate_hz": 100.0,   # the turntable's joint-state rate (config/turntable.yaml rate_hz)
    "encoder_noise_arcsec": 1.0,    # 1-sigma noise of one joint state (config/solver.yaml pairing.encoder_noise_arcsec)
    "moving_window_s": 0.2,         # the pairing's fit window (config/solver.yaml pairing.moving_window)
    "detect_fps": 0.0,              # frames per second the live node detects in all (0 = every frame, offline)
    "lattice": "paper",             # the stop-and-go plan whose lattice blocks are swept (paper or coverage)
}

BOARD_TYPE_KEYS = {
    "checkerboard": (("inner_corners", "square_size"), ()),
    "charuco": (("squares", "square_size", "marker_size", "dictionary"), ("layout", "first_marker_id")),
    "aprilgrid": (("tags", "tag_size", "tag_spacing"), ()),
}


def parse_board(ck, b, path):
    """One entry of `boards:` -> Board (the core's BoardSpec through the binding, validated)."""
    if not isinstance(b, dict):
        ck.fail(path, "expected a mapping")
    btype = b.get("type", "checkerboard")
    if btype not in BOARD_TYPE_KEYS:
        ck.fail(path + ".type", "expected checkerboard, charuco or aprilgrid, got %r" % (btype,))
    req, opt = BOARD_TYPE_KEYS[btype]
    ck.mapping(b, path, ("name",) + req, ("type",) + opt)
    name = ck.string(b["name"], path + ".name")
    keys = {k: v for k, v in b.items() if k != "name"}
    try:
        if btype == "checkerboard":
            c, r = ck.vector(b["inner_corners"], path + ".inner_corners", 2, "integer")
            spec = tcp.BoardSpec(cols=int(c), rows=int(r), square_size=ck.number(b["square_size"], path + ".square_size",
                                                                                 positive=True))
        elif btype == "charuco":
            sx, sy = ck.vector(b["squares"], path + ".squares", 2, "integer")
            spec = tcp.BoardSpec.charuco(int(sx), int(sy), ck.number(b["square_size"], path + ".square_size", True),
                                         ck.number(b["marker_size"], path + ".marker_size", True),
                                         ck.string(b["dictionary"], path + ".dictionary"),
                                         legacy_layout=b.get("layout", "opencv") == "opencv_legacy",
                                         first_marker_id=int(b.get("first_marker_id", 0)))
            if b.get("layout", "opencv") not in ("opencv", "opencv_legacy"):
                ck.fail(path + ".layout", "expected opencv or opencv_legacy, got %r" % (b["layout"],))
        else:
            tc_, tr = ck.vector(b["tags"], path + ".tags", 2, "integer")
            spec = tcp.BoardSpec.aprilgrid(int(tc_), int(tr), ck.number(b["tag_size"], path + ".tag_size", True),
                                           ck.number(b["tag_spacing"], path + ".tag_spacing", True))
        spec.validate(path)
    except tcp.CalibrationError as e:
        ck.fail(path, str(e))
    return Board(name, spec, keys)


class _Checker(yaml_keys.Checker):
    """The one key-path validator (turntable_calibration_files.yaml_keys) plus the rig's own types."""

    def __init__(self, source):
        super().__init__(source, ConfigError)

    def pose(self, value, path):
        self.mapping(value, path, ("translation_m", "rpy_deg"))
        return transform(self.vector(value["translation_m"], path + ".translation_m", 3),
                         self.vector(value["rpy_deg"], path + ".rpy_deg", 3))

    def limits(self, value, path):
        lo, hi = self.vector(value, path, 2)
        if not lo < hi:
            self.fail(path, "expected [min, max] with min < max, got %r" % (value,))
        return math.radians(lo), math.radians(hi)


def parse_rig(data, source="<rig>", defaults_only=False):
    """Validates a parsed YAML document and returns a Rig."""
    ck = _Checker(source)
    if data is None:
        ck.fail("(document)", "the file is empty")
    ck.mapping(data, "", ("cameras", "board", "turntable"), ("planning", "boards"))

    cams = data["cameras"]
    if not isinstance(cams, dict) or not cams:
        ck.fail("cameras", "expected a non-empty mapping of camera name -> description")
    cameras = {}
    for name, c in cams.items():
        p = "cameras.%s" % name
        if not isinstance(name, str) or not name or not (name[0].isalpha() and name.replace("_", "").isalnum()):
            ck.fail(p, "camera name must be a ROS name (letters, digits, _), got %r" % (name,))
        ck.mapping(c, p, ("image_width", "image_height", "focal_length_mm", "pixel_size_um", "T_platform_camera"),
                   ("trigger", "trigger_service", "trigger_topic"))
        ext = {}
        for key in ("trigger_service", "trigger_topic"):
            if key in c:
                v = c[key]
                if not isinstance(v, str) or not v.startswith("/") or " " in v:
                    ck.fail(p + "." + key, "expected an absolute ROS name such as /%s/trigger, got %r" % (name, v))
                ext[key] = v
        if len(ext) == 2:
            ck.fail(p + ".trigger_topic", "give trigger_service or trigger_topic, not both")
        if ext and c.get("trigger", False) is not False:
            ck.fail(p + ".trigger", "must be false with %s (trigger: true means rig_camera's /%s/capture "
                    "service)" % (list(ext)[0], name))
        cameras[name] = CameraNominal(
            name=name,
            width=ck.integer(c["image_width"], p + ".image_width"),
            height=ck.integer(c["image_height"], p + ".image_height"),
            focal_length_mm=ck.number(c["focal_length_mm"], p + ".focal_length_mm", positive=True),
            pixel_size_um=ck.number(c["pixel_size_um"], p + ".pixel_size_um", positive=True),
            trigger=ck.boolean(c.get("trigger", True), p + ".trigger"),
            T_platform_camera=ck.pose(c["T_platform_camera"], p + ".T_platform_camera"),
            trigger_service=ext.get("trigger_service", ""), trigger_topic=ext.get("trigger_topic", ""))

    b = ck.mapping(data["board"], "board", ("inner_corners", "square_size_m", "placements"))
    cols, rows = ck.vector(b["inner_corners"], "board.inner_corners", 2, "integer")
    if cols < 2 or rows < 2:
        ck.fail("board.inner_corners", "need at least 2 x 2 inner corners, got %r" % (b["inner_corners"],))
    square = ck.number(b["square_size_m"], "board.square_size_m", positive=True)
    boards = []
    if "boards" in data:
        if not isinstance(data["boards"], list) or not data["boards"]:
            ck.fail("boards", "expected a non-empty list of boards ({name, type, ...})")
        for i, bd in enumerate(data["boards"]):
            board = parse_board(ck, bd, "boards[%d]" % i)
            if any(q.name == board.name for q in boards):
                ck.fail("boards[%d].name" % i, "duplicate board name %r" % board.name)
            boards.append(board)
    if not isinstance(b["placements"], list) or not b["placements"]:
        ck.fail("board.placements", "expected a non-empty list of placements")
    centre = np.array([(cols - 1) * square / 2.0, (rows - 1) * square / 2.0, 0.0])
    placements = []
    for i, pl in enumerate(b["placements"]):
        p = "board.placements[%d]" % i
        ck.mapping(pl, p, ("name",), ("distance_m", "pose", "prompt", "board"))
        name = ck.string(pl["name"], p + ".name")
        if not name or "/" in name:
            ck.fail(p + ".name", "must be a non-empty name without '/', got %r" % (name,))
        if any(q.name == name for q in placements):
            ck.fail(p + ".name", "duplicate placement name %r" % name)
        if ("distance_m" in pl) == ("pose" in pl):
            ck.fail(p, "give exactly one of distance_m or pose")
        pboard = None
        if "board" in pl:
            bn = ck.string(pl["board"], p + ".board")
            pboard = next((q for q in boards if q.name == bn), None)
            if pboard is None:
                ck.fail(p + ".board", "no board %r in boards: (%s)" % (bn, ", ".join(q.name for q in boards) or "none"))
            centre = pboard.centre()
        else:
            centre = np.array([(cols - 1) * square / 2.0, (rows - 1) * square / 2.0, 0.0])
        if "distance_m" in pl:
            d = ck.number(pl["distance_m"], p + ".distance_m", positive=True)
            T = np.eye(4)
            T[:3, 3] = np.array([0.0, 0.0, d]) - centre
        else:
            T = ck.pose(pl["pose"], p + ".pose")
        placements.append(Placement(name, T, ck.string(pl.get("prompt", ""), p + ".prompt"), pboard))

    t = ck.mapping(data["turntable"], "turntable", ("soft_limits_deg", "step_deg"), ("encoder_sigma_arcsec",))
    encoder_sigma = 0.0
    if "encoder_sigma_arcsec" in t:
        encoder_sigma = ck.number(t["encoder_sigma_arcsec"], "turntable.encoder_sigma_arcsec")
        if encoder_sigma < 0:
            ck.fail("turntable.encoder_sigma_arcsec", "must be >= 0")
    lim = ck.mapping(t["soft_limits_deg"], "turntable.soft_limits_deg", ("outer", "inner"))
    outer_limits = ck.limits(lim["outer"], "turntable.soft_limits_deg.outer")
    inner_limits = ck.limits(lim["inner"], "turntable.soft_limits_deg.inner")
    step = ck.number(t["step_deg"], "turntable.step_deg", positive=True)

    pl = data.get("planning", {}) or {}
    ck.mapping(pl, "planning", (), ("paper_grid", "margin_px", "coverage_cells", "coverage_select",
                                    "search_range_deg", "corner_sigma_px", "best", "continuous"))
    corner_sigma = None
    if "corner_sigma_px" in pl:
        corner_sigma = ck.number(pl["corner_sigma_px"], "planning.corner_sigma_px", positive=True)
    best = dict(BEST_DEFAULTS)
    if "best" in pl:
        bd = ck.mapping(pl["best"], "planning.best", (), tuple(BEST_DEFAULTS))
        for k, v in bd.items():
            path = "planning.best." + k
            if k == "distances_m":
                if not isinstance(v, list) or not v:
                    ck.fail(path, "expected a non-empty list of distances (m)")
                best[k] = [ck.number(x, path, positive=True) for x in v]
            elif k == "facing":
                if not isinstance(v, list) or any(c not in cameras for c in v):
                    ck.fail(path, "expected a list of the rig's cameras (%s), got %r" % (", ".join(cameras), v))
                best[k] = list(v)
            elif k in ("min_corners", "max_placements"):
                best[k] = ck.integer(v, path)
            elif k in ("settle_s", "exposure_s", "operator_s", "placement_shift_m", "placement_tilt_deg"):
                best[k] = ck.number(v, path)
                if best[k] < 0:
                    ck.fail(path, "must be >= 0")
            else:
                best[k] = ck.number(v, path, positive=True)
    continuous = dict(CONTINUOUS_DEFAULTS)
    if "continuous" in pl:
        cd = ck.mapping(pl["continuous"], "planning.continuous", (), tuple(CONTINUOUS_DEFAULTS))
        for k, v in cd.items():
            path = "planning.continuous." + k
            if k == "lattice":
                continuous[k] = ck.string(v, path)
                if continuous[k] not in ("paper", "coverage"):
                    ck.fail(path, "expected paper or coverage, got %r" % (v,))
            elif k in ("encoder_noise_arcsec", "detect_fps", "moving_window_s"):
                continuous[k] = ck.number(v, path)
                if continuous[k] < 0:
                    ck.fail(path, "must be >= 0")
            else:
                continuous[k] = ck.number(v, path, positive=True)
    if best["partial_step_deg"] < 1e-3:
        ck.fail("planning.best.partial_step_deg", "must be a positive angle")
    paper_grid = ck.vector(pl.get("paper_grid", [4, 4]), "planning.paper_grid", 2, "integer")
    margin = ck.number(pl.get("margin_px", 20.0), "planning.margin_px")
    if margin < 0:
        ck.fail("planning.margin_px", "must be >= 0")
    cells = ck.vector(pl.get("coverage_cells", [8, 6]), "planning.coverage_cells", 2, "integer")
    select = ck.string(pl.get("coverage_select", "all"), "planning.coverage_select")
    if select not in ("all", "greedy"):
        ck.fail("planning.coverage_select", "expected 'all' or 'greedy', got %r" % select)
    search = ck.number(pl.get("search_range_deg", 60.0), "planning.search_range_deg", positive=True)

    return Rig(cameras=cameras, corners_cols=cols, corners_rows=rows, square_size=square,
               placements=placements, outer_limits=outer_limits, inner_limits=inner_limits,
               step=math.radians(step), paper_grid=tuple(paper_grid), margin_px=margin,
               coverage_cells=tuple(cells), coverage_select=select, search_range=math.radians(search),
               source=source, raw=data, boards=boards, corner_sigma_px=corner_sigma, best=best,
               encoder_sigma_arcsec=encoder_sigma, continuous=continuous)


def load_rig(path):
    """Reads and validates a rig YAML file."""
    if not os.path.isfile(path):
        raise ConfigError("%s: no such file" % path)
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except yaml.YAMLError as e:
        raise ConfigError("%s: not valid YAML: %s" % (path, e))
    return parse_rig(data, source=path)
