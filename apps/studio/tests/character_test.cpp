// The studio's characters: the rig cache's key, sessions holding a character, the renderer's
// per-face geometry for another topology, landmark picking, and a fit's error reaching the dialog.
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "character_cache.h"
#include "character_panel.h"
#include "face_geometry.h"
#include "mien/core/errors.h"
#include "mien/poser/poser.h"
#include "session.h"
#include "studio_fixture.h"
#include "mien/anim/export.h"
#include "mien/facekit/appearance.h"
#include "mien/io/gltf.h"
#include "mien/io/obj.h"
#include "timeline.h"
#include "../../../tests/character_compare.h"

namespace mien::studio::testing {
namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("mien_character_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(CharacterCache, KeyFollowsPathSizeAndMtime) {
  const fs::path d = temp_dir("key");
  write_text(d / "head.obj", "v 0 0 0\n");
  write_text(d / "other.obj", "v 0 0 0\n");
  const std::string k1 = character_cache_key((d / "head.obj").string());
  EXPECT_EQ(k1.rfind("head-", 0), 0u) << k1;  // the stem first, for people reading the folder
  EXPECT_EQ(k1.size(), std::string("head-").size() + 16);
  EXPECT_EQ(character_cache_key((d / "head.obj").string()), k1) << "stable";
  EXPECT_EQ(character_cache_key((d / "." / "head.obj").string()), k1) << "the same file by another spelling";
  EXPECT_NE(character_cache_key((d / "other.obj").string()).substr(6), k1.substr(5)) << "another path";
  // Same size, another modification time: another key (the file was edited).
  fs::last_write_time(d / "head.obj", fs::last_write_time(d / "head.obj") - std::chrono::hours(1));
  const std::string k2 = character_cache_key((d / "head.obj").string());
  EXPECT_NE(k2, k1);
  // Another size, the same time: another key.
  const auto t = fs::last_write_time(d / "head.obj");
  write_text(d / "head.obj", "v 0 0 0\nv 1 0 0\n");
  fs::last_write_time(d / "head.obj", t);
  EXPECT_NE(character_cache_key((d / "head.obj").string()), k2);
  EXPECT_EQ(character_cache_file("/c", (d / "head.obj").string()),
            "/c/" + character_cache_key((d / "head.obj").string()) + ".rig.glb");
  try {
    character_cache_key((d / "missing.obj").string());
    FAIL() << "a missing file has no key";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.obj"), std::string::npos) << e.what();
  }
}

// A small mesh of another topology: an n×n grid of quads (bent, so normals vary), with one
// expression moving a patch of it.
FaceRig grid_rig(int n, const std::vector<std::string>& names) {
  FaceRig r;
  r.name = "grid";
  r.mesh.V.resize(n * n, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) r.mesh.V.row(i * n + j) << j, i, 0.1 * (i - n / 2.0) * (i - n / 2.0) + 0.05 * j * j;
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      for (int v : {i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j}) r.mesh.corner_v.push_back(v);
      r.mesh.face_start.push_back(static_cast<int>(r.mesh.corner_v.size()));  // face_start starts at {0}
    }
  std::vector<Eigen::MatrixXd> deltas(names.size(), Eigen::MatrixXd::Zero(n * n, 3));
  for (int v = 0; v < n * n; ++v)
    if (v % n < n / 3 && v / n < n / 3) deltas[0].row(v) << 0, 0, 0.3 + 0.01 * v;
  r.expressions = std::make_shared<ExpressionDeltas>(names, deltas);
  return r;
}

// Area-weighted vertex normals the plain way, for comparison.
Eigen::MatrixXf brute_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::MatrixXf N = Eigen::MatrixXf::Zero(V.rows(), 3);
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    const Eigen::Vector3f a = V.row(F(t, 0)).cast<float>(), b = V.row(F(t, 1)).cast<float>(), c = V.row(F(t, 2)).cast<float>();
    const Eigen::Vector3f n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) N.row(F(t, k)) += n.transpose();
  }
  for (Eigen::Index v = 0; v < N.rows(); ++v)
    if (N.row(v).norm() > 0) N.row(v).normalize();
  return N;
}

