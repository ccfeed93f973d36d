// mien bench: per-stage latency of one query, and (--scale) cost as the database grows:
// build time, memory, and K=3 query time of the KD-tree against brute force and FAISS.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <time.h>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <nanoflann.hpp>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/mocap/augment.h"
#include "mien/poser/poser.h"
#include "mien/refine/refine.h"
#include "mien/search/ivf.h"

#ifdef MIEN_HAVE_FAISS
#include <faiss/IndexFlat.h>
#include <faiss/IndexHNSW.h>
#include <faiss/IndexIVFFlat.h>
#include <omp.h>
#endif

namespace mien::cli {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
// CPU seconds of this process (all threads; the timed work is single-threaded). On a shared,
// loaded machine the wall time of a build includes waiting for a core; this does not.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Median and 95th percentile of a sample (sorted in place).
struct Stats {
  double median = 0, p95 = 0;
};
Stats stats_of(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[static_cast<size_t>(q * (v.size() - 1) + 0.5)]; };
  return {at(0.5), at(0.95)};
}

// Runs f() `n` times (after a few warm-up calls) and returns the per-call times in µs.
template <class F>
std::vector<double> time_calls(int n, F&& f) {
  for (int i = 0; i < std::min(n, 5); ++i) f(i);
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    f(i);
    t[i] = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  }
  return t;
}

// A field of /proc/self/status in kB ("VmRSS", "VmHWM"), or -1.
double status_kb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(field + ":", 0) == 0) return std::stod(line.substr(field.size() + 1));
  return -1;
}
// Resets the peak RSS (VmHWM) to the current RSS (Linux ≥ 4.0); false if not allowed.
bool reset_peak_rss() {
  std::ofstream o("/proc/self/clear_refs");
  o << "5";
  return static_cast<bool>(o.flush());
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}
std::string today() {
  char buf[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
  return buf;
}
std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Held-out-like queries: real portraits (rows picked at random) plus N(0, σ) on every coordinate.
Eigen::MatrixXd noisy_queries(const Eigen::MatrixXd& portraits, int n, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(portraits.rows()) - 1);
  std::normal_distribution<double> g(0, sigma);
  Eigen::MatrixXd Q(n, portraits.cols());
  for (int i = 0; i < n; ++i) {
    Q.row(i) = portraits.row(pick(rng));
    for (Eigen::Index c = 0; c < Q.cols(); ++c) Q(i, c) += g(rng);
  }
  return Q;
}

// ---------------------------------------------------------------- mien bench (stages)

struct StageOpts {
  std::string data = default_data_dir();
  std::string db;
  int repeat = 200;
  unsigned seed = 1;
  double noise = 0.05;
};

void run_stages(const StageOpts& o) {
  const FaceKit kit = load_kit(o.data);
  Database db;
  if (!o.db.empty()) {
    db = open_database(o.db);
  } else {
    const Layout m = marker_layout(), p = portrait_layout();
    db = build_database(kit, m, p, frames_of_takes(kit, m, p, default_takes(o.data)));
  }
  const int n = o.repeat;
  const Eigen::MatrixXd Q = noisy_queries(db.frames.portraits, n, o.noise, o.seed);
  const Eigen::MatrixXd C = db.pca.project(Q);
  db.tree();
  const RefineSolver refine(db, kit);
  Poser one(db, kit), four(db, kit);
  one.add_face("default");
  for (int k = 0; k < 4; ++k) four.add_face("f" + std::to_string(k), k ? random_identity(kit.num_identities(), k) : Eigen::VectorXd());
  std::vector<Match> matches;
  for (int i = 0; i < n; ++i) matches.push_back(match_portrait(db, Q.row(i)));

  std::vector<std::pair<std::string, std::vector<double>>> rows;
  double sink = 0;
  rows.push_back({"PCA projection (142 → " + std::to_string(db.pca.dims()) + ")",
                  time_calls(n, [&](int i) { sink += db.pca.project(Q.row(i))(0); })});
  rows.push_back({"kNN, K=3 (KD-tree)", time_calls(n, [&](int i) { sink += db.tree().query(C.row(i), 3).distance[0]; })});
  rows.push_back({"blend (markers + weights)", time_calls(n, [&](int i) {
                    const Match& m = matches[i];
                    sink += blend_rows(db.frames.markers, m.frames, m.weights)(0) + blend_rows(db.frames.weights, m.frames, m.weights)(0);
                  })});
  rows.push_back({"match_portrait (projection + kNN + blend)", time_calls(n, [&](int i) { sink += match_portrait(db, Q.row(i)).weights[0]; })});
  rows.push_back({"refine (prior + bounded fit)", time_calls(n, [&](int i) { sink += refine.solve(Q.row(i)).expression(0); })});
  for (const auto& kn : {std::pair{DeformerKind::Markers, "markers"}, std::pair{DeformerKind::Blendshapes, "blendshapes"}}) {
    // Plain variables, not a structured binding: clang 14 cannot capture those in a lambda.
    const DeformerKind kind = kn.first;
    const char* name = kn.second;
    rows.push_back({std::string("deform 1 face (") + name + ")", time_calls(n, [&](int i) {
                      one.pose(matches[i], kind);
                      sink += one.faces()[0].posed(0, 0);
                    })});
    rows.push_back({std::string("deform 4 faces (") + name + ")", time_calls(n, [&](int i) {
                      four.pose(matches[i], kind);
                      sink += four.faces()[0].posed(0, 0);
                    })});
  }
  std::printf("Per-stage latency of one query, default database (%d frames, k=%d), %d noisy queries (σ=%.2f cm), one thread\n",
              db.size(), db.pca.dims(), n, o.noise);
  std::printf("%-46s %12s %12s\n", "stage", "median µs", "p95 µs");
  for (const auto& [name, t] : rows) {
    const Stats s = stats_of(t);
    std::printf("%-46s %12.2f %12.2f\n", name.c_str(), s.median, s.p95);
  }
  if (sink == 12345.678) std::printf(" ");  // keeps the timed work from being optimised away
}

