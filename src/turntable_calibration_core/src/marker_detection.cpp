// ChArUco and AprilGrid detection, whole or partial views (detection.h, detectMarkerBoard).
#include "turntable_calibration_core/detection.h"

#include "aruco_dictionaries.h"
#include "detection_internal.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <map>
#include <set>

namespace turntable_calibration {

namespace {

// threshold_window > 0: one adaptive threshold of that window (px) instead of OpenCV's three
// (3, 13 and 23 px), each of which costs a thresholding and a contour search of the image.
// Measured (benchmark_core's renders, 1920x1080): a 3-px window alone finds every marker the
// three find, and more on AprilGrids, whose tags touch the black gap squares at their corners
// (the larger windows merge them: 0-16 of 36 tags at full resolution against 35-36).
cv::Ptr<cv::aruco::DetectorParameters> markerParameters(int border_bits, int threshold_window) {
  auto p = cv::aruco::DetectorParameters::create();
  p->markerBorderBits = border_bits;
  p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;  // refined below, per board corner
  if (threshold_window > 0) {
    p->adaptiveThreshWinSizeMin = threshold_window;
    p->adaptiveThreshWinSizeMax = threshold_window;
  }
  return p;
}

struct FoundMarker {
  int id;
  std::array<cv::Point2f, 4> uv;
};

// min_perimeter_px > 0: the smallest marker perimeter searched for, in pixels (OpenCV's
// minMarkerPerimeterRate is relative to the longer side of the image given, which a crop
// shrinks).
// rejected: when given, the number of candidate squares that were not markers of `dict` is
// added to it (the candidates do not depend on the dictionary).
std::vector<FoundMarker> findMarkers(const cv::Mat& gray, const cv::Ptr<cv::aruco::Dictionary>& dict, int border_bits,
                                     int threshold_window = 0, double min_perimeter_px = 0.0, int* rejected = nullptr) {
  std::vector<std::vector<cv::Point2f>> corners, candidates;
  std::vector<int> ids;
  auto params = markerParameters(border_bits, threshold_window);
  if (min_perimeter_px > 0.0) params->minMarkerPerimeterRate = min_perimeter_px / std::max(gray.cols, gray.rows);
  cv::aruco::detectMarkers(gray, dict, corners, ids, params, candidates);
  if (rejected) *rejected += static_cast<int>(candidates.size());
  std::vector<FoundMarker> out;
  for (size_t i = 0; i < ids.size(); ++i) {
    FoundMarker m{ids[i], {}};
    for (int k = 0; k < 4; ++k) m.uv[k] = corners[i][k];
    out.push_back(m);
  }
  return out;
}

// Homography board plane -> image from point pairs (exact for 4, least squares for more).
cv::Mat homography(const std::vector<cv::Point2f>& board, const std::vector<cv::Point2f>& image) {
  if (board.size() == 4) return cv::getPerspectiveTransform(board, image);
  return cv::findHomography(board, image, 0);
}

cv::Point2f apply(const cv::Mat& H, const Eigen::Vector2d& p) {
  const double x = H.at<double>(0, 0) * p.x() + H.at<double>(0, 1) * p.y() + H.at<double>(0, 2);
  const double y = H.at<double>(1, 0) * p.x() + H.at<double>(1, 1) * p.y() + H.at<double>(1, 2);
  const double w = H.at<double>(2, 0) * p.x() + H.at<double>(2, 1) * p.y() + H.at<double>(2, 2);
  return cv::Point2f(static_cast<float>(x / w), static_cast<float>(y / w));
}

// AprilGrid tags: searched for on a copy reduced by `scale` (the thresholding and contour search
// of the full 1080p frame are 8-11 ms of a frame's 25-45; the reduced copy's 2-3 ms), then at full
// resolution only where the tags found there put a tag of the board that was not found, fully
// inside the image: the 3-px threshold window at half size loses tags under ~50 px (5-11 of 36
// at 1.6 m), which the full-size search of their crop finds. Without any of the board's tags on
// the reduced copy, the whole frame at full size (as before). The tags of the full-size search
// take the place of the reduced copy's (better starts for the refinement).
std::vector<FoundMarker> findAprilGridTags(const cv::Mat& gray, const BoardSpec& board,
                                           const cv::Ptr<cv::aruco::Dictionary>& dict, int border, int window,
                                           double scale, int* rejected) {
  cv::Mat small;
  cv::resize(gray, small, cv::Size(), 1.0 / scale, 1.0 / scale, cv::INTER_AREA);
  std::vector<FoundMarker> coarse = findMarkers(small, dict, border, window, 0.0, rejected);
  for (auto& m : coarse)
    for (auto& p : m.uv)
      p = cv::Point2f(static_cast<float>((p.x + 0.5) * scale - 0.5), static_cast<float>((p.y + 0.5) * scale - 0.5));
  const int n_tags = board.numMarkers();
  std::map<int, const FoundMarker*> own;
  for (const auto& m : coarse)
    if (m.id >= 0 && m.id < n_tags) own.emplace(m.id, &m);
  const double min_perimeter = 0.03 * std::max(gray.cols, gray.rows);  // OpenCV's default on the full frame
  if (own.empty()) return findMarkers(gray, dict, border, window, 0.0, rejected);
  // Each missing tag predicted by the homography of the found tag nearest to it on the board;
  // the crop holds every missing tag predicted fully inside the image, with a margin of a tag's
  // side around it (the prediction's error grows with the distance: the lens).
  const std::vector<BoardMarker> layout = board.markers();
  auto centre = [&](int id) {
    const BoardMarker& bm = layout[id];
    return 0.25 * (bm.corners[0] + bm.corners[1] + bm.corners[2] + bm.corners[3]);
  };
  std::map<int, cv::Mat> H;
  for (const auto& [id, m] : own) {
    std::vector<cv::Point2f> b(4), u(4);
    for (int k = 0; k < 4; ++k) {
      b[k] = cv::Point2f(static_cast<float>(layout[id].corners[k].x()), static_cast<float>(layout[id].corners[k].y()));
      u[k] = m->uv[k];
    }
    H[id] = cv::getPerspectiveTransform(b, u);
  }
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (int id = 0; id < n_tags; ++id) {
    if (own.count(id)) continue;
    const Eigen::Vector2d c = centre(id);
    int nearest = -1;
    double best = 1e18;
    for (const auto& [fid, m] : own) {
      const double d = (centre(fid) - c).squaredNorm();
      if (d < best) {
        best = d;
        nearest = fid;
      }
    }
    cv::Point2f q[4];
    bool inside = true;
    double side = 0.0;
    for (int k = 0; k < 4; ++k) {
      q[k] = apply(H.at(nearest), layout[id].corners[k]);
      inside &= std::isfinite(q[k].x) && std::isfinite(q[k].y) && q[k].x >= 2 && q[k].y >= 2 &&
                q[k].x < gray.cols - 3 && q[k].y < gray.rows - 3;
    }
    if (!inside) continue;
    for (int k = 0; k < 4; ++k) side = std::max(side, static_cast<double>(cv::norm(q[k] - q[(k + 1) % 4])));
    for (int k = 0; k < 4; ++k) {
      x0 = std::min(x0, q[k].x - side);
      y0 = std::min(y0, q[k].y - side);
      x1 = std::max(x1, q[k].x + side);
      y1 = std::max(y1, q[k].y + side);
    }
  }
  if (x1 < x0) return coarse;  // every tag of the board inside the image was found
  const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0))),
                                cv::Point(static_cast<int>(std::ceil(x1)), static_cast<int>(std::ceil(y1)))) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
  if (roi.area() > 0.6 * gray.total()) return findMarkers(gray, dict, border, window, 0.0, rejected);
  std::vector<FoundMarker> fine = findMarkers(gray(roi), dict, border, window, min_perimeter, rejected);
  for (auto& m : fine)
    for (auto& p : m.uv) p += cv::Point2f(static_cast<float>(roi.x), static_cast<float>(roi.y));
  // The reduced copy's tags that the crop did not find again (outside it, or at its edge).
  std::vector<FoundMarker> out = fine;
  for (const auto& m : coarse) {
    const cv::Point2f cm = 0.25f * (m.uv[0] + m.uv[1] + m.uv[2] + m.uv[3]);
    const double side = cv::norm(m.uv[0] - m.uv[1]);
    const bool again = std::any_of(fine.begin(), fine.end(), [&](const FoundMarker& f) {
      return f.id == m.id && cv::norm(0.25f * (f.uv[0] + f.uv[1] + f.uv[2] + f.uv[3]) - cm) < 0.5 * side;
    });
    if (!again) out.push_back(m);
  }
  return out;
}

