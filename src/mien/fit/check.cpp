#include "mien/fit/check.h"

#include <nlohmann/json.hpp>

#include <Eigen/Dense>
#include <cstring>
#include <limits>

#include "mien/core/errors.h"
#include "mien/facekit/facekit.h"
#include "mien/fit/surface.h"
#include "mien/io/file.h"
#include "mien/io/obj.h"

namespace mien {

TestCharacter read_test_character(const std::string& prefix, double to_cm) {
  TestCharacter c;
  const Mesh m = read_obj(resolve_maybe_gz(prefix + ".obj"));
  c.V = m.V * to_cm;
  c.F = m.triangles();
  const std::string jpath = prefix + ".gt.json";
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(jpath));
    c.expressions = j.at("expressions").get<std::vector<std::string>>();
    c.face_region = j.at("face_region").get<std::vector<int>>();
    if (j.at("vertices").get<int>() != c.V.rows()) throw InvalidInput(jpath + ": vertex count differs from the mesh");
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(jpath + ": " + e.what());
  }
  for (int v : c.face_region)
    if (v < 0 || v >= c.V.rows()) throw InvalidInput(jpath + ": face_region vertex out of range");
  const std::string dpath = resolve_maybe_gz(prefix + ".deltas.f32");
  const std::string raw = read_file(dpath);
  const size_t nv = c.V.rows(), ne = c.expressions.size();
  if (raw.size() != ne * nv * 3 * sizeof(float))
    throw InvalidInput(dpath + ": expected " + std::to_string(ne * nv * 3 * 4) + " bytes, found " + std::to_string(raw.size()));
  std::vector<float> f(ne * nv * 3);
  std::memcpy(f.data(), raw.data(), raw.size());
  for (size_t e = 0; e < ne; ++e) {
    Eigen::MatrixXd T(nv, 3);
    for (size_t v = 0; v < nv; ++v)
      for (int k = 0; k < 3; ++k) T(v, k) = to_cm * f[(e * nv + v) * 3 + k];
    c.truth.push_back(T);
  }
  return c;
}

TransferError transfer_error(const FitResult& fit, const TestCharacter& c) {
  if (fit.rest.rows() != c.V.rows()) throw InvalidInput("transfer error: the fit is of another mesh");
  TransferError r;
  const size_t ne = c.expressions.size();
  r.names = c.expressions;
  r.mean_mm.resize(ne);
  r.truth_mm.resize(ne);
  r.relative.resize(ne);
  double se = 0, st = 0;
  for (size_t e = 0; e < ne; ++e) {
    const auto it = std::find(fit.expression_names.begin(), fit.expression_names.end(), c.expressions[e]);
    if (it == fit.expression_names.end()) throw InvalidInput("transfer error: the fit has no " + c.expressions[e]);
    const int k = static_cast<int>(it - fit.expression_names.begin());
    double ee = 0, tt = 0;
    for (int v : c.face_region) {
      const Eigen::Vector3d d = fit.deltas.block<3, 1>(3 * v, k).cast<double>();
      const Eigen::Vector3d t = c.truth[e].row(v).transpose();
      ee += (d - t).norm();
      tt += t.norm();
    }
    r.mean_mm[e] = 10 * ee / c.face_region.size();
    r.truth_mm[e] = 10 * tt / c.face_region.size();
    r.relative[e] = tt > 0 ? ee / tt : 0;
    se += ee;
    st += tt;
  }
  r.overall_mm = 10 * se / (c.face_region.size() * ne);
  r.overall_relative = st > 0 ? se / st : 0;
  return r;
}

FitLandmarks oracle_landmarks(const FaceKit& kit, const std::vector<int>& kit_landmarks, const TestCharacter& c,
                              Eigen::VectorXd* residual) {
  const int ne = static_cast<int>(c.expressions.size()), nv = static_cast<int>(c.V.rows());
  std::vector<int> order(ne);
  for (int e = 0; e < ne; ++e) {
    order[e] = kit.expression_index(c.expressions[e]);
    if (order[e] < 0) throw InvalidInput("oracle landmarks: the kit has no " + c.expressions[e]);
  }
  // Signatures: 3·E numbers per vertex.
  Eigen::MatrixXd sig(nv, 3 * ne);
  for (int e = 0; e < ne; ++e) sig.middleCols(3 * e, 3) = c.truth[e];
  const Eigen::MatrixXd K = kit.expression_basis(kit_landmarks);  // (3·68)×E
  std::vector<std::vector<int>> around(nv);
  for (Eigen::Index t = 0; t < c.F.rows(); ++t)
    for (int k = 0; k < 3; ++k) around[c.F(t, k)].push_back(static_cast<int>(t));
  Eigen::MatrixXd P(68, 3);
  if (residual) residual->resize(68);
  for (int l = 0; l < 68; ++l) {
    Eigen::RowVectorXd s(3 * ne);
    for (int e = 0; e < ne; ++e) s.segment<3>(3 * e) = K.block<3, 1>(3 * l, order[e]).transpose();
    int best = 0;
    (sig.rowwise() - s).rowwise().squaredNorm().minCoeff(&best);
    // Refine inside the triangles around it: the barycentric blend of signatures nearest s.
    double best_err = std::numeric_limits<double>::infinity();
    Eigen::Vector3d best_p = c.V.row(best).transpose();
    for (int t : around[best]) {
      const int a = c.F(t, 0), b = c.F(t, 1), d = c.F(t, 2);
      Eigen::MatrixXd M(3 * ne, 2);
      M.col(0) = (sig.row(b) - sig.row(a)).transpose();
      M.col(1) = (sig.row(d) - sig.row(a)).transpose();
      Eigen::Vector2d uv = M.colPivHouseholderQr().solve((s - sig.row(a)).transpose());
      uv = uv.cwiseMax(0.0);
      if (uv.sum() > 1) uv /= uv.sum();
      const double err = (sig.row(a).transpose() + M * uv - s.transpose()).norm();
      if (err < best_err) {
        best_err = err;
        best_p = (1 - uv.sum()) * c.V.row(a).transpose() + uv.x() * c.V.row(b).transpose() + uv.y() * c.V.row(d).transpose();
      }
    }
    P.row(l) = best_p.transpose();
    if (residual) (*residual)[l] = best_err / std::sqrt(3.0 * ne);
  }
  return landmarks_from_points(P, c.V, c.F);
}

}  // namespace mien
