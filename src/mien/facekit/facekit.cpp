#include "mien/facekit/facekit.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <future>
#include <random>
#include <thread>

#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"

namespace mien {

FaceKit::FaceKit(Mesh neutral, std::vector<std::string> names,
                 const std::vector<Eigen::MatrixXd>& expressions,
                 const std::vector<Eigen::MatrixXd>& identities)
    : neutral_(std::move(neutral)), names_(std::move(names)) {
  const int nv = num_vertices();
  face_region_ = std::min(face_region_, nv);
  if (expressions.size() != names_.size()) throw InvalidInput("face kit: names and shapes differ in count");
  for (const auto& E : expressions)
    if (E.rows() != nv || E.cols() != 3) throw InvalidInput("face kit: an expression shape has a different vertex count");
  active_row_.assign(nv, -1);
  for (int v = 0; v < nv; ++v) {
    bool moves = false;
    for (const auto& E : expressions)
      if ((E.row(v) - neutral_.V.row(v)).cwiseAbs().maxCoeff() > 1e-7) { moves = true; break; }
    if (moves) {
      active_row_[v] = static_cast<int>(active_.size());
      active_.push_back(v);
    }
  }
  deltas_.resize(3 * active_.size(), names_.size());
  for (size_t e = 0; e < expressions.size(); ++e)
    for (size_t a = 0; a < active_.size(); ++a)
      for (int c = 0; c < 3; ++c)
        deltas_(3 * a + c, e) = static_cast<float>(expressions[e](active_[a], c) - neutral_.V(active_[a], c));
  identity_deltas_.resize(3 * nv, identities.size());
  for (size_t k = 0; k < identities.size(); ++k) {
    if (identities[k].rows() != nv) throw InvalidInput("face kit: an identity shape has a different vertex count");
    for (int v = 0; v < nv; ++v)
      for (int c = 0; c < 3; ++c)
        identity_deltas_(3 * v + c, k) = static_cast<float>(identities[k](v, c) - neutral_.V(v, c));
  }
}

FaceKit FaceKit::load(const std::string& dir, int max_identities) {
  namespace fs = std::filesystem;
  const std::string index_path = resolve_maybe_gz(dir + "/vertex_indices.json", "the face kit's list of expressions");
  nlohmann::json index;
  try {
    index = nlohmann::json::parse(read_file(index_path));
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(index_path + ": not valid JSON (" + e.what() + ")");
  }
  if (!index.contains("expressions") || !index["expressions"].is_array())
    throw InvalidInput(index_path + ": no 'expressions' list");
  std::vector<std::string> names;
  try {
    names = index["expressions"].get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception&) {
    throw InvalidInput(index_path + ": 'expressions' is not a list of names");
  }
  std::vector<std::string> id_paths;
  for (int k = 0; k < max_identities; ++k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "/identity%03d.obj", k);
    std::string p = dir + buf;
    if (!fs::exists(p) && !fs::exists(p + ".gz")) break;
    id_paths.push_back(resolve_maybe_gz(p));
  }
  std::vector<std::string> paths{resolve_maybe_gz(dir + "/generic_neutral_mesh.obj", "the face kit's neutral mesh")};
  for (const auto& n : names)
    paths.push_back(resolve_maybe_gz(dir + "/" + n + ".obj", "the face kit's expression " + n + ", listed in vertex_indices.json"));
  paths.insert(paths.end(), id_paths.begin(), id_paths.end());

  // Parsing ~75 OBJs dominates start-up: spread it over the cores.
  std::vector<Mesh> meshes(paths.size());
  std::vector<std::exception_ptr> errors(paths.size());
  const unsigned nthreads = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  std::atomic<size_t> next{0};
  for (unsigned t = 0; t < nthreads; ++t)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < paths.size();) {
        try {
          meshes[i] = read_obj(paths[i]);
        } catch (...) {
          errors[i] = std::current_exception();
        }
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  const auto nv = meshes[0].V.rows();
  for (size_t i = 1; i < meshes.size(); ++i)
    if (meshes[i].V.rows() != nv)
      throw InvalidInput(paths[i] + ": has " + std::to_string(meshes[i].V.rows()) + " vertices, the neutral has " +
                         std::to_string(nv));
  std::vector<Eigen::MatrixXd> expr, ids;
  for (size_t i = 0; i < names.size(); ++i) expr.push_back(std::move(meshes[1 + i].V));
  for (size_t i = 0; i < id_paths.size(); ++i) ids.push_back(std::move(meshes[1 + names.size() + i].V));
  return FaceKit(std::move(meshes[0]), names, expr, ids);
}

