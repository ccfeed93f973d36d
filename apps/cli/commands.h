#pragma once
// Each file cmd_*.cpp registers its subcommands here; main.cpp calls every register_*.
#include <CLI/CLI.hpp>

namespace mien::cli {
void register_engine(CLI::App& app);  // build-db, portrait, solve, pose, info, demo (cmd_engine.cpp)
void register_eval(CLI::App& app);    // eval (cmd_eval.cpp)
void register_study(CLI::App& app);   // study (cmd_eval.cpp)
void register_probes(CLI::App& app);  // probes (cmd_eval.cpp)
void register_edit(CLI::App& app);    // propagate, propagate-eval, library, assemble (cmd_edit.cpp)
void register_draw(CLI::App& app);    // draw (cmd_draw.cpp)
void register_fit(CLI::App& app);     // fit-eval (cmd_fit.cpp)
void register_bench(CLI::App& app);   // bench, bench --scale (cmd_bench.cpp)
void register_photo(CLI::App& app);   // photo, photo-layout (cmd_photo.cpp)
void register_character(CLI::App& app);  // rig, apply (cmd_character.cpp)
void register_animate(CLI::App& app); // animate (cmd_animate.cpp)
}  // namespace mien::cli
