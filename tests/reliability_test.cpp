// Regression tests of the reliability audit (issue 12): each test holds the reproducer of one
// finding. Binary reproducers are made here; text ones live in tests/data/bad/<format>/.
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>
#include <zlib.h>

#include "helpers.h"
#include "mien/anim/anim.h"
#include "mien/anim/keys_json.h"
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/io/binary.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"
#include "mien/io/obj.h"
#include "mien/io/portrait_csv.h"
#include "mien/landmarks/image_io.h"
#include "mien/pca/pca.h"
#include "mien/poser/poser.h"
#include "mien/search/search.h"

using namespace mien;
namespace fs = std::filesystem;

namespace {

std::string bad_file(const std::string& rel) { return std::string(MIEN_SOURCE_DIR) + "/tests/data/bad/" + rel; }

// Everything written into a FIFO until its writer closes it (read_file refuses pipes).
std::string read_fifo(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Expects `f` to throw E whose message contains every one of `needles`.
template <class E, class F>
void expect_error(F&& f, std::initializer_list<std::string> needles) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one mentioning " << *needles.begin();
  } catch (const E& e) {
    for (const auto& n : needles) EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << e.what();
  }
}

// The parts of a database file, each matrix free to take any shape, so a test can write one
// field wrong and the rest right (the checksum is always recomputed: the reader's section and
// consistency checks are what is tested).
struct DbParts {
  std::string marker_layout = "index,name,vertex,region\n0,m0,0,cheek\n1,m1,1,cheek\n2,m2,2,brow\n";
  std::string portrait_layout =
      "index,name,vertex,region,mirror\n0,p0,0,left_eye,1\n1,p1,1,right_eye,0\n2,p2,2,upper_lip,2\n3,p3,3,lower_lip,3\n";
  Eigen::MatrixXd markers, portraits, weights, neutral_markers, neutral_portrait;
  std::vector<int> take, frame;
  std::vector<std::string> take_names{"t0", "t1"}, weight_names{"a", "b"};
  Eigen::MatrixXd mean, basis, variance, spectrum;
  double far = 1.5;
  std::string library;  ///< a serialised ComponentLibrary, empty: no section.

  DbParts() {
    const int n = 12;
    markers = test::gaussian(n, 9, 1);
    portraits = test::gaussian(n, 8, 2);
    weights = test::gaussian(n, 2, 3).cwiseAbs();
    for (int i = 0; i < n; ++i) take.push_back(i % 2), frame.push_back(i);
    neutral_markers = Eigen::MatrixXd::Zero(1, 9);
    neutral_portrait = Eigen::MatrixXd::Zero(1, 8);
    const PcaModel pca = fit_pca(portraits, 8).truncated(3);
    mean = pca.mean;
    basis = pca.basis;
    variance = pca.variance;
    spectrum = fit_pca(portraits, 8).spectrum;
    ComponentLibrary lib;
    lib.categories.push_back({"mouth", {"upper_lip", "lower_lip"}, {2, 3}, test::gaussian(2, 4, 4), {6, 6}});
    library = lib.serialize();
  }

  std::string bytes() const {
    BinaryWriter body;
    auto section = [&](const std::string& name, const BinaryWriter& w) {
      body.str(name);
      body.str(w.bytes());
    };
    BinaryWriter l;
    l.str(marker_layout);
    l.str(portrait_layout);
    section("layouts", l);
    BinaryWriter f;
    f.matrix(markers);
    f.matrix(portraits);
    f.matrix(weights);
    f.ints(take);
    f.ints(frame);
    f.strings(take_names);
    f.strings(weight_names);
    f.matrix(neutral_markers);
    f.matrix(neutral_portrait);
    section("frames", f);
    BinaryWriter s;
    s.matrix(mean);
    s.matrix(basis);
    s.matrix(variance);
    s.matrix(spectrum);
    s.f64(far);
    section("search", s);
    if (!library.empty()) {
      BinaryWriter w;
      w.str(library);
      section("library", w);
    }
    return with_header(body.bytes());
  }
  static std::string with_header(const std::string& payload) {
    BinaryWriter head;
    head.raw("MIENDB\r\n", 8);
    head.u32(1);
    head.u64(payload.size());
    head.u32(static_cast<uint32_t>(crc32_z(0, reinterpret_cast<const Bytef*>(payload.data()), payload.size())));
    return head.bytes() + payload;
  }
};

// Writes the parts as a file and expects load_database to refuse it naming the file and `why`.
void expect_bad_db(const DbParts& parts, const std::string& why) {
  const std::string path = test::temp_dir("baddb") + "/field.db";
  write_file_atomic(path, parts.bytes());
  expect_error<InvalidInput>([&] { load_database(path); }, {"field.db", why});
}

}  // namespace

