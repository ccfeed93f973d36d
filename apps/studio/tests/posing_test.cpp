// Posing that does what the user means (issue 9), through the real panels under a null ImGui
// context: pins, one-sided and mirrored edits, the far warning, the ghost, the library's
// placement, and the studio's own defects (camera jump, layout at 1280 px, export, dialogs).
#include <gtest/gtest.h>
#include <imgui.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "key_hold.h"
#include "mien/anim/export.h"
#include "mien/core/errors.h"
#include "mien/draw/draw.h"
#include "mien/io/file.h"
#include "mien/io/obj.h"
#include "mien/poser/handles.h"
#include "session.h"
#include "studio_fixture.h"

namespace fs = std::filesystem;
using namespace mien;
using namespace mien::studio;
using namespace mien::studio::testing;

namespace {

double arkit(const AppState& s, const std::string& name) { return arkit_weights(s).at(name); }

// Millimetres per screen pixel of the portrait panel.
double mm_per_px(const AppState& s) { return 10.0 / s.view.scale; }

}  // namespace

TEST_F(StudioTest, PinsHoldThroughLaterDragsAndAreReleased) {
  ASSERT_TRUE(s.doc.toggles.propagation);
  if (s.db->propagation.empty()) GTEST_SKIP() << "database without a propagation model";
  const int corner = point_named(*s.db, "lip_outer_corner_left");
  const int inner = point_named(*s.db, "lip_inner_corner_left");  // the corner's other point: one handle
  const int upper = point_named(*s.db, "lip_outer_upper_5");  // same region (upper_lip)
  auto sorted = [](std::vector<int> v) { std::sort(v.begin(), v.end()); return v; };
  ui.drag_point(s, corner, 8, -10);
  EXPECT_EQ(s.doc.pinned, sorted({corner, inner})) << "a corner is placed as one handle";
  const Eigen::RowVector2d placed = s.doc.portrait.segment<2>(2 * corner);
  // A later drag in the same region propagates over the lip, but the corner stays where it was put.
  const Eigen::RowVectorXd before = s.doc.portrait;
  ui.drag_point(s, upper, 0, -12);
  EXPECT_EQ(s.doc.portrait.segment<2>(2 * corner), placed);
  double others = 0;
  for (int i : s.db->portrait_layout.in_region("upper_lip"))
    if (i != corner && i != inner && i != upper) others = std::max(others, (s.doc.portrait - before).segment<2>(2 * i).norm());
  EXPECT_GT(others, 1e-3) << "the second drag still propagates to the unpinned points";
  EXPECT_EQ(s.doc.pinned, sorted({corner, inner, upper}));

  // Right-click on a pinned corner releases its handle, both points, alone (one undo step).

  const size_t undo_depth = s.undo_stack.size();
  const Eigen::Vector2d pc = point_on_screen(s, corner);
  ui.mouse(s, pc.x(), pc.y(), false);
  ui.button(s, pc.x(), pc.y(), 1, true);
  ui.button(s, pc.x(), pc.y(), 1, false);
  EXPECT_EQ(s.doc.pinned, std::vector<int>{upper});
  EXPECT_EQ(s.undo_stack.size(), undo_depth + 1);
  ui.key(s, 'Z', true, false);
  EXPECT_EQ(s.doc.pinned.size(), 3u) << "undo brings the pins back";

  // "Release region": the selected point's whole region.
  s.selection = {corner};
  ui.frame(s);
  ui.click(s, s.widgets.at("portrait/release"));
  EXPECT_TRUE(s.doc.pinned.empty()) << "the corner's and the upper lip's pins are upper-lip points";
  ui.key(s, 'Z', true, false);
  EXPECT_EQ(s.doc.pinned.size(), 3u);

  // Reset: the neutral portrait and no pin.
  ui.click(s, s.widgets.at("portrait/reset"));
  EXPECT_TRUE(s.doc.pinned.empty());
  EXPECT_EQ(s.doc.portrait, s.db->neutral_portrait);
}

// "Pin region" (the study's seventeenth round): an upper lip finished with points the user never
// placed was re-predicted by each later lower-lip drag (the lower lip's link to the upper lip).
// Pinned, every upper-lip point stays exactly where it was; undo and Release region free it again.
TEST_F(StudioTest, PinRegionHoldsAFinishedLipThroughLaterDrags) {
  if (s.db->propagation.empty()) GTEST_SKIP() << "database without a propagation model";
  const std::vector<int> upper = s.db->portrait_layout.in_region("upper_lip");
  const int up = point_named(*s.db, "lip_outer_upper_3");
  const int low = point_named(*s.db, "lip_outer_lower_3");
  ASSERT_TRUE(std::find(upper.begin(), upper.end(), up) != upper.end());
  ui.drag_point(s, up, 0, -10);  // the upper lip: one point placed, the rest propagated
  ASSERT_EQ(s.doc.pinned, std::vector<int>{up});
  const Eigen::RowVectorXd finished = s.doc.portrait;
  auto upper_moved = [&] {
    double m = 0;
    for (int p : upper) m = std::max(m, (s.doc.portrait - finished).segment<2>(2 * p).norm());
    return m;
  };
  // Without the pin the lower lip's drag moves the upper lip's unplaced points.
  ui.drag_point(s, low, 0, 30);
  ASSERT_GT(upper_moved(), 1e-3) << "the lower lip's drag no longer moves the upper lip: the test shows nothing";
  ASSERT_TRUE(undo(s));
  ASSERT_EQ(s.doc.portrait, finished);

  // Pin region: the selected point's whole region, where it is, one undo step.
  s.selection = {up};
  ui.frame(s);
  const size_t depth = s.undo_stack.size();
  ui.click(s, s.widgets.at("portrait/pin"));
  EXPECT_EQ(s.undo_stack.size(), depth + 1);
  EXPECT_EQ(s.doc.portrait, finished) << "pinning moved a point";
  for (int p : upper) {
    EXPECT_TRUE(std::binary_search(s.doc.pinned.begin(), s.doc.pinned.end(), p)) << p;
    for (int h : handle_of(s.db->portrait_layout, p))  // a corner pinned as one handle
      EXPECT_TRUE(std::binary_search(s.doc.pinned.begin(), s.doc.pinned.end(), h)) << h;
  }
  EXPECT_NE(s.notice.find("pinned"), std::string::npos) << s.notice;
  EXPECT_NE(s.notice.find("Release region"), std::string::npos) << s.notice;
  const std::vector<int> pinned = s.doc.pinned;
  ui.click(s, s.widgets.at("portrait/pin"));  // all pinned already: no step
  EXPECT_EQ(s.undo_stack.size(), depth + 1);

  // The same lower-lip drag: the lower lip moves, every upper-lip point stays exactly.
  ui.drag_point(s, low, 0, 30);
  EXPECT_GT((s.doc.portrait - finished).segment<2>(2 * low).norm(), 1e-3);
  for (int p : upper) EXPECT_EQ(s.doc.portrait.segment<2>(2 * p), finished.segment<2>(2 * p)) << p;

  // Undo (the drag, then the pin) releases them; redone, Release region releases them.
  ASSERT_TRUE(undo(s));
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc.pinned, std::vector<int>{up});
  ASSERT_TRUE(redo(s));
  EXPECT_EQ(s.doc.pinned, pinned);
  s.selection = {up};
  ui.frame(s);
  ui.click(s, s.widgets.at("portrait/release"));
  for (int p : upper) EXPECT_FALSE(std::binary_search(s.doc.pinned.begin(), s.doc.pinned.end(), p)) << p;
  ui.drag_point(s, low, 0, 30);
  EXPECT_GT(upper_moved(), 1e-3) << "released, the upper lip follows the lower lip's drag again";
}

