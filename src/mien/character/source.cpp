#include "mien/character/source.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "mien/core/errors.h"

namespace mien {

const char* part_kind_name(PartKind k) {
  switch (k) {
    case PartKind::Skin: return "skin";
    case PartKind::Eye: return "eye";
    case PartKind::Teeth: return "teeth";
    case PartKind::Other: return "other";
  }
  return "?";
}

PartKind part_kind_from_name(const std::string& name) {
  std::string s;
  for (char c : name) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto has = [&](const char* w) { return s.find(w) != std::string::npos; };
  // Lashes, brows and hair first: "eyelash" and "eyebrow" also contain "eye".
  if (has("lash") || has("brow") || has("hair") || has("beard") || has("tear") || has("lacrimal") || has("occlusion"))
    return PartKind::Other;
  if (has("eye") || has("cornea") || has("iris") || has("pupil") || has("sclera")) return PartKind::Eye;
  if (has("teeth") || has("tooth") || has("tongue") || has("gum") || has("mouth_interior")) return PartKind::Teeth;
  return PartKind::Skin;
}


namespace {

// Where the kit's head sits (the ICT neutral's bounding-box centre, cm): a character's
// head is moved there so the fit starts near the kit.
const Eigen::RowVector3d kKitHeadCentre(0.0, -2.40, 1.93);

// The turn that stands a file's up axis along +y (the front then comes from facing_rotation).
Eigen::Matrix3d up_rotation(const std::string& up) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (up == "z") R << 1, 0, 0, 0, 0, 1, 0, -1, 0;    // (x, y, z) → (x, z, −y): Blender's −y front faces +z
  if (up == "-z") R << 1, 0, 0, 0, 0, -1, 0, 1, 0;   // (x, −z, y): a head lying on its back in a Y-up file
  if (up == "-y") R << -1, 0, 0, 0, -1, 0, 0, 0, 1;  // (−x, −y, z): upside down, the front kept
  if (up == "x") R << 0, -1, 0, 1, 0, 0, 0, 0, 1;    // (−y, x, z): lying on its side, the front kept
  if (up == "-x") R << 0, 1, 0, -1, 0, 0, 0, 0, 1;   // (y, −x, z)
  return R;
}

Eigen::Matrix3d facing_rotation(const std::string& f) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (f == "-z") R << -1, 0, 0, 0, 1, 0, 0, 0, -1;
  if (f == "+x") R << 0, 0, -1, 0, 1, 0, 1, 0, 0;
  if (f == "-x") R << 0, 0, 1, 0, 1, 0, -1, 0, 0;
  return R;
}

}  // namespace

bool is_axis_rotation(const Eigen::Matrix3d& R) {
  for (int i = 0; i < 9; ++i) {
    const double a = std::abs(R.data()[i]);
    if (a > 1e-6 && std::abs(a - 1) > 1e-6) return false;
  }
  return true;
}

Eigen::Matrix3d nearest_axis_rotation(const Eigen::Matrix3d& R) {
  Eigen::Matrix3d best = Eigen::Matrix3d::Identity();
  double score = -1e300;
  int perm[3] = {0, 1, 2};
  do {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
      for (int i = 0; i < 3; ++i) P(i, perm[i]) = signs >> i & 1 ? -1 : 1;
      if (P.determinant() < 0) continue;
      const double s = P.cwiseProduct(R).sum();
      if (s > score) score = s, best = P;
    }
  } while (std::next_permutation(perm, perm + 3));
  return best;
}

Eigen::MatrixXd SourceFrame::to_kit(const Eigen::MatrixXd& V) const {
  Eigen::MatrixXd K = scale * V * R.transpose();
  K.rowwise() += t;
  return K;
}
Eigen::MatrixXd SourceFrame::to_source(const Eigen::MatrixXd& V) const {
  return ((V.rowwise() - t) * R / scale).eval();
}
Eigen::MatrixXd SourceFrame::delta_to_source(const Eigen::MatrixXd& D) const { return D * R / scale; }
Eigen::MatrixXd SourceFrame::delta_to_kit(const Eigen::MatrixXd& D) const { return scale * D * R.transpose(); }

std::vector<int> head_region(const Eigen::MatrixXd& V, bool full_body) {
  std::vector<int> all(V.rows());
  std::iota(all.begin(), all.end(), 0);
  if (!full_body || V.rows() == 0) return all;
  const double top = V.col(1).maxCoeff(), H = top - V.col(1).minCoeff();
  // The axis of the head: the centroid of the topmost 3% of the height.
  Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
  int n = 0;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 1) >= top - 0.03 * H) c += V.row(i), ++n;
  c /= std::max(n, 1);
  std::vector<int> out;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const double dx = V(i, 0) - c(0), dz = V(i, 2) - c(2);
    if (V(i, 1) >= top - 0.16 * H && dx * dx + dz * dz <= 0.12 * 0.12 * H * H) out.push_back(static_cast<int>(i));
  }
  return out;
}

