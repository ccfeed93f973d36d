#include "mien/import/import.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "mien/character/rig.h"
#include "mien/core/errors.h"
#include "mien/import/ply.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/io/path.h"

namespace mien {

namespace {

// The rotation of a node's linear part, its scale aside (the nearest rotation; a mirror's is a
// half turn about an axis, which is_axis_rotation takes for no turn left on the object).
Eigen::Matrix3d rotation_of(const Eigen::Matrix3d& L) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(L, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  if ((U * svd.matrixV().transpose()).determinant() < 0) U.col(2) *= -1;
  return U * svd.matrixV().transpose();
}

// Appends one object (its vertices, polygons given as vertex ids local to it) to a SourceMesh.
struct Builder {
  SourceMesh& out;
  std::vector<Eigen::RowVector3d> V;
  std::vector<Eigen::RowVector2d> UV;
  bool any_uv = false;

  int begin_part(const std::string& name, const std::string& material) {
    SourceMesh::Part p;
    p.name = name;
    p.kind = part_kind_from_name(name + " " + material);
    p.first_face = out.mesh.num_faces();
    out.parts.push_back(p);
    out.mesh.groups.push_back({material.empty() ? name : material, out.mesh.num_faces()});
    return static_cast<int>(V.size());
  }
  void end_part() {
    auto& p = out.parts.back();
    p.num_faces = out.mesh.num_faces() - p.first_face;
  }
  // Corners are global vertex ids; UVs are per vertex here (glTF, assimp), so uv id = vertex id.
  void face(const int* c, int n, bool uv) {
    for (int k = 0; k < n; ++k) {
      out.mesh.corner_v.push_back(c[k]);
      out.mesh.corner_uv.push_back(uv ? c[k] : -1);
    }
    out.mesh.face_start.push_back(static_cast<int>(out.mesh.corner_v.size()));
  }
  void finish() {
    out.mesh.V.resize(V.size(), 3);
    for (size_t i = 0; i < V.size(); ++i) out.mesh.V.row(i) = V[i];
    if (any_uv) {
      out.mesh.UV.resize(UV.size(), 2);
      for (size_t i = 0; i < UV.size(); ++i) out.mesh.UV.row(i) = UV[i];
    } else {
      std::fill(out.mesh.corner_uv.begin(), out.mesh.corner_uv.end(), -1);
    }
    // Drop empty groups (objects without polygons).
    std::vector<Mesh::Group> g;
    for (size_t i = 0; i < out.mesh.groups.size(); ++i) {
      const int end = i + 1 < out.mesh.groups.size() ? out.mesh.groups[i + 1].first_face : out.mesh.num_faces();
      if (end > out.mesh.groups[i].first_face) g.push_back(out.mesh.groups[i]);
    }
    out.mesh.groups = std::move(g);
  }
};

// ---- glTF -------------------------------------------------------------------------------

bool no_images(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
  return true;  // textures are not needed to fit or pose; their URIs are kept by the writer
}

// Returns an accessor as #count × #components doubles (normalized integers mapped to [0,1]).
Eigen::MatrixXd read_accessor(const tinygltf::Model& m, int index, const std::string& file) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size()))
    throw InvalidInput(file + ": an accessor index is out of range");
  const tinygltf::Accessor& a = m.accessors[index];
  const int nc = tinygltf::GetNumComponentsInType(a.type);
  const int cs = tinygltf::GetComponentSizeInBytes(a.componentType);
  if (nc <= 0 || cs <= 0) throw InvalidInput(file + ": accessor " + std::to_string(index) + " has an unknown type");
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(a.count, nc);
  auto value = [&](const unsigned char* p, int type) -> double {
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); return f; }
      case TINYGLTF_COMPONENT_TYPE_DOUBLE: { double d; std::memcpy(&d, p, 8); return d; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return a.normalized ? *p / 255.0 : *p;
      case TINYGLTF_COMPONENT_TYPE_BYTE: { auto v = static_cast<signed char>(*p); return a.normalized ? std::max(v / 127.0, -1.0) : v; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t v; std::memcpy(&v, p, 2); return a.normalized ? v / 65535.0 : v; }
      case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t v; std::memcpy(&v, p, 2); return a.normalized ? std::max(v / 32767.0, -1.0) : v; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t v; std::memcpy(&v, p, 4); return v; }
      case TINYGLTF_COMPONENT_TYPE_INT: { int32_t v; std::memcpy(&v, p, 4); return v; }
    }
    throw InvalidInput(file + ": accessor " + std::to_string(index) + " has an unknown component type");
  };
  auto view = [&](int bv, size_t offset, size_t stride, size_t count, int type, int ncomp, size_t csize) {
    if (bv < 0 || bv >= static_cast<int>(m.bufferViews.size())) throw InvalidInput(file + ": a buffer view index is out of range");
    const tinygltf::BufferView& v = m.bufferViews[bv];
    if (v.buffer < 0 || v.buffer >= static_cast<int>(m.buffers.size())) throw InvalidInput(file + ": a buffer index is out of range");
    const auto& buf = m.buffers[v.buffer].data;
    const size_t st = stride ? stride : ncomp * csize;
    const size_t base = v.byteOffset + offset;
    if (count && (base + (count - 1) * st + ncomp * csize > buf.size() || offset + (count - 1) * st + ncomp * csize > v.byteLength))
      throw InvalidInput(file + ": accessor " + std::to_string(index) + " reads past its buffer");
    return std::pair<const unsigned char*, size_t>(buf.data() + base, st);
  };
  if (a.bufferView >= 0) {
    // Checked here too, not only in view(): .at() would throw std::out_of_range (fuzz_import).
    if (a.bufferView >= static_cast<int>(m.bufferViews.size())) throw InvalidInput(file + ": a buffer view index is out of range");
    const size_t stride = m.bufferViews[a.bufferView].byteStride;
    auto [p, st] = view(a.bufferView, a.byteOffset, stride, a.count, a.componentType, nc, cs);
    for (size_t i = 0; i < a.count; ++i)
      for (int k = 0; k < nc; ++k) out(i, k) = value(p + i * st + k * cs, a.componentType);
  }
  if (a.sparse.isSparse) {
    const int n = a.sparse.count;
    const int ics = tinygltf::GetComponentSizeInBytes(a.sparse.indices.componentType);
    auto [ip, ist] = view(a.sparse.indices.bufferView, a.sparse.indices.byteOffset, 0, n, a.sparse.indices.componentType, 1, ics);
    auto [vp, vst] = view(a.sparse.values.bufferView, a.sparse.values.byteOffset, 0, n, a.componentType, nc, cs);
    for (int i = 0; i < n; ++i) {
      const double r = value(ip + i * ist, a.sparse.indices.componentType);
      if (r < 0 || r >= static_cast<double>(a.count)) throw InvalidInput(file + ": a sparse index is out of range");
      for (int k = 0; k < nc; ++k) out(static_cast<Eigen::Index>(r), k) = value(vp + i * vst + k * cs, a.componentType);
    }
  }
  if (!out.allFinite()) throw InvalidInput(file + ": accessor " + std::to_string(index) + " holds NaN or infinite values");
  return out;
}