// ---------------------------------------------------------------- mien bench --scale

struct ScaleOpts {
  std::string data = default_data_dir();
  std::string sizes = "1000,10000,100000,1000000";
  int queries = 1000;
  unsigned seed = 1;
  double noise = 0.05;
  int leaf_size = 0;  // 0: the KdTree default
  std::string kd_eps = "0.5,1,2,4";  // approximate KD-tree rows: (1+ε)-bounded search
  std::string mien_ivf_probes = "4,8,16,32";  // mien's own IVF rows: cells scanned per query
  double ivf_recall = 0.95;
  double hnsw_recall = 0.99;
  int hnsw_m = 0;  // 0: no HNSW row (its build takes minutes at 10^6)
  std::string json, markdown, plot;
};

struct IndexResult {
  std::string name;
  double build_s = 0;       // index build (brute force: none), wall
  double build_cpu_s = 0;   // the same, CPU
  double memory_mb = 0;     // the index's own storage
  Stats query;              // µs per K=3 query
  double speedup = 0;       // brute-force median / this median
  double recall = 1;        // recall@3 against the exact answer
  std::string note;
};
struct SizeResult {
  int n = 0;
  double augment_s = 0, build_db_s = 0, search_space_s = 0;
  double build_db_cpu_s = 0, search_space_cpu_s = 0;
  double frames_mb = 0, peak_rss_mb = 0, rss_mb = 0;
  int k = 0;
  std::vector<IndexResult> index;
};

// A nanoflann KD-tree over the rows of P queried with a (1+ε) bound (bench rows only).
class ApproxTree {
 public:
  ApproxTree(const Eigen::MatrixXd& P, int leaf) : data_{P}, tree_(static_cast<int>(P.cols()), data_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf)) {
    tree_.buildIndex();
  }
  std::vector<int> query(const Eigen::RowVectorXd& q, int k, double eps) const {
    std::vector<int> idx(k);
    std::vector<double> d2(k);
    nanoflann::KNNResultSet<double, int> rs(k);
    rs.init(idx.data(), d2.data());
    tree_.findNeighbors(rs, q.data(), nanoflann::SearchParams(32, static_cast<float>(eps)));
    return idx;
  }

 private:
  struct Adaptor {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P;
    size_t kdtree_get_point_count() const { return static_cast<size_t>(P.rows()); }
    double kdtree_get_pt(size_t i, size_t d) const { return P(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d)); }
    template <class B>
    bool kdtree_get_bbox(B&) const { return false; }
  };
  Adaptor data_;
  nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, -1, int> tree_;
};

