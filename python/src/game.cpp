#include "python/src/game.hpp"

#include <stdexcept>

namespace raygate::python {

GameWorld::GameWorld(const EnvConfig& c, Mode m, Split s, OracleVariant v)
    : config(c), mode(m), split(s), renderer(c), oracle(c, v) {}

float reward_of(Outcome outcome) {
  switch (outcome) {
    case Outcome::Success: return 1.0f;
    case Outcome::WrongObject: return -0.2f;
    case Outcome::Running:
    case Outcome::Timeout: return 0.0f;
  }
  return 0.0f;
}

void Game::reset(uint64_t episode_seed) {
  episode_ = make_episode(world_->config, world_->mode, world_->split, episode_seed);
  state_ = initial_state(episode_);
  trajectory_.assign(1, state_.pose);
  started_ = true;
}

float Game::step(Action action) {
  if (!started_) throw std::logic_error("step() before reset(): call reset() first");
  if (state_.done())
    throw std::logic_error(std::string("step() after the episode ended (") + to_string(state_.outcome) +
                           "): call reset() first");
  raygate::step(world_->config, episode_, state_, action);
  trajectory_.push_back(state_.pose);
  return reward_of(state_.outcome);
}

void Game::draw(uint8_t* rgb) const { world_->renderer.render(episode_, state_.pose, rgb); }

Action action_from_int(long long a) {
  if (a < 0 || a >= kNumActions)
    throw std::invalid_argument("action must be 0 (turn left), 1 (turn right) or 2 (forward), got " +
                                std::to_string(a));
  return static_cast<Action>(a);
}

}  // namespace raygate::python