TEST(FaceGeometry, AnotherTopologyGetsItsOwnBuffersAndNormals) {
  const std::vector<std::string> names = {"jawOpen", "other"};
  const FaceRig rig = grid_rig(12, names);
  const FaceGeometry g = FaceGeometry::of_rig(rig);
  EXPECT_EQ(g.num_vertices, 144);
  EXPECT_EQ(g.tris.rows(), 2 * 11 * 11) << "every quad drawn, as two triangles";
  EXPECT_FALSE(g.cull) << "a character's winding is unknown: both sides drawn";
  EXPECT_FALSE(g.moving_tris.empty());
  EXPECT_LT(g.moving_tris.size(), static_cast<size_t>(g.tris.rows()));
  std::vector<float> buf;
  Eigen::MatrixXf tn;
  g.update(buf, tn, rig.rest(), true);
  ASSERT_EQ(buf.size(), 6u * 144);
  const Eigen::MatrixXi F = rig.mesh.triangles();
  Eigen::MatrixXf N = brute_normals(rig.rest(), F);
  for (int v = 0; v < 144; ++v)
    for (int k = 0; k < 3; ++k) {
      EXPECT_FLOAT_EQ(buf[6 * v + k], static_cast<float>(rig.rest()(v, k)));
      EXPECT_NEAR(buf[6 * v + 3 + k], N(v, k), 1e-5);
    }
  // Posed: the update of what expression moves equals a full recomputation.
  Eigen::MatrixXd V = rig.rest();
  Eigen::VectorXd w(2);
  w << 0.8, 0;
  rig.expressions->add_to(V, w);
  g.update(buf, tn, V, false);
  N = brute_normals(V, F);
  for (int v = 0; v < 144; ++v)
    for (int k = 0; k < 3; ++k) {
      EXPECT_FLOAT_EQ(buf[6 * v + k], static_cast<float>(V(v, k)));
      EXPECT_NEAR(buf[6 * v + 3 + k], N(v, k), 1e-5) << "vertex " << v;
    }
  // The kit's geometry refuses a face with the character's vertex count, and the reverse.
  const Fixture& fx = Fixture::get();
  const FaceGeometry kit = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout);
  EXPECT_TRUE(kit.cull);
  EXPECT_EQ(kit.num_vertices, fx.kit.num_vertices());
  EXPECT_THROW(kit.update(buf, tn, V, true), InvalidInput);
  EXPECT_THROW(g.update(buf, tn, fx.kit.neutral().V, true), InvalidInput);
}

// The ICT head through Blender (or any tool) keeps the kit's material names (M_ScleraLeft, …),
// whose iris sits behind the opaque sclera shell: its rig draws the iris and pupil painted on
// the sclera's front as the kit does (it drew the eyes white).
TEST(FaceGeometry, AHeadWithTheKitsMaterialsDrawsItsEyesAsTheKitDoes) {
  const Fixture& fx = Fixture::get();
  const FaceRig id = identity_rig(fx.kit, kit_expressions(fx.kit), fx.db.marker_layout, fx.db.portrait_layout,
                                  default_anchors(fx.kit), "ict");
  Character ch;
  ch.rig = id;
  ch.method = "fit";
  ch.source_path = "ict.glb";
  const std::string path = (temp_dir("kit_materials_rig") / "ict.rig.glb").string();
  write_character(path, ch, id.mesh);  // as a rig file is opened: through the glTF
  const Character back = read_character(path, fx.kit.expression_names());
  const FaceGeometry g = FaceGeometry::of_rig(back.rig);
  const FaceGeometry kit = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout);
  ASSERT_EQ(g.colors.size(), kit.colors.size());
  const std::vector<EyePart> eye = kit_eye_parts(fx.kit.neutral());
  int painted = 0;
  for (int v = 0; v < g.num_vertices; ++v) {
    if (eye[v] == EyePart::White) continue;
    ++painted;
    for (int k = 0; k < 3; ++k) ASSERT_EQ(g.colors[3 * v + k], kit.colors[3 * v + k]) << "vertex " << v;
  }
  EXPECT_GT(painted, 100) << "both irises and pupils";
}