// "0.5,1,2" → {0.5, 1, 2}; each ≥ 0 (whole numbers ≥ 1 when `counts`). Empty: none.
std::vector<double> parse_number_list(const std::string& s, const std::string& option, bool counts = false) {
  std::vector<double> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) {
    if (item.empty()) continue;
    size_t used = 0;
    double v = -1;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
    }
    if (used != item.size() || !(v >= 0)) throw InvalidInput(option + ": '" + item + "' is not a number ≥ 0");
    if (counts && (v < 1 || v != std::floor(v))) throw InvalidInput(option + ": '" + item + "' is not a whole number ≥ 1");
    out.push_back(v);
  }
  return out;
}

double recall_at(const std::vector<std::vector<int>>& got, const std::vector<std::vector<int>>& exact) {
  double hit = 0, total = 0;
  for (size_t i = 0; i < exact.size(); ++i) {
    const std::set<int> e(exact[i].begin(), exact[i].end());
    for (int j : got[i]) hit += e.count(j);
    total += static_cast<double>(exact[i].size());
  }
  return total > 0 ? hit / total : 1.0;
}

SizeResult run_size(const FaceKit& kit, const Layout& mk, const Layout& pt, const MotionFrames& real, int n,
                    const Eigen::MatrixXd& Q, const ScaleOpts& o) {
  SizeResult r;
  r.n = n;
  const bool peak_ok = reset_peak_rss();
  auto t0 = Clock::now();
  Database db;
  {
    MotionFrames frames = augment_frames(real, n, o.seed);
    r.augment_s = seconds_since(t0);
    r.frames_mb = 8.0 * static_cast<double>(frames.markers.size() + frames.portraits.size() + frames.weights.size()) / 1e6;
    std::cerr << "  " << n << " frames: augmented in " << fmt("%.2f", r.augment_s) << " s; building the database ...\n";
    t0 = Clock::now();
    const double c0 = cpu_seconds();
    db = build_database(kit, mk, pt, std::move(frames));
    r.build_db_s = seconds_since(t0);
    r.build_db_cpu_s = cpu_seconds() - c0;
  }
  r.peak_rss_mb = peak_ok ? status_kb("VmHWM") / 1e3 : -1;
  r.rss_mb = status_kb("VmRSS") / 1e3;
  r.k = db.pca.dims();
  t0 = Clock::now();
  double c0 = cpu_seconds();
  refit_search_space(db, db.pca.dims());  // the search-space part alone: PCA fit, coefficients, tree (+ IVF from 250k frames), threshold
  r.search_space_s = seconds_since(t0);
  r.search_space_cpu_s = cpu_seconds() - c0;
  std::cerr << "  built in " << fmt("%.2f", r.build_db_s) << " s (search space " << fmt("%.2f", r.search_space_s)
            << " s); timing queries ...\n";

  const Eigen::MatrixXd C = db.pca.project(Q);
  const int nq = static_cast<int>(Q.rows());
  const int K = 3;
  std::vector<std::vector<int>> exact(nq), got(nq);

  IndexResult brute;
  brute.name = "brute force (Eigen)";
  brute.memory_mb = 8.0 * static_cast<double>(db.coeffs.size()) / 1e6;
  brute.query = stats_of(time_calls(nq, [&](int i) { exact[i] = knn_brute_force(db.coeffs, C.row(i), K).index; }));
  r.index.push_back(brute);

  IndexResult kd;
  kd.name = "KD-tree (nanoflann)";
  t0 = Clock::now();
  c0 = cpu_seconds();
  const KdTree tree = o.leaf_size > 0 ? KdTree(db.coeffs, o.leaf_size) : KdTree(db.coeffs);
  kd.build_s = seconds_since(t0);
  kd.build_cpu_s = cpu_seconds() - c0;
  // Points (double) + nanoflann's index permutation; the nodes (~n/leaf) are small beside them.
  kd.memory_mb = (8.0 * static_cast<double>(db.coeffs.size()) + sizeof(size_t) * static_cast<double>(n)) / 1e6;
  kd.query = stats_of(time_calls(nq, [&](int i) { got[i] = tree.query(C.row(i), K).index; }));
  kd.recall = recall_at(got, exact);
  if (o.leaf_size > 0) kd.note = "leaf size " + std::to_string(o.leaf_size);
  r.index.push_back(kd);
  if (const std::vector<double> eps_list = parse_number_list(o.kd_eps, "--kd-eps"); !eps_list.empty()) {
    // nanoflann's (1+ε)-approximate search on the same kind of tree (double, same leaf size):
    // every returned distance within (1+ε) of the true one of its rank.
    const ApproxTree approx(db.coeffs, o.leaf_size > 0 ? o.leaf_size : 16);
    for (double eps : eps_list) {
      IndexResult ak = kd;
      ak.name = "KD-tree, (1+ε) approximate";
      ak.note = "ε = " + fmt("%g", eps) + (o.leaf_size > 0 ? ", leaf size " + std::to_string(o.leaf_size) : "");
      ak.query = stats_of(time_calls(nq, [&](int i) { got[i] = approx.query(C.row(i), K, eps); }));
      ak.recall = recall_at(got, exact);
      r.index.push_back(ak);
    }
  }

  if (const std::vector<double> probes = parse_number_list(o.mien_ivf_probes, "--mien-ivf-probes", true); !probes.empty()) {
    // mien's IVF (src/mien/search/ivf.h): k-means cells, an exact tree over their centres.
    IndexResult base;
    t0 = Clock::now();
    c0 = cpu_seconds();
    const IvfIndex ivf(db.coeffs, IvfIndex::Options{});
    base.build_s = seconds_since(t0);
    base.build_cpu_s = cpu_seconds() - c0;
    base.memory_mb = static_cast<double>(ivf.bytes()) / 1e6;
    for (double p : probes) {
      IndexResult ir = base;
      const int np = static_cast<int>(std::min<double>(p, ivf.lists()));
      ir.name = "IVF (mien), probes " + std::to_string(np);
      ir.note = "lists " + std::to_string(ivf.lists());
      ir.query = stats_of(time_calls(nq, [&](int i) { got[i] = ivf.query(C.row(i), K, np).index; }));
      ir.recall = recall_at(got, exact);
      r.index.push_back(ir);
    }
  }

#ifdef MIEN_HAVE_FAISS
  const int d = static_cast<int>(C.cols());
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xf = db.coeffs.cast<float>();
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Qf = C.cast<float>();
  std::vector<float> dist(K);
  std::vector<faiss::Index::idx_t> lab(K);
  auto search = [&](const faiss::Index& index, int i) {
    index.search(1, Qf.row(i).data(), K, dist.data(), lab.data());
    got[i].assign(lab.begin(), lab.end());
  };
  {
    IndexResult fr;
    fr.name = "FAISS IndexFlatL2";
    t0 = Clock::now();
    c0 = cpu_seconds();
    faiss::IndexFlatL2 flat(d);
    flat.add(n, Xf.data());
    fr.build_s = seconds_since(t0);
    fr.build_cpu_s = cpu_seconds() - c0;
    fr.memory_mb = 4.0 * static_cast<double>(n) * d / 1e6;
    fr.query = stats_of(time_calls(nq, [&](int i) { search(flat, i); }));
    fr.recall = recall_at(got, exact);
    r.index.push_back(fr);
  }
  {
    IndexResult ir;
    const int nlist = std::max(1, std::min(n / 8, static_cast<int>(std::lround(4 * std::sqrt(n)))));
    t0 = Clock::now();
    c0 = cpu_seconds();
    faiss::IndexFlatL2 quantizer(d);
    faiss::IndexIVFFlat ivf(&quantizer, d, nlist);
    ivf.cp.niter = 10;
    ivf.cp.max_points_per_centroid = 32;  // train on ≤ 32·nlist points (the default 256 takes many minutes with reference BLAS)
    ivf.cp.min_points_per_centroid = 1;
    ivf.train(n, Xf.data());
    ivf.add(n, Xf.data());
    ir.build_s = seconds_since(t0);
    ir.build_cpu_s = cpu_seconds() - c0;
    ir.memory_mb = (4.0 * d + 8.0) * static_cast<double>(n) / 1e6 + 4.0 * d * nlist / 1e6;
    // The smallest nprobe (powers of two) reaching the recall target.
    int nprobe = 1;
    for (;; nprobe *= 2) {
      ivf.nprobe = std::min(nprobe, nlist);
      for (int i = 0; i < nq; ++i) search(ivf, i);
      ir.recall = recall_at(got, exact);
      if (ir.recall >= o.ivf_recall || nprobe >= nlist) break;
    }
    nprobe = static_cast<int>(ivf.nprobe);
    ir.name = "FAISS IndexIVFFlat";
    ir.note = "nlist " + std::to_string(nlist) + ", nprobe " + std::to_string(nprobe);
    ir.query = stats_of(time_calls(nq, [&](int i) { search(ivf, i); }));
    ir.recall = recall_at(got, exact);
    r.index.push_back(ir);
  }
  if (o.hnsw_m > 0) {
    // HNSW (Malkov & Yashunin): a graph walked greedily from the top layer; efSearch, the
    // candidate list of the bottom layer, is doubled until the recall target is reached.
    IndexResult hr;
    t0 = Clock::now();
    c0 = cpu_seconds();
    faiss::IndexHNSWFlat hnsw(d, o.hnsw_m);
    hnsw.add(n, Xf.data());
    hr.build_s = seconds_since(t0);
    hr.build_cpu_s = cpu_seconds() - c0;
    // Vectors + 2M neighbours on the bottom layer (int32) and ~M on the few upper ones.
    hr.memory_mb = (4.0 * d + 4.0 * 2 * o.hnsw_m * 1.07) * static_cast<double>(n) / 1e6;
    int ef = 8;
    for (;; ef *= 2) {
      hnsw.hnsw.efSearch = ef;
      for (int i = 0; i < nq; ++i) search(hnsw, i);
      hr.recall = recall_at(got, exact);
      if (hr.recall >= o.hnsw_recall || ef >= 4096) break;
    }
    hr.name = "FAISS IndexHNSWFlat";
    hr.note = "M " + std::to_string(o.hnsw_m) + ", efSearch " + std::to_string(ef);
    hr.query = stats_of(time_calls(nq, [&](int i) { search(hnsw, i); }));
    hr.recall = recall_at(got, exact);
    r.index.push_back(hr);
  }
#endif
  for (auto& x : r.index) x.speedup = x.query.median > 0 ? r.index[0].query.median / x.query.median : 0;
  return r;
}

