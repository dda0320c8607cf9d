#pragma once
// Frames that look like raycaster frames (ceiling and floor shaded per row, a textured
// wall band whose height follows the distance, a few flat-shaded sprites), for tests and
// write benchmarks of the dataset library, which cannot use the renderer (it sits above).
#include <cstdint>

namespace raygate::dataset {

// Fills rgb (height x width x 3, HWC) with view number `view` of a square room.
void synthetic_frame(uint8_t* rgb, int height, int width, uint64_t view);

}  // namespace raygate::dataset
