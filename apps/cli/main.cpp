// mien: the posing engine from the command line (build the database, pose, measure).
#include <iostream>

#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"

int main(int argc, char** argv) {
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
  try {
    // One output-versus-input check for every subcommand, from the options each one declared.
    mien::cli::guard_outputs(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::cerr << "mien: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