std::string markdown_of(const std::vector<SizeResult>& res, const ScaleOpts& o, const std::string& command) {
  std::ostringstream s;
  s << "Machine: " << cpu_model() << ", " << std::thread::hardware_concurrency() << " cores (one used). Date: " << today()
    << ".\nCommand: `" << command << "`.\n\n"
    << "Queries: " << o.queries << " real portraits with N(0, " << o.noise << " cm) noise on every coordinate (seed "
    << o.seed << "), projected to each database's PCA space; K=3; one thread; times per single query.\n\n";
  s << "| frames | augment s | build_database s (CPU s) | of which search space s (CPU s) | frames MB | peak RSS MB | RSS after MB |\n"
    << "|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : res)
    s << "| " << r.n << " | " << fmt("%.2f", r.augment_s) << " | " << fmt("%.2f", r.build_db_s) << " (" << fmt("%.2f", r.build_db_cpu_s)
      << ") | " << fmt("%.2f", r.search_space_s) << " (" << fmt("%.2f", r.search_space_cpu_s) << ") | " << fmt("%.0f", r.frames_mb) << " | " << fmt("%.0f", r.peak_rss_mb) << " | "
      << fmt("%.0f", r.rss_mb) << " |\n";
  s << "\n| frames | index | build s (CPU s) | index MB | median µs | p95 µs | speed-up vs brute | recall@3 | notes |\n"
    << "|---:|---|---:|---:|---:|---:|---:|---:|---|\n";
  for (const auto& r : res)
    for (const auto& x : r.index)
      s << "| " << r.n << " | " << x.name << " | " << fmt("%.3f", x.build_s) << " (" << fmt("%.3f", x.build_cpu_s) << ") | " << fmt("%.1f", x.memory_mb) << " | "
        << fmt("%.2f", x.query.median) << " | " << fmt("%.2f", x.query.p95) << " | " << fmt("%.1f×", x.speedup) << " | "
        << fmt("%.3f", x.recall) << " | " << x.note << " |\n";
#ifndef MIEN_HAVE_FAISS
  s << "\nFAISS was not found at configure time: no FAISS rows.\n";
#endif
  return s.str();
}

