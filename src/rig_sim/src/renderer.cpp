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

namespace {

// The tiles of the blur's edge test (px per side).
constexpr int kTile = 32;

// Step 1: every standing board as the camera sees it in this frame (a pixel-corner ray takes the
// nearest board it hits on its squares or margin; a ray that hits none sees the background).
template <typename PatternOf, typename AxisIndexOf>
std::vector<BoardView> standingBoardViews(const SimWorld& world, const CameraSpec& camera, double outer, double inner,
                                          bool exhaustive, const PatternOf& pattern, const AxisIndexOf& axisIndex) {
  std::vector<BoardView> views;
  for (const int p : world.upPlacements()) {
    const BoardSpec& b = world.placements()[p].board;
    if (b.type == turntable_calibration::BoardType::kCheckerboard) {
      views.push_back({PlaneIntersector(world.T_camera_board(camera, outer, inner, p).inverse()),
                       AxisRegions{b.squaresMinX(), b.squaresMaxX(), 1.0 / b.square_size, b.margin, b.cols + 1},
                       AxisRegions{b.squaresMinY(), b.squaresMaxY(), 1.0 / b.square_size, b.margin, b.rows + 1}});
    } else {
      const auto& pat = pattern(p);
      const int nx = static_cast<int>(pat.edgesX().size()) - 1, ny = static_cast<int>(pat.edgesY().size()) - 1;
      if (nx + 4 > kAxisStride || ny + 4 > kAxisStride)
        throw std::invalid_argument("renderer: " + b.describe() + " has too many print cells to render");
      const auto &ix = axisIndex(p, 0), &iy = axisIndex(p, 1);
      views.push_back({PlaneIntersector(world.T_camera_board(camera, outer, inner, p).inverse()),
                       AxisRegions{pat.edgesX().front(), pat.edgesX().back(), 0.0, b.margin, nx, &pat.edgesX(),
                                   &ix.lo, ix.inv_width, exhaustive ? nullptr : &ix.start},
                       AxisRegions{pat.edgesY().front(), pat.edgesY().back(), 0.0, b.margin, ny, &pat.edgesY(),
                                   &iy.lo, iy.inv_width, exhaustive ? nullptr : &iy.start}});
    }
  }
  return views;
}

// Step 2 (pass 1): every pixel corner's ray (ray_x, ray_y) hits a board at (bxs, bys), in
// region `codes` (kMissed: none). The outputs are scratch kept between frames.
void traceCornerRays(const std::vector<BoardView>& views, const std::vector<float>& ray_x,
                     const std::vector<float>& ray_y, std::size_t nv, std::vector<int>& codes,
                     std::vector<float>& bxs, std::vector<float>& bys) {
  codes.resize(nv);  // scratch kept between frames (no reallocation per frame)
  bxs.resize(nv);
  bys.resize(nv);
  for (std::size_t k = 0; k < nv; ++k) {
    int rx, ry;
    double bx, by;
    const int b = nearestBoard(views, ray_x[k], ray_y[k], &rx, &ry, &bx, &by);
    if (b >= 0) {
      codes[k] = b * kBoardStride + (rx + kAxisOffset) * kAxisStride + (ry + kAxisOffset);
      bxs[k] = static_cast<float>(bx);
      bys[k] = static_cast<float>(by);
    } else {
      codes[k] = kMissed;
    }
  }
}

// Step 3: the value of each code, a small table per standing board (lut); and per board the
// summed-area table of its black cells (margin and cells: rx, ry in [-1, n]), for the uniformity
// test. Built once for the set of standing boards (kept while its size holds).
template <typename RegionValue>
void buildRegionTables(const std::vector<BoardView>& views, const RegionValue& regionValue, std::vector<float>& lut,
                       std::vector<std::vector<int>>& black_sat) {
  const std::size_t lut_size = views.size() * kBoardStride;
  if (lut.size() == lut_size) return;
  lut.resize(lut_size);
  for (std::size_t c = 0; c < lut_size; ++c) lut[c] = regionValue(static_cast<int>(c));
  black_sat.assign(views.size(), {});
  for (std::size_t b = 0; b < views.size(); ++b) {
    const int w = views[b].ax.n + 2, h = views[b].ay.n + 2;  // cells -1 .. n per axis
    std::vector<int>& sat = black_sat[b];
    sat.assign(static_cast<std::size_t>(w + 1) * (h + 1), 0);
    for (int i = 0; i < w; ++i)
      for (int j = 0; j < h; ++j) {
        const int black = lut[b * kBoardStride + (i - 1 + kAxisOffset) * kAxisStride + (j - 1 + kAxisOffset)] == 0.0f;
        sat[(i + 1) * (h + 1) + j + 1] =
            black + sat[i * (h + 1) + j + 1] + sat[(i + 1) * (h + 1) + j] - sat[i * (h + 1) + j];
      }
  }
}

// What passes 2 and the blur read of one frame: the boards, the pixel-corner rays and their hits,
// and the region tables.
struct FrameHits {
  const std::vector<BoardView>& views;
  const std::vector<float>& ray_x;
  const std::vector<float>& ray_y;
  const std::vector<int>& codes;
  const std::vector<float>& bxs;
  const std::vector<float>& bys;
  const std::vector<float>& lut;
  const std::vector<std::vector<int>>& black_sat;
  int vw;  // pixel corners per row
  float background;
  bool exhaustive;
};

// Whether the cells [xa, xb] x [ya, yb] (-1 .. n: margin and print) of board b are all of one
// colour, and then its value.
bool boxIsUniform(const FrameHits& h, int b, int xa, int xb, int ya, int yb, float* value) {
  const std::vector<int>& sat = h.black_sat[b];
  const int h1 = h.views[b].ay.n + 3;
  ++xa, ++xb, ++ya, ++yb;
  const int black = sat[(xb + 1) * h1 + yb + 1] - sat[xa * h1 + yb + 1] - sat[(xb + 1) * h1 + ya] + sat[xa * h1 + ya];
  if (black != 0 && black != (xb - xa + 1) * (yb - ya + 1)) return false;
  *value = black == 0 ? 1.0f : 0.0f;
  return true;
}

// A pixel (corners i00, i10, i01, i11) lies wholly in one colour when its four corner rays hit
// the same region (regions are convex), or, on one board, when every cell of the box of cells its
// corners fall in has one colour: the board coordinates over the pixel interpolate its corners'
// (below), so they stay within that box. (A marker board's print is a grid of cells, most of them
// beside cells of their own colour: without the second case every pixel on a cell line was
// supersampled.) Returns whether the pixel is uniform, and then its value.
bool pixelIsUniform(const FrameHits& h, std::size_t i00, std::size_t i10, std::size_t i01, std::size_t i11,
                    float* value) {
  const std::vector<int>& codes = h.codes;
  const int c00 = codes[i00], c10 = codes[i10], c01 = codes[i01], c11 = codes[i11];
  if (c00 == c10 && c00 == c01 && c00 == c11) {
    *value = c00 == kMissed ? h.background : h.lut[c00];
    return true;
  }
  if (h.exhaustive || c00 == kMissed || c10 == kMissed || c01 == kMissed || c11 == kMissed) return false;
  const int b = c00 / kBoardStride;
  if (c10 / kBoardStride != b || c01 / kBoardStride != b || c11 / kBoardStride != b) return false;
  const int r00 = c00 % kBoardStride, r10 = c10 % kBoardStride, r01 = c01 % kBoardStride, r11 = c11 % kBoardStride;
  const int x00 = r00 / kAxisStride, x10 = r10 / kAxisStride, x01 = r01 / kAxisStride, x11 = r11 / kAxisStride;
  const int y00 = r00 % kAxisStride, y10 = r10 % kAxisStride, y01 = r01 % kAxisStride, y11 = r11 % kAxisStride;
  // Cell indices + 1 (codes hold rx + kAxisOffset, rx >= -1 on a board): 0 .. n + 1.
  const int xa = std::min({x00, x10, x01, x11}) - (kAxisOffset - 1), xb = std::max({x00, x10, x01, x11}) - (kAxisOffset - 1);
  const int ya = std::min({y00, y10, y01, y11}) - (kAxisOffset - 1), yb = std::max({y00, y10, y01, y11}) - (kAxisOffset - 1);
  return boxIsUniform(h, b, xa - 1, xb - 1, ya - 1, yb - 1, value);
}

// The sample positions of the bins of an edge pixel (fractions (fx, fy) of the pixel) at F bins
// per side. F = 1: the S x S grid; F > 1: a rank-1 lattice of Nb points (Nb distinct positions
// along each axis, so an edge along a pixel row or column is not quantised to the sample rows)
// shifted by a hash of the bin (Cranley-Patterson rotation: what is left of the quantisation
// varies from bin to bin instead of moving a whole edge), wrapped into the bin.
struct BinSamples {
  int F, Nb;
  float inv_samples;
  std::vector<std::pair<double, double>> base, pos;

