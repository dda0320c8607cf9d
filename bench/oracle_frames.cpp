#include "bench/oracle_frames.hpp"

#include "generator/episode.hpp"
#include "generator/renderer.hpp"
#include "generator/world.hpp"
#include "oracle/oracle.hpp"

namespace raygate::bench {

std::vector<uint8_t> oracle_frames(int count, const EnvConfig& config) {
  const Renderer renderer(config);
  const Oracle oracle(config);
  std::vector<uint8_t> frames(size_t(count) * renderer.frame_bytes());
  Episode episode;
  AgentState state;
  state.outcome = Outcome::Timeout;  // start a new episode first
  for (int i = 0, e = 0; i < count; ++i) {
    if (state.done()) {
      episode = make_episode(config, Mode::Hard, Split::Train, 1000 + uint64_t(e++));
      state = initial_state(episode);
    }
    renderer.render(episode, state.pose, frames.data() + size_t(i) * renderer.frame_bytes());
    step(config, episode, state, oracle.action(episode, state));
  }
  return frames;
}

}  // namespace raygate::bench
