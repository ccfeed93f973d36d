#pragma once
// Measuring a fit against a test character with exact expression displacements
// (data/test-characters: an ICT person remeshed to its own topology, shuffled, metres).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/fit/fit.h"

namespace mien {

class FaceKit;

/// A test character in the kit frame: mesh in cm (the file's metres × 100, the 1.6 m lift
/// removed by centring on the kit's head height is left to the fit's similarity), truth per
/// expression.
struct TestCharacter {
  Eigen::MatrixXd V;                       ///< #V×3, cm.
  Eigen::MatrixXi F;                       ///< #T×3.
  std::vector<std::string> expressions;    ///< names, in the truth's order.
  std::vector<Eigen::MatrixXd> truth;      ///< per expression #V×3 displacement, cm.
  std::vector<int> face_region;            ///< vertices in the kit's face region.
};

/// Reads PREFIX.obj(.gz), PREFIX.gt.json and PREFIX.deltas.f32(.gz); `to_cm` scales the
/// file's units (100 for metres). Throws InvalidInput / IoError naming the file.
TestCharacter read_test_character(const std::string& prefix, double to_cm = 100);

/// Per-expression transfer error over the truth's face region.
struct TransferError {
  std::vector<std::string> names;
  Eigen::VectorXd mean_mm;   ///< mean ‖error‖ per vertex, mm.
  Eigen::VectorXd truth_mm;  ///< mean ‖truth‖ per vertex, mm.
  Eigen::VectorXd relative;  ///< Σ‖error‖ / Σ‖truth‖.
  double overall_mm = 0;     ///< mean over expressions and vertices.
  double overall_relative = 0;  ///< Σ over all expressions and vertices.
};

/// Compares fit.deltas (kit order, matched by name) with the truth on its face region.
TransferError transfer_error(const FitResult& fit, const TestCharacter& c);

/// Landmarks "given by hand" for a test character, placed as a careful person would: for each
/// kit landmark vertex, the surface point whose true displacements under the 53 expressions
/// best match the kit's at that vertex (the kit's expressions are identity-independent).
/// Also returns, per landmark, the residual of that match (cm, RMS over the 159 numbers).
FitLandmarks oracle_landmarks(const FaceKit& kit, const std::vector<int>& kit_landmarks, const TestCharacter& c,
                              Eigen::VectorXd* residual = nullptr);

}  // namespace mien