nlohmann::json json_of(const std::vector<SizeResult>& res, const std::string& command) {
  nlohmann::json j;
  j["machine"] = cpu_model();
  j["cores"] = std::thread::hardware_concurrency();
  j["date"] = today();
  j["command"] = command;
  for (const auto& r : res) {
    nlohmann::json s = {{"frames", r.n}, {"pca_dims", r.k}, {"augment_s", r.augment_s}, {"build_database_s", r.build_db_s},
                        {"search_space_s", r.search_space_s},
                        {"build_database_cpu_s", r.build_db_cpu_s}, {"search_space_cpu_s", r.search_space_cpu_s}, {"frames_mb", r.frames_mb}, {"peak_rss_mb", r.peak_rss_mb},
                        {"rss_mb", r.rss_mb}};
    for (const auto& x : r.index)
      s["index"].push_back({{"name", x.name}, {"build_s", x.build_s}, {"build_cpu_s", x.build_cpu_s}, {"memory_mb", x.memory_mb},
                            {"median_us", x.query.median}, {"p95_us", x.query.p95}, {"speedup", x.speedup},
                            {"recall", x.recall}, {"note", x.note}});
    j["sizes"].push_back(s);
  }
  return j;
}

// Query time vs database size, log–log, one line per index (gnuplot, pngcairo).
void write_plot(const std::vector<SizeResult>& res, const std::string& png) {
  const std::string dat = png + ".dat", gp = png + ".gp";
  {
    std::ofstream d(dat);
    if (!d) throw IoError(dat + ": cannot write the plot data");
    for (size_t i = 0; i < res[0].index.size(); ++i) {
      d << "# " << res[0].index[i].name << "\n";
      for (const auto& r : res) d << r.n << " " << r.index[i].query.median << " " << r.index[i].query.p95 << "\n";
      d << "\n\n";
    }
  }
  std::ostringstream g;
  g << "set terminal pngcairo size 900,600 font 'DejaVu Sans,11'\nset output '" << png << "'\n"
    << "set logscale xy\nset grid\nset key top left\nset format x '10^{%L}'\n"
    << "set xlabel 'database size (frames)'\nset ylabel 'K=3 query time, µs (median; p95 dashed)'\n"
    << "set title 'mien: nearest-neighbour query time vs database size (one core)'\n"
    << "set xrange [" << res.front().n / 1.5 << ":" << res.back().n * 1.5 << "]\n"
    << "plot 20 w l lc rgb '#999999' dt 3 t '20 µs target'";
  const char* colors[] = {"#d62728", "#1f77b4", "#2ca02c", "#ff7f0e"};
  for (size_t i = 0; i < res[0].index.size(); ++i) {
    g << ", '" << dat << "' index " << i << " u 1:2 w lp lw 2 pt 7 lc rgb '" << colors[i % 4] << "' t '"
      << res[0].index[i].name << "'";
    g << ", '" << dat << "' index " << i << " u 1:3 w l lw 1 dt 2 lc rgb '" << colors[i % 4] << "' notitle";
  }
  g << "\n";
  write_file_atomic(gp, g.str());
  const std::string cmd = "gnuplot '" + gp + "'";
  if (std::system(cmd.c_str()) != 0) throw IoError(png + ": gnuplot failed (" + cmd + ")");
  std::remove(dat.c_str());
  std::remove(gp.c_str());
}

