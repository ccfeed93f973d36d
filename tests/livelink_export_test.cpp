// Live Link Face CSV out at a frame rate: the real takes' header and timecode form, and an
// exact read back through mien's own reader.
#include <random>

#include "default_data.h"
#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"

namespace mien {
namespace {

TEST(LiveLinkExportTest, TimecodesAsTakesWriteThem) {
  EXPECT_EQ(livelink_timecode(0), "00:00:00:00.000");
  EXPECT_EQ(livelink_timecode(1.0 / 24), "00:00:00:02.500");
  EXPECT_EQ(livelink_timecode(1.0 / 30), "00:00:00:02.000");
  EXPECT_EQ(livelink_timecode(3661.5), "01:01:01:30.000");
  EXPECT_EQ(livelink_timecode(59.99999999), "00:01:00:00.000");  // rounds as one number
  EXPECT_NEAR(livelink_seconds("12:27:47:47.169"), 12 * 3600 + 27 * 60 + 47 + 47.169 / 60, 1e-9);
  EXPECT_NEAR(livelink_seconds("00:00:01:30"), 1.5, 1e-12);
  for (const char* bad : {"12:27", "aa:bb:cc:dd", "00:00:00:00.1", "00:61:00:00.000", "00:00:00:00.000x"})
    EXPECT_THROW(livelink_seconds(bad), InvalidInput) << bad;
  for (double t = 0; t < 100; t += 0.0137) EXPECT_NEAR(livelink_seconds(livelink_timecode(t)), t, 0.5 / 60000 + 1e-9);
}

TEST(LiveLinkExportTest, ReadsBackExactlyAtEveryRate) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixXd W(40, 52);
  for (Eigen::Index i = 0; i < W.size(); ++i) W(i) = u(rng);
  W(0, 0) = 1e-20;  // tiny values stay exact (no scientific notation either)
  W(0, 1) = 1.0 / 3;
  W(0, 2) = 1;
  W(0, 3) = 0;
  const std::string dir = test::temp_dir("livelink_out");
  for (double fps : {24.0, 30.0, 60.0}) {
    const std::string path = dir + "/take.csv";
    write_livelink(path, W, fps);
    const std::string text = read_file(path);
    EXPECT_EQ(text.find('e', text.find('\n')), std::string::npos);  // no exponent in any row
    const Take t = parse_livelink(text, path);
    EXPECT_EQ(t.weights, W) << fps;  // bit for bit
    EXPECT_EQ(t.clamped, 0);
    EXPECT_EQ(t.dropouts, 0);
    EXPECT_EQ(t.missing_columns, 0);
    ASSERT_EQ(t.timecodes.size(), 40u);
    for (int r = 0; r < 40; ++r) EXPECT_NEAR(livelink_seconds(t.timecodes[r]), r / fps, 0.5 / 60000 + 1e-12);
  }
}

TEST(LiveLinkExportTest, SameHeaderAsARealTakeAndRoundTrip) {
  MIEN_REQUIRE_DATA();
  const std::string take = test::take_path("S07-001");
  const std::string real = read_file(take);
  const Take t = read_livelink(take);
  const std::string dir = test::temp_dir("livelink_real");
  write_livelink(dir + "/out.csv", t.weights, 30);
  const std::string mine = read_file(dir + "/out.csv");
  EXPECT_EQ(mine.substr(0, mine.find('\n')), real.substr(0, real.find('\n')));
  // Every row has as many fields as the header, and BlendShapeCount 61, as a real row.
  const std::string row = mine.substr(mine.find('\n') + 1, mine.find('\n', mine.find('\n') + 1) - mine.find('\n') - 1);
  EXPECT_EQ(std::count(row.begin(), row.end(), ','), 62);
  EXPECT_EQ(row.substr(row.find(',') + 1, 3), "61,");
  EXPECT_EQ(read_livelink(dir + "/out.csv").weights, t.weights);
}

TEST(LiveLinkExportTest, BadInputWritesNothing) {
  const std::string dir = test::temp_dir("livelink_bad");
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(2, 52);
  EXPECT_THROW(write_livelink(dir + "/a.csv", W, 0), InvalidInput);
  EXPECT_THROW(write_livelink(dir + "/a.csv", Eigen::MatrixXd::Zero(2, 51), 30), InvalidInput);
  W(1, 3) = std::nan("");
  EXPECT_THROW(write_livelink(dir + "/a.csv", W, 30), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir + "/a.csv"));
}

}  // namespace
}  // namespace mien