Eigen::MatrixXd FaceKit::identity_shape(const Eigen::VectorXd& c) const {
  Eigen::MatrixXd V = neutral_.V;
  const int n = std::min<int>(c.size(), num_identities());
  if (n == 0) return V;
  Eigen::VectorXf d = identity_deltas_.leftCols(n) * c.head(n).cast<float>();
  for (int v = 0; v < num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) V(v, k) += d(3 * v + k);
  return V;
}

void FaceKit::add_expression(Eigen::MatrixXd& V, const Eigen::VectorXd& w) const {
  if (w.size() != num_expressions()) throw InvalidInput("expression weights: expected " + std::to_string(num_expressions()));
  // Only the shapes in use: solved weights are often exactly 0, and each column is ~0.2 MB.
  thread_local Eigen::VectorXf d;
  d.setZero(deltas_.rows());
  for (Eigen::Index e = 0; e < w.size(); ++e)
    if (w(e) != 0) d.noalias() += static_cast<float>(w(e)) * deltas_.col(e);
  for (size_t a = 0; a < active_.size(); ++a)
    for (int k = 0; k < 3; ++k) V(active_[a], k) += d(3 * a + k);
}

Eigen::MatrixXd FaceKit::pose(const Eigen::MatrixXd& rest, const Eigen::VectorXd& w) const {
  Eigen::MatrixXd V = rest;
  add_expression(V, w);
  return V;
}

Eigen::MatrixXd FaceKit::expression_basis(const std::vector<int>& ids) const {
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3 * ids.size(), num_expressions());
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || ids[i] >= num_vertices()) throw InvalidInput("vertex id " + std::to_string(ids[i]) + " out of range");
    const int a = active_row_[ids[i]];
    if (a >= 0) B.middleRows(3 * i, 3) = deltas_.middleRows(3 * a, 3).cast<double>();
  }
  return B;
}

Eigen::MatrixXd FaceKit::pose_vertices(const Eigen::MatrixXd& W, const std::vector<int>& ids) const {
  const Eigen::MatrixXd B = expression_basis(ids);
  Eigen::RowVectorXd base(3 * ids.size());
  for (size_t i = 0; i < ids.size(); ++i) base.segment<3>(3 * i) = neutral_.V.row(ids[i]);
  Eigen::MatrixXd out = W * B.transpose();
  out.rowwise() += base;
  return out;
}

std::vector<int> FaceKit::face_region() const {
  std::vector<int> ids(face_region_);
  for (int v = 0; v < face_region_; ++v) ids[v] = v;
  return ids;
}

int FaceKit::expression_index(const std::string& name) const {
  auto it = std::find(names_.begin(), names_.end(), name);
  return it == names_.end() ? -1 : static_cast<int>(it - names_.begin());
}

namespace {
// For each ARKit column, the kit expression indices it drives.
std::vector<std::vector<int>> arkit_targets(const std::vector<std::string>& names) {
  auto find = [&](const std::string& n) {
    auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
  };
  std::vector<std::vector<int>> out;
  for (const auto& a : arkit_names()) {
    std::string s = a;
    s[0] = static_cast<char>(std::tolower(s[0]));
    std::vector<int> t;
    auto strip = [&](const char* suf, const char* ict) {
      if (s.ends_with(suf)) {
        int i = find(s.substr(0, s.size() - strlen(suf)) + ict);
        if (i >= 0) t.push_back(i);
      }
    };
    strip("Left", "_L");
    strip("Right", "_R");
    if (t.empty()) {
      int i = find(s);
      if (i >= 0) t.push_back(i);
    }
    if (t.empty()) {  // one ARKit name for both sides (BrowInnerUp, CheekPuff)
      int l = find(s + "_L"), r = find(s + "_R");
      if (l >= 0) t.push_back(l);
      if (r >= 0) t.push_back(r);
    }
    out.push_back(t);
  }
  return out;
}
}  // namespace

Eigen::MatrixXd ict_from_arkit(const Eigen::MatrixXd& A, const std::vector<std::string>& names) {
  const auto targets = arkit_targets(names);
  if (A.cols() != static_cast<Eigen::Index>(targets.size())) throw InvalidInput("ARKit weights must have 52 columns");
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(A.rows(), names.size());
  for (size_t a = 0; a < targets.size(); ++a)
    for (int i : targets[a]) W.col(i) = A.col(a);
  return W;
}

Eigen::MatrixXd arkit_from_ict(const Eigen::MatrixXd& W, const std::vector<std::string>& names) {
  const auto targets = arkit_targets(names);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(W.rows(), targets.size());
  for (size_t a = 0; a < targets.size(); ++a) {
    for (int i : targets[a]) A.col(a) += W.col(i);
    if (!targets[a].empty()) A.col(a) /= static_cast<double>(targets[a].size());
  }
  return A;
}

Eigen::VectorXd random_identity(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd c(n);
  for (int i = 0; i < n; ++i) c(i) = std::clamp(g(rng), -2.0, 2.0);
  return c;
}

}  // namespace mien
