#include "train/relabel.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "dataset/dataset_error.hpp"
#include "generator/catalog.hpp"
#include "generator/random.hpp"
#include "generator/world.hpp"
#include "oracle/oracle.hpp"

namespace raygate::train {
namespace {

using nlohmann::json;

struct ShardWorld {
  EnvConfig config;
  OracleVariant oracle = OracleVariant::Direct;
};

// The world a shard was recorded in and the oracle that labelled it, from its config.
ShardWorld shard_world(const dataset::ShardReader& shard) {
  const json config = json::parse(shard.meta().config_json, nullptr, false);
  if (!config.is_object() || !config.contains("env"))
    throw dataset::DatasetError(shard.path() + ": its config records no world (\"env\"), so it cannot be relabelled");
  ShardWorld w;
  try {
    w.config = EnvConfig::from_json(config["env"]);
  } catch (const std::exception& e) {
    throw dataset::DatasetError(shard.path() + ": its world config is invalid: " + e.what());
  }
  if (config.contains("generation") && config["generation"].is_object() &&
      config["generation"].contains("oracle") && config["generation"]["oracle"].is_string()) {
    const std::string name = config["generation"]["oracle"].get<std::string>();
    if (name == "oracle-scan") w.oracle = OracleVariant::Scan;
    else if (name != "oracle-direct")
      throw dataset::DatasetError(shard.path() + ": labelled by " + name + ", not an oracle; cannot relabel");
  }
  return w;
}

// The episode as its row of the episode table keeps it (positions as float32).
Episode episode_of(const dataset::EpisodeRecord& r) {
  Episode e;
  e.seed = r.seed;
  e.mode = parse_mode(r.mode);
  e.split = parse_split(r.split);
  e.instruction_id = r.instruction_id;
  e.target_slot = r.target_slot;
  for (int i = 0; i < kObjectsPerEpisode; ++i) e.objects[i] = {r.objects[i].object_id, r.objects[i].x, r.objects[i].y};
  e.start = {r.agent_x, r.agent_y, r.agent_heading};
  return e;
}

// Mode and split are not compared: the generated episode is made with the row's.
bool same_scene(const Episode& a, const Episode& b) {
  constexpr double kFloatSlack = 1e-3;  // float32 rounding of coordinates below 2^10
  auto near = [](double x, double y) { return std::fabs(x - y) <= kFloatSlack; };
  if (a.instruction_id != b.instruction_id || a.target_slot != b.target_slot) return false;
  for (int i = 0; i < kObjectsPerEpisode; ++i)
    if (a.objects[i].object_id != b.objects[i].object_id || !near(a.objects[i].x, b.objects[i].x) ||
        !near(a.objects[i].y, b.objects[i].y))
      return false;
  return near(a.start.x, b.start.x) && near(a.start.y, b.start.y) && near(a.start.heading, b.start.heading);
}

}  // namespace

Episode replay_episode(const EnvConfig& config, const dataset::EpisodeRecord& record) {
  const Episode recorded = episode_of(record);
  try {
    const Episode generated = make_episode(config, recorded.mode, recorded.split, record.seed);
    if (same_scene(generated, recorded)) return generated;
  } catch (const std::exception&) {
    // A seed the generator does not take (a foreign recording): replay what the row says.
  }
  return recorded;
}

namespace {

struct Target {
  int instruction_id;
  int slot;
};

// Training instructions that exactly one object of the scene fits, with that object's slot;
// the recorded instruction first.
std::vector<Target> targets_of(const Episode& e, const Catalog& catalog) {
  std::vector<const ObjectKind*> scene;
  for (const Placement& p : e.objects) scene.push_back(&catalog.object(p.object_id));
  std::vector<Target> out{{e.instruction_id, e.target_slot}};
  for (const int id : catalog.instructions_of(Split::Train)) {
    if (id == e.instruction_id) continue;
    const Description& d = catalog.instruction(id).description;
    int fit = -1, count = 0;
    for (int i = 0; i < kObjectsPerEpisode; ++i)
      if (fits(d, *scene[i], scene)) {
        fit = i;
        ++count;
      }
    if (count == 1) out.push_back({id, fit});
  }
  return out;
}

}  // namespace

Relabels::Relabels(const TrainingData& data, int threads) {
  const Catalog& catalog = Catalog::standard();
  choices_.resize(data.shards().size());
  for (size_t s = 0; s < data.shards().size(); ++s) {
    const dataset::ShardReader& shard = data.shards()[s];
    const ShardWorld world = shard_world(shard);
    const Oracle oracle(world.config, world.oracle, catalog);
    const auto& episodes = shard.episodes();
    const auto& steps = shard.steps();
    auto& rows = choices_[s];
    rows.resize(steps.size());
    std::string error;
#pragma omp parallel for schedule(dynamic) num_threads(threads > 0 ? threads : 1)
    for (size_t ei = 0; ei < episodes.size(); ++ei) {
      try {
        const dataset::EpisodeRecord& rec = episodes[ei];
        const Episode recorded = replay_episode(world.config, rec);
        const std::vector<Target> targets = targets_of(recorded, catalog);
        AgentState state = initial_state(recorded);
        for (int k = 0; k < rec.length; ++k) {
          const size_t row = rec.first_step + static_cast<size_t>(k);
          const dataset::StepRecord& step = steps[row];
          if (state.done())
            throw dataset::DatasetError(shard.path() + ": episode " + std::to_string(ei) + " ends after " +
                                        std::to_string(k) + " of its " + std::to_string(rec.length) +
                                        " recorded actions when replayed: not this world's recording");
          // The oracle's label for the recorded target must come out as recorded: the check
          // that the replay reproduces the recorded states.
          if (static_cast<uint8_t>(oracle.action(recorded, state)) != step.oracle_action)
            throw dataset::DatasetError(shard.path() + ": episode " + std::to_string(ei) + ", step " +
                                        std::to_string(k) + ": the replayed state's oracle action differs from " +
                                        "the recorded label: not this world's recording");
          std::array<int, kObjectsPerEpisode> label_of_slot;
          label_of_slot.fill(-1);
          label_of_slot[recorded.target_slot] = step.oracle_action;
          std::vector<RelabelChoice>& out = rows[row];
          out.reserve(targets.size());
          for (const Target& t : targets) {
            if (label_of_slot[t.slot] < 0) {
              Episode other = recorded;
              other.target_slot = t.slot;
              other.instruction_id = t.instruction_id;
              label_of_slot[t.slot] = static_cast<int>(oracle.action(other, state));
            }
            out.push_back({t.instruction_id, static_cast<uint8_t>(label_of_slot[t.slot]), static_cast<uint8_t>(t.slot)});
          }
          raygate::step(world.config, recorded, state, static_cast<Action>(step.action));
        }
      } catch (const std::exception& e) {
#pragma omp critical(relabel_error)
        if (error.empty()) error = e.what();
      }
    }
    if (!error.empty()) throw dataset::DatasetError(error);
  }
}

double Relabels::mean_choices() const {
  size_t states = 0, choices = 0;
  for (const auto& shard : choices_)
    for (const auto& row : shard) {
      ++states;
      choices += row.size();
    }
  return states ? static_cast<double>(choices) / static_cast<double>(states) : 0;
}

std::vector<uint32_t> relabel_plan(const Relabels& relabels, const std::vector<StateRef>& states, double share,
                                   uint64_t seed, int epoch) {
  // Each state an episode of its own: the same draws, state by state.
  return episode_relabel_plan(relabels, states, std::vector<uint32_t>(states.size(), 1), share, seed, epoch);
}

std::vector<uint32_t> episode_relabel_plan(const Relabels& relabels, const std::vector<StateRef>& states,
                                           const std::vector<uint32_t>& episode_lengths, double share, uint64_t seed,
                                           int epoch) {
  Random rng = epoch_random(seed, 0x72656c6162656cull, epoch);  // "relabel"
  std::vector<uint32_t> plan(states.size(), 0);
  size_t first = 0;
  for (const uint32_t length : episode_lengths) {
    if (length == 0 || first + length > states.size())
      throw std::invalid_argument("episode_relabel_plan: episode lengths do not cover the states");
    const size_t others = relabels.choices(states[first]).size() - 1;
    for (size_t i = first + 1; i < first + length; ++i)
      if (relabels.choices(states[i]).size() != others + 1)
        throw std::invalid_argument("episode_relabel_plan: an episode's states have different choices");
    const bool relabel = rng.uniform(0, 1) < share;  // drawn for every episode: the stream stays aligned
    const uint64_t pick = rng.below(others > 0 ? others : 1);
    if (relabel && others > 0) std::fill(plan.begin() + first, plan.begin() + first + length, 1 + pick);
    first += length;
  }
  if (first != states.size()) throw std::invalid_argument("episode_relabel_plan: episode lengths do not cover the states");
  return plan;
}

std::vector<uint32_t> extra_choices(const Relabels& relabels, const std::vector<StateRef>& states,
                                    const std::vector<uint32_t>& plan, int extra, uint64_t seed, int epoch) {
  if (plan.size() != states.size()) throw std::invalid_argument("extra_choices: one plan entry per state");
  Random rng = epoch_random(seed, 0x6578747261ull, epoch);  // "extra"
  const size_t per = static_cast<size_t>(std::max(extra, 0));
  std::vector<uint32_t> out(states.size() * per, kNoChoice);
  std::vector<uint32_t> others;
  for (size_t i = 0; i < states.size(); ++i) {
    const std::vector<RelabelChoice>& choices = relabels.choices(states[i]);
    const uint32_t n = static_cast<uint32_t>(choices.size());
    others.clear();
    for (uint32_t c = 0; c < n; ++c)
      if (c != plan[i]) others.push_back(c);
    // A partial uniform shuffle of the others: only the first `take` are used.
    const size_t take = std::min(per, others.size());
    for (size_t k = 0; k < take; ++k) std::swap(others[k], others[k + rng.below(others.size() - k)]);
    for (size_t k = 0; k < take; ++k) out[i * per + k] = others[k];
  }
  return out;
}

}  // namespace raygate::train
