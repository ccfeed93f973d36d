#pragma once
// Whole-file reads (plain or gzip, through zlib) and atomic writes (a unique temporary file
// beside the target, fsync, rename), so no failure or crash ever leaves a half-written file.
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>

namespace mien {

/// The largest file read_file accepts (inflated size): a sane maximum instead of exhausting
/// memory on /dev/zero or a gzip bomb. A 10^6-frame database is 3.7 GB.
inline constexpr uint64_t kMaxReadBytes = 8ull << 30;

/// Returns the whole content of a file; gzip-compressed files are inflated transparently.
/// Throws IoError naming the file when it cannot be read, is a directory ("is a directory, not
/// a file"), is not a regular file (a device, a FIFO) or is larger than `max_bytes`.
std::string read_file(const std::string& path, uint64_t max_bytes = kMaxReadBytes);

struct WriteOptions {
  /// Keep the previous content as `path`.bak (itself replaced atomically), as the studio does
  /// for sessions and autosaves.
  bool keep_backup = false;
};

/// Writes a file atomically: `write` fills a stream for a unique temporary file beside the
/// target (mkstemp), which is flushed to disk (fsync) and renamed onto `path` only when
/// everything succeeded. A failure, a crash or kill -9 leaves the old file (or none) intact;
/// two writers at once each leave a complete file (the last rename wins). A symlink at `path`
/// is followed: the file it points to is replaced and the link kept. An existing file keeps its
/// permission bits. Temporaries left by killed writers are removed by the next write of `path`.
/// A character device or a FIFO at `path` (/dev/null, a pipe) is written in place, never
/// replaced; any other file that is not regular (a socket, a block device) is refused.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                       const WriteOptions& opt = {});

/// Writes `content` to `path` atomically.
void write_file_atomic(const std::string& path, const std::string& content, const WriteOptions& opt = {});

/// Creates folder `dir` and its parents, as needed (an existing folder is fine). Throws IoError
/// with one line naming it when it cannot ("DIR: cannot create the folder (Not a directory)"),
/// not the standard library's "filesystem error: cannot create directories: …".
void create_folder(const std::string& dir);

/// Throws IoError with one line when `dir` is not a folder: "DIR: no such folder (NOTE)" or
/// "DIR: not a folder (NOTE)" (NOTE: what it should hold and how to get it; left out when empty).
void require_folder(const std::string& dir, const std::string& note = {});

/// Returns `path` if it exists, else `path`.gz if that exists, else throws IoError with one line:
/// "PATH: no such file (nor .gz): WHAT" (WHAT: what the file is, left out when empty).
std::string resolve_maybe_gz(const std::string& path, const std::string& what = {});

/// Returns true when `a` and `b` name the same file: the same inode once both exist (through
/// symlinks, hard links, `./x`), else the same normalised absolute path.
bool same_file(const std::string& a, const std::string& b);

}  // namespace mien