// The synthetic database itself is valid: the tests below each break one field of it.
TEST(ReliabilityDatabase, SyntheticDatabaseLoadsAndAnswers) {
  const std::string path = test::temp_dir("gooddb") + "/ok.db";
  write_file_atomic(path, DbParts().bytes());
  const Database db = load_database(path);
  EXPECT_EQ(db.size(), 12);
  EXPECT_EQ(db.num_points(), 4);
  const Match m = match_portrait(db, db.frames.portraits.row(5));
  EXPECT_EQ(m.frames[0], 5);
}

// Finding 1: a vector section stored as a matrix of another shape (was a segfault in every command).
TEST(ReliabilityDatabase, VectorSectionsOfTheWrongShapeAreRefused) {
  DbParts a;
  a.neutral_portrait = Eigen::MatrixXd::Zero(0, 8);
  expect_bad_db(a, "neutral portrait has 0 values");
  DbParts b;
  b.neutral_portrait = Eigen::MatrixXd::Zero(2, 4);
  expect_bad_db(b, "the neutral portrait is 2×4");
  DbParts c;
  c.variance = Eigen::MatrixXd::Ones(1, 3);
  expect_bad_db(c, "the PCA variance is 1×3");
  DbParts d;
  d.mean = Eigen::MatrixXd::Zero(2, 4);
  expect_bad_db(d, "the PCA mean is 2×4");
  DbParts e;
  e.neutral_markers = Eigen::MatrixXd::Zero(3, 3);
  expect_bad_db(e, "the neutral markers is 3×3");
}

// Finding 2: one field inconsistent with the rest (crashes and heap-overflow writes in the CLI and studio).
TEST(ReliabilityDatabase, InconsistentFieldsAreRefused) {
  DbParts take;
  take.take[3] = 7;
  expect_bad_db(take, "take index 7 past the take names");
  DbParts frame;
  frame.frame.clear();
  expect_bad_db(frame, "frame vector has 0 entries for 12 frames");
  DbParts lib;
  ComponentLibrary L;
  L.categories.push_back({"mouth", {"upper_lip", "lower_lip"}, {3, 2}, test::gaussian(2, 4, 4), {6, 6}});
  lib.library = L.serialize();
  expect_bad_db(lib, "points are not ascending");
  DbParts past;
  ComponentLibrary P;
  P.categories.push_back({"mouth", {"upper_lip", "lower_lip"}, {2, 9}, test::gaussian(2, 4, 4), {6, 6}});
  past.library = P.serialize();
  expect_bad_db(past, "points are not ascending indices into the layout");
  DbParts neutral;
  neutral.neutral_portrait = Eigen::MatrixXd::Zero(1, 6);
  expect_bad_db(neutral, "neutral portrait has 6 values, need 8");
  DbParts weights;
  weights.weights = Eigen::MatrixXd::Zero(12, 1);
  expect_bad_db(weights, "weights have 1 columns for 2 expression names");
  DbParts portraits;
  portraits.portraits = test::gaussian(12, 6, 9);
  expect_bad_db(portraits, "portraits have 6 columns");
}

// Finding 10: no frames, a NaN far distance (it silently disabled the far warning).
TEST(ReliabilityDatabase, EmptyDatabaseAndNanThresholdAreRefused) {
  DbParts empty;
  empty.markers.resize(0, 9);
  empty.portraits.resize(0, 8);
  empty.weights.resize(0, 2);
  empty.take.clear();
  empty.frame.clear();
  expect_bad_db(empty, "no frames");
  DbParts nan;
  nan.far = std::numeric_limits<double>::quiet_NaN();
  expect_bad_db(nan, "far distance");
  DbParts inf;
  inf.portraits(2, 3) = std::numeric_limits<double>::infinity();
  expect_bad_db(inf, "non-finite");
}

// Finding 3: rows×cols that wrap 64 bits, and empty matrices (memcpy from/to nullptr).
TEST(ReliabilityBinary, HugeMatrixHeaderIsAnErrorNamingTheFile) {
  BinaryWriter w;
  w.u64(1ull << 31);
  w.u64(1ull << 31);  // 2^62 doubles: 2^65 bytes, which wrapped to 0 in rows*cols*8
  w.raw("12345678", 8);
  BinaryReader r(w.bytes(), "huge.db [frames]");
  expect_error<InvalidInput>([&] { r.matrix(); }, {"huge.db", "larger than the data left"});
  BinaryWriter v;
  v.u64(0x2000000000000001ull);
  v.u64(8);
  BinaryReader r2(v.bytes(), "wrap.db");
  expect_error<InvalidInput>([&] { r2.matrix(); }, {"wrap.db"});
}

TEST(ReliabilityBinary, EmptyMatricesRoundTrip) {
  BinaryWriter w;
  w.matrix(Eigen::MatrixXd());
  w.matrix(Eigen::MatrixXd(0, 5));
  w.matrix(Eigen::MatrixXd(3, 0));
  BinaryReader r(w.bytes(), "empty");
  EXPECT_EQ(r.matrix().size(), 0);
  const Eigen::MatrixXd b = r.matrix(), c = r.matrix();
  EXPECT_EQ(b.cols(), 5);
  EXPECT_EQ(c.rows(), 3);
  EXPECT_TRUE(r.done());
}

