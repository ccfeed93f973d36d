#include "mien/io/gltf.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien {
namespace {

using json = nlohmann::json;
constexpr uint32_t kGlbMagic = 0x46546C67, kJsonChunk = 0x4E4F534A, kBinChunk = 0x004E4942;
constexpr int kFloat = 5126, kUInt = 5125, kUShort = 5123, kUByte = 5121;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

// The binary chunk and the JSON arrays that describe it.
struct Builder {
  std::string bin;
  json views = json::array(), accessors = json::array();

  void align4() { bin.resize((bin.size() + 3) & ~size_t(3), '\0'); }
  int view(const void* data, size_t bytes, int target) {
    align4();
    const size_t off = bin.size();
    bin.append(static_cast<const char*>(data), bytes);
    json v = {{"buffer", 0}, {"byteOffset", off}, {"byteLength", bytes}};
    if (target) v["target"] = target;
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  }
  int accessor(json a) {
    accessors.push_back(std::move(a));
    return static_cast<int>(accessors.size()) - 1;
  }
};

void check_finite(const Eigen::MatrixXd& M, const std::string& what) {
  if (!M.allFinite()) throw InvalidInput("glTF: " + what + " has a value that is not finite");
}

std::vector<float> to_floats(const Eigen::MatrixXd& M, double scale) {
  std::vector<float> out(static_cast<size_t>(M.size()));
  size_t k = 0;
  for (Eigen::Index r = 0; r < M.rows(); ++r)
    for (Eigen::Index c = 0; c < M.cols(); ++c) out[k++] = static_cast<float>(M(r, c) * scale);
  return out;
}

// min/max per component of the values as stored (float), as the spec asks.
std::pair<json, json> bounds(const std::vector<float>& v, int comps) {
  std::vector<float> lo(comps, 0), hi(comps, 0);
  for (size_t i = 0; i < v.size(); ++i) {
    const size_t c = i % comps;
    if (i < size_t(comps)) lo[c] = hi[c] = v[i];
    lo[c] = std::min(lo[c], v[i]);
    hi[c] = std::max(hi[c], v[i]);
  }
  return {json(lo), json(hi)};
}

Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const std::vector<Eigen::MatrixXi>& tris) {
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (const auto& T : tris)
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      const Eigen::Vector3d a = V.row(T(t, 0)), b = V.row(T(t, 1)), c = V.row(T(t, 2));
      const Eigen::Vector3d n = (b - a).cross(c - a);  // area-weighted
      for (int k = 0; k < 3; ++k) N.row(T(t, k)) += n.transpose();
    }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double l = N.row(i).norm();
    if (l > 0) N.row(i) /= l;
    else N.row(i) << 0, 0, 1;  // an unused or degenerate vertex still needs a unit normal
  }
  return N;
}

void validate(const GltfMesh& m) {
  const Eigen::Index nv = m.V.rows();
  if (nv == 0 || m.V.cols() != 3) throw InvalidInput("glTF: mesh '" + m.name + "' needs #V×3 positions");
  check_finite(m.V, "positions");
  if (m.N.size() && (m.N.rows() != nv || m.N.cols() != 3)) throw InvalidInput("glTF: normals must be #V×3");
  if (m.UV.size() && (m.UV.rows() != nv || m.UV.cols() != 2)) throw InvalidInput("glTF: UVs must be #V×2");
  check_finite(m.N, "normals");
  check_finite(m.UV, "UVs");
  if (m.triangles.empty()) throw InvalidInput("glTF: mesh '" + m.name + "' has no triangles");
  if (m.materials.size() != m.triangles.size())
    throw InvalidInput("glTF: one material per triangle list is needed");
  for (const auto& T : m.triangles)
    if (T.size() && (T.cols() != 3 || T.minCoeff() < 0 || T.maxCoeff() >= nv))
      throw InvalidInput("glTF: a triangle indexes past the " + std::to_string(nv) + " vertices");
  if (m.target_names.size() != m.targets.size())
    throw InvalidInput("glTF: one name per morph target is needed");
  for (size_t t = 0; t < m.targets.size(); ++t) {
    if (m.targets[t].rows() != nv || m.targets[t].cols() != 3)
      throw InvalidInput("glTF: morph target '" + m.target_names[t] + "' must be #V×3");
    check_finite(m.targets[t], "morph target '" + m.target_names[t] + "'");
  }
  const Eigen::Index nt = static_cast<Eigen::Index>(m.targets.size());
  if (m.weights.size() && m.weights.size() != nt)
    throw InvalidInput("glTF: default weights must have one value per morph target");
  check_finite(m.weights, "default weights");
  if (!m.source_vertex.empty() && static_cast<Eigen::Index>(m.source_vertex.size()) != nv)
    throw InvalidInput("glTF: source_vertex must have one id per vertex");
  if (m.source_same.size() % 2 || (!m.source_same.empty() && m.source_vertex.empty()))
    throw InvalidInput("glTF: source_same must be pairs, with source_vertex");
  for (int v : m.source_same)
    if (v < 0) throw InvalidInput("glTF: source_same holds a negative id");
  const auto& a = m.animation;
  if (a.times.size()) {
    if (nt == 0) throw InvalidInput("glTF: an animation of weights needs morph targets");
    if (a.weights.rows() != a.times.size() || a.weights.cols() != nt)
      throw InvalidInput("glTF: animation weights must be #times×#targets");
    check_finite(a.times, "animation times");
    check_finite(a.weights, "animation weights");
    if (a.times(0) < 0) throw InvalidInput("glTF: animation times must be ≥ 0");
    for (Eigen::Index k = 1; k < a.times.size(); ++k)
      if (!(static_cast<float>(a.times(k)) > static_cast<float>(a.times(k - 1))))
        throw InvalidInput("glTF: animation times must increase (key " + std::to_string(k) + ")");
  }
}

}  // namespace

