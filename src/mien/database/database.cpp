#include "mien/database/database.h"

#include <zlib.h>

#include <algorithm>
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

void refit_search_space(Database& db, int k) {
  const PcaModel full = fit_pca(db.frames.portraits, static_cast<int>(db.frames.portraits.cols()));
  if (k <= 0) k = components_for_variance(full, 0.95);
  if (k > full.basis.cols()) throw InvalidInput("PCA dimension larger than the portrait");
  db.pca = full.truncated(k);
  db.coeffs = db.pca.project(db.frames.portraits);
  db.reset_tree();
  db.far_distance = far_threshold(db);
}

Database build_database(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                        MotionFrames frames, const BuildOptions& opt) {
  if (frames.size() < 2) throw InvalidInput("build-db: need at least 2 frames");
  for (const Layout* L : {&markers, &portrait})
    for (const auto& p : L->points)
      if (p.vertex >= kit.num_vertices())
        throw InvalidInput("layout point " + p.name + " names vertex " + std::to_string(p.vertex) + " past the mesh");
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
      crc32(0L, reinterpret_cast<const Bytef*>(payload.data()), static_cast<uInt>(payload.size())));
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

Database load_database(const std::string& path) {
  const std::string bytes = read_file(path);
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
      crc32(0L, reinterpret_cast<const Bytef*>(bytes.data() + 24), static_cast<uInt>(size)));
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
      db.neutral_markers = r.matrix();
      db.neutral_portrait = r.matrix();
      have_frames = true;
    } else if (name == "search") {
      db.pca.mean = r.matrix();
      db.pca.basis = r.matrix();
      db.pca.variance = r.matrix();
      db.pca.spectrum = r.matrix();
      db.far_distance = r.f64();
      have_search = true;
    } else if (name == "propagation") {
      db.propagation = PropagationModel::deserialize(r.str());
    } else if (name == "library") {
      db.library = ComponentLibrary::deserialize(r.str());
    } else {
      db.sections[name] = data;
    }
  }
  if (!have_frames || !have_search || !have_layouts) throw InvalidInput(path + ": database lacks a required section");
  const auto n = db.frames.markers.rows();
  if (db.frames.portraits.rows() != n || db.frames.weights.rows() != n ||
      static_cast<Eigen::Index>(db.frames.take.size()) != n ||
      db.frames.markers.cols() != 3 * db.marker_layout.size() ||
      db.frames.portraits.cols() != 2 * db.portrait_layout.size() ||
      db.pca.basis.rows() != db.frames.portraits.cols() || db.pca.mean.size() != db.pca.basis.rows())
    throw InvalidInput(path + ": inconsistent database (frame and layout sizes disagree)");
  if (!db.propagation.empty() && db.propagation.num_points() != db.num_points())
    throw InvalidInput(path + ": inconsistent database (propagation model and layout sizes disagree)");
  for (const auto& c : db.library.categories)
    if (c.points.back() >= db.num_points())
      throw InvalidInput(path + ": inconsistent database (library component " + c.name + " past the layout)");
  db.coeffs = db.pca.project(db.frames.portraits);
  db.tree();
  return db;
}

}  // namespace mien
