// The reference photo (issue 13) in the studio's state and panels, under the null ImGui context:
// a real photo read, its face found by dlib, the kit fitted, the photo aligned under the
// portrait, "Fit to photo", and a landmark dragged on the canvas and refitted.
#include <gtest/gtest.h>
#include <imgui.h>

#include <filesystem>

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
  // The two maps are inverse.
  for (const Eigen::Vector2d px : {Eigen::Vector2d(10, 20), Eigen::Vector2d(300, 411)})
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
  // dlib's lower-lip points (57, 66) dragged down 20 px: the refit's lower lip follows (two
  // points of 68 against the fit's expression prior: by a few pixels, docs/PHOTO.md).
  const Eigen::MatrixXd fitted0 = s.photo.fit.fitted;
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
  for (int lm : {57, 66})
    EXPECT_GT(s.photo.fit.fitted(lm, 1), fitted0(lm, 1) + 1) << "the refit's lower lip follows landmark " << lm;

  // A file that is not a photo: one line naming it; the photo open stays.
  EXPECT_THROW(open_photo(s, "/nonexistent/photo.jpg"), std::exception);
  EXPECT_EQ(s.photo.path, kAstronaut);
  EXPECT_TRUE(is_image_path("a/B.JPG") && is_image_path("x.png") && !is_image_path("session.json"));
}