std::string gltf_binary(const GltfMesh& m, const GltfWriteOptions& options) {
  validate(m);
  const Eigen::Index nv = m.V.rows();
  Builder b;
  json attributes;

  {  // positions (min/max required)
    const auto p = to_floats(m.V, m.scale);
    auto [lo, hi] = bounds(p, 3);
    const int v = b.view(p.data(), p.size() * 4, kArrayBuffer);
    attributes["POSITION"] = b.accessor({{"bufferView", v}, {"componentType", kFloat}, {"count", nv},
                                         {"type", "VEC3"}, {"min", lo}, {"max", hi}});
  }
  {
    const auto n = to_floats(m.N.size() ? m.N : vertex_normals(m.V, m.triangles), 1.0);
    const int v = b.view(n.data(), n.size() * 4, kArrayBuffer);
    attributes["NORMAL"] = b.accessor({{"bufferView", v}, {"componentType", kFloat}, {"count", nv}, {"type", "VEC3"}});
  }
  if (m.UV.size()) {  // glTF's v runs down the image, OBJ's up
    Eigen::MatrixXd uv = m.UV;
    uv.col(1) = (1.0 - uv.col(1).array()).matrix();
    const auto f = to_floats(uv, 1.0);
    const int v = b.view(f.data(), f.size() * 4, kArrayBuffer);
    attributes["TEXCOORD_0"] = b.accessor({{"bufferView", v}, {"componentType", kFloat}, {"count", nv}, {"type", "VEC2"}});
  }

  json targets = json::array();
  for (size_t t = 0; t < m.targets.size(); ++t) {
    auto d = to_floats(m.targets[t], m.scale);
    if (options.zero_below > 0)
      for (size_t i = 0; i < d.size(); i += 3)
        if (std::abs(d[i]) < options.zero_below && std::abs(d[i + 1]) < options.zero_below &&
            std::abs(d[i + 2]) < options.zero_below)
          d[i] = d[i + 1] = d[i + 2] = 0;
    auto [lo, hi] = bounds(d, 3);
    std::vector<uint32_t> idx;
    for (Eigen::Index i = 0; i < nv; ++i)
      if (d[3 * i] != 0 || d[3 * i + 1] != 0 || d[3 * i + 2] != 0) idx.push_back(static_cast<uint32_t>(i));
    json acc = {{"componentType", kFloat}, {"count", nv}, {"type", "VEC3"}, {"min", lo}, {"max", hi}};
    // Sparse: 4 bytes of index + 12 of value per moved vertex, against 12 per vertex dense.
    if (options.sparse && idx.size() * 16 < static_cast<size_t>(nv) * 12) {
      // An all-zero target (the kit's tongueOut) is one explicit zero: the spec allows an accessor
      // with neither view nor sparse values, but assimp 5.2 refuses the whole file for it.
      if (idx.empty()) idx.push_back(0);
      std::vector<float> vals;
      vals.reserve(idx.size() * 3);
      for (uint32_t i : idx) vals.insert(vals.end(), d.begin() + 3 * i, d.begin() + 3 * i + 3);
      const int iv = b.view(idx.data(), idx.size() * 4, 0);
      const int vv = b.view(vals.data(), vals.size() * 4, 0);
      acc["sparse"] = {{"count", idx.size()},
                       {"indices", {{"bufferView", iv}, {"componentType", kUInt}}},
                       {"values", {{"bufferView", vv}}}};
    } else {
      acc["bufferView"] = b.view(d.data(), d.size() * 4, kArrayBuffer);
    }
    targets.push_back({{"POSITION", b.accessor(acc)}});
  }

  json primitives = json::array(), materials = json::array();
  for (size_t p = 0; p < m.triangles.size(); ++p) {
    const auto& T = m.triangles[p];
    const auto& mat = m.materials[p];
    materials.push_back({{"name", mat.name},
                         {"pbrMetallicRoughness",
                          {{"baseColorFactor", {mat.color(0), mat.color(1), mat.color(2), mat.color(3)}},
                           {"metallicFactor", 0.0},
                           {"roughnessFactor", 0.8}}}});
    if (T.rows() == 0) continue;  // a material with no faces keeps its slot, no primitive
    std::vector<uint32_t> idx(static_cast<size_t>(T.size()));
    for (Eigen::Index t = 0; t < T.rows(); ++t)
      for (int k = 0; k < 3; ++k) idx[3 * t + k] = static_cast<uint32_t>(T(t, k));
    const int v = b.view(idx.data(), idx.size() * 4, kElementArrayBuffer);
    const int a = b.accessor({{"bufferView", v}, {"componentType", kUInt}, {"count", idx.size()}, {"type", "SCALAR"}});
    json prim = {{"attributes", attributes}, {"indices", a}, {"material", p}, {"mode", 4}};
    if (!targets.empty()) prim["targets"] = targets;
    primitives.push_back(prim);
  }
  if (primitives.empty()) throw InvalidInput("glTF: mesh '" + m.name + "' has no triangles");

  json mesh = {{"name", m.name}, {"primitives", primitives}};
  if (!m.targets.empty()) {
    mesh["extras"] = {{"targetNames", m.target_names}};
    std::vector<double> w(m.targets.size(), 0.0);
    for (Eigen::Index i = 0; i < m.weights.size(); ++i) w[i] = m.weights(i);
    mesh["weights"] = w;
  }

  json node = {{"name", m.name}, {"mesh", 0}};
  if (!m.node_rotation.allFinite() || !m.node_translation.allFinite())
    throw InvalidInput("glTF: mesh '" + m.name + "': its node's placement is not finite");
  if (!m.node_rotation.isIdentity(0)) {
    if (!(m.node_rotation.transpose() * m.node_rotation).isIdentity(1e-6) || m.node_rotation.determinant() < 0)
      throw InvalidInput("glTF: mesh '" + m.name + "': its node's rotation is not a rotation");
    const Eigen::Quaterniond q = Eigen::Quaterniond(m.node_rotation).normalized();
    node["rotation"] = {q.x(), q.y(), q.z(), q.w()};
  }
  if (!m.node_translation.isZero(0))
    node["translation"] = {m.node_translation(0), m.node_translation(1), m.node_translation(2)};
  json doc = {{"asset", {{"version", "2.0"}, {"generator", "mien"}}},
              {"scene", 0},
              {"scenes", json::array({json{{"nodes", {0}}}})},
              {"nodes", json::array({node})},
              {"meshes", json::array({mesh})},
              {"materials", materials}};

  const auto& an = m.animation;
  if (an.times.size()) {
    std::vector<float> t(static_cast<size_t>(an.times.size()));
    for (Eigen::Index k = 0; k < an.times.size(); ++k) t[k] = static_cast<float>(an.times(k));
    const int tv = b.view(t.data(), t.size() * 4, 0);
    const int ta = b.accessor({{"bufferView", tv}, {"componentType", kFloat}, {"count", t.size()},
                               {"type", "SCALAR"}, {"min", {t.front()}}, {"max", {t.back()}}});
    const auto w = to_floats(an.weights, 1.0);  // row-major: all targets of key 0, then key 1…
    const int wv = b.view(w.data(), w.size() * 4, 0);
    const int wa = b.accessor({{"bufferView", wv}, {"componentType", kFloat}, {"count", w.size()}, {"type", "SCALAR"}});
    const char* interp = an.interpolation == GltfAnimation::Interpolation::Step ? "STEP" : "LINEAR";
    json sampler = {{"input", ta}, {"output", wa}, {"interpolation", interp}};
    json channel = {{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}};
    json anim = {{"name", an.name}, {"samplers", json::array({sampler})}, {"channels", json::array({channel})}};
    doc["animations"] = json::array({anim});
  }

  json extras = json::object();
  if (!m.extras_json.empty()) {
    try {
      extras = json::parse(m.extras_json);
    } catch (const json::exception& e) {
      throw InvalidInput(std::string("glTF: extras_json is not JSON: ") + e.what());
    }
    if (!extras.is_object()) throw InvalidInput("glTF: extras_json must be a JSON object");
  }
  if (!m.source_vertex.empty()) {
    std::vector<uint32_t> s(m.source_vertex.begin(), m.source_vertex.end());
    const int v = b.view(s.data(), s.size() * 4, 0);
    extras["mien"]["sourceVertexAccessor"] =
        b.accessor({{"bufferView", v}, {"componentType", kUInt}, {"count", s.size()}, {"type", "SCALAR"}});
  }
  if (!m.source_same.empty()) {
    std::vector<uint32_t> s(m.source_same.begin(), m.source_same.end());
    const int v = b.view(s.data(), s.size() * 4, 0);
    extras["mien"]["sourceSameAccessor"] =
        b.accessor({{"bufferView", v}, {"componentType", kUInt}, {"count", s.size()}, {"type", "SCALAR"}});
  }
  if (!extras.empty()) doc["extras"] = extras;

  b.align4();
  doc["buffers"] = json::array({json{{"byteLength", b.bin.size()}}});
  doc["bufferViews"] = b.views;
  doc["accessors"] = b.accessors;

  std::string js = doc.dump();
  js.resize((js.size() + 3) & ~size_t(3), ' ');
  std::string out;
  auto put = [&](uint32_t x) { out.append(reinterpret_cast<const char*>(&x), 4); };
  put(kGlbMagic);
  put(2);
  put(static_cast<uint32_t>(12 + 8 + js.size() + 8 + b.bin.size()));
  put(static_cast<uint32_t>(js.size()));
  put(kJsonChunk);
  out += js;
  put(static_cast<uint32_t>(b.bin.size()));
  put(kBinChunk);
  out += b.bin;
  return out;
}

