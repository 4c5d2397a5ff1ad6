"""Reading a calibration result folder (what turntable_calibration_io writes, C++).

    calibration.yaml    the contract (per camera image size, camera_matrix, plumb_bob
                        distortion_coefficients, T_platform_camera camera -> platform) + extensions
    observations.yaml   detections paired with the turntable angles (optional for the report)
    residuals.yaml      per image and per corner residuals (optional for the report)
    verification.yaml   a re-verification against a calibration.yaml (optional; read_verification)

Everything is plain numpy; no ROS. Errors are ResultFolderError with the file and key named.
"""
import os

import numpy as np
import yaml


class ResultFolderError(Exception):
    """A result file is missing or malformed; the message names the file and the key."""


# libyaml's parser where PyYAML has it (Debian's python3-yaml does): the pure-Python loader reads
# the result files of a large sweep (observations.yaml and residuals.yaml of 2000 images: 3.5 and
# 6.6 MB) in about a minute and with ~100 times their size in memory.
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _load_until(f, stop_key):
    """The top-level mapping of a YAML document up to (without) the key `stop_key`: what follows
    it is not read (the Python composer, node by node: libyaml's cannot stop part way)."""
    loader = yaml.SafeLoader(f)
    try:
        for event in (yaml.StreamStartEvent, yaml.DocumentStartEvent, yaml.MappingStartEvent):
            if not loader.check_event(event):
                return None  # not a mapping at the top level
            loader.get_event()
        out = {}
        while not loader.check_event(yaml.MappingEndEvent):
            key = loader.construct_object(loader.compose_node(None, None), deep=True)
            if key == stop_key:
                break
            out[key] = loader.construct_object(loader.compose_node(None, None), deep=True)
        return out
    finally:
        loader.dispose()


def _load(path, required=True, stop_at=None):
    """A YAML file's top-level mapping; with stop_at, only its keys before that one."""
    if not os.path.exists(path):
        if required:
            raise ResultFolderError("%s: no such file (is this a calibration result folder?)" % path)
        return None
    try:
        with open(path) as f:
            data = yaml.load(f, Loader=_Loader) if stop_at is None else _load_until(f, stop_at)
    except yaml.YAMLError as e:
        raise ResultFolderError("%s: not valid YAML: %s" % (path, e))
    if not isinstance(data, dict):
        raise ResultFolderError("%s: expected a mapping at the top level" % path)
    return data


def _key(d, key, where):
    if not isinstance(d, dict) or key not in d:
        raise ResultFolderError("%s: missing key '%s'" % (where, key))
    return d[key]


def _matrix(value, n, m, where):
    a = np.asarray(value, dtype=float)
    if a.size != n * m:
        raise ResultFolderError("%s: expected %d numbers, got %d" % (where, n * m, a.size))
    return a.reshape(n, m)


class Estimate:
    """One estimated parameter: value (None if unobservable), 1-sigma (None if unknown), unit."""

    def __init__(self, name, d, where):
        if not isinstance(d, dict) or "value" not in d:
            raise ResultFolderError("%s: expected {value, sigma, ...}" % where)
        self.name = name
        self.observable = d["value"] != "unobservable"
        self.value = float(d["value"]) if self.observable else None
        self.sigma = float(d["sigma"]) if d.get("sigma") is not None else None
        self.fixed = bool(d.get("fixed", False))
        self.unit = str(d.get("unit", ""))


def _estimates(d, where):
    if d is None:
        return []
    if not isinstance(d, dict):
        raise ResultFolderError("%s: expected a mapping of parameters" % where)
    return [Estimate(k, v, "%s.%s" % (where, k)) for k, v in d.items()]


# The lens models of calibration.yaml's distortion_model (ROS camera_info's names) and their
# number of distortion_coefficients (the core's camera_model.h).
DISTORTION_COEFFICIENTS = {"plumb_bob": 5, "rational_polynomial": 8, "equidistant": 4}


