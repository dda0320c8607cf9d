#pragma once
// The C interface of the MP4 plugin (libraygate_mp4.so), which eval/mp4_plugin.cpp opens
// with dlopen at the first video: OpenCV's VideoWriter brings FFmpeg and some 240 shared
// libraries, which only a video needs, not every start of raygate.
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct raygate_mp4 raygate_mp4;

// An mp4v video at `path` of width x height BGR frames; null when no encoder opens it.
raygate_mp4* raygate_mp4_open(const char* path, double fps, int width, int height);
// One frame: height rows of width * 3 bytes, `row_step` bytes apart. 0 on success.
int raygate_mp4_write(raygate_mp4* video, const unsigned char* bgr, size_t row_step);
// Finishes the file and frees `video`.
void raygate_mp4_close(raygate_mp4* video);

#ifdef __cplusplus
}
#endif