void write_gltf(const std::string& path, const GltfMesh& mesh, const GltfWriteOptions& options) {
  const std::string bytes = gltf_binary(mesh, options);  // validate before touching the file
  write_file_atomic(path, bytes);
}

// ---------------------------------------------------------------------------- reading

namespace {

struct Reader {
  static constexpr size_t kMaxSparseOnly = size_t(1) << 23;  ///< values of an accessor without a view (8M)
  const std::string& name;
  json doc;
  std::string_view bin;

  [[noreturn]] void fail(const std::string& what) const { throw InvalidInput(name + ": " + what); }

  int comps(const std::string& type) const {
    if (type == "SCALAR") return 1;
    if (type == "VEC2") return 2;
    if (type == "VEC3") return 3;
    if (type == "VEC4") return 4;
    fail("accessor type " + type + " is not read");
  }
  // A byte offset, length, stride or count: a non-negative integer (a negative one read as size_t
  // would wrap to a huge offset), or `dflt` when absent and one is given.
  size_t size_field(const json& o, const char* key, std::optional<size_t> dflt = std::nullopt) const {
    if (!o.contains(key)) {
      if (dflt) return *dflt;
      fail(std::string("\"") + key + "\" missing");
    }
    if (!o[key].is_number_unsigned()) fail(std::string("\"") + key + "\" is not a non-negative integer");
    return o[key].get<size_t>();
  }
  static int size_of(int ct) { return ct == kFloat || ct == kUInt ? 4 : ct == kUShort ? 2 : ct == kUByte ? 1 : 0; }

