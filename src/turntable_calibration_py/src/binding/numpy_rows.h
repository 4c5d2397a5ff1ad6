// numpy helpers of the binding: an (N, k) or (k,) array of doubles read row by row, and outputs
// shaped like the input (a single row in -> a single row out).
#pragma once

#include "turntable_calibration_core/exceptions.h"

#include <Eigen/Geometry>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

namespace turntable_calibration_py {

/// A 4x4 rigid transform from Python as an Isometry3d; InvalidInput (naming `what`) when it has a
/// non-finite entry or its last row is not (0, 0, 0, 1).
inline Eigen::Isometry3d toIsometry(const Eigen::Matrix4d& T, const char* what) {
  if (!T.allFinite())
    throw turntable_calibration::InvalidInput(std::string(what) + ": the 4x4 transform has a NaN or infinite entry");
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw turntable_calibration::InvalidInput(std::string(what) +
                                              ": the last row of a 4x4 transform must be (0, 0, 0, 1)");
  Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  I.linear() = T.topLeftCorner<3, 3>();
  I.translation() = T.topRightCorner<3, 1>();
  return I;
}

namespace py = pybind11;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// Rows of `k` doubles: accepts shape (N, k) or (k,) (then `single` is true); anything else is a
/// ValueError naming the argument and the shape expected.
struct Rows {
  DoubleArray a;
  py::ssize_t n = 0;
  bool single = false;
  int k = 0;
  const double* row(py::ssize_t i) const { return a.data() + i * k; }
};

inline Rows asRows(const py::handle& obj, int k, const char* what) {
  Rows r;
  r.k = k;
  r.a = DoubleArray::ensure(obj);
  if (!r.a) throw py::value_error(std::string(what) + ": expected an array of numbers");
  if (r.a.ndim() == 1 && r.a.shape(0) == k) {
    r.n = 1;
    r.single = true;
  } else if (r.a.ndim() == 2 && r.a.shape(1) == k) {
    r.n = r.a.shape(0);
  } else {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < r.a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(r.a.shape(i));
    throw py::value_error(std::string(what) + ": expected shape (N, " + std::to_string(k) + ") or (" +
                          std::to_string(k) + ",), got " + shape + ")");
  }
  return r;
}

/// An output of n rows of `shape` (e.g. {2} or {2, 3}); without the leading N when `single`.
inline DoubleArray outRows(const Rows& in, std::vector<py::ssize_t> shape) {
  if (!in.single) shape.insert(shape.begin(), in.n);
  return DoubleArray(shape);
}

inline py::object outMask(const Rows& in, const std::vector<bool>& ok) {
  if (in.single) return py::bool_(ok[0]);
  py::array_t<bool> m(in.n);
  auto w = m.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < in.n; ++i) w(i) = ok[i];
  return std::move(m);
}

}  // namespace turntable_calibration_py