// A release frees a point for later drags; it does not take the edit back. Released by a
// right-click, one raised brow was re-solved as an ordinary point against the mostly symmetric
// data and the face raised both brows (browOuterUpRight 0.04 -> 0.23) while the portrait still
// showed one: the point stays deliberate while it is where the user put it.
TEST_F(StudioTest, ReleasingAPinKeepsTheFaceTheUserDrew) {
  const double px = 1.0 / mm_per_px(s);
  const int brow = point_named(*s.db, "brow_left_upper_2");
  ui.drag_point(s, brow, 0, -3 * px);
  ASSERT_EQ(s.doc.pinned, std::vector<int>{brow});
  const Eigen::VectorXd pinned_weights = s.status.match.expression;
  const double bl = arkit(s, "browOuterUpLeft"), br = arkit(s, "browOuterUpRight");
  ASSERT_LT(br, 0.5 * bl) << "one brow raised";
  const Eigen::Vector2d pb = point_on_screen(s, brow);
  ui.mouse(s, pb.x(), pb.y(), false);
  ui.button(s, pb.x(), pb.y(), 1, true);
  ui.button(s, pb.x(), pb.y(), 1, false);
  ASSERT_TRUE(s.doc.pinned.empty()) << "released";
  EXPECT_LT((s.status.match.expression - pinned_weights).cwiseAbs().maxCoeff(), 1e-9)
      << "the release changed the face: browOuterUp " << arkit(s, "browOuterUpLeft") << " / "
      << arkit(s, "browOuterUpRight");
  // Free now: a later drag in its region propagates over it, and once moved it is no longer the
  // user's placement (the drag's own point is).
  const Eigen::RowVectorXd before = s.doc.portrait;
  ui.drag_point(s, point_named(*s.db, "brow_left_upper_0"), 0, -3 * px);
  EXPECT_GT((s.doc.portrait - before).segment<2>(2 * brow).norm(), 1e-4) << "the released point follows propagation";
  EXPECT_EQ(placed_points(s), std::vector<int>{point_named(*s.db, "brow_left_upper_0")});
  // Undo brings the release back (the point where it was, pinned again after one more undo).
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(placed_points(s), std::vector<int>{brow});
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc.pinned, std::vector<int>{brow});
  ASSERT_TRUE(redo(s));  // released again, where it was
  EXPECT_EQ(placed_points(s), std::vector<int>{brow});
  // A session keeps it: reopened, the same face.
  const Document saved = save_and_reopen(s);
  EXPECT_EQ(s.doc, saved);
  EXPECT_LT((s.status.match.expression - pinned_weights).cwiseAbs().maxCoeff(), 1e-9) << "reopened, another face";
  for (const auto& [field, value] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"released[0]", nlohmann::json::array({{brow, 0.1}})}, {"9999", nlohmann::json::array({{9999, 0.1, 0.2}})}}) {
    nlohmann::json j = session_json(s);
    j["released"] = value;
    expect_session_refused(s, j, "mien_studio_bad_released.json", field);
  }
  EXPECT_EQ(s.doc, saved) << "a refused session leaves the document as it was";
  s.selection.clear();
  ui.frame(s);
  // Reset forgets it.
  ui.click(s, s.widgets.at("portrait/reset"));
  EXPECT_TRUE(placed_points(s).empty());
}

// What propagation moved is part of what the solver weighs (predicted points: the local prior,
// the jaw pair's joint motion), so it belongs to the document: a lower lip dragged with
// propagation on was re-solved 0.28 cm differently on the face once its session was reopened
// (the predicted points were forgotten), and undo to an earlier drag kept a later one's.
TEST_F(StudioTest, WhatPropagationMovedIsUndoneAndSavedWithTheDocument) {
  ASSERT_TRUE(s.doc.toggles.propagation);
  if (s.db->propagation.empty()) GTEST_SKIP() << "database without a propagation model";
  const double px = 1.0 / mm_per_px(s);
  ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 30);
  ASSERT_FALSE(predicted_points(s).empty()) << "the drag propagated";
  const Eigen::VectorXd after_lip = s.status.match.expression;
  const Document lip_doc = s.doc;
  ui.drag_point(s, point_named(*s.db, "brow_left_upper_2"), 0, -3 * px);
  const Eigen::VectorXd after_brow = s.status.match.expression;
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc, lip_doc);
  EXPECT_LT((s.status.match.expression - after_lip).cwiseAbs().maxCoeff(), 1e-12) << "undo, another face";
  ASSERT_TRUE(redo(s));
  EXPECT_LT((s.status.match.expression - after_brow).cwiseAbs().maxCoeff(), 1e-12) << "redo, another face";
  const Document saved = save_and_reopen(s);
  EXPECT_EQ(s.doc, saved);
  EXPECT_LT((s.status.match.expression - after_brow).cwiseAbs().maxCoeff(), 1e-12) << "reopened, another face";
  nlohmann::json j = session_json(s);
  j["predicted"] = nlohmann::json::array({{0, 0.1}});
  expect_session_refused(s, j, "mien_studio_bad_predicted.json", "predicted[0]");
  EXPECT_EQ(s.doc, saved) << "a refused session leaves the document as it was";
}

// A corner dragged past the panel's edge (into the 3D view) landed off the paper, out of reach:
// only undo brought it back. It stops at the edge, and the drag still moves it that far.
TEST_F(StudioTest, APointDraggedPastThePaperStopsAtItsEdge) {
  const Rect c = s.widgets.at("portrait/canvas");
  for (bool symmetric : {false, true}) {
    Toggles t = s.doc.toggles;
    t.symmetric = symmetric;
    set_toggles(s, t);
    const int corner = point_named(*s.db, "lip_outer_corner_left");
    const Eigen::Vector2d p = point_on_screen(s, corner);
    ui.drag_point(s, corner, c.x + c.w + 400 - p.x(), 30, 8);  // far right, a little down
    const Eigen::Vector2d q = point_on_screen(s, corner);
    EXPECT_LE(q.x(), c.x + c.w - 5.9) << "symmetric " << symmetric << ": on the paper";
    EXPECT_NEAR(q.y(), p.y() + 30, 1e-6) << "the other direction is the drag's";
    if (!symmetric) {
      EXPECT_GT(q.x(), c.x + c.w - 6.1) << "as far as the paper goes";
    } else {  // the mirror corner moves left as far: whichever reaches its edge first stops both
      const Eigen::Vector2d m = point_on_screen(s, point_named(*s.db, "lip_outer_corner_right"));
      EXPECT_GE(m.x(), c.x + 5.9);
      EXPECT_TRUE(q.x() > c.x + c.w - 6.1 || m.x() < c.x + 6.1) << q.x() << " " << m.x();
    }
    // Inside the paper a drag is the mouse's, to the pixel.
    ui.click(s, s.widgets.at("portrait/reset"));
    const Eigen::Vector2d p2 = point_on_screen(s, corner);
    ui.drag_point(s, corner, 20, -15);
    EXPECT_LT((point_on_screen(s, corner) - (p2 + Eigen::Vector2d(20, -15))).norm(), 1e-6);
    ui.click(s, s.widgets.at("portrait/reset"));
  }
}

