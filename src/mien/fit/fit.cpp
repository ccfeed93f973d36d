#include "mien/fit/fit.h"

#include <cstdio>
#include <nlohmann/json.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "mien/core/errors.h"
#include "mien/draw/render.h"
#include "mien/facekit/facekit.h"
#include "mien/fit/nicp.h"
#include "mien/fit/surface.h"
#include "mien/io/file.h"
#include "mien/io/layout.h"

namespace mien {

namespace {

// ICT's skin: the face (0..9408) and the head & neck (9409..11247); the rest of its vertices
// are sockets, teeth, eyeballs and lashes, which a character's skin has no counterpart for.
constexpr int kSkinVertices = 11248;

void check_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  if (V.rows() < 4 || V.cols() != 3) throw InvalidInput("fit: the mesh needs at least 4 vertices of 3 coordinates");
  if (F.rows() < 2 || F.cols() != 3) throw InvalidInput("fit: the mesh needs triangles (#T×3)");
  if (!V.allFinite()) throw InvalidInput("fit: the mesh has NaN or infinite vertex coordinates");
  if (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()) throw InvalidInput("fit: triangles index past the vertices");
}

double rms(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  return std::sqrt((A - B).rowwise().squaredNorm().mean());
}

SurfacePoint snap(const SurfaceSearch& s, const Eigen::Vector3d& p) { return s.query(p).at; }

bool report(const FitProgress& progress, const std::string& stage, double f) {
  return !progress || progress(stage, f);
}

}  // namespace

Eigen::MatrixXd FitResult::pose(const Eigen::VectorXd& w) const {
  if (w.size() != deltas.cols()) throw InvalidInput("pose: expected " + std::to_string(deltas.cols()) + " weights");
  const Eigen::VectorXd d = deltas.cast<double>() * w;
  Eigen::MatrixXd P = rest;
  for (Eigen::Index v = 0; v < P.rows(); ++v) P.row(v) += d.segment<3>(3 * v).transpose();
  return P;
}

std::vector<int> kit_landmark_vertices(const std::string& dir) {
  const std::string path = resolve_maybe_gz(dir + "/vertex_indices.json");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.contains("idx_to_landmark_verts") || !j["idx_to_landmark_verts"].is_array())
    throw InvalidInput(path + ": no 'idx_to_landmark_verts' list");
  std::vector<int> ids = j["idx_to_landmark_verts"].get<std::vector<int>>();
  if (ids.size() != 68) throw InvalidInput(path + ": expected 68 landmark vertices, found " + std::to_string(ids.size()));
  for (int v : ids)
    if (v < 0 || v >= kSkinVertices) throw InvalidInput(path + ": landmark vertex " + std::to_string(v) + " is not on the skin");
  return ids;
}

FitLandmarks landmarks_from_points(const Eigen::MatrixXd& P, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  if (P.rows() != 68 || P.cols() != 3) throw InvalidInput("landmarks: expected 68×3 points");
  if (!P.allFinite()) throw InvalidInput("landmarks: NaN or infinite coordinates");
  const SurfaceSearch s(V, F);
  FitLandmarks L;
  L.source = "given";
  L.points.resize(68, 3);
  for (int i = 0; i < 68; ++i) {
    const ClosestPoint c = s.query(P.row(i).transpose());
    L.on_mesh.push_back(c.at);
    L.points.row(i) = c.point.transpose();
  }
  return L;
}

