// raygate: the command line. Parsing and dispatch only; each subcommand lives in its own
// file and reports failures by throwing: main prints one line and exits non-zero.
#include <cstdio>
#include <exception>
#include <map>

#include "app/command.hpp"

namespace raygate::app {
namespace {
std::map<std::string, CommandSetup>& registry() {
  static std::map<std::string, CommandSetup> commands;  // sorted: stable --help order
  return commands;
}
}  // namespace

int register_command(const std::string& name, CommandSetup setup) {
  registry()[name] = std::move(setup);
  return 0;
}

CLI::App& bench_command(CLI::App& root) {
  for (CLI::App* sub : root.get_subcommands([](CLI::App* a) { return a->get_name() == "bench"; }))
    return *sub;
  CLI::App* bench = root.add_subcommand("bench", "Benchmarks: speed figures with a reference measured in the same run");
  bench->require_subcommand(1);
  return *bench;
}

}  // namespace raygate::app

int main(int argc, char** argv) {
  CLI::App root{"raygate: oracle demonstrations, imitation learning and evaluation for "
                "language-grounded navigation (Chaplot et al., AAAI 2018) in a raycaster world"};
  root.set_version_flag("--version", std::string("raygate ") + RAYGATE_VERSION);
  root.require_subcommand(1);
  for (auto& [name, setup] : raygate::app::registry()) setup(root);
  try {
    root.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return root.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "raygate: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
