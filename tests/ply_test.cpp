// mien's PLY reader (src/mien/import/ply.h): the same mesh as assimp's reader on good files in
// every encoding, the exact values written, and bad files (among them the one that made
// assimp 5.2 spin for ever) refused with one line in bounded time.
#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <bit>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/import/import.h"
#include "mien/import/ply.h"

namespace mien {
namespace {

void write_bytes(const std::string& path, const std::string& s) { std::ofstream(path, std::ios::binary) << s; }

// A small mesh with triangles, quads and a pentagon, every vertex used, all positions distinct.
struct TestMesh {
  Eigen::MatrixXd V, UV;
  std::vector<std::vector<int>> faces;
};

TestMesh test_mesh() {
  TestMesh t;
  const int n = 6;  // an n×n grid, wavy in z
  t.V.resize(n * n, 3);
  t.UV.resize(n * n, 2);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      t.V.row(i * n + j) << j * 1.25 - 3, i * 0.75 + 0.1, std::sin(i + 2.0 * j) * 0.5;
      t.UV.row(i * n + j) << j / (n - 1.0), i / (n - 1.0);
    }
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      const int a = i * n + j, b = a + 1, c = a + n + 1, d = a + n;
      if ((i + j) % 3 == 0) {
        t.faces.push_back({a, b, c});
        t.faces.push_back({a, c, d});
      } else {
        t.faces.push_back({a, b, c, d});
      }
    }
  t.faces.push_back({0, 1, 2, n + 2, n});  // a pentagon over the first cells (a duplicate surface is fine)
  t.faces.push_back({3, 4});               // an edge: skipped by both readers
  return t;
}

enum class Enc { Ascii, Little, Big };

template <class T>
void put(std::string& s, T v, Enc e) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if ((e == Enc::Big) != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  s.append(reinterpret_cast<const char*>(b), sizeof(T));
}

// Writes `t` as PLY: positions (float or double), normals, UVs and a colour per vertex, faces
// with the given list types, and an extra element (edges) after the faces.
std::string ply_text(const TestMesh& t, Enc e, bool doubles, const std::string& count_type, const std::string& index_type) {
  std::string h = "ply\nformat ";
  h += e == Enc::Ascii ? "ascii" : e == Enc::Little ? "binary_little_endian" : "binary_big_endian";
  h += " 1.0\ncomment written by mien's ply_test\nelement vertex " + std::to_string(t.V.rows()) + "\n";
  const std::string ft = doubles ? "double" : "float";
  h += "property " + ft + " x\nproperty " + ft + " y\nproperty " + ft + " z\n";
  h += "property float nx\nproperty float ny\nproperty float nz\nproperty float s\nproperty float t\n";
  h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  h += "element face " + std::to_string(t.faces.size()) + "\nproperty list " + count_type + " " + index_type + " vertex_indices\n";
  h += "property int flags\n";
  h += "element edge 2\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  std::string b;
  auto num = [&](auto v, auto as) {
    const auto w = static_cast<decltype(as)>(v);
    if (e == Enc::Ascii) {
      char buf[64];
      if constexpr (std::is_floating_point_v<decltype(as)>) std::snprintf(buf, sizeof buf, "%.17g ", static_cast<double>(w));
      else std::snprintf(buf, sizeof buf, "%lld ", static_cast<long long>(w));
      b += buf;
    } else {
      put(b, w, e);
    }
  };
  auto list_value = [&](const std::string& type, long v) {
    if (type == "uchar") num(v, uint8_t{});
    else if (type == "char") num(v, int8_t{});
    else if (type == "ushort") num(v, uint16_t{});
    else if (type == "short") num(v, int16_t{});
    else if (type == "uint") num(v, uint32_t{});
    else num(v, int32_t{});
  };
  for (Eigen::Index i = 0; i < t.V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) doubles ? num(t.V(i, k), double{}) : num(t.V(i, k), float{});
    num(0.0, float{}), num(0.0, float{}), num(1.0, float{});
    num(t.UV(i, 0), float{}), num(t.UV(i, 1), float{});
    num(200, uint8_t{}), num(100, uint8_t{}), num(50, uint8_t{});
    if (e == Enc::Ascii) b += "\n";
  }
  for (size_t f = 0; f < t.faces.size(); ++f) {
    list_value(count_type, static_cast<long>(t.faces[f].size()));
    for (int v : t.faces[f]) list_value(index_type, v);
    num(static_cast<int>(f), int32_t{});
    if (e == Enc::Ascii) b += "\n";
  }
  for (int k = 0; k < 2; ++k) {
    num(k, int32_t{}), num(k + 1, int32_t{});
    if (e == Enc::Ascii) b += "\n";
  }
  return h + b;
}