class CharacterStudioTest : public StudioTest {
 protected:
  void SetUp() override {
    StudioTest::SetUp();
    if (IsSkipped()) return;
    dir = temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    s.character_cache_dir = (dir / "cache").string();
    s.data_dir = kData;
  }
  // A rig file as mien rig writes it: a built-in identity with its vertices in another order, so
  // it is another topology to the studio.
  std::string write_rig(const std::string& name, const SourceFrame& frame = {}) {
    const Fixture& fx = Fixture::get();
    const FaceRig id = identity_rig(fx.kit, kit_expressions(fx.kit), fx.db.marker_layout, fx.db.portrait_layout,
                                    default_anchors(fx.kit), name, random_identity(fx.kit.num_identities(), 5));
    Character ch;
    ch.rig = id;
    ch.method = "fit";
    ch.source_path = name + ".obj";
    ch.frame = frame;
    const fs::path p = dir / (name + ".rig.glb");
    write_character(p.string(), ch, id.mesh);
    return p.string();
  }
  // A mesh file (one triangle: a fit of it would fail) whose rig `name` is already in the cache
  // under its key; opens it and returns its path.
  fs::path open_cached_character(const std::string& name) {
    const fs::path mesh = dir / "head.obj";
    write_text(mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const std::string rig = write_rig(name);
    fs::create_directories(s.character_cache_dir);
    fs::copy_file(rig, character_cache_file(s.character_cache_dir, mesh.string()));
    open_character(s, mesh.string());
    return mesh;
  }
  fs::path dir;
};

TEST_F(CharacterStudioTest, RigFileOpensAtOnceAndSessionsRememberIt) {
  const std::string rig = write_rig("Rigged");
  open_character(s, rig);
  EXPECT_FALSE(character_jobs_running(s)) << "a rig .glb needs no fit";
  ASSERT_EQ(s.doc.faces.size(), 2u);
  EXPECT_EQ(s.doc.faces[1].character, fs::absolute(rig).lexically_normal().string());
  EXPECT_FALSE(kit_topology(s, 1));
  ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 30);
  const Eigen::MatrixXd posed = s.poser->faces()[1].posed;
  EXPECT_GT((posed - s.poser->faces()[1].rest).rowwise().norm().maxCoeff(), 0.3) << "the character follows the drag";
  const fs::path session = dir / "with_character.json";
  save_session(s, session.string());
  const nlohmann::json j = read_session_json(session.string());
  EXPECT_EQ(j["faces"][1]["character"], s.doc.faces[1].character);
  EXPECT_FALSE(j["faces"][0].contains("character")) << "built-in faces are written as before";
  // A fresh studio opens it: the character is loaded again and posed the same.
  AppState t;
  init_state(t, Fixture::get().db, Fixture::get().kit);
  open_session(t, session.string());
  ASSERT_EQ(t.doc.faces.size(), 2u);
  EXPECT_EQ(t.doc.faces[1], s.doc.faces[1]);
  EXPECT_EQ(t.poser->faces()[1].posed.rows(), posed.rows());
  EXPECT_LT((t.poser->faces()[1].posed - posed).cwiseAbs().maxCoeff(), 1e-9);
  // Undo takes the character face away, redo brings it back without loading it again.
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc.faces.size(), 2u);  // the drag
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc.faces.size(), 1u);
  ASSERT_TRUE(redo(s));
  EXPECT_EQ(s.doc.faces.size(), 2u);
}

TEST_F(CharacterStudioTest, OldSessionsAndMissingCharacters) {
  // A session of before characters (no "character" key) loads as it did.
  const nlohmann::json old = session_json(s);
  const Document d = parse_session(old, s, "old.json");
  ASSERT_EQ(d.faces.size(), 1u);
  EXPECT_TRUE(d.faces[0].character.empty());
  // A character whose file is gone is left out, and the notice says which.
  nlohmann::json j = old;
  j["faces"].push_back({{"name", "gone"}, {"character", (dir / "gone.obj").string()}});
  write_text(dir / "gone.json", j.dump());
  open_session(s, (dir / "gone.json").string());
  EXPECT_EQ(s.doc.faces.size(), 1u);
  EXPECT_NE(s.notice.find("gone.obj"), std::string::npos) << s.notice;
  // ... and it is an error, naming the face and its mesh: the "opened ..." notice a drop or
  // File → Open puts after it does not hide it.
  EXPECT_NE(s.error.find("gone.json"), std::string::npos) << s.error;
  EXPECT_NE(s.error.find("'gone'"), std::string::npos) << s.error;
  EXPECT_NE(s.error.find("gone.obj"), std::string::npos) << s.error;
  EXPECT_EQ(s.error.find('\n'), std::string::npos) << s.error;
  s.error.clear();
  // A character with identity coefficients too is refused, naming the file.
  j["faces"][1]["identity"] = {0.5};
  EXPECT_THROW(parse_session(j, s, "both.json"), InvalidInput);
}

// A character face keeps the name its session saved, not its file's stem: loaded at once (a rig
// file) or fitted in the background first.
TEST_F(CharacterStudioTest, SessionCharacterKeepsItsSavedName) {
  const std::string rig = write_rig("Rigged");
  nlohmann::json j = session_json(s);
  j["faces"].push_back({{"name", "Mine"}, {"character", rig}});
  write_text(dir / "named.json", j.dump());
  open_session(s, (dir / "named.json").string());
  ASSERT_EQ(s.doc.faces.size(), 2u) << s.error;
  EXPECT_EQ(s.doc.faces[1].name, "Mine");
  EXPECT_EQ(s.poser->faces()[1].name, "Mine") << "the posed face (export file names) too";
  EXPECT_TRUE(s.error.empty()) << s.error;
  // A mesh with no rig anywhere: fitted first, and its job (and the face after it) has the name.
  const std::string mesh = std::string(kData) + "/mediapipe-face-geometry/canonical_face_model.obj";
  if (!fs::exists(mesh)) GTEST_SKIP() << "MediaPipe's face missing: run scripts/fetch-data";
  j = session_json(s);
  j["faces"] = nlohmann::json::array({j["faces"][0], {{"name", "ghost"}, {"character", mesh}}});
  write_text(dir / "fit.json", j.dump());
  open_session(s, (dir / "fit.json").string());
  ASSERT_TRUE(character_jobs_running(s));
  cancel_character_jobs(s);
  wait_character_jobs(s, 120);
  EXPECT_NE(s.notice.find("fit of ghost cancelled"), std::string::npos) << s.notice << " / " << s.error;
}