std::string idRange(const std::set<int>& ids) {
  std::string s;
  int shown = 0;
  for (int id : ids) {
    if (shown++ == 8) {
      s += ", ...";
      break;
    }
    s += (s.empty() ? "" : ", ") + std::to_string(id);
  }
  return s;
}


// What every step of detectMarkerBoard reads: the image, the board and the search settings.
struct BoardView {
  const cv::Mat& gray;
  const BoardSpec& board;
  const DetectionOptions& options;
  std::string name;                    // board.describe(), for the reasons and warnings
  cv::Ptr<cv::aruco::Dictionary> dict;
  int border;                          // marker border bits
  int window;                          // the adaptive threshold window (px)
  int first, last;                     // the board's marker ids
  std::vector<BoardMarker> layout;     // the board's markers, by id - first
};

// The markers of one search, and its candidate squares that were not markers of the dictionary.
struct MarkerSearch {
  std::vector<FoundMarker> all;
  int rejected = 0;
};

// The corners of the reduced copy are good to a pixel or two there: cornerSubPix at full
// resolution, in a window inside the marker's outer bit, before the layout check relies on them.
void refineReducedCorners(const BoardView& v, std::vector<FoundMarker>* all) {
  const int bits = v.board.markerDataBits() + 2 * v.border;
  for (auto& m : *all) {
    const double side = 0.25 * (cv::norm(m.uv[0] - m.uv[1]) + cv::norm(m.uv[1] - m.uv[2]) +
                                cv::norm(m.uv[2] - m.uv[3]) + cv::norm(m.uv[3] - m.uv[0]));
    const int w = std::clamp(static_cast<int>(0.45 * side / bits), 2, 6);
    std::vector<cv::Point2f> pts(m.uv.begin(), m.uv.end());
    bool inside = true;
    for (const auto& p : pts) inside &= p.x - w - 2 >= 0 && p.y - w - 2 >= 0 && p.x + w + 2 < v.gray.cols && p.y + w + 2 < v.gray.rows;
    if (!inside) continue;
    cv::cornerSubPix(v.gray, pts, cv::Size(w, w), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
    for (int k = 0; k < 4; ++k) m.uv[k] = pts[k];
  }
}

// ChArUco markers on the copy reduced by `scale`, their corners refined at full resolution; at
// full resolution when none of the board's is found there.
MarkerSearch findCharucoMarkersReduced(const BoardView& v, double scale) {
  MarkerSearch s;
  cv::Mat small;
  cv::resize(v.gray, small, cv::Size(), 1.0 / scale, 1.0 / scale, cv::INTER_AREA);
  s.all = findMarkers(small, v.dict, v.border, v.window);
  for (auto& m : s.all)
    for (auto& p : m.uv) p = cv::Point2f(static_cast<float>((p.x + 0.5) * scale - 0.5), static_cast<float>((p.y + 0.5) * scale - 0.5));
  const int first_id = v.board.type == BoardType::kCharuco ? v.board.first_marker_id : 0;
  const bool any = std::any_of(s.all.begin(), s.all.end(), [&](const FoundMarker& m) {
    return m.id >= first_id && m.id < first_id + v.board.numMarkers();
  });
  if (!any) {
    s.rejected = 0;
    s.all = findMarkers(v.gray, v.dict, v.border, v.window, 0.0, &s.rejected);
  } else {
    refineReducedCorners(v, &s.all);
  }
  return s;
}

// Markers are searched for on a copy reduced to a longer side of the checkerboard's search
// size, at least 960 px (the thresholding and contour search are the cost). ChArUco: at full
// resolution when none of the board's is found there; AprilGrid: at full resolution in the
// crop of the tags the found ones predict but that were not found (findAprilGridTags: the
// 3-px threshold window on the 960-px copy loses tags of under ~50 px), or the whole frame
// when none was found. The corners found are only the start of the refinement at full
// resolution.
MarkerSearch findBoardMarkers(const BoardView& v) {
  const int longer = std::max(v.gray.cols, v.gray.rows);
  const int target = v.options.max_search_dimension > 0 ? std::max(960, v.options.max_search_dimension) : 0;
  const double scale = target > 0 && longer > 1.25 * target ? static_cast<double>(longer) / target : 1.0;
  if (scale > 1.0 && v.board.type == BoardType::kAprilGrid) {
    MarkerSearch s;
    s.all = findAprilGridTags(v.gray, v.board, v.dict, v.border, v.window, scale, &s.rejected);
    return s;
  }
  if (scale > 1.0) return findCharucoMarkersReduced(v, scale);
  MarkerSearch s;
  s.all = findMarkers(v.gray, v.dict, v.border, v.window, 0.0, &s.rejected);
  return s;
}

// The ids found that are not usable: seen more than once, or outside the board's range.
struct IdCensus {
  std::set<int> twice, foreign;
};

// The found markers' ids sorted out, a warning for the ids seen twice and for those outside the board.
IdCensus censusIds(const BoardView& v, const std::vector<FoundMarker>& all, std::vector<std::string>* warnings) {
  IdCensus c;
  std::map<int, int> count;
  for (const auto& m : all) {
    if (m.id < v.first || m.id > v.last)
      c.foreign.insert(m.id);
    else
      ++count[m.id];
  }
  for (const auto& [id, n] : count)
    if (n > 1) c.twice.insert(id);
  if (!c.twice.empty())
    warnings->push_back("marker ids seen more than once (another board with overlapping ids, or a stray "
                        "marker): " + idRange(c.twice) + "; not used");
  if (!c.foreign.empty())
    warnings->push_back(std::to_string(c.foreign.size()) + " markers of " + v.board.markerDictionary() +
                        " with ids outside " + v.name + " (" + idRange(c.foreign) + "): not used");
  return c;
}

// The board's markers, by id (those seen more than once left out).
std::map<int, FoundMarker> boardMarkers(const BoardView& v, const std::vector<FoundMarker>& all, const IdCensus& c) {
  std::map<int, FoundMarker> seen;
  for (const auto& m : all)
    if (m.id >= v.first && m.id <= v.last && !c.twice.count(m.id)) seen.emplace(m.id, m);
  return seen;
}

// Why no marker of the board was found, in words: ids seen twice, ids outside the board, a
// mirrored print or markers of another dictionary.
std::string noMarkerReason(const BoardView& v, const IdCensus& c, int rejected) {
  std::string reason = "no marker of " + v.name + " found";
  if (!c.twice.empty()) reason += "; ids seen more than once: " + idRange(c.twice);
  if (c.foreign.size() >= 3) {
    reason += "; markers of " + v.board.markerDictionary() + " with ids " + idRange(c.foreign) +
              " outside the board's " + std::to_string(v.first) + ".." + std::to_string(v.last) +
              " (another board, or first_marker_id / the board size is wrong)";
  } else if (v.options.diagnose_failures && rejected >= 3) {
    // A mirrored print, or markers of another dictionary, are candidate squares of the search
    // that were not markers of this dictionary (the candidates do not depend on it): without 3
    // of them there is nothing to diagnose (a frame without a marker board: the 0.1-0.3 s of
    // these searches saved).
    cv::Mat mirrored;
    cv::flip(v.gray, mirrored, 1);
    int mirrored_own = 0;
    for (const auto& m : findMarkers(mirrored, v.dict, v.border, v.window)) mirrored_own += (m.id >= v.first && m.id <= v.last);
    if (mirrored_own >= 3) {  // as for another dictionary: one stray read says little
      reason += "; " + std::to_string(mirrored_own) +
                " of its markers read in the MIRRORED image: the print is mirrored (or seen through "
                "from behind); not used";
    } else {
      for (const auto& other : detail::predefinedDictionaryNames()) {
        if (other == v.board.markerDictionary()) continue;
        const auto d = detail::predefinedDictionary(other);
        // Dictionaries of the same bit size share codes: those say little about the print.
        if (d->markerSize == v.dict->markerSize) continue;
        const std::vector<FoundMarker> f = findMarkers(v.gray, d, v.border, v.window);
        if (f.size() >= 3) {
          reason += "; " + std::to_string(f.size()) + " markers of " + other +
                    " found instead: is the board's dictionary " + other + " rather than " +
                    v.board.markerDictionary() + "?";
          break;
        }
      }
    }
  }
  return reason;
}

// Each marker's homography board plane -> image, from its 4 corners.
std::map<int, cv::Mat> markerHomographies(const BoardView& v, const std::map<int, FoundMarker>& seen) {
  std::map<int, cv::Mat> H;
  for (const auto& [id, m] : seen) {
    const BoardMarker& bm = v.layout[id - v.first];
    std::vector<cv::Point2f> b(4), u(4);
    for (int k = 0; k < 4; ++k) {
      b[k] = cv::Point2f(static_cast<float>(bm.corners[k].x()), static_cast<float>(bm.corners[k].y()));
      u[k] = m.uv[k];
    }
    H[id] = homography(b, u);
  }
  return H;
}

// Layout check: every marker must predict the corners of a detected neighbour (a board
// neighbour in the layout) through its own homography within a quarter of the marker's
// size; a marker with detected neighbours none of which agree is dropped (a warning), and a view
// where most pairs disagree is refused as not this layout (the reason returned, else empty).
std::string checkLayout(const BoardView& v, const std::map<int, cv::Mat>& H, std::map<int, FoundMarker>* seen,
                        std::vector<std::string>* warnings) {
  const double pitch = v.board.type == BoardType::kAprilGrid ? (1.0 + v.board.tag_spacing) * v.board.square_size
                                                             : 2.0 * v.board.square_size;
  std::map<int, int> agree, disagree;
  int pairs = 0, bad_pairs = 0;
  for (const auto& [a, ma] : *seen) {
    const BoardMarker& la = v.layout[a - v.first];
    const Eigen::Vector2d ca = 0.25 * (la.corners[0] + la.corners[1] + la.corners[2] + la.corners[3]);
    for (const auto& [b, mb] : *seen) {
      if (b <= a) continue;
      const BoardMarker& lb = v.layout[b - v.first];
      const Eigen::Vector2d cb = 0.25 * (lb.corners[0] + lb.corners[1] + lb.corners[2] + lb.corners[3]);
      if ((ca - cb).norm() > 1.5 * pitch) continue;
      double err = 0.0, size = 0.0;
      for (int k = 0; k < 4; ++k) {
        err = std::max(err, static_cast<double>(cv::norm(apply(H.at(a), lb.corners[k]) - mb.uv[k])));
        err = std::max(err, static_cast<double>(cv::norm(apply(H.at(b), la.corners[k]) - ma.uv[k])));
        size = std::max(size, static_cast<double>(cv::norm(mb.uv[k] - mb.uv[(k + 1) % 4])));
      }
      ++pairs;
      if (err < 0.25 * size) {
        ++agree[a];
        ++agree[b];
      } else {
        ++bad_pairs;
        ++disagree[a];
        ++disagree[b];
      }
    }
  }
  if (pairs >= 3 && bad_pairs * 2 > pairs)
    return std::to_string(bad_pairs) + " of " + std::to_string(pairs) +
           " neighbouring marker pairs do not fit the layout of " + v.name +
           ": is the board's size, marker size or layout (opencv / opencv_legacy) configured right?";
  std::set<int> dropped;
  for (const auto& [id, m] : *seen)
    if (!agree.count(id)) dropped.insert(id);
  if (!dropped.empty())
    warnings->push_back("markers without a neighbour that confirms them (isolated, or not fitting the layout): " +
                        idRange(dropped) + "; not used");
  for (int id : dropped) seen->erase(id);
  return "";
}

// Start point of a corner, the directions of its edges and the window that holds only its
// junction, in pixels.
struct Start {
  int id;
  cv::Point2f uv;
  double a1, a2, clean_px;
  cv::Point2f predicted;  // by the local homography of the markers
};

// The edge directions at board point p through Hm (into s), and the image window's half-size
// per metre of clean radius around it.
double edgeDirections(const cv::Mat& Hm, const Eigen::Vector2d& p, double step, Start* s) {
  const cv::Point2f o = apply(Hm, p), ex = apply(Hm, p + Eigen::Vector2d(step, 0)) - o,
                    ey = apply(Hm, p + Eigen::Vector2d(0, step)) - o;
  s->a1 = std::atan2(ex.y, ex.x);
  s->a2 = std::atan2(ey.y, ey.x);
  // The largest square image window (half-size h) whose corners stay within the clean square
  // of the board around the corner: the board offsets of the window corners (±h, ±h) are
  // J⁻¹ (±h, ±h), J the local pixels-per-metre map; returned as px per metre of clean radius.
  Eigen::Matrix2d J;
  J << ex.x, ey.x, ex.y, ey.y;
  J /= step;
  const Eigen::Matrix2d Ji = J.inverse();
  const double row = std::max(std::abs(Ji(0, 0)) + std::abs(Ji(0, 1)), std::abs(Ji(1, 0)) + std::abs(Ji(1, 1)));
  return std::isfinite(row) && row > 0 ? 1.0 / row : 0.0;
}

// A homography of the board plane from point pairs, robust (RANSAC) when there are enough of
// them: one marker corner of the detector can be pixels off.
cv::Mat robustHomography(const std::vector<cv::Point2f>& b, const std::vector<cv::Point2f>& u, double tol_px) {
  if (b.size() >= 8) {
    const cv::Mat Hr = cv::findHomography(b, u, cv::RANSAC, tol_px);
    if (!Hr.empty()) return Hr;
  }
  return homography(b, u);
}

// ChArUco: each chessboard corner touches two white squares (fewer at the edge): the homography
// of their detected markers predicts it.
std::vector<Start> charucoStarts(const BoardView& v, const std::map<int, FoundMarker>& seen,
                                 const std::map<int, cv::Mat>& H) {
  const BoardSpec& board = v.board;
  std::vector<Start> starts;
  std::map<std::pair<int, int>, int> square_marker;
  for (const auto& m : v.layout) {
    const int sx = static_cast<int>(std::floor(m.corners[0].x() / board.square_size));
    const int sy = static_cast<int>(std::floor(m.corners[0].y() / board.square_size));
    square_marker[{sx, sy}] = m.id;
  }
  const double clean = 0.5 * (board.square_size - board.marker_size);
  for (int id = 0; id < board.numCorners(); ++id) {
    const int c = id % board.cols, r = id / board.cols;
    std::vector<cv::Point2f> b, u;
    for (const auto& [dx, dy] : {std::pair<int, int>{0, 0}, {1, 0}, {0, 1}, {1, 1}}) {
      const auto it = square_marker.find({c + dx, r + dy});
      if (it == square_marker.end() || !seen.count(it->second)) continue;
      const BoardMarker& bm = v.layout[it->second - v.first];
      for (int k = 0; k < 4; ++k) {
        b.emplace_back(static_cast<float>(bm.corners[k].x()), static_cast<float>(bm.corners[k].y()));
        u.push_back(seen.at(it->second).uv[k]);
      }
    }
    if (b.empty()) continue;
    const Eigen::Vector3d P = board.cornerPosition(id);
    const double tol = std::max(1.0, 0.05 * cv::norm(u[0] - u[1]));
    // Each marker's own homography (from its 4 corners) predicts the corner; where they agree
    // within the tolerance their mean is the start (the common case, no fit), otherwise the
    // robust fit of all their corners decides.
    std::vector<int> adjacent;
    for (const auto& [dx, dy] : {std::pair<int, int>{0, 0}, {1, 0}, {0, 1}, {1, 1}}) {
      const auto it = square_marker.find({c + dx, r + dy});
      if (it != square_marker.end() && seen.count(it->second)) adjacent.push_back(it->second);
    }
    cv::Point2f mean(0, 0), lo(1e9f, 1e9f), hi(-1e9f, -1e9f);
    for (const int a : adjacent) {
      const cv::Point2f q = apply(H.at(a), P.head<2>());
      mean += q / static_cast<float>(adjacent.size());
      lo = cv::Point2f(std::min(lo.x, q.x), std::min(lo.y, q.y));
      hi = cv::Point2f(std::max(hi.x, q.x), std::max(hi.y, q.y));
    }
    const bool agree = adjacent.size() == 1 || cv::norm(hi - lo) < tol;
    const cv::Mat Hm = agree ? H.at(adjacent.front()) : robustHomography(b, u, tol);
    Start s{id, agree ? mean : apply(Hm, P.head<2>()), 0, 0, 0, {}};
    s.predicted = s.uv;
    s.clean_px = clean * edgeDirections(Hm, P.head<2>(), board.square_size, &s);
    starts.push_back(s);
  }
  return starts;
}

// AprilGrid: each tag's corners, as the detector found them.
std::vector<Start> aprilGridStarts(const BoardView& v, const std::map<int, FoundMarker>& seen,
                                   const std::map<int, cv::Mat>& H) {
  const BoardSpec& board = v.board;
  std::vector<Start> starts;
  const double clean = std::min(0.2 * board.square_size, board.tag_spacing * board.square_size);
  for (const auto& [id, m] : seen) {
    const BoardMarker& bm = v.layout[id - v.first];
    // The homography gives only the edge directions and the window here (the start is the
    // detector's corner): the tag's own (from its 4 corners). A corner of it pixels off turns
    // the directions by a few degrees, which the edge-model fit takes up; the robust fit of
    // the tag and its neighbours cost 1 ms a tag (RANSAC) for the same corners (benchmark_core
    // --section markers).
    const cv::Mat& Hm = H.at(id);
    for (int k = 0; k < 4; ++k) {
      // The detector's own corner is the start (the fit's prediction as the start put corners
      // at other junctions in rendered paper-plan views); the fit gives the edge directions
      // and the window.
      Start s{bm.corner_ids[k], m.uv[k], 0, 0, 0, m.uv[k]};
      s.clean_px = clean * edgeDirections(Hm, bm.corners[k], board.square_size, &s);
      starts.push_back(s);
    }
  }
  return starts;
}

// The starts that can be refined, and their points (refined in place by the steps below).
struct Refinable {
  std::vector<Start> kept;
  std::vector<cv::Point2f> pts;
};

// The starts whose junction is large enough (3 px) and inside the image; a warning counts the
// too small ones.
Refinable refinableStarts(const BoardView& v, const std::vector<Start>& starts, std::vector<std::string>* warnings) {
  Refinable r;
  int too_small = 0;
  for (const auto& s : starts) {
    const int h = static_cast<int>(std::floor(0.8 * s.clean_px));
    if (h < 3) {
      ++too_small;
      continue;
    }
    if (s.uv.x - h - 2 < 0 || s.uv.y - h - 2 < 0 || s.uv.x + h + 2 >= v.gray.cols || s.uv.y + h + 2 >= v.gray.rows) continue;
    r.kept.push_back(s);
    r.pts.push_back(s.uv);
  }
  if (too_small > 0)
    warnings->push_back(std::to_string(too_small) + " corners too small in the image to refine (their junction under 3 px): not used");
  return r;
}

// cornerSubPix in each corner's clean window, once per window size (it refines each corner on
// its own; a call per corner cost its set-up 144 times a frame).
void cornerSubPixByWindow(const cv::Mat& gray, Refinable* r) {
  std::map<int, std::vector<size_t>> by_window;
  for (size_t i = 0; i < r->kept.size(); ++i)
    by_window[std::min(15, static_cast<int>(std::floor(0.8 * r->kept[i].clean_px)))].push_back(i);
  for (const auto& [h, idx] : by_window) {
    std::vector<cv::Point2f> group;
    for (const size_t i : idx) group.push_back(r->pts[i]);
    cv::cornerSubPix(gray, group, cv::Size(h, h), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    for (size_t j = 0; j < idx.size(); ++j) r->pts[idx[j]] = group[j];
  }
}

// Each corner's two lines (the board's x and y through it) as the lens bends them, from its
// refined neighbours on that line, as a checkerboard's grid gives them (the edge model with
// straight edges put the corners of a distorted view up to 0.002 px off, the same in every
// frame of a pose): the parabola through the nearest neighbour on either side within 2.5
// squares; a corner with one side only takes its neighbour's; none: straight.
std::array<std::vector<double>, 2> lineCurvatures(const BoardSpec& board, const Refinable& r) {
  const std::vector<Start>& kept = r.kept;
  std::array<std::vector<double>, 2> curvature = {std::vector<double>(kept.size(), 0.0), std::vector<double>(kept.size(), 0.0)};
  for (int axis = 0; axis < 2; ++axis) {
    // The board's lines along `axis`: the corners with the same other coordinate (to 1 µm),
    // ordered along it.
    std::map<long long, std::vector<std::pair<double, size_t>>> lines;
    for (size_t i = 0; i < kept.size(); ++i) {
      const Eigen::Vector3d P = board.cornerPosition(kept[i].id);
      lines[std::llround(P[1 - axis] * 1e6)].emplace_back(P[axis], i);
    }
    const double reach = 2.5 * board.square_size;
    for (auto& entry : lines) {
      auto& line = entry.second;
      std::sort(line.begin(), line.end());
      std::vector<char> known(line.size(), 0);
      for (size_t j = 1; j + 1 < line.size(); ++j) {
        if (line[j].first - line[j - 1].first > reach || line[j + 1].first - line[j].first > reach) continue;
        // a → b runs the way the board's axis does, as the hint's angle (from the homography).
        curvature[axis][line[j].second] =
            detail::parabolaCurvature(r.pts[line[j - 1].second], r.pts[line[j].second], r.pts[line[j + 1].second]);
        known[j] = 1;
      }
      for (size_t j = 0; j < line.size(); ++j) {
        if (known[j]) continue;
        for (const size_t n : {j + 1, j - 1})  // j - 1 wraps for j = 0: out of range
          if (n < line.size() && known[n] && std::abs(line[n].first - line[j].first) <= reach) {
            curvature[axis][line[j].second] = curvature[axis][line[n].second];
            break;
          }
      }
    }
  }
  return curvature;
}

// The edge-model fit's hints: the cornerSubPix points, edge directions, windows and curvatures.
std::vector<CornerHint> edgeModelHints(const Refinable& r, const std::array<std::vector<double>, 2>& curvature) {
  std::vector<CornerHint> hints;
  for (size_t i = 0; i < r.kept.size(); ++i) {
    const int h = std::min(15, static_cast<int>(std::floor(0.8 * r.kept[i].clean_px)));
    CornerHint hint{r.pts[i], r.kept[i].a1, r.kept[i].a2, std::min(7, h)};
    hint.curvature1 = curvature[0][i];
    hint.curvature2 = curvature[1][i];
    hints.push_back(hint);
  }
  return hints;
}

// The refined corners: their positions (uv, by index into kept) and the (id, index) of those used.
struct Placed {
  std::vector<std::pair<int, size_t>> order;
  std::vector<Eigen::Vector2d> uv;
};

// The refined positions; a corner refined to more than 3/4 of its clean radius from where the
// markers put it is left out (a warning counts them).
Placed placeRefinedCorners(const Refinable& r, const std::vector<RefinedCorner>& refined,
                           std::vector<std::string>* warnings) {
  Placed p;
  int moved = 0;
  p.uv.resize(r.kept.size());
  for (size_t i = 0; i < r.kept.size(); ++i) {
    p.uv[i] = refined.empty() ? Eigen::Vector2d(r.pts[i].x, r.pts[i].y) : refined[i].uv;
    const double shift = (p.uv[i] - Eigen::Vector2d(r.kept[i].predicted.x, r.kept[i].predicted.y)).norm();
    if (shift > 0.75 * r.kept[i].clean_px) {
      ++moved;
      continue;
    }
    p.order.emplace_back(r.kept[i].id, i);
  }
  if (moved > 0)
    warnings->push_back(std::to_string(moved) + " corners refined to more than 3/4 of their junction's clean radius from where the markers put them: not used");
  return p;
}

// The distance between neighbouring corners of the board (m): ChArUco squares, AprilGrid
// tag corners on average.
double cornerPitch(const BoardSpec& board) {
  return board.type == BoardType::kAprilGrid ? 0.5 * (1.0 + board.tag_spacing) * board.square_size
                                             : board.square_size;
}

// The corners near one line (in board coordinates): why the view is not used, else empty.
std::string lineReason(const BoardView& v, const std::vector<int>& ids) {
  const int m = static_cast<int>(ids.size());
  if (m == 0) return "";
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int id : ids) mean += v.board.cornerPosition(id).head<2>();
  mean /= m;
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (int id : ids) {
    const Eigen::Vector2d d = v.board.cornerPosition(id).head<2>() - mean;
    C += d * d.transpose();
  }
  C /= m;
  const double spread = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(C).eigenvalues()(0)));
  const double corner_pitch = cornerPitch(v.board);
  if (spread >= v.options.min_line_spread * corner_pitch) return "";
  return "the " + std::to_string(m) + " corners of " + v.name + " in view lie near one line (spread " +
         std::to_string(spread / corner_pitch) + " corner pitches, at least " + std::to_string(v.options.min_line_spread) +
         " needed: detection.min_line_spread)";
}

