#pragma once
// Oracle demonstrations: a generation run (generator/recorder.hpp) with the oracle variant
// named in the options. The entry point of `raygate generate` and of the DAgger loop.
#include "generator/recorder.hpp"

namespace raygate {

// Writes one shard of options.episodes episodes labelled by the options.oracle variant;
// with a learner and beta < 1 the DAgger mixture acts (the oracle with probability beta
// per step) and the shard records round and beta.
GenerateSummary generate_shard(const GenerateOptions& options, Policy* learner = nullptr, double beta = 1,
                               int round = 0);

}  // namespace raygate
