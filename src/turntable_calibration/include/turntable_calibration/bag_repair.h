// Damaged bags: the one reindex is the reindex_bag program of this package (the rosbag library's
// reindex; the C++ rosbag API has none). calibrate_bag runs it through reindexBagCopy(), the
// capture sequencer's --resume through capture_sequencer.bagio; both with an argv, never a shell.
#pragma once

#include <rosbag/bag.h>

#include <filesystem>
#include <memory>
#include <string>

namespace turntable_calibration {

/// The installed reindex_bag (beside the running executable, else in this package's install
/// folder); throws std::runtime_error when it is not there.
std::string reindexHelperPath();

/// Runs `reindex_bag DAMAGED REPAIRED`: REPAIRED becomes an indexed copy of what DAMAGED holds up
/// to the damage; DAMAGED is not modified. Throws std::runtime_error when it cannot be repaired.
void reindexBagCopy(const std::string& damaged, const std::string& repaired);

/// A bag opened for reading. A damaged one (unindexed: the recorder was killed before closing it;
/// truncated: an interrupted copy) is reindexed into a temporary folder, removed with this object.
class ReadableBag {
 public:
  /// Throws std::runtime_error: no such file, empty, not a bag (format 2.0), or beyond repair.
  explicit ReadableBag(const std::string& path);
  ~ReadableBag();
  ReadableBag(const ReadableBag&) = delete;
  ReadableBag& operator=(const ReadableBag&) = delete;

  rosbag::Bag& bag() { return *bag_; }
  /// Empty when the bag opened as it is; else what was wrong with it (it was reindexed).
  const std::string& problem() const { return problem_; }

 private:
  std::unique_ptr<rosbag::Bag> bag_;
  std::string problem_;
  std::filesystem::path temp_dir_;
};

}  // namespace turntable_calibration
