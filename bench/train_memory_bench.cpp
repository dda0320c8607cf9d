#include "bench/train_memory_bench.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>  // before dataset/shard.hpp, which uses std::runtime_error without it

#include <nlohmann/json.hpp>

#include "dataset/shard.hpp"
#include "generator/catalog.hpp"
#include "generator/config.hpp"
#include "generator/random.hpp"

namespace raygate::bench {
namespace fs = std::filesystem;

std::string write_synthetic_shard(const std::string& dir, const std::string& name,
                                  const SyntheticDataOptions& o) {
  if (o.episodes <= 0 || o.steps_per_episode <= 0) throw std::invalid_argument("synthetic data needs episodes and steps");
  fs::create_directories(dir);
  EnvConfig env;
  env.height = o.height;
  env.width = o.width;
  dataset::ShardMeta meta;
  meta.config_json = nlohmann::json({{"env", env.to_json()}, {"synthetic", true}}).dump();
  meta.tool_version = RAYGATE_VERSION;
  meta.height = o.height;
  meta.width = o.width;
  meta.vocabulary = Catalog::standard().vocabulary();
  const std::string path = (fs::path(dir) / (name + ".h5")).string();
  dataset::ShardWriter writer(path, meta);
  const Catalog& catalog = Catalog::standard();
  const std::vector<int> train_ids = catalog.instructions_of(Split::Train);
  Random rng(o.seed);
  const size_t frame = static_cast<size_t>(o.height) * o.width * 3;
  std::vector<uint8_t> frames(frame * o.steps_per_episode);
  for (int e = 0; e < o.episodes; ++e) {
    dataset::EpisodeRecord ep;
    ep.seed = o.seed * 1000003 + e;
    ep.mode = "easy";
    ep.split = "train";
    const Instruction& ins = catalog.instruction(train_ids[rng.below(train_ids.size())]);
    ep.instruction_id = ins.id;
    ep.instruction = ins.text;
    ep.tokens.assign(ins.tokens.begin(), ins.tokens.end());
    ep.target_object = 0;
    ep.target_slot = 0;
    for (int i = 0; i < dataset::kObjectsPerEpisode; ++i) ep.objects[i] = {i, 256.0f, 64.0f + 64.0f * i};
    ep.agent_x = 128;
    ep.agent_y = 192;
    ep.outcome = "success";
    ep.length = o.steps_per_episode;
    std::vector<dataset::StepRecord> steps(o.steps_per_episode);
    for (int s = 0; s < o.steps_per_episode; ++s) {
      const int action = static_cast<int>(rng.below(3));
      steps[s].oracle_action = steps[s].action = static_cast<uint8_t>(action);
      steps[s].actor = 0;
      steps[s].step = static_cast<uint16_t>(s);
      // The bar's third: 0 left, 1 right, 2 centre; its width a sixth of the frame.
      const int third = action == 0 ? 0 : action == 1 ? 2 : 1;
      const int bar0 = third * o.width / 3 + o.width / 12, bar1 = bar0 + std::max(1, o.width / 6);
      uint8_t* f = frames.data() + frame * s;
      for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x) {
          const bool bar = x >= bar0 && x < bar1;
          const uint64_t r = rng.next();
          for (int c = 0; c < 3; ++c)
            f[(static_cast<size_t>(y) * o.width + x) * 3 + c] =
                static_cast<uint8_t>(bar ? 200 + (r >> (8 * c)) % 56 : (r >> (8 * c)) % 80);
        }
    }
    writer.add_episode(ep, steps, frames.data());
  }
  writer.commit();
  return path;
}

namespace {

std::string self_exe() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the raygate binary (/proc/self/exe)");
  return p.string();
}

// Runs argv as a child with stdout/stderr to `log`; returns its rusage. Throws on failure.
rusage run_child(const std::vector<std::string>& argv, const std::string& log, double& seconds) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid) throw std::runtime_error("wait4 failed");
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::string cmd;
    for (const auto& a : argv) cmd += (cmd.empty() ? "" : " ") + a;
    throw std::runtime_error("benchmark child failed (see " + log + "): " + cmd);
  }
  return usage;
}

}  // namespace