// Finding 4: writers and crashes never leave a broken output or stray temporaries.
TEST(ReliabilityAtomicWrite, TwoWritersAtOnceEachLeaveACompleteFile) {
  const std::string dir = test::temp_dir("two_writers"), out = dir + "/v.f32";
  const std::string a(3 << 20, 'a'), b(1 << 20, 'b');
  std::mutex mu;
  std::condition_variable cv;
  bool a_started = false, b_done = false;
  std::thread ta([&] {
    write_file_atomic(out, [&](std::ostream& o) {
      o.write(a.data(), 1000);
      {
        std::unique_lock<std::mutex> lock(mu);
        a_started = true;
        cv.notify_all();
        cv.wait(lock, [&] { return b_done; });  // A is paused mid-write while B writes all of its file
      }
      o.write(a.data() + 1000, a.size() - 1000);
    });
  });
  {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return a_started; });
  }
  write_file_atomic(out, b);
  EXPECT_EQ(read_file(out), b);  // B's complete file while A is still writing
  {
    std::lock_guard<std::mutex> lock(mu);
    b_done = true;
  }
  cv.notify_all();
  ta.join();
  EXPECT_EQ(read_file(out), a);  // the last rename wins, complete
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().filename(), "v.f32");
  }
  EXPECT_EQ(files, 1);
}

TEST(ReliabilityAtomicWrite, StrangersTmpIsKeptAndDeadWritersTemporariesAreRemoved) {
  const std::string dir = test::temp_dir("stale"), out = dir + "/out.csv";
  write_file_atomic(dir + "/out.csv.tmp", std::string("someone else's file"));
  // A temporary of a writer that was killed: a process that has exited.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  const std::string stale = dir + "/.out.csv.tmp-" + std::to_string(child) + "-AbCdEf";
  std::ofstream(stale) << "half a file";
  const std::string live = dir + "/.out.csv.tmp-" + std::to_string(getpid()) + "-live00";  // a writer still running
  std::ofstream(live) << "in progress";
  write_file_atomic(out, std::string("new"));
  EXPECT_EQ(read_file(out), "new");
  EXPECT_EQ(read_file(dir + "/out.csv.tmp"), "someone else's file");
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));
}

TEST(ReliabilityAtomicWrite, FailureLeavesOldFileAndNoTemporary) {
  const std::string dir = test::temp_dir("fail"), out = dir + "/a.txt";
  write_file_atomic(out, std::string("old"));
  EXPECT_THROW(write_file_atomic(out, [](std::ostream& o) {
                 o << "partial";
                 throw IoError("interrupted");
               }),
               IoError);
  EXPECT_EQ(read_file(out), "old");
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().filename(), "a.txt");
}

TEST(ReliabilityAtomicWrite, SymlinkIsFollowedAndKeptModeIsPreserved) {
  const std::string dir = test::temp_dir("symlink");
  fs::create_directories(dir + "/real");
  write_file_atomic(dir + "/real/target.csv", std::string("old"));
  ::chmod((dir + "/real/target.csv").c_str(), 0640);
  fs::create_symlink("real/target.csv", dir + "/link.csv");
  write_file_atomic(dir + "/link.csv", std::string("new"));
  EXPECT_TRUE(fs::is_symlink(dir + "/link.csv"));
  EXPECT_EQ(read_file(dir + "/real/target.csv"), "new");
  struct stat st {};
  ::stat((dir + "/real/target.csv").c_str(), &st);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
  // A dangling link creates the file it points to.
  fs::create_symlink("real/fresh.csv", dir + "/dangling.csv");
  write_file_atomic(dir + "/dangling.csv", std::string("x"));
  EXPECT_EQ(read_file(dir + "/real/fresh.csv"), "x");
}

TEST(ReliabilityAtomicWrite, BackupKeepsThePreviousVersion) {
  const std::string dir = test::temp_dir("bak"), out = dir + "/s.json";
  write_file_atomic(out, std::string("v1"), {.keep_backup = true});
  EXPECT_FALSE(fs::exists(out + ".bak"));
  write_file_atomic(out, std::string("v2"), {.keep_backup = true});
  write_file_atomic(out, std::string("v3"), {.keep_backup = true});
  EXPECT_EQ(read_file(out), "v3");
  EXPECT_EQ(read_file(out + ".bak"), "v2");
}

