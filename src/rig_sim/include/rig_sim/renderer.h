// Renders what a true sim camera sees at a true turntable pose (DESIGN.md §3, issue 3).
//
// The scene is the boards (any type of board.h, the markers drawn exactly) of the sim world that are up (SimWorld::upPlacements()) (black and white squares, white margin) on a grey
// background. Light goes through the TRUE lens (pinhole + plumb_bob distortion) of the camera at
// its TRUE pose T_B_C(outer, inner) = T_B_P(outer, inner) · T_P_C.
//
// Method (exact on the board; sampled only across a board's outline):
//   - once per camera: the undistorted ray of every pixel CORNER (u ± 0.5, v ± 0.5), by the
//     core's CameraIntrinsics::unproject(); the vignetting gain map;
//   - per frame: every pixel-corner ray is intersected with the board plane and labelled with the
//     board region (background, margin, or square (i, j)) it hits. A pixel whose four corners hit
//     the same region lies wholly inside it (regions are convex), so it takes that region's value;
//     a pixel that straddles an edge of the board's print takes its exact area coverage: the
//     quadrilateral its corners span on the board (the board coordinates over a pixel are
//     bilinear in its corners') is intersected with each square it touches. Only pixels across
//     the board's outline (background, or another board in front) are supersampled S x S.
//     (Sampled coverage is quantised: with 9 samples per 1/3-px bin it moved every corner by a
//     fixed 0.003 px, the same in every noise seed of a pose.)
//   - with blur: the same at 1/3 px (kBlurSubpixels bins per pixel side, each edge bin sampled by
//     a shifted rank-1 lattice), blurred there by the Gaussian, then averaged over each pixel:
//     the blur acts on the light before the pixel's area integration, as in a camera;
//   - then the sensor: vignetting, levels, Gaussian noise, 8-bit rounding.
// Pixel centres are at integer coordinates (OpenCV's convention), as in the core's project().
//
// An exposure over the turntable's motion (issue 32; Exposure, a JointPath of the true angles):
// the light is integrated over each row's exposure time by sub-frames, each rendered as above at
// its instant (the optical blur is linear, so it commutes with the time integral; the sensor acts
// once, on the integrated light). Global shutter: the mean of n sub-frames at the midpoints of n
// equal parts of the exposure. Rolling shutter (row r exposed over [r·line_delay, r·line_delay +
// duration]): sub-frames on a uniform grid over the whole frame's span, each row the integral over
// its exposure of their piecewise-linear interpolation in time (with duration 0: the
// interpolation at the row's instant). n is chosen so that no board point in the image moves more
// than Exposure::max_step_px between sub-frames (default a third of the optical blur's sigma σ):
// the midpoint rule's error on a moving edge blurred by σ is at most step²/24 times the edge
// profile's largest curvature, 0.242/σ², i.e. 0.01·(step/σ)² of the black-white step (0.1 % at
// σ/3, 0.2 DN), and symmetric about the exposure's midpoint (it narrows the blur by a variance of
// step²/12, it shifts no edge). An instantaneous exposure (duration 0, line delay 0) is the frame
// of renderMono8(outer, inner) bit for bit, and so is an exposure of a turntable at rest (or
// moving less than kStillTravelPx over the frame: the frame at its span's midpoint).
#pragma once

