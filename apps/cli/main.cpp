// mien: the posing engine from the command line (build the database, pose, measure).
#include <iostream>
#include <string>
#include <vector>

#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"

int main(int argc0, char** argv0) {
  const std::vector<std::string> args = mien::cli::join_dash_values(argc0, argv0);
  std::vector<const char*> ptrs;
  for (const std::string& a : args) ptrs.push_back(a.c_str());
  const int argc = static_cast<int>(ptrs.size());
  const char* const* argv = ptrs.data();
  CLI::App app{
      "mien: pose 3D faces from a 2D line portrait, from real facial motion.\n"
      "Re-implements Sucontphunt et al., GI 2008. Run 'mien SUBCOMMAND --help' for each step."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "mien 0.1.0");
  mien::cli::register_engine(app);
  mien::cli::register_eval(app);
  mien::cli::register_study(app);
  mien::cli::register_probes(app);
  mien::cli::register_edit(app);
  mien::cli::register_draw(app);
  mien::cli::register_bench(app);
  mien::cli::register_fit(app);
  mien::cli::register_photo(app);
  mien::cli::register_character(app);
  mien::cli::register_animate(app);
  // An example or two per command, the first thing a newcomer looks for (tests/cli/help.sh checks
  // that each names only options its command has).
  const std::vector<std::pair<std::string, std::string>> examples = {
      {"build-db", "mien build-db --out mien.db\n"
                   "  mien build-db --takes data/LiveLinkFace-takes/apfel.csv.gz --out apfel.db"},
      {"portrait", "mien portrait --weights data/LiveLinkFace-takes/apfel.csv.gz --out apfel.csv"},
      {"solve", "mien solve --db mien.db --portraits apfel.csv --out-weights solved.csv\n"
                "  mien solve --db mien.db --portraits apfel.csv --face head.rig.glb --out-vertices head.f32"},
      {"pose", "mien pose --db mien.db --portrait apfel.csv --row 100 --faces 3 --out posed\n"
               "  mien pose --db mien.db --portrait apfel.csv --face head.rig.glb --out posed"},
      {"info", "mien info mien.db"},
      {"demo", "mien demo --out out/demo"},
      {"eval", "mien eval --noise 0.05 --methods knn,refine --stride 10"},
      {"propagate", "mien propagate --db mien.db --targets apfel.csv --fixed upper_lip,lower_lip --out moved.csv"},
      {"propagate-eval", "mien propagate-eval --db mien.db --stride 50 --scope region"},
      {"library", "mien library --db mien.db --out library"},
      {"assemble", "mien assemble --db mien.db --pick mouth=4 --pick left_eye_area=2 --out assembled.csv\n"
                   "  mien pose --db mien.db --portrait assembled.csv --out assembled"},
      {"draw", "mien draw --db mien.db --max-weight jawOpen --out jaw.svg --png jaw.png\n"
               "  mien draw --db mien.db --portrait apfel.csv --row 100 --detail 0.5 --out frame100.svg"},
      {"bench", "mien bench --repeat 50\n  mien bench --scale --sizes 1000,10000 --markdown scale.md"},
      {"fit-eval", "mien fit-eval --landmarks auto"},
      {"rig", "mien rig --mesh head.fbx --out head.rig.glb\n"
              "  mien rig --mesh body.obj --units cm --up y --out body.rig.glb"},
      {"apply", "mien apply --face head.rig.glb --weights data/LiveLinkFace-takes/apfel.csv.gz --out-vertices head.f32 "
                "--out-png frames"},
      {"animate", "mien animate --keys keys.json --fps 30 --out anim.glb\n"
                  "  mien animate --weights data/LiveLinkFace-takes/apfel.csv.gz --face head.rig.glb --out head.glb"},
      {"photo-layout", "mien photo-layout --out layouts/landmarks68.csv --renders 6 --mirror"},
      {"study", "mien study --targets 40 --markdown study.md\n"
                "  mien study --targets 40 --protocols regions --user ghost-lookahead --json study.json"},
      {"probes", "mien probes --frames 20 --markdown probes.md\n"
                 "  mien probes --frames 0 --solver paper"},
  };
  // `mien --help` lists each command by one line, its summary; `mien CMD --help` begins with the same
  // line and then the command's own description (what it does in full). A command whose own
  // description is one short line already needs no entry (tests/cli/help.sh checks the listing).
  const std::vector<std::pair<std::string, std::string>> summaries = {
      {"eval", "Leave-one-take-out accuracy of the solvers on held-out portraits (mm)"},
      {"study", "Simulated posing effort: a scripted user drags points until the face matches"},
      {"probes", "Score one-region edits (a brow, a lid, the jaw) for intent and leakage"},
      {"propagate", "Move some portrait points and let the rest follow (the paper's hierarchical PCA)"},
      {"propagate-eval", "Measure motion propagation's error per region, leaving one take out"},
      {"library", "Write the portrait component library as JSON and SVG, with a contact sheet"},
      {"assemble", "Make a portrait from library components, placed as the studio places them"},
      {"draw", "Draw the line portrait of a posed face as SVG (and PNG)"},
      {"bench", "Time each stage of a query, or (--scale) the search as the database grows"},
      {"fit-eval", "Measure a character fit against the test character's exact expressions"},
      {"photo", "Pose from a photo (or a folder of video frames): ARKit weights, a portrait, OBJs"},
      {"photo-layout", "For developers: align the landmark layout with dlib's landmarks on the kit"},
  };
  for (const auto& [name, line] : summaries)
    for (CLI::App* c : app.get_subcommands([](const CLI::App*) { return true; }))
      if (c->get_name() == name) c->description(line + "\n\n" + c->get_description());
  app.formatter(std::make_shared<mien::cli::SummaryFormatter>());
  for (const auto& [name, text] : examples)
    for (CLI::App* c : app.get_subcommands([](const CLI::App*) { return true; }))
      if (c->get_name() == name) {
        const std::string before = c->get_footer();
        c->footer((before.empty() ? "" : before + "\n\n") + "Example" + (text.find('\n') == std::string::npos ? "" : "s") +
                  ":\n  " + text);
      }
  // Every error is one line that names the command it is about ("mien solve: --db is required").
  std::string command;
  if (argc > 1)
    for (const CLI::App* c : app.get_subcommands([](const CLI::App*) { return true; }))
      if (c->get_name() == argv[1]) command = argv[1];
  auto fail = [&](std::string what) {
    if (!command.empty() && what.rfind(command + ": ", 0) == 0) what.erase(0, command.size() + 2);
    for (char& ch : what)
      if (ch == '\n') ch = ' ';
    std::cerr << "mien" << (command.empty() ? "" : " " + command) << ": " << what << "\n";
    return 2;
  };
  try {
    // One output-versus-input check for every subcommand, from the options each one declared.
    mien::cli::guard_outputs(app);
    mien::cli::check_command_line(app, argc, argv);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    if (command.empty() && dynamic_cast<const CLI::RequiredError*>(&e))
      return fail("give a command; run 'mien --help' for the list");
    return fail(std::string(e.what()) + (command.empty() ? "" : " (see 'mien " + command + " --help')"));
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  return 0;
}
