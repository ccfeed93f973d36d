#include "mien/mocap/frames.h"

#include "mien/core/errors.h"

namespace mien {

void MotionFrames::append(const MotionFrames& o) {
  const int base = static_cast<int>(take_names.size());
  auto stack = [](Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
    if (a.size() == 0) { a = b; return; }
    if (a.cols() != b.cols()) throw InvalidInput("motion frames: widths differ");
    Eigen::MatrixXd c(a.rows() + b.rows(), a.cols());
    c << a, b;
    a.swap(c);
  };
  stack(markers, o.markers);
  stack(portraits, o.portraits);
  stack(weights, o.weights);
  for (int t : o.take) take.push_back(t + base);
  frame.insert(frame.end(), o.frame.begin(), o.frame.end());
  take_names.insert(take_names.end(), o.take_names.begin(), o.take_names.end());
}

MotionFrames MotionFrames::rows(const std::vector<int>& idx) const {
  MotionFrames m;
  m.take_names = take_names;
  m.markers.resize(idx.size(), markers.cols());
  m.portraits.resize(idx.size(), portraits.cols());
  m.weights.resize(idx.size(), weights.cols());
  for (size_t i = 0; i < idx.size(); ++i) {
    m.markers.row(i) = markers.row(idx[i]);
    m.portraits.row(i) = portraits.row(idx[i]);
    if (weights.cols()) m.weights.row(i) = weights.row(idx[i]);
    m.take.push_back(take[idx[i]]);
    m.frame.push_back(frame[idx[i]]);
  }
  return m;
}

MotionFrames MotionFrames::select_take(int t, bool keep) const {
  std::vector<int> idx;
  for (int i = 0; i < size(); ++i)
    if ((take[i] == t) == keep) idx.push_back(i);
  return rows(idx);
}

Eigen::RowVectorXd portrait_of(const Eigen::MatrixXd& V, const Layout& L) {
  Eigen::RowVectorXd p(2 * L.size());
  for (int i = 0; i < L.size(); ++i) {
    const int v = L.points[i].vertex;
    if (v < 0 || v >= V.rows()) L.check_vertices(static_cast<int>(V.rows()));  // throws, naming file and point
    p(2 * i) = V(v, 0);
    p(2 * i + 1) = V(v, 1);
  }
  return p;
}

Eigen::RowVectorXd markers_of(const Eigen::MatrixXd& V, const Layout& L) {
  Eigen::RowVectorXd m(3 * L.size());
  for (int i = 0; i < L.size(); ++i) {
    const int v = L.points[i].vertex;
    if (v < 0 || v >= V.rows()) L.check_vertices(static_cast<int>(V.rows()));  // throws, naming file and point
    m.segment<3>(3 * i) = V.row(v);
  }
  return m;
}

Eigen::MatrixXd portraits_from_take(const FaceKit& kit, const Layout& portrait, const Take& take) {
  const Eigen::MatrixXd W = ict_from_arkit(take.weights, kit.expression_names());
  const Eigen::MatrixXd X = kit.pose_vertices(W, portrait.vertices());  // xyz per point
  Eigen::MatrixXd P(X.rows(), 2 * portrait.size());
  for (int i = 0; i < portrait.size(); ++i) P.middleCols(2 * i, 2) = X.middleCols(3 * i, 2);
  return P;
}

MotionFrames frames_from_take(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                              const Take& take) {
  MotionFrames m;
  m.take_names = {take.name};
  m.weights = ict_from_arkit(take.weights, kit.expression_names());
  m.markers = kit.pose_vertices(m.weights, markers.vertices());
  m.portraits = portraits_from_take(kit, portrait, take);
  m.take.assign(m.weights.rows(), 0);
  for (int i = 0; i < m.weights.rows(); ++i) m.frame.push_back(i);
  return m;
}

}  // namespace mien
