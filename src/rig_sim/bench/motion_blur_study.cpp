// The blur the corners can afford (issue 32; a study that prints figures, not a test): the core's
// detector (detectBoard: search, cornerSubPix, the edge-model fit with its per-corner sigma) on
// frames of the sim renderer exposed while the turntable turns at a constant angular speed,
// against the true corner positions at the exposure's MIDPOINT, per (speed, exposure):
//   - the RMS error per image coordinate of the corners found (px), and its mean along the motion
//     (u for the outer axis, v for the inner: a blur that shifted the corners would show here);
//   - the RMS of the detector's reported 1-sigma, and the ratio of the two (1 = the sigma
//     describes the error; > 1: the blur costs more than the sigma says);
//   - the blur length at the image centre, f·ω·e (px), and the frames in which the board was found.
// Each cell: the renderer test's poses of every camera (rig_sim/test/corner_check.h, the poses
// being the exposures' midpoints) and --seeds noise seeds; the same seeds in every cell, so the
// cells differ by the motion only. With a rolling shutter (--line-delays, µs per row) the truth of
// a corner is at ITS row's exposure midpoint: row v is exposed over [v·d, v·d + e] after the
// frame's start, so the corner seen at row v is where the board is at v·d + e/2 (found by a fixed
// point: the row of the corner's projection at that time).
//
// --sweep FILE (a make_sim_bag sweep file): instead of the grid, the frames make_sim_bag --sweep
// writes for it (the same timeline, rig_sim/sweep_timeline.h, with its default options and the
// world's exposures and line delays), every --every-th of them, each against the truth of its
// corners at their rows' exposure midpoints; per camera and for the frames exposed at the rows'
// constant speed (|rate| within 1 % of the row's speed) and those exposed while accelerating.
//   rosrun rig_sim motion_blur_study [--world sim_world.yaml] [--seeds N] [--axis outer|inner]
//       [--speeds 0,0.5,1,2,5,10] [--exposures 1,2,5,10] [--line-delays 0,15]
//   rosrun rig_sim motion_blur_study --world W.yaml --sweep FILE [--every N] [--frame-rate HZ]
#include "../test/corner_check.h"
#include "rig_sim/renderer.h"
#include "rig_sim/sweep_timeline.h"

#include <turntable_calibration_core/command_line.h>
#include <turntable_calibration_core/detection.h>

#include <boost/program_options.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>
#include "build_paths.h"

namespace {

constexpr double kDeg = M_PI / 180.0;

std::vector<double> parseList(const std::string& text, const char* option) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw std::runtime_error(std::string("--") + option + ": '" + item + "' is not a number");
    }
  }
  if (out.empty()) throw std::runtime_error(std::string("--") + option + " is empty");
  return out;
}

struct Cell {
  int frames = 0, found = 0, corners = 0, failures = 0;
  double err2 = 0.0, along = 0.0, along2 = 0.0, across2 = 0.0, sigma2 = 0.0, normalised2 = 0.0;
  double subframes = 0.0;
  double err2_frame_mid = 0.0;  // against the truth at the FRAME's midpoint (row 0's), every row alike
};

// The true image position of every corner (row-major, NaN when behind the camera) in a frame
// exposed over `path` with `exposure`: corner k where the board is at the midpoint of the
// exposure of the row it is seen at, v·line_delay + duration/2 (a fixed point in v).
std::vector<Eigen::Vector2d> trueCorners(const rig_sim::SimWorld& world, const rig_sim::CameraSpec& camera,
                                         const rig_sim::JointPath& path, const rig_sim::Exposure& exposure) {
  const double mid = 0.5 * exposure.duration;
  rig_sim::JointAngles a = path(mid);
  std::vector<rig_sim::CornerProjection> at_mid = world.projectCorners(camera, a.outer, a.inner);
  std::vector<Eigen::Vector2d> out(at_mid.size(), Eigen::Vector2d::Constant(NAN));
  for (std::size_t k = 0; k < at_mid.size(); ++k) {
    if (!at_mid[k].in_front) continue;
    Eigen::Vector2d uv = at_mid[k].uv;
    for (int it = 0; it < 4 && exposure.line_delay > 0.0; ++it) {
      const double row = std::clamp(uv.y(), 0.0, camera.intrinsics.height - 1.0);
      a = path(row * exposure.line_delay + mid);
      uv = world.projectCorners(camera, a.outer, a.inner)[k].uv;
    }
    out[k] = uv;
  }
  return out;
}

