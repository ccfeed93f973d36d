// mien-studio's state and panels under a null Dear ImGui context (no window, no GPU), on the
// default data: real drags, selections, undo, sessions and scripts.
#include <gtest/gtest.h>
#include <imgui.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <fstream>
#include <random>
#include <sstream>

#include "app_state.h"
#include "mien/anim/export.h"
#include "image_compare.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"
#include "mien/io/obj.h"
#include "panels.h"
#include "photo_panel.h"
#include "script.h"
#include "session.h"
#include "studio_fixture.h"
#include "timeline.h"

namespace fs = std::filesystem;
using namespace mien;
using namespace mien::studio;

using namespace mien::studio::testing;


// The studio's font draws the signs its messages and menus use past Latin-1 (a new user's dropped
// text file showed "rig .obj .glb .fbx ?," for "…"; "File → Open reference photo…" likewise).
TEST(StudioFont, DrawsTheSignsItsMessagesUse) {
  if (!fs::exists("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")) GTEST_SKIP() << "DejaVu Sans is not installed";
  ImGuiContext* before = ImGui::GetCurrentContext();
  ImGuiContext* ctx = ImGui::CreateContext();
  ImGui::SetCurrentContext(ctx);
  load_studio_font();
  unsigned char* px = nullptr;
  int w = 0, h = 0;
  ImGui::GetIO().Fonts->GetTexDataAsRGBA32(&px, &w, &h);
  const ImFont* f = ImGui::GetIO().Fonts->Fonts.back();
  for (ImWchar c : {0x2026, 0x2192, 0x2013, 0x2014, 0x2016, 0x03A3, 0x2264, 0x2265, 0x00B0, 0x00D7, 0x00B5})
    EXPECT_NE(f->FindGlyphNoFallback(c), nullptr) << "U+" << std::hex << static_cast<int>(c);
  ImGui::DestroyContext(ctx);
  ImGui::SetCurrentContext(before);
}

TEST_F(StudioTest, DragMovesThePointAndPosesTheFacesDuringTheDrag) {
  Toggles t = s.doc.toggles;
  t.propagation = false;
  set_toggles(s, t);
  s.undo_stack.clear();
  const int corner = point_named(*s.db, "lip_outer_corner_left");
  ASSERT_GE(corner, 0);
  const Eigen::RowVectorXd before = s.doc.portrait;
  const Eigen::MatrixXd rest = s.poser->faces()[0].posed;
  const Eigen::Vector2d p = point_on_screen(s, corner);
  ui.mouse(s, p.x(), p.y(), false);
  ui.mouse(s, p.x(), p.y(), true);
  EXPECT_EQ(s.selection, std::vector<int>{corner});
  for (int k = 1; k <= 10; ++k) {
    const auto v = s.pose_version;
    ui.mouse(s, p.x(), p.y() - 2.0 * k, true);
    EXPECT_GT(s.pose_version, v) << "the faces must update during the drag, step " << k;
    EXPECT_EQ(s.drag.kind, Drag::MovePoints);
  }
  ui.mouse(s, p.x(), p.y() - 20, false);
  EXPECT_EQ(s.drag.kind, Drag::None);
  const double dy = 20 / s.view.scale;  // cm
  EXPECT_NEAR(s.doc.portrait(2 * corner), before(2 * corner), 1e-9);
  EXPECT_NEAR(s.doc.portrait(2 * corner + 1), before(2 * corner + 1) + dy, 1e-9);
  const int inner = point_named(*s.db, "lip_inner_corner_left");  // the corner's other point: one handle
  EXPECT_NEAR(s.doc.portrait(2 * inner), before(2 * inner), 1e-9);
  EXPECT_NEAR(s.doc.portrait(2 * inner + 1), before(2 * inner + 1) + dy, 1e-9);
  for (int i = 0; i < s.db->num_points(); ++i) {
    if (i == corner || i == inner) continue;
    EXPECT_EQ(s.doc.portrait.segment<2>(2 * i), before.segment<2>(2 * i)) << "point " << i;
  }
  EXPECT_GT((s.poser->faces()[0].posed - rest).rowwise().norm().maxCoeff(), 1e-3) << "a mouth move must pose the face";
  EXPECT_EQ(s.undo_stack.size(), 1u) << "one drag, one undo step";
}

TEST_F(StudioTest, UndoAndRedoKeysRestoreTheDocumentExactly) {
  const int corner = point_named(*s.db, "lip_outer_corner_right");
  const Eigen::RowVectorXd neutral = s.doc.portrait;
  const Eigen::MatrixXd rest = s.poser->faces()[0].posed;
  const Eigen::Vector2d p = point_on_screen(s, corner);
  ui.mouse(s, p.x(), p.y(), false);
  ui.mouse(s, p.x(), p.y(), true);
  ui.mouse(s, p.x() - 6, p.y() - 15, true);
  ui.mouse(s, p.x() - 6, p.y() - 15, false);
  const Eigen::RowVectorXd dragged = s.doc.portrait;
  const Eigen::MatrixXd posed = s.poser->faces()[0].posed;
  ASSERT_NE(dragged, neutral);
  ui.key(s, 'Z', true, false);  // Ctrl+Z
  EXPECT_EQ(s.doc.portrait, neutral);
  EXPECT_EQ(s.poser->faces()[0].posed, rest);
  ui.key(s, 'Z', true, true);  // Ctrl+Shift+Z
  EXPECT_EQ(s.doc.portrait, dragged);
  EXPECT_EQ(s.poser->faces()[0].posed, posed);
  ui.key(s, 'Z', true, false);
  ui.key(s, 'Y', true, false);  // Ctrl+Y redoes too
  EXPECT_EQ(s.doc.portrait, dragged);
}

