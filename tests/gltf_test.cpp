// glTF writer/reader: structure against the spec's rules, a round trip through our reader and
// through tinygltf's (an independent loader), OBJ conversion, and bad input.
#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>

#include "default_data.h"
#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"

namespace mien {
namespace {

using json = nlohmann::json;

// A cube (8 vertices, 12 triangles in two materials), UVs, three targets: one moving a single
// vertex (sparse), one moving all (dense), one all zero; an animation of three keys.
GltfMesh small_mesh() {
  GltfMesh m;
  m.name = "cube";
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.V.row(i) << (i & 1) * 2.0 - 1, ((i >> 1) & 1) * 3.0 - 1, ((i >> 2) & 1) * 1.5;
  m.UV = Eigen::MatrixXd::Zero(8, 2);
  for (int i = 0; i < 8; ++i) m.UV.row(i) << 0.1 * i, 0.05 * i + 0.2;
  Eigen::MatrixXi A(6, 3), B(6, 3);
  A << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4;
  B << 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5;
  m.triangles = {A, B};
  m.materials = {{"skin", {0.9, 0.7, 0.6, 1}}, {"lips", {0.8, 0.2, 0.3, 1}}};
  Eigen::MatrixXd one = Eigen::MatrixXd::Zero(8, 3), all = test::gaussian(8, 3, 7) * 0.1;
  one.row(5) << 0.25, -0.5, 0.125;
  m.targets = {one, all, Eigen::MatrixXd::Zero(8, 3)};
  m.target_names = {"jawOpen", "mouthSmileLeft", "tongueOut"};
  m.weights = Eigen::Vector3d(0.5, 0.25, 0);
  m.animation.times = Eigen::Vector3d(0, 0.5, 1.25);
  m.animation.weights.resize(3, 3);
  m.animation.weights << 0, 0, 0, 1, 0.5, 0, 0.25, 1, 0.75;
  m.source_vertex = {0, 1, 2, 3, 4, 5, 6, 7};
  m.extras_json = R"({"mien":{"face":"test","keys":[1,2]}})";
  return m;
}

uint32_t u32(const std::string& s, size_t at) {
  uint32_t x;
  std::memcpy(&x, s.data() + at, 4);
  return x;
}

// Splits a .glb into its JSON and BIN chunks, asserting the container rules on the way.
std::pair<json, std::string> split_glb(const std::string& glb) {
  EXPECT_EQ(u32(glb, 0), 0x46546C67u);
  EXPECT_EQ(u32(glb, 4), 2u);
  EXPECT_EQ(u32(glb, 8), glb.size());
  const uint32_t jl = u32(glb, 12);
  EXPECT_EQ(jl % 4, 0u);
  EXPECT_EQ(u32(glb, 16), 0x4E4F534Au);
  json doc = json::parse(glb.substr(20, jl));
  const uint32_t bl = u32(glb, 20 + jl);
  EXPECT_EQ(bl % 4, 0u);
  EXPECT_EQ(u32(glb, 24 + jl), 0x004E4942u);
  EXPECT_EQ(28 + jl + bl, glb.size());
  return {doc, glb.substr(28 + jl, bl)};
}

// Decodes a float accessor (dense or sparse) by hand, independently of gltf.cpp.
std::vector<float> floats(const json& doc, const std::string& bin, int index) {
  const auto& a = doc["accessors"][index];
  const int n = a["type"] == "VEC3" ? 3 : a["type"] == "VEC2" ? 2 : 1;
  std::vector<float> out(a["count"].get<size_t>() * n, 0.0f);
  if (a.contains("bufferView")) {
    const auto& v = doc["bufferViews"][a["bufferView"].get<int>()];
    std::memcpy(out.data(), bin.data() + v["byteOffset"].get<size_t>(), out.size() * 4);
  }
  if (a.contains("sparse")) {
    const auto& s = a["sparse"];
    const auto& iv = doc["bufferViews"][s["indices"]["bufferView"].get<int>()];
    const auto& vv = doc["bufferViews"][s["values"]["bufferView"].get<int>()];
    for (size_t k = 0; k < s["count"].get<size_t>(); ++k) {
      uint32_t i;
      std::memcpy(&i, bin.data() + iv["byteOffset"].get<size_t>() + 4 * k, 4);
      std::memcpy(&out[i * n], bin.data() + vv["byteOffset"].get<size_t>() + 4 * k * n, 4 * n);
    }
  }
  return out;
}

TEST(GltfTest, StructureFollowsTheSpec) {
  const GltfMesh m = small_mesh();
  auto [doc, bin] = split_glb(gltf_binary(m));
  EXPECT_EQ(doc["asset"]["version"], "2.0");
  EXPECT_EQ(doc["buffers"][0]["byteLength"].get<size_t>(), bin.size());
  for (const auto& v : doc["bufferViews"]) {
    EXPECT_EQ(v["byteOffset"].get<size_t>() % 4, 0u);  // every component here is 4 bytes
    EXPECT_LE(v["byteOffset"].get<size_t>() + v["byteLength"].get<size_t>(), bin.size());
  }
  for (const auto& a : doc["accessors"]) {
    if (!a.contains("bufferView")) continue;
    const int n = a["type"] == "VEC3" ? 3 : a["type"] == "VEC2" ? 2 : 1;
    EXPECT_EQ(doc["bufferViews"][a["bufferView"].get<int>()]["byteLength"].get<size_t>(), a["count"].get<size_t>() * n * 4);
  }
  // min/max of POSITION and of every target: brute force over the decoded values.
  const auto& prim = doc["meshes"][0]["primitives"][0];
  std::vector<int> bounded = {prim["attributes"]["POSITION"].get<int>()};
  for (const auto& t : prim["targets"]) bounded.push_back(t["POSITION"].get<int>());
  for (int ai : bounded) {
    const auto v = floats(doc, bin, ai);
    for (int c = 0; c < 3; ++c) {
      float lo = v[c], hi = v[c];
      for (size_t i = c; i < v.size(); i += 3) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
      EXPECT_EQ(doc["accessors"][ai]["min"][c].get<float>(), lo);
      EXPECT_EQ(doc["accessors"][ai]["max"][c].get<float>(), hi);
    }
  }
  // Targets: the one-vertex target is sparse, the dense one has a view, the zero one is one
  // explicit zero (sparse): assimp 5.2 refuses an accessor with neither view nor sparse values.
  const auto& acc = doc["accessors"];
  EXPECT_TRUE(acc[prim["targets"][0]["POSITION"].get<int>()].contains("sparse"));
  EXPECT_TRUE(acc[prim["targets"][1]["POSITION"].get<int>()].contains("bufferView"));
  const auto& zero = acc[prim["targets"][2]["POSITION"].get<int>()];
  EXPECT_FALSE(zero.contains("bufferView"));
  ASSERT_TRUE(zero.contains("sparse"));
  EXPECT_EQ(zero["sparse"]["count"], 1);
  for (float v : floats(doc, bin, prim["targets"][2]["POSITION"].get<int>())) EXPECT_EQ(v, 0.0f);
  for (const auto& a : doc["accessors"]) EXPECT_TRUE(a.contains("bufferView") || a.contains("sparse")) << a.dump();
  EXPECT_EQ(doc["meshes"][0]["extras"]["targetNames"], json({"jawOpen", "mouthSmileLeft", "tongueOut"}));
  EXPECT_EQ(doc["meshes"][0]["weights"], json({0.5, 0.25, 0.0}));
  EXPECT_EQ(doc["meshes"][0]["primitives"].size(), 2u);
  EXPECT_EQ(prim["attributes"], doc["meshes"][0]["primitives"][1]["attributes"]);  // shared
  const auto& ch = doc["animations"][0]["channels"][0];
  EXPECT_EQ(ch["target"]["path"], "weights");
  EXPECT_EQ(ch["target"]["node"], 0);
  const auto& s = doc["animations"][0]["samplers"][0];
  EXPECT_EQ(s["interpolation"], "LINEAR");
  EXPECT_EQ(acc[s["input"].get<int>()]["max"][0].get<float>(), 1.25f);
  EXPECT_EQ(acc[s["output"].get<int>()]["count"], 9);
  EXPECT_EQ(doc["extras"]["mien"]["face"], "test");
}

TEST(GltfTest, RoundTripThroughOurReader) {
  const GltfMesh m = small_mesh();
  const std::string dir = test::temp_dir("gltf_rt");
  write_gltf(dir + "/cube.glb", m);
  const GltfMesh r = read_gltf(dir + "/cube.glb");
  EXPECT_EQ(r.name, "cube");
  EXPECT_TRUE(r.V.isApprox(m.V, 1e-7));
  EXPECT_TRUE(r.UV.isApprox(m.UV, 1e-7));
  ASSERT_EQ(r.triangles.size(), 2u);
  EXPECT_EQ(r.triangles[0], m.triangles[0]);
  EXPECT_EQ(r.triangles[1], m.triangles[1]);
  EXPECT_EQ(r.materials[1].name, "lips");
  EXPECT_NEAR(r.materials[1].color(1), 0.2, 1e-12);
  EXPECT_EQ(r.target_names, m.target_names);
  for (int t = 0; t < 3; ++t) EXPECT_LT((r.targets[t] - m.targets[t]).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_TRUE(r.weights.isApprox(m.weights));
  EXPECT_TRUE(r.animation.times.isApprox(m.animation.times));
  EXPECT_LT((r.animation.weights - m.animation.weights).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_EQ(r.source_vertex, m.source_vertex);
  EXPECT_EQ(json::parse(r.extras_json), json::parse(m.extras_json));
  // Normals were computed: unit length, and the cube's corner normals point outward.
  ASSERT_EQ(r.N.rows(), 8);
  const Eigen::RowVector3d centre = m.V.colwise().mean();
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(r.N.row(i).norm(), 1.0, 1e-6);
    EXPECT_GT(r.N.row(i).dot(m.V.row(i) - centre), 0) << i;
  }
  // Dense-only output reads back the same.
  const GltfMesh d = parse_gltf(gltf_binary(m, {.sparse = false}), "dense");
  for (int t = 0; t < 3; ++t) EXPECT_EQ(d.targets[t], r.targets[t]);
  // zero_below drops exactly the deltas whose components are all below it.
  const GltfMesh z = parse_gltf(gltf_binary(m, {.sparse = true, .zero_below = 0.1}), "zero");
  int dropped = 0;
  for (int i = 0; i < 8; ++i) {
    const bool small = m.targets[1].row(i).cwiseAbs().maxCoeff() < 0.1;
    dropped += small;
    if (small) EXPECT_EQ(z.targets[1].row(i).norm(), 0.0) << i;
    else EXPECT_EQ(z.targets[1].row(i), r.targets[1].row(i)) << i;
  }
  EXPECT_GT(dropped, 0);
  EXPECT_LT(dropped, 8);
}

TEST(GltfTest, TinygltfLoadsIt) {
  GltfMesh m = small_mesh();
  m.scale = 0.01;  // cm → m
  const std::string glb = gltf_binary(m);
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                          static_cast<unsigned>(glb.size())))
      << err;
  EXPECT_TRUE(err.empty()) << err;
  EXPECT_TRUE(warn.empty()) << warn;
  ASSERT_EQ(model.meshes.size(), 1u);
  const auto& mesh = model.meshes[0];
  ASSERT_TRUE(mesh.extras.Has("targetNames"));
  EXPECT_EQ(mesh.extras.Get("targetNames").Get(0).Get<std::string>(), "jawOpen");
  EXPECT_EQ(mesh.weights, std::vector<double>({0.5, 0.25, 0.0}));
  ASSERT_EQ(mesh.primitives.size(), 2u);
  EXPECT_EQ(mesh.primitives[0].targets.size(), 3u);
  // Positions through tinygltf's accessor/view/buffer, scaled to metres.
  const auto& acc = model.accessors[mesh.primitives[0].attributes.at("POSITION")];
  const auto& view = model.bufferViews[acc.bufferView];
  const float* p = reinterpret_cast<const float*>(model.buffers[view.buffer].data.data() + view.byteOffset + acc.byteOffset);
  for (int i = 0; i < 8; ++i)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(p[3 * i + c], m.V(i, c) * 0.01, 1e-8);
  EXPECT_NEAR(acc.maxValues[1], 0.02, 1e-7);
  // The sparse target as tinygltf sees it.
  const auto& t0 = model.accessors[mesh.primitives[0].targets[0].at("POSITION")];
  EXPECT_TRUE(t0.sparse.isSparse);
  EXPECT_EQ(t0.sparse.count, 1);
  ASSERT_EQ(model.animations.size(), 1u);
  EXPECT_EQ(model.animations[0].channels[0].target_path, "weights");
  EXPECT_EQ(model.animations[0].samplers[0].interpolation, "LINEAR");
  EXPECT_EQ(model.materials[1].name, "lips");
  EXPECT_NEAR(model.materials[1].pbrMetallicRoughness.baseColorFactor[0], 0.8, 1e-12);
}

// assimp (Debian 12's 5.2, what FBX converters, Godot's and many tools' importers use) loads
// the file with every target, the all-zero one included, as an anim mesh of base + delta.
TEST(GltfTest, AssimpLoadsIt) {
  const GltfMesh m = small_mesh();
  const std::string glb = gltf_binary(m);
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFileFromMemory(glb.data(), glb.size(), 0, "glb");
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_EQ(scene->mNumMeshes, 2u);  // one per primitive
  for (unsigned p = 0; p < scene->mNumMeshes; ++p) {
    const aiMesh* mesh = scene->mMeshes[p];
    ASSERT_EQ(mesh->mNumAnimMeshes, 3u);
    for (unsigned t = 0; t < 3; ++t) {
      const aiAnimMesh* am = mesh->mAnimMeshes[t];
      ASSERT_EQ(am->mNumVertices, mesh->mNumVertices);
      for (unsigned i = 0; i < am->mNumVertices; ++i)
        for (int c = 0; c < 3; ++c)
          EXPECT_NEAR(am->mVertices[i][c] - mesh->mVertices[i][c], m.targets[t](i, c), 1e-6) << t << " " << i;
    }
  }
}

// Node 0's placement: written as glTF's rotation (a unit quaternion) and translation, read back by
// our reader and applied by assimp's (its root-to-mesh transform) to every vertex; a matrix that is
// not a rotation is refused before anything is written.
TEST(GltfTest, NodePlacementRoundTripsAndConsumersApplyIt) {
  GltfMesh m = small_mesh();
  m.node_rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
  m.node_translation = Eigen::Vector3d(0.3, 1.6, -0.2);
  const std::string glb = gltf_binary(m);
  const GltfMesh r = parse_gltf(glb, "placed.glb");
  EXPECT_LT((r.node_rotation - m.node_rotation).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.node_translation - m.node_translation).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.V - m.V).cwiseAbs().maxCoeff(), 1e-6) << "the vertices stay in the mesh's own frame";
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFileFromMemory(glb.data(), glb.size(), 0, "glb");
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  std::function<const aiNode*(const aiNode*, aiMatrix4x4&)> find = [&](const aiNode* n, aiMatrix4x4& M) -> const aiNode* {
    const aiMatrix4x4 here = M * n->mTransformation;
    if (n->mNumMeshes > 0) return M = here, n;
    for (unsigned c = 0; c < n->mNumChildren; ++c) {
      aiMatrix4x4 Mc = here;
      if (const aiNode* f = find(n->mChildren[c], Mc)) return M = Mc, f;
    }
    return nullptr;
  };
  aiMatrix4x4 M;
  ASSERT_NE(find(scene->mRootNode, M), nullptr);
  const aiMesh* mesh = scene->mMeshes[0];
  for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
    const aiVector3D w = M * mesh->mVertices[i];
    const Eigen::Vector3d p(mesh->mVertices[i].x, mesh->mVertices[i].y, mesh->mVertices[i].z);
    const Eigen::Vector3d want = m.node_rotation * p + m.node_translation;
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(w[c], want(c), 1e-5) << i;
  }
  GltfMesh bad = small_mesh();
  bad.node_rotation = Eigen::Vector3d(1, 1, -1).asDiagonal();  // a mirror
  EXPECT_THROW(gltf_binary(bad), InvalidInput);
  bad.node_rotation = 2 * Eigen::Matrix3d::Identity();
  EXPECT_THROW(gltf_binary(bad), InvalidInput);
}