// Adds the corners detected in `image` against `truth` to the cell; along: the image axis of the
// motion (0: u, 1: v).
void score(const cv::Mat& image, const rig_sim::BoardSpec& board, const std::vector<Eigen::Vector2d>& truth,
           const std::vector<Eigen::Vector2d>& frame_mid_truth, int along_axis, Cell* cell) {
  ++cell->frames;
  const auto det = turntable_calibration::detectBoard(image, board.core());
  if (!det.found) return;
  ++cell->found;
  cell->failures += det.refinement_failures;
  for (std::size_t k = 0; k < det.corners.size(); ++k) {
    const Eigen::Vector2d d = det.corners[k] - truth[det.ids[k]];
    if (!d.allFinite()) continue;
    const double sigma = det.corner_sigmas.empty() ? NAN : det.corner_sigmas[k];
    const double a = along_axis == 0 ? d.x() : d.y(), c = along_axis == 0 ? d.y() : d.x();
    cell->err2 += 0.5 * d.squaredNorm();
    cell->err2_frame_mid += 0.5 * (det.corners[k] - frame_mid_truth[det.ids[k]]).squaredNorm();
    cell->along += a;
    cell->along2 += a * a;
    cell->across2 += c * c;
    cell->sigma2 += sigma * sigma;
    cell->normalised2 += 0.5 * d.squaredNorm() / (sigma * sigma);
    ++cell->corners;
  }
}

void printCell(const char* head, const Cell& cell) {
  const double n = std::max(1, cell.corners);
  const double rms = std::sqrt(cell.err2 / n), rms_sigma = std::sqrt(cell.sigma2 / n);
  char found[32];
  std::snprintf(found, sizeof found, "%d/%d", cell.found, cell.frames);
  std::printf("%s %7s %7d %10.4f %10.4f %10.4f %+11.4f %10.4f %8.2f %9.2f %6.1f %10.4f\n", head, found, cell.corners,
              rms, std::sqrt(cell.along2 / n), std::sqrt(cell.across2 / n), cell.along / n, rms_sigma, rms / rms_sigma,
              std::sqrt(cell.normalised2 / n), cell.subframes / std::max(1, cell.frames),
              std::sqrt(cell.err2_frame_mid / n));
  std::fflush(stdout);
}