class Camera:
    def __init__(self, name, d, where):
        self.name = name
        self.width = int(_key(d, "image_width", where))
        self.height = int(_key(d, "image_height", where))
        self.K = _matrix(_key(d, "camera_matrix", where), 3, 3, where + ".camera_matrix")
        self.distortion_model = str(_key(d, "distortion_model", where))
        self.dist = np.asarray(_key(d, "distortion_coefficients", where), dtype=float)
        n = DISTORTION_COEFFICIENTS.get(self.distortion_model)
        if n is None:
            raise ResultFolderError("%s.distortion_model: expected one of %s, got '%s'"
                                    % (where, ", ".join(DISTORTION_COEFFICIENTS), self.distortion_model))
        if self.dist.size != n:
            raise ResultFolderError("%s.distortion_coefficients: %s takes %d, got %d"
                                    % (where, self.distortion_model, n, self.dist.size))
        self.T_platform_camera = _matrix(_key(d, "T_platform_camera", where), 4, 4, where + ".T_platform_camera")
        self.model = str(d.get("model", self.distortion_model))
        # The 1-sigma projection grid (calibration.yaml's projection_uncertainty), or None.
        self.projection_uncertainty = d.get("projection_uncertainty")
        self.image_topic = str(d.get("image_topic", "/%s/image_raw" % name))
        self.rms_px = float(d.get("rms_px", float("nan")))
        self.num_images = int(d.get("num_images", 0))
        self.num_corners = int(d.get("num_corners", 0))
        # The camera's time where the calibration modelled it (absent: 0, not estimated): its clock
        # offset (s, camera clock minus turntable clock) and rolling-shutter line delay (us per
        # image row), their 1-sigma when estimated (None otherwise), whether each was estimated.
        self.time_offset_s = float(d.get("time_offset_s", 0.0))
        sigma = d.get("time_offset_sigma_s")
        self.time_offset_sigma_s = float(sigma) if sigma is not None else None
        self.time_offset_estimated = bool(d.get("time_offset_estimated", False))
        self.rolling_shutter_line_delay_us = float(d.get("rolling_shutter_line_delay_us", 0.0))
        sigma = d.get("rolling_shutter_line_delay_sigma_us")
        self.rolling_shutter_line_delay_sigma_us = float(sigma) if sigma is not None else None
        self.rolling_shutter_line_delay_estimated = bool(d.get("rolling_shutter_line_delay_estimated", False))
        self.intrinsics = _estimates(d.get("intrinsics"), where + ".intrinsics")
        self.pose_parameters = _estimates(d.get("T_platform_camera_parameters"),
                                          where + ".T_platform_camera_parameters")

    @property
    def fx(self):
        return self.K[0, 0]

    @property
    def fy(self):
        return self.K[1, 1]

    @property
    def cx(self):
        return self.K[0, 2]

    @property
    def cy(self):
        return self.K[1, 2]


class Board:
    def __init__(self, d, where):
        self.name = str(_key(d, "name", where))
        cols_rows = _key(d, "inner_corners", where)
        self.cols, self.rows = int(cols_rows[0]), int(cols_rows[1])
        self.square_size = float(_key(d, "square_size", where))
        # checkerboard (no type key), charuco or aprilgrid (the core's board_yaml.h keys)
        self.type = str(d.get("type", "checkerboard"))
        self.tag_spacing = float(d.get("tag_spacing", 0.0))
        self.marker_size = float(d.get("marker_size", 0.0))
        self.dictionary = str(d.get("dictionary", ""))
        self.T_base_board = _matrix(_key(d, "T_base_board", where), 4, 4, where + ".T_base_board")
        self.camera = d.get("camera")
        self.num_images = int(d.get("num_images", 0))

    def describe(self):
        """The board in words, as printed (for reports)."""
        if self.type == "charuco":
            return ("ChArUco, %d x %d squares of %.1f mm, %s markers of %.1f mm (%d x %d corners with ids)"
                    % (self.cols + 1, self.rows + 1, 1e3 * self.square_size, self.dictionary or "?",
                       1e3 * self.marker_size, self.cols, self.rows))
        if self.type == "aprilgrid":
            return ("AprilGrid, %d x %d tag36h11 tags of %.1f mm, spacing %g (%d x %d corners with ids)"
                    % (self.cols // 2, self.rows // 2, 1e3 * self.square_size, self.tag_spacing, self.cols, self.rows))
        return "%d x %d inner corners, %.1f mm squares" % (self.cols, self.rows, 1e3 * self.square_size)

    def grid_lines(self):
        """The printed square grid's lines as [(start, end)] in board coordinates (checkerboard and
        ChArUco; an AprilGrid has no square grid: none)."""
        s = self.square_size
        if self.type == "aprilgrid":
            return []
        x0, y0, x1, y1 = self.outline()[0, 0], self.outline()[0, 1], self.outline()[2, 0], self.outline()[2, 1]
        nx, ny = int(round((x1 - x0) / s)), int(round((y1 - y0) / s))
        return ([([x0 + i * s, y0, 0.0], [x0 + i * s, y1, 0.0]) for i in range(nx + 1)]
                + [([x0, y0 + j * s, 0.0], [x1, y0 + j * s, 0.0]) for j in range(ny + 1)])

    def outline(self):
        """The board's printed outline (checkerboard: one square beyond the inner corners) in board coordinates, 5x3 closed."""
        s = self.square_size
        x0, y0, x1, y1 = -s, -s, self.cols * s, self.rows * s
        if self.type == "charuco":  # squares from the outer top-left corner (OpenCV's frame)
            x0, y0, x1, y1 = 0.0, 0.0, (self.cols + 1) * s, (self.rows + 1) * s
        elif self.type == "aprilgrid":  # Kalibr's frame turned 180 deg about x (board.h)
            gap, pitch = self.tag_spacing * s, (1.0 + self.tag_spacing) * s
            x0, x1 = -gap, self.cols // 2 * pitch
            y0, y1 = -(self.rows // 2) * pitch, gap
        return np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0], [x0, y0, 0]], dtype=float)