SourceFrame detect_frame(const Eigen::MatrixXd& V, const FrameOptions& opt, const std::string& up_hint,
                         double cm_hint) {
  static const std::vector<std::string> units = {"auto", "m", "dm", "cm", "mm", "in"};
  static const std::vector<std::string> ups = {"auto", "y", "z", "-y", "-z", "x", "-x"};
  static const std::vector<std::string> facings = {"auto", "+z", "-z", "+x", "-x"};
  auto known = [](const std::vector<std::string>& l, const std::string& s) { return std::find(l.begin(), l.end(), s) != l.end(); };
  if (!known(units, opt.units)) throw InvalidInput("unknown units '" + opt.units + "' (m, dm, cm, mm, in or auto)");
  if (!known(ups, opt.up)) throw InvalidInput("unknown up axis '" + opt.up + "' (y, z, -y, -z, x, -x or auto)");
  if (!known(facings, opt.facing)) throw InvalidInput("unknown facing '" + opt.facing + "' (+z, -z, +x, -x or auto)");
  if (V.rows() < 4) throw InvalidInput("too few vertices to be a head");

  SourceFrame f;
  std::string why;  // the units part; up and facing say theirs in up_how / facing_how
  // Up.
  const Eigen::RowVector3d ext0 = V.colwise().maxCoeff() - V.colwise().minCoeff();
  if (opt.up != "auto") f.up = opt.up, f.up_how = "given";
  else if (up_hint == "y" || up_hint == "z") f.up = up_hint, f.up_how = "file";
  else if (ext0(2) > 2 * ext0(0) && ext0(2) > 2 * ext0(1)) f.up = "z", f.up_how = "tallest along z";
  else f.up = "y", f.up_how = "default";
  const Eigen::Matrix3d Ru = up_rotation(f.up);
  const Eigen::MatrixXd U = V * Ru.transpose();
  const Eigen::RowVector3d ext = U.colwise().maxCoeff() - U.colwise().minCoeff();
  if (ext.minCoeff() <= 0 && ext.maxCoeff() <= 0) throw InvalidInput("the mesh has no extent");
  // Full body or head.
  f.full_body = ext(1) > 3 * std::min(ext(0), ext(2));
  const double height = ext(1);
  if (height <= 0) throw InvalidInput("the mesh is flat along its up axis");
  // Units: the power of ten that makes the height most plausible.
  const double target = f.full_body ? 170.0 : 25.0;
  // A file's units that make the head no head (a cm model imported into Blender as metres and
  // exported: a 34 m head, whose renders show no face) are overruled by the power of ten.
  const bool hint_plausible = cm_hint > 0 && std::abs(std::log(height * cm_hint / target)) < std::log(5.0);
  if (opt.units != "auto") {
    f.units = opt.units;
    why += "units " + f.units + " (given)";
  } else if (hint_plausible) {
    f.units = "file";
    f.scale = cm_hint;
    why += std::to_string(cm_hint) + " cm/unit (file)";
  } else {
    if (cm_hint > 0)
      why += "the file's " + std::to_string(cm_hint) + " cm/unit would make it " + std::to_string(height * cm_hint) +
             " cm tall; ";
    std::vector<std::pair<std::string, double>> cands = {{"mm", 0.1}, {"cm", 1}, {"dm", 10}, {"m", 100}};
    // The file's unit off by a power of ten too: Blender writes an FBX's vertices in cm, so the
    // cm head it read as metres is 3,381 cm tall by the file, 0.01 of its unit in truth (and a
    // head modelled in mm, 33,800): none of the four named units makes either a head.
    if (cm_hint > 0)
      for (int k = -6; k <= 6; ++k) cands.emplace_back("file", cm_hint * std::pow(10.0, k));
    double best = 1e300;
    for (auto& [n, s] : cands) {
      const double d = std::abs(std::log(height * s / target));
      if (d < best - 1e-9) best = d, f.units = n, f.scale = s;  // a named unit wins a tie
    }
    if (f.units == "file")
      why += std::to_string(f.scale) + " cm/unit (a power of ten of the file's; height " + std::to_string(height) +
             " nearest " + (f.full_body ? "a body's 170 cm" : "a head's 25 cm") + ")";
    else
      why += "units " + f.units + " (height " + std::to_string(height) + " nearest " + (f.full_body ? "a body's 170 cm" : "a head's 25 cm") + ")";
  }
  if (f.units == "m") f.scale = 100;
  if (f.units == "dm") f.scale = 10;
  if (f.units == "cm") f.scale = 1;
  if (f.units == "mm") f.scale = 0.1;
  if (f.units == "in") f.scale = 2.54;
  // (A full body is said by frame_reason, from f.full_body: not here too, or the line says it twice.)
  // Facing: the nose sticks out farthest from the head's vertical axis.
  const std::vector<int> head = head_region(U, f.full_body);
  if (head.empty()) throw InvalidInput("no head region found");
  if (opt.facing != "auto") {
    f.facing = opt.facing;
    f.facing_how = opt.facing == "+z" ? "default" : "given";
  } else {
    Eigen::RowVector3d lo = U.row(head[0]), hi = lo;
    for (int i : head) lo = lo.cwiseMin(U.row(i)), hi = hi.cwiseMax(U.row(i));
    const double y0 = lo(1) + (hi(1) - lo(1)) / 3, y1 = lo(1) + 2 * (hi(1) - lo(1)) / 3;
    // The axis through the band's vertex centroid (a bounding-box centre would put the nose
    // tip and the back of the head at the same distance).
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    int n = 0;
    for (int i : head)
      if (U(i, 1) >= y0 && U(i, 1) <= y1) c += U.row(i), ++n;
    c /= std::max(n, 1);
    double best = -1;
    Eigen::RowVector2d dir(0, 1);
    for (int i : head) {
      if (U(i, 1) < y0 || U(i, 1) > y1) continue;
      const Eigen::RowVector2d d(U(i, 0) - c(0), U(i, 2) - c(2));
      if (d.norm() > best) best = d.norm(), dir = d;
    }
    if (std::abs(dir(0)) > std::abs(dir(1))) f.facing = dir(0) > 0 ? "+x" : "-x";
    else f.facing = dir(1) >= 0 ? "+z" : "-z";
    f.facing_how = "the nose's side";
  }
  f.R = facing_rotation(f.facing) * Ru;
  // Translation: the head's bounding-box centre onto the kit's.
  const Eigen::MatrixXd K = f.scale * V * f.R.transpose();
  Eigen::RowVector3d lo = K.row(head[0]), hi = lo;
  for (int i : head) lo = lo.cwiseMin(K.row(i)), hi = hi.cwiseMax(K.row(i));
  f.t = kKitHeadCentre - 0.5 * (lo + hi);
  f.units_text = why;
  f.reason = frame_reason(f);
  return f;
}

