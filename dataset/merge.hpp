#pragma once
// Several shards -> one: episodes in input order, frame chunks copied as stored (no
// recompression, each checked against its checksum on the way), written atomically like
// any shard.
#include <string>
#include <vector>

namespace raygate::dataset {

// All inputs must have the same frame size (and vocabulary, when they have one). The new
// shard's config is {"merged_from": [{"shard": file name, "config": its config}, ...]}.
// Throws DatasetError for a bad input or a failed write (nothing is left behind).
void merge_shards(const std::vector<std::string>& inputs, const std::string& output, const std::string& tool_version,
                  int threads = 1);

}  // namespace raygate::dataset
