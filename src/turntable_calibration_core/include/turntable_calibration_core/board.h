// The planar calibration targets: one description (BoardSpec) for every board type.
//
// Every board is a grid of corners, `cols` x `rows`, with ids row-major: id = r · cols + c. What
// differs between the types is where a corner lies on the board and what is printed around it:
//
//   checkerboard  cols x rows INNER corners of a checker of square_size; corner (r, c) at
//                 (c·s, r·s, 0). Seen only as a whole (its corners have no identities).
//   charuco       OpenCV's ChArUco board of squares_x x squares_y squares (cols = squares_x - 1,
//                 rows = squares_y - 1 chessboard corners, ids as OpenCV's charucoIds), square
//                 side square_size, markers of marker_size from an OpenCV predefined dictionary
//                 in the white squares, ids first_marker_id + k row-major from the top. Corner
//                 (r, c) at ((c+1)·s, (r+1)·s, 0), OpenCV's object points: the board frame is the
//                 print seen from the front, x right, y down, origin at the outer top-left corner.
//                 Seen in part: every corner with a detected neighbouring marker has its id.
//   aprilgrid     Kalibr's AprilGrid: tag_cols x tag_rows tag36h11 tags (ids row-major from the
//                 print's BOTTOM-left, as Kalibr prints them) of tag_size (edge to edge of the
//                 black border, 2 bits wide), tag_spacing · tag_size apart, with a black square
//                 in every gap crossing (so every tag corner is an X-junction). cols = 2·tag_cols,
//                 rows = 2·tag_rows corners, ids exactly as Kalibr numbers them (its point index:
//                 tag t's corners are base, base+1, base+cols+1, base+cols with
//                 base = (t / tag_cols)·2·cols + (t % tag_cols)·2). Kalibr's target frame has y
//                 up the print and z out of it; ours is that frame turned 180° about its x axis
//                 (y down the print, z into it, as for every board here), so the corner of Kalibr
//                 position (x, y, 0) is at (x, -y, 0) here. Seen in part, tag by tag.
//
// Every board frame: z into the board (away from a camera that sees its printed face).
//
// Checkerboard colour convention (renderers and detection share it): the square whose top-left
// corner is the inner corner (r, c) — i.e. x in (c·s, (c+1)·s), y in (r·s, (r+1)·s) — is BLACK
// when (r + c) is even; squares extend one beyond the inner corners on every side (cols+1 by
// rows+1 squares), and a white margin surrounds them. So the square between corners 0, 1, cols
// and cols+1 is black. With cols + rows odd (e.g. 9 x 6) the two 180°-rotated orderings differ in
// colour, which is how the detector orders the corners unambiguously; boards with cols + rows
// even, or square boards, are refused as ambiguous.
//
// ChArUco layouts (measured with Debian's OpenCV 4.6.0, cv::aruco::CharucoBoard::create and
// draw()): the top-left square is black whatever the number of rows (`layout: opencv`, also the
// default of OpenCV 4.7 and later). Boards printed by OpenCV before 4.6 (and by later versions
// with CharucoBoard::setLegacyPattern(true)) start with a WHITE top-left square when the number
// of rows (squares_y) is even (`layout: opencv_legacy`); with an odd number of rows both layouts
// are the same board.
#pragma once

#include "turntable_calibration_core/exceptions.h"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace turntable_calibration {

enum class BoardType { kCheckerboard, kCharuco, kAprilGrid };
enum class CharucoLayout { kOpenCV, kOpenCVLegacy };

/// "checkerboard", "charuco", "aprilgrid".
std::string boardTypeName(BoardType type);

/// One marker (ArUco marker of a ChArUco board, AprilTag of an AprilGrid) on its board.
struct BoardMarker {
  int id = 0;  // the dictionary's id
  // Board-frame corners (z = 0) in the order cv::aruco::detectMarkers returns them: the top-left,
  // top-right, bottom-right, bottom-left corner of the marker's image as the dictionary draws it.
  std::array<Eigen::Vector2d, 4> corners;
  // The board's corner id at each of `corners` (AprilGrid), or -1 (ChArUco: a marker's corners
  // are not board corners).
  std::array<int, 4> corner_ids{{-1, -1, -1, -1}};
};

struct BoardSpec {
  BoardType type = BoardType::kCheckerboard;
  int cols = 9;              // corners along x (checkerboard: inner corners; see above)
  int rows = 6;              // corners along y
  double square_size = 0.05; // metres: checker/ChArUco square side; AprilGrid: tag_size
  // ChArUco only.
  double marker_size = 0.0;  // metres, side of the marker's black outline
  std::string dictionary;    // an OpenCV predefined dictionary, e.g. "DICT_5X5_1000"
  CharucoLayout layout = CharucoLayout::kOpenCV;
  int first_marker_id = 0;   // the id of the board's first marker (a board cut from an id range)
  // AprilGrid only.
  double tag_spacing = 0.3;  // the gap between tags as a fraction of tag_size (Kalibr's tagSpacing)

  /// The three kinds, validated (throw BoardSizeError naming the problem).
  static BoardSpec checkerboard(int inner_cols, int inner_rows, double square_size);
  static BoardSpec charuco(int squares_x, int squares_y, double square_size, double marker_size,
                           const std::string& dictionary, CharucoLayout layout = CharucoLayout::kOpenCV,
                           int first_marker_id = 0);
  static BoardSpec aprilgrid(int tag_cols, int tag_rows, double tag_size, double tag_spacing);

  int numCorners() const { return cols * rows; }
  /// True when a view of a part of the board can be used (every corner has its identity).
  bool partialViews() const { return type != BoardType::kCheckerboard; }

