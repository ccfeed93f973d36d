// The studio's timeline (issue 11) on the default data, headless: keys set from real edits,
// moved / deleted / copied / pasted and undone; playback poses the faces with src/mien/anim's
// weights; sessions keep the keys; the export loads back through the glTF reader.
#include <gtest/gtest.h>
#include <imgui.h>

#include <filesystem>
#include <map>
#include <random>

#include "app_state.h"
#include "mien/anim/anim.h"
#include "mien/anim/export.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/io/livelink.h"
#include "panels.h"
#include "session.h"
#include "studio_fixture.h"
#include "timeline.h"

namespace fs = std::filesystem;
using namespace mien;
using namespace mien::studio;

namespace {

using mien::studio::testing::Fixture;
using mien::studio::testing::kData;
using mien::studio::testing::NullUi;
using mien::studio::testing::point_named;

constexpr int kSpace = 32, kDelete = 261;

class TimelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kData + "/ICT-FaceKit/FaceXModel")) GTEST_SKIP() << "no default data in " << kData;
    Fixture& f = Fixture::get();
    init_state(s, f.db, f.kit);
    s.data_dir = kData;
    dir = fs::temp_directory_path() / ("mien_timeline_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    s.session_path = dir + "/session.json";
    for (int i = 0; i < 3; ++i) ui.frame(s);
    s.undo_stack.clear();
  }
  void TearDown() override { fs::remove_all(dir); }

  // Moves a portrait point by (dx, dy) cm as one drag does (one undo step), then releases it.
  void drag_point(const std::string& name, double dx, double dy) {
    const int p = point_named(*s.db, name);
    ASSERT_GE(p, 0) << name;
    s.selection = {p};
    s.drag = Drag{};
    s.drag.kind = Drag::MovePoints;
    s.drag.start_portrait = s.doc.portrait;
    move_selection(s, Eigen::Vector2d(dx, dy));
    s.drag = Drag{};
  }
  // Keys two poses: neutral at 0 s, an open-mouthed smile at 1 s.
  void two_keys() {
    s.timeline.playhead = 0;
    set_key(s);
    s.timeline.playhead = 1.0;
    drag_point("lip_outer_corner_left", 0.3, 0.6);
    drag_point("lip_outer_lower_3", 0, -1.2);
    set_key(s);
    s.timeline.seen_edits = s.edits;
  }

  AppState s;
  NullUi ui;
  std::string dir;
};

}  // namespace

// The weight drawn on the lane is named as every export names it (an ARKit name, as Blender's
// shape keys and the Live Link columns), not by the kit's own name (mouthSmile_L).
TEST_F(TimelineTest, TheLaneCurveIsNamedByItsArkitName) {
  two_keys();
  const std::string info = playhead_info(s);
  const size_t at = info.find("curve: ");
  ASSERT_NE(at, std::string::npos) << info;
  const std::string name = info.substr(at + 7);
  const auto& names = arkit_camel_names();
  EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << info;
}

TEST_F(TimelineTest, SetKeyStoresThePoseAtThePlayheadFrame) {
  two_keys();
  const auto& keys = s.doc.animation.keys;
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_EQ(keys[0].time, 0.0);
  EXPECT_EQ(keys[1].time, 1.0);
  EXPECT_EQ(keys[0].portrait, s.db->neutral_portrait);
  EXPECT_EQ(keys[1].portrait, s.doc.portrait);
  EXPECT_EQ(keys[1].weights, s.status.match.expression.transpose());
  EXPECT_EQ(keys[1].pins, s.doc.pinned);
  EXPECT_EQ(keys[0].interp, Interp::Cubic) << "cubic is the default";
  EXPECT_GT((keys[1].weights - keys[0].weights).cwiseAbs().maxCoeff(), 0.05) << "the two poses differ";
  // A playhead between frames keys on its frame (at 30 fps, 0.51 s is frame 15).
  s.timeline.playhead = 0.51;
  set_key(s);
  EXPECT_NEAR(s.doc.animation.keys[1].time, 0.5, 1e-12);
  // Keying the same pose again at the same frame changes nothing (no undo step).
  const size_t depth = s.undo_stack.size();
  set_key(s);
  EXPECT_EQ(s.undo_stack.size(), depth);
}

