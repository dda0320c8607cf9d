#pragma once
// The training settings these suites were written against: the defaults before the measured
// ones became the defaults (no augmentation, the trainer's then batch and rates). The suites
// test the trainer's mechanics on small synthetic data, which the relabelling replay and the
// mirror's oracle check would refuse.
#include "train/train_config.hpp"

namespace raygate::test {

// The trainer's earlier defaults: Huber loss, lr 1e-4, batch 32, 10 epochs, validation 0.1.
inline train::TrainConfig earlier_train_settings() {
  return train::TrainConfig::from_json(train::migrate_v1_settings(nlohmann::json::object()), train::TrainConfig());
}

// The DAgger loop's earlier defaults: the trainer's at lr 7e-4 and validation 0.05.
inline train::TrainConfig earlier_dagger_settings() {
  train::TrainConfig c = earlier_train_settings();
  c.lr = 7e-4;
  c.val_fraction = 0.05;
  return c;
}

}  // namespace raygate::test