FitLandmarks read_landmarks(const std::string& path, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  std::istringstream in(read_file(path));
  std::string line;
  int lineno = 0;
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> ids;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<double> f;
    std::stringstream ss(line);
    std::string cell;
    bool numeric = true;
    while (std::getline(ss, cell, ',')) {
      try {
        size_t used = 0;
        f.push_back(std::stod(cell, &used));
        if (cell.find_first_not_of(" \t", used) != std::string::npos) numeric = false;
      } catch (const std::exception&) {
        numeric = false;
      }
    }
    if (!numeric) {
      if (pts.empty() && ids.empty()) continue;  // a header line
      throw InvalidInput(path + ":" + std::to_string(lineno) + ": not a number");
    }
    if (f.size() == 1) {
      if (f[0] != std::floor(f[0]) || f[0] < 0 || f[0] >= V.rows())
        throw InvalidInput(path + ":" + std::to_string(lineno) + ": vertex id out of range");
      ids.push_back(static_cast<int>(f[0]));
      pts.push_back(V.row(static_cast<int>(f[0])).transpose());
    } else if (f.size() == 3 || f.size() == 4 || f.size() == 5) {
      const size_t o = f.size() == 3 ? 0 : 1;  // index,x,y,z[,vertex]
      const Eigen::Vector3d p(f[o], f[o + 1], f[o + 2]);
      if (!p.allFinite()) throw InvalidInput(path + ":" + std::to_string(lineno) + ": NaN or infinite coordinate");
      pts.push_back(p);
    } else {
      throw InvalidInput(path + ":" + std::to_string(lineno) + ": expected a vertex id, x,y,z or index,x,y,z");
    }
  }
  if (pts.size() != 68) throw InvalidInput(path + ": expected 68 landmarks, found " + std::to_string(pts.size()));
  Eigen::MatrixXd P(68, 3);
  for (int i = 0; i < 68; ++i) P.row(i) = pts[i].transpose();
  return landmarks_from_points(P, V, F);
}

void write_landmarks(const std::string& path, const FitLandmarks& L) {
  std::ostringstream o;
  o << "# 68 landmarks (dlib order), " << L.source << "\nindex,x,y,z,vertex\n";
  o.precision(9);
  for (Eigen::Index i = 0; i < L.points.rows(); ++i)
    o << i << ',' << L.points(i, 0) << ',' << L.points(i, 1) << ',' << L.points(i, 2) << ','
      << (static_cast<size_t>(i) < L.on_mesh.size() ? L.on_mesh[i].vertex : -1) << '\n';
  write_file_atomic(path, o.str());
}

std::vector<int> find_head(const Eigen::MatrixXd& V) {
  std::vector<int> all(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i) all[i] = static_cast<int>(i);
  if (V.rows() == 0) return all;
  const double top = V.col(1).maxCoeff(), H = top - V.col(1).minCoeff();
  if (H < 60) return all;  // head-sized (a head with neck and shoulders is under 60 cm)
  // A standing body: the head and neck are the top ~15% of its height. Centre the crop on
  // the crown (the top 4%) so raised arms of a T-pose, level with the shoulders, stay out.
  Eigen::RowVector3d crown = Eigen::RowVector3d::Zero();
  int n = 0;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 1) > top - 0.04 * H) crown += V.row(i), ++n;
  crown /= n;
  std::vector<int> head;
  const double half_width = 0.08 * H;  // about a head's width either side of the crown
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 1) > top - 0.15 * H && std::abs(V(i, 0) - crown.x()) < half_width) head.push_back(static_cast<int>(i));
  return head;
}