  // Where `count`×`n` components of `ct` start in a buffer view (+ offset), and its stride;
  // fails unless all of them lie inside the view and the view inside the buffer.
  const char* view_data(int view, size_t offset, size_t count, int n, int ct, size_t& stride) const {
    const auto& views = doc.at("bufferViews");
    if (view < 0 || view >= static_cast<int>(views.size())) fail("bufferView " + std::to_string(view) + " missing");
    const auto& v = views[view];
    if (v.value("buffer", 0) != 0) fail("only the GLB buffer is read");
    const size_t vo = size_field(v, "byteOffset", 0), vl = size_field(v, "byteLength");
    const int es = size_of(ct);
    if (!es) fail("component type " + std::to_string(ct) + " is not read");
    const size_t elem = static_cast<size_t>(es) * n;
    stride = size_field(v, "byteStride", elem);
    if (stride < elem) fail("bufferView " + std::to_string(view) + " has a stride shorter than its element");
    // Every size comes from the file: compared without sums that could wrap.
    const bool fits = vo <= bin.size() && vl <= bin.size() - vo &&
                      (count == 0 || (offset <= vl && elem <= vl - offset && count - 1 <= (vl - offset - elem) / stride));
    if (!fits) fail("bufferView " + std::to_string(view) + " runs past its buffer");
    return bin.data() + vo + offset;
  }

  // Reads `count`×`n` components of `ct` from view_data's `base` and `stride` as doubles.
  static void read_values(const char* base, size_t stride, size_t count, int n, int ct, bool normalized, double* out) {
    const int es = size_of(ct);
    for (size_t i = 0; i < count; ++i)
      for (int c = 0; c < n; ++c) {
        const char* p = base + i * stride + c * es;
        double x = 0;
        if (ct == kFloat) { float f; std::memcpy(&f, p, 4); x = f; }
        else if (ct == kUInt) { uint32_t u; std::memcpy(&u, p, 4); x = u; }
        else if (ct == kUShort) { uint16_t u; std::memcpy(&u, p, 2); x = normalized ? u / 65535.0 : u; }
        else { uint8_t u; std::memcpy(&u, p, 1); x = normalized ? u / 255.0 : u; }
        out[i * n + c] = x;
      }
  }

