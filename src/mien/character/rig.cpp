#include "mien/character/rig.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "mien/core/errors.h"
#include "mien/deform/deform.h"
#include "mien/facekit/facekit.h"
#include "mien/fit/fit.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/io/livelink.h"

namespace mien {

namespace {

using json = nlohmann::json;

// Vertices no expression moves, spread over the mesh: what the marker deformer holds still.
std::vector<int> still_anchors(const Eigen::MatrixXd& V, const ExpressionDeltas& d, const std::vector<int>& candidates) {
  std::vector<char> moves(V.rows(), 0);
  for (int a : d.active()) moves[a] = 1;
  std::vector<int> still;
  for (int v : candidates)
    if (!moves[v]) still.push_back(v);
  return farthest_point_sample(V, still, 48);
}

json point_json(const MeshPoint& p) { return json::array({p.v[0], p.v[1], p.v[2], p.w[0], p.w[1], p.w[2]}); }

MeshPoint point_from_json(const json& j, const std::string& file) {
  if (!j.is_array() || j.size() != 6) throw InvalidInput(file + ": a mesh point is not [v0,v1,v2,w0,w1,w2]");
  MeshPoint p;
  for (int k = 0; k < 3; ++k) p.v[k] = j[k].get<int>(), p.w[k] = j[3 + k].get<double>();
  return p;
}

// The kit expressions each ARKit shape drives: row a of ict_from_arkit(I).
Eigen::MatrixXd arkit_to_kit(const std::vector<std::string>& kit_names) {
  return ict_from_arkit(Eigen::MatrixXd::Identity(52, 52), kit_names);
}

std::string camel(std::string s) {
  s[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(s[0])));
  return s;
}

}  // namespace

std::string character_mesh_name(const std::string& source_path) {
  std::string stem = source_path.substr(source_path.find_last_of("/\\") + 1);
  for (bool cut = true; cut;) {  // every mesh extension: head.obj.gz, head.rig.glb
    cut = false;
    for (const char* ext : {".gz", ".obj", ".glb", ".gltf", ".fbx", ".dae", ".ply", ".rig"}) {
      const std::string e = ext;
      if (stem.size() > e.size() && stem.ends_with(e)) stem.resize(stem.size() - e.size()), cut = true;
    }
  }
  std::string name;
  for (char ch : stem) {
    const bool ok = std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_';
    if (ok) name += ch;
    else if (!name.empty() && name.back() != '_') name += '_';
  }
  while (!name.empty() && name.back() == '_') name.pop_back();
  if (name.size() > 63) name.resize(63);
  return name.empty() ? "character" : name;
}

Character character_from_blendshapes(const SourceMesh& src, const PreparedMesh& prep, const BlendshapeMatch& match,
                                     const std::vector<std::string>& kit_names) {
  if (!match.is_arkit_rig()) throw InvalidInput(src.path + ": its morph targets are not an ARKit rig");
  Character c;
  c.frame = prep.frame;
  c.source_path = src.path;
  c.method = "blendshapes";
  c.rig.name = src.path;
  c.rig.mesh = src.mesh;
  c.rig.mesh.V = prep.V;
  std::vector<Eigen::MatrixXd> deltas;
  for (size_t e = 0; e < kit_names.size(); ++e) {
    if (match.morph[e] < 0) {
      deltas.push_back(Eigen::MatrixXd::Zero(prep.V.rows(), 3));
      continue;
    }
    Eigen::MatrixXd D = prep.frame.delta_to_kit(src.morphs[match.morph[e]].delta) * match.share[e];
    // Eyes and teeth parts stay rigid even if a shape moves them slightly (they are driven by
    // their own transforms in most rigs; here they are not rigged).
    for (Eigen::Index v = 0; v < D.rows(); ++v) {
      const int part = src.vertex_part.empty() ? -1 : src.vertex_part[v];
      if (part >= 0 && src.parts[part].kind != PartKind::Skin) D.row(v).setZero();
    }
    deltas.push_back(std::move(D));
  }
  const double size = (prep.fit_V.colwise().maxCoeff() - prep.fit_V.colwise().minCoeff()).norm();
  c.rig.expressions = std::make_shared<const ExpressionDeltas>(kit_names, deltas, 1e-6 * size);
  std::vector<int> all(prep.V.rows());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  c.rig.anchors = still_anchors(prep.V, *c.rig.expressions, all);
  return c;
}