TEST_F(StudioTest, BoxSelectionMatchesBruteForceAndShiftAdds) {
  const Rect c = s.widgets.at("portrait/canvas");
  // From an empty corner of the canvas across its left half.
  const Eigen::Vector2d a(c.x + 3, c.y + 3), b(c.x + c.w * 0.45, c.y + c.h * 0.6);
  ASSERT_EQ(pick_point(s, a.x(), a.y()), -1);
  ui.mouse(s, a.x(), a.y(), false);
  ui.mouse(s, a.x(), a.y(), true);
  ui.mouse(s, b.x(), b.y(), true);
  ui.mouse(s, b.x(), b.y(), false);
  std::vector<int> expect;
  for (int i = 0; i < s.db->num_points(); ++i) {
    const Eigen::Vector2d p = point_on_screen(s, i);
    if (p.x() >= a.x() && p.x() <= b.x() && p.y() >= a.y() && p.y() <= b.y()) expect.push_back(i);
  }
  ASSERT_FALSE(expect.empty());
  EXPECT_EQ(s.selection, expect);
  // Shift-click on a point outside adds it; shift-click again removes it.
  const int extra = point_named(*s.db, "lip_outer_corner_left");
  ASSERT_EQ(std::count(expect.begin(), expect.end(), extra), 0);
  const Eigen::Vector2d q = point_on_screen(s, extra);
  ImGui::GetIO().KeyShift = true;
  ui.mouse(s, q.x(), q.y(), false);
  ui.mouse(s, q.x(), q.y(), true);
  ui.mouse(s, q.x(), q.y(), false);
  EXPECT_EQ(s.selection.size(), expect.size() + 1);
  EXPECT_TRUE(std::binary_search(s.selection.begin(), s.selection.end(), extra));
  ui.mouse(s, q.x(), q.y(), true);
  ui.mouse(s, q.x(), q.y(), false);
  ImGui::GetIO().KeyShift = false;
  EXPECT_EQ(s.selection, expect);
}

TEST_F(StudioTest, SymmetricEditingMirrorsTheMove) {
  Toggles t = s.doc.toggles;
  t.symmetric = true;
  t.propagation = false;
  set_toggles(s, t);
  const int corner = point_named(*s.db, "lip_outer_corner_left");
  const int mirror = s.db->portrait_layout.points[corner].mirror;
  const int mid = point_named(*s.db, "lip_outer_upper_4");
  ASSERT_NE(mirror, corner);
  ASSERT_EQ(s.db->portrait_layout.points[mid].mirror, mid);
  const Eigen::RowVectorXd from = s.doc.portrait;
  const Eigen::RowVectorXd to = moved_portrait(s, from, {corner, mid}, Eigen::Vector2d(0.3, 0.2));
  EXPECT_NEAR(to(2 * corner) - from(2 * corner), 0.3, 1e-12);
  EXPECT_NEAR(to(2 * mirror) - from(2 * mirror), -0.3, 1e-12);
  EXPECT_NEAR(to(2 * mirror + 1) - from(2 * mirror + 1), 0.2, 1e-12);
  EXPECT_NEAR(to(2 * mid) - from(2 * mid), 0.0, 1e-12) << "a midline point stays on the midline";
  EXPECT_NEAR(to(2 * mid + 1) - from(2 * mid + 1), 0.2, 1e-12);
  // Each corner's inner point moves with it, mirrored too (a corner is one handle).
  const int inner = point_named(*s.db, "lip_inner_corner_left"), inner_mirror = point_named(*s.db, "lip_inner_corner_right");
  EXPECT_NEAR(to(2 * inner) - from(2 * inner), 0.3, 1e-12);
  EXPECT_NEAR(to(2 * inner_mirror) - from(2 * inner_mirror), -0.3, 1e-12);
  EXPECT_NEAR(to(2 * inner_mirror + 1) - from(2 * inner_mirror + 1), 0.2, 1e-12);
  int changed = 0;
  for (int i = 0; i < s.db->num_points(); ++i) changed += to.segment<2>(2 * i) != from.segment<2>(2 * i);
  EXPECT_EQ(changed, 5);
}

TEST_F(StudioTest, PropagationKeepsTheDraggedPointAndMovesItsRegion) {
  if (s.db->propagation.empty()) GTEST_SKIP() << "database without a propagation model";
  const int corner = point_named(*s.db, "lip_outer_corner_left");
  const Eigen::RowVectorXd from = s.doc.portrait;
  const Eigen::RowVectorXd to = moved_portrait(s, from, {corner}, Eigen::Vector2d(0.2, 0.35));
  EXPECT_NEAR(to(2 * corner), from(2 * corner) + 0.2, 1e-6);
  EXPECT_NEAR(to(2 * corner + 1), from(2 * corner + 1) + 0.35, 1e-6);
  // The default scope is the moved point's region (issue 9: a drag changes the region it was
  // meant for); the corner is an upper-lip point, so the rest of the upper lip follows.
  double other = 0;
  for (int i : s.db->portrait_layout.in_region("upper_lip"))
    if (i != corner) other = std::max(other, (to - from).segment<2>(2 * i).norm());
  EXPECT_GT(other, 1e-3) << "the rest of the corner's region must follow";
  double brows = 0;
  for (const char* r : {"left_brow", "right_brow"})
    for (int i : s.db->portrait_layout.in_region(r)) brows = std::max(brows, (to - from).segment<2>(2 * i).norm());
  EXPECT_LT(brows, 1e-9) << "a mouth drag leaves the brows alone";
}

// The status line tells the truth after Reset, undo and redo: a library part's "placed and
// pinned; ... Release region" hint is not left showing over a portrait with no pins (it was,
// through Reset and both undos, as a user sees it: "0 pinned" beside "mouth #4 placed and pinned").
TEST_F(StudioTest, ResetUndoAndRedoReplaceALibraryPartsNotice) {
  if (s.db->library.empty()) GTEST_SKIP() << "database without a component library";
  ASSERT_TRUE(s.widgets.count("library/mouth/3"));
  ui.click(s, s.widgets.at("library/mouth/3"));
  const Document placed = s.doc;
  ASSERT_FALSE(placed.pinned.empty());
  ASSERT_NE(s.notice.find("placed and pinned"), std::string::npos) << s.notice;
  ui.frame(s);
  ui.click(s, s.widgets.at("portrait/reset"));
  EXPECT_TRUE(s.doc.pinned.empty());
  EXPECT_EQ(s.doc.portrait, s.db->neutral_portrait);
  EXPECT_EQ(s.notice.find("placed and pinned"), std::string::npos) << "after Reset: " << s.notice;
  EXPECT_NE(s.notice.find("reset"), std::string::npos) << s.notice;
  ASSERT_TRUE(undo(s));  // back to the placed part
  EXPECT_EQ(s.doc.pinned, placed.pinned);
  EXPECT_EQ(s.doc.portrait, placed.portrait);
  EXPECT_NE(s.notice.find("undid"), std::string::npos) << s.notice;
  ASSERT_TRUE(undo(s));  // back to the neutral, nothing pinned
  EXPECT_TRUE(s.doc.pinned.empty());
  EXPECT_EQ(s.notice.find("placed and pinned"), std::string::npos) << "after undoing the click: " << s.notice;
  ASSERT_TRUE(redo(s));
  EXPECT_EQ(s.doc.pinned, placed.pinned);
  EXPECT_NE(s.notice.find("redid"), std::string::npos) << s.notice;
  ASSERT_TRUE(redo(s));
  EXPECT_TRUE(s.doc.pinned.empty());
  EXPECT_EQ(s.notice.find("placed and pinned"), std::string::npos) << "after redoing the Reset: " << s.notice;
}

