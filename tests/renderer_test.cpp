// The raycaster: frame size and determinism, every kernel set draws the same bytes, sprite
// sizes follow the catalog's size order, shapes and colours are distinct, depth tests, the
// camera turns, the map view, and the `raygate render` command end to end.
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "generator/map_view.hpp"
#include "generator/random.hpp"
#include "generator/render_kernels.hpp"
#include "generator/renderer.hpp"
#include "generator/seeds.hpp"
#include "generator/sprites.hpp"
#include "generator/world.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Frame = std::vector<uint8_t>;

Frame render(const Renderer& r, const Episode& e, const Pose& p) {
  Frame f(r.frame_bytes());
  r.render(e, p, f.data());
  return f;
}

// The agent at (100, 192) facing +x; every object slot behind it (never drawn) unless placed.
const Pose kPose{100, 192, 0};
Episode empty_scene() {
  Episode e;
  for (int i = 0; i < kObjectsPerEpisode; ++i) e.objects[i] = {0, 40.0, 120.0 + 30 * i};
  return e;
}
Episode lone(int object_id, double x, double y) {
  Episode e = empty_scene();
  e.objects[0] = {object_id, x, y};
  return e;
}

// Pixels that differ between two frames, as a mask (height x width).
std::vector<uint8_t> changed(const Frame& a, const Frame& b, int w, int h) {
  std::vector<uint8_t> m(static_cast<size_t>(w) * h);
  for (size_t i = 0; i < m.size(); ++i)
    m[i] = a[3 * i] != b[3 * i] || a[3 * i + 1] != b[3 * i + 1] || a[3 * i + 2] != b[3 * i + 2];
  return m;
}
int count(const std::vector<uint8_t>& m) { return static_cast<int>(std::count(m.begin(), m.end(), 1)); }

struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  int rows() const { return y1 - y0 + 1; }
  int cols() const { return x1 - x0 + 1; }
};
Box box_of(const std::vector<uint8_t>& m, int w, int h) {
  Box b;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (m[static_cast<size_t>(y) * w + x]) {
        b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x);
        b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
      }
  return b;
}

TEST(Renderer, FrameSizeAndEveryByteWritten) {
  for (auto [w, h] : {std::pair{300, 168}, std::pair{97, 61}, std::pair{640, 360}}) {
    EnvConfig c;
    c.width = w;
    c.height = h;
    const Renderer r(c);
    EXPECT_EQ(r.width(), w);
    EXPECT_EQ(r.height(), h);
    ASSERT_EQ(r.frame_bytes(), static_cast<size_t>(w) * h * 3);
    const Episode e = make_episode(c, Mode::Easy, Split::Train, episode_seed(SeedStream::Train, 5, 0));
    // One byte past the frame must survive; every byte of the frame must be written.
    Frame zeros(r.frame_bytes() + 1, 0x00), ones(r.frame_bytes() + 1, 0xFF);
    r.render(e, e.start, zeros.data());
    r.render(e, e.start, ones.data());
    EXPECT_EQ(zeros.back(), 0x00);
    EXPECT_EQ(ones.back(), 0xFF);
    zeros.pop_back();
    ones.pop_back();
    EXPECT_EQ(zeros, ones) << w << "x" << h;
  }
}

TEST(Renderer, DeterministicAcrossCallsRenderersAndThreads) {
  const EnvConfig c;
  const Renderer a(c), b(c);
  std::vector<std::pair<Episode, Pose>> views;
  for (int i = 0; i < 24; ++i) {
    Episode e = make_episode(c, static_cast<Mode>(i % 3), Split::Train, episode_seed(SeedStream::Train, 11, i));
    Pose p = e.start;
    p.heading = wrap_angle(p.heading + 0.37 * i);
    views.push_back({e, p});
  }
  std::vector<Frame> serial;
  for (const auto& [e, p] : views) {
    serial.push_back(render(a, e, p));
    EXPECT_EQ(serial.back(), render(a, e, p));
    EXPECT_EQ(serial.back(), render(b, e, p));
  }
  std::vector<Frame> parallel(views.size());
#pragma omp parallel for num_threads(2) schedule(dynamic, 1)
  for (int i = 0; i < static_cast<int>(views.size()); ++i) parallel[i] = render(a, views[i].first, views[i].second);
  EXPECT_EQ(serial, parallel);
}

