// Tests of the dlib landmark target and of the colour renders of faces it reads.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <random>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/image/sample.h"
#include "mien/landmarks/landmarks.h"
#include "mien/photo/face_image.h"

namespace mien {
namespace {

const char* kAstronaut = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png";
const char* kHopper = "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg";

const LandmarkDetector& detector() {
  static const LandmarkDetector d;  // loads the 100 MB model once per test binary
  return d;
}

double eye_distance(const Eigen::Matrix<double, 68, 2>& P) { return (P.row(36) - P.row(45)).norm(); }

// The facial layout every detection must have: eyes above the nose tip above the mouth,
// the subject's right (landmarks 36..41) on the image's left, points inside the face box.
void expect_face_shaped(const FaceLandmarks& f) {
  const auto& P = f.points;
  EXPECT_LT(P(36, 0), P(45, 0));
  EXPECT_LT(P(39, 0), P(42, 0));
  EXPECT_LT(std::max(P(36, 1), P(45, 1)), P(30, 1));
  EXPECT_LT(P(30, 1), P(62, 1));
  EXPECT_LT(P(62, 1), P(8, 1));
  Eigen::AlignedBox2d grown = f.box;
  grown.extend(f.box.min() - 0.3 * f.box.sizes());
  grown.extend(f.box.max() + 0.3 * f.box.sizes());
  for (int i = 0; i < 68; ++i) EXPECT_TRUE(grown.contains(P.row(i).transpose())) << "landmark " << i;
}

// MIEN_DLIB_MODEL as the tests were started with it (read before any test runs).
const std::optional<std::string>& model_env_at_start() {
  static const std::optional<std::string> v = [] {
    const char* e = std::getenv("MIEN_DLIB_MODEL");
    return e ? std::optional<std::string>(e) : std::nullopt;
  }();
  return v;
}
[[maybe_unused]] const bool kModelEnvRead = (model_env_at_start(), true);

TEST(LandmarksTest, ModelIsFound) {
  const std::string path = find_landmark_model();
  EXPECT_TRUE(std::filesystem::is_regular_file(path)) << path;
  // The user's MIEN_DLIB_MODEL comes first, and the tests that set their own leave it as it was
  // (they unset it: a model found only there was lost to every later test; --gtest_repeat=2 shows it).
  const char* env = std::getenv("MIEN_DLIB_MODEL");
  EXPECT_EQ(env ? std::optional<std::string>(env) : std::nullopt, model_env_at_start());
  if (env && *env) {
    EXPECT_EQ(path, env);
  }
}

// Sets MIEN_DLIB_MODEL for one test and puts back what the user had.
struct ModelEnv {
  std::optional<std::string> saved = model_env_at_start();
  ~ModelEnv() {
    if (saved) ::setenv("MIEN_DLIB_MODEL", saved->c_str(), 1);
    else ::unsetenv("MIEN_DLIB_MODEL");
  }
};

TEST(LandmarksTest, ModelMissingSaysHowToInstall) {
  const ModelEnv restore;
  ::setenv("MIEN_DLIB_MODEL", "/nonexistent/model.dat", 1);
  try {
    find_landmark_model();
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("MIEN_DLIB_MODEL=/nonexistent/model.dat: no such file"), std::string::npos) << m;
    EXPECT_NE(m.find("libdlib-data"), std::string::npos) << m;  // how to get it, as --model's miss says
  }
  ::unsetenv("MIEN_DLIB_MODEL");
  try {  // --model: a path that is not there is said so, with how to install the model
    LandmarkDetector d("/nonexistent/model.dat");
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/nonexistent/model.dat: no such file"), std::string::npos) << m;
    EXPECT_NE(m.find("libdlib-data"), std::string::npos) << m;
  }
  // A folder for the file (--model DIR, MIEN_DLIB_MODEL=DIR): said to be a folder, not missing.
  const std::string dir = test::temp_dir("landmarks_model_dir");
  try {
    LandmarkDetector d(dir);
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(dir + ": a folder, not a shape predictor file"), std::string::npos) << e.what();
  }
  ::setenv("MIEN_DLIB_MODEL", dir.c_str(), 1);
  try {
    find_landmark_model();
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(dir + ": a folder"), std::string::npos) << e.what();
  }
  ::unsetenv("MIEN_DLIB_MODEL");
}