// A new user's pass (tidy21): the fit's progress box sat over the 3D view's camera hint, whose
// text showed through it. While a fit runs the hint is not drawn; after, it is back.
TEST_F(CharacterStudioTest, TheFitsProgressBoxHasTheViewsCornerToItself) {
  ui.frame(s);
  ASSERT_TRUE(s.widgets.contains("faces/help"));
  const std::string mesh = std::string(kData) + "/mediapipe-face-geometry/canonical_face_model.obj";
  if (!fs::exists(mesh)) GTEST_SKIP() << "MediaPipe's face missing: run scripts/fetch-data";
  open_character(s, mesh);
  ASSERT_TRUE(character_jobs_running(s));
  ui.frame(s);
  EXPECT_TRUE(s.widgets.contains("character/progress/0"));
  EXPECT_TRUE(s.widgets.contains("character/cancel/0"));
  EXPECT_FALSE(s.widgets.contains("faces/help")) << "the hint would show through the progress box";
  cancel_character_jobs(s);
  wait_character_jobs(s, 120);
  ui.frame(s);
  EXPECT_FALSE(s.widgets.contains("character/progress/0"));
  EXPECT_TRUE(s.widgets.contains("faces/help"));
}

TEST_F(CharacterStudioTest, CachedRigOpensWithoutAFit) {
  // A mesh file whose rig is in the cache under its key: opening it loads the rig, no fit runs.
  const fs::path mesh = open_cached_character("Cached");
  EXPECT_FALSE(character_jobs_running(s)) << "the cached rig is used";
  ASSERT_EQ(s.doc.faces.size(), 2u);
  EXPECT_EQ(s.poser->faces()[1].rig->num_vertices(), Fixture::get().kit.num_vertices());
  // The file edited (another mtime): the cache no longer matches, so a fit starts (and fails
  // on this triangle, with one line naming the file).
  remove_face(s, 1);
  s.character_rigs.clear();
  fs::last_write_time(mesh, fs::last_write_time(mesh) + std::chrono::hours(1));
  open_character(s, mesh.string());
  EXPECT_TRUE(character_jobs_running(s));
  wait_character_jobs(s, 120);
  EXPECT_FALSE(character_jobs_running(s));
  EXPECT_EQ(s.doc.faces.size(), 1u);
  EXPECT_NE(s.error.find("head.obj"), std::string::npos) << s.error;
  EXPECT_EQ(s.error.find('\n'), std::string::npos) << "one line: " << s.error;
}

