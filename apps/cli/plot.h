#pragma once
// Line plots as PNG through gnuplot (Debian's gnuplot-nox), for the figures in docs/.
#include <string>
#include <vector>

namespace mien::cli {

struct Series {
  std::string name;
  std::vector<double> x, y;
};

struct PlotOptions {
  std::string title, xlabel, ylabel;
  bool logx = false, logy = false;
  double xmax = 0;  ///< 0: automatic.
  std::string key = "bottom right";  ///< gnuplot legend position.
};

/// Writes a PNG line plot of the series to `png` (atomically). Throws IoError if gnuplot is
/// missing or fails.
void plot_png(const std::string& png, const std::vector<Series>& series, const PlotOptions& opt);

}  // namespace mien::cli
