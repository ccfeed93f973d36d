#include "mien/io/file.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "mien/core/errors.h"

namespace mien {

namespace fs = std::filesystem;

std::string read_file(const std::string& path, uint64_t max_bytes) {
  // Only regular files: a folder reads as empty, a device or FIFO may never end.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw IoError(path + ": cannot open (" + std::strerror(errno) + ")");
  if (S_ISDIR(st.st_mode)) throw IoError(path + ": is a directory, not a file");
  if (!S_ISREG(st.st_mode)) throw IoError(path + ": not a regular file");
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) throw IoError(path + ": cannot open");
  gzbuffer(f, 1 << 17);
  std::string out;
  char buf[1 << 16];
  for (;;) {
    int n = gzread(f, buf, sizeof(buf));
    if (n < 0) {
      int code = 0;
      std::string msg = gzerror(f, &code);
      gzclose(f);
      throw IoError(path + ": read failed (" + msg + ")");
    }
    if (n == 0) break;
    if (out.size() + static_cast<size_t>(n) > max_bytes) {
      gzclose(f);
      throw IoError(path + ": larger than " + std::to_string(max_bytes >> 20) + " MB (not a mien input?)");
    }
    out.append(buf, static_cast<size_t>(n));
  }
  // gzread stops quietly on a truncated gzip stream; gzclose_r reports it.
  int rc = gzclose_r(f);
  if (rc != Z_OK && rc != Z_BUF_ERROR) throw IoError(path + ": truncated or corrupt gzip data");
  if (rc == Z_BUF_ERROR) throw IoError(path + ": truncated gzip data");
  return out;
}

namespace {

// The file a write to `path` replaces: symlinks followed (the link itself is kept).
fs::path write_target(const std::string& path) {
  fs::path p(path);
  std::error_code ec;
  for (int hops = 0; hops < 40 && fs::is_symlink(fs::symlink_status(p, ec)); ++hops) {
    const fs::path to = fs::read_symlink(p, ec);
    if (ec) break;
    p = to.is_absolute() ? to : p.parent_path() / to;
  }
  return p;
}

// Temporaries are named .<name>.tmp-<pid>-XXXXXX beside the target: unique (mkstemp), hidden,
// and attributable, so one left by a killed process can be recognised and removed.
std::string temp_prefix(const fs::path& target) {
  std::string p = ".";  // appended, not "." + name: g++ 12 warns falsely (-Wrestrict) on that
  p += target.filename().string();
  p += ".tmp-";
  return p;
}

void remove_stale_temporaries(const fs::path& target) {
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  const std::string prefix = temp_prefix(target);
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code rm;
      fs::remove(it->path(), rm);
    }
  }
}

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

// Replaces `bak` by a hard link to (or, across file systems that lack links, a copy of) `target`.
void keep_backup(const fs::path& target) {
  std::error_code ec;
  if (!fs::exists(target, ec)) return;
  const fs::path bak = target.string() + ".bak";
  const fs::path tmp = target.parent_path() / (temp_prefix(target) + std::to_string(::getpid()) + "-bak");
  fs::remove(tmp, ec);
  if (::link(target.c_str(), tmp.c_str()) != 0) {
    fs::copy_file(target, tmp, fs::copy_options::overwrite_existing, ec);
    if (ec) throw IoError(target.string() + ": cannot keep the previous version as " + bak.string());
  }
  fs::rename(tmp, bak, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(target.string() + ": cannot keep the previous version as " + bak.string());
  }
}

}  // namespace

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                       const WriteOptions& opt) {
  const fs::path target = write_target(path);
  const fs::path dir = target.parent_path();
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw IoError(path + ": is a directory, not a file");
  struct stat existing {};
  if (::stat(target.c_str(), &existing) == 0 && !S_ISREG(existing.st_mode)) {
    // A device or a pipe (/dev/null, a FIFO another program reads) cannot be replaced by a file:
    // renaming onto it would take the device away (as root, /dev/null for the whole machine).
    if (!S_ISCHR(existing.st_mode) && !S_ISFIFO(existing.st_mode))
      throw IoError(path + ": not a regular file, a character device or a pipe");
    std::ofstream out(target, std::ios::binary);
    if (!out) throw IoError(path + ": cannot write (" + std::strerror(errno) + ")");
    write(out);
    out.flush();
    if (!out) throw IoError(path + ": write failed (the device refused it)");
    return;
  }
  remove_stale_temporaries(target);
  std::string tmp = (dir / (temp_prefix(target) + std::to_string(::getpid()) + "-XXXXXX")).string();
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw IoError(path + ": cannot write (" + std::strerror(errno) + ")");
  auto discard = [&] {
    ::close(fd);
    ::unlink(tmp.c_str());
  };
  // The new file keeps the permissions of the one it replaces (else the usual 0666 & ~umask).
  struct stat st {};
  mode_t mode;
  if (::stat(target.c_str(), &st) == 0) {
    mode = st.st_mode & 07777;
  } else {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    mode = 0666 & ~mask;
  }
  ::fchmod(fd, mode);
  try {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path + ": cannot write (" + tmp + " cannot be opened)");
    write(out);
    out.flush();
    if (!out) throw IoError(path + ": write failed (disk full?)");
    out.close();
    if (!out) throw IoError(path + ": write failed (disk full?)");
  } catch (...) {
    discard();
    throw;
  }
  if (::fsync(fd) != 0) {
    const std::string why = std::strerror(errno);
    discard();
    throw IoError(path + ": write failed (" + why + ")");
  }
  ::close(fd);
  try {
    if (opt.keep_backup) keep_backup(target);
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (::rename(tmp.c_str(), target.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw IoError(path + ": cannot rename the temporary file into place (" + why + ")");
  }
  fsync_dir(dir);
}

void write_file_atomic(const std::string& path, const std::string& content, const WriteOptions& opt) {
  write_file_atomic(path, [&](std::ostream& o) { o.write(content.data(), content.size()); }, opt);
}

std::string resolve_maybe_gz(const std::string& path, const std::string& what) {
  if (fs::exists(path)) return path;
  if (fs::exists(path + ".gz")) return path + ".gz";
  throw IoError(path + ": no such file (nor .gz)" + (what.empty() ? "" : ": " + what));
}

void create_folder(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    std::error_code e2;
    const std::string why = ec ? ec.message() : fs::exists(dir, e2) ? "a file is there" : "it is not there after creating it";
    throw IoError(dir + ": cannot create the folder (" + why + ")");
  }
}

void require_folder(const std::string& dir, const std::string& note) {
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return;
  const std::string tail = note.empty() ? "" : " (" + note + ")";
  throw IoError(dir + (fs::exists(dir, ec) ? ": not a folder" : ": no such folder") + tail);
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ea, eb;
  if (fs::exists(a, ea) && fs::exists(b, eb)) {
    std::error_code ec;
    return fs::equivalent(a, b, ec);
  }
  // Not both there yet: compare where a write to each would go (a dangling link included).
  return fs::weakly_canonical(fs::absolute(write_target(a), ea), ea) ==
         fs::weakly_canonical(fs::absolute(write_target(b), eb), eb);
}

}  // namespace mien
