#include "dataset/summary.hpp"

#include <sys/stat.h>

#include <cstdio>

#include <nlohmann/json.hpp>

#include "dataset/shard.hpp"

namespace raygate::dataset {
namespace {

const char* kActionNames[kNumActions] = {"turn_left", "turn_right", "forward"};

std::string percent(uint64_t part, uint64_t whole) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", whole ? 100.0 * double(part) / double(whole) : 0.0);
  return buf;
}

std::string bytes_text(uint64_t b) {
  char buf[32];
  if (b >= (uint64_t(1) << 30))
    std::snprintf(buf, sizeof buf, "%.2f GiB", double(b) / double(uint64_t(1) << 30));
  else if (b >= (uint64_t(1) << 20))
    std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / double(uint64_t(1) << 20));
  else
    std::snprintf(buf, sizeof buf, "%.1f KiB", double(b) / 1024.0);
  return buf;
}

std::string key_text(const std::string& k) { return k; }
std::string key_text(int32_t round) { return "round " + std::to_string(round); }

template <typename Map>
std::string counts_text(const Map& m, uint64_t whole) {
  std::string s;
  for (const auto& [k, n] : m) s += (s.empty() ? "" : ", ") + key_text(k) + " " + std::to_string(n) + " (" + percent(n, whole) + ")";
  return s.empty() ? "-" : s;
}

}  // namespace

DatasetSummary summarize(const std::string& dir_or_file) {
  DatasetSummary s;
  s.shards = list_shards(dir_or_file);
  s.temporaries = list_temporaries(dir_or_file);
  bool first = true;
  for (const auto& path : s.shards) {
    const ShardReader r(path);
    if (first) {
      s.height = r.meta().height;
      s.width = r.meta().width;
      first = false;
    } else if (s.height != r.meta().height || s.width != r.meta().width) {
      s.height = s.width = 0;
    }
    s.episodes += r.episodes().size();
    s.steps += r.num_steps();
    for (const StepRecord& st : r.steps()) {
      ++s.oracle_actions[st.oracle_action];
      ++s.actions[st.action];
      ++(st.actor == uint8_t(Actor::Oracle) ? s.oracle_acted : s.learner_acted);
      s.action_is_oracle_action += st.action == st.oracle_action;
    }
    for (const EpisodeRecord& e : r.episodes()) {
      ++s.instructions[e.instruction_id];
      ++s.modes[e.mode];
      ++s.splits[e.split];
      ++s.outcomes[e.outcome];
      ++s.rounds[e.round];
    }
    s.raw_frame_bytes += uint64_t(r.num_steps()) * r.frame_bytes();
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) s.bytes_on_disk += uint64_t(st.st_size);
  }
  return s;
}

nlohmann::json to_json(const DatasetSummary& s) {
  nlohmann::json j;
  j["shards"] = s.shards;
  j["unfinished_temporaries"] = s.temporaries;
  j["episodes"] = s.episodes;
  j["steps"] = s.steps;
  j["height"] = s.height;
  j["width"] = s.width;
  j["mean_episode_length"] = s.mean_length();
  for (int a = 0; a < kNumActions; ++a) {
    j["oracle_action_histogram"][kActionNames[a]] = s.oracle_actions[a];
    j["action_histogram"][kActionNames[a]] = s.actions[a];
  }
  j["actor_share"] = {{"oracle", s.steps ? double(s.oracle_acted) / double(s.steps) : 0.0},
                      {"learner", s.steps ? double(s.learner_acted) / double(s.steps) : 0.0}};
  j["action_matches_oracle"] = s.steps ? double(s.action_is_oracle_action) / double(s.steps) : 0.0;
  j["instructions"] = s.instructions.size();
  nlohmann::json per_instruction = nlohmann::json::object();
  for (const auto& [id, n] : s.instructions) per_instruction[std::to_string(id)] = n;
  j["episodes_per_instruction"] = per_instruction;
  j["modes"] = s.modes;
  j["splits"] = s.splits;
  j["outcomes"] = s.outcomes;
  nlohmann::json rates = nlohmann::json::object();
  for (const auto& [o, n] : s.outcomes) rates[o] = s.episodes ? double(n) / double(s.episodes) : 0.0;
  j["outcome_rates"] = rates;
  nlohmann::json rounds = nlohmann::json::object();
  for (const auto& [r, n] : s.rounds) rounds[std::to_string(r)] = n;
  j["rounds"] = rounds;
  j["bytes_on_disk"] = s.bytes_on_disk;
  j["raw_frame_bytes"] = s.raw_frame_bytes;
  j["disk_to_raw_ratio"] = s.disk_ratio();
  return j;
}

std::string to_text(const DatasetSummary& s) {
  std::string t;
  auto line = [&](const std::string& key, const std::string& value) { t += key + std::string(22 - key.size(), ' ') + value + "\n"; };
  line("shards", std::to_string(s.shards.size()) +
                     (s.temporaries.empty() ? "" : " (+" + std::to_string(s.temporaries.size()) +
                                                       " unfinished temporaries, ignored)"));
  line("frame size", s.height ? std::to_string(s.width) + "x" + std::to_string(s.height) : "differs between shards");
  line("episodes", std::to_string(s.episodes));
  char mean[32];
  std::snprintf(mean, sizeof mean, "%.2f", s.mean_length());
  line("steps", std::to_string(s.steps) + " (mean episode length " + mean + ")");
  auto histogram = [&](const std::array<uint64_t, kNumActions>& h) {
    std::string v;
    for (int a = 0; a < kNumActions; ++a)
      v += std::string(a ? ", " : "") + kActionNames[a] + " " + std::to_string(h[a]) + " (" + percent(h[a], s.steps) + ")";
    return v;
  };
  line("oracle actions", histogram(s.oracle_actions));
  line("actions taken", histogram(s.actions));
  line("actor", "oracle " + percent(s.oracle_acted, s.steps) + ", learner " + percent(s.learner_acted, s.steps) +
                    "; taken = oracle's " + percent(s.action_is_oracle_action, s.steps));
  line("instructions", std::to_string(s.instructions.size()) + " distinct");
  line("modes", counts_text(s.modes, s.episodes));
  line("splits", counts_text(s.splits, s.episodes));
  line("outcomes", counts_text(s.outcomes, s.episodes));
  line("rounds", counts_text(s.rounds, s.episodes));
  char ratio[32];
  std::snprintf(ratio, sizeof ratio, "%.1f%%", 100 * s.disk_ratio());
  line("bytes on disk", bytes_text(s.bytes_on_disk) + " = " + ratio + " of " + bytes_text(s.raw_frame_bytes) +
                            " raw frames");
  return t;
}

}  // namespace raygate::dataset
