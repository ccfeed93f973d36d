#pragma once
// Whole-file reads (plain or gzip, through zlib) and atomic writes (temporary name, then rename).
#include <functional>
#include <ostream>
#include <string>

namespace mien {

/// Returns the whole content of a file; gzip-compressed files are inflated transparently.
/// Throws IoError naming the file when it cannot be read.
std::string read_file(const std::string& path);

/// Writes a file atomically: `write` fills a stream for `path`.tmp, which is renamed onto `path`
/// only when everything succeeded, so a failure never leaves a half-written or clobbered file.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write);

/// Writes `content` to `path` atomically.
void write_file_atomic(const std::string& path, const std::string& content);

/// Returns `path` if it exists, else `path`.gz if that exists, else throws IoError.
std::string resolve_maybe_gz(const std::string& path);

}  // namespace mien
