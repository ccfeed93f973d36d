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
