#pragma once
// Schema version 1 of a shard (docs/dataset.md): the names the writer and every reader
// share, and the checks of record values both apply.
#include <string>
#include <vector>

#include "dataset/records.hpp"

namespace raygate::dataset::schema {

inline constexpr const char* kFormat = "raygate-shard";  // root attribute `format`

// Per-step arrays, N rows (paths relative to the root).
inline constexpr const char* kFrames = "frames";                // uint8 [N,H,W,3]
inline constexpr const char* kOracleAction = "oracle_action";  // uint8 [N]
inline constexpr const char* kAction = "action";               // uint8 [N]
inline constexpr const char* kActor = "actor";                 // uint8 [N]
inline constexpr const char* kEpisode = "episode";             // uint32 [N]
inline constexpr const char* kStep = "step";                   // uint16 [N]
inline constexpr const char* kFrameChecksums = "checksums/frames";  // uint32 [N]

// Episode table: group `episodes`, one dataset per column, E rows.
inline constexpr const char* kEpisodes = "episodes";

// Limits that keep a corrupt header from asking for absurd allocations.
inline constexpr int kMaxImageSide = 16384;
inline constexpr int kMaxEpisodeLength = 65535;  // step is uint16

// The first problem with one episode and its steps, or "" when they are fine. Checks
// what a reader relies on: lengths agree, steps count from 0, actions and actor in range,
// the target is one of the objects, tokens are valid ids, beta is a probability, numbers
// are finite, strings are printable ASCII.
std::string episode_problem(const EpisodeRecord& e, const std::vector<StepRecord>& steps, size_t first,
                            size_t count, size_t vocabulary_size);

}  // namespace raygate::dataset::schema