Eigen::Matrix4d node_matrix(const tinygltf::Node& n) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) M(r, c) = n.matrix[4 * c + r];  // column-major
    return M;
  }
  Eigen::Affine3d A = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3) A.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4) A.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]).normalized());
  if (n.scale.size() == 3) A.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
  return A.matrix();
}

// A .glb's 12-byte header said in words (io/gltf's check), before tinygltf's "Invalid magic." /
// "Too short data size for glTF Binary." / "Invalid glTF binary." (a download cut short is the usual case).
void check_glb_file_header(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char h[12] = {};
  f.read(h, sizeof h);
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  check_glb_header(std::string_view(h, static_cast<size_t>(f.gcount())), ec ? UINT64_MAX : size, path);
}

void read_gltf(const std::string& path, SourceMesh& out, const ImportLimits& lim) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(no_images, nullptr);
  std::string err, warn;
  const bool binary = lower_extension_under_gz(path) == ".glb";
  if (binary) check_glb_file_header(path);
  const bool ok = binary ? loader.LoadBinaryFromFile(&m, &err, &warn, path) : loader.LoadASCIIFromFile(&m, &err, &warn, path);
  if (!ok) {
    std::string e = err.empty() ? "not a readable glTF file" : err;
    while (!e.empty() && (e.back() == '\n' || e.back() == '\r')) e.pop_back();
    std::replace(e.begin(), e.end(), '\n', ' ');
    throw InvalidInput(path + ": " + e);
  }
  out.format = "gltf";
  out.up_axis = "y";         // the glTF spec: +Y up, metres
  out.cm_per_unit = 100;
  Builder b{out, {}, {}, false};
  std::map<std::string, int> morph_index;
  std::vector<std::vector<std::pair<int, Eigen::MatrixXd>>> morph_parts;  // per morph: (first vertex, block)

  auto add_mesh = [&](int mi, const Eigen::Matrix4d& M, const std::string& node_name) {
    const tinygltf::Mesh& mesh = m.meshes.at(mi);
    std::vector<std::string> names;
    if (mesh.extras.Has("targetNames") && mesh.extras.Get("targetNames").IsArray())
      for (size_t i = 0; i < mesh.extras.Get("targetNames").ArrayLen(); ++i)
        names.push_back(mesh.extras.Get("targetNames").Get(static_cast<int>(i)).Get<std::string>());
    const Eigen::Matrix3d L = M.topLeftCorner<3, 3>();
    // Primitives that share their vertex accessors (one material each over one vertex set, as
    // mien, Blender and most exporters write) share their vertices here too: read them once.
    std::map<std::pair<int, int>, int> shared_v0;  // (POSITION, TEXCOORD_0 or -1) → first vertex
    for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const tinygltf::Primitive& p = mesh.primitives[pi];
      const int mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
      auto pos = p.attributes.find("POSITION");
      if (pos == p.attributes.end() || (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
                                        mode != TINYGLTF_MODE_TRIANGLE_FAN))
        continue;  // points and lines have no surface
      const Eigen::MatrixXd P = read_accessor(m, pos->second, path);
      if (P.cols() != 3) throw InvalidInput(path + ": POSITION is not a 3-vector");
      auto tc = p.attributes.find("TEXCOORD_0");
      const bool uv = tc != p.attributes.end();
      const auto key = std::make_pair(pos->second, uv ? tc->second : -1);
      const auto seen = shared_v0.find(key);
      const bool fresh = seen == shared_v0.end();
      if (fresh && static_cast<long>(b.V.size() + P.rows()) > lim.max_vertices)
        throw InvalidInput(path + ": more than " + std::to_string(lim.max_vertices) + " vertices (a head needs far fewer)");
      std::string material = p.material >= 0 && p.material < static_cast<int>(m.materials.size()) ? m.materials[p.material].name : "";
      std::string name = !node_name.empty() ? node_name : mesh.name;
      if (mesh.primitives.size() > 1) name += "." + std::to_string(pi);
      const int next_v = b.begin_part(name, material);
      out.parts.back().rotation = rotation_of(L);
      const int v0 = fresh ? next_v : seen->second;
      if (fresh) {
        shared_v0.emplace(key, v0);
        for (Eigen::Index i = 0; i < P.rows(); ++i)
          b.V.push_back((M * Eigen::Vector4d(P(i, 0), P(i, 1), P(i, 2), 1)).head<3>().transpose());
        b.UV.resize(b.V.size(), Eigen::RowVector2d::Zero());
      }
      if (uv && fresh) {
        const Eigen::MatrixXd T = read_accessor(m, tc->second, path);
        if (T.rows() != P.rows() || T.cols() != 2) throw InvalidInput(path + ": TEXCOORD_0 does not match POSITION");
        for (Eigen::Index i = 0; i < T.rows(); ++i) b.UV[v0 + i] = Eigen::RowVector2d(T(i, 0), 1.0 - T(i, 1));  // OBJ's v up
        b.any_uv = true;
      }
      std::vector<long> idx;
      if (p.indices >= 0) {
        const Eigen::MatrixXd I = read_accessor(m, p.indices, path);
        for (Eigen::Index i = 0; i < I.rows(); ++i) {
          // Checked as read: a float accessor's index can be NaN or past any integer (fuzz_import).
          const double x = I(i, 0);
          if (!(x >= 0) || x >= static_cast<double>(P.rows())) throw InvalidInput(path + ": a triangle index is out of range");
          idx.push_back(static_cast<long>(x));
        }
      } else {
        for (Eigen::Index i = 0; i < P.rows(); ++i) idx.push_back(i);
      }
      for (long i : idx)
        if (i < 0 || i >= P.rows()) throw InvalidInput(path + ": a triangle index is out of range");
      auto tri = [&](long a, long c, long d) {
        if (a == c || c == d || a == d) return;  // degenerate (strips use them as joins)
        const int t[3] = {static_cast<int>(v0 + a), static_cast<int>(v0 + c), static_cast<int>(v0 + d)};
        b.face(t, 3, uv);
      };
      if (mode == TINYGLTF_MODE_TRIANGLES)
        for (size_t i = 0; i + 2 < idx.size(); i += 3) tri(idx[i], idx[i + 1], idx[i + 2]);
      else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP)
        for (size_t i = 0; i + 2 < idx.size(); ++i) i % 2 ? tri(idx[i + 1], idx[i], idx[i + 2]) : tri(idx[i], idx[i + 1], idx[i + 2]);
      else
        for (size_t i = 1; i + 1 < idx.size(); ++i) tri(idx[0], idx[i], idx[i + 1]);
      for (size_t t = 0; fresh && t < p.targets.size(); ++t) {
        auto tp = p.targets[t].find("POSITION");
        if (tp == p.targets[t].end()) continue;
        Eigen::MatrixXd D = read_accessor(m, tp->second, path);
        if (D.rows() != P.rows() || D.cols() != 3) throw InvalidInput(path + ": a morph target does not match POSITION");
        D = (D * L.transpose()).eval();  // displacements take the linear part of the node transform
        const std::string tn = t < names.size() && !names[t].empty() ? names[t] : "target" + std::to_string(t);
        auto [it, fresh] = morph_index.emplace(tn, static_cast<int>(morph_parts.size()));
        if (fresh) morph_parts.emplace_back();
        morph_parts[it->second].emplace_back(v0, std::move(D));
      }
      b.end_part();
    }
  };

  std::function<void(int, const Eigen::Matrix4d&, int)> walk = [&](int ni, const Eigen::Matrix4d& parent, int depth) {
    if (ni < 0 || ni >= static_cast<int>(m.nodes.size()) || depth > 64) throw InvalidInput(path + ": a node index is out of range or nodes form a cycle");
    const tinygltf::Node& n = m.nodes[ni];
    const Eigen::Matrix4d M = parent * node_matrix(n);
    if (n.mesh >= 0) {
      if (n.mesh >= static_cast<int>(m.meshes.size())) throw InvalidInput(path + ": a mesh index is out of range");
      add_mesh(n.mesh, M, n.name);
    }
    for (int c : n.children) walk(c, M, depth + 1);
  };
  const int scene = m.defaultScene >= 0 ? m.defaultScene : 0;
  if (scene < static_cast<int>(m.scenes.size())) {
    for (int n : m.scenes[scene].nodes) walk(n, Eigen::Matrix4d::Identity(), 0);
  } else {
    for (size_t i = 0; i < m.meshes.size(); ++i) add_mesh(static_cast<int>(i), Eigen::Matrix4d::Identity(), "");
  }
  b.finish();
  std::vector<std::string> order(morph_index.size());
  for (auto& [n, i] : morph_index) order[i] = n;
  for (size_t i = 0; i < order.size(); ++i) {
    MorphTarget t{order[i], Eigen::MatrixXd::Zero(out.mesh.V.rows(), 3)};
    for (auto& [v0, D] : morph_parts[i]) t.delta.middleRows(v0, D.rows()) = D;
    out.morphs.push_back(std::move(t));
  }
}