// Views that reach every kernel path: every mode at its start pose and at random poses; each
// object alone, from just past the near plane (clipped on every side) to across the room;
// walls at grazing angles, axis-aligned headings, a corner, a wall underfoot and poses far
// outside the room.
std::vector<std::pair<Episode, Pose>> kernel_views(const EnvConfig& c) {
  std::vector<std::pair<Episode, Pose>> views;
  Random rng(3);
  for (int i = 0; i < 60; ++i) {
    const Episode e = make_episode(c, static_cast<Mode>(i % 3), Split::Train, episode_seed(SeedStream::Train, 2, i));
    views.push_back({e, i % 2 ? e.start : Pose{rng.uniform(20, 364), rng.uniform(20, 364), rng.uniform(-kPi, kPi)}});
  }
  for (int id = 0; id < static_cast<int>(Catalog::standard().objects().size()); ++id)
    for (double d : {1.2, 6.0, 40.0, 270.0}) views.push_back({lone(id, kPose.x + d, kPose.y + d / 3), kPose});
  const Episode e = make_episode(c, Mode::Hard, Split::Train, episode_seed(SeedStream::Train, 7, 0));
  const double S = c.room_size;
  for (const Pose& p : {Pose{S - 1, 20, kPi / 2 - 1e-9}, Pose{1, 300, -kPi / 2 + 1e-6}, Pose{20, 0.5, 1e-7},
                        Pose{192, 192, 0}, Pose{192, 192, kPi / 2}, Pose{192, 192, kPi}, Pose{0, 0, 0.3},
                        Pose{S, 100, kPi}, Pose{-1e7, 5e6, 1.0}, Pose{192, 192, 1e6}})
    views.push_back({e, p});
  return views;
}

TEST(Renderer, EveryKernelSetGivesThePlainSetsBytes) {
  const RenderKernels* plain = render_kernels_named("plain");
  ASSERT_NE(plain, nullptr);
  std::vector<const RenderKernels*> vector_sets;
  for (const char* name : {"avx2", "avx512"})
    if (const RenderKernels* k = render_kernels_named(name)) vector_sets.push_back(k);
  // Every machine raygate runs on has AVX2: a comparison with no vector set would prove nothing.
  ASSERT_FALSE(vector_sets.empty()) << "this CPU runs no vector kernel set";
  // 64 x 36 reaches the coarsest sprite levels (more than 2 texels per column: the gather path).
  for (auto [w, h] : {std::pair{300, 168}, std::pair{123, 77}, std::pair{64, 36}}) {
    EnvConfig c;
    c.width = w;
    c.height = h;
    const Renderer reference(c, *plain);
    const auto views = kernel_views(c);
    for (const RenderKernels* k : vector_sets) {
      const Renderer r(c, *k);
      ASSERT_STREQ(r.kernels().name, k->name);
      for (size_t i = 0; i < views.size(); ++i)
        ASSERT_EQ(render(r, views[i].first, views[i].second), render(reference, views[i].first, views[i].second))
            << k->name << " view " << i << " at " << w << "x" << h;
    }
  }
}

TEST(Renderer, TheKernelSetIsTheFastestTheCpuRunsOrTheNamedOne) {
  const RenderKernels* fastest = render_kernels_named("avx512");
  if (!fastest) fastest = render_kernels_named("avx2");
  if (!fastest) fastest = render_kernels_named("plain");
  const char* forced = std::getenv("RAYGATE_RENDER_KERNELS");
  EXPECT_EQ(&render_kernels(), forced && *forced ? render_kernels_named(forced) : fastest);
  EXPECT_EQ(&Renderer(EnvConfig{}).kernels(), &render_kernels());
  EXPECT_THROW(render_kernels_named("sse2"), std::invalid_argument);
  // Through the environment, in a fresh process: a clear one-line error for a name it does not know.
  const std::string command = "RAYGATE_RENDER_KERNELS=sse2 " + std::string(RAYGATE_BINARY) +
                              " render --mode easy --seed 1 --out /dev/null/x.png 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string said;
  for (int ch; (ch = std::fgetc(pipe)) != EOF;) said += static_cast<char>(ch);
  EXPECT_NE(pclose(pipe), 0);
  EXPECT_NE(said.find("RAYGATE_RENDER_KERNELS: unknown render kernel set 'sse2' (plain, avx2 or avx512)"),
            std::string::npos)
      << said;
  EXPECT_EQ(std::count(said.begin(), said.end(), '\n'), 1) << said;
}

