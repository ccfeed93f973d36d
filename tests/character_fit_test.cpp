// Meshes that are not ours, rigged with no hint (dlib's landmarks on a frontal render, the kit
// fitted, its expressions carried over) and posed: the lids must close on the character's own
// eyes, the lips part on its own mouth, a smile widen and a frown lower the mouth corners.
// Measured at the portrait points the fit placed on the character (what the portrait and the
// solver see), on MediaPipe's canonical face (a 468-vertex mask) and MakeHuman's base body (a
// whole body in decimetres, quads).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "helpers.h"
#include "mien/character/rig.h"
#include "mien/facekit/facekit.h"
#include "mien/fit/check.h"
#include "mien/fit/fit.h"
#include "mien/import/import.h"
#include "mien/io/layout.h"
#include "mien/landmarks/mesh_landmarks.h"

namespace mien {
namespace {

// Portrait layout pairs (layouts/portrait.csv): eye upper_k over lower_k, inner lip upper_k
// over lower_k, the outer lip corners.
constexpr std::array<std::array<int, 2>, 4> kRightLid{{{17, 25}, {18, 24}, {19, 23}, {20, 22}}};
constexpr std::array<std::array<int, 2>, 4> kLeftLid{{{27, 35}, {28, 34}, {29, 33}, {30, 32}}};
constexpr std::array<std::array<int, 2>, 5> kInnerLip{{{60, 70}, {61, 69}, {62, 68}, {63, 67}, {64, 66}}};
constexpr int kCornerRight = 45, kCornerLeft = 53;  // lip_outer corners

class CharacterFitData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!test::have_default_data()) return;
    kit_ = std::make_unique<FaceKit>(FaceKit::load(test::data_dir() + "/ICT-FaceKit/FaceXModel"));
  }
  static void TearDownTestSuite() { kit_.reset(); }

  /// mien rig's fit path with no hint: automatic landmarks.
  static Character rig(const std::string& path) {
    const SourceMesh src = read_mesh(path);
    const PreparedMesh prep = prepare_mesh(src, FrameOptions{});
    const LandmarkDetector dlib;
    const FitLandmarks L = detect_landmarks(prep.fit_V, prep.fit_F, mesh_landmark_callback(dlib));
    const FitResult fit =
        fit_character(*kit_, test::data_dir() + "/ICT-FaceKit/FaceXModel", read_layout(default_layout_dir() + "/markers.csv"),
                      read_layout(default_layout_dir() + "/portrait.csv"), prep.fit_V, prep.fit_F, &L);
    return character_from_fit(src, prep, fit);
  }

  static Eigen::MatrixXd pose(const Character& c, const std::vector<std::pair<const char*, double>>& w) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(kit_->num_expressions());
    for (const auto& [name, value] : w) {
      const int e = kit_->expression_index(name);
      EXPECT_GE(e, 0) << name;
      if (e >= 0) x(e) = value;
    }
    Eigen::MatrixXd V = c.rig.rest();
    c.rig.expressions->add_to(V, x);
    return V;
  }

  /// Mean vertical gap (cm) between the upper and lower points of each pair.
  template <std::size_t N>
  static double gap(const Character& c, const Eigen::MatrixXd& V, const std::array<std::array<int, 2>, N>& pairs) {
    double g = 0;
    // The opening as the portrait shows it: upper point above lower, frontal y.
    for (const auto& p : pairs) g += c.rig.portrait[p[0]].on(V).y() - c.rig.portrait[p[1]].on(V).y();
    return g / N;
  }

  /// Every check, each with its figures in the message.
  static void check_character(const std::string& path) {
    const Character c = rig(path);
    ASSERT_EQ(c.rig.portrait.size(), 71u);
    const Eigen::MatrixXd rest = c.rig.rest();
    const Eigen::MatrixXd blink = pose(c, {{"eyeBlink_L", 1}, {"eyeBlink_R", 1}});
    const Eigen::MatrixXd jaw = pose(c, {{"jawOpen", 1}});
    const Eigen::MatrixXd smile = pose(c, {{"mouthSmile_L", 1}, {"mouthSmile_R", 1}});
    const Eigen::MatrixXd frown = pose(c, {{"mouthFrown_L", 1}, {"mouthFrown_R", 1}});

    std::printf("%s\n  lid gap open -> blink (cm): right %.3f -> %.3f, left %.3f -> %.3f\n", path.c_str(),
                gap(c, rest, kRightLid), gap(c, blink, kRightLid), gap(c, rest, kLeftLid), gap(c, blink, kLeftLid));
    for (const auto* lid : {&kRightLid, &kLeftLid}) {
      const double open = gap(c, rest, *lid), shut = gap(c, blink, *lid);
      EXPECT_GT(open, 0.2) << path << ": the eye is open at rest (lid gap " << open << " cm)";
      EXPECT_LT(std::abs(shut), 0.25 * open) << path << ": lids close on blink (gap " << open << " -> " << shut << " cm)";
    }
    const double lips = gap(c, rest, kInnerLip), parted = gap(c, jaw, kInnerLip);
    std::printf("  inner-lip gap neutral -> jaw open (cm): %.3f -> %.3f\n", lips, parted);
    EXPECT_GT(parted, lips + 1.0) << path << ": lips part on jaw open (inner gap " << lips << " -> " << parted << " cm)";
    const auto width = [&](const Eigen::MatrixXd& V) {
      return (c.rig.portrait[kCornerLeft].on(V) - c.rig.portrait[kCornerRight].on(V)).norm();
    };
    std::printf("  mouth width neutral -> smile (cm): %.3f -> %.3f\n", width(rest), width(smile));
    EXPECT_GT(width(smile), 1.1 * width(rest)) << path << ": a smile widens the mouth (" << width(rest) << " -> "
                                               << width(smile) << " cm)";
    const auto corners_y = [&](const Eigen::MatrixXd& V) {
      return 0.5 * (c.rig.portrait[kCornerLeft].on(V).y() + c.rig.portrait[kCornerRight].on(V).y());
    };
    std::printf("  mouth corners' height neutral -> frown (cm): %.3f -> %.3f\n", corners_y(rest), corners_y(frown));
    EXPECT_LT(corners_y(frown), corners_y(rest) - 0.1) << path << ": a frown lowers the corners (" << corners_y(rest)
                                                      << " -> " << corners_y(frown) << " cm)";
  }

  static std::unique_ptr<FaceKit> kit_;
};
std::unique_ptr<FaceKit> CharacterFitData::kit_;