TEST_F(StudioTest, LibraryClickSwapsOnlyThatRegion) {
  if (s.db->library.empty()) {
    // The panel must say so instead of pretending.
    EXPECT_EQ(s.widgets.count("library/mouth/0"), 0u);
    GTEST_SKIP() << "database without a component library";
  }
  const int c = s.db->library.find("mouth");
  ASSERT_GE(c, 0);
  const std::string key = "library/mouth/3";
  ASSERT_TRUE(s.widgets.count(key));
  const Rect r = s.widgets.at(key);
  ASSERT_LT(r.y + r.h, 760) << "the mouth components must be on screen";
  ui.frame(s);
  EXPECT_EQ(s.widgets.at(key).y, r.y) << "the layout must be stable from frame to frame";
  const Eigen::RowVectorXd before = s.doc.portrait;
  // Placed by its own anchors (the corners, its centre under the nose), not dropped on a centroid.
  const Eigen::RowVectorXd expect =
      s.db->library.place(before, c, 3, s.db->neutral_portrait, s.db->portrait_layout);
  ui.mouse(s, r.x + r.w / 2, r.y + r.h / 2, false);
  ui.mouse(s, r.x + r.w / 2, r.y + r.h / 2, true);
  ui.mouse(s, r.x + r.w / 2, r.y + r.h / 2, false);
  const auto& pts = s.db->library.categories[c].points;
  for (int i = 0; i < s.db->num_points(); ++i) {
    const bool in = std::binary_search(pts.begin(), pts.end(), i);
    EXPECT_EQ(s.doc.portrait.segment<2>(2 * i), (in ? expect : before).segment<2>(2 * i)) << "point " << i;
  }
  EXPECT_NE(s.doc.portrait, before);
  EXPECT_EQ(s.undo_stack.size(), 1u);
  EXPECT_EQ(s.doc.pinned, pts) << "a placed part is pinned, as a dragged point is";
  // The status says so, and how to reshape it: a corner dragged now moves alone (a kinked lip)...
  EXPECT_NE(s.notice.find("mouth #4 placed and pinned"), std::string::npos) << s.notice;
  EXPECT_NE(s.notice.find("Release region"), std::string::npos) << s.notice;
  const int corner = point_named(*s.db, "lip_outer_corner_left");
  Eigen::RowVectorXd placed = s.doc.portrait;
  ui.drag_point(s, corner, 6, -6);
  for (int i : pts) {
    if (i != corner) { EXPECT_EQ(s.doc.portrait.segment<2>(2 * i), placed.segment<2>(2 * i)) << "pinned point " << i; }
  }
  // ...and after Release region the drag propagates over the part, the face still the part's.
  ASSERT_TRUE(undo(s));
  const Eigen::VectorXd posed = s.status.match.expression;
  s.selection = pts;  // as a box around the mouth selects it
  ui.frame(s);
  ui.click(s, s.widgets.at("portrait/release"));
  EXPECT_TRUE(s.doc.pinned.empty());
  s.selection = {corner};
  EXPECT_LT((s.status.match.expression - posed).cwiseAbs().maxCoeff(), 1e-9) << "the release keeps the part's face";
  placed = s.doc.portrait;
  ui.drag_point(s, corner, 6, -6);
  double followed = 0;
  for (int i : pts)
    if (i != corner) followed = std::max(followed, (s.doc.portrait - placed).segment<2>(2 * i).norm());
  EXPECT_GT(followed, 1e-3) << "released, the part's other points follow the corner";
}

TEST_F(StudioTest, FacesAddRemoveUndo) {
  const auto presets = identity_presets(*s.kit);
  add_face(s, presets[1]);
  add_face(s, random_face(s));
  ASSERT_EQ(s.poser->faces().size(), 3u);
  EXPECT_GT((s.poser->faces()[1].rest - s.poser->faces()[0].rest).norm(), 1.0) << "another identity, another shape";
  remove_face(s, 0);
  EXPECT_EQ(s.poser->faces().size(), 2u);
  EXPECT_EQ(s.posed_specs, s.doc.faces);
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.poser->faces().size(), 3u);
  EXPECT_EQ(s.poser->faces()[0].name, "Default");
  ui.frame(s);
  EXPECT_TRUE(s.widgets.count("faces/remove/2"));
  FaceSpec bad{"bad", std::vector<double>(s.kit->num_identities() + 5, 0.1)};
  EXPECT_THROW(add_face(s, bad), InvalidInput);
  EXPECT_EQ(s.doc.faces.size(), 3u) << "a failed edit leaves the document as it was";
}

