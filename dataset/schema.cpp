#include "dataset/schema.hpp"

#include <cmath>

namespace raygate::dataset::schema {
namespace {

std::string printable_problem(const char* field, const std::string& s) {
  for (unsigned char c : s)
    if (c < 0x20 || c > 0x7e) return std::string(field) + " '" + s + "' is not printable ASCII";
  return "";
}

}  // namespace

std::string episode_problem(const EpisodeRecord& e, const std::vector<StepRecord>& steps, size_t first,
                            size_t count, size_t vocabulary_size) {
  if (e.length < 0 || e.length > kMaxEpisodeLength)
    return "length " + std::to_string(e.length) + " is outside 0-" + std::to_string(kMaxEpisodeLength);
  if (size_t(e.length) != count)
    return "length is " + std::to_string(e.length) + " but it has " + std::to_string(count) + " steps";
  for (size_t k = 0; k < count; ++k) {
    const StepRecord& s = steps[first + k];
    const std::string at = "step " + std::to_string(k) + ": ";
    if (s.step != k) return at + "step number is " + std::to_string(s.step);
    if (s.oracle_action >= kNumActions)
      return at + "oracle action " + std::to_string(s.oracle_action) + " is outside 0-" + std::to_string(kNumActions - 1);
    if (s.action >= kNumActions)
      return at + "action " + std::to_string(s.action) + " is outside 0-" + std::to_string(kNumActions - 1);
    if (s.actor > uint8_t(Actor::Learner)) return at + "actor " + std::to_string(s.actor) + " is neither 0 nor 1";
  }
  if (e.target_slot < 0 || e.target_slot >= kObjectsPerEpisode)
    return "target slot " + std::to_string(e.target_slot) + " is outside 0-" + std::to_string(kObjectsPerEpisode - 1);
  if (e.objects[e.target_slot].object_id != e.target_object)
    return "target object " + std::to_string(e.target_object) + " is not the object in its slot (" +
           std::to_string(e.objects[e.target_slot].object_id) + ")";
  if (e.tokens.empty()) return "instruction has no tokens";
  for (int32_t t : e.tokens) {
    if (t < 0) return "token " + std::to_string(t) + " is negative";
    if (vocabulary_size && size_t(t) >= vocabulary_size)
      return "token " + std::to_string(t) + " is outside the vocabulary (" + std::to_string(vocabulary_size) + " words)";
  }
  if (!(e.beta >= 0 && e.beta <= 1)) return "beta " + std::to_string(e.beta) + " is not a probability";
  bool finite = std::isfinite(e.agent_x) && std::isfinite(e.agent_y) && std::isfinite(e.agent_heading);
  for (const auto& o : e.objects) finite = finite && std::isfinite(o.x) && std::isfinite(o.y);
  if (!finite) return "a position or heading is not finite";
  for (auto [field, value] : {std::pair<const char*, const std::string*>{"mode", &e.mode},
                              {"split", &e.split}, {"instruction", &e.instruction}, {"outcome", &e.outcome}}) {
    std::string p = printable_problem(field, *value);
    if (!p.empty()) return p;
  }
  return "";
}

}  // namespace raygate::dataset::schema
