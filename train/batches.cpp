#include "train/batches.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <tuple>

#include "base/mpi_job.hpp"
#include "generator/catalog.hpp"
#include "generator/random.hpp"
#include "train/model_state.hpp"
#include "train/relabel.hpp"

namespace raygate::train {
namespace {

// Token ids index the network's embedding, so a shard must mean by them the words the
// network means: the same vocabulary (when the shard records one) and every id inside it.
void check_tokens(const dataset::ShardReader& reader) {
  const std::vector<std::string>& network = model_vocabulary();
  const std::vector<std::string>& words = reader.meta().vocabulary;
  for (size_t i = 0; i < words.size() && i < network.size(); ++i)
    if (words[i] != network[i])
      throw dataset::DatasetError(reader.path() + ": token " + std::to_string(i) + " is '" + words[i] +
                                  "' in this shard but '" + network[i] + "' for the network (another vocabulary)");
  for (size_t e = 0; e < reader.episodes().size(); ++e)
    for (const int32_t t : reader.episodes()[e].tokens)
      if (t < 0 || size_t(t) >= network.size())
        throw dataset::DatasetError(reader.path() + ": episode " + std::to_string(e) + " has token " +
                                    std::to_string(t) +
                                    (t >= 0 && size_t(t) < words.size() ? " ('" + words[size_t(t)] + "')" : "") +
                                    ", outside the network's vocabulary of " + std::to_string(network.size()) +
                                    " words");
}

}  // namespace

TrainingData::TrainingData(const std::vector<std::string>& dirs_or_files) {
  if (dirs_or_files.empty()) throw dataset::DatasetError("no dataset folder given");
  std::string first_path;
  for (const auto& dir : dirs_or_files) {
    for (const auto& path : dataset::list_shards(dir)) {
      dataset::ShardReader reader(path);
      const auto& meta = reader.meta();
      if (shards_.empty()) {
        height_ = meta.height;
        width_ = meta.width;
        first_path = path;
      } else if (meta.height != height_ || meta.width != width_) {
        throw dataset::DatasetError(path + ": frames are " + std::to_string(meta.height) + "x" +
                                    std::to_string(meta.width) + ", but " + first_path + " has " +
                                    std::to_string(height_) + "x" + std::to_string(width_));
      }
      if (reader.num_steps() > UINT32_MAX) throw dataset::DatasetError(path + ": too many steps in one shard");
      check_tokens(reader);
      num_states_ += reader.num_steps();
      shards_.push_back(std::move(reader));
    }
  }
  if (shards_.size() > UINT32_MAX) throw dataset::DatasetError("too many shards");
}

size_t TrainingData::num_episodes() const {
  size_t n = 0;
  for (const auto& s : shards_) n += s.episodes().size();
  return n;
}

std::vector<StateRef> TrainingData::all_states() const {
  std::vector<StateRef> out;
  out.reserve(num_states_);
  for (uint32_t s = 0; s < shards_.size(); ++s)
    for (uint32_t r = 0; r < shards_[s].num_steps(); ++r) out.push_back({s, r});
  return out;
}

const dataset::EpisodeRecord& TrainingData::episode(StateRef s) const {
  const auto& shard = shards_[s.shard];
  const uint32_t e = shard.steps()[s.row].episode;
  if (e >= shard.episodes().size())
    throw dataset::DatasetError(shard.path() + ": step " + std::to_string(s.row) + " names episode " +
                                std::to_string(e) + " of " + std::to_string(shard.episodes().size()));
  return shard.episodes()[e];
}

DataSplit split_by_episode(const TrainingData& data, double validation_fraction, uint64_t seed) {
  if (!(validation_fraction >= 0 && validation_fraction < 1))
    throw std::invalid_argument("validation fraction must be in [0, 1), got " + std::to_string(validation_fraction));
  // (hash, shard, episode row) per episode; the hash depends on the episode's own seed.
  std::vector<std::tuple<uint64_t, uint32_t, uint32_t>> ranked;
  for (uint32_t s = 0; s < data.shards().size(); ++s) {
    const auto& eps = data.shards()[s].episodes();
    for (uint32_t e = 0; e < eps.size(); ++e) {
      uint64_t x = seed ^ 0x76616c6964617465ull;  // "validate"
      splitmix64(x);
      x ^= eps[e].seed;
      ranked.emplace_back(splitmix64(x), s, e);
    }
  }
  std::sort(ranked.begin(), ranked.end());
  size_t n_val = static_cast<size_t>(std::llround(validation_fraction * static_cast<double>(ranked.size())));
  if (validation_fraction > 0 && ranked.size() >= 2) n_val = std::clamp<size_t>(n_val, 1, ranked.size() - 1);
  else if (ranked.size() < 2) n_val = 0;
  // is_val[shard][episode]
  std::vector<std::vector<char>> is_val(data.shards().size());
  for (uint32_t s = 0; s < data.shards().size(); ++s) is_val[s].assign(data.shards()[s].episodes().size(), 0);
  for (size_t i = 0; i < n_val; ++i) is_val[std::get<1>(ranked[i])][std::get<2>(ranked[i])] = 1;
  DataSplit split;
  for (const StateRef& ref : data.all_states()) {
    const uint32_t e = data.step(ref).episode;
    (e < is_val[ref.shard].size() && is_val[ref.shard][e] ? split.validation : split.train).push_back(ref);
  }
  return split;
}

Random epoch_random(uint64_t seed, uint64_t purpose, int epoch) {
  uint64_t x = seed ^ purpose;
  splitmix64(x);
  x += static_cast<uint64_t>(epoch) * 0x9E3779B97F4A7C15ull;
  return Random(splitmix64(x));
}

std::vector<size_t> shuffled_order(size_t count, uint64_t seed, int epoch) {
  Random rng = epoch_random(seed, 0x73687566666c65ull, epoch);  // "shuffle"
  std::vector<size_t> order(count);
  for (size_t i = 0; i < count; ++i) order[i] = i;
  for (size_t i = count; i > 1; --i) std::swap(order[i - 1], order[rng.below(i)]);
  return order;
}

std::vector<StateRef> shuffled(const std::vector<StateRef>& states, uint64_t seed, int epoch) {
  std::vector<StateRef> out;
  out.reserve(states.size());
  for (size_t i : shuffled_order(states.size(), seed, epoch)) out.push_back(states[i]);
  return out;
}

std::vector<uint8_t> mirror_plan(size_t count, uint64_t seed, int epoch) {
  Random rng = epoch_random(seed, 0x6d6972726f72ull, epoch);  // "mirror"
  std::vector<uint8_t> plan(count);
  for (auto& m : plan) m = static_cast<uint8_t>(rng.below(2));
  return plan;
}

void mirror_frame(uint8_t* hwc, int height, int width) {
  for (int y = 0; y < height; ++y) {
    uint8_t* row = hwc + static_cast<size_t>(y) * width * 3;
    for (int a = 0, b = width - 1; a < b; ++a, --b)
      for (int c = 0; c < 3; ++c) std::swap(row[3 * a + c], row[3 * b + c]);
  }
}

void frame_to_chw(const uint8_t* hwc, int height, int width, float* chw) {
  const size_t plane = static_cast<size_t>(height) * width;
  constexpr float scale = 1.0f / 255.0f;
  float* r = chw;
  float* g = chw + plane;
  float* b = chw + 2 * plane;
  for (size_t i = 0; i < plane; ++i) {
    r[i] = hwc[3 * i] * scale;
    g[i] = hwc[3 * i + 1] * scale;
    b[i] = hwc[3 * i + 2] * scale;
  }
}

void frame_to_float(const uint8_t* hwc, size_t n, float* out) {
  constexpr float scale = 1.0f / 255.0f;
  for (size_t i = 0; i < n; ++i) out[i] = hwc[i] * scale;
}

BatchStream::BatchStream(const TrainingData& data, BatchPlan plan)
    : data_(data),
      states_(std::move(plan.states)),
      mirrored_(std::move(plan.mirrored)),
      relabels_(plan.relabels),
      relabel_choice_(std::move(plan.relabel_choice)),
      extra_(plan.extra),
      extra_choice_(std::move(plan.extra_choice)),
      batch_size_(plan.batch_size),
      part_(plan.part),
      parts_(plan.parts),
      episode_lengths_(std::move(plan.episode_lengths)),
      batch_ends_(std::move(plan.batch_ends)),
      layout_(plan.layout),
      prefetch_(plan.prefetch) {
  if (batch_size_ <= 0) throw std::invalid_argument("batch size must be positive");
  if (parts_ < 1 || part_ < 0 || part_ >= parts_)
    throw std::invalid_argument("batch part " + std::to_string(part_) + " of " + std::to_string(parts_));
  if (!mirrored_.empty() && mirrored_.size() != states_.size())
    throw std::invalid_argument("mirror flags: " + std::to_string(mirrored_.size()) + " for " +
                                std::to_string(states_.size()) + " states");
  if (relabels_ && relabel_choice_.size() != states_.size())
    throw std::invalid_argument("relabel draws: " + std::to_string(relabel_choice_.size()) + " for " +
                                std::to_string(states_.size()) + " states");
  if (extra_ < 0 || (extra_ > 0 && !relabels_))
    throw std::invalid_argument("more choices per frame need the relabelled choices");
  if (extra_choice_.size() != states_.size() * static_cast<size_t>(extra_))
    throw std::invalid_argument("extra choices: " + std::to_string(extra_choice_.size()) + " for " +
                                std::to_string(states_.size()) + " states x " + std::to_string(extra_));
  if (!episode_lengths_.empty()) {
    episode_first_.assign(1, 0);
    for (uint32_t n : episode_lengths_) episode_first_.push_back(episode_first_.back() + n);
    if (episode_first_.back() != states_.size())
      throw std::invalid_argument("episode lengths add up to " + std::to_string(episode_first_.back()) + " states, not " +
                                  std::to_string(states_.size()));
    for (size_t j = 0; j < batch_ends_.size(); ++j)
      if (batch_ends_[j] > episode_lengths_.size() || (j > 0 && batch_ends_[j] <= batch_ends_[j - 1]))
        throw std::invalid_argument("episode batch ends must rise to the number of episodes");
    if (batch_ends_.empty() || batch_ends_.back() != episode_lengths_.size())
      throw std::invalid_argument("episode batches must end at the last episode");
    if (extra_ > 0) throw std::invalid_argument("whole-episode batches show one instruction per frame");
    if (relabels_)
      for (size_t e = 0; e < episode_lengths_.size(); ++e)
        for (size_t i = episode_first_[e] + 1; i < episode_first_[e + 1]; ++i)
          if (relabel_choice_[i] != relabel_choice_[episode_first_[e]])
            throw std::invalid_argument("an episode must show one relabelled choice at all its steps");
  }
  if (prefetch_ && num_batches() > 0) worker_ = std::thread([this] { produce(); });
}

BatchStream::~BatchStream() {
  if (worker_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    worker_.join();
  }
}

size_t BatchStream::num_batches() const {
  if (!episode_lengths_.empty()) return batch_ends_.size();
  return (states_.size() + batch_size_ - 1) / batch_size_;
}

void BatchStream::fill(size_t batch_index, Batch& b) const {
  size_t whole_begin, whole_end, begin, end;
  b.lengths.clear();
  if (!episode_lengths_.empty()) {
    const size_t first = batch_index == 0 ? 0 : batch_ends_[batch_index - 1], last = batch_ends_[batch_index];
    const mpi::Share piece = mpi::share_of(last - first, part_, parts_);
    whole_begin = episode_first_[first];
    whole_end = episode_first_[last];
    begin = episode_first_[first + piece.first];
    end = episode_first_[first + piece.first + piece.count];
    for (size_t e = first + piece.first; e < first + piece.first + piece.count; ++e)
      b.lengths.push_back(static_cast<int>(episode_lengths_[e]));
  } else {
    whole_begin = batch_index * batch_size_;
    whole_end = std::min(states_.size(), whole_begin + batch_size_);
    const mpi::Share piece = mpi::share_of(whole_end - whole_begin, part_, parts_);
    begin = whole_begin + piece.first;
    end = begin + piece.count;
  }
  b.whole_frames = static_cast<int>(whole_end - whole_begin);
  b.whole_size = b.whole_frames;
  for (size_t at = whole_begin * extra_; at < whole_end * extra_; ++at) b.whole_size += extra_choice_[at] != kNoChoice;
  const int h = data_.height(), w = data_.width();
  const size_t frame_bytes = static_cast<size_t>(h) * w * 3;
  b.frames = static_cast<int>(end - begin);
  b.height = h;
  b.width = w;
  b.layout = layout_;
  b.images.resize(static_cast<size_t>(b.frames) * 3 * h * w);
  b.tokens.clear();
  b.labels.clear();
  b.states.clear();
  b.frame_of.clear();
  std::vector<uint8_t> frame(frame_bytes);
  for (int i = 0; i < b.frames; ++i) {
    const size_t at = begin + i;
    const StateRef ref = states_[at];
    const auto& shard = data_.shards()[ref.shard];
    shard.read_frame(ref.row, frame.data());
    const bool mirrored = !mirrored_.empty() && mirrored_[at];
    if (mirrored) mirror_frame(frame.data(), h, w);
    float* image = b.images.data() + static_cast<size_t>(i) * frame_bytes;
    if (layout_ == FrameLayout::chw) frame_to_chw(frame.data(), h, w, image);
    else frame_to_float(frame.data(), frame_bytes, image);
    const auto& step = data_.step(ref);
    if (step.oracle_action > 2)
      throw dataset::DatasetError(shard.path() + ": step " + std::to_string(ref.row) + " has oracle action " +
                                  std::to_string(step.oracle_action));
    // One sample per choice shown with this frame: the plan's, then any extra ones.
    auto add = [&](const std::vector<int>& tokens, int label) {
      b.tokens.push_back(tokens);
      b.labels.push_back(mirrored ? mirror_label(label) : label);
      b.states.push_back(ref);
      if (extra_ > 0) b.frame_of.push_back(i);
    };
    auto add_choice = [&](uint32_t choice) {
      const RelabelChoice& c = relabels_->choices(ref).at(choice);
      add(Catalog::standard().instruction(c.instruction_id).tokens, c.label);
    };
    if (relabels_) {
      add_choice(relabel_choice_[at]);
      for (int k = 0; k < extra_; ++k)
        if (const uint32_t c = extra_choice_[at * extra_ + k]; c != kNoChoice) add_choice(c);
    } else {
      const auto& tokens = data_.episode(ref).tokens;
      add(std::vector<int>(tokens.begin(), tokens.end()), step.oracle_action);
    }
  }
  b.size = static_cast<int>(b.labels.size());
}

void BatchStream::produce() {
  Batch work;
  try {
    for (size_t i = 0; i < num_batches(); ++i) {
      fill(i, work);
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return !slot_full_ || stop_; });
      if (stop_) return;
      std::swap(work, slot_);
      slot_full_ = true;
      cv_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::current_exception();
    cv_.notify_all();
  }
}

bool BatchStream::next(Batch& out) {
  if (next_index_ >= num_batches()) return false;
  if (!prefetch_) {
    fill(next_index_++, out);
    return true;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return slot_full_ || error_; });
  if (!slot_full_ && error_) std::rethrow_exception(error_);
  std::swap(out, slot_);
  slot_full_ = false;
  ++next_index_;
  cv_.notify_all();
  return true;
}

}  // namespace raygate::train