  BinSamples(int S, int F_) : F(F_) {
    const int Sb = F == 1 ? S : std::max(2, (S + F - 1) / F);
    Nb = F == 1 ? S * S : Sb * Sb;
    int g = static_cast<int>(std::lround(Nb / 1.6180339887498949));  // lattice generator, coprime with Nb
    while (std::gcd(g, Nb) != 1) ++g;
    inv_samples = 1.0f / static_cast<float>(Nb);
    if (F == 1) {
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < S; ++i) base.emplace_back((i + 0.5) / S, (j + 0.5) / S);
    } else {
      for (int i = 0; i < Nb; ++i) base.emplace_back((i + 0.5) / Nb, ((static_cast<long>(i) * g) % Nb + 0.5) / Nb);
    }
    pos.resize(base.size());
  }

  // The samples of bin (bi, bj) of pixel (x, y).
  const std::vector<std::pair<double, double>>& positions(int x, int y, int bi, int bj) {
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
  }
};

// An edge pixel's corners, between which its points are interpolated bilinearly in (fx, fy):
// rays across a board's outline (rays), else the coordinates on board b00 with its regions
// and its value table.
struct EdgePixel {
  bool rays;
  int b00;
  double a00, a10, a01, a11, e00, e10, e01, e11;
  const AxisRegions* ax;
  const AxisRegions* ay;
  const float* board_lut;
};