// A new user's `--out-weights /dev/full` (as root) replaced the machine's /dev/full by a regular
// file: the temporary was renamed onto the device. Devices and pipes are written in place.
TEST(ReliabilityAtomicWrite, DevicesAndPipesAreWrittenInPlaceNeverReplaced) {
  const std::string dir = test::temp_dir("devices");
  // A FIFO read by another thread gets the content, and stays a FIFO.
  const std::string fifo = dir + "/pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::string got;
  std::thread reader([&] { got = read_fifo(fifo); });
  write_file_atomic(fifo, std::string("weights\n1,2\n"));
  reader.join();
  EXPECT_EQ(got, "weights\n1,2\n");
  struct stat st {};
  ASSERT_EQ(::stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the pipe is still a pipe";
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().filename(), "pipe") << "no temporary left";
  // Character devices of our own (mknod needs root; the null and full devices' numbers).
  const std::string null_dev = dir + "/null", full_dev = dir + "/full";
  if (::mknod(null_dev.c_str(), S_IFCHR | 0666, ::makedev(1, 3)) != 0 ||
      ::mknod(full_dev.c_str(), S_IFCHR | 0666, ::makedev(1, 7)) != 0)
    GTEST_SKIP() << "mknod needs root: the device half is not run";
  write_file_atomic(null_dev, std::string(1 << 16, 'x'));
  ASSERT_EQ(::stat(null_dev.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode)) << "the null device is still a device";
  expect_error<IoError>([&] { write_file_atomic(full_dev, std::string(1 << 16, 'x')); }, {full_dev, "write failed"});
  ASSERT_EQ(::stat(full_dev.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode)) << "a failed write leaves the device too";
}

// Finding 5 (the core of it): the same file through other spellings, links and hard links.
TEST(ReliabilitySameFile, SeesThroughSpellingsAndLinks) {
  const std::string dir = test::temp_dir("same");
  write_file_atomic(dir + "/my.db", std::string("db"));
  fs::create_symlink("my.db", dir + "/link.db");
  fs::create_hard_link(dir + "/my.db", dir + "/hard.db");
  EXPECT_TRUE(same_file(dir + "/my.db", dir + "/./my.db"));
  EXPECT_TRUE(same_file(dir + "/my.db", dir + "/link.db"));
  EXPECT_TRUE(same_file(dir + "/my.db", dir + "/hard.db"));
  EXPECT_TRUE(same_file(dir + "/new.csv", dir + "/../" + fs::path(dir).filename().string() + "/new.csv"));
  EXPECT_FALSE(same_file(dir + "/my.db", dir + "/other.db"));
}

// Finding 7: indices past 32 bits were narrowed before the range check.
TEST(ReliabilityObj, IndicesPast32BitsAreOutOfRange) {
  expect_error<InvalidInput>([] { read_obj(bad_file("obj/index_wrap.obj")); }, {"index_wrap.obj:4", "4294967297"});
  expect_error<InvalidInput>([] { read_obj(bad_file("obj/negative_wrap.obj")); }, {"negative_wrap.obj:4", "-4294967299"});
  expect_error<InvalidInput>([] { read_obj(bad_file("obj/uv_wrap.obj")); }, {"uv_wrap.obj:5", "texture index 4294967297"});
}

// Finding 8: duplicate columns, missing columns, values far outside [0,1], a negative count.
TEST(ReliabilityLiveLink, BadColumnsAndValuesAreErrors) {
  expect_error<InvalidInput>([] { read_livelink(bad_file("livelink/duplicate_column.csv")); },
                             {"duplicate_column.csv:1", "EyeWideLeft", "twice"});
  expect_error<InvalidInput>([] { read_livelink(bad_file("livelink/value_1e308.csv")); }, {"value_1e308.csv:2", "1e308"});
  expect_error<InvalidInput>([] { read_livelink(bad_file("livelink/value_negative.csv")); }, {"value_negative.csv:2", "-3.5"});
  expect_error<InvalidInput>([] { read_livelink(bad_file("livelink/count_negative.csv")); },
                             {"count_negative.csv:2", "BlendShapeCount -1"});
  const Take t = read_livelink(bad_file("livelink/missing_34_columns.csv"));
  EXPECT_EQ(t.missing_columns, 34);
  ASSERT_EQ(t.missing.size(), 34u);
  EXPECT_EQ(t.missing[0], arkit_names()[18]);
}

// Finding 9: layouts and portraits.
TEST(ReliabilityLayout, NegativeMirrorAndVertexPastTheMeshNameTheFile) {
  expect_error<InvalidInput>([] { read_layout(bad_file("layout/negative_mirror.csv")); }, {"negative_mirror.csv:3", "mirror"});
  const Layout L = read_layout(bad_file("layout/vertex_past_mesh.csv"));
  expect_error<InvalidInput>([&] { L.check_vertices(100); }, {"vertex_past_mesh.csv:3", "point p1", "vertex 26720", "has 100"});
  expect_error<InvalidInput>([&] { portrait_of(Eigen::MatrixXd::Zero(100, 3), L); }, {"vertex_past_mesh.csv:3", "p1"});
}

TEST(ReliabilityPortraitCsv, BinaryHeaderIsNotEchoedRaw) {
  std::string junk = "x0,y";
  for (int i = 0; i < 5000; ++i) junk += static_cast<char>(i * 37 % 256);
  try {
    parse_portraits(junk + "\n1,2\n", "junk.csv");
    ADD_FAILURE() << "accepted a binary header";
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("junk.csv:1"), std::string::npos);
    EXPECT_LT(msg.size(), 200u);
    for (char c : msg) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << "unprintable byte in the message";
  }
}