  // Reads `count`×`n` components of `ct` from a buffer view (+ offset) into `out` (sized).
  void read_view(int view, size_t offset, size_t count, int n, int ct, bool normalized, std::vector<double>& out) const {
    size_t stride = 0;
    const char* base = view_data(view, offset, count, n, ct, stride);
    out.resize(count * n);
    read_values(base, stride, count, n, ct, normalized, out.data());
  }

  // Returns an accessor's values, #count×comps (sparse substitution applied).
  Eigen::MatrixXd accessor(int index) const {
    const auto& accs = doc.at("accessors");
    if (index < 0 || index >= static_cast<int>(accs.size())) fail("accessor " + std::to_string(index) + " missing");
    const auto& a = accs[index];
    const size_t count = size_field(a, "count");
    const int n = comps(a.at("type").get<std::string>());
    const int ct = a.at("componentType").get<int>();
    const bool norm = a.value("normalized", false);
    // The view's bounds are checked before anything is allocated: a damaged count in a small file
    // must not allocate gigabytes. An accessor without a view (zeros, then its sparse values) is
    // held to kMaxSparseOnly values.
    const char* base = nullptr;
    size_t stride = 0;
    if (a.contains("bufferView")) {
      base = view_data(a["bufferView"].get<int>(), size_field(a, "byteOffset", 0), count, n, ct, stride);
    } else if (count > kMaxSparseOnly) {
      fail("accessor " + std::to_string(index) + " has no bufferView and " + std::to_string(count) + " values (at most " +
           std::to_string(kMaxSparseOnly) + ")");
    }
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> M =
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>::Zero(count, n);
    if (base) read_values(base, stride, count, n, ct, norm, M.data());
    if (a.contains("sparse")) {
      const auto& s = a["sparse"];
      const size_t sc = size_field(s, "count");
      if (sc > count) fail("accessor " + std::to_string(index) + " has more sparse values than values");
      std::vector<double> idx, vals;
      const auto& si = s.at("indices");
      read_view(si.at("bufferView").get<int>(), size_field(si, "byteOffset", 0), sc, 1,
                si.at("componentType").get<int>(), false, idx);
      const auto& sv = s.at("values");
      read_view(sv.at("bufferView").get<int>(), size_field(sv, "byteOffset", 0), sc, n, ct, norm, vals);
      for (size_t k = 0; k < sc; ++k) {
        if (idx[k] >= count) fail("sparse index past the accessor's count");
        for (int c = 0; c < n; ++c) M(static_cast<Eigen::Index>(idx[k]), c) = vals[k * n + c];
      }
    }
    return M;
  }
};

}  // namespace

void check_glb_header(std::string_view head, uint64_t file_size, const std::string& name) {
  auto u32 = [&](size_t at) {
    uint32_t x;
    std::memcpy(&x, head.data() + at, 4);
    return x;
  };
  if (head.size() < 12 || u32(0) != kGlbMagic) throw InvalidInput(name + ": not a binary glTF (.glb) file");
  if (u32(4) != 2) throw InvalidInput(name + ": glTF version " + std::to_string(u32(4)) + ", 2 is read");
  if (u32(8) > file_size)
    throw InvalidInput(name + ": truncated (the header says " + std::to_string(u32(8)) + " bytes, the file has " +
                       std::to_string(file_size) + ")");
}

