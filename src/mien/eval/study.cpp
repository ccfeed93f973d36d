#include "mien/eval/study.h"

#include <algorithm>
#include <sstream>

#include "mien/core/errors.h"
#include "mien/database/database.h"

namespace mien {

double StudyVariant::median_drags() const {
  if (drags.empty()) return 0;
  std::vector<int> d = drags;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

std::vector<StudyVariant> run_study(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                                    const MotionFrames& frames, const StudyOptions& opt,
                                    const std::function<void(const std::string&)>& log) {
  const int nF = kit.face_region_size();
  const std::vector<int> face = kit.face_region();
  const Eigen::MatrixXd B = kit.expression_basis(face);
  // Mean face-region vertex error (mm) between two weight vectors: B is linear.
  auto face_error = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const Eigen::VectorXd d = B * (a - b);
    double s = 0;
    for (int v = 0; v < nF; ++v) s += d.segment<3>(3 * v).norm();
    return 10.0 * s / nF;
  };
  std::vector<StudyVariant> vs(4);
  for (int i = 0; i < 4; ++i) {
    vs[i].propagation = i % 2;
    vs[i].library_start = i / 2;
    vs[i].name = std::string(i % 2 ? "propagation on" : "propagation off") + (i / 2 ? ", from library" : ", from neutral");
    vs[i].mean_error_after.assign(opt.max_drags + 1, 0.0);
  }
  const int num_takes = static_cast<int>(frames.take_names.size());
  if (num_takes < 2) throw InvalidInput("study: needs at least 2 takes");
  int total = 0;
  for (int t = 0; t < num_takes; ++t) {
    const MotionFrames test = frames.select_take(t, true);
    const int want = opt.targets / num_takes + (t < opt.targets % num_takes);
    if (want == 0 || test.size() == 0) continue;
    const Database db = build_database(kit, markers, portrait, frames.select_take(t, false));
    const PortraitSolver solver(db, kit, opt.solver);
    if (log) log("held out " + frames.take_names[t] + ": " + std::to_string(want) + " targets");
    for (int j = 0; j < want; ++j) {
      const int row = static_cast<int>((static_cast<long>(j) * test.size() + test.size() / 2) / want) % test.size();
      const Eigen::RowVectorXd target = test.portraits.row(row);
      const Eigen::VectorXd w_true = test.weights.row(row).transpose();
      const double floor = face_error(solver.solve(target).expression.transpose(), w_true);
      for (auto& v : vs) {
        Eigen::RowVectorXd cur = db.neutral_portrait;
        if (v.library_start)  // one click per category: the component closest to the target
          for (int c = 0; c < static_cast<int>(db.library.categories.size()); ++c) {
            int best = 0;
            double best_e = 1e300;
            for (int k = 0; k < db.library.categories[c].centres.rows(); ++k) {
              const Eigen::RowVectorXd p = db.library.assemble(cur, c, k);
              const double e = (p - target).squaredNorm();
              if (e < best_e) best_e = e, best = k;
            }
            cur = db.library.assemble(cur, c, best);
          }
        double err = face_error(solver.solve(cur).expression.transpose(), w_true);
        v.mean_error_after[0] += err;
        int used = err <= floor + opt.tolerance_mm ? 0 : -1;
        std::vector<int> placed;  // points the user has put on target stay pinned there
        for (int d = 1; d <= opt.max_drags; ++d) {
          if (used >= 0) {  // done: the error stays where it ended
            v.mean_error_after[d] += err;
            continue;
          }
          int worst = 0;
          double worst_e = -1;
          for (int p = 0; p < db.num_points(); ++p) {
            const double e = (cur.segment<2>(2 * p) - target.segment<2>(2 * p)).squaredNorm();
            if (e > worst_e) worst_e = e, worst = p;
          }
          placed.push_back(worst);
          cur = v.propagation ? db.propagation.propagate(cur, target, placed) : move_points(cur, target, {worst});
          err = face_error(solver.solve(cur).expression.transpose(), w_true);
          v.mean_error_after[d] += err;
          if (err <= floor + opt.tolerance_mm) used = d;
        }
        if (used < 0) used = opt.max_drags + 1;
        v.drags.push_back(used);
        v.successes += used <= opt.max_drags;
      }
      ++total;
    }
  }
  for (auto& v : vs)
    for (double& e : v.mean_error_after) e /= std::max(1, total);
  return vs;
}

std::string study_markdown(const std::vector<StudyVariant>& vs) {
  std::ostringstream o;
  char buf[256];
  o << "| variant | targets | median drags | success rate | mean error at start (mm) | after 5 | after 10 | after 30 |\n"
       "|---|---|---|---|---|---|---|---|\n";
  for (const auto& v : vs) {
    const auto& e = v.mean_error_after;
    auto at = [&](size_t d) { return e.empty() ? 0.0 : e[std::min(d, e.size() - 1)]; };
    std::snprintf(buf, sizeof buf, "| %s | %zu | %.0f%s | %.0f%% | %.3f | %.3f | %.3f | %.3f |\n", v.name.c_str(),
                  v.drags.size(), v.median_drags(), v.median_drags() + 1 > e.size() ? " (>max)" : "",
                  100 * v.success_rate(), at(0), at(5), at(10), at(e.size() - 1));
    o << buf;
  }
  return o.str();
}

}  // namespace mien