// Landmarks mode end to end: MediaPipe's face fitted, its right mouth-corner landmark (iBUG 48)
// dragged 8 mm outward on the screen, the drop lands on the surface, and the refit follows it:
// the landmark is used where it was put and the fitted mouth corner (the portrait point) moves
// outward, more than the other corner does.
TEST_F(CharacterStudioTest, DraggedLandmarkIsRefitWhereItWasPut) {
  const std::string mesh = std::string(kData) + "/mediapipe-face-geometry/canonical_face_model.obj";
  if (!fs::exists(mesh)) GTEST_SKIP() << "MediaPipe's face missing: run scripts/fetch-data";
  open_character(s, mesh);
  wait_character_jobs(s, 900);
  ASSERT_EQ(s.doc.faces.size(), 2u) << s.error;
  set_landmarks_mode(s, 1);
  CharacterStudio& c = character_studio(s);
  ASSERT_EQ(c.landmarks_face, 1);
  const int k = 48;
  const Eigen::Vector3d before = c.landmarks.row(k).transpose();
  const int right = point_named(*s.db, "lip_outer_corner_right"), left = point_named(*s.db, "lip_outer_corner_left");
  const auto corners = [&] {
    const FaceRig& r = *s.poser->faces()[1].rig;
    return std::pair(r.portrait[right].on(r.rest()), r.portrait[left].on(r.rest()));
  };
  const auto [right0, left0] = corners();
  // The pixel of a point in face 1's viewport (the inverse of the studio's pixel ray).
  const auto pixel = [&](const Eigen::Vector3d& p) {
    const Rect r = face_viewport(s, 1);
    const Eigen::Vector4d q = camera_matrix(s.camera, r.w / std::max(r.h, 1.0f)).cast<double>() * p.homogeneous();
    return Eigen::Vector2d(r.x + (q.x() / q.w() + 1) / 2 * r.w, r.y + (1 - q.y() / q.w()) / 2 * r.h);
  };
  const Eigen::Vector3d target = before + Eigen::Vector3d(-0.8, 0, 0);  // the subject's right is −x
  const Eigen::Vector2d px = pixel(target);
  ASSERT_TRUE(drag_landmark_to(s, k, px.x(), px.y())) << "the ray meets the face";
  const Eigen::Vector3d put = c.landmarks.row(k).transpose();
  EXPECT_LT((put - target).head<2>().norm(), 0.15) << "the landmark lands under the cursor: " << put.transpose();
  EXPECT_LT(put.x(), before.x() - 0.6);
  refit_with_landmarks(s);
  EXPECT_TRUE(character_jobs_running(s));
  wait_character_jobs(s, 900);
  ASSERT_FALSE(character_jobs_running(s));
  EXPECT_TRUE(s.error.empty()) << s.error;
  const Character& fitted = c.loaded.at(s.posed_specs[1].character);
  EXPECT_EQ(fitted.landmark_source, "given");
  ASSERT_EQ(fitted.landmarks.rows(), 68);
  EXPECT_LT((fitted.landmarks.row(k).transpose() - put).norm(), 0.05) << "the fit used the landmark where it was put";
  const auto [right1, left1] = corners();
  std::printf("mouth corners after the refit: right %+.3f cm in x, left %+.3f cm\n", right1.x() - right0.x(),
              left1.x() - left0.x());
  EXPECT_LT(right1.x() - right0.x(), -0.2) << "the fitted corner follows the landmark";
  EXPECT_LT(right1.x() - right0.x(), left1.x() - left0.x() - 0.2) << "more than the other corner moves";
}

// A saved session keeps its characters' rigs beside it (SESSION.characters/): a studio with an
// empty cache of its own opens it without a fit; without that folder the same session fits again.
TEST_F(CharacterStudioTest, SavedSessionKeepsItsCharactersRigsBesideIt) {
  const fs::path mesh = open_cached_character("Beside");
  ASSERT_EQ(s.doc.faces.size(), 2u);
  const fs::path session = dir / "look.json";
  save_session(s, session.string());
  const fs::path beside = dir / "look.characters";
  EXPECT_EQ(session_characters_dir(session.string()), beside.string());
  const std::string stored = character_cache_file(beside.string(), mesh.string());
  ASSERT_TRUE(fs::exists(stored)) << "the rig is stored beside the session";
  EXPECT_EQ(fs::file_size(stored), fs::file_size(dir / "Beside.rig.glb"));
  // Another studio whose own cache is empty (another account): the rig comes from beside it.
  const auto fresh = [&](const std::string& cache) {
    auto t = std::make_unique<AppState>();
    init_state(*t, Fixture::get().db, Fixture::get().kit);
    t->character_cache_dir = cache;
    t->data_dir = kData;
    open_session(*t, session.string());
    return t;
  };
  {
    auto t = fresh((dir / "other-cache").string());
    EXPECT_FALSE(character_jobs_running(*t)) << "no fit: the rig beside the session is used";
    ASSERT_EQ(t->doc.faces.size(), 2u);
    EXPECT_EQ(t->poser->faces()[1].rig->num_vertices(), s.poser->faces()[1].rig->num_vertices());
    EXPECT_LT((t->poser->faces()[1].rest - s.poser->faces()[1].rest).cwiseAbs().maxCoeff(), 1e-6);
    // Saved elsewhere, the rig goes along from where it came (the old session's folder).
    const fs::path moved = dir / "moved" / "look2.json";
    save_session(*t, moved.string());
    EXPECT_TRUE(fs::exists(character_cache_file((dir / "moved" / "look2.characters").string(), mesh.string())));
  }
  fs::remove_all(beside);
  auto t = fresh((dir / "third-cache").string());
  EXPECT_TRUE(character_jobs_running(*t)) << "no rig anywhere: fitted again";
  cancel_character_jobs(*t);
  wait_character_jobs(*t, 120);
}