// Each object alone, straight ahead at `distance` (easy mode's middle object is at 128).
std::vector<std::vector<uint8_t>> lone_masks(const EnvConfig& c, double distance) {
  const Renderer r(c);
  const Frame empty = render(r, empty_scene(), kPose);
  std::vector<std::vector<uint8_t>> masks;
  for (const auto& o : Catalog::standard().objects())
    masks.push_back(changed(render(r, lone(o.id, kPose.x + distance, kPose.y), kPose), empty, c.width, c.height));
  return masks;
}

TEST(Renderer, OnScreenSizesFollowTheCatalogSizeOrder) {
  // At 90 units (300 x 168) the pixel counts come close to the original's own numbers; the
  // order must hold at other distances and sizes too.
  const auto& objects = Catalog::standard().objects();
  for (auto [w, h, distance] : {std::tuple{300, 168, 90.0}, std::tuple{300, 168, 128.0}, std::tuple{600, 336, 128.0}}) {
    EnvConfig c;
    c.width = w;
    c.height = h;
    const auto masks = lone_masks(c, distance);
    std::vector<int> pixels;
    for (size_t i = 0; i < objects.size(); ++i) {
      pixels.push_back(count(masks[i]));
      EXPECT_GT(pixels.back(), 0) << objects[i].name << " is not drawn";
    }
    if (w == 300 && distance == 90.0) {
      for (size_t i = 0; i < objects.size(); ++i) {
        std::printf("  %-20s original %5.0f  ours %5d px\n", objects[i].name.c_str(), objects[i].size, pixels[i]);
        EXPECT_NEAR(pixels[i], objects[i].size, 0.15 * objects[i].size) << objects[i].name;
      }
    }
    for (size_t i = 0; i < objects.size(); ++i) {
      for (size_t j = 0; j < objects.size(); ++j) {
        if (objects[i].size > objects[j].size + kSizeThreshold) {
          EXPECT_GT(pixels[i], pixels[j]) << objects[i].name << " (" << objects[i].size << ") must look larger than "
                                          << objects[j].name << " (" << objects[j].size << ") at " << w << "x" << h
                                          << ", distance " << distance;
        }
      }
    }
  }
}

int id_of(const std::string& name) {
  for (const auto& o : Catalog::standard().objects())
    if (o.name == name) return o.id;
  ADD_FAILURE() << "no object " << name;
  return 0;
}

TEST(Renderer, TallIsClearlyTallerThanShort) {
  const EnvConfig c;
  const auto masks = lone_masks(c, 128);
  for (std::string colour : {"red", "green", "blue"})
    for (std::string type : {"torch", "pillar"}) {
      if (colour == "blue" && type == "pillar") continue;
      const Box tall = box_of(masks[id_of("tall " + colour + " " + type)], c.width, c.height);
      const Box shrt = box_of(masks[id_of("short " + colour + " " + type)], c.width, c.height);
      EXPECT_GE(tall.rows(), 1.4 * shrt.rows()) << colour << " " << type << ": " << tall.rows() << " vs " << shrt.rows();
    }
}

// The silhouette scaled into its bounding box on a 24 x 24 grid.
std::vector<uint8_t> normalised(const std::vector<uint8_t>& m, int w, int h) {
  const Box b = box_of(m, w, h);
  std::vector<uint8_t> g(24 * 24);
  for (int j = 0; j < 24; ++j)
    for (int i = 0; i < 24; ++i) {
      const int x = b.x0 + (2 * i + 1) * b.cols() / 48, y = b.y0 + (2 * j + 1) * b.rows() / 48;
      g[j * 24 + i] = m[static_cast<size_t>(y) * w + x];
    }
  return g;
}

