// Shared steps of the board detectors (core-internal).
#pragma once

#include "turntable_calibration_core/detection.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace turntable_calibration {
namespace detail {

/// Empty when the image has enough contrast (1st-99th percentile spread >= min_contrast), else why not.
std::string contrastRefusal(const cv::Mat& gray, double min_contrast);
/// How many X-junctions (saddles of the grey levels, as where two blurred edges cross: a
/// checkerboard's inner corners) the image holds, counting up to `enough` (the count stops there).
int countXJunctions(const cv::Mat& gray, int enough);
/// Mean of the largest gradient magnitude in a small window at each corner (grey levels / px).
double cornerSharpness(const cv::Mat& gray, const std::vector<cv::Point2f>& corners, double min_spacing);

/// The sigma given to a corner whose edge-model fit failed: 3 times the median sigma of the
/// converged fits, 0.1 px when none converged.
double fallbackSigma(const std::vector<RefinedCorner>& refined);

/// Curvature (1/px) at p0 of an image line through a, p0 and b (in that order along it): the
/// parabola through the three points with its axis normal to the chord a → b, signed as
/// CornerHint::curvature1/2 for a line at the chord's angle. Unequal spacings (perspective, an
/// AprilGrid's tags and gaps) are exact. A board's lines are straight on the board, so what bends
/// them over a corner's window is the lens. 0 when p0 does not lie between a and b.
double parabolaCurvature(const cv::Point2f& a, const cv::Point2f& p0, const cv::Point2f& b);

/// Local consistency of the corners of one board view. Each corner is predicted by a quadratic
/// map board -> image (6 coefficients per coordinate: perspective and lens over a patch) fitted
/// to its neighbours within 2.05 `pitch` of it on the board (within 3.05 pitches where fewer
/// than 8 are that near, e.g. at the board's corners; at least 6), and where that misses it by
/// the homography of the same neighbours (perspective exact); the corner furthest beyond
/// its tolerance (tol[j] px, twice that on the wider patch) is dropped and its neighbours
/// judged again, until every corner
/// left is within its tolerance. A corner with fewer than 6 neighbours within 3.05 pitches
/// cannot be judged and is dropped too (counted in *unjudged). Returns 1 for the corners kept.
std::vector<char> consistentCorners(const std::vector<Eigen::Vector2d>& board_xy, const std::vector<Eigen::Vector2d>& uv,
                                    double pitch, const std::vector<double>& tol, int* dropped_off, int* unjudged);

}  // namespace detail
}  // namespace turntable_calibration
