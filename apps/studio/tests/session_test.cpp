// Session and script files (issue 12, finding 6 and the studio's autosave): every bad file is
// one InvalidInput naming it, never a crash, a hang or a silently ignored field. The
// reproducers are in tests/data/bad/session and tests/data/bad/script (2 points, 3 identities).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/json_error.h"
#include "script.h"
#include "session.h"
#include "studio_fixture.h"

using namespace mien;
using namespace mien::studio;

namespace {
std::string bad(const std::string& f) { return std::string(MIEN_SOURCE_DIR) + "/tests/data/bad/" + f; }

// Opens a session file the way open_session does, for a 2-point database and a 3-identity kit.
Document open_bad(const std::string& f, Camera* cam = nullptr) {
  return parse_session(read_session_json(bad("session/" + f)), 2, 3, bad("session/" + f), cam);
}

void expect_invalid(const std::string& f, const std::string& why) {
  try {
    Camera cam;
    open_bad(f, &cam);
    ADD_FAILURE() << f << " was accepted";
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(f), std::string::npos) << msg;
    EXPECT_NE(msg.find(why), std::string::npos) << msg;
  }
}
}  // namespace

TEST(SessionFile, TheReferenceSessionOpens) {
  Camera cam;
  const Document d = open_bad("ok.json", &cam);
  EXPECT_EQ(d.portrait.size(), 4);
  EXPECT_EQ(cam.distance, 60.f);
}

TEST(SessionFile, TooManyFacesIsRefusedAtOnce) {
  const auto t0 = std::chrono::steady_clock::now();
  expect_invalid("300_faces.json", "300 faces, a session holds at most 16");
  // Refused before any face is built (it took 148 s and 3.5 GB): a generous bound, not a benchmark.
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
}

TEST(SessionFile, OutOfRangeNumbersAreRefusedBeforeNarrowing) {
  expect_invalid("camera_1e300.json", "camera.distance");
  expect_invalid("number_1e400.json", "not JSON");
}

// A file that is not JSON at all (a note opened by mistake) says where, in words: not the
// parser's "[json.exception.parse_error.101] parse error at line 1, column 1: …".
TEST(SessionFile, NotJsonSaysWhereWithoutTheParsersJargon) {
  const std::string path = (std::filesystem::temp_directory_path() / "mien_studio_notes.txt").string();
  write_file_atomic(path, "hello\n");
  try {
    read_session_json(path);
    ADD_FAILURE() << "a note was read as JSON";
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(path + ": not JSON (line 1, column ", 0), 0u) << msg;
    EXPECT_NE(msg.find("syntax error"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("json.exception"), std::string::npos) << msg;
  }
  EXPECT_EQ(json_error_text("[json.exception.out_of_range.406] number overflow parsing '1e400'"),
            "number overflow parsing '1e400'");
  EXPECT_EQ(json_error_text("something else"), "something else");
}

TEST(SessionFile, WrongTypesAreInvalidInputNamingTheFile) {
  expect_invalid("format_number.json", "not a mien-studio session");
  expect_invalid("version_string.json", "version");
  expect_invalid("deformer_number.json", "not a valid session");
  expect_invalid("identity_strings.json", "identity is not a number");
  expect_invalid("name_number.json", "without a \"name\"");
}

TEST(SessionFile, ATwoElementTargetIsAnError) { expect_invalid("target_2.json", "camera.target must be an array of 3"); }