// Finding 10: a query so far away that squared distances overflow found no neighbours, and
// the unfilled slots read as frame 0 at distance 0 (an "exact match").
TEST(ReliabilitySearch, HugeQueryIsNotAnExactMatchOfFrameZero) {
  const Eigen::MatrixXd P = test::gaussian(200, 4, 11);
  const KdTree tree(P);
  const Eigen::RowVectorXd far = Eigen::RowVectorXd::Constant(4, 1e200);
  const Neighbors nb = tree.query(far, 3);
  ASSERT_EQ(nb.index.size(), 3u);
  for (double d : nb.distance) EXPECT_GT(d, 1e100);
  const std::vector<double> w = idw_weights(nb.distance);
  double s = 0;
  for (double x : w) {
    EXPECT_TRUE(std::isfinite(x));
    s += x;
  }
  EXPECT_NEAR(s, 1.0, 1e-12);
  // A large but representable query still agrees with brute force.
  const Eigen::RowVectorXd big = Eigen::RowVectorXd::Constant(4, 1e6);
  EXPECT_EQ(tree.query(big, 3).index, knn_brute_force(P, big, 3).index);
  EXPECT_THROW(tree.query(Eigen::RowVectorXd::Constant(4, std::nan("")), 3), InvalidInput);
}

TEST(ReliabilitySearch, HugePortraitIsReportedFar) {
  const std::string path = test::temp_dir("fardb") + "/far.db";
  write_file_atomic(path, DbParts().bytes());
  const Database db = load_database(path);
  const Match m = match_portrait(db, Eigen::RowVectorXd::Constant(8, 1e160));
  EXPECT_TRUE(m.far);
  EXPECT_GT(m.distance_to_data, 1e100);
  // The same through the IVF index large databases use: its float distances overflow, the
  // exact tree answers; a frame's own portrait is still found exactly.
  Database big = db;
  big.build_index(0);
  ASSERT_TRUE(big.approximate_search());
  EXPECT_FALSE(db.approximate_search()) << "a copy's index is its own";
  const Match a = match_portrait(big, Eigen::RowVectorXd::Constant(8, 1e160));
  EXPECT_TRUE(a.far);
  EXPECT_GT(a.distance_to_data, 1e100);
  for (int i = 0; i < big.size(); ++i) {
    const Match e = match_portrait(big, big.frames.portraits.row(i));
    EXPECT_EQ(e.distances.front(), 0) << "frame " << i;
    EXPECT_FALSE(e.far);
  }
  big.build_index();
  EXPECT_FALSE(big.approximate_search()) << "a small database searches exactly again";
}

TEST(ReliabilityDatabase, BuildNeedsEnoughFramesAndSaysHowMany) {
  MIEN_REQUIRE_DATA();
  const FaceKit kit = FaceKit::load(test::data_dir() + "/ICT-FaceKit/FaceXModel", 2);
  const Layout m = read_layout(default_layout_dir() + "/markers.csv"), p = read_layout(default_layout_dir() + "/portrait.csv");
  Take t = read_livelink(test::data_dir() + "/LiveLinkFace-takes/apfel.csv.gz");
  t.weights = t.weights.topRows(5).eval();
  t.timecodes.resize(5);
  expect_error<InvalidInput>([&] { build_database(kit, m, p, frames_from_take(kit, m, p, t)); },
                             {"at least 10 frames, got 5"});
}

// Finding 11: inputs that never end.
TEST(ReliabilityFile, DevicesAndFoldersAreNotRead) {
  expect_error<IoError>([] { read_file("/dev/zero"); }, {"/dev/zero", "not a regular file"});
  expect_error<IoError>([] { read_file("/tmp"); }, {"/tmp", "is a directory, not a file"});
  const std::string dir = test::temp_dir("big");
  write_file_atomic(dir + "/big.bin", std::string(3 << 20, 'x'));
  expect_error<IoError>([&] { read_file(dir + "/big.bin", 1 << 20); }, {"big.bin", "larger than 1 MB"});
}