TEST(GltfTest, BadInputThrowsAndWritesNothing) {
  const std::string dir = test::temp_dir("gltf_bad");
  auto expect_bad = [&](GltfMesh m, const char* what) {
    EXPECT_THROW(write_gltf(dir + "/bad.glb", m), InvalidInput) << what;
    EXPECT_FALSE(std::filesystem::exists(dir + "/bad.glb")) << what;
  };
  GltfMesh m = small_mesh();
  m.V(3, 1) = std::nan("");
  expect_bad(m, "NaN position");
  m = small_mesh();
  m.triangles[1](0, 0) = 8;
  expect_bad(m, "index past V");
  m = small_mesh();
  m.target_names.pop_back();
  expect_bad(m, "names vs targets");
  m = small_mesh();
  m.animation.times(2) = 0.5;
  expect_bad(m, "times not increasing");
  m = small_mesh();
  m.animation.weights.conservativeResize(3, 2);
  expect_bad(m, "weights vs targets");
  m = small_mesh();
  m.extras_json = "[1,2";
  expect_bad(m, "bad extras");
  m = small_mesh();
  m.materials.pop_back();
  expect_bad(m, "materials vs lists");
}

TEST(GltfTest, ReaderRejectsDamagedFiles) {
  const std::string glb = gltf_binary(small_mesh());
  EXPECT_THROW(parse_gltf("", "empty.glb"), InvalidInput);
  EXPECT_THROW(parse_gltf("glTF but not really a binary file", "text.glb"), InvalidInput);
  EXPECT_THROW(parse_gltf(glb.substr(0, glb.size() / 2), "half.glb"), InvalidInput);
  std::string bad = glb;
  bad[24] = '#';  // inside the JSON
  EXPECT_THROW(parse_gltf(bad, "json.glb"), InvalidInput);
  try {
    parse_gltf(glb.substr(0, glb.size() - 64), "cut.glb");
    FAIL() << "a truncated file was read";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("cut.glb"), std::string::npos) << e.what();
  }
}