// The corners of the pixel with corners i00, i10, i01, i11 that straddles an edge.
EdgePixel edgePixelCorners(const FrameHits& h, std::size_t i00, std::size_t i10, std::size_t i01, std::size_t i11) {
  const std::vector<int>& codes = h.codes;
  const int c00 = codes[i00];
  const int b00 = c00 / kBoardStride;
  const bool rays = c00 == kMissed || codes[i10] == kMissed || codes[i01] == kMissed ||
                    codes[i11] == kMissed || codes[i10] / kBoardStride != b00 ||
                    codes[i01] / kBoardStride != b00 || codes[i11] / kBoardStride != b00;
  EdgePixel p;
  p.rays = rays;
  p.b00 = b00;
  p.a00 = rays ? h.ray_x[i00] : h.bxs[i00], p.a10 = rays ? h.ray_x[i10] : h.bxs[i10];
  p.a01 = rays ? h.ray_x[i01] : h.bxs[i01], p.a11 = rays ? h.ray_x[i11] : h.bxs[i11];
  p.e00 = rays ? h.ray_y[i00] : h.bys[i00], p.e10 = rays ? h.ray_y[i10] : h.bys[i10];
  p.e01 = rays ? h.ray_y[i01] : h.bys[i01], p.e11 = rays ? h.ray_y[i11] : h.bys[i11];
  p.ax = rays ? nullptr : &h.views[b00].ax;
  p.ay = rays ? nullptr : &h.views[b00].ay;
  p.board_lut = rays ? nullptr : h.lut.data() + static_cast<std::size_t>(b00) * kBoardStride +
                                     kAxisOffset * kAxisStride + kAxisOffset;
  return p;
}

// The board coordinates (x, y) and cells (cx, cy) of the (F + 1) x (F + 1) bin corners of an
// edge pixel on one board, interpolated as for the samples.
struct BinCorners {
  std::vector<int> cx, cy;
  std::vector<double> x, y;
  explicit BinCorners(int F)
      : cx(static_cast<std::size_t>((F + 1) * (F + 1))), cy(cx.size()), x(cx.size()), y(cx.size()) {}
};

// Fills c with the bin corners of the edge pixel p (on one board) at F bins per side.
void interpolateBinCorners(const EdgePixel& p, int F, BinCorners& c) {
  for (int q = 0; q <= F; ++q)
    for (int r = 0; r <= F; ++r) {
      const double fx = static_cast<double>(r) / F, fy = static_cast<double>(q) / F;
      const double xl = p.a00 + fy * (p.a01 - p.a00), xr = p.a10 + fy * (p.a11 - p.a10);
      const double yl = p.e00 + fy * (p.e01 - p.e00), yr = p.e10 + fy * (p.e11 - p.e10);
      const int k = q * (F + 1) + r;
      c.x[k] = xl + fx * (xr - xl);
      c.y[k] = yl + fx * (yr - yl);
      c.cx[k] = (*p.ax)(c.x[k]);
      c.cy[k] = (*p.ay)(c.y[k]);
    }
}