// Two or three faces, or a character named after its file, leave a view narrower than its title:
// the title is cut with "..." before the remove button, never under it or past the view.
TEST_F(StudioTest, FaceTitlesFitTheirViewsBeforeTheRemoveButton) {
  FaceSpec f = identity_presets(*s.kit)[1];
  f.name = "Rosalind_Longname_Character_Head_from_Blender";
  add_face(s, f);
  add_face(s, identity_presets(*s.kit)[2]);
  ui.frame(s);
  ui.frame(s);
  ASSERT_EQ(s.doc.faces.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const std::string n = std::to_string(i);
    ASSERT_TRUE(s.widgets.count("faces/title/" + n)) << n;
    const Rect t = s.widgets.at("faces/title/" + n), x = s.widgets.at("faces/remove/" + n), v = face_viewport(s, i);
    EXPECT_GE(t.x, v.x) << n;
    EXPECT_LE(t.x + t.w, x.x) << "face " << n << "'s title runs under its remove button";
    EXPECT_GT(t.w, 0) << n;
  }
  EXPECT_LT(s.widgets.at("faces/title/1").w, ImGui::CalcTextSize(f.name.c_str()).x) << "the long name is cut";
  EXPECT_GE(s.widgets.at("faces/title/0").w, ImGui::CalcTextSize("Default").x) << "a short one is whole";
}

// The portrait's caption over a reference photo: drawn on a backdrop of its own after the photo,
// not straight over the picture (where its grey text was lost).
TEST_F(StudioTest, PortraitCaptionSitsOnABackdropOverThePhoto) {
  const std::string photo = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";
  if (!fs::exists(photo)) GTEST_SKIP() << "no " << photo << " (apt-get install python3-skimage)";
  open_photo(s, photo);
  s.photo.texture = 4242;  // any id: the null UI only records draw commands, the main loop uploads
  ui.frame(s);
  ui.frame(s);
  const Rect c = s.widgets.at("portrait/caption");
  const ImVec2 q(c.x - 2, c.y + c.h / 2);  // beside the text: under no glyph
  const auto covers = [&](const ImDrawList& l, unsigned i) {
    const ImVec2 a = l.VtxBuffer[l.IdxBuffer[i]].pos, b = l.VtxBuffer[l.IdxBuffer[i + 1]].pos,
                 d = l.VtxBuffer[l.IdxBuffer[i + 2]].pos;
    const auto side = [&](ImVec2 u, ImVec2 v) { return (v.x - u.x) * (q.y - u.y) - (v.y - u.y) * (q.x - u.x); };
    const float s1 = side(a, b), s2 = side(b, d), s3 = side(d, a);
    return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
  };
  bool photo_seen = false, backed = false;
  const ImDrawData* dd = ImGui::GetDrawData();
  for (int n = 0; n < dd->CmdListsCount; ++n) {
    const ImDrawList& l = *dd->CmdLists[n];
    for (const ImDrawCmd& cmd : l.CmdBuffer) {
      if (cmd.TextureId == reinterpret_cast<ImTextureID>(static_cast<std::intptr_t>(4242))) {
        photo_seen = true;
        continue;
      }
      if (!photo_seen) continue;
      for (unsigned i = cmd.IdxOffset; i + 2 < cmd.IdxOffset + cmd.ElemCount; i += 3)
        if (covers(l, i) && (l.VtxBuffer[l.IdxBuffer[i]].col >> IM_COL32_A_SHIFT & 0xFF) >= 200) backed = true;
    }
    if (photo_seen) break;
  }
  ASSERT_TRUE(photo_seen) << "the photo is not drawn";
  EXPECT_TRUE(backed) << "nothing opaque under the caption: it is drawn straight over the photo";
}

TEST_F(StudioTest, SessionRoundTripAndBadFiles) {
  add_face(s, identity_presets(*s.kit)[2]);
  Toggles t = s.doc.toggles;
  t.symmetric = true, t.wireframe = true, t.marker_deformer = true;
  set_toggles(s, t);
  // A save keeps the file it replaces as .bak (sessions and the autosave: issue 12).
  fs::remove(s.session_path + ".bak");
  save_session(s, s.session_path);
  const std::string previous = read_file(s.session_path);
  s.doc.portrait(7) += 0.25;
  requery(s);
  const Document saved = s.doc;
  save_session(s, s.session_path);
  EXPECT_EQ(read_file(s.session_path + ".bak"), previous);
  EXPECT_NE(read_file(s.session_path), previous);
  init_state(s, *s.db, *s.kit);
  ASSERT_FALSE(s.doc == saved);
  open_session(s, s.session_path);
  EXPECT_TRUE(s.doc == saved);
  EXPECT_EQ(s.posed_specs, saved.faces);

  const std::string bad = (fs::temp_directory_path() / ("mien_studio_bad_session_" + std::to_string(::getpid()) + ".json")).string();
  nlohmann::json j = session_json(s);
  j["portrait"].erase(0);
  write_file_atomic(bad, j.dump());
  const Document keep = s.doc;
  try {
    open_session(s, bad);
    FAIL() << "a short portrait must be refused";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("portrait"), std::string::npos) << e.what();
  }
  write_file_atomic(bad, "{ not json");
  EXPECT_THROW(open_session(s, bad), InvalidInput);
  EXPECT_THROW(open_session(s, bad + ".missing"), IoError);
  EXPECT_TRUE(s.doc == keep);
}

