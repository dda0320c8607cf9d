#include "train/episode_batches.hpp"

#include <map>
#include <stdexcept>
#include <utility>

namespace raygate::train {

std::vector<std::vector<StateRef>> episodes_of(const TrainingData& data, const std::vector<StateRef>& states) {
  std::map<std::pair<uint32_t, uint32_t>, size_t> index;  // (shard, episode) -> position in out
  std::vector<std::vector<StateRef>> out;
  for (const StateRef& s : states) {
    const auto key = std::make_pair(s.shard, data.step(s).episode);
    auto [it, added] = index.try_emplace(key, out.size());
    if (added) out.emplace_back();
    std::vector<StateRef>& episode = out[it->second];
    if (!episode.empty() && s.row <= episode.back().row)
      throw std::invalid_argument("states of an episode out of step order (shard " + std::to_string(s.shard) + ", row " +
                                  std::to_string(s.row) + ")");
    episode.push_back(s);
  }
  return out;
}

BatchPlan episode_plan(const std::vector<std::vector<StateRef>>& episodes, int batch, bool shuffle, bool mirror,
                       uint64_t seed, int epoch) {
  if (batch < 1) throw std::invalid_argument("batch size must be positive");
  std::vector<size_t> order(episodes.size());
  if (shuffle) {
    order = shuffled_order(episodes.size(), seed, epoch);
  } else {
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  }
  const std::vector<uint8_t> flips = mirror ? mirror_plan(episodes.size(), seed, epoch) : std::vector<uint8_t>();
  BatchPlan plan;
  uint32_t in_batch = 0;
  for (size_t k = 0; k < order.size(); ++k) {
    const std::vector<StateRef>& e = episodes[order[k]];
    plan.states.insert(plan.states.end(), e.begin(), e.end());
    if (mirror) plan.mirrored.insert(plan.mirrored.end(), e.size(), flips[k]);
    plan.episode_lengths.push_back(static_cast<uint32_t>(e.size()));
    in_batch += static_cast<uint32_t>(e.size());
    if (in_batch >= static_cast<uint32_t>(batch) || k + 1 == order.size()) {
      plan.batch_ends.push_back(static_cast<uint32_t>(k + 1));
      in_batch = 0;
    }
  }
  return plan;
}

std::vector<std::vector<int>> episode_instructions(const Batch& b) {
  std::vector<std::vector<int>> out;
  size_t first = 0;
  for (int n : b.lengths) {
    out.push_back(b.tokens.at(first));
    first += static_cast<size_t>(n);
  }
  return out;
}

}  // namespace raygate::train
