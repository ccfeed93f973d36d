// libFuzzer target: mesh import (read_mesh, what `mien rig` and `--face` read). The first byte
// picks the format: .glb and .gltf (tinygltf, compiled in with the instrumentation), .obj and
// .ply (mien's own readers; OBJ behind the vertex cap), .stl (assimp). The rest is the file,
// written to a temporary of this process. A mesh read must be consistent: every corner's vertex and
// UV in range, the parts within the faces, a part per vertex, morph targets of #V rows, finite.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "mien/core/errors.h"
#include "mien/import/import.h"

namespace {
const char* const kExt[] = {".glb", ".gltf", ".obj", ".ply", ".stl"};
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string path =
      "/tmp/mien-fuzz-import-" + std::to_string(getpid()) + kExt[data[0] % (sizeof kExt / sizeof *kExt)];
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  try {
    mien::ImportLimits lim;
    lim.max_vertices = 100000;  // keeps each run short; the cap itself is part of what is tested
    const mien::SourceMesh s = mien::read_mesh(path, lim);
    const mien::Mesh& m = s.mesh;
    const long nv = m.V.rows();
    if (nv > lim.max_vertices || !m.V.allFinite() || m.num_faces() <= 0) std::abort();
    if (m.face_start.size() != static_cast<size_t>(m.num_faces()) + 1 || m.face_start[0] != 0) std::abort();
    for (int f = 0; f < m.num_faces(); ++f)
      if (m.face_start[f + 1] <= m.face_start[f]) std::abort();
    if (static_cast<size_t>(m.face_start.back()) != m.corner_v.size() || m.corner_uv.size() != m.corner_v.size()) std::abort();
    for (size_t c = 0; c < m.corner_v.size(); ++c) {
      if (m.corner_v[c] < 0 || m.corner_v[c] >= nv) std::abort();
      if (m.corner_uv[c] < -1 || m.corner_uv[c] >= m.UV.rows()) std::abort();
    }
    for (const auto& p : s.parts)
      if (p.first_face < 0 || p.num_faces < 0 || p.first_face + p.num_faces > m.num_faces()) std::abort();
    if (s.vertex_part.size() != static_cast<size_t>(nv)) std::abort();
    for (int p : s.vertex_part)
      if (p < -1 || p >= static_cast<int>(s.parts.size())) std::abort();
    for (const auto& t : s.morphs)
      if (t.delta.rows() != nv || t.delta.cols() != 3) std::abort();
  } catch (const mien::InvalidInput&) {
  } catch (const mien::IoError&) {
  }
  unlink(path.c_str());
  return 0;
}
