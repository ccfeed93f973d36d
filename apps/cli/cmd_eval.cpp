// mien eval: the accuracy protocol (leave-one-take-out), and the choice of the PCA dimension.
#include <algorithm>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "common.h"
#include "mien/core/errors.h"
#include "mien/eval/eval.h"
#include "mien/eval/probes.h"
#include "mien/eval/study.h"
#include "mien/database/database.h"
#include "mien/propagation/propagation.h"

#include <nlohmann/json.hpp>
#include "mien/io/file.h"
#include "plot.h"

namespace mien::cli {

void register_eval(CLI::App& app) {
  auto* c = app.add_subcommand("eval",
                               "Leave-one-take-out accuracy: database from the other takes, queries from the "
                               "held-out take's portraits (exact or noisy), methods side by side, errors in mm");
  // Scalars bound straight to EvalOptions (as rig's frame options are to FrameOptions): its
  // defaults are the help's, with no second copy here to drift; lists are strings parsed below.
  struct Opts {
    std::string data = default_data_dir();
    std::vector<std::string> takes;
    std::string noise = "0,0.05,0.1";
    std::string methods = "neutral,1nn,knn,oracle";
    std::string deformer = "blendshapes";
    std::string json, markdown;
    std::string sweep, plot;
    double plot_sigma = 0.05;
    EvalOptions eo;
  };
  auto o = std::make_shared<Opts>();
  EvalOptions& eo = o->eo;
  data_folder(c->add_option("--data", o->data, "data folder")->capture_default_str());
  input(c->add_option("--takes", o->takes, "takes (default: every take in DATA)"));
  c->add_option("--noise", o->noise, "noise levels σ in cm, comma-separated (Gaussian, every coordinate)")->capture_default_str();
  c->add_option("--methods", o->methods, "neutral, 1nn, knn (the paper's K blend), oracle (K nearest by true 3D face "
                                         "distance), deform-only (true markers through the deformer), refine (bounded least squares on "
                                         "the face kit, prior = K blend), local-ridge (ridge regression over K=20 frames)")->capture_default_str();
  c->add_option("--deformer", o->deformer, "markers or blendshapes")->capture_default_str();
  c->add_option("--stride", eo.stride, "use every N-th held-out frame")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("-K,--neighbors", eo.K, "neighbours to blend")->capture_default_str()->check(CLI::Range(1, 64));
  c->add_option("--pca-dims", eo.pca_dims, "PCA dimension (0: the default)")->capture_default_str();
  c->add_option("--seed", eo.seed, "noise seed")->capture_default_str();
  c->add_option("--refine-lambda", eo.refine.prior_weight, "refine: weight of the pull toward the K-blend prior")->capture_default_str();
  c->add_option("--refine-k", eo.refine.K, "refine: neighbours of the prior")->capture_default_str();
  c->add_option("--refine-prior-cov", eo.refine.prior_covariance, "refine: shape the prior by the blend's error covariance (0/1)")->capture_default_str();
  c->add_option("--refine-local-prior", eo.refine.local_prior, "refine: each weight takes its prior from the frames nearest on the part it moves (0/1)")
      ->capture_default_str();
  c->add_option("--refine-follow-past-data", eo.refine.follow_past_data, "refine: relax the prior past the data (0/1)")->capture_default_str();
  c->add_option("--ridge-k", eo.ridge_K, "local-ridge: neighbourhood size")->capture_default_str();
  c->add_option("--ridge-alpha", eo.ridge_alpha, "local-ridge: ridge strength (relative)")->capture_default_str();
  output(c->add_option("--json", o->json, "also write the results as JSON"));
  output(c->add_option("--markdown", o->markdown, "also write the Markdown table to a file"));
  output(c->add_option("--plot", o->plot, "also write a PNG of the face-error CDF per method"));
  c->add_option("--plot-sigma", o->plot_sigma, "noise level of the plotted CDFs")->capture_default_str();
  c->add_option("--sweep-k", o->sweep, "instead: for k = A..B (\"A:B\"), variance kept and K-blend error");
  implicit_paths(c, [](std::vector<NamedPath>& in, std::vector<NamedPath>&) { default_layout_inputs(in, "", ""); });
  c->callback([o] {
    // Every option checked before the kit and the takes load (a minute's work to waste).
    EvalOptions eo = o->eo;
    eo.noise_sigmas = parse_double_list(o->noise, "--noise");
    eo.deformer = parse_deformer(o->deformer);
    eo.methods = parse_name_list(o->methods, "--methods");
    std::vector<int> sweep;
    if (!o->sweep.empty()) {
      std::string ab = o->sweep;
      const size_t colon = ab.find(':');
      if (colon == std::string::npos) throw InvalidInput("--sweep-k: '" + o->sweep + "' is not A:B");
      ab[colon] = ',';
      sweep = parse_int_list(ab, "--sweep-k");
      if (sweep.size() != 2 || sweep[0] < 1 || sweep[1] < sweep[0])
        throw InvalidInput("--sweep-k: '" + o->sweep + "' is not A:B with 1 <= A <= B");
    }
    const FaceKit kit = load_kit(o->data);
    const Layout m = marker_layout(), p = portrait_layout();
    const MotionFrames frames = frames_of_takes(kit, m, p, o->takes.empty() ? default_takes(o->data) : o->takes);
    auto log = [](const std::string& s) { std::cerr << "  " << s << "\n"; };
    std::string md;
    if (!sweep.empty()) {
      const int a = sweep[0], b = sweep[1];
      const PcaModel full = fit_pca(frames.portraits, static_cast<int>(frames.portraits.cols()));
      md = "| k | variance kept (all frames) |";
      for (double s : eo.noise_sigmas) md += " K-blend face mean, σ=" + std::to_string(s).substr(0, 4) + " (mm) |";
      md += "\n|---|---|";
      for (size_t i = 0; i < eo.noise_sigmas.size(); ++i) md += "---|";
      md += "\n";
      eo.methods = {"knn"};
      for (int k = a; k <= b; ++k) {
        eo.pca_dims = k;
        std::cerr << "k = " << k << "\n";
        const auto r = evaluate_loo(kit, m, p, frames, eo);
        char buf[128];
        std::snprintf(buf, sizeof buf, "| %d | %.3f%% |", k, 100 * full.truncated(k).variance_kept());
        md += buf;
        for (const auto& x : r) {
          std::snprintf(buf, sizeof buf, " %.3f |", x.face.mean());
          md += buf;
        }
        md += "\n";
      }
    } else {
      const auto r = evaluate_loo(kit, m, p, frames, eo, log);
      md = results_markdown(r);
      if (!o->json.empty()) write_file_atomic(o->json, results_json(r));
      if (!o->plot.empty()) {
        std::vector<Series> s;
        for (const auto& x : r) {
          if (std::abs(x.sigma - o->plot_sigma) > 1e-9) continue;
          Series e{x.method, {}, {}};
          for (double mm = 0; mm <= 3.0 + 1e-9; mm += 0.02) {
            e.x.push_back(mm);
            e.y.push_back(x.face.cdf(mm));
          }
          s.push_back(e);
        }
        plot_png(o->plot, s, {"Face-region vertex error, leave one take out, noise " + std::to_string(o->plot_sigma).substr(0, 4) + " cm",
                              "vertex error (mm)", "fraction of vertices x frames", false, false, 3.0});
      }
    }
    std::printf("%s", md.c_str());
    if (!o->markdown.empty()) write_file_atomic(o->markdown, md);
  });
}

void register_study(CLI::App& app) {
  auto* c = app.add_subcommand("study",
                               "Simulated posing study: a scripted user drags the worst point onto its target, one "
                               "drag at a time, until the face error is within a tolerance of the solver's floor");
  struct Opts {
    std::string data = default_data_dir();
    int targets = 100, max_drags = 30;
    double tolerance = 0.05;
    std::string solver = "refine", markdown, json, plot, plot_drags;
    std::string protocols = "basic,regions,asymmetric", scope, user = "portrait";
    bool symmetric = StudyOptions{}.symmetric, release = StudyOptions{}.release_library;
    double try_symmetric_mm = 10 * StudyOptions{}.try_symmetric_cm, symmetric_mm = 10 * StudyOptions{}.symmetric_cm;
    double region_done_mm = 10 * StudyOptions{}.region_done_cm, drag_noise_mm = -1;
    bool prop_bounded = StudyOptions{}.prop_bounded, keep_predicted = StudyOptions{}.keep_predicted;
    bool region_bound = StudyOptions{}.region_bound, link_lips = StudyOptions{}.link_lips;
    bool local_link = StudyOptions{}.local_link;
    bool local_link_middle = StudyOptions{}.local_link_middle;
    bool pin_done_regions = StudyOptions{}.pin_done_regions, pin_holds_only = StudyOptions{}.pin_holds_only;
    std::string region_order = StudyOptions{}.region_order;
    bool trace = false;
    double local_other_side = StudyOptions{}.local_other_side;
    double hold_pinned = StudyOptions{}.hold_pinned;
    double hold_lips = StudyOptions{}.hold_lips;
    int beam = StudyOptions{}.beam_width, local_frames = StudyOptions{}.local_frames;
    double local_noise_mm = 10 * StudyOptions{}.local_noise_cm, local_link_hold = StudyOptions{}.local_link_hold;
  };
  auto o = std::make_shared<Opts>();
  data_folder(c->add_option("--data", o->data, "data folder")->capture_default_str());
  c->add_option("--targets", o->targets, "held-out target frames (spread over the takes)")->capture_default_str();
  c->add_option("--max-drags", o->max_drags, "give up after this many drags")->capture_default_str();
  c->add_option("--tolerance", o->tolerance, "success within this many mm of the exact portrait's error")->capture_default_str();
  c->add_option("--solver", o->solver, "paper or refine")->capture_default_str();
  c->add_option("--protocols", o->protocols,
                "comma-separated: basic (propagation on/off x from neutral/library), regions (regions edited one after "
                "another, every placed point pinned), asymmetric (left half of one held-out frame, right half of another)")
      ->capture_default_str();
  c->add_option("--scope", o->scope, "propagation scope: region, half or face (default: the database's)");
  c->add_option("--user", o->user,
                "which point the simulated user drags next: portrait (farthest in the edited portrait) or ghost "
                "(farthest in the posed face's own portrait, as the studio's ghost shows) or lookahead (the drag whose "
                "propagated result, as the studio shows it live, is closest to the target portrait) or ghost-lookahead (the drag "
                "whose solved face's own portrait, the ghost the studio draws live, is closest to the target portrait)")
      ->capture_default_str();
  c->add_option("--symmetric", o->symmetric,
                "the user drags with Symmetric on when that puts the mirror point on its target too (0/1)")
      ->capture_default_str();
  c->add_option("--symmetric-mm", o->symmetric_mm,
                "the user drags with Symmetric on when the mirror point lands within this of its target (mm)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--try-symmetric", o->try_symmetric_mm,
                "a planning user also tries each drag with Symmetric on when that puts the mirror point within this of "
                "its target (mm) and closer than it is, and keeps whichever looks best (0: off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--release-library", o->release,
                "the user releases a library part's pins before editing its region, one action (0/1)")
      ->capture_default_str();
  c->add_option("--pin-region", o->pin_done_regions,
                "regions protocol: when a region is done the user pins its points not yet placed where they are (the "
                "studio's Pin region), one action, so later drags hold it (0/1)")
      ->capture_default_str();
  c->add_option("--region-order", o->region_order,
                "regions protocol: which region the user edits next: layout (brows, eyes, nose, lips) or ghost (where "
                "the posed face's own portrait is farthest from the target)")
      ->capture_default_str()
      ->check(CLI::IsMember({"layout", "ghost"}));
  c->add_option("--pin-holds-only", o->pin_holds_only,
                "with --pin-region 1: the pins hold the points in propagation only; the solver takes them as before "
                "the pin, predictions staying predictions (a state the studio does not have) (0/1)")
      ->capture_default_str();
  c->add_option("--hold-pinned", o->hold_pinned,
                "the solver holds the face, in depth, under the points placed outside the regions a drag moves where the "
                "solve before the drag put it, at this weight (a placed point weighs 10; 0: off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--hold-lips", o->hold_lips,
                "with --hold-pinned: the lips' points are held at this share of it (1: as the rest, the jaw's skin left "
                "free; 0: not held)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--region-done", o->region_done_mm,
                "regions protocol: a region is done when each of its points is within this of its target (mm)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--prop-drag-noise", o->drag_noise_mm, "propagation: floor of each node's prior (mm; default: none)");
  c->add_option("--prop-bounded", o->prop_bounded,
                "propagation: each node's coefficients stay within the data's captured extent (0/1)")
      ->capture_default_str();
  c->add_option("--keep-predicted", o->keep_predicted,
                "points an earlier drag's propagation moved stay predictions (no evidence for the solve) until moved "
                "again or placed, as in the studio (0/1; 0: only the last drag's)")
      ->capture_default_str();
  c->add_option("--beam", o->beam,
                "propagation on from the neutral: a user who tries drags and takes them back, keeping this many "
                "best-looking results (by the ghost) after each drag; 1: ghost-lookahead; 0: off; above 0 the regions and "
                "asymmetric protocols also get a row of the ghost-lookahead user")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--prop-local", o->local_frames,
                "propagation predicts the points it moves from the local Gaussian of this many database frames nearest "
                "on the fixed points, not the hierarchy's PCA (0: the hierarchy)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--link-lips", o->link_lips,
                "propagation, region scope: a move in one lip re-fits both (0/1; with --prop-local both come from the "
                "similar frames)")
      ->capture_default_str();
  c->add_option("--local-link", o->local_link,
                "the local prediction, region scope: a lower-lip move also predicts the upper lip (0/1, the studio's: 1; "
                "0: each lip alone)")
      ->capture_default_str();
  c->add_option("--local-link-middle", o->local_link_middle,
                "the local prediction, region scope: an upper-lip move elsewhere than at the corners also predicts the "
                "lower lip (0/1, the studio's: 1)")
      ->capture_default_str();
  c->add_option("--prop-local-noise", o->local_noise_mm, "the local prediction's ridge (mm)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--local-link-hold", o->local_link_hold,
                "the local prediction, region scope: weight of a linked lip's free points, where they are, in the "
                "search for similar frames (0: the fixed points only)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_flag("--trace", o->trace, "log every action of the simulated users (stderr)");
  c->add_option("--local-other-side", o->local_other_side,
                "the local prediction: weight of a one-sided move's other side (held) in the search for similar frames "
                "and their regression (1: as every fixed point; 0: the move's own side and the midline only)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--region-bound", o->region_bound,
                "basic protocol: also find per target the fewest regions that, placed exactly (the rest neutral), reach "
                "the bar: what the region scope allows at best (0/1)")
      ->capture_default_str();
  output(c->add_option("--markdown", o->markdown, "also write the table to a file"));
  output(c->add_option("--json", o->json, "also write drags per target and the error curves as JSON"));
  output(c->add_option("--plot", o->plot, "also write a PNG of the mean face error after each drag per variant"));
  output(c->add_option("--plot-drags", o->plot_drags, "also write a PNG of the fraction of targets reached within N drags"));
  implicit_paths(c, [](std::vector<NamedPath>& in, std::vector<NamedPath>&) { default_layout_inputs(in, "", ""); });
  c->callback([o] {
    StudyOptions so;
    const FaceKit kit = load_kit(o->data);
    const Layout m = marker_layout(), p = portrait_layout();
    const MotionFrames frames = frames_of_takes(kit, m, p, default_takes(o->data));
    so.targets = o->targets;
    so.max_drags = o->max_drags;
    so.tolerance_mm = o->tolerance;
    so.solver = parse_solver(o->solver);
    so.trace = o->trace;
    so.local_other_side = o->local_other_side;
    so.protocols.clear();
    for (size_t b = 0, e; b <= o->protocols.size(); b = e + 1) {
      e = o->protocols.find(',', b);
      if (e == std::string::npos) e = o->protocols.size();
      if (e > b) so.protocols.push_back(o->protocols.substr(b, e - b));
    }
    if (so.targets < 1) throw InvalidInput("--targets: must be >= 1");
    if (!o->scope.empty()) parse_scope(o->scope);  // a bad name fails before the data is read
    so.scope = o->scope;
    if (o->user != "portrait" && o->user != "ghost" && o->user != "lookahead" && o->user != "ghost-lookahead")
      throw InvalidInput("--user: portrait, ghost, lookahead or ghost-lookahead, not '" + o->user + "'");
    so.user = o->user;
    so.symmetric = o->symmetric;
    so.release_library = o->release;
    so.try_symmetric_cm = o->try_symmetric_mm / 10;
    so.symmetric_cm = o->symmetric_mm / 10;
    so.region_done_cm = o->region_done_mm / 10;
    if (o->drag_noise_mm >= 0) so.drag_noise_cm = o->drag_noise_mm / 10;
    so.prop_bounded = o->prop_bounded;
    so.keep_predicted = o->keep_predicted;
    so.beam_width = o->beam;
    if (o->local_frames == 1) throw InvalidInput("--prop-local: needs at least 2 frames (0: off)");
    so.local_frames = o->local_frames;
    so.local_noise_cm = o->local_noise_mm / 10;
    so.region_bound = o->region_bound;
    so.link_lips = o->link_lips;
    so.local_link = o->local_link;
    so.local_link_middle = o->local_link_middle;
    so.local_link_hold = o->local_link_hold;
    so.pin_done_regions = o->pin_done_regions;
    so.region_order = o->region_order;
    so.pin_holds_only = o->pin_holds_only;
    so.hold_pinned = o->hold_pinned;
    so.hold_lips = o->hold_lips;
    if (so.pin_holds_only && !so.pin_done_regions) throw InvalidInput("--pin-holds-only: needs --pin-region 1");
    const auto vs = run_study(kit, m, p, frames, so, [](const std::string& s) { std::cerr << "  " << s << "\n"; });
    const std::string md = study_markdown(vs);
    std::printf("%s", md.c_str());
    if (!o->markdown.empty()) write_file_atomic(o->markdown, md);
    if (!o->plot.empty()) {
      std::vector<Series> s;
      for (const auto& v : vs) {
        Series e{v.name, {}, {}};
        for (size_t d = 0; d < v.mean_error_after.size(); ++d) {
          e.x.push_back(static_cast<double>(d));
          e.y.push_back(v.mean_error_after[d]);
        }
        s.push_back(e);
      }
      plot_png(o->plot, s, {"Simulated posing: mean face error after each drag", "drags", "face-region error (mm)", false, false, 0, "top right"});
    }
    if (!o->plot_drags.empty()) {
      std::vector<Series> s;
      for (const auto& v : vs) {
        Series e{v.name, {}, {}};
        for (int d = 0; d <= o->max_drags; ++d) {
          e.x.push_back(d);
          e.y.push_back(static_cast<double>(std::count_if(v.drags.begin(), v.drags.end(), [&](int x) { return x <= d; })) /
                        std::max<size_t>(1, v.drags.size()));
        }
        s.push_back(e);
      }
      plot_png(o->plot_drags, s, {"Simulated posing: targets reached within N drags", "drags", "fraction of targets"});
    }
    if (!o->json.empty()) write_file_atomic(o->json, study_json(vs));
  });
}

}  // namespace mien::cli

