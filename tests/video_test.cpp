// Episode recordings: an MP4 with the right number of frames, a PNG strip tiled with the
// right count, and the fallback from an MP4 that cannot be opened to a PNG strip.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "tests/scratch_test.hpp"
#include "eval/accuracy.hpp"
#include "eval/video.hpp"
#include "oracle/oracle.hpp"

namespace raygate::eval {
namespace {

namespace fs = std::filesystem;

class VideoTest : public ScratchTest {
 protected:
  VideoTest() : ScratchTest("video") {}
};

// A fake frame source: frame i is a grey level that encodes i, with a white bar at row i.
cv::Mat fake_frame(int i, cv::Size size) {
  cv::Mat f(size, CV_8UC3, cv::Scalar(10 * i % 250, 50, 200 - 5 * i % 200));
  cv::rectangle(f, cv::Rect(0, i % size.height, size.width, 2), cv::Scalar(255, 255, 255), cv::FILLED);
  return f;
}

TEST_F(VideoTest, Mp4HasEveryFrame) {
  const cv::Size size(160, 96);
  FrameSink sink(path("episodes.mp4"), size, 4);
  for (int i = 0; i < 13; ++i) sink.add(fake_frame(i, size));
  VideoResult r = sink.close();
  ASSERT_FALSE(r.fell_back) << r.why_fell_back;  // Debian's OpenCV writes mp4v through FFmpeg
  EXPECT_EQ(r.format, "mp4");
  EXPECT_EQ(r.frames, 13);
  cv::VideoCapture in(r.path);
  ASSERT_TRUE(in.isOpened());
  int read = 0;
  cv::Mat f;
  while (in.read(f)) {
    EXPECT_EQ(f.size(), size);
    ++read;
  }
  EXPECT_EQ(read, 13);
}

TEST_F(VideoTest, PngStripTilesFramesInOrder) {
  const cv::Size size(42, 30);
  FrameSink sink(path("strip.png"), size, 4, 4);
  for (int i = 0; i < 10; ++i) sink.add(fake_frame(i, size));
  VideoResult r = sink.close();
  EXPECT_EQ(r.format, "png");
  EXPECT_EQ(r.frames, 10);
  cv::Mat strip = cv::imread(r.path, cv::IMREAD_COLOR);
  ASSERT_FALSE(strip.empty());
  EXPECT_EQ(strip.cols, 4 * size.width);
  EXPECT_EQ(strip.rows, 3 * size.height);  // ceil(10 / 4) rows
  for (int i = 0; i < 10; ++i) {  // PNG is lossless: each tile is exactly its frame
    cv::Mat tile = strip(cv::Rect((i % 4) * size.width, (i / 4) * size.height, size.width, size.height));
    EXPECT_EQ(cv::norm(tile, fake_frame(i, size), cv::NORM_INF), 0) << "tile " << i;
  }
  // Tiles past the last frame stay blank.
  cv::Mat blank = strip(cv::Rect(3 * size.width, 2 * size.height, size.width, size.height));
  EXPECT_EQ(cv::countNonZero(blank.reshape(1) != 255), 0);
}

TEST_F(VideoTest, Mp4ThatCannotOpenFallsBackToStrip) {
  const cv::Size size(42, 30);
  fs::create_directories(dir_ / "taken.mp4");  // a folder: no writer can open this path
  FrameSink sink(path("taken.mp4"), size, 4, 8);
  for (int i = 0; i < 3; ++i) sink.add(fake_frame(i, size));
  VideoResult r = sink.close();
  EXPECT_TRUE(r.fell_back);
  EXPECT_NE(r.why_fell_back.find("taken.mp4 is a folder"), std::string::npos) << r.why_fell_back;
  EXPECT_EQ(r.format, "png");
  EXPECT_EQ(r.path, path("taken.png"));
  cv::Mat strip = cv::imread(r.path, cv::IMREAD_COLOR);
  ASSERT_FALSE(strip.empty());
  EXPECT_EQ(strip.cols, 3 * size.width);
  EXPECT_EQ(strip.rows, size.height);
}

TEST_F(VideoTest, RejectsBadInput) {
  EXPECT_THROW(FrameSink(path("x.avi"), {10, 10}), std::invalid_argument);
  FrameSink sink(path("y.png"), {10, 10});
  EXPECT_THROW(sink.add(cv::Mat(11, 10, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(sink.close(), std::runtime_error);  // no frames
}

// Evaluation episodes through the recorder: L + 1 composed frames per episode of length L
// (every state, then the outcome), at most max_episodes episodes.
TEST_F(VideoTest, RecordsEvaluationEpisodesFrameByFrame) {
  EnvConfig config;
  config.width = 64;
  config.height = 48;
  Oracle oracle(config);
  EvalOptions o;
  o.config = config;
  o.mode = Mode::Easy;
  o.episodes = 5;
  o.seed = 3;
  o.threads = 2;
  EpisodeRecorder recorder(path("episodes.png"), config, 3);
  const AccuracyReport report = evaluate_accuracy(o, oracle, &recorder, true);
  EXPECT_EQ(recorder.episodes(), 3);
  // The episode lengths of the first three, from a run without a recorder (same seeds).
  o.episodes = 3;
  const AccuracyReport first3 = evaluate_accuracy(o, oracle);
  const int frames = static_cast<int>(std::lround(first3.mean_length * 3)) + 3;
  const VideoResult r = recorder.close();
  EXPECT_EQ(r.frames, frames);
  EXPECT_EQ(report.episodes, 5u);
  cv::Mat strip = cv::imread(r.path, cv::IMREAD_COLOR);
  ASSERT_FALSE(strip.empty());
  // Four tiles per row: the strip's height is a whole number of tiles.
  const int rows = (frames + 3) / 4;
  EXPECT_EQ(strip.rows % rows, 0);
  EXPECT_GT(strip.cols, 4 * 2 * 64);  // frame beside map, four across
}

TEST_F(VideoTest, RecorderRejectsOtherExtensions) {
  EXPECT_THROW(EpisodeRecorder(path("x.gif"), EnvConfig{}), std::invalid_argument);
  EpisodeRecorder empty(path("y.mp4"), EnvConfig{});
  EXPECT_THROW(empty.close(), std::runtime_error);
}

}  // namespace
}  // namespace raygate::eval
