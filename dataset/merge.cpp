#include "dataset/merge.hpp"

#include <nlohmann/json.hpp>

#include "dataset/shard.hpp"

namespace raygate::dataset {

void merge_shards(const std::vector<std::string>& inputs, const std::string& output, const std::string& tool_version,
                  int threads) {
  if (inputs.empty()) throw DatasetError(output + ": no shards to merge");
  std::vector<ShardReader> readers;
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& path : inputs) {
    readers.emplace_back(path);
    const ShardReader& r = readers.back();
    const ShardMeta& first = readers.front().meta();
    if (r.meta().height != first.height || r.meta().width != first.width)
      throw DatasetError(path + ": frames are " + std::to_string(r.meta().width) + "x" + std::to_string(r.meta().height) +
                         ", not " + std::to_string(first.width) + "x" + std::to_string(first.height) +
                         " like " + inputs.front());
    if (!r.meta().vocabulary.empty() && !first.vocabulary.empty() && r.meta().vocabulary != first.vocabulary)
      throw DatasetError(path + ": its vocabulary differs from " + inputs.front() + "'s");
    const auto config = nlohmann::json::parse(r.meta().config_json, nullptr, false);
    sources.push_back({{"shard", path.substr(path.find_last_of('/') + 1)},
                       {"config", config.is_discarded() ? nlohmann::json(r.meta().config_json) : config}});
  }
  ShardMeta meta;
  meta.config_json = nlohmann::json{{"merged_from", sources}}.dump();
  meta.tool_version = tool_version;
  meta.height = readers.front().meta().height;
  meta.width = readers.front().meta().width;
  for (const auto& r : readers)
    if (!r.meta().vocabulary.empty()) meta.vocabulary = r.meta().vocabulary;
  ShardWriter writer(output, meta, threads);
  for (const ShardReader& r : readers) {
    for (const EpisodeRecord& e : r.episodes()) {
      const auto first = r.steps().begin() + long(e.first_step);
      std::vector<StepRecord> steps(first, first + e.length);
      std::vector<CompressedFrame> chunks;
      chunks.reserve(size_t(e.length));
      for (int32_t k = 0; k < e.length; ++k) chunks.push_back(r.read_chunk(e.first_step + uint64_t(k)));
      writer.add_episode(e, steps, std::move(chunks));
    }
  }
  writer.commit();
}

}  // namespace raygate::dataset
