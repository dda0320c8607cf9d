#pragma once
// Subcommands register themselves: each app/<name>.cpp adds its own subcommand, so main
// only parses and dispatches.
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace raygate::app {

using CommandSetup = std::function<void(CLI::App& root)>;

// Called from a static initialiser in each command file; returns a dummy for that.
int register_command(const std::string& name, CommandSetup setup);
// The `bench` parent command, created on first use, for `raygate bench <what>`.
CLI::App& bench_command(CLI::App& root);

}  // namespace raygate::app

#define RAYGATE_COMMAND(name, fn) \
  static const int raygate_registered_##fn = ::raygate::app::register_command(name, fn)
