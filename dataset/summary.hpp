#pragma once
// What a dataset holds, for `raygate info`: counts over every shard of a folder (or one
// file), read from the small arrays only (frames are not decompressed).
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "dataset/records.hpp"

namespace raygate::dataset {

struct DatasetSummary {
  std::vector<std::string> shards;
  std::vector<std::string> temporaries;  // of unfinished writers, not part of the dataset
  uint64_t episodes = 0, steps = 0;
  std::array<uint64_t, kNumActions> oracle_actions{}, actions{};  // histograms
  uint64_t oracle_acted = 0, learner_acted = 0;
  uint64_t action_is_oracle_action = 0;  // steps whose taken action was the label
  std::map<int32_t, uint64_t> instructions;  // instruction id -> episodes
  std::map<std::string, uint64_t> modes, splits, outcomes;
  std::map<int32_t, uint64_t> rounds;
  int32_t height = 0, width = 0;  // 0 when shards differ
  uint64_t bytes_on_disk = 0;
  uint64_t raw_frame_bytes = 0;  // steps * height * width * 3

  double mean_length() const { return episodes ? double(steps) / double(episodes) : 0; }
  double disk_ratio() const { return raw_frame_bytes ? double(bytes_on_disk) / double(raw_frame_bytes) : 0; }
};

// Opens every shard (schema and array checksums checked); throws DatasetError for the
// first bad one.
DatasetSummary summarize(const std::string& dir_or_file);

nlohmann::json to_json(const DatasetSummary& s);
std::string to_text(const DatasetSummary& s);

}  // namespace raygate::dataset
