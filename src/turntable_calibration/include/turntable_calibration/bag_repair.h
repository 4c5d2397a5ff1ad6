// Damaged bags: the one reindex is the reindex_bag program of this package (the rosbag library's
// reindex; the C++ rosbag API has none). calibrate_bag runs it through reindexBagCopy(), the
// capture sequencer's --resume through capture_sequencer.bagio; both with an argv, never a shell.
#pragma once

#include <ros/time.h>
#include <rosbag/bag.h>
#include <rosbag/message_instance.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace turntable_calibration {

/// The installed reindex_bag (beside the running executable, else in this package's install
/// folder); throws std::runtime_error when it is not there.
std::string reindexHelperPath();

/// Runs `reindex_bag DAMAGED REPAIRED`: REPAIRED becomes an indexed copy of what DAMAGED holds up
/// to the damage; DAMAGED is not modified. Throws std::runtime_error when it cannot be repaired.
void reindexBagCopy(const std::string& damaged, const std::string& repaired);

/// What the chunk records of a bag file say (their headers and the index's chunk info records;
/// the chunks' data are not read).
struct BagChunks {
  int chunks = 0;               // chunk records found
  int compressed = 0;           // of them with bz2 or lz4 compression
  std::string compression;      // the first compressed chunk's ("bz2", "lz4"), else "none"
  std::uint64_t uncompressed_bytes = 0;  // the chunks' data once decompressed
  struct Span {
    ros::Time begin, end;       // the times of the chunk's first and last message
    std::uint64_t pos = 0;      // of its record in the file
    std::uint64_t bytes = 0;    // its data once decompressed (0 if not known)
  };
  std::vector<Span> spans;      // from the index's chunk info records, by begin time
};
/// Walks the records of a bag file (format 2.0) up to the end or the first damaged record.
BagChunks scanBagChunks(const std::string& path);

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

  /// What readInParallel() did.
  struct ReadReport {
    size_t messages = 0;      // handed to on_message
    int threads = 0;          // reading threads used
    double seconds = 0.0;     // wall time of the whole read (on_message included)
    std::string summary;      // for the console: the compression and the figures (empty: nothing compressed)
    std::string lost;         // "; FROM to TO s (bag time): why" per chunk left out (empty: none)
  };
  /// Reads the messages of `topics` (every topic when empty) over `threads` threads, each with its
  /// own rosbag::Bag on the file and one time slice of whole chunks at a time (from the bag's chunk
  /// index; rosbag's chunks are independent), so that every chunk is read and decompressed (bz2,
  /// lz4: by rosbag, in memory) once, by the thread that hands its messages on. `on_message` runs in
  /// that thread, concurrently with the other threads (it must be thread-safe), once per message,
  /// in time order within a slice; what it does (decoding, queueing a detection) overlaps with the
  /// decompression of the other slices. `windows` (inclusive bag-time intervals): only the messages
  /// in them (a second read of a few messages). A chunk that cannot be decompressed is left out,
  /// its times named in `lost`, and the rest is read. An exception of `on_message` stops the read
  /// and is thrown again here.
  ReadReport readInParallel(int threads, const std::vector<std::string>& topics,
                            const std::function<void(const rosbag::MessageInstance&)>& on_message,
                            const std::vector<std::pair<ros::Time, ros::Time>>& windows = {});

 private:
  std::filesystem::path tempDir();

  std::unique_ptr<rosbag::Bag> bag_;
  std::string path_;          // the file bag_ reads (the reindexed copy of a damaged bag)
  std::string problem_;
  std::filesystem::path temp_dir_;
  std::unique_ptr<BagChunks> chunks_;  // scanBagChunks(path_), once
};

}  // namespace turntable_calibration
