// Parallel reading of a bag (bag_repair.h): rosbag's chunks are independent, so each thread reads
// one chunk at a time (where it is: the bag's chunk index), decompresses it in memory with the
// library rosbag uses (libbz2, roslz4) and hands its messages on, in that thread.
#include "turntable_calibration/bag_repair.h"

#include <rosbag/view.h>
#include <roslz4/lz4s.h>

#include <bzlib.h>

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

// A chunk left out: the times of its first and last message, and why.
struct Lost {
  ros::Time from, to;
  std::string why;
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
  struct ChunkRecord {
    std::uint64_t bytes, data_pos;
    std::uint32_t data_len;
    std::string compression;
  };
  std::map<std::uint64_t, ChunkRecord> records;  // by the chunk record's position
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
      records[pos] = {uncompressed, pos + 8 + header_len, data_len, compression.empty() ? "none" : compression};
      if (!compression.empty() && compression != "none") {
        ++out.compressed;
        if (out.compression.empty() || out.compression == "none") out.compression = compression;
      }
    }
    pos += 8 + std::uint64_t(header_len) + data_len;
  }
  if (out.compression.empty()) out.compression = "none";
  for (auto& sp : out.spans)
    if (const auto it = records.find(sp.pos); it != records.end()) {
      sp.bytes = it->second.bytes;
      sp.data_pos = it->second.data_pos;
      sp.data_len = it->second.data_len;
      sp.compression = it->second.compression;
    }
  std::sort(out.spans.begin(), out.spans.end(), [](const auto& a, const auto& b) { return a.begin < b.begin; });
  return out;
}

namespace {

// A chunk's records once decompressed, `size` bytes expected; throws std::runtime_error saying why not.
// `in` may be taken (an uncompressed chunk's records are its data).
void decompressChunk(const std::string& compression, std::vector<std::uint8_t>& in, std::uint32_t size,
                     std::vector<std::uint8_t>* out) {
  if (compression == "none") {
    if (in.size() != size) throw std::runtime_error("the chunk holds " + std::to_string(in.size()) +
                                                    " bytes, its header says " + std::to_string(size));
    out->swap(in);
    return;
  }
  out->resize(size);
  if (compression == "bz2") {
    unsigned int n = size;
    const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out->data()), &n, reinterpret_cast<char*>(in.data()),
                                              static_cast<unsigned int>(in.size()), 0, 0);
    if (rc != BZ_OK) {
      const char* what = rc == BZ_DATA_ERROR || rc == BZ_DATA_ERROR_MAGIC ? "the compressed data are corrupt"
                         : rc == BZ_UNEXPECTED_EOF                        ? "the compressed data end early"
                         : rc == BZ_OUTBUFF_FULL ? "more data than the chunk header's size" : "libbz2 failed";
      throw std::runtime_error("bz2 decompression error " + std::to_string(rc) + " (" + what + ")");
    }
    if (n != size) throw std::runtime_error("bz2: " + std::to_string(n) + " bytes decompressed, the chunk header says " +
                                            std::to_string(size));
    return;
  }
  if (compression == "lz4") {
    unsigned int n = size;
    const int rc = roslz4_buffToBuffDecompress(reinterpret_cast<char*>(in.data()), static_cast<unsigned int>(in.size()),
                                               reinterpret_cast<char*>(out->data()), &n);
    if (rc != ROSLZ4_OK || n != size)
      throw std::runtime_error("lz4 decompression error " + std::to_string(rc) + " (" + std::to_string(n) +
                               " bytes of " + std::to_string(size) + ")");
    return;
  }
  throw std::runtime_error("unknown chunk compression '" + compression + "'");
}

std::uint32_t u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

// The message data records of a decompressed chunk (op 0x02: conn, time; connection records in
// it are skipped: the index's are the ones rosbag reads). Throws std::runtime_error on a damaged one.
struct Record {
  std::uint32_t conn;
  ros::Time time;
  std::uint8_t* data;
  std::uint32_t size;
};
std::vector<Record> messageRecords(std::vector<std::uint8_t>& chunk) {
  std::vector<Record> out;
  const size_t n = chunk.size();
  for (size_t pos = 0; pos < n;) {
    if (pos + 4 > n) throw std::runtime_error("a record of the chunk is cut short");
    const std::uint32_t hlen = u32(&chunk[pos]);
    if (hlen > n - pos - 4 || n - pos - 4 - hlen < 4) throw std::runtime_error("a record header runs past the chunk");
    const std::uint8_t* h = &chunk[pos + 4];
    const std::uint32_t dlen = u32(h + hlen);
    if (dlen > n - pos - 8 - hlen) throw std::runtime_error("a record's data run past the chunk");
    int op = -1;
    bool has_conn = false, has_time = false;
    Record r{};
    for (std::uint32_t i = 0; i + 4 <= hlen;) {
      const std::uint32_t len = u32(h + i);
      i += 4;
      if (len > hlen - i) throw std::runtime_error("a record header field runs past its header");
      const char* field = reinterpret_cast<const char*>(h + i);
      const char* eq = static_cast<const char*>(std::memchr(field, '=', len));
      if (eq) {
        const size_t name_len = static_cast<size_t>(eq - field);
        const std::uint8_t* value = reinterpret_cast<const std::uint8_t*>(eq + 1);
        const std::uint32_t vlen = len - static_cast<std::uint32_t>(name_len + 1);
        if (name_len == 2 && std::memcmp(field, "op", 2) == 0 && vlen == 1) op = *value;
        else if (name_len == 4 && std::memcmp(field, "conn", 4) == 0 && vlen == 4) { r.conn = u32(value); has_conn = true; }
        else if (name_len == 4 && std::memcmp(field, "time", 4) == 0 && vlen == 8) {
          r.time = ros::Time(u32(value), u32(value + 4));
          has_time = true;
        }
      }
      i += len;
    }
    if (op == 0x02) {
      if (!has_conn || !has_time) throw std::runtime_error("a message record without its connection or time");
      r.data = &chunk[pos + 8 + hlen];
      r.size = dlen;
      out.push_back(r);
    }
    pos += 8 + std::uint64_t(hlen) + dlen;
  }
  return out;
}

}  // namespace