class Relative:
    def __init__(self, d, where):
        self.source = str(_key(d, "from", where))
        self.target = str(_key(d, "to", where))
        self.T = _matrix(_key(d, "T_from_to", where), 4, 4, where + ".T_from_to")
        self.rotation_sigma = np.asarray(d.get("rotation_sigma_rad", [np.nan] * 3), dtype=float)
        self.translation_sigma = np.asarray(d.get("translation_sigma_m", [np.nan] * 3), dtype=float)


class FitCheck:
    """The goodness-of-fit check of a solve (the core's fit_check.h), as calibration.yaml,
    calibration_failed.yaml and verification.yaml carry it under `fit_check`: passed, advice (the
    one thing to do), left_out (image ids), cameras {name: {passed, summary, causes, advice, the
    figures}}. None of a file written before the check existed."""

    def __init__(self, d, where):
        if not isinstance(d, dict):
            raise ResultFolderError("%s: fit_check: expected a mapping" % where)
        self.passed = bool(_key(d, "passed", where + ": fit_check"))
        self.advice = str(d.get("advice") or "")
        self.left_out = [str(x) for x in d.get("left_out") or []]
        cams = d.get("cameras") or {}
        if not isinstance(cams, dict):
            raise ResultFolderError("%s: fit_check.cameras: expected a mapping" % where)
        self.cameras = {str(k): dict(v or {}) for k, v in cams.items()}

    def failed(self):
        """The cameras that failed, those whose own fit fails first: [(name, figures)]."""
        bad = [(n, c) for n, c in self.cameras.items() if not c.get("passed", True)]
        return sorted(bad, key=lambda nc: bool(nc[1].get("collateral_of")))

    def repeated(self):
        """The cameras whose images repeat each other's errors (test 5): [(name, images, inflation)],
        inflation > 1 (the images are worth images / inflation independent ones)."""
        out = []
        for n, c in self.cameras.items():
            f = float(c.get("variance_inflation", 1.0) or 1.0)
            if f > 1.0:
                out.append((n, int(c.get("num_images", 0) or 0), f))
        return out

    def sentence(self):
        """The first failing camera in words: its summary and first cause."""
        bad = self.failed()
        if not bad:
            return ""
        name, c = bad[0]
        causes = [str(x) for x in c.get("causes") or []]
        s = str(c.get("summary") or name)
        return s + ("; " + causes[0] if causes else "")


def fit_check_of(d, where):
    """FitCheck of a file's top-level mapping, or None."""
    f = d.get("fit_check") if isinstance(d, dict) else None
    return FitCheck(f, where) if f is not None else None


class CalibrationFailed(ResultFolderError):
    """The folder holds calibration_failed.yaml instead of calibration.yaml."""

    def __init__(self, path, errors, warnings, fit_check=None):
        super().__init__("%s: the calibration failed, no calibration.yaml was written:\n  - %s"
                         % (path, "\n  - ".join(errors)))
        self.path, self.errors, self.warnings = path, errors, warnings
        self.fit_check = fit_check