Character character_from_fit(const SourceMesh& src, const PreparedMesh& prep, const FitResult& fit) {
  if (fit.num_vertices() != prep.fit_V.rows())
    throw InvalidInput(src.path + ": the fit has " + std::to_string(fit.num_vertices()) + " vertices, the head " +
                       std::to_string(prep.fit_V.rows()));
  const int E = static_cast<int>(fit.expression_names.size());
  if (fit.deltas.rows() != 3 * fit.num_vertices() || fit.deltas.cols() != E)
    throw InvalidInput(src.path + ": the fit's deltas are not (3·#V)×E");
  Character c;
  c.frame = prep.frame;
  c.source_path = src.path;
  c.method = "fit";
  c.rig.name = src.path;
  c.rig.mesh = src.mesh;
  c.rig.mesh.V = prep.V;
  std::vector<int> active;
  std::vector<int> from;
  for (size_t i = 0; i < prep.source_fit.size(); ++i) {
    const int f = prep.source_fit[i];
    if (f >= 0 && fit.deltas.middleRows(3 * f, 3).cwiseAbs().maxCoeff() > 0)
      active.push_back(static_cast<int>(i)), from.push_back(f);
  }
  Eigen::MatrixXf B(3 * active.size(), E);
  for (size_t a = 0; a < active.size(); ++a) B.middleRows(3 * a, 3) = fit.deltas.middleRows(3 * from[a], 3);
  c.rig.expressions = std::make_shared<const ExpressionDeltas>(fit.expression_names, static_cast<int>(prep.V.rows()),
                                                               std::move(active), std::move(B));
  auto carry = [&](const SurfacePoint& s) {
    if (s.triangle < 0 || s.triangle >= fit.triangles.rows()) {
      if (s.vertex < 0 || s.vertex >= fit.num_vertices()) throw InvalidInput(src.path + ": a fitted point lies off the mesh");
      return MeshPoint::at_vertex(prep.fit_source[s.vertex]);
    }
    MeshPoint p;
    for (int k = 0; k < 3; ++k) p.v[k] = prep.fit_source[fit.triangles(s.triangle, k)], p.w[k] = s.bary(k);
    return p;
  };
  for (const auto& s : fit.markers) c.rig.markers.push_back(carry(s));
  for (const auto& s : fit.portrait) c.rig.portrait.push_back(carry(s));
  std::vector<int> head = prep.fit_source;
  c.rig.anchors = still_anchors(prep.V, *c.rig.expressions, head);
  c.landmarks = fit.landmarks.points;
  c.landmark_source = fit.landmarks.source;
  return c;
}

namespace {

// extras.mien.frame of a character file: one reading for read_character and the placed export.
SourceFrame frame_of(const json& fr, const std::string& path) {
  SourceFrame f;
  f.scale = fr.at("scale").get<double>();
  const auto R = fr.at("R").get<std::vector<double>>();
  const auto t = fr.at("t").get<std::vector<double>>();
  if (R.size() != 9 || t.size() != 3 || !(f.scale > 0)) throw InvalidInput(path + ": a bad frame in extras.mien");
  f.R = Eigen::Map<const Eigen::Matrix3d>(R.data());  // column-major
  f.t = Eigen::RowVector3d(t[0], t[1], t[2]);
  if (!f.R.allFinite() || !f.t.allFinite()) throw InvalidInput(path + ": a bad frame in extras.mien");
  f.units = fr.value("units", "");
  f.up = fr.value("up", "");
  f.facing = fr.value("facing", "");
  f.full_body = fr.value("fullBody", false);
  f.reason = fr.value("reason", "");
  return f;
}

}  // namespace