// fuzz_gltf (CI smoke runs): .glb files whose triangle indices, or whose normals, do not match
// their primitive's vertices were accepted (out-of-range triangles; an Eigen size assert).
TEST(ReliabilityGltf, AttributesThatDoNotMatchTheVerticesAreRefused) {
  for (const char* name : {"index-past-vertices.glb", "normals-past-vertices.glb"}) {
    const std::string f = bad_file(std::string("gltf/") + name);
    try {
      parse_gltf(read_file(f), f);
      ADD_FAILURE() << name << " accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  }
}

// Keys far apart in time (KEYS.json, the studio timeline): sample() sized its matrix from the
// last key's time, so t = 1e15 s asked for 3·10¹⁶ rows and 1e300 overflowed the cast to an index.
TEST(ReliabilityKeys, TimelinesPastTheFrameCapAreRefused) {
  for (const char* name : {"time-1e15.json", "time-1e300.json"}) {
    const std::string f = bad_file(std::string("keys/") + name);
    std::vector<Key> keys;
    for (auto& r : read_keys_json(f)) keys.push_back(r.key);
    expect_error<InvalidInput>([&] { sample(keys, 30); }, {"frames", "at most 1000000"});
  }
  // Just under the cap is sampled: 1000000 frames at 30 fps end at t = 33333.3 s.
  std::vector<Key> keys(2);
  keys[0].weights = keys[1].weights = Eigen::VectorXd::Zero(1);
  keys[1].time = (kMaxFrames - 1) / 30.0;
  EXPECT_EQ(sample_times(keys, 30).size(), kMaxFrames);
}

// Image headers that declare more than the cap are refused before stb allocates what they say
// (a PNM header alone asked for 768 MB).
TEST(ReliabilityImage, HugeDeclaredSizeIsRefusedNamingTheFile) {
  const std::string f = bad_file("image/pnm-16000x16000-header-only.ppm");
  expect_error<InvalidInput>([&] { read_image(f); }, {f, "16000×16000", "past the limit"});
  // A PNG header (IHDR alone) of 16384², which stb itself would take (it stops at 2³⁰ bytes).
  auto be32 = [](uint32_t v) { return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; };
  std::string ihdr = "IHDR" + be32(16384) + be32(16384) + std::string("\x08\x02\x00\x00\x00", 5);
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + be32(13) + ihdr +
                          be32(crc32(0, reinterpret_cast<const Bytef*>(ihdr.data()), ihdr.size()));
  expect_error<InvalidInput>([&] { decode_image(png, "huge.png"); }, {"huge.png", "16384×16384"});
  // A real (small) image still decodes, and a FIFO is not read for ever.
  RgbImage im(5, 3, 7);
  const std::string dir = test::temp_dir("image");
  write_png(dir + "/small.png", im);
  const RgbImage back = read_image(dir + "/small.png");
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.rgb, im.rgb);
  ASSERT_EQ(mkfifo((dir + "/fifo.png").c_str(), 0600), 0);
  EXPECT_THROW(read_image(dir + "/fifo.png"), InvalidInput);
}

// fuzz_image: stb_image 2.27 (the system's) wrote past its Huffman arrays on a JPEG whose DHT
// table declares more than 256 codes (UBSan: index 257 out of bounds for stbi_uc[257]). Built
// without sanitizers, the write corrupts the heap silently. Such tables are refused first.
TEST(ReliabilityImage, JpegHuffmanTablePast256CodesIsRefused) {
  const std::string f = bad_file("image/jpeg-huffman-past-256-codes.jpg");  // the fuzzer's input
  expect_error<InvalidInput>([&] { read_image(f); }, {f, "Huffman table", "at most 256"});
  // The smallest such file: SOI, one DHT of 255 + 45 codes, EOI.
  std::string dht = std::string(1, '\0') + std::string(14, '\0') + "\x2d\xff" + std::string(300, '\x01');
  const size_t L = dht.size() + 2;
  const std::string jpg = std::string("\xff\xd8\xff\xc4", 4) + char(L >> 8) + char(L & 255) + dht + "\xff\xd9";
  expect_error<InvalidInput>([&] { decode_image(jpg, "dht.jpg"); }, {"dht.jpg", "300 codes"});
  // stb skips FF fill bytes before the SOI marker (the fuzzer's second find).
  expect_error<InvalidInput>([&] { decode_image(std::string(8, '\xff') + jpg.substr(1), "fill.jpg"); }, {"fill.jpg", "300 codes"});
  expect_error<InvalidInput>([] { read_image(bad_file("image/jpeg-huffman-after-ff-fill.jpg")); }, {"Huffman table"});
  // GIF, PSD, HDR and PIC are not formats mien reads: stb's decoders for them are not reached.
  expect_error<InvalidInput>([] { decode_image("GIF89a\x01\x00\x01\x00", "a.gif"); }, {"a.gif", "not a PNG, JPEG"});
}

// fuzz_image (Session 17's CI stop, run 140 k): stb 2.27 does not clear its JPEG decoder, so a
// scan decoding with a Huffman table no DHT defined reads the heap's leftovers, and stb's assert
// on the code aborts once earlier images left the wrong ones (the file alone reads "unknown
// marker"). Such scans are refused before stb; the tables a scan does not decode with, and
// segments' payloads (a thumbnail in APP1), are not held against the file.
TEST(ReliabilityImage, JpegScanWithAnUndefinedHuffmanTableIsRefused) {
  const std::string f = bad_file("image/jpeg-scan-with-undefined-huffman-table.jpg");  // the fuzzer's input
  expect_error<InvalidInput>([&] { read_image(f); }, {f, "Huffman table", "no table before it defines"});
  RgbImage im(16, 8);
  for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<std::uint8_t>(i * 7);
  const std::string jpg = encode_jpeg(im, 90);
  ASSERT_EQ(decode_image(jpg, "ok.jpg").width, 16);
  const size_t dht = jpg.find("\xff\xc4");
  ASSERT_NE(dht, std::string::npos);
  const size_t len = static_cast<unsigned char>(jpg[dht + 2]) << 8 | static_cast<unsigned char>(jpg[dht + 3]);
  const std::string no_tables = jpg.substr(0, dht) + jpg.substr(dht + 2 + len);
  expect_error<InvalidInput>([&] { decode_image(no_tables, "bare.jpg"); }, {"bare.jpg", "Huffman table DC 0"});
  // Only the DC tables defined: a sequential scan still lacks its AC table; a progressive first
  // DC scan (SOF2, Ss 0, Ah 0) decodes with its DC table alone, so the check lets stb judge it.
  const std::string dc_only_dht = [&] {
    std::string seg;
    for (size_t p = dht + 4; p < dht + 2 + len;) {
      size_t codes = 0;
      for (int k = 1; k <= 16; ++k) codes += static_cast<unsigned char>(jpg[p + k]);
      if (static_cast<unsigned char>(jpg[p]) >> 4 == 0) seg += jpg.substr(p, 17 + codes);
      p += 17 + codes;
    }
    return std::string("\xff\xc4", 2) + char((seg.size() + 2) >> 8) + char((seg.size() + 2) & 255) + seg;
  }();
  std::string dc_only = jpg.substr(0, dht) + dc_only_dht + jpg.substr(dht + 2 + len);
  expect_error<InvalidInput>([&] { decode_image(dc_only, "dc.jpg"); }, {"dc.jpg", "Huffman table AC 0"});
  const size_t sof = dc_only.find("\xff\xc0");
  ASSERT_NE(sof, std::string::npos);
  dc_only[sof + 1] = '\xc2';  // progressive; stb then finds the one scan both DC and AC ("can't merge")
  expect_error<InvalidInput>([&] { decode_image(dc_only, "prog.jpg"); }, {"prog.jpg", "not a readable image"});
  // An APP1 payload holding what looks like a scan with table 3 is a payload, skipped by length.
  const std::string fake_scan("\xff\xda\x00\x08\x01\x01\x33\x00\x3f\x00", 10);
  const std::string app = "thumb" + fake_scan;
  const std::string with_app = jpg.substr(0, 2) + "\xff\xe1" + char((app.size() + 2) >> 8) + char((app.size() + 2) & 255) +
                               app + jpg.substr(2);
  EXPECT_EQ(decode_image(with_app, "app.jpg").rgb, decode_image(jpg, "ok.jpg").rgb);
}

// Session 19: what each of the two JPEG Huffman checks refuses, pinned before any merge of them.
// jpeg_huffman_problem reads every FF C4 in the file, so a table of more than 256 codes is refused
// wherever it sits (in an APP1 payload, after the EOI, cut by the end of the file); a marker walk
// as stb's would not reach the first two. Tables that are wrong otherwise (an over-subscribed
// code, a class past 1, a scan naming table 4) are left to stb, which refuses them itself.
TEST(ReliabilityImage, JpegHuffmanChecksRefuseWhatTheyRefuseToday) {
  RgbImage im(16, 8);
  for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<std::uint8_t>(i * 7);
  const std::string jpg = encode_jpeg(im, 90);
  ASSERT_EQ(decode_image(jpg, "ok.jpg").width, 16);
  auto u8 = [](const std::string& b, size_t i) { return static_cast<unsigned>(static_cast<unsigned char>(b[i])); };
  auto segment = [](unsigned marker, const std::string& payload) {
    const size_t L = payload.size() + 2;
    return std::string(1, '\xff') + char(marker) + char(L >> 8) + char(L & 255) + payload;
  };
  auto theirs = [](const std::string& bytes, const std::string& name) {  // refused by stb, not by mien's checks
    try {
      decode_image(bytes, name);
      ADD_FAILURE() << name << " decoded";
    } catch (const InvalidInput& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find(name + ": not a readable image"), std::string::npos) << w;
      EXPECT_EQ(w.find("Huffman table"), std::string::npos) << w;
    }
  };
  // One table of 45 + 255 = 300 codes (class 0, id 0).
  const std::string t300 = std::string(1, '\0') + std::string(14, '\0') + "\x2d\xff" + std::string(300, '\x01');
  const std::string dht300 = segment(0xC4, t300);
  // In an APP1 payload (stb skips it by its length): refused all the same.
  const std::string in_app = jpg.substr(0, 2) + segment(0xE1, "thumb" + dht300) + jpg.substr(2);
  expect_error<InvalidInput>([&] { decode_image(in_app, "app.jpg"); }, {"app.jpg", "300 codes"});
  // After the EOI (stb stops there): refused.
  expect_error<InvalidInput>([&] { decode_image(jpg + dht300, "tail.jpg"); }, {"tail.jpg", "300 codes"});
  // Cut by the end of the file (its length says more than is left; stb reads zeros past the end).
  const std::string cut = jpg.substr(0, 2) + dht300.substr(0, 4 + 17 + 10);
  expect_error<InvalidInput>([&] { decode_image(cut, "cut.jpg"); }, {"cut.jpg", "300 codes"});
  // The count is read before the class: a class-2 table of 300 codes is refused for its count;
  // one of 12 codes is stb's to refuse ("bad DHT header").
  std::string t300c2 = t300;
  t300c2[0] = '\x25';
  expect_error<InvalidInput>([&] { decode_image(jpg.substr(0, 2) + segment(0xC4, t300c2) + jpg.substr(2), "c2.jpg"); },
                             {"c2.jpg", "300 codes"});
  const size_t dht = jpg.find("\xff\xc4");
  ASSERT_NE(dht, std::string::npos);
  size_t codes = 0;
  for (int k = 1; k <= 16; ++k) codes += u8(jpg, dht + 4 + k);
  ASSERT_GE(codes, 3u);
  std::string c2 = jpg;
  c2[dht + 4] = '\x20';
  theirs(c2, "c2small.jpg");
  // An over-subscribed code (3 codes of length 1), its count unchanged: neither check refuses it;
  // stb does ("bad code lengths").
  std::string over = jpg;
  for (int k = 1; k <= 16; ++k) over[dht + 4 + k] = '\0';
  over[dht + 5] = '\x03';
  over[dht + 6] = static_cast<char>(codes - 3);
  theirs(over, "over.jpg");
  // A scan naming DC and AC table 3, which no DHT defines: refused by the scan check.
  const size_t sos = jpg.find("\xff\xda");
  ASSERT_NE(sos, std::string::npos);
  std::string t3 = jpg;
  t3[sos + 6] = '\x33';
  expect_error<InvalidInput>([&] { decode_image(t3, "t3.jpg"); }, {"t3.jpg", "Huffman table DC 3", "no table before it defines"});
  t3[sos + 6] = '\x30';  // DC 3, AC 0 (defined)
  expect_error<InvalidInput>([&] { decode_image(t3, "dc3.jpg"); }, {"dc3.jpg", "Huffman table DC 3"});
  t3[sos + 6] = '\x03';  // DC 0 (defined), AC 3
  expect_error<InvalidInput>([&] { decode_image(t3, "ac3.jpg"); }, {"ac3.jpg", "Huffman table AC 3"});
  // Table 4 is past what a scan may name: the check leaves it to stb ("bad DC huff").
  t3[sos + 6] = '\x44';
  theirs(t3, "t4.jpg");
}