class ObservedCamera:
    """A camera known only from observations.yaml (its image size), for a failed calibration."""

    def __init__(self, d, where):
        self.name = str(_key(d, "name", where))
        self.width = int(_key(d, "image_width", where))
        self.height = int(_key(d, "image_height", where))


class FailedFolder:
    """What a failed calibration leaves: the reasons and the observations (no estimates)."""

    def __init__(self, directory, failure):
        self.directory = os.path.abspath(directory)
        self.failure = failure
        self.errors, self.warnings = failure.errors, failure.warnings
        self.fit_check = failure.fit_check
        path = os.path.join(self.directory, "observations.yaml")
        o = load_observations(path, required=False) or {}
        self.cameras = [ObservedCamera(c, "%s: cameras[%d]" % (path, i)) for i, c in enumerate(o.get("cameras") or [])]
        self.images, self.corners, self.boards, self.turntable = [], np.zeros((0, 7)), [], []
        self.observations = o.get("observations") or []
        self.rejected = list(o.get("rejected") or [])

    def camera_corners(self, name):
        return self.corners


def _model_covariance(m, where):
    """calibration.yaml's model_covariance {parameters, matrix (row-major)} -> (names, n x n array);
    ([], 0 x 0) when absent."""
    if m is None:
        return [], np.zeros((0, 0))
    if not isinstance(m, dict):
        raise ResultFolderError("%s: expected a mapping with parameters and matrix" % where)
    names = _key(m, "parameters", where)
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ResultFolderError("%s.parameters: expected a list of parameter names" % where)
    try:
        v = np.asarray(_key(m, "matrix", where), dtype=float)
    except (TypeError, ValueError):
        raise ResultFolderError("%s.matrix: expected numbers" % where)
    n = len(names)
    if v.ndim != 1 or v.size != n * n:
        raise ResultFolderError("%s.matrix: expected %d numbers (%d x %d, row-major), got %d"
                                % (where, n * n, n, n, v.size))
    if not np.all(np.isfinite(v)):
        raise ResultFolderError("%s.matrix: NaN/inf entries" % where)
    return [str(x) for x in names], v.reshape(n, n)


class CalibrationFile:
    """One calibration.yaml: every camera read (a camera that cannot be used is an error naming the
    file, the camera and the key, never dropped), boards, camera_to_camera, turntable, statistics."""

    def __init__(self, path):
        self.calibration_path = path
        c = _load(path)
        where = path
        self.raw = c
        self.turntable_frame = str(c.get("turntable_frame", "turntable_platform"))
        self.method = str(c.get("method", ""))
        cams = _key(c, "cameras", where)
        if not isinstance(cams, dict) or not cams:
            raise ResultFolderError("%s: cameras: expected a non-empty mapping" % where)
        self.cameras = [Camera(n, d, "%s: cameras.%s" % (where, n)) for n, d in cams.items()]
        self.boards = [Board(b, "%s: boards[%d]" % (where, i)) for i, b in enumerate(c.get("boards") or [])]
        self.relative = [Relative(r, "%s: camera_to_camera[%d]" % (where, i))
                         for i, r in enumerate(c.get("camera_to_camera") or [])]
        self.turntable = _estimates(c.get("turntable"), where + ": turntable")
        self.rms_px = float(c.get("rms_px", float("nan")))
        self.sigma0_px = float(c.get("sigma0_px", float("nan")))
        # The joint covariance of the camera and turntable parameters (absent in older files).
        self.covariance_parameters, self.covariance = _model_covariance(c.get("model_covariance"),
                                                                        where + ": model_covariance")
        self.rank = c.get("rank")
        self.num_parameters = c.get("num_parameters")
        self.num_residuals = c.get("num_residuals")
        self.num_outliers = int(c.get("num_outliers", 0) or 0)
        self.num_observations = c.get("num_observations")
        self.warnings = [str(w) for w in (c.get("warnings") or [])]
        self.fit_check = fit_check_of(c, where)
        self.model_choices = dict(c.get("model_choices") or {})
        self.created = str(c.get("created", ""))

    def camera(self, name):
        for c in self.cameras:
            if c.name == name:
                return c
        raise KeyError(name)

    def turntable_value(self, name, default=0.0):
        for e in self.turntable:
            if e.name == name and e.observable:
                return e.value
        return default