// File → Export animation… writes a character face as its rig's mesh with its ARKit morph
// targets and the timeline's animation, as mien animate --face does (issue 11).
TEST_F(CharacterStudioTest, CharacterExportsItsOwnMeshAndAnimation) {
  const std::string rig = write_rig("Exported");
  {  // as a rig cached before rigs were named after their file
    GltfMesh old = read_gltf(rig);
    old.name = "character";
    write_gltf(rig, old);
  }
  open_character(s, rig);
  ASSERT_EQ(s.doc.faces.size(), 2u);
  set_key(s);
  s.timeline.playhead = 1.0;
  ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 30);
  set_key(s);
  const std::string out = (dir / "anim.glb").string();
  const auto files = export_animation(s, out, {0, 1});
  ASSERT_EQ(files, (std::vector<std::string>{out, (dir / "anim_Exported.glb").string()})) << "named after the character";
  const GltfMesh kit_face = read_gltf(files[0]), character = read_gltf(files[1]), source = read_gltf(rig);
  EXPECT_EQ(character.name, "Exported") << "Blender's object is the character's name";
  EXPECT_EQ(character.V.rows(), source.V.rows()) << "the character's own mesh";
  EXPECT_LT((character.V - source.V).cwiseAbs().maxCoeff(), 1e-6);
  ASSERT_EQ(character.target_names, arkit_camel_names());
  ASSERT_EQ(character.animation.times.size(), kit_face.animation.times.size());
  ASSERT_GT(character.animation.times.size(), 2);
  EXPECT_LT((character.animation.weights - kit_face.animation.weights).cwiseAbs().maxCoeff(), 1e-9)
      << "the same weights drive every face";
  EXPECT_GT(character.animation.weights.cwiseAbs().maxCoeff(), 0.05) << "the drag is animated";
  // Another character of the same name: it cannot take the first's file name.
  fs::create_directories(dir / "other");
  open_character(s, write_rig("other/Exported"));
  ASSERT_EQ(s.doc.faces.size(), 3u);
  EXPECT_EQ(export_animation(s, out, {0, 1, 2}),
            (std::vector<std::string>{out, (dir / "anim_Exported.glb").string(), (dir / "anim_face2.glb").string()}));
}

// File → Export… writes a character as its own mesh, whose materials have no .mtl of their own:
// the one written beside its OBJ is counted with the rest, and it defines what the OBJ names.
TEST_F(CharacterStudioTest, ExportCountsTheMtlWrittenForACharacter) {
  open_character(s, write_rig("Exported"));
  ASSERT_EQ(s.doc.faces.size(), 2u);
  const fs::path out = dir / "export";
  const auto files = export_all(s, out.string());
  size_t on_disk = 0;
  for (const auto& e : fs::directory_iterator(out)) on_disk += e.is_regular_file();
  EXPECT_EQ(files.size(), on_disk) << "the status must count what is written";
  const Mesh obj = read_obj((out / "face1-Exported.obj").string());
  ASSERT_FALSE(obj.groups.empty());
  ASSERT_NE(obj.mtllib, kKitShownMtl);
  EXPECT_NE(std::find(files.begin(), files.end(), (out / obj.mtllib).string()), files.end());
  const std::string mtl = read_file((out / obj.mtllib).string());
  for (const Mesh::Group& g : obj.groups) EXPECT_NE(mtl.find("newmtl " + g.material + "\n"), std::string::npos) << g.material;
}

// The frame of a head modelled in metres, Z-up, on a body 1.6 m tall ("Tall" below).
SourceFrame tall_frame() {
  SourceFrame f;
  f.scale = 100;                         // metres
  f.R << 1, 0, 0, 0, 0, 1, 0, -1, 0;     // the file's z up is the kit's y
  f.t = Eigen::RowVector3d(0, -160, 3);  // the head 1.6 m up in the file
  f.units = "m", f.up = "z", f.facing = "-y";
  return f;
}

// File → Export… writes a character in its own file's units and frame, as `mien pose --face`
// does: a head modelled in metres, Z-up, on a body 1.6 m tall comes back there, not in the kit's
// centimetres at the origin (where a user's scene would show it 100 times too big, lying down).
TEST_F(CharacterStudioTest, ExportWritesACharacterInItsFilesUnitsAndFrame) {
  const SourceFrame f = tall_frame();
  open_character(s, write_rig("Tall", f));
  ASSERT_EQ(s.doc.faces.size(), 2u);
  ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 20);  // posed, not the rest shape
  const fs::path out = dir / "export-tall";
  export_all(s, out.string());
  const Mesh obj = read_obj((out / "face1-Tall.obj").string());
  const Eigen::MatrixXd& posed = s.poser->faces()[1].posed;  // cm, the kit's frame
  ASSERT_EQ(obj.V.rows(), posed.rows());
  // Back to the kit's frame by kit = scale · R · source + t, written out: the posed face.
  const Eigen::MatrixXd back = ((100 * obj.V * f.R.transpose()).rowwise() + f.t).eval();
  EXPECT_LT((back - posed).cwiseAbs().maxCoeff(), 1e-3) << "cm: the OBJ's 6 digits in metres";
  EXPECT_GT(obj.V.col(2).minCoeff(), 1.3) << "the head stands 1.6 m up the file's z";
  EXPECT_LT(obj.V.cwiseAbs().col(0).maxCoeff(), 0.5) << "in metres";
  // The kit's own face stays in the kit's frame.
  const Mesh kit_obj = read_obj((out / "face0-Default.obj").string());
  EXPECT_LT((kit_obj.V.topRows(100) - s.poser->faces()[0].posed.topRows(100)).cwiseAbs().maxCoeff(), 1e-3);
}

