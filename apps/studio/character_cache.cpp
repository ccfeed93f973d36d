#include "character_cache.h"

#include <sys/stat.h>

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <filesystem>

#include "mien/core/errors.h"

namespace mien::studio {

namespace {
// FNV-1a, 64 bits: a stable name across runs and builds (std::hash is not).
std::uint64_t fnv1a(const std::string& s, std::uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}
}  // namespace

std::string character_cache_key(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path abs = fs::absolute(path, ec).lexically_normal();
  struct stat st {};
  if (ec || ::stat(abs.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
    throw IoError(path + ": cannot read the file (no such file, or not a regular file)");
  const long long mtime_ns = static_cast<long long>(st.st_mtim.tv_sec) * 1000000000ll + st.st_mtim.tv_nsec;
  const std::string id = abs.string() + '\0' + std::to_string(static_cast<long long>(st.st_size)) + '\0' +
                         std::to_string(mtime_ns);
  std::string stem = abs.filename().string();
  for (const char* ext : {".gz", ".obj", ".glb", ".gltf", ".fbx", ".dae", ".ply"})  // both of .obj.gz
    if (stem.size() > std::string(ext).size() && stem.ends_with(ext)) stem.resize(stem.size() - std::string(ext).size());
  for (char& c : stem)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) c = '_';
  if (stem.size() > 60) stem.resize(60);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(id)));
  return stem + "-" + hex;
}

std::string character_cache_file(const std::string& dir, const std::string& path) {
  return (std::filesystem::path(dir) / (character_cache_key(path) + ".rig.glb")).string();
}

std::string session_characters_dir(const std::string& session_path) {
  std::filesystem::path p(session_path);
  p.replace_extension(".characters");
  return p.string();
}

}  // namespace mien::studio