TEST_F(StudioTest, PinsRoundTripThroughSessions) {
  ui.drag_point(s, point_named(*s.db, "brow_left_upper_1"), 0, -8);
  ASSERT_FALSE(s.doc.pinned.empty());
  const Document saved = save_and_reopen(s);
  EXPECT_EQ(s.doc.pinned, saved.pinned);
  nlohmann::json j = session_json(s);
  j["pinned"] = {3, 9999};
  expect_session_refused(s, j, "mien_studio_bad_pins.json", "pinned[1]");
}

// A smirk: the left mouth corner up and out 4 mm, Symmetric off, then on.
TEST_F(StudioTest, SymmetricOffGivesAOneSidedSmirkAndOnMovesTheMirror) {
  const int corner = point_named(*s.db, "lip_outer_corner_left");
  const int mirror = s.db->portrait_layout.points[corner].mirror;
  const double px = 4.0 / mm_per_px(s) / std::sqrt(2.0);
  ui.drag_point(s, corner, px, -px);
  const double L = arkit(s, "mouthSmileLeft"), R = arkit(s, "mouthSmileRight");
  // 4 mm gives about 0.19 on its side and 0 on the other (propagation on, region scope).
  EXPECT_GT(L, 0.15) << "the smirk smiles on its side";
  EXPECT_LT(R, 0.5 * L) << "and not on the other (Symmetric off)";
  EXPECT_EQ(s.doc.portrait.segment<2>(2 * mirror), s.db->neutral_portrait.segment<2>(2 * mirror));

  ui.click(s, s.widgets.at("portrait/reset"));
  ASSERT_EQ(s.doc.portrait, s.db->neutral_portrait);
  Toggles t = s.doc.toggles;
  t.symmetric = true;
  set_toggles(s, t);
  ui.drag_point(s, corner, px, -px);
  const Eigen::RowVector2d dl = (s.doc.portrait - s.db->neutral_portrait).segment<2>(2 * corner);
  const Eigen::RowVector2d dr = (s.doc.portrait - s.db->neutral_portrait).segment<2>(2 * mirror);
  EXPECT_NEAR(dr.x(), -dl.x(), 1e-9) << "the mirror point moves mirrored";
  EXPECT_NEAR(dr.y(), dl.y(), 1e-9);
  const double L2 = arkit(s, "mouthSmileLeft"), R2 = arkit(s, "mouthSmileRight");
  EXPECT_GT(std::min(L2, R2), 0.2);
  EXPECT_LT(std::abs(L2 - R2), 0.25 * std::max(L2, R2)) << "a symmetric edit smiles on both sides";
  std::vector<int> both = {corner, mirror, point_named(*s.db, "lip_inner_corner_left"),
                           point_named(*s.db, "lip_inner_corner_right")};  // each corner one handle
  std::sort(both.begin(), both.end());
  EXPECT_EQ(s.doc.pinned, both);
}

// Issue 9: "a 6-pixel nudge of one brow point wipes out a smile made before".
TEST_F(StudioTest, ABrowNudgeKeepsTheSmile) {
  Toggles t = s.doc.toggles;
  t.symmetric = true;
  set_toggles(s, t);
  const double px = 4.0 / mm_per_px(s) / std::sqrt(2.0);
  ui.drag_point(s, point_named(*s.db, "lip_outer_corner_left"), px, -px);
  const double L = arkit(s, "mouthSmileLeft"), R = arkit(s, "mouthSmileRight");
  ASSERT_GT(std::min(L, R), 0.2) << "the smile";
  t.symmetric = false;
  set_toggles(s, t);
  ui.drag_point(s, point_named(*s.db, "brow_left_upper_1"), 0, -6);
  // Within 0.1 of a weight (10% of its range): a brow edit may shift the solve's balance a
  // little, but the failure took the smile from 0.9 to 0.
  EXPECT_NEAR(arkit(s, "mouthSmileLeft"), L, 0.1);
  EXPECT_NEAR(arkit(s, "mouthSmileRight"), R, 0.1);
}

// Issue 9, "a pinned mouth stays as it was posed": a smile, the mouth pinned (Pin region), then a
// brow raised. The solve holds the pinned regions' face (Toggles::hold_pinned, the solver's
// FaceHold) at the face shown when they were pinned: the mouth's skin (the face-region vertices
// within 1 cm of a lip point) moves less at the pin and at the brow raise than with the hold off,
// and the brow reaches as far. Undo, redo and a reopened session solve the same face.
// A new user's pass (tidy21): a library mouth is pinned, not held, and Pin region on it said
// "every point of the selected regions is already pinned" and held nothing, though a library
// part over a held region ends its hold and "Pin region again holds the new face". Now it holds
// the face shown, one undo step, no point moved; a second click has nothing left to hold.
TEST_F(StudioTest, PinRegionHoldsALibraryPartItsClickPinned) {
  ASSERT_TRUE(s.doc.toggles.hold_pinned);
  ui.click(s, s.widgets.at("library/mouth/3"));
  const std::vector<int> upper = s.db->portrait_layout.in_region("upper_lip");
  for (int p : upper) ASSERT_TRUE(std::binary_search(s.doc.pinned.begin(), s.doc.pinned.end(), p)) << p;
  auto held = [&](const char* region) {
    return std::any_of(s.doc.held.begin(), s.doc.held.end(), [&](const HeldRegion& h) { return h.region == region; });
  };
  ASSERT_FALSE(held("upper_lip")) << "a library part is pinned, not held";
  s.selection = {upper.at(0)};
  ui.frame(s);
  const Document before = s.doc;
  const Eigen::VectorXd shown = s.status.match.expression.transpose();
  const size_t depth = s.undo_stack.size();
  ui.click(s, s.widgets.at("portrait/pin"));
  EXPECT_EQ(s.undo_stack.size(), depth + 1);
  EXPECT_TRUE(held("upper_lip"));
  EXPECT_EQ(s.doc.portrait, before.portrait) << "no point moved";
  EXPECT_EQ(s.doc.pinned, before.pinned);
  EXPECT_NE(s.notice.find("now held at the face shown"), std::string::npos) << s.notice;
  for (const HeldRegion& h : s.doc.held) {
    if (h.region == "upper_lip") {
      EXPECT_EQ(h.weights, shown) << "held at the face the user saw";
    }
  }
  ui.click(s, s.widgets.at("portrait/pin"));
  EXPECT_EQ(s.undo_stack.size(), depth + 1) << "nothing more to hold: no step";
  EXPECT_EQ(s.notice, "every point of the selected regions is already pinned");
  ASSERT_TRUE(undo(s));
  EXPECT_TRUE(s.doc.held == before.held) << "undone, the library mouth is unheld again";
}