def load_calibration(path):
    """A calibration.yaml (a file, or the result folder holding it) -> CalibrationFile."""
    if os.path.isdir(path):
        path = os.path.join(path, "calibration.yaml")
    return CalibrationFile(path)


def _pair(ob, key, where):
    """An optional [outer, inner] of an observation: two finite numbers, (0.0, 0.0) when absent."""
    v = ob.get(key)
    if v is None:
        return (0.0, 0.0)
    try:
        a = [float(x) for x in v]
    except (TypeError, ValueError):
        a = []
    if len(a) != 2 or not all(np.isfinite(a)):
        raise ResultFolderError("%s: %s: expected [outer, inner], two finite numbers" % (where, key))
    return (a[0], a[1])


def parse_observations(o, path):
    """The observations of an observations.yaml mapping: dicts with numpy ids and corners (N x 2)."""
    out = []
    for i, ob in enumerate(o.get("observations") or []):
        where = "%s: observations[%d]" % (path, i)
        ids = np.asarray(_key(ob, "ids", where), dtype=int)
        corners = np.asarray(_key(ob, "corners", where), dtype=float)
        if corners.size != 2 * ids.size:
            raise ResultFolderError("%s: corners and ids differ in length" % where)
        sigmas = np.asarray(ob.get("sigmas") or [], dtype=float)
        if sigmas.size and sigmas.size != ids.size:
            raise ResultFolderError("%s: sigmas and ids differ in length" % where)
        # The paired angles' 1-sigma (rad) and their angular velocities (rad/s, images paired at
        # speed): absent in older files and for exact angles / a standstill, then 0.
        angle_sigmas = _pair(ob, "angle_sigmas", where)
        angle_rates = _pair(ob, "angle_rates", where)
        out.append({
            "image": str(_key(ob, "image", where)), "camera": str(_key(ob, "camera", where)),
            "placement": str(ob.get("placement", "")), "stamp": float(ob.get("stamp", 0.0)),
            "outer": float(_key(ob, "outer", where)), "inner": float(_key(ob, "inner", where)),
            "outer_sigma": angle_sigmas[0], "inner_sigma": angle_sigmas[1],
            "angle_group": int(ob.get("angle_group", -1)),
            "outer_rate": angle_rates[0], "inner_rate": angle_rates[1],
            "ids": ids, "corners": corners.reshape(-1, 2), "sigmas": sigmas})
    return out


def load_observations(path, required=True):
    """observations.yaml -> its mapping, with "observations" parsed (parse_observations) and the
    raw list kept as "raw_observations"; None when absent and not required."""
    o = _load(path, required=required)
    if o is None:
        return None
    if o.get("format", 1) != 1:
        raise ResultFolderError("%s: format: expected 1, got %r" % (path, o.get("format")))
    for k in ("cameras", "placements"):
        if not isinstance(o.get(k) or [], list):
            raise ResultFolderError("%s: %s: expected a list" % (path, k))
    o["raw_observations"] = list(o.get("observations") or [])
    o["observations"] = parse_observations(o, path)
    return o


class CameraTiming:
    """A sim camera's timing (issue 32), the truth file's camera_timing.<camera>: clock_offset_s
    (camera clock minus turntable clock: its stamps = true exposure start + this),
    rolling_shutter_line_delay_us (row r starts its exposure r x this after row 0; 0 = global
    shutter) and exposure_s (each row's; 0 = an instant). All 0 for a truth file without it."""

    KEYS = ("clock_offset_s", "rolling_shutter_line_delay_us", "exposure_s")

    def __init__(self, name, d, where):
        if not isinstance(d, dict):
            raise ResultFolderError("%s: expected a mapping" % where)
        self.name = name
        for k in self.KEYS:
            v = d.get(k, 0.0)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not np.isfinite(v):
                raise ResultFolderError("%s.%s: expected a finite number, got %r" % (where, k, v))
            setattr(self, k, float(v))

    @property
    def line_delay_s(self):
        return self.rolling_shutter_line_delay_us * 1e-6


