#pragma once
// The studio's cache of rigged characters: a fit takes seconds, so the rig of a mesh file is kept
// (a .glb written by write_character) under a name keyed by the file's absolute path, size and
// modification time; reopening the same file loads it, an edited file is fitted again.
#include <string>

namespace mien::studio {

/// Returns the cache key of a mesh file: its stem (for people reading the folder) and 16 hex
/// digits of a hash of its absolute path, size and modification time (ns), e.g.
/// "canonical_face_model-3f2a…". Throws IoError naming the file when it cannot be stat'ed.
std::string character_cache_key(const std::string& path);

/// Returns the cached rig's path for a mesh file in `dir` (dir/KEY.rig.glb).
std::string character_cache_file(const std::string& dir, const std::string& path);

/// Returns the folder beside a saved session that keeps its characters' rigs: SESSION minus
/// its extension, plus ".characters" (look.json → look.characters), so the session moves with them.
std::string session_characters_dir(const std::string& session_path);

}  // namespace mien::studio
