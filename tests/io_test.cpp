#include <algorithm>
#include <filesystem>
#include <fstream>

#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"
#include "mien/io/obj.h"
#include "mien/io/portrait_csv.h"

using namespace mien;

namespace {
const char* kQuadObj =
    "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "usemtl A\nf 1/1 2/2 3/3 4/4\nusemtl B\nf 2/2 5/1 3/3\n";

std::string livelink_text(int rows, bool dropout) {
  std::string s = "Timecode,BlendShapeCount";
  for (const auto& n : arkit_names()) s += "," + n;
  s += ",HeadYaw\n";
  for (int r = 0; r < rows; ++r) {
    s += "00:00:00:0";  // appended piece by piece: "literal" + std::string is GCC 12's false -Wrestrict
    s += std::to_string(r);
    s += ".000,61";
    for (size_t k = 0; k < arkit_names().size(); ++k) {
      s += ',';
      s += std::to_string(0.01 * (k % 50) + (k == 3 ? 0.5 : 0));
    }
    s += ",0\n";
    if (dropout && r == 0) s += "00:00:00:09.000,0\n";
  }
  return s;
}
}  // namespace

TEST(ObjTest, ParsesQuadsTrianglesUvsAndGroups) {
  const Mesh m = parse_obj(kQuadObj, "quad.obj");
  EXPECT_EQ(m.V.rows(), 5);
  EXPECT_EQ(m.UV.rows(), 4);
  EXPECT_EQ(m.num_faces(), 2);
  ASSERT_EQ(m.groups.size(), 2u);
  EXPECT_EQ(m.groups[1].material, "B");
  EXPECT_EQ(m.groups[1].first_face, 1);
  EXPECT_EQ(m.mtllib, "m.mtl");
  const Eigen::MatrixXi T = m.triangles();
  EXPECT_EQ(T.rows(), 3);  // quad fans into 2, plus 1
  EXPECT_EQ(T(1, 0), 0);
  EXPECT_EQ(T(1, 2), 3);
}

TEST(ObjTest, WriteThenReadRoundTrips) {
  const std::string dir = test::temp_dir("obj");
  const Mesh m = parse_obj(kQuadObj, "quad.obj");
  Eigen::MatrixXd V = m.V;
  V(4, 2) = 0.25;
  write_obj(dir + "/a.obj", m, V);
  const Mesh r = read_obj(dir + "/a.obj");
  EXPECT_TRUE(r.V.isApprox(V, 1e-6));
  EXPECT_EQ(r.corner_v, m.corner_v);
  EXPECT_EQ(r.corner_uv, m.corner_uv);
  EXPECT_EQ(r.groups.size(), 2u);
}

// A character from a glTF or FBX has material groups but no .mtl (Blender's "Default OBJ"): the
// OBJ names a .mtl written beside it that defines every material a usemtl names.
TEST(ObjTest, GroupsWithNoMtlGetOneWrittenBeside) {
  const std::string dir = test::temp_dir("obj_mtl");
  Mesh m = parse_obj(kQuadObj, "quad.obj");
  m.mtllib.clear();
  m.groups[0].material = "Default OBJ";
  m.groups.push_back({"Default OBJ", 1});  // the same material again: defined once
  EXPECT_EQ(write_obj(dir + "/head.obj", m), dir + "/head.mtl") << "says what it wrote beside";
  const Mesh r = read_obj(dir + "/head.obj");
  ASSERT_EQ(r.mtllib, "head.mtl");
  ASSERT_EQ(r.groups.size(), 3u);
  const std::string mtl = read_file(dir + "/head.mtl");
  std::vector<std::string> defined;
  for (size_t at = mtl.find("newmtl "); at != std::string::npos; at = mtl.find("newmtl ", at + 1))
    defined.push_back(mtl.substr(at + 7, mtl.find('\n', at) - at - 7));
  EXPECT_EQ(defined, (std::vector<std::string>{"Default_OBJ", "B"}));
  for (const auto& g : r.groups)
    EXPECT_NE(std::find(defined.begin(), defined.end(), g.material), defined.end()) << "usemtl " << g.material;
  // A mesh with its own .mtl names it and writes none.
  EXPECT_EQ(write_obj(dir + "/kit.obj", parse_obj(kQuadObj, "quad.obj")), "");
  EXPECT_EQ(read_obj(dir + "/kit.obj").mtllib, "m.mtl");
  EXPECT_FALSE(std::filesystem::exists(dir + "/kit.mtl"));
}

