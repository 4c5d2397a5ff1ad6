#include "turntable_calibration_core/detection.h"

#include "detection_internal.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace turntable_calibration {

cv::Mat toGray8(const cv::Mat& image) {
  if (image.empty()) return cv::Mat();
  cv::Mat src = image;
  if (image.depth() == CV_16U) {
    double mx = 0.0;
    cv::minMaxLoc(image.reshape(1), nullptr, &mx);
    image.convertTo(src, CV_8U, mx > 0 ? 255.0 / mx : 1.0);
  } else if (image.depth() != CV_8U) {
    cv::normalize(image, src, 0, 255, cv::NORM_MINMAX, CV_8U);
  }
  cv::Mat gray;
  if (src.channels() == 1)
    gray = src;
  else if (src.channels() == 3)
    cv::cvtColor(src, gray, cv::COLOR_BGR2GRAY);
  else if (src.channels() == 4)
    cv::cvtColor(src, gray, cv::COLOR_BGRA2GRAY);
  else
    return cv::Mat();
  return gray;
}

namespace detail {

double fallbackSigma(const std::vector<RefinedCorner>& refined) {
  std::vector<double> sigmas;
  for (const auto& rc : refined)
    if (rc.converged) sigmas.push_back(rc.sigma);
  double fallback = 0.1;
  if (!sigmas.empty()) {
    std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
    fallback = 3.0 * sigmas[sigmas.size() / 2];
  }
  return fallback;
}

std::string contrastRefusal(const cv::Mat& gray, double min_contrast) {
  // The means of 8x8 blocks, by three halvings (OpenCV's fast path for a factor of 2: one
  // reduction by 8 cost ~9 M instructions a 1080p frame, 4 % of an AprilGrid detection).
  cv::Mat small = gray;
  for (int i = 0; i < 3 && small.cols >= 2 && small.rows >= 2; ++i)
    cv::resize(small, small, cv::Size(small.cols / 2, small.rows / 2), 0, 0, cv::INTER_AREA);
  const size_t n = small.total();
  if (n == 0) return "image too small";
  // The 1st and 99th percentiles of the grey levels (the sorted values at n/100 and 99n/100),
  // from their histogram.
  size_t hist[256] = {0};
  for (int y = 0; y < small.rows; ++y) {
    const uchar* row = small.ptr<uchar>(y);
    for (int x = 0; x < small.cols; ++x) ++hist[row[x]];
  }
  auto at = [&](size_t idx) {
    size_t cum = 0;
    for (int g = 0; g < 256; ++g)
      if ((cum += hist[g]) > idx) return static_cast<double>(g);
    return 255.0;
  };
  const double p1 = at(n / 100), p99 = at(n * 99 / 100);
  if (p99 - p1 < min_contrast)
    return "image too dark or without contrast (grey levels " + std::to_string(int(p1)) + ".." +
           std::to_string(int(p99)) + ")";
  return "";
}

int countXJunctions(const cv::Mat& gray, int enough) {
  // Where two blurred edges cross, I = a + b·E(x')·E(y') (x', y' along the edges, E the blurred
  // step, ±1), the grey levels have a saddle: −det(Hessian) = Ixy² − Ixx·Iyy is Ixy² = (2b·g(0)²)²
  // at its centre, g the blur's Gaussian (b/(π σ²)); along a straight edge it is 0 (one
  // curvature), on a blob negative. A junction counts (a local maximum of Ixy² − Ixx·Iyy over
  // 5x5 px) where |Ixy| is at least
  //  - a quarter of a junction's spanning the image's 1st-99th percentile grey levels under a blur
  //    of 2.5 px (5 px at full size on a 1080p frame's 960-px search copy; the corner of a lone
  //    patch gives half of an X-junction's), and
  //  - 20x the median |Ixy| of the image (its noise: the flat parts hold most pixels).
  // Measured on benchmark_core-style renders (960-px copy, after a 1-px Gaussian): the 54
  // junctions of a 9x6 board 31-47 (2 px of defocus: the least), the threshold 1.1-1.6, a frame
  // without a board: noise maxima up to 0.5.
  cv::Mat f;
  gray.convertTo(f, CV_32F);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 1.0);
  cv::Mat ixx, iyy, ixy;
  cv::Sobel(f, ixx, CV_32F, 2, 0, 3, 0.25);  // the 3x3 kernels' gain of 4 taken out
  cv::Sobel(f, iyy, CV_32F, 0, 2, 3, 0.25);
  cv::Sobel(f, ixy, CV_32F, 1, 1, 3, 0.25);
  const cv::Mat s = ixy.mul(ixy) - ixx.mul(iyy);
  size_t hist[256] = {0};
  std::vector<float> abs_ixy;
  for (int y = 0; y < gray.rows; y += 3) {
    const uchar* row = gray.ptr<uchar>(y);
    const float* d = ixy.ptr<float>(y);
    for (int x = 0; x < gray.cols; x += 3) {
      ++hist[row[x]];
      abs_ixy.push_back(std::abs(d[x]));
    }
  }
  if (abs_ixy.empty()) return 0;
  const size_t total = abs_ixy.size();
  auto at = [&](size_t idx) {
    size_t cum = 0;
    for (int g = 0; g < 256; ++g)
      if ((cum += hist[g]) > idx) return static_cast<double>(g);
    return 255.0;
  };
  const double range = at(total * 99 / 100) - at(total / 100);
  std::nth_element(abs_ixy.begin(), abs_ixy.begin() + total / 2, abs_ixy.end());
  const double sigma = 2.5;
  const double t = std::max(0.25 * range / (2.0 * M_PI * sigma * sigma), 20.0 * abs_ixy[total / 2]);
  const float threshold = static_cast<float>(t * t);
  // An X-junction's four sectors alternate light and dark around it; the corner of a patch (one
  // sector of another level) and an edge change only twice: 16 points on a circle of 2.5 px
  // (inside the smallest squares the search finds, ~6 px here), their levels against the mean
  // of the circle, those within a quarter of the circle's range of it left out.
  constexpr int kRing = 16;
  constexpr double kRadius = 2.5;
  int n = 0;
  for (int y = 4; y + 4 < s.rows; ++y) {
    const float* sr = s.ptr<float>(y);
    for (int x = 4; x + 4 < s.cols; ++x) {
      if (!(sr[x] >= threshold)) continue;
      bool peak = true;  // the largest of its 5x5 neighbourhood
      for (int dy = -2; dy <= 2 && peak; ++dy) {
        const float* nr = s.ptr<float>(y + dy);
        for (int dx = -2; dx <= 2; ++dx)
          if (nr[x + dx] > sr[x]) {
            peak = false;
            break;
          }
      }
      if (!peak) continue;
      double v[kRing], lo = 1e30, hi = -1e30, mean = 0.0;
      for (int k = 0; k < kRing; ++k) {
        const double a = 2.0 * M_PI * k / kRing, px = x + kRadius * std::cos(a), py = y + kRadius * std::sin(a);
        const int x0 = static_cast<int>(std::floor(px)), y0 = static_cast<int>(std::floor(py));
        const double fx = px - x0, fy = py - y0;
        const float* r0 = f.ptr<float>(y0);
        const float* r1 = f.ptr<float>(y0 + 1);
        v[k] = (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
        lo = std::min(lo, v[k]);
        hi = std::max(hi, v[k]);
        mean += v[k] / kRing;
      }
      const double dead = 0.25 * (hi - lo);
      int changes = 0, last = 0, first = 0;
      for (int k = 0; k < kRing; ++k) {
        const int sign = v[k] > mean + dead ? 1 : v[k] < mean - dead ? -1 : 0;
        if (sign == 0) continue;
        if (first == 0) first = sign;
        if (last != 0 && sign != last) ++changes;
        last = sign;
      }
      if (last != 0 && first != last) ++changes;  // around the circle
      if (changes == 4 && ++n >= enough) return n;
    }
  }
  return n;
}

double cornerSharpness(const cv::Mat& gray, const std::vector<cv::Point2f>& corners, double min_spacing) {
  cv::Mat gx, gy;
  const int half = std::clamp(static_cast<int>(0.15 * min_spacing), 2, 8);
  double sum = 0.0;
  int n = 0;
  for (const auto& p : corners) {
    const int x = static_cast<int>(std::round(p.x)), y = static_cast<int>(std::round(p.y));
    if (x - half - 1 < 0 || y - half - 1 < 0 || x + half + 1 >= gray.cols || y + half + 1 >= gray.rows) continue;
    cv::Mat roi = gray(cv::Rect(x - half - 1, y - half - 1, 2 * half + 3, 2 * half + 3));
    cv::Sobel(roi, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
    cv::Sobel(roi, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
    cv::Mat mag;
    cv::magnitude(gx, gy, mag);
    double mx = 0.0;
    cv::minMaxLoc(mag, nullptr, &mx);
    sum += mx;
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

std::vector<char> consistentCorners(const std::vector<Eigen::Vector2d>& board_xy, const std::vector<Eigen::Vector2d>& uv,
                                    double pitch, const std::vector<double>& tol, int* dropped_off, int* unjudged) {
  const size_t n = board_xy.size();
  std::vector<char> alive(n, 1);
  // Neighbours within 3.05 pitches, with their distance in pitches.
  std::vector<std::vector<std::pair<size_t, double>>> near(n);
  for (size_t j = 0; j < n; ++j)
    for (size_t k = j + 1; k < n; ++k) {
      const double d = (board_xy[k] - board_xy[j]).norm() / pitch;
      if (d > 3.05) continue;
      near[j].emplace_back(k, d);
      near[k].emplace_back(j, d);
    }
  // The corner's distance from the prediction of its live neighbours, in units of its
  // tolerance (twice tol[j] on the wider patch: the quadratic's neglected terms grow with it,
  // and a lens bends the rows most where the neighbours are few, at the image corners); -1 when
  // too few.
  auto residual = [&](size_t j) {
    std::vector<size_t> nb;
    double t = tol[j];
    for (const double radius : {2.05, 3.05}) {
      nb.clear();
      for (const auto& [k, d] : near[j])
        if (alive[k] && d <= radius) nb.push_back(k);
      if (nb.size() >= 8) break;
      t = 2.0 * tol[j];
    }
    if (nb.size() < 6) return -1.0;
    Eigen::MatrixXd A(nb.size(), 6);
    Eigen::MatrixXd Y(nb.size(), 2);
    for (size_t r = 0; r < nb.size(); ++r) {
      const Eigen::Vector2d d = (board_xy[nb[r]] - board_xy[j]) / pitch;
      A.row(r) << 1.0, d.x(), d.y(), d.x() * d.x(), d.x() * d.y(), d.y() * d.y();
      Y.row(r) = uv[nb[r]].transpose();
    }
    const Eigen::MatrixXd coef = A.colPivHouseholderQr().solve(Y);
    const double quadratic = (coef.row(0).transpose() - uv[j]).norm() / t;  // the model at d = 0
    if (quadratic <= 1.0) return quadratic;
    // Beyond it: the homography of the same neighbours, exact for perspective, which a quadratic
    // extrapolated to a corner at the board's edge of a strongly tilted view is not (OpenCV's
    // left02.jpg: 2-5 px off at the edge squares of 28 px); a corner must be off both.
    std::vector<cv::Point2f> from, to;
    for (const size_t k : nb) {
      from.emplace_back(static_cast<float>(board_xy[k].x()), static_cast<float>(board_xy[k].y()));
      to.emplace_back(static_cast<float>(uv[k].x()), static_cast<float>(uv[k].y()));
    }
    const cv::Mat H = cv::findHomography(from, to, 0);
    if (H.empty()) return quadratic;
    std::vector<cv::Point2f> q{cv::Point2f(static_cast<float>(board_xy[j].x()), static_cast<float>(board_xy[j].y()))}, out;
    cv::perspectiveTransform(q, out, H);
    return std::min(quadratic, (Eigen::Vector2d(out[0].x, out[0].y) - uv[j]).norm() / t);
  };
  std::vector<double> res(n);
  for (size_t j = 0; j < n; ++j) res[j] = residual(j);
  int off = 0, lone = 0;
  for (;;) {
    double worst = 1.0;
    size_t wj = n;
    for (size_t j = 0; j < n; ++j)
      if (alive[j] && res[j] >= 0 && res[j] > worst) {
        worst = res[j];
        wj = j;
      }
    if (wj == n) break;
    alive[wj] = 0;
    ++off;
    for (const auto& [k, d] : near[wj])
      if (alive[k]) res[k] = residual(k);
  }
  // Corners left without enough neighbours to be judged (isolated, or their neighbours dropped).
  for (size_t j = 0; j < n; ++j)
    if (alive[j] && res[j] < 0) {
      alive[j] = 0;
      ++lone;
    }
  if (dropped_off) *dropped_off = off;
  if (unjudged) *unjudged = lone;
  return alive;
}

}  // namespace detail

namespace {

// Mean grey level in a small disc around a point given in board-cell coordinates.
double sampleCell(const cv::Mat& gray, const std::vector<cv::Point2f>& c, int cols, int rows,
                  double bc, double br) {
  // Bilinear map from board coordinates (col, row) to the image using the nearest grid cell,
  // extrapolating outside the grid from the border cell.
  int c0 = std::clamp(static_cast<int>(std::floor(bc)), 0, cols - 2);
  int r0 = std::clamp(static_cast<int>(std::floor(br)), 0, rows - 2);
  const double fc = bc - c0, fr = br - r0;
  const cv::Point2f p00 = c[r0 * cols + c0], p01 = c[r0 * cols + c0 + 1];
  const cv::Point2f p10 = c[(r0 + 1) * cols + c0], p11 = c[(r0 + 1) * cols + c0 + 1];
  const cv::Point2f p = (1 - fr) * ((1 - fc) * p00 + fc * p01) + fr * ((1 - fc) * p10 + fc * p11);
  const double cell = std::max(2.0, 0.15 * cv::norm(p01 - p00));
  const int x0 = static_cast<int>(std::round(p.x - cell)), x1 = static_cast<int>(std::round(p.x + cell));
  const int y0 = static_cast<int>(std::round(p.y - cell)), y1 = static_cast<int>(std::round(p.y + cell));
  if (x0 < 0 || y0 < 0 || x1 >= gray.cols || y1 >= gray.rows) return -1.0;
  return cv::mean(gray(cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1)))[0];
}

void reverseRows(std::vector<cv::Point2f>* c, int cols, int rows) {
  for (int r = 0; r < rows / 2; ++r)
    for (int k = 0; k < cols; ++k) std::swap((*c)[r * cols + k], (*c)[(rows - 1 - r) * cols + k]);
}

// One rung of the checkerboard search ladder: the finder, its flags and the search copy's scale.
struct Rung {
  bool sb;
  int flags;
  double scale;
};

// The search ladder, cheapest first (benchmark_core --section corners prints the times):
//  1. findChessboardCorners with global thresholds and the fast check on the search copy
//     (960 px by default: 2-7 ms, finds boards of squares down to ~25 px at full size);
//  2. the same at twice that resolution (up to full size) for smaller boards (~10 ms);
//  3. the same with adaptive thresholds (uneven light) on a copy of half the search size;
//  4. findChessboardCornersSB on that copy, then on the search copy (30-130 ms).
// Adaptive thresholds only on the small copy: given a checkerboard of another size than
// configured they cost 0.1 s at 480 px, 0.5 s at 640 px and over a minute at 960 px
// (OpenCV 4.6), where global thresholds give up within 8-23 ms at 960 px and ~45 ms at full size.
// A search whose corners do not fit a smooth grid (a corner at another junction) goes on to
// the next rung.
std::vector<Rung> searchLadder(const DetectionOptions& options, int longer, double scale0) {
  std::vector<Rung> ladder;
  const double coarse = std::min(2.0 * scale0, std::max(1.0, longer / 240.0));
  const int global = cv::CALIB_CB_FAST_CHECK;
  const int adaptive = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  auto sb = [&](double sc) {
    ladder.push_back({true, cv::CALIB_CB_NORMALIZE_IMAGE | (sc > 1.0 ? 0 : cv::CALIB_CB_ACCURACY), sc});
  };
  if (options.fallback_classic && options.classic_first) {
    ladder.push_back({false, global, scale0});
    if (scale0 > 1.5) ladder.push_back({false, global, std::max(1.0, scale0 / 2.0)});
    ladder.push_back({false, adaptive, coarse});
  }
  if (options.use_sector_based) {
    if (coarse > scale0) sb(coarse);
    sb(scale0);
  }
  if (options.fallback_classic && !options.classic_first) ladder.push_back({false, adaptive, coarse});
  return ladder;
}

// The copy of the image the ladder searched last, and its scale (0: none yet).
struct SearchCopy {
  cv::Mat image;
  double scale = 0.0;
};

// Before the rungs after the first (the expensive ones: 100-1000 ms where no board is, the
// SB search the most): the search copy must hold at least 3/4 as many X-junctions as the
// board has corners (detail::countXJunctions), else there is no such board in view — no board
// at all, or only one with fewer corners. (Measured on benchmark_core's renders, 9x6 and
// 11x8 boards near, far, tilted, vignetted, defocused by 2 and 4 px: 85-89 junctions of
// 88, 53-54 of 54; a frame without a board 0, random clutter 8.) Why not, else empty.
std::string junctionRefusal(const cv::Mat& gray, const BoardSpec& board, const SearchCopy& last, double scale0) {
  cv::Mat copy = last.scale == scale0 ? last.image : gray;  // the first rung's search copy
  if (last.scale != scale0 && scale0 > 1.0) cv::resize(gray, copy, cv::Size(), 1.0 / scale0, 1.0 / scale0, cv::INTER_AREA);
  const int needed = (3 * board.numCorners() + 3) / 4;
  const int junctions = detail::countXJunctions(copy, needed);
  if (junctions >= needed) return "";
  return "no " + std::to_string(board.cols) + "x" + std::to_string(board.rows) +
         " checkerboard found: " + std::to_string(junctions) + " X-junctions in the image, at least " +
         std::to_string(needed) + " needed (no board of this size in view: none, or only smaller ones)";
}

// One rung's search on its copy of the image (made when the scale changes): true when it found
// a grid of the board's size, its corners in the copy's pixels.
bool searchRung(const cv::Mat& gray, const BoardSpec& board, const Rung& rung, SearchCopy* copy,
                std::vector<cv::Point2f>* corners) {
  const double scale = rung.scale;
  if (scale != copy->scale) {
    copy->image = gray;
    if (scale > 1.0) cv::resize(gray, copy->image, cv::Size(), 1.0 / scale, 1.0 / scale, cv::INTER_AREA);
    copy->scale = scale;
  }
  const cv::Size pattern(board.cols, board.rows);
  corners->clear();
  const bool found = rung.sb ? cv::findChessboardCornersSB(copy->image, pattern, *corners, rung.flags)
                             : cv::findChessboardCorners(copy->image, pattern, *corners, rung.flags);
  return found && static_cast<int>(corners->size()) == board.numCorners();
}

// Corners of a copy reduced by `scale` back to full-resolution coordinates (pixel centres at integers).
void toFullResolution(double scale, std::vector<cv::Point2f>* corners) {
  if (scale > 1.0)
    for (auto& p : *corners) p = cv::Point2f((p.x + 0.5f) * scale - 0.5f, (p.y + 0.5f) * scale - 0.5f);
}

// The smallest distance between neighbouring corners along the rows and columns of the grid (px).
double minCornerSpacing(const std::vector<cv::Point2f>& corners, const BoardSpec& board) {
  double min_spacing = 1e9;
  for (int r = 0; r < board.rows; ++r)
    for (int c = 0; c + 1 < board.cols; ++c)
      min_spacing = std::min(min_spacing, static_cast<double>(cv::norm(corners[r * board.cols + c + 1] - corners[r * board.cols + c])));
  for (int r = 0; r + 1 < board.rows; ++r)
    for (int c = 0; c < board.cols; ++c)
      min_spacing = std::min(min_spacing, static_cast<double>(cv::norm(corners[(r + 1) * board.cols + c] - corners[r * board.cols + c])));
  return min_spacing;
}

// cornerSubPix at full resolution, in a window of 0.3 of the smallest square (the SB search's
// own corners at full size are kept as they are).
void refineAtFullResolution(const cv::Mat& gray, const DetectionOptions& options, const Rung& rung, double min_spacing,
                            std::vector<cv::Point2f>* corners) {
  if (rung.sb && rung.scale <= 1.0) return;
  const int win = options.refine_half_window > 0 ? options.refine_half_window
                                                 : std::clamp(static_cast<int>(0.3 * min_spacing), 2, 15);
  cv::cornerSubPix(gray, *corners, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
}

// Coarse grid check: every corner within 30 % of a square (at least 2 px) of the smooth map
// of its neighbours (a corner at another junction is a square off; the edge corners of a
// strongly tilted and distorted real view, OpenCV's left02.jpg, are up to 17 % off the map).
bool fitsSmoothGrid(const std::vector<cv::Point2f>& corners, const BoardSpec& board, double min_spacing) {
  std::vector<Eigen::Vector2d> P(corners.size()), Q(corners.size());
  for (size_t i = 0; i < corners.size(); ++i) {
    P[i] = Eigen::Vector2d(static_cast<double>(i % board.cols), static_cast<double>(i / board.cols));
    Q[i] = Eigen::Vector2d(corners[i].x, corners[i].y);
  }
  int off = 0;
  detail::consistentCorners(P, Q, 1.0, std::vector<double>(P.size(), std::max(2.0, 0.3 * min_spacing)), &off, nullptr);
  return off == 0;
}

// What the search ladder found: the grid at full resolution (when found), or why it stopped.
struct GridSearch {
  bool found = false;
  std::vector<cv::Point2f> corners;
  double min_spacing = 1e9;       // px, of the last grid found
  std::string method;             // of the last rung that found a grid ("sb", "classic")
  int inconsistent_searches = 0;  // grids found that did not fit a smooth grid
  std::string refusal;            // the X-junction gate's reason, when it ended the search
};

// The search ladder run until a rung finds a grid that fits a smooth grid.
GridSearch searchGrid(const cv::Mat& gray, const BoardSpec& board, const DetectionOptions& options) {
  const int longer = std::max(gray.cols, gray.rows);
  const double scale0 =
      (options.max_search_dimension > 0 && longer > options.max_search_dimension)
          ? static_cast<double>(longer) / options.max_search_dimension
          : 1.0;
  const std::vector<Rung> ladder = searchLadder(options, longer, scale0);
  GridSearch g;
  SearchCopy copy;
  bool structure_checked = false;
  for (const Rung& rung : ladder) {
    if (!structure_checked && &rung != &ladder.front() && options.early_rejection) {
      structure_checked = true;
      g.refusal = junctionRefusal(gray, board, copy, scale0);
      if (!g.refusal.empty()) return g;
    }
    if (!searchRung(gray, board, rung, &copy, &g.corners)) continue;
    g.method = rung.sb ? "sb" : "classic";
    toFullResolution(rung.scale, &g.corners);
    g.min_spacing = minCornerSpacing(g.corners, board);
    refineAtFullResolution(gray, options, rung, g.min_spacing, &g.corners);
    if (fitsSmoothGrid(g.corners, board, g.min_spacing)) {
      g.found = true;
      break;
    }
    ++g.inconsistent_searches;
  }
  return g;
}

// Handedness: with x along the columns and y along the rows the board's printed face is seen
// from the front when (x-direction × y-direction) points into the image (positive in pixel
// coordinates, y down). A mirrored order is fixed by reversing the rows.
void orderFrontFacing(const BoardSpec& board, std::vector<cv::Point2f>* corners) {
  const cv::Point2f o = (*corners)[0], ex = (*corners)[board.cols - 1] - o,
                    ey = (*corners)[(board.rows - 1) * board.cols] - o;
  if (ex.x * ey.y - ex.y * ey.x < 0) reverseRows(corners, board.cols, board.rows);
}

// Colour: the square between corners 0, 1, cols, cols+1 is black (board.h); otherwise the
// order is the 180°-rotated one. Why the squares cannot be told apart, else empty.
std::string orderByColour(const cv::Mat& gray, const BoardSpec& board, const DetectionOptions& options,
                          std::vector<cv::Point2f>* corners) {
  const double inside = sampleCell(gray, *corners, board.cols, board.rows, 0.5, 0.5);
  const double next = sampleCell(gray, *corners, board.cols, board.rows, 1.5, 0.5);
  if (inside < 0 || next < 0) return "board at the image border: its squares cannot be sampled";
  if (std::abs(inside - next) < 0.5 * options.min_contrast)
    return "board squares indistinct (too little contrast between neighbouring squares)";
  if (inside > next) std::reverse(corners->begin(), corners->end());
  return "";
}

// Size check: beyond the outer ring of squares there must be no further checker squares
// (a larger board detected as a smaller one). Sample the cells two beyond the inner corners
// along each edge: the pattern continues if they alternate in the checker's phase with a
// contrast like the board's own. Why the board is refused, else empty.
std::string largerBoardRefusal(const cv::Mat& gray, const BoardSpec& board, const std::vector<cv::Point2f>& corners) {
  const double inside = sampleCell(gray, corners, board.cols, board.rows, 0.5, 0.5);
  const double next = sampleCell(gray, corners, board.cols, board.rows, 1.5, 0.5);
  const double board_contrast = std::abs(next - inside);
  // (r0, c0) is the top-left inner corner of the first sampled cell; steps along the edge.
  auto continues = [&](int r0, int c0, int dr, int dc, int n) {
    double sum_black = 0.0, sum_white = 0.0;
    int n_black = 0, n_white = 0;
    std::vector<std::pair<double, bool>> v;
    for (int k = 0; k < n; ++k) {
      const int r = r0 + k * dr, c = c0 + k * dc;
      const double g = sampleCell(gray, corners, board.cols, board.rows, c + 0.5, r + 0.5);
      if (g < 0) return false;  // outside the image: nothing there to mistake
      const bool black = BoardSpec::isBlackSquare(r, c);
      v.emplace_back(g, black);
      (black ? sum_black : sum_white) += g;
      ++(black ? n_black : n_white);
    }
    if (n_black == 0 || n_white == 0) return false;
    const double mid = 0.5 * (sum_black / n_black + sum_white / n_white);
    if (sum_white / n_white - sum_black / n_black < 0.5 * board_contrast) return false;
    for (const auto& [g, black] : v)
      if ((g < mid) != black) return false;
    return true;
  };
  const int C = board.cols, R = board.rows;
  const bool top = continues(-2, 0, 0, 1, C - 1);
  const bool bottom = continues(R, 0, 0, 1, C - 1);
  const bool left = continues(0, -2, 1, 0, R - 1);
  const bool right = continues(0, C, 1, 0, R - 1);
  if (!(top || bottom || left || right)) return "";
  return "the checker pattern continues beyond the detected " + std::to_string(C) + "x" +
         std::to_string(R) + " corners: the board is larger than configured";
}

// The corners refined by the edge model (with their sigmas), or as cornerSubPix left them.
struct RefinedGrid {
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> sigma;  // empty without the edge model
};

// The edge-model refinement of every corner; a failed fit keeps its start and the fallback
// sigma (counted in *failures).
RefinedGrid refineGrid(const cv::Mat& gray, const BoardSpec& board, const DetectionOptions& options,
                       const std::vector<cv::Point2f>& corners, int* failures) {
  RefinedGrid g;
  g.uv.resize(corners.size());
  for (size_t i = 0; i < corners.size(); ++i) g.uv[i] = Eigen::Vector2d(corners[i].x, corners[i].y);
  if (options.refinement != CornerRefinement::kEdgeModel) return g;
  const auto refined = refineCornersEdgeModel(gray, corners, board.cols, board.rows, options.model_half_window);
  const double fallback = detail::fallbackSigma(refined);
  for (size_t i = 0; i < refined.size(); ++i) {
    g.uv[i] = refined[i].uv;
    g.sigma.push_back(refined[i].converged ? refined[i].sigma : fallback);
    *failures += !refined[i].converged;
  }
  return g;
}

// Local consistency of the refined corners (detail::consistentCorners, as for the marker
// boards): a corner the refinement took more than a fifth of its square (at least 1 px) off
// the smooth map of its neighbours is not used (its id is left out; a warning counts them).
// Looser than the marker boards' 1.5 %: the whole grid was found by the search and checked
// above, and real lenses bend the edge rows of a tilted view by more (left02.jpg: up to 17 % of
// a square). Returns 1 for the corners kept.
std::vector<char> consistentGrid(const BoardSpec& board, const std::vector<Eigen::Vector2d>& uv,
                                 std::vector<std::string>* warnings) {
  std::vector<Eigen::Vector2d> P(uv.size());
  std::vector<double> tol(uv.size());
  for (size_t i = 0; i < uv.size(); ++i) {
    const int r = static_cast<int>(i) / board.cols, c = static_cast<int>(i) % board.cols;
    P[i] = Eigen::Vector2d(c, r);
    double sq = 1e9;
    if (c > 0) sq = std::min(sq, (uv[i] - uv[i - 1]).norm());
    if (c + 1 < board.cols) sq = std::min(sq, (uv[i] - uv[i + 1]).norm());
    if (r > 0) sq = std::min(sq, (uv[i] - uv[i - board.cols]).norm());
    if (r + 1 < board.rows) sq = std::min(sq, (uv[i] - uv[i + board.cols]).norm());
    tol[i] = std::max(1.0, 0.2 * sq);
  }
  int off = 0, lone = 0;
  std::vector<char> alive = detail::consistentCorners(P, uv, 1.0, tol, &off, &lone);
  if (off + lone > 0)
    warnings->push_back(std::to_string(off + lone) +
                        " corners off the local fit of their neighbours (by more than a fifth of a square): not used");
  return alive;
}

}  // namespace

Detection detectBoard(const cv::Mat& image, const BoardSpec& board, const DetectionOptions& options) {
  if (board.type == BoardType::kCheckerboard) return detectCheckerboard(image, board, options);
  return detectMarkerBoard(image, board, options);
}

Detection detectCheckerboard(const cv::Mat& image, const BoardSpec& board,
                             const DetectionOptions& options) {
  board.validate();
  if (board.type != BoardType::kCheckerboard)
    throw BoardSizeError("detectCheckerboard: " + board.describe() + " is not a checkerboard (use detectBoard)");
  Detection det;
  const cv::Mat gray = toGray8(image);
  if (gray.empty()) {
    det.reason = "empty or unsupported image";
    return det;
  }
  // Contrast gate: dark, saturated or flat images are refused before searching.
  det.reason = detail::contrastRefusal(gray, options.min_contrast);
  if (!det.reason.empty()) return det;
  // The grid: the search ladder (its X-junction gate), then its order on the board.
  GridSearch g = searchGrid(gray, board, options);
  det.method = g.method;
  if (!g.refusal.empty()) {
    det.reason = g.refusal;
    return det;
  }
  if (!g.found) {
    det.reason = "no " + std::to_string(board.cols) + "x" + std::to_string(board.rows) + " checkerboard found";
    if (g.inconsistent_searches > 0)
      det.reason += " (" + std::to_string(g.inconsistent_searches) +
                    " searches found one whose corners do not fit a smooth grid: not used)";
    return det;
  }
  std::vector<cv::Point2f>& corners = g.corners;
  orderFrontFacing(board, &corners);
  det.reason = orderByColour(gray, board, options, &corners);
  if (!det.reason.empty()) return det;
  det.reason = largerBoardRefusal(gray, board, corners);
  if (!det.reason.empty()) return det;
  // Sharpness: mean gradient magnitude in small windows at the corners.
  det.sharpness = detail::cornerSharpness(gray, corners, g.min_spacing);
  if (options.min_sharpness > 0 && det.sharpness < options.min_sharpness) {
    det.reason = "image too blurred (corner sharpness " + std::to_string(det.sharpness) + " below " +
                 std::to_string(options.min_sharpness) + ")";
    return det;
  }
  // The corners: refined, those off the local fit of their neighbours left out.
  const RefinedGrid refined = refineGrid(gray, board, options, corners, &det.refinement_failures);
  const std::vector<char> alive = consistentGrid(board, refined.uv, &det.warnings);
  det.found = true;
  for (size_t i = 0; i < refined.uv.size(); ++i) {
    if (!alive[i]) continue;
    det.corners.push_back(refined.uv[i]);
    det.ids.push_back(static_cast<int>(i));
    if (!refined.sigma.empty()) det.corner_sigmas.push_back(refined.sigma[i]);
  }
  return det;
}

std::vector<BoardDetection> detectBoards(const cv::Mat& image, const std::vector<BoardSpec>& boards,
                                         const DetectionOptions& options) {
  for (size_t i = 0; i < boards.size(); ++i) {
    boards[i].validate("board " + std::to_string(i));
    for (size_t j = 0; j < i; ++j) {
      if (boards[i].partialViews() || boards[j].partialViews()) {
        // Marker boards are told apart by their marker ids: no id may be on two boards.
        if (boards[i].sharesMarkerIds(boards[j]))
          throw BoardSizeError("boards " + std::to_string(j) + " (" + boards[j].describe() + ") and " +
                               std::to_string(i) + " (" + boards[i].describe() +
                               ") share marker ids: boards in one view are told apart by their marker ids "
                               "(give each ChArUco board its own first_marker_id range)");
        continue;
      }
      if (std::minmax(boards[i].cols, boards[i].rows) == std::minmax(boards[j].cols, boards[j].rows))
        throw BoardSizeError("boards " + std::to_string(j) + " and " + std::to_string(i) + " both have " +
                             std::to_string(boards[i].cols) + " x " + std::to_string(boards[i].rows) +
                             " inner corners: boards in one view are told apart by their sizes");
    }
  }
  std::vector<int> order(boards.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return boards[a].numCorners() > boards[b].numCorners(); });
  std::vector<BoardDetection> out;
  cv::Mat work = toGray8(image);
  if (work.empty()) return out;
  work = work.clone();
  uchar median = 128;
  {
    cv::Mat small;
    cv::resize(work, small, cv::Size(), 0.125, 0.125, cv::INTER_AREA);
    std::vector<uchar> v(small.begin<uchar>(), small.end<uchar>());
    if (!v.empty()) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      median = v[v.size() / 2];
    }
  }
  // Marker boards first, each by its own ids, in the image as it is.
  for (const int b : order) {
    if (!boards[b].partialViews()) continue;
    Detection det = detectMarkerBoard(image, boards[b], options);
    if (det.found) out.push_back({b, std::move(det)});
  }
  for (const int b : order) {
    if (boards[b].partialViews()) continue;
    Detection det = detectCheckerboard(work, boards[b], options);
    if (!det.found) continue;
    // Paint the board over: its outline is the corner grid extended by 1.5 squares (the outer
    // ring of squares and part of the margin), extrapolated with the local square steps.
    const int C = boards[b].cols, R = boards[b].rows;
    // The grid of every corner, those left out by the consistency check from the homography of
    // those found.
    std::vector<Eigen::Vector2d> grid(static_cast<size_t>(C) * R);
    {
      std::vector<cv::Point2f> from, to;
      for (size_t i = 0; i < det.ids.size(); ++i) {
        from.emplace_back(static_cast<float>(det.ids[i] % C), static_cast<float>(det.ids[i] / C));
        to.emplace_back(static_cast<float>(det.corners[i].x()), static_cast<float>(det.corners[i].y()));
      }
      const cv::Mat Hg = det.ids.size() < grid.size() ? cv::findHomography(from, to, 0) : cv::Mat();
      for (size_t i = 0; i < det.ids.size(); ++i) grid[det.ids[i]] = det.corners[i];
      if (!Hg.empty())
        for (int id = 0; id < C * R; ++id) {
          if (std::find(det.ids.begin(), det.ids.end(), id) != det.ids.end()) continue;
          std::vector<cv::Point2f> q{cv::Point2f(static_cast<float>(id % C), static_cast<float>(id / C))}, out;
          cv::perspectiveTransform(q, out, Hg);
          grid[id] = Eigen::Vector2d(out[0].x, out[0].y);
        }
    }
    auto at = [&](int r, int c) { return grid[r * C + c]; };
    auto outer = [&](int r, int c, int dr, int dc) {  // (dr, dc): outward directions
      const Eigen::Vector2d along_c = at(r, c) - at(r, c - dc);
      const Eigen::Vector2d along_r = at(r, c) - at(r - dr, c);
      const Eigen::Vector2d p = at(r, c) + 1.5 * along_c + 1.5 * along_r;
      return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    };
    const std::vector<cv::Point> poly = {outer(0, 0, -1, -1), outer(0, C - 1, -1, 1), outer(R - 1, C - 1, 1, 1),
                                         outer(R - 1, 0, 1, -1)};
    cv::fillConvexPoly(work, poly, cv::Scalar(median), cv::LINE_AA);
    out.push_back({b, std::move(det)});
  }
  return out;
}

}  // namespace turntable_calibration