#include "rig_sim/joint_path.h"
#include "rig_sim/sim_world.h"

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace rig_sim {

/// How a frame integrates the light over time. Row r (0 = the top row) is exposed over
/// [r·line_delay, r·line_delay + duration] after the frame's start (s = 0 of its JointPath): a
/// frame stamped at its start has its global-shutter midpoint at stamp + duration / 2 and row r's
/// at stamp + r·line_delay + duration / 2.
struct Exposure {
  double duration = 0.0;    // s, each row's exposure; 0 = an instant
  double line_delay = 0.0;  // s between the exposure starts of successive rows; 0 = global shutter
  // The most any board point in the image moves between two sub-frames (px); 0 = automatic:
  // a third of the optical blur's sigma, at least 0.1 px (without blur only the pixel's own area
  // smooths the sub-frames' steps).
  double max_step_px = 0.0;

  /// From the frame's start to the end of its last row's exposure (s).
  double span(int rows) const { return duration + line_delay * (rows - 1); }
  bool instantaneous() const { return !(duration > 0.0) && !(line_delay > 0.0); }
};

/// Not thread-safe (per-frame scratch and the noise generator): use one Renderer per thread.
class Renderer {
 public:
  /// Precomputes the rays of the named camera (throws UnknownCameraError). Takes about a second
  /// for 1920x1080.
  Renderer(const SimWorld& world, const std::string& camera_name);

  const CameraSpec& camera() const { return camera_; }
  const SimWorld& world() const { return world_; }

  /// The ideal irradiance in [0, 1] (0 black square, 1 white), area-averaged per pixel, no blur,
  /// vignetting or noise. CV_32FC1, height x width.
  cv::Mat renderIrradiance(double outer, double inner) const;

  /// One 8-bit mono frame (CV_8UC1) at the true joint angles (rad), with the full sensor model.
  /// Each call draws fresh noise from the renderer's generator.
  cv::Mat renderMono8(double outer, double inner);
  /// The same frame as BGR (CV_8UC3, grey).
  cv::Mat renderBgr8(double outer, double inner);

  /// The camera's exposure in the sim world file (image.exposure_s,
  /// image.rolling_shutter_line_delay_us; both 0 = an instant, global shutter).
  Exposure exposure() const;
  /// The frame exposed over the turntable's motion: `path` gives the true angles at s seconds
  /// after the frame's start (see Exposure and the method above). renderIrradiance: no blur,
  /// vignetting or noise, as renderIrradiance(outer, inner).
  cv::Mat renderIrradiance(const JointPath& path, const Exposure& exposure) const;
  cv::Mat renderMono8(const JointPath& path, const Exposure& exposure);
  /// With the camera's own exposure().
  cv::Mat renderMono8(const JointPath& path) { return renderMono8(path, exposure()); }
  cv::Mat renderBgr8(const JointPath& path, const Exposure& exposure);
  cv::Mat renderBgr8(const JointPath& path) { return renderBgr8(path, exposure()); }
  /// The sub-frames the last render integrated (1: one instant).
  int lastSubframes() const { return last_subframes_; }
  /// How far the board's points in the image (its corners, its outline, the points seen by a grid
  /// of pixels) move at most over [s0, s1] of `path`, as if at the peak speed throughout (px): the
  /// number of sub-frames is this over max_step_px.
  double peakImageTravel(const JointPath& path, double s0, double s1) const;
  /// At most this many sub-frames per frame (a faster motion is integrated more coarsely).
  static constexpr int kMaxSubframes = 4000;
  /// A frame whose board points move at most this far over its whole span (px) is the one frame at
  /// the span's midpoint (no row off by more than half of it): a turntable settling, its last
  /// ringing of a few hundredths of an arcsec (a rolling shutter's frame would otherwise take two
  /// sub-frames, twice the time, for a difference of 1e-4 px).
  static constexpr double kStillTravelPx = 1e-3;

  /// Puts exactly these board placements of the world up (the board moved, or several boards
  /// standing at once; the nearest board hides those behind it). Throws UnknownPlacementError.
  void setUpPlacements(const std::vector<std::string>& names);

  /// Restarts the noise generator (the default seed derives from the world's seed and the camera).
  void setNoiseSeed(std::uint64_t seed);
  /// Switches parts of the sensor model off (tests); all on by default.
  void setSensorEffects(bool blur, bool vignetting, bool noise);
  /// The test's oracle (test_marker_boards.cpp): the renderer without its shortcuts for marker
  /// boards: every pixel whose corners are not in one print cell integrated bin by bin, every bin
  /// on the board integrated (none taken as one colour from its cells), a print's cell found by
  /// binary search, each tile blurred in its own window. The frames are the same (the gtest
  /// compares them); only slower.
  void setExhaustiveSampling(bool exhaustive) { exhaustive_ = exhaustive; }

  /// Bins per pixel side of the irradiance that the optical blur is applied to (renderMono8).
  static constexpr int kBlurSubpixels = 3;

 private:
  // A uniform grid over the cells of a print's axis (edges e): bucket j, from lo + j / inv_width,
  // starts in cell start[j]; the cell of a coordinate is then found in a step or two.
  struct AxisIndex {
    double lo = 0.0, inv_width = 0.0;
    std::vector<int> start;
  };
  // The irradiance per pixel, blurred by a Gaussian of blur_sigma px before the pixels' area
  // integration (0: none, renderIrradiance()).
  cv::Mat irradiance(double outer, double inner, double blur_sigma) const;
  // The same integrated over the exposure of the motion `path` (the method in the file comment).
  cv::Mat irradiance(const JointPath& path, const Exposure& exposure, double blur_sigma) const;
  // The sensor: vignetting, levels, noise (fresh from rng_), 8-bit rounding.
  cv::Mat sensor(const cv::Mat& irradiance);
  float regionValue(int code) const;
  float regionValue(int board, int rx, int ry) const;  // board: index into the up placements
  const turntable_calibration::BoardPattern& pattern(int placement) const;  // its print, built once
  const AxisIndex& axisIndex(int placement, int axis) const;  // axis 0: x, 1: y (of pattern())

  SimWorld world_;
  CameraSpec camera_;
  int width_ = 0, height_ = 0;
  std::vector<float> ray_x_, ray_y_;  // (width+1) x (height+1) pixel-corner rays, row-major
  cv::Mat gain_;                      // CV_32F vignetting gain
  cv::RNG rng_;
  bool blur_ = true, vignetting_ = true, noise_ = true, exhaustive_ = false;
  // Per-frame scratch (pixel-corner region codes and board coordinates), kept to avoid
  // reallocating 40 MB per frame. A Renderer is therefore not thread-safe: one per thread.
  mutable std::vector<int> codes_;
  mutable std::vector<float> bxs_, bys_, lut_;
  mutable std::vector<std::vector<int>> black_sat_;  // per up board: summed-area table of its black cells
  mutable std::vector<turntable_calibration::BoardPattern> patterns_;  // per placement of the world
  mutable std::vector<AxisIndex> axis_index_;  // per placement of the world: x, then y
  mutable int last_subframes_ = 1;
};

}  // namespace rig_sim
