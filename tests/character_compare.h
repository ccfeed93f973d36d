#pragma once
// Two characters compared field by field, bit for bit (a rig as the studio poses it fresh from a
// fit and as it opens from the cache must be one and the same): the first difference, or empty.
// Used by tests/import_test.cpp and apps/studio/tests/character_test.cpp.
#include <sstream>
#include <string>

#include "mien/character/rig.h"

namespace mien::test {

inline std::string character_difference(const Character& a, const Character& b) {
  std::ostringstream o;
  auto differ = [&](bool same, const char* what) {
    if (!same && o.tellp() == 0) o << what << " differ";
    return !same;
  };
  const FaceRig &x = a.rig, &y = b.rig;
  differ(x.name == y.name, "names");
  differ(a.source_path == b.source_path && a.method == b.method, "source paths or methods");
  differ(a.frame.scale == b.frame.scale && a.frame.R == b.frame.R && a.frame.t == b.frame.t &&
             a.frame.units == b.frame.units && a.frame.up == b.frame.up && a.frame.facing == b.frame.facing &&
             a.frame.full_body == b.frame.full_body && a.frame.reason == b.frame.reason,
         "frames");
  differ(a.landmarks.rows() == b.landmarks.rows() && a.landmarks == b.landmarks && a.landmark_source == b.landmark_source,
         "landmarks");
  const Mesh &m = x.mesh, &n = y.mesh;
  if (differ(m.V.rows() == n.V.rows(), "vertex counts")) return o.str();
  differ(m.V == n.V, "rest positions");
  differ(m.UV.rows() == n.UV.rows() && m.UV == n.UV, "UVs");
  differ(m.corner_v == n.corner_v && m.corner_uv == n.corner_uv && m.face_start == n.face_start, "faces (indices)");
  bool groups = m.groups.size() == n.groups.size();
  for (size_t g = 0; groups && g < m.groups.size(); ++g)
    groups = m.groups[g].material == n.groups[g].material && m.groups[g].first_face == n.groups[g].first_face;
  differ(groups, "material groups");
  if (differ(x.expressions && y.expressions, "expression sets")) return o.str();
  const ExpressionDeltas &d = *x.expressions, &e = *y.expressions;
  differ(d.names() == e.names() && d.num_vertices() == e.num_vertices(), "expression names");
  differ(d.active() == e.active(), "moving vertices");
  if (d.names() == e.names())
    for (int k = 0; k < d.num_expressions() && o.tellp() == 0; ++k)
      if (d.delta(k) != e.delta(k)) o << "morph " << d.names()[k] << " differs";
  auto points = [](const std::vector<MeshPoint>& p, const std::vector<MeshPoint>& q) {
    if (p.size() != q.size()) return false;
    for (size_t i = 0; i < p.size(); ++i)
      if (p[i].v != q[i].v || p[i].w != q[i].w) return false;
    return true;
  };
  differ(points(x.markers, y.markers), "markers");
  differ(points(x.portrait, y.portrait), "portrait points");
  differ(x.anchors == y.anchors, "anchors");
  return o.str();
}

}  // namespace mien::test