// ---- assimp -----------------------------------------------------------------------------

void read_assimp(const std::string& path, SourceMesh& out, const ImportLimits& lim) {
  Assimp::Importer imp;
  // Not triangulated (Mesh keeps polygons); identical vertices joined, so an FBX is not one
  // vertex per corner. Points and lines are skipped below (SortByPType would drop the names
  // of morph targets when it splits a mesh).
  const aiScene* sc = imp.ReadFile(path, aiProcess_JoinIdenticalVertices | aiProcess_ValidateDataStructure);
  if (!sc || !sc->mRootNode) {
    std::string e = imp.GetErrorString();
    std::replace(e.begin(), e.end(), '\n', ' ');
    // assimp's "No suitable reader found for the file format of file "F"." names no format a user
    // could give instead.
    if (e.empty() || e.find("No suitable reader") != std::string::npos)
      throw InvalidInput(path + ": not a mesh file mien reads (OBJ, glTF/GLB, FBX, DAE, PLY, STL, 3DS, …)");
    throw InvalidInput(path + ": " + e);
  }
  out.format = "assimp";
  if (sc->mMetaData) {
    int up = -1;
    if (sc->mMetaData->Get("UpAxis", up) && (up == 1 || up == 2)) out.up_axis = up == 1 ? "y" : "z";
    double f = 0;
    float ff = 0;
    if (sc->mMetaData->Get("UnitScaleFactor", f) && f > 0) out.cm_per_unit = f;  // FBX: cm per unit
    else if (sc->mMetaData->Get("UnitScaleFactor", ff) && ff > 0) out.cm_per_unit = ff;
  }
  Builder b{out, {}, {}, false};
  std::map<std::string, int> morph_index;
  std::vector<std::vector<std::pair<int, Eigen::MatrixXd>>> morph_parts;
  std::function<void(const aiNode*, const aiMatrix4x4&, int)> walk = [&](const aiNode* n, const aiMatrix4x4& parent, int depth) {
    if (depth > 64) throw InvalidInput(path + ": nodes nested too deeply");
    const aiMatrix4x4 M = parent * n->mTransformation;
    Eigen::Matrix4d E;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) E(r, c) = M[r][c];
    const Eigen::Matrix3d L = E.topLeftCorner<3, 3>();
    for (unsigned k = 0; k < n->mNumMeshes; ++k) {
      const aiMesh* am = sc->mMeshes[n->mMeshes[k]];
      if (!(am->mPrimitiveTypes & (aiPrimitiveType_POLYGON | aiPrimitiveType_TRIANGLE))) continue;
      if (static_cast<long>(b.V.size() + am->mNumVertices) > lim.max_vertices)
        throw InvalidInput(path + ": more than " + std::to_string(lim.max_vertices) + " vertices (a head needs far fewer)");
      aiString mat;
      if (am->mMaterialIndex < sc->mNumMaterials) sc->mMaterials[am->mMaterialIndex]->Get(AI_MATKEY_NAME, mat);
      std::string name = n->mName.length ? n->mName.C_Str() : am->mName.C_Str();
      if (n->mNumMeshes > 1) name += "." + std::to_string(k);
      const int v0 = b.begin_part(name, mat.C_Str());
      out.parts.back().rotation = rotation_of(L);
      for (unsigned i = 0; i < am->mNumVertices; ++i) {
        const aiVector3D& p = am->mVertices[i];
        b.V.push_back((E * Eigen::Vector4d(p.x, p.y, p.z, 1)).head<3>().transpose());
      }
      const bool uv = am->HasTextureCoords(0);
      b.UV.resize(b.V.size(), Eigen::RowVector2d::Zero());
      if (uv) {
        b.any_uv = true;
        for (unsigned i = 0; i < am->mNumVertices; ++i) b.UV[v0 + i] = Eigen::RowVector2d(am->mTextureCoords[0][i].x, am->mTextureCoords[0][i].y);
      }
      std::vector<int> c;
      for (unsigned f = 0; f < am->mNumFaces; ++f) {
        const aiFace& af = am->mFaces[f];
        if (af.mNumIndices < 3) continue;
        c.clear();
        for (unsigned j = 0; j < af.mNumIndices; ++j) {
          if (af.mIndices[j] >= am->mNumVertices) throw InvalidInput(path + ": a face index is out of range");
          c.push_back(v0 + static_cast<int>(af.mIndices[j]));
        }
        b.face(c.data(), static_cast<int>(c.size()), uv);
      }
      for (unsigned t = 0; t < am->mNumAnimMeshes; ++t) {
        const aiAnimMesh* an = am->mAnimMeshes[t];
        if (!an->mVertices || an->mNumVertices != am->mNumVertices) continue;
        Eigen::MatrixXd D(am->mNumVertices, 3);
        for (unsigned i = 0; i < am->mNumVertices; ++i) {
          const aiVector3D d = an->mVertices[i] - am->mVertices[i];  // assimp stores absolute positions
          D.row(i) = (L * Eigen::Vector3d(d.x, d.y, d.z)).transpose();
        }
        std::string tn = an->mName.length ? an->mName.C_Str() : "target" + std::to_string(t);
        auto [it, fresh] = morph_index.emplace(tn, static_cast<int>(morph_parts.size()));
        if (fresh) morph_parts.emplace_back();
        morph_parts[it->second].emplace_back(v0, std::move(D));
      }
      b.end_part();
    }
    for (unsigned c = 0; c < n->mNumChildren; ++c) walk(n->mChildren[c], M, depth + 1);
  };
  walk(sc->mRootNode, aiMatrix4x4(), 0);
  b.finish();
  std::vector<std::string> order(morph_index.size());
  for (auto& [nm, i] : morph_index) order[i] = nm;
  for (size_t i = 0; i < order.size(); ++i) {
    MorphTarget t{order[i], Eigen::MatrixXd::Zero(out.mesh.V.rows(), 3)};
    for (auto& [v0, D] : morph_parts[i]) t.delta.middleRows(v0, D.rows()) = D;
    if (!t.delta.allFinite()) throw InvalidInput(path + ": morph target '" + order[i] + "' holds NaN or infinite values");
    out.morphs.push_back(std::move(t));
  }
}

}  // namespace