// Local consistency (detail::consistentCorners): every corner must lie within 0.5 px of the
// quadratic map fitted to its neighbours, or 1.5 % of the local corner pitch in pixels where
// the board is large in the image (the quadratic's neglected terms grow with the patch; a
// corner at another junction is off by a marker bit or more). A corner the refinement took to
// another junction, or one without enough neighbours to be judged, is not used (warnings count them).
void dropInconsistentCorners(const BoardView& v, const std::vector<Start>& kept, Placed* placed,
                             std::vector<std::string>* warnings) {
  const BoardSpec& board = v.board;
  std::vector<std::pair<int, size_t>>& order = placed->order;
  const double corner_pitch = cornerPitch(board);
  const double clean_m = board.type == BoardType::kCharuco
                             ? 0.5 * (board.square_size - board.marker_size)
                             : std::min(0.2 * board.square_size, board.tag_spacing * board.square_size);
  std::vector<Eigen::Vector2d> P(order.size()), Q(order.size());
  std::vector<double> tol(order.size());
  for (size_t j = 0; j < order.size(); ++j) {
    P[j] = board.cornerPosition(order[j].first).head<2>();
    Q[j] = placed->uv[order[j].second];
    const double pitch_px = kept[order[j].second].clean_px * corner_pitch;
    tol[j] = std::max(0.5, 0.015 * pitch_px / clean_m);
  }
  int off = 0, lone = 0;
  const std::vector<char> alive = detail::consistentCorners(P, Q, corner_pitch, tol, &off, &lone);
  if (off > 0)
    warnings->push_back(std::to_string(off) +
                        " corners off the local fit of their neighbours (by more than 0.5 px or 1.5 % of the corner pitch): not used");
  if (lone > 0)
    warnings->push_back(std::to_string(lone) +
                        " corners without 6 neighbours within 3 corner pitches to check them against: not used");
  if (off + lone > 0) {
    std::vector<std::pair<int, size_t>> kept_order;
    for (size_t j = 0; j < order.size(); ++j)
      if (alive[j]) kept_order.push_back(order[j]);
    order.swap(kept_order);
  }
}