TrainMemoryReport run_train_memory_bench(const TrainMemoryOptions& o) {
  if (o.shard_counts.empty()) throw std::invalid_argument("no shard counts to compare");
  const std::string exe = o.raygate.empty() ? self_exe() : o.raygate;
  const fs::path work = o.work_dir.empty()
                            ? fs::temp_directory_path() / ("raygate_memory_bench_" + std::to_string(getpid()))
                            : fs::path(o.work_dir);
  fs::create_directories(work);
  int most = 0;
  for (int c : o.shard_counts) {
    if (c <= 0) throw std::invalid_argument("shard counts must be positive");
    most = std::max(most, c);
  }
  std::vector<std::string> shards;
  for (int i = 0; i < most; ++i) {
    SyntheticDataOptions d = o.data;
    d.seed = o.data.seed + static_cast<uint64_t>(i);
    char name[32];
    std::snprintf(name, sizeof name, "shard-%03d", i);
    const fs::path existing = work / "data" / (std::string(name) + ".h5");
    shards.push_back(fs::exists(existing) ? existing.string() : write_synthetic_shard((work / "data").string(), name, d));
  }
  TrainMemoryReport report;
  const double frame_mb = static_cast<double>(o.data.height) * o.data.width * 3 / 1e6;
  for (int c : o.shard_counts) {
    std::vector<std::string> argv = {exe, "train", "--data"};
    for (int i = 0; i < c; ++i) argv.push_back(shards[i]);
    const std::string out = (work / ("ckpt-" + std::to_string(c) + ".h5")).string();
    for (const std::string& a :
         {std::string("--recipe"), std::string("paper"),  // synthetic frames: no scenes to relabel or mirror
          std::string("--model"), o.model, std::string("--epochs"), std::to_string(o.epochs), std::string("--batch"),
          std::to_string(o.batch), std::string("--val-fraction"), std::string("0.1"), std::string("--threads"),
          std::to_string(o.threads > 0 ? o.threads : static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN))),
          std::string("--out"), out})
      argv.push_back(a);
    TrainMemoryRun run;
    run.shards = c;
    run.states = static_cast<size_t>(c) * o.data.episodes * o.data.steps_per_episode;
    run.raw_frame_mb = static_cast<double>(run.states) * frame_mb;
    const rusage usage = run_child(argv, (work / ("train-" + std::to_string(c) + ".log")).string(), run.seconds);
    run.max_rss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
    report.runs.push_back(run);
    report.command.clear();
    for (const auto& a : argv) report.command += (report.command.empty() ? "" : " ") + a;
  }
  const auto& lo = report.runs.front();
  const auto& hi = report.runs.back();
  if (hi.raw_frame_mb > lo.raw_frame_mb)
    report.growth_per_raw_mb = (hi.max_rss_mb - lo.max_rss_mb) / (hi.raw_frame_mb - lo.raw_frame_mb);
  if (!o.keep && o.work_dir.empty()) fs::remove_all(work);
  return report;
}

std::string to_json(const TrainMemoryReport& r) {
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& x : r.runs)
    runs.push_back({{"shards", x.shards},
                    {"states", x.states},
                    {"raw_frame_mb", x.raw_frame_mb},
                    {"max_rss_mb", x.max_rss_mb},
                    {"seconds", x.seconds}});
  return nlohmann::json({{"runs", runs}, {"rss_growth_per_raw_frame_mb", r.growth_per_raw_mb}, {"command", r.command}})
      .dump();
}

std::string to_text(const TrainMemoryReport& r) {
  std::ostringstream s;
  char line[160];
  std::snprintf(line, sizeof line, "%7s %8s %14s %12s %9s\n", "shards", "states", "raw frames MB", "max RSS MB", "seconds");
  s << line;
  for (const auto& x : r.runs) {
    std::snprintf(line, sizeof line, "%7d %8zu %14.1f %12.1f %9.1f\n", x.shards, x.states, x.raw_frame_mb,
                  x.max_rss_mb, x.seconds);
    s << line;
  }
  std::snprintf(line, sizeof line,
                "peak RSS grows %.3f MB per MB of added raw frames (0 = bounded; 1 = every frame held)\n",
                r.growth_per_raw_mb);
  s << line;
  s << "last command: " << r.command << "\n";
  return s.str();
}

}  // namespace raygate::bench
