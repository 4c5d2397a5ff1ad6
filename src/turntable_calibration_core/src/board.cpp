#include "turntable_calibration_core/board.h"

#include "aruco_dictionaries.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <mutex>

namespace turntable_calibration {

namespace detail {

const std::vector<std::string>& predefinedDictionaryNames() {
  static const std::vector<std::string> names = {
      "DICT_4X4_50",  "DICT_4X4_100", "DICT_4X4_250", "DICT_4X4_1000", "DICT_5X5_50",
      "DICT_5X5_100", "DICT_5X5_250", "DICT_5X5_1000", "DICT_6X6_50",  "DICT_6X6_100",
      "DICT_6X6_250", "DICT_6X6_1000", "DICT_7X7_50",  "DICT_7X7_100", "DICT_7X7_250",
      "DICT_7X7_1000", "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9",
      "DICT_APRILTAG_36h10", "DICT_APRILTAG_36h11"};
  return names;
}

cv::Ptr<cv::aruco::Dictionary> predefinedDictionary(const std::string& name) {
  const auto& names = predefinedDictionaryNames();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) return nullptr;
  // The names are listed in the order of cv::aruco::PREDEFINED_DICTIONARY_NAME. Each is built
  // once (OpenCV builds it from its byte table on every call: ~1 ms for the large ones, paid per
  // frame otherwise) and shared read-only by every detection thread.
  static std::mutex mutex;
  static std::map<std::string, cv::Ptr<cv::aruco::Dictionary>> built;
  std::lock_guard<std::mutex> lock(mutex);
  auto& d = built[name];
  if (!d) d = cv::aruco::getPredefinedDictionary(static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(it - names.begin()));
  return d;
}

}  // namespace detail

std::string boardTypeName(BoardType type) {
  switch (type) {
    case BoardType::kCharuco: return "charuco";
    case BoardType::kAprilGrid: return "aprilgrid";
    case BoardType::kCheckerboard:
    default: return "checkerboard";
  }
}

BoardSpec BoardSpec::checkerboard(int inner_cols, int inner_rows, double square_size) {
  BoardSpec b;
  b.cols = inner_cols;
  b.rows = inner_rows;
  b.square_size = square_size;
  b.validate();
  return b;
}

BoardSpec BoardSpec::charuco(int squares_x, int squares_y, double square_size, double marker_size,
                             const std::string& dictionary, CharucoLayout layout, int first_marker_id) {
  BoardSpec b;
  b.type = BoardType::kCharuco;
  b.cols = squares_x - 1;
  b.rows = squares_y - 1;
  b.square_size = square_size;
  b.marker_size = marker_size;
  b.dictionary = dictionary;
  b.layout = layout;
  b.first_marker_id = first_marker_id;
  b.validate();
  return b;
}

BoardSpec BoardSpec::aprilgrid(int tag_cols, int tag_rows, double tag_size, double tag_spacing) {
  BoardSpec b;
  b.type = BoardType::kAprilGrid;
  b.cols = 2 * tag_cols;
  b.rows = 2 * tag_rows;
  b.square_size = tag_size;
  b.tag_spacing = tag_spacing;
  b.validate();
  return b;
}

double BoardSpec::patternMinX() const {
  if (type == BoardType::kCharuco) return 0.0;
  if (type == BoardType::kAprilGrid) return -tag_spacing * square_size;
  return -square_size;
}
double BoardSpec::patternMaxX() const {
  if (type == BoardType::kCharuco) return unitsX() * square_size;
  if (type == BoardType::kAprilGrid) return unitsX() * (1.0 + tag_spacing) * square_size;
  return cols * square_size;
}
double BoardSpec::patternMinY() const {
  if (type == BoardType::kCharuco) return 0.0;
  if (type == BoardType::kAprilGrid) return -unitsY() * (1.0 + tag_spacing) * square_size;
  return -square_size;
}
double BoardSpec::patternMaxY() const {
  if (type == BoardType::kCharuco) return unitsY() * square_size;
  if (type == BoardType::kAprilGrid) return tag_spacing * square_size;
  return rows * square_size;
}

