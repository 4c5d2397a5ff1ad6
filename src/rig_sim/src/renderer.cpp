#include "rig_sim/renderer.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>
#include <stdexcept>

namespace rig_sim {
namespace {

// Region codes of a board-plane point: along each axis -2 = outside (background), -1 = margin
// before the squares, 0..n = square index, n + 1 = margin after, n + 2 = outside after.
constexpr int kAxisOffset = 2;
constexpr int kAxisStride = 512;  // region codes per axis: > cells of the finest board + 4
constexpr int kMissed = -1;  // the ray does not hit the board plane in front of the camera

// Board-plane intersection of the ray (x, y, 1) with T_W_C = [R | t].
struct PlaneIntersector {
  double r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz;
  explicit PlaneIntersector(const Eigen::Isometry3d& T_W_C) {
    const Eigen::Matrix3d& R = T_W_C.linear();
    r00 = R(0, 0); r01 = R(0, 1); r02 = R(0, 2);
    r10 = R(1, 0); r11 = R(1, 1); r12 = R(1, 2);
    r20 = R(2, 0); r21 = R(2, 1); r22 = R(2, 2);
    tx = T_W_C.translation().x(); ty = T_W_C.translation().y(); tz = T_W_C.translation().z();
  }
  // Returns false when the ray misses the plane (parallel, or behind the camera). *depth: the
  // ray parameter of the hit (larger = farther along the same ray).
  bool intersect(double x, double y, double* bx, double* by, double* depth = nullptr) const {
    const double dz = r20 * x + r21 * y + r22;
    const double lambda = -tz / dz;
    if (!(lambda > 0.0) || !std::isfinite(lambda)) return false;
    if (depth) *depth = lambda;
    *bx = tx + lambda * (r00 * x + r01 * y + r02);
    *by = ty + lambda * (r10 * x + r11 * y + r12);
    return true;
  }
};

}  // namespace

Renderer::Renderer(const SimWorld& world, const std::string& camera_name)
    : world_(world), camera_(world.camera(camera_name)) {
  const auto& in = camera_.intrinsics;
  width_ = in.width;
  height_ = in.height;
  const int vw = width_ + 1, vh = height_ + 1;
  ray_x_.resize(static_cast<std::size_t>(vw) * vh);
  ray_y_.resize(ray_x_.size());
  for (int j = 0; j < vh; ++j) {
    for (int i = 0; i < vw; ++i) {
      const Eigen::Vector3d r = in.unproject(Eigen::Vector2d(i - 0.5, j - 0.5));
      ray_x_[static_cast<std::size_t>(j) * vw + i] = static_cast<float>(r.x());
      ray_y_[static_cast<std::size_t>(j) * vw + i] = static_cast<float>(r.y());
    }
  }
  gain_.create(height_, width_, CV_32F);
  const double rc2 = std::pow(std::max(in.cx + 0.5, width_ - 0.5 - in.cx), 2) +
                     std::pow(std::max(in.cy + 0.5, height_ - 0.5 - in.cy), 2);
  const double v = camera_.image.vignetting;
  for (int y = 0; y < height_; ++y) {
    float* g = gain_.ptr<float>(y);
    for (int x = 0; x < width_; ++x) {
      const double r2 = (x - in.cx) * (x - in.cx) + (y - in.cy) * (y - in.cy);
      g[x] = static_cast<float>(1.0 - v * r2 / rc2);
    }
  }
  setNoiseSeed(world_.seed() * 1000003ULL + 17ULL * (world_.cameraIndex(camera_name) + 1));
}

void Renderer::setNoiseSeed(std::uint64_t seed) { rng_ = cv::RNG(seed == 0 ? 0x9e3779b97f4a7c15ULL : seed); }

void Renderer::setSensorEffects(bool blur, bool vignetting, bool noise) {
  blur_ = blur;
  vignetting_ = vignetting;
  noise_ = noise;
}

namespace {

// Region of a board-plane point along one axis (see kAxisOffset); the cells start at `lo`:
// a checkerboard's squares (uniform), or the cells of a marker board's print (BoardPattern).
struct AxisRegions {
  double lo, hi, inv_square, margin;
  int n;  // cells along the axis
  const std::vector<double>* edges = nullptr;  // non-uniform cells (n + 1 edges), or uniform squares
  const double* index_lo = nullptr;            // with edges: their AxisIndex (lo, inv_width, start)
  double index_inv_width = 0.0;
  const std::vector<int>* index_start = nullptr;
  int operator()(double v) const {
    if (v < lo) return v < lo - margin ? -2 : -1;
    if (v >= hi) return v >= hi + margin ? n + 1 : n;
    if (edges && !index_start) {
      const int i = static_cast<int>(std::upper_bound(edges->begin(), edges->end(), v) - edges->begin()) - 1;
      return std::clamp(i, 0, n - 1);
    }
    if (edges) {
      // The last edge at or before v (the cell of v): from its bucket's first cell, exact
      // whatever the rounding of the bucket (edges strictly increasing, lo <= v < hi).
      const std::vector<int>& start = *index_start;
      const long j = std::clamp(static_cast<long>((v - *index_lo) * index_inv_width), 0L,
                                static_cast<long>(start.size()) - 1);
      const double* e = edges->data();
      int i = start[j];
      while (i > 0 && v < e[i]) --i;
      while (i + 1 < n && v >= e[i + 1]) ++i;
      return i;
    }
    const int i = static_cast<int>((v - lo) * inv_square);  // v >= lo: truncation is floor
    return i < n ? i : n - 1;
  }
  // The coordinate where region i (-1 .. n + 1, as returned above) begins.
  double lower(int i) const {
    if (i <= -1) return lo - margin;
    if (i >= n + 1) return hi + margin;
    if (i == n) return hi;
    return edges ? (*edges)[i] : lo + i / inv_square;
  }
};

// A convex polygon of the board plane: a quadrilateral cut by up to four lines.
struct Polygon {
  int n = 0;
  double x[12], y[12];
};

// The part of p where side * (coordinate `axis` - c) >= 0 (axis 0: x, 1: y).
void clipPolygon(const Polygon& p, int axis, double c, double side, Polygon* out) {
  out->n = 0;
  for (int i = 0; i < p.n; ++i) {
    const int j = i + 1 == p.n ? 0 : i + 1;
    const double di = side * ((axis == 0 ? p.x[i] : p.y[i]) - c);
    const double dj = side * ((axis == 0 ? p.x[j] : p.y[j]) - c);
    if (di >= 0.0) {
      out->x[out->n] = p.x[i];
      out->y[out->n++] = p.y[i];
    }
    if ((di >= 0.0) != (dj >= 0.0)) {
      const double t = di / (di - dj);
      out->x[out->n] = p.x[i] + t * (p.x[j] - p.x[i]);
      out->y[out->n++] = p.y[i] + t * (p.y[j] - p.y[i]);
    }
  }
}

double polygonArea(const Polygon& p) {
  double a = 0.0;
  for (int i = 0; i < p.n; ++i) {
    const int j = i + 1 == p.n ? 0 : i + 1;
    a += p.x[i] * p.y[j] - p.x[j] * p.y[i];
  }
  return 0.5 * std::abs(a);
}

// The irradiance of a quadrilateral of one board's plane (corners qx, qy, in order around it)
// that lies in its cells [xa, xb] x [ya, yb] (-1 .. n: the margin and the print, white or
// black): the white share of its area, from its exact intersection with every cell of the box
// (its sides are straight: the board coordinates over a pixel are bilinear in its corners'). A
// box of one colour gives exactly 0 or 1. value(i, j): the cell's value, 0 or 1.
template <typename Value>
float whiteShare(const double* qx, const double* qy, const AxisRegions& ax, const AxisRegions& ay, int xa, int xb,
                 int ya, int yb, const Value& value) {
  Polygon quad, strip, tmp, cell;
  quad.n = 4;
  for (int k = 0; k < 4; ++k) {  // about the first corner: the areas are differences of small numbers
    quad.x[k] = qx[k] - qx[0];
    quad.y[k] = qy[k] - qy[0];
  }
  double white = 0.0, black = 0.0;
  for (int i = xa; i <= xb; ++i) {
    clipPolygon(quad, 0, ax.lower(i) - qx[0], 1.0, &tmp);
    clipPolygon(tmp, 0, ax.lower(i + 1) - qx[0], -1.0, &strip);
    if (strip.n < 3) continue;
    for (int j = ya; j <= yb; ++j) {
      clipPolygon(strip, 1, ay.lower(j) - qy[0], 1.0, &tmp);
      clipPolygon(tmp, 1, ay.lower(j + 1) - qy[0], -1.0, &cell);
      if (cell.n < 3) continue;
      (value(i, j) == 0.0f ? black : white) += polygonArea(cell);
    }
  }
  if (black == 0.0 && white == 0.0) return value(xa, ya);  // a quadrilateral of no area
  if (black == 0.0) return 1.0f;
  if (white == 0.0) return 0.0f;
  return static_cast<float>(white / (white + black));
}

// One standing board as a camera sees it in one frame.
struct BoardView {
  PlaneIntersector plane;
  AxisRegions ax, ay;
  // The region (rx, ry) is on the board (squares or margin), not the background around it.
  bool covers(int rx, int ry) const { return rx >= -1 && ry >= -1 && rx <= ax.n && ry <= ay.n; }
};

constexpr int kBoardStride = kAxisStride * kAxisStride;  // region codes per board

// The nearest standing board that a ray hits on its squares or margin: its index (or -1) with
// the region and the board-plane coordinates of the hit.
int nearestBoard(const std::vector<BoardView>& views, double x, double y, int* rx, int* ry, double* bx_out,
                 double* by_out) {
  int best = -1;
  double best_depth = 0.0;
  for (std::size_t k = 0; k < views.size(); ++k) {
    double bx, by, depth;
    if (!views[k].plane.intersect(x, y, &bx, &by, &depth)) continue;
    if (best >= 0 && depth >= best_depth) continue;
    const int ix = views[k].ax(bx), iy = views[k].ay(by);
    if (!views[k].covers(ix, iy)) continue;
    best = static_cast<int>(k);
    best_depth = depth;
    *rx = ix;
    *ry = iy;
    *bx_out = bx;
    *by_out = by;
  }
  return best;
}

}  // namespace

void Renderer::setUpPlacements(const std::vector<std::string>& names) {
  world_.setUpPlacements(names);
  lut_.clear();
}

const turntable_calibration::BoardPattern& Renderer::pattern(int placement) const {
  if (patterns_.empty())
    for (const auto& p : world_.placements()) {
      patterns_.emplace_back(p.board.core());
      for (const std::vector<double>* edges : {&patterns_.back().edgesX(), &patterns_.back().edgesY()}) {
        // Buckets of a quarter of the narrowest cell: a coordinate's cell is its bucket's first
        // cell or the next.
        AxisIndex ix;
        const std::vector<double>& e = *edges;
        double narrowest = e.back() - e.front();
        for (std::size_t i = 0; i + 1 < e.size(); ++i) narrowest = std::min(narrowest, e[i + 1] - e[i]);
        const std::size_t buckets = std::clamp<std::size_t>(
            static_cast<std::size_t>(std::ceil(4.0 * (e.back() - e.front()) / std::max(narrowest, 1e-9))), 1, 1u << 20);
        ix.lo = e.front();
        ix.inv_width = static_cast<double>(buckets) / (e.back() - e.front());
        ix.start.resize(buckets);
        std::size_t c = 0;
        for (std::size_t j = 0; j < buckets; ++j) {
          const double at = ix.lo + static_cast<double>(j) / ix.inv_width;
          while (c + 2 < e.size() && e[c + 1] <= at) ++c;
          ix.start[j] = static_cast<int>(c);
        }
        axis_index_.push_back(std::move(ix));
      }
    }
  return patterns_.at(placement);
}

const Renderer::AxisIndex& Renderer::axisIndex(int placement, int axis) const {
  pattern(placement);
  return axis_index_.at(2 * static_cast<std::size_t>(placement) + axis);
}

float Renderer::regionValue(int code) const {
  if (code == kMissed) return static_cast<float>(camera_.image.background_level);
  const int k = code / kBoardStride, c = code % kBoardStride;
  return regionValue(k, c / kAxisStride - kAxisOffset, c % kAxisStride - kAxisOffset);
}

float Renderer::regionValue(int k, int rx, int ry) const {
  const int placement = world_.upPlacements()[k];
  const BoardSpec& b = world_.placements()[placement].board;
  if (b.type == turntable_calibration::BoardType::kCheckerboard) {
    const int nx = b.cols + 1, ny = b.rows + 1;  // squares per axis
    if (rx <= -2 || ry <= -2 || rx >= nx + 1 || ry >= ny + 1)
      return static_cast<float>(camera_.image.background_level);
    if (rx == -1 || ry == -1 || rx == nx || ry == ny) return 1.0f;  // white margin
    return ((rx + ry) % 2 == 0) ? 0.0f : 1.0f;  // square (0, 0), at the board's origin corner, is black
  }
  const auto& pat = pattern(placement);
  const int nx = static_cast<int>(pat.edgesX().size()) - 1, ny = static_cast<int>(pat.edgesY().size()) - 1;
  if (rx <= -2 || ry <= -2 || rx >= nx + 1 || ry >= ny + 1) return static_cast<float>(camera_.image.background_level);
  if (rx == -1 || ry == -1 || rx == nx || ry == ny) return 1.0f;  // white margin
  return pat.cellIsBlack(rx, ry) ? 0.0f : 1.0f;
}

cv::Mat Renderer::renderIrradiance(double outer, double inner) const { return irradiance(outer, inner, 0.0); }

cv::Mat Renderer::irradiance(double outer, double inner, double blur_sigma) const {
  // Every standing board: a pixel-corner ray takes the nearest board it hits on its squares or
  // margin; a ray that hits none sees the background.
  std::vector<BoardView> views;
  for (const int p : world_.upPlacements()) {
    const BoardSpec& b = world_.placements()[p].board;
    if (b.type == turntable_calibration::BoardType::kCheckerboard) {
      views.push_back({PlaneIntersector(world_.T_camera_board(camera_, outer, inner, p).inverse()),
                       AxisRegions{b.squaresMinX(), b.squaresMaxX(), 1.0 / b.square_size, b.margin, b.cols + 1},
                       AxisRegions{b.squaresMinY(), b.squaresMaxY(), 1.0 / b.square_size, b.margin, b.rows + 1}});
    } else {
      const auto& pat = pattern(p);
      const int nx = static_cast<int>(pat.edgesX().size()) - 1, ny = static_cast<int>(pat.edgesY().size()) - 1;
      if (nx + 4 > kAxisStride || ny + 4 > kAxisStride)
        throw std::invalid_argument("renderer: " + b.describe() + " has too many print cells to render");
      const AxisIndex &ix = axisIndex(p, 0), &iy = axisIndex(p, 1);
      views.push_back({PlaneIntersector(world_.T_camera_board(camera_, outer, inner, p).inverse()),
                       AxisRegions{pat.edgesX().front(), pat.edgesX().back(), 0.0, b.margin, nx, &pat.edgesX(),
                                   &ix.lo, ix.inv_width, exhaustive_ ? nullptr : &ix.start},
                       AxisRegions{pat.edgesY().front(), pat.edgesY().back(), 0.0, b.margin, ny, &pat.edgesY(),
                                   &iy.lo, iy.inv_width, exhaustive_ ? nullptr : &iy.start}});
    }
  }
  const float background = static_cast<float>(camera_.image.background_level);
  auto sampleRay = [&](double x, double y) {
    int rx, ry;
    double bx, by;
    const int k = nearestBoard(views, x, y, &rx, &ry, &bx, &by);
    return k < 0 ? background : regionValue(k, rx, ry);
  };

  // Pass 1: every pixel corner's ray hits a board at (bx, by), in region `code`.
  const int vw = width_ + 1, vh = height_ + 1;
  const std::size_t nv = static_cast<std::size_t>(vw) * vh;
  codes_.resize(nv);  // scratch kept between frames (no reallocation per frame)
  bxs_.resize(nv);
  bys_.resize(nv);
  std::vector<int>& codes = codes_;
  std::vector<float>& bxs = bxs_;
  std::vector<float>& bys = bys_;
  for (std::size_t k = 0; k < nv; ++k) {
    int rx, ry;
    double bx, by;
    const int b = nearestBoard(views, ray_x_[k], ray_y_[k], &rx, &ry, &bx, &by);
    if (b >= 0) {
      codes[k] = b * kBoardStride + (rx + kAxisOffset) * kAxisStride + (ry + kAxisOffset);
      bxs[k] = static_cast<float>(bx);
      bys[k] = static_cast<float>(by);
    } else {
      codes[k] = kMissed;
    }
  }

  // Value of each code: a small table per standing board; and per board the summed-area table
  // of its black cells (margin and cells: rx, ry in [-1, n]), for the uniformity test below.
  const std::size_t lut_size = views.size() * kBoardStride;
  if (lut_.size() != lut_size) {
    lut_.resize(lut_size);
    for (std::size_t c = 0; c < lut_size; ++c) lut_[c] = regionValue(static_cast<int>(c));
    black_sat_.assign(views.size(), {});
    for (std::size_t b = 0; b < views.size(); ++b) {
      const int w = views[b].ax.n + 2, h = views[b].ay.n + 2;  // cells -1 .. n per axis
      std::vector<int>& sat = black_sat_[b];
      sat.assign(static_cast<std::size_t>(w + 1) * (h + 1), 0);
      for (int i = 0; i < w; ++i)
        for (int j = 0; j < h; ++j) {
          const int black = lut_[b * kBoardStride + (i - 1 + kAxisOffset) * kAxisStride + (j - 1 + kAxisOffset)] == 0.0f;
          sat[(i + 1) * (h + 1) + j + 1] =
              black + sat[i * (h + 1) + j + 1] + sat[(i + 1) * (h + 1) + j] - sat[i * (h + 1) + j];
        }
    }
  }
  const std::vector<float>& lut = lut_;
  // A pixel lies wholly in one colour when its four corner rays hit the same region (regions are
  // convex), or, on one board, when every cell of the box of cells its corners fall in has one
  // colour: the board coordinates over the pixel interpolate its corners' (below), so they stay
  // within that box. (A marker board's print is a grid of cells, most of them beside cells of
  // their own colour: without the second case every pixel on a cell line was supersampled.)
  // Returns whether the pixel is uniform, and then its value.
  // The cells [xa, xb] x [ya, yb] (-1 .. n: margin and print) of board b all of one colour?
  auto boxIsUniform = [&](int b, int xa, int xb, int ya, int yb, float* value) {
    const std::vector<int>& sat = black_sat_[b];
    const int h1 = views[b].ay.n + 3;
    ++xa, ++xb, ++ya, ++yb;
    const int black = sat[(xb + 1) * h1 + yb + 1] - sat[xa * h1 + yb + 1] - sat[(xb + 1) * h1 + ya] + sat[xa * h1 + ya];
    if (black != 0 && black != (xb - xa + 1) * (yb - ya + 1)) return false;
    *value = black == 0 ? 1.0f : 0.0f;
    return true;
  };
  auto uniform = [&](std::size_t i00, std::size_t i10, std::size_t i01, std::size_t i11, float* value) {
    const int c00 = codes[i00], c10 = codes[i10], c01 = codes[i01], c11 = codes[i11];
    if (c00 == c10 && c00 == c01 && c00 == c11) {
      *value = c00 == kMissed ? background : lut[c00];
      return true;
    }
    if (exhaustive_ || c00 == kMissed || c10 == kMissed || c01 == kMissed || c11 == kMissed) return false;
    const int b = c00 / kBoardStride;
    if (c10 / kBoardStride != b || c01 / kBoardStride != b || c11 / kBoardStride != b) return false;
    const int r00 = c00 % kBoardStride, r10 = c10 % kBoardStride, r01 = c01 % kBoardStride, r11 = c11 % kBoardStride;
    const int x00 = r00 / kAxisStride, x10 = r10 / kAxisStride, x01 = r01 / kAxisStride, x11 = r11 / kAxisStride;
    const int y00 = r00 % kAxisStride, y10 = r10 % kAxisStride, y01 = r01 % kAxisStride, y11 = r11 % kAxisStride;
    // Cell indices + 1 (codes hold rx + kAxisOffset, rx >= -1 on a board): 0 .. n + 1.
    const int xa = std::min({x00, x10, x01, x11}) - (kAxisOffset - 1), xb = std::max({x00, x10, x01, x11}) - (kAxisOffset - 1);
    const int ya = std::min({y00, y10, y01, y11}) - (kAxisOffset - 1), yb = std::max({y00, y10, y01, y11}) - (kAxisOffset - 1);
    return boxIsUniform(b, xa - 1, xb - 1, ya - 1, yb - 1, value);
  };

  // Pass 2: uniform pixels take their region's value; pixels that straddle an edge of a board's
  // print take its exact area coverage (whiteShare): when the four corners are on the same board,
  // its board coordinates are interpolated bilinearly between the corners (the perspective map is
  // affine to ~1e-6 px over a pixel), so the pixel (or bin) is a quadrilateral of the board plane.
  // Across a board's outline (background, or another board) the rays are sampled instead.
  // F = 1: one value per pixel (its area coverage; outline pixels: S x S samples).
  // F > 1: F x F bins per pixel (the irradiance at 1/F px, for a blur applied before the pixel's
  // area integration); each bin of an outline pixel is sampled by a rank-1 lattice of Nb points
  // (Nb distinct positions along each axis, so an edge along a pixel row or column is not
  // quantised to the sample rows) shifted by a hash of the bin (Cranley-Patterson rotation: what
  // is left of the quantisation varies from bin to bin instead of moving a whole edge).
  const int S = camera_.image.supersampling;
  // The pixels [x0, x1) x [y0, y1) at F bins per side into out ((y1 - y0)·F x (x1 - x0)·F).
  // supersample false: the pixels that straddle an edge are left unset (all of them lie in tiles
  // that the blur renders again).
  auto fill = [&](int x0, int y0, int x1, int y1, int F, cv::Mat& out, bool supersample) {
    const int Sb = F == 1 ? S : std::max(2, (S + F - 1) / F);
    const int Nb = F == 1 ? S * S : Sb * Sb;
    int g = static_cast<int>(std::lround(Nb / 1.6180339887498949));  // lattice generator, coprime with Nb
    while (std::gcd(g, Nb) != 1) ++g;
    const float inv_samples = 1.0f / static_cast<float>(Nb);
    out.create((y1 - y0) * F, (x1 - x0) * F, CV_32F);
    // The samples of bin (bi, bj) of pixel (x, y): fractions (fx, fy) of the pixel. F = 1: the
    // S x S grid; F > 1: the lattice (base) shifted by the bin's hash, wrapped into the bin.
    std::vector<std::pair<double, double>> base, pos;
    if (F == 1) {
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < S; ++i) base.emplace_back((i + 0.5) / S, (j + 0.5) / S);
    } else {
      for (int i = 0; i < Nb; ++i) base.emplace_back((i + 0.5) / Nb, ((static_cast<long>(i) * g) % Nb + 0.5) / Nb);
    }
    pos.resize(base.size());
    std::vector<int> corner_cx(static_cast<std::size_t>((F + 1) * (F + 1))), corner_cy(corner_cx.size());
    std::vector<double> corner_x(corner_cx.size()), corner_y(corner_cx.size());
    auto samplePositions = [&](int x, int y, int bi, int bj) -> const std::vector<std::pair<double, double>>& {
      if (F == 1) return base;
      std::uint64_t h = (static_cast<std::uint64_t>(y * F + bj) << 32) ^ static_cast<std::uint64_t>(x * F + bi);
      h += 0x9e3779b97f4a7c15ULL;  // splitmix64
      h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ULL;
      h = (h ^ (h >> 27)) * 0x94d049bb133111ebULL;
      h ^= h >> 31;
      const double sx = static_cast<double>(h & 0xffffffffULL) / 4294967296.0, sy = static_cast<double>(h >> 32) / 4294967296.0;
      for (int i = 0; i < Nb; ++i) {
        double ux = base[i].first + sx, uy = base[i].second + sy;  // in (0, 2)
        if (ux >= 1.0) ux -= 1.0;
        if (uy >= 1.0) uy -= 1.0;
        pos[i] = {(bi + ux) / F, (bj + uy) / F};
      }
      return pos;
    };
    for (int y = y0; y < y1; ++y) {
      const std::size_t top = static_cast<std::size_t>(y) * vw, bottom = top + vw;
      for (int x = x0; x < x1; ++x) {
        const std::size_t i00 = top + x, i10 = i00 + 1, i01 = bottom + x, i11 = i01 + 1;
        float v;
        if (uniform(i00, i10, i01, i11, &v)) {
          for (int bj = 0; bj < F; ++bj) {
            float* row = out.ptr<float>((y - y0) * F + bj) + (x - x0) * F;
            for (int bi = 0; bi < F; ++bi) row[bi] = v;
          }
          continue;
        }
        if (!supersample) continue;  // a pixel of a tile the blur renders again
        const int c00 = codes[i00];
        const int b00 = c00 / kBoardStride;
        const bool rays = c00 == kMissed || codes[i10] == kMissed || codes[i01] == kMissed ||
                          codes[i11] == kMissed || codes[i10] / kBoardStride != b00 ||
                          codes[i01] / kBoardStride != b00 || codes[i11] / kBoardStride != b00;
        // Bilinear in (fx, fy) between the pixel's corners: rays across an outline, else board
        // coordinates.
        const double a00 = rays ? ray_x_[i00] : bxs[i00], a10 = rays ? ray_x_[i10] : bxs[i10];
        const double a01 = rays ? ray_x_[i01] : bxs[i01], a11 = rays ? ray_x_[i11] : bxs[i11];
        const double e00 = rays ? ray_y_[i00] : bys[i00], e10 = rays ? ray_y_[i10] : bys[i10];
        const double e01 = rays ? ray_y_[i01] : bys[i01], e11 = rays ? ray_y_[i11] : bys[i11];
        const AxisRegions* ax = rays ? nullptr : &views[b00].ax;
        const AxisRegions* ay = rays ? nullptr : &views[b00].ay;
        const float* board_lut = rays ? nullptr : lut.data() + static_cast<std::size_t>(b00) * kBoardStride +
                                                      kAxisOffset * kAxisStride + kAxisOffset;
        // On one board: the board coordinates and cells of the bins' corners (interpolated as for
        // the samples). A bin whose box of corner cells lies on the board (margin and print) takes
        // its exact white share (whiteShare), or, when the box has one colour, that colour; the
        // others (across the board's outline) are sampled.
        if (!rays) {
          for (int q = 0; q <= F; ++q)
            for (int p = 0; p <= F; ++p) {
              const double fx = static_cast<double>(p) / F, fy = static_cast<double>(q) / F;
              const double xl = a00 + fy * (a01 - a00), xr = a10 + fy * (a11 - a10);
              const double yl = e00 + fy * (e01 - e00), yr = e10 + fy * (e11 - e10);
              const int k = q * (F + 1) + p;
              corner_x[k] = xl + fx * (xr - xl);
              corner_y[k] = yl + fx * (yr - yl);
              corner_cx[k] = (*ax)(corner_x[k]);
              corner_cy[k] = (*ay)(corner_y[k]);
            }
        }
        for (int bj = 0; bj < F; ++bj) {
          float* row = out.ptr<float>((y - y0) * F + bj) + (x - x0) * F;
          for (int bi = 0; bi < F; ++bi) {
            if (!rays) {
              const int k00 = bj * (F + 1) + bi, k10 = k00 + 1, k01 = k00 + F + 1, k11 = k01 + 1;
              const int xa = std::min({corner_cx[k00], corner_cx[k10], corner_cx[k01], corner_cx[k11]});
              const int xb = std::max({corner_cx[k00], corner_cx[k10], corner_cx[k01], corner_cx[k11]});
              const int ya = std::min({corner_cy[k00], corner_cy[k10], corner_cy[k01], corner_cy[k11]});
              const int yb = std::max({corner_cy[k00], corner_cy[k10], corner_cy[k01], corner_cy[k11]});
              if (xa >= -1 && ya >= -1 && xb <= ax->n && yb <= ay->n) {
                float v;
                if (!exhaustive_ && boxIsUniform(b00, xa, xb, ya, yb, &v)) {
                  row[bi] = v;
                } else {
                  const double qx[4] = {corner_x[k00], corner_x[k10], corner_x[k11], corner_x[k01]};
                  const double qy[4] = {corner_y[k00], corner_y[k10], corner_y[k11], corner_y[k01]};
                  row[bi] = whiteShare(qx, qy, *ax, *ay, xa, xb, ya, yb,
                                       [&](int i, int j) { return board_lut[i * kAxisStride + j]; });
                }
                continue;
              }
            }
            float sum = 0.0f;
            for (const auto& [fx, fy] : samplePositions(x, y, bi, bj)) {
              const double xl = a00 + fy * (a01 - a00), xr = a10 + fy * (a11 - a10);
              const double yl = e00 + fy * (e01 - e00), yr = e10 + fy * (e11 - e10);
              const double u = xl + fx * (xr - xl), v = yl + fx * (yr - yl);
              sum += rays ? sampleRay(u, v) : board_lut[(*ax)(u) * kAxisStride + (*ay)(v)];
            }
            row[bi] = sum * inv_samples;
          }
        }
      }
    }
  };

