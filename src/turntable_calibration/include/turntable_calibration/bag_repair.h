// Damaged bags: the one reindex is the reindex_bag program of this package (the rosbag library's
// reindex; the C++ rosbag API has none). calibrate_bag runs it through reindexBagCopy(), the
// capture sequencer's --resume through capture_sequencer.bagio; both with an argv, never a shell.
#pragma once

#include <ros/time.h>
#include <rosbag/bag.h>
#include <rosbag/structures.h>
#include <ros/message_traits.h>
#include <ros/serialization.h>

#include <boost/make_shared.hpp>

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
    std::uint64_t data_pos = 0; // of the chunk record's data (the compressed records) in the file
    std::uint32_t data_len = 0; // 0: no chunk record found at pos (the file ends before it)
    std::string compression;    // the chunk's: "none", "bz2", "lz4"
  };
  std::vector<Span> spans;      // from the index's chunk info records, by begin time
};
/// Walks the records of a bag file (format 2.0) up to the end or the first damaged record.
BagChunks scanBagChunks(const std::string& path);

/// One message of a bag read by ReadableBag::readInParallel(): its record's data in the memory of
/// its decompressed chunk, with what the bag's connection record says of it. It reads as a
/// rosbag::MessageInstance does (getTopic, getTime, getDataType, getMD5Sum, instantiate<T>), so
/// the message adapter (message_adapter.h) decodes it. Valid only during the on_message call.
class BagMessage {
 public:
  BagMessage(const rosbag::ConnectionInfo& connection, ros::Time time, std::uint8_t* data, std::uint32_t size,
             size_t chunk, size_t index)
      : c_(connection), time_(time), data_(data), size_(size), chunk_(chunk), index_(index) {}
  const std::string& getTopic() const { return c_.topic; }
  const std::string& getDataType() const { return c_.datatype; }
  const std::string& getMD5Sum() const { return c_.md5sum; }
  ros::Time getTime() const { return time_; }
  std::uint32_t size() const { return size_; }
  /// The chunk's place in the file among the bag's chunks, and the message's in its chunk: the
  /// order in which the bag holds it.
  size_t chunk() const { return chunk_; }
  size_t index() const { return index_; }
  /// The message, or null when T is not its type (rosbag's rule: the same MD5 sum, or "*").
  template <class T>
  boost::shared_ptr<T> instantiate() const {
    if (ros::message_traits::md5sum<T>() != c_.md5sum && std::string("*") != ros::message_traits::md5sum<T>())
      return boost::shared_ptr<T>();
    auto msg = boost::make_shared<T>();
    ros::serialization::IStream stream(data_, size_);
    ros::serialization::deserialize(stream, *msg);  // throws ros::serialization::StreamOverrunException
    return msg;
  }

 private:
  const rosbag::ConnectionInfo& c_;
  ros::Time time_;
  std::uint8_t* data_;
  std::uint32_t size_;
  size_t chunk_, index_;
};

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
  /// Reads the messages of `topics` (every topic when empty) over `threads` threads, one chunk at a
  /// time each (rosbag's chunks are independent; which chunks, where, and the connections: from
  /// the bag's index, as rosbag reads it), so that every chunk is read and decompressed once, in
  /// memory (bz2 by libbz2, lz4 by roslz4, the libraries rosbag uses), by the thread that hands its
  /// messages on. rosbag::View cannot do this: it reads in time order, and chunks that overlap in
  /// time (a sim's bag, a merged one) make its one-chunk cache decompress a chunk again at each
  /// switch. `on_message` runs in the reading thread, concurrently with the other threads (it must
  /// be thread-safe), once per message, in the chunk's order; what it does (decoding, queueing a
  /// detection) overlaps with the decompression of the other chunks. `windows` (inclusive bag-time
  /// intervals): only the chunks and messages in them (a second read of a few messages). A chunk
  /// that cannot be decompressed or parsed is left out, its times named in `lost`, and the rest is
  /// read. An exception of `on_message` stops the read and is thrown again here.
  ReadReport readInParallel(int threads, const std::vector<std::string>& topics,
                            const std::function<void(const BagMessage&)>& on_message,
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