int BoardSpec::markerDataBits() const {
  if (type == BoardType::kAprilGrid) return 6;
  if (type != BoardType::kCharuco) return 0;
  const auto d = detail::predefinedDictionary(dictionary);
  return d ? d->markerSize : 0;
}

std::vector<BoardMarker> BoardSpec::markers() const {
  std::vector<BoardMarker> out;
  if (type == BoardType::kCharuco) {
    const double d = 0.5 * (square_size - marker_size);
    for (int y = 0; y < unitsY(); ++y)
      for (int x = 0; x < unitsX(); ++x) {
        if (charucoSquareIsBlack(x, y)) continue;
        BoardMarker m;
        m.id = first_marker_id + static_cast<int>(out.size());
        const Eigen::Vector2d tl(x * square_size + d, y * square_size + d);
        m.corners = {tl, tl + Eigen::Vector2d(marker_size, 0), tl + Eigen::Vector2d(marker_size, marker_size),
                     tl + Eigen::Vector2d(0, marker_size)};
        out.push_back(m);
      }
  } else if (type == BoardType::kAprilGrid) {
    // Kalibr's generator prints each tag as its code matrix turned 180° from OpenCV's drawing
    // of the same tag36h11 code, so the corner OpenCV calls top-left is the print's bottom-right.
    const double T = square_size, pitch = (1.0 + tag_spacing) * T;
    for (int t = 0; t < numMarkers(); ++t) {
      const int tr = t / unitsX(), tc = t % unitsX();
      const double x0 = tc * pitch, ytop = -(tr * pitch + T);  // the tag's top-left on the print (ours)
      BoardMarker m;
      m.id = t;
      m.corners = {Eigen::Vector2d(x0 + T, ytop + T), Eigen::Vector2d(x0, ytop + T), Eigen::Vector2d(x0, ytop),
                   Eigen::Vector2d(x0 + T, ytop)};
      const int base = tr * 2 * cols + tc * 2;
      m.corner_ids = {base + 1, base, base + cols, base + cols + 1};
      out.push_back(m);
    }
  }
  return out;
}

std::string BoardSpec::describe() const {
  char buf[256];
  if (type == BoardType::kCharuco)
    std::snprintf(buf, sizeof buf, "charuco %dx%d squares of %.1f mm, %s markers of %.1f mm (ids %d..%d%s)",
                  unitsX(), unitsY(), square_size * 1e3, dictionary.c_str(), marker_size * 1e3, first_marker_id,
                  first_marker_id + numMarkers() - 1, layout == CharucoLayout::kOpenCVLegacy ? ", legacy layout" : "");
  else if (type == BoardType::kAprilGrid)
    std::snprintf(buf, sizeof buf, "aprilgrid %dx%d tag36h11 tags of %.1f mm, spacing %.3g", unitsX(), unitsY(),
                  square_size * 1e3, tag_spacing);
  else
    std::snprintf(buf, sizeof buf, "checkerboard %dx%d inner corners of %.1f mm", cols, rows, square_size * 1e3);
  return buf;
}

