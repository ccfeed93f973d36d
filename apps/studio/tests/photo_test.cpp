// The reference photo (issue 13) in the studio's state and panels, under the null ImGui context:
// a real photo read, its face found by dlib, the kit fitted, the photo aligned under the
// portrait, "Fit to photo", and a landmark dragged on the canvas and refitted.
#include <gtest/gtest.h>
#include <imgui.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "mien/core/errors.h"
#include "mien/landmarks/exif.h"
#include "mien/landmarks/image_io.h"
#include "mien/photo/face_image.h"
#include "session.h"

#include "app_state.h"
#include "photo_panel.h"
#include "studio_fixture.h"

namespace fs = std::filesystem;
using namespace mien;
using namespace mien::studio;
using namespace mien::studio::testing;

namespace {
// Debian's python3-skimage (scripts/setup installs it): a smiling face, public domain.
const std::string kAstronaut = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";
}  // namespace

TEST_F(StudioTest, ReferencePhotoSitsUnderThePortraitAndPosesIt) {
  if (!fs::exists(kAstronaut)) GTEST_SKIP() << "no " << kAstronaut << " (apt-get install python3-skimage)";
  open_photo(s, kAstronaut);
  ASSERT_TRUE(s.photo.loaded());
  ASSERT_EQ(s.photo.landmarks.rows(), 68);
  EXPECT_LT(s.photo.fit.reprojection, 0.05);
  // The notice says how well the face fits in words (the miss over the eye span, in %), not as
  // "reprojection error 0.034" (a new user's pass, tidy21).
  EXPECT_EQ(photo_fit_words(0.034), "landmarks off by 3.4% of the eye span on average");
  EXPECT_NE(s.notice.find(": " + photo_fit_words(s.photo.fit.reprojection) + "; Fit to photo poses the portrait"),
            std::string::npos) << s.notice;
  EXPECT_EQ(s.notice.find("reprojection"), std::string::npos) << s.notice;
  // The two maps are inverse.
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(10, 20), Eigen::Vector2d(300, 411)})
    EXPECT_LT((portrait_to_photo(s.photo, photo_to_portrait(s.photo, px)) - px).norm(), 1e-9);

  const size_t undo = s.undo_stack.size();
  const Eigen::RowVectorXd neutral = s.doc.portrait;
  fit_portrait_to_photo(s);
  EXPECT_EQ(s.undo_stack.size(), undo + 1) << "Fit to photo is one undo step";
  EXPECT_GT((s.doc.portrait - neutral).cwiseAbs().maxCoeff(), 0.1);
  EXPECT_TRUE(s.doc.pinned.empty());
  const auto w = arkit_weights(s);
  EXPECT_GT(w.at("mouthSmileLeft"), 0.5) << "the astronaut smiles";
  EXPECT_GT(w.at("mouthSmileRight"), 0.5);
  // The photo lies under the portrait: its outer eye corners (dlib 36, 45) fall within 4 mm of
  // the portrait's, its mouth corners (48, 54) within 6 mm (the astronaut's smile is wider than
  // the kit's widest, which the fit reaches at weight 1).
  const std::vector<std::pair<int, const char*>> pairs = {{36, "eye_right_outer_corner"}, {45, "eye_left_outer_corner"},
                                                          {48, "lip_outer_corner_right"}, {54, "lip_outer_corner_left"}};
  for (const auto& [lm, name] : pairs) {
    const int i = point_named(*s.db, name);
    const Eigen::Vector2d on_photo = photo_to_portrait(s.photo, s.photo.landmarks.row(lm).transpose());
    EXPECT_LT((on_photo - s.doc.portrait.segment<2>(2 * i).transpose()).norm(), lm < 48 ? 0.4 : 0.6) << name;
  }

  // Landmarks mode: a drag on the canvas moves a landmark, not a portrait point, and refits.
  // dlib's lower-lip points (57, 66) dragged down 20 px: they become placed landmarks, trusted
  // more than dlib's, and the refit's lower lip follows most of the drag (docs/PHOTO.md).
  const Eigen::MatrixXd fitted0 = s.photo.fit.fitted, landmarks0 = s.photo.landmarks;
  const Eigen::RowVectorXd portrait = s.doc.portrait;
  s.photo.edit_landmarks = true;
  ui.frame(s);
  for (int lm : {57, 66}) {
    const Eigen::Vector2d cm = photo_to_portrait(s.photo, s.photo.landmarks.row(lm).transpose());
    const Eigen::Vector2d at = s.view.to_screen(cm.x(), cm.y());
    const Eigen::Vector2d before = s.photo.landmarks.row(lm).transpose();
    ui.mouse(s, at.x(), at.y(), false);
    ui.mouse(s, at.x(), at.y(), true);
    for (int k = 1; k <= 5; ++k) ui.mouse(s, at.x(), at.y() + 4.0 * k, true);
    ui.mouse(s, at.x(), at.y() + 20, false);
    EXPECT_GT(s.photo.landmarks(lm, 1), before.y() + 1) << "landmark " << lm << " moved down in the photo";
  }
  EXPECT_EQ(s.doc.portrait, portrait) << "Landmarks mode leaves the portrait's points alone";
  EXPECT_EQ(s.photo.placed, (std::vector<int>{57, 66}));
  for (int lm : {57, 66}) {
    const double moved = s.photo.landmarks(lm, 1) - landmarks0(lm, 1), followed = s.photo.fit.fitted(lm, 1) - fitted0(lm, 1);
    std::printf("[ photo ] landmark %d dragged %.1f px, the fit followed %.1f px\n", lm, moved, followed);
    EXPECT_GT(followed, 0.5 * moved) << "the refit's lower lip follows placed landmark " << lm;
  }
  // Landmarks not dragged keep their weight: the eye corners do not move with the lip.
  for (int lm : {36, 45}) EXPECT_LT((s.photo.fit.fitted.row(lm) - fitted0.row(lm)).norm(), 2.0) << lm;
  // A right-click on a placed landmark gives it back to dlib: its position, its weight, the fit.
  EXPECT_EQ(s.photo.detected, landmarks0) << "dlib's own points are kept";
  const double both_placed = s.photo.fit.fitted(57, 1);
  {
    const Eigen::Vector2d cm = photo_to_portrait(s.photo, s.photo.landmarks.row(57).transpose());
    const Eigen::Vector2d at = s.view.to_screen(cm.x(), cm.y());
    ui.click(s, Rect{static_cast<float>(at.x()) - 1, static_cast<float>(at.y()) - 1, 2, 2}, 1);
  }
  EXPECT_EQ(s.photo.placed, (std::vector<int>{66}));
  EXPECT_EQ(s.photo.landmarks.row(57), landmarks0.row(57));
  EXPECT_LT(s.photo.fit.fitted(57, 1), both_placed - 1) << "the refit lets landmark 57 go back (66 still holds the lip down)";

  // A file that is not a photo: one line naming it; the photo open stays.
  EXPECT_THROW(open_photo(s, "/nonexistent/photo.jpg"), std::exception);
  EXPECT_EQ(s.photo.path, kAstronaut);
  EXPECT_TRUE(is_image_path("a/B.JPG") && is_image_path("x.png") && !is_image_path("session.json"));
}