TEST(Renderer, TheFiveTypesHaveDifferentShapes) {
  EnvConfig c;
  c.width = 600;  // larger, so that small objects have a resolvable outline
  c.height = 336;
  const auto masks = lone_masks(c, 96);
  const std::vector<std::string> kinds{"tall red torch", "tall red pillar", "red keycard", "red skullkey", "red armor"};
  for (size_t a = 0; a < kinds.size(); ++a)
    for (size_t b = a + 1; b < kinds.size(); ++b) {
      const auto& ma = masks[id_of(kinds[a])];
      const auto& mb = masks[id_of(kinds[b])];
      const Box ba = box_of(ma, c.width, c.height), bb = box_of(mb, c.width, c.height);
      const double aspect_a = double(ba.cols()) / ba.rows(), aspect_b = double(bb.cols()) / bb.rows();
      const auto na = normalised(ma, c.width, c.height), nb = normalised(mb, c.width, c.height);
      int both = 0, either = 0;
      for (size_t i = 0; i < na.size(); ++i) both += na[i] && nb[i], either += na[i] || nb[i];
      const double iou = double(both) / either;
      const double aspect_ratio = std::max(aspect_a, aspect_b) / std::min(aspect_a, aspect_b);
      // Different when the outlines (scaled to the same box) overlap little or the boxes differ.
      EXPECT_TRUE(iou < 0.8 || aspect_ratio > 1.35)
          << kinds[a] << " vs " << kinds[b] << ": IoU " << iou << ", aspect " << aspect_a << " vs " << aspect_b;
    }
  // And a few characteristic features: the torch's post is narrow beside its flame; the
  // keycard is wider than tall; the pillar is a column, taller than wide.
  const Box torch = box_of(masks[id_of("tall red torch")], c.width, c.height);
  const auto& tm = masks[id_of("tall red torch")];
  int post = 0, flame = 0;
  for (int x = 0; x < c.width; ++x) {
    post += tm[static_cast<size_t>(torch.y0 + torch.rows() * 3 / 4) * c.width + x];
    flame += tm[static_cast<size_t>(torch.y0 + torch.rows() / 5) * c.width + x];
  }
  EXPECT_LT(3 * post, flame);
  const Box card = box_of(masks[id_of("red keycard")], c.width, c.height);
  EXPECT_GT(card.cols(), card.rows());
  const Box pillar = box_of(masks[id_of("tall red pillar")], c.width, c.height);
  EXPECT_GT(pillar.rows(), 2 * pillar.cols());
}

// Hue in degrees [0, 360), saturation and value in [0, 1].
void hsv(const uint8_t* p, double& hue, double& sat, double& val) {
  const double r = p[0] / 255.0, g = p[1] / 255.0, b = p[2] / 255.0;
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b}), d = mx - mn;
  val = mx;
  sat = mx > 0 ? d / mx : 0;
  if (d == 0) hue = 0;
  else if (mx == r) hue = 60 * std::fmod((g - b) / d + 6, 6.0);
  else if (mx == g) hue = 60 * ((b - r) / d + 2);
  else hue = 60 * ((r - g) / d + 4);
}

TEST(Renderer, EachSpriteIsDominatedByItsColourAndTheRoomIsGrey) {
  const EnvConfig c;
  const Renderer r(c);
  const Frame empty = render(r, empty_scene(), kPose);
  for (size_t i = 0; i < empty.size(); i += 3) {
    double h, s, v;
    hsv(&empty[i], h, s, v);
    ASSERT_LT(s, 0.25) << "walls, floor and ceiling must be unsaturated (pixel " << i / 3 << ")";
  }
  const std::map<Colour, std::pair<double, double>> hue_range{
      {Colour::Red, {-20, 20}}, {Colour::Yellow, {40, 70}}, {Colour::Green, {95, 150}}, {Colour::Blue, {205, 245}}};
  for (const auto& o : Catalog::standard().objects()) {
    const Frame f = render(r, lone(o.id, kPose.x + 100, kPose.y), kPose);
    const auto mask = changed(f, empty, c.width, c.height);
    // Colour votes among the sprite's saturated pixels, weighted by saturation x value.
    std::map<Colour, double> votes;
    double total = 0;
    for (size_t i = 0; i < mask.size(); ++i) {
      if (!mask[i]) continue;
      double h, s, v;
      hsv(&f[3 * i], h, s, v);
      if (s < 0.3 || v < 0.15) continue;
      if (h > 180 + 150) h -= 360;  // red wraps around 0
      for (const auto& [colour, range] : hue_range)
        if (h >= range.first && h <= range.second) votes[colour] += s * v;
      total += s * v;
    }
    ASSERT_GT(total, 0) << o.name;
    EXPECT_GT(votes[o.colour], 0.8 * total) << o.name << ": " << votes[o.colour] / total << " of its colour";
  }
}

