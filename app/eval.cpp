// raygate eval: accuracy of a policy on maps from the evaluation seed streams.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "eval/accuracy.hpp"
#include "eval/video.hpp"
#include "oracle/oracle.hpp"
#include "train/learned_policy.hpp"

namespace raygate::app {
namespace {

struct EvalFlags {
  std::string policy = "oracle", oracle = "direct", mode, split = "train";
  std::string checkpoint;  // the learned policy of this checkpoint instead of --policy
  std::string actions = "sample";  // how the learned policy picks its action: as the table scores it
  long long episodes = 500, seed = 0;
  int threads = 0, batch = 64;
  bool json = false;
  std::string video;       // record the first video_episodes episodes here (.mp4 or .png strip)
  int video_episodes = 4;
  EnvFlags env;
};

// The one place that turns flags into the policy under evaluation (a --checkpoint flag
// for the learned policy belongs here too).
std::unique_ptr<Policy> make_policy(const EvalFlags& f, const EnvConfig& config) {
  if (!f.checkpoint.empty())
    return train::load_learned_policy(f.checkpoint, f.threads, train::parse_action_choice(f.actions));
  if (f.policy == "oracle") return std::make_unique<Oracle>(config, parse_oracle_variant(f.oracle));
  throw std::runtime_error("unknown policy '" + f.policy + "' (expected oracle)");
}

void add_eval(CLI::App& root) {
  auto f = std::make_shared<EvalFlags>();
  auto* cmd = root.add_subcommand(
      "eval",
      "Accuracy of a policy over unseen maps: split train = multitask (MT-eval seed stream), split test = "
      "zero-shot (ZSL-eval seed stream); never a training seed. Prints accuracy with a 95% Wilson interval, "
      "mean episode length and how failures ended");
  cmd->add_option("--policy", f->policy, "policy to evaluate: oracle")->capture_default_str();
  cmd->add_option("--oracle", f->oracle, "oracle variant: direct | scan")->capture_default_str();
  cmd->add_option("--checkpoint", f->checkpoint,
                  "evaluate the learned policy of this checkpoint (raygate train) instead of --policy; "
                  "frames are rendered at the checkpoint's image size");
  cmd->add_option("--actions", f->actions,
                  "how the learned policy acts: sample (drawn from the network's probabilities by a coin of episode "
                  "seed and step, so reruns agree; as `raygate table` scores it) | greedy (the most probable action)")
      ->capture_default_str()->check(CLI::IsMember({"greedy", "sample"}));
  cmd->add_option("--mode", f->mode, "easy | medium | hard")->required();
  cmd->add_option("--split", f->split, "train (MT: the 55 train instructions) | test (ZSL: the 15 test ones)")
      ->capture_default_str();
  cmd->add_option("--episodes", f->episodes, "number of episodes (the paper used 100)")->capture_default_str();
  cmd->add_option("--seed", f->seed, "run seed in [0, 2^32)")->capture_default_str();
  cmd->add_option("--threads", f->threads, "threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--batch", f->batch, "episodes stepped in lockstep")->capture_default_str();
  cmd->add_flag("--json", f->json, "print one JSON object (keys accuracy, ci_low, ci_high, episodes, mean_length, "
                                   "wrong_object_rate, timeout_rate, looped_timeout_rate, mode, split, policy, "
                                   "by_target_type, by_instruction, and per episode in order: outcomes, lengths)");
  cmd->add_option("--video", f->video,
                  "record the first --video-episodes episodes: first-person frames beside the bird's-eye map with "
                  "the trajectory, instruction and outcome captioned; out.mp4 (mp4v; a PNG strip if no writer "
                  "opens) or out.png (a strip of tiles)");
  cmd->add_option("--video-episodes", f->video_episodes, "episodes recorded by --video")
      ->capture_default_str()->check(CLI::PositiveNumber);
  add_env_flags(*cmd, f->env);
  cmd->callback([f] {
    EvalOptions o;
    o.config = env_config(f->env);
    o.mode = parse_mode(f->mode);
    o.split = parse_split(f->split);
    o.episodes = positive_count(f->episodes, "--episodes");
    if (o.episodes > kMaxEpisodesPerRun)
      throw std::runtime_error("--episodes must be at most 2^24, got " + std::to_string(o.episodes));
    o.seed = run_seed(f->seed);
    o.threads = thread_count(f->threads);
    o.batch_size = static_cast<int>(positive_count(f->batch, "--batch"));
    auto policy = make_policy(*f, o.config);
    if (auto* learned = dynamic_cast<train::LearnedPolicy*>(policy.get())) {  // render what the network was trained on
      if ((f->env.width && f->env.width != learned->width()) || (f->env.height && f->env.height != learned->height()))
        throw std::runtime_error(f->checkpoint + ": the network takes " + std::to_string(learned->height()) + "x" +
                                 std::to_string(learned->width()) + " frames; drop --width/--height");
      o.config.width = learned->width();
      o.config.height = learned->height();
      o.config.validate();
    }
    // A network parallelises its own batched inference; true-state policies run batches in parallel.
    o.parallelism = policy->needs_frames() ? RolloutParallelism::InsidePolicy : RolloutParallelism::Batches;
    std::unique_ptr<eval::EpisodeRecorder> video;
    if (!f->video.empty()) video = std::make_unique<eval::EpisodeRecorder>(f->video, o.config, f->video_episodes);
    const AccuracyReport r = evaluate_accuracy(o, *policy, video.get(), video != nullptr);
    if (video) {
      const eval::VideoResult v = video->close();
      const std::string fallback = v.fell_back ? " (no mp4 writer, " + v.why_fell_back + ": PNG strip instead)" : "";
      std::fprintf(stderr, "wrote %s: %d frames of %d episodes%s\n", v.path.c_str(), v.frames, video->episodes(),
                   fallback.c_str());
    }
    if (f->json) {
      nlohmann::json j = r.to_json();
      j.update(r.per_episode_json());
      std::printf("%s\n", j.dump().c_str());
    }
    else {
      if (!f->checkpoint.empty())
        std::printf("actions: %s\n", f->actions == "sample"
                                          ? "sampled from the network's probabilities, as the table scores them "
                                            "(--actions greedy: the most probable)"
                                          : "the network's most probable (--actions greedy)");
      std::printf("%s", r.to_text().c_str());
    }
  });
}

}  // namespace

RAYGATE_COMMAND("eval", add_eval);

}  // namespace raygate::app