std::string frame_reason(const SourceFrame& f) {
  return "up " + f.up + " (" + f.up_how + "), " + f.units_text + (f.full_body ? ", a full body (head cut from its top)" : "") +
         ", facing " + f.facing + " (" + f.facing_how + ")" + (f.note.empty() ? "" : "; " + f.note);
}

Weld weld_vertices(const Eigen::MatrixXd& V, double tol) {
  Weld w;
  w.of.assign(V.rows(), -1);
  if (tol <= 0) tol = 1e-12;
  // Hash on a grid of cell tol; a match may lie in a neighbouring cell.
  struct Key {
    long long x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct Hash {
    size_t operator()(const Key& k) const { return std::hash<long long>()(k.x * 73856093LL ^ k.y * 19349663LL ^ k.z * 83492791LL); }
  };
  std::unordered_map<Key, std::vector<int>, Hash> grid;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const Key k{static_cast<long long>(std::floor(V(i, 0) / tol)), static_cast<long long>(std::floor(V(i, 1) / tol)),
                static_cast<long long>(std::floor(V(i, 2) / tol))};
    int found = -1;
    for (long long dx = -1; dx <= 1 && found < 0; ++dx)
      for (long long dy = -1; dy <= 1 && found < 0; ++dy)
        for (long long dz = -1; dz <= 1 && found < 0; ++dz) {
          auto it = grid.find({k.x + dx, k.y + dy, k.z + dz});
          if (it == grid.end()) continue;
          for (int j : it->second)
            if ((V.row(i) - V.row(w.first[j])).norm() <= tol) { found = j; break; }
        }
    if (found < 0) {
      found = w.size();
      w.first.push_back(static_cast<int>(i));
      grid[k].push_back(found);
    }
    w.of[i] = found;
  }
  return w;
}

}  // namespace mien

