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