// --session PATH where nothing is yet (README's `--session ~/.local/share/mien/autosave.json` on
// a first run): a new session Ctrl+S saves to PATH, not an error popup and a save elsewhere.
// A path that exists but is not a session is still refused.
TEST_F(StudioTest, SessionGivenAtStartThatDoesNotExistYetIsNewAndSavedThere) {
  const fs::path dir = fs::temp_directory_path() / ("mien_studio_new_session_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string path = (dir / "sub" / "mine.json").string();
  const Document before = s.doc;
  ASSERT_NO_THROW(open_session_at_start(s, path));
  EXPECT_EQ(s.session_path, path);
  EXPECT_TRUE(s.doc == before) << "nothing to open: the document as it was";
  EXPECT_NE(s.notice.find(path), std::string::npos) << s.notice;
  EXPECT_FALSE(fs::exists(path)) << "nothing written until Ctrl+S";
  s.doc.portrait(5) += 0.2;
  requery(s);
  const Document edited = s.doc;
  save_session(s, s.session_path);  // what Ctrl+S does
  ASSERT_TRUE(fs::is_regular_file(path));
  init_state(s, *s.db, *s.kit);
  open_session_at_start(s, path);  // now it exists: opened
  EXPECT_TRUE(s.doc == edited);
  EXPECT_EQ(s.notice, "opened " + path);
  // A folder where the file should be is an error naming it, as before.
  EXPECT_THROW(open_session_at_start(s, dir.string()), IoError);
  fs::remove_all(dir);
}

TEST_F(StudioTest, StateReportHasScreenPositionsOfThePoints) {
  const nlohmann::json j = state_json(s);
  ASSERT_EQ(j["portrait_screen"].size(), static_cast<size_t>(s.db->num_points()));
  const int i = point_named(*s.db, "nose_bridge_3");
  const Eigen::Vector2d p = point_on_screen(s, i);
  EXPECT_DOUBLE_EQ(j["portrait_screen"][i][0].get<double>(), p.x());
  // The face landmarks project inside their viewport, the left mouth corner right of the right one.
  const auto& f = j["faces_screen"][0];
  const Rect v = face_viewport(s, 0);
  for (const char* k : {"mouth_left", "mouth_right", "nose_tip", "brow_left"}) {
    EXPECT_TRUE(v.contains(f[k][0].get<float>(), f[k][1].get<float>())) << k;
  }
  EXPECT_GT(f["mouth_left"][0].get<double>(), f["mouth_right"][0].get<double>());
  EXPECT_LT(f["brow_left"][1].get<double>(), f["mouth_left"][1].get<double>()) << "brows above the mouth";
}

TEST(StudioScript, ParsesEventsAndRejectsBadOnes) {
  const auto ev = parse_script(R"({"events": [
      {"mouse_move": [10, 20]}, {"mouse_down": 0}, {"mouse_move_rel": [0, -3]}, {"mouse_up": "left"},
      {"key": "ctrl+shift+z"}, {"wheel": -1.5}, {"wait_frames": 4}, {"screenshot": "a.png", "comment": "x"},
      {"mouse_move": {"point": 53, "dy": -2}}, {"mouse_move": {"widget": "faces/view", "fx": 0.25}}]})",
                               "t.json");
  ASSERT_EQ(ev.size(), 10u);
  EXPECT_EQ(ev[0].type, ScriptEvent::MouseMove);
  EXPECT_EQ(ev[0].target.x, 10);
  EXPECT_EQ(ev[2].target.kind, ScriptTarget::Relative);
  EXPECT_EQ(ev[3].type, ScriptEvent::MouseUp);
  EXPECT_EQ(ev[4].key, 'Z');
  EXPECT_EQ(ev[4].mods, 0x0003);  // GLFW_MOD_SHIFT | GLFW_MOD_CONTROL
  EXPECT_EQ(ev[5].amount, -1.5);
  EXPECT_EQ(ev[6].frames, 4);
  EXPECT_EQ(ev[7].text, "a.png");
  EXPECT_EQ(ev[8].target.kind, ScriptTarget::Point);
  EXPECT_EQ(ev[8].target.point, 53);
  EXPECT_EQ(ev[9].target.widget, "faces/view");
  EXPECT_DOUBLE_EQ(ev[9].target.x, 0.25);
  for (const char* bad : {R"([{"jump": 1}])", R"([{"mouse_down": 7}])", R"([{"key": "ctrl+banana"}])",
                          R"([{"mouse_move": [1]}])", R"([{"wait_frames": -1}])", R"([{"mouse_up": 0, "wheel": 1}])",
                          R"({"x": 1})", "nope"}) {
    try {
      parse_script(bad, "bad.json");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    }
  }
}

TEST(StudioScript, KeyChords) {
  int key, mods;
  parse_key("F", key, mods);
  EXPECT_EQ(key, 'F');
  EXPECT_EQ(mods, 0);
  parse_key("ctrl+s", key, mods);
  EXPECT_EQ(key, 'S');
  EXPECT_EQ(mods, 0x0002);
  parse_key("escape", key, mods);
  EXPECT_EQ(key, 256);
  parse_key("f5", key, mods);
  EXPECT_EQ(key, 294);
  EXPECT_THROW(parse_key("hyper+x", key, mods), InvalidInput);
}

TEST(StudioImage, CompareCountsExactlyTheChangedPixels) {
  const int w = 64, h = 48;
  std::mt19937 rng(42);
  std::vector<unsigned char> a(w * h * 4), b;
  for (auto& v : a) v = static_cast<unsigned char>(rng() % 256);
  for (size_t i = 3; i < a.size(); i += 4) a[i] = 255;
  b = a;
  // Change a 10×5 block at (20, 30) by 40 in red, and one pixel elsewhere by 3 (under the threshold).
  for (int y = 30; y < 35; ++y)
    for (int x = 20; x < 30; ++x) {
      unsigned char& r = b[(y * w + x) * 4];
      r = r < 128 ? r + 40 : r - 40;
    }
  b[(2 * w + 2) * 4 + 1] = a[(2 * w + 2) * 4 + 1] < 128 ? a[(2 * w + 2) * 4 + 1] + 3 : a[(2 * w + 2) * 4 + 1] - 3;
  const std::string pa = (fs::temp_directory_path() / "mien_cmp_a.png").string();
  const std::string pb = (fs::temp_directory_path() / "mien_cmp_b.png").string();
  write_png(pa, w, h, a);
  write_png(pb, w, h, b);
  const ImageDiff all = compare_png(pa, pb, 0, 0, 0, 0, 8);
  EXPECT_EQ(all.pixels, w * h);
  EXPECT_EQ(all.changed, 50);
  EXPECT_EQ(all.max_abs, 40);
  const ImageDiff inside = compare_png(pa, pb, 20, 30, 10, 5, 8);
  EXPECT_EQ(inside.changed, 50);
  EXPECT_DOUBLE_EQ(inside.changed_fraction(), 1.0);
  const ImageDiff outside = compare_png(pa, pb, 0, 0, 20, 48, 8);
  EXPECT_EQ(outside.changed, 0);
  EXPECT_EQ(outside.max_abs, 3);
  EXPECT_EQ(compare_png(pa, pa, 0, 0, 0, 0).max_abs, 0);
  EXPECT_THROW(compare_png(pa, pa + ".missing", 0, 0, 0, 0), IoError);
}