TEST(SessionFile, SavedSessionsKeepABackup) {
  const std::string dir = std::filesystem::temp_directory_path() / ("mien_session_bak_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  write_file_atomic(dir + "/s.json", std::string("one"), {.keep_backup = true});
  write_file_atomic(dir + "/s.json", std::string("two"), {.keep_backup = true});
  EXPECT_EQ(read_file(dir + "/s.json.bak"), "one");
  std::filesystem::remove_all(dir);
}

// Two studio instances used to autosave to the same file; each now holds its own.
TEST(SessionFile, EachInstanceClaimsItsOwnAutosave) {
  const std::string dir = std::filesystem::temp_directory_path() / ("mien_autosave_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string a = claim_autosave_path(dir + "/autosave.json");
  const std::string b = claim_autosave_path(dir + "/autosave.json");
  EXPECT_EQ(a, dir + "/autosave.json");
  EXPECT_EQ(b, dir + "/autosave-2.json");
  std::filesystem::remove_all(dir);
}

// A held region's weights are the face a solve gave when it was pinned: the kit's weights, in the
// solver's [0, 1] as a timeline key's. 1e3 was accepted (and held the face at a weight no solve
// reaches); a negative, a weight past 1 or a non-number is refused naming the file and the field.
TEST(SessionFile, HeldWeightsOutsideTheKitsBoundsAreRefused) {
  const std::string dir = std::filesystem::temp_directory_path() / ("mien_session_held_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  nlohmann::json j = read_session_json(bad("session/ok.json"));
  j["held"] = nlohmann::json::array({{{"region", "r"}, {"at", {0.5, 1.0}}, {"weights", {0.0, 0.3, 1.0}}}});
  const std::string path = dir + "/held.json";
  write_file_atomic(path, j.dump());
  const Document d = parse_session(read_session_json(path), 2, 3, path);
  ASSERT_EQ(d.held.size(), 1u) << "0 and 1, the bounds, are weights a solve gives";
  EXPECT_EQ(d.held[0].weights(2), 1.0);
  for (const nlohmann::json& w : {nlohmann::json(-0.01), nlohmann::json(1.5), nlohmann::json(1e3), nlohmann::json(1e300),
                                  nlohmann::json("0.5"), nlohmann::json(nullptr)}) {
    nlohmann::json k = j;
    k["held"][0]["weights"][1] = w;
    write_file_atomic(path, k.dump());
    try {
      parse_session(read_session_json(path), 2, 3, path);
      ADD_FAILURE() << "held weight " << w.dump() << " accepted";
    } catch (const InvalidInput& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(path + ": held[0].weights[1]", 0), 0u) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  }
  std::filesystem::remove_all(dir);
}

// In the studio: a session whose held face is out of bounds opens nothing, says which file and
// field, and is never written over (Ctrl+S still saves to the session the studio had).
using mien::studio::testing::StudioTest;

TEST_F(StudioTest, ABadHeldWeightLeavesTheSessionFileAndTheState) {
  const int up = s.db->portrait_layout.in_region("upper_lip").at(0);
  s.selection = {up};
  ui.frame(s);
  ui.click(s, s.widgets.at("portrait/pin"));
  ASSERT_FALSE(s.doc.held.empty()) << "Pin region holds the upper lip";
  const std::string dir = std::filesystem::temp_directory_path() / ("mien_session_held_ui_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/pinned.json";
  save_session(s, path);
  nlohmann::json j = read_session_json(path);
  j["held"][0]["weights"][0] = 5.0;
  write_file_atomic(path, j.dump(1));
  const std::string bytes = read_file(path);
  const std::string before = s.session_path;
  const Document doc = s.doc;
  s.error.clear();
  guarded(s, [&] { open_session_at_start(s, path); });
  EXPECT_NE(s.error.find(path + ": held[0].weights[0] = 5 is out of range [0, 1]"), std::string::npos) << s.error;
  EXPECT_EQ(s.session_path, before) << "a refused session is not the one Ctrl+S saves to";
  EXPECT_TRUE(s.doc == doc) << "a refused session changes nothing";
  save_session(s, s.session_path);
  EXPECT_EQ(read_file(path), bytes) << "the refused file is as it was";
  std::filesystem::remove_all(dir);
}

TEST(ScriptFile, OutOfRangeNumbersAreErrors) {
  for (const char* f : {"number_1e400.json", "button_wrap.json", "wait_forever.json"}) {
    try {
      parse_script(read_file(bad(std::string("script/") + f)), f);
      ADD_FAILURE() << f << " was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  }
}