class Truth:
    """The sim truth written by `make_sim_bag --truth FILE`: cameras (the contract keys of
    calibration.yaml, read by Camera), turntable, board, placements, injected (raw mappings),
    camera_timing ({camera: CameraTiming}, every camera, all 0 when the file has none)."""

    def __init__(self, path):
        t = _load(path)
        cams = _key(t, "cameras", path)
        if not isinstance(cams, dict) or not cams:
            raise ResultFolderError("%s: cameras: expected a non-empty mapping" % path)
        d = {n: dict(c, distortion_model=c.get("distortion_model", "plumb_bob")) for n, c in cams.items()}
        self.cameras = [Camera(n, c, "%s: cameras.%s" % (path, n)) for n, c in d.items()]
        self.turntable = t.get("turntable", {}) or {}
        self.board = t.get("board", {}) or {}
        self.placements = list(t.get("placements") or [])
        self.injected = list(t.get("injected") or [])  # make_sim_bag's faults (issue 29), [] when clean
        timing = t.get("camera_timing") or {}
        if not isinstance(timing, dict):
            raise ResultFolderError("%s: camera_timing: expected a mapping of cameras" % path)
        unknown = sorted(set(timing) - set(cams))
        if unknown:
            raise ResultFolderError("%s: camera_timing: %s not among the cameras (%s)" % (
                path, ", ".join(map(str, unknown)), ", ".join(cams)))
        self.camera_timing = {n: CameraTiming(n, timing.get(n, {}), "%s: camera_timing.%s" % (path, n)) for n in cams}
        self.raw = t


def load_truth(path):
    return Truth(path)


VERDICTS = ("unchanged", "changed", "no_verdict")
_VERIFIED_KEYS = ("statistic", "threshold", "rotation_change_arcsec", "rotation_change_sigma_arcsec",
                  "translation_change_mm", "translation_change_sigma_mm")


class VerifiedCamera:
    """One camera of verification.yaml: verdict, statistic, threshold, the pose change with its
    1-sigma (arcsec, mm), the minimum detectable change, the intrinsics change when estimated."""

    def __init__(self, name, d, where):
        if not isinstance(d, dict):
            raise ResultFolderError("%s: expected a mapping" % where)
        self.name = name
        self.verdict = _key(d, "verdict", where)
        if self.verdict not in VERDICTS:
            raise ResultFolderError("%s.verdict: expected one of %s, got %r" % (where, ", ".join(VERDICTS),
                                                                                 self.verdict))
        for k in _VERIFIED_KEYS:
            if self.verdict == "no_verdict":
                setattr(self, k, None)
                continue
            v = _key(d, k, where)
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ResultFolderError("%s.%s: expected a number, got %r" % (where, k, v))
            setattr(self, k, float(v))
        self.dof = int(d.get("dof", 6))
        self.p_value = d.get("p_value")
        pc = d.get("pose_change") or {}
        ps = d.get("pose_change_sigma") or {}
        self.rotation_arcsec = np.array(pc.get("rotation_arcsec", [np.nan] * 3), dtype=float)
        self.translation_mm = np.array(pc.get("translation_mm", [np.nan] * 3), dtype=float)
        self.rotation_sigma_arcsec = np.array(ps.get("rotation_arcsec", [np.nan] * 3), dtype=float)
        self.translation_sigma_mm = np.array(ps.get("translation_mm", [np.nan] * 3), dtype=float)
        self.mdc_rotation_arcsec = d.get("mdc_rotation_arcsec")
        self.mdc_translation_mm = d.get("mdc_translation_mm")
        self.intrinsics_change = dict(d.get("intrinsics_change") or {})
        self.num_images = int(d.get("num_images", 0))
        self.num_corners = int(d.get("num_corners", 0))
        self.rms_px = float(d.get("rms_px", 0.0))
        self.note = str(d.get("note", ""))

    @property
    def changed(self):
        return self.verdict == "changed"