// The export dialog says what the file will hold: one key is a pose with no animation ("1 keys,
// 30 fps, 0.00 s" before, which read as an empty animation), and the .glb written from it has none.
TEST_F(TimelineTest, TheExportDialogSaysOneKeyIsAPose) {
  set_key(s);
  ASSERT_EQ(s.doc.animation.keys.size(), 1u);
  EXPECT_EQ(export_summary(s.doc.animation), "1 key: one pose, no animation");
  const auto files = export_animation(s, dir + "/pose.glb", {0});
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(read_gltf(files[0]).animation.times.size(), 0) << "the file holds the pose only";
  s.timeline.playhead = 1.0;
  set_key(s);
  EXPECT_EQ(export_summary(s.doc.animation), "2 keys, 30 fps, 1.00 s");
}

// A paste onto frames that hold keys replaces them, and says so.
TEST_F(TimelineTest, APasteOverKeysSaysItReplacedThem) {
  two_keys();
  s.timeline.selected = {1};
  ASSERT_EQ(copy_keys(s), 1);
  s.timeline.playhead = 0.0;
  ASSERT_EQ(paste_keys(s), 1);
  EXPECT_EQ(s.doc.animation.keys.size(), 2u);
  EXPECT_EQ(s.notice, "pasted 1 key at 0.00 s, replacing 1");
  s.timeline.playhead = 2.0;
  ASSERT_EQ(paste_keys(s), 1);
  EXPECT_EQ(s.doc.animation.keys.size(), 3u);
  EXPECT_EQ(s.notice, "pasted 1 key at 2.00 s");
}

TEST_F(TimelineTest, MoveDeleteCopyPasteAreUndoableStepsThatRestoreTheKeysExactly) {
  two_keys();
  std::vector<Document> history = {s.doc};
  const size_t depth0 = s.undo_stack.size();
  // Move the key at 1 s by 0.5 s.
  s.timeline.selected = {1};
  move_selected_keys(s, 0.5);
  ASSERT_EQ(s.doc.animation.keys.size(), 2u);
  EXPECT_NEAR(s.doc.animation.keys[1].time, 1.5, 1e-12);
  EXPECT_EQ(s.timeline.selected, std::vector<int>{1});
  history.push_back(s.doc);
  // Copy both keys, paste them at 2 s: 4 keys, the pasted ones at 2 and 3.5 s, the same poses.
  s.timeline.selected = {0, 1};
  EXPECT_EQ(copy_keys(s), 2);
  s.timeline.playhead = 2.0;
  EXPECT_EQ(paste_keys(s), 2);
  const auto& k = s.doc.animation.keys;
  ASSERT_EQ(k.size(), 4u);
  EXPECT_NEAR(k[2].time, 2.0, 1e-12);
  EXPECT_NEAR(k[3].time, 3.5, 1e-12);
  EXPECT_EQ(k[2].weights, k[0].weights);
  EXPECT_EQ(k[3].portrait, k[1].portrait);
  EXPECT_EQ(s.timeline.selected, (std::vector<int>{2, 3}));
  EXPECT_EQ(s.notice, "pasted 2 keys at 2.00 s") << "not the copy's notice left over";
  history.push_back(s.doc);
  // Interpolation, then delete the first key.
  set_interp(s, {0, 2}, Interp::Step);
  EXPECT_EQ(s.doc.animation.keys[0].interp, Interp::Step);
  EXPECT_EQ(s.doc.animation.keys[1].interp, Interp::Cubic);
  history.push_back(s.doc);
  delete_keys(s, {0});
  EXPECT_EQ(s.notice, "deleted 1 key");
  ASSERT_EQ(s.doc.animation.keys.size(), 3u);
  EXPECT_NEAR(s.doc.animation.keys[0].time, 1.5, 1e-12);
  history.push_back(s.doc);
  EXPECT_EQ(s.undo_stack.size(), depth0 + 4) << "one undo step per key edit";
  // Undo walks back through every state, redo forward again, exactly.
  for (int i = static_cast<int>(history.size()) - 2; i >= 0; --i) {
    ASSERT_TRUE(undo(s));
    EXPECT_TRUE(s.doc.animation == history[i].animation) << "undo to state " << i;
  }
  for (size_t i = 1; i < history.size(); ++i) {
    ASSERT_TRUE(redo(s));
    EXPECT_TRUE(s.doc.animation == history[i].animation) << "redo to state " << i;
  }
}