bool place_in_source_frame(GltfMesh& g, const std::string& path) {
  json j;
  try {
    j = json::parse(g.extras_json.empty() ? "{}" : g.extras_json);
  } catch (const json::exception&) {
    return false;  // not extras mien wrote: the mesh is in its own frame
  }
  if (!j.contains("mien") || !j["mien"].is_object() || !j["mien"].contains("frame")) return false;
  SourceFrame f;
  try {
    f = frame_of(j["mien"]["frame"], path);
  } catch (const json::exception& e) {
    throw InvalidInput(path + ": a bad frame in extras.mien (" + e.what() + ")");
  }
  // kit (cm) = scale · R · source + t, so in metres kit = R · source_m + t / 100 and
  // source_m = Rᵀ · kit − Rᵀ · t / 100.
  g.node_rotation = f.R.transpose();
  g.node_translation = -(f.R.transpose() * f.t.transpose()) / 100.0;
  return true;
}

bool is_character_file(const std::string& path) {
  try {
    const GltfMesh g = read_gltf(path);
    const json j = json::parse(g.extras_json.empty() ? "{}" : g.extras_json);
    return j.contains("mien") && j["mien"].is_object() && j["mien"].value("kind", "") == "character";
  } catch (const std::exception&) {
    return false;
  }
}

std::vector<int> same_vertices(const Eigen::MatrixXd& V, const std::vector<Eigen::MatrixXd>& deltas) {
  std::vector<int> same(static_cast<size_t>(V.rows()));
  // Per exact position (a split corner's copies are bit for bit), the vertices there that are their
  // own, lowest first: a lip's upper and lower vertices can meet at one position with other shapes.
  std::map<std::array<double, 3>, std::vector<int>> own;
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    std::vector<int>& at = own[std::array<double, 3>{V(v, 0), V(v, 1), V(v, 2)}];
    same[v] = static_cast<int>(v);
    for (int f : at) {
      bool equal = true;
      for (size_t d = 0; d < deltas.size() && equal; ++d) equal = deltas[d].row(f) == deltas[d].row(v);
      if (equal) {
        same[v] = f;
        break;
      }
    }
    if (same[v] == v) at.push_back(static_cast<int>(v));
  }
  return same;
}

void write_character(const std::string& path, const Character& c, const Mesh& source_mesh, Character* as_read) {
  const FaceRig& r = c.rig;
  if (!r.expressions) throw InvalidInput("character '" + r.name + "' has no expressions");
  if (source_mesh.V.rows() != r.num_vertices()) throw InvalidInput("character '" + r.name + "': source mesh differs in size");
  const std::vector<std::string>& kit_names = r.expressions->names();
  const Eigen::MatrixXd A = arkit_to_kit(kit_names);
  std::vector<Eigen::MatrixXd> kit_delta(kit_names.size());
  for (size_t e = 0; e < kit_names.size(); ++e) kit_delta[e] = r.expressions->delta(static_cast<int>(e));
  std::vector<Eigen::MatrixXd> targets(52);
  for (int a = 0; a < 52; ++a) {
    targets[a] = Eigen::MatrixXd::Zero(r.num_vertices(), 3);
    for (Eigen::Index e = 0; e < A.cols(); ++e)
      if (A(a, e) != 0) targets[a] += kit_delta[e];
  }
  // Positions: the kit's frame in metres (glTF's y up, +z front); UVs and materials as the source
  // has them; a source vertex written once however many copies of it the file has (a flat-shaded
  // export splits every corner: Blender's ICT head 26,719 → 104,988 vertices).
  GltfMesh g = gltf_mesh_from_obj(source_mesh, r.rest(), same_vertices(r.rest(), targets));
  g.name = character_mesh_name(c.source_path);
  g.scale = 0.01;
  for (int a = 0; a < 52; ++a) {
    g.target_names.push_back(camel(arkit_names()[a]));
    g.targets.push_back(gather_rows(targets[a], g.source_vertex));
  }
  json m;
  m["kind"] = "character";
  m["version"] = kCharacterFileVersion;
  m["name"] = r.name;
  m["source"] = c.source_path;
  m["method"] = c.method;
  m["sourceVertices"] = r.num_vertices();
  json fr;
  fr["scale"] = c.frame.scale;
  fr["R"] = std::vector<double>(c.frame.R.data(), c.frame.R.data() + 9);  // column-major
  fr["t"] = {c.frame.t(0), c.frame.t(1), c.frame.t(2)};
  fr["units"] = c.frame.units;
  fr["up"] = c.frame.up;
  fr["facing"] = c.frame.facing;
  fr["fullBody"] = c.frame.full_body;
  fr["reason"] = c.frame.reason;
  m["frame"] = fr;
  m["markers"] = json::array();
  for (const auto& p : r.markers) m["markers"].push_back(point_json(p));
  m["portrait"] = json::array();
  for (const auto& p : r.portrait) m["portrait"].push_back(point_json(p));
  m["anchors"] = r.anchors;
  m["landmarks"] = json::array();
  for (Eigen::Index i = 0; i < c.landmarks.rows(); ++i)
    m["landmarks"].push_back({c.landmarks(i, 0), c.landmarks(i, 1), c.landmarks(i, 2)});
  m["landmarkSource"] = c.landmark_source;
  // Source vertices in file order: extras.mien.sourceVertexAccessor (the writer's) maps each
  // glTF vertex back; a face of the source is rebuilt from the triangles.
  g.extras_json = json{{"mien", m}}.dump();
  const std::string bytes = gltf_binary(g);  // validated before the file is touched
  write_file_atomic(path, bytes);
  // What read_character makes of the file just written: the reader's own parse of the same bytes,
  // with no second read of the file.
  if (as_read) *as_read = character_from_gltf(parse_gltf(bytes, path), kit_names, path);
}

