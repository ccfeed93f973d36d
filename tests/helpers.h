#pragma once
// Shared test helpers: tiny synthetic data, the default data folder, temporary files.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <random>
#include <string>

namespace mien::test {

/// The repo's data/ folder (fetched by scripts/fetch-data).
inline std::string data_dir() { return MIEN_DATA_DIR; }
inline bool have_default_data() {
  return std::filesystem::exists(data_dir() + "/ICT-FaceKit/FaceXModel/generic_neutral_mesh.obj.gz") ||
         std::filesystem::exists(data_dir() + "/ICT-FaceKit/FaceXModel/generic_neutral_mesh.obj");
}
#define MIEN_REQUIRE_DATA() \
  if (!::mien::test::have_default_data()) GTEST_SKIP() << "default data missing: run scripts/fetch-data"

/// A fresh temporary folder for one test.
inline std::string temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("mien_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

/// #n×d matrix of N(0,1) entries from a fixed seed.
inline Eigen::MatrixXd gaussian(int n, int d, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd X(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) X(i, j) = g(rng);
  return X;
}

/// A unit-ish sphere mesh (UV sphere) of radius r: #V×3 points on it.
inline Eigen::MatrixXd sphere_points(int rings, int segments, double r) {
  Eigen::MatrixXd V((rings - 1) * segments + 2, 3);
  int k = 0;
  V.row(k++) << 0, r, 0;
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
      V.row(k++) << r * std::sin(th) * std::cos(ph), r * std::cos(th), r * std::sin(th) * std::sin(ph);
    }
  V.row(k++) << 0, -r, 0;
  return V;
}

}  // namespace mien::test