// fuzz_image, third run: a 19-byte PNM header ("P6 15999 1600 863") made stb allocate and
// convert 150 MB (51 s under ASan); a zero-length IDAT chunk first made stb call memcpy(NULL, …, 0)
// (UBSan). A raw PNM must hold its pixels; empty IDAT chunks are dropped before stb reads the PNG.
TEST(ReliabilityImage, PnmHeaderAloneAndEmptyIdatChunks) {
  const std::string pnm = bad_file("image/pnm-header-only-15999x1600.ppm");
  expect_error<InvalidInput>([&] { read_image(pnm); }, {pnm, "16-bit PNM"});  // maximum value 863
  expect_error<InvalidInput>([] { decode_image("P6\n15999 1600\n255\n", "raw.ppm"); }, {"raw.ppm", "15999×1600", "needs"});
  // A 16-bit grey PNM: stb read past its buffer converting it (ASan heap overflow, sixth run).
  expect_error<InvalidInput>([] { read_image(bad_file("image/pnm-16-bit-grey.pgm")); }, {"16-bit PNM"});
  // A header number that overflowed stb's int (UBSan, fuzz_image's fourth run).
  expect_error<InvalidInput>([] { read_image(bad_file("image/pnm-width-overflows-int.ppm")); }, {"PNM width past 65535"});
  expect_error<InvalidInput>([] { decode_image("P5 # c\n12 99999999999\n255\n", "h.pgm"); }, {"h.pgm", "PNM height"});
  try {
    read_image(bad_file("image/png-empty-idat-first.png"));  // the fuzzer's PNG: an error or an image, no UB
  } catch (const InvalidInput&) {
  }
  // RLE TGA headers declaring far more pixels than their packets can cover (fifth run).
  for (const char* f : {"image/tga-rle-64x16688-173-bytes.tga", "image/tga-rle-4108x5143-1-kb.tga"})
    expect_error<InvalidInput>([&] { read_image(bad_file(f)); }, {"TGA of", "needs at least"});
  // A 619-byte PNG whose IDAT declares 2 GB: stb grew its buffer to that (seventh run).
  const std::string big = bad_file("image/png-idat-past-the-end.png");
  expect_error<InvalidInput>([&] { read_image(big); }, {big, "IDAT chunk of", "past the end"});
  // A real PNG with an empty IDAT chunk put before its data decodes to the same pixels.
  RgbImage im(7, 4);
  for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<std::uint8_t>(i * 37);
  const std::string dir = test::temp_dir("idat");
  write_png(dir + "/a.png", im);
  std::string png = read_file(dir + "/a.png");
  const size_t idat = png.find("IDAT") - 4;
  png.insert(idat, std::string("\0\0\0\0IDAT\xae\x42\x60\x82", 12));
  const RgbImage back = decode_image(png, "empty-idat.png");
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.rgb, im.rgb);
}