void BoardSpec::validate(const std::string& where) const {
  if (!(square_size > 0.0) || !std::isfinite(square_size))
    throw BoardSizeError(where + ": " + std::string(type == BoardType::kAprilGrid ? "tag_size" : "square_size") +
                         " must be a positive number of metres");
  if (type == BoardType::kCheckerboard) {
    if (cols < 3 || rows < 3)
      throw BoardSizeError(where + ": inner_corners must be at least 3 x 3, got " + std::to_string(cols) + " x " +
                           std::to_string(rows));
    if (cols == rows || (cols + rows) % 2 == 0)
      throw BoardSizeError(where + ": a " + std::to_string(cols) + " x " + std::to_string(rows) +
                           " board is symmetric, so its corner order is ambiguous; use one even "
                           "and one odd count of inner corners (e.g. 9 x 6)");
    return;
  }
  if (type == BoardType::kCharuco) {
    if (cols < 2 || rows < 2 || cols > 200 || rows > 200)
      throw BoardSizeError(where + ": a ChArUco board needs 3 to 201 squares along each side, got " +
                           std::to_string(cols + 1) + " x " + std::to_string(rows + 1));
    if (!(marker_size > 0.0) || !(marker_size < square_size))
      throw BoardSizeError(where + ": marker_size must be positive and smaller than square_size (" +
                           std::to_string(square_size) + " m), got " + std::to_string(marker_size));
    const auto d = detail::predefinedDictionary(dictionary);
    if (!d) {
      std::string known;
      for (const auto& n : detail::predefinedDictionaryNames()) known += (known.empty() ? "" : ", ") + n;
      throw BoardSizeError(where + ": unknown dictionary '" + dictionary + "' (OpenCV's predefined: " + known + ")");
    }
    if (first_marker_id < 0 || first_marker_id + numMarkers() > d->bytesList.rows)
      throw BoardSizeError(where + ": the board's " + std::to_string(numMarkers()) + " markers from id " +
                           std::to_string(first_marker_id) + " do not fit in " + dictionary + " (" +
                           std::to_string(d->bytesList.rows) + " markers)");
    return;
  }
  if (type == BoardType::kAprilGrid) {
    if (cols < 2 || rows < 2 || cols % 2 || rows % 2 || cols > 400 || rows > 400)
      throw BoardSizeError(where + ": an AprilGrid needs 1 to 200 tags along each side (tagCols, tagRows)");
    if (!(tag_spacing > 0.0) || tag_spacing > 1.0)
      throw BoardSizeError(where + ": tag_spacing (Kalibr's tagSpacing, the gap as a fraction of the tag size) must be in (0, 1], got " +
                           std::to_string(tag_spacing));
    if (numMarkers() > 587)
      throw BoardSizeError(where + ": " + std::to_string(numMarkers()) + " tags, but tag36h11 has 587");
    return;
  }
  throw BoardSizeError(where + ": unknown board type");
}

// ---------------------------------------------------------------------------------------------
BoardPattern::BoardPattern(const BoardSpec& board) : board_(board) {
  board_.validate();
  const double s = board.square_size;
  auto finish = [](std::vector<double>* e) {
    std::sort(e->begin(), e->end());
    e->erase(std::unique(e->begin(), e->end(), [](double a, double b) { return std::abs(a - b) < 1e-12; }), e->end());
  };
  if (board.type == BoardType::kCheckerboard) {
    for (int i = -1; i <= board.cols; ++i) edges_x_.push_back(i * s);
    for (int i = -1; i <= board.rows; ++i) edges_y_.push_back(i * s);
    return;
  }
  markers_ = board.markers();
  const auto dict = detail::predefinedDictionary(board.markerDictionary());
  const int n = board.markerDataBits();
  for (const auto& m : markers_) {
    cv::Mat bits = cv::aruco::Dictionary::getBitsFromByteList(dict->bytesList.rowRange(m.id, m.id + 1), n);
    bits_.emplace_back(bits.begin<unsigned char>(), bits.end<unsigned char>());
  }
  const int nb = n + 2 * board.markerBorderBits();
  if (board.type == BoardType::kCharuco) {
    // The marker of each white square: white squares counted row-major from the top.
    for (int y = 0, k = 0; y < board.unitsY(); ++y)
      for (int x = 0; x < board.unitsX(); ++x) square_marker_.push_back(board.charucoSquareIsBlack(x, y) ? -1 : k++);
    const double d = 0.5 * (s - board.marker_size), bit = board.marker_size / nb;
    auto axis = [&](int units, std::vector<double>* e) {
      for (int i = 0; i < units; ++i) {
        e->push_back(i * s);
        for (int k = 0; k <= nb; ++k) e->push_back(i * s + d + k * bit);
      }
      e->push_back(units * s);
      finish(e);
    };
    axis(board.unitsX(), &edges_x_);
    axis(board.unitsY(), &edges_y_);
    return;
  }
  // AprilGrid, in Kalibr's coordinates (y up); ours has y negated.
  const double T = s, pitch = (1.0 + board.tag_spacing) * T, bit = T / nb;
  auto axis = [&](int units, double sign, std::vector<double>* e) {
    for (int i = 0; i < units; ++i) {
      e->push_back(sign * (i * pitch - board.tag_spacing * T));
      for (int k = 0; k <= nb; ++k) e->push_back(sign * (i * pitch + k * bit));
    }
    e->push_back(sign * (units * pitch));
    finish(e);
  };
  axis(board.unitsX(), 1.0, &edges_x_);
  axis(board.unitsY(), -1.0, &edges_y_);
}