// File → Export animation… places a character where its file had the head (metres), as mien
// animate --face does: the .glb's node maps the rig's mesh (the kit's frame) back, so Blender or
// three.js show the rest pose and every frame in the file's frame (it stood at the origin before).
TEST_F(CharacterStudioTest, AnimationExportPutsACharacterInItsFilesFrame) {
  const SourceFrame f = tall_frame();
  open_character(s, write_rig("Tall", f));
  ASSERT_EQ(s.doc.faces.size(), 2u);
  set_key(s);
  const std::string out = (dir / "tall.glb").string();
  const auto files = export_animation(s, out, {0, 1});
  ASSERT_EQ(files.size(), 2u);
  const GltfMesh kit_face = read_gltf(files[0]), g = read_gltf(files[1]);
  EXPECT_TRUE(kit_face.node_rotation.isIdentity(0) && kit_face.node_translation.isZero(0)) << "the kit's face stays put";
  // Where a consumer shows each vertex, against the character's rest in its file's frame (metres).
  const Eigen::MatrixXd shown = ((g.V * g.node_rotation.transpose()).rowwise() + g.node_translation.transpose()).eval();
  const Character c = read_character((dir / "Tall.rig.glb").string(), s.kit->expression_names());
  const Eigen::MatrixXd want = gather_rows(c.to_source(c.rig.rest()), g.source_vertex);
  EXPECT_LT((shown - want).cwiseAbs().maxCoeff(), 1e-6) << "metres, float32";
  EXPECT_GT(shown.col(2).minCoeff(), 1.3) << "the head stands 1.6 m up the file's z";
}

// An .mtl someone else wrote where the character's would go: refused before any file is written
// (the kit's face0 OBJ and mien_face.mtl came first, and stayed, before the check moved up).
TEST_F(CharacterStudioTest, ExportRefusedByAForeignMtlWritesNothing) {
  open_character(s, write_rig("Theirs"));
  ASSERT_EQ(s.doc.faces.size(), 2u);
  const fs::path out = dir / "export-theirs";
  fs::create_directories(out);
  write_file_atomic((out / "face1-Theirs.mtl").string(), std::string("newmtl Skin\nKd 1 0 0\n"));
  EXPECT_THROW(export_all(s, out.string()), InvalidInput);
  std::vector<std::string> on_disk;
  for (const auto& e : fs::directory_iterator(out)) on_disk.push_back(e.path().filename().string());
  EXPECT_EQ(on_disk, std::vector<std::string>{"face1-Theirs.mtl"}) << "nothing written beside it";
  EXPECT_EQ(read_file((out / "face1-Theirs.mtl").string()), "newmtl Skin\nKd 1 0 0\n");
}

// Playback poses a character face too (issue 11: "every face, built-in or the user's own
// character, plays"): at each frame its own rest plus its own deltas at the timeline's weights.
TEST_F(CharacterStudioTest, ACharacterPlaysOnTheTimelineWithTheInterpolatedWeights) {
  open_character(s, write_rig("Played"));
  ASSERT_EQ(s.doc.faces.size(), 2u);
  set_key(s);
  s.timeline.playhead = 1.0;
  ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 30);
  set_key(s);
  ASSERT_EQ(s.doc.animation.keys.size(), 2u);
  const Face& ch = s.poser->faces()[1];
  ASSERT_EQ(ch.rig->name, "Played");
  Eigen::MatrixXd at0;
  for (double t : {0.0, 0.5, 0.8}) {
    seek(s, t);
    const Eigen::VectorXd w = evaluate(s.doc.animation.keys, s.timeline.playhead);
    Eigen::MatrixXd expect;
    ch.rig->expressions->pose_into(ch.rest, w, expect);
    ASSERT_EQ(ch.posed.rows(), expect.rows());
    EXPECT_LT((ch.posed - expect).cwiseAbs().maxCoeff(), 1e-4) << "t=" << t;
    if (t == 0.0) at0 = ch.posed;
    else EXPECT_GT((ch.posed - at0).cwiseAbs().maxCoeff(), 0.05) << "the character moves by t=" << t;
  }
  // Played on the wall clock as well: a tick of 0.5 s from 0 shows frame 15 on it.
  seek(s, 0);
  toggle_playback(s);
  tick_playback(s, 0);  // the first frame shows the frame in hand
  tick_playback(s, 0.5);
  EXPECT_EQ(frame_of(s.timeline.playhead, s.doc.animation.fps), 15);
  Eigen::MatrixXd expect;
  ch.rig->expressions->pose_into(ch.rest, evaluate(s.doc.animation.keys, 0.5), expect);
  EXPECT_LT((ch.posed - expect).cwiseAbs().maxCoeff(), 1e-4);
}

