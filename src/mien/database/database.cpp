#include "mien/database/database.h"

#include <zlib.h>

#include <algorithm>
#include <limits>
#include <random>

#include "mien/core/errors.h"
#include "mien/io/binary.h"
#include "mien/io/file.h"

namespace mien {

namespace {
constexpr char kMagic[8] = {'M', 'I', 'E', 'N', 'D', 'B', '\r', '\n'};
constexpr uint32_t kVersion = 1;

// 1.5× the distance within which 99% of frames find a frame of another take: beyond it, "far".
// The largest per-point distance is used, so one point dragged past the data is noticed.
double far_threshold(const Database& db) {
  const int n = db.size();
  if (n < 10) return 1e9;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<double> d;
  const int samples = std::min(n, 400);
  for (int s = 0; s < samples; ++s) {
    const int i = pick(rng);
    // The nearest frame of another take: how far a new performance typically is from the data.
    const Neighbors nb = db.tree().query(db.coeffs.row(i), 64);
    for (size_t j = 0; j < nb.index.size(); ++j)
      if (db.frames.take[nb.index[j]] != db.frames.take[i] || db.frames.take_names.size() == 1) {
        if (nb.index[j] == i) continue;
        d.push_back(portrait_max_distance(db.frames.portraits.row(i), db.frames.portraits.row(nb.index[j])));
        break;
      }
  }
  if (d.empty()) return 1e9;
  std::sort(d.begin(), d.end());
  return 1.5 * d[static_cast<size_t>(0.99 * (d.size() - 1))];
}
}  // namespace

double portrait_rms(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b) {
  return std::sqrt((a - b).squaredNorm() / (a.size() / 2));
}

double portrait_max_distance(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b) {
  double m = 0;
  for (Eigen::Index i = 0; i + 1 < a.size(); i += 2) m = std::max(m, std::hypot(a(i) - b(i), a(i + 1) - b(i + 1)));
  return m;
}

const KdTree& Database::tree() const {
  if (!tree_) tree_ = std::make_shared<KdTree>(coeffs);
  return *tree_;
}

void Database::build_index(int approximate_from) {
  reset_tree();
  tree();
  if (size() >= approximate_from) ivf_ = std::make_shared<const IvfIndex>(coeffs, IvfIndex::Options{});
}

Neighbors Database::nearest(const Eigen::RowVectorXd& c, int k) const {
  if (ivf_) {
    Neighbors n = ivf_->query(c, k);
    // Short only when float distances overflowed (a query far past the data): ask exactly.
    if (static_cast<int>(n.index.size()) >= std::min(k, size())) return n;
  }
  return tree().query(c, k);
}

void refit_search_space(Database& db, int k) {
  const PcaModel full = fit_pca(db.frames.portraits, static_cast<int>(db.frames.portraits.cols()));
  if (k <= 0) k = components_for_variance(full, 0.95);
  if (k > full.basis.cols()) throw InvalidInput("PCA dimension larger than the portrait");
  db.pca = full.truncated(k);
  db.coeffs = db.pca.project(db.frames.portraits);
  db.build_index();
  db.far_distance = far_threshold(db);
}

Database build_database(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                        MotionFrames frames, const BuildOptions& opt) {
  // The component library clusters 10 components per category: fewer frames cannot be built.
  constexpr int kMinFrames = 10;
  if (frames.size() < kMinFrames)
    throw InvalidInput("build-db: need at least " + std::to_string(kMinFrames) + " frames, got " +
                       std::to_string(frames.size()));
  markers.check_vertices(kit.num_vertices());
  portrait.check_vertices(kit.num_vertices());
  Database db;
  db.marker_layout = markers;
  db.portrait_layout = portrait;
  db.frames = std::move(frames);
  db.weight_names = kit.expression_names();
  db.neutral_markers = markers_of(kit.neutral().V, markers);
  db.neutral_portrait = portrait_of(kit.neutral().V, portrait);
  refit_search_space(db, opt.pca_dims);
  db.propagation = PropagationModel::fit(db.frames.portraits, portrait);
  db.library = ComponentLibrary::fit(db.frames.portraits, portrait);
  return db;
}

// A section is written as name, length, bytes, so readers can skip what they do not know.
void save_database(const std::string& path, const Database& db) {
  BinaryWriter body;
  auto section = [&](const std::string& name, const BinaryWriter& w) {
    body.str(name);
    body.str(w.bytes());
  };
  {
    BinaryWriter w;
    w.str(db.marker_layout.source);
    w.str(db.portrait_layout.source);
    section("layouts", w);
  }
  {
    BinaryWriter w;
    w.matrix(db.frames.markers);
    w.matrix(db.frames.portraits);
    w.matrix(db.frames.weights);
    w.ints(db.frames.take);
    w.ints(db.frames.frame);
    w.strings(db.frames.take_names);
    w.strings(db.weight_names);
    w.matrix(db.neutral_markers);
    w.matrix(db.neutral_portrait);
    section("frames", w);
  }
  {
    BinaryWriter w;
    w.matrix(db.pca.mean);
    w.matrix(db.pca.basis);
    w.matrix(db.pca.variance);
    w.matrix(db.pca.spectrum);
    w.f64(db.far_distance);
    section("search", w);
  }
  if (!db.propagation.empty()) {
    BinaryWriter w;
    w.str(db.propagation.serialize());
    section("propagation", w);
  }
  if (!db.library.empty()) {
    BinaryWriter w;
    w.str(db.library.serialize());
    section("library", w);
  }
  for (const auto& [name, bytes] : db.sections) {
    BinaryWriter w;
    w.raw(bytes.data(), bytes.size());
    section(name, w);
  }
  const std::string& payload = body.bytes();
  const uint32_t crc = static_cast<uint32_t>(
      crc32_z(0L, reinterpret_cast<const Bytef*>(payload.data()), payload.size()));
  BinaryWriter head;
  head.raw(kMagic, 8);
  head.u32(kVersion);
  head.u64(payload.size());
  head.u32(crc);
  write_file_atomic(path, [&](std::ostream& o) {
    o.write(head.bytes().data(), head.bytes().size());
    o.write(payload.data(), payload.size());
  });
}

namespace {
// A 1×n matrix (or an empty one) as a row vector; anything else is a shape error naming `what`.
Eigen::RowVectorXd row_vector(const Eigen::MatrixXd& M, const std::string& path, const char* what) {
  if (M.size() == 0) return Eigen::RowVectorXd();
  if (M.rows() != 1)
    throw InvalidInput(path + ": inconsistent database (" + what + " is " + std::to_string(M.rows()) + "×" +
                       std::to_string(M.cols()) + ", not one row)");
  return M;
}
// An n×1 matrix (or an empty one) as a column vector.
Eigen::VectorXd col_vector(const Eigen::MatrixXd& M, const std::string& path, const char* what) {
  if (M.size() == 0) return Eigen::VectorXd();
  if (M.cols() != 1)
    throw InvalidInput(path + ": inconsistent database (" + what + " is " + std::to_string(M.rows()) + "×" +
                       std::to_string(M.cols()) + ", not one column)");
  return M;
}

// Every cross-field invariant the rest of mien relies on, so a loaded database can be indexed
// without further checks (each of these once crashed a command when violated).
void check_consistent(const Database& db, const std::string& path) {
  auto bad = [&](const std::string& why) { throw InvalidInput(path + ": inconsistent database (" + why + ")"); };
  const MotionFrames& f = db.frames;
  const auto n = f.markers.rows();
  const auto M = db.marker_layout.size(), P = db.portrait_layout.size();
  if (n < 1) bad("no frames");
  if (f.portraits.rows() != n || f.weights.rows() != n) bad("frame matrices have different row counts");
  if (static_cast<Eigen::Index>(f.take.size()) != n) bad("take vector has " + std::to_string(f.take.size()) + " entries for " + std::to_string(n) + " frames");
  if (static_cast<Eigen::Index>(f.frame.size()) != n) bad("frame vector has " + std::to_string(f.frame.size()) + " entries for " + std::to_string(n) + " frames");
  if (f.take_names.empty()) bad("no take names");
  for (int t : f.take)
    if (t < 0 || t >= static_cast<int>(f.take_names.size())) bad("take index " + std::to_string(t) + " past the take names");
  if (f.markers.cols() != 3 * M) bad("markers have " + std::to_string(f.markers.cols()) + " columns, the marker layout needs " + std::to_string(3 * M));
  if (f.portraits.cols() != 2 * P) bad("portraits have " + std::to_string(f.portraits.cols()) + " columns, the portrait layout needs " + std::to_string(2 * P));
  if (f.weights.cols() < 1 || f.weights.cols() != static_cast<Eigen::Index>(db.weight_names.size()))
    bad("weights have " + std::to_string(f.weights.cols()) + " columns for " + std::to_string(db.weight_names.size()) + " expression names");
  if (db.neutral_markers.size() != 3 * M) bad("neutral markers have " + std::to_string(db.neutral_markers.size()) + " values, need " + std::to_string(3 * M));
  if (db.neutral_portrait.size() != 2 * P) bad("neutral portrait has " + std::to_string(db.neutral_portrait.size()) + " values, need " + std::to_string(2 * P));
  if (!f.markers.allFinite() || !f.portraits.allFinite() || !f.weights.allFinite() ||
      !db.neutral_markers.allFinite() || !db.neutral_portrait.allFinite())
    bad("non-finite frame values");
  const PcaModel& pca = db.pca;
  if (pca.basis.rows() != 2 * P || pca.basis.cols() < 1 || pca.basis.cols() > 2 * P) bad("PCA basis is " + std::to_string(pca.basis.rows()) + "×" + std::to_string(pca.basis.cols()) + " for " + std::to_string(2 * P) + " portrait values");
  if (pca.mean.size() != 2 * P) bad("PCA mean size");
  if (pca.variance.size() != pca.basis.cols()) bad("PCA variance size");
  if (pca.spectrum.size() != 0 && pca.spectrum.size() != 2 * P) bad("PCA spectrum size");
  if (!pca.basis.allFinite() || !pca.mean.allFinite() || !pca.variance.allFinite() || !pca.spectrum.allFinite())
    bad("non-finite PCA values");
  // NaN would compare false and silently disable the far warning.
  if (!(db.far_distance > 0)) bad("far distance " + std::to_string(db.far_distance) + " is not a positive number");
  if (!db.propagation.empty() && db.propagation.num_points() != P) bad("propagation model and layout sizes disagree");
  for (const auto& c : db.library.categories) {
    for (size_t i = 0; i < c.points.size(); ++i)
      if (c.points[i] < 0 || c.points[i] >= P || (i && c.points[i] <= c.points[i - 1]))
        bad("library component " + c.name + " points are not ascending indices into the layout");
    if (c.centres.rows() < 1) bad("library component " + c.name + " has no centres");
    if (!c.centres.allFinite()) bad("library component " + c.name + " has non-finite centres");
  }
  for (const Layout* L : {&db.marker_layout, &db.portrait_layout})
    for (const auto& p : L->points)
      if (p.mirror < -1) bad("layout point " + p.name + " has a negative mirror");
}
}  // namespace

Database load_database(const std::string& path) { return parse_database(read_file(path), path); }

Database parse_database(const std::string& bytes, const std::string& path) {
  BinaryReader head(bytes, path);
  char magic[8] = {};
  if (bytes.size() < 24) throw InvalidInput(path + ": not a mien database (too short)");
  head.raw(magic, 8);
  if (std::memcmp(magic, kMagic, 8) != 0) throw InvalidInput(path + ": not a mien database (bad magic)");
  const uint32_t version = head.u32();
  if (version != kVersion)
    throw InvalidInput(path + ": database version " + std::to_string(version) + ", this mien reads " +
                       std::to_string(kVersion) + " (rebuild it with mien build-db)");
  const uint64_t size = head.u64();
  const uint32_t crc = head.u32();
  if (bytes.size() - 24 != size)
    throw InvalidInput(path + ": truncated or padded database (" + std::to_string(bytes.size() - 24) +
                       " bytes of payload, header says " + std::to_string(size) + ")");
  const uint32_t actual = static_cast<uint32_t>(
      crc32_z(0L, reinterpret_cast<const Bytef*>(bytes.data() + 24), static_cast<size_t>(size)));
  if (actual != crc) throw InvalidInput(path + ": corrupt database (checksum mismatch)");

  Database db;
  const std::string payload = bytes.substr(24);
  BinaryReader body(payload, path);
  bool have_frames = false, have_search = false, have_layouts = false;
  while (!body.done()) {
    const std::string name = body.str();
    const std::string data = body.str();
    BinaryReader r(data, path + " [" + name + "]");
    if (name == "layouts") {
      db.marker_layout = parse_layout(r.str(), path + " [marker layout]");
      db.portrait_layout = parse_layout(r.str(), path + " [portrait layout]");
      have_layouts = true;
    } else if (name == "frames") {
      db.frames.markers = r.matrix();
      db.frames.portraits = r.matrix();
      db.frames.weights = r.matrix();
      db.frames.take = r.ints();
      db.frames.frame = r.ints();
      db.frames.take_names = r.strings();
      db.weight_names = r.strings();
      db.neutral_markers = row_vector(r.matrix(), path, "the neutral markers");
      db.neutral_portrait = row_vector(r.matrix(), path, "the neutral portrait");
      have_frames = true;
    } else if (name == "search") {
      db.pca.mean = row_vector(r.matrix(), path, "the PCA mean");
      db.pca.basis = r.matrix();
      db.pca.variance = col_vector(r.matrix(), path, "the PCA variance");
      db.pca.spectrum = col_vector(r.matrix(), path, "the PCA spectrum");
      db.far_distance = r.f64();
      have_search = true;
    } else if (name == "propagation") {
      try {
        db.propagation = PropagationModel::deserialize(r.str());
      } catch (const InvalidInput& e) {
        throw InvalidInput(path + ": " + e.what());
      }
    } else if (name == "library") {
      try {
        db.library = ComponentLibrary::deserialize(r.str());
      } catch (const InvalidInput& e) {
        throw InvalidInput(path + ": " + e.what());
      }
    } else {
      db.sections[name] = data;
    }
  }
  if (!have_frames || !have_search || !have_layouts) throw InvalidInput(path + ": database lacks a required section");
  check_consistent(db, path);
  db.coeffs = db.pca.project(db.frames.portraits);
  db.build_index();
  return db;
}

}  // namespace mien