int BoardPattern::cellOf(const std::vector<double>& edges, double v) {
  if (v < edges.front()) return -1;
  if (v >= edges.back()) return static_cast<int>(edges.size()) - 1;
  return static_cast<int>(std::upper_bound(edges.begin(), edges.end(), v) - edges.begin()) - 1;
}

bool BoardPattern::cellIsBlack(int ix, int iy) const {
  if (ix < 0 || iy < 0 || ix + 1 >= static_cast<int>(edges_x_.size()) || iy + 1 >= static_cast<int>(edges_y_.size()))
    return false;
  return isBlack(0.5 * (edges_x_[ix] + edges_x_[ix + 1]), 0.5 * (edges_y_[iy] + edges_y_[iy + 1]));
}

bool BoardPattern::isBlack(double x, double y) const {
  const BoardSpec& b = board_;
  if (x < b.patternMinX() || x >= b.patternMaxX() || y < b.patternMinY() || y >= b.patternMaxY()) return false;
  const double s = b.square_size;
  const int n = b.markerDataBits(), border = b.markerBorderBits(), nb = n + 2 * border;
  if (b.type == BoardType::kCheckerboard) {
    return BoardSpec::isBlackSquare(static_cast<int>(std::floor(y / s)), static_cast<int>(std::floor(x / s)));
  }
  if (b.type == BoardType::kCharuco) {
    const int sx = std::clamp(static_cast<int>(std::floor(x / s)), 0, b.unitsX() - 1);
    const int sy = std::clamp(static_cast<int>(std::floor(y / s)), 0, b.unitsY() - 1);
    if (b.charucoSquareIsBlack(sx, sy)) return true;
    const int index = square_marker_[sy * b.unitsX() + sx];
    const double d = 0.5 * (s - b.marker_size), bit = b.marker_size / nb;
    const double lx = x - (sx * s + d), ly = y - (sy * s + d);
    if (lx < 0 || ly < 0 || lx >= b.marker_size || ly >= b.marker_size) return false;
    const int j = std::min(nb - 1, static_cast<int>(lx / bit)), i = std::min(nb - 1, static_cast<int>(ly / bit));
    if (i < border || j < border || i >= nb - border || j >= nb - border) return true;
    return bits_[index][(i - border) * n + (j - border)] == 0;
  }
  // AprilGrid (Kalibr's coordinates: y up).
  const double T = s, pitch = (1.0 + b.tag_spacing) * T;
  const double xk = x, yk = -y;
  const int tc = static_cast<int>(std::floor(xk / pitch)), tr = static_cast<int>(std::floor(yk / pitch));
  const double u = xk - tc * pitch, v = yk - tr * pitch;
  const bool in_col = u < T && tc >= 0 && tc < b.unitsX(), in_row = v < T && tr >= 0 && tr < b.unitsY();
  if (!in_col && !in_row) return true;   // a gap crossing: the black square
  if (!in_col || !in_row) return false;  // a gap beside a tag
  const double bit = T / nb;
  const int j = std::min(nb - 1, static_cast<int>(u / bit)), i = std::min(nb - 1, static_cast<int>((T - v) / bit));
  if (i < border || j < border || i >= nb - border || j >= nb - border) return true;
  // The print shows OpenCV's drawing of the tag turned 180° (Kalibr's generator).
  const int pi = n - 1 - (i - border), pj = n - 1 - (j - border);
  return bits_[tr * b.unitsX() + tc][pi * n + pj] == 0;
}

}  // namespace turntable_calibration
