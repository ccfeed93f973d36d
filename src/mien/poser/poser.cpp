#include "mien/poser/poser.h"

#include <algorithm>

#include "mien/core/errors.h"

namespace mien {

Match match_portrait(const Database& db, const Eigen::RowVectorXd& portrait, int K) {
  if (portrait.size() != 2 * db.num_points())
    throw InvalidInput("portrait has " + std::to_string(portrait.size() / 2) + " points, the database " +
                       std::to_string(db.num_points()));
  if (!portrait.allFinite()) throw InvalidInput("portrait has a non-finite coordinate");
  const Eigen::RowVectorXd c = db.pca.project(portrait);
  const Neighbors nb = db.nearest(c, K);
  Match m;
  m.frames = nb.index;
  m.distances = nb.distance;
  m.weights = idw_weights(nb.distance);
  m.markers = blend_rows(db.frames.markers, m.frames, m.weights);
  m.expression = blend_rows(db.frames.weights, m.frames, m.weights);
  m.distance_to_data = portrait_max_distance(portrait, db.frames.portraits.row(m.frames.front()));
  m.far = m.distance_to_data > db.far_distance;
  return m;
}

DeformerKind parse_deformer(const std::string& s) {
  if (s == "markers") return DeformerKind::Markers;
  if (s == "blendshapes") return DeformerKind::Blendshapes;
  throw InvalidInput("unknown deformer '" + s + "' (markers or blendshapes)");
}

std::vector<int> default_anchors(const FaceKit& kit, int n) {
  std::vector<char> moves(kit.num_vertices(), 0);
  for (int v : kit.moving_vertices()) moves[v] = 1;
  std::vector<int> still;
  for (int v = 0; v < kit.num_vertices(); ++v)
    if (!moves[v]) still.push_back(v);
  return farthest_point_sample(kit.neutral().V, still, n);
}

Poser::Poser(const Database& db, const FaceKit& kit) : db_(db), kit_(kit) {
  if (db.weight_names != kit.expression_names())
    throw InvalidInput("the database was built with a different face kit (expression names differ)");
  for (const auto& p : db.marker_layout.points)
    if (p.vertex >= kit.num_vertices()) throw InvalidInput("the database's markers do not fit this face kit");
  anchors_ = default_anchors(kit);
  kit_deltas_ = kit_expressions(kit);
}

int Poser::add_face(const std::string& name, const Eigen::VectorXd& identity) {
  auto rig = std::make_shared<FaceRig>(
      identity_rig(kit_, kit_deltas_, db_.marker_layout, db_.portrait_layout, anchors_, name, identity));
  const int i = add_rig(std::move(rig));
  faces_[i].identity = identity;
  return i;
}

int Poser::add_rig(std::shared_ptr<const FaceRig> rig) {
  if (!rig) throw InvalidInput("no face rig given");
  rig->check(db_.marker_layout.size(), db_.portrait_layout.size(), kit_.num_expressions());
  if (rig->expressions->names() != kit_.expression_names())
    throw InvalidInput("face '" + rig->name + "': its expressions are not the face kit's (names or order differ)");
  Face f;
  f.name = rig->name;
  f.rest = rig->rest();
  // The markers where they lie on the surface (a coarse mesh puts several near one vertex).
  // Only the vertices an expression moves may move, as on the built-in faces. A rig with no
  // markers placed (a file's own blendshapes) is posed by its blendshapes on either route.
  if (!rig->markers.empty()) {
    Eigen::MatrixXd points(rig->markers.size(), 3);
    for (size_t i = 0; i < rig->markers.size(); ++i) points.row(i) = rig->markers[i].on(f.rest);
    try {
      f.deformer = std::make_shared<MarkerDeformer>(f.rest, points, rig->anchors, RbfKernel::Linear,
                                                    rig->expressions->active());
    } catch (const SolverError& e) {
      throw SolverError("face '" + rig->name + "': " + e.what());
    }
  }
  f.posed = f.rest;
  f.rig = std::move(rig);
  faces_.push_back(std::move(f));
  return static_cast<int>(faces_.size()) - 1;
}

void Poser::remove_face(int i) {
  if (i < 0 || i >= static_cast<int>(faces_.size())) throw InvalidInput("no face " + std::to_string(i));
  faces_.erase(faces_.begin() + i);
}

namespace {
// A face without a marker deformer (degenerate markers, a rig of the file's own blendshapes) is
// posed by its blendshapes on either route.
bool by_blendshapes(const Face& f, DeformerKind kind) { return kind == DeformerKind::Blendshapes || !f.deformer; }
}  // namespace

void Poser::pose_into(const Face& f, const Match& m, DeformerKind kind, Eigen::MatrixXd& V) const {
  if (by_blendshapes(f, kind)) {
    // Only the vertices an expression moves are written: V holds the rest shape elsewhere
    // (pose() resets it when the route changes; a fresh V is sized to rest).
    f.rig->expressions->pose_into(f.rest, m.expression.transpose(), V);
    return;
  }
  const Eigen::Index M = db_.marker_layout.size();
  const Eigen::RowVectorXd d = m.markers - db_.neutral_markers;
  f.deformer->deform_into(Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(d.data(), M, 3), V);
}

Eigen::MatrixXd Poser::posed(int i, const Match& m, DeformerKind kind) const {
  Eigen::MatrixXd V;
  pose_into(faces_.at(i), m, kind, V);
  return V;
}

void Poser::pose(const Match& m, DeformerKind kind) {
  const bool reset = kind != last_kind_;  // the other route may have moved other vertices
  last_kind_ = kind;
  // Faces posed by blendshapes that share one expression set (every built-in identity shares
  // the kit's) share one sum of the shapes: the sum reads ~12 MB, each face's write 0.5 MB.
  std::vector<std::pair<const ExpressionDeltas*, Eigen::VectorXf>> sums;
  const Eigen::VectorXd w = m.expression.transpose();
  for (Face& f : faces_) {
    if (reset) f.posed = f.rest;
    if (!by_blendshapes(f, kind)) {
      pose_into(f, m, kind, f.posed);
      continue;
    }
    const ExpressionDeltas* x = f.rig->expressions.get();
    auto it = std::find_if(sums.begin(), sums.end(), [&](const auto& s) { return s.first == x; });
    if (it == sums.end()) {
      sums.emplace_back(x, Eigen::VectorXf());
      it = std::prev(sums.end());
      x->sum_into(w, it->second);
    }
    x->pose_from_sum(f.rest, it->second, f.posed);
  }
}

}  // namespace mien