// STEM.mtl beside the OBJ may be someone else's (an exporter's, the user's): never replaced, and
// the OBJ is not written either (it would name materials that file may not define). One mien
// wrote before is rewritten.
TEST(ObjTest, NeverReplacesAnMtlItDidNotWrite) {
  const std::string dir = test::temp_dir("obj_mtl_theirs");
  Mesh m = parse_obj(kQuadObj, "quad.obj");
  m.mtllib.clear();
  const std::string theirs = "# Blender 4.2 MTL File\nnewmtl A\nKd 1 0 0\n";
  write_file_atomic(dir + "/head.mtl", theirs);
  try {
    write_obj(dir + "/head.obj", m);
    FAIL() << "replaced an .mtl mien did not write";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/head.mtl"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_file(dir + "/head.mtl"), theirs);
  EXPECT_FALSE(std::filesystem::exists(dir + "/head.obj"));
  // Ours from an earlier write is replaced by one naming the groups as they are now.
  write_obj(dir + "/mine.obj", m);
  m.groups[0].material = "Skin";
  write_obj(dir + "/mine.obj", m);
  const std::string mtl = read_file(dir + "/mine.mtl");
  EXPECT_NE(mtl.find("newmtl Skin\n"), std::string::npos) << mtl;
  // A stem with a space: `mtllib my head.mtl` would name two files.
  write_obj(dir + "/my head.obj", m);
  EXPECT_EQ(read_obj(dir + "/my head.obj").mtllib, "my_head.mtl");
  EXPECT_TRUE(std::filesystem::exists(dir + "/my_head.mtl"));
}

TEST(ObjTest, MalformedInputNamesFileAndLine) {
  try {
    parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "bad.obj");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("bad.obj:4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_obj("v 0 zero 0\n", "x.obj"), InvalidInput);
  EXPECT_THROW(parse_obj("v 0 0 0\nv 1 0 0\nf 1 2\n", "x.obj"), InvalidInput);
  EXPECT_THROW(parse_obj("hello\n", "x.obj"), InvalidInput);
}

TEST(FileTest, TruncatedGzipIsAnError) {
  const std::string dir = test::temp_dir("gz");
  {
    std::ofstream o(dir + "/a.txt");
    for (int i = 0; i < 20000; ++i) o << "line " << i << "\n";
  }
  ASSERT_EQ(std::system(("gzip -k " + dir + "/a.txt").c_str()), 0);
  EXPECT_EQ(read_file(dir + "/a.txt.gz"), read_file(dir + "/a.txt"));
  const auto size = std::filesystem::file_size(dir + "/a.txt.gz");
  std::filesystem::resize_file(dir + "/a.txt.gz", size / 2);
  EXPECT_THROW(read_file(dir + "/a.txt.gz"), IoError);
  EXPECT_THROW(read_file(dir + "/missing"), IoError);
}

TEST(FileTest, AtomicWriteLeavesOldFileOnFailure) {
  const std::string dir = test::temp_dir("atomic");
  write_file_atomic(dir + "/f", "old");
  EXPECT_THROW(write_file_atomic(dir + "/f", [](std::ostream& o) {
                 o << "partial";
                 throw IoError("boom");
               }),
               IoError);
  EXPECT_EQ(read_file(dir + "/f"), "old");
  EXPECT_FALSE(std::filesystem::exists(dir + "/f.tmp"));
}

TEST(LiveLinkTest, HeaderDrivenDropoutsAndClamping) {
  const Take t = parse_livelink(livelink_text(3, true), "t.csv");
  EXPECT_EQ(t.weights.rows(), 3);
  EXPECT_EQ(t.weights.cols(), 52);
  EXPECT_EQ(t.dropouts, 1);
  EXPECT_NEAR(t.weights(0, 3), 0.53, 1e-12);
  // Reordering columns must not change the values (by name, never by position).
  std::string s = "BlendShapeCount,Timecode,EyeBlinkLeft,JawOpen\n61,00:00:00:00.000,0.25,1.5\n";
  const Take r = parse_livelink(s, "r.csv");
  EXPECT_EQ(r.missing_columns, 50);
  EXPECT_DOUBLE_EQ(r.weights(0, 0), 0.25);
  EXPECT_DOUBLE_EQ(r.weights(0, 17), 1.0);  // JawOpen clamped
  EXPECT_EQ(r.clamped, 1);
}

// A renamed shape column (a new user's MouthSmilLeft) was read as 0 with no word: it is missing
// and unknown, and the warning names the file and both in one line. The real take has neither.
TEST(LiveLinkTest, ARenamedColumnIsMissingAndUnknownAndWarned) {
  std::string s = livelink_text(2, false);
  const Take good = parse_livelink(s, "good.csv");
  EXPECT_TRUE(good.unknown.empty());
  EXPECT_EQ(livelink_column_warning(good, "good.csv"), "");
  s.replace(s.find("MouthSmileLeft"), 14, "MouthSmilLeft");
  const Take t = parse_livelink(s, "smil.csv");
  EXPECT_EQ(t.missing, std::vector<std::string>{"MouthSmileLeft"});
  EXPECT_EQ(t.unknown, std::vector<std::string>{"MouthSmilLeft"});
  const std::string w = livelink_column_warning(t, "dir/smil.csv");
  EXPECT_EQ(w.find("dir/smil.csv: warning: 1 of 52 ARKit columns missing"), 0u) << w;
  EXPECT_NE(w.find("read as 0: MouthSmileLeft"), std::string::npos) << w;
  EXPECT_NE(w.find("unknown columns: MouthSmilLeft"), std::string::npos) << w;
  EXPECT_EQ(w.find('\n'), std::string::npos) << w;
  // Every shape column renamed: an error naming the file and what the header has instead.
  std::string none = "Timecode,BlendShapeCount,Smile,Blink\n00:00:00:00.000,61,0.5,0.5\n";
  try {
    parse_livelink(none, "none.csv");
    FAIL() << "a take without one ARKit column is refused";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("none.csv: not a Live Link Face CSV"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Smile, Blink"), std::string::npos) << e.what();
  }
}

TEST(LiveLinkTest, RejectsFilesThatAreNotSuchCsv) {
  EXPECT_THROW(parse_livelink("a,b,c\n1,2,3\n", "x.csv"), InvalidInput);
  EXPECT_THROW(parse_livelink("", "x.csv"), InvalidInput);
  std::string truncated = livelink_text(2, false);
  truncated.resize(truncated.size() - 40);
  try {
    parse_livelink(truncated, "trunc.csv");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("trunc.csv:3"), std::string::npos) << e.what();
  }
  std::string bad = livelink_text(1, false);
  bad.replace(bad.find(",0.5"), 4, ",abc");
  EXPECT_THROW(parse_livelink(bad, "bad.csv"), InvalidInput);
}

TEST(LiveLinkTest, WriteThenReadRoundTrips) {
  const std::string dir = test::temp_dir("ll");
  const Eigen::MatrixXd W = (test::gaussian(40, 52, 3).array().abs() / 4).min(1.0);
  write_livelink(dir + "/w.csv", W);
  const Take t = read_livelink(dir + "/w.csv");
  EXPECT_TRUE(t.weights.isApprox(W, 1e-9));
  EXPECT_EQ(t.timecodes[31], "00:00:01:02.000");
}

TEST(PortraitCsvTest, RoundTripAndErrors) {
  const std::string dir = test::temp_dir("pcsv");
  const Eigen::MatrixXd P = test::gaussian(5, 142, 1);
  write_portraits(dir + "/p.csv", P);
  EXPECT_TRUE(read_portraits(dir + "/p.csv").isApprox(P, 1e-8));
  EXPECT_THROW(parse_portraits("x0,y1\n1,2\n", "h.csv"), InvalidInput);
  EXPECT_THROW(parse_portraits("x0,y0\n1,2,3\n", "w.csv"), InvalidInput);
  EXPECT_THROW(parse_portraits("x0,y0\n1,nan\n", "n.csv"), InvalidInput);
  EXPECT_THROW(parse_portraits("x0,y0\n", "e.csv"), InvalidInput);
}

TEST(VerticesTest, Float32RoundTrip) {
  const std::string dir = test::temp_dir("f32");
  std::vector<Eigen::MatrixXd> poses{test::gaussian(7, 3, 1), test::gaussian(7, 3, 2)};
  write_vertices_f32(dir + "/v.f32", poses);
  EXPECT_EQ(std::filesystem::file_size(dir + "/v.f32"), 2u * 7 * 3 * 4);
  const auto r = read_vertices_f32(dir + "/v.f32", 7);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_TRUE(r[1].isApprox(poses[1], 1e-6));
  EXPECT_THROW(read_vertices_f32(dir + "/v.f32", 8), InvalidInput);
}

// index_of finds every point of the shipped portrait layout at its own index (checked against the
// points' order), answers nullopt for a name the layout lacks, and a repeated name is refused on
// reading so no point is unreachable by name.
TEST(LayoutTest, IndexOfFindsEachPointByName) {
  const Layout L = read_layout(default_layout_dir() + "/portrait.csv");
  ASSERT_GT(L.size(), 50);
  for (int i = 0; i < L.size(); ++i) EXPECT_EQ(L.index_of(L.points[i].name), i) << L.points[i].name;
  EXPECT_EQ(L.index_of("lip_outer_corner_left"), L.index_of(std::string("lip_outer_corner_left")));
  EXPECT_FALSE(L.index_of("no_such_point").has_value());
  EXPECT_FALSE(L.index_of("").has_value());
  EXPECT_FALSE(L.index_of("lip_outer_corner_lef").has_value());  // a prefix is not a match
  const Layout small = parse_layout("index,name,vertex,region\n0,a,4,cheek\n1,b,7,cheek\n", "s.csv");
  EXPECT_EQ(small.index_of("b"), 1);
  try {
    parse_layout("index,name,vertex,region\n0,a,4,cheek\n1,b,7,cheek\n2,a,9,brow\n", "dup.csv");
    ADD_FAILURE() << "a repeated point name was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("dup.csv:4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
}