FitLandmarks detect_landmarks(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const LandmarkCallback& detect,
                              double pixel) {
  if (!detect) throw InvalidInput("fit: no landmarks given and no landmark detector available");
  const std::vector<int> head = find_head(V);
  Eigen::AlignedBox2d box;
  for (int v : head) box.extend(Eigen::Vector2d(V(v, 0), V(v, 1)));
  const Eigen::Vector2d pad = 0.08 * box.sizes();
  box.extend(box.min() - pad);
  box.extend(box.max() + pad);
  // dlib's detector wants a face of some 80–400 pixels: aim at ~ 320 pixels across the head.
  const double px = std::max(pixel, box.sizes().maxCoeff() / 420.0);
  const FrontalImage im = render_frontal(V, F, box, px, Eigen::Vector3d(0.0, 0.3, 1.0), 0.25);
  const Eigen::MatrixXd pts = detect(im);
  if (pts.rows() == 0) throw NoFaceFound("no face found on the mesh's frontal render (is it a head facing +z?)");
  if (pts.rows() != 68 || pts.cols() != 2) throw InvalidInput("landmark detector: expected 68×2 points");
  FitLandmarks L;
  L.source = "automatic";
  L.points.resize(68, 3);
  int missed = 0;
  for (int i = 0; i < 68; ++i) {
    // The front-most triangle under the point, or under the nearest covered pixel.
    const int x = static_cast<int>(std::lround(pts(i, 0))), y = static_cast<int>(std::lround(pts(i, 1)));
    // Seen through a hole (an open eye or mouth) the first surface can be the inside of the
    // back of the head: take the front-most front-facing surface within a few pixels instead.
    int tri = -1;
    float best = -std::numeric_limits<float>::infinity();
    for (int dy = -4; dy <= 4; ++dy)
      for (int dx = -4; dx <= 4; ++dx) {
        if (dx * dx + dy * dy > 16 || !im.inside(x + dx, y + dy)) continue;
        const int i = im.index(x + dx, y + dy), t = im.face[i];
        if (t < 0 || im.depth[i] <= best) continue;
        const Eigen::Vector3d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
        if ((b - a).cross(c - a).z() <= 0) continue;  // back-facing
        best = im.depth[i];
        tri = t;
      }
    if (tri < 0) {
      ++missed;
      tri = 0;
    }
    const Eigen::Vector2d q = im.to_portrait(pts(i, 0), pts(i, 1));
    const Eigen::Vector2d a = V.row(F(tri, 0)).head<2>(), b = V.row(F(tri, 1)).head<2>(), c = V.row(F(tri, 2)).head<2>();
    Eigen::Matrix2d M;
    M << b - a, c - a;
    Eigen::Vector2d uv = M.fullPivLu().solve(q - a);
    if (!uv.allFinite()) uv.setZero();
    Eigen::Vector3d bary(1 - uv.x() - uv.y(), uv.x(), uv.y());
    bary = bary.cwiseMax(0.0);
    bary /= bary.sum();
    SurfacePoint sp;
    sp.triangle = tri;
    sp.bary = bary;
    int corner = 0;
    bary.maxCoeff(&corner);
    sp.vertex = F(tri, corner);
    L.on_mesh.push_back(sp);
    L.points.row(i) = sp.on(V, F).transpose();
  }
  if (missed > 6) throw NoFaceFound("the detected face landmarks do not lie on the mesh");
  return L;
}