TEST_F(StudioTest, APinnedMouthKeepsItsFaceWhileABrowIsRaised) {
  ASSERT_TRUE(s.doc.toggles.hold_pinned) << "on by default";
  Toggles t = s.doc.toggles;
  t.symmetric = true;
  set_toggles(s, t);
  const double px = 4.0 / mm_per_px(s) / std::sqrt(2.0);
  ui.drag_point(s, point_named(*s.db, "lip_outer_corner_left"), px, -px);
  ASSERT_GT(std::min(arkit(s, "mouthSmileLeft"), arkit(s, "mouthSmileRight")), 0.2) << "the smile";
  t.symmetric = false;
  set_toggles(s, t);
  ASSERT_TRUE(s.doc.held.empty()) << "only the corners are pinned";
  const Document smiled = s.doc;
  const Eigen::MatrixXd smile = s.poser->faces()[0].posed;

  const Eigen::MatrixXd& rest = s.kit->neutral().V;
  std::vector<int> mouth;
  for (int v = 0; v < s.kit->face_region_size(); ++v)
    for (const char* r : {"upper_lip", "lower_lip"})
      for (int p : s.db->portrait_layout.in_region(r))
        if ((rest.row(v) - rest.row(s.db->portrait_layout.points[p].vertex)).norm() <= 1.0 &&
            (mouth.empty() || mouth.back() != v))
          mouth.push_back(v);
  ASSERT_GT(mouth.size(), 50u);
  auto mouth_moved_mm = [&](const Eigen::MatrixXd& from) {
    double m = 0;
    for (int v : mouth) m += (s.poser->faces()[0].posed.row(v) - from.row(v)).norm();
    return 10 * m / mouth.size();
  };
  const std::vector<int> brow = s.db->portrait_layout.in_region("left_brow");
  const int brow_point = point_named(*s.db, "brow_left_upper_3");
  struct Run {
    double pin_mm, raise_mm, brow_gap_mm;
    Eigen::RowVectorXd w;
  };
  // Pin region on the mouth, then the brow's middle point raised 8 px: how far the mouth moves at
  // each, and the brow's mean distance from the ghost (the posed face's own portrait, mm).
  auto pin_and_raise = [&] {
    Run r;
    s.selection = {point_named(*s.db, "lip_outer_upper_3"), point_named(*s.db, "lip_outer_lower_3")};
    ui.frame(s);
    ui.click(s, s.widgets.at("portrait/pin"));
    r.pin_mm = mouth_moved_mm(smile);
    const Eigen::MatrixXd pinned = s.poser->faces()[0].posed;
    ui.drag_point(s, brow_point, 0, -8);
    r.raise_mm = mouth_moved_mm(pinned);
    double gap = 0;
    for (int p : brow) gap += (s.status.own_portrait - s.doc.portrait).segment<2>(2 * p).norm();
    r.brow_gap_mm = 10 * gap / brow.size();
    r.w = s.status.match.expression;
    return r;
  };
  const Run held = pin_and_raise();
  std::vector<std::string> regions;
  for (const HeldRegion& h : s.doc.held) regions.push_back(h.region);
  std::sort(regions.begin(), regions.end());
  EXPECT_EQ(regions, (std::vector<std::string>{"lower_lip", "upper_lip"}));
  EXPECT_FALSE(face_hold(s).empty());
  ASSERT_TRUE(undo(s) && undo(s));
  ASSERT_TRUE(s.doc == smiled);
  EXPECT_EQ(s.poser->faces()[0].posed, smile);
  t.hold_pinned = false;
  set_toggles(s, t);
  const Run free = pin_and_raise();
  std::printf("mouth moved at the pin %.3f mm held, %.3f free; at the raise %.3f held, %.3f free; "
              "brow off its ghost %.3f held, %.3f free\n",
              held.pin_mm, free.pin_mm, held.raise_mm, free.raise_mm, held.brow_gap_mm, free.brow_gap_mm);
  EXPECT_LT(held.pin_mm, free.pin_mm) << "held, the pin keeps the mouth as it was posed";
  EXPECT_LT(held.raise_mm, free.raise_mm) << "held, the brow raise keeps the mouth";
  EXPECT_LE(held.brow_gap_mm, free.brow_gap_mm + 0.05) << "the brow reaches as far with the hold";

  // The hold on again (undone): the same edits solve the same face, undone and redone, reopened.
  ASSERT_TRUE(undo(s) && undo(s) && undo(s));
  ASSERT_TRUE(s.doc.toggles.hold_pinned);
  EXPECT_EQ(pin_and_raise().w, held.w);
  ASSERT_TRUE(undo(s) && redo(s));
  EXPECT_EQ(s.status.match.expression, held.w);
  const Document saved = save_and_reopen(s);
  EXPECT_TRUE(s.doc.held == saved.held);
  EXPECT_EQ(s.status.match.expression, held.w);

  // A point of a held region dragged: held anew where the drag left it, at the face its own hold
  // gives (the settled fixed point: held again, it solves the same). Released, a region holds its
  // face while its points stay where they were (as the solver still counts them placed): a
  // release takes nothing back. Moved then, or Reset, it holds no more.
  const int low = point_named(*s.db, "lip_outer_lower_3");
  ui.drag_point(s, low, 0, 6);
  EXPECT_FALSE(std::any_of(s.doc.held.begin(), s.doc.held.end(), [](const HeldRegion& h) { return h.region == "lower_lip"; }))
      << "a point of it dragged, a region holds no more (until pinned again)";
  ASSERT_TRUE(undo(s));
  s.selection = {point_named(*s.db, "lip_outer_upper_3")};
  ui.frame(s);
  const Eigen::RowVectorXd before_release = s.status.match.expression;
  ui.click(s, s.widgets.at("portrait/release"));
  EXPECT_EQ(s.status.match.expression, before_release) << "the release keeps the face";
  auto upper_held = [&] {
    return std::any_of(s.doc.held.begin(), s.doc.held.end(), [](const HeldRegion& h) { return h.region == "upper_lip"; });
  };
  EXPECT_TRUE(upper_held());
  ui.drag_point(s, point_named(*s.db, "lip_outer_upper_3"), 0, -4);
  EXPECT_FALSE(upper_held()) << "moved, a released region holds no more";
  reset_to_neutral(s);
  EXPECT_TRUE(s.doc.held.empty());
  EXPECT_TRUE(face_hold(s).empty());

  // A session's held region is checked against the layout and the kit.
  nlohmann::json j = session_json(s);
  j["held"] = {{{"region", "chin"}, {"at", {0.0, 0.0}}, {"weights", std::vector<double>(s.kit->num_expressions(), 0.0)}}};
  expect_session_refused(s, j, "mien_studio_bad_held.json", "chin");
  j["held"] = {{{"region", "left_brow"}, {"at", {0.0, 0.0}}, {"weights", {0.5}}}};
  expect_session_refused(s, j, "mien_studio_bad_held2.json", "left_brow");
}

TEST_F(StudioTest, PastTheDataTheStatusSaysTheSolveFollowsThePortrait) {
  add_face(s, identity_presets(*s.kit)[1]);
  add_face(s, identity_presets(*s.kit)[2]);
  ui.frame(s);
  EXPECT_EQ(far_warning(s), "");
  // The lower lip dragged far down: past anything captured.
  s.selection = s.db->portrait_layout.in_region("lower_lip");
  s.drag.start_portrait = s.doc.portrait;
  move_selection(s, Eigen::Vector2d(0, -4.0));
  s.drag = Drag{};
  ASSERT_TRUE(s.status.match.far);
  EXPECT_NE(far_warning(s).find("follows the portrait"), std::string::npos) << far_warning(s);
  ui.frame(s);
  ui.frame(s);
  ASSERT_TRUE(s.widgets.count("status/far"));
  const Rect w = s.widgets.at("status/far");
  const ImVec2 d = ImGui::GetIO().DisplaySize;
  EXPECT_LE(w.x + w.w, d.x) << "the warning is not cut off at the right with 3 faces";
  EXPECT_LE(w.y + w.h, d.y) << "nor below the window";
  EXPECT_GT(w.h, 0);
  // Every item of the status line lies inside the window.
  for (const auto& [k, r] : s.widgets)
    if (k.starts_with("status/")) {
      EXPECT_LE(r.x + r.w, d.x + 0.5f) << k;
    }
  // The panels keep their size whether the warning shows or not (the portrait never rescales).
  const double scale = s.view.scale;
  ui.click(s, s.widgets.at("portrait/reset"));
  ui.frame(s);
  EXPECT_FALSE(s.status.match.far);
  EXPECT_EQ(s.view.scale, scale);
}