// A bin (bi, bj) of an edge pixel on one board whose box of corner cells lies on the board
// (margin and print) takes its exact white share (whiteShare), or, when the box has one colour,
// that colour: returns false for the others (across the board's outline), which are sampled.
bool boardBinValue(const FrameHits& h, const EdgePixel& p, const BinCorners& c, int F, int bi, int bj, float* value) {
  const int k00 = bj * (F + 1) + bi, k10 = k00 + 1, k01 = k00 + F + 1, k11 = k01 + 1;
  const int xa = std::min({c.cx[k00], c.cx[k10], c.cx[k01], c.cx[k11]});
  const int xb = std::max({c.cx[k00], c.cx[k10], c.cx[k01], c.cx[k11]});
  const int ya = std::min({c.cy[k00], c.cy[k10], c.cy[k01], c.cy[k11]});
  const int yb = std::max({c.cy[k00], c.cy[k10], c.cy[k01], c.cy[k11]});
  if (!(xa >= -1 && ya >= -1 && xb <= p.ax->n && yb <= p.ay->n)) return false;
  float v;
  if (!h.exhaustive && boxIsUniform(h, p.b00, xa, xb, ya, yb, &v)) {
    *value = v;
  } else {
    const double qx[4] = {c.x[k00], c.x[k10], c.x[k11], c.x[k01]};
    const double qy[4] = {c.y[k00], c.y[k10], c.y[k11], c.y[k01]};
    const float* board_lut = p.board_lut;
    *value = whiteShare(qx, qy, *p.ax, *p.ay, xa, xb, ya, yb,
                        [&](int i, int j) { return board_lut[i * kAxisStride + j]; });
  }
  return true;
}

// The mean of the samples of bin (bi, bj) of the edge pixel p at (x, y): rays across an outline
// (sampleRay), else board points.
template <typename SampleRay>
float sampledBinValue(const EdgePixel& p, BinSamples& samples, const SampleRay& sampleRay, int x, int y, int bi,
                      int bj) {
  float sum = 0.0f;
  for (const auto& [fx, fy] : samples.positions(x, y, bi, bj)) {
    const double xl = p.a00 + fy * (p.a01 - p.a00), xr = p.a10 + fy * (p.a11 - p.a10);
    const double yl = p.e00 + fy * (p.e01 - p.e00), yr = p.e10 + fy * (p.e11 - p.e10);
    const double u = xl + fx * (xr - xl), v = yl + fx * (yr - yl);
    sum += p.rays ? sampleRay(u, v) : p.board_lut[(*p.ax)(u) * kAxisStride + (*p.ay)(v)];
  }
  return sum * samples.inv_samples;
}

// The pixels [x0, x1) x [y0, y1) of the frame.
struct PixelRect {
  int x0, y0, x1, y1;
};

// Step 4 (pass 2): the pixels of r at F bins per side into out ((y1 - y0)·F x (x1 - x0)·F).
// Uniform pixels take their region's value; pixels that straddle an edge of a board's print take
// its exact area coverage (whiteShare): when the four corners are on the same board, its board
// coordinates are interpolated bilinearly between the corners (the perspective map is affine to
// ~1e-6 px over a pixel), so the pixel (or bin) is a quadrilateral of the board plane. Across a
// board's outline (background, or another board) the rays are sampled instead (BinSamples).
// F = 1: one value per pixel (its area coverage; outline pixels: S x S samples). F > 1: the
// irradiance at 1/F px, for a blur applied before the pixel's area integration.
// supersample false: the pixels that straddle an edge are left unset (all of them lie in tiles
// that the blur renders again).
template <typename SampleRay>
void fillPixels(const FrameHits& h, int S, const SampleRay& sampleRay, const PixelRect& r, int F, cv::Mat& out,
                bool supersample) {
  BinSamples samples(S, F);
  out.create((r.y1 - r.y0) * F, (r.x1 - r.x0) * F, CV_32F);
  BinCorners corners(F);
  for (int y = r.y0; y < r.y1; ++y) {
    const std::size_t top = static_cast<std::size_t>(y) * h.vw, bottom = top + h.vw;
    for (int x = r.x0; x < r.x1; ++x) {
      const std::size_t i00 = top + x, i10 = i00 + 1, i01 = bottom + x, i11 = i01 + 1;
      float v;
      if (pixelIsUniform(h, i00, i10, i01, i11, &v)) {
        for (int bj = 0; bj < F; ++bj) {
          float* row = out.ptr<float>((y - r.y0) * F + bj) + (x - r.x0) * F;
          for (int bi = 0; bi < F; ++bi) row[bi] = v;
        }
        continue;
      }
      if (!supersample) continue;  // a pixel of a tile the blur renders again
      const EdgePixel p = edgePixelCorners(h, i00, i10, i01, i11);
      if (!p.rays) interpolateBinCorners(p, F, corners);
      for (int bj = 0; bj < F; ++bj) {
        float* row = out.ptr<float>((y - r.y0) * F + bj) + (x - r.x0) * F;
        for (int bi = 0; bi < F; ++bi) {
          if (!p.rays && boardBinValue(h, p, corners, F, bi, bj, &row[bi])) continue;
          row[bi] = sampledBinValue(p, samples, sampleRay, x, y, bi, bj);
        }
      }
    }
  }
}