TEST_F(CharacterFitData, MediaPipeFaceRiggedWithNoHintBlinksOpensAndSmiles) {
  MIEN_REQUIRE_DATA();
  check_character(test::data_dir() + "/mediapipe-face-geometry/canonical_face_model.obj");
}

TEST_F(CharacterFitData, MakeHumanBodyRiggedWithNoHintBlinksOpensAndSmiles) {
  MIEN_REQUIRE_DATA();
  check_character(test::data_dir() + "/makehuman/makehuman_base_body.obj.gz");
}

// The test character (an ICT person remeshed, with the exact displacement of every expression)
// rigged with dlib's landmarks instead of hand-placed ones: the target, ≤ 0.10 overall.
TEST_F(CharacterFitData, TestCharacterWithAutomaticLandmarksWithinTarget) {
  MIEN_REQUIRE_DATA();
  const std::string prefix = test::data_dir() + "/test-characters/ict_person_remeshed";
  if (!std::filesystem::exists(prefix + ".obj.gz")) GTEST_SKIP() << "test character missing: run scripts/fetch-data";
  const TestCharacter ch = read_test_character(prefix);
  const LandmarkDetector dlib;
  const FitLandmarks L = detect_landmarks(ch.V, ch.F, mesh_landmark_callback(dlib));
  ASSERT_EQ(L.source, "automatic");
  const FitResult fit = fit_character(*kit_, test::data_dir() + "/ICT-FaceKit/FaceXModel",
                                      read_layout(default_layout_dir() + "/markers.csv"),
                                      read_layout(default_layout_dir() + "/portrait.csv"), ch.V, ch.F, &L);
  const TransferError e = transfer_error(fit, ch);
  std::printf("automatic landmarks: overall relative %.3f, %.3f mm\n", e.overall_relative, e.overall_mm);
  EXPECT_LE(e.overall_relative, 0.10);
}

}  // namespace
}  // namespace mien