TEST_F(CharacterStudioTest, UnreadableFileIsOneLineNamingIt) {
  write_text(dir / "junk.fbx", "this is not an fbx file\n");
  open_character(s, (dir / "junk.fbx").string());  // read on the worker thread: the UI goes on
  for (int i = 0; i < 3; ++i) ui.frame(s);
  wait_character_jobs(s, 120);
  EXPECT_EQ(s.doc.faces.size(), 1u);
  EXPECT_NE(s.error.find("junk.fbx"), std::string::npos) << s.error;
  EXPECT_EQ(s.error.find('\n'), std::string::npos) << s.error;
  EXPECT_EQ(s.notice.find("fitting"), std::string::npos) << "no stale progress in the status line: " << s.notice;
  EXPECT_NE(s.notice.find("junk.fbx"), std::string::npos) << "the failure in its place: " << s.notice;
  s.error.clear();
  EXPECT_THROW(open_character(s, (dir / "none.obj").string()), IoError) << "a missing file is refused at once";
}

// The studio asks for no frame, so a head modelled looking down -z (an OBJ says nothing of its
// frame) is fitted on the side where dlib finds its face, not refused as "facing +z?".
TEST_F(CharacterStudioTest, AHeadFacingAwayIsFittedFromTheSideItFaces) {
  const fs::path face = fs::path(kData) / "mediapipe-face-geometry/canonical_face_model.obj";
  if (!fs::exists(face)) GTEST_SKIP() << "MediaPipe's face missing: run scripts/fetch-data";
  std::ifstream in(face);
  std::ostringstream turned;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("v ", 0) == 0) {  // 180° about y: x and z negated
      std::istringstream v(line.substr(2));
      double x, y, z;
      v >> x >> y >> z;
      turned << "v " << -x << " " << y << " " << -z << "\n";
    } else {
      turned << line << "\n";
    }
  }
  const fs::path mesh = dir / "back.obj";
  write_text(mesh, turned.str());
  open_character(s, mesh.string());
  wait_character_jobs(s, 900);
  ASSERT_EQ(s.doc.faces.size(), 2u) << s.error;
  EXPECT_TRUE(s.error.empty()) << s.error;
  EXPECT_NE(s.doc.faces[1].character.find("back.obj"), std::string::npos) << s.doc.faces[1].character;
  // Posed as the cached rig (read back, float32) poses it, so it draws now as when it opens from
  // the cache next time (a flat-shaded file's split corners, written once, drawn smooth both times):
  // the same vertices, faces, morphs and points, made from what was written (the file is not read).
  const Character cached = read_character(character_cache_file(s.character_cache_dir, mesh.string()),
                                          s.kit->expression_names());
  EXPECT_EQ(s.poser->faces()[1].rest, cached.rig.rest());
  const auto fitted = character_studio(s).loaded.find(fs::absolute(mesh).lexically_normal().string());
  ASSERT_NE(fitted, character_studio(s).loaded.end());
  EXPECT_EQ(mien::test::character_difference(fitted->second, cached), "");
  EXPECT_EQ(s.poser->faces()[1].rig->expressions->basis(), cached.rig.expressions->basis());
  EXPECT_EQ(s.poser->faces()[1].rig->mesh.corner_v, cached.rig.mesh.corner_v);
}

// A cache folder that cannot be made (a file where the folder should be) costs the cache, not the fit,
// and says so in words naming the folder, not the standard library's "filesystem error: cannot create
// directories: … [path]" (review17).
TEST_F(CharacterStudioTest, ACacheFolderThatCannotBeMadeIsSaidInWordsAndTheHeadIsFitted) {
  const fs::path face = fs::path(kData) / "mediapipe-face-geometry/canonical_face_model.obj";
  if (!fs::exists(face)) GTEST_SKIP() << "MediaPipe's face missing: run scripts/fetch-data";
  write_text(dir / "a_file", "not a folder\n");
  s.character_cache_dir = (dir / "a_file" / "cache").string();
  open_character(s, face.string());
  wait_character_jobs(s, 900);
  ASSERT_EQ(s.doc.faces.size(), 2u) << s.error;
  EXPECT_TRUE(s.error.empty()) << s.error;
  EXPECT_NE(s.notice.find("not cached: "), std::string::npos) << s.notice;
  EXPECT_NE(s.notice.find("a_file/cache: cannot create the folder"), std::string::npos) << s.notice;
  EXPECT_EQ(s.notice.find("filesystem error"), std::string::npos) << s.notice;
}

}  // namespace
}  // namespace mien::studio::testing