// The blur's Gaussian at F bins per pixel: its sigma (sf) and size (k) in bins, and its reach
// in px (the kernel's radius and one).
struct BlurKernel {
  int F;
  double sf;
  int k;
  int reach;
};

BlurKernel blurKernel(double blur_sigma, int F) {
  const double sf = blur_sigma * F;
  const int k = 2 * static_cast<int>(std::ceil(4.0 * sf)) + 1;
  const int reach = static_cast<int>(std::ceil(4.0 * blur_sigma)) + 1;  // px: the kernel's radius and one
  return {F, sf, k, reach};
}

// Step 5: the summed-area table of the pixels that straddle an edge (not uniform).
cv::Mat edgePixelIntegral(const FrameHits& h, int width, int height) {
  cv::Mat edge(height, width, CV_8U);
  for (int y = 0; y < height; ++y) {
    const std::size_t top = static_cast<std::size_t>(y) * h.vw, bottom = top + h.vw;
    uchar* e = edge.ptr<uchar>(y);
    for (int x = 0; x < width; ++x) {
      float v;
      e[x] = !pixelIsUniform(h, top + x, top + x + 1, bottom + x, bottom + x + 1, &v);
    }
  }
  cv::Mat integral;
  cv::integral(edge, integral, CV_32S);
  return integral;
}

// One row of tiles [ty, ty1) and the rows [py0, py1) that the blur reaches from it.
struct TileRow {
  int ty, ty1, py0, py1;
};

// The tiles of the row whose blur reaches an edge pixel: busy[t] (else uniform: the blur of one
// value is that value). Returns the first and the last of them (last < 0: none).
std::pair<int, int> markBusyTiles(const cv::Mat& integral, const TileRow& row, int width, int reach,
                                  std::vector<char>& busy) {
  const int n_tx = static_cast<int>(busy.size());
  int first = n_tx, last = -1;
  for (int t = 0; t < n_tx; ++t) {
    const int tx = t * kTile, tx1 = std::min(width, tx + kTile);
    const int px0 = std::max(0, tx - reach), px1 = std::min(width, tx1 + reach);
    const int edges = integral.at<int>(row.py1, px1) - integral.at<int>(row.py0, px1) -
                      integral.at<int>(row.py1, px0) + integral.at<int>(row.py0, px0);
    busy[t] = edges != 0;  // else uniform: the blur of one value is that value
    if (busy[t]) { first = std::min(first, t); last = t; }
  }
  return {first, last};
}