GltfMesh parse_gltf(const std::string& bytes, const std::string& name) {
  auto u32 = [&](size_t at) {
    uint32_t x;
    std::memcpy(&x, bytes.data() + at, 4);
    return x;
  };
  if (bytes.size() < 20) throw InvalidInput(name + ": not a binary glTF (.glb) file");
  check_glb_header(bytes, bytes.size(), name);
  Reader r{name, {}, {}};
  const size_t jl = u32(12);
  if (u32(16) != kJsonChunk || 20 + jl > bytes.size()) throw InvalidInput(name + ": first chunk is not JSON");
  try {
    r.doc = json::parse(bytes.begin() + 20, bytes.begin() + 20 + jl);
  } catch (const json::exception& e) {
    throw InvalidInput(name + ": bad JSON chunk: " + e.what());
  }
  size_t at = 20 + ((jl + 3) & ~size_t(3));
  if (at + 8 <= bytes.size() && u32(at + 4) == kBinChunk) {
    const size_t bl = u32(at);
    if (at + 8 + bl > bytes.size()) throw InvalidInput(name + ": truncated binary chunk");
    r.bin = std::string_view(bytes).substr(at + 8, bl);
  }

  GltfMesh m;
  try {
    const auto& doc = r.doc;
    if (!doc.contains("meshes") || doc["meshes"].empty()) r.fail("no mesh");
    const auto& mesh = doc["meshes"][0];
    m.name = mesh.value("name", std::string("mesh"));
    if (doc.contains("nodes"))
      for (const auto& n : doc["nodes"]) {
        if (n.value("mesh", -1) != 0) continue;
        if (n.contains("name")) m.name = n["name"].get<std::string>();
        // Its placement (the first node showing the mesh), rigid part only.
        if (n.contains("matrix")) {
          const auto M = n["matrix"].get<std::vector<double>>();
          if (M.size() != 16) r.fail("a node's matrix has " + std::to_string(M.size()) + " numbers, not 16");
          const Eigen::Map<const Eigen::Matrix4d> A(M.data());  // column-major, as glTF
          m.node_rotation = Eigen::Affine3d(A).rotation();
          m.node_translation = A.block<3, 1>(0, 3);
        }
        if (n.contains("rotation")) {
          const auto q = n["rotation"].get<std::vector<double>>();
          if (q.size() != 4) r.fail("a node's rotation has " + std::to_string(q.size()) + " numbers, not 4");
          m.node_rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
        }
        if (n.contains("translation")) {
          const auto t = n["translation"].get<std::vector<double>>();
          if (t.size() != 3) r.fail("a node's translation has " + std::to_string(t.size()) + " numbers, not 3");
          m.node_translation = Eigen::Vector3d(t[0], t[1], t[2]);
        }
        if (!m.node_rotation.allFinite() || !m.node_translation.allFinite()) r.fail("a node's placement is not finite");
        break;
      }
    if (mesh.contains("extras") && mesh["extras"].contains("targetNames"))
      m.target_names = mesh["extras"]["targetNames"].get<std::vector<std::string>>();

    // Primitives that share POSITION share vertices; others are appended.
    std::map<int, Eigen::Index> base_of;  // POSITION accessor → first vertex in m.V
    std::vector<Eigen::MatrixXd> Vs, Ns, UVs;
    std::vector<std::vector<Eigen::MatrixXd>> Ts;
    Eigen::Index nv = 0;
    size_t ntargets = 0;
    for (const auto& p : mesh.at("primitives")) {
      if (p.value("mode", 4) != 4) r.fail("only triangle primitives are read");
      const auto& at = p.at("attributes");
      const int pa = at.at("POSITION").get<int>();
      const size_t pt = p.contains("targets") ? p["targets"].size() : 0;
      if (!Vs.empty() && pt != ntargets) r.fail("primitives disagree on the number of morph targets");
      ntargets = pt;
      if (!base_of.count(pa)) {
        Eigen::MatrixXd V = r.accessor(pa);
        base_of[pa] = nv;
        nv += V.rows();
        Ns.push_back(at.contains("NORMAL") ? r.accessor(at["NORMAL"].get<int>()) : Eigen::MatrixXd());
        UVs.push_back(at.contains("TEXCOORD_0") ? r.accessor(at["TEXCOORD_0"].get<int>()) : Eigen::MatrixXd());
        std::vector<Eigen::MatrixXd> T;
        for (size_t t = 0; t < pt; ++t) {
          const auto& tg = p["targets"][t];
          T.push_back(tg.contains("POSITION") ? r.accessor(tg["POSITION"].get<int>())
                                              : Eigen::MatrixXd::Zero(V.rows(), 3));
        }
        Ts.push_back(std::move(T));
        Vs.push_back(std::move(V));
      }
      const Eigen::Index base = base_of[pa];
      Eigen::MatrixXd I;
      if (p.contains("indices")) I = r.accessor(p["indices"].get<int>());
      else {
        I.resize(r.accessor(pa).rows(), 1);
        for (Eigen::Index i = 0; i < I.rows(); ++i) I(i, 0) = static_cast<double>(i);
      }
      if (I.rows() % 3) r.fail("a triangle list's length is not a multiple of 3");
      Eigen::MatrixXi T(I.rows() / 3, 3);
      const double count = static_cast<double>(r.accessor(pa).rows());  // the vertices this primitive indexes
      for (Eigen::Index i = 0; i < I.rows(); ++i) {
        if (!(I(i, 0) >= 0 && I(i, 0) < count)) r.fail("a triangle index is past its primitive's vertices");
        T(i / 3, i % 3) = static_cast<int>(I(i, 0) + base);
      }
      m.triangles.push_back(T);
      GltfMaterial mat;
      if (p.contains("material")) {
        const auto& jm = doc.at("materials").at(p["material"].get<int>());
        mat.name = jm.value("name", std::string());
        if (jm.contains("pbrMetallicRoughness") && jm["pbrMetallicRoughness"].contains("baseColorFactor")) {
          const auto c = jm["pbrMetallicRoughness"]["baseColorFactor"].get<std::vector<double>>();
          if (c.size() == 4) mat.color << c[0], c[1], c[2], c[3];
        }
      }
      m.materials.push_back(mat);
    }
    m.V.resize(nv, 3);
    const bool has_n = std::all_of(Ns.begin(), Ns.end(), [](auto& x) { return x.size() > 0; });
    const bool has_uv = std::all_of(UVs.begin(), UVs.end(), [](auto& x) { return x.size() > 0; });
    if (has_n) m.N.resize(nv, 3);
    if (has_uv) m.UV.resize(nv, 2);
    m.targets.assign(ntargets, Eigen::MatrixXd(nv, 3));
    Eigen::Index row = 0;
    for (size_t b = 0; b < Vs.size(); ++b) {
      const Eigen::Index n = Vs[b].rows();
      if (Vs[b].cols() != 3) r.fail("POSITION is not VEC3");
      if (has_n && (Ns[b].rows() != n || Ns[b].cols() != 3)) r.fail("NORMAL does not match the vertices");
      if (has_uv && (UVs[b].rows() != n || UVs[b].cols() != 2)) r.fail("TEXCOORD_0 does not match the vertices");
      m.V.middleRows(row, n) = Vs[b];
      if (has_n) m.N.middleRows(row, n) = Ns[b];
      if (has_uv) {
        m.UV.middleRows(row, n) = UVs[b];
        m.UV.middleRows(row, n).col(1) = (1.0 - UVs[b].col(1).array()).matrix();
      }
      for (size_t t = 0; t < ntargets; ++t) {
        if (Ts[b][t].rows() != n || Ts[b][t].cols() != 3) r.fail("a morph target's POSITION does not match the vertices");
        m.targets[t].middleRows(row, n) = Ts[b][t];
      }
      row += n;
    }
    if (m.target_names.size() != ntargets) {  // unnamed targets get their index
      m.target_names.resize(ntargets);
      for (size_t t = 0; t < ntargets; ++t)
        if (m.target_names[t].empty()) m.target_names[t] = "target" + std::to_string(t);
    }
    m.weights = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(ntargets));
    if (mesh.contains("weights")) {
      const auto w = mesh["weights"].get<std::vector<double>>();
      if (w.size() != ntargets) r.fail("mesh weights do not match the morph targets");
      for (size_t i = 0; i < w.size(); ++i) m.weights(i) = w[i];
    }

    if (doc.contains("animations"))
      for (const auto& an : doc["animations"]) {
        for (const auto& ch : an.at("channels")) {
          if (ch.at("target").value("path", std::string()) != "weights") continue;
          const auto& s = an.at("samplers").at(ch.at("sampler").get<int>());
          const std::string interp = s.value("interpolation", std::string("LINEAR"));
          const Eigen::MatrixXd t = r.accessor(s.at("input").get<int>());
          const Eigen::MatrixXd w = r.accessor(s.at("output").get<int>());
          const Eigen::Index k = t.rows(), nt = static_cast<Eigen::Index>(ntargets);
          const Eigen::Index per = interp == "CUBICSPLINE" ? 3 : 1;
          if (nt == 0 || w.rows() != k * nt * per) r.fail("animation output does not match times × targets");
          m.animation.name = an.value("name", std::string("animation"));
          m.animation.times = t.col(0);
          m.animation.weights.resize(k, nt);
          for (Eigen::Index i = 0; i < k; ++i)
            for (Eigen::Index j = 0; j < nt; ++j) m.animation.weights(i, j) = w((i * per + (per == 3 ? 1 : 0)) * nt + j, 0);
          m.animation.interpolation =
              interp == "STEP" ? GltfAnimation::Interpolation::Step : GltfAnimation::Interpolation::Linear;
          break;
        }
        if (m.animation.times.size()) break;
      }

    if (doc.contains("extras") && doc["extras"].is_object()) {
      json ex = doc["extras"];
      if (ex.contains("mien") && ex["mien"].contains("sourceVertexAccessor")) {
        const Eigen::MatrixXd s = r.accessor(ex["mien"]["sourceVertexAccessor"].get<int>());
        if (s.rows() != nv) r.fail("source vertex ids do not match the vertices");
        m.source_vertex.resize(nv);
        for (Eigen::Index i = 0; i < nv; ++i) {
          // Range-checked before the cast (a float past INT_MAX is undefined behaviour; found by fuzz_gltf).
          if (!(s(i, 0) >= 0 && s(i, 0) <= 2147483647.0)) r.fail("source vertex id out of range");
          m.source_vertex[i] = static_cast<int>(s(i, 0));
        }
        ex["mien"].erase("sourceVertexAccessor");
        if (ex["mien"].contains("sourceSameAccessor")) {
          const Eigen::MatrixXd d = r.accessor(ex["mien"]["sourceSameAccessor"].get<int>());
          if (d.cols() != 1 || d.rows() % 2) r.fail("source vertex pairs are not pairs");
          m.source_same.resize(d.rows());
          for (Eigen::Index i = 0; i < d.rows(); ++i) {
            if (!(d(i, 0) >= 0 && d(i, 0) <= 2147483647.0)) r.fail("source vertex id out of range");
            m.source_same[i] = static_cast<int>(d(i, 0));
          }
          ex["mien"].erase("sourceSameAccessor");
        }
        if (ex["mien"].empty()) ex.erase("mien");
      }
      if (!ex.empty()) m.extras_json = ex.dump();
    }
  } catch (const json::exception& e) {
    throw InvalidInput(name + ": malformed glTF JSON: " + e.what());
  }
  return m;
}

