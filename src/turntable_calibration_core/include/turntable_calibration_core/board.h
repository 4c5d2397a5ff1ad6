// The planar checkerboard target.
//
// Board frame W: corner (row r, col c) at (c·s, r·s, 0), rows along +y, columns along +x, z into
// the board (away from a camera that sees its printed face). Corner ids are row-major:
// id = r · cols + c, where cols and rows count INNER corners.
//
// Colour convention (renderers and detection share it): the square whose top-left corner is the
// inner corner (r, c) — i.e. x in (c·s, (c+1)·s), y in (r·s, (r+1)·s) — is BLACK when (r + c) is
// even; squares extend one beyond the inner corners on every side (cols+1 by rows+1 squares), and
// a white margin surrounds them. So the square between corners 0, 1, cols and cols+1 is black.
// With cols + rows odd (e.g. 9 x 6) the two 180°-rotated orderings differ in colour, which is how
// the detector orders the corners unambiguously; boards with cols + rows even, or square boards,
// are refused as ambiguous.
#pragma once

#include "turntable_calibration_core/exceptions.h"

#include <Eigen/Core>

#include <cmath>
#include <string>
#include <vector>

namespace turntable_calibration {

struct BoardSpec {
  int cols = 9;              // inner corners along x
  int rows = 6;              // inner corners along y
  double square_size = 0.05; // metres

  int numCorners() const { return cols * rows; }

  Eigen::Vector3d cornerPosition(int id) const {
    return Eigen::Vector3d((id % cols) * square_size, (id / cols) * square_size, 0.0);
  }

  std::vector<Eigen::Vector3d> cornerPositions() const {
    std::vector<Eigen::Vector3d> out;
    out.reserve(numCorners());
    for (int id = 0; id < numCorners(); ++id) out.push_back(cornerPosition(id));
    return out;
  }

  /// True if the square with top-left inner corner (r, c) is black (r, c may be -1 .. rows/cols-1).
  static bool isBlackSquare(int r, int c) { return ((r + c) % 2 + 2) % 2 == 0; }

  /// Throws BoardSizeError naming the problem.
  void validate(const std::string& where = "board") const {
    if (cols < 3 || rows < 3)
      throw BoardSizeError(where + ": inner_corners must be at least 3 x 3, got " +
                           std::to_string(cols) + " x " + std::to_string(rows));
    if (cols == rows || (cols + rows) % 2 == 0)
      throw BoardSizeError(where + ": a " + std::to_string(cols) + " x " + std::to_string(rows) +
                           " board is symmetric, so its corner order is ambiguous; use one even "
                           "and one odd count of inner corners (e.g. 9 x 6)");
    if (!(square_size > 0.0) || !std::isfinite(square_size))
      throw BoardSizeError(where + ": square_size must be a positive number of metres");
  }
};

}  // namespace turntable_calibration