// moved_keys against a brute-force statement of its rule, on random timelines.
TEST(TimelineModel, MovedKeysKeepOrderSnapToFramesAndReplaceWhatTheyLandOn) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 400; ++trial) {
    const double fps = kTimelineRates[trial % 3];
    std::vector<Key> keys;
    std::vector<int> frames;
    for (int f = 0; f < 40; ++f)
      if (rng() % 4 == 0) frames.push_back(f);
    if (frames.empty()) frames.push_back(3);
    for (int f : frames) {
      Key k;
      k.time = f / fps;
      k.weights = Eigen::VectorXd::Constant(2, f);  // names the key
      keys.push_back(k);
    }
    std::vector<int> moved;
    for (int i = 0; i < static_cast<int>(keys.size()); ++i)
      if (rng() % 3 == 0) moved.push_back(i);
    const double dt = (static_cast<int>(rng() % 41) - 20 + (rng() % 100) / 100.0 * 0.9) / fps;
    std::vector<int> out_sel;
    const std::vector<Key> out = moved_keys(keys, moved, dt, fps, &out_sel);
    // Expected: whole frames, the earliest moved key stops at frame 0.
    int df = static_cast<int>(std::lround(dt * fps));
    int lo = 1 << 30;
    for (int i : moved) lo = std::min(lo, frames[i]);
    if (!moved.empty()) df = std::max(df, -lo);
    std::map<int, double> expect;  // frame → name
    for (int i = 0; i < static_cast<int>(keys.size()); ++i)
      if (std::find(moved.begin(), moved.end(), i) == moved.end()) expect[frames[i]] = frames[i];
    for (int i : moved) expect[frames[i] + df] = frames[i];  // a moved key wins its frame
    ASSERT_EQ(out.size(), expect.size()) << "trial " << trial;
    size_t j = 0;
    for (const auto& [f, name] : expect) {
      EXPECT_NEAR(out[j].time, f / fps, 1e-9) << "trial " << trial;
      EXPECT_EQ(out[j].weights(0), name) << "trial " << trial;
      ++j;
    }
    std::vector<int> expect_sel;
    j = 0;
    for (const auto& [f, name] : expect) {
      for (int i : moved)
        if (frames[i] == name && frames[i] + df == f) expect_sel.push_back(static_cast<int>(j));
      ++j;
    }
    EXPECT_EQ(out_sel, expect_sel) << "trial " << trial;
  }
}

TEST_F(TimelineTest, PlaybackPosesEveryFaceWithTheInterpolatedWeightsAndShowsTheirPortrait) {
  add_face(s, identity_presets(*s.kit)[2]);
  two_keys();
  const auto& keys = s.doc.animation.keys;
  for (double t : {0.2, 0.5, 0.8333333333333334}) {
    seek(s, t);
    const Eigen::VectorXd w = evaluate(keys, t);
    EXPECT_LT((s.status.match.expression.transpose() - w).cwiseAbs().maxCoeff(), 1e-15) << "t=" << t;
    EXPECT_LT((s.doc.portrait - s.solver->refiner().portrait_of_weights(w)).cwiseAbs().maxCoeff(), 1e-12)
        << "the portrait is the posed face's own at t=" << t;
    // Every face, with its own identity, posed with those weights (the blendshapes route).
    for (size_t f = 0; f < s.poser->faces().size(); ++f) {
      const Face& face = s.poser->faces()[f];
      const Eigen::MatrixXd expect = s.kit->pose(face.rest, w);
      EXPECT_LT((face.posed - expect).cwiseAbs().maxCoeff(), 1e-4) << "face " << f << " at t=" << t;
    }
  }
  // The middle of the segment lies strictly between the two keys for a weight that changes.
  Eigen::Index d;
  (keys[1].weights - keys[0].weights).cwiseAbs().maxCoeff(&d);
  seek(s, 0.5);
  const double mid = s.status.match.expression(d);
  EXPECT_GT(mid, std::min(keys[0].weights(d), keys[1].weights(d)) + 1e-3);
  EXPECT_LT(mid, std::max(keys[0].weights(d), keys[1].weights(d)) - 1e-3);
  // Resting on a key shows what was keyed: its own portrait and weights.
  seek(s, 1.0);
  EXPECT_EQ(s.doc.portrait, keys[1].portrait);
  EXPECT_EQ(s.status.match.expression.transpose(), keys[1].weights);
  EXPECT_EQ(s.doc.pinned, keys[1].pins);
}