// With a photo open its controls are one row that fits the portrait panel at 1280 px, in the
// app's font: the close button wrapping onto a row of its own pushed the portrait 25 px down.
TEST_F(StudioTest, PhotoControlsAreOneRowThatFits) {
  if (!fs::exists(kAstronaut)) GTEST_SKIP() << "no " << kAstronaut << " (apt-get install python3-skimage)";
  ui.frame(s);
  const Rect before = s.widgets.at("portrait/canvas");
  open_photo(s, kAstronaut);
  ui.frame(s);
  ui.frame(s);
  const Rect canvas = s.widgets.at("portrait/canvas");
  const Rect show = s.widgets.at("photo/show");
  for (const char* k : {"photo/fit", "photo/landmarks", "photo/close"}) {
    ASSERT_TRUE(s.widgets.count(k)) << k;
    const Rect r = s.widgets.at(k);
    EXPECT_LT(std::abs((r.y + r.h / 2) - (show.y + show.h / 2)), 2.0f) << k << " is not on the photo row";
    EXPECT_LE(r.x + r.w, canvas.x + canvas.w + 0.5f) << k << " is cut off";
  }
  // The row costs the canvas one row of height, no more.
  EXPECT_LE(canvas.y - before.y, ImGui::GetFrameHeightWithSpacing() + 0.5f);
  // In a narrower window the row wraps, and the slider keeps room for its label.
  for (float width : {1280.0f, 1024.0f}) {
    ImGui::GetIO().DisplaySize = ImVec2(width, 640);
    ui.frame(s);
    ui.frame(s);
    const Rect o = s.widgets.at("photo/opacity");
    EXPECT_GE(o.w, ImGui::CalcTextSize("opacity 0.00").x) << width << " px: the label is cut";
    for (const char* k : {"photo/fit", "photo/landmarks", "photo/close"})
      EXPECT_LE(s.widgets.at(k).x + s.widgets.at(k).w, s.widgets.at("portrait/canvas").x + s.widgets.at("portrait/canvas").w + 0.5f)
          << k << " at " << width << " px";
  }
  ImGui::GetIO().DisplaySize = ImVec2(1280, 800);
}

