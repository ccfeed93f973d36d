// Mesh import: OBJ, glTF (hand-made, with a morph target), PLY (mien's reader, ply_test.cpp); bad input.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstring>
#include <limits>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <fstream>

#include "helpers.h"
#include "mien/character/source.h"
#include "mien/core/errors.h"
#include "mien/import/import.h"
#include "mien/io/gltf.h"
#include "mien/io/path.h"

namespace mien {
namespace {

void write_text(const std::string& path, const std::string& s) {
  std::ofstream(path, std::ios::binary) << s;
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8;
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

template <class T>
void put(std::string& b, T v) {
  char c[sizeof(T)];
  std::memcpy(c, &v, sizeof(T));
  b.append(c, sizeof(T));
}

// A glTF with one node (translated by +1 in x, scaled ×2), a quad as two triangles, UVs and one
// morph target named through mesh.extras.targetNames.
std::string gltf_text() {
  std::string b;
  const float P[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (auto& p : P) for (float x : p) put(b, x);                // 48 bytes positions
  const float T[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (auto& p : T) for (float x : p) put(b, x);                // 32 bytes UVs
  for (uint16_t i : {0, 1, 2, 0, 2, 3}) put(b, i);              // 12 bytes indices
  const float D[4][3] = {{0, 0, 0}, {0, 0, 0.5f}, {0, 0, 0}, {0, 0, 0}};
  for (auto& p : D) for (float x : p) put(b, x);                // 48 bytes morph deltas
  return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
  "nodes":[{"name":"Head","mesh":0,"translation":[1,0,0],"scale":[2,2,2]}],
  "meshes":[{"name":"HeadMesh","extras":{"targetNames":["jawOpen"]},"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},
   "indices":2,"material":0,"targets":[{"POSITION":3}]}]}],
  "materials":[{"name":"skin"}],
  "buffers":[{"byteLength":140,"uri":"data:application/octet-stream;base64,)" + base64(b) + R"("}],
  "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":32},
   {"buffer":0,"byteOffset":80,"byteLength":12},{"buffer":0,"byteOffset":92,"byteLength":48}],
  "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
   {"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"},
   {"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"},
   {"bufferView":3,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[0,0,0.5]}]})";
}

TEST(ImportTest, ReadsGltfWithNodeTransformUvsAndMorphNames) {
  const std::string dir = test::temp_dir("import_gltf");
  write_text(dir + "/q.gltf", gltf_text());
  const SourceMesh m = read_mesh(dir + "/q.gltf");
  ASSERT_EQ(m.mesh.V.rows(), 4);
  EXPECT_EQ(m.mesh.num_faces(), 2);
  EXPECT_NEAR(m.mesh.V(1, 0), 3.0, 1e-6);  // 1 × scale 2 + translation 1
  EXPECT_NEAR(m.mesh.V(2, 1), 2.0, 1e-6);
  ASSERT_EQ(m.mesh.UV.rows(), 4);
  EXPECT_NEAR(m.mesh.UV(2, 1), 0.0, 1e-6);  // glTF v=1 is OBJ's v=0
  ASSERT_EQ(m.morphs.size(), 1u);
  EXPECT_EQ(m.morphs[0].name, "jawOpen");
  EXPECT_NEAR(m.morphs[0].delta(1, 2), 1.0, 1e-6);  // 0.5 × the node's scale
  ASSERT_EQ(m.parts.size(), 1u);
  EXPECT_EQ(m.parts[0].name, "Head");
  EXPECT_EQ(m.mesh.groups.at(0).material, "skin");
  EXPECT_EQ(m.up_axis, "y");
  EXPECT_EQ(m.cm_per_unit, 100);
}

// Primitives over one vertex set (one per material, as mien, Blender and most exporters write)
// are one set of vertices, not a copy per primitive (a 12-material head read as 12 heads once
// made a 347k-vertex rig that crashed three.js).
TEST(ImportTest, GltfPrimitivesSharingVerticesReadThemOnce) {
  GltfMesh g;
  g.V.resize(4, 3);
  g.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  Eigen::MatrixXi a(1, 3), b(1, 3);
  a << 0, 1, 2;
  b << 0, 2, 3;
  g.triangles = {a, b};
  g.materials = {GltfMaterial{"skin"}, GltfMaterial{"lips"}};
  g.target_names = {"jawOpen"};
  g.targets = {Eigen::MatrixXd::Zero(4, 3)};
  g.targets[0](3, 1) = -0.5;
  const std::string d = test::temp_dir("import_shared");
  write_gltf(d + "/two.glb", g);
  const SourceMesh m = read_mesh(d + "/two.glb");
  EXPECT_EQ(m.mesh.V.rows(), 4);
  EXPECT_EQ(m.mesh.num_faces(), 2);
  EXPECT_EQ(m.parts.size(), 2u);
  ASSERT_EQ(m.morphs.size(), 1u);
  EXPECT_EQ(m.morphs[0].delta.rows(), 4);
  EXPECT_DOUBLE_EQ(m.morphs[0].delta(3, 1), -0.5);
  // Both triangles use vertex 0 and 2: the same ids, not copies.
  EXPECT_EQ(m.mesh.corner_v[0], m.mesh.corner_v[3]);
  EXPECT_EQ(m.mesh.corner_v[2], m.mesh.corner_v[4]);
}