TEST_F(TimelineTest, PlaybackAdvancesAFrameATickLoopsAndStops) {
  two_keys();
  s.timeline.fixed_step = true;
  seek(s, 0);
  toggle_playback(s);
  ASSERT_TRUE(s.timeline.playing);
  const double fps = s.doc.animation.fps;
  tick_playback(s, 0.3);  // the first frame of playback shows the frame in hand (idle time not counted)
  EXPECT_EQ(frame_of(s.timeline.playhead, fps), 0);
  std::vector<int> frames;
  for (int i = 0; i < 35; ++i) {
    const auto v = s.pose_version;
    tick_playback(s, 0);
    frames.push_back(frame_of(s.timeline.playhead, fps));
    EXPECT_GT(s.pose_version, v) << "every frame re-poses, tick " << i;
  }
  // Frames 1..30 (1 s at 30 fps), then back to 0 and on.
  for (int i = 0; i < 30; ++i) EXPECT_EQ(frames[i], i + 1);
  EXPECT_EQ(frames[30], 0);
  EXPECT_EQ(frames[31], 1);
  // Without loop: stops on the last frame, and shows the last key's own pose.
  s.timeline.loop = false;
  for (int i = 0; i < 40 && s.timeline.playing; ++i) tick_playback(s, 0);
  EXPECT_FALSE(s.timeline.playing);
  EXPECT_DOUBLE_EQ(s.timeline.playhead, 1.0);
  EXPECT_EQ(s.doc.portrait, s.doc.animation.keys[1].portrait);
  // Wall-clock playback: 0.25 s later is frame 7 (of 30 fps) from 0.
  s.timeline.fixed_step = false;
  s.timeline.loop = true;
  seek(s, 0);
  toggle_playback(s);
  tick_playback(s, 0.5);
  tick_playback(s, 0.25);
  EXPECT_EQ(frame_of(s.timeline.playhead, fps), 7);
  // An edit elsewhere stops playback.
  drag_point("brow_left_upper_1", 0, 0.3);
  timeline_after_edits(s);
  EXPECT_FALSE(s.timeline.playing);
}

// The interactive loop's pacing on a simulated clock: after each frame (of a made-up cost) it
// waits playback_wait, then ticks with the wall time that passed. Frames cheaper than a period
// show every animation frame once, in order, looping; frames dearer than a period show the
// frame due at the wall time, and the frames skipped are the ones counted as dropped.
TEST_F(TimelineTest, PacedPlaybackShowsEachFrameOnceOnTimeAndCountsTheDroppedOnes) {
  two_keys();  // keys at 0 and 1 s: frames 0..30 at 30 fps, a loop of 31 frames
  s.timeline.fixed_step = false;
  s.timeline.loop = true;
  const double fps = s.doc.animation.fps;
  const int loop = frame_of(playback_end(s), fps) + 1;
  ASSERT_EQ(loop, 31);
  seek(s, 0);
  toggle_playback(s);
  EXPECT_EQ(playback_wait(s, 0), 0) << "the frame after the start comes at once (it does not count the idle time)";
  tick_playback(s, 0.3);
  EXPECT_EQ(frame_of(s.timeline.playhead, fps), 0);
  const long due0 = s.timeline.frames_due, shown0 = s.timeline.frames_shown;
  EXPECT_EQ(due0, 1);
  EXPECT_EQ(shown0, 1);

  // Cheap frames (0..90% of a period, a fixed pseudo-random sequence), woken a little late.
  unsigned seed = 12345;
  auto next_fraction = [&] { return (seed = seed * 1103515245u + 12345u) % 1000 / 1000.0; };
  int shown = 0;
  for (int i = 0; i < 100; ++i) {
    const double cost = 0.9 * next_fraction() / fps;
    const double wait = playback_wait(s, cost);
    EXPECT_GT(wait, 0) << "frame " << i << ": a frame cheaper than a period waits";
    EXPECT_LE(cost + wait, 1.0 / fps + 1e-9) << "frame " << i << ": never more than a period after the last";
    const auto v = s.pose_version;
    tick_playback(s, cost + wait + 0.5e-3);
    EXPECT_GT(s.pose_version, v) << "frame " << i << ": every wake-up shows a new frame";
    EXPECT_EQ(frame_of(s.timeline.playhead, fps), (i + 1) % loop) << "the frames in order, looping";
    ++shown;
  }
  EXPECT_EQ(s.timeline.frames_due - due0, shown);
  EXPECT_EQ(s.timeline.frames_shown - shown0, shown);

  // Dear frames (1.1..2.6 periods): no wait; each shows the frame due at the wall time.
  const long due1 = s.timeline.frames_due, shown1 = s.timeline.frames_shown;
  const int start = frame_of(s.timeline.playhead, fps);
  double wall = s.timeline.playhead - start / fps;  // seconds since `start`'s time
  long skipped = 0;
  int prev = start;
  for (int i = 0; i < 100; ++i) {
    const double cost = (1.1 + 1.5 * next_fraction()) / fps;
    EXPECT_EQ(playback_wait(s, cost), 0) << "frame " << i << ": late already";
    tick_playback(s, cost);
    wall += cost;
    const long abs = static_cast<long>(std::floor(wall * fps + 1e-6));
    const int expect = static_cast<int>((start + abs) % loop);
    EXPECT_EQ(frame_of(s.timeline.playhead, fps), expect) << "frame " << i << ": the frame due at the wall time";
    const int step = (expect - prev + loop) % loop;
    skipped += step - 1;
    prev = expect;
  }
  EXPECT_GT(skipped, 50);
  EXPECT_EQ(s.timeline.frames_due - due1, 100 + skipped);
  EXPECT_EQ(s.timeline.frames_shown - shown1, 100);

  // Stopped, and with a fixed step (scripts), there is nothing to wait for.
  s.timeline.fixed_step = true;
  EXPECT_EQ(playback_wait(s, 0), 0);
  s.timeline.fixed_step = false;
  toggle_playback(s);
  EXPECT_FALSE(s.timeline.playing);
  EXPECT_EQ(playback_wait(s, 0), 0);
}

