#include "generator/map_view.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "generator/sprites.hpp"

namespace raygate {
namespace {

constexpr double kPi = 3.14159265358979323846;
const cv::Scalar kBackground(24, 24, 26);
const cv::Scalar kFloor(58, 62, 66);
const cv::Scalar kGrid(70, 75, 80);
const cv::Scalar kWall(170, 176, 180);
const cv::Scalar kGold(40, 200, 255);
const cv::Scalar kText(235, 235, 235);

// World (x right, y up) to image pixels.
struct Frame2D {
  double margin, scale, size;
  cv::Point2d operator()(double x, double y) const { return {margin + x * scale, size - margin - y * scale}; }
};

cv::Point pt(cv::Point2d p) { return {static_cast<int>(std::lround(p.x * 16)), static_cast<int>(std::lround(p.y * 16))}; }
constexpr int kShift = 4;  // sub-pixel bits for the anti-aliased drawing calls

cv::Scalar bgr(Colour c) {
  const auto rgb = object_rgb(c);
  return cv::Scalar(rgb[2], rgb[1], rgb[0]);
}

// Where a ray from (x, y) at `angle` leaves the room.
cv::Point2d wall_hit(double S, double x, double y, double angle) {
  const double rx = std::cos(angle), ry = std::sin(angle);
  const double tx = rx > 1e-12 ? (S - x) / rx : rx < -1e-12 ? -x / rx : 1e30;
  const double ty = ry > 1e-12 ? (S - y) / ry : ry < -1e-12 ? -y / ry : 1e30;
  const double t = std::max(0.0, std::min(tx, ty));
  return {x + t * rx, y + t * ry};
}

void symbol(cv::Mat& img, ObjectType type, cv::Point2d c, double r, const cv::Scalar& colour) {
  std::vector<cv::Point2d> poly;
  switch (type) {
    case ObjectType::Torch:
      poly = {{c.x, c.y - r}, {c.x + r * 0.9, c.y + r * 0.75}, {c.x - r * 0.9, c.y + r * 0.75}};
      break;
    case ObjectType::Pillar:
      poly = {{c.x - r * 0.8, c.y - r * 0.8}, {c.x + r * 0.8, c.y - r * 0.8}, {c.x + r * 0.8, c.y + r * 0.8}, {c.x - r * 0.8, c.y + r * 0.8}};
      break;
    case ObjectType::Keycard:
      poly = {{c.x - r, c.y - r * 0.5}, {c.x + r, c.y - r * 0.5}, {c.x + r, c.y + r * 0.5}, {c.x - r, c.y + r * 0.5}};
      break;
    case ObjectType::Skullkey:
      poly = {{c.x, c.y - r}, {c.x + r, c.y}, {c.x, c.y + r}, {c.x - r, c.y}};
      break;
    case ObjectType::Armor:
      poly = {{c.x - r, c.y - r * 0.7}, {c.x + r, c.y - r * 0.7}, {c.x + r * 0.8, c.y + r * 0.3}, {c.x, c.y + r}, {c.x - r * 0.8, c.y + r * 0.3}};
      break;
  }
  std::vector<cv::Point> ipoly;
  for (const auto& p : poly) ipoly.push_back(pt(p));
  cv::fillPoly(img, std::vector<std::vector<cv::Point>>{ipoly}, colour, cv::LINE_AA, kShift);
  cv::polylines(img, std::vector<std::vector<cv::Point>>{ipoly}, true, cv::Scalar(15, 15, 15), 1, cv::LINE_AA, kShift);
}

double overlap(const cv::Rect2d& a, const cv::Rect2d& b) { return (a & b).area(); }

}  // namespace

cv::Mat draw_map(const EnvConfig& config, const Episode& episode, const Pose& pose,
                 const std::vector<Pose>* trajectory, int size_px, const Catalog& catalog) {
  if (size_px < 64) throw std::invalid_argument("map size must be at least 64 pixels, got " + std::to_string(size_px));
  const double S = config.room_size, size = size_px;
  const double margin = std::round(size * 0.035);
  const Frame2D w2i{margin, (size - 2 * margin) / S, size};
  cv::Mat img(size_px, size_px, CV_8UC3, kBackground);
  const double font = std::max(0.3, size / 1300.0);
  const int thin = std::max(1, static_cast<int>(size / 500));

  // Floor, a grid every 32 units, walls.
  cv::rectangle(img, pt(w2i(0, S)), pt(w2i(S, 0)), kFloor, cv::FILLED, cv::LINE_AA, kShift);
  for (double g = 32; g < S; g += 32) {
    cv::line(img, pt(w2i(g, 0)), pt(w2i(g, S)), kGrid, 1, cv::LINE_AA, kShift);
    cv::line(img, pt(w2i(0, g)), pt(w2i(S, g)), kGrid, 1, cv::LINE_AA, kShift);
  }
  cv::rectangle(img, pt(w2i(0, S)), pt(w2i(S, 0)), kWall, std::max(2, thin * 3), cv::LINE_AA, kShift);

  // Field of view: a translucent wedge to the walls.
  {
    cv::Mat overlay = img.clone();
    std::vector<cv::Point> wedge{pt(w2i(pose.x, pose.y))};
    const double half = config.fov_degrees * kPi / 360;
    for (int i = 0; i <= 48; ++i) {
      const cv::Point2d h = wall_hit(S, pose.x, pose.y, pose.heading + half - 2 * half * i / 48);
      wedge.push_back(pt(w2i(h.x, h.y)));
    }
    cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{wedge}, cv::Scalar(150, 220, 240), cv::LINE_AA, kShift);
    cv::addWeighted(overlay, 0.22, img, 0.78, 0, img);
    cv::polylines(img, std::vector<std::vector<cv::Point>>{{wedge.front(), wedge[1]}}, false, cv::Scalar(140, 200, 220), 1, cv::LINE_AA, kShift);
    cv::polylines(img, std::vector<std::vector<cv::Point>>{{wedge.front(), wedge.back()}}, false, cv::Scalar(140, 200, 220), 1, cv::LINE_AA, kShift);
  }

