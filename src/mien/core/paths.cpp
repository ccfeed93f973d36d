#include "mien/core/paths.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <vector>

// The only place the build's source folder is compiled in: a fallback for running from a
// build tree, never the first choice.
#ifndef MIEN_SOURCE_DIR
#define MIEN_SOURCE_DIR "."
#endif

namespace fs = std::filesystem;

namespace mien {
namespace {

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : std::string();
}

std::string first_existing(const std::vector<std::string>& candidates) {
  std::error_code ec;
  for (const auto& c : candidates)
    if (!c.empty() && fs::is_directory(c, ec)) return fs::weakly_canonical(c, ec).string();
  return candidates.back();
}

std::vector<std::string> beside_exe(const std::string& leaf) {
  const std::string exe = executable_dir();
  if (exe.empty()) return {};
  return {exe + "/" + leaf, exe + "/../" + leaf, exe + "/../share/mien/" + leaf};
}

}  // namespace

std::string executable_dir() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.parent_path().string();
}

std::string default_data_dir() {
  if (auto d = env("MIEN_DATA"); !d.empty()) return d;
  if (auto d = env("MIEN_DATA_DIR"); !d.empty()) return d;
  auto c = beside_exe("data");
  c.push_back(std::string(MIEN_SOURCE_DIR) + "/data");
  return first_existing(c);
}

std::string default_layout_dir() {
  if (auto d = env("MIEN_LAYOUT_DIR"); !d.empty()) return d;
  auto c = beside_exe("layouts");
  c.erase(c.begin());  // EXE/layouts is never ours
  c.push_back(std::string(MIEN_SOURCE_DIR) + "/layouts");
  return first_existing(c);
}

std::string user_data_dir() {
  if (auto d = env("XDG_DATA_HOME"); !d.empty()) return d + "/mien";
  if (auto h = env("HOME"); !h.empty()) return h + "/.local/share/mien";
  return (fs::temp_directory_path() / "mien").string();
}

}  // namespace mien