namespace mien::cli {

void register_probes(CLI::App& app) {
  // One line in 'mien --help''s list; the detail is the footer of 'mien probes --help'.
  auto* c = app.add_subcommand(
      "probes", "Deliberate one-region edits (brows, mouth corners, jaw, lids, lips) scored on the solved face");
  c->footer(
      "The edits: each brow up/down, each mouth corner up/out/down, the jaw by the lower lip, each upper lid\n"
      "onto the lower, lips pressed, pucker, and the studio's one-point drags (one brow point up, one outer\n"
      "corner up and out, each side; with Symmetric on, both outer corners up and out, both lids' middle\n"
      "points 85% down); from the neutral portrait and from held-out real frames (database from the other\n"
      "takes), propagation off and on.\n"
      "Per probe: the linear model's share (the weight the intended kit shapes alone need to put the moved\n"
      "points where they were dragged, bounded least squares, no prior), the largest rise of an intended\n"
      "shape on the moved side, of the same shapes on the other side, and the largest change of a shape in\n"
      "an unrelated region or of an unwanted one (the smile's mouthPucker, the lids' eyeLookDown).\n"
      "ok = moved >= 0.9 share, other <= 0.5 moved, unrelated <= 0.15.");
  struct Opts {
    std::string data = default_data_dir();
    std::string solver = "refine", markdown, json, scope, failures;
    int frames = 20, held_out = -1, one_sided = -1, link = 0, bounded = 1, local_frames = 0;
    double prop_prior = -1, prop_noise = -1, local_link_hold = PropagationOptions{}.local_link_hold;
    double local_other_side = PropagationOptions{}.local_other_side;
    RefineOptions ro;
  };
  auto o = std::make_shared<Opts>();
  data_folder(c->add_option("--data", o->data, "data folder")->capture_default_str());
  c->add_option("--frames", o->frames, "held-out frames per probe (spread over the take; 0: neutral only)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--held-out", o->held_out, "index of the held-out take in name order (-1: the last)")->capture_default_str();
  c->add_option("--solver", o->solver, "paper or refine")->capture_default_str();
  c->add_option("--scope", o->scope, "propagation scope: region, half or face (default: the database's)");
  c->add_option("--link-lips", o->link, "propagation, region scope: a move in one lip re-fits both (0/1)")->capture_default_str();
  c->add_option("--one-sided", o->one_sided, "propagation: a move on one side holds the other side (0/1; default: the database's)");
  c->add_option("--prop-prior", o->prop_prior, "propagation: scale of each node's coefficient prior (default: the database's)");
  c->add_option("--prop-drag-noise", o->prop_noise, "propagation: floor of each node's prior, mm (a drag's precision; default: none)");
  c->add_option("--prop-bounded", o->bounded, "propagation: each node's coefficients stay within the data's captured extent (0/1)")
      ->capture_default_str();
  c->add_option("--placed-weight", o->ro.placed_weight, "refine: weight of the dragged points in the fit")
      ->capture_default_str();
  c->add_option("--placed-prior", o->ro.placed_prior, "refine: prior scale of the weights that move dragged points")
      ->capture_default_str();
  c->add_option("--stale-weight", o->ro.stale_weight,
                "refine, propagation off: weight of the undragged points of a dragged region in the fit")
      ->capture_default_str();
  c->add_option("--predicted-weight", o->ro.predicted_weight,
                "refine, propagation on: weight of the points propagation moved in the fit")
      ->capture_default_str();
  c->add_option("--follow-past-data", o->ro.follow_past_data, "refine: relax the prior past the data (0/1)")
      ->capture_default_str();
  c->add_option("--local-prior", o->ro.local_prior, "refine: each weight takes its prior from the frames nearest on the part it moves (0/1)")
      ->capture_default_str();
  c->add_option("--reach-gain", o->ro.reach_gain, "refine: a weight is the edit's own in proportion to this x its motion share on dragged points")
      ->capture_default_str();
  c->add_option("--gaze-conjugate", o->ro.gaze_conjugate, "refine: penalty on the two eyes looking up/down apart (edits)")
      ->capture_default_str();
  c->add_option("--antagonist-weight", o->ro.antagonist_weight,
                "refine: penalty on antagonist shapes working together in an edit (mouthSmile x mouthFrown on each\n"
                "side, mouthLeft x mouthRight, browDown x browOuterUp on each side); 0 = off")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--prop-local", o->local_frames,
                "propagation on predicts the points it moves from the local Gaussian of this many database frames\n"
                "nearest on the fixed points (the studio's Similar: " + std::to_string(kLocalFrames) + "), not the hierarchy's PCA (0: the hierarchy)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--local-link-hold", o->local_link_hold,
                "with --prop-local, region scope: weight of a linked lip's free points, where they are, in the search "
                "for similar frames (0: the fixed points only)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--local-other-side", o->local_other_side,
                "with --prop-local: weight of a one-sided move's other side (held) in the search for similar "
                "frames and their regression (1: as every fixed point; 0: the move's own side and the midline only)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--rest-in-prior", o->ro.rest_in_prior,
                "refine: the kit's rest pose is a candidate of the prior where the edit has not touched (0/1)")
      ->capture_default_str();
  c->add_option("--unseen-weight", o->ro.unseen_weight,
                "refine: penalty on jawOpen and mouthClose (and each side's mouthSmile with mouthPucker or mouthFunnel) working together\n"
                "in an edit whose placed or predicted points do not see their joint motion (they cancel on the lips and\n"
                "drop the undrawn chin; they cancel sideways and lift the corners); 0 = off")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--unseen-jaw-predicted", o->ro.unseen_jaw_predicted,
                "refine: how much a point propagation moved counts toward seeing the jawOpen x mouthClose pair\n"
                "(placed points: 1; 1 = Session 20's rule)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--unreached-floor", o->ro.unreached_floor,
                "refine, propagation off: the least prior precision of a weight the drag does not reach (in units of the\n"
                "prior's mean precision; 0 = off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--unreached-local-prior", o->ro.unreached_local_prior,
                "refine, propagation off: a weight the drag does not reach takes its local prior from its region's untouched points (0/1)")
      ->capture_default_str();
  output(c->add_option("--markdown", o->markdown, "also write the table to a file"));
  output(c->add_option("--json", o->json, "also write every row as JSON"));
  output(c->add_option("--failures", o->failures,
                       "also write every failing held-out trial (frame, scores, which clause fails) as a markdown table"));
  implicit_paths(c, [](std::vector<NamedPath>& in, std::vector<NamedPath>&) { default_layout_inputs(in, "", ""); });
  c->callback([o] {
    const FaceKit kit = load_kit(o->data);
    const Layout m = marker_layout(), p = portrait_layout();
    const MotionFrames frames = frames_of_takes(kit, m, p, default_takes(o->data));
    const int T = static_cast<int>(frames.take_names.size());
    if (T < 2) throw InvalidInput(o->data + ": probes need at least 2 takes (one is held out)");
    if (o->local_frames == 1) throw InvalidInput("--prop-local: needs at least 2 frames (0: off)");
    const int t = o->held_out < 0 ? T - 1 : o->held_out;
    if (t >= T) throw InvalidInput("--held-out: only " + std::to_string(T) + " takes");
    std::cerr << "  database without " << frames.take_names[t] << "\n";
    Database db = build_database(kit, m, p, frames.select_take(t, false));
    if (!o->scope.empty()) db.propagation.options.scope = parse_scope(o->scope);
    if (o->one_sided >= 0) db.propagation.options.one_sided = o->one_sided;
    db.propagation.options.link_leaves = o->link != 0;
    if (o->prop_prior >= 0) db.propagation.options.prior = o->prop_prior;
    if (o->prop_noise >= 0) db.propagation.options.drag_noise_cm = o->prop_noise / 10;
    db.propagation.options.local_link_hold = o->local_link_hold;
    db.propagation.options.local_other_side = o->local_other_side;
    db.propagation.options.bounded = o->bounded != 0;
    const PortraitSolver solver(db, kit, parse_solver(o->solver), o->ro);
    ProbeOptions po;
    po.frames = o->frames;
    const ProbeEdit edit = [&](const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                               const std::vector<int>& moved, bool prop) {
      if (!prop) return move_points(from, to, moved);
      if (o->local_frames > 0)
        return db.propagation.propagate_local(db.frames.portraits, o->local_frames, kLocalNoiseCm, from, to, moved);
      return db.propagation.propagate(from, to, moved);
    };
    const ProbeSolve solve = [&](const Eigen::RowVectorXd& q, const std::vector<int>& placed,
                               const std::vector<int>& stale, const std::vector<int>& predicted) {
      return Eigen::VectorXd(solver.solve(q, placed, stale, predicted).expression.transpose());
    };
    const auto rows = run_probes(default_probes(db.portrait_layout, kit), db, kit, frames.select_take(t, true), po,
                                 edit, solve);
    const std::string md = probes_markdown(rows);
    std::printf("%s", md.c_str());
    if (!o->markdown.empty()) write_file_atomic(o->markdown, md);
    if (!o->failures.empty()) write_file_atomic(o->failures, probe_failed_trials_markdown(rows));
    if (!o->json.empty()) {
      nlohmann::json j = nlohmann::json::array();
      for (const auto& r : rows)
        j.push_back({{"probe", r.probe}, {"propagation", r.propagation},
                     {"neutral", {{"share", r.neutral.share}, {"moved", r.neutral.moved}, {"other", r.neutral.other},
                                  {"unrelated", r.neutral.unrelated}, {"unrelated_shape", r.neutral.unrelated_name},
                                  {"ok", r.neutral.ok}}},
                     {"held_out", {{"frames", r.frames}, {"ok", r.frames_ok}, {"share", r.share_mean},
                                   {"moved", r.moved_mean}, {"other", r.other_mean}, {"unrelated", r.unrelated_mean}}}});
      write_file_atomic(o->json, j.dump(2) + "\n");
    }
  });
}

}  // namespace mien::cli