// The corners used, by id, into det (with their sigmas where the edge model refined them);
// returns them as points for the sharpness measure.
std::vector<cv::Point2f> writeCorners(const Placed& placed, const std::vector<RefinedCorner>& refined, double fallback,
                                      Detection* det) {
  std::vector<std::pair<int, size_t>> order = placed.order;
  std::sort(order.begin(), order.end());
  std::vector<cv::Point2f> final_pts;
  for (const auto& [id, i] : order) {
    det->ids.push_back(id);
    det->corners.push_back(placed.uv[i]);
    final_pts.emplace_back(static_cast<float>(placed.uv[i].x()), static_cast<float>(placed.uv[i].y()));
    if (!refined.empty()) {
      det->corner_sigmas.push_back(refined[i].converged ? refined[i].sigma : fallback);
      det->refinement_failures += !refined[i].converged;
    }
  }
  return final_pts;
}

}  // namespace

Detection detectMarkerBoard(const cv::Mat& image, const BoardSpec& board, const DetectionOptions& options) {
  board.validate();
  if (board.type == BoardType::kCheckerboard)
    throw BoardSizeError("detectMarkerBoard: " + board.describe() + " has no markers (use detectCheckerboard)");
  Detection det;
  det.method = boardTypeName(board.type);
  const cv::Mat gray = toGray8(image);
  if (gray.empty()) {
    det.reason = "empty or unsupported image";
    return det;
  }
  det.reason = detail::contrastRefusal(gray, options.min_contrast);
  if (!det.reason.empty()) return det;
  const int first = board.type == BoardType::kCharuco ? board.first_marker_id : 0;
  const BoardView v{gray, board, options, board.describe(), detail::predefinedDictionary(board.markerDictionary()),
                    board.markerBorderBits(), 3, first, first + board.numMarkers() - 1, board.markers()};

  // The markers: found, their ids sorted out, those of the board checked against its layout.
  const MarkerSearch search = findBoardMarkers(v);
  const IdCensus census = censusIds(v, search.all, &det.warnings);
  std::map<int, FoundMarker> seen = boardMarkers(v, search.all, census);
  if (seen.empty()) {
    det.reason = noMarkerReason(v, census, search.rejected);
    return det;
  }
  const std::map<int, cv::Mat> H = markerHomographies(v, seen);
  det.reason = checkLayout(v, H, &seen, &det.warnings);
  if (!det.reason.empty()) return det;
  det.markers = static_cast<int>(seen.size());

  // The corners: started from the markers, refined (cornerSubPix, then the edge-model fit),
  // those moved too far or off the local fit of their neighbours left out.
  const std::vector<Start> starts =
      board.type == BoardType::kCharuco ? charucoStarts(v, seen, H) : aprilGridStarts(v, seen, H);
  Refinable r = refinableStarts(v, starts, &det.warnings);
  cornerSubPixByWindow(gray, &r);
  const std::vector<CornerHint> hints = edgeModelHints(r, lineCurvatures(board, r));
  std::vector<RefinedCorner> refined;
  if (options.refinement == CornerRefinement::kEdgeModel) refined = refineCornersEdgeModel(gray, hints);
  const double fallback = detail::fallbackSigma(refined);
  Placed placed = placeRefinedCorners(r, refined, &det.warnings);
  // Corners on one line cannot be checked against their neighbours (below): such a view is
  // refused for that reason.
  std::string line_reason;
  if (static_cast<int>(placed.order.size()) >= options.min_corners) {
    std::vector<int> ids;
    for (const auto& o : placed.order) ids.push_back(o.first);
    line_reason = lineReason(v, ids);
  }
  dropInconsistentCorners(v, r.kept, &placed, &det.warnings);
  const std::vector<cv::Point2f> final_pts = writeCorners(placed, refined, fallback, &det);

  // Enough corners, not near one line (in board coordinates), sharp enough.
  const int n = static_cast<int>(det.ids.size());
  if (n < options.min_corners) {
    det.reason = "only " + std::to_string(n) + " corners of " + v.name + " (" + std::to_string(det.markers) +
                 " markers) in view; at least " + std::to_string(options.min_corners) + " needed (detection.min_corners)";
    if (!line_reason.empty()) det.reason = line_reason;
    return det;
  }
  det.reason = lineReason(v, det.ids);
  if (!det.reason.empty()) return det;
  double min_spacing = 1e9;
  for (const auto& s : r.kept) min_spacing = std::min(min_spacing, s.clean_px / 0.3);
  det.sharpness = detail::cornerSharpness(gray, final_pts, std::min(min_spacing, 50.0));
  if (options.min_sharpness > 0 && det.sharpness < options.min_sharpness) {
    det.reason = "image too blurred (corner sharpness " + std::to_string(det.sharpness) + " below " +
                 std::to_string(options.min_sharpness) + ")";
    return det;
  }
  det.found = true;
  return det;
}

}  // namespace turntable_calibration