TEST(LandmarksTest, BadImageFilesNameTheFile) {
  const std::string dir = test::temp_dir("landmarks_bad");
  const std::string text = dir + "/not_an_image.png";
  std::ofstream(text) << "hello";
  std::ofstream(dir + "/empty.png").flush();
  std::vector<std::string> files = {text, dir + "/missing.jpg", dir + "/empty.png"};
  // A JPEG cut short (a copy stopped mid-way, Session 21's closure audit): said to be unreadable,
  // not decoded to a part-grey image and fitted. Cut at a third, a half and nine tenths.
  if (std::filesystem::exists(kHopper)) {
    std::ifstream in(kHopper, std::ios::binary);
    const std::string jpeg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (int tenths : {3, 5, 9}) {
      files.push_back(dir + "/cut" + std::to_string(tenths) + ".jpg");
      std::ofstream(files.back(), std::ios::binary) << jpeg.substr(0, jpeg.size() * tenths / 10);
    }
  }
  for (const std::string& p : files) {
    try {
      read_image(p);
      ADD_FAILURE() << p;
    } catch (const InvalidInput& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(p + ": ", 0), 0u) << m;  // one line, the file first
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  }
}

// A damaged PNG (stb checks no CRC: it decoded to garbage pixels, then fitted or "no face found"), one cut at
// a chunk's end (stb failed with an empty reason) and a folder: each a one-line error naming the
// file and saying what is wrong; the intact file reads.
TEST(LandmarksTest, CorruptTruncatedPngAndFolderSayWhy) {
  const std::string dir = test::temp_dir("landmarks_corrupt");
  RgbImage im(64, 48);
  std::mt19937 rng(3);
  for (auto& b : im.rgb) b = static_cast<std::uint8_t>(rng() % 4 * 60);
  write_png(dir + "/ok.png", im);
  std::ifstream in(dir + "/ok.png", std::ios::binary);
  const std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t idat = png.find("IDAT"), iend = png.find("IEND");
  ASSERT_NE(idat, std::string::npos);
  ASSERT_NE(iend, std::string::npos);
  std::string bad = png;
  bad[idat + 4 + 40] ^= 0x10;  // one bit inside the compressed pixels
  std::ofstream(dir + "/corrupt.png", std::ios::binary) << bad;
  std::ofstream(dir + "/cut.png", std::ios::binary) << png.substr(0, iend - 4);  // every chunk whole, no IEND
  EXPECT_EQ(read_image(dir + "/ok.png").rgb, im.rgb);
  for (const auto& [file, why] : std::vector<std::pair<std::string, std::string>>{
           {dir + "/corrupt.png", "IDAT chunk fails its CRC"}, {dir + "/cut.png", "truncated"}, {dir, "a folder"}}) {
    try {
      read_image(file);
      ADD_FAILURE() << file << " read";
    } catch (const InvalidInput& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(file + ": ", 0), 0u) << m;
      EXPECT_NE(m.find(why), std::string::npos) << m;
      EXPECT_EQ(m.find("()"), std::string::npos) << m;
    }
  }
}

TEST(LandmarksTest, PngRoundTripIsExact) {
  RgbImage im(37, 21);
  std::mt19937 rng(7);
  for (auto& b : im.rgb) b = static_cast<std::uint8_t>(rng());
  const std::string path = test::temp_dir("landmarks_png") + "/x.png";
  write_png(path, im);
  const RgbImage back = read_image(path);
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 21);
  EXPECT_EQ(back.rgb, im.rgb);
}

TEST(LandmarksTest, NoFaceInNoise) {
  RgbImage im(640, 480);
  std::mt19937 rng(3);
  for (auto& b : im.rgb) b = static_cast<std::uint8_t>(96 + rng() % 64);
  EXPECT_FALSE(detector().detect(im).has_value());
}

TEST(LandmarksTest, PhotosGiveFaceShapedLandmarks) {
  for (const char* path : {kAstronaut, kHopper}) {
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " missing (python3-skimage, python-matplotlib-data)";
    const auto f = detector().detect(read_image(path));
    ASSERT_TRUE(f.has_value()) << path;
    EXPECT_GE(f->faces_found, 1);
    expect_face_shaped(*f);
    EXPECT_GT(eye_distance(f->points), 40) << path;  // both are close-up portraits
  }
}