// Blurs the run of tiles [t, t1) of a row as one window of the row's band of bins (its columns
// from px bx0), into blurred: the bins blurred, then averaged over each pixel's F x F bins.
void blurTileRun(const cv::Mat& band, int bx0, int t, int t1, const TileRow& row, const BlurKernel& kernel, int width,
                 cv::Mat& sub, cv::Mat& down, cv::Mat& blurred) {
  const int F = kernel.F, reach = kernel.reach, k = kernel.k;
  const double sf = kernel.sf;
  const int ty = row.ty, ty1 = row.ty1, py0 = row.py0, py1 = row.py1;
  const int rx0 = t * kTile, rx1 = std::min(width, t1 * kTile);
  const int px0 = std::max(0, rx0 - reach), px1 = std::min(width, rx1 + reach);
  cv::GaussianBlur(band(cv::Rect((px0 - bx0) * F, 0, (px1 - px0) * F, (py1 - py0) * F)), sub, cv::Size(k, k), sf, sf,
                   cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
  cv::resize(sub, down, cv::Size(px1 - px0, py1 - py0), 0.0, 0.0, cv::INTER_AREA);  // exact F x F means
  down(cv::Rect(rx0 - px0, ty - py0, rx1 - rx0, ty1 - ty)).copyTo(blurred(cv::Rect(rx0, ty, rx1 - rx0, ty1 - ty)));
}

// Step 6: the blur. The optics blur the light before the pixels integrate it. Where a tile and
// the blur's reach around it hold no edge, the blurred light is the tile's one value (from out);
// elsewhere the irradiance at 1/F px is blurred there (a kernel sampled finely enough to be the
// continuous Gaussian), then averaged over each pixel's F x F bins. (Blurring the pixel values
// instead, with a kernel sampled at whole pixels, is a staircase of pixel-wide steps rather than
// a Gaussian: it pulled the corners found on the frames by up to 0.02 px towards the pixel
// borders, the same in every frame of the same pose.)
// Per row of tiles: the bins of the band the row's edge tiles reach, filled once (fill); each
// run of consecutive edge tiles blurred as one window of it (no bin filled or blurred twice along
// a row). The window's border lies `reach` px beyond its tiles, farther than the kernel's radius,
// so a tile's values do not depend on where its window ends (BORDER_ISOLATED: the window's own
// border, replicated, as before at the image's). exhaustive: one window per tile.
template <typename Fill>
cv::Mat blurEdgeTiles(const cv::Mat& out, const cv::Mat& integral, const BlurKernel& kernel, int width, int height,
                      bool exhaustive, const Fill& fill) {
  const int reach = kernel.reach;
  cv::Mat blurred = out.clone(), band, sub, down;
  const int n_tx = (width + kTile - 1) / kTile;
  std::vector<char> busy(static_cast<std::size_t>(n_tx));
  for (int ty = 0; ty < height; ty += kTile) {
    const int ty1 = std::min(height, ty + kTile);
    const TileRow row{ty, ty1, std::max(0, ty - reach), std::min(height, ty1 + reach)};
    const auto [first, last] = markBusyTiles(integral, row, width, reach, busy);
    if (last < 0) continue;
    const int bx0 = std::max(0, first * kTile - reach), bx1 = std::min(width, std::min(width, (last + 1) * kTile) + reach);
    fill(PixelRect{bx0, row.py0, bx1, row.py1}, kernel.F, band, true);
    for (int t = first; t <= last;) {
      if (!busy[t]) { ++t; continue; }
      int t1 = t;
      while (t1 <= last && busy[t1] && !(exhaustive && t1 > t)) ++t1;
      blurTileRun(band, bx0, t, t1, row, kernel, width, sub, down, blurred);
      t = t1;
    }
  }
  return blurred;
}

}  // namespace

cv::Mat Renderer::renderIrradiance(double outer, double inner) const { return irradiance(outer, inner, 0.0); }

cv::Mat Renderer::irradiance(double outer, double inner, double blur_sigma) const {
  const std::vector<BoardView> views = standingBoardViews(
      world_, camera_, outer, inner, exhaustive_,
      [this](int p) -> const turntable_calibration::BoardPattern& { return pattern(p); },
      [this](int p, int axis) -> const AxisIndex& { return axisIndex(p, axis); });
  const float background = static_cast<float>(camera_.image.background_level);
  auto sampleRay = [&](double x, double y) {  // the value a ray sees
    int rx, ry;
    double bx, by;
    const int k = nearestBoard(views, x, y, &rx, &ry, &bx, &by);
    return k < 0 ? background : regionValue(k, rx, ry);
  };

  const int vw = width_ + 1, vh = height_ + 1;
  traceCornerRays(views, ray_x_, ray_y_, static_cast<std::size_t>(vw) * vh, codes_, bxs_, bys_);
  buildRegionTables(views, [this](int code) { return regionValue(code); }, lut_, black_sat_);
  const FrameHits hits{views, ray_x_, ray_y_, codes_, bxs_, bys_, lut_, black_sat_, vw, background, exhaustive_};
  const int S = camera_.image.supersampling;
  auto fill = [&](const PixelRect& r, int F, cv::Mat& out, bool supersample) {
    fillPixels(hits, S, sampleRay, r, F, out, supersample);
  };

  cv::Mat out;
  fill(PixelRect{0, 0, width_, height_}, 1, out, !(blur_sigma > 0.0) || exhaustive_);
  if (!(blur_sigma > 0.0)) return out;
  const cv::Mat integral = edgePixelIntegral(hits, width_, height_);
  return blurEdgeTiles(out, integral, blurKernel(blur_sigma, kBlurSubpixels), width_, height_, exhaustive_, fill);
}