  // Objects: reach circle, symbol, target ring.
  const double r_sym = std::max(5.0, 9.0 * w2i.scale);
  for (int slot = 0; slot < kObjectsPerEpisode; ++slot) {
    const Placement& p = episode.objects[slot];
    const ObjectKind& k = catalog.object(p.object_id);
    const cv::Point2d c = w2i(p.x, p.y);
    cv::circle(img, pt(c), static_cast<int>(config.reach_radius * w2i.scale * 16), cv::Scalar(95, 100, 105), 1, cv::LINE_AA, kShift);
    if (slot == episode.target_slot)
      cv::circle(img, pt(c), static_cast<int>((r_sym + 4 * thin) * 16), kGold, 2 * thin, cv::LINE_AA, kShift);
    symbol(img, k.type, c, r_sym, bgr(k.colour));
  }

  // Trajectory.
  if (trajectory && !trajectory->empty()) {
    std::vector<cv::Point> path;
    for (const Pose& q : *trajectory) path.push_back(pt(w2i(q.x, q.y)));
    cv::polylines(img, std::vector<std::vector<cv::Point>>{path}, false, cv::Scalar(255, 200, 80), 2 * thin, cv::LINE_AA, kShift);
    for (const auto& q : path) cv::circle(img, q, 3 * thin * 16, cv::Scalar(255, 220, 140), cv::FILLED, cv::LINE_AA, kShift);
  }