  Eigen::Vector3d cornerPosition(int id) const {
    const int c = id % cols, r = id / cols;
    switch (type) {
      case BoardType::kCharuco:
        return Eigen::Vector3d((c + 1) * square_size, (r + 1) * square_size, 0.0);
      case BoardType::kAprilGrid: {
        const double pitch = (1.0 + tag_spacing) * square_size;
        return Eigen::Vector3d((c / 2) * pitch + (c % 2) * square_size, -((r / 2) * pitch + (r % 2) * square_size), 0.0);
      }
      case BoardType::kCheckerboard:
      default:
        return Eigen::Vector3d(c * square_size, r * square_size, 0.0);
    }
  }

  std::vector<Eigen::Vector3d> cornerPositions() const {
    std::vector<Eigen::Vector3d> out;
    out.reserve(numCorners());
    for (int id = 0; id < numCorners(); ++id) out.push_back(cornerPosition(id));
    return out;
  }

  /// Squares along x and y (checkerboard: cols+1 x rows+1; ChArUco: squares_x x squares_y);
  /// AprilGrid: tags along x and y.
  int unitsX() const { return type == BoardType::kAprilGrid ? cols / 2 : cols + 1; }
  int unitsY() const { return type == BoardType::kAprilGrid ? rows / 2 : rows + 1; }

  /// The printed pattern's extent in the board frame (without a white margin around it).
  double patternMinX() const;
  double patternMaxX() const;
  double patternMinY() const;
  double patternMaxY() const;

  /// The markers of a ChArUco board or an AprilGrid, in id order (empty for a checkerboard).
  std::vector<BoardMarker> markers() const;
  int numMarkers() const {
    if (type == BoardType::kCharuco) return (unitsX() * unitsY()) / 2;
    if (type == BoardType::kAprilGrid) return unitsX() * unitsY();
    return 0;
  }
  /// Bits per side of the markers' data (ArUco 4x4: 4; tag36h11: 6) and their black border width
  /// in bits (ChArUco 1, AprilGrid 2 as Kalibr prints them).
  int markerDataBits() const;
  int markerBorderBits() const { return type == BoardType::kAprilGrid ? 2 : 1; }
  /// The OpenCV predefined dictionary of the markers (AprilGrid: "DICT_APRILTAG_36h11").
  std::string markerDictionary() const { return type == BoardType::kAprilGrid ? "DICT_APRILTAG_36h11" : dictionary; }

  /// "charuco 12x9 squares of 60 mm, DICT_5X5_1000 markers of 45 mm" etc. (for messages).
  std::string describe() const;

  /// True if the checkerboard square with top-left inner corner (r, c) is black (r, c may be -1 .. rows/cols-1).
  static bool isBlackSquare(int r, int c) { return ((r + c) % 2 + 2) % 2 == 0; }
  /// ChArUco: true if square (x, y) (x right, y down from the top-left square) is black.
  bool charucoSquareIsBlack(int x, int y) const {
    const bool legacy = layout == CharucoLayout::kOpenCVLegacy && unitsY() % 2 == 0;
    return ((x + y) % 2 == 0) != legacy;
  }

  /// The same printed board (type, grid, sizes, dictionary, layout, ids).
  bool sameBoard(const BoardSpec& o) const {
    return type == o.type && cols == o.cols && rows == o.rows && square_size == o.square_size &&
           marker_size == o.marker_size && dictionary == o.dictionary && layout == o.layout &&
           first_marker_id == o.first_marker_id && tag_spacing == o.tag_spacing;
  }

  /// The first and last marker id on the board (-1, -2 for a checkerboard).
  int firstMarkerId() const { return partialViews() ? (type == BoardType::kCharuco ? first_marker_id : 0) : -1; }
  int lastMarkerId() const { return partialViews() ? firstMarkerId() + numMarkers() - 1 : -2; }
  /// True when both boards carry markers of one dictionary with ids in common: in one image
  /// their markers cannot be told apart (boards with ids are told apart by their marker ids).
  bool sharesMarkerIds(const BoardSpec& o) const {
    return partialViews() && o.partialViews() && markerDictionary() == o.markerDictionary() &&
           firstMarkerId() <= o.lastMarkerId() && o.firstMarkerId() <= lastMarkerId();
  }

  /// Throws BoardSizeError naming the problem.
  void validate(const std::string& where = "board") const;
};

/// The printed face of a board as a function of the board-plane point, for renderers: the
/// pattern is uniform on every cell of a rectilinear grid (edgesX() x edgesY()), so a renderer
/// can label points by their cell and take the cell's colour. The markers' bits come from
/// OpenCV's dictionaries (AprilGrid: tag36h11 as Kalibr's target generator prints it).
class BoardPattern {
 public:
  explicit BoardPattern(const BoardSpec& board);
  const BoardSpec& board() const { return board_; }
  /// Increasing cell boundaries along x / y, from patternMin to patternMax.
  const std::vector<double>& edgesX() const { return edges_x_; }
  const std::vector<double>& edgesY() const { return edges_y_; }
  /// The cell of a coordinate: 0 .. edges.size()-2, or -1 before / edges.size()-1 after.
  static int cellOf(const std::vector<double>& edges, double v);
  /// True where the print is black (white outside the pattern).
  bool isBlack(double x, double y) const;
  /// The colour of cell (ix, iy) (its centre).
  bool cellIsBlack(int ix, int iy) const;

 private:
  BoardSpec board_;
  std::vector<double> edges_x_, edges_y_;
  std::vector<std::vector<unsigned char>> bits_;  // per marker (index), data bits row-major, 1 = white as drawn
  std::vector<BoardMarker> markers_;
  std::vector<int> square_marker_;  // ChArUco: marker index of each square (row-major), -1 black
};

}  // namespace turntable_calibration