namespace {
// The .glb with its JSON chunk changed by `edit` (the binary chunk kept).
std::string with_json(const std::string& glb, const std::function<void(nlohmann::json&)>& edit) {
  uint32_t len = 0;
  std::memcpy(&len, glb.data() + 12, 4);
  nlohmann::json j = nlohmann::json::parse(glb.substr(20, len));
  edit(j);
  std::string text = j.dump();
  while (text.size() % 4) text += ' ';
  const std::string bin = glb.substr(20 + len);
  std::string out = glb.substr(0, 12);
  const uint32_t n = static_cast<uint32_t>(text.size()), total = static_cast<uint32_t>(20 + n + bin.size());
  std::memcpy(out.data() + 8, &total, 4);
  out.append(reinterpret_cast<const char*>(&n), 4).append("JSON").append(text).append(bin);
  return out;
}
}  // namespace

// Sizes in the JSON are the file's word: a negative offset (read as an unsigned it wraps to just
// below 2^64, and the bounds sum wrapped with it: found by fuzz_gltf), offsets and counts near
// 2^64, and a count far past the file are refused with the file's name, nothing read out of bounds.
TEST(GltfTest, ReaderRefusesSizesPastTheBufferWhateverTheirValue) {
  const std::string glb = gltf_binary(small_mesh());
  ASSERT_NO_THROW(parse_gltf(with_json(glb, [](nlohmann::json&) {}), "same.glb")) << "the repacking keeps a good file";
  const std::vector<std::pair<std::string, std::function<void(nlohmann::json&)>>> damage = {
      {"negative view offset", [](nlohmann::json& j) { j["bufferViews"][1]["byteOffset"] = -800; }},
      {"view offset near 2^64", [](nlohmann::json& j) { j["bufferViews"][1]["byteOffset"] = 18446744073709550816ull; }},
      {"view length near 2^64", [](nlohmann::json& j) { j["bufferViews"][0]["byteLength"] = 18446744073709551615ull; }},
      {"accessor offset near 2^64", [](nlohmann::json& j) { j["accessors"][0]["byteOffset"] = 18446744073709551600ull; }},
      {"stride near 2^64", [](nlohmann::json& j) { j["bufferViews"][0]["byteStride"] = 9223372036854775808ull; }},
      {"count near 2^64", [](nlohmann::json& j) { j["accessors"][0]["count"] = 18446744073709551615ull; }},
      {"count past the file", [](nlohmann::json& j) { j["accessors"][0]["count"] = 1u << 30; }},
      {"count of 2^26 (2 GB of values)", [](nlohmann::json& j) { j["accessors"][0]["count"] = 1u << 26; }},
      {"stride shorter than the element", [](nlohmann::json& j) { j["bufferViews"][0]["byteStride"] = 4; }},
      {"no view, 2^26 values", [](nlohmann::json& j) {
         j["accessors"][0].erase("bufferView");
         j["accessors"][0]["count"] = 1u << 26;
       }},
      {"count as text", [](nlohmann::json& j) { j["accessors"][0]["count"] = "400"; }},
  };
  for (const auto& [what, edit] : damage) {
    try {
      parse_gltf(with_json(glb, edit), "damaged.glb");
      ADD_FAILURE() << what << ": read";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("damaged.glb"), std::string::npos) << what << ": " << e.what();
    }
  }
}