// The ghost is the posed default face's own portrait: each portrait point is the frontal
// projection of its layout vertex, so it can be read off the posed mesh directly.
TEST_F(StudioTest, TheGhostIsThePosedFacesOwnPortrait) {
  ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 25);
  const Eigen::MatrixXd& V = s.poser->faces()[0].posed;
  const int P = s.db->num_points();
  ASSERT_EQ(s.status.own_portrait.size(), 2 * P);
  // The posed mesh comes from the int16 blendshape sum: within its rounding bound for the
  // solved weights, plus float rounding.
  const ExpressionDeltas& x = *s.poser->faces()[0].rig->expressions;
  const double tol = x.sum_error_bound(s.status.match.expression.transpose()) + 1e-6;
  EXPECT_LT(tol, 1e-3) << "the bound itself is ten micrometres or less";
  double mean = 0;
  for (int i = 0; i < P; ++i) {
    const int v = s.db->portrait_layout.points[i].vertex;
    EXPECT_NEAR(s.status.own_portrait(2 * i), V(v, 0), tol) << "point " << i;
    EXPECT_NEAR(s.status.own_portrait(2 * i + 1), V(v, 1), tol) << "point " << i;
    mean += (Eigen::Vector2d(V(v, 0), V(v, 1)) - s.doc.portrait.segment<2>(2 * i).transpose()).norm();
  }
  EXPECT_NEAR(s.status.own_distance_mm, 10 * mean / P, 10 * tol);
  ASSERT_TRUE(s.widgets.count("status/ghost"));
}

TEST_F(StudioTest, LibraryClicksKeepThePartsApartAndTheFaceFollows) {
  if (s.db->library.empty()) GTEST_SKIP() << "database without a component library";
  const auto& lay = s.db->portrait_layout;
  auto ys = [&](const std::string& region, bool top) {
    double y = top ? -1e9 : 1e9;
    for (int i : lay.in_region(region)) y = top ? std::max(y, s.doc.portrait(2 * i + 1)) : std::min(y, s.doc.portrait(2 * i + 1));
    return y;
  };
  for (size_t c = 0; c < s.db->library.categories.size(); ++c) {
    const auto& cat = s.db->library.categories[c];
    for (int j = 0; j < cat.centres.rows(); ++j) {
      ui.click(s, s.widgets.at("library/" + cat.name + "/" + std::to_string(j)));
      const std::string what = cat.name + "/" + std::to_string(j);
      EXPECT_LT(ys("upper_lip", true), ys("nose", false)) << what << ": the mouth stays below the nose";
      for (const char* side : {"left", "right"}) {
        const std::string e = std::string(side) + "_eye", b = std::string(side) + "_brow";
        EXPECT_LT(ys(e, true), ys(b, false)) << what << ": the " << e << " does not overlap its brow";
        EXPECT_GT(ys(e, false), ys("nose", false)) << what << ": the " << e << " stays above the nose's base";
      }
      EXPECT_EQ(s.doc.pinned, cat.points) << what;
      // Issue 9: the 3D face takes on what the component shows: its own portrait (the ghost)
      // within 1 mm (mean) of the assembled one (measured: 0.07-0.54 mm over the 30 components).
      EXPECT_LT(s.status.own_distance_mm, 1.0) << what;
      ui.click(s, s.widgets.at("portrait/reset"));
    }
  }
}

// §7: a drag that starts as the cursor enters the 3D view made the camera jump (the frame's
// MouseDelta held the whole way from the portrait).
TEST_F(StudioTest, TheCameraDoesNotJumpWhenADragStartsAsTheCursorEntersTheView) {
  const Camera before = s.camera;
  const Eigen::Vector2d p = point_on_screen(s, point_named(*s.db, "nose_bridge_3"));
  ui.mouse(s, p.x(), p.y(), false);
  const Rect v = s.widgets.at("faces/view");
  ui.mouse(s, v.x + v.w / 2, v.y + v.h / 2, true);  // moved in and pressed in one frame
  EXPECT_EQ(s.camera.yaw, before.yaw);
  EXPECT_EQ(s.camera.pitch, before.pitch);
  ui.mouse(s, v.x + v.w / 2 + 10, v.y + v.h / 2, true);  // then a real 10-pixel orbit
  EXPECT_NEAR(s.camera.yaw, before.yaw - 10 * 0.008f, 1e-5);
  ui.mouse(s, v.x + v.w / 2 + 10, v.y + v.h / 2, false);
  ui.click(s, s.widgets.at("faces/front"));
  EXPECT_EQ(s.camera.yaw, 0.0f);
  EXPECT_EQ(s.camera.pitch, 0.0f);
}

TEST_F(StudioTest, ToolbarsFitAt1280Pixels) {
  ASSERT_EQ(ImGui::GetIO().DisplaySize.x, 1280);
  const Rect view = s.widgets.at("faces/view");
  for (const char* k : {"faces/frame", "faces/front", "faces/solver", "faces/deformer"}) {
    ASSERT_TRUE(s.widgets.count(k)) << k;
    const Rect r = s.widgets.at(k);
    EXPECT_LE(r.x + r.w, view.x + view.w + 0.5f) << k << " is cut off";
    EXPECT_GE(r.x, view.x - 0.5f) << k;
  }
  const Rect canvas = s.widgets.at("portrait/canvas");
  for (const char* k : {"portrait/reset", "portrait/release", "portrait/outline"}) {
    const Rect r = s.widgets.at(k);
    EXPECT_LE(r.x + r.w, canvas.x + canvas.w + 0.5f) << k << " is cut off";
  }
}