void run_scale(const ScaleOpts& o) {
#ifdef MIEN_HAVE_FAISS
  omp_set_num_threads(1);
#endif
  const std::vector<int> sizes = parse_int_list(o.sizes, "--sizes");
  parse_number_list(o.kd_eps, "--kd-eps");  // bad input fails before the long build
  parse_number_list(o.mien_ivf_probes, "--mien-ivf-probes", true);
  for (int n : sizes)
    if (n < 10) throw InvalidInput("--sizes: each size must be at least 10, got " + std::to_string(n));
  if (o.queries < 1) throw InvalidInput("--queries must be at least 1");
  std::ostringstream cmd;
  cmd << "mien bench --scale --sizes " << o.sizes << " --queries " << o.queries << " --seed " << o.seed << " --noise " << o.noise;
  if (o.leaf_size > 0) cmd << " --leaf-size " << o.leaf_size;

  const FaceKit kit = load_kit(o.data);
  const Layout mk = marker_layout(), pt = portrait_layout();
  const MotionFrames real = frames_of_takes(kit, mk, pt, default_takes(o.data));
  const Eigen::MatrixXd Q = noisy_queries(real.portraits, o.queries, o.noise, o.seed + 1000);
  std::vector<SizeResult> res;
  for (int n : sizes) {
    res.push_back(run_size(kit, mk, pt, real, n, Q, o));
    const auto& r = res.back();
    std::printf("%d frames (k=%d): build_database %.2f s, %.2f CPU s (search space %.2f s, %.2f CPU s), peak RSS %.0f MB\n",
                r.n, r.k, r.build_db_s, r.build_db_cpu_s, r.search_space_s, r.search_space_cpu_s, r.peak_rss_mb);
    for (const auto& x : r.index)
      std::printf("  %-22s build %8.3f s (%.3f CPU s)  median %10.2f µs  p95 %10.2f µs  speed-up %8.1f×  recall@3 %.3f  %s\n",
                  x.name.c_str(), x.build_s, x.build_cpu_s, x.query.median, x.query.p95, x.speedup, x.recall, x.note.c_str());
    std::fflush(stdout);
  }
#ifndef MIEN_HAVE_FAISS
  std::printf("FAISS was not found when mien was configured: no FAISS rows.\n");
#endif
  if (!o.markdown.empty()) write_file_atomic(o.markdown, markdown_of(res, o, cmd.str()));
  if (!o.json.empty()) write_file_atomic(o.json, json_of(res, cmd.str()).dump(2) + "\n");
  if (!o.plot.empty()) write_plot(res, o.plot);
}

}  // namespace