Character read_character(const std::string& path, const std::vector<std::string>& kit_names) {
  return character_from_gltf(read_gltf(path), kit_names, path);
}

Character character_from_gltf(const GltfMesh& g, const std::vector<std::string>& kit_names, const std::string& path) {
  json j;
  try {
    j = json::parse(g.extras_json.empty() ? "{}" : g.extras_json);
  } catch (const json::exception&) {
    throw InvalidInput(path + ": its extras are not JSON");
  }
  if (!j.contains("mien") || !j["mien"].is_object() || j["mien"].value("kind", "") != "character")
    throw InvalidInput(path + ": not a character mien wrote (no extras.mien); rig it with 'mien rig --mesh'");
  const json& m = j["mien"];
  Character c;
  try {
    // Version 2 (Session 16) may list copies written once (sourceSameAccessor); a version 1 file has none.
    const int version = m.value("version", 1);
    if (version > kCharacterFileVersion)
      throw InvalidInput(path + ": written by a newer mien (character file version " + std::to_string(version) +
                         ", this mien reads up to " + std::to_string(kCharacterFileVersion) + ")");
    const int n = m.at("sourceVertices").get<int>();
    if (n <= 0 || static_cast<int>(g.source_vertex.size()) != g.V.rows())
      throw InvalidInput(path + ": the source vertex map is missing");
    c.rig.name = m.value("name", path);
    c.source_path = m.value("source", "");
    c.method = m.value("method", "");
    c.frame = frame_of(m.at("frame"), path);
    // The source-order mesh: one vertex per source vertex, the glTF's vertices as UV ids.
    Mesh& mesh = c.rig.mesh;
    mesh.V = Eigen::MatrixXd::Constant(n, 3, std::nan(""));
    for (Eigen::Index i = 0; i < g.V.rows(); ++i) {
      const int s = g.source_vertex[i];
      if (s < 0 || s >= n) throw InvalidInput(path + ": a source vertex id is out of range");
      mesh.V.row(s) = 100.0 * g.V.row(i);
    }
    // Copies written once (write_character): each from the source vertex it is the same as, which
    // has a glTF vertex of its own (not a copy: a copy of a copy read before it would get no shapes).
    std::vector<int> same(n);
    for (int v = 0; v < n; ++v) same[v] = v;
    for (size_t k = 0; k + 1 < g.source_same.size(); k += 2) {
      const int v = g.source_same[k], of = g.source_same[k + 1];
      if (v < 0 || of < 0 || v >= n || of >= n) throw InvalidInput(path + ": a source vertex pair is out of range");
      if (!std::isfinite(mesh.V(of, 0)) || same[of] != of || std::isfinite(mesh.V(v, 0)))
        throw InvalidInput(path + ": a source vertex pair names a copy, or a vertex the glTF has or lists twice");
      same[v] = of;
      mesh.V.row(v) = mesh.V.row(of);
    }
    if (!mesh.V.allFinite()) throw InvalidInput(path + ": some source vertices have no glTF vertex");
    if (g.UV.rows() == g.V.rows()) mesh.UV = g.UV;
    for (size_t p = 0; p < g.triangles.size(); ++p) {
      mesh.groups.push_back({p < g.materials.size() ? g.materials[p].name : "", mesh.num_faces()});
      const Eigen::MatrixXi& T = g.triangles[p];
      for (Eigen::Index f = 0; f < T.rows(); ++f) {
        for (int k = 0; k < 3; ++k) {
          mesh.corner_v.push_back(g.source_vertex[T(f, k)]);
          mesh.corner_uv.push_back(mesh.UV.rows() ? T(f, k) : -1);
        }
        mesh.face_start.push_back(static_cast<int>(mesh.corner_v.size()));
      }
    }
    // Morph targets back onto source vertices, then matched like any ARKit rig.
    const BlendshapeMatch match = match_blendshapes(g.target_names, kit_names);
    if (!match.is_arkit_rig()) throw InvalidInput(path + ": its morph targets are not the ARKit shapes");
    // The packed basis built directly, as ExpressionDeltas(kit_names, dense deltas, 0) builds it
    // (the vertices some shape moves, float32 values), without 53 dense #source×3 matrices (133 MB
    // for Blender's flat-shaded ICT head, most of a read's time). Each source vertex takes the
    // last glTF vertex naming it (as a dense fill leaves it), a copy its vertex's.
    std::vector<int> glb_of(n, -1);
    for (size_t i = 0; i < g.source_vertex.size(); ++i) glb_of[g.source_vertex[i]] = static_cast<int>(i);
    for (int v = 0; v < n; ++v)
      if (same[v] != v) glb_of[v] = glb_of[same[v]];
    const int ne = static_cast<int>(kit_names.size());
    std::vector<int> active;
    for (int v = 0; v < n; ++v) {
      double m = 0;
      for (int e = 0; e < ne; ++e) {
        if (match.morph[e] < 0) continue;
        const double f = 100.0 * match.share[e];
        const Eigen::MatrixXd& T = g.targets[match.morph[e]];
        for (int k = 0; k < 3; ++k) m = std::max(m, std::abs(f * T(glb_of[v], k)));
      }
      if (m > 0) active.push_back(v);
    }
    Eigen::MatrixXf basis = Eigen::MatrixXf::Zero(3 * static_cast<Eigen::Index>(active.size()), ne);
    for (int e = 0; e < ne; ++e) {
      if (match.morph[e] < 0) continue;
      const double f = 100.0 * match.share[e];
      const Eigen::MatrixXd& T = g.targets[match.morph[e]];
      for (size_t a = 0; a < active.size(); ++a)
        for (int k = 0; k < 3; ++k) basis(3 * static_cast<Eigen::Index>(a) + k, e) = static_cast<float>(f * T(glb_of[active[a]], k));
    }
    c.rig.expressions = std::make_shared<const ExpressionDeltas>(kit_names, n, std::move(active), std::move(basis));
    for (const json& p : m.at("markers")) c.rig.markers.push_back(point_from_json(p, path));
    for (const json& p : m.at("portrait")) c.rig.portrait.push_back(point_from_json(p, path));
    c.rig.anchors = m.at("anchors").get<std::vector<int>>();
    const json& L = m.at("landmarks");
    c.landmarks.resize(L.size(), 3);
    for (size_t i = 0; i < L.size(); ++i)
      for (int k = 0; k < 3; ++k) c.landmarks(i, k) = L.at(i).at(k).get<double>();
    c.landmark_source = m.value("landmarkSource", "");
  } catch (const json::exception& e) {
    throw InvalidInput(path + ": extras.mien is incomplete (" + std::string(e.what()) + ")");
  }
  for (int a : c.rig.anchors)
    if (a < 0 || a >= c.rig.num_vertices()) throw InvalidInput(path + ": an anchor is out of range");
  for (const auto* pts : {&c.rig.markers, &c.rig.portrait})
    for (const auto& p : *pts)
      for (int k = 0; k < 3; ++k)
        if (p.v[k] < 0 || p.v[k] >= c.rig.num_vertices()) throw InvalidInput(path + ": a marker or portrait point is out of range");
  return c;
}

}  // namespace mien
