// raygate: the command line. Parsing and dispatch only; each subcommand lives in its own
// file and reports failures by throwing: main prints one line and exits non-zero.
#include <hdf5.h>

#include <cstdio>
#include <exception>
#include <limits>
#include <map>
#include <string>

#include "app/command.hpp"
#include "base/error_text.hpp"
#include "base/mpi_job.hpp"
#include "generator/render_kernels.hpp"
#include "train/nn/allocator.hpp"
#include "train/nn/gemm.hpp"

namespace raygate::app {
namespace {
std::map<std::string, CommandSetup>& registry() {
  static std::map<std::string, CommandSetup> commands;  // sorted: stable --help order
  return commands;
}

// CLI11 reports PositiveNumber/NonNegativeNumber failures with std::to_string of the
// bounds ("--batch: Value 0 not in range 0.000000 to 179769313486...000000"); say instead
// what the flag takes, in the words the commands use for their own checks.
std::string range_message(CLI::App& app, const std::string& msg) {
  const std::string bounds = " not in range 0.000000 to " + std::to_string(std::numeric_limits<double>::max());
  const size_t colon = msg.find(": Value "), at = msg.find(bounds);
  if (colon == std::string::npos || at == std::string::npos || at < colon) return msg;
  const std::string flag = msg.substr(0, colon), value = msg.substr(colon + 8, at - colon - 8);
  bool positive = false;
  std::vector<CLI::App*> apps{&app};
  for (size_t i = 0; i < apps.size(); ++i) {  // the parsed subcommands, nested ones too
    for (CLI::App* sub : apps[i]->get_subcommands()) apps.push_back(sub);
    if (CLI::Option* opt = apps[i]->get_option_no_throw(flag)) {
      try {  // CLI11 gives these validators a description, not a name
        for (int k = 0;; ++k)
          if (opt->get_validator(k)->get_description() == "POSITIVE") positive = true;
      } catch (const CLI::OptionNotFound&) {
      }
    }
  }
  return flag + " must be " + (positive ? "a positive number" : "zero or a positive number") + ", got " + value;
}

// One line for every parse error. An unknown argument is named even when CLI11 first
// noticed a missing required flag or subcommand.
std::string parse_error_message(CLI::App& root, const CLI::ParseError& e) {
  const std::vector<std::string> extra = root.remaining(true);
  if (!extra.empty() && dynamic_cast<const CLI::RequiredError*>(&e))
    return "unexpected argument '" + extra.front() + "' (see --help)";
  return range_message(root, e.what());
}

// The subcommands that split their work over the ranks of an MPI job. Any other one, run
// N times side by side, would write the same files N times.
void refuse_serial_command_under_mpi(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.empty() || arg[0] == '-') continue;
    if (arg == "generate" || arg == "train" || arg == "dagger" || arg == "table") return;
    throw std::runtime_error("raygate " + arg + " runs as one process, not under mpirun (" +
                             std::to_string(mpi::job().size) + " ranks); under mpirun: generate, train, dagger, table");
  }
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
  // No HDF5 library teardown at exit: after a write failed (disk full, file size limit),
  // HDF5 1.10's H5Fclose fails and leaves the file's id behind, and its atexit teardown
  // then closes it again and crashes (SIGSEGV after the one-line error). Every file is
  // closed explicitly before exit, so the teardown has nothing else to do. Must come
  // before any HDF5 call.
  H5dont_atexit();
  raygate::train::nn::keep_freed_memory();
  CLI::App root{"raygate: oracle demonstrations, imitation learning and evaluation for "
                "language-grounded navigation (Chaplot et al., AAAI 2018) in a raycaster world"};
  root.set_version_flag("--version", std::string("raygate ") + RAYGATE_VERSION);
  root.require_subcommand(1);
  for (auto& [name, setup] : raygate::app::registry()) setup(root);
  const raygate::mpi::Job& job = raygate::mpi::world();  // a failing rank is named by its place in the whole job
  // Under mpirun a failing rank stops every rank (MPI_Abort), and its line names it.
  const std::string who = job.parallel() ? "rank " + std::to_string(job.rank) + " of " + std::to_string(job.size) + ": " : "";
  const auto fail = [&](int code) {
    if (job.parallel()) raygate::mpi::abort_job(code);
    return code;
  };
  try {
    if (job.parallel()) raygate::app::refuse_serial_command_under_mpi(argc, argv);
    // Choose the GEMM kernel and the renderer's kernel set here, once, where a bad
    // RAYGATE_GEMM or RAYGATE_RENDER_KERNELS is one line, not a throw inside a worker thread.
    raygate::train::nn::gemm_backend();
    raygate::render_kernels();
    root.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    raygate::mpi::finish();
    return root.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    raygate::mpi::finish();
    return root.exit(e);
  } catch (const CLI::CallForVersion& e) {
    raygate::mpi::finish();
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "raygate: error: %s%s\n", who.c_str(),
                 raygate::one_line(raygate::app::parse_error_message(root, e)).c_str());
    return fail(e.get_exit_code() ? e.get_exit_code() : 2);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "raygate: error: %s%s\n", who.c_str(), raygate::one_line(e.what()).c_str());
    return fail(1);
  }
  raygate::mpi::finish();
  return 0;
}
