// Files that are never seen half-written: every result file of the suite is written through here.
#pragma once

#include <string>

namespace turntable_calibration {

/// Writes `content` to `path` atomically (temporary file <path>.tmp-<pid>, fsync, rename, fsync
/// of the folder). If `path` exists and `keep_previous` is set, the old file is first kept beside
/// it (hard link, or copy) under <name>.previous-<UTC>.<ext>, so `path` is never missing nor
/// partial; returns that name (or ""). Throws FileFormatError saying what failed; `path` is then
/// unchanged.
std::string writeFileAtomically(const std::string& path, const std::string& content, bool keep_previous);

/// Creates a folder and its parents (like mkdir -p); throws FileFormatError.
void makeDirs(const std::string& dir);

/// The whole content of a file; throws FileFormatError("<path>: cannot open ...").
std::string readFileText(const std::string& path);

/// Current UTC time as 2026-01-31T12:00:00Z (the `created` key of the result files).
std::string isoTimeUtc();

}  // namespace turntable_calibration