SourceMesh read_mesh(const std::string& path, const ImportLimits& lim) {
  if (!std::filesystem::exists(path)) throw InvalidInput(path + ": no such file");
  // Said plainly, not as assimp's "no suitable reader" or "File is empty : PATH" (which name the file thrice).
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InvalidInput(path + ": is a directory, not a file");
  if (std::filesystem::is_regular_file(path, ec) && std::filesystem::file_size(path, ec) == 0)
    throw InvalidInput(path + ": empty file");
  SourceMesh out;
  out.path = path;
  const std::string ext = lower_extension_under_gz(path);
  if (ext == ".obj") {
    // Count `v` lines before parsing: a 5-million-vertex file is refused in a fraction of the
    // time (and memory) a parse would take.
    const std::string text = read_file(path);
    long nv = text.starts_with("v ") || text.starts_with("v\t");
    for (size_t i = text.find('\n'); i != std::string::npos; i = text.find('\n', i + 1))
      nv += i + 2 < text.size() && text[i + 1] == 'v' && (text[i + 2] == ' ' || text[i + 2] == '\t');
    if (nv > lim.max_vertices)
      throw InvalidInput(path + ": more than " + std::to_string(lim.max_vertices) + " vertices (" + std::to_string(nv) +
                         "; a head needs far fewer)");
    out.mesh = parse_obj(text, path);
    out.format = "obj";
    // One part per material group; an OBJ has no metadata for units or axes.
    const auto& g = out.mesh.groups;
    if (g.empty() || g[0].first_face > 0)
      out.parts.push_back({"mesh", PartKind::Skin, 0, g.empty() ? out.mesh.num_faces() : g[0].first_face});
    for (size_t i = 0; i < g.size(); ++i) {
      const int end = i + 1 < g.size() ? g[i + 1].first_face : out.mesh.num_faces();
      if (end > g[i].first_face)
        out.parts.push_back({g[i].material, part_kind_from_name(g[i].material), g[i].first_face, end - g[i].first_face});
    }
  } else if (ext == ".ply") {
    // mien's own reader, not assimp's: Debian's assimp 5.2 spins for ever on some PLYs.
    out.mesh = parse_ply(read_file(path), path, lim.max_vertices);
    out.format = "ply";
    out.parts.push_back({"mesh", PartKind::Skin, 0, out.mesh.num_faces()});
  } else if (ext == ".gltf" || ext == ".glb") {
    read_gltf(path, out, lim);
  } else {
    read_assimp(path, out, lim);
  }
  if (out.mesh.num_faces() == 0) throw InvalidInput(path + ": no polygons (points or lines only, or an empty file)");
  if (!out.mesh.V.allFinite()) {
    Eigen::Index bad = 0;
    for (Eigen::Index i = 0; i < out.mesh.V.rows(); ++i)
      if (!out.mesh.V.row(i).allFinite()) { bad = i; break; }
    throw InvalidInput(path + ": vertex " + std::to_string(bad) + " is NaN or infinite");
  }
  bool first_skin = true, shared = true;
  for (const auto& p : out.parts) {
    if (p.kind != PartKind::Skin || p.num_faces == 0) continue;
    if (first_skin) out.object_rotation = p.rotation;
    else shared = shared && (p.rotation - out.object_rotation).cwiseAbs().maxCoeff() < 1e-6;
    first_skin = false;
  }
  if (!shared) out.object_rotation.setIdentity();
  out.vertex_part.assign(out.mesh.V.rows(), -1);
  for (size_t p = 0; p < out.parts.size(); ++p)
    for (int f = out.parts[p].first_face; f < out.parts[p].first_face + out.parts[p].num_faces; ++f)
      for (int c = out.mesh.face_start[f]; c < out.mesh.face_start[f + 1]; ++c)
        if (out.vertex_part[out.mesh.corner_v[c]] < 0) out.vertex_part[out.mesh.corner_v[c]] = static_cast<int>(p);
  return out;
}

Character load_character(const std::string& path, const std::vector<std::string>& kit_names, const FrameOptions& frame) {
  if (lower_extension_under_gz(path) == ".glb" && is_character_file(path)) return read_character(path, kit_names);
  const SourceMesh src = read_mesh(path);
  const BlendshapeMatch match = match_blendshapes([&] {
    std::vector<std::string> n;
    for (const auto& m : src.morphs) n.push_back(m.name);
    return n;
  }(), kit_names);
  if (!match.is_arkit_rig())
    throw InvalidInput(path + ": not a character (" + std::to_string(match.covered) + " of " +
                       std::to_string(kit_names.size()) + " ARKit shapes); rig it first: mien rig --mesh " + path);
  return character_from_blendshapes(src, prepare_mesh(src, frame), match, kit_names);
}

}  // namespace mien
