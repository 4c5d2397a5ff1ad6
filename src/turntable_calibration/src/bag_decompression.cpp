// Parallel reading of a bag (bag_repair.h): rosbag's chunks are independent, so each thread opens
// its own rosbag::Bag on the file and reads one time slice of whole chunks at a time, handing each
// message on in that thread; rosbag does every decompression (bz2, lz4), in memory, once a chunk.
#include "turntable_calibration/bag_repair.h"

#include <rosbag/view.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <thread>

namespace turntable_calibration {

namespace fs = std::filesystem;

namespace {

constexpr unsigned char kOpChunk = 0x05;
constexpr unsigned char kOpChunkInfo = 0x06;

bool readU32(std::ifstream& f, std::uint32_t* v) {
  unsigned char b[4];
  if (!f.read(reinterpret_cast<char*>(b), 4)) return false;
  *v = std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
  return true;
}

// One time slice of the bag: [begin, end], both inclusive (rosbag::View's convention).
struct Lost {
  ros::Time from, to;  // the messages of this span were not copied
  std::string why;
};
struct Slice {
  ros::Time begin, end;
  std::vector<Lost> lost;   // chunks that could not be read
  size_t copied = 0;
};

std::string seconds(const ros::Time& t) {
  char s[32];
  std::snprintf(s, sizeof(s), "%.3f", t.toSec());
  return s;
}

}  // namespace

BagChunks scanBagChunks(const std::string& path) {
  BagChunks out;
  std::ifstream f(path, std::ios::binary);
  if (!f) return out;
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  std::uint64_t pos = 13;  // after "#ROSBAG V2.0\n"
  std::vector<char> header;
  std::map<std::uint64_t, std::uint64_t> sizes;  // chunk record position -> uncompressed bytes
  while (pos + 8 <= size) {
    f.seekg(static_cast<std::streamoff>(pos));
    std::uint32_t header_len = 0, data_len = 0;
    if (!readU32(f, &header_len) || header_len > (1u << 24) || pos + 8 + header_len > size) break;
    header.resize(header_len);
    if (!f.read(header.data(), header_len) || !readU32(f, &data_len)) break;
    if (pos + 8 + header_len + std::uint64_t(data_len) > size) break;  // truncated: what follows is lost
    int op = -1;
    std::string compression;
    std::uint32_t uncompressed = 0;
    BagChunks::Span span;
    bool has_times = false;
    for (std::uint32_t i = 0; i + 4 <= header_len;) {
      std::uint32_t len = 0;
      std::memcpy(&len, header.data() + i, 4);  // little-endian, as the machines here
      i += 4;
      if (len > header_len - i) break;
      const char* field = header.data() + i;
      const char* eq = static_cast<const char*>(std::memchr(field, '=', len));
      if (eq) {
        const std::string name(field, eq);
        const char* value = eq + 1;
        const std::uint32_t vlen = len - static_cast<std::uint32_t>(value - field);
        if (name == "op" && vlen == 1) op = static_cast<unsigned char>(*value);
        else if (name == "compression") compression.assign(value, vlen);
        else if (name == "size" && vlen == 4) std::memcpy(&uncompressed, value, 4);
        else if (name == "chunk_pos" && vlen == 8) std::memcpy(&span.pos, value, 8);
        else if ((name == "start_time" || name == "end_time") && vlen == 8) {
          std::uint32_t sec = 0, nsec = 0;
          std::memcpy(&sec, value, 4);
          std::memcpy(&nsec, value + 4, 4);
          (name == "start_time" ? span.begin : span.end) = ros::Time(sec, nsec);
          has_times = true;
        }
      }
      i += len;
    }
    if (op == kOpChunkInfo && has_times) out.spans.push_back(span);
    if (op == kOpChunk) {
      ++out.chunks;
      out.uncompressed_bytes += uncompressed;
      sizes[pos] = uncompressed;
      if (!compression.empty() && compression != "none") {
        ++out.compressed;
        if (out.compression.empty() || out.compression == "none") out.compression = compression;
      }
    }
    pos += 8 + std::uint64_t(header_len) + data_len;
  }
  if (out.compression.empty()) out.compression = "none";
  for (auto& sp : out.spans)
    if (const auto it = sizes.find(sp.pos); it != sizes.end()) sp.bytes = it->second;
  std::sort(out.spans.begin(), out.spans.end(), [](const auto& a, const auto& b) { return a.begin < b.begin; });
  return out;
}

ReadableBag::ReadReport ReadableBag::readInParallel(
    int threads, const std::vector<std::string>& topics,
    const std::function<void(const rosbag::MessageInstance&)>& on_message,
    const std::vector<std::pair<ros::Time, ros::Time>>& windows) {
  if (!chunks_) chunks_ = std::make_unique<BagChunks>(scanBagChunks(path_));
  const BagChunks& chunks = *chunks_;
  threads = std::max(1, threads);
  // The slices: the windows asked for, else one per chunk of the index (each ends where a chunk
  // ends, so that, chunks not overlapping in time, no chunk is decompressed twice; each message
  // belongs to the one slice its time falls in, whatever the chunks).
  std::vector<Slice> slices;
  if (!windows.empty()) {
    for (const auto& [from, to] : windows) slices.push_back({from, to});
  } else {
    ros::Time begin = ros::TIME_MIN;
    for (size_t i = 0; i + 1 < chunks.spans.size(); ++i) {
      const ros::Time end = chunks.spans[i].end;
      if (end < begin) continue;
      slices.push_back({begin, end});
      begin = end + ros::Duration(0, 1);
    }
    slices.push_back({begin, ros::TIME_MAX});
  }

  const auto t0 = std::chrono::steady_clock::now();
  std::atomic<size_t> next{0}, handed{0};
  std::atomic<bool> stop{false};
  std::mutex error_mutex;
  std::exception_ptr callback_error;
  auto work = [&]() {
    rosbag::Bag in;
    std::string open_error;
    try {
      in.open(path_, rosbag::bagmode::Read);
    } catch (const std::exception& e) {
      open_error = e.what();
    }
    for (size_t k; !stop && (k = next++) < slices.size();) {
      Slice& s = slices[k];
      if (!open_error.empty()) {
        s.lost.push_back({s.begin, s.end, open_error});
        continue;
      }
      // A chunk that cannot be read is skipped: the read goes on after the end of its span.
      ros::Time from = s.begin;
      while (!stop) {
        bool skipped = false;
        std::unique_ptr<rosbag::View> v;
        if (topics.empty()) v = std::make_unique<rosbag::View>(in, from, s.end);
        else v = std::make_unique<rosbag::View>(in, rosbag::TopicQuery(topics), from, s.end);
        for (const auto& m : *v) {
          if (stop) break;
          try {
            (void)m.size();  // reads (decompresses) its chunk: on_message reads it from memory
          } catch (const std::exception& e) {
            ros::Time skip_to = s.end;
            for (const auto& sp : chunks.spans)
              if (sp.begin <= m.getTime() && m.getTime() <= sp.end) {
                skip_to = std::min(s.end, sp.end);
                break;
              }
            s.lost.push_back({m.getTime(), skip_to, e.what()});
            from = skip_to + ros::Duration(0, 1);
            skipped = skip_to < s.end;
            break;
          }
          try {
            on_message(m);
          } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!callback_error) callback_error = std::current_exception();
            stop = true;
            break;
          }
          ++s.copied;
          ++handed;
        }
        if (!skipped) break;
      }
    }
  };
  std::vector<std::thread> pool;
  const int n_threads = std::min<int>(threads, static_cast<int>(slices.size()));
  for (int t = 1; t < n_threads; ++t) pool.emplace_back(work);
  work();  // this thread reads too
  for (auto& t : pool) t.join();
  if (callback_error) std::rethrow_exception(callback_error);

  ReadReport r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.messages = handed;
  r.threads = n_threads;
  for (const Slice& s : slices)
    for (const Lost& l : s.lost)
      r.lost += "; " + seconds(l.from) + " to " + (l.to == ros::TIME_MAX ? std::string("the end") : seconds(l.to)) +
                " s (bag time): " + l.why;
  if (chunks.compressed > 0) {
    char msg[200];
    std::snprintf(msg, sizeof(msg), "%d %s-compressed chunks (%llu MB uncompressed): %zu messages decompressed over %d "
                  "threads in %.2f s", chunks.compressed, chunks.compression.c_str(),
                  static_cast<unsigned long long>(chunks.uncompressed_bytes >> 20), r.messages, n_threads, r.seconds);
    r.summary = path_ + ": " + msg;
  }
  return r;
}

}  // namespace turntable_calibration
