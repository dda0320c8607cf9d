// Line plots with OpenCV drawing: a frame, nice ticks with labels and a light grid, one
// polyline with markers per series, and a legend box right of the plot.
#include "eval/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "eval/image_file.hpp"

namespace raygate::eval {
namespace {

// Tableau's ten colours, as BGR.
const cv::Scalar kPalette[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},
                               {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {127, 127, 127},
                               {34, 189, 188},  {207, 190, 23}};
const cv::Scalar kInk{40, 40, 40};
const cv::Scalar kGrid{225, 225, 225};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

std::string tick_label(double v, double step) {
  char buf[32];
  int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void put_centered(cv::Mat& img, const std::string& text, cv::Point center, double scale, int thick) {
  int base = 0;
  cv::Size sz = cv::getTextSize(text, kFont, scale, thick, &base);
  cv::putText(img, text, {center.x - sz.width / 2, center.y + sz.height / 2}, kFont, scale, kInk,
              thick, cv::LINE_AA);
}

void draw_marker(cv::Mat& img, cv::Point p, int shape, const cv::Scalar& colour) {
  switch (shape % 3) {
    case 0: cv::circle(img, p, 5, colour, cv::FILLED, cv::LINE_AA); break;
    case 1: cv::rectangle(img, {p.x - 4, p.y - 4}, {p.x + 4, p.y + 4}, colour, cv::FILLED); break;
    default: {
      std::vector<cv::Point> tri{{p.x, p.y - 6}, {p.x - 5, p.y + 4}, {p.x + 5, p.y + 4}};
      cv::fillConvexPoly(img, tri, colour, cv::LINE_AA);
    }
  }
}

const cv::Scalar& colour_of(const Series& s, size_t k) {
  return kPalette[(s.colour >= 0 ? static_cast<size_t>(s.colour) : k) % 10];
}

int marker_of(const Series& s, size_t k) { return s.marker >= 0 ? s.marker : static_cast<int>(k / 10 + k); }

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(hi > lo)) return {lo};
  double raw = (hi - lo) / std::max(1, target);
  double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + step * 1e-9; t += step)
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  return ticks;
}

