// mien fit-eval: fit the face kit to a test character with exact expression displacements and
// print the transfer error per expression (docs/CHARACTERS.md).
#include <cstdio>
#include <chrono>
#include <iostream>
#include <unistd.h>

#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"
#include "mien/fit/check.h"
#include "mien/fit/fit.h"
#include "mien/landmarks/mesh_landmarks.h"

namespace mien::cli {
namespace {

void cmd_fit_eval(CLI::App& app) {
  auto* c = app.add_subcommand(
      "fit-eval",
      "Fit the face kit to a test character (data/test-characters: a remeshed ICT person with the\n"
      "exact displacement of every expression) and print the transferred expressions' error per\n"
      "expression and overall, in mm and relative (Σ‖error‖/Σ‖truth‖ over the face region)");
  auto data = std::make_shared<std::string>(default_data_dir());
  auto prefix = std::make_shared<std::string>();
  auto landmarks = std::make_shared<std::string>("oracle");
  auto write_lm = std::make_shared<std::string>();
  auto no_identity = std::make_shared<bool>(false);
  auto stiffness = std::make_shared<std::string>();
  auto beta = std::make_shared<double>(1.0);
  auto iters = std::make_shared<int>(FitOptions{}.nicp_iterations);
  auto no_lids = std::make_shared<bool>(false), no_scale = std::make_shared<bool>(false);
  auto reg = std::make_shared<double>(FitOptions{}.identity_regularisation);
  auto jaw = std::make_shared<double>(FitOptions{}.jaw_weight);
  auto auto_beta = std::make_shared<double>(FitOptions{}.automatic_landmark_weight);
  data_folder(c->add_option("--data", *data, "data folder")->capture_default_str());
  c->add_option("--character", *prefix,
                "test character path prefix (default DATA/test-characters/ict_person_remeshed)");
  c->add_option("--landmarks", *landmarks,
                "oracle (placed from the truth, as by a careful hand), auto (dlib on a frontal render), or a CSV\n"
                "of 68 points in the mesh's cm")
      ->capture_default_str();
  output(c->add_option("--write-landmarks", *write_lm, "write the landmarks used to this CSV"));
  c->add_flag("--no-identity", *no_identity, "skip the kit's identity (PCA) fit before NICP");
  c->add_option("--stiffness", *stiffness, "NICP stiffness schedule (default 30,5,1)");
  c->add_option("--landmark-weight", *beta, "NICP landmark weight")->capture_default_str();
  c->add_option("--iterations", *iters, "NICP rounds per stiffness")->capture_default_str();
  c->add_flag("--no-lid-fix", *no_lids, "do not rescale the blinks to close the character's lids");
  c->add_flag("--no-delta-scale", *no_scale, "do not scale displacements by the similarity's scale");
  c->add_option("--auto-landmark-weight", *auto_beta, "NICP landmark weight for automatic landmarks")->capture_default_str();
  c->add_option("--jaw-weight", *jaw, "weight of the 17 jaw-line landmarks")->capture_default_str();
  c->add_option("--identity-reg", *reg, "ridge on the identity coefficients")->capture_default_str();
  // --character is a path prefix and --landmarks a CSV or a word: their files are named here.
  implicit_paths(c, [=](std::vector<NamedPath>& in, std::vector<NamedPath>&) {
    const std::string pre = prefix->empty() ? *data + "/test-characters/ict_person_remeshed" : *prefix;
    for (const char* ext : {".obj", ".gt.json", ".deltas.f32"}) in.push_back({"--character", pre + ext});
    if (*landmarks != "oracle" && *landmarks != "auto") in.push_back({"--landmarks", *landmarks});
  });
  c->callback([=] {
    const std::string pre = prefix->empty() ? *data + "/test-characters/ict_person_remeshed" : *prefix;
    const TestCharacter ch = read_test_character(pre);
    const FaceKit kit = load_kit(*data);
    const std::vector<int> kit_lm = kit_landmark_vertices(facekit_dir(*data));
    FitLandmarks L;
    if (*landmarks == "oracle") {
      Eigen::VectorXd res;
      L = oracle_landmarks(kit, kit_lm, ch, &res);
      std::fprintf(stderr, "oracle landmarks: signature residual mean %.4f mm, max %.4f mm\n", 10 * res.mean(),
                   10 * res.maxCoeff());
    } else if (*landmarks == "auto") {
      const LandmarkDetector dlib;
      L = detect_landmarks(ch.V, ch.F, mesh_landmark_callback(dlib));
      const FitLandmarks O = oracle_landmarks(kit, kit_lm, ch);
      std::fprintf(stderr, "automatic landmarks vs oracle: mean %.2f mm, max %.2f mm\n",
                   10 * (L.points - O.points).rowwise().norm().mean(), 10 * (L.points - O.points).rowwise().norm().maxCoeff());
    } else {
      L = read_landmarks(*landmarks, ch.V, ch.F);
    }
    if (!write_lm->empty()) write_landmarks(*write_lm, L);
    FitOptions opt;
    if (*no_identity) opt.identity_iterations = 0;
    if (!stiffness->empty()) opt.stiffness = parse_double_list(*stiffness, "--stiffness");
    opt.landmark_weight = *beta;
    opt.nicp_iterations = *iters;
    opt.close_lids = !*no_lids;
    opt.scale_deltas = !*no_scale;
    opt.identity_regularisation = *reg;
    opt.jaw_weight = *jaw;
    opt.automatic_landmark_weight = *auto_beta;
    const FitResult fit = fit_character(kit, facekit_dir(*data), marker_layout(), portrait_layout(), ch.V, ch.F, &L, {},
                                        opt, [](const std::string& stage, double f) {
                                          static std::string last;
                                          static auto t0 = std::chrono::steady_clock::now();
                                          if (stage != last)
                                            std::fprintf(stderr, "%7.2f s  %s\n",
                                                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                                                         stage.c_str());
                                          last = stage;
                                          return true;
                                        });
    std::fprintf(stderr, "\n");
    const TransferError e = transfer_error(fit, ch);
    std::printf("%-18s %9s %9s %9s\n", "expression", "error_mm", "truth_mm", "relative");
    for (size_t i = 0; i < e.names.size(); ++i)
      std::printf("%-18s %9.3f %9.3f %9.3f\n", e.names[i].c_str(), e.mean_mm[i], e.truth_mm[i], e.relative[i]);
    std::printf("%-18s %9.3f %9s %9.3f\n", "overall", e.overall_mm, "", e.overall_relative);
    const FitResiduals& r = fit.residuals;
    std::printf("landmarks rms: %.3f mm after similarity, %.3f mm after NICP; surface mean %.3f mm, p95 %.3f mm; "
                "coverage %.3f; scale %.4f; %.1f s\n",
                10 * r.landmark_rms_similarity, 10 * r.landmark_rms, 10 * r.surface_mean, 10 * r.surface_p95, r.coverage,
                fit.similarity.scale, r.seconds);
  });
}

}  // namespace

void register_fit(CLI::App& app) { cmd_fit_eval(app); }

}  // namespace mien::cli
