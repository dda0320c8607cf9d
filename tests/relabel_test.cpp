// Relabelling recorded states with the other objects of their scene: the choices are the
// recorded one first, then training instructions that pick out exactly one object, each
// labelled with the oracle's action towards that object from the replayed state; test
// instructions never appear; batches show the drawn choice; the trainer records the option.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <set>

#include "bench/train_memory_bench.hpp"
#include "generator/catalog.hpp"
#include "generator/recorder.hpp"
#include "generator/world.hpp"
#include "oracle/demonstrations.hpp"
#include "oracle/oracle.hpp"
#include "tests/scratch_test.hpp"
#include "train/batches.hpp"
#include "train/checkpoint.hpp"
#include "train/episode_batches.hpp"
#include "train/relabel.hpp"
#include "train/trainer.hpp"
#include "tests/earlier_settings.hpp"

namespace raygate {
namespace {

class RelabelTest : public ScratchTest {
 protected:
  RelabelTest() : ScratchTest("relabel") {}

  std::string shard(Mode mode, int episodes, const std::string& name = "data", double oracle_margin = 8) {
    GenerateOptions o;
    o.config.width = 80;
    o.config.height = 45;
    o.config.oracle_margin = oracle_margin;
    o.mode = mode;
    o.episodes = episodes;
    o.seed = 21;
    o.out_dir = path(name);
    o.threads = 2;
    generate_shard(o);
    return o.out_dir;
  }
};

int fitting_slot(const Instruction& ins, const dataset::EpisodeRecord& e, const Catalog& catalog) {
  std::vector<const ObjectKind*> scene;
  for (const auto& o : e.objects) scene.push_back(&catalog.object(o.object_id));
  int slot = -1, count = 0;
  for (int i = 0; i < kObjectsPerEpisode; ++i)
    if (fits(ins.description, *scene[i], scene)) {
      slot = i;
      ++count;
    }
  return count == 1 ? slot : -1;
}

TEST_F(RelabelTest, ChoicesAreTheRecordedOneThenTrainInstructionsForOneObjectEach) {
  const Catalog& catalog = Catalog::standard();
  for (Mode mode : {Mode::Easy, Mode::Hard}) {
    const train::TrainingData data({shard(mode, 20, to_string(mode))});
    const train::Relabels relabels(data, 2);
    const auto& reader = data.shards()[0];
    size_t other_targets = 0;
    for (uint32_t row = 0; row < reader.num_steps(); ++row) {
      const train::StateRef ref{0, row};
      const auto& step = data.step(ref);
      const auto& episode = data.episode(ref);
      const auto& choices = relabels.choices(ref);
      ASSERT_FALSE(choices.empty());
      EXPECT_EQ(choices[0].instruction_id, episode.instruction_id);
      EXPECT_EQ(choices[0].label, step.oracle_action);
      std::set<int> seen;
      for (const auto& c : choices) {
        const Instruction& ins = catalog.instruction(c.instruction_id);
        EXPECT_EQ(ins.split, Split::Train) << ins.text << ": a test instruction must never be trained on";
        EXPECT_TRUE(seen.insert(c.instruction_id).second) << ins.text << " twice";
        const int slot = fitting_slot(ins, episode, catalog);
        EXPECT_GE(slot, 0) << ins.text << " does not pick out one object";
        other_targets += slot != episode.target_slot;
      }
    }
    EXPECT_GT(relabels.mean_choices(), 3) << to_string(mode) << ": five objects, several instructions each";
    EXPECT_GT(other_targets, reader.num_steps()) << "most states teach other objects too";
  }
}

// At the easy start the agent faces +x with the objects in a row ahead of it: the centre
// object is straight ahead, the others to its left (larger y, counter-clockwise) or right.
TEST_F(RelabelTest, LabelsPointAtTheRelabelledObject) {
  const Catalog& catalog = Catalog::standard();
  const train::TrainingData data({shard(Mode::Easy, 30)});
  const train::Relabels relabels(data, 1);
  const auto& reader = data.shards()[0];
  int checked = 0;
  for (const auto& episode : reader.episodes()) {
    const train::StateRef start{0, static_cast<uint32_t>(episode.first_step)};
    for (const auto& c : relabels.choices(start)) {
      const int slot = fitting_slot(catalog.instruction(c.instruction_id), episode, catalog);
      const double dy = episode.objects[slot].y - episode.agent_y;
      const Action expected = std::abs(dy) < 1 ? Action::Forward : dy > 0 ? Action::TurnLeft : Action::TurnRight;
      EXPECT_EQ(static_cast<int>(c.label), static_cast<int>(expected))
          << catalog.instruction(c.instruction_id).text << " at slot " << slot;
      ++checked;
    }
  }
  EXPECT_GT(checked, 30 * 3);
}

// Walks every recorded state of the shard's episodes, replayed under `config`, and calls
// visit(scene with the choice's object as target, state, the choice's label) for each choice.
void for_each_choice(const train::TrainingData& data, const train::Relabels& relabels, const EnvConfig& config,
                     const std::function<void(const Episode&, const AgentState&, Action)>& visit) {
  const auto& reader = data.shards()[0];
  const Catalog& catalog = Catalog::standard();
  for (const auto& rec : reader.episodes()) {
    const Episode e = train::replay_episode(config, rec);
    AgentState s = initial_state(e);
    for (int k = 0; k < rec.length; ++k) {
      const train::StateRef ref{0, static_cast<uint32_t>(rec.first_step + k)};
      for (const auto& c : relabels.choices(ref)) {
        Episode other = e;
        other.target_slot = fitting_slot(catalog.instruction(c.instruction_id), rec, catalog);
        visit(other, s, static_cast<Action>(c.label));
      }
      step(config, e, s, static_cast<Action>(reader.steps()[ref.row].action));
    }
  }
}

TEST_F(RelabelTest, LaterStatesAgreeWithTheOracleOnTheReplayedPose) {
  const EnvConfig config = [] {
    EnvConfig c;
    c.width = 80;
    c.height = 45;
    return c;
  }();
  const Oracle oracle(config);
  const train::TrainingData data({shard(Mode::Hard, 10)});
  const train::Relabels relabels(data, 2);
  for (const auto& rec : data.shards()[0].episodes()) {  // the generator remakes each scene
    const Episode e = make_episode(config, parse_mode(rec.mode), parse_split(rec.split), rec.seed);
    for (int i = 0; i < kObjectsPerEpisode; ++i) {
      ASSERT_EQ(e.objects[i].object_id, rec.objects[i].object_id);
      ASSERT_NEAR(e.objects[i].x, rec.objects[i].x, 1e-3);
    }
    ASSERT_EQ(e.target_slot, rec.target_slot);
  }
  int checked = 0;
  for_each_choice(data, relabels, config, [&](const Episode& other, const AgentState& s, Action label) {
    EXPECT_EQ(static_cast<int>(label), static_cast<int>(oracle.action(other, s)));
    ++checked;
  });
  EXPECT_GT(checked, 100);
}

// A shard labelled by an oracle with a wider margin is relabelled by that oracle, not the
// default one: the margin travels in the shard's EnvConfig.
TEST_F(RelabelTest, LabelsUseTheShardsOracleMargin) {
  EnvConfig wide_config, narrow_config;
  wide_config.width = narrow_config.width = 80;
  wide_config.height = narrow_config.height = 45;
  wide_config.oracle_margin = 24;
  const Oracle wide(wide_config), narrow(narrow_config);
  const train::TrainingData data({shard(Mode::Medium, 30, "wide", 24)});
  const train::Relabels relabels(data, 2);
  int checked = 0, narrow_differs = 0;
  for_each_choice(data, relabels, wide_config, [&](const Episode& other, const AgentState& s, Action label) {
    EXPECT_EQ(static_cast<int>(label), static_cast<int>(wide.action(other, s)));
    narrow_differs += label != narrow.action(other, s);
    ++checked;
  });
  EXPECT_GT(checked, 300);
  EXPECT_GT(narrow_differs, 0) << "the margins agree everywhere here, so the test tells nothing";
}

// Rows keep positions as float32; the replay starts from the generator's doubles for the
// row's seed, and from the row itself when the seed does not regenerate it.
TEST_F(RelabelTest, ReplayStartsFromTheGeneratedEpisodeNotTheRoundedRow) {
  EnvConfig config;
  config.width = 80;
  config.height = 45;
  const train::TrainingData data({shard(Mode::Medium, 5)});
  int exact = 0;
  for (const auto& rec : data.shards()[0].episodes()) {
    const Episode generated = make_episode(config, parse_mode(rec.mode), parse_split(rec.split), rec.seed);
    const Episode replayed = train::replay_episode(config, rec);
    for (int i = 0; i < kObjectsPerEpisode; ++i) {
      EXPECT_EQ(replayed.objects[i].x, generated.objects[i].x);  // bit for bit, not to float precision
      EXPECT_EQ(replayed.objects[i].y, generated.objects[i].y);
      exact += generated.objects[i].x != static_cast<double>(static_cast<float>(generated.objects[i].x));
    }
    EXPECT_EQ(replayed.target_slot, rec.target_slot);

    dataset::EpisodeRecord foreign = rec;  // a scene the seed does not make
    foreign.objects[0].x += 7;
    const Episode as_recorded = train::replay_episode(config, foreign);
    EXPECT_EQ(as_recorded.objects[0].x, static_cast<double>(foreign.objects[0].x));
    EXPECT_EQ(as_recorded.objects[1].x, static_cast<double>(rec.objects[1].x));
  }
  EXPECT_GT(exact, 0) << "medium's positions are not floats, so the test tells the two apart";
}

TEST_F(RelabelTest, BatchesShowThePlannedChoice) {
  const Catalog& catalog = Catalog::standard();
  const train::TrainingData data({shard(Mode::Easy, 8)});
  const train::Relabels relabels(data, 1);
  const auto states = data.all_states();
  const auto plan = train::relabel_plan(relabels, states, 0.5, 5, 0);
  EXPECT_EQ(plan, train::relabel_plan(relabels, states, 0.5, 5, 0)) << "seeded by (seed, epoch) only";
  EXPECT_NE(plan, train::relabel_plan(relabels, states, 0.5, 5, 1));
  size_t others = 0;
  for (size_t i = 0; i < states.size(); ++i) {
    ASSERT_LT(plan[i], relabels.choices(states[i]).size());
    others += plan[i] != 0;
  }
  EXPECT_NEAR(double(others) / states.size(), 0.5, 0.2) << "about the share asked for";
  for (uint32_t c : train::relabel_plan(relabels, states, 0, 5, 0)) EXPECT_EQ(c, 0u);
  for (uint32_t c : train::relabel_plan(relabels, states, 1, 5, 0)) EXPECT_NE(c, 0u);

  train::BatchPlan shown;
  shown.states = states;
  shown.batch_size = 4;
  shown.prefetch = false;
  shown.relabels = &relabels;
  shown.relabel_choice = plan;
  train::BatchStream stream(data, std::move(shown));
  train::Batch b;
  size_t i = 0;
  while (stream.next(b))
    for (int k = 0; k < b.size; ++k, ++i) {
      const auto& c = relabels.choices(states[i])[plan[i]];
      EXPECT_EQ(b.labels[k], c.label);
      EXPECT_EQ(b.tokens[k], catalog.instruction(c.instruction_id).tokens);
    }
  EXPECT_EQ(i, states.size());
}

// The recurrent network's batches: one draw per episode, shown at each of its steps, so an
// episode keeps one instruction and that instruction's labels from start to end.
TEST_F(RelabelTest, AWholeEpisodeKeepsOneChoiceAtEveryStep) {
  const Catalog& catalog = Catalog::standard();
  const train::TrainingData data({shard(Mode::Easy, 12)});
  const train::Relabels relabels(data, 1);
  const auto episodes = train::episodes_of(data, data.all_states());
  train::BatchPlan plan = train::episode_plan(episodes, 16, true, false, 5, 0);
  const auto choices = train::episode_relabel_plan(relabels, plan.states, plan.episode_lengths, 0.5, 5, 0);
  EXPECT_EQ(choices, train::episode_relabel_plan(relabels, plan.states, plan.episode_lengths, 0.5, 5, 0));
  for (uint32_t c : train::episode_relabel_plan(relabels, plan.states, plan.episode_lengths, 0, 5, 0)) EXPECT_EQ(c, 0u);
  size_t first = 0, relabelled = 0, kept = 0;
  for (uint32_t n : plan.episode_lengths) {
    ASSERT_LT(choices[first], relabels.choices(plan.states[first]).size());
    for (size_t i = first; i < first + n; ++i) EXPECT_EQ(choices[i], choices[first]) << "one choice per episode";
    (choices[first] != 0 ? relabelled : kept) += 1;
    first += n;
  }
  EXPECT_GT(relabelled, 0u);
  EXPECT_GT(kept, 0u);
  EXPECT_THROW(train::episode_relabel_plan(relabels, plan.states, {1}, 0.5, 5, 0), std::invalid_argument);

  const std::vector<train::StateRef> states = plan.states;
  plan.prefetch = false;
  plan.relabels = &relabels;
  plan.relabel_choice = choices;
  train::BatchStream stream(data, std::move(plan));
  train::Batch b;
  size_t i = 0;
  while (stream.next(b)) {
    const auto instructions = train::episode_instructions(b);
    size_t row = 0;
    for (size_t e = 0; e < b.lengths.size(); ++e)
      for (int t = 0; t < b.lengths[e]; ++t, ++row, ++i) {
        const auto& c = relabels.choices(states[i])[choices[i]];
        EXPECT_EQ(b.labels[row], c.label);
        EXPECT_EQ(instructions[e], catalog.instruction(c.instruction_id).tokens);
      }
  }
  EXPECT_EQ(i, states.size());
}

// ga-lstm trains with relabelled episodes (TrainConfig::relabel) and records the share.
TEST_F(RelabelTest, TheRecurrentNetworkTrainsOnRelabelledEpisodes) {
  train::TrainOptions o;
  o.model = train::ModelKind::ga_lstm;
  o.config = train::TrainConfig().whole_episodes();
  o.config.relabel = 0.5;
  o.config.epochs = 1;
  o.config.val_fraction = 0.2;
  o.data = {shard(Mode::Easy, 6)};
  o.out = path("r.h5");
  o.threads = 1;
  o.progress = false;
  const train::TrainResult r = train::train(o);
  ASSERT_EQ(r.epochs_done, 1);
  EXPECT_TRUE(std::isfinite(r.epochs.back().train_loss));
  EXPECT_EQ(train::TrainOptions::from_json(train::load_checkpoint_header(o.out).train_config_json).config.relabel, 0.5);
}

// More instructions per frame: each state's frame appears once in the batch, followed by
// samples for the planned choice and distinct extra ones, each with its own label.
TEST_F(RelabelTest, BatchesShowExtraChoicesWithTheSameFrame) {
  const Catalog& catalog = Catalog::standard();
  const train::TrainingData data({shard(Mode::Easy, 8)});
  const train::Relabels relabels(data, 1);
  const auto states = data.all_states();
  const auto plan = train::relabel_plan(relabels, states, 0.5, 5, 0);
  const int extra = 3;
  const auto more = train::extra_choices(relabels, states, plan, extra, 5, 0);
  ASSERT_EQ(more.size(), states.size() * extra);
  EXPECT_EQ(more, train::extra_choices(relabels, states, plan, extra, 5, 0)) << "seeded by (seed, epoch) only";
  EXPECT_NE(more, train::extra_choices(relabels, states, plan, extra, 5, 1));
  size_t drawn = 0, possible = 0;
  for (size_t i = 0; i < states.size(); ++i) {
    std::set<uint32_t> seen{plan[i]};
    const size_t n = relabels.choices(states[i]).size();
    possible += std::min<size_t>(extra, n - 1);
    for (int k = 0; k < extra; ++k) {
      const uint32_t c = more[i * extra + k];
      if (c == train::kNoChoice) continue;
      ASSERT_LT(c, n);
      EXPECT_TRUE(seen.insert(c).second) << "state " << i << " shows choice " << c << " twice";
      ++drawn;
    }
  }
  EXPECT_EQ(drawn, possible) << "as many extra choices as each state has, up to the number asked for";

  std::vector<uint8_t> mirrored(states.size(), 0);
  for (size_t i = 0; i < states.size(); i += 2) mirrored[i] = 1;
  train::BatchPlan alone;
  alone.states = states;
  alone.batch_size = 4;
  alone.prefetch = false;
  alone.mirrored = mirrored;
  alone.relabels = &relabels;
  alone.relabel_choice = plan;
  train::BatchPlan shared = alone;  // the same, with the extra choices, read ahead
  shared.prefetch = true;
  shared.extra = extra;
  shared.extra_choice = more;
  train::BatchStream stream(data, std::move(shared)), single(data, std::move(alone));
  train::Batch b, one;
  size_t i = 0;
  while (stream.next(b)) {
    ASSERT_TRUE(single.next(one));
    ASSERT_EQ(b.frames, one.size);
    EXPECT_EQ(b.images, one.images) << "each frame once, as without extra choices";
    ASSERT_EQ(b.frame_of.size(), static_cast<size_t>(b.size));
    int row = 0;
    for (int f = 0; f < b.frames; ++f, ++i) {
      std::vector<uint32_t> shown{plan[i]};
      for (int k = 0; k < extra; ++k)
        if (more[i * extra + k] != train::kNoChoice) shown.push_back(more[i * extra + k]);
      for (uint32_t choice : shown) {
        ASSERT_LT(row, b.size);
        const auto& c = relabels.choices(states[i])[choice];
        EXPECT_EQ(b.frame_of[row], f);
        EXPECT_EQ(b.states[row], states[i]);
        EXPECT_EQ(b.labels[row], mirrored[i] ? train::mirror_label(c.label) : c.label);
        EXPECT_EQ(b.tokens[row], catalog.instruction(c.instruction_id).tokens);
        ++row;
      }
    }
    EXPECT_EQ(row, b.size);
  }
  EXPECT_EQ(i, states.size());
  train::BatchPlan missing;
  missing.states = states;
  missing.batch_size = 4;
  missing.prefetch = false;
  missing.relabels = &relabels;
  missing.relabel_choice = plan;
  missing.extra = extra;
  missing.extra_choice.clear();
  EXPECT_THROW(train::BatchStream(data, std::move(missing)), std::invalid_argument);
}

// A relabelled sample names each object of its scene in proportion to the instructions that
// name it: the draw is uniform among the state's instructions.
TEST_F(RelabelTest, TheDrawIsUniformAmongTheInstructions) {
  const train::TrainingData data({shard(Mode::Medium, 12)});
  const train::Relabels relabels(data, 1);
  // A state whose other choices name several objects, some by more instructions than others.
  train::StateRef uneven{};
  std::map<int, int> per_slot;
  bool found = false;
  for (const train::StateRef s : data.all_states()) {
    std::map<int, int> count;
    const auto& choices = relabels.choices(s);
    for (size_t c = 1; c < choices.size(); ++c) ++count[choices[c].slot];
    int low = 1 << 20, high = 0;
    for (auto [slot, n] : count) low = std::min(low, n), high = std::max(high, n);
    if (count.size() >= 3 && high >= 3 * low) {
      uneven = s, per_slot = count, found = true;
      break;
    }
  }
  ASSERT_TRUE(found) << "no state with uneven instructions per object in 12 medium episodes";
  const std::vector<train::StateRef> one(400, uneven);
  const auto& choices = relabels.choices(uneven);
  const double others = static_cast<double>(choices.size() - 1);
  std::map<int, int> drawn;
  for (const uint32_t c : train::relabel_plan(relabels, one, 1, 5, 0)) {
    ASSERT_GE(c, 1u);
    ASSERT_LT(c, choices.size());
    ++drawn[choices[c].slot];
  }
  for (auto [slot, n] : per_slot)
    EXPECT_NEAR(drawn[slot] / 400.0, n / others, 0.08) << "object " << slot << " has " << n << " of " << others << " choices";
}

TEST_F(RelabelTest, ShardsWithoutAWorldAreRefusedByName) {
  const std::string dir = path("synthetic");
  bench::write_synthetic_shard(dir, "synthetic", bench::SyntheticDataOptions{3, 3, 45, 80, 1});
  const train::TrainingData data({dir});
  try {
    train::Relabels relabels(data, 1);
    FAIL() << "relabelled a shard that records no world";
  } catch (const dataset::DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find(data.shards()[0].path()), std::string::npos) << e.what();
  }
}

TEST_F(RelabelTest, TheTrainerRecordsAndResumesTheOption) {
  train::TrainOptions o;
  o.config = test::earlier_train_settings();
  o.config.relabel = 0.5;
  EXPECT_EQ(train::TrainOptions::from_json(o.to_json()).config.relabel, 0.5);
  o.config.frame_instructions = 3;
  EXPECT_EQ(train::TrainOptions::from_json(o.to_json()).config.frame_instructions, 3);
  o.data = {shard(Mode::Easy, 10)};
  o.out = path("a.h5");
  o.config.epochs = 1;
  o.config.batch = 8;
  o.threads = 1;
  o.config.val_fraction = 0.2;
  o.progress = false;
  const train::TrainResult r = train::train(o);
  EXPECT_EQ(r.epochs_done, 1);
  train::TrainOptions resume = o;
  resume.config.relabel = 0.25;
  resume.resume = o.out;
  resume.out = path("b.h5");
  resume.config.epochs = 2;
  try {
    train::train(resume);
    FAIL() << "resumed a relabelled run with another share";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("--relabel"), std::string::npos) << e.what();
  }
  resume.config.relabel = o.config.relabel;
  resume.config.frame_instructions = 2;
  try {
    train::train(resume);
    FAIL() << "resumed with another number of instructions per frame";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("--frame-instructions"), std::string::npos) << e.what();
  }
  resume.config.frame_instructions = o.config.frame_instructions;
  EXPECT_EQ(train::train(resume).epochs_done, 2) << "the same options resume";
}

}  // namespace
}  // namespace raygate