TEST_F(TimelineTest, AutoKeyKeysAPoseEditInTheSameUndoStepAndNotAViewToggle) {
  two_keys();
  const Document before = s.doc;
  s.timeline.auto_key = true;
  seek(s, 0.5);
  const size_t depth = s.undo_stack.size();
  drag_point("lip_outer_corner_right", -0.3, 0.5);
  timeline_after_edits(s);
  ASSERT_EQ(s.doc.animation.keys.size(), 3u);
  EXPECT_NEAR(s.doc.animation.keys[1].time, 0.5, 1e-12);
  EXPECT_EQ(s.doc.animation.keys[1].portrait, s.doc.portrait);
  EXPECT_EQ(s.doc.animation.keys[1].weights, s.status.match.expression.transpose());
  EXPECT_EQ(s.undo_stack.size(), depth + 1) << "the edit and its key are one step";
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc.animation.keys.size(), 2u);
  // A view toggle is an edit but not a pose: no key.
  Toggles t = s.doc.toggles;
  t.wireframe = !t.wireframe;
  set_toggles(s, t);
  timeline_after_edits(s);
  EXPECT_EQ(s.doc.animation.keys.size(), 2u);
  // Off: an edit keys nothing.
  s.timeline.auto_key = false;
  drag_point("lip_outer_corner_right", -0.3, 0.5);
  timeline_after_edits(s);
  EXPECT_EQ(s.doc.animation.keys.size(), 2u);
  (void)before;
}