TEST_F(StudioTest, ExportWritesEveryFacePortraitAndWeights) {
  add_face(s, identity_presets(*s.kit)[1]);
  s.doc.portrait(2 * 53 + 1) += 0.4;
  requery(s);
  const std::string dir = (fs::temp_directory_path() / "mien_studio_export_test").string();
  fs::remove_all(dir);
  const auto files = export_all(s, dir);
  ASSERT_EQ(files.size(), 5u);  // two OBJs, their MTL, the SVG, the CSV
  EXPECT_EQ(fs::path(files[2]).filename(), kKitShownMtl);
  const Mesh a = read_obj(files[0]), b = read_obj(files[1]);
  EXPECT_EQ(a.V.rows(), s.kit->num_vertices());
  EXPECT_LT((a.V - s.poser->faces()[0].posed).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((b.V - s.poser->faces()[1].posed).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_NE(read_file(dir + "/portrait.svg").find("<svg"), std::string::npos);
  const Take t = read_livelink(dir + "/weights.csv");
  ASSERT_EQ(t.weights.rows(), 1);
  const Eigen::MatrixXd expect = arkit_from_ict(s.status.match.expression, s.db->weight_names);
  EXPECT_LT((t.weights - expect).cwiseAbs().maxCoeff(), 1e-4);
}

// A folder that cannot be made (a file where a folder of the path should be): one line naming
// it and why, not the standard library's "filesystem error: cannot create directories: … [path]",
// for the export and the animation export alike; nothing written.
TEST_F(StudioTest, ExportIntoAFolderThatCannotBeMadeSaysSoNamingIt) {
  const std::string dir = (fs::temp_directory_path() / "mien_studio_export_blocked").string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_file_atomic(dir + "/file", "not a folder");
  const auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("(nothing thrown)");
  };
  const std::string e1 = message([&] { export_all(s, dir + "/file/exp"); });
  EXPECT_EQ(e1, dir + "/file/exp: cannot create the folder (Not a directory)");
  set_key(s);
  const std::string e2 = message([&] { export_animation(s, dir + "/file/sub/anim.glb", {0}); });
  EXPECT_EQ(e2, dir + "/file/sub: cannot create the folder (Not a directory)");
  EXPECT_EQ(read_file(dir + "/file"), "not a folder");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

// Esc closes an open menu as it closes a dialog (it did not: ImGui closes popups on Esc only with
// keyboard navigation, and the File menu stayed open, taking the keys meant for the studio).
TEST_F(StudioTest, EscapeClosesAnOpenMenu) {
  const auto any_popup = [] { return ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel); };
  ASSERT_FALSE(any_popup());
  ui.click(s, Rect{8, 2, 24, 14});  // "File" on the menu bar
  ui.frame(s);
  ASSERT_TRUE(any_popup()) << "the File menu opens";
  EXPECT_TRUE(s.widgets.count("menu/export"));
  ui.key(s, 256);  // Escape
  EXPECT_FALSE(any_popup()) << "Esc closes it";
  EXPECT_FALSE(s.widgets.count("menu/export"));
}

TEST_F(StudioTest, ErrorsShowInADialogAndTheAppKeepsRunning) {
  const std::string bad = (fs::temp_directory_path() / "mien_studio_not_a_session.json").string();
  write_file_atomic(bad, "[1, 2, 3]");
  const Document keep = s.doc;
  guarded(s, [&] { open_session(s, bad); });
  ASSERT_NE(s.error.find(bad), std::string::npos) << s.error;
  ui.frame(s);
  EXPECT_TRUE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));
  EXPECT_TRUE(s.doc == keep);
  ImGui::GetIO().KeysDown[256] = true;  // Escape dismisses it
  ui.frame(s);
  ImGui::GetIO().KeysDown[256] = false;
  ui.frame(s);
  EXPECT_TRUE(s.error.empty());
  EXPECT_FALSE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));
  // The state report keeps the last error once it is dismissed (README: "the last notice and error").
  EXPECT_NE(state_json(s)["error"].get<std::string>().find(bad), std::string::npos) << state_json(s)["error"];
}

// The dialog said "Nothing was changed" under every error, also under a session opened without
// one of its faces, which had replaced the portrait and faces: it says so now, and Ctrl+Z does
// bring them back. An error that changed nothing still says that.
TEST_F(StudioTest, TheErrorDialogSaysNothingChangedOnlyWhenNothingDid) {
  const std::string dir = (fs::temp_directory_path() / ("mien_studio_outcome_" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  write_file_atomic(dir + "/not_session.json", "[1, 2, 3]");
  const Document before = s.doc;
  guarded(s, [&] { open_session(s, dir + "/not_session.json"); });
  ASSERT_FALSE(s.error.empty());
  EXPECT_TRUE(s.doc == before);
  EXPECT_NE(error_outcome_text(s).find("Nothing was changed"), std::string::npos) << error_outcome_text(s);
  EXPECT_EQ(state_json(s)["error_outcome"], error_outcome_text(s));
  s.error.clear();

  // A session of a moved portrait, the default face and a character whose mesh is gone.
  nlohmann::json j = session_json(s);
  j["portrait"][0] = j["portrait"][0].get<double>() + 0.5;
  j["faces"].push_back({{"name", "Gone"}, {"identity", j["faces"][0]["identity"]}, {"character", dir + "/gone.obj"}});
  write_file_atomic(dir + "/partial.json", j.dump());
  guarded(s, [&] { open_session(s, dir + "/partial.json"); });
  ASSERT_NE(s.error.find("opened without face 'Gone'"), std::string::npos) << s.error;
  ASSERT_FALSE(s.doc == before) << "the rest of the session is open";
  const std::string outcome = error_outcome_text(s);
  EXPECT_EQ(outcome.find("Nothing was changed"), std::string::npos) << outcome;
  EXPECT_NE(outcome.find("rest of the session was opened"), std::string::npos) << outcome;
  EXPECT_EQ(state_json(s)["error_outcome"], outcome);
  ui.frame(s);
  EXPECT_TRUE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));
  ASSERT_TRUE(undo(s));
  EXPECT_TRUE(s.doc.portrait == before.portrait && s.doc.faces == before.faces) << "what the dialog promises";
  // The next error that changes nothing says so again (the outcome is not left over).
  guarded(s, [&] { open_session(s, dir + "/not_session.json"); });
  EXPECT_NE(error_outcome_text(s).find("Nothing was changed"), std::string::npos) << error_outcome_text(s);
  fs::remove_all(dir);
}

