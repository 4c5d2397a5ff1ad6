// Checkerboard corner detection: ordered, subpixel corners or a reason for failure.
#pragma once

#include "turntable_calibration_core/board.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace turntable_calibration {

// How the corners found by the search are refined at full resolution.
enum class CornerRefinement {
  kCornerSubPix,  // cv::cornerSubPix only (the search's SB corners as they are at full size)
  kEdgeModel,     // cornerSubPix, then the fit of a blurred X-junction (refineCornersEdgeModel)
};

struct DetectionOptions {
  // The checkerboard search runs on a copy reduced so that its longer side is at most this many
  // pixels (ChArUco markers on one of at least 960 px, AprilGrid tags at full size); 0 = at full
  // resolution. A board not found there is searched for once more at twice that resolution
  // (small or distant boards), then with adaptive thresholds and by the sector-based detector
  // on a copy of half the size (detectCheckerboard). The corners are refined at full resolution
  // either way (benchmark_core prints the times).
  int max_search_dimension = 960;
  bool use_sector_based = true;  // cv::findChessboardCornersSB, the last resort
  bool fallback_classic = true;  // cv::findChessboardCorners (fast check) + cornerSubPix
  // Which search goes first: the classic one (2-10 ms a 1080p frame, global then adaptive
  // thresholds) with SB after it, or SB (30-130 ms) with the adaptive classic one after it.
  // Either way the corners are refined at full resolution, so the search's own accuracy does
  // not matter.
  bool classic_first = true;
  // A checkerboard not found by the first search is looked for further only where the image
  // holds at least 3/4 as many X-junctions (saddles of the grey levels where light and dark
  // sectors alternate) as the board has corners: a frame without a board, or with only a board
  // of fewer corners, is refused after the first search (~15 ms) instead of the whole ladder
  // (0.1-1 s).
  bool early_rejection = true;
  // Half-size of the cornerSubPix window in pixels (0 = from the square size in the image).
  int refine_half_window = 0;
  // The refinement after cornerSubPix; kEdgeModel also gives every corner its 1-sigma.
  CornerRefinement refinement = CornerRefinement::kEdgeModel;
  // Half-size of the edge-model window in pixels (0 = 0.3 x the local square size, 3 to 7).
  int model_half_window = 0;
  // Images whose 1st-99th percentile spread is below this (grey levels of 255) are refused as
  // too dark / without contrast before any search.
  double min_contrast = 20.0;
  // Images whose corner sharpness (mean gradient magnitude at the corners, grey levels per
  // pixel) is below this are refused as blurred. 0 disables.
  double min_sharpness = 4.0;
  // Boards seen in part (ChArUco, AprilGrid): a view is used when it has at least `min_corners`
  // corners that are not near one line: the RMS distance of their board positions from their
  // best-fitting line must be at least `min_line_spread` corner pitches (two full rows of
  // corners: 0.5).
  int min_corners = 8;
  double min_line_spread = 0.4;
  // A view without any of the board's markers is searched again, mirrored and with the other
  // predefined dictionaries, so that the reason names a mirrored print or a wrong dictionary
  // (about 0.1-0.3 s, only for such views).
  bool diagnose_failures = true;
};

struct Detection {
  bool found = false;
  std::string reason;                     // why not, in words (empty when found)
  std::vector<Eigen::Vector2d> corners;   // row-major: id = r * cols + c (board.h)
  std::vector<int> ids;                   // corner ids, same length as corners
  std::string method;                     // "sb", "classic"
  // 1-sigma of each corner per image coordinate (px), same length as corners: the edge-model
  // fit's own (refineCornersEdgeModel); a corner whose fit failed keeps its cornerSubPix
  // position with 3x the image's median sigma. Empty with CornerRefinement::kCornerSubPix.
  std::vector<double> corner_sigmas;
  int refinement_failures = 0;            // corners whose edge-model fit failed
  double sharpness = 0.0;                 // mean gradient magnitude at the corners
  // Boards seen in part: the board's markers used, and what was left out and why (markers of
  // an id seen twice, markers that do not fit the layout, corners whose refinement failed).
  int markers = 0;
  std::vector<std::string> warnings;
};

/// Converts any 8- or 16-bit, 1-, 3- or 4-channel image to 8-bit grey.
cv::Mat toGray8(const cv::Mat& image);

/// Detects the board. The corners are ordered per board.h's convention (handedness and colour),
/// so a 180°-rotated view yields the same ids for the same physical corners. Never returns a
/// board of another size: a larger checker pattern around the detected one is refused.
Detection detectCheckerboard(const cv::Mat& image, const BoardSpec& board,
                             const DetectionOptions& options = DetectionOptions());