namespace mien {

PreparedMesh prepare_mesh(const SourceMesh& src, const FrameOptions& opt) {
  const Mesh& m = src.mesh;
  std::vector<char> used(m.V.rows(), 0);
  for (int v : m.corner_v) used[v] = 1;
  std::vector<int> ids;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    if (used[i]) ids.push_back(static_cast<int>(i));
  if (ids.size() < 4) throw InvalidInput(src.path + ": too few vertices in use to be a head");
  Eigen::MatrixXd U(ids.size(), 3);
  for (size_t i = 0; i < ids.size(); ++i) U.row(i) = m.V.row(ids[i]);
  PreparedMesh p;
  try {
    p.frame = detect_frame(U, opt, src.up_axis, src.cm_per_unit);
  } catch (const InvalidInput& e) {
    throw InvalidInput(src.path + ": " + e.what());
  }
  p.V = p.frame.to_kit(m.V);
  const Eigen::MatrixXd Uk = p.frame.to_kit(U);
  std::vector<char> in_head(m.V.rows(), 0);
  for (int i : head_region(Uk, p.frame.full_body)) in_head[ids[i]] = 1;
  // Skin of the head: vertices of skin parts inside the head region.
  std::vector<int> skin;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const int part = i < static_cast<Eigen::Index>(src.vertex_part.size()) ? src.vertex_part[i] : -1;
    const bool is_skin = part < 0 ? used[i] : src.parts[part].kind == PartKind::Skin;
    if (in_head[i] && is_skin && used[i]) skin.push_back(static_cast<int>(i));
  }
  if (skin.size() < 4) throw InvalidInput(src.path + ": no skin polygons in the head region");
  Eigen::MatrixXd S(skin.size(), 3);
  for (size_t i = 0; i < skin.size(); ++i) S.row(i) = p.V.row(skin[i]);
  const double size = (S.colwise().maxCoeff() - S.colwise().minCoeff()).norm();
  const Weld w = weld_vertices(S, 1e-4 * size);
  p.fit_V.resize(w.size(), 3);
  p.fit_source.resize(w.size());
  for (int j = 0; j < w.size(); ++j) p.fit_V.row(j) = S.row(w.first[j]), p.fit_source[j] = skin[w.first[j]];
  p.source_fit.assign(m.V.rows(), -1);
  for (size_t i = 0; i < skin.size(); ++i) p.source_fit[skin[i]] = w.of[i];
  std::vector<Eigen::Vector3i> tris;
  for (int f = 0; f < m.num_faces(); ++f) {
    const int a = m.face_start[f], n = m.face_start[f + 1] - a;
    bool all = true;
    for (int k = 0; k < n && all; ++k) all = p.source_fit[m.corner_v[a + k]] >= 0;
    if (!all) continue;
    for (int k = 1; k + 1 < n; ++k) {
      Eigen::Vector3i t(p.source_fit[m.corner_v[a]], p.source_fit[m.corner_v[a + k]], p.source_fit[m.corner_v[a + k + 1]]);
      if (t(0) != t(1) && t(1) != t(2) && t(0) != t(2)) tris.push_back(t);
    }
  }
  if (tris.empty()) throw InvalidInput(src.path + ": no skin polygons in the head region");
  p.fit_F.resize(tris.size(), 3);
  for (size_t i = 0; i < tris.size(); ++i) p.fit_F.row(i) = tris[i].transpose();
  // A head wound inward (mirrored by a negative scale, or its normals flipped) encloses a
  // negative volume: its render culls the face and shows the inside of the skull ("no face
  // found"), and the fit's normals point the wrong way. The fit takes it turned outward; the
  // file's own polygons are kept as they are. The volume is about the centroid, so an open
  // neck or face mask still has the sign of its winding.
  const Eigen::RowVector3d c = p.fit_V.colwise().mean();
  double vol = 0;
  for (Eigen::Index t = 0; t < p.fit_F.rows(); ++t) {
    const Eigen::Vector3d a = (p.fit_V.row(p.fit_F(t, 0)) - c).transpose(), b = (p.fit_V.row(p.fit_F(t, 1)) - c).transpose(),
                          d = (p.fit_V.row(p.fit_F(t, 2)) - c).transpose();
    vol += a.dot(b.cross(d));
  }
  if (vol < 0) {
    p.fit_F.col(1).swap(p.fit_F.col(2));
    p.inside_out = true;
    p.frame.note = "polygons wound inward (turned outward for the fit)";
    p.frame.reason = frame_reason(p.frame);
  }
  return p;
}

}  // namespace mien
