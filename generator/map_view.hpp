#pragma once
// Bird's-eye pictures of an episode for people (not for the network): the room, the
// objects in their colours with their names, the target, the agent with its heading and
// field of view, and optionally the path it took. Used by `raygate render` and by the
// evaluation videos. All images are OpenCV BGR (CV_8UC3).
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "generator/catalog.hpp"
#include "generator/config.hpp"
#include "generator/episode.hpp"

namespace raygate {

// The room seen from above, size_px x size_px, +y up. Objects are drawn as a symbol per
// type (torch triangle, pillar square, keycard bar, skullkey diamond, armor shield) in the
// object's colour, with the reach radius faint around each and the name beside it; the
// target has a gold ring and "target" in its label. The agent is a white disc with a
// heading arrow and its field of view as a translucent wedge out to the walls. When
// `trajectory` is given (poses in order; the last is normally `pose`), its path is drawn
// as a polyline with a dot per pose.
cv::Mat draw_map(const EnvConfig& config, const Episode& episode, const Pose& pose,
                 const std::vector<Pose>* trajectory = nullptr, int size_px = 504,
                 const Catalog& catalog = Catalog::standard());

// A frame as the renderer writes it (height x width x 3 RGB, row-major) as a BGR image.
cv::Mat frame_to_bgr(const uint8_t* rgb, int width, int height);

// The frame enlarged by the largest whole factor that fits the map's height (nearest
// neighbour, so pixels stay visible), then frame and map side by side on a dark background.
cv::Mat side_by_side(const cv::Mat& frame_bgr, const cv::Mat& map_bgr);

// The image with a caption bar beneath it (one line of text, shrunk to fit the width).
cv::Mat with_caption(const cv::Mat& image, const std::string& text);

}  // namespace raygate