// assimp's reading: every face (of 3 or more corners) as its corner positions.
std::vector<std::vector<Eigen::RowVector3d>> assimp_faces(const std::string& path) {
  Assimp::Importer imp;
  const aiScene* sc = imp.ReadFile(path, 0);
  EXPECT_TRUE(sc) << imp.GetErrorString();
  std::vector<std::vector<Eigen::RowVector3d>> out;
  if (!sc) return out;
  for (unsigned m = 0; m < sc->mNumMeshes; ++m) {
    const aiMesh* am = sc->mMeshes[m];
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      if (am->mFaces[f].mNumIndices < 3) continue;
      std::vector<Eigen::RowVector3d> c;
      for (unsigned j = 0; j < am->mFaces[f].mNumIndices; ++j) {
        const aiVector3D& p = am->mVertices[am->mFaces[f].mIndices[j]];
        c.emplace_back(p.x, p.y, p.z);
      }
      out.push_back(c);
    }
  }
  return out;
}

TEST(PlyTest, SameMeshAsAssimpAndAsWrittenInEveryEncoding) {
  const TestMesh t = test_mesh();
  const std::string dir = test::temp_dir("ply_vs_assimp");
  struct Case {
    Enc e;
    bool doubles;
    const char *count, *index;
  };
  const Case cases[] = {{Enc::Ascii, false, "uchar", "int"},  {Enc::Ascii, true, "int", "uint"},
                        {Enc::Little, false, "uchar", "int"}, {Enc::Little, true, "ushort", "uint"},
                        {Enc::Big, false, "uchar", "int"},    {Enc::Big, false, "char", "short"},
                        {Enc::Little, false, "uint", "ushort"}, {Enc::Big, true, "int", "uchar"}};
  int n = 0;
  for (const Case& c : cases) {
    const std::string path = dir + "/m" + std::to_string(n++) + ".ply";
    SCOPED_TRACE(path + " " + c.count + "/" + c.index + (c.doubles ? " double" : " float"));
    write_bytes(path, ply_text(t, c.e, c.doubles, c.count, c.index));
    const SourceMesh s = read_mesh(path);
    EXPECT_EQ(s.format, "ply");
    // As written: every vertex (float positions round to float), UV per vertex, the polygons
    // in order with their corners, the edge skipped.
    ASSERT_EQ(s.mesh.V.rows(), t.V.rows());
    const Eigen::MatrixXd expect_v = c.doubles ? t.V : Eigen::MatrixXd(t.V.cast<float>().cast<double>());
    EXPECT_EQ((s.mesh.V - expect_v).cwiseAbs().maxCoeff(), 0.0);
    ASSERT_EQ(s.mesh.UV.rows(), t.UV.rows());
    EXPECT_EQ((s.mesh.UV - t.UV.cast<float>().cast<double>()).cwiseAbs().maxCoeff(), 0.0);
    ASSERT_EQ(s.mesh.num_faces(), static_cast<int>(t.faces.size()) - 1);
    for (int f = 0; f < s.mesh.num_faces(); ++f) {
      const std::vector<int> got(s.mesh.corner_v.begin() + s.mesh.face_start[f], s.mesh.corner_v.begin() + s.mesh.face_start[f + 1]);
      EXPECT_EQ(got, t.faces[f]) << "face " << f;
      for (int k = s.mesh.face_start[f]; k < s.mesh.face_start[f + 1]; ++k) EXPECT_EQ(s.mesh.corner_uv[k], s.mesh.corner_v[k]);
    }
    ASSERT_EQ(s.parts.size(), 1u);
    EXPECT_EQ(s.parts[0].num_faces, s.mesh.num_faces());
    // And as assimp reads the same file: the same faces over the same positions.
    const auto a = assimp_faces(path);
    ASSERT_EQ(a.size(), static_cast<size_t>(s.mesh.num_faces()));
    for (int f = 0; f < s.mesh.num_faces(); ++f) {
      ASSERT_EQ(a[f].size(), static_cast<size_t>(s.mesh.face_start[f + 1] - s.mesh.face_start[f])) << "face " << f;
      for (size_t k = 0; k < a[f].size(); ++k)  // assimp holds positions as float
        EXPECT_LT((a[f][k] - s.mesh.V.row(s.mesh.corner_v[s.mesh.face_start[f] + k])).norm(), 1e-6) << "face " << f;
    }
  }
}

