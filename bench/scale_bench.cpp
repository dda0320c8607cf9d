#include "bench/scale_bench.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "dataset/shard.hpp"

namespace raygate::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct Scratch {
  Scratch() {
    std::string tmpl = (fs::temp_directory_path() / "raygate-bench-scale-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("cannot create a folder under " + tmpl);
    path = tmpl;
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path path;
};

// Runs `command`, returns its stdout; stderr goes to `err`, whose last line a failure names.
std::string run(const std::string& command, const fs::path& err) {
  std::string out;
  FILE* p = ::popen((command + " 2> " + err.string()).c_str(), "r");
  if (!p) throw std::runtime_error("cannot start " + command);
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  if (::pclose(p) != 0) {
    std::ifstream in(err);
    std::string line, last;
    while (std::getline(in, line))
      if (!line.empty()) last = line;
    throw std::runtime_error("bench scale: `" + command + "` failed: " + last);
  }
  return out;
}

std::string mpirun(int ranks) {
  // Open MPI refuses root unless told; our machines run as root.
  const std::string root = ::geteuid() == 0 ? "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " : "";
  return root + "mpirun -np " + std::to_string(ranks) + " ";
}

uint64_t frames_in(const fs::path& dir) {
  uint64_t n = 0;
  for (const std::string& shard : dataset::list_shards(dir.string())) n += dataset::ShardReader(shard).num_steps();
  return n;
}

json to_json(const ScaleRun& r) {
  return {{"ranks", r.ranks}, {"threads", r.threads}, {"seconds", r.seconds}, {"rate", r.rate},
          {"allreduce_seconds", r.allreduce_seconds}, {"wait_seconds", r.wait_seconds}};
}

}  // namespace

ScaleBenchResult run_scale_bench(const ScaleBenchOptions& o) {
  if (o.ranks < 2) throw std::invalid_argument("--ranks must be at least 2");
  if (o.batch < o.ranks) throw std::invalid_argument("--batch must be at least --ranks");
  ScaleBenchResult r;
  r.ranks = o.ranks;
  r.episodes = o.generate_episodes;
  Scratch scratch;
  const std::string bin = o.binary;
  const fs::path err = scratch.path / "stderr.txt";

  auto generate = [&](const std::string& launcher, int threads, const std::string& out) {
    ScaleRun run_result;
    const auto t0 = Clock::now();
    run(launcher + bin + " generate --mode hard --episodes " + std::to_string(o.generate_episodes) +
            " --seed 1 --quiet --threads " + std::to_string(threads) + " --out " + (scratch.path / out).string(),
        err);
    run_result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.frames = frames_in(scratch.path / out);
    run_result.rate = static_cast<double>(r.frames) / run_result.seconds;
    run_result.threads = threads;
    return run_result;
  };
  r.generate_one = generate("", o.ranks, "gen-one");
  r.generate_many = generate(mpirun(o.ranks), 1, "gen-many");
  r.generate_many.ranks = o.ranks;

  const fs::path data = scratch.path / "train-data";
  run(bin + " generate --mode easy --episodes " + std::to_string(o.train_episodes) + " --seed 2 --quiet --out " +
          data.string(),
      err);
  auto train = [&](const std::string& launcher, int threads, const std::string& out) {
    const json j = json::parse(run(launcher + bin + " train --data " + data.string() + " --epochs 1 --batch " +
                                       std::to_string(o.batch) + " --quiet --json --threads " +
                                       std::to_string(threads) + " --out " + (scratch.path / out).string(),
                                   err));
    const json& epoch = j.at("epochs").at(0);
    ScaleRun run_result;
    run_result.threads = threads;
    run_result.seconds = epoch.at("seconds").get<double>();
    run_result.rate = epoch.at("samples_per_second").get<double>();
    run_result.allreduce_seconds = epoch.value("allreduce_seconds", 0.0);
    run_result.wait_seconds = epoch.value("wait_seconds", 0.0);
    r.train_states = j.at("train_states").get<uint64_t>();
    return run_result;
  };
  r.train_one = train("", o.ranks, "one.h5");
  r.train_many = train(mpirun(o.ranks), 1, "many.h5");
  r.train_many.ranks = o.ranks;
  r.steps = (r.train_states + static_cast<uint64_t>(o.batch) - 1) / static_cast<uint64_t>(o.batch);

  r.generate_efficiency = r.generate_many.rate / r.generate_one.rate;
  r.train_efficiency = r.train_many.rate / r.train_one.rate;
  r.allreduce_ms_per_step = 1e3 * r.train_many.allreduce_seconds / static_cast<double>(r.steps);
  r.allreduce_share = r.train_many.allreduce_seconds / r.train_many.seconds;
  r.wait_ms_per_step = 1e3 * r.train_many.wait_seconds / static_cast<double>(r.steps);
  r.wait_share = r.train_many.wait_seconds / r.train_many.seconds;
  return r;
}

nlohmann::json ScaleBenchResult::to_json() const {
  return {{"ranks", ranks},
          {"generate", {{"episodes", episodes}, {"frames", frames}, {"one_process", bench::to_json(generate_one)},
                        {"mpi", bench::to_json(generate_many)}, {"efficiency", generate_efficiency}}},
          {"train", {{"states", train_states}, {"steps", steps}, {"one_process", bench::to_json(train_one)},
                     {"mpi", bench::to_json(train_many)}, {"efficiency", train_efficiency},
                     {"allreduce_ms_per_step", allreduce_ms_per_step}, {"allreduce_share", allreduce_share},
                     {"wait_ms_per_step", wait_ms_per_step}, {"wait_share", wait_share}}}};
}

std::string ScaleBenchResult::to_text() const {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "generation (%llu hard frames):   1 process x %d threads %8.1f frames/s   %d ranks x 1 thread "
                "%8.1f frames/s   efficiency %.3f\n"
                "training (1 epoch, %llu states): 1 process x %d threads %8.1f states/s   %d ranks x 1 thread "
                "%8.1f states/s   efficiency %.3f\n"
                "allreduce: %.1f ms per step (%llu steps), %.1f%% of the %d-rank epoch; waiting for the slower "
                "rank before it %.1f ms per step, %.1f%%\n",
                static_cast<unsigned long long>(frames), ranks, generate_one.rate, ranks, generate_many.rate,
                generate_efficiency, static_cast<unsigned long long>(train_states), ranks, train_one.rate, ranks,
                train_many.rate, train_efficiency, allreduce_ms_per_step, static_cast<unsigned long long>(steps),
                100 * allreduce_share, ranks, wait_ms_per_step, 100 * wait_share);
  return buf;
}

}  // namespace raygate::bench
