#pragma once
#include <unistd.h>
#include <stdexcept>
// What the studio's null-context tests share: the default data (kit + a cached database), a
// null Dear ImGui context that runs the real panels, and a fixture holding a fresh state.
#include <gtest/gtest.h>
#include <imgui.h>

#include <filesystem>

#include "app_state.h"
#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"
#include "panels.h"
#include "session.h"

namespace mien::studio::testing {

namespace fs = std::filesystem;

inline const std::string kData = MIEN_DATA_DIR;

// The kit and a database of the default takes, built once per process and cached on disk.
struct Fixture {
  FaceKit kit;
  Database db;
  static Fixture& get() {
    static Fixture f = make();
    return f;
  }
  static Fixture make() {
    FaceKit kit = FaceKit::load(kData + "/ICT-FaceKit/FaceXModel");
    const std::string cache = MIEN_STUDIO_TEST_DB;
    Database db;
    bool ok = false;
    // A cache older than this test binary may hold what older code built (a propagation model
    // without today's fields): rebuild it, as e2e.sh does, so the tests see the current engine.
    std::error_code ec;
    const bool fresh = fs::exists(cache) && fs::last_write_time(cache, ec) >= fs::last_write_time("/proc/self/exe", ec);
    if (fresh) {
      try {
        db = load_database(cache);
        ok = db.weight_names == kit.expression_names();
      } catch (const std::exception&) {
      }
    }
    if (!ok) {
      const Layout m = read_layout(default_layout_dir() + "/markers.csv");
      const Layout p = read_layout(default_layout_dir() + "/portrait.csv");
      MotionFrames frames;
      std::vector<std::string> takes;
      for (const auto& e : fs::directory_iterator(kData + "/LiveLinkFace-takes"))
        if (e.path().string().ends_with(".csv") || e.path().string().ends_with(".csv.gz")) takes.push_back(e.path());
      std::sort(takes.begin(), takes.end());
      for (const auto& t : takes) frames.append(frames_from_take(kit, m, p, read_livelink(t)));
      db = build_database(kit, m, p, frames);
      save_database(cache, db);
    }
    return Fixture{std::move(kit), std::move(db)};
  }
};

inline int point_named(const Database& db, const std::string& name) {
  if (const auto i = db.portrait_layout.index_of(name)) return *i;
  throw std::invalid_argument("studio test: the portrait layout has no point '" + name + "'");
}

// A null ImGui context: a font atlas built on the CPU, a fixed display, no renderer.
class NullUi {
 public:
  NullUi() {
    ctx_ = ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(1280, 800);
    io.IniFilename = nullptr;
    io.DeltaTime = 1.0f / 60;
    io.BackendFlags |= ImGuiBackendFlags_RendererHasVtxOffset;  // as the OpenGL3 backend
    io.KeyMap[ImGuiKey_Enter] = 257, io.KeyMap[ImGuiKey_KeyPadEnter] = 335;  // GLFW's codes, as its backend maps them
    io.KeyMap[ImGuiKey_Escape] = 256, io.KeyMap[ImGuiKey_Backspace] = 259, io.KeyMap[ImGuiKey_Tab] = 258;
    unsigned char* px;
    int w, h;
    load_studio_font();  // the app's font: the panels' widths as the user sees them
    io.Fonts->GetTexDataAsRGBA32(&px, &w, &h);
    apply_studio_style();
  }
  ~NullUi() { ImGui::DestroyContext(ctx_); }
  void frame(AppState& s) {
    ImGui::NewFrame();
    s.widgets.clear();
    draw_studio(s);
    ImGui::Render();
  }
  void mouse(AppState& s, double x, double y, bool down) {
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(static_cast<float>(x), static_cast<float>(y));
    io.MouseDown[0] = down;
    frame(s);
  }
  void button(AppState& s, double x, double y, int b, bool down) {
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(static_cast<float>(x), static_cast<float>(y));
    io.MouseDown[b] = down;
    frame(s);
  }
  void click(AppState& s, Rect r, int b = 0) {  // a copy: s.widgets is refilled every frame
    button(s, r.x + r.w / 2, r.y + r.h / 2, b, false);
    button(s, r.x + r.w / 2, r.y + r.h / 2, b, true);
    button(s, r.x + r.w / 2, r.y + r.h / 2, b, false);
  }
  // A drag of a portrait point by (dx, dy) pixels in `steps` moves.
  void drag_point(AppState& s, int point, double dx, double dy, int steps = 6) {
    const Eigen::Vector2d p = point_on_screen(s, point);
    mouse(s, p.x(), p.y(), false);
    mouse(s, p.x(), p.y(), true);
    for (int k = 1; k <= steps; ++k) mouse(s, p.x() + dx * k / steps, p.y() + dy * k / steps, true);
    mouse(s, p.x() + dx, p.y() + dy, false);
  }
  void key(AppState& s, int k, bool ctrl = false, bool shift = false) {
    ImGuiIO& io = ImGui::GetIO();
    io.KeyCtrl = ctrl, io.KeyShift = shift;
    io.KeysDown[k] = true;
    frame(s);
    io.KeysDown[k] = false;
    io.KeyCtrl = io.KeyShift = false;
    frame(s);
  }

 private:
  ImGuiContext* ctx_;
};

class StudioTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kData + "/ICT-FaceKit/FaceXModel")) GTEST_SKIP() << "no default data in " << kData;
    Fixture& f = Fixture::get();
    init_state(s, f.db, f.kit);
    // One file per test process: ctest runs the tests in parallel, each in its own process.
    s.session_path =
        (fs::temp_directory_path() / ("mien_studio_test_session_" + std::to_string(::getpid()) + ".json")).string();
    for (int i = 0; i < 3; ++i) ui.frame(s);  // let the table settle its column widths
  }
  AppState s;
  NullUi ui;
};


// Saves the session, starts the studio afresh and reopens it: what a user who quits and comes back
// gets. Returns the document as it was saved.
inline Document save_and_reopen(AppState& s) {
  save_session(s, s.session_path);
  const Document saved = s.doc;
  init_state(s, *s.db, *s.kit);
  open_session(s, s.session_path);
  return saved;
}

// Writes `session` to `file` in the temp folder and expects open_session to refuse it, naming the
// file and `what` (the offending field).
inline void expect_session_refused(AppState& s, const nlohmann::json& session, const std::string& file,
                                   const std::string& what) {
  const std::string path = (fs::temp_directory_path() / file).string();
  write_file_atomic(path, session.dump());
  try {
    open_session(s, path);
    ADD_FAILURE() << path << " was opened: " << what << " must be refused";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

}  // namespace mien::studio::testing
