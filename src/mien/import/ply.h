#pragma once
// mien's own PLY reader (ascii, binary_little_endian, binary_big_endian). It replaces assimp
// for .ply: Debian's assimp 5.2 spins for ever on some malformed PLYs (docs/RELIABILITY.md).
// Every count the header declares is checked against the bytes present before anything is
// allocated, and every value read consumes at least one byte, so a read is linear in the size
// of the file whatever it holds.
#include <string>
#include <string_view>

#include "mien/io/obj.h"  // Mesh

namespace mien {

/// Parses PLY bytes: vertex x/y/z (any scalar type), texture coordinates when present (u/v,
/// s/t, texture_u/texture_v or texture_s/texture_t; per vertex, as glTF's are), and the face
/// element's vertex_indices (or vertex_index) lists of any integer types. Polygons are kept as
/// polygons, as parse_obj keeps them (Mesh::triangles fans them); faces of fewer than 3 corners
/// are skipped (points and edges have no surface), as with assimp. Normals, colours and other
/// elements are skipped. Throws InvalidInput naming `name` on a malformed header, a count the
/// bytes cannot hold, more than `max_vertices` vertices (or 16 corners per allowed vertex), an
/// index out of range or a value past the end of the data.
Mesh parse_ply(std::string_view data, const std::string& name, long max_vertices);

}  // namespace mien