GltfMesh read_gltf(const std::string& path) { return parse_gltf(read_file(path), path); }

// ---------------------------------------------------------------------------- from OBJ

GltfMesh gltf_mesh_from_obj(const Mesh& mesh, const Eigen::MatrixXd& Vin, const std::vector<int>& same) {
  const Eigen::MatrixXd& V = Vin.size() ? Vin : mesh.V;
  if (V.rows() != mesh.V.rows() || V.cols() != 3) throw InvalidInput("glTF: positions must match the mesh");
  if (!same.empty() && static_cast<Eigen::Index>(same.size()) != V.rows())
    throw InvalidInput("glTF: one 'same' entry per vertex");
  for (size_t v = 0; v < same.size(); ++v)
    if (same[v] < 0 || same[v] > static_cast<int>(v) || same[same[v]] != same[v])
      throw InvalidInput("glTF: 'same' must name a lower vertex that is its own");
  const bool has_uv = mesh.UV.rows() > 0;
  // With `same`, UV ids of equal value are one (a split corner's copies have their own ids).
  std::vector<int> uv_same;
  if (has_uv && !same.empty()) {
    std::map<std::pair<double, double>, int> first;
    uv_same.resize(mesh.UV.rows());
    for (Eigen::Index i = 0; i < mesh.UV.rows(); ++i)
      uv_same[i] = first.emplace(std::make_pair(mesh.UV(i, 0), mesh.UV(i, 1)), static_cast<int>(i)).first->second;
  }
  GltfMesh g;
  std::map<std::pair<int, int>, int> vertex_of;  // (position id, UV id) → glTF vertex
  std::vector<int> uv_of;
  auto vertex = [&](int v, int uv) {
    if (!same.empty()) v = same[v];
    if (!uv_same.empty() && uv >= 0) uv = uv_same[uv];
    const auto key = std::make_pair(v, has_uv ? uv : -1);
    auto [it, fresh] = vertex_of.emplace(key, static_cast<int>(g.source_vertex.size()));
    if (fresh) {
      g.source_vertex.push_back(v);
      uv_of.push_back(key.second);
    }
    return it->second;
  };
  std::vector<Mesh::Group> groups = mesh.groups;
  if (groups.empty() || groups[0].first_face != 0) groups.insert(groups.begin(), {"default", 0});
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const int first = groups[gi].first_face;
    const int last = gi + 1 < groups.size() ? groups[gi + 1].first_face : mesh.num_faces();
    std::vector<int> tri;
    for (int f = first; f < last; ++f) {
      const int s = mesh.face_start[f], e = mesh.face_start[f + 1];
      const int a = vertex(mesh.corner_v[s], mesh.corner_uv[s]);
      for (int c = s + 1; c + 1 < e; ++c) {
        tri.push_back(a);
        tri.push_back(vertex(mesh.corner_v[c], mesh.corner_uv[c]));
        tri.push_back(vertex(mesh.corner_v[c + 1], mesh.corner_uv[c + 1]));
      }
    }
    if (tri.empty() && groups[gi].material == "default") continue;
    Eigen::MatrixXi T(static_cast<Eigen::Index>(tri.size() / 3), 3);
    for (size_t i = 0; i < tri.size(); ++i) T(i / 3, i % 3) = tri[i];
    g.triangles.push_back(T);
    g.materials.push_back({groups[gi].material, {0.8, 0.8, 0.8, 1.0}});
  }
  // Vertices no face uses still travel (rigs may index them).
  std::vector<char> used(V.rows(), 0);
  for (int v : g.source_vertex) used[v] = 1;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (!same.empty() && same[v] != v) {
      g.source_same.push_back(static_cast<int>(v));
      g.source_same.push_back(same[v]);
    } else if (!used[v]) {
      vertex(static_cast<int>(v), -1);
    }
  g.V = gather_rows(V, g.source_vertex);
  if (has_uv) {
    g.UV.resize(g.V.rows(), 2);
    for (Eigen::Index i = 0; i < g.V.rows(); ++i)
      g.UV.row(i) = uv_of[i] >= 0 ? Eigen::RowVector2d(mesh.UV.row(uv_of[i])) : Eigen::RowVector2d(0, 0);
  }
  return g;
}

Eigen::MatrixXd gather_rows(const Eigen::MatrixXd& M, const std::vector<int>& ids) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(ids.size()), M.cols());
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || ids[i] >= M.rows()) throw InvalidInput("gather_rows: id past the rows");
    out.row(static_cast<Eigen::Index>(i)) = M.row(ids[i]);
  }
  return out;
}

}  // namespace mien