// The opacity slider draws no handle over its label: its value is a fill behind the label, which
// is drawn whole at any value, and the fill ends where a click sets the value.
TEST_F(StudioTest, OpacitySliderShowsItsValueAsAFillBehindItsWholeLabel) {
  if (!fs::exists(kAstronaut)) GTEST_SKIP() << "no " << kAstronaut << " (apt-get install python3-skimage)";
  open_photo(s, kAstronaut);
  ui.frame(s);
  ui.frame(s);
  const Rect r = s.widgets.at("photo/opacity");
  // The vertices drawn inside the slider: fill, handle, label.
  auto inside = [&](ImU32 col, float* lo, float* hi) {
    int n = 0;
    *lo = 1e9f, *hi = -1e9f;
    const ImDrawData* dd = ImGui::GetDrawData();
    for (int l = 0; l < dd->CmdListsCount; ++l)
      for (const ImDrawVert& v : dd->CmdLists[l]->VtxBuffer)
        if (v.col == col && v.pos.x >= r.x - 0.5f && v.pos.x <= r.x + r.w + 0.5f && v.pos.y >= r.y - 0.5f &&
            v.pos.y <= r.y + r.h + 0.5f) {
          ++n;
          *lo = std::min(*lo, v.pos.x), *hi = std::max(*hi, v.pos.x);
        }
    return n;
  };
  ImGuiStyle& st = ImGui::GetStyle();
  for (float opacity : {0.0f, 0.45f, 0.9f, 1.0f}) {
    s.photo.opacity = opacity;
    ui.frame(s);
    float lo, hi;
    EXPECT_EQ(inside(ImGui::ColorConvertFloat4ToU32(st.Colors[ImGuiCol_SliderGrab]), &lo, &hi), 0) << "a handle at " << opacity;
    EXPECT_EQ(inside(ImGui::ColorConvertFloat4ToU32(st.Colors[ImGuiCol_SliderGrabActive]), &lo, &hi), 0) << opacity;
    ASSERT_GT(inside(kOpacityFill, &lo, &hi), 0) << "no fill at " << opacity;
    EXPECT_NEAR(hi, opacity_fill_end(r.x, r.x + r.w, opacity), 1.0f) << opacity;
    // The label, whole and centred: its glyphs span the text's width inside the slider.
    char label[32];
    std::snprintf(label, sizeof label, "opacity %.2f", opacity);
    ASSERT_GT(inside(ImGui::ColorConvertFloat4ToU32(st.Colors[ImGuiCol_Text]), &lo, &hi), 0) << "no label at " << opacity;
    EXPECT_NEAR(hi - lo, ImGui::CalcTextSize(label).x, 3.0f) << label;
    EXPECT_NEAR((lo + hi) / 2, r.x + r.w / 2, 2.0f) << label;
  }
  // A click sets the value whose fill ends under the cursor.
  const float x = r.x + 0.7f * r.w;
  ui.click(s, Rect{x - 0.5f, r.y, 1, r.h});
  EXPECT_NEAR(opacity_fill_end(r.x, r.x + r.w, s.photo.opacity), x, 1.0f) << s.photo.opacity;
}