TEST(Renderer, WallsHideObjectsBehindThemAndNearObjectsHideFarOnes) {
  const EnvConfig c;
  const Renderer r(c);
  const Frame empty = render(r, empty_scene(), kPose);
  // Beyond the east wall, straight ahead: hidden.
  EXPECT_EQ(render(r, lone(id_of("tall red pillar"), c.room_size + 40, kPose.y), kPose), empty);
  // A tall pillar at 100 hides a small keycard at 200 on the same line, whatever the slots.
  const int pillar = id_of("tall green pillar"), card = id_of("blue keycard");
  Episode near_only = empty_scene();
  near_only.objects[2] = {pillar, kPose.x + 100, kPose.y};
  Episode both = near_only;
  both.objects[1] = {card, kPose.x + 200, kPose.y};
  Episode swapped = near_only;
  swapped.objects[3] = {card, kPose.x + 200, kPose.y};
  const Frame expect = render(r, near_only, kPose);
  EXPECT_EQ(render(r, both, kPose), expect);
  EXPECT_EQ(render(r, swapped, kPose), expect);
  // The keycard alone at 200 is visible, so hiding it above was the depth test's doing.
  EXPECT_GT(count(changed(render(r, lone(card, kPose.x + 200, kPose.y), kPose), empty, c.width, c.height)), 20);
  // Reversed: a keycard in front of a pillar stays in front.
  Episode card_first = empty_scene();
  card_first.objects[0] = {pillar, kPose.x + 200, kPose.y};
  card_first.objects[4] = {card, kPose.x + 100, kPose.y};
  const Frame f = render(r, card_first, kPose);
  const Frame card_alone = render(r, lone(card, kPose.x + 100, kPose.y), kPose);
  const auto card_mask = changed(card_alone, empty, c.width, c.height);
  for (size_t i = 0; i < card_mask.size(); ++i) {
    if (card_mask[i]) {
      ASSERT_TRUE(std::equal(&f[3 * i], &f[3 * i + 3], &card_alone[3 * i])) << "pixel " << i;
    }
  }
}

TEST(Renderer, OddPosesDrawSomethingAndBadOnesAreRefused) {
  const EnvConfig c;
  const Renderer r(c);
  const Episode e = make_episode(c, Mode::Hard, Split::Train, episode_seed(SeedStream::Train, 6, 0));
  // On a wall, in a corner, far outside the room: no crash, every byte written.
  for (const Pose& p : {Pose{0, 0, 0.3}, Pose{c.room_size, 100, kPi}, Pose{-1e7, 5e6, 1.0}, Pose{192, 192, 1e6}}) {
    Frame a(r.frame_bytes(), 0x00), b(r.frame_bytes(), 0xFF);
    r.render(e, p, a.data());
    r.render(e, p, b.data());
    EXPECT_EQ(a, b) << p.x << " " << p.y;
  }
  Frame f(r.frame_bytes());
  EXPECT_THROW(r.render(e, Pose{std::nan(""), 10, 0}, f.data()), std::invalid_argument);
  Episode bad = e;
  bad.objects[1].object_id = 99;
  EXPECT_THROW(r.render(bad, e.start, f.data()), std::invalid_argument);
}

TEST(Renderer, TurningChangesTheFrame) {
  const EnvConfig c;
  const Renderer r(c);
  const Episode e = make_episode(c, Mode::Easy, Split::Train, episode_seed(SeedStream::Train, 9, 0));
  const Frame a = render(r, e, e.start);
  for (Action act : {Action::TurnLeft, Action::TurnRight}) {
    const Frame b = render(r, e, next_pose(c, e.start, act));
    EXPECT_GT(count(changed(a, b, c.width, c.height)), c.width * c.height / 3) << to_string(act);
  }
  // Turning left brings what was on the left towards the centre: the objects move right.
  const Frame lone_centre = render(r, lone(id_of("tall red pillar"), 228, 192), kPose);
  const Frame empty = render(r, empty_scene(), kPose);
  const Pose left = next_pose(c, kPose, Action::TurnLeft);
  const Box before = box_of(changed(lone_centre, empty, c.width, c.height), c.width, c.height);
  const Box after = box_of(changed(render(r, lone(id_of("tall red pillar"), 228, 192), left), render(r, empty_scene(), left),
                                   c.width, c.height), c.width, c.height);
  EXPECT_GT(after.x0, before.x0 + 20);
}

