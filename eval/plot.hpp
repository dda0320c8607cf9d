#pragma once
// Line plots drawn with OpenCV (axes, ticks, grid, legend), for learning curves: no
// plotting library needed, the same bytes for the same numbers.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace raygate::eval {

struct Series {
  std::string label;      // legend entry, e.g. "DAgger GA easy"
  std::vector<double> x;  // same length as y
  std::vector<double> y;
  // Palette colour and marker shape (circle, square, triangle); -1: the series' position.
  // Lets a grid of curves say one thing by colour and another by shape.
  int colour = -1;
  int marker = -1;
  // A band around y, shaded in the series' colour (e.g. the range over seeds): as long as y,
  // or empty for none.
  std::vector<double> low{}, high{};
};

struct PlotOptions {
  std::string title;
  std::string x_label = "round";
  std::string y_label = "MT accuracy";
  int width = 900, height = 560;
  // The y range; when y_min == y_max it is taken from the data.
  double y_min = 0, y_max = 1;
  bool integer_x = true;  // ticks on whole numbers only (rounds)
};

// The plot as a BGR image (options.height x options.width). Throws std::invalid_argument
// for a series whose x and y lengths differ, or whose band is neither empty nor as long as y.
cv::Mat plot_lines(const std::vector<Series>& series, const PlotOptions& options);

// Writes plot_lines(...) as PNG to path; throws std::runtime_error naming the path if the
// write fails.
void write_plot(const std::string& path, const std::vector<Series>& series, const PlotOptions& options);

// Tick positions covering [lo, hi] at a "nice" step (1, 2 or 5 times a power of ten),
// about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target);

}  // namespace raygate::eval
