#include "eval/accuracy.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <map>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "eval/loops.hpp"

namespace raygate {

Interval wilson_interval(uint64_t successes, uint64_t trials, double z) {
  if (trials == 0) return {0, 1};
  if (successes > trials) throw std::invalid_argument("more successes than trials");
  const double n = static_cast<double>(trials), p = successes / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z / (1 + z2 / n) * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n));
  // Exact at the ends: 0 successes give low 0, all successes give high 1.
  return {successes == 0 ? 0.0 : std::max(0.0, centre - half), successes == trials ? 1.0 : std::min(1.0, centre + half)};
}

SeedStream eval_stream(Split split) { return split == Split::Train ? SeedStream::MtEval : SeedStream::ZslEval; }

EpisodeSource eval_episodes(const EvalOptions& o) {
  const SeedStream stream = eval_stream(o.split);
  return [config = o.config, mode = o.mode, split = o.split, seed = o.seed, stream](size_t i) {
    return make_episode(config, mode, split, episode_seed(stream, seed, i));
  };
}

AccuracyReport summarize(const std::vector<EpisodeResult>& results, const std::string& policy, Mode mode,
                         Split split) {
  AccuracyReport r;
  r.policy = policy;
  r.mode = to_string(mode);
  r.split = to_string(split);
  r.episodes = results.size();
  uint64_t length = 0;
  for (const auto& e : results) {
    r.successes += e.outcome == Outcome::Success;
    r.wrong_object += e.outcome == Outcome::WrongObject;
    r.timeouts += e.outcome == Outcome::Timeout;
    length += static_cast<uint64_t>(e.length);
  }
  const double n = r.episodes > 0 ? static_cast<double>(r.episodes) : 1;
  r.accuracy = r.successes / n;
  const Interval ci = wilson_interval(r.successes, r.episodes);
  r.ci_low = ci.low;
  r.ci_high = ci.high;
  r.mean_length = length / n;
  r.wrong_object_rate = r.wrong_object / n;
  r.timeout_rate = r.timeouts / n;
  r.results = results;
  return r;
}

std::vector<TypeScore> score_by_target_type(const std::vector<EpisodeResult>& results, const EpisodeSource& source,
                                            const Catalog& catalog) {
  const ObjectType types[] = {ObjectType::Torch, ObjectType::Pillar, ObjectType::Keycard, ObjectType::Skullkey,
                              ObjectType::Armor};
  std::vector<TypeScore> scores;
  for (ObjectType t : types) scores.push_back({to_string(t), 0, 0});
  for (size_t i = 0; i < results.size(); ++i) {
    const ObjectType t = catalog.object(source(i).target().object_id).type;
    TypeScore& s = scores[static_cast<size_t>(std::find(std::begin(types), std::end(types), t) - std::begin(types))];
    s.episodes += 1;
    s.successes += results[i].outcome == Outcome::Success;
  }
  return scores;
}

std::vector<InstructionScore> score_by_instruction(const std::vector<EpisodeResult>& results,
                                                   const EpisodeSource& source, const Catalog& catalog) {
  std::map<int, InstructionScore> by_id;
  for (size_t i = 0; i < results.size(); ++i) {
    const int id = source(i).instruction_id;
    InstructionScore& s = by_id[id];
    s.instruction_id = id;
    s.text = catalog.instruction(id).text;
    s.episodes += 1;
    s.successes += results[i].outcome == Outcome::Success;
  }
  std::vector<InstructionScore> scores;
  for (auto& [id, s] : by_id) scores.push_back(std::move(s));
  return scores;
}

nlohmann::json AccuracyReport::per_episode_json() const {
  nlohmann::json outcomes = nlohmann::json::array(), lengths = nlohmann::json::array();
  for (const EpisodeResult& e : results) {
    outcomes.push_back(to_string(e.outcome));
    lengths.push_back(e.length);
  }
  return {{"outcomes", outcomes}, {"lengths", lengths}};
}