// FaceLandmarks::score is the kept face's (the largest), not the best-scoring one's: two faces on
// one canvas, the larger one blurred (a weaker detection), the smaller one sharp. The kept face's
// score is what it scores alone, on the same canvas at the same place (HOG scores a window by its
// own pixels), and the smaller face's higher score is not it.
TEST(LandmarksTest, ScoreIsTheKeptFacesNotTheBestOnes) {
  if (!std::filesystem::exists(kHopper)) GTEST_SKIP() << kHopper << " missing (python-matplotlib-data)";
  const RgbImage hopper = read_image(kHopper);  // 512×600, one close-up face
  const int W = 1024, H = 600;
  auto canvas = [&](bool large, bool small) {
    RgbImage c(W, H);
    std::fill(c.rgb.begin(), c.rgb.end(), std::uint8_t{128});
    if (large)  // 1:1, blurred by a 13×13 box
      for (int y = 0; y < hopper.height; ++y)
        for (int x = 0; x < hopper.width; ++x)
          for (int k = 0; k < 3; ++k) {
            int sum = 0, n = 0;
            for (int dy = -6; dy <= 6; ++dy)
              for (int dx = -6; dx <= 6; ++dx)
                if (x + dx >= 0 && y + dy >= 0 && x + dx < hopper.width && y + dy < hopper.height)
                  sum += hopper.at(x + dx, y + dy)[k], ++n;
            c.at(x, y)[k] = static_cast<std::uint8_t>(sum / n);
          }
    if (small) {  // halved (2×2 means), sharp, on the right
      const RgbImage half = box_downscaled(hopper, 2);
      for (int y = 0; y < half.height; ++y)
        for (int x = 0; x < half.width; ++x) std::copy_n(half.at(x, y), 3, c.at(600 + x, 100 + y));
    }
    return c;
  };
  const auto large = detector().detect(canvas(true, false), 0, false);
  const auto small = detector().detect(canvas(false, true), 0, false);
  const auto both = detector().detect(canvas(true, true), 0, false);
  ASSERT_TRUE(large && small && both);
  std::printf("[ score ] the large blurred face alone %.3f, the small sharp one alone %.3f; both: %d faces, kept %.0f px wide, score %.3f\n",
              large->score, small->score, both->faces_found, both->box.sizes().x(), both->score);
  ASSERT_EQ(both->faces_found, 2);
  EXPECT_NEAR(both->box.sizes().x(), large->box.sizes().x(), 1);  // the larger is kept
  EXPECT_NEAR(both->score, large->score, 0.02);
  EXPECT_GT(small->score, large->score + 0.1);  // the setup: the best face is not the kept one
}

TEST(LandmarksTest, DownscaledDetectionKeepsFullSizeLandmarks) {
  if (!std::filesystem::exists(kAstronaut)) GTEST_SKIP();
  const RgbImage small = read_image(kAstronaut);  // 512×512
  RgbImage big(2 * small.width, 2 * small.height);
  for (int y = 0; y < big.height; ++y)
    for (int x = 0; x < big.width; ++x) std::copy_n(small.at(x / 2, y / 2), 3, big.at(x, y));
  const auto full = detector().detect(big, 0);
  const auto down = detector().detect(big);  // detection on a 2× smaller copy
  ASSERT_TRUE(full && down);
  const double mean = (full->points - down->points).rowwise().norm().mean();
  EXPECT_LT(mean / eye_distance(full->points), 0.03);
}

TEST(LandmarksTest, RenderedKitFaceIsReadWhereTheKitSaysItsLandmarksAre) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const Layout lm = read_layout(default_layout_dir() + "/landmarks68.csv");
  ASSERT_EQ(lm.size(), 68);
  const Eigen::MatrixXd A = kit_albedo(kit, test::default_portrait());
  const FaceRender r = render_face(kit.neutral().V, kit_render_triangles(kit), A, 480, 480);
  write_png(test::temp_dir("landmarks_render") + "/neutral.png", r.image);
  const auto f = detector().detect(r.image);
  ASSERT_TRUE(f.has_value());
  expect_face_shaped(*f);
  Eigen::MatrixXd P(68, 3);
  for (int i = 0; i < 68; ++i) P.row(i) = kit.neutral().V.row(lm.points[i].vertex);
  const Eigen::MatrixXd truth = r.camera.project(P);
  // Inner landmarks (brows, nose, eyes, mouth): dlib agrees with the kit's own vertices.
  const double iod = (truth.row(36) - truth.row(45)).norm();
  const double inner = (f->points.bottomRows(51) - truth.bottomRows(51)).rowwise().norm().mean() / iod;
  EXPECT_LT(inner, 0.08);
}

}  // namespace
}  // namespace mien