FitResult fit_character(const FaceKit& kit, const std::string& kit_dir, const Layout& markers, const Layout& portrait,
                        const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const FitLandmarks* given,
                        const LandmarkCallback& detect, const FitOptions& opt, const FitProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  check_mesh(V, F);
  if (kit.num_vertices() < kSkinVertices) throw InvalidInput("fit: the face kit is not ICT-FaceKit's topology");
  const std::vector<int> kit_lm = kit_landmark_vertices(kit_dir);
  if (!report(progress, "landmarks", 0.0)) throw FitCancelled("fit cancelled");

  FitResult out;
  out.rest = V;
  out.triangles = F;
  out.expression_names = kit.expression_names();
  out.landmarks = given ? *given : detect_landmarks(V, F, detect, opt.render_pixel);
  const Eigen::MatrixXd& LM = out.landmarks.points;
  if (LM.rows() != 68 || !LM.allFinite()) throw InvalidInput("fit: expected 68 finite landmarks");

  // Kit skin: vertices and the triangles among them.
  const Eigen::MatrixXi KF_all = kit.neutral().triangles();
  std::vector<int> skin_tri;
  for (Eigen::Index t = 0; t < KF_all.rows(); ++t)
    if (KF_all.row(t).maxCoeff() < kSkinVertices) skin_tri.push_back(static_cast<int>(t));
  Eigen::MatrixXi KF(skin_tri.size(), 3);
  for (size_t t = 0; t < skin_tri.size(); ++t) KF.row(t) = KF_all.row(skin_tri[t]);
  const int ns = kSkinVertices, face_n = kit.face_region_size();
  const Eigen::MatrixXd N = kit.neutral().V.topRows(ns);

  // 1. Similarity from the landmarks (the jaw contour, which a frontal view places on the
  //    silhouette rather than on fixed flesh, counts half).
  Eigen::VectorXd lw = Eigen::VectorXd::Ones(68);
  for (int i = 0; i <= 16; ++i) lw[i] = opt.jaw_weight;
  Eigen::MatrixXd KL(68, 3);
  for (int i = 0; i < 68; ++i) KL.row(i) = N.row(kit_lm[i]);
  Similarity S = umeyama<3>(KL, LM, lw);
  out.residuals.landmark_rms_similarity = rms(S.apply(KL), LM);
  // A face's landmarks span a few cm and the kit's fit them to a fraction of their spread;
  // points scattered on a sphere or a hand do not.
  const double spread = std::sqrt((LM.rowwise() - LM.colwise().mean()).rowwise().squaredNorm().mean());
  if (!(S.scale > 0) || out.residuals.landmark_rms_similarity > 0.25 * spread)
    throw NoFaceFound("the landmarks do not look like a face (similarity residual " +
                      std::to_string(out.residuals.landmark_rms_similarity) + " cm against a spread of " +
                      std::to_string(spread) + " cm)");

  const SurfaceSearch target(V, F);
  const double max_d = opt.max_distance * S.scale;
  const double cos_max = std::cos(opt.max_normal_angle * M_PI / 180.0);

  // 2. The kit's identity space (PCA) fitted by ICP: the rest shape closest to the mesh
  //    within the kit's own people, a better start for the non-rigid step.
  Eigen::MatrixXd shape = N;
  const int ni = kit.num_identities();
  if (opt.identity_iterations > 0 && ni > 0) {
    Eigen::MatrixXd B(3 * ns, ni);
    for (int k = 0; k < ni; ++k) {
      Eigen::VectorXd c = Eigen::VectorXd::Zero(ni);
      c[k] = 1;
      const Eigen::MatrixXd Sk = kit.identity_shape(c);
      for (int v = 0; v < ns; ++v) B.block<3, 1>(3 * v, k) = (Sk.row(v) - kit.neutral().V.row(v)).transpose();
    }
    std::vector<int> sample;  // every 3rd face-region vertex: plenty for 20 unknowns
    for (int v = 0; v < face_n; v += 3) sample.push_back(v);
    Eigen::VectorXd c = Eigen::VectorXd::Zero(ni);
    for (int it = 0; it < opt.identity_iterations; ++it) {
      if (!report(progress, "identity fit", 0.05 + 0.1 * it / opt.identity_iterations)) throw FitCancelled("fit cancelled");
      const Eigen::MatrixXd cur = S.apply(shape);
      const Eigen::MatrixXd Nc = vertex_normals(cur, KF);
      // Pairs in the kit's frame: mesh points mapped back through the similarity.
      std::vector<int> src;
      std::vector<Eigen::Vector3d> dst;
      std::vector<double> wt;
      for (int v : sample) {
        const ClosestPoint cp = target.query(cur.row(v).transpose());
        if (cp.on_boundary || cp.distance > max_d || Nc.row(v).dot(cp.normal.transpose()) < cos_max) continue;
        src.push_back(v);
        dst.push_back(S.rotation.transpose() * (cp.point - S.translation) / S.scale);
        wt.push_back(1.0);
      }
      const double lm_w = 20.0 * std::max<size_t>(1, src.size()) / 68.0 / 10.0;  // landmarks ≈ 2× the surface
      for (int i = 0; i < 68; ++i) {
        src.push_back(kit_lm[i]);
        dst.push_back(S.rotation.transpose() * (LM.row(i).transpose() - S.translation) / S.scale);
        wt.push_back(lm_w * lw[i]);
      }
      const int m = static_cast<int>(src.size());
      Eigen::MatrixXd A(3 * m, ni);
      Eigen::VectorXd r(3 * m);
      double W = 0;
      for (int j = 0; j < m; ++j) {
        const double sw = std::sqrt(wt[j]);
        A.middleRows(3 * j, 3) = sw * B.middleRows(3 * src[j], 3);
        r.segment<3>(3 * j) = sw * (dst[j] - N.row(src[j]).transpose());
        W += wt[j];
      }
      // Ridge scaled by the data weight: identities are stored at +1σ, so c ~ N(0, 1).
      const Eigen::MatrixXd AtA = A.transpose() * A + opt.identity_regularisation * W * 100.0 *
                                                          Eigen::MatrixXd::Identity(ni, ni);
      c = AtA.ldlt().solve(A.transpose() * r);
      c = c.cwiseMax(-3.0).cwiseMin(3.0);
      for (int v = 0; v < ns; ++v) shape.row(v) = N.row(v) + (B.middleRows(3 * v, 3) * c).transpose();
      // Re-fit the similarity to the new shape on the same pairs.
      Eigen::MatrixXd Pa(m, 3), Pb(m, 3);
      Eigen::VectorXd pw(m);
      for (int j = 0; j < m; ++j) {
        Pa.row(j) = shape.row(src[j]);
        Pb.row(j) = (S.scale * S.rotation * dst[j] + S.translation).transpose();
        pw[j] = wt[j];
      }
      S = umeyama<3>(Pa, Pb, pw);
    }
  }
  out.similarity = S;

  // 3. Optimal-step NICP of the kit's skin onto the mesh, landmarks as constraints.
  if (!report(progress, "non-rigid registration", 0.2)) throw FitCancelled("fit cancelled");
  NicpProblem P;
  P.X = S.apply(shape);
  P.F = KF;
  P.landmark_vertex = kit_lm;
  P.landmark_target = LM;
  P.landmark_weight = lw;
  P.stiffness = opt.stiffness;
  P.landmark_beta = (out.landmarks.source == "automatic" ? opt.automatic_landmark_weight : opt.landmark_weight) * 10.0;
  P.iterations = opt.nicp_iterations;
  P.max_distance = max_d;
  P.max_normal_angle = opt.max_normal_angle;
  const NicpResult R = nicp(P, target, [&](double f) { return report(progress, "non-rigid registration", 0.2 + 0.65 * f); });
  if (R.matched.empty()) throw FitCancelled("fit cancelled");
  out.registered = R.X;
  out.residuals.surface_mean = R.mean_distance;
  out.residuals.surface_p95 = R.p95_distance;
  {
    Eigen::MatrixXd RL(68, 3);
    for (int i = 0; i < 68; ++i) RL.row(i) = R.X.row(kit_lm[i]);
    out.residuals.landmark_rms = rms(RL, LM);
  }

  // 4. Transfer: each character vertex takes the kit point it lies on (closest point on the
  //    registered skin), and the kit's displacement there, turned and scaled by the similarity.
  if (!report(progress, "transfer", 0.85)) throw FitCancelled("fit cancelled");
  std::vector<int> skin_ids(ns);
  for (int v = 0; v < ns; ++v) skin_ids[v] = v;
  const Eigen::MatrixXd D = kit.expression_basis(skin_ids);  // (3·ns)×E
  const int E = kit.num_expressions(), nv = static_cast<int>(V.rows());
  const SurfaceSearch reg(R.X, KF);
  const Eigen::MatrixXd NV = vertex_normals(V, F);
  const Eigen::Matrix3d sR = (opt.scale_deltas ? S.scale : 1.0) * S.rotation;
  out.deltas = Eigen::MatrixXf::Zero(3 * nv, E);
  out.kit_point.assign(nv, SurfacePoint{});
  int covered = 0;
  // A vertex near the kit whose normal disagrees (the rim of a lid or a lip, where the
  // closest kit point may be on the wrong side) takes the average of its neighbours instead.
  std::vector<char> fill(nv, 0);
  for (int v = 0; v < nv; ++v) {
    const ClosestPoint cp = reg.query(V.row(v).transpose());
    if (cp.distance > max_d) continue;
    SurfacePoint kp = cp.at;
    kp.triangle = skin_tri[cp.at.triangle];
    out.kit_point[v] = kp;
    ++covered;
    if (KF.row(cp.at.triangle).maxCoeff() < face_n) out.face_region.push_back(v);
    if (NV.row(v).squaredNorm() > 0 && NV.row(v).dot(cp.normal.transpose()) < cos_max) {
      fill[v] = 1;
      continue;
    }
    // Falloff near the edge of the kit's skin, so a body's shoulders don't tear at the neck.
    const double fade = cp.on_boundary ? std::clamp(1.0 - cp.distance / max_d, 0.0, 1.0) : 1.0;
    Eigen::MatrixXd d = Eigen::MatrixXd::Zero(3, E);
    for (int k = 0; k < 3; ++k) d += cp.at.bary[k] * D.middleRows(3 * KF(cp.at.triangle, k), 3);
    out.deltas.middleRows(3 * v, 3) = (fade * sR * d).cast<float>();
  }
  {
    std::vector<std::vector<int>> nb(nv);
    const Eigen::MatrixXi EE = mesh_edges(F);
    for (Eigen::Index e = 0; e < EE.rows(); ++e) {
      if (fill[EE(e, 0)]) nb[EE(e, 0)].push_back(EE(e, 1));
      if (fill[EE(e, 1)]) nb[EE(e, 1)].push_back(EE(e, 0));
    }
    for (int it = 0; it < 60; ++it)
      for (int v = 0; v < nv; ++v) {
        if (!fill[v] || nb[v].empty()) continue;
        Eigen::MatrixXf m = Eigen::MatrixXf::Zero(3, E);
        for (int u : nb[v]) m += out.deltas.middleRows(3 * u, 3);
        out.deltas.middleRows(3 * v, 3) = m / static_cast<float>(nb[v].size());
      }
  }
  out.residuals.coverage = static_cast<double>(covered) / nv;

  // 5. Markers and portrait points. The registered kit vertex snapped onto the character is
  //    where the point lies, but not always where it moves: at a lid or lip margin the closest
  //    surface can be the eye socket behind the lid, a mouth's inner wall, or a triangle
  //    spanning a closed eye (half upper lid, half lower). So among the character's vertices
  //    near the snapped point, take the one whose 53 displacements best match the kit's at
  //    that vertex (what the point must do), the distance breaking near-ties.
  {
    const SurfaceSearch onchar(V, F);
    const double radius = 0.6 * S.scale;
    std::vector<int> tri_of(nv, -1), corner_of(nv, 0);
    for (Eigen::Index t = 0; t < F.rows(); ++t)
      for (int k = 0; k < 3; ++k)
        if (tri_of[F(t, k)] < 0) tri_of[F(t, k)] = static_cast<int>(t), corner_of[F(t, k)] = k;
    const auto place = [&](int kv) {
      const Eigen::Vector3d at = R.X.row(kv).transpose();
      SurfacePoint snapped = snap(onchar, at);
      const Eigen::MatrixXf want = (sR * D.middleRows(3 * kv, 3)).cast<float>();
      const double want2 = want.squaredNorm();
      if (!(want2 > 1e-8)) return snapped;  // a point that does not move: where it lies.
      int best = -1;
      double best_cost = 0;
      for (int v = 0; v < nv; ++v) {
        const double d2 = (V.row(v).transpose() - at).squaredNorm();
        if (d2 > radius * radius || tri_of[v] < 0) continue;
        const double cost = (out.deltas.middleRows(3 * v, 3) - want).squaredNorm() / want2 + 0.25 * d2 / (radius * radius);
        if (best < 0 || cost < best_cost) best = v, best_cost = cost;
      }
      if (best < 0) return snapped;
      // The snapped point when it moves as well as the best vertex does.
      Eigen::MatrixXf here = Eigen::MatrixXf::Zero(3, E);
      for (int k = 0; k < 3; ++k)
        here += static_cast<float>(snapped.bary[k]) * out.deltas.middleRows(3 * F(snapped.triangle, k), 3);
      if ((here - want).squaredNorm() / want2 + 0.25 * (snapped.on(V, F) - at).squaredNorm() / (radius * radius) <= best_cost)
        return snapped;
      SurfacePoint p;
      p.triangle = tri_of[best];
      p.bary = Eigen::Vector3d::Unit(corner_of[best]);
      p.vertex = best;
      return p;
    };
    for (const LayoutPoint& p : markers.points) {
      if (p.vertex < 0 || p.vertex >= ns) throw InvalidInput("fit: a marker's vertex is not on the kit's skin");
      out.markers.push_back(place(p.vertex));
    }
    for (const LayoutPoint& p : portrait.points) {
      if (p.vertex < 0 || p.vertex >= ns) throw InvalidInput("fit: a portrait point's vertex is not on the kit's skin");
      out.portrait.push_back(place(p.vertex));
    }
  }

  // 6. Lids close on the character's own eyes: scale each blink so the gap between the upper
  //    and lower lid portrait points placed on the character closes as far as the kit's gap
  //    between the same points does (the character's eye may open wider or narrower, and a
  //    coarse mesh's lid vertices may not take the kit's full travel).
  if (opt.close_lids && portrait.points.size() == out.portrait.size()) {
    const auto index_of = [&](const std::string& name) { return portrait.index_of(name).value_or(-1); };
    for (const char* side : {"left", "right"}) {
      const int e = kit.expression_index(std::string(side) == "left" ? "eyeBlink_L" : "eyeBlink_R");
      if (e < 0) continue;
      double kit_rest = 0, kit_move = 0, ch_rest = 0, ch_move = 0;
      int pairs = 0;
      for (int k = 1; k <= 4; ++k) {
        const int u = index_of(std::string("eye_") + side + "_upper_" + std::to_string(k));
        const int l = index_of(std::string("eye_") + side + "_lower_" + std::to_string(k));
        if (u < 0 || l < 0) continue;
        const int ku = portrait.points[u].vertex, kl = portrait.points[l].vertex;
        kit_rest += (S.rotation * (shape.row(ku) - shape.row(kl)).transpose()).y() * S.scale;
        kit_move += (sR * (D.block<3, 1>(3 * ku, e) - D.block<3, 1>(3 * kl, e))).y();
        const SurfacePoint &pu = out.portrait[u], &pl = out.portrait[l];
        ch_rest += (pu.on(V, F) - pl.on(V, F)).y();
        Eigen::Vector3d mu = Eigen::Vector3d::Zero(), ml = Eigen::Vector3d::Zero();
        for (int c = 0; c < 3; ++c) {
          mu += pu.bary[c] * out.deltas.block<3, 1>(3 * F(pu.triangle, c), e).cast<double>();
          ml += pl.bary[c] * out.deltas.block<3, 1>(3 * F(pl.triangle, c), e).cast<double>();
        }
        ch_move += (mu - ml).y();
        ++pairs;
      }
      if (pairs == 0 || !(kit_rest > 1e-6) || !(std::abs(ch_move) > 1e-6)) continue;
      // The share of its gap the kit's blink leaves open, kept on the character.
      const double left_open = std::max(0.0, (kit_rest + kit_move) / kit_rest);
      const double rho = std::clamp((left_open - 1.0) * ch_rest / ch_move, 0.5, 3.0);
      out.deltas.col(e) *= static_cast<float>(rho);
    }
  }
  out.residuals.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report(progress, "done", 1.0);
  return out;
}

}  // namespace mien
