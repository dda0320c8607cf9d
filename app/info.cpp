// `raygate info DIR|FILE [--json]`: what a dataset holds.
#include <cstdio>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "dataset/summary.hpp"

namespace raygate::app {
namespace {

void add_info(CLI::App& root) {
  auto* cmd = root.add_subcommand(
      "info", "Summarise a dataset folder or shard: episodes, steps, action histograms, actor shares, "
              "instructions, modes, splits, outcome rates, mean episode length, bytes on disk vs raw frames");
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("path", *path, "Dataset folder (every complete *.h5 in it) or one shard file")->required();
  cmd->add_flag("--json", *json, "Print one JSON object instead of text");
  cmd->callback([=] {
    const dataset::DatasetSummary s = dataset::summarize(*path);
    const std::string out = *json ? dataset::to_json(s).dump(2) + "\n" : dataset::to_text(s);
    std::fputs(out.c_str(), stdout);
  });
}

}  // namespace

RAYGATE_COMMAND("info", add_info);

}  // namespace raygate::app