// The trial's screenshots: at 1024x640 "Release region" and the timeline's interpolation menu
// were cut off at their panels' edges, and at every size the timeline's "0.00 s frame 0 | 0 keys"
// sat on its ruler. At each size every toolbar item lies inside its panel, above what the panel
// shows, overlapping no other item, and the panels end above the status line.
TEST_F(StudioTest, ToolbarsAndTimelineFitTheirPanelsAtSmallWindowSizes) {
  const ImVec2 keep = ImGui::GetIO().DisplaySize;
  for (const ImVec2 size : {ImVec2(1024, 640), ImVec2(1280, 800), ImVec2(900, 600)}) {
    ImGui::GetIO().DisplaySize = size;
    ui.frame(s);
    ui.frame(s);
    const std::string at = std::to_string(static_cast<int>(size.x)) + "x" + std::to_string(static_cast<int>(size.y));
    auto inside_above = [&](const std::vector<std::string>& items, const std::string& below) {
      ASSERT_TRUE(s.widgets.count(below)) << below << " at " << at;
      const Rect b = s.widgets.at(below);
      for (size_t i = 0; i < items.size(); ++i) {
        ASSERT_TRUE(s.widgets.count(items[i])) << items[i] << " at " << at;
        const Rect r = s.widgets.at(items[i]);
        EXPECT_GE(r.x, b.x - 0.5f) << items[i] << " starts left of " << below << " at " << at;
        EXPECT_LE(r.x + r.w, b.x + b.w + 0.5f) << items[i] << " is cut off at the right at " << at;
        EXPECT_LE(r.y + r.h, b.y + 0.5f) << items[i] << " overlaps " << below << " at " << at;
        for (size_t j = 0; j < i; ++j) {
          const Rect q = s.widgets.at(items[j]);
          const bool apart = r.x >= q.x + q.w - 0.5f || q.x >= r.x + r.w - 0.5f || r.y >= q.y + q.h - 0.5f ||
                             q.y >= r.y + r.h - 0.5f;
          EXPECT_TRUE(apart) << items[i] << " overlaps " << items[j] << " at " << at;
        }
      }
    };
    inside_above({"portrait/propagate", "portrait/scope", "portrait/similar", "portrait/symmetric", "portrait/nearest", "portrait/outline",
                  "portrait/reset", "portrait/release", "portrait/pin"},
                 "portrait/canvas");
    inside_above({"faces/add", "faces/wireframe", "faces/markers", "faces/deformer", "faces/solver", "faces/frame",
                  "faces/front"},
                 "faces/view");
    inside_above({"timeline/play", "timeline/setkey", "timeline/delete", "timeline/autokey", "timeline/loop",
                  "timeline/fps", "timeline/interp", "timeline/info"},
                 "timeline/track");
    // The faces view ends above the timeline, the timeline and the portrait above the status line.
    const Rect track = s.widgets.at("timeline/track"), status = s.widgets.at("status/line");
    EXPECT_LE(s.widgets.at("faces/view").y + s.widgets.at("faces/view").h, s.widgets.at("timeline/play").y + 0.5f) << at;
    EXPECT_LE(track.y + track.h, status.y + 0.5f) << "the timeline is cut by the status line at " << at;
    const Rect canvas = s.widgets.at("portrait/canvas");
    EXPECT_LE(canvas.y + canvas.h, status.y + 0.5f) << at;
    const Rect caption = s.widgets.at("portrait/caption");  // "0 selected, 0 pinned | propagation: region"
    EXPECT_LE(caption.x + caption.w, canvas.x + canvas.w) << "the canvas's caption is cut off at " << at;
    EXPECT_LE(status.y + status.h, size.y + 0.5f) << "the status line is cut at " << at;
  }
  ImGui::GetIO().DisplaySize = keep;
}

// --script mode prints an error and clears it so the script goes on; the state file (e2e checks)
// and the dialog (screenshots) still have it.
TEST_F(StudioTest, ScriptModeKeepsTheLastErrorForTheStateAndTheDialog) {
  s.error = "/tmp/x.json: not JSON";
  ui.frame(s);  // the dialog opens
  std::ostringstream err;
  print_script_error(s, err);
  EXPECT_EQ(err.str(), "mien-studio: /tmp/x.json: not JSON\n");
  EXPECT_TRUE(s.error.empty());
  EXPECT_EQ(state_json(s)["error"], "/tmp/x.json: not JSON");
  ui.frame(s);
  EXPECT_TRUE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));
  print_script_error(s, err);  // nothing new: nothing printed, the last error stays
  EXPECT_EQ(err.str(), "mien-studio: /tmp/x.json: not JSON\n");
  EXPECT_EQ(state_json(s)["error"], "/tmp/x.json: not JSON");
}

// The status line's notice is cut (from the left) only when it does not fit the rows the line
// reserves for it: whole at 1280 px, its end kept in a narrow window.
TEST_F(StudioTest, NoticeIsWholeWhenThereIsRoomAndCutFromTheLeftWhenNot) {
  notify(s, "fitted the portrait to the photo /usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg (68 landmarks)");
  ui.frame(s);  // fonts and the frame's state
  ImGui::NewFrame();
  EXPECT_EQ(status_message(s, 1260), s.notice) << "room enough at 1280 px: nothing cut";
  notify(s, "fitted the portrait to the photo /home/someone/pictures/2026/december/the-office-party/"
            "second-floor/portraits-for-the-studio/grace_hopper.jpg (68 landmarks, reprojection error 1.23 px)");
  EXPECT_EQ(status_message(s, 1260), s.notice);
  // Longer than the rows the line keeps for a far warning and a notice at 260 px: cut.
  std::string deep = "/home/someone/pictures";
  while (deep.size() < 400) deep += "/folder-" + std::to_string(deep.size());
  notify(s, "fitted the portrait to the photo " + deep + "/grace_hopper.jpg (68 landmarks, reprojection error 1.23 px)");
  const std::string narrow = status_message(s, 260);
  EXPECT_EQ(narrow.rfind("...", 0), 0u) << narrow;
  EXPECT_TRUE(narrow.ends_with("grace_hopper.jpg (68 landmarks, reprojection error 1.23 px)")) << narrow;
  EXPECT_GT(narrow.size(), 60u) << "as much as fits, not 60 characters: " << narrow;
  EXPECT_LE(ImGui::CalcTextSize(narrow.c_str(), nullptr, false, 260).y,
            status_line_height(s, 260) - ImGui::GetTextLineHeight() + 1) << "fits the rows the line reserves";
  ImGui::EndFrame();
}

