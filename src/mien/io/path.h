#pragma once
// A file name's extension, case aside: the one check the importer, the CLI and the studio make
// before they pick a reader or refuse a name (HEAD.GLB is a .glb).
#include <cctype>
#include <filesystem>
#include <string>
#include <string_view>

namespace mien {

/// The extension of `path`'s file name, lowercased: std::filesystem's (the last ".xyz" of the
/// last component, with its dot). "A/HEAD.GLB" gives ".glb"; "a.b/file", "file" and a dot file
/// like ".glb" give "" (a dot file's name is its stem).
inline std::string lower_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

/// The lowercased extension under a trailing ".gz", any case: "A/HEAD.OBJ.GZ" gives ".obj" (what
/// read_file inflates is read by what is under it); without ".gz", lower_extension's.
inline std::string lower_extension_under_gz(const std::string& path) {
  return lower_extension(lower_extension(path) == ".gz" ? path.substr(0, path.size() - 3) : path);
}

/// Whether `path`'s extension is `ext` (given with its dot) ignoring case:
/// has_extension("A.GLB", ".glb") and has_extension("a.glb", ".GLB") hold.
inline bool has_extension(const std::string& path, std::string_view ext) {
  const std::string e = lower_extension(path);
  if (e.size() != ext.size()) return false;
  for (size_t i = 0; i < e.size(); ++i)
    if (e[i] != std::tolower(static_cast<unsigned char>(ext[i]))) return false;
  return true;
}

}  // namespace mien