TEST_F(StudioTest, ThreeHeadsFitTheirViewports) {
  ui.frame(s);
  add_face(s, identity_presets(*s.kit)[1]);
  add_face(s, identity_presets(*s.kit)[3]);
  ui.frame(s);
  ui.frame(s);
  ASSERT_EQ(s.poser->faces().size(), 3u);
  // Every vertex from the chin to the brows, ears included, projects inside its own viewport.
  const int brow = s.db->portrait_layout.points[point_named(*s.db, "brow_left_upper_1")].vertex;
  for (int f = 0; f < 3; ++f) {
    const Eigen::MatrixXd& V = s.poser->faces()[f].posed;
    const Rect r = face_viewport(s, f);
    const double chin = V.col(1).minCoeff() + 0.3 * (V(brow, 1) - V.col(1).minCoeff());
    int outside = 0, n = 0;
    for (int v = 0; v < V.rows(); ++v) {
      if (V(v, 1) < chin || V(v, 1) > V(brow, 1)) continue;
      ++n;
      const Eigen::Vector2d p = face_vertex_on_screen(s, f, v);
      outside += !r.contains(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
    EXPECT_GT(n, 1000);
    EXPECT_EQ(outside, 0) << "face " << f << ": " << outside << " of " << n << " vertices cropped";
  }
}

TEST_F(StudioTest, ExportCountsEveryFileAndDrawsAsMienDraw) {
  s.doc.portrait(2 * 53 + 1) += 0.4;
  requery(s);
  s.data_dir = kData;  // as the app sets it
  const std::string dir = (fs::temp_directory_path() / "mien_studio_export_count").string();
  fs::remove_all(dir);
  const auto files = export_all(s, dir);
  size_t on_disk = 0;
  for (const auto& e : fs::directory_iterator(dir)) on_disk += e.is_regular_file();
  EXPECT_EQ(files.size(), on_disk) << "the status must count what is written";
  // The OBJ shows the eyes in Blender: its own MTL, no overlay shell over them.
  const Mesh obj = read_obj(dir + "/face0-Default.obj");
  EXPECT_EQ(obj.mtllib, kKitShownMtl);
  EXPECT_TRUE(fs::exists(dir + "/" + obj.mtllib));
  for (const Mesh::Group& g : obj.groups)
    EXPECT_TRUE(g.material != "M_EyeOcclusion" && g.material != "M_EyeBlend" && g.material != "M_LacrimalFluid" &&
                g.material != "M_EyeLashes")
        << g.material << " still covers the eyes";
  // The SVG is `mien draw`'s drawing: the features plus the outline and the nose side lines.
  const Drawing d = draw_portrait(s.doc.portrait, s.db->portrait_layout, s.poser->faces()[0].posed,
                                  skin_triangles(s.kit->neutral()));
  int sil = 0, nose = 0;
  for (const Stroke& st : d.strokes) sil += st.kind == "silhouette", nose += st.kind == "nose";
  ASSERT_GT(sil, 0);
  ASSERT_GT(nose, 0);
  EXPECT_EQ(read_file(dir + "/portrait.svg"), svg_of(d));
}

TEST_F(StudioTest, EnterConfirmsAPathDialog) {
  const std::string dir = (fs::temp_directory_path() / "mien_studio_enter_export").string();
  fs::remove_all(dir);
  s.dialog = "export";  // as File > Export opens it, the path offered
  s.path_input = dir;
  ui.frame(s);
  ASSERT_TRUE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));
  ImGuiIO& io = ImGui::GetIO();
  io.KeysDown[257] = true;  // Enter, on the dialog's first frames (the path as offered)
  ui.frame(s);
  io.KeysDown[257] = false;
  ui.frame(s);
  EXPECT_FALSE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel)) << "Enter closes the dialog";
  EXPECT_TRUE(fs::exists(dir + "/portrait.svg")) << "and does what its button does";
  EXPECT_NE(s.notice.find("exported"), std::string::npos) << s.notice << s.error;
}

// The error dialog fits its message, however long, with OK in view, also when a second error
// replaces a short first one while it is open; Enter dismisses it as OK does.
TEST_F(StudioTest, ErrorDialogShowsItsOkButtonAndEnterDismissesIt) {
  s.error = "/tmp/a.obj:2: expected a number";
  ui.frame(s);
  ui.frame(s);
  ASSERT_TRUE(s.widgets.count("error/ok"));
  s.error = "/tmp/some/long/folder/name/corrupt.db: not JSON ([json.exception.parse_error.101] parse error at line 1, "
            "column 1: syntax error while parsing value - invalid literal; last read: 'g'), and then some more words "
            "so that the message takes four lines of the dialog";
  for (int k = 0; k < 3; ++k) ui.frame(s);
  const Rect win = s.widgets.at("error/window"), ok = s.widgets.at("error/ok");
  EXPECT_GE(ok.y, win.y);
  EXPECT_LE(ok.y + ok.h, win.y + win.h + 0.5f) << "OK is below the dialog's bottom edge (scrolled away)";
  EXPECT_LE(win.y + win.h, 800.0f);
  ImGuiIO& io = ImGui::GetIO();
  io.KeysDown[257] = true;  // Enter
  ui.frame(s);
  io.KeysDown[257] = false;
  ui.frame(s);
  EXPECT_TRUE(s.error.empty()) << "Enter dismisses the error";
  EXPECT_NE(s.last_error.find("corrupt.db"), std::string::npos) << "and it is kept as the last error";
  EXPECT_FALSE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));

  // Enter confirming an export into a file's place: the error stays up until a second Enter.
  const std::string file = (fs::temp_directory_path() / "mien_studio_error_enter").string();
  { std::ofstream(file) << "x"; }
  s.dialog = "export";
  s.path_input = file + "/export";
  ui.frame(s);
  io.KeysDown[257] = true;
  ui.frame(s);
  io.KeysDown[257] = false;
  for (int k = 0; k < 3; ++k) ui.frame(s);
  EXPECT_NE(s.error.find(file), std::string::npos) << "the export's error is still shown: '" << s.error << "'";
  EXPECT_TRUE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));
  fs::remove(file);
}

TEST(StudioKeys, AQuickTapIsSeenForOneFrame) {
  KeyHold h;
  // Ctrl+Z pressed and released between two frames: both releases wait for a frame.
  EXPECT_TRUE(h.event(341, true, 2));
  EXPECT_TRUE(h.event('Z', true, 2));
  EXPECT_FALSE(h.event('Z', false, 2));
  EXPECT_FALSE(h.event(341, false, 0));
  const auto due = h.release_due();
  ASSERT_EQ(due.size(), 2u);
  EXPECT_EQ(due[0].first, 'Z');
  EXPECT_EQ(due[1].first, 341);
  EXPECT_TRUE(h.release_due().empty());
  // A key held over a frame is released at once.
  EXPECT_TRUE(h.event('A', true, 0));
  h.release_due();
  EXPECT_TRUE(h.event('A', false, 0));
  // Pressed again before the held release: the release is dropped, the key stays down.
  EXPECT_TRUE(h.event('B', true, 0));
  EXPECT_FALSE(h.event('B', false, 0));
  EXPECT_TRUE(h.event('B', true, 0));
  EXPECT_TRUE(h.release_due().empty());
}

TEST_F(StudioTest, StateReportGivesTheArkitWeights) {
  ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 30);
  const nlohmann::json j = state_json(s);
  ASSERT_TRUE(j.contains("arkit_weights"));
  const auto& w = j["arkit_weights"];
  EXPECT_EQ(w.size(), arkit_names().size());
  const Eigen::MatrixXd a = arkit_from_ict(s.status.match.expression, s.db->weight_names);
  for (size_t k = 0; k < arkit_names().size(); ++k) {
    std::string n = arkit_names()[k];
    n[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(n[0])));
    ASSERT_TRUE(w.contains(n)) << n;
    EXPECT_DOUBLE_EQ(w[n].get<double>(), a(0, k)) << n;
  }
  EXPECT_GT(w["jawOpen"].get<double>(), 0.1) << "a lower lip dragged down opens the jaw";
}