// --sweep: the frames of make_sim_bag --sweep FILE, every `every`-th.
int sweepStudy(const rig_sim::SimWorld& world, const std::string& path, int every, double frame_rate) {
  const std::vector<rig_sim::SweepRow> rows = rig_sim::readSweepFile(path, world);
  rig_sim::SweepOptions o;
  o.frame_rate = frame_rate;
  const rig_sim::SweepTimeline tl = rig_sim::planSweep(rows, world, o);
  std::printf("motion blur study of the sweep %s: %zu rows, %zu frames at %.0f Hz (every %d-th rendered), the world's\n"
              "exposures; the corners of core detectBoard against the truth at each corner's row's exposure midpoint\n",
              path.c_str(), rows.size(), tl.frames.size(), frame_rate, every);
  for (const auto& c : world.cameras())
    std::printf("  %s: exposure %.3f ms, rolling shutter %.2f us a row\n", c.name.c_str(), c.image.exposure_s * 1e3,
                c.image.rolling_shutter_line_delay_us);
  std::printf("%-6s %-9s %7s %7s %10s %10s %10s %11s %10s %8s %9s %6s %10s\n", "camera", "motion", "found", "corners",
              "RMS err", "RMS along", "RMS across", "mean along", "RMS sigma", "err/sig", "RMS(e/s)", "subfr", "RMS frmid");
  std::map<std::string, std::unique_ptr<rig_sim::Renderer>> renderers;
  std::map<std::pair<std::string, int>, Cell> cells;  // (camera, 0 constant speed / 1 accelerating)
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < tl.frames.size(); i += every) {
    const rig_sim::SweepFrame& f = tl.frames[i];
    auto& renderer = renderers[f.camera];
    if (!renderer) renderer = std::make_unique<rig_sim::Renderer>(world, f.camera);
    if (world.placementIndex(f.segment) >= 0 && renderer->world().upPlacementNames() != f.segment)
      renderer->setUpPlacements({f.segment});
    renderer->setNoiseSeed(1000 + i);
    const rig_sim::JointPath p = tl.motion.framePath(f.exposure_start);
    const rig_sim::Exposure x = renderer->exposure();
    const cv::Mat image = renderer->renderMono8(p, x);
    const rig_sim::SweepRow& r = rows[f.row];
    double q[2], dq[2];
    tl.motion.state(f.exposure_start + 0.5 * x.span(renderer->camera().intrinsics.height), q, dq);
    const int accelerating = std::abs(std::abs(dq[r.axis]) - r.speed) > 0.01 * r.speed ? 1 : 0;
    Cell& cell = cells[{f.camera, accelerating}];
    cell.subframes += renderer->lastSubframes();
    rig_sim::Exposure global = x;
    global.line_delay = 0.0;
    score(image, renderer->world().board(), trueCorners(renderer->world(), renderer->camera(), p, x),
          trueCorners(renderer->world(), renderer->camera(), p, global), r.axis == 0 ? 0 : 1, &cell);
  }
  for (const auto& [key, cell] : cells) {
    char head[64];
    std::snprintf(head, sizeof head, "%-6s %-9s", key.first.c_str(), key.second ? "accel" : "constant");
    printCell(head, cell);
  }
  std::printf("(%.0f s; px; along/across the swept axis' image motion; err/sig = RMS err / RMS sigma; RMS(e/s) = RMS\n"
              " of each corner's error per coordinate over its own sigma; subfr = sub-frames a frame; RMS frmid = RMS\n"
              " err against the truth at the frame's midpoint for every row, the error a rolling shutter left out of\n"
              " the truth would make)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string world_path = rig_sim::build_paths::installedConfig("sim_world.yaml"), axis = "outer";
  std::string speeds_text = "0,0.5,1,2,5,10", exposures_text = "1,2,5,10", delays_text = "0", sweep;
  int seeds = 4, every = 10;
  double frame_rate = 30.0;
  {
    namespace po = boost::program_options;
    po::options_description opts(
        "usage: motion_blur_study [--world FILE] [--seeds N] [--axis outer|inner] [--speeds LIST] [--exposures LIST]\n\n"
        "Corner error of the core's detector on frames exposed while the turntable turns, against the\n"
        "truth at the exposure's midpoint, per angular speed and exposure time.\n\noptions");
    opts.add_options()("world", po::value<std::string>(&world_path), "sim world file (the installed sim_world.yaml)")(
        "seeds", po::value<int>(&seeds), "noise seeds per pose (4)")(
        "axis", po::value<std::string>(&axis), "the axis that turns: outer (image motion along u) or inner (along v)")(
        "speeds", po::value<std::string>(&speeds_text), "angular speeds, deg/s (0,0.5,1,2,5,10)")(
        "exposures", po::value<std::string>(&exposures_text), "exposure times, ms (1,2,5,10)")(
        "line-delays", po::value<std::string>(&delays_text), "rolling-shutter line delays, us per row (0: global shutter)")(
        "sweep", po::value<std::string>(&sweep), "a make_sim_bag sweep file: study its frames instead of the grid")(
        "every", po::value<int>(&every), "--sweep: render every N-th frame (10)")(
        "frame-rate", po::value<double>(&frame_rate), "--sweep: the cameras' frame rate, Hz (30)")("help,h", "this help");
    turntable_calibration::parseCommandLine("motion_blur_study", opts, argc, argv);
  }
  std::vector<double> speeds, exposures, delays;
  std::optional<rig_sim::SimWorld> loaded;
  try {
    if (axis != "outer" && axis != "inner") throw std::runtime_error("--axis must be outer or inner, got '" + axis + "'");
    if (seeds < 1) throw std::runtime_error("--seeds must be at least 1");
    if (every < 1) throw std::runtime_error("--every must be at least 1");
    speeds = parseList(speeds_text, "speeds");
    exposures = parseList(exposures_text, "exposures");
    delays = parseList(delays_text, "line-delays");
    loaded = rig_sim::SimWorld::loadFile(world_path);
    if (!sweep.empty()) return sweepStudy(*loaded, sweep, every, frame_rate);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "motion_blur_study: %s\n", e.what());
    return 2;
  }
  const rig_sim::SimWorld& world = *loaded;
  const bool outer_axis = axis == "outer";
  double focal = 0.0;
  for (const auto& c : world.cameras()) focal += (outer_axis ? c.intrinsics.fx : c.intrinsics.fy) / world.cameras().size();
  std::printf("motion blur study: %s, %s, the %s axis turning; %zu poses (the renderer test's) x %d noise seeds a cell;\n"
              "the corners of core detectBoard (edge model) against the truth at the exposure's midpoint (a rolling\n"
              "shutter: each corner's row's)\n",
              world_path.c_str(), world.board().describe().c_str(), axis.c_str(), rig_sim::test::testPoses().size(),
              seeds);
  std::printf("%7s %7s %7s %8s %7s %7s %10s %10s %10s %11s %10s %8s %9s %6s %10s\n", "deg/s", "exp ms", "ld us", "blur px",
              "found", "corners", "RMS err", "RMS along", "RMS across", "mean along", "RMS sigma", "err/sig", "RMS(e/s)",
              "subfr", "RMS frmid");
  std::map<std::string, std::unique_ptr<rig_sim::Renderer>> renderers;
  const auto t0 = std::chrono::steady_clock::now();
  for (const double speed_deg : speeds) {
    for (const double exposure_ms : exposures) {
      for (const double delay_us : delays) {
        Cell cell;
        const double w = speed_deg * kDeg, e = exposure_ms * 1e-3;
        rig_sim::Exposure x;
        x.duration = e;
        x.line_delay = delay_us * 1e-6;
        for (const auto& pose : rig_sim::test::testPoses()) {
          auto& renderer = renderers[pose.camera];
          if (!renderer) renderer = std::make_unique<rig_sim::Renderer>(world, pose.camera);
          const rig_sim::CameraSpec& camera = world.camera(pose.camera);
          const double outer = pose.outer_deg * kDeg, inner = pose.inner_deg * kDeg;  // at row 0's midpoint
          const auto path = outer_axis ? rig_sim::constantRatePath(outer - 0.5 * w * e, inner, w, 0.0)
                                       : rig_sim::constantRatePath(outer, inner - 0.5 * w * e, 0.0, w);
          const auto truth = trueCorners(world, camera, path, x);
          rig_sim::Exposure global = x;
          global.line_delay = 0.0;
          const auto frame_mid_truth = trueCorners(world, camera, path, global);
          for (int seed = 0; seed < seeds; ++seed) {
            renderer->setNoiseSeed(1000 + seed);
            const cv::Mat image = renderer->renderMono8(path, x);
            cell.subframes += renderer->lastSubframes();
            score(image, world.board(), truth, frame_mid_truth, outer_axis ? 0 : 1, &cell);
          }
        }
        char head[64];
        std::snprintf(head, sizeof head, "%7.1f %7.1f %7.1f %8.3f", speed_deg, exposure_ms, delay_us, focal * w * e);
        printCell(head, cell);
      }
    }
  }
  std::printf("(%.0f s; px throughout; blur = f·ω·e at the image centre; RMS err per image coordinate, along and\n"
              " across the motion; err/sig = RMS err / RMS sigma; RMS(e/s) = RMS of each corner's error per coordinate\n"
              " over its own sigma; subfr = sub-frames a frame; RMS frmid = RMS err against the truth at the frame's\n"
              " midpoint for every row, the error a rolling shutter left out of the truth would make)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