cv::Mat plot_lines(const std::vector<Series>& series, const PlotOptions& o) {
  for (const Series& s : series)
    if (s.x.size() != s.y.size())
      throw std::invalid_argument("plot series '" + s.label + "' has " + std::to_string(s.x.size()) +
                                  " x values but " + std::to_string(s.y.size()) + " y values");
  for (const Series& s : series)
    if (!(s.low.empty() && s.high.empty()) && (s.low.size() != s.y.size() || s.high.size() != s.y.size()))
      throw std::invalid_argument("plot series '" + s.label + "' has a band of " + std::to_string(s.low.size()) +
                                  " low and " + std::to_string(s.high.size()) + " high values for " +
                                  std::to_string(s.y.size()) + " y values");
  cv::Mat img(o.height, o.width, CV_8UC3, cv::Scalar(255, 255, 255));

  // Data ranges.
  double x_lo = 0, x_hi = 1, y_lo = o.y_min, y_hi = o.y_max;
  bool any = false;
  double dy_lo = 0, dy_hi = 0;
  for (const Series& s : series)
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!any) x_lo = x_hi = s.x[i], dy_lo = dy_hi = s.y[i];
      any = true;
      x_lo = std::min(x_lo, s.x[i]), x_hi = std::max(x_hi, s.x[i]);
      dy_lo = std::min(dy_lo, s.y[i]), dy_hi = std::max(dy_hi, s.y[i]);
      if (!s.low.empty()) dy_lo = std::min(dy_lo, s.low[i]), dy_hi = std::max(dy_hi, s.high[i]);
    }
  if (x_hi - x_lo < 1e-12) x_lo -= 0.5, x_hi += 0.5;
  if (!(y_hi > y_lo)) {
    y_lo = any ? dy_lo : 0, y_hi = any ? dy_hi : 1;
    if (y_hi - y_lo < 1e-12) y_lo -= 0.5, y_hi += 0.5;
  }
  // A little margin so markers at the ends are not cut by the frame.
  double x_pad = 0.04 * (x_hi - x_lo), y_pad = 0.03 * (y_hi - y_lo);
  double X0 = x_lo - x_pad, X1 = x_hi + x_pad, Y0 = y_lo - y_pad, Y1 = y_hi + y_pad;

  // The legend sits right of the plot area, so it never hides a line.
  int legend_text_w = 0;
  for (const Series& s : series) {
    int base = 0;
    legend_text_w = std::max(legend_text_w, cv::getTextSize(s.label, kFont, 0.5, 1, &base).width);
  }
  const int legend_w = series.empty() ? 0 : legend_text_w + 56;
  const int left = 80, right = series.empty() ? 24 : legend_w + 34, top = o.title.empty() ? 24 : 56, bottom = 64;
  const cv::Rect area(left, top, o.width - left - right, o.height - top - bottom);
  auto px = [&](double x) { return area.x + static_cast<int>(std::lround((x - X0) / (X1 - X0) * area.width)); };
  auto py = [&](double y) {
    return area.y + area.height - static_cast<int>(std::lround((y - Y0) / (Y1 - Y0) * area.height));
  };

  // Grid and ticks.
  std::vector<double> yt = nice_ticks(y_lo, y_hi, 5);
  double y_step = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double t : yt) {
    int y = py(t);
    cv::line(img, {area.x, y}, {area.x + area.width, y}, kGrid, 1);
    cv::line(img, {area.x - 6, y}, {area.x, y}, kInk, 1);
    std::string label = tick_label(t, y_step);
    int base = 0;
    cv::Size sz = cv::getTextSize(label, kFont, 0.5, 1, &base);
    cv::putText(img, label, {area.x - 10 - sz.width, y + sz.height / 2}, kFont, 0.5, kInk, 1, cv::LINE_AA);
  }
  std::vector<double> xt = nice_ticks(x_lo, x_hi, 8);
  if (o.integer_x) {
    std::vector<double> whole;
    for (double t : xt)
      if (std::abs(t - std::round(t)) < 1e-9) whole.push_back(std::round(t));
    if (whole.empty()) whole.push_back(std::round(x_lo));
    xt = whole;
  }
  double x_step = xt.size() > 1 ? xt[1] - xt[0] : 1;
  for (double t : xt) {
    int x = px(t);
    cv::line(img, {x, area.y}, {x, area.y + area.height}, kGrid, 1);
    cv::line(img, {x, area.y + area.height}, {x, area.y + area.height + 6}, kInk, 1);
    put_centered(img, tick_label(t, x_step), {x, area.y + area.height + 18}, 0.5, 1);
  }
  cv::rectangle(img, area, kInk, 1);

  // Labels.
  if (!o.title.empty()) put_centered(img, o.title, {o.width / 2, 26}, 0.7, 2);
  put_centered(img, o.x_label, {area.x + area.width / 2, o.height - 18}, 0.55, 1);
  {  // The y label, rotated: drawn on its own canvas, then turned 90 degrees.
    int base = 0;
    cv::Size sz = cv::getTextSize(o.y_label, kFont, 0.55, 1, &base);
    cv::Mat label(sz.height + base + 6, sz.width + 6, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label, o.y_label, {3, sz.height + 3}, kFont, 0.55, kInk, 1, cv::LINE_AA);
    cv::Mat turned;
    cv::rotate(label, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
    int cx = 8, cy = area.y + area.height / 2 - turned.rows / 2;
    if (cy >= 0 && cy + turned.rows <= img.rows && cx + turned.cols <= img.cols)
      turned.copyTo(img(cv::Rect(cx, cy, turned.cols, turned.rows)));
  }

  // Series, clipped to the plot area: the bands first, shaded, so every line stays on top.
  cv::Mat plot = img(area);
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    if (s.low.empty()) continue;
    std::vector<cv::Point> outline;
    for (size_t i = 0; i < s.x.size(); ++i) outline.push_back({px(s.x[i]) - area.x, py(s.high[i]) - area.y});
    for (size_t i = s.x.size(); i-- > 0;) outline.push_back({px(s.x[i]) - area.x, py(s.low[i]) - area.y});
    cv::Mat shade = plot.clone();
    cv::fillPoly(shade, std::vector<std::vector<cv::Point>>{outline}, colour_of(s, k), cv::LINE_AA);
    cv::addWeighted(shade, 0.2, plot, 0.8, 0, plot);
  }
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const cv::Scalar& colour = colour_of(s, k);
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < s.x.size(); ++i)
      pts.push_back({px(s.x[i]) - area.x, py(s.y[i]) - area.y});
    if (pts.size() > 1) cv::polylines(plot, pts, false, colour, 2, cv::LINE_AA);
    for (const cv::Point& p : pts) draw_marker(plot, p, marker_of(s, k), colour);
  }

  // Legend, right of the plot area, top aligned.
  if (!series.empty()) {
    const int row = 22, box_h = row * static_cast<int>(series.size()) + 10;
    cv::Rect box(area.x + area.width + 16, area.y, legend_w, box_h);
    box &= cv::Rect(0, 0, img.cols, img.rows);
    cv::rectangle(img, box, kInk, 1);
    for (size_t k = 0; k < series.size(); ++k) {
      int y = box.y + 5 + row * static_cast<int>(k) + row / 2;
      const cv::Scalar& colour = colour_of(series[k], k);
      cv::line(img, {box.x + 8, y}, {box.x + 36, y}, colour, 2, cv::LINE_AA);
      draw_marker(img, {box.x + 22, y}, marker_of(series[k], k), colour);
      cv::putText(img, series[k].label, {box.x + 44, y + 5}, kFont, 0.5, kInk, 1, cv::LINE_AA);
    }
  }
  return img;
}

void write_plot(const std::string& path, const std::vector<Series>& series, const PlotOptions& options) {
  write_image(path, plot_lines(series, options));
}

}  // namespace raygate::eval