// A notice says what an action did and clears after a few seconds (a failure after longer); the
// far-from-data warning stays as long as it is true; the same notice again shows afresh; a job's
// progress shows while the job runs. The state report keeps the last notice either way.
TEST_F(StudioTest, NoticesClearAfterAFewSecondsWhileTheFarWarningStaysWhileTrue) {
  double now = 1000;
  s.clock = [&now] { return now; };
  auto message = [&] {
    ui.frame(s);
    return status_message(s, 1260);
  };
  const std::string saved = "saved " + s.session_path;
  ui.key(s, 'S', true);  // Ctrl+S
  ASSERT_EQ(message(), saved);
  EXPECT_TRUE(s.widgets.count("status/notice"));
  now += kNoticeSeconds - 0.1;
  EXPECT_EQ(message(), saved) << "still within its seconds";
  now += 0.2;
  EXPECT_EQ(message(), "") << "gone after " << kNoticeSeconds << " s";
  EXPECT_FALSE(s.widgets.count("status/notice")) << "no empty row drawn for it";
  EXPECT_EQ(state_json(s)["notice"], saved) << "kept for the report";
  EXPECT_EQ(state_json(s)["notice_shown"], false);
  // The same notice again (saved twice) shows for its whole time again.
  ui.key(s, 'S', true);
  EXPECT_EQ(message(), saved);
  EXPECT_EQ(state_json(s)["notice_shown"], true);
  now += kNoticeSeconds - 0.1;
  EXPECT_EQ(message(), saved);
  // A warning (a face left out, a failure) is given longer to be read.
  notify(s, "character /gone.obj not found: left out", NoticeKind::Warning);
  now += kNoticeSeconds + 1;
  EXPECT_NE(message().find("left out"), std::string::npos);
  now += kWarningSeconds;
  EXPECT_EQ(message(), "");
  // A job's progress shows while it runs; with no job running it is not left behind.
  notify(s, "fitting head.obj ...", NoticeKind::Progress);
  now += 3600;
  EXPECT_EQ(message(), "") << "no job runs: no stale progress";
  // Far from the data: the warning stays for as long as the portrait is far, the notice of the
  // drag's neighbours beside it goes.
  s.selection = s.db->portrait_layout.in_region("lower_lip");
  s.drag.start_portrait = s.doc.portrait;
  move_selection(s, Eigen::Vector2d(0, -4.0));
  s.drag = Drag{};
  ASSERT_TRUE(s.status.match.far);
  notify(s, "saved /tmp/x.json");
  EXPECT_NE(message().find("saved /tmp/x.json"), std::string::npos);
  EXPECT_NE(message().find(far_warning(s)), std::string::npos) << message();
  now += 60;
  EXPECT_EQ(message(), far_warning(s)) << "a minute on, the warning alone";
  EXPECT_TRUE(s.widgets.count("status/far"));
  ui.key(s, 'Z', true);  // undo the drag: near the data again
  ASSERT_FALSE(s.status.match.far);
  now += 60;
  EXPECT_EQ(message(), "") << "the warning went with the far portrait";
}

// Escape closes the Add face menu (and adds nothing).
TEST_F(StudioTest, EscapeClosesTheAddFaceMenu) {
  ui.frame(s);
  ui.click(s, s.widgets.at("faces/add"));
  ui.frame(s);
  const auto any = ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel;
  ASSERT_TRUE(ImGui::IsPopupOpen("", any)) << "the menu opened";
  ui.key(s, 256);
  EXPECT_FALSE(ImGui::IsPopupOpen("", any)) << "Escape closed it";
  EXPECT_EQ(s.doc.faces.size(), 1u);
}

// A dropped file opens by what it is; one the studio does not open (a Live Link take, a
// database) is refused naming it and what the studio opens, not as "not JSON ... column 1", and
// changes nothing; a session saved under another extension still opens.
TEST_F(StudioTest, ADroppedFileOpensByWhatItIs) {
  const fs::path dir = fs::temp_directory_path() / "mien_studio_dropped";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string take = (dir / "take.csv").string();
  { std::ofstream(take) << "Timecode,BlendShapeCount,EyeBlinkLeft\n00:00:00:00.000,61,0.5\n"; }
  const std::string db = (dir / "mien.db").string();
  { std::ofstream(db, std::ios::binary) << std::string("MIENDB\0\1\2garbage", 16); }
  s.doc.portrait(2 * 53 + 1) += 0.3;
  requery(s);
  const Eigen::RowVectorXd before = s.doc.portrait;
  const size_t undo = s.undo_stack.size();
  for (const std::string& f : {take, db}) {
    try {
      open_dropped(s, f);
      ADD_FAILURE() << f << " opened";
    } catch (const InvalidInput& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(f), std::string::npos) << m;
      EXPECT_NE(m.find("not a file the studio opens"), std::string::npos) << m;
      EXPECT_EQ(m.find("JSON ("), std::string::npos) << "no parser's complaint: " << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
      EXPECT_EQ(m.find("mien animate") != std::string::npos, f == take) << m;
    }
    EXPECT_EQ(s.doc.portrait, before);
    EXPECT_EQ(s.undo_stack.size(), undo);
  }
  EXPECT_THROW(open_dropped(s, (dir / "gone.xyz").string()), IoError);
  // A session under another name opens (by its first character).
  const std::string other = (dir / "pose.session").string();
  save_session(s, other);
  reset_to_neutral(s);
  ASSERT_NE(s.doc.portrait, before);
  open_dropped(s, other);
  EXPECT_EQ(s.doc.portrait, before);
  EXPECT_NE(s.notice.find(other), std::string::npos) << s.notice;
  fs::remove_all(dir);
}