  cv::Mat out;
  fill(0, 0, width_, height_, 1, out, !(blur_sigma > 0.0) || exhaustive_);
  if (!(blur_sigma > 0.0)) return out;
  // The blur: the optics blur the light before the pixels integrate it. Where a tile and the
  // blur's reach around it hold no edge, the blurred light is the tile's one value; elsewhere
  // the irradiance at 1/F px (F = kBlurSubpixels) is blurred there (a kernel sampled finely
  // enough to be the continuous Gaussian), then averaged over each pixel's F x F bins.
  // (Blurring the pixel values instead, with a kernel sampled at whole pixels, is a staircase of
  // pixel-wide steps rather than a Gaussian: it pulled the corners found on the frames by up to
  // 0.02 px towards the pixel borders, the same in every frame of the same pose.)
  const int F = kBlurSubpixels;
  const double sf = blur_sigma * F;
  const int k = 2 * static_cast<int>(std::ceil(4.0 * sf)) + 1;
  const int reach = static_cast<int>(std::ceil(4.0 * blur_sigma)) + 1;  // px: the kernel's radius and one
  constexpr int kTile = 32;
  cv::Mat edge(height_, width_, CV_8U);
  for (int y = 0; y < height_; ++y) {
    const std::size_t top = static_cast<std::size_t>(y) * vw, bottom = top + vw;
    uchar* e = edge.ptr<uchar>(y);
    for (int x = 0; x < width_; ++x) {
      float v;
      e[x] = !uniform(top + x, top + x + 1, bottom + x, bottom + x + 1, &v);
    }
  }
  cv::Mat integral;
  cv::integral(edge, integral, CV_32S);
  // Per row of tiles: the bins of the band the row's edge tiles reach, filled once; each run of
  // consecutive edge tiles blurred as one window of it (no bin filled or blurred twice along a
  // row). The window's border lies `reach` px beyond its tiles, farther than the kernel's radius,
  // so a tile's values do not depend on where its window ends (BORDER_ISOLATED: the window's own
  // border, replicated, as before at the image's).
  cv::Mat blurred = out.clone(), band, sub, down;
  const int n_tx = (width_ + kTile - 1) / kTile;
  std::vector<char> busy(static_cast<std::size_t>(n_tx));
  for (int ty = 0; ty < height_; ty += kTile) {
    const int ty1 = std::min(height_, ty + kTile);
    const int py0 = std::max(0, ty - reach), py1 = std::min(height_, ty1 + reach);
    int first = n_tx, last = -1;
    for (int t = 0; t < n_tx; ++t) {
      const int tx = t * kTile, tx1 = std::min(width_, tx + kTile);
      const int px0 = std::max(0, tx - reach), px1 = std::min(width_, tx1 + reach);
      const int edges = integral.at<int>(py1, px1) - integral.at<int>(py0, px1) - integral.at<int>(py1, px0) +
                        integral.at<int>(py0, px0);
      busy[t] = edges != 0;  // else uniform: the blur of one value is that value
      if (busy[t]) { first = std::min(first, t); last = t; }
    }
    if (last < 0) continue;
    const int bx0 = std::max(0, first * kTile - reach), bx1 = std::min(width_, std::min(width_, (last + 1) * kTile) + reach);
    fill(bx0, py0, bx1, py1, F, band, true);
    for (int t = first; t <= last;) {
      if (!busy[t]) { ++t; continue; }
      int t1 = t;
      while (t1 <= last && busy[t1] && !(exhaustive_ && t1 > t)) ++t1;
      const int rx0 = t * kTile, rx1 = std::min(width_, t1 * kTile);
      const int px0 = std::max(0, rx0 - reach), px1 = std::min(width_, rx1 + reach);
      cv::GaussianBlur(band(cv::Rect((px0 - bx0) * F, 0, (px1 - px0) * F, (py1 - py0) * F)), sub, cv::Size(k, k), sf, sf,
                       cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
      cv::resize(sub, down, cv::Size(px1 - px0, py1 - py0), 0.0, 0.0, cv::INTER_AREA);  // exact F x F means
      down(cv::Rect(rx0 - px0, ty - py0, rx1 - rx0, ty1 - ty)).copyTo(blurred(cv::Rect(rx0, ty, rx1 - rx0, ty1 - ty)));
      t = t1;
    }
  }
  return blurred;
}

cv::Mat Renderer::renderMono8(double outer, double inner) {
  const ImageModel& m = camera_.image;
  const cv::Mat e = irradiance(outer, inner, blur_ ? m.blur_sigma : 0.0);
  cv::Mat noise;
  const bool with_noise = noise_ && m.noise_sigma > 0.0;
  if (with_noise) {
    noise.create(height_, width_, CV_32F);
    rng_.fill(noise, cv::RNG::NORMAL, 0.0, m.noise_sigma);
  }
  const float black = static_cast<float>(m.black_level);
  const float span = static_cast<float>(m.white_level - m.black_level);
  cv::Mat out(height_, width_, CV_8U);
  for (int y = 0; y < height_; ++y) {
    const float* ep = e.ptr<float>(y);
    const float* gp = gain_.ptr<float>(y);
    const float* np = with_noise ? noise.ptr<float>(y) : nullptr;
    unsigned char* op = out.ptr<unsigned char>(y);
    for (int x = 0; x < width_; ++x) {
      float dn = black + span * ep[x] * (vignetting_ ? gp[x] : 1.0f);
      if (np) dn += np[x];
      op[x] = cv::saturate_cast<unsigned char>(dn);  // rounds to nearest, clips to [0, 255]
    }
  }
  return out;
}

cv::Mat Renderer::renderBgr8(double outer, double inner) {
  cv::Mat mono = renderMono8(outer, inner), bgr;
  cv::cvtColor(mono, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

}  // namespace rig_sim
