#include "train/repeats.hpp"

#include <map>
#include <tuple>

namespace raygate::train {
namespace {

// What makes two states of one episode the same sample, short of the frame's bytes.
using SampleKey = std::tuple<uint32_t /*shard*/, uint32_t /*episode*/, uint32_t /*chunk crc*/, int /*label*/>;

}  // namespace

std::vector<StateRef> without_repeats(const TrainingData& data, const std::vector<StateRef>& states) {
  std::map<SampleKey, std::vector<StateRef>> kept;  // per key, the distinct frames kept so far
  std::vector<StateRef> out;
  out.reserve(states.size());
  for (const StateRef& ref : states) {
    const dataset::ShardReader& shard = data.shards()[ref.shard];
    const dataset::StepRecord& step = shard.steps()[ref.row];
    const SampleKey key{ref.shard, step.episode, shard.frame_checksums()[ref.row], step.oracle_action};
    std::vector<StateRef>& same_key = kept[key];
    bool repeat = false;
    if (!same_key.empty()) {  // a checksum match: compare the stored bytes (the codec is deterministic)
      const dataset::CompressedFrame chunk = shard.read_chunk(ref.row);
      for (const StateRef& k : same_key) {
        const dataset::CompressedFrame other = shard.read_chunk(k.row);
        if (other.raw == chunk.raw && other.bytes == chunk.bytes) {
          repeat = true;
          break;
        }
      }
    }
    if (repeat) continue;
    same_key.push_back(ref);
    out.push_back(ref);
  }
  return out;
}

}  // namespace raygate::train
