"""Unit tests of sweep_planner's grid planning and rig description (ROS-free; no roscore; the
installed package: `source install/setup.bash` first)."""
import copy
import math
import os

import pytest
import turntable_calibration_py as tcp
import yaml

from sweep_planner import planning as P
from sweep_planner.rig import ConfigError, load_rig, parse_rig

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))  # the config files
RIG_YAML = os.path.join(ROOT, "config", "rig_nominal.yaml")


@pytest.fixture(scope="module")
def rig_data():
    with open(RIG_YAML) as f:
        return yaml.safe_load(f)


@pytest.fixture(scope="module")
def rig():
    return load_rig(RIG_YAML)


@pytest.fixture(scope="module")
def paper(rig):
    return P.make_plan(rig, "paper")


@pytest.fixture(scope="module")
def coverage(rig):
    return P.make_plan(rig, "coverage")


def test_centred_pose_puts_board_centre_on_principal_point(rig):
    pl = rig.placements[0]
    for cam in rig.cameras:
        b, a = P.centred_pose(rig, cam, pl)
        T_C_W = tcp.cameraFromBoard(rig.cameras[cam].T_platform_camera, pl.T_base_board, b, a)
        X = T_C_W[:3, :3] @ rig.board_centre() + T_C_W[:3, 3]
        uv, ok = P.core_camera(rig, cam).project(X)
        c = rig.cameras[cam]
        assert ok and X[2] > 0
        assert abs(uv[0] - c.cx) < 1e-3 and abs(uv[1] - c.cy) < 1e-3
    # cam0 looks along +Z at a board on +Z: no rotation needed; cam1 (turned +31° about y) needs a
    # negative outer angle
    assert P.centred_pose(rig, "cam0", pl) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert -35.0 < math.degrees(P.centred_pose(rig, "cam1", pl)[0]) < -20.0


def test_paper_plan_is_4x4_per_camera_at_3_degree_steps(rig, paper):
    poses = paper.poses()
    assert len(poses) == 32
    assert [p.index for p in poses] == list(range(32))
    for cam in ("cam0", "cam1"):
        mine = [p for p in poses if p.camera == cam]
        assert len(mine) == 16
        outers = sorted(set(round(math.degrees(p.outer), 6) for p in mine))
        inners = sorted(set(round(math.degrees(p.inner), 6) for p in mine))
        assert len(outers) == 4 and len(inners) == 4
        assert [b - a for a, b in zip(outers, outers[1:])] == pytest.approx([3.0] * 3)
        assert [b - a for a, b in zip(inners, inners[1:])] == pytest.approx([3.0] * 3)
        # centred on the pose where the camera looks at the board centre
        bc, ac = P.centred_pose(rig, cam, rig.placements[0])
        assert sum(outers) / 4 == pytest.approx(math.degrees(bc), abs=1e-6)
        assert sum(inners) / 4 == pytest.approx(math.degrees(ac), abs=1e-6)
        for p in mine:
            assert P.board_fully_visible(rig, cam, rig.placements[0], p.outer, p.inner)
    assert [s.name for s in paper.segments] == ["board0"]


def test_serpentine_order_moves_one_step_within_rows(rig, paper):
    step = rig.step
    for cam in ("cam0", "cam1"):
        mine = [p for p in paper.poses() if p.camera == cam]
        # each camera's poses are contiguous
        idx = [p.index for p in mine]
        assert idx == list(range(idx[0], idx[0] + 16))
        for a, b in zip(mine, mine[1:]):
            d_outer, d_inner = abs(b.outer - a.outer), abs(b.inner - a.inner)
            # within a row the outer axis steps once; between rows only the inner axis steps once
            assert (d_outer == pytest.approx(step) and d_inner == pytest.approx(0.0, abs=1e-12)) or \
                   (d_outer == pytest.approx(0.0, abs=1e-12) and d_inner == pytest.approx(step))


def test_serpentine_is_shorter_than_raster(rig, coverage):
    for cam in rig.cameras:
        mine = [(p.outer, p.inner) for p in coverage.poses() if p.camera == cam]
        raster = sorted(mine, key=lambda a: (round(a[1], 9), a[0]))
        assert P.path_length(mine, mine[0]) < 0.75 * P.path_length(raster, raster[0])


