#include "mien/character/character.h"

#include <algorithm>
#include <cmath>

#include "mien/core/errors.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"

namespace mien {

Eigen::RowVector3d MeshPoint::on(const Eigen::MatrixXd& V) const {
  Eigen::RowVector3d p = Eigen::RowVector3d::Zero();
  for (int k = 0; k < 3; ++k)
    if (w[k] != 0) p += w[k] * V.row(v[k]);
  return p;
}

int MeshPoint::nearest_vertex() const {
  int best = 0;
  for (int k = 1; k < 3; ++k)
    if (w[k] > w[best]) best = k;
  return v[best];
}

ExpressionDeltas::ExpressionDeltas(std::vector<std::string> names, const std::vector<Eigen::MatrixXd>& deltas,
                                   double tol)
    : names_(std::move(names)) {
  if (deltas.size() != names_.size()) throw InvalidInput("expression deltas: names and shapes differ in number");
  num_vertices_ = deltas.empty() ? 0 : static_cast<int>(deltas[0].rows());
  for (const auto& d : deltas)
    if (d.rows() != num_vertices_ || d.cols() != 3) throw InvalidInput("expression deltas: shapes differ in size");
  for (int v = 0; v < num_vertices_; ++v) {
    double m = 0;
    for (const auto& d : deltas) m = std::max(m, d.row(v).cwiseAbs().maxCoeff());
    if (m > tol) active_.push_back(v);
  }
  basis_.resize(3 * active_.size(), names_.size());
  for (size_t e = 0; e < deltas.size(); ++e)
    for (size_t a = 0; a < active_.size(); ++a)
      for (int k = 0; k < 3; ++k) basis_(3 * a + k, e) = static_cast<float>(deltas[e](active_[a], k));
  shapes_ = BlockedShapes(basis_);
  index_slots();
}

ExpressionDeltas::ExpressionDeltas(std::vector<std::string> names, int num_vertices, std::vector<int> active,
                                   Eigen::MatrixXf basis)
    : names_(std::move(names)), num_vertices_(num_vertices), active_(std::move(active)), basis_(std::move(basis)) {
  if (basis_.rows() != 3 * static_cast<Eigen::Index>(active_.size()) ||
      basis_.cols() != static_cast<Eigen::Index>(names_.size()))
    throw InvalidInput("expression deltas: the basis is not (3·active)×names");
  for (size_t a = 0; a < active_.size(); ++a)
    if (active_[a] < 0 || active_[a] >= num_vertices_ || (a && active_[a] <= active_[a - 1]))
      throw InvalidInput("expression deltas: active vertices must be ascending ids below the vertex count");
  shapes_ = BlockedShapes(basis_);
  index_slots();
}

void ExpressionDeltas::sum_into(const Eigen::VectorXd& w, Eigen::VectorXf& d) const {
  if (w.size() != num_expressions())
    throw InvalidInput("expression weights: " + std::to_string(w.size()) + " given, expected " +
                       std::to_string(num_expressions()));
  shapes_.sum(w, d);
}

void ExpressionDeltas::apply(const Eigen::MatrixXd* base, const Eigen::VectorXf& d, Eigen::MatrixXd& V) const {
  if (d.size() != shapes_.sum_size()) throw InvalidInput("expression deltas: the summed deltas have another size");
  if (V.rows() != num_vertices_ || V.cols() != 3)
    throw InvalidInput("expression deltas: the mesh has a different vertex count");
  // One write per active vertex, from `base` when given (no full copy of it).
  double* out[3] = {V.col(0).data(), V.col(1).data(), V.col(2).data()};
  const double* in[3] = {out[0], out[1], out[2]};
  if (base) in[0] = base->col(0).data(), in[1] = base->col(1).data(), in[2] = base->col(2).data();
  const float* x = d.data();
  for (const int v : vertex_of_slot_) {
    for (int c = 0; c < 3; ++c) out[c][v] = in[c][v] + x[c];
    x += 3;
  }
}

void ExpressionDeltas::index_slots() {
  vertex_of_slot_.clear();
  for (const int a : shapes_.order()) vertex_of_slot_.push_back(active_[a]);
}

void ExpressionDeltas::blend(const Eigen::MatrixXd* base, Eigen::MatrixXd& V, const Eigen::VectorXd& w) const {
  if (V.rows() != num_vertices_ || V.cols() != 3)
    throw InvalidInput("expression deltas: the mesh has a different vertex count");
  thread_local Eigen::VectorXf d;
  sum_into(w, d);
  apply(base, d, V);
}

void ExpressionDeltas::add_to(Eigen::MatrixXd& V, const Eigen::VectorXd& w) const { blend(nullptr, V, w); }

void ExpressionDeltas::pose_into(const Eigen::MatrixXd& rest, const Eigen::VectorXd& w, Eigen::MatrixXd& V) const {
  thread_local Eigen::VectorXf d;
  sum_into(w, d);
  pose_from_sum(rest, d, V);
}

void ExpressionDeltas::pose_from_sum(const Eigen::MatrixXd& rest, const Eigen::VectorXf& d, Eigen::MatrixXd& V) const {
  if (rest.rows() != num_vertices_ || rest.cols() != 3)
    throw InvalidInput("expression deltas: the rest shape has a different vertex count");
  if (V.rows() != rest.rows() || V.cols() != 3) V = rest;
  apply(&rest, d, V);
}

Eigen::MatrixXd ExpressionDeltas::delta(int e) const {
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(num_vertices_, 3);
  for (size_t a = 0; a < active_.size(); ++a)
    for (int k = 0; k < 3; ++k) D(active_[a], k) = basis_(3 * a + k, e);
  return D;
}

ExpressionDeltas ExpressionDeltas::remapped(const std::vector<int>& map) const {
  std::vector<int> row(num_vertices_, -1);
  for (size_t a = 0; a < active_.size(); ++a) row[active_[a]] = static_cast<int>(a);
  std::vector<int> active;
  for (size_t i = 0; i < map.size(); ++i) {
    if (map[i] < 0 || map[i] >= num_vertices_) throw InvalidInput("expression deltas: vertex map out of range");
    if (row[map[i]] >= 0) active.push_back(static_cast<int>(i));
  }
  Eigen::MatrixXf B(3 * active.size(), basis_.cols());
  for (size_t a = 0; a < active.size(); ++a) B.middleRows(3 * a, 3) = basis_.middleRows(3 * row[map[active[a]]], 3);
  return ExpressionDeltas(names_, static_cast<int>(map.size()), std::move(active), std::move(B));
}

Eigen::RowVectorXd FaceRig::marker_row(const Eigen::MatrixXd& V) const {
  Eigen::RowVectorXd r(3 * markers.size());
  for (size_t i = 0; i < markers.size(); ++i) r.segment<3>(3 * i) = markers[i].on(V);
  return r;
}

Eigen::RowVectorXd FaceRig::portrait_row(const Eigen::MatrixXd& V) const {
  Eigen::RowVectorXd r(2 * portrait.size());
  for (size_t i = 0; i < portrait.size(); ++i) r.segment<2>(2 * i) = portrait[i].on(V).head<2>();
  return r;
}

void FaceRig::check(std::size_t num_markers, std::size_t num_portrait, int num_expressions) const {
  const std::string who = "face '" + name + "'";
  if (!expressions) throw InvalidInput(who + " has no expressions");
  if (expressions->num_vertices() != num_vertices())
    throw InvalidInput(who + ": its expressions have " + std::to_string(expressions->num_vertices()) +
                       " vertices, its mesh " + std::to_string(num_vertices()));
  if (expressions->num_expressions() != num_expressions)
    throw InvalidInput(who + " has " + std::to_string(expressions->num_expressions()) + " expressions, expected " +
                       std::to_string(num_expressions));
  if (!markers.empty() && markers.size() != num_markers)
    throw InvalidInput(who + " has " + std::to_string(markers.size()) + " markers, the layout " +
                       std::to_string(num_markers));
  if (!portrait.empty() && portrait.size() != num_portrait)
    throw InvalidInput(who + " has " + std::to_string(portrait.size()) + " portrait points, the layout " +
                       std::to_string(num_portrait));
  auto ok = [&](const MeshPoint& p) {
    for (int k = 0; k < 3; ++k)
      if (p.v[k] < 0 || p.v[k] >= num_vertices() || !std::isfinite(p.w[k])) return false;
    return true;
  };
  for (const auto& p : markers)
    if (!ok(p)) throw InvalidInput(who + ": a marker lies off its mesh");
  for (const auto& p : portrait)
    if (!ok(p)) throw InvalidInput(who + ": a portrait point lies off its mesh");
  for (int a : anchors)
    if (a < 0 || a >= num_vertices()) throw InvalidInput(who + ": an anchor lies off its mesh");
  if (!mesh.V.allFinite()) throw InvalidInput(who + " has a non-finite vertex");
}

std::shared_ptr<const ExpressionDeltas> kit_expressions(const FaceKit& kit) {
  const std::vector<int>& active = kit.moving_vertices();
  Eigen::MatrixXf B = kit.expression_basis(active).cast<float>();
  return std::make_shared<const ExpressionDeltas>(kit.expression_names(), kit.num_vertices(), active, std::move(B));
}

FaceRig identity_rig(const FaceKit& kit, const std::shared_ptr<const ExpressionDeltas>& deltas,
                     const Layout& markers, const Layout& portrait, const std::vector<int>& anchors,
                     const std::string& name, const Eigen::VectorXd& c) {
  FaceRig r;
  r.name = name;
  r.mesh = kit.neutral();
  r.mesh.V = kit.identity_shape(c);
  r.expressions = deltas;
  for (int v : markers.vertices()) r.markers.push_back(MeshPoint::at_vertex(v));
  for (int v : portrait.vertices()) r.portrait.push_back(MeshPoint::at_vertex(v));
  r.anchors = anchors;
  return r;
}

}  // namespace mien