// The UI's way in: the photo is read on a worker thread (dlib's model takes seconds to load) and
// comes out as the synchronous open gives it; a bad file leaves the open photo and names itself.
TEST_F(StudioTest, PhotoOpensOnAWorkerThreadAndErrorsNameTheFile) {
  if (!fs::exists(kAstronaut)) GTEST_SKIP() << "no " << kAstronaut << " (apt-get install python3-skimage)";
  start_open_photo(s, kAstronaut);
  EXPECT_TRUE(photo_job_running(s));
  EXPECT_FALSE(s.photo.loaded()) << "the photo arrives when the job is done, not before";
  EXPECT_THROW(start_open_photo(s, kAstronaut), InvalidInput) << "one job at a time";
  for (int k = 0; k < 3; ++k) ui.frame(s);  // the UI keeps drawing meanwhile
  wait_photo_job(s, 120);
  ASSERT_FALSE(photo_job_running(s));
  ASSERT_TRUE(s.photo.loaded()) << s.error;
  const Eigen::MatrixXd async = s.photo.landmarks;
  const Eigen::VectorXd w = s.photo.fit.weights;
  open_photo(s, kAstronaut);
  EXPECT_EQ(s.photo.landmarks, async);
  EXPECT_LT((s.photo.fit.weights - w).cwiseAbs().maxCoeff(), 1e-12);

  const std::string bad = (fs::temp_directory_path() / ("mien_not_a_photo_" + std::to_string(::getpid()) + ".png")).string();
  { std::ofstream(bad) << "not a png"; }
  s.error.clear();
  start_open_photo(s, bad);
  wait_photo_job(s, 60);
  EXPECT_NE(s.error.find(bad), std::string::npos) << s.error;
  EXPECT_EQ(s.error.find('\n'), std::string::npos) << "one line";
  EXPECT_EQ(s.notice.find("finding the face"), std::string::npos) << "no stale progress in the status line: " << s.notice;
  EXPECT_NE(s.notice.find(bad), std::string::npos) << "the failure in its place: " << s.notice;
  EXPECT_EQ(s.photo.path, kAstronaut) << "the open photo stays";
  fs::remove(bad);
}

