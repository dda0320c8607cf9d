#include "oracle/demonstrations.hpp"

#include "oracle/oracle.hpp"

namespace raygate {

GenerateSummary generate_shard(const GenerateOptions& options, Policy* learner, double beta, int round) {
  Oracle oracle(options.config, parse_oracle_variant(options.oracle));
  return record_shard(options, oracle, learner, beta, round);
}

}  // namespace raygate