TEST(ImportTest, ReadsPlyQuadsAndObjGroupsAsParts) {
  const std::string dir = test::temp_dir("import_ply");
  write_text(dir + "/q.ply",
             "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n4 0 1 2 3\n4 1 4 5 2\n");
  const SourceMesh p = read_mesh(dir + "/q.ply");
  EXPECT_EQ(p.mesh.V.rows(), 6);
  ASSERT_EQ(p.mesh.num_faces(), 2);
  EXPECT_EQ(p.mesh.face_start[1] - p.mesh.face_start[0], 4) << "quads kept as quads";
  EXPECT_EQ(p.mesh.triangles().rows(), 4);

  write_text(dir + "/h.obj",
             "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nv 6 5 5\nv 5 6 5\n"
             "usemtl Skin\nf 1 2 3 4\nusemtl Eyeball_L\nf 5 6 7\n");
  const SourceMesh o = read_mesh(dir + "/h.obj");
  ASSERT_EQ(o.parts.size(), 2u);
  EXPECT_EQ(o.parts[0].kind, PartKind::Skin);
  EXPECT_EQ(o.parts[1].kind, PartKind::Eye);
  EXPECT_EQ(o.vertex_part, (std::vector<int>{0, 0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(part_kind_from_name("Teeth_Lower"), PartKind::Teeth);
  EXPECT_EQ(part_kind_from_name("Eyelashes"), PartKind::Other);
  EXPECT_EQ(part_kind_from_name("M_LacrimalFluid"), PartKind::Other);  // ICT: a wet film over the lids, not skin
  EXPECT_EQ(part_kind_from_name("CC_Base_Body"), PartKind::Skin);
}

// The one extension check the importer, the CLI (mien animate/rig/draw --out) and the studio
// (is_glb, a photo, a character, a session) make: the file name's last ".xyz", case aside.
TEST(ImportTest, HasExtensionIsTheFileNamesLastExtensionCaseAside) {
  EXPECT_TRUE(has_extension("head.glb", ".glb"));
  EXPECT_TRUE(has_extension("HEAD.GLB", ".glb"));
  EXPECT_TRUE(has_extension("Head.GlB", ".glb"));
  EXPECT_TRUE(has_extension("head.glb", ".GLB")) << "the asked extension's case does not matter either";
  EXPECT_TRUE(has_extension("/some/Dir.With.Dots/x.CSV", ".csv"));
  EXPECT_FALSE(has_extension("head", ".glb")) << "no extension";
  EXPECT_FALSE(has_extension("a.glb/file", ".glb")) << "a dot in a folder's name is not the file's extension";
  EXPECT_FALSE(has_extension("a.b/file", ".b"));
  EXPECT_FALSE(has_extension(".GLB", ".glb")) << "a dot file's name is its stem (std::filesystem's rule)";
  EXPECT_FALSE(has_extension("x/.glb", ".glb"));
  EXPECT_FALSE(has_extension("head.glb.gz", ".glb")) << "the last extension only";
  EXPECT_FALSE(has_extension("head.glbx", ".glb"));
  EXPECT_FALSE(has_extension("head.gl", ".glb"));
  EXPECT_FALSE(has_extension("head.", ".glb"));
  EXPECT_TRUE(has_extension("head.", "."));
  EXPECT_FALSE(has_extension("", ".glb"));
  EXPECT_EQ(lower_extension("A.B/HEAD.OBJ"), ".obj");
  EXPECT_EQ(lower_extension("a.b/file"), "");
  EXPECT_EQ(lower_extension(".GLB"), "");
  EXPECT_EQ(lower_extension_under_gz("A.B/HEAD.OBJ.GZ"), ".obj");
  EXPECT_EQ(lower_extension_under_gz("head.obj.gz"), ".obj");
  EXPECT_EQ(lower_extension_under_gz("HEAD.GLB"), ".glb");
  EXPECT_EQ(lower_extension_under_gz("x/.obj.gz"), "") << "under the .gz, a dot file's name";

  // The importer picks its reader by it: an upper-case OBJ in a dotted folder reads as the OBJ it is.
  const std::string dir = test::temp_dir("import_ext") + "/a.b";
  std::filesystem::create_directories(dir);
  write_text(dir + "/TRI.OBJ", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const SourceMesh m = read_mesh(dir + "/TRI.OBJ");
  EXPECT_EQ(m.mesh.V.rows(), 3);
  EXPECT_EQ(m.mesh.num_faces(), 1);
  // Gzipped, the ".GZ" in any case: inflated and read by what is under it (review21).
  ASSERT_EQ(std::system(("gzip -c '" + dir + "/TRI.OBJ' > '" + dir + "/TRI.OBJ.GZ'").c_str()), 0);
  const SourceMesh g = read_mesh(dir + "/TRI.OBJ.GZ");
  EXPECT_EQ(g.mesh.V.rows(), 3);
  EXPECT_EQ(g.mesh.num_faces(), 1);
}

TEST(ImportTest, BadInputIsOneLineNamingTheFile) {
  const std::string dir = test::temp_dir("import_bad");
  auto expect_bad = [&](const std::string& name, const std::string& content, const std::string& what,
                        const ImportLimits& lim = {}) {
    const std::string path = dir + "/" + name;
    if (!content.empty()) write_text(path, content);
    try {
      read_mesh(path, lim);
      ADD_FAILURE() << "accepted " << name;
    } catch (const InvalidInput& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(name), std::string::npos) << msg;
      EXPECT_NE(msg.find(what), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  };
  expect_bad("missing.glb", "", "no such file");
  expect_bad("junk.glb", "this is not a glb", "not a binary glTF (.glb) file");
  {  // a download cut short: said as such (tinygltf's words were "Invalid glTF binary.")
    std::string glb = std::string("glTF") + std::string("\x02\0\0\0\xe8\x03\0\0", 8) + std::string(28, ' ');
    write_text(dir + "/cut.glb", glb);
    expect_bad("cut.glb", "", "truncated (the header says 1000 bytes, the file has 40)");
    glb[4] = 1;
    write_text(dir + "/v1.glb", glb);
    expect_bad("v1.glb", "", "glTF version 1, 2 is read");
  }
  expect_bad("junk.fbx", "neither is this an fbx", "");
  expect_bad("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN");
  expect_bad("points.ply",
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n",
             "");
  ImportLimits small;
  small.max_vertices = 3;
  expect_bad("big.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "more than 3 vertices", small);
  write_text(dir + "/big.gltf", gltf_text());
  expect_bad("big.gltf", "", "more than 3 vertices", small);
  // Indices stored as floats, one past any integer (fuzz_import found the cast undefined): refused.
  const std::pair<float, const char*> bad_indices[] = {{1e22f, "index is out of range"}, {-1.0f, "index is out of range"},
      {3.0f, "index is out of range"}, {std::numeric_limits<float>::quiet_NaN(), "NaN or infinite"}};
  for (const auto& [bad, what] : bad_indices) {
    std::string buf;
    for (float x : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) put(buf, x);  // 36 bytes positions
    for (float i : {0.f, 1.f, bad}) put(buf, i);                               // 12 bytes indices
    write_text(dir + "/float_index.gltf",
               R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
  "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
  "buffers":[{"byteLength":48,"uri":"data:application/octet-stream;base64,)" + base64(buf) + R"("}],
  "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":12}],
  "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
   {"bufferView":1,"componentType":5126,"count":3,"type":"SCALAR"}]})");
    expect_bad("float_index.gltf", "", what);
  }
  // A 5-million-vertex scan at the default limit: refused before it is parsed.
  {
    std::string huge;
    huge.reserve(5'000'000 * 8 + 16);
    for (int i = 0; i < 5'000'000; ++i) huge += "v 0 0 0\n";
    huge += "f 1 2 3\n";
    write_text(dir + "/huge.obj", huge);
  }
  expect_bad("huge.obj", "", "more than 2000000 vertices (5000000;");
  std::filesystem::remove(dir + "/huge.obj");
}

TEST(ImportTest, PrepareTurnsAHeadWoundInwardOutwardForTheFit) {
  // A closed head-sized octahedron (cm), wound outward, and the same mirrored in x with its
  // polygons as they were, as a negative scale in Blender leaves it: wound inward. Its render
  // culled the face ("no face found"); the fit gets it turned outward, the file keeps its own.
  const std::string dir = test::temp_dir("import_inward");
  for (const bool mirrored : {false, true}) {
    std::string obj;
    const double sx = mirrored ? -1 : 1;
    obj += "v " + std::to_string(9 * sx) + " 0 0\nv " + std::to_string(-9 * sx) + " 0 0\n";
    obj += "v 0 12 0\nv 0 -12 0\nv 0 0 10\nv 0 0 -10\n";
    for (int a : {1, 2})
      for (int b : {3, 4})
        for (int c : {5, 6}) {
          const int sign = (a == 1 ? 1 : -1) * (b == 3 ? 1 : -1) * (c == 5 ? 1 : -1);
          obj += sign > 0 ? "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(c) + "\n"
                          : "f " + std::to_string(a) + " " + std::to_string(c) + " " + std::to_string(b) + "\n";
        }
    write_text(dir + "/o.obj", obj);
    const SourceMesh m = read_mesh(dir + "/o.obj");
    const PreparedMesh p = prepare_mesh(m, {});
    EXPECT_EQ(p.inside_out, mirrored);
    EXPECT_EQ(p.frame.reason.find("wound inward") != std::string::npos, mirrored) << p.frame.reason;
    ASSERT_EQ(p.fit_F.rows(), 8);
    const Eigen::RowVector3d c = p.fit_V.colwise().mean();
    for (Eigen::Index t = 0; t < 8; ++t) {
      const Eigen::Vector3d a = p.fit_V.row(p.fit_F(t, 0)).transpose(), b = p.fit_V.row(p.fit_F(t, 1)).transpose(),
                            d = p.fit_V.row(p.fit_F(t, 2)).transpose();
      EXPECT_GT((b - a).cross(d - a).dot((a + b + d) / 3 - c.transpose()), 0) << "triangle " << t << (mirrored ? " (mirrored)" : "");
    }
  }
}

TEST(ImportTest, PrepareWeldsSeamsForTheFitAndKeepsTheFileOrder) {
  // Two triangles of a square in metres, with the shared edge's vertices duplicated (a UV seam).
  const std::string dir = test::temp_dir("import_weld");
  write_text(dir + "/s.obj",
             "v 0 0 0\nv 0.2 0 0\nv 0.2 0.25 0\nv 0 0 0\nv 0.2 0.25 0\nv 0 0.25 0\nv 0.1 0.1 0.1\n"
             "f 1 2 3\nf 4 5 6\nf 1 2 7\n");
  const SourceMesh m = read_mesh(dir + "/s.obj");
  const PreparedMesh p = prepare_mesh(m, {});
  EXPECT_EQ(p.frame.units, "m");
  EXPECT_EQ(p.fit_V.rows(), 5);  // 7 source vertices, two seam duplicates welded
  EXPECT_EQ(p.source_fit[0], p.source_fit[3]);
  EXPECT_EQ(p.source_fit[2], p.source_fit[4]);
  EXPECT_EQ(p.fit_F.rows(), 3);
  for (int i = 0; i < 7; ++i) EXPECT_LT((p.V.row(i) - p.fit_V.row(p.source_fit[i])).norm(), 1e-9);
  EXPECT_LT((p.frame.to_source(p.V) - m.mesh.V).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace mien

#include <nlohmann/json.hpp>
#include "mien/anim/export.h"
#include "mien/character/rig.h"
#include "character_compare.h"
#include "mien/io/gltf.h"
#include "mien/facekit/facekit.h"
#include "mien/io/livelink.h"

namespace mien {
namespace {

std::vector<std::string> test_kit_names() {
  std::vector<std::string> out;
  const Eigen::MatrixXd dummy;
  for (std::string n : arkit_names()) {
    n[0] = static_cast<char>(std::tolower(n[0]));
    if (n == "tongueOut") continue;
    if (n == "browInnerUp" || n == "cheekPuff") {
      out.push_back(n + "_L"), out.push_back(n + "_R");
      continue;
    }
    if (n != "mouthLeft" && n != "mouthRight" && n != "jawLeft" && n != "jawRight") {
      if (n.ends_with("Left")) n = n.substr(0, n.size() - 4) + "_L";
      else if (n.ends_with("Right")) n = n.substr(0, n.size() - 5) + "_R";
    }
    out.push_back(n);
  }
  return out;
}

// A head-sized sphere in metres (8 × 11.5 × 10 cm) centred at `at`, as one part "skin" of
// triangles with no UVs: the head of the character files below.
Mesh sphere_head(const Eigen::RowVector3d& at = Eigen::RowVector3d::Zero()) {
  Mesh m;
  m.V = test::sphere_points(12, 16, 1.0);
  m.V.col(0) *= 0.08, m.V.col(1) *= 0.115, m.V.col(2) *= 0.1;  // metres
  m.V.rowwise() += at;
  for (int i = 0; i + 2 < m.V.rows(); i += 1) {
    const int a = i, b = (i + 1) % m.V.rows(), c = (i + 17) % m.V.rows();
    for (int v : {a, b, c}) m.corner_v.push_back(v), m.corner_uv.push_back(-1);
    m.face_start.push_back(static_cast<int>(m.corner_v.size()));
  }
  m.groups.push_back({"skin", 0});
  return m;
}

// A character file from another tool: a head-sized sphere in metres with 52 PascalCase ARKit
// shape keys and a UV seam, as a .glb. Rigged with its own shapes, written as a rig and read
// back, posing it reproduces its own shapes in its own file's order, units and frame.
TEST(CharacterFileTest, ArkitGlbRigsWithItsOwnShapesAndRoundTrips) {
  const std::string dir = test::temp_dir("character_glb");
  Mesh m = sphere_head();
  GltfMesh g = gltf_mesh_from_obj(m);
  std::vector<Eigen::MatrixXd> shapes;
  for (int a = 0; a < 52; ++a) {
    Eigen::MatrixXd D = 0.002 * test::gaussian(m.V.rows(), 3, 100 + a);
    shapes.push_back(D);
    g.target_names.push_back(arkit_names()[a]);  // PascalCase, as VRoid's perfect sync names them
    g.targets.push_back(gather_rows(D, g.source_vertex));
  }
  write_gltf(dir + "/head.glb", g);

  const auto kit = test_kit_names();
  const SourceMesh src = read_mesh(dir + "/head.glb");
  ASSERT_EQ(src.morphs.size(), 52u);
  const PreparedMesh prep = prepare_mesh(src, {});
  EXPECT_EQ(prep.frame.units, "file");  // glTF says metres
  EXPECT_NEAR(prep.frame.scale, 100, 1e-12);
  std::vector<std::string> names;
  for (const auto& t : src.morphs) names.push_back(t.name);
  const BlendshapeMatch match = match_blendshapes(names, kit);
  ASSERT_TRUE(match.is_arkit_rig());
  const Character c = character_from_blendshapes(src, prep, match, kit);
  write_character(dir + "/head.rig.glb", c, src.mesh);
  EXPECT_TRUE(is_character_file(dir + "/head.rig.glb"));
  EXPECT_EQ(read_gltf(dir + "/head.rig.glb").name, "head") << "Blender names the object after the node";
  EXPECT_FALSE(is_character_file(dir + "/head.glb"));
  const Character r = load_character(dir + "/head.rig.glb", kit);
  ASSERT_EQ(r.rig.num_vertices(), src.mesh.V.rows());
  // Each vertex of the rig is the file's vertex (order, units, frame).
  EXPECT_LT((r.to_source(r.rig.rest()) - src.mesh.V).cwiseAbs().maxCoeff(), 1e-6);
  // ARKit weights through the kit's expressions: the file's own shapes, summed, in file units.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(1, 52);
  std::mt19937 rng(5);
  for (int a = 0; a < 52; ++a) A(0, a) = std::uniform_real_distribution<double>(0, 1)(rng);
  A(0, 0) = 1;  // EyeBlinkLeft fully
  const Eigen::MatrixXd W = ict_from_arkit(A, kit);
  Eigen::MatrixXd expect = src.mesh.V;
  for (int a = 0; a < 52; ++a)
    if (arkit_names()[a] != "TongueOut") {
      // glTF vertices are split at seams: the file's order is the glb's; gather by source.
      Eigen::MatrixXd D = Eigen::MatrixXd::Zero(src.mesh.V.rows(), 3);
      for (size_t i = 0; i < g.source_vertex.size(); ++i) D.row(i) = shapes[a].row(g.source_vertex[i]);
      expect += A(0, a) * D;
    }
  for (const Character* ch : {&c, &r}) {
    Eigen::MatrixXd V = ch->rig.rest();
    ch->rig.expressions->add_to(V, W.row(0).transpose());
    // Within the int16 sum's bound (cm → the file's metres) plus float rounding.
    const double bound = ch->rig.expressions->sum_error_bound(W.row(0).transpose()) / prep.frame.scale + 1e-6;
    EXPECT_LT((ch->to_source(V) - expect).cwiseAbs().maxCoeff(), bound);
  }
  // Not a character: a mesh with no ARKit shapes is refused with its name and what to do.
  Mesh plain = m;
  write_gltf(dir + "/plain.glb", gltf_mesh_from_obj(plain));
  try {
    load_character(dir + "/plain.glb", kit);
    ADD_FAILURE() << "accepted a mesh with no shapes as a character";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("mien rig"), std::string::npos) << e.what();
  }
}

// A character exported animated (mien animate --face RIG, the studio's Export animation) lands where
// the user's file had the head, not at the rig's origin in the kit's frame: a head 1.6 m up and
// 0.3 m aside in a glTF with 52 shapes, rigged with the file's frame and with Z up given, exported
// with an animation, read back through the glTF importer (tinygltf, node transforms applied): every
// vertex is the input file's own, every target the file's own shape (turned with the node).
TEST(CharacterFileTest, AnimatedExportLandsWhereTheFileHadTheHead) {
  const std::string dir = test::temp_dir("character_placed");
  const Mesh m = sphere_head(Eigen::RowVector3d(0.3, 1.6, -0.2));
  GltfMesh g = gltf_mesh_from_obj(m);
  for (int a = 0; a < 52; ++a) {
    g.target_names.push_back(arkit_names()[a]);
    g.targets.push_back(gather_rows(0.002 * test::gaussian(m.V.rows(), 3, 300 + a), g.source_vertex));
  }
  write_gltf(dir + "/head.glb", g);
  const auto kit = test_kit_names();
  const SourceMesh src = read_mesh(dir + "/head.glb");
  std::vector<std::string> names;
  for (const auto& t : src.morphs) names.push_back(t.name);
  const BlendshapeMatch match = match_blendshapes(names, kit);
  ASSERT_TRUE(match.is_arkit_rig());
  const int jaw = static_cast<int>(std::find(names.begin(), names.end(), "JawOpen") - names.begin());
  ASSERT_LT(jaw, 52);
  FrameOptions z_up;
  z_up.up = "z";  // a frame the kit's is a quarter turn from
  for (const FrameOptions& opt : {FrameOptions{}, z_up}) {
    SCOPED_TRACE("up " + opt.up);
    const PreparedMesh prep = prepare_mesh(src, opt);
    const Character c = character_from_blendshapes(src, prep, match, kit);
    write_character(dir + "/head.rig.glb", c, src.mesh);
    GltfMesh e = read_gltf(dir + "/head.rig.glb");
    const std::vector<int> source_of = e.source_vertex;
    ASSERT_TRUE(place_in_source_frame(e, "placed.glb"));
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(2, 52);
    W(1, arkit_index("jawOpen")) = 1;
    set_arkit_weights(e, Eigen::Vector2d(0, 1), W);
    write_gltf(dir + "/anim.glb", e, kFaceGltfOptions);
    // mien's own reader still reads the rig from it (the mesh is the rig's; only the node moved).
    const Character back = character_from_gltf(read_gltf(dir + "/anim.glb"), kit, dir + "/anim.glb");
    EXPECT_LT((back.rig.rest() - c.rig.rest()).cwiseAbs().maxCoeff(), 1e-4);
    const SourceMesh shown = read_mesh(dir + "/anim.glb");  // as a consumer places it
    ASSERT_EQ(shown.mesh.V.rows(), static_cast<Eigen::Index>(source_of.size()));
    Eigen::MatrixXd want = gather_rows(src.mesh.V, source_of);
    EXPECT_LT((shown.mesh.V - want).cwiseAbs().maxCoeff(), 1e-6) << "metres: where the file has the head";
    EXPECT_LT((shown.mesh.V.colwise().maxCoeff() - src.mesh.V.colwise().maxCoeff()).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((shown.mesh.V.colwise().minCoeff() - src.mesh.V.colwise().minCoeff()).cwiseAbs().maxCoeff(), 1e-6);
    const auto t = std::find_if(shown.morphs.begin(), shown.morphs.end(), [](const MorphTarget& x) { return x.name == "jawOpen"; });
    ASSERT_NE(t, shown.morphs.end());
    EXPECT_LT((t->delta - gather_rows(src.morphs[jaw].delta, source_of)).cwiseAbs().maxCoeff(), 1e-6)
        << "the target moves the head as the file's own shape does, in the file's frame";
  }
  // A .glb that is not a character of mien's is in its own frame already: left as it is.
  GltfMesh plain = read_gltf(dir + "/head.glb");
  EXPECT_FALSE(place_in_source_frame(plain, "plain.glb"));
  EXPECT_TRUE(plain.node_rotation.isIdentity(0) && plain.node_translation.isZero(0));
  // A character whose frame is malformed is refused, naming the file, not left at the origin.
  GltfMesh bad = read_gltf(dir + "/head.rig.glb");
  nlohmann::json x = nlohmann::json::parse(bad.extras_json);
  x["mien"]["frame"]["R"] = std::vector<double>(8, 0.0);
  bad.extras_json = x.dump();
  try {
    place_in_source_frame(bad, "broken.rig.glb");
    ADD_FAILURE() << "a frame with 8 numbers in R was taken";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("broken.rig.glb: a bad frame"), std::string::npos) << e.what();
  }
  x["mien"]["frame"].erase("t");
  bad.extras_json = x.dump();
  EXPECT_THROW(place_in_source_frame(bad, "broken.rig.glb"), InvalidInput);
}

// A flat-shaded export (Blender's of an OBJ without `s` lines) splits every corner into a vertex
// of its own, and a rig kept all of them: the ICT head's 26,719 vertices 104,988, the rig 3.9× the
// size. The rig writes each once (the same position, UV and shapes) and reads back every copy, in
// the file's order.
TEST(CharacterFileTest, AFlatShadedFilesSplitCornersAreWrittenOnce) {
  const std::string dir = test::temp_dir("character_flat");
  const Eigen::MatrixXd P = test::sphere_points(12, 16, 1.0);
  Mesh m;  // every triangle's corners its own vertices, as the exporter writes them
  std::vector<int> of;  // the sphere point of each vertex
  for (int i = 0; i + 17 < P.rows(); ++i) {
    for (int v : {i, i + 1, i + 17}) {
      of.push_back(v);
      m.corner_v.push_back(static_cast<int>(of.size()) - 1), m.corner_uv.push_back(static_cast<int>(of.size()) - 1);
    }
    m.face_start.push_back(static_cast<int>(m.corner_v.size()));
  }
  m.V.resize(static_cast<Eigen::Index>(of.size()), 3);
  m.UV.resize(m.V.rows(), 2);
  for (size_t i = 0; i < of.size(); ++i) {
    m.V.row(i) = P.row(of[i]).cwiseProduct(Eigen::RowVector3d(0.08, 0.115, 0.1));  // metres
    m.UV.row(i) << of[i] % 7 / 7.0, of[i] / 7 / 40.0;  // per point: the copies' UVs are equal
  }
  m.groups.push_back({"skin", 0});
  GltfMesh g = gltf_mesh_from_obj(m);
  ASSERT_EQ(g.V.rows(), m.V.rows());
  for (int a = 0; a < 52; ++a) {
    const Eigen::MatrixXd D = 0.002 * test::gaussian(P.rows(), 3, 200 + a);
    g.target_names.push_back(arkit_names()[a]);
    g.targets.push_back(gather_rows(D, of));  // a copy moves as its point
  }
  write_gltf(dir + "/flat.glb", g);
  const auto kit = test_kit_names();
  const SourceMesh src = read_mesh(dir + "/flat.glb");
  std::vector<std::string> names;
  for (const auto& t : src.morphs) names.push_back(t.name);
  const BlendshapeMatch match = match_blendshapes(names, kit);
  ASSERT_TRUE(match.is_arkit_rig());
  const Character c = character_from_blendshapes(src, prepare_mesh(src, {}), match, kit);
  write_character(dir + "/flat.rig.glb", c, src.mesh);
  std::set<int> points(of.begin(), of.end());
  EXPECT_EQ(read_gltf(dir + "/flat.rig.glb").V.rows(), static_cast<Eigen::Index>(points.size()))
      << "one glTF vertex per point, not per corner";
  EXPECT_LT(std::filesystem::file_size(dir + "/flat.rig.glb"), std::filesystem::file_size(dir + "/flat.glb") / 2)
      << "the file's 52 shapes at a third of the vertices";
  const Character r = load_character(dir + "/flat.rig.glb", kit);
  ASSERT_EQ(r.rig.num_vertices(), src.mesh.V.rows());
  EXPECT_LT((r.to_source(r.rig.rest()) - src.mesh.V).cwiseAbs().maxCoeff(), 1e-6) << "every copy, in the file's order";
  EXPECT_EQ(r.rig.mesh.num_faces(), src.mesh.num_faces());
  Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(kit.size()));
  for (Eigen::Index e = 0; e < w.size(); ++e) w(e) = 0.02 * static_cast<double>(e % 40);
  Eigen::MatrixXd A = c.rig.rest(), B = r.rig.rest();
  c.rig.expressions->add_to(A, w);
  r.rig.expressions->add_to(B, w);
  const double bound = c.rig.expressions->sum_error_bound(w) + r.rig.expressions->sum_error_bound(w) + 1e-4;
  EXPECT_LT((A - B).cwiseAbs().maxCoeff(), bound) << "every copy posed as its point";

  // A pair is (a copy, a vertex with a glTF vertex of its own): a copy of a copy, a copy that has
  // a glTF vertex, or one listed twice is refused, naming the file.
  const GltfMesh rig = read_gltf(dir + "/flat.rig.glb");
  ASSERT_GE(rig.source_same.size(), 4u);
  // The error reading `bad` as a file gives, or "" when it is read.
  auto refusal = [&](const GltfMesh& bad) {
    write_gltf(dir + "/bad.rig.glb", bad);
    try {
      load_character(dir + "/bad.rig.glb", kit);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  auto refused = [&](const std::vector<int>& pairs) {
    GltfMesh bad = rig;
    bad.source_same = pairs;
    return refusal(bad).find("bad.rig.glb") != std::string::npos;
  };
  std::vector<int> chained = rig.source_same;
  chained[3] = chained[0];  // the second copy of the first
  EXPECT_TRUE(refused(chained)) << "a copy of a copy";
  std::vector<int> twice = rig.source_same;
  twice[2] = twice[0];
  EXPECT_TRUE(refused(twice)) << "a copy listed twice";
  std::vector<int> own = rig.source_same;
  own[0] = own[1];
  EXPECT_TRUE(refused(own)) << "a vertex with its own glTF vertex";
  EXPECT_FALSE(refused(rig.source_same)) << "the file as written";

  // Its version says copies may be listed; a newer version is refused as a newer mien's.
  const auto extras = nlohmann::json::parse(rig.extras_json);
  EXPECT_EQ(extras["mien"]["version"], kCharacterFileVersion);
  GltfMesh newer = rig;
  auto e = extras;
  e["mien"]["version"] = kCharacterFileVersion + 1;
  newer.extras_json = e.dump();
  const std::string why = refusal(newer);
  EXPECT_NE(why.find("bad.rig.glb: written by a newer mien"), std::string::npos) << "read, or refused otherwise: " << why;
}

// Vertices at one position with other shapes (a lip's upper and lower vertex meeting at a corner)
// are their own; each copy is the lowest vertex equal to it, not only the first at its position.
TEST(CharacterFileTest, SameVerticesAreTheLowestWithTheSamePositionAndShapes) {
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0;
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(5, 3);
  D.row(0) << 1, 0, 0;  // the upper lip's vertex; 1, 2 and 4 the lower lip's
  EXPECT_EQ(same_vertices(V, {D}), (std::vector<int>{0, 1, 1, 3, 1})) << "a copy of 1 is 1, though 0 is first there";
  D.row(4) << 0, 0, 1;
  EXPECT_EQ(same_vertices(V, {D}), (std::vector<int>{0, 1, 1, 3, 4})) << "other shapes: its own";
  EXPECT_EQ(same_vertices(V, {}), (std::vector<int>{0, 0, 0, 3, 0})) << "no shapes: by position alone";
}

// write_character's `as_read` is what read_character makes of the file written, bit for bit, on a
// fitted-like head: quads and triangles, UVs, flat-shaded split corners, values that are not
// float32, a one-sided ARKit shape whose kit halves differ, markers, portrait points, anchors,
// landmarks. The studio poses a fresh fit as this (not the fit itself), so it is drawn as it opens
// from the cache; the fit itself is not what the cache gives back.
TEST(CharacterFileTest, WrittenAsReadIsWhatReadingTheFileGives) {
  const std::string dir = test::temp_dir("character_as_read");
  const auto kit = test_kit_names();
  const Eigen::MatrixXd P = test::sphere_points(10, 12, 1.0);
  Mesh m;  // quads and triangles in turn, every face's corners copies of their own (flat shaded)
  std::vector<int> of;
  for (int i = 0; i + 13 < P.rows(); ++i) {
    std::vector<int> corners = {i, i + 1, i + 13};
    if (i % 2) corners.push_back(i + 12);
    for (int v : corners) {
      of.push_back(v);
      m.corner_v.push_back(static_cast<int>(of.size()) - 1), m.corner_uv.push_back(static_cast<int>(of.size()) - 1);
    }
    m.face_start.push_back(static_cast<int>(m.corner_v.size()));
    if (i == 60) m.groups.push_back({"lips", m.num_faces()});
  }
  m.groups.insert(m.groups.begin(), {"skin", 0});
  m.V.resize(static_cast<Eigen::Index>(of.size()), 3);
  m.UV.resize(m.V.rows(), 2);
  for (size_t i = 0; i < of.size(); ++i) {
    m.V.row(i) = P.row(of[i]).cwiseProduct(Eigen::RowVector3d(0.08, 0.115, 0.1)) / 3;  // metres, not float32
    m.UV.row(i) << of[i] % 7 / 7.0, of[i] / 7 / 30.0;
  }
  Character c;
  c.source_path = dir + "/head.obj";
  c.method = "fit";
  c.rig.name = "head";
  c.frame.scale = 100;
  c.frame.t = Eigen::RowVector3d(0.1, -2.4, 1.9);
  c.frame.units = "m";
  c.frame.reason = "units m (given)";
  c.rig.mesh = m;
  c.rig.mesh.V = c.frame.to_kit(m.V);
  std::vector<Eigen::MatrixXd> deltas;
  for (size_t e = 0; e < kit.size(); ++e) deltas.push_back(gather_rows(0.3 * test::gaussian(P.rows(), 3, 300 + e), of));
  c.rig.expressions = std::make_shared<const ExpressionDeltas>(kit, deltas, 0.0);
  for (int k = 0; k < 90; ++k) c.rig.markers.push_back({{k, k + 1, k + 2}, {0.2, 0.3, 0.5}});
  for (int k = 0; k < 71; ++k) c.rig.portrait.push_back(MeshPoint::at_vertex(2 * k));
  c.rig.anchors = {3, 5, 8};
  c.landmarks = test::gaussian(68, 3, 9);
  c.landmark_source = "automatic";
  Character as_read;
  write_character(dir + "/head.rig.glb", c, m, &as_read);
  const Character back = read_character(dir + "/head.rig.glb", kit);
  EXPECT_EQ(test::character_difference(as_read, back), "");
  // … and not the character given (the old fresh path posed this, the cache gave back `back`):
  EXPECT_NE(test::character_difference(c, back), "");
  const auto half = [&](const Character& ch, const char* n) {
    const auto& names = ch.rig.expressions->names();
    return ch.rig.expressions->delta(static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin()));
  };
  EXPECT_NE(half(c, "browInnerUp_L"), half(c, "browInnerUp_R"));
  EXPECT_EQ(half(back, "browInnerUp_L"), half(back, "browInnerUp_R")) << "one ARKit shape: its halves share it";
  EXPECT_GT(back.rig.mesh.num_faces(), c.rig.mesh.num_faces()) << "read back as triangles (the quads fanned)";
  // The packed basis the reader builds is what ExpressionDeltas makes of the same shapes dense.
  std::vector<Eigen::MatrixXd> dense;
  for (int e = 0; e < back.rig.expressions->num_expressions(); ++e) dense.push_back(back.rig.expressions->delta(e));
  const ExpressionDeltas reference(kit, dense, 0.0);
  EXPECT_EQ(back.rig.expressions->active(), reference.active());
  EXPECT_EQ(back.rig.expressions->basis(), reference.basis());
  // A damaged character is refused before anything is written, as without `as_read`.
  Character bad = c;
  bad.rig.mesh.V(0, 0) = std::nan("");
  EXPECT_THROW(write_character(dir + "/bad.rig.glb", bad, m, &as_read), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir + "/bad.rig.glb"));
}

TEST(CharacterFileTest, MeshIsNamedAfterTheSourceFile) {
  EXPECT_EQ(character_mesh_name("/data/people/ada.obj.gz"), "ada");
  EXPECT_EQ(character_mesh_name("C:\\heads\\Ada Lovelace (v2).rig.glb"), "Ada_Lovelace_v2");
  EXPECT_EQ(character_mesh_name("ict_person-03.fbx"), "ict_person-03");
  EXPECT_EQ(character_mesh_name(std::string(100, 'a') + ".ply").size(), 63u);
  for (const char* none : {"", "/tmp/", "()..glb", "/tmp/ ~.obj"}) EXPECT_EQ(character_mesh_name(none), "character") << none;
}

}  // namespace
}  // namespace mien

namespace mien {
namespace {

// The frames of the meshes people have, as the repo's data holds them.
TEST(RealMeshesTest, UnitsUpAndHeadOfTheShippedCharacters) {
  MIEN_REQUIRE_DATA();
  struct Case {
    std::string path, units;
    bool body;
  };
  const std::vector<Case> cases = {
      {test::data_dir() + "/makehuman/makehuman_base_body.obj.gz", "dm", true},
      {test::data_dir() + "/test-characters/ict_person_remeshed.obj.gz", "m", false},
      {test::data_dir() + "/mediapipe-face-geometry/canonical_face_model.obj", "cm", false},
      {test::data_dir() + "/ICT-FaceKit/FaceXModel/generic_neutral_mesh.obj.gz", "cm", false},
  };
  for (const Case& c : cases) {
    if (!std::filesystem::exists(c.path)) continue;
    const SourceMesh m = read_mesh(c.path);
    const PreparedMesh p = prepare_mesh(m, {});
    EXPECT_EQ(p.frame.units, c.units) << c.path << ": " << p.frame.reason;
    EXPECT_EQ(p.frame.full_body, c.body) << c.path << ": " << p.frame.reason;
    const Eigen::RowVector3d ext = p.fit_V.colwise().maxCoeff() - p.fit_V.colwise().minCoeff();
    // A head in cm: 12–40 cm tall and wide (MediaPipe is a face mask, the kit has a neck).
    EXPECT_GT(ext(1), 12) << c.path;
    EXPECT_LT(ext(1), 45) << c.path;
    EXPECT_GT(ext(0), 10) << c.path;
    EXPECT_LT(ext(0), 40) << c.path;
    std::cout << c.path << ": " << p.frame.reason << "; head " << ext << " cm, " << p.fit_V.rows() << " fit vertices\n";
  }
}

}  // namespace
}  // namespace mien
