#include "mien/eval/eval.h"

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>

#include <chrono>
#include <random>
#include <sstream>

#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/deform/deform.h"
#include "mien/search/search.h"

namespace mien {

void ErrorStats::add(double mm) {
  ++n_;
  sum_ += mm;
  max_ = std::max(max_, mm);
  hist_[std::min<long>(kBins, static_cast<long>(mm / kBin))]++;
}

void ErrorStats::merge(const ErrorStats& o) {
  for (int i = 0; i <= kBins; ++i) hist_[i] += o.hist_[i];
  n_ += o.n_;
  sum_ += o.sum_;
  max_ = std::max(max_, o.max_);
}

double ErrorStats::quantile(double q) const {
  if (!n_) return 0;
  const long target = static_cast<long>(std::ceil(q * n_));
  long acc = 0;
  for (int i = 0; i <= kBins; ++i)
    if ((acc += hist_[i]) >= target) return std::min(max_, (i + 1) * kBin);
  return max_;
}

double ErrorStats::cdf(double x) const {
  if (!n_) return 0;
  const long last = std::min<long>(kBins, static_cast<long>(x / kBin));
  long acc = 0;
  for (long i = 0; i <= last; ++i) acc += hist_[i];
  return static_cast<double>(acc) / n_;
}

std::vector<std::string> face_areas(const FaceKit& kit, const Layout& markers) {
  const std::map<std::string, std::string> area = {{"forehead", "brows"}, {"brow", "brows"}, {"eye", "eyes"},
                                                   {"nose", "nose"},      {"lip", "mouth"},  {"cheek", "cheeks"},
                                                   {"chin", "jaw"},       {"jaw", "jaw"}};
  const Eigen::MatrixXd& V = kit.neutral().V;
  std::vector<std::string> out(kit.face_region_size());
  for (int v = 0; v < kit.face_region_size(); ++v) {
    double best = 1e300;
    for (const auto& m : markers.points) {
      const double d = (V.row(v) - V.row(m.vertex)).squaredNorm();
      if (d < best) {
        best = d;
        auto it = area.find(m.region);
        out[v] = it == area.end() ? m.region : it->second;
      }
    }
  }
  return out;
}

std::vector<MethodResult> evaluate_loo(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                                       const MotionFrames& frames, const EvalOptions& opt,
                                       const std::function<void(const std::string&)>& log) {
  const int nF = kit.face_region_size();
  const std::vector<int> face = kit.face_region();
  for (const Layout* L : {&markers, &portrait})
    for (const auto& p : L->points)
      if (p.vertex >= nF) throw InvalidInput("eval: layout point " + p.name + " lies outside the face region");
  const Eigen::MatrixXd B = kit.expression_basis(face);  // 3nF×E
  Eigen::VectorXd base(3 * nF);
  for (int v = 0; v < nF; ++v) base.segment<3>(3 * v) = kit.neutral().V.row(v);
  const std::vector<std::string> areas = face_areas(kit, markers);
  // Face-region distance between weight vectors: ‖B(a−b)‖ = ‖U(a−b)‖ with BᵀB = UᵀU.
  Eigen::LLT<Eigen::MatrixXd> llt(B.transpose() * B + 1e-12 * Eigen::MatrixXd::Identity(B.cols(), B.cols()));
  if (llt.info() != Eigen::Success) throw SolverError("eval: Gram matrix not positive definite");
  const Eigen::MatrixXd U = llt.matrixU();
  const std::vector<int> mv = markers.vertices(), pv = portrait.vertices();
  const int num_takes = static_cast<int>(frames.take_names.size());
  if (num_takes < 2) throw InvalidInput("eval: leave-one-take-out needs at least 2 takes");

  std::vector<MethodResult> results;
  auto result_for = [&](const std::string& m, double s) -> MethodResult& {
    for (auto& r : results)
      if (r.method == m && r.sigma == s) return r;
    results.push_back({});
    results.back().method = m;
    results.back().sigma = s;
    return results.back();
  };
  for (double s : opt.noise_sigmas)
    for (const auto& m : opt.methods) result_for(m, s);

  for (int t = 0; t < num_takes; ++t) {
    const MotionFrames train = frames.select_take(t, false);
    const MotionFrames test = frames.select_take(t, true);
    if (test.size() == 0) continue;
    if (log) log("held out " + frames.take_names[t] + ": " + std::to_string(test.size()) + " frames");
    BuildOptions bo;
    if (opt.pca_dims > 0) bo.pca_dims = opt.pca_dims;
    const Database db = build_database(kit, markers, portrait, train, bo);
    std::unique_ptr<MarkerDeformer> deformer;
    if (opt.deformer == DeformerKind::Markers)
      deformer = std::make_unique<MarkerDeformer>(kit.neutral().V, mv, default_anchors(kit), RbfKernel::Linear, face);
    const Eigen::MatrixXd Ytrain = train.weights * U.transpose();
    const RefineSolver refiner(db, kit, opt.refine);

    for (double sigma : opt.noise_sigmas) {
      std::mt19937 rng(opt.seed * 7919u + static_cast<unsigned>(t) * 104729u + static_cast<unsigned>(sigma * 1e4));
      std::normal_distribution<double> noise(0.0, sigma > 0 ? sigma : 1.0);
      for (int i = 0; i < test.size(); i += opt.stride) {
        const Eigen::VectorXd w_true = test.weights.row(i).transpose();
        const Eigen::VectorXd truth = base + B * w_true;
        Eigen::RowVectorXd q = test.portraits.row(i);
        if (sigma > 0)
          for (Eigen::Index c = 0; c < q.size(); ++c) q(c) += noise(rng);
        for (const auto& method : opt.methods) {
          const auto t0 = std::chrono::steady_clock::now();
          Eigen::VectorXd w = Eigen::VectorXd::Zero(B.cols());
          Eigen::RowVectorXd mk = db.neutral_markers;
          if (method == "neutral") {
          } else if (method == "1nn" || method == "knn") {
            const Match m = match_portrait(db, q, method == "1nn" ? 1 : opt.K);
            w = m.expression.transpose();
            mk = m.markers;
          } else if (method == "oracle") {
            const Eigen::RowVectorXd y = (U * w_true).transpose();
            const Neighbors nb = knn_brute_force(Ytrain, y, opt.K);
            const auto wt = idw_weights(nb.distance);
            w = blend_rows(train.weights, nb.index, wt).transpose();
            mk = blend_rows(train.markers, nb.index, wt);
          } else if (method == "refine") {
            const Match m = refiner.solve(q);
            w = m.expression.transpose();
            mk = m.markers;
          } else if (method == "local-ridge") {
            const Match m = match_local_ridge(db, q, opt.ridge_K, opt.ridge_alpha);
            w = m.expression.transpose();
            mk = m.markers;
          } else if (method == "deform-only") {
            w = w_true;
            mk = test.markers.row(i);
          } else {
            throw InvalidInput("eval: unknown method '" + method + "'");
          }
          Eigen::VectorXd pred;
          if (opt.deformer == DeformerKind::Blendshapes) {
            pred = base + B * w;
          } else {
            const Eigen::RowVectorXd d = mk - db.neutral_markers;
            const Eigen::MatrixXd D = deformer->displacements(
                Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(d.data(), mv.size(), 3));
            pred = base;
            for (int v = 0; v < nF; ++v) pred.segment<3>(3 * v) += D.row(v).transpose();
          }
          MethodResult& r = result_for(method, sigma);
          r.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          ++r.frames;
          for (int v = 0; v < nF; ++v) {
            const double e = 10.0 * (pred.segment<3>(3 * v) - truth.segment<3>(3 * v)).norm();
            r.face.add(e);
            r.regions[areas[v]].add(e);
          }
          for (int v : mv) r.markers.add(10.0 * (pred.segment<3>(3 * v) - truth.segment<3>(3 * v)).norm());
          for (size_t k = 0; k < pv.size(); ++k)
            r.portrait.add(10.0 * (pred.segment<2>(3 * pv[k]) - q.segment<2>(2 * k).transpose()).norm());
        }
      }
    }
  }
  return results;
}

std::string results_markdown(const std::vector<MethodResult>& rs, bool regions) {
  std::ostringstream o;
  char buf[512];
  o << "| method | noise σ (cm) | face mean | face p95 | face max | markers mean | 2D query↔result mean |";
  std::vector<std::string> names;
  if (regions && !rs.empty())
    for (const auto& [k, v] : rs.front().regions) names.push_back(k);
  for (const auto& n : names) o << " " << n << " |";
  o << "\n|---|---|---|---|---|---|---|";
  for (size_t i = 0; i < names.size(); ++i) o << "---|";
  o << "\n";
  for (const auto& r : rs) {
    std::snprintf(buf, sizeof buf, "| %s | %.2f | %.3f | %.3f | %.2f | %.3f | %.3f |", r.method.c_str(), r.sigma,
                  r.face.mean(), r.face.quantile(0.95), r.face.max(), r.markers.mean(), r.portrait.mean());
    o << buf;
    for (const auto& n : names) {
      auto it = r.regions.find(n);
      std::snprintf(buf, sizeof buf, " %.3f |", it == r.regions.end() ? 0.0 : it->second.mean());
      o << buf;
    }
    o << "\n";
  }
  return o.str();
}

std::string results_json(const std::vector<MethodResult>& rs) {
  nlohmann::json j = nlohmann::json::array();
  auto stats = [](const ErrorStats& s) {
    return nlohmann::json{{"mean_mm", s.mean()}, {"p95_mm", s.quantile(0.95)}, {"max_mm", s.max()}, {"count", s.count()}};
  };
  for (const auto& r : rs) {
    nlohmann::json e{{"method", r.method},          {"sigma_cm", r.sigma},
                     {"face", stats(r.face)},        {"markers", stats(r.markers)},
                     {"portrait_2d", stats(r.portrait)}, {"frames", r.frames},
                     {"ms_per_frame", r.frames ? 1e3 * r.seconds / r.frames : 0.0}};
    for (const auto& [k, v] : r.regions) e["regions"][k] = stats(v);
    j.push_back(e);
  }
  return j.dump(2);
}

}  // namespace mien