TEST(GltfTest, ObjConversionSplitsUvSeams) {
  // A quad and a triangle sharing an edge whose second corner has another UV in the triangle.
  const Mesh mesh = parse_obj(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 9 9 9\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\nvt 0.7 0.7\n"
      "usemtl a\nf 1/1 2/2 3/3 4/4\nusemtl b\nf 2/5 5/6 3/3\n",
      "seam.obj");
  const GltfMesh g = gltf_mesh_from_obj(mesh);
  EXPECT_EQ(g.V.rows(), 4 + 2 + 1);  // quad's 4, vertex 2 again (new UV) and 5, the unused one
  ASSERT_EQ(g.triangles.size(), 2u);
  EXPECT_EQ(g.triangles[0].rows(), 2);
  EXPECT_EQ(g.triangles[1].rows(), 1);
  EXPECT_EQ(g.materials[1].name, "b");
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) EXPECT_EQ(g.V.row(i), mesh.V.row(g.source_vertex[i]));
  // Every triangle corner keeps its source position and UV.
  const int b0 = g.triangles[1](0, 0);
  EXPECT_EQ(g.source_vertex[b0], 1);
  EXPECT_NEAR(g.UV(b0, 0), 0.5, 1e-12);
  EXPECT_EQ(std::count(g.source_vertex.begin(), g.source_vertex.end(), 5), 1);
  const GltfMesh r = parse_gltf(gltf_binary(g), "seam.glb");
  EXPECT_EQ(r.source_vertex, g.source_vertex);
}