void register_bench(CLI::App& app) {
  auto* c = app.add_subcommand(
      "bench",
      "Timings on one core. Without --scale: per-stage latency of one query on the default database "
      "(PCA projection, kNN, blend, refine, deformation of 1 and 4 faces; median and p95 of N). With --scale: "
      "for each database size (real frames, then exact convex blends of 2-3 of them), build time, memory and K=3 "
      "query time of the KD-tree against brute force and FAISS (IndexFlatL2, IndexIVFFlat, IndexHNSWFlat), with recall@3");
  auto so = std::make_shared<StageOpts>();
  auto o = std::make_shared<ScaleOpts>();
  auto scale = std::make_shared<bool>(false);
  c->add_flag("--scale", *scale, "measure cost as the database grows instead of the per-stage latency");
  data_folder(c->add_option("--data", o->data, "data folder")->capture_default_str());
  input(c->add_option("--db", so->db, "stages: a database file (default: build one from every take in DATA)"));
  c->add_option("--repeat", so->repeat, "stages: timed queries per stage")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--sizes", o->sizes, "scale: database sizes in frames, comma-separated")->capture_default_str();
  c->add_option("--queries", o->queries, "scale: timed queries per size and index")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--seed", o->seed, "seed of the augmentation and the query noise")->capture_default_str();
  c->add_option("--noise", o->noise, "query noise σ, cm, on every portrait coordinate")->capture_default_str();
  c->add_option("--leaf-size", o->leaf_size, "scale: KD-tree leaf size (0: the KdTree default, 16)")->capture_default_str();
  c->add_option("--kd-eps", o->kd_eps, "scale: ε of the (1+ε)-approximate KD-tree rows, comma-separated (empty: none)")
      ->capture_default_str();
  c->add_option("--mien-ivf-probes", o->mien_ivf_probes, "scale: cells scanned per query by mien's own IVF, one row each, comma-separated (empty: none)")
      ->capture_default_str();
  c->add_option("--ivf-recall", o->ivf_recall, "scale: recall@3 the IVF nprobe must reach")->capture_default_str();
  c->add_option("--hnsw-recall", o->hnsw_recall, "scale: recall@3 the HNSW efSearch must reach")->capture_default_str();
  c->add_option("--hnsw-m", o->hnsw_m, "scale: HNSW graph degree M (0: no HNSW row; 16 is FAISS's usual)")->capture_default_str()->check(CLI::Range(0, 128));
  output(c->add_option("--json", o->json, "scale: also write the results as JSON"));
  output(c->add_option("--markdown", o->markdown, "scale: also write the Markdown tables (machine, date, command) to a file"));
  output(c->add_option("--plot", o->plot, "scale: also plot query time vs size (log-log PNG, needs gnuplot)"));
  implicit_paths(c, [o, so](std::vector<NamedPath>& in, std::vector<NamedPath>& out) {
    if (so->db.empty()) default_layout_inputs(in, "", "");  // the stages build a database from every take
    if (!o->plot.empty()) out.insert(out.end(), {{"--plot", o->plot + ".dat"}, {"--plot", o->plot + ".gp"}});
  });
  c->callback([o, so, scale] {
    if (*scale) {
      run_scale(*o);
    } else {
      so->data = o->data;
      so->seed = o->seed;
      so->noise = o->noise;
      run_stages(*so);
    }
  });
}

}  // namespace mien::cli
