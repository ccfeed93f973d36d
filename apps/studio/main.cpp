// mien-studio: pose 3D faces by editing a 2D line portrait (Dear ImGui + GLFW + OpenGL 3.3).
#include <epoxy/gl.h>
// GLFW after epoxy (epoxy provides the GL declarations).
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <csignal>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <sys/resource.h>
#include <nlohmann/json.hpp>

#include "app_state.h"
#include "character_panel.h"
#include "compositor.h"
#include "present_x11.h"
#include "image_compare.h"
#include "key_hold.h"
#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/io/file.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"
#include "panels.h"
#include "renderer.h"
#include "sanitizer_gl.h"
#include "script.h"
#include "session.h"

namespace fs = std::filesystem;
using namespace mien;
using namespace mien::studio;

namespace {

using Clock = std::chrono::steady_clock;
double ms_between(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

// CPU time of the whole process (every thread, llvmpipe's included), ms.
double cpu_ms() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return 1e3 * (u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-3 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

// The default database: load it, or build it from the default takes on first run.
// An unreadable or older file at the default path (written by an older mien) is rebuilt; a file the
// user named with --db is never overwritten unless --rebuild-db says so.
Database open_database(const std::string& path, const std::string& data, const FaceKit& kit, bool rebuild,
                       bool is_default) {
  if (fs::exists(path) && !rebuild) {
    std::cerr << "mien-studio: database " << path << "\n";
    try {
      Database db = load_database(path);
      if (db.propagation.format >= kPropagationFormat) return db;
      const std::string older = older_propagation_format(path, db.propagation.format);
      if (!is_default) {  // the user's own file: used as it is, and said so
        std::cerr << "mien-studio: " << older << "; rebuild it with --rebuild-db\n";
        return db;
      }
      std::cerr << "mien-studio: " << older << "; rebuilding it\n";
    } catch (const InvalidInput& e) {
      if (!is_default) throw InvalidInput(std::string(e.what()) + " (rebuild it with --rebuild-db)");
      std::cerr << "mien-studio: " << e.what() << "; rebuilding it\n";
    }
  }
  std::cerr << "mien-studio: building the default database " << path << " (first run, a few seconds) ...\n";
  const std::vector<std::string> takes = list_takes(data + "/LiveLinkFace-takes");
  const Layout m = read_layout(default_layout_dir() + "/markers.csv");
  const Layout p = read_layout(default_layout_dir() + "/portrait.csv");
  MotionFrames frames;
  for (const auto& t : takes) {
    const Take take = read_livelink(t);
    if (const std::string w = livelink_column_warning(take, t); !w.empty()) std::cerr << "mien-studio: " << w << "\n";
    frames.append(frames_from_take(kit, m, p, take));
  }
  Database db = build_database(kit, m, p, frames);
  fs::create_directories(fs::path(path).parent_path());
  save_database(path, db);
  std::cerr << "mien-studio: wrote " << path << " (" << db.size() << " frames)\n";
  return db;
}

struct App {
  AppState state;
  GLFWwindow* window = nullptr;
  bool refresh = false;  ///< the window system lost the window's pixels: show them all again
};

App* g_app = nullptr;
KeyHold g_key_hold;  // quick key taps: see key_hold.h

// Every key event goes through here to the ImGui backend; a release in the same frame as its
// press is held back until a frame has seen the key down.
void on_key(GLFWwindow* w, int key, int scancode, int action, int mods) {
  if (action == GLFW_PRESS) g_key_hold.event(key, true, mods);
  if (action == GLFW_RELEASE && !g_key_hold.event(key, false, mods)) return;
  ImGui_ImplGlfw_KeyCallback(w, key, scancode, action, mods);
}
volatile std::sig_atomic_t g_stop = 0;  // SIGINT / SIGTERM: leave the loop, autosave, exit
extern "C" void on_signal(int) { g_stop = 1; }

void on_drop(GLFWwindow*, int count, const char** paths) {
  if (!g_app || count < 1) return;
  AppState& s = g_app->state;
  guarded(s, [&] { open_dropped(s, paths[0]); });
}

// Replays a script's events through the GLFW backend's callbacks, one event per frame.
// Dear ImGui 1.86's GLFW backend polls the cursor position and the held buttons from GLFW each
// frame (glfwGetCursorPos / glfwGetMouseButton) rather than taking them from callbacks, so the
// player supplies those two values right after ImGui_ImplGlfw_NewFrame(); presses, releases,
// wheel, keys and characters go through the backend's own callbacks.
class ScriptPlayer {
 public:
  ScriptPlayer(std::vector<ScriptEvent> ev, std::string shots) : events_(std::move(ev)), shot_dir_(std::move(shots)) {}

  bool done() const { return next_ >= events_.size() && wait_ == 0 && releases_.empty() && !jobs_until_ && !until_; }
  const std::string& pending_screenshot() const { return shot_; }
  void clear_screenshot() { shot_.clear(); }
  /// A state file the script asked for at the end of this frame (empty: none).
  const std::string& pending_state() const { return state_; }
  void clear_state() { state_.clear(); }
  bool moved_this_frame() const { return moved_; }

  // Before the frame: apply events until one that needs a frame of its own.
  void before_frame(GLFWwindow* w, const AppState& s) {
    moved_ = false;
    for (auto [key, mods] : releases_) {
      ImGui_ImplGlfw_KeyCallback(w, key, 0, GLFW_RELEASE, mods);
      release_mods(w, mods);
    }
    releases_.clear();
    if (wait_ > 0) {
      --wait_;
      return;
    }
    if (jobs_until_ && *jobs_until_ > std::chrono::steady_clock::now() && (character_jobs_running(s) || photo_job_running(s))) return;
    jobs_until_.reset();
    if (until_ && *until_ > std::chrono::steady_clock::now()) return;
    until_.reset();
    while (next_ < events_.size()) {
      const ScriptEvent& e = events_[next_++];
      switch (e.type) {
        case ScriptEvent::MouseMove:
          resolve_target(e.target, s, x_, y_, x_, y_);
          moved_ = true;
          return;
        case ScriptEvent::MouseDown:
          ImGui_ImplGlfw_MouseButtonCallback(w, e.button, GLFW_PRESS, mods_held());
          held_[e.button] = true;
          return;
        case ScriptEvent::MouseUp:
          ImGui_ImplGlfw_MouseButtonCallback(w, e.button, GLFW_RELEASE, mods_held());
          held_[e.button] = false;
          return;
        case ScriptEvent::MouseDownAt:
          resolve_target(e.target, s, x_, y_, x_, y_);
          moved_ = true;
          ImGui_ImplGlfw_MouseButtonCallback(w, 0, GLFW_PRESS, mods_held());
          held_[0] = true;
          return;
        case ScriptEvent::KeyTap:  // all within one frame, through the app's own key path
          for (int m : {GLFW_MOD_CONTROL, GLFW_MOD_SHIFT, GLFW_MOD_ALT})
            if (e.mods & m) on_key(w, mod_key(m), 0, GLFW_PRESS, e.mods);
          on_key(w, e.key, 0, GLFW_PRESS, e.mods);
          on_key(w, e.key, 0, GLFW_RELEASE, e.mods);
          for (int m : {GLFW_MOD_CONTROL, GLFW_MOD_SHIFT, GLFW_MOD_ALT})
            if (e.mods & m) on_key(w, mod_key(m), 0, GLFW_RELEASE, 0);
          return;
        case ScriptEvent::Key:
          press_mods(w, e.mods);
          ImGui_ImplGlfw_KeyCallback(w, e.key, 0, GLFW_PRESS, e.mods);
          releases_.push_back({e.key, e.mods});
          return;
        case ScriptEvent::KeyDown:
          ImGui_ImplGlfw_KeyCallback(w, e.key, 0, GLFW_PRESS, 0);
          return;
        case ScriptEvent::KeyUp:
          ImGui_ImplGlfw_KeyCallback(w, e.key, 0, GLFW_RELEASE, 0);
          return;
        case ScriptEvent::Wheel:
          ImGui_ImplGlfw_ScrollCallback(w, 0, e.amount);
          return;
        case ScriptEvent::Text:
          for (unsigned char c : e.text) ImGui_ImplGlfw_CharCallback(w, c);
          return;
        case ScriptEvent::Drop: {
          const char* p = e.text.c_str();
          on_drop(w, 1, &p);
          return;
        }
        case ScriptEvent::WaitJobs:  // frames keep coming (the jobs' progress shows) until they are done
          jobs_until_ = std::chrono::steady_clock::now() + std::chrono::seconds(e.frames);
          return;
        case ScriptEvent::WaitSeconds:
          until_ = std::chrono::steady_clock::now() + std::chrono::seconds(e.frames);
          return;
        case ScriptEvent::WaitFrames:
          if (e.frames == 0) continue;
          wait_ = e.frames - 1;
          return;
        case ScriptEvent::Screenshot:
          shot_ = shot_dir_.empty() ? e.text : shot_dir_ + "/" + e.text;
          return;
        case ScriptEvent::SaveState:
          state_ = shot_dir_.empty() ? e.text : shot_dir_ + "/" + e.text;
          return;
      }
    }
  }

  // After ImGui_ImplGlfw_NewFrame: the polled values (cursor position, held buttons).
  void after_backend_frame() {
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(static_cast<float>(x_), static_cast<float>(y_));
    for (int b = 0; b < 3; ++b) io.MouseDown[b] = io.MouseDown[b] || held_[b];
  }

 private:
  int mods_held() const {
    const ImGuiIO& io = ImGui::GetIO();
    return (io.KeyShift ? GLFW_MOD_SHIFT : 0) | (io.KeyCtrl ? GLFW_MOD_CONTROL : 0) | (io.KeyAlt ? GLFW_MOD_ALT : 0);
  }
  static int mod_key(int mod) {
    return mod == GLFW_MOD_CONTROL ? GLFW_KEY_LEFT_CONTROL : mod == GLFW_MOD_SHIFT ? GLFW_KEY_LEFT_SHIFT : GLFW_KEY_LEFT_ALT;
  }
  static void press_mods(GLFWwindow* w, int mods) {
    if (mods & GLFW_MOD_CONTROL) ImGui_ImplGlfw_KeyCallback(w, GLFW_KEY_LEFT_CONTROL, 0, GLFW_PRESS, mods);
    if (mods & GLFW_MOD_SHIFT) ImGui_ImplGlfw_KeyCallback(w, GLFW_KEY_LEFT_SHIFT, 0, GLFW_PRESS, mods);
    if (mods & GLFW_MOD_ALT) ImGui_ImplGlfw_KeyCallback(w, GLFW_KEY_LEFT_ALT, 0, GLFW_PRESS, mods);
  }
  static void release_mods(GLFWwindow* w, int mods) {
    if (mods & GLFW_MOD_CONTROL) ImGui_ImplGlfw_KeyCallback(w, GLFW_KEY_LEFT_CONTROL, 0, GLFW_RELEASE, 0);
    if (mods & GLFW_MOD_SHIFT) ImGui_ImplGlfw_KeyCallback(w, GLFW_KEY_LEFT_SHIFT, 0, GLFW_RELEASE, 0);
    if (mods & GLFW_MOD_ALT) ImGui_ImplGlfw_KeyCallback(w, GLFW_KEY_LEFT_ALT, 0, GLFW_RELEASE, 0);
  }

  std::vector<ScriptEvent> events_;
  std::string shot_dir_, shot_, state_;
  size_t next_ = 0;
  int wait_ = 0;
  double x_ = -1, y_ = -1;
  bool held_[3] = {false, false, false};
  bool moved_ = false;
  std::optional<std::chrono::steady_clock::time_point> jobs_until_;  ///< wait_jobs' deadline
  std::optional<std::chrono::steady_clock::time_point> until_;       ///< wait_seconds' end
  std::vector<std::pair<int, int>> releases_;
};

void screenshot(const std::string& path, const Compositor& window) {
  const int w = window.width(), h = window.height();
  const std::vector<unsigned char> px = window.read_pixels();
  std::vector<unsigned char> flipped(px.size());
  for (int r = 0; r < h; ++r)
    std::copy_n(px.begin() + static_cast<size_t>(h - 1 - r) * w * 4, w * 4, flipped.begin() + static_cast<size_t>(r) * w * 4);
  for (size_t i = 3; i < flipped.size(); i += 4) flipped[i] = 255;
  if (const auto parent = fs::path(path).parent_path(); !parent.empty()) fs::create_directories(parent);
  write_png(path, w, h, flipped);
}

int run_compare(const std::vector<std::string>& files, const std::vector<int>& region, int threshold, double min_changed,
                double max_changed) {
  if (files.size() != 2) throw InvalidInput("--compare takes two PNG files");
  if (!region.empty() && region.size() != 4) throw InvalidInput("--region takes x,y,w,h");
  const ImageDiff d = region.empty() ? compare_png(files[0], files[1], 0, 0, 0, 0, threshold)
                                     : compare_png(files[0], files[1], region[0], region[1], region[2], region[3], threshold);
  std::printf("{\"pixels\": %ld, \"changed\": %ld, \"changed_fraction\": %.6f, \"mean_abs\": %.4f, \"max_abs\": %d}\n",
              d.pixels, d.changed, d.changed_fraction(), d.mean_abs, d.max_abs);
  if (min_changed >= 0 && d.changed_fraction() < min_changed) return 1;
  if (max_changed >= 0 && d.changed_fraction() > max_changed) return 1;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"mien-studio: pose 3D faces by editing a 2D line portrait.\n"
               "Drag the portrait's control points (or pick library components); the faces on the right follow.\n"
               "Without a display, run it under a virtual X server: xvfb-run -a -s \"-screen 0 1280x800x24\" mien-studio"};
  std::string data = default_data_dir();
  const std::string user_dir = user_data_dir();  // XDG: a moved or installed build can still save
  const std::string default_db = user_dir + "/mien.db";
  std::string db_path = default_db;
  std::string script_path, shot_dir, state_out, session, autosave = user_dir + "/autosave.json";
  std::vector<std::string> compare;
  std::vector<int> region;
  int threshold = 8, faces = 1, width = 1280, height = 800, msaa = -1;
  float interactive_scale = -1, interactive_lod = -1, interactive_strokes = -1;
  double min_changed = -1, max_changed = -1;
  bool report_timing = false, rebuild = false, no_autosave = false, full_redraw = false, no_cull = false;
  bool realtime_playback = false, no_pacing = false;
  cli.add_option("--db", db_path, "database file (built from the default takes on first run)")->capture_default_str();
  cli.add_option("--data", data, "data folder (face kit, takes)")->capture_default_str();
  cli.add_flag("--rebuild-db", rebuild, "rebuild the database from the takes even if the file exists");
  cli.add_option("--session", session, "session file (JSON) to open at start");
  cli.add_option("--faces", faces, "faces to start with: the default face plus presets")->check(CLI::Range(1, 8))->capture_default_str();
  cli.add_option("--script", script_path, "replay input events from a JSON script, then exit (see apps/studio/README.md)");
  cli.add_option("--screenshot-dir", shot_dir, "folder for the script's screenshots");
  cli.add_option("--state-out", state_out, "write the final state (JSON) here when the script ends");
  cli.add_flag("--report-timing", report_timing, "print frame time and drag-to-update latency (median) at the end");
  cli.add_option("--width", width, "window width (pixels)")->capture_default_str();
  cli.add_option("--height", height, "window height (pixels)")->capture_default_str();
  cli.add_option("--msaa", msaa, "multisampling of the 3D view: samples, 0 = off (default: 4, or 0 on a software renderer such as llvmpipe)");
  cli.add_option("--interactive-scale", interactive_scale,
                 "the 3D view's resolution while dragging or playing, a fraction of each side; at rest always full "
                 "(default: 0.5 on a software renderer such as llvmpipe, else 1)")
      ->check(CLI::Range(0.1, 1.0));
  cli.add_option("--interactive-lod", interactive_lod,
                 "the fraction of each head's triangles drawn while dragging or playing (a decimated head; heads small "
                 "on screen, e.g. 4 or more faces, get a coarser one); at rest always the full mesh (default: 0.25 on "
                 "a software renderer such as llvmpipe, else 1)")
      ->check(CLI::Range(0.01, 1.0));
  cli.add_option("--interactive-strokes", interactive_strokes,
                 "pixels: while the portrait moves (a drag of its points, playback) its lines are drawn through fewer "
                 "points, none of the others farther than this from them; at rest always whole; 0 = always whole "
                 "(default: 0.25 on a software renderer such as llvmpipe, else 0)")
      ->check(CLI::Range(0.0, 2.0));
  cli.add_option("--autosave", autosave, "autosave file (every 3 minutes and on exit; not in script mode)")->capture_default_str();
  cli.add_flag("--no-autosave", no_autosave, "do not autosave");
  cli.add_flag("--full-redraw", full_redraw, "redraw the whole window every frame (default: only what changed; to measure)");
  cli.add_flag("--no-cull", no_cull, "draw the faces' back faces too (default: culled; to measure)");
  cli.add_flag("--realtime-playback", realtime_playback,
               "with --script: play the timeline on the wall clock, paced as the interactive studio plays it "
               "(default for scripts: one animation frame per rendered frame); --report-timing counts the frames "
               "due and dropped");
  cli.add_flag("--no-playback-pacing", no_pacing,
               "while playing, render as fast as possible instead of waiting for the next animation frame (to measure)");
  cli.add_option("--compare", compare, "compare two PNGs (no window): prints the changed fraction as JSON")->expected(2);
  cli.add_option("--region", region, "with --compare: x,y,w,h to compare")->delimiter(',');
  cli.add_option("--threshold", threshold, "with --compare: channel difference that counts as changed")->capture_default_str();
  cli.add_option("--min-changed", min_changed, "with --compare: exit 1 if the changed fraction is below this");
  cli.add_option("--max-changed", max_changed, "with --compare: exit 1 if the changed fraction is above this");
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return cli.exit(e);  // --help
    // One line, as mien's: "--faces: Value 9 not in range 1 to 8" alone did not say whose.
    std::cerr << "mien-studio: " << e.what() << " (see 'mien-studio --help')\n";
    return 2;
  }

  try {
    if (!compare.empty()) return run_compare(compare, region, threshold, min_changed, max_changed);
    std::vector<ScriptEvent> events;
    if (!script_path.empty()) events = parse_script(read_file(script_path), script_path);
    // Before the kit loads, the database builds or a script runs: not a minute later.
    if (rebuild || !fs::exists(db_path)) refuse_unwritable_output("--db", db_path, false);
    refuse_unwritable_output("--screenshot-dir", shot_dir, true);
    refuse_unwritable_output("--state-out", state_out, false);
    require_folder(data + "/ICT-FaceKit/FaceXModel", "the face kit of --data " + data + "; scripts/fetch-data fills data/");
    if (!std::getenv("DISPLAY") && !std::getenv("WAYLAND_DISPLAY")) {
      std::cerr << "mien-studio: no display (DISPLAY is not set). Run it under a virtual X server:\n"
                   "  xvfb-run -a -s \"-screen 0 1280x800x24\" "
                << argv[0] << " ...\n";
      return 2;
    }
    std::cerr << "mien-studio: loading the face kit from " << data << "/ICT-FaceKit/FaceXModel ...\n";
    const FaceKit kit = FaceKit::load(data + "/ICT-FaceKit/FaceXModel");
    const Database db = open_database(db_path, data, kit, rebuild, db_path == default_db);
    if (db.propagation.empty()) std::cerr << "mien-studio: this database has no propagation model\n";
    if (db.library.empty()) std::cerr << "mien-studio: this database has no component library\n";

    if (!glfwInit()) {
      std::cerr << "mien-studio: cannot open the display. Run it under xvfb-run -a -s \"-screen 0 1280x800x24\"\n";
      return 2;
    }
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GL_TRUE);
    App app;
    g_app = &app;
    app.window = glfwCreateWindow(width, height, "mien studio", nullptr, nullptr);
    if (!app.window) {
      std::cerr << "mien-studio: cannot create an OpenGL 3.3 core window\n";
      glfwTerminate();
      return 2;
    }
    glfwMakeContextCurrent(app.window);
    keep_gl_driver_loaded_for_leak_check();  // ASan builds only (sanitizer_gl.h)
    glfwSwapInterval(script_path.empty() ? 1 : 0);
    glfwSetDropCallback(app.window, on_drop);

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.IniFilename = nullptr;
    load_studio_font();
    apply_studio_style();
    ImGui_ImplGlfw_InitForOpenGL(app.window, true);
    glfwSetKeyCallback(app.window, on_key);  // in front of the backend's (which it calls)
    ImGui_ImplOpenGL3_Init("#version 330 core");

    AppState& s = app.state;
    init_state(s, db, kit);
    s.data_dir = data;
    s.session_path = user_dir + "/session.json";
    s.export_dir = user_dir + "/export";
    s.character_cache_dir = user_dir + "/characters";  // fitted rigs, keyed by file path, size and mtime
    {
      Document d = s.doc;
      const auto presets = identity_presets(kit);
      for (int i = 1; i < faces; ++i) d.faces.push_back(presets[i % presets.size()]);
      set_document(s, d);
    }
    if (!session.empty()) guarded(s, [&] { open_session_at_start(s, session); });
    s.undo_stack.clear();
    s.update_log_ms.clear();
    const std::string gl_renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));

    // On a software renderer: no multisampling, a half-resolution 3D view while it moves, and
    // only the redrawn rectangles shown (no swap, no full-window copy).
    const bool software = gl_renderer.find("llvmpipe") != std::string::npos || gl_renderer.find("softpipe") != std::string::npos;
    if (msaa < 0) msaa = software ? 0 : 4;
    if (interactive_scale < 0) interactive_scale = software ? 0.5f : 1.0f;
    if (interactive_lod < 0) interactive_lod = software ? 0.25f : 1.0f;
    if (interactive_strokes < 0) interactive_strokes = software ? 0.25f : 0.0f;
    s.moving_stroke_tolerance = interactive_strokes;
    std::cerr << "mien-studio: OpenGL renderer " << gl_renderer << ", 3D view multisampling " << msaa
              << ", resolution while moving " << interactive_scale << ", triangles while moving " << interactive_lod
              << ", portrait lines while moving within " << interactive_strokes << " px\n";
    auto renderer = std::make_unique<Renderer>(kit, db.marker_layout, msaa, !no_cull, interactive_scale, interactive_lod);
    s.faces_texture = renderer->texture();
    auto copy = software ? copy_sub_buffer(app.window) : std::function<void(int, int, int, int)>{};
    auto compositor = std::make_unique<Compositor>(copy ? Compositor::Target::BackBuffer : Compositor::Target::Offscreen, copy);
    // Uncovered or re-mapped: the back buffer still holds the whole window image.
    glfwSetWindowRefreshCallback(app.window, [](GLFWwindow*) { if (g_app) g_app->refresh = true; });

    const bool scripted = !script_path.empty();
    ScriptPlayer player(std::move(events), shot_dir);
    const bool autosaving = !scripted && !no_autosave;
    if (autosaving) {
      std::error_code ec;  // the XDG folder may not exist yet (a fresh account, a moved build): the lock lives there
      fs::create_directories(fs::path(autosave).parent_path(), ec);
      autosave = claim_autosave_path(autosave);  // a second instance must not overwrite the first's
    }
    auto last_autosave = Clock::now();
    std::vector<double> frame_ms, latency_ms, render_ms, faces_ms, ui_ms, cpu_frame_ms, panels_ms;
    std::vector<double> playback_faces_cpu_ms;
    std::vector<double> playback_ms, idle_ms, playback_show_ms, playback_cpu_ms, playback_faces_ms;  // while playing, and idle frames
    double playback_wall_total = 0, playback_cpu_total = 0;  // while playing, the waits between frames included
    long playback_loops = 0;  // main-loop iterations while playing (rendered frames, new or not)
    // A script's playback: one animation frame per frame, reproducible; or the wall clock's.
    s.timeline.fixed_step = scripted && !realtime_playback;
    double tick_time = glfwGetTime();  // when the last frame's ImGui_ImplGlfw_NewFrame took its time step
    // Playback: wait (for input, or until the next animation frame is due) rather than render
    // the frame in hand again; a little past the due time, so that a wake-up a hair early
    // (the timer's granularity) does not make a frame of the one already shown.
    auto wait_for_next_frame = [&] {
      const double wait = no_pacing ? 0 : playback_wait(s, glfwGetTime() - tick_time);
      if (wait > 0) glfwWaitEventsTimeout(wait + 0.5e-3);
      else glfwPollEvents();
    };
    // Drag frames, stage by stage (--report-timing): engine, normals, upload, 3D raster, portrait
    // drawing (CPU + raster), other UI (CPU + raster), swap.
    std::map<std::string, std::vector<double>> stage_ms;
    long frames_rendered = 0;
    std::uint64_t photo_uploaded = 0;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    while (!glfwWindowShouldClose(app.window) && !s.quit && !g_stop) {
      const auto loop_t = Clock::now();
      const double loop_c = cpu_ms();
      if (scripted) {
        if (realtime_playback && s.animating) wait_for_next_frame();
        else glfwPollEvents();
        if (player.done()) break;
        player.before_frame(app.window, s);
      } else {
        // Idle: sleep until input (or 0.25 s); playback until input or its next frame.
        if (s.animating) wait_for_next_frame();
        else glfwWaitEventsTimeout(0.25);
      }
      const auto t0 = Clock::now();
      const double c0 = cpu_ms();
      const auto version = s.pose_version;
      ImGui_ImplOpenGL3_NewFrame();
      tick_time = glfwGetTime();
      ImGui_ImplGlfw_NewFrame();
      if (scripted) player.after_backend_frame();
      ImGui::NewFrame();
      s.widgets.clear();
      draw_studio(s);
      // The reference photo's texture follows the photo (photo_panel.h): uploaded once per photo.
      if (s.photo.version != photo_uploaded) {
        if (s.photo.loaded()) {
          if (s.photo.texture == 0) glGenTextures(1, &s.photo.texture);
          glBindTexture(GL_TEXTURE_2D, s.photo.texture);
          glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
          glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, s.photo.image.width, s.photo.image.height, 0, GL_RGB, GL_UNSIGNED_BYTE,
                       s.photo.image.rgb.data());
          glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
          glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
          glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
          glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
          glBindTexture(GL_TEXTURE_2D, 0);
        }
        photo_uploaded = s.photo.version;
      }
      const bool playing = s.timeline.playing;
      ImGui::Render();
      int fw, fh, ww, wh;
      glfwGetFramebufferSize(app.window, &fw, &fh);
      glfwGetWindowSize(app.window, &ww, &wh);
      const float scale = ww > 0 ? float(fw) / ww : 1.0f;
      const auto tr = Clock::now();
      const double cr = cpu_ms();
      // Interactive: the picture will change again next frame (a drag of points, the camera or
      // the playhead, playback); the renderer draws it smaller until it rests.
      const bool interactive = s.drag.kind != Drag::None || s.timeline.playing || ImGui::IsAnyMouseDown();
      guarded(s, [&] { renderer->render(s, scale, interactive); });
      if (scripted) glFinish();  // timing: the 3D view apart from the UI
      const auto tf = Clock::now();
      const double cf = cpu_ms();
      // The UI is redrawn only where it changed, and where the 3D view's texture was redrawn.
      std::vector<PixelRect> extra;
      if (renderer->last_drew())
        extra.push_back({static_cast<int>(std::floor(s.faces_rect.x * scale)), static_cast<int>(std::floor(s.faces_rect.y * scale)),
                         static_cast<int>(std::ceil((s.faces_rect.x + s.faces_rect.w) * scale)),
                         static_cast<int>(std::ceil((s.faces_rect.y + s.faces_rect.h) * scale))});
      std::vector<PixelRect> redrawn;
      if (full_redraw) compositor->invalidate();
      guarded(s, [&] {
        // The 3D view's texture is opaque (renderer.h): nothing under it is drawn.
        redrawn = compositor->draw(ImGui::GetDrawData(), extra, kBackground, scripted && report_timing ? "/##portrait_" : nullptr,
                                   reinterpret_cast<ImTextureID>(static_cast<intptr_t>(renderer->texture())));
      });
      const double portrait_raster = compositor->last_timed_ms();
      if (scripted) glFinish();  // measure the real work: llvmpipe renders on flush
      const auto t1 = Clock::now();
      const double c1 = cpu_ms();
      if (!player.pending_screenshot().empty()) {
        guarded(s, [&] { screenshot(player.pending_screenshot(), *compositor); });
        player.clear_screenshot();
      }
      if (!player.pending_state().empty()) {
        guarded(s, [&] { write_file_atomic(player.pending_state(), state_json(s).dump(1) + "\n"); });
        player.clear_state();
      }
      const auto ts = Clock::now();
      if (app.refresh) {
        redrawn.push_back({0, 0, compositor->width(), compositor->height()});
        app.refresh = false;
      }
      if (compositor->present(redrawn)) glfwSwapBuffers(app.window);  // none: it shows the last frame
      if (scripted && !redrawn.empty()) glFinish();
      const double swap = ms_between(ts, Clock::now());
      // The status line's readout: the last frame that re-posed or re-rendered the faces (not its
      // own redraw, or it would redraw itself for ever).
      if (!redrawn.empty() && (renderer->last_drew() || s.pose_version != version)) {
        s.status.frame_ms = ms_between(t0, Clock::now());
        s.status.render_ms = ms_between(tr, Clock::now());
      }
      ++frames_rendered;
      if (frames_rendered > 3) {
        if (playing) {
          if (s.pose_version != version) {  // the frames that showed a new animation frame
            playback_ms.push_back(ms_between(t0, Clock::now()));
            playback_show_ms.push_back(s.timeline.show_ms);
            playback_cpu_ms.push_back(cpu_ms() - c0);
            playback_faces_ms.push_back(ms_between(tr, tf));
            playback_faces_cpu_ms.push_back(cf - cr);
          }
          playback_wall_total += ms_between(loop_t, Clock::now());
          playback_cpu_total += cpu_ms() - loop_c;
          ++playback_loops;
        }
        else if (s.pose_version == version && !renderer->last_drew()) idle_ms.push_back(ms_between(t0, Clock::now()));
        frame_ms.push_back(ms_between(t0, t1));
        render_ms.push_back(ms_between(tr, t1));
        faces_ms.push_back(ms_between(tr, tf));
        cpu_frame_ms.push_back(cpu_ms() - c0);
        panels_ms.push_back(ms_between(t0, tr));
        ui_ms.push_back(ms_between(tf, t1) + ms_between(t0, tr));
        if (s.pose_version != version && s.drag.kind == Drag::MovePoints) {
          latency_ms.push_back(ms_between(t0, t1));
          const double engine = s.status.propagate_ms + s.status.update_ms;
          const double n = renderer->last_normals_ms(), u = renderer->last_upload_ms();
          stage_ms["engine"].push_back(engine);
          stage_ms["normals"].push_back(n);
          stage_ms["upload"].push_back(u);
          stage_ms["triangles_3d"].push_back(static_cast<double>(renderer->last_triangles()));  // a count, not ms
          stage_ms["raster_3d"].push_back(ms_between(tr, tf) - n - u);
          stage_ms["portrait_cpu"].push_back(s.status.portrait_ms);
          stage_ms["portrait_raster"].push_back(portrait_raster);
          stage_ms["portrait"].push_back(s.status.portrait_ms + portrait_raster);
          stage_ms["other_ui"].push_back(ms_between(t0, tr) - engine - s.status.portrait_ms + ms_between(tf, t1) -
                                         portrait_raster);
          stage_ms["swap"].push_back(swap);
          stage_ms["update_with_swap"].push_back(ms_between(t0, t1) + swap);
          // CPU time (every thread, llvmpipe's included): robust on a shared machine.
          stage_ms["cpu_before_3d"].push_back(cr - c0);
          stage_ms["cpu_3d"].push_back(cf - cr);
          stage_ms["cpu_ui_raster"].push_back(c1 - cf);
        }
      }
      if (autosaving && std::chrono::duration<double>(Clock::now() - last_autosave).count() > 180) {
        guarded(s, [&] { save_session(s, autosave); });
        last_autosave = Clock::now();
      }
      if (scripted) print_script_error(s, std::cerr);  // kept as s.last_error for the state file and the dialog
      for (auto [key, mods] : g_key_hold.release_due()) ImGui_ImplGlfw_KeyCallback(app.window, key, 0, GLFW_RELEASE, mods);
    }
    if (autosaving) {
      guarded(s, [&] { save_session(s, autosave); });
      std::cerr << "mien-studio: session autosaved to " << autosave << "\n";
    }
    nlohmann::json timing = {{"frames", frames_rendered},
                             {"faces", s.doc.faces.size()},
                             {"frame_ms_median", median(frame_ms)},
                             {"frame_ms_p90", percentile(frame_ms, 0.9)},
                             {"render_ms_median", median(render_ms)},
                             {"faces_render_ms_median", median(faces_ms)},
                             {"ui_ms_median", median(ui_ms)},
                             {"cpu_ms_per_frame_median", median(cpu_frame_ms)},
                             {"panels_ms_median", median(panels_ms)},
                             {"msaa", msaa},
                             {"drag_updates", latency_ms.size()},
                             {"drag_to_update_ms_median", median(latency_ms)},
                             {"drag_to_update_ms_p90", percentile(latency_ms, 0.9)},
                             {"engine_update_ms_median", median(s.update_log_ms)},
                             {"playback_frames", playback_ms.size()},
                             {"playback_frame_ms_median", median(playback_ms)},
                             {"playback_frame_ms_p90", percentile(playback_ms, 0.9)},
                             {"playback_frame_ms_max", playback_ms.empty() ? 0.0 : *std::max_element(playback_ms.begin(), playback_ms.end())},
                             {"playback_show_frame_ms_median", median(playback_show_ms)},
                             {"playback_faces_render_ms_median", median(playback_faces_ms)},
                             {"playback_cpu_ms_per_frame_median", median(playback_cpu_ms)},
                             {"playback_faces_render_cpu_ms_median", median(playback_faces_cpu_ms)},
                             {"playback_clock", s.timeline.fixed_step ? "one animation frame per rendered frame" : "wall"},
                             {"playback_paced", !no_pacing},
                             {"playback_fps", s.doc.animation.fps},
                             {"playback_frames_due", s.timeline.frames_due},
                             {"playback_frames_shown", s.timeline.frames_shown},
                             {"playback_frames_dropped", s.timeline.frames_due - s.timeline.frames_shown},
                             {"playback_wall_s", 1e-3 * playback_wall_total},
                             {"playback_loop_iterations", playback_loops},
                             {"playback_cpu_per_wall", playback_wall_total > 0 ? playback_cpu_total / playback_wall_total : 0.0},
                             {"idle_frames", idle_ms.size()},
                             {"idle_frame_ms_median", median(idle_ms)},
                             {"idle_frame_ms_p90", percentile(idle_ms, 0.9)},
                             {"gl_renderer", gl_renderer}};
    for (const auto& [name, v] : stage_ms) timing["drag_stage_ms_median"][name] = median(v);
    if (report_timing) std::printf("%s\n", timing.dump(1).c_str());
    if (!state_out.empty()) {
      nlohmann::json j = state_json(s);
      j["timing"] = timing;
      write_file_atomic(state_out, j.dump(1) + "\n");
    }
    renderer.reset();  // its GL objects go while the context lives
    compositor.reset();
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(app.window);
    glfwTerminate();
  } catch (const std::exception& e) {
    std::cerr << "mien-studio: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