def test_coverage_plan_within_limits_on_lattice_and_covers_image_corners(rig, coverage, paper):
    poses = coverage.poses()
    pl = rig.placements[0]
    for p in poses:
        assert P.within_limits(rig, p.outer, p.inner)
        assert P.board_fully_visible(rig, p.camera, pl, p.outer, p.inner)
    for cam in rig.cameras:
        mine = [p for p in poses if p.camera == cam]
        bc, ac = P.centred_pose(rig, cam, pl)
        for p in mine:  # on the 3° lattice through the centred pose
            for v, c in ((p.outer, bc), (p.inner, ac)):
                k = (v - c) / rig.step
                assert abs(k - round(k)) < 1e-9
        st = P.coverage_stats(rig, cam, pl, [(p.outer, p.inner) for p in mine])
        assert st["cells_hit"] == st["cells_total"]
        assert st["corner_cells_hit"]
        c = rig.cameras[cam]
        umin, vmin, umax, vmax = st["extent_px"]
        # observed corners reach within 10 % of every image edge
        assert umin < 0.1 * c.width and umax > 0.9 * c.width
        assert vmin < 0.1 * c.height and vmax > 0.9 * c.height
        # much bigger than the paper's grid, which misses the image corners
        assert len(mine) > 4 * 16
        assert not paper.coverage[(pl.name, cam)]["corner_cells_hit"]


def test_coverage_respects_soft_limits(rig_data):
    data = copy.deepcopy(rig_data)
    data["turntable"]["soft_limits_deg"]["outer"] = [6.0, 10.0]
    data["turntable"]["soft_limits_deg"]["inner"] = [-5.0, 5.0]
    rig = parse_rig(data, "limited")
    plan = P.make_plan(rig, "coverage", cameras=["cam0"])
    assert plan.poses()
    for p in plan.poses():
        assert 6.0 - 1e-9 <= math.degrees(p.outer) <= 10.0 + 1e-9
        assert -5.0 - 1e-9 <= math.degrees(p.inner) <= 5.0 + 1e-9
    # cam1 needs about -27° outer (the board leaves its image beyond about -2°): unreachable, refused with a message naming the camera
    with pytest.raises(P.PlanningError, match="cam1"):
        P.make_plan(rig, "paper", cameras=["cam1"])
    with pytest.raises(P.PlanningError, match="cam1"):
        P.make_plan(rig, "coverage")


def test_greedy_coverage_is_small_and_still_covers(rig_data):
    data = copy.deepcopy(rig_data)
    data["planning"]["coverage_select"] = "greedy"
    rig = parse_rig(data, "greedy")
    plan = P.make_plan(rig, "coverage")
    for (seg, cam), st in plan.coverage.items():
        assert st["cells_hit"] == st["cells_total"]
    assert len(plan.poses()) < 60


def test_several_placements_make_segments(rig_data):
    data = copy.deepcopy(rig_data)
    data["board"]["placements"].append({"name": "board1", "distance_m": 1.4, "prompt": "move the board back"})
    rig = parse_rig(data, "two")
    plan = P.make_plan(rig, "paper")
    assert [s.name for s in plan.segments] == ["board0", "board1"]
    assert plan.segments[1].prompt == "move the board back"
    assert len(plan.poses()) == 64
    assert len(set(p.key for p in plan.poses())) == 64
    assert [p.index for p in plan.poses()] == list(range(64))


def test_plan_digest_and_keys_are_stable(rig):
    a, b = P.make_plan(rig, "paper"), P.make_plan(rig, "paper")
    assert a.digest() == b.digest()
    assert [p.key for p in a.poses()] == [p.key for p in b.poses()]
    assert a.digest() != P.make_plan(rig, "coverage").digest()
    text = P.format_plan(a)
    assert "plan paper: 32 poses" in text and "cam1" in text


@pytest.mark.parametrize("mutate, where", [
    (lambda d: d["cameras"]["cam1"].update(pixel_size_um="3"), "cameras.cam1.pixel_size_um"),
    (lambda d: d["cameras"]["cam0"].update(focal_lenght_mm=3.6), "cameras.cam0.focal_lenght_mm"),
    (lambda d: d["board"].update(inner_corners=[9]), "board.inner_corners"),
    (lambda d: d["turntable"]["soft_limits_deg"].update(inner=[10, -10]), "turntable.soft_limits_deg.inner"),
    (lambda d: d["turntable"].update(step_deg=float("nan")), "turntable.step_deg"),
    (lambda d: d["board"]["placements"][0].pop("distance_m"), "board.placements[0]"),
    (lambda d: d.update(extra=1), "extra"),
])
def test_bad_config_names_the_key(rig_data, mutate, where):
    data = copy.deepcopy(rig_data)
    mutate(data)
    with pytest.raises(ConfigError) as e:
        parse_rig(data, "rig.yaml")
    assert "rig.yaml: " + where in str(e.value)


def test_missing_or_empty_file(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_rig(str(tmp_path / "nope.yaml"))
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="empty"):
        load_rig(str(empty))