// A session keeps its photo: path, landmarks (placed ones too), opacity, shown; reopening needs
// no detection and gives the same fit. A session whose photo is gone opens without it and says so.
TEST_F(StudioTest, SessionKeepsThePhotoAndItsLandmarks) {
  if (!fs::exists(kAstronaut)) GTEST_SKIP() << "no " << kAstronaut << " (apt-get install python3-skimage)";
  const std::string dir = (fs::temp_directory_path() / ("mien_photo_session_" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  const std::string photo = dir + "/face.png";
  fs::copy_file(kAstronaut, photo, fs::copy_options::overwrite_existing);
  open_photo(s, photo);
  s.photo.landmarks(57, 1) += 15;  // a landmark placed by hand
  s.photo.placed = {57};
  refit_photo(s);
  s.photo.opacity = 0.7f;
  s.photo.show = false;
  const PhotoRef before = s.photo;
  const std::string session = dir + "/s.json";
  save_session(s, session);

  close_photo(s);
  ASSERT_FALSE(s.photo.loaded());
  open_session(s, session);
  ASSERT_TRUE(s.photo.loaded()) << s.error;
  EXPECT_EQ(s.photo.path, before.path);
  EXPECT_LT((s.photo.landmarks - before.landmarks).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(s.photo.placed, before.placed);
  EXPECT_LT((s.photo.detected - before.detected).cwiseAbs().maxCoeff(), 1e-9) << "dlib's own points come back too";
  EXPECT_FLOAT_EQ(s.photo.opacity, 0.7f);
  EXPECT_FALSE(s.photo.show);
  EXPECT_LT((s.photo.fit.weights - before.fit.weights).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((s.photo.A - before.A).norm() + (s.photo.t - before.t).norm(), 1e-6) << "the photo sits where it sat";
  // Opened at start, the session says so: not the photo's "Fit to photo poses the portrait", which
  // would throw the session's edits away.
  init_state(s, *s.db, *s.kit);
  open_session_at_start(s, session);
  EXPECT_EQ(s.notice, "opened " + session);

  // Bad photo entries are refused before anything changes, naming the file and the field.
  nlohmann::json j = nlohmann::json::parse(std::ifstream(session));
  for (auto [field, value] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"landmarks", nlohmann::json::array({1, 2, 3})}, {"placed", {68}}, {"opacity", 2.0}, {"path", 7}}) {
    nlohmann::json k = j;
    k["photo"][field] = value;
    const std::string bad = dir + "/bad.json";
    std::ofstream(bad) << k.dump();
    try {
      open_session(s, bad);
      ADD_FAILURE() << "photo." << field << " = " << value.dump() << " accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("photo." + field), std::string::npos) << e.what();
    }
    EXPECT_TRUE(s.photo.loaded()) << "a refused session leaves the photo";
  }

  // The photo moved away: the session opens, without it, and the error names it.
  fs::remove(photo);
  s.error.clear();
  open_session(s, session);
  EXPECT_FALSE(s.photo.loaded());
  EXPECT_NE(s.error.find(photo), std::string::npos) << s.error;
  // A session without a photo closes the open one (the session is what the studio shows).
  open_photo(s, kAstronaut);
  nlohmann::json none = j;
  none.erase("photo");
  std::ofstream(dir + "/none.json") << none.dump();
  open_session(s, dir + "/none.json");
  EXPECT_FALSE(s.photo.loaded());
  fs::remove_all(dir);
}

// A photo of a wink (a render of the default face with its left eye shut: dlib leaves that eye
// open, the image shows it shut): Fit to photo shuts the left eye of every face, not the right.
TEST_F(StudioTest, FitToPhotoOfAWinkShutsThatEye) {
  Eigen::VectorXd w = Eigen::VectorXd::Zero(s.kit->num_expressions());
  w[s.kit->expression_index("eyeBlink_L")] = 1.0;
  const FaceRender r = render_face(s.kit->pose(s.kit->neutral().V, w), kit_render_triangles(*s.kit),
                                   kit_albedo(*s.kit, s.db->portrait_layout), 512, 512);
  const std::string path = (fs::temp_directory_path() / ("mien_wink_" + std::to_string(getpid()) + ".png")).string();
  write_png(path, r.image);
  open_photo(s, path);
  ASSERT_TRUE(s.photo.loaded());
  EXPECT_GT(s.photo.fit.weights[s.kit->expression_index("eyeBlink_L")], 0.7);
  fit_portrait_to_photo(s);
  const auto a = arkit_weights(s);
  EXPECT_GT(a.at("eyeBlinkLeft"), 0.5) << "the shut eye";
  EXPECT_LT(a.at("eyeBlinkRight"), 0.2) << "the open one";
  fs::remove(path);
}

// A phone's JPEG stored sideways with an EXIF Orientation tag (6: shown turned 90° clockwise)
// is read as shown, so it lies under the portrait upright: the photo-to-portrait map turns it
// by about the head's roll only (as the upright photo's does), and its pixels are the shown
// image's. The same pixels untagged (a photo stored turned, no tag) are found turned and drawn
// turned a quarter under the portrait, the face still on the portrait's.
TEST_F(StudioTest, PhoneJpegWithExifOrientationLiesUprightUnderThePortrait) {
  if (!fs::exists(kAstronaut)) GTEST_SKIP() << "no " << kAstronaut << " (apt-get install python3-skimage)";
  const RgbImage upright = read_image(kAstronaut);
  const std::string stored = encode_jpeg(orient_image(upright, 8), 95);  // 8 undoes 6
  const std::string dir = fs::temp_directory_path() / ("mien_exif_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::ofstream(dir + "/phone.jpg", std::ios::binary) << jpeg_with_orientation(stored, 6);
  std::ofstream(dir + "/untagged.jpg", std::ios::binary) << stored;
  auto turn_deg = [](const PhotoRef& p) { return std::atan2(p.A(1, 0), p.A(0, 0)) * 180 / M_PI; };
  open_photo(s, kAstronaut);
  const double roll = turn_deg(s.photo);
  open_photo(s, dir + "/phone.jpg");
  ASSERT_TRUE(s.photo.loaded());
  EXPECT_EQ(s.photo.image.rgb, orient_image(decode_image(stored, "stored.jpg"), 6).rgb);
  EXPECT_NEAR(turn_deg(s.photo), roll, 3) << "drawn upright";
  EXPECT_LT(s.photo.fit.reprojection, 0.05);
  open_photo(s, dir + "/untagged.jpg");
  ASSERT_TRUE(s.photo.loaded());
  EXPECT_NEAR(std::abs(std::remainder(turn_deg(s.photo) - roll, 360.0)), 90, 3) << "drawn turned a quarter";
  fit_portrait_to_photo(s);
  const auto w = arkit_weights(s);
  EXPECT_GT(w.at("mouthSmileLeft"), 0.5) << "the astronaut smiles, turned or not";
  fs::remove_all(dir);
}