TEST(PlyTest, CrlfHeaderPlusSignsAndNoUvs) {
  const std::string text =
      "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
      "element face 1\r\nproperty list uchar uint vertex_index\r\nend_header\r\n"
      "0 0 0\r\n+1 0 0\r\n1 1e0 0\r\n0 1 -0\r\n4 0 1 2 3\r\n";
  const Mesh m = parse_ply(text, "q.ply", 100);
  ASSERT_EQ(m.V.rows(), 4);
  EXPECT_EQ(m.V(1, 0), 1.0);
  EXPECT_EQ(m.V(2, 1), 1.0);
  EXPECT_EQ(m.UV.rows(), 0);
  ASSERT_EQ(m.num_faces(), 1);
  EXPECT_EQ(m.corner_v, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(m.corner_uv, (std::vector<int>(4, -1)));
  EXPECT_EQ(m.triangles().rows(), 2);
}

// A bad PLY must give one line naming the file and saying what is wrong.
void expect_bad(const std::string& text, const std::string& what, long max_vertices = 1000) {
  try {
    parse_ply(text, "bad.ply", max_vertices);
    ADD_FAILURE() << "accepted: " << what;
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("bad.ply: ", 0), 0u) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

TEST(PlyTest, BadFilesAreRefusedBeforeAllocating) {
  const std::string vert3 = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string faces1 = "element face 1\nproperty list uchar int vertex_indices\n";
  const std::string asc = "ply\nformat ascii 1.0\n";
  const std::string le = "ply\nformat binary_little_endian 1.0\n";
  expect_bad("", "not a PLY file");
  expect_bad("solid x\n", "not a PLY file");
  expect_bad(asc + vert3, "no end_header");
  expect_bad(asc + vert3 + "0 0 0\n", "header line 7: unknown header line '0 0 0'");
  expect_bad("ply\n" + vert3 + "end_header\n0 0 0 1 0 0 0 1 0\n", "no format line");
  expect_bad("ply\nformat ascii 2.0\n" + vert3 + "end_header\n", "unknown PLY version");
  expect_bad("ply\nformat binary_middle_endian 1.0\n", "unknown format");
  expect_bad(asc + "element vertex -3\n", "is not a number");
  expect_bad(asc + "property float x\n", "before any element");
  expect_bad(asc + "element vertex 3\nproperty float x\nproperty float x\n", "declared twice");
  expect_bad(asc + "element vertex 3\nproperty quad x\n", "malformed property");
  expect_bad(asc + "element vertex 3\nproperty list float int x\n", "malformed property");
  expect_bad(asc + "p.299530 7.515030\n", "unknown header line");
  expect_bad(asc + "element vertex 3\nproperty float x\nproperty float y\nend_header\n0 0\n1 1\n2 2\n", "no x, y and z");
  expect_bad(asc + "element face 0\nproperty list uchar int vertex_indices\nend_header\n", "no vertex element");
  // Declared counts past the bytes present, or past the caps, before anything is allocated.
  expect_bad(asc + "element vertex 18446744073709551615\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
             "more than the file's 6 bytes of data can hold");
  expect_bad(le + "element vertex 1000000\nproperty double x\nproperty double y\nproperty double z\nend_header\n" + std::string(100, '\0'),
             "declares 1000000 entries");
  expect_bad(asc + "element junk 18446744073709551615\nend_header\n", "has no properties");
  expect_bad(asc + "element vertex 2000\nproperty uchar x\nproperty uchar y\nproperty uchar z\nend_header\n" + std::string(6000, '1'),
             "more than 1000 vertices (2000;");
  // Values: truncated, out of range, not numbers.
  expect_bad(asc + vert3 + faces1 + "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "the data ends");
  expect_bad(asc + vert3 + faces1 + "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "face 0: vertex index 3 out of range");
  expect_bad(asc + vert3 + faces1 + "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", "vertex index -1 out of range");
  expect_bad(asc + vert3 + faces1 + "end_header\n0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n", "does not fit its type");
  expect_bad(asc + vert3 + faces1 + "end_header\n0 0 0\n1 0 x\n0 1 0\n3 0 1 2\n", "'x' is not a number");
  expect_bad(asc + vert3 + faces1 + "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2.5\n", "'2.5' is not a number");
  expect_bad(asc + vert3 + "element face 1\nproperty list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n",
             "negative length");
  expect_bad(asc + vert3 + "element face 1\nproperty int flags\nend_header\n0 0 0\n1 0 0\n0 1 0\n3\n", "no vertex_indices list");
  {  // A binary list whose length says 4 billion corners, in a 40-byte file: refused, not read.
    std::string b = le + "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                         "element face 1\nproperty list uint uint vertex_indices\nend_header\n";
    b += std::string(36, '\0');
    b += std::string("\xff\xff\xff\xff", 4);
    expect_bad(b, "declares 4294967295 corners");
  }
  // Binary vertices cut in the middle of a float: too short for the declared count.
  expect_bad(le + vert3 + "end_header\n" + std::string(35, '\0'), "declares 3 entries, more than the file's 35 bytes");
  {  // A face cut in the middle of its list.
    std::string b = le + vert3 + faces1 + "end_header\n" + std::string(36, '\0') + "\x03" + std::string(8, '\0');
    expect_bad(b, "the data ends");
  }
  // Corner cap: 16 per allowed vertex (3 vertices allowed: 48 corners).
  std::string many = asc + vert3 + "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n60";
  for (int i = 0; i < 60; ++i) {  // not " " + std::string: GCC 12's false -Wrestrict
    many += ' ';
    many += std::to_string(i % 3);
  }
  expect_bad(many + "\n", "more than 48 polygon corners", 3);
}

// Runs read_mesh on `path` in a child process and returns how it ended within `seconds`:
// "mesh", "error: …", or "hang" (the child is killed). A crash is reported by its signal.
std::string read_in_bounded_time(const std::string& path, int seconds) {
  int fd[2];
  if (pipe(fd) != 0) return "pipe failed";
  const pid_t child = fork();
  if (child == 0) {
    close(fd[0]);
    std::string r;
    try {
      read_mesh(path);
      r = "mesh";
    } catch (const InvalidInput& e) {
      r = std::string("error: ") + e.what();
    } catch (const IoError& e) {
      r = std::string("error: ") + e.what();
    }
    (void)!write(fd[1], r.data(), r.size());
    _exit(0);
  }
  close(fd[1]);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  int status = 0;
  while (waitpid(child, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(child, SIGKILL);
      waitpid(child, &status, 0);
      close(fd[0]);
      return "hang";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::string r;
  char buf[512];
  for (ssize_t n; (n = read(fd[0], buf, sizeof buf)) > 0;) r.append(buf, n);
  close(fd[0]);
  if (WIFSIGNALED(status)) return "signal " + std::to_string(WTERMSIG(status));
  return r;
}

// Every reproducer in tests/data/bad/import (a 1,903-byte PLY found by fuzz_import on which
// Debian's assimp 5.2 spun for ever; a GLB whose accessor names a buffer view past the end,
// which threw std::out_of_range) gives a mesh or an error within 30 s: no hang, no crash.
TEST(PlyTest, ReproducersEndInBoundedTime) {
  const std::string dir = std::string(MIEN_SOURCE_DIR) + "/tests/data/bad/import";
  int n = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    ++n;
    const std::string r = read_in_bounded_time(f.path().string(), 30);
    SCOPED_TRACE(f.path().string());
    EXPECT_TRUE(r == "mesh" || r.rfind("error: " + f.path().string() + ": ", 0) == 0) << r;
    EXPECT_EQ(r.find('\n'), std::string::npos) << r;
  }
  EXPECT_GE(n, 1);
  // The one assimp hung on: its header breaks off inside a property line.
  const std::string r = read_in_bounded_time(dir + "/assimp-ply-1903-bytes.ply", 30);
  EXPECT_NE(r.find("unknown header line"), std::string::npos) << r;
}

}  // namespace
}  // namespace mien