ReadableBag::ReadReport ReadableBag::readInParallel(
    int threads, const std::vector<std::string>& topics, const std::function<void(const BagMessage&)>& on_message,
    const std::vector<std::pair<ros::Time, ros::Time>>& windows) {
  if (!chunks_) chunks_ = std::make_unique<BagChunks>(scanBagChunks(path_));
  const BagChunks& chunks = *chunks_;
  threads = std::max(1, threads);
  // The connections the index names (rosbag reads them), those of `topics` wanted.
  std::map<std::uint32_t, const rosbag::ConnectionInfo*> connections;
  {
    rosbag::View all(*bag_);
    for (const rosbag::ConnectionInfo* c : all.getConnections())
      if (topics.empty() || std::find(topics.begin(), topics.end(), c->topic) != topics.end()) connections[c->id] = c;
  }
  auto in_windows = [&](const ros::Time& from, const ros::Time& to) {
    if (windows.empty()) return true;
    for (const auto& [a, b] : windows)
      if (a <= to && from <= b) return true;
    return false;
  };
  // The chunks to read, in file order.
  std::vector<const BagChunks::Span*> todo;
  for (const auto& sp : chunks.spans)
    if (sp.data_len > 0 && in_windows(sp.begin, sp.end)) todo.push_back(&sp);
  std::sort(todo.begin(), todo.end(), [](const auto* a, const auto* b) { return a->pos < b->pos; });

  const auto t0 = std::chrono::steady_clock::now();
  std::atomic<size_t> next{0}, handed{0};
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::exception_ptr callback_error;
  std::vector<Lost> lost;
  auto work = [&]() {
    std::ifstream f(path_, std::ios::binary);
    std::vector<std::uint8_t> raw, chunk;
    for (size_t k; !stop && (k = next++) < todo.size();) {
      const BagChunks::Span& sp = *todo[k];
      std::vector<Record> records;
      try {
        if (!f) throw std::runtime_error("cannot open " + path_);
        raw.resize(sp.data_len);
        f.seekg(static_cast<std::streamoff>(sp.data_pos));
        if (!f.read(reinterpret_cast<char*>(raw.data()), sp.data_len)) throw std::runtime_error("the chunk cannot be read from the file");
        decompressChunk(sp.compression, raw, static_cast<std::uint32_t>(sp.bytes), &chunk);
        records = messageRecords(chunk);
      } catch (const std::exception& e) {
        f.clear();
        std::lock_guard<std::mutex> lock(mutex);
        lost.push_back({sp.begin, sp.end, e.what()});
        continue;
      }
      for (size_t i = 0; i < records.size() && !stop; ++i) {
        const Record& r = records[i];
        const auto c = connections.find(r.conn);
        if (c == connections.end()) continue;  // a topic not asked for
        if (!windows.empty() && !in_windows(r.time, r.time)) continue;
        try {
          on_message(BagMessage(*c->second, r.time, r.data, r.size, k, i));
        } catch (...) {
          std::lock_guard<std::mutex> lock(mutex);
          if (!callback_error) callback_error = std::current_exception();
          stop = true;
          break;
        }
        ++handed;
      }
    }
  };
  std::vector<std::thread> pool;
  const int n_threads = std::max(1, std::min<int>(threads, static_cast<int>(todo.size())));
  for (int t = 1; t < n_threads; ++t) pool.emplace_back(work);
  work();  // this thread reads too
  for (auto& t : pool) t.join();
  if (callback_error) std::rethrow_exception(callback_error);

  ReadReport r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.messages = handed;
  r.threads = n_threads;
  std::sort(lost.begin(), lost.end(), [](const Lost& a, const Lost& b) { return a.from < b.from; });
  for (const Lost& l : lost)
    r.lost += "; " + seconds(l.from) + " to " + seconds(l.to) + " s (bag time): " + l.why;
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