nlohmann::json AccuracyReport::to_json() const {
  nlohmann::json types = nlohmann::json::object();
  for (const TypeScore& s : by_target_type)
    types[s.type] = {{"episodes", s.episodes},
                     {"successes", s.successes},
                     {"accuracy", s.episodes ? double(s.successes) / double(s.episodes) : 0.0}};
  nlohmann::json instructions = nlohmann::json::object();
  for (const InstructionScore& s : by_instruction)
    instructions[s.text] = {{"episodes", s.episodes},
                            {"successes", s.successes},
                            {"accuracy", s.episodes ? double(s.successes) / double(s.episodes) : 0.0}};
  return {{"accuracy", accuracy},       {"ci_low", ci_low},
          {"ci_high", ci_high},         {"episodes", episodes},
          {"successes", successes},     {"mean_length", mean_length},
          {"wrong_object_rate", wrong_object_rate}, {"timeout_rate", timeout_rate},
          {"looped_timeout_rate", looped_timeout_rate},
          {"mode", mode},               {"split", split},
          {"policy", policy},           {"by_target_type", types},
          {"by_instruction", instructions}};
}

std::string AccuracyReport::to_text() const {
  char b[512];
  std::snprintf(b, sizeof b,
                "policy %s, mode %s, split %s (%s maps), %llu episodes\n"
                "accuracy %.4f (95%% Wilson interval %.4f .. %.4f)\n"
                "mean episode length %.2f actions\n"
                "failures: wrong object %.4f, timeout %.4f (in a loop, a pose revisited: %.4f)\n",
                policy.c_str(), mode.c_str(), split.c_str(), split == "train" ? "MT" : "ZSL",
                static_cast<unsigned long long>(episodes), accuracy, ci_low, ci_high, mean_length,
                wrong_object_rate, timeout_rate, looped_timeout_rate);
  std::string text = b;
  if (!by_target_type.empty()) {
    text += "accuracy by target type:";
    for (const TypeScore& s : by_target_type) {
      std::snprintf(b, sizeof b, " %s %llu/%llu", s.type.c_str(), static_cast<unsigned long long>(s.successes),
                    static_cast<unsigned long long>(s.episodes));
      text += b;
    }
    text += "\n";
  }
  // The five with the lowest accuracy among those that failed at all (ties keep id order).
  std::vector<const InstructionScore*> failing;
  for (const InstructionScore& s : by_instruction)
    if (s.successes < s.episodes) failing.push_back(&s);
  std::stable_sort(failing.begin(), failing.end(), [](const InstructionScore* a, const InstructionScore* b) {
    return double(a->successes) * double(b->episodes) < double(b->successes) * double(a->episodes);
  });
  if (!failing.empty()) {
    text += "hardest instructions:";
    for (size_t i = 0; i < failing.size() && i < 5; ++i) {
      std::snprintf(b, sizeof b, "%s \"%s\" %llu/%llu", i ? "," : "", failing[i]->text.c_str(),
                    static_cast<unsigned long long>(failing[i]->successes),
                    static_cast<unsigned long long>(failing[i]->episodes));
      text += b;
    }
    text += "\n";
  }
  return text;
}

AccuracyReport evaluate_accuracy(const EvalOptions& o, Policy& policy, RolloutSink* sink, bool record_frames) {
  o.config.validate();
  if (o.episodes < 1 || o.episodes > kMaxEpisodesPerRun)
    throw std::invalid_argument("episodes must be in [1, 2^24], got " + std::to_string(o.episodes));
  if (o.seed >> 32) throw std::invalid_argument("seed must be below 2^32, got " + std::to_string(o.seed));
  RolloutPolicies policies;
  policies.acting = &policy;
  RolloutOptions ro;
  ro.batch_size = o.batch_size;
  ro.threads = o.threads;
  ro.parallelism = o.parallelism;
  ro.record_steps = true;  // poses for the loop count: 30 small records per episode at most
  ro.record_frames = sink != nullptr && record_frames;
  const EpisodeSource source = eval_episodes(o);
  LoopCounter loops(sink);
  const auto results = run_rollouts(o.config, o.episodes, source, policies, ro, &loops);
  AccuracyReport report = summarize(results, policy.name(), o.mode, o.split);
  report.by_target_type = score_by_target_type(results, source);
  report.by_instruction = score_by_instruction(results, source);
  report.looped_timeouts = loops.looped_timeouts();
  report.looped_timeout_rate = report.episodes ? double(report.looped_timeouts) / double(report.episodes) : 0.0;
  return report;
}

}  // namespace raygate