/// Detects a board of any type (board.h): a checkerboard as a whole (detectCheckerboard), a
/// ChArUco board or an AprilGrid in part, corner by corner with ids (detectMarkerBoard).
Detection detectBoard(const cv::Mat& image, const BoardSpec& board,
                      const DetectionOptions& options = DetectionOptions());

/// A ChArUco board or an AprilGrid, seen in whole or in part, up to the image border: the
/// board's markers (cv::aruco::detectMarkers with the board's dictionary and marker border),
/// each kept only when it fits the board's layout with a neighbouring marker (predicting its
/// corners within a quarter of a marker); ChArUco corners predicted by the homography of their
/// neighbouring markers, AprilGrid corners taken at the tags' corners; then cornerSubPix and the
/// edge-model fit in a window that holds only the corner's junction. `found` when at least
/// options.min_corners corners are left and they are not near one line (DetectionOptions);
/// corners and ids sorted by id. The reason names a mirrored print, a wrong dictionary, markers
/// of the board's dictionary with ids outside its range, or ids seen twice.
Detection detectMarkerBoard(const cv::Mat& image, const BoardSpec& board,
                            const DetectionOptions& options = DetectionOptions());

/// One corner refined by refineCornersEdgeModel().
struct RefinedCorner {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // the start point when the fit failed
  double sigma = std::numeric_limits<double>::quiet_NaN();  // px per coordinate, from the fit
  double blur_sigma = 0.0;    // fitted Gaussian blur of the edges (px)
  double contrast = 0.0;      // fitted black-white difference (grey levels)
  double residual_rms = 0.0;  // RMS of the fit's residual (grey levels)
  bool converged = false;
  std::string reason;         // why not (empty when converged)
};

/// Refines the corners of a cols x rows grid (row-major, any order of the grid's ends) in an
/// 8-bit grey image by a least-squares fit of a blurred X-junction (two edge lines through the
/// corner at free angles, Gaussian blur, levels and a linear gain across the window; see
/// src/corner_refinement.cpp) in a square window of `half_window` px (0 = 0.3 x the local
/// square size, 3 to 7). The start points must be within about a pixel (cornerSubPix output).
std::vector<RefinedCorner> refineCornersEdgeModel(const cv::Mat& gray, const std::vector<cv::Point2f>& corners,
                                                  int cols, int rows, int half_window = 0);

/// The start of one corner's edge-model fit: its position (within about a pixel), the image
/// directions of its two edge lines (rad, atan2 of the pixel direction) and the half-size of
/// its window (px; the window must hold nothing but the junction's four quadrants).
struct CornerHint {
  cv::Point2f uv;
  double angle1 = 0.0, angle2 = M_PI_2;
  int half_window = 5;
  // Curvature (1/px) of each edge line through the corner (the lens bends the board's lines):
  // the edge is n·(p − c) + ½ κ (t·(p − c))² = 0, n = (−sin θ, cos θ), t = (cos θ, sin θ).
  double curvature1 = 0.0, curvature2 = 0.0;
};

/// The same fit for corners in any arrangement (ChArUco, AprilGrid, partial views).
std::vector<RefinedCorner> refineCornersEdgeModel(const cv::Mat& gray, const std::vector<CornerHint>& hints);

/// One board found by detectBoards(): which of the given boards, and its detection.
struct BoardDetection {
  int board = -1;       // index into the `boards` given
  Detection detection;  // found == true
};

/// Several boards in one image, told apart by their sizes (inner corner counts): every board
/// is searched for with detectCheckerboard(), the one with most corners first; each board found
/// is painted over (its squares and a margin of half a square, in the image's median grey)
/// before the smaller sizes are searched, so that a smaller pattern is never looked for inside a
/// larger board (where detectCheckerboard would refuse it and miss the real one). Boards of
/// the same inner corner counts cannot be told apart this way: each size is reported once, and
/// a size given twice throws BoardSizeError. ChArUco boards and AprilGrids are told apart by
/// their marker ids (detectMarkerBoard, before the checkerboards); two of one dictionary whose
/// id ranges overlap throw BoardSizeError naming both. Returns the boards found, in the order searched.
std::vector<BoardDetection> detectBoards(const cv::Mat& image, const std::vector<BoardSpec>& boards,
                                         const DetectionOptions& options = DetectionOptions());

}  // namespace turntable_calibration