// One-sided (Symmetric off): one brow raised, one lid closed, each on its own side only
// (measured: browOuterUp 0.38 / 0.05 for 4 mm; eyeBlink 0.55 / 0 for the lid onto the lower lid).
TEST_F(StudioTest, OneBrowAndOneLidAreOneSided) {
  const double px = 1.0 / mm_per_px(s);  // pixels per mm
  ui.drag_point(s, point_named(*s.db, "brow_left_upper_1"), 0, -4 * px);
  const double bl = arkit(s, "browOuterUpLeft"), br = arkit(s, "browOuterUpRight");
  EXPECT_GT(bl, 0.2) << "4 mm raises the brow";
  EXPECT_LT(br, 0.5 * bl) << "the other brow at most half as much";
  ui.click(s, s.widgets.at("portrait/reset"));
  // The whole upper lid (its 4 points) onto the lower lid: a wink.
  s.selection = {point_named(*s.db, "eye_left_upper_1"), point_named(*s.db, "eye_left_upper_2"),
                 point_named(*s.db, "eye_left_upper_3"), point_named(*s.db, "eye_left_upper_4")};
  s.drag.start_portrait = s.doc.portrait;
  const double gap = s.doc.portrait(2 * point_named(*s.db, "eye_left_upper_2") + 1) -
                     s.doc.portrait(2 * point_named(*s.db, "eye_left_lower_2") + 1);
  ASSERT_GT(gap, 0.3);
  move_selection(s, Eigen::Vector2d(0, -gap));
  s.drag = Drag{};
  const double el = arkit(s, "eyeBlinkLeft"), er = arkit(s, "eyeBlinkRight");
  EXPECT_GT(el, 0.3) << "the lid onto the lower lid closes that eye";
  EXPECT_LT(er, 0.5 * el) << "and not the other";
}

// The probe lid_down_R in the studio (propagation on, Symmetric off): the right upper lid (its 4
// points selected) dragged down by its mean gap onto the lower lid closes the right eye and not
// the left. Propagation moves the eye's corners and lower lid with the lid as the data's blinks
// do; taken as evidence for the gaze's local prior, those predicted points found frames looking
// down and the eye closed only to eyeBlinkRight 0.81. The studio passes them to the solver as
// `predicted` (RefineSolver::solve), so the gaze prior comes from the other eye: 0.95.
TEST_F(StudioTest, WithPropagationALidDraggedOntoTheLowerLidClosesThatEye) {
  ASSERT_TRUE(s.doc.toggles.propagation);
  ASSERT_FALSE(s.doc.toggles.symmetric);
  if (s.db->propagation.empty()) GTEST_SKIP() << "database without a propagation model";
  std::vector<int> upper, lower;
  double gap = 0;  // cm, the lid's mean opening
  for (int k = 1; k <= 4; ++k) {
    upper.push_back(point_named(*s.db, "eye_right_upper_" + std::to_string(k)));
    lower.push_back(point_named(*s.db, "eye_right_lower_" + std::to_string(k)));
    gap += (s.doc.portrait(2 * upper.back() + 1) - s.doc.portrait(2 * lower.back() + 1)) / 4;
  }
  ASSERT_GT(gap, 0.3);
  s.selection = upper;  // pressing a selected point drags the whole selection
  ui.drag_point(s, upper[1], 0, gap * s.view.scale);
  EXPECT_EQ(s.doc.pinned, upper);
  const std::vector<int> predicted = predicted_points(s);
  EXPECT_GE(predicted.size(), 4u) << "propagation moved the corners and the lower lid";
  for (int i : predicted) EXPECT_FALSE(std::binary_search(upper.begin(), upper.end(), i)) << "a dragged point is placed";
  const double er = arkit(s, "eyeBlinkRight"), el = arkit(s, "eyeBlinkLeft");
  EXPECT_GE(er, 0.9) << "the right lid dragged onto the lower lid closes the right eye";
  EXPECT_LT(el, 0.15) << "the left eye stays open";
  // Undo puts the propagated points back: they are no longer where propagation put them.
  ui.key(s, 'Z', true, false);
  EXPECT_EQ(s.doc.portrait, s.db->neutral_portrait);
  EXPECT_TRUE(predicted_points(s).empty());
  EXPECT_LT(arkit(s, "eyeBlinkRight"), 0.3);
}

// Issue 9: "give propagation a scope (the moved point's region / its half of the face / the
// whole face) ... the paper's whole-face mode stays available". The panel's choice sets how far
// a brow raise reaches, undo restores it, and a session keeps it.
TEST_F(StudioTest, TheChosenScopeSetsHowFarABrowRaisePropagates) {
  if (s.db->propagation.empty()) GTEST_SKIP() << "database without a propagation model";
  ASSERT_TRUE(s.widgets.count("portrait/scope")) << "the scope is chosen beside Propagate";
  ASSERT_EQ(s.doc.toggles.propagation_scope, PropagationScope::Region);
  const Layout& L = s.db->portrait_layout;
  auto moved_in = [&](std::initializer_list<const char*> regions) {
    double m = 0;
    for (const char* r : regions)
      for (int i : L.in_region(r))
        m = std::max(m, (s.doc.portrait - s.db->neutral_portrait).segment<2>(2 * i).norm());
    return m;
  };
  const int brow = point_named(*s.db, "brow_left_upper_1");
  struct Reach {
    double eye, other_side, lower_face;
  };
  std::map<PropagationScope, Reach> reach;
  for (PropagationScope scope : {PropagationScope::Region, PropagationScope::Half, PropagationScope::Face}) {
    ui.click(s, s.widgets.at("portrait/reset"));
    Toggles t = s.doc.toggles;
    t.propagation_scope = scope;
    set_toggles(s, t);
    ui.drag_point(s, brow, 0, -12);
    ASSERT_GT((s.doc.portrait - s.db->neutral_portrait).segment<2>(2 * brow).norm(), 0.1) << "the brow rose";
    reach[scope] = {moved_in({"left_eye"}), moved_in({"right_brow", "right_eye"}),
                    moved_in({"nose", "upper_lip", "lower_lip"})};
  }
  const Reach region = reach[PropagationScope::Region], half = reach[PropagationScope::Half],
              face = reach[PropagationScope::Face];
  EXPECT_EQ(region.eye, 0) << "its region: the brow alone";
  EXPECT_EQ(region.other_side, 0);
  EXPECT_EQ(region.lower_face, 0);
  EXPECT_GT(half.eye, 1e-3) << "the upper face: the brow's eye too";
  EXPECT_EQ(half.other_side, 0) << "on its side only (a one-sided move)";
  EXPECT_EQ(half.lower_face, 0) << "and not the mouth";
  EXPECT_GT(std::max(face.other_side, face.lower_face), 1e-3) << "the whole face, as the paper's";

  // Undo takes the choice back with the edits; a session keeps it.
  ui.click(s, s.widgets.at("portrait/reset"));
  ASSERT_EQ(s.doc.toggles.propagation_scope, PropagationScope::Face);
  Toggles t = s.doc.toggles;
  t.propagation_scope = PropagationScope::Half;
  set_toggles(s, t);
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc.toggles.propagation_scope, PropagationScope::Face);
  const std::string path = s.session_path;
  save_session(s, path);
  t.propagation_scope = PropagationScope::Region;
  set_toggles(s, t);
  open_session(s, path);
  EXPECT_EQ(s.doc.toggles.propagation_scope, PropagationScope::Face);
  auto lower_face_after_a_brow_raise = [&] {
    ui.click(s, s.widgets.at("portrait/reset"));
    ui.drag_point(s, brow, 0, -12);
    return moved_in({"nose", "upper_lip", "lower_lip"});
  };
  EXPECT_GT(lower_face_after_a_brow_raise(), 1e-3) << "the session's scope is the one propagation uses";

  std::string text = read_file(path);
  const size_t at = text.find("\"face\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 6, "\"sideways\"");
  write_file_atomic(path, text);
  set_toggles(s, t);  // region
  try {
    open_session(s, path);
    ADD_FAILURE() << "a bad scope must be refused";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("propagation_scope"), std::string::npos) << e.what();
  }
  fs::remove(path);
  EXPECT_EQ(s.doc.toggles.propagation_scope, PropagationScope::Region) << "nothing changed";
  EXPECT_EQ(lower_face_after_a_brow_raise(), 0) << "and propagation keeps the region scope";
}