TEST_F(TimelineTest, KeysThroughThePanelKSpaceDeleteAndTheTrack) {
  ui.frame(s);
  ASSERT_TRUE(s.widgets.count("timeline/lane"));
  ui.key(s, 'K');
  ASSERT_EQ(s.doc.animation.keys.size(), 1u);
  // A click on the lane at a quarter of its width seeks to a quarter of the view (4 s → 1 s).
  const Rect lane = s.widgets.at("timeline/lane");
  EXPECT_EQ(view_end(s), 4.0);
  const double y = lane.y + lane.h / 2;
  ui.mouse(s, lane.x + 0.25 * lane.w, y, false);
  ui.mouse(s, lane.x + 0.25 * lane.w, y, true);
  ui.mouse(s, lane.x + 0.25 * lane.w, y, false);
  EXPECT_NEAR(s.timeline.playhead, 1.0, 1e-12);
  drag_point("lip_outer_corner_left", 0.2, 0.5);
  ui.key(s, 'K');
  ASSERT_EQ(s.doc.animation.keys.size(), 2u);
  // Drag the key at 1 s by a tenth of the lane (0.4 s) by its diamond.
  const Rect d = s.widgets.at("timeline/key/1");
  const double cx = d.x + d.w / 2, cy = d.y + d.h / 2;
  ui.mouse(s, cx, cy, false);
  ui.mouse(s, cx, cy, true);
  ui.mouse(s, cx + 0.05 * lane.w, cy, true);
  ui.mouse(s, cx + 0.1 * lane.w, cy, true);
  ui.mouse(s, cx + 0.1 * lane.w, cy, false);
  EXPECT_NEAR(s.doc.animation.keys[1].time, 1.4, 1e-9);
  EXPECT_EQ(s.timeline.selected, std::vector<int>{1});
  // Space plays, Space pauses; Delete removes the selected key; Ctrl+Z brings it back.
  ui.key(s, kSpace);
  EXPECT_TRUE(s.timeline.playing);
  EXPECT_TRUE(s.animating);
  ui.key(s, kSpace);
  EXPECT_FALSE(s.timeline.playing);
  s.timeline.selected = {1};
  ui.key(s, kDelete);
  EXPECT_EQ(s.doc.animation.keys.size(), 1u);
  ui.key(s, 'Z', true);
  EXPECT_EQ(s.doc.animation.keys.size(), 2u);
}

TEST_F(TimelineTest, SessionsKeepTheKeysAndOldSessionsStillOpen) {
  two_keys();
  set_interp(s, {0}, Interp::Linear);
  set_fps(s, 24);
  const Animation a = s.doc.animation;
  save_session(s, s.session_path);
  init_state(s, *s.db, *s.kit);
  EXPECT_TRUE(s.doc.animation.keys.empty());
  open_session(s, s.session_path);
  EXPECT_TRUE(s.doc.animation == a) << "keys (times, weights, portraits, pins, interpolation) and fps round-trip";
  // A session from before the timeline (no "animation") opens with no keys.
  nlohmann::json old = session_json(s);
  old.erase("animation");
  write_file_atomic(dir + "/old.json", old.dump());
  open_session(s, dir + "/old.json");
  EXPECT_TRUE(s.doc.animation.keys.empty());
  EXPECT_EQ(s.doc.animation.fps, 30);
  // Bad keys: one error naming the file and the key; the state is unchanged.
  auto expect_bad = [&](const std::string& what, auto&& edit) {
    nlohmann::json j = session_json(s);
    j["animation"] = animation_json(a);
    edit(j["animation"]);
    const std::string f = dir + "/bad.json";
    write_file_atomic(f, j.dump());
    const Document was = s.doc;
    try {
      open_session(s, f);
      ADD_FAILURE() << what << ": accepted";
    } catch (const InvalidInput& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(f), std::string::npos) << msg;
      EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
    EXPECT_TRUE(s.doc == was);
  };
  expect_bad("fps must be 24, 30 or 60", [](nlohmann::json& j) { j["fps"] = 25; });
  expect_bad("key 1 (t=0): times out of order", [](nlohmann::json& j) { j["keys"][1]["time"] = 0.0; });
  expect_bad("key 0 (t=0): weight 3 = 1.500000 is outside", [](nlohmann::json& j) { j["keys"][0]["weights"][3] = 1.5; });
  expect_bad("key 1 (t=1) has 52 weights, key 0 has 53", [](nlohmann::json& j) { j["keys"][1]["weights"].erase(0); });
  expect_bad("animation key 0: portrait has 4 numbers", [](nlohmann::json& j) { j["keys"][0]["portrait"] = {1, 2, 3, 4}; });
  expect_bad("animation key 1: pin 71 is not a portrait point", [](nlohmann::json& j) { j["keys"][1]["pins"] = {71}; });
  expect_bad("interpolation 'bezier'", [](nlohmann::json& j) { j["keys"][0]["interp"] = "bezier"; });
}

