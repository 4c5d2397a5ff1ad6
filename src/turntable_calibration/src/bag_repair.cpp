#include "turntable_calibration/bag_repair.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <vector>

extern char** environ;

namespace turntable_calibration {

namespace fs = std::filesystem;

std::string reindexHelperPath() {
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(self.parent_path() / "reindex_bag");
#ifdef TC_LIBEXEC_DIR
  candidates.push_back(fs::path(TC_LIBEXEC_DIR) / "reindex_bag");
#endif
  for (const auto& c : candidates)
    if (::access(c.c_str(), X_OK) == 0) return c.string();
  std::string where;
  for (const auto& c : candidates) where += (where.empty() ? "" : ", ") + c.string();
  throw std::runtime_error("the reindex helper reindex_bag of turntable_calibration is not installed (looked for " +
                           where + ")");
}

void reindexBagCopy(const std::string& damaged, const std::string& repaired) {
  const std::string helper = reindexHelperPath();
  std::vector<std::string> args{helper, damaged, repaired};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);  // its summary line
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, helper.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot run " + helper + ": " + std::strerror(rc));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error("waiting for " + helper + ": " + std::strerror(errno));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("reindex_bag could not repair it (" +
                             (WIFEXITED(status) ? "exit code " + std::to_string(WEXITSTATUS(status))
                                                : "killed by signal " + std::to_string(WTERMSIG(status))) +
                             ")");
}

ReadableBag::ReadableBag(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw std::runtime_error(path + ": no such file");
  if (fs::file_size(path, ec) == 0) throw std::runtime_error(path + ": the file is empty (0 bytes), not a bag");
  {
    char head[13] = {0};
    std::ifstream f(path, std::ios::binary);
    f.read(head, sizeof(head));
    if (f.gcount() < static_cast<std::streamsize>(sizeof(head)) || std::string(head, sizeof(head)) != "#ROSBAG V2.0\n")
      throw std::runtime_error(path + ": not a ROS bag (format 2.0): its first line is not '#ROSBAG V2.0'");
  }
  bag_ = std::make_unique<rosbag::Bag>();
  path_ = path;
  try {
    bag_->open(path, rosbag::bagmode::Read);
    return;
  } catch (const rosbag::BagUnindexedException&) {
    problem_ = "the bag is not indexed (the recorder was stopped before closing it)";
  } catch (const rosbag::BagException& e) {
    problem_ = std::string("the bag is truncated or damaged (") + e.what() + ")";
  }
  tempDir();
  try {
    const std::string copy = (temp_dir_ / "reindexed.bag").string();
    try {
      reindexBagCopy(path, copy);
    } catch (const std::exception& e) {
      throw std::runtime_error(path + ": " + problem_ + ", and " + e.what());
    }
    bag_ = std::make_unique<rosbag::Bag>();
    path_ = copy;
    try {
      bag_->open(copy, rosbag::bagmode::Read);
    } catch (const rosbag::BagException& e) {
      throw std::runtime_error(path + ": unreadable even after reindexing: " + e.what());
    }
  } catch (...) {  // the destructor does not run for a constructor that throws
    bag_.reset();
    std::error_code ec;
    fs::remove_all(temp_dir_, ec);
    throw;
  }
}

fs::path ReadableBag::tempDir() {
  if (temp_dir_.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "calibrate_bag_XXXXXX").string();
    if (!::mkdtemp(tmpl.data()))
      throw std::runtime_error(std::string("cannot create a temporary folder: ") + std::strerror(errno));
    temp_dir_ = tmpl;
  }
  return temp_dir_;
}

ReadableBag::~ReadableBag() {
  bag_.reset();
  if (!temp_dir_.empty()) {
    std::error_code ec;
    fs::remove_all(temp_dir_, ec);
  }
}

}  // namespace turntable_calibration
