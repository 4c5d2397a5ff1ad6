// ChArUco and AprilGrid detection, whole or partial views (detection.h, detectMarkerBoard).
#include "turntable_calibration_core/detection.h"

#include "aruco_dictionaries.h"
#include "detection_internal.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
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

}  // namespace

Detection detectMarkerBoard(const cv::Mat& image, const BoardSpec& board, const DetectionOptions& options) {
  board.validate();
  if (board.type == BoardType::kCheckerboard)
    throw BoardSizeError("detectMarkerBoard: " + board.describe() + " has no markers (use detectCheckerboard)");
  Detection det;
  det.method = boardTypeName(board.type);
  const std::string name = board.describe();
  const cv::Mat gray = toGray8(image);
  if (gray.empty()) {
    det.reason = "empty or unsupported image";
    return det;
  }
  det.reason = detail::contrastRefusal(gray, options.min_contrast);
  if (!det.reason.empty()) return det;

  const auto dict = detail::predefinedDictionary(board.markerDictionary());
  const int border = board.markerBorderBits();
  // Markers are searched for on a copy reduced to a longer side of the checkerboard's search
  // size, at least 960 px (the thresholding and contour search are the cost). ChArUco: at full
  // resolution when none of the board's is found there; AprilGrid: at full resolution in the
  // crop of the tags the found ones predict but that were not found (findAprilGridTags: the
  // 3-px threshold window on the 960-px copy loses tags of under ~50 px), or the whole frame
  // when none was found. The corners found are only the start of the refinement at full
  // resolution.
  const int window = 3;
  std::vector<FoundMarker> all;
  int rejected = 0;  // candidate squares of the searches that were not markers of the dictionary
  {
    const int longer = std::max(gray.cols, gray.rows);
    const int target = options.max_search_dimension > 0 ? std::max(960, options.max_search_dimension) : 0;
    const double scale = target > 0 && longer > 1.25 * target ? static_cast<double>(longer) / target : 1.0;
    if (scale > 1.0 && board.type == BoardType::kAprilGrid) {
      all = findAprilGridTags(gray, board, dict, border, window, scale, &rejected);
    } else if (scale > 1.0) {
      cv::Mat small;
      cv::resize(gray, small, cv::Size(), 1.0 / scale, 1.0 / scale, cv::INTER_AREA);
      all = findMarkers(small, dict, border, window);
      for (auto& m : all)
        for (auto& p : m.uv) p = cv::Point2f(static_cast<float>((p.x + 0.5) * scale - 0.5), static_cast<float>((p.y + 0.5) * scale - 0.5));
      const int first_id = board.type == BoardType::kCharuco ? board.first_marker_id : 0;
      const bool any = std::any_of(all.begin(), all.end(), [&](const FoundMarker& m) {
        return m.id >= first_id && m.id < first_id + board.numMarkers();
      });
      if (!any) {
        rejected = 0;
        all = findMarkers(gray, dict, border, window, 0.0, &rejected);
      } else {
        // The corners of the reduced copy are good to a pixel or two there: cornerSubPix at full
        // resolution, in a window inside the marker's outer bit, before the layout check relies
        // on them.
        const int bits = board.markerDataBits() + 2 * border;
        for (auto& m : all) {
          const double side = 0.25 * (cv::norm(m.uv[0] - m.uv[1]) + cv::norm(m.uv[1] - m.uv[2]) +
                                      cv::norm(m.uv[2] - m.uv[3]) + cv::norm(m.uv[3] - m.uv[0]));
          const int w = std::clamp(static_cast<int>(0.45 * side / bits), 2, 6);
          std::vector<cv::Point2f> pts(m.uv.begin(), m.uv.end());
          bool inside = true;
          for (const auto& p : pts) inside &= p.x - w - 2 >= 0 && p.y - w - 2 >= 0 && p.x + w + 2 < gray.cols && p.y + w + 2 < gray.rows;
          if (!inside) continue;
          cv::cornerSubPix(gray, pts, cv::Size(w, w), cv::Size(-1, -1),
                           cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
          for (int k = 0; k < 4; ++k) m.uv[k] = pts[k];
        }
      }
    } else {
      all = findMarkers(gray, dict, border, window, 0.0, &rejected);
    }
  }
  const int first = board.type == BoardType::kCharuco ? board.first_marker_id : 0;
  const int last = first + board.numMarkers() - 1;
  std::map<int, int> count;
  std::set<int> foreign;
  for (const auto& m : all) {
    if (m.id < first || m.id > last)
      foreign.insert(m.id);
    else
      ++count[m.id];
  }
  std::set<int> twice;
  for (const auto& [id, n] : count)
    if (n > 1) twice.insert(id);
  if (!twice.empty())
    det.warnings.push_back("marker ids seen more than once (another board with overlapping ids, or a stray "
                           "marker): " + idRange(twice) + "; not used");
  if (!foreign.empty())
    det.warnings.push_back(std::to_string(foreign.size()) + " markers of " + board.markerDictionary() +
                           " with ids outside " + name + " (" + idRange(foreign) + "): not used");

  // The board's markers, by id, with their layout.
  const std::vector<BoardMarker> layout = board.markers();
  std::map<int, FoundMarker> seen;
  for (const auto& m : all)
    if (m.id >= first && m.id <= last && !twice.count(m.id)) seen.emplace(m.id, m);
  if (seen.empty()) {
    det.reason = "no marker of " + name + " found";
    if (!twice.empty()) det.reason += "; ids seen more than once: " + idRange(twice);
    if (foreign.size() >= 3) {
      det.reason += "; markers of " + board.markerDictionary() + " with ids " + idRange(foreign) +
                    " outside the board's " + std::to_string(first) + ".." + std::to_string(last) +
                    " (another board, or first_marker_id / the board size is wrong)";
    } else if (options.diagnose_failures && rejected >= 3) {
      // A mirrored print, or markers of another dictionary, are candidate squares of the search
      // that were not markers of this dictionary (the candidates do not depend on it): without 3
      // of them there is nothing to diagnose (a frame without a marker board: the 0.1-0.3 s of
      // these searches saved).
      cv::Mat mirrored;
      cv::flip(gray, mirrored, 1);
      int mirrored_own = 0;
      for (const auto& m : findMarkers(mirrored, dict, border, window)) mirrored_own += (m.id >= first && m.id <= last);
      if (mirrored_own >= 3) {  // as for another dictionary: one stray read says little
        det.reason += "; " + std::to_string(mirrored_own) +
                      " of its markers read in the MIRRORED image: the print is mirrored (or seen through "
                      "from behind); not used";
      } else {
        for (const auto& other : detail::predefinedDictionaryNames()) {
          if (other == board.markerDictionary()) continue;
          const auto d = detail::predefinedDictionary(other);
          // Dictionaries of the same bit size share codes: those say little about the print.
          if (d->markerSize == dict->markerSize) continue;
          const std::vector<FoundMarker> f = findMarkers(gray, d, border, window);
          if (f.size() >= 3) {
            det.reason += "; " + std::to_string(f.size()) + " markers of " + other +
                          " found instead: is the board's dictionary " + other + " rather than " +
                          board.markerDictionary() + "?";
            break;
          }
        }
      }
    }
    return det;
  }

  // Layout check: every marker must predict the corners of a detected neighbour (a board
  // neighbour in the layout) through its own homography within a quarter of the marker's
  // size; a marker with detected neighbours none of which agree is dropped, and a view where
  // most pairs disagree is refused as not this layout.
  std::map<int, cv::Mat> H;
  for (const auto& [id, m] : seen) {
    const BoardMarker& bm = layout[id - first];
    std::vector<cv::Point2f> b(4), u(4);
    for (int k = 0; k < 4; ++k) {
      b[k] = cv::Point2f(static_cast<float>(bm.corners[k].x()), static_cast<float>(bm.corners[k].y()));
      u[k] = m.uv[k];
    }
    H[id] = homography(b, u);
  }
  const double pitch = board.type == BoardType::kAprilGrid ? (1.0 + board.tag_spacing) * board.square_size
                                                           : 2.0 * board.square_size;
  std::map<int, int> agree, disagree;
  int pairs = 0, bad_pairs = 0;
  for (const auto& [a, ma] : seen) {
    const BoardMarker& la = layout[a - first];
    const Eigen::Vector2d ca = 0.25 * (la.corners[0] + la.corners[1] + la.corners[2] + la.corners[3]);
    for (const auto& [b, mb] : seen) {
      if (b <= a) continue;
      const BoardMarker& lb = layout[b - first];
      const Eigen::Vector2d cb = 0.25 * (lb.corners[0] + lb.corners[1] + lb.corners[2] + lb.corners[3]);
      if ((ca - cb).norm() > 1.5 * pitch) continue;
      double err = 0.0, size = 0.0;
      for (int k = 0; k < 4; ++k) {
        err = std::max(err, static_cast<double>(cv::norm(apply(H[a], lb.corners[k]) - mb.uv[k])));
        err = std::max(err, static_cast<double>(cv::norm(apply(H[b], la.corners[k]) - ma.uv[k])));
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
  if (pairs >= 3 && bad_pairs * 2 > pairs) {
    det.reason = std::to_string(bad_pairs) + " of " + std::to_string(pairs) +
                 " neighbouring marker pairs do not fit the layout of " + name +
                 ": is the board's size, marker size or layout (opencv / opencv_legacy) configured right?";
    return det;
  }
  std::set<int> dropped;
  for (const auto& [id, m] : seen)
    if (!agree.count(id)) dropped.insert(id);
  if (!dropped.empty())
    det.warnings.push_back("markers without a neighbour that confirms them (isolated, or not fitting the layout): " +
                           idRange(dropped) + "; not used");
  for (int id : dropped) seen.erase(id);
  det.markers = static_cast<int>(seen.size());

  // Start points of the corners, the directions of their edges and the window that holds only
  // their junction, in pixels.
  struct Start {
    int id;
    cv::Point2f uv;
    double a1, a2, clean_px;
    cv::Point2f predicted;  // by the local homography of the markers
  };
  std::vector<Start> starts;
  auto directions = [&](const cv::Mat& Hm, const Eigen::Vector2d& p, double step, Start* s) {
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
  };
  // A homography of the board plane from point pairs, robust (RANSAC) when there are enough of
  // them: one marker corner of the detector can be pixels off.
  auto robustHomography = [&](const std::vector<cv::Point2f>& b, const std::vector<cv::Point2f>& u, double tol_px) {
    if (b.size() >= 8) {
      const cv::Mat Hr = cv::findHomography(b, u, cv::RANSAC, tol_px);
      if (!Hr.empty()) return Hr;
    }
    return homography(b, u);
  };
  if (board.type == BoardType::kCharuco) {
    // Each chessboard corner touches two white squares (fewer at the edge): the homography of
    // their detected markers predicts it.
    std::map<std::pair<int, int>, int> square_marker;
    for (const auto& m : layout) {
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
        const BoardMarker& bm = layout[it->second - first];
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
      s.clean_px = clean * directions(Hm, P.head<2>(), board.square_size, &s);
      starts.push_back(s);
    }
  } else {
    const double clean = std::min(0.2 * board.square_size, board.tag_spacing * board.square_size);
    // Each tag's corners, as the detector found them.
    for (const auto& [id, m] : seen) {
      const BoardMarker& bm = layout[id - first];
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
        s.clean_px = clean * directions(Hm, bm.corners[k], board.square_size, &s);
        starts.push_back(s);
      }
    }
  }
  // Refinement: cornerSubPix in the clean window, then the edge-model fit; a corner too small,
  // at the border, or moved by the refinement beyond its clean window is left out.
  std::vector<cv::Point2f> pts;
  std::vector<Start> kept;
  int too_small = 0;
  for (const auto& s : starts) {
    const int h = static_cast<int>(std::floor(0.8 * s.clean_px));
    if (h < 3) {
      ++too_small;
      continue;
    }
    if (s.uv.x - h - 2 < 0 || s.uv.y - h - 2 < 0 || s.uv.x + h + 2 >= gray.cols || s.uv.y + h + 2 >= gray.rows) continue;
    kept.push_back(s);
    pts.push_back(s.uv);
  }
  if (too_small > 0)
    det.warnings.push_back(std::to_string(too_small) + " corners too small in the image to refine (their junction under 3 px): not used");
  std::vector<CornerHint> hints;
  std::vector<cv::Point2f> before = pts;
  // cornerSubPix once per window size (it refines each corner on its own; a call per corner
  // cost its set-up 144 times a frame).
  {
    std::map<int, std::vector<size_t>> by_window;
    for (size_t i = 0; i < kept.size(); ++i)
      by_window[std::min(15, static_cast<int>(std::floor(0.8 * kept[i].clean_px)))].push_back(i);
    for (const auto& [h, idx] : by_window) {
      std::vector<cv::Point2f> group;
      for (const size_t i : idx) group.push_back(pts[i]);
      cv::cornerSubPix(gray, group, cv::Size(h, h), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
      for (size_t j = 0; j < idx.size(); ++j) pts[idx[j]] = group[j];
    }
  }
  // Each corner's two lines (the board's x and y through it) as the lens bends them, from its
  // refined neighbours on that line, as a checkerboard's grid gives them (the edge model with
  // straight edges put the corners of a distorted view up to 0.002 px off, the same in every
  // frame of a pose): the parabola through the nearest neighbour on either side within 2.5
  // squares; a corner with one side only takes its neighbour's; none: straight.
  std::vector<double> curvature[2] = {std::vector<double>(kept.size(), 0.0), std::vector<double>(kept.size(), 0.0)};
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
            detail::parabolaCurvature(pts[line[j - 1].second], pts[line[j].second], pts[line[j + 1].second]);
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
  for (size_t i = 0; i < kept.size(); ++i) {
    const int h = std::min(15, static_cast<int>(std::floor(0.8 * kept[i].clean_px)));
    CornerHint hint{pts[i], kept[i].a1, kept[i].a2, std::min(7, h)};
    hint.curvature1 = curvature[0][i];
    hint.curvature2 = curvature[1][i];
    hints.push_back(hint);
  }
  std::vector<RefinedCorner> refined;
  if (options.refinement == CornerRefinement::kEdgeModel) refined = refineCornersEdgeModel(gray, hints);
  std::vector<double> sigmas;
  for (const auto& rc : refined)
    if (rc.converged) sigmas.push_back(rc.sigma);
  double fallback = 0.1;
  if (!sigmas.empty()) {
    std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
    fallback = 3.0 * sigmas[sigmas.size() / 2];
  }
  std::vector<std::pair<int, size_t>> order;
  int moved = 0;
  std::vector<Eigen::Vector2d> uv(kept.size());
  for (size_t i = 0; i < kept.size(); ++i) {
    uv[i] = refined.empty() ? Eigen::Vector2d(pts[i].x, pts[i].y) : refined[i].uv;
    const double shift = (uv[i] - Eigen::Vector2d(kept[i].predicted.x, kept[i].predicted.y)).norm();
    if (shift > 0.75 * kept[i].clean_px) {
      ++moved;
      continue;
    }
    order.emplace_back(kept[i].id, i);
  }
  if (moved > 0)
    det.warnings.push_back(std::to_string(moved) + " corners refined to more than 3/4 of their junction's clean radius from where the markers put them: not used");
  // The corners near one line (in board coordinates): why the view is not used, else empty.
  auto lineReason = [&](const std::vector<int>& ids) -> std::string {
    const int m = static_cast<int>(ids.size());
    if (m == 0) return "";
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int id : ids) mean += board.cornerPosition(id).head<2>();
    mean /= m;
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    for (int id : ids) {
      const Eigen::Vector2d d = board.cornerPosition(id).head<2>() - mean;
      C += d * d.transpose();
    }
    C /= m;
    const double spread = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(C).eigenvalues()(0)));
    const double corner_pitch = board.type == BoardType::kAprilGrid ? 0.5 * (1.0 + board.tag_spacing) * board.square_size
                                                                    : board.square_size;
    if (spread >= options.min_line_spread * corner_pitch) return "";
    return "the " + std::to_string(m) + " corners of " + name + " in view lie near one line (spread " +
           std::to_string(spread / corner_pitch) + " corner pitches, at least " + std::to_string(options.min_line_spread) +
           " needed: detection.min_line_spread)";
  };
  // Corners on one line cannot be checked against their neighbours (below): such a view is
  // refused for that reason.
  std::string line_reason;
  if (static_cast<int>(order.size()) >= options.min_corners) {
    std::vector<int> ids;
    for (const auto& o : order) ids.push_back(o.first);
    line_reason = lineReason(ids);
  }
  // Local consistency (detail::consistentCorners): every corner must lie within 0.5 px of the
  // quadratic map fitted to its neighbours, or 1.5 % of the local corner pitch in pixels where
  // the board is large in the image (the quadratic's neglected terms grow with the patch; a
  // corner at another junction is off by a marker bit or more). A corner the refinement took to
  // another junction, or one without enough neighbours to be judged, is not used.
  {
    const double corner_pitch = board.type == BoardType::kAprilGrid ? 0.5 * (1.0 + board.tag_spacing) * board.square_size
                                                                     : board.square_size;
    const double clean_m = board.type == BoardType::kCharuco
                               ? 0.5 * (board.square_size - board.marker_size)
                               : std::min(0.2 * board.square_size, board.tag_spacing * board.square_size);
    std::vector<Eigen::Vector2d> P(order.size()), Q(order.size());
    std::vector<double> tol(order.size());
    for (size_t j = 0; j < order.size(); ++j) {
      P[j] = board.cornerPosition(order[j].first).head<2>();
      Q[j] = uv[order[j].second];
      const double pitch_px = kept[order[j].second].clean_px * corner_pitch;
      tol[j] = std::max(0.5, 0.015 * pitch_px / clean_m);
    }
    int off = 0, lone = 0;
    const std::vector<char> alive = detail::consistentCorners(P, Q, corner_pitch, tol, &off, &lone);
    if (off > 0)
      det.warnings.push_back(std::to_string(off) +
                             " corners off the local fit of their neighbours (by more than 0.5 px or 1.5 % of the corner pitch): not used");
    if (lone > 0)
      det.warnings.push_back(std::to_string(lone) +
                             " corners without 6 neighbours within 3 corner pitches to check them against: not used");
    if (off + lone > 0) {
      std::vector<std::pair<int, size_t>> kept_order;
      for (size_t j = 0; j < order.size(); ++j)
        if (alive[j]) kept_order.push_back(order[j]);
      order.swap(kept_order);
    }
  }
  std::sort(order.begin(), order.end());
  std::vector<cv::Point2f> final_pts;
  for (const auto& [id, i] : order) {
    det.ids.push_back(id);
    det.corners.push_back(uv[i]);
    final_pts.emplace_back(static_cast<float>(uv[i].x()), static_cast<float>(uv[i].y()));
    if (!refined.empty()) {
      det.corner_sigmas.push_back(refined[i].converged ? refined[i].sigma : fallback);
      det.refinement_failures += !refined[i].converged;
    }
  }
  // Enough corners, not near one line (in board coordinates).
  const int n = static_cast<int>(det.ids.size());
  if (n < options.min_corners) {
    det.reason = "only " + std::to_string(n) + " corners of " + name + " (" + std::to_string(det.markers) +
                 " markers) in view; at least " + std::to_string(options.min_corners) + " needed (detection.min_corners)";
    if (!line_reason.empty()) det.reason = line_reason;
    return det;
  }
  det.reason = lineReason(det.ids);
  if (!det.reason.empty()) return det;
  double min_spacing = 1e9;
  for (const auto& s : kept) min_spacing = std::min(min_spacing, s.clean_px / 0.3);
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