TEST(GltfTest, FaceKitNeutralWithAllShapes) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  GltfMesh g = gltf_mesh_from_obj(kit.neutral());
  for (int e = 0; e < kit.num_expressions(); ++e) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(kit.num_expressions());
    w(e) = 1;
    g.targets.push_back(gather_rows(kit.pose(kit.neutral().V, w) - kit.neutral().V, g.source_vertex));
    g.target_names.push_back(kit.expression_names()[e]);
  }
  g.scale = 0.01;
  const std::string glb = gltf_binary(g);
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                          static_cast<unsigned>(glb.size())))
      << err;
  EXPECT_EQ(model.meshes[0].primitives[0].targets.size(), static_cast<size_t>(kit.num_expressions()));
  const GltfMesh r = parse_gltf(glb, "kit.glb");
  ASSERT_EQ(r.V.rows(), g.V.rows());
  EXPECT_GE(r.V.rows(), kit.num_vertices());
  // Posing the read file with jawOpen = 1 gives the kit's pose (float precision, in metres).
  const int jaw = kit.expression_index("jawOpen");
  ASSERT_GE(jaw, 0);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(kit.num_expressions());
  w(jaw) = 1;
  const Eigen::MatrixXd want = gather_rows(kit.pose(kit.neutral().V, w), g.source_vertex) * 0.01;
  EXPECT_LT((r.V + r.targets[jaw] - want).cwiseAbs().maxCoeff(), 1e-6);
}

}  // namespace
}  // namespace mien