class Verification:
    """verification.yaml (written by turntable_calibration_io's writeVerificationFile)."""

    def __init__(self, path):
        v = _load(path)
        self.path = path
        self.calibration = _key(v, "calibration", path)
        cams = _key(v, "cameras", path)
        if not isinstance(cams, dict) or not cams:
            raise ResultFolderError("%s: cameras: expected a non-empty mapping" % path)
        self.cameras = [VerifiedCamera(n, c, "%s: cameras.%s" % (path, n)) for n, c in cams.items()]
        self.false_alarm_rate = float(v.get("false_alarm_rate", 0.01))
        self.detection_probability = float(v.get("detection_probability", 0.95))
        self.sigma_used_px = float(v.get("sigma_used_px", 0.0))
        self.warnings = [str(w) for w in v.get("warnings") or []]
        self.fit_check = fit_check_of(v, path)
        self.created = v.get("created", "")
        self.raw = v

    def camera(self, name):
        for c in self.cameras:
            if c.name == name:
                return c
        raise ResultFolderError("%s: no camera '%s'" % (self.path, name))

    @property
    def any_changed(self):
        return any(c.changed for c in self.cameras)


def read_verification(path):
    """verification.yaml, or a folder holding one."""
    if os.path.isdir(path):
        path = os.path.join(path, "verification.yaml")
    return Verification(path)


class ResultFolder:
    """All of a result folder that the report and the exports use."""

    def __init__(self, directory, residual_corners=True):
        """residual_corners=False: residuals.yaml's per-image part only (corners stays empty): what
        the verdict needs, without reading the per-corner rows of a large sweep."""
        self.directory = os.path.abspath(directory)
        self.residual_corners = residual_corners
        self.calibration_path = os.path.join(self.directory, "calibration.yaml")
        failed = os.path.join(self.directory, "calibration_failed.yaml")
        if not os.path.exists(self.calibration_path) and os.path.exists(failed):
            f = _load(failed)
            raise CalibrationFailed(failed, [str(e) for e in f.get("errors") or []],
                                    [str(w) for w in f.get("warnings") or []], fit_check_of(f, failed))
        self._calibration = CalibrationFile(self.calibration_path)
        for k in ("raw", "turntable_frame", "method", "cameras", "boards", "relative", "turntable", "rms_px",
                  "sigma0_px", "rank", "num_parameters", "num_residuals", "num_outliers", "num_observations",
                  "warnings", "created", "covariance_parameters", "covariance", "fit_check", "model_choices"):
            setattr(self, k, getattr(self._calibration, k))
        self._load_observations()
        self._load_residuals()

    def camera(self, name):
        return self._calibration.camera(name)

    def turntable_value(self, name, default=0.0):
        return self._calibration.turntable_value(name, default)

    # -- observations.yaml: list of dicts with numpy corners (N x 2) and ids
    def _load_observations(self):
        o = load_observations(os.path.join(self.directory, "observations.yaml"), required=False)
        self.observations = o["observations"] if o is not None else []

    # -- residuals.yaml: images (list of dicts), corners (N x 7 array)
    def _load_residuals(self):
        path = os.path.join(self.directory, "residuals.yaml")
        r = _load(path, required=False, stop_at=None if self.residual_corners else "corners")
        self.images = []
        self.corners = np.zeros((0, 7))
        self.corner_camera = np.zeros(0, dtype=object)
        if r is None:
            return
        self.images = [dict(im) for im in (r.get("images") or [])]
        for i, im in enumerate(self.images):
            for k in ("image", "camera", "rms_px"):
                _key(im, k, "%s: images[%d]" % (path, i))
        rows = r.get("corners") or []
        if rows:
            a = np.asarray(rows, dtype=float)
            if a.ndim != 2 or a.shape[1] != 7:
                raise ResultFolderError("%s: corners: expected rows [obs, id, u, v, du, dv, outlier]" % path)
            self.corners = a
        # Camera of each corner: through its observation's index (residuals refer to observations.yaml).
        cam = np.empty(len(self.corners), dtype=object)
        if self.observations:
            obs_cam = [o["camera"] for o in self.observations]
            for j, k in enumerate(self.corners[:, 0].astype(int)):
                if not 0 <= k < len(obs_cam):
                    raise ResultFolderError("%s: corners[%d] refers to observation %d of %d"
                                            % (path, j, k, len(obs_cam)))
                cam[j] = obs_cam[k]
        elif len(self.cameras) == 1:
            cam[:] = self.cameras[0].name
        self.corner_camera = cam

    def camera_corners(self, name):
        """Residual rows [obs, id, u, v, du, dv, outlier] of one camera."""
        if len(self.corners) == 0:
            return self.corners
        return self.corners[self.corner_camera == name]

    def camera_images(self, name):
        return [im for im in self.images if im["camera"] == name]