cv::Mat Renderer::renderMono8(double outer, double inner) {
  return sensor(irradiance(outer, inner, blur_ ? camera_.image.blur_sigma : 0.0));
}

cv::Mat Renderer::sensor(const cv::Mat& e) {
  const ImageModel& m = camera_.image;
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

// ------------------------------------------------------------------ exposure over the motion

Exposure Renderer::exposure() const {
  Exposure x;
  x.duration = camera_.image.exposure_s;
  x.line_delay = camera_.image.rolling_shutter_line_delay_us * 1e-6;
  return x;
}

cv::Mat Renderer::renderIrradiance(const JointPath& path, const Exposure& exposure) const {
  return irradiance(path, exposure, 0.0);
}

cv::Mat Renderer::renderMono8(const JointPath& path, const Exposure& exposure) {
  return sensor(irradiance(path, exposure, blur_ ? camera_.image.blur_sigma : 0.0));
}

cv::Mat Renderer::renderBgr8(const JointPath& path, const Exposure& exposure) {
  cv::Mat mono = renderMono8(path, exposure), bgr;
  cv::cvtColor(mono, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

namespace {

// Probe intervals of the travel estimate: the motion over an exposure is smooth (a trapezoid
// profile, a ringing of a few Hz), so its peak speed is found on 8 parts of the span.
constexpr int kTravelProbes = 8;

// Pixels per side of the grid whose board points join the corners and the outline in the
// travel estimate (a board seen only in part, its corners outside the image).
constexpr int kTravelGrid = 9;

// The integral over [a, b] of the hat function of a grid point s_k with spacing h (1 at s_k, 0
// from s_k ± h on): the weight of sub-frame k in a row exposed over [a, b].
double hatIntegral(double a, double b, double s_k, double h) {
  auto H = [](double u) {  // the integral of the unit hat from -inf to u
    if (u <= -1.0) return 0.0;
    if (u <= 0.0) return 0.5 * (u + 1.0) * (u + 1.0);
    if (u <= 1.0) return 1.0 - 0.5 * (1.0 - u) * (1.0 - u);
    return 1.0;
  };
  return h * (H((b - s_k) / h) - H((a - s_k) / h));
}

}  // namespace

double Renderer::peakImageTravel(const JointPath& path, double s0, double s1) const {
  if (!(s1 > s0)) return 0.0;
  const auto& in = camera_.intrinsics;
  // The board points to follow, per standing placement (board frame): the corners, the outline's
  // four corners, and the points that a grid of pixels sees at the middle of the span.
  const JointAngles mid = path(0.5 * (s0 + s1));
  std::vector<std::pair<int, Eigen::Vector3d>> points;
  for (const int p : world_.upPlacements()) {
    const BoardSpec& b = world_.placements()[p].board;
    for (const auto& X : b.corners()) points.emplace_back(p, X);
    const double x0 = b.squaresMinX() - b.margin, x1 = b.squaresMaxX() + b.margin;
    const double y0 = b.squaresMinY() - b.margin, y1 = b.squaresMaxY() + b.margin;
    for (const auto& X : {Eigen::Vector3d(x0, y0, 0), Eigen::Vector3d(x1, y0, 0), Eigen::Vector3d(x0, y1, 0),
                          Eigen::Vector3d(x1, y1, 0)})
      points.emplace_back(p, X);
    const PlaneIntersector plane(world_.T_camera_board(camera_, mid.outer, mid.inner, p).inverse());
    for (int gy = 0; gy < kTravelGrid; ++gy)
      for (int gx = 0; gx < kTravelGrid; ++gx) {
        const Eigen::Vector3d ray =
            in.unproject(Eigen::Vector2d((width_ - 1.0) * gx / (kTravelGrid - 1), (height_ - 1.0) * gy / (kTravelGrid - 1)));
        double bx, by;
        if (plane.intersect(ray.x() / ray.z(), ray.y() / ray.z(), &bx, &by) && bx >= x0 && bx <= x1 && by >= y0 &&
            by <= y1)
          points.emplace_back(p, Eigen::Vector3d(bx, by, 0.0));
      }
  }
  // Each point's image at the probe times; a step counts when it ends or starts near the image
  // (and both ends lie within half an image of it: far outside, a polynomial lens maps nonsense).
  auto near = [&](const Eigen::Vector2d& uv, double margin) {
    return uv.x() >= -margin && uv.y() >= -margin && uv.x() <= width_ - 1 + margin && uv.y() <= height_ - 1 + margin;
  };
  const double far = 0.5 * std::max(width_, height_);
  std::vector<Eigen::Isometry3d> T_C_W;  // per probe time, per standing placement
  const std::vector<int>& up = world_.upPlacements();
  for (int j = 0; j <= kTravelProbes; ++j) {
    const JointAngles a = path(s0 + (s1 - s0) * j / kTravelProbes);
    for (const int p : up) T_C_W.push_back(world_.T_camera_board(camera_, a.outer, a.inner, p));
  }
  auto slot = [&](int p) { return static_cast<std::size_t>(std::find(up.begin(), up.end(), p) - up.begin()); };
  double peak = 0.0;
  for (const auto& [p, X] : points) {
    const std::size_t k = slot(p);
    Eigen::Vector2d prev;
    bool prev_ok = false;
    for (int j = 0; j <= kTravelProbes; ++j) {
      Eigen::Vector2d uv;
      const bool ok = in.project(T_C_W[j * up.size() + k] * X, &uv) && near(uv, far);
      if (ok && prev_ok && (near(uv, 2.0) || near(prev, 2.0))) peak = std::max(peak, (uv - prev).norm());
      prev = uv;
      prev_ok = ok;
    }
  }
  return peak * kTravelProbes;
}

cv::Mat Renderer::irradiance(const JointPath& path, const Exposure& x, double blur_sigma) const {
  if (x.instantaneous()) {
    last_subframes_ = 1;
    const JointAngles a = path(0.0);
    return irradiance(a.outer, a.inner, blur_sigma);
  }
  const double span = x.span(height_);
  const double step = x.max_step_px > 0.0 ? x.max_step_px : std::max(0.1, blur_sigma / 3.0);
  const double travel = peakImageTravel(path, 0.0, span);
  if (!(travel > kStillTravelPx)) {  // nothing moves (or all but): the frame at the span's midpoint
    last_subframes_ = 1;
    const JointAngles a = path(0.5 * span);
    return irradiance(a.outer, a.inner, blur_sigma);
  }
  const int n = static_cast<int>(std::clamp(std::ceil(travel / step - 1e-9), 1.0, static_cast<double>(kMaxSubframes)));
  cv::Mat sum = cv::Mat::zeros(height_, width_, CV_32F);
  if (!(x.line_delay > 0.0)) {  // global shutter: the midpoint rule
    last_subframes_ = n;
    if (n == 1) {
      const JointAngles a = path(0.5 * x.duration);
      return irradiance(a.outer, a.inner, blur_sigma);
    }
    for (int k = 0; k < n; ++k) {
      const JointAngles a = path((k + 0.5) * x.duration / n);
      sum += irradiance(a.outer, a.inner, blur_sigma);
    }
    return sum * (1.0 / n);
  }
  // Rolling shutter: sub-frames at s_k = k·h, k = 0..n, interpolated linearly in time; row r takes
  // the integral of that interpolation over its exposure (duration 0: its value at r·line_delay).
  last_subframes_ = n + 1;
  const double h = span / n;
  std::vector<float> weight(static_cast<std::size_t>(height_));
  for (int k = 0; k <= n; ++k) {
    const double s_k = k * h;
    bool any = false;
    for (int r = 0; r < height_; ++r) {
      const double a = r * x.line_delay;
      const double w = x.duration > 0.0 ? hatIntegral(a, a + x.duration, s_k, h) / x.duration
                                        : std::max(0.0, 1.0 - std::abs(a - s_k) / h);
      weight[r] = static_cast<float>(w);
      any = any || w > 0.0;
    }
    if (!any) continue;
    const JointAngles a = path(s_k);
    const cv::Mat frame = irradiance(a.outer, a.inner, blur_sigma);
    for (int r = 0; r < height_; ++r) {
      if (weight[r] == 0.0f) continue;
      const float* f = frame.ptr<float>(r);
      float* o = sum.ptr<float>(r);
      for (int c = 0; c < width_; ++c) o[c] += weight[r] * f[c];
    }
  }
  return sum;
}

}  // namespace rig_sim