TEST(Renderer, AnObjectStraightAheadIsInTheCentreColumns) {
  for (auto [w, h] : {std::pair{300, 168}, std::pair{255, 100}}) {
    EnvConfig c;
    c.width = w;
    c.height = h;
    const Renderer r(c);
    const Frame empty = render(r, empty_scene(), kPose);
    const auto m = changed(render(r, lone(id_of("tall blue torch"), kPose.x + 128, kPose.y), kPose), empty, w, h);
    const Box b = box_of(m, w, h);
    ASSERT_GT(count(m), 0);
    EXPECT_LE(std::abs((b.x0 + b.x1 + 1) / 2.0 - w / 2.0), 1.0) << b.x0 << ".." << b.x1;
    // Its bottom is on the floor below the horizon, its top above it.
    EXPECT_GT(b.y1, h / 2);
    EXPECT_LT(b.y0, h / 2);
  }
}

TEST(MapView, DrawsTheSceneAtTheAskedSize) {
  const EnvConfig c;
  const Episode e = make_episode(c, Mode::Hard, Split::Train, episode_seed(SeedStream::Train, 4, 0));
  std::vector<Pose> path{e.start, next_pose(c, e.start, Action::Forward)};
  const cv::Mat map = draw_map(c, e, path.back(), &path, 400);
  ASSERT_EQ(map.rows, 400);
  ASSERT_EQ(map.cols, 400);
  ASSERT_EQ(map.type(), CV_8UC3);
  // Each object's colour appears near its position (BGR).
  for (const auto& p : e.objects) {
    const auto rgb = object_rgb(Catalog::standard().object(p.object_id).colour);
    const double scale = (400 - 2 * std::round(400 * 0.035)) / c.room_size;
    const int px = static_cast<int>(std::round(400 * 0.035 + p.x * scale));
    const int py = static_cast<int>(std::round(400 - 400 * 0.035 - p.y * scale));
    const cv::Vec3b v = map.at<cv::Vec3b>(py, px);
    EXPECT_NEAR(v[2], rgb[0], 40);
    EXPECT_NEAR(v[1], rgb[1], 40);
    EXPECT_NEAR(v[0], rgb[2], 40);
  }
  const Renderer r(c);
  const Frame f = render(r, e, e.start);
  const cv::Mat frame = frame_to_bgr(f.data(), c.width, c.height);
  EXPECT_EQ(frame.at<cv::Vec3b>(10, 20)[0], f[(10 * c.width + 20) * 3 + 2]);  // RGB -> BGR
  const cv::Mat both = with_caption(side_by_side(frame, map), "Go to the torch");
  EXPECT_EQ(both.cols, 2 * c.width + 8 + 400);
  EXPECT_GT(both.rows, 400);
  EXPECT_THROW(draw_map(c, e, e.start, nullptr, 10), std::invalid_argument);
}

int run(const std::string& args) { return std::system((std::string(RAYGATE_BINARY) + " " + args + " > /dev/null 2>&1").c_str()); }

TEST(RenderCommand, WritesTheFrameBesideTheMap) {
  const ScratchDir dir("render");
  const std::string out = dir / "scene.png", frame = dir / "frame.png";
  ASSERT_EQ(run("render --mode medium --seed 3 --step-actions FLR --width 200 --height 112 --out " + out +
                " --frame-out " + frame), 0);
  const cv::Mat scene = cv::imread(out), raw = cv::imread(frame);
  ASSERT_FALSE(scene.empty());
  ASSERT_EQ(raw.cols, 200);
  ASSERT_EQ(raw.rows, 112);
  EXPECT_GT(scene.cols, 3 * 200);
  // The bare frame is what the renderer draws for that episode after those actions.
  EnvConfig c;
  c.width = 200;
  c.height = 112;
  const Episode e = make_episode(c, Mode::Medium, Split::Train, episode_seed(SeedStream::Train, 3, 0));
  AgentState s = initial_state(e);
  for (Action a : {Action::Forward, Action::TurnLeft, Action::TurnRight}) step(c, e, s, a);
  const Frame f = render(Renderer(c), e, s.pose);
  const cv::Mat expect = frame_to_bgr(f.data(), 200, 112);
  EXPECT_EQ(std::vector<uint8_t>(expect.datastart, expect.dataend), std::vector<uint8_t>(raw.datastart, raw.dataend));
  // Bad input: one clear error, non-zero exit.
  EXPECT_NE(run("render --mode easy --seed 1 --step-actions FXF --out " + out), 0);
  EXPECT_NE(run("render --mode sideways --seed 1 --out " + out), 0);
  EXPECT_NE(run("render --mode easy --seed 1 --out /nonexistent/dir/x.png"), 0);
}

}  // namespace
}  // namespace raygate