  // Agent: disc and heading arrow.
  {
    const cv::Point2d a = w2i(pose.x, pose.y);
    const double len = 26 * w2i.scale;
    const cv::Point2d tip = w2i(pose.x + len / w2i.scale * std::cos(pose.heading), pose.y + len / w2i.scale * std::sin(pose.heading));
    cv::arrowedLine(img, pt(a), pt(tip), cv::Scalar(255, 255, 255), 2 * thin, cv::LINE_AA, kShift, 0.35);
    cv::circle(img, pt(a), static_cast<int>(std::max(4.0, 7 * w2i.scale) * 16), cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(img, pt(a), static_cast<int>(std::max(4.0, 7 * w2i.scale) * 16), cv::Scalar(30, 30, 30), 1, cv::LINE_AA, kShift);
  }

  // Labels last, each placed where it overlaps the least of what is already labelled.
  std::vector<cv::Rect2d> taken;
  for (int slot = 0; slot < kObjectsPerEpisode; ++slot) {
    const cv::Point2d c = w2i(episode.objects[slot].x, episode.objects[slot].y);
    taken.emplace_back(c.x - r_sym, c.y - r_sym, 2 * r_sym, 2 * r_sym);
  }
  taken.emplace_back(w2i(pose.x, pose.y) - cv::Point2d(8, 8), cv::Size2d(16, 16));
  for (int slot = 0; slot < kObjectsPerEpisode; ++slot) {
    const Placement& p = episode.objects[slot];
    const ObjectKind& k = catalog.object(p.object_id);
    const bool target = slot == episode.target_slot;
    const std::string text = target ? k.name + " (target)" : k.name;
    int base = 0;
    const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, 1, &base);
    const cv::Point2d c = w2i(p.x, p.y);
    const double gap = r_sym + 5;
    const cv::Point2d candidates[] = {{c.x + gap, c.y + ts.height / 2.0}, {c.x - gap - ts.width, c.y + ts.height / 2.0},
                                      {c.x - ts.width / 2.0, c.y - gap}, {c.x - ts.width / 2.0, c.y + gap + ts.height}};
    double best = 1e30;
    cv::Point2d at = candidates[0];
    for (const auto& cand : candidates) {
      const cv::Rect2d box(cand.x - 2, cand.y - ts.height - 2, ts.width + 4, ts.height + base + 4);
      double cost = 0;
      for (const auto& t : taken) cost += overlap(box, t);
      // Leaving the image costs more than overlapping.
      const cv::Rect2d inside = box & cv::Rect2d(0, 0, size, size);
      cost += 4 * (box.area() - inside.area());
      if (cost < best - 1e-9) {
        best = cost;
        at = cand;
      }
    }
    const cv::Rect2d box(at.x - 2, at.y - ts.height - 2, ts.width + 4, ts.height + base + 4);
    taken.push_back(box);
    cv::Mat roi = img(cv::Rect(box) & cv::Rect(0, 0, size_px, size_px));
    roi = roi * 0.45;  // darken behind the text so it reads on any background
    const cv::Point org(static_cast<int>(at.x), static_cast<int>(at.y));
    cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, font, target ? kGold : kText, 1, cv::LINE_AA);
  }
  return img;
}

cv::Mat frame_to_bgr(const uint8_t* rgb, int width, int height) {
  cv::Mat view(height, width, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::Mat out;
  cv::cvtColor(view, out, cv::COLOR_RGB2BGR);
  return out;
}

cv::Mat side_by_side(const cv::Mat& frame_bgr, const cv::Mat& map_bgr) {
  const int factor = std::max(1, map_bgr.rows / std::max(1, frame_bgr.rows));
  cv::Mat big;
  cv::resize(frame_bgr, big, cv::Size(frame_bgr.cols * factor, frame_bgr.rows * factor), 0, 0, cv::INTER_NEAREST);
  const int gap = 8, h = std::max(big.rows, map_bgr.rows);
  cv::Mat out(h, big.cols + gap + map_bgr.cols, CV_8UC3, kBackground);
  big.copyTo(out(cv::Rect(0, (h - big.rows) / 2, big.cols, big.rows)));
  map_bgr.copyTo(out(cv::Rect(big.cols + gap, (h - map_bgr.rows) / 2, map_bgr.cols, map_bgr.rows)));
  return out;
}

cv::Mat with_caption(const cv::Mat& image, const std::string& text) {
  const int bar = std::max(24, image.rows / 14);
  double font = bar / 40.0;
  int base = 0;
  cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, 1, &base);
  if (ts.width > image.cols - 16) {
    font *= (image.cols - 16.0) / ts.width;
    ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, 1, &base);
  }
  cv::Mat out(image.rows + bar, image.cols, CV_8UC3, kBackground);
  image.copyTo(out(cv::Rect(0, 0, image.cols, image.rows)));
  cv::putText(out, text, cv::Point(8, image.rows + (bar + ts.height) / 2), cv::FONT_HERSHEY_SIMPLEX, font, kText,
              std::max(1, static_cast<int>(font * 1.6)), cv::LINE_AA);
  return out;
}

}  // namespace raygate