// Issue 9's "≤ 5 drags": `mien study` reaches a median of 5 in the half scope only when a drag
// predicts the rest of its scope from the captured faces most like the held points
// (PropagationModel::propagate_local). The studio's "Similar" toggle is that prediction: the same
// points move as without it (locality), they land where propagate_local puts them, undo and a
// session keep the choice.
TEST_F(StudioTest, SimilarPropagatesAsTheNearestCapturedFacesMove) {
  if (s.db->propagation.empty()) GTEST_SKIP() << "database without a propagation model";
  ASSERT_TRUE(s.widgets.count("portrait/similar")) << "the toggle sits beside the scope";
  ASSERT_TRUE(s.doc.toggles.propagation_similar) << "on by default (the study's tenth round)";
  const int brow = point_named(*s.db, "brow_left_upper_1");
  auto raise_brow = [&](PropagationScope scope, bool similar) {
    ui.click(s, s.widgets.at("portrait/reset"));
    Toggles t = s.doc.toggles;
    t.propagation_scope = scope;
    t.propagation_similar = similar;
    set_toggles(s, t);
    ui.drag_point(s, brow, 0, -12);
    return s.doc.portrait;
  };
  const Eigen::RowVectorXd& rest = s.db->neutral_portrait;
  for (PropagationScope scope : {PropagationScope::Region, PropagationScope::Half}) {
    const Eigen::RowVectorXd linear = raise_brow(scope, false), similar = raise_brow(scope, true);
    // What propagate_local gives for the same move, computed here from the brow's final place.
    Eigen::RowVectorXd to = rest;
    to.segment<2>(2 * brow) = similar.segment<2>(2 * brow);
    PropagationModel model = s.db->propagation;
    model.options.scope = scope;
    const Eigen::RowVectorXd expected =
        model.propagate_local(s.db->frames.portraits, kLocalFrames, kLocalNoiseCm, rest, to, {brow});
    EXPECT_LT((similar - expected).cwiseAbs().maxCoeff(), 1e-9) << scope_name(scope);
    EXPECT_GT((similar - linear).cwiseAbs().maxCoeff(), 1e-4) << scope_name(scope) << ": another prediction";
    for (int i = 0; i < static_cast<int>(s.db->portrait_layout.points.size()); ++i) {
      const bool moved_linear = (linear - rest).segment<2>(2 * i).norm() > 0;
      const bool moved_similar = (similar - rest).segment<2>(2 * i).norm() > 0;
      EXPECT_EQ(moved_similar, moved_linear) << scope_name(scope) << ", point " << i << ": the scope decides what moves";
    }
  }
  // Undo takes the choice back; a session keeps it.
  ASSERT_TRUE(s.doc.toggles.propagation_similar);
  Toggles t = s.doc.toggles;
  t.propagation_similar = false;
  set_toggles(s, t);
  ASSERT_TRUE(undo(s));
  EXPECT_TRUE(s.doc.toggles.propagation_similar);
  const std::string path = s.session_path;
  save_session(s, path);
  set_toggles(s, t);
  open_session(s, path);
  EXPECT_TRUE(s.doc.toggles.propagation_similar);
  fs::remove(path);
}

// The figures of apps/studio/README.md's "A finished region keeps its face" sweep, printed (not a
// check; run with --gtest_also_run_disabled_tests --gtest_filter='*HoldSweep*'): a smile, an open
// mouth and a smirk, the mouth pinned, then six edits elsewhere (each undone), with the hold off
// and at three strengths. Per edit: the mouth's mean 3D motion (mm) since the pin, and the edited
// region's mean distance from the ghost (g, mm); the first figure is the mouth's motion at the pin.
TEST_F(StudioTest, DISABLED_HoldSweep) {
  struct V { const char* name; bool on; double w; bool depth; };
  const V vs[] = {{"off", false, 0.3, true}, {"0.3 depth", true, 0.3, true}, {"1 3D", true, 1, false}, {"3 3D", true, 3, false}};
  struct E { const char* point; double dx, dy; };
  const E es[] = {{"brow_left_upper_3", 0, -8}, {"brow_left_upper_3", 0, -25}, {"brow_right_upper_1", 0, -15},
                  {"eye_left_upper_2", 0, 6}, {"brow_left_tail", 4, 12}, {"nose_base_0", 0, -6}};
  const Eigen::MatrixXd& rest = s.kit->neutral().V;
  std::vector<int> mouth;
  for (int v = 0; v < s.kit->face_region_size(); ++v)
    for (const char* r : {"upper_lip", "lower_lip"})
      for (int p : s.db->portrait_layout.in_region(r))
        if ((rest.row(v) - rest.row(s.db->portrait_layout.points[p].vertex)).norm() <= 1.0 && (mouth.empty() || mouth.back() != v))
          mouth.push_back(v);
  auto moved = [&](const Eigen::MatrixXd& from) {
    double m = 0;
    for (int k : mouth) m += (s.poser->faces()[0].posed.row(k) - from.row(k)).norm();
    return 10 * m / mouth.size();
  };
  for (const std::string pose : {"smile", "open", "smirk"})
    for (const V& v : vs) {
      RefineOptions o;
      o.hold_weight = v.w;
      o.hold_depth_only = v.depth;
      o.hold_free_mm = 0;  // as init_state's solver
      init_state(s, *s.db, *s.kit);
      s.solver = std::make_unique<PortraitSolver>(*s.db, *s.kit, SolverKind::Refine, o);
      for (int i = 0; i < 3; ++i) ui.frame(s);
      Toggles t = s.doc.toggles;
      t.hold_pinned = v.on;
      t.symmetric = pose != "smirk";
      set_toggles(s, t);
      const double px = 4.0 / mm_per_px(s) / std::sqrt(2.0);
      if (pose == "open") ui.drag_point(s, point_named(*s.db, "lip_outer_lower_3"), 0, 4 * px);
      else ui.drag_point(s, point_named(*s.db, "lip_outer_corner_left"), px, -px);
      t.symmetric = false;
      set_toggles(s, t);
      s.selection = {point_named(*s.db, "lip_outer_upper_3"), point_named(*s.db, "lip_outer_lower_3")};
      ui.frame(s);
      const Eigen::MatrixXd before = s.poser->faces()[0].posed;
      ui.click(s, s.widgets.at("portrait/pin"));
      const Eigen::MatrixXd pinned = s.poser->faces()[0].posed;
      std::printf("%-6s %-10s pin %.3f", pose.c_str(), v.name, moved(before));
      double sum = 0;
      for (const E& e : es) {
        ui.drag_point(s, point_named(*s.db, e.point), e.dx, e.dy);
        const auto& L = s.db->portrait_layout;
        const std::vector<int> reg = L.in_region(L.points[point_named(*s.db, e.point)].region);
        double gap = 0;
        for (int p : reg) gap += (s.status.own_portrait - s.doc.portrait).segment<2>(2 * p).norm();
        std::printf(" | %.3f g%.3f", moved(pinned), 10 * gap / reg.size());
        sum += moved(pinned);
        undo(s);
      }
      std::printf(" | sum %.3f\n", sum);
    }
}