// A new user's pass (tidy21): with two faces the export said "exported the animation: DIR/a.glb and
// 1 more", not where the other face went. The dialog now lists the files before the export
// (animation_files, the names export_animation writes) and the notice names every one; a
// name in upper case (ANIM.GLB) is a .glb, as mien animate --out takes it.
TEST_F(TimelineTest, TheExportNamesEveryFileItWrites) {
  add_face(s, identity_presets(*s.kit)[1]);
  two_keys();
  const std::string out = dir + "/ANIM.GLB";
  const std::vector<std::string> planned = animation_files(s, out, {1, 0, 1});
  ASSERT_EQ(planned, (std::vector<std::string>{out, dir + "/ANIM_face1.GLB"}));
  const auto files = export_animation(s, out, {1, 0, 1});
  EXPECT_EQ(files, planned) << "the dialog's list is what is written";
  for (const std::string& f : files) EXPECT_EQ(read_gltf(f).target_names, arkit_camel_names()) << f;
  EXPECT_EQ(exported_animation_notice(files), "exported the animation: " + out + ", ANIM_face1.GLB");
  EXPECT_EQ(exported_animation_notice({out}), "exported the animation: " + out);
  EXPECT_EQ(animation_files(s, dir + "/w.CSV", {0, 1}), (std::vector<std::string>{dir + "/w.CSV"}));

  // Through the dialog: Ctrl+E, the path typed, Enter; the notice is the files'.
  s.timeline.export_open = true;
  s.timeline.export_path = dir + "/dialog.glb";
  for (int k = 0; k < 3; ++k) ui.frame(s);  // open, the path field focused
  ASSERT_TRUE(ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId | ImGuiPopupFlags_AnyPopupLevel));
  ui.key(s, 257);  // Enter
  EXPECT_TRUE(fs::exists(dir + "/dialog.glb")) << s.error;
  EXPECT_TRUE(fs::exists(dir + "/dialog_face1.glb")) << s.error;
  EXPECT_EQ(s.notice, "exported the animation: " + dir + "/dialog.glb, dialog_face1.glb") << s.error;
}

TEST_F(TimelineTest, ExportWritesGlbThatTheReaderLoadsWithTheSampledAnimation) {
  add_face(s, identity_presets(*s.kit)[1]);
  two_keys();
  s.timeline.playhead = 2.0;
  drag_point("brow_left_upper_1", 0, 0.4);
  set_key(s);
  set_interp(s, {1}, Interp::Step);
  const std::string out = dir + "/anim.glb";
  const auto files = export_animation(s, out, {0, 1});
  ASSERT_EQ(files, (std::vector<std::string>{out, dir + "/anim_face1.glb"}));
  // The reference: the keys in ARKit form (per key), sampled by src/mien/anim.
  std::vector<Key> ref;
  for (const Key& k : s.doc.animation.keys) {
    Key a = k;
    a.weights = arkit_from_ict(k.weights.transpose(), s.db->weight_names).row(0).transpose();
    ref.push_back(a);
  }
  const Eigen::VectorXd T = sample_times(ref, 30);
  ASSERT_EQ(T.size(), 61);
  for (const std::string& f : files) {
    const GltfMesh g = read_gltf(f);
    ASSERT_EQ(g.target_names, arkit_camel_names()) << f;
    ASSERT_EQ(g.animation.times.size(), T.size()) << f;
    EXPECT_LT((g.animation.times - T).cwiseAbs().maxCoeff(), 1e-6) << f;
    ASSERT_EQ(g.animation.weights.cols(), 52);
    for (int fr : {0, 15, 31, 45, 60}) {
      const Eigen::VectorXd w = evaluate(ref, T(fr));
      EXPECT_LT((g.animation.weights.row(fr).transpose() - w).cwiseAbs().maxCoeff(), 1e-6) << f << " frame " << fr;
    }
  }
  EXPECT_NE(read_gltf(files[0]).V, read_gltf(files[1]).V) << "each face its own identity";
  // Live Link CSV: one row per frame, the same weights.
  export_animation(s, dir + "/anim.csv", {});
  const Take take = read_livelink(dir + "/anim.csv");
  ASSERT_EQ(take.weights.rows(), 61);
  EXPECT_LT((take.weights.row(15).transpose() - evaluate(ref, 0.5)).cwiseAbs().maxCoeff(), 1e-4);
  // Nothing to export, or no face chosen: an error, nothing written.
  EXPECT_THROW(export_animation(s, dir + "/none.glb", {}), InvalidInput);
  EXPECT_FALSE(fs::exists(dir + "/none.glb"));
  s.doc.animation.keys.clear();
  EXPECT_THROW(export_animation(s, dir + "/empty.glb", {0}), InvalidInput);
  EXPECT_FALSE(fs::exists(dir + "/empty.glb"));
}
